"""strainmodel: the contact-strain model of a membrane over a finger (pure numpy).

A stretchable strain sensor (a membrane) is clamped over a rigid finger's bottom;
where the finger has a groove, a surface feature pushes the membrane into it and
stretches it. This package predicts that strain from 2-D sections (mm).

Profiles and features: :class:`Profile`, :class:`Triangle`, :class:`Semicircle`,
:class:`SphericalCap`, :class:`Rectangle`, :class:`Plate`, :func:`notch_profile`.
Solving: :func:`solve`, :func:`sweep`, :class:`Method`, :class:`Solution`,
:class:`Sweep`. Responses: :func:`position_response`, :func:`notch_comparison`,
:func:`ghost_analysis`, :func:`depth_response`, :func:`selectivity`,
:func:`best_groove_width`; 3-D surfaces and images: :class:`Surface`,
:class:`BraillePlate`, :class:`HeightMap`, :func:`predict_image`.
Errors: :class:`StrainModelError`, :class:`ParameterError`
(a ValueError), :class:`MethodNotApplicable`.
"""

from ._braille import BRAILLE, BraillePlate, Footprint, predict_image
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
from ._placement import FixedHeight, Placement, Riding
from ._profile import Profile
from ._responses import (
    DepthResponse,
    GhostReport,
    Selectivity,
    best_groove_width,
    depth_response,
    ghost_analysis,
    notch_comparison,
    position_response,
    selectivity,
)
from ._solver import Level, Method, Solution, Sweep, solve, sweep
from ._surfaces import HeightMap, Surface

__all__ = [
    "BRAILLE",
    "BraillePlate",
    "DepthResponse",
    "Feature",
    "FixedHeight",
    "Footprint",
    "GhostReport",
    "HeightMap",
    "Level",
    "Method",
    "MethodNotApplicable",
    "ParameterError",
    "Placement",
    "Plate",
    "Profile",
    "Rectangle",
    "Riding",
    "Selectivity",
    "Semicircle",
    "Solution",
    "SphericalCap",
    "StrainModelError",
    "Surface",
    "Sweep",
    "Triangle",
    "best_groove_width",
    "depth_response",
    "ghost_analysis",
    "notch_comparison",
    "notch_profile",
    "position_response",
    "predict_image",
    "selectivity",
    "solve",
    "sweep",
]
