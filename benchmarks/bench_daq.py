"""A DAQ recording of the SI's rig into images: chunked reading against loading it whole.

Run:  .venv/bin/python benchmarks/bench_daq.py [--quick]

A CSV in the SI's layout (time, three voltage columns, 500 Hz) with the seed's R code
layout (6999 samples per touch, 49 990 more per row, 99 + 1000 before the first
touch) is written to a temporary directory: the SI's 66 x 25 scan (12.7 million
rows, about 480 MB), or 20 x 10 touches with ``--quick``. ``rig.process_daq`` reads
it in chunks into a float32 memory map and cuts it; the baseline, in the same
process, is what the R code does: ``np.loadtxt`` of the whole file, then the same
peaks on the array in memory. Wall time of one run each, peak traced memory of
another (tracing slows it), and the most the CSV reader (pyarrow's streaming reader,
whose memory tracemalloc does not see) held at once.

Writes benchmarks/results/daq.json and daq.png.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from _measure import OUT, save, timed

import rig


def write_daq(path: Path, layout: rig.DAQLayout) -> None:
    """Touches of a rise and slow fall, the voltage of a 30 kOhm divider, in chunks."""
    n = layout.samples_needed()
    rng = np.random.default_rng(0)
    t = np.arange(layout.period) / layout.period
    shape = np.where(t < 0.1, 0.0, np.exp(-(t - 0.1) * 2.0))
    volts = np.full((n, 3), 2.5, dtype=np.float32)
    for a, b in layout.touches():
        r = 30.0 * (1 + rng.uniform(0, 0.2, 3)[None, :] * shape[:, None])
        volts[a:b] = 5.0 * r / (30.0 + r)
    with path.open("w") as fh:
        fh.write("Time,strip1,strip2,strip3\n")
        for a in range(0, n, 1 << 20):
            b = min(n, a + (1 << 20))
            block = np.column_stack([np.arange(a, b) / layout.rate_hz, volts[a:b]])
            np.savetxt(fh, block, delimiter=",", fmt=["%.4f", "%.6f", "%.6f", "%.6f"])


def baseline(path: Path, layout: rig.DAQLayout) -> np.ndarray:
    """The R code's way: the whole file in memory, then the peaks."""
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return rig.touch_peaks(data[:, 1:], layout.touches(), cutoff_hz=None)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="20 x 10 touches, not the SI's 66 x 25")
    args = ap.parse_args()
    layout = rig.DAQLayout(nx=20, ny=10) if args.quick else rig.DAQLayout()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scan.csv"
        t0 = time.perf_counter()
        write_daq(path, layout)
        t_write = time.perf_counter() - t0
        size = path.stat().st_size / 2**20
        import pyarrow as pa

        t_new, m_new, images = timed(lambda: rig.process_daq(path, layout, cutoff_hz=None))
        arrow = pa.default_memory_pool().max_memory()  # the CSV reader's, not traced
        t_old, m_old, peaks = timed(lambda: baseline(path, layout))
    n = layout.nx * layout.ny
    idx = np.arange(n)
    want = rig.assemble(peaks, idx % layout.nx, idx // layout.nx, layout.nx, layout.ny)
    diff = float(np.nanmax(np.abs(images.main - want)))  # float32 map vs float64 array
    res = {
        "touches": n,
        "rows": layout.samples_needed(),
        "file_mb": size,
        "write_s": t_write,
        "process_daq_s": t_new,
        "process_daq_peak_mb": m_new / 2**20,
        "process_daq_reader_mb": arrow / 2**20,
        "baseline_loadtxt_s": t_old,
        "baseline_loadtxt_peak_mb": m_old / 2**20,
        "max_abs_difference": diff,
    }
    for k, v in res.items():
        print(f"{k:26s} {v:.4g}" if isinstance(v, float) else f"{k:26s} {v}")
    OUT.mkdir(parents=True, exist_ok=True)
    save("daq", res)
    chart(res, OUT / "daq.png")
    print(f"wrote {OUT / 'daq.json'} and {OUT / 'daq.png'}")


def chart(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4))
    for label, key in [
        ("np.loadtxt whole (baseline)", "baseline_loadtxt"),
        ("rig.process_daq", "process_daq"),
    ]:
        ax.scatter(res[f"{key}_peak_mb"], res[f"{key}_s"], s=40)
        ax.annotate(label, (res[f"{key}_peak_mb"], res[f"{key}_s"]), fontsize=8)
    ax.set_xscale("log")
    ax.set_xlabel("peak traced memory (MB)")
    ax.set_ylabel("wall time (s)")
    ax.set_title(
        f"a DAQ file of {res['touches']} touches ({res['rows'] / 1e6:.1f} M rows, "
        f"{res['file_mb']:.0f} MB) into images",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(fig)


if __name__ == "__main__":
    main()
