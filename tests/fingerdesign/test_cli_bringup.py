"""Bringing a rig up: jog, probe (z_contact) and monitor, on the virtual rig.

The virtual bench's plate has its first contact at z = 0 (what `sim` says); a rig
file's z_contact is only a guess until probed.
"""

import json
import signal
import subprocess
import time

import pytest
import serial

import fingerdesign as fd
import rig
from fingerdesign._design import default_design
from fingerdesign._records import default_plate_origin
from fingerdesign.cli import main
from tests._cli import CLI


def jog(capsys, *commands, extra=(), refused=0):
    """The answers to ``commands``; the status is 2, and says so, when any was refused."""
    argv = ["jog", "--speedup", "20", *extra]
    for c in commands:
        argv += ["--do", c]
    status = main(argv)
    captured = capsys.readouterr()
    out = captured.out.splitlines()
    assert sum(line.startswith("refused: ") for line in out) == refused
    if refused:
        assert status == 2 and captured.err.count("\n") == 1
        assert captured.err.startswith(f"fingerdesign: error: jog: {refused} command(s) refused")
    else:
        assert (status, captured.err) == (0, "")
    return out


def test_jog_moves_blind_only_up_then_inside_the_soft_limits(capsys):
    out = jog(
        capsys,
        "status",  # just connected: opening the port reset the board
        "z+2",  # up, blind: allowed
        "x+1",  # anything else blind: refused
        "here 0 0 3",  # the owner says where the finger is
        "x+1 ",
        "to 3 4 1",
        "to 3 4 -5",  # below the plate's floor
        "z-50",
        "feed 0",
        "status",
        refused=4,
    )
    assert out[0].endswith("position UNKNOWN (say 'here X Y Z')")
    assert out[1] == "stepped up 2 mm (position unknown)"
    assert out[2].startswith("refused: the position is unknown: only upward z steps")
    assert out[4] == "at x 1.000 y 0.000 z 3.000 mm"
    assert out[5] == "at x 3.000 y 4.000 z 1.000 mm"
    assert out[6] == "refused: z=-5 mm is below the floor z_floor=-0.65 mm (the plate)"
    assert out[7] == "refused: z=-49 mm is outside the soft limits -5..20 mm"
    assert out[8].startswith("refused: feed=0 mm/min must be in 0.1..500 mm/min")
    assert out[9] == "Idle at x 3.000 y 4.000 z 1.000 mm; position known"


def test_jog_does_not_let_the_work_frame_walk_past_the_soft_limits(capsys):
    """'here' said again of a known position moves the work frame: each move then within
    the soft limits of a frame declared again and again, the finger walked past them (a
    red team's 'here 0 0 20', 'to 0 0 -0.6', twice: 40 mm below the floor). Once the
    position is known, 'here' corrects it by at most 1 mm in all."""
    out = jog(
        capsys,
        "here 0 0 20",
        "to 0 0 -0.6",
        "here 0 0 20",  # (20.6 mm off what the host knows: refused)
        "to 0 0 -0.6",  # (there already: stays)
        "here 0.2 0 -0.1",  # a correction (0.5 mm)
        "here 0.2 0 0.5",  # and another, 0.6 mm more: 1.1 mm in all, refused
        "status",
        refused=2,
    )
    assert out[2].startswith(
        "refused: jog: the finger is known to be at x 0.000 y 0.000 "
        "z -0.600 mm; 'here 0 0 20' would move the work frame by 20.6 mm"
    )
    assert out[3] == "at x 0.000 y 0.000 z -0.600 mm"
    assert out[4].startswith("the finger is at x 0.2 y 0 z -0.1 mm")
    assert out[5].startswith(
        "refused: jog: the finger is known to be at x 0.200 y 0.000 z "
        "-0.100 mm; 'here 0.2 0 0.5' would move the work frame by 0.6 mm"
    )
    assert out[6] == "Idle at x 0.200 y 0.000 z -0.100 mm; position known"


def test_jog_holds_resumes_and_cancels(capsys):
    out = jog(capsys, "here 0 0 1", "hold", "to 1 0 1", "status", "resume", "to 1 0 1",
              "cancel", "unlock", "home", "bogus 1", refused=3)  # fmt: skip
    assert out[1].startswith("held: no move runs until 'resume'")
    # held, a move is refused at once (GRBL would not answer it until resumed)
    assert out[2].startswith("refused: held: a move would wait until the hold ends; resume")
    assert out[3].startswith("Hold:0 at x 0.000 y 0.000 z 1.000 mm; position known; held")
    assert out[4:6] == ["resumed", "at x 1.000 y 0.000 z 1.000 mm"]
    assert out[6] == "cancelled: the axes stand at x 1.000 y 0.000 z 1.000 mm"
    assert out[7] == "unlocked"
    assert out[8].startswith("refused: the board cannot home: it has homing disabled ($22=0")
    assert out[9].startswith("refused: jog: unknown command 'bogus 1'")


def test_jog_leaves_a_held_board_still_when_its_commands_run_out(capsys):
    """The end of the commands (stdin closed) with the board held: the way out stops it
    (the hold is completed and the board reset, the queued move dropped)."""
    out = jog(capsys, "here 0 0 1", "hold", "to 5 0 1", refused=1)  # (held: refused)
    assert out[-1].startswith("stopped: the axes stopped at x 0.000 y 0.000 z 1.000 mm")


def test_probe_finds_the_plate_and_writes_it_into_the_rig_file(capsys, tmp_path):
    rig_file = tmp_path / "rig.toml"
    rig_file.write_text("# my bench\n[rig]\nz_contact = 0.3   # a guess\nfeed = 500.0\n")
    assert main(["probe", "--rig", str(rig_file), "--write", "--json", "--speedup", "20"]) == 0
    res = json.loads(capsys.readouterr().out)
    # the plate's first contact is at z 0; the sensor rises within a step or two of it
    assert -0.06 <= res["z_contact_mm"] <= 0.02 and res["first_signal_mm"] < res["z_contact_mm"]
    assert res["written"] == str(rig_file)
    text = rig_file.read_text()
    assert f"z_contact = {res['z_contact_mm']:.4f}   # a guess" in text and "# my bench" in text
    assert rig.RigSetup.from_toml(rig_file).z_contact == pytest.approx(res["z_contact_mm"])


@pytest.mark.parametrize("plate_z", [-0.3, 0.2])
def test_probe_follows_where_the_plate_is(plate_z):
    """The API under the command: the probe measures, it does not assume."""
    design = default_design()
    field = fd.strain_field(design)
    setup = rig.RigSetup(z_contact=plate_z + 0.4, poll=0.01)  # the guess, 0.4 mm high
    with fd.virtual_rig(design, field, speedup=20, z_contact=plate_z, start=setup.mark) as sim:
        with (
            rig.open_port(sim.port, 115200) as m,
            rig.open_port(sim.sensor.port, 500000) as s,
        ):
            drv = rig.MotionDriver(m, setup.limits, timeout=2.0)
            drv.connect()
            drv.set_zero(*setup.mark)  # the finger stands at the mark
            x, y = default_plate_origin(design)
            res = rig.probe_contact(drv, rig.SensorReader(s), (x, y, setup.mark[2]))
            assert drv.position == pytest.approx((x, y, setup.mark[2]))  # backed off
    assert res.z_contact == pytest.approx(plate_z, abs=0.06)


def test_probe_refuses_to_go_below_the_floor(capsys, tmp_path):
    rig_file = tmp_path / "rig.toml"
    rig_file.write_text("[rig]\nz_contact = 2.0\n[rig.limits]\nz_floor = 1.5\n")
    assert main(["probe", "--rig", str(rig_file), "--speedup", "20", "--step", "0.1"]) == 2
    err = capsys.readouterr().err
    assert "no contact down to the soft limits' floor z=1.5 mm" in err and err.count("\n") == 1


def test_monitor_reports_the_stream(capsys):
    assert main(["monitor", "--seconds", "1", "--speedup", "5", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["rate_hz"] == 500 and r["strips"] == 3 and r["frames"] >= 500
    assert r["dropped"] == r["corrupted"] == 0
    assert all(1.0 < v < 4.0 for v in r["level_v"]) and all(0.5 < n < 10 for n in r["noise_mv"])


def sim_board(*extra):
    """`fingerdesign sim --no-reset` in a process of its own (real time): its ports, once
    it says its sensor streams (it computes its world after the ports are up: on a busy
    machine a probe started at once found a silent sensor)."""
    p = subprocess.Popen(
        [*CLI, "sim", "--json", "--no-reset", "--speedup", "5", "--seconds", "120", *extra],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    ports = json.loads(p.stdout.readline())
    assert json.loads(p.stdout.readline())["ready"] is True
    return p, ports


def board_state(port: str) -> bytes:
    """The board's state, asked by hand (opening its port does not reset it)."""
    with serial.Serial(port, 115200, timeout=1) as s:
        s.reset_input_buffer()
        s.write(b"?")
        return s.read_until(b">").split(b"|")[0]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_an_interrupted_jog_move_stops_the_axes_before_the_port_closes(sig):
    """Ctrl-C (or SIGTERM) 3 s into `to 60 0 5` on a board that is not reset by its port's
    opening: jog stops the axes (feed hold, then a soft reset) before it closes the port,
    says where, and the board stands still after it."""
    sim, ports = sim_board()
    try:
        p = subprocess.Popen(
            [*CLI, "jog", "--motion-port", ports["motion_port"], "--do", "here 0 0 5",
             "--do", "to 60 0 5"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        assert p.stdout.readline().startswith("the finger is at x 0 y 0 z 5 mm")
        time.sleep(3.0)  # (at 5x: some 15 s of the board's 18 s move)
        p.send_signal(sig)
        _, err = p.communicate(timeout=60)
        assert p.returncode == (130 if sig == signal.SIGINT else 143), err
        (line,) = err.strip().splitlines()
        said = "Ctrl-C" if sig == signal.SIGINT else "SIGTERM"
        assert line.startswith(f"fingerdesign: stopped ({said}); the axes stopped at x "), line
        x = float(line.split("stopped at x ")[1].split()[0])
        assert 5 < x < 60  # (stopped on its way)
        assert board_state(ports["motion_port"]) == b"<Idle"  # still: not on towards x 60
    finally:
        sim.send_signal(signal.SIGINT)
        sim.communicate(timeout=30)


def test_probe_write_leaves_the_finger_at_the_mark_the_rig_file_now_defines(capsys, tmp_path):
    """probe --write on a board that is not reset by its port's opening (so its position
    can be asked afterwards): the finger ends at the rig file's new mark, not over the
    probed dot, so a scan that takes its zero at the mark takes it where the finger is."""
    rig_file = tmp_path / "rig.toml"
    rig_file.write_text("[rig]\nz_contact = 0.3   # a guess\n")
    rig_file.chmod(0o640)
    sim, ports = sim_board()
    try:
        probe = main(["probe", "--rig", str(rig_file), "--write", "--json",
                      "--motion-port", ports["motion_port"], "--sensor-port",
                      ports["sensor_port"]])  # fmt: skip
        assert probe == 0
        res = json.loads(capsys.readouterr().out)
        new = rig.RigSetup.from_toml(rig_file)
        assert res["mark_mm"] == list(new.mark) and res["at_mm"] != [0.0, 0.0]
        assert rig_file.stat().st_mode & 0o777 == 0o640  # its own mode kept
        with serial.Serial(ports["motion_port"], 115200, timeout=1) as s:
            s.write(b"?")  # where the board's axes are: in the frame the probe set
            report = s.read_until(b">").decode()
        x, y, z = (float(v) for v in report.split("MPos:")[1].split("|")[0].split(","))
        # the probe's frame: the finger powered up (MPos 0) where the old mark (0, 0, 1.3) is
        assert (x, y) == (0.0, 0.0) and z + 1.3 == pytest.approx(new.mark[2], abs=2e-3)
    finally:
        sim.send_signal(signal.SIGINT)
        sim.communicate(timeout=30)


def test_a_hold_is_refused_where_the_firmware_has_none_and_the_session_goes_on(capsys, tmp_path):
    """Marlin has no feed hold over its serial line: its M0 and M108 each answer an ok the
    driver did not read, and the next command took them for its own ("M114 gave no
    position", the session ended). Refused, the session goes on as before."""
    rig_file = tmp_path / "marlin.toml"
    rig_file.write_text('[rig]\ndialect = "marlin"\n')
    out = jog(capsys, "hold", "resume", "status", "z+1", "status",
              extra=["--rig", str(rig_file)], refused=2)  # fmt: skip
    assert out[0] == (
        "refused: marlin has no feed hold over its serial line: 'cancel' stops the axes "
        "(a quick stop; the position is then unknown)"
    )
    assert out[1] == "refused: marlin has no feed hold: nothing is held to resume"
    assert out[2].startswith("Idle at x 0.000 y 0.000 z 0.000 mm")
    assert out[4].startswith("Idle at x 0.000 y 0.000 z 1.000 mm")


def test_jog_feeds_below_what_a_line_can_say_are_refused_with_their_unit(capsys):
    out = jog(capsys, "feed nan", "feed 0.05", "feed 0.1", refused=2)
    assert out[0] == "refused: jog: feed F takes 1 finite number(s) (mm/min)"
    assert out[1].startswith("refused: feed=0.05 mm/min must be in 0.1..")
    assert out[2] == "feed 0.1 mm/min"
    assert main(["jog", "--feed", "1e-300", "--do", "status"]) == 2
    assert ">= 0.1 and <= 100000 (F0.1: the slowest" in capsys.readouterr().err


def test_blind_steps_up_add_up_to_a_bound_until_the_position_is_known(capsys):
    """Blind, the soft limits cannot be checked: one step is at most 10 mm, and all of them
    at most 20 mm (a script of blind steps carried the finger as far as it liked)."""
    out = jog(capsys, "z+10", "z+9.5", "z+1", "here 0 0 3", "z+1", refused=1)
    assert out[:2] == [
        "stepped up 10 mm (position unknown)",
        "stepped up 9.5 mm (position unknown)",
    ]
    assert out[2] == (
        "refused: the position is unknown and 19.5 mm were stepped up blind: at most 20 mm in "
        "all are taken; say where the finger is ('here X Y Z') or home first"
    )
    assert out[4].startswith("at x 0.000 y 0.000 z 4.000 mm")
