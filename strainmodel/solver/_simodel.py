"""The SI's "mathematical model", as the seed writes it.

Displacement field v(x', u) = f(u + x_max - x') - f(u + x_max) (clipped at 0),
take-off points by the slope tests of SI eq. 5 and 8, straight connecting lines to
the notch corners (eq. 12/20), and the deformed length by quadrature of eq. 11,
on a grid of x' across the notch. Here x' runs from the left corner (x' = 0) to the
right one (x' = b); the SI's x' runs the other way, which mirrors nothing.

A notch shallower than the feature is no limit: the finger then rides on the
feature's top against the notch's flat ceiling, which the lift carries, and the
membrane never rises above that top. It is faithful, so it inherits the model's
other limits. It refuses (MethodNotApplicable)
where its assumptions break instead of returning a wrong number:

* a feature with vertical walls (the rectangle): df/dx does not exist on a wall;
* more than one feature in the notch: the model has one apex x_max;
* a feature that spans both corners: v does not vanish at the far corner;
* a grid too coarse for the answer: the estimated quadrature error (from the same
  quadrature on every other grid point) exceeds ``max_error``.
"""

from __future__ import annotations

import numpy as np

from .._errors import MethodNotApplicable
from .._features import Feature, Rectangle
from ._closed import NotchGeometry

__all__ = ["si_model_length"]

METHOD = "si_model"


def _quadrature(xp: np.ndarray, v: np.ndarray) -> float:
    """SI eq. 11: integral of sqrt(1 + v'^2) dx' with v' by finite differences."""
    dv = np.gradient(v, xp)
    return float(np.trapezoid(np.sqrt(1.0 + dv * dv), xp))


def _membrane(xp, v, slope, x_m, b):
    """Apply the take-off tests (SI eq. 5 and 8) and connect to the corners (eq. 12/20)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        # Towards the far corner x' = b: leave where the surface falls at least as
        # steeply as the line to that corner (eq. 8 mirrored into these coordinates).
        right = (xp > x_m) & (slope <= -v / (b - xp))
        # Towards x' = 0: leave where it rises at least as steeply as the line to it (eq. 5).
        left = (xp < x_m) & (slope >= v / xp)
    right &= np.isfinite(slope)
    left &= np.isfinite(slope)
    k1 = int(np.flatnonzero(right)[0]) if right.any() else xp.size - 1
    k2 = int(np.flatnonzero(left)[-1]) if left.any() else 0
    m = v.copy()
    if k1 < xp.size - 1:
        m[k1:] = v[k1] * (b - xp[k1:]) / (b - xp[k1])
    if k2 > 0:
        m[: k2 + 1] = v[k2] * xp[: k2 + 1] / xp[k2]
    return m


def si_model_length(
    notch: NotchGeometry,
    feature: Feature,
    centre: float,
    shift: float,
    lift: float,
    n: int,
    max_error: float,
    others_in_notch: int = 0,
) -> tuple[float, float, float]:
    """Membrane length across the notch by the SI's mathematical model.

    Returns (length mm, lift mm, estimated length error mm).
    """
    if isinstance(feature, Rectangle):
        raise MethodNotApplicable(
            METHOD, "the feature has vertical walls, where df/dx (SI eq. 5, 8, 11) does not exist"
        )
    if others_in_notch:
        raise MethodNotApplicable(
            METHOD, f"{others_in_notch + 1} features reach the notch; the model has one apex x_max"
        )
    H = float(lift)  # the placement's (riding: closed_lift, with any floor)
    b = notch.width
    ref = notch.base + H  # height of the corners: the SI's f(u + x_max)
    ax = notch.left + shift - centre  # left corner relative to the feature centre
    bx = ax + b
    fa = float(feature.height_at(ax))
    fb = float(feature.height_at(bx))
    if fa > 0.0 and fb > 0.0:
        raise MethodNotApplicable(METHOD, "the feature spans both notch corners")
    if not (ax < 0.0 < bx) or feature.height <= ref:
        return b, H, 0.0  # the apex is not in the notch, or does not rise above the corners
    lengths = []
    for m in (n, (n - 1) // 2 + 1):
        xp = np.linspace(0.0, b, m)
        xg = ax + xp
        v = np.maximum(feature.height_at(xg) - ref, 0.0)
        slope = feature.slope_at(xg)
        vm = _membrane(xp, v, slope, -ax, b)
        lengths.append(_quadrature(xp, vm))
        if m == n:
            # The grid may step over the apex; the membrane then passes under it.
            cut = max(feature.height - ref - float(np.interp(-ax, xp, vm)), 0.0)
    # Quadrature error from the half grid, plus the apex the grid may have missed.
    err = 2.0 * abs(lengths[0] - lengths[1]) + 2.0 * cut
    if err > max_error * b:
        raise MethodNotApplicable(
            METHOD,
            f"the quadrature has not converged on {n} points (estimated strain error "
            f"{err / b:.2g} > {max_error:.2g})",
        )
    return lengths[0], H, err
