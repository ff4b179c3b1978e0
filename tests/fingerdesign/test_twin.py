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
    model = rig.SensorModel(gauge_factor=true_gf, overshoot=0.0, residual=0.0, conditioning=0.0)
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
    # Every scanned dot's height is reported; those the scan constrains near the twin's
    # own (a dot at the window's edge may not be: it says so).
    from fingerdesign._predict import braille_plate

    truth = twin.plate(braille_plate(design))
    constrained = 0
    for h, xy in zip(fit.dot_heights, fit.dots, strict=True):
        k = int(np.argmin(np.hypot(*(truth.dots - xy).T)))
        if h.constrained:
            constrained += 1
            assert abs(h.value - truth.caps[k].height) < 0.06
        else:
            assert not (h.sigma < 0.25 * 0.3)
    assert constrained >= max(1, len(fit.dot_heights) - 2)
    # where the fit puts the dots (overlaid on the report's images) is where they are
    for xy in fit.fitted_dots:
        assert np.hypot(*(truth.dots - xy).T).min() < 0.1
    summary = cmp_.summary()["fit"]
    assert set(summary) >= {"plate_offset_mm", "compliance", "contact_zero_mm", "gauge_factor"}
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
    # the Jacobian's columns in two spawned workers: the same fit, number for number
    _, two = compare_scan(tmp_path / "s", design, finger=finger, workers=2)
    assert two.fit.summary() | {"seconds": 0} == fit.summary() | {"seconds": 0}
    with pytest.raises(fd.DesignError, match=r"workers=0 must be a whole number"):
        compare_scan(tmp_path / "s", design, finger=finger, workers=0)


def test_an_ideal_world_is_the_prediction(quick, tmp_path):
    """Without a twin the virtual rig measures the prediction itself (a pipeline test)."""
    design, finger = quick
    _, cmp_ = scan_twin(design, finger, tmp_path / "s", None)
    assert cmp_.overall > 0.99
    assert np.hypot(*cmp_.shift_mm) < 0.1
