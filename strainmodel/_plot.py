"""Axes for the ``plot`` methods: the caller's, or a new figure's (no pyplot, so no
backend is chosen and nothing global changes; in a notebook, ``ax.figure`` shows it)."""

from __future__ import annotations


def axes(ax=None):
    """``ax``, or the axes of a new matplotlib figure (imported only when plotting)."""
    if ax is not None:
        return ax
    from matplotlib.figure import Figure

    return Figure(figsize=(6, 3.2), layout="constrained").subplots()
