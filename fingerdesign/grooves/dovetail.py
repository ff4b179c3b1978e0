"""A dovetail groove: walls that lean outwards from the mouth, an undercut.

``width`` is the mouth in the bottom face; the walls rise at ``angle`` to the bottom
face (90 degrees would be the rectangular groove) to a ceiling of width
``width + 2 depth / tan(angle)``. From below the membrane meets only what it can
reach through the mouth: the mouth's edges and the ceiling over the mouth, a
rectangular groove of the mouth's width. The undercut matters to the body (it must fit,
and the clamp screws and divots must miss it), not to the strain.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from . import GrooveShapeType, Option, register


@register
class Dovetail(GrooveShapeType):
    """A dovetail: ``width`` its mouth, walls at ``angle`` to the floor widening upwards."""

    name = "dovetail"
    options: ClassVar = {"angle": Option(60.0, "deg", 30.0, 90.0, "the walls' angle to the floor")}

    def _top(self, groove) -> float:
        a = math.radians(groove.option("angle"))
        return groove.width / 2 + groove.depth / math.tan(a)

    def span(self, groove):
        return 2 * self._top(groove)

    def cutter(self, bd, groove, length):
        b, d, t = groove.width / 2, groove.depth, self._top(groove)
        pts = [(-b, -1), (-b, 0), (-t, d), (t, d), (b, 0), (b, -1)]
        face = bd.Plane.XZ * bd.Polygon(*pts, align=None)
        return bd.extrude(face, amount=length / 2, both=True)

    def area(self, groove):
        return (groove.width / 2 + self._top(groove)) * groove.depth

    def membrane_side(self, groove, n=2001):
        b, d = groove.width / 2, groove.depth
        return np.array([-b, -b, b, b]), np.array([0.0, d, d, 0.0])
