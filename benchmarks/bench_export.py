"""Export time and triangle count against the chord tolerance, per preset.

Run:  .venv/bin/python benchmarks/bench_export.py

For the groove5 and bump presets it exports every part as STL (meshing with a
measured absolute chord error, checks, atomic writes) at several tolerances, and, in
the same process, times the baseline a user would reach for: build123d's own
export_stl of the body at its default (relative) tolerance.

Writes benchmarks/results/export.json and benchmarks/results/export.png.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from _measure import OUT, save

import export
import fingerdesign as fd

ROOT = Path(__file__).resolve().parents[1]
TOLERANCES = [0.1, 0.03, 0.01, 0.003, 0.001]


def main() -> None:
    import build123d as bd
    import trimesh

    result = {"tolerances_mm": TOLERANCES, "presets": {}}
    for name in ("groove5", "bump"):
        finger = fd.build(fd.load_design(ROOT / "examples" / f"{name}.toml"))
        rows = []
        for tol in TOLERANCES:
            with tempfile.TemporaryDirectory() as tmp:
                t = time.perf_counter()
                m = export.export_parts(finger.solids, tmp, tolerance=tol, formats="stl", name=name)
                dt = time.perf_counter() - t
            rows.append(
                {
                    "tolerance_mm": tol,
                    "seconds": dt,
                    "triangles": sum(p["triangles"] for p in m["parts"].values()),
                    "chord_error_mm": max(p["chord_error_mm"] for p in m["parts"].values()),
                }
            )
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "body.stl"
            t = time.perf_counter()
            bd.export_stl(finger.solids["body"], str(path))
            dt = time.perf_counter() - t
            tri = len(trimesh.load(path).faces)
        result["presets"][name] = {
            "rows": rows,
            "baseline_export_stl_body": {"seconds": dt, "triangles": tri},
        }
        base = result["presets"][name]["baseline_export_stl_body"]
        print(
            f"{name}: baseline build123d export_stl(body): {1e3 * base['seconds']:.1f} ms, "
            f"{base['triangles']} triangles (relative tolerance, no checks)"
        )
        for r in rows:
            print(
                f"  tolerance {r['tolerance_mm']:6g} mm: {1e3 * r['seconds']:8.1f} ms "
                f"{r['triangles']:8d} triangles, measured chord error "
                f"{r['chord_error_mm']:.2e} mm"
            )
    OUT.mkdir(parents=True, exist_ok=True)
    save("export", result)
    chart(result, OUT / "export.png")
    print(f"wrote {OUT / 'export.json'} and {OUT / 'export.png'}")


def chart(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for name, p in result["presets"].items():
        tol = [r["tolerance_mm"] for r in p["rows"]]
        a.loglog(tol, [r["seconds"] for r in p["rows"]], "o-", label=name)
        b.loglog(tol, [r["triangles"] for r in p["rows"]], "o-", label=name)
        b.loglog(
            tol,
            [r["chord_error_mm"] / t for r, t in zip(p["rows"], tol, strict=True)],
            "x:",
            label=f"{name}: measured error / tolerance",
        )
    a.set_xlabel("chord tolerance, mm")
    a.set_ylabel("export time (all parts, STL), s")
    b.set_xlabel("chord tolerance, mm")
    b.set_ylabel("triangles (all parts)")
    for ax in (a, b):
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(fontsize=8)
        ax.invert_xaxis()
    fig.suptitle("export: time and triangle count against the chord tolerance")
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
