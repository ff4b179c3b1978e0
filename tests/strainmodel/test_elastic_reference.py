"""The elastic level against an independent elastica (tests/strainmodel/_elastica.py)."""

import numpy as np
import pytest

import strainmodel as sm
from tests.strainmodel._elastica import strain

NOTCH = sm.notch_profile(5.0)
ONE = sm.Plate([(sm.Semicircle(0.7), 0.0)])
ELASTIC = {"gauge": 5.0, "thickness": 0.3, "pretension": 0.03}
X1 = [0.35, 0.7, 1.0, 2.0]  # under the margin's edge, by the corner, by the wall, mid-notch


@pytest.fixture(scope="module")
def reference():
    """Each position's reference strain and its own error (twice the change from the
    grid of twice the spacing: it converges at about first order there, by the
    contacts' ends); 0.00125 mm is some 8800 nodes over the 11 mm membrane."""
    out = {}
    for x1 in X1:
        (_, coarse, ok1), (_, fine, ok2) = strain(x1, 0.00125)[-2:]
        assert ok1 and ok2, x1
        out[x1] = fine, 2 * abs(fine - coarse)
    return out


@pytest.mark.parametrize("how", ["sweep", "solve"])
def test_the_elastic_level_is_within_its_bound_of_an_independent_elastica(reference, how):
    """A membrane as a graph z(x) on a uniform grid, curvature by finite differences,
    the corridor written down analytically, minimised by its own projected Newton: the
    elastic level's answer is within its bound (plus the reference's own error, at
    most a fifth of it) where the finger rides on the dot by a corner (x1 = 0.35,
    0.7: the membrane held along the two circles' common tangent there) and where it
    leaves a margin pressed flat on the plate at a notch's corner (x1 = 1, the dot
    beside the wall, the membrane rising at a slope of 2 between them; x1 = 2).
    (Before this check, the clamp at that corner was read across it, tilted by the
    corner's sampled arc: 2e-5 strain off, 2.5 bounds; and the finger's arcs sampled at
    1e-6 tilted the common tangent: 1.4e-5, 1.6 bounds.)"""
    if how == "sweep":
        sw = sm.sweep(NOTCH, ONE, -np.array(X1), **ELASTIC)
        got, bound = sw.strain, sw.error_bound
        assert set(sw.levels) == {"elastic"}
    else:
        rs = [sm.solve(NOTCH, ONE, -x1, **ELASTIC) for x1 in X1]
        got = np.array([r.strain for r in rs])
        bound = np.array([r.error_bound for r in rs])
    ref = np.array([reference[x1][0] for x1 in X1])
    own = np.array([reference[x1][1] for x1 in X1])
    assert np.all(own <= 0.2 * bound)  # sharp enough to judge the bound
    assert np.all(np.abs(got - ref) <= bound + own), (got - ref, bound)
    assert np.all(bound <= 1e-4)
