"""Scan plans with the seed's defaults, and the seed's processing on synthetic scans."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rig


def test_discrete_plan_defaults_are_the_seeds():
    p = rig.DiscretePlan()
    t = p.touches()
    assert len(t) == 66 * 25 and (p.pitch, p.dwell, p.touch_depth) == (0.5, 0.5, 0.5)
    assert p.period == 14.0  # the sketch's: while ((millis() - startTime) <= 14000)
    # 1650 touches of 14 s (the SI's 6.4 h), and the travel between them: 0.5 mm steps
    # (0.45 s each, accelerating at stock GRBL's 10 mm/s^2) and 24 returns of 32.5 mm
    step = 2 * (0.5 / 10) ** 0.5
    back = float(np.hypot(32.5, 0.5))
    ret = 500 / 60 / 10 + back / (500 / 60)  # to 8.3 mm/s and down again, cruising between
    assert p.duration() == pytest.approx(1650 * 14 + 25 * 65 * step + 24 * ret, rel=1e-6)
    fast = rig.DiscretePlan(nx=2, ny=1, period=0.0, dwell=1.0)  # 1.5 mm down and up
    down = 2 * (1.5 / 10) ** 0.5  # a triangle: it never reaches 500 mm/min
    assert fast.duration() == pytest.approx(2 * (2 * down + 1.0) + step)
    slow = rig.Machine(accel=(1000.0,) * 3)  # a stiff rig: nearly the feed's own time
    assert fast.duration(slow) == pytest.approx(2 * (3.0 / (500 / 60) + 1.0) + 0.06, rel=0.05)
    assert (t[0].x, t[0].y) == (0.0, 0.0) and (t[1].ix, t[1].iy) == (1, 0)
    assert (t[66].ix, t[66].iy, t[66].y) == (0, 1, 0.5)
    pts = p.points()
    assert pts.shape == (3 * 1650, 3)
    assert set(pts[:, 2]) == {p.z_clear, p.z_touch} and p.z_touch == -0.5


def test_continuous_plan_defaults_are_the_seeds():
    p = rig.ContinuousPlan()
    lines = p.lines()
    assert len(lines) == 25 and lines[-1].y == 12.0 and lines[0].x1 - lines[0].x0 == 33.0
    assert p.points().shape == (25 * 5, 3)
    assert p.feed == pytest.approx(33 / 50 * 60)  # 33 mm in 50 s
    # per line 50 s each way (+ 0.066 s to reach 0.66 mm/s), 1.5 mm down and up at
    # 10 mm/s^2 (triangles), 24 steps of 0.5 mm
    sweep = 33 / 0.66 + 0.66 / 10
    down = 2 * (1.5 / 10) ** 0.5
    step = 2 * (0.5 / 10) ** 0.5
    assert p.duration() == pytest.approx(25 * (2 * sweep + 2 * down) + 24 * step, rel=1e-3)


def test_bad_plans_are_refused():
    with pytest.raises(rig.PlanError, match=r"pitch=0 mm must be finite and > 0"):
        rig.DiscretePlan(pitch=0)
    with pytest.raises(rig.PlanError, match=r"nx=2.5 must be a whole number"):
        rig.DiscretePlan(nx=2.5)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-5, 30),
    st.floats(-5, 30),
    st.floats(0.1, 2),
    st.integers(1, 40),
    st.integers(1, 20),
    st.floats(-3, 3),
    st.floats(0.05, 3),
)
def test_a_plan_is_either_inside_the_limits_or_refused_whole(ox, oy, pitch, nx, ny, zc, depth):
    limits = rig.SoftLimits(x=(0, 40), y=(0, 30), z=(-5, 5), z_floor=-1.0)
    plan = rig.DiscretePlan(
        origin=(ox, oy), pitch=pitch, nx=nx, ny=ny, z_contact=zc, touch_depth=depth
    )
    pts = plan.points()
    inside = bool(
        (
            (pts[:, 0] >= 0)
            & (pts[:, 0] <= 40)
            & (pts[:, 1] >= 0)
            & (pts[:, 1] <= 30)
            & (pts[:, 2] >= -1.0)
            & (pts[:, 2] <= 5)
        ).all()
    )
    if inside:
        limits.check_plan(pts)
    else:
        with pytest.raises(rig.SoftLimitError, match="nothing was moved"):
            limits.check_plan(pts)


def test_divider_formula_is_the_seeds():
    v = np.array([1.0, 2.5, 4.0])
    np.testing.assert_allclose(rig.resistance(v), 30 * v / (5 - v))
    assert rig.adc_to_volts(1023) == pytest.approx(5.0)


def synthetic_scan(truth, samples=1000, drift=0.0, noise=0.0, seed=0):
    """Volts of a discrete scan: per touch a rise to R0 (1 + truth), a viscoelastic
    decay that does not quite return, and a slow baseline drift; 500 Hz."""
    rng = np.random.default_rng(seed)
    strips, ny, nx = truth.shape
    n_touch = nx * ny
    lead = 500
    t = np.arange(samples) / 500.0
    shape = np.where(t < 0.4, 0.0, np.exp(-(t - 0.4) / 3.0) * (1 - np.exp(-(t - 0.4) / 0.02)))
    shape /= shape.max()
    r0 = np.array([30.0, 28.0, 32.0])[:strips]
    total = lead + n_touch * samples
    base = r0[None, :] * (1 + drift * np.arange(total)[:, None] / total)
    r = base.copy()
    segments, ix, iy = [], [], []
    for k in range(n_touch):
        j, i = divmod(k, nx)
        a = lead + k * samples
        r[a : a + samples] = base[a : a + samples] * (1 + truth[:, j, i][None, :] * shape[:, None])
        segments.append((a, a + samples))
        ix.append(i)
        iy.append(j)
    r *= 1 + noise * rng.standard_normal(r.shape)
    volts = 5.0 * r / (30.0 + r)
    return volts, segments, ix, iy


def test_processing_recovers_the_image_of_a_scan():
    truth = np.random.default_rng(1).uniform(0.0, 0.2, (3, 4, 6))
    volts, seg, ix, iy = synthetic_scan(truth)
    peaks = rig.touch_peaks(volts, seg)
    img = rig.assemble(peaks, ix, iy, 6, 4)
    np.testing.assert_allclose(img, truth, atol=1e-3)


def test_a_per_touch_baseline_removes_drift_a_global_one_does_not():
    truth = np.random.default_rng(2).uniform(0.0, 0.2, (3, 3, 5))
    volts, seg, ix, iy = synthetic_scan(truth, drift=0.05)
    glob = rig.assemble(rig.touch_peaks(volts, seg), ix, iy, 5, 3)
    per = rig.assemble(
        rig.touch_peaks(volts, seg, baseline="per_touch", baseline_samples=150), ix, iy, 5, 3
    )
    assert np.abs(per - truth).max() < 2e-3 < np.abs(glob - truth).max()


def test_lowpass_tames_noise_before_the_peak():
    truth = np.full((3, 2, 3), 0.1)
    volts, seg, _, _ = synthetic_scan(truth, noise=0.01, seed=3)
    raw = rig.touch_peaks(volts, seg)
    filt = rig.touch_peaks(volts, seg, cutoff_hz=10.0)
    assert np.abs(filt - 0.1).mean() < np.abs(raw - 0.1).mean() / 2


def test_gaussian_filter_spreads_a_point():
    img = np.zeros((1, 9, 9))
    img[0, 4, 4] = 1.0
    s = rig.smooth(img, sigma=1.0)
    assert s.sum() == pytest.approx(1.0) and s[0, 4, 4] == pytest.approx(1 / (2 * np.pi), rel=0.1)


def test_the_filter_keeps_missing_pixels_missing_and_does_not_read_them_as_zero():
    img = np.full((2, 8, 10), 0.3)
    img[0, 2:5, 3:6] = np.nan  # touches not recorded
    img[1, :, 0] = np.nan
    s = rig.smooth(img, sigma=1.0)
    assert np.array_equal(np.isnan(s), np.isnan(img))
    np.testing.assert_allclose(s[np.isfinite(s)], 0.3, rtol=1e-12)  # no blurred zeros
    from scipy.ndimage import gaussian_filter

    x = np.random.default_rng(4).uniform(0.0, 0.4, (2, 8, 10))  # nothing missing: the SI's
    want = np.stack([gaussian_filter(v, 1.0, mode="nearest") for v in x])
    np.testing.assert_allclose(rig.smooth(x, sigma=1.0), want, rtol=1e-12)


def test_continuous_images_share_one_orientation():
    n = 1000
    x = np.linspace(0, 1, n)
    bump = 0.1 * np.exp(-(((x - 0.25) / 0.02) ** 2))  # a feature a quarter along the sweep
    r = 30.0 * (1 + np.concatenate([np.zeros(100), bump, bump[::-1]]))
    volts = (5.0 * r / (30.0 + r))[:, None]
    fwd, back = rig.continuous_images(volts, [(100, 100 + n, 100 + n, 100 + 2 * n)], nx=101)
    assert int(np.argmax(fwd[0, 0])) == 25 and int(np.argmax(back[0, 0])) == 25


def test_bad_processing_requests():
    with pytest.raises(rig.PlanError, match=r"baseline='median'"):
        rig.touch_peaks(np.ones((10, 1)), [(5, 9)], baseline="median")
    with pytest.raises(rig.PlanError, match=r"touch 0: samples 5..20 lie outside"):
        rig.touch_peaks(np.ones((10, 1)), [(5, 20)])


def test_processing_options_are_checked_before_any_work():
    """The one check every processing path makes (recorded scans and DAQ files)."""
    from rig.processing._analysis import check_options

    ok = {"kind": "discrete", "baseline": "global", "cutoff_hz": 25.0, "sigma": None}
    check_options(rate_hz=500.0, **ok)
    check_options(rate_hz=500.0, **{**ok, "baseline": "per_touch"})
    check_options(rate_hz=500.0, **{**ok, "baseline": "history"})
    check_options(rate_hz=500.0, **{**ok, "cutoff_hz": 0.5, "sigma": 0.5})  # slow, narrow
    check_options(rate_hz=500.0, **{**ok, "cutoff_hz": None, "kind": "continuous"})
    bad = [
        ({"baseline": "median"}, r"^baseline='median' must be one of 'global', 'per_touch'"),
        ({"baseline": "history", "kind": "continuous"}, r"^continuous scans use a global"),
        ({"baseline": "per_touch", "kind": "continuous"}, r"^continuous scans use a global"),
        ({"cutoff_hz": 0.0}, r"^cutoff_hz=0 Hz must be at least 0.05 Hz \(rate/10000: below"),
        ({"cutoff_hz": 0.049}, r"^cutoff_hz=0.049 Hz must be at least 0.05 Hz"),
        (
            {"cutoff_hz": 250.0},
            r"^cutoff_hz=250 Hz must be at least 0.05 Hz .* below 250 Hz \(rate/2, the Nyquist",
        ),
        ({"sigma": 0.0}, r"^sigma=0.0 px must be > 0 and at most 100 px$"),
        ({"sigma": float("nan")}, r"^sigma=nan px must be > 0 and at most 100 px$"),
        ({"sigma": 1e300}, r"^sigma=1e\+300 px must be > 0 and at most 100 px$"),
    ]
    for kw, match in bad:
        with pytest.raises(rig.PlanError, match=match):
            check_options(rate_hz=500.0, **{**ok, **kw})


def test_an_image_plots_with_a_colormap_or_its_name():
    """(ScanImages.plot took only a colormap's name: a Colormap object raised TypeError.)"""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    touch = {"touch": np.arange(8.0).reshape(1, 2, 4)}
    img = rig.ScanImages(rig.ScanKind.DISCRETE, touch, (0.0, 1.5, 0.0, 0.5), 0.5, 8, 8)
    for cmap in ("magma", matplotlib.colormaps["magma"]):
        ax = img.plot(cmap=cmap)
        assert ax.images[0].get_cmap().name.startswith("magma")
        plt.close(ax.figure)
