"""The benchmarks that reach into private code still run (a smoke run each, into a
temporary directory): the suite does not time anything, but a benchmark that no longer
runs cannot reproduce the README's figures. (The others use the public API only, and
take minutes between them.)"""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    ("script", "args", "name"),
    [
        ("bench_dense.py", [], "dense"),
        ("bench_rig.py", [], "rig"),
        ("bench_two_sided.py", ["--quick"], "two_sided"),
        ("bench_streaks.py", ["--quick"], "streaks"),
        # (starts CPU hogs of its own: with the load tests, alone)
        pytest.param("bench_simtime.py", ["--quick"], "simtime", marks=pytest.mark.load),
    ],
)
def test_a_benchmark_on_private_code_runs_and_writes_its_figures(tmp_path, script, args, name):
    env = {**os.environ, "FINGERDESIGN_BENCH_OUT": str(tmp_path)}
    run = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), *args],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    result = json.loads((tmp_path / f"{name}.json").read_text())
    assert result["environment"] and (tmp_path / f"{name}.png").stat().st_size > 1000


def _figures():
    """benchmarks/figures.py as a module (a script of the repository, not a package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("figures", ROOT / "benchmarks" / "figures.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_figure_the_pages_quote_is_what_its_result_file_says():
    """The README's and docs' benchmark figures are written from benchmarks/results by
    benchmarks/figures.py: a page edited by hand, or a result file rerun without
    rewriting the pages, fails here."""
    figures = _figures()
    assert figures.disagreements() == []
    quoted = {
        name
        for page in figures.PAGES
        if (ROOT / page).exists()
        for name, *_ in figures.spans((ROOT / page).read_text(encoding="utf-8"))
    }
    results = {p.stem for p in (ROOT / "benchmarks" / "results").glob("*.json")}
    scripts = {p.stem.removeprefix("bench_") for p in (ROOT / "benchmarks").glob("bench_*.py")}
    assert results == scripts  # every benchmark has its result, and no result is stale
    assert results <= {name.split(".")[0] for name in quoted}  # and each is quoted
    for name in results:
        env = figures.load(name)["environment"]
        assert env["date"] and env["cpu"] and env["cores"] and env["commit"], name


def test_the_benchmarks_section_quotes_no_figure_by_hand():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text[text.index("## Benchmarks") : text.index("## Layout")]
    outside = _figures().SPAN.sub("", section)
    by_hand = re.findall(r"\d[\d.]*\s?(?:ms|µs|s|min|MB|kB)\b|\d[\d.]*x\b", outside)
    assert by_hand == []


def test_a_span_disagreeing_with_its_result_is_found(tmp_path):
    figures = _figures()
    page = tmp_path / "README.md"
    good = f"<!-- fig cad -->{figures.render('cad', block=True)}<!-- /fig -->"
    page.write_text(good.replace("import build123d` takes", "import build123d` took"))
    (tmp_path / "docs").mkdir()
    assert figures.disagreements(tmp_path) == ["README.md: cad"]
    page.write_text(figures.rewritten(page.read_text()))
    assert figures.disagreements(tmp_path) == []


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("a <!-- fig cad -->x\nb <!-- fig rig -->y<!-- /fig -->", "without its pair"),
        ("<!-- fig cad -->x<!-- /fig --> and on", "begins a line but ends within one"),
    ],
)
def test_a_page_whose_markers_would_swallow_prose_is_refused(text, message):
    """An opening marker without its closing one would have its span run to the next
    figure's end (and a rewrite delete the prose between); an inline figure at a line's
    start would be read as raw HTML: both are refused, naming the line."""
    with pytest.raises(ValueError, match=message):
        list(_figures().spans(text))
