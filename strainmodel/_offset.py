"""Offset curves: where the midline of a membrane of thickness t can be.

The midline stays t/2 from both sides, so its corridor is the surface dilated by t/2
(a floor grown upwards) and the finger eroded by t/2 (a ceiling grown downwards):
Minkowski sums of each side's solid with a disk of radius t/2. For polylines (walls
and corners included) the sums are taken with GEOS (``shapely.buffer``): a convex
corner becomes an arc of radius t/2 (sampled with a sagitta within the tolerance,
its points on the true arc, so the corridor is at most that much too wide, which
the solver's error bound already allows for sampled curves), a concave corner the
intersection of its edges' offsets. Circular features offset exactly
(:meth:`~strainmodel.SphericalCap.dilated`).
"""

from __future__ import annotations

import math

import numpy as np

from ._profile import Profile

__all__ = ["dilate_floor", "erode_ceiling"]


def _quad_segments(radius: float, tolerance: float) -> int:
    """Segments per quarter circle for a chord sagitta of at most ``tolerance``."""
    if tolerance >= radius:
        return 1
    return max(1, math.ceil((math.pi / 2) / (2.0 * math.acos(1.0 - tolerance / radius))))


def erode_ceiling(profile: Profile, radius: float, tolerance: float) -> Profile:
    """The ceiling ``radius`` mm below a finger profile (the solid above it), as a Profile.

    Its span grows by ``radius`` on each side (the finger's ends are corners too).
    """
    import shapely

    x, z = profile.x, profile.z  # the polyline itself, walls included
    top = float(z.max()) + 4.0 * radius + 1.0
    ring = np.concatenate([np.c_[x, z], [[x[-1], top], [x[0], top]]])
    solid = shapely.Polygon(ring)
    if not solid.is_valid:  # walls make repeated points; a zero-width buffer cleans them
        solid = solid.buffer(0)
    grown = solid.buffer(radius, quad_segs=_quad_segments(radius, tolerance), join_style="round")
    if grown.geom_type != "Polygon":  # pragma: no cover - a profile's solid is connected
        grown = max(grown.geoms, key=lambda g: g.area)
    grown = shapely.geometry.polygon.orient(grown, 1.0)  # counter-clockwise
    pts = np.asarray(grown.exterior.coords)[:-1]
    lx, lz = _lower_chain(pts)
    return Profile(lx, lz, profile.name)


def dilate_floor(profile: Profile, radius: float, tolerance: float) -> Profile:
    """The floor ``radius`` mm above a surface profile (the solid below it), as a Profile."""
    flipped = Profile(profile.x, -profile.z, profile.name)
    low = erode_ceiling(flipped, radius, tolerance)
    return Profile(low.x, -low.z, profile.name)


def _lower_chain(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lower boundary of a counter-clockwise polygon, left to right.

    The solid is closed upwards, so its lower boundary is a function of x (walls
    going up); rounding in the offset's arcs may step x back by a hair, which is
    taken out.
    """
    x, z = pts[:, 0], pts[:, 1]
    n = x.size
    i0 = int(np.lexsort((z, x))[0])  # leftmost, lowest
    i1 = int(np.lexsort((z, -x))[0])  # rightmost, lowest
    idx = (i0 + np.arange(((i1 - i0) % n) + 1)) % n
    cx, cz = np.maximum.accumulate(x[idx]), z[idx]
    # A wall must go one way in z: where rounding made a run of equal x turn back,
    # keep its ends only.
    keep = np.ones(cx.size, dtype=bool)
    same = np.flatnonzero(np.diff(cx) == 0)
    if same.size:
        runs = np.split(same, np.flatnonzero(np.diff(same) > 1) + 1)
        for r in runs:
            a, b = int(r[0]), int(r[-1]) + 1
            seg = cz[a : b + 1]
            d = np.diff(seg)
            if (d > 0).any() and (d < 0).any():
                keep[a + 1 : b] = False
    return cx[keep], cz[keep]
