"""The motion driver: G-code over a serial port, any registered firmware behind one class.

Transport-agnostic: it takes a ``serial.Serial``-like object (``serial_for_url``),
reads lines with a framing helper that keeps partial lines, and judges its waits on
the port's clock (:func:`rig.clock_of`: the wall clock for a real board, the board's
own for a virtual one on simulated time). Every target is checked against the
host-side soft limits before it is sent; a plan is checked whole before its first move.
What a firmware says differently (its greeting, settings, status, homing, stops) its
dialect says (:mod:`rig.dialects`: GRBL 1.1 and Marlin).

Opening the port resets an Uno, and a reset loses the position: after a banner the
position is unknown until it is established again (homing, or
:meth:`MotionDriver.set_zero` at a known mark), and nothing moves before that. A
banner in the middle of a session raises :class:`PositionLost`.
"""

from __future__ import annotations

import math

import numpy as np

from .._clock import clock_of
from .._errors import (
    AlarmError,
    ConnectionLost,
    ControllerError,
    PlanError,
    PositionLost,
    RigError,
    RigTimeout,
)
from .._grbl import ALARMS, SETTING_NAMES
from .._kinematics import Machine, path_time
from .._limits import SoftLimits
from ..dialects import Dialect, Status, dialect_of

__all__ = ["Dialect", "LineReader", "MotionDriver", "Status"]


class LineReader:
    r"""Splits a byte stream into lines; keeps a partial line until its terminator comes.

    Parameters
    ----------
    port : serial.Serial-like
    clock : WallClock or rig.sim.SimClock, optional
        What its waits are judged on; default the port's (:func:`rig.clock_of`).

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
        """The next line, within ``timeout`` s of the clock (RigTimeout naming ``waiting_for``).

        Parameters
        ----------
        timeout : float, s
        waiting_for : str
            What the line is awaited as, for the timeout's message ("the banner").

        Returns
        -------
        str
            The line, without its terminator and surrounding spaces; blank lines skipped.
        """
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
        """Drop the partial line kept."""
        self._buf.clear()


class MotionDriver:
    """Drives a 3-axis rig over G-code.

    Parameters
    ----------
    port : serial.Serial-like (write, read with a timeout, reset_input_buffer)
    limits : SoftLimits
        No move outside them is ever sent (work coordinates, the plan's frame).
    dialect : str or Dialect
        The firmware's (:data:`rig.DIALECTS`: "grbl", "marlin", or one registered).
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

    def __init__(
        self,
        port,
        limits: SoftLimits,
        dialect: str | Dialect = "grbl",
        timeout: float = 5.0,
        clock=None,
    ) -> None:
        self.port = port
        self.limits = limits
        self.dialect = dialect_of(dialect)
        self.timeout = float(timeout)
        self.clock = clock if clock is not None else clock_of(port)
        self.reader = LineReader(port, self.clock)
        self.position: tuple[float, float, float] | None = None  # last commanded (work)
        #: the board homed in this session (since its last greeting): its machine space is
        #: then known (GRBL: -travel..0), not wherever it powered up
        self.homed = False
        #: what the dialect keeps of this board (e.g. Marlin's soft endstops), cleared at
        #: each greeting
        self.dialect_state: dict = {}
        self.messages: list[str] = []
        self.settings: dict[int, float] = {}  #: the board's settings (GRBL's $$)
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
        soft reset for GRBL (it answers with its banner), ``M115`` for Marlin (its dialect's
        ``wake``). After a banner the position is unknown (a reset is a lost position):
        establish it with :meth:`home` (where the board can) or :meth:`set_zero`.

        Parameters
        ----------
        banner_timeout : float, s
            How long to wait for the banner (of the clock).

        Returns
        -------
        str
            The banner line.
        """
        banner = self.dialect.banner
        start = self.clock.now()
        asked = False
        while True:
            now = self.clock.now()
            if now - start > banner_timeout:
                raise RigTimeout(
                    f"no {banner!r} banner within {banner_timeout:g} s: is it a "
                    f"{self.dialect.name} board on this port?"
                )
            if not asked and now - start > banner_timeout / 2:
                self._write(self.dialect.wake)
                asked = True
            try:
                line = self.reader.readline(min(0.1, banner_timeout), f"the {banner!r} banner")
            except RigTimeout:
                continue
            if line.startswith("error:7"):
                self.messages.append("the board's EEPROM was restored to its defaults (error:7)")
            if self.dialect.greets(line):
                break
        #: whether opening the port reset the board (an Uno's DTR): its banner came unasked.
        #: One that had to be asked (a soft reset) kept its machine position.
        self.reset_by_open = not asked
        self.clock.sleep(0.05)
        self.clock.discard(self.port)
        self.reader.clear()
        self.position = None
        self.homed = False
        self.dialect_state = {}  # (what the dialect keeps of the board: read anew)
        self.queued_s = 0.0
        self._connected = True
        self.dialect.read_settings(self)
        return line

    def read_offsets(self) -> None:
        """The board's work offsets again (GRBL: ``$#`` and ``$G``; none elsewhere)."""
        self.dialect.read_offsets(self)

    @property
    def homing_enabled(self) -> bool:
        """Whether the board can home: GRBL's ``$22``; Marlin always (``G28``)."""
        return self.dialect.homing_enabled(self)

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
        one that does not stop within ``timeout`` is reset in motion, an alarm: the
        position is then unknown. Marlin: ``M410`` (quick stop: steps may be lost, the
        position is unknown).

        Parameters
        ----------
        timeout : float, s, optional
            How long the axes may take to stop (of the clock); default the time to
            decelerate from the fastest feed, plus the driver's timeout.

        Returns
        -------
        str
            What it did: where the axes stand, or why the position is unknown.
        """
        if timeout is None:
            v = max(self.machine.max_rate) / 60.0
            timeout = self.timeout + v / max(min(self.machine.accel), 1e-3)
        self.queued_s = 0.0
        self.held = False
        return self.dialect.stop(self, timeout)

    # -- lines ----------------------------------------------------------------------
    def send(self, line: str, timeout: float | None = None) -> list[str]:
        """Send one line and wait for its ``ok``; return what came before it.

        Parameters
        ----------
        line : str
            One line of G-code (or a ``$`` command), at most 70 characters.
        timeout : float, s, optional
            How long to wait for each reply; default the driver's ``timeout``.

        Returns
        -------
        list of str
            The replies before the ``ok`` (also kept in ``messages``).
        """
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
                self.dialect.answered(self)
                return got
            self._banner(reply)
            if low.startswith("error") and self.dialect.refuses(reply):
                self._sending = None  # answered: refused, not running
                raise self.dialect.error(reply, line)
            if reply.startswith("ALARM:"):
                self._sending = None  # an alarm stops everything
                raise self._alarm(reply)
            if self.dialect.garbled(reply):
                # The reply to this line arrived garbled: as good as lost.
                raise RigTimeout(f"a garbled reply {reply!r} to {line!r}")
            again = self.dialect.resend(self, reply, line)
            if again is not None:  # it lost or garbled the line: asked for it again
                self._write(again)
                continue
            self.messages.append(reply)
            got.append(reply)

    def _banner(self, reply: str) -> None:
        """A banner mid-session: the board reset (power, a cable's DTR, a fault)."""
        if not self._connected:
            return
        if self.dialect.was_reset(reply):
            self.position = None
            self.homed = False
            self.resets += 1
            self.queued_s, self.held, self._sending = 0.0, False, None  # a reset stops all
            self._moving = False
            raise PositionLost(
                f"the controller reset ({reply!r}): its position is lost; re-establish it "
                "(home, or the mark) before moving"
            )

    def _frame(self, line: str) -> bytes:
        return self.dialect.frame(self, line)

    def _write(self, data: bytes) -> None:
        try:
            self.clock.write(self.port, data)
        except OSError as err:
            raise ConnectionLost(f"the serial connection was lost: {err}") from err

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
        return self.dialect.no_homing(self)

    def home(self) -> None:
        """Home (GRBL ``$H``, Marlin ``G28``); refused where the board cannot."""
        if not self.homing_enabled:
            raise PlanError(
                f"the board cannot home: {self.no_homing}; establish the position at a mark "
                "instead (rig.zero = 'mark'), or enable homing on a rig with limit switches "
                "($22=1)"
            )
        self.dialect.home(self)
        self.homed = True
        s = self.status()
        self.position = (s.x, s.y, s.z)

    def unlock(self) -> None:
        """Clear the board's alarm lock (GRBL ``$X``; nothing elsewhere)."""
        self.dialect.unlock(self)

    def set_zero(self, x: float, y: float, z: float) -> None:
        """Declare that the finger is now at (x, y, z) in the work frame (mm).

        The mark the rig's owner put it at. GRBL: ``G10 L20 P1`` (the G54 offset, kept in
        the board's EEPROM); Marlin: ``G92``.

        Parameters
        ----------
        x, y, z : float, mm
            Inside the soft limits.
        """
        self.limits.check(x, y, z)
        self.dialect.set_zero(self, x, y, z)
        self.position = (float(x), float(y), float(z))

    def set_position(self, x: float, y: float, z: float) -> None:
        """Declare where the machine is in the work frame (mm).

        Without telling the board (its own coordinates already agree: e.g. after an external
        homing).

        Parameters
        ----------
        x, y, z : float, mm
            Inside the soft limits.
        """
        self.limits.check(x, y, z)
        self.position = (float(x), float(y), float(z))

    # -- motion -----------------------------------------------------------------------
    def check_feed(self, start, end, feed: float) -> None:
        """Refuse a feed the board would clamp (its maximum rates, ``$110-112``).

        Parameters
        ----------
        start, end : array_like of shape (3,), mm
            The move's ends.
        feed : float, mm/min
        """
        cap = self.machine.rate_cap(start, end)
        if feed > cap * (1 + 1e-9):
            axis = _fastest_axis(self.machine, start, end)
            name = self.dialect.rate_name(axis)
            raise PlanError(
                f"feed={feed:g} mm/min is more than the board runs this move at "
                f"({cap:.4g} mm/min: {name}={self.machine.max_rate[axis]:g} mm/min, "
                f"{SETTING_NAMES.get(110 + axis, 'max rate')}); it would be clamped "
                "silently: lower rig.feed or raise the board's rate"
            )

    def check_travel(self, points) -> None:
        """Refuse a plan the board's own travel cannot reach.

        Its travel: GRBL's ``$130-132`` (against the machine space where it homes, else
        the plan's extent); Marlin's soft endstops, ``M211``.

        Parameters
        ----------
        points : array_like of shape (n, 3), mm
            The plan's targets, work frame.
        """
        self.dialect.check_travel(self, np.asarray(points, dtype=float).reshape(-1, 3))

    def move_to(self, x=None, y=None, z=None, feed: float = 500.0) -> None:
        """An absolute move (mm, work frame) at ``feed`` mm/min.

        Refused if it leaves the soft limits, if the position is unknown, or if the board
        would clamp the feed.

        Parameters
        ----------
        x, y, z : float, mm, optional
            The target; an axis not given stays where it is.
        feed : float, mm/min
            In 0.1..100000 mm/min.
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
        self.dialect.check_target(self, t)  # (the board's own travel, where it is known)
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
        """Move through ``points`` (n x 3, mm), the whole plan checked before the first move.

        Parameters
        ----------
        points : array_like of shape (n, 3), mm
            Targets, work frame, in order.
        feed : float, mm/min
        """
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
        pause is timed by the board, not by the host.

        Parameters
        ----------
        seconds : float, s
            At least 0.
        queued_s : float, s, optional
            How long the moves queued take (the wait for the answer lasts that long, and
            half again, more); default what the driver sent since the board was last idle.
        """
        if not (seconds >= 0):
            raise PlanError(f"dwell={seconds!r} s must be >= 0")
        queued = self.queued_s if queued_s is None else queued_s
        self.send(self.dialect.dwell_line(seconds), timeout=self.timeout + 1.5 * queued + seconds)
        self.queued_s = 0.0

    def wait_idle(self, timeout: float | None = None, poll: float = 0.05) -> Status:
        """Wait until motion has really finished (``ok`` only means queued).

        GRBL: ``G4 P0`` (its ``ok`` comes when the planner is empty), then ``?`` every
        ``poll`` seconds until the state is Idle.

        Parameters
        ----------
        timeout : float, s, optional
            Default as long as the moves queued take, and half again, past the driver's
            ``timeout``.
        poll : float, s
            Between status requests.

        Returns
        -------
        Status
            The board's, Idle.
        """
        if timeout is None:
            timeout = self.timeout + 1.5 * self.queued_s
        return self.dialect.wait_idle(self, timeout, poll)

    def status(self) -> Status:
        """The state and the work position: from ``?`` (GRBL, any ``$10``) or ``M114``.

        Returns
        -------
        Status
        """
        return self.dialect.status(self)

    def resync(self, settle: float = 0.1, timeout: float = 60.0, poll: float = 0.05) -> Status:
        """After a lost or garbled reply: drop what arrives late, wait, ask where it is.

        Waits for late replies and flushes them, then polls the status until motion has
        finished and takes that position as the driver's (the position was known, so the
        board's report of it is to be trusted; a reset in the meantime shows as a banner
        and raises :class:`PositionLost`).

        Parameters
        ----------
        settle : float, s
            How long late replies are waited for.
        timeout : float, s
            How long motion may take to finish.
        poll : float, s
            Between status requests.

        Returns
        -------
        Status
            The board's, Idle: its position is now the driver's.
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
            ln.strip().startswith(self.dialect.banner)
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

        While held, the driver sends no motion (a move is refused, naming the way out). A
        firmware without a feed hold over its serial line (Marlin: its ``M0`` waits in the
        queue, after the moves before it, and answers ``ok`` only once resumed) refuses
        it: :meth:`stop` stops the axes there.
        """
        if not self.dialect.hold_bytes:
            raise PlanError(
                f"{self.dialect.name} has no feed hold over its serial line: 'cancel' stops "
                "the axes (a quick stop; the position is then unknown)"
            )
        self._write(self.dialect.hold_bytes)
        self.held = True

    def resume(self) -> None:
        """Resume from a feed hold (GRBL ``~``: once the hold is complete)."""
        if not self.dialect.resume_bytes:
            raise PlanError(f"{self.dialect.name} has no feed hold: nothing is held to resume")
        self._write(self.dialect.resume_bytes)
        self.held = False

    def _not_held(self, what: str) -> None:
        if self.held:
            raise PlanError(
                f"held: {what} would wait until the hold ends; resume first ('resume'), or "
                "stop the motion ('cancel' in jog)"
            )

    def jog_cancel(self) -> None:
        """Cancel a jog (GRBL ``0x85``; nothing where the firmware has no jogs)."""
        self.dialect.jog_cancel(self)

    def reset(self) -> str:
        """Soft reset (GRBL 0x18): motion stops, the position becomes unknown.

        Returns
        -------
        str
            The banner the board greets with again (:meth:`connect`).
        """
        self._connected = False
        self._write(self.dialect.reset_bytes)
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
