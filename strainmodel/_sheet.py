"""The membrane as a sheet: one latex sheet, clamped at its two ends, under the finger.

Every other level is a set of strings along x, one per strip: exact where the surface
does not change across a strip's neighbourhood. The strips are printed on one sheet,
though, clamped along the finger's two sides (x = clamps) and free along its other two
edges (the sheet's ends in y). This module solves that sheet: its height w(x, y)
between the surface below and the finger's 3-D bottom above (the footprint), the
finger placed as images place it (its lift from the whole footprint, features sunk
under a fixed height), in equilibrium under a pretension with components T_x along x
and T_y = ``tension_ratio`` * T_x across.

The energy (per unit of T_x) is the small-slope membrane's,

    U = 1/2 integral (w_x^2 + r w_y^2) dx dy,   r = T_y / T_x,

minimised over s(x, y) <= w <= g(x - X, y - Y) + H with w held at the finger's bottom
along the clamps. At r = 0 every line of constant y is on its own, and its minimiser
under two obstacles is the taut string (the shortest path in its corridor minimises
the integral of any strictly convex function of the slope, w_x^2 among them), so the
strips' answer is the sheet's at r = 0, exactly. Each strip's strain is then read from
the sheet as the strip model reads it: its elongation, the length along x
(sqrt(1 + w_x^2) integrated) less the length at rest, averaged over the strip's width,
over the gauge. Where it fails: the tension is the pretension everywhere (the
stretching an indentation adds to it, which in a strip changes nothing of the shape,
would make a sheet's T_y / T_x vary where the sheet is pressed), the membrane has no
thickness and no bending stiffness (the taut level, in 2-D), and the small-slope
energy weighs the coupling across y by w_y^2 where a sheet's area term would weigh it
by the slopes in both directions together: steep flanks pulled across y are coupled
less than this model says.

Numerically: P1 elements (scikit-fem) on a tensor grid split into right triangles, whose
stiffness for this energy is the five-point stencil, an M-matrix (assembled from the
axes' 1-D elements: the same matrix as the 2-D assembly's, ten times faster); the two
obstacles at the nodes by a primal-dual active set (semismooth Newton), which on an
M-matrix reaches the exact discrete minimiser in finitely many steps; it starts from
each row's lower convex hull under the finger (the strips' rest: exact at r = 0) or the
last grid's answer. The grid holds the finger's vertices, the clamps, the strips' and
the footprint's edges, and is fine where the surface is in reach (and some way out from
it), graded to a coarse spacing set by the first grid's, not by a small contact's; it
is halved everywhere until the grids' differences give a bound within the tolerance
(measured, the error quarters on each halving once the grid is fine enough; a strip
whose differences have not settled so is bounded by three times the larger of its last
two: :func:`_bound`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._errors import (
    ParameterError,
    as_coordinates,
    check_finite,
    check_positive,
    check_scan_grid,
    fmt,
    gauge_of,
)
from ._features import Plate
from ._footprint import Footprint
from ._placement import Placement, check_placement, sunk_profile
from ._surfaces import Surface
from .parallel import client as dask_client

__all__ = ["SheetSolution", "sheet_coupling", "sheet_image", "solve_sheet"]

#: the first grid's spacing where the surface is in reach, mm
FIRST_SPACING = 0.1
#: :func:`sheet_coupling`'s grid is this many times as coarse as the first
ESTIMATE_COARSENING = 2.0
#: at most this many halvings of it
MAX_HALVINGS = 3
#: away from the surface the grid grows to this many times FIRST_SPACING on the first
#: grid, no more, and is halved with the fine part on every grid after it (so that the
#: error everywhere falls with the halvings)
COARSE_FACTOR = 4.0
#: the fine grid reaches this far out from where the surface is in reach, mm, on a
#: first grid of FIRST_SPACING (in proportion to a finer first grid's spacing)
ZONE_PAD = 0.5
#: no grid of more nodes than this is solved (a feature as large as the sheet, a step,
#: puts the fine spacing over much of it): the answer then keeps the last bound
MAX_NODES = 250_000
#: the active-set iterations one solve may take before it is said not to have finished
MAX_ACTIVE_SET_STEPS = 200
#: heights within this of a bound are on it, mm (what the sparse solves round to on
#: the finest grids, well above the doubles' own rounding)
_ROUNDING = 1e-9

#: the largest tension ratio (T_y / T_x): a sheet pulled across a thousand times harder
#: than along reads one strain on every strip already; beyond, the solver's matrices lose
#: their precision (at 1e12 its bound missed the tolerance by 80 times, at 1e16 a factor
#: was singular)
MAX_TENSION_RATIO = 1000.0


def check_tension_ratio(value) -> float:
    """``tension_ratio`` (T_y / T_x), finite, in [0, :data:`MAX_TENSION_RATIO`]."""
    ratio = check_finite("tension_ratio", value, "(T_y / T_x)")
    if not 0.0 <= ratio <= MAX_TENSION_RATIO:
        raise ParameterError(
            f"tension_ratio={ratio:.12g} (T_y / T_x) must lie in 0..{fmt(MAX_TENSION_RATIO)}"
        )
    return ratio


@dataclass(frozen=True)
class SheetSolution:
    """One sheet solve: the strips' strains, their bounds, and the sheet itself.

    Parameters
    ----------
    strain : ndarray of shape (n_strips,)
        Each strip's strain (its elongation averaged over its width, over the gauge).
    bound : ndarray of shape (n_strips,)
        How far each may be from the exact sheet's (strain), from the last three grids
        (:func:`solve_sheet`); infinite where fewer were solved (a grid of more than
        MAX_NODES nodes is not).
    tension_ratio : float
        T_y / T_x.
    lift : float, mm
        The finger's lift H.
    x, y : ndarray, mm
        The last grid's lines, in the finger's coordinates.
    w : ndarray of shape (y.size, x.size), mm
        The sheet's height on that grid.
    grids : int
        Grids solved (each halving the last's spacing where the surface is in reach).
    nodes : int
        The last grid's nodes.

    Examples
    --------
    >>> import strainmodel as sm
    >>> fp = sm.Footprint.uniform(sm.notch_profile(5.0, margin=4.5), 8.0)
    >>> s = sm.solve_sheet(fp, sm.BraillePlate("a"), (-2.5, 0.0), [0.0, 2.0], 1.0,
    ...                    tension_ratio=1.0, placement=sm.FixedHeight(0.2), tolerance=1e-3)
    >>> s.w.shape == (s.y.size, s.x.size), bool(s.strain[1] > 0), s.grids
    (True, True, 3)
    """

    strain: np.ndarray
    bound: np.ndarray
    tension_ratio: float
    lift: float
    x: np.ndarray
    y: np.ndarray
    w: np.ndarray
    grids: int
    nodes: int

    #: which level answered
    level = "sheet"


def solve_sheet(
    footprint: Footprint,
    surface: Surface,
    position,
    strip_offsets,
    strip_width: float = 0.0,
    *,
    tension_ratio: float = 0.0,
    clamps=None,
    gauge: float | None = None,
    placement: Placement | None = None,
    span=None,
    tolerance: float = 1e-4,
) -> SheetSolution:
    """The strips' strains with the membrane as one sheet over the finger's footprint.

    Parameters
    ----------
    footprint : Footprint
        The finger's bottom in 3-D (its own coordinates).
    surface : Surface
        What is under it (a BraillePlate, ShapePlate, HeightMap, ...).
    position : (x, y), mm
        Where the finger's origin is over the surface.
    strip_offsets : sequence of float, mm
        Each strip's y in the finger's coordinates.
    strip_width : float, mm
        Each strip's strain is averaged over this width (0: its centre line).
    tension_ratio : float
        T_y / T_x, >= 0 (0: the strips' answer).
    clamps : (float, float), mm, optional
        Where the sheet is clamped in x (finger coordinates); default the span common
        to the footprint's sections.
    gauge : float, mm, optional
        Length the elongation is divided by; default the clamp distance.
    placement : Riding or FixedHeight, optional
        Where the finger sits (default riding contact), as images place it.
    span : (float, float), mm, optional
        The sheet's extent in y (finger coordinates); default the footprint's.
    tolerance : float
        The strain accuracy asked (> 0): grids are halved until two agree to it.

    Returns
    -------
    SheetSolution

    Examples
    --------
    >>> import strainmodel as sm
    >>> fp = sm.Footprint.uniform(sm.notch_profile(5.0, margin=4.5), 8.0)
    >>> s = sm.solve_sheet(fp, sm.BraillePlate("a"), (-2.5, 0.0), [0.0],
    ...                    placement=sm.FixedHeight(0.2), tolerance=1e-3)
    >>> print(f"{s.strain[0]:.4f}", bool(s.bound[0] <= 1e-3), s.level)
    0.0072 True sheet
    """
    tol = check_positive("tolerance", tolerance, "(strain)")
    sheet = _pose(
        footprint, surface, position, strip_offsets, strip_width, tension_ratio, clamps,
        gauge, placement, span,
    )  # fmt: skip
    return _solve_to(sheet, tol)


def sheet_coupling(
    footprint: Footprint,
    surface: Surface,
    position,
    strip_offsets,
    strip_width: float = 0.0,
    *,
    tension_ratio: float = 0.0,
    clamps=None,
    gauge: float | None = None,
    placement: Placement | None = None,
    span=None,
) -> np.ndarray:
    """What the sheet's coupling across y is estimated to change of each strip's strain.

    The sheet at ``tension_ratio`` less the sheet at ratio 0 (which is the strips'
    answer, exactly), both on one grid twice as coarse as :func:`solve_sheet`'s first:
    the grid's errors, alike in both, mostly cancel in the difference (measured on
    random scenes of up to three dots at ratios 0.1 to 4: within 20 % of the difference
    on fine grids, mostly within 7 %). Zero, with nothing solved, where the surface is
    nowhere in reach of the sheet at rest (it lies as the strips do) or at ratio 0. Its
    cost is about a sixth of a solve's; an image at ``level="auto"`` solves the sheet
    only where twice this is above the tolerance.

    Parameters
    ----------
    footprint, surface, position, strip_offsets, strip_width
        As for :func:`solve_sheet`.
    tension_ratio, clamps, gauge, placement, span
        As for :func:`solve_sheet`.

    Returns
    -------
    ndarray of shape (n_strips,)
        Strain: the sheet's strain less the strips', estimated, per strip.

    Examples
    --------
    >>> import strainmodel as sm
    >>> fp = sm.Footprint.uniform(sm.notch_profile(5.0, margin=4.5), 8.0)
    >>> a = sm.BraillePlate("a")
    >>> kw = dict(placement=sm.FixedHeight(0.2), tension_ratio=1.0)
    >>> [f"{v:.4f}" for v in sm.sheet_coupling(fp, a, (-2.5, 0.0), [0.0, 2.0], 1.0, **kw)]
    ['0.0009', '0.0005']
    >>> sm.sheet_coupling(fp, a, (-12.0, 0.0), [0.0, 2.0], 1.0, **kw)  # nothing in reach
    array([0., 0.])
    """
    sheet = _pose(
        footprint, surface, position, strip_offsets, strip_width, tension_ratio, clamps,
        gauge, placement, span,
    )  # fmt: skip
    return sheet.coupling()


def _pose(footprint, surface, position, strip_offsets, strip_width, tension_ratio, clamps,
          gauge, placement, span) -> _Sheet:  # fmt: skip
    """The sheet's scene, every parameter checked (:func:`solve_sheet`'s)."""
    if not isinstance(footprint, Footprint):
        raise ParameterError(f"footprint={footprint!r} must be a strainmodel.Footprint")
    if not isinstance(surface, Surface):
        raise ParameterError(f"surface={surface!r} must be a strainmodel Surface")
    pos = as_coordinates("position", position)
    if pos.size != 2:
        raise ParameterError(f"position must be (x, y) in mm, not {pos.size} numbers")
    px, py = (check_finite("position", v, "mm") for v in pos)
    offsets = as_coordinates("strip_offsets", strip_offsets)
    if offsets.size == 0:
        raise ParameterError("strip_offsets is empty: give each strip's y in mm")
    for v in offsets:
        check_finite("strip_offsets", v, "mm")
    width = check_finite("strip_width", strip_width, "mm")
    if width < 0:
        raise ParameterError(f"strip_width={fmt(width)} mm must be >= 0")
    ratio = check_tension_ratio(tension_ratio)
    place = check_placement(placement, None)
    bands = footprint.bands
    if clamps is None:
        ca = max(float(p.x[0]) for _, _, p in bands)
        cb = min(float(p.x[-1]) for _, _, p in bands)
    else:
        c = as_coordinates("clamps", clamps)
        if c.size != 2:
            raise ParameterError(f"clamps must be (x0, x1) in mm, not {c.size} numbers")
        ca, cb = (check_finite("clamps", v, "mm") for v in c)
    if not cb > ca:
        raise ParameterError(f"clamps=({fmt(ca)}, {fmt(cb)}) mm: the second must be > the first")
    gauge = gauge_of(gauge, ca, cb)
    if span is None:
        ya, yb = min(b[0] for b in bands), max(b[1] for b in bands)
    else:
        s = as_coordinates("span", span)
        if s.size != 2:
            raise ParameterError(f"span must be (y0, y1) in mm, not {s.size} numbers")
        ya, yb = (check_finite("span", v, "mm") for v in s)
    if not yb > ya:
        raise ParameterError(f"span=({fmt(ya)}, {fmt(yb)}) mm: the second must be > the first")
    if yb - ya < FIRST_SPACING:
        raise ParameterError(
            f"span=({fmt(ya)}, {fmt(yb)}) mm: a sheet {fmt(yb - ya)} mm wide is no sheet (at "
            f"least {fmt(FIRST_SPACING)} mm; an image's strips of no width make their own "
            "footprint that wide: give the finger's footprint, a strip_width or a span)"
        )
    half = width / 2.0
    for o in offsets:
        if o - half < ya - 1e-12 or o + half > yb + 1e-12:
            raise ParameterError(
                f"strip_offsets: a strip at y={fmt(float(o))} mm, {fmt(width)} mm wide, "
                f"is not on the sheet (span {fmt(ya)} to {fmt(yb)} mm)"
            )
    strips = [(float(o) - half, float(o) + half) for o in offsets]
    return _Sheet(footprint, surface, px, py, place, (ca, cb), (ya, yb), ratio, strips, gauge)


def _solve_to(sheet: _Sheet, tol: float) -> SheetSolution:
    """:func:`solve_sheet` on a posed sheet: grids halved until the bound is ``tol``."""
    strips, ratio = sheet.strips, sheet.ratio
    h, diffs, last, w, grid, prev = sheet.first_spacing(), [], None, None, None, None
    bound = np.full(len(strips), np.inf)
    for _ in range(MAX_HALVINGS + 1):
        grid = sheet.grid(h)
        if prev is not None and grid[0].size * grid[1].size > MAX_NODES:
            break  # the bound stays the last grid's (above the tolerance, or infinite)
        w = sheet.solve(grid, prev)
        prev = (*grid, w.reshape(grid[1].size, grid[0].size))
        strain = sheet.strain(grid, w)
        if last is not None:
            diffs.append(np.abs(strain - last))
        if len(diffs) > 1:
            bound = _bound(diffs[-2], diffs[-1])
            if (bound <= tol).all():
                break
        last, h = strain, h / 2.0
    xs, ys, w = prev  # the last grid solved
    return SheetSolution(
        strain=strain,
        bound=bound,
        tension_ratio=ratio,
        lift=sheet.lift,
        x=xs,
        y=ys,
        w=w,
        grids=len(diffs) + 1,
        nodes=xs.size * ys.size,
    )


#: a strip's last two differences (grid to grid) fall by a factor in this range where
#: its grids converge as their spacing squared (4: second order); outside it they have
#: not settled
SETTLED = (2.5, 8.0)


def _bound(before: np.ndarray, last: np.ndarray) -> np.ndarray:
    """Each strip's bound from its last two grid-to-grid differences (strain).

    Where they have settled into second order (their ratio in :data:`SETTLED`), as the
    elastic level's: 1.5 times the last, or a quarter of the one before where larger
    (measured, the difference quarters on each halving once the grid is below
    0.05 mm). Where they have not (a strip in the grid's graded part beside a contact
    at a low tension ratio: ratios of 0.6 to 10 measured, and the answer then off by up
    to twice the settled rule's bound), three times the larger of the two: against
    grids two halvings finer, the error was at most 0.6 of it in the scenes that
    failed the settled rule (the grids' differences there fall by 1.1 to 2.5 a halving,
    or grow, before they settle).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = before / last
    settled = ((before == 0) & (last == 0)) | ((ratio >= SETTLED[0]) & (ratio <= SETTLED[1]))
    return np.where(settled, np.maximum(1.5 * last, 0.25 * before), 3.0 * np.maximum(before, last))


class _Sheet:
    """One scene's sheet: the placement, the obstacles on any grid, the solver."""

    def __init__(self, footprint, surface, px, py, place, clamps, span, ratio, strips, gauge):
        self.footprint, self.surface, self.px, self.py = footprint, surface, px, py
        self.clamps, self.span, self.ratio = clamps, span, ratio
        self.strips, self.gauge = strips, gauge  # each strip's (y0, y1); the gauge, mm
        base = footprint.base
        ids, lifts = surface.feature_lifts(footprint, py, np.array([px]), 0.0, 1e-7)
        lifts = np.asarray(lifts, dtype=float).reshape(len(ids), 1)
        riding = max(float(lifts.max(initial=-np.inf)), base)
        self.lift = max(float(place.combine(np.array([riding]))[0]), base)
        sinks = np.where(np.isfinite(lifts[:, 0]), np.maximum(lifts[:, 0] - self.lift, 0.0), 0.0)
        if not place.yields:
            sinks = np.zeros_like(sinks)
        self.sinks = {int(i): float(d) for i, d in zip(ids, sinks, strict=True)}
        self._rows: dict = {}  # y -> the section as placed (a Plate or a Profile)
        self._rests: dict = {}  # the grid -> the sheet at rest on it
        self._stiff: tuple = (None, None)  # the grid and its stiffness
        self._corners = _corners(footprint, *clamps)
        self._reach = self._in_reach()

    # -- the obstacles ---------------------------------------------------------------

    def _section(self, y: float):
        """The surface's section at finger y, its features sunk as placed."""
        if y not in self._rows:
            ca, cb = self.clamps
            sec, ids = self.surface.section_features(
                self.py + y, self.px + ca - 1.0, self.px + cb + 1.0
            )
            d = np.array([self.sinks.get(int(i), 0.0) for i in ids])
            if (d > 0).any():
                if isinstance(sec, Plate):
                    items = []
                    for f, xc, dk in zip(sec.features, sec.centres, d, strict=True):
                        g = f.lowered(float(dk))
                        if g is not None:
                            items.append((g, float(xc)))
                    sec = Plate(items)
                else:
                    sec = sunk_profile(sec, d)
            self._rows[y] = sec
        return self._rows[y]

    def floor(self, xs, ys) -> np.ndarray:
        """The surface under the grid (ys.size, xs.size), mm."""
        out = np.empty((ys.size, xs.size))
        lab = self.px + xs
        for j, y in enumerate(ys):
            sec = self._section(float(y))
            out[j] = sec.height_at(lab) if isinstance(sec, Plate) else sec.upper(lab)
        return out

    def ceiling(self, xs, ys) -> np.ndarray:
        """The finger's bottom over the grid, lifted (ys.size, xs.size), mm.

        Where no band of the footprint is over a row (between the strips of a finger
        given as its strips' sections), the lowest of the bands: the face goes on.
        """
        out = np.full((ys.size, xs.size), np.inf)
        lowest = np.full(xs.size, np.inf)
        for y0, y1, prof in self.footprint.bands:
            g = prof.lower(xs)
            lowest = np.minimum(lowest, g)
            rows = (ys >= y0) & (ys <= y1)
            if rows.any():
                out[rows] = np.minimum(out[rows], g[None, :])
        bare = np.isinf(out[:, 0])
        out[bare] = lowest
        return out + self.lift

    def _in_reach(self):
        """Where the surface can push the sheet: (x0, x1, y0, y1) in finger mm, or None.

        Found on a coarse grid of the sheet (rows every 0.05 mm): the nodes where the
        surface stands above the sheet at rest (the finger's bottom, lifted).
        """
        from scipy.interpolate import RegularGridInterpolator

        ca, cb = self.clamps
        ya, yb = self.span
        coarse = (
            _lines([ca, cb, *self._corners], ca, cb, None, FIRST_SPACING, FIRST_SPACING),
            _lines([ya, yb], ya, yb, None, FIRST_SPACING, FIRST_SPACING),
        )
        nothing = np.full((coarse[1].size, coarse[0].size), -np.inf)
        rest = self.solve(coarse, None, nothing).reshape(nothing.shape)
        xs = np.linspace(ca, cb, max(int((cb - ca) / 0.02), 2) + 1)
        ys = np.linspace(ya, yb, max(int((yb - ya) / 0.05), 2) + 1)
        yy, xx = np.meshgrid(ys, xs, indexing="ij")
        at = RegularGridInterpolator((coarse[1], coarse[0]), rest)((yy, xx))
        # (the rest sheet between the coarse grid's nodes: within its chords of it, which
        # only widens the zone where the finger's own curves dip below them)
        above = self.floor(xs, ys) > np.minimum(at, self.ceiling(xs, ys)) + 1e-9
        if not above.any():
            return None
        jj, ii = np.nonzero(above)
        return xs[ii.min()], xs[ii.max()], ys[jj.min()], ys[jj.max()]

    def rest_level(self, xs, ys) -> np.ndarray:
        """A start for the sheet at rest (ys.size, xs.size), mm: the strips at rest.

        Each row's lower convex hull of the finger's bottom between the clamps: the
        discrete string at rest under it, so the sheet's rest at ratio 0 exactly (the
        active set then settles at once), and near it at any other (where the sheet's
        rest leaves the strips' only by the coupling across the finger's features). From
        a start on the finger instead, the active set lets go of the finger a ring of
        nodes a step: dozens of steps under a bump.
        """
        ceil = self.ceiling(xs, ys)
        out = np.empty_like(ceil)
        hulls: dict = {}
        for j, row in enumerate(ceil):
            key = row.tobytes()  # (a finger's rows repeat: a band's rows are one row)
            if key not in hulls:
                hulls[key] = _lower_hull(xs, row)
            out[j] = hulls[key]
        return out

    # -- the grid --------------------------------------------------------------------

    def first_spacing(self) -> float:
        """The first grid's fine spacing, mm.

        FIRST_SPACING, or a quarter of the contact's smaller extent where that is less
        (a small feature gets nodes across it).
        """
        if self._reach is None:
            return FIRST_SPACING
        x0, x1, y0, y1 = self._reach
        return float(np.clip(min(x1 - x0, y1 - y0) / 4.0, 0.005, FIRST_SPACING))

    def grid(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Grid lines (xs, ys), finger mm.

        Fine (``h``) where the surface is in reach, graded to coarse elsewhere, through
        every vertex of the finger, the clamps and the strips' and bands' edges. Coarse
        is COARSE_FACTOR * FIRST_SPACING on the first grid, halved with ``h`` after it:
        a small contact's fine spacing does not set the whole sheet's.
        """
        ca, cb = self.clamps
        ya, yb = self.span
        fixed_x = [ca, cb, *self._corners]
        fixed_y = [ya, yb]
        for y0, y1, _ in self.footprint.bands:
            fixed_y.extend(v for v in (y0, y1) if ya < v < yb)
        for a, b in self.strips:
            fixed_y.extend(v for v in (a, b) if ya <= v <= yb)
        reach = self._reach
        if reach is None:
            zone_x = zone_y = None
        else:
            # Out from the contact the sheet is smooth (straight along x at r = 0), and
            # the grid grows away from it.
            pad = ZONE_PAD * min(self.first_spacing() / FIRST_SPACING, 1.0) + 2.0 * h
            zone_x = (reach[0] - pad, reach[1] + pad)
            zone_y = (reach[2] - pad, reach[3] + pad)
        coarse = COARSE_FACTOR * h * max(FIRST_SPACING / self.first_spacing(), 1.0)
        return (
            _lines(fixed_x, ca, cb, zone_x, h, coarse),
            _lines(fixed_y, ya, yb, zone_y, h, coarse),
        )

    # -- the solve -------------------------------------------------------------------

    def solve(self, grid, start, floor=None, ratio=None) -> np.ndarray:
        """The sheet's heights on ``grid``, flattened row by row, mm.

        From ``start`` (the previous grid's (xs, ys, w), interpolated) where given; over
        ``floor`` (the nodes' heights, mm) in place of the surface where given; under
        ``ratio`` in place of the sheet's own where given.
        """
        from scipy.sparse.linalg import splu

        xs, ys = grid
        nx, ny = xs.size, ys.size
        lo = (self.floor(xs, ys) if floor is None else floor).ravel()
        hi = self.ceiling(xs, ys).ravel()
        lo = np.minimum(lo, hi)  # a feature sunk to the finger touches it, no more
        K = self.stiffness(grid, ratio)
        col = np.tile(np.arange(nx), ny)
        clamped = (col == 0) | (col == nx - 1)
        # Nodes held: the clamps, and where the corridor is shut (a feature sunk to
        # the finger, or the finger on the plate): there the sheet has no choice.
        held = clamped | (hi - lo <= _ROUNDING)
        w = np.where(clamped, hi, np.clip(self._start(grid, start), lo, hi))
        free = np.flatnonzero(~held)
        A = K[free][:, free].tocsc()
        b = -(K[free][:, np.flatnonzero(held)] @ w[held])
        lo_f, hi_f, wf = lo[free], hi[free], w[free]
        c = A.diagonal()
        lam = A @ wf - b
        seen: set = set()
        for _ in range(MAX_ACTIVE_SET_STEPS):
            # Active where the multiplier (or the violation) is more than rounding: a
            # sheet lying on the finger's face with no force on it is degenerate, and
            # its rounding would flip it on and off for ever.
            low = lam + c * (lo_f - wf) > c * _ROUNDING
            up = (-lam + c * (wf - hi_f) > c * _ROUNDING) & ~low
            state = hash((low.tobytes(), up.tobytes()))
            if state in seen:  # settled, or a node on the fence by rounding: either way,
                break  # every node is within _ROUNDING of its bounds and multipliers
            seen.add(state)
            inner = np.flatnonzero(~(low | up))
            on = np.where(low, lo_f, np.where(up, hi_f, wf))
            # Where the start already balances the free nodes (a sheet at rest that
            # lies as started, a grid's start that is its answer), nothing to solve.
            moved = np.abs(on - wf) > _ROUNDING
            wf = on
            if inner.size and (
                moved.any() or np.abs(lam[inner]).max() > c[inner].max() * _ROUNDING
            ):
                fixed = np.flatnonzero(low | up)
                rhs = b[inner] - A[inner][:, fixed] @ wf[fixed]
                # (symmetric positive definite: SuperLU in its symmetric mode, minimum
                # degree on A + A^T, no pivoting: measured 10-25 % faster a solve)
                lu = splu(
                    A[inner][:, inner].tocsc(),
                    permc_spec="MMD_AT_PLUS_A",
                    diag_pivot_thresh=0.0,
                    options={"SymmetricMode": True},
                )
                wf[inner] = lu.solve(rhs)
            lam = A @ wf - b
            lam[inner] = 0.0
        else:  # pragma: no cover - an M-matrix's active sets settle long before
            raise RuntimeError(
                f"the sheet's active set did not settle in {MAX_ACTIVE_SET_STEPS} steps"
            )
        w[free] = np.clip(wf, lo_f, hi_f)
        return w

    def stiffness(self, grid, ratio=None):
        """The stiffness on ``grid`` (kept for the grid's next solve, at rest)."""
        ratio = self.ratio if ratio is None else ratio
        key = (grid[0].tobytes(), grid[1].tobytes(), ratio)
        if self._stiff[0] != key:
            self._stiff = (key, _stiffness(*grid, ratio))
        return self._stiff[1]

    def _start(self, grid, start):
        xs, ys = grid
        if start is None:
            return self.rest_level(xs, ys).ravel()
        px, py, pw = start
        from scipy.interpolate import RegularGridInterpolator

        f = RegularGridInterpolator((py, px), pw, bounds_error=False, fill_value=None)
        yy, xx = np.meshgrid(ys, xs, indexing="ij")
        return f(np.column_stack([yy.ravel(), xx.ravel()]))

    def strain(self, grid, w, ratio=None) -> np.ndarray:
        """Each strip's strain: its elongation (from the sheet at rest) over the gauge."""
        xs, ys = grid
        W = w.reshape(ys.size, xs.size)
        rest = self.solve_rest(grid, ratio)
        return (
            np.array(
                [_length(xs, ys, W, a, b) - _length(xs, ys, rest, a, b) for a, b in self.strips]
            )
            / self.gauge
        )

    def solve_rest(self, grid, ratio=None) -> np.ndarray:
        """The sheet with nothing under it, on ``grid`` (ys.size, xs.size), mm.

        Started from the last grid's rest at the same ratio where there is one (the
        grids are halved in turn), else from :meth:`rest_level`.
        """
        xs, ys = grid
        ratio = self.ratio if ratio is None else ratio
        key = (xs.tobytes(), ys.tobytes(), ratio)
        if key not in self._rests:
            last = self._rests.get(ratio)
            nothing = np.full((ys.size, xs.size), -np.inf)
            rest = self.solve(grid, last, nothing, ratio).reshape(ys.size, xs.size)
            self._rests = {key: rest, ratio: (xs, ys, rest)}
        return self._rests[key]

    def coupling(self) -> np.ndarray:
        """:func:`sheet_coupling` of this scene."""
        if self._reach is None or self.ratio == 0.0:
            return np.zeros(len(self.strips))
        grid = self.grid(ESTIMATE_COARSENING * self.first_spacing())
        apart = [self.strain(grid, self.solve(grid, None, None, r), r) for r in (0.0, self.ratio)]
        return apart[1] - apart[0]


#: a finger's vertex turning by more than this is a corner the grid goes through, rad
CORNER = 0.2


def _corners(footprint: Footprint, a: float, b: float) -> np.ndarray:
    """The x of the footprint's corners strictly between the clamps, mm.

    Its sections' vertices where the bottom turns by more than CORNER (a groove's
    edges, a wall's top and foot), not a sampled curve's: a grid line through every
    vertex of a bump's arcs would put hundreds of lines where a few do.
    """
    out = []
    for _, _, p in footprint.bands:
        ang = np.arctan2(np.diff(p.z), np.diff(p.x))
        turn = np.abs(np.diff(ang))
        out.append(p.x[1:-1][turn > CORNER])
    x = np.concatenate(out) if out else np.zeros(0)
    return np.unique(x[(x > a) & (x < b)])


def _lower_hull(xs: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The lower convex hull of the points (xs, z), at xs (xs increasing)."""
    keep: list = []
    for i in range(xs.size):
        while len(keep) >= 2:
            o, a = keep[-2], keep[-1]
            # a is above the chord from o to i (or on it): not on the lower hull
            if (xs[a] - xs[o]) * (z[i] - z[o]) - (z[a] - z[o]) * (xs[i] - xs[o]) <= 0.0:
                keep.pop()
            else:
                break
        keep.append(i)
    return np.interp(xs, xs[keep], z[keep])


def _lines(fixed, a: float, b: float, zone, h: float, coarse: float) -> np.ndarray:
    """Grid lines over [a, b] through ``fixed``.

    Spacing h in ``zone``, growing by half again a line away from it, up to ``coarse``
    (everywhere ``coarse`` without a zone).
    """
    pts = np.unique(np.clip(np.asarray(fixed, dtype=float), a, b))
    out = [pts]
    if zone is not None:
        z0, z1 = max(zone[0], a), min(zone[1], b)
        if z1 > z0:
            n = max(int(np.ceil((z1 - z0) / h)), 1)
            out.append(np.linspace(z0, z1, n + 1))
            for edge, sign, end in ((z0, -1.0, a), (z1, 1.0, b)):
                step, x = h, edge
                while True:
                    step = min(step * 1.5, coarse)
                    x += sign * step
                    if (x - end) * sign >= 0:
                        break
                    out.append(np.array([x]))
    else:
        n = max(int(np.ceil((b - a) / coarse)), 1)
        out.append(np.linspace(a, b, n + 1))
    lines = np.unique(np.concatenate(out))
    # No two lines closer than a thousandth of h (a fixed line beside a filled one).
    keep = np.r_[True, np.diff(lines) > 1e-3 * h]
    lines = lines[keep]
    lines[-1] = b
    return lines


def _stiffness(xs, ys, ratio: float):
    """The energy's stiffness on the tensor grid, nodes row by row (x fastest).

    P1 on right triangles, assembled by scikit-fem from its 1-D factors: on a tensor grid
    split into right triangles, each triangle's w_x is its leg along x (a row's
    difference) and its w_y its leg along y, so the energy's stiffness is exactly
    diag(m_y) (x) K_x + ratio K_y (x) diag(m_x), with K the 1-D P1 stiffness and m the
    1-D lumped mass (half the cells beside a node) of each axis: the five-point stencil.
    (The 2-D assembly gives the same matrix, to rounding: tests/strainmodel/test_sheet.py,
    ten times slower.)
    """
    import scipy.sparse as sp
    from skfem import Basis, ElementLineP1, MeshLine, asm
    from skfem.models.poisson import laplace, mass

    def factors(lines):
        basis = Basis(MeshLine(lines), ElementLineP1())  # (its nodes in the lines' order)
        return asm(laplace, basis).tocsr(), np.asarray(asm(mass, basis).sum(axis=1)).ravel()

    kx, mx = factors(xs)
    ky, my = factors(ys)
    return (sp.kron(sp.diags(my), kx) + ratio * sp.kron(ky, sp.diags(mx))).tocsr()


def _length(xs, ys, W, a: float, b: float) -> float:
    """Length along x averaged over y in [a, b] (grid lines), mm.

    sqrt(1 + w_x^2) along the grid's lines, as P1 has it; the line at a where a == b.
    """
    dx = np.diff(xs)
    seg = np.hypot(dx[None, :], np.diff(W, axis=1)).sum(axis=1)  # each line's length
    if b - a <= 0:
        return float(np.interp(a, ys, seg))
    ja, jb = np.searchsorted(ys, a - 1e-12), np.searchsorted(ys, b + 1e-12) - 1
    # On each cell between two lines, P1's w_x is the lower or upper triangle's: on a
    # tensor grid split into right triangles the cell's mean length is the mean of its
    # two lines' (each triangle takes one line's slope over half the cell).
    yy = ys[ja : jb + 1]
    return float(np.trapezoid(seg[ja : jb + 1], yy) / (b - a))


def sheet_image(
    footprint: Footprint,
    surface: Surface,
    origin,
    pitch: float,
    nx: int,
    ny: int,
    strip_offsets,
    strip_width: float = 0.0,
    *,
    tension_ratio: float = 0.0,
    clamps=None,
    gauge: float | None = None,
    placement: Placement | None = None,
    span=None,
    tolerance: float = 1e-4,
    workers: int = 1,
    scheduler: str | None = None,
    progress=None,
    strips: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An image at the sheet level: one :func:`solve_sheet` per position.

    The positions are independent: with ``workers`` > 1 they run on a local Dask
    cluster of that many processes, or on the cluster whose scheduler is at
    ``scheduler`` (an address such as ``tcp://host:8786``), a position a task; the
    image is the same to the last bit wherever it ran.

    Given ``strips``, the strips' image of the same scan, a position's sheet is solved
    only where twice :func:`sheet_coupling` is above the tolerance for some strip
    (``auto``): elsewhere the strips' strains stand, their bound that twice the
    estimate (measured on random scenes, the estimate is within 20 % of what the sheet
    changes, mostly within 7 %).

    Parameters
    ----------
    footprint, surface : Footprint, Surface
        As for :func:`solve_sheet`.
    origin : (x, y), mm
        The first position.
    pitch : float, mm
        The step in x and y.
    nx, ny : int
        Positions in x and y, >= 1.
    strip_offsets, strip_width
        As for :func:`solve_sheet`.
    tension_ratio, clamps, gauge, placement, span, tolerance
        As for :func:`solve_sheet`.
    workers : int
        Local Dask worker processes (1: in this process).
    scheduler : str, optional
        A running Dask scheduler's address instead of a local cluster.
    progress : callable(done, total), optional
        Called as positions finish.
    strips : ndarray of shape (n_strips, ny, nx), optional
        The strips' image (strain), for ``auto``.

    Returns
    -------
    image : ndarray of shape (n_strips, ny, nx)
        Strain.
    bound : ndarray of shape (n_strips, ny, nx)
        Each pixel's bound (strain): from the sheet's grids where it was solved, else
        twice the coupling's estimate.
    solved : ndarray of bool, shape (ny, nx)
        Where the sheet was solved.

    Examples
    --------
    >>> import strainmodel as sm
    >>> fp = sm.Footprint.uniform(sm.notch_profile(5.0, margin=4.5), 8.0)
    >>> img, bound, solved = sm.sheet_image(fp, sm.BraillePlate("a"), (-3.0, 0.0), 0.5, 3, 1,
    ...                                  [0.0], placement=sm.FixedHeight(0.2), tolerance=1e-3)
    >>> img.shape, bool(img.max() > 0.005), bool(bound.max() <= 1e-3), solved.all()
    ((1, 1, 3), True, True, np.True_)
    """
    h, nx, ny = check_scan_grid(pitch, nx, ny, workers)
    o = as_coordinates("origin", origin)
    if o.size != 2:
        raise ParameterError(f"origin must be (x, y) in mm, not {o.size} numbers")
    ox, oy = (check_finite("origin", v, "mm") for v in o)
    offsets = list(np.atleast_1d(strip_offsets))
    if strips is not None:
        strips = np.asarray(strips, dtype=float)
        if strips.shape != (len(offsets), ny, nx):
            raise ParameterError(
                f"strips: an image of shape {strips.shape}, not the scan's "
                f"{(len(offsets), ny, nx)} (strips, ny, nx)"
            )
    args = (footprint, surface, offsets, strip_width)
    # (the position goes third: solve_sheet(footprint, surface, position, offsets, width))
    kw = dict(
        tension_ratio=tension_ratio, clamps=clamps, gauge=gauge, placement=placement,
        span=span, tolerance=tolerance,
    )  # fmt: skip
    xs = ox + h * np.arange(nx)
    n, total = len(offsets), nx * ny
    strain, bound = np.empty((n, ny, nx)), np.empty((n, ny, nx))
    solved = np.empty((ny, nx), dtype=bool)

    def task(j: int, i: int) -> tuple:  # _solve_at's arguments after the scene
        return (xs[i], oy + h * j), kw, None if strips is None else strips[:, j, i]

    def put(j: int, i: int, answer) -> None:
        strain[:, j, i], bound[:, j, i], solved[j, i] = answer

    # One position first, here: every parameter checked before any work is sent out.
    put(0, 0, _solve_at(args, *task(0, 0)))
    if progress is not None:
        progress(1, total)
    todo = [(j, i) for j in range(ny) for i in range(nx)][1:]
    client = None if scheduler is None and workers <= 1 else dask_client(scheduler, int(workers))
    try:
        if client is None:
            for done, (j, i) in enumerate(todo, start=2):
                put(j, i, _solve_at(args, *task(j, i)))
                if progress is not None:
                    progress(done, total)
        else:
            from distributed import as_completed

            # The scene (a height map or mesh may be megabytes) sent once to every
            # worker and kept there, not with every task; a position a task, which
            # balances the workers however unevenly the positions cost.
            [scene] = client.scatter([args], broadcast=True)
            futures = {client.submit(_solve_at, scene, *task(j, i), pure=False): (j, i)
                       for j, i in todo}  # fmt: skip
            for done, f in enumerate(as_completed(futures), start=2):
                put(*futures[f], f.result())
                if progress is not None:
                    progress(done, total)
    finally:
        if client is not None:
            cluster = client.cluster if scheduler is None else None
            client.close()
            if cluster is not None:
                cluster.close()
    return strain, bound, solved


def _solve_at(args, position, kw, strips=None) -> tuple[np.ndarray, np.ndarray, bool]:
    """One position: (strain, bound, solved); the strips' ``strips`` where they do."""
    footprint, surface, offsets, width = args
    kw = dict(kw)
    tol = check_positive("tolerance", kw.pop("tolerance"), "(strain)")
    sheet = _pose(
        footprint, surface, position, offsets, width, kw["tension_ratio"], kw["clamps"],
        kw["gauge"], kw["placement"], kw["span"],
    )  # fmt: skip
    if strips is not None:
        est = 2.0 * np.abs(sheet.coupling())
        if (est <= tol).all():
            return np.asarray(strips, dtype=float), est, False
    s = _solve_to(sheet, tol)
    return s.strain, s.bound, True
