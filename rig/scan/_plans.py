"""Scan plans: the seed's discrete grid of touches and its continuous raster.

A plan is pure data: where the finger goes and in what order, in machine mm. Every
target of a plan is known before the first move, so the soft limits check the whole
plan up front (``SoftLimits.check_plan(plan.points())``).
"""

from __future__ import annotations

import math
import reprlib
from dataclasses import asdict, dataclass, fields
from typing import ClassVar

import numpy as np

from .._checks import _finite, _several
from .._errors import PlanError, RecordError
from .._kinematics import Machine, path_time
from ._kinds import ScanKind, register_scan_kind

__all__ = [
    "ContinuousPlan",
    "DiscretePlan",
    "Grid",
    "Line",
    "ScanKind",
    "Touch",
    "plan_dict",
    "plan_from_dict",
]


@dataclass(frozen=True)
class Grid:
    """Where a scan's pixels lie, whatever its kind.

    Row iy is y up.

    Parameters
    ----------
    origin : (float, float), mm
        The first pixel centre, x, y.
    pitch : float, mm
        Between pixel centres, in x and in y.
    nx, ny : int
        Pixel centres per row, rows.

    Examples
    --------
    >>> import rig
    >>> g = rig.Grid(origin=(2.0, 3.0), pitch=0.5, nx=4, ny=2)
    >>> g.extent  # (x0, x1, y0, y1) of the pixel centres, mm
    (2.0, 3.5, 3.0, 3.5)
    """

    origin: tuple[float, float]
    pitch: float
    nx: int
    ny: int

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x0, x1, y0, y1) of the pixel centres, mm."""
        (x0, y0), h = self.origin, self.pitch
        return (x0, x0 + (self.nx - 1) * h, y0, y0 + (self.ny - 1) * h)


#: Bounds checked before any work: a plan nobody could run is a typo.
MIN_PITCH = 0.01  #: mm: closer touches are one spot to any stepper rig (GRBL: 250 steps/mm)
MAX_COUNT = 10_000  #: touches per row, rows, lines
MAX_TOUCHES = 100_000  #: touches in one plan (the seed's: 1650; this is days of scanning)
#: mm: the farthest a plan reaches from the work frame's zero, in any axis (ten metres:
#: no rig's travel comes near it; a recording's plan of pitch 1e308 was taken, and its
#: images' axes overflowed)
MAX_EXTENT = 10_000.0
MAX_WAIT_S = 3600.0  #: s: the longest dwell or touch period (the seed's: 0.5 s and 14 s)


def _pos(name: str, v: float, unit: str = "mm") -> float:
    v = _finite(name, v, unit)
    if v <= 0:
        raise PlanError(f"{name}={v:g} {unit} must be finite and > 0")
    return v


def _count(name: str, v, limit: int = MAX_COUNT) -> int:
    if isinstance(v, bool) or not isinstance(v, int | float) or int(v) != v or v < 1:
        raise PlanError(f"{name}={reprlib.repr(v)} must be a whole number >= 1")
    if v > limit:
        raise PlanError(f"{name}={reprlib.repr(int(v))} is more than the limit of {limit}")
    return int(v)


def _within(name: str, v: float, size: bool = False) -> None:
    if abs(v) > MAX_EXTENT:
        limit = f"at most {MAX_EXTENT:g}" if size else f"within +/-{MAX_EXTENT:g}"
        raise PlanError(f"{name}={v:g} mm must be {limit} mm")


def _reach(plan) -> None:
    """The plan's far corner within :data:`MAX_EXTENT` (after its counts are checked)."""
    g = plan.grid
    _within("origin[0] + pitch * (nx - 1)", g.origin[0] + g.pitch * (g.nx - 1))
    _within("origin[1] + pitch * (ny - 1)", g.origin[1] + g.pitch * (g.ny - 1))


class _Heights:
    """What both plans share: the heights of a touch and the checks of their common fields."""

    z_contact: float
    touch_depth: float
    clearance: float

    @property
    def z_touch(self) -> float:
        """Z of the finger while touching: ``touch_depth`` below first contact, mm."""
        return self.z_contact - self.touch_depth

    @property
    def z_clear(self) -> float:
        """Z between touches or lines: ``clearance`` above first contact, mm."""
        return self.z_contact + self.clearance

    def to_dict(self) -> dict:
        """The plan as scan.json holds it (:func:`plan_dict`).

        Returns
        -------
        dict
        """
        return plan_dict(self)

    @classmethod
    def from_dict(cls, d: dict):
        """The plan a scan.json holds (:func:`plan_from_dict`), of this class.

        Parameters
        ----------
        d : dict
            The plan's table, its ``kind`` named.

        Returns
        -------
        DiscretePlan or ContinuousPlan
            Of this class, else a PlanError.
        """
        plan = plan_from_dict(d)
        if not isinstance(plan, cls):
            raise PlanError(f"plan.kind={plan.kind.value!r} is not a {cls.__name__}")
        return plan

    def _check(self) -> None:
        object.__setattr__(self, "origin", _several("origin", self.origin, "(x, y)"))
        _finite("z_contact", self.z_contact, "mm")
        for name in ("pitch", "touch_depth", "clearance"):
            object.__setattr__(self, name, _pos(name, getattr(self, name)))
        ox, oy = self.origin
        for name, v in (("origin[0]", ox), ("origin[1]", oy), ("z_contact", self.z_contact)):
            _within(name, v)
        for name in ("pitch", "touch_depth", "clearance"):
            _within(name, getattr(self, name), size=True)
        if self.pitch < MIN_PITCH:
            raise PlanError(
                f"pitch={self.pitch:g} mm is below {MIN_PITCH:g} mm: the touches would be one spot"
            )
        object.__setattr__(self, "feed", _pos("feed", self.feed, "mm/min"))


@dataclass(frozen=True)
class Touch:
    """One touch of a discrete plan: its order, its pixel and where it is (mm).

    Parameters
    ----------
    index : int
        Order in the scan.
    ix, iy : int
        Pixel column (x) and row (y).
    x, y : float, mm
        Where it is.

    Examples
    --------
    >>> import rig
    >>> t = rig.DiscretePlan(origin=(2.0, 3.0), nx=4, ny=2).touches()[5]
    >>> t, t.start
    (Touch(index=5, ix=1, iy=1, x=2.5, y=3.5), (2.5, 3.5))
    """

    index: int  #: order in the scan
    ix: int  #: pixel column (x)
    iy: int  #: pixel row (y)
    x: float  #: mm
    y: float  #: mm

    @property
    def start(self) -> tuple[float, float]:
        """Where the finger goes first, above the plate (x, y), mm."""
        return (self.x, self.y)


@dataclass(frozen=True)
class DiscretePlan(_Heights):
    """The seed's discrete scan: touch, dwell, retract, step (0.5 mm grid, 66 x 25).

    Each touch goes below first contact, dwells, and retracts above it. Rows run along x
    (``nx`` touches), then the next row in y, as in the seed.

    Parameters
    ----------
    origin : (float, float), mm
        The first touch, x, y.
    pitch : float, mm
        Between touches, in x and in y (at least 0.01 mm).
    nx, ny : int
        Touches per row, rows.
    z_contact : float, mm
        The z at which the finger first touches the plate.
    touch_depth : float, mm
        How far below ``z_contact`` each touch goes.
    clearance : float, mm
        How far above ``z_contact`` the finger retracts between touches.
    dwell : float, s
        How long each touch stays down.
    feed : float, mm/min
        Every move's (stock GRBL's maximum rate).
    period : float, s
        From one touch's start to the next's (the seed's sketch waits out 14 s, so that
        the sensor relaxes before the next touch); a touch that takes longer goes on at
        once, and 0 never waits.

    Examples
    --------
    >>> import rig
    >>> plan = rig.DiscretePlan(origin=(2.0, 3.0), nx=4, ny=2, period=0.0)
    >>> plan.count, plan.z_touch, plan.z_clear, plan.grid.extent
    (8, -0.5, 1.0, (2.0, 3.5, 3.0, 3.5))
    >>> round(float(plan.duration()), 1)  # s, on stock GRBL's accelerations
    19.9
    """

    origin: tuple[float, float] = (0.0, 0.0)
    pitch: float = 0.5
    nx: int = 66
    ny: int = 25
    z_contact: float = 0.0
    touch_depth: float = 0.5
    clearance: float = 1.0
    dwell: float = 0.5  #: s
    feed: float = 500.0  #: mm/min (stock GRBL's maximum rate)
    period: float = 14.0  #: s, from one touch's start to the next's

    def __post_init__(self) -> None:
        self._check()
        object.__setattr__(self, "nx", _count("nx", self.nx))
        object.__setattr__(self, "ny", _count("ny", self.ny))
        if self.nx * self.ny > MAX_TOUCHES:
            raise PlanError(
                f"nx * ny = {self.nx * self.ny} touches is more than the limit of {MAX_TOUCHES}"
            )
        _reach(self)
        for name in ("dwell", "period"):
            v = getattr(self, name)
            if not (
                isinstance(v, int | float)
                and not isinstance(v, bool)
                and math.isfinite(v)
                and 0 <= v <= MAX_WAIT_S
            ):
                raise PlanError(f"{name}={v!r} s must be a number in 0..{MAX_WAIT_S:g} s")

    def touches(self) -> list[Touch]:
        """The touches, in the order the scan makes them (rows along x, then y).

        Returns
        -------
        list of Touch
        """
        ox, oy = self.origin
        return [
            Touch(iy * self.nx + ix, ix, iy, ox + ix * self.pitch, oy + iy * self.pitch)
            for iy in range(self.ny)
            for ix in range(self.nx)
        ]

    kind: ClassVar[ScanKind]  #: :data:`ScanKind.DISCRETE`

    @property
    def count(self) -> int:
        """How many touches."""
        return self.nx * self.ny

    def items(self) -> list[Touch]:
        """What the scan does one at a time: its touches.

        Returns
        -------
        list of Touch
        """
        return self.touches()

    @property
    def grid(self) -> Grid:
        """The image's pixels: one per touch."""
        return Grid(tuple(self.origin), self.pitch, self.nx, self.ny)

    def duration(self, machine: Machine | None = None, start=None) -> float:
        """How long the scan takes on a board of ``machine``'s settings, s.

        Stock GRBL by default: every move accelerating and capped per axis as the board
        runs it (:mod:`rig._kinematics`), the dwells, and each touch's period where it is
        the longer.

        Parameters
        ----------
        machine : Machine, optional
            The board's kinematic settings; default stock GRBL's.
        start : (float, float, float), mm, optional
            Where the finger is before the first touch; default above the first touch.

        Returns
        -------
        float, s
        """
        m = machine or Machine()
        touches = self.touches()
        if not touches:
            return 0.0
        pos = np.array(start if start is not None else (touches[0].x, touches[0].y, self.z_clear))
        total = 0.0
        for t in touches:
            travel = [
                ((pos[0], pos[1], self.z_clear), self.feed),
                ((t.x, t.y, self.z_clear), self.feed),
            ]
            total += path_time(m, pos, travel)
            down = path_time(m, (t.x, t.y, self.z_clear), [((t.x, t.y, self.z_touch), self.feed)])
            up = path_time(m, (t.x, t.y, self.z_touch), [((t.x, t.y, self.z_clear), self.feed)])
            total += max(self.period, down + self.dwell + up)
            pos = np.array((t.x, t.y, self.z_clear))
        return total

    def points(self) -> np.ndarray:
        """Every target of the plan (n x 3, mm), in order.

        Returns
        -------
        ndarray of shape (3 * count, 3), mm
            Per touch: above it, down, up again.
        """
        t = self.touches()
        xy = np.array([(p.x, p.y) for p in t])
        z = np.array([self.z_clear, self.z_touch, self.z_clear])
        pts = np.repeat(xy, 3, axis=0)
        return np.column_stack([pts, np.tile(z, len(t))])


@dataclass(frozen=True)
class Line:
    """One line of a continuous plan: its order, its y and its sweep (mm).

    Parameters
    ----------
    index : int
        Order in the scan (= iy).
    y : float, mm
    x0 : float, mm
        Start of the forward sweep.
    x1 : float, mm
        Its end (the backward sweep returns to x0).

    Examples
    --------
    >>> import rig
    >>> ln = rig.ContinuousPlan(length=5.0, lines_count=3).lines()[1]
    >>> ln, ln.start
    (Line(index=1, y=0.5, x0=0.0, x1=5.0), (0.0, 0.5))
    """

    index: int  #: = iy
    y: float  #: mm
    x0: float  #: start of the forward sweep, mm
    x1: float  #: its end (the backward sweep returns to x0), mm

    @property
    def start(self) -> tuple[float, float]:
        """Where the finger goes first, above the plate (x, y), mm."""
        return (self.x0, self.y)


@dataclass(frozen=True)
class ContinuousPlan(_Heights):
    """The seed's continuous raster: 33 mm sweeps forward and back, 0.5 mm apart in y.

    The finger stays below first contact during each line's sweeps and lifts above it
    between lines.

    Parameters
    ----------
    origin : (float, float), mm
        The first line's start, x, y.
    length : float, mm
        Each sweep's, along x.
    pitch : float, mm
        Between lines in y, and between pixels along a line (at least 0.01 mm).
    lines_count : int
        How many lines.
    z_contact : float, mm
        The z at which the finger first touches the plate.
    touch_depth : float, mm
        How far below ``z_contact`` the finger sweeps.
    clearance : float, mm
        How far above ``z_contact`` it lifts between lines.
    feed : float, mm/min
        The sweep speed (the seed: 33 mm in 50 s, about 40 mm/min).

    Examples
    --------
    >>> import rig
    >>> plan = rig.ContinuousPlan(length=5.0, lines_count=3)
    >>> plan.count, plan.grid
    (3, Grid(origin=(0.0, 0.0), pitch=0.5, nx=11, ny=3))
    """

    origin: tuple[float, float] = (0.0, 0.0)
    length: float = 33.0
    pitch: float = 0.5
    lines_count: int = 25
    z_contact: float = 0.0
    touch_depth: float = 0.5
    clearance: float = 1.0
    feed: float = 39.6

    def __post_init__(self) -> None:
        self._check()
        object.__setattr__(self, "length", _pos("length", self.length))
        object.__setattr__(self, "lines_count", _count("lines_count", self.lines_count))
        _within("length", self.length, size=True)
        _reach(self)

    def lines(self) -> list[Line]:
        """The lines, in the order the scan sweeps them (y up).

        Returns
        -------
        list of Line
        """
        ox, oy = self.origin
        return [Line(k, oy + k * self.pitch, ox, ox + self.length) for k in range(self.lines_count)]

    kind: ClassVar[ScanKind]  #: :data:`ScanKind.CONTINUOUS`

    @property
    def count(self) -> int:
        """How many lines."""
        return self.lines_count

    def items(self) -> list[Line]:
        """What the scan does one at a time: its lines.

        Returns
        -------
        list of Line
        """
        return self.lines()

    @property
    def grid(self) -> Grid:
        """The image's pixels: ``pitch`` apart along each line, one row per line."""
        nx = round(self.length / self.pitch) + 1
        return Grid(tuple(self.origin), self.pitch, nx, self.lines_count)

    def duration(self, machine: Machine | None = None, travel_feed: float = 500.0, start=None):
        """How long the scan takes on a board of ``machine``'s settings, s.

        Stock GRBL by default: the sweeps at ``feed``, the rest at ``travel_feed``,
        every move accelerating and capped per axis as the board runs it.

        Parameters
        ----------
        machine : Machine, optional
            The board's kinematic settings; default stock GRBL's.
        travel_feed : float, mm/min
            The feed of every move but the sweeps.
        start : (float, float, float), mm, optional
            Where the finger is before the first line; default above the first line's
            start.

        Returns
        -------
        float, s
        """
        m = machine or Machine()
        vt = _pos("travel_feed", travel_feed, "mm/min")
        lines = self.lines()
        pos = np.array(start if start is not None else (lines[0].x0, lines[0].y, self.z_clear))
        total = 0.0
        for ln in lines:
            total += path_time(m, pos, [((pos[0], pos[1], self.z_clear), vt),
                                        ((ln.x0, ln.y, self.z_clear), vt)])  # fmt: skip
            a = (ln.x0, ln.y, self.z_clear)
            b = (ln.x0, ln.y, self.z_touch)
            c = (ln.x1, ln.y, self.z_touch)
            total += path_time(m, a, [(b, vt)])
            total += path_time(m, b, [(c, self.feed)]) + path_time(m, c, [(b, self.feed)])
            total += path_time(m, b, [(a, vt)])
            pos = np.array(a)
        return total

    def points(self) -> np.ndarray:
        """Every target (n x 3, mm): per line, above the start, down, forward, back, up.

        Returns
        -------
        ndarray of shape (5 * count, 3), mm
        """
        out = []
        for ln in self.lines():
            out += [
                (ln.x0, ln.y, self.z_clear),
                (ln.x0, ln.y, self.z_touch),
                (ln.x1, ln.y, self.z_touch),
                (ln.x0, ln.y, self.z_touch),
                (ln.x0, ln.y, self.z_clear),
            ]
        return np.array(out)


class Discrete(ScanKind):
    """The SI's discrete scan: a grid of touches, a pixel each (:class:`DiscretePlan`)."""

    name, item, unit = "discrete", "touch", "touches"
    images = ("touch",)
    baselines = ("global", "per_touch", "history")
    event_bytes = 500  # its moves, start and done
    plan_type = DiscretePlan

    def run(self, run, item) -> None:
        """Descend on ``item`` (a :class:`Touch`), dwell, rise, and record its relaxation."""
        p = run.plan
        run.go_clear(item.x, item.y)
        run.event("touch_start", i=item.index, ix=item.ix, iy=item.iy)
        began = run.recorded() if p.period > 0 else 0
        run.move(z=p.z_touch)
        run.dwell(p.dwell)  # at the bottom for as long as the board times it
        run.move(z=p.z_clear)
        run.idle()
        if p.period > 0:  # the sensor relaxes, recorded, until the touch's period is out
            run.wait_samples(p.period, "relaxation", since=began)
        run.event("touch_done", sync=True, i=item.index)

    def plan_for(self, scan, setup, **common) -> DiscretePlan:
        """``scan.nx`` x ``scan.ny`` touches of ``scan.dwell`` and ``scan.period`` (s)."""
        return DiscretePlan(
            nx=scan.nx, ny=scan.ny, dwell=scan.dwell, period=scan.period, feed=setup.feed, **common
        )

    def check_events(self, rec, plan) -> None:
        """Every recorded touch lies on the plan's grid, as its events say.

        A scan.json edited after the scan (its nx changed) would re-grid the image.
        """
        where = str(rec.path / "events.jsonl")
        n = plan.nx * plan.ny
        for ev in rec.events:
            if ev["e"] != "touch_start":
                continue
            i = ev["i"]
            if i >= n or (ev["ix"], ev["iy"]) != (i % plan.nx, i // plan.nx):
                raise RecordError(
                    f"{where!r}: touch {i} at ix {ev['ix']}, iy {ev['iy']} is not on the "
                    f"plan's {plan.nx} x {plan.ny} grid in scan.json: the files disagree"
                )


class Continuous(ScanKind):
    """The SI's continuous scan: raster lines swept forward and back (:class:`ContinuousPlan`)."""

    name, item, unit = "continuous", "line", "lines"
    images = ("forward", "backward")
    event_bytes = 1000  # its moves, start and done, and its two sweeps'
    plan_type = ContinuousPlan

    def run(self, run, item) -> None:
        """Descend at ``item``'s start (a :class:`Line`), sweep it forward and back, rise."""
        p = run.plan
        run.go_clear(item.x0, item.y)
        run.event("line_start", i=item.index)
        run.move(z=p.z_touch)
        run.idle()
        for a, b, x in (("fwd_start", "fwd_done", item.x1), ("back_start", "back_done", item.x0)):
            run.event(a, i=item.index)
            run.move(x=x, feed=p.feed)
            run.idle()
            run.event(b, i=item.index)
        run.move(z=p.z_clear)
        run.idle()
        run.event("line_done", sync=True, i=item.index)

    def duration(self, plan, machine, setup) -> float:
        """The plan's time with ``setup.feed`` between lines (s)."""
        return plan.duration(machine, setup.feed)

    def plan_for(self, scan, setup, **common) -> ContinuousPlan:
        """``scan.ny`` lines of ``scan.nx`` pixels, swept at ``setup.sweep_feed``."""
        return ContinuousPlan(
            length=(scan.nx - 1) * scan.pitch,
            lines_count=scan.ny,
            feed=setup.sweep_feed,
            **common,
        )

    def check_events(self, rec, plan) -> None:
        """Every recorded line is one of the plan's."""
        where = str(rec.path / "events.jsonl")
        for ev in rec.events:
            if ev["e"] == "line_start" and ev["i"] >= plan.lines_count:
                raise RecordError(
                    f"{where!r}: line {ev['i']} is beyond the plan's {plan.lines_count} lines"
                )


DiscretePlan.kind = ScanKind.DISCRETE = register_scan_kind(Discrete())
ContinuousPlan.kind = ScanKind.CONTINUOUS = register_scan_kind(Continuous())


def plan_from_dict(d: dict):
    """The plan a scan.json holds (a PlanError says what is wrong with it).

    Parameters
    ----------
    d : dict
        The plan's table: its ``kind`` and its fields (``origin`` a list of two).

    Returns
    -------
    DiscretePlan or ContinuousPlan
        Of the ``kind`` named.

    Examples
    --------
    >>> import rig
    >>> rig.plan_from_dict({"kind": "discrete", "nx": 2, "ny": 1}).count
    2
    >>> rig.plan_from_dict({"kind": "spiral"})
    Traceback (most recent call last):
    ...
    rig._errors.PlanError: plan.kind='spiral' must be 'discrete' or 'continuous'
    """
    if not isinstance(d, dict):
        raise PlanError(f"plan: not a plan (a {type(d).__name__}, not a table)")
    cls = ScanKind.parse(d.get("kind"), "plan.kind").plan_type
    if cls is None:
        raise PlanError(f"plan.kind={d.get('kind')!r} has no plan class")
    kw = {k: v for k, v in d.items() if k != "kind"}
    known = {f.name for f in fields(cls)}
    if set(kw) - known:
        raise PlanError(f"plan: unknown key {sorted(set(kw) - known)[0]!r}")
    if "origin" in kw:
        o = kw["origin"]
        if not (isinstance(o, list | tuple) and len(o) == 2):
            raise PlanError(f"plan.origin={o!r} mm must be [x, y]")
        kw["origin"] = tuple(o)
    try:
        return cls(**kw)
    except TypeError as err:
        raise PlanError(f"plan: {err}") from err


def plan_dict(plan) -> dict:
    """A plan as scan.json holds it (plain JSON values, its ``kind`` named).

    Parameters
    ----------
    plan : DiscretePlan or ContinuousPlan

    Returns
    -------
    dict
        Its fields, ``origin`` a list, and ``kind``.

    Examples
    --------
    >>> import rig
    >>> d = rig.plan_dict(rig.DiscretePlan(nx=2, ny=1))
    >>> d["kind"], d["origin"], rig.plan_from_dict(d) == rig.DiscretePlan(nx=2, ny=1)
    ('discrete', [0.0, 0.0], True)
    """
    d = asdict(plan)
    d["origin"] = list(d["origin"])
    d["kind"] = plan.kind.value
    return d
