"""export: print-ready files (STL, 3MF, STEP) with mesh checks, and a manifest.

:func:`export_parts` meshes build123d parts with an absolute chord tolerance (mm),
refuses any mesh that is not a watertight, consistently wound, manifold solid of the
right volume (:class:`MeshDefect`), and writes the set all or nothing
(:func:`write_set`: the manifest vouches for a complete set). Encoders are pure
(:func:`to_stl_bytes`, :func:`to_3mf_bytes`); :func:`atomic_write` writes one file,
never over an input (``protect``, :func:`check_not_input`). :func:`render_report`
turns a prediction into one self-contained HTML page.
"""

from ._errors import ExportError, ExportParameterError, MeshDefect, WriteError
from ._export import FORMATS, check_options, export_parts, printable, write_set
from ._mesh import check_mesh, tessellate
from ._report import MEASURED, SECTIONS, render_report
from ._writers import atomic_write, check_not_input, to_3mf_bytes, to_stl_bytes

__all__ = [
    "FORMATS",
    "MEASURED",
    "SECTIONS",
    "ExportError",
    "ExportParameterError",
    "MeshDefect",
    "WriteError",
    "atomic_write",
    "check_mesh",
    "check_not_input",
    "check_options",
    "export_parts",
    "printable",
    "render_report",
    "tessellate",
    "to_3mf_bytes",
    "to_stl_bytes",
    "write_set",
]
