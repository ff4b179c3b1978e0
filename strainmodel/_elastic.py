"""The elastic level's method: the energy of a membrane with pretension and bending.

An extensible elastica in the thick corridor (the midline between the surface dilated
by t/2 and the finger eroded by t/2), of energy per unit of axial stiffness E*A

    U = 1/2 * Ln * eps**2 + 1/2 * (t**2 / 12) * integral(kappa**2 ds),
    eps = (1 + eps0) * L / L_rest - 1,  Ln = L_rest / (1 + eps0),

(stretching of the whole membrane, of natural length Ln, plus bending of a sheet of
thickness t: E*I / (E*A) = t**2 / 12). The indentation is imposed, so E cancels: only
t and the pretension eps0 matter, through the bending length ell = t / sqrt(12 eps).
Bending can only lengthen the membrane, so the taut string in the same corridor is a
lower bound.

The membrane is solved from where the finger's first flat begins to where its last
ends (beyond, it lies on the finger as at rest), leaving them along them. Where the
corridor closes (the finger riding on the surface through the membrane), both
obstacles touch, so the membrane passes that point along their common tangent: a
clamp, held exactly (a node there, its turning split into two half-cells against the
tangent's direction). Without that, a grid converges only at first order there and
an estimate from two grids is not to be believed.

Numerically: the heights z_i on a grid of x per position, bounded by the corridor at
each node, the discrete energy (segments' lengths, and each node's turning squared
over its dual cell) minimised by projected Newton (its Hessian banded, convexified
node by node, the stretching's rank-one part by Sherman-Morrison; all positions at
once). First on a coarse grid, to find where contacts begin and end; then on grids
graded to 1/8 of the spacing there (every fourth node, every other, all: each started
from the one before). The error is estimated from the two finest (1.5 times their
difference, or a quarter of the next difference if larger) plus how far the polyline
cuts into the corridor between nodes; positions above their target are solved again
at half the spacing. Curves are sampled for it at :data:`SAMPLING` (a coarse
polygon's corners are kinks to a bending membrane).

Whether a position needs it (:func:`bending_estimate`): a kink of turning dtheta in
the taut string costs a tensioned beam about ell * dtheta^2 / 8 of extra length; so
BENDING * ell * K / gauge, with K the kinks' windowed sum (:func:`kinks`), estimates
what bending adds (measured on the SI's scenes: never below it).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ._offset import erode_ceiling
from ._profile import Profile, _envelope

__all__ = [
    "ElasticResult",
    "bending_estimate",
    "elastic_batch",
    "elastic_rest_length",
    "elastic_target",
    "eroded_finger",
    "exact_estimate",
    "fine_view",
]


@dataclass(frozen=True)
class ElasticResult:
    length: np.ndarray  #: (k,) mm, the whole membrane's length, clamp to clamp
    bound: np.ndarray  #: (k,) strain, the estimated error
    shapes: list  #: (x, z) of each membrane over the clamps, mm (working frame)
    iterations: int


def _rest_outside(scene, a: float, b: float) -> float:
    """Length of the (taut) rest membrane outside [a, b], mm."""
    cum, rx = scene.rest_cum, scene.rest_x
    return float(scene.rest_length - (np.interp(b, rx, cum) - np.interp(a, rx, cum)))


def _segments(z, x):
    dx = np.diff(x, axis=1)
    dz = np.diff(z, axis=1)
    return dx, dz, np.hypot(dx, dz)


def _terms(z, x, l_out, ln, lr, eps0, k_bend, clamp):
    """Per problem (row): the energy, and the quantities its derivatives are made of.

    ``clamp``: (mask over the nodes, angle) where the corridor pins the membrane's
    direction (:func:`_pins`); there a node's turning is split into its two halves, from
    the left segment to that angle over half the left segment and from it to the right
    one over half the right (a clamp on either side).
    """
    dx, dz, s = _segments(z, x)
    L = s.sum(axis=1) + l_out
    kap = (1.0 + eps0) / lr
    eps = kap * L - 1.0
    phi = np.arctan2(dz, dx)
    dphi = np.diff(phi, axis=1)  # the turning at the interior nodes
    w = 0.5 * (s[:, 1:] + s[:, :-1])
    bend = dphi * dphi / w
    # The clamps' nodes (few: each interior node j + 1 of row i, as indices (i, j)).
    pin = np.nonzero(clamp[0][:, 1:-1])
    theta = clamp[1][:, 1:-1][pin]
    left = theta - phi[:, :-1][pin]
    right = phi[:, 1:][pin] - theta
    bend[pin] = 2.0 * left * left / s[:, :-1][pin] + 2.0 * right * right / s[:, 1:][pin]
    energy = 0.5 * ln * eps * eps + 0.5 * k_bend * bend.sum(axis=1)
    return energy, (dx, dz, s, kap, eps, dphi, w, pin, left, right)


def _derivatives(parts, ln, k_bend):
    """The energy's gradient in z and its Hessian as bands, convexified node by node.

    In the segments' rises y_j = z_{j+1} - z_j each interior node's bending term
    depends on its two segments only: its exact 2 x 2 Hessian, with its negative
    eigenvalue (if any) set to zero, makes the bending part tridiagonal and positive
    semi-definite in y, so pentadiagonal in z; stretching adds a diagonal in y (the
    length's curvature times the tension, >= 0) and a rank-one term (returned apart,
    for Sherman-Morrison). (Without the convexifying, Gauss-Newton's linear convergence
    took 3-5 times the iterations.)
    """
    dx, dz, s, kap, eps, dphi, w, pin, left, right = parts
    e = dx / (s * s)  # dphi_j / dy_j
    f = -2.0 * dx * dz / (s**4)  # its derivative
    c = dz / s  # ds_j / dy_j
    a = dx * dx / (s**3)  # its derivative
    kb = 0.5 * k_bend
    eL, eR, cL, cR = -e[:, :-1], e[:, 1:], 0.5 * c[:, :-1], 0.5 * c[:, 1:]
    iw = 1.0 / w
    d2 = dphi * dphi
    gL = kb * (2.0 * dphi * eL * iw - d2 * cL * iw * iw)
    gR = kb * (2.0 * dphi * eR * iw - d2 * cR * iw * iw)
    hLL = kb * (
        2 * eL * eL * iw
        - 2 * dphi * f[:, :-1] * iw
        - 4 * dphi * eL * cL * iw**2
        - d2 * 0.5 * a[:, :-1] * iw**2
        + 2 * d2 * cL * cL * iw**3
    )
    hRR = kb * (
        2 * eR * eR * iw
        + 2 * dphi * f[:, 1:] * iw
        - 4 * dphi * eR * cR * iw**2
        - d2 * 0.5 * a[:, 1:] * iw**2
        + 2 * d2 * cR * cR * iw**3
    )
    hLR = kb * (
        2 * eL * eR * iw - 2 * dphi * (eL * cR + cL * eR) * iw**2 + 2 * d2 * cL * cR * iw**3
    )
    # Their negative eigenvalue removed: H - min(lam, 0) v v^T.
    half = 0.5 * (hLL - hRR)
    root = np.sqrt(half * half + hLR * hLR)
    lam = 0.5 * (hLL + hRR) - root
    neg = lam < 0
    if neg.any():
        vx = np.where(half > 0, hLR, lam - hRR)  # an eigenvector of lam, stable either way
        vy = np.where(half > 0, lam - hLL, hLR)
        nv = vx * vx + vy * vy
        nv = np.where(nv > 0, nv, 1.0)
        cut = np.where(neg, lam, 0.0) / nv
        hLL = hLL - cut * vx * vx
        hRR = hRR - cut * vy * vy
        hLR = hLR - cut * vx * vy
        both = lam + 2.0 * root < 0  # the larger one negative too: nothing kept
        hLL = np.where(both, 0.0, hLL)
        hRR = np.where(both, 0.0, hRR)
        hLR = np.where(both, 0.0, hLR)
    if pin[0].size:  # a clamp's two halves, one segment each (2 A^2 / s)

        def piece(A, dA, ddA, sj, ds, dds):
            g = 4 * A * dA / sj - 2 * A * A * ds / sj**2
            h = (
                4 * dA * dA / sj
                + 4 * A * ddA / sj
                - 8 * A * dA * ds / sj**2
                - 2 * A * A * dds / sj**2
                + 4 * A * A * ds * ds / sj**3
            )
            return kb * g, kb * np.maximum(h, 0.0)

        i, j = pin
        gL[pin], hLL[pin] = piece(left, -e[i, j], -f[i, j], s[i, j], c[i, j], a[i, j])
        k = j + 1
        gR[pin], hRR[pin] = piece(right, e[i, k], f[i, k], s[i, k], c[i, k], a[i, k])
        hLR[pin] = 0.0
    tension = ln * eps * kap  # dU/dL
    g_seg = tension[:, None] * c
    g_seg[:, :-1] += gL
    g_seg[:, 1:] += gR
    S0 = np.maximum(tension, 0.0)[:, None] * a
    S0[:, :-1] += hLL
    S0[:, 1:] += hRR
    S1 = hLR  # between segment j and j + 1 (j = 0..n-2)
    k, n = s.shape
    grad = np.zeros((k, n + 1))
    grad[:, 1:] += g_seg
    grad[:, :-1] -= g_seg
    d0 = np.zeros((k, n + 1))
    d1 = np.zeros((k, n + 1))
    dd2 = np.zeros((k, n + 1))
    d0[:, :-1] += S0
    d0[:, 1:] += S0
    d1[:, :-1] -= S0
    d0[:, 1:-1] -= 2.0 * S1
    d1[:, 1:-1] += S1  # (j + 1, j + 2)
    d1[:, :-2] += S1  # (j, j + 1)
    dd2[:, :-2] -= S1  # (j, j + 2)
    v = np.zeros((k, n + 1))
    v[:, 1:] += c
    v[:, :-1] -= c
    return grad, (d0, d1, dd2), v, ln * kap * kap


def _newton_step(grad, bands, v, coef, free):
    """The Newton step on the free variables, every problem at once.

    Problems are independent, so all of them together form one banded system (solved
    by Cholesky, scipy.linalg.solveh_banded), plus, per problem, the rank-one term of
    the stretching (Sherman-Morrison).
    """
    from scipy.linalg import solveh_banded

    d0, d1, d2 = bands
    k, n1 = grad.shape
    held = ~free
    d0 = np.where(held, 1.0, d0 + 1e-14 * (1.0 + np.abs(d0)))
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


#: a minimisation ends where the next step promises to lower the energy by no more than
#: this fraction of its scale (Newton's decrement: as it converges, what is left to gain
#: is about as small), ...
DECREMENT_STOP = 1e-14
#: ... or, once that is below a millionth, where the step would change the length by no
#: more than this strain (times the gauge): the length converges superlinearly (measured:
#: by 20-50 times a step there), so what is left of it is smaller still
LENGTH_STOP = 1e-10


def _minimise(x, lo, hi, z0, fixed, ln, lr, l_out, eps0, k_bend, clamp, l_tol, max_iter=None):
    """The energy's minimum within the bounds: (z, iterations, converged per problem).

    At most ``max_iter`` iterations (default: 300, or the nodes' count if more: a
    contact released a node an iteration can need about as many).

    By projected Newton (Bertsekas 1982): the bounds a node sits on, or is within a
    shrinking epsilon of, with the gradient pushing into them are held, a Newton step
    (:func:`_derivatives`, :func:`_newton_step`) is taken on the rest, projected back
    into the corridor, with a backtracking line search per problem. Each iteration
    works on the problems not yet converged only, each trial of the line search on
    those not yet accepted. Done at :data:`DECREMENT_STOP`, or where a step would change
    the length by at most ``l_tol`` (mm; :data:`LENGTH_STOP`).
    """
    z = np.clip(z0, lo, hi)
    k = z.shape[0]
    if max_iter is None:
        max_iter = max(300, z.shape[1])
    mask, theta = clamp
    energy, _ = _terms(z, x, l_out, ln, lr, eps0, k_bend, clamp)
    scale = np.maximum(ln * max(eps0, 1e-3) ** 2, 1e-15)
    todo = np.arange(k)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is returned
        r = todo
        xr, zr, lor, hir, fr = x[r], z[r], lo[r], hi[r], fixed[r]
        cr = (mask[r], theta[r])
        _, parts = _terms(zr, xr, l_out[r], ln[r], lr[r], eps0, k_bend, cr)
        grad, bands, v, coef = _derivatives(parts, ln[r], k_bend)
        diag = np.maximum(bands[0] + coef[:, None] * v * v, 1e-300)
        proj = np.clip(zr - grad / diag, lor, hir) - zr
        proj[fr] = 0.0
        eps_act = np.minimum(1e-4, np.abs(proj).max(axis=1))[:, None]
        slack = 1e-13 * (1.0 + np.abs(zr))
        at_lo = (zr <= lor + np.maximum(eps_act, slack)) & (grad > 0)
        at_hi = (zr >= hir - np.maximum(eps_act, slack)) & (grad < 0)
        on_lo = (zr <= lor + slack) & (grad > 0)
        on_hi = (zr >= hir - slack) & (grad < 0)
        pg = np.where(fr | on_lo | on_hi, 0.0, grad)
        # Converged: no free direction lowers the energy by a noticeable amount.
        conv = np.abs(pg).max(axis=1) * (xr[:, -1] - xr[:, 0]) < 1e-13 * scale[r]
        near = (at_lo | at_hi) & ~fr
        step = _newton_step(grad, bands, v, coef, ~(fr | near))
        step = np.where(near, -grad / diag, step)  # those: towards their bound
        # Or the step itself promises too little to be worth taking (Newton's decrement:
        # where it converges, the energy left to gain is about as small).
        full = np.clip(zr + step, lor, hir) - zr
        pred = -(grad * full).sum(axis=1)
        dL = np.abs((v * full).sum(axis=1))
        conv |= (pred <= DECREMENT_STOP * scale[r]) | ((dL <= l_tol) & (pred <= 1e-6 * scale[r]))
        alpha = np.ones(r.size)
        pending = np.flatnonzero(~conv)  # rows of r still searching
        new_e = energy[r].copy()
        moved = np.zeros(r.size, dtype=bool)
        for _ in range(40):
            if pending.size == 0:
                break
            q = r[pending]
            trial = np.clip(
                zr[pending] + alpha[pending, None] * step[pending], lor[pending], hir[pending]
            )
            e_t, _ = _terms(trial, x[q], l_out[q], ln[q], lr[q], eps0, k_bend, (mask[q], theta[q]))
            decrease = (grad[pending] * (trial - zr[pending])).sum(axis=1)
            ok = e_t <= energy[q] + 1e-4 * decrease + 1e-15 * scale[q]
            acc = pending[ok]
            z[r[acc]] = trial[ok]
            new_e[acc] = e_t[ok]
            moved[acc] = True
            pending = pending[~ok]
            alpha[pending] *= 0.5
        # No decrease found (at the optimum to rounding), or none worth another step.
        stalled = ~conv & ~moved
        tiny = moved & (np.abs(energy[r] - new_e) <= 1e-15 * scale[r])
        energy[r] = new_e
        todo = r[~(conv | stalled | tiny)]
        if todo.size == 0:
            break
    converged = np.ones(k, dtype=bool)
    converged[todo] = False
    return z, it, converged


def _corridor(scene, x, u, H, surfaces):
    """Floor and ceiling at the nodes (no floor for the rest shape: ``surfaces`` None)."""
    ceil = scene.finger.lower(x - u[:, None]) + H[:, None]
    if surfaces is None:
        return np.full_like(ceil, -np.inf), ceil
    floor = np.empty_like(x)
    groups: dict = {}  # the positions sharing a surface (as they mostly do): at once
    for p, (sx, _) in enumerate(surfaces):
        groups.setdefault(id(sx), []).append(p)
    for rows in groups.values():
        sx, sz = surfaces[rows[0]]
        floor[rows] = _envelope(sx, sz, x[rows], np.maximum)
    return np.minimum(floor, ceil), ceil


def _face_slopes(scene, a: float, b: float, h: float) -> tuple[float, float]:
    """The finger face's slope where the membrane comes in at a and b.

    Read on the flat the membrane lies along there: outside the moving span where the
    finger goes on flat (a clamp on a flat face), inside where it ends beyond (its end
    rounded: the sampled rounding's first chord, read before, set the membrane's second
    node 1e-4 mm into the plate).
    """
    f = scene.finger
    fx0, fx1 = f.span

    def slope(x0, x1):
        return (float(f.lower(x1)) - float(f.lower(x0))) / h

    sa_in, sb_in = slope(a, a + h), slope(b - h, b)
    sa = min(sa_in, slope(a - h, a), key=abs) if a - h >= fx0 else sa_in
    sb = min(sb_in, slope(b, b + h), key=abs) if b + h <= fx1 else sb_in
    return sa, sb


def _domain(scene) -> tuple[float, float, bool]:
    """The span (finger coordinates) the membrane is solved over, and whether it holds.

    Out from what the surface can reach (the pieces the membrane spans off the finger at
    rest, or else those it wraps, such as a bump, the finger's end roundings apart)
    along the finger's flat bottom either side (beyond, the membrane lies on the finger
    as at rest, leaving its flats along them): read off the finger's vertices, so that it
    does not depend on how finely the pieces were cut. False where there is no flat
    beside them on a side (a V, a round finger): the energy is then not minimised (the
    membrane's ends would be clamped on a steep face, which this grid of heights cannot
    take).
    """
    key = ("domain", id(scene.finger), scene.xa, scene.xb)  # (per position: once)
    if key not in scene.level_cache:
        scene.level_cache[key] = (_span(scene), scene.finger)  # (the finger kept: its id)
    return scene.level_cache[key][0]


def _span(scene) -> tuple[float, float, bool]:
    live = [(ka, kb) for ka, kb, flat, on in scene.pieces if not (flat or on)]
    if not live:  # a bump and the like: what the membrane wraps at rest
        live = [
            (ka, kb)
            for ka, kb, flat, on in scene.pieces
            if not flat and ka > scene.xa + 1e-9 and kb < scene.xb - 1e-9
        ]
    if not live:
        return scene.xa, scene.xb, False
    a = _flat_run(scene, live[0][0], -1)
    b = _flat_run(scene, live[-1][1], +1)
    if a is None or b is None:
        return scene.xa, scene.xb, False
    return a, b, True


def _flat_run(scene, x0: float, side: int) -> float | None:
    """Where the finger's flat bottom beside ``x0`` (toward ``side``) ends, or None.

    Flat: its vertices at one height (to 1e-9 mm) for at least a bending length, or up
    to a clamp on a flat face.
    """
    f = scene.finger
    h = 1e-9
    z0 = float(f.lower(x0 + side * 1e-6))
    if side < 0:
        xs = f.x[f.x < x0][::-1]
    else:
        xs = f.x[f.x > x0]
    zs = f.lower(xs)
    off = np.flatnonzero(np.abs(zs - z0) > h)
    end = (
        xs[off[0] - 1] if off.size and off[0] > 0 else (xs[-1] if xs.size and not off.size else x0)
    )
    end = float(np.clip(end, scene.xa, scene.xb))
    if end in (scene.xa, scene.xb):  # up to a clamp: it holds the membrane along the flat
        if abs(end - x0) > 1e-9:
            return end
        # what the membrane spans starts at the clamp (clamps at a notch's corners):
        # held along the face beyond it, if flat
        d = 1e-6
        x0f, x1f = f.span
        beyond = end + side * d
        if not x0f <= beyond <= x1f:  # the finger ends there: nothing to be held along
            return None
        flat = abs(float(f.lower(beyond)) - float(f.lower(end))) < 1e-9
        return end if flat else None
    if abs(end - x0) < _bending_length(scene):
        return None
    return end


def _bending_length(scene) -> float:
    """The bending length t / sqrt(12 eps0), mm: over what bending rounds corners."""
    return scene.thickness / math.sqrt(12.0 * max(scene.pretension, 1e-6))


#: mm: a closed run shorter than this is one point of contact (a tangency), not a flat
PIN_RUN = 0.01


def _pins(xs, floor, ceil, surface, scene, u, H):
    """Where the corridor closes on the membrane: the points, directions, stretches.

    The points (mm), the membrane's direction at each (radians), and the stretches it
    is closed over ((x0, x1), mm).
    Both obstacles touch there (the finger riding on the surface through the membrane),
    so the membrane passes through that point along their common tangent: a clamp. A
    closed stretch (the finger's flat on a flat) clamps at both its ends; one shorter
    than :data:`PIN_RUN` (a tangency, closed over a few micrometres where the floor is
    clipped to the ceiling) at its narrowest point, whatever the grid (at the run's
    middle instead, a grid a quarter as fine moved the answer by 3e-5 strain).
    """
    gap = ceil - floor
    closed = gap < 1e-6 * (1.0 + np.abs(ceil))
    edges = np.diff(np.concatenate([[0], closed.view(np.int8), [0]]))
    out = []
    stretches = []
    for k, j in zip(np.flatnonzero(edges > 0), np.flatnonzero(edges < 0) - 1, strict=True):
        if xs[j] - xs[k] < PIN_RUN:  # a tangency: where it first closes fully
            out.append(float(xs[k + int(np.argmin(gap[k : j + 1]))]))
        else:
            out.extend([float(xs[k]), float(xs[j])])
            stretches.append((float(xs[k]), float(xs[j])))
    if not out:
        return np.zeros(0), np.zeros(0), stretches
    xp = np.array(out)
    sx, sz = surface
    f = scene.finger

    def shut(q):  # whether the corridor is closed at q (the floor clipped to the ceiling)
        top = f.lower(q - u) + H
        return top - _envelope(sx, sz, q, np.maximum) < 1e-6 * (1.0 + np.abs(top))

    # The direction: at a tangency, the two obstacles' common tangent, each read across
    # the point; at a closed stretch's end (a flat on a flat, however few vertices show
    # it), the stretch's own, read inside it: across the end, the side that opens (a
    # notch's corner arc, sampled) tilted the membrane leaving a flat by 1e-3 rad.
    reach = 0.5 * PIN_RUN  # (a tangency's closure is far shorter: curvatures apart)
    left, right = shut(xp - reach), shut(xp + reach)
    d = 1e-5
    x0 = np.where(right & ~left, xp, xp - d)
    x1 = np.where(left & ~right, xp, xp + d)
    fl = (_envelope(sx, sz, x1, np.maximum) - _envelope(sx, sz, x0, np.maximum)) / (x1 - x0)
    ce = (f.lower(x1 - u) - f.lower(x0 - u)) / (x1 - x0)
    return xp, np.arctan(0.5 * (fl + ce)), stretches


#: points the grids' spacing is laid out on, over the span
DENSITY_POINTS = 4097


def _node_counts(a, b, events, closed, h_fine, h_coarse, growth):
    """Each position's spacing over [a, b], integrated: (q, cum), (DENSITY_POINTS,), (k, ...).

    h(x) = min(h_coarse, h_fine + growth * distance to the nearest of its ``events``)
    (a smooth grading keeps the differences second order); over its ``closed``
    stretches ((x0, x1)), where the corridor holds the membrane, 8 h_coarse. ``cum``:
    the integral of 1 / h from a, the nodes a grid needs so far.
    """
    q = np.linspace(a, b, DENSITY_POINTS)
    k = len(events)
    d = np.full((k, q.size), np.inf)
    width = max((np.size(ev) for ev in events), default=0)
    pad = np.full((k, width), np.inf)
    for p, ev in enumerate(events):
        pad[p, : np.size(ev)] = ev
    for j in range(width):
        np.minimum(d, np.abs(q[None, :] - pad[:, j, None]), out=d)
    cap = np.full((k, q.size), h_coarse)
    for p, held in enumerate(closed):
        for x0, x1 in held:  # the membrane held there: nothing to resolve
            cap[p, (q > x0 + 4 * h_coarse) & (q < x1 - 4 * h_coarse)] = 8 * h_coarse
    rho = 1.0 / np.minimum(cap, h_fine + growth * d)
    cum = np.zeros((k, q.size))
    np.cumsum(0.5 * (rho[:, 1:] + rho[:, :-1]) * np.diff(q), axis=1, out=cum[:, 1:])
    return q, cum


def _snap(row, xp):
    """``row`` with a node moved onto each pin (the nearest free one; not the ends')."""
    taken = {0, 1, row.size - 2, row.size - 1}
    for x in np.sort(xp):
        order = np.argsort(np.abs(row - x))
        for j in order[:3]:
            j = int(j)
            if j not in taken and row[j - 1] < x < row[j + 1]:
                row[j] = x
                taken.add(j)
                break
    return row


def _density(u, events, pins):
    """Each position's events and held stretches, in finger coordinates (for the grids)."""
    evs, held = [], []
    for p in range(u.size):
        xp, _, closed = pins[p]
        evs.append(np.concatenate([events[p], xp]) - u[p])
        held.append([(x0 - u[p], x1 - u[p]) for x0, x1 in closed])
    return evs, held


def _grid_sizes(a, b, u, events, pins, h_fine, h_coarse, growth=0.15) -> np.ndarray:
    """The segments each position's fine grid needs (:func:`_grids`), halved."""
    _, cum = _node_counts(a, b, *_density(u, events, pins), 2 * h_fine, 2 * h_coarse, growth)
    return np.maximum(np.ceil(cum[:, -1]).astype(int), 8)


def _grids(a, b, u, events, pins, h_fine, h_coarse, growth=0.15, n=None):
    """The fine grid per position (k, n + 1), n a multiple of four.

    Every other node of it (the coarse grid of the error estimate) and every fourth are
    grids of the same kind, and all hold a node at each pin. Every position gets the
    same number of segments: ``n`` halved if given, else the most any needs. The nodes
    are spread by equidistributing 1 / h (:func:`_node_counts`).
    """
    q, cum = _node_counts(a, b, *_density(u, events, pins), 2 * h_fine, 2 * h_coarse, growth)
    if n is None:
        n = int(np.maximum(np.ceil(cum[:, -1]), 8).max())
    n += n % 2  # (so that every fourth node is a grid too)
    out = np.empty((u.size, 2 * n + 1))
    for p in range(u.size):
        half = np.interp(np.linspace(0.0, cum[p, -1], n + 1), cum[p], q)
        half = _snap(half + u[p], pins[p][0])
        out[p, ::2] = half
        out[p, 1::2] = 0.5 * (half[1:] + half[:-1])
    return out


def _events(x, z, lo, hi):
    """Where a solution's contact with floor or ceiling begins or ends, per problem."""
    d = 1e-9 * (1.0 + np.abs(z))
    out = []
    for p in range(z.shape[0]):
        xs = []
        for side in (z[p] - lo[p] < d[p], hi[p] - z[p] < d[p]):
            change = np.flatnonzero(side[1:] != side[:-1])
            xs.append(0.5 * (x[p, change] + x[p, change + 1]))
        out.append(np.concatenate(xs))
    return out


def _run(scene, u, H, surfaces, a, b, x, warm, l_rest, pins=None):
    """Minimise on the nodes ``x`` (k, n + 1) over [a, b] + u for each position.

    The ends on the finger, leaving it along its face (the second and last-but-one
    nodes set by the face's slope there); at each pin ((x, angle) per position) the node
    there is held and the membrane's direction clamped.
    """
    k, n1 = x.shape
    f = scene.finger
    lo, hi = _corridor(scene, x, u, H, surfaces)
    za = float(f.lower(a)) + H
    zb = float(f.lower(b)) + H
    sa, sb = _face_slopes(scene, a, b, 1e-6)
    z0 = warm(x)
    z0[:, 0], z0[:, -1] = za, zb
    z0[:, 1] = za + sa * (x[:, 1] - x[:, 0])
    z0[:, -2] = zb - sb * (x[:, -1] - x[:, -2])
    fixed = np.zeros((k, n1), dtype=bool)
    fixed[:, [0, 1, -2, -1]] = True
    mask = np.zeros((k, n1), dtype=bool)
    theta = np.zeros((k, n1))
    if pins is not None:
        for p, (xp, th, _) in enumerate(pins):
            for xq, tq in zip(xp, th, strict=True):
                j = np.flatnonzero(x[p] == xq)
                if j.size and 1 < j[0] < n1 - 2:
                    mask[p, j[0]] = True
                    theta[p, j[0]] = tq
        z0 = np.where(mask, 0.5 * (lo + np.minimum(lo, hi)), z0)
        z0 = np.where(mask, np.minimum(hi, np.maximum(lo, z0)), z0)
        fixed |= mask
    lo = np.where(fixed, z0, np.minimum(lo, hi))
    hi = np.where(fixed, z0, hi)
    eps0 = scene.pretension
    l_out = np.full(k, _rest_outside(scene, a, b))
    lr = np.full(k, l_rest)
    ln = lr / (1.0 + eps0)
    t = scene.thickness
    l_tol = LENGTH_STOP * scene.gauge
    z, nit, ok = _minimise(
        x, lo, hi, z0, fixed, ln, lr, l_out, eps0, t * t / 12.0, (mask, theta), l_tol
    )
    length = np.hypot(np.diff(x, axis=1), np.diff(z, axis=1)).sum(axis=1) + l_out
    return z, length, (lo, hi), nit, ok


def _spacing(scene, a: float, b: float) -> tuple[float, float]:
    """The fine grid's spacing at the events and between them, mm."""
    h_coarse = min(scene.thickness, _bending_length(scene)) / 16.0
    h_coarse = max(h_coarse, (b - a) / 2000.0)
    return h_coarse / 8.0, h_coarse


#: strain: the chord tolerance (as the scene's tolerance takes it) the elastic level
#: samples curves at, at most: a polygon's corners are kinks to a bending membrane (each
#: of turning a costs it about ell a^2 / 8), so its sides must be short against the
#: grid's finest spacing
SAMPLING = 1e-8
#: strain: likewise for the estimate's thick membrane, the finger too (for the energy it
#: is eroded at :data:`SAMPLING`: a tangency's direction is read off its arcs)
COARSE_SAMPLING = 1e-6


def fine_view(scene, sampling: float = SAMPLING):
    """The scene with its curves sampled at ``sampling`` at the coarsest (same geometry).

    Its surface; the finger eroded at :data:`SAMPLING` too, or at
    :data:`COARSE_SAMPLING` for a view at least as coarse (the bending estimate's:
    :func:`eroded_finger`).
    """
    import dataclasses

    finger = eroded_finger(scene, SAMPLING if sampling < COARSE_SAMPLING else COARSE_SAMPLING)
    if scene.tolerance <= sampling and finger is scene.finger:
        return scene
    tol = min(scene.tolerance, sampling)
    return dataclasses.replace(scene, tolerance=tol, finger=finger, profiles={})


def eroded_finger(scene, sampling: float) -> Profile:
    """The finger eroded by the membrane's half thickness, its arcs sampled at ``sampling``.

    Made the first time a view asks for it and kept in the scene's level cache (the
    level's corridor opens it: :meth:`strainmodel.levels.elastic.Elastic.corridor`;
    elsewhere the scene's own finger). At 1e-8 it takes some 40 ms, so only where the
    energy is minimised; the bending estimate's at 1e-6, a fifth of that.
    """
    made = scene.level_cache.get("eroded_fingers")
    if made is None:
        return scene.finger
    if sampling not in made:
        r = scene.offset
        tol = min(scene.tolerance, sampling) * scene.gauge / math.pi
        made[sampling] = erode_ceiling(scene.original[0], r, tol).shifted(dz=-r)
    return made[sampling]


def elastic_rest_length(scene) -> float:
    """The elastic membrane's total length with no surface (its own rest), mm; cached."""
    cache = scene.level_cache
    if "elastic_rest" not in cache:
        cache["elastic_rest"] = _rest_length(fine_view(scene))
    return cache["elastic_rest"]


def _rest_length(scene) -> float:
    a, b, _ = _domain(scene)
    inside = (scene.rest_x > a) & (scene.rest_x < b)
    rx = np.concatenate([[a], scene.rest_x[inside], [b]])
    rz = np.interp(rx, scene.rest_x, scene.rest_z)
    if np.abs(np.diff(np.arctan2(np.diff(rz), np.diff(rx)))).max(initial=0.0) < 1e-12:
        return scene.rest_length  # straight over the span: nothing to bend, the taut rest
    hf, hc = _spacing(scene, a, b)
    u = np.zeros(1)
    H = np.zeros(1)
    x = _grids(a, b, u, [np.zeros(0)], [(np.zeros(0), np.zeros(0), [])], hf, hc)

    def warm(q):
        return np.interp(q, scene.rest_x, scene.rest_z)

    _, length, _, _, _ = _run(scene, u, H, None, a, b, x, warm, scene.rest_length)
    return float(length[0])


#: strain: the elastic level's error bound where nothing asks for another
ELASTIC_TOLERANCE = 1e-4
#: halvings of the grid's spacing a position may get to reach its target
MAX_REFINE = 2


def elastic_target(tolerance: float, correction) -> np.ndarray:
    """The error bound (strain) a position is solved to, given what bending changes there.

    A tenth of ``correction`` (strain: the elastic answer's difference from the thick
    one), at most :data:`ELASTIC_TOLERANCE` and at least ``tolerance`` (strain).
    """
    return np.maximum(tolerance, np.minimum(ELASTIC_TOLERANCE, np.abs(correction) / 10.0))


#: segments of the coarsest grid the first look starts on, about
FIRST_SEGMENTS = 32


def _first_look(scene, u, H, surfaces, a, b, x0, h, l_rest, pins):
    """The membrane on the coarse grids ``x0`` (spacing ``h``): (z, length, corridor).

    Solved on grids of 2, 4, ... times the spacing first (from about
    :data:`FIRST_SEGMENTS` segments), each from the one before, the coarsest from the
    rest shape pressed into the corridor: from the rest shape, a membrane pressed onto
    the floor leaves it a few nodes an iteration, so a contact settles in as many
    iterations on the coarsest grid, and in a few on each finer one.
    """
    none = [np.zeros(0)] * u.size
    levels = max(int(math.log2(max((b - a) / h / FIRST_SEGMENTS, 1.0))), 0)

    def warm(q):  # the rest shape where the finger is, into the corridor by _run's clip
        return np.interp(q - u[:, None], scene.rest_x, scene.rest_z) + H[:, None]

    for k in range(levels, 0, -1):
        xk = _grids(a, b, u, none, pins, h * 2**k, h * 2**k)
        zk, _, _, _, _ = _run(scene, u, H, surfaces, a, b, xk, warm, l_rest, pins)
        warm = functools.partial(_smooth_interp, px=xk, pz=zk)
    z0, length, corridor, _, _ = _run(scene, u, H, surfaces, a, b, x0, warm, l_rest, pins)
    return z0, length, corridor


def elastic_batch(scene, shifts, lift, surfaces, thick, tolerance: float) -> ElasticResult:
    """The elastic membrane at each position, with its error estimate.

    ``surfaces`` holds each position's surface as vertices (x, z) (sunk where the
    placement sinks features), covering the clamps. ``thick``: each position's strain
    at the thick level. Each is solved to :func:`elastic_target` (at least
    ``tolerance``, the scene's as asked: ``scene`` is a :func:`fine_view`) of what bending
    changes there, judged on the answer itself (the thick strain against the elastic
    one of each grid in turn): positions above it are solved again on grids of half
    the spacing, at most :data:`MAX_REFINE` times (their bound says what was reached).
    """
    u = np.asarray(shifts, dtype=float)
    H = np.asarray(lift, dtype=float)
    thick = np.broadcast_to(np.asarray(thick, dtype=float), u.shape)
    a, b, _ = _domain(scene)
    hf, hc = _spacing(scene, a, b)
    l_rest = elastic_rest_length(scene)

    def want(p, lengths):  # the bound wanted at positions p, given their lengths
        return elastic_target(tolerance, (lengths - l_rest) / scene.gauge - thick[p])

    pins = []
    for p in range(u.size):
        sx, sz = surfaces[p]
        xs, floor, ceil = scene.portals(Profile(sx, sz, "surface"), float(u[p]), float(H[p]))
        inside = (xs > a + u[p] + 4 * hc) & (xs < b + u[p] - 4 * hc)
        pins.append(_pins(xs[inside], floor[inside], ceil[inside], (sx, sz), scene, u[p], H[p]))

    # A first look on a coarse grid: where the contacts begin and end.
    x0 = _grids(a, b, u, [np.zeros(0)] * u.size, pins, 4 * hc, 4 * hc)
    z0, first, (lo0, hi0) = _first_look(scene, u, H, surfaces, a, b, x0, 4 * hc, l_rest, pins)
    if float(want(np.arange(u.size), first).min()) >= 1e-3:  # a loose target: grids twice
        hf, hc = 2 * hf, 2 * hc  # as coarse to start
    events = _events(x0, z0, lo0, hi0)
    length = np.empty(u.size)
    bound = np.full(u.size, np.inf)
    rows: list = [None] * u.size
    nit = 0
    todo = np.arange(u.size)
    for level in range(MAX_REFINE + 1):
        scale = 0.5**level
        out = _fine(
            scene,
            a,
            b,
            u[todo],
            H[todo],
            [surfaces[p] for p in todo],
            [pins[p] for p in todo],
            [events[p] for p in todo],
            x0[todo],
            z0[todo],
            hf * scale,
            hc * scale,
            l_rest,
        )
        length[todo], bound[todo] = out[0], out[1]
        for i, p in enumerate(todo):
            rows[p] = out[2][i]
        nit = max(nit, out[3])
        todo = todo[bound[todo] > want(todo, length[todo])]
        if todo.size == 0:
            break
    shapes = []
    for p in range(u.size):
        xp, zp = rows[p]
        rx = scene.rest_x + u[p]
        rz = scene.rest_z + H[p]
        left = rx < xp[0]
        right = rx > xp[-1]
        shapes.append(
            (np.concatenate([rx[left], xp, rx[right]]), np.concatenate([rz[left], zp, rz[right]]))
        )
    return ElasticResult(length, bound, shapes, nit)


def _smooth_interp(q, px, pz):
    """Each row's polyline (px, pz) at q, by cubic Hermite pieces.

    The slopes by the three-point formula of non-uniform nodes: a start whose bending is
    the shape's, where straight lines between the nodes would turn at them only (over
    cells a fraction as wide: their bending energy multiplied).
    """
    h = np.diff(px, axis=1)
    dz = np.diff(pz, axis=1) / h
    m = np.empty_like(pz)
    m[:, 1:-1] = (h[:, 1:] * dz[:, :-1] + h[:, :-1] * dz[:, 1:]) / (h[:, 1:] + h[:, :-1])
    m[:, 0], m[:, -1] = dz[:, 0], dz[:, -1]
    out = np.empty_like(q)
    for p in range(q.shape[0]):
        j = np.clip(np.searchsorted(px[p], q[p], side="right") - 1, 0, px.shape[1] - 2)
        hj = h[p, j]
        t = (q[p] - px[p, j]) / hj
        t2, t3 = t * t, t * t * t
        out[p] = (
            (2 * t3 - 3 * t2 + 1) * pz[p, j]
            + (t3 - 2 * t2 + t) * hj * m[p, j]
            + (-2 * t3 + 3 * t2) * pz[p, j + 1]
            + (t3 - t2) * hj * m[p, j + 1]
        )
    return out


def _fine(scene, a, b, u, H, surfaces, pins, events, x0, z0, hf, hc, l_rest):
    """The membrane on fine grids, and its error: (length, bound, rows, iterations).

    On the grids of every fourth node and every other on the way (each started from
    the one before), in groups of positions that need about as many nodes (a position
    riding on the flats needs fewer: the membrane is held there).
    """

    def warm_from(px, pz):
        return lambda q: _smooth_interp(q, px, pz)

    need = _grid_sizes(a, b, u, events, pins, hf, hc)
    length, lh, lq = np.empty(u.size), np.empty(u.size), np.empty(u.size)
    settled = np.ones(u.size, dtype=bool)
    rows: list = [None] * u.size
    nit = 0
    keys = np.round(np.log(need) / np.log(1.15))
    for key in np.unique(keys):
        g = np.flatnonzero(keys == key)
        ug, Hg = u[g], H[g]
        sg = [surfaces[p] for p in g]
        pg = [pins[p] for p in g]
        x = _grids(a, b, ug, [events[p] for p in g], pg, hf, hc, n=int(need[g].max()))
        xh, xq = x[:, ::2], x[:, ::4]
        zq, lq[g], _, _, ok1 = _run(
            scene, ug, Hg, sg, a, b, xq, warm_from(x0[g], z0[g]), l_rest, pg
        )
        zh, lh[g], _, _, ok2 = _run(scene, ug, Hg, sg, a, b, xh, warm_from(xq, zq), l_rest, pg)
        z, length[g], _, it, ok3 = _run(scene, ug, Hg, sg, a, b, x, warm_from(xh, zh), l_rest, pg)
        settled[g] = ok1 & ok2 & ok3
        nit = max(nit, it)
        for i, p in enumerate(g):
            rows[p] = (x[i], z[i])
    # The fine grid's error: at most the difference to the grid of every other node
    # where it converges at first order (measured: first near a pin, second elsewhere),
    # and half as much again for the irregular; and never less than a quarter of the
    # difference one grid further (where the two finest agree by chance).
    err = np.maximum(1.5 * np.abs(length - lh), 0.25 * np.abs(lh - lq))
    # Plus the cut through the floor between nodes (the polyline raised by it is
    # feasible).
    cut = np.zeros(u.size)
    f = scene.finger
    for p, (sx, sz) in enumerate(surfaces):
        xp, zp = rows[p]
        inside = (sx > xp[0]) & (sx < xp[-1])
        if inside.any():
            cut[p] = max(float((sz[inside] - np.interp(sx[inside], xp, zp)).max()), 0.0)
        fx = f.x + u[p]
        inside = (fx > xp[0]) & (fx < xp[-1])
        if inside.any():
            over = np.interp(fx[inside], xp, zp) - (f.lower(f.x[inside]) + H[p])
            cut[p] = max(cut[p], float(over.max()))
    bound = (err + 2.0 * cut) / scene.gauge + 1e-12
    bound[~settled] = np.inf  # (a minimisation left unfinished vouches for nothing)
    return length, bound, rows, nit


#: the bending estimate's constant: a kink of turning dtheta in the taut string costs the
#: elastic membrane about ell * dtheta^2 / 8 more length (small angles, far clamps); the
#: SI's scenes and a red team's measured up to about ell * K / 4.5 (K: the kinks'
#: windowed sum, :func:`kinks`), so 1 / 4 keeps the estimate above the correction there
BENDING = 0.25


def kinks(px, pz, ell: float) -> float:
    """sum_i dtheta_i * (the turning within ell of vertex i): rad^2.

    For a polyline's corners: the square of a corner's turning for one alone, about
    2 ell L / R^2 for an arc of radius R >> ell and length L (bending hardly changes a
    gentle wrap).
    """
    d = np.hypot(np.diff(px), np.diff(pz))
    dth = np.abs(np.diff(np.arctan2(np.diff(pz), np.diff(px))))
    dth = np.minimum(dth, 2 * np.pi - dth)
    s = np.cumsum(d)[:-1]  # the vertices' arc length
    keep = dth > 1e-12
    s, dth = s[keep], dth[keep]
    if dth.size == 0:
        return 0.0
    c = np.concatenate([[0.0], np.cumsum(dth)])
    lo = np.searchsorted(s, s - ell, side="left")
    hi = np.searchsorted(s, s + ell, side="right")
    return float((dth * (c[hi] - c[lo])).sum())


#: an estimate is drawn only where the total turning's bound is within this many times the
#: tolerance: beyond, bending is all but sure to change more than the tolerance (the
#: estimate has been a tenth to a half of that bound on the SI's scenes), and the energy
#: is minimised without the estimate's cost (which is then what bending changed,
#: measured); minimising where it was not needed costs time, never accuracy
ESTIMATE_REACH = 20.0


def bending_estimate(scene, shifts, lift, turning, moved, surface, tolerance, reach=None):
    """What bending would add to the thick answer at each position (strain), estimated.

    BENDING * ell * K / gauge, K (:func:`kinks`) measured on the thick membrane
    (``surface(p)``: position p's surface vertices); where even the total turning
    squared (K's largest value; known where a method drew the path) puts it within the
    scene's tolerance (the finely sampled view's: the turning was found on the curves as
    the asked ``tolerance`` samples them, and a coarse sample's path can turn less),
    without drawing it; nor where that bound is more than ``reach`` (default
    :data:`ESTIMATE_REACH`) times ``tolerance`` (strain; it stands: the energy will be
    minimised there, whatever the estimate). 0 where nothing moved. (That bound is K's
    largest value on the path as the tolerance's sample draws it; on the finely sampled
    curves K can be larger: a V finger's was 2.5 times it.)

    Returns
    -------
    estimate : ndarray, strain
    sure : ndarray of bool
        Where the turning's bound stands, far above the tolerance (not drawn).
    """
    ell = _bending_length(scene)
    # (a closed form answers without a path: no turning to bound K by there)
    upper = np.where(turning > 0, BENDING * ell * turning * turning / scene.gauge, np.inf)
    out = np.where(moved, upper, 0.0)
    sure = out > (ESTIMATE_REACH if reach is None else reach) * tolerance
    for p in np.flatnonzero((out > scene.tolerance) & ~sure):
        sx, sz = surface(p)
        out[p] = exact_estimate(scene, float(shifts[p]), float(lift[p]), sx, sz)
    return out, sure


def exact_estimate(scene, u: float, H: float, sx, sz) -> float:
    """:func:`bending_estimate` at one position from its own thick membrane (strain)."""
    px, pz, *_ = scene.exact_path(Profile(sx, sz, "surface"), u, H)
    # Over the span the energy is minimised on: beyond it the membrane is at rest (it
    # wraps the finger's ends there, a half turn that bending does not change).
    a, b, _ = _domain(scene)
    keep = (px >= a + u) & (px <= b + u)
    ell = _bending_length(scene)
    return BENDING * ell * kinks(px[keep], pz[keep], ell) / scene.gauge
