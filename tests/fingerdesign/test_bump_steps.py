"""Steps under a bump finger and a groove finger (the SI's "Possible future directions":
a bump sensor "would additionally detect steps, since it would compress one side of the
membrane, which the current configuration cannot do").

The fingers are built in build123d and the images predicted as a scan would be
(`scan_image`: the design's placement, the finger's footprint over the plate in 3-D).
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import fingerdesign as fd
import strainmodel as sm
from fingerdesign._predict import placement_for, scan_image
from fingerdesign._section import footprint

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
XS = -5.0 + 0.1 * np.arange(101)  # the finger's x across the step's edge at x = 0


@pytest.fixture(scope="module")
def fingers():
    bump = fd.load_design(EXAMPLES / "bump.toml")
    groove = fd.load_design(EXAMPLES / "groove5.toml")
    designs = {
        "round": bump,
        "oval long in y": bump.with_(
            bumps=(fd.Bump(shape="oval", diameter_x=1.5, diameter_y=3.0, height=0.5),)
        ),
        "oval long in x": bump.with_(
            bumps=(fd.Bump(shape="oval", diameter_x=3.0, diameter_y=1.5, height=0.5),)
        ),
        "groove": groove.with_(membrane=replace(groove.membrane, strips=1)),
    }
    return {k: (d, fd.build(d)) for k, d in designs.items()}


def step_plate(direction_deg):
    """A 0.3 mm step whose edge passes through the origin, up towards direction_deg."""
    return sm.ShapePlate([sm.step((0.0, 0.0), 0.3, direction_deg, reach=15.0, width=30.0)])


def scanned(design, finger, plate, axis="x"):
    """The strip's response with the finger moved along ``axis`` over the plate (through
    the origin)."""
    n, start = XS.size, (XS[0], 0.0) if axis == "x" else (0.0, XS[0])
    nx, ny = (n, 1) if axis == "x" else (1, n)
    d = design.with_(scan=replace(design.scan, origin=start, pitch=0.1, nx=nx, ny=ny))
    return scan_image(d, finger, plate)[0].ravel()


@pytest.mark.parametrize("name", ["round", "oval long in y", "oval long in x"])
def test_a_bump_sees_a_step_on_the_side_the_step_rises_towards(fingers, name):
    # The step's top presses the membrane's skirt on one side of the bump while the bump
    # is still on the low level: a response there, and none once the finger is wholly on
    # either level. Which side it is tells the step's direction.
    design, finger = fingers[name]
    up_x = scanned(design, finger, step_plate(0.0))  # rises towards +x
    up_minus_x = scanned(design, finger, step_plate(180.0))
    assert up_x.max() > 1e-3
    seen = XS[up_x > 0.05 * up_x.max()]
    assert seen.max() < 0.0  # only with the bump on the low side, before the edge
    assert (up_x[XS > 0.5] < 1e-9).all() and (up_x[XS < -4.0] < 1e-9).all()
    # the mirror image, to the sections' sampling (the bump's curve to 1e-4 mm)
    np.testing.assert_allclose(up_minus_x, up_x[::-1], atol=2e-3 * up_x.max())


def test_a_groove_cannot_see_a_step(fingers):
    # The groove's membrane lies on the finger's face: the step's top, at most level
    # with the face under it, never pushes it into the groove.
    design, finger = fingers["groove"]
    for direction in (0.0, 180.0, 90.0):
        assert scanned(design, finger, step_plate(direction)).max() < 1e-9
        assert scanned(design, finger, step_plate(direction), "y").max() < 1e-9


def test_round_and_oval_bumps_of_one_width_across_see_a_step_alike(fingers):
    # The strip's section through an oval long in y is the round bump's (one width in x,
    # one height), so across a step they answer alike; a bump wider in x meets the step
    # farther from its edge, and is strained less there.
    plate = step_plate(0.0)
    rnd, long_y, long_x = (
        scanned(*fingers[k], plate) for k in ("round", "oval long in y", "oval long in x")
    )
    np.testing.assert_allclose(long_y, rnd, atol=2e-3 * rnd.max())  # to their sampling
    assert XS[np.argmax(long_x)] < XS[np.argmax(rnd)] < 0.0
    assert long_x.max() < rnd.max()


@pytest.mark.parametrize("name", ["round", "oval long in y"])
def test_a_step_along_the_strip_is_not_seen_by_a_membrane_of_strips(fingers, name):
    # The model's limit, pinned: each strip is a string along x, so a step whose edge
    # runs along the strip leaves every section flat (the finger rides on whichever
    # level is higher) and nothing is recorded; a real sheet over an oval bump may
    # couple the two directions.
    design, finger = fingers[name]
    assert scanned(design, finger, step_plate(90.0), "y").max() < 1e-9


def sheet_at(design, finger, plate, position, ratio):
    """The strip's strain with the membrane as one sheet (docs/model.md), at one position."""
    m = design.membrane
    return sm.solve_sheet(
        footprint(finger), plate, position, m.strip_offsets, m.strip_width,
        tension_ratio=ratio, placement=placement_for(design, None), tolerance=1e-4,
    )  # fmt: skip


def test_a_sheet_over_a_bump_sees_a_step_along_the_strip(fingers):
    """Where the strips see nothing (the test above), the sheet does: the strip 1 mm on
    the low side of an edge along x, the step's top pressing the sheet to the finger's
    face beyond the edge, where the sheet at rest still rises to the bump (docs/model.md:
    5.4e-4 at r = 1). At r = 0 the sheet is the strips: nothing."""
    design, finger = fingers["round"]
    plate = step_plate(90.0)
    coupled = sheet_at(design, finger, plate, (0.0, -1.0), 1.0)
    assert coupled.strain[0] > 2e-4 and coupled.bound[0] < 0.1 * coupled.strain[0]
    alone = sheet_at(design, finger, plate, (0.0, -1.0), 0.0)
    assert alone.strain[0] <= alone.bound[0] + 1e-9


def test_in_a_sheet_an_oval_bump_sees_a_step_a_round_one_sees_less(fingers):
    """Strips cannot tell a round bump from an oval one long in y across a step (above:
    4.2e-3 at the peak for both); the sheet at r = 1 can: there the oval is strained
    some 40 % more than the round bump (docs/model.md: 3.8e-3 against 2.6e-3)."""
    plate = step_plate(0.0)
    rnd = sheet_at(*fingers["round"], plate, (-0.6, 0.0), 1.0)
    oval = sheet_at(*fingers["oval long in y"], plate, (-0.6, 0.0), 1.0)
    assert oval.strain[0] > 1.2 * rnd.strain[0]
    assert oval.strain[0] - rnd.strain[0] > 5 * (oval.bound[0] + rnd.bound[0])
