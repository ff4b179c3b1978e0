"""The 3-D viewer's embedded meshes, and to_trimesh."""

import base64
import json
import re

import numpy as np
import pytest
import trimesh

import export


def _decode(page: str) -> dict:
    import html

    attr = re.search(r'data-parts="([^"]*)"', page).group(1)
    return json.loads(html.unescape(attr))


def _u16(s: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(s), dtype="<u2")


def test_the_page_holds_the_meshes_to_a_fraction_of_a_micrometre():
    a = trimesh.creation.box((20.0, 14.0, 6.0))
    b = trimesh.creation.icosphere(subdivisions=2, radius=1.5)
    b.apply_translation((0.0, 0.0, -4.0))
    page = export.mesh_viewer({"body": a, "dot": b})
    data = _decode(page)
    lo, hi = np.array(data["lo"]), np.array(data["hi"])
    for part, mesh in zip(data["parts"], (a, b), strict=True):
        v = lo + _u16(part["v"]).reshape(-1, 3) / 65535 * (hi - lo)
        assert np.abs(v - mesh.vertices).max() <= (hi - lo).max() / 65535
        assert np.array_equal(_u16(part["t"]).reshape(-1, 3), mesh.faces)
    assert page == export.mesh_viewer({"body": a, "dot": b})  # the same bytes
    assert "http" not in page and "<script>" in page and 'id="view3d"' in page


def test_the_viewer_refuses_what_it_cannot_embed():
    with pytest.raises(export.ExportParameterError, match="meshes is empty"):
        export.mesh_viewer({})
    big = trimesh.creation.icosphere(subdivisions=7)  # 327680 triangles
    with pytest.raises(export.ExportParameterError, match="327680 triangles"):
        export.mesh_viewer({"ball": big})
    with pytest.raises(export.ExportParameterError, match="element_id"):
        export.mesh_viewer({"box": trimesh.creation.box()}, element_id='x" onload="')
    none = export.ViewMesh(np.zeros((3, 3)), np.zeros((0, 3), dtype=int))
    with pytest.raises(export.ExportParameterError, match="no triangles"):
        export.mesh_viewer({"nothing": none})
    tri = export.ViewMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])  # lists serve
    assert export.viewer_data({"empty": export.ViewMesh([], []), "tri": tri})["hi"][:2] == [1, 1]
    for bad, match in (
        (export.ViewMesh(np.eye(3), [[0, 1, 3]]), r"vertex index 3 outside its 3 vertices"),
        (export.ViewMesh(np.eye(3), [[0, 1, -1]]), r"vertex index -1 outside"),
        (export.ViewMesh(np.ones((3, 2)), [[0, 1, 2]]), r"vertices of shape \(3, 2\)"),
        (export.ViewMesh(np.eye(3), [[0.0, 1.0, 2.0]]), r"faces of shape \(1, 3\) \(float64\)"),
    ):
        with pytest.raises(export.ExportParameterError, match=match):
            export.mesh_viewer({"tri": tri, "bad": bad})


def test_a_view_mesh_is_shown_as_its_trimesh_is():
    """The same page from a ViewMesh as from the trimesh it holds the arrays of; the box
    is the triangles' (a vertex no triangle uses is left out of it, as trimesh does)."""
    box = trimesh.creation.box((2.0, 3.0, 4.0))
    ball = trimesh.creation.icosphere(subdivisions=1, radius=0.5)
    stray = np.vstack([ball.vertices, [[9.0, 9.0, 9.0]]])  # unused by any triangle
    view = {
        "box": export.ViewMesh(box.vertices, box.faces),
        "ball": export.ViewMesh(ball.vertices, ball.faces),
    }
    assert export.mesh_viewer(view) == export.mesh_viewer({"box": box, "ball": ball})
    loose = {**view, "ball": export.ViewMesh(stray, ball.faces)}
    assert export.viewer_data(loose)["hi"] == export.viewer_data(view)["hi"]


def test_to_trimesh_gives_a_checked_mesh_of_any_part():
    import build123d as bd

    part = bd.Box(10, 10, 2) - bd.Cylinder(2, 2)
    mesh = export.to_trimesh(part, tolerance=0.01, name="plate")
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume == pytest.approx(part.volume, rel=1e-3)
    assert mesh.metadata["chord_error_mm"] <= 0.01
    with pytest.raises(export.ExportParameterError, match="tolerance=5 mm"):
        export.to_trimesh(part, tolerance=5)
