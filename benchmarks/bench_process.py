"""Processing an SI-sized discrete scan: 1650 touches x 7000 samples x 3 strips.

Run:  .venv/bin/python benchmarks/bench_process.py

The samples (float32 volts, 139 MB) are written to a temporary file and processed
touch by touch from a memory map (bounded memory), against a baseline in the same
process that loads the whole recording into memory first. Then the same scan as a
recorded scan directory (``rig.run_scan``'s format: 28-byte sample records, 323 MB,
and the motion events) goes through ``rig.process_scan``: the clock fit, the
segmentation by events, ADC counts to volts, peaks and the image. Peak traced memory
is measured with tracemalloc in a second run (tracing slows it). Target: at most 5 s.

Writes benchmarks/results/process.json and process.png.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
from _measure import OUT, save, timed

import rig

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


def write_recording(path: Path, volts: np.ndarray) -> None:
    """The scan as run_scan records it: scan.json, events.jsonl, samples.bin."""
    path.mkdir()
    n = volts.shape[0]
    plan = {"kind": "discrete", "origin": [0.0, 0.0], "pitch": 0.5, "nx": 66, "ny": 25}
    plan |= {"z_contact": 0.0, "touch_depth": 0.5, "clearance": 1.0, "dwell": 13.0}
    plan["feed"] = 600.0
    head = {"format": "fingerdesign-scan 1", "plan": plan, "sensor": {"strips": STRIPS}}
    head["sensor"]["rate_hz"] = 500
    (path / "scan.json").write_text(json.dumps(head))
    t0 = 100.0  # host clock at the first sample; 2 ms per sample; 1-5 ms latency
    ev = [{"e": "session", "t": t0 - 1, "s": 1}, {"e": "baseline_start", "t": t0, "s": 1}]
    ev.append({"e": "baseline_done", "t": t0 + LEAD * 0.002, "s": 1})
    for k in range(TOUCHES):
        a, b = LEAD + k * SAMPLES, LEAD + (k + 1) * SAMPLES
        ev.append({"e": "touch_start", "t": t0 + a * 0.002 - 1e-4, "s": 1, "i": k}
                  | {"ix": k % 66, "iy": k // 66})  # fmt: skip
        ev.append({"e": "touch_done", "t": t0 + (b - 1) * 0.002, "s": 1, "i": k})
    ev.append({"e": "finished", "t": t0 + n * 0.002, "s": 1})
    (path / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in ev))
    dt = rig.scan._record.sample_dtype(STRIPS)
    rng = np.random.default_rng(1)
    last = -np.inf
    with (path / "samples.bin").open("wb") as fh:
        for a in range(0, n, 1 << 20):
            b = min(n, a + (1 << 20))
            rec = np.zeros(b - a, dtype=dt)
            k = np.arange(a, b)
            rec["session"], rec["seq"], rec["t_us"] = 1, k, 2000 * k
            late = t0 + 0.002 * k + rng.uniform(0.001, 0.005, b - a)
            rec["host"] = np.maximum.accumulate(np.r_[last, late])[1:]  # arrivals in order
            last = rec["host"][-1]
            rec["adc"] = np.rint(np.asarray(volts[a:b]) / 5.0 * 1023)
            fh.write(rec.tobytes())


def main() -> None:
    import scipy.signal  # noqa: F401  (imported once up front: not processing time)

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scan.npy"
        segs = write_scan(path)
        mapped = np.load(path, mmap_mode="r")
        t_map, m_map, peaks = timed(lambda: rig.touch_peaks(mapped, segs))
        t_mem, m_mem, peaks2 = timed(lambda: rig.touch_peaks(np.load(path), segs))
        t_filt, m_filt, _ = timed(lambda: rig.touch_peaks(mapped, segs, cutoff_hz=20.0))
        scan = Path(tmp) / "recorded"
        write_recording(scan, mapped)
        t_rec, m_rec, images = timed(lambda: rig.process_scan(scan, cutoff_hz=None))
        t_rec_f, m_rec_f, _ = timed(lambda: rig.process_scan(scan, cutoff_hz=20.0))
    assert np.allclose(peaks, peaks2)
    assert images.recorded == TOUCHES
    # the recording's 10-bit counts quantise the volts: peaks agree within a count
    img = rig.assemble(peaks, np.arange(TOUCHES) % 66, np.arange(TOUCHES) // 66, 66, 25)
    assert np.nanmax(np.abs(images.main - img)) < 0.01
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
        "recorded_scan_s": t_rec,
        "recorded_scan_peak_mb": m_rec / 2**20,
        "recorded_scan_lowpass_s": t_rec_f,
        "recorded_scan_lowpass_peak_mb": m_rec_f / 2**20,
    }
    for k, v in res.items():
        print(f"{k:28s} {v:.3f}" if isinstance(v, float) else f"{k:28s} {v}")
    OUT.mkdir(parents=True, exist_ok=True)
    save("process", res)
    chart(res)
    print(f"wrote {OUT / 'process.json'} and process.png")


def chart(res: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = [
        ("in memory (baseline)", "baseline_in_memory"),
        ("memory map", "memmap"),
        ("memory map + low-pass", "memmap_lowpass"),
        ("recorded scan", "recorded_scan"),
        ("recorded scan + low-pass", "recorded_scan_lowpass"),
    ]
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for label, key in runs:
        ax.scatter(res[f"{key}_peak_mb"], res[f"{key}_s"], s=40)
        ax.annotate(label, (res[f"{key}_peak_mb"], res[f"{key}_s"]), fontsize=8)
    ax.axhline(5.0, color="grey", ls=":", label="target 5 s")
    ax.set_xlabel("peak traced memory (MB)")
    ax.set_ylabel("wall time (s)")
    ax.set_title("an SI-sized discrete scan: 1650 touches x 7000 samples x 3 strips")
    ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "process.png", dpi=100, metadata={"Software": None})


if __name__ == "__main__":
    main()
