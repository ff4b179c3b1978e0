"""The SI's baselines and filter on the twin (S18, S19), and streaking taken out.

Run:  .venv/bin/python benchmarks/bench_streaks.py [--quick]

The quickscan finger over "abc" (a 42 x 14 window of the letters, 0.5 mm pitch, 588
touches), scanned on the virtual rig at two touch depths (0.3 and 0.6 mm: S22d against S22b;
the rig's soft floor is 0.65 mm below contact) by the twin's sensor with its default history
(residual, streaking that grows with depth, conditioning), and by the same bench with
a sensor that forgets at once. Each recording is processed with the global baseline
(the SI's images), the per-touch one (S18), the history one (the residue read from
the recording and taken out), each also after the SI's Gaussian filter (sigma = 1 px,
S19). Measured per image: its correlation with the design's prediction (after the fine
alignment, as `compare` does) and with the fit to it (unfiltered images), its
correlation with the history-free recording's image (what the same bench would read
without a history), the streaks' share (the part of the image the history-free one,
scaled, lacks, over that one), and the dots' separation (where the history-free image
has two peaks along x with a valley between, how deep the valley is, as a share of
the peaks, in each image: streaks fill it). The history baseline's
processing time is compared with the global one's in the same process.

Writes benchmarks/results/streaks.json and streaks.png.
"""

from __future__ import annotations

import argparse
import itertools
import tempfile
import time
from pathlib import Path

import numpy as np
from _measure import OUT, finish

import fingerdesign as fd
import rig
from fingerdesign._predict import scan_image
from fingerdesign._records import plate_of
from fingerdesign._rigrun import plan_for, recorded_design
from fingerdesign._world import strain_field, virtual_rig

DEPTHS = (0.3, 0.6)  #: mm: shallower (S22d) and deeper (S22b); the soft floor is 0.65
METHODS = [(b, s) for b in ("global", "per_touch", "history") for s in (None, 1.0)]


def name(baseline: str, sigma) -> str:
    return baseline if sigma is None else f"{baseline} + sigma 1"


def corr(a, b) -> float:
    ok = np.isfinite(a) & np.isfinite(b)
    return float(np.corrcoef(a[ok], b[ok])[0, 1])


def streaks(img, clean) -> float:
    """The part of ``img`` that ``clean`` (least-squares scaled) lacks, over ``clean``."""
    ok = np.isfinite(img) & np.isfinite(clean)
    a, b = img[ok], clean[ok]
    k = (a * b).sum() / (b * b).sum()
    return float(np.abs(a - k * b).sum() / np.abs(k * b).sum())


def valleys(clean) -> list:
    """(strip, row, left peak, valley, right peak) along x where the history-free image
    has two peaks with a valley between them at least a fifth down (dots apart)."""
    out = []
    for k, img in enumerate(clean):
        for j, row in enumerate(img):
            up = np.flatnonzero((row[1:-1] >= row[:-2]) & (row[1:-1] > row[2:])) + 1
            for a, b in itertools.pairwise(up.tolist()):
                v = a + int(np.argmin(row[a : b + 1]))
                top = min(row[a], row[b])
                if top > 0.2 * np.nanmax(clean) and row[v] < 0.8 * top:
                    out.append((k, j, a, v, b))
    return out


def separation(img, where) -> float | None:
    """The valleys' mean depth below their peaks, as a share of the peaks (1 - v / peak).

    None where there are no valleys.
    """
    if not where:
        return None
    d = [1 - img[k, j, v] / min(img[k, j, a], img[k, j, b]) for k, j, a, v, b in where]
    return float(np.mean(d))


def depth_case(design, finger, depth: float, tmp: Path, fits=("global", "per_touch", "history")):
    d = design.with_(scan={"touch_depth": depth})
    twin = fd.Twin()
    field = strain_field(d, finger, twin=twin)
    model = rig.SensorModel(gauge_factor=twin.strip_gauge_factors(d))
    setup = rig.RigSetup()
    paths = {}
    for kind, m in (("history", model), ("clean", model.without_history())):
        paths[kind] = tmp / f"{depth}-{kind}"
        with virtual_rig(d, field, model=m) as sim:
            rig.run_scan(plan_for(d, setup), paths[kind], sim.port, sim.sensor.port, setup)
    variant, plate = recorded_design(paths["clean"], d)
    predicted = scan_image(variant, finger, plate_of(variant, plate))
    clean = rig.process_scan(paths["clean"]).main
    where = valleys(clean)
    out = {
        "methods": {},
        "valleys": len(where),
        "history_free_separation": separation(clean, where),
    }
    for baseline, sigma in METHODS:
        img = rig.process_scan(paths["history"], baseline=baseline, sigma=sigma)
        cmp_ = rig.compare_images(img.main, predicted, img.pitch)
        out["methods"][name(baseline, sigma)] = {
            "vs_prediction": cmp_.overall,
            "vs_history_free": corr(img.main, clean),
            "streaks": streaks(img.main, clean),
            "separation": separation(img.main, where),
        }
        if sigma is None and baseline in fits:  # the fit, as compare runs it (not filtered)
            fit = fd.fit_scan(img.main, variant, plate, finger, shift_mm=cmp_.shift_mm)
            out["methods"][name(baseline, sigma)]["vs_fit"] = fit.correlation
        if baseline == "history" and sigma is None:
            found = img.history[1]
            out["history_found"] = [bool(v) for v in found.found]
            out["history_decay_s"] = [None if np.isnan(v) else float(v) for v in found.decay_s]
    clean_h = rig.process_scan(paths["clean"], baseline="history")
    out["history_free_unchanged"] = bool(np.array_equal(clean_h.main, clean, equal_nan=True))
    out["history_free_streaks"] = streaks(rig.process_scan(paths["history"]).main, clean)

    def best(baseline):
        times = []
        for _ in range(3):
            t = time.perf_counter()
            rig.process_scan(paths["history"], baseline=baseline)
            times.append(time.perf_counter() - t)
        return min(times)

    out["global_s"], out["history_s"] = best("global"), best("history")
    return out


def chart(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    fig, axes = plt.subplots(1, 4, figsize=(17, 4.2), sharey=True)
    names = [name(b, s) for b, s in METHODS]
    for ax, key, title in (
        (axes[0], "vs_prediction", "1 - correlation with the prediction"),
        (axes[1], "vs_fit", "1 - correlation with the fit"),
        (axes[2], "vs_history_free", "1 - correlation with the history-free image"),
        (axes[3], "streaks", "the streaks' share"),
    ):
        for j, depth in enumerate(result["depths"]):
            case = result["cases"][str(depth)]["methods"]
            v = np.array([case[n].get(key, np.nan) for n in names], dtype=float)
            ax.barh(
                np.arange(len(names)) + 0.4 * j,
                v if key == "streaks" else 1.0 - v,
                height=0.4,
                label=f"touch depth {depth} mm",
            )
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_yticks(np.arange(len(names)) + 0.2, names)
        ax.set_title(title, fontsize=10)
    axes[0].legend(loc="upper left", bbox_to_anchor=(0.0, -0.12), ncol=2, fontsize=9)
    fig.suptitle("The twin's scan of abc: baselines (S18), filter (S19), history taken out")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="an 8 x 4 window, at one depth, one fit")
    args = ap.parse_args()
    design = fd.load_design(fd.example("quickscan.toml"))
    window = {"nx": 8, "ny": 4, "origin": [8.0, 6.0]} if args.quick else {}
    design = design.with_(scan=window or {"nx": 42, "ny": 14, "origin": [2.0, 3.0]})
    nx, ny = design.scan.nx, design.scan.ny
    finger = fd.cached_build(design)
    depths = DEPTHS[:1] if args.quick else DEPTHS
    fits = ("history",) if args.quick else ("global", "per_touch", "history")  # (a fit: 7 s)
    with tempfile.TemporaryDirectory() as tmp:
        cases = {str(d): depth_case(design, finger, d, Path(tmp), fits) for d in depths}
    result = {"window": [nx, ny], "depths": list(depths), "cases": cases}
    for depth, case in cases.items():
        for method, v in case["methods"].items():
            said = "  ".join(f"{k} {'-' if x is None else f'{x:.4f}'}" for k, x in v.items())
            print(f"{depth} mm {method:22s} {said}")
    finish("streaks", result, chart)


if __name__ == "__main__":
    main()
    print(f"(into {OUT})")
