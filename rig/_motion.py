"""The motion driver: G-code over a serial port, GRBL 1.1 and Marlin behind one class.

Transport-agnostic: it takes a ``serial.Serial``-like object (``serial_for_url``),
reads lines with a framing helper that keeps partial lines, and judges its waits on
the port's clock (:func:`rig.clock_of`: the wall clock for a real board, the board's
own for a virtual one on simulated time). Every target is checked against the
host-side soft limits before it is sent; a plan is checked whole before its first move.

What the board says is taken as it really says it (GRBL 1.1): its settings are read
at connect (``$$``) and used (maximum rates and accelerations for timing and for
refusing a feed the board would silently clamp, its travel to refuse a plan outside
it, homing only where it is enabled); status reports are parsed whatever ``$10``
makes them (MPos, or WPos with WCO, in any field order). Opening the port resets an
Uno, and a reset loses the position: after a banner the position is unknown until it
is established again (homing, or :meth:`MotionDriver.set_zero` at a known mark), and
nothing moves before that. A banner in the middle of a session raises
:class:`PositionLost`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from enum import StrEnum
from typing import ClassVar

import numpy as np

from ._clock import clock_of
from ._errors import (
    AlarmError,
    ConnectionLost,
    ControllerError,
    PlanError,
    PositionLost,
    RigError,
    RigTimeout,
)
from ._framing import xor8
from ._grbl import ALARMS, ERRORS, SETTING_NAMES, parse_setting, parse_status
from ._kinematics import Machine, path_time
from ._limits import SoftLimits

__all__ = ["Dialect", "LineReader", "MotionDriver", "Status"]

# What GRBL 1.1 may send: ok, error:N, ALARM:N, <status>, [messages], the banner,
# $-settings and echoed startup lines (">..."). Anything else is a garbled line.
_GRBL_LINE = re.compile(r"(ok|error:\d+|ALARM:\d+|<.*>|\[.*\]|Grbl .*|\$.*|>.*)")
_M114 = re.compile(r"X:(?P<x>-?[\d.]+)\s*Y:(?P<y>-?[\d.]+)\s*Z:(?P<z>-?[\d.]+)")
_M211 = re.compile(
    r"Soft endstops: (?P<on>On|Off)\s+Min:\s*X(?P<x0>-?[\d.]+)\s*Y(?P<y0>-?[\d.]+)\s*"
    r"Z(?P<z0>-?[\d.]+)\s+Max:\s*X(?P<x1>-?[\d.]+)\s*Y(?P<y1>-?[\d.]+)\s*Z(?P<z1>-?[\d.]+)"
)
_M503 = re.compile(r"M(?P<code>20[13])\s+X(?P<x>[\d.]+)\s+Y(?P<y>[\d.]+)\s+Z(?P<z>[\d.]+)")
_PARAM = re.compile(r"\[(G5[4-9]|G28|G30|G92|TLO):([-\d.,]+)\]")


class Dialect(StrEnum):
    """The G-code a board speaks: GRBL 1.1 or Marlin.

    Examples
    --------
    >>> import rig
    >>> [d.value for d in rig.Dialect]
    ['grbl', 'marlin']
    """

    GRBL = "grbl"
    MARLIN = "marlin"


@dataclass(frozen=True)
class Status:
    """The controller's state and the position in the work frame (the plan's).

    In mm; ``mpos`` is the machine position when known.

    Examples
    --------
    >>> import rig
    >>> with rig.VirtualController(speedup=20, start=(0, 0, 1)) as board:
    ...     drv = rig.MotionDriver(rig.open_port(board.port, 115200), rig.SoftLimits())
    ...     _ = drv.connect()
    ...     drv.status().state
    ...     drv.close()
    'Idle'
    """

    state: str
    x: float
    y: float
    z: float
    mpos: tuple[float, float, float] | None = None
    sub: int | None = None  #: GRBL's substate (Hold:0 a hold complete, Hold:1 stopping)


class LineReader:
    r"""Splits a byte stream into lines; keeps a partial line until its terminator comes.

    Examples
    --------
    Opening the port resets the board, which then greets:

    >>> import rig
    >>> with rig.VirtualController() as board:
    ...     port = rig.open_port(board.port, 115200)
    ...     rig.LineReader(port).readline(2.0, "the banner")
    ...     port.close()
    "Grbl 1.1h ['$' for help]"
    """

    def __init__(self, port, clock=None) -> None:
        self.port = port
        self.clock = clock if clock is not None else clock_of(port)
        self.clock.attach(port)
        self._buf = bytearray()

    def readline(self, timeout: float, waiting_for: str) -> str:
        """The next line, within ``timeout`` s of the clock (RigTimeout naming ``waiting_for``)."""
        deadline = self.clock.now() + timeout
        while True:
            nl = self._buf.find(b"\n")
            if nl >= 0:
                line = bytes(self._buf[:nl]).decode("ascii", "replace").strip("\r ")
                del self._buf[: nl + 1]
                if line:
                    return line
                continue
            if self.clock.now() >= deadline:
                raise RigTimeout(f"no answer within {timeout:g} s while waiting for {waiting_for}")
            try:
                chunk = self.clock.read(self.port, deadline)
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
        No move outside them is ever sent (work coordinates, the plan's frame).
    dialect : "grbl" or "marlin"
    timeout : float, s
        How long to wait for any one answer (on ``clock``).
    clock : optional
        What its waits are judged on; default the port's (:func:`rig.clock_of`): the
        wall clock for a real board, the board's own for a virtual one.

    Examples
    --------
    >>> import rig
    >>> board = rig.VirtualController(speedup=20, start=(0, 0, 1)).start()
    >>> drv = rig.MotionDriver(rig.open_port(board.port, 115200), rig.SoftLimits())
    >>> _ = drv.connect()
    >>> drv.set_zero(0.0, 0.0, 1.0)  # the finger stands at the rig's mark
    >>> drv.move_to(x=2.0, y=1.0, feed=300.0)
    >>> drv.position
    (2.0, 1.0, 1.0)
    >>> drv.move_to(z=-20.0)  # below the soft limits: refused, nothing sent
    Traceback (most recent call last):
    ...
    rig._errors.SoftLimitError: ...
    >>> drv.close(); board.stop()
    """

    BANNER: ClassVar[dict] = {Dialect.GRBL: "Grbl", Dialect.MARLIN: "start"}

    def __init__(
        self,
        port,
        limits: SoftLimits,
        dialect: str = "grbl",
        timeout: float = 5.0,
        clock=None,
    ) -> None:
        self.port = port
        self.limits = limits
        self.dialect = Dialect(dialect)
        self.timeout = float(timeout)
        self.clock = clock if clock is not None else clock_of(port)
        self.reader = LineReader(port, self.clock)
        self.position: tuple[float, float, float] | None = None  # last commanded (work)
        self.messages: list[str] = []
        self.settings: dict[int, float] = {}  #: the board's $$ (GRBL)
        self.offsets: dict[str, tuple[float, ...]] = {}  #: the board's $# (GRBL)
        self.wco: tuple[float, float, float] | None = None  #: work offset, mm
        self.machine = Machine()  #: the board's kinematics (stock GRBL until read)
        self.resets = 0  #: banners seen since connect
        self.reset_by_open = True  #: (see :meth:`connect`)
        #: seconds the moves sent since the board was last seen idle take (its kinematics):
        #: a wait for them to finish lasts that long (and half again) past ``timeout``
        self.queued_s = 0.0
        #: the board was told to hold (feed hold) and not to resume: no motion is sent
        self.held = False
        #: what the last stop at close did (None: nothing needed stopping)
        self.stopped: str | None = None
        self._sending: str | None = None  #: a line sent whose answer has not come
        #: a motion line was sent and the board not seen Idle since
        self._moving = False
        self._line_no = 0
        self._connected = False

    # -- connection ---------------------------------------------------------------
    def connect(self, banner_timeout: float = 5.0) -> str:
        """Wait for the board's banner (opening the port resets it), read its settings.

        A banner can be missed (a board that was not reset, or one that booted before
        the port was flushed), so half-way through the wait the driver asks again: a
        soft reset for GRBL (it answers with its banner), ``M115`` for Marlin. After a
        banner the position is unknown (a reset is a lost position): establish it with
        :meth:`home` (where the board can) or :meth:`set_zero`.
        """
        want = (self.BANNER[self.dialect],)
        if self.dialect is Dialect.MARLIN:
            want += ("FIRMWARE_NAME",)
        start = self.clock.now()
        asked = False
        while True:
            now = self.clock.now()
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
            if line.startswith("error:7"):
                self.messages.append("the board's EEPROM was restored to its defaults (error:7)")
            if line.startswith(want):
                break
        #: whether opening the port reset the board (an Uno's DTR): its banner came unasked.
        #: One that had to be asked (a soft reset) kept its machine position.
        self.reset_by_open = not asked
        self.clock.sleep(0.05)
        self.clock.discard(self.port)
        self.reader.clear()
        self.position = None
        self.queued_s = 0.0
        self._connected = True
        if self.dialect is Dialect.MARLIN:
            self.send("M110 N0")  # restart line numbering
            self._read_marlin_settings()
        else:
            self._read_grbl_settings()
        return line

    def _read_grbl_settings(self) -> None:
        self.settings = {}
        for reply in self.send("$$"):
            kv = parse_setting(reply)
            if kv is not None:
                self.settings[kv[0]] = kv[1]
        if int(self.settings.get(13, 0)):
            raise PlanError(
                "the board reports in inches ($13=1): set $13=0 (millimetres) to use it here"
            )
        self.machine = Machine.from_settings(self.settings)
        self.read_offsets()

    def read_offsets(self) -> None:
        """The board's work offsets (``$#``) and active coordinate system (``$G``)."""
        self.offsets = {}
        for reply in self.send("$#"):
            m = _PARAM.fullmatch(reply)
            if m:
                self.offsets[m[1]] = tuple(float(v) for v in m[2].split(","))
        coord = "G54"
        for reply in self.send("$G"):
            m = re.search(r"\b(G5[4-9])\b", reply)
            if m:
                coord = m[1]
        base = np.array(self.offsets.get(coord, (0.0, 0.0, 0.0))[:3])
        g92 = np.array(self.offsets.get("G92", (0.0, 0.0, 0.0))[:3])
        tlo = self.offsets.get("TLO", (0.0,))[0]
        w = base + g92
        w[2] += tlo
        self.wco = tuple(float(v) for v in w)

    def _read_marlin_settings(self) -> None:
        rates, accel = [300.0, 300.0, 5.0], [3000.0, 3000.0, 100.0]
        for reply in self.send("M503"):
            m = _M503.search(reply)
            if m:
                vals = [float(m["x"]), float(m["y"]), float(m["z"])]
                if m["code"] == "203":
                    rates = vals
                else:
                    accel = vals
        self.machine = Machine(tuple(v * 60.0 for v in rates), tuple(accel), 0.05)
        self.wco = (0.0, 0.0, 0.0)

    @property
    def homing_enabled(self) -> bool:
        """Whether the board can home: GRBL's ``$22``; Marlin always (``G28``)."""
        if self.dialect is Dialect.MARLIN:
            return True
        return bool(int(self.settings.get(22, 0)))

    def close(self) -> None:
        """Stop the axes if they may be moving (:meth:`stop`), then close the port.

        What the stop did is kept in ``stopped`` (None if nothing needed stopping); a stop
        that fails (a dead port) does not keep the port from closing.
        """
        try:
            if self.may_be_moving:
                self.stopped = self.stop()
        except (RigError, OSError) as err:
            self.stopped = f"the axes could not be stopped ({err}): stop the board by hand"
        finally:
            self.port.close()

    def __enter__(self) -> MotionDriver:
        """The driver for a ``with`` block, whose end (however it comes) stops the axes."""
        return self

    def __exit__(self, kind, err, tb) -> None:
        """Stop the axes if they may be moving, close the port.

        An error on the way out says where they stopped (its message gains what
        :meth:`stop` said).
        """
        self.close()
        if err is not None and self.stopped:
            if str(err):
                err.args = (f"{err}; {self.stopped}", *err.args[1:])
            else:  # a bare Ctrl-C
                err.args = (f"stopped (Ctrl-C); {self.stopped}",)

    # -- stopping -------------------------------------------------------------------------
    @property
    def may_be_moving(self) -> bool:
        """Whether the board may be moving or about to.

        Moves sent that were not seen to finish, a line whose answer has not come, or a
        hold.
        """
        return self._connected and (self._moving or self._sending is not None or self.held)

    def stop(self, timeout: float | None = None) -> str:
        """Stop the axes where they are, as the firmware documents it; what it did, in words.

        GRBL 1.1: a jog is cancelled (``0x85``: it decelerates, its queue is flushed, the
        board is Idle); anything else is held (``!``: it decelerates to ``Hold:0``), then
        soft-reset (``0x18``) to drop what was queued. GRBL keeps the position over a reset
        once the hold is complete ("If reset while in not motion, position is retained");
        one that does not stop within ``timeout`` (of the clock: the time to decelerate from
        the fastest feed, plus the driver's timeout) is reset in motion, an alarm: the
        position is then unknown. Marlin: ``M410`` (quick stop: steps may be lost, the
        position is unknown).
        """
        if timeout is None:
            v = max(self.machine.max_rate) / 60.0
            timeout = self.timeout + v / max(min(self.machine.accel), 1e-3)
        self.queued_s = 0.0
        self.held = False
        if self.dialect is Dialect.MARLIN:
            self.send("M410", timeout=timeout)
            self.position = None
            return "quick stop (M410): steps may have been lost, the position is now unknown"
        try:
            first = self.status()
        except RigTimeout:  # no answer: stop it blind (a hold, then a reset)
            self._write(b"!")
            self.clock.sleep(timeout)
            self.position = None
            self.reset()
            return "the board did not answer: it was held and reset; the position is unknown"
        jog = first.state == "Jog"
        if first.state == "Alarm":
            self.position = None
            return "the board is in alarm and stopped: the position is unknown"
        if first.state == "Idle" and self._sending is None:
            self._moving = False
            return f"the axes stand at x {first.x:.3f} y {first.y:.3f} z {first.z:.3f} mm"
        s = first
        if first.state != "Home":  # (a homing cycle takes no hold: it is reset at once)
            self._write(b"\x85" if jog else b"!")
            deadline = self.clock.now() + timeout
            while self.clock.now() < deadline:
                s = self.status()
                if s.state in ("Alarm", "Idle") or (s.state == "Hold" and s.sub == 0):
                    break
                self.clock.sleep(0.02)
        where = f"x {s.x:.3f} y {s.y:.3f} z {s.z:.3f} mm"
        if s.state == "Alarm":
            self.position = None
            return f"the axes stopped at {where} in alarm: the position is unknown"
        if s.state == "Idle" and jog:
            self._sending = None
            self._moving = False
            if self.position is not None:
                self.position = (s.x, s.y, s.z)
            return f"the jog was cancelled: the axes stopped at {where}"
        complete = s.state == "Hold" and s.sub == 0
        known = self.position is not None and complete
        self._write(b"\x18")  # drop what was queued (from a completed hold: no alarm)
        self._connected = False
        self._sending = None
        self._moving = False
        self.connect()
        if known:
            now = self.status()
            self.position = (now.x, now.y, now.z)
            return (
                f"the axes stopped at {where} (feed hold, then a soft reset dropped what was "
                "queued; GRBL keeps the position over it)"
            )
        self.position = None
        how = "held" if complete else "still moving, reset"
        return f"the axes stopped at {where} ({how}): the position is now unknown"

    # -- lines ----------------------------------------------------------------------
    def send(self, line: str, timeout: float | None = None) -> list[str]:
        """Send one line and wait for its ``ok``; return what came before it."""
        if "\n" in line or len(line) > 70:
            raise PlanError(f"G-code line {line!r} must be one line of at most 70 characters")
        self._not_held(repr(line))
        wire = self._frame(line)
        self._sending = line
        if line[:1].upper() == "G" or line[:2].upper() in ("$J", "$H"):
            self._moving = True  # (until a status report says Idle)
        self._write(wire)
        got = []
        while True:
            reply = self.reader.readline(timeout or self.timeout, f"'ok' to {line!r}")
            low = reply.lower()
            if low == "ok" or low.startswith("ok "):
                self._sending = None
                return got
            self._banner(reply)
            if low.startswith("error") and not (
                self.dialect is Dialect.MARLIN and "last line" in low
            ):  # Marlin's checksum and line-number complaints precede a Resend
                self._sending = None  # answered: refused, not running
                raise self._error(reply, line)
            if reply.startswith("ALARM:"):
                self._sending = None  # an alarm stops everything
                raise self._alarm(reply)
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

    def _banner(self, reply: str) -> None:
        """A banner mid-session: the board reset (power, a cable's DTR, a fault)."""
        if not self._connected:
            return
        if reply.startswith(self.BANNER[self.dialect]) and (
            self.dialect is not Dialect.MARLIN or reply == "start"
        ):
            self.position = None
            self.resets += 1
            self.queued_s, self.held, self._sending = 0.0, False, None  # a reset stops all
            self._moving = False
            raise PositionLost(
                f"the controller reset ({reply!r}): its position is lost; re-establish it "
                "(home, or the mark) before moving"
            )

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
            self.clock.write(self.port, data)
        except OSError as err:
            raise ConnectionLost(f"the serial connection was lost: {err}") from err

    def _error(self, reply: str, line: str) -> ControllerError:
        if self.dialect is Dialect.GRBL:
            try:
                code = int(reply.split(":", 1)[1])
            except (IndexError, ValueError):
                code = None
            return ControllerError(code, line, ERRORS.get(code, "an error code GRBL 1.1 lacks"))
        return ControllerError(None, line, reply.split(":", 1)[-1].strip())

    def _alarm(self, reply: str) -> AlarmError:
        try:
            code = int(reply.split(":", 1)[1])
        except (IndexError, ValueError):
            code = 0
        text = ALARMS.get(code, "an alarm code GRBL 1.1 lacks")
        if text.endswith("re-home") and not self.homing_enabled:  # the advice it can take
            text = text[: -len("re-home")] + "set it again at the mark (the board cannot home)"
        return AlarmError(code, text)

    # -- position -----------------------------------------------------------------------
    @property
    def no_homing(self) -> str:
        """Why the board cannot home, as it said it (or did not say)."""
        if 22 in self.settings:
            return "it has homing disabled ($22=0, stock GRBL)"
        return "it did not say that it can ($$ gave no $22)"

    def home(self) -> None:
        """Home (GRBL ``$H``, Marlin ``G28``); refused where the board cannot."""
        if not self.homing_enabled:
            raise PlanError(
                f"the board cannot home: {self.no_homing}; establish the position at a mark "
                "instead (rig.zero = 'mark'), or enable homing on a rig with limit switches "
                "($22=1)"
            )
        self.send("$H" if self.dialect is Dialect.GRBL else "G28", timeout=max(self.timeout, 120))
        if self.dialect is Dialect.GRBL:
            self.read_offsets()
        s = self.status()
        self.position = (s.x, s.y, s.z)

    def unlock(self) -> None:
        if self.dialect is Dialect.GRBL:
            self.send("$X")

    def set_zero(self, x: float, y: float, z: float) -> None:
        """Declare that the finger is now at (x, y, z) in the work frame (mm).

        The mark the rig's owner put it at. GRBL: ``G10 L20 P1`` (the G54 offset, kept in
        the board's EEPROM); Marlin: ``G92``.
        """
        self.limits.check(x, y, z)
        if self.dialect is Dialect.GRBL:
            self.send(f"G10 L20 P1 X{x:.4f} Y{y:.4f} Z{z:.4f}")
            self.read_offsets()
        else:
            self.send(f"G92 X{x:.4f} Y{y:.4f} Z{z:.4f}")
        self.position = (float(x), float(y), float(z))

    def set_position(self, x: float, y: float, z: float) -> None:
        """Declare where the machine is in the work frame (mm).

        Without telling the board (its own coordinates already agree: e.g. after an external
        homing).
        """
        self.limits.check(x, y, z)
        self.position = (float(x), float(y), float(z))

    # -- motion -----------------------------------------------------------------------
    def check_feed(self, start, end, feed: float) -> None:
        """Refuse a feed the board would clamp (its maximum rates, ``$110-112``)."""
        cap = self.machine.rate_cap(start, end)
        if feed > cap * (1 + 1e-9):
            axis = _fastest_axis(self.machine, start, end)
            name = f"${110 + axis}" if self.dialect is Dialect.GRBL else f"M203 {'XYZ'[axis]}"
            raise PlanError(
                f"feed={feed:g} mm/min is more than the board runs this move at "
                f"({cap:.4g} mm/min: {name}={self.machine.max_rate[axis]:g} mm/min, "
                f"{SETTING_NAMES.get(110 + axis, 'max rate')}); it would be clamped "
                "silently: lower rig.feed or raise the board's rate"
            )

    def check_travel(self, points) -> None:
        """Refuse a plan the board's own travel cannot reach.

        Its travel: ``$130-132``; Marlin's: its soft endstops, ``M211``.

        Homing enabled: the machine space is -travel..0 (GRBL 1.1) and every point,
        taken to machine coordinates by the work offset, must lie in it. Without
        homing the machine coordinates are wherever the board powered up, so only the
        plan's extent can be checked against the travel.
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        if self.dialect is Dialect.MARLIN:
            self._check_marlin_box(pts)
            return
        if not self.settings:
            return
        travel = [self.settings.get(130 + i, 200.0) for i in range(3)]
        if self.homing_enabled and self.wco is not None:
            m = pts + np.asarray(self.wco)
            for i, a in enumerate("xyz"):
                lo, hi = float(m[:, i].min()), float(m[:, i].max())
                if lo < -travel[i] - 1e-9 or hi > 1e-9:
                    raise PlanError(
                        f"the plan's {a} reaches machine {a}={lo if lo < -travel[i] else hi:.4g} "
                        f"mm, outside the board's travel -{travel[i]:g}..0 mm (${130 + i}); "
                        "check the work offset"
                    )
            return
        for i, a in enumerate("xyz"):
            span = float(np.ptp(pts[:, i]))
            if span > travel[i] + 1e-9:
                raise PlanError(
                    f"the plan spans {span:.4g} mm in {a}, more than the board's travel "
                    f"{travel[i]:g} mm (${130 + i})"
                )

    def _check_marlin_box(self, pts: np.ndarray) -> None:
        """Refuse a plan beyond Marlin's soft endstops, where they are on.

        ``M211`` reports its soft endstops in the current (logical) frame; where they are
        on, a plan beyond them would stop at them: refused.
        """
        if self.position is None:
            return  # the frame is not established yet: checked after it is
        for reply in self.send("M211"):
            m = _M211.search(reply)
            if m is None:
                continue
            if m["on"] != "On":
                return
            lo = np.array([float(m[f"{a}0"]) for a in "xyz"])
            hi = np.array([float(m[f"{a}1"]) for a in "xyz"])
            for i, a in enumerate("xyz"):
                v0, v1 = float(pts[:, i].min()), float(pts[:, i].max())
                if v0 < lo[i] - 1e-9 or v1 > hi[i] + 1e-9:
                    raise PlanError(
                        f"the plan's {a} reaches {v0 if v0 < lo[i] else v1:.4g} mm, outside "
                        f"the printer's soft endstops {lo[i]:g}..{hi[i]:g} mm (M211); check "
                        "the mark"
                    )
            return

    def move_to(self, x=None, y=None, z=None, feed: float = 500.0) -> None:
        """An absolute move (mm, work frame) at ``feed`` mm/min.

        Refused if it leaves the soft limits, if the position is unknown, or if the board
        would clamp the feed.
        """
        if self.position is None:
            raise PlanError(
                "the position is unknown (the board was reset or not yet zeroed): home "
                "or set the zero at the mark before moving"
            )
        self._not_held("a move")
        if not (isinstance(feed, int | float) and 0.1 <= feed <= 100_000):
            raise PlanError(f"feed={feed!r} mm/min must be a number in 0.1..100000 mm/min")
        px, py, pz = self.position
        t = (
            px if x is None else float(x),
            py if y is None else float(y),
            pz if z is None else float(z),
        )
        self.limits.check(*t)
        self.check_feed(self.position, t, feed)
        took = path_time(self.machine, self.position, [(t, feed)])
        self.queued_s += took  # before the line goes: a Ctrl-C after its ok still knows
        try:
            self.send(f"G90 G1 X{t[0]:.4f} Y{t[1]:.4f} Z{t[2]:.4f} F{feed:.1f}")
        except ControllerError:
            self.queued_s -= took  # refused: not queued
            raise
        self.position = t

    def run(self, points, feed: float = 500.0) -> None:
        """Move through ``points`` (n x 3, mm), the whole plan checked before the first move."""
        pts = [tuple(map(float, p)) for p in points]
        self.limits.check_plan(pts)
        self.check_travel(pts)
        if self.position is not None:
            prev = self.position
            for p in pts:
                self.check_feed(prev, p, feed)
                prev = p
        for p in pts:
            self.move_to(*p, feed=feed)

    def dwell(self, seconds: float, queued_s: float | None = None) -> None:
        """Pause ``seconds`` once the moves already queued have finished.

        The board's G4 waits for its planner to empty, then dwells, then answers, so the
        pause is timed by the board, not by the host; ``queued_s``: how long those moves
        take (default: what the driver sent since the board was last idle).
        """
        if not (seconds >= 0):
            raise PlanError(f"dwell={seconds!r} s must be >= 0")
        queued = self.queued_s if queued_s is None else queued_s
        self.send(
            f"G4 P{seconds:.3f}"
            if self.dialect is Dialect.GRBL
            else f"G4 P{round(1000 * seconds)}",
            timeout=self.timeout + 1.5 * queued + seconds,
        )
        self.queued_s = 0.0

    def wait_idle(self, timeout: float | None = None, poll: float = 0.05) -> Status:
        """Wait until motion has really finished (``ok`` only means queued).

        GRBL: ``G4 P0`` (its ``ok`` comes when the planner is empty), then ``?`` every
        ``poll`` seconds until the state is Idle. ``timeout``: by default as long as the
        moves queued take, and half again, past the driver's ``timeout``.
        """
        if timeout is None:
            timeout = self.timeout + 1.5 * self.queued_s
        if self.dialect is Dialect.MARLIN:
            self.send("M400", timeout=timeout)
            self.queued_s, self._moving = 0.0, False
            return self.status()
        self.send("G4 P0", timeout=timeout)
        deadline = self.clock.now() + timeout
        while True:
            s = self.status()
            if s.state == "Idle":
                self.queued_s = 0.0
                return s
            if s.state == "Alarm":
                raise AlarmError(0, "the controller is in alarm")
            if self.clock.now() >= deadline:
                raise RigTimeout(f"motion did not finish within {timeout:g} s")
            self.clock.sleep(poll)

    def status(self) -> Status:
        """The state and the work position: from ``?`` (GRBL, any ``$10``) or ``M114``."""
        if self.dialect is Dialect.MARLIN:
            for line in self.send("M114"):
                m = _M114.search(line)
                if m:
                    x, y, z = float(m["x"]), float(m["y"]), float(m["z"])
                    return Status("Idle", x, y, z, (x, y, z))
            raise RigTimeout("M114 gave no position")
        self._write(b"?")
        while True:
            line = self.reader.readline(self.timeout, "a '<...>' status report")
            rep = parse_status(line)
            if rep is not None:
                if rep.state == "Idle" and self._sending is None and not self.held:
                    self._moving = False
                if rep.wco is not None:
                    self.wco = tuple(rep.wco[:3])
                wco = np.asarray(self.wco if self.wco is not None else (0.0, 0.0, 0.0))
                if rep.wpos is not None:
                    w = np.asarray(rep.wpos[:3])
                    mp = tuple(float(v) for v in w + wco)
                else:
                    mp = tuple(float(v) for v in rep.mpos[:3])
                    w = np.asarray(mp) - wco
                return Status(rep.state, float(w[0]), float(w[1]), float(w[2]), mp, rep.substate)
            self._banner(line)
            if line.startswith("ALARM:"):
                raise self._alarm(line)
            self.messages.append(line)

    def resync(self, settle: float = 0.1, timeout: float = 60.0, poll: float = 0.05) -> Status:
        """After a lost or garbled reply: drop what arrives late, wait, ask where it is.

        Waits ``settle`` s for late replies and flushes them, then polls the status
        until motion has finished and takes that position as the driver's (the
        position was known, so the board's report of it is to be trusted; a reset in
        the meantime shows as a banner and raises :class:`PositionLost`).
        """
        self.queued_s = 0.0  # waited for below, however long
        self.clock.sleep(settle)
        try:
            pending = self.clock.waiting(self.port)
        except OSError as err:
            raise ConnectionLost(f"the serial connection was lost: {err}") from err
        text = bytes(self.reader._buf) + (pending or b"")
        self.reader.clear()
        if any(
            ln.strip().startswith(self.BANNER[self.dialect])
            for ln in text.decode("ascii", "replace").splitlines()
        ):
            self.position = None
            raise PositionLost("the controller reset: its position is lost")
        deadline = self.clock.now() + timeout
        while True:
            s = self.status()
            if s.state == "Alarm":
                raise AlarmError(0, "the controller is in alarm")
            if s.state == "Idle":
                break
            if self.clock.now() >= deadline:
                raise RigTimeout(f"motion did not finish within {timeout:g} s")
            self.clock.sleep(poll)
        if self.position is None:
            raise PositionLost("the position is unknown: home or set the zero at the mark")
        self.limits.check(s.x, s.y, s.z)
        self.position = (s.x, s.y, s.z)
        return s

    def hold(self) -> None:
        """Feed hold: the axes decelerate to a stop, and nothing runs until :meth:`resume`.

        While held, the driver sends no motion (a move is refused, naming the way out).
        """
        self._write(b"!" if self.dialect is Dialect.GRBL else b"M0\n")
        self.held = True

    def resume(self) -> None:
        """Resume from a feed hold (GRBL ``~``: once the hold is complete)."""
        self._write(b"~" if self.dialect is Dialect.GRBL else b"M108\n")
        self.held = False

    def _not_held(self, what: str) -> None:
        if self.held:
            raise PlanError(
                f"held: {what} would wait until the hold ends; resume first ('resume'), or "
                "stop the motion ('cancel' in jog)"
            )

    def jog_cancel(self) -> None:
        if self.dialect is Dialect.GRBL:
            self._write(b"\x85")

    def reset(self) -> str:
        """Soft reset (GRBL 0x18): motion stops, the position becomes unknown."""
        self._connected = False
        self._write(b"\x18" if self.dialect is Dialect.GRBL else b"M999\n")
        self.position = None
        self.held = False
        self._sending = None
        self._moving = False
        return self.connect()


def _fastest_axis(machine: Machine, start, end) -> int:
    d = np.abs(np.asarray(end, dtype=float) - np.asarray(start, dtype=float))
    n = float(np.linalg.norm(d)) or 1.0
    u = d / n
    caps = [machine.max_rate[i] / u[i] if u[i] > 1e-12 else math.inf for i in range(3)]
    return int(np.argmin(caps))


def _checksummed(body: str) -> bytes:
    """A Marlin line with its checksum."""
    return f"{body}*{xor8(body)}\n".encode("ascii")
