"""The virtual GRBL board as a sender meets it: GRBL 1.1's answers, states and timing.

The board is driven directly (bytes in, simulated time on), so every check is exact and
quick; the facts come from GRBL 1.1h's documentation and from a real board.
"""

import random
import re

import numpy as np
import pytest

from rig._grbl import DEFAULT_SETTINGS, Report, parse_status
from rig.sim.grbl import GrblBoard

REPLY = re.compile(r"^(ok|error:\d+)$")


class Bench:
    """A board, what it said, and a clock (simulated seconds)."""

    def __init__(self, **kw) -> None:
        self.said: list[str] = []
        self.board = GrblBoard(self.said.append, **kw)
        self.t = 0.0

    def send(self, data: str | bytes) -> None:
        self.board.receive(data.encode() if isinstance(data, str) else data)

    def run(self, seconds: float, dt: float = 0.005) -> None:
        for _ in range(round(seconds / dt)):
            self.board.step(dt)
            self.t += dt

    def ask(self, line: str, seconds: float = 0.05) -> list[str]:
        """One line and what the board says to it (within ``seconds``)."""
        self.said.clear()
        self.send(line + "\n")
        self.run(seconds)
        return list(self.said)

    def until_idle(self, limit: float = 120.0, dt: float = 0.001) -> float:
        t0 = self.t
        self.board.step(dt)  # the line in the buffer is taken
        self.t += dt
        while self.board.state != "Idle" or not self.board.planner.idle:
            assert self.t - t0 < limit, "never idle"
            self.board.step(dt)
            self.t += dt
        return self.t - t0

    def status(self) -> Report:
        self.said.clear()
        self.send(b"?")
        (line,) = [v for v in self.said if v.startswith("<")]
        return parse_status(line)


@pytest.fixture
def grbl():
    b = Bench()
    b.said.clear()
    return b


def test_it_boots_as_grbl_and_lists_the_stock_settings(grbl):
    assert Bench().said == ["Grbl 1.1h ['$' for help]"]
    listed = grbl.ask("$$")
    assert listed[-1] == "ok"
    got = {
        int(k): float(v)
        for k, v in (re.fullmatch(r"\$(\d+)=(\S+)", s).groups() for s in listed[:-1])
    }
    assert got == DEFAULT_SETTINGS
    # the stock values a host plans with: rates, accelerations, travel, homing off
    assert got[110] == got[111] == got[112] == 500.0 and got[120] == got[122] == 10.0
    assert got[130] == got[131] == got[132] == 200.0 and got[22] == 0 and got[10] == 1
    assert "$11=0.010" in listed and "$22=0" in listed  # floats as GRBL prints them


def test_every_system_command_is_answered(grbl):
    assert grbl.ask("$#")[-2:] == ["[PRB:0.000,0.000,0.000:0]", "ok"]
    assert grbl.ask("$#")[0] == "[G54:0.000,0.000,0.000]"
    assert grbl.ask("$G") == ["[GC:G0 G54 G17 G21 G90 G94 M5 M9 T0 F0 S0]", "ok"]
    assert grbl.ask("$I") == ["[VER:1.1h.20190830:]", "[OPT:V,15,128]", "ok"]
    assert grbl.ask("$N") == ["$N0=", "$N1=", "ok"]
    assert grbl.ask("$")[0].startswith("[HLP:$$ $# $G $I $N")
    assert grbl.ask("$H") == ["error:5"]  # homing is off ($22=0) on a stock board
    assert grbl.ask("$Q") == ["error:3"] and grbl.ask("$1000=1") == ["error:3"]
    assert grbl.ask("$C") == ["[MSG:Enabled]", "ok"]
    assert grbl.ask("G0 X5") == ["ok"] and grbl.board.mpos()[0] == 0.0  # checked, not run
    assert grbl.ask("$C")[:2] == ["[MSG:Disabled]", "Grbl 1.1h ['$' for help]"]
    assert grbl.ask("$SLP") == ["[MSG:Sleeping]", "ok"] and grbl.status().state == "Sleep"
    grbl.send(b"\x18")
    assert grbl.status().state == "Alarm"  # after sleep: locked until unlocked
    assert grbl.ask("$X") == ["[MSG:Caution: Unlocked]", "ok"] and grbl.status().state == "Idle"


def test_settings_are_stored_and_homing_needs_them(grbl):
    assert grbl.ask("$20=1") == ["error:10"]  # soft limits need homing enabled
    assert grbl.ask("$22=1") == ["ok"] and grbl.ask("$20=1") == ["ok"]
    assert grbl.ask("$0=2") == ["error:6"] and grbl.ask("$110=-5") == ["error:4"]
    assert grbl.ask("$110=800.5") == ["ok"] and "$110=800.500" in grbl.ask("$$")


@pytest.mark.parametrize("mask", [0, 1, 2, 3])
def test_status_reports_follow_10(grbl, mask):
    grbl.ask("G10 L2 P1 X1 Y2 Z3")
    grbl.ask(f"$10={mask}")
    grbl.ask("G0 X4 Y4 Z4")
    grbl.until_idle()
    grbl.said.clear()
    for _ in range(12):  # WCO comes every so many reports
        grbl.send(b"?")
    lines = [v for v in grbl.said if v.startswith("<")]
    assert all(("MPos:" in v) == bool(mask & 1) for v in lines)
    assert all(("WPos:" in v) == (not mask & 1) for v in lines)
    assert all(("Bf:" in v) == bool(mask & 2) for v in lines)
    wco = [v for v in lines if "WCO:1.000,2.000,3.000" in v]
    assert wco and any("Ov:100,100,100" in v for v in lines)
    for r in (parse_status(v) for v in lines):  # the machine or the work position
        assert np.allclose(r.mpos, (5, 6, 7)) if mask & 1 else np.allclose(r.wpos, (4, 4, 4))


def test_relative_moves_rapids_spindle_and_units(grbl):
    assert grbl.ask("G0 X1") == ["ok"]  # a rapid needs no feed
    assert grbl.ask("G1 X2") == ["error:22"]  # a feed move does
    for line in ("G91", "G0 X1 Y-1", "G90"):  # a sender's jog button
        assert grbl.ask(line) == ["ok"]
    grbl.until_idle()
    assert np.allclose(grbl.board.mpos(), (2, -1, 0))
    assert grbl.ask("G20 G0 X1") == ["ok"]
    grbl.until_idle()
    assert np.isclose(grbl.board.mpos()[0], 25.4)
    assert grbl.ask("G21 M3 S1000") == ["ok"] and grbl.ask("$G")[0].endswith("M3 M9 T0 F0 S1000]")
    assert grbl.ask("M5") == ["ok"]
    assert grbl.ask("G5") == ["error:20"] and grbl.ask("G0 X1 X2") == ["error:25"]


def test_a_probe_that_touches_nothing_alarms_then_answers(grbl):
    said = grbl.ask("G38.2 Z-2 F300", seconds=3.0)
    assert said == ["ALARM:5", "ok"] and grbl.status().state == "Alarm"
    assert grbl.ask("$#")[-2] == "[PRB:0.000,0.000,-2.000:0]"
    assert grbl.ask("G38.3 Z-2 F300") == ["error:9"]  # locked by the alarm


def test_realtime_bytes_act_at_once_and_stay_out_of_the_line(grbl):
    grbl.send("G1 X10 F")
    grbl.send(b"?")  # in the middle of a line
    assert grbl.said[-1].startswith("<Idle|")
    grbl.send("300\n")
    grbl.run(0.5)
    assert replies(grbl.said) == ["ok"] and grbl.status().state == "Run"
    grbl.send(b"!")
    grbl.run(1.0)
    held = grbl.status()
    assert (held.state, held.substate) == ("Hold", 0)
    grbl.run(1.0)
    assert grbl.status().mpos == held.mpos  # held: nothing moves
    grbl.send(b"\x91\x91\x96")  # feed +20 %, rapids 50 %
    assert "Ov:120,50,100" in grbl.ask("?", seconds=0.0)[0]
    grbl.send(b"~")
    grbl.until_idle()
    assert np.isclose(grbl.board.mpos()[0], 10.0)
    grbl.send(b"G1 X0 F300\n")
    grbl.run(0.5)
    grbl.said.clear()
    grbl.send(b"\x18")  # a reset in motion: the position may be lost (GRBL says so first)
    assert grbl.said[:3] == ["ALARM:3", "Grbl 1.1h ['$' for help]", "[MSG:'$H'|'$X' to unlock]"]


def test_jogging_and_its_cancel(grbl):
    assert grbl.ask("$J=G91 X50 F600") == ["ok"]
    assert grbl.status().state == "Jog"
    assert grbl.ask("G0 X1") == ["error:9"]  # no G-code while jogging
    grbl.run(1.0)
    grbl.send(b"\x85")  # jog cancel: decelerate, drop the rest
    grbl.until_idle()
    x = grbl.board.mpos()[0]
    assert 0.5 < x < 10.0  # stopped well short of 50 mm
    assert grbl.ask("$J=X1") == ["error:22"] and grbl.ask("$J=G91 X1 M3 F100") == ["error:16"]


def test_a_move_takes_as_long_as_on_a_real_board(grbl):
    """``G1 X20 F600`` on stock GRBL 1.1h took 3.43 s, measured from the command to Idle
    (the feed is capped at $110=500 mm/min; $120=10 mm/s² each end)."""
    grbl.send("G1 X20 F600\n")
    assert grbl.until_idle() == pytest.approx(3.43, rel=0.1)


def lines_to_stream(seed: int, n: int = 160) -> tuple[list[str], list[int]]:
    """A job that mixes what senders send: moves, dwells in runs, settings, $G and lines
    GRBL refuses (their indices returned, with the codes due)."""
    rnd = random.Random(seed)
    lines, bad = ["G21 G90", "G1 F2000"], {}
    for _ in range(n):
        r = rnd.random()
        if r < 0.4:
            lines.append(
                f"G1 X{rnd.uniform(0, 5):.3f} Y{rnd.uniform(0, 5):.3f} Z{rnd.uniform(-1, 0):.3f}"
            )
        elif r < 0.55:
            lines.append(f"G0 X{rnd.uniform(0, 5):.2f}")
        elif r < 0.75:
            lines += ["G4 P0.02"] * rnd.randint(1, 3)  # dwells queued together
        elif r < 0.8:
            lines.append("$G")
        elif r < 0.85:
            lines.append("M3 S500" if rnd.random() < 0.5 else "M5")
        elif r < 0.9:
            bad[len(lines)] = "error:20"
            lines.append("G5")
        elif r < 0.95:
            bad[len(lines)] = "error:25"
            lines.append("G0 X1 X2")
        else:
            lines.append("(a comment) G1 X1 ; and another")
    return lines, bad


def replies(said: list[str]) -> list[str]:
    return [v for v in said if REPLY.match(v)]


def short_moves(n: int = 60) -> tuple[list[str], dict]:
    """More moves than the planner's 15 blocks hold: lines wait for room."""
    return ["G1 F300"] + [f"G1 X{0.2 * (k % 2):.1f} Y{0.01 * k:.2f}" for k in range(n)], {}


@pytest.mark.parametrize("job", [1, 2, 3, "moves"])
def test_every_line_gets_one_reply_in_order_under_character_counting(grbl, job):
    """The common streaming: keep as many lines in the 128-byte buffer as fit, counting
    the characters of the lines not yet answered."""
    lines, bad = short_moves() if job == "moves" else lines_to_stream(job)
    pending: list[int] = []
    sent = got = 0
    t_end = 600.0
    while got < len(lines):
        while sent < len(lines) and sum(pending) + len(lines[sent]) + 1 <= 128:
            grbl.send(lines[sent] + "\n")
            pending.append(len(lines[sent]) + 1)
            sent += 1
        grbl.board.step(0.002)
        grbl.t += 0.002
        new = len(replies(grbl.said))
        for _ in range(new - got):
            pending.pop(0)
        got = new
        assert grbl.t < t_end, f"{got} replies to {len(lines)} lines: a reply was lost"
    out = replies(grbl.said)
    assert len(out) == len(lines)
    assert {i: v for i, v in enumerate(out) if v != "ok"} == bad
    grbl.run(0.5)
    assert len(replies(grbl.said)) == len(lines)  # and no reply more


@pytest.mark.parametrize("seed", [4])
def test_every_line_gets_one_reply_under_send_and_wait(grbl, seed):
    lines, bad = lines_to_stream(seed, n=80)
    for i, line in enumerate(lines):
        before = len(replies(grbl.said))
        grbl.send(line + "\n")
        while len(replies(grbl.said)) == before:
            grbl.board.step(0.002)
        out = replies(grbl.said)
        assert len(out) == before + 1 and out[-1] == bad.get(i, "ok"), (i, line)


def test_a_full_buffer_drops_what_does_not_fit(grbl):
    """Bytes past the 128-byte buffer are lost, as on the board: a sender must count."""
    grbl.send("G4 P1\n")
    grbl.run(0.01)  # the dwell holds the buffer
    grbl.send(("G0 X1" + " " * 60 + "\n") * 3)
    grbl.run(2.0)
    assert len(replies(grbl.said)) < 4


def test_a_fresh_eeprom_says_so_at_power_on():
    b = Bench(fresh_eeprom=True, settings={110: 900.0})
    assert b.said[:2] == ["error:7", "Grbl 1.1h ['$' for help]"]
    assert b.board.settings == DEFAULT_SETTINGS


def test_a_power_cycle_starts_the_machine_position_again_at_zero():
    b = Bench(start_world=(3.0, 4.0, 5.0))
    b.ask("G0 X10")
    b.until_idle()
    assert np.allclose(b.board.world, (13, 4, 5))
    b.board.power_cycle()
    assert np.allclose(b.board.mpos(), 0) and np.allclose(b.board.world, (13, 4, 5))


@pytest.mark.parametrize(
    "dialect, program",
    [
        ("grbl", b"$X\nG21 G90\nG1 X4 Y1 Z-1 F600\nG1 X4 Y3 Z-1 F300\nG4 P0.3\nG0 Z2\n"),
        ("marlin", b"G21\nG90\nG1 X4 Y1 Z-1 F600\nG1 X4 Y3 Z-1 F300\nG4 P300\nG0 Z2\n"),
    ],
)
def test_a_smooth_span_is_what_stepping_through_it_gives(dialect, program):
    """The virtual rig samples the running block (or a dwell) in closed form and steps the
    board once over it (``smooth_for``, ``worlds_after``): the positions and everything the
    board says and does equal stepping through the span a sample at a time."""
    import copy

    from rig.sim.marlin import MarlinBoard

    said = []
    board = GrblBoard(said.append) if dialect == "grbl" else MarlinBoard(said.append)
    board.receive(program)
    rng = np.random.default_rng(7)
    checked = {"motion": 0, "dwell": 0}
    for _ in range(4000):
        span = min(board.smooth_for(), 1.0)  # inf while it has nothing to do
        if span > 0.01:
            dts = np.sort(rng.uniform(0.0, span * 0.999, 6))
            closed = board.worlds_after(dts)
            ref = copy.deepcopy(board)
            stepped, at = [], 0.0
            for dt in dts:  # the old way: to each sample, in steps of at most 10 ms
                while dt - at > 1e-12:
                    h = min(dt - at, 0.01)
                    ref.step(h)
                    at += h
                stepped.append(ref.world.copy())
            np.testing.assert_allclose(closed, stepped, rtol=0, atol=1e-9)
            n_said = len(said)
            board.step(float(dts[-1]))
            assert len(said) == n_said and board.state == ref.state  # nothing more happened
            np.testing.assert_allclose(board.world, ref.world, rtol=0, atol=1e-9)
            checked["dwell" if board.planner.current is None else "motion"] += 1
        board.step(0.002)
    assert checked["motion"] >= 5 and checked["dwell"] >= 1, checked
    assert said.count("ok") == 6 and board.state == "Idle"


def test_distances_at_many_times_are_the_one_time_distances():
    """The closed form the virtual rig samples a block with, at an array of times, is
    the per-time one number for number (accelerating, cruising, decelerating, past)."""
    from rig._kinematics import _distance, _distances

    rng = np.random.default_rng(11)
    for _ in range(300):
        v0, v1 = rng.uniform(0.0, 5.0, 2)
        vp = max(v0, v1) + rng.uniform(0.0, 5.0)
        a = rng.uniform(1.0, 100.0)
        ta, tc, td = (vp - v0) / a, rng.uniform(0.0, 1.0) * (rng.random() < 0.7), (vp - v1) / a
        t = np.concatenate([[0.0, ta, ta + tc, ta + tc + td], rng.uniform(0, ta + tc + td, 20)])
        want = [_distance(x, v0, vp, v1, a, ta, tc, td)[0] for x in t]
        assert _distances(t, v0, vp, v1, a, ta, tc, td).tolist() == want
