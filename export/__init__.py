"""export: print-ready files (STL, 3MF, STEP) with mesh checks, and a manifest.

:func:`export_parts` meshes build123d parts with an absolute chord tolerance (mm),
refuses any mesh that is not a watertight, consistently wound, manifold solid of the
right volume (:class:`MeshDefect`), and writes each file atomically. Encoders are
pure (:func:`to_stl_bytes`, :func:`to_3mf_bytes`); :func:`atomic_write` is the one
writer. :func:`render_report` turns a prediction into one self-contained HTML page.
"""

from ._errors import ExportError, ExportParameterError, MeshDefect, WriteError
from ._export import FORMATS, check_options, export_parts, printable
from ._mesh import check_mesh, tessellate
from ._report import MEASURED, SECTIONS, render_report
from ._writers import atomic_write, to_3mf_bytes, to_stl_bytes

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
    "check_options",
    "export_parts",
    "printable",
    "render_report",
    "tessellate",
    "to_3mf_bytes",
    "to_stl_bytes",
]
