"""An independent extensible elastica for the SI's scene, to check the elastic level.

The scene: a notch finger (width b, margins either side, deep) riding on one semicircular
dot of radius r through a membrane of thickness t at pretension eps0, the membrane held
along the finger's margins. Nothing here is shared with strainmodel: the corridor is
written down analytically (the dot grown by t/2 is a circle, the finger eroded by t/2 is
its margins t/2 lower with a quarter circle of radius t/2 about each notch corner), the
membrane is a graph z(x) on a uniform grid (not a polyline of turning angles), its
curvature z'' / (1 + z'^2)^(3/2) by finite differences, and it is minimised by projected
Newton with a sparse LU of its own.

The energy is the model's (per unit of axial stiffness):
    U = 1/2 Ln eps^2 + 1/2 (t^2 / 12) integral(kappa^2 ds),
    eps = (1 + eps0) L / L_rest - 1,  Ln = L_rest / (1 + eps0),
L the whole membrane's length: the graph between the finger's ends plus the two quarter
circles (radius t/2) it wraps there, which do not move; so L_rest = (e - a) + pi t / 2
and the strain is (L - L_rest) / gauge.

Where the membrane is known (its two ends, lying along the margins; a closed stretch of
the corridor, the finger pressing it flat on the plate; and the point where the finger
rides on the dot, both obstacles touching) its direction is known too: there the
curvature is taken one-sided over a half cell against that direction.

What a graph takes badly: a membrane near-vertical. On this scene its slope is at most
about 3 (the peak, x1 = 0.95, between the dot and the notch's corner); a dot closer to
a steeper obstacle would need a finer grid than the slope's square.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.linalg import splu


def scene(x1, r=0.7, t=0.3, b=5.0, margin=3.0):
    """Corridor and the membrane's known points for the dot's centre at x1 (mm from the
    notch's left corner): (floor, ceiling, known, breaks), the last two as lists of
    (x, z, slope) and of x where the grid must have a node."""
    half = t / 2
    d = min(x1, b - x1)
    riding = d < r + t
    H = max(t, math.sqrt((r + t) ** 2 - d * d)) if riding else t  # the finger's lift

    def floor(x):
        return np.maximum(half, np.sqrt(np.maximum((r + half) ** 2 - (x - x1) ** 2, 0.0)))

    def ceiling(x):
        c = np.full_like(x, H + 10.0 - half)
        c[(x <= 0) | (x >= b)] = H - half
        for corner, inside in ((0.0, x > 0), (b, x < b)):
            near = inside & (np.abs(x - corner) < half)
            c[near] = H - np.sqrt(half * half - (x[near] - corner) ** 2)
        return c

    a, e = -margin, b + margin
    known = [(a, H - half, 0.0), (e, H - half, 0.0)]
    breaks = [a, 0.0, b, e]
    if riding and H > t:  # the finger rides on the dot by a corner, through the membrane
        corner = 0.0 if x1 < b / 2 else b
        f = (r + half) / (r + t)
        xc, zc = x1 + (corner - x1) * f, H * f
        known.append((xc, zc, -(xc - x1) / zc))  # the two circles' common tangent
        breaks.append(xc)
    return floor, ceiling, known, sorted(breaks)


def grid(breaks, h):
    """Nodes uniform between consecutive breaks, spacing at most h."""
    parts = [
        np.linspace(x0, x1, max(2, math.ceil((x1 - x0) / h - 1e-9) + 1))[:-1]
        for x0, x1 in itertools.pairwise(breaks)
    ]
    return np.concatenate([*parts, [breaks[-1]]])


class Elastica:
    """The discrete energy on one grid, with its gradient and a convexified Hessian."""

    def __init__(self, x, floor, ceiling, known, t, eps0, gauge, margin_length):
        n = x.size
        self.x, self.t, self.eps0, self.gauge = x, t, eps0, gauge
        self.lo, self.hi = floor(x), ceiling(x)
        self.slope = np.full(n, np.nan)  # known direction where the node is held
        closed = self.hi - self.lo < 1e-12
        self.slope[closed] = 0.0  # pressed flat between the plate and a margin
        self.hi[closed] = self.lo[closed]
        for xk, zk, pk in known:
            i = int(np.argmin(np.abs(x - xk)))
            assert abs(x[i] - xk) < 1e-12
            self.lo[i] = self.hi[i] = zk
            self.slope[i] = pk
        self.held = ~np.isnan(self.slope)
        self.rest = margin_length + math.pi * t / 2
        self.outside = math.pi * t / 2
        self.k_bend = t * t / 12
        hm, hp = np.diff(x)[:-1], np.diff(x)[1:]
        den = hm * hp * (hm + hp)
        # z'' and z' at the interior nodes: coefficients of z[i-1], z[i], z[i+1]
        self.cq = np.stack([2 * hp / den, -2 * (hm + hp) / den, 2 * hm / den], axis=1)
        self.cp = np.stack([-hp * hp / den, (hp * hp - hm * hm) / den, hm * hm / den], axis=1)
        self.wi = 0.5 * (hm + hp)
        h = np.diff(x)
        # half cells where a held node meets a free one: (held node, neighbour, h, side)
        self.halves = [
            (i, j, h[min(i, j)], j - i)
            for i in np.flatnonzero(self.held)
            for j in (i - 1, i + 1)
            if 0 <= j < n and not self.held[j]
        ]
        self.interior = np.flatnonzero(~self.held[1:-1]) + 1  # the free interior nodes

    def energy(self, z, derivatives=False):
        """(U, strain); with ``derivatives``, (U, gradient, the convexified Hessian as
        (rows, columns, values) lists, and its rank-one part: coefficient, vector)."""
        x, kb = self.x, self.k_bend
        dx, dz = np.diff(x), np.diff(z)
        s = np.hypot(dx, dz)
        L = s.sum() + self.outside
        c = (1 + self.eps0) / self.rest
        ln = self.rest / (1 + self.eps0)
        eps = c * L - 1
        U = 0.5 * ln * eps * eps
        i = self.interior
        cols = np.stack([i - 1, i, i + 1], axis=1)
        cq, cp = self.cq[i - 1], self.cp[i - 1]
        q = (cq * z[cols]).sum(axis=1)
        p = (cp * z[cols]).sum(axis=1)
        g = (1 + p * p) ** -2.5
        w = self.wi[i - 1]
        U += 0.5 * kb * (w * q * q * g).sum()
        half_terms = []
        for j, nb, hh, side in self.halves:
            pj = self.slope[j]
            qq = 2 * (z[nb] - z[j] - side * pj * hh) / (hh * hh)
            gg = (1 + pj * pj) ** -2.5
            A = 0.25 * kb * hh * gg
            U += A * qq * qq
            half_terms.append((nb, A, qq, 2 / (hh * hh)))
        if not derivatives:
            return U, (L - self.rest) / self.gauge
        n = z.size
        dL = np.zeros(n)
        dL[1:] += dz / s
        dL[:-1] -= dz / s
        grad = ln * eps * c * dL
        rows, cs, vals = [], [], []
        # the length's own curvature, times the tension (>= 0)
        a = ln * eps * c * dx * dx / s**3
        for r_, c_, v_ in ((0, 0, a), (1, 1, a), (0, 1, -a), (1, 0, -a)):
            rows.append(np.arange(n - 1) + r_)
            cs.append(np.arange(n - 1) + c_)
            vals.append(v_)
        # bending, node by node: A (q^2 g(p)), its 3 x 3 Hessian made semi-definite
        gp = -5 * p * (1 + p * p) ** -3.5
        gpp = (-5 + 30 * p * p) * (1 + p * p) ** -4.5
        A = 0.5 * kb * w
        gb = A[:, None] * (2 * q * g)[:, None] * cq + A[:, None] * (q * q * gp)[:, None] * cp
        np.add.at(grad, cols, gb)
        Hb = (
            (2 * g)[:, None, None] * cq[:, :, None] * cq[:, None, :]
            + (2 * q * gp)[:, None, None]
            * (cq[:, :, None] * cp[:, None, :] + cp[:, :, None] * cq[:, None, :])
            + (q * q * gpp)[:, None, None] * cp[:, :, None] * cp[:, None, :]
        ) * A[:, None, None]
        lam, vec = np.linalg.eigh(Hb)
        Hb = np.einsum("kij,kj,klj->kil", vec, np.maximum(lam, 0.0), vec)
        rows.append(np.repeat(cols, 3, axis=1).ravel())
        cs.append(np.tile(cols, (1, 3)).ravel())
        vals.append(Hb.ravel())
        for nb, A, qq, dq in half_terms:  # A qq^2, qq linear in z[nb]
            grad[nb] += 2 * A * qq * dq
            rows.append([nb])
            cs.append([nb])
            vals.append([2 * A * dq * dq])
        return U, grad, (rows, cs, vals), ln * c * c, dL


def _newton(fr, g, R, C, V, coef, v):
    """The Newton step on the nodes ``fr`` (the rest held): a sparse LU, the
    stretching's rank-one part by Sherman-Morrison."""
    idx = np.flatnonzero(fr)
    pos = np.full(fr.size, -1)
    pos[idx] = np.arange(idx.size)
    keep = (pos[R] >= 0) & (pos[C] >= 0)
    m = idx.size
    diag = coo_matrix((np.full(m, 1e-12), (np.arange(m), np.arange(m))), shape=(m, m))
    Hm = coo_matrix((V[keep], (pos[R[keep]], pos[C[keep]])), shape=(m, m)) + diag
    lu = splu(Hm.tocsc())
    y, w = lu.solve(-g[idx]), lu.solve(v[idx])
    y -= coef * (v[idx] @ y) / (1 + coef * (v[idx] @ w)) * w
    step = np.zeros(fr.size)
    step[idx] = y
    return step


def minimise(model, z, tol=1e-14, max_iter=300):
    """Projected Newton within the bounds (Bertsekas 1982: the nodes within epsilon
    of a bound that the gradient pushes into it are held there, a Newton step is taken
    on the rest, projected, with a backtracking line search); (z, converged)."""
    lo, hi, held = model.lo, model.hi, model.held
    movable = ~held & (hi - lo > 1e-14)
    z = np.clip(z, lo, hi)
    for _ in range(max_iter):
        U, g, (rows, cs, vals), coef, v = model.energy(z, True)
        R, C, V = np.concatenate(rows), np.concatenate(cs), np.concatenate(vals)

        def newton(fr, g=g, hess=(R, C, V, coef, v)):
            return _newton(fr, g, *hess)

        pg = np.abs(np.clip(z - g, lo, hi) - z)[movable].max()
        near = max(min(1e-6, pg), 1e-13)  # Bertsekas's epsilon
        low = movable & (z <= lo + near) & (g > 0)
        high = movable & (z >= hi - near) & (g < 0)
        # First try holding only those on a bound that the step with none held would
        # push through it: Bertsekas's set alone held every node along a contact's
        # tangent approach and let them go a node or two an iteration.
        through = z + newton(movable)
        slack = 1e-13 * (1 + np.abs(z))
        on_lo = movable & (z <= lo + slack) & (g > 0) & (through < lo)
        on_hi = movable & (z >= hi - slack) & (g < 0) & (through > hi)
        for hold_lo, hold_hi in ((on_lo, on_hi), (low, high)):
            for _ in range(8):  # and those on a bound the step would push through it
                free = movable & ~(hold_lo | hold_hi)
                step = newton(free)
                add_lo = free & (z <= lo + slack) & (step < 0)
                add_hi = free & (z >= hi - slack) & (step > 0)
                if not (add_lo.any() or add_hi.any()):
                    break
                hold_lo, hold_hi = hold_lo | add_lo, hold_hi | add_hi
            step[hold_lo] = (lo - z)[hold_lo]  # those onto their bound
            step[hold_hi] = (hi - z)[hold_hi]
            decrement = -(g * step)[free].sum()  # Newton's, on the free nodes (>= 0)
            settled = np.all(step[hold_lo | hold_hi] == 0)
            if settled and decrement <= tol * U:
                return np.clip(z + step, lo, hi), True  # what is left to gain: about that
            alpha = 1.0
            for _ in range(50):
                trial = np.clip(z + alpha * step, lo, hi)
                Ut, _ = model.energy(trial)
                slope = (g * (trial - z)).sum()
                if slope < 0 and Ut <= U + 1e-4 * slope:
                    break
                alpha *= 0.5
            else:  # no decrease that way: the next
                continue
            break
        else:  # no decrease to be found: at the minimum to rounding, or stuck
            return z, bool(settled and decrement <= 1e-12 * U)
        z = trial
    return z, False


def taut(x, lo, held):
    """The upper convex hull of the floor between consecutive held nodes (a start
    without cliffs: a graph's curvature energy makes a near-vertical jump between two
    nodes cheap, so a start pressed onto the dot's flanks stays there)."""
    z = lo.copy()
    ends = np.flatnonzero(held)
    for i0, i1 in itertools.pairwise(ends):
        hull = []
        for k in range(i0, i1 + 1):
            while len(hull) >= 2:
                (xa, za), (xb, zb) = (x[hull[-2]], lo[hull[-2]]), (x[hull[-1]], lo[hull[-1]])
                if (xb - xa) * (lo[k] - za) - (zb - za) * (x[k] - xa) >= 0:
                    hull.pop()  # b lies under the chord from a to k
                else:
                    break
            hull.append(k)
        z[i0 : i1 + 1] = np.interp(x[i0 : i1 + 1], x[hull], lo[hull])
    return z


def refined(xg, x, z, model, on):
    """The membrane on the grid (x, z) carried onto the finer xg: a cubic through it,
    off the obstacles except between two nodes that rested on one (a straight line, or
    a cubic clipped into the corridor, would put every node along a contact's tangent
    approach onto the obstacle too, and the contact then gave way a node or two an
    iteration: hundreds of them)."""
    from scipy.interpolate import CubicSpline

    zc = CubicSpline(x, z)(xg)
    k = np.clip(np.searchsorted(x, xg), 1, x.size - 1)
    both = on[k - 1] & on[k]
    gap = 1e-9
    free = np.clip(zc, model.lo + gap, model.hi - gap)
    return np.where(both, np.clip(zc, model.lo, model.hi), free)


def strain(x1, h_finest, t=0.3, eps0=0.03, r=0.7, b=5.0, margin=3.0, gauge=5.0):
    """The membrane's strain at x1 on grids from 0.04 mm down to ``h_finest`` (each
    started from the one before): [(h, strain, converged)]."""
    floor, ceiling, known, breaks = scene(x1, r, t, b, margin)
    out = []
    h, z, x, on = 0.04, None, None, None
    while True:
        xg = grid(breaks, h)
        model = Elastica(xg, floor, ceiling, known, t, eps0, gauge, b + 2 * margin)
        if z is None:  # the taut string in the corridor (a convex problem)
            k_bend, model.k_bend = model.k_bend, 0.0
            z0, _ = minimise(model, taut(xg, model.lo, model.held), max_iter=30)
            model.k_bend = k_bend
        else:
            z0 = refined(xg, x, z, model, on)
        last = h <= 2 * h_finest * (1 + 1e-9)  # (the others only start the next)
        z, ok = minimise(model, z0, max_iter=300 if last else 60)
        x = xg
        on = (z - model.lo < 1e-12) | (model.hi - z < 1e-12)
        out.append((h, model.energy(z)[1], ok))
        if h <= h_finest * (1 + 1e-9):
            return out
        h /= 2
