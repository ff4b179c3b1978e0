"""Groove shapes as registered classes: each one's CAD, exact section and membrane
side agree; the dovetail's undercut is seen from below; a new shape is one class."""

import math
from typing import ClassVar

import numpy as np
import pytest

import fingerdesign as fd
import strainmodel as sm
from fingerdesign import grooves
from fingerdesign._design import design_from_dict, design_table
from fingerdesign._section import _seen_from_below, analytic_section
from tests.fingerdesign.test_cli import EXAMPLES

SHAPED = [
    fd.Groove("rect", 3.0, 2.0),
    fd.Groove("v", 3.0, 1.5),
    fd.Groove("round", 3.0, 1.0),
    fd.Groove("round", 2.0, 1.6),
    fd.Groove("dovetail", 3.0, 2.0),
    fd.Groove("dovetail", 2.0, 1.0, {"angle": 35.0}),
    fd.Groove("dovetail", 4.0, 3.0, {"angle": 85.0}),
]


def test_the_sis_shapes_and_the_dovetail_are_registered():
    assert list(grooves.SHAPES)[:4] == ["rect", "v", "round", "dovetail"]
    assert all(isinstance(s, grooves.GrooveShapeType) for s in grooves.SHAPES.values())


@pytest.mark.parametrize("groove", SHAPED, ids=lambda g: f"{g.shape}-{g.width:g}x{g.depth:g}")
def test_each_shape_builds_the_solid_its_section_and_area_say(groove):
    """The CAD solid's volume is the exact section area times the length (no holes,
    no rounding), and OCCT's section is the shape's own membrane side."""
    body = fd.Body(edge_radius=0.0, mount_hole_diameter=0.0)
    m = fd.Membrane(clamp_screw_diameter=0.0)
    d = fd.Design(finger=body, groove=groove, membrane=m)
    f = fd.build(d)
    want = (body.width * body.height - groove.kind.area(groove)) * body.length
    assert f.solids["body"].volume == pytest.approx(want, rel=1e-6)
    p = fd.section(f, 0.0, tolerance=1e-4)
    exact = analytic_section(d, n=20001)
    # every vertex and chord's midpoint on the true boundary, within the tolerance (as a
    # distance: near steep walls a vertical gap would overstate it)
    seg = np.hypot(np.diff(exact.x), np.diff(exact.z)).max()
    for px, pz in [(p.x, p.z), ((p.x[1:] + p.x[:-1]) / 2, (p.z[1:] + p.z[:-1]) / 2)]:
        dist = np.hypot(px[:, None] - exact.x[None, :], pz[:, None] - exact.z[None, :])
        assert dist.min(axis=1).max() <= 1e-4 + seg
    for xw in (-groove.width / 2, groove.width / 2):  # the mouth's corners, exactly
        assert np.min(np.hypot(p.x - xw, p.z)) < 1e-9


def test_a_dovetail_filters_as_the_rectangular_groove_of_its_mouth():
    dove = fd.load_design(EXAMPLES / "dovetail.toml")
    assert dove.groove.option("angle") == 60.0
    assert dove.groove.span == pytest.approx(3.0 + 2 * 2.0 / math.tan(math.radians(60)))
    rect = fd.Design(finger=dove.finger, groove=fd.Groove("rect", 3.0, 2.0))
    pd, pr = (fd.section(fd.build(d), 0.0) for d in (dove, rect))
    x = np.linspace(-6.9, 6.9, 2001)
    np.testing.assert_allclose(pd.lower(x), pr.lower(x), atol=1e-9)
    np.testing.assert_allclose(pd.upper(x), pr.upper(x), atol=1e-9)
    plate = sm.Plate([(sm.SphericalCap(1.5, 0.7), 0.0)])
    for u in (-1.0, 0.0, 0.8):
        a = sm.solve(pd, plate, u, method="exact")
        b = sm.solve(pr, plate, u, method="exact")
        assert a.strain == pytest.approx(b.strain, abs=1e-12)


def test_seen_from_below_is_the_lowest_edge_over_each_x():
    """A mushroom: a stem up from a wide cap whose rim overhangs it twice over."""
    cap = [(-3, 1), (-1, 0), (1, 0), (3, 1), (3, 2), (0.5, 2)]
    stem = [(0.5, 4), (-0.5, 4), (-0.5, 2), (-3, 2)]
    poly = np.array([*cap, *stem], dtype=float)[::-1]  # clockwise, as OCCT may give it
    ex, ez = _seen_from_below(poly, 1e-12, "mushroom")
    assert np.all(np.diff(ex) >= 0)
    for x in np.linspace(-2.999, 2.999, 601):  # brute force: the lowest crossing edge
        zs = []
        for (x0, z0), (x1, z1) in zip(poly, np.roll(poly, -1, axis=0), strict=True):
            if min(x0, x1) <= x <= max(x0, x1) and x0 != x1:
                zs.append(z0 + (x - x0) * (z1 - z0) / (x1 - x0))
        assert np.interp(x, ex, ez) == pytest.approx(min(zs), abs=1e-12)


def test_a_dovetails_parameters_are_checked_and_named():
    with pytest.raises(fd.DesignError, match=r"groove.angle=95 deg must lie strictly between"):
        fd.Groove("dovetail", 3.0, 2.0, {"angle": 95})
    with pytest.raises(fd.DesignError, match=r"groove.angle=True must be a number in deg"):
        fd.Groove("dovetail", 3.0, 2.0, {"angle": True})
    with pytest.raises(fd.DesignError, match=r"groove.angle: not a parameter of a 'rect' groove"):
        fd.Groove("rect", 3.0, 2.0, {"angle": 60})
    with pytest.raises(fd.DesignError, match=r"unknown key 'angle' \(known: depth, shape, width\)"):
        design_from_dict({"groove": {"shape": "rect", "angle": 60}})
    with pytest.raises(fd.DesignError, match=r"groove.shape='dove' must be one of rect \| v"):
        design_from_dict({"groove": {"shape": "dove"}})
    # the undercut must fit in the body, as the mouth must
    with pytest.raises(fd.DesignError, match=r"a dovetail groove 10 mm wide .* spans 12.31 mm"):
        fd.Design(groove=fd.Groove("dovetail", 10.0, 2.0, {"angle": 60}))
    # and a clamp screw must miss it
    with pytest.raises(fd.DesignError, match=r"clamp_screw_depth=3 mm would reach the groove"):
        fd.Design(groove=fd.Groove("dovetail", 5.0, 2.0, {"angle": 40}))


def test_a_grooves_parameters_round_trip_through_its_table():
    dove = fd.load_design(EXAMPLES / "dovetail.toml")
    table = design_table(dove)
    assert table["groove"] == {"shape": "dovetail", "width": 3.0, "depth": 2.0, "angle": 60.0}
    assert design_from_dict({"groove": table["groove"]}).groove == dove.groove


def test_a_new_shape_is_one_class():
    """What a module in fingerdesign/grooves/ would hold: a trapezoid narrowing upwards."""

    class Trapezoid(grooves.GrooveShapeType):
        name = "trapezoid_test"
        options: ClassVar = {"top": grooves.Option(1.0, "mm", 0.0, 100.0, "the ceiling")}

        def _pts(self, g):
            b, t, d = g.width / 2, g.option("top") / 2, g.depth
            return [(-b, -1), (-b, 0), (-t, d), (t, d), (b, 0), (b, -1)]

        def cutter(self, bd, g, length):
            face = bd.Plane.XZ * bd.Polygon(*self._pts(g), align=None)
            return bd.extrude(face, amount=length / 2, both=True)

        def area(self, g):
            return (g.width + g.option("top")) / 2 * g.depth

        def membrane_side(self, g, n=2001):
            b, t, d = g.width / 2, g.option("top") / 2, g.depth
            return np.array([-b, -t, t, b]), np.array([0.0, d, d, 0.0])

    grooves.register(Trapezoid)
    try:
        d = design_from_dict({"groove": {"shape": "trapezoid_test", "width": 4, "top": 2}})
        p = fd.section(fd.build(d), 0.0)
        x = np.linspace(-5.5, 5.5, 1101)  # inside the rounded edges
        np.testing.assert_allclose(p.lower(x), analytic_section(d).lower(x), atol=1e-9)
        with pytest.raises(TypeError, match="registered already"):

            class Other(Trapezoid):
                pass

            grooves.register(Other)
    finally:
        grooves.SHAPES.pop("trapezoid_test")


def test_geometry_the_cad_kernel_cannot_make_is_named(tmp_path, capsys):
    """A shape whose solid OCCT refuses (a fillet wider than its block): build says
    which part and which parameters, in one line from the CLI, and writes nothing."""
    from fingerdesign.cli import main

    class Filleted(grooves.GrooveShapeType):
        name = "filleted_test"

        def cutter(self, bd, g, length):
            return bd.fillet(bd.Box(g.width, length, g.depth).edges(), radius=10 * g.width)

        def area(self, g):
            return g.width * g.depth

        def membrane_side(self, g, n=2001):
            b = g.width / 2
            return np.array([-b, -b, b, b]), np.array([0.0, g.depth, g.depth, 0.0])

    grooves.register(Filleted)
    try:
        d = design_from_dict({"groove": {"shape": "filleted_test"}}, name="bad")
        with pytest.raises(fd.DesignError, match=r"^bad: the CAD kernel could not build the "
                           r"groove \(ValueError: Failed creating a fillet.*\); check "
                           r"groove.shape, groove.width, groove.depth"):  # fmt: skip
            fd.build(d)
        src = tmp_path / "bad.toml"
        src.write_text('[groove]\nshape = "filleted_test"\n')
        assert main(["build", str(src), "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "could not build the groove" in err
        assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
    finally:
        grooves.SHAPES.pop("filleted_test")
