"""Simulated time that waits for the host: a virtual scan records the same thing, bit for
bit, on a busy machine as on a quiet one, faults included; real time loses what a bench
would lose.

The virtual rig's clock moves only while its host waits, and only once the host has seen
all the rig said (rig/sim/clock.py): so neither a starved host nor a starved rig changes
what is recorded, only how long it takes. What may differ is the host's side alone: the
arrival stamps of the samples and the ports' names.
"""

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import rig
from tests._load import cpu_hogs
from tests.rig.test_scan import PLAN, SETUP, Dots, virtual_rig

ROOT = Path(__file__).resolve().parents[2]
HOST_ONLY = {"wall", "motion_port", "sensor_port"}  #: the host's own, not the recording's


def recording(out):
    """What a scan directory recorded, but for the host's own (arrival stamps, ports)."""
    rec = rig.ScanRecord(out)
    s = rec.samples
    samples = b"".join(
        np.ascontiguousarray(s[k]).tobytes() for k in ("session", "seq", "t_us", "adc")
    )
    events = [{k: v for k, v in e.items() if k not in HOST_ONLY} for e in rec.events]
    return samples, events


def scanned(out, faults=None, setup=SETUP, plan=PLAN, **board):
    """One scan on a fresh virtual rig; the summary, or the ScanStopped's message."""
    with virtual_rig(Dots(), faults=faults, **board) as sim:
        try:
            return rig.run_scan(plan, out, sim.port, sim.sensor.port, setup=setup)
        except rig.ScanStopped as err:
            return str(err)


def outcome(res, out: Path):
    """A scan's summary (or its stop's message) but for where it went and how long it took."""
    if isinstance(res, str):
        return res.replace(str(out), "OUT")
    return {k: v for k, v in res.items() if k not in ("out", "seconds")}


def same(a, b) -> None:
    sa, ea = recording(a)
    sb, eb = recording(b)
    assert len(ea) == len(eb) and ea == eb
    assert sa == sb


@pytest.mark.load
def test_a_scan_records_the_same_under_a_cpu_hog_as_unloaded(tmp_path):
    quiet = scanned(tmp_path / "quiet")
    with cpu_hogs() as n:
        assert n >= 2
        busy = scanned(tmp_path / "busy")
    assert isinstance(quiet, dict) and isinstance(busy, dict)
    assert busy["sensor"] == quiet["sensor"] and quiet["sensor"]["dropped"] == 0
    same(tmp_path / "quiet", tmp_path / "busy")
    # and the images processed from it, to the last bit
    a, b = rig.process_scan(tmp_path / "quiet"), rig.process_scan(tmp_path / "busy")
    assert np.array_equal(a.main, b.main, equal_nan=True)


SMALL = replace(PLAN, nx=6, ny=4)  #: 24 touches: each fault's moment falls inside


@pytest.mark.parametrize(
    "faults",
    [
        rig.Faults(drop_frame_every=250, garble_frame_every=377),
        rig.Faults(drop_reply_every=37),
        rig.Faults(garble_reply_every=31),
        rig.Faults(delay_s=0.004),
        rig.Faults(reset_below_z=-0.2, reset_after_lines=50),
        rig.Faults(sensor_reboot_after_s=20.0),
        rig.Faults(disconnect_after_lines=70),
        rig.Faults(sensor_disconnect_after_s=15.0),
        rig.Faults(alarm_after_lines=60),
    ],
    ids=lambda f: ",".join(k for k, v in vars(f).items() if v),
)
def test_an_injected_fault_records_the_same_twice(tmp_path, faults):
    first = scanned(tmp_path / "a", faults=faults, plan=SMALL)
    second = scanned(tmp_path / "b", faults=faults, plan=SMALL)
    if faults.drop_reply_every or faults.garble_reply_every:  # recovered: retried
        assert isinstance(first, dict) and first["done_now"] == 24
    elif not (faults.drop_frame_every or faults.delay_s):  # stopped, some recorded
        assert isinstance(first, str) and " of 24 recorded" in first, first
    assert outcome(first, tmp_path / "a") == outcome(second, tmp_path / "b")
    same(tmp_path / "a", tmp_path / "b")


def test_the_boards_clock_stands_still_while_the_host_works_and_times_its_waits():
    with rig.VirtualController(start=(0, 0, 1), faults=rig.Faults(drop_reply_every=9)) as sim:
        drv = rig.MotionDriver(rig.open_port(sim.port, 115200), rig.SoftLimits(), timeout=3.0)
        assert drv.clock is sim.clock and drv.clock.simulated
        drv.connect()
        t0 = drv.clock.now()
        time.sleep(0.3)  # the host busy for a while: the board waits for it
        assert drv.clock.now() == t0
        drv.set_zero(0.0, 0.0, 1.0)
        with pytest.raises(rig.RigTimeout, match=r"no answer within 3 s"):
            for x in range(1, 10):
                t0 = drv.clock.now()
                drv.move_to(x, 0.0, 1.0)  # a reply is lost: 3 s of the board's time
        assert drv.clock.now() - t0 == pytest.approx(3.0, abs=1e-9)
        drv.close()


def test_a_port_opened_by_hand_is_a_client_in_real_time():
    """A client that does not introduce itself (another process's G-code sender, a port
    opened with pyserial alone) cannot wait through the rig's clock: real time for it."""
    import serial

    with rig.VirtualController(speedup=20) as sim:
        port = serial.Serial(sim.port, 115200, timeout=1)
        assert rig.clock_of(port) is rig.WALL and rig.clock_of(sim.port) is sim.clock
        assert port.read_until(b"]\r\n").startswith(b"Grbl 1.1h")
        port.close()
    with rig.VirtualController(realtime=True) as sim:  # or for everyone, when asked
        assert rig.clock_of(sim.port) is rig.WALL


PAUSED = """
import json, sys
from dataclasses import replace
import rig
from tests.rig.test_scan import PLAN, SETUP, Dots
out, clock = sys.argv[1], sys.argv[2]
realtime = clock == "realtime"
# a link that holds 0.27 s of frames; in real time a slow speed-up and long timeouts, so
# that a host on a busy machine keeps up with the rig but for the pause
sensor = rig.VirtualSensor(Dots(), link_bytes=4096)
with rig.VirtualController(speedup=5 if realtime else 50, sensor=sensor, start=(0, 0, 1),
                           realtime=realtime) as sim:
    setup = replace(SETUP, timeout=10.0) if realtime else SETUP
    try:
        print(json.dumps(rig.run_scan(PLAN, out, sim.port, sim.sensor.port, setup=setup)))
    except rig.ScanStopped as err:
        print(json.dumps({"stopped": str(err)}))
"""


def paused_scan(out: Path, clock: str) -> dict:
    """A scan in a process of its own that is stopped for 2 s of real time mid-scan (at
    its 12th touch's end, as its own record says)."""
    with subprocess.Popen(
        [sys.executable, "-c", PAUSED, str(out), clock],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    ) as p:
        try:
            events = out / "events.jsonl"
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and p.poll() is None:
                if events.exists() and events.read_text().count('"touch_done"') >= 12:
                    break
                time.sleep(0.002)
            if p.poll() is None:
                p.send_signal(signal.SIGSTOP)  # the host (and everything in its process) stops
                time.sleep(2.0)
                p.send_signal(signal.SIGCONT)
            else:  # in real time a host that a busy machine starves loses frames unpaused
                assert clock == "realtime", f"the scan ended before its pause: {p.stdout.read()}"
            stdout, _ = p.communicate(timeout=300)
        finally:
            p.kill()  # (a failed check leaves no process behind, nor its pipe open)
    assert p.returncode == 0
    return json.loads(stdout.splitlines()[-1])


def test_a_paused_host_loses_nothing_on_simulated_time(tmp_path):
    res = paused_scan(tmp_path / "paused", "simulated")
    assert res["done_now"] == 72 and res["sensor"]["dropped"] == 0
    sensor = rig.VirtualSensor(Dots(), link_bytes=4096)
    with rig.VirtualController(speedup=50, sensor=sensor, start=(0, 0, 1)) as sim:
        rig.run_scan(PLAN, tmp_path / "unpaused", sim.port, sim.sensor.port, setup=SETUP)
    same(tmp_path / "paused", tmp_path / "unpaused")


def test_a_paused_host_in_real_time_loses_what_the_link_cannot_hold_and_says_so(tmp_path):
    res = paused_scan(tmp_path / "paused", "realtime")
    assert "stopped" in res, res
    assert "the sensor lost" in res["stopped"] and "--resume" in res["stopped"]
    rec = rig.ScanRecord(tmp_path / "paused")
    assert rec.epoch(1) is None and rec.timescale(1) == 5.0  # on the wall clock, fitted
    assert rec.events[-1]["e"] == "stopped" and "the sensor lost" in rec.events[-1]["reason"]


class _Signalled:
    """A host's port whose read ends in a real SIGINT to this process once pyserial has
    read the bytes, or whose write begins with one before it has written them: where an
    operator's Ctrl-C can land by chance."""

    def __init__(self, port, what: str) -> None:
        self._port, self._what, self.armed = port, what, False

    def __getattr__(self, name):
        return getattr(self._port, name)

    def read(self, n):
        data = self._port.read(n)
        if self.armed and self._what == "read" and data:
            self.armed = False
            os.kill(os.getpid(), signal.SIGINT)  # (handled in this frame, data in hand)
        return data

    def write(self, data):
        if self.armed and self._what == "write":  # before pyserial's loop has written it
            self.armed = False
            os.kill(os.getpid(), signal.SIGINT)
        return self._port.write(data)


@pytest.mark.parametrize("what", ["read", "write"])
def test_ctrl_c_inside_a_ports_read_or_write_loses_no_byte_the_clock_counts(what):
    """A SIGINT handled inside pyserial's read would lose what it had read while the clock
    counted it as the host's (and one inside a write would leave the rig waiting for
    bytes counted but unsent): the next wait stalled for a minute (a Ctrl-C'd scan under
    load hung so). The clock holds it until the call is counted, then the host's handler
    runs: KeyboardInterrupt, and the next status report comes at once. (Python's own
    handler, installed here: a suite started in the background ignores SIGINT, as
    non-interactive shells do for `cmd &`, and the signal would do nothing.)"""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        _interrupted_inside(what)
    finally:
        signal.signal(signal.SIGINT, before)


def _interrupted_inside(what: str) -> None:
    with rig.VirtualController(start=(0, 0, 5)) as board:
        port = rig.open_port(board.port, 115200)
        clock = rig.clock_of(port)
        drv = rig.MotionDriver(port, rig.SoftLimits())
        with drv:
            drv.connect()
            drv.reader.port = hooked = _Signalled(port, what)  # (the driver's reads)
            drv.port = hooked  # (and its writes)
            hooked.armed = True
            with pytest.raises(KeyboardInterrupt):
                for _ in range(5):
                    drv.status()
            assert not hooked.armed  # the signal came, inside the port's call
            t = time.monotonic()
            for _ in range(3):  # the counts still meet: no wait stalls
                assert drv.status().state == "Idle"
            drv.clock.sleep(0.5)  # (the rig's clock runs only once all that was counted came)
            assert time.monotonic() - t < 5.0
            assert clock.knows(port)
