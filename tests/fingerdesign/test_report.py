"""The HTML report: every section, self-contained, byte-identical, renders in Chromium."""

import base64
import re
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

import export
import fingerdesign as fd
import strainmodel as sm
from fingerdesign._predict import predict
from fingerdesign._report import SECTIONS
from tests._layout import chromium, layout, problems

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def groove5():
    d = fd.load_design(EXAMPLES / "groove5.toml")
    f = fd.build(d)
    return d, f, predict(d, finger=f)


def test_prediction_reads_the_ghosts_and_the_depth(groove5):
    _, _, p = groove5
    assert p.ghosts.ghosts == 1 and p.ghosts.feature_width == pytest.approx(1.5, abs=0.05)
    assert p.depth.r_squared >= 0.999
    assert p.best_width == 1.6
    assert p.image.shape == (3, 25, 66) and p.image.max() > 0


def test_a_membrane_with_a_thickness_is_predicted(groove5):
    """A thickness and no pretension (the thick level): the peak's membrane is drawn (by
    the exact method: the sweep's closed form answered on the taut twin, which one
    position's scene has not; every such design was refused, "closed_form does not
    apply"), within the bounds of the sweep's peak, and the thickness lowers the peak."""
    d, _, thin = groove5
    thick = predict(d.with_(membrane={"thickness": 0.3}))  # (its own finger: its kwargs)
    assert thick.peak.method is sm.Method.EXACT and thick.peak.level is sm.Level.THICK
    k = int(np.argmax(thick.curve.strain))
    assert thick.peak.strain == pytest.approx(
        thick.curve.strain[k], abs=thick.peak.error_bound + thick.curve.error_bound[k]
    )
    assert 0 < thick.curve.strain.max() < thin.curve.strain.max()


def test_matched_groove_has_no_ghost():
    d = fd.load_design(EXAMPLES / "printed_groove.toml")
    p = predict(d)
    assert p.ghosts.ghosts == 0 and "matches the groove" in p.ghosts.note


def test_report_has_every_section_and_no_external_asset(groove5):
    _, _, p = groove5
    page = fd.render_report(p)
    for key, title in SECTIONS:
        assert f'<section id="{key}"><h2>{title}</h2>' in page
    assert not re.search(r"(?:src|href)=\"(?!data:)", page)
    assert "http://" not in page and "https://" not in page
    # section, strain, depth, selectivity, image
    assert page.count("data:image/svg+xml;base64,") == 5
    # the parts in 3-D: every part embedded, from the finger's own meshes
    assert set(p.parts) == {"body", "clamp_left", "clamp_right"}
    assert page.count("&quot;name&quot;:&quot;") == 3 and 'id="view3d"' in page
    assert "ghosts of one feature" in page and "about 1.5" in page


def test_report_is_byte_identical_when_regenerated(groove5):
    d, f, p = groove5
    again = predict(d, finger=f)
    assert fd.render_report(p) == fd.render_report(again)


@pytest.mark.debian
def test_report_renders_headless_in_chromium(groove5, tmp_path):
    _, _, p = groove5
    page = tmp_path / "report.html"
    export.atomic_write(page, fd.render_report(p).encode())
    shot = tmp_path / "shot.png"
    run = chromium(tmp_path, "--window-size=1200,4200", f"--screenshot={shot}", page.as_uri())
    assert run.returncode == 0, run.stderr[-2000:]
    assert "Uncaught" not in run.stderr and ":CONSOLE" not in run.stderr
    pixels = matplotlib.image.imread(shot)
    assert pixels.shape[:2] == (4200, 1200)
    assert pixels[..., :3].std() > 0.05  # figures and text, not a blank page
    # the 3-D view ran its script and painted the parts' triangles
    dom = chromium(tmp_path, "--dump-dom", page.as_uri())
    assert dom.returncode == 0 and "Uncaught" not in dom.stderr, dom.stderr[-2000:]
    drawn = re.search(r'<canvas id="view3d"[^>]*data-drawn="(\d+)"', dom.stdout)
    total = sum(len(m.faces) for m in p.parts.values())
    assert drawn and total / 4 < int(drawn.group(1)) < total  # the front faces only


def test_timings_are_shown_only_on_request(groove5):
    _, _, p = groove5
    assert "time (s)" not in fd.render_report(p)
    timed = fd.render_report(p, timings=True)
    assert "<th>time (s)</th>" in timed


def _depth(y, s):
    y, s = np.asarray(y, float), np.asarray(s, float)
    c = np.polyfit(y, s, 2)
    resid = s - np.polyval(c, y)
    ss = float(np.sum((s - s.mean()) ** 2))
    return sm.DepthResponse(y, s, c, 1 - float(resid @ resid) / ss if ss else 1.0)


def test_each_depth_sentence_only_where_its_numbers_say_it():
    from fingerdesign._report import _depth_text

    y = np.arange(1, 8) / 10
    assert "amplifies" in _depth_text(_depth(y, 0.14 * y**2 + 0.02 * y))
    flat = _depth_text(_depth(y, np.full(7, 0.0085)))
    assert "does not depend on the depth" in flat and "amplifies" not in flat
    linear = _depth_text(_depth(y, 0.05 * y))
    assert "grows with the depth" in linear and "amplifies" not in linear
    bumpy = _depth_text(_depth(y, [0.1, 0.2, 0.15, 0.3, 0.25, 0.4, 0.35]))
    assert "does not grow steadily" in bumpy and "amplifies" not in bumpy
    assert "no strain" in _depth_text(_depth(y, np.zeros(7)))


def test_the_bump_fingers_report_claims_nothing_its_numbers_do_not_show():
    """The bump finger's response does not change with depth (the dot lifts it fully)
    and it has no groove: the report says so instead of the groove finger's claims."""
    d = fd.load_design(EXAMPLES / "bump.toml")
    p = predict(d)
    page = fd.render_report(p)
    assert "amplifies" not in page and "does not depend on the depth" in page
    assert p.best_width is None and "not applicable (this finger has no groove" in page
    assert "under a 1.6 mm groove" not in page
    assert p.touch is None and "touch depth (mm)" not in page  # no groove to judge by
    g5 = fd.load_design(EXAMPLES / "groove5.toml")
    g = fd.render_report(predict(g5))
    assert "amplifies the signal nonlinearly" in g and "variants of this design" in g


def test_the_depth_section_has_the_rigs_touch_depth_study(groove5):
    """Primary and ghost at each touch depth, as fd.depth_study gives them, in a table and
    a sentence that says only what their ratio shows."""
    d, f, p = groove5
    ref = fd.depth_study(d, finger=f, positions=p.positions[::2])
    np.testing.assert_array_equal(p.touch.primary, ref.primary)
    page = fd.render_report(p)
    depth = page[page.index('<section id="depth">') : page.index('<section id="selectivity">')]
    assert "<th>touch depth (mm)</th><th>primary</th><th>ghost</th>" in depth
    assert depth.count("<tr><td>") == len(ref.depths)
    assert "no ghost at any of these touch depths" in depth.lower()  # a wide groove


def test_each_touch_sentence_only_where_its_numbers_say_it():
    from fingerdesign._depths import DepthStudy
    from fingerdesign._report import _touch_text

    def study(primary, ghost):
        n = len(primary)
        z = np.zeros(n)
        return DepthStudy(None, np.linspace(0.3, 0.5, n), np.array(primary), z, np.array(ghost), z)

    proud = DepthStudy(
        None, np.r_[0.3, 0.5], np.r_[0.03, 0.1], np.zeros(2), np.r_[0.01, 0.01], np.zeros(2), -0.2
    )
    assert "0.2 mm below its bottom" in _touch_text(proud)
    assert "below its bottom" not in _touch_text(study([0.03, 0.1], [0.01, 0.01]))

    assert "lowers the ghost" in _touch_text(study([0.03, 0.1], [0.003, 0.02]))
    assert "does not lose the ghost" in _touch_text(study([0.03, 0.1], [0.03, 0.03]))
    assert "by less than 10 %" in _touch_text(study([0.03, 0.1], [0.01, 0.033]))
    assert "does not lose" in _touch_text(study([0.03, 0.1], [0.0504, 0.136]))  # 1.68 to 1.36
    assert "No ghost" in _touch_text(study([0.03, 0.1], [0.0, 0.0]))
    assert "vanishes" in _touch_text(study([0.0, 0.1], [0.01, 0.03]))


def test_the_summary_says_what_this_finger_sees(groove5):
    _, _, p = groove5
    page = fd.render_report(p)
    summary = page.split('<section id="summary">')[1].split("</section>")[0]
    peak = float(p.curve.strain.max())
    assert f"its peak strain, {peak:.4g} (dR/R" in summary and "ghosts of one feature" in summary
    assert "at x = -1.75 and +1.75 mm across the finger" in summary
    for name, v in p.distractor_peaks.items():
        verdict = "filtered out" if peak / v >= 3 else "not told apart well"
        assert (
            f"A {name} peaks at {v:.4g}: the target is {peak / v:.3g} times stronger ({verdict})"
            in summary
        )
    assert "Measured" not in summary and "<title>Predicted response of groove5</title>" in page
    assert "membrane model taut" in summary
    # the parameters carry their units; those at the defaults are folded away
    design = page.split('<section id="design">')[1].split("</section>")[0]
    shown, folded = design.split("<details>")
    assert "<td>groove.width</td><td>5</td><td>mm</td>" in shown
    assert "<td>scan.period</td><td>14</td><td>s</td>" in folded
    assert "<td>finger.width</td><td>14</td><td>mm</td>" in folded
    assert "<td>bumps</td>" in folded and "<td>-</td>" not in shown


def test_rendering_leaves_matplotlibs_state_alone(groove5):
    import matplotlib

    _, _, p = groove5
    before = (matplotlib.get_backend(), dict(matplotlib.rcParams))
    fd.render_report(p)
    assert (matplotlib.get_backend(), dict(matplotlib.rcParams)) == before


def test_the_report_sets_no_mathtext(groove5):
    """A label in TeX notation makes matplotlib build its mathtext parser and look up a
    dozen fonts on first use, about 1 s of every `predict` (it was 1.65x its import floor
    with one "R$^2$", 1.26x without): the report writes such symbols as plain text."""
    from matplotlib.mathtext import MathTextParser

    MathTextParser._parse_cached.cache_clear()  # its parses, cached (matplotlib 3.x)
    fd.render_report(groove5[2])
    assert MathTextParser._parse_cached.cache_info().misses == 0


def _variants():
    """Designs whose pages differ in what they hold: a ghost pair (groove5), the same
    with its tolerances' band, equal twin peaks 0.08 mm apart that count as one (a
    1.6 mm groove), three peaks of unequal height (the insert), no groove (the bump);
    each over a small scan."""
    small = {"scan": {"nx": 10, "ny": 5}}
    g5 = fd.load_design(EXAMPLES / "groove5.toml")
    return {
        "groove5": g5.with_(**small),
        "groove5 banded": g5.with_(tolerance={"print": 0.1, "samples": 4}, **small),
        "groove1.6": g5.with_(groove={"width": 1.6}, **small),
        "insert16": fd.load_design(EXAMPLES / "insert16.toml").with_(**small),
        "bump": fd.load_design(EXAMPLES / "bump.toml").with_(**small),
    }


@pytest.fixture(scope="module")
def pages():
    out = {}
    for name, d in _variants().items():
        p = predict(d)
        out[name] = (p, fd.render_report(p))
    return out


def _part(page: str, key: str) -> str:
    return page.split(f'<section id="{key}">')[1].split("</section>")[0]


def _peak_labels(page: str) -> list[str]:
    """The peak labels drawn on the strain figure (its SVG's texts in their group)."""
    src = _part(page, "strain").split("base64,")[1].split('"')[0]
    svg = base64.b64decode(src).decode()
    return re.findall(r'<g id="peak-label">\s*<text[^>]*>([^<]*)</text>', svg)


@pytest.mark.parametrize("name", list(_variants()))
def test_one_number_for_one_quantity_everywhere_on_the_page(pages, name):
    """The peak's position and strain read the same in the summary, the section's
    caption, the ghosts table and the figure's labels (the 1.6 mm groove's page said
    0.433 at +0.00, 0.4333 at -0.04 and 0.4301 at 0.000 before)."""
    p, page = pages[name]
    table = re.findall(
        r"<tr><td>([-+]\d+\.\d+)</td><td>([\d.e-]+)</td></tr>", _part(page, "ghosts")
    )
    assert len(table) == len(p.ghosts.positions) >= 1
    caption = re.search(
        r"Dot at x = ([-+]\d+\.\d+) mm in finger coordinates, the strongest position: strain "
        r"([\d.e-]+),",
        _part(page, "section"),
    )
    summary = re.search(
        r"gives its peak strain, ([\d.e-]+) \(dR/R [^)]*\), with it at x = (.*?) mm",
        _part(page, "summary"),
    )
    assert caption and summary
    x, strain = caption.groups()
    assert (x, strain) in table  # the caption's peak is a row of the table
    assert summary.group(1) == strain == max(table, key=lambda r: float(r[1]))[1]
    where = summary.group(2).split(" and ")
    assert x in where and all((w, strain) in table for w in where)
    assert _peak_labels(page) == [r[0] for r in table]
    k = int(np.argmax(p.curve.strain))  # and that one number is the curve's own
    assert (x, strain) == (f"{p.positions[k]:+.2f}", f"{p.curve.strain[k]:.4g}")


def test_twin_peaks_that_count_as_one_are_reported_where_the_curve_is_highest(pages):
    p, _ = pages["groove1.6"]
    assert p.ghosts.positions.size == 1 and "matches the groove" in p.ghosts.note
    assert p.ghosts.heights[0] == p.curve.strain.max()


@pytest.mark.debian
def test_the_figures_read_well_in_chromium(pages, tmp_path):
    """Laid out by Chromium 1200 px wide: no text over another or off its figure, peak
    labels inside their frame and off their markers, scan images at least 400 px wide,
    no blank band wider than 40 px (the figures are cropped to what they hold)."""
    found = []
    for name, (p, page) in pages.items():
        figures = layout(page, tmp_path / name)
        assert {f["section"] for f in figures} >= {"section", "strain", "image"}
        assert sum(len(f["images"]) for f in figures) == p.image.shape[0] and any(
            f["texts"] and any(t["group"] == "peak-label" for t in f["texts"]) for f in figures
        )
        found += [f"{name}: {m}" for m in problems(figures)]
    assert not found, "\n".join(found)


def test_the_design_table_shows_a_list_that_differs_whole():
    """A list (the distractors) is compared with the default's as a whole: one of the
    two default distractors left out shows the list that is left, not nothing."""
    from types import SimpleNamespace

    from fingerdesign._design import unit_of
    from fingerdesign._report import _design_tables

    g5 = fd.load_design(EXAMPLES / "groove5.toml")
    for kept in (g5.distractors[:1], g5.distractors[1:]):
        page = _design_tables(SimpleNamespace(design=g5.with_(distractors=kept), unit_of=unit_of))
        shown = page.split("<details>")[0]
        assert "<td>distractors[1]." not in shown
        for i, f in enumerate(kept):
            assert f"<td>distractors[{i}].width</td><td>{f.width:g}</td>" in shown
    shown = _design_tables(SimpleNamespace(design=g5, unit_of=unit_of)).split("<details>")[0]
    assert "distractors" not in shown
