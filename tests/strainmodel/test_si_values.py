"""The SI's reference numbers and shapes (Supplementary Information, Modeling)."""

import numpy as np
import pytest

import strainmodel as sm

METHODS_ON_SMOOTH = ["auto", "closed_form", "exact", "si_model", "grid"]


def notch_scene(b):
    """The SI's notch scenes: clamps at the notch corners, gauge = notch width."""
    return sm.notch_profile(b), {"clamps": (0.0, b), "gauge": b}


@pytest.mark.parametrize("method", METHODS_ON_SMOOTH)
def test_triangle_8_554_percent(method):
    # Triangle of height h and width 2h in a notch b = 3h, apex at x1 = h/2 (SI eq. 13/16).
    h = 1.0
    finger, kw = notch_scene(3 * h)
    plate = sm.Plate([(sm.Triangle(h, h), h / 2)])
    r = sm.solve(finger, plate, **kw, method=method)
    expected = (h / 2 * (np.sqrt(2) + np.sqrt(26)) - 3 * h) / (3 * h)
    assert expected == pytest.approx(0.08554, abs=5e-6)
    assert r.strain == pytest.approx(expected, abs=max(r.error_bound, 1e-12))
    if method in ("closed_form", "exact"):
        assert r.strain == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("method", METHODS_ON_SMOOTH)
@pytest.mark.parametrize(("x1", "percent"), [(0.35, 0.349), (1.0, 6.367), (2.0, 4.117)])
def test_semicircle_r07_b5(method, x1, percent):
    finger, kw = notch_scene(5.0)
    plate = sm.Plate([(sm.Semicircle(0.7), x1)])
    r = sm.solve(finger, plate, **kw, method=method)
    assert 100 * r.strain == pytest.approx(percent, abs=5e-4 + 100 * r.error_bound)
    # And each method is as good as it says, against the closed form.
    exact = sm.solve(finger, plate, **kw, method="closed_form").strain
    assert abs(r.strain - exact) <= r.error_bound + 1e-15


def test_semicircle_closed_form_matches_si_equations_22_to_32():
    """Evaluate the SI's own trigonometric formulas and compare."""
    r, b = 0.7, 5.0

    def si(x1):
        if x1 <= r:  # eq. 22-28
            beta = np.arccos(x1 / r)
            phi2 = np.arctan(r * np.sin(beta) / (b - x1))
            t = np.sqrt((r * np.sin(beta)) ** 2 + (b - x1) ** 2 - r * r)
            phi1 = np.arctan(t / r)
            alpha = np.pi - beta - phi1 - phi2
            return r * alpha + t
        t1, t2 = np.sqrt(x1**2 - r * r), np.sqrt((b - x1) ** 2 - r * r)  # eq. 29-32
        return r * (np.arctan(r / t1) + np.arctan(r / t2)) + t1 + t2

    finger, kw = notch_scene(b)
    x1 = np.linspace(0.05, 2.5, 50)
    res = sm.sweep(finger, sm.Plate([(sm.Semicircle(r), 0.0)]), -x1, **kw, method="closed_form")
    expected = np.array([(si(x) - b) / b for x in x1])
    # The SI's arccos form loses digits where the corner rides near the circle's foot.
    np.testing.assert_allclose(res.strain, expected, atol=1e-9)


def test_rectangle_equations_33_34():
    w, h, b = 1.0, 0.7, 5.0
    finger, kw = notch_scene(b)
    x1 = np.linspace(w + 0.01, b - 0.01, 40)  # x1: the rectangle's right edge from the left corner
    res = sm.sweep(finger, sm.Plate([(sm.Rectangle(w, h), 0.0)]), -(x1 - w / 2), **kw)
    L = w + np.sqrt(h * h + (x1 - w) ** 2) + np.sqrt(h * h + (b - x1) ** 2)
    np.testing.assert_allclose(res.strain, (L - b) / b, atol=1e-12)
    assert set(res.methods) == {"closed_form"}
    exact = sm.sweep(
        finger, sm.Plate([(sm.Rectangle(w, h), 0.0)]), -(x1 - w / 2), **kw, method="exact"
    )
    np.testing.assert_allclose(exact.strain, (L - b) / b, atol=1e-12)
    # Partly under the margin the finger rides on it: no strain (the abrupt jump).
    out = sm.solve(finger, sm.Plate([(sm.Rectangle(w, h), 0.2)]), **kw)
    assert out.strain == 0.0


def peaks(x, y):
    i = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    return x[i], y[i]


def test_semicircle_peaks_at_r_from_each_edge():
    r, b = 0.7, 5.0
    finger, kw = notch_scene(b)
    x1 = np.linspace(0.0, b, 5001)
    res = sm.sweep(finger, sm.Plate([(sm.Semicircle(r), 0.0)]), -x1, **kw)
    px, _ = peaks(x1, res.strain)
    np.testing.assert_allclose(px, [r, b - r], atol=1e-3)


def test_triangle_peaks_at_h_and_single_peak_when_matched():
    h = 0.7
    tri = sm.Plate([(sm.Triangle(h, h), 0.0)])
    x1 = np.linspace(0.0, 5.0, 5001)
    finger, kw = notch_scene(5.0)
    px, _ = peaks(x1, sm.sweep(finger, tri, -x1, **kw).strain)
    np.testing.assert_allclose(px, [h, 5.0 - h], atol=1e-3)
    finger, kw = notch_scene(2 * h)
    x1 = np.linspace(0.0, 2 * h, 2001)
    res = sm.sweep(finger, tri, -x1, **kw)
    px, _ = peaks(x1, res.strain)
    assert px.size == 1 and px[0] == pytest.approx(h, abs=1e-3)


def test_fixed_offset_peak_strain_is_quadratic_in_depth():
    """SI Figures S11/S12: r = 0.7, b = 1.6, penetration limited to y_max."""
    r, b = 0.7, 1.6
    finger, kw = notch_scene(b)
    plate = sm.Plate([(sm.Semicircle(r), 0.0)])
    x1 = np.linspace(0.0, b, 801)
    y_max = np.arange(1, 8) / 10
    peak = [sm.sweep(finger, plate, -x1, **kw, min_lift=r - y).strain.max() for y in y_max]
    c = np.polyfit(y_max, peak, 2)
    fit = np.polyval(c, y_max)
    r2 = 1 - np.sum((peak - fit) ** 2) / np.sum((peak - np.mean(peak)) ** 2)
    assert r2 >= 0.999
    assert c[0] > 0  # amplified: convex in depth
    assert np.all(np.diff(peak) > 0)
