"""fd.section and fd.sections on any build123d solid, not only a built finger."""

from pathlib import Path

import numpy as np
import pytest

import fingerdesign as fd
import strainmodel as sm

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def insert16():
    d = fd.load_design(EXAMPLES / "insert16.toml")
    return fd.build(d)


def test_a_fingers_own_solids_give_its_section(insert16):
    f = insert16
    want = fd.section(f, 0.3)
    got = fd.section([f.solids["body"], f.solids["insert"]], 0.3)
    np.testing.assert_allclose(got.x, want.x, atol=1e-12)
    np.testing.assert_allclose(got.z, want.z, atol=1e-12)
    alone = fd.section(f.solids["body"], 0.3)  # without its insert: the open groove
    d = f.design
    land = 0.5 * (d.insert.groove_width / 2 + d.groove.width / 2)  # under the insert
    assert float(alone.lower(land)) == d.groove.depth > float(want.lower(land)) + 1.0


def test_a_solid_pointing_up_is_read_from_its_top(insert16):
    import build123d as bd

    body = insert16.solids["body"]
    up = bd.Rot(180, 0, 0) * body  # (x, y, z) -> (x, -y, -z): the membrane side on top
    a, b = fd.section(body, 0.0), fd.section(up, 0.0, side="top")
    np.testing.assert_allclose(b.x, a.x, atol=1e-9)
    np.testing.assert_allclose(b.z, a.z, atol=1e-9)


def test_a_plain_part_is_analysed_end_to_end():
    import build123d as bd

    part = bd.Box(14, 20, 5) - bd.Pos(0, 0, -2.5) * bd.Box(5, 20, 4)  # a 5 x 2 mm groove
    (prof,) = fd.sections(part)  # one, at the middle of its length
    x = np.linspace(-4, 4, 161)
    dot = sm.SphericalCap(1.5, 0.7)
    sw = sm.position_response(prof, dot, x)  # clamps at its ends
    # the SI's notch of the same size (its left corner at x = 0, its bottom at z = 0)
    notch = sm.position_response(sm.notch_profile(5.0, 2.0, 4.5), dot, x + 2.5)
    assert (prof.z.min(), prof.z.max()) == (-2.5, -0.5)
    np.testing.assert_allclose(sw.strain, notch.strain, atol=1e-9)
    assert sw.strain.max() > 0.02


def test_what_is_not_a_solid_is_refused_by_name():
    import build123d as bd

    with pytest.raises(
        fd.DesignError, match=r"finger='groove5' must be a built finger .* or build123d"
    ):
        fd.section("groove5")
    with pytest.raises(fd.DesignError, match=r"shape 0 \(Face\) has no solid volume"):
        fd.section(bd.Rectangle(4, 4).faces()[0])
    box = bd.Box(10, 10, 2)
    with pytest.raises(fd.DesignError, match=r"y=7 mm must cut the solid, which spans -5 < y < 5"):
        fd.section(box, 7.0)
    with pytest.raises(fd.DesignError, match=r"side='left' must be 'bottom' or 'top'"):
        fd.section(box, side="left")
