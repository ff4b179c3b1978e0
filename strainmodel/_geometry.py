"""Geometry kernels: the finger's lift and the membrane's shortest path.

All functions here work on plain arrays in mm. Conventions (docs/model.md): the
surface s(x) is a floor (upper value on a wall), the finger g(x) a ceiling (lower
value on a wall); the finger is shifted by u along x and lifted by H.
"""

from __future__ import annotations

from collections import deque
from itertools import chain

import numpy as np

from ._profile import Profile

__all__ = [
    "Chains",
    "contact_spans",
    "free_spans",
    "lift",
    "one_sided_batch",
    "path_length",
    "shortest_path",
    "turning_angle",
    "two_sided_batch",
]

_CHUNK = 1 << 20  # elements per (shift x vertex) block: bounds memory on long sweeps


def lift(finger: Profile, surface: Profile, shifts: np.ndarray) -> np.ndarray:
    """Riding-contact lift H(u) = max_x [s(x) - g(x - u)] for each shift u (mm).

    The maximum of a difference of polylines sits at a vertex of one of them: a finger
    vertex over the surface, or a surface vertex under the finger. For the latter,
    under one finger segment (slope a) the difference is ``(s_j - a x_j) + a u + c``,
    so its maximum over the surface vertices in the segment's window is a range
    maximum of a sequence that does not depend on u: one table per segment
    (:class:`RangeMax`), then a constant-time query per position. The work grows with
    the vertices plus the positions, not with their product; where few surface
    vertices lie under the finger, gathering them at each position costs less.
    """
    shifts = np.asarray(shifts, dtype=float)
    gx, gz = finger.x, finger.lower(finger.x)
    sx, sz = surface.x, surface.upper(surface.x)  # on a surface's wall: its top
    # Finger vertices over the surface: s(gx + u) - g.
    out = np.empty(shifts.shape)
    step = max(1, _CHUNK // max(gx.size, 1))
    for k in range(0, shifts.size, step):
        u = shifts[k : k + step, None]
        out[k : k + step] = (surface.upper(gx[None, :] + u) - gz[None, :]).max(axis=1)
    if not shifts.size:
        return out
    # Surface vertices under the finger: whichever way costs less here (the constants
    # measured: a banded gather evaluates the finger at each vertex at each position,
    # the range maxima pay a fixed cost per finger segment).
    i0 = np.searchsorted(sx, finger.x[0] + shifts, side="left")
    i1 = np.searchsorted(sx, finger.x[-1] + shifts, side="right")
    width = int((i1 - i0).max(initial=0))
    segments = np.flatnonzero(np.diff(finger.x) > 0)
    banded = 3e-7 * shifts.size * width
    ranged = segments.size * (8e-5 + 3e-8 * (sx.size + shifts.size))
    if banded <= ranged:
        return _banded_vertices(finger, sx, sz, shifts, i0, i1, width, out)
    return _ranged_vertices(finger, sx, sz, shifts, segments, out)


def _ranged_vertices(finger, sx, sz, shifts, segments, out) -> np.ndarray:
    """The surface-vertex term by range maxima, one finger segment at a time.

    Each at its own end values: at a finger's wall both segments count, so the lower
    end wins, as finger.lower says.
    """
    fx, fz = finger.x, finger.z
    for i in segments:
        x0, x1, z0 = fx[i], fx[i + 1], fz[i]
        a = (fz[i + 1] - z0) / (x1 - x0)
        lo = np.searchsorted(sx, x0 + shifts, side="left")
        hi = np.searchsorted(sx, x1 + shifts, side="right")
        if not (hi > lo).any():
            continue
        best = RangeMax(sz - a * sx).query(lo, hi)
        out = np.maximum(out, best + a * (shifts + x0) - z0)
    return out


def _banded_vertices(finger, sx, sz, shifts, i0, i1, width, out) -> np.ndarray:
    """The surface-vertex term by gathering the vertices in the finger's band.

    At each position (work: positions x the band's width).
    """
    if width > 0:
        step = max(1, _CHUNK // width)
        cols = np.arange(width)
        for k in range(0, shifts.size, step):
            sl = slice(k, k + step)
            idx = i0[sl, None] + cols[None, :]
            valid = idx < i1[sl, None]
            idx = np.minimum(idx, sx.size - 1)
            d = sz[idx] - finger.lower(sx[idx] - shifts[sl, None])
            d = np.where(valid, d, -np.inf)
            out[sl] = np.maximum(out[sl], d.max(axis=1))
    return out


class RangeMax:
    """Maxima of ``v[lo:hi]`` for many windows.

    A sparse table over blocks of 32, the block's prefix and suffix maxima for the
    ends (memory about 3 n).
    """

    B = 32

    def __init__(self, v: np.ndarray) -> None:
        n, b = v.size, self.B
        m = -(-n // b)
        pad = np.full(m * b, -np.inf)
        pad[:n] = v
        blocks = pad.reshape(m, b)
        self.v = pad
        self.pre = np.maximum.accumulate(blocks, axis=1).ravel()
        self.suf = np.maximum.accumulate(blocks[:, ::-1], axis=1)[:, ::-1].ravel()
        self.table = [blocks.max(axis=1)]
        while 2 ** len(self.table) <= m:
            t, h = self.table[-1], 2 ** (len(self.table) - 1)
            self.table.append(np.maximum(t[:-h], t[h:]))

    def _blocks(self, a: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Max over whole blocks a..c-1 (-inf where a >= c)."""
        out = np.full(a.shape, -np.inf)
        ok = c > a
        if ok.any():
            length = (c - a)[ok]
            k = np.floor(np.log2(length)).astype(int)
            vals = np.empty(length.size)
            for lev in np.unique(k):
                sel = k == lev
                t = self.table[lev]
                vals[sel] = np.maximum(t[a[ok][sel]], t[c[ok][sel] - 2**lev])
            out[ok] = vals
        return out

    def query(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Max v[lo:hi] per window; -inf for an empty one."""
        b = self.B
        lo, hi = np.asarray(lo), np.asarray(hi)
        out = np.full(lo.shape, -np.inf)
        ok = hi > lo
        last = np.maximum(hi - 1, 0)
        bl, bh = lo // b, last // b
        one = ok & (bl == bh)  # inside one block: at most 32 values, gathered
        if one.any():
            idx = lo[one, None] + np.arange(b)[None, :]
            inside = idx < hi[one, None]
            out[one] = np.where(inside, self.v[np.minimum(idx, self.v.size - 1)], -np.inf).max(1)
        two = ok & (bl < bh)
        if two.any():
            ends = np.maximum(self.suf[lo[two]], self.pre[last[two]])
            out[two] = np.maximum(ends, self._blocks(bl[two] + 1, bh[two]))
        return out


def plate_lift(finger: Profile, plate, shifts: np.ndarray) -> np.ndarray:
    """Riding lift of a finger on a Plate, exact (curved features are not sampled).

    max_x [s(x) - g(x - u)] is reached at a finger vertex, a feature corner, or,
    on a curved top, where the arc's slope equals the finger segment's slope. The bare
    plate gives the finger's lowest point; each feature is checked only against the
    finger vertices over it (sorted searches), so the work grows with what is in
    reach, not with the finger's vertices times the positions.
    """
    u = np.asarray(shifts, dtype=float)
    gx = finger.x
    gl = finger.lower(gx)
    out = np.full(u.shape, -float(gl.min()))  # the bare plate under the lowest point
    if len(plate) == 0:
        return out
    fx0, fx1 = finger.span
    dx = np.diff(gx)
    seg = np.flatnonzero(dx > 0)
    slope = (finger.z[seg + 1] - finger.z[seg]) / dx[seg]
    left, right = plate.extents
    for f, xc, lo, hi in zip(plate.features, plate.centres, left, right, strict=True):
        sel = np.flatnonzero((hi > fx0 + u) & (lo < fx1 + u))
        if sel.size == 0:
            continue
        us = u[sel]
        # Finger vertices over the feature: s(gx + u) - g.
        j0 = np.searchsorted(gx, lo - us, side="left")
        j1 = np.searchsorted(gx, hi - us, side="right")
        width = int((j1 - j0).max(initial=0))
        cand = np.full(sel.size, -np.inf)
        if width > 0:
            step = max(1, _CHUNK // width)
            cols = np.arange(width)
            for k in range(0, sel.size, step):
                sl = slice(k, k + step)
                idx = j0[sl, None] + cols[None, :]
                valid = idx < j1[sl, None]
                idx = np.minimum(idx, gx.size - 1)
                d = f.height_at(gx[idx] + us[sl, None] - xc) - gl[idx]
                cand[sl] = np.where(valid, d, -np.inf).max(axis=1)
        kx, kz = f.key_points()
        rel = kx[None, :] + xc - us[:, None]  # finger coordinates of the feature's corners
        under = (rel >= fx0) & (rel <= fx1)  # past the finger's ends nothing rests on them
        gap = np.where(under, kz[None, :] - finger.lower(rel), -np.inf)
        cand = np.maximum(cand, gap.max(axis=1))
        if f.circle is not None:
            zc, r = f.circle
            c = 1.0 / np.hypot(1.0, slope)
            xt = xc - slope * r * c  # where the arc's slope equals the segment's
            zt = zc + r * c
            on_arc = np.abs(xt - xc) < f.half_width
            rel = xt[None, :] - us[:, None]  # finger coordinates of the tangent points
            in_seg = (rel >= gx[seg][None, :]) & (rel <= gx[seg + 1][None, :]) & on_arc[None, :]
            gline = finger.z[seg][None, :] + slope[None, :] * (rel - gx[seg][None, :])
            t = np.where(in_seg, zt[None, :] - gline, -np.inf)
            cand = np.maximum(cand, t.max(axis=1))
        out[sel] = np.maximum(out[sel], cand)
    return out


def cap_lifts(finger: Profile, caps, centres, shifts: np.ndarray) -> np.ndarray:
    """The riding lift each spherical cap alone gives, for many caps at once.

    Row k is what :func:`plate_lift` gives for a plate of ``caps[k]`` at ``centres[k]``
    alone (the same sums, so the same numbers), -inf where the cap is out of the
    finger's reach; shape (len(caps), len(shifts)). One batch of numpy operations over
    every (cap, position) pair in reach instead of a loop over the caps: a braille row
    has a dozen dots near the finger, each a handful of positions in reach.
    """
    u = np.asarray(shifts, dtype=float)
    nc = len(caps)
    out = np.full((nc, u.size), -np.inf)
    if nc == 0 or u.size == 0:
        return out
    gx = finger.x
    gl = finger.lower(gx)
    fx0, fx1 = finger.span
    xc = np.asarray(centres, dtype=float)
    hw = np.array([c.half_width for c in caps])
    zc = np.array([c.circle[0] for c in caps])
    r = np.array([c.circle[1] for c in caps])
    lo, hi = xc - hw, xc + hw
    reach = (hi[:, None] > fx0 + u[None, :]) & (lo[:, None] < fx1 + u[None, :])
    pc, pu = np.nonzero(reach)  # the pairs in reach
    if pc.size == 0:
        return out
    us = u[pu]

    def height(k, x):  # SphericalCap.height_at of cap k at x (its own sums)
        inside = np.abs(x) < hw[k]
        return np.where(inside, zc[k] + np.sqrt(np.maximum(r[k] * r[k] - x * x, 0.0)), 0.0)

    cand = np.full(pc.size, -float(gl.min()))  # the bare plate under the lowest point
    # Finger vertices over the cap.
    j0 = np.searchsorted(gx, lo[pc] - us, side="left")
    j1 = np.searchsorted(gx, hi[pc] - us, side="right")
    tp, tv = _ranges(j0, j1)
    if tp.size:
        d = height(pc[tp], gx[tv] + us[tp] - xc[pc[tp]]) - gl[tv]
        cand = np.maximum(cand, _group_max(d, tp, pc.size))
    # The caps' corners (a cap's key points: its base ends and apex), where the finger
    # is over them.
    h = np.array([c.height for c in caps])
    KX = np.stack([-hw, np.zeros(nc), hw], axis=1)
    KZ = np.stack([np.zeros(nc), h, np.zeros(nc)], axis=1)
    rel = KX[pc] + xc[pc, None] - us[:, None]
    under = (rel >= fx0) & (rel <= fx1)
    low = finger.lower(np.where(under, rel, fx0).ravel()).reshape(rel.shape)
    cand = np.maximum(cand, np.where(under, KZ[pc] - low, -np.inf).max(axis=1))
    # Where the arc's slope equals a finger segment's (its tangent points): only the
    # segments over the cap's base can hold one.
    dx = np.diff(gx)
    tp, ts = _ranges(np.maximum(j0 - 1, 0), np.minimum(j1, dx.size))
    keep = dx[ts] > 0
    tp, ts = tp[keep], ts[keep]
    if tp.size:
        k = pc[tp]
        slope = (finger.z[ts + 1] - finger.z[ts]) / dx[ts]
        c = 1.0 / np.hypot(1.0, slope)
        xt = xc[k] - slope * r[k] * c
        zt = zc[k] + r[k] * c
        on_arc = np.abs(xt - xc[k]) < hw[k]
        rel = xt - us[tp]
        in_seg = (rel >= gx[ts]) & (rel <= gx[ts + 1]) & on_arc
        gline = finger.z[ts] + slope * (rel - gx[ts])
        t = np.where(in_seg, zt - gline, -np.inf)
        cand = np.maximum(cand, _group_max(t, tp, pc.size))
    out[pc, pu] = cand
    return out


def _ranges(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(i, j) for every j in [lo[i], hi[i]) of every i, grouped by i in order."""
    n = np.maximum(hi - lo, 0)
    i = np.repeat(np.arange(lo.size), n)
    return i, lo[i] + (np.arange(i.size) - np.repeat(np.cumsum(n) - n, n))


def _group_max(values: np.ndarray, group: np.ndarray, n: int) -> np.ndarray:
    """The maximum of ``values`` per group (``group`` sorted), -inf for empty groups."""
    out = np.full(n, -np.inf)
    if values.size:
        starts = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
        out[group[starts]] = np.maximum.reduceat(values, starts)
    return out


def shortest_path(xs, floor, ceil, a, b) -> tuple[np.ndarray, np.ndarray]:
    """Shortest path from point a to point b through vertical portals (funnel algorithm).

    Parameters
    ----------
    xs : ndarray of shape (n,), mm
        Portal positions, strictly increasing and strictly between a[0] and b[0].
    floor, ceil : ndarray of shape (n,), mm
        Portal bottoms and tops (floor <= ceil, finite). Between portals the
        corridor's walls are straight, so the path through the portals is the
        shortest path in the corridor.
    a, b : (x, z) pairs, mm

    Returns
    -------
    px, pz : ndarray of shape (m,)
        The path's vertices, from a to b.

    Notes
    -----
    Lee and Preparata's funnel: the shortest paths from the apex to the two ends of
    the latest portal form two chains (the ceiling's, turning left, and the
    floor's, turning right). A new end pops what it makes redundant from its own
    chain; if that empties the chain, the apex walks along the other chain past
    every vertex the new end hides. Every vertex is pushed and popped at most
    once: linear time.
    """
    start = (float(a[0]), float(a[1]))
    path = [start]
    up = deque([start])  # apex, then the ceiling chain
    lo = deque([start])  # apex, then the floor chain
    xs = np.asarray(xs, dtype=float).tolist()
    fl = np.asarray(floor, dtype=float).tolist()
    cl = np.asarray(ceil, dtype=float).tolist()
    end = (float(b[0]), float(b[1]))
    portals = zip(zip(xs, cl, strict=True), zip(xs, fl, strict=True), strict=True)
    for p, q in chain(portals, [(end, end)]):
        # The ceiling end of the portal.
        while len(up) >= 2 and _cross(up[-2], up[-1], p) <= 0.0:
            up.pop()
        if len(up) == 1:
            while len(lo) >= 2 and _cross(lo[0], lo[1], p) < 0.0:
                lo.popleft()
                path.append(lo[0])
            up = deque([lo[0], p])
        else:
            up.append(p)
        # The floor end.
        while len(lo) >= 2 and _cross(lo[-2], lo[-1], q) >= 0.0:
            lo.pop()
        if len(lo) == 1:
            while len(up) >= 2 and _cross(up[0], up[1], q) > 0.0:
                up.popleft()
                path.append(up[0])
            lo = deque([up[0], q])
        else:
            lo.append(q)
    path.extend(list(lo)[1:])
    pts = np.array(path)
    return pts[:, 0].copy(), pts[:, 1].copy()


def _cross(o, a, b) -> float:
    """Z of (a - o) x (b - o): > 0 when b lies left of (above) the line o -> a."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def path_length(px: np.ndarray, pz: np.ndarray) -> float:
    """Length of a polyline, mm."""
    return float(np.hypot(np.diff(px), np.diff(pz)).sum())


def turning_angle(px: np.ndarray, pz: np.ndarray) -> float:
    """Total absolute turning of a polyline, rad."""
    ang = np.arctan2(np.diff(pz), np.diff(px))
    return float(np.abs(np.diff(ang)).sum())


def contact_spans(xq, gap, eps: float) -> tuple[tuple[float, float], ...]:
    """Maximal x-intervals where ``gap`` (piecewise linear, sampled at xq) is <= eps.

    Between two touching samples the gap is zero throughout (it is linear there);
    an isolated touching sample is a zero-length span (x, x).
    """
    xq = np.asarray(xq, dtype=float)
    on = np.asarray(gap) <= eps
    edges = np.diff(np.concatenate([[0], on.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    return tuple((float(xq[a]), float(xq[b])) for a, b in zip(starts, ends, strict=True))


def free_spans(x0: float, x1: float, touching) -> tuple[tuple[float, float], ...]:
    """The parts of [x0, x1] outside the given (sorted, possibly overlapping) spans."""
    out = []
    at = x0
    for a, b in sorted(touching):
        if a > at:
            out.append((at, a))
        at = max(at, b)
    if at < x1:
        out.append((at, x1))
    return tuple(out)


def _dedupe(sx, sz):
    keep = np.ones(sx.size, dtype=bool)
    keep[1:] = (np.diff(sx) != 0) | (np.diff(sz) != 0)
    return sx[keep], sz[keep]


class Chains:
    """Polylines to be wrapped from above: one or several (segments), concatenated.

    Each segment is a polyline with x non-decreasing; problems say which segment is
    theirs (``seg``), so that many problems can each have a surface of their own and
    still be solved in one batch. Holds the vertices (consecutive duplicates
    removed), the bounds of the concave runs (every segment's ends among them) and
    the cumulative arc length.
    """

    __slots__ = ("bounds", "cum", "hi", "lo", "x", "z")

    def __init__(self, xs, zs) -> None:
        if isinstance(xs, np.ndarray) and xs.ndim == 1:
            xs, zs = [xs], [zs]
        xs = [np.asarray(x, dtype=float) for x in xs]
        zs = [np.asarray(z, dtype=float) for z in zs]
        sizes = [x.size for x in xs]
        if len(zs) != len(xs) or not all(sizes) or sizes != [z.size for z in zs]:
            raise ValueError("Chains: each segment needs x and z of one non-zero length")
        starts = np.cumsum([0, *sizes[:-1]])
        self._build(np.concatenate(xs), np.concatenate(zs), starts)

    @classmethod
    def joined(cls, x: np.ndarray, z: np.ndarray, starts: np.ndarray) -> Chains:
        """The Chains of segments given joined: segment i is ``x[starts[i]:starts[i + 1]]``.

        What ``Chains([x0, x1, ...], [z0, z1, ...])`` holds, without splitting them.
        """
        self = cls.__new__(cls)
        self._build(np.asarray(x, dtype=float), np.asarray(z, dtype=float), starts)
        return self

    def _build(self, x: np.ndarray, z: np.ndarray, starts) -> None:
        """Consecutive duplicates out, run bounds and arc length, all segments at once."""
        first = np.zeros(x.size, dtype=bool)
        first[np.asarray(starts, dtype=np.intp)] = True
        keep = first.copy()  # consecutive duplicates go, within a segment
        keep[1:] |= (np.diff(x) != 0) | (np.diff(z) != 0)
        x, z, first = x[keep], z[keep], first[keep]
        lo = np.flatnonzero(first)
        hi = np.r_[lo[1:], x.size]
        ex, ez = np.diff(x), np.diff(z)
        # Concave runs split at left turns (a turn across two segments' joint falls on a
        # segment's end, a bound anyway). One of less than 1e-10 rad is rounding (points on
        # one arc, a hair apart): it changes no length that matters, and counting it would
        # split the run.
        cross = ex[:-1] * ez[1:] - ez[:-1] * ex[1:]
        scale = np.hypot(ex[:-1], ez[:-1]) * np.hypot(ex[1:], ez[1:])
        turns = np.flatnonzero(cross > 1e-10 * scale) + 1
        self.x, self.z, self.lo, self.hi = x, z, lo.astype(np.intp), hi.astype(np.intp)
        self.bounds = np.unique(np.concatenate([lo, hi - 1, turns]))
        self.cum = np.concatenate([[0.0], np.cumsum(np.hypot(ex, ez))])

    def search(self, seg, q, side: str) -> np.ndarray:
        """np.searchsorted of q in each problem's own segment (absolute indices)."""
        q = np.asarray(q, dtype=float)
        if seg is None or self.lo.size == 1:
            return np.searchsorted(self.x, q, side=side)
        lo = self.lo[seg].copy()
        hi = self.hi[seg].copy()
        last = self.x.size - 1
        while True:
            active = lo < hi
            if not active.any():
                return lo
            m = (lo + hi) // 2
            xm = self.x[np.minimum(m, last)]
            right = (xm < q) if side == "left" else (xm <= q)
            lo = np.where(active & right, m + 1, lo)
            hi = np.where(active & ~right, m, hi)


def _tangents(sx, sz, bounds, xa, za, i0, i1):
    """Per point A (left of the window), the window vertex of greatest slope from A.

    The window is vertices i0 .. i1-1. On each concave run the slope from A is
    unimodal, so a vectorised binary search finds the run's best vertex; the best
    over the runs is the tangent point. Only the runs each window meets are visited,
    so the work grows with the runs in reach, not with the whole polyline. Returns
    (index, slope); slope = -inf where the window is empty.
    """
    k = xa.size
    best = np.full(k, -1, dtype=np.intp)
    best_s = np.full(k, -np.inf)
    i0 = np.broadcast_to(np.asarray(i0, dtype=np.intp), (k,))
    i1 = np.broadcast_to(np.asarray(i1, dtype=np.intp), (k,))
    xa = np.broadcast_to(np.asarray(xa, dtype=float), (k,))
    za = np.broadcast_to(np.asarray(za, dtype=float), (k,))
    open_ = i1 > i0
    if not open_.any():
        return best, best_s
    nr = bounds.size - 1  # runs: [bounds[r], bounds[r + 1]]
    first = np.clip(np.searchsorted(bounds, i0, side="right") - 1, 0, max(nr - 1, 0))
    last = np.maximum(np.searchsorted(bounds, i1 - 1, side="left") - 1, first)
    span = int((last - first)[open_].max())
    for j in range(span + 1):
        r = first + j
        sel = np.flatnonzero(open_ & (r <= last))
        if sel.size == 0:
            continue
        rs = np.minimum(r[sel], nr - 1) if nr > 0 else r[sel]
        lo = np.maximum(i0[sel], bounds[rs])
        hi = np.minimum(i1[sel] - 1, bounds[np.minimum(rs + 1, bounds.size - 1)])
        ok = lo <= hi
        sel, lo, hi = sel[ok], lo[ok], hi[ok]
        if sel.size == 0:
            continue
        ax, az = xa[sel], za[sel]
        # Find the first k in [lo, hi] where the edge k -> k+1 no longer rises above
        # the line from A through vertex k (then k is the run's tangent vertex).
        a, b = lo.copy(), hi.copy()
        while True:
            active = a < b
            if not active.any():
                break
            m = (a + b) // 2
            m1 = m + 1
            cross = (sx[m] - ax) * (sz[m1] - sz[m]) - (sz[m] - az) * (sx[m1] - sx[m])
            climbing = active & (cross > 0)
            a = np.where(climbing, m1, a)
            b = np.where(active & ~climbing, m, b)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            s = (sz[a] - az) / (sx[a] - ax)
        better = s > best_s[sel]
        best[sel] = np.where(better, a, best[sel])
        best_s[sel] = np.where(better, s, best_s[sel])
    return best, best_s


class _Hull:
    """A hull being built per clamp pair.

    Its length, its first and last angles, and its straight pieces (batches of rows,
    x0, z0, x1, z1: ends at clamps or on the surface).
    """

    def __init__(self, k: int) -> None:
        self.length = np.zeros(k)
        self.first = np.full(k, np.nan)  # angle of the first segment
        self.last = np.full(k, np.nan)  # angle of the last segment
        self.segments: list[tuple] = []

    @property
    def turning(self) -> np.ndarray:
        """Total turning, rad (the hull is concave: first angle minus last)."""
        return np.abs(self.first - self.last)

    def segment(self, rows, x0, z0, x1, z1) -> None:
        self.segments.append((rows, x0, z0, x1, z1))
        self.length[rows] += np.hypot(x1 - x0, z1 - z0)
        ang = np.arctan2(z1 - z0, x1 - x0)
        self.first[rows] = np.where(np.isnan(self.first[rows]), ang, self.first[rows])
        self.last[rows] = ang

    def chain(self, rows, sx, sz, cum, i, j) -> None:
        """The hull follows the surface from vertex i to vertex j (i <= j)."""
        self.length[rows] += cum[j] - cum[i]
        move = j > i
        if move.any():
            jj = np.maximum(j - 1, 0)
            ang = np.arctan2(sz[j] - sz[jj], sx[j] - sx[jj])
            r = rows[move]
            self.last[r] = ang[move]


def one_sided_batch(sx, sz, xa, za, xb, zb, seg=None) -> _Hull:
    """Membranes where only the surface is in reach, for many clamp pairs at once.

    With no ceiling in reach the membrane is the upper convex hull of the clamps
    and the surface vertices between them. The surface splits into concave runs; on
    each, the slope from a point is unimodal, so tangents are found by vectorised
    binary searches. The hull is wrapped run by run: from the current point to the
    best tangent point, along that run to where leaving it for a later run (or the
    far clamp) is better, and so on. One feature takes one step; every step is a
    batch of numpy operations over all clamp pairs still open.

    Parameters
    ----------
    sx, sz : ndarray of shape (n,), or a :class:`Chains`
        Surface vertices, x non-decreasing, mm (or several surfaces, concatenated).
    xa, za, xb, zb : ndarray of shape (k,)
        Clamp points, mm, xa < xb.
    seg : ndarray of shape (k,) of int, optional
        Each clamp pair's surface, when ``sx`` holds several (a :class:`Chains`).

    Returns the hulls (:class:`_Hull`): ``length`` (mm), ``turning``, ``first`` and
    ``last`` (rad), each of shape (k,), and the straight ``segments``.
    """
    ch = sx if isinstance(sx, Chains) else Chains(np.asarray(sx, float), np.asarray(sz, float))
    sx, sz, bounds, cum = ch.x, ch.z, ch.bounds, ch.cum
    xa, za = np.asarray(xa, dtype=float), np.asarray(za, dtype=float)
    xb, zb = np.asarray(xb, dtype=float), np.asarray(zb, dtype=float)
    k = xa.size
    # The window: vertices strictly between the clamps. A vertex within a hair of a
    # clamp's x is the clamp's own point (the lift keeps it under it), and its
    # vanishing offset would underflow the slope tests: leave it out.
    hair = 1e-12 * (1.0 + np.abs(xa))
    i1 = ch.search(seg, xb - hair, "left")  # window: vertices start .. i1-1
    start = ch.search(seg, xa + hair, "right")
    hull = _Hull(k)
    rows = np.arange(k)
    px, pz = xa.astype(float), za.astype(float)
    # Clamps within a hair of each other (where a floor just touches a ceiling the two
    # hulls meet at a point): the straight piece between them, nothing to search.
    point = xb - xa <= hair
    if point.any():
        hull.segment(rows[point], px[point], pz[point], xb[point], zb[point])
        rows, px, pz, start = rows[~point], px[~point], pz[~point], start[~point]
    for _ in range(bounds.size + 2):
        if rows.size == 0:
            break
        t, st = _tangents(sx, sz, bounds, px, pz, start, i1[rows])
        spb = (zb[rows] - pz) / (xb[rows] - px)
        done = ~(st > spb + 1e-12)
        if done.any():
            d = rows[done]
            hull.segment(d, px[done], pz[done], xb[d], zb[d])
        keep = ~done
        rows, t, px, pz, start = rows[keep], t[keep], px[keep], pz[keep], start[keep]
        if rows.size == 0:
            break
        hull.segment(rows, px, pz, sx[t], sz[t])
        # Follow T's run (the one leaving T to the right) to its exit vertex.
        run = np.searchsorted(bounds, t, side="right") - 1
        r_end = np.minimum(bounds[np.minimum(run + 1, bounds.size - 1)], i1[rows] - 1)
        r_end = np.maximum(r_end, t)
        a, b = t.copy(), r_end.copy()
        while True:
            active = a < b
            if not active.any():
                break
            m = (a + b) // 2
            m1 = m + 1
            # Tangent from vertex m to what lies beyond the run (and the far clamp).
            _, s_out = _tangents(sx, sz, bounds, sx[m], sz[m], np.maximum(r_end, m1), i1[rows])
            s_out = np.maximum(s_out, (zb[rows] - sz[m]) / (xb[rows] - sx[m]))
            # Stay on the run while its next edge does not fall below that tangent (ties
            # stay, so collinear stretches are taken whole and every step ends a run).
            e_up = (sz[m1] - sz[m]) - s_out * (sx[m1] - sx[m])
            stay = active & (e_up >= 0)
            a = np.where(stay, m1, a)
            b = np.where(active & ~stay, m, b)
        hull.chain(rows, sx, sz, cum, t, a)
        px, pz = sx[a], sz[a]
        start = a + 1
    if rows.size:  # pragma: no cover - every step leaves a run, so this cannot happen
        raise RuntimeError(f"hull wrapping did not finish for {rows.size} clamp pairs")
    return hull


def two_sided_batch(fx, fz, cx, cz, cu, ch, xa, za, xb, zb, eps: float, seg=None):
    """Shortest paths between a floor and a ceiling for many problems at once, by hulls.

    The floor is ``fx, fz``; problem k's ceiling is ``cx, cz`` placed at
    (x + cu[k], z + ch[k]) (a finger shifted by u and lifted by H); both are
    straight between their vertices (x non-decreasing), the floor under the
    ceiling. The path runs from (xa, za) to (xb, zb), points between them.

    The floor-only path (its upper hull H) bounds the true one P from above: where P
    ran above H it would touch only the ceiling and so be convex there, while H is
    concave and they meet at both ends. So P passes through every point where H
    touches the floor, and only the straight pieces of H that cross the ceiling
    change: each is the same problem between the piece's ends with the sides
    swapped (the ceiling-only path, its lower hull, bounds P from below), and so on.
    A piece that crosses has a vertex of the other side beyond it, so every round
    splits the problems that remain; each round is one batch of hulls
    (:func:`one_sided_batch`) and tangent searches over all of them. As exact as
    :func:`shortest_path`, without a loop over vertices in Python.

    A vertex within a hair (1e-12, relative) of an end's x is taken as the end's own
    point, so an end at a wall must be on the corridor there (at the floor's top, under
    the ceiling's foot), as the solver's clamps and pins are: an end drawn at the
    wrong side of a wall a rounding away has the path pass through the wall.

    A crossing of at most ``eps`` (mm) is taken as touching. The floor may be a
    :class:`Chains` of several surfaces, problem k's being ``seg[k]``.

    Returns
    -------
    length : ndarray of shape (k,), mm
    turning : ndarray of shape (k,), rad: an upper bound on each path's total turning
    """
    floor = fx if isinstance(fx, Chains) else Chains(np.asarray(fx, float), np.asarray(fz, float))
    ceiling = Chains(np.asarray(cx, dtype=float), -np.asarray(cz, dtype=float))
    seg = None if seg is None else np.asarray(seg, dtype=np.intp)
    cu, ch = np.asarray(cu, dtype=float), np.asarray(ch, dtype=float)
    # Each side in its own frame, as a surface to wrap from above: the floor as it is,
    # the ceiling in its own x and upside down (x - u, -(z - H)). A frame change maps
    # a point of problem k by x -> x -/+ u, z -> -z + H, and negates angles.
    sides = [floor, ceiling]

    def other_frame(on_floor, k, x, z):
        if on_floor:
            return x - cu[k], ch[k] - z
        return x + cu[k], ch[k] - z

    k = np.arange(np.size(xa))
    xa, za = np.asarray(xa, dtype=float), np.asarray(za, dtype=float)
    xb, zb = np.asarray(xb, dtype=float), np.asarray(zb, dtype=float)
    levels = []  # per round: its problems' results and how they attach to their parents
    on_floor = True
    while True:  # every round splits what remains (see above), so this ends
        side = sides[0 if on_floor else 1]
        own_seg = None if (seg is None or not on_floor) else seg[k]
        hull = one_sided_batch(side, None, xa, za, xb, zb, seg=own_seg)
        res = {
            "length": hull.length,
            "turning": hull.turning,
            "first": hull.first,
            "last": hull.last,
        }
        levels.append(res)
        if not hull.segments:
            break
        p, x0, z0, x1, z1 = (np.concatenate(v) for v in zip(*hull.segments, strict=True))
        # Each straight piece, in the other side's frame: does that side reach over it?
        other = sides[1 if on_floor else 0]
        other_seg = None if (seg is None or on_floor) else seg[k[p]]
        qx0, qz0 = other_frame(on_floor, k[p], x0, z0)
        qx1, qz1 = other_frame(on_floor, k[p], x1, z1)
        hair = 1e-12 * (1.0 + np.abs(qx0) + np.abs(qx1))
        i0 = other.search(other_seg, qx0 + hair, "right")
        i1 = other.search(other_seg, qx1 - hair, "left")
        _, slope = _tangents(other.x, other.z, other.bounds, qx0, qz0, i0, i1)
        with np.errstate(divide="ignore", invalid="ignore"):
            own = (qz1 - qz0) / (qx1 - qx0)
            # A vertex beyond the piece crosses it: by more than eps at the far end,
            # by less nearer its start (a slope test; in reach of one that counts).
            cross = (i0 < i1) & (slope > own + eps / (qx1 - qx0))
        if not cross.any():
            break
        c = np.flatnonzero(cross)
        res.update(
            child_of=p[c],
            seg_len=np.hypot(x1[c] - x0[c], z1[c] - z0[c]),
            seg_ang=np.arctan2(z1[c] - z0[c], x1[c] - x0[c]),
            at_start=x0[c] == xa[p[c]],
            at_end=x1[c] == xb[p[c]],
        )
        k, xa, za, xb, zb = k[p[c]], qx0[c], qz0[c], qx1[c], qz1[c]
        on_floor = not on_floor
    # Each round's paths into its parents', deepest first (angles negate with the frame).
    for parent, child in zip(levels[-2::-1], levels[:0:-1], strict=True):
        p = parent["child_of"]
        first, last = -child["first"], -child["last"]
        np.add.at(parent["length"], p, child["length"] - parent["seg_len"])
        extra = (
            child["turning"] + np.abs(first - parent["seg_ang"]) + np.abs(last - parent["seg_ang"])
        )
        # At its ends a new path turns from the hull's neighbours, not from the piece
        # it replaces: at most by the angles between them more (a bound stays a bound).
        np.add.at(parent["turning"], p, extra)
        parent["first"][p[parent["at_start"]]] = first[parent["at_start"]]
        parent["last"][p[parent["at_end"]]] = last[parent["at_end"]]
    return levels[0]["length"], levels[0]["turning"]
