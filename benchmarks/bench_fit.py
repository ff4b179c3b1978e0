"""The fit of a scan on one core and on two: what the parallel Jacobian buys.

Run:  .venv/bin/python benchmarks/bench_fit.py

The virtual rig scans the demo's window (72 touches) of the default finger over its
twin world, then ``fd.compare_scan`` fits the world back, with the Jacobian's columns
(one image prediction each) in one process (the baseline, in the same run) and in 2
spawned ones, alternately, best of 2 each. Both must recover the same parameters.

Writes benchmarks/results/fit.json and benchmarks/results/fit.png.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from _measure import OUT, save

import fingerdesign as fd
from fingerdesign._pipelines import demo_scan, demo_window
from fingerdesign._rigrun import compare_scan


def main() -> None:
    design = fd.load_design(Path(__file__).resolve().parents[1] / "examples" / "groove5.toml")
    finger = fd.build(design)
    window = demo_window(design)
    with tempfile.TemporaryDirectory() as tmp:
        demo_scan(design, finger, Path(tmp) / "scan")
        times = {1: [], 2: []}
        found = {}
        for _ in range(2):
            for workers in (1, 2):
                t = time.perf_counter()
                _, cmp_ = compare_scan(Path(tmp) / "scan", window, finger=finger, workers=workers)
                times[workers].append(time.perf_counter() - t)
                f = cmp_.fit
                found[workers] = [round(v.value, 4) for v in f.plate_offset] + [
                    round(f.correlation, 5)
                ]
    assert found[1] == found[2], found
    one, two = min(times[1]), min(times[2])
    res = {
        "compare_and_fit_1_process_s": one,
        "compare_and_fit_2_processes_s": two,
        "speed_up": one / two,
        "plate_offset_and_correlation": found[2],
    }
    for k, v in res.items():
        print(f"{k:32s} {v}")
    save("fit", res)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.5, 2.4), layout="constrained")
    ax = fig.subplots()
    ax.barh(["1 process (baseline)", "2 processes"], [one, two])
    ax.set_xlabel("seconds (compare + fit of the demo scan)")
    ax.set_title(f"the parallel Jacobian: {one / two:.2f}x, the same answer", fontsize=9)
    fig.savefig(OUT / "fit.png", dpi=100)
    print(f"wrote {OUT / 'fit.json'} and {OUT / 'fit.png'}")


if __name__ == "__main__":
    main()
