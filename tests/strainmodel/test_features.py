import math

import numpy as np
import pytest

import strainmodel as sm


@pytest.mark.parametrize(
    "feature",
    [sm.Triangle(0.7, 0.7), sm.Semicircle(0.7), sm.SphericalCap(1.44, 0.48), sm.Rectangle(1, 0.5)],
)
def test_profiles_have_exact_height_and_base(feature):
    p = feature.profile(tolerance=1e-3)
    assert p.z.max() == feature.height
    assert p.x[0] == -feature.half_width and p.x[-1] == feature.half_width
    assert p.z[0] == 0.0 and p.z[-1] == 0.0
    assert p.x[np.argmax(p.z)] in (0.0, -feature.half_width)


@pytest.mark.parametrize("tol", [1e-2, 1e-4, 1e-6])
@pytest.mark.parametrize("feature", [sm.Semicircle(0.7), sm.SphericalCap(1.5, 0.6)])
def test_arc_sampling_meets_the_chord_tolerance(feature, tol):
    p = feature.profile(tolerance=tol)
    zc, r = feature.circle
    # Chord midpoints are the farthest points from the circle.
    mx = (p.x[1:] + p.x[:-1]) / 2
    mz = (p.z[1:] + p.z[:-1]) / 2
    dev = r - np.hypot(mx, mz - zc)
    assert dev.max() <= tol * (1 + 1e-9)
    assert dev.max() > tol / 4  # and not wastefully finer
    # Vertices lie on the circle.
    np.testing.assert_allclose(np.hypot(p.x, p.z - zc), r, atol=1e-12)


def test_spherical_cap_geometry():
    cap = sm.SphericalCap(1.5, 0.7)
    a = 0.75
    assert cap.sphere_radius == pytest.approx((a * a + 0.49) / 1.4)
    assert float(cap.height_at(0.0)) == pytest.approx(0.7)
    assert float(cap.height_at(0.75)) == 0.0
    half = sm.SphericalCap(1.4, 0.7)
    assert half.sphere_radius == pytest.approx(0.7)  # a hemisphere


def test_cap_sections_shrink_off_centre():
    cap = sm.SphericalCap(1.5, 0.7)
    assert cap.section(0.0) == cap
    s = cap.section(0.4)
    assert s.height < cap.height and s.base_diameter < cap.base_diameter
    # The section is a circle of the same centre and radius sqrt(R^2 - y^2).
    zc, r = cap.circle
    assert s.circle[0] == pytest.approx(zc)
    assert s.circle[1] == pytest.approx(math.sqrt(r * r - 0.4**2))
    assert cap.section(0.76) is None


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: sm.Semicircle(-1.0), r"Semicircle.radius=-1 mm must be finite and > 0"),
        (lambda: sm.Semicircle(math.nan), r"Semicircle.radius=nan mm"),
        (lambda: sm.Triangle(0.0, 1.0), r"Triangle.height=0 mm"),
        (lambda: sm.Triangle(1.0, -2.0), r"Triangle.half_width=-2 mm"),
        (lambda: sm.Rectangle(1.0, -1.0), r"Rectangle.height=-1 mm"),
        (lambda: sm.SphericalCap(0.0, 0.5), r"SphericalCap.base_diameter=0 mm"),
        (lambda: sm.SphericalCap(1.0, 0.6), r"SphericalCap.height=0.6 mm must be <= "),
        (lambda: sm.SphericalCap(1e300, 0.7), r"base_diameter=1e\+300 mm must be at most 10000"),
        (lambda: sm.Semicircle(2e4), r"Semicircle.radius=20000 mm must be at most 10000 mm"),
        (lambda: sm.notch_profile(0.0), r"width=0 mm"),
        (lambda: sm.notch_profile(2.0, depth=-1.0), r"depth=-1 mm"),
        (lambda: sm.notch_profile(2.0, margin=-1.0), r"margin=-1 mm"),
        (lambda: sm.Semicircle(0.5).profile(tolerance=0.0), r"tolerance=0 mm"),
        (
            lambda: sm.Plate([(sm.Semicircle(1.0), 0.0), (sm.Semicircle(1.0), 1.5)]),
            r"x=0 mm and x=1.5 mm overlap",
        ),
        (lambda: sm.Plate([("dot", 0.0)]), r"is not a feature"),
        (lambda: sm.Plate([(sm.Semicircle(1.0), math.inf)]), r"x_centre=inf mm"),
    ],
)
def test_bad_sizes_are_refused(make, match):
    with pytest.raises(sm.ParameterError, match=match):
        make()


def test_notch_profile_shape():
    p = sm.notch_profile(5.0, depth=2.0, margin=1.0)
    assert p.x.tolist() == [-1, 0, 0, 5, 5, 6]
    assert p.z.tolist() == [0, 0, 2, 2, 0, 0]
    assert sm.notch_profile(5.0, margin=0.0).x.tolist() == [0, 0, 5, 5]


def test_plate_profile_and_heights():
    plate = sm.Plate([(sm.Semicircle(0.5), 3.0), (sm.Triangle(1.0, 1.0), 0.0)])
    assert plate.centres.tolist() == [0.0, 3.0]  # sorted
    p = plate.profile(-5, 5, tolerance=1e-3)
    assert p.span == (-5.0, 5.0)
    x = np.linspace(-5, 5, 1001)
    assert np.abs(p.upper(x) - plate.height_at(x)).max() < 2e-2  # within sampling near walls
    assert float(plate.height_at(0.0)) == 1.0 and float(plate.height_at(3.0)) == 0.5
    # A range that cuts a feature includes it whole.
    q = plate.profile(0.5, 2.8, tolerance=1e-3)
    assert q.span == (-1.0, 3.5)


def test_touching_walls_merge_into_one_monotone_wall():
    """Regression: two touching rectangles made a wall that folded down to 0 and up."""
    plate = sm.Plate([(sm.Rectangle(1.5, 0.2), 0.75), (sm.Rectangle(1.0, 1.0), 2.0)])
    p = plate.profile(-1, 4)
    at = p.x == 1.5
    assert p.z[at].tolist() == [0.2, 1.0]
    assert p.upper(1.5) == 1.0


def test_a_cap_sunk_to_within_rounding_of_its_top_is_gone():
    # Its base rounds to nothing before its height does: no zero-width cap is made.
    cap = sm.SphericalCap(1.0, 0.3)
    assert cap.lowered(float(np.nextafter(0.3, 0.0))) is None
    low = sm.SphericalCap(1.5, 0.7).lowered(0.7 - 1e-9)
    assert low is not None and low.height == pytest.approx(1e-9, rel=1e-6)
