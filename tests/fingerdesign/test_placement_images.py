"""Predicted scan images of the SI's fingers at the rig's fixed height (the judge: the
SI's measured images, Fig. 4b, S18, S20, S22)."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import fingerdesign as fd
import strainmodel as sm
from fingerdesign._predict import scan_image
from fingerdesign._records import braille_plate

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def groove5():
    d = fd.load_design(EXAMPLES / "groove5.toml")
    return d, fd.build(d)


def grid(design):
    s = design.scan
    return s.origin[0] + s.pitch * np.arange(s.nx), s.origin[1] + s.pitch * np.arange(s.ny)


def windows(design, image, plate):
    """Per dot: its peak in its own window (the groove's width either side of it, on the
    middle strip's rows through it) over the image's, and the local maxima above 10 % of
    the image's peak along the row nearest it."""
    xs, ys = grid(design)
    top = image.max()
    half = design.groove.width / 2 + plate.dot.half_width
    out = []
    for xd, yd in plate.dots:
        win = (np.abs(xs[None, :] - xd) < half) & (np.abs(ys[:, None] - yd) < 0.8)
        row = image[int(np.argmin(np.abs(ys - yd)))][np.abs(xs - xd) < half]
        inner = row[1:-1]
        maxima = np.flatnonzero((inner > row[:-2]) & (inner >= row[2:]) & (inner > 0.1 * top))
        out.append((float(image[win].max() / top), maxima.size))
    return out


def test_groove5_sees_every_dot_with_its_ghost_pair_at_the_rigs_fixed_height(groove5):
    """The SI's scans show every dot of "abc", each a ghost pair in the 5 mm groove."""
    design, finger = groove5
    plate = braille_plate(design)
    img = scan_image(design, finger, plate)
    for frac, peaks in windows(design, img[1], plate):
        assert frac >= 0.1 and peaks >= 2


def test_a_rigid_finger_riding_on_the_plate_hides_dots(groove5):
    """Riding contact (compliance 1: the rig lifts by all that would press into the
    finger) is the rigid-rig case: a dot under a margin lifts the whole finger and the
    dots in the groove vanish."""
    design, finger = groove5
    rigid = design.with_(scan=replace(design.scan, compliance=1.0))
    plate = braille_plate(rigid)
    img = scan_image(rigid, finger, plate)
    hidden = [frac < 0.1 for frac, _ in windows(rigid, img[1], plate)]
    assert sum(hidden) >= 2


def test_the_strips_images_are_offset_by_the_strip_pitch(groove5):
    """S20: the three strips on one membrane give one image, moved by their pitch."""
    design, finger = groove5
    img = scan_image(design, finger, braille_plate(design))
    pitch_px = round(design.membrane.strip_pitch / design.scan.pitch)
    for k in (0, 2):
        lags = range(-2 * pitch_px, 2 * pitch_px + 1)
        score = []
        for lag in lags:
            a = np.roll(img[1], lag, axis=0)
            score.append(float((a * img[k]).sum()))
        best = list(lags)[int(np.argmax(score))]
        assert best == (pitch_px if k == 0 else -pitch_px)


def test_insert16_has_a_faint_ghost_two_mm_off_the_dot():
    """S22b: the 0.2 mm recessed insert's ghost lies 2.0 mm from the dot, fainter than
    it at the scan's depth. (S22d's fall of the ghost at a shallower touch is not
    reproduced: see docs/model.md.)"""
    d = fd.load_design(EXAMPLES / "insert16.toml")
    finger = fd.build(d)
    prof = fd.section(finger, 0.0)
    x = np.linspace(-4.0, 4.0, 801)
    from fingerdesign._depths import placement_for

    sw = sm.position_response(
        prof,
        sm.SphericalCap(1.5, 0.7),
        x,
        placement=placement_for(d),
        **fd.solver_kwargs(finger, prof),
    )
    inner = np.abs(x) < 1.0
    outer = (np.abs(x) > 1.5) & (np.abs(x) < 3.0)
    main, ghost = sw.strain[inner].max(), sw.strain[outer].max()
    at = abs(x[outer][np.argmax(sw.strain[outer])])
    assert 1.8 < at < 2.2
    assert 0.1 * main < ghost < 0.5 * main


def test_insert16s_ghost_stays_while_the_dot_falls_at_a_shallower_touch():
    """The disagreement with S22d that docs/model.md explains, pinned: past the recess
    the ghost's dot ends pressed against the finger, so its strain is the same at every
    depth while the dot's own falls, and the ghost-to-dot ratio rises (S22d: it fell)."""
    from fingerdesign._depths import placement_for

    d = fd.load_design(EXAMPLES / "insert16.toml")
    finger = fd.build(d)
    prof = fd.section(finger, 0.0)
    x = np.linspace(-4.0, 4.0, 801)
    inner, outer = np.abs(x) < 1.0, (np.abs(x) > 1.5) & (np.abs(x) < 3.0)
    kw, main, ghost = fd.solver_kwargs(finger, prof), [], []
    for depth in (0.5, 0.4, 0.3):
        at = placement_for(d, depth)
        sw = sm.position_response(prof, sm.SphericalCap(1.5, 0.7), x, placement=at, **kw)
        main.append(sw.strain[inner].max())
        ghost.append(sw.strain[outer].max())
    np.testing.assert_allclose(ghost, 0.0343, atol=5e-4)
    np.testing.assert_allclose(main, [0.104, 0.058, 0.028], atol=1e-3)
    ratio = np.divide(ghost, main)
    assert (np.diff(ratio) > 0).all() and ratio[-1] > 1.0


def test_the_lift_comes_from_the_whole_footprint_not_the_strips():
    """A rigid finger is one body: a dot under a margin at the finger's far end, crossed
    by no strip, lifts it (riding) and hides the dot in the groove under the strip."""
    finger = sm.notch_profile(5.0, margin=4.5)
    plate = sm.BraillePlate.of_dots([(2.5, 0.0), (-2.0, 8.0)])
    kw = {"clamps": (-4.5, 9.5), "gauge": 5.0}
    args = (finger, plate, (0.0, 0.0), 0.5, 1, 1, [0.0])
    strips_only = sm.predict_image(*args, **kw)
    foot = sm.Footprint.uniform(finger, 20.0)
    riding = sm.predict_image(*args, footprint=foot, **kw)
    held = sm.predict_image(*args, footprint=foot, placement=sm.FixedHeight(0.2), **kw)
    assert strips_only.max() > 0.01  # the strip alone does not see the far dot
    assert riding.max() == 0.0  # the finger, resting on it, lifts off the groove's dot
    assert held.max() > 0.01  # held at its height, the far dot yields instead
