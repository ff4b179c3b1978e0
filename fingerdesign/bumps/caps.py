"""The SI's bumps.

Spherical caps, round (a sphere cut by the bottom face) or oval (that cap scaled along y). A
cap of base radius a and height h is cut from a sphere of radius R = (a² + h²) / (2 h); a
plane at distance d from its centre cuts a circle of radius sqrt(R² - d²), whose part beyond
the bottom face is the section.
"""

from __future__ import annotations

import math

import numpy as np

from .._errors import DesignError
from . import BumpShapeType, register


def _segment(r: float, dc: float) -> float:
    """Area of the part of a circle of radius r.

    Beyond a chord at distance dc from its centre.
    """
    return r * r * math.acos(dc / r) - dc * math.sqrt(r * r - dc * dc)


class _Cap(BumpShapeType):
    """A spherical cap of base ``diameter_x`` and ``height``.

    Scaled along y to ``diameter_y``.
    """

    def _check_height(self, bump, dx: float, dy: float) -> None:
        if bump.height > min(dx, dy) / 2:
            raise DesignError(
                f"bump.height={bump.height:.6g} mm must be <= half its smaller base span "
                f"({min(dx, dy) / 2:.6g} mm): a taller cap overhangs"
            )

    def solid(self, bd, bump, downward: bool):
        a, h = bump.diameter_x / 2, bump.height
        r = (a * a + h * h) / (2 * h)
        big = 4 * r + 2
        if downward:
            sphere = bd.Pos(0, 0, r - h) * bd.Sphere(r)
            half = bd.Box(big, big, big, align=(bd.Align.CENTER, bd.Align.CENTER, bd.Align.MAX))
        else:
            sphere = bd.Pos(0, 0, h - r) * bd.Sphere(r)
            half = bd.Box(big, big, big, align=(bd.Align.CENTER, bd.Align.CENTER, bd.Align.MIN))
        cap = sphere & half
        if bump.diameter_y != bump.diameter_x:
            cap = bd.scale(cap, by=(1.0, bump.diameter_y / bump.diameter_x, 1.0))
        return bd.Pos(bump.x, bump.y, 0) * cap

    def section_area(self, bump, y: float) -> float:
        # scaled along y: the section at y is the round cap's at y scaled back, whose
        # x-z shape the scaling leaves alone
        t = (y - bump.y) * bump.diameter_x / bump.diameter_y
        a, h = bump.diameter_x / 2, bump.height
        rr = (a * a + h * h) / (2 * h)
        if abs(t) >= rr:
            return 0.0
        rho, dc = math.sqrt(rr * rr - t * t), rr - h
        return _segment(rho, dc) if rho > dc else 0.0

    def profile(self, bump, y: float, n: int):
        t = (y - bump.y) * bump.diameter_x / bump.diameter_y  # the round cap's plane
        a, h = bump.diameter_x / 2, bump.height
        if abs(t) >= a:
            return None
        big = (a * a + h * h) / (2 * h)  # the sphere the cap is cut from
        half = math.sqrt(a * a - t * t)
        x = bump.x + half * np.cos(np.linspace(np.pi, 0.0, n))
        z = np.sqrt(np.maximum(big * big - t * t - (x - bump.x) ** 2, 0.0)) - (big - h)
        z = np.maximum(z, 0.0)
        z[[0, -1]] = 0.0
        return x, z


@register
class Round(_Cap):
    """A round cap: ``diameter`` its base, ``height`` (at most half the diameter)."""

    name = "round"

    def spans(self, bump, length):
        d = length("bump.diameter", bump.diameter)
        self._check_height(bump, d, d)
        return d, d, d


@register
class Oval(_Cap):
    """An oval cap.

    A round cap of base ``diameter_x`` scaled along y to ``diameter_y``.
    """

    name = "oval"

    def spans(self, bump, length):
        if bump.diameter_x is None or bump.diameter_y is None:
            raise DesignError("bump.shape='oval' needs bump.diameter_x and bump.diameter_y")
        dx = length("bump.diameter_x", bump.diameter_x)
        dy = length("bump.diameter_y", bump.diameter_y)
        self._check_height(bump, dx, dy)
        return None, dx, dy

    def area_slack(self, bump) -> float:
        # a scaled sphere is a B-spline approximation in OCCT: its sections are off by
        # ~0.1 % of the bump's own section
        return 0.01 * bump.diameter_x * bump.height
