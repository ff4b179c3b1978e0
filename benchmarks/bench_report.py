"""Time the predicted-response report of the default finger, stage by stage.

Run:  .venv/bin/python benchmarks/bench_report.py

Stages: build + section, the analyses (curves, ghosts, depth, selectivity), the SI
scan image (66 x 25 x 3 strips), and rendering the HTML. The baseline, in the same
process, is one matplotlib figure saved to PNG (what any report costs at least per
figure). Targets: image <= 1 s, report <= 5 s.

Writes benchmarks/results/report.json and benchmarks/results/report.png.
"""

from __future__ import annotations

import io
import time
from pathlib import Path

from _measure import OUT, save

import fingerdesign as fd
from fingerdesign import predict

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    design = fd.load_design(ROOT / "examples" / "groove5.toml")
    finger = fd.build(design)
    predict(design, finger=finger)  # warm-up
    t = time.perf_counter()
    pred = predict(design, finger=finger)
    total = time.perf_counter() - t
    t = time.perf_counter()
    page = fd.render_report(pred)
    render = time.perf_counter() - t
    t = time.perf_counter()
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    fig.savefig(io.BytesIO(), format="png")
    plt.close(fig)
    base = time.perf_counter() - t
    res = {
        "predict_s": total,
        "image_s": pred.seconds["image"],
        "render_s": render,
        "report_bytes": len(page),
        "baseline_one_png_s": base,
    }
    for k, v in res.items():
        print(f"{k:22s} {v:.3f}" if isinstance(v, float) else f"{k:22s} {v}")
    OUT.mkdir(parents=True, exist_ok=True)
    save("report", res)
    fig, ax = plt.subplots(figsize=(6, 2.8), constrained_layout=True)
    names = ["one PNG (baseline)", "scan image", "all analyses", "render HTML"]
    vals = [base, res["image_s"], total, render]
    ax.barh(names, vals)
    ax.axvline(1.0, ls=":", color="grey", label="image target 1 s")
    ax.axvline(5.0, ls="--", color="grey", label="report target 5 s")
    ax.set_xlabel("seconds (warm)")
    ax.legend(fontsize=8)
    fig.savefig(OUT / "report.png", dpi=100)
    print(f"wrote {OUT / 'report.json'} and {OUT / 'report.png'}")


if __name__ == "__main__":
    main()
