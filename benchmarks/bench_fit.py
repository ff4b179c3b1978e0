"""The fit of a scan on one core and on two: what the parallel Jacobian buys.

Run:  .venv/bin/python benchmarks/bench_fit.py

The virtual rig scans the demo's window (72 touches) of the default finger over its
twin world, then ``fd.compare_scan`` fits the world back, with the Jacobian's columns
(one image prediction each) in one process (the baseline, in the same run), in 2
spawned for the fit, and in 2 started ahead (``fd.fit_workers``, as the demo starts
them during its scan), alternately, best of 2 each. All must recover the same
parameters.

Then the error bars: ``fd.fit_coverage`` over 24 twins drawn at random (``--twins``),
with the ideal sensor and with a sensor history drawn at random for each twin (the
history baseline first, as compare does), how often the truth lies within
one and two reported sigmas (about 68 % and 95 % for honest error bars).

Writes benchmarks/results/fit.json and benchmarks/results/fit.png.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from _measure import OUT, save

import fingerdesign as fd
from fingerdesign._pipelines import demo_scan, demo_window
from fingerdesign._rigrun import compare_scan


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--twins", type=int, default=24, help="twins per sensor for the coverage")
    twins = ap.parse_args().twins
    design = fd.load_design(Path(__file__).resolve().parents[1] / "examples" / "groove5.toml")
    finger = fd.build(design)
    window = demo_window(design)
    with tempfile.TemporaryDirectory() as tmp:
        demo_scan(design, finger, Path(tmp) / "scan")
        times = {"one": [], "two": [], "ahead": []}
        found = {}
        with fd.fit_workers(2) as pool:
            time.sleep(3.0)  # its processes started (the demo's scan lasts about as long)
            for _ in range(2):
                for name, workers in (("one", 1), ("two", 2), ("ahead", pool)):
                    t = time.perf_counter()
                    _, cmp_ = compare_scan(
                        Path(tmp) / "scan", window, finger=finger, workers=workers
                    )
                    times[name].append(time.perf_counter() - t)
                    f = cmp_.fit
                    found[name] = [round(v.value, 4) for v in f.plate_offset] + [
                        round(f.correlation, 5)
                    ]
    assert found["one"] == found["two"] == found["ahead"], found
    one, two, ahead = (min(times[k]) for k in ("one", "two", "ahead"))
    res = {
        "compare_and_fit_1_process_s": one,
        "compare_and_fit_2_processes_s": two,
        "compare_and_fit_2_started_ahead_s": ahead,
        "speed_up": one / two,
        "speed_up_started_ahead": one / ahead,
        "plate_offset_and_correlation": found["ahead"],
    }
    for k, v in res.items():
        print(f"{k:32s} {v}")
    res["coverage"] = {}
    for sensor in ("ideal", "history"):
        cov = fd.fit_coverage(window, twins=twins, sensor=sensor, seed=1, finger=finger)
        res["coverage"][sensor] = {
            **cov.summary(),
            "abs_z": sorted(round(float(abs(v)), 3) for v in cov.all_z),
            "poor_fits": int(sum(c < 0.999 for c in cov.correlations)),
        }
        print(sensor, res["coverage"][sensor]["within_1_sigma"],
              res["coverage"][sensor]["within_2_sigma"])  # fmt: skip
    save("fit", res)
    from matplotlib.figure import Figure
    from scipy.stats import norm

    fig = Figure(figsize=(9, 2.6), layout="constrained")
    ax, bx = fig.subplots(1, 2, width_ratios=(1, 1.2))
    ax.barh(["1 process (baseline)", "2 processes", "2 started ahead"], [one, two, ahead])
    ax.set_xlabel("seconds (compare + fit of the demo scan)")
    ax.set_title(
        f"the parallel Jacobian: {one / two:.2f}x, {one / ahead:.2f}x started ahead",
        fontsize=9,
    )
    k = np.linspace(0, 4, 200)
    bx.plot(k, 2 * norm.cdf(k) - 1, "k--", label="honest error bars")
    for sensor, c in res["coverage"].items():
        z = np.asarray(c["abs_z"])
        bx.step(z, np.arange(1, z.size + 1) / z.size, where="post",
                label=f"{sensor} sensor ({z.size} values)")  # fmt: skip
    bx.set_xlim(0, 4)
    bx.set_xlabel("|fitted - true| / reported sigma")
    bx.set_ylabel("share within")
    bx.set_title(f"the fit's error bars over {twins} twins drawn at random", fontsize=9)
    bx.legend(fontsize=7, loc="lower right")
    fig.savefig(OUT / "fit.png", dpi=100)
    print(f"wrote {OUT / 'fit.json'} and {OUT / 'fit.png'}")


if __name__ == "__main__":
    main()
