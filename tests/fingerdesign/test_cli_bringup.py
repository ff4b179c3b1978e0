"""Bringing a rig up: jog, probe (z_contact) and monitor, on the virtual rig.

The virtual bench's plate has its first contact at z = 0 (what `sim` says); a rig
file's z_contact is only a guess until probed.
"""

import json

import pytest

import fingerdesign as fd
import rig
from fingerdesign._design import default_design
from fingerdesign._predict import default_plate_origin
from fingerdesign.cli import main


def jog(capsys, *commands, extra=()):
    argv = ["jog", "--speedup", "20", *extra]
    for c in commands:
        argv += ["--do", c]
    assert main(argv) == 0
    return capsys.readouterr().out.splitlines()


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
    )
    assert out[0].endswith("position UNKNOWN (say 'here X Y Z')")
    assert out[1] == "stepped up 2 mm (position unknown)"
    assert out[2].startswith("refused: the position is unknown: only upward z steps")
    assert out[4] == "at x 1.000 y 0.000 z 3.000 mm"
    assert out[5] == "at x 3.000 y 4.000 z 1.000 mm"
    assert out[6] == "refused: z=-5 mm is below the floor z_floor=-0.65 mm (the plate)"
    assert out[7] == "refused: z=-49 mm is outside the soft limits -5..20 mm"
    assert out[8] == "refused: feed=0 mm/min must be > 0"
    assert out[9] == "Idle at x 3.000 y 4.000 z 1.000 mm; position known"


def test_jog_holds_resumes_and_cancels(capsys):
    out = jog(capsys, "here 0 0 1", "hold", "resume", "cancel", "unlock", "home", "bogus 1")
    assert out[1:5] == ["held", "resumed", "cancelled", "unlocked"]
    assert out[5].startswith("refused: the board has homing disabled ($22=0, stock GRBL)")
    assert out[6].startswith("refused: jog: unknown command 'bogus 1'")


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
