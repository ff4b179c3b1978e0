"""The sheet: the strips' answer where it must be, an independent solver, convergence,
and what a sheet can say that strips cannot."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import strainmodel as sm
from strainmodel import _sheet

from . import _membrane_fd as fdm

GROOVE = sm.notch_profile(5.0, margin=4.5)
FOOT = sm.Footprint.uniform(GROOVE, 8.0)
DOT = sm.SphericalCap(1.5, 0.7)


def strips_answer(plate, position, offsets, placement, **kw):
    """The strip model's strain at one position (the image's, strips of no width)."""
    img = sm.predict_image(
        GROOVE, plate, position, 0.5, 1, 1, offsets, footprint=FOOT, placement=placement, **kw
    )
    return img[:, 0, 0]


@settings(max_examples=8, deadline=None)
@given(
    dots=st.lists(  # apart (a plate's caps may not overlap), anywhere under the finger
        st.tuples(st.sampled_from([-3.0, -1.4, 0.2, 1.8]), st.sampled_from([-2.5, -0.9, 0.7, 2.3])),
        min_size=1,
        max_size=3,
        unique=True,
    ),
    x=st.floats(-6.0, 1.0),
    placement=st.sampled_from([sm.Riding(), sm.FixedHeight(0.2), sm.FixedHeight(0.1, 0.5)]),
)
def test_tension_ratio_zero_is_the_strips(dots, x, placement):
    plate = sm.BraillePlate.of_dots(dots, dot=DOT)
    offsets = [-2.0, -0.3, 0.0, 1.1, 2.0]
    sheet = sm.solve_sheet(FOOT, plate, (x, 0.0), offsets, placement=placement, tolerance=1e-5)
    strips = strips_answer(plate, (x, 0.0), offsets, placement)
    assert np.all(np.abs(sheet.strain - strips) <= sheet.bound + 1e-6)
    # (dots at both ends of the sheet put one fine box over all of it: the grid's cap,
    # MAX_NODES, can stop the last halving, and the bound is then the last one reached)
    assert np.all(sheet.bound <= 3e-5)


@pytest.mark.parametrize("ratio", [0.3, 1.0, 4.0])
def test_a_surface_constant_along_y_is_the_strips_at_any_ratio(ratio):
    # A rod along y, longer than the sheet: every section the same circle.
    plate = sm.ShapePlate([sm.Cylinder((0.0, 0.0), 0.4, 30.0, axis="y")])
    place = sm.FixedHeight(0.3)
    for x in (-2.0, -3.2):
        sheet = sm.solve_sheet(
            FOOT, plate, (x, 0.0), [0.0, 2.0], 1.0, tension_ratio=ratio, placement=place,
            tolerance=1e-5,
        )  # fmt: skip
        strips = strips_answer(plate, (x, 0.0), [0.0, 2.0], place)
        assert strips[0] > 1e-3
        assert np.all(np.abs(sheet.strain - strips) <= sheet.bound + 1e-6)


# The symmetric indenter: a dot at the middle of a 3 mm groove, the sheet 5 mm wide,
# under an isotropic tension.
SMALL = sm.notch_profile(3.0, margin=1.0)  # x = -1 .. 4, the groove 0 .. 3
SMALL_FOOT = sm.Footprint.uniform(SMALL, 5.0)
CENTRED = sm.BraillePlate.of_dots([(0.0, 0.0)], dot=DOT)
AT, LIFT = (-1.5, 0.0), 0.2


def reference_grid(h: float):
    """The symmetric scene on a uniform grid of spacing h, by hand: floor, ceiling."""
    xs = np.linspace(-1.0, 4.0, round(5.0 / h) + 1)
    ys = np.linspace(-2.5, 2.5, round(5.0 / h) + 1)
    r = np.hypot(xs[None, :] - 1.5, ys[:, None])
    R = DOT.sphere_radius
    lo = np.where(r < DOT.half_width, DOT.height - R + np.sqrt(np.maximum(R * R - r * r, 0)), 0.0)
    hi = np.broadcast_to(SMALL.lower(xs)[None, :] + LIFT, lo.shape).copy()
    held = np.zeros(lo.shape, dtype=bool)
    held[:, [0, -1]] = True
    return xs, ys, np.minimum(lo, hi), hi, held


def reference_strain(h: float, a: float, b: float) -> float:
    xs, ys, lo, hi, held = reference_grid(h)
    w = fdm.solve(lo, hi, held, h, h, 1.0)
    return (fdm.strip_length(w, xs, ys, a, b) - 5.0) / 5.0


def test_the_sheet_solves_its_grid_as_an_independent_minimiser_does():
    """On one uniform grid the discrete problems are the same (P1 on right triangles
    is the five-point stencil): the active set's answer is L-BFGS-B's."""
    h = 0.05
    xs, ys, lo, hi, held = reference_grid(h)
    strips = [(0.0, 0.0), (-0.5, 0.5), (1.5, 2.5)]
    sheet = _sheet._Sheet(
        SMALL_FOOT, CENTRED, *AT, sm.FixedHeight(LIFT), (-1.0, 4.0), (-2.5, 2.5), 1.0, strips, 5.0
    )
    assert sheet.lift == LIFT
    mine = sheet.solve((xs, ys), None).reshape(ys.size, xs.size)
    theirs = fdm.solve(lo, hi, held, h, h, 1.0)
    assert np.abs(mine - theirs).max() < 1e-6
    got = sheet.strain((xs, ys), mine.ravel())
    for (a, b), g in zip(strips, got, strict=True):
        ref = (fdm.strip_length(theirs, xs, ys, a, b) - 5.0) / 5.0
        assert abs(g - ref) < 1e-7


def test_the_stiffness_is_scikit_fems_two_dimensional_assembly():
    """Assembled from the axes' 1-D elements: the same matrix as P1 on the grid's right
    triangles assembled in 2-D, on graded grids and at any tension ratio."""
    from skfem import Basis, BilinearForm, ElementTriP1, MeshTri, asm

    rng = np.random.default_rng(7)
    xs = np.unique(np.r_[-4.5, rng.uniform(-4.5, 9.5, 60), 9.5])
    ys = np.unique(np.r_[-4.0, rng.uniform(-4.0, 4.0, 40), 4.0])
    mesh = MeshTri.init_tensor(xs, ys)
    order = np.searchsorted(ys, mesh.p[1]) * xs.size + np.searchsorted(xs, mesh.p[0])
    perm = np.empty_like(order)
    perm[order] = np.arange(order.size)
    for ratio in (0.0, 1.0, 3.7):

        @BilinearForm
        def energy(u, v, _, ratio=ratio):
            return u.grad[0] * v.grad[0] + ratio * u.grad[1] * v.grad[1]

        theirs = asm(energy, Basis(mesh, ElementTriP1())).tocsr()[perm][:, perm]
        mine = _sheet._stiffness(xs, ys, ratio)
        assert abs(mine - theirs).max() <= 1e-12 * abs(theirs).max()


def test_a_symmetric_indenter_against_an_independent_solver():
    """The continuum answer: the independent solver's two grids extrapolated (second
    order), against the sheet's own, each within its bound."""
    for width, offset in ((0.0, 0.0), (1.0, 0.0), (1.0, 2.0)):
        got = sm.solve_sheet(
            SMALL_FOOT, CENTRED, AT, [offset], width, tension_ratio=1.0,
            placement=sm.FixedHeight(LIFT), tolerance=2e-6,
        )  # fmt: skip
        a, b = offset - width / 2, offset + width / 2
        coarse, fine = reference_strain(0.1, a, b), reference_strain(0.05, a, b)
        ref, own = fine + (fine - coarse) / 3.0, abs(fine - coarse) / 3.0
        assert got.strain[0] > 1e-4
        assert abs(got.strain[0] - ref) <= got.bound[0] + 1.5 * own + 1e-7


def test_convergence_is_second_order():
    """On fixed grids halved in turn, the strips' differences about quarter (what the
    bound assumes; docs/model.md), at r = 0 and at r = 1."""
    strips = [(-0.5, 0.5), (0.0, 0.0)]
    for ratio in (0.0, 1.0):
        sheet = _sheet._Sheet(
            SMALL_FOOT, CENTRED, -0.9, 0.0, sm.FixedHeight(LIFT), (-1.0, 4.0), (-2.5, 2.5),
            ratio, strips, 5.0,
        )  # fmt: skip
        got, prev = [], None
        for h in (0.05, 0.025, 0.0125):
            grid = sheet.grid(h)
            w = sheet.solve(grid, prev)
            prev = (*grid, w.reshape(grid[1].size, grid[0].size))
            got.append(sheet.strain(grid, w))
        d = np.abs(np.diff(got, axis=0))
        assert np.all(d[0] / d[1] > 2.5) and np.all(d[0] / d[1] < 8.0)


CROSS = dict(placement=sm.FixedHeight(0.2), tolerance=1e-5)


def test_a_dot_under_one_strip_strains_its_neighbours_through_the_sheet():
    """Strips at -2, 0, 2 mm, 1 mm wide; a dot under the middle one. The strips say
    its neighbours feel nothing; the sheet, a share that grows with the tension ratio
    (docs/model.md: 1.2 / 7.4 / 25.5 % at r = 0.25 / 1 / 4)."""
    plate = sm.BraillePlate.of_dots([(0.0, 0.0)], dot=DOT)
    share = []
    for ratio in (0.0, 0.25, 1.0, 4.0):
        s = sm.solve_sheet(FOOT, plate, (-2.5, 0.0), [-2.0, 0.0, 2.0], 1.0,
                           tension_ratio=ratio, **CROSS)  # fmt: skip
        assert abs(s.strain[0] - s.strain[2]) <= s.bound[0] + s.bound[2]  # symmetric
        share.append(s.strain[2] / s.strain[1])
    assert share[0] == 0.0
    assert 0.008 < share[1] < share[2] < share[3]
    assert 0.06 < share[2] < 0.09 and 0.2 < share[3] < 0.3
    # and the middle strip itself is strained more: its neighbours pull it onto the dot
    # (the strips' answer is at r = 0, tested above)


def test_a_dot_between_two_strips_reaches_both_more_through_the_sheet():
    """The dot at y = 1 mm, between the strips at 0 and 2: at r = 0 each sees the
    quarter millimetre of the dot under its edge alike; at r = 1 both see some seven
    times as much, and the far strip (at -2) some too."""
    plate = sm.BraillePlate.of_dots([(0.0, 1.0)], dot=DOT)
    alone = sm.solve_sheet(FOOT, plate, (-2.5, 0.0), [-2.0, 0.0, 2.0], 1.0, **CROSS)
    sheet = sm.solve_sheet(FOOT, plate, (-2.5, 0.0), [-2.0, 0.0, 2.0], 1.0,
                           tension_ratio=1.0, **CROSS)  # fmt: skip
    assert alone.strain[0] == 0.0 and abs(alone.strain[1] - alone.strain[2]) < 1e-9
    assert np.all(sheet.strain[1:] > 5 * alone.strain[1:])
    assert sheet.strain[0] > 0.05 * sheet.strain[1:].max()


def test_an_image_at_the_sheet_level_on_two_dask_workers_is_the_one_in_process():
    plate = sm.BraillePlate("a")
    args = (GROOVE, plate, (-3.0, -0.5), 0.5, 3, 2, [-2.0, 0.0, 2.0])
    kw = dict(
        strip_width=1.0, footprint=FOOT, placement=sm.FixedHeight(0.2), level="sheet",
        tension_ratio=1.0, tolerance=1e-3,
    )  # fmt: skip
    seen = []
    one = sm.predict_image(*args, progress=lambda d, t: seen.append((d, t)), **kw)
    two = sm.predict_image(*args, workers=2, **kw)
    assert np.array_equal(one, two) and one.max() > 0.005
    assert seen[-1] == (6, 6)  # positions
    # and at ratio 0, the strips' image (width by Gauss-Legendre there: within 1e-4)
    kw.update(tension_ratio=0.0)
    sheet = sm.predict_image(*args, **kw)
    strips = sm.predict_image(*args, strip_width=1.0, width_samples=8, footprint=FOOT,
                              placement=sm.FixedHeight(0.2))  # fmt: skip
    assert np.abs(sheet - strips).max() < 1e-3


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        (dict(tension_ratio=-1.0), r"tension_ratio=-1 \(T_y / T_x\) must lie in 0..1000$"),
        (dict(tension_ratio=1e12), r"tension_ratio=1e\+12 \(T_y / T_x\) must lie in"),
        (dict(tension_ratio=1000.0001), r"tension_ratio=1000.0001 \(T_y / T_x\) must lie in"),
        (dict(tension_ratio=float("nan")), "tension_ratio"),
        (dict(tolerance=0.0), r"tolerance=0 \(strain\) must be finite and > 0"),
        (dict(clamps=(3.0, 1.0)), r"clamps=\(3, 1\) mm"),
        (dict(span=(0.0, 0.0)), r"span=\(0, 0\) mm"),
        (dict(span=(0.0, 0.05)), r"span=\(0, 0.05\) mm: a sheet 0.05 mm wide is no sheet"),
        (dict(strip_width=-1.0), r"strip_width=-1 mm must be >= 0"),
        (dict(strip_offsets=[9.0]), r"a strip at y=9 mm, 0 mm wide, is not on the sheet"),
        (dict(position=(0.0,)), r"position must be \(x, y\) in mm"),
        (dict(gauge=-2.0), r"gauge=-2 mm must be finite and > 0"),
    ],
)
def test_bad_sheet_parameters_are_named_with_their_units(kw, match):
    args = dict(position=(0.0, 0.0), strip_offsets=[0.0])
    args.update(kw)
    with pytest.raises(sm.ParameterError, match=match):
        sm.solve_sheet(FOOT, CENTRED, **args)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        (dict(level="sheet", thickness=0.3), "thickness=0.3 is not the sheet level's"),
        (dict(level="sheet", method="exact"), "method='exact': the sheet level has its own"),
        (
            dict(level="taut", tension_ratio=1.0),
            "tension_ratio is the sheet level's: give level='sheet' or 'auto'",
        ),
        (dict(tension_ratio=1.0, thickness=0.3), "thickness=0.3 is not the sheet level's"),
        (dict(tension_ratio=-2.0), r"tension_ratio=-2 \(T_y / T_x\) must lie in 0..1000$"),
        (dict(tension_ratio=1e23), r"tension_ratio=1e\+23 \(T_y / T_x\) must lie in 0..1000$"),
        (dict(tension_ratio="1"), r"tension_ratio='1' must be a number in \(T_y / T_x\)"),
        (dict(level="sheet", scheduler="tcp://127.0.0.1:9"), "scheduler='tcp://127.0.0.1:9'"),
        # (a red team's: a traceback, silently taken, or silently replaced by 1e-4)
        (dict(level="sheet", thickness="abc"), r"thickness='abc' must be a number in mm"),
        (dict(level="sheet", pretension=float("nan")), r"pretension=nan \(strain\) must be"),
        (dict(level="sheet", thickness=-1.0), r"thickness=-1 mm must be >= 0"),
        (dict(level="sheet", tolerance=0.0), r"tolerance=0 \(strain\) must be finite and > 0"),
    ],
)
def test_images_refuse_what_the_sheet_level_is_not(kw, match):
    with pytest.raises(sm.ParameterError, match=match):
        sm.predict_image(GROOVE, CENTRED, (0.0, 0.0), 0.5, 1, 1, [0.0], footprint=FOOT, **kw)


def test_an_image_of_strips_of_no_width_without_a_footprint_is_no_sheet():
    """Their own footprint is 2e-9 mm wide in y: refused by name (it failed inside
    scikit-fem with "zero-size array to reduction operation maximum")."""
    with pytest.raises(sm.ParameterError, match=r"a sheet 2e-09 mm wide is no sheet"):
        sm.predict_image(GROOVE, CENTRED, (0.0, 0.0), 0.5, 1, 1, [0.0], level="sheet",
                         tension_ratio=1.0)  # fmt: skip


def test_a_strip_whose_grids_have_not_settled_is_bounded_by_them():
    """A dot at y = -2.5 mm under a sheet at tension ratio 0.1, riding: the strip at
    y = -1, in the grid's graded part, converges slowly (its differences fall 2.4x, then
    grow). Against the grids and one halving more, its error is within its bound; the
    rule for settled grids alone (1.5 times the last difference) said less than that."""
    plate = sm.BraillePlate.of_dots([(0.0, -2.5)], dot=DOT)
    pose = (FOOT, plate, (-1.0, 0.0), [-3.0, -1.0, 0.0, 0.5, 1.0, 1.5, 2.0, 3.0], 0.5, 0.1,
            None, None, sm.Riding(), None)  # fmt: skip
    got = _sheet._solve_to(_sheet._pose(*pose), 1e-4)
    sheet, strains, prev = _sheet._pose(*pose), [], None
    h = sheet.first_spacing()
    for _ in range(4):
        grid = sheet.grid(h)
        w = sheet.solve(grid, prev)
        prev = (*grid, w.reshape(grid[1].size, grid[0].size))
        strains.append(sheet.strain(grid, w))
        h /= 2.0
    assert got.grids == 3 and np.array_equal(got.strain, strains[2])
    error = np.abs(strains[2] - strains[3])  # (at least what is left after grid 3)
    assert np.all(error <= got.bound)
    d = np.abs(np.diff(strains[:3], axis=0))
    assert (error > np.maximum(1.5 * d[1], 0.25 * d[0])).any()


def test_a_grid_too_large_is_not_solved_and_the_bound_says_so(monkeypatch):
    """Past MAX_NODES the halving stops: the answer is the last grid's, drawn on that
    grid, and its bound infinite where fewer than three grids were solved."""
    monkeypatch.setattr(_sheet, "MAX_NODES", 5000)
    s = sm.solve_sheet(SMALL_FOOT, CENTRED, AT, [0.0], tension_ratio=1.0, tolerance=1e-9)
    assert s.grids < 3 and np.isinf(s.bound).all() and s.strain[0] > 1e-3
    assert s.w.shape == (s.y.size, s.x.size) == (s.y.size, s.nodes // s.y.size)


@settings(max_examples=5, deadline=None)
@given(
    dots=st.lists(
        st.tuples(st.sampled_from([-3.0, -1.4, 0.2, 1.8]), st.sampled_from([-2.5, -0.9, 0.7, 2.3])),
        min_size=1,
        max_size=3,
        unique=True,
    ),
    x=st.floats(-6.0, 1.0),
    ratio=st.sampled_from([0.1, 0.3, 1.0, 4.0]),
    placement=st.sampled_from([sm.Riding(), sm.FixedHeight(0.2)]),
)
def test_the_coupling_estimate_is_what_the_sheet_changes(dots, x, ratio, placement):
    """sheet_coupling against the sheet at the ratio less the sheet at 0, both fine:
    measured within 20 % (docs/model.md), so that twice it, auto's test, is above."""
    plate = sm.BraillePlate.of_dots(dots, dot=DOT)
    args = (FOOT, plate, (x, 0.0), [-2.0, 0.0, 2.0], 1.0)
    est = sm.sheet_coupling(*args, tension_ratio=ratio, placement=placement)
    a = sm.solve_sheet(*args, tension_ratio=ratio, placement=placement, tolerance=1e-5)
    b = sm.solve_sheet(*args, placement=placement, tolerance=1e-5)
    true = a.strain - b.strain
    assert np.all(np.abs(est - true) <= 0.3 * np.abs(true) + a.bound + b.bound + 1e-5)


def test_the_coupling_is_nothing_where_the_sheet_is_the_strips():
    args = (FOOT, CENTRED, (-2.5, 0.0), [-2.0, 0.0, 2.0], 1.0)
    place = sm.FixedHeight(0.2)
    assert np.array_equal(sm.sheet_coupling(*args, placement=place), np.zeros(3))
    assert sm.sheet_coupling(*args, tension_ratio=1.0, placement=place)[1] > 5e-4
    far = (FOOT, CENTRED, (-20.0, 0.0), [-2.0, 0.0, 2.0], 1.0)  # nothing in reach
    assert np.array_equal(sm.sheet_coupling(*far, tension_ratio=1.0, placement=place), np.zeros(3))
    rod = sm.ShapePlate([sm.Cylinder((0.0, 0.0), 0.4, 30.0, axis="y")])
    y_constant = sm.sheet_coupling(FOOT, rod, (-2.0, 0.0), [0.0, 2.0], 1.0, tension_ratio=4.0,
                                   placement=sm.FixedHeight(0.3))  # fmt: skip
    assert np.abs(y_constant).max() < 1e-7


def test_auto_solves_the_sheet_only_where_it_changes_the_strips():
    """A row over the SI's dot at r = 0.3 and 1e-3: at some positions the sheet is
    solved (there the sheet's answer), at others the strips stand (within the tolerance
    of the sheet's); at r = 0, the strips' image itself."""
    plate = sm.BraillePlate.of_dots([(0.0, 0.0)], dot=DOT)
    args = (GROOVE, plate, (-6.0, 0.0), 1.0, 5, 1, [-2.0, 0.0, 2.0])
    kw = dict(strip_width=1.0, footprint=FOOT, placement=sm.FixedHeight(0.2))
    strips = sm.predict_image(*args, **kw)
    assert np.array_equal(sm.predict_image(*args, tension_ratio=0.0, **kw), strips)
    grid = (FOOT, plate, (-6.0, 0.0), 1.0, 5, 1, [-2.0, 0.0, 2.0], 1.0)
    place = dict(placement=sm.FixedHeight(0.2), tension_ratio=0.3, tolerance=1e-3)
    sheet, bound, everywhere = sm.sheet_image(*grid, **place)
    auto, est, solved = sm.sheet_image(*grid, strips=strips, **place)
    assert everywhere.all() and solved.any() and not solved.all()
    assert np.array_equal(auto[:, solved], sheet[:, solved])
    kept = ~solved
    assert np.array_equal(auto[:, kept], strips[:, kept]) and np.all(est[:, kept] <= 1e-3)
    assert np.all(np.abs(auto - sheet) <= 1e-3 + bound)
    same = sm.predict_image(*args, level="auto", tension_ratio=0.3, tolerance=1e-3, **kw)
    assert np.array_equal(same, auto)
