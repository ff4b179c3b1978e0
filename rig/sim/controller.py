"""A virtual motion controller (GRBL 1.1 or Marlin) on a real pseudo-terminal.

The driver's real pyserial code (or any G-code sender) talks to it unchanged: a thread
runs the simulated board (:class:`rig.sim.grbl.GrblBoard`, :class:`MarlinBoard`) on
the master side of ``os.openpty()``; clients open the slave's path like any serial
device. Time is simulated (``speedup`` simulated seconds per real one); opening the
port resets the board, as an Uno's DTR does (the axes stop; the bootloader drops what
arrives for 1.05 s, then the banner); faults can be injected.
"""

from __future__ import annotations

import math
import os
import select
import threading
import time
from dataclasses import dataclass

import numpy as np

from .._errors import PlanError
from .._pty import Pty
from .grbl import GrblBoard
from .marlin import MarlinBoard

__all__ = ["Faults", "VirtualController"]

BOOT_S = 1.05  #: an Uno's bootloader wait after a DTR reset (simulated s), banner after
STEP_S = 0.002  #: the loop's step (real s) while the board is busy with more than motion
IDLE_S = 0.01  #: its longest wait (real s) for a byte: the sensor's frames come that often


@dataclass(frozen=True)
class Faults:
    """Faults to inject (None: never).

    Examples
    --------
    >>> import rig
    >>> rig.Faults(drop_reply_every=97).drop_reply_every  # every 97th reply lost
    97
    """

    drop_reply_every: int | None = None  #: swallow the reply to every Nth line
    garble_reply_every: int | None = None  #: corrupt the reply to every Nth line
    delay_s: float = 0.0  #: before every reply
    alarm_after_lines: int | None = None  #: ALARM:1 (hard limit) after N lines
    disconnect_after_lines: int | None = None  #: close the port after N lines
    reset_after_lines: int | None = None  #: the board resets (power lost) after N lines
    #: it resets the first time the finger goes below z (after reset_after_lines, if set)
    reset_below_z: float | None = None
    drop_frame_every: int | None = None  #: the sensor loses every Nth frame
    garble_frame_every: int | None = None  #: the sensor corrupts every Nth frame
    sensor_disconnect_after_s: float | None = None  #: the sensor's cable comes out (sim s)
    sensor_reboot_after_s: float | None = None  #: the sensor resets once, port open (sim s)


class VirtualController:
    r"""A GRBL 1.1 (or Marlin) board simulated on a pseudo-terminal.

    Parameters
    ----------
    dialect : "grbl" or "marlin"
    speedup : simulated seconds per real second (tests run motion fast)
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

    Examples
    --------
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
    ) -> None:
        if not (math.isfinite(speedup) and speedup > 0):
            raise PlanError(f"speedup={speedup!r} must be > 0 (simulated s per real s)")
        if dialect not in ("grbl", "marlin"):
            raise PlanError(f"dialect={dialect!r} must be 'grbl' or 'marlin'")
        self.dialect = dialect
        self.sensor = sensor
        if sensor is not None:
            sensor.boot_s = 0.3 * float(speedup)
            sensor.timescale = float(speedup)  # its clock runs that much faster: it says so
            # the stream runs speedup times faster: a link that holds as many real
            # seconds of it as a bench's does (a host's pause costs what it costs there)
            sensor.buffer = int(sensor.buffer * max(1.0, float(speedup)))
        self.sim_time = 0.0  #: simulated seconds since start
        self.speedup = float(speedup)
        self.faults = faults or Faults()
        self._out: list[str] = []
        self._closed = False
        self._responses = 0
        self._lock = threading.RLock()
        if dialect == "grbl":
            self.board = GrblBoard(
                self._emit,
                travel_world=travel or ((-50.0, 150.0), (-50.0, 150.0), (-100.0, 100.0)),
                start_world=start,
                settings=settings,
                work_offset=work_offset,
                fresh_eeprom=fresh_eeprom,
            )
        else:
            self.board = MarlinBoard(
                self._emit,
                travel_world=travel or ((0.0, 200.0), (0.0, 200.0), (-20.0, 20.0)),
                start_world=start,
            )
        self._out.clear()  # power-up chatter before anyone listens is lost
        self._stop = threading.Event()
        self._pty = Pty()
        self.master, self._slave, self.port = self._pty.master, self._pty.slave, self._pty.port
        self._boot_until: float | None = None  # sim time the bootloader hands over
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
        """Start the board's clock and loop (a thread); returns the controller."""
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the loop and close the ports (the sensor's too)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2)
        self._close_port()
        if self.sensor is not None:
            self.sensor.close()

    def _close_port(self) -> None:
        self._closed = True
        self._pty.close()

    def __enter__(self) -> VirtualController:
        """Start it (``with VirtualController() as board``)."""
        return self.start()

    def __exit__(self, *exc) -> None:
        """Stop it."""
        self.stop()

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

    def _flush_out(self) -> None:
        if not self._out or self._closed:
            self._out.clear()
            return
        data = "".join(t + "\r\n" for t in self._out).encode("ascii", "replace")
        self._out.clear()
        if self.faults.delay_s:
            time.sleep(self.faults.delay_s)
        try:
            os.write(self.master, data)
        except OSError:
            self._close_port()

    # -- the loop ------------------------------------------------------------------------------
    def _run(self) -> None:
        last = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            with self._lock:
                samples = self._step((now - last) * self.speedup)
                self._faults()
            last = now
            self._flush_out()  # the board's answers first, as its serial interrupt sends them
            self._sense(*samples)
            if self._closed:  # the motion port is gone (a disconnect); the sensor goes on
                if self.sensor is None or self.sensor.closed:
                    return
                time.sleep(0.002)
                continue
            try:
                if self._pty.opened():  # the port opened: DTR resets the board
                    self._boot_until = self.sim_time + BOOT_S
            except OSError:
                return
            if self._boot_until is not None and self.sim_time >= self._boot_until:
                self._boot_until = None
                with self._lock:
                    self.board.power_cycle()
            try:
                ready, _, _ = select.select([self.master], [], [], self._wait())
            except (OSError, ValueError):
                return
            if not ready:
                continue
            try:
                data = os.read(self.master, 1024)
            except OSError:
                return
            try:  # a client writes only once its open set the port up: look again
                if self._pty.opened():
                    self._boot_until = self.sim_time + BOOT_S
            except OSError:
                return
            if self._boot_until is None:  # the bootloader drops what comes meanwhile
                with self._lock:
                    self.board.receive(data)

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
        if ahead <= 0.0:
            return STEP_S
        return min(ahead / self.speedup, IDLE_S)

    def _faults(self) -> None:
        f = self.faults
        n = len(self.board.lines_received)
        if f.disconnect_after_lines and n >= f.disconnect_after_lines and not self._closed:
            self._close_port()
        if f.alarm_after_lines and n >= f.alarm_after_lines and not getattr(self, "_alarmed", 0):
            self._alarmed = 1
            if self.dialect == "grbl":
                self.board._alarm(1)
        due = (f.reset_after_lines is None or n >= f.reset_after_lines) and (
            f.reset_below_z is None or self.board.world[2] < f.reset_below_z
        )
        due = due and (f.reset_after_lines is not None or f.reset_below_z is not None)
        if due and not getattr(self, "_reset", 0):
            self._reset = 1
            self.board.power_cycle()

    def _step(self, dt: float) -> tuple:
        """Advance the simulated clock by ``dt`` s.

        Returns the sensor's samples on the way: their times and the axes' positions then
        (:meth:`_sense` turns them into frames), and the time stepped to.
        """
        s = self.sensor
        end = self.sim_time + dt
        if s is None:
            self._advance(dt)
            self.sim_time = end
            return [], [], end
        s.poll_open(self.sim_time)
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

    def _sense(self, times: list, where: list, end: float) -> None:
        """The sensor's frames for the samples :meth:`_step` took, up to time ``end``."""
        s = self.sensor
        if s is None:
            return
        if times:
            s.sample(np.concatenate(times), np.concatenate(where))
        s.tick(end)
        s.flush()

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
