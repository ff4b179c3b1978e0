"""solve and sweep: one position, many positions, through one scene."""

from __future__ import annotations

import numpy as np

from .._errors import check_finite
from .._features import Plate
from .._methods import Method
from .._placement import (
    Placement,
)
from .._profile import Profile
from ..levels import Level
from ._results import Solution, Sweep
from ._scene import _Scene, _shifts

__all__ = ["solve", "sweep"]


def solve(
    finger: Profile,
    surface: Profile | Plate,
    shift: float = 0.0,
    clamps: tuple[float, float] | None = None,
    gauge: float | None = None,
    min_lift: float | None = None,
    method: str | Method = "auto",
    *,
    tolerance: float = 1e-6,
    grid_points: int | None = None,
    placement: Placement | None = None,
    thickness: float = 0.0,
    pretension: float = 0.0,
    level: str | Level = "auto",
) -> Solution:
    """Membrane strain with the finger at one position.

    Parameters
    ----------
    finger : Profile
        The finger's bottom in finger coordinates, mm (the membrane lies on it).
    surface : Profile or Plate
        The target surface, mm. A Plate lets ``method="auto"`` use closed forms.
    shift : float, mm
        The finger's position u along x.
    clamps : (float, float), mm, optional
        Clamp x positions on the finger (finger coordinates); default its ends.
    gauge : float, mm, optional
        Length the elongation is divided by; default the clamp distance.
    min_lift : float, mm, optional
        Floor on the lift H in riding contact (the SI's fixed offset); the same as
        ``placement=Riding(min_lift)``.
    method : {"auto", "closed_form", "exact", "si_model", "grid"}
    tolerance : float
        Absolute strain accuracy asked of sampled curves (auto and exact on a Plate).
    grid_points : int, optional
        Grid size of the "si_model" (default 4001) and "grid" (default 801) methods.
    placement : Riding or FixedHeight, optional
        Where the finger sits (default: riding contact); see :mod:`strainmodel`.
    thickness : float, mm
        The membrane's thickness t (its midline keeps t/2 from both sides).
    pretension : float
        The membrane's strain at rest on the finger (the elastic level's tension).
    level : {"auto", "taut", "thick", "elastic"}
        The membrane model; "auto": the highest the parameters allow, where it matters.
        (``"sheet"``, a :class:`Level` too, answers images, not sections.)

    Returns
    -------
    Solution
        The membrane at that position: strain, lift, membrane, contacts, and what
        answered.

    Examples
    --------
    >>> import strainmodel as sm
    >>> r = sm.solve(sm.notch_profile(5.0), sm.Plate([(sm.Semicircle(0.7), 1.0)]),
    ...              clamps=(0, 5), gauge=5)
    >>> round(r.strain, 5), r.method.value
    (0.06367, 'closed_form')
    """
    scene = _Scene.build(
        finger,
        surface,
        clamps,
        gauge,
        min_lift,
        method,
        tolerance,
        grid_points,
        placement,
        thickness,
        pretension,
        level,
    )
    u = check_finite("shift", shift)
    scene.check_shifts(np.array([u]))
    scene._prepare(np.array([u]))
    if scene.model.refines:  # the level decides after the methods have answered
        sw = scene.sweep(np.array([u]))
        return sw.solution(0)
    return scene.solve_one(u, scene.method)


def sweep(
    finger: Profile,
    surface: Profile | Plate,
    shifts,
    clamps: tuple[float, float] | None = None,
    gauge: float | None = None,
    min_lift: float | None = None,
    method: str | Method = "auto",
    *,
    tolerance: float = 1e-6,
    grid_points: int | None = None,
    placement: Placement | None = None,
    thickness: float = 0.0,
    pretension: float = 0.0,
    level: str | Level = "auto",
) -> Sweep:
    """Strain at many finger positions ``shifts`` (mm), vectorised; see :func:`solve`.

    Parameters
    ----------
    finger : Profile
        The finger's bottom in finger coordinates, mm (the membrane lies on it).
    surface : Profile or Plate
        The target surface, mm. A Plate lets ``method="auto"`` use closed forms.
    shifts : array_like of shape (n,), mm
        The finger's positions u along x.
    clamps : (float, float), mm, optional
        Clamp x positions on the finger (finger coordinates); default its ends.
    gauge : float, mm, optional
        Length the elongation is divided by; default the clamp distance.
    min_lift : float, mm, optional
        Floor on the lift H in riding contact (the SI's fixed offset); the same as
        ``placement=Riding(min_lift)``.
    method : {"auto", "closed_form", "exact", "si_model", "grid"}
        ``auto`` chooses per position.
    tolerance : float
        Absolute strain accuracy asked of sampled curves (auto and exact on a Plate).
    grid_points : int, optional
        Grid size of the "si_model" (default 4001) and "grid" (default 801) methods.
    placement : Riding or FixedHeight, optional
        Where the finger sits (default: riding contact); see :mod:`strainmodel`.
    thickness : float, mm
        The membrane's thickness t (its midline keeps t/2 from both sides).
    pretension : float
        The membrane's strain at rest on the finger (the elastic level's tension).
    level : {"auto", "taut", "thick", "elastic"}
        The membrane model; "auto": the highest the parameters allow, where it matters.
        (``"sheet"``, a :class:`Level` too, answers images, not sections.)

    Returns
    -------
    Sweep
        Strain, lift and what answered, per position; :meth:`Sweep.solution` draws
        one position's membrane.

    Examples
    --------
    >>> import numpy as np, strainmodel as sm
    >>> sw = sm.sweep(sm.notch_profile(5.0), sm.Plate([(sm.Semicircle(0.7), 0.0)]),
    ...               -np.array([0.35, 1.0, 2.0]), clamps=(0, 5), gauge=5)
    >>> np.round(sw.strain * 100, 3).tolist()
    [0.349, 6.367, 4.117]
    """
    scene = _Scene.build(
        finger,
        surface,
        clamps,
        gauge,
        min_lift,
        method,
        tolerance,
        grid_points,
        placement,
        thickness,
        pretension,
        level,
    )
    u = _shifts(shifts)
    scene.check_shifts(u)
    return scene.sweep(u)
