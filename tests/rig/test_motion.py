"""The motion driver against a virtual controller on a real pseudo-terminal.

The virtual controller is GRBL 1.1 as a stock board answers (homing off: ``$H`` is
``error:5``; the position starts at 0 wherever the axes are, and opening the port is
a reset): the driver must read its settings, parse whatever its status reports look
like, and never move on a position it does not know.
"""

import time

import numpy as np
import pytest
import serial
from hypothesis import given, settings
from hypothesis import strategies as st

import rig
from rig._grbl import ALARMS, DEFAULT_SETTINGS, ERRORS, parse_status

LIMITS = rig.SoftLimits(x=(0.0, 60.0), y=(0.0, 40.0), z=(-5.0, 5.0), z_floor=-1.0)


def connect(sim, dialect="grbl", limits=LIMITS, timeout=2.0):
    """A driver on the virtual board's simulated time (its waits on the board's clock)."""
    d = rig.MotionDriver(rig.open_port(sim.port, 115200), limits, dialect=dialect, timeout=timeout)
    d.connect()
    return d


@pytest.fixture
def grbl():
    sim = rig.VirtualController(speedup=200).start()
    d = connect(sim)
    d.set_zero(0.0, 0.0, 0.0)  # the finger stands at the mark
    yield sim, d
    d.close()
    sim.stop()


def test_every_grbl_error_and_alarm_code_means_something():
    """GRBL 1.1 has errors 1-17 and 20-38 and alarms 1-10: all named."""
    assert set(ERRORS) == set(range(1, 18)) | set(range(20, 39))
    assert set(ALARMS) == set(range(1, 11))
    assert all(len(v) > 10 for v in (*ERRORS.values(), *ALARMS.values()))


@pytest.mark.parametrize("dialect", ["grbl", "marlin"])
def test_moves_finish_where_commanded(dialect):
    with rig.VirtualController(dialect=dialect, speedup=200) as sim:
        d = connect(sim, dialect)
        d.set_zero(0.0, 0.0, 0.0)
        d.move_to(12.5, 7.0, 1.5, feed=300)
        d.dwell(0.01)
        s = d.wait_idle()
        assert (s.x, s.y, s.z) == pytest.approx((12.5, 7.0, 1.5))
        assert d.position == (12.5, 7.0, 1.5)
        assert sim.position == pytest.approx([12.5, 7.0, 1.5])
        d.close()


def test_the_boards_settings_are_read_at_connect(grbl):
    _, d = grbl
    assert d.settings == DEFAULT_SETTINGS
    assert d.machine.max_rate == (500.0, 500.0, 500.0) and d.machine.accel == (10.0,) * 3
    assert not d.homing_enabled


def test_homing_is_refused_where_the_board_has_it_off(grbl):
    """Stock GRBL answers $H with error:5; the driver does not even send it."""
    sim, d = grbl
    with pytest.raises(rig.PlanError, match=r"homing disabled \(\$22=0"):
        d.home()
    assert "$H" not in sim.lines
    with pytest.raises(rig.ControllerError, match=r"error:5 to '\$H': homing is not enabled"):
        d.send("$H")


def test_a_board_with_homing_homes_and_starts_in_alarm():
    with rig.VirtualController(speedup=200, settings={22: 1}) as sim:
        d = connect(sim)
        assert d.homing_enabled
        with pytest.raises(rig.ControllerError, match=r"error:9"):
            d.send("G0 X1")  # locked until homed
        d.home()
        s = d.status()
        # GRBL 1.1: the switches at machine 0, pulled off by $27 = 1 mm
        assert s.mpos == pytest.approx((-1.0, -1.0, -1.0)) and d.position == (s.x, s.y, s.z)
        assert sim.position == pytest.approx([149.0, 149.0, 99.0])
        d.close()


def test_work_positions_and_offsets_are_read_whatever_10_says(grbl):
    """$10=0: reports give WPos (and WCO now and then); the driver's position is the
    work position either way."""
    sim, d = grbl
    d.set_zero(5.0, 5.0, 2.0)  # G10 L20: the work offset makes here (5, 5, 2)
    assert d.wco == pytest.approx((-5.0, -5.0, -2.0))
    d.move_to(10.0, 8.0, 2.0)
    a = d.wait_idle()
    d.send("$10=0")
    b = d.status()
    assert (a.x, a.y, a.z) == pytest.approx((10.0, 8.0, 2.0)) == (b.x, b.y, b.z)
    assert sim.position == pytest.approx([5.0, 3.0, 0.0])


@pytest.mark.parametrize(
    "line",
    [
        "<Idle|MPos:1.000,2.000,3.000|FS:0,0|WCO:0.000,1.000,0.000>",
        "<Idle|WCO:0.000,1.000,0.000|FS:0,0|MPos:1.000,2.000,3.000>",
        "<Idle|WPos:1.000,1.000,3.000|Bf:15,127|FS:0,0|Ov:100,100,100|WCO:0.000,1.000,0.000>",
        "<Hold:0|WPos:1.000,1.000,3.000|Ln:7|F:0|Pn:XZ|WCO:0.000,1.000,0.000|A:SF>",
    ],
)
def test_status_reports_parse_in_any_field_order(line):
    r = parse_status(line)
    assert r.state in ("Idle", "Hold")
    pos = r.mpos if r.mpos is not None else tuple(np.add(r.wpos, r.wco))
    assert pos == pytest.approx((1.0, 2.0, 3.0))


def test_a_feed_the_board_would_clamp_is_refused(grbl):
    """$110-112 = 500 mm/min: GRBL runs a 600 mm/min move at 500 without a word."""
    sim, d = grbl
    sent = len(sim.lines)
    with pytest.raises(rig.PlanError, match=r"feed=600 mm/min .*\$112=500 mm/min.*clamped"):
        d.move_to(z=1.0, feed=600)
    d.move_to(3.0, 4.0, 0.0, feed=600)  # diagonal in x-y: each axis below its rate
    assert len(sim.lines) == sent + 1


def test_a_plan_outside_the_boards_travel_is_refused():
    wide = rig.SoftLimits(x=(-500, 500), y=(-500, 500), z=(-50, 50), z_floor=-50)
    with rig.VirtualController(speedup=200) as sim:
        d = connect(sim, limits=wide)
        d.set_zero(0.0, 0.0, 0.0)
        with pytest.raises(rig.PlanError, match=r"spans 300 mm in x, more than the board's travel"):
            d.run([(0, 0, 0), (300, 0, 0)])
        assert not any(line.startswith("G90") for line in sim.lines)
        d.close()


def test_a_move_outside_the_homed_machine_space_is_refused_before_it_is_sent():
    """Once a board has homed, its machine space is known (-travel..0): a single move
    there (a jog's 'to') is refused as a plan would be, whatever the soft limits allow;
    without homing the machine frame is unknown and only the soft limits hold."""
    wide = rig.SoftLimits(x=(-500, 500), y=(-500, 500), z=(-50, 50), z_floor=-50)
    with rig.VirtualController(speedup=200, settings={22: 1}) as sim:
        d = connect(sim, limits=wide)
        d.home()
        sent = len(sim.lines)
        with pytest.raises(rig.PlanError, match=r"a move's x reaches machine x=5 mm, outside"):
            d.move_to(x=5.0, feed=300)
        assert len(sim.lines) == sent
        d.move_to(x=-20.0, feed=300)  # inside: goes
        assert d.wait_idle().x == pytest.approx(-20.0)
        d.close()
    # homing enabled but not homed (unlocked, zeroed at a mark): the machine frame is
    # wherever the board powered up, so the move goes (only the soft limits hold)
    with rig.VirtualController(speedup=200, settings={22: 1}) as sim:
        d = connect(sim, limits=wide)
        d.unlock()
        d.set_zero(0.0, 0.0, 1.0)
        assert not d.homed
        d.move_to(x=5.0, feed=300)
        assert d.wait_idle().x == pytest.approx(5.0)
        d.close()


def test_a_single_move_past_marlins_soft_endstops_is_refused():
    """Marlin's soft endstops (M211), read when the frame is set, hold a single move as
    they hold a plan: the printer would stop at the wall and the driver lose its place."""
    wide = rig.SoftLimits(x=(-500, 500), y=(-500, 500), z=(-50, 50), z_floor=-50)
    with rig.VirtualController(dialect="marlin", speedup=200, start=(0, 0, 5)) as sim:
        d = connect(sim, "marlin", limits=wide)
        d.set_zero(0.0, 0.0, 5.0)
        sent = len(sim.lines)
        with pytest.raises(rig.PlanError, match=r"a move's x reaches 300 mm, outside the printer"):
            d.move_to(x=300.0, feed=300)
        assert len(sim.lines) == sent and d.position == (0.0, 0.0, 5.0)
        d.move_to(x=150.0, feed=300)
        assert d.wait_idle().x == pytest.approx(150.0)
        d.close()


def test_an_axis_driven_past_its_end_stalls_and_loses_steps():
    """No hard limits ($21=0): a move past the bench's end stalls the axis there; the
    board counts the steps it sent, so it reports the commanded position, and a move
    back moves the axis back by what was commanded (the steps lost stay lost)."""
    wide = rig.SoftLimits(x=(-500, 500), y=(-500, 500), z=(-50, 50), z_floor=-50)
    travel = ((0.0, 10.0), (0.0, 10.0), (-5.0, 5.0))
    with rig.VirtualController(speedup=200, travel=travel, start=(5.0, 5.0, 0.0)) as sim:
        d = connect(sim, limits=wide)
        d.set_zero(0.0, 0.0, 0.0)
        d.move_to(x=8.0, feed=300)  # 3 mm past the end at x = 10
        assert d.wait_idle().x == pytest.approx(8.0)
        assert sim.position[0] == pytest.approx(10.0)
        d.move_to(x=2.0, feed=300)
        assert d.wait_idle().x == pytest.approx(2.0)
        assert sim.position[0] == pytest.approx(4.0)  # 6 mm back from the end
        d.close()


def test_ok_means_queued_and_wait_idle_means_done(grbl):
    sim, d = grbl
    d.move_to(50.0, 0.0, 0.0, feed=60)  # 50 s at 60 mm/min; 0.25 s at speedup 200
    assert sim.state == "Run"
    assert d.wait_idle().state == "Idle" and sim.position == pytest.approx([50.0, 0.0, 0.0])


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
    with pytest.raises(rig.ControllerError, match=r"error:22 .* feed rate has not been set"):
        d.send("G1 X1")


def test_a_soft_limit_alarm_stops_and_locks_until_reset_and_unlocked():
    """Soft limits on the board ($20=1, needs homing $22=1): a target past its travel
    is ALARM:2, a critical event: GRBL takes nothing but a reset, then G-code is locked
    (error:9) until unlocked (the position kept). (The driver refuses such a move itself
    once the board has homed: the line is sent raw here, as another sender would.)"""
    wide = rig.SoftLimits(x=(-500, 500), y=(-500, 500), z=(-50, 50), z_floor=-50)
    with rig.VirtualController(speedup=200, settings={22: 1, 20: 1}) as sim:
        d = connect(sim, limits=wide)
        d.home()
        with pytest.raises(rig.AlarmError, match=r"ALARM:2: .*soft limit"):
            d.send("G90 G1 X50 F400")  # machine x > 0
            d.wait_idle()
        with pytest.raises(rig.RigTimeout):
            d.timeout = 0.3
            d.status()  # not even '?' until reset
        d.timeout = 2.0
        d.reset()
        with pytest.raises(rig.ControllerError, match=r"error:9"):
            d.send("G1 X1 F100")
        d.unlock()
        s = d.status()
        d.set_position(s.x, s.y, s.z)  # GRBL kept its position through the soft limit
        d.move_to(-5.0, -5.0, -5.0, feed=400)
        assert d.wait_idle().state == "Idle"
        d.close()


def test_an_alarm_mid_scan_is_an_error():
    with rig.VirtualController(speedup=200, faults=rig.Faults(alarm_after_lines=8)) as sim:
        d = connect(sim)
        d.set_zero(0.0, 0.0, 0.0)
        with pytest.raises(rig.AlarmError, match=r"ALARM:1: a hard limit"):
            for x in range(10):
                d.move_to(x, 0, 0)
                d.wait_idle()
        d.close()


def test_a_reset_mid_session_loses_the_position_and_stops_everything():
    """A power cycle (or a DTR reset) sets GRBL's position to 0 where the axes are: the
    driver sees the banner and refuses to move until the position is re-established."""
    with rig.VirtualController(speedup=200) as sim:
        d = connect(sim)
        d.set_zero(0.0, 0.0, 2.0)
        d.move_to(10.0, 0.0, 2.0)
        d.wait_idle()
        sim.power_cycle()
        with pytest.raises(rig.PositionLost, match=r"reset .* position is lost"):
            d.move_to(11.0, 0.0, 2.0)
            d.wait_idle()
        assert d.position is None
        sent = len(sim.lines)
        with pytest.raises(rig.PlanError, match=r"position is unknown"):
            d.move_to(12.0, 0.0, 2.0)
        assert len(sim.lines) == sent
        d.close()


def test_a_dropped_reply_times_out_cleanly():
    with rig.VirtualController(speedup=200, faults=rig.Faults(drop_reply_every=9)) as sim:
        d = connect(sim, timeout=0.3)
        t = time.monotonic()
        with pytest.raises(rig.RigTimeout, match=r"no answer within 0.3 s while waiting for 'ok'"):
            d.set_zero(0.0, 0.0, 0.0)
            for x in range(10):
                d.move_to(x, 0, 0)
        assert time.monotonic() - t < 2.0
        d.close()


def test_a_garbled_reply_is_not_taken_for_an_ok():
    with rig.VirtualController(speedup=200, faults=rig.Faults(garble_reply_every=6)) as sim:
        port = serial.Serial(sim.port, 115200, timeout=0.02)
        d = rig.MotionDriver(port, LIMITS, timeout=2.0)
        with pytest.raises(rig.RigTimeout, match=r"a garbled reply"):
            d.connect()
            d.set_zero(0.0, 0.0, 0.0)
            for x in range(10):
                d.move_to(x, 0, 0)
        d.close()


@pytest.mark.parametrize("line", ["ok", "error:22", "ALARM:3", "<Idle|MPos:0,0,0>", "[MSG:x]"])
def test_grbl_lines_are_not_garbage(line):
    assert not rig.dialect_of("grbl").garbled(line)


@pytest.mark.parametrize("line", ["ko", "~#ko", "rorre"])
def test_garbled_grbl_lines_are_recognised(line):
    assert rig.dialect_of("grbl").garbled(line)


def test_a_lost_connection_is_detected_not_waited_on():
    with rig.VirtualController(speedup=200, faults=rig.Faults(disconnect_after_lines=7)) as sim:
        d = connect(sim, timeout=5.0)
        d.set_zero(0.0, 0.0, 0.0)
        t = time.monotonic()
        with pytest.raises((rig.ConnectionLost, rig.RigTimeout)):
            for x in range(5):
                d.move_to(x, 0, 0)
        assert time.monotonic() - t < 6.0
        d.close()


def test_feed_hold_resume_and_reset(grbl):
    _sim, d = grbl
    d.move_to(40.0, 0.0, 0.0, feed=20)  # 120 s at 20 mm/min (of the board's time)
    d.clock.sleep(10.0)
    d.hold()
    d.clock.sleep(10.0)  # decelerating, then held
    held = d.status()
    assert held.state == "Hold" and 2.0 < held.x < 40.0
    d.clock.sleep(10.0)
    assert d.status().x == held.x  # it does not move while held
    d.resume()
    assert d.wait_idle().x == pytest.approx(40.0)
    d.move_to(0.0, 0.0, 0.0, feed=20)
    d.clock.sleep(4.0)
    banner = d.reset()  # mid-move: the position is unknown and GRBL alarms (ALARM:3)
    assert banner.startswith("Grbl") and d.position is None
    assert d.status().state == "Alarm"
    with pytest.raises(rig.PlanError, match="position is unknown"):
        d.move_to(1, 1, 0)


def test_marlin_resends_a_line_it_got_garbled():
    with rig.VirtualController(dialect="marlin", speedup=200) as sim:
        d = connect(sim, "marlin")
        d.set_zero(0.0, 0.0, 0.0)
        real = d._frame
        calls = {"n": 0}

        def corrupt_once(line):
            wire = real(line)
            calls["n"] += 1
            return wire.replace(b"X", b"Q", 1) if calls["n"] == 1 else wire

        d._frame = corrupt_once  # the first frame of the move arrives corrupted
        d.move_to(5, 5, 0, feed=300)
        d._frame = real
        assert d.wait_idle().x == pytest.approx(5.0)
        assert any(line.startswith("N") and "Q" in line for line in sim.lines)
        d.close()


def test_marlin_takes_the_next_line_under_the_number_of_one_lost_on_the_way():
    """A line that never reached the printer times out; the next goes out under the
    next number, the printer asks for the lost one's (Marlin's ``Resend: N``), and gets
    the line in flight under it: it runs, once (not asked for forever, as before)."""
    with rig.VirtualController(dialect="marlin", speedup=200) as sim:
        d = connect(sim, "marlin")
        d.set_zero(0.0, 0.0, 0.0)
        real = d._write
        lost = {"done": False}

        def lose_once(data):  # the first move's line is lost on the way
            if not lost["done"] and b"G1" in data:
                lost["done"] = True
                return
            real(data)

        d._write = lose_once
        with pytest.raises(rig.RigTimeout):
            d.move_to(5, 5, 0, feed=300)
        d._write = real
        d.move_to(2, 3, 0, feed=300)
        assert d.wait_idle().x == pytest.approx(2.0)
        # the lost line never arrived; the next came under the next number, was asked for
        # under the lost one's and ran under it
        moves = [ln.split(" ", 1) for ln in sim.lines if "G1" in ln]
        assert len(moves) == 2 and moves[0][1].split("*")[0] == moves[1][1].split("*")[0]
        assert int(moves[1][0][1:]) == int(moves[0][0][1:]) - 1
        assert "X5" not in sim.lines[-1] and sim.position[0] == pytest.approx(2.0)
        d.close()


def test_marlin_gets_a_garbled_m110_again_as_it_was():
    """M110, the first line after the port opens, restarts the numbering: garbled, it is
    sent again as N0 (not under the number the resend asks for, which left the driver's
    count and the printer's apart: the next line lost the position)."""
    import rig.dialects.marlin as marlin

    with rig.VirtualController(dialect="marlin", speedup=200) as sim:
        d = rig.MotionDriver(rig.open_port(sim.port, 115200), LIMITS, dialect="marlin",
                             timeout=2.0)  # fmt: skip
        real = marlin.checksummed
        once = {"done": False}

        def garble_first_m110(text):
            wire = real(text)
            if "M110" in text and not once["done"]:
                once["done"] = True
                return wire.replace(b"M110", b"M11O", 1)
            return wire

        marlin.checksummed = garble_first_m110
        try:
            d.connect()
        finally:
            marlin.checksummed = real
        d.set_zero(0.0, 0.0, 0.0)
        d.move_to(1, 2, 0, feed=300)
        assert d.wait_idle().y == pytest.approx(2.0) and once["done"]
        d.close()


def test_marlin_that_asks_for_a_line_it_answered_has_lost_the_position():
    with rig.VirtualController(dialect="marlin", speedup=200) as sim:
        d = connect(sim, "marlin")
        d.set_zero(0.0, 0.0, 0.0)
        d.move_to(1, 1, 0, feed=300)
        sim.board.expected_n -= 1  # it forgets that it ran the last line
        with pytest.raises(rig.PositionLost, match=r"asked for line .* though it answered ok"):
            d.move_to(2, 2, 0, feed=300)
        assert d.position is None
        d.close()


def test_marlin_asking_for_the_same_line_again_and_again_is_a_garbled_link(monkeypatch):
    import rig.dialects.marlin as marlin

    with rig.VirtualController(dialect="marlin", speedup=200) as sim:
        d = connect(sim, "marlin")
        d.set_zero(0.0, 0.0, 0.0)
        real = marlin.checksummed
        # every frame garbled on the way, resent ones too
        monkeypatch.setattr(marlin, "checksummed", lambda t: real(t).replace(b"X", b"Q", 1))
        with pytest.raises(rig.RigTimeout, match=r"asked for line \d+ 6 times"):
            d.move_to(5, 5, 0, feed=300)
        d.close()


def test_marlin_settings_are_read_and_its_rates_kept():
    """M503: Marlin's Z is slow (5 mm/s = 300 mm/min): a faster z feed is refused."""
    with rig.VirtualController(dialect="marlin", speedup=200) as sim:
        d = connect(sim, "marlin")
        assert d.machine.max_rate[2] == pytest.approx(300.0)
        d.set_zero(0.0, 0.0, 0.0)
        with pytest.raises(rig.PlanError, match=r"M203 Z=300 mm/min"):
            d.move_to(z=1.0, feed=400)
        d.close()


def test_marlin_soft_endstops_refuse_a_plan_beyond_them():
    """M211 reports the printer's box in the frame G92 set: a plan past it is refused
    (Marlin would stop every move at the box's wall, silently)."""
    travel = ((0.0, 200.0), (0.0, 200.0), (-20.0, 20.0))
    with rig.VirtualController(dialect="marlin", speedup=200, travel=travel,
                               start=(10.0, 10.0, 5.0)) as sim:  # fmt: skip
        d = connect(sim, "marlin")
        d.set_zero(0.0, 0.0, 1.0)  # the mark: the box is -10..190, -10..190, -24..16 now
        assert d.status().x == pytest.approx(0.0)
        d.check_travel([(0, 0, 1), (150, 150, -0.5)])  # inside
        with pytest.raises(rig.PlanError, match=r"plan's x reaches 195 mm, outside the "
                           r"printer's soft endstops -10\.\.190 mm \(M211\)"):  # fmt: skip
            d.check_travel([(0, 0, 1), (195, 0, 1)])
        d.send("M211 S0")  # endstops off: the host's own limits are all there is
        d.check_travel([(0, 0, 1), (195, 0, 1)])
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
        d.set_zero(0.0, 0.0, 0.0)
        try:
            d.run(points, feed=300)
        except rig.SoftLimitError:
            assert not any(line.startswith("G90G1") for line in sim.lines)
        else:
            d.wait_idle()
        for line in sim.lines:
            if line.startswith("G90G1"):
                x, y, z = (float(v) for v in line[5:].replace("X", " ").replace("Y", " ")
                           .replace("Z", " ").split("F")[0].split())  # fmt: skip
                assert 0 <= x <= 60 and 0 <= y <= 40 and -1 <= z <= 5
        inside = all(0 <= p[0] <= 60 and 0 <= p[1] <= 40 and -1 <= p[2] <= 5 for p in points)
        sent = sum(line.startswith("G90G1") for line in sim.lines)
        assert sent == (len(points) if inside else 0)
        np.testing.assert_allclose(sim.position, points[-1] if inside else [0, 0, 0], atol=1e-3)
        d.close()


@pytest.mark.parametrize("dialect", ["grbl", "marlin"])
def test_a_missed_banner_is_asked_for_again(dialect):
    """Open the port, let the banner come and go, then connect: the driver asks again."""
    with rig.VirtualController(dialect=dialect, speedup=200) as sim:
        port = serial.Serial(sim.port, 115200, timeout=0.02)
        time.sleep(0.4)
        port.reset_input_buffer()  # the banner is gone
        d = rig.MotionDriver(port, LIMITS, dialect=dialect)
        banner = d.connect(banner_timeout=2.0)
        assert banner.startswith(("Grbl", "FIRMWARE_NAME", "start"))
        d.close()
