"""Offset curves: where the midline of a membrane of thickness t can be.

The midline stays t/2 from both sides, so its corridor is the surface dilated by t/2
(a floor grown upwards) and the finger eroded by t/2 (a ceiling grown downwards):
Minkowski sums of each side's solid with a disk of radius t/2. For a polyline (walls
and corners included) the sum's boundary is the upper envelope of its edges moved out
by t/2 along their normals and, at each convex corner, the arc of radius t/2 between
the two edges' normals (sampled with a sagitta within the tolerance, its points on
the true arc, so the corridor is at most that much too wide, which the solver's error
bound already allows for sampled curves); at a concave corner the two moved edges
cross, and the envelope keeps their crossing. The envelope is exact
(:func:`strainmodel.segment_envelope`). Circular features offset exactly
(:meth:`~strainmodel.SphericalCap.dilated`).

(GEOS's buffer, which this once used, cut straight across a long flat beside a finely
sampled curve for some segment counts: a cap sampled at 1e-7 mm beside a 17 mm flat
came back with a chord 0.67 mm deep.)
"""

from __future__ import annotations

import math

import numpy as np

from ._envelope import closed_cracks, segment_envelope, without_collinear
from ._profile import Profile

__all__ = ["dilate_floor", "erode_ceiling"]


def _arc_step(radius: float, tolerance: float) -> float:
    """The largest angle (rad) whose chord on a circle of ``radius`` errs <= ``tolerance``."""
    if tolerance >= radius:
        return math.pi / 2
    return 2.0 * math.acos(1.0 - tolerance / radius)


def dilate_floor(profile: Profile, radius: float, tolerance: float) -> Profile:
    """The floor ``radius`` mm above a surface profile (the solid below it), as a Profile.

    Its span grows by ``radius`` on each side (the profile's ends are corners too: the
    grown floor comes down round them to their own height).
    """
    x, z = profile.x, profile.z  # the polyline itself, walls included
    r = float(radius)
    dx, dz = np.diff(x), np.diff(z)
    length = np.hypot(dx, dz)
    keep = length > 0
    px, pz, dx, dz, length = x[:-1][keep], z[:-1][keep], dx[keep], dz[keep], length[keep]
    nx, nz = -dz / length, dx / length  # outward (upward, or off a wall) normals
    # The edges moved out.
    xa, za = px + r * nx, pz + r * nz
    xb, zb = xa + dx, za + dz
    # Arcs round the convex corners, between the normals of the edges either side, and
    # round the two ends (from straight out sideways to the first or last normal).
    ang = np.arctan2(nz, nx)
    start = np.concatenate([[math.pi], ang])  # going clockwise from ...
    stop = np.concatenate([ang, [0.0]])  # ... to
    # where: the first end, each corner (a kept edge's start after the first), the last end
    cx = np.concatenate([px, [px[-1] + dx[-1]]])
    cz = np.concatenate([pz, [pz[-1] + dz[-1]]])
    turn = np.mod(start - stop, 2.0 * math.pi)  # clockwise sweep of each corner's arc
    turn = np.where(turn > math.pi, 0.0, turn)  # counter-clockwise: a concave corner
    step = _arc_step(r, tolerance)
    m = np.where(turn > 1e-12, np.ceil(turn / step).astype(int), 0)
    k = np.repeat(np.arange(m.size), m)
    j = np.arange(k.size) - np.repeat(np.cumsum(m) - m, m)
    t0 = start[k] - turn[k] * j / m[k]
    t1 = start[k] - turn[k] * (j + 1) / m[k]
    ax, az = cx[k] + r * np.cos(t0), cz[k] + r * np.sin(t0)
    bx, bz = cx[k] + r * np.cos(t1), cz[k] + r * np.sin(t1)
    ex, ez = segment_envelope(
        np.concatenate([xa, ax]), np.concatenate([za, az]),
        np.concatenate([xb, bx]), np.concatenate([zb, bz]),
    )  # fmt: skip
    # Pieces that meet up to rounding leave slits of rounding's width (down to whatever
    # lies under them, or to nothing): runs of vertices within a hair in x are one wall,
    # its two ends kept.
    ex, ez = closed_cracks(ex, ez, 1e-9 * (1.0 + r))
    hair = 1e-9 * (1.0 + np.abs(ex))
    near = np.diff(ex) <= hair[:-1]
    inner = np.r_[False, near[:-1] & near[1:], False]
    ex, ez = ex[~inner], ez[~inner]
    near = np.r_[False, np.diff(ex) <= hair[~inner][:-1]]
    ex = np.where(near, np.roll(ex, 1), ex)  # a wall's two ends at one x
    return Profile(*without_collinear(ex, ez, tolerance / 8.0), profile.name)


def erode_ceiling(profile: Profile, radius: float, tolerance: float) -> Profile:
    """The ceiling ``radius`` mm below a finger profile (the solid above it), as a Profile.

    Its span grows by ``radius`` on each side (the finger's ends are corners too).
    """
    flipped = Profile(profile.x, -profile.z, profile.name)
    grown = dilate_floor(flipped, radius, tolerance)
    return Profile(grown.x, -grown.z, profile.name)
