"""Running a scan: the plan's moves on the rig, the sensor recorded, all on disk as it runs.

:func:`run_scan` composes the pieces: the whole plan is checked against the soft
limits before any port is opened; a thread records the sensor stream
(:class:`SensorRecorder`) while the motion driver walks the plan touch by touch (or
line by line); events and samples go to the scan directory as they happen
(:mod:`rig._record`). A lost or garbled reply is recovered (resynchronise, redo the
touch: every move is absolute, so redoing is safe); an alarm, a lost connection or a
silent sensor stop the scan cleanly, the finger lifted where the controller still
listens. ``resume=True`` continues after the last complete touch or line.
"""

from __future__ import annotations

import json
import math
import threading
import time
import tomllib
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from ._errors import (
    AlarmError,
    ConnectionLost,
    PlanError,
    PositionLost,
    RigError,
    RigTimeout,
    SampleLoss,
)
from ._kinematics import Machine, path_time
from ._limits import SoftLimits
from ._motion import MotionDriver
from ._plans import ScanKind, plan_dict
from ._record import (
    FORMAT,
    RecordError,
    ScanLock,
    ScanRecord,
    ScanWriter,
    sample_dtype,
)
from ._sensor import PROTOCOL, FrameParser

__all__ = [
    "RigSetup",
    "ScanStopped",
    "SensorRecorder",
    "discard_scan",
    "preflight",
    "run_scan",
]


class ScanStopped(RigError):
    """The scan stopped before its end; the recording so far is intact (resume it)."""


def default_limits(z_contact: float = 0.0) -> dict:
    """The default soft limits around first contact at ``z_contact`` (mm): a braille
    plate's dots 0.7 mm tall, so the floor keeps the finger 0.05 mm above its base."""
    zc = float(z_contact)
    return {
        "x": (-5.0, 105.0),
        "y": (-5.0, 105.0),
        "z": (zc - 5.0, zc + 20.0),
        "z_floor": zc - 0.65,
    }


def _limits(table: dict | None, z_contact: float) -> SoftLimits:
    """Soft limits from a mapping (a file's table): what it names, and the defaults
    at ``z_contact`` for the rest."""
    if not isinstance(table, dict | None):
        raise PlanError(f"rig.limits={table!r} must be a table of x, y, z, z_floor")
    lim = default_limits(z_contact)
    for k, v in (table or {}).items():
        if k not in lim:
            raise PlanError(f"rig.limits.{k}: unknown key (x, y, z, z_floor)")
        try:
            lim[k] = float(v) if k == "z_floor" else tuple(float(e) for e in v)
        except (TypeError, ValueError) as err:
            want = "a number" if k == "z_floor" else "[low, high]"
            raise PlanError(f"rig.limits.{k}={v!r} mm must be {want}") from err
        if k != "z_floor" and len(lim[k]) != 2:
            raise PlanError(f"rig.limits.{k}={v!r} mm must be [low, high]")
    return SoftLimits(**lim)


@dataclass(frozen=True)
class RigSetup:
    """The bench: limits, heights, speeds, ports' settings (mm, mm/min, s)."""

    #: default: :func:`default_limits` at z_contact; a mapping sets the axes it names
    limits: SoftLimits | dict | None = None
    z_contact: float = 0.0  #: z at which the finger first touches the plate
    clearance: float = 1.0  #: lift above first contact between touches
    feed: float = 500.0  #: travel and touch feed, mm/min (stock GRBL's maximum rate)
    sweep_feed: float = 39.6  #: continuous sweeps (SI: 33 mm in 50 s)
    dialect: str = "grbl"
    motion_baud: int = 115200
    sensor_baud: int = 500000
    timeout: float = 5.0  #: for any one controller answer
    retries: int = 3  #: per touch or line, after a lost or garbled reply
    baseline_s: float = 1.0  #: sensor time recorded before the first touch (per session)
    #: how the position is established at each session's start: "home" (the board's
    #: homing cycle; needs $22=1), "mark" (the finger stands at ``mark`` when the scan
    #: starts: its owner put it there), or "auto": home a GRBL board with $22=1, else mark
    zero: str = "auto"
    #: the mark, in the plan's frame (mm); default above the origin at clearance height
    mark: tuple[float, float, float] | None = None
    poll: float = 0.05  #: status polling while waiting for motion to finish
    #: the share of the sensor's frames a scan may lose (dropped or corrupted) before it
    #: stops: 1 %, at 500 Hz five frames a second, which the seed's touches (a peak over
    #: hundreds of samples) shrug off; more means a busy host or a bad cable
    max_lost: float = 0.01

    def __post_init__(self) -> None:
        if not (isinstance(self.z_contact, int | float) and math.isfinite(self.z_contact)):
            raise PlanError(f"rig.z_contact={self.z_contact!r} mm must be a finite number")
        if not isinstance(self.limits, SoftLimits):
            object.__setattr__(self, "limits", _limits(self.limits, self.z_contact))
        for name, unit in (("feed", "mm/min"), ("sweep_feed", "mm/min"), ("timeout", "s")):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise PlanError(f"rig.{name}={v!r} {unit} must be a number > 0")
        for name in ("clearance", "baseline_s", "poll"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise PlanError(f"rig.{name}={v!r} must be a number > 0 (mm or s)")
        if self.dialect not in ("grbl", "marlin"):
            raise PlanError(f"rig.dialect={self.dialect!r} must be 'grbl' or 'marlin'")
        if not (isinstance(self.retries, int) and self.retries >= 0):
            raise PlanError(f"rig.retries={self.retries!r} must be a whole number >= 0")
        v = self.max_lost
        if not (isinstance(v, int | float) and not isinstance(v, bool) and 0 <= v < 1):
            raise PlanError(f"rig.max_lost={v!r} must be a fraction of the frames, 0 <= x < 1")
        if self.zero not in ("auto", "home", "mark"):
            raise PlanError(f"rig.zero={self.zero!r} must be 'auto', 'home' or 'mark'")
        if self.mark is None:
            object.__setattr__(self, "mark", (0.0, 0.0, self.z_contact + self.clearance))
        try:
            mark = tuple(float(v) for v in self.mark)
        except (TypeError, ValueError) as err:
            raise PlanError(f"rig.mark={self.mark!r} must be [x, y, z] in mm") from err
        if len(mark) != 3 or not all(math.isfinite(v) for v in mark):
            raise PlanError(f"rig.mark={self.mark!r} must be [x, y, z] in mm, finite")
        object.__setattr__(self, "mark", mark)

    @classmethod
    def from_toml(cls, path) -> RigSetup:
        """A ``[rig]`` table (and ``[rig.limits]``) from a TOML file; unknown keys refused.

        Limits the table leaves out keep the defaults' (:func:`default_limits` at the
        file's z_contact: a file that sets only x and y still has the z floor)."""
        return cls(**toml_table(path, "rig", cls, renamed={"home": "zero"}))

    def as_dict(self) -> dict:
        d = asdict(self)
        d["limits"] = asdict(self.limits)
        return d


def toml_table(path, name: str, cls, renamed: dict | None = None) -> dict:
    """The ``[name]`` table of a TOML file (or the whole file) for dataclass ``cls``;
    an unreadable file or a key ``cls`` lacks is a PlanError naming the file (a key
    that was ``renamed`` says what it became)."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise PlanError(f"{name} file {str(p)!r} cannot be read: {err}") from err
    table = data.get(name, data)
    for old, new in (renamed or {}).items():
        if old in table:
            raise PlanError(
                f"{name} file {p.name}: {name}.{old} is now {name}.{new} "
                "('auto', 'home' or 'mark'; stock GRBL cannot home)"
            )
    bad = sorted(set(table) - {f.name for f in fields(cls)})
    if bad:
        raise PlanError(f"{name} file {p.name}: unknown key(s) {', '.join(bad)}")
    return table


class SensorRecorder(threading.Thread):
    """Reads the sensor port, parses frames and appends them to the scan as they come.

    Frames count only after the sketch's header (opening the port reboots the board,
    so anything before it is stale). ``error`` holds what stopped it, if anything.
    """

    def __init__(self, port, writer: ScanWriter, strips: int) -> None:
        super().__init__(name="sensor-recorder", daemon=True)
        self.port = port
        self.writer = writer
        self.strips = strips
        self.parser = FrameParser(strips)
        self.count = 0
        self.header = threading.Event()
        self.error: Exception | None = None
        #: host time of the last read that left nothing waiting: what the sensor had
        #: sent by then is in (a lagging reader's frames were sampled long before)
        self.caught_up: float | None = None
        self._halt = threading.Event()
        self._last_t = 0
        self._wraps = 0
        self._boot = 0  #: the header the recorded frames follow

    def run(self) -> None:
        dt = sample_dtype(self.strips)
        try:
            while not self._halt.is_set():
                data = self.port.read(max(1, min(self.port.in_waiting or 1, 1 << 16)))
                if not data:
                    continue
                host = time.monotonic()
                seq, t_us, adc, boots = self.parser.records(data)
                boot = self.parser.headers
                if self.count and boot != self._boot:  # its clock and seq start again
                    raise ConnectionLost(
                        "the sensor rebooted in the middle of the session (its clock "
                        "restarted); a power glitch or a reset"
                    )
                if self.parser.rate_hz is not None:
                    self.header.set()
                # before the first recorded frame a later header supersedes an earlier
                # one (a stale boot's bytes, or an open that reset the board twice)
                mine = boots == boot
                if not mine.any() or not self.header.is_set():
                    continue
                self._boot = boot
                rec = np.zeros(int(mine.sum()), dtype=dt)
                rec["session"] = self.writer.session
                rec["host"] = host
                rec["seq"] = seq[mine]
                rec["adc"] = adc[mine]
                rec["t_us"] = self._unwrap(t_us[mine])
                self.writer.samples(rec)
                self.count += len(rec)
                if not self.port.in_waiting:
                    self.caught_up = host
        except Exception as err:  # an unplugged cable, a closed port: the runner reports it
            self.error = err

    def _unwrap(self, t: np.ndarray) -> np.ndarray:
        """micros() wraps every 2^32 us (71.6 min); keep the board's time monotonic."""
        if not len(t):
            return t
        # a wrap is a fall of more than half the range from one frame to the next
        prev = np.concatenate(([self._last_t % (1 << 32)], t[:-1]))
        wraps = self._wraps + np.cumsum(t < prev - (1 << 31))
        out = t + wraps * (1 << 32)
        self._wraps, self._last_t = int(wraps[-1]), int(out[-1])
        return out

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=2)


def _open(url: str, baud: int):
    import serial

    try:
        return serial.serial_for_url(url, baudrate=baud, timeout=0.02)
    except (serial.SerialException, ValueError) as err:
        raise ConnectionLost(f"cannot open port {url!r}: {err}") from err


class _Run:
    """One session of a scan: the driver, the recorder and the plan's remaining steps."""

    def __init__(self, plan, setup: RigSetup, writer: ScanWriter, drv, rec, log) -> None:
        self.plan, self.setup, self.log = plan, setup, log
        self.w, self.drv, self.rec = writer, drv, rec
        self._queued_s = 0.0  # how long the moves sent since the last idle take

    def move(self, x=None, y=None, z=None, feed=None) -> None:
        t0 = time.monotonic()
        feed = feed or self.setup.feed
        start = self.drv.position
        self.drv.move_to(x, y, z, feed=feed)
        x, y, z = self.drv.position
        if start is not None:  # as the board runs it: accelerating, capped per axis
            self._queued_s += path_time(self.drv.machine, start, [((x, y, z), feed)])
        self.w.event("move", x=x, y=y, z=z, sent=t0)

    def idle(self) -> None:
        """Wait for the moves to finish: as long as they take (and half again), plus
        the setup's timeout, so that a lost answer is noticed without waiting forever."""
        if self.rec.error is not None:
            raise ConnectionLost(f"the sensor stream stopped: {self.rec.error}")
        limit = self.setup.timeout + 1.5 * self._queued_s
        self._queued_s = 0.0
        self.drv.wait_idle(timeout=limit, poll=self.setup.poll)

    def dwell(self, seconds: float) -> None:
        """Pause once the queued moves are done, timed by the board: no wait for idle
        first (whose polling, on a busy host, would lengthen the pause at the bottom)."""
        if self.rec.error is not None:
            raise ConnectionLost(f"the sensor stream stopped: {self.rec.error}")
        self.drv.dwell(seconds, queued_s=self._queued_s)
        self._queued_s = 0.0

    def go_clear(self, x: float, y: float) -> None:
        """Lift to the clearance height where the finger is, then travel there."""
        self.move(z=self.plan.z_clear)
        self.move(x, y, self.plan.z_clear)
        self.idle()

    def wait_samples(
        self, seconds: float, what: str, patience: float = 10.0, since: int | None = None
    ) -> None:
        """Wait until the sensor has recorded ``seconds`` of samples (its clock, so the
        virtual rig's speed-up holds) since sample count ``since`` (default: now);
        ``what`` they are for names them in the timeout's message."""
        n = max(2, round(seconds * (self.rec.parser.rate_hz or 500)))
        start = self.rec.count if since is None else since
        deadline = time.monotonic() + max(patience, 4 * seconds)
        while self.rec.count < start + n:
            if self.rec.error is not None:
                raise ConnectionLost(f"the sensor stream stopped: {self.rec.error}")
            if time.monotonic() > deadline:
                got = self.rec.count - start
                raise RigTimeout(f"the sensor sent {got} of {n} {what} samples in time")
            time.sleep(0.005)

    def catch_up(self, after: float, patience: float = 10.0) -> None:
        """Wait until the recorder has read everything the sensor sent by a moment past
        host time ``after``, and the recording's samples reach that moment on the clock
        its processing will fit (:meth:`ScanWriter.last_sample_time`, the same fit as
        :meth:`ScanRecord.last_sample_time`): then the last touch's samples are all in,
        however far the stream lagged (a reader starved on a busy host, frames still in
        the link's buffers), and the processing counts it complete."""
        deadline = time.monotonic() + patience
        want = after + 0.05

        def reached(t: float | None) -> bool:
            return t is not None and t >= want

        while not (reached(self.rec.caught_up) and reached(self.w.last_sample_time())):
            if self.rec.error is not None:
                raise ConnectionLost(f"the sensor stream stopped: {self.rec.error}")
            if time.monotonic() > deadline:
                raise RigTimeout("the sensor's stream did not catch up after the last touch")
            time.sleep(0.05)  # each look fits the recording's clock again

    def baseline(self) -> None:
        self.w.event("baseline_start")
        self.wait_samples(self.setup.baseline_s, "baseline")
        self.w.event("baseline_done")

    def touch(self, t) -> None:
        p = self.plan
        self.go_clear(t.x, t.y)
        self.w.event("touch_start", i=t.index, ix=t.ix, iy=t.iy)
        began = self.rec.count
        self.move(z=p.z_touch)
        self.dwell(p.dwell)  # at the bottom for as long as the board times it
        self.move(z=p.z_clear)
        self.idle()
        if p.period > 0:  # the sensor relaxes, recorded, until the touch's period is out
            self.wait_samples(p.period, "relaxation", since=began)
        self.w.event("touch_done", sync=True, i=t.index)

    def line(self, ln) -> None:
        p = self.plan
        self.go_clear(ln.x0, ln.y)
        self.w.event("line_start", i=ln.index)
        self.move(z=p.z_touch)
        self.idle()
        for a, b, x in (("fwd_start", "fwd_done", ln.x1), ("back_start", "back_done", ln.x0)):
            self.w.event(a, i=ln.index)
            self.move(x=x, feed=p.feed)
            self.idle()
            self.w.event(b, i=ln.index)
        self.move(z=p.z_clear)
        self.idle()
        self.w.event("line_done", sync=True, i=ln.index)

    def check_loss(self, final: bool = False) -> None:
        """Stop when the sensor has lost more than ``setup.max_lost`` of its frames
        (judged once five seconds of frames are in, or at the end)."""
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
                self._queued_s = 0.0
                try:
                    self.drv.resync(poll=self.setup.poll, timeout=self.setup.timeout + 60.0)
                except RigTimeout:
                    continue


def _targets(plan, setup: RigSetup) -> np.ndarray:
    """Every point a scan may command: the plan's, plus the mark and the lift above it
    (where a session starts)."""
    pts = plan.points()
    mx, my, mz = setup.mark
    return np.vstack([[[mx, my, mz], [mx, my, plan.z_clear]], pts])


def _check_feeds(plan, setup: RigSetup, machine: Machine) -> None:
    """Every feed the plan uses within what the board runs (no silent clamping)."""
    for name, feed, axes in (
        ("rig.feed", setup.feed, (0, 1, 2)),
        ("rig.sweep_feed", getattr(plan, "feed", setup.feed), (0,)),
    ):
        for i in axes:
            cap = machine.max_rate[i]
            if feed > cap * (1 + 1e-9):
                raise PlanError(
                    f"{name}={feed:g} mm/min is more than the board's {'xyz'[i]} rate "
                    f"(${110 + i}={cap:g} mm/min): it would be clamped silently; lower "
                    f"{name} or raise ${110 + i}"
                )


def preflight(
    plan, setup: RigSetup, machine: Machine | None = None, rate_hz: float = 500.0, strips: int = 3
) -> dict:
    """The checks a scan passes before any port opens, and what it will do.

    The plan's heights must be the bench's, every point it may command (with the mark
    and the lift above it) inside the soft limits, and every feed within the board's
    maximum rates (``machine``: the board's settings, stock GRBL's when not known):
    else a PlanError or SoftLimitError says which. Returns the plan's kind, its count
    of touches (or lines), the extents it commands (mm), how far its deepest point
    stays above the z floor (mm), how long it takes on that board (s,
    :meth:`duration`: acceleration and rates as the board has them) and what it needs
    (:func:`footprint`, for a sensor of ``rate_hz`` and ``strips``).
    """
    for name in ("z_contact", "clearance"):  # the bench's, so the plan must agree
        if getattr(plan, name) != getattr(setup, name):
            raise PlanError(
                f"plan.{name}={getattr(plan, name):g} mm differs from the rig setup's "
                f"rig.{name}={getattr(setup, name):g} mm"
            )
    pts = _targets(plan, setup)
    setup.limits.check_plan(pts)
    m = machine or Machine()
    _check_feeds(plan, setup, m)
    discrete = plan.kind is ScanKind.DISCRETE
    seconds = plan.duration(m) if discrete else plan.duration(m, setup.feed)
    return {
        "kind": plan.kind.value,
        "count": plan.count,
        "extents_mm": {
            a: [round(float(pts[:, k].min()), 9), round(float(pts[:, k].max()), 9)]
            for k, a in enumerate("xyz")
        },
        "above_floor_mm": round(float(pts[:, 2].min() - setup.limits.z_floor), 9),
        "seconds": seconds,
        **footprint(plan, seconds + setup.baseline_s, rate_hz, strips),
    }


#: bytes of events.jsonl per touch (moves, start, done) and per line (and its sweeps)
EVENT_BYTES = {ScanKind.DISCRETE: 500, ScanKind.CONTINUOUS: 1000}


def footprint(plan, seconds: float, rate_hz: float = 500.0, strips: int = 3) -> dict:
    """What a scan of ``seconds`` will need, estimated before it starts: the sensor's
    samples, the recording's size on disk (bytes) and the memory processing it takes
    (bytes: the images and their working copies, one touch's or line's samples at a
    time, and the clock fit's and the checks' work over a million samples at most; the
    recording itself is memory-mapped, read from disk as needed)."""
    count = plan.count
    samples = math.ceil(seconds * rate_hz)
    pixels = plan.grid.nx * plan.grid.ny * (1 if plan.kind is ScanKind.DISCRETE else 2)
    per_item = samples / max(count, 1)
    return {
        "samples": samples,
        "recording_bytes": samples * sample_dtype(strips).itemsize + count * EVENT_BYTES[plan.kind],
        "processing_bytes": int(
            8 * strips * (4 * pixels + 6 * per_item) + 40 * min(samples, 1 << 20)
        ),
    }


def _check_room(out: Path, need: int) -> None:
    """Refuse a scan whose recording would not fit on the disk of ``out``."""
    import shutil

    free = shutil.disk_usage(out).free
    if need > free:
        raise RecordError(
            f"the scan's recording needs about {need / 1e6:.3g} MB and {str(out)!r} has "
            f"{free / 1e6:.3g} MB free: make room or scan fewer touches"
        )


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

    Ports are pyserial URLs or device paths. The plan is checked against
    ``setup.limits`` before any port is opened; ``strips`` is what the sensor must
    report in its header. ``about`` adds entries to ``scan.json`` (the design, the
    plate). ``progress(done, total)`` is called once the baseline is taken (the
    touches or lines recorded before this session) and after each one; ``log`` gets
    what else happens (retries) as text. Returns a summary; raises
    :class:`ScanStopped` (the recording intact, resumable) when the scan cannot go on.

    The position is established before any move (``setup.zero``): by homing where the
    board has it, else at the mark: a new scan starts with the finger at
    ``setup.mark``; a resume (the board reset by the port's opening, its position
    lost) moves only once ``rezero`` says the finger was put back at the mark.
    """
    setup = setup or RigSetup()
    out = Path(out)
    preflight(plan, setup)  # nothing opened, nothing moved
    if out.exists() and not out.is_dir():
        raise RecordError(f"--out {str(out)!r} is a file, not a directory")
    if resume and not (out / "scan.json").exists():
        raise RecordError(f"--resume: {str(out)!r} holds no scan to resume")
    if not resume and (out / "scan.json").exists():
        raise RecordError(f"{str(out)!r} already holds a scan: --resume it or choose another --out")
    lock = ScanLock(out).acquire()  # the one writer, until the session ends
    try:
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
    else:
        if hfile.exists():  # written meanwhile by a writer that held the lock before us
            raise RecordError(
                f"{str(out)!r} already holds a scan: --resume it or choose another --out"
            )
        done, session = set(), 1
    items = plan.items()
    todo = [it for it in items if it.index not in done]
    total = len(items)
    motion = _open(motion_port, setup.motion_baud)
    try:
        sensor = _open(sensor_port, setup.sensor_baud)
    except RigError:
        motion.close()
        raise
    # No reset_input_buffer here: the open reboots the board, whose header may already
    # be waiting (a flush after it would lose it); what is stale before it the recorder
    # drops (frames count only after the newest header)
    writer = ScanWriter(out, strips)
    writer.session = session
    rec = SensorRecorder(sensor, writer, strips)
    rec.start()
    drv = MotionDriver(motion, setup.limits, dialect=setup.dialect, timeout=setup.timeout)
    run = _Run(plan, setup, writer, drv, rec, log)
    current = None
    stopped: Exception | None = None
    started = time.monotonic()
    try:
        if not rec.header.wait(timeout=max(5.0, setup.timeout)):
            why = f" (reading it failed: {rec.error})" if rec.error is not None else ""
            raise ConnectionLost(
                f"no header from the sensor on {sensor_port!r}{why}: is it running?"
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
            tmp = hfile.with_suffix(".json.tmp")
            tmp.write_text(json.dumps(head, indent=2), encoding="utf-8")
            tmp.replace(hfile)
        writer.event(
            "session",
            wall=time.time(),
            motion_port=motion_port,
            sensor_port=sensor_port,
            todo=len(todo),
        )
        drv.connect()
        _establish(drv, setup, resume, rezero)
        preflight(plan, setup, drv.machine)  # the board's own rates and accelerations
        drv.check_travel(_targets(plan, setup))
        if todo:
            run.go_clear(*_start(todo[0]))
        run.baseline()
        progress(len(done), total)
        what = getattr(run, plan.kind.item)  # run.touch or run.line
        for k, it in enumerate(todo):
            current = it.index
            run.step(what, it)
            progress(len(done) + k + 1, total)
            run.check_loss()
        current = None
        run.wait_samples(0.2, "closing")  # the last touch's samples are in flight still
        run.catch_up(time.monotonic())
        run.check_loss(final=True)
        writer.event("finished", sync=True, parser=rec.parser.stats)
    except (RigError, OSError) as err:
        stopped = err
    except BaseException as err:  # Ctrl-C: stop as cleanly, then let it through
        if hfile.exists():
            writer.event("stopped", sync=True, reason=repr(err), at=current)
        _lift(run, err)
        _close(rec, writer, motion, sensor)
        raise
    if stopped is not None:
        _lift(run, stopped)
        if hfile.exists():
            writer.event("stopped", sync=True, reason=str(stopped), at=current)
            try:  # the last touch's samples are in flight still
                run.wait_samples(0.2, "closing", patience=2.0)
            except RigError:
                pass
    _close(rec, writer, motion, sensor)
    if stopped is not None and not hfile.exists():
        raise ScanStopped(f"the scan did not start ({stopped}); nothing was recorded") from stopped
    if stopped is not None:
        n_done = len(ScanRecord(out).completed()) if hfile.exists() else 0
        where = f" at {plan.kind.item} {current}" if current is not None else ""
        raise ScanStopped(
            f"scan stopped{where} ({stopped}); {n_done} of {total} recorded in "
            f"{str(out)!r}: fix the cause, then run again with --resume"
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


def _establish(drv: MotionDriver, setup: RigSetup, resume: bool, rezero: bool) -> None:
    """Know where the finger is before anything moves: home, or the mark."""
    mode = setup.zero
    if mode == "auto":  # a printer's G28 drives z to its endstop, through a plate on
        # its bed: only a GRBL rig that has homing switches homes unasked
        mode = "home" if drv.homing_enabled and setup.dialect == "grbl" else "mark"
    if mode == "home":
        drv.home()  # GRBL takes $H in alarm (homing enabled starts in alarm)
        return
    if resume and not rezero:
        mx, my, mz = setup.mark
        raise PositionLost(
            "the board was reset when its port opened and it cannot home ($22=0): its "
            f"position is lost. Put the finger back at the mark ({mx:g}, {my:g}, {mz:g}) mm "
            "(fingerdesign jog), then resume with --rezero"
        )
    if setup.dialect == "grbl":
        drv.unlock()  # homing off: a board in alarm (a reset in motion) is unlocked
    drv.set_zero(*setup.mark)


def discard_scan(out) -> None:
    """Delete the scan recorded in ``out`` (its header, events and samples), holding
    its lock, so that a rerun scans afresh (the demo); other files are kept. A scan
    another process is writing is a RecordError naming it."""
    out = Path(out)
    if not (out / "scan.json").exists():
        return
    lock = ScanLock(out).acquire()
    try:
        for name in ("scan.json", "events.jsonl", "samples.bin"):
            (out / name).unlink(missing_ok=True)
    finally:
        lock.release()


def _discard_unstarted(out: Path) -> None:
    """A fresh scan that never got to write scan.json recorded nothing anyone can read
    (no plan, no sensor header to read its samples by): remove the files its writer
    opened, so that the next run starts afresh."""
    if not out.is_dir() or (out / "scan.json").exists():
        return
    for name in ("events.jsonl", "samples.bin"):
        (out / name).unlink(missing_ok=True)


def _start(item) -> tuple[float, float]:
    """Where a touch or a line begins (x, y), mm."""
    return (item.x, item.y) if hasattr(item, "ix") else (item.x0, item.y)


def _lift(run: _Run, err) -> None:
    """Best effort: lift the finger clear, unless the controller cannot move."""
    if isinstance(err, AlarmError | ConnectionLost) or run.drv.position is None:
        return
    try:
        run.drv.timeout = min(run.drv.timeout, 2.0)
        run.drv.move_to(z=run.plan.z_clear, feed=run.setup.feed)
    except (RigError, OSError):
        pass


def _close(rec, writer, motion, sensor) -> None:
    rec.stop()
    writer.close()
    for p in (motion, sensor):
        try:
            p.close()
        except OSError:
            pass
