"""A Marlin printer's motion, simulated: numbered, checksummed lines, M400, M114, M503.

Enough of Marlin for a host driving a printer as a rig: ``ok`` per line (``N<n> ...
*<checksum>`` checked, a bad one, or one numbered out of turn (a line lost before
it), answered with ``Error:`` and ``Resend:``), ``M110``
line numbering, ``G28`` homing, ``G92`` (set position), ``G0/G1`` with Marlin's
per-axis maximum feed rates (``M203``, mm/s) and accelerations (``M201``), ``M400``
(wait for moves), ``M114`` (position), ``M115`` (firmware), ``M503`` (settings),
``M211`` (soft endstops, in the frame ``G92`` set), the rest of the M codes
acknowledged.
"""

from __future__ import annotations

import math
import re

import numpy as np

from .._framing import xor8
from .._kinematics import Machine, Planner

__all__ = ["MarlinBoard"]

_WORD = re.compile(r"([A-Z])([-+]?\d*\.?\d+)")


class MarlinBoard:
    """The simulated printer; the controller feeds it bytes and time.

    Parameters
    ----------
    say : callable(str)
        Sends one line to the host.
    travel_world : ((x0, x1), (y0, y1), (z0, z1)), mm
        Where the axes can go in the world frame: ``G28`` homes to the lower ends, and
        the soft endstops (``M211``), while on, hold moves inside it.
    start_world : (x, y, z), mm
        Where the axes are at power-up.
    """

    def __init__(self, say, travel_world=((0.0, 200.0), (0.0, 200.0), (-20.0, 20.0)),
                 start_world=(0.0, 0.0, 0.0)) -> None:  # fmt: skip
        self.say = say
        self.travel_world = tuple(tuple(map(float, t)) for t in travel_world)
        self.world = np.asarray(start_world, dtype=float).copy()
        self.max_feed = [300.0, 300.0, 5.0]  # mm/s (M203)
        self.max_accel = [3000.0, 3000.0, 100.0]  # mm/s^2 (M201)
        self.soft_endstops = True
        self.lines_received: list[str] = []
        self.rx = bytearray()
        self.power_cycle()

    def machine(self) -> Machine:
        """The kinematics its settings give (:class:`rig.Machine`).

        Returns
        -------
        Machine
            From ``M203`` and ``M201`` (junction deviation 0.05 mm).
        """
        return Machine(tuple(v * 60.0 for v in self.max_feed), tuple(self.max_accel), 0.05)

    def power_cycle(self) -> None:
        """Reset: the position starts at 0 where the axes are, nothing is homed."""
        self.origin = self.world.copy()
        self.planner = Planner(self.machine(), self.world - self.origin)
        self.feed = 0.0
        self.relative = False
        self.expected_n = 0
        self._busy = None
        self.state = "Idle"
        self.say("start")

    soft_reset = power_cycle

    def mpos(self) -> np.ndarray:
        """The machine position, mm.

        Returns
        -------
        ndarray (3,), mm
            In the logical frame ``G92`` and ``G28`` set (what ``M114`` reports).
        """
        return self.world - self.origin

    def receive(self, data: bytes) -> None:
        """Bytes from the host, buffered until :meth:`step` reads their lines.

        ``M410`` (quick stop) acts as it arrives, as Marlin's emergency parser takes it: the
        steppers stop where they are and the queued moves are dropped (its ``ok`` comes in
        turn).

        Parameters
        ----------
        data : bytes
        """
        if b"M410" in data.upper():
            self.planner.flush()
            if self._busy == "full":
                self._busy = None
                self.say("ok")  # the move that waited for room is dropped with the rest
        self.rx.extend(data)

    def smooth_for(self) -> float:
        """Seconds ahead in which nothing happens but the running block's motion (or a dwell).

        Lines are read only while none waits; what waits goes on when the block ends; inf
        with nothing to do until a byte arrives.

        Returns
        -------
        float, s
        """
        busy, p = self._busy, self.planner
        if (busy is None and b"\n" in self.rx) or (busy == "full" and not p.full):
            return 0.0
        if busy is None and p.idle:  # nothing to do until a byte arrives
            return math.inf
        if busy == "dwell" and p.idle:
            return max(self._dwell, 0.0)
        if busy not in (None, "full", "m400", "dwell", "g92"):
            return 0.0
        return p.block_time_left()

    def worlds_after(self, dts) -> np.ndarray:
        """Where the axes are ``dts`` seconds on within :meth:`smooth_for`.

        Parameters
        ----------
        dts : array of float, s
            From now, each within :meth:`smooth_for`; the board is not stepped.

        Returns
        -------
        ndarray (n, 3), mm
            In the world (bench) frame.
        """
        return self.origin + self.planner.positions_after(dts)

    def step(self, dt: float) -> None:
        """Advance the board's time by ``dt`` s: the queued moves run.

        Parameters
        ----------
        dt : float, s
        """
        self.planner.advance(dt)
        self.world = self.origin + self.planner.position
        self.state = "Run" if not self.planner.idle else "Idle"
        if self._busy == "m400" and self.planner.idle:
            self._busy = None
            self.say("ok")
        elif self._busy == "dwell" and self.planner.idle:
            self._dwell -= dt
            if self._dwell <= 0:
                self._busy = None
                self.say("ok")
        elif self._busy == "g92" and self.planner.idle:  # the moves before it done
            for i, v in self._pending.items():
                self.origin[i] = self.world[i] - v  # the logical frame moves
            self.planner = Planner(self.machine(), self.world - self.origin)
            self._busy = None
            self.say("ok")
        elif self._busy == "full" and not self.planner.full:
            self.planner.push(*self._pending)
            self._busy = None
            self.say("ok")
        if self._busy is not None:
            return
        while b"\n" in self.rx and self._busy is None:
            i = self.rx.index(b"\n")
            line = self.rx[:i].decode("ascii", "replace").strip()
            del self.rx[: i + 1]
            if line:
                self._line(line)

    def _line(self, line: str) -> None:
        self.lines_received.append(line)
        m = re.fullmatch(r"N(\d+)\s+(.*)\*(\d+)", line)
        if m:
            body = line[: line.rindex("*")]
            if xor8(body) != int(m[3]):
                self.say(f"Error:checksum mismatch, Last Line: {self.expected_n}")
                self.say(f"Resend: {self.expected_n + 1}")
                self.say("ok")
                return
            if m[2].startswith("M110"):
                self.expected_n = 0
                self.say("ok")
                return
            if int(m[1]) != self.expected_n + 1:  # a line lost on the way: ask for it
                self.say(
                    f"Error:Line Number is not Last Line Number+1, Last Line: {self.expected_n}"
                )
                self.say(f"Resend: {self.expected_n + 1}")
                self.say("ok")
                return
            self.expected_n = int(m[1])
            line = m[2]
        up = line.upper().replace(" ", "")
        if up == "M400":
            self._busy = "m400"
            return
        if up == "M115":
            self.say("FIRMWARE_NAME:Marlin (virtual fingerdesign rig) PROTOCOL_VERSION:1.0")
            self.say("ok")
            return
        if up == "M114":
            x, y, z = self.mpos()
            self.say(f"X:{x:.2f} Y:{y:.2f} Z:{z:.2f} E:0.00 Count X:0 Y:0 Z:0")
            self.say("ok")
            return
        if up == "M503":
            f, a = self.max_feed, self.max_accel
            self.say(f"echo:  M203 X{f[0]:.2f} Y{f[1]:.2f} Z{f[2]:.2f} E25.00")
            self.say(f"echo:  M201 X{a[0]:.0f} Y{a[1]:.0f} Z{a[2]:.0f} E5000")
            self.say(f"echo:  M211 S{int(self.soft_endstops)}")
            self.say("ok")
            return
        if up.startswith("M211"):
            if "S0" in up:
                self.soft_endstops = False
            elif "S1" in up:
                self.soft_endstops = True
            (x0, x1), (y0, y1), (z0, z1) = self._box()
            self.say(
                f"echo:Soft endstops: {'On' if self.soft_endstops else 'Off'}  "
                f"Min: X{x0:.2f} Y{y0:.2f} Z{z0:.2f}  Max: X{x1:.2f} Y{y1:.2f} Z{z1:.2f}"
            )
            self.say("ok")
            return
        for code, store in (("M203", self.max_feed), ("M201", self.max_accel)):
            if up.startswith(code):
                for a, v in _WORD.findall(up[len(code) :]):
                    if a in "XYZ":
                        store["XYZ".index(a)] = float(v)
                self.planner.machine = self.machine()
                self.say("ok")
                return
        if up.startswith("M"):
            self.say("ok")
            return
        self._gcode(up)

    def _box(self):
        return tuple(
            (lo - o, hi - o) for (lo, hi), o in zip(self.travel_world, self.origin, strict=True)
        )

    def _gcode(self, up: str) -> None:
        words = _WORD.findall(up)
        if not words or "".join(f"{a}{b}" for a, b in words) != up.replace("+", ""):
            self.say("Error:malformed line")
            self.say("ok")
            return
        codes = [(a, float(b)) for a, b in words]
        g = [v for a, v in codes if a == "G"]
        axes = {a: v for a, v in codes if a in "XYZ"}
        fv = [v for a, v in codes if a == "F"]
        if fv:
            self.feed = fv[-1]
        if 90 in g:
            self.relative = False
        if 91 in g:
            self.relative = True
        if 4 in g:
            p = next((v for a, v in codes if a == "P"), 0.0)
            s = next((v for a, v in codes if a == "S"), 0.0)
            self._dwell = p / 1000.0 + s
            self._busy = "dwell"  # after the moves before it, then the dwell, then ok
            return
        if 28 in g:
            self.planner.flush()
            self.world = np.array([t[0] for t in self.travel_world])
            self.origin = self.world.copy()
            self.planner = Planner(self.machine(), np.zeros(3))
            self.say("ok")
            return
        if 92 in g:  # set the position: the logical frame (and its soft endstops) moves
            self._pending = {"XYZ".index(a): v for a, v in axes.items()}
            self._busy = "g92"
            return
        if any(v not in (0, 1, 90, 91, 21) for v in g):
            self.say("echo:Unknown command")
            self.say("ok")
            return
        if axes:
            end = self.planner.end_position().copy()
            for i, a in enumerate("XYZ"):
                if a in axes:
                    end[i] = end[i] + axes[a] if self.relative else axes[a]
            if self.soft_endstops:
                box = self._box()
                end = np.array([min(max(end[i], box[i][0]), box[i][1]) for i in range(3)])
            feed = None if 0 in g and not fv else (self.feed or 3000.0)
            if not self.planner.push(end, feed):
                self._busy = "full"
                self._pending = (end, feed)
                return
        self.say("ok")
