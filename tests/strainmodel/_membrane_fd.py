"""An independent solver of the sheet level's membrane, for the tests.

The same energy as ``strainmodel._sheet`` (1/2 integral of w_x^2 + r w_y^2 over the
sheet, held at the finger along two clamp lines, free along the other two edges,
between the surface below and the finger above), written another way: finite
differences on a uniform grid (the five-point stencil, built by hand, with half
weights on the free edges), the obstacles at the nodes, and the bounded minimisation
left to scipy's L-BFGS-B; the strips' lengths summed by hand. Two grids give the
continuum answer by Richardson's extrapolation (second order) and its own error.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.optimize import minimize


def energy_matrix(nx: int, ny: int, hx: float, hy: float, ratio: float) -> sparse.csr_matrix:
    """1/2 w^T K w: sum over x-edges (dw/hx)^2 hx hy plus r times over y-edges, each
    edge weighted by the share of the sheet it stands for (half on a boundary)."""

    def diff(n, h):
        return sparse.diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n)) / h

    def edge_weights(n):
        wgt = np.ones(n)
        wgt[[0, -1]] = 0.5
        return sparse.diags(wgt)

    dx, dy = diff(nx, hx), diff(ny, hy)
    ix, iy = sparse.identity(nx), sparse.identity(ny)
    gx = sparse.kron(iy, dx)  # x-edges, row by row
    gy = sparse.kron(dy, ix)
    wx = sparse.kron(edge_weights(ny), sparse.identity(nx - 1)) * hx * hy
    wy = sparse.kron(sparse.identity(ny - 1), edge_weights(nx)) * hx * hy
    return (gx.T @ wx @ gx + ratio * gy.T @ wy @ gy).tocsr()


def solve(lo, hi, held, hx, hy, ratio):
    """The minimiser on the grid (ny, nx): w = hi where ``held``, lo <= w <= hi."""
    ny, nx = lo.shape
    K = energy_matrix(nx, ny, hx, hy, ratio)
    free = ~held.ravel()
    w0 = np.where(held, hi, np.clip(np.minimum(hi, hi[:, :1]), lo, hi)).ravel()
    Kff = K[free][:, free]
    b = -(K[free][:, ~free] @ w0[~free])
    scale = np.abs(b).max() + 1.0

    def f(v):
        g = Kff @ v
        return (0.5 * v @ g - b @ v) / scale, (g - b) / scale

    bounds = list(zip(lo.ravel()[free], hi.ravel()[free], strict=True))
    res = minimize(
        f,
        w0[free],
        jac=True,
        method="L-BFGS-B",
        bounds=bounds,
        options={"maxiter": 200000, "maxcor": 30, "ftol": 1e-16, "gtol": 1e-13},
    )
    w = w0.copy()
    w[free] = res.x
    return w.reshape(ny, nx)


def strip_length(w, xs, ys, a, b):
    """The length along x averaged over y in [a, b] (the trapezoidal rule over rows),
    or on the row at a where a == b."""
    seg = np.sqrt(np.diff(xs)[None, :] ** 2 + np.diff(w, axis=1) ** 2).sum(axis=1)
    if b <= a:
        return float(np.interp(a, ys, seg))
    m = (ys >= a - 1e-12) & (ys <= b + 1e-12)
    return float(np.trapezoid(seg[m], ys[m]) / (b - a))
