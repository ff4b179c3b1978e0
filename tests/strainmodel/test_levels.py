"""The membrane's levels: taut string, thickness (offset curves), elastic (energy)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import strainmodel as sm

NOTCH = sm.notch_profile(5.0)
SEMI = sm.Semicircle(0.7)
X1 = np.array([0.35, 0.7, 1.0, 2.0])  # the semicircle's centre from the left corner
ONE = sm.Plate([(SEMI, 0.0)])


def test_thickness_reproduces_an_independent_offset_curve_solver():
    """Figures from an independent solver (semicircle r = 0.7, b = 5, riding, t = 0.3):
    0.160 / 1.699 / 6.991 / 4.177 %; with t = 0 the SI's 0.349 / 9.133 / 6.367 / 4.117 %."""
    thick = sm.sweep(NOTCH, ONE, -X1, clamps=(0, 5), gauge=5, thickness=0.3)
    np.testing.assert_allclose(thick.strain * 100, [0.160, 1.699, 6.991, 4.177], atol=1e-3)
    assert set(thick.levels) == {"thick"}
    taut = sm.sweep(NOTCH, ONE, -X1, clamps=(0, 5), gauge=5)
    np.testing.assert_allclose(taut.strain * 100, [0.349, 9.133, 6.367, 4.117], atol=1e-3)
    assert set(taut.levels) == {"taut"}
    forced = sm.sweep(NOTCH, ONE, -X1, clamps=(0, 5), gauge=5, thickness=0.3, level="taut")
    np.testing.assert_array_equal(forced.strain, taut.strain)


def eroded_notch(b: float, r: float, margin: float = 3.0, depth: float = 10.0, n=20001):
    """A notch finger eroded by r, by hand: margins r lower, each corner an arc of radius
    r about it, the walls r in (then moved down by r, as the solver frames it)."""
    xa = np.linspace(0.0, r, n)
    arc = -np.sqrt(np.maximum(r * r - xa * xa, 0.0))
    x = np.r_[-margin - r, xa, r, b - r, b - xa[::-1], b + margin + r]
    z = np.r_[0.0 * 0 - r, arc, depth - r, depth - r, arc[::-1], -r]
    # The margin's ends: their own corners, a quarter arc (never reached here).
    return sm.Profile(x, z - r, "eroded")


@pytest.mark.parametrize("t", [0.1, 0.3])
def test_thickness_equals_the_analytic_offsets(t):
    """The surface grown by t/2 (a semicircle r becomes a circle r + t/2 on the raised
    plate: a cap), the finger eroded by t/2 (GEOS buffers) against the same built by
    hand: equal within 1e-6."""
    r = t / 2
    x1 = np.array([0.5, 0.8, 1.2, 2.0, 2.5])
    got = sm.sweep(NOTCH, ONE, -x1, clamps=(0, 5), gauge=5, thickness=t, tolerance=1e-7)
    finger = eroded_notch(5.0, r)
    grown = sm.Plate([(SEMI.dilated(r), 0.0)])
    assert grown.features[0].sphere_radius == pytest.approx(0.7 + r)
    ref = sm.sweep(finger, grown, -x1, clamps=(0, 5), gauge=5, method="exact", tolerance=1e-7)
    np.testing.assert_allclose(got.strain, ref.strain, atol=1e-6)
    np.testing.assert_allclose(got.lift, ref.lift, atol=1e-6)


def test_polyline_offsets_round_convex_corners_and_keep_walls():
    from strainmodel._offset import dilate_floor, erode_ceiling

    rect = sm.Plate([(sm.Rectangle(1.0, 0.7), 0.0)]).profile(-3, 3)
    up = dilate_floor(rect, 0.15, 1e-7)
    q = np.array([0.0, 0.5, 0.6, 0.65, 2.0])
    expect = [0.85, 0.85, 0.7 + math.sqrt(0.15**2 - 0.1**2), 0.7, 0.15]
    np.testing.assert_allclose(up.upper(q), expect, atol=1e-6)
    e = erode_ceiling(sm.notch_profile(5.0, 2.0), 0.15, 1e-7)
    np.testing.assert_allclose(
        e.lower(np.array([-1.0, 0.05, 0.149, 2.5, 4.95])),
        [
            -0.15,
            -math.sqrt(0.15**2 - 0.05**2),
            -math.sqrt(0.15**2 - 0.149**2),
            1.85,
            -math.sqrt(0.15**2 - 0.05**2),
        ],
        atol=1e-6,
    )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"thickness": -0.1}, r"thickness=-0.1 mm must be >= 0"),
        ({"thickness": math.nan}, r"thickness=nan mm must be finite"),
        ({"pretension": -1.0}, r"pretension=-1 \(strain\) must be >= 0"),
        ({"level": "elastic", "thickness": 0.3}, r"level='elastic' needs thickness > 0 mm and"),
        ({"level": "thick"}, r"level='thick' needs thickness > 0 mm"),
        ({"level": "soft"}, r"level='soft' is not one of"),
    ],
)
def test_bad_membranes_are_refused(kwargs, match):
    with pytest.raises(sm.ParameterError, match=match):
        sm.solve(NOTCH, ONE, -1.0, **kwargs)


ELASTIC = {"gauge": 5.0, "thickness": 0.3, "pretension": 0.03}


def test_auto_draws_no_estimate_where_bending_is_sure_to_matter(monkeypatch):
    """Where the turning's bound is far above the tolerance (ESTIMATE_REACH times),
    auto minimises the energy without drawing the estimate (which cost a third of the
    energy's time there) and says what bending changed, measured; its answer is the
    elastic level's."""
    import strainmodel._elastic as kernel

    drawn = []
    real = kernel.exact_estimate
    monkeypatch.setattr(kernel, "exact_estimate", lambda *a: drawn.append(1) or real(*a))
    x1 = np.linspace(0.5, 2.0, 4)
    auto = sm.sweep(NOTCH, ONE, -x1, tolerance=1e-6, **ELASTIC)
    el = sm.sweep(NOTCH, ONE, -x1, level="elastic", **ELASTIC)
    thick = sm.sweep(NOTCH, ONE, -x1, gauge=5.0, thickness=0.3)
    assert not drawn and set(auto.levels) == {"elastic"}
    np.testing.assert_allclose(auto.strain, el.strain, rtol=0, atol=1e-12)
    # (the thick answer its own, at the tolerance asked)
    np.testing.assert_allclose(auto.level_estimates, el.strain - thick.strain, atol=1e-6)
    monkeypatch.setattr(kernel, "ESTIMATE_REACH", np.inf)
    sm.sweep(NOTCH, ONE, -x1, tolerance=1e-6, **ELASTIC)
    assert len(drawn) == x1.size  # (drawn where it could keep the thick answer)


def test_a_membrane_kept_for_drawing_is_drawn_over_its_own_surface_only():
    """The level's cache outlives a surface (a scene's with_surface shares it): a
    membrane kept for drawing is drawn only over the surface it was solved on."""
    from strainmodel._placement import Riding
    from strainmodel.solver._scene import _Scene

    other = sm.Plate([(SEMI, 0.0), (sm.Semicircle(0.6), 1.6)])
    base = _Scene.build(NOTCH, ONE, (0, 5), 5.0, None, "auto", 1e-6, None, Riding(),
                        0.3, 0.03, "elastic")  # fmt: skip
    u = np.array([-2.0])
    sa, sb = base.with_surface(ONE), base.with_surface(other)
    sa._prepare(u)
    swa = sa.sweep(u)
    sb._prepare(u)
    swb = sb.sweep(u)
    assert abs(swa.strain[0] - swb.strain[0]) > 1e-3  # (the second dot pulls there)
    assert swa.solution(0).strain == pytest.approx(swa.strain[0], abs=swa.error_bound[0])
    assert swb.solution(0).strain == pytest.approx(swb.strain[0], abs=1e-12)


def test_one_elastic_position_is_solved_once(monkeypatch):
    """sm.solve and Sweep.solution draw the membrane the sweep just solved (they solved it
    a second time before); a position the sweep did not keep is solved again, alike."""
    import strainmodel.levels.elastic as level

    calls = []
    real = level.elastic_batch
    monkeypatch.setattr(level, "elastic_batch", lambda *a: calls.append(1) or real(*a))
    r = sm.solve(NOTCH, ONE, -2.0, **ELASTIC)
    assert len(calls) == 1 and r.level is sm.Level.ELASTIC
    x1 = np.linspace(0.5, 2.0, level.DRAWN_KEPT + 1)  # too many to keep
    sw = sm.sweep(NOTCH, ONE, -x1, **ELASTIC)
    again = sw.solution(2)
    assert len(calls) == 3 and again.method is sm.Method.ENERGY
    assert abs(again.strain - sw.strain[2]) <= sw.error_bound[2]
    assert r.strain == pytest.approx(sm.sweep(NOTCH, ONE, [-2.0], **ELASTIC).solution(0).strain)


def test_the_elastic_level_reproduces_an_independent_elastica():
    """Figures from an independent extensible elastica (t = 0.3 mm, 3 % pretension, the
    membrane on the notch's margins): 0.53 / 2.65 / 7.21 / 4.55 % at x1 = 0.35 / 0.7 /
    1 / 2, the peak 7.38 % near x1 = 0.95. Within 5 %, but at x1 = 0.35 (the dot under
    the margin's edge, the finger riding on it through the membrane): 0.577 % here,
    where the membrane passes that point along the corridor's tangent (docs/model.md)."""
    sw = sm.sweep(NOTCH, ONE, -np.r_[X1, 0.95], **ELASTIC)
    assert set(sw.levels) == {"elastic"} and set(sw.methods) == {"energy"}
    got = sw.strain * 100
    np.testing.assert_allclose(got[1:], [2.65, 7.21, 4.55, 7.38], rtol=0.05)
    assert 0.53 * 0.95 < got[0] < 0.53 * 1.12
    assert np.all(sw.error_bound <= 1e-4)


def test_the_elastic_bound_holds_against_grids_a_quarter_as_fine(monkeypatch):
    """At x1 = 0.35 / 0.7 / 1 / 2 and the peak: the answer on grids of a quarter of the
    spacing (sixteen times the nodes near the contacts) lies within the default's
    bound, and that bound is at most 1e-4 and a tenth of what bending changes."""
    import strainmodel._elastic as el

    x1 = np.r_[X1, 0.95]
    got = sm.sweep(NOTCH, ONE, -x1, **ELASTIC)
    thick = sm.sweep(NOTCH, ONE, -x1, gauge=5.0, thickness=0.3)
    spacing = el._spacing
    monkeypatch.setattr(el, "_spacing", lambda *a: tuple(v / 4 for v in spacing(*a)))
    fine = sm.sweep(NOTCH, ONE, -x1, **ELASTIC)
    assert np.all(np.abs(got.strain - fine.strain) <= got.error_bound)
    assert np.all(got.error_bound <= 1e-4)
    assert np.all(got.error_bound <= 0.1 * (got.strain - thick.strain))


def test_auto_keeps_the_thick_answer_where_bending_cannot_change_it_by_the_tolerance():
    """A 0.01 mm membrane at 3 % (bending length 0.017 mm) at tolerance 1e-3: the thick
    answer where bending is estimated to add no more than that (and it adds at most
    0.0007 strain here), every answer within 1e-3 of the elastic one, and each says
    what was estimated; at 1e-6 on the 0.3 mm membrane every moved position is elastic,
    its bound at most a tenth of what bending changes."""
    x1 = np.linspace(0.0, 5.0, 26)
    thin = {"gauge": 5.0, "thickness": 0.01, "pretension": 0.03}
    auto = sm.sweep(NOTCH, ONE, -x1, tolerance=1e-3, **thin)
    ref = sm.sweep(NOTCH, ONE, -x1, level="elastic", **thin)
    thick = auto.levels == "thick"
    assert thick.sum() >= 8 and np.all(auto.methods[thick] != "energy")
    assert np.all(auto.level_estimates[thick] <= 1e-3)
    assert np.all(np.abs(auto.strain - ref.strain) <= 1e-3)
    assert np.all(np.isnan(ref.level_estimates))  # asked for by name: nothing estimated
    r = sm.solve(NOTCH, ONE, -x1[np.argmax(thick)], tolerance=1e-3, **thin)
    assert r.level is sm.Level.THICK and r.level_estimate <= 1e-3
    thick_ans = sm.sweep(NOTCH, ONE, -x1, gauge=5.0, thickness=0.3)
    tight = sm.sweep(NOTCH, ONE, -x1, **ELASTIC)
    moved = tight.strain > 1e-12  # (a dot the finger rides on flat strains nothing)
    assert set(tight.levels[moved]) == {"elastic"}
    corr = tight.strain - thick_ans.strain
    assert np.all(tight.error_bound[corr > 1e-6] <= 0.1 * corr[corr > 1e-6])


def test_the_bending_estimate_is_above_what_bending_adds(monkeypatch):
    """On the SI scene over membranes from 0.01 to 0.3 mm and pretensions 0.5 to 10 %:
    the estimate (ell K / 4) is never below the elastic answer's excess over the thick
    one, and a single kink's excess is about ell dtheta^2 / 8 (the small-angle theory)."""
    import strainmodel._elastic as kernel
    from strainmodel._elastic import kinks

    monkeypatch.setattr(kernel, "ESTIMATE_REACH", np.inf)  # (every estimate drawn)

    x1 = np.linspace(0.1, 4.9, 9)
    for t, eps0 in [(0.3, 0.03), (0.1, 0.03), (0.03, 0.1), (0.3, 0.005)]:
        kw = {"gauge": 5.0, "thickness": t, "pretension": eps0}
        el = sm.sweep(NOTCH, ONE, -x1, level="elastic", **kw)
        auto = sm.sweep(NOTCH, ONE, -x1, tolerance=1e-9, **kw)  # every estimate drawn
        thick = sm.sweep(NOTCH, ONE, -x1, gauge=5.0, thickness=t)
        excess = el.strain - thick.strain - el.error_bound
        moved = el.methods != "none"
        assert np.all(auto.level_estimates[moved] >= excess[moved]), (t, eps0)
    # one corner: turning 0.2 rad within the window counts as 0.2^2
    px = np.array([0.0, 1.0, 2.0])
    pz = np.array([0.0, 0.0, np.tan(0.2)])
    assert kinks(px, pz, 0.5) == pytest.approx(0.2**2)
    # a gentle arc (R = 10 ell) counts for little: about 2 ell L / R^2
    a = np.linspace(0, 1.0, 2001)
    R, ell = 5.0, 0.5
    assert kinks(R * np.sin(a), R * (1 - np.cos(a)), ell) == pytest.approx(
        2 * ell * R * 1.0 / R**2 * (1 - ell / (2 * R)),
        rel=0.01,  # (the ends: half windows)
    )


def test_bending_only_lengthens_the_membrane():
    """The taut string in the same (thick) corridor is a lower bound."""
    x1 = np.linspace(0.2, 2.5, 12)
    el = sm.sweep(NOTCH, ONE, -x1, **ELASTIC)
    thick = sm.sweep(NOTCH, ONE, -x1, gauge=5.0, thickness=0.3)
    assert np.all(el.strain >= thick.strain - el.error_bound - thick.error_bound)
    assert (el.strain - thick.strain).max() > 1e-3  # and it does lengthen it


def test_the_elastic_level_tends_to_the_taut_string_as_the_membrane_thins():
    """6.3666 % at x1 = 1 (the SI's 6.37 %) as t -> 0, from above, within the bounds."""
    errs = []
    for t in (0.1, 0.03, 0.01, 0.003):
        r = sm.solve(NOTCH, ONE, -1.0, clamps=(0, 5), gauge=5, thickness=t, pretension=0.03)
        assert r.level is sm.Level.ELASTIC
        errs.append(r.strain - 0.0636657)
    assert all(e > -1e-4 for e in errs)
    assert errs[-1] < 2e-4 and errs == sorted(errs, reverse=True)


def test_auto_leaves_a_membrane_at_rest_to_the_cheap_levels():
    """Nothing in reach: zero at every level, no energy minimised; a dot under the
    margin pressed flat at a fixed height strains nothing either."""
    far = sm.sweep(NOTCH, ONE, np.linspace(30, 40, 5), **ELASTIC)
    assert set(far.methods) == {"none"} and np.all(far.strain == 0)
    margin = sm.notch_profile(5.0, margin=4.5)
    plate = sm.Plate([(sm.SphericalCap(1.5, 0.7), -2.0)])
    held = sm.sweep(
        margin,
        plate,
        [0.0],
        gauge=5.0,
        thickness=0.3,
        pretension=0.03,
        placement=sm.FixedHeight(0.5),
    )
    assert held.methods[0] == "exact" and held.strain[0] == 0.0


@given(st.floats(0.3, 2.4), st.floats(0.05, 0.4))
def test_thickness_is_mirror_symmetric(x1, t):
    a = sm.solve(NOTCH, ONE, -x1, clamps=(0, 5), gauge=5, thickness=t, tolerance=1e-6)
    m = sm.solve(
        NOTCH.mirrored(),
        sm.Plate([(SEMI, 0.0)]),
        x1,
        clamps=(-5, 0),
        gauge=5,
        thickness=t,
        tolerance=1e-6,
    )
    assert abs(a.strain - m.strain) <= a.error_bound + m.error_bound + 1e-9
    assert a.strain >= 0.0


def _rounded_finger(b: float = 1.6) -> sm.Profile:
    """A notch finger whose ends curl up (a CAD section's filleted edges)."""
    f = sm.notch_profile(b, 2.0, margin=(14.0 - b) / 2).shifted(-b / 2)
    t = np.linspace(0.0, np.pi / 2, 9)[1:]
    x0, x1 = f.span
    left_x, left_z = x0 - np.sin(t)[::-1] + 1.0, 1.0 - np.cos(t)[::-1]
    keep = f.x > x0 + 1.0
    keep &= f.x < x1 - 1.0
    x = np.r_[left_x, f.x[keep], -left_x[::-1]]
    z = np.r_[left_z, f.z[keep], left_z[::-1]]
    return sm.Profile(x, z, "rounded")


@pytest.mark.parametrize(
    "finger", [sm.notch_profile(5.0), _rounded_finger()], ids=["notch", "rounded ends"]
)
@pytest.mark.parametrize("placement", [None, sm.FixedHeight(0.45, compliance=0.2)])
def test_the_thick_sweep_by_its_taut_twin_is_the_thick_corridor_solved(finger, placement):
    """The thick level's sweep answers on the taut twin (the finger as it is over the
    surface grown by the whole thickness, lifted by as much less): the same strains as
    solving the thick corridor itself (the finger eroded by t/2, its corners rounded,
    the surface grown by t/2) position by position, within that solve's error bound;
    and exact closed forms where a notch meets one cap."""
    from strainmodel.solver._scene import _Scene

    plate = sm.Plate([(sm.SphericalCap(1.5, 0.7), 0.0), (sm.Semicircle(0.5), 3.2)])
    kw = {"thickness": 0.3, "gauge": 5.0, "placement": placement}
    u = -np.linspace(-2.0, 5.5, 31)
    sw = sm.sweep(finger, plate, u, **kw)
    for k in range(u.size):
        one = sm.solve(finger, plate, float(u[k]), **kw)
        assert sw.strain[k] == pytest.approx(one.strain, abs=one.error_bound + sw.error_bound[k])
    assert sw.strain.max() > 0.01 and set(sw.levels) == {"thick"}
    scene = _Scene.build(finger, plate, None, 5.0, None, "auto", 1e-6, None, thickness=0.3)
    assert scene.taut_twin() is not None
    if finger.name == "finger":  # the notch with one cap in reach: closed forms, exact
        one = sm.sweep(finger, ONE, -np.array([0.35, 0.7, 1.0, 2.0]), **kw)
        assert set(one.methods) == {"closed_form"} and one.error_bound.max() <= 1e-12


def test_without_a_taut_twin_the_thick_corridor_is_solved_as_it_is():
    """Where the offsets do not make one corridor (grown caps that would overlap, or
    clamps where a piece the surface can change does not start on the finger's lowest
    level), the sweep solves the thick corridor itself: still within its bound of the
    position-by-position solve."""
    from strainmodel.solver._scene import _Scene

    near = sm.Plate([(sm.Semicircle(0.7), 0.0), (sm.Semicircle(0.7), 1.6)])  # 0.2 mm apart
    notch = sm.notch_profile(5.0)
    # Margins that step down to the notch: the membrane spans from the clamps to the
    # lip, under the margins' outer parts, a piece the surface can change.
    stepped = sm.Profile(
        [-3.0, -1.0, 0.0, 0.0, 5.0, 5.0, 6.0, 8.0], [0.5, 0.5, 0.0, 10.0, 10.0, 0.0, 0.5, 0.5]
    )
    cases = [(notch, near, None), (stepped, ONE, None)]
    for finger, plate, clamps in cases:
        scene = _Scene.build(finger, plate, clamps, 5.0, None, "auto", 1e-6, None,
                             thickness=0.3)  # fmt: skip
        assert scene.taut_twin() is None
        u = -np.linspace(0.5, 3.0, 6)
        sw = sm.sweep(finger, plate, u, clamps=clamps, gauge=5.0, thickness=0.3)
        for k in range(u.size):
            one = sm.solve(finger, plate, float(u[k]), clamps=clamps, gauge=5.0, thickness=0.3)
            assert sw.strain[k] == pytest.approx(one.strain, abs=one.error_bound + 1e-12)


def test_a_finger_without_flats_keeps_the_thick_answer_vouched_for_by_the_estimate():
    """A V finger has no flat for the membrane's ends to leave along: auto answers at the
    thick level with the bending estimate in its bound (not a minimisation clamped on a
    steep face: strain 0 and a bound of 0.5 before); asked for by name, the elastic level
    says why it cannot."""
    v = sm.Profile([0, 2.5, 5], [0, 3, 0], "finger")
    dot = sm.Plate([(sm.Semicircle(0.7), 0.0)])
    kw = {"gauge": 5.0, "thickness": 0.2, "pretension": 0.02}
    r = sm.solve(v, dot, -1.0, **kw)
    thick = sm.solve(v, dot, -1.0, gauge=5.0, thickness=0.2)
    assert r.level is sm.Level.THICK and r.strain == pytest.approx(thick.strain, abs=1e-12)
    assert r.error_bound >= r.level_estimate > 1e-6
    # the estimate drawn, not the turning's bound, even where that is far above the
    # tolerance (on the finely drawn membrane K is 2.5 times it here: 0.147 against 0.06)
    deep = sm.solve(v, dot, -2.5, **kw)
    assert deep.level is sm.Level.THICK and deep.error_bound >= deep.level_estimate > 0.1
    with pytest.raises(sm.ParameterError, match="level='elastic' needs the finger's bottom flat"):
        sm.solve(v, dot, -1.0, level="elastic", **kw)
    # a bump whose flats run to the finger's very ends: not clamped beyond them (the
    # finger's profile held flat past its end looked like a face to clamp on: 15 s and
    # an unfinished minimisation)
    bump = sm.Profile([-4, -1, 0, 1, 4], [0, 0, -0.5, 0, 0], "finger")
    cap = sm.Plate([(sm.SphericalCap(1.5, 0.7), 0.0)])
    r = sm.solve(bump, cap, -2.0, thickness=0.3, pretension=0.03)
    thick = sm.solve(bump, cap, -2.0, thickness=0.3)
    assert r.level is sm.Level.THICK and r.strain == pytest.approx(thick.strain, abs=1e-12)
    assert np.isfinite(r.error_bound) and r.error_bound >= r.level_estimate


def test_the_levels_use_only_the_scenes_public_members():
    """A level (and the elastic level's kernel) reads and writes the scene through its
    public members (the _Scene docstring lists them), never its private ones."""
    import ast
    from pathlib import Path

    import strainmodel.levels

    folder = Path(strainmodel.levels.__file__).parent
    files = [*folder.glob("*.py"), folder.parent / "_elastic.py"]
    bad = []
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id == "scene"
                and node.attr.startswith("_")
            ):
                bad.append(f"{path.name}:{node.lineno}: scene.{node.attr}")
    assert len(files) >= 4 and not bad, bad


@pytest.mark.parametrize("tol", [1e-3, 0.1, 0.5, 1.0])
@pytest.mark.parametrize("t", [0.05, 0.3])
def test_every_answer_of_the_thick_level_is_within_its_bound_at_any_tolerance(tol, t):
    """The thick level erodes the finger to its offset curve, sampled at the tolerance: a
    coarse one samples the corners' arcs as corners, a notch the closed form answered
    with a bound of 1e-12 where it was 4.8e-3 off (t = 0.3, tolerance 0.5). Its bound now
    counts the sampling too; a sweep (on the taut twin, exact arcs) rode 0.04 mm low on
    the dot at tolerance 0.1, its lift found on the sampled corners, a strain 5.7e-3 off
    under a bound of 1e-12: its lift is the twin's now. Each answer against the same
    sweep at 1e-9, and one position at a time (the gauge given, and the clamps' span)."""
    x1 = np.linspace(0.2, 4.8, 13)
    got = sm.sweep(NOTCH, ONE, -x1, gauge=5.0, thickness=t, tolerance=tol)
    ref = sm.sweep(NOTCH, ONE, -x1, gauge=5.0, thickness=t, tolerance=1e-9)
    assert np.all(np.abs(got.strain - ref.strain) <= got.error_bound + ref.error_bound)
    assert np.all(got.error_bound <= 1.01 * tol + 1e-9)  # (and no looser than asked)
    for kw in ({"gauge": 5.0}, {}):
        for x in x1[::3]:
            one = sm.solve(NOTCH, ONE, -x, thickness=t, tolerance=tol, **kw)
            exact = sm.solve(NOTCH, ONE, -x, thickness=t, tolerance=1e-9, **kw)
            assert abs(one.strain - exact.strain) <= one.error_bound + exact.error_bound


@st.composite
def _scenes(draw):
    """A notch finger over one to three features apart, a membrane, a tolerance."""
    b, depth, margin = draw(st.floats(2, 6)), draw(st.floats(0.5, 3)), draw(st.floats(0.5, 4))
    feats, x = [], 0.0
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["semicircle", "cap", "triangle", "rectangle"]))
        w = draw(st.floats(0.2, 1.0))
        if kind == "semicircle":
            f = sm.Semicircle(w)
        elif kind == "cap":
            f = sm.SphericalCap(2 * w, draw(st.floats(0.1, w)))
        elif kind == "triangle":
            f = sm.Triangle(w, draw(st.floats(0.5, 2.0)))
        else:
            f = sm.Rectangle(w, draw(st.floats(0.1, 0.8)))
        feats.append((f, x))
        x += draw(st.floats(4.5, 6.0))
    t = draw(st.sampled_from([0.0, 0.05, 0.3]))
    tol = 10 ** draw(st.floats(-6, -0.5))
    placement = draw(st.sampled_from([None, sm.FixedHeight(0.1, 0.6), sm.FixedHeight(0.5)]))
    return sm.notch_profile(b, depth=depth, margin=margin), sm.Plate(feats), t, tol, placement


@given(_scenes())
@settings(max_examples=12, deadline=None)
def test_a_sweep_at_any_tolerance_is_within_its_bound_of_one_at_1e_9(scene):
    """Random notches, features, membranes, placements and tolerances (1e-6 to 0.3): each
    strain within the two sweeps' bounds of the same sweep at 1e-9 (before the thick
    level's lift was its twin's, 6 of 40 such scenes were off by up to 5.6e-3 under a
    bound of 1e-12)."""
    finger, plate, t, tol, placement = scene
    u = -np.linspace(finger.span[0] - 1.0, finger.span[1] + plate.centres[-1], 25)
    kw = {"gauge": 5.0, "thickness": t, "placement": placement}
    got = sm.sweep(finger, plate, u, tolerance=tol, **kw)
    ref = sm.sweep(finger, plate, u, tolerance=1e-9, **kw)
    assert np.all(np.abs(got.strain - ref.strain) <= got.error_bound + ref.error_bound + 1e-15)


def test_a_thick_sweeps_closed_form_position_is_drawn():
    """A thick sweep's closed forms answer on its taut twin; drawing one of its positions
    (Sweep.solution: one position's scene has no twin, and its eroded notch is no notch)
    raised "closed_form does not apply" (every design with a thickness was refused by
    ``predict``): the exact method draws it, within both bounds."""
    sw = sm.sweep(NOTCH, ONE, -X1, gauge=5.0, thickness=0.3)
    assert set(sw.methods) == {"closed_form"}
    for i in range(X1.size):
        sol = sw.solution(i)
        assert sol.method is sm.Method.EXACT and sol.level is sm.Level.THICK
        assert abs(sol.strain - sw.strain[i]) <= sol.error_bound + sw.error_bound[i]
        assert sol.error_bound >= sw.error_bound[i]
