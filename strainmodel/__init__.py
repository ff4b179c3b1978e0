r"""strainmodel: the contact-strain model of a membrane over a finger (pure numpy).

A stretchable strain sensor (a membrane) is clamped over a rigid finger's bottom;
where the finger has a groove, a surface feature pushes the membrane into it and
stretches it. This package predicts that strain from 2-D sections (mm).

Profiles and features: :class:`Profile`, :class:`Triangle`, :class:`Semicircle`,
:class:`SphericalCap`, :class:`Rectangle`, :class:`Plate`, :func:`notch_profile`.
Solving: :func:`solve`, :func:`sweep`, :class:`Level` (the membrane, as the levels read it:
:class:`MembraneParameters`), :class:`Method` (how each is answered:
:data:`METHODS` of :class:`MethodSteps`), :class:`Solution`,
:class:`Sweep`. Responses: :func:`position_response`, :func:`notch_comparison`,
:func:`ghost_analysis`, :func:`depth_response`, :func:`selectivity`,
the membrane as one sheet: :func:`solve_sheet` (:class:`SheetSolution`),
:func:`sheet_coupling`, :func:`sheet_image`;
:func:`best_groove_width`; 3-D surfaces and images: :class:`Surface`,
:class:`BraillePlate`, :class:`HeightMap`, :class:`ShapePlate` of shapes (:class:`Shape`:
:class:`Prism`, :func:`hex_head`, :func:`block`, :func:`step`, :func:`ridges`,
:class:`Ring`, :class:`Dot`, :class:`Cylinder`), :func:`predict_image`.
Errors: :class:`StrainModelError`, :class:`ParameterError`
(a ValueError), :class:`MethodNotApplicable`.
"""

from ._braille import BRAILLE, BraillePlate, predict_image
from ._envelope import segment_envelope
from ._errors import MethodNotApplicable, ParameterError, StrainModelError
from ._features import (
    Feature,
    Plate,
    Rectangle,
    Semicircle,
    SphericalCap,
    Triangle,
    Tube,
    notch_profile,
)
from ._footprint import Footprint
from ._methods import Method
from ._placement import FixedHeight, Placement, Riding
from ._profile import Profile
from ._registry import Registry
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
from ._shapes import Cylinder, Dot, Prism, Ring, Shape, ShapePlate, block, hex_head, ridges, step
from ._sheet import (
    MAX_TENSION_RATIO,
    SheetSolution,
    sheet_coupling,
    sheet_image,
    solve_sheet,
)
from ._surfaces import HeightMap, Surface
from .levels import MAX_PRETENSION, Level, MembraneParameters
from .solver import METHODS, MethodSteps, Solution, Sweep, solve, sweep

__all__ = [
    "BRAILLE",
    "MAX_PRETENSION",
    "MAX_TENSION_RATIO",
    "METHODS",
    "BraillePlate",
    "Cylinder",
    "DepthResponse",
    "Dot",
    "Feature",
    "FixedHeight",
    "Footprint",
    "GhostReport",
    "HeightMap",
    "Level",
    "MembraneParameters",
    "Method",
    "MethodNotApplicable",
    "MethodSteps",
    "ParameterError",
    "Placement",
    "Plate",
    "Prism",
    "Profile",
    "Rectangle",
    "Registry",
    "Riding",
    "Ring",
    "Selectivity",
    "Semicircle",
    "Shape",
    "ShapePlate",
    "SheetSolution",
    "Solution",
    "SphericalCap",
    "StrainModelError",
    "Surface",
    "Sweep",
    "Triangle",
    "Tube",
    "best_groove_width",
    "block",
    "depth_response",
    "ghost_analysis",
    "hex_head",
    "notch_comparison",
    "notch_profile",
    "position_response",
    "predict_image",
    "ridges",
    "segment_envelope",
    "selectivity",
    "sheet_coupling",
    "sheet_image",
    "solve",
    "solve_sheet",
    "step",
    "sweep",
]
