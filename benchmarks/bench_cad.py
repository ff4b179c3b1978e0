"""Build and section times of every preset, warm, against a minimal build123d baseline.

Run:  .venv/bin/python benchmarks/bench_cad.py

For each design file in examples/ it times fd.build (all parts) and fd.section at
y = 0 (chord tolerance 1e-4 mm), best of several runs after a warm-up, and, in the
same process, a baseline: one Box minus one Box, and its section; and the test plate
(examples/plate_abc.toml: fd.build_plate, and fd.section of its top through the
braille row). It also times
`import build123d` and `import fingerdesign` in fresh interpreters (the CLI keeps
the first out of commands that need no CAD).

Writes benchmarks/results/cad.json and benchmarks/results/cad.png.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from _measure import OUT, save

import fingerdesign as fd

ROOT = Path(__file__).resolve().parents[1]


def best(fn, n=7):
    fn()
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts)


def import_time(module: str) -> float:
    code = f"import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout)


def main() -> None:
    import build123d as bd

    def baseline_build():
        return bd.Box(14, 20, 10) - bd.Box(5, 22, 2)

    part = baseline_build()
    plane = bd.Plane(origin=(0, 0, 0), x_dir=(1, 0, 0), z_dir=(0, -1, 0))
    result = {
        "baseline_build_s": best(baseline_build),
        "baseline_section_s": best(lambda: bd.section(part, plane)),
        "import_build123d_s": import_time("build123d"),
        "import_fingerdesign_s": import_time("fingerdesign"),
        "presets": {},
    }
    for path in sorted((ROOT / "examples").glob("*.toml")):
        try:
            design = fd.load_design(path)
        except fd.DesignError:  # a rig, DAQ, search or plate file: not a finger
            continue
        finger = fd.build(design)
        b = best(lambda d=design: fd.build(d), n=5)
        s = best(lambda f=finger: fd.section(f, 0.0, tolerance=1e-4))
        result["presets"][design.name] = {
            "build_s": b,
            "section_s": s,
            "parts": len(finger.solids),
            "profile_points": len(fd.section(finger, 0.0, tolerance=1e-4)),
        }
    spec = fd.load_plate_spec(ROOT / "examples" / "plate_abc.toml")
    plate = fd.build_plate(spec)["plate"]
    result["presets"][f"{spec.name} (test plate)"] = {
        "build_s": best(lambda: fd.build_plate(spec), n=3),
        "section_s": best(lambda: fd.section(plate, 18.0, tolerance=1e-4, side="top")),
        "parts": 1,
        "profile_points": len(fd.section(plate, 18.0, tolerance=1e-4, side="top")),
    }
    print(
        f"baseline (box - box): build {1e3 * result['baseline_build_s']:.1f} ms, "
        f"section {1e3 * result['baseline_section_s']:.1f} ms"
    )
    print(
        f"import build123d {result['import_build123d_s']:.2f} s, "
        f"import fingerdesign {result['import_fingerdesign_s']:.2f} s"
    )
    for name, r in result["presets"].items():
        print(
            f"{name:16s} build {1e3 * r['build_s']:7.1f} ms  section {1e3 * r['section_s']:6.1f} ms"
            f"  ({r['build_s'] / result['baseline_build_s']:.0f}x / "
            f"{r['section_s'] / result['baseline_section_s']:.0f}x baseline)"
        )
    OUT.mkdir(parents=True, exist_ok=True)
    save("cad", result)
    chart(result, OUT / "cad.png")
    print(f"wrote {OUT / 'cad.json'} and {OUT / 'cad.png'}")


def chart(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(result["presets"])
    build = [1e3 * result["presets"][n]["build_s"] for n in names]
    sect = [1e3 * result["presets"][n]["section_s"] for n in names]
    fig, ax = plt.subplots(figsize=(7.5, 4), constrained_layout=True)
    y = range(len(names))
    ax.barh([i + 0.2 for i in y], build, height=0.4, label="build (all parts)")
    ax.barh([i - 0.2 for i in y], sect, height=0.4, label="section at y = 0")
    ax.axvline(300, color="grey", ls=":", lw=1, label="target: 300 ms")
    ax.axvline(1e3 * result["baseline_build_s"], color="k", lw=0.8, label="baseline box - box")
    ax.set_yticks(list(y), names)
    ax.set_xlabel("warm time, ms (best of runs)")
    ax.set_title("fingerdesign: build and section times per preset")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
