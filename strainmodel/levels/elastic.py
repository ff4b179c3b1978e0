"""The elastic level: pretension and bending stiffness, where they matter.

The membrane's energy (stretching of the whole membrane plus bending of a sheet of
thickness t) minimised in the thick corridor, by :mod:`strainmodel._elastic`. Only t
and the pretension matter, through the bending length t / sqrt(12 eps).

Where the answer need not be elastic the thick answer stands: a position whose
membrane keeps its rest shape is at rest at every level, and where the taut string
is itself nearly in equilibrium, U(elastic) <= U(taut) bounds how much longer the
elastic membrane can be (:func:`strainmodel._elastic.taut_gap_bound`). Where that
bound, over the gauge, is within the tolerance, the position keeps the thick level.
"""

from __future__ import annotations

import numpy as np

from .._elastic import elastic_batch, elastic_rest_length, taut_gap_bound
from . import register
from .thick import Thick

__all__ = ["Elastic"]


@register
class Elastic(Thick):
    """Thickness and pretension: the energy minimised where the thick answer may be off.

    Examples
    --------
    >>> import strainmodel as sm
    >>> r = sm.solve(sm.notch_profile(5.0), sm.Plate([(sm.Semicircle(0.7), 0.0)]), -1.0,
    ...              clamps=(0, 5), gauge=5, thickness=0.3, pretension=0.03)
    >>> round(r.strain, 3), r.level.value, r.method.value
    (0.072, 'elastic', 'energy')
    """

    name = "elastic"
    rank = 2
    answers_as = "thick"
    needs = "thickness > 0 mm and pretension > 0"
    refines = True

    def usable(self, thickness: float, pretension: float) -> bool:
        """Whether the membrane has a thickness and a pretension."""
        return thickness > 0.0 and pretension > 0.0

    def refine(self, scene, shifts, placed, length, bound, methods, levels, turning, rest):
        """Answer by the energy where the thick answer may be off by more than the tolerance.

        Positions at rest are at rest at every level (labelled elastic); the others
        within the bound keep the thick answer.
        """
        from .._solver import Method

        none = methods == Method.NONE.value
        moved = ~none & (length > scene.rest_length + 1e-12)
        gap = taut_gap_bound(scene, length - scene.rest_length, turning)
        need = moved & (gap / scene.gauge > scene.tolerance)
        levels[none] = self.name
        levels[moved & ~need] = self.answers_as
        idx = np.flatnonzero(need)
        if idx.size == 0:
            return
        fx0, fx1 = scene.finger.span
        surfaces = []
        for p in idx:
            if placed.sinks is not None and (placed.sinks[:, p] > 0).any():
                lo, hi = fx0 + shifts[p] - 1.0, fx1 + shifts[p] + 1.0
                surfaces.append(scene.sunk_window(placed.sinks[:, p], lo, hi))
            else:
                sp, _ = scene.surface_profile(np.array([shifts[p]]), np.array([placed.lift[p]]))
                surfaces.append((sp.x, sp.z))
        res = elastic_batch(scene, shifts[idx], placed.lift[idx], surfaces)
        length[idx] = res.length
        bound[idx] = res.bound
        methods[idx] = Method.ENERGY.value
        levels[idx] = self.name
        rest[idx] = elastic_rest_length(scene)

    def solve_one(self, scene, u: float):
        """The membrane at one position by energy minimisation, drawn whole."""
        from .._solver import Method

        H = scene.lift_at(u)
        sp, _ = scene.surface_profile(np.array([u]), np.array([H]))
        res = elastic_batch(scene, np.array([u]), np.array([H]), [(sp.x, sp.z)])
        px, pz = res.shapes[0]
        _, _, xs, floor, ceil = scene._exact_path(sp, u, H)
        L, bound, rest = float(res.length[0]), float(res.bound[0]), elastic_rest_length(scene)
        return scene._solution(
            u, H, L, px, pz, xs, floor, ceil, Method.ENERGY, bound, rest, self.name
        )
