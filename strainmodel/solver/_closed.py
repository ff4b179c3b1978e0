"""Closed forms of the SI's geometric models, generalised to any clamp height.

The scene: a finger whose bottom is flat at z0 with one rectangular notch
[nl, nr] of depth d (finger coordinates), clamps on the flat bottom, and a plate
carrying one primitive feature. The membrane is then the shortest path over the
feature between the notch corners at z0 + H:

* triangle: corner, apex, corner (SI eq. 14-16);
* rectangle: corner, both top corners, corner (SI eq. 33-34);
* circular arc (semicircle, spherical cap): tangent, arc, tangent (SI eq. 22-32,
  written with tangent lengths and angles so one formula covers x1 <= r and x1 > r).

Everything is vectorised over the finger positions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._features import Feature, Rectangle, Triangle
from .._geometry import _dedupe
from .._profile import Profile

__all__ = ["NotchGeometry", "as_notch", "closed_form_lengths"]


@dataclass(frozen=True)
class NotchGeometry:
    """A finger bottom flat at ``base`` with one rectangular notch [left, right], mm."""

    x0: float
    left: float
    right: float
    x1: float
    base: float
    depth: float
    deviation: float = 0.0  #: how far the profile's vertices stand off this notch, mm

    @property
    def width(self) -> float:
        return self.right - self.left


def as_notch(finger: Profile, tol: float = 0.0) -> NotchGeometry | None:
    """Recognise a single rectangular notch in a finger profile (None if it is not one).

    The shape: flat at ``base`` (the profile's lowest level), a wall up, flat at ``base +
    depth``, a wall down, flat at ``base`` again (the outer flats may have no width).
    Beyond the outer flats the profile may be anything (it stands above ``base``: a
    rounded edge, the finger's sides); whether the membrane lies on it there is the
    scene's to say. ``tol`` (mm): how far a vertex may stand off the ideal notch (a CAD
    section's rounding); the largest deviation found is the notch's ``deviation``.
    """
    x, z = _dedupe(finger.x, finger.z)
    if x.size < 4:
        return None
    base = float(z.min())
    low = np.flatnonzero(z <= base + tol)
    first, last = int(low[0]), int(low[-1])
    if first == last:
        return None
    # between the outer flats: base, base, (wall) top, top, (wall) base, base
    mid = np.arange(first, last + 1)
    up = mid[z[mid] > base + tol]
    if up.size != 2 or up[1] != up[0] + 1 or up[0] - 1 < first or up[1] + 1 > last:
        return None
    i, j = int(up[0]), int(up[1])
    dev = max(
        abs(float(x[i] - x[i - 1])),  # the walls vertical
        abs(float(x[j + 1] - x[j])),
        abs(float(z[i] - z[j])),  # the top flat
        float(np.max(z[low] - base)),  # the flats at one level
    )
    if dev > tol or not (x[j] > x[i] and z[i] > base):
        return None
    left, right = float(x[i - 1]), float(x[j + 1])
    depth = float(max(z[i], z[j]) - base)
    return NotchGeometry(float(x[first]), left, right, float(x[last]), base, depth, dev)


def closed_lift(notch: NotchGeometry, feature: Feature, centre: float, shifts) -> np.ndarray:
    """Riding lift H(u) of a notch finger on a plate with one feature (exact)."""
    u = np.asarray(shifts, dtype=float)
    rel = u - centre  # finger coordinates relative to the feature centre
    margin = np.maximum(
        feature.max_height(notch.x0 + rel, notch.left + rel),
        feature.max_height(notch.right + rel, notch.x1 + rel),
    )
    inner = feature.max_height(notch.left + rel, notch.right + rel) - notch.depth
    plate = 0.0
    return np.maximum(np.maximum(margin, inner), plate) - notch.base


def closed_form_lengths(notch: NotchGeometry, feature: Feature, centre: float, shifts, lift):
    """Membrane length across the notch (corner to corner) and whether it touches.

    Returns
    -------
    length : ndarray, mm
        Length between the notch corners (the rest value is the notch width).
    touching : ndarray of bool
    """
    u = np.asarray(shifts, dtype=float)
    H = np.asarray(lift, dtype=float)
    ax = notch.left + u - centre  # corners relative to the feature centre
    bx = notch.right + u - centre
    zc0 = notch.base + H  # corner height
    b = notch.width
    h = feature.height
    touching = (ax < 0.0) & (bx > 0.0) & (h > zc0)
    if isinstance(feature, Triangle):
        L = np.hypot(ax, h - zc0) + np.hypot(bx, h - zc0)
    elif isinstance(feature, Rectangle):
        w = feature.width / 2.0
        # A rectangle touches only once it is wholly inside the notch (else the finger rides
        # on it, and the membrane runs straight across at the corners' height): said by
        # where it is, not by its top against the corners' height, which equal each other
        # there and, on a section's rounding (a flat 1e-16 mm off another), compare either way
        touching &= (ax < -w) & (bx > w)
        L = np.hypot(-w - ax, h - zc0) + 2.0 * w + np.hypot(bx - w, h - zc0)
    elif feature.circle is not None:
        zc, r = feature.circle
        da = np.hypot(ax, zc0 - zc)
        db = np.hypot(bx, zc0 - zc)
        da = np.maximum(da, r)  # a corner riding on the arc lies on the circle
        db = np.maximum(db, r)
        ta = np.sqrt(np.maximum(da * da - r * r, 0.0))
        tb = np.sqrt(np.maximum(db * db - r * r, 0.0))
        # The corners' directions from the centre in [-pi/2, 3pi/2): a corner below the
        # centre (a rod's, whose centre stands above the plate) keeps its side.
        up = 0.5 * np.pi
        theta_a = np.mod(np.arctan2(zc0 - zc, ax) + up, 2 * np.pi) - up
        theta_b = np.mod(np.arctan2(zc0 - zc, bx) + up, 2 * np.pi) - up
        # The tangent points' angles off the corners' directions, arccos(r / d), taken as
        # atan2(t, r) from the tangent lengths themselves: near a corner riding on the arc
        # (t -> 0) t and the angle each carry a rounding error of sqrt(eps), which then
        # cancels in t - r * angle instead of adding up (1e-8 mm of length otherwise).
        theta_a = theta_a - np.arctan2(ta, r)
        theta_b = theta_b + np.arctan2(tb, r)
        L = ta + tb + r * np.maximum(theta_a - theta_b, 0.0)
    else:  # pragma: no cover - every primitive is handled above
        raise TypeError(f"no closed form for {type(feature).__name__}")
    return np.where(touching, L, b), touching
