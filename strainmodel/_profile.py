"""Profiles: validated polylines z(x) with x non-decreasing and vertical walls allowed."""

from __future__ import annotations

import numpy as np

from ._errors import ParameterError, as_coordinates, fmt
from ._plot import axes, png

__all__ = ["Profile"]

MAX_POINTS = 10_000_000  #: vertices in one profile (a profilometer trace is ~1e5)


class Profile:
    """A 2-D section boundary: a polyline ``(x, z)`` in mm with x non-decreasing.

    Two consecutive points with the same x are a vertical wall (a groove wall, a
    rectangle's side). A run of points at one x must be monotone in z (a wall goes
    one way). Where a wall makes the polyline two-valued, a surface (floor) takes
    the upper value and a finger (ceiling) the lower one: see :meth:`upper` and
    :meth:`lower`.

    Parameters
    ----------
    x, z : array_like of shape (n,), mm
        Vertex coordinates, n >= 2, finite, x non-decreasing.
    name : str
        What the profile is, for error messages ("finger", "surface", ...).

    Examples
    --------
    A step up at x = 1: a wall, two-valued there.

    >>> import strainmodel as sm
    >>> p = sm.Profile([0, 1, 1, 3], [0, 0, 2, 2], "step")
    >>> p
    Profile('step', 4 points, x=0..3 mm)
    >>> float(p.upper(1.0)), float(p.lower(1.0)), p.span
    (2.0, 0.0, (0.0, 3.0))
    """

    __slots__ = ("_x", "_z", "name")

    def plot(self, ax=None, **style):
        """Draw the polyline (x, z), mm, equal axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Where to draw; default a new figure's axes.
        **style
            Passed to ``ax.plot`` (the label defaults to the profile's name).

        Returns
        -------
        matplotlib Axes
            ``ax``, or the new figure's axes.
        """
        ax = axes(ax)
        ax.plot(self.x, self.z, **({"label": self.name} | style))
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("z (mm)")
        return ax

    def _repr_png_(self) -> bytes:
        return png(self.plot)

    def __init__(self, x, z, name: str = "profile") -> None:
        x = as_coordinates(f"{name}: x", x)
        z = as_coordinates(f"{name}: z", z)
        if x.size > MAX_POINTS:
            raise ParameterError(
                f"{name}: {x.size} points is more than the limit of {MAX_POINTS} (resample it)"
            )
        if x.shape != z.shape:
            raise ParameterError(
                f"{name}: x has {x.size} points but z has {z.size}; they must match"
            )
        if x.size < 2:
            raise ParameterError(f"{name}: {x.size} point(s) given; a profile needs at least 2")
        bad = ~np.isfinite(x) | ~np.isfinite(z)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ParameterError(
                f"{name}: point {i} is (x={fmt(float(x[i]))}, z={fmt(float(z[i]))}) mm; "
                "coordinates must be finite"
            )
        dx = np.diff(x)
        if (dx < 0).any():
            i = int(np.flatnonzero(dx < 0)[0])
            raise ParameterError(
                f"{name}: x decreases from x[{i}]={fmt(float(x[i]))} mm to "
                f"x[{i + 1}]={fmt(float(x[i + 1]))} mm; x must be non-decreasing"
            )
        if x[-1] <= x[0]:
            raise ParameterError(
                f"{name}: spans x={fmt(float(x[0]))}..{fmt(float(x[-1]))} mm; it needs a "
                "positive width"
            )
        # A wall (run of equal x) must go one way in z, else the profile folds back.
        wall = dx == 0
        if wall.any():
            dz = np.diff(z)
            run = np.cumsum(~wall)  # edges of one wall share a run number
            up = np.bincount(run[wall], weights=(dz[wall] > 0), minlength=run[-1] + 1)
            down = np.bincount(run[wall], weights=(dz[wall] < 0), minlength=run[-1] + 1)
            folded = np.flatnonzero((up > 0) & (down > 0))
            if folded.size:
                i = int(np.flatnonzero(wall & (run == folded[0]))[0])
                raise ParameterError(
                    f"{name}: the wall at x={fmt(float(x[i]))} mm turns back in z; "
                    "a vertical wall must be monotone"
                )
        x.setflags(write=False)
        z.setflags(write=False)
        self._x = x
        self._z = z
        self.name = name

    @property
    def x(self) -> np.ndarray:
        """Vertex x coordinates, ndarray of shape (n,), mm (read-only)."""
        return self._x

    @property
    def z(self) -> np.ndarray:
        """Vertex z coordinates, ndarray of shape (n,), mm (read-only)."""
        return self._z

    def __len__(self) -> int:
        return self._x.size

    def __repr__(self) -> str:
        return (
            f"Profile({self.name!r}, {self._x.size} points, "
            f"x={self._x[0]:.4g}..{self._x[-1]:.4g} mm)"
        )

    @property
    def span(self) -> tuple[float, float]:
        """(x_min, x_max) in mm."""
        return float(self._x[0]), float(self._x[-1])

    def shifted(self, dx: float = 0.0, dz: float = 0.0) -> Profile:
        """The same profile moved by (dx, dz) mm.

        Parameters
        ----------
        dx, dz : float, mm
            The move in x and in z.

        Returns
        -------
        Profile
            A new profile, of the same name.
        """
        return Profile(self._x + dx, self._z + dz, self.name)

    def mirrored(self) -> Profile:
        """The profile mirrored about x = 0.

        Returns
        -------
        Profile
            A new profile, of the same name, x non-decreasing again.
        """
        return Profile(-self._x[::-1], self._z[::-1], self.name)

    def upper(self, xq) -> np.ndarray:
        """The profile's value at ``xq`` (mm), the higher one on a wall (a floor's view).

        Parameters
        ----------
        xq : float or array_like, mm
            Where; off the ends the end values are held.

        Returns
        -------
        ndarray of xq's shape, mm
            z there.
        """
        return _envelope(self._x, self._z, xq, np.maximum)

    def lower(self, xq) -> np.ndarray:
        """The profile's value at ``xq`` (mm), the lower one on a wall (a ceiling's view).

        Parameters
        ----------
        xq : float or array_like, mm
            Where; off the ends the end values are held.

        Returns
        -------
        ndarray of xq's shape, mm
            z there.
        """
        return _envelope(self._x, self._z, xq, np.minimum)


def _envelope(x: np.ndarray, z: np.ndarray, xq, pick) -> np.ndarray:
    """Evaluate a polyline with walls at ``xq``; ``pick`` chooses between wall ends.

    The value approaching ``xq`` from the left is the z of the first vertex at
    ``xq`` (on a wall) and from the right the z of the last one; ``pick``
    (np.maximum or np.minimum) takes one of the two. Off the ends, the end values
    are held.
    """
    xq = np.asarray(xq, dtype=float)
    n = x.size
    lo = np.searchsorted(x, xq, side="left")  # first vertex with x >= xq
    hi = np.searchsorted(x, xq, side="right")  # first vertex with x > xq
    a = np.clip(lo, 1, n - 1)
    left = _lerp(x, z, a - 1, a, xq)
    left = np.where(lo == 0, z[0], np.where(lo == n, z[-1], left))
    b = np.clip(hi, 1, n - 1)
    right = _lerp(x, z, b - 1, b, xq)
    right = np.where(hi == 0, z[0], np.where(hi == n, z[-1], right))
    return pick(left, right)


def _lerp(x, z, i0, i1, xq):
    x0 = x[i0]
    dx = x[i1] - x0
    safe = np.where(dx > 0, dx, 1.0)
    t = np.clip((xq - x0) / safe, 0.0, 1.0)
    t = np.where(dx > 0, t, 1.0)
    return z[i0] + t * (z[i1] - z[i0])
