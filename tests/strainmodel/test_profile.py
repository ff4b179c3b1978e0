import numpy as np
import pytest

import strainmodel as sm


def test_profile_keeps_points_read_only():
    p = sm.Profile([0, 1, 2], [0, 1, 0])
    assert p.x.tolist() == [0, 1, 2]
    with pytest.raises(ValueError):
        p.x[0] = 5.0


@pytest.mark.parametrize(
    ("x", "z", "match"),
    [
        ([0, np.nan, 2], [0, 0, 0], r"point 1 .*x=nan.* mm.*finite"),
        ([0, 1, 2], [0, np.inf, 0], r"point 1 .*finite"),
        ([0, 2, 1], [0, 0, 0], r"x decreases from x\[1\]=2 mm to x\[2\]=1 mm"),
        ([], [], r"0 point\(s\) given"),
        ([1.0], [0.0], r"1 point\(s\) given"),
        ([0, 1], [0, 1, 2], r"x has 2 points but z has 3"),
        ([1, 1], [0, 1], r"positive width"),
        ([0, 1, 1, 1, 2], [0, 0, 2, 1, 1], r"wall at x=1 mm turns back"),
        ([0, 1, 1, 1, 1, 2], [0, 1, 0, 0, 2, 2], r"wall at x=1 mm turns back"),
    ],
)
def test_bad_profiles_are_refused_with_the_reason(x, z, match):
    with pytest.raises(sm.ParameterError, match=match):
        sm.Profile(x, z, "finger")


def test_walls_give_upper_and_lower_values():
    # A notch wall at x = 0 from z = 0 to z = 2.
    p = sm.Profile([-1, 0, 0, 1], [0, 0, 2, 2])
    assert p.upper(0.0) == 2.0
    assert p.lower(0.0) == 0.0
    assert p.upper(-0.5) == p.lower(-0.5) == 0.0
    assert p.upper(0.5) == p.lower(0.5) == 2.0


def test_wall_at_the_first_point_and_outside_the_span():
    p = sm.Profile([0, 0, 1], [0, 1, 1])
    assert p.lower(0.0) == 0.0 and p.upper(0.0) == 1.0
    assert p.upper(-3.0) == 0.0 and p.upper(4.0) == 1.0


def test_interpolation_between_vertices():
    p = sm.Profile([0, 2], [0, 1])
    np.testing.assert_allclose(p.upper([0.5, 1.0, 1.5]), [0.25, 0.5, 0.75])


def test_shift_and_mirror():
    p = sm.Profile([0, 1, 3], [0, 1, 0])
    q = p.shifted(2.0, 1.0)
    assert q.x.tolist() == [2, 3, 5] and q.z.tolist() == [1, 2, 1]
    m = p.mirrored()
    assert m.x.tolist() == [-3, -1, 0] and m.z.tolist() == [0, 1, 0]
