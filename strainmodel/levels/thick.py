"""The thick level: the midline of a membrane of thickness t.

The midline keeps t/2 from both sides, so its corridor is the surface dilated by t/2
and the finger eroded by t/2 (offset curves, :mod:`strainmodel._offset`: a cap of
radius r becomes one of r + t/2, a notch of width b narrows to b - t, its corners
round to radius t/2). Both are moved down by t/2, so the dilated plate's base stays
at z = 0 and a lift keeps its meaning, the finger's height above the plate; the
membrane drawn is moved back up. The methods then answer as at the taut level; a
sweep answers on the scene's taut twin where it has one (the finger as given over the
surface grown by the whole t: the same elongations, :meth:`_Scene.taut_twin`).
"""

from __future__ import annotations

import numpy as np

from .._errors import ParameterError
from .._features import Plate
from .._offset import dilate_floor, erode_ceiling
from .._profile import Profile
from . import MembraneLevel, register

__all__ = ["Thick"]


@register
class Thick(MembraneLevel):
    """Thickness t > 0: the taut string's path for the midline, between offset curves.

    Examples
    --------
    >>> import strainmodel as sm
    >>> notch, dot = sm.notch_profile(5.0), sm.Plate([(sm.Semicircle(0.7), 0.0)])
    >>> [round(sm.solve(notch, dot, -1.0, clamps=(0, 5), gauge=5, thickness=t).strain, 4)
    ...  for t in (0.0, 0.3)]
    [0.0637, 0.0699]
    """

    name = "thick"
    rank = 1
    needs = "thickness > 0 mm"

    def usable(self, membrane) -> bool:
        """Whether the membrane has a thickness."""
        return membrane.thickness > 0.0

    def corridor(self, scene, default_clamps: bool) -> None:
        """Erode the finger by t/2 (clamps at its new ends unless given); dilate the surface."""
        r = scene.thickness / 2.0
        scene.offset = r
        scene.finger = erode_ceiling(scene.finger, r, scene.sampling()).shifted(dz=-r)
        if default_clamps:
            scene.xa, scene.xb = scene.finger.span
        self.surface(scene)

    def surface(self, scene) -> None:
        """Dilate the original surface by t/2: circles exactly, anything else as a profile.

        A plate whose grown features overlap, or whose features have corners, becomes
        a profile once the sweep's range is known (:meth:`prepare`).
        """
        r, tol = scene.offset, scene.sampling()
        s = scene.original[1]
        if isinstance(s, Profile):
            scene.surface = dilate_floor(s, r, tol).shifted(dz=-r)
        elif all(f.circle is not None for f in s.features):
            grown = [(f.dilated(r), xc) for f, xc in zip(s.features, s.centres, strict=True)]
            try:
                scene.surface = Plate(grown)
            except ParameterError:  # grown features overlap: their union, as a profile
                scene.dilate_plate = True
        else:  # corners round off: no longer primitives, so a profile
            scene.dilate_plate = True

    def prepare(self, scene, shifts: np.ndarray) -> None:
        """Make the dilated surface a profile over the finger's reach if it must be one."""
        if not scene.dilate_plate:
            return
        fx0, fx1 = scene.original[0].span
        pad = 1.0 + 2.0 * scene.offset
        lo, hi = fx0 + float(shifts.min()) - pad, fx1 + float(shifts.max()) + pad
        key = ("dilated", lo, hi)
        if key not in scene.profiles:
            tol = scene.sampling()
            sp = scene.original[1].profile(lo, hi, tol)
            scene.profiles = {key: dilate_floor(sp, scene.offset, tol).shifted(dz=-scene.offset)}
        scene.surface = scene.profiles[key]
