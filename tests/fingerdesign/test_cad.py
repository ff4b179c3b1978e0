"""Real build123d fingers and their sections as solver profiles."""

import math

import numpy as np
import pytest

import fingerdesign as fd
import strainmodel as sm
from fingerdesign._section import analytic_section

CAP = sm.SphericalCap(1.5, 0.7)


def design(**kw):
    body = kw.pop("finger", fd.Body())
    return fd.Design(finger=body, **kw)


@pytest.fixture(scope="module")
def groove5():
    return fd.build(design(groove=fd.Groove(width=5.0, depth=2.0)))


def test_parts_are_real_solids(groove5):
    assert set(groove5.solids) == {"body", "clamp_left", "clamp_right"}
    for part in groove5.solids.values():
        assert part.is_valid and part.volume > 0
    f, g, m = groove5.design.finger, groove5.design.groove, groove5.design.membrane
    r = f.edge_radius
    section = f.width * f.height - 2 * r * r * (1 - math.pi / 4) - g.width * g.depth
    holes = 2 * math.pi * (f.mount_hole_diameter / 2) ** 2 * f.mount_hole_depth
    screws = 4 * math.pi * (m.clamp_screw_diameter / 2) ** 2 * m.clamp_screw_depth
    assert groove5.solids["body"].volume == pytest.approx(
        section * f.length - holes - screws, rel=1e-6
    )
    plate = m.clamp_plate_thickness * m.clamp_plate_height * f.length
    assert groove5.solids["clamp_left"].volume == pytest.approx(
        plate - 2 * math.pi * (m.clamp_screw_diameter / 2) ** 2 * m.clamp_plate_thickness, rel=1e-6
    )
    bb = groove5.solids["body"].bounding_box()
    assert (bb.min.Z, bb.max.Z) == pytest.approx((0.0, 10.0))
    assert (bb.min.X, bb.max.X) == pytest.approx((-7.0, 7.0))


@pytest.mark.parametrize(("b", "d"), [(5.0, 2.0), (1.6, 1.0), (3.0, 0.4)])
def test_rect_groove_section_is_the_notch_profile(b, d):
    f = fd.build(design(finger=fd.Body(edge_radius=0.0), groove=fd.Groove(width=b, depth=d)))
    p = fd.section(f, 0.0)
    want = sm.notch_profile(b, d, margin=(14.0 - b) / 2).shifted(-b / 2)
    np.testing.assert_allclose(p.x, want.x, atol=1e-12)
    np.testing.assert_allclose(p.z, want.z, atol=1e-12)


def test_rect_groove_corners_kept_with_rounded_edges(groove5):
    p = fd.section(groove5, 0.0, tolerance=1e-3)
    for x, z in [(-2.5, 0.0), (-2.5, 2.0), (2.5, 2.0), (2.5, 0.0), (-6.0, 0.0), (-7.0, 1.0)]:
        assert np.min(np.hypot(p.x - x, p.z - z)) < 1e-9


@pytest.mark.parametrize(
    "groove",
    [fd.Groove("v", 3.0, 1.5), fd.Groove("round", 3.0, 1.0), fd.Groove("round", 2.0, 1.6)],
)
@pytest.mark.parametrize("tol", [1e-3, 1e-4])
def test_v_and_round_grooves_match_their_analytic_profiles(groove, tol):
    d = design(finger=fd.Body(edge_radius=0.0), groove=groove)
    p = fd.section(fd.build(d), 0.0, tolerance=tol)
    exact = analytic_section(d, n=20001)
    # Every vertex lies on the true boundary, every chord within the tolerance of it
    # (measured as a distance: near steep walls a vertical gap would overstate it).
    ex, ez = exact.x, exact.z
    for px, pz in [(p.x, p.z), ((p.x[1:] + p.x[:-1]) / 2, (p.z[1:] + p.z[:-1]) / 2)]:
        dist = np.hypot(px[:, None] - ex[None, :], pz[:, None] - ez[None, :]).min(axis=1)
        seg = np.hypot(np.diff(ex), np.diff(ez)).max()  # the reference's own sampling
        assert dist.max() <= tol + seg
    # A chord of the concave-down groove ceiling lies below it, in the groove.
    x = np.linspace(-6.9, 6.9, 4001)
    assert np.all(p.lower(x) <= exact.lower(x) + 1e-9)


@pytest.mark.parametrize(("x1", "percent"), [(0.35, 0.349), (1.0, 6.367), (2.0, 4.117)])
def test_cad_groove_gives_the_si_strains(groove5, x1, percent):
    p = fd.section(groove5, 0.0)
    kw = fd.solver_kwargs(groove5, p)
    assert kw == {"clamps": (-7.0, 7.0), "gauge": 5.0}
    plate = sm.Plate([(sm.Semicircle(0.7), -2.5 + x1)])
    r = sm.solve(p, plate, **kw)
    closed = sm.solve(
        sm.notch_profile(5.0),
        sm.Plate([(sm.Semicircle(0.7), x1)]),
        clamps=(0.0, 5.0),
        gauge=5.0,
        method="closed_form",
    )
    assert r.strain == pytest.approx(closed.strain, abs=1e-5)
    assert 100 * closed.strain == pytest.approx(percent, abs=5e-4)


def insert_finger(recess):
    return fd.build(
        design(
            groove=fd.Groove(width=5.0, depth=2.0),
            insert=fd.Insert(groove_width=1.6, clearance=0.1, recess=recess),
            membrane=fd.Membrane(gauge_length=1.6),
        )
    )


def peaks(x, s, floor):
    i = np.flatnonzero((s[1:-1] > s[:-2]) & (s[1:-1] >= s[2:]) & (s[1:-1] > floor)) + 1
    return x[i]


def test_flush_insert_responds_like_a_16_groove():
    f = insert_finger(0.0)
    assert set(f.solids) == {"body", "insert", "clamp_left", "clamp_right"}
    p = fd.section(f, 0.0)
    x = np.linspace(-1.4, 1.4, 57)
    ins = sm.sweep(p, sm.Plate([(CAP, 0.0)]), -x, **fd.solver_kwargs(f, p))
    notch = sm.sweep(
        sm.notch_profile(1.6, depth=f.design.insert_groove_depth),
        sm.Plate([(CAP, 0.0)]),
        -x - 0.8,
        clamps=(0, 1.6),
        gauge=1.6,
    )
    np.testing.assert_allclose(ins.strain, notch.strain, atol=1e-6)


def test_recessed_insert_leaves_gaps_and_ghosts():
    x = np.linspace(-4.5, 4.5, 361)
    out = {}
    for recess in (0.0, 0.2):
        f = insert_finger(recess)
        p = fd.section(f, 0.0)
        kw = fd.solver_kwargs(f, p)
        sw = sm.sweep(p, sm.Plate([(CAP, 0.0)]), -x, **kw)
        out[recess] = (sw.strain, sm.solve(p, sm.Plate([(CAP, 0.0)]), 0.0, **kw))
    flush, recessed = out[0.0][0], out[0.2][0]
    assert np.all(np.abs(peaks(x, flush, 0.01 * flush.max())) < 0.8)
    ghosts = peaks(x, recessed, 0.01 * recessed.max())
    far = ghosts[np.abs(ghosts) > 1.2]
    assert far.size == 2 and np.allclose(np.abs(far), 2.0, atol=0.2)
    # With the dot in the insert's groove, the membrane is suspended over the recessed
    # insert's outer parts (the gaps), while a flush insert supports it there.
    assert (-2.5, -0.8) in out[0.2][1].free_spans and (0.8, 2.5) in out[0.2][1].free_spans
    assert not any(a < -2.4 and b > -1.0 for a, b in out[0.0][1].free_spans)
    assert any(a <= -2.4 and b >= -0.8 for a, b in out[0.0][1].supports)


def test_a_proud_insert_is_what_the_finger_rides_on():
    """An insert standing 0.2 mm proud of the finger's bottom (one hand-ground that does
    not fit flush): its face is the finger's lowest level, its outer edges are corners the
    membrane meets, so a dot beside them strains it: ghosts at the insert's edges, which a
    flush insert does not have."""
    x = np.linspace(-4.5, 4.5, 361)
    f = insert_finger(-0.2)
    assert f.solids["insert"].volume == pytest.approx(
        fd._cad.expected_section_area(f.design, "insert", 0.0) * f.design.finger.length
    )
    p = fd.section(f, 0.0)
    w = f.design.groove.width / 2 - f.design.insert.clearance  # 2.4 mm: the insert's half
    assert p.z.min() == pytest.approx(-0.2, abs=1e-9)
    assert np.all(p.lower(np.linspace(-w + 0.01, -0.81, 20)) == pytest.approx(-0.2, abs=1e-9))
    assert p.lower(w + 0.5) == pytest.approx(0.0, abs=1e-9)  # the body's flat, 0.2 higher
    kw = fd.solver_kwargs(f, p)
    proud = sm.sweep(p, sm.Plate([(CAP, 0.0)]), -x, **kw).strain
    ghosts = peaks(x, proud, 0.01 * proud.max())
    far = ghosts[np.abs(ghosts) > 1.2]
    assert far.size == 2 and np.all(np.abs(far) > w)
    # and the analytic section the search evaluates on is the one OCCT cuts
    exact = fd.analytic_section(f.design, n=4001)
    xs = np.linspace(*p.span, 6001)
    assert np.abs(p.lower(xs) - exact.lower(xs)).max() < 2e-3


def test_an_insert_ground_askew_or_measured_is_built_sectioned_and_predicted():
    """A tilted insert (2 deg: its +x side 0.17 mm higher than its -x side) ghosts more on
    its high side than on its low one; the same face given as a measured profile is the
    same finger; a crowned face (a profilometer's five points) builds, and its analytic
    section is the CAD one, as the tilted one's is."""
    base = design(
        groove=fd.Groove(width=5.0, depth=2.0),
        insert=fd.Insert(groove_width=1.6, clearance=0.1, recess=0.2),
        membrane=fd.Membrane(gauge_length=1.6),
    )
    t = math.tan(math.radians(2.0))
    tilted = base.with_(insert={"tilt": 2.0})
    measured = base.with_(insert={"profile": [[-2.4, -2.4 * t], [2.4, 2.4 * t]]})
    crowned = base.with_(
        insert={"recess": 0.0, "profile": [[-3, 0.0], [-1, 0.05], [0, 0.08], [1, 0.05], [3, 0.0]]}
    )
    x = np.linspace(-4.5, 4.5, 361)
    strain = {}
    for name, d in [("tilted", tilted), ("measured", measured), ("crowned", crowned)]:
        f = fd.build(d)
        p = fd.section(f, 0.0)  # (checked against the face's exact area by the section)
        exact = fd.analytic_section(d, n=4001)
        xs = np.linspace(*p.span, 6001)
        assert np.abs(p.lower(xs) - exact.lower(xs)).max() < 2e-3, name
        strain[name] = sm.sweep(p, sm.Plate([(CAP, 0.0)]), -x, **fd.solver_kwargs(f, p)).strain
    np.testing.assert_allclose(strain["measured"], strain["tilted"], atol=1e-9)
    s = strain["tilted"]
    far = peaks(x, s, 0.01 * s.max())
    far = far[np.abs(far) > 1.2]
    assert far.size == 2 and far[0] < -1.2 < 1.2 < far[1]
    low, high = (float(s[x == v][0]) for v in far)
    assert high > 1.5 * low  # the side recessed 0.28 mm ghosts more than the one at 0.12
    crown = strain["crowned"]
    assert not (peaks(x, crown, 0.01 * crown.max()).__abs__() > 1.2).any()


def test_a_crowned_insert_is_a_true_arc_built_sectioned_and_predicted():
    """A face ground round (radius 6 mm: its edges 0.49 mm above its centre) is built as
    an arc (a cylindrical face of the insert's solid, not facets); its CAD section is the
    analytic one, and the same arc as 401 measured points predicts the same strains; a
    proud crown's centre is what a shallow touch meets first."""
    import build123d as bd

    base = design(
        groove=fd.Groove(width=5.0, depth=2.0),
        insert=fd.Insert(groove_width=1.6, clearance=0.1, recess=-0.1, crown_radius=6.0),
        membrane=fd.Membrane(gauge_length=1.6),
    )
    f = fd.build(base)
    arcs = f.solids["insert"].faces().filter_by(bd.GeomType.CYLINDER)
    assert len(arcs) == 2  # the crown beside the insert's own groove, each side
    assert {round(a.radius, 9) for a in arcs} == {6.0}
    p = fd.section(f, 0.0)  # (its area checked against the arc's exact one)
    xs = np.linspace(*p.span, 6001)
    assert np.abs(p.lower(xs) - fd.analytic_section(base, n=4001).lower(xs)).max() < 2e-3
    assert p.z.min() == pytest.approx(base.insert.face(0.8), abs=1e-3)  # lowest by its groove
    xi = np.linspace(-2.4, 2.4, 401)
    points = base.with_(
        insert={"crown_radius": 0.0, "profile": [[a, 6 - math.sqrt(36 - a * a)] for a in xi]}
    )
    q = fd.analytic_section(points, n=4001)
    x = np.linspace(-4.0, 4.0, 161)
    plate = sm.Plate([(CAP, 0.0)])
    got = sm.sweep(p, plate, -x, **fd.solver_kwargs(f, p)).strain
    ref = sm.sweep(q, plate, -x, **fd.solver_kwargs(points, q)).strain
    assert got.max() > 0.01
    np.testing.assert_allclose(got, ref, atol=2e-4)


def test_bump_finger_flat_plate_and_a_dot_beside_it():
    f = fd.build(design(bumps=(fd.Bump(diameter=1.5, height=0.5),), membrane=fd.Membrane(strips=1)))
    p = fd.section(f, 0.0, tolerance=1e-4)
    assert p.z.min() == pytest.approx(-0.5, abs=1e-9)
    kw = fd.solver_kwargs(f, p)
    flat = sm.sweep(p, sm.Plate([]), np.linspace(-3, 3, 13), **kw)
    assert np.all(flat.strain == 0.0)
    beside = sm.sweep(p, sm.Plate([(CAP, 0.0)]), np.linspace(-4, 4, 161), **kw)
    assert beside.strain.max() > 1e-4
    centred = sm.solve(p, sm.Plate([(CAP, 0.0)]), 0.0, **kw)  # dot right under the bump
    assert centred.strain < beside.strain.max()


def test_oval_bumps_and_divots_combine():
    d = design(
        bumps=(
            fd.Bump(shape="oval", diameter_x=2.0, diameter_y=3.0, height=0.6, x=2.5),
            fd.Bump(kind="divot", diameter=2.0, height=0.5, x=-3.0),
        )
    )
    f = fd.build(d)
    p = fd.section(f, 0.4)
    assert p.z.min() < -0.5  # the oval bump's section at y = 0.4
    assert p.z.max() > 0.4  # the divot
    q = fd.section(f, 1.45)  # near the oval's end along y
    assert -0.3 < q.z.min() < 0.0


def test_sections_per_strip_and_their_kwargs(groove5):
    ps = fd.sections(groove5)
    assert len(ps) == 3
    for p in ps:
        assert p.span == (-7.0, 7.0)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"y": 10.0}, r"y=10 mm must lie on the finger, \|y\| < 10 mm"),
        ({"tolerance": 0.0}, r"tolerance=0 mm must be finite and > 0"),
        ({"y": "middle"}, r"y='middle' must be a number in mm"),
    ],
)
def test_bad_section_requests(groove5, kw, match):
    with pytest.raises(fd.DesignError, match=match):
        fd.section(groove5, **kw)


def test_a_partial_section_is_an_error_naming_the_plane(groove5):
    """Pretend OCCT lost a piece: the design promises more area than the solid has."""
    liar = fd.Finger(groove5.design.with_(groove=fd.Groove(width=4.0, depth=2.0)), groove5.solids)
    with pytest.raises(fd.SectionError, match=r"section of body at y=1 mm: OCCT returned 1 face"):
        fd.section(liar, 1.0)


def test_a_rectangular_grooves_cad_section_is_answered_in_closed_form(groove5):
    """The section of a rect groove is the SI's notch (to OCCT's rounding) with the
    finger's rounded edges and sides beyond it, where the membrane lies on the finger:
    auto answers it by the closed form, within both bounds of exact, the same per dot."""
    prof = fd.section(groove5, 0.0)
    kw = fd.solver_kwargs(groove5, prof)
    xs = np.linspace(-9.0, 9.0, 361)
    features = (sm.Semicircle(0.7), sm.SphericalCap(1.5, 0.7), sm.Triangle(1.0, 0.4))
    for feature in (*features, sm.Rectangle(1.0, 0.3), sm.Rectangle(6.0, 0.3)):
        plate = sm.Plate([(feature, 0.0)])
        auto = sm.sweep(prof, plate, xs, **kw)
        exact = sm.sweep(prof, plate, xs, method="exact", **kw)
        assert set(auto.method_counts) <= {"closed_form", "none"}, auto.method_counts
        assert auto.method_counts["closed_form"] > 100
        assert auto.error_bound.max() < 1e-11
        np.testing.assert_array_less(
            np.abs(auto.strain - exact.strain), auto.error_bound + exact.error_bound
        )
