"""GRBL 1.1: its greeting, ``$`` settings, status reports, homing, jogs and stops.

What the board says is taken as it really says it: its settings are read at connect
(``$$``) and used (maximum rates and accelerations for timing and for refusing a feed
the board would silently clamp, its travel to refuse a plan outside it, homing only
where it is enabled); status reports are parsed whatever ``$10`` makes them (MPos, or
WPos with WCO, in any field order).
"""

from __future__ import annotations

import re

import numpy as np

from .._errors import AlarmError, ControllerError, PlanError, RigTimeout
from .._grbl import ERRORS, parse_setting, parse_status
from .._kinematics import Machine
from ._base import Dialect, Status, first_outside, register_dialect

__all__ = ["Grbl"]

# What GRBL 1.1 may send: ok, error:N, ALARM:N, <status>, [messages], the banner,
# $-settings and echoed startup lines (">..."). Anything else is a garbled line.
_LINE = re.compile(r"(ok|error:\d+|ALARM:\d+|<.*>|\[.*\]|Grbl .*|\$.*|>.*)")
_PARAM = re.compile(r"\[(G5[4-9]|G28|G30|G92|TLO):([-\d.,]+)\]")


class Grbl(Dialect):
    """GRBL 1.1 (an Uno's CNC shield; grblHAL and FluidNC speak it too, as far as a scan needs).

    Examples
    --------
    >>> import rig
    >>> g = rig.dialect_of("grbl")
    >>> g.banner, g.dwell_line(0.25), g.rate_name(2)
    ('Grbl', 'G4 P0.250', '$112')
    """

    name = "grbl"
    banner = "Grbl"
    wake = b"\x18"  # a soft reset: it answers with its banner
    hold_bytes = b"!"
    resume_bytes = b"~"
    reset_bytes = b"\x18"
    homes_unasked = True  # where its homing is enabled ($22=1): a CNC rig's switches
    keeps_position = True  # the G54 offset is kept in its EEPROM

    def read_settings(self, drv) -> None:
        """``$$`` (refused in inches, ``$13=1``), its kinematics from them, and ``$#``.

        Parameters
        ----------
        drv : MotionDriver
            Connected; its ``settings``, ``machine``, ``offsets`` and ``wco`` are set.
        """
        drv.settings = {}
        for reply in drv.send("$$"):
            kv = parse_setting(reply)
            if kv is not None:
                drv.settings[kv[0]] = kv[1]
        if int(drv.settings.get(13, 0)):
            raise PlanError(
                "the board reports in inches ($13=1): set $13=0 (millimetres) to use it here"
            )
        drv.machine = Machine.from_settings(drv.settings)
        self.read_offsets(drv)

    def read_offsets(self, drv) -> None:
        """The board's work offsets (``$#``) and active coordinate system (``$G``).

        Parameters
        ----------
        drv : MotionDriver
            Its ``offsets`` set, and ``wco``: the active system's offset plus G92's, and the
            tool length offset in z.
        """
        drv.offsets = {}
        for reply in drv.send("$#"):
            m = _PARAM.fullmatch(reply)
            if m:
                drv.offsets[m[1]] = tuple(float(v) for v in m[2].split(","))
        coord = "G54"
        for reply in drv.send("$G"):
            m = re.search(r"\b(G5[4-9])\b", reply)
            if m:
                coord = m[1]
        base = np.array(drv.offsets.get(coord, (0.0, 0.0, 0.0))[:3])
        g92 = np.array(drv.offsets.get("G92", (0.0, 0.0, 0.0))[:3])
        tlo = drv.offsets.get("TLO", (0.0,))[0]
        w = base + g92
        w[2] += tlo
        drv.wco = tuple(float(v) for v in w)

    def homing_enabled(self, drv) -> bool:
        """``$22``.

        Parameters
        ----------
        drv : MotionDriver
            Its settings read.

        Returns
        -------
        bool
            ``$22`` is nonzero (not given: no).
        """
        return bool(int(drv.settings.get(22, 0)))

    def no_homing(self, drv) -> str:
        """``$22=0`` says so; a board that gave no ``$22`` did not say it can.

        Parameters
        ----------
        drv : MotionDriver
            Its settings read.

        Returns
        -------
        str
            A clause: ``$22=0`` given, or no ``$22`` at all.
        """
        if 22 in drv.settings:
            return "it has homing disabled ($22=0, stock GRBL)"
        return "it did not say that it can ($$ gave no $22)"

    def garbled(self, reply: str) -> bool:
        """Anything outside GRBL 1.1's grammar of replies.

        Parameters
        ----------
        reply : str
            A reply to a line sent.

        Returns
        -------
        bool
            It is none of ok, ``error:N``, ``ALARM:N``, ``<...>``, ``[...]``, the banner, a
            ``$`` setting or an echoed ``>`` line.
        """
        return not _LINE.fullmatch(reply)

    def error(self, reply: str, line: str) -> ControllerError:
        """``error:N`` with the text GRBL 1.1 gives code N.

        Parameters
        ----------
        reply : str
            An ``error:N`` reply.
        line : str
            The line refused.

        Returns
        -------
        ControllerError
            Code N (None where the reply has no number) and GRBL's text for it.
        """
        try:
            code = int(reply.split(":", 1)[1])
        except (IndexError, ValueError):
            code = None
        return ControllerError(code, line, ERRORS.get(code, "an error code GRBL 1.1 lacks"))

    def rate_name(self, axis: int) -> str:
        """``$110``-``$112``.

        Parameters
        ----------
        axis : int
            0, 1, 2 for x, y, z.

        Returns
        -------
        str
            ``$110`` for x, ``$111`` for y, ``$112`` for z.
        """
        return f"${110 + axis}"

    def home(self, drv) -> None:
        """``$H`` (a cycle may take two minutes), then the offsets it set.

        Parameters
        ----------
        drv : MotionDriver
            Its offsets read again (:meth:`read_offsets`).
        """
        drv.send("$H", timeout=max(drv.timeout, 120))
        self.read_offsets(drv)

    def unlock(self, drv) -> None:
        """``$X`` (a board in alarm takes no motion until unlocked).

        Parameters
        ----------
        drv : MotionDriver
        """
        drv.send("$X")

    def set_zero(self, drv, x: float, y: float, z: float) -> None:
        """``G10 L20 P1``: the G54 offset, kept in the board's EEPROM.

        Parameters
        ----------
        drv : MotionDriver
            Its offsets read again (:meth:`read_offsets`).
        x, y, z : float, mm
            Where the finger now is in the work frame.
        """
        drv.send(f"G10 L20 P1 X{x:.4f} Y{y:.4f} Z{z:.4f}")
        self.read_offsets(drv)

    def check_travel(self, drv, pts) -> None:
        """Its travel ``$130-132``.

        Homed in this session: the machine space is -travel..0 (GRBL 1.1) and every
        point, taken to machine coordinates by the work offset, must lie in it. Otherwise
        the machine coordinates are wherever the board powered up (or was unlocked), so
        only the plan's extent can be checked against the travel.

        Parameters
        ----------
        drv : MotionDriver
            Its settings read (none: nothing is checked).
        pts : ndarray of shape (n, 3), mm
            The plan's points in the work frame.
        """
        if not drv.settings:
            return
        if drv.homed and drv.wco is not None:
            self._in_machine_space(drv, pts, "the plan's")
            return
        travel = _travel(drv)
        for i, a in enumerate("xyz"):
            span = float(np.ptp(pts[:, i]))
            if span > travel[i] + 1e-9:
                raise PlanError(
                    f"the plan spans {span:.4g} mm in {a}, more than the board's travel "
                    f"{travel[i]:g} mm (${130 + i})"
                )

    def check_target(self, drv, target) -> None:
        """Homed, the machine space is known (-travel..0): a target outside it is refused.

        (Not homed in this session, the machine frame is wherever the board powered up.)

        Parameters
        ----------
        drv : MotionDriver
        target : (float, float, float), mm
            The move's end in the work frame.
        """
        if drv.settings and drv.homed and drv.wco is not None:
            self._in_machine_space(drv, np.asarray(target, dtype=float).reshape(1, 3), "a move's")

    def _in_machine_space(self, drv, pts, what: str) -> None:
        travel = _travel(drv)
        out = first_outside(pts + np.asarray(drv.wco), [-t for t in travel], [0.0] * 3)
        if out is not None:
            i, v = out
            a = "xyz"[i]
            raise PlanError(
                f"{what} {a} reaches machine {a}={v:.4g} mm, outside the board's travel "
                f"-{travel[i]:g}..0 mm (${130 + i}); check the work offset"
            )

    def dwell_line(self, seconds: float) -> str:
        """``G4 P`` in seconds.

        Parameters
        ----------
        seconds : float, s

        Returns
        -------
        str
            ``G4 P`` and the seconds, to the millisecond.
        """
        return f"G4 P{seconds:.3f}"  # (seconds)

    def wait_idle(self, drv, timeout: float, poll: float):
        """``G4 P0`` (its ``ok`` comes when the planner is empty), then ``?`` until Idle.

        Parameters
        ----------
        drv : MotionDriver
            Its queued time set to 0 once Idle.
        timeout : float, s
            For ``G4 P0``'s ok, then for Idle, on ``drv.clock``.
        poll : float, s
            Between status reports.

        Returns
        -------
        Status
            The first Idle report.
        """
        drv.send("G4 P0", timeout=timeout)
        deadline = drv.clock.now() + timeout
        while True:
            s = drv.status()
            if s.state == "Idle":
                drv.queued_s = 0.0
                return s
            if s.state == "Alarm":
                raise AlarmError(0, "the controller is in alarm")
            if drv.clock.now() >= deadline:
                raise RigTimeout(f"motion did not finish within {timeout:g} s")
            drv.clock.sleep(poll)

    def status(self, drv):
        """``?``: the state and the work position, whatever ``$10`` reports.

        Parameters
        ----------
        drv : MotionDriver
            Its ``wco`` updated where the report has WCO; other lines on the way kept in its
            ``messages`` (an ``ALARM:`` line raised).

        Returns
        -------
        Status
            The work position from WPos, or MPos less the work offset; the machine position;
            the substate.
        """
        drv._write(b"?")
        while True:
            line = drv.reader.readline(drv.timeout, "a '<...>' status report")
            rep = parse_status(line)
            if rep is not None:
                if rep.state == "Idle" and drv._sending is None and not drv.held:
                    drv._moving = False
                if rep.wco is not None:
                    drv.wco = tuple(rep.wco[:3])
                wco = np.asarray(drv.wco if drv.wco is not None else (0.0, 0.0, 0.0))
                if rep.wpos is not None:
                    w = np.asarray(rep.wpos[:3])
                    mp = tuple(float(v) for v in w + wco)
                else:
                    mp = tuple(float(v) for v in rep.mpos[:3])
                    w = np.asarray(mp) - wco
                return Status(rep.state, float(w[0]), float(w[1]), float(w[2]), mp, rep.substate)
            drv._banner(line)
            if line.startswith("ALARM:"):
                raise drv._alarm(line)
            drv.messages.append(line)

    def stop(self, drv, timeout: float) -> str:
        """A jog cancelled (``0x85``), anything else held (``!``) then soft-reset (``0x18``).

        GRBL keeps the position over a reset once the hold is complete ("If reset while
        in not motion, position is retained"); one that does not stop within ``timeout``
        is reset in motion, an alarm: the position is then unknown.

        Parameters
        ----------
        drv : MotionDriver
            Its ``position`` set to None where the stop loses it (an alarm, a reset in
            motion, no answer).
        timeout : float, s
            How long a hold or a cancelled jog may take to stop the axes.

        Returns
        -------
        str
            What it did and where the axes stopped, in words.
        """
        try:
            first = drv.status()
        except RigTimeout:  # no answer: stop it blind (a hold, then a reset)
            drv._write(b"!")
            drv.clock.sleep(timeout)
            drv.position = None
            drv.reset()
            return "the board did not answer: it was held and reset; the position is unknown"
        jog = first.state == "Jog"
        if first.state == "Alarm":
            drv.position = None
            return "the board is in alarm and stopped: the position is unknown"
        if first.state == "Idle" and drv._sending is None:
            drv._moving = False
            return f"the axes stand at x {first.x:.3f} y {first.y:.3f} z {first.z:.3f} mm"
        s = first
        if first.state != "Home":  # (a homing cycle takes no hold: it is reset at once)
            drv._write(b"\x85" if jog else b"!")
            deadline = drv.clock.now() + timeout
            while drv.clock.now() < deadline:
                s = drv.status()
                if s.state in ("Alarm", "Idle") or (s.state == "Hold" and s.sub == 0):
                    break
                drv.clock.sleep(0.02)
        where = f"x {s.x:.3f} y {s.y:.3f} z {s.z:.3f} mm"
        if s.state == "Alarm":
            drv.position = None
            return f"the axes stopped at {where} in alarm: the position is unknown"
        if s.state == "Idle" and jog:
            drv._sending = None
            drv._moving = False
            if drv.position is not None:
                drv.position = (s.x, s.y, s.z)
            return f"the jog was cancelled: the axes stopped at {where}"
        complete = s.state == "Hold" and s.sub == 0
        known = drv.position is not None and complete
        drv._write(b"\x18")  # drop what was queued (from a completed hold: no alarm)
        drv._connected = False
        drv._sending = None
        drv._moving = False
        drv.connect()
        if known:
            now = drv.status()
            drv.position = (now.x, now.y, now.z)
            return (
                f"the axes stopped at {where} (feed hold, then a soft reset dropped what was "
                "queued; GRBL keeps the position over it)"
            )
        drv.position = None
        how = "held" if complete else "still moving, reset"
        return f"the axes stopped at {where} ({how}): the position is now unknown"

    def jog_cancel(self, drv) -> None:
        """``0x85``: the jog decelerates and its queue is flushed.

        Parameters
        ----------
        drv : MotionDriver
        """
        drv._write(b"\x85")

    def blind_step(self, drv, dz: float, feed: float) -> None:
        """The board's own jog (``$J=G91``), waited for on status reports.

        (G-code is locked while it jogs: error:9.)

        Parameters
        ----------
        drv : MotionDriver
        dz : float, mm
            The step in z.
        feed : float, mm/min
            Clamped to the board's maximum z rate (``$112``).
        """
        drv.send(f"$J=G91 Z{dz:.4f} F{min(feed, drv.machine.max_rate[2]):.1f}")
        deadline = drv.clock.now() + drv.timeout + 60.0
        while drv.status().state != "Idle":
            if drv.clock.now() >= deadline:
                raise RigTimeout("the jog did not finish in time")
            drv.clock.sleep(0.02)


def _travel(drv) -> list[float]:
    """The board's travel per axis, ``$130-132`` (mm; GRBL's default where unsaid)."""
    return [drv.settings.get(130 + i, 200.0) for i in range(3)]


register_dialect(Grbl())
