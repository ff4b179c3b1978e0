"""Scans on the virtual rig end to end: recording, faults, resume, processing.

Everything runs through real pseudo-terminals and pyserial: the virtual GRBL
controller and the virtual sensor share a simulated clock (speed-up 50). The strain
the sensor feels is a synthetic field (dots under three strips), so the rig is tested
without CAD or the contact model; fingerdesign's scans of a real design, and their
comparison with its prediction, are tested beside fingerdesign.
"""

import itertools
import json
import os
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rig

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SETUP = rig.RigSetup(poll=0.002, timeout=0.5)  # faults are found fast; the sim is quick
G1 = re.compile(r"G1 ?X(?P<x>[-\d.]+) ?Y(?P<y>[-\d.]+) ?Z(?P<z>[-\d.]+)")
#: a 12 x 6 window of touches, 0.5 mm apart (72 touches; a few seconds at the speed-up)
PLAN = rig.DiscretePlan(
    origin=(8.0, 5.0), pitch=0.5, nx=12, ny=6, touch_depth=0.5, dwell=0.5, period=0.0
)


class Dots:
    """A strain field: round dots on a plate under three strips 2 mm apart (strip k
    over y + offsets[k]), each a Gaussian bump of strain that grows with the depth the
    finger presses, none above the plate. Called as the virtual sensor calls it."""

    def __init__(self, dots=((9.0, 5.5), (11.5, 7.0), (12.5, 3.5), (10.0, 9.0), (8.5, 8.0)),
                 peak=(0.03, 0.02, 0.025, 0.015, 0.01), sigma=0.4,
                 offsets=(-2.0, 0.0, 2.0)):  # fmt: skip
        self.dots, self.peak, self.sigma = np.array(dots), np.array(peak), sigma
        self.offsets = np.array(offsets)

    def __call__(self, x, y, depth):
        x, y = np.asarray(x, dtype=float)[:, None, None], np.asarray(y, dtype=float)
        dy = y[:, None, None] + self.offsets[None, :, None] - self.dots[None, None, :, 1]
        r2 = (x - self.dots[None, None, :, 0]) ** 2 + dy**2
        bump = (self.peak * np.exp(-r2 / (2 * self.sigma**2))).sum(axis=2)
        press = np.clip(np.asarray(depth, dtype=float) / 0.5, 0.0, None)[:, None]
        return press * bump

    def image(self, plan) -> np.ndarray:
        """The strain at the plan's touch depth over its pixels: (strips, ny, nx)."""
        g = plan.grid
        xs = g.origin[0] + g.pitch * np.arange(g.nx)
        ys = g.origin[1] + g.pitch * np.arange(g.ny)
        xx, yy = np.meshgrid(xs, ys)
        v = self(xx.ravel(), yy.ravel(), np.full(xx.size, plan.touch_depth))
        return v.T.reshape(-1, g.ny, g.nx)


def virtual_rig(field, speedup=50.0, faults=None, **board):
    """A stock GRBL rig (``board``: its dialect, settings, work offset) whose sensor
    feels ``field``, powered up with the finger at the mark (0, 0, 1)."""
    sensor = rig.VirtualSensor(field, rig.SensorModel(), faults=faults)
    return rig.VirtualController(
        speedup=speedup, faults=faults, sensor=sensor, start=(0.0, 0.0, 1.0), **board
    )


@pytest.fixture(scope="module")
def world():
    return PLAN, Dots()


def scan(world, out, faults=None, resume=False, setup=SETUP, sim=None, rezero=None):
    """One session on a fresh virtual rig (or on ``sim``); returns (summary or the error,
    the lines the board took in this session). A fresh virtual rig powers up with the
    finger at the mark, so its owner may say so on a resume (``rezero``). The progress
    it reports counts every touch once, in order, from those recorded before."""
    plan, field = world
    calls = []
    own = sim is None
    if own:
        sim = virtual_rig(field, faults=faults).start()
    before = len(sim.lines)
    try:
        res = rig.run_scan(
            plan,
            out,
            sim.port,
            sim.sensor.port,
            setup=setup,
            resume=resume,
            about={"plate": "five synthetic dots"},
            rezero=resume and own if rezero is None else rezero,
            progress=lambda done, total: calls.append((done, total)),
        )
    except rig.ScanStopped as err:
        res = err
    finally:
        if own:
            sim.stop()
    if calls:
        first, total = calls[0]
        assert calls == [(k, total) for k in range(first, first + len(calls))]
    if isinstance(res, dict):
        assert calls[-1] == (res["total"], res["total"])
    return res, list(sim.lines[before:])


def assert_within_limits(lines, limits=SETUP.limits):
    """Every move the controller received lies inside the host's soft limits."""
    moves = [G1.search(v) for v in lines]
    pts = np.array([[float(m["x"]), float(m["y"]), float(m["z"])] for m in moves if m])
    assert len(pts) > 0
    assert (pts[:, 0] >= limits.x[0]).all() and (pts[:, 0] <= limits.x[1]).all()
    assert (pts[:, 1] >= limits.y[0]).all() and (pts[:, 1] <= limits.y[1]).all()
    assert (pts[:, 2] >= limits.z_floor).all() and (pts[:, 2] <= limits.z[1]).all()


def corr(a, b):
    ok = np.isfinite(a) & np.isfinite(b) & (np.ptp(b, axis=(1, 2)) > 0)[:, None, None]
    return np.corrcoef(a[ok], b[ok])[0, 1]


def each_touch_once(path):
    """Every touch recorded completely exactly once (0..71); a touch is done again only
    when its first recording is incomplete (its samples end before its end)."""
    rec = rig.ScanRecord(path)
    assert [t.index for t in rec.touches()] == list(range(72)), "a touch was lost"
    done = [e["i"] for e in rec.events if e["e"] == "touch_done"]
    for i in {i for i in done if done.count(i) > 1}:
        first = next(e for e in rec.events if e["e"] == "touch_done" and e["i"] == i)
        assert rec.last_sample_time(first["s"]) < first["t"], f"touch {i} was done twice"


@pytest.fixture(scope="module")
def clean(world, tmp_path_factory):
    out = tmp_path_factory.mktemp("clean") / "scan"
    res, lines = scan(world, out)
    assert isinstance(res, dict), res
    assert_within_limits(lines)
    # no move goes where the finger already is (each would cost a round trip): to the
    # origin, then per touch down, up and on
    moves = [G1.search(v).groups() for v in lines if G1.search(v)]
    assert len(moves) == 3 * 72 and all(a != b for a, b in itertools.pairwise(moves))
    return out, rig.process_scan(out)


def test_a_small_scan_images_the_strain_it_felt(world, clean):
    out, images = clean
    plan, field = world
    assert images.recorded == images.expected == 72 and images.missing == []
    each_touch_once(out)
    truth = field.image(plan)
    # What separates the image from the strain field is the sensor: 10-bit steps and
    # 2 mV noise (~0.2 % dR/R against peaks of ~50 %), viscoelastic overshoot and
    # residue (a touch ends ~0.5 s after the previous one: ~1 % of its peak remains)
    # and conditioning. That leaves a correlation above 0.99. A segmentation one touch
    # off correlates ~0.7 (a dot is two pixels wide), a flipped image lower, so 0.95
    # separates a working pipeline from a broken one.
    assert corr(images.main, truth) > 0.95
    for wrong in (np.roll(images.main, 1, axis=2), images.main[:, ::-1], images.main[:, :, ::-1]):
        assert corr(wrong, truth) < 0.9
    # each strip's dR/R is the gauge factor times its strain, times the rise's
    # overshoot over what remains at a quick touch's peak
    m = rig.SensorModel()
    gain = np.nanmax(images.main, axis=(1, 2)) / truth.max(axis=(1, 2))
    assert np.all(np.abs(gain / (m.gauge_factor * m.peak_gain) - 1) < 0.15), gain
    peaks = [np.unravel_index(np.nanargmax(v), v.shape) for v in images.main]
    assert peaks == [np.unravel_index(np.argmax(v), v.shape) for v in truth]


def test_the_recording_is_what_the_docs_say(clean):
    out, _ = clean
    head = json.loads((out / "scan.json").read_text())
    assert head["format"] == "fingerdesign-scan 1"
    assert head["sensor"] == {"strips": 3, "rate_hz": 500}
    assert head["plan"]["kind"] == "discrete" and head["plan"]["nx"] == 12
    assert head["setup"]["limits"]["z_floor"] == -0.65
    events = [json.loads(v) for v in (out / "events.jsonl").read_text().splitlines()]
    kinds = [e["e"] for e in events]
    assert kinds[0] == "session" and kinds[-1] == "finished"
    # the virtual rig runs on simulated time, shared by its sensor and the host's events:
    # the session keeps where the sensor's clock starts on it (its header says), so that
    # the samples are placed exactly, not by a fit of their arrivals
    assert "timescale" not in events[0] and events[0]["sensor_epoch"] == pytest.approx(0.3)
    assert rig.ScanRecord(out).epoch(1) == events[0]["sensor_epoch"]
    assert "timescale=" not in rig.encode_header(1, 500, 3)  # hardware's does not say
    assert "epoch_us=" not in rig.encode_header(1, 500, 3)
    assert kinds.index("baseline_done") < kinds.index("touch_start")
    moves = [e for e in events if e["e"] == "move"]
    assert all(e["sent"] <= e["t"] for e in moves)
    assert all(a["t"] <= b["t"] for a, b in itertools.pairwise(events))
    rec = rig.ScanRecord(out)
    s = rec.samples
    assert s.dtype.itemsize == 28 and (np.diff(s["seq"].astype(int)) == 1).all()
    assert (np.diff(s["t_us"].astype(int)) == 2000).all()  # 500 Hz, nothing dropped
    # a touch is the descent, the dwell and the lift, accelerating as stock GRBL does,
    # and the driver's look that the board is idle (its poll): on the board's clock,
    # which stands still while the host works, every touch as long as the next
    p = rig.DiscretePlan(nx=1, ny=1, period=0.0, touch_depth=0.5, clearance=1.0)
    down = rig._kinematics.path_time(rig._kinematics.Machine(), (0, 0, 1), [((0, 0, -0.5), 500)])
    expect = (2 * down + p.dwell) * 500
    lengths = [t.stop - t.start for t in rec.touches()]
    assert expect - 1 <= min(lengths) and max(lengths) <= expect + 5 and np.ptp(lengths) <= 1


def test_the_clock_fit_is_the_lower_envelope_of_arrivals():
    rng = np.random.default_rng(1)
    t = np.arange(0, 10_000_000, 2000, dtype=float)  # the board's micros()
    true = 3.0 + t * 0.05e-6  # speed-up 20
    host = true + rng.exponential(0.003, t.size) + (rng.random(t.size) < 0.01) * 0.2
    a, b = rig.scan._record._lower_line(t, host)
    assert np.abs(a * t + b - true).max() < 1e-3
    assert (host >= a * t + b - 1e-9).all()


def test_the_clock_fit_is_not_tilted_by_a_backlog_that_drains_slowly():
    """A slow start (a busy host, a cold process) leaves a backlog that the reader
    drains over more than half the session; after it, samples arrive on time. The
    clock is the line the on-time samples hug, not the chord under the least area."""
    t = np.arange(0, 600e6, 2000.0)  # 600 s of the sensor's clock at 500 Hz
    true = 5.0 + t / 50e6  # a sensor 50 times faster than the host's clock
    backlog = np.clip(1.8 * (1 - t / 330e6), 0.0, None)  # 1.8 s late, drained by 55 %
    host = true + backlog + np.random.default_rng(3).exponential(0.002, t.size)
    a, b = rig.scan._record._lower_line(*rig.scan._record._block_minima(t, host, 15, 1 / 50e6))
    assert abs(a * 50e6 - 1) < 1e-3 and np.abs(a * t + b - true).max() < 0.005
    assert (host >= a * t + b - 1e-9).all()
    # a reader behind all session, on time only at the end (a cold process): no stretch
    # of the hull has the clock's rate, which the sensor's header gives (its timescale)
    late = host + np.clip(0.6 * (1 - t / 600e6), 0.0, None)
    pts = rig.scan._record._block_minima(t, late, 15, 1 / 50e6)
    a, b = rig.scan._record._lower_line(*pts, rate=1 / 50e6)
    assert a * 50e6 == 1 and np.abs(a * t + b - true).max() < 0.005
    a, _ = rig.scan._record._lower_line(*pts)  # without it: the drain's chord
    assert abs(a * 50e6 - 1) > 0.02


def test_a_stated_rate_fixes_the_clock_when_only_the_first_samples_are_on_time():
    """A starved host (its process stopped for 0.15 s in every 0.4 s, as a shared CI
    machine did) let the reader fall behind a few seconds in and stay behind, 1.5-2.9 s
    late, to the session's end: the hull's chord from the first samples to the last
    passed for a clock 1.2 % slow (every touch's window a touch off, the image's
    correlation 0.36). The virtual sensor states its rate; that line under every
    arrival is the clock."""
    rng = np.random.default_rng(5)
    t = np.arange(0, 810e6, 2000.0)  # 810 s of the sensor's clock (16 s of the host's)
    true = 2.0 + t / 50e6
    # on time for the first 0.4 s (latency ~10 ms: chunks), then behind as measured
    behind = np.interp(t, [0, 20e6, 25e6, 500e6, 700e6, 810e6], [0, 0, 0.16, 2.9, 2.0, 1.5])
    host = true + behind + rng.exponential(0.01, t.size)
    a, b = rig.scan._record.session_clock(t, host, timescale=50.0)
    assert a * 50e6 == 1 and np.abs(a * t + b - true).max() < 0.001
    assert (host >= a * t + b - 1e-9).all()
    a, _ = rig.scan._record.session_clock(t, host)  # a board that does not say: the chord
    assert abs(a * 50e6 - 1) > 0.005


def test_the_clock_fit_is_not_fooled_by_chunked_arrivals():
    """Frames come in chunks sharing one arrival time: points at a stride that is a
    multiple of the chunk are all a chunk's first; the block minima are not."""
    n = 200_000
    t = np.arange(n) * 2000.0
    true = 7.0 + t * 1e-6
    chunk = np.arange(n) // 10
    host = true[np.minimum(chunk * 10 + 9, n - 1)] + 0.001
    a, b = rig.scan._record._lower_line(*rig.scan._record._block_minima(t, host, 100, 1e-6))
    assert np.abs(a * t + b - true).max() < 1.5e-3
    a, b = rig.scan._record._lower_line(t[::100], host[::100])  # what a stride gives
    assert np.abs(a * t + b - true).max() > 0.015


@pytest.mark.parametrize(
    ("faults", "retried"),
    [
        (rig.Faults(drop_reply_every=97), True),
        (rig.Faults(garble_reply_every=89), True),
        (rig.Faults(delay_s=0.005), False),
        (rig.Faults(drop_frame_every=250, garble_frame_every=377), False),  # 0.7 % lost
    ],
    ids=["dropped-replies", "garbled-replies", "delays", "sensor-frames"],
)
def test_a_scan_recovers_from(world, clean, tmp_path, faults, retried):
    # a short timeout finds a lost reply fast; where none is lost, a long one keeps a
    # busy machine from looking like one that loses replies
    setup = SETUP if retried else rig.RigSetup(poll=0.01, timeout=3.0)
    res, lines = scan(world, tmp_path / "s", faults=faults, setup=setup)
    assert isinstance(res, dict), res
    assert_within_limits(lines)
    each_touch_once(tmp_path / "s")
    rec = rig.ScanRecord(tmp_path / "s")
    assert any(e["e"] == "retry" for e in rec.events) == retried
    if faults.drop_frame_every:
        assert res["sensor"]["dropped"] > 0 and res["sensor"]["corrupted"] > 0
        # under rig.max_lost (1 %) the scan goes on; the touches that lost frames are
        # refused by the processing, or imaged and listed when allowed
        with pytest.raises(rig.RecordError, match=r"touches lost sensor frames while recorded"):
            rig.process_scan(tmp_path / "s")
        images = rig.process_scan(tmp_path / "s", allow_gaps=True)
        assert images.gaps and all(g > 0 for g in images.gaps.values())
        assert corr(images.main, clean[1].main) > 0.99
        return
    assert rig.process_scan(tmp_path / "s").gaps == {}
    assert corr(rig.process_scan(tmp_path / "s").main, clean[1].main) > 0.99


def test_a_sensor_that_loses_too_many_frames_stops_the_scan(world, tmp_path):
    out = tmp_path / "s"
    err, _ = scan(world, out, faults=rig.Faults(drop_frame_every=20))  # 5 % lost
    assert isinstance(err, rig.ScanStopped) and "--resume" in str(err)
    assert re.search(r"the sensor lost \d+ of \d+ frames \(5(\.\d)? %\), more than "
                     r"rig.max_lost=1 %", str(err)), err  # fmt: skip
    setup = rig.RigSetup(poll=0.01, timeout=0.5, max_lost=0.1)  # a bench that accepts 10 %
    res, _ = scan(world, tmp_path / "t", faults=rig.Faults(drop_frame_every=20), setup=setup)
    assert isinstance(res, dict) and res["done_now"] == 72
    with pytest.raises(rig.PlanError, match=r"rig.max_lost=1.5 must be a fraction"):
        rig.RigSetup(max_lost=1.5)


@pytest.mark.parametrize(
    ("faults", "why"),
    [
        (rig.Faults(alarm_after_lines=150), "ALARM:1: a hard limit was triggered"),
        (rig.Faults(disconnect_after_lines=200), "the serial connection was lost"),
        (rig.Faults(sensor_disconnect_after_s=20.0), "the sensor stream stopped"),
    ],
    ids=["alarm", "motion-disconnect", "sensor-disconnect"],
)
def test_a_scan_stops_cleanly_and_resumes_to_the_same_image(world, clean, tmp_path, faults, why):
    out = tmp_path / "s"
    err, lines = scan(world, out, faults=faults)
    assert isinstance(err, rig.ScanStopped)
    assert why in str(err) and "--resume" in str(err) and "recorded in" in str(err)
    assert_within_limits(lines)
    rec = rig.ScanRecord(out)
    assert rec.events[-1]["e"] == "stopped"
    stopped_after = len(rec.completed())
    assert 0 < stopped_after < 72
    res, lines = scan(world, out, resume=True)
    assert isinstance(res, dict), res
    assert res["done_now"] == 72 - stopped_after and res["sessions"] == 2
    assert_within_limits(lines)
    each_touch_once(out)
    images = rig.process_scan(out)
    assert images.recorded == 72 and images.sessions == 2
    assert corr(images.main, clean[1].main) > 0.99


def test_resume_refuses_what_it_cannot_continue(world, clean, tmp_path):
    out, _ = clean
    with pytest.raises(rig.RecordError, match="already holds a scan: --resume it"):
        rig.run_scan(PLAN, out, "/dev/null", "/dev/null", setup=SETUP)
    with pytest.raises(rig.RecordError, match="holds no scan to resume"):
        rig.run_scan(PLAN, tmp_path, "/dev/null", "/dev/null", SETUP, resume=True)
    other = rig.DiscretePlan(origin=(8.0, 5.0), nx=11, ny=6)
    with pytest.raises(rig.RecordError, match="a different plan"):
        rig.run_scan(other, out, "/dev/null", "/dev/null", setup=SETUP, resume=True)


def test_a_sensor_that_never_speaks_leaves_nothing_behind(world, tmp_path):
    out = tmp_path / "s"
    with rig.VirtualController(speedup=50) as motion, rig.VirtualController() as mute:
        # the "sensor" is another GRBL board: a banner, never a sensor header
        with pytest.raises(rig.ScanStopped, match=r"did not start .*no header from the sensor"):
            rig.run_scan(PLAN, out, motion.port, mute.port, setup=SETUP)
    assert sorted(p.name for p in out.iterdir()) == []
    res, _ = scan(world, out)  # and a scan into it starts afresh
    assert isinstance(res, dict) and res["sessions"] == 1


def test_a_sensor_of_another_protocol_version_is_refused_before_anything_moves(world, tmp_path):
    sim = virtual_rig(world[1])
    sim.sensor.protocol = 2
    sim.start()
    try:
        res, lines = scan(world, tmp_path / "s", sim=sim)
    finally:
        sim.stop()
    assert isinstance(res, rig.ScanStopped)
    assert "the sensor speaks protocol version 2; this rig reads version 1" in str(res)
    assert not [ln for ln in lines if ln.startswith(("G0", "G1", "$J"))]
    assert list((tmp_path / "s").iterdir()) == []


def test_a_plan_past_the_limits_is_refused_before_any_port_opens(tmp_path):
    deep = replace(PLAN, touch_depth=0.7)  # below z_floor
    with pytest.raises(rig.SoftLimitError, match=r"z=-0.7 mm is below the floor"):
        rig.run_scan(deep, tmp_path / "s", "/no/such/port", "/no/such/port", setup=SETUP)
    assert not (tmp_path / "s").exists()


def test_torn_tails_are_ignored_and_trimmed(clean, tmp_path):
    import shutil

    out = tmp_path / "s"
    shutil.copytree(clean[0], out)
    n = len(rig.ScanRecord(out).samples)
    with (out / "events.jsonl").open("a") as fh:
        fh.write('{"e":"touch_start","t":1e9,"s":1,"i"')  # a kill mid-line
    with (out / "samples.bin").open("ab") as fh:
        fh.write(b"\x01" * 11)  # and mid-record
    rec = rig.ScanRecord(out)
    assert len(rec.samples) == n and len(rec.touches()) == 72
    size = (out / "events.jsonl").stat().st_size
    w = rig.scan._record.ScanWriter(out, 3)  # a resume trims the torn line and record first
    w.session = 2
    w.event("session", todo=0)
    w.close()
    assert (out / "samples.bin").stat().st_size == n * 28
    text = (out / "events.jsonl").read_text()
    assert len(text.encode()) == size - len('{"e":"touch_start","t":1e9,"s":1,"i"') + len(
        text.splitlines()[-1] + "\n"
    )
    assert rig.ScanRecord(out).events[-1]["e"] == "session"  # the new session's first event


def test_no_sample_reaches_the_disk_before_its_session_is_announced(tmp_path):
    """The recorder writes from the sensor's header on, the session event comes a moment
    later: a kill between them left samples of a session no event announced, and the
    whole recording could no longer be read or resumed. Held back until the event."""
    from rig.scan._record import ScanWriter, sample_dtype

    w = ScanWriter(tmp_path, 3)
    w.session = 1
    rec = np.zeros(5, dtype=sample_dtype(3))
    rec["session"], rec["seq"], rec["t_us"] = 1, np.arange(5), np.arange(5) * 2000
    w.samples(rec[:3])
    assert (tmp_path / "samples.bin").stat().st_size == 0  # (a kill now: nothing of it)
    w.event("session")
    w.samples(rec[3:])
    w.close()
    got = np.fromfile(tmp_path / "samples.bin", dtype=sample_dtype(3))
    np.testing.assert_array_equal(got, rec)
    w = ScanWriter(tmp_path, 3)  # a session that never gets announced writes nothing
    w.session = 2
    w.samples(rec)
    w.close()
    assert (tmp_path / "samples.bin").stat().st_size == rec.nbytes


def test_samples_no_event_announces_are_refused_and_a_resume_writes_nothing(clean, tmp_path):
    """Events cut to nothing (or a session number at the 16 bits' end): refused in one
    line, the recording as it was; a resume appended a second session 1 and lost both."""
    import shutil

    out = tmp_path / "s"
    shutil.copytree(clean[0], out)
    (out / "events.jsonl").write_text("")
    before = (out / "samples.bin").read_bytes()
    said = r"record 0 \(byte 0\) is of session 1, which no 'session' event in events.jsonl"
    with pytest.raises(rig.RecordError, match=said):
        rig.ScanRecord(out)
    with pytest.raises(rig.RecordError, match=said):
        rig.run_scan(PLAN, out, "/no/such/port", "/no/such/port", SETUP, resume=True)
    assert (out / "samples.bin").read_bytes() == before
    shutil.rmtree(out)
    shutil.copytree(clean[0], out)
    with (out / "events.jsonl").open("a") as fh:
        fh.write('{"e":"note","t":20.0,"s":65535}\n')
    events = (out / "events.jsonl").read_bytes()
    with pytest.raises(rig.RecordError, match="holds sessions up to 65535, the most a"):
        rig.run_scan(PLAN, out, "/no/such/port", "/no/such/port", SETUP, resume=True)
    assert (out / "events.jsonl").read_bytes() == events


def test_one_writer_per_scan_directory(world, clean, tmp_path):
    """A second scan or resume into a directory being written is refused, naming the
    holder; the first goes on undisturbed; the lock dies with its holder."""
    import shutil
    import subprocess
    import sys

    out, fresh = tmp_path / "s", tmp_path / "fresh"
    shutil.copytree(clean[0], out)
    before = (out / "samples.bin").stat().st_size
    hold = (
        "import sys, time, rig; k = rig.ScanLock(sys.argv[1]).acquire(); "
        "print('locked', flush=True); time.sleep(60)"
    )
    holders = [
        subprocess.Popen([sys.executable, "-c", hold, str(d)], stdout=subprocess.PIPE, text=True)
        for d in (out, fresh)
    ]
    try:
        for h, d, resume in zip(holders, (out, fresh), (True, False), strict=True):
            assert h.stdout.readline() == "locked\n"
            with pytest.raises(rig.RecordError, match=r"is being written by another scan \(pid "
                               rf"{h.pid}, since .*\): wait for it"):  # fmt: skip
                scan(world, d, resume=resume)
        assert (out / "samples.bin").stat().st_size == before
        assert sorted(p.name for p in fresh.iterdir()) == ["lock"]
    finally:
        for h in holders:
            h.kill()
            h.wait()
            h.stdout.close()
    assert (out / "lock").exists()  # a killed holder leaves its file, but not its lock
    res, _ = scan(world, out, resume=True)
    assert isinstance(res, dict) and res["done_now"] == 0
    assert not (out / "lock").exists()  # a session that ends removes its lock file


def test_processing_options(clean):
    out, glob = clean
    per = rig.process_scan(out, baseline="per_touch")
    # the same dots either way; the baselines differ by the sensor's drift and noise
    # around each touch, whose timing the host's polling moves (0.979 seen under load)
    assert corr(per.main, glob.main) > 0.95
    smooth = rig.process_scan(out, sigma=1.0)
    assert np.nanmax(smooth.main) < np.nanmax(glob.main)
    raw = rig.process_scan(out, cutoff_hz=None)
    assert np.nanmax(raw.main) >= np.nanmax(glob.main) * 0.95
    with pytest.raises(rig.PlanError, match=r"cutoff_hz=300 Hz must be at least .* below 250 Hz"):
        rig.process_scan(out, cutoff_hz=300)
    with pytest.raises(rig.PlanError, match="baseline='median'"):
        rig.process_scan(out, baseline="median")
    # the divider's values: 0, NaN or negative made every pixel NaN, returned as an image
    for kw, said in (
        ({"r_ref": 0.0}, "r_ref=0.0 kOhm"),
        ({"v_supply": float("nan")}, "v_supply=nan V"),
        ({"r_ref": -30}, "r_ref=-30 kOhm"),
        ({"v_supply": True}, "v_supply=True V"),
    ):
        with pytest.raises(rig.PlanError, match=f"^{said} must be a finite number > 0$"):
            rig.process_scan(out, **kw)
    assert np.array_equal(rig.process_scan(out, r_ref=np.int64(30)).main, glob.main)
    files = rig.write_images(glob, out)
    png = (out / "touch.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(files) == 2
    assert sorted(np.load(out / "images.npz").files) == ["extent", "pitch", "touch"]


def test_images_and_headers_are_written_whole_under_names_of_their_own(tmp_path):
    """rig's writes go to a temporary file of their own beside the target (before: a
    fixed NAME.tmp, which two writers of one directory shared), renamed at the end; a
    failure leaves the old file and no temporary one; a file replaced keeps its mode; a
    link is written through."""
    from rig._files import atomic_write

    target = tmp_path / "touch.png"
    target.write_bytes(b"old")
    target.chmod(0o640)
    seen = []
    atomic_write(target, b"new", before=seen.append)
    assert target.read_bytes() == b"new" and (target.stat().st_mode & 0o777) == 0o640
    assert seen[0].parent == tmp_path and seen[0].name != "touch.png.tmp"

    def fail(tmp):
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(target, b"lost", before=fail)
    assert target.read_bytes() == b"new" and sorted(os.listdir(tmp_path)) == ["touch.png"]
    # two writes of one file at once (one inside the other's): each its own temporary
    # file, the last renamed wins, none left over (a shared NAME.tmp: the outer write's
    # rename would find the inner's file, or nothing)
    atomic_write(target, b"outer", before=lambda tmp: atomic_write(target, b"inner"))
    assert target.read_bytes() == b"outer" and sorted(os.listdir(tmp_path)) == ["touch.png"]
    # a link is written through (its target updated, the link kept)
    (tmp_path / "real.toml").write_bytes(b"old")
    (tmp_path / "rig.toml").symlink_to(tmp_path / "real.toml")
    atomic_write(tmp_path / "rig.toml", b"new")
    assert (tmp_path / "rig.toml").is_symlink()
    assert (tmp_path / "real.toml").read_bytes() == b"new"
    for name in ("real.toml", "rig.toml"):
        (tmp_path / name).unlink()
    img = rig.ScanImages(
        rig.ScanKind.DISCRETE, {"touch": np.zeros((3, 2, 4))},
        extent=(0.0, 1.5, 0.0, 0.5), pitch=0.5, expected=8, recorded=8,
    )  # fmt: skip
    rig.write_images(img, tmp_path)
    assert sorted(os.listdir(tmp_path)) == ["images.npz", "touch.png"]


def test_a_continuous_scan_gives_forward_and_backward_images(world, tmp_path):
    setup = rig.RigSetup(poll=0.01, timeout=0.5, sweep_feed=120.0)
    plan = rig.ContinuousPlan(
        origin=PLAN.origin, pitch=PLAN.pitch, length=5.5, lines_count=6, touch_depth=0.5,
        feed=setup.sweep_feed,
    )  # fmt: skip
    out = tmp_path / "c"
    # a sweep's ends are timed by the host's polling (10 ms, real): at a tenth of the
    # usual speed-up that is a tenth of the simulated smear, and a loaded machine's
    # jitter with it
    with virtual_rig(world[1], speedup=10.0) as sim:
        summary = rig.run_scan(plan, out, sim.port, sim.sensor.port, setup=setup)
    assert summary["kind"] == "continuous" and summary["total"] == 6
    images = rig.process_scan(out)
    fwd, back = images.images["forward"], images.images["backward"]
    assert fwd.shape == back.shape == (3, 6, 12) and images.main is fwd
    truth = world[1].image(PLAN)  # the same pixels

    # a sweep smears the response along its direction (rise and decay), so forward
    # and backward images lag in opposite directions, by up to a pixel along x
    def lagged(a, b, s):
        n = a.shape[2]
        return corr(a[:, :, max(0, s) : n + min(0, s)], b[:, :, max(0, -s) : n + min(0, -s)])

    for img in (fwd, back):
        assert max(lagged(img, truth, s) for s in (-1, 0, 1)) > 0.88


def test_a_marlin_printer_scans_the_same(world, clean, tmp_path):
    # Marlin's z is slow (M203 Z5: 300 mm/min): a faster feed would be refused
    setup = rig.RigSetup(poll=0.01, timeout=3.0, dialect="marlin", feed=300.0)
    with virtual_rig(world[1], dialect="marlin") as sim:
        summary = rig.run_scan(
            replace(PLAN, feed=300.0), tmp_path / "m", sim.port, sim.sensor.port, setup=setup
        )
    assert summary["done_now"] == 72
    head = json.loads((tmp_path / "m" / "scan.json").read_text())
    assert head["setup"]["dialect"] == "marlin"
    assert corr(rig.process_scan(tmp_path / "m").main, clean[1].main) > 0.99


def test_the_plan_and_the_bench_must_agree_on_heights(tmp_path):
    plan = rig.DiscretePlan(z_contact=1.0)
    with pytest.raises(rig.PlanError, match=r"plan.z_contact=1 mm differs .* rig.z_contact=0"):
        rig.run_scan(plan, tmp_path / "s", "/no/such", "/no/such", setup=SETUP)
    with pytest.raises(ValueError, match=r"speedup=0 must be > 0"):
        rig.VirtualController(speedup=0)


@pytest.mark.parametrize(
    ("line", "match"),
    [
        ("feed = true", r"rig.feed=True mm/min must be a number > 0 and <= 100000"),
        ("feed = 1e-300", r"rig.feed=1e-300 mm/min must be at least 0.1 mm/min \(F0.1: the"),
        ("sweep_feed = 0.05", r"rig.sweep_feed=0.05 mm/min must be at least 0.1 mm/min"),
        ("z_contact = true", r"rig.z_contact=True mm must be a finite number"),
        ("z_contact = 1e6", r"rig.z_contact=1e\+06 mm must lie in -1000..1000 mm"),
        ("poll = 3600.0", r"rig.poll=3600.0 s must be a number > 0 and <= 1"),
        ("timeout = 1e300", r"rig.timeout=1e\+300 s must be a number > 0 and <= 600"),
        ("baseline_s = 1e12", r"rig.baseline_s=1000000000000.0 s must be a number > 0 and <= 600"),
        ("clearance = 1e9", r"rig.clearance=1000000000.0 mm must be a number > 0 and <= 100"),
        ("motion_baud = 'fast'", r"rig.motion_baud='fast' baud must be a whole number in 50.."),
        ("sensor_baud = 0", r"rig.sensor_baud=0 baud must be a whole number in 50..4000000"),
        ("retries = true", r"rig.retries=True must be a whole number in 0..100"),
        ("mark = [true, 0, 1]", r"rig.mark=True mm \(each of \[x, y, z\]\) must be a finite"),
        ("mark = [0, 1]", r"rig.mark=\[0, 1\] must be \[x, y, z\] in mm"),
    ],
)
def test_a_rig_files_numbers_are_numbers_within_a_benchs_bounds(tmp_path, line, match):
    # A bool is not a number, a string is not a length, and an hour's poll or a
    # baseline of years would hang a scan: each refused naming the key, value and unit.
    bad = tmp_path / "rig.toml"
    bad.write_text(f"[rig]\n{line}\n")
    with pytest.raises(rig.PlanError, match=match):
        rig.RigSetup.from_toml(bad)


def test_rig_setup_files(tmp_path):
    good = tmp_path / "rig.toml"
    good.write_text("[rig]\nfeed = 300.0\n[rig.limits]\nx = [0, 50]\nz_floor = -0.6\n")
    s = rig.RigSetup.from_toml(good)
    assert s.feed == 300.0 and s.limits.x == (0, 50) and s.limits.z_floor == -0.6
    # What a partial limits table leaves out keeps the defaults: the z floor above all.
    assert s.limits.y == rig.RigSetup().limits.y and s.limits.z == rig.RigSetup().limits.z
    good.write_text("[rig.limits]\nx = [0, 50]\n")
    assert rig.RigSetup.from_toml(good).limits.z_floor == rig.RigSetup().limits.z_floor
    # The default limits follow first contact: the floor 0.65 mm below it.
    high = rig.RigSetup(z_contact=10.0)
    assert high.limits.z_floor == 9.35 and high.limits.z == (5.0, 30.0)
    good.write_text("[rig]\nz_contact = -20.0\n[rig.limits]\nx = [0, 50]\n")
    assert rig.RigSetup.from_toml(good).limits.z_floor == -20.65
    with pytest.raises(rig.PlanError, match=r"rig.z_contact='a' mm must be a finite number"):
        rig.RigSetup(z_contact="a")
    for text, match in [
        ("x = 5", r"rig.limits.x=5 must be \[low, high\] in mm"),
        ("x = [1, 2, 3]", r"rig.limits.x=\[1, 2, 3\] must be \[low, high\] in mm"),
        ("z_floor = 'low'", r"rig.limits.z_floor='low' mm must be a finite number"),
        ("z_floor = true", r"rig.limits.z_floor=True mm must be a finite number"),
        ("x = ['0', '50']", r"rig.limits.x='0' mm \(each of \[low, high\]\) must be a finite"),
        ("w = [0, 1]", r"rig.limits.w: unknown key"),
    ]:
        bad = tmp_path / "bad_limits.toml"
        bad.write_text(f"[rig.limits]\n{text}\n")
        with pytest.raises(rig.PlanError, match=match):
            rig.RigSetup.from_toml(bad)
    bad.write_text("[rig]\nlimits = 5\n")
    with pytest.raises(rig.PlanError, match=r"rig.limits=5 must be a table"):
        rig.RigSetup.from_toml(bad)
    # The example file is the defaults, written out.
    assert rig.RigSetup.from_toml(EXAMPLES / "rig.toml") == rig.RigSetup()
    bad = tmp_path / "bad.toml"
    bad.write_text("[rig]\nfeeed = 3\n")
    with pytest.raises(rig.PlanError, match="unknown key"):
        rig.RigSetup.from_toml(bad)
    bad.write_text("[rig]\nfeed = -3\n")
    with pytest.raises(rig.PlanError, match=r"rig.feed=-3 mm/min must be a number > 0"):
        rig.RigSetup.from_toml(bad)


@settings(max_examples=40)
@given(
    ox=st.floats(-10, 100),
    oy=st.floats(-10, 100),
    pitch=st.floats(0.1, 3.0),
    nx=st.integers(1, 40),
    ny=st.integers(1, 20),
    depth=st.floats(0.05, 2.0),
    continuous=st.booleans(),
)
def test_no_plan_crosses_the_soft_limits(
    tmp_path_factory, ox, oy, pitch, nx, ny, depth, continuous
):
    """A plan is refused before any port opens, or every point of it is inside."""
    common = {"origin": (ox, oy), "pitch": pitch, "touch_depth": depth}
    plan = (
        rig.ContinuousPlan(length=pitch * nx, lines_count=ny, **common)
        if continuous
        else rig.DiscretePlan(nx=nx, ny=ny, **common)
    )
    lim = SETUP.limits
    pts = plan.points()
    inside = (
        (pts[:, 0] >= lim.x[0]).all()
        and (pts[:, 0] <= lim.x[1]).all()
        and (pts[:, 1] >= lim.y[0]).all()
        and (pts[:, 1] <= lim.y[1]).all()
        and (pts[:, 2] >= lim.z_floor).all()
        and (pts[:, 2] <= lim.z[1]).all()
    )
    out = tmp_path_factory.mktemp("p") / "s"
    if inside:
        with pytest.raises(rig.ConnectionLost, match="cannot open port"):
            rig.run_scan(plan, out, "/no/such/port", "/no/such/port", setup=SETUP)
    else:
        with pytest.raises(rig.SoftLimitError, match="nothing was moved"):
            rig.run_scan(plan, out, "/no/such/port", "/no/such/port", setup=SETUP)
    assert not (out / "scan.json").exists()


def test_each_touch_lasts_the_plans_period(world, tmp_path):
    """The seed's sketch waits out 14 s per touch so the sensor relaxes: the runner
    waits, recording, on the sensor's clock (so the virtual rig's speed-up holds)."""
    plan = replace(PLAN, nx=3, ny=1, period=3.0)
    with virtual_rig(world[1], speedup=10) as sim:
        rig.run_scan(plan, tmp_path / "s", sim.port, sim.sensor.port, setup=SETUP)
    rec = rig.ScanRecord(tmp_path / "s")
    lengths = [(t.stop - t.start) / rec.rate_hz for t in rec.touches()]
    # (the host's latency around a touch, tens of ms of real time on a loaded machine,
    # is stretched by the speed-up: at 10x it adds well under a simulated second)
    assert len(lengths) == 3 and all(2.9 <= n < 4.5 for n in lengths), lengths
    with pytest.raises(rig.PlanError, match=r"period=-1 s must be a number in 0..3600 s"):
        replace(plan, period=-1)


def test_preflight_says_what_a_plan_will_do():
    plan = rig.DiscretePlan(origin=(2.0, 3.0), nx=4, ny=2, period=0.0)
    pre = rig.preflight(plan, rig.RigSetup())
    assert pre["kind"] == "discrete" and pre["count"] == 8
    # the mark (0, 0, 1) and the lift above it count: a session starts there
    assert pre["extents_mm"] == {"x": [0.0, 3.5], "y": [0.0, 3.5], "z": [-0.5, 1.0]}
    assert pre["above_floor_mm"] == 0.15 and pre["seconds"] == plan.duration()
    lines = rig.ContinuousPlan(lines_count=3)
    assert rig.preflight(lines, rig.RigSetup())["count"] == 3
    with pytest.raises(rig.PlanError, match=r"plan.clearance=2 mm differs"):
        rig.preflight(rig.DiscretePlan(clearance=2.0), rig.RigSetup())
    # a feed above the board's maximum rate would be clamped by it: refused
    with pytest.raises(rig.PlanError, match=r"rig.feed=600 mm/min .*\$110=500 mm/min.*clamped"):
        rig.preflight(rig.DiscretePlan(feed=600.0), rig.RigSetup(feed=600.0))


def test_preflight_foresees_the_recording(world, clean, monkeypatch, tmp_path):
    """The dry run's figures are what a scan then takes: its samples (the virtual rig's
    own latency, stretched by its speed-up, adds some), the bytes they take on disk,
    and a bound on the memory processing takes; a disk without room for the recording
    refuses the scan before anything moves, leaving nothing behind."""
    import shutil

    plan = PLAN
    pre = rig.preflight(plan, SETUP)
    rec = rig.ScanRecord(clean[0])
    # from the baseline on: the board's reset before it takes a second or two, which
    # the virtual rig's speed-up stretches into a minute of its sensor's time
    t0 = next(ev["t"] for ev in rec.events if ev["e"] == "baseline_start")
    n = len(rec.samples) - rec.sample_at(1, t0)
    # each of the host's round trips (a move's "ok", a status poll) takes it some
    # milliseconds, which the 50x speed-up turns into a tenth of a second or more of the
    # sensor's clock: on a slow 2-core host the scan ran up to 2.3x the plan's time (a
    # real rig at 1x adds those milliseconds only); never less than the plan's
    assert 0.95 * pre["samples"] < n < 3.0 * pre["samples"]
    size = sum((clean[0] / n).stat().st_size for n in ("events.jsonl", "samples.bin"))
    est = rig.scan_resources(plan, len(rec.samples) / rec.rate_hz)
    assert abs(size / est["recording_bytes"] - 1) < 0.05
    import tracemalloc

    tracemalloc.start()
    try:
        rig.process_scan(clean[0])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert 0.5 * peak < est["processing_bytes"] < 2 * peak
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(
        shutil, "disk_usage", lambda p: usage._replace(free=pre["recording_bytes"] // 2)
    )
    res, lines = scan(world, tmp_path / "s")
    assert isinstance(res, rig.ScanStopped) and "MB free: make room" in str(res)
    assert not [ln for ln in lines if ln.startswith(("G0", "G1", "$J"))]
    assert list((tmp_path / "s").iterdir()) == []


def test_a_reset_at_touch_depth_never_moves_on_a_guessed_position(world, clean, tmp_path):
    """The board loses power with the finger pressed into the plate: GRBL comes back at
    machine 0 where it is. A resume on a board that cannot home refuses before any move
    (without the owner's word that the finger is back at the mark)."""
    out = tmp_path / "s"
    with virtual_rig(
        world[1], faults=rig.Faults(reset_after_lines=150, reset_below_z=-0.45)
    ) as sim:
        err, lines = scan(world, out, sim=sim)
        assert isinstance(err, rig.ScanStopped) and "position is lost" in str(err)
        assert sim.position[2] < 0.0  # it reset with the finger at touch depth
        assert_within_limits(lines)
        err, lines = scan(world, out, resume=True, sim=sim, rezero=False)
        assert isinstance(err, rig.ScanStopped)
        assert "--rezero" in str(err) and "mark (0, 0, 1) mm" in str(err)
        assert not any(ln.startswith(("G0", "G1", "G90", "$J")) for ln in lines), lines
        assert sim.position[2] < 0.0  # nothing moved
    rec = rig.ScanRecord(out)
    assert 0 < len(rec.completed()) < 72


def test_a_board_that_homes_resumes_after_a_reset_at_touch_depth(world, clean, tmp_path):
    """With homing ($22=1) the resume homes, and the scan ends as the clean one."""
    out = tmp_path / "s"
    home = (150.0, 150.0, 100.0)  # the switches' corner, in the bench's frame
    # the host's limits take in where homing leaves the finger (1 mm off the switches)
    setup = rig.RigSetup(
        poll=0.01, timeout=0.5, limits={"x": (-5, 150), "y": (-5, 150), "z": (-5, 100)}
    )
    with virtual_rig(
        world[1],
        faults=rig.Faults(reset_after_lines=150, reset_below_z=-0.45),
        settings={22: 1},
        work_offset=tuple(-v for v in home),  # the owner's G54: work = bench frame
    ) as sim:
        err, _ = scan(world, out, sim=sim, setup=setup)
        assert isinstance(err, rig.ScanStopped) and sim.position[2] < 0.0
        sim.faults = rig.Faults()
        res, lines = scan(world, out, resume=True, sim=sim, rezero=False, setup=setup)
        assert isinstance(res, dict), res
        assert lines.index("$H") < next(i for i, ln in enumerate(lines) if ln.startswith("G90"))
    images = rig.process_scan(out)
    assert images.recorded == 72 and corr(images.main, clean[1].main) > 0.99


@pytest.mark.parametrize("settings", [{}, {120: 40.0, 121: 40.0, 122: 25.0, 112: 300.0}])
def test_the_plans_duration_is_what_the_board_takes(world, settings, tmp_path):
    """preflight's figure (plan.duration on the board's own settings, read at connect)
    against the virtual board's clock from the first touch to the last: within 10 %,
    on stock GRBL and on a board tuned otherwise."""
    setup = rig.RigSetup(poll=0.003, timeout=0.5, feed=300.0)
    plan = rig.DiscretePlan(
        origin=(8.0, 5.0), pitch=0.5, nx=3, ny=2, dwell=0.5, period=0.0, feed=300.0
    )
    with virtual_rig(world[1], speedup=5, settings=settings) as sim:
        rig.run_scan(plan, tmp_path / "s", sim.port, sim.sensor.port, setup=setup)
        machine = rig.Machine.from_settings(sim.board.settings)
    rec = rig.ScanRecord(tmp_path / "s")
    first = next(e for e in rec.events if e["e"] == "touch_start")
    last = [e for e in rec.events if e["e"] == "touch_done"][-1]
    t_us = rec.samples["t_us"]
    took = (t_us[rec.sample_at(1, last["t"])] - t_us[rec.sample_at(1, first["t"])]) / 1e6
    predicted = rig.preflight(plan, setup, machine)["seconds"]
    assert predicted == pytest.approx(took, rel=0.10), (predicted, took)
    if settings:  # the board's settings matter: stock GRBL's figure would be off
        assert rig.preflight(plan, setup)["seconds"] != pytest.approx(took, rel=0.10)


@st.composite
def damage(draw):
    """One hostile edit of a recorded scan: a byte flipped, the file cut, bytes put in."""
    name = draw(st.sampled_from(["scan.json", "events.jsonl", "samples.bin"]))
    how = draw(st.sampled_from(["flip", "truncate", "insert"]))
    where = draw(st.floats(0.0, 1.0))
    junk = draw(st.binary(min_size=1, max_size=8))
    return name, how, where, junk


@settings(max_examples=60, deadline=None)
@given(edit=damage())
def test_a_damaged_recording_is_processed_or_refused_in_one_line(clean, tmp_path_factory, edit):
    import shutil

    name, how, where, junk = edit
    out = tmp_path_factory.mktemp("damaged") / "s"
    shutil.copytree(clean[0], out)
    p = out / name
    data = bytearray(p.read_bytes())
    k = min(int(where * len(data)), len(data) - 1)
    if how == "flip":
        data[k] ^= 0xFF
    elif how == "truncate":
        del data[k:]
    else:
        data[k:k] = junk
    p.write_bytes(bytes(data))
    try:
        images = rig.process_scan(out)
    except rig.RigError as err:  # the recording's own error root: named, one line
        assert "\n" not in str(err) and str(err)
    else:  # correct: the touches it has are the clean scan's (a flipped ADC byte aside)
        a, b = images.main, clean[1].main
        assert images.recorded <= 72 and a.shape == b.shape
        both = np.isfinite(a) & np.isfinite(b)
        off = np.any(both & (np.abs(a - b) > 0.02 * np.nanmax(b)), axis=0).sum()
        assert off <= (name == "samples.bin" and how == "flip")
        assert np.isfinite(a).all(axis=0).sum() == images.recorded


def test_a_sensor_that_reboots_mid_session_stops_the_scan_and_resume_finishes_it(
    world, clean, tmp_path
):
    """A reset of the sensor (a header in mid-stream) restarts its clock and seq: the
    session ends there, resumable, instead of recording a clock that jumps back."""
    out = tmp_path / "s"
    err, _ = scan(world, out, faults=rig.Faults(sensor_reboot_after_s=60.0))
    assert isinstance(err, rig.ScanStopped) and "the sensor rebooted" in str(err), err
    res, _ = scan(world, out, resume=True)
    assert isinstance(res, dict), res
    each_touch_once(out)
    images = rig.process_scan(out)
    assert images.recorded == 72 and images.sessions == 2
    assert corr(images.main, clean[1].main) > 0.95
