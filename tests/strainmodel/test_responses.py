"""Predicted responses and braille images reproduce the SI's shapes."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import find_peaks

import strainmodel as sm
from strainmodel._responses import _prominent_peaks

CAP = sm.SphericalCap(1.5, 0.7)


def test_two_peaks_at_r_from_each_edge_give_the_feature_size():
    x = np.linspace(0.0, 5.0, 1001)
    sw = sm.position_response(sm.notch_profile(5.0), sm.Semicircle(0.7), x, clamps=(0, 5), gauge=5)
    g = sm.ghost_analysis(x, sw.strain, groove_width=5.0)
    np.testing.assert_allclose(g.positions, [0.7, 4.3], atol=1e-9)
    assert g.ghosts == 1 and g.spacing == pytest.approx(3.6)
    assert g.feature_width == pytest.approx(1.4) and "about 1.4 mm wide" in g.note


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.integers(0, 6), min_size=0, max_size=40),
    st.floats(0.0, 7.0),
    st.booleans(),
)
def test_the_peaks_are_scipys(values, prominence, smooth):
    """The peak search finds what scipy.signal.find_peaks does: plateaus (small integers
    repeat) and prominences included, on steps and on smooth curves alike."""
    s = np.array(values, dtype=float)
    if smooth:
        s = np.sin(s * 1.3) + 0.01 * s
        prominence /= 7.0
    want, _ = find_peaks(s, prominence=prominence, plateau_size=1)
    np.testing.assert_array_equal(_prominent_peaks(s, prominence), want)


def test_one_peak_when_the_feature_matches_the_groove():
    x = np.linspace(0.0, 1.4, 701)
    sw = sm.position_response(
        sm.notch_profile(1.4), sm.Triangle(0.7, 0.7), x, clamps=(0, 1.4), gauge=1.4
    )
    g = sm.ghost_analysis(x, sw.strain, groove_width=1.4)
    assert g.ghosts == 0 and g.positions == pytest.approx([0.7], abs=2e-3)
    assert "matches the groove" in g.note


def test_nothing_in_reach_has_no_peaks():
    x = np.linspace(20, 30, 11)
    sw = sm.position_response(sm.notch_profile(5.0), CAP, x)
    g = sm.ghost_analysis(x, sw.strain)
    assert g.positions.size == 0 and "no strain" in g.note


def test_notch_comparison_narrows_the_peaks_to_one():
    x = np.linspace(-1.0, 6.0, 1401)
    res = sm.notch_comparison(sm.Semicircle(0.7), [1.4, 2.5, 5.0], x)
    counts = {b: sm.ghost_analysis(x, sw.strain).positions.size for b, sw in res.items()}
    assert counts == {1.4: 1, 2.5: 2, 5.0: 2}
    spacing = {b: sm.ghost_analysis(x, sw.strain).spacing for b, sw in res.items() if b > 2}
    assert spacing[2.5] < spacing[5.0]


def test_depth_response_is_quadratic():
    d = sm.depth_response(
        sm.notch_profile(1.6),
        sm.Semicircle(0.7),
        np.arange(1, 8) / 10,
        np.linspace(0, 1.6, 401),
        clamps=(0, 1.6),
        gauge=1.6,
    )
    assert d.r_squared >= 0.999
    assert d.coefficients[0] > 0 and np.all(np.diff(d.peak_strain) > 0)
    np.testing.assert_allclose(d.fitted(d.y_max), d.peak_strain, atol=2e-3)


def test_selectivity_and_the_best_groove_for_a_target():
    caps = [sm.SphericalCap(w, min(0.5, w / 2)) for w in (0.6, 1.0, 1.6, 2.4, 4.0)]
    s = sm.selectivity(1.6, caps)
    assert s.widths.tolist() == pytest.approx([0.6, 1.0, 1.6, 2.4, 4.0])
    assert int(np.argmax(s.peak_strain)) in (1, 2)  # about the groove's size
    assert s.peak_strain[-1] < s.peak_strain[2] / 2  # a wide feature barely registers
    target = sm.SphericalCap(1.5, 0.5)
    best, scores = sm.best_groove_width(
        target,
        [sm.SphericalCap(4.0, 0.5), sm.SphericalCap(0.6, 0.3)],
        [0.8, 1.2, 1.6, 2.0, 3.0, 5.0],
    )
    assert best == 1.6 and scores.max() > 1.0


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: sm.ghost_analysis([0, 1], [0, 0]), r"positions has 2 point"),
        (lambda: sm.ghost_analysis([0, 2, 1], [0, 0, 0]), r"finite and increasing"),
        (lambda: sm.ghost_analysis([0, 1, 2], [0, 0]), r"strain has 2 values for 3"),
        (
            lambda: sm.depth_response(sm.notch_profile(1.6), CAP, [0.1, -1, 0.3], [0, 1, 2]),
            r"y_max needs at least 3 finite depths > 0 mm",
        ),
        (lambda: sm.best_groove_width(CAP, [], [1.0]), r"distractors is empty"),
        (lambda: sm.selectivity(-1.0, [CAP]), r"groove_width=-1 mm"),
    ],
)
def test_bad_requests(call, match):
    with pytest.raises(sm.ParameterError, match=match):
        call()


def test_braille_plate_cells():
    p = sm.BraillePlate("ab", origin=(1.0, 5.0))
    np.testing.assert_allclose(p.dots, [[1.0, 5.0], [7.2, 5.0], [7.2, 2.5]])
    digits = sm.BraillePlate("12")  # one number sign (dots 3-4-5-6) then a, b
    assert len(digits.dots) == 4 + 1 + 2
    two_lines = sm.BraillePlate("a\na")
    assert two_lines.dots[:, 1].tolist() == [0.0, -10.0]
    with pytest.raises(sm.ParameterError, match=r"text: '\?' has no grade-1 braille cell"):
        sm.BraillePlate("a?")
    with pytest.raises(sm.ParameterError, match=r"dot_pitch=1 mm must be >= the dot's base"):
        sm.BraillePlate("a", dot_pitch=1.0)


def test_plate_sections_are_circular_cap_sections():
    p = sm.BraillePlate("a", origin=(0.0, 0.0))
    assert len(p.section(0.0)) == 1 and p.section(0.0).features[0] == p.dot
    off = p.section(0.5).features[0]
    assert off.height < p.dot.height
    assert len(p.section(0.8)) == 0


def groove_finger(b):
    return sm.notch_profile(b, 2.0, margin=(14.0 - b) / 2).shifted(-b / 2)


def row_peaks(img_row, xs):
    g = sm.ghost_analysis(xs, img_row, rel_height=0.1)
    return g.positions


def test_predicted_image_shows_ghosts_for_the_5mm_groove_only():
    plate = sm.BraillePlate("a", origin=(0.0, 0.0))
    xs = -6.0 + 0.05 * np.arange(241)
    out = {}
    for b in (5.0, 1.6):
        img = sm.predict_image(
            groove_finger(b),
            plate,
            origin=(-6.0, -1.0),
            pitch=0.05,
            nx=241,
            ny=41,
            strip_offsets=[0.0],
            strip_width=0.5,
            gauge=b,
        )
        assert img.shape == (1, 41, 241)
        row = img[0, 20]  # y = 0: through the dot
        out[b] = row_peaks(row, xs)
        # Nothing away from the dot's rows.
        assert img[0, 0].max() == 0.0 and img[0, -1].max() == 0.0
        # The image's strongest row is the one through the dot.
        assert int(np.argmax(img[0].max(axis=1))) == 20
    # The matched groove: one peak on the dot (a 1.5 mm dot in a 1.6 mm groove has two
    # maxima b - w = 0.1 mm apart with barely a dip between: one peak, no ghost).
    assert out[1.6].size == 1 and abs(out[1.6][0]) <= 0.05 + 1e-9
    ghosts = out[5.0]
    assert ghosts.size == 2  # one dot seen twice: the ghost, offset by the groove
    assert ghosts == pytest.approx([-(2.5 - 0.75), 2.5 - 0.75], abs=0.1)


def test_predicted_image_places_every_strip_at_its_own_y():
    plate = sm.BraillePlate("a", origin=(0.0, 0.0))
    img = sm.predict_image(
        groove_finger(1.6),
        plate,
        origin=(-2.0, -3.0),
        pitch=0.1,
        nx=41,
        ny=61,
        strip_offsets=[-2.0, 0.0, 2.0],
        gauge=1.6,
    )
    rows = [int(np.argmax(img[k].max(axis=1))) for k in range(3)]
    # A strip at +2 mm sees the dot when the finger's centre is 2 mm below it.
    assert [(-3.0 + 0.1 * r) for r in rows] == pytest.approx([2.0, 0.0, -2.0], abs=1e-9)


def test_predicted_image_puts_dots_where_the_text_has_them():
    plate = sm.BraillePlate("a a", origin=(0.0, 0.0))  # dots at x = 0 and 12.4 mm
    xs = -2.0 + 0.05 * np.arange(331)
    img = sm.predict_image(
        groove_finger(1.6),
        plate,
        origin=(-2.0, 0.0),
        pitch=0.05,
        nx=331,
        ny=1,
        strip_offsets=[0.0],
        gauge=1.6,
    )
    assert row_peaks(img[0, 0], xs) == pytest.approx([0.0, 12.4], abs=0.06)


def three_strips(**kw) -> dict:
    """predict_image's arguments for a window of three 0.5 mm strips over plate "ab"."""
    base = dict(origin=(-2.0, -3.0), strip_offsets=[-2.0, 0.0, 2.0], strip_width=0.5, gauge=1.6)
    return {**base, **kw}


def test_an_image_in_two_processes_is_the_same_image():
    """workers=2: the sweeps shared out to spawned processes, the same numbers back."""
    plate = sm.BraillePlate("ab", origin=(0.0, 0.0))
    kw = three_strips(
        pitch=0.25, nx=41, ny=17, placement=sm.FixedHeight(0.2, compliance=0.3), thickness=0.1
    )
    seen = []
    one = sm.predict_image(groove_finger(1.6), plate, **kw)
    two = sm.predict_image(
        groove_finger(1.6), plate, workers=2, progress=lambda d, n: seen.append((d, n)), **kw
    )
    assert one.max() > 0.01
    assert np.array_equal(one, two)
    assert seen[-1][0] == seen[-1][1] and len(seen) > 2  # as the shares come back


def test_an_elastic_image_keeps_the_images_placement():
    """At the elastic level an image's pixels keep the placement the image found from the
    finger's whole footprint (it was placed again from the strip's section alone, by
    riding: a fixed height's dot gave the riding answer, and a lift from a dot beside
    the strip was lost, zero strain where the thick level had 0.15)."""
    finger, plate = groove_finger(1.6), sm.BraillePlate("ab", origin=(0.0, 0.0))
    elastic = {"thickness": 0.1, "pretension": 0.03, "level": "elastic", "gauge": 1.6}
    xs = -1.0 + 0.25 * np.arange(9)
    held = sm.FixedHeight(0.3)
    img = sm.predict_image(finger, plate, (-1.0, 0.0), 0.25, 9, 1, [0.0], placement=held,
                           **elastic)[0, 0]  # fmt: skip
    cap = sm.Plate([(sm.SphericalCap(1.5, 0.7), 0.0)])
    sw = sm.sweep(finger, cap, xs, placement=held, **elastic)
    np.testing.assert_allclose(img, sw.strain, atol=sw.error_bound.max() + 1e-12)
    assert img.max() == pytest.approx(0.2494, abs=1e-3)  # (riding: 0.331)
    # three strips, the finger lifted by the dots under the others: bending only adds
    kw = three_strips(pitch=0.5, nx=5, ny=3, origin=(-1.0, -0.5),
                      placement=sm.FixedHeight(0.2, compliance=0.3), thickness=0.1)  # fmt: skip
    thick = sm.predict_image(finger, plate, **kw)
    bent = sm.predict_image(finger, plate, **kw, pretension=0.03, level="elastic")
    assert thick.max() > 0.1
    assert (bent >= thick - 1e-9).all() and (bent <= thick + 0.02).all()


def test_an_image_reuses_its_finger_scenes_and_gives_the_same_numbers():
    """A finger section's scene is built once for the images made with it (a fit makes
    hundreds), the same image as from scenes built afresh, at every level; another
    section or argument has its own scene, and only the last few are kept."""
    from strainmodel import _braille

    plate = sm.BraillePlate("ab", origin=(0.0, 0.0))
    place = sm.FixedHeight(0.2, compliance=0.3)
    window = {"pitch": 0.5, "nx": 21, "ny": 9, "placement": place}
    elastic = {"origin": (-1.0, 0.0), "nx": 5, "ny": 1, "strip_offsets": [0.0]}
    for extra in ({}, {"thickness": 0.1}, {**elastic, "thickness": 0.1, "pretension": 0.03}):
        kw = three_strips(**{**window, **extra})
        _braille._SCENES.clear()
        fresh = sm.predict_image(groove_finger(1.6), plate, **kw)
        (scene,) = _braille._SCENES.values()
        again = sm.predict_image(groove_finger(1.6), plate, **kw)  # another, equal Profile
        assert np.array_equal(fresh, again) and fresh.max() > 0.01
        assert list(_braille._SCENES.values()) == [scene]  # (reused, not rebuilt)
    kw = three_strips(**window)
    sm.predict_image(groove_finger(1.6), plate, **{**kw, "tolerance": 1e-5})
    sm.predict_image(groove_finger(2.0), plate, **kw)
    assert len(_braille._SCENES) == 3
    for k in range(2 * _braille.SCENES_KEPT):
        sm.predict_image(sm.notch_profile(1.0 + 0.1 * k, margin=4.5), plate, **kw)
    assert len(_braille._SCENES) == _braille.SCENES_KEPT
    # arguments told apart by their numbers, not by how numpy prints them
    _braille._SCENES.clear()
    with np.printoptions(precision=1):
        for clamps in (np.array([-6.5, 6.5]), np.array([-6.46, 6.46])):
            sm.predict_image(groove_finger(1.6), plate, **{**kw, "clamps": clamps})
    assert sorted(s.xa for s in _braille._SCENES.values()) == [-6.5, -6.46]


IMAGE_PLATES = {
    "braille": sm.BraillePlate("ab", origin=(0.0, 0.0)),
    "shapes": sm.ShapePlate(
        [sm.hex_head((1.0, 0.5), 3.0, 0.6, 20.0), sm.Ring((6.0, -1.0), 3.0, 1.6, 0.5),
         sm.Dot((3.5, 2.0), sm.SphericalCap(1.5, 0.7))]
    ),
}  # fmt: skip


@pytest.mark.parametrize("plate", sorted(IMAGE_PLATES))
@pytest.mark.parametrize(
    "extra",
    [
        {"placement": sm.FixedHeight(0.3, compliance=0.3)},
        {"placement": sm.FixedHeight(0.4), "thickness": 0.1},
        {"min_lift": 0.0},
    ],
    ids=["compliant", "thick", "riding"],
)
def test_sections_swept_side_by_side_give_each_sweep_alone(plate, extra, monkeypatch):
    """An image's sections laid side by side along x and swept as one (the solver is
    translation invariant) give what sweeping each alone gives: to rounding where the
    answers are exact, within the tolerance (1e-6) at the thick level (a merged window
    may sample the grown curves otherwise, or hold a block where a section alone has only
    caps and is answered exactly by the taut twin)."""
    from strainmodel import _braille

    kw = three_strips(pitch=0.5, nx=21, ny=9, **extra)
    merged = sm.predict_image(groove_finger(1.6), IMAGE_PLATES[plate], **kw)
    monkeypatch.setattr(_braille, "_SIDE_POSITIONS", 0)  # every section its own sweep
    alone = sm.predict_image(groove_finger(1.6), IMAGE_PLATES[plate], **kw)
    assert alone.max() > 0.005
    atol = 1e-6 if "thickness" in extra else 1e-12
    np.testing.assert_allclose(merged, alone, rtol=1e-10, atol=atol)


def test_a_plates_heights_are_its_features_heights():
    """Plate.height_at (sorted searches) is the highest feature at each point, touching
    bases and walls included."""
    rng = np.random.default_rng(7)
    items, x = [], 0.0
    for _ in range(60):
        hw = rng.uniform(0.2, 1.0)
        x += hw + (0.0 if rng.random() < 0.3 else rng.uniform(0.0, 1.0))  # some touch
        f = sm.Rectangle(2 * hw, rng.uniform(0.1, 0.5)) if rng.random() < 0.4 else sm.Semicircle(hw)
        items.append((f, x))
        x += hw
    plate = sm.Plate(items)
    left, right = plate.extents
    pts = np.concatenate([rng.uniform(-2.0, x + 2.0, 20000), left, right])
    want = np.zeros_like(pts)
    for f, xc in zip(plate.features, plate.centres, strict=True):
        want = np.maximum(want, f.height_at(pts - xc))
    assert np.array_equal(plate.height_at(pts), want)
    assert plate.height_at(pts.reshape(-1, 4)).shape == (pts.size // 4, 4)
    assert sm.Plate([]).height_at([1.0, 2.0]).tolist() == [0.0, 0.0]


@pytest.mark.parametrize("workers", [0, 1.5, True, "2"])
def test_workers_must_be_a_count(workers):
    with pytest.raises(sm.ParameterError, match=r"workers=.* must be a whole number"):
        sm.predict_image(groove_finger(1.6), sm.BraillePlate("a"), (0, 0), 0.5, 2, 1, [0.0],
                         workers=workers)  # fmt: skip


def test_a_refusal_in_a_worker_reaches_the_caller_as_itself():
    """A method that does not apply raises in the worker; the caller gets the same error."""
    plate = sm.BraillePlate("ab", origin=(0.0, 0.0))
    finger = sm.Profile([-4.0, -1.0, 0.0, 1.0, 4.0], [0.0, 0.0, 1.0, 0.0, 0.0])  # no notch
    args = (finger, plate, (-2.0, -3.0), 0.5, 12, 4, [0.0])
    with pytest.raises(sm.MethodNotApplicable) as one:
        sm.predict_image(*args, method="closed_form", gauge=2.0)
    with pytest.raises(sm.MethodNotApplicable) as two:
        sm.predict_image(*args, method="closed_form", gauge=2.0, workers=2)
    assert str(two.value) == str(one.value) and two.value.method == "closed_form"


def test_the_elastic_levels_sections_keep_their_own_sweeps():
    """Sections side by side are one sweep, except at a level that revisits each
    position with its own method (its cost is per position): there they stay apart, so
    that processes can share them out (the progress counts the sweeps)."""
    plate = sm.BraillePlate("a", origin=(0.0, 0.0))
    kw = dict(
        origin=(-0.5, -0.5), pitch=0.5, nx=2, ny=2, strip_offsets=[0.0],
        placement=sm.FixedHeight(0.45), gauge=1.6, thickness=0.1,
    )  # fmt: skip
    sweeps = {}
    for name, extra in (("thick", {}), ("elastic", {"pretension": 0.03})):
        sm.predict_image(groove_finger(1.6), plate, progress=lambda d, n, k=name: sweeps.update(
            {k: n}), **kw, **extra)  # fmt: skip
    assert sweeps == {"thick": 1, "elastic": 2}


def test_a_thick_braille_image_lifts_as_the_eroded_footprint_does():
    """At the thick level a braille image lifts the finger as it is over caps grown by
    the whole thickness (the two offsets made one, as the solver's taut twin does):
    the same image, within the tolerance, as the same dots given as shapes, whose lifts
    take the footprint eroded by half the thickness over caps grown by the other half."""
    braille = sm.BraillePlate("ab", origin=(0.0, 0.0))
    dots = zip(braille.dots, braille.caps, strict=True)
    shapes = sm.ShapePlate([sm.Dot(tuple(xy), cap) for xy, cap in dots])
    kw = three_strips(pitch=0.25, nx=41, ny=17, placement=sm.FixedHeight(0.5, compliance=0.3),
                      thickness=0.3)  # fmt: skip
    a = sm.predict_image(groove_finger(1.6), braille, **kw)
    b = sm.predict_image(groove_finger(1.6), shapes, **kw)
    assert a.max() > 0.01
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)


@pytest.mark.parametrize("plate", sorted(IMAGE_PLATES))
def test_lifts_through_a_membrane_are_one_offset_or_two(plate):
    """The lift a footprint eroded by t/2 gets from features grown by t/2 is the lift
    the footprint as it is gets from features grown by t, plus t (Minkowski sums add):
    what images use for braille and shape plates. Within the curves' sampling, as
    images use them (no lower than the bare plate's: where a feature only just comes
    into reach one way and not the other it lifts no higher than that)."""
    surface = IMAGE_PLATES[plate]
    foot = sm.Footprint.uniform(groove_finger(1.6), 3.0)
    r, tol = 0.15, 1e-6
    eroded = foot.eroded(r, tol)
    assert eroded.base == pytest.approx(foot.base + 2 * r, abs=1e-12)
    ys, xs = np.linspace(-3.0, 3.0, 7), np.linspace(-3.0, 9.0, 49)
    two = surface.lifts_at(eroded, ys, xs, r, tol)
    one = surface.lifts_at(foot, ys, xs, 2 * r, tol)
    lifted = 0
    for (ids_a, a), (ids_b, b) in zip(two, one, strict=True):
        assert np.array_equal(ids_a, ids_b)
        a, b = np.maximum(a, eroded.base), np.maximum(b + 2 * r, eroded.base)
        np.testing.assert_allclose(a, b, rtol=0, atol=4 * tol)
        lifted += int((a > eroded.base + 0.01).sum())
    assert lifted > 50
