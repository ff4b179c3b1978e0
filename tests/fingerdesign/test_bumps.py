"""Bump shapes as registered classes: each one's CAD, exact section area and profile
agree; a new shape is one class."""

import numpy as np
import pytest

import fingerdesign as fd
from fingerdesign import bumps
from fingerdesign._cad import expected_section_area
from fingerdesign._design import design_from_dict
from fingerdesign._section import analytic_section

SHAPED = [
    fd.Bump(diameter=1.5, height=0.5, x=3.5, y=0.3),
    fd.Bump(kind="divot", diameter=2.0, height=0.6, x=-3.5, y=-0.4),
    fd.Bump(shape="oval", diameter_x=2.0, diameter_y=3.0, height=0.6, x=3.0, y=0.5),
    fd.Bump(shape="oval", kind="divot", diameter_x=2.4, diameter_y=1.6, height=0.5, x=-3.0),
]


def test_the_sis_shapes_are_registered():
    assert list(bumps.SHAPES)[:2] == ["round", "oval"]
    assert all(isinstance(s, bumps.BumpShapeType) for s in bumps.SHAPES.values())
    with pytest.raises(fd.DesignError, match=r"bump.shape='star' must be one of round \| oval"):
        fd.Bump(shape="star")


@pytest.mark.parametrize("bump", SHAPED, ids=lambda b: f"{b.shape}-{b.kind}-{b.diameter_y}")
def test_each_shape_builds_the_solid_its_section_and_profile_say(bump):
    """The built finger's section equals the analytic one (its profile of the bump),
    and OCCT's section area the exact one, at planes through the bump and off it."""
    d = fd.Design(groove=None, bumps=(bump,), membrane=fd.Membrane(strips=1))
    f = fd.build(d)
    x = np.linspace(-5.5, 5.5, 2201)  # inside the rounded edges
    for y in (bump.y, bump.y + 0.3 * bump.diameter_y, bump.y + 0.49 * bump.diameter_y, 5.0):
        built, exact = fd.section(f, y, tolerance=1e-4), analytic_section(d, y, n=2001)
        # both sampled, to 1e-4 mm (the cap's steep ends the most; an oval, a scaled
        # sphere that OCCT approximates by a B-spline, as closely)
        np.testing.assert_allclose(built.lower(x), exact.lower(x), atol=4e-4)
    assert bump.form.section_area(bump, bump.y + bump.diameter_y) == 0.0
    full = expected_section_area(fd.Design(groove=None), "body", 0.0)
    seg = bump.form.section_area(bump, bump.y)
    assert seg > 0 and expected_section_area(d, "body", bump.y) == pytest.approx(
        full + (seg if bump.kind is fd.BumpKind.BUMP else -seg)
    )


def test_a_new_shape_is_one_class():
    """What a module in fingerdesign/bumps/ would hold: a flat disc (a cylinder)."""

    class Disc(bumps.BumpShapeType):
        name = "disc_test"

        def spans(self, bump, length):
            d = length("bump.diameter", bump.diameter)
            return d, d, d

        def solid(self, bd, bump, downward):
            z = -bump.height if downward else 0.0
            return bd.Pos(bump.x, bump.y, z) * bd.Cylinder(
                bump.diameter / 2, bump.height, align=(bd.Align.CENTER,) * 2 + (bd.Align.MIN,)
            )

        def _half(self, bump, y):
            r, dy = bump.diameter / 2, y - bump.y
            return np.sqrt(r * r - dy * dy) if abs(dy) < r else 0.0

        def section_area(self, bump, y):
            return 2 * self._half(bump, y) * bump.height

        def profile(self, bump, y, n):
            c = self._half(bump, y)
            if c == 0.0:
                return None
            x = bump.x + np.array([-c, -c, c, c])
            return x, np.array([0.0, bump.height, bump.height, 0.0])

    bumps.register(Disc)
    try:
        d = design_from_dict(
            {"groove": {"width": 4.0}, "bump": {"shape": "disc_test", "diameter": 2.0,
                                                "height": 0.4, "x": 4.0, "y": 0.5}}
        )  # fmt: skip
        f = fd.build(d)
        x = np.linspace(-5.5, 5.5, 1101)
        for y in (0.0, 0.5, 1.2):
            np.testing.assert_allclose(
                fd.section(f, y).lower(x), analytic_section(d, y).lower(x), atol=1e-6
            )
        with pytest.raises(TypeError, match="registered already"):

            class Other(Disc):
                pass

            bumps.register(Other)
    finally:
        bumps.SHAPES.pop("disc_test")
