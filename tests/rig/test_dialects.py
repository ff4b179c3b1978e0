"""Controller dialects as objects: a third firmware is one module and its virtual board.

A toy firmware, GRBL's protocol behind another greeting and another way to be woken,
registered here as a user's module would register it: the driver, the set-up, the
bring-up's jog and the virtual rig take it by name, and only what it says is used
(the driver waits for its greeting, not GRBL's).
"""

import numpy as np
import pytest

import rig
from rig.dialects import Grbl

LIMITS = rig.SoftLimits(x=(0.0, 60.0), y=(0.0, 40.0), z=(-5.0, 5.0), z_floor=-1.0)


class Toy(Grbl):
    """GRBL's lines, but it greets ("Toy 0.1") only when asked its build ($I)."""

    name = "toy"
    banner = "Toy"
    wake = b"$I\n"


def toy_board(say, **kw):
    """GRBL's virtual board as the toy: silent where GRBL greets, greeting for $I."""

    def as_toy(line: str) -> None:
        if line.startswith("[VER:"):
            say("Toy 0.1 ['$' for help]")
        elif not line.startswith("Grbl "):
            say(line)

    return rig.sim.BOARDS["grbl"](as_toy, **kw)


@pytest.fixture
def toy():
    rig.register_dialect(Toy())
    rig.sim.register_board("toy", toy_board)
    try:
        yield
    finally:
        del rig.DIALECTS["toy"], rig.sim.BOARDS["toy"]


def test_a_registered_firmware_drives_the_virtual_rig(toy):
    with rig.VirtualController(dialect="toy", speedup=200) as board:
        drv = rig.MotionDriver(rig.open_port(board.port, 115200), LIMITS, dialect="toy")
        with drv:
            assert drv.connect().startswith("Toy 0.1") and drv.dialect == "toy"
            rig.establish_position(drv, rig.RigSetup(limits=LIMITS, dialect="toy"))
            assert drv.position == (0.0, 0.0, 1.0)  # the mark (a stock board cannot home)
            drv.move_to(x=3.0, y=2.0, feed=300.0)
            s = drv.wait_idle()
            assert (s.state, s.x, s.y) == ("Idle", 3.0, 2.0)
            np.testing.assert_allclose(board.position[:2], (3.0, 2.0), atol=1e-3)
            drv.move_to(x=20.0, feed=300.0)
            said = drv.stop()  # GRBL's hold and soft reset, its banner the toy's
            assert "feed hold" in said and drv.position is not None
            # the bring-up's blind step goes through the dialect too (GRBL's $J=)
            jog = rig.Jogger(drv, feed=300.0)
            drv.position = None
            assert jog.command("z+0.5") == "stepped up 0.5 mm (position unknown)"
            assert board.lines[-1] == "$J=G91Z0.5000F300.0"  # (the board strips spaces)
        assert board.lines.count("$$") == 2  # connect, and again after the stop's reset
        assert board.lines.count("$I") == 2  # (each time woken the toy's way)


def test_the_driver_waits_for_the_firmwares_own_greeting(toy):
    """A board that did not greet when its port opened is woken the firmware's way (the
    toy's $I: GRBL's soft reset would leave it silent); a GRBL board answering a driver
    told it is the toy greets as GRBL, not as the toy, so the driver says what it waited
    for."""
    with rig.VirtualController(dialect="toy", speedup=200) as board:
        drv = rig.MotionDriver(rig.open_port(board.port, 115200), LIMITS, dialect="toy")
        assert drv.connect(banner_timeout=2.0).startswith("Toy 0.1")
        assert not drv.reset_by_open and board.lines[:2] == ["$I", "$$"]  # woken its way
        drv.close()
    with rig.VirtualController(dialect="grbl", speedup=200) as board:
        drv = rig.MotionDriver(rig.open_port(board.port, 115200), LIMITS, dialect="toy")
        with pytest.raises(rig.RigTimeout, match=r"no 'Toy' banner within 0.5 s: is it a toy"):
            drv.connect(banner_timeout=0.5)
        drv.close()


def test_a_firmware_not_registered_is_refused_by_name():
    with pytest.raises(rig.PlanError, match=r"rig.dialect='smoothie' must be 'grbl' or 'marlin'"):
        rig.RigSetup(dialect="smoothie")
    with pytest.raises(rig.PlanError, match=r"dialect='smoothie' must be 'grbl' or 'marlin'"):
        rig.MotionDriver(None, LIMITS, dialect="smoothie")
    with pytest.raises(rig.PlanError, match=r"is not a Dialect with a name"):
        rig.register_dialect(object())
    with pytest.raises(rig.PlanError, match=r"a dialect called 'grbl' is registered already"):
        rig.register_dialect(type("NotGrbl", (rig.dialects.Marlin,), {"name": "grbl"})())
    assert rig.dialect_of("grbl") is rig.Dialect.GRBL  # (unchanged)
    with pytest.raises(rig.PlanError, match=r"rig.dialect='xxxxx.*\.\.\..*' must be"):
        rig.RigSetup(dialect="x" * 10_000)  # (said short)


def test_a_firmware_without_a_virtual_board_says_so(toy):
    del rig.sim.BOARDS["toy"]
    try:
        with pytest.raises(rig.PlanError, match=r"dialect='toy' has no virtual board"):
            rig.VirtualController(dialect="toy")
    finally:
        rig.sim.register_board("toy", toy_board)


def test_the_dialects_own_what_the_driver_once_branched_on():
    """What GRBL and Marlin say differently, read from their objects."""
    g, m = rig.dialect_of("grbl"), rig.dialect_of("marlin")
    assert (g.dwell_line(1.5), m.dwell_line(1.5)) == ("G4 P1.500", "G4 P1500")
    assert (g.rate_name(0), m.rate_name(0)) == ("$110", "M203 X")
    assert (g.hold_bytes, m.hold_bytes, g.reset_bytes, m.reset_bytes) == (
        b"!",
        b"",  # (no feed hold over Marlin's serial line: the driver refuses one)
        b"\x18",
        b"M999\n",
    )
    assert g.homes_unasked and not m.homes_unasked and g.keeps_position
    assert m.was_reset("start") and not m.was_reset("start of something")
    assert g.garbled("okk") and not g.garbled("ok") and not m.garbled("okk")
    assert not m.refuses("Error:Line Number is not Last Line Number+1, Last Line: 3")
    assert g.error("error:9", "G1 X1").code == 9
    assert str(g) == "grbl" and rig.dialect_of(g) is g
    # (as the enum of dialects they replaced: names, equality with them)
    assert rig.Dialect.GRBL is g and rig.Dialect.MARLIN.value == "marlin"
    assert g == "grbl" and g != "marlin" and g != m and len({g, m, g}) == 2
    # a set-up given a dialect keeps its name (its scan header is JSON)
    assert rig.RigSetup(dialect=m).as_dict()["dialect"] == "marlin"
