"""The virtual rig as a twin: a world the prediction does not know, found again by the fit."""

from pathlib import Path

import numpy as np
import pytest

import fingerdesign as fd
import rig
from fingerdesign._rigrun import compare_scan

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def quick():
    d = fd.load_design(EXAMPLES / "quickscan.toml")
    return d, fd.build(d)


def scan_twin(design, finger, out, twin, model=None):
    field = fd.strain_field(design, finger, twin=twin)
    setup = rig.RigSetup()
    with fd.virtual_rig(design, field, model=model) as sim:
        rig.run_scan(fd.plan_for(design, setup), out, sim.port, sim.sensor.port, setup)
    return compare_scan(out, design, finger=finger)


def test_the_fit_finds_the_twins_plate_and_gauge_factors(quick, tmp_path):
    """With the sensor's own dynamics taken out (no overshoot, no residue), what the fit
    calls the gauge factor is the strips' own: within 5 %; the plate within 0.1 mm and
    0.3 deg of where the twin put it."""
    design, finger = quick
    twin = fd.Twin()
    true_gf = twin.strip_gauge_factors(design)
    model = rig.SensorModel(gauge_factor=true_gf).without_history()
    images, cmp_ = scan_twin(design, finger, tmp_path / "s", twin, model)
    fit = cmp_.fit
    assert fit.correlation > 0.999 > cmp_.overall
    for got, true in zip(fit.plate_offset, twin.plate_offset, strict=True):
        assert abs(got.value - true) < 0.1 and got.constrained
    assert abs(fit.plate_rotation.value - twin.plate_rotation) < 0.3
    seen = [k for k in range(design.membrane.strips) if fit.gauge_factor[k].value > 0]
    assert len(seen) >= 2
    for k in seen:
        assert fit.gauge_factor[k].value == pytest.approx(true_gf[k], rel=0.05)
        assert np.isfinite(fit.gauge_factor[k].sigma)
    # what the fit says it knows lies within four of its sigmas of the twin's truth (the
    # contact zero and phi too: they were once 5 and 13 sigmas off, with small bars)
    for got, true in (
        (fit.plate_rotation, twin.plate_rotation),
        (fit.contact_zero, twin.contact_zero),
        (fit.compliance, twin.compliance),
        *zip(fit.plate_offset, twin.plate_offset, strict=True),
    ):
        assert not got.constrained or abs(got.value - true) < 4 * got.sigma, (got, true)
    # Every scanned dot's height is reported; those the scan constrains (their sigma half
    # what was known before) near the twin's own; the others say so.
    from fingerdesign._fit import DOT_PRIOR
    from fingerdesign._records import braille_plate

    truth = twin.plate(braille_plate(design))
    constrained = 0
    for h, xy in zip(fit.dot_heights, fit.dots, strict=True):
        k = int(np.argmin(np.hypot(*(truth.dots - xy).T)))
        if h.constrained:
            constrained += 1
            assert abs(h.value - truth.caps[k].height) < 4 * h.sigma
        else:
            assert h.sigma >= 0.5 * DOT_PRIOR
    assert constrained >= 1
    # where the fit puts the dots (overlaid on the report's images) is where they are
    for xy in fit.fitted_dots:
        assert np.hypot(*(truth.dots - xy).T).min() < 0.1
    summary = cmp_.summary()["fit"]
    assert set(summary) >= {"plate_offset_mm", "compliance", "contact_zero_mm", "gauge_factor"}
    # what the scan cannot tell apart is said where the fit is printed
    from fingerdesign.cli import fit_line

    assert summary["entangled"] == [list(g) for g in fit.entangled]
    for group in fit.entangled:
        assert f"the scan cannot tell apart {', '.join(group)}" in fit_line(summary)
    # in a notebook: the images and the comparison plot themselves, in mm
    ax = images.plot(strip=1)
    assert ax.get_xlabel() == "x (mm)" and ax.images[0].get_extent() == list(images.box)
    res = cmp_.plot(strip=1, extent=images.extent)
    np.testing.assert_allclose(
        res.images[0].get_array().filled(np.nan), images.main[1] - cmp_.fitted[1]
    )
    assert res.images[0].get_extent() == list(images.box)
    for png in (images._repr_png_(), cmp_._repr_png_()):
        assert png[:4] == b"\x89PNG"
    assert repr(cmp_).startswith("Comparison(correlation ")
    assert repr(images).startswith("ScanImages(discrete, 3x")
    with pytest.raises(rig.PlanError, match="strip=7"):
        images.plot(strip=7)

    # the Jacobian's columns in two spawned workers: the same fit, number for number; a
    # pool started ahead serves fits one after another, each with its own measurement
    def same(a, b):
        assert a.summary() | {"seconds": 0} == b.summary() | {"seconds": 0}

    # (on a corner of the scan, 6 x 3 of its touches: any measurement gives the same
    # fit either way, and a small one makes it quickly)
    plate = fd.plate_record(design)  # the scan's: the design's braille
    corner = design.with_(scan={"nx": 6, "ny": 3})
    mine = images.main[:, :3, :6]
    rng = np.random.default_rng(3)
    other = mine + rng.normal(0.0, 0.05 * np.nanstd(mine), mine.shape)
    with fd.fit_workers(2) as pool:
        first = fd.fit_scan(mine, corner, plate, finger, cmp_.shift_mm, workers=pool)
        second = fd.fit_scan(other, corner, plate, finger, cmp_.shift_mm, workers=pool)
    same(first, fd.fit_scan(mine, corner, plate, finger, cmp_.shift_mm))
    same(second, fd.fit_scan(other, corner, plate, finger, cmp_.shift_mm))
    # a pool of one (the demo's helper): this process takes the columns it has not begun
    with fd.fit_workers(1) as pool:
        same(fd.fit_scan(other, corner, plate, finger, cmp_.shift_mm, workers=pool), second)
    assert second.summary() != first.summary() and first.correlation > 0.99
    assert first.evaluations > 10 * (5 + first.dots.shape[0])  # (not stopped at the start)
    with pytest.raises(fd.DesignError, match=r"workers=0 must be a whole number"):
        compare_scan(tmp_path / "s", design, finger=finger, workers=0)
    with pytest.raises(fd.DesignError, match=r"workers='2' must be a whole number"):
        fd.fit_workers("2")


def test_the_strain_field_interpolates_linearly_and_is_zero_off_its_grid(quick):
    """The virtual sensor's field against scipy's RegularGridInterpolator: the same
    trilinear strain on the grid and between its points, 0 beyond it, depth clamped
    below; above commanded contact it falls to none where the twin's finger first
    touches (contact_zero higher), so a finger held above the plate feels nothing."""
    from scipy.interpolate import RegularGridInterpolator

    design, finger = quick
    field = fd.strain_field(design.with_(scan={"nx": 4, "ny": 2}), finger, twin=fd.Twin())
    ref = RegularGridInterpolator(
        (field.depths, field.ys, field.xs), field.values, bounds_error=False, fill_value=0.0
    )
    rng = np.random.default_rng(5)
    n = 400
    x = rng.uniform(field.xs[0] - 1, field.xs[-1] + 1, n)
    y = rng.uniform(field.ys[0] - 1, field.ys[-1] + 1, n)
    depth = rng.uniform(-0.3, field.depths[-1] + 0.3, n)
    x[:20], y[:20] = rng.choice(field.xs, 20), rng.choice(field.ys, 20)  # on grid points
    want = ref(np.column_stack([np.clip(depth, 0, field.depths[-1]), y, x]))
    zero = fd.Twin().contact_zero
    want *= np.clip(1 + np.minimum(depth, 0) / zero, 0, 1)[:, None]
    np.testing.assert_allclose(field(x, y, depth), want, rtol=0, atol=1e-15)
    assert (field(x, y, np.full(n, -zero)) == 0).all() and (field(x, y, depth) > 0).any()
    assert (field(x, y, depth)[(x < field.xs[0]) | (y > field.ys[-1])] == 0).all()
    assert field.values.max() > 0
    with pytest.raises(ValueError, match=r"StrainField.xs must be evenly spaced"):
        fd.StrainField(field.xs[[0, 1, 3]], field.ys, field.depths,
                       field.values[:, :, [0, 1, 3]], field.plate)  # fmt: skip


def test_an_ideal_world_is_the_prediction(quick, tmp_path):
    """Without a twin the virtual rig measures the prediction itself (a pipeline test)."""
    design, finger = quick
    _, cmp_ = scan_twin(design, finger, tmp_path / "s", None)
    assert cmp_.overall > 0.99
    assert np.hypot(*cmp_.shift_mm) < 0.1


def corr(a, b):
    ok = np.isfinite(a) & np.isfinite(b) & (np.ptp(b, axis=(1, 2)) > 0)[:, None, None]
    return np.corrcoef(a[ok], b[ok])[0, 1]


@pytest.fixture(scope="module")
def quick_scan(quick, tmp_path_factory):
    design, finger = quick
    out = tmp_path_factory.mktemp("quick") / "scan"
    setup = rig.RigSetup(poll=0.002, timeout=0.5)
    fd.scan_design(design, out, setup=setup, field=fd.strain_field(design, finger))
    return out


def test_a_small_scan_matches_the_prediction(quick, quick_scan):
    design, finger = quick
    imgs, c = compare_scan(quick_scan, design, finger=finger)
    assert imgs.recorded == imgs.expected == 72
    # The virtual rig simulates this very model, so what separates the measurement
    # from the prediction is the sensor: 10-bit steps and 2 mV noise (~0.2 % dR/R
    # against peaks of ~40 %), viscoelastic overshoot and residue (a touch ends
    # ~0.5 s after the previous one: ~1 % of its peak remains) and conditioning. That
    # leaves a correlation above 0.99. A segmentation one touch off correlates ~0.77
    # (the feature is a streak along x), a flipped image lower (checked below), so 0.95
    # separates a working pipeline from a broken one.
    assert c.overall > 0.95
    for wrong in (np.roll(imgs.main, 1, axis=2), imgs.main[:, ::-1, :], imgs.main[:, :, ::-1]):
        assert corr(wrong, c.fitted) < 0.9
    assert max(abs(v) for v in c.shift_mm) < 0.05  # the rig's origin is the plan's
    live = ~np.isnan(c.scale)
    assert live.sum() == 2  # the quickscan window reaches two strips
    # the fitted gauge factor: the design's 14 times the sensor's overshoot at the peak
    assert np.all((c.scale[live] > 12) & (c.scale[live] < 20))
    assert c.peaks_matched == c.peaks_predicted > 0
    assert c.peak_errors_mm.max() < 0.25  # half a pixel


def test_the_history_baseline_takes_the_twins_streaks_out(quick, quick_scan, tmp_path):
    """The quick scan's sensor streaks (its default history); the same world scanned by a
    sensor without one is what the bench would read without it. The history baseline
    takes at least half the streaks out, and brings the image closer to that one."""
    design, finger = quick
    clean_dir = tmp_path / "clean"
    setup = rig.RigSetup(poll=0.002, timeout=0.5)
    model = rig.SensorModel(gauge_factor=design.membrane.gauge_factor).without_history()
    field = fd.strain_field(design, finger)
    with fd.virtual_rig(design, field, model=model) as sim:
        rig.run_scan(fd.plan_for(design, setup), clean_dir, sim.port, sim.sensor.port, setup)
    clean = rig.process_scan(clean_dir).main
    raw = rig.process_scan(quick_scan).main
    fixed = rig.process_scan(quick_scan, baseline="history")
    assert any(fixed.history[1].found)

    def streaks(img):
        k = (img * clean).sum() / (clean * clean).sum()
        return float(np.abs(img - k * clean).sum() / np.abs(k * clean).sum())

    assert streaks(fixed.main) < 0.5 * streaks(raw)
    assert corr(fixed.main, clean) > corr(raw, clean)
    unchanged = rig.process_scan(clean_dir, baseline="history")
    np.testing.assert_array_equal(unchanged.main, clean)  # no history: nothing taken out
    import argparse

    from fingerdesign.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for command in ("process", "compare"):  # the command line offers it
        opt = next(a for a in sub.choices[command]._actions if "--baseline" in a.option_strings)
        assert tuple(opt.choices) == rig.BASELINES


def test_a_continuous_scan_is_compared_with_the_prediction(quick, tmp_path):
    design, finger = quick
    cont = fd.Design(
        groove=design.groove, scan=fd.Scan(**{**vars(design.scan), "kind": "continuous"})
    )
    setup = rig.RigSetup(poll=0.01, timeout=0.5, sweep_feed=120.0)
    out = tmp_path / "c"
    # a sweep's ends are timed by the host's polling (10 ms, real): at a tenth of the
    # usual speed-up that is a tenth of the simulated smear
    field = fd.strain_field(design, finger)
    summary = fd.scan_design(cont, out, setup=setup, field=field, speedup=10.0)
    assert summary["kind"] == "continuous" and summary["total"] == 6
    images, c = compare_scan(out, cont, finger=finger)
    back = images.images["backward"]

    # a sweep smears the response along its direction (rise and decay), so forward
    # and backward images lag in opposite directions; both show the feature, the
    # backward one up to that lag (a pixel along x; the fit is to both)
    def lagged(a, b, s):
        n = a.shape[2]
        return corr(a[:, :, max(0, s) : n + min(0, s)], b[:, :, max(0, -s) : n + min(0, -s)])

    assert c.overall > 0.8 and max(lagged(back, c.fitted, s) for s in (-1, 0, 1)) > 0.88


@pytest.mark.parametrize(
    ("name", "damage", "rc", "says"),
    [
        ("samples.bin", lambda b: b[: len(b) // 2] + b"\xff" * 7 + b[len(b) // 2 :], 2,
         r"samples.bin' record \d+ \(byte \d+\) is damaged"),
        ("events.jsonl", lambda b: b[: len(b) // 3], 0, r"^(\d|[1-6]\d) of 72 touches processed"),
        ("events.jsonl", lambda b: b.replace(b'"touch_done"', b'"touch_dome"', 1), 0,
         r"^71 of 72 touches processed"),
        ("scan.json", lambda b: b[:-5], 2, r"scan.json' cannot be read: not JSON text"),
    ],
    ids=["samples-shifted", "events-cut", "events-garbled", "header-cut"],
)  # fmt: skip
def test_process_says_what_is_wrong_with_a_damaged_recording_in_one_line(
    quick_scan, tmp_path, capsys, name, damage, rc, says
):
    """Damage is refused in one line naming the file and the record, or what is left
    is processed and the count says what was lost."""
    import re
    import shutil

    from fingerdesign.cli import main

    out = tmp_path / "s"
    shutil.copytree(quick_scan, out)
    (out / name).write_bytes(damage((out / name).read_bytes()))
    assert main(["process", str(out)]) == rc
    said = capsys.readouterr()
    text = said.err if rc else said.out
    assert text.count("\n") == 1 and re.search(says, text), text


def test_the_fits_uncertainty_is_the_textbook_one_where_the_scan_decides():
    """The uncertainties on a linear model with a known answer: where the columns are
    independent, the sigmas of ordinary least squares with the dots' prior as rows of
    their own (written here); two columns that act alike leave both free and are named
    as entangled; a dot no column sees keeps its prior; residuals correlated along x
    (AR(1), r = 0.6) inflate the variance by about (1 + r) / (1 - r) = 4."""
    from fingerdesign import _fit

    rng = np.random.default_rng(2)
    strips, ny, nx = 2, 10, 30
    rows = strips * ny * nx
    J = rng.normal(size=(rows, 7))
    J[:, 3] = 2.0 * J[:, 4]  # contact zero and compliance act alike
    J[:, 6] = 0.0  # the second dot: no touch reaches it
    res = rng.normal(0.0, 0.01, (strips, ny, nx))
    labels = ["x", "y", "rot", "contact zero", "compliance", "dot a", "dot b"]
    unc = _fit._uncertainty(J, res, np.full(7, 0.1), labels, nd=2)
    # the textbook: the model without its free direction (compliance's column dropped:
    # the same span) and dot a's prior as one more row, s^2 (X'X)^-1
    X = J[:, [0, 1, 2, 3, 5]]
    noise = unc.noise  # the residuals' variance (dof counted), times the inflation
    assert noise == pytest.approx(
        np.sum(res**2) / (rows - 7 - 2 * strips) * unc.inflation, rel=1e-12
    )
    A = np.vstack([X / np.sqrt(noise), np.r_[0, 0, 0, 0, 1 / _fit.DOT_PRIOR][None, :]])
    want = np.sqrt(np.diag(np.linalg.inv(A.T @ A)))
    np.testing.assert_allclose(unc.sigma[[0, 1, 2, 5]], want[[0, 1, 2, 4]], rtol=1e-9)
    assert np.isinf(unc.sigma[3]) and np.isinf(unc.sigma[4])
    assert unc.sigma[6] == pytest.approx(_fit.DOT_PRIOR, rel=1e-12)
    assert ("contact zero", "compliance") in unc.entangled
    assert all("dot b" not in g for g in unc.entangled)
    assert 1.0 <= unc.inflation < 1.2  # white: (nearly) none
    # AR(1) along x
    e = rng.normal(0.0, 0.01, (strips, ny, nx * 20))
    ar = np.zeros_like(e)
    for i in range(1, e.shape[-1]):
        ar[..., i] = 0.6 * ar[..., i - 1] + e[..., i]
    J2 = rng.normal(size=(ar.size, 7))
    assert _fit._uncertainty(J2, ar, np.full(7, 0.1), labels, 2).inflation == pytest.approx(
        4.0, rel=0.1
    )


def test_the_fits_error_bars_cover_the_truth_over_twins_drawn_at_random(quick):
    """The coverage test: 8 twins with their plate offset and rotation, contact zero,
    phi, dots' heights and strips' gauge factors drawn at random, each scanned (24
    touches) and fitted. The truth lies within one reported sigma near 68 % of the time
    and within two near 95 %: within three binomial sds of those over the parameters
    counted (about 30; the fit before its uncertainties were calibrated covered 53 % and
    56 % here, with gauge factors 60 sigmas off)."""
    design, finger = quick
    small = design.with_(scan={"nx": 6, "ny": 4})
    cov = fd.fit_coverage(small, twins=8, sensor="ideal", finger=finger)  # (the same solid)
    assert cov.all_z.size >= 20 and {"plate offset", "plate rotation", "gauge factor"} <= set(cov.z)
    for p, k in ((0.683, 1.0), (0.954, 2.0)):
        assert abs(cov.within(k) - p) <= cov.tolerance(p), (k, cov.summary())
    assert len(cov.correlations) == 8 and min(cov.correlations) > 0.99
    with pytest.raises(fd.DesignError, match=r"twins=0 must be a whole number"):
        fd.fit_coverage(small, twins=0)
    with pytest.raises(fd.DesignError, match=r"sensor='perfect' must be one of ideal"):
        fd.fit_coverage(small, sensor="perfect")


def test_a_strip_of_three_pixels_is_fitted_whatever_its_conditioning_looks_like():
    """The residuals are one per measured pixel at every point the optimiser tries: a
    strip with too few pixels for the conditioning's term is fitted without it (it was
    left out at some points and not at others, and the residuals changed their length
    under the optimiser: a 3 x 1 scan's compare ended in numpy's LinAlgError)."""
    from fingerdesign import _fit

    measured = np.array([[[0.010, 0.052, 0.021]]])
    for predicted in ([0.2, 1.0, 0.4], [0.0, 1.0, 0.0]):  # lit 3 (the term kept), lit 1
        lin = _fit._linear(measured, np.array([[predicted]]), conditioned=True)
        assert np.isfinite(lin.res).all(), predicted
        assert lin.res.shape == measured.shape
