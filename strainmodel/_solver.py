"""solve / sweep: placement, membrane and strain behind one interface of methods."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from itertools import pairwise

import numpy as np

from . import _geometry as geo
from ._baseline import grid_length
from ._closed import NotchGeometry, as_notch, closed_form_lengths, closed_lift
from ._errors import MethodNotApplicable, ParameterError, check_finite, check_positive, fmt
from ._features import Feature, Plate
from ._profile import Profile
from ._simodel import si_model_length

__all__ = ["Method", "Solution", "Sweep", "solve", "sweep"]

_EPS = 1e-9  # mm: contact detection and floating-point slack
_FP_BOUND = 1e-12  # strain: error bound of an exact or closed-form answer on exact geometry


class Method(StrEnum):
    """How a strain was (or is to be) computed."""

    AUTO = "auto"  #: choose per position: none, closed form, or exact on just-fine-enough profiles
    NONE = "none"  #: nothing in reach: zero strain, no work
    CLOSED_FORM = "closed_form"  #: the SI's geometric models (and the spherical cap), exact
    EXACT = "exact"  #: shortest path in the corridor between polylines, exact for polylines
    SI_MODEL = "si_model"  #: the SI's mathematical model (eq. 5, 8, 11) as written
    GRID = "grid"  #: baseline: heights on a grid, length minimised with scipy

    @classmethod
    def parse(cls, value) -> Method:
        try:
            return cls(value)
        except ValueError as err:
            names = ", ".join(m.value for m in cls if m is not cls.NONE)
            raise ParameterError(f"method={value!r} is not one of: {names}") from err


@dataclass(frozen=True)
class Solution:
    """The membrane at one finger position.

    Lengths in mm, strain dimensionless; x in the surface's coordinates unless
    said. ``contacts`` are the x-spans where the membrane lies on the surface,
    ``supports`` where it lies on the finger, ``free_spans`` where it touches
    neither (spans may be points).
    """

    shift: float
    strain: float
    elongation: float
    lift: float
    length: float
    rest_length: float
    gauge: float
    clamps: tuple[float, float]
    membrane: Profile
    contacts: tuple[tuple[float, float], ...]
    supports: tuple[tuple[float, float], ...]
    free_spans: tuple[tuple[float, float], ...]
    method: Method
    error_bound: float


@dataclass(frozen=True)
class Sweep:
    """Strain and placement at many finger positions (arrays of shape (n,))."""

    shifts: np.ndarray
    strain: np.ndarray
    elongation: np.ndarray
    lift: np.ndarray
    length: np.ndarray
    rest_length: float
    gauge: float
    methods: np.ndarray
    error_bound: np.ndarray
    _scene: _Scene = field(repr=False)

    def solution(self, i: int) -> Solution:
        """The full Solution (membrane, contacts) at position ``i``, by the method used there."""
        m = Method(str(self.methods[i]))
        return self._scene.solve_one(float(self.shifts[i]), m)

    @property
    def method_counts(self) -> dict[str, int]:
        """How many positions each method answered."""
        vals, counts = np.unique(self.methods, return_counts=True)
        return {str(v): int(c) for v, c in zip(vals, counts, strict=True)}


@dataclass
class _Scene:
    finger: Profile
    surface: Profile | Plate
    xa: float
    xb: float
    gauge: float
    min_lift: float | None
    tolerance: float
    grid_points: int
    method: Method
    notch: NotchGeometry | None = None
    rest_length: float = 0.0
    pieces: tuple = ()  #: (ka, kb, flat, on_finger): spans between points the membrane passes
    rest_x: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rest_z: np.ndarray = field(default_factory=lambda: np.zeros(0))
    _rest_cum: np.ndarray = field(default_factory=lambda: np.zeros(0))
    _profiles: dict = field(default_factory=dict)

    # -- set-up ---------------------------------------------------------------------
    @classmethod
    def build(cls, finger, surface, clamps, gauge, min_lift, method, tolerance, grid_points):
        if not isinstance(finger, Profile):
            raise ParameterError(f"finger={finger!r} must be a strainmodel.Profile")
        if not isinstance(surface, Profile | Plate):
            raise ParameterError(f"surface={surface!r} must be a strainmodel.Profile or Plate")
        fx0, fx1 = finger.span
        if clamps is None:
            xa, xb = fx0, fx1
        else:
            try:
                xa, xb = (float(c) for c in clamps)
            except (TypeError, ValueError) as err:
                raise ParameterError(f"clamps={clamps!r} must be two x positions in mm") from err
            if not (math.isfinite(xa) and math.isfinite(xb)) or xa >= xb:
                raise ParameterError(
                    f"clamps=({fmt(xa)}, {fmt(xb)}) mm must be finite and increasing"
                )
            if xa < fx0 or xb > fx1:
                raise ParameterError(
                    f"clamps=({fmt(xa)}, {fmt(xb)}) mm must lie on the finger, "
                    f"x={fmt(fx0)}..{fmt(fx1)} mm"
                )
        g = xb - xa if gauge is None else check_positive("gauge", gauge)
        ml = None if min_lift is None else check_finite("min_lift", min_lift)
        scene = cls(
            finger=finger,
            surface=surface,
            xa=xa,
            xb=xb,
            gauge=g,
            min_lift=ml,
            tolerance=check_positive("tolerance", tolerance, "(strain)"),
            grid_points=_check_points(grid_points, Method.parse(method)),
            method=Method.parse(method),
        )
        scene.notch = scene._flat_notch()
        px, pz = geo.shortest_path(*scene._rest_portals())
        scene.rest_length = geo.path_length(px, pz)
        scene.rest_x, scene.rest_z = px, pz
        scene._rest_cum = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(px), np.diff(pz)))])
        scene.pieces = scene._pin_pieces()
        return scene

    def _pin_pieces(self) -> tuple:
        """Split the clamp span where the membrane always lies on the finger.

        Interior minima of a taut string sit where it wraps the finger (the ceiling),
        so the membrane never dips below the finger's lowest level z_min + H; where
        the finger is at that level the membrane lies on it, whatever the surface.
        Those vertices cut the problem into independent pieces (a notch: margin,
        groove, margin); a piece that is flat at z_min is straight.
        """
        f = self.finger
        gl = f.lower(f.x)
        zmin = float(gl.min())
        # (CAD sections carry rounding: vertices within 1e-9 mm of the lowest count.)
        low = gl <= zmin + 1e-9
        pins = np.unique(f.x[low & (f.x > self.xa) & (f.x < self.xb)])
        knots = [self.xa, *pins.tolist(), self.xb]
        out = []
        for ka, kb in pairwise(knots):
            inside = (f.x > ka) & (f.x < kb)
            # No vertex between: the finger is straight there, flat if its middle is at z_min.
            flat = not inside.any() and f.lower((ka + kb) / 2) <= zmin + 1e-9
            # A piece whose rest shape lies on the finger throughout (a rounded edge)
            # keeps it: the surface, under the finger, cannot push it off.
            q = np.union1d(f.x[inside], self.rest_x[(self.rest_x > ka) & (self.rest_x < kb)])
            q = np.concatenate([[ka], q, [kb]])
            q = np.concatenate([q, (q[1:] + q[:-1]) / 2])  # both are straight between these
            gap = f.lower(q) - np.interp(q, self.rest_x, self.rest_z)
            on_finger = bool(np.all(np.abs(gap) <= 1e-9))
            out.append((ka, kb, bool(flat), on_finger))
        return tuple(out)

    def _flat_notch(self) -> NotchGeometry | None:
        """The notch, if the finger is one and the clamps sit on its flat bottom."""
        n = as_notch(self.finger)
        if n is None:
            return None
        on_flat = n.x0 <= self.xa <= n.left and n.right <= self.xb <= n.x1
        return n if on_flat else None

    def _rest_portals(self):
        f = self.finger
        inside = (f.x > self.xa) & (f.x < self.xb)
        xs = np.unique(f.x[inside])
        ceil = f.lower(xs)
        a = (self.xa, float(f.lower(self.xa)))
        b = (self.xb, float(f.lower(self.xb)))
        # No surface: a floor below everything the path can reach (its hull's lowest point).
        low = min(float(ceil.min(initial=np.inf)), a[1], b[1]) - 1.0 - (self.xb - self.xa)
        return xs, np.full(xs.size, low), ceil, a, b

    def check_shifts(self, shifts: np.ndarray) -> None:
        if shifts.size == 0:
            raise ParameterError("shifts is empty; give at least one finger position in mm")
        bad = ~np.isfinite(shifts)
        if bad.any():
            raise ParameterError(f"shift={fmt(float(shifts[bad][0]))} mm must be finite")
        if isinstance(self.surface, Profile):
            fx0, fx1 = self.finger.span
            lo, hi = fx0 + shifts.min(), fx1 + shifts.max()
            sx0, sx1 = self.surface.span
            if sx0 > lo or sx1 < hi:
                raise ParameterError(
                    f"surface spans x={fmt(sx0)}..{fmt(sx1)} mm but the finger reaches "
                    f"x={fmt(lo)}..{fmt(hi)} mm; the surface must cover the finger"
                )

    # -- helpers ----------------------------------------------------------------------
    def sampling(self) -> float:
        """Chord tolerance (mm) for curved features.

        Sampling a curve inside itself by at most t shortens the membrane by at most
        (wrap angle) * t (the length of a string around a circle grows with its
        radius at the rate of the wrap angle), and the lift is exact, so the strain
        error is at most turning * t / gauge, the turning being <= pi one-sided.
        """
        return self.tolerance * self.gauge / math.pi

    def lift(self, shifts: np.ndarray) -> np.ndarray:
        """Riding lift (exact for Plates: curves are not sampled) with the min_lift floor, mm."""
        if isinstance(self.surface, Plate):
            h = geo.plate_lift(self.finger, self.surface, shifts)
        else:
            h = geo.lift(self.finger, self.surface, shifts)
        return self._floor(h)

    def bound(self, turning, tol):
        """Strain error bound of the exact solver for the given membrane turning (rad)."""
        return turning * tol * (1.0 + 1e-3) / self.gauge + _FP_BOUND

    def surface_profile(self, shifts: np.ndarray, lift=None) -> tuple[Profile, float]:
        """The surface under the finger at ``shifts`` as a Profile, and its chord
        tolerance (mm; 0 where it is exact).

        Curved features are sampled inside the curve. Given the (exact) ``lift``, the
        true surface points where a finger vertex rests on a curve are added, so the
        sampled surface meets the finger where it rides, as the real one does.
        """
        if isinstance(self.surface, Profile):
            return self.surface, 0.0
        fx0, fx1 = self.finger.span
        lo, hi = fx0 + float(shifts.min()), fx1 + float(shifts.max())
        tol = self.sampling()
        key = (lo, hi, tol)
        if key not in self._profiles:
            self._profiles = {key: self.surface.profile(lo, hi, tol)}
        sp = self._profiles[key]
        if not any(f.circle is not None for f in self.surface.features):
            return sp, 0.0
        if lift is None:
            return sp, tol
        f = self.finger
        xv = f.x[None, :] + shifts[:, None]
        zt = self.surface.height_at(xv)
        riding = (zt > 0.0) & (zt >= f.lower(f.x)[None, :] + lift[:, None] - 1e-9)
        xr = np.unique(xv[riding])
        xr = xr[(xr > sp.x[0]) & (xr < sp.x[-1]) & ~np.isin(xr, sp.x)]
        if xr.size == 0:
            return sp, tol
        x = np.concatenate([sp.x, xr])
        z = np.concatenate([sp.z, self.surface.height_at(xr)])
        order = np.argsort(x, kind="stable")
        return Profile(x[order], z[order], "surface"), tol

    def in_reach(self, shifts: np.ndarray) -> np.ndarray:
        """Number of plate features under the finger at each shift (Plates only)."""
        left, right = self.surface.extents
        fx0, fx1 = self.finger.span
        n_left = np.searchsorted(left, fx1 + shifts, side="left")
        n_gone = np.searchsorted(right, fx0 + shifts, side="right")
        return n_left - n_gone

    def base_lift(self) -> float:
        """Lift on a bare plate (finger resting on z = 0), mm."""
        h = -float(self.finger.lower(self.finger.x).min())
        return h if self.min_lift is None else max(h, self.min_lift)

    def _floor(self, h):
        return h if self.min_lift is None else np.maximum(h, self.min_lift)

    def _single_feature(self, u: float) -> tuple[Feature, float] | None:
        if not isinstance(self.surface, Plate):
            return None
        k = self.in_reach(np.array([u]))[0]
        if k != 1:
            return None
        fx0, _ = self.finger.span
        j = int(np.searchsorted(self.surface.extents[1], fx0 + u, side="right"))
        return self.surface.features[j], float(self.surface.centres[j])

    # -- one position ---------------------------------------------------------------
    def solve_one(self, u: float, method: Method) -> Solution:
        if method is Method.AUTO:
            method = self._auto_one(u)
        if method is Method.NONE:
            return self._none_solution(u)
        if method is Method.CLOSED_FORM:
            return self._closed_one(u)
        if method is Method.EXACT:
            return self._exact_one(u)
        if method is Method.SI_MODEL:
            return self._si_one(u)
        return self._grid_one(u)

    def _auto_one(self, u: float) -> Method:
        if isinstance(self.surface, Plate):
            k = self.in_reach(np.array([u]))[0]
            if k == 0:
                return Method.NONE
            if k == 1 and self.notch is not None:
                return Method.CLOSED_FORM
        return Method.EXACT

    def _window_profile(self, u: float):
        return self.surface_profile(np.array([u]))

    def _exact_one(self, u: float) -> Solution:
        H = self.lift(np.array([u]))
        sp, tol = self.surface_profile(np.array([u]), H)
        H = float(H[0])
        px, pz, xs, floor, ceil = self._exact_path(sp, u, H)
        L = geo.path_length(px, pz)
        bound = self.bound(geo.turning_angle(px, pz), tol)
        return self._solution(u, H, L, px, pz, xs, floor, ceil, Method.EXACT, bound)

    def _exact_path(self, sp: Profile, u: float, H: float):
        """The membrane between the clamps by the funnel (one position, drawn whole)."""
        f = self.finger
        ax, bx = self.xa + u, self.xb + u
        a = (ax, float(f.lower(self.xa)) + H)
        b = (bx, float(f.lower(self.xb)) + H)
        # Portals at the surface's and the finger's vertices. The finger's own are
        # evaluated at its vertices, not at (x + u) - u: a rounding off a groove wall
        # would put the portal's top on the wrong side of it.
        fx = f.x + u
        fin = (fx > ax) & (fx < bx)
        srf = (sp.x > ax) & (sp.x < bx)
        xs = np.concatenate([sp.x[srf], fx[fin]])
        ceil = np.concatenate([f.lower(sp.x[srf] - u), f.lower(f.x[fin])]) + H
        order = np.argsort(xs, kind="stable")
        xs, ceil = xs[order], ceil[order]
        xs, first = np.unique(xs, return_index=True)
        ceil = np.minimum.reduceat(ceil, first) if xs.size else ceil
        floor = np.minimum(sp.upper(xs), ceil)
        px, pz = geo.shortest_path(xs, floor, ceil, a, b)
        return px, pz, xs, floor, ceil

    def _solution(self, u, H, L, px, pz, xs, floor, ceil, method, bound) -> Solution:
        q = np.union1d(xs, px)
        m = np.interp(q, px, pz)
        lo = np.interp(q, xs, floor) if xs.size else np.full(q.size, -np.inf)
        hi = np.interp(q, xs, ceil) if xs.size else np.full(q.size, np.inf)
        # At the clamps the finger holds the membrane.
        lo[[0, -1]] = self._surface_at(q[[0, -1]])
        hi[[0, -1]] = m[[0, -1]]
        contacts = geo.contact_spans(q, m - lo, _EPS)
        supports = geo.contact_spans(q, hi - m, _EPS)
        free = geo.free_spans(float(q[0]), float(q[-1]), contacts + supports)
        dl = max(L - self.rest_length, 0.0)
        return Solution(
            shift=u,
            strain=dl / self.gauge,
            elongation=dl,
            lift=H,
            length=L,
            rest_length=self.rest_length,
            gauge=self.gauge,
            clamps=(self.xa + u, self.xb + u),
            membrane=Profile(px, pz, "membrane"),
            contacts=contacts,
            supports=supports,
            free_spans=free,
            method=method,
            error_bound=bound,
        )

    def _surface_at(self, x):
        if isinstance(self.surface, Plate):
            return self.surface.height_at(x)
        return self.surface.upper(x)

    def _none_solution(self, u: float) -> Solution:
        """Nothing under the finger: the membrane keeps its rest shape, lifted by H."""
        H = self.base_lift()
        xs, floor, ceil, a, b = self._rest_portals()
        px, pz = geo.shortest_path(xs, floor, ceil, a, b)
        return self._solution(
            u,
            H,
            self.rest_length,
            px + u,
            pz + H,
            xs + u,
            np.zeros(xs.size),
            ceil + H,
            Method.NONE,
            0.0,
        )

    def _closed_one(self, u: float) -> Solution:
        if self.notch is None:
            raise MethodNotApplicable(
                "closed_form",
                "the finger is not one rectangular notch with clamps on its flat bottom",
            )
        one = self._single_feature(u)
        if one is None:
            if isinstance(self.surface, Plate) and self.in_reach(np.array([u]))[0] == 0:
                return self._none_solution(u)
            raise MethodNotApplicable(
                "closed_form", "the closed forms need a Plate with one feature under the finger"
            )
        feat, xc = one
        n = self.notch
        H = float(self._floor(closed_lift(n, feat, xc, np.array([u]))[0]))
        Ln, _ = closed_form_lengths(n, feat, xc, np.array([u]), np.array([H]))
        # The membrane for display: the exact path over the feature sampled very finely.
        sp = Plate([(feat, xc)]).profile(self.xa + u, self.xb + u, 1e-7 * max(feat.height, 1e-3))
        px, pz, xs, floor, ceil = self._exact_path(sp, u, H)
        L = self.rest_length + float(Ln[0]) - n.width
        return self._solution(u, H, L, px, pz, xs, floor, ceil, Method.CLOSED_FORM, _FP_BOUND)

    def _si_length(self, u: float) -> tuple[float, float, float] | None:
        """(lift, length, strain bound) by the SI's model; None with nothing in reach."""
        if self.notch is None:
            raise MethodNotApplicable(
                "si_model", "the finger is not one rectangular notch with clamps on its flat bottom"
            )
        if not isinstance(self.surface, Plate):
            raise MethodNotApplicable("si_model", "the model needs a Plate of analytic features")
        n = self.notch
        left, right = self.surface.extents
        near = np.flatnonzero((right > n.x0 + u) & (left < n.x1 + u))
        if near.size == 0:
            return None
        if near.size > 1:
            raise MethodNotApplicable(
                "si_model", f"{near.size} features are under the finger; the model has one apex"
            )
        k = int(near[0])
        feat, xc = self.surface.features[k], float(self.surface.centres[k])
        Ln, H, err = si_model_length(
            n, feat, xc, u, self.min_lift, self.grid_points, max_error=1e-3
        )
        return H, self.rest_length + Ln - n.width, err / self.gauge

    def _si_one(self, u: float) -> Solution:
        r = self._si_length(u)
        if r is None:
            return self._none_solution(u)
        H, L, bound = r
        sp, _ = self._window_profile(u)  # the membrane drawn by the exact solver
        px, pz, xs, floor, ceil = self._exact_path(sp, u, H)
        return self._solution(u, H, L, px, pz, xs, floor, ceil, Method.SI_MODEL, bound)

    def _grid_length(self, u: float) -> tuple[float, float, float, Profile]:
        """(lift, length, strain bound, surface profile) by the grid baseline."""
        sp, _ = self._window_profile(u)
        H = float(self.lift(np.array([u]))[0])
        f = self.finger
        za = float(f.lower(self.xa)) + H
        zb = float(f.lower(self.xb)) + H

        def ceil(x):
            return f.lower(x - u) + H

        L, gx, gz = grid_length(
            self._surface_at, ceil, self.xa + u, za, self.xb + u, zb, self.grid_points
        )
        # Raised by the height it cuts through the true surface (or finger) between its
        # points, the grid membrane becomes feasible: that bounds how much too short it
        # is (twice the cut, for the two ends). Vertical cuts are large on steep
        # flanks, so this bound is honest but loose there.
        tol = self.sampling() if isinstance(self.surface, Plate) else 0.0
        probe = np.union1d(sp.x[(sp.x > gx[0]) & (sp.x < gx[-1])], gx)
        cut = np.maximum(self._surface_at(probe) - np.interp(probe, gx, gz), 0.0).max()
        fin = f.x + u
        inside = (fin > gx[0]) & (fin < gx[-1])
        over = np.maximum(np.interp(fin[inside], gx, gz) - ceil(fin[inside]), 0.0)
        err = 2.0 * (cut + tol + over.max(initial=0.0)) + 1e-10 * L
        return H, L, err / self.gauge, sp

    def _grid_one(self, u: float) -> Solution:
        H, L, bound, sp = self._grid_length(u)
        px, pz, xs, floor, cl = self._exact_path(sp, u, H)
        return self._solution(u, H, L, px, pz, xs, floor, cl, Method.GRID, bound)

    # -- many positions ---------------------------------------------------------------
    def sweep(self, shifts: np.ndarray) -> Sweep:
        n = shifts.size
        strain = np.zeros(n)
        lift = np.zeros(n)
        length = np.full(n, self.rest_length)
        bound = np.zeros(n)
        methods = np.empty(n, dtype="<U11")
        todo = np.ones(n, dtype=bool)
        m = self.method
        if m in (Method.AUTO, Method.CLOSED_FORM) and isinstance(self.surface, Plate):
            k = self.in_reach(shifts)
            none = k == 0
            lift[none] = self.base_lift()
            methods[none] = Method.NONE.value
            todo &= ~none
            if self.notch is not None:
                self._closed_batch(shifts, todo & (k == 1), lift, length, bound, methods)
                todo &= ~(k == 1)
        if m is Method.CLOSED_FORM and todo.any():
            self._closed_one(float(shifts[np.flatnonzero(todo)[0]]))  # raises with the reason
        if m in (Method.AUTO, Method.EXACT) and todo.any():
            self._exact_batch(shifts, todo, lift, length, bound, methods)
        elif todo.any():
            # The per-position methods: lengths only, no membrane drawn.
            for i in np.flatnonzero(todo):
                u = float(shifts[i])
                if m is Method.SI_MODEL:
                    r = self._si_length(u)
                    if r is None:
                        lift[i], methods[i] = self.base_lift(), Method.NONE.value
                        continue
                    lift[i], length[i], bound[i] = r
                else:
                    lift[i], length[i], bound[i], _ = self._grid_length(u)
                methods[i] = m.value
        elong = np.maximum(length - self.rest_length, 0.0)
        strain = elong / self.gauge
        return Sweep(
            shifts=shifts,
            strain=strain,
            elongation=elong,
            lift=lift,
            length=length,
            rest_length=self.rest_length,
            gauge=self.gauge,
            methods=methods,
            error_bound=bound,
            _scene=self,
        )

    def _closed_batch(self, shifts, sel, lift, length, bound, methods) -> None:
        if not sel.any():
            return
        idx = np.flatnonzero(sel)
        u = shifts[idx]
        fx0, _ = self.finger.span
        j = np.searchsorted(self.surface.extents[1], fx0 + u, side="right")
        n = self.notch
        for k in np.unique(j):
            pick = idx[j == k]
            feat = self.surface.features[k]
            xc = float(self.surface.centres[k])
            H = self._floor(closed_lift(n, feat, xc, shifts[pick]))
            Ln, _ = closed_form_lengths(n, feat, xc, shifts[pick], H)
            lift[pick] = H
            length[pick] = self.rest_length + Ln - n.width
        bound[idx] = _FP_BOUND
        methods[idx] = Method.CLOSED_FORM.value

    def _exact_batch(self, shifts, sel, lift, length, bound, methods) -> None:
        idx = np.flatnonzero(sel)
        u = shifts[idx]
        f = self.finger
        H = self.lift(u)
        sp, tol = self.surface_profile(u, H)
        total = np.zeros(u.size)
        turning = np.zeros(u.size)
        top = _RangeMax(sp.z)
        for ka, kb, flat, on_finger in self.pieces:
            if flat:
                total += kb - ka
                continue
            if on_finger:
                total += float(np.interp(kb, self.rest_x, self._rest_cum)) - float(
                    np.interp(ka, self.rest_x, self._rest_cum)
                )
                continue
            # Where the surface stays under the membrane's rest shape, the piece keeps it.
            inner = self.rest_x[(self.rest_x > ka) & (self.rest_x < kb)]
            rx = np.concatenate([[ka], inner, [kb]])
            rz = np.interp(rx, self.rest_x, self.rest_z)
            rest_len = geo.path_length(rx, rz)
            xa, xb = ka + u, kb + u
            i0 = np.searchsorted(sp.x, xa, side="right")
            i1 = np.searchsorted(sp.x, xb, side="left")
            high = np.maximum(top(i0, i1), np.maximum(sp.upper(xa), sp.upper(xb)))
            touched = high > rz.min() + H + _EPS
            piece = np.full(u.size, rest_len)
            rows = np.flatnonzero(touched)
            if rows.size:
                za = float(f.lower(ka)) + H[rows]
                zb = float(f.lower(kb)) + H[rows]
                # The surface's upper hull, and where it crosses the finger, the finger's
                # lower hull, and so on (mostly the surface alone is in reach).
                piece[rows], turn = geo.two_sided_batch(
                    sp.x, sp.z, f.x, f.z, u[rows], H[rows], xa[rows], za, xb[rows], zb, _EPS
                )
                turning[rows] += turn
            total += piece
        lift[idx] = H
        length[idx] = total
        bound[idx] = self.bound(turning, tol)
        methods[idx] = Method.EXACT.value


class _RangeMax:
    """Maxima of z over index ranges [i0, i1), vectorised (a sparse table)."""

    def __init__(self, z: np.ndarray) -> None:
        self.levels = [np.asarray(z, dtype=float)]
        k = 1
        while 2 * k <= z.size:
            prev = self.levels[-1]
            self.levels.append(np.maximum(prev[:-k], prev[k:]))
            k *= 2

    def __call__(self, i0: np.ndarray, i1: np.ndarray) -> np.ndarray:
        n = np.maximum(i1 - i0, 0)
        j = np.floor(np.log2(np.maximum(n, 1))).astype(int)
        out = np.full(i0.shape, -np.inf)
        for lvl in np.unique(j[n > 0]):
            sel = (j == lvl) & (n > 0)
            t = self.levels[lvl]
            a = t[i0[sel]]
            b = t[i1[sel] - (1 << lvl)]
            out[sel] = np.maximum(a, b)
        return out


def _check_points(n, method: Method) -> int:
    if n is None:
        return 4001 if method is Method.SI_MODEL else 801
    try:
        k = int(n)
    except (TypeError, ValueError) as err:
        raise ParameterError(f"grid_points={n!r} must be a whole number of points") from err
    if k != n or k < 5:
        raise ParameterError(f"grid_points={n!r} must be a whole number >= 5")
    return k


def solve(
    finger: Profile,
    surface: Profile | Plate,
    shift: float = 0.0,
    clamps: tuple[float, float] | None = None,
    gauge: float | None = None,
    min_lift: float | None = None,
    method: str | Method = "auto",
    *,
    tolerance: float = 1e-6,
    grid_points: int | None = None,
) -> Solution:
    """Membrane strain with the finger at one position.

    Parameters
    ----------
    finger : Profile
        The finger's bottom in finger coordinates, mm (the membrane lies on it).
    surface : Profile or Plate
        The target surface, mm. A Plate lets ``method="auto"`` use closed forms.
    shift : float, mm
        The finger's position u along x.
    clamps : (float, float), mm, optional
        Clamp x positions on the finger (finger coordinates); default its ends.
    gauge : float, mm, optional
        Length the elongation is divided by; default the clamp distance.
    min_lift : float, mm, optional
        Floor on the lift H (a fixed rig height); riding contact when None.
    method : {"auto", "closed_form", "exact", "si_model", "grid"}
    tolerance : float
        Absolute strain accuracy asked of sampled curves (auto and exact on a Plate).
    grid_points : int, optional
        Grid size of the "si_model" (default 4001) and "grid" (default 801) methods.
    """
    scene = _Scene.build(finger, surface, clamps, gauge, min_lift, method, tolerance, grid_points)
    u = check_finite("shift", shift)
    scene.check_shifts(np.array([u]))
    return scene.solve_one(u, scene.method)


def sweep(
    finger: Profile,
    surface: Profile | Plate,
    shifts,
    clamps: tuple[float, float] | None = None,
    gauge: float | None = None,
    min_lift: float | None = None,
    method: str | Method = "auto",
    *,
    tolerance: float = 1e-6,
    grid_points: int | None = None,
) -> Sweep:
    """Strain at many finger positions ``shifts`` (mm), vectorised; see :func:`solve`."""
    scene = _Scene.build(finger, surface, clamps, gauge, min_lift, method, tolerance, grid_points)
    try:
        u = np.array(shifts, dtype=float).reshape(-1)
    except (TypeError, ValueError) as err:
        raise ParameterError(f"shifts={shifts!r} must be numbers in mm") from err
    scene.check_shifts(u)
    return scene.sweep(u)
