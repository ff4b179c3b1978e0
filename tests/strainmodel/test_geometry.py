"""The geometry kernels against each other: the batched hulls against the funnel."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import strainmodel as sm
from strainmodel import _geometry as geo


def polyline(draw, n, lo, hi, step):
    """x increasing over [0, 10] (maybe a vertical wall), x and z on grids (so flats,
    collinear runs, touching and points level with vertices are common; no x a hair
    from another, which only a point off the sides could make matter)."""
    x = np.sort(draw(st.lists(st.integers(0, 400), min_size=n, max_size=n, unique=True))) / 40
    if draw(st.booleans()):  # a wall: two vertices at one x
        i = draw(st.integers(0, n - 1))
        x = np.insert(x, i, x[i])
    z = np.array(draw(st.lists(st.integers(lo, hi), min_size=x.size, max_size=x.size))) * step
    return np.r_[-1.0, x, 11.0], np.r_[0.0, z, 0.0]


@st.composite
def corridors(draw):
    """A floor, a ceiling placed over it at some (u, h), and two points between them."""
    fx, fz = polyline(draw, draw(st.integers(1, 25)), 0, 8, 0.125)
    cx, cz = polyline(draw, draw(st.integers(1, 12)), -8, 4, 0.125)
    k = draw(st.integers(1, 6))
    u = np.array(draw(st.lists(st.integers(-20, 20), min_size=k, max_size=k))) / 40
    gap = np.array(draw(st.lists(st.sampled_from([0.0, 0.0, 0.01, 0.3]), min_size=k, max_size=k)))
    # The lift that puts the ceiling on the floor (plus a gap): both are straight between
    # their vertices, so the ceiling clears the floor if it does at every vertex.
    h = np.array([clearance(fx, fz, cx + du, cz) for du in u]) + gap
    ia = np.array(draw(st.lists(st.integers(0, 160), min_size=k, max_size=k)))
    xa = ia / 40
    xb = (ia + np.array(draw(st.lists(st.integers(20, 240), min_size=k, max_size=k)))) / 40
    t = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=2 * k, max_size=2 * k)))

    def between(x, ti, du, dh):  # a point ti of the way from the floor to the ceiling
        f = upper(fx, fz, x)[0]
        return f + ti * (lower(cx + du, cz, x)[0] + dh - f)

    za = np.array([between(xa[i], t[i], u[i], h[i]) for i in range(k)])
    zb = np.array([between(xb[i], t[k + i], u[i], h[i]) for i in range(k)])
    return fx, fz, cx, cz, u, h, xa, za, xb, zb


def clearance(fx, fz, gx, gz) -> float:
    """How far the ceiling (gx, gz) must rise to clear the floor (fx, fz) everywhere."""
    q = np.r_[fx, gx]
    return float((upper(fx, fz, q) - lower(gx, gz, q)).max())


def at(x, z, q, pick):
    """A polyline's values at q; on a wall, ``pick`` (max: a floor, min: a ceiling).

    A wall within rounding of q counts as at q: a ceiling shifted by u puts its walls
    a rounding away from the grid's points, and the hulls take a vertex within a hair
    of an end's x as the end's own point (an end at a wall is at its top, as the
    solver's clamps and pins are), so a point must not be drawn at its foot."""
    q = np.atleast_1d(np.asarray(q, dtype=float))
    v = np.interp(q, x, z)
    near = [np.abs(x - xq) <= 1e-12 * (1.0 + abs(xq)) for xq in q]
    return np.array([pick(np.r_[vq, z[m]]) for vq, m in zip(v, near, strict=True)])


def upper(x, z, q):
    return at(x, z, q, np.max)


def lower(x, z, q):
    return at(x, z, q, np.min)


@given(corridors())
def test_two_sided_hulls_equal_the_funnel(c):
    fx, fz, cx, cz, u, h, xa, za, xb, zb = c
    length, turning = geo.two_sided_batch(fx, fz, cx, cz, u, h, xa, za, xb, zb, 1e-12)
    for i in range(u.size):
        gx = cx + u[i]
        xs = np.unique(np.r_[fx, gx])
        xs = xs[(xs > xa[i]) & (xs < xb[i])]
        ceil = lower(gx, cz, xs) + h[i]
        floor = np.minimum(upper(fx, fz, xs), ceil)
        px, pz = geo.shortest_path(xs, floor, ceil, (xa[i], za[i]), (xb[i], zb[i]))
        assert abs(length[i] - geo.path_length(px, pz)) <= 1e-9
        # The turning is a bound (for the error bound of sampled curves), never less
        # (than the funnel's, without the rounding's specks of segments).
        keep = np.r_[True, np.hypot(np.diff(px), np.diff(pz)) > 1e-12]
        assert turning[i] >= geo.turning_angle(px[keep], pz[keep]) - 1e-9


@pytest.mark.parametrize("u", [-0.15, -0.15 + 1e-15, -0.15 - 1e-15])
def test_an_end_a_rounding_from_a_ceiling_wall_is_at_the_corridor(u):
    """A ceiling flat on the floor up to a wall that a shift puts a rounding from the
    end's x (found by a random draw: the end was drawn at the wall's foot, which the
    hulls take as a point of their own, and the funnel did not): the end at the
    corridor there (under the wall) gives the funnel's path, on either side of it."""
    fx = np.r_[-1.0, np.arange(24) * 0.025, 11.0]
    fz = np.zeros_like(fx)
    cx = np.array([-1, 0, 0.025, 0.05, 4.975, 4.975, 5, 5.025, 5.05, 5.1, 11.0])
    cz = np.where(np.arange(cx.size) == 5, 0.125, 0.0)
    xb = 4.825
    zb = lower(cx + u, cz, xb)[0]
    assert zb == 0.0
    length, _ = geo.two_sided_batch(fx, fz, cx, cz, [u], [0.0], [0.0], [0.0], [xb], [zb], 1e-12)
    xs = np.unique(np.r_[fx, cx + u])
    xs = xs[(xs > 0) & (xs < xb)]
    ceil = lower(cx + u, cz, xs)
    px, pz = geo.shortest_path(xs, np.minimum(upper(fx, fz, xs), ceil), ceil, (0, 0), (xb, zb))
    assert abs(length[0] - geo.path_length(px, pz)) <= 1e-9


def test_a_membrane_pressed_into_a_valley_by_the_ceiling():
    """Floor: two peaks with a valley; ceiling: a tooth dipping into the valley. The
    path goes over the peak, under the tooth, over the other peak."""
    fx, fz = np.array([0.0, 2.0, 4.0, 6.0, 8.0]), np.array([0.0, 2.0, 0.0, 2.0, 0.0])
    cx, cz = np.array([0.0, 3.5, 4.0, 4.5, 8.0]), np.array([3.0, 3.0, 0.5, 3.0, 3.0])
    length, _ = geo.two_sided_batch(fx, fz, cx, cz, [0.0], [0.0], [0.0], [0.0], [8.0], [0.0], 1e-12)
    path = np.array([(0, 0), (2, 2), (4, 0.5), (6, 2), (8, 0)], dtype=float)
    assert abs(length[0] - np.hypot(*np.diff(path, axis=0).T).sum()) < 1e-12


@given(st.lists(corridors(), min_size=1, max_size=4))
def test_problems_with_floors_of_their_own_equal_each_solved_alone(cs):
    """Several floors in one Chains, each problem wrapping its own: the same lengths
    as each batch on its own floor (the windows never leave a problem's segment)."""
    chains = geo.Chains([c[0] for c in cs], [c[1] for c in cs])
    seg = np.concatenate([np.full(c[4].size, i) for i, c in enumerate(cs)])
    cat = [np.concatenate([c[j] for c in cs]) for j in range(4, 10)]
    # The ceiling is shared: give every problem the first corridor's.
    cx, cz = cs[0][2], cs[0][3]
    alone = []
    for c in cs:
        u, h = c[4], c[5] + np.array([clearance(c[0], c[1], cx + du, cz) for du in c[4]])
        alone.append((u, h))
    u = np.concatenate([a[0] for a in alone])
    h = np.concatenate([a[1] for a in alone])
    length, _ = geo.two_sided_batch(
        chains, None, cx, cz, u, h, cat[2], cat[3], cat[4], cat[5], 1e-12, seg=seg
    )
    at_once = []
    for c, (ui, hi) in zip(cs, alone, strict=True):
        n, _ = geo.two_sided_batch(c[0], c[1], cx, cz, ui, hi, c[6], c[7], c[8], c[9], 1e-12)
        at_once.append(n)
    np.testing.assert_allclose(length, np.concatenate(at_once), atol=1e-12)
    hull = geo.one_sided_batch(chains, None, cat[2], cat[3], cat[4], cat[5], seg=seg)
    for i, c in enumerate(cs):
        one = geo.one_sided_batch(c[0], c[1], c[6], c[7], c[8], c[9])
        np.testing.assert_allclose(hull.length[seg == i], one.length, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=300),
    st.lists(st.tuples(st.integers(0, 300), st.integers(0, 300)), min_size=1, max_size=40),
)
def test_range_maxima_are_the_windows_maxima(values, windows):
    from strainmodel._geometry import RangeMax

    v = np.array(values)
    lo = np.array([min(a, b) for a, b in windows])
    hi = np.array([max(a, b) for a, b in windows])
    lo, hi = np.minimum(lo, v.size), np.minimum(hi, v.size)
    got = RangeMax(v).query(lo, hi)
    want = [v[a:b].max() if b > a else -np.inf for a, b in zip(lo, hi, strict=True)]
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("u", [4.6, 4.75, 4.9, 5.0, -0.6, -0.2])
def test_a_cap_past_the_fingers_end_lifts_only_by_what_is_under_it(u):
    # The finger spans -4.5..9.5: with the cap's top past its end, the lift is the cap's
    # height at the end, as the cap's sampled profile says (it once was the top's).
    from strainmodel._geometry import lift, plate_lift

    finger = sm.notch_profile(5.0, margin=4.5)
    cap = sm.SphericalCap(1.5, 0.7)
    exact = plate_lift(finger, sm.Plate([(cap, 0.0)]), np.array([u]))
    sampled = lift(finger, sm.Plate([(cap, 0.0)]).profile(-20, 30, 1e-7), np.array([u]))
    assert exact[0] == pytest.approx(sampled[0], abs=1e-6)
    if u > 4.5:
        assert exact[0] < 0.7 - 1e-3


@pytest.mark.parametrize("seed", range(4))
def test_cap_lifts_are_each_caps_own_plate_lift(seed):
    """The batched lift of many caps (dot_lifts' path) equals plate_lift of each cap
    alone, to the last bit, on notch fingers as given and eroded by a membrane (arcs of
    many vertices), caps as cut and grown; -inf exactly where a cap is out of reach."""
    from strainmodel._geometry import cap_lifts, plate_lift
    from strainmodel._offset import erode_ceiling

    rng = np.random.default_rng(seed)
    for trial in range(10):
        b = rng.uniform(1.0, 5.0)
        f = sm.notch_profile(b, rng.uniform(0.3, 2.0), margin=rng.uniform(1, 5)).shifted(-b / 2)
        if trial % 2:
            f = erode_ceiling(f, 0.15, 1e-6).shifted(dz=-0.15)
        caps, xs = [], []
        for _ in range(rng.integers(1, 12)):
            d = rng.uniform(0.5, 2.0)
            c = sm.SphericalCap(d, rng.uniform(0.05, d / 2))
            caps.append(c.dilated(0.15) if trial % 3 == 0 else c)
            xs.append(rng.uniform(-8, 8))
        u = rng.uniform(-10, 10, 50)
        got = cap_lifts(f, caps, xs, u)
        fx0, fx1 = f.span
        for k, (c, x) in enumerate(zip(caps, xs, strict=True)):
            sel = (x + c.half_width > fx0 + u) & (x - c.half_width < fx1 + u)
            want = np.full(u.size, -np.inf)
            if sel.any():
                want[sel] = plate_lift(f, sm.Plate([(c, float(x))]), u[sel])
            assert np.array_equal(got[k], want)


@pytest.mark.parametrize("seed", range(3))
def test_sunk_cap_windows_at_once_are_the_windows_one_by_one(seed):
    """A braille plate sunk and sampled for many positions at once (the sweep's path
    where features sink unalike) holds exactly the vertices, segments and runs that
    sinking and sampling each window alone gives: caps touching, sunk whole, sunk not
    at all, raised (a negative sink is none), at coarse and fine tolerances."""
    from strainmodel.solver._scene import _Scene

    rng = np.random.default_rng(seed)
    for _ in range(60):
        items, x = [], 0.0
        for _ in range(rng.integers(1, 8)):
            d = rng.uniform(0.6, 2.0)
            x += d / 2 + (0.0 if rng.random() < 0.2 else rng.uniform(0, 1.5))
            items.append((sm.SphericalCap(d, rng.uniform(0.05, d / 2)), x))
            x += d / 2
        plate = sm.Plate(items)
        tol = 10 ** rng.uniform(-8, -3)
        scene = _Scene.build(sm.notch_profile(2.0, margin=3.0), plate, None, None, None,
                             "exact", tol, None)  # fmt: skip
        n = int(rng.integers(1, 20))
        sinks = np.where(
            rng.random((len(plate), n)) < 0.5, 0.0, rng.uniform(-0.1, 0.9, (len(plate), n))
        )
        lo = rng.uniform(-2, x, n)
        hi = lo + rng.uniform(0.1, 8, n)
        parts = [scene.sunk_window(sinks[:, i], lo[i], hi[i]) for i in range(n)]
        alone = geo.Chains([p[0] for p in parts], [p[1] for p in parts])
        at_once = scene.sunk_chains(sinks, lo, hi)
        for name in ("x", "z", "lo", "hi", "bounds", "cum"):
            assert np.array_equal(getattr(at_once, name), getattr(alone, name)), name


def _chain_oracle(xs, zs):
    """Chains' fields computed segment by segment, plainly: duplicates out, runs split
    at left turns of more than 1e-10 rad (and at every segment's ends)."""
    px, pz, lo, bounds = [], [], [], []
    for x, z in zip(xs, zs, strict=True):
        pts = [(a, b) for i, (a, b) in enumerate(zip(x, z, strict=True))
               if i == 0 or (a, b) != (x[i - 1], z[i - 1])]  # fmt: skip
        base = sum(len(p) for p in px)
        lo.append(base)
        bounds += [base, base + len(pts) - 1]
        for i in range(1, len(pts) - 1):
            (ax, az), (bx, bz), (cx, cz) = pts[i - 1], pts[i], pts[i + 1]
            e1, e2 = (bx - ax, bz - az), (cx - bx, cz - bz)
            if e1[0] * e2[1] - e1[1] * e2[0] > 1e-10 * np.hypot(*e1) * np.hypot(*e2):
                bounds.append(base + i)
        px.append([p[0] for p in pts])
        pz.append([p[1] for p in pts])
    return np.concatenate(px), np.concatenate(pz), np.array(lo), np.unique(bounds)


def test_chains_hold_each_segments_vertices_and_runs():
    """Chains, built from a list of segments or from them joined, against a plain
    segment-by-segment computation (walls, repeated points, one-point segments)."""
    rng = np.random.default_rng(0)
    for _ in range(200):
        xs, zs = [], []
        for _ in range(rng.integers(1, 6)):
            k = int(rng.integers(1, 12))
            xs.append(np.sort(rng.integers(0, 6, k)).astype(float))  # walls, repeats
            zs.append(rng.integers(0, 3, k).astype(float))
        x, z, lo, bounds = _chain_oracle(xs, zs)
        starts = np.cumsum([0] + [x.size for x in xs[:-1]])
        for ch in (
            geo.Chains(xs, zs),
            geo.Chains.joined(np.concatenate(xs), np.concatenate(zs), starts),
        ):
            assert np.array_equal(ch.x, x) and np.array_equal(ch.z, z)
            assert np.array_equal(ch.lo, lo) and np.array_equal(ch.hi, np.r_[lo[1:], x.size])
            assert np.array_equal(ch.bounds, bounds)
            step = np.hypot(np.diff(x), np.diff(z))
            np.testing.assert_allclose(ch.cum, np.r_[0.0, np.cumsum(step)], rtol=1e-15)
