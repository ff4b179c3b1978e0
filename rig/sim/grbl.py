"""A GRBL 1.1 board, simulated: its serial buffer, parser, planner and states.

What a G-code sender meets on a real GRBL 1.1 (an Uno, stock settings):

* a 128-byte receive buffer: realtime bytes (``?`` ``!`` ``~`` ``0x18`` ``0x84``
  ``0x85`` ``0x90-0x9D`` ``0x9E`` ``0xA0`` ``0xA1``) are taken out of the stream at
  once; lines are executed one at a time, a motion line answered ``ok`` once it is in
  the planner (15 blocks: when full, the next line waits, and the buffer fills);
  ``G4`` waits for the planner to empty, dwells, then answers. Every line gets one
  answer, in order, whatever the mix;
* the ``$`` commands (``$$`` ``$#`` ``$G`` ``$I`` ``$N`` ``$C`` ``$X`` ``$H``
  ``$J=`` ``$SLP`` ``$RST=`` ``$x=val`` ``$Nx=``), each allowed in the states GRBL
  allows it, with GRBL's error codes otherwise (``$H`` is ``error:5`` while
  ``$22=0``);
* the G-code GRBL supports (motion G0 G1 G2 G3 G38.x G80, G4 G10 G28 G30 G53 G92,
  G17-19, G20/21, G90/91, G93/94, G54-59, G43.1/G49, M0 M2 M30 M3-5 M7-9, F S T N),
  with the error codes of its parser for what it does not;
* status reports by ``$10`` (MPos, or WPos with WCO), with WCO and Ov fields every 10
  (idle) or 30/20 (busy) reports and after a change, Pn for a triggered limit switch;
* motion with acceleration and per-axis maximum rates (:mod:`rig._kinematics`), feed
  hold and resume, jogging with cancel, feed and rapid overrides, soft limits
  (``$20``, needing homing) and hard limits (``$21``), homing only where ``$22=1``;
* a reset (``0x18``, or the port opened: an Uno's DTR) prints the banner; a reset in
  motion alarms (``ALARM:3``); a power cycle or DTR reset loses the machine position
  (MPos starts again at 0 wherever the axes are); a fresh EEPROM prints ``error:7``
  and restores the defaults; homing enabled starts in alarm.

The machine's axes live in a world frame (the bench's, mm): ``world = mpos +
origin``, ``origin`` set where the board powered up or homed.
"""

from __future__ import annotations

import math
import re

import numpy as np

from .._grbl import DEFAULT_SETTINGS
from .._kinematics import Machine, Planner

__all__ = ["GrblBoard"]

VERSION = "1.1h"
BUILD = "20190830"
RX_SIZE = 128
LINE_SIZE = 80
BANNER = f"Grbl {VERSION} ['$' for help]"
_INT_SETTINGS = {0, 1, 2, 3, 4, 5, 6, 10, 13, 20, 21, 22, 23, 26, 30, 31, 32}
_WORD = re.compile(r"([A-Z])([-+]?(\d+\.?\d*|\.\d+))")

# Modal groups of G (value -> group).
_G_GROUPS = {
    0: "motion", 1: "motion", 2: "motion", 3: "motion", 38.2: "motion", 38.3: "motion",
    38.4: "motion", 38.5: "motion", 80: "motion",
    17: "plane", 18: "plane", 19: "plane",
    90: "distance", 91: "distance", 91.1: "arc_distance",
    93: "feed_mode", 94: "feed_mode",
    20: "units", 21: "units",
    40: "cutter",
    43.1: "tlo", 49: "tlo",
    54: "coord", 55: "coord", 56: "coord", 57: "coord", 58: "coord", 59: "coord",
    4: "nonmodal", 10: "nonmodal", 28: "nonmodal", 30: "nonmodal", 53: "nonmodal",
    92: "nonmodal", 28.1: "nonmodal", 30.1: "nonmodal", 92.1: "nonmodal",
}  # fmt: skip
_M_GROUPS = {0: "stop", 1: "stop", 2: "stop", 30: "stop", 3: "spindle", 4: "spindle",
             5: "spindle", 7: "coolant", 8: "coolant", 9: "coolant"}  # fmt: skip


class _Err(Exception):
    def __init__(self, code: int) -> None:
        self.code = code


#: states in which the board moves (or homes) of its own accord
_MOVING = ("Run", "Jog", "Home")


def _fmt(v: float, n: int = 3) -> str:
    return f"{v:.{n}f}"


class GrblBoard:
    """The simulated board.

    The controller feeds it bytes (:meth:`receive`) and time (:meth:`step`); it answers
    through ``say(text)``.

    Parameters
    ----------
    say : callable(str)
        Sends one line to the host.
    travel_world : ((x0, x1), (y0, y1), (z0, z1))
        Where the axes can physically go in the world frame (the ends are the limit
        switches); homing seeks the upper ends (``$23`` bits invert that).
    start_world : (x, y, z)
        Where the axes are at power-up.
    settings : dict
        ``$`` settings that differ from the stock ones (the board's EEPROM).
    work_offset : (x, y, z)
        The G54 offset stored in the EEPROM.
    fresh_eeprom : bool
        The EEPROM was never written: the board says ``error:7`` at power-up and
        restores the stock settings.
    """

    def __init__(
        self,
        say,
        travel_world=((-50.0, 150.0), (-50.0, 150.0), (-100.0, 100.0)),
        start_world=(0.0, 0.0, 0.0),
        settings: dict | None = None,
        work_offset=(0.0, 0.0, 0.0),
        fresh_eeprom: bool = False,
    ) -> None:
        self.say = say
        self.travel_world = tuple(tuple(map(float, t)) for t in travel_world)
        self.world = np.asarray(start_world, dtype=float).copy()  # where the axes really are
        self.eeprom = {
            "settings": dict(DEFAULT_SETTINGS),
            "coords": [np.zeros(3) for _ in range(6)],
            "g28": np.zeros(3),
            "g30": np.zeros(3),
            "startup": ["", ""],
            "info": "",
        }
        if not fresh_eeprom:
            self.eeprom["settings"].update(settings or {})
            self.eeprom["coords"][0] = np.asarray(work_offset, dtype=float).copy()
        self._fresh = fresh_eeprom
        self.rx = bytearray()
        self.lines_received: list[str] = []  # every line taken from the buffer, in order
        self.state = "Idle"
        self.critical = False
        self.sleeping = False
        self.power_cycle()

    # -- life -----------------------------------------------------------------------------
    @property
    def settings(self) -> dict:
        """The ``$`` settings, number to value."""
        return self.eeprom["settings"]

    def machine(self) -> Machine:
        """The kinematics its settings give (:class:`rig.Machine`).

        Returns
        -------
        Machine
            From ``$110-112``, ``$120-122`` and ``$11``.
        """
        return Machine.from_settings(self.settings)

    def power_cycle(self) -> None:
        """Power on (or the DTR reset of a port opened).

        The position starts at 0 where the axes are, and nothing is homed.
        """
        self.origin = self.world.copy()  # mpos 0 here
        self.homed = False
        self._boot(in_motion=False, hard=True)

    def soft_reset(self) -> None:
        """``0x18``: stop; a reset in motion is an alarm (steps may be lost).

        In motion as GRBL's ``mc_reset`` judges it: a cycle, a jog or homing (whatever the
        speed at that instant), or a hold still decelerating.
        """
        p = self.planner
        moving = self.state in ("Run", "Jog", "Home") or (
            self.state == "Hold" and p is not None and not p.stopped
        )
        self._boot(in_motion=moving, hard=False)

    def _boot(self, in_motion: bool, hard: bool) -> None:
        self.rx.clear()
        self._line = bytearray()
        self._comment = None
        self._overflow = False
        self._busy = None  # the line in execution: what it waits for
        self.planner = Planner(self.machine(), self.mpos() if hasattr(self, "origin") else 0)
        self.gc = self._gc_defaults()
        self.g92 = np.zeros(3)
        self.tlo = 0.0
        self.probe = (np.zeros(3), 0)
        self.overrides = [100, 100, 100]  # feed, rapid, spindle (%)
        self._report = {"wco": 0, "ovr": 1}  # counters to the next WCO / Ov field
        self._hold_pending = False
        self.critical = False
        self._jog_cancel = False
        self._cycle_start = False
        prev = self.state
        self.state = "Idle"
        self.sleeping = False
        if self._fresh and hard:
            self.say("error:7")
            self.eeprom["settings"] = dict(DEFAULT_SETTINGS)
            self._fresh = False
        if in_motion:  # (GRBL reports the alarm as it aborts, before its banner)
            self.say("ALARM:3")
        self.say(BANNER)
        alarm = in_motion or (prev == "Alarm" and not hard) or prev == "Sleep"
        if self.settings[22] and not self.homed and hard:
            alarm = True  # homing enabled: locked at power-up until homed (or unlocked)
        if alarm:
            self.state = "Alarm"
            self.say("[MSG:'$H'|'$X' to unlock]")
            return
        self._run_startup()

    def _run_startup(self) -> None:
        for text in self.eeprom["startup"]:
            if text:
                code = self._execute_gcode(text, startup=True)
                self.say(f">{text}:ok" if code == 0 else f">{text}:error:{code}")

    def _gc_defaults(self) -> dict:
        return {
            "motion": 0.0, "plane": 17, "units": 21, "distance": 90, "feed_mode": 94,
            "coord": 0, "spindle": 5, "coolant": set(), "tool": 0, "feed": 0.0,
            "rpm": 0.0, "program": None,
        }  # fmt: skip

    # -- frames -----------------------------------------------------------------------------
    def mpos(self) -> np.ndarray:
        """The machine position, mm.

        Returns
        -------
        ndarray (3,), mm
        """
        return self.world - self.origin

    def wco(self) -> np.ndarray:
        """The work coordinate offset (the active frame's, G92's and the tool's), mm.

        Returns
        -------
        ndarray (3,), mm
            Work position = machine position - offset.
        """
        w = self.eeprom["coords"][self.gc["coord"]] + self.g92
        w = w.copy()
        w[2] += self.tlo
        return w

    # -- input ----------------------------------------------------------------------------------
    def receive(self, data: bytes) -> None:
        """Bytes from the host.

        Realtime ones act at once, the rest fill the buffer (what does not fit in its 128
        bytes is lost, as on the board).

        Parameters
        ----------
        data : bytes
        """
        for b in data:
            if b in (0x3F, 0x21, 0x7E, 0x18) or b >= 0x80:
                self._realtime(b)
            elif len(self.rx) < RX_SIZE - 1:
                self.rx.append(b)

    @property
    def rx_available(self) -> int:
        """Bytes free in the serial receive buffer (GRBL's 128, one kept free)."""
        return RX_SIZE - 1 - len(self.rx)

    def _realtime(self, b: int) -> None:
        if b == 0x18:
            self.soft_reset()
        elif self.critical:
            return  # after a limit alarm GRBL takes nothing but a reset, not even '?'
        elif b == 0x3F:
            self._status_report()
        elif self.sleeping:
            return
        # The realtime bytes' state changes as GRBL 1.1 documents them (doc/markdown/
        # commands.md, "Realtime Commands"; protocol.c, protocol_exec_rt_system):
        #   ! feed hold   "executes when Grbl is in an IDLE, RUN, or JOG state. It is
        #                 otherwise ignored": Run -> Hold:1 (decelerating) -> Hold:0; Idle ->
        #                 Hold:0 at once; Jog -> the jog cancelled, flushed, then Idle (the
        #                 state stays Jog while it decelerates). Held, no line is run.
        #   ~ resume      only from a completed hold (Hold:0): Run if blocks remain, else
        #                 Idle; and out of an M0 pause. "Otherwise ignored".
        #   0x85 jog cancel  in Jog only: decelerate, flush, Idle.
        #   0x18 reset    at any time; in motion (Run, Jog, Home, Hold:1) an alarm
        #                 (ALARM:3), otherwise "position is retained".
        elif b == 0x21:  # feed hold
            if self.state == "Jog":
                self.planner.hold()
                self._jog_cancel = True
            elif self.state in ("Run", "Idle"):
                self.planner.hold()
                self.state = "Hold"
        elif b == 0x7E:  # cycle start / resume
            if self.state == "Hold" and self.planner.stopped:
                self.planner.resume()
                self.state = "Run" if not self.planner.idle else "Idle"
            elif self.gc["program"] == 0 and self.state == "Hold":
                self.gc["program"] = None
                self.state = "Idle"
        elif b == 0x85:  # jog cancel
            if self.state == "Jog" and not self._jog_cancel:
                self.planner.hold()
                self._jog_cancel = True
        elif b == 0x84:  # safety door (no door on this rig: a hold; a jog is cancelled)
            if self.state == "Jog":
                if not self._jog_cancel:
                    self.planner.hold()
                    self._jog_cancel = True
            elif self.state in ("Run", "Idle"):
                self.planner.hold()
                self.state = "Hold"
        elif 0x90 <= b <= 0x94:
            f = self.overrides[0]
            f = {0x90: 100, 0x91: f + 10, 0x92: f - 10, 0x93: f + 1, 0x94: f - 1}[b]
            self._set_override(0, min(max(f, 10), 200))
        elif 0x95 <= b <= 0x97:
            self._set_override(1, {0x95: 100, 0x96: 50, 0x97: 25}[b])
        elif 0x99 <= b <= 0x9D:
            s = self.overrides[2]
            s = {0x99: 100, 0x9A: s + 10, 0x9B: s - 10, 0x9C: s + 1, 0x9D: s - 1}[b]
            self._set_override(2, min(max(s, 10), 200))
        # 0x9E (spindle stop), 0xA0/0xA1 (coolant toggles): accepted, no spindle here.

    def _set_override(self, k: int, v: int) -> None:
        if self.overrides[k] != v:
            self.overrides[k] = v
            self.planner.set_overrides(self.overrides[0] / 100.0, self.overrides[1] / 100.0)
            self._report["ovr"] = 0

    # -- status ---------------------------------------------------------------------------
    def _state_text(self) -> str:
        if self.state == "Hold":
            return "Hold:0" if self.planner.stopped else "Hold:1"
        return self.state

    def _status_report(self) -> None:
        s = self.settings
        mpos = self.mpos()
        wco = self.wco()
        fields = []
        if int(s[10]) & 1:
            fields.append("MPos:" + ",".join(_fmt(v) for v in mpos))
        else:
            fields.append("WPos:" + ",".join(_fmt(v) for v in mpos - wco))
        if int(s[10]) & 2:
            fields.append(
                f"Bf:{self.planner.capacity - len(self.planner.queue)},{self.rx_available}"
            )
        speed = self.planner.speed * 60.0
        fields.append(f"FS:{speed:.0f},{self.gc['rpm'] if self.gc['spindle'] != 5 else 0:.0f}")
        pins = self._pins()
        if pins:
            fields.append("Pn:" + pins)
        busy = self.state in ("Run", "Jog", "Hold", "Home")
        if self._report["wco"] <= 0:
            fields.append("WCO:" + ",".join(_fmt(v) for v in wco))
            self._report["wco"] = 30 if busy else 10
        else:
            self._report["wco"] -= 1
            if self._report["ovr"] <= 0:
                o = self.overrides
                fields.append(f"Ov:{o[0]},{o[1]},{o[2]}")
                acc = "S" if self.gc["spindle"] == 3 else "C" if self.gc["spindle"] == 4 else ""
                acc += "".join(sorted("F" if c == 8 else "M" for c in self.gc["coolant"]))
                if acc:
                    fields.append("A:" + acc)
                self._report["ovr"] = 20 if busy else 10
            else:
                self._report["ovr"] -= 1
        self.say(f"<{self._state_text()}|" + "|".join(fields) + ">")

    def _pins(self) -> str:
        out = ""
        for i, a in enumerate("XYZ"):
            lo, hi = self.travel_world[i]
            if self.world[i] <= lo + 1e-9 or self.world[i] >= hi - 1e-9:
                out += a
        return out

    # -- time ---------------------------------------------------------------------------
    def smooth_for(self) -> float:
        """Seconds ahead in which nothing happens but the running block's motion.

        No line to take (the buffer is read once the line in execution is answered, and
        a motion line waiting for room or a dwell waiting for the planner goes on only when
        the block ends), no hold, and the block ending inside the travel (no limit on the
        way); or a dwell's time left; inf with nothing to do until a byte arrives. 0 when
        none of that is so.

        Returns
        -------
        float, s
        """
        p = self.planner
        busy = None if self._busy is None else self._busy[0]
        # a line in the buffer is read only once the one in execution is answered
        if busy is None and self.rx:
            return 0.0
        if busy is None and p.idle and not self._jog_cancel and self.state not in _MOVING:
            if self.state != "Hold" or p.stopped:
                return math.inf
        if self.state == "Hold" and p.stopped and not self._jog_cancel:
            return math.inf  # held and still: nothing until a resume or a reset
        if self._jog_cancel or p.holding:
            return 0.0
        if busy == "push" and not p.full:  # room: the next step takes the line's blocks
            return 0.0
        if busy == "dwell" and p.idle and self.state in ("Idle", "Run"):
            return max(self._busy[1][0], 0.0)  # standing still until the dwell is out
        if self.state not in ("Run", "Jog") or busy not in (None, "push", "sync"):
            return 0.0
        if p.current is None:
            return 0.0
        end = self.origin + p.current.end
        for i, (lo, hi) in enumerate(self.travel_world):
            if not lo <= end[i] <= hi or not lo <= self.world[i] <= hi:
                return 0.0
        return p.block_time_left()

    def worlds_after(self, dts) -> np.ndarray:
        """Where the axes are ``dts`` seconds on within :meth:`smooth_for` (bench frame).

        Parameters
        ----------
        dts : array of float, s
            From now, each within :meth:`smooth_for`; the board is not stepped.

        Returns
        -------
        ndarray (n, 3), mm
        """
        return self.origin + self.planner.positions_after(dts)

    def step(self, dt: float) -> None:
        """Advance the board's world by ``dt`` simulated seconds.

        Parameters
        ----------
        dt : float, s
            0: no time, but a line may be taken and answered.
        """
        if self.state not in ("Alarm", "Sleep", "Check", "Home"):
            self.planner.advance(dt)
            self._move_world()
        self._after_motion()
        self._serve(dt)

    def _move_world(self) -> None:
        target = self.origin + self.planner.position
        for i in range(3):
            lo, hi = self.travel_world[i]
            if target[i] < lo or target[i] > hi:
                if self.settings[21]:  # hard limits: a switch trips, everything stops
                    self.world = np.clip(
                        target, [t[0] for t in self.travel_world], [t[1] for t in self.travel_world]
                    )
                    self.planner.flush()
                    self._alarm(1)
                    return
                # No hard limits: the axis stalls at its end and loses steps (the board
                # counts the steps it sent: its machine position is the commanded one)
                self.origin[i] -= target[i] - min(max(target[i], lo), hi)
                target[i] = min(max(target[i], lo), hi)
        self.world = target

    def _after_motion(self) -> None:
        p = self.planner
        if self._jog_cancel and p.stopped:  # a jog cancelled (or held): stop, drop the rest
            p.flush()
            self._jog_cancel = False
            self.state = "Idle"
        if self.state in ("Run", "Jog") and p.idle:
            self.state = "Idle"

    def alarm(self, code: int) -> None:
        """Raise ``ALARM:code`` as the board would (an injected fault: a limit switch).

        Parameters
        ----------
        code : int
            GRBL's alarm code; after 1 and 2 (hard and soft limit) the board takes
            nothing but a reset.
        """
        self._alarm(code)

    def _alarm(self, code: int) -> None:
        self.planner.flush()
        self._busy = None
        self.state = "Alarm"
        self.say(f"ALARM:{code}")
        if code in (1, 2):  # a limit: a critical event, nothing but a reset until reset
            self.say("[MSG:Reset to continue]")
            self.critical = True

    def _serve(self, dt: float) -> None:
        """Finish the line in execution if it may, then take the next from the buffer.

        Not while held: GRBL suspends its main loop until the hold is resumed or reset, so
        a line sent meanwhile waits in the buffer, unanswered.
        """
        if self.critical or self.state == "Hold":
            return
        for _ in range(64):  # lines a step may finish (each answered in order)
            if self._busy is not None:
                if not self._advance_busy(dt):
                    return
                dt = 0.0
            line = self._next_line()
            if line is None:
                return
            self._execute_line(line)

    def _next_line(self) -> str | None:
        """The next complete line from the buffer.

        Stripped as GRBL's reader strips it: spaces and comments out, upper case; None while
        no line is complete.
        """
        while self.rx:
            c = self.rx.pop(0)
            if c in (0x0A, 0x0D):
                if self._comment == "(":
                    self._comment = None  # an unclosed comment ends with the line
                self._comment = None
                text = self._line.decode("ascii", "replace")
                over = self._overflow
                self._line.clear()
                self._overflow = False
                if over:
                    return "\x00overflow"
                return text
            ch = chr(c)
            if self._comment == "(":
                if ch == ")":
                    self._comment = None
                continue
            if self._comment == ";":
                continue
            if ch == "(":
                self._comment = "("
                continue
            if ch == ";":
                self._comment = ";"
                continue
            if ch in " \t" or c < 0x20:
                continue
            if len(self._line) >= LINE_SIZE - 1:
                self._overflow = True
                continue
            self._line.extend(ch.upper().encode("ascii", "replace"))
        return None

    def _answer(self, code: int) -> None:
        self.say("ok" if code == 0 else f"error:{code}")

    def _execute_line(self, text: str) -> None:
        self.lines_received.append(text)
        if text == "\x00overflow":
            self._answer(11)
            return
        if self.sleeping:
            return  # asleep: nothing but a reset
        if text.startswith("$"):
            code = self._system(text)
            if code is not None:  # None: in execution (homing, a jog waiting for room)
                self._answer(code)
            return
        if self.state == "Alarm" or self.state == "Jog":
            self._answer(9 if text else 0)
            return
        if not text:
            self._answer(0)
            return
        code = self._execute_gcode(text)
        if code is None:
            return  # waiting (planner full, dwell, sync): answered later
        self._answer(code)

    # -- what a line waits for ----------------------------------------------------------
    def _advance_busy(self, dt: float) -> bool:
        """Carry on the line in execution; True once it is answered."""
        kind, data = self._busy
        if self.state == "Alarm":
            self._busy = None
            return True
        if kind == "push":  # a motion line waits for room in the planner
            blocks, then = data
            while blocks and not self.planner.full:
                target, feed = blocks.pop(0)
                self.planner.push(target, feed)
                if self.state == "Idle":
                    self.state = "Run"
            if blocks:
                return False
            self._busy = None
            if then is not None:
                then()
            self._answer(0)
            return True
        if kind == "sync":  # wait for the planner to empty, then dwell
            secs, then = data
            if not self.planner.idle or self.state == "Hold":
                return False
            if secs > 0:
                self._busy = ("dwell", [secs, then])
                return self._advance_busy(dt)
            self._busy = None
            code = then() if then is not None else 0
            if code is None:
                return False
            self._answer(code)
            return True
        if kind == "dwell":
            data[0] -= dt
            if data[0] > 0:
                return False
            then = data[1]
            self._busy = None
            code = then() if then is not None else 0
            self._answer(code or 0)
            return True
        if kind == "home":
            return self._homing_step(data, dt)
        raise AssertionError(kind)  # pragma: no cover

    # -- $ commands ------------------------------------------------------------------------
    def _system(self, text: str) -> int:
        s = self.state
        idle_or_alarm = s in ("Idle", "Alarm")
        if text == "$":
            self.say("[HLP:$$ $# $G $I $N $x=val $Nx=line $J=line $SLP $C $X $H ~ ! ? ctrl-x]")
            return 0
        if text.startswith("$J"):
            if s not in ("Idle", "Jog"):
                return 8
            if len(text) < 3 or text[2] != "=":
                return 3
            return self._jog(text[3:])
        if text in ("$$", "$G", "$C", "$X") or text[:2] in ("$$", "$G", "$C", "$X"):
            if len(text) != 2:
                return 3
            if text == "$$":
                if s in ("Run", "Hold"):
                    return 8
                for n, v in sorted(self.settings.items()):
                    shown = f"{v:.0f}" if n in _INT_SETTINGS else _fmt(v)
                    self.say(f"${n}={shown}")
                return 0
            if text == "$G":
                self.say(self._gc_text())
                return 0
            if text == "$C":
                if s == "Check":
                    self.say("[MSG:Disabled]")
                    self.soft_reset()
                    return 0
                if s != "Idle":
                    return 8
                self.state = "Check"
                self.say("[MSG:Enabled]")
                return 0
            if s == "Alarm":
                self.say("[MSG:Caution: Unlocked]")
                self.state = "Idle"
            return 0
        if not idle_or_alarm:
            return 8
        if text == "$#":
            for k, c in enumerate(self.eeprom["coords"]):
                self.say(f"[G{54 + k}:" + ",".join(_fmt(v) for v in c) + "]")
            self.say("[G28:" + ",".join(_fmt(v) for v in self.eeprom["g28"]) + "]")
            self.say("[G30:" + ",".join(_fmt(v) for v in self.eeprom["g30"]) + "]")
            self.say("[G92:" + ",".join(_fmt(v) for v in self.g92) + "]")
            self.say(f"[TLO:{self.tlo:.3f}]")
            p, ok = self.probe
            self.say("[PRB:" + ",".join(_fmt(v) for v in p) + f":{ok}]")
            return 0
        if text.startswith("$#"):
            return 3
        if text.startswith("$H"):
            if len(text) != 2:
                return 3
            if not self.settings[22]:
                return 5
            return self._home()
        if text == "$SLP":
            self.planner.flush()
            self.state = "Sleep"
            self.sleeping = True
            self.say("[MSG:Sleeping]")
            return 0
        if text.startswith("$I"):
            if len(text) == 2:
                self.say(f"[VER:{VERSION}.{BUILD}:{self.eeprom['info']}]")
                self.say("[OPT:V,15,128]")
                return 0
            if text[2] != "=":
                return 3
            self.eeprom["info"] = text[3:]
            return 0
        if text.startswith("$RST="):
            what = text[5:]
            if what not in ("$", "#", "*"):
                return 3
            if what in ("$", "*"):
                self.eeprom["settings"] = dict(DEFAULT_SETTINGS)
            if what in ("#", "*"):
                self.eeprom["coords"] = [np.zeros(3) for _ in range(6)]
                self.eeprom["g28"], self.eeprom["g30"] = np.zeros(3), np.zeros(3)
            if what == "*":
                self.eeprom["startup"] = ["", ""]
                self.eeprom["info"] = ""
            self.say("[MSG:Restoring defaults]")
            self.soft_reset()
            return 0
        if text.startswith("$N"):
            if len(text) == 2:
                for k, line in enumerate(self.eeprom["startup"]):
                    self.say(f"$N{k}={line}")
                return 0
            m = re.fullmatch(r"\$N(\d+)=(.*)", text)
            if not m:
                return 3
            if s != "Idle":
                return 8
            k = int(m[1])
            if k > 1:
                return 3
            code = self._check_only(m[2])
            if code:
                return code
            self.eeprom["startup"][k] = m[2]
            return 0
        m = re.fullmatch(r"\$(\d+)=([-+]?(\d+\.?\d*|\.\d+))", text)
        if not m:
            if re.fullmatch(r"\$\d+", text):
                return 3
            return 2 if re.fullmatch(r"\$[\d.]*=.*", text) else 3
        n, v = int(m[1]), float(m[2])
        if n not in DEFAULT_SETTINGS:
            return 3
        if v < 0:
            return 4
        if n == 0 and v < 3:
            return 6
        if n == 20 and v and not self.settings[22]:
            return 10
        if n in _INT_SETTINGS:
            v = float(int(v))
        self.settings[n] = v
        if n in (110, 111, 112, 120, 121, 122, 11):
            self.planner.machine = self.machine()
        return 0

    def _check_only(self, text: str) -> int:
        """Whether a G-code line would parse (a startup line is checked before it is stored).

        It parses it in check mode on a copy of
        the state.
        """
        saved = (self.state, dict(self.gc), self.g92.copy())
        self.state = "Check"
        try:
            code = self._execute_gcode(text)
        finally:
            self.state, self.gc, self.g92 = saved[0], saved[1], saved[2]
        return code or 0

    def _gc_text(self) -> str:
        g = self.gc
        motion = g["motion"]
        mtext = f"G{motion:g}" if motion != int(motion) else f"G{int(motion)}"
        parts = [
            mtext,
            f"G{54 + g['coord']}",
            f"G{g['plane']}",
            f"G{g['units']}",
            f"G{g['distance']}",
            f"G{g['feed_mode']}",
        ]
        if g["program"] in (0, 2, 30):
            parts.append(f"M{g['program']}")
        parts.append(f"M{g['spindle']}")
        cool = sorted(g["coolant"])
        parts += [f"M{c}" for c in cool] if cool else ["M9"]
        parts.append(f"T{g['tool']}")
        parts.append(f"F{g['feed'] * (1 / 25.4 if g['units'] == 20 else 1):.0f}")
        parts.append(f"S{g['rpm']:.0f}")
        return "[GC:" + " ".join(parts) + "]"

    # -- homing ---------------------------------------------------------------------------
    def _home(self) -> int | None:
        """The homing cycle.

        Seek the switches, pull off; the machine position is then -pull-off on every axis
        (the switches at 0), the machine space -travel..0.
        """
        self.planner.flush()
        self.state = "Home"
        s = self.settings
        target = np.array(
            [
                self.travel_world[i][0] if int(s[23]) >> i & 1 else self.travel_world[i][1]
                for i in range(3)
            ]
        )
        self._busy = ("home", {"target": target, "speed": s[25] / 60.0})
        return None

    def _homing_step(self, data, dt: float) -> bool:
        d = data["target"] - self.world
        n = float(np.linalg.norm(d))
        step = data["speed"] * dt  # seeking at the seek rate ($25)
        if n > step:
            self.world = self.world + d / n * step
            return False
        # At the switches: pull off, then the machine position is what GRBL sets there:
        # -pull-off for an axis homed to its upper end (its switch at 0), -travel +
        # pull-off for one homed to its lower end (the machine space -travel..0).
        pull = self.settings[27]
        mpos = np.empty(3)
        world = data["target"].copy()
        for i in range(3):
            if int(self.settings[23]) >> i & 1:
                world[i] += pull
                mpos[i] = -self.settings[130 + i] + pull
            else:
                world[i] -= pull
                mpos[i] = -pull
        self.world = world
        self.origin = world - mpos
        self.planner = Planner(self.machine(), self.mpos())
        self.homed = True
        self._busy = None
        self.state = "Idle"
        self._answer(0)
        self._run_startup()
        return True

    # -- jogging ---------------------------------------------------------------------------
    def _jog(self, body: str) -> int:
        try:
            words = self._words(body)
        except _Err as e:
            return e.code
        allowed = {"G", "X", "Y", "Z", "F", "N"}
        if any(a not in allowed for a, _ in words):
            return 16
        gs = [v for a, v in words if a == "G"]
        if any(g not in (20, 21, 90, 91, 53) for g in gs):
            return 16
        feed = [v for a, v in words if a == "F"]
        if not feed:
            return 22
        axes = {a: v for a, v in words if a in "XYZ"}
        if not axes:
            return 26
        units = 20 if 20 in gs else 21 if 21 in gs else self.gc["units"]
        scale = 25.4 if units == 20 else 1.0
        relative = 91 in gs or (90 not in gs and self.gc["distance"] == 91)
        machine_frame = 53 in gs
        end = self.planner.end_position().copy()
        target = end.copy()
        wco = np.zeros(3) if machine_frame else self.wco()
        for i, a in enumerate("XYZ"):
            if a in axes:
                target[i] = end[i] + axes[a] * scale if relative else axes[a] * scale + wco[i]
        if self.settings[20] and self._outside_soft(target):
            return 15
        if self.state == "Check":
            return 0
        if not self.planner.push(target, feed[-1] * scale, jog=True):
            self._busy = ("push", ([(target, feed[-1] * scale)], None))
            return None
        self.state = "Jog"
        return 0

    def _outside_soft(self, target) -> bool:
        for i in range(3):
            t = self.settings[130 + i]
            if int(self.settings[23]) >> i & 1:
                if target[i] < 0 or target[i] > t:
                    return True
            elif target[i] > 0 or target[i] < -t:
                return True
        return False

    # -- G-code ---------------------------------------------------------------------------------
    def _words(self, text: str) -> list[tuple[str, float]]:
        out = []
        i = 0
        while i < len(text):
            c = text[i]
            if not c.isalpha():
                raise _Err(1)
            m = re.match(r"[-+]?(\d+\.?\d*|\.\d+)", text[i + 1 :])
            if not m:
                raise _Err(2)
            out.append((c, float(m[0])))
            i += 1 + len(m[0])
        return out

    def _execute_gcode(self, text: str, startup: bool = False) -> int | None:
        try:
            words = self._words(text)
        except _Err as e:
            return e.code
        g_seen, m_seen, vals = {}, {}, {}
        for a, v in words:
            if a == "G":
                key = round(v, 1)
                if key in (59.1, 59.2, 59.3):
                    return 29
                if key not in _G_GROUPS:
                    return 20
                grp = _G_GROUPS[key]
                if grp in g_seen:
                    return 21
                g_seen[grp] = key
            elif a == "M":
                if v != int(v) or int(v) not in _M_GROUPS:
                    return 20
                grp = _M_GROUPS[int(v)]
                if grp in m_seen and grp != "coolant":
                    return 21
                m_seen.setdefault(grp, []).append(int(v))
            elif a in "FIJKLNPRSTXYZ":
                if a in vals:
                    return 25
                vals[a] = v
            else:
                return 20
        if "N" in vals and not (0 <= vals["N"] <= 9999999):
            return 27
        if "T" in vals and (vals["T"] != int(vals["T"]) or vals["T"] > 255):
            return 38 if vals["T"] > 255 else 23
        g = dict(self.gc)
        if "feed_mode" in g_seen:
            g["feed_mode"] = int(g_seen["feed_mode"])
        if "units" in g_seen:
            g["units"] = int(g_seen["units"])
        scale = 25.4 if g["units"] == 20 else 1.0
        if "F" in vals:
            if vals["F"] < 0:
                return 4
            g["feed"] = vals["F"] * scale if g["feed_mode"] == 94 else vals["F"]
        if "S" in vals:
            if vals["S"] < 0:
                return 4
            g["rpm"] = vals["S"]
        if "T" in vals:
            g["tool"] = int(vals["T"])
        if "spindle" in m_seen:
            g["spindle"] = m_seen["spindle"][-1]
        if "coolant" in m_seen:
            cool = set(g["coolant"])
            for c in m_seen["coolant"]:
                cool = set() if c == 9 else cool | {c}
            g["coolant"] = cool
        for key in ("plane", "distance", "cutter"):
            if key in g_seen:
                g[key] = int(g_seen[key])
        if "coord" in g_seen:
            g["coord"] = int(g_seen["coord"]) - 54
        if "tlo" in g_seen:
            if g_seen["tlo"] == 43.1:
                if "Z" not in vals or {"X", "Y"} & set(vals):
                    return 37 if {"X", "Y"} & set(vals) else 26
                new_tlo = vals["Z"] * scale
            else:
                new_tlo = 0.0
        nonmodal = g_seen.get("nonmodal")
        motion = g_seen.get("motion", g["motion"])
        axes = {a: vals[a] * scale for a in "XYZ" if a in vals}
        if nonmodal in (10, 28, 30, 92) and "motion" in g_seen and axes:
            return 24
        if nonmodal == 53 and motion not in (0, 1):
            return 30
        if axes and motion == 80 and nonmodal not in (10, 28, 30, 92, 53):
            return 31
        # Value words no command uses.
        used = {"F", "S", "T", "N"} | set("XYZ")
        if nonmodal == 4 or nonmodal == 10:
            used.add("P")
        if nonmodal == 10:
            used.add("L")
        if motion in (2, 3):
            used |= {"I", "J", "K", "R"}
        if set(vals) - used:
            return 36
        if nonmodal == 4:
            if "P" not in vals:
                return 28
            if vals["P"] < 0:
                return 4
        if self.state == "Check" and not startup:
            self._commit_modal(g, g_seen)
            if "tlo" in g_seen:
                self.tlo = new_tlo
            return 0
        # -- execute, in GRBL's order -----------------------------------------------------
        self._commit_modal(g, g_seen)
        if "tlo" in g_seen:
            self.tlo = new_tlo
            self._report["wco"] = 0
        if nonmodal == 4:
            secs = vals["P"]
            self._busy = ("sync", [secs, None])
            return None
        if nonmodal == 10:
            return self._g10(vals, scale)
        if nonmodal in (28.1, 30.1):
            self.eeprom["g28" if nonmodal == 28.1 else "g30"] = self.mpos().copy()
            return 0
        if nonmodal == 92:
            if not axes:
                return 26
            pos = self.planner.end_position()
            base = self.eeprom["coords"][g["coord"]].copy()
            base[2] += self.tlo
            for i, a in enumerate("XYZ"):
                if a in axes:
                    self.g92[i] = pos[i] - base[i] - axes[a]
            self._report["wco"] = 0
            return 0
        if nonmodal == 92.1:
            self.g92 = np.zeros(3)
            self._report["wco"] = 0
            return 0
        if nonmodal in (28, 30):
            home = self.eeprom["g28" if nonmodal == 28 else "g30"]
            blocks = []
            if axes:
                blocks.append((self._target(axes, g, machine=False), None))
            blocks.append((home.copy(), None))
            return self._queue(blocks)
        program = m_seen.get("stop", [None])[-1]
        if axes or "motion" in g_seen:
            code = self._motion(motion, axes, vals, g, nonmodal == 53, scale)
            if code != 0:
                return code  # an error, or None: in execution (answered when done)
        if program in (2, 30):
            self.gc = self._gc_defaults() | {"feed": self.gc["feed"], "rpm": self.gc["rpm"]}
            self.g92 = np.zeros(3)

            def end():
                self.say("[MSG:Pgm End]")
                return 0

            self._busy = ("sync", [0.0, end])
            return None
        if program in (0, 1):
            self.gc["program"] = 0

            def pause():
                self.state = "Hold"
                return 0

            self._busy = ("sync", [0.0, pause])
            return None
        return 0

    def _commit_modal(self, g: dict, g_seen: dict) -> None:
        if "motion" in g_seen:
            g["motion"] = g_seen["motion"]
        self.gc = g

    def _g10(self, vals, scale) -> int:
        if "L" not in vals or "P" not in vals:
            return 28
        L, P = vals["L"], vals["P"]
        if L not in (2, 20) or P != int(P) or not 0 <= P <= 6:
            return 20 if L not in (2, 20) else 28
        k = self.gc["coord"] if P == 0 else int(P) - 1
        c = self.eeprom["coords"][k]
        pos = self.planner.end_position()
        for i, a in enumerate("XYZ"):
            if a in vals:
                v = vals[a] * scale
                c[i] = v if L == 2 else pos[i] - self.g92[i] - (self.tlo if i == 2 else 0.0) - v
        self._report["wco"] = 0
        return 0

    def _target(self, axes, g, machine: bool) -> np.ndarray:
        end = self.planner.end_position().copy()
        wco = np.zeros(3) if machine else self.wco()
        t = end.copy()
        for i, a in enumerate("XYZ"):
            if a in axes:
                t[i] = end[i] + axes[a] if g["distance"] == 91 and not machine else axes[a] + wco[i]
        return t

    def _motion(self, motion, axes, vals, g, machine, scale) -> int | None:
        if motion == 80:
            return 0
        if not axes:
            return 0 if motion in (0, 1) else 26
        target = self._target(axes, g, machine)
        if motion in (1, 2, 3) and g["feed"] <= 0:
            return 22
        feed = None if motion == 0 else g["feed"]
        if motion in (38.2, 38.3, 38.4, 38.5):
            if np.allclose(target, self.planner.end_position()):
                return 33

            def probed():  # nothing is wired to the probe pin: the travel ends untouched
                self.probe = (self.mpos().copy(), 0)
                if motion in (38.2, 38.4):
                    self._alarm(5)  # then the line's ok, as GRBL's order has it
                return 0

            def start():  # GRBL empties the planner before a probing move
                self.planner.push(target, feed)
                self.state = "Run"
                self._busy = ("sync", [0.0, probed])
                return None

            self._busy = ("sync", [0.0, start])
            return None
        if motion in (2, 3):
            try:
                blocks = self._arc(motion, target, vals, g, scale)
            except _Err as e:
                return e.code
        else:
            blocks = [(target, feed)]
        if self.settings[20]:
            for t, _ in blocks:
                if self._outside_soft(t):
                    self._alarm(2)
                    return None
        return self._queue(blocks)

    def _queue(self, blocks) -> int | None:
        """Put blocks in the planner; a full planner holds the line until there is room."""
        blocks = list(blocks)
        while blocks and not self.planner.full:
            t, f = blocks.pop(0)
            self.planner.push(t, f)
            if self.state == "Idle" and not self.planner.idle:
                self.state = "Run"
        if blocks:
            self._busy = ("push", (blocks, None))
            return None
        return 0

    def _arc(self, motion, target, vals, g, scale):
        """A G2/G3 arc in the selected plane, as chords within the arc tolerance ($12)."""
        plane = {17: (0, 1, 2), 18: (2, 0, 1), 19: (1, 2, 0)}[g["plane"]]
        a0, a1, lin = plane
        start = self.planner.end_position().copy()
        off_words = "IJK"
        if "R" in vals:
            r = vals["R"] * scale
            dx, dy = target[a0] - start[a0], target[a1] - start[a1]
            d2 = dx * dx + dy * dy
            if d2 == 0:
                raise _Err(33)
            h2 = 4 * r * r - d2
            if h2 < 0:
                raise _Err(34)
            hx = -math.sqrt(h2 / d2) / 2
            if motion == 3:
                hx = -hx
            if r < 0:
                hx, r = -hx, -r
            ci = 0.5 * (dx - dy * hx)
            cj = 0.5 * (dy + dx * hx)
        else:
            w0, w1 = off_words[a0], off_words[a1]
            if w0 not in vals and w1 not in vals:
                raise _Err(35)
            ci, cj = vals.get(w0, 0.0) * scale, vals.get(w1, 0.0) * scale
            r = math.hypot(ci, cj)
            r_end = math.hypot(target[a0] - (start[a0] + ci), target[a1] - (start[a1] + cj))
            if abs(r - r_end) > max(0.005, 0.001 * r):
                raise _Err(33)
        c0, c1 = start[a0] + ci, start[a1] + cj
        t0 = math.atan2(start[a1] - c1, start[a0] - c0)
        t1 = math.atan2(target[a1] - c1, target[a0] - c0)
        sweep = t1 - t0
        if motion == 2 and sweep >= 0:
            sweep -= 2 * math.pi
        if motion == 3 and sweep <= 0:
            sweep += 2 * math.pi
        tol = max(self.settings[12], 1e-6)
        seg_angle = 2 * math.acos(max(1 - tol / max(r, tol), -1.0))
        n = max(1, math.ceil(abs(sweep) / max(seg_angle, 1e-6)))
        out = []
        for k in range(1, n + 1):
            p = start.copy()
            a = t0 + sweep * k / n
            p[a0] = c0 + r * math.cos(a)
            p[a1] = c1 + r * math.sin(a)
            p[lin] = start[lin] + (target[lin] - start[lin]) * k / n
            out.append((p, g["feed"]))
        out[-1] = (target.copy(), g["feed"])
        return out
