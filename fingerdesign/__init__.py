"""fingerdesign: design robotic fingertips that filter surface features mechanically.

The pipeline (DESIGN.md): parameters -> build123d solid -> section profile ->
:mod:`strainmodel` -> response -> report. Here:

* designs: :class:`Design` and its parts :class:`Body`, :class:`Groove`,
  :class:`Insert`, :class:`Bump`, :class:`Membrane`, :class:`Scan` (frozen,
  validated, mm), read from TOML by :func:`load_design`;
* CAD: :func:`build` makes every part a build123d solid (:class:`Finger`);
* sections: :func:`section` / :func:`sections` cut them into strainmodel profiles,
  :func:`solver_kwargs` gives the membrane's clamps and gauge.

``import fingerdesign`` does not load build123d (about 2 s): :func:`build` does.
"""

from ._cad import Finger, build
from ._demo import si_checks
from ._design import (
    Body,
    Bump,
    BumpKind,
    BumpShape,
    Design,
    Groove,
    GrooveShape,
    Insert,
    Membrane,
    Scan,
    ScanKind,
    load_design,
)
from ._errors import DesignError, FingerDesignError, SectionError
from ._section import section, sections, solver_kwargs

__version__ = "0.1.0"
__all__ = [
    "Body",
    "Bump",
    "BumpKind",
    "BumpShape",
    "Design",
    "DesignError",
    "Finger",
    "FingerDesignError",
    "Groove",
    "GrooveShape",
    "Insert",
    "Membrane",
    "Scan",
    "ScanKind",
    "SectionError",
    "__version__",
    "build",
    "load_design",
    "section",
    "sections",
    "si_checks",
    "solver_kwargs",
]
