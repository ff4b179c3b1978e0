"""Axes for the ``plot`` methods, and the PNG a notebook shows for an object.

The caller's axes, or a new figure's (no pyplot, so no backend is chosen and nothing
global changes; in a notebook, ``ax.figure`` shows it); ``_repr_png_``'s picture.
"""

from __future__ import annotations

import io


def axes(ax=None, figsize=(6, 3.2)):
    """``ax``, or the axes of a new matplotlib figure (imported only when plotting)."""
    if ax is not None:
        return ax
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained").subplots()


def png(plot, figsize=(6, 3.2), dpi: int = 100) -> bytes:
    """PNG bytes of what ``plot(ax)`` draws on a new figure's axes (for ``_repr_png_``)."""
    ax = axes(None, figsize)
    plot(ax)
    buf = io.BytesIO()
    ax.figure.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    return buf.getvalue()
