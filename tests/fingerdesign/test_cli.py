"""The command line: the main job runs, bad use exits 2 with one line."""

import contextlib
import io
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import fingerdesign as fd
from fingerdesign import Twin
from fingerdesign.cli import main
from tests._cli import CLI
from tests._load import cpu_hogs

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def quiet_demo(tmp_path_factory):
    """The README's first command on this (quiet) machine: its directory and what it said."""
    out_dir = tmp_path_factory.mktemp("quiet") / "demo"
    said = io.StringIO()
    with contextlib.redirect_stdout(said):
        assert main(["demo", "--out", str(out_dir)]) == 0
    return out_dir, said.getvalue()


def test_demo_runs_the_main_job_end_to_end(quiet_demo):
    out_dir, out = quiet_demo
    names = sorted(p.name for p in out_dir.iterdir())
    assert names == sorted(
        [
            "groove5_body.stl",
            "groove5_clamp_left.stl",
            "groove5_clamp_right.stl",
            "groove5.3mf",
            "groove5.step",
            "groove5.manifest.json",
            "report.html",
            "scan",
        ]
    )
    assert sorted(p.name for p in (out_dir / "scan").iterdir()) == [
        "events.jsonl",
        "images.npz",
        "samples.bin",
        "scan.json",
        "touch.png",
    ]
    report = (out_dir / "report.html").read_text()
    assert '<section id="image">' in report and '<section id="measured">' in report
    assert "scanned 72 touches" in out
    assert "report.html" in out and "ghosts of one feature" in out
    assert "triangle h=1, b=3h" in out and "8.5539 %" in out
    assert "6.3666 %" in out and "refuses: the feature has vertical walls" in out
    assert "CAD groove5 section, semicircle r=0.7 at x1=1" in out


@pytest.mark.debian
def test_the_demos_page_covers_the_measurement_and_reads_well(quiet_demo, tmp_path):
    """Its title and summary say it holds a measurement too, with the measured section's
    own numbers; Chromium lays out its measured figures as it does the prediction's."""
    from tests._layout import layout, problems

    page = (quiet_demo[0] / "report.html").read_text()
    assert "<h1>Predicted and measured response of groove5</h1>" in page
    summary = page.split('<section id="summary">')[1].split("</section>")[0]
    measured = page.split('<section id="measured">')[1].split("</section>")[0]
    said = re.search(r"correlates (\S+) with it over all strips, (\S+) once fitted", summary)
    assert said and "72 of 72 touches" in summary
    assert f"<td>correlation, all strips</td><td>{said.group(1)}</td>" in measured
    assert f"<td>fitted: correlation, all strips</td><td>{said.group(2)}</td>" in measured
    figures = layout(page, tmp_path)
    assert [f["alt"] for f in figures if f["section"] == "measured"] == [
        "measured against predicted",
        "residuals",
    ]
    assert sum(len(f["images"]) for f in figures if f["section"] == "measured") == 9
    assert not problems(figures), problems(figures)


@pytest.mark.load
def test_demo_json_is_machine_readable_and_under_load_says_what_it_says_quiet(
    capsys, tmp_path, monkeypatch, quiet_demo
):
    """The demo as JSON, on a machine two busy processes a core overload: the virtual
    rig's simulated time records the same scan, so every number the quiet run printed
    (correlations, the fit) comes out the same, to its last digit."""
    from fingerdesign import cli

    seen = []  # what the command's progress bars are given (from the helper's scan too)
    monkeypatch.setattr(cli._Bars, "__call__", lambda self, *news: seen.append(news))
    with cpu_hogs():
        assert main(["demo", "--json", "--out", str(tmp_path)]) == 0
    touches = [(d, n) for stage, d, n in seen if stage == "virtual scan touches"]
    assert touches[0] == (0, 72) and touches[-1] == (72, 72) and len(touches) == 73
    assert {stage for stage, _, _ in seen} == {"virtual scan touches", "scan image rows"}
    data = json.loads(capsys.readouterr().out)
    tri = data["checks"][0]
    cad = [c for c in data["checks"] if c["name"].startswith("CAD")]
    assert len(cad) == 3
    for c in cad:
        (res,) = c["results"].values()
        assert abs(res["value"] - c["expected"]) < 1e-5
    assert tri["expected"] == 0.08554
    assert abs(tri["results"]["closed_form"]["value"] - 0.0855388) < 1e-6
    r2 = next(c for c in data["checks"] if c["unit"] == "R^2")
    assert r2["results"]["auto"]["value"] >= 0.999
    # The virtual rig's scan: every touch recorded. Its world is a twin that hides a
    # plate placed off and turned, scattered dots, strips of their own gauge factors: the
    # prediction as it stands no longer matches to 1.000, the fitted one does, and the fit
    # finds where the plate really lies.
    assert data["scan"]["total"] == data["scan"]["done_now"] == 72
    cmp_ = data["comparison"]
    assert 0.8 < cmp_["overall_correlation"] < 0.995
    assert cmp_["peaks_matched"] >= 2 and cmp_["peaks_predicted"] > 0
    fit = cmp_["fit"]
    assert fit["correlation"] > 0.99
    twin = Twin()
    for got, true in zip(fit["plate_offset_mm"], twin.plate_offset, strict=True):
        assert abs(got["value"] - true) < 0.1
    _, quiet = quiet_demo
    for line in cli.comparison_lines(cmp_):
        assert f"  {line}\n" in quiet


def test_a_demo_that_fails_keeps_what_it_finished_and_says_what_to_run(tmp_path, capsys):
    out = tmp_path / "demo"
    out.mkdir()
    (out / "scan").write_text("mine")  # where the demo's scan would go: it cannot
    assert main(["demo", "--out", str(out)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()  # one line
    assert line.startswith("fingerdesign: error: the demo stopped (") and "is a file" in line
    assert "it had finished" in line and "groove5.step" in line and "groove5_body.stl" in line
    assert line.endswith(
        f"run `fingerdesign demo --out {out}` again (it starts afresh, its scan too)"
    )
    assert "--resume" not in line  # (which the demo does not take)
    assert (out / "groove5.step").exists() and (out / "scan").read_text() == "mine"


def test_a_demo_stopped_by_ctrl_c_says_what_it_finished(tmp_path):
    out = tmp_path / "demo"
    p = subprocess.Popen([*CLI, "demo", "--out", str(out)], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.monotonic() + 120
    while not (out / "groove5.step").exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    (line,) = err.strip().splitlines()
    assert line.startswith("fingerdesign: stopped (Ctrl-C); it had finished "), line
    assert "groove5.step" in line and "run `fingerdesign demo --out" in line
    # what it says it recorded is what the scan holds (said once the helper has stopped)
    import re

    import rig

    said = re.search(r"and (\d+) of 72 touches in", line)
    if (out / "scan" / "scan.json").exists():
        assert said and int(said[1]) == len(rig.ScanRecord(out / "scan").completed()), line
    else:
        assert said is None, line


def test_predict_writes_the_report(capsys, tmp_path):
    report = tmp_path / "r.html"
    assert main(["predict", str(EXAMPLES / "insert16.toml"), "--out", str(report)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert report.read_text().startswith("<!DOCTYPE html>")


def test_build_writes_the_print_files(capsys, tmp_path):
    assert (
        main(["build", str(EXAMPLES / "bump.toml"), "--out", str(tmp_path), "--formats", "stl"])
        == 0
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "bump.manifest.json",
        "bump_body.stl",
        "bump_clamp_left.stl",
        "bump_clamp_right.stl",
    ]


@pytest.mark.parametrize(
    "argv",
    [
        ["bogus"],
        [],
        ["demo", "--frobnicate"],
        ["build", "examples/none.toml", "--out", "x"],
        ["build", "examples/groove5.toml", "--out", "x", "--tolerance", "-1"],
        ["build", "examples/groove5.toml", "--out", "x", "--tolerance", "fine"],
        ["predict", "examples/groove5.toml", "--out", "."],
    ],
)
def test_bad_usage_exits_2_without_a_traceback(argv):
    out = subprocess.run(
        [sys.executable, "-m", "fingerdesign", *argv],
        capture_output=True,
        text=True,
        check=False,
        cwd=EXAMPLES.parent,
    )
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert re.match(r"fingerdesign( \w+)?: error: ", out.stderr.strip().splitlines()[-1])


@pytest.mark.parametrize("module", ["fingerdesign", "fingerdesign.cli"])
def test_importing_does_not_load_build123d(module):
    code = f"import sys, {module}; print('build123d' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_only_on_a_terminal():
    from fingerdesign.cli import _Progress

    quiet = io.StringIO()
    _Progress("rows", quiet)(3, 10)
    assert quiet.getvalue() == ""
    tty = _Tty()
    bar = _Progress("rows", tty)
    bar(5, 10)
    bar(10, 10)
    out = tty.getvalue()
    assert "rows:   0%" in out and "0/10 [00:00<?" in out  # elapsed<left, then the rate
    assert "rows: 100%" in out and "10/10 [" in out and out.endswith("\n")


def test_every_option_of_every_command_has_help():
    import argparse

    from fingerdesign.cli import build_parser

    missing = []
    for action in build_parser()._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                for act in sub._actions:
                    if not act.help and not isinstance(act, argparse._HelpAction):
                        missing.append(f"{name} {'/'.join(act.option_strings) or act.dest}")
    assert not missing, missing


def _fails(what):
    import rig

    raise rig.ScanStopped(f"stopped: {what}")


def test_the_demos_helper_process_hands_back_results_and_errors():
    """The demo's helper (a spawned process for the SI's checks and the scan): a job's
    result comes back, and so does its error, as the error it is."""
    import rig
    from fingerdesign._pipelines import _Helper

    helper = _Helper()
    try:
        assert helper.submit(sum, [1, 2, 3]).result() == 6
        with pytest.raises(rig.ScanStopped, match="stopped: on purpose"):
            helper.submit(_fails, "on purpose").result()
        assert helper.submit(abs, -2).result() == 2  # it goes on after an error
    finally:
        helper.close()


@pytest.mark.parametrize("delay", [0.0, 0.05, 0.15])
def test_ctrl_c_while_the_command_loads_is_one_line(delay, tmp_path):
    """The console script's first step (``_fingerdesign_cli``) imports nothing of ours:
    a Ctrl-C while the packages load (a few tenths of a second) ends the command as a
    Ctrl-C later does, one line and status 130 (it printed the import's traceback)."""
    # the child says when the launcher begins to import the command line, then runs on
    code = """
import builtins, signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)
import _fingerdesign_cli
real = builtins.__import__
def watched(name, *args, **kwargs):
    if name == "fingerdesign.cli":
        print("ready", flush=True)
    return real(name, *args, **kwargs)
builtins.__import__ = watched
_fingerdesign_cli.run()
"""
    argv = ["predict", str(EXAMPLES / "groove5.toml"), "--out", str(tmp_path / "r.html")]
    p = subprocess.Popen([sys.executable, "-c", code, *argv], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)  # fmt: skip
    assert p.stdout.readline() == "ready\n"
    time.sleep(delay)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert (p.returncode, err) == (130, "fingerdesign: stopped (Ctrl-C)\n")
    assert not (tmp_path / "r.html").exists()


@pytest.mark.parametrize("where", ["callback", "extension"])
def test_a_ctrl_c_python_loses_while_the_command_loads_still_stops_it(where, tmp_path):
    """Two places where Python loses a Ctrl-C (both seen under load): a handler that runs
    inside a weak reference's callback (the import system has them: the module locks')
    raises nothing, Python prints "Exception ignored", the import goes on and the command
    ran to its end with status 0; an extension module whose own import is interrupted
    (numpy's of datetime) raises an ImportError without the interrupt in its chain. Here
    the signal lands in each on purpose, during the command line's import."""
    code = """
import builtins, os, signal, sys, weakref
signal.signal(signal.SIGINT, signal.default_int_handler)
import _fingerdesign_cli
real, where = builtins.__import__, sys.argv.pop(1)
def ctrl_c():
    os.kill(os.getpid(), signal.SIGINT)
    for _ in range(1000):  # the handler runs here
        pass
class Lock:
    pass
def watched(name, *args, **kwargs):
    if name == "fingerdesign.cli":
        builtins.__import__ = real
        if where == "callback":
            lock = Lock()
            ref = weakref.ref(lock, lambda ref: ctrl_c())
            del lock  # the callback runs, and its KeyboardInterrupt is ignored
        else:
            try:
                ctrl_c()
            except KeyboardInterrupt:
                pass  # (lost, as in C: the error below has no context)
            raise ImportError("could not import module 'datetime'")
    return real(name, *args, **kwargs)
builtins.__import__ = watched
_fingerdesign_cli.run()
"""
    argv = ["predict", str(EXAMPLES / "groove5.toml"), "--out", str(tmp_path / "r.html")]
    p = subprocess.run([sys.executable, "-c", code, where, *argv], capture_output=True,
                       text=True, timeout=120)  # fmt: skip
    assert (p.returncode, p.stderr) == (130, "fingerdesign: stopped (Ctrl-C)\n")
    assert not (tmp_path / "r.html").exists()


def test_ctrl_c_while_occt_loads_is_a_ctrl_c(capsys, monkeypatch):
    """Interrupted while OCCT's bindings load, the import fails with ImportError in the
    KeyboardInterrupt's context and the CAD build reports that as its own failure: the
    command line still says it was stopped (one line, status 130), not a design error."""
    import fingerdesign as fd
    from fingerdesign import cli

    def interrupted(*args, **kwargs):
        try:
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt:
                raise ImportError("initialization failed")  # noqa: B904  (as pybind11 does)
        except ImportError as err:
            raise fd.DesignError("groove5: the CAD kernel could not build the body") from err

    monkeypatch.setattr(cli, "predict_report", interrupted)
    assert main(["predict", str(EXAMPLES / "groove5.toml"), "--out", "r.html"]) == 130
    assert capsys.readouterr().err == "fingerdesign: stopped (Ctrl-C)\n"
    monkeypatch.setattr(cli, "predict_report", lambda *a, **k: (_ for _ in ()).throw(
        fd.DesignError("groove5: a real design error")))  # fmt: skip
    assert main(["predict", str(EXAMPLES / "groove5.toml"), "--out", "r.html"]) == 2
    assert "a real design error" in capsys.readouterr().err


def test_a_ctrl_c_an_extension_turns_into_an_import_error_is_a_ctrl_c(capsys, monkeypatch):
    """A real SIGINT inside a command whose lazy import an extension module turns into an
    ImportError of its own, the interrupt gone from its chain (numpy does so for its import
    of datetime): still one line, status 130; and the next command's real error is its
    own, not the last one's Ctrl-C."""
    import fingerdesign as fd
    from fingerdesign import cli

    def interrupted(*args, **kwargs):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)  # (the handler runs here)
        except KeyboardInterrupt:
            pass  # (lost, as in C: the error below has no context)
        else:
            raise AssertionError("no SIGINT came")
        raise ImportError("could not import module 'datetime'")

    before = signal.signal(signal.SIGINT, signal.default_int_handler)  # (see _Signalled)
    try:
        monkeypatch.setattr(cli, "predict_report", interrupted)
        assert main(["predict", str(EXAMPLES / "groove5.toml"), "--out", "r.html"]) == 130
        assert capsys.readouterr().err == "fingerdesign: stopped (Ctrl-C)\n"
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # as it was
        monkeypatch.setattr(cli, "predict_report", lambda *a, **k: (_ for _ in ()).throw(
            fd.DesignError("groove5: a real design error")))  # fmt: skip
        assert main(["predict", str(EXAMPLES / "groove5.toml"), "--out", "r.html"]) == 2
        assert "a real design error" in capsys.readouterr().err
    finally:
        signal.signal(signal.SIGINT, before)


def test_a_ctrl_c_python_ignores_while_a_command_runs_stops_it(capsys, monkeypatch):
    """A real SIGINT whose handler runs inside a weak reference's callback while a command
    runs: Python ignores the KeyboardInterrupt there (it printed "Exception ignored" and
    the command ran on to its end). The command is stopped in the code that runs next:
    one line, status 130, nothing after that point done."""
    import weakref

    from fingerdesign import cli

    done = []

    class Lock:
        pass

    def ctrl_c(ref):
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(1000):  # the handler runs here, inside the callback
            pass

    def interrupted(*args, **kwargs):
        lock = Lock()
        ref = weakref.ref(lock, ctrl_c)  # noqa: F841  (the callback needs it alive)
        del lock  # the callback runs now
        time.sleep(1.0)  # (the signal given back: raised here)
        done.append("the rest of the command")

    before = signal.signal(signal.SIGINT, signal.default_int_handler)  # (see _Signalled)
    try:
        monkeypatch.setattr(cli, "predict_report", interrupted)
        assert main(["predict", str(EXAMPLES / "groove5.toml"), "--out", "r.html"]) == 130
        assert capsys.readouterr().err == "fingerdesign: stopped (Ctrl-C)\n"
        assert done == []
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # as it was
    finally:
        signal.signal(signal.SIGINT, before)


def test_examples_are_listed_and_copied_never_over_a_file(capsys, tmp_path):
    assert main(["examples"]) == 0
    listing = capsys.readouterr().out
    assert all(name in listing for name in fd.examples()) and "schema" in listing
    assert main(["examples", "--to", str(tmp_path / "ex")]) == 0
    copied = sorted(p.name for p in (tmp_path / "ex").iterdir())
    assert copied == sorted([*fd.examples(), "schema.md", "fingersensor"])
    assert fd.load_design(tmp_path / "ex" / "groove5.toml") == fd.load_design(
        fd.example("groove5.toml")
    )
    mine = tmp_path / "ex" / "bump.toml"
    mine.write_text("# my own bump\n")
    capsys.readouterr()
    assert main(["examples", "--to", str(tmp_path / "ex")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bump.toml" in err and "nothing was copied" in err
    assert mine.read_text() == "# my own bump\n"
    with pytest.raises(fd.DesignError, match="not one of the installed examples"):
        fd.example("../pyproject.toml")


def test_a_missing_design_named_as_an_example_says_where_the_example_is(capsys, tmp_path):
    assert main(["predict", str(tmp_path / "groove5.toml"), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "does not exist; the installed example groove5.toml is" in err
    assert str(fd.example("groove5.toml")) in err
