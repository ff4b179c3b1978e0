"""Speed against accuracy for every solver method, on the SI's scenes.

Run:  .venv/bin/python benchmarks/bench_solver.py [--quick]

Each scene is a sweep of a finger with a 5 mm notch (clamps at its corners, gauge
5 mm) across a feature, 1001 positions. Every method is run at several settings
(chord tolerance for "exact", grid size for "si_model" and "grid") and charted as
max absolute strain error against wall time for the whole sweep. The reference is
the closed form where the scene has one, else the exact solver at a 1e-10 strain
tolerance. The grid baseline (scipy L-BFGS-B per position) is timed on every 50th
position and its time scaled to the full sweep; the chart says so. All methods
run in one process, one after the other, so the ratios hold though absolute times
drift on shared machines.

Writes benchmarks/results/solver.json and benchmarks/results/solver.png.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
from _measure import OUT, save

import strainmodel as sm

B = 5.0
FINGER = sm.notch_profile(B)
KW = {"clamps": (0.0, B), "gauge": B}
CAP = sm.SphericalCap(1.5, 0.7)  # the SI's dots: ~1.5 mm base, 0.7 mm tall
SCENES = {
    "semicircle r=0.7": sm.Plate([(sm.Semicircle(0.7), 0.0)]),
    "braille cap 1.5x0.7": sm.Plate([(CAP, 0.0)]),
    "rectangle 1.0x0.7": sm.Plate([(sm.Rectangle(1.0, 0.7), 0.0)]),
    "two dots 2.4 apart": sm.Plate([(CAP, -1.2), (CAP, 1.2)]),
}


def timed(fn, repeats):
    best = np.inf
    out = None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def strains(plate, shifts, method, **opts):
    try:
        return sm.sweep(FINGER, plate, shifts, **KW, method=method, **opts).strain
    except sm.MethodNotApplicable as err:
        return err


def run(quick: bool) -> dict:
    n = 201 if quick else 1001
    shifts = np.linspace(-B - 1.0, 1.0, n)  # the feature crosses the whole notch
    sub = shifts[:: 50 if not quick else 40]
    rows = []
    for name, plate in SCENES.items():
        has_closed = len(plate) == 1
        ref_method = "closed_form" if has_closed else "exact"
        reference = sm.sweep(FINGER, plate, shifts, **KW, method=ref_method, tolerance=1e-10)
        ref = reference.strain

        def record(method, setting, seconds, got, positions, name=name, ref=ref):
            if isinstance(got, Exception):
                rows.append(
                    {"scene": name, "method": method, "setting": setting, "refused": str(got)}
                )
                return
            idx = np.searchsorted(shifts, positions)
            err = float(np.abs(got - ref[idx]).max())
            rows.append(
                {
                    "scene": name,
                    "method": method,
                    "setting": setting,
                    "seconds": seconds * n / positions.size,
                    "measured_on": positions.size,
                    "max_error": err,
                    "per_position_us": 1e6 * seconds / positions.size,
                }
            )

        reps = 3 if quick else 7
        if has_closed:
            t, got = timed(lambda p=plate: strains(p, shifts, "closed_form"), reps)
            record("closed_form", "-", t, got, shifts)
        t, got = timed(lambda p=plate: strains(p, shifts, "auto"), reps)
        record("auto", "tolerance 1e-6", t, got, shifts)
        for tol in [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8]:
            t, got = timed(
                lambda p=plate, tol=tol: strains(p, shifts, "exact", tolerance=tol), reps
            )
            record("exact", f"tolerance {tol:g}", t, got, shifts)
        for pts in [501, 2001, 8001]:
            t, got = timed(lambda p=plate, k=pts: strains(p, shifts, "si_model", grid_points=k), 1)
            record("si_model", f"{pts} points", t, got, shifts)
        for pts in [51, 201, 401] if not quick else [51, 201]:
            t, got = timed(lambda p=plate, k=pts: strains(p, sub, "grid", grid_points=k), 1)
            record("grid", f"{pts} points", t, got, sub)
    return {"positions": n, "rows": rows}


def targets(result: dict) -> dict:
    rows = [r for r in result["rows"] if "seconds" in r]
    semi = [r for r in rows if r["scene"] == "semicircle r=0.7"]
    exact = sorted((r for r in semi if r["method"] == "exact"), key=lambda r: r["seconds"])
    ok6 = [r for r in exact if r["max_error"] <= 1e-6]
    grid = min((r for r in semi if r["method"] == "grid"), key=lambda r: r["max_error"])
    match = [r for r in exact if r["max_error"] <= grid["max_error"]]
    autos = [r for r in rows if r["method"] == "auto" and r["scene"] != "two dots 2.4 apart"]
    return {
        "exact_1e-6_ms": 1e3 * ok6[0]["seconds"] if ok6 else None,
        "exact_1e-6_setting": ok6[0]["setting"] if ok6 else None,
        "speedup_vs_grid_at_equal_accuracy": grid["seconds"] / match[0]["seconds"]
        if match
        else None,
        "grid_best_error": grid["max_error"],
        "auto_us_per_position_primitives": max(r["per_position_us"] for r in autos),
    }


def chart(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = list(SCENES)
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5), constrained_layout=True)
    styles = {
        "closed_form": ("k", "*"),
        "auto": ("tab:green", "D"),
        "exact": ("tab:blue", "o"),
        "si_model": ("tab:red", "s"),
        "grid": ("tab:orange", "^"),
    }
    for ax, scene in zip(axes.flat, scenes, strict=True):
        for method, (colour, marker) in styles.items():
            pts = [r for r in result["rows"] if r["scene"] == scene and r["method"] == method]
            done = [r for r in pts if "seconds" in r]
            if done:
                t = [r["seconds"] for r in done]
                e = [max(r["max_error"], 1e-16) for r in done]
                label = method + (" (scaled from a subset)" if method == "grid" else "")
                ax.plot(t, e, marker=marker, color=colour, label=label, lw=1)
            elif pts:
                ax.plot([], [], marker="x", color=colour, ls="", label=f"{method}: refuses")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"{scene} ({result['positions']} positions)")
        ax.set_xlabel("wall time for the sweep, s")
        ax.set_ylabel("max |strain error|")
        ax.axhline(1e-6, color="grey", lw=0.5, ls=":")
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("strainmodel: speed against accuracy (5 mm notch, clamps at the corners)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer positions and settings")
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    result = run(args.quick)
    result["targets"] = targets(result)
    result["machine"] = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "processor": platform.machine(),
    }
    for r in result["rows"]:
        if "seconds" in r:
            print(
                f"{r['scene']:22s} {r['method']:12s} {r['setting']:18s} "
                f"{1e3 * r['seconds']:10.2f} ms  err {r['max_error']:.2e}"
            )
        else:
            print(f"{r['scene']:22s} {r['method']:12s} {r['setting']:18s}  refuses")
    print(json.dumps(result["targets"], indent=2))
    save("solver", result)
    chart(result, OUT / "solver.png")
    print(f"wrote {OUT / 'solver.json'} and {OUT / 'solver.png'}")


if __name__ == "__main__":
    main()
