"""Methods agree where each is valid, refuse where it is not, and converge as they should."""

import numpy as np
import pytest

import strainmodel as sm

CAP = sm.SphericalCap(1.5, 0.7)


def corner_clamps(b):
    return {"clamps": (0.0, b), "gauge": b}


def reference(finger, surface, shift, **kw):
    """The exact solver on very finely sampled curves (bound well under 1e-9)."""
    r = sm.solve(finger, surface, shift, **kw, method="exact", tolerance=1e-10)
    assert r.error_bound < 1e-9
    return r.strain, r.error_bound


# Scenes where methods are known to struggle (the list), with what each
# method must do there: "answer" (within its own error bound) or "refuse".
SCENES = {
    "rectangle (walls, corners)": (
        sm.notch_profile(5.0),
        sm.Plate([(sm.Rectangle(1.0, 0.7), 0.0)]),
        -1.7,
        {"si_model": "refuse"},
    ),
    "triangle apex (corner)": (
        sm.notch_profile(5.0),
        sm.Plate([(sm.Triangle(0.7, 0.7), 0.0)]),
        -1.3,
        {},
    ),
    "near tangency x1 = r - 1e-4": (
        sm.notch_profile(5.0),
        sm.Plate([(sm.Semicircle(0.7), 0.0)]),
        -(0.7 - 1e-4),
        {},
    ),
    "near tangency x1 = r + 1e-9": (
        sm.notch_profile(5.0),
        sm.Plate([(sm.Semicircle(0.7), 0.0)]),
        -(0.7 + 1e-9),
        {},
    ),
    "feature wider than the notch": (
        sm.notch_profile(1.0),
        sm.Plate([(sm.Semicircle(0.7), 0.0)]),
        -0.45,
        {"si_model": "refuse"},
    ),
    "two features in the notch": (
        sm.notch_profile(5.0),
        sm.Plate([(CAP, 0.0), (CAP, 2.4)]),
        -1.3,
        {"si_model": "refuse", "closed_form": "refuse"},
    ),
    "notch shallower than the feature": (
        # The finger rides on the dot's top against the notch's ceiling; the lift
        # carries that, so even the SI's model (which has no ceiling) holds.
        sm.notch_profile(5.0, depth=0.3),
        sm.Plate([(CAP, 0.0)]),
        -2.5,
        {},
    ),
}
METHODS = ["auto", "closed_form", "exact", "si_model", "grid"]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("scene", list(SCENES))
def test_each_method_answers_correctly_or_refuses(scene, method):
    finger, surface, shift, expect = SCENES[scene]
    b = finger.x[-1] - finger.x[0] - 6.0
    kw = corner_clamps(b)
    truth, slack = reference(finger, surface, shift, **kw)
    if expect.get(method) == "refuse":
        with pytest.raises(sm.MethodNotApplicable) as info:
            sm.solve(finger, surface, shift, **kw, method=method)
        assert info.value.method == method and info.value.reason
        return
    r = sm.solve(finger, surface, shift, **kw, method=method)
    assert abs(r.strain - truth) <= r.error_bound + slack, (r.strain, truth, r.error_bound)
    # An answer, not a shrug (the grid's bound is loose on steep flanks: see README).
    assert r.error_bound < (1e-3 if method in ("auto", "closed_form", "exact") else 2e-2)


def test_shallow_notch_presses_the_membrane_on_the_ceiling():
    finger = sm.notch_profile(5.0, depth=0.3)
    r = sm.solve(finger, sm.Plate([(CAP, 0.0)]), -2.5, **corner_clamps(5.0), method="exact")
    assert r.lift == pytest.approx(0.4)
    assert any(a <= 2.5 + 1e-9 and b >= -2.5 for a, b in r.supports)


@pytest.mark.parametrize("x1", [0.3, 0.7, 1.0, 2.2, 4.0])
@pytest.mark.parametrize(
    "feature", [sm.Semicircle(0.7), CAP, sm.SphericalCap(1.44, 0.48), sm.Triangle(0.7, 0.5)]
)
def test_closed_form_equals_exact_solver(feature, x1):
    finger = sm.notch_profile(5.0)
    plate = sm.Plate([(feature, 0.0)])
    a = sm.solve(finger, plate, -x1, method="closed_form")
    e = sm.solve(finger, plate, -x1, method="exact", tolerance=1e-9)
    assert a.strain == pytest.approx(e.strain, abs=e.error_bound + 1e-12)
    assert a.lift == pytest.approx(e.lift, abs=1e-12)


@pytest.mark.parametrize("min_lift", [0.2, 0.5])
def test_closed_form_with_a_fixed_height(min_lift):
    finger = sm.notch_profile(1.6)
    plate = sm.Plate([(sm.Semicircle(0.7), 0.0)])
    for x1 in (0.3, 0.8, 1.2):
        a = sm.solve(finger, plate, -x1, min_lift=min_lift, method="closed_form")
        e = sm.solve(finger, plate, -x1, min_lift=min_lift, method="exact", tolerance=1e-9)
        assert a.strain == pytest.approx(e.strain, abs=1e-9)
        assert a.lift >= min_lift


@pytest.mark.parametrize("feature", [sm.Semicircle(0.7), CAP, sm.SphericalCap(1.44, 0.48)])
def test_closed_form_with_a_corner_on_the_arc_is_as_accurate_as_its_bound(feature):
    """A notch corner resting on the arc (a sunk dot touching the finger at a fixed
    height): the tangent length and its angle are each sqrt(eps)-sensitive there; the
    length they make is smooth and must not carry that (the bound says 1e-12). Moving
    the scene along x changes only rounding, so the length must stay within the bound."""
    from strainmodel.solver._closed import as_notch, closed_form_lengths

    notch = as_notch(sm.notch_profile(5.0))
    zc, r = feature.circle
    lengths = []
    for ax in (-0.1, -0.25, -0.4):
        lift = zc + np.sqrt(r * r - ax * ax)  # the corner at (ax, lift) lies on the circle
        u = ax - notch.left
        for origin in (0.0, 0.3, 3.0, 30.0, 300.0):
            L, touching = closed_form_lengths(notch, feature, origin, [u + origin], [lift])
            assert touching[0]
            lengths.append((ax, float(L[0])))
    for ax in (-0.1, -0.25, -0.4):
        got = [L for a, L in lengths if a == ax]
        assert max(got) - min(got) <= 1e-12


def test_exact_solver_converges_at_first_order_in_the_chord_tolerance():
    finger = sm.notch_profile(5.0)
    plate = sm.Plate([(sm.Semicircle(0.7), 0.0)])
    x1 = np.array([0.35, 1.0, 2.0])
    truth = sm.sweep(finger, plate, -x1, **corner_clamps(5.0), method="closed_form").strain
    tols = np.logspace(-3, -7, 9)
    err = []
    for t in tols:
        r = sm.sweep(finger, plate, -x1, **corner_clamps(5.0), method="exact", tolerance=t)
        e = np.abs(r.strain - truth)
        assert np.all(e <= r.error_bound)
        err.append(e.max())
    order = np.polyfit(np.log(tols), np.log(err), 1)[0]
    assert order == pytest.approx(1.0, abs=0.1)


def test_grid_baseline_converges_with_its_grid():
    finger = sm.notch_profile(5.0)
    plate = sm.Plate([(sm.Triangle(0.7, 0.7), 0.0)])
    x1 = 1.2345  # the apex off every grid point
    truth = sm.solve(finger, plate, -x1, **corner_clamps(5.0), method="closed_form").strain
    errs = []
    for n in (51, 101, 201, 401):
        r = sm.solve(finger, plate, -x1, **corner_clamps(5.0), method="grid", grid_points=n)
        errs.append(abs(r.strain - truth))
        assert errs[-1] <= r.error_bound + 1e-12
    assert errs[-1] < errs[0]


def test_si_model_refuses_a_profile_surface():
    finger = sm.notch_profile(5.0)
    surface = sm.Plate([(CAP, 0.0)]).profile(-10, 10, 1e-4)
    with pytest.raises(sm.MethodNotApplicable, match="Plate"):
        sm.solve(finger, surface, -1.0, method="si_model")


def test_closed_form_refuses_a_finger_that_is_not_a_notch():
    finger = sm.Profile([-3, 0, 1, 2, 5], [0, 0, 1, 0, 0])  # a V groove
    with pytest.raises(sm.MethodNotApplicable, match="rectangular notch"):
        sm.solve(finger, sm.Plate([(CAP, 0.0)]), -1.0, method="closed_form")


def test_unknown_method_is_a_parameter_error():
    with pytest.raises(sm.ParameterError, match="method='fast' is not one of"):
        sm.solve(sm.notch_profile(5.0), sm.Plate([]), method="fast")


def test_the_sampled_surface_meets_the_finger_where_it_rests_on_a_curve():
    """Where a finger vertex rests on an arc (riding contact), the sampled surface the
    exact sweep uses holds that true point, the finger's own vertex and the arc's height
    there, so the sampled surface is not a chord's depth under the finger where it
    rides. (Only features under the finger are searched for such vertices.)"""
    from strainmodel.solver._closed import as_notch, closed_lift
    from strainmodel.solver._scene import _Scene

    finger = sm.notch_profile(1.6, margin=3.0)
    cap = sm.Semicircle(0.7)
    plate = sm.Plate([(cap, 0.0), (sm.Semicircle(0.5), 40.0)])  # the second out of reach
    scene = _Scene.build(finger, plate, None, None, None, "exact", 1e-4, None)
    shifts = -np.array([0.2, 0.5, 1.0, 1.3])
    lift = closed_lift(as_notch(finger), cap, 0.0, shifts)
    sp, tol = scene.surface_profile(shifts, lift)
    assert tol > 0
    rests = np.r_[finger.x[2] + shifts[:2], finger.x[3] + shifts[2:]]  # a notch corner on the arc
    for x in rests:
        k = np.flatnonzero(sp.x == x)
        assert k.size == 1 and sp.z[k[0]] == pytest.approx(cap.height_at(x), abs=1e-15)
    coarse, _ = scene.surface_profile(shifts)  # without the lift: the curve's samples only
    assert not np.isin(rests, coarse.x).any()


def test_a_notch_is_recognised_with_a_finger_around_it_and_within_its_tolerance():
    """The SI's notch alone, the same notch with rounded sides beyond its flats (a built
    finger's section), and with rounding in its vertices: one notch each; a wall off by
    more than the tolerance, or a second notch, is none."""
    from strainmodel.solver._closed import as_notch

    plain = as_notch(sm.notch_profile(5.0, depth=2.0, margin=3.0))
    assert (plain.x0, plain.left, plain.right, plain.x1, plain.base, plain.depth) == (
        -3.0, 0.0, 5.0, 8.0, 0.0, 2.0,
    )  # fmt: skip
    t = np.linspace(0.0, np.pi / 2, 9)[1:]
    side = np.c_[-3.0 - np.sin(t), 1.0 - np.cos(t)][::-1]  # a rounded edge up the side
    x = np.r_[side[:, 0], -3.0, 0.0, 0.0, 5.0, 5.0, 8.0, 8.0 + np.sin(t)]
    z = np.r_[side[:, 1], 0.0, 0.0, 2.0, 2.0, 0.0, 0.0, 1.0 - np.cos(t)]
    rounded = as_notch(sm.Profile(x, z, "finger"))
    assert (rounded.x0, rounded.left, rounded.right, rounded.x1) == (-3.0, 0.0, 5.0, 8.0)
    k = side.shape[0]  # x[k:k + 6]: the flat, the notch's four corners, the flat
    noisy = z.copy()
    noisy[[k + 4, k + 5]] += [2e-16, -3e-16]  # (a CAD section's flats: -2.2e-16 and 0)
    assert as_notch(sm.Profile(x, noisy, "finger")) is None  # exact by default
    n = as_notch(sm.Profile(x, noisy, "finger"), tol=1e-9)
    assert n is not None and n.deviation == pytest.approx(5e-16) and n.left == 0.0
    tilted = x.copy()
    tilted[k + 4] += 1e-6  # a wall leaning a micrometre
    assert as_notch(sm.Profile(tilted, z, "finger"), tol=1e-9) is None
    two = sm.Profile(
        [-3.0, 0.0, 0.0, 2.0, 2.0, 3.0, 3.0, 4.0, 4.0, 6.0],
        [0.0, 0.0, 2.0, 2.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0],
        "finger",
    )
    assert as_notch(two, tol=1e-9) is None


@pytest.mark.parametrize("feature", [sm.Semicircle(0.7), CAP])
def test_closed_form_answers_a_notch_with_rounded_sides_as_exact_does(feature):
    """Clamped up the finger's sides, the membrane lies on its rounded edges whatever
    the surface (the sides' length never changes): the closed form answers the notch,
    and where the feature is under an edge, the finger rides on it as exact says."""
    t = np.linspace(0.0, np.pi / 2, 17)[1:]
    x = np.r_[(-3.0 - np.sin(t))[::-1], -3.0, 0.0, 0.0, 5.0, 5.0, 8.0, 8.0 + np.sin(t)]
    z = np.r_[(1.0 - np.cos(t))[::-1], 0.0, 0.0, 2.0, 2.0, 0.0, 0.0, 1.0 - np.cos(t)]
    finger = sm.Profile(x, z, "finger")
    xs = np.linspace(-5.0, 10.0, 301)
    kw = {"clamps": (-4.0, 9.0), "gauge": 5.0}
    auto = sm.sweep(finger, sm.Plate([(feature, 0.0)]), xs, **kw)
    exact = sm.sweep(finger, sm.Plate([(feature, 0.0)]), xs, method="exact", **kw)
    # every position with the feature in reach (under the edges too) in closed form
    assert set(auto.method_counts) == {"closed_form", "none"}, auto.method_counts
    assert auto.method_counts["closed_form"] > 150
    np.testing.assert_array_less(
        np.abs(auto.strain - exact.strain), auto.error_bound + exact.error_bound + 1e-15
    )
    assert auto.strain.max() > 0.01


def test_closed_form_refuses_a_notch_whose_surroundings_the_membrane_bridges():
    """Beyond the flats the membrane spans a hollow of the finger (it is not held on
    it there): a feature under the hollow would stretch it, which no closed form of the
    notch says; auto answers it exactly."""
    x = np.array([-5.0, -4.0, -3.5, -3.0, 0.0, 0.0, 5.0, 5.0, 8.0, 9.0])
    z = np.array([0.5, 0.1, 0.4, 0.0, 0.0, 2.0, 2.0, 0.0, 0.0, 0.5])
    finger = sm.Profile(x, z, "finger")
    plate = sm.Plate([(sm.Semicircle(0.7), 0.0)])
    with pytest.raises(sm.MethodNotApplicable, match="one rectangular notch"):
        sm.solve(finger, plate, 2.5, clamps=(-5.0, 9.0), method="closed_form")
    r = sm.solve(finger, plate, 2.5, clamps=(-5.0, 9.0))
    assert r.method is sm.Method.EXACT


@pytest.mark.parametrize(
    ("flats", "base"),
    [((0.0, -1e-12), 0.0), ((0.0, -2.2e-16), 0.0), ((0.7, 0.7), 0.7), ((1.3, 1.3), 1.3)],
    ids=["a flat 1e-12 low", "a CAD flat", "flats at 0.7", "flats at 1.3"],
)
def test_a_rectangle_over_a_wall_lifts_the_finger_and_strains_nothing(flats, base):
    """Found by a red team: a rectangle straddling the notch's wall carries the finger on
    its top, so the membrane runs straight across; the closed form compared the top with
    the corners' height (equal there) and, a rounding either way, added the overhang."""
    zl, zr = flats
    p = sm.Profile([-6, -2.5, -2.5, 2.5, 2.5, 6], [zl, zl, base + 2, base + 2, zr, zr], "finger")
    kw = {"clamps": (-6.0, 6.0), "gauge": 5.0}
    xs = np.linspace(-4.0, 4.0, 161)
    for feature in (sm.Rectangle(1.0, 0.3), sm.Rectangle(1.0, 0.1), sm.Rectangle(6.0, 0.2)):
        plate = sm.Plate([(feature, 2.475)])
        auto = sm.sweep(p, plate, xs, **kw)
        exact = sm.sweep(p, plate, xs, method="exact", **kw)
        assert auto.method_counts.get("closed_form", 0) > 0
        np.testing.assert_array_less(
            np.abs(auto.strain - exact.strain), auto.error_bound + exact.error_bound + 1e-15
        )
