"""Predicted braille scan images: the SI's scan and a 0.1 mm-pitch image of the same area.

Run:  .venv/bin/python benchmarks/bench_image.py

The finger is the groove5 preset's CAD section (3 strips, 1 mm wide, averaged over
3 points) over its 20 mm footprint; the plate is braille text under the scan. Each
image is predicted at the rig's fixed height (the finger held 0.5 mm below first
contact, the dots it meets sinking: the default) and, in the same process, in riding
contact (a rigid finger lifted by every dot under it), and with a 0.3 mm membrane
(offset curves). The 0.1 mm image and a 16 x 6 window at the elastic level run again
with their sweeps shared out to two spawned processes (``workers=2``: the speed-up,
and that the image is the same). The SI scan is also predicted with each section (row,
strip, width sample) swept alone, as images were before their sections were laid side by
side and swept as one (the speed-up of that, and the largest difference). The baseline
is what a script without sweeps would do: sm.solve at every pixel of one row, scaled to
the image. The SI-sized images are timed as the best of three runs, the others once.

Writes benchmarks/results/image.json and benchmarks/results/image.png.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from _measure import OUT, best_of, save

import fingerdesign as fd
import strainmodel as sm

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    design = fd.load_design(ROOT / "examples" / "groove5.toml")
    finger = fd.build(design)
    prof = fd.section(finger, 0.0)
    kw = fd.solver_kwargs(finger, prof)
    m = design.membrane
    plate = sm.BraillePlate("abc", origin=(8.0, 10.0))
    foot = sm.Footprint.uniform(prof, design.finger.length)
    held = sm.FixedHeight(0.7 - design.scan.touch_depth)
    sm.predict_image(  # a first image warms what every image uses (not timed)
        prof, plate, (0.0, 0.0), 0.5, 12, 4, m.strip_offsets, strip_width=m.strip_width,
        footprint=foot, placement=held, thickness=0.3, **kw,
    )  # fmt: skip
    res = {}
    images = {}
    one = {}  # each case's image, for its run in two processes
    elastic = {
        "placement": sm.FixedHeight(held.height + 0.3),
        "thickness": 0.3,
        "pretension": 0.03,
    }
    for label, pitch, nx, ny, extra in (
        ("SI scan 66x25 at 0.5 mm, fixed height", 0.5, 66, 25, {"placement": held}),
        ("SI scan 66x25 at 0.5 mm, riding", 0.5, 66, 25, {"min_lift": held.height}),
        (
            "SI scan 66x25 at 0.5 mm, fixed height, t = 0.3 mm",
            0.5,
            66,
            25,
            {"placement": sm.FixedHeight(held.height + 0.3), "thickness": 0.3},
        ),
        ("same area at 0.1 mm, fixed height", 0.1, 330, 125, {"placement": held}),
        (
            "same area at 0.1 mm, fixed height, 2 processes",
            0.1,
            330,
            125,
            {"placement": held, "workers": 2},
        ),
        ("16x6 window at 0.5 mm, elastic (t = 0.3 mm, 3 %)", 0.5, 16, 6, elastic),
        (
            "16x6 window at 0.5 mm, elastic (t = 0.3 mm, 3 %), 2 processes",
            0.5,
            16,
            6,
            {**elastic, "workers": 2},
        ),
    ):
        # the SI-sized images take a fraction of a second: the best of three, so that
        # their ratios are not one run's noise
        at = (6.0, 8.0) if "window" in label else (0.0, 0.0)
        seconds, img = best_of(
            lambda o=at, p=pitch, a=nx, b=ny, e=extra: sm.predict_image(
                prof, plate, o, p, a, b, m.strip_offsets, strip_width=m.strip_width,
                footprint=foot, **e, **kw,
            ),
            3 if label.startswith("SI scan") else 1,
        )  # fmt: skip
        res[label] = {"seconds": seconds, "pixels": int(img.size)}
        if label.endswith(", 2 processes"):  # the same image, its sweeps shared out
            ref = label.removesuffix(", 2 processes")
            res[label]["max_difference"] = float(np.abs(img - one[ref]).max())
            res[label]["speedup"] = res[ref]["seconds"] / res[label]["seconds"]
        else:
            one[label] = img
            if "t = " not in label and "riding" not in label:
                images[label] = img
    # The sections' own sweeps: each (row, strip, width sample) swept alone, as before
    # images laid their sections side by side and swept them as one.
    from strainmodel import _braille

    merged = _braille._SIDE_POSITIONS
    for label, extra in (
        ("SI scan 66x25 at 0.5 mm, fixed height, each section its own sweep", {"placement": held}),
        (
            "SI scan 66x25 at 0.5 mm, fixed height, t = 0.3 mm, each section its own sweep",
            {"placement": sm.FixedHeight(held.height + 0.3), "thickness": 0.3},
        ),
    ):
        _braille._SIDE_POSITIONS = 0
        try:
            seconds, img = best_of(
                lambda e=extra: sm.predict_image(
                    prof, plate, (0.0, 0.0), 0.5, 66, 25, m.strip_offsets,
                    strip_width=m.strip_width, footprint=foot, **e, **kw,
                ),
                3,
            )  # fmt: skip
            res[label] = {"seconds": seconds, "pixels": int(img.size)}
        finally:
            _braille._SIDE_POSITIONS = merged
        ref = label.removesuffix(", each section its own sweep")
        res[label]["max_difference"] = float(np.abs(img - one[ref]).max())
        res[label]["speedup"] = res[label]["seconds"] / res[ref]["seconds"]
    # Baseline: one solve per pixel (and per width sample), on the row through the dots.
    xs = 0.5 * np.arange(66)
    section = plate.section(10.0)
    t = time.perf_counter()
    for x in xs:
        sm.solve(prof, section, x, **kw)
    per_pixel = (time.perf_counter() - t) / xs.size * 3  # 3 width samples a strip pixel
    res["baseline: solve per pixel, SI scan (scaled)"] = {
        "seconds": per_pixel * 66 * 25 * 3,
        "pixels": 66 * 25 * 3,
    }
    for k, v in res.items():
        tail = f", {v['speedup']:.2f}x" if "speedup" in v else ""
        print(f"{k:62s} {v['seconds']:8.3f} s  ({v['pixels']} strip pixels{tail})")
    OUT.mkdir(parents=True, exist_ok=True)
    save("image", res)
    chart(images, OUT / "image.png")
    print(f"wrote {OUT / 'image.json'} and {OUT / 'image.png'}")


def chart(images: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(12, 5.5), constrained_layout=True)
    for row, (label, img) in zip(axes, images.items(), strict=True):
        ny, nx = img.shape[1:]
        h = 0.5 if nx == 66 else 0.1  # the scan pitch, mm; pixels centred on positions
        for k, ax in enumerate(row):
            im = ax.imshow(
                img[k],
                origin="lower",
                cmap="viridis",
                extent=(-h / 2, (nx - 0.5) * h, -h / 2, (ny - 0.5) * h),
            )
            ax.set_title(f"{label}, strip {k + 1}", fontsize=9)
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("y (mm)")
        fig.colorbar(im, ax=row, label="strain")
    fig.suptitle("predicted scan of braille 'abc' at the rig's fixed height, 5 mm groove finger")
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":  # the guard the spawned processes need
    main()
