"""solve / sweep: the physics and the numerical methods behind one interface.

The physics: the placement and the membrane level.

A scene is a finger, a surface, the membrane's clamps and gauge, a placement
(:mod:`strainmodel._placement`: riding contact or a fixed rig height) and a membrane level:

``taut``, ``thick`` or ``elastic``, each a module of :mod:`strainmodel.levels` that owns its
corridor and, where it has one, its own method and when to use it.

The taut and thick levels are answered by the numerical methods of :class:`Method`
(closed forms, the exact polyline solver, the SI's model, the grid baseline); the
elastic level revisits those answers by energy minimisation where they may be off.
``level="auto"`` uses the highest level the scene has parameters for, except where a
cheaper one is provably within tolerance.

Modules: :mod:`._results` (what is returned), :mod:`._scene` (the scene and the methods'
steps), :mod:`._api` (the two calls); the methods' own numerics: :mod:`._closed` (closed
forms), :mod:`._simodel` (the SI's model as written), :mod:`._baseline` (the grid).
"""

from ._api import solve, sweep
from ._results import Solution, Sweep
from ._scene import METHODS, MethodSteps

__all__ = ["METHODS", "MethodSteps", "Solution", "Sweep", "solve", "sweep"]
