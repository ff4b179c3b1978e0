"""Exceptions of strainmodel: one root, ValueError subclasses for bad input."""

from __future__ import annotations

import numbers

import numpy as np

__all__ = ["MethodNotApplicable", "ParameterError", "StrainModelError"]


class StrainModelError(Exception):
    """Root of every error strainmodel raises on purpose."""


class ParameterError(StrainModelError, ValueError):
    """Bad input: the message names the parameter, its value and its unit."""


class MethodNotApplicable(StrainModelError):
    """A solver method cannot answer this scene correctly and refuses to guess.

    ``method="auto"`` never raises this (it picks a method that applies).

    Parameters
    ----------
    method : str
        The method's name.
    reason : str
        Why it does not apply.
    """

    def __init__(self, method: str, reason: str) -> None:
        super().__init__(f"method {method!r} does not apply: {reason}")
        self.method = method
        self.reason = reason

    def __reduce__(self):  # as it was made: it crosses to and from worker processes
        return (type(self), (self.method, self.reason))


def fmt(value: object) -> str:
    """Format a number for an error message (short, but exact enough)."""
    if isinstance(value, float):
        return f"{value:.6g}"
    return repr(value)


def _real(name: str, value, unit: str) -> float:
    """A real number (an int or float, numpy's too), not a bool, string or complex."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{name}={value!r} must be a number in {unit}")
    try:
        return float(value)
    except OverflowError:  # (an int beyond the doubles)
        raise ParameterError(
            f"{name}=(an integer of {int(value).bit_length()} bits) {unit} is beyond any "
            "number this takes"
        ) from None


def as_coordinates(name: str, values, unit: str = "mm") -> np.ndarray:
    """``values`` as a 1-D float array: real numbers, one axis.

    A nested list or a 2-D array is refused, not flattened; bools, strings and
    complex numbers too.
    """
    try:
        a = np.asarray(values)
    except (TypeError, ValueError) as err:
        raise ParameterError(f"{name} must be a sequence of numbers in {unit}") from err
    if a.ndim != 1:
        raise ParameterError(f"{name} must be one-dimensional (shape {a.shape} given), in {unit}")
    if a.dtype.kind not in "iuf":
        raise ParameterError(f"{name} must hold real numbers in {unit}, not {a.dtype.name} values")
    return a.astype(float)


#: the most positions an image may have (nx * ny): a 100 mm square at a 0.1 mm pitch;
#: beyond, its arrays alone took all the memory (numpy's MemoryError)
MAX_POSITIONS = 10**6


def check_count(name: str, value, what: str, most: int) -> int:
    """``value`` as an int if it is a whole number in 1..``most`` (of ``what``)."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{name}={value!r} must be a whole number of {what}")
    if not (1 <= value <= most) or value != int(value):  # (compared as given: no overflow)
        big = isinstance(value, int | np.integer) and abs(value) >= 10**20
        shown = f"(an integer of {int(value).bit_length()} bits)" if big else repr(value)
        raise ParameterError(f"{name}={shown} must be a whole number of {what}, 1 to {most}")
    return int(value)


def check_scan_grid(pitch, nx, ny, workers) -> tuple[float, int, int]:
    """An image's pitch, positions and worker processes, checked: (pitch, nx, ny).

    The pitch finite and > 0 (mm), nx, ny and workers whole numbers >= 1, the image at
    most :data:`MAX_POSITIONS` positions.
    """
    h = check_positive("pitch", pitch)
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise ParameterError(f"workers={workers!r} must be a whole number of processes >= 1")
    nx = check_count("nx", nx, "positions", MAX_POSITIONS)
    ny = check_count("ny", ny, "positions", MAX_POSITIONS)
    if nx * ny > MAX_POSITIONS:
        raise ParameterError(
            f"nx={nx} by ny={ny} is {nx * ny} positions; an image has at most {MAX_POSITIONS}"
        )
    return h, nx, ny


#: mm: the largest length a size may have (ten metres: no finger, feature or plate comes
#: near it; a cap 1e300 mm wide ended in a ZeroDivisionError, its radius overflowing)
MAX_LENGTH = 1e4
#: mm: the shortest gauge length (a micrometre: strain over less is no sensor's; a gauge
#: of 1e-300 mm gave strains of 1e299, and clamps 1e-300 mm apart, whose span is the
#: gauge when none is given, a message about the curves' sampling instead)
MIN_GAUGE = 1e-3


def gauge_of(gauge, xa: float, xb: float) -> float:
    """The gauge length, mm: ``gauge`` if given, else the clamps' span ``xb - xa``.

    Finite and at least :data:`MIN_GAUGE` (at most :data:`MAX_LENGTH`), else a
    ParameterError naming it (the clamps where their span stands in for it).
    """
    if gauge is None:
        if xb - xa < MIN_GAUGE:
            raise ParameterError(
                f"clamps=({fmt(xa)}, {fmt(xb)}) mm are {fmt(xb - xa)} mm apart, the gauge "
                f"when none is given: it must be at least {fmt(MIN_GAUGE)} mm"
            )
        return xb - xa
    v = check_positive("gauge", gauge)
    if v < MIN_GAUGE:
        raise ParameterError(f"gauge={fmt(v)} mm must be at least {fmt(MIN_GAUGE)} mm")
    return v


def check_positive(name: str, value: float, unit: str = "mm") -> float:
    """Return ``value`` as a float if it is finite and > 0, else raise ParameterError.

    A length (``unit`` mm) is at most :data:`MAX_LENGTH` too.
    """
    v = _real(name, value, unit)
    if not (v > 0.0 and v < float("inf")):
        raise ParameterError(f"{name}={fmt(v)} {unit} must be finite and > 0")
    if unit == "mm" and v > MAX_LENGTH:
        raise ParameterError(f"{name}={fmt(v)} mm must be at most {fmt(MAX_LENGTH)} mm")
    return v


def check_coordinate(name: str, value) -> float:
    """A position or height, mm: finite and within +/- :data:`MAX_LENGTH`."""
    v = check_finite(name, value)
    if abs(v) > MAX_LENGTH:
        raise ParameterError(f"{name}={fmt(v)} mm must be within +/-{fmt(MAX_LENGTH)} mm")
    return v


def check_finite(name: str, value: float, unit: str = "mm") -> float:
    """Return ``value`` as a float if it is finite, else raise ParameterError."""
    v = _real(name, value, unit)
    if v != v or v in (float("inf"), float("-inf")):
        raise ParameterError(f"{name}={fmt(v)} {unit} must be finite")
    return v
