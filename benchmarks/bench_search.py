"""The design search's cost: one robust evaluation, trials per second on 1 and 2 Dask
workers, and how soon the search finds what an exhaustive grid of groove widths (the
baseline, run in the same process) finds for the SI's question.

    .venv/bin/python benchmarks/bench_search.py

Writes results/search.json and results/search.png.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import replace
from pathlib import Path

import _measure
import numpy as np

import fingerdesign as fd
from fingerdesign import _search

SPEC = _measure.ROOT / "examples" / "search_braille.toml"


def main() -> None:
    search = fd.load_spec(SPEC)
    # the SI's question on plain rectangular grooves: the grid baseline can cover it
    fam = _search.Family(
        "groove", (("depth", (2.0, 2.0)), ("shape", ("rect",)), ("width", (0.8, 5.0)))
    )
    search = replace(search, families=(fam,), trials=48, batch=8)
    d16 = _search.candidate(
        search, {"family": "groove", "groove.shape": "rect", "groove.width": 1.6}
    )

    per_eval = {}
    for n in (8, 16, 32):
        fd.evaluate(d16, samples=n)  # warm
        t, _ = _measure.best_of(lambda n=n: fd.evaluate(d16, samples=n))
        per_eval[n] = t * 1e3
        print(f"one evaluation, {n} draws: {t * 1e3:.0f} ms")

    # trials per second on an already running cluster of 1 and of 2 workers (its start,
    # about 2 s, is not the search's), 32 draws per evaluation, batches of 16
    from distributed import LocalCluster

    timed = replace(
        search,
        base=replace(search.base, tolerance=replace(search.base.tolerance, samples=32)),
        batch=16,
    )
    rates = {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            with LocalCluster(
                n_workers=workers, threads_per_worker=1, dashboard_address=None
            ) as cl:
                t = time.perf_counter()
                st = fd.run_study(timed, Path(tmp) / f"w{workers}", scheduler=cl.scheduler_address)
                dt = time.perf_counter() - t
            rates[workers] = {"seconds": dt, "trials_per_s": len(st.trials) / dt}
            print(
                f"{workers} worker(s): {len(st.trials)} trials in {dt:.1f} s "
                f"({len(st.trials) / dt:.2f} trials/s)"
            )
        t = time.perf_counter()
        st = fd.run_study(search, Path(tmp) / "front", workers=1)
        t_front = time.perf_counter() - t
        best_search = _best_curve(st, search.max_ghost)

    # baseline: every width 0.8..5.0 mm at 0.05 mm, the same robust evaluation
    widths = np.round(np.arange(0.8, 5.0 + 1e-9, 0.05), 2)
    t = time.perf_counter()
    grid = []
    for w in widths:
        d = _search.candidate(
            search, {"family": "groove", "groove.shape": "rect", "groove.width": float(w)}
        )
        grid.append(fd.evaluate(d, samples=st.samples).robust)
    t_grid = time.perf_counter() - t
    ok = [g["selectivity"] if g["ghost_ratio"] <= search.max_ghost else 0.0 for g in grid]
    best_grid = float(max(ok))
    w_grid = float(widths[int(np.argmax(ok))])
    c = st.chosen
    found = c["objectives"]["robust"]["selectivity"]
    print(f"grid of {len(widths)} widths: best {best_grid:.2f} at {w_grid:g} mm in {t_grid:.1f} s")
    print(f"the SI question's study: {len(st.trials)} trials, {st.samples} draws, {t_front:.1f} s")
    print(
        f"search: chosen {_search._describe(c['params'])}, selectivity {found:.2f} "
        f"({100 * found / best_grid:.0f} % of the grid's best)"
    )
    speedup = rates[1]["seconds"] / rates[2]["seconds"]
    print(f"2 workers against 1: {speedup:.2f}x")

    path = _measure.save(
        "search",
        {
            "evaluation_ms": per_eval,
            "workers": rates,
            "speedup_2_workers": speedup,
            "samples": st.samples,
            "grid": {
                "evaluations": len(widths),
                "seconds": t_grid,
                "best_selectivity": best_grid,
                "width_mm": w_grid,
            },
            "search": {
                "seconds": t_front,
                "trials": len(st.trials),
                "chosen": _search._describe(c["params"]),
                "selectivity": found,
                "best_so_far": best_search,
            },
        },
    )
    _chart(best_search, widths, ok, path.with_suffix(".png"))
    print(f"wrote {path}")


def _best_curve(st, max_ghost: float) -> list:
    best, out = 0.0, []
    for r in st.trials:
        if r["values"] is not None and r["values"][1] <= max_ghost:
            best = max(best, r["values"][0])
        out.append(best)
    return out


def _chart(best_search, widths, ok, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 3.6), dpi=150, layout="constrained")
    ax = fig.subplots()
    ax.plot(np.arange(1, len(best_search) + 1), best_search, label="search (TPE), best so far")
    order = np.maximum.accumulate(ok)
    ax.plot(np.arange(1, len(ok) + 1), order, label="grid of widths, best so far")
    ax.set_xlabel("robust evaluations")
    ax.set_ylabel("best robust selectivity, ghost ratio <= 0.2")
    ax.legend(fontsize=8)
    fig.savefig(path)


if __name__ == "__main__":
    main()
