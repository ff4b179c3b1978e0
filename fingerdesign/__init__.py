"""fingerdesign: design robotic fingertips that filter surface features mechanically.

The pipeline (DESIGN.md): parameters -> build123d solid -> section profile ->
:mod:`strainmodel` -> response -> report, and plan -> rig -> scan -> image ->
comparison. This release holds the contact-strain core (:mod:`strainmodel`) and the
command line; the CAD fingers, export and rig follow (README, roadmap).

Nothing here imports build123d at import time, so commands that need no CAD start
fast.
"""

from ._demo import si_checks

__version__ = "0.1.0"
__all__ = ["__version__", "si_checks"]
