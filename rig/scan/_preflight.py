"""Before a scan moves.

The whole plan against the soft limits and the board's rates (:func:`preflight`), and what
its recording will take (:func:`scan_resources`): a plan that fails here never opens a port.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .._errors import PlanError
from .._kinematics import Machine
from ..motion._setup import RigSetup
from ._record import RecordError, sample_dtype

__all__ = ["preflight", "scan_resources"]


def _targets(plan, setup: RigSetup) -> np.ndarray:
    """Every point a scan may command.

    The plan's, plus the mark and the lift above it (where a session starts).
    """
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
    maximum rates: else a PlanError or SoftLimitError says which.

    Parameters
    ----------
    plan : DiscretePlan or ContinuousPlan
    setup : RigSetup
        The bench: its ``z_contact`` and ``clearance`` must be the plan's.
    machine : Machine, optional
        The board's settings; stock GRBL's when not known.
    rate_hz : float, Hz
        The sensor's sample rate (:func:`scan_resources`).
    strips : int
        The sensor's strips (:func:`scan_resources`).

    Returns
    -------
    dict
        ``kind``; ``count`` (of touches, or lines); ``extents_mm`` (x, y, z: [low, high]
        of every point it may command); ``above_floor_mm`` (how far its deepest point
        stays above the z floor); ``seconds`` (how long it takes on that board,
        :meth:`duration`: acceleration and rates as the board has them); and what it
        needs, :func:`scan_resources`'s ``samples``, ``recording_bytes`` and
        ``processing_bytes`` (its seconds and the baseline's).

    Examples
    --------
    >>> import rig
    >>> pre = rig.preflight(rig.DiscretePlan(nx=4, ny=2, period=0.0), rig.RigSetup())
    >>> pre["count"], pre["extents_mm"]["z"], pre["above_floor_mm"], round(float(pre["seconds"]))
    (8, [-0.5, 1.0], 0.15, 20)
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
    seconds = plan.kind.duration(plan, m, setup)
    return {
        "kind": plan.kind.value,
        "count": plan.count,
        "extents_mm": {
            a: [round(float(pts[:, k].min()), 9), round(float(pts[:, k].max()), 9)]
            for k, a in enumerate("xyz")
        },
        "above_floor_mm": round(float(pts[:, 2].min() - setup.limits.z_floor), 9),
        "seconds": seconds,
        **scan_resources(plan, seconds + setup.baseline_s, rate_hz, strips),
    }


def scan_resources(plan, seconds: float, rate_hz: float = 500.0, strips: int = 3) -> dict:
    """What a scan of ``seconds`` will need, estimated before it starts.

    Parameters
    ----------
    plan : DiscretePlan or ContinuousPlan
    seconds : float, s
        How long the sensor records.
    rate_hz : float, Hz
        The sensor's sample rate.
    strips : int
        The sensor's strips.

    Returns
    -------
    dict
        ``samples``: the sensor's; ``recording_bytes``: the recording's size on disk;
        ``processing_bytes``: the memory processing it takes (the images and their
        working copies, one touch's or line's samples at a time, and the clock fit's and
        the checks' work over a million samples at most; the recording itself is
        memory-mapped, read from disk as needed).

    Examples
    --------
    >>> import rig
    >>> rig.scan_resources(rig.DiscretePlan(nx=4, ny=2), seconds=60.0)
    {'samples': 30000, 'recording_bytes': 844000, 'processing_bytes': 1740768}
    """
    count = plan.count
    samples = math.ceil(seconds * rate_hz)
    pixels = plan.grid.nx * plan.grid.ny * len(plan.kind.images)
    per_item = samples / max(count, 1)
    return {
        "samples": samples,
        "recording_bytes": samples * sample_dtype(strips).itemsize + count * plan.kind.event_bytes,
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
