"""How a GRBL-like controller moves.

Trapezoidal blocks, limited per axis, blended at junctions.

Each move is a block along a straight line. Its top speed is the commanded feed (or,
for a rapid, the fastest the axes allow), capped so that no axis exceeds its maximum
rate (``$110-112``); its acceleration is the most every moving axis allows
(``$120-122``). At a junction the speed may not exceed what GRBL's junction deviation
(``$11``) allows for the turn, and every block must be able to stop at the end of the
queue. Speeds are planned by a backward and a forward pass over the queue, and each
block runs a trapezoid (accelerate, cruise, decelerate) or a triangle.

The same model estimates a plan's duration (:func:`path_time`) and moves the virtual
controller (:class:`Planner`), so an estimate made with a board's settings is what
that board (and the virtual one) takes.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ._grbl import DEFAULT_SETTINGS

__all__ = ["Block", "Machine", "Planner", "path_time", "trapezoid"]


@dataclass(frozen=True)
class Machine:
    """A controller's kinematic settings (GRBL 1.1's stock values by default).

    Parameters
    ----------
    max_rate : (float, float, float), mm/min
        Each axis's maximum rate, x, y, z (``$110-112``).
    accel : (float, float, float), mm/s^2
        Each axis's acceleration, x, y, z (``$120-122``).
    junction_deviation : float, mm
        GRBL's junction deviation (``$11``): how fast a turn is taken.

    Examples
    --------
    >>> import rig
    >>> m = rig.Machine()  # stock GRBL 1.1: 500 mm/min, 10 mm/s² per axis
    >>> m.max_rate, m.accel
    ((500.0, 500.0, 500.0), (10.0, 10.0, 10.0))
    >>> rig.Machine.from_settings({110: 300.0, 111: 300.0, 112: 200.0}).max_rate
    (300.0, 300.0, 200.0)
    """

    max_rate: tuple[float, float, float] = (500.0, 500.0, 500.0)  #: mm/min, $110-112
    accel: tuple[float, float, float] = (10.0, 10.0, 10.0)  #: mm/s^2, $120-122
    junction_deviation: float = 0.01  #: mm, $11

    @classmethod
    def from_settings(cls, settings: dict) -> Machine:
        """From a GRBL ``$$`` settings mapping (number -> value); missing ones stock.

        Parameters
        ----------
        settings : dict of int to float
            GRBL's settings by number (``$11``, ``$110-112``, ``$120-122`` are read).

        Returns
        -------
        Machine
        """
        s = {**DEFAULT_SETTINGS, **settings}
        return cls(
            (s[110], s[111], s[112]),
            (s[120], s[121], s[122]),
            s[11],
        )

    def along(self, unit: np.ndarray) -> tuple[float, float]:
        """The fastest speed (mm/s) and acceleration (mm/s^2) along a unit direction.

        Parameters
        ----------
        unit : array_like of shape (3,)
            A unit direction, x, y, z (not all zero).

        Returns
        -------
        speed : float, mm/s
            The least of the moving axes' rates over their share of the direction.
        accel : float, mm/s^2
            The same for the axes' accelerations.
        """
        u = np.abs(np.asarray(unit, dtype=float))
        moving = u > 1e-12
        v = min(self.max_rate[i] / 60.0 / u[i] for i in range(3) if moving[i])
        a = min(self.accel[i] / u[i] for i in range(3) if moving[i])
        return v, a

    def rate_cap(self, start, end) -> float:
        """The fastest feed (mm/min) the board runs the move from ``start`` to ``end`` at.

        Above it, it clamps the feed silently.

        Parameters
        ----------
        start, end : array_like of shape (3,), mm
            The move's ends, x, y, z.

        Returns
        -------
        float, mm/min
            ``inf`` for a move of no length.
        """
        d = np.asarray(end, dtype=float) - np.asarray(start, dtype=float)
        n = float(np.linalg.norm(d))
        if n == 0:
            return math.inf
        return self.along(d / n)[0] * 60.0


def trapezoid(length: float, v0: float, v1: float, vn: float, a: float):
    """The speed profile of one block: (t_accel, t_cruise, t_decel, v_peak), s.

    From ``v0`` to ``v1`` over ``length`` (mm) at most ``vn`` (mm/s), accelerating at
    ``a`` (mm/s^2); a block too short to reach ``vn`` peaks below it (a triangle).
    """
    if length <= 0:
        return 0.0, 0.0, 0.0, max(v0, v1)
    vp = math.sqrt(max((2.0 * a * length + v0 * v0 + v1 * v1) / 2.0, 0.0))
    if vp >= vn:
        d_acc = max(vn * vn - v0 * v0, 0.0) / (2.0 * a)
        d_dec = max(vn * vn - v1 * v1, 0.0) / (2.0 * a)
        cruise = max(length - d_acc - d_dec, 0.0) / vn
        return (vn - v0) / a if vn > v0 else 0.0, cruise, (vn - v1) / a if vn > v1 else 0.0, vn
    vp = max(vp, v0, v1)
    return (vp - v0) / a, 0.0, (vp - v1) / a, vp


def _distance(t: float, v0: float, vp: float, v1: float, a: float, ta: float, tc: float, td: float):
    """Distance travelled t s into a block of that profile, and the speed then."""
    if t <= ta:
        return v0 * t + 0.5 * a * t * t, v0 + a * t
    d = v0 * ta + 0.5 * a * ta * ta
    if t <= ta + tc:
        return d + vp * (t - ta), vp
    d += vp * tc
    s = min(t - ta - tc, td)
    return d + vp * s - 0.5 * a * s * s, vp - a * s


def _distances(
    t: np.ndarray, v0: float, vp: float, v1: float, a: float, ta: float, tc: float, td: float
) -> np.ndarray:
    """:func:`_distance`'s distances at an array of times (the same arithmetic, at once)."""
    t = np.asarray(t, dtype=float)
    d_a = v0 * ta + 0.5 * a * ta * ta
    s = np.minimum(t - ta - tc, td)
    return np.where(
        t <= ta,
        v0 * t + 0.5 * a * t * t,
        np.where(t <= ta + tc, d_a + vp * (t - ta), (d_a + vp * tc) + vp * s - 0.5 * a * s * s),
    )


class Block:
    """One straight move in the planner's queue (machine coordinates, mm, mm/s)."""

    __slots__ = (
        "a",
        "end",
        "entry",
        "exit",
        "feed",
        "jog",
        "junction",
        "length",
        "line",
        "rapid",
        "start",
        "unit",
        "vn",
    )

    def __init__(self, machine: Machine, start, end, feed: float | None, line=None, jog=False):
        self.start = np.asarray(start, dtype=float)
        self.end = np.asarray(end, dtype=float)
        d = self.end - self.start
        self.length = float(np.linalg.norm(d))
        self.unit = d / self.length if self.length > 0 else np.zeros(3)
        self.rapid = feed is None
        self.feed = feed
        self.line = line
        self.jog = jog
        self.junction = 0.0  #: the most the entry may be, from the turn from the last block
        self.entry = 0.0
        self.exit = 0.0
        self.set_rates(machine, 1.0)

    def set_rates(self, machine: Machine, override: float) -> None:
        v, a = machine.along(self.unit) if self.length > 0 else (0.0, 1.0)
        self.vn = v if self.rapid else min(self.feed * override / 60.0, v)
        self.a = a


def _junction(machine: Machine, prev: Block, nxt: Block) -> float:
    """GRBL's junction speed.

    The fastest a turn from ``prev`` to ``nxt`` is taken (mm/s), from its junction deviation
    (a circle of that deviation through the corner).
    """
    cos_t = -float(np.dot(prev.unit, nxt.unit))
    if cos_t > 0.999999:  # a reversal: stop
        return 0.0
    if cos_t < -0.999999:  # straight on
        return math.inf
    sin_half = math.sqrt(0.5 * (1.0 - cos_t))
    a = min(prev.a, nxt.a)
    return math.sqrt(a * machine.junction_deviation * sin_half / (1.0 - sin_half))


def _plan(blocks: list[Block], v_start: float | None) -> None:
    """Entry and exit speeds for a run of queued blocks.

    Never more than the junction and the blocks allow, every block able to stop by the end
    of the queue.
    """
    n = len(blocks)
    if n == 0:
        return
    nxt = 0.0
    for b in reversed(blocks):  # backward: able to decelerate to what follows
        b.exit = nxt
        b.entry = min(b.junction, b.vn, math.sqrt(nxt * nxt + 2.0 * b.a * b.length))
        nxt = b.entry
    prev = blocks[0].entry if v_start is None else v_start
    for k, b in enumerate(blocks):  # forward: able to accelerate from what comes before
        b.entry = min(b.entry, prev) if k else prev
        reach = math.sqrt(b.entry * b.entry + 2.0 * b.a * b.length)
        b.exit = min(b.exit, reach)
        if k + 1 < n:
            blocks[k + 1].entry = min(blocks[k + 1].entry, b.exit)
        prev = b.exit


def path_time(machine: Machine, start, moves, dwell_after=None) -> float:
    """Seconds to run ``moves`` from ``start``, every block queued ahead.

    ``moves``: ((target, feed mm/min or None for a rapid), ...); the lookahead spans the
    whole run. A dwell (``dwell_after[k]`` s after move k)
    empties the queue first, as GRBL's does.
    """
    t = 0.0
    pos = np.asarray(start, dtype=float)
    run: list[Block] = []

    def flush() -> float:
        if not run:
            return 0.0
        _plan(run, 0.0)
        total = 0.0
        for b in run:
            ta, tc, td, _ = trapezoid(b.length, b.entry, b.exit, b.vn, b.a)
            total += ta + tc + td
        run.clear()
        return total

    for k, (target, feed) in enumerate(moves):
        b = Block(machine, pos, target, feed)
        if b.length > 0:
            if run:
                b.junction = _junction(machine, run[-1], b)
            run.append(b)
        pos = b.end
        if dwell_after is not None and dwell_after.get(k, 0.0) > 0:
            t += flush() + dwell_after[k]
    return t + flush()


class Planner:
    """The virtual controller's motion: a queue of blocks run on a simulated clock.

    ``capacity`` blocks (GRBL on an Uno: 15) may wait; :meth:`push` refuses more.
    The running block's profile is worked out when it starts and again whenever the
    queue behind it changes (from where it is, at the speed it has), so streamed
    moves blend as queued ones do.
    """

    def __init__(self, machine: Machine, position, capacity: int = 15) -> None:
        self.machine = machine
        self.position = np.asarray(position, dtype=float).copy()
        self.capacity = capacity
        self.queue: deque[Block] = deque()
        self.current: Block | None = None
        self._t = 0.0  # time into the current profile
        self._s0 = 0.0  # distance along the block where the profile starts
        self._prof = (0.0, 0.0, 0.0, 0.0)
        self._v0 = 0.0
        self.speed = 0.0
        self.holding = False
        self.override = 1.0  # feed override (not rapids, not jogs)
        self.rapid_override = 1.0

    # -- queue ------------------------------------------------------------------------
    @property
    def full(self) -> bool:
        return len(self.queue) >= self.capacity

    @property
    def idle(self) -> bool:
        return self.current is None and not self.queue

    def end_position(self) -> np.ndarray:
        if self.queue:
            return self.queue[-1].end
        if self.current is not None:
            return self.current.end
        return self.position

    def push(self, target, feed: float | None, line=None, jog: bool = False) -> bool:
        if self.full:
            return False
        b = Block(self.machine, self.end_position(), target, feed, line, jog)
        if b.length <= 0:
            return True
        self._rates(b)
        last = self.queue[-1] if self.queue else self.current
        if last is not None:
            b.junction = _junction(self.machine, last, b)
        self.queue.append(b)
        self._replan()
        return True

    def _rates(self, b: Block) -> None:
        if b.jog:
            b.set_rates(self.machine, 1.0)
        elif b.rapid:
            b.set_rates(self.machine, 1.0)
            b.vn *= self.rapid_override
        else:
            b.set_rates(self.machine, self.override)

    def set_overrides(self, feed: float, rapid: float) -> None:
        self.override, self.rapid_override = feed, rapid
        for b in self.queue:
            self._rates(b)
        if self.current is not None:
            self._rates(self.current)
        self._replan()

    def _replan(self) -> None:
        blocks = list(self.queue)
        if self.current is None:
            _plan(blocks, 0.0)
            return
        c = self.current
        if self.holding:
            _plan(blocks, 0.0)
            return
        rem = max(c.length - self._done(), 0.0)
        nxt = blocks[0] if blocks else None
        # The running block's exit: what the queue behind it allows, and reachable.
        if nxt is not None:
            _plan(blocks, None)
            want = min(nxt.entry, nxt.junction)
        else:
            want = 0.0
        v = self.speed
        exit_ = min(want, math.sqrt(v * v + 2.0 * c.a * rem))
        # It must be able to slow to that exit: if not (a late change), it cannot.
        exit_ = max(exit_, math.sqrt(max(v * v - 2.0 * c.a * rem, 0.0)))
        c.exit = exit_
        if nxt is not None:
            _plan(blocks, exit_)
        self._restart_profile()

    def _done(self) -> float:
        """Distance along the current block, mm."""
        c = self.current
        if c is None:
            return 0.0
        return (
            self._s0 + _distance(self._t, self._v0, self._prof[3], c.exit, c.a, *self._prof[:3])[0]
        )

    def _restart_profile(self) -> None:
        """Re-profile the running block from where it is, at its present speed."""
        c = self.current
        s = self._done()
        v = self.speed
        rem = max(c.length - s, 0.0)
        ta, tc, td, vp = trapezoid(rem, v, c.exit, max(c.vn, v), c.a)
        self._s0, self._t, self._v0, self._prof = s, 0.0, v, (ta, tc, td, vp)

    def _start_next(self) -> bool:
        if not self.queue:
            self.current = None
            self.speed = 0.0
            return False
        c = self.queue.popleft()
        self.current = c
        self._s0, self._t = 0.0, 0.0
        self._v0 = self.speed
        self._replan_current_start()
        return True

    def _replan_current_start(self) -> None:
        c = self.current
        blocks = list(self.queue)
        if self.holding:
            c.exit = 0.0
            self._prof = _stopping(c.length, self.speed, c.a)
            return
        if blocks:
            _plan(blocks, None)
            want = min(blocks[0].entry, blocks[0].junction)
        else:
            want = 0.0
        v = self.speed
        c.exit = min(want, math.sqrt(v * v + 2.0 * c.a * c.length))
        c.exit = max(c.exit, math.sqrt(max(v * v - 2.0 * c.a * c.length, 0.0)))
        if blocks:
            _plan(blocks, c.exit)
        self._prof = trapezoid(c.length, v, c.exit, max(c.vn, v), c.a)

    # -- hold / resume / flush -------------------------------------------------------
    def hold(self) -> None:
        """Feed hold: decelerate at once (into the next blocks if need be) to a stop."""
        if self.holding:
            return
        self.holding = True
        if self.current is not None:
            c = self.current
            s = self._done()
            rem = max(c.length - s, 0.0)
            self._s0, self._t, self._v0 = s, 0.0, self.speed
            self._prof = _stopping(rem, self.speed, c.a)
            c.exit = self._prof[3]

    def resume(self) -> None:
        if not self.holding:
            return
        self.holding = False
        if self.current is not None:
            self._replan()

    @property
    def stopped(self) -> bool:
        return self.speed <= 1e-9

    def flush(self) -> None:
        """Drop every block (after a stop): the position stays where it is."""
        self.queue.clear()
        if self.current is not None:
            self.position = self.current.start + self.current.unit * self._done()
        self.current = None
        self.speed = 0.0
        self.holding = False

    # -- time ---------------------------------------------------------------------------
    def block_time_left(self) -> float:
        """Seconds until the running block's profile ends (0 with none running)."""
        if self.current is None:
            return 0.0
        ta, tc, td, _ = self._prof
        return max(ta + tc + td - self._t, 0.0)

    def positions_after(self, dts) -> np.ndarray:
        """Where the running block puts the axes ``dts`` seconds on, without running it.

        As :meth:`advance` would, each within :meth:`block_time_left`; with no block running
        (a dwell), where they stand.
        """
        c = self.current
        if c is None:
            return np.repeat(self.position[None, :], len(dts), axis=0)
        ta, tc, td, vp = self._prof
        s = _distances(
            self._t + np.asarray(dts, dtype=float), self._v0, vp, c.exit, c.a, ta, tc, td
        )
        return c.start + c.unit * np.minimum(self._s0 + s, c.length)[:, None]

    def advance(self, dt: float) -> None:
        """Run the motion for ``dt`` simulated seconds."""
        while dt > 0:
            if self.current is None and not self._start_next():
                return
            c = self.current
            ta, tc, td, vp = self._prof
            total = ta + tc + td
            left = total - self._t
            if dt < left:
                self._t += dt
                s, v = _distance(self._t, self._v0, vp, c.exit, c.a, ta, tc, td)
                self.speed = max(v, 0.0)
                self.position = c.start + c.unit * min(self._s0 + s, c.length)
                return
            dt -= max(left, 0.0)
            self._t = total
            s, v = _distance(total, self._v0, vp, c.exit, c.a, ta, tc, td)
            if self.holding and self._s0 + s < c.length - 1e-9:
                # Stopped inside the block: hold here.
                self.position = c.start + c.unit * (self._s0 + s)
                self.speed = 0.0
                self._s0 += s
                self._t = 0.0
                self._v0 = 0.0
                self._prof = (0.0, 0.0, 0.0, 0.0)
                return
            self.position = c.end.copy()
            self.speed = max(c.exit, 0.0)
            self.current = None
            if self.holding and self.speed <= 1e-9:
                return


def _stopping(length: float, v: float, a: float):
    """A profile that only decelerates.

    To 0 within ``length`` if it can, else to the speed left at the end. (t_accel, t_cruise,
    t_decel, v_end-or-peak) in the form :func:`_distance` reads: no acceleration, no cruise.
    """
    if v <= 0:
        return (0.0, 0.0, 0.0, 0.0)
    d = v * v / (2.0 * a)
    if d <= length:
        return (0.0, 0.0, v / a, v)
    v_end = math.sqrt(v * v - 2.0 * a * length)
    return (0.0, 0.0, (v - v_end) / a, v)
