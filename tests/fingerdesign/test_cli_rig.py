"""The rig's commands: sim, scan (and --resume after a kill), process, compare."""

import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import serial

import export
import fingerdesign as fd
import rig
from fingerdesign.cli import main
from tests._cli import CLI
from tests.fingerdesign.test_cli import EXAMPLES
from tests.rig.test_daq import discrete_daq

QUICK = str(EXAMPLES / "quickscan.toml")


def fingerdesign(*args, **kw):
    return subprocess.Popen(
        [*CLI, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


def test_sim_prints_both_ports_and_serves_them():
    p = fingerdesign("sim", "--json", "--speedup", "50", "--seconds", "60")
    try:
        ports = json.loads(p.stdout.readline())
        assert ports["dialect"] == "grbl"
        with serial.Serial(ports["motion_port"], 115200, timeout=0.05) as m:
            d = rig.MotionDriver(m, rig.SoftLimits(), timeout=2.0)
            assert d.connect().startswith("Grbl 1.1")
            d.set_zero(0.0, 0.0, 1.0)  # the virtual finger powers up at the mark
            d.move_to(5.0, 5.0, 1.0)
            assert d.wait_idle().state == "Idle"
        # the controller answers at once; the sensor streams once the world is computed
        assert json.loads(p.stdout.readline()) == {
            "ready": True, "finger": "groove5", "over": "braille 'abc'"}  # fmt: skip
        with serial.Serial(ports["sensor_port"], 500000, timeout=0.05) as s:
            parser = rig.FrameParser()
            frames, deadline = [], time.monotonic() + 10
            while len(frames) < 100 and time.monotonic() < deadline:
                frames += parser.feed(s.read(4096))
            assert parser.rate_hz == 500 and parser.strips == 3 and len(frames) >= 100
    finally:
        p.send_signal(signal.SIGINT)
        p.communicate(timeout=20)
    assert p.returncode == 0


def test_scan_process_compare(tmp_path, capsys):
    out = tmp_path / "scan"
    assert main(["scan", QUICK, "--out", str(out)]) == 0
    said = capsys.readouterr()
    assert "scanned 72 of 72 touches" in said.out
    # up front: how long on the (stock GRBL) board, from the plan; the virtual rig's
    # simulated time takes what this machine takes
    design = fd.load_design(QUICK)
    secs = rig.preflight(fd.plan_for(design, rig.RigSetup()), rig.RigSetup())["seconds"]
    assert re.search(
        rf"scanning 72 of 72 touches into .*: about {secs / 60:.0f} min of the board's time, "
        "on the virtual rig's simulated time",
        said.err,
    ), said.err
    assert main(["process", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["recorded"] == 72 and (out / "touch.png").exists()
    assert json.loads((out / "processed.json").read_text())["recorded"] == 72
    assert main(["compare", str(out), QUICK]) == 0
    line = capsys.readouterr().out
    # The virtual world is a twin (a plate placed off, scattered dots): the prediction as
    # it stands correlates less; the fitted one closely.
    head, fitted = line.splitlines()
    assert head.startswith("correlation 0.")
    assert float(re.match(r"fitted: correlation (\d\.\d+);", fitted)[1]) >= 0.99, fitted
    report = (out / "report.html").read_text()
    assert '<section id="measured">' in report and "72 of 72" in report
    assert json.loads((out / "comparison.json").read_text())["overall_correlation"] > 0.95
    assert main(["compare", str(out), str(EXAMPLES / "bump.toml")]) == 2  # 1 strip, not 3
    assert "holds 3 strip(s); the design 'bump' has membrane.strips=1" in capsys.readouterr().err
    # the same scan again into the same directory is refused, the recording untouched
    before = (out / "samples.bin").stat().st_size
    assert main(["scan", QUICK, "--out", str(out)]) == 2
    assert "already holds a scan: --resume it" in capsys.readouterr().err
    assert (out / "samples.bin").stat().st_size == before


def test_a_killed_scan_resumes_to_the_same_image(tmp_path):
    out = tmp_path / "scan"
    p = fingerdesign("scan", QUICK, "--out", str(out))
    events = out / "events.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None:
        if events.exists() and events.read_text().count('"touch_done"') >= 20:
            break
        time.sleep(0.02)
    p.send_signal(signal.SIGKILL)  # no clean-up at all: the process is gone
    p.communicate(timeout=10)
    done = len(rig.ScanRecord(out).completed())
    assert 15 <= done < 72  # the last touch_done may lack its samples: done again
    r = subprocess.run(
        [sys.executable, "-m", "fingerdesign", "scan", QUICK, "--out", str(out), "--resume"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    assert f"scanned {72 - done} of 72 touches" in r.stdout
    images = rig.process_scan(out)
    assert images.recorded == 72 and images.sessions == 2
    again = tmp_path / "again"
    assert main(["scan", QUICK, "--out", str(again)]) == 0
    a, b = images.main, rig.process_scan(again).main
    live = np.ptp(b, axis=(1, 2)) > 0.01
    assert np.corrcoef(a[live].ravel(), b[live].ravel())[0, 1] > 0.99


def test_ctrl_c_stops_a_scan_in_one_line_and_it_resumes(tmp_path):
    """SIGINT (Ctrl-C) mid-scan: status 130, one line saying how much is recorded and
    how to go on; the recording is intact and --resume finishes it; a resume of the
    finished scan says it is complete."""
    out = tmp_path / "scan"
    p = fingerdesign("scan", QUICK, "--out", str(out))
    events = out / "events.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None:
        if events.exists() and events.read_text().count('"touch_done"') >= 10:
            break
        time.sleep(0.02)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    lines = [ln for ln in err.splitlines() if ln.startswith("fingerdesign:")]
    assert len(lines) == 1 and "Traceback" not in err, err
    done = len(rig.ScanRecord(out).completed())
    assert f"stopped (Ctrl-C): {done} of 72 touches recorded" in lines[0]
    assert "--resume" in lines[0] and 5 <= done < 72
    assert rig.ScanRecord(out).events[-1]["e"] == "stopped"
    cmd = [sys.executable, "-m", "fingerdesign", "scan", QUICK, "--out", str(out), "--resume"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert r.returncode == 0 and f"scanned {72 - done} of 72 touches" in r.stdout, r.stderr
    assert rig.process_scan(out).recorded == 72
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert r.returncode == 0, r.stderr
    assert "is complete (72 of 72 touches): nothing to resume" in r.stdout


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["scan", "nope.toml", "--out", "x"], "design file 'nope.toml' does not exist"),
        (["process", "."], "holds no scan (no scan.json)"),
        (["compare", ".", QUICK], "holds no scan (no scan.json)"),
        (
            [
                "scan",
                QUICK,
                "--out",
                "x",
                "--motion-port",
                "/no/such/tty",
                "--sensor-port",
                "/no/s",
            ],
            "cannot open port '/no/such/tty'",
        ),
        (
            ["scan", QUICK, "--out", "x", "--motion-port", "/no/such/tty", "--sensor-port", "sim"],
            "--sensor-port sim needs --motion-port sim",
        ),
        (["scan", QUICK, "--out", "x", "--resume"], "holds no scan to resume"),
        (["process", ".", "--out", "x"], "--out: for DAQ files, not a scan directory"),
        (["compare", ".", QUICK, "--text", "b"], "--text: for DAQ files, not a scan directory"),
        (["process", "nothing.csv"], "recording 'nothing.csv' does not exist"),
    ],
)
def test_rig_commands_fail_in_one_line(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_a_bad_rig_file_is_named(tmp_path, capsys):
    bad = tmp_path / "rig.toml"
    bad.write_text("[rig]\nfeed = 0\n")
    assert main(["scan", QUICK, "--out", str(tmp_path / "s"), "--rig", str(bad)]) == 2
    assert "rig.feed=0 mm/min must be a number > 0" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_the_sim_can_be_driven_without_pyserial():
    """Any serial program works: here raw bytes on the device, no pyserial."""
    import select
    import termios
    import tty

    p = fingerdesign("sim", "--json", "--seconds", "60")
    try:
        port = json.loads(p.stdout.readline())["motion_port"]
        fd = os.open(port, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(fd)
        attrs = termios.tcgetattr(fd)
        attrs[4] = attrs[5] = termios.B115200  # a terminal program sets its speed
        termios.tcsetattr(fd, termios.TCSANOW, attrs)

        def read_until(token: bytes, buf: bytes = b"") -> bytes:
            deadline = time.monotonic() + 10
            while token not in buf and time.monotonic() < deadline:
                if select.select([fd], [], [], 0.1)[0]:
                    buf += os.read(fd, 256)
            return buf

        assert b"Grbl 1.1" in read_until(b"Grbl")
        os.write(fd, b"$X\n")
        assert b"ok" in read_until(b"ok")
        os.write(fd, b"?")
        assert b"<Idle|MPos:" in read_until(b">")
        os.close(fd)
    finally:
        p.send_signal(signal.SIGINT)
        p.communicate(timeout=20)


def test_a_daq_recording_is_compared_with_the_prediction(tmp_path, capsys):
    """A DAQ file of the SI's rig whose touches carry 15 x the predicted strain of the
    quickscan window, with the plate 0.5 mm right of the design's: compared at the
    plate given, it matches; at the design's, the alignment finds the 0.5 mm."""
    from fingerdesign._predict import scan_image
    from fingerdesign._records import braille_plate
    from tests.rig.test_daq import discrete_daq

    design = fd.load_design(QUICK)
    finger = fd.build(design)
    s = design.scan
    lay = dict(nx=s.nx, ny=s.ny, origin=s.origin, period=200, row_delay=30, skip=5, offset=50)
    strain = scan_image(design, finger, braille_plate(design, "abc", (5.375, 9.6)))
    path = tmp_path / "si.csv"
    discrete_daq(path, rig.DAQLayout(**lay), 15.0 * strain)
    toml = tmp_path / "layout.toml"
    toml.write_text(
        "[daq]\n" + "".join(f"{k} = {list(v) if k == 'origin' else v}\n" for k, v in lay.items())
    )
    argv = ["compare", str(path), QUICK, "--layout", str(toml)]
    assert main([*argv, "--plate-origin", "5.375,9.6", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["overall_correlation"] > 0.999 and abs(got["shift_mm"][0]) < 0.01
    # (the 25 Hz low-pass rounds each touch's step a little: one factor for all)
    assert all(v is None or abs(v / 15.0 - 1) < 0.1 for v in got["scale"])
    assert (tmp_path / "si-images" / "report.html").exists()
    assert main([*argv, "--json"]) == 0  # the design's plate origin, 0.5 mm left
    off = json.loads(capsys.readouterr().out)
    assert abs(off["shift_mm"][0] - 0.5) < 0.05  # x first
    # a design with another strip count is refused in one line
    bump = str(EXAMPLES / "bump.toml")
    assert main(["compare", str(path), bump, "--layout", str(toml)]) == 2
    assert "si.csv holds 3 strip(s); the design 'bump' has membrane.strips=1" in (
        capsys.readouterr().err
    )


def test_a_dry_run_checks_the_plan_and_opens_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    g5 = str(EXAMPLES / "groove5.toml")
    assert main(["scan", g5, "--dry-run"]) == 0
    said = capsys.readouterr().out
    assert said.startswith("1650 touches within x 0..32.5, y 0..12, z -0.5..1 mm")
    assert "0.15 mm above the z floor" in said and "about 6.7 h on a real rig" in said
    assert re.search(r"a recording of about 3\d\d MB \(1.2e\+07 samples at 500 Hz\) and "
                     r"about [\d.]+ MB of memory to process it", said), said  # fmt: skip
    assert main(["scan", g5, "--dry-run", "--json"]) == 0
    pre = json.loads(capsys.readouterr().out)
    assert pre == rig.preflight(fd.plan_for(fd.load_design(g5), rig.RigSetup()), rig.RigSetup())
    deep = tmp_path / "deep.toml"
    deep.write_text("[scan]\ntouch_depth = 0.7\n")
    assert main(["scan", str(deep), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "z=-0.7 mm is below the floor z_floor=-0.65 mm" in err
    assert main(["scan", g5]) == 2  # a real scan needs its directory
    assert "--out DIR is needed" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [deep]


def test_fingerdesign_process_takes_a_daq_file(tmp_path, capsys):
    layout = rig.DAQLayout(nx=5, ny=3, period=60, row_delay=40, skip=9, offset=50)
    image = np.random.default_rng(2).uniform(0.0, 0.2, (3, 3, 5))
    path = tmp_path / "scan.csv"
    discrete_daq(path, layout, image)
    toml = tmp_path / "layout.toml"
    toml.write_text("[daq]\nnx = 5\nny = 3\nperiod = 60\nrow_delay = 40\nskip = 9\noffset = 50\n")
    assert main(["process", str(path), "--layout", str(toml), "--cutoff", "0", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    out = tmp_path / "scan-images"
    assert sorted(p.name for p in out.iterdir()) == ["images.npz", "processed.json", "touch.png"]
    assert summary == json.loads((out / "processed.json").read_text())
    want = {
        "kind": "discrete",
        "expected": 15,
        "recorded": 15,
        "missing": [],
        "sessions": 1,
        "baseline": "global",
        "gaps": {},
        "extent_mm": [0.0, 2.0, 0.0, 1.0],
        "pitch_mm": 0.5,
    }
    assert {k: summary[k] for k in want} == want
    assert summary["max_dR_R"] == {"touch": pytest.approx(image.max(), abs=2e-6)}
    np.testing.assert_allclose(np.load(out / "images.npz")["touch"], image, atol=2e-6)
    # Expected errors: one line, status 2, nothing written.
    toml.write_text("[daq]\nnx = 5\nperiods = 60\n")
    assert main(["process", str(path), "--layout", str(toml), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown key(s) periods" in err
    assert not (tmp_path / "x").exists()
    assert main(["process", str(path), "--out", str(tmp_path / "y")]) == 2
    assert "holds" in capsys.readouterr().err and not (tmp_path / "y").exists()
    assert main(["process", str(tmp_path / "nothing")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_processing_a_recording_never_writes_over_it(tmp_path):
    """fd.process_recording protects the DAQ recording it reads (named as one of its
    outputs, or beside them as a temporary file's name), whatever protect says."""
    layout = rig.DAQLayout(nx=2, ny=1, period=2, skip=0, offset=3, baseline_samples=2)
    for name in ("images.npz", "processed.json.tmp"):
        out = tmp_path / name.split(".")[0]
        out.mkdir()
        src = out / name
        src.write_bytes(b"0,1,2,3\n" * 10)
        with pytest.raises(export.WriteError, match=r"it is the DAQ recording"):
            fd.process_recording(src, out, layout)
        assert src.read_bytes() == b"0,1,2,3\n" * 10 and sorted(out.iterdir()) == [src]
