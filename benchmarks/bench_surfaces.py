"""Surfaces from meshes: sections of a printed plate's STL, and its image against the
analytic plate's.

Run:  .venv/bin/python benchmarks/bench_surfaces.py

The example test plate (examples/plate_abc.toml) is exported as an STL of about 200 000
triangles (chord error 0.0005 mm). In the same process:

* its sections for 3 strips x 25 rows (and x 3 samples across each strip's width, as an
  image averages them) by ``MeshSurface.sections`` (each triangle cut only by the planes
  it spans, then one upper envelope for all of them), against
  ``trimesh.intersections.mesh_multiplane`` for the same planes (the section lines only,
  no envelope): the well-kept library's way;
* the mesh read as a surface (trimesh's load, then its 0.05 mm grid for the lift);
* a scan image of the plate's braille (0.25 mm pitch, 3 strips 1 mm wide) over the mesh
  and over the analytic plate its ``NAME.plate.json`` describes, and their difference
  against the bound a surface sampled within the chord error allows (2 pi e / gauge).

Writes benchmarks/results/surfaces.json and benchmarks/results/surfaces.png.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np
from _measure import ROOT, best_of, finish

import fingerdesign as fd
import strainmodel as sm

TOLERANCE = 0.0005  #: mm: about 200 000 triangles for the example plate


def run() -> dict:
    import trimesh

    tmp = Path(tempfile.mkdtemp())
    spec = fd.load_plate_spec(ROOT / "examples" / "plate_abc.toml")
    manifest = fd.export_plate(spec, tmp, tolerance=TOLERANCE, formats="stl")
    rec = manifest["parts"]["plate"]
    stl = tmp / rec["files"]["stl"]["file"]
    t = time.perf_counter()
    surface = fd.load_surface(stl)
    t_load = time.perf_counter() - t
    strips = np.array([-2.0, 0.0, 2.0])
    rows = 13.0 + 0.4 * np.arange(25)  # over the braille
    ys = (rows[:, None] + strips[None, :]).ravel()
    nodes = np.polynomial.legendre.leggauss(3)[0] * 0.5
    ys_wide = (ys[:, None] + nodes[None, :]).ravel()
    surface.sections(ys[:3], -1.0, 41.0)  # warm
    t75, secs = best_of(lambda: surface.sections(ys, -1.0, 41.0))
    t225, _ = best_of(lambda: surface.sections(ys_wide, -1.0, 41.0))
    mesh = trimesh.load(str(stl), force="mesh")
    mesh.apply_translation(-mesh.bounds[0] * [1, 1, 0])
    t_tm, _ = best_of(
        lambda: trimesh.intersections.mesh_multiplane(mesh, [0, 0, 0], [0, 1, 0], np.sort(ys)), 1
    )

    plate = fd.load_plate(tmp / f"{spec.name}.plate.json")
    finger = sm.notch_profile(5.0, margin=4.5)
    kw = dict(clamps=(-4.5, 9.5), gauge=5.0, strip_width=1.0)
    args = ((4.0, 13.0), 0.25, 104, 40, list(strips))
    sm.predict_image(finger, plate, (4.0, 13.0), 0.25, 4, 2, list(strips), **kw)  # warm
    out = {}
    for name, place in (("riding", sm.Riding()), ("fixed", sm.FixedHeight(0.4))):
        t_a, exact = best_of(
            lambda p=place: sm.predict_image(finger, plate, *args, placement=p, **kw), 2
        )
        t_m, img = best_of(
            lambda p=place: sm.predict_image(finger, surface, *args, placement=p, **kw), 2
        )
        out[name] = {
            "analytic_plate_s": t_a,
            "mesh_s": t_m,
            "ratio": t_m / t_a,
            "max_difference": float(np.abs(img - exact).max()),
            "peak_strain": float(exact.max()),
        }
    return {
        "triangles": int(rec["triangles"]),
        "chord_error_mm": float(rec["chord_error_mm"]),
        "load_surface_s": t_load,
        "sections_75_s": t75,
        "sections_225_s": t225,
        "section_vertices_75": int(sum(len(s) for s in secs)),
        "trimesh_multiplane_75_s": t_tm,
        "speedup_vs_trimesh": t_tm / t75,
        "image_pixels": (104 * 40 * 3),
        "difference_bound": 2 * math.pi * float(rec["chord_error_mm"]) / 5.0,
        "image": out,
    }


def chart(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.2))
    rows = [
        ("trimesh multiplane, 75", res["trimesh_multiplane_75_s"]),
        ("MeshSurface.sections, 75", res["sections_75_s"]),
        ("MeshSurface.sections, 225", res["sections_225_s"]),
        ("load_surface (grid)", res["load_surface_s"]),
    ]
    y = np.arange(len(rows))
    a.barh(y, [t for _, t in rows], color=["#999999", "#3070b0", "#3070b0", "#70a0d0"])
    for k, (_, t) in enumerate(rows):
        a.annotate(f"{t * 1e3:.0f} ms", (t, k), xytext=(4, 0), textcoords="offset points",
                   va="center", fontsize=8)  # fmt: skip
    a.set_yticks(y, [label for label, _ in rows], fontsize=8)
    a.set_xlim(right=max(t for _, t in rows) * 1.4)
    a.set_xlabel("s")
    a.set_title(f"sections of a {res['triangles']:,}-triangle plate STL", fontsize=10)
    img = res["image"]
    labels = list(img)
    x = np.arange(len(labels))
    b.bar(x - 0.2, [img[k]["analytic_plate_s"] for k in labels], 0.4, label="analytic plate")
    b.bar(x + 0.2, [img[k]["mesh_s"] for k in labels], 0.4, label="its STL")
    for k, name in enumerate(labels):
        b.annotate(f"x{img[name]['ratio']:.2f}, diff {img[name]['max_difference']:.1e}",
                   (k, img[name]["mesh_s"]), ha="center", va="bottom", fontsize=8)  # fmt: skip
    b.set_xticks(x, labels)
    b.set_ylabel("s")
    b.set_title(f"a {res['image_pixels']}-pixel image (bound {res['difference_bound']:.1e})",
                fontsize=10)  # fmt: skip
    b.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    finish("surfaces", run(), chart)


if __name__ == "__main__":
    main()
