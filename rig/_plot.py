"""Drawing images on matplotlib axes for the ``plot`` methods.

The caller's axes or a new figure's (no pyplot: no backend is chosen, nothing global
changes), missing pixels grey, axes in mm with y up.
"""

from __future__ import annotations

import numpy as np


def axes(ax=None, figsize=(6, 3.2)):
    """``ax``, or the axes of a new matplotlib figure (imported only when plotting)."""
    if ax is not None:
        return ax
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained").subplots()


def image(ax, img, box, label: str, title: str, **style):
    """``img`` (ny x nx, row 0 at the bottom) over ``box`` (x0, x1, y0, y1 of its outer edges, mm).

    With a colour bar; NaN (untouched) pixels grey.
    """
    import matplotlib

    a = np.asarray(img, dtype=float)
    finite = a[np.isfinite(a)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    kw = {"cmap": "viridis", "vmin": lo, "vmax": hi if hi > lo else lo + 1e-12} | style
    cmap = kw["cmap"]  # a colormap's name, or a Colormap
    cmap = matplotlib.colormaps[cmap] if isinstance(cmap, str) else cmap
    kw["cmap"] = cmap.with_extremes(bad="0.8")
    im = ax.imshow(np.ma.masked_invalid(a), origin="lower", extent=box, aspect="equal", **kw)
    ax.figure.colorbar(im, ax=ax, label=label, shrink=0.9)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    return ax
