"""A virtual motion controller (GRBL 1.1 or Marlin) on a real pseudo-terminal.

The driver's real pyserial code (or any G-code sender) talks to it unchanged: a thread
runs the simulated board (:class:`rig.sim.grbl.GrblBoard`, :class:`MarlinBoard`) on
the master side of ``os.openpty()``; clients open the slave's path like any serial
device. Opening the port resets the board, as an Uno's DTR does (the axes stop; the
bootloader drops what arrives for 1.05 s, then the banner); faults can be injected.

Time is simulated, in one of two ways:

* **simulated time that waits for the host** (the default, for a host in this process
  that opens the port with :func:`rig.open_port`): the board's clock moves only while
  that host waits, once it has seen all the board said (:mod:`rig.sim.clock`). What a
  scan records is then the same on any machine, at any load, as fast as the host can go;
* **real time** times ``speedup``, for a client that does not wait through the rig's
  clock (a G-code sender in another process, a port opened by hand) or for all clients
  with ``realtime=True``: the clock follows the wall clock, and a host that falls behind
  loses what a bench would lose.
"""

from __future__ import annotations

import math
import os
import select
import signal
import termios
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._errors import PlanError
from .._pty import Pty
from ..dialects import dialect_of
from .clock import SimClock, next_stop
from .grbl import GrblBoard
from .marlin import MarlinBoard

__all__ = ["Faults", "VirtualController"]

BOOT_S = 1.05  #: an Uno's bootloader wait after a DTR reset (simulated s), banner after
STEP_S = 0.002  #: the loop's step (real s) while the board is busy with more than motion
IDLE_S = 0.01  #: its longest wait (real s) for a byte: the sensor's frames come that often
WAKE_S = 0.05  #: on simulated time, its longest wait (real s) for the host to do something
#: an injected Ctrl-C the host's main thread has not taken in its waits through the clock
#: for this long (real s) is sent to it as SIGINT
SIGNAL_AFTER_S = 5.0


@dataclass(frozen=True)
class Faults:
    """Faults to inject (None: never), the same every time for the same values.

    Counts are of lines or frames; times are of the rig's simulated clock.
    The faults of frames and of the sensor are the sensor's (:class:`VirtualSensor`'s
    ``faults``), the others the controller's.

    Parameters
    ----------
    drop_reply_every : int, optional
        Swallow every Nth reply (``ok`` or an error).
    garble_reply_every : int, optional
        Corrupt every Nth reply.
    delay_s : float, s
        Everything the board says comes this late (simulated).
    alarm_after_lines : int, optional
        ALARM:1 (hard limit) after N lines, on a board that has alarms (GRBL).
    disconnect_after_lines : int, optional
        Close the port after N lines.
    reset_after_lines : int, optional
        The board resets (power lost) after N lines.
    reset_below_z : float, mm, optional
        It resets the first time the finger goes below z (the bench's frame; after
        ``reset_after_lines``, if set).
    drop_frame_every, garble_frame_every : int, optional
        The sensor loses (corrupts) every Nth frame.
    sensor_disconnect_after_s : float, s, optional
        The sensor's cable comes out, this long after its header.
    sensor_reboot_after_s : float, s, optional
        The sensor resets once, port open, this long after its header.
    interrupt_at_s : float, s, optional
        The operator presses Ctrl-C at this moment: the host's main thread gets
        KeyboardInterrupt in its wait through the clock (on simulated time), or SIGINT.

    Examples
    --------
    >>> import rig
    >>> rig.Faults(drop_reply_every=97).drop_reply_every  # every 97th reply lost
    97
    """

    drop_reply_every: int | None = None  #: swallow the reply to every Nth line
    garble_reply_every: int | None = None  #: corrupt the reply to every Nth line
    delay_s: float = 0.0  #: every reply comes this late (simulated s)
    alarm_after_lines: int | None = None  #: ALARM:1 (hard limit) after N lines
    disconnect_after_lines: int | None = None  #: close the port after N lines
    reset_after_lines: int | None = None  #: the board resets (power lost) after N lines
    #: it resets the first time the finger goes below z (after reset_after_lines, if set)
    reset_below_z: float | None = None
    drop_frame_every: int | None = None  #: the sensor loses every Nth frame
    garble_frame_every: int | None = None  #: the sensor corrupts every Nth frame
    sensor_disconnect_after_s: float | None = None  #: the sensor's cable comes out (sim s)
    sensor_reboot_after_s: float | None = None  #: the sensor resets once, port open (sim s)
    #: the operator presses Ctrl-C at this moment (sim s): the host's main thread gets
    #: KeyboardInterrupt in its wait through the clock (on simulated time), or SIGINT
    interrupt_at_s: float | None = None


def _grbl_board(say, travel=None, start=(0.0, 0.0, 0.0), settings=None,
                work_offset=(0.0, 0.0, 0.0), fresh_eeprom=False) -> GrblBoard:  # fmt: skip
    return GrblBoard(
        say,
        travel_world=travel or ((-50.0, 150.0), (-50.0, 150.0), (-100.0, 100.0)),
        start_world=start,
        settings=settings,
        work_offset=work_offset,
        fresh_eeprom=fresh_eeprom,
    )


def _marlin_board(say, travel=None, start=(0.0, 0.0, 0.0), **_) -> MarlinBoard:
    return MarlinBoard(say, travel_world=travel or ((0.0, 200.0), (0.0, 200.0), (-20.0, 20.0)),
                       start_world=start)  # fmt: skip


#: a dialect's name -> the maker of its virtual board: ``make(say, travel=, start=,
#: settings=, work_offset=, fresh_eeprom=)`` (``say(line)`` sends the board's output)
BOARDS: dict[str, Callable] = {"grbl": _grbl_board, "marlin": _marlin_board}


def register_board(dialect: str, make: Callable) -> None:
    """The virtual board of a registered dialect (:func:`rig.register_dialect`), by name.

    Parameters
    ----------
    dialect : str or Dialect
        The registered dialect (a PlanError if it is not).
    make : callable
        ``make(say, travel=, start=, settings=, work_offset=, fresh_eeprom=)`` gives the
        board (as :class:`GrblBoard`: ``receive``, ``step``, ``smooth_for``,
        ``worlds_after``, ``power_cycle``, ``world``, ``state``, ``lines_received``);
        ``say(line)`` sends its output. It may ignore what it has no use for.
    """
    BOARDS[dialect_of(dialect).name] = make


class VirtualController:
    r"""A GRBL 1.1 (or Marlin) board simulated on a pseudo-terminal.

    Parameters
    ----------
    dialect : str
        A registered dialect with a virtual board (:data:`BOARDS`): "grbl" or "marlin".
    speedup : float
        Simulated seconds per real second, where the rig runs in real time (for a client
        that does not wait through its clock, or with ``realtime``).
    faults : Faults
    sensor : VirtualSensor or None
        A sensor stream on its own pseudo-terminal, sampled on the controller's
        simulated clock with the finger where the axes really are (``sensor.port``).
    settings : dict
        GRBL ``$`` settings unlike the stock ones (e.g. ``{22: 1}`` for homing).
    travel : ((x0, x1), (y0, y1), (z0, z1)), mm
        Where the axes can physically go, in the bench's frame (the limit switches).
    start : (x, y, z), mm
        Where the axes are at power-up, in the bench's frame.
    work_offset : (x, y, z), mm
        The G54 work offset the board's EEPROM holds (GRBL).
    fresh_eeprom : bool
        The board's EEPROM was never written (GRBL says ``error:7`` at power-up).
    realtime : bool
        Pace every client by the wall clock (times ``speedup``), this process's too: a
        host that falls behind then loses what a bench's would.
    reset_on_open : bool
        Opening the port resets the board (an Uno's DTR line, the default); False: a board
        whose auto-reset is disabled, which goes on as it was (moving, if it was) when a
        port opens.

    Examples
    --------
    A port opened by hand (not through :func:`rig.open_port`) is a client the rig does
    not know: it runs in real time for it.

    >>> import rig, serial
    >>> with rig.VirtualController(speedup=10) as board:
    ...     port = serial.Serial(board.port, 115200, timeout=1)
    ...     banner = port.read_until(b"]\r\n")
    ...     _ = port.write(b"?")
    ...     status = port.read_until(b">")
    ...     port.close()
    >>> b"Grbl 1.1h" in banner, status.startswith(b"<Idle|MPos:0.000,0.000,0.000")
    (True, True)
    """

    def __init__(
        self,
        dialect: str = "grbl",
        speedup: float = 1.0,
        faults: Faults | None = None,
        sensor=None,
        settings: dict | None = None,
        travel=None,
        start=(0.0, 0.0, 0.0),
        work_offset=(0.0, 0.0, 0.0),
        fresh_eeprom: bool = False,
        realtime: bool = False,
        reset_on_open: bool = True,
    ) -> None:
        if not (isinstance(speedup, int | float) and math.isfinite(speedup) and speedup > 0):
            raise PlanError(f"speedup={speedup!r} must be > 0 (simulated s per real s)")
        name = dialect_of(dialect).name
        if name not in BOARDS:
            raise PlanError(
                f"dialect={name!r} has no virtual board (rig.sim.register_board): "
                f"{', '.join(sorted(BOARDS))} have"
            )
        self.dialect = name
        self.sensor = sensor
        self.sim_time = 0.0  #: simulated seconds since start
        self.speedup = float(speedup)
        self.realtime = bool(realtime)
        self.reset_on_open = bool(reset_on_open)
        self.faults = faults or Faults()
        #: the rig's clock, shared with a host in this process (:mod:`rig.sim.clock`)
        self.clock = SimClock(simulated=not self.realtime)
        self._out: list[str] = []
        self._held: list[tuple[float, bytes]] = []  # replies due later (Faults.delay_s)
        self._unsent = bytearray()  # replies the port has not taken yet
        self._closed = False
        self._responses = 0
        self._alarmed = self._reset = self._interrupted = False
        #: the injected Ctrl-C: None (none due), 0.0 (due, not given yet), or the real time
        #: the clock was given it for the host to take
        self._interrupt_due: float | None = None
        self._lock = threading.RLock()
        self.board = BOARDS[name](
            self._emit,
            travel=travel,
            start=start,
            settings=settings,
            work_offset=work_offset,
            fresh_eeprom=fresh_eeprom,
        )
        self._out.clear()  # power-up chatter before anyone listens is lost
        self._stop = threading.Event()
        self._pty = Pty()
        self.master, self._slave, self.port = self._pty.master, self._pty.slave, self._pty.port
        os.set_blocking(self.master, False)
        self.clock.add_port(self.port, self._on_attach)
        if sensor is not None:
            sensor.use_clock(self.clock, self.speedup)
        self._boot_until: float | None = None  # sim time the bootloader hands over
        #: a client the rig's clock does not know has opened a port: real time for it
        self._foreign = False
        self._thread = threading.Thread(target=self._run, name="virtual-controller", daemon=True)

    # -- what tests look at -------------------------------------------------------------------
    @property
    def lines(self) -> list[str]:
        """Every line the board took from its buffer, in order (stripped as it strips)."""
        return self.board.lines_received

    @property
    def position(self) -> list[float]:
        """Where the axes really are, in the bench's frame, mm."""
        return [float(v) for v in self.board.world]

    @property
    def state(self) -> str:
        """The board's state, as its status report names it (Idle, Run, Alarm, ...)."""
        return self.board.state

    def power_cycle(self) -> None:
        """The board loses power (or is reset by its DTR line) where it stands."""
        with self._lock:
            self.board.power_cycle()

    # -- life ---------------------------------------------------------------------------------
    def start(self) -> VirtualController:
        """Start the board's clock and loop (a thread); returns the controller.

        Returns
        -------
        VirtualController
            Itself.
        """
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the loop and close the ports (the sensor's too)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2)
        self.clock.close()
        self._close_port()
        if self.sensor is not None:
            self.sensor.close()

    def _close_port(self) -> None:
        if not self._closed:
            self._closed = True
            self.clock.gone(self.port)
        self._pty.close()

    def __enter__(self) -> VirtualController:
        """Start it (``with VirtualController() as board``)."""
        return self.start()

    def __exit__(self, *exc) -> None:
        """Stop it."""
        self.stop()

    def _on_attach(self) -> None:
        """A host is about to open the port: what waits in it from before is dropped."""
        if self._closed:
            return
        try:
            termios.tcflush(self._slave, termios.TCIFLUSH)  # written, never read
            while os.read(self.master, 4096):  # a past client's bytes the loop has not read
                pass
        except (BlockingIOError, termios.error, OSError):
            pass
        self._unsent.clear()
        self._held.clear()

    # -- output ---------------------------------------------------------------------------------
    def _emit(self, text: str) -> None:
        """A line from the board: replies (ok / error) pass the reply faults."""
        f = self.faults
        reply = text == "ok" or text.lower().startswith("error")
        if reply:
            self._responses += 1
            n = self._responses
            if f.drop_reply_every and n % f.drop_reply_every == 0:
                return
            if f.garble_reply_every and n % f.garble_reply_every == 0:
                text = text[::-1] + "#~"
        self._out.append(text)

    def _make_out(self) -> None:
        """The board's lines made for the port: at once, or once a reply delay is out.

        Counted as made before the clock moves on, so that a host waiting for them knows
        they are coming (they are written by :meth:`_write_out`).
        """
        with self._lock:  # (a power cycle from another thread says its banner meanwhile)
            out, self._out = self._out, []
        with self.clock.lock:
            if out:
                data = "".join(t + "\r\n" for t in out).encode("ascii", "replace")
                if not self._closed:
                    self._held.append((self.sim_time + self.faults.delay_s, data))
            while self._held and self._held[0][0] <= self.sim_time + 1e-12:
                data = self._held.pop(0)[1]
                self.clock.made(self.port, len(data))
                self._unsent.extend(data)

    def _write_out(self) -> None:
        """What the port takes of the lines made."""
        with self.clock.lock:
            if self._unsent and not self._closed:
                try:
                    n = self.clock.put(self.port, self.master, bytes(self._unsent))
                except OSError:
                    self._close_port()
                    return
                del self._unsent[:n]

    def _deliver(self, samples=None) -> None:
        """Everything this turn made, first made and then written.

        The board's lines (first, as its serial interrupt sends them), the sensor's frames
        for ``samples`` (times, where, until: :meth:`_step`'s); the clock moves on between
        the two, once the host can know what is coming.
        """
        self._make_out()
        s = self.sensor
        if s is not None:
            if samples is not None and samples[0]:
                s.sample(np.concatenate(samples[0]), np.concatenate(samples[1]))
            s.tick(self.sim_time)
        self.clock.advance(self.sim_time)  # all of it made: the host may look
        self._write_out()
        if s is not None:
            s.flush()
        self._interrupt()

    def _interrupt(self) -> None:
        """The injected Ctrl-C (``Faults.interrupt_at_s``) to the host's main thread.

        On simulated time the clock hands it over in the host's wait (:meth:`SimClock.
        interrupt`), once the clock stands at its moment. A host that does not wait
        through the clock for :data:`SIGNAL_AFTER_S` (its main thread busy or blocked
        elsewhere), or one in real time, is sent SIGINT instead, as a terminal would.
        """
        due = self._interrupt_due
        if due is None:
            return
        if due == 0.0:  # the clock stands at the moment
            if self.clock.simulated and self.clock.paced():
                self.clock.interrupt()  # for the host to take in its wait
                self._interrupt_due = time.monotonic()
                return
            self._interrupt_due = None
            signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
            return
        if not self.clock.interrupt_pending():
            self._interrupt_due = None  # taken (its way out may have closed the port since)
            return
        if not self.clock.paced():  # the host left without a wait to take it in
            self.clock.withdraw_interrupt()
            self._interrupt_due = None
            return
        if time.monotonic() - due >= SIGNAL_AFTER_S and self.clock.withdraw_interrupt():
            self._interrupt_due = None
            signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)

    # -- the loop ------------------------------------------------------------------------------
    def _run(self) -> None:
        last = time.monotonic()
        try:
            while not self._stop.is_set():
                if self.clock.paced():
                    self._foreign = False
                    self._paced()
                    last = time.monotonic()
                    continue
                if not (self.realtime or self._foreign):  # nobody there: time stands still
                    self._foreign = self._input() and not self.clock.paced()
                    if not self._foreign:
                        self._idle(WAKE_S)
                    last = time.monotonic()
                    continue
                now = time.monotonic()
                dt = (now - last) * self.speedup
                last = now
                if not self._realtime(dt):
                    return
        finally:
            self.clock.close()

    def _input(self) -> bool:
        """Look at the ports: an open (a reset), the host's bytes. True if anything came."""
        came = False
        if not self._closed:
            try:
                if self._pty.opened():  # the port opened: DTR resets the board
                    self._opened()
                    came = True
                data = self.clock.take(self.port, self.master)
            except OSError:
                self._close_port()
                data = b""
            if data:
                came = True
                try:  # a client writes only once its open set the port up: look again
                    if self._pty.opened():
                        self._opened()
                except OSError:
                    self._close_port()
                if self._boot_until is None:  # the bootloader drops what comes meanwhile
                    with self._lock:
                        self.board.receive(data)
        if self.sensor is not None and self.sensor.poll_open(self.sim_time, self.clock.paced()):
            came = True
        return came

    def _opened(self) -> None:
        """A client opened the port: DTR resets the board (where it does)."""
        if self.reset_on_open:
            self._boot_until = self.sim_time + BOOT_S

    def _booted(self) -> None:
        if self._boot_until is not None and self.sim_time >= self._boot_until - 1e-12:
            self._boot_until = None
            with self._lock:
                self.board.power_cycle()

    def _paced(self) -> None:
        """One turn of the loop on simulated time: run as far as the waiting host allows."""
        limit = self.clock.limit()  # before looking at the ports: the host waited first
        if self._input():
            with self._lock:
                self._advance(0.0)  # lines taken and answered now, at the same moment
                self._faults()
            self._deliver()
            return
        s = self.sensor
        if limit is None or (s is not None and s.backlogged()):
            self._deliver()
            self._idle(WAKE_S if self._interrupt_due is None else 0.02)
            return
        with self._lock:
            ahead = math.inf if self._boot_until is not None else self.board.smooth_for()
        now = self.sim_time
        # (a block's last nanoseconds, left by rounding, are a step of their own: not one
        # lost below the clock's resolution, which would carry the step to the quantum)
        events = [limit, now + max(ahead, 1e-9) if ahead > 0 else math.inf]
        if self._boot_until is not None:
            events.append(self._boot_until)
        with self.clock.lock:  # (an attach clears it from the host's thread)
            if self._held:
                events.append(self._held[0][0])
        if s is not None:
            events.append(s.next_event())
        if self.faults.interrupt_at_s is not None and not self._interrupted:
            events.append(self.faults.interrupt_at_s)
        end = next_stop(now, *events)
        with self._lock:
            samples = self._step(end - now)
            self._faults()
        self._booted()
        self._deliver(samples)

    def _realtime(self, dt: float) -> bool:
        """One turn of the loop in real time (``dt`` simulated s since the last)."""
        with self._lock:
            samples = self._step(dt)
            self._faults()
        self._deliver(samples)
        if self._closed:  # the motion port is gone (a disconnect); the sensor goes on
            if self.sensor is None or self.sensor.closed:
                return False
            time.sleep(0.002)
            self._input()
            return True
        self._booted()
        self._idle(self._wait())
        self._input()
        return True

    def _idle(self, timeout: float) -> bool:
        """Wait up to ``timeout`` real s for the host's bytes.

        Or for the host's clock, or for room for the sensor's frames; True if a byte waits.
        """
        rd = [] if self._closed else [self.master]
        if self.clock.simulated and self.clock.alive:
            rd.append(self.clock.wake_fd())
        wr = [self.sensor.master] if self.sensor is not None and self.sensor.pending() else []
        if not rd and not wr:
            time.sleep(timeout)
            return False
        try:
            ready, _, _ = select.select(rd, wr, [], timeout)
        except (OSError, ValueError):
            return False
        if self.clock.wake_fd() in ready:
            self.clock.woken()
        return self.master in ready

    def _wait(self) -> float:
        """Real seconds to wait for a byte before the clock must step again.

        Until the board's next event (a block's or a dwell's end, the bootloader's hand-over),
        at most :data:`IDLE_S`; :data:`STEP_S` while something happens now (a hold, an
        alarm, homing).
        """
        with self._lock:
            ahead = self.board.smooth_for()
        if self._boot_until is not None:
            ahead = min(ahead, max(self._boot_until - self.sim_time, 0.0))
        if self._held:
            ahead = min(ahead, max(self._held[0][0] - self.sim_time, 0.0))
        if ahead <= 0.0:
            return STEP_S
        return min(ahead / self.speedup, IDLE_S)

    def _faults(self) -> None:
        f = self.faults
        if f.interrupt_at_s is not None and not self._interrupted:
            if self.sim_time >= f.interrupt_at_s - 1e-12:
                self._interrupted = True
                self._interrupt_due = 0.0  # given once the clock stands at this moment
        n = len(self.board.lines_received)
        if f.disconnect_after_lines and n >= f.disconnect_after_lines and not self._closed:
            self._close_port()
        if f.alarm_after_lines and n >= f.alarm_after_lines and not self._alarmed:
            self._alarmed = True
            alarm = getattr(self.board, "alarm", None)  # (a board that has alarms)
            if alarm is not None:
                alarm(1)
        due = (f.reset_after_lines is None or n >= f.reset_after_lines) and (
            f.reset_below_z is None or self.board.world[2] < f.reset_below_z
        )
        due = due and (f.reset_after_lines is not None or f.reset_below_z is not None)
        if due and not self._reset:
            self._reset = True
            self.board.power_cycle()

    def _step(self, dt: float) -> tuple:
        """Advance the simulated clock by ``dt`` s.

        Returns the sensor's samples on the way: their times and the axes' positions then
        (:meth:`_deliver` turns them into frames), and the time stepped to.
        """
        s = self.sensor
        end = self.sim_time + dt
        if s is None:
            self._advance(dt)
            self.sim_time = end
            return [], [], end
        s.tick(self.sim_time)
        times, where = [], []  # arrays, one per stretch
        t = s.next_sample_time()
        period = s.period()
        while t is not None and t <= end:
            # While nothing happens but the running block's motion (or a dwell, or nothing
            # at all), its samples in closed form and the board stepped once.
            booting = self._boot_until is not None
            ahead = math.inf if booting else self.board.smooth_for()
            stop = min(end, self.sim_time + ahead * (1.0 - 1e-9))
            if t + period <= stop:
                n = int((stop - t) / period) + 1
                batch = t + period * np.arange(n + 1)  # the times t, t + p, ... up to stop
                batch = batch[batch <= stop]
                at = self.sim_time
                if booting:  # the axes stand where the reset stopped them
                    where.append(
                        np.repeat(np.asarray(self.board.world, float)[None], len(batch), 0)
                    )
                else:
                    where.append(np.asarray(self.board.worlds_after(batch - at), float))
                times.append(batch)
                self._advance(float(batch[-1]) - at)
                self.sim_time = float(batch[-1])
                t = self.sim_time + period
                continue
            self._advance(t - self.sim_time)
            self.sim_time = max(self.sim_time, t)
            times.append(np.array([t]))
            where.append(np.asarray(self.board.world, float).reshape(1, 3))
            t += period
        self._advance(end - self.sim_time)
        self.sim_time = end
        return times, where, end

    def _advance(self, dt: float) -> None:
        # The board's own timers run in small steps, so a dwell or a seek ends on time.
        if self._boot_until is not None:
            return  # in the bootloader: the axes stand where the reset stopped them
        if dt <= 0:  # no time, but a line may be taken and answered
            self.board.step(0.0)
        while dt > 0:  # in one step where nothing but the running motion happens
            h = dt if self.board.smooth_for() >= dt else min(dt, 0.01)
            self.board.step(h)
            dt -= h
