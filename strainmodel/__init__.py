"""strainmodel: the contact-strain model of a membrane over a finger (pure numpy).

A stretchable strain sensor (a membrane) is clamped over a rigid finger's bottom;
where the finger has a groove, a surface feature pushes the membrane into it and
stretches it. This package predicts that strain from 2-D sections (mm).

Profiles and features: :class:`Profile`, :class:`Triangle`, :class:`Semicircle`,
:class:`SphericalCap`, :class:`Rectangle`, :class:`Plate`, :func:`notch_profile`.
Solving: :func:`solve`, :func:`sweep`, :class:`Method`, :class:`Solution`,
:class:`Sweep`. Errors: :class:`StrainModelError`, :class:`ParameterError`
(a ValueError), :class:`MethodNotApplicable`.
"""

from ._errors import MethodNotApplicable, ParameterError, StrainModelError
from ._features import (
    Feature,
    Plate,
    Rectangle,
    Semicircle,
    SphericalCap,
    Triangle,
    notch_profile,
)
from ._profile import Profile
from ._solver import Method, Solution, Sweep, solve, sweep

__all__ = [
    "Feature",
    "Method",
    "MethodNotApplicable",
    "ParameterError",
    "Plate",
    "Profile",
    "Rectangle",
    "Semicircle",
    "Solution",
    "SphericalCap",
    "StrainModelError",
    "Sweep",
    "Triangle",
    "notch_profile",
    "solve",
    "sweep",
]
