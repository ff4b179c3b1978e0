"""A scan on disk: written as it runs, read back for processing and for ``--resume``.

A scan directory holds

* ``scan.json``: the plan, the rig setup and what the scan is of (written once,
  atomically, before the first move);
* ``events.jsonl``: one JSON object per line, appended and flushed as it happens:
  ``session`` (each run or resume), every ``move`` (target, host times sent and
  acknowledged), ``baseline_start``/``_done``, ``touch_start``/``_done`` (or
  ``line_start``, ``fwd_start``, ..., ``line_done``), ``retry``, ``stopped``,
  ``finished``. Host times are the host's clock (``time.monotonic()``; the board's
  on a virtual rig's simulated time) in seconds, comparable within a session;
* ``samples.bin``: fixed-size little-endian records (:func:`sample_dtype`), appended
  and flushed as frames arrive: session, the board's seq and time (micros(),
  unwrapped), the host time the frame's chunk arrived, one ADC count per strip.

On a virtual rig on simulated time the host's times are that simulation's clock (the
board's), which the sensor's shares: its session event says where the sensor's clock
starts on it (``sensor_epoch``), and its samples are placed exactly, not by a fit.

Nothing is ever rewritten, so a crash, a kill or an unplugged cable loses at most
the bytes in flight; a torn last line or record is ignored when reading and trimmed
when a resume appends. One writer at a time: :class:`ScanLock` (the ``lock`` file).

Samples are segmented by the motion events: the board's clock is mapped to the
host's by a line under the arrival times per session (arrival is never before
sampling) that most samples arrive close to, and a touch is the samples between its
``touch_start`` and ``touch_done``.
"""

from __future__ import annotations

import bisect
import contextlib
import json
import math
import os
import reprlib
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._clock import WALL
from .._errors import PlanError, RecordError
from .._files import unreadable
from ._kinds import SCAN_KINDS, ScanKind
from ._plans import plan_from_dict

__all__ = ["RecordedTouch", "ScanLock", "ScanRecord", "ScanWriter", "read_header", "sample_dtype"]

FORMAT = "fingerdesign-scan 1"
ADC_MAX = 1023  #: the sensor's counts: an Uno's 10-bit ADC (protocol version 1)


def sample_dtype(strips: int) -> np.dtype:
    """The record of one sample in ``samples.bin``.

    Parameters
    ----------
    strips : int
        The sensor's strips.

    Returns
    -------
    numpy.dtype
        ``session``, ``seq`` (the frame's number), ``t_us`` (the sensor's clock), ``host``
        (its arrival, s) and ``adc`` (a count per strip).
    """
    return np.dtype(
        [
            ("session", "<u2"),
            ("seq", "<u4"),
            ("t_us", "<u8"),
            ("host", "<f8"),
            ("adc", "<u2", (strips,)),
        ]
    )


class ScanLock:
    """The one writer of a scan directory.

    An exclusive lock on its ``lock`` file, held from before the directory is read until the
    session ends, and released by the operating system if the process dies. A second writer
    is refused, naming the holder (its pid and when it began).

    Parameters
    ----------
    path : str or path-like
        The scan directory (made when the lock is acquired, if need be).
    what : str
        What holds the directory ("scan", "study"), for the message.

    Examples
    --------
    >>> import pathlib, tempfile, rig
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> lock = rig.ScanLock(out).acquire()
    >>> rig.ScanLock(out).acquire()
    Traceback (most recent call last):
    ...
    rig._errors.RecordError: ... is being written by another scan ...
    >>> lock.release()
    """

    def __init__(self, path, what: str = "scan") -> None:
        self.path = Path(path)
        self.what = what  #: what holds the directory ("scan", "study"), for the message
        self._fh = None

    def acquire(self) -> ScanLock:
        """Take the lock, writing the holder's pid and start into the lock file.

        Returns
        -------
        ScanLock
            This lock, held; a RecordError names the holder if another is.
        """
        import fcntl

        lock = self.path / "lock"
        while True:
            try:
                self.path.mkdir(parents=True, exist_ok=True)
                fh = lock.open("a+", encoding="utf-8")
            except OSError as err:
                raise RecordError(f"cannot write into {str(self.path)!r}: {err.strerror}") from err
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.seek(0)
                holder = fh.read().strip() or "another process"
                fh.close()
                raise RecordError(
                    f"{str(self.path)!r} is being written by another {self.what} ({holder}): "
                    f"wait for it to end, or stop it, before writing or resuming here"
                ) from None
            try:  # the file still the one at the path, not one its holder just removed
                same = os.stat(lock).st_ino == os.fstat(fh.fileno()).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            fh.close()
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()}, since {time.strftime('%Y-%m-%d %H:%M:%S')}\n")
        fh.flush()
        self._fh = fh
        return self

    def release(self) -> None:
        """Remove the lock file, then drop the lock (a crash leaves the file, unlocked)."""
        if self._fh is not None:
            with contextlib.suppress(OSError):
                (self.path / "lock").unlink()
            self._fh.close()  # closing the descriptor drops the lock
            self._fh = None

    def __enter__(self) -> ScanLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _trim_torn_line(path: Path) -> None:
    """A kill mid-write leaves the last line without its newline.

    Cut it, so that what is appended next starts on a line of its own (the torn event never
    happened).
    """
    if not path.exists() or path.stat().st_size == 0:
        return
    with path.open("r+b") as fh:
        size = fh.seek(0, os.SEEK_END)
        fh.seek(size - 1)
        if fh.read(1) == b"\n":
            return
        keep, pos = 0, size
        while pos > 0:  # back to the last newline, in blocks
            step = min(65536, pos)
            pos -= step
            fh.seek(pos)
            block = fh.read(step)
            k = block.rfind(b"\n")
            if k >= 0:
                keep = pos + k + 1
                break
        fh.truncate(keep)


class ScanWriter:
    """Appends events and samples to a scan directory.

    Every write is flushed. A torn last line of ``events.jsonl`` or record of
    ``samples.bin`` (a kill mid-write) is trimmed first. Samples wait in memory until the
    session's ``session`` event is on the disk: no sample is ever there before the event
    that says whose it is.

    Parameters
    ----------
    path : path-like
        The scan directory.
    strips : int
        The sensor's strips (the samples' record).
    clock : object, optional
        The events' clock (``now()``, s); default: the wall clock.
    """

    def __init__(self, path: Path, strips: int, clock=None) -> None:
        self.path = Path(path)
        self.clock = clock if clock is not None else WALL  #: the events' clock
        self.dtype = sample_dtype(strips)
        _trim_torn_line(self.path / "events.jsonl")
        self._events = (self.path / "events.jsonl").open("a", encoding="utf-8")
        samples = self.path / "samples.bin"
        # A torn record at the end (a kill mid-write) would misalign what follows.
        if samples.exists() and samples.stat().st_size % self.dtype.itemsize:
            with samples.open("r+b") as fh:
                fh.truncate(samples.stat().st_size // self.dtype.itemsize * self.dtype.itemsize)
        self._samples = samples.open("ab")
        #: samples held back until this session's "session" event is written: a kill before
        #: it left samples of a session no event announced (the recording unreadable)
        self._held: list[bytes] | None = []
        self._lock = threading.Lock()  # (samples come from the recorder's thread)
        self.session = 0
        #: the sensor's microseconds per real one in this session, where its header says
        self.timescale: float | None = None
        #: where the sensor's clock reads 0 on the events' clock (a simulated rig), s
        self.epoch: float | None = None

    def event(self, kind: str, sync: bool = False, **fields) -> float:
        """Append an event to ``events.jsonl``, stamped with the clock and the session.

        Parameters
        ----------
        kind : str
            The event's name (``touch_start``, ...).
        sync : bool
            Flush it to the disk at once (what a resume reads).
        **fields
            Its values.

        Returns
        -------
        float, s
            Its time on the events' clock.
        """
        t = self.clock.now()
        rec = {"e": kind, "t": t, "s": self.session, **fields}
        self._events.write(json.dumps(rec, separators=(",", ":")) + "\n")
        self._events.flush()
        if sync or kind == "session":
            os.fsync(self._events.fileno())
        if kind == "session":  # announced: the samples held back go to the disk now
            with self._lock:
                held, self._held = self._held or [], None
                if held:
                    self._samples.write(b"".join(held))
                    self._samples.flush()
        return t

    def samples(self, records: np.ndarray) -> None:
        """Append sample records to ``samples.bin``.

        Parameters
        ----------
        records : ndarray of :func:`sample_dtype`
            The samples, in order; held in memory until the session's ``session`` event
            is written (what comes before it, in the moments after the sensor's header,
            is not on the disk before the event that says whose it is).
        """
        with self._lock:
            if self._held is not None:
                self._held.append(records.tobytes())
                return
            self._samples.write(records.tobytes())
            self._samples.flush()

    def last_sample_time(self) -> float | None:
        """Host time of this session's newest sample, as the recording will be read.

        On the clock of :meth:`ScanRecord.last_sample_time`, from what is on disk now; or
        None while the session holds fewer than two samples or its clock stands still.

        Returns
        -------
        float or None, s
            The host time.
        """
        path = self.path / "samples.bin"
        n = path.stat().st_size // self.dtype.itemsize
        if n < 2:
            return None
        m = np.memmap(path, dtype=self.dtype, mode="r", shape=(n,))
        if m["session"][-1] != self.session:
            return None
        if self.epoch is not None:  # one clock: exactly
            return self.epoch + 1e-6 * float(m["t_us"][-1])
        lo = int(np.searchsorted(m["session"], self.session))
        t, h = m["t_us"][lo:], m["host"][lo:]
        if len(t) < 2 or t[-1] == t[0]:
            return None
        a, b = session_clock(t, h, self.timescale)
        return a * float(t[-1]) + b

    def close(self) -> None:
        """Flush both files to the disk and close them."""
        for fh in (self._events, self._samples):
            try:
                fh.flush()
                os.fsync(fh.fileno())
            except (OSError, ValueError):
                pass
            fh.close()


def _block_minima(t: np.ndarray, h: np.ndarray, blk: int, slope: float):
    """Per block of ``blk`` samples the one that arrived earliest for its time.

    A reader gets frames in chunks: all of a chunk share the arrival time of its last
    frame, so points taken at a fixed stride can all be a chunk's first (and late by
    the chunk's length). The lower envelope lies on the earliest ones.
    """
    h = np.asarray(h, dtype=float)
    n = len(t) // blk * blk
    r = (h[:n] - slope * t[:n]).reshape(-1, blk)
    k = np.arange(r.shape[0]) * blk + r.argmin(axis=1)
    if n < len(t):  # the tail block
        k = np.append(k, n + int(np.argmin(h[n:] - slope * t[n:])))
    return t[k], h[k]


#: how late a sample may arrive and still count as on time for the clock fit, s: a
#: USB serial link delivers within a few ms; a reader on a busy host wakes every few
ON_TIME_S = 0.01


def _lower_line(
    t: np.ndarray, h: np.ndarray, band: float = ON_TIME_S, rate: float | None = None
) -> tuple[float, float]:
    """The line h = a t + b under every point that the most points arrive close to.

    A frame arrives after it was sampled, by a latency that varies (a busy host reads
    late, a backlog drains), so the sampling time is a line under the arrival times:
    an edge of their lower convex hull. Of those edges, the sensor's clock is one with
    the most points within ``band`` s above it (the usual latency, short), and one
    that the session's last points reach (a scan ends once its reader has read all
    that waits, so its last samples arrive on time): not a chord under a backlog
    that drains. (The edge that least area lies under, a linear programme's answer,
    is the one over the points' centroid: a backlog that takes half a session to
    drain at a steady rate tilts it, and looks like a clock itself but for the end.)
    So: of the edges that at least half as many points hug as the best does, one
    that the last 1 % of points reach within ``band``, else (a session cut off with
    frames in flight) any; the most points hugging it, then the least area, decide.
    Where the clock's rate is known (``rate``, host s per sensor unit: a simulated
    sensor's, whose clock is the simulation's), the clock is the line of that rate
    under every point, which the earliest arrival fixes: a reader behind from a few
    seconds in to the end (a starved host) leaves on time only the first samples, and
    the hull's chord from them to the end would pass for a clock a few % off.
    """
    from scipy.spatial import ConvexHull, QhullError

    if rate is not None:
        return rate, float(np.min(np.asarray(h, dtype=float) - rate * np.asarray(t, dtype=float)))
    t0, ts = float(t[0]), float(t[-1] - t[0])
    u = (np.asarray(t, dtype=float) - t0) / ts  # [0, 1]: a well-conditioned hull
    h0 = float(np.min(h))
    v = np.asarray(h, dtype=float) - h0
    pts = np.column_stack([u, v])
    try:
        ring = ConvexHull(pts).vertices  # counter-clockwise
    except QhullError:  # all on one line (or too few points): that line
        a, b = np.polyfit(u, v, 1) if np.ptp(u) > 0 else (0.0, float(v.min()))
        b = float(np.min(v - a * u))
        return float(a / ts), float(b + h0 - a * t0 / ts)
    # counter-clockwise from the leftmost (lowest) vertex to the rightmost is the
    # lower chain
    left = min(range(len(ring)), key=lambda k: (pts[ring[k], 0], pts[ring[k], 1]))
    ring = np.roll(ring, -left)
    right = int(np.argmax(pts[ring, 0] == pts[ring, 0].max()))
    chain = ring[: right + 1]
    i, j = chain[:-1], chain[1:]
    slope = (v[j] - v[i]) / (u[j] - u[i])
    icpt = v[i] - slope * u[i]
    score, area = np.zeros(len(i)), np.zeros(len(i))
    for k in range(0, len(i), 64):  # (edges x points) a block at a time
        line = slope[k : k + 64, None] * u[None, :] + icpt[k : k + 64, None]
        score[k : k + 64] = ((v[None, :] - line) < band).sum(axis=1)
        area[k : k + 64] = line.sum(axis=1)
    tail = slice(len(u) - max(1, len(u) // 100), len(u))  # the last 1 %
    reach = (v[None, tail] - (slope[:, None] * u[None, tail] + icpt[:, None])).min(axis=1)
    # edges that half as many points hug as the best: of those, one the end reaches
    strong = score >= score.max() / 2
    best = np.lexsort((-area, -score, ~(strong & (reach < band)), ~strong))[0]
    a, b = float(slope[best]), float(icpt[best])
    return a / ts, b + h0 - a * t0 / ts


def session_clock(
    t_us: np.ndarray, host: np.ndarray, timescale: float | None = None
) -> tuple[float, float]:
    """(a, b): host time = a * t_us + b.

    The clock of one session's samples (at least two, the sensor's clock advancing): the
    lower line of the arrivals over block minima, a million samples read at a time (a long
    recording is memory-mapped). ``timescale`` (the sensor's microseconds per real one,
    where its header says: a simulated sensor) gives a: see :func:`_lower_line`.
    """
    n = len(t_us)
    t_end, t_beg = float(t_us[n - 1]), float(t_us[0])
    rate = None if timescale is None else 1e-6 / timescale
    # each block's earliest arrival for that rate (which keeps the earliest of all)
    slope = rate or (float(host[n - 1]) - float(host[0])) / (t_end - t_beg)
    blk = max(1, n // 20000)
    pts = []
    step = blk * max(1, (1 << 20) // blk)
    for a0 in range(0, n, step):
        b0 = min(n, a0 + step)
        pts.append(_block_minima(np.asarray(t_us[a0:b0], dtype=float), host[a0:b0], blk, slope))
    t, h = (np.concatenate(v) for v in zip(*pts, strict=True))
    return _lower_line(t, h, rate=rate)


#: events that name an item by its index ``i`` (besides each kind's <item>_start, _done)
_INDEXED = {"fwd_start", "fwd_done", "back_start", "back_done", "retry"}


def _indexed(name: str) -> bool:
    """Whether events called ``name`` carry an item's index: a kind's own, or the runner's."""
    item, _, end = name.rpartition("_")
    return name in _INDEXED or (
        end in ("start", "done") and any(k.item == item for k in SCAN_KINDS.values())
    )


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _event_problem(ev) -> str | None:
    """What is wrong with one parsed event (None: nothing)."""
    if not isinstance(ev, dict):
        return f"not an event object ({type(ev).__name__})"
    if not isinstance(ev.get("e"), str):
        return "no event kind ('e')"
    t = ev.get("t")
    if not (isinstance(t, int | float) and not isinstance(t, bool) and math.isfinite(t)):
        return f"{ev['e']}: no finite host time ('t')"
    if not (_is_int(ev.get("s")) and 0 <= ev["s"] < 65536):
        return f"{ev['e']}: no session number ('s')"
    if _indexed(ev["e"]) and not (_is_int(ev.get("i")) and ev["i"] >= 0):
        return f"{ev['e']}: no touch or line index ('i')"
    if ev["e"] == "touch_start" and not (_is_int(ev.get("ix")) and _is_int(ev.get("iy"))):
        return "touch_start: no grid position ('ix', 'iy')"
    if ev["e"] == "session" and "sensor_epoch" in ev:
        v = ev["sensor_epoch"]
        ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
        if not (ok and 0 <= v < 1e9):  # (else its touches read as never completed)
            return f"session {ev['s']}: sensor_epoch={reprlib.repr(v)} must be a time >= 0 s"
    return None


def read_events(path: Path) -> list[dict]:
    """The events of a scan directory.

    A torn last line (no newline: the writer died mid-line) is left out; anything else that
    is not a well-formed event is a RecordError naming the file and the line.
    """
    p = Path(path) / "events.jsonl"
    if not p.exists():
        return []
    try:
        raw = p.read_bytes()
    except OSError as err:
        raise RecordError(f"{str(p)!r} cannot be read: {err.strerror}") from err
    lines = raw.split(b"\n")
    lines.pop()  # after the last newline: empty, or a torn line
    out = []
    for n, line in enumerate(lines, 1):
        try:
            ev = json.loads(line.decode("utf-8"))
        except (ValueError, RecursionError) as err:  # (not UTF-8, not JSON, a number too long)
            why = unreadable(err) if isinstance(err, ValueError) else "nested too deep"
            problem = f"not JSON ({type(err).__name__}: {why})"
        else:
            problem = _event_problem(ev)
        if problem:
            raise RecordError(f"{str(p)!r} line {n}: {problem}; the file is damaged")
        out.append(ev)
    return out


@dataclass
class RecordedTouch:
    """What a recording holds of a plan's touch (:class:`rig.Touch`): its samples.

    Parameters
    ----------
    index : int
        The plan's touch index.
    session : int
        The session it was recorded in.
    start, stop : int
        Its first sample and one past its last (indices into the samples).
    """

    index: int  #: the plan's touch index
    session: int
    start: int  #: first sample (index into the samples)
    stop: int  #: one past the last


def read_header(path) -> dict:
    """A scan directory's ``scan.json``.

    Checked: its format, the sensor it recorded (strips, rate) and the plan's kind; a
    RecordError naming the file otherwise.

    Parameters
    ----------
    path : str or path-like
        The scan directory.

    Returns
    -------
    dict
        The header: ``format``, ``sensor`` (``strips``, ``rate_hz``), ``plan``, ``setup``
        and what the scan is of.

    Examples
    --------
    >>> import numpy as np, pathlib, tempfile, rig
    >>> field = lambda x, y, depth: np.zeros((len(x), 3))  # a plate that gives nothing
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "scan"
    >>> with rig.VirtualController(speedup=50, sensor=rig.VirtualSensor(field),
    ...                            start=(0, 0, 1)) as board:
    ...     _ = rig.run_scan(rig.DiscretePlan(nx=2, ny=1, period=0.0), out, board.port,
    ...                      board.sensor.port)
    >>> head = rig.read_header(out)
    >>> head["format"], head["sensor"], head["plan"]["nx"]
    ('fingerdesign-scan 1', {'strips': 3, 'rate_hz': 500}, 2)
    """
    head = Path(path) / "scan.json"
    try:
        h = json.loads(head.read_text(encoding="utf-8"))
    except FileNotFoundError as err:
        raise RecordError(f"{str(Path(path))!r} holds no scan (no scan.json)") from err
    except (OSError, ValueError, RecursionError) as err:  # (ValueError: JSON's, UTF-8's)
        if isinstance(err, OSError):
            why = err.strerror
        else:
            why = f"not JSON text ({unreadable(err) if isinstance(err, ValueError) else err})"
        raise RecordError(f"{str(head)!r} cannot be read: {why}") from err
    if not isinstance(h, dict) or h.get("format") != FORMAT:
        raise RecordError(f"{str(head)!r} is not a {FORMAT!r} file")
    sensor = h.get("sensor")
    if not (
        isinstance(sensor, dict)
        and _is_int(sensor.get("strips"))
        and 1 <= sensor["strips"] <= 64
        and isinstance(sensor.get("rate_hz"), int | float)
        and not isinstance(sensor.get("rate_hz"), bool)
        and 0 < sensor["rate_hz"] <= 100_000
    ):
        raise RecordError(
            f"{str(head)!r}: 'sensor' must give strips (1..64) and rate_hz (0..100000 Hz)"
        )
    kind = h["plan"].get("kind") if isinstance(h.get("plan"), dict) else None
    if not (isinstance(kind, str) and kind in SCAN_KINDS):
        kinds = " or ".join(SCAN_KINDS)
        raise RecordError(f"{str(head)!r}: 'plan' must be a plan with kind {kinds}")
    return h


class ScanRecord:
    """A scan directory opened for reading (samples memory-mapped).

    Parameters
    ----------
    path : str or path-like
        The scan directory (:func:`read_header` checks its ``scan.json``).

    Examples
    --------
    >>> import numpy as np, pathlib, tempfile, rig
    >>> field = lambda x, y, depth: np.zeros((len(x), 3))
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "scan"
    >>> with rig.VirtualController(speedup=50, sensor=rig.VirtualSensor(field),
    ...                            start=(0, 0, 1)) as board:
    ...     _ = rig.run_scan(rig.DiscretePlan(nx=2, ny=1, period=0.0), out, board.port,
    ...                      board.sensor.port)
    >>> rec = rig.ScanRecord(out)
    >>> rec.kind, rec.strips, rec.rate_hz, sorted(rec.completed())
    (<scan kind discrete>, 3, 500.0, [0, 1])
    >>> [t.index for t in rec.touches()], rec.samples.dtype.names[:3]
    ([0, 1], ('session', 'seq', 't_us'))
    """

    def __init__(self, path) -> None:
        self.path = Path(path)
        self.header = h = read_header(self.path)
        sensor = h["sensor"]
        self.strips = int(sensor["strips"])
        self.rate_hz = float(sensor["rate_hz"])
        self.events = read_events(self.path)
        dt = sample_dtype(self.strips)
        p = self.path / "samples.bin"
        if (p.exists() or p.is_symlink()) and not p.is_file():  # (no samples there)
            what = (
                "a link to nothing" if not p.exists()  # (or a loop)
                else "a directory" if p.is_dir() else "not a regular file"
            )  # fmt: skip
            raise RecordError(f"{str(p)!r} cannot be read: it is {what}")
        try:
            n = p.stat().st_size // dt.itemsize if p.exists() else 0
            self.samples = (
                np.memmap(p, dtype=dt, mode="r", shape=(n,)) if n else np.zeros(0, dtype=dt)
            )
        except OSError as err:
            raise RecordError(f"{str(p)!r} cannot be read: {err.strerror}") from err
        self._check_samples(p)
        self._clocks: dict[int, tuple[float, float, int, int]] = {}

    @property
    def plan(self):
        """The recorded plan (:class:`DiscretePlan` or :class:`ContinuousPlan`).

        A RecordError naming scan.json if it is not one.
        """
        try:
            return plan_from_dict(self.header["plan"])
        except PlanError as err:
            raise RecordError(f"{str(self.path / 'scan.json')!r}: {err}") from err

    def _check_samples(self, p: Path, chunk: int = 1 << 20) -> None:
        """The samples as the writer appends them.

        Else a RecordError naming the record: sessions in order and known to the events,
        within a session the sensor's clock on its schedule (rising by the frames' count in
        sample periods, to a microsecond per period) and the host's arrival times finite and
        never falling, the counts within the ADC's 10 bits. (A count changed within them
        cannot be told from a real one.)
        """
        known = {ev["s"] for ev in self.events if ev["e"] == "session"}
        sm = self.samples
        for a in range(0, len(sm), chunk):
            b = min(len(sm), a + chunk + 1)  # one past, so the pairs straddle the chunks
            s, t, h = sm["session"][a:b], sm["t_us"][a:b], sm["host"][a:b]
            bad = np.zeros(b - a, dtype=bool)
            same = s[1:] == s[:-1]
            # within a session the sensor's clock rises and arrivals never go back in
            # time (one monotonic clock): a damaged time would move the clock fit
            bad[1:] |= (s[1:] < s[:-1]) | (same & ((t[1:] <= t[:-1]) | (h[1:] < h[:-1])))
            # and the sensor's time keeps its schedule: the board stamps each sample with
            # its scheduled time (t0 + seq x period, the period whole microseconds), so
            # across lost frames too the time moves by the frames' count in periods.
            # (Not a bound against the host's clock: a busy host reads a backlog in one
            # chunk, and a sped-up virtual sensor's clock outruns it.)
            with np.errstate(over="ignore", invalid="ignore"):  # damaged values: flagged
                q = sm["seq"][a:b].astype(np.int64)
                frames = (q[1:] - q[:-1]) % (1 << 32)
                want = frames * (1e6 / self.rate_hz)
                off = np.abs(np.diff(t.astype(float)) - want)
                bad[1:] |= same & ((frames == 0) | ~(off <= 2.0 + frames))
            bad |= ~np.isfinite(h) | (sm["adc"][a:b] > ADC_MAX).any(axis=1)
            orphan = ~np.isin(s, list(known))  # (the writer announces a session first)
            if (orphan & ~bad).any() and not bad[: int(np.argmax(orphan & ~bad))].any():
                k = a + int(np.argmax(orphan & ~bad))  # a sound record no event accounts for
                raise RecordError(
                    f"{str(p)!r} record {k} (byte {k * sm.dtype.itemsize}) is of session "
                    f"{int(sm['session'][k])}, which no 'session' event in events.jsonl "
                    "announces: the events are damaged or cut"
                )
            if bad.any():
                k = a + int(np.argmax(bad))
                raise RecordError(
                    f"{str(p)!r} record {k} (byte {k * sm.dtype.itemsize}) is damaged: its "
                    "session, sensor time or host time breaks the order of the recording, "
                    f"or a count exceeds the ADC's {ADC_MAX}"
                )

    @property
    def kind(self) -> ScanKind:
        """The recorded plan's kind."""
        return ScanKind.parse(self.header["plan"]["kind"], "plan.kind")

    # -- clocks --------------------------------------------------------------------------
    def session_range(self, s: int) -> tuple[int, int]:
        """The samples of session ``s``: lo..hi, indices into the samples.

        Parameters
        ----------
        s : int
            The session's number.

        Returns
        -------
        lo : int
            Its first sample.
        hi : int
            One past its last.
        """
        col = self.samples["session"]
        return bisect.bisect_left(col, s), bisect.bisect_right(col, s)

    def clock(self, s: int) -> tuple[float, float, int, int]:
        """(a, b, lo, hi): host time = a * t_us + b for samples lo..hi of session s.

        Parameters
        ----------
        s : int
            The session's number (at least two samples, the sensor's clock advancing).

        Returns
        -------
        a : float, s/us
        b : float, s
        lo : int
            The session's first sample.
        hi : int
            One past its last.
        """
        if s in self._clocks:
            return self._clocks[s]
        lo, hi = self.session_range(s)
        if hi - lo < 2:
            raise RecordError(f"session {s} of {str(self.path)!r} recorded no sensor samples")
        col_t, col_h = self.samples["t_us"], self.samples["host"]
        if col_t[hi - 1] == col_t[lo]:
            raise RecordError(f"session {s}: the sensor's clock did not advance")
        epoch = self.epoch(s)
        if epoch is not None:  # the sensor on the events' clock: exactly
            a, b = 1e-6, epoch
        else:
            a, b = session_clock(col_t[lo:hi], col_h[lo:hi], self.timescale(s))
        self._clocks[s] = (a, b, lo, hi)
        return self._clocks[s]

    def timescale(self, s: int) -> float | None:
        """The sensor's microseconds per real one in session ``s``, where it said.

        A simulated board's speed-up, from its header; None for hardware (whose header
        does not say), and for recordings made before the header could.

        Parameters
        ----------
        s : int
            The session's number.

        Returns
        -------
        float or None
        """
        ev = next((e for e in self.events if e["e"] == "session" and e["s"] == s), {})
        if "timescale" not in ev:
            return None
        v = ev["timescale"]
        ok = isinstance(v, int | float) and not isinstance(v, bool) and 0 < v < 1e6
        if not (ok and math.isfinite(v)):
            raise RecordError(f"session {s}: timescale={v!r} must be a number > 0")
        return float(v)

    def epoch(self, s: int) -> float | None:
        """Where session ``s``'s sensor clock reads 0 on its events' clock, s.

        A virtual rig on simulated time says (its host's events and its sensor share
        that clock); None for hardware and for a rig in real time.

        Parameters
        ----------
        s : int
            The session's number.

        Returns
        -------
        float, s, or None
        """
        ev = next((e for e in self.events if e["e"] == "session" and e["s"] == s), {})
        if "sensor_epoch" not in ev:
            return None
        return float(ev["sensor_epoch"])  # (checked as the events were read)

    def sample_at(self, s: int, host_t: float) -> int:
        """Index of the first sample of session s taken at or after host time ``host_t``.

        Parameters
        ----------
        s : int
            The session's number.
        host_t : float, s
            A host time (an event's).

        Returns
        -------
        int
            Into the samples; the session's end if none is that late.
        """
        a, b, lo, hi = self.clock(s)
        return bisect.bisect_left(self.samples["t_us"], (host_t - b) / a, lo, hi)

    def last_sample_time(self, s: int) -> float:
        """Host time of session ``s``'s last sample (:meth:`clock`).

        Parameters
        ----------
        s : int
            The session's number.

        Returns
        -------
        float, s
        """
        a, b, _lo, hi = self.clock(s)
        return a * float(self.samples["t_us"][hi - 1]) + b

    # -- segmentation ---------------------------------------------------------------------
    def _spans(self, start: str, done: str) -> dict[int, tuple[int, float, float]]:
        """Index -> (session, t_start, t_done) of the last complete occurrence.

        Complete: its done event was written and the session's samples reach past it
        (a touch whose samples died in flight is done again on resume).
        """
        open_: dict[int, tuple[int, float]] = {}
        out = {}
        for ev in self.events:
            if ev["e"] == start:
                open_[ev["i"]] = (ev["s"], ev["t"])
            elif ev["e"] == done and ev["i"] in open_:
                s, t0 = open_.pop(ev["i"])
                if s == ev["s"]:
                    out[ev["i"]] = (s, t0, ev["t"])
        ok = {}
        for i, (s, t0, t1) in out.items():
            try:
                if self.last_sample_time(s) >= t1:
                    ok[i] = (s, t0, t1)
            except RecordError:  # the session's samples never came: not complete
                pass
        return ok

    def completed(self) -> set[int]:
        """Touches (discrete) or lines (continuous) recorded completely.

        Returns
        -------
        set of int
            Their indices in the plan.
        """
        item = self.kind.item
        return set(self._spans(f"{item}_start", f"{item}_done"))

    def touches(self) -> list[RecordedTouch]:
        """Each complete touch's samples, in touch order.

        Returns
        -------
        list of RecordedTouch
        """
        out = []
        for i, (s, t0, t1) in sorted(self._spans("touch_start", "touch_done").items()):
            out.append(RecordedTouch(i, s, self.sample_at(s, t0), self.sample_at(s, t1)))
        return out

    def sweeps(self) -> dict[int, tuple[int, int, int, int, int]]:
        """Line -> (session, fwd_start, fwd_stop, back_start, back_stop) sample indices.

        Returns
        -------
        dict of int to (int, int, int, int, int)
            For each complete line, its session and its sweeps' sample ranges.
        """
        out = {}
        lines = self._spans("line_start", "line_done")
        marks: dict[tuple[int, int], dict[str, float]] = {}
        for ev in self.events:
            if ev["e"] in ("fwd_start", "fwd_done", "back_start", "back_done"):
                marks.setdefault((ev["s"], ev["i"]), {})[ev["e"]] = ev["t"]
        keys = ("fwd_start", "fwd_done", "back_start", "back_done")
        for i, (s, _t0, _t1) in sorted(lines.items()):
            m = marks.get((s, i), {})
            lacking = [k for k in keys if k not in m]
            if lacking:  # (the runner writes all four before line_done: a damaged file)
                raise RecordError(
                    f"{str(self.path / 'events.jsonl')!r}: line {i} is done but lacks its "
                    f"{', '.join(lacking)} event(s)"
                )
            out[i] = (s, *(self.sample_at(s, m[k]) for k in keys))
        return out

    def baseline(self, s: int) -> tuple[int, int]:
        """The sample range of session s's baseline (recorded before its first touch).

        Parameters
        ----------
        s : int
            The session's number.

        Returns
        -------
        start : int
            Its first sample.
        stop : int
            One past its last.
        """
        t0 = t1 = None
        for ev in self.events:
            if ev["s"] == s and ev["e"] == "baseline_start":
                t0 = ev["t"]
            elif ev["s"] == s and ev["e"] == "baseline_done":
                t1 = ev["t"]
        if t0 is None or t1 is None:
            raise RecordError(f"session {s} of {str(self.path)!r} recorded no baseline")
        return self.sample_at(s, t0), self.sample_at(s, t1)
