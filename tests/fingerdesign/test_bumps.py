"""Bump shapes as registered classes: each one's CAD, exact section area and profile
agree; a new shape is one class."""

from dataclasses import replace
from typing import ClassVar

import numpy as np
import pytest
import scipy.integrate

import fingerdesign as fd
from fingerdesign import bumps
from fingerdesign._cad import expected_section_area
from fingerdesign._design import design_from_dict, design_table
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


class Frustum(bumps.BumpShapeType):
    """A toy shape with a parameter of its own: a truncated cone, its top ``top`` times
    its base diameter (what a module in fingerdesign/bumps/ would hold)."""

    name = "frustum_test"
    options: ClassVar = {"top": bumps.Option(0.5, "(of the base diameter)", 0.0, 1.0)}

    def spans(self, bump, length):
        d = length("bump.diameter", bump.diameter)
        if bump.height > d / 2:
            raise fd.DesignError(f"bump.height={bump.height:g} mm must be <= {d / 2:g} mm")
        return d, d, d

    def solid(self, bd, bump, downward):
        r, h = bump.diameter / 2, bump.height
        cone = bd.Cone(r, r * bump.option("top"), h, align=(bd.Align.CENTER,) * 2 + (bd.Align.MIN,))
        if downward:  # the base on the bottom face, the top below it
            cone = bd.Rot(180, 0, 0) * cone
        return bd.Pos(bump.x, bump.y, 0) * cone

    def _z(self, bump, y, x):
        r, h = bump.diameter / 2, bump.height
        rho = np.hypot(np.asarray(x) - bump.x, y - bump.y)
        return np.clip(h * (r - rho) / (r - r * bump.option("top")), 0.0, h)

    def section_area(self, bump, y):
        r = bump.diameter / 2
        if abs(y - bump.y) >= r:
            return 0.0
        c = np.sqrt(r * r - (y - bump.y) ** 2)
        return scipy.integrate.quad(lambda x: float(self._z(bump, y, x)), bump.x - c, bump.x + c,
                                    points=[bump.x], epsabs=1e-12)[0]  # fmt: skip

    def profile(self, bump, y, n):
        r = bump.diameter / 2
        if abs(y - bump.y) >= r:
            return None
        c = np.sqrt(r * r - (y - bump.y) ** 2)
        x = np.linspace(bump.x - c, bump.x + c, max(n, 2001))
        z = self._z(bump, y, x)
        z[[0, -1]] = 0.0
        return x, z


@pytest.fixture
def frustum():
    bumps.register(Frustum)
    try:
        yield
    finally:
        bumps.SHAPES.pop("frustum_test")


def test_a_shape_with_its_own_parameter_takes_it_from_the_design_file(frustum):
    table = {"groove": {"width": 4.0},
             "bump": {"shape": "frustum_test", "diameter": 2.0, "height": 0.5, "x": 4.0,
                      "top": 0.3}}  # fmt: skip
    d = design_from_dict(table)
    b = d.bumps[0]
    assert b.option("top") == 0.3 and b.options == (("top", 0.3),)
    assert design_table(d)["bumps"][0]["top"] == 0.3  # as the file has it
    assert fd.Design.from_dict(__import__("tomllib").loads(fd.design_to_toml(d))) == d
    f = fd.build(d)
    x = np.linspace(-5.5, 5.5, 2201)
    for y in (0.0, 0.4):
        np.testing.assert_allclose(
            fd.section(f, y).lower(x), analytic_section(d, y).lower(x), atol=2e-3
        )
    # the default where the file leaves it out; a flatter top is a wider section
    wide = design_from_dict({**table, "bump": {**table["bump"], "top": 0.8}})
    plain = {k: v for k, v in table["bump"].items() if k != "top"}
    assert design_from_dict({**table, "bump": plain}).bumps[0].option("top") == 0.5
    assert expected_section_area(wide, "finger", 0.0) > expected_section_area(d, "finger", 0.0)


@pytest.mark.parametrize(
    ("bump", "message"),
    [
        ({"top": 1.0}, r"bump\.top=1 \(of the base diameter\) must lie strictly between 0 and 1"),
        ({"top": "wide"}, r"bump\.top='wide' must be a number in \(of the base diameter\)"),
        ({"tip": 0.2}, r"unknown key 'tip' \(known: .*top"),
    ],
)
def test_a_shapes_own_parameter_is_checked(frustum, bump, message):
    table = {"shape": "frustum_test", "diameter": 2.0, "height": 0.5, "x": 4.0, **bump}
    with pytest.raises(fd.DesignError, match=message):
        design_from_dict({"groove": {"width": 4.0}, "bump": table})


def test_the_sis_caps_have_no_parameter_of_their_own():
    with pytest.raises(fd.DesignError, match=r"bump\.top: not a parameter of a 'round' bump"):
        fd.Bump(diameter=1.5, height=0.5, options={"top": 0.5})
    with pytest.raises(fd.DesignError, match=r"unknown key 'top'"):
        design_from_dict({"bump": {"diameter": 2.0, "height": 0.5, "top": 0.5}})


def test_the_print_tolerance_varies_every_bump_round_or_oval():
    """(An oval bump once crashed the draws: it has no one diameter; and only the first
    bump was varied, the others dropped from every drawn finger.)"""
    d = fd.Design(
        bumps=(fd.Bump(diameter=1.5, height=0.5, x=-3.0),
               fd.Bump(shape="oval", diameter_x=2.0, diameter_y=3.0, height=0.6, x=3.0)),
        tolerance=fd.Tolerance(print=0.1),
    )  # fmt: skip
    from fingerdesign._draws import draws

    drawn = [f.bumps for f, _, _ in draws(d, 16, seed=3)]
    assert all(len(b) == 2 and b[1].shape == "oval" for b in drawn)
    wide = np.array([(b[0].diameter, b[1].diameter_x, b[1].diameter_y) for b in drawn])
    assert np.ptp(wide, axis=0).min() > 0.05  # each varies
    np.testing.assert_allclose(wide[:, 1] - 2.0, wide[:, 0] - 1.5)  # one printer: one draw
    np.testing.assert_allclose(wide[:, 2] - wide[:, 1], 1.0)
    assert np.abs(wide - [1.5, 2.0, 3.0]).max() <= 0.1
    with pytest.raises(fd.DesignError, match=r"print=0\.6 mm must be < bump\[0\]'s height"):
        replace(d, tolerance=fd.Tolerance(print=0.6))
