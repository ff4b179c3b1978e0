"""Invariants of the model, over random scenes (Hypothesis)."""

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

import strainmodel as sm

sizes = st.floats(0.2, 1.5)
features = st.one_of(
    st.builds(sm.Semicircle, sizes),
    st.builds(lambda d, f: sm.SphericalCap(d, d * f / 2), st.floats(0.5, 2.5), st.floats(0.2, 1)),
    st.builds(sm.Triangle, sizes, sizes),
    st.builds(sm.Rectangle, sizes, sizes),
)


@st.composite
def scenes(draw):
    """A notch finger (maybe shallow) over a plate with one to three features."""
    b = draw(st.floats(0.8, 6.0))
    depth = draw(st.floats(0.1, 3.0))
    n = draw(st.integers(1, 3))
    items, x = [], draw(st.floats(-2.0, 2.0))
    for _ in range(n):
        f = draw(features)
        x += f.half_width
        items.append((f, x))
        x += f.half_width + draw(st.floats(0.0, 2.0))
    return sm.notch_profile(b, depth=depth), sm.Plate(items), b


shifts = st.floats(-8.0, 4.0)


def on_an_edge(finger, plate, u, slack=1e-9):
    """A feature's base edge under a finger vertex: where a rectangle (or any wall)
    jumps from riding under the margin to sitting in the notch. The model is
    discontinuous there, so a rounding decides; such scenes are left out."""
    left, right = plate.extents
    edges = np.concatenate([left, right])
    return bool((np.abs(edges[:, None] - (finger.x[None, :] + u)) < slack).any())


@given(scenes(), shifts, st.sampled_from(["auto", "exact"]))
def test_strain_is_never_negative(scene, u, method):
    finger, plate, _ = scene
    r = sm.solve(finger, plate, u, method=method, tolerance=1e-5)
    assert r.strain >= 0.0 and r.elongation >= 0.0
    assert r.length >= r.rest_length - 1e-12


@given(scenes(), shifts)
def test_mirror_symmetry(scene, u):
    finger, plate, _ = scene
    mirrored = sm.Plate([(f, -x) for f, x in zip(plate.features, plate.centres, strict=True)])
    m_finger = finger.mirrored()
    a = sm.solve(finger, plate, u, method="exact", tolerance=1e-6)
    c = sm.solve(m_finger, mirrored, -u, method="exact", tolerance=1e-6)
    assert abs(a.strain - c.strain) <= a.error_bound + c.error_bound + 1e-12
    assert abs(a.lift - c.lift) <= 1e-12


@given(scenes(), shifts, st.floats(-20.0, 20.0))
def test_translation_invariance(scene, u, t):
    finger, plate, _ = scene
    moved = sm.Plate([(f, x + t) for f, x in zip(plate.features, plate.centres, strict=True)])
    assume(not on_an_edge(finger, plate, u))
    a = sm.solve(finger, plate, u, tolerance=1e-6)
    c = sm.solve(finger, moved, u + t, tolerance=1e-6)
    # Translating rounds positions; at a semicircle's vertical foot a 1e-15 mm change
    # lifts the finger by ~1e-8 mm, so exact equality is not to be had.
    assert abs(a.strain - c.strain) <= a.error_bound + c.error_bound + 1e-7


@given(scenes(), shifts, st.floats(0.0, 1.5), st.floats(0.0, 1.5))
def test_strain_grows_with_the_depth_of_contact(scene, u, y1, y2):
    finger, plate, _ = scene
    assume(abs(y1 - y2) > 1e-6)
    top = max(f.height for f in plate.features)
    deep, shallow = sorted([y1, y2], reverse=True)
    d = sm.solve(finger, plate, u, min_lift=top - deep, method="exact", tolerance=1e-6)
    s = sm.solve(finger, plate, u, min_lift=top - shallow, method="exact", tolerance=1e-6)
    assert d.strain >= s.strain - d.error_bound - s.error_bound - 1e-12


@given(scenes(), st.floats(30.0, 100.0), st.sampled_from([-1, 1]))
def test_zero_when_nothing_is_in_reach(scene, far, side):
    finger, plate, _ = scene
    r = sm.solve(finger, plate, side * far, method="auto")
    assert r.strain == 0.0 and r.method is sm.Method.NONE
    sw = sm.sweep(finger, plate, side * far + np.linspace(0, 5, 11))
    assert np.all(sw.strain == 0.0) and set(sw.methods) == {"none"}


@given(scenes(), st.lists(shifts, min_size=1, max_size=20))
def test_sweep_equals_solving_each_position(scene, us):
    finger, plate, _ = scene
    assume(not any(on_an_edge(finger, plate, u) for u in us))
    sw = sm.sweep(finger, plate, us, method="exact", tolerance=1e-5)
    one = [sm.solve(finger, plate, u, method="exact", tolerance=1e-5) for u in us]
    # A sweep samples curves once for all its positions (with every position's riding
    # points), a solve for its own: equal within their bounds, not to the last digit.
    slack = sw.error_bound + np.array([r.error_bound for r in one]) + 1e-11
    assert np.all(np.abs(sw.strain - [r.strain for r in one]) <= slack)
    np.testing.assert_allclose(sw.lift, [r.lift for r in one], atol=1e-12)
    auto = sm.sweep(finger, plate, us, tolerance=1e-5)
    np.testing.assert_allclose(auto.strain, sw.strain, atol=2e-5)
