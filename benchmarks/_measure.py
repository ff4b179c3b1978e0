"""What the benchmarks share: timing a run, tracing the memory of another, and saving
a result with what it was measured on (the machine, the versions, the commit)."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
import tracemalloc
from importlib import metadata
from pathlib import Path

_START = time.perf_counter()  # (the script's start, near enough: it imports this first)
ROOT = Path(__file__).resolve().parents[1]
#: where results go: benchmarks/results, or $FINGERDESIGN_BENCH_OUT (the suite's smoke runs)
OUT = Path(os.environ.get("FINGERDESIGN_BENCH_OUT") or ROOT / "benchmarks" / "results")
PACKAGES = ("numpy", "scipy", "shapely", "build123d", "trimesh", "manifold3d", "pyserial")


def timed(fn):
    """(wall time of one run in s, peak traced memory of another in bytes, its result).

    Two runs, because tracing slows a run down.
    """
    t = time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return dt, peak, out


def best_of(fn, repeats: int = 3):
    """(the shortest wall time of ``repeats`` runs in s, the last run's result)."""
    best, out = float("inf"), None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def environment() -> dict:
    """The machine (its processor and cores, not its name), Python and the packages'
    versions, and the commit measured (with "+dirty" for uncommitted changes)."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            names = [ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")]
        cpu = names[0] if names else cpu
    except OSError:
        pass
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None

    def git(*args: str) -> str:
        run = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)
        if run.returncode:
            raise OSError(run.stderr)
        return run.stdout.strip()

    try:
        commit = git("rev-parse", "--short", "HEAD")
        commit += "+dirty" if git("status", "--porcelain", "--untracked-files=no") else ""
    except OSError:
        commit = None
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "system": f"{platform.system()} {platform.machine()}",
        "python": platform.python_version(),
        "packages": versions,
        "commit": commit,
        "date": time.strftime("%Y-%m-%d"),
    }


def save(name: str, result: dict) -> Path:
    """Write ``results/NAME.json``: the result, what it was measured on, and how long the
    script had run (``run_s``, what the README tells a user to expect)."""
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"{name}.json"
    env = {
        **environment(),
        "run_s": round(time.perf_counter() - _START, 1),
        "quick": "--quick" in sys.argv,  # (a smoke run: benchmarks/figures.py quotes none)
    }
    path.write_text(json.dumps({**result, "environment": env}, indent=2) + "\n")
    return path


def finish(name: str, result: dict, chart) -> None:
    """Print ``result``, save it (:func:`save`) and its chart (``chart(result, path)``)."""
    for k, v in result.items():
        print(f"{k:34s} {v:.4g}" if isinstance(v, float) else f"{k:34s} {v}")
    save(name, result)
    chart(result, OUT / f"{name}.png")
    print(f"wrote {OUT / (name + '.json')} and {OUT / (name + '.png')}")
