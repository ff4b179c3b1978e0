"""The host's clocks: the wall clock for a real bench, the board's for a simulated one.

Everything the host waits for (an ``ok``, a status report, the banner, the sensor's
samples) is waited for through a clock, which says how long the wait has lasted:

* :data:`WALL` for a real board: ``time.monotonic``, reads and sleeps as the port gives
  them;
* a simulated rig's own clock (:class:`rig.sim.SimClock`) for a virtual board on
  simulated time: a wait lasts as long as the *board's* clock says, and the board's
  clock moves only while the host waits. A host starved of CPU then neither times out
  against a board that has not moved on, nor falls behind a board that runs ahead of
  it: what it records is the same on a busy machine as on a quiet one.

:func:`clock_of` finds a port's clock: a virtual board in this process registers its
ports' paths here (:func:`register`); anything else is on the wall clock.
"""

from __future__ import annotations

import threading
import time
import weakref

__all__ = ["WALL", "WallClock", "clock_of", "register", "unregister"]


class WallClock:
    """The host's own monotonic clock: waits as long as they take in real time.

    Examples
    --------
    >>> import rig
    >>> clock = rig.clock_of("/dev/ttyACM0")  # a real port: the wall clock
    >>> clock.simulated, clock.now() > 0
    (False, True)
    """

    simulated = False

    def now(self) -> float:
        """Seconds, monotonic.

        Returns
        -------
        float, s
        """
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        """Wait ``seconds``.

        Parameters
        ----------
        seconds : float, s
            Negative: no wait.
        """
        time.sleep(max(0.0, seconds))

    def attach(self, port) -> None:
        """Nothing to do: a real port needs no introduction.

        Parameters
        ----------
        port : serial.Serial
        """

    def read(self, port, deadline: float) -> bytes:
        """What has come, or what comes within the port's own timeout (b'' if nothing).

        Parameters
        ----------
        port : serial.Serial
        deadline : float, s
            Unused: the port's own timeout bounds the wait.

        Returns
        -------
        bytes
            At most 64 KiB.
        """
        return port.read(max(1, min(getattr(port, "in_waiting", 0) or 1, 1 << 16)))

    def write(self, port, data: bytes) -> None:
        """Bytes to the port.

        Parameters
        ----------
        port : serial.Serial
        data : bytes
        """
        port.write(data)

    def waiting(self, port) -> bytes:
        """What has arrived, without waiting for more.

        Parameters
        ----------
        port : serial.Serial

        Returns
        -------
        bytes
        """
        return port.read(getattr(port, "in_waiting", 0) or 0)

    def discard(self, port) -> None:
        """Drop what waits to be read.

        Parameters
        ----------
        port : serial.Serial
        """
        port.reset_input_buffer()

    def stream(self, port, on: bool = True) -> None:
        """Nothing to do: a stream on the wall clock runs on its own.

        Parameters
        ----------
        port : serial.Serial
        on : bool
        """

    def failed(self, port, err: Exception) -> Exception:
        """The error a read or write of ``port`` met, as it is.

        Parameters
        ----------
        port : serial.Serial
        err : Exception

        Returns
        -------
        Exception
            ``err``.
        """
        return err

    def consumed(self, port, n: int) -> None:
        """Nothing to do (a simulated rig waits for its stream's reader; hardware does not).

        Parameters
        ----------
        port : serial.Serial
        n : int, bytes
            How much of the stream was read.
        """

    def drain(self, done=None) -> None:
        """Nothing to wait for: a stream on the wall clock is read as it comes.

        Parameters
        ----------
        done : callable, optional
            Unused.
        """

    def wait_until(self, done, timeout: float, poll=0.01) -> bool:
        """Poll ``done()`` every ``poll`` s until it is true (True) or ``timeout`` s pass.

        Parameters
        ----------
        done : callable
            Takes nothing, gives a bool.
        timeout : float, s
        poll : float, s, or callable
            The pause between polls (at most 0.05 s), or a function giving the next pause
            (s): how long the wait is likely to last still.

        Returns
        -------
        bool
            Whether ``done()`` came true; at the timeout, ``done()`` once more.
        """
        deadline = self.now() + timeout
        while not done():
            if self.now() > deadline:
                return bool(done())
            time.sleep(min(0.05, poll() if callable(poll) else poll))
        return True


WALL = WallClock()  #: the clock of every port no simulation claims

_lock = threading.Lock()
_clocks: dict[str, weakref.ref] = {}


def register(path: str, clock) -> None:
    """``clock`` runs the device behind ``path`` (a simulation in this process)."""
    with _lock:
        _clocks[str(path)] = weakref.ref(clock)


def unregister(path: str, clock=None) -> None:
    """The device behind ``path`` is gone (only if ``clock`` still runs it, when given)."""
    with _lock:
        ref = _clocks.get(str(path))
        if ref is not None and (clock is None or ref() is clock or ref() is None):
            del _clocks[str(path)]


def clock_of(port):
    """The clock a host judges its waits on for ``port`` (a path, or a port object).

    A virtual board on simulated time in this process: its clock, for its path and for a
    port object introduced to it before it opened (:func:`rig.open_port` does that); a
    port opened otherwise is a client it does not know, for which it runs in real time.
    Anything else (a real board, a simulation pacing itself in real time): :data:`WALL`.

    Parameters
    ----------
    port : str or serial.Serial
        A port's path, or a port object (its ``port`` attribute is the path).

    Returns
    -------
    WallClock or rig.sim.SimClock

    Examples
    --------
    >>> import rig
    >>> with rig.VirtualController() as board:
    ...     rig.clock_of(board.port) is board.clock, rig.clock_of("/dev/ttyACM0") is rig.WALL
    (True, True)
    """
    path = port if isinstance(port, str) else getattr(port, "port", None)
    with _lock:
        ref = _clocks.get(str(path)) if path is not None else None
    clock = ref() if ref is not None else None
    if clock is None or not clock.simulated:
        return WALL
    if not isinstance(port, str) and not clock.knows(port):
        return WALL
    return clock
