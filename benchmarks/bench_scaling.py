"""How cost grows: the exact solver against positions and profile points, and image
prediction against pixels, each on log-log axes with the fitted slope.

Run:  .venv/bin/python benchmarks/bench_scaling.py

* positions: a braille cap swept under a 5 mm notch at 10^2 .. 10^5 positions
  (the surface a sampled profile of 1000 points);
* profile points: the SI's semicircle sampled at chord errors from 1e-3 to 1e-9 mm
  (33 to some 29 000 points), 1001 positions;
* pixels: the groove5 finger's predicted braille image at pitches from 1 mm to 0.1 mm.

A slope of 1 means the work grows as the work to do; the baseline in each panel is the
straight line of slope 1 through the smallest case. Times are the best of three runs.

Writes benchmarks/results/scaling.json and benchmarks/results/scaling.png.
"""

from __future__ import annotations

import numpy as np
from _measure import OUT, ROOT, best_of, save

import fingerdesign as fd
import strainmodel as sm


def slope(n, t) -> float:
    return float(np.polyfit(np.log(n), np.log(t), 1)[0])


def run() -> dict:
    finger = sm.notch_profile(5.0, depth=2.0, margin=4.5)
    cap = sm.Plate([(sm.SphericalCap(1.5, 0.7), 2.5)])
    res = {}
    surface = cap.profile(-20.0, 30.0, 1e-5)  # ~1000 points
    sm.sweep(finger, surface, np.linspace(-6, 11, 50), method="exact")  # warm
    ns = [100, 1000, 10_000, 100_000]
    ts = [best_of(lambda n=n: sm.sweep(finger, surface, np.linspace(-6, 11, n), method="exact"))[0]
          for n in ns]  # fmt: skip
    res["positions"] = {"n": ns, "seconds": ts, "slope": slope(ns[1:], ts[1:])}
    semi = sm.Plate([(sm.Semicircle(0.7), 2.5)])
    u = np.linspace(-6, 11, 1001)
    pts, ts = [], []
    for tol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        prof = semi.profile(-20.0, 30.0, tol)
        pts.append(int(prof.x.size))
        ts.append(best_of(lambda p=prof: sm.sweep(finger, p, u, method="exact"))[0])
    res["profile_points"] = {"n": pts, "seconds": ts, "slope": slope(pts[2:], ts[2:])}
    design = fd.load_design(ROOT / "examples" / "groove5.toml")
    built = fd.build(design)
    section = fd.section(built, 0.0)
    kw = fd.solver_kwargs(built, section)
    plate = sm.BraillePlate("abc", origin=(8.0, 10.0))
    foot = sm.Footprint.uniform(section, design.finger.length)
    m = design.membrane
    px, ts = [], []
    for pitch in (1.0, 0.5, 0.25, 0.1):
        nx, ny = round(33 / pitch) + 1, round(12 / pitch) + 1

        def image(pitch=pitch, nx=nx, ny=ny):
            return sm.predict_image(section, plate, (0.0, 0.0), pitch, nx, ny, m.strip_offsets,
                                    strip_width=m.strip_width, footprint=foot,
                                    placement=sm.FixedHeight(0.2), **kw)  # fmt: skip

        px.append(nx * ny * m.strips)
        ts.append(best_of(image, 1 if pitch < 0.2 else 3)[0])
    res["pixels"] = {"n": px, "seconds": ts, "slope": slope(px[1:], ts[1:])}
    return res


def chart(res: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    titles = {
        "positions": "exact sweep: positions (1000-point surface)",
        "profile_points": "exact sweep: surface points (1001 positions)",
        "pixels": "predicted image: pixels (groove5, 3 strips)",
    }
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    for ax, (key, title) in zip(axes, titles.items(), strict=True):
        n, t = np.array(res[key]["n"], float), np.array(res[key]["seconds"])
        ax.loglog(n, t, "o-", label=f"measured, slope {res[key]['slope']:.2f}")
        ax.loglog(n, t[0] * n / n[0], "--", color="grey", label="slope 1")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(key.replace("_", " "))
        ax.set_ylabel("s")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    res = run()
    for key, r in res.items():
        runs = zip(r["n"], r["seconds"], strict=True)
        print(f"{key:15s} slope {r['slope']:.2f}: " + ", ".join(
            f"{n:g} in {t * 1e3:.1f} ms" for n, t in runs))  # fmt: skip
    save("scaling", res)
    chart(res, OUT / "scaling.png")
    print(f"wrote {OUT / 'scaling.json'} and {OUT / 'scaling.png'}")


if __name__ == "__main__":
    main()
