"""Surfaces from 3-D geometry: a printed plate's mesh and solid sectioned and imaged as
the analytic plate, height maps from files, an overhang hidden, bad files refused."""

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

import fingerdesign as fd
import strainmodel as sm

ROOT = Path(__file__).resolve().parents[2]
FINGER = sm.notch_profile(5.0, margin=4.5)
KW = dict(clamps=(-4.5, 9.5), gauge=5.0)
ABC = "examples/plate_abc.toml"


def exported(tmp_path_factory, example: str) -> dict:
    """An example plate exported as a printer would get it, and its table read back."""
    out = tmp_path_factory.mktemp("plate")
    spec = fd.load_plate_spec(ROOT / "examples" / example)
    manifest = fd.export_plate(spec, out, tolerance=0.01, formats="stl")
    rec = manifest["parts"]["plate"]
    return {
        "spec": spec,
        "manifest": manifest,
        "stl": out / rec["files"]["stl"]["file"],
        "chord": rec["chord_error_mm"],
        "plate": fd.load_plate(out / f"{spec.name}.plate.json"),
    }


@pytest.fixture(scope="module")
def printed(tmp_path_factory):
    return exported(tmp_path_factory, "plate_abc.toml")


def distance_to_plate(spec, x, y, z):
    """Each point's distance to the true plate top (its face, or a dot's sphere), mm."""
    t = spec.thickness
    d = np.abs(z - t)
    for xd, yd, base, h in spec.dots():
        R = (base**2 / 4 + h**2) / (2 * h)
        c = np.array([xd, yd, t + h - R])
        on = np.abs(np.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) - R)
        d = np.minimum(d, np.where(z > t - 1e-6, on, np.inf))
    return d


def test_a_plates_3mf_is_the_same_surface_as_its_stl(tmp_path):
    # 3MF is read by trimesh too (which needs networkx and lxml for it)
    spec = fd.load_plate_spec(ROOT / "examples" / "plate_abc.toml")
    fd.export_plate(spec, tmp_path, tolerance=0.01, formats="stl,3mf")
    three = fd.load_surface(tmp_path / f"{spec.name}.3mf")
    stl = fd.load_surface(next(tmp_path.glob("*.stl")))
    assert three.features == stl.features == len(spec.dots())
    x = np.linspace(0.0, spec.width, 4001)
    for y in (5.0, 18.0, 20.3):
        a, b = (
            three.section_features(y, 0.0, spec.width)[0],
            stl.section_features(y, 0.0, spec.width)[0],
        )
        # the same triangles, the STL's vertices rounded to float32
        np.testing.assert_allclose(np.interp(x, a.x, a.z), np.interp(x, b.x, b.z), atol=2e-5)


def test_a_mesh_plate_is_placed_by_its_corner(printed):
    s = fd.load_surface(printed["stl"], origin=(10.0, -3.0))
    assert s.extent == pytest.approx((10.0, 50.0, -3.0, 22.0))
    assert s.features == len(printed["spec"].dots()) and s.base_level == pytest.approx(2.0)


@pytest.mark.parametrize("y", [2.5, 5.0, 5.3, 13.3, 16.0, 17.5, 18.0, 18.6, 22.5, 24.0])
def test_mesh_sections_lie_on_the_printed_surface_and_find_its_dots(printed, y):
    s = fd.load_surface(printed["stl"])
    spec, plate = printed["spec"], printed["plate"]
    sec, ids = s.section_features(y, -2.0, 42.0)
    # Every vertex of the section is within the mesh's chord error of the true surface
    # (an STL's single precision adds a few 1e-7 mm).
    inside = (sec.x > 0) & (sec.x < 40)
    d = distance_to_plate(spec, sec.x[inside], np.full(inside.sum(), y), sec.z[inside] + 2.0)
    assert d.max(initial=0.0) <= printed["chord"] + 1e-5
    # Its features are the dots the analytic section cuts, with their heights.
    exact, dots = plate.section_features(y)
    tall = [
        k
        for k, (f, _) in enumerate(zip(exact.features, exact.centres, strict=False))
        if f.height > 2 * printed["chord"]
    ]
    runs = sm._placement.profile_features(sec)
    assert len(runs) == len(dots) >= len(tall)
    for (i, j), f, xc in zip(runs, exact.features, exact.centres, strict=True):
        assert sec.z[i : j + 1].max() == pytest.approx(f.height, abs=printed["chord"] + 1e-5)
        assert sec.x[i] == pytest.approx(xc - f.half_width, abs=0.2)
    assert len(set(ids)) == len(ids) and -1 not in ids


def test_a_built_plate_sections_as_its_mesh(printed):
    solid = fd.build_plate(printed["spec"])["plate"]
    a = fd.surface_of_solid(solid, tolerance=0.01)
    b = fd.load_surface(printed["stl"])
    for y in (5.0, 18.0, 22.5):
        sa, sb = a.section(y, -2.0, 42.0), b.section(y, -2.0, 42.0)
        q = np.linspace(0.0, 40.0, 4001)
        assert np.abs(sa.upper(q) - sb.upper(q)).max() < 0.05  # both within 0.01 of the truth
        assert sa.z.max() == pytest.approx(sb.z.max(), abs=0.02)


@pytest.mark.parametrize("placement", [sm.Riding(), sm.FixedHeight(0.4)], ids=["riding", "fixed"])
def test_the_printed_plates_mesh_images_as_its_analytic_plate(printed, placement):
    s = fd.load_surface(printed["stl"])
    args = ((4.0, 13.0), 0.25, 60, 24, [-2.0, 0.0, 2.0])
    exact = sm.predict_image(
        FINGER, printed["plate"], *args, strip_width=1.0, placement=placement, **KW
    )
    mesh = sm.predict_image(FINGER, s, *args, strip_width=1.0, placement=placement, **KW)
    # Within the solver's own bound for a surface sampled within the chord error, on the
    # lift and on the path: 2 pi e / gauge.
    assert np.abs(mesh - exact).max() <= 2 * math.pi * printed["chord"] / KW["gauge"]
    assert exact.max() > 0.01


def test_an_overhang_is_hidden_under_what_stands_over_it():
    # A rod lying on a slab, its axis along y: from above, its top half and sheer sides.
    slab = trimesh.creation.box((10.0, 6.0, 1.0))
    rod = trimesh.creation.cylinder(radius=1.0, height=6.0, sections=256)
    rod.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [1, 0, 0]))
    rod.apply_translation([0.0, 0.0, 1.5])  # resting on the slab's top (z = 0.5)
    s = fd.MeshSurface(trimesh.util.concatenate([slab, rod]), pitch=0.1)
    sec = s.section(3.0, -1.0, 11.0)
    x = np.linspace(4.0, 6.0, 201)[1:-1]
    circle = 1.0 + np.sqrt(np.maximum(1.0 - (x - 5.0) ** 2, 0.0))
    assert np.abs(sec.upper(x) - circle).max() < 2e-3
    assert float(sec.upper(3.9)) == 0.0 and float(sec.upper(6.1)) == 0.0
    assert s.features == 1


def test_height_maps_load_from_arrays_text_and_images(tmp_path):
    z = np.zeros((30, 40))
    z[10:20, 15:25] = 0.5
    np.save(tmp_path / "a.npy", z)
    np.savetxt(tmp_path / "a.csv", z, delimiter=",")
    import matplotlib.image

    matplotlib.image.imsave(tmp_path / "a.png", z / 0.5, cmap="gray", vmin=0.0, vmax=1.0)
    for name, scale in (("a.npy", 1.0), ("a.csv", 1.0), ("a.png", 0.5)):
        hm = fd.load_surface(tmp_path / name, origin=(1.0, 2.0), pitch=0.1, height_scale=scale)
        assert hm.extent == pytest.approx((1.0, 4.9, 2.0, 4.9)) and hm.features == 1
        assert hm.z.max() == pytest.approx(0.5, abs=1e-3)


@pytest.mark.parametrize(
    "name, content, kw, match",
    [
        ("none.stl", None, {}, "does not exist"),
        (".", None, {}, "is a directory, not a regular file"),
        ("a.xyz", b"1 2 3", {}, "neither a mesh"),
        ("a.npy", "npy", {}, "needs its pitch"),
        ("a.npy", "npy", {"pitch": 0.1, "height_scale": -1}, r"height_scale=-1 mm"),
        ("a.npy", "npy", {"pitch": 0.0}, r"pitch \(x\)=0 mm"),
        ("a.csv", b"1,2\n3\n", {"pitch": 0.1}, "cannot be read as a height map"),
        ("a.stl", b"solid x\nnot a mesh\n", {}, "a.stl"),
        (
            "a.obj",
            b"v 0 0 0\nv 1 0 nan\nv 0 1 0\nv 1 1 0\nf 1 3 4\nf 1 2 3\n",
            {},
            r"a.obj': 1 of its vertices are not finite \(the first: vertex 1\)",
        ),
        ("a.3mf", b"PK\x03\x04 not a zip", {}, "a.3mf' cannot be read as a mesh"),
        (
            "a.npy",
            np.ones((3, 3), complex),
            {"pitch": 0.1},
            "z must hold real heights in mm, not complex128 values",
        ),
        ("a.npy", np.array([["1", "2"], ["3", "4"]]), {"pitch": 0.1}, "not <U1 values"),
        ("a.npy", np.ones((3, 3), bool), {"pitch": 0.1}, "not bool values"),
        ("a.npy", np.full((3, 3), 1e300), {"pitch": 0.1}, r"z\[0, 0\]=1e\+300 mm is more than"),
        ("a.npy", "npy", {"pitch": 0.1, "height_scale": True}, r"height_scale=True mm must be"),
        ("a.csv", b"", {"pitch": 0.1}, r"z has shape \(0, 1\)"),
    ],
)
def test_bad_surface_files_are_refused(tmp_path, name, content, kw, match):
    path = tmp_path / name
    if isinstance(content, np.ndarray):
        np.save(path, content)
    elif content == "npy":
        np.save(path, np.zeros((3, 3)))
    elif content is not None:
        path.write_bytes(content)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a refusal is one line: no warning beside it
        with pytest.raises(fd.DesignError, match=match):
            fd.load_surface(path, **kw)


# -- plates of shapes beyond dots --------------------------------------------------------
@pytest.fixture(scope="module")
def shapes(tmp_path_factory):
    return exported(tmp_path_factory, "plate_shapes.toml")


def test_a_plate_of_shapes_is_one_solid_of_their_volumes(shapes):
    spec, rec = shapes["spec"], shapes["manifest"]["parts"]["plate"]
    vol = spec.width * spec.length * spec.thickness
    for _, s in spec.other_shapes():
        if isinstance(s, sm.Prism):
            vol += s.outline().area * s.height
        elif isinstance(s, sm.Ring):
            vol += math.pi * (s.outer**2 - s.inner**2) / 4 * s.height
        else:  # a rod: its circle's part above the plate, along its length
            r, rise = s.radius, s.radius - s.sink
            vol += (
                math.pi * r * r - (r * r * math.acos(rise / r) - rise * math.sqrt(r * r - rise**2))
            ) * s.length
    for _, _, d, h in spec.dots():
        vol += math.pi * h * (3 * (d / 2) ** 2 + h * h) / 6
    assert rec["cad_volume_mm3"] == pytest.approx(vol, rel=1e-6)
    plate = shapes["plate"]
    assert isinstance(plate, sm.ShapePlate) and len(plate.shapes) == 3 + 13 and len(plate.dots) == 3


@pytest.mark.parametrize(
    "y, what",
    [(30.0, "hex heads at 0, 15, 30 deg through their centres"), (31.7, "the heads off-centre"),
     (18.0, "rings through their holes"), (19.2, "the rings off-centre"), (20.6, "past a hole"),
     (8.0, "ridges and the rod"), (24.0, "the step")],
)  # fmt: skip
def test_mesh_sections_of_shapes_equal_their_exact_sections(shapes, y, what):
    import shapely

    exact, ids = shapes["plate"].section_features(y)
    mesh = fd.load_surface(shapes["stl"])
    sec, mids = mesh.section_features(y, -1.0, 61.0)
    a = exact.profile(-1.0, 61.0, 1e-5)
    gap = shapely.LineString(np.c_[a.x, a.z]).hausdorff_distance(
        shapely.LineString(np.c_[sec.x, sec.z])
    )
    # Flat-topped prisms mesh exactly; circles within the chord error, a wall's x moved by
    # at most twice that where the cut is not near the circle's edge.
    assert gap <= 2 * shapes["chord"] + 1e-5, what
    assert len(set(mids)) == len(set(ids)) and -1 not in mids


@pytest.mark.parametrize("placement", [sm.Riding(), sm.FixedHeight(0.5)], ids=["riding", "fixed"])
def test_the_shape_plates_mesh_images_as_its_exact_shapes(shapes, placement):
    mesh = fd.load_surface(shapes["stl"])
    args = ((-3.0 + 0.0123, 4.0123), 0.25, 240, 60, [-2.0, 0.0, 2.0])
    exact = sm.predict_image(
        FINGER, shapes["plate"], *args, strip_width=1.0, placement=placement, **KW
    )
    img = sm.predict_image(FINGER, mesh, *args, strip_width=1.0, placement=placement, **KW)
    err = np.abs(img - exact)
    bound = 2 * math.pi * shapes["chord"] / KW["gauge"]
    # Within the chord's bound but where a feature just meets a groove's corner (within
    # the chord error: the mesh may miss the touch or make it, and the strain jumps).
    assert (err > bound).mean() < 0.001 and np.median(err) < 1e-6
    assert exact.max() > 0.02


@pytest.mark.parametrize(
    "table, row, match",
    [
        ("hex", {"centre": [20, 20], "across_flats": 4.0}, r"hex\[0\].height is missing"),
        (
            "hex",
            {"centre": [20, 20], "across_flats": 4.0, "height": 1, "spin": 3},
            r"hex\[0\].spin is not a key",
        ),
        (
            "hex",
            {"centre": [1, 20], "across_flats": 4.0, "height": 1},
            "reaches past the plate's edge",
        ),
        (
            "rings",
            {"centre": [20, 20], "outer": 3.0, "inner": 2.6, "height": 0.5},
            "narrowest part is 0.2 mm",
        ),
        (
            "rings",
            {"centre": [20, 20], "outer": 3.0, "inner": 3.5, "height": 0.5},
            "Ring.inner=3.5 mm must be <",
        ),
        (
            "rods",
            {"centre": [20, 20], "radius": 1.0, "length": 5, "axis": "z"},
            r"rods\[0\]: Cylinder.axis='z'",
        ),
        (
            "rods",
            {"centre": [20, 20], "radius": 1.0, "length": 5, "sink": 0.01},
            "below the nozzle",
        ),
        (
            "ridges",
            {"origin": [5, 5], "count": 2.5, "pitch": 1, "width": 0.5, "length": 3, "height": 0.2},
            "count=2.5",
        ),
        (
            "hex",
            {"centre": [8, 10], "across_flats": 6.0, "height": 1},
            r"hex\[0\] and dots\[0\] overlap",
        ),
    ],
)
def test_bad_shapes_in_a_plate_spec_are_refused_naming_the_field(tmp_path, table, row, match):
    import tomli_w

    data = {
        "plate": {"width": 40.0, "length": 30.0},
        "fiducials": {"enabled": False},
        "dots": [{"origin": [8.0, 10.0], "diameters": [1.0], "heights": [0.3]}],
        table: [row],
    }
    path = tmp_path / "bad.toml"
    path.write_bytes(tomli_w.dumps(data).encode())
    with pytest.raises(fd.DesignError, match=match):
        fd.load_plate_spec(path)


def test_predict_images_a_surface_file_from_the_command_line(printed, tmp_path, capsys):
    from fingerdesign.cli import main

    design = ROOT / "examples" / "quickscan.toml"
    out = tmp_path / "r.html"
    argv = ["predict", str(design), "--out", str(out), "--surface", str(printed["stl"]),
            "--plate-origin", "0,-13"]  # fmt: skip
    assert main(argv) == 0
    page = out.read_text()
    assert "The surface &#x27;plate-abc_plate&#x27; (MeshSurface" in page
    # the same image as the printed plate's table at the same corner, to the chord's bound
    d = fd.load_design(design)
    table = printed["stl"].parent / "plate-abc.plate.json"
    mesh = fd.predict(d, plate=fd.surface_record(printed["stl"], (0.0, -13.0)))
    over_table = fd.predict(d, plate=fd.printed_plate(table, (0.0, -13.0))).image
    assert over_table.max() > 0.01
    bound = 2 * math.pi * printed["chord"] / mesh.kwargs["gauge"]
    assert np.abs(mesh.image - over_table).max() <= bound


@pytest.mark.parametrize(
    "extra, match",
    [
        (["--surface", "none.stl"], "surface file 'none.stl' does not exist"),
        (["--surface", "examples/plate_abc.toml"], "neither a mesh"),
        (["--surface", ABC, "--plate", ABC], "give one"),
        # a surface's options without one would be ignored: refused, naming the flag
        (["--surface-pitch", "0.5"], "--surface-pitch is for a --surface file: none was given"),
        (["--height-scale", "2"], "--height-scale is for a --surface file: none was given"),
    ],
)
def test_a_bad_surface_on_the_command_line_is_one_line(extra, match):
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-m", "fingerdesign", "predict", "examples/quickscan.toml",
         "--out", "r.html", *extra],
        capture_output=True, text=True, check=False, cwd=ROOT,
    )  # fmt: skip
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert match in out.stderr.strip().splitlines()[-1]


def test_the_virtual_rig_scans_a_surface_file_and_compare_fits_it(printed, tmp_path):
    # The twin lays the mesh off and turned (MeshSurface.varied), the fit finds it.
    rec = fd.surface_record(printed["stl"], (0.0, 0.0))
    d = fd.load_design(ROOT / "examples" / "quickscan.toml").with_(
        scan={"nx": 12, "ny": 3, "origin": (6.0, 16.5), "pitch": 0.5}
    )
    out = tmp_path / "scan"
    fd.scan_design(d, out, plate=rec)
    import rig

    assert rig.read_header(out)["plate"] == rec
    _, c, _ = fd.compare_report(out, d, tmp_path / "compare.html")
    assert c.fit.correlation > 0.9
    assert "The surface &#x27;plate-abc_plate&#x27;" in (tmp_path / "compare.html").read_text()


def test_a_mesh_varied_is_the_mesh_moved_and_turned_built_afresh(printed):
    """What a fit asks of a mesh at each step (varied, its turn kept from the call
    before) is what the mesh moved and turned by hand and built afresh images."""
    import pickle

    mesh = fd.load_surface(printed["stl"], pitch=0.1)
    tri = mesh._tri

    def afresh(offset, deg):  # the mesh turned about its corner, then moved, built anew
        c, s_ = math.cos(math.radians(deg)), math.sin(math.radians(deg))
        t = tri.copy()
        x, y = t[..., 0] - mesh.x0, t[..., 1] - mesh.y0
        t[..., 0], t[..., 1] = mesh.x0 + c * x - s_ * y, mesh.y0 + s_ * x + c * y
        t[..., :2] += offset
        faces = np.arange(t.size // 3).reshape(-1, 3)
        m = trimesh.Trimesh(t.reshape(-1, 3), faces, process=False)
        return fd.MeshSurface(m, 0.1, tuple(m.bounds[0, :2]), mesh.name)

    args = ((4.0, 13.0), 0.25, 30, 12, [-2.0, 0.0, 2.0])
    for offset, deg in (((0.3, -0.2), 0.5), ((0.1, 0.4), 0.5), ((-0.2, 0.0), -1.0)):
        got, want = mesh.varied(offset, deg), afresh(offset, deg)
        assert got.features == want.features and got.extent == pytest.approx(want.extent)
        a = sm.predict_image(FINGER, got, *args, strip_width=1.0, **KW)
        b = sm.predict_image(FINGER, want, *args, strip_width=1.0, **KW)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)
        assert a.max() > 0.01
    assert mesh._turn[0] == -1.0  # (the last turn kept, and not sent to a fit's workers)
    assert "_turn" not in pickle.loads(pickle.dumps(mesh)).__dict__


def test_a_height_map_and_a_mesh_turn_and_move_as_a_plate_does(printed):
    mesh = fd.load_surface(printed["stl"])
    moved = mesh.varied((1.0, -2.0), 0.0)
    assert moved.extent == pytest.approx((1.0, 41.0, -2.0, 23.0), abs=1e-6)
    turned = mesh.varied((0.0, 0.0), 30.0)  # about its corner, (0, 0)
    # the first dot's top, where the turn took it
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    x, y = printed["plate"].dots[0]
    xt, yt = c * x - s * y, s * x + c * y
    sec = turned.section(yt, xt - 3, xt + 3)
    assert float(sec.upper(xt)) == pytest.approx(printed["plate"].caps[0].height, abs=0.01)
    hm = sm.HeightMap(np.pad(np.ones((5, 5)), 5), 0.1, origin=(1.0, 1.0))
    t = hm.varied((0.5, 0.0), 90.0)
    assert t.features == 1 and float(t.z.max()) == pytest.approx(1.0)
    x0, _, y0, _ = t.extent
    assert (x0, y0) == pytest.approx((1.0 - 1.4 + 0.5, 1.0), abs=1e-9)
