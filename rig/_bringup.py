"""Bringing a rig up before any scan: jog the finger, find first contact, watch the sensor.

All through the same :class:`MotionDriver` and soft limits as a scan:

* :class:`Jogger` takes one command at a time (from a terminal, a script or a test):
  steps and moves inside the soft limits, feed hold and resume, jog cancel, unlock,
  homing where the board has it, and ``here X Y Z`` to say where the finger is. Until
  the position is known (a board that cannot home, just connected: opening its port
  reset it) only upward steps are taken: the soft limits cannot be checked against a
  position nobody knows, and up is away from the plate.
* :func:`probe_contact` finds ``z_contact`` the SI's way: from the mark, lower in small
  steps until the sensor's signal rises above its noise; first contact is the lowest
  position that gave no signal. It backs off to where it started and reports.
* :func:`monitor` reads the sensor stream for a while: rate, per-strip level and
  noise, dropped and corrupted frames.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._checks import MIN_FEED
from ._clock import clock_of
from ._errors import ConnectionLost, PlanError, RigError, RigTimeout
from ._files import atomic_write
from .motion._driver import MotionDriver
from .motion._setup import RigSetup
from .processing._process import adc_to_volts
from .sensor._stream import FrameParser

__all__ = [
    "Jogger",
    "SensorReader",
    "monitor",
    "probe_contact",
    "probe_to_mark",
    "write_z_contact",
]

_MAX_BLIND_STEP = 10.0  # mm: the largest upward step taken while the position is unknown
#: mm: the most the upward steps taken blind may add up to, until the position is known
#: again (enough to lift a finger clear of its plate; more, blind, could drive it into the
#: top of its travel: the soft limits cannot be checked)
_MAX_BLIND_RISE = 20.0
#: mm: the most ``here`` may move a work frame already known, in all over a session (a
#: correction after touching off the mark); more would let the frame walk: each move
#: within the soft limits of a frame declared again and again, the finger past them
#: (``here 0 0 20``, ``to 0 0 -0.6``, twice, took it 40 mm below the floor)
_MAX_REDECLARE = 1.0


class Jogger:
    """A jogging session on a connected driver (commands as text, answers as text).

    Commands: ``x+1`` / ``y-0.5`` / ``z+2`` (relative steps, mm), ``to X Y Z``,
    ``feed F`` (mm/min), ``hold``, ``resume``, ``cancel``, ``unlock``, ``home``,
    ``here X Y Z`` (the finger is at X Y Z: the work frame's zero is set from it),
    ``status``. Every move is checked against the soft limits first.

    Parameters
    ----------
    drv : MotionDriver
        Connected.
    feed : float, mm/min
        The feed of steps and moves until ``feed F`` says another.

    Examples
    --------
    >>> import rig
    >>> with rig.VirtualController(speedup=20, start=(0, 0, 1)) as board:
    ...     drv = rig.MotionDriver(rig.open_port(board.port, 115200), rig.SoftLimits())
    ...     _ = drv.connect()
    ...     drv.set_zero(0.0, 0.0, 1.0)
    ...     jog = rig.Jogger(drv)
    ...     jog.command("x+1")
    ...     jog.command("to 5 5 1")
    ...     drv.close()
    'at x 1.000 y 0.000 z 1.000 mm'
    'at x 5.000 y 5.000 z 1.000 mm'
    """

    def __init__(self, drv: MotionDriver, feed: float = 200.0) -> None:
        self.drv = drv
        self.feed = float(feed)
        self.blind = 0.0  #: mm stepped up since the position was last known
        self.moved_frame = 0.0  #: mm ``here`` moved a known frame by, in all (per axis, max)

    def command(self, text: str) -> str:
        """Run one command (see the class) and say what came of it.

        Parameters
        ----------
        text : str
            One command, as typed (``x+1``, ``to 5 5 1``, ``status``, ...).

        Returns
        -------
        str
            The answer, one line ("" for an empty command).
        """
        words = text.strip().split()
        if not words:
            return ""
        cmd, args = words[0].lower(), words[1:]
        m = re.fullmatch(r"([xyz])([+-]\d*\.?\d+)", cmd)
        if m:
            return self._step("xyz".index(m[1]), float(m[2]))
        if cmd == "status":
            s = self.drv.status()
            known = "known" if self.drv.position is not None else "UNKNOWN (say 'here X Y Z')"
            held = "; held: 'resume' goes on, 'cancel' drops what waits" if self.drv.held else ""
            state = f"{s.state}:{s.sub}" if s.sub is not None else s.state
            return f"{state} at x {s.x:.3f} y {s.y:.3f} z {s.z:.3f} mm; position {known}{held}"
        if cmd == "feed":
            f = _numbers(args, 1, "feed F", "mm/min")[0]
            top = max(self.drv.machine.max_rate)  # (what the board runs; GRBL clamps above)
            if not MIN_FEED <= f <= top:
                raise PlanError(
                    f"feed={f:g} mm/min must be in {MIN_FEED:g}..{top:g} mm/min (the board's "
                    "fastest axis runs no faster)"
                )
            self.feed = f
            return f"feed {f:g} mm/min"
        if cmd == "to":
            x, y, z = _numbers(args, 3, "to X Y Z")
            self.drv.move_to(x, y, z, feed=self.feed)
            return self._done()
        if cmd == "here":
            x, y, z = _numbers(args, 3, "here X Y Z")
            known = self.drv.position
            if known is not None:
                shift = max(abs(a - b) for a, b in zip((x, y, z), known, strict=True))
                if self.moved_frame + shift > _MAX_REDECLARE + 1e-9:
                    px, py, pz = known
                    raise PlanError(
                        f"jog: the finger is known to be at x {px:.3f} y {py:.3f} z {pz:.3f} "
                        f"mm; 'here {x:g} {y:g} {z:g}' would move the work frame by {shift:g} "
                        f"mm, and at most {_MAX_REDECLARE:g} mm in all is taken once it is "
                        "known (more would let moves walk past the soft limits); to set the "
                        "frame anew, start a new session, where the position is unknown"
                    )
                self.moved_frame += shift
            self.drv.set_zero(x, y, z)
            self.blind = 0.0
            return f"the finger is at x {x:g} y {y:g} z {z:g} mm; the soft limits apply"
        if cmd == "hold":
            self.drv.hold()
            return "held: no move runs until 'resume' ('cancel' stops and drops what waits)"
        if cmd == "resume":
            self.drv.resume()
            return "resumed"
        if cmd == "cancel":
            return f"cancelled: {self.drv.stop()}"
        if cmd == "unlock":
            self.drv.unlock()
            return "unlocked"
        if cmd == "home":
            self.drv.home()
            self.blind = self.moved_frame = 0.0
            return self._done()
        raise PlanError(f"jog: unknown command {text.strip()!r} (x+1, to X Y Z, here X Y Z, ...)")

    def _step(self, axis: int, d: float) -> str:
        drv = self.drv
        if drv.position is None:
            if axis != 2 or d <= 0 or d > _MAX_BLIND_STEP:
                raise PlanError(
                    "the position is unknown: only upward z steps of at most "
                    f"{_MAX_BLIND_STEP:g} mm are taken; say where the finger is ('here X Y Z') "
                    "or home first"
                )
            if self.blind + d > _MAX_BLIND_RISE + 1e-9:
                raise PlanError(
                    f"the position is unknown and {self.blind:g} mm were stepped up blind: "
                    f"at most {_MAX_BLIND_RISE:g} mm in all are taken; say where the finger "
                    "is ('here X Y Z') or home first"
                )
            # Relative, as the firmware jogs: the soft limits cannot be checked blind.
            drv.dialect.blind_step(drv, d, self.feed)
            self.blind += d
            return f"stepped up {d:g} mm (position unknown)"
        self.blind = 0.0  # (known again: a later loss has its own allowance)
        t = list(drv.position)
        t[axis] += d
        drv.move_to(*t, feed=self.feed)
        return self._done()

    def _done(self) -> str:
        s = self.drv.wait_idle()
        return f"at x {s.x:.3f} y {s.y:.3f} z {s.z:.3f} mm"


def _numbers(args, n: int, usage: str, unit: str = "mm") -> list[float]:
    try:
        vals = [float(v) for v in args]
    except ValueError as err:
        raise PlanError(f"jog: {usage} takes {n} number(s), not {' '.join(args)!r}") from err
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise PlanError(f"jog: {usage} takes {n} finite number(s) ({unit})")
    return vals


class SensorReader:
    """Frames from the sensor port as they come (after the sketch's header).

    Parameters
    ----------
    port : serial.Serial
        The sensor's port, open (:func:`rig.open_port`).
    strips : int, optional
        How many strips a frame carries; None: from the sketch's header.
    clock : WallClock or rig.sim.SimClock, optional
        The clock its waits are judged on; default the port's (:func:`rig.clock_of`).

    Examples
    --------
    >>> import numpy as np, rig
    >>> field = lambda x, y, depth: np.zeros((len(x), 3))
    >>> with rig.VirtualController(speedup=20, sensor=rig.VirtualSensor(field)) as board:
    ...     reader = rig.SensorReader(rig.open_port(board.sensor.port, 500000))
    ...     counts = reader.read(0.5)
    ...     reader.port.close()
    >>> counts.shape[1], bool(counts.shape[0] >= 250)
    (3, True)
    """

    def __init__(self, port, strips: int | None = None, clock=None) -> None:
        self.port = port
        self.parser = FrameParser(strips)
        #: the port's clock (:func:`rig.clock_of`): a virtual sensor's, on simulated time
        self.clock = clock if clock is not None else clock_of(port)
        self.clock.attach(port)

    def discard(self) -> int:
        """Drop the frames that wait (sampled before now: in flight during a move).

        Read and parsed (the counts of lost frames stay right), not kept.

        Returns
        -------
        int
            How many frames were discarded.
        """
        try:
            data = self.clock.waiting(self.port)
        except OSError as err:
            raise ConnectionLost(f"the sensor's connection was lost: {err}") from err
        return len(self.parser.feed(data))

    def read(self, seconds: float, min_frames: int = 1, patience: float = 5.0) -> np.ndarray:
        """ADC counts (n, strips) of the frames read over ``seconds`` of the sensor's clock.

        Parameters
        ----------
        seconds : float, s
            How long a stream to read, at the sketch's rate.
        min_frames : int
            At least this many frames.
        patience : float, s
            How long (of the port's clock) to wait for them, or four times ``seconds`` if
            longer; then RigTimeout.

        Returns
        -------
        ndarray of shape (n, strips)
            ADC counts, one row a frame.
        """
        got = []
        deadline = self.clock.now() + max(patience, 4 * seconds)
        start_t = None
        while True:
            try:
                data = self.clock.read(self.port, deadline)
            except OSError as err:
                raise ConnectionLost(f"the sensor's connection was lost: {err}") from err
            for f in self.parser.feed(data):
                if start_t is None:
                    start_t = f.t_us
                got.append(f.adc)
            if got and start_t is not None and self.parser.rate_hz:
                if len(got) >= max(min_frames, seconds * self.parser.rate_hz):
                    return np.asarray(got, dtype=float)
            if self.clock.now() >= deadline:
                raise RigTimeout(f"the sensor sent {len(got)} frames in time (no stream?)")


@dataclass(frozen=True)
class Probe:
    z_contact: float  #: mm, the lowest z that gave no signal
    z_signal: float  #: mm, the first z that did
    noise: np.ndarray  #: per strip, V (one sigma of the baseline)
    rise: np.ndarray  #: per strip, V (the signal at z_signal over the baseline)
    steps: int


def probe_contact(
    drv: MotionDriver,
    sensor: SensorReader,
    start: tuple[float, float, float],
    step: float = 0.02,
    feed: float = 100.0,
    settle_s: float = 0.2,
    k: float = 6.0,
    log=lambda msg: None,
    back_to=None,
) -> Probe:
    """Find first contact: lower the finger from ``start`` in ``step`` mm steps.

    The finger goes down until the sensor's signal rises above the baseline's (any
    strip), never below the soft limits' floor; then it returns: up first, over, then
    down. The SI's first contact: the lowest position at which the sensor gave no signal.
    An interrupt (Ctrl-C) moves nothing more: the driver's way out stops the axes.

    Parameters
    ----------
    drv : MotionDriver
        Connected, its position known.
    sensor : SensorReader
    start : (float, float, float), mm
        A position known, x, y, z: where the baseline is read and the steps begin.
    step : float, mm
        In 0.001..1 mm.
    feed : float, mm/min
    settle_s : float, s
        The signal at each step is its mean over this long (the baseline's, over twice
        this long).
    k : float
        Contact: the signal rises more than ``k`` standard errors above the baseline's.
    log : callable
        Takes one line per step (z and each strip's rise, mV).
    back_to : (float, float, float), mm, optional
        Where the finger returns once contact is found; default ``start`` (where it
        returns after an error).

    Returns
    -------
    Probe
        ``z_contact`` (mm, the lowest z that gave no signal), ``z_signal`` (mm, the first
        z that did), ``noise`` and ``rise`` (per strip, V: the baseline's one sigma, the
        signal at ``z_signal`` over the baseline) and ``steps``.

    Examples
    --------
    A plate whose strain begins 0.1 mm above z = 0, probed in 0.05 mm steps:

    >>> import numpy as np, rig
    >>> def field(x, y, depth):  # depth below z = 0; it stretches from 0.1 mm above
    ...     return 0.02 * np.clip(np.asarray(depth) + 0.1, 0, None)[:, None] * np.ones((1, 3))
    >>> with rig.VirtualController(speedup=20, sensor=rig.VirtualSensor(field),
    ...                            start=(0, 0, 1)) as board:
    ...     sensor = rig.SensorReader(rig.open_port(board.sensor.port, 500000))
    ...     drv = rig.MotionDriver(rig.open_port(board.port, 115200), rig.SoftLimits(z_floor=-1))
    ...     _ = drv.connect()
    ...     drv.set_zero(0.0, 0.0, 1.0)
    ...     probe = rig.probe_contact(drv, sensor, (0.0, 0.0, 1.0), step=0.05)
    ...     drv.close(); sensor.port.close()
    >>> probe.z_contact, probe.z_signal  # the lowest z without signal, the first with
    (0.1, 0.05)
    """
    if not (isinstance(step, int | float) and 0.001 <= step <= 1.0):
        raise PlanError(f"step={step!r} mm must be a number in 0.001..1 mm")
    x, y, z0 = start
    drv.move_to(x, y, z0, feed=feed)
    drv.wait_idle()
    drv.clock.sleep(0.05)
    sensor.discard()  # what was sampled on the way there
    base = adc_to_volts(sensor.read(settle_s * 2, min_frames=20))
    mean, sigma = base.mean(axis=0), np.maximum(base.std(axis=0), 1e-4)
    floor = drv.limits.z_floor
    z, n = z0, 0
    try:
        while True:
            nz = round(z - step, 6)
            if nz < floor:
                raise RigError(
                    f"no contact down to the soft limits' floor z={floor:g} mm: is the plate "
                    "under the finger? (lower rig.z_contact's guess, or move the mark)"
                )
            drv.move_to(x, y, nz, feed=feed)
            drv.wait_idle()
            n += 1
            sensor.discard()  # what was in flight during the move
            got = adc_to_volts(sensor.read(settle_s, min_frames=10))
            rise = np.abs(got.mean(axis=0) - mean)
            log(f"z {nz:.3f} mm: {', '.join(f'{r * 1e3:.1f}' for r in rise)} mV")
            # the mean of n frames against the baseline's: noise sigma * sqrt(1/n + 1/m)
            if (rise > k * sigma * math.sqrt(1 / len(got) + 1 / len(base))).any():
                found = Probe(z, nz, sigma, rise, n)
                break
            z = nz
    except RigError:  # up and away where it can (an interrupt moves nothing: it stops)
        with contextlib.suppress(RigError, OSError):
            _back(drv, start, feed)
        raise
    _back(drv, start if back_to is None else back_to, feed)
    return found


def _back(drv: MotionDriver, to, feed: float) -> None:
    """Up to ``to``'s height where the finger is, then over to it (never down first)."""
    if drv.position is None:
        return
    x, y, z = to
    if drv.position[2] < z:
        drv.move_to(z=z, feed=feed)
    if drv.position[:2] != (x, y):
        drv.move_to(x, y, feed=feed)
    if drv.position[2] != z:
        drv.move_to(z=z, feed=feed)
    drv.wait_idle()


def probe_to_mark(
    drv: MotionDriver,
    sensor: SensorReader,
    setup,
    at,
    step: float = 0.02,
    rig_file=None,
    log=lambda msg: None,
) -> dict:
    r"""The ``probe`` command: first contact at ``at`` (x, y), the finger left at the mark.

    From the rig's mark (``setup.mark``, where the finger's position was established),
    :func:`probe_contact` at ``at``; then the finger goes back to the mark. With
    ``rig_file``, ``z_contact`` is written into it first (:func:`write_z_contact`), and
    the finger goes to the mark the file now defines (its default mark follows
    ``z_contact``): where the next scan takes its zero, so that its touches are as deep
    below the measured contact as the plan says (the finger is moved there before the new
    file replaces the old).

    Parameters
    ----------
    drv : MotionDriver
        Connected, its position established (:func:`rig.establish_position`).
    sensor : SensorReader
    setup : RigSetup
        Its ``mark`` (and its height) and ``z_contact`` (the guess replaced).
    at : (float, float), mm
        Where contact is probed, x, y.
    step : float, mm
        The probe's step (:func:`probe_contact`).
    rig_file : str or path-like, optional
        The rig file ``z_contact`` is written into.
    log : callable
        Takes one line per step.

    Returns
    -------
    dict
        The figures the command prints: ``z_contact_mm``, ``first_signal_mm``, ``at_mm``,
        ``noise_mv`` (per strip), ``steps``, ``mark_mm`` (where the finger was left) and,
        with ``rig_file``, ``written``.

    Examples
    --------
    A plate whose first contact is at z = 0.1 mm (a rig file that guessed 0.3):

    >>> import numpy as np, pathlib, tempfile, rig
    >>> def field(x, y, depth):
    ...     return 0.02 * np.clip(np.asarray(depth) + 0.1, 0, None)[:, None] * np.ones((1, 3))
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "rig.toml"
    >>> _ = path.write_text("[rig]\nz_contact = 0.3\n")
    >>> setup = rig.RigSetup.from_toml(path)
    >>> with rig.VirtualController(sensor=rig.VirtualSensor(field), start=setup.mark) as board:
    ...     sensor = rig.SensorReader(rig.open_port(board.sensor.port, 500000))
    ...     with rig.MotionDriver(rig.open_port(board.port, 115200), setup.limits) as drv:
    ...         _ = drv.connect()
    ...         rig.establish_position(drv, setup)
    ...         out = rig.probe_to_mark(drv, sensor, setup, (2, 2), step=0.05, rig_file=path)
    ...         here = drv.position
    >>> out["z_contact_mm"], out["mark_mm"], here  # the finger at the new mark (0.1 + 1)
    (0.1, [0.0, 0.0, 1.1], (0.0, 0.0, 1.1))
    """
    if rig_file is not None:
        write_z_contact(rig_file, setup.z_contact, check_only=True)  # before anything moves
    x, y = (float(v) for v in at)
    res = probe_contact(drv, sensor, (x, y, setup.mark[2]), step=step, log=log,
                        back_to=setup.mark)  # fmt: skip
    out = {
        "z_contact_mm": round(res.z_contact, 4),
        "first_signal_mm": round(res.z_signal, 4),
        "at_mm": [x, y],
        "noise_mv": [round(float(v) * 1e3, 2) for v in res.noise],
        "steps": res.steps,
    }
    mark = setup.mark
    if rig_file is not None:

        def to_the_new_mark(tmp: Path) -> None:  # moved there first, then the file renamed
            nonlocal mark
            mark = RigSetup.from_toml(tmp).mark
            _back(drv, mark, 100.0)

        write_z_contact(rig_file, res.z_contact, before=to_the_new_mark)
        out["written"] = str(rig_file)
    out["mark_mm"] = [round(float(v), 4) for v in mark]
    return out


def write_z_contact(path, z: float, check_only: bool = False, before=None) -> None:
    r"""Set ``z_contact`` in a rig file's ``[rig]`` table.

    The rest of the file is kept (its comments too, and its permissions); written to a
    temporary file and renamed. A read-only file (or one in a directory that cannot take
    the new file) is refused, naming it.

    Parameters
    ----------
    path : str or path-like
        The rig file (made, with a ``[rig]`` table, if there is none).
    z : float, mm
        Written with four decimals.
    check_only : bool
        Only the check that the file can be written; nothing written.
    before : callable, optional
        Called with the new file (a Path) written beside the old, before the rename (a
        probe moves the finger to the new file's mark there: if that fails, the old file
        stays).

    Examples
    --------
    >>> import pathlib, tempfile, rig
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "rig.toml"
    >>> _ = path.write_text("# my bench\n[rig]\nfeed = 300.0\n")
    >>> rig.write_z_contact(path, -1.25)
    >>> print(path.read_text().strip())
    # my bench
    [rig]
    z_contact = -1.2500
    feed = 300.0
    """
    p = Path(path)
    if p.exists() and not (p.stat().st_mode & 0o200 and os.access(p, os.W_OK)):
        # (its owner's write bit, which root's access() would ignore: a file made read-only
        # says so to everyone)
        raise PlanError(f"--rig {str(p)!r} is read-only: z_contact is not written into it")
    if not os.access(p.parent if str(p.parent) else ".", os.W_OK):
        raise PlanError(f"--rig {str(p)!r}: its directory cannot be written")
    if check_only:
        return
    text = p.read_text(encoding="utf-8") if p.exists() else "[rig]\n"
    pat = re.compile(r"(?m)^(\s*z_contact\s*=\s*)([-+0-9.eE]+)")
    if pat.search(text):
        text = pat.sub(lambda m: f"{m[1]}{z:.4f}", text, count=1)
    elif re.search(r"(?m)^\[rig\]\s*$", text):
        text = re.sub(r"(?m)^\[rig\]\s*$", f"[rig]\nz_contact = {z:.4f}", text, count=1)
    else:
        text = f"[rig]\nz_contact = {z:.4f}\n" + text
    atomic_write(p, text.encode("utf-8"), before)


def monitor(sensor: SensorReader, seconds: float) -> dict:
    """Read the stream for ``seconds`` (the sensor's clock).

    Parameters
    ----------
    sensor : SensorReader
    seconds : float, s

    Returns
    -------
    dict
        ``rate_hz``, ``strips``, ``frames`` (read), ``level_v`` (per strip, V),
        ``noise_mv`` (per strip, one sigma, mV), ``dropped`` and ``corrupted`` (frames,
        since the reader began).

    Examples
    --------
    >>> import numpy as np, rig
    >>> field = lambda x, y, depth: np.zeros((len(x), 3))
    >>> with rig.VirtualController(speedup=20, sensor=rig.VirtualSensor(field)) as board:
    ...     m = rig.monitor(rig.SensorReader(rig.open_port(board.sensor.port, 500000)), 1.0)
    >>> m["rate_hz"], m["strips"], m["dropped"], [round(v, 1) for v in m["level_v"]]
    (500, 3, 0, [2.4, 2.5, 2.6])
    """
    counts = sensor.read(seconds, min_frames=2)
    v = adc_to_volts(counts)
    st = sensor.parser.stats
    return {
        "rate_hz": sensor.parser.rate_hz,
        "strips": int(v.shape[1]),
        "frames": int(v.shape[0]),
        "level_v": [round(float(a), 4) for a in v.mean(axis=0)],
        "noise_mv": [round(float(a) * 1e3, 2) for a in v.std(axis=0)],
        "dropped": int(st["dropped"]),
        "corrupted": int(st["corrupted"]),
    }
