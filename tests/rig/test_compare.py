"""Measured against predicted on synthetic images with a known answer."""

import numpy as np
import pytest
from scipy.ndimage import shift

import rig


def blobs(ny=25, nx=66, centres=((10.0, 12.0), (30.3, 14.6), (45.0, 6.2)), sigma=1.6):
    y, x = np.mgrid[0:ny, 0:nx]
    img = np.zeros((ny, nx))
    for cx, cy in centres:
        img += np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * sigma**2))
    return 0.03 * img  # strain


# (1.93, 0.25), (0.3, 2.2): the best integer shift has a zero component, where
# scipy's default simplex is too small to move
@pytest.mark.parametrize(
    ("dy", "dx"), [(0.0, 0.0), (0.3, -0.4), (-1.7, 2.25), (1.93, 0.25), (0.3, 2.2)]
)
def test_a_known_shift_scale_and_offset_are_recovered(dy, dx):
    pred = np.stack([blobs(), blobs(centres=((20.0, 8.0), (50.0, 18.0)))])
    rng = np.random.default_rng(0)
    gf, off = np.array([14.0, 11.0]), np.array([0.01, -0.02])
    meas = np.stack([gf[k] * shift(pred[k], (dy, dx), order=3) + off[k] for k in range(2)])
    meas += rng.normal(0, 0.002, meas.shape)
    c = rig.compare_images(meas, pred, pitch=0.5)
    assert c.shift_px == pytest.approx((dx, dy), abs=0.06)  # x before y
    assert c.shift_mm == pytest.approx((0.5 * dx, 0.5 * dy), abs=0.03)
    assert c.scale == pytest.approx(gf, rel=0.03)
    assert c.offset == pytest.approx(off, abs=0.003)
    assert c.overall > 0.99 and (c.correlation > 0.99).all()
    assert c.peaks_matched == c.peaks_predicted == 5
    assert c.peak_errors_mm.max() < 0.05
    s = c.summary()
    assert s["peaks_matched"] == 5 and len(s["correlation"]) == 2


def test_missing_pixels_and_a_strip_no_feature_reaches():
    pred = np.stack([blobs(), np.zeros((25, 66))])
    meas = 12.0 * pred + 0.005
    meas[0, :3, :5] = np.nan  # touches not recorded
    c = rig.compare_images(meas, pred, pitch=0.5)
    assert np.isnan(c.correlation[1]) and np.isnan(c.scale[1])
    assert c.scale[0] == pytest.approx(12.0, rel=1e-3) and c.overall > 0.999
    assert c.summary()["correlation"][1] is None


def test_a_wrong_image_does_not_look_right():
    pred = blobs()[None]
    other = blobs(centres=((40.0, 3.0), (5.0, 20.0)))[None]
    assert rig.compare_images(other, pred, 0.5, max_shift=1).overall < 0.3


@pytest.mark.parametrize(
    ("meas", "pred", "match"),
    [
        (np.zeros((1, 4, 4)), np.zeros((1, 4, 5)), "differ in shape"),
        (np.zeros((1, 4, 4)), np.zeros((1, 4, 4)), "the predicted image is flat"),
        (np.full((1, 4, 4), np.nan), np.eye(4)[None], "fewer than 4 pixels"),
    ],
)
def test_bad_images_are_refused(meas, pred, match):
    with pytest.raises(rig.PlanError, match=match):
        rig.compare_images(meas, pred, 0.5)


def test_peaks_are_feature_centroids():
    p = rig.processing._compare.peaks(blobs(centres=((10.25, 12.5),)))
    assert p == pytest.approx(np.array([[12.5, 10.25]]), abs=0.02)
    assert rig.processing._compare.peaks(np.zeros((5, 5))).shape == (0, 2)
