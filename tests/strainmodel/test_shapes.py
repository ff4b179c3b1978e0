"""Shapes on a plate: exact sections against plan-view geometry, bands against their
sections, the rod's arc against the solvers, and the responses the SI anticipates."""

import math

import numpy as np
import pytest
import shapely

import strainmodel as sm

NOTCH = sm.notch_profile(5.0, margin=4.5)
KW = dict(clamps=(-4.5, 9.5), gauge=5.0)

SHAPES = {
    "hex 0": sm.hex_head((0.0, 0.0), 4.0, 1.0),
    "hex 10": sm.hex_head((0.0, 0.0), 4.0, 1.0, 10.0),
    "hex 30": sm.hex_head((0.0, 0.0), 4.0, 1.0, 30.0),
    "hex 47": sm.hex_head((0.3, -0.2), 4.0, 1.0, 47.0),
    "block 20": sm.block((0.0, 0.0), 3.0, 1.5, 0.4, 20.0),
    "step 60": sm.step((0.0, 0.0), 0.5, 60.0, reach=3.0, width=4.0),
    "ring": sm.Ring((0.0, 0.0), 4.0, 2.0, 0.6),
    "dot": sm.Dot((0.0, 0.0), sm.SphericalCap(1.5, 0.7)),
    "rod y": sm.Cylinder((0.0, 0.0), 0.6, 3.0, "y", sink=0.1),
    "rod x": sm.Cylinder((0.0, 0.0), 0.6, 3.0, "x"),
}


def height_at(shape, x, y):
    """The shape's height at plan-view points, straight from its 3-D definition."""
    x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
    if isinstance(shape, sm.Prism | sm.Ring):
        inside = shapely.contains_xy(shape.outline(), x, y)
        return np.where(inside, shape.height, 0.0)
    if isinstance(shape, sm.Dot):
        c = shape.cap
        R, (cx, cy) = c.sphere_radius, shape.centre
        d2 = (x - cx) ** 2 + (y - cy) ** 2
        return np.maximum(np.where(d2 < R * R, c.height - R + np.sqrt(np.abs(R * R - d2)), 0), 0)
    r, rise = shape.radius, shape.radius - shape.sink
    (cx, cy), half = shape.centre, shape.length / 2
    across, along = (x - cx, y - cy) if shape.axis == "y" else (y - cy, x - cx)
    on = (np.abs(across) < r) & (np.abs(along) <= half)
    return np.where(on, rise + np.sqrt(np.abs(r * r - across**2)), 0.0)


@pytest.mark.parametrize("name", SHAPES)
@pytest.mark.parametrize("y", [-1.9, -1.2, -0.5, 0.0, 0.37, 0.9, 1.6])
def test_a_shapes_section_is_its_solid_cut_at_y(name, y):
    shape = SHAPES[name]
    x = np.linspace(-4.0, 4.0, 8001)
    sec = sm.Plate(shape.section(y))
    truth = height_at(shape, x, y)
    got = sec.height_at(x)
    # Equal except within a hair of a wall (where the plan-view outline's polygon for a
    # ring's circles has its own tolerance).
    bad = np.abs(got - truth) > 1e-9
    assert bad.sum() <= (8 if name == "ring" else 2)


@pytest.mark.parametrize("name", SHAPES)
@pytest.mark.parametrize("band", [(-0.3, 0.2), (0.5, 1.4), (-2.5, -1.1), (1.7, 3.0), (-3, 3)])
def test_a_band_meets_the_highest_of_its_sections(name, band):
    shape = SHAPES[name]
    x = np.linspace(-4.0, 4.0, 1601) + 1.23e-7  # off the walls' exact x: they are sheer
    ys = np.linspace(*band, 801)
    brute = np.max([sm.Plate(shape.section(y)).height_at(x) for y in ys], axis=0)
    exact = sm.Plate(shape.band(*band)).height_at(x)
    assert (exact >= brute - 1e-9).all()  # never below any section in the band
    # and no higher than the sections at the sampled y's, but for the few x within
    # their spacing of a corner they cut short (a sheer side there: 0.02 mm either way)
    from scipy.ndimage import maximum_filter1d

    assert (exact <= maximum_filter1d(brute, 9) + 1e-3).all()


def test_a_rod_is_solved_alike_by_every_method():
    plate = sm.Plate([(sm.Tube(0.6, 0.5), 0.0)])
    for u in (-2.0, -1.2, -0.4):
        exact = sm.solve(NOTCH, plate, u, method="exact", **KW)
        closed = sm.solve(NOTCH, plate, u, method="closed_form", **KW)
        assert closed.strain == pytest.approx(exact.strain, abs=1e-6)
    # Its sides are sheer: a notch corner beside it sees its equator, not a cap's slope.
    rod = sm.Tube(0.6)
    assert float(rod.height_at(0.59)) > 0.6 and rod.key_points()[1].tolist() == [
        0,
        0.6,
        1.2,
        0.6,
        0,
    ]


def test_a_rod_sinks_and_grows_as_a_solid_does():
    rod = sm.Tube(0.6, 0.4)
    low = rod.lowered(0.1)
    assert isinstance(low, sm.Tube) and (low.radius, low.rise) == pytest.approx((0.6, 0.3))
    low = rod.lowered(0.5)  # past its equator: a cap of its circle
    assert isinstance(low, sm.SphericalCap) and low.height == pytest.approx(0.5)
    t = 0.1
    grown = rod.dilated(t)
    solid = shapely.Polygon(np.c_[rod.profile(1e-5).x, rod.profile(1e-5).z]).buffer(t, 512)
    x = np.linspace(-0.6, 0.6, 121)  # where the polygonal buffer's sides are not sheer
    top = [solid.intersection(shapely.LineString([(v, -5), (v, 5)])).bounds[3] - t for v in x]
    np.testing.assert_allclose(grown.height_at(x), top, atol=2e-5)  # profile sampled to 1e-5


def test_shapes_that_overlap_are_refused_naming_them():
    with pytest.raises(sm.ParameterError, match="shapes 0 and 1 overlap"):
        sm.ShapePlate([sm.hex_head((0, 0), 4.0, 1.0), sm.Ring((2, 0), 4.0, 2.0, 0.5)])
    sm.ShapePlate([sm.block((0, 0), 2.0, 2.0, 1.0), sm.block((2, 0), 2.0, 2.0, 0.5)])  # touch


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: sm.Prism(((0, 0), (1, 0)), 1.0), "at least 3"),
        (lambda: sm.Prism(((0, 0), (2, 0), (1, 0.2), (1, 2)), 1.0), "convex"),
        (lambda: sm.hex_head((0, 0), -1.0, 1.0), "across_flats=-1 mm"),
        (lambda: sm.Ring((0, 0), 2.0, 3.0, 1.0), "Ring.inner=3 mm must be < outer=2 mm"),
        (lambda: sm.Cylinder((0, 0), 1.0, 5.0, "z"), "axis='z'"),
        (lambda: sm.Cylinder((0, 0), 1.0, 5.0, sink=1.5), "sink=1.5 mm"),
        (lambda: sm.ridges((0, 0), 3, 1.0, 1.5, 5.0, 0.2), "width=1.5 mm must be <= pitch"),
        (lambda: sm.ridges((0, 0), 0, 1.0, 0.5, 5.0, 0.2), "count=0"),
        (lambda: sm.Tube(1.0, 2.0), "Tube.rise=2 mm"),
        (lambda: sm.ShapePlate(["hex"]), "shape 0: 'hex' is not"),
    ],
)
def test_bad_shapes_are_refused(make, match):
    with pytest.raises(sm.ParameterError, match=match):
        make()


def occluded_notch(width: float, post: float, depth: float = 10.0, margin: float = 4.5):
    """A notch with a post in its middle down to the finger's face (an interior occlusion)."""
    a, b = (width - post) / 2, (width + post) / 2
    x = [-margin, 0, 0, a, a, b, b, width, width, width + margin]
    z = [0, 0, depth, depth, 0, 0, depth, depth, 0, 0]
    return sm.Profile(x, z, "occluded notch")


def peak(finger, plate, y=0.0, kw=KW):
    """The strongest strain the finger's section at y records passing over ``plate``."""
    xs = np.arange(-3.0, 3.0, 0.05)
    fp = sm.Footprint(((-0.5, 0.5, finger),))
    img = sm.predict_image(finger, plate, (xs[0] - 2.5, y), xs[1] - xs[0], xs.size, 1, [0.0],
                           footprint=fp, **kw)  # fmt: skip
    return float(img.max())


def test_a_ring_shows_its_inner_occlusion_in_a_matched_groove():
    # A groove as wide as the ring with a post that fits its hole: the ring's wall fills
    # both channels either side of the post and stretches the membrane into them; a flat
    # disc of the same size holds the finger up by the post and stretches nothing. A
    # plain groove does not tell them apart. (The finger's section is the same along its
    # 1 mm band, so the post is a rib: it fits while it is narrower than the hole's chord
    # at the band's ends, 1.73 mm.)
    ring = sm.ShapePlate([sm.Ring((0.0, 0.0), 5.0, 2.0, 0.5)])
    circle = [(2.5 * math.cos(a), 2.5 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 129)[:-1]]
    disc = sm.ShapePlate([sm.Prism(circle, 0.5)])
    occluded, plain = occluded_notch(5.2, 1.2), sm.notch_profile(5.2, margin=4.5)
    kw = dict(clamps=(-4.5, 9.7), gauge=5.2)
    r_occ, d_occ = peak(occluded, ring, kw=kw), peak(occluded, disc, kw=kw)
    r_plain, d_plain = peak(plain, ring, kw=kw), peak(plain, disc, kw=kw)
    assert r_occ > 0.05 and d_occ < 0.2 * r_occ  # the occlusion tells a ring from a disc
    assert d_plain > 0.5 * r_plain > 0.02  # the plain groove sees both
    # and a post too wide for the hole rests on the ring's lip: nothing either
    assert peak(occluded_notch(5.2, 1.8), ring, kw=kw) < 0.2 * r_occ


def test_a_groove_matched_to_a_bolt_head_sees_it_best():
    # Hex heads across their corners at 0 deg (flats parallel to x): the one that just
    # fits the 5 mm groove strains it most; a bigger one holds the finger up on its top.
    heads = {af: sm.ShapePlate([sm.hex_head((0.0, 0.0), af, 0.8)]) for af in (2.0, 3.0, 4.2, 5.0)}
    peaks = {af: peak(NOTCH, p) for af, p in heads.items()}
    assert peaks[4.2] > peaks[3.0] > peaks[2.0] > 0.01
    assert peaks[5.0] < 0.1 * peaks[4.2]  # 5.77 mm across its corners: wider than the groove
