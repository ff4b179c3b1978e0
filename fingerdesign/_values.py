"""Checked values: numbers in their units, names of output files, files of TOML.

The lowest layer of the design files' parsing, shared by designs, plates and searches:
each check raises a :class:`DesignError` naming the key, its value and its unit.
"""

from __future__ import annotations

import math
import re
import reprlib
from dataclasses import dataclass
from pathlib import Path

import rig

from ._errors import DesignError

__all__ = ["MAX_SIZE", "MAX_TEXT", "MIN_SIZE", "Option", "check_name", "own_options", "read_toml"]


MAX_TEXT = 500  #: braille characters on one plate (the SI's: 3)


def _g(v: float) -> str:
    return f"{v:.6g}"


def _num(name: str, value, unit: str = "mm") -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):  # (echoed short)
        raise DesignError(f"{name}={reprlib.repr(value)} must be a number in {unit}")
    try:
        v = float(value)
    except OverflowError:  # a TOML integer of hundreds of digits
        raise DesignError(f"{name}={reprlib.repr(value)} {unit} must be finite") from None
    if not math.isfinite(v):
        raise DesignError(f"{name}={_g(v)} {unit} must be finite")
    return v


MIN_SIZE = 0.01  #: mm: the smallest length a design takes (nothing smaller prints or meshes)
MAX_SIZE = 1000.0  #: mm: the largest (a fingertip, not a building)


def _pos(name: str, value, unit: str = "mm") -> float:
    v = _num(name, value, unit)
    if v <= 0.0:
        raise DesignError(f"{name}={_g(v)} {unit} must be > 0")
    if unit == "mm" and not MIN_SIZE <= v <= MAX_SIZE:
        raise DesignError(
            f"{name}={_g(v)} mm must lie in {_g(MIN_SIZE)}..{_g(MAX_SIZE)} mm (a fingertip's "
            "features print at tenths of a millimetre)"
        )
    return v


# A design's name is the stem of every file it writes: nothing that leaves a directory.
_NAME = re.compile(r"(?!\.)[\w.+-](?:[\w .+-]{0,78}[\w.+-])?")


def check_name(name) -> str:
    """``name`` if it is a plain file name (it names the output files), else a DesignError."""
    if not (isinstance(name, str) and _NAME.fullmatch(name)):
        raise DesignError(
            f"name={name!r} must be a plain file name (letters, digits, spaces and "
            "_ - . + inside, 1 to 80 characters, no path): it names the output files"
        )
    return name


def read_toml(path, what: str, error=DesignError) -> tuple[dict, str]:
    """The TOML table and the text of the file at ``path`` (a ``what``: "design file").

    Any trouble reading it is an ``error`` that names the file and what is wrong: not a
    regular file, larger than a text input may be, not UTF-8, not TOML
    (:func:`rig.read_toml`).
    """
    return rig.read_toml(Path(path), what, error)


@dataclass(frozen=True)
class Option:
    """A parameter of one shape: its default, unit and open or closed range."""

    default: float
    unit: str
    low: float
    high: float
    doc: str = ""

    def check(self, name: str, value) -> float:
        """``value`` as the option's number, else a DesignError naming ``name`` and the unit."""
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise DesignError(f"{name}={value!r} must be a number in {self.unit}")
        try:
            v = float(value)
        except OverflowError:  # a TOML integer of hundreds of digits
            raise DesignError(f"{name}={reprlib.repr(value)} {self.unit} must be finite") from None
        if not (math.isfinite(v) and self.low < v < self.high):
            raise DesignError(
                f"{name}={v:.6g} {self.unit} must lie strictly between {self.low:g} and "
                f"{self.high:g} {self.unit}"
            )
        return v


def own_options(where: str, kind, options) -> tuple:
    """A registered shape's own parameters, checked, as sorted (key, value) pairs.

    Parameters
    ----------
    where : str
        The table that gives them, for messages ("groove", "bump[1]").
    kind : object
        The shape: its ``name`` and ``options`` (a dict of name to :class:`Option`).
    options : mapping of str to float, or tuple of (str, float)
        What was given; those left out take the shape's defaults.

    Returns
    -------
    tuple of (str, float)
        Every option of the shape, sorted by name.
    """
    try:
        given = dict(options)
    except (TypeError, ValueError) as err:
        raise DesignError(
            f"{where}.options={reprlib.repr(options)} must map the shape's parameters to numbers"
        ) from err
    what = where.split("[")[0]
    for key in given:
        if key not in kind.options:
            known = ", ".join(kind.options) or "none"
            raise DesignError(
                f"{where}.{key}: not a parameter of a {kind.name!r} {what} (its own: {known})"
            )
    return tuple(
        sorted(
            (k, o.check(f"{where}.{k}", given.get(k, o.default))) for k, o in kind.options.items()
        )
    )
