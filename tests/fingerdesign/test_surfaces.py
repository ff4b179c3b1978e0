"""Surfaces from 3-D geometry: a printed plate's mesh and solid sectioned and imaged as
the analytic plate, height maps from files, an overhang hidden, bad files refused."""

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

import fingerdesign as fd
import strainmodel as sm

ROOT = Path(__file__).resolve().parents[2]
FINGER = sm.notch_profile(5.0, margin=4.5)
KW = dict(clamps=(-4.5, 9.5), gauge=5.0)


@pytest.fixture(scope="module")
def printed(tmp_path_factory):
    """The example plate exported as a printer would get it, and its dots' table."""
    out = tmp_path_factory.mktemp("plate")
    spec = fd.load_plate_spec(ROOT / "examples" / "plate_abc.toml")
    manifest = fd.export_plate(spec, out, tolerance=0.01, formats="stl")
    rec = manifest["parts"]["plate"]
    return {
        "spec": spec,
        "stl": out / rec["files"]["stl"]["file"],
        "chord": rec["chord_error_mm"],
        "plate": fd.load_plate(out / f"{spec.name}.plate.json"),
    }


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
        ("a.xyz", b"1 2 3", {}, "neither a mesh"),
        ("a.npy", "npy", {}, "needs its pitch"),
        ("a.npy", "npy", {"pitch": 0.1, "height_scale": -1}, r"height_scale=-1 mm"),
        ("a.npy", "npy", {"pitch": 0.0}, r"pitch \(x\)=0 mm"),
        ("a.csv", b"1,2\n3\n", {"pitch": 0.1}, "cannot be read as a height map"),
        ("a.stl", b"solid x\nnot a mesh\n", {}, "a.stl"),
    ],
)
def test_bad_surface_files_are_refused(tmp_path, name, content, kw, match):
    path = tmp_path / name
    if content == "npy":
        np.save(path, np.zeros((3, 3)))
    elif content is not None:
        path.write_bytes(content)
    with pytest.raises(fd.DesignError, match=match):
        fd.load_surface(path, **kw)
