"""The HTML report: every section, self-contained, byte-identical, renders in Chromium."""

import re
import shutil
import subprocess
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

import export
import fingerdesign as fd
import strainmodel as sm
from fingerdesign._predict import predict
from fingerdesign._report import SECTIONS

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


def _chromium(tmp_path, *args) -> subprocess.CompletedProcess:
    chromium = shutil.which("chromium")
    assert chromium, "scripts/setup installs Debian's chromium"
    return subprocess.run(
        [
            chromium,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={tmp_path / 'profile'}",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--v=0",
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


@pytest.mark.debian
def test_report_renders_headless_in_chromium(groove5, tmp_path):
    _, _, p = groove5
    page = tmp_path / "report.html"
    export.atomic_write(page, fd.render_report(p).encode())
    shot = tmp_path / "shot.png"
    run = _chromium(tmp_path, "--window-size=1200,4200", f"--screenshot={shot}", page.as_uri())
    assert run.returncode == 0, run.stderr[-2000:]
    assert "Uncaught" not in run.stderr and ":CONSOLE" not in run.stderr
    pixels = matplotlib.image.imread(shot)
    assert pixels.shape[:2] == (4200, 1200)
    assert pixels[..., :3].std() > 0.05  # figures and text, not a blank page
    # the 3-D view ran its script and painted the parts' triangles
    dom = _chromium(tmp_path, "--dump-dom", page.as_uri())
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
    g5 = fd.load_design(EXAMPLES / "groove5.toml")
    g = fd.render_report(predict(g5))
    assert "amplifies the signal nonlinearly" in g and "variants of this design" in g


def test_the_summary_says_what_this_finger_sees(groove5):
    _, _, p = groove5
    page = fd.render_report(p)
    summary = page.split('<section id="summary">')[1].split("</section>")[0]
    peak = float(p.curve.strain.max())
    assert f"peak strain of {peak:.3g}" in summary and "ghosts of one feature" in summary
    for name, v in p.distractor_peaks.items():
        verdict = "filtered out" if peak / v >= 3 else "not told apart well"
        assert (
            f"A {name} peaks at {v:.3g}: the target is {peak / v:.3g} times stronger ({verdict})"
            in summary
        )
    assert "membrane model taut" in summary
    # the parameters carry their units
    assert "<td>scan.period</td><td>14</td><td>s</td>" in page
    assert "<td>finger.width</td><td>14</td><td>mm</td>" in page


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
