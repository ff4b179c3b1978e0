"""export: print-ready files (STL, 3MF, STEP) with mesh checks, and a manifest.

:func:`export_parts` meshes build123d parts with an absolute chord tolerance (mm),
refuses any mesh that is not a watertight, consistently wound, manifold solid of the
right volume (:class:`MeshDefect`), and writes the set all or nothing
(:func:`write_set`: the manifest vouches for a complete set). Encoders are pure
(:func:`to_stl_bytes`, :func:`to_3mf_bytes`); :func:`atomic_write` writes one file,
never over an input (``protect``, :func:`check_not_input`). :func:`to_trimesh` gives
one part's checked mesh; :func:`mesh_viewer` shows meshes in 3-D inside an HTML page
(self-contained: the meshes embedded, a small viewer bundled).
"""

from ._errors import ExportError, ExportParameterError, MeshDefect, WriteError
from ._export import FORMATS, check_options, export_parts, printable, to_trimesh, write_set
from ._mesh import check_mesh, tessellate
from ._viewer import ViewMesh, mesh_viewer, viewer_data
from ._writers import atomic_write, check_not_input, guarding, to_3mf_bytes, to_stl_bytes

__all__ = [
    "FORMATS",
    "ExportError",
    "ExportParameterError",
    "MeshDefect",
    "ViewMesh",
    "WriteError",
    "atomic_write",
    "check_mesh",
    "check_not_input",
    "check_options",
    "export_parts",
    "guarding",
    "mesh_viewer",
    "printable",
    "tessellate",
    "to_3mf_bytes",
    "to_stl_bytes",
    "to_trimesh",
    "viewer_data",
    "write_set",
]
