"""The SI's groove shapes.

Rectangular, V and round (a circular segment, or a half circle on straight walls where the
groove is deeper than half its width).
"""

from __future__ import annotations

import math

import numpy as np

from . import GrooveShapeType, register


def _extrude(bd, pts, length: float):
    face = bd.Plane.XZ * bd.Polygon(*pts, align=None)
    return bd.extrude(face, amount=length / 2, both=True)


@register
class Rect(GrooveShapeType):
    """Vertical walls and a flat ceiling."""

    name = "rect"

    def cutter(self, bd, groove, length):
        c, mn = bd.Align.CENTER, bd.Align.MIN
        return bd.Pos(0, 0, -1) * bd.Box(groove.width, length, groove.depth + 1, align=(c, c, mn))

    def area(self, groove):
        return groove.width * groove.depth

    def membrane_side(self, groove, n=2001):
        b, d = groove.width / 2, groove.depth
        return np.array([-b, -b, b, b]), np.array([0.0, d, d, 0.0])


@register
class V(GrooveShapeType):
    """Two flat walls meeting at the apex."""

    name = "v"

    def cutter(self, bd, groove, length):
        b, d = groove.width / 2, groove.depth
        return _extrude(bd, [(-b, -1), (-b, 0), (0, d), (b, 0), (b, -1)], length)

    def area(self, groove):
        return groove.width * groove.depth / 2

    def membrane_side(self, groove, n=2001):
        b, d = groove.width / 2, groove.depth
        return np.array([-b, 0.0, b]), np.array([0.0, d, 0.0])


@register
class Round(GrooveShapeType):
    """A circular segment of chord ``width`` and sagitta ``depth``.

    Deeper than half the width, a half circle of diameter ``width`` on straight walls.
    """

    name = "round"

    def cutter(self, bd, groove, length):
        b, d = groove.width / 2, groove.depth
        along_y = bd.Rot(90, 0, 0)  # a cylinder's axis from z to y
        if d <= b:
            r = (b * b + d * d) / (2 * d)
            return bd.Pos(0, 0, d - r) * along_y * bd.Cylinder(r, length)
        c, mn = bd.Align.CENTER, bd.Align.MIN
        straight = bd.Pos(0, 0, -1) * bd.Box(groove.width, length, d - b + 1, align=(c, c, mn))
        return straight + bd.Pos(0, 0, d - b) * along_y * bd.Cylinder(b, length)

    def area(self, groove):
        b, d = groove.width / 2, groove.depth
        if d <= b:
            r = (b * b + d * d) / (2 * d)
            dc = r - d  # the chord's distance from the centre
            return r * r * math.acos(dc / r) - dc * math.sqrt(r * r - dc * dc)
        return groove.width * (d - b) + math.pi * b * b / 2

    def membrane_side(self, groove, n=2001):
        b, d = groove.width / 2, groove.depth
        x = np.linspace(-b, b, n)
        if d <= b:
            r = (b * b + d * d) / (2 * d)
            return x, (d - r) + np.sqrt(np.maximum(r * r - x * x, 0.0))
        z = (d - b) + np.sqrt(np.maximum(b * b - x * x, 0.0))
        return np.r_[-b, x, b], np.r_[0.0, z, 0.0]
