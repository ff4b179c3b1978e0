"""The commands a user runs first, against the floor of importing what they need, in
one run: `fingerdesign predict` (the default design's report) and `fingerdesign demo`
(the main job), each timed warm (the best of a few runs) as a fresh process, with the
section cache (its entries made by the first run: the finger's CAD is not loaded again)
and without it (`FINGERDESIGN_CACHE=off`: every run builds); the demo
once more beside two busy processes a core (3x oversubscribed on 2 cores: it completes,
with the same numbers, and takes this long); and how soon `fingerdesign sim` prints its
ports (a G-code sender waiting for them gives up after a few seconds).

The floor is a process that imports what `predict` needs and exits, timed two ways: as
it stands (its exit walks every object OCCT's bindings made, about 0.5 s) and exiting
as the command line does (`gc.freeze()` first); predict is given against both.

    .venv/bin/python benchmarks/bench_commands.py [--quick]

Writes results/commands.json and results/commands.png.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _measure import OUT, ROOT, best_of, save

PY = sys.executable
#: everything `predict` imports to do its work (its floor)
FLOOR = (
    "import numpy, scipy.optimize, matplotlib, matplotlib.figure, build123d, trimesh, "
    "strainmodel, fingerdesign, fingerdesign.cli, export"
)


def run(args: list[str], repeats: int, cache: str = "off") -> float:
    """The best wall time of ``repeats`` fresh processes (one run first, to warm).

    ``cache``: the section cache's directory (``FINGERDESIGN_CACHE``), or off.
    """
    env = {**os.environ, "FINGERDESIGN_CACHE": cache}

    def once():
        subprocess.run(args, cwd=ROOT, check=True, capture_output=True, env=env)

    once()
    return best_of(once, repeats)[0]


def sim_ports() -> None:
    """`fingerdesign sim` from its start until its ports are printed (then stopped)."""
    p = subprocess.Popen(
        [PY, "-m", "fingerdesign", "sim", "--json", "--seconds", "60"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert "motion_port" in p.stdout.readline()
    finally:
        p.kill()
        p.wait()


def main() -> None:
    quick = "--quick" in sys.argv
    n = 1 if quick else 3
    with tempfile.TemporaryDirectory() as tmp:
        floor = run([PY, "-c", FLOOR], n)
        frozen = run([PY, "-c", FLOOR + "; import gc; gc.freeze()"], n)
        bare = run([PY, "-c", "pass"], n)
        cache = f"{tmp}/cache"  # its own: the first run fills it
        predict_args = [PY, "-m", "fingerdesign", "predict", "examples/groove5.toml", "--out"]
        predict = run([*predict_args, f"{tmp}/r.html"], n, cache)
        uncached = run([*predict_args, f"{tmp}/r.html"], n)
        demo = run([PY, "-m", "fingerdesign", "demo", "--out", f"{tmp}/demo"], n, cache)
        demo_uncached = run([PY, "-m", "fingerdesign", "demo", "--out", f"{tmp}/demo"], n)
        sim = best_of(sim_ports, n)[0]
        busy = [
            subprocess.Popen([PY, "-c", "while True: pass"], start_new_session=True)
            for _ in range(2 * (os.cpu_count() or 1))
        ]
        try:
            t = time.perf_counter()
            subprocess.run(
                [PY, "-m", "fingerdesign", "demo", "--out", f"{tmp}/loaded"],
                cwd=ROOT,
                check=True,
                capture_output=True,
                env={**os.environ, "FINGERDESIGN_CACHE": cache},
            )
            loaded = time.perf_counter() - t
        finally:
            for h in busy:
                h.kill()
                h.wait()
    res = {
        "python_alone_s": bare,
        "import_floor_s": floor,
        "predict_s": predict,
        "predict_over_floor": predict / floor,
        "import_floor_frozen_exit_s": frozen,
        "predict_over_frozen_floor": predict / frozen,
        "predict_uncached_s": uncached,
        "demo_s": demo,
        "demo_uncached_s": demo_uncached,
        "demo_loaded_3x_s": loaded,
        "sim_ports_s": sim,
    }
    for k, v in res.items():
        print(f"{k:20s} {v:.3f}")
    path = save("commands", res)
    _chart(res, OUT / "commands.png")
    print(f"wrote {path}")


def _chart(res: dict, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 3.2), dpi=150, layout="constrained")
    ax = fig.subplots()
    names = ["python alone", "import floor", "predict, no cache", "predict", "sim: its ports",
             "demo, no cache", "demo", "demo, 3x loaded"]  # fmt: skip
    vals = [res["python_alone_s"], res["import_floor_s"], res["predict_uncached_s"],
            res["predict_s"], res["sim_ports_s"], res["demo_uncached_s"], res["demo_s"],
            res["demo_loaded_3x_s"]]  # fmt: skip
    colors = ["0.7", "0.5", "0.6", "tab:blue", "tab:green", "0.6", "tab:orange", "tab:red"]
    ax.barh(names, vals, color=colors)
    for y, v in enumerate(vals):
        ax.text(v, y, f" {v:.2f} s", va="center", fontsize=8)
    ax.set_xlabel("wall time, warm, s")
    ax.set_title(
        f"predict (cached) = {res['predict_over_floor']:.2f} x the import floor of a build "
        f"({res['predict_over_frozen_floor']:.2f} x with the command's exit)",
        fontsize=9,
    )
    fig.savefig(path)


if __name__ == "__main__":
    main()
