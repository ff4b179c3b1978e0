"""The tolerances' draws: fingers as the printer might make them, surfaces as they are.

Below both the prediction (its band over the tolerances) and the search (its robust
figures): a Monte Carlo over ``design.tolerance`` by a scrambled Sobol sequence.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np

import strainmodel as sm

from ._design import Design

__all__ = ["draws"]


def draws(design: Design, samples: int, seed: int = 0) -> list[tuple[Design, sm.Feature, list]]:
    """``samples`` draws over the design's tolerances.

    Each (finger as printed, target, distractors as they are), from a scrambled Sobol
    sequence seeded by ``seed`` (the same draws for every design: common random numbers).
    """
    from scipy.stats import qmc

    tol, tgt, dis = design.tolerance, design.target, design.distractors
    if not tol.any:
        return [(design, tgt.feature(), [d.feature() for d in dis])]
    dim = 8 + len(dis)
    with warnings.catch_warnings():  # a count that is not a power of two is still fine
        warnings.simplefilter("ignore", UserWarning)
        u = qmc.Sobol(dim, scramble=True, seed=seed).random(samples)
    out = []
    for row in u:
        s = 2 * row - 1  # in -1..1
        out.append(
            (
                _printed(design, s, row),
                tgt.feature(_height(tgt, tgt.height + s[6] * tol.feature_height)),
                [
                    d.feature(_height(d, d.height + s[8 + k] * tol.feature_height))
                    for k, d in enumerate(dis)
                ],
            )
        )
    return out


def _height(feature, h: float) -> float:
    top = feature.width / 2 if feature.kind.value in ("cap", "braille") else math.inf
    return float(min(max(h, 1e-3), top))


def _printed_bump(b, wider: float, taller: float):
    """``b`` with its base ``wider`` (mm, every span) and ``taller`` (mm), still a cap."""
    if b.diameter is not None:  # one number gives its spans (a round cap)
        grown = {"diameter": b.diameter + wider}
    else:  # each span its own (an oval)
        grown = {"diameter_x": b.diameter_x + wider, "diameter_y": b.diameter_y + wider}
    low = min(grown.values()) / 2
    return replace(b, **grown, height=min(b.height + taller, low))


def _printed(design: Design, s: np.ndarray, u: np.ndarray) -> Design:
    """One finger as the printer might make it (``s`` in -1..1, ``u`` in 0..1)."""
    tol = design.tolerance
    p = tol.print
    g, ins, m = design.groove, design.insert, design.membrane
    changes = {}
    if g is not None and p:
        changes["groove"] = replace(g, width=g.width + s[0] * p, depth=g.depth + s[1] * p)
    if ins is not None:
        recess = ins.recess
        if tol.recess is not None:
            recess += tol.recess[0] + u[3] * (tol.recess[1] - tol.recess[0])
        changes["insert"] = replace(ins, groove_width=ins.groove_width + s[2] * p, recess=recess)
    if design.bumps and p:  # every bump by the same draw: one printer made them all
        changes["bumps"] = tuple(_printed_bump(b, s[4] * p, s[5] * p) for b in design.bumps)
    if tol.thickness is not None:
        t = tol.thickness[0] + u[7] * (tol.thickness[1] - tol.thickness[0])
        changes["membrane"] = replace(m, thickness=t)
    return replace(design, **changes) if changes else design
