"""The model axis: each membrane level's error against the elastic one, and its time.

Run:  .venv/bin/python benchmarks/bench_levels.py [--quick]

Scenes: the SI's semicircle (r = 0.7 mm) across a 5 mm notch (101 positions, the
membrane lying on the notch's margins), at t = 0.3 mm and at t = 0.01 mm (3 %
pretension: bending lengths 0.5 and 0.017 mm); a cap (1.5 x 0.7 mm) under the groove5
CAD section; and a braille image (a window of "abc" under the quickscan CAD section,
3 strips, the rig's fixed height). Levels: the taut string (no thickness), the thick
membrane (offset curves), the elastic one (pretension too; the reference), and
``auto`` at tolerances 1e-3 / 1e-4 / 1e-6 (it minimises the energy only where bending
is estimated to change the thick answer by more). Each is timed in the same process;
the error is the largest strain difference from the elastic answer (absolute strain),
besides the level's own error bound.

Writes benchmarks/results/levels.json and levels.png.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from _measure import OUT, save

import fingerdesign as fd
import strainmodel as sm

ROOT = Path(__file__).resolve().parents[1]
T, EPS0 = 0.3, 0.03
LEVELS = {
    "taut": {},
    "thick": {"thickness": T},
    "elastic": {"thickness": T, "pretension": EPS0, "level": "elastic"},
}
TOLERANCES = (1e-3, 1e-4, 1e-6)


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def sweep_scene(finger, plate, shifts, t: float, **kw) -> dict:
    """Every level, and auto at each of TOLERANCES, over ``shifts``."""
    runs = {
        "taut": {},
        "thick": {"thickness": t},
        "elastic": {"thickness": t, "pretension": EPS0, "level": "elastic"},
    }
    for tol in TOLERANCES:
        runs[f"auto {tol:g}"] = {"thickness": t, "pretension": EPS0, "tolerance": tol}
    sm.sweep(finger, plate, shifts[:2], **kw, **runs["thick"])  # (imports, caches)
    out = {}
    for name, extra in runs.items():
        dt, sw = timed(lambda extra=extra: sm.sweep(finger, plate, shifts, **kw, **extra))
        out[name] = {
            "seconds": dt,
            "strain": sw.strain,
            "bound": sw.error_bound,
            "positions": int(shifts.size),
            "elastic_positions": int((sw.methods == "energy").sum()),
        }
    return out


def si_scene(n: int, t: float = T) -> dict:
    finger = sm.notch_profile(5.0)
    plate = sm.Plate([(sm.Semicircle(0.7), 0.0)])
    return sweep_scene(finger, plate, -np.linspace(0.0, 5.0, n), t, gauge=5.0)


def cad_scene(n: int) -> dict:
    design = fd.load_design(ROOT / "examples" / "groove5.toml")
    finger = fd.cached_build(design)
    prof = fd.section(finger, 0.0)
    kw = fd.solver_kwargs(finger, prof)
    plate = sm.Plate([(sm.SphericalCap(1.5, 0.7), 0.0)])
    return sweep_scene(prof, plate, np.linspace(-4.0, 4.0, n), T, **kw)


def braille_scene(quick: bool) -> dict:
    design = fd.load_design(ROOT / "examples" / "quickscan.toml")
    finger = fd.build(design)
    prof = fd.section(finger, 0.0)
    kw0 = fd.solver_kwargs(finger, prof)
    s, m = design.scan, design.membrane
    nx, ny = (6, 3) if quick else (s.nx, s.ny)
    plate = fd._records.braille_plate(design)
    foot = sm.Footprint.uniform(prof, design.finger.length)
    out = {}
    for name, kw in LEVELS.items():
        place = sm.FixedHeight(0.7 + kw.get("thickness", 0.0) - s.touch_depth)

        def run(kw=kw, place=place):
            return sm.predict_image(
                prof,
                plate,
                s.origin,
                s.pitch,
                nx,
                ny,
                m.strip_offsets,
                strip_width=0.0,
                footprint=foot,
                placement=place,
                **kw0,
                **kw,
            )

        dt, img = timed(run)
        out[name] = {
            "seconds": dt,
            "strain": img.ravel(),
            "bound": np.zeros(img.size),
            "positions": int(img.size),
        }
    return out


def summarise(scene: dict) -> dict:
    ref = scene["elastic"]["strain"]
    res = {}
    for name, r in scene.items():
        res[name] = {
            "seconds": r["seconds"],
            "positions": r["positions"],
            "ms_per_position": 1e3 * r["seconds"] / r["positions"],
            "max_error_vs_elastic": float(np.abs(r["strain"] - ref).max()),
            "max_own_bound": float(np.max(r["bound"])),
            "peak_strain": float(r["strain"].max()),
        }
        if "elastic_positions" in r:
            res[name]["elastic_positions"] = r["elastic_positions"]
    return res


def chart(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.2), constrained_layout=True)
    marks = {"taut": "o", "thick": "s", "elastic": "*"}
    for scene, color in zip(res, ("C0", "C1", "C2", "C3"), strict=True):
        for name, r in res[scene].items():
            err = max(r["max_error_vs_elastic"], r["max_own_bound"], 1e-7)
            mark = marks.get(name, "D")
            ax.scatter(r["seconds"], err, marker=mark, color=color, s=60 if mark != "D" else 30)
            ax.annotate(
                f"{name}",
                (r["seconds"], err),
                textcoords="offset points",
                xytext=(5, 3),
                fontsize=8,
            )
        ax.plot([], [], color=color, label=scene)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("max |strain - elastic| (elastic: its own bound)")
    ax.set_title(
        f"membrane levels, pretension {EPS0:.0%} (auto: diamonds, by tolerance)", fontsize=10
    )
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer positions")
    args = ap.parse_args()
    n = 21 if args.quick else 101
    res = {
        "SI semicircle, b = 5 mm": summarise(si_scene(n)),
        "SI semicircle, t = 0.01 mm": summarise(si_scene(11 if args.quick else 51, 0.01)),
        "cap under the groove5 CAD section": summarise(cad_scene(11 if args.quick else 41)),
        "braille window (quickscan)": summarise(braille_scene(args.quick)),
    }
    for scene, levels in res.items():
        print(scene)
        for name, r in levels.items():
            print(
                f"  {name:10s} {r['seconds']:7.3f} s ({r['ms_per_position']:6.2f} ms/position)  "
                f"max |d strain| vs elastic {r['max_error_vs_elastic']:.2e}  "
                f"own bound {r['max_own_bound']:.1e}"
            )
    OUT.mkdir(parents=True, exist_ok=True)
    save("levels", res)
    chart(res, OUT / "levels.png")
    print(f"wrote {OUT / 'levels.json'} and {OUT / 'levels.png'}")


if __name__ == "__main__":
    main()
