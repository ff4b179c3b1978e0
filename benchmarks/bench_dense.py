"""A dense measured surface: the cost of the lift and the sweep on a sampled profile.

Run:  .venv/bin/python benchmarks/bench_dense.py

A semicircle (r = 0.7 mm) sampled as a profilometer trace or a plate's CAD section would
give it (chord error 1e-7 mm: ~2900 points) is swept under a 5 mm notch, 1001
positions. Three ways in the same process, all against the closed form on the
exact ``Plate``:

* ``sm.sweep(..., method="exact")``: the lift by range maxima per finger segment (work
  with vertices plus positions) and the membrane by batched hulls;
* the lift as it was before (every surface vertex under the finger at every position,
  work with their product), then the same solve: what the lift used to cost;
* a per-position ``scipy.spatial.ConvexHull`` baseline: the brute-force lift, then the
  upper hull of the notch's corners and the surface points between them.

Writes benchmarks/results/dense.json and benchmarks/results/dense.png.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from _measure import best_of, finish
from scipy.spatial import ConvexHull

import strainmodel as sm
from strainmodel import _geometry as geo

R, WIDTH, DEPTH, MARGIN, TOL = 0.7, 5.0, 2.0, 4.5, 1e-7


def banded_lift(finger, surface, shifts):
    """The lift as it was: finger vertices over the surface, then every surface vertex
    under the finger at every position (the banded gather ``geo.lift`` still uses where
    it costs less)."""
    gx, gz = finger.x, finger.lower(finger.x)
    out = (surface.upper(gx[None, :] + shifts[:, None]) - gz[None, :]).max(axis=1)
    sx, sz = surface.x, surface.upper(surface.x)
    i0 = np.searchsorted(sx, finger.x[0] + shifts, side="left")
    i1 = np.searchsorted(sx, finger.x[-1] + shifts, side="right")
    width = int((i1 - i0).max(initial=0))
    return geo._banded_vertices(finger, sx, sz, shifts, i0, i1, width, out)


def hull_strains(finger, surface, shifts, rest: float, gauge: float) -> np.ndarray:
    """The baseline: per position, the brute-force lift, then the membrane over the
    notch as the upper convex hull of its corners and the surface points between."""
    sx, sz = surface.x, surface.upper(surface.x)
    out = np.empty(shifts.size)
    a, b = 0.0, WIDTH  # the notch's corners in finger coordinates (notch_profile's)
    for k, u in enumerate(shifts):
        under = (sx >= finger.x[0] + u) & (sx <= finger.x[-1] + u)
        h = max(float((sz[under] - finger.lower(sx[under] - u)).max(initial=-np.inf)),
                float((surface.upper(finger.x + u) - finger.lower(finger.x)).max()))  # fmt: skip
        inside = (sx > a + u) & (sx < b + u) & (sz > h)
        pts = np.vstack([[a + u, h], [b + u, h], np.column_stack([sx[inside], sz[inside]])])
        length = rest
        if len(pts) > 2:
            hull = ConvexHull(pts)
            ring = pts[hull.vertices]
            top = ring[ring[:, 1] >= h - 1e-12]  # the chain above the chord
            top = top[np.argsort(top[:, 0])]
            length += np.hypot(*np.diff(top, axis=0).T).sum() - (b - a)
        out[k] = (length - rest) / gauge
    return out


def run() -> dict:
    finger = sm.notch_profile(WIDTH, depth=DEPTH, margin=MARGIN)
    plate = sm.Plate([(sm.Semicircle(R), 0.0)])
    surface = plate.profile(-20.0, 20.0, TOL)
    shifts = np.linspace(-3.0, 8.0, 1001)  # the dot from under one margin, through, out
    exact_ref = sm.sweep(finger, plate, shifts, method="closed_form")
    sm.sweep(finger, surface, shifts[:5], method="exact")  # warm: imports, first calls
    t_new, sw = best_of(lambda: sm.sweep(finger, surface, shifts, method="exact"))
    t_lift_new, h_new = best_of(lambda: geo.lift(finger, surface, shifts))
    t_lift_old, h_old = best_of(lambda: banded_lift(finger, surface, shifts), 1)
    t_hull, hs = best_of(lambda: hull_strains(finger, surface, shifts, sw.rest_length, sw.gauge), 1)
    return {
        "surface_points": int(surface.x.size),
        "positions": int(shifts.size),
        "exact_sweep_s": t_new,
        "lift_s": t_lift_new,
        "lift_before_s": t_lift_old,
        "sweep_with_lift_before_s": t_new - t_lift_new + t_lift_old,
        "convexhull_baseline_s": t_hull,
        "speedup_vs_convexhull": t_hull / t_new,
        "lift_difference": float(np.abs(h_new - h_old).max()),
        "exact_error_vs_closed_form": float(np.abs(sw.strain - exact_ref.strain).max()),
        "convexhull_error_vs_closed_form": float(np.abs(hs - exact_ref.strain).max()),
        "peak_strain": float(exact_ref.strain.max()),
    }


def chart(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [
        ("per-position ConvexHull", res["convexhull_baseline_s"],
         res["convexhull_error_vs_closed_form"]),
        ("exact, the lift as before", res["sweep_with_lift_before_s"],
         res["exact_error_vs_closed_form"]),
        ("exact (range-maximum lift)", res["exact_sweep_s"], res["exact_error_vs_closed_form"]),
    ]  # fmt: skip
    fig, ax = plt.subplots(figsize=(7, 3.2))
    y = np.arange(len(rows))
    ax.barh(y, [t for _, t, _ in rows], color=["#999999", "#e08050", "#3070b0"])
    for k, (_, t, err) in enumerate(rows):
        ax.annotate(f"{t * 1e3:.1f} ms, error {err:.1e}", (t, k), xytext=(4, 0),
                    textcoords="offset points", va="center", fontsize=8)  # fmt: skip
    ax.set_yticks(y, [label for label, _, _ in rows], fontsize=8)
    ax.set_xscale("log")
    ax.set_xlim(right=max(t for _, t, _ in rows) * 30)
    ax.set_xlabel(f"time for {res['positions']} positions (s); error against the closed form")
    ax.set_title(f"a semicircle as {res['surface_points']} points under a 5 mm notch", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    finish("dense", run(), chart)


if __name__ == "__main__":
    main()
