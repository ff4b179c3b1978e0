"""The taut level: a string of no thickness, the shortest path in the corridor.

The corridor is the surface below and the finger above, as given; the membrane is
the shortest path from clamp to clamp inside it (the methods compute it).
"""

from __future__ import annotations

from . import MembraneLevel, register

__all__ = ["Taut"]


@register
class Taut(MembraneLevel):
    """No thickness, no bending: every default of :class:`MembraneLevel`.

    Examples
    --------
    >>> import strainmodel as sm
    >>> sm.Level.TAUT.model.usable(sm.MembraneParameters(thickness=0.0))
    True
    """

    name = "taut"
    rank = 0
