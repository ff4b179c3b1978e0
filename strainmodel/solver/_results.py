"""What a solve and a sweep return: :class:`Solution` and :class:`Sweep`."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .._features import Plate
from .._methods import Method
from .._placement import (
    Placed,
)
from .._plot import axes, png
from .._profile import Profile
from ..levels import Level

__all__ = ["Solution", "Sweep"]

_EPS = 1e-9  # mm: contact detection and floating-point slack
_FP_BOUND = 1e-12  # strain: error bound of an exact or closed-form answer on exact geometry
_PIN_TOL = 1e-9  # mm: a CAD section's rounding (vertices this close to a level are on it)


@dataclass(frozen=True)
class Solution:
    """The membrane at one finger position.

    Lengths in mm, strain dimensionless; x in the surface's coordinates unless
    said. Spans are (x0, x1) pairs, mm, and may be points.

    Parameters
    ----------
    shift : float, mm
        The finger's position u.
    strain : float
        Elongation / gauge.
    elongation : float, mm
        Length - rest length, at least 0.
    lift : float, mm
        The finger's lift H.
    length : float, mm
        The membrane's length between the clamps (the elastic level's: over the span it
        is solved on).
    rest_length : float, mm
        Its length at rest on the finger, nothing under it, over the same span.
    gauge : float, mm
        What the elongation is divided by.
    clamps : (float, float), mm
        The clamps' x.
    membrane : Profile
        The membrane's midline between the clamps.
    contacts : tuple of (float, float)
        The spans where the membrane lies on the surface.
    supports : tuple of (float, float)
        The spans where it lies on the finger.
    free_spans : tuple of (float, float)
        The spans where it touches neither.
    method : Method
        The method that answered.
    error_bound : float
        A bound on the strain's error.
    level : Level
        The membrane model that answered.
    sink : float, mm
        The deepest any feature was pressed into its support (fixed heights only).
    level_estimate : float
        Strain: what the next level up was estimated to change here, where ``auto``
        chose the level by it (NaN: not estimated; the level was asked for, or is the
        top one).

    Examples
    --------
    A semicircle 1 mm into a 5 mm notch: the membrane lies on it from x = 0.51 to
    1.12 mm, and is 6.4 % longer than at rest.

    >>> import strainmodel as sm
    >>> r = sm.solve(sm.notch_profile(5.0), sm.Plate([(sm.Semicircle(0.7), 1.0)]),
    ...              clamps=(0, 5), gauge=5)
    >>> round(r.length, 4), r.rest_length, round(r.strain, 4), r.level.value
    (5.3183, 5.0, 0.0637, 'taut')
    >>> [tuple(round(v, 2) for v in c) for c in r.contacts]
    [(0.0, 0.0), (0.51, 1.12), (5.0, 5.0)]
    """

    shift: float
    strain: float
    elongation: float
    lift: float
    length: float
    rest_length: float
    gauge: float
    clamps: tuple[float, float]
    membrane: Profile
    contacts: tuple[tuple[float, float], ...]
    supports: tuple[tuple[float, float], ...]
    free_spans: tuple[tuple[float, float], ...]
    method: Method
    error_bound: float
    level: Level = Level.TAUT
    sink: float = 0.0
    #: strain: what the next level up was estimated to change here, where ``auto`` chose
    #: the level by it (NaN: not estimated; the level was asked for, or is the top one)
    level_estimate: float = float("nan")


@dataclass(frozen=True)
class Sweep:
    """Strain and placement at many finger positions (arrays of shape (n,)).

    Parameters
    ----------
    shifts : ndarray of shape (n,), mm
        The finger's positions u.
    strain : ndarray of shape (n,)
        Elongation / gauge.
    elongation : ndarray of shape (n,), mm
        Length - rest length, at least 0 (where the elastic level answered, against
        its own rest: :meth:`solution` shows it).
    lift : ndarray of shape (n,), mm
        The finger's lift H.
    length : ndarray of shape (n,), mm
        The membrane's length between the clamps (the elastic level's: over the span
        it is solved on).
    rest_length : float, mm
        Its length at rest on the finger between the clamps, nothing under it.
    gauge : float, mm
        What the elongation is divided by.
    methods : ndarray of shape (n,) of str
        The method that answered each position (a :class:`Method`'s value).
    error_bound : ndarray of shape (n,)
        A bound on each strain's error.
    levels : ndarray of shape (n,) of str
        The membrane level that answered each position (a :class:`Level`'s value).
    sink : ndarray of shape (n,), mm
        The deepest any feature was pressed into its support there.
    level_estimates : ndarray of shape (n,)
        Strain: what ``auto`` estimated the next level up would change
        (:attr:`Solution.level_estimate`; NaN where it did not estimate).
    _scene : object
        Internal: the scene it came from, for :meth:`solution` and :meth:`plot`.
    _placed : Placed, optional
        Internal: the placement's lifts and sinks, for :meth:`solution`.

    Examples
    --------
    >>> import numpy as np, strainmodel as sm
    >>> sw = sm.sweep(sm.notch_profile(5.0), sm.Plate([(sm.Semicircle(0.7), 0.0)]),
    ...               -np.array([0.35, 1.0, 2.0]), clamps=(0, 5), gauge=5)
    >>> sw  # doctest: +NORMALIZE_WHITESPACE
    Sweep(3 positions, peak strain 0.06367 with the feature at x = 1 mm,
          methods {'closed_form': 3}, levels {'taut': 3})
    >>> (np.round(sw.lift, 3) + 0.0).tolist()  # the finger rides on it at x = 0.35 mm
    [0.606, 0.0, 0.0]
    """

    shifts: np.ndarray
    strain: np.ndarray
    elongation: np.ndarray
    lift: np.ndarray
    length: np.ndarray
    rest_length: float
    gauge: float
    methods: np.ndarray
    error_bound: np.ndarray
    levels: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype="<U7"))
    sink: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: strain, per position: what ``auto`` estimated the next level up would change
    #: (:attr:`Solution.level_estimate`; NaN where it did not estimate)
    level_estimates: np.ndarray = field(default_factory=lambda: np.zeros(0))
    _scene: object = field(default=None, repr=False)  # the _Scene it came from
    _placed: Placed | None = field(default=None, repr=False)

    @property
    def feature_x(self) -> np.ndarray | None:
        """The feature's position in finger coordinates at each shift, mm.

        Its centre on the plate minus the shift; None unless the surface is a plate of one
        feature.
        """
        surface = getattr(self._scene, "surface", None)
        if not isinstance(surface, Plate) or len(surface.centres) != 1:
            return None
        return float(surface.centres[0]) - self.shifts

    def plot(self, ax=None, **style):
        """Draw strain against the feature's position in finger coordinates, mm.

        That is for a plate of one feature; for any other surface, against the finger's
        shift.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Where to draw; default a new figure's axes.
        **style
            Passed to ``ax.plot``.

        Returns
        -------
        matplotlib Axes
            ``ax``, or the new figure's axes.
        """
        ax = axes(ax)
        x = self.feature_x
        if x is None:
            ax.plot(self.shifts, self.strain, **style)
            ax.set_xlabel("finger shift (mm)")
        else:
            ax.plot(x, self.strain, **style)
            ax.set_xlabel("feature position in finger coordinates (mm)")
        ax.set_ylabel("strain")
        return ax

    def _repr_png_(self) -> bytes:
        return png(self.plot)

    def __repr__(self) -> str:
        n = self.shifts.size
        if n == 0:
            return "Sweep(0 positions)"
        k = int(np.argmax(self.strain))
        x = self.feature_x
        where = f"the feature at x = {x[k]:.4g} mm" if x is not None else ""
        where = where or f"shift {self.shifts[k]:.4g} mm"
        return (
            f"Sweep({n} positions, peak strain {self.strain[k]:.4g} with {where}, "
            f"methods {self.method_counts}"
            + (f", levels {self.level_counts}" if self.levels.size else "")
            + ")"
        )

    def solution(self, i: int) -> Solution:
        """The full Solution (membrane, contacts) at position ``i``, by the method used there.

        Parameters
        ----------
        i : int
            The position's index in :attr:`shifts`.

        Returns
        -------
        Solution
            Solved again at ``shifts[i]``; its error bound at least the sweep's there.
            (Where the closed form answered the thick level through its taut twin, which
            one position's scene has not, that scene's own choice draws it: the exact
            method, unless its eroded notch is one.)
        """
        m = Method(str(self.methods[i]))
        placed = None if self._placed is None else self._placed.at(i)
        model = self._scene.model
        # where a refining level answered itself, its own method draws the membrane
        own = model.refines and m is not Method.NONE and str(self.levels[i]) == model.name
        if m is Method.CLOSED_FORM and self._scene.taut_twin() is not None:
            m = Method.AUTO  # (the twin's closed form: the position's own scene chooses)
        sol = self._scene.solve_one(float(self.shifts[i]), m, placed, own)
        if self.error_bound[i] > sol.error_bound:  # (the sweep's, widened by its level)
            sol = dataclasses.replace(sol, error_bound=float(self.error_bound[i]))
        if self.level_estimates.size:
            sol = dataclasses.replace(sol, level_estimate=float(self.level_estimates[i]))
        return sol

    @property
    def method_counts(self) -> dict[str, int]:
        """How many positions each method answered."""
        vals, counts = np.unique(self.methods, return_counts=True)
        return {str(v): int(c) for v, c in zip(vals, counts, strict=True)}

    @property
    def level_counts(self) -> dict[str, int]:
        """How many positions each membrane level answered."""
        vals, counts = np.unique(self.levels, return_counts=True)
        return {str(v): int(c) for v, c in zip(vals, counts, strict=True)}
