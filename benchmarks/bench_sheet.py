"""The sheet level: one solve's time and error, against the strips, and an image on Dask.

Run:  .venv/bin/python benchmarks/bench_sheet.py [--quick]

Scene: the SI's braille dot (1.5 x 0.7 mm) at the middle of a 5 mm groove (4.5 mm
margins), the finger 8 mm long, three 1 mm strips 2 mm apart, the rig's fixed height
0.2 mm. Timed in the same process:

* the strips' answer at that position (``predict_image``, one pixel: the baseline);
* the sheet at tension ratios 0 and 1, to 1e-4 strain (the speed target: 1 s);
* at ratio 1 the sheet to 1e-3 / 1e-4 / 1e-5, each against the sheet to 1e-6 (its
  reference, with its own bound), and the strips' error against that reference
  (where y matters, the strips' answer is the sheet's at ratio 0);
* the "abc" window at 0.5 mm pixels (66 x 25 positions) at ratio 1, in this process
  (``workers=1``) and on two local Dask workers (the scaling; the same image on both);
* ``level="auto"`` on a smaller window at 1e-3 and ratios 0.1 / 0.3 / 1, against the
  sheet solved at every position (its baseline): time, positions solved, and the
  largest difference between the two images.

Writes benchmarks/results/sheet.json and sheet.png.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _measure import OUT, best_of, save

import strainmodel as sm

GROOVE = sm.notch_profile(5.0, margin=4.5)
FOOT = sm.Footprint.uniform(GROOVE, 8.0)
DOT = sm.BraillePlate.of_dots([(0.0, 0.0)])
AT = (-2.5, 0.0)
STRIPS, WIDTH = [-2.0, 0.0, 2.0], 1.0
PLACE = sm.FixedHeight(0.2)


def sheet(ratio: float, tol: float) -> sm.SheetSolution:
    return sm.solve_sheet(
        FOOT, DOT, AT, STRIPS, WIDTH, tension_ratio=ratio, placement=PLACE, tolerance=tol
    )


def strips() -> np.ndarray:
    img = sm.predict_image(GROOVE, DOT, AT, 0.5, 1, 1, STRIPS, strip_width=WIDTH,
                           width_samples=8, footprint=FOOT, placement=PLACE)  # fmt: skip
    return img[:, 0, 0]


def window(nx: int, ny: int, workers: int) -> tuple[float, np.ndarray]:
    plate = sm.BraillePlate("abc")
    t = time.perf_counter()
    img = sm.predict_image(
        GROOVE, plate, (-3.0, -3.0), 0.5, nx, ny, STRIPS, strip_width=WIDTH, footprint=FOOT,
        placement=PLACE, level="sheet", tension_ratio=1.0, tolerance=1e-4, workers=workers,
    )  # fmt: skip
    return time.perf_counter() - t, img


def auto_against_sheet(nx: int, ny: int) -> dict:
    """``level="auto"`` against ``level="sheet"`` per tension ratio, at 1e-3."""
    plate = sm.BraillePlate("abc")
    args = (GROOVE, plate, (-3.0, -3.0), 0.5, nx, ny, STRIPS)
    kw = dict(strip_width=WIDTH, footprint=FOOT, placement=PLACE, tolerance=1e-3)
    grid = (FOOT, plate, (-3.0, -3.0), 0.5, nx, ny, STRIPS, WIDTH)
    strips_img = sm.predict_image(*args, **kw)
    out = {}
    for ratio in (0.1, 0.3, 1.0):
        t = time.perf_counter()
        every = sm.predict_image(*args, level="sheet", tension_ratio=ratio, **kw)
        t_sheet = time.perf_counter() - t
        t = time.perf_counter()
        auto = sm.predict_image(*args, level="auto", tension_ratio=ratio, **kw)
        t_auto = time.perf_counter() - t
        _, _, solved = sm.sheet_image(
            *grid, tension_ratio=ratio, placement=PLACE, tolerance=1e-3, strips=strips_img
        )  # (again, for the count: the same choices)
        out[f"{ratio:g}"] = {
            "sheet_seconds": t_sheet,
            "auto_seconds": t_auto,
            "solved": int(solved.sum()),
            "positions": nx * ny,
            "max_difference": float(np.abs(auto - every).max()),
        }
        print(f"auto at ratio {ratio:g}: {t_auto:.3g} s against {t_sheet:.3g} s, "
              f"{int(solved.sum())} of {nx * ny} solved, off the sheet by "
              f"{out[f'{ratio:g}']['max_difference']:.2g}")  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a smoke run: a tiny window")
    quick = ap.parse_args().quick
    sheet(1.0, 1e-3)  # (imports)
    t_strips, s_strips = best_of(strips)
    one = {}
    for ratio in (0.0, 1.0):
        dt, s = best_of(lambda ratio=ratio: sheet(ratio, 1e-4))
        one[str(ratio)] = {"seconds": dt, "strain": s.strain.tolist(), "bound": s.bound.tolist(),
                           "nodes": s.nodes, "grids": s.grids}  # fmt: skip
        print(f"ratio {ratio:g}: {dt:.3g} s ({dt / t_strips:.3g}x the strips), "
              f"strain {s.strain.round(6)} bound {s.bound.max():.2g}")  # fmt: skip
    ref = sheet(1.0, 1e-6)
    chart = {}
    for tol in (1e-3, 1e-4, 1e-5):
        dt, s = best_of(lambda tol=tol: sheet(1.0, tol), repeats=1 if tol < 1e-4 else 3)
        chart[f"{tol:g}"] = {"seconds": dt, "error": float(np.abs(s.strain - ref.strain).max()),
                             "bound": float(s.bound.max())}  # fmt: skip
    strips_error = float(np.abs(s_strips - ref.strain).max())
    print(f"strips {t_strips:.3g} s, off the sheet at ratio 1 by {strips_error:.3g}; "
          f"reference bound {ref.bound.max():.2g}")  # fmt: skip
    nx, ny = (3, 2) if quick else (66, 25)
    runs = {}
    images = []
    for workers in (1, 2):
        dt, img = window(nx, ny, workers)
        runs[str(workers)] = {"seconds": dt, "per_position": dt / (nx * ny)}
        images.append(img)
        print(f"{nx} x {ny} window on {workers} worker(s): {dt:.3g} s", flush=True)
    auto = auto_against_sheet(*((3, 1) if quick else (8, 4)))
    result = {
        "strips_seconds": t_strips,
        "one_solve": one,
        "tolerances": chart,
        "reference": {"strain": ref.strain.tolist(), "bound": float(ref.bound.max())},
        "strips_error_at_ratio_1": strips_error,
        "window": {
            "nx": nx,
            "ny": ny,
            "workers": runs,
            "same_image": bool(np.array_equal(images[0], images[1])),
            "peak_strain": float(images[0].max()),
        },
        "auto": auto,
    }
    save("sheet", result)
    chart_png(result)


def chart_png(r: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b, c) = plt.subplots(1, 3, figsize=(13, 3.6))
    tols = r["tolerances"]
    a.loglog([v["seconds"] for v in tols.values()], [v["error"] for v in tols.values()], "o-",
             label="sheet (ratio 1), tolerance 1e-3 / 1e-4 / 1e-5")  # fmt: skip
    a.loglog([r["strips_seconds"]], [r["strips_error_at_ratio_1"]], "s",
             label="strips (no coupling)")  # fmt: skip
    a.set_xlabel("time per position, s")
    a.set_ylabel("largest strain error")
    a.legend(fontsize=7)
    w = r["window"]["workers"]
    b.bar(list(w), [v["seconds"] for v in w.values()])
    b.set_xlabel("workers (1: in one process; 2: on Dask)")
    b.set_ylabel(f"{r['window']['nx']} x {r['window']['ny']} window, s")
    auto = r["auto"]
    at = np.arange(len(auto))
    c.bar(at - 0.2, [v["sheet_seconds"] for v in auto.values()], 0.4, label="sheet everywhere")
    c.bar(at + 0.2, [v["auto_seconds"] for v in auto.values()], 0.4, label="auto")
    c.set_xticks(at, [f"r = {k}\n{v['solved']} of {v['positions']}" for k, v in auto.items()])
    c.set_ylabel("window at 1e-3, s")
    c.set_ylim(0, 1.3 * max(v["sheet_seconds"] for v in auto.values()))
    c.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT / "sheet.png", dpi=120)


if __name__ == "__main__":
    main()
