"""Numbers checked as plans and set-ups take them: finite reals, tuples of them."""

from __future__ import annotations

import math
import numbers
import reprlib

import numpy as np

from ._errors import PlanError

__all__ = ["MIN_FEED", "_finite", "_several"]

MIN_FEED = 0.1  #: mm/min: the slowest feed a line can say (F0.1; below, F0.0: error:22)


def _finite(name: str, v, unit: str) -> float:
    """``v`` as a float if it is a finite real number (numpy's too; not a bool, a string).

    An integer beyond the doubles (a TOML 10**400) is refused too, its value shortened.
    """
    if isinstance(v, bool | np.bool_) or not isinstance(v, numbers.Real):
        raise PlanError(f"{name}={reprlib.repr(v)} {unit} must be a finite number")
    try:
        f = float(v)
    except OverflowError:
        f = math.inf
    if not math.isfinite(f):
        raise PlanError(f"{name}={reprlib.repr(v)} {unit} must be a finite number")
    return f


def _several(name: str, v, form: str, unit: str = "mm") -> tuple[float, ...]:
    """``v`` as the finite numbers ``form`` names ("[x, y]"): a list, tuple or array."""
    n = form.count(",") + 1
    if isinstance(v, str | bytes) or not hasattr(v, "__len__") or len(v) != n:
        raise PlanError(f"{name}={v!r} must be {form} in {unit}")
    return tuple(_finite(name, e, f"{unit} (each of {form})") for e in v)
