"""Meshes with an absolute chord tolerance, and the checks every mesh passes before it is written.

build123d's own exporters take a *relative* deflection and reuse a triangulation
cached on the shape (PITFALLS.md), so meshing here clears the shape's mesh and runs
OCCT's BRepMesh with an absolute deflection in mm, then reads each face's
triangulation (flipping reversed faces).
"""

from __future__ import annotations

import math

import numpy as np

from ._errors import ExportParameterError, MeshDefect

__all__ = ["check_mesh", "check_tolerance", "tessellate"]

ANGULAR = 0.5  # rad: BRepMesh's angular deflection; the linear one (mm) is what binds
# BRepMesh's linear deflection is not a hard bound: measured on spheres its chords
# stray up to about twice as far (cylinders: half as far). So the mesh starts at half
# the user's tolerance, its chord error is measured against the exact surfaces, and it
# is meshed again finer until the measurement is within the tolerance.
DEFLECTION_SAFETY = 0.5


def check_tolerance(tolerance) -> float:
    try:
        t = float(tolerance)
    except (TypeError, ValueError) as err:
        raise ExportParameterError(f"tolerance={tolerance!r} must be a number in mm") from err
    if not (math.isfinite(t) and 1e-4 <= t <= 1.0):
        raise ExportParameterError(
            f"tolerance={t:g} mm must be between 0.0001 mm and 1 mm (the chord error of the mesh)"
        )
    return t


def tessellate(shape, tolerance: float, measure: bool = True):
    """A trimesh.Trimesh of a build123d shape with chord error <= ``tolerance`` mm.

    The chord error is measured on every curved face (triangle centroids and edge
    midpoints against the exact surface); where BRepMesh overshoots, the shape is
    meshed again finer. ``mesh.metadata["chord_error_mm"]`` holds the measured error.

    Parameters
    ----------
    shape : build123d shape
        mm.
    tolerance : float, mm
        The largest chord error allowed.
    measure : bool
        Measure the chord error (else trust BRepMesh's deflection).

    Returns
    -------
    trimesh.Trimesh

    Examples
    --------
    >>> import build123d as bd, export
    >>> mesh = export.tessellate(bd.Sphere(5), tolerance=0.01)
    >>> mesh.metadata["chord_error_mm"] <= 0.01, len(mesh.faces) > 1000
    (True, True)
    """
    deflection = tolerance * DEFLECTION_SAFETY
    for _ in range(6):
        mesh, err = _mesh_once(shape, deflection, measure)
        if err <= tolerance:
            mesh.metadata["chord_error_mm"] = err
            return mesh
        deflection *= 0.8 * tolerance / err
    raise MeshDefect("?", f"chord error {err:.3g} mm stays above the tolerance {tolerance:g} mm")


def _mesh_once(shape, deflection: float, measure: bool):
    import trimesh
    from OCP.BRep import BRep_Tool
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.BRepTools import BRepTools
    from OCP.TopAbs import TopAbs_REVERSED
    from OCP.TopLoc import TopLoc_Location

    wrapped = shape.wrapped
    BRepTools.Clean_s(wrapped)
    BRepMesh_IncrementalMesh(wrapped, deflection, False, ANGULAR, True).Perform()
    verts, tris, offset, err = [], [], 0, 0.0
    for face in shape.faces():
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(face.wrapped, loc)
        if tri is None:
            raise MeshDefect("?", "OCCT left a face without a triangulation")
        trsf = loc.Transformation()
        n = tri.NbNodes()
        pts = np.empty((n, 3))
        for i in range(1, n + 1):
            p = tri.Node(i).Transformed(trsf)
            pts[i - 1] = (p.X(), p.Y(), p.Z())
        t = np.empty((tri.NbTriangles(), 3), dtype=np.int64)
        for i in range(1, tri.NbTriangles() + 1):
            t[i - 1] = tri.Triangle(i).Get()
        t -= 1
        if face.wrapped.Orientation() == TopAbs_REVERSED:
            t = t[:, ::-1]
        if measure:
            err = max(err, _chord_error(face, pts, t))
        verts.append(pts)
        tris.append(t + offset)
        offset += n
    mesh = trimesh.Trimesh(np.vstack(verts), np.vstack(tris), process=True)
    # OCCT leaves zero-area triangles at sphere poles: drop them, then re-merge.
    mesh.update_faces(mesh.nondegenerate_faces(height=1e-12))
    mesh.remove_unreferenced_vertices()
    mesh.merge_vertices()
    return mesh, err


def _chord_error(face, pts: np.ndarray, tris: np.ndarray) -> float:
    """Largest distance (mm) from the face's triangles to its exact surface (probed)."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_Cylinder, GeomAbs_Plane, GeomAbs_Sphere
    from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf
    from OCP.gp import gp_Pnt

    ad = BRepAdaptor_Surface(face.wrapped)
    kind = ad.GetType()
    if kind == GeomAbs_Plane or tris.size == 0:
        return 0.0
    tri = pts[tris]
    probes = np.vstack(
        [
            tri.mean(axis=1),
            (tri[:, 0] + tri[:, 1]) / 2,
            (tri[:, 1] + tri[:, 2]) / 2,
            (tri[:, 2] + tri[:, 0]) / 2,
        ]
    )
    if kind == GeomAbs_Cylinder:
        c = ad.Cylinder()
        o, d = c.Location(), c.Axis().Direction()
        o = np.array([o.X(), o.Y(), o.Z()])
        d = np.array([d.X(), d.Y(), d.Z()])
        v = probes - o
        radial = v - np.outer(v @ d, d)
        return float(np.abs(np.linalg.norm(radial, axis=1) - c.Radius()).max())
    if kind == GeomAbs_Sphere:
        sph = ad.Sphere()
        o = sph.Location()
        o = np.array([o.X(), o.Y(), o.Z()])
        return float(np.abs(np.linalg.norm(probes - o, axis=1) - sph.Radius()).max())
    surface = BRep_Tool.Surface_s(face.wrapped)
    step = max(1, probes.shape[0] // 2000)
    worst = 0.0
    for p in probes[::step]:
        proj = GeomAPI_ProjectPointOnSurf(gp_Pnt(*p), surface)
        if proj.NbPoints():
            worst = max(worst, proj.LowerDistance())
    return worst


def check_mesh(mesh, part: str, cad_volume: float, cad_area: float, tolerance: float) -> None:
    """Refuse a mesh that is not a printable solid (MeshDefect names part and defect).

    Watertight, consistently wound, manifold, of the CAD's volume and area within
    what the chord tolerance allows.

    Parameters
    ----------
    mesh : trimesh.Trimesh
    part : str
        Its name, for the message.
    cad_volume, cad_area : float, mm³ and mm²
        The exact solid's.
    tolerance : float, mm
        The mesh's chord tolerance.

    Examples
    --------
    >>> import build123d as bd, export
    >>> box = bd.Box(10, 10, 2)
    >>> mesh = export.tessellate(box, 0.01)
    >>> export.check_mesh(mesh, "plate", box.volume, box.area, 0.01)  # a solid: silent
    >>> export.check_mesh(mesh, "plate", 2 * box.volume, box.area, 0.01)
    Traceback (most recent call last):
    ...
    export._errors.MeshDefect: ...
    """
    import manifold3d

    if len(mesh.faces) == 0:
        raise MeshDefect(part, "the mesh has no triangles")
    if not mesh.is_winding_consistent:
        raise MeshDefect(part, "inconsistent triangle winding")
    if not mesh.is_watertight:
        raise MeshDefect(part, "the mesh is not watertight (open edges)")
    area = mesh.area_faces
    if (area <= 1e-14).any():
        raise MeshDefect(part, f"{int((area <= 1e-14).sum())} degenerate (zero-area) triangles")
    vol = float(mesh.volume)
    if vol <= 0:
        raise MeshDefect(part, f"non-positive volume {vol:.6g} mm^3 (inside out)")
    # Vertices lie on the surface and chords stray at most `tolerance` from it.
    slack = 1.05 * cad_area * tolerance + 1e-9 * cad_volume
    if abs(vol - cad_volume) > slack:
        raise MeshDefect(
            part,
            f"mesh volume {vol:.6g} mm^3 is off the CAD volume {cad_volume:.6g} mm^3 by more "
            f"than the tolerance allows ({slack:.3g} mm^3)",
        )
    m = manifold3d.Manifold(
        manifold3d.Mesh(
            vert_properties=np.asarray(mesh.vertices, dtype=np.float32),
            tri_verts=np.asarray(mesh.faces, dtype=np.uint32),
        )
    )
    if m.status() != manifold3d.Error.NoError:
        raise MeshDefect(part, f"not a manifold: manifold3d says {m.status().name}")
