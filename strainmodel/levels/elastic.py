"""The elastic level: pretension and bending stiffness, where they matter.

The membrane's energy (stretching of the whole membrane plus bending of a sheet of
thickness t) minimised in the thick corridor, by :mod:`strainmodel._elastic`, to an
error bound of a tenth of what bending is estimated to change, at most 1e-4 and at
least the tolerance. Only t and the pretension matter, through the bending length
t / sqrt(12 eps).

Under ``auto`` the thick answer stands where bending is estimated to change it by no
more than the tolerance (:func:`strainmodel._elastic.bending_estimate`; the sweep's
``level_estimates`` say by how much); a position whose membrane keeps its rest shape
is at rest at every level.
"""

from __future__ import annotations

import numpy as np

from .. import _geometry as geo
from .._elastic import (
    COARSE_SAMPLING,
    _domain,
    bending_estimate,
    elastic_batch,
    elastic_rest_length,
    fine_view,
)
from .._errors import ParameterError
from .._methods import Method
from . import register
from .thick import Thick

__all__ = ["Elastic"]

#: a sweep of at most this many elastic positions keeps their membranes for drawing
DRAWN_KEPT = 4


def _placed_on(view, shifts, placed):
    """The finger's placement at ``shifts`` over ``view``'s (finer) curves.

    Placed again on them (the scene's chord moves a lift that the corridor's closing
    feels), unless the placement was given: an image's comes from the finger's whole
    footprint, which a 2-D section cannot place it by (a dot beside the strip lifts it).
    """
    return placed if placed.given else view.placed(shifts)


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

    def corridor(self, scene, default_clamps: bool) -> None:
        """The thick corridor; and the finger eroded for the energy and the estimate.

        Each when first asked for (:func:`strainmodel._elastic.eroded_finger`): the
        energy's at SAMPLING, its corners' arcs as finely as the surface's (where the
        finger rides on a dot by a corner, the membrane's direction there is their
        common tangent, and at 1e-6 a chord's tilted it by enough to move the answer
        1.4e-5 strain); the bending estimate's at COARSE_SAMPLING (its paths cost a
        third more on the finer one, for nothing).
        """
        super().corridor(scene, default_clamps)
        scene.level_cache["eroded_fingers"] = {}

    def usable(self, membrane) -> bool:
        """Whether the membrane has a thickness and a pretension."""
        return membrane.thickness > 0.0 and membrane.pretension > 0.0

    def refine(
        self, scene, shifts, placed, length, bound, methods, levels, turning, rest, estimates
    ):
        """Answer by the energy where the thick answer may be off by more than the tolerance.

        Positions at rest are at rest at every level (labelled elastic). Under ``auto``,
        the others keep the thick answer where bending is estimated to change it by no
        more than the tolerance (:func:`strainmodel._elastic.bending_estimate`, written
        to ``estimates``; where the turning's bound is far above the tolerance, nothing
        is drawn, the energy minimised, and ``estimates`` says what bending changed);
        asked for by name, the elastic level answers them all. Each is
        solved to a bound of a tenth of what bending changed there (judged on its answer), at most
        :data:`~strainmodel._elastic.ELASTIC_TOLERANCE` and at least the tolerance.
        """
        none = methods == Method.NONE.value
        moved = ~none & (length > scene.rest_length + 1e-12)
        levels[none] = self.name
        levels[moved] = self.answers_as
        # Everything on the finely sampled curves, whatever the tolerance (a coarse
        # polygon's corners are kinks bending cannot be told from), the finger placed on
        # them too: a lift off by the scene's chord opens the corridor where it closes,
        # which bending feels (1e-3 strain for 3e-4 mm by a corner: the estimate too).
        fine = fine_view(scene)
        solvable = _domain(fine)[2]
        if scene.auto:
            view = fine_view(scene, COARSE_SAMPLING)  # (the estimate's: its paths cost less)
            on = _placed_on(view, shifts, placed)

            def surface(p):
                return self._surface(view, shifts, on, p)

            tol = scene.tolerance
            # (where the energy cannot be minimised, every estimate is drawn: it goes into
            # the bound, which the turning's cannot stand in for)
            reach = None if solvable else np.inf  # (None: the kernel's ESTIMATE_REACH)
            est, sure = bending_estimate(view, shifts, on.lift, turning, moved, surface, tol, reach)
            estimates[~none] = est[~none]  # (0 where nothing moved)
            need = moved & (est > tol)
        else:
            need = moved
        idx = np.flatnonzero(need)
        if idx.size == 0:
            return
        if not solvable:  # no flat for the membrane to leave along: no energy
            if not scene.auto:
                raise ParameterError(
                    "level='elastic' needs the finger's bottom flat beside what the membrane "
                    "spans or wraps (for its ends; a V or round finger has none): use level="
                    "'thick' or 'auto'"
                )
            bound[idx] += est[idx]  # the thick answer, vouched for as far as bending goes
            return
        sub = shifts[idx]
        at = _placed_on(fine, sub, placed.subset(idx))
        surfaces = self._surfaces(fine, sub, at)
        thick = (length[idx] - scene.rest_length) / scene.gauge
        res = elastic_batch(fine, sub, at.lift, surfaces, thick, scene.tolerance)
        if scene.auto:  # where the turning's bound stood in for the estimate: measured
            got = (res.length - elastic_rest_length(scene)) / scene.gauge - thick
            estimates[idx[sure[idx]]] = np.abs(got[sure[idx]])
        length[idx] = res.length
        bound[idx] = res.bound
        methods[idx] = Method.ENERGY.value
        levels[idx] = self.name
        rest[idx] = elastic_rest_length(scene)
        # a few positions' membranes kept, so that drawing one (sm.solve, Sweep.solution)
        # does not solve it again (a whole sweep's would take memory for nothing)
        # (with the surface they lie on: the level's cache outlives a surface)
        scene.level_cache["drawn"] = (
            {
                float(u): (scene.original[1], float(H), shape, float(L), float(b))
                for u, H, shape, L, b in zip(
                    sub, at.lift, res.shapes, res.length, res.bound, strict=True
                )
            }
            if idx.size <= DRAWN_KEPT
            else {}
        )

    @classmethod
    def _surfaces(cls, scene, shifts, placed) -> list:
        """The surface under the finger at each position: vertices (x, z), mm.

        One profile for all the positions where nothing sinks (the surface is the same
        surface wherever the finger is: the points where it rides at any of them are
        points of it too), each its own where the placement sinks features.
        """
        own = np.zeros(shifts.size, dtype=bool)
        if placed.sinks is not None:
            own = (placed.sinks > 0).any(axis=0)
        out: list = [None] * shifts.size
        rest = np.flatnonzero(~own)
        if rest.size:
            sp, _ = scene.surface_profile(shifts[rest], placed.lift[rest])
            for p in rest:
                out[p] = (sp.x, sp.z)
        for p in np.flatnonzero(own):
            out[p] = cls._surface(scene, shifts, placed, p)
        return out

    @staticmethod
    def _surface(scene, shifts, placed, p):
        """The surface under the finger at position ``p``: vertices (x, z), mm.

        Sunk where the placement sinks features.
        """
        fx0, fx1 = scene.finger.span
        if placed.sinks is not None and (placed.sinks[:, p] > 0).any():
            lo, hi = fx0 + shifts[p] - 1.0, fx1 + shifts[p] + 1.0
            return scene.sunk_window(placed.sinks[:, p], lo, hi)
        sp, _ = scene.surface_profile(np.array([shifts[p]]), np.array([placed.lift[p]]))
        return sp.x, sp.z

    def solve_one(self, scene, u: float):
        """The membrane at one position by energy minimisation, drawn whole.

        To the bound a sweep solves that position to (a tenth of what bending changes there);
        the membrane a sweep of a few positions just solved there, if it is this scene's.
        """
        view = fine_view(scene)
        H = view.lift_at(u)
        sp, _ = view.surface_profile(np.array([u]), np.array([H]))
        tx, tz, xs, floor, ceil = view.exact_path(sp, u, H)
        drawn = scene.level_cache.get("drawn", {}).get(float(u))
        if (
            drawn is not None
            and drawn[0] is scene.original[1]
            and abs(drawn[1] - H) <= 1e-12 * (1.0 + abs(H))
        ):
            _, _, (px, pz), L, bound = drawn  # (the sweep's, just solved)
        else:
            thick = (geo.path_length(tx, tz) - view.rest_length) / view.gauge
            res = elastic_batch(
                view, np.array([u]), np.array([H]), [(sp.x, sp.z)], thick, scene.tolerance
            )
            (px, pz), L, bound = res.shapes[0], float(res.length[0]), float(res.bound[0])
        rest = elastic_rest_length(scene)
        return scene.make_solution(
            u, H, L, px, pz, xs, floor, ceil, Method.ENERGY, bound, rest, self.name
        )
