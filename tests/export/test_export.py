"""Export: meshes a slicer accepts, exact round trips, measured chord error, clean failures."""

import hashlib
import json
import math
import shutil
import subprocess
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest
import trimesh

import export
import fingerdesign as fd

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
PRESETS = ["groove5", "insert16", "printed_groove", "bump", "dovetail"]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = {}
    for name in PRESETS:
        d = fd.load_design(EXAMPLES / f"{name}.toml")
        f = fd.build(d)
        path = tmp_path_factory.mktemp(name)
        out[name] = (
            f,
            path,
            export.export_parts(f.solids, path, tolerance=0.01, name=name, turns=f.print_turns),
        )
    return out


@pytest.mark.debian
def test_slicer_is_installed_by_setup():
    assert shutil.which("prusa-slicer"), "scripts/setup installs Debian's prusa-slicer"


@pytest.mark.parametrize("name", PRESETS)
@pytest.mark.debian
def test_each_part_slices_with_prusaslicer(exported, name, tmp_path):
    _, path, manifest = exported[name]
    for part, rec in manifest["parts"].items():
        stl = path / rec["files"]["stl"]["file"]
        gcode = tmp_path / f"{part}.gcode"
        run = subprocess.run(
            [
                "prusa-slicer",
                "--export-gcode",
                str(stl),
                "--output",
                str(gcode),
                "--layer-height",
                "0.2",
                "--first-layer-height",
                "0.2",
            ],
            capture_output=True,
            text=True,
            check=False,
            timeout=120,
        )
        assert run.returncode == 0, run.stdout + run.stderr
        text = gcode.read_text()
        height = rec["bounding_box_mm"][1][2] - rec["bounding_box_mm"][0][2]
        layers = text.count(";LAYER_CHANGE")
        # One 0.2 mm layer per 0.2 mm of height; a last partial layer is rounded.
        assert abs(layers - height / 0.2) <= 0.5 + 1e-6, (part, height, layers)
        assert layers >= math.floor(round(height / 0.2, 6))


def test_parts_lie_flat_on_the_bed_in_mm(exported):
    finger, _, manifest = exported["insert16"]
    boxes = [rec["bounding_box_mm"] for rec in manifest["parts"].values()]
    for lo, _hi in boxes:
        assert lo[2] == pytest.approx(0.0, abs=1e-9)
    body = manifest["parts"]["body"]["bounding_box_mm"]
    assert body[1][2] - body[0][2] == pytest.approx(finger.design.finger.height)
    clamp = manifest["parts"]["clamp_left"]["bounding_box_mm"]
    assert clamp[1][2] - clamp[0][2] == pytest.approx(finger.design.membrane.clamp_plate_thickness)
    xs = sorted((lo[0], hi[0]) for lo, hi in boxes)  # side by side, not overlapping
    assert all(a[1] < b[0] for a, b in pairwise(xs))
    # turned as the finger says (its own knowledge, not export's): the body upside down
    assert manifest["parts"]["body"]["turn_deg"] == [180.0, 0.0, 0.0]
    assert manifest["parts"]["clamp_left"]["turn_deg"] == [0.0, 90.0, 0.0]


def test_a_part_prints_as_given_unless_turned(tmp_path):
    import build123d as bd

    slab = bd.Box(10, 20, 2)
    m = export.export_parts({"slab": slab}, tmp_path / "a", formats="stl")
    assert m["parts"]["slab"]["turn_deg"] == [0.0, 0.0, 0.0]
    lo, hi = np.array(m["parts"]["slab"]["bounding_box_mm"])
    np.testing.assert_allclose(hi - lo, [10, 20, 2], atol=1e-6)
    m = export.export_parts(
        {"slab": slab}, tmp_path / "b", formats="stl", turns={"slab": (0, 90, 0)}
    )
    lo, hi = np.array(m["parts"]["slab"]["bounding_box_mm"])
    np.testing.assert_allclose(hi - lo, [2, 20, 10], atol=1e-6)  # on its edge
    with pytest.raises(export.ExportParameterError, match="turns names 'lid'"):
        export.export_parts({"slab": slab}, tmp_path / "c", turns={"lid": (0, 0, 0)})
    with pytest.raises(export.ExportParameterError, match=r"turns\['slab'\]=\(0, 90\)"):
        export.export_parts({"slab": slab}, tmp_path / "c", turns={"slab": (0, 90)})


@pytest.mark.parametrize("name", PRESETS)
def test_stl_and_3mf_round_trip(exported, name):
    _, path, manifest = exported[name]
    import lib3mf

    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    model.QueryReader("3mf").ReadFromFile(str(path / manifest["files"]["3mf"]["file"]))
    objects = {}
    it = model.GetMeshObjects()
    while it.MoveNext():
        o = it.GetCurrentMeshObject()
        v = np.array([o.GetVertex(i).Coordinates[0:3] for i in range(o.GetVertexCount())])
        t = np.array([o.GetTriangle(i).Indices[0:3] for i in range(o.GetTriangleCount())])
        objects[o.GetName()] = trimesh.Trimesh(v, t, process=False)
    assert model.GetUnit() == lib3mf.ModelUnit.MilliMeter
    assert set(objects) == set(manifest["parts"])
    for part, rec in manifest["parts"].items():
        stl = trimesh.load(path / rec["files"]["stl"]["file"], file_type="stl")
        for mesh in (stl, objects[part]):
            assert mesh.is_watertight
            assert mesh.volume == pytest.approx(rec["mesh_volume_mm3"], rel=1e-5)
            np.testing.assert_allclose(mesh.bounds, rec["bounding_box_mm"], atol=1e-4)
        # and the mesh is the CAD solid, within the chord tolerance
        assert rec["mesh_volume_mm3"] == pytest.approx(rec["cad_volume_mm3"], rel=2e-3)


@pytest.mark.parametrize("name", PRESETS)
def test_step_reimports_with_the_same_volume(exported, name):
    import build123d as bd

    finger, path, manifest = exported[name]
    shape = bd.import_step(path / manifest["files"]["step"]["file"])
    want = sum(p.volume for p in finger.solids.values())
    assert shape.volume == pytest.approx(want, rel=1e-6)
    assert len(shape.solids()) == len(finger.solids)


def test_manifest_traces_the_print(exported):
    _, path, manifest = exported["groove5"]
    on_disk = json.loads((path / "groove5.manifest.json").read_text())
    assert on_disk == manifest
    assert on_disk["tolerance_mm"] == 0.01 and on_disk["versions"]["build123d"]
    for rec in on_disk["parts"].values():
        for e in rec["files"].values():
            data = (path / e["file"]).read_bytes()
            assert hashlib.sha256(data).hexdigest() == e["sha256"] and len(data) == e["bytes"]
    assert not list(path.glob("*.part"))


@pytest.mark.parametrize("radius", [0.5, 20.0])
@pytest.mark.parametrize("tol", [0.01, 0.002])
def test_chord_error_is_within_the_absolute_tolerance(radius, tol):
    """Measured on a cylinder and a sphere: triangle centroids and edge midpoints. (The
    sphere up to 2000 radii in a tolerance: at 10000 its 200 000 triangles took 9 s and
    tell no more; the cylinder goes there.)"""
    import build123d as bd

    shapes = [(bd.Cylinder(radius, radius), lambda p: np.abs(np.hypot(p[:, 0], p[:, 1]) - radius))]
    if radius / tol <= 2000:
        shapes.append((bd.Sphere(radius), lambda p: np.abs(np.linalg.norm(p, axis=1) - radius)))
    for shape, dist in shapes:
        mesh = export.tessellate(shape, tol)
        tri = mesh.triangles
        probes = np.vstack([tri.mean(axis=1), (tri[:, 0] + tri[:, 1]) / 2])
        if isinstance(shape, bd.Cylinder):  # only the curved side
            probes = probes[np.abs(np.abs(probes[:, 2]) - radius / 2) > 1e-9]
        err = dist(probes).max()
        assert err <= tol * 1.0001, (radius, tol, err)
        assert err > tol / 20  # and the tolerance was used, not a far finer mesh
        assert mesh.metadata["chord_error_mm"] == pytest.approx(err, rel=1e-6, abs=1e-12)


def test_coarser_tolerance_gives_fewer_triangles_despite_the_cache():
    import build123d as bd

    s = bd.Sphere(5.0)
    fine = len(export.tessellate(s, 0.005).faces)
    coarse = len(export.tessellate(s, 0.1).faces)
    assert coarse < fine / 5


def box_mesh():
    return trimesh.creation.box((2.0, 3.0, 4.0))


@pytest.mark.parametrize(
    ("spoil", "match"),
    [
        (lambda m: trimesh.Trimesh(m.vertices, m.faces[1:]), "not watertight"),
        (
            lambda m: trimesh.Trimesh(
                m.vertices, np.vstack([m.faces[:1, ::-1], m.faces[1:]]), process=False
            ),
            "inconsistent triangle winding",
        ),
        (lambda m: trimesh.Trimesh(m.vertices, m.faces[:, ::-1]), "non-positive volume"),
    ],
)
def test_defective_meshes_are_refused(spoil, match):
    with pytest.raises(export.MeshDefect, match=match) as info:
        export.check_mesh(spoil(box_mesh()), "body", 24.0, 52.0, 0.01)
    assert info.value.part == "body"


def test_a_mesh_of_the_wrong_volume_is_refused():
    with pytest.raises(export.MeshDefect, match=r"mesh volume 24 mm\^3 is off the CAD volume 30"):
        export.check_mesh(box_mesh(), "insert", 30.0, 52.0, 0.01)


def test_an_open_shape_writes_nothing(tmp_path):
    import build123d as bd

    box = bd.Box(2, 2, 2)
    open_shell = bd.Shell(box.faces()[1:])
    with pytest.raises(export.MeshDefect, match=r"part 'lid': .*nothing was written"):
        export.export_parts({"body": box, "lid": open_shell}, tmp_path / "out")
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


@pytest.mark.parametrize(
    ("kw", "exc", "match"),
    [
        ({"tolerance": 0.0}, export.ExportParameterError, r"tolerance=0 mm must be between"),
        ({"tolerance": "fine"}, export.ExportParameterError, r"tolerance='fine' must be a number"),
        ({"tolerance": 5.0}, export.ExportParameterError, r"tolerance=5 mm"),
        ({"formats": "stl,obj"}, export.ExportParameterError, r"formats=stl,obj must be"),
        ({"formats": ""}, export.ExportParameterError, r"formats=\(none\)"),
    ],
)
def test_bad_options_fail_before_any_work(tmp_path, kw, exc, match):
    import build123d as bd

    with pytest.raises(exc, match=match):
        export.export_parts({"body": bd.Box(1, 1, 1)}, tmp_path, **kw)
    assert not any(tmp_path.iterdir())


def test_unwritable_paths_fail_cleanly(tmp_path):
    import build123d as bd

    afile = tmp_path / "afile"
    afile.write_text("x")
    with pytest.raises(export.WriteError, match="it is a file, not a directory"):
        export.export_parts({"body": bd.Box(1, 1, 1)}, afile)
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if (locked / "probe").touch() is None:  # root ignores modes; use an impossible path
            (locked / "probe").unlink()
            target = Path("/proc/fingerdesign-cannot-write-here")
        else:  # pragma: no cover
            target = locked
        with pytest.raises(export.WriteError, match=r"cannot write (into )?'.*': ") as info:
            export.export_parts({"body": bd.Box(1, 1, 1)}, target)
        assert isinstance(info.value, OSError)
    finally:
        locked.chmod(0o700)


def test_atomic_write_leaves_nothing_when_it_fails(tmp_path):
    class Boom(bytes):
        def __len__(self):
            raise RuntimeError("disk pulled out")

    target = tmp_path / "f.stl"
    with pytest.raises(TypeError):
        export.atomic_write(target, object())
    assert not target.exists() and not list(tmp_path.iterdir())
    export.atomic_write(target, b"first")
    with pytest.raises(TypeError):
        export.atomic_write(target, object())
    assert target.read_bytes() == b"first" and len(list(tmp_path.iterdir())) == 1


def test_a_mesh_defect_pickles_as_itself():
    import pickle

    err = pickle.loads(pickle.dumps(export.MeshDefect("body", "not watertight")))
    assert (err.part, err.defect, str(err)) == (
        "body", "not watertight", "part 'body': not watertight; nothing was written",
    )  # fmt: skip
