"""The virtual rig's two clocks, time against truth, quiet and under load, in one run.

The demo's scan (its 12 x 6 window of touches over the default finger's twin world) on
the virtual rig, four ways: on simulated time (the default: the rig waits for its host)
and in real time at 50x (the baseline: how the virtual rig ran before), each on a quiet
machine and beside two busy processes a core (3x oversubscribed on 2 cores). For each:
the wall time, the frames the sensor lost, and how far the recording is from the quiet
simulated one: whether its samples and events are the same bit for bit, and the
correlation of its touch image with that one's (1.0: the same image).

    .venv/bin/python benchmarks/bench_simtime.py [--quick]

``--quick``: a 4 x 2 window. Writes results/simtime.json and results/simtime.png.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _measure import OUT, save

import fingerdesign as fd
import rig
from fingerdesign._design import default_design
from fingerdesign._pipelines import demo_window

HOST_ONLY = {"wall", "motion_port", "sensor_port"}


def recording(out: Path):
    """A scan's samples and events, but for the host's own (arrival stamps, ports)."""
    rec = rig.ScanRecord(out)
    s = rec.samples
    data = b"".join(np.ascontiguousarray(s[k]).tobytes() for k in ("session", "seq", "t_us", "adc"))
    events = [{k: v for k, v in e.items() if k not in HOST_ONLY} for e in rec.events]
    return data, events


def scan(window, field, out: Path, realtime: bool) -> dict:
    t = time.perf_counter()
    try:
        summary = fd.scan_design(window, out, field=field, realtime=realtime, speedup=50.0)
        lost = summary["sensor"]["dropped"] + summary["sensor"]["corrupted"]
        stopped = None
    except rig.ScanStopped as err:
        lost, stopped = None, str(err)
    return {"seconds": time.perf_counter() - t, "frames_lost": lost, "stopped": stopped}


def hogs(n: int):
    return [
        subprocess.Popen([sys.executable, "-c", "while True: pass"], start_new_session=True)
        for _ in range(n)
    ]


def main() -> None:
    quick = "--quick" in sys.argv
    design = default_design()
    window = demo_window(design)
    if quick:
        window = window.with_(scan={"nx": 4, "ny": 2})
    field = fd.strain_field(window, fd.build(window), twin=fd.Twin())
    res: dict = {"touches": window.scan.nx * window.scan.ny, "cases": {}}
    with tempfile.TemporaryDirectory() as tmp:
        ref = Path(tmp) / "reference"
        scan(window, field, ref, realtime=False)  # (warm: the first pays the imports)
        ref_images = rig.process_scan(ref)
        ref_rec = recording(ref)
        for load in ("quiet", "loaded"):
            busy = hogs(4) if load == "loaded" else []
            try:
                for clock in ("simulated", "real time 50x (baseline)"):
                    out = Path(tmp) / f"{load}-{clock.split()[0]}"
                    case = scan(window, field, out, realtime=clock != "simulated")
                    if case["stopped"] is None:
                        images = rig.process_scan(out, allow_gaps=True)
                        a, b = images.main.ravel(), ref_images.main.ravel()
                        ok = np.isfinite(a) & np.isfinite(b)
                        case["image_correlation"] = float(np.corrcoef(a[ok], b[ok])[0, 1])
                        case["same_recording"] = recording(out) == ref_rec
                    res["cases"][f"{clock}, {load}"] = case
                    print(f"{clock:26s} {load:7s} {case}")
            finally:
                for h in busy:
                    h.kill()
                    h.wait()
    path = save("simtime", res)
    _chart(res, OUT / "simtime.png")
    print(f"wrote {path}")


def _chart(res: dict, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 3.2), dpi=150, layout="constrained")
    ax = fig.subplots()
    for name, c in res["cases"].items():
        sim = name.startswith("simulated")
        loaded = name.endswith("loaded")
        corr = c.get("image_correlation", 0.0)
        ax.scatter(
            c["seconds"],
            1.0 - corr if corr < 1.0 else 1e-16,
            marker="o" if sim else "s",
            color="tab:red" if loaded else "tab:blue",
            s=40,
        )
        label = name + (" (stopped)" if c["stopped"] else f", lost {c['frames_lost']}")
        if c.get("same_recording"):
            label += ": the same recording"
        ax.annotate(label, (c["seconds"], max(1.0 - corr, 1e-16)), fontsize=6,
                    xytext=(4, 2), textcoords="offset points")  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time of the scan, s")
    ax.set_ylabel("1 - correlation with\nthe quiet simulated scan")
    ax.set_xlim(right=ax.get_xlim()[1] * 2.5)  # room for the labels
    ax.set_title(f"the demo's scan ({res['touches']} touches): blue quiet, red 3x loaded",
                 fontsize=9)  # fmt: skip
    fig.savefig(path)


if __name__ == "__main__":
    main()
