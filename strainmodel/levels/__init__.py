"""Membrane levels: what the membrane is, one module per level.

The physics of the membrane apart from the numerical methods that answer it (closed
forms, the exact polyline solver, the SI's model, the grid baseline, the energy
minimiser: :class:`~strainmodel.Method`). Cheapest first:

* :mod:`.taut`: a taut string of no thickness, the shortest path in the corridor
  between surface and finger;
* :mod:`.thick`: the midline of a membrane of thickness t, the same path between the
  surface dilated by t/2 and the finger eroded by t/2;
* :mod:`.elastic`: pretension and bending stiffness, the membrane's energy minimised in
  the thick corridor, where the thick answer may be off by more than the tolerance;
* :mod:`.sheet`: the strips as one sheet under a tension across them, w(x, y) over the
  finger's footprint: a level of images (``images``), not of sections.

A level is a subclass of :class:`MembraneLevel` in a module of this package, made
known by :func:`register`; :class:`~strainmodel.Level`, the public enum, has a member
for each (and ``AUTO``: the highest level a scene has parameters for). A new level is a
new module here and its tests; the solver asks each level the same questions.
"""

from __future__ import annotations

import inspect
import numbers
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from .._errors import MAX_LENGTH, ParameterError, check_finite, fmt
from .._registry import Registry
from .._sheet import check_tension_ratio

__all__ = [
    "LEVELS",
    "MAX_PRETENSION",
    "Level",
    "MembraneLevel",
    "MembraneParameters",
    "register",
]


#: the largest pretension (strain): 1000 %, beyond what a latex sheet takes (it tears at
#: about 600-800 %)
MAX_PRETENSION = 10.0


@dataclass(frozen=True)
class MembraneParameters:
    """What a scene says of its membrane, as the levels read it.

    Parameters
    ----------
    thickness : float, mm
        The membrane's thickness (>= 0; 0: none, the taut string).
    pretension : float
        Its strain when clamped flat, before any feature presses it (>= 0).
    tension_ratio : float, optional
        An image's sheet: its tension across the strips over that along (T_y / T_x,
        0 to ``MAX_TENSION_RATIO``); None (a section's scene) where there is no y.

    Examples
    --------
    >>> from strainmodel.levels import LEVELS, MembraneParameters
    >>> thin = MembraneParameters(thickness=0.3)
    >>> [lv.name for lv in LEVELS.values() if lv.usable(thin)]
    ['taut', 'thick']
    >>> MembraneParameters(pretension=-0.1)
    Traceback (most recent call last):
    ...
    strainmodel._errors.ParameterError: pretension=-0.1 (strain) must be >= 0
    """

    thickness: float = 0.0
    pretension: float = 0.0
    tension_ratio: float | None = None

    def __post_init__(self) -> None:
        """Check them: finite numbers, >= 0 (the tension ratio None or in range)."""
        if self.tension_ratio is not None:
            object.__setattr__(self, "tension_ratio", check_tension_ratio(self.tension_ratio))
        for name, unit in (("thickness", "mm"), ("pretension", "(strain)")):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real):
                raise ParameterError(f"{name}={v!r} must be a number in {unit}")
            v = check_finite(name, v, unit)
            if v < 0:
                raise ParameterError(f"{name}={fmt(v)} {unit} must be >= 0")
            if unit == "mm" and v > MAX_LENGTH:
                raise ParameterError(f"{name}={fmt(v)} mm must be at most {fmt(MAX_LENGTH)} mm")
            if name == "pretension" and v > MAX_PRETENSION:
                raise ParameterError(
                    f"pretension={fmt(v)} (strain) must be at most {fmt(MAX_PRETENSION)} (a "
                    "rubber sheet tears long before; 1e300 overflowed the energy's scale)"
                )
            object.__setattr__(self, name, v)


class MembraneLevel:
    """A membrane model: its name, its rank and what it adds to the levels below.

    The defaults are the taut string's: no parameters needed, the corridor as given,
    the methods' answers kept.

    Examples
    --------
    >>> from strainmodel.levels import LEVELS, MembraneParameters
    >>> [(lv.name, lv.rank, lv.usable(MembraneParameters(0.3))) for lv in LEVELS.values()]
    [('taut', 0, True), ('thick', 1, True), ('elastic', 2, False), ('sheet', 3, False)]
    """

    name: str = ""  #: the level's value in :class:`~strainmodel.Level`
    rank: int = 0  #: its order, cheapest first
    answers_as: str = ""  #: the level the methods' answers are of (default: this one)
    needs: str = ""  #: the parameters it needs, for messages
    refines: bool = False  #: whether it revisits the methods' answers after a sweep
    images: bool = False  #: whether it answers images itself (:meth:`image`), not sections

    def usable(self, membrane: MembraneParameters) -> bool:
        """Whether a scene with this membrane has what the level needs.

        Parameters
        ----------
        membrane : MembraneParameters
            The scene's membrane.

        Returns
        -------
        bool
            True where the level can answer (the taut string: always).
        """
        return True

    def corridor(self, scene, default_clamps: bool) -> None:
        """Make the scene's working finger and surface this level's corridor, in place.

        Parameters
        ----------
        scene : object
            The scene (its public members: the solver's scene docstring).
        default_clamps : bool
            Whether the caller left the clamps to the finger's ends (a level that moves
            the finger moves them with it).
        """

    def surface(self, scene) -> None:
        """Make the scene's working surface from its original one (a new surface).

        Parameters
        ----------
        scene : object
            The scene, its ``surface`` replaced.
        """

    def prepare(self, scene, shifts: np.ndarray) -> None:
        """Ready the working surface for a sweep over ``shifts`` (mm).

        Parameters
        ----------
        scene : object
            The scene.
        shifts : ndarray of shape (n,), mm
            The surface's positions the sweep will answer.
        """

    def refine(
        self, scene, shifts, placed, length, bound, methods, levels, turning, rest, estimates=None
    ):
        """Revise a sweep's answers in place where this level differs from theirs.

        Parameters
        ----------
        scene : object
            The scene.
        shifts : ndarray of shape (n,), mm
            The positions.
        placed : object
            Where the placement put the finger at each (its lift, its sinks).
        length : ndarray of shape (n,), mm
            The membrane's length at each, revised in place.
        bound : ndarray of shape (n,)
            Each answer's error bound (strain), revised in place.
        methods : ndarray of str, shape (n,)
            The method that answered each, revised in place.
        levels : ndarray of str, shape (n,)
            The level that answered each, revised in place.
        turning : ndarray of shape (n,)
            The membrane's total turning at each (rad).
        rest : ndarray of shape (n,), mm
            The rest length each elongation counts from, revised in place.
        estimates : ndarray of shape (n,), optional
            Strain, per position: where ``auto`` chose by it, what this level was
            estimated to change (a level may leave it out of its signature).
        """

    def solve_one(self, scene, u: float):
        """The Solution at one position by this level's own method (``refines`` only).

        Parameters
        ----------
        scene : object
            The scene.
        u : float, mm
            The surface's position.

        Returns
        -------
        Solution
            The membrane there, drawn.
        """
        raise NotImplementedError(f"the {self.name} level has no method of its own")

    def image(self, footprint, plate, origin, pitch, nx, ny, offsets, width, placement,
              ratio, scheduler, workers, progress, kw, strips=None):  # fmt: skip
        """An image answered by this level itself (``images`` only).

        :func:`strainmodel.predict_image` calls it after :meth:`check_keywords`.

        Parameters
        ----------
        footprint, plate, origin, pitch, nx, ny, offsets, width, placement
            The scan, as :func:`strainmodel.predict_image` checked it.
        ratio : float or None
            The image's tension ratio (T_y / T_x; None: not given, or 0 under ``auto``).
        scheduler, workers, progress
            Where to run (a Dask scheduler's address, local workers) and what to tell.
        kw : dict
            The rest of ``predict_image``'s keywords.
        strips : ndarray, optional
            For ``auto``: the strips' image, which the level may keep where it would
            change it by less than the tolerance.

        Returns
        -------
        ndarray of shape (n_strips, ny, nx)
            Strain.
        """
        raise NotImplementedError(f"the {self.name} level answers sections, not images")

    def check_keywords(self, kw: dict) -> None:
        """Refuse, before any work, what an image at this level does not take (``images``).

        Parameters
        ----------
        kw : dict
            :func:`strainmodel.predict_image`'s keywords for the sweeps.
        """


LEVELS = Registry("membrane level", "level")  #: name -> the level (cheapest first)


def register(level_class: type) -> type:
    """Class decorator: make ``level_class`` (an instance of it) the level of its ``name``.

    Parameters
    ----------
    level_class : type
        A :class:`MembraneLevel` subclass.

    Returns
    -------
    type
        ``level_class`` (its instance registered in :data:`LEVELS`).
    """
    LEVELS.register(level_class)
    level = LEVELS[level_class.name]
    # (levels written before ``estimates`` existed take the arguments before it)
    level.takes_estimates = "estimates" in inspect.signature(level.refine).parameters
    # (and before the membrane's parameters were one object, ``usable(thickness,
    # pretension)``: such a level is asked that way)
    if {"thickness", "pretension"} <= set(inspect.signature(level.usable).parameters):
        old = level.usable
        level.usable = lambda membrane: old(membrane.thickness, membrane.pretension)
    return level_class


def _load() -> None:
    """Import every module of this package (each registers its level), cheapest first."""
    LEVELS.load(__name__, __path__)
    ranked = sorted(LEVELS.items(), key=lambda item: item[1].rank)
    LEVELS.clear()
    LEVELS.update(ranked)


_load()


class _LevelEnum(StrEnum):
    @classmethod
    def parse(cls, value):
        """``value`` as a level, else a ParameterError listing them."""
        try:
            return cls(value)
        except ValueError as err:
            names = ", ".join(m.value for m in cls)
            raise ParameterError(f"level={value!r} is not one of: {names}") from err

    @property
    def rank(self) -> int:
        """The level's order, cheapest first (0: taut)."""
        if self.value not in LEVELS:
            raise ValueError(f"level {self.value!r} has no rank: it is resolved per scene")
        return LEVELS[self.value].rank

    @property
    def model(self) -> MembraneLevel:
        """The registered :class:`MembraneLevel` of this level."""
        return LEVELS[self.value]


Level = _LevelEnum(
    "Level",
    [("AUTO", "auto")] + [(name.upper(), name) for name in LEVELS],
    module=__name__,
    qualname="Level",
)
Level.__doc__ = """The membrane model, cheapest first: ``AUTO`` and one member per registered level.

``AUTO`` is the highest level the scene has parameters for, used where it matters.

Examples
--------
>>> import strainmodel as sm
>>> [lv.value for lv in sm.Level if lv is not sm.Level.AUTO]
['taut', 'thick', 'elastic', 'sheet']
>>> sm.Level.parse("thick").rank > sm.Level.TAUT.rank
True
"""
