"""The design search: analytic sections, robust objectives, a resumable and parallel
study, and a chosen design that loads, builds, exports and slices."""

import itertools
import json
import os
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import fingerdesign as fd
from fingerdesign import _search
from tests.fingerdesign.test_bumps import Frustum

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"

SI_QUESTION = """
name = "si"

[target]
kind = "braille"
width = 1.5
height = 0.7
depths = [0.3, 0.5]

[[distractor]]
kind = "cap"
width = 4.0
height = 0.7

[tolerance]
print = 0.1
recess = [0.0, 0.2]
feature_height = 0.05
samples = 8

[search]
trials = 24
batch = 8
seed = 3

[search.groove]
shape = ["rect"]
width = [0.8, 5.0]
depth = [2.0, 2.0]

[search.insert]
groove_width = [0.8, 3.0]
"""


def spec(tmp_path, text=SI_QUESTION, name="spec.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def groove(search, width, shape="rect", depth=2.0):
    params = {"family": "groove", "groove.shape": shape, "groove.width": width}
    return _search.candidate(search, {**params, "groove.depth": depth})


@pytest.mark.parametrize(
    "design",
    [
        fd.Design(groove=fd.Groove("rect", 1.6, 2.0)),
        fd.Design(groove=fd.Groove("v", 3.0, 1.5)),
        fd.Design(groove=fd.Groove("round", 2.0, 1.0)),
        fd.Design(groove=fd.Groove("rect", 5.0, 2.0), insert=fd.Insert(1.6, 0.1, 0.2)),
        fd.Design(groove=fd.Groove("rect", 5.0, 2.0), insert=fd.Insert(1.6, 0.1, -0.2)),
        fd.Design(bumps=(fd.Bump(diameter=1.5, height=0.5),)),
        fd.Design(bumps=(fd.Bump(diameter=2.0, height=0.4, kind="divot", x=3.0),)),
    ],
    ids=["rect", "v", "round", "insert", "proud insert", "bump", "divot"],
)
def test_the_analytic_section_is_the_cad_section(design):
    """What the search evaluates on is what OCCT cuts from the built finger."""
    cad = fd.section(fd.build(design), 0.0, tolerance=1e-4)
    exact = fd.analytic_section(design, n=4001)
    assert cad.span == pytest.approx(exact.span)
    x = np.linspace(*cad.span, 6001)
    # the chords of either lie within the tolerance (and the sampling) of the curve
    assert np.abs(cad.lower(x) - exact.lower(x)).max() < 2e-3


def test_the_figures_follow_the_physics_of_the_sis_question(tmp_path):
    """A groove the dot's size sees it alone; the 5 mm groove sees it twice (a ghost
    as strong as the dot) and the bump nearly as well; a recessed insert ghosts."""
    s = fd.load_spec(spec(tmp_path))
    d16 = replace(groove(s, 1.6), tolerance=fd.Tolerance())
    d5 = replace(groove(s, 5.0), tolerance=fd.Tolerance())
    a, b = fd.evaluate(d16).robust, fd.evaluate(d5).robust
    assert a["ghost_ratio"] == 0.0 and b["ghost_ratio"] > 0.9
    assert a["selectivity"] > 5 * b["selectivity"] and a["sensitivity"] > b["sensitivity"]
    flush = _search.candidate(s, {"family": "insert", "insert.groove_width": 1.6})
    clean = fd.evaluate(replace(flush, tolerance=fd.Tolerance())).robust["ghost_ratio"]
    assert clean == 0.0
    ghosty = fd.evaluate(flush, samples=16).robust["ghost_ratio"]  # recess up to 0.2 mm
    assert ghosty > 0.3


def test_robust_figures_are_percentiles_over_common_draws(tmp_path):
    s = fd.load_spec(spec(tmp_path))
    d = groove(s, 1.6)
    o = fd.evaluate(d, samples=16)
    assert o.samples == 16 and all(len(v) == 16 for v in o.draws.values())
    sel = np.array(o.draws["selectivity"])
    assert o.robust["selectivity"] == pytest.approx(np.percentile(sel, 5, method="inverted_cdf"))
    lo, hi = o.bounds["selectivity"]
    assert sel.min() <= lo <= o.robust["selectivity"] <= hi <= sel.max()
    assert o.robust["selectivity"] <= o.nominal["selectivity"] * 1.0001  # the worse tail
    # the same draws for every design (common random numbers): evaluations repeat
    assert fd.evaluate(d, samples=16).draws == o.draws
    n, history = _search.choose_samples(replace(d, tolerance=replace(d.tolerance, samples=None)))
    assert n in _search._SAMPLE_STEPS and (n == 256 or 2 * n in history)


@pytest.fixture(scope="module")
def si_study(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("si")
    s = fd.load_spec(spec(tmp))
    return s, fd.run_study(s, tmp / "one", workers=1)


#: The SI's question with two draws of the tolerances, not eight: for the tests of how a
#: study runs (in parallel, killed, resumed, moved), which compare trials with trials.
MECHANICS = SI_QUESTION.replace("samples = 8", "samples = 2")


@pytest.fixture(scope="module")
def mech_study(tmp_path_factory):
    """The study those tests compare with: run in one go, in this process."""
    tmp = tmp_path_factory.mktemp("mechanics")
    s = fd.load_spec(spec(tmp, MECHANICS))
    return s, fd.run_study(s, tmp / "one", workers=1)


def test_the_search_answers_the_sis_question(si_study):
    """The chosen finger has a groove near the dot's size; the SI's 5 mm groove ranks
    below it for ghosts; with an insert that may sit 0.2 mm recessed, the search stays
    with designs that keep ghost-free."""
    s, st = si_study
    chosen = st.chosen_design
    assert chosen.insert is None and chosen.groove is not None
    assert 1.0 <= chosen.groove.width <= 1.8, chosen.groove
    robust = st.chosen["objectives"]["robust"]
    assert robust["ghost_ratio"] <= s.max_ghost
    five = fd.evaluate(groove(s, 5.0), samples=st.samples).robust
    assert (
        five["ghost_ratio"] > robust["ghost_ratio"] and five["selectivity"] < robust["selectivity"]
    )
    inserts = [t for t in st.trials if t["params"].get("family") == "insert" and t["values"]]
    assert inserts and all(t["values"][1] > s.max_ghost for t in inserts)
    assert len(st.trials) == s.trials


def test_two_workers_give_the_same_trials_as_one_process(mech_study, tmp_path, capfd):
    """... and parallel use is safe after build123d: this process has OCCT loaded (as
    after a front verified on CAD sections); the workers are spawned. Dask says nothing
    on stderr where another process holds its usual port, 8787."""
    import build123d  # noqa: F401  (loaded here, whatever ran before)

    s, one = mech_study
    holder = socket.socket()
    try:
        holder.bind(("127.0.0.1", 8787))
        holder.listen()
    except OSError:
        pass  # held already: by another process, which is the case here
    try:
        capfd.readouterr()
        with warnings.catch_warnings(record=True) as said:  # (pytest would keep them)
            warnings.simplefilter("always")
            two = fd.run_study(s, tmp_path / "two", workers=2)
        dask_said = [str(w.message) for w in said if issubclass(w.category, UserWarning)]
        assert dask_said == [] and capfd.readouterr().err == ""
    finally:
        holder.close()
    assert [(t["params"], t["values"]) for t in two.trials] == [
        (t["params"], t["values"]) for t in one.trials
    ]


def finished(db: Path) -> int:
    if not db.exists():
        return 0
    try:
        with sqlite3.connect(db, timeout=1) as con:
            return con.execute("select count(*) from trials where state = 'COMPLETE'").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def test_a_killed_study_resumes_to_the_same_front(mech_study, tmp_path):
    s, one = mech_study
    path = spec(tmp_path, MECHANICS)
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "fingerdesign", "optimize", str(path), "--out", str(out)]
    proc = subprocess.Popen([*cmd, "--workers", "1"], cwd=ROOT)
    try:
        deadline = time.monotonic() + 120
        while finished(out / "study.db") < 9 and time.monotonic() < deadline:
            assert proc.poll() is None, "the study ended before it could be killed"
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert 9 <= finished(out / "study.db") < s.trials
    again = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, check=False)
    assert again.returncode == 2 and "already holds a study" in again.stderr
    res = fd.run_study(s, out, resume=True, workers=1)
    key = lambda st: sorted(tuple(r["values"]) for r in st.front)  # noqa: E731
    assert key(res) == key(one)
    assert [(t["params"], t["values"]) for t in res.trials] == [
        (t["params"], t["values"]) for t in one.trials
    ]


@pytest.mark.debian
def test_the_chosen_design_loads_builds_exports_and_slices(tmp_path):
    out = tmp_path / "out"
    path = spec(tmp_path, MECHANICS.replace("trials = 24", "trials = 8"))
    run = subprocess.run(
        [sys.executable, "-m", "fingerdesign", "optimize", str(path), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr
    assert "chosen:" in run.stdout
    chosen = fd.load_design(out / "chosen.toml")
    assert chosen.target.width == 1.5 and chosen.tolerance.print == 0.1
    summary = json.loads((out / "front.json").read_text())
    assert summary["verified"] and summary["front"][0]["rank"] == 1
    for rec in summary["verified"]:  # analytic and CAD figures agree
        for k in _search.OBJECTIVES:
            assert rec["cad"][k] == pytest.approx(rec["analytic"][k], rel=0.02, abs=1e-3)
    assert (out / "front.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    html = (out / "report.html").read_text()
    assert "draws of the tolerances" in html or "5-95" in html or "<img" in html
    stl = sorted((out / "parts").glob("*_body.stl"))
    assert stl and (out / "parts" / f"{chosen.name}.3mf").exists()
    gcode = tmp_path / "body.gcode"
    sl = subprocess.run(
        ["prusa-slicer", "--export-gcode", str(stl[0]), "--output", str(gcode)],
        capture_output=True,
        text=True,
        check=False,
        timeout=180,
    )
    assert sl.returncode == 0, sl.stdout + sl.stderr
    assert ";LAYER_CHANGE" in gcode.read_text()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda t: t.replace("[search.groove]", "[other]").split("[search.insert]")[0],
            r"unknown table \[other\]",
        ),
        (lambda t: t.split("[search.groove]")[0], "an empty design space"),
        (lambda t: t.replace("print = 0.1", "print = 0.9"), "tolerance.print=0.9 mm"),
        (
            lambda t: t.replace("width = [0.8, 5.0]", "width = [5.0, 0.8]"),
            r"search.groove.width=\[5, 0.8\] mm must be",
        ),
        (lambda t: t.replace('shape = ["rect"]', 'shape = ["hex"]'), "'hex' must be one of"),
        (lambda t: t.replace("trials = 24", "trials = 0"), "search.trials=0 must be"),
        (
            lambda t: t.replace("depths = [0.3, 0.5]", "depths = [0.5, 0.3]"),
            r"target.depths=\[0.5, 0.3\] mm must be",
        ),
        (
            lambda t: t.replace("feature_height = 0.05", "feature_height = 0.8"),
            "tolerance.feature_height=0.8 mm must be < the lowest",
        ),
        (lambda t: t.replace("[search]", "[search]\nspeed = 3"), "unknown key 'speed'"),
        (
            lambda t: t.replace("[search]", "[search]\nmax_ghost = -1"),
            r"search.max_ghost=-1 \(ratio\) must be a finite number >= 0$",
        ),
        (
            lambda t: t.replace("[search]", "[search]\nnozzle = [0.4]"),
            r"search.nozzle=\[0.4\] must be a number in mm$",
        ),
        (
            lambda t: t.replace("depths = [0.3, 0.5]", "depths = [0.3, 0.7]"),
            "no design sees the target",
        ),
    ],
)
def test_bad_search_files_are_refused_in_one_line(tmp_path, edit, message):
    path = spec(tmp_path, edit(SI_QUESTION))
    with pytest.raises(_search.SearchError, match=message):
        fd.load_spec(path)
    run = subprocess.run(
        [sys.executable, "-m", "fingerdesign", "optimize", str(path), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    assert run.returncode == 2 and len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert not (tmp_path / "o").exists()


def test_a_resume_needs_the_same_search(si_study, tmp_path):
    s, _ = si_study
    with pytest.raises(_search.SearchError, match=r"holds no study\.db"):
        fd.run_study(s, tmp_path / "none", resume=True, workers=1)
    fd.run_study(replace(s, trials=1, batch=1), tmp_path / "a", workers=1)
    other = replace(s, fingerprint="another")
    with pytest.raises(_search.SearchError, match="another search file"):
        fd.run_study(other, tmp_path / "a", resume=True, workers=1)


@pytest.mark.parametrize("name", ["groove5", "insert16", "bump", "dovetail", "search_braille"])
def test_designs_write_back_as_the_same_design(name, tmp_path):
    path = EXAMPLES / f"{name}.toml"
    d = fd.load_spec(path).base if name.startswith("search") else fd.load_design(path)
    out = tmp_path / "d.toml"
    out.write_text(fd.design_to_toml(d))
    assert fd.load_design(out) == d


def test_the_prediction_uses_the_designs_target_and_tolerances():
    from fingerdesign._predict import predict

    d = fd.load_design(EXAMPLES / "groove5.toml")
    d = replace(
        d,
        target=fd.Target("cap", 2.0, 0.6),
        distractors=(fd.SurfaceFeature("triangle", 3.0, 0.5),),
        tolerance=fd.Tolerance(print=0.1, samples=8),
        scan=replace(d.scan, nx=4, ny=3),
    )
    p = predict(d)
    assert p.dot == fd.Target("cap", 2.0, 0.6).feature()
    lo, hi = p.band
    assert p.band_samples == 8 and np.all(lo <= hi + 1e-12) and hi.max() > 0
    assert p.placement.height == pytest.approx(0.6 - d.scan.touch_depth)


STRIPS = """
name = "strips"

[target]
kind = "braille"
depths = [0.3, 0.5]

[[distractor]]
kind = "cap"
width = 4.0
height = 0.7

[search]
trials = 16
batch = 8
seed = 2

[search.groove]
shape = ["rect"]
width = [1.4, 1.4]
depth = [2.0, 2.0]

[search.strips]
width = [0.3, 3.0]
gap = [0.2, 3.0]
"""


def test_a_registered_shapes_own_options_are_searched(tmp_path):
    """[search.groove] varies a shape's own options (the dovetail's wall angle) within
    the shape's range; the option reaches the finger (a wide undercut leaves walls too
    thin to print), a trial samples it, and a range beyond the shape's is refused."""
    import optuna

    text = SI_QUESTION.replace(
        '[search.groove]\nshape = ["rect"]',
        '[search.groove]\nshape = ["dovetail", "rect"]\nangle = [35, 85]',
    )
    s = fd.load_spec(spec(tmp_path, text))
    assert dict(s.families[0].params)["angle"] == (35.0, 85.0)

    def dovetail(angle):
        p = {"family": "groove", "groove.shape": "dovetail", "groove.angle": angle}
        return _search.candidate(s, {**p, "groove.width": 5.0, "groove.depth": 2.0})

    assert dovetail(84.0).groove.option("angle") == 84.0
    with pytest.raises(fd.DesignError, match=r"leaves 0.7\d* mm walls"):  # 10.5 mm across
        dovetail(36.0)
    rect = {"family": "groove", "groove.shape": "rect", "groove.width": 5.0}
    assert _search.candidate(s, {**rect, "groove.angle": 50.0}).groove.options == ()
    trial = optuna.trial.FixedTrial({"family": "groove", "groove.shape": "dovetail",
                                     "groove.width": 1.6, "groove.angle": 70.0})  # fmt: skip
    params = _search.suggest(trial, s)
    assert params["groove.angle"] == 70.0
    assert _search.candidate(s, params).groove.option("angle") == 70.0
    for bad, message in (
        ("angle = [20, 85]", r"search.groove.angle=20 deg must lie strictly between 30 and 90 deg"),
        ("angle = [80, 40]", r"search.groove.angle=\[80, 40\] deg: low must be <= high"),
        ("angle = 60", r"search.groove.angle=60 must be \[low, high\] in deg"),
    ):
        with pytest.raises(_search.SearchError, match=message):
            fd.load_spec(spec(tmp_path, text.replace("angle = [35, 85]", bad), "bad.toml"))
    # the option as drawn (a size is rounded to 0.01 mm; an angle near its end is not)
    near = fd.load_spec(
        spec(tmp_path, text.replace("angle = [35, 85]", "angle = [89.9, 89.99]"), "near.toml")
    )
    g = _search.candidate(near, {"family": "groove", "groove.shape": "dovetail",
                                 "groove.width": 1.234, "groove.angle": 89.987})  # fmt: skip
    assert g.groove.option("angle") == 89.987 and g.groove.width == 1.23
    huge = "1" * 401  # (a TOML integer of hundreds of digits)
    for bad, message in (
        (f"angle = [45, {huge}]", r"search.groove.angle=1+\.\.\.1+ deg must be finite"),
        ('shape = [["dovetail"]]', r"search.groove.shape: \['dovetail'\] must be one of"),
    ):
        edited = (
            text.replace("angle = [35, 85]", bad)
            if "angle" in bad
            else text.replace('shape = ["dovetail", "rect"]', bad)
        )
        with pytest.raises(_search.SearchError, match=message):
            fd.load_spec(spec(tmp_path, edited, "bad.toml"))
    rect_only = text.replace('shape = ["dovetail", "rect"]', 'shape = ["rect"]')
    with pytest.raises(
        _search.SearchError, match=r"unknown key 'angle' \(known: shape, width, depth\)"
    ):
        fd.load_spec(spec(tmp_path, rect_only, "rect.toml"))


def test_the_strips_layout_is_searched_for_one_pass_coverage(tmp_path):
    """In one pass a dot can fall between strips: 1 mm strips 1 mm apart miss a 1.5 mm
    dot centred between them; strips closer than the dot see it everywhere, and too
    wide a strip averages its top away. The search picks a layout that sees it."""
    s = fd.load_spec(spec(tmp_path, STRIPS))

    def sens(w, gap):
        params = {"family": "groove", "groove.shape": "rect", "strips.width": w}
        d = _search.candidate(s, {**params, "strips.gap": gap})
        assert d.membrane.strip_width == w and d.membrane.strip_pitch == round(w + gap, 2)
        return fd.evaluate(d, coverage=True).robust["sensitivity"]

    gaps = [sens(0.5, g) for g in (0.2, 0.6, 1.0, 1.5)]
    assert all(a >= b for a, b in itertools.pairwise(gaps)) and gaps[-1] == 0.0
    assert sens(0.5, 0.2) > sens(3.0, 0.2) > 0  # a wide strip averages the dot's top
    st = fd.run_study(s, tmp_path / "st", workers=1)
    m = st.chosen_design.membrane
    assert m.strip_pitch < 1.5 and st.chosen["objectives"]["robust"]["sensitivity"] > sens(1.0, 1.0)
    assert "strip width=" in _search._describe(st.chosen["params"])


def test_a_study_begun_here_resumes_on_an_existing_cluster(mech_study, tmp_path):
    """One code path: half the study in this process, the rest on a running Dask
    cluster (--scheduler), and the trials are those of the study run in one go."""
    from distributed import LocalCluster

    s, one = mech_study
    out = tmp_path / "moved"
    half = fd.run_study(s, out, workers=1, stop_after=s.batch)
    assert len([t for t in half.trials if t["values"]]) < s.trials
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        res = fd.run_study(s, out, resume=True, scheduler=cluster.scheduler_address)
    assert [(t["params"], t["values"]) for t in res.trials] == [
        (t["params"], t["values"]) for t in one.trials
    ]


@pytest.fixture(scope="module")
def one_batch(mech_study, tmp_path_factory):
    """The SI study stopped after its first batch (8 trials told)."""
    s, _ = mech_study
    out = tmp_path_factory.mktemp("batch") / "study"
    fd.run_study(s, out, workers=1, stop_after=8)
    return out


class Killed(Exception):
    """Where a kill would have come: after ``k`` of a trial's parameters were stored."""


class Partial:
    """A trial whose suggestions stop after ``k``, as a kill would stop them."""

    def __init__(self, trial, k: int) -> None:
        self.trial, self.k = trial, k

    def _count(self):
        if self.k == 0:
            raise Killed
        self.k -= 1

    def suggest_categorical(self, *a, **kw):
        self._count()
        return self.trial.suggest_categorical(*a, **kw)

    def suggest_float(self, *a, **kw):
        self._count()
        return self.trial.suggest_float(*a, **kw)


@settings(max_examples=2, deadline=None, derandomize=True)  # (and the two below)
@example(phase="asking", asked=0, params=0)  # the batch's first trial stored bare
@example(phase="telling", asked=3, params=0)
@given(
    phase=st.sampled_from(["asking", "telling"]),
    asked=st.integers(0, 7),
    params=st.integers(0, 3),
)
def test_a_study_killed_in_a_batch_resumes_to_the_same_trials(
    mech_study, one_batch, tmp_path_factory, phase, asked, params
):
    """A kill in the middle of a batch: while it asks (its first trials asked, one with
    some of its parameters or none) or while it tells (``asked`` of its trials evaluated
    and stored, the rest running). The resume repairs what is half-asked and goes on to
    the same trials and front as the study never killed. (A kill while the batch is
    evaluated, a real SIGKILL: test_a_killed_study_resumes_to_the_same_front.)"""
    import optuna

    s, one = mech_study
    out = tmp_path_factory.mktemp("killed") / "study"
    shutil.copytree(one_batch, out)
    storage = optuna.storages.RDBStorage(f"sqlite:///{out / 'study.db'}")
    study = optuna.load_study(study_name="search", storage=storage)
    last = 8 + asked if phase == "asking" else 8 + s.batch - 1
    asked_params = []
    for n in range(8, last + 1):
        study.sampler = _search._sampler(s, n)
        trial = study.ask()
        try:
            killed_here = phase == "asking" and n == last
            asked_params.append(
                _search.suggest(Partial(trial, params) if killed_here else trial, s)
            )
        except Killed:
            break
    if phase == "telling":
        samples = study.user_attrs["samples"]
        for number, p in enumerate(asked_params[:asked], start=8):
            (res,) = _search._map(None, s, [p], samples)
            _search._tell(study, storage, number, res)
    res = fd.run_study(s, out, resume=True, workers=1)
    assert [(t["params"], t["values"]) for t in res.trials] == [
        (t["params"], t["values"]) for t in one.trials
    ]
    key = lambda st: sorted(tuple(r["values"]) for r in st.front)  # noqa: E731
    assert key(res) == key(one)


@pytest.fixture
def frustum():
    """The toy bump shape of test_bumps.py, registered for the test."""
    fd.bumps.register(Frustum)
    try:
        yield
    finally:
        fd.bumps.SHAPES.pop("frustum_test")


def test_a_registered_bump_shapes_own_options_are_searched(tmp_path, frustum):
    """[search.bump] takes shapes too (a toy frustum with its own ``top``), varies their
    options within each shape's range, and refuses a shape not sized by one diameter."""
    import optuna

    text = SI_QUESTION.replace(
        '[search.groove]\nshape = ["rect"]',
        '[search.bump]\nshape = ["round", "frustum_test"]\ntop = [0.2, 0.6]\n\n'
        '[search.groove]\nshape = ["rect"]',
    )
    s = fd.load_spec(spec(tmp_path, text))
    bump = next(f for f in s.families if f.name == "bump")
    assert dict(bump.params)["top"] == (0.2, 0.6)
    assert dict(bump.params)["shape"] == ("frustum_test", "round")
    trial = optuna.trial.FixedTrial({"family": "bump", "bump.shape": "frustum_test",
                                     "bump.top": 0.35, "bump.diameter": 2.0,
                                     "bump.height": 0.5})  # fmt: skip
    params = _search.suggest(trial, s)
    b = _search.candidate(s, params).bumps[0]
    assert (b.shape, b.option("top"), b.diameter) == ("frustum_test", 0.35, 2.0)
    plain = {"family": "bump", "bump.shape": "round", "bump.diameter": 2.0, "bump.height": 0.5}
    assert _search.candidate(s, {**plain, "bump.top": 0.35}).bumps[0].options == ()
    for bad, message in (
        ('shape = ["round", "oval"]', r"search\.bump\.shape: 'oval' is not sized by one diameter"),
        ('shape = ["round", "star"]', r"search\.bump\.shape: 'star' must be one of round \| oval"),
    ):
        edited = text.replace('shape = ["round", "frustum_test"]\ntop = [0.2, 0.6]', bad)
        with pytest.raises(_search.SearchError, match=message):
            fd.load_spec(spec(tmp_path, edited, "bad.toml"))
    # a file's [search.bump] without shapes: round bumps, the shape no parameter of a trial
    old = fd.load_spec(
        spec(tmp_path, SI_QUESTION.replace("[search.groove]", "[search.bump]\n\n[search.groove]"))
    )
    assert "shape" not in dict(next(f for f in old.families if f.name == "bump").params)
