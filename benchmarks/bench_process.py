"""Processing an SI-sized discrete scan: 1650 touches x 7000 samples x 3 strips.

Run:  .venv/bin/python benchmarks/bench_process.py

The samples (float32 volts, 139 MB) are written to a temporary file and processed
touch by touch from a memory map (bounded memory), against a baseline in the same
process that loads the whole recording into memory first. Peak traced memory is
measured with tracemalloc in a second run (tracing slows it). Target: at most 5 s.

Writes benchmarks/results/process.json.
"""

from __future__ import annotations

import json
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

import rig

OUT = Path(__file__).resolve().parents[1] / "benchmarks" / "results"
TOUCHES, SAMPLES, STRIPS, LEAD = 1650, 7000, 3, 500


def write_scan(path: Path) -> list[tuple[int, int]]:
    total = LEAD + TOUCHES * SAMPLES
    mm = np.lib.format.open_memmap(path, mode="w+", dtype=np.float32, shape=(total, STRIPS))
    t = np.arange(SAMPLES) / 500.0
    shape = np.where(t < 0.4, 0.0, np.exp(-(t - 0.4) / 3.0))
    rng = np.random.default_rng(0)
    mm[:LEAD] = 2.5
    for k in range(TOUCHES):
        a = LEAD + k * SAMPLES
        r = 30.0 * (1 + rng.uniform(0, 0.2, STRIPS)[None, :] * shape[:, None])
        mm[a : a + SAMPLES] = 5.0 * r / (30.0 + r)
    mm.flush()
    del mm
    return [(LEAD + k * SAMPLES, LEAD + (k + 1) * SAMPLES) for k in range(TOUCHES)]


def timed(fn):
    """Wall time of one run, then peak traced memory of another (tracing slows it)."""
    t = time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return dt, peak, out


def main() -> None:
    import scipy.signal  # noqa: F401  (imported once up front: not processing time)

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scan.npy"
        segs = write_scan(path)
        mapped = np.load(path, mmap_mode="r")
        t_map, m_map, peaks = timed(lambda: rig.touch_peaks(mapped, segs))
        t_mem, m_mem, peaks2 = timed(lambda: rig.touch_peaks(np.load(path), segs))
        t_filt, m_filt, _ = timed(lambda: rig.touch_peaks(mapped, segs, cutoff_hz=20.0))
    assert np.allclose(peaks, peaks2)
    res = {
        "touches": TOUCHES,
        "samples_per_touch": SAMPLES,
        "strips": STRIPS,
        "memmap_s": t_map,
        "memmap_peak_mb": m_map / 2**20,
        "memmap_lowpass_s": t_filt,
        "memmap_lowpass_peak_mb": m_filt / 2**20,
        "baseline_in_memory_s": t_mem,
        "baseline_in_memory_peak_mb": m_mem / 2**20,
    }
    for k, v in res.items():
        print(f"{k:28s} {v:.3f}" if isinstance(v, float) else f"{k:28s} {v}")
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "process.json").write_text(json.dumps(res, indent=2) + "\n")
    print(f"wrote {OUT / 'process.json'}")


if __name__ == "__main__":
    main()
