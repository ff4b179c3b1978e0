"""The elastic level's method: the energy of a membrane with pretension and bending.

An extensible elastica in the thick corridor (the midline between the surface dilated
by t/2 and the finger eroded by t/2), of energy per unit of axial stiffness E*A

    U = 1/2 * Ln * eps**2 + 1/2 * (t**2 / 12) * integral(kappa**2 ds),
    eps = (1 + eps0) * L / L_rest - 1,  Ln = L_rest / (1 + eps0),

(stretching of the whole membrane, of natural length Ln, plus bending of a sheet of
thickness t: E*I / (E*A) = t**2 / 12). The indentation is imposed, so E cancels: only
t and the pretension eps0 matter, through the bending length l = t / sqrt(12 eps).
Bending can only lengthen the membrane, so the taut string in the same corridor is a
lower bound.

Numerically: the membrane's heights z_i on a grid of x over the part that can move
(the pieces the surface reaches, with a margin of a few bending lengths on the
finger's flats either side, where it lies on the finger along its face), bounded by
the corridor at each node, and U minimised with L-BFGS-B
(``scipy.optimize.minimize(..., bounds=...)``) for all positions at once (their
energies are independent, so one minimisation of their sum), started from the taut
string. Its error is estimated from the same minimisation on half the nodes (second
order) plus how far the polyline cuts through the corridor between nodes.

Where the answer need not be elastic, the elastic level (:mod:`.levels.elastic`)
leaves the taut answer: a position whose taut membrane keeps its rest shape is at rest
at every level, and where the taut string (C1 in the thick corridor, curvature
<= 2/t) is itself nearly in equilibrium, ``U(elastic) <= U(taut)`` bounds the
difference (:func:`taut_gap_bound`):

    dL_elastic - dL_taut <= Ln * (sqrt(eps_T**2 + 2 B_T / Ln) - eps0) - dL_taut,
    B_T <= (t**2 / 24) * turning * (2 / t)

(the taut string's bending energy over its wraps, radius >= t/2). Where that bound,
divided by the gauge, is within the tolerance, the thick level answers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ElasticResult", "elastic_batch", "elastic_rest_length", "taut_gap_bound"]


@dataclass(frozen=True)
class ElasticResult:
    length: np.ndarray  #: (k,) mm, the whole membrane's length, clamp to clamp
    bound: np.ndarray  #: (k,) strain, the estimated error
    shapes: list  #: (x, z) of each membrane over the clamps, mm (working frame)
    iterations: int


def _domain(scene) -> tuple[float, float, bool]:
    """The span (finger coordinates) where the membrane can move.

    And whether both its ends lie on the finger's flats (where it leaves along the
    finger's face).
    """
    live = [(ka, kb) for ka, kb, flat, on in scene.pieces if not (flat or on)]
    if not live:
        return scene.xa, scene.xb, True
    t = scene.thickness
    eps = max(scene.pretension, 1e-6)
    ell = t / math.sqrt(12.0 * eps)
    margin = 4.0 * ell + 2.0 * t
    a = max(live[0][0] - margin, scene.xa)
    b = min(live[-1][1] + margin, scene.xb)
    flat_a = a > scene.xa or _flat_at(scene, a, +1)
    flat_b = b < scene.xb or _flat_at(scene, b, -1)
    return a, b, flat_a and flat_b


def _flat_at(scene, x: float, side: int) -> bool:
    f = scene.finger
    h = 1e-6
    return abs(float(f.lower(x + side * h)) - float(f.lower(x))) < 1e-12


def _rest_outside(scene, a: float, b: float) -> float:
    """Length of the (taut) rest membrane outside [a, b], mm."""
    cum, rx = scene._rest_cum, scene.rest_x
    return float(scene.rest_length - (np.interp(b, rx, cum) - np.interp(a, rx, cum)))


def _nodes(scene, a: float, b: float) -> int:
    t = scene.thickness
    eps = max(scene.pretension, 1e-6)
    ell = t / math.sqrt(12.0 * eps)
    h = min(t / 20.0, ell / 20.0, (b - a) / 400.0)
    n = 2 * math.ceil((b - a) / h / 2)
    return int(np.clip(n, 400, 3000))


def _terms(z, x, l_out, ln, lr, eps0, k_bend):
    """Per problem (row): energy, and the pieces its gradient and Hessian are made of."""
    dx = np.diff(x, axis=1)
    dz = np.diff(z, axis=1)
    s = np.hypot(dx, dz)
    L = s.sum(axis=1) + l_out
    kap = (1.0 + eps0) / lr
    eps = kap * L - 1.0
    phi = np.arctan2(dz, dx)
    dphi = np.diff(phi, axis=1)  # at the interior nodes 1..n-1
    w = 0.5 * (s[:, 1:] + s[:, :-1])
    energy = 0.5 * ln * eps * eps + 0.5 * k_bend * (dphi * dphi / w).sum(axis=1)
    return energy, (dx, dz, s, kap, eps, dphi, w)


def _gradient(parts, ln, k_bend):
    dx, dz, s, kap, eps, dphi, w = parts
    k = dx.shape[0]
    d_ds = (ln * eps * kap)[:, None] * np.ones_like(s)
    g_phi = np.zeros_like(s)
    q = dphi / w
    g_phi[:, 1:] += k_bend * q
    g_phi[:, :-1] -= k_bend * q
    r = 0.25 * k_bend * dphi * dphi / (w * w)
    d_ds[:, 1:] -= r
    d_ds[:, :-1] -= r
    # ds/dz_{j+1} = dz/s, dphi/dz_{j+1} = dx/s^2 (and the negatives for z_j).
    g_seg = d_ds * dz / s + g_phi * dx / (s * s)
    grad = np.zeros((k, s.shape[1] + 1))
    grad[:, 1:] += g_seg
    grad[:, :-1] -= g_seg
    return grad


def _newton_step(parts, grad, free, ln, k_bend):
    """A Gauss-Newton step for every problem at once.

    The Hessian of the bending term (its Gauss-Newton part) is pentadiagonal and that
    of the length tridiagonal; problems are independent, so all of them together form
    one banded system (solved by Cholesky, scipy.linalg.solveh_banded), plus, per
    problem, the rank-one term of the stretching (Sherman-Morrison).
    """
    from scipy.linalg import solveh_banded

    dx, dz, s, kap, eps, _, w = parts
    k, n1 = grad.shape
    d0 = np.zeros((k, n1))
    d1 = np.zeros((k, n1))
    d2 = np.zeros((k, n1))
    a = (ln * np.maximum(eps, 0.0) * kap)[:, None] * dx * dx / (s**3)
    d0[:, :-1] += a
    d0[:, 1:] += a
    d1[:, :-1] -= a
    e = dx / (s * s)
    p, r = e[:, :-1], e[:, 1:]
    q = -(p + r)
    wt = k_bend / w
    d0[:, :-2] += wt * p * p
    d0[:, 1:-1] += wt * q * q
    d0[:, 2:] += wt * r * r
    d1[:, :-2] += wt * p * q
    d1[:, 1:-1] += wt * q * r
    d2[:, :-2] += wt * p * r
    c = dz / s
    v = np.zeros((k, n1))
    v[:, 1:] += c
    v[:, :-1] -= c
    coef = ln * kap * kap
    # Held variables (the fixed ends, and those the corridor holds): identity rows.
    held = ~free
    d0 = np.where(held, 1.0, d0 + 1e-14 * (1.0 + d0))
    d1 = np.where(held | np.roll(held, -1, axis=1), 0.0, d1)
    d2 = np.where(held | np.roll(held, -2, axis=1), 0.0, d2)
    d1[:, -1] = 0.0
    d2[:, -2:] = 0.0
    rhs = np.where(free, -grad, 0.0)
    vv = np.where(free, v, 0.0)
    m = k * n1
    ab = np.zeros((3, m))
    ab[2] = d0.ravel()
    ab[1, 1:] = d1.ravel()[:-1]
    ab[0, 2:] = d2.ravel()[:-2]
    sol = solveh_banded(ab, np.stack([rhs.ravel(), vv.ravel()], axis=1), check_finite=False)
    y = sol[:, 0].reshape(k, n1)
    wv = sol[:, 1].reshape(k, n1)
    num = coef * (vv * y).sum(axis=1)
    den = 1.0 + coef * (vv * wv).sum(axis=1)
    return y - (num / den)[:, None] * wv


def _minimise(x, lo, hi, z0, fixed, ln, lr, l_out, eps0, k_bend, max_iter=200):
    """The energy's minimum within the bounds: (z, iterations, converged).

    By projected Gauss-Newton with an active set and a backtracking line search per
    problem.
    """
    z = np.clip(z0, lo, hi)
    energy, parts = _terms(z, x, l_out, ln, lr, eps0, k_bend)
    done = np.zeros(z.shape[0], dtype=bool)
    scale = np.maximum(ln * max(eps0, 1e-3) ** 2, 1e-15)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is returned
        grad = _gradient(parts, ln, k_bend)
        slack = 1e-13 * (1.0 + np.abs(z))
        at_lo = (z <= lo + slack) & (grad > 0)
        at_hi = (z >= hi - slack) & (grad < 0)
        free = ~(fixed | at_lo | at_hi)
        pg = np.where(free, grad, 0.0)
        # Converged: no free direction lowers the energy by a noticeable amount.
        done |= np.abs(pg).max(axis=1) * (x[:, -1] - x[:, 0]) < 1e-13 * scale
        if done.all():
            break
        step = _newton_step(parts, grad, free, ln, k_bend)
        step[done] = 0.0
        alpha = np.ones(z.shape[0])
        accepted = done.copy()
        new_z = z.copy()
        new_e = energy.copy()
        new_parts = None
        for _ in range(40):
            trial = np.clip(z + alpha[:, None] * step, lo, hi)
            e_t, p_t = _terms(trial, x, l_out, ln, lr, eps0, k_bend)
            decrease = (grad * (trial - z)).sum(axis=1)
            ok = ~accepted & (e_t <= energy + 1e-4 * decrease + 1e-15 * scale)
            new_z[ok] = trial[ok]
            new_e[ok] = e_t[ok]
            accepted |= ok
            if accepted.all():
                new_parts = p_t if ok.all() else None
                break
            alpha = np.where(accepted, alpha, alpha * 0.5)
        stalled = ~accepted  # no decrease found: at the optimum to rounding
        done |= stalled | (np.abs(energy - new_e) <= 1e-15 * scale)
        z, energy = new_z, new_e
        parts = new_parts if new_parts is not None else _terms(z, x, l_out, ln, lr, eps0, k_bend)[1]
    return z, it, bool(done.all())


def _corridor(scene, x, u, H, surfaces):
    """Floor and ceiling at the nodes (no floor for the rest shape: ``surfaces`` None)."""
    from ._profile import _envelope

    ceil = scene.finger.lower(x - u[:, None]) + H[:, None]
    if surfaces is None:
        return np.full_like(ceil, -np.inf), ceil
    floor = np.empty_like(x)
    for p, (sx, sz) in enumerate(surfaces):
        floor[p] = _envelope(sx, sz, x[p], np.maximum)
    return np.minimum(floor, ceil), ceil


def _face_slopes(scene, a: float, b: float, h: float) -> tuple[float, float]:
    """The finger face's slope where the membrane comes in at a and b.

    From outside the moving span where the finger goes on (the flats the membrane
    lies on), else inside.
    """
    f = scene.finger
    fx0, fx1 = f.span
    if a - h >= fx0:
        sa = (float(f.lower(a)) - float(f.lower(a - h))) / h
    else:
        sa = (float(f.lower(a + h)) - float(f.lower(a))) / h
    if b + h <= fx1:
        sb = (float(f.lower(b + h)) - float(f.lower(b))) / h
    else:
        sb = (float(f.lower(b)) - float(f.lower(b - h))) / h
    return sa, sb


def _grid(a: float, b: float, n: int, u, guide, pins=None):
    """Nodes over [a, b] + u per position.

    Spaced evenly in a mix of x and the arc length of ``guide`` (the taut membrane,
    (x, z) per position), so steep and curved stretches get more of them, and x
    still strictly increases. Where the corridor
    closes (``pins``: the finger rides on the surface through the membrane) a node is
    put exactly there, since the membrane must pass through that point.
    """
    t = np.linspace(0.0, 1.0, n + 1)
    if guide is None:
        return (a + (b - a) * t)[None, :] + u[:, None]
    out = np.empty((u.size, n + 1))
    for p, (gx, gz) in enumerate(guide):
        lo, hi = a + u[p], b + u[p]
        q = np.unique(np.concatenate([gx[(gx > lo) & (gx < hi)], np.linspace(lo, hi, 4 * n)]))
        zq = np.interp(q, gx, gz)
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(q), np.diff(zq)))])
        mix = 0.5 * (q - lo) / (hi - lo) + 0.5 * arc / arc[-1]
        row = np.interp(t, mix, q)
        row[0], row[-1] = lo, hi
        if pins is not None:
            for xp in pins[p]:
                j = int(np.clip(np.searchsorted(row, xp), 3, n - 3))
                j = j if abs(row[j] - xp) <= abs(row[j - 1] - xp) else j - 1
                if row[j - 1] < xp < row[j + 1]:
                    row[j] = xp
        out[p] = row
    return out


def _run(scene, u, H, surfaces, a, b, n, warm, l_rest, guide=None, x=None, pins=None):
    """Minimise on n + 1 nodes over [a, b] (finger coordinates) for each position.

    The ends on the finger, leaving it along its face (the second and last-but-one
    nodes set by the face's slope there).
    """
    k = u.size
    f = scene.finger
    if x is None:
        x = _grid(a, b, n, u, guide, pins)
    lo, hi = _corridor(scene, x, u, H, surfaces)
    za = float(f.lower(a)) + H
    zb = float(f.lower(b)) + H
    sa, sb = _face_slopes(scene, a, b, 1e-6)
    z0 = warm(x)
    z0[:, 0], z0[:, -1] = za, zb
    z0[:, 1] = za + sa * (x[:, 1] - x[:, 0])
    z0[:, -2] = zb - sb * (x[:, -1] - x[:, -2])
    fixed = np.zeros((k, x.shape[1]), dtype=bool)
    fixed[:, [0, 1, -2, -1]] = True
    lo = np.where(fixed, z0, np.minimum(lo, hi))
    hi = np.where(fixed, z0, hi)
    eps0 = scene.pretension
    l_out = np.full(k, _rest_outside(scene, a, b))
    lr = np.full(k, l_rest)
    ln = lr / (1.0 + eps0)
    t = scene.thickness
    z, nit, _ = _minimise(x, lo, hi, z0, fixed, ln, lr, l_out, eps0, t * t / 12.0)
    length = np.hypot(np.diff(x, axis=1), np.diff(z, axis=1)).sum(axis=1) + l_out
    return x, z, length, lo, nit


def elastic_rest_length(scene) -> float:
    """The elastic membrane's total length with no surface (its own rest), mm; cached."""
    cache = scene._level_cache
    if "elastic_rest" not in cache:
        cache["elastic_rest"] = _rest_length(scene)
    return cache["elastic_rest"]


def _rest_length(scene) -> float:
    a, b, _ = _domain(scene)
    n = _nodes(scene, a, b)
    u = np.zeros(1)
    H = np.zeros(1)

    def warm(x):
        return np.interp(x, scene.rest_x, scene.rest_z)

    _, _, length, _, _ = _run(scene, u, H, None, a, b, n, warm, scene.rest_length)
    return float(length[0])


def elastic_batch(scene, shifts, lift, surfaces) -> ElasticResult:
    """The elastic membrane at each position, with its error estimate.

    ``surfaces`` holds each position's surface as vertices (x, z) (sunk where the
    placement sinks features), covering the clamps.
    """
    u = np.asarray(shifts, dtype=float)
    H = np.asarray(lift, dtype=float)
    a, b, _ = _domain(scene)
    n = _nodes(scene, a, b)
    l_rest = elastic_rest_length(scene)

    from ._profile import Profile

    guide, pins = [], []
    for p in range(u.size):
        sx, sz = surfaces[p]
        sp = Profile(sx, sz, "surface")
        px, pz, xs, floor, ceil = scene._exact_path(sp, float(u[p]), float(H[p]))
        guide.append((px, pz))
        pins.append(xs[ceil - floor < 1e-6 * (1.0 + np.abs(ceil))])

    def warm(x):
        return np.stack([np.interp(x[p], *guide[p]) for p in range(u.size)])

    x, z, length, _, nit = _run(
        scene, u, H, surfaces, a, b, n, warm, l_rest, guide=guide, pins=pins
    )
    # The same on every other node, and every fourth: how the answer converges.
    lengths = [length]
    for step in (2, 4):
        # The same construction on fewer nodes (a coarser grid of the same kind).
        xs = _grid(a, b, n // step, u, guide, pins)
        prev_x, prev_z = x, z

        def warm_sub(q, px=prev_x, pz=prev_z):
            return np.stack([np.interp(q[p], px[p], pz[p]) for p in range(u.size)])

        _, _, lk, _, _ = _run(scene, u, H, surfaces, a, b, xs.shape[1] - 1, warm_sub, l_rest, x=xs)
        lengths.append(lk)
    # Near contacts the answer converges at about first order in the node spacing
    # (measured; the obstacle problem's solution is only C^{1,1}), not always
    # monotonically: from the ratio of the last two differences the fine grid's error
    # is d1 * rho / (1 - rho) (d1 for first order, d1 / 3 for second); never taken
    # as less than d1, or than half the coarser difference (first order from there),
    # and doubled.
    d1 = np.abs(lengths[0] - lengths[1])
    d2 = np.abs(lengths[1] - lengths[2])
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = np.clip(np.where(d2 > 0, d1 / d2, 0.5), 0.25, 0.9)
    err = 2.0 * np.maximum(np.maximum(d1 * rho / (1.0 - rho), d1), d2 / 2.0)
    # Plus the cut through the floor between nodes (the polyline raised by it is
    # feasible).
    cut = np.zeros(u.size)
    f = scene.finger
    for p, (sx, sz) in enumerate(surfaces):
        inside = (sx > x[p, 0]) & (sx < x[p, -1])
        if inside.any():
            cut[p] = max(float((sz[inside] - np.interp(sx[inside], x[p], z[p])).max()), 0.0)
        fx = f.x + u[p]
        inside = (fx > x[p, 0]) & (fx < x[p, -1])
        if inside.any():
            over = np.interp(fx[inside], x[p], z[p]) - (f.lower(f.x[inside]) + H[p])
            cut[p] = max(cut[p], float(over.max()))
    bound = (err + 2.0 * cut) / scene.gauge + 1e-12
    shapes = []
    for p in range(u.size):
        rx = scene.rest_x + u[p]
        rz = scene.rest_z + H[p]
        left = rx < x[p, 0]
        right = rx > x[p, -1]
        shapes.append(
            (
                np.concatenate([rx[left], x[p], rx[right]]),
                np.concatenate([rz[left], z[p], rz[right]]),
            )
        )
    return ElasticResult(length, bound, shapes, nit)


def taut_gap_bound(scene, d_taut, turning) -> np.ndarray:
    """Upper bound (mm) on the elastic elongation's excess over the taut one.

    From U(elastic) <= U(taut) (see the module's docstring); inf where the taut
    string does not leave the moving span along the finger's face.
    """
    _, _, both_flat = _domain(scene)
    if not both_flat:
        return np.full(np.shape(d_taut), np.inf)
    t, eps0 = scene.thickness, scene.pretension
    lr = scene.rest_length
    ln = lr / (1.0 + eps0)
    eps_t = eps0 + (1.0 + eps0) * d_taut / lr
    b_t = (t * t / 24.0) * turning * (2.0 / t)
    return np.maximum((np.sqrt(eps_t * eps_t + 2.0 * b_t / ln) - eps0) * ln - d_taut, 0.0)
