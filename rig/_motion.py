"""The motion driver: G-code over a serial port, GRBL 1.1 and Marlin behind one class.

Transport-agnostic: it takes a ``serial.Serial``-like object (``serial_for_url``),
reads lines with a framing helper that keeps partial lines, and times out with an
injectable monotonic clock. Every target is checked against the host-side soft
limits before it is sent; a plan is checked whole before its first move.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass
from enum import StrEnum
from typing import ClassVar

from ._errors import (
    GRBL_ALARMS,
    GRBL_ERRORS,
    AlarmError,
    ConnectionLost,
    ControllerError,
    PlanError,
    RigTimeout,
)
from ._framing import xor8
from ._limits import SoftLimits

__all__ = ["Dialect", "LineReader", "MotionDriver", "Status"]

# What GRBL 1.1 may send: ok, error:N, ALARM:N, <status>, [messages], the banner,
# $-settings and echoed startup lines (">..."). Anything else is a garbled line.
_GRBL_LINE = re.compile(r"(ok|error:\d+|ALARM:\d+|<.*>|\[.*\]|Grbl .*|\$.*|>.*)")
_STATUS = re.compile(r"<(?P<state>[A-Za-z]+)(?::\d+)?\|MPos:(?P<pos>[-\d.,]+)")
_M114 = re.compile(r"X:(?P<x>-?[\d.]+)\s*Y:(?P<y>-?[\d.]+)\s*Z:(?P<z>-?[\d.]+)")


class Dialect(StrEnum):
    GRBL = "grbl"
    MARLIN = "marlin"


@dataclass(frozen=True)
class Status:
    """The controller's state and machine position (mm)."""

    state: str
    x: float
    y: float
    z: float


class LineReader:
    """Splits a byte stream into lines; keeps a partial line until its terminator comes."""

    def __init__(self, port, clock=time.monotonic) -> None:
        self.port = port
        self.clock = clock
        self._buf = bytearray()

    def readline(self, timeout: float, waiting_for: str) -> str:
        deadline = self.clock() + timeout
        while True:
            nl = self._buf.find(b"\n")
            if nl >= 0:
                line = bytes(self._buf[:nl]).decode("ascii", "replace").strip("\r ")
                del self._buf[: nl + 1]
                if line:
                    return line
                continue
            if self.clock() > deadline:
                raise RigTimeout(f"no answer within {timeout:g} s while waiting for {waiting_for}")
            try:
                chunk = self.port.read(max(1, getattr(self.port, "in_waiting", 0) or 1))
            except OSError as err:  # pyserial's SerialException is an IOError
                raise ConnectionLost(f"the serial connection was lost: {err}") from err
            if chunk:
                self._buf.extend(chunk)

    def clear(self) -> None:
        self._buf.clear()


class MotionDriver:
    """Drives a 3-axis rig over G-code.

    Parameters
    ----------
    port : serial.Serial-like (write, read with a timeout, reset_input_buffer)
    limits : SoftLimits
        No move outside them is ever sent.
    dialect : "grbl" or "marlin"
    timeout : float, s
        How long to wait for any one answer.
    """

    BANNER: ClassVar[dict] = {Dialect.GRBL: "Grbl", Dialect.MARLIN: "start"}

    def __init__(
        self,
        port,
        limits: SoftLimits,
        dialect: str = "grbl",
        timeout: float = 5.0,
        clock=time.monotonic,
    ) -> None:
        self.port = port
        self.limits = limits
        self.dialect = Dialect(dialect)
        self.timeout = float(timeout)
        self.clock = clock
        self.reader = LineReader(port, clock)
        self.position: tuple[float, float, float] | None = None  # last commanded
        self.messages: list[str] = []
        self._line_no = 0

    # -- connection ---------------------------------------------------------------
    def connect(self, banner_timeout: float = 5.0) -> str:
        """Wait for the board's banner (opening the port resets it), then flush.

        A banner can be missed (a board that was not reset, or one that booted before
        the port was flushed), so half-way through the wait the driver asks again: a
        soft reset for GRBL (it answers with its banner), ``M115`` for Marlin.
        """
        want = (self.BANNER[self.dialect],)
        if self.dialect is Dialect.MARLIN:
            want += ("FIRMWARE_NAME",)
        start = self.clock()
        asked = False
        while True:
            now = self.clock()
            if now - start > banner_timeout:
                raise RigTimeout(
                    f"no {want[0]!r} banner within {banner_timeout:g} s: is it a "
                    f"{self.dialect.value} board on this port?"
                )
            if not asked and now - start > banner_timeout / 2:
                self._write(b"\x18" if self.dialect is Dialect.GRBL else b"M115\n")
                asked = True
            try:
                line = self.reader.readline(min(0.1, banner_timeout), f"the {want[0]!r} banner")
            except RigTimeout:
                continue
            if line.startswith(want):
                break
        time.sleep(0.05)
        self.port.reset_input_buffer()
        self.reader.clear()
        if self.dialect is Dialect.MARLIN:
            self.send("M110 N0")  # restart line numbering
        return line

    def close(self) -> None:
        self.port.close()

    # -- lines ----------------------------------------------------------------------
    def send(self, line: str, timeout: float | None = None) -> list[str]:
        """Send one line and wait for its ``ok``; return what came before it."""
        if "\n" in line or len(line) > 100:
            raise PlanError(f"G-code line {line!r} must be one line of at most 100 characters")
        wire = self._frame(line)
        self._write(wire)
        got = []
        while True:
            reply = self.reader.readline(timeout or self.timeout, f"'ok' to {line!r}")
            low = reply.lower()
            if low == "ok" or low.startswith("ok "):
                return got
            if low.startswith("error") and not (
                self.dialect is Dialect.MARLIN and "last line" in low
            ):  # Marlin's checksum and line-number complaints precede a Resend
                raise self._error(reply, line)
            if reply.startswith("ALARM:"):
                code = int(reply.split(":", 1)[1] or 0)
                raise AlarmError(code, GRBL_ALARMS.get(code, "unknown alarm"))
            if self.dialect is Dialect.GRBL and not _GRBL_LINE.fullmatch(reply):
                # The reply to this line arrived garbled: as good as lost.
                raise RigTimeout(f"a garbled reply {reply!r} to {line!r}")
            if low.startswith("resend:") and self.dialect is Dialect.MARLIN:
                # Marlin lost or garbled it: frame the same numbered line afresh and resend
                # (after its ok to the bad one).
                resend = _checksummed(f"N{self._line_no} {line}")
                while self.reader.readline(self.timeout, "Marlin's ok after Resend") != "ok":
                    pass
                self._write(resend)
                continue
            self.messages.append(reply)
            got.append(reply)

    def _frame(self, line: str) -> bytes:
        if self.dialect is Dialect.GRBL:
            return (line + "\n").encode("ascii")
        if line.startswith("M110"):
            self._line_no = 0
            return _checksummed("N0 M110 N0")
        self._line_no += 1
        return _checksummed(f"N{self._line_no} {line}")

    def _write(self, data: bytes) -> None:
        try:
            self.port.write(data)
        except OSError as err:
            raise ConnectionLost(f"the serial connection was lost: {err}") from err

    def _error(self, reply: str, line: str) -> ControllerError:
        if self.dialect is Dialect.GRBL:
            try:
                code = int(reply.split(":", 1)[1])
            except (IndexError, ValueError):
                code = None
            return ControllerError(code, line, GRBL_ERRORS.get(code, "unknown error"))
        return ControllerError(None, line, reply.split(":", 1)[-1].strip())

    # -- motion -----------------------------------------------------------------------
    def home(self) -> None:
        self.send("$H" if self.dialect is Dialect.GRBL else "G28", timeout=max(self.timeout, 60))
        self.position = (0.0, 0.0, 0.0)

    def unlock(self) -> None:
        if self.dialect is Dialect.GRBL:
            self.send("$X")

    def move_to(self, x=None, y=None, z=None, feed: float = 600.0) -> None:
        """An absolute move (mm) at ``feed`` mm/min; refused if it leaves the soft limits."""
        if self.position is None:
            raise PlanError("the position is unknown: home (or set_position) before moving")
        if not (feed > 0 and feed < 1e6):
            raise PlanError(f"feed={feed!r} mm/min must be > 0")
        px, py, pz = self.position
        t = (
            px if x is None else float(x),
            py if y is None else float(y),
            pz if z is None else float(z),
        )
        self.limits.check(*t)
        self.send(f"G90 G1 X{t[0]:.4f} Y{t[1]:.4f} Z{t[2]:.4f} F{feed:.1f}")
        self.position = t

    def run(self, points, feed: float = 600.0) -> None:
        """Move through ``points`` (n x 3, mm), the whole plan checked before the first move."""
        pts = [tuple(map(float, p)) for p in points]
        self.limits.check_plan(pts)
        for p in pts:
            self.move_to(*p, feed=feed)

    def set_position(self, x: float, y: float, z: float) -> None:
        """Declare where the machine is (after an external homing), mm."""
        self.limits.check(x, y, z)
        self.position = (float(x), float(y), float(z))

    def dwell(self, seconds: float) -> None:
        if not (seconds >= 0):
            raise PlanError(f"dwell={seconds!r} s must be >= 0")
        self.send(
            f"G4 P{seconds:.3f}"
            if self.dialect is Dialect.GRBL
            else f"G4 P{round(1000 * seconds)}",
            timeout=self.timeout + seconds,
        )

    def wait_idle(self, timeout: float = 120.0, poll: float = 0.05) -> Status:
        """Wait until motion has really finished (``ok`` only means queued).

        GRBL: ``G4 P0`` (its ``ok`` comes when the planner is empty), then ``?`` every
        ``poll`` seconds until the state is Idle.
        """
        if self.dialect is Dialect.MARLIN:
            self.send("M400", timeout=timeout)
            return self.status()
        self.send("G4 P0", timeout=timeout)
        deadline = self.clock() + timeout
        while True:
            s = self.status()
            if s.state == "Idle":
                return s
            if s.state == "Alarm":
                raise AlarmError(0, "the controller is in alarm")
            if self.clock() > deadline:
                raise RigTimeout(f"motion did not finish within {timeout:g} s")
            time.sleep(poll)

    def status(self) -> Status:
        if self.dialect is Dialect.MARLIN:
            for line in self.send("M114"):
                m = _M114.search(line)
                if m:
                    return Status("Idle", float(m["x"]), float(m["y"]), float(m["z"]))
            raise RigTimeout("M114 gave no position")
        self._write(b"?")
        while True:
            line = self.reader.readline(self.timeout, "a '<...>' status report")
            m = _STATUS.match(line)
            if m:
                x, y, z = (float(v) for v in m["pos"].split(",")[:3])
                return Status(m["state"], x, y, z)
            if line.startswith("ALARM:"):
                code = int(line.split(":", 1)[1] or 0)
                raise AlarmError(code, GRBL_ALARMS.get(code, "unknown alarm"))
            self.messages.append(line)

    def resync(self, settle: float = 0.1, timeout: float = 60.0, poll: float = 0.05) -> Status:
        """After a lost or garbled reply: drop what arrives late, wait, ask where it is.

        Waits ``settle`` s for late replies and flushes them, then polls the status
        until motion has finished and takes that position as the driver's.
        """
        time.sleep(settle)
        try:
            self.port.reset_input_buffer()
        except OSError as err:
            raise ConnectionLost(f"the serial connection was lost: {err}") from err
        self.reader.clear()
        deadline = self.clock() + timeout
        while True:
            s = self.status()
            if s.state == "Alarm":
                raise AlarmError(0, "the controller is in alarm")
            if s.state == "Idle":
                break
            if self.clock() > deadline:
                raise RigTimeout(f"motion did not finish within {timeout:g} s")
            time.sleep(poll)
        self.limits.check(s.x, s.y, s.z)
        self.position = (s.x, s.y, s.z)
        return s

    def hold(self) -> None:
        self._write(b"!" if self.dialect is Dialect.GRBL else b"M0\n")

    def resume(self) -> None:
        self._write(b"~" if self.dialect is Dialect.GRBL else b"M108\n")

    def reset(self) -> str:
        """Soft reset (GRBL 0x18): motion stops, the position becomes unknown."""
        self._write(b"\x18" if self.dialect is Dialect.GRBL else b"M999\n")
        self.position = None
        return self.connect()


def _checksummed(body: str) -> bytes:
    """A Marlin line with its checksum."""
    return f"{body}*{xor8(body)}\n".encode("ascii")
