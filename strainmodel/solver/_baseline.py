"""The baseline a user would write: membrane heights on a grid, length minimised by scipy.

The membrane is sampled at N equally spaced x between the clamps, each height
bounded by the surface below and the finger above, and the polyline's length is
minimised with L-BFGS-B (``scipy.optimize.minimize(..., bounds=...)``) from the
clamp chord. It knows nothing of the geometry, so it is slow and only as exact as
its grid; it is here to chart against.
"""

from __future__ import annotations

import numpy as np

from .._errors import MethodNotApplicable

__all__ = ["grid_length"]

METHOD = "grid"


def _solve(xs, lo, hi, za, zb) -> tuple[float, np.ndarray]:
    from scipy.optimize import minimize  # only the baseline needs scipy: keep imports light

    dx = np.diff(xs)
    z0 = np.clip(np.interp(xs[1:-1], [xs[0], xs[-1]], [za, zb]), lo, hi)

    def length(m):
        z = np.concatenate([[za], m, [zb]])
        dz = np.diff(z)
        seg = np.hypot(dx, dz)
        g = dz / seg
        return seg.sum(), g[:-1] - g[1:]

    res = minimize(
        length,
        z0,
        jac=True,
        method="L-BFGS-B",
        bounds=list(zip(lo, hi, strict=True)),
        options={"maxiter": 20000, "ftol": 1e-15, "gtol": 1e-12, "maxfun": 100000},
    )
    if not res.success and "ABNORMAL" not in str(res.message):
        raise MethodNotApplicable(METHOD, f"the optimiser stopped: {res.message}")
    return float(res.fun), np.concatenate([[za], res.x, [zb]])


def grid_length(floor, ceil, xa, za, xb, zb, n: int) -> tuple[float, np.ndarray, np.ndarray]:
    """Length (mm) of the grid membrane and its vertices (x, z), mm.

    ``floor`` and ``ceil`` are callables giving the corridor's bottom and top at x.
    The grid only sees the corridor at its points, so the answer is a relaxation:
    never longer than the true membrane (up to the optimiser's slack), and shorter
    by at most about twice the height by which it cuts through the true surface.
    """
    xs = np.linspace(xa, xb, n)
    lo = floor(xs[1:-1])
    hi = np.maximum(ceil(xs[1:-1]), lo)
    length, z = _solve(xs, lo, hi, za, zb)
    return length, xs, z
