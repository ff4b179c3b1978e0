"""Marlin (a 3-D printer as a rig): numbered, checksummed lines, ``M114``, ``M400``, ``G28``.

Lines go numbered and checksummed (``N12 G1 X1*57``); a ``Resend: N`` is answered with
the line in flight framed afresh under N. Its maximum rates and accelerations are read
from ``M503``; its soft endstops from ``M211``; it always homes (``G28``), but a
scan never homes it unasked (the z endstop lies under the plate on its bed).
"""

from __future__ import annotations

import re

import numpy as np

from .._errors import PlanError, PositionLost, RigTimeout
from .._framing import xor8
from .._kinematics import Machine
from ._base import Dialect, Status, first_outside, register_dialect

__all__ = ["Marlin"]

_M114 = re.compile(r"X:(?P<x>-?[\d.]+)\s*Y:(?P<y>-?[\d.]+)\s*Z:(?P<z>-?[\d.]+)")
_M211 = re.compile(
    r"Soft endstops: (?P<on>On|Off)\s+Min:\s*X(?P<x0>-?[\d.]+)\s*Y(?P<y0>-?[\d.]+)\s*"
    r"Z(?P<z0>-?[\d.]+)\s+Max:\s*X(?P<x1>-?[\d.]+)\s*Y(?P<y1>-?[\d.]+)\s*Z(?P<z1>-?[\d.]+)"
)
_M503 = re.compile(r"M(?P<code>20[13])\s+X(?P<x>[\d.]+)\s+Y(?P<y>[\d.]+)\s+Z(?P<z>[\d.]+)")


def checksummed(body: str) -> bytes:
    """A Marlin line with its checksum."""
    return f"{body}*{xor8(body)}\n".encode("ascii")


#: times the same line may be asked for again before the link is given up on
RESENDS = 5


def _ok_after_resend(drv) -> None:
    """Read up to the ``ok`` Marlin sends after its ``Resend:``."""
    while drv.reader.readline(drv.timeout, "Marlin's ok after Resend") != "ok":
        pass


class Marlin(Dialect):
    """Marlin 2 on a printer, as far as a rig needs it.

    Examples
    --------
    >>> import rig
    >>> m = rig.dialect_of("marlin")
    >>> m.dwell_line(0.25), m.rate_name(0), m.greets("FIRMWARE_NAME:Marlin 2.1")
    ('G4 P250', 'M203 X', True)
    """

    name = "marlin"
    banner = "start"
    wake = b"M115\n"  # it answers with its FIRMWARE_NAME
    # no feed hold: M0 is queued behind the moves before it and answers ok only once
    # M108 (another ok) ends it; the driver read neither, and took them for the answers
    # to the next lines (hold_bytes and resume_bytes empty: the driver refuses a hold)
    reset_bytes = b"M999\n"

    def greets(self, line: str) -> bool:
        """``start`` after a reset, or ``FIRMWARE_NAME`` answering ``M115``.

        Parameters
        ----------
        line : str
            A line the board sent.

        Returns
        -------
        bool
        """
        return line.startswith(("start", "FIRMWARE_NAME"))

    def was_reset(self, line: str) -> bool:
        """``start`` alone on its line.

        Parameters
        ----------
        line : str
            A line the board sent.

        Returns
        -------
        bool
        """
        return line == "start"

    def read_settings(self, drv) -> None:
        """Line numbering restarted (``M110 N0``); rates and accelerations from ``M503``.

        Parameters
        ----------
        drv : MotionDriver
            Connected; its ``machine`` set (Marlin's defaults where ``M503`` gives none) and
            its ``wco`` zero.
        """
        drv.send("M110 N0")  # restart line numbering
        rates, accel = [300.0, 300.0, 5.0], [3000.0, 3000.0, 100.0]
        for reply in drv.send("M503"):
            m = _M503.search(reply)
            if m:
                vals = [float(m["x"]), float(m["y"]), float(m["z"])]
                if m["code"] == "203":
                    rates = vals
                else:
                    accel = vals
        drv.machine = Machine(tuple(v * 60.0 for v in rates), tuple(accel), 0.05)
        drv.wco = (0.0, 0.0, 0.0)

    def homing_enabled(self, drv) -> bool:
        """Always (``G28``).

        Parameters
        ----------
        drv : MotionDriver
            Not asked.

        Returns
        -------
        bool
            True.
        """
        return True  # G28, always

    def frame(self, drv, line: str) -> bytes:
        """Numbered and checksummed (``N12 G1 X1*57``).

        Parameters
        ----------
        drv : MotionDriver
            Its line number counted on (``M110`` restarts it at 0).
        line : str
            One G-code line, without its ending.

        Returns
        -------
        bytes
            ``N<number> <line>*<checksum>``, LF ended, ASCII.
        """
        if line.startswith("M110"):
            drv._line_no = 0
            return checksummed("N0 M110 N0")
        drv._line_no += 1
        return checksummed(f"N{drv._line_no} {line}")

    def refuses(self, reply: str) -> bool:
        """Not its checksum and line-number complaints ("... last line"), which precede a resend.

        Parameters
        ----------
        reply : str
            A reply that starts with ``error``.

        Returns
        -------
        bool
            False where it mentions the "last line".
        """
        return "last line" not in reply.lower()

    def answered(self, drv) -> None:
        """Keeps the number of the last line it answered ``ok`` (it ran all before it).

        Parameters
        ----------
        drv : MotionDriver
            Its ``dialect_state``.
        """
        drv.dialect_state["answered"] = drv._line_no
        drv.dialect_state.pop("asked", None)

    def resend(self, drv, reply: str, line: str) -> bytes | None:
        """It lost or garbled a line: the one sent, under the number it asks for, after its ok.

        ``Resend: N`` says it ran every line before N and will take N next. One line is
        in flight at a time, so the line sent is the one it lacks: sent again as N (a
        line lost on the way, whose ok never came, leaves its number unused, and the
        next is asked for under it); ``M110`` (which restarts the numbering) is sent
        again as it was. Asked for a line it has answered ``ok`` already, it contradicts
        what it ran: the position is lost. Asked for the same line more than
        :data:`RESENDS` times, the link garbles every line.

        Parameters
        ----------
        drv : MotionDriver
        reply : str
            A reply to ``line``.
        line : str
            The line sent, unframed.

        Returns
        -------
        bytes or None
            The line under its number, once the ok that follows ``Resend:`` is read;
            None for any other reply.
        """
        if not reply.lower().startswith("resend:"):
            return None
        if line.startswith("M110"):  # the numbering's own restart: framed afresh as N0
            _ok_after_resend(drv)
            return self.frame(drv, line)
        found = re.search(r"\d+", reply)
        want = int(found[0]) if found else drv._line_no
        done = drv.dialect_state.get("answered", 0)
        if want <= done:
            drv.position = None
            raise PositionLost(
                f"Marlin asked for line {want} again ({reply!r}), though it answered ok to "
                f"every line up to {done}: what it ran is not what was sent; re-establish "
                "the position (home, or the mark) before moving"
            )
        asked, times = drv.dialect_state.get("asked", (want, 0))
        times = times + 1 if asked == want else 1
        if times > RESENDS:
            raise RigTimeout(
                f"Marlin asked for line {want} {times} times: the link garbles every line"
            )
        drv.dialect_state["asked"] = (want, times)
        drv._line_no = want
        again = checksummed(f"N{want} {line}")
        _ok_after_resend(drv)
        return again

    def rate_name(self, axis: int) -> str:
        """``M203`` per axis.

        Parameters
        ----------
        axis : int
            0, 1, 2 for x, y, z.

        Returns
        -------
        str
            ``M203`` and the axis' letter.
        """
        return f"M203 {'XYZ'[axis]}"

    def home(self, drv) -> None:
        """``G28``, then its soft endstops in the frame it set (for single moves).

        Parameters
        ----------
        drv : MotionDriver
            Its soft endstops kept in ``drv.dialect_state``.
        """
        drv.send("G28", timeout=max(drv.timeout, 120))
        self._endstops(drv)

    def set_zero(self, drv, x: float, y: float, z: float) -> None:
        """``G92``, then its soft endstops in the frame it set (for single moves).

        Parameters
        ----------
        drv : MotionDriver
            Its soft endstops kept in ``drv.dialect_state``.
        x, y, z : float, mm
            Where the finger now is in the work frame.
        """
        drv.send(f"G92 X{x:.4f} Y{y:.4f} Z{z:.4f}")
        self._endstops(drv)

    def check_travel(self, drv, pts) -> None:
        """Its soft endstops (``M211``, in the current logical frame), where they are on.

        A plan beyond them would stop at them.

        Parameters
        ----------
        drv : MotionDriver
            With no position yet, nothing is checked (the frame is not established).
        pts : ndarray of shape (n, 3), mm
            The plan's points in the work frame.
        """
        if drv.position is None:
            return  # the frame is not established yet: checked after it is
        self._within(self._endstops(drv), pts, "the plan's")

    def check_target(self, drv, target) -> None:
        """A move's target against the soft endstops read when the frame was set.

        Parameters
        ----------
        drv : MotionDriver
        target : (float, float, float), mm
            The move's end in the work frame.
        """
        box = drv.dialect_state.get("endstops")
        if drv.position is not None and box is not None:
            self._within(box, np.asarray(target, dtype=float).reshape(1, 3), "a move's")

    def _endstops(self, drv):
        """``M211``: (lo, hi) where the soft endstops are on, else None; kept on ``drv``."""
        box = None
        for reply in drv.send("M211"):
            m = _M211.search(reply)
            if m is not None:
                if m["on"] == "On":
                    lo = np.array([float(m[f"{a}0"]) for a in "xyz"])
                    hi = np.array([float(m[f"{a}1"]) for a in "xyz"])
                    box = (lo, hi)
                break
        drv.dialect_state["endstops"] = box
        return box

    @staticmethod
    def _within(box, pts, what: str) -> None:
        if box is None:
            return
        lo, hi = box
        out = first_outside(pts, lo, hi)
        if out is not None:
            i, v = out
            raise PlanError(
                f"{what} {'xyz'[i]} reaches {v:.4g} mm, outside the printer's soft endstops "
                f"{lo[i]:g}..{hi[i]:g} mm (M211); check the mark"
            )

    def dwell_line(self, seconds: float) -> str:
        """``G4 P`` in milliseconds.

        Parameters
        ----------
        seconds : float, s

        Returns
        -------
        str
            ``G4 P`` and the whole milliseconds.
        """
        return f"G4 P{round(1000 * seconds)}"  # (milliseconds)

    def wait_idle(self, drv, timeout: float, poll: float):
        """``M400``: its ``ok`` comes when the moves have finished.

        Parameters
        ----------
        drv : MotionDriver
            Its queued time set to 0.
        timeout : float, s
            For ``M400``'s ok.
        poll : float, s
            Not used (Marlin is not polled).

        Returns
        -------
        Status
            From ``M114`` (:meth:`status`).
        """
        drv.send("M400", timeout=timeout)
        drv.queued_s, drv._moving = 0.0, False
        return drv.status()

    def status(self, drv):
        """``M114`` (Marlin reports no state: Idle once its moves have finished).

        Parameters
        ----------
        drv : MotionDriver

        Returns
        -------
        Status
            "Idle", ``M114``'s X, Y, Z as the work and the machine position.
        """
        for line in drv.send("M114"):
            m = _M114.search(line)
            if m:
                x, y, z = float(m["x"]), float(m["y"]), float(m["z"])
                return Status("Idle", x, y, z, (x, y, z))
        raise RigTimeout("M114 gave no position")

    def stop(self, drv, timeout: float) -> str:
        """``M410`` (quick stop: steps may be lost, the position is unknown).

        Parameters
        ----------
        drv : MotionDriver
            Its ``position`` set to None.
        timeout : float, s
            For ``M410``'s ok.

        Returns
        -------
        str
            What it did, in words.
        """
        drv.send("M410", timeout=timeout)
        drv.position = None
        return "quick stop (M410): steps may have been lost, the position is now unknown"

    def blind_step(self, drv, dz: float, feed: float) -> None:
        """Relative (``G91``), back to absolute, waited for (``M400``).

        Parameters
        ----------
        drv : MotionDriver
        dz : float, mm
            The step in z.
        feed : float, mm/min
            As given.
        """
        drv.send(f"G91 G1 Z{dz:.4f} F{feed:.1f}")
        drv.send("G90")
        drv.wait_idle()


register_dialect(Marlin())
