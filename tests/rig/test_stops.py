"""Every way out of a motion command stops the machine, on a virtual GRBL 1.1 that holds,
resumes and resets as GRBL's documentation says.

An interrupt is injected at a moment of the virtual rig's simulated clock
(``rig.Faults(interrupt_at_s=)``: the operator's Ctrl-C, KeyboardInterrupt in the host's
wait through the clock), so that 20 moments spread evenly over a jog move, a probe's
descent or a scan land where they are meant to, on any machine. No signal is sent (a
SIGINT here fails the test): the clock hands the interrupt over.
"""

import signal

import numpy as np
import pytest

import rig
from rig._kinematics import path_time
from tests.rig.test_scan import PLAN, SETUP, Dots, virtual_rig

MOMENTS = np.linspace(0.02, 0.98, 20)  #: where in a motion the interrupt comes


@pytest.fixture(autouse=True)
def no_signal():
    """The clock's hand-off, not the fallback SIGINT, interrupts the host here."""

    def signalled(signum, frame):
        raise AssertionError("SIGINT came: the clock did not hand the interrupt over")

    before = signal.signal(signal.SIGINT, signalled)
    yield
    signal.signal(signal.SIGINT, before)


def stopped_after(board, t_int: float) -> None:
    """The board ended still (Idle, or a completed hold), within 1 s of the interrupt."""
    assert board.state in ("Idle", "Hold", "Alarm"), board.state
    assert board.state != "Hold" or board.board.planner.stopped
    assert board.clock.now() - t_int <= 1.0


@pytest.mark.parametrize("frac", MOMENTS)
def test_ctrl_c_in_a_jog_move_stops_the_axes_and_keeps_the_position_right(frac):
    with rig.VirtualController(start=(0, 0, 5)) as board:
        drv = rig.MotionDriver(rig.open_port(board.port, 115200), rig.SoftLimits())
        with pytest.raises(KeyboardInterrupt) as err, drv:
            drv.connect()
            jog = rig.Jogger(drv, feed=200)
            jog.command("here 0 0 5")
            t_int = drv.clock.now() + frac * path_time(drv.machine, (0, 0, 5), [((60, 0, 5), 200)])
            board.faults = rig.Faults(interrupt_at_s=t_int)
            jog.command("to 60 0 5")
        stopped_after(board, t_int)
        assert str(err.value).startswith("stopped (Ctrl-C); the axes stopped at x ")
        # a hold completed, then a reset dropped the rest: GRBL keeps the position over it
        assert drv.position == pytest.approx(tuple(board.position), abs=1e-3)
        assert 0 < board.position[0] < 60 and "60.0000" not in board.lines[-1]
        assert not drv.port.is_open


@pytest.mark.parametrize("frac", MOMENTS)
def test_ctrl_c_in_a_probe_descent_stops_the_axes(frac):
    field = Dots()
    sensor = rig.VirtualSensor(field)
    with rig.VirtualController(sensor=sensor, start=(0, 0, 1)) as board:
        reader = rig.SensorReader(rig.open_port(board.sensor.port, 500000))
        drv = rig.MotionDriver(rig.open_port(board.port, 115200), rig.SoftLimits(z_floor=-0.6))
        with pytest.raises(KeyboardInterrupt), drv:
            drv.connect()
            drv.set_zero(0.0, 0.0, 1.0)
            # over the dot and its baseline (7.4 s), then 50 steps of 1 s down to it (each a
            # move, a look that it ended, and the signal read over a step of the clock)
            board.faults = rig.Faults(interrupt_at_s=drv.clock.now() + 7.5 + frac * 49.0)
            rig.probe_contact(drv, reader, (9.0, 5.5, 1.0), step=0.02)
        stopped_after(board, board.faults.interrupt_at_s)
        assert board.position[2] < 1.0  # (it was on its way down)
        assert drv.position == pytest.approx(tuple(board.position), abs=1e-3)


@pytest.mark.parametrize("frac", MOMENTS)
def test_ctrl_c_in_a_scan_stops_the_axes_and_the_scan_resumes(tmp_path, frac):
    plan = rig.DiscretePlan(origin=(8.0, 5.0), nx=4, ny=1, touch_depth=0.5, period=0.0)
    duration = plan.duration(rig.Machine())
    out = tmp_path / "s"
    with virtual_rig(Dots()) as board:
        board.faults = rig.Faults(interrupt_at_s=2.5 + frac * duration)  # (after the baseline)
        with pytest.raises(KeyboardInterrupt) as err:
            rig.run_scan(plan, out, board.port, board.sensor.port, setup=SETUP)
        stopped_after(board, board.faults.interrupt_at_s)
        assert not str(err.value) or "the axes" in str(err.value)  # (if it had to stop them)
        if (out / "scan.json").exists():  # the recording intact: it resumes to the end
            board.faults = rig.Faults()
            res = rig.run_scan(plan, out, board.port, board.sensor.port, setup=SETUP,
                               resume=True, rezero=True)  # fmt: skip
            assert len(rig.ScanRecord(out).completed()) == 4 and res["total"] == 4


def test_the_virtual_grbl_holds_in_idle_and_runs_no_line_until_resumed():
    """GRBL 1.1: '!' executes in IDLE too (Hold:0 at once), and a held GRBL runs no line
    (its main loop is suspended): a move sent meanwhile waits, unanswered, until '~'."""
    import serial

    with rig.VirtualController(speedup=20) as board:
        port = serial.Serial(board.port, 115200, timeout=0.5)  # (a client of its own, real time)
        port.read_until(b"]\r\n")
        port.write(b"!")
        port.write(b"?")
        assert port.read_until(b">\r\n").startswith(b"<Hold:0|")
        port.write(b"G91 G1 X1 F300\n")
        assert port.read(64) == b""  # no ok while held
        port.write(b"~")
        assert port.read_until(b"ok\r\n").endswith(b"ok\r\n")
        port.close()


def test_hold_is_a_state_the_driver_knows():
    with rig.VirtualController(start=(0, 0, 1)) as board:
        with rig.MotionDriver(rig.open_port(board.port, 115200), rig.SoftLimits()) as drv:
            drv.connect()
            drv.set_zero(0, 0, 1)
            jog = rig.Jogger(drv)
            assert jog.command("hold").startswith("held")
            assert jog.command("status").startswith("Hold:0 at x 0.000")
            with pytest.raises(rig.PlanError, match=r"held: a move would wait until the hold "
                               r"ends; resume first \('resume'\)"):  # fmt: skip
                jog.command("to 1 0 1")
            assert not any(ln.startswith("G90G1X1") for ln in board.lines)  # nothing sent
            assert jog.command("resume") == "resumed"
            assert jog.command("to 1 0 1") == "at x 1.000 y 0.000 z 1.000 mm"
            jog.command("hold")
        assert board.state == "Idle"  # the way out released the hold (and dropped nothing)


def test_a_marlin_board_is_stopped_with_a_quick_stop():
    with rig.VirtualController(dialect="marlin", start=(0, 0, 5)) as board:
        drv = rig.MotionDriver(rig.open_port(board.port, 115200), rig.SoftLimits(),
                               dialect="marlin")  # fmt: skip
        with pytest.raises(KeyboardInterrupt) as err, drv:
            drv.connect()
            drv.set_zero(0, 0, 5)
            board.faults = rig.Faults(interrupt_at_s=drv.clock.now() + 2.0)
            drv.move_to(60, 0, 5, feed=600)
            drv.wait_idle()
        assert any("M410" in ln for ln in board.lines)
        assert "steps may have been lost" in str(err.value)
        assert 0 < board.position[0] < 60 and board.board.planner.idle
        assert drv.position is None


def test_words_follow_the_board():
    with rig.VirtualController(start=(0, 0, 1)) as board:
        with rig.MotionDriver(rig.open_port(board.port, 115200), rig.SoftLimits()) as drv:
            drv.connect()
            with pytest.raises(rig.PlanError, match=r"it has homing disabled \(\$22=0"):
                drv.home()
            alarm = drv._alarm("ALARM:3")  # a reset in motion, on a board that cannot home
            assert "re-home" not in str(alarm) and "set it again at the mark" in str(alarm)
            drv.settings.pop(22)  # a board that did not say
            with pytest.raises(rig.PlanError, match=r"it did not say that it can \(\$\$ gave no"):
                drv.home()


def test_a_scan_refused_before_it_moves_can_be_run_again_as_it_was(tmp_path):
    """zero = "home" on a board that cannot: nothing recorded, nothing moved; the advice
    is the same command again (a --resume would then ask for --rezero)."""
    out = tmp_path / "s"
    setup = rig.RigSetup(zero="home", poll=0.002, timeout=0.5)
    with virtual_rig(Dots()) as board:
        with pytest.raises(rig.ScanStopped, match=r"did not start .*cannot home.*nothing was "
                           r"recorded: fix that, then run the same command again"):  # fmt: skip
            rig.run_scan(PLAN, out, board.port, board.sensor.port, setup=setup)
    assert not (out / "scan.json").exists()
    small = rig.DiscretePlan(origin=(8.0, 5.0), nx=2, ny=1, period=0.0)
    with virtual_rig(Dots()) as board:
        assert rig.run_scan(small, out, board.port, board.sensor.port, setup=SETUP)["done_now"]


def test_a_board_that_kept_its_position_is_not_zeroed_away_from_the_mark(tmp_path):
    """A board not reset by its port's opening still knows where the finger is: a scan
    that would take its zero at the mark while the finger stands elsewhere is refused."""
    small = rig.DiscretePlan(origin=(8.0, 5.0), nx=2, ny=1, period=0.0)
    with virtual_rig(Dots(), reset_on_open=False) as board:
        with rig.MotionDriver(rig.open_port(board.port, 115200), SETUP.limits) as drv:
            drv.connect()
            drv.set_zero(*SETUP.mark)
            rig.Jogger(drv).command("to 3 2 1")  # the owner moved it, and forgot
        before = len(board.lines)
        with pytest.raises(rig.ScanStopped, match=r"says the finger is at x 3.000 y 2.000 z "
                           r"1.000 mm, 3.000 mm from the rig's mark \(0, 0, 1\).*fingerdesign "
                           r"jog: to 0 0 1"):  # fmt: skip
            rig.run_scan(small, tmp_path / "a", board.port, board.sensor.port, setup=SETUP)
        assert not any(ln.startswith("G10") for ln in board.lines[before:])  # no zero taken
        with rig.MotionDriver(rig.open_port(board.port, 115200), SETUP.limits) as drv:
            drv.connect()
            drv.set_position(3, 2, 1)  # (where the board says it is)
            rig.Jogger(drv).command("to 0 0 1")
        res = rig.run_scan(small, tmp_path / "b", board.port, board.sensor.port, setup=SETUP)
        assert res["done_now"] == 2


class Depths:
    """A plate whose first contact is at world z = 0 (strain from there down), that
    remembers how deep the finger went."""

    def __init__(self) -> None:
        self.deepest = -np.inf

    def __call__(self, x, y, depth):
        d = np.asarray(depth, dtype=float)
        self.deepest = max(self.deepest, float(d.max()))
        return 0.02 * np.clip(d, 0, None)[:, None] * np.ones((1, 3))


def test_probe_write_leaves_the_finger_at_the_new_mark_and_the_scan_touches_as_planned(
    tmp_path,
):
    """The rig file guessed z_contact = 0.3 (the mark 1 mm above: 1.3); the plate's contact
    is at 0. After probe --write the finger stands at the mark the file now defines, so a
    scan's zero there makes its touches as deep below the measured contact as planned."""
    path = tmp_path / "rig.toml"
    path.write_text("# my bench\n[rig]\nz_contact = 0.3\npoll = 0.002\n")
    path.chmod(0o640)
    setup = rig.RigSetup.from_toml(path)
    field = Depths()
    with rig.VirtualController(sensor=rig.VirtualSensor(field), start=setup.mark) as board:
        sensor = rig.SensorReader(rig.open_port(board.sensor.port, 500000))
        with rig.MotionDriver(rig.open_port(board.port, 115200), setup.limits) as drv:
            drv.connect()
            rig.establish_position(drv, setup)
            out = rig.probe_to_mark(drv, sensor, setup, (4, 2), step=0.02, rig_file=path)
        sensor.port.close()
        new = rig.RigSetup.from_toml(path)
        assert abs(new.z_contact) <= 0.05 and out["mark_mm"] == list(new.mark)
        assert board.position == pytest.approx(list(new.mark), abs=1e-6)  # where it says
        assert path.stat().st_mode & 0o777 == 0o640 and "# my bench" in path.read_text()
        field.deepest = -np.inf
        plan = rig.DiscretePlan(origin=(0.0, 0.0), nx=2, ny=1, touch_depth=0.5, period=0.0,
                                z_contact=new.z_contact, clearance=new.clearance)  # fmt: skip
        rig.run_scan(plan, tmp_path / "s", board.port, board.sensor.port, setup=new)
    assert field.deepest == pytest.approx(0.5 - new.z_contact, abs=0.01)


def test_probe_write_refuses_a_read_only_rig_file_before_anything_moves(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text("[rig]\nz_contact = 0.3\n")
    path.chmod(0o444)
    setup = rig.RigSetup.from_toml(path)
    with rig.VirtualController(sensor=rig.VirtualSensor(Depths()), start=setup.mark) as board:
        sensor = rig.SensorReader(rig.open_port(board.sensor.port, 500000))
        with rig.MotionDriver(rig.open_port(board.port, 115200), setup.limits) as drv:
            drv.connect()
            rig.establish_position(drv, setup)
            sent = len(board.lines)
            with pytest.raises(rig.PlanError, match=r"is read-only: z_contact is not written"):
                rig.probe_to_mark(drv, sensor, setup, (4, 2), rig_file=path)
            assert len(board.lines) == sent
        sensor.port.close()
    assert path.read_text() == "[rig]\nz_contact = 0.3\n"


def test_ctrl_c_in_a_blind_jog_stops_the_axes():
    """Just connected (the position unknown), an upward step is the board's own jog:
    interrupted, it is cancelled too."""
    with rig.VirtualController(start=(0, 0, 1)) as board:
        drv = rig.MotionDriver(rig.open_port(board.port, 115200), rig.SoftLimits())
        with pytest.raises(KeyboardInterrupt), drv:
            drv.connect()
            board.faults = rig.Faults(interrupt_at_s=drv.clock.now() + 1.0)
            rig.Jogger(drv, feed=100).command("z+10")
        stopped_after(board, board.faults.interrupt_at_s)
        assert 1.0 < board.position[2] < 11.0 and board.state == "Idle"


def test_a_reset_in_a_cycle_is_an_alarm_whatever_its_speed_then():
    """GRBL's mc_reset judges motion by the state (a cycle, a jog, homing, a hold still
    decelerating), not by the speed at that instant."""
    from rig.sim.grbl import GrblBoard

    said = []
    board = GrblBoard(said.append)
    board.receive(b"G1 X5 F300\n")
    board.step(0.0)  # queued, not yet under way: Run at zero speed
    assert board.state == "Run" and board.planner.speed == 0.0
    said.clear()
    board.receive(b"\x18")
    assert said[0] == "ALARM:3" and board.state == "Alarm"


def test_a_ctrl_c_no_host_took_does_not_reach_the_next_session():
    """A host whose last wait ended at the very moment leaves without taking it: the next
    one to open the board is not interrupted (by the clock, nor by a late signal)."""
    with rig.VirtualController(start=(0, 0, 1)) as board:
        drv = rig.MotionDriver(rig.open_port(board.port, 115200), rig.SoftLimits())
        drv.connect()
        board.faults = rig.Faults(interrupt_at_s=drv.clock.now() + 1.0)
        drv.clock.sleep(1.0)  # ends at the moment: nothing of the host waits then
        drv.port.close()
        with rig.MotionDriver(rig.open_port(board.port, 115200), rig.SoftLimits()) as again:
            again.connect()
            again.dwell(6.0)  # past the late signal's 5 s
            again.wait_idle()
