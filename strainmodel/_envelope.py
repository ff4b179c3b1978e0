"""Upper envelopes of line segments: polylines with walls, cracks closed, corners kept.

Below the surfaces (a mesh's or a height map's sections) and the offset curves (a
profile dilated by a disc), which both take the upper envelope of many segments.
"""

from __future__ import annotations

import numpy as np

__all__ = ["closed_cracks", "segment_envelope", "without_collinear"]


def segment_envelope(xa, za, xb, zb, crack: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The upper envelope of line segments in (x, z) as a polyline with walls.

    Exact: where the top segment changes between two breakpoints, the crossing becomes
    a breakpoint and the envelope is taken again, until none is left (once for a
    terrain's faces, which do not overlap). The work grows with the segments times the
    breakpoints each spans.

    Parameters
    ----------
    xa, za, xb, zb : array_like of shape (n,), mm
        Segment k runs from (xa[k], za[k]) to (xb[k], zb[k]), its ends in any order;
        vertical ones are skipped (the envelope's walls come from its jumps).
    crack : float, mm
        Gaps narrower than it are closed (pieces that should meet but do not quite: a
        mesh's T-junctions, rounding); 0: none.

    Returns
    -------
    x : ndarray, mm
        Non-decreasing, two vertices at one x where the envelope jumps (empty when
        every segment is vertical).
    z : ndarray, mm
        -inf over x no segment covers.

    Examples
    --------
    Two overlapping ramps cross at x = 1:

    >>> import numpy as np
    >>> import strainmodel as sm
    >>> x, z = sm.segment_envelope([0, 0], [0, 2], [2, 2], [2, 0])
    >>> x.tolist(), z.tolist()
    ([0.0, 1.0, 2.0], [2.0, 1.0, 2.0])
    """
    xa, za, xb, zb = (np.asarray(v, dtype=float).ravel() for v in (xa, za, xb, zb))
    swap = xb < xa
    xa, xb = np.where(swap, xb, xa), np.where(swap, xa, xb)
    za, zb = np.where(swap, zb, za), np.where(swap, za, zb)
    # Vertical ones, and those within rounding of it (their slopes would be noise): the
    # envelope's jumps stand for them.
    keep = xb - xa > 1e-12 * (1.0 + np.abs(xa))
    xa, za, xb, zb = xa[keep], za[keep], xb[keep], zb[keep]
    if not xa.size:
        return np.zeros(0), np.zeros(0)
    slope = (zb - za) / (xb - xa)
    bx = np.unique(np.concatenate([xa, xb]))
    for _ in range(64):  # each round splits every interval whose top changes
        left, right, top_left, top_right = _limits(bx, xa, za, xb, zb, slope)
        s0, s1 = top_right[:-1], top_left[1:]
        i = np.flatnonzero((s0 >= 0) & (s1 >= 0) & (s0 != s1))
        s0, s1 = s0[i], s1[i]
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = (zb[s1] - slope[s1] * xb[s1] - zb[s0] + slope[s0] * xb[s0]) / (
                slope[s0] - slope[s1]
            )
        xc = xc[np.isfinite(xc) & (xc > bx[i]) & (xc < bx[i + 1])]
        if not xc.size:
            break
        bx = np.union1d(bx, xc)
    m = bx.size
    # A jump is a wall; where the pieces meet up to rounding they are one vertex.
    with np.errstate(invalid="ignore"):
        close = np.isfinite(left) & np.isfinite(right)
        close &= np.abs(left - right) <= 1e-12 * (1.0 + np.abs(left))
    jump = (left != right) & ~close
    jump[0] = jump[-1] = False
    first = left.copy()
    first[0] = right[0]
    x = np.concatenate([bx, bx[jump]])
    z = np.concatenate([first, right[jump]])
    order = np.argsort(np.concatenate([2 * np.arange(m), 2 * np.flatnonzero(jump) + 1]))
    if crack > 0:
        return closed_cracks(x[order], z[order], crack)
    return x[order], z[order]


def _limits(bx, xa, za, xb, zb, slope):
    """The envelope's limits at each breakpoint: (left, right, top_left, top_right).

    Its value from the left and from the right, and which segment is on top just left
    and just right of it (-1: none).
    """
    ia = np.searchsorted(bx, xa)
    ib = np.searchsorted(bx, xb)
    n = ib - ia + 1  # breakpoints each segment spans, its ends included
    seg = np.repeat(np.arange(xa.size), n)
    k = np.repeat(ia, n) + (np.arange(seg.size) - np.repeat(np.cumsum(n) - n, n))
    zk = za[seg] + slope[seg] * (bx[k] - xa[seg])
    zk = np.where(k == ia[seg], za[seg], np.where(k == ib[seg], zb[seg], zk))
    m = bx.size
    out = []
    for side, rank in ((k > ia[seg], -slope), (k < ib[seg], slope)):
        # Just left of a breakpoint the top segment is the highest there, then the
        # least steep; just right of it the highest, then the steepest.
        j = np.flatnonzero(side)
        order = np.lexsort((rank[seg[j]], zk[j], k[j]))
        kk = k[j][order]
        last = np.r_[kk[1:] != kk[:-1], True]
        value = np.full(m, -np.inf)
        value[kk[last]] = zk[j][order][last]
        top = np.full(m, -1)
        top[kk[last]] = seg[j][order][last]
        out += [value, top]
    left, top_left, right, top_right = out
    return left, right, top_left, top_right


def closed_cracks(x: np.ndarray, z: np.ndarray, crack: float) -> tuple[np.ndarray, np.ndarray]:
    """An envelope (:func:`segment_envelope`) with its gaps narrower than ``crack`` closed.

    Pieces that should meet but do not quite (a mesh's T-junctions, rounding) leave a gap
    with nothing under it (z = -inf at both its ends): nothing can fall into it.
    """
    gap = ~np.isfinite(z)
    i = np.flatnonzero(gap[1:-2] & gap[2:-1]) + 1  # a gap's two vertices, i and i + 1
    i = i[(x[i + 1] - x[i] < crack) & np.isfinite(z[i - 1]) & np.isfinite(z[i + 2])]
    if not i.size:
        return x, z
    keep = np.ones(x.size, dtype=bool)
    keep[i] = keep[i + 1] = False
    return x[keep], z[keep]


def without_collinear(x: np.ndarray, z: np.ndarray, tolerance: float = 1e-12):
    """A polyline without repeated points and without vertices that say nothing.

    The points dropped lie within ``tolerance`` mm of the polyline kept (Douglas-Peucker,
    GEOS's): a flat plate's samples go, walls and corners stay. What makes a section
    cost what its shape holds.
    """
    import shapely

    same = np.r_[False, (x[1:] == x[:-1]) & (z[1:] == z[:-1])]
    x, z = x[~same], z[~same]
    if x.size < 3:
        return x, z
    line = shapely.LineString(np.c_[x, z]).simplify(tolerance, preserve_topology=False)
    pts = np.asarray(line.coords)
    return pts[:, 0], pts[:, 1]
