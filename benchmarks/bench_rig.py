"""The rig's two estimators, speed against accuracy, each against a baseline run here.

Run:  .venv/bin/python benchmarks/bench_rig.py

1. The sensor clock -> host clock map that segments samples by motion events.
   Synthetic arrivals of an hour at 500 Hz (1.8 M samples, in chunks of 10 as a
   reader gets them): 1-3 ms of latency, and 2 % of chunks late by up to 0.3 s (a
   busy host). Baseline: a least-squares line through the arrival times (20 000
   points at a stride). Then lower envelopes: the line under the least area (a
   linear programme) of the earliest arrival in each of 20 000 blocks, our lower-hull
   edge of points at a stride, and of the blocks' earliest (ours, what
   ``ScanRecord.clock`` does). The same again where a slow start's backlog drains
   over the first 55 % of the hour (a reader that barely keeps up). Error: the
   largest error of a mapped sample time, ms.
2. Aligning the prediction to a measured image (SI-sized: 3 strips x 25 x 66) at a
   random sub-pixel offset, with noise. Baseline: the best integer shift. Ours:
   integer search, then Nelder-Mead on a cubic-spline shift. Error: of the shift, px.

Writes benchmarks/results/rig.json and rig.png.
"""

from __future__ import annotations

import time

import numpy as np
from _measure import OUT, save
from scipy.ndimage import shift

import rig
from rig.processing._compare import _corr, _shifted
from rig.scan._record import _block_minima, _lower_line


def clock_case(rng, backlog: bool = False):
    n = 500 * 3600
    t_us = np.arange(n, dtype=float) * 2000.0
    true = 50.0 + t_us * 1e-6 * (1 + 30e-6)  # a crystal 30 ppm fast
    chunk = np.arange(n) // 10
    late = rng.random(chunk[-1] + 1)
    lat = rng.uniform(0.001, 0.003, chunk[-1] + 1) + np.where(late < 0.02, late * 15, 0.0)
    # a chunk arrives when its last sample is in and the reader gets to it
    last = np.minimum((chunk + 1) * 10 - 1, n - 1)
    host = true[last] + lat[chunk]
    if backlog:  # 60 s behind at the start, caught up 55 % of the way through
        host = host + np.clip(60.0 * (1 - t_us / (0.55 * t_us[-1])), 0.0, None)
    return t_us, host, true


def least_area(t, h):
    """The line under every point with the least area between: a linear programme."""
    from scipy.optimize import linprog

    u = (t - t[0]) / (t[-1] - t[0])
    res = linprog([-u.sum(), -len(u)], A_ub=np.column_stack([u, np.ones_like(u)]), b_ub=h,
                  bounds=[(None, None)] * 2, method="highs")  # fmt: skip
    a, b = res.x
    return a / (t[-1] - t[0]), b - a * t[0] / (t[-1] - t[0])


def bench_clock(rng, backlog: bool = False) -> dict:
    t_us, host, true = clock_case(rng, backlog)
    step = len(t_us) // 20000
    t, h = t_us[::step], host[::step]
    slope = (host[-1] - host[0]) / (t_us[-1] - t_us[0])
    blocks = _block_minima(t_us, host, step, slope)

    out = {}
    for name, fit in (
        ("least squares (baseline)", lambda: np.polyfit(t, h, 1)),
        ("least area, block minima", lambda: least_area(*blocks)),
        ("hull edge, strided points", lambda: _lower_line(t, h)),
        ("hull edge, block minima (ours)", lambda: _lower_line(*blocks)),
    ):
        fit()  # warm
        t0 = time.perf_counter()
        for _ in range(5):
            a, b = fit()
        dt = (time.perf_counter() - t0) / 5
        err = np.abs(a * t_us + b - true).max()
        out[name] = {"seconds": dt, "max_error_ms": 1e3 * err}
    return out


def bench_align(rng) -> dict:
    ny, nx = 25, 66
    y, x = np.mgrid[0:ny, 0:nx]
    res = {"integer search (baseline)": [], "integer + Nelder-Mead (ours)": []}
    times = {k: 0.0 for k in res}
    for _ in range(12):
        pred = np.zeros((3, ny, nx))
        for k in range(3):
            for _ in range(4):
                cx, cy = rng.uniform(5, nx - 5), rng.uniform(4, ny - 4)
                pred[k] += 0.03 * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / 4.0)
        d = rng.uniform(-2, 2, 2)
        meas = np.stack([14 * shift(p, d, order=3) + 0.01 for p in pred])
        meas += rng.normal(0, 0.003, meas.shape)
        t0 = time.perf_counter()
        grid = [(i, j) for i in range(-3, 4) for j in range(-3, 4)]
        best = max(grid, key=lambda g: _corr(meas.ravel(), _shifted(pred, *g).ravel()))
        times["integer search (baseline)"] += time.perf_counter() - t0
        res["integer search (baseline)"].append(np.hypot(*(np.array(best) - d)))
        t0 = time.perf_counter()
        c = rig.compare_images(meas, pred, 0.5)
        times["integer + Nelder-Mead (ours)"] += time.perf_counter() - t0
        res["integer + Nelder-Mead (ours)"].append(np.hypot(*(np.array(c.shift_px)[::-1] - d)))
    return {k: {"seconds": times[k] / 12, "max_error_px": float(np.max(v))} for k, v in res.items()}


def main() -> None:
    rng = np.random.default_rng(7)
    res = {
        "clock": bench_clock(rng),
        "clock, slow start": bench_clock(rng, backlog=True),
        "align": bench_align(rng),
    }
    for part, rows in res.items():
        for name, r in rows.items():
            print(f"{part:6s} {name:30s} " + "  ".join(f"{k} {v:.4g}" for k, v in r.items()))
    OUT.mkdir(parents=True, exist_ok=True)
    save("rig", res)
    chart(res)
    print(f"wrote {OUT / 'rig.json'} and rig.png")


def chart(res: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, axes = plt.subplots(1, 3, figsize=(15, 3.8))
    parts = (
        ("clock", "max_error_ms", "ms"),
        ("clock, slow start", "max_error_ms", "ms"),
        ("align", "max_error_px", "px"),
    )
    for ax, (part, key, unit) in zip(axes, parts, strict=True):
        for name, r in res[part].items():
            ax.scatter(1e3 * r["seconds"], r[key], s=40)
            ax.annotate(name, (1e3 * r["seconds"], r[key]), fontsize=8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        lo, hi = ax.get_xlim()
        ax.set_xlim(lo / 1.5, hi * 6)  # room for the labels
        ax.set_xlabel("wall time (ms)")
        ax.set_ylabel(f"largest error ({unit})")
    axes[0].set_title("sensor clock -> host clock (1 h at 500 Hz)")
    axes[1].set_title("the same, a backlog draining for 33 min")
    axes[2].set_title("alignment of a 3 x 25 x 66 image")
    fig.tight_layout()
    fig.savefig(OUT / "rig.png", dpi=100, metadata={"Software": None})


if __name__ == "__main__":
    main()
