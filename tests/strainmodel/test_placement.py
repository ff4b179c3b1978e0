"""Placements: riding contact and a fixed rig height, against oracles written here."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import strainmodel as sm

CAP = sm.SphericalCap(1.5, 0.7)
# A 5 mm groove with 4.5 mm margins: wide enough for a neighbour dot 2.5 mm away to
# sit under a margin while another is in the groove.
GROOVE = sm.notch_profile(5.0, depth=2.0, margin=4.5)
KW = {"gauge": 5.0}


def at(x, z, q, pick):
    """A polyline's values at q; on a wall, ``pick`` (max: a floor, min: a ceiling)."""
    q = np.atleast_1d(np.asarray(q, dtype=float))
    v = np.interp(q, x, z)
    lo, hi = np.searchsorted(x, q, "left"), np.searchsorted(x, q, "right")
    for k in np.flatnonzero(hi > lo):  # q on a vertex (x is sorted): every value there
        v[k] = pick(np.r_[v[k], z[lo[k] : hi[k]]])
    return v


def lift_oracle(finger: sm.Profile, surface: sm.Profile, u: float) -> float:
    """max_x [s(x) - g(x - u)], by brute force: at every vertex of both (the finger's in
    its own coordinates, so no rounding moves one off a wall) and on a fine grid."""
    lo, hi = finger.span
    q = np.r_[
        surface.x[(surface.x >= lo + u) & (surface.x <= hi + u)], np.linspace(lo + u, hi + u, 4001)
    ]
    over = at(surface.x, surface.z, q, np.max) - at(finger.x, finger.z, q - u, np.min)
    at_vertices = at(surface.x, surface.z, finger.x + u, np.max) - at(
        finger.x, finger.z, finger.x, np.min
    )
    return float(max(over.max(), at_vertices.max()))


@st.composite
def polyline_scene(draw):
    """A finger (maybe with walls) and a surface under it, both on grids."""
    n = draw(st.integers(2, 9))
    fx = np.sort(draw(st.lists(st.integers(-40, 40), min_size=n, max_size=n, unique=True))) / 10
    fz = np.array(draw(st.lists(st.integers(0, 12), min_size=n, max_size=n))) / 10
    if draw(st.booleans()):
        i = draw(st.integers(0, n - 1))
        fx, fz = np.insert(fx, i, fx[i]), np.insert(fz, i, fz[i] + 0.5)
    m = draw(st.integers(2, 25))
    sx = np.sort(draw(st.lists(st.integers(-120, 120), min_size=m, max_size=m, unique=True))) / 10
    sz = np.array(draw(st.lists(st.integers(0, 9), min_size=m, max_size=m))) / 10
    sx = np.r_[-20.0, sx, 20.0]
    sz = np.r_[0.0, sz, 0.0]
    return sm.Profile(fx, fz, "finger"), sm.Profile(sx, sz, "surface")


@given(polyline_scene(), st.floats(-6.0, 6.0))
def test_the_riding_lift_on_a_profile_equals_a_brute_force_oracle(scene, u):
    """The lift's maximum may sit at a surface vertex under the finger (a dot's top under
    a margin) or at a finger vertex over the surface: both must count."""
    finger, surface = scene
    r = sm.solve(finger, surface, u, method="exact", tolerance=1e-5)
    assert r.lift == pytest.approx(lift_oracle(finger, surface, u), abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(polyline_scene(), st.lists(st.floats(-6.0, 6.0), min_size=1, max_size=10))
def test_the_lifts_two_ways_with_surface_vertices_agree(scene, shifts):
    """Gathering the surface's vertices at each position and the range maxima per
    finger segment (which the lift picks by cost) give the same lift."""
    from strainmodel import _geometry as geo

    finger, surface = scene
    u = np.sort(np.array(shifts))
    sx, sz = surface.x, surface.upper(surface.x)
    base = (surface.upper(finger.x[None, :] + u[:, None]) - finger.lower(finger.x)).max(axis=1)
    i0 = np.searchsorted(sx, finger.x[0] + u, side="left")
    i1 = np.searchsorted(sx, finger.x[-1] + u, side="right")
    width = int((i1 - i0).max(initial=0))
    seg = np.flatnonzero(np.diff(finger.x) > 0)
    a = geo._banded_vertices(finger, sx, sz, u, i0, i1, width, base.copy())
    b = geo._ranged_vertices(finger, sx, sz, u, seg, base.copy())
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    want = [lift_oracle(finger, surface, float(v)) for v in u]
    np.testing.assert_allclose(b, want, rtol=0, atol=1e-12)


def test_regression_a_dot_under_a_margin_lifts_a_riding_finger_on_a_profile():
    """Leaving out the surface's vertices would give lift 0 here instead of 0.7 mm."""
    surface = sm.Plate([(CAP, -3.0)]).profile(-20, 20, 1e-6)
    r = sm.solve(GROOVE, surface, 0.0)
    assert r.lift == pytest.approx(0.7, abs=1e-9)


def test_regression_a_walled_dot_under_a_margin_lifts_by_its_top_not_its_foot():
    """A rectangular dot's top has vertices only at its walls, where the surface is
    two-valued: the lift takes the upper value there (its foot would give lift 0)."""
    surface = sm.Profile([-20, -3.5, -3.5, -2.5, -2.5, 20], [0, 0, 0.6, 0.6, 0, 0])
    from strainmodel._geometry import lift

    np.testing.assert_allclose(lift(GROOVE, surface, np.array([0.0, 0.2])), 0.6, atol=1e-12)
    assert lift(GROOVE, surface, np.array([])).shape == (0,)  # no positions, no work
    assert sm.solve(GROOVE, surface, 0.2).lift == pytest.approx(0.6, abs=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"placement": sm.FixedHeight(0.2), "min_lift": 0.1}, r"min_lift=0.1 mm and placement"),
        ({"placement": "fixed"}, r"placement='fixed' must be strainmodel.Riding"),
    ],
)
def test_bad_placements_are_refused(kwargs, match):
    with pytest.raises(sm.ParameterError, match=match):
        sm.solve(GROOVE, sm.Plate([(CAP, 2.0)]), **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"height": math.nan}, r"FixedHeight.height=nan mm must be finite"),
        ({"height": 0.2, "compliance": 1.5}, r"compliance=1.5 \(share\) must lie in 0..1"),
        ({"height": 0.2, "compliance": True}, r"compliance=True must be a number"),
    ],
)
def test_bad_fixed_heights_are_refused(kwargs, match):
    with pytest.raises(sm.ParameterError, match=match):
        sm.FixedHeight(**kwargs)


def sunk_plate(plate: sm.Plate, finger, u, h0, phi):
    """The oracle of a fixed height: each feature's own riding lift, the finger's, and
    each feature lowered by hand (a cap: the same sphere, lower)."""
    base = -float(finger.lower(finger.x).min())
    own = [
        sm.solve(finger, sm.Plate([(f, x)]), u).lift
        for f, x in zip(plate.features, plate.centres, strict=True)
    ]
    riding = max([base, *own])
    H = max(h0 + phi * max(riding - h0, 0.0), base)
    items = []
    for f, x, hk in zip(plate.features, plate.centres, own, strict=True):
        d = max(hk - H, 0.0)
        if d >= f.height:
            continue
        if d > 0:
            R = f.sphere_radius
            zc = f.height - R - d
            f = sm.SphericalCap(2 * math.sqrt(R * R - zc * zc), f.height - d)
        items.append((f, float(x)))
    return sm.Plate(items), H


ROW = sm.Plate([(CAP, 0.0), (CAP, 2.5), (CAP, 5.0)])  # braille dots 2.5 mm apart


@pytest.mark.parametrize("phi", [0.0, 0.5, 1.0])
def test_a_fixed_height_equals_features_sunk_by_hand(phi):
    u = np.linspace(-9.0, 7.0, 33)
    sw = sm.sweep(GROOVE, ROW, u, placement=sm.FixedHeight(0.2, phi), **KW)
    for i, x in enumerate(u):
        plate, H = sunk_plate(ROW, GROOVE, x, 0.2, phi)
        ref = sm.solve(GROOVE, plate, x, min_lift=H, **KW)
        assert sw.lift[i] == pytest.approx(H, abs=1e-12)
        assert sw.strain[i] == pytest.approx(ref.strain, abs=sw.error_bound[i] + ref.error_bound)


def test_dots_under_the_margins_no_longer_hide_the_dot_in_the_groove():
    """Riding (or a fixed height as a mere floor) lifts the rigid finger on the neighbour
    under the margin, and the dot in the groove strains nothing; held at its height, the
    finger sees it."""
    u = -np.linspace(1.0, 4.0, 61)  # the middle dot across the groove
    rigid = sm.sweep(GROOVE, ROW, u, min_lift=0.2, **KW)
    held = sm.sweep(GROOVE, ROW, u, placement=sm.FixedHeight(0.2), **KW)
    assert rigid.strain.max() < 1e-3
    assert held.strain.max() > 0.04
    assert held.sink.max() == pytest.approx(0.5, abs=1e-9)  # a dot under a margin, pressed flat


def clipped_strain(finger, plate, u, h0):
    """What clipping the surface to the finger (min(s, g + H0)) would give."""
    x = np.linspace(-20, 20, 400001)
    s = plate.height_at(x)
    xr = np.clip(x - u, *finger.span)  # a sample on a wall (to rounding) takes its foot
    g = np.minimum(finger.lower(xr - 1e-9), finger.lower(xr + 1e-9)) + h0
    inside = (x - u >= finger.span[0]) & (x - u <= finger.span[1])
    z = np.where(inside, np.minimum(s, g), s)
    return sm.solve(finger, sm.Profile(x, z), u, min_lift=h0, **KW).strain


def test_regression_no_spike_where_a_dot_straddles_a_groove_corner():
    """Clipping the dot to the margin would raise a wall at the corner and a spike of
    strain; a dot that sinks as a whole strains the membrane as lifting the finger
    would (one feature: the same)."""
    one = sm.Plate([(CAP, 0.0)])
    for x1 in (0.1, 0.3, 0.5):  # the dot's centre from the left corner (the groove at 0..5)
        u = -x1
        held = sm.solve(GROOVE, one, u, placement=sm.FixedHeight(0.2), **KW).strain
        floor = sm.solve(GROOVE, one, u, min_lift=0.2, **KW).strain
        assert held == pytest.approx(floor, abs=1e-9)
        assert clipped_strain(GROOVE, one, u, 0.2) > held + 0.02


@st.composite
def rows(draw):
    n = draw(st.integers(1, 4))
    items, x = [], draw(st.floats(-3.0, 3.0))
    for _ in range(n):
        d = draw(st.floats(0.6, 2.0))
        f = sm.SphericalCap(d, d * draw(st.floats(0.2, 0.95)) / 2)
        x += f.half_width
        items.append((f, x))
        x += f.half_width + draw(st.floats(0.0, 2.5))
    return sm.Plate(items)


@given(rows(), st.floats(-10.0, 8.0), st.floats(0.0, 0.6), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_a_fixed_height_strains_less_the_more_the_rig_gives(plate, u, h0, p1, p2):
    """phi lifts the finger, so each feature sits relatively lower: never more strain
    (phi = 0 is the most), and phi = 1 is riding contact with the height as a floor."""
    lo, hi = sorted([p1, p2])
    a = sm.solve(GROOVE, plate, u, placement=sm.FixedHeight(h0, lo), method="exact", **KW)
    b = sm.solve(GROOVE, plate, u, placement=sm.FixedHeight(h0, hi), method="exact", **KW)
    assert b.strain <= a.strain + a.error_bound + b.error_bound
    assert a.strain >= 0.0 and b.strain >= 0.0
    r = sm.solve(GROOVE, plate, u, placement=sm.FixedHeight(h0, 1.0), method="exact", **KW)
    f = sm.solve(GROOVE, plate, u, min_lift=h0, method="exact", **KW)
    assert r.strain == pytest.approx(f.strain, abs=r.error_bound + f.error_bound + 1e-12)


@given(rows(), st.floats(-10.0, 8.0), st.floats(0.0, 0.6), st.floats(0.0, 1.0))
def test_a_fixed_height_is_mirror_symmetric(plate, u, h0, phi):
    mirrored = sm.Plate([(f, -x) for f, x in zip(plate.features, plate.centres, strict=True)])
    p = sm.FixedHeight(h0, phi)
    a = sm.solve(GROOVE, plate, u, placement=p, method="exact", **KW)
    c = sm.solve(GROOVE.mirrored(), mirrored, -u, placement=p, method="exact", **KW)
    assert abs(a.strain - c.strain) <= a.error_bound + c.error_bound + 1e-12
    assert a.lift == pytest.approx(c.lift, abs=1e-12)


@given(rows(), st.floats(-10.0, 8.0), st.floats(0.0, 0.6), st.floats(-15.0, 15.0))
def test_a_fixed_height_is_translation_invariant(plate, u, h0, t):
    moved = sm.Plate([(f, x + t) for f, x in zip(plate.features, plate.centres, strict=True)])
    p = sm.FixedHeight(h0)
    a = sm.solve(GROOVE, plate, u, placement=p, **KW)
    c = sm.solve(GROOVE, moved, u + t, placement=p, **KW)
    assert abs(a.strain - c.strain) <= a.error_bound + c.error_bound + 1e-7


@given(rows(), st.lists(st.floats(-10.0, 8.0), min_size=1, max_size=12), st.floats(0.0, 0.6))
def test_a_sweep_at_a_fixed_height_equals_solving_each_position(plate, us, h0):
    p = sm.FixedHeight(h0)
    sw = sm.sweep(GROOVE, plate, us, placement=p, method="exact", tolerance=1e-5, **KW)
    one = [
        sm.solve(GROOVE, plate, u, placement=p, method="exact", tolerance=1e-5, **KW) for u in us
    ]
    slack = sw.error_bound + np.array([r.error_bound for r in one]) + 1e-11
    assert np.all(np.abs(sw.strain - [r.strain for r in one]) <= slack)
    np.testing.assert_allclose(sw.lift, [r.lift for r in one], atol=1e-12)
    auto = sm.sweep(GROOVE, plate, us, placement=p, tolerance=1e-5, **KW)
    np.testing.assert_allclose(auto.strain, sw.strain, atol=2e-5)


def test_a_profile_surface_at_a_fixed_height_sinks_its_runs_as_a_plate_its_features():
    u = np.linspace(-9.0, 7.0, 81)
    plate = sm.sweep(GROOVE, ROW, u, placement=sm.FixedHeight(0.2), **KW)
    prof = ROW.profile(-20.0, 20.0, 1e-7)
    sampled = sm.sweep(GROOVE, prof, u, placement=sm.FixedHeight(0.2), **KW)
    np.testing.assert_allclose(sampled.lift, plate.lift, atol=1e-9)
    assert np.abs(sampled.strain - plate.strain).max() < 1e-6


def test_the_grid_baseline_agrees_at_a_fixed_height():
    p = sm.FixedHeight(0.2)
    for u in (-2.5, -1.5, -4.0):
        e = sm.solve(GROOVE, ROW, u, placement=p, method="exact", **KW)
        g = sm.solve(GROOVE, ROW, u, placement=p, method="grid", grid_points=801, **KW)
        assert abs(e.strain - g.strain) <= g.error_bound + e.error_bound
