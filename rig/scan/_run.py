"""Running a scan: the plan's moves on the rig, the sensor recorded, all on disk as it runs.

:func:`run_scan` composes the pieces: the whole plan is checked against the soft
limits before any port is opened (:mod:`rig.scan._preflight`); the bench's ports and zero
come from its setup (:mod:`rig.motion._setup`); a thread records the sensor stream
(:mod:`rig.scan._recorder`) while the motion driver walks the plan touch by touch (or
line by line); events and samples go to the scan directory as they happen
(:mod:`rig.scan._record`). A lost or garbled reply is recovered (resynchronise, redo the
touch: every move is absolute, so redoing is safe); an alarm, a lost connection or a
silent sensor stop the scan cleanly, the finger lifted where the controller still
listens. ``resume=True`` continues after the last complete touch or line.
"""

from __future__ import annotations

import functools
import json
import os
import time
from pathlib import Path

import numpy as np

from .._clock import clock_of
from .._errors import (
    AlarmError,
    ConnectionLost,
    PlanError,
    RigError,
    RigTimeout,
    SampleLoss,
)
from .._files import atomic_write
from ..motion._driver import MotionDriver
from ..motion._setup import RigSetup, establish_position, open_port
from ..sensor._stream import PROTOCOL
from ._plans import plan_dict
from ._preflight import _check_room, _targets, preflight
from ._record import (
    FORMAT,
    RecordError,
    ScanLock,
    ScanRecord,
    ScanWriter,
)
from ._recorder import SensorRecorder

__all__ = ["ScanStopped", "discard_scan", "run_scan"]


class ScanStopped(RigError):
    """The scan stopped before its end; the recording so far is intact (resume it).

    Parameters
    ----------
    message : str
        What happened, where, and what to do.
    reason : str
        What stopped it.
    recorded, total : int
        ``recorded`` of ``total`` touches (or lines) are in the recording.
    """

    def __init__(self, message: str, reason: str = "", recorded: int = 0, total: int = 0):
        super().__init__(message)
        self.reason, self.recorded, self.total = reason, recorded, total

    def __reduce__(self):
        """Pickled whole (a scan in another process)."""
        return (type(self), (str(self), self.reason, self.recorded, self.total))


class _Run:
    """One session of a scan: the driver, the recorder and the plan's remaining steps."""

    def __init__(self, plan, setup: RigSetup, writer: ScanWriter, drv, rec, log) -> None:
        self.plan, self.setup, self.log = plan, setup, log
        self.w, self.drv, self.rec = writer, drv, rec
        self.clock = drv.clock  #: the events' and the waits' clock (the board's, if virtual)
        self.moved = False  #: whether anything has been sent to move the axes

    def move(self, x=None, y=None, z=None, feed=None) -> None:
        t0 = self.clock.now()
        self.drv.move_to(x, y, z, feed=feed or self.setup.feed)
        x, y, z = self.drv.position
        self.w.event("move", x=x, y=y, z=z, sent=t0)

    def idle(self) -> None:
        """Wait for the moves to finish.

        As long as they take (and half again), plus the setup's timeout, so that a lost
        answer is noticed without waiting forever.
        """
        self.stream_ok()
        self.drv.wait_idle(poll=self.setup.poll)

    def dwell(self, seconds: float) -> None:
        """Pause once the queued moves are done.

        Timed by the board: no wait for idle first (whose polling, on a busy host, would
        lengthen the pause at the bottom).
        """
        self.stream_ok()
        self.drv.dwell(seconds)

    def stream_ok(self) -> None:
        """ConnectionLost if the sensor's stream has stopped (its reader failed).

        Judged on all the stream holds so far (on a virtual rig's simulated time, once its
        reader has taken all the rig made: the same moment on any machine).
        """
        rec = self.rec
        self.clock.drain(lambda: rec.error is not None)
        if rec.error is not None:
            raise ConnectionLost(f"the sensor stream stopped: {rec.error}")

    def go_clear(self, x: float, y: float) -> None:
        """Lift to the clearance height where the finger is, then travel there.

        A move to where the finger already is (a touch ends at the clearance height; the
        first touch may be where the session began) is not sent: each costs a round trip.
        """
        z = self.plan.z_clear
        pos = self.drv.position
        if pos is None or pos[2] != z:
            self.move(z=z)
        if self.drv.position != (x, y, z):
            self.move(x, y, z)
        self.idle()

    def wait_samples(
        self, seconds: float, what: str, patience: float = 10.0, since: int | None = None
    ) -> None:
        """Wait until the sensor has recorded ``seconds`` of samples.

        On its clock, so the virtual rig's speed-up holds; since sample count ``since``
        (default: now); ``what`` they are for names them in the timeout's message.
        """
        rate = self.rec.parser.rate_hz or 500
        n = max(2, round(seconds * rate))
        start = self.recorded() if since is None else since
        rec = self.rec
        if not self.clock.wait_until(
            lambda: rec.count >= start + n or rec.error is not None,
            max(patience, 4 * seconds),
            poll=lambda: max(0.01, (start + n - rec.count) / rate),  # (what is still to come)
        ):
            got = self.rec.count - start
            raise RigTimeout(f"the sensor sent {got} of {n} {what} samples in time")
        if rec.error is not None:
            raise ConnectionLost(f"the sensor stream stopped: {rec.error}")

    def recorded(self) -> int:
        """The samples recorded so far (on a virtual rig's simulated time: all it made)."""
        self.clock.drain(lambda: self.rec.error is not None)
        return self.rec.count

    def catch_up(self, after: float, patience: float = 10.0) -> None:
        """Wait until the recording holds all the sensor sent by host time ``after``.

        By a moment past it: the recorder has read all that was sent by then, and the
        recording's samples reach that moment on the clock
        its processing will fit (:meth:`ScanWriter.last_sample_time`, the same fit as
        :meth:`ScanRecord.last_sample_time`): then the last touch's samples are all in,
        however far the stream lagged (a reader starved on a busy host, frames still in the
        link's buffers), and the processing counts it complete.
        """
        want = after + 0.05
        rec = self.rec

        def reached(t: float | None) -> bool:
            return t is not None and t >= want

        def done() -> bool:
            if rec.error is not None:
                return True
            if self.clock.simulated:  # the samples' time is the clock's: all made are in
                return reached(self.w.last_sample_time())
            return reached(rec.caught_up) and reached(self.w.last_sample_time())

        # each look fits the recording's clock again
        if not self.clock.wait_until(done, patience, poll=0.05):
            raise RigTimeout(
                f"the sensor's stream did not catch up after the last {self.plan.kind.item}"
            )
        if rec.error is not None:
            raise ConnectionLost(f"the sensor stream stopped: {rec.error}")

    def baseline(self) -> None:
        self.w.event("baseline_start")
        self.wait_samples(self.setup.baseline_s, "baseline")
        self.w.event("baseline_done")

    def check_loss(self, final: bool = False) -> None:
        """Stop when the sensor has lost more than ``setup.max_lost`` of its frames.

        Judged once five seconds of frames are in (or at the end), on all the stream
        holds so far.
        """
        self.clock.drain(lambda: self.rec.error is not None)
        st = self.rec.parser.stats
        lost = st["dropped"] + st["corrupted"]
        seen = st["frames"] + st["dropped"]
        if seen < 5 * (self.rec.parser.rate_hz or 500) and not final:
            return
        if seen and lost > self.setup.max_lost * seen:
            raise SampleLoss(
                f"the sensor lost {lost} of {seen} frames ({100 * lost / seen:.2g} %), more "
                f"than rig.max_lost={100 * self.setup.max_lost:g} %: a busy host, a loose "
                "cable, or a virtual rig's speed-up beyond what its stream carries"
            )

    def step(self, what, item) -> None:
        """One touch or line; a lost or garbled reply is retried from its start."""
        for attempt in range(self.setup.retries + 1):
            try:
                what(item)
                return
            except RigTimeout as err:
                if attempt == self.setup.retries:
                    raise
                self.w.event("retry", i=item.index, reason=str(err))
                self.log(f"retrying {item.index} after: {err}")
                try:
                    self.drv.resync(poll=self.setup.poll, timeout=self.setup.timeout + 60.0)
                except RigTimeout:
                    continue


class KindStep:
    """What a scan kind's step may do (:meth:`rig.ScanKind.run`): no more than this.

    Moves go through the driver's soft limits and must stay inside the box of the
    plan's points (what the preflight checked before anything moved); a step cannot
    send G-code of its own.

    Parameters
    ----------
    run : _Run
        The session's runner.
    box : ndarray of shape (2, 3), mm
        The lowest and highest x, y, z the preflight checked.
    """

    def __init__(self, run: _Run, box: np.ndarray) -> None:
        self._run, self._box = run, box
        self.plan = run.plan  #: the plan being run

    def event(self, name: str, sync: bool = False, **fields) -> None:
        """Record an event of the scan (``<item>_start``, ``<item>_done``, ...).

        Parameters
        ----------
        name : str
            The event's name.
        sync : bool
            Flush it to disk at once (an item's last event: what a resume reads).
        **fields
            Its values (``i``: the item's index).
        """
        self._run.w.event(name, sync=sync, **fields)

    def move(self, x=None, y=None, z=None, feed=None) -> None:
        """Move to (x, y, z), mm (an axis left out stays), at ``feed`` mm/min.

        Parameters
        ----------
        x, y, z : float, optional, mm
            The target; refused outside the plan's points' box (a PlanError).
        feed : float, optional, mm/min
            Default: the set-up's.
        """
        self._check(x, y, z)
        self._run.move(x, y, z, feed)

    def _check(self, x, y, z) -> None:
        pos = self._run.drv.position or (None, None, None)
        target = np.array(
            [np.nan if v is None and p is None else p if v is None else v
             for v, p in zip((x, y, z), pos, strict=True)], float
        )  # fmt: skip
        lo, hi = self._box
        out = (target < lo - 1e-9) | (target > hi + 1e-9)  # (an unknown axis: not checked)
        if out.any():
            k = int(np.flatnonzero(out)[0])
            raise PlanError(
                f"the scan kind {self.plan.kind.name!r} moves to {'xyz'[k]}={target[k]:g} mm, "
                f"outside its plan's points ({lo[k]:g}..{hi[k]:g} mm, as the preflight "
                "checked them): its points() do not say where it goes"
            )

    def idle(self) -> None:
        """Wait for the moves sent to finish."""
        self._run.idle()

    def dwell(self, seconds: float) -> None:
        """Pause ``seconds`` (s) once the queued moves are done, timed by the board.

        Parameters
        ----------
        seconds : float, s
            The pause.
        """
        self._run.dwell(seconds)

    def go_clear(self, x: float, y: float) -> None:
        """Lift to the clearance height, then travel to (x, y), mm.

        Parameters
        ----------
        x, y : float, mm
            Where to travel.
        """
        self._check(x, y, self.plan.z_clear)  # (the lift's z is the travel's)
        self._run.go_clear(x, y)

    def wait_samples(self, seconds: float, what: str, since: int | None = None) -> None:
        """Let the sensor record ``seconds`` (s) of samples (since sample ``since``).

        Parameters
        ----------
        seconds : float, s
            How long.
        what : str
            What is waited for, for a timeout's message.
        since : int, optional
            Counted from this sample (:meth:`recorded`); default: now.
        """
        self._run.wait_samples(seconds, what, since=since)

    def recorded(self) -> int:
        """The samples recorded so far.

        Returns
        -------
        int
            Their count.
        """
        return self._run.recorded()


def run_scan(
    plan,
    out,
    motion_port: str,
    sensor_port: str,
    setup: RigSetup | None = None,
    resume: bool = False,
    about: dict | None = None,
    strips: int = 3,
    log=lambda msg: None,
    rezero: bool = False,
    progress=None,
) -> dict:
    """Run (or resume) ``plan`` on the rig, recording into the directory ``out``.

    The plan is checked against ``setup.limits`` before any port is opened; raises
    :class:`ScanStopped` (the recording intact, resumable) when the scan cannot go on.

    The position is established before any move (``setup.zero``): by homing where the
    board has it, else at the mark: a new scan starts with the finger at
    ``setup.mark``; a resume (the board reset by the port's opening, its position
    lost) moves only once ``rezero`` says the finger was put back at the mark.

    Parameters
    ----------
    plan : DiscretePlan or ContinuousPlan
    out : str or path-like
        The scan directory (made if need be): a new scan needs one that holds none.
    motion_port, sensor_port : str
        The controller's and the sensor's ports: pyserial URLs or device paths.
    setup : RigSetup, optional
        The bench; default ``RigSetup()``.
    resume : bool
        Go on with the scan in ``out`` (the same plan and strips): only the touches or
        lines it lacks.
    about : dict, optional
        Entries added to ``scan.json`` (the design, the plate).
    strips : int
        What the sensor must report in its header.
    log : callable
        Gets what else happens (retries) as text.
    rezero : bool
        On a resume, the owner's word that the finger was put back at the mark.
    progress : callable, optional
        ``progress(done, total)``: called once the baseline is taken (the touches or lines
        recorded before this session) and after each one.

    Returns
    -------
    dict
        A summary: ``out``, ``kind``, ``total`` (the plan's touches or lines),
        ``done_now`` (recorded in this session), ``sessions`` (this session's number),
        ``samples`` (the sensor's, this session), ``sensor`` (the parser's counts of
        frames, corrupted, dropped and out of order) and ``seconds`` (the session's, wall
        clock).

    Examples
    --------
    A three-touch scan on the virtual rig, whose sensor feels 1 % strain once pressed:

    >>> import numpy as np, pathlib, tempfile, rig
    >>> def field(x, y, depth):
    ...     return 0.01 * (np.asarray(depth)[:, None] > 0) * np.ones((1, 3))
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "scan"
    >>> with rig.VirtualController(speedup=50, sensor=rig.VirtualSensor(field),
    ...                            start=(0, 0, 1)) as board:
    ...     summary = rig.run_scan(rig.DiscretePlan(nx=3, ny=1, period=0.0), out, board.port,
    ...                            board.sensor.port)
    >>> summary["done_now"], summary["total"], summary["sessions"], summary["sensor"]["dropped"]
    (3, 3, 1, 0)
    >>> sorted(p.name for p in out.iterdir())
    ['events.jsonl', 'samples.bin', 'scan.json']
    """
    setup = setup or RigSetup()
    out = Path(out)
    preflight(plan, setup)  # nothing opened, nothing moved
    if out.exists() and not out.is_dir():
        raise RecordError(f"--out {str(out)!r} is a file, not a directory")
    if resume and not (out / "scan.json").exists():
        raise RecordError(f"--resume: {str(out)!r} holds no scan to resume")
    if not resume:
        _check_fresh(out)
    lock = ScanLock(out).acquire()  # the one writer, until the session ends
    # the scan's end fits the recording's clock (a convex hull): imported now, not while
    # the stream runs (an import holds the interpreter up, and the reader falls behind)
    import scipy.spatial  # noqa: F401

    fresh = False  # (only a fresh scan's own files are removed if it stops before its header)
    try:
        if not resume:
            _check_fresh(out)  # again, locked: a writer that held the lock first wrote them?
            fresh = True
        return _session(
            plan,
            out,
            motion_port,
            sensor_port,
            setup,
            resume,
            about,
            strips,
            log,
            rezero,
            progress or (lambda done, total: None),
        )
    finally:
        if fresh:
            _discard_unstarted(out)
        lock.release()


def _session(
    plan, out, motion_port, sensor_port, setup, resume, about, strips, log, rezero, progress
):
    """One session of :func:`run_scan`, the directory locked."""
    head = {"format": FORMAT, "plan": plan_dict(plan), "setup": setup.as_dict(), **(about or {})}
    hfile = out / "scan.json"
    if resume:
        if not hfile.exists():
            raise RecordError(f"--resume: {str(out)!r} holds no scan to resume")
        old = ScanRecord(out)
        if old.header["plan"] != head["plan"]:
            raise RecordError(f"--resume: {str(out)!r} holds a scan of a different plan")
        if old.strips != strips:
            raise RecordError(f"--resume: {str(out)!r} was recorded with {old.strips} strips")
        done = old.completed()
        session = max((e["s"] for e in old.events), default=0) + 1
        if session > MAX_SESSION:  # (a sample's session is 16 bits)
            raise RecordError(
                f"--resume: {str(out)!r} holds sessions up to {session - 1}, the most a "
                "recording numbers: start a new scan"
            )
    else:
        done, session = set(), 1
    items = plan.items()
    todo = [it for it in items if it.index not in done]
    total = len(items)
    motion = open_port(motion_port, setup.motion_baud)
    try:
        sensor = open_port(sensor_port, setup.sensor_baud)
    except RigError:
        motion.close()
        raise
    # No reset_input_buffer here: the open reboots the board, whose header may already
    # be waiting (a flush after it would lose it); what is stale before it the recorder
    # drops (frames count only after the newest header)
    clock = clock_of(motion)
    writer = ScanWriter(out, strips, clock=clock)
    writer.session = session
    rec = SensorRecorder(sensor, writer, strips)
    rec.start()
    drv = MotionDriver(motion, setup.limits, dialect=setup.dialect, timeout=setup.timeout)
    run = _Run(plan, setup, writer, drv, rec, log)
    current = None
    stopped: Exception | None = None
    started = time.monotonic()
    try:
        clock.wait_until(
            lambda: rec.header.is_set() or rec.error is not None, max(5.0, setup.timeout)
        )
        if not rec.header.is_set():
            why = f" (reading it failed: {rec.error})" if rec.error is not None else ""
            raise ConnectionLost(
                f"no header from the sensor on {sensor_port!r}{why}: is it running?"
            )
        if rec.clock is not clock:
            raise PlanError(
                f"the motion port {motion_port!r} and the sensor port {sensor_port!r} run on "
                "different clocks (one of them a virtual rig's): a virtual rig's two ports "
                "go together"
            )
        if rec.parser.version != PROTOCOL:
            raise PlanError(
                f"the sensor speaks protocol version {rec.parser.version}; this rig reads "
                f"version {PROTOCOL} (#fingersensor {PROTOCOL} ...): update one or the other"
            )
        if rec.parser.strips != strips:
            raise PlanError(
                f"the sensor reports {rec.parser.strips} strips; the design has {strips}"
            )
        if not 0 < rec.parser.rate_hz <= 100_000:
            raise PlanError(
                f"the sensor reports rate_hz={rec.parser.rate_hz} Hz; a rate must lie in "
                "1..100000 Hz (is the sketch's header right?)"
            )
        need = preflight(plan, setup, rate_hz=rec.parser.rate_hz, strips=strips)
        _check_room(out, need["recording_bytes"] * len(todo) // max(total, 1))
        if not resume:
            head["sensor"] = {"strips": strips, "rate_hz": rec.parser.rate_hz}
            atomic_write(hfile, json.dumps(head, indent=2).encode("utf-8"))
        epoch = rec.parser.epoch_us
        if epoch is not None and not clock.simulated:
            raise PlanError(
                "the sensor's header says it runs on a simulated clock (epoch_us=), but its "
                "host waits on the wall clock: scan the virtual rig through its own ports"
            )
        writer.event(
            "session",
            wall=time.time(),
            motion_port=motion_port,
            sensor_port=sensor_port,
            todo=len(todo),
            **({"timescale": ts} if (ts := rec.parser.timescale) is not None else {}),
            **({"sensor_epoch": epoch * 1e-6} if epoch is not None else {}),
        )
        writer.timescale = rec.parser.timescale
        writer.epoch = None if epoch is None else epoch * 1e-6
        drv.connect()
        establish_position(drv, setup, resume, rezero, check_mark=True)
        preflight(plan, setup, drv.machine)  # the board's own rates and accelerations
        pts = _targets(plan, setup)
        drv.check_travel(pts)
        run.moved = True  # (from here on the axes may move)
        if todo:
            run.go_clear(*todo[0].start)
        run.baseline()
        progress(len(done), total)
        step = KindStep(run, np.array([pts.min(axis=0), pts.max(axis=0)]))
        what = functools.partial(plan.kind.run, step)  # the kind's step: a touch, a line
        for k, it in enumerate(todo):
            current = it.index
            run.step(what, it)
            progress(len(done) + k + 1, total)
            run.check_loss()
        current = None
        run.wait_samples(0.2, "closing")  # the last touch's samples are in flight still
        run.catch_up(clock.now())
        run.check_loss(final=True)
        writer.event("finished", sync=True, parser=rec.parser.stats)
    except (RigError, OSError) as err:
        stopped = err
    except BaseException as err:  # Ctrl-C, SIGTERM: the axes stopped, the files closed
        how = _stop(run)  # first: nothing may keep the axes from stopping
        if hfile.exists():
            try:
                writer.event("stopped", sync=True, reason=repr(err), at=current)
            except OSError:
                pass  # (a full disk: the stop comes first, the interrupt goes on)
        _close(rec, writer, motion, sensor)
        if not run.moved and not resume:
            _discard(out)
        if how:
            err.args = (f"{err or 'stopped (Ctrl-C)'}; {how}", *err.args[1:])
        raise
    if stopped is not None:
        how = _stop(run)
        _lift(run, stopped)
        if hfile.exists():
            writer.event("stopped", sync=True, reason=str(stopped), at=current)
            try:  # the last touch's samples are in flight still
                run.wait_samples(0.2, "closing", patience=2.0)
            except RigError:
                pass
    else:
        how = None
    _close(rec, writer, motion, sensor)
    axes = f"; {how}" if how else ""
    if stopped is not None and not run.moved and not resume:
        _discard(out)  # nothing moved, nothing recorded: the same command runs afresh
        raise ScanStopped(
            f"the scan did not start ({stopped}){axes}; nothing was recorded: fix that, then "
            "run the same command again",
            str(stopped),
            0,
            total,
        ) from stopped
    if stopped is not None and not hfile.exists():
        raise ScanStopped(
            f"the scan did not start ({stopped}); nothing was recorded", str(stopped), 0, total
        ) from stopped
    if stopped is not None:
        n_done = len(ScanRecord(out).completed()) if hfile.exists() else 0
        where = f" at {plan.kind.item} {current}" if current is not None else ""
        raise ScanStopped(
            f"scan stopped{where} ({stopped}){axes}; {n_done} of {total} recorded in "
            f"{str(out)!r}: fix the cause, then run again with --resume",
            str(stopped),
            n_done,
            total,
        ) from stopped
    return {
        "out": str(out),
        "kind": plan.kind.value,
        "total": total,
        "done_now": len(todo),
        "sessions": session,
        "samples": rec.count,
        "sensor": dict(rec.parser.stats),
        "seconds": time.monotonic() - started,
    }


def discard_scan(out) -> None:
    """Delete the scan recorded in ``out``: its header, events and samples.

    It holds the scan's lock while it does, so that a rerun scans afresh (the
    demo); other files are kept. A scan another process is writing is a RecordError naming
    it.

    Parameters
    ----------
    out : str or path-like
        The scan directory (nothing to do if it holds no ``scan.json``).

    Examples
    --------
    >>> import numpy as np, pathlib, tempfile, rig
    >>> field = lambda x, y, depth: np.zeros((len(x), 3))
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "scan"
    >>> with rig.VirtualController(speedup=50, sensor=rig.VirtualSensor(field),
    ...                            start=(0, 0, 1)) as board:
    ...     _ = rig.run_scan(rig.DiscretePlan(nx=2, ny=1, period=0.0), out, board.port,
    ...                      board.sensor.port)
    >>> _ = (out / "notes.txt").write_text("mine")
    >>> rig.discard_scan(out)
    >>> sorted(p.name for p in out.iterdir())  # the scan is gone, the rest is kept
    ['notes.txt']
    """
    out = Path(out)
    if not (out / "scan.json").exists():
        return
    lock = ScanLock(out).acquire()
    try:
        for name in ("scan.json", "events.jsonl", "samples.bin"):
            (out / name).unlink(missing_ok=True)
    finally:
        lock.release()


#: the highest session a recording numbers (its samples carry it in 16 bits)
MAX_SESSION = 65535

#: the files a scan records into its directory (besides its lock)
RECORD_FILES = ("scan.json", "events.jsonl", "samples.bin")


def _check_fresh(out: Path) -> None:
    """Refuse a fresh scan into ``out`` where a scan's files are already there.

    With its header, a scan to resume; without it, files a fresh scan would append to
    (its recording then unreadable) and remove if it stopped before its header.
    """
    if (out / "scan.json").exists():
        raise RecordError(f"{str(out)!r} already holds a scan: --resume it or choose another --out")
    there = [name for name in RECORD_FILES if os.path.lexists(out / name)]
    if there:
        raise RecordError(
            f"{str(out)!r} holds {' and '.join(there)} but no scan.json: not a scan to "
            "resume, and a new scan would write into them; move them away or choose "
            "another --out"
        )


def _discard_unstarted(out: Path) -> None:
    """A fresh scan that never got to write scan.json.

    Recorded nothing anyone can read (no plan, no sensor header to read its samples by):
    remove the files its writer opened, so that the next run starts afresh.
    """
    if not out.is_dir() or (out / "scan.json").exists():
        return
    for name in ("events.jsonl", "samples.bin"):
        (out / name).unlink(missing_ok=True)


def _stop(run: _Run) -> str | None:
    """The axes stopped where they may be moving (:meth:`MotionDriver.stop`): how."""
    drv = run.drv
    if not drv.may_be_moving:
        return None
    try:
        return drv.stop()
    except (RigError, OSError) as err:
        return f"the axes could not be stopped ({err}): stop the board by hand"


def _lift(run: _Run, err) -> None:
    """Best effort after an error: lift the finger clear, unless the controller cannot move.

    (Not after Ctrl-C or SIGTERM: those stop the axes, and nothing moves after them.)
    """
    if isinstance(err, AlarmError | ConnectionLost) or run.drv.position is None:
        return
    try:
        run.drv.timeout = min(run.drv.timeout, 2.0)
        if run.drv.position[2] < run.plan.z_clear:
            run.drv.move_to(z=run.plan.z_clear, feed=run.setup.feed)
            run.drv.wait_idle()
    except (RigError, OSError):
        pass


def _discard(out: Path) -> None:
    """A fresh scan's files, where it stopped before anything moved (it recorded no touch)."""
    for name in ("scan.json", "events.jsonl", "samples.bin"):
        (out / name).unlink(missing_ok=True)


def _close(rec, writer, motion, sensor) -> None:
    if rec is not None:
        try:  # on a virtual rig's simulated time: what it made is all recorded first
            rec.clock.drain(lambda: rec.error is not None)
        except RigError:
            pass
        rec.stop()
    if writer is not None:
        writer.close()
    for p in (motion, sensor):
        try:
            p.close()
        except OSError:
            pass
