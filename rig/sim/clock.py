"""Simulated time that waits for the host: a virtual rig's clock and its handshake.

A virtual rig (:class:`rig.VirtualController` and its sensor) and the host code driving
it (the motion driver, the sensor's reader, a scan's runner) share one clock. The rule
that makes a virtual scan the same on a busy machine as on a quiet one:

* **the clock moves only while the host waits.** A host waits through the clock (it
  reads a port, sleeps, or waits for its stream to hold something); while nothing
  waits, the host is busy (deciding, writing, recording) and simulated time stands still,
  however long that takes in real time;
* **it moves only once the host has seen everything.** Before the clock moves the rig
  has taken every byte the host wrote, and the host waiting to read a port has read
  every byte the rig wrote there (counted on both sides, so no kernel buffer's timing
  enters). A reply therefore reaches the host at the same simulated time whatever the
  machine's load, and the host's next line reaches the board at the same time too;
* **the clock moves in deterministic steps**: to the next event (a block's or a dwell's
  end, the bootloader's hand-over, a fault's moment), a host's deadline, or the next
  whole :data:`QUANTUM`, whichever is first;
* **a stream has backpressure, not loss**: the sensor's frames are made as the clock
  moves and the clock does not move while its reader is more than the link's buffer
  behind. Waits on what a stream holds first let its reader take everything made so far
  (:meth:`SimClock.wait_until`).

A host's wait is judged on this clock: a timeout of 5 s is 5 s of the board's time. In
real time nothing of this applies: a rig that paces itself by the wall clock
(``realtime=True``, or a client that does not introduce itself, such as another
process's G-code sender) is on :data:`rig.WALL` for its host.
"""

from __future__ import annotations

import contextlib
import errno
import math
import os
import signal
import threading
import time
import weakref
from dataclasses import dataclass

from .._clock import register, unregister
from .._errors import ConnectionLost, RigTimeout

__all__ = ["QUANTUM", "SimClock"]

QUANTUM = 0.5  #: the longest step of simulated time, s (the sensor's frames in batches)
STALL_S = 60.0  #: real seconds a host waits on a simulation that does not move: it is stuck


@contextlib.contextmanager
def _whole():
    """A port's read or write that Ctrl-C cannot cut in two.

    A SIGINT handled inside pyserial's loop would lose the bytes it had read (or leave a
    write half done) while the clock counts them as the host's: the counts it keeps with
    the rig would never meet again, and the host's next wait would stall. So in the main
    thread (where Python runs signal handlers) a SIGINT during the call is held and given
    to the host's own handler as soon as the call has returned and been counted.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    handler = signal.getsignal(signal.SIGINT)
    if not callable(handler):  # ignored, or the system's (which ends the process)
        yield
        return
    held = []
    signal.signal(signal.SIGINT, lambda *sig: held.append(sig))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, handler)
        if held:
            handler(*held[0])


class _Port:
    """One port's byte counts, both ways, since its host attached."""

    def __init__(self, path: str, on_attach) -> None:
        self.path = path
        self.on_attach = on_attach  #: the rig drops what is stale (called under the lock)
        self.host = None  #: weak reference to the host's port object
        self.opening = False  #: attached, not yet seen open
        self.stream = False  #: read by a recorder that never waits (see consumed)
        self.gone = False  #: the rig closed it
        self.carry = bytearray()  #: read, counted, not yet handed over (an interrupt)
        self.reset()

    def reset(self) -> None:
        self.host_written = 0  #: bytes the host wrote
        self.host_read = 0  #: bytes the host read (or a stream's reader took)
        self.sim_read = 0  #: bytes the rig took of what the host wrote
        self.sim_made = 0  #: bytes the rig made for the host (some perhaps not yet written)
        self.sim_written = 0  #: bytes the rig wrote into the port

    def attached(self) -> bool:
        """A host's port object is alive and open (or attached and about to open)."""
        port = self.host() if self.host is not None else None
        if port is None:
            return False
        if getattr(port, "is_open", False):
            self.opening = False
            return True
        return self.opening


@dataclass
class _Wait:
    kind: str  #: "read" (the host waits for bytes on ``path``) or "sleep"
    path: str | None
    deadline: float  #: simulated s


class SimClock:
    """The simulated clock of one virtual rig, shared with the host in this process.

    The rig's side (:meth:`add_port`, :meth:`take`, :meth:`made`, :meth:`put`,
    :meth:`limit`, :meth:`advance`) is the rig's loop; the host's side (:meth:`attach`,
    :meth:`read`, :meth:`write`, :meth:`sleep`, :meth:`wait_until`, ...) is what
    :func:`rig.clock_of` hands the driver and the recorder for the rig's ports.

    Parameters
    ----------
    simulated : bool
        False: a rig in real time (``realtime=True``): no host waits through it, and
        :func:`rig.clock_of` does not hand it out.

    Examples
    --------
    A virtual board on simulated time: the driver's one-second dwell lasts one second of
    the board's clock, however little real time that takes.

    >>> import rig
    >>> with rig.VirtualController(start=(0, 0, 1)) as board:
    ...     drv = rig.MotionDriver(rig.open_port(board.port, 115200), rig.SoftLimits())
    ...     _ = drv.connect()
    ...     t0 = drv.clock.now()
    ...     drv.dwell(1.0)
    ...     round(drv.clock.now() - t0, 3), drv.clock.simulated
    ...     drv.close()
    (1.0, True)
    """

    simulated = True

    def __init__(self, simulated: bool = True) -> None:
        self.simulated = bool(simulated)
        #: held for every count and for the rig's reads and writes of its ports, so that an
        #: attach never falls between a byte and its count
        self.lock = self._cv = threading.Condition(threading.RLock())
        self._now = 0.0
        self._ports: dict[str, _Port] = {}
        self._waits: dict[int, _Wait] = {}
        self._ids = 0  #: counts the host's waits begun and ended
        self._interrupting = False  #: a Ctrl-C the host's main thread has not taken yet
        self.alive = True
        self._moved = time.monotonic()  #: real time the rig last did anything
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._poked = False

    # -- the rig's side -------------------------------------------------------------------
    def add_port(self, path: str, on_attach=None) -> None:
        """The rig serves ``path``; ``on_attach()`` drops its stale bytes when a host comes.

        Parameters
        ----------
        path : str
            The port's device path (its pseudo-terminal's).
        on_attach : callable, optional
            Called, under the clock's lock, when a host attaches to ``path``.
        """
        with self._cv:
            self._ports[path] = _Port(path, on_attach)
        if self.simulated:
            register(path, self)

    def paced(self) -> bool:
        """Whether a host that waits through this clock has one of its ports open.

        Returns
        -------
        bool
            Always False on a clock that is not simulated.
        """
        if not self.simulated:
            return False
        with self._cv:
            return any(p.attached() for p in self._ports.values())

    def take(self, path: str, fd: int, n: int = 4096) -> bytes:
        """What the host wrote on ``path``: up to ``n`` bytes read (non-blocking) and counted.

        b'' when nothing waits; OSError when the port is gone.

        Parameters
        ----------
        path : str
            One of the rig's ports (:meth:`add_port`).
        fd : int
            The rig's end of it (the pseudo-terminal's master).
        n : int

        Returns
        -------
        bytes
        """
        with self._cv:
            try:
                data = os.read(fd, n)
            except BlockingIOError:
                return b""
            self._ports[path].sim_read += len(data)
            self._moved = time.monotonic()
            return data

    def made(self, path: str, n: int) -> None:
        """The rig made ``n`` bytes for ``path`` (written now or as the port takes them).

        Parameters
        ----------
        path : str
            One of the rig's ports.
        n : int
        """
        with self._cv:
            self._ports[path].sim_made += n

    def put(self, path: str, fd: int, data) -> int:
        """Write ``data`` into ``path`` as far as it takes it (non-blocking): bytes written.

        Counted at once, so that a host waiting for them reads them. OSError when the port
        is gone.

        Parameters
        ----------
        path : str
            One of the rig's ports.
        fd : int
            The rig's end of it (the pseudo-terminal's master).
        data : bytes

        Returns
        -------
        int
            0 when the port takes none now.
        """
        with self._cv:
            try:
                n = os.write(fd, data)
            except BlockingIOError:
                return 0
            p = self._ports[path]
            p.sim_written += n
            if n:
                self._moved = time.monotonic()
                self._cv.notify_all()
            return n

    def gone(self, path: str) -> None:
        """The rig closed ``path`` (a cable pulled): its host's reads fail.

        Parameters
        ----------
        path : str
            One of the rig's ports.
        """
        with self._cv:
            self._ports[path].gone = True
            self._cv.notify_all()
        unregister(path, self)  # its name may be another device's soon

    def reader(self, path: str) -> str | None:
        """Who reads ``path`` on this clock.

        Parameters
        ----------
        path : str
            One of the rig's ports.

        Returns
        -------
        str or None
            "stream" (a recorder, waited for), "host" (a reader that reads when it waits),
            or None (nobody on this clock).
        """
        with self._cv:
            p = self._ports[path]
            if not (self.simulated and p.attached()):
                return None
            return "stream" if p.stream else "host"

    def backlog(self, path: str) -> int:
        """Bytes made for ``path`` that its host has not read yet.

        Parameters
        ----------
        path : str
            One of the rig's ports.

        Returns
        -------
        int
        """
        with self._cv:
            p = self._ports[path]
            return p.sim_made - p.host_read

    def limit(self) -> float | None:
        """How far the rig may run now (simulated s), or None: not now.

        Not while no host waits, nor while bytes are in flight either way that a waiting
        host has not seen; else up to the earliest deadline a host waits for.

        Returns
        -------
        float or None, s
            The simulated time it may run to (a moment, not a step).
        """
        with self._cv:
            if not self._waits or self._interrupting:
                return None
            for p in self._ports.values():
                if p.attached() and not p.gone and p.sim_read != p.host_written:
                    return None
            for w in self._waits.values():
                if w.kind == "read":
                    p = self._ports[w.path]
                    if p.host_read != p.sim_made or p.gone:  # seen all; or about to fail
                        return None
            end = min(w.deadline for w in self._waits.values())
            # a wait whose deadline has come ends as soon as its host looks: not further
            return end if end > self._now else None

    def advance(self, t: float) -> None:
        """Simulated time is now ``t`` (never back).

        Parameters
        ----------
        t : float, s
            Simulated, since the rig started.
        """
        with self._cv:
            if t > self._now:
                self._now = t
                self._moved = time.monotonic()
            self._cv.notify_all()

    def wake_fd(self) -> int:
        """A descriptor that turns readable when the host's side has changed.

        Returns
        -------
        int
            A pipe's read end, for the rig's ``select`` (cleared by :meth:`woken`).
        """
        return self._wake_r

    def woken(self) -> None:
        """The rig has looked: clear the wake-up."""
        with self._cv:  # emptied, then cleared: a poke meanwhile waits for the lock
            if not self.alive:
                return
            with contextlib.suppress(BlockingIOError, OSError):
                while os.read(self._wake_r, 4096):
                    pass
            self._poked = False

    def close(self) -> None:
        """The rig is gone: every wait ends with ConnectionLost."""
        with self._cv:
            if not self.alive:
                return  # once: a second close could hit a descriptor reused meanwhile
            self.alive = False
            paths = list(self._ports)
            self._cv.notify_all()
            for path in paths:
                unregister(path, self)
            for fd in (self._wake_r, self._wake_w):
                with contextlib.suppress(OSError):
                    os.close(fd)

    # -- the host's side ------------------------------------------------------------------
    def now(self) -> float:
        """Simulated seconds since the rig started.

        Returns
        -------
        float, s
        """
        return self._now

    def _port(self, port) -> _Port:
        path = port if isinstance(port, str) else getattr(port, "port", None)
        p = self._ports.get(str(path))
        if p is None:
            raise ConnectionLost(f"{path!r} is not a port of this virtual rig")
        return p

    def _poke(self) -> None:  # under the lock
        if not self._poked and self.alive:
            self._poked = True
            with contextlib.suppress(BlockingIOError, OSError):
                os.write(self._wake_w, b"!")

    def attach(self, port) -> None:
        """The host's ``port`` (a pyserial port, before it is opened) waits on this clock.

        What the rig had made for the port before is dropped (as a board's reset drops
        it), and the counts start again.

        Parameters
        ----------
        port : serial.Serial
            Its ``port`` (path) one of the rig's; held by a weak reference.
        """
        with self._cv:
            p = self._port(port)
            if p.host is not None and p.host() is port:
                return  # attached already (before it was opened)
            if p.on_attach is not None:
                p.on_attach()
            p.reset()
            if not any(q.attached() for q in self._ports.values()):
                self._interrupting = False  # a Ctrl-C no host took went to nobody: not to this one
            p.host = weakref.ref(port)
            p.opening = not getattr(port, "is_open", False)
            self._poke()

    def knows(self, port) -> bool:
        """Whether ``port`` (a host's port object) is attached to this clock.

        Parameters
        ----------
        port : serial.Serial

        Returns
        -------
        bool
        """
        with self._cv:
            p = self._ports.get(str(getattr(port, "port", None)))
            return p is not None and p.host is not None and p.host() is port

    def stream(self, port, on: bool = True) -> None:
        """``port`` is read by a recorder that reports what it took (:meth:`consumed`).

        The rig waits for it to keep up.

        Parameters
        ----------
        port : serial.Serial
            The host's, attached (:meth:`attach`).
        on : bool
            False: it reads no more (stopped, or failed), and is waited for no more.
        """
        with self._cv:
            self._port(port).stream = bool(on)
            self._poke()

    def write(self, port, data: bytes) -> None:
        """Bytes to the rig (counted first: the rig will not run ahead of them).

        Counted and written as one (:func:`_whole`): the rig waits for as many bytes as
        were counted, so a Ctrl-C may come before the count or after the write, not
        between.

        Parameters
        ----------
        port : serial.Serial
            The host's, attached (:meth:`attach`).
        data : bytes
        """
        with _whole():
            with self._cv:
                p = self._port(port)
                if p.gone:
                    raise _gone()
                p.host_written += len(data)
                self._poke()
            try:
                port.write(data)
            except OSError as err:
                raise _gone() if p.gone else err from None

    def failed(self, port, err: Exception) -> Exception:
        """The error a read or write of ``port`` met: the rig's word for a closed port.

        (pyserial meets a port the rig closed as one error or another, by timing.)

        Parameters
        ----------
        port : serial.Serial
            The host's, attached (:meth:`attach`).
        err : Exception
            What the read or write raised.

        Returns
        -------
        Exception
            An OSError (EIO) saying the rig closed the port, if it did; else ``err``.
        """
        with self._cv:
            return _gone() if self._port(port).gone else err

    def consumed(self, port, n: int) -> None:
        """A stream's reader took (and recorded) ``n`` more bytes of ``port``.

        Parameters
        ----------
        port : serial.Serial
            The host's, attached (:meth:`attach`).
        n : int
        """
        with self._cv:
            self._port(port).host_read += n
            self._poke()
            self._cv.notify_all()  # a drain may be waiting for it

    def _wait(self, kind: str, path, deadline: float) -> int:  # under the lock
        self._ids += 1
        self._waits[self._ids] = _Wait(kind, path, deadline)
        self._poke()
        return self._ids

    def _unwait(self, wid: int) -> None:  # under the lock
        del self._waits[wid]
        self._ids += 1  # (a change of the host's waits: see pause)

    def interrupt(self) -> None:
        """The operator's Ctrl-C now: the rig stops here until the host has taken it.

        The host's main thread takes it as KeyboardInterrupt from its wait through this
        clock (the one it is in, or its next): on simulated time the host's code between
        its waits takes no time, so a Ctrl-C at a moment of the clock lands in a wait. Raised
        there, in the host's own call, it comes at the same place on any machine (a signal
        sent from the rig's thread lands wherever the host's thread is when it is run, and
        Python drops one that lands in a finalizer).
        """
        with self._cv:
            self._interrupting = True
            self._cv.notify_all()

    def interrupt_pending(self) -> bool:
        """Whether an :meth:`interrupt` waits for the host to take it.

        Returns
        -------
        bool
        """
        with self._cv:
            return self._interrupting

    def withdraw_interrupt(self) -> bool:
        """Take back a pending interrupt (to send it otherwise); True if one was pending.

        Returns
        -------
        bool
        """
        with self._cv:
            was, self._interrupting = self._interrupting, False
            self._cv.notify_all()
            return was

    def _take_interrupt(self) -> None:  # under the lock
        if self._interrupting and threading.current_thread() is threading.main_thread():
            self._interrupting = False  # (the rig runs on: the host's way out has its waits)
            self._cv.notify_all()
            raise KeyboardInterrupt

    def _check(self, started: float) -> None:  # under the lock
        self._take_interrupt()
        if not self.alive:
            raise ConnectionLost("the virtual rig stopped")
        if time.monotonic() - max(self._moved, started) > STALL_S:
            # (the rig gets a turn first: after both were stopped for long, it runs on)
            self._cv.wait(1.0)
            if time.monotonic() - max(self._moved, started) > STALL_S + 1.0:
                raise RigTimeout(f"the virtual rig's simulation did not move for {STALL_S:g} s")

    def read(self, port, deadline: float) -> bytes:
        """Everything the rig has made for ``port`` that the host has not read.

        Waiting (the rig's clock moving) until there is some or the clock passes
        ``deadline`` (then b''). All of it at once, so the host sees the rig's output in
        the same pieces whatever the load.

        Parameters
        ----------
        port : serial.Serial
            The host's, attached (:meth:`attach`).
        deadline : float, s
            A moment of this clock (as :meth:`now` gives it), not a duration.

        Returns
        -------
        bytes
        """
        started = time.monotonic()
        with self._cv:
            self._take_interrupt()
            p = self._port(port)
            wid = None
            try:
                while p.sim_made - p.host_read <= 0 and not p.carry:
                    if p.gone:
                        raise _gone()
                    self._check(started)
                    if self._now >= deadline:
                        return b""
                    if wid is None:
                        wid = self._wait("read", p.path, deadline)
                    self._cv.wait(0.5)
            finally:
                if wid is not None:
                    self._unwait(wid)
        return self.waiting(port)

    def waiting(self, port) -> bytes:
        """What the rig has made for ``port`` that the host has not read.

        No waiting for the rig to make more; what it has made is on its way (written at
        once, or as the port takes it). Bytes read before an interrupt (Ctrl-C while they
        came) are kept, counted, and given with the next call.

        Parameters
        ----------
        port : serial.Serial
            The host's, attached (:meth:`attach`).

        Returns
        -------
        bytes
            b'' when there is none.
        """
        with self._cv:
            p = self._port(port)
            data, p.carry = p.carry, bytearray()
            unread = p.sim_made - p.host_read
        started = time.monotonic()
        got = 0
        try:
            while got < unread:  # in the port's buffer already, or about to be
                chunk = b""
                try:
                    with _whole():  # (what pyserial read is counted before a Ctrl-C)
                        chunk = port.read(unread - got)
                        data += chunk
                        got += len(chunk)
                except OSError as err:  # (the same error, whichever call meets it first)
                    raise _gone() if p.gone else err from None
                if chunk:
                    continue
                if p.gone and p.sim_written - p.host_read - got <= 0:
                    break  # the rig closed the port with it unwritten: what came is all
                if time.monotonic() - started > STALL_S:
                    raise ConnectionLost(f"the virtual rig's port {p.path!r} stopped delivering")
        except BaseException:
            with self._cv:
                p.host_read += got
                p.carry = data  # (for the next read)
            raise
        with self._cv:
            p.host_read += got
            self._poke()
        return bytes(data)

    def discard(self, port) -> None:
        """Drop what the rig has written to ``port`` (read and counted, not waited for).

        Parameters
        ----------
        port : serial.Serial
            The host's, attached (:meth:`attach`).
        """
        self.waiting(port)

    def sleep(self, seconds: float) -> None:
        """Wait ``seconds`` of the rig's time (the rig runs meanwhile).

        Parameters
        ----------
        seconds : float, s
            Simulated (none if negative).
        """
        started = time.monotonic()
        with self._cv:
            self._take_interrupt()
            deadline = self._now + max(0.0, seconds)
            wid = self._wait("sleep", None, deadline)
            try:
                while self._now < deadline:
                    self._check(started)
                    self._cv.wait(0.5)
            finally:
                self._unwait(wid)

    def drain(self, done=None) -> None:
        """Wait until every stream's reader has taken all the rig made (or ``done()``).

        The clock does not move meanwhile: what a stream holds after it is what the rig
        made up to now, on any machine.

        Parameters
        ----------
        done : callable, optional
            Asked while it waits; True ends the wait at once.
        """
        done = done or (lambda: False)
        started = time.monotonic()
        with self._cv:
            self._take_interrupt()
            # (a stream whose port the rig closed: until its reader has seen it end)
            while any(p.stream and p.attached() and (p.host_read < p.sim_made or p.gone)
                      for p in self._ports.values()):  # fmt: skip
                self._check(started)
                self._cv.release()
                try:
                    if done():
                        return
                finally:
                    self._cv.acquire()
                self._cv.wait(0.005)

    def wait_until(self, done, timeout: float, poll=0.01) -> bool:
        """Run the rig ``poll`` s at a time until ``done()`` (True) or ``timeout`` s pass.

        Parameters
        ----------
        done : callable
            Asked each time the streams' readers have taken all the rig made (and so at
            the same simulated moments on any machine).
        timeout : float, s
            Simulated.
        poll : float, s, or callable
            The step; or a function giving the next step (s): how long the wait is likely
            to last still.

        Returns
        -------
        bool
            True once ``done()``; False when ``timeout`` passed first.
        """
        deadline = self._now + timeout
        while True:
            self.drain(done)
            if done():
                return True
            left = deadline - self._now
            if left <= 0:
                return False
            self.sleep(min(max(1e-3, poll() if callable(poll) else poll), left))


def _gone() -> OSError:
    """What a host's read or write meets once the rig has closed the port (a pulled cable)."""
    return OSError(errno.EIO, "the virtual rig closed the port")


def next_stop(now: float, *events: float) -> float:
    """The rig's next stop after ``now``: the first of ``events`` or the next quantum."""
    grid = (math.floor(now / QUANTUM + 1e-9) + 1) * QUANTUM
    return min([grid, *[e for e in events if e > now]])
