"""3-D surfaces: height maps against the analytic plate they sample, the envelope kernel."""

import numpy as np
import pytest

import strainmodel as sm
from strainmodel._envelope import segment_envelope

FINGER = sm.notch_profile(5.0, margin=4.5)
KW = dict(clamps=(-4.5, 9.5), gauge=5.0)


def sampled(plate: sm.BraillePlate, pitch: float, box=(-3.0, 20.0, -8.0, 3.0)) -> sm.HeightMap:
    """``plate``'s caps sampled on a grid of ``pitch`` (their exact heights at the nodes)."""
    x0, x1, y0, y1 = box
    xs, ys = np.arange(x0, x1, pitch), np.arange(y0, y1, pitch)
    X, Y = np.meshgrid(xs, ys)
    Z = np.zeros_like(X)
    for (xd, yd), c in zip(plate.dots, plate.caps, strict=True):
        R = c.sphere_radius
        d2 = (X - xd) ** 2 + (Y - yd) ** 2
        Z = np.maximum(
            Z, np.where(d2 < R * R, c.height - R + np.sqrt(np.maximum(R * R - d2, 0)), 0)
        )
    return sm.HeightMap(np.maximum(Z, 0.0), pitch, origin=(xs[0], ys[0]))


@pytest.mark.parametrize("seed", range(40))
def test_the_envelope_is_the_highest_segment_everywhere(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 14))
    xa = rng.uniform(0, 10, n)
    xb = xa + rng.uniform(0.01, 6, n)
    za, zb = rng.uniform(0, 3, n), rng.uniform(0, 3, n)
    if seed % 2:  # some ends given right to left
        xa, xb, za, zb = xb, xa, zb, za
    x, z = segment_envelope(xa, za, xb, zb)
    assert (np.diff(x) >= 0).all()
    lo, hi = np.minimum(xa, xb), np.maximum(xa, xb)
    q = rng.uniform(lo.min(), hi.max(), 400)
    t = (q[:, None] - xa) / (xb - xa)
    truth = np.where((q[:, None] >= lo) & (q[:, None] <= hi), za + t * (zb - za), -np.inf).max(1)
    got = sm.Profile(x, np.where(np.isfinite(z), z, -100.0)).upper(q)
    covered = np.isfinite(truth)
    np.testing.assert_allclose(got[covered], truth[covered], atol=1e-12)
    assert (got[~covered] == -100.0).all()  # uncovered: no surface (-inf)


def test_the_envelope_of_a_terrain_with_a_wall():
    # A block on a floor: left floor, block top, right floor; the walls are jumps.
    x, z = segment_envelope([0, 1, 2], [0, 1, 0], [1, 2, 3], [0, 1, 0])
    assert x.tolist() == [0, 1, 1, 2, 2, 3] and z.tolist() == [0, 0, 1, 1, 0, 0]


def test_a_height_map_finds_its_features_and_their_sections():
    z = np.zeros((40, 60))
    z[10:20, 10:20] = 0.5  # a block
    z[10:20, 30:35] = 0.2  # another
    z[30, 50] = 1e-7  # noise under the threshold
    hm = sm.HeightMap(z + 1.0, 0.1, origin=(0.0, 0.0), threshold=1e-6)
    assert hm.features == 2 and hm.base_level == 1.0
    sec, ids = hm.section_features(1.5, -1.0, 7.0)
    assert len(ids) == 2 and sorted(ids) == [0, 1] and sec.span == (-1.0, 7.0)
    assert float(sec.upper(1.5)) == pytest.approx(0.5) and float(sec.upper(3.2)) == pytest.approx(
        0.2
    )
    off, none = hm.section_features(10.0, -1.0, 7.0)  # off the grid: the base
    assert none == [] and float(off.z.max()) == 0.0


@pytest.mark.parametrize("placement", [sm.Riding(), sm.FixedHeight(0.2)], ids=["riding", "fixed"])
def test_a_sampled_plate_images_as_the_plate_within_its_pitch(placement):
    plate = sm.BraillePlate("abc")
    args = (FINGER, None, (-3.0, -6.0), 0.25, 60, 30, [0.0])
    exact = sm.predict_image(*args[:1], plate, *args[2:], placement=placement, **KW)
    errors = []
    for pitch in (0.04, 0.02):
        img = sm.predict_image(
            *args[:1], sampled(plate, pitch), *args[2:], placement=placement, **KW
        )
        errors.append(float(np.abs(img - exact).max()))
    # About 0.1 strain per mm of pitch here (the caps' edges are steep), halving with it.
    assert errors[1] <= 0.15 * 0.02 and errors[1] < 0.75 * errors[0]
    assert exact.max() > 0.04


def test_a_height_map_lifts_a_rigid_finger_as_the_plate_does():
    plate = sm.BraillePlate("abc")
    hm = sampled(plate, 0.01)
    fp = sm.Footprint(((-3.0, 3.0, FINGER),))  # longer than the dots' column: one body
    xs = -3 + 0.25 * np.arange(60)
    for y in (0.0, -1.0, -2.5, -4.0):
        _, a = plate.feature_lifts(fp, y, xs)
        _, b = hm.feature_lifts(fp, y, xs)
        ra = np.maximum(a.max(axis=0, initial=-np.inf), 0.0)
        rb = np.maximum(b.max(axis=0, initial=-np.inf), 0.0)
        np.testing.assert_allclose(rb, ra, atol=0.01)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: sm.HeightMap([1.0, 2.0], 0.1), "2-D"),
        (lambda: sm.HeightMap([[0.0, np.nan], [0.0, 0.0]], 0.1), r"z\[0, 1\]=nan mm"),
        (lambda: sm.HeightMap(np.zeros((3, 3)), -0.1), r"pitch \(x\)=-0.1 mm"),
        (lambda: sm.HeightMap(np.zeros((3, 3)), (0.1, 0.0)), r"pitch \(y\)=0 mm"),
        (lambda: sm.HeightMap(np.zeros((3, 3)), 0.1, origin=(0.0,)), "origin"),
        (lambda: sm.HeightMap(np.zeros((3, 3)), 0.1, threshold=-1.0), "threshold=-1 mm"),
        (
            lambda: sm.predict_image(FINGER, "abc", (0, 0), 0.5, 2, 1, [0.0], **KW),
            "plate='abc' must be",
        ),
    ],
)
def test_bad_height_maps_are_refused(make, match):
    with pytest.raises(sm.ParameterError, match=match):
        make()


@pytest.mark.parametrize("placement", [sm.Riding(), sm.FixedHeight(0.3)], ids=["riding", "fixed"])
def test_a_thick_membrane_over_a_sampled_plate_sees_the_plate(placement):
    # Sections grown in 2-D and features sunk before they are grown, alike for the caps
    # and for the grid's profiles.
    plate = sm.BraillePlate("abc")
    args = ((-3.0, -6.0), 0.25, 60, 30, [0.0])
    kw = dict(placement=placement, thickness=0.3, **KW)
    exact = sm.predict_image(FINGER, plate, *args, **kw)
    img = sm.predict_image(FINGER, sampled(plate, 0.01), *args, **kw)
    assert np.abs(img - exact).max() < 1e-4 and exact.max() > 0.05


def test_features_sink_before_a_thick_membrane_grows_them():
    # Two dots 0.1 mm apart: grown by a 0.3 mm membrane they merge into one run, yet
    # each sinks on its own, as the same plate given as a profile does.
    cap = sm.SphericalCap(1.5, 0.7)
    plate = sm.Plate([(cap, 0.0), (cap, 1.6)])
    xs = np.linspace(-6.0, 4.0, 81)
    kw = dict(placement=sm.FixedHeight(0.2), thickness=0.3, **KW)
    a = sm.sweep(FINGER, plate, xs, **kw)
    b = sm.sweep(FINGER, plate.profile(-20.0, 20.0, 1e-7), xs, **kw)
    np.testing.assert_allclose(a.strain, b.strain, atol=1e-5)
    assert a.strain.max() > 0.02
    # and flat-topped shapes (grown as profiles: their corners round off) sink so too
    block = sm.ShapePlate([sm.block((1.0, 0.0), 1.2, 3.0, 0.6)])
    img = sm.predict_image(FINGER, block, (xs[0], 0.0), xs[1] - xs[0], xs.size, 1, [0.0], **kw)
    one = sm.sweep(FINGER, sm.Plate([(sm.Rectangle(1.2, 0.6), 1.0)]), xs, **kw)
    # (the image lifts the finger as it is over the block grown by t, the sweep the
    # finger eroded by t/2 over it grown by t/2: each samples the grown corners, within
    # the tolerance, 1e-6)
    np.testing.assert_allclose(img[0, 0], one.strain, atol=1e-6)


@pytest.mark.parametrize("tolerance", [1.6e-6, 1.5915494309189535e-06, 1e-5])
def test_a_finely_sampled_cap_grows_as_its_circle_does(tolerance):
    # GEOS's buffer once cut a chord 0.67 mm deep here for some segment counts (the
    # second tolerance is the solver's own at its defaults).
    from strainmodel._offset import dilate_floor

    cap = sm.SphericalCap(1.5, 0.7)
    fine = sm.Plate([(cap, 0.0)]).profile(-20.0, 20.0, 1e-7)
    grown = dilate_floor(fine, 0.15, tolerance)
    q = np.linspace(-3.0, 3.0, 60001)
    truth = np.maximum(sm.Plate([(cap.dilated(0.15), 0.0)]).height_at(q), 0.0) + 0.15
    assert np.abs(grown.upper(q) - truth).max() <= 1.5 * tolerance
    dx = np.diff(grown.x)
    assert (dx > 1e-9).all() or (dx[dx <= 1e-9] == 0).all()  # walls, no slits


@pytest.mark.parametrize("placement", [sm.Riding(), sm.FixedHeight(0.2)], ids=["riding", "fixed"])
def test_a_thick_membrane_sees_a_plate_and_its_sampled_profile_alike(placement):
    cap = sm.SphericalCap(1.5, 0.7)
    plate = sm.Plate([(cap, 0.0), (cap, 1.6)])
    xs = np.linspace(-6.0, 4.0, 41)
    kw = dict(placement=placement, thickness=0.3, **KW)
    a = sm.sweep(FINGER, plate, xs, **kw)
    b = sm.sweep(FINGER, plate.profile(-20.0, 20.0, 1e-7), xs, **kw)
    np.testing.assert_allclose(b.strain, a.strain, atol=1e-5)
    one = [sm.solve(FINGER, plate.profile(-20.0, 20.0, 1e-7), u, **kw).strain for u in xs[::5]]
    np.testing.assert_allclose(one, b.strain[::5], atol=1e-9)
    assert a.strain.max() > 0.05
