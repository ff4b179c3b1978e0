"""The exact solver where the finger is in reach too: batched hulls against the funnel.

Run:  .venv/bin/python benchmarks/bench_two_sided.py [--quick]

A braille dot (1.5 x 0.7 mm cap) is swept under the middle section of each preset's
CAD finger, 1001 positions over +-8 mm at a 1e-6 strain tolerance. Where the dot
presses the membrane against a face inside the finger (the recessed insert, the
bump) the membrane lies between two polylines; ``sm.sweep(method="exact")`` solves those positions
by rounds of batched hulls (``two_sided_batch``). The baseline, in the same
process, is Lee and Preparata's funnel (``shortest_path``) run per position over
the same corridor (the same lift and the same sampled surface), which is what
every position cost before. The two must agree to rounding; the chart shows the
time of each and the JSON their largest difference.

Writes benchmarks/results/two_sided.json and benchmarks/results/two_sided.png.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from _measure import OUT, best_of, save

import fingerdesign as fd
import strainmodel as sm
from strainmodel import _geometry as geo
from strainmodel.solver._scene import _Scene

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
PRESETS = ("groove5", "printed_groove", "insert16", "bump")
CAP = sm.SphericalCap(1.5, 0.7)


def funnel_strains(profile, plate, shifts, kw) -> tuple[np.ndarray, np.ndarray]:
    """The baseline: the funnel over the whole clamp span, one position at a time.

    Also says where the finger is in reach: where the dot strains the membrane and,
    in a piece of it (the solver splits it where it must lie on the finger), the
    surface-only hull is not the answer.
    """
    scene = _Scene.build(
        profile, plate, kw.get("clamps"), kw.get("gauge"), None, "exact", 1e-6, None
    )
    lift = scene.placed(shifts).lift  # riding contact, the default
    sp, _ = scene.surface_profile(shifts, lift)
    out = np.empty(shifts.size)
    for i, (u, h) in enumerate(zip(shifts, lift, strict=True)):
        px, pz, *_ = scene.exact_path(sp, float(u), float(h))
        out[i] = max(geo.path_length(px, pz) - scene.rest_length, 0.0) / scene.gauge
    f = scene.finger
    reach = np.zeros(shifts.size, dtype=bool)
    for ka, kb, flat, on_finger in scene.pieces:
        if flat or on_finger:
            continue
        a = (ka + shifts, f.lower(ka) + lift)
        b = (kb + shifts, f.lower(kb) + lift)
        hull = geo.one_sided_batch(sp.x, sp.z, *a, *b)
        both, _ = geo.two_sided_batch(sp.x, sp.z, f.x, f.z, shifts, lift, *a, *b, 1e-9)
        reach |= np.abs(hull.length - both) > 1e-12
    return out, reach & (out > 0)  # (with nothing under it a piece keeps its rest shape)


def run(quick: bool) -> dict:
    n = 201 if quick else 1001
    shifts = np.linspace(-8.0, 8.0, n)
    plate = sm.Plate([(CAP, 0.0)])
    res = {}
    for name in PRESETS:
        design = fd.load_design(EXAMPLES / f"{name}.toml")
        finger = fd.build(design)
        prof = fd.section(finger, 0.0, tolerance=1e-4)
        kw = fd.solver_kwargs(finger, prof)
        # exact, as the funnel (auto answers a rect groove's section in closed form, on
        # the cap itself, not on the sampled surface both of these take)
        t_new, sw = best_of(
            lambda p=prof, k=kw: sm.sweep(p, plate, shifts, tolerance=1e-6, method="exact", **k),
            3,
        )
        t_old, (ref, reach) = best_of(lambda p=prof, k=kw: funnel_strains(p, plate, shifts, k), 1)
        res[name] = {
            "positions": n,
            "finger_in_reach": int(reach.sum()),
            "hulls_s": t_new,
            "funnel_s": t_old,
            "max_abs_difference": float(np.abs(sw.strain - ref).max()),
            "max_error_bound": float(sw.error_bound.max()),
            "peak_strain": float(sw.strain.max()),
        }
    return res


def chart(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(res)
    x = np.arange(len(names))
    w = 0.4
    bars = [("funnel_s", "the funnel at every position"), ("hulls_s", "sm.sweep: batched hulls")]
    fig, ax = plt.subplots(figsize=(8, 4.2))
    for j, (key, label) in enumerate(bars):
        ax.bar(x + (j - 0.5) * w, [res[k][key] for k in names], w, label=label)
    for i, k in enumerate(names):
        ax.annotate(
            f"{res[k]['finger_in_reach']} in reach\ndiff {res[k]['max_abs_difference']:.0e}",
            (i + w / 2, res[k]["hulls_s"]),
            textcoords="offset points",
            xytext=(0, 4),
            ha="center",
            fontsize=7,
        )
    ax.set_yscale("log")
    ax.set_xticks(x, names)
    ax.set_ylabel(f"time for {res[names[0]]['positions']} positions (s)")
    ax.set_title("a braille dot under each preset's finger section, tolerance 1e-6", fontsize=10)
    ax.set_ylim(top=ax.get_ylim()[1] * 6)  # room for the legend
    ax.legend(fontsize=8, loc="upper center", ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="201 positions instead of 1001")
    args = ap.parse_args()
    res = run(args.quick)
    for name, r in res.items():
        print(
            f"{name:15s} in reach {r['finger_in_reach']:4d}  now {r['hulls_s'] * 1e3:7.1f} ms  "
            f"funnel {r['funnel_s'] * 1e3:7.1f} ms  max diff {r['max_abs_difference']:.1e} "
            f"(bound {r['max_error_bound']:.1e})"
        )
    OUT.mkdir(parents=True, exist_ok=True)
    save("two_sided", res)
    chart(res, OUT / "two_sided.png")
    print(f"wrote {OUT / 'two_sided.json'} and {OUT / 'two_sided.png'}")


if __name__ == "__main__":
    main()
