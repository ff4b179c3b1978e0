"""The motion driver against a virtual controller on a real pseudo-terminal."""

import time

import numpy as np
import pytest
import serial
from hypothesis import given, settings
from hypothesis import strategies as st

import rig

LIMITS = rig.SoftLimits(x=(0.0, 60.0), y=(0.0, 40.0), z=(-5.0, 5.0), z_floor=-1.0)


def connect(sim, dialect="grbl", limits=LIMITS, timeout=2.0):
    port = serial.Serial(sim.port, 115200, timeout=0.02)
    d = rig.MotionDriver(port, limits, dialect=dialect, timeout=timeout)
    d.connect()
    return d


@pytest.fixture
def grbl():
    sim = rig.VirtualController(speedup=200).start()
    d = connect(sim)
    d.unlock()
    d.home()
    yield sim, d
    d.close()
    sim.stop()


@pytest.mark.parametrize("dialect", ["grbl", "marlin"])
def test_moves_finish_where_commanded(dialect):
    with rig.VirtualController(dialect=dialect, speedup=200) as sim:
        d = connect(sim, dialect)
        d.home()
        d.move_to(12.5, 7.0, 1.5, feed=3000)
        d.dwell(0.01)
        s = d.wait_idle()
        assert (s.x, s.y, s.z) == pytest.approx((12.5, 7.0, 1.5))
        assert d.position == (12.5, 7.0, 1.5)
        d.close()


def test_ok_means_queued_and_wait_idle_means_done(grbl):
    sim, d = grbl
    d.move_to(50.0, 0.0, 0.0, feed=60)  # 50 s at 60 mm/min; 0.25 s at speedup 200
    assert sim.state == "Run"
    assert d.wait_idle().state == "Idle" and sim.position == [50.0, 0.0, 0.0]


def test_moves_outside_the_soft_limits_are_never_sent(grbl):
    sim, d = grbl
    sent = len(sim.lines)
    for kw, match in [
        ({"x": 61.0}, r"x=61 mm is outside the soft limits 0..60 mm"),
        ({"z": -1.5}, r"z=-1.5 mm is below the floor z_floor=-1 mm"),
        ({"y": float("nan")}, r"y=nan mm is not a finite position"),
    ]:
        with pytest.raises(rig.SoftLimitError, match=match):
            d.move_to(**kw)
    with pytest.raises(rig.SoftLimitError, match=r"plan point 2: .*nothing was moved"):
        d.run([(1, 1, 0), (2, 2, 0), (3, 3, -3), (4, 4, 0)])
    assert len(sim.lines) == sent


def test_controller_errors_say_what_they_mean(grbl):
    _, d = grbl
    with pytest.raises(rig.ControllerError, match=r"error:20 to 'G99': an unsupported") as e:
        d.send("G99")
    assert e.value.code == 20
    with pytest.raises(rig.ControllerError, match=r"error:3 .* not recognised"):
        d.send("$Q")


def test_an_alarm_stops_and_locks_until_unlocked():
    wide = rig.SoftLimits(x=(0, 500), y=(0, 500), z=(-5, 5), z_floor=-5)
    with rig.VirtualController(speedup=200, travel=((0, 100), (0, 100), (-5, 5))) as sim:
        d = connect(sim, limits=wide)
        d.home()
        with pytest.raises(rig.AlarmError, match=r"ALARM:2: .*soft limit"):
            d.move_to(150.0, 0, 0)
            d.wait_idle()
        with pytest.raises(rig.ControllerError, match=r"error:9"):
            d.send("G1 X1 F100")
        d.unlock()
        d.home()
        d.move_to(1, 1, 0)
        assert d.wait_idle().state == "Idle"
        d.close()


def test_an_alarm_mid_scan_is_an_error():
    with rig.VirtualController(speedup=200, faults=rig.Faults(alarm_after_lines=4)) as sim:
        d = connect(sim)
        d.home()
        with pytest.raises(rig.AlarmError, match=r"ALARM:1: hard limit"):
            for x in range(10):
                d.move_to(x, 0, 0)
        d.close()


def test_a_dropped_reply_times_out_cleanly():
    with rig.VirtualController(speedup=200, faults=rig.Faults(drop_reply_every=3)) as sim:
        d = connect(sim, timeout=0.3)
        d.home()
        t = time.monotonic()
        with pytest.raises(rig.RigTimeout, match=r"no answer within 0.3 s while waiting for 'ok'"):
            for x in range(5):
                d.move_to(x, 0, 0)
        assert time.monotonic() - t < 2.0
        d.close()


def test_a_garbled_reply_is_not_taken_for_an_ok():
    with rig.VirtualController(speedup=200, faults=rig.Faults(garble_reply_every=2)) as sim:
        d = connect(sim, timeout=5.0)
        t = time.monotonic()
        with pytest.raises(rig.RigTimeout, match=r"a garbled reply 'ko#~' to"):
            d.home()
            d.move_to(1, 0, 0)
        assert time.monotonic() - t < 2.0  # known at once, not after the timeout
        d.close()


@pytest.mark.parametrize(
    "line", ["ok", "error:20", "ALARM:1", "<Idle|MPos:0.000,0.000,0.000|FS:0,0>", "[MSG:x]"]
)
def test_grbl_lines_are_not_garbage(line):
    assert rig._motion._GRBL_LINE.fullmatch(line)


@pytest.mark.parametrize("line", ["ko#~", "o k", "errr:1", "<Idle"])
def test_garbled_grbl_lines_are_recognised(line):
    assert not rig._motion._GRBL_LINE.fullmatch(line)


def test_a_lost_connection_is_detected_not_waited_on():
    with rig.VirtualController(speedup=200, faults=rig.Faults(disconnect_after_lines=3)) as sim:
        d = connect(sim, timeout=5.0)
        d.home()
        t = time.monotonic()
        with pytest.raises((rig.ConnectionLost, rig.RigTimeout)) as e:
            for x in range(5):
                d.move_to(x, 0, 0)
        assert isinstance(e.value, rig.RigError) and isinstance(e.value, OSError)
        assert time.monotonic() - t < 6.0
        d.close()


def test_feed_hold_resume_and_reset(grbl):
    _, d = grbl
    d.move_to(60.0, 0.0, 0.0, feed=20)  # 180 s at 20 mm/min: 0.9 s here
    d.hold()
    time.sleep(0.05)
    held = d.status()
    assert held.state == "Hold"
    time.sleep(0.05)
    assert d.status().x == pytest.approx(held.x)  # it does not move while held
    d.resume()
    assert d.wait_idle().x == pytest.approx(60.0)
    d.move_to(0.0, 0.0, 0.0, feed=20)
    banner = d.reset()  # mid-move: the position is lost and GRBL alarms
    assert banner.startswith("Grbl") and d.position is None
    with pytest.raises(rig.PlanError, match="position is unknown"):
        d.move_to(1, 1, 0)


def test_marlin_resends_a_line_it_got_garbled():
    with rig.VirtualController(dialect="marlin", speedup=200) as sim:
        d = connect(sim, "marlin")
        d.home()
        real = d._frame
        calls = {"n": 0}

        def corrupt_once(line):
            wire = real(line)
            calls["n"] += 1
            return wire.replace(b"X", b"Q", 1) if calls["n"] == 1 else wire

        d._frame = corrupt_once  # the first frame of the move arrives corrupted
        d.move_to(5, 5, 0)
        d._frame = real
        assert d.wait_idle().x == pytest.approx(5.0)
        assert any(line.startswith("N") and "Q" in line for line in sim.lines)
        d.close()


def test_line_reader_keeps_partial_lines():
    port = serial.serial_for_url("loop://", timeout=0.01)
    r = rig.LineReader(port)
    port.write(b"o")
    with pytest.raises(rig.RigTimeout):
        r.readline(0.05, "ok")
    port.write(b"k\r\n<Idle|MPos:1.000,2.000,3.000|FS:0,0>\n")
    assert r.readline(0.5, "ok") == "ok"
    assert r.readline(0.5, "status").startswith("<Idle")


def test_bad_limits_are_refused():
    with pytest.raises(rig.PlanError, match=r"limits.x=\(5, 1\) mm must be finite, low < high"):
        rig.SoftLimits(x=(5, 1))
    with pytest.raises(rig.PlanError, match=r"limits.z_floor=20 mm must lie in limits.z"):
        rig.SoftLimits(z_floor=20.0)


@settings(max_examples=25, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-20, 80), st.floats(-20, 60), st.floats(-8, 8)), min_size=1, max_size=12
    )
)
def test_no_plan_crosses_the_soft_limits(points):
    """Whatever the plan, every target the controller receives lies inside the limits."""
    with rig.VirtualController(speedup=500) as sim:
        d = connect(sim)
        d.home()
        try:
            d.run(points, feed=6000)
        except rig.SoftLimitError:
            assert not any(line.startswith("G90 G1") for line in sim.lines)
        else:
            d.wait_idle()
        for line in sim.lines:
            if line.startswith("G90 G1"):
                x, y, z = (float(w[1:]) for w in line.split()[2:5])
                assert 0 <= x <= 60 and 0 <= y <= 40 and -1 <= z <= 5
        inside = all(0 <= p[0] <= 60 and 0 <= p[1] <= 40 and -1 <= p[2] <= 5 for p in points)
        sent = sum(line.startswith("G90 G1") for line in sim.lines)
        assert sent == (len(points) if inside else 0)
        np.testing.assert_allclose(sim.position, points[-1] if inside else [0, 0, 0], atol=1e-3)
        d.close()


def test_fingerdesign_sim_serves_a_port_any_sender_can_use():
    import json
    import subprocess
    import sys

    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "fingerdesign",
            "sim",
            "--json",
            "--seconds",
            "20",
            "--speedup",
            "100",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        info = json.loads(proc.stdout.readline())
        port = serial.Serial(info["motion_port"], 115200, timeout=0.02)
        d = rig.MotionDriver(port, LIMITS)
        assert d.connect().startswith("Grbl")
        d.home()
        d.move_to(3, 4, 0)
        assert d.wait_idle().y == pytest.approx(4.0)
        d.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)
        proc.stdout.close()


@pytest.mark.parametrize("dialect", ["grbl", "marlin"])
def test_a_missed_banner_is_asked_for_again(dialect):
    """Open the port, let the banner come and go, then connect: the driver asks again."""
    with rig.VirtualController(dialect=dialect, speedup=200) as sim:
        port = serial.Serial(sim.port, 115200, timeout=0.02)
        time.sleep(0.4)
        port.reset_input_buffer()  # the banner is gone
        d = rig.MotionDriver(port, LIMITS, dialect=dialect)
        banner = d.connect(banner_timeout=2.0)
        assert banner.startswith(("Grbl", "FIRMWARE_NAME"))
        d.home()
        d.close()
