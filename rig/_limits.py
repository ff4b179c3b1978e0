"""Host-side soft limits: the box no plan, config or fault may drive the finger out of."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._errors import PlanError, SoftLimitError

__all__ = ["SoftLimits"]


@dataclass(frozen=True)
class SoftLimits:
    """Travel limits per axis (mm, machine coordinates) and a floor for z.

    Parameters
    ----------
    x, y, z : (float, float), mm
        Each axis's lowest and highest target, low < high.
    z_floor : float, mm
        The lowest z the finger may reach: above the plate, so that a finger never
        crashes into it (a broken prototype), whatever a plan says. Within ``z``.

    Examples
    --------
    >>> import numpy as np, rig
    >>> lim = rig.SoftLimits(z=(-5.0, 10.0), z_floor=-0.65)
    >>> lim.check_plan(np.array([[1.0, 1.0, -0.5]]))  # inside: silent
    >>> lim.check_plan(np.array([[1.0, 1.0, -0.7]]))
    Traceback (most recent call last):
    ...
    rig._errors.SoftLimitError: ... z=-0.7 mm is below the floor ...
    """

    x: tuple[float, float] = (0.0, 100.0)
    y: tuple[float, float] = (0.0, 100.0)
    z: tuple[float, float] = (-10.0, 10.0)
    z_floor: float = -10.0

    def __post_init__(self) -> None:
        for axis in "xyz":
            lo, hi = getattr(self, axis)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise PlanError(f"limits.{axis}=({lo:g}, {hi:g}) mm must be finite, low < high")
        if not (math.isfinite(self.z_floor) and self.z[0] <= self.z_floor < self.z[1]):
            raise PlanError(
                f"limits.z_floor={self.z_floor:g} mm must lie in limits.z="
                f"({self.z[0]:g}, {self.z[1]:g}) mm"
            )

    def check(self, x: float, y: float, z: float) -> None:
        """Refuse one target (mm) outside the limits (SoftLimitError names axis and value).

        Parameters
        ----------
        x, y, z : float, mm
            The target, machine coordinates.
        """
        for axis, v, (lo, hi) in (("x", x, self.x), ("y", y, self.y), ("z", z, self.z)):
            if not math.isfinite(v):
                raise SoftLimitError(f"{axis}={v!r} mm is not a finite position")
            if not lo <= v <= hi:
                raise SoftLimitError(
                    f"{axis}={v:g} mm is outside the soft limits {lo:g}..{hi:g} mm"
                )
        if z < self.z_floor:
            raise SoftLimitError(
                f"z={z:g} mm is below the floor z_floor={self.z_floor:g} mm (the plate)"
            )

    def check_plan(self, points) -> None:
        """Refuse a whole plan (n x 3 targets, mm) if any point is out: before any move.

        Parameters
        ----------
        points : array_like of shape (n, 3), mm
            The plan's targets, machine coordinates.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        bad = ~np.isfinite(p).all(axis=1)
        lo = np.array([self.x[0], self.y[0], max(self.z[0], self.z_floor)])
        hi = np.array([self.x[1], self.y[1], self.z[1]])
        bad |= (p < lo).any(axis=1) | (p > hi).any(axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            try:
                self.check(*p[i])
            except SoftLimitError as err:
                raise SoftLimitError(f"plan point {i}: {err}; nothing was moved") from err
