"""The scene: a finger, a surface, clamps, a placement and a level, and how it is solved.

:class:`_Scene` holds what :func:`~strainmodel.solve` and :func:`~strainmodel.sweep` were
given, checked once, and the working corridor its level made of it; its methods are the
numerical methods' steps. :data:`METHODS` registers, per :class:`~strainmodel.Method`,
how one position is answered and the steps a sweep takes in order.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np

from .. import _geometry as geo
from .._errors import (
    MAX_LENGTH,
    MethodNotApplicable,
    ParameterError,
    check_coordinate,
    check_finite,
    check_positive,
    fmt,
    gauge_of,
)
from .._features import Feature, Plate, SphericalCap
from .._methods import Method
from .._offset import dilate_floor
from .._placement import (
    Placed,
    Placement,
    Riding,
    check_placement,
    feature_lifts,
    place,
    profile_features,
    sunk_profile,
)
from .._profile import MAX_POINTS, Profile
from .._registry import Registry
from ..levels import LEVELS, Level, MembraneLevel, MembraneParameters
from ._baseline import grid_length
from ._closed import NotchGeometry, as_notch, closed_form_lengths
from ._results import _EPS, _FP_BOUND, _PIN_TOL, Solution, Sweep
from ._simodel import si_model_length


def _nonneg(name: str, value, unit: str) -> float:
    if isinstance(value, bool):
        raise ParameterError(f"{name}={value!r} must be a number in {unit}")
    v = check_finite(name, value, unit)
    if v < 0.0:
        raise ParameterError(f"{name}={fmt(v)} {unit} must be >= 0")
    return v


@dataclass
class _Scene:
    """One finger over one surface between the clamps: what every method and level works on.

    Built once per solve or sweep (:meth:`build`), over another surface with
    :meth:`with_surface`. A membrane level (:class:`~strainmodel.levels.MembraneLevel`)
    works through its public members only (``tests/strainmodel/test_levels.py`` holds
    them to it): the working geometry (``finger``, ``surface``, ``xa``, ``xb``, ``gauge``,
    ``offset``, ``membrane`` (its :class:`~strainmodel.levels.MembraneParameters`;
    ``thickness``, ``pretension``), ``tolerance``, ``original``, ``sampling``,
    ``auto``),
    the membrane at rest (``rest_x``, ``rest_z``, ``rest_cum``, ``rest_length``,
    ``pieces``), its caches (``profiles``: the working surface's sampled profiles;
    ``level_cache``: the level's own, kept across surfaces; ``dilate_plate``), and the
    methods :meth:`exact_path` (the taut membrane at one position, drawn),
    :meth:`make_solution`, :meth:`surface_profile`, :meth:`sunk_window`, :meth:`portals`.
    """

    finger: Profile  #: the working finger (eroded and moved down by t/2 at the thick levels)
    surface: Profile | Plate  #: the working surface (dilated by t/2, base kept)
    xa: float
    xb: float
    gauge: float
    placement: Placement
    tolerance: float
    grid_points: int
    method: Method
    model: MembraneLevel  #: the membrane level (:mod:`.levels`)
    thickness: float = 0.0
    pretension: float = 0.0
    offset: float = 0.0  #: t/2 when the geometry is offset, else 0
    membrane: MembraneParameters = field(default_factory=MembraneParameters)
    original: tuple = ()  #: (finger, surface) as given
    notch: NotchGeometry | None = None
    rest_length: float = 0.0
    pieces: tuple = ()  #: (ka, kb, flat, on_finger): spans between points the membrane passes
    rest_x: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rest_z: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rest_cum: np.ndarray = field(default_factory=lambda: np.zeros(0))
    profiles: dict = field(default_factory=dict)
    dilate_plate: bool = False  #: a Plate to be dilated as a profile once the range is known
    level_cache: dict = field(default_factory=dict)  #: the level's, kept across surfaces
    _twin: tuple = ()  #: (the taut twin or None,) once asked (:meth:`taut_twin`); per surface
    auto: bool = False  #: whether the level is ``auto``'s (it may then answer a cheaper one)

    # -- set-up ---------------------------------------------------------------------
    @classmethod
    def build(
        cls,
        finger,
        surface,
        clamps,
        gauge,
        min_lift,
        method,
        tolerance,
        grid_points,
        placement=None,
        thickness=0.0,
        pretension=0.0,
        level="auto",
    ):
        if not isinstance(finger, Profile):
            raise ParameterError(f"finger={finger!r} must be a strainmodel.Profile")
        if not isinstance(surface, Profile | Plate):
            raise ParameterError(f"surface={surface!r} must be a strainmodel.Profile or Plate")
        place_ = check_placement(placement, min_lift)
        t = _nonneg("thickness", thickness, "mm")
        eps0 = _nonneg("pretension", pretension, "(strain)")
        membrane = MembraneParameters(t, eps0)
        lvl = Level.parse(level)
        if lvl is Level.AUTO:
            model = max((m for m in LEVELS.values() if m.usable(membrane)), key=lambda m: m.rank)
        else:
            model = lvl.model
            if not model.usable(membrane):
                raise ParameterError(
                    f"level={lvl.value!r} needs {model.needs} "
                    f"(thickness={fmt(t)} mm, pretension={fmt(eps0)})"
                )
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
        g = gauge_of(gauge, xa, xb)
        m = Method.parse(method)
        scene = cls(
            finger=finger,
            surface=surface,
            xa=xa,
            xb=xb,
            gauge=g,
            placement=place_,
            tolerance=check_positive("tolerance", tolerance, "(strain)"),
            grid_points=_check_points(grid_points, m),
            method=m,
            model=model,
            thickness=t,
            pretension=eps0,
            membrane=membrane,
            original=(finger, surface),
            auto=lvl is Level.AUTO,
        )
        model.corridor(scene, clamps is None)
        px, pz = geo.shortest_path(*scene._rest_portals())
        scene.rest_length = geo.path_length(px, pz)
        scene.rest_x, scene.rest_z = px, pz
        scene.rest_cum = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(px), np.diff(pz)))])
        scene.pieces = scene._pin_pieces()
        scene.notch = scene._flat_notch()
        return scene

    def with_surface(self, surface) -> _Scene:
        """The scene over another surface (the finger's geometry, clamps and rest kept)."""
        if not isinstance(surface, Profile | Plate):
            raise ParameterError(f"surface={surface!r} must be a strainmodel.Profile or Plate")
        s = dataclasses.replace(
            self,
            surface=surface,
            original=(self.original[0], surface),
            profiles={},
            dilate_plate=False,
            _twin=(),
        )
        s.model.surface(s)
        return s

    @property
    def level(self) -> Level:
        """The level the methods' answers are of (the elastic level's: thick)."""
        return Level(self.model.answers_as or self.model.name)

    def _prepare(self, shifts: np.ndarray) -> None:
        """Ready the working surface for a sweep over ``shifts`` (the level's)."""
        self.model.prepare(self, shifts)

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
        # (CAD sections carry rounding: vertices within _PIN_TOL of the lowest count.)
        low = gl <= zmin + _PIN_TOL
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
        """The notch, if the finger is one and only the notch is the membrane's to move.

        The clamps on its flat bottom (the SI's scene), or beyond, where the membrane lies
        on the finger throughout (a built finger's rounded edges and sides, whatever the
        surface): then only the notch's part of the membrane changes its length. Vertices
        within :data:`_PIN_TOL` of the ideal notch count as on it (a CAD section's rounding).
        """
        n = as_notch(self.finger, _PIN_TOL)
        if n is None or not (self.xa <= n.left and n.right <= self.xb):
            return None
        if not (n.x0 <= self.xa and self.xb <= n.x1):  # the clamps beyond the flats
            outside = [p for p in self.pieces if p[1] <= n.left or p[0] >= n.right]
            inside = [p for p in self.pieces if p not in outside]
            held = all(flat or on for _, _, flat, on in outside)
            if not held or [(a, b) for a, b, *_ in inside] != [(n.left, n.right)]:
                return None
        return n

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
        far = np.abs(shifts) > MAX_LENGTH  # (where a float's step is no longer sub-micron)
        if far.any():
            check_coordinate("shift", float(shifts[far][0]))
        surface = self.original[1]
        if isinstance(surface, Profile):
            fx0, fx1 = self.original[0].span
            lo, hi = fx0 + shifts.min(), fx1 + shifts.max()
            sx0, sx1 = surface.span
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

    def placed(self, shifts: np.ndarray) -> Placed:
        """Lift and feature sinks at ``shifts`` by the scene's placement.

        Where the surface was grown into a profile (:meth:`_grown_profile`), each of the
        given surface's features is grown alone for its own lift.
        """
        if self._grown_profile():

            def grown_lift(finger, part, u):
                if isinstance(part, Plate):
                    left, right = part.extents if len(part) else (np.zeros(1), np.zeros(1))
                    pad = 2.0 * self.offset + 1.0
                    part = part.profile(
                        float(left.min()) - pad, float(right.max()) + pad, self.sampling()
                    )
                return geo.lift(finger, self._grown(part, -np.inf, np.inf), u)

            return place(self.placement, self.finger, self.original[1], shifts, grown_lift)
        twin = self.taut_twin()
        if twin is not None:
            # Each feature's lift from the twin's exact arcs, lifted its thickness more
            # (the finger eroded by t/2 over the features grown by t/2 touches where the
            # finger as given touches them grown by t): the finger's eroded corners are
            # sampled here, and a coarse tolerance sampled an arc's chords as its corners,
            # which rode 0.04 mm low on a dot at tolerance 0.1 (a strain 5.7e-3 off under a
            # bound of 1e-12: the twin's closed form is exact for the lift it is given).
            lifts = feature_lifts(twin.finger, twin.surface, shifts, geo.plate_lift)
            lifts = lifts + 2.0 * self.offset
            return place(self.placement, self.finger, self.surface, shifts, None, lifts)
        lift_fn = geo.plate_lift if isinstance(self.surface, Plate) else geo.lift
        return place(self.placement, self.finger, self.surface, shifts, lift_fn)

    def bound(self, turning, tol):
        """Strain error bound of the exact solver for the given membrane turning (rad)."""
        return turning * tol * (1.0 + 1e-3) / self.gauge + _FP_BOUND

    def feature_extents(self) -> tuple[np.ndarray, np.ndarray]:
        """(left, right) x of each of the surface's features, mm.

        A Plate's, or a Profile's runs above its lowest level.
        """

        def extents(s):
            if isinstance(s, Plate):
                return s.extents if len(s) else (np.zeros(0), np.zeros(0))
            spans = profile_features(s)
            return np.array([s.x[a] for a, _ in spans]), np.array([s.x[b] for _, b in spans])

        if self._grown_profile():  # the given surface's features, grown
            left, right = extents(self.original[1])
            return left - self.offset, right + self.offset
        return extents(self.surface)

    def surface_profile(self, shifts: np.ndarray, lift=None) -> tuple[Profile, float]:
        """The surface under the finger at ``shifts`` as a Profile, and its tolerance.

        The chord tolerance, mm; 0 where it is exact.

        Curved features are sampled inside the curve. Given the (exact) ``lift``, the
        true surface points where a finger vertex rests on a curve are added, so the
        sampled surface meets the finger where it rides, as the real one does.
        """
        if isinstance(self.surface, Profile):
            return self.surface, (self.sampling() if self.offset > 0 else 0.0)
        fx0, fx1 = self.finger.span
        lo, hi = fx0 + float(shifts.min()), fx1 + float(shifts.max())
        tol = self.sampling()
        key = (lo, hi, tol)
        if key not in self.profiles:
            self.profiles = {key: self.surface.profile(lo, hi, tol)}
        sp = self.profiles[key]
        if not any(f.circle is not None for f in self.surface.features):
            return sp, 0.0
        if lift is None:
            return sp, tol
        f = self.finger
        # Only finger vertices over a feature can rest on one: per position the features
        # under the finger, per such pair the vertices over its base (sorted searches:
        # the work grows with the vertices in reach, not vertices times positions).
        left, right = self.surface.extents
        k0 = np.searchsorted(right, fx0 + shifts, side="right")
        k1 = np.searchsorted(left, fx1 + shifts, side="left")
        pi, pk = geo._ranges(k0, k1)
        j0 = np.searchsorted(f.x, left[pk] - shifts[pi], side="left")
        j1 = np.searchsorted(f.x, right[pk] - shifts[pi], side="right")
        ti, tj = geo._ranges(j0, j1)
        ti = pi[ti]
        xv = f.x[tj] + shifts[ti]
        zt = self.surface.height_at(xv)
        gap = zt - (f.lower(f.x)[tj] + lift[ti])
        riding = (zt > 0.0) & (np.abs(gap) <= 1e-9)
        xr = np.unique(xv[riding])
        xr = xr[(xr > sp.x[0]) & (xr < sp.x[-1]) & ~np.isin(xr, sp.x)]
        if xr.size == 0:
            return sp, tol
        x = np.concatenate([sp.x, xr])
        z = np.concatenate([sp.z, self.surface.height_at(xr)])
        order = np.argsort(x, kind="stable")
        return Profile(x[order], z[order], "surface"), tol

    def sunk_window(self, sinks: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
        """The surface over [lo, hi] (at least) with its features sunk by ``sinks``.

        As vertices (x, z), curves sampled inside at the scene's chord tolerance.
        """
        s = self.surface
        if self._grown_profile():  # sink what was given, then grow it: runs may merge
            p = self._grown(self._sunk_original(sinks, lo, hi), lo, hi)
            return p.x, p.z
        if isinstance(s, Plate):
            left, right = s.extents
            keep = (right > lo) & (left < hi)
            items = []
            for k in np.flatnonzero(keep):
                f = s.features[k].lowered(float(sinks[k]))
                if f is not None:
                    items.append((f, float(s.centres[k])))
            p = Plate(items).profile(lo, hi, self.sampling())
            return p.x, p.z

        i0 = max(int(np.searchsorted(s.x, lo, side="left")) - 1, 0)
        i1 = min(int(np.searchsorted(s.x, hi, side="right")) + 1, s.x.size)
        p = sunk_profile(s, sinks)
        j0 = max(int(np.searchsorted(p.x, s.x[i0], side="left")), 0)
        j1 = int(np.searchsorted(p.x, s.x[i1 - 1], side="right"))
        return p.x[j0:j1], p.z[j0:j1]

    def sunk_chains(self, sinks: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> geo.Chains:
        """:meth:`sunk_window` for many positions, as one Chains (a segment each).

        Position i's features sunk by ``sinks[:, i]`` over [lo[i], hi[i]]. A plate of
        spherical caps (braille) is sunk and sampled for all positions at once
        (:func:`_sunk_caps`); any other surface window by window.
        """
        s = self.surface
        if (
            isinstance(s, Plate)
            and not self._grown_profile()
            and len(s)
            and all(type(f) is SphericalCap for f in s.features)
        ):
            joined = _sunk_caps(s, sinks, lo, hi, self.sampling())
            if joined is not None:
                return geo.Chains.joined(*joined)
        parts = [self.sunk_window(sinks[:, i], lo[i], hi[i]) for i in range(lo.size)]
        return geo.Chains([p[0] for p in parts], [p[1] for p in parts])

    def taut_twin(self) -> _Scene | None:
        """The taut string's scene whose elongations are this thick scene's, if it has one.

        The thick level's corridor is the finger eroded by t/2 over the surface grown
        by t/2, each corner of the finger rounded to radius t/2. Any path in it, offset
        by t/2 to the finger's side, is a path of the same length in the corridor of
        the finger as given over the surface grown by the whole t, less the turning it
        makes times t/2 (the offset of a curve lengthens it by the offset times its
        turning, which the finger's rounded corners shrink to points and the grown
        surface's curves take up): the same length where it starts and ends in the same
        direction. Between two points where the membrane lies on the finger's lowest
        level (a flat or an arc's bottom, horizontal) it does, so the pieces' elongations
        are equal and so are the strains: the taut level over the surface grown by t
        (each cap a cap of radius r + t, exactly) gives them with the finger's own few
        vertices, lifted t less. Where that is so: the surface a Plate of curved features
        that stay apart grown by t, and every piece the surface can change, here and in
        the twin, between points on the finger's lowest level. Else None (the thick
        corridor is solved as it is); None too for a level that revisits the methods'
        answers by their turning (the elastic level's energy).
        """
        if self._twin:
            return self._twin[0]
        twin = None
        surface, finger = self.original[1], self.original[0]
        if (
            self.offset > 0
            and not self.model.refines  # (the elastic level revisits the turning found)
            and isinstance(self.surface, Plate)
            and isinstance(surface, Plate)
            and all(f.circle is not None for f in surface.features)
        ):
            t = 2.0 * self.offset
            fx0, fx1 = finger.span
            xa, xb = max(self.xa, fx0), min(self.xb, fx1)
            try:
                grown = Plate(
                    [
                        (f.dilated(t), xc)
                        for f, xc in zip(surface.features, surface.centres, strict=True)
                    ]
                )
            except ParameterError:
                grown = None
            if grown is not None and xa < xb:
                key = ("taut twin", xa, xb)  # the finger's part, kept across surfaces
                if key not in self.level_cache:
                    bare = _Scene.build(
                        finger, Plate([]), (xa, xb), self.gauge, None, self.method,
                        self.tolerance, self.grid_points, Riding(), 0.0, 0.0, "taut",
                    )  # fmt: skip
                    ok = bare._pins_level() and self._pins_level()
                    self.level_cache[key] = bare if ok else None
                bare = self.level_cache[key]
                twin = None if bare is None else bare.with_surface(grown)
        self._twin = (twin,)
        return twin

    def _pins_level(self) -> bool:
        """Whether every piece the surface can change starts and ends on the lowest level.

        (Of the finger; the other pieces, flat or lying on the finger, never change.)
        """
        f = self.finger
        zmin = float(f.lower(f.x).min())

        def low(x: float) -> bool:
            return float(f.lower(x)) <= zmin + 1e-9

        return all(flat or on or (low(ka) and low(kb)) for ka, kb, flat, on in self.pieces)

    def _twin_placed(self, placed: Placed) -> Placed:
        """A thick scene's placement as its taut twin sees it: lifted the thickness less."""
        t = 2.0 * self.offset
        return Placed(placed.lift - t, placed.sinks, placed.base - t, placed.given)

    def placed_surface(self, sinks: np.ndarray | None):
        """The surface with its features sunk (the surface itself if nothing sinks)."""
        if sinks is None or not (sinks > 0).any():
            return self.surface
        s = self.surface
        if self._grown_profile():
            lo, hi = s.span
            return self._grown(self._sunk_original(sinks, lo, hi), lo, hi)
        if isinstance(s, Plate):
            return _lowered(s, sinks)

        return sunk_profile(s, sinks)

    def _grown_profile(self) -> bool:
        """Whether the working surface is the given one grown into a profile (thick level).

        Its runs above the base are then not the given surface's features (grown ones
        merge, a profile's ends round off below the base), so features sink on the given
        surface, which is grown after.
        """
        return self.offset > 0 and isinstance(self.surface, Profile)

    def _sunk_original(self, sinks: np.ndarray, lo: float, hi: float) -> Profile:
        """The given surface over [lo, hi] and a membrane's reach beyond, features sunk."""
        s, pad = self.original[1], 2.0 * self.offset + 1.0
        if isinstance(s, Plate):
            return _lowered(s, sinks).profile(lo - pad, hi + pad, self.sampling())
        p = sunk_profile(s, sinks)
        i0 = max(int(np.searchsorted(p.x, lo - pad, side="left")) - 1, 0)
        i1 = min(int(np.searchsorted(p.x, hi + pad, side="right")) + 1, p.x.size)
        return Profile(p.x[i0:i1], p.z[i0:i1], "surface")

    def _grown(self, surface: Profile, lo: float, hi: float) -> Profile:
        """``surface`` grown by the membrane's half-thickness, its base kept, over [lo, hi]."""
        p = dilate_floor(surface, self.offset, self.sampling()).shifted(dz=-self.offset)
        lo, hi = max(lo, p.x[0]), min(hi, p.x[-1])
        inside = (p.x > lo) & (p.x < hi)
        # Cut at lo and hi: the window asked for, no more.
        x = np.concatenate([[lo], p.x[inside], [hi]])
        z = np.concatenate([p.upper([lo]), p.z[inside], p.upper([hi])])
        return Profile(x, z, "surface")

    def view(self, placed: Placed) -> _Scene:
        """The scene at one position's placement.

        The surface as placed (sunk features), the finger held at the placed lift (a
        floor riding on it cannot raise).
        """
        sinks = placed.sinks[:, 0] if placed.sinks is not None else None
        original = self.original
        if self._grown_profile() and sinks is not None and (sinks > 0).any():
            lo, hi = self.surface.span  # the given surface, sunk, is what the view grows
            original = (original[0], self._sunk_original(sinks, lo, hi))
        return dataclasses.replace(
            self,
            surface=self.placed_surface(sinks),
            original=original,
            placement=Riding(float(placed.lift[0])),
            profiles={},
            dilate_plate=False,
            _twin=(None,),  # (none: the twin grows the surface as given, a view's is sunk)
        )

    def in_reach(self, shifts: np.ndarray) -> np.ndarray:
        """Number of plate features under the finger at each shift (Plates only)."""
        left, right = self.surface.extents
        fx0, fx1 = self.finger.span
        n_left = np.searchsorted(left, fx1 + shifts, side="left")
        n_gone = np.searchsorted(right, fx0 + shifts, side="right")
        return n_left - n_gone

    def _single_feature(self, u: float) -> tuple[int, Feature, float] | None:
        if not isinstance(self.surface, Plate):
            return None
        k = self.in_reach(np.array([u]))[0]
        if k != 1:
            return None
        fx0, _ = self.finger.span
        j = int(np.searchsorted(self.surface.extents[1], fx0 + u, side="right"))
        return j, self.surface.features[j], float(self.surface.centres[j])

    # -- one position ---------------------------------------------------------------
    def solve_one(
        self, u: float, method: Method, placed: Placed | None = None, own: bool = False
    ) -> Solution:
        if placed is None:
            placed = self.placed(np.array([u]))
        sink = float(placed.sinks.max(initial=0.0)) if placed.sinks is not None else 0.0
        v = self.view(placed)
        if method is Method.AUTO:
            method = v._auto_one(u)
        sol = v.model.solve_one(v, u) if own else METHODS.of(method.value).one(v, u)
        return dataclasses.replace(sol, sink=sink)

    def _auto_one(self, u: float) -> Method:
        if isinstance(self.surface, Plate):
            k = self.in_reach(np.array([u]))[0]
            if k == 0:
                return Method.NONE
            if k == 1 and self.notch is not None:
                return Method.CLOSED_FORM
        return Method.EXACT

    def lift_at(self, u: float) -> float:
        return float(self.placed(np.array([u])).lift[0])

    def _exact_one(self, u: float) -> Solution:
        H = np.array([self.lift_at(u)])
        sp, tol = self.surface_profile(np.array([u]), H)
        H = float(H[0])
        px, pz, xs, floor, ceil = self.exact_path(sp, u, H)
        L = geo.path_length(px, pz)
        bound = self.bound(geo.turning_angle(px, pz), tol)
        return self.make_solution(u, H, L, px, pz, xs, floor, ceil, Method.EXACT, bound)

    def exact_path(self, sp: Profile, u: float, H: float):
        """The membrane between the clamps by the funnel (one position, drawn whole)."""
        f = self.finger
        a = (self.xa + u, float(f.lower(self.xa)) + H)
        b = (self.xb + u, float(f.lower(self.xb)) + H)
        xs, floor, ceil = self.portals(sp, u, H)
        px, pz = geo.shortest_path(xs, floor, ceil, a, b)
        return px, pz, xs, floor, ceil

    def portals(self, sp: Profile, u: float, H: float):
        """The corridor at the surface's and the finger's vertices between the clamps.

        (xs, floor, ceil), mm, one position.
        """
        f = self.finger
        ax, bx = self.xa + u, self.xb + u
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
        return xs, floor, ceil

    def make_solution(
        self, u, H, L, px, pz, xs, floor, ceil, method, bound, rest=None, level=None
    ) -> Solution:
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
        rest = self.rest_length if rest is None else rest
        dl = max(L - rest, 0.0)
        return Solution(
            shift=u,
            strain=dl / self.gauge,
            elongation=dl,
            lift=H,
            length=L,
            rest_length=rest,
            gauge=self.gauge,
            clamps=(self.xa + u, self.xb + u),
            membrane=Profile(px, pz + self.offset, "membrane"),
            contacts=contacts,
            supports=supports,
            free_spans=free,
            method=method,
            error_bound=bound,
            level=self.level if level is None else Level(level),
        )

    def _surface_at(self, x):
        if isinstance(self.surface, Plate):
            return self.surface.height_at(x)
        return self.surface.upper(x)

    def _none_solution(self, u: float) -> Solution:
        """Nothing under the finger: the membrane keeps its rest shape, lifted by H."""
        H = self.lift_at(u)
        xs, floor, ceil, a, b = self._rest_portals()
        px, pz = geo.shortest_path(xs, floor, ceil, a, b)
        return self.make_solution(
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
        _, feat, xc = one
        n = self.notch
        H = self.lift_at(u)
        Ln, _ = closed_form_lengths(n, feat, xc, np.array([u]), np.array([H]))
        # The membrane for display: the exact path over the feature sampled very finely.
        sp = Plate([(feat, xc)]).profile(self.xa + u, self.xb + u, 1e-7 * max(feat.height, 1e-3))
        px, pz, xs, floor, ceil = self.exact_path(sp, u, H)
        L = self.rest_length + float(Ln[0]) - n.width
        return self.make_solution(
            u, H, L, px, pz, xs, floor, ceil, Method.CLOSED_FORM, self._notch_bound()
        )

    def _si_length(self, u: float, H: float) -> tuple[float, float] | None:
        """(length, strain bound) by the SI's model; None with nothing in reach."""
        if self.notch is None:
            raise MethodNotApplicable(
                "si_model", "the finger is not one rectangular notch with clamps on its flat bottom"
            )
        if not isinstance(self.surface, Plate):
            raise MethodNotApplicable("si_model", "the model needs a Plate of analytic features")
        n = self.notch
        left, right = self.feature_extents()
        near = np.flatnonzero((right > n.x0 + u) & (left < n.x1 + u))
        if near.size == 0:
            return None
        if near.size > 1:
            raise MethodNotApplicable(
                "si_model", f"{near.size} features are under the finger; the model has one apex"
            )
        k = int(near[0])
        feat, xc = self.surface.features[k], float(self.surface.centres[k])
        Ln, _, err = si_model_length(n, feat, xc, u, H, self.grid_points, max_error=1e-3)
        return self.rest_length + Ln - n.width, err / self.gauge

    def _si_one(self, u: float) -> Solution:
        H = self.lift_at(u)
        r = self._si_length(u, H)
        if r is None:
            return self._none_solution(u)
        L, bound = r
        sp, _ = self.surface_profile(np.array([u]))  # the membrane drawn by the exact solver
        px, pz, xs, floor, ceil = self.exact_path(sp, u, H)
        return self.make_solution(u, H, L, px, pz, xs, floor, ceil, Method.SI_MODEL, bound)

    def _grid_length(self, u: float, H: float) -> tuple[float, float, Profile]:
        """(length, strain bound, surface profile) by the grid baseline."""
        sp, _ = self.surface_profile(np.array([u]))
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
        tol = self.sampling() if (isinstance(self.surface, Plate) or self.offset > 0) else 0.0
        probe = np.union1d(sp.x[(sp.x > gx[0]) & (sp.x < gx[-1])], gx)
        cut = np.maximum(self._surface_at(probe) - np.interp(probe, gx, gz), 0.0).max()
        fin = f.x + u
        inside = (fin > gx[0]) & (fin < gx[-1])
        over = np.maximum(np.interp(fin[inside], gx, gz) - ceil(fin[inside]), 0.0)
        err = 2.0 * (cut + tol + over.max(initial=0.0)) + 1e-10 * L
        return L, err / self.gauge, sp

    def _grid_one(self, u: float) -> Solution:
        H = self.lift_at(u)
        L, bound, sp = self._grid_length(u, H)
        px, pz, xs, floor, cl = self.exact_path(sp, u, H)
        return self.make_solution(u, H, L, px, pz, xs, floor, cl, Method.GRID, bound)

    # -- many positions ---------------------------------------------------------------
    def sweep(self, shifts: np.ndarray, placed: Placed | None = None) -> Sweep:
        self._prepare(shifts)
        if placed is None:
            placed = self.placed(shifts)
        else:  # the caller's (an image's, from the whole footprint): the levels keep it
            placed = dataclasses.replace(placed, given=True)
        n = shifts.size
        lift = placed.lift.astype(float).copy()
        # The methods answer on the taut twin where there is one (:meth:`taut_twin`):
        # the same elongations, the corridor's arcs exact instead of sampled.
        twin = self.taut_twin()
        solver, at = (self, placed) if twin is None else (twin, self._twin_placed(placed))
        length = np.full(n, solver.rest_length)
        bound = np.zeros(n)
        turning = np.zeros(n)
        methods = np.empty(n, dtype="<U11")
        todo = np.ones(n, dtype=bool)
        out = {"length": length, "bound": bound, "methods": methods, "turning": turning}
        # each step answers what it can of what is left
        for step in METHODS.of(solver.method.value).sweep:
            if not todo.any():
                break
            step(solver, shifts, todo, at, out)
        if solver is not self:  # the twin's elongations on this scene's rest (exact at rest)
            length[:] = self.rest_length + (length - solver.rest_length)
        levels = np.full(n, self.level.value, dtype=f"<U{max(map(len, LEVELS))}")
        rest = np.full(n, self.rest_length)
        estimates = np.full(n, np.nan)
        args = (self, shifts, placed, length, bound, methods, levels, turning, rest)
        if self.model.takes_estimates:
            self.model.refine(*args, estimates=estimates)
        else:
            self.model.refine(*args)
        elong = np.maximum(length - rest, 0.0)
        sink = placed.sinks.max(axis=0, initial=0.0) if placed.sinks is not None else np.zeros(n)
        return Sweep(
            shifts=shifts,
            strain=elong / self.gauge,
            elongation=elong,
            lift=lift,
            length=length,
            rest_length=self.rest_length,
            gauge=self.gauge,
            methods=methods,
            error_bound=bound,
            levels=levels,
            sink=sink,
            _scene=self,
            _placed=placed,
            level_estimates=estimates,
        )

    # -- the sweep's steps (the methods' table :data:`METHODS`): each answers some of ``todo``
    def _nothing_in_reach(self, shifts, todo, placed, out) -> None:
        """Plates: positions with no feature in reach are at rest, with no work."""
        if isinstance(self.surface, Plate):
            out["reach"] = self.in_reach(shifts)  # features in reach, per position
            none = todo & (out["reach"] == 0)
            out["methods"][none] = Method.NONE.value
            todo &= ~none

    def _one_feature(self, shifts, todo, placed, out) -> None:
        """A flat notch with one feature in reach: the closed forms."""
        if isinstance(self.surface, Plate) and self.notch is not None:
            reach = out["reach"] if "reach" in out else self.in_reach(shifts)
            one = todo & (reach == 1)
            self._closed_batch(shifts, one, placed, out["length"], out["bound"], out["methods"])
            todo &= ~one

    def _refuse_closed(self, shifts, todo, placed, out) -> None:
        """What is left has no closed form: raise with the reason."""
        i = int(np.flatnonzero(todo)[0])
        self.view(placed.at(i))._closed_one(float(shifts[i]))

    def _exact_rest(self, shifts, todo, placed, out) -> None:
        """The exact polyline solver, batched, for all that is left."""
        o = out
        self._exact_batch(shifts, todo, placed, o["length"], o["bound"], o["methods"], o["turning"])
        todo[:] = False

    def _per_position(self, shifts, todo, placed, out) -> None:
        """The SI's model or the grid baseline, one position at a time (lengths only)."""
        length, bound, methods = out["length"], out["bound"], out["methods"]
        m = self.method
        for i in np.flatnonzero(todo):
            u, v, h = float(shifts[i]), self.view(placed.at(i)), float(placed.lift[i])
            if m is Method.SI_MODEL:
                r = v._si_length(u, h)
                if r is None:
                    methods[i] = Method.NONE.value
                    continue
                length[i], bound[i] = r
            else:
                length[i], bound[i], _ = v._grid_length(u, h)
            methods[i] = m.value
        todo[:] = False

    def _closed_batch(self, shifts, sel, placed, length, bound, methods) -> None:
        if not sel.any():
            return
        idx = np.flatnonzero(sel)
        u = shifts[idx]
        fx0, _ = self.finger.span
        j = np.searchsorted(self.surface.extents[1], fx0 + u, side="right")
        n = self.notch
        for k in np.unique(j):
            rows = j == k
            pick = idx[rows]
            feat = self.surface.features[k]
            xc = float(self.surface.centres[k])
            # One feature in reach: its sinking moves it as lifting the finger would.
            H = placed.lift[pick]
            if placed.sinks is not None:
                H = H + placed.sinks[k, pick]
            Ln, _ = closed_form_lengths(n, feat, xc, shifts[pick], H)
            length[pick] = self.rest_length + Ln - n.width
        bound[idx] = self._notch_bound()
        methods[idx] = Method.CLOSED_FORM.value

    def _notch_bound(self) -> float:
        """The closed form's strain bound: rounding, and how far the finger is off its notch.

        A vertex off by d moves the path's end at a corner by at most sqrt(2) d and the
        straight rest across the notch by at most d: the length by less than 5 d in all.
        A finger the level eroded is its offset curve sampled (:meth:`sampling`): the
        membrane turns round its two corners by at most pi, so the sampling's chords
        shorten it by at most pi times their depth. (A coarse tolerance samples the
        corners' arcs as corners, which made a notch the closed form answered with a
        bound of 1e-12, off by 4.8e-3.)
        """
        bound = self.bound(np.pi, self.sampling()) if self.offset > 0 else _FP_BOUND
        return bound + 5.0 * self.notch.deviation / self.gauge

    def _piece_sinks(self, placed, idx, xa, xb):
        """Per position of a piece: the sinking of the features in its window.

        If they all sink alike (then the piece sees them as lifting the finger would),
        and which positions have features sinking unalike (they need surfaces of their
        own).
        """
        if placed.sinks is None or not placed.any_sink:
            return np.zeros(idx.size), np.zeros(idx.size, dtype=bool)
        left, right = self.feature_extents()
        s = placed.sinks[:, idx]
        ov = (right[:, None] > xa[None, :]) & (left[:, None] < xb[None, :])
        hi = np.where(ov, s, -np.inf).max(axis=0, initial=-np.inf)
        lo = np.where(ov, s, np.inf).min(axis=0, initial=np.inf)
        has = ov.any(axis=0)
        d = np.where(has, hi, 0.0)
        own = has & (hi - lo > 1e-15)
        return d, own

    def _exact_batch(self, shifts, sel, placed, length, bound, methods, turning_out) -> None:
        idx = np.flatnonzero(sel)
        u = shifts[idx]
        f = self.finger
        H = placed.lift[idx]
        sp, tol = self.surface_profile(u, H)
        total = np.zeros(u.size)
        turning = np.zeros(u.size)
        top = geo.RangeMax(sp.z)
        for ka, kb, flat, on_finger in self.pieces:
            if flat:
                total += kb - ka
                continue
            if on_finger:
                total += float(np.interp(kb, self.rest_x, self.rest_cum)) - float(
                    np.interp(ka, self.rest_x, self.rest_cum)
                )
                continue
            # Where the surface stays under the membrane's rest shape, the piece keeps it.
            inner = self.rest_x[(self.rest_x > ka) & (self.rest_x < kb)]
            rx = np.concatenate([[ka], inner, [kb]])
            rz = np.interp(rx, self.rest_x, self.rest_z)
            rest_len = geo.path_length(rx, rz)
            xa, xb = ka + u, kb + u
            d, own = self._piece_sinks(placed, idx, xa, xb)
            He = H + d  # features sinking alike: as lifting the finger by as much
            i0 = np.searchsorted(sp.x, xa, side="right")
            i1 = np.searchsorted(sp.x, xb, side="left")
            high = np.maximum(top.query(i0, i1), np.maximum(sp.upper(xa), sp.upper(xb)))
            touched = (high > rz.min() + He + _EPS) & ~own
            piece = np.full(u.size, rest_len)
            rows = np.flatnonzero(touched)
            if rows.size:
                za = float(f.lower(ka)) + He[rows]
                zb = float(f.lower(kb)) + He[rows]
                # The surface's upper hull, and where it crosses the finger, the finger's
                # lower hull, and so on (mostly the surface alone is in reach).
                piece[rows], turn = geo.two_sided_batch(
                    sp.x, sp.z, f.x, f.z, u[rows], He[rows], xa[rows], za, xb[rows], zb, _EPS
                )
                turning[rows] += turn
            rows = np.flatnonzero(own)
            if rows.size:
                # Features sinking unalike: each position its own surface, in one batch.
                pad = 1e-6 * (1.0 + np.abs(xa[rows]))
                lo_, hi_ = xa[rows] - pad, xb[rows] + pad
                chains = self.sunk_chains(placed.sinks[:, idx[rows]], lo_, hi_)
                za = float(f.lower(ka)) + H[rows]
                zb = float(f.lower(kb)) + H[rows]
                piece[rows], turn = geo.two_sided_batch(
                    chains,
                    None,
                    f.x,
                    f.z,
                    u[rows],
                    H[rows],
                    xa[rows],
                    za,
                    xb[rows],
                    zb,
                    _EPS,
                    seg=np.arange(rows.size),
                )
                turning[rows] += turn
            total += piece
        length[idx] = total
        bound[idx] = self.bound(turning, tol)
        turning_out[idx] = turning
        methods[idx] = Method.EXACT.value


@dataclass(frozen=True)
class MethodSteps:
    """How the solver answers by one :class:`~strainmodel.Method`.

    Parameters
    ----------
    name : str
        The method's value (``"exact"``).
    one : callable or None
        ``one(scene, u)``: the :class:`Solution` at one position (mm); None where the
        method answers sweeps only (``auto`` chooses per position).
    sweep : tuple of callables
        A sweep's steps in order, each ``step(scene, shifts, todo, placed, out)`` answering
        what it can of the positions ``todo`` still holds; empty where the method is never
        swept by itself (``none``: nothing in reach).

    Examples
    --------
    >>> import strainmodel as sm
    >>> [step.__name__ for step in sm.METHODS.of("exact").sweep]
    ['_exact_rest']
    >>> sm.METHODS.of("auto").one is None
    True
    """

    name: str
    one: object = None
    sweep: tuple = ()


#: how each method of :class:`~strainmodel.Method` is answered, by its value (a new method
#: is a member of that enum and an entry here)
METHODS = Registry("method", "method")
for _steps in (
    MethodSteps(
        Method.AUTO.value, sweep=(_Scene._nothing_in_reach, _Scene._one_feature, _Scene._exact_rest)
    ),
    MethodSteps(Method.NONE.value, one=_Scene._none_solution),
    MethodSteps(
        Method.CLOSED_FORM.value,
        one=_Scene._closed_one,
        sweep=(_Scene._nothing_in_reach, _Scene._one_feature, _Scene._refuse_closed),
    ),
    MethodSteps(Method.EXACT.value, one=_Scene._exact_one, sweep=(_Scene._exact_rest,)),
    MethodSteps(Method.SI_MODEL.value, one=_Scene._si_one, sweep=(_Scene._per_position,)),
    MethodSteps(Method.GRID.value, one=_Scene._grid_one, sweep=(_Scene._per_position,)),
):
    METHODS.register(_steps)


def _sunk_caps(plate: Plate, sinks: np.ndarray, lo: np.ndarray, hi: np.ndarray, tol: float):
    """Windows of a plate of spherical caps sunk by ``sinks[:, i]`` over [lo[i], hi[i]].

    Joined, as (x, z, starts): what ``Plate([(cap.lowered(d), x) ...]).profile(lo, hi,
    tol)`` gives for each window (caps lowered as :meth:`SphericalCap.lowered` lowers
    them, sampled as their ``profile`` samples them), for all windows by array
    operations. None where a cap would need more points than a profile may hold (the
    window-by-window path then says so).
    """
    feats = plate.features
    a0 = np.array([f.base_diameter for f in feats]) / 2.0
    h0 = np.array([f.height for f in feats])
    xc = plate.centres
    left, right = plate.extents
    # The caps each window meets as given, each position's in x order.
    near = (right[None, :] > lo[:, None]) & (left[None, :] < hi[:, None])
    pr, pk = np.nonzero(near)
    d = sinks[pk, pr]
    # Lowered as SphericalCap.lowered does: the circle moved down, the cap re-cut.
    r0 = (a0 * a0 + h0**2) / (2.0 * h0)
    zc0 = h0 - r0
    zc1 = zc0[pk] - d
    a1 = np.sqrt(np.maximum(r0[pk] ** 2 - zc1 * zc1, 0.0))
    h1 = h0[pk] - d
    sunk = d > 0.0
    gone = sunk & ((d >= h0[pk]) | (a1 <= 0.0) | (h1 <= 0.0))
    a = np.where(sunk, a1, a0[pk])
    h = np.where(sunk, np.minimum(h1, a1), h0[pk])
    # ... and then kept if the lowered cap still meets the window.
    x = xc[pk]
    ok = ~gone & (x + a > lo[pr]) & (x - a < hi[pr])
    pr, pk, a, h, x = pr[ok], pk[ok], a[ok], h[ok], x[ok]
    r = (a * a + h**2) / (2.0 * h)
    zc = h - r
    half = np.arctan2(a, -zc)  # sampled as _Arc.profile samples
    step = np.where(tol < 2.0 * r, 4.0 * np.arcsin(np.sqrt(np.minimum(tol / (2.0 * r), 1.0))), half)
    m = np.maximum(1, np.ceil(half / step)).astype(np.int64)
    if (2 * m + 1 > MAX_POINTS).any():
        return None
    pair, j = geo._ranges(np.zeros(m.size, dtype=np.int64), 2 * m + 1)
    mm = m[pair]
    t = np.where(j == 2 * mm, half[pair], j * ((half[pair] + half[pair]) / (2 * mm)) - half[pair])
    px = r[pair] * np.sin(t)
    pz = zc[pair] + r[pair] * np.cos(t)
    px = np.where(j == 0, -a[pair], np.where(j == 2 * mm, a[pair], np.where(j == mm, 0.0, px)))
    pz = np.where((j == 0) | (j == 2 * mm), 0.0, np.where(j == mm, h[pair], pz))
    px = px + x[pair]
    # Each window: its left end, its caps' points, its right end (at the base).
    nw = lo.size
    per = np.bincount(pr[pair], minlength=nw)  # cap points per window
    width = per + 2
    starts = np.r_[0, np.cumsum(width)[:-1]]
    X = np.empty(int(width.sum()))
    Z = np.zeros(X.size)
    lmin = np.full(nw, np.inf)
    np.minimum.at(lmin, pr, x - a)
    rmax = np.full(nw, -np.inf)
    np.maximum.at(rmax, pr, x + a)
    X[starts] = np.minimum(lo, lmin)
    X[starts + width - 1] = np.maximum(hi, rmax)
    slot = starts[pr[pair]] + 1 + (np.arange(pair.size) - np.r_[0, np.cumsum(per)[:-1]][pr[pair]])
    X[slot], Z[slot] = px, pz
    # x non-decreasing within each window (touching bases meet up to rounding), as
    # Plate.profile keeps it; caps have no walls, so no runs of one x to thin out.
    first = np.zeros(X.size, dtype=bool)
    first[starts] = True
    while True:
        back = np.flatnonzero(~first[1:] & (X[1:] < X[:-1])) + 1
        if back.size == 0:
            return X, Z, starts
        X[back] = X[back - 1]


def _lowered(plate: Plate, sinks) -> Plate:
    """``plate`` with each feature sunk by its ``sinks`` (those sunk whole are gone)."""
    items = []
    for f, xc, d in zip(plate.features, plate.centres, sinks, strict=True):
        g = f.lowered(float(d))
        if g is not None:
            items.append((g, float(xc)))
    return Plate(items)


def _check_points(n, method: Method) -> int:
    if n is None:
        return 4001 if method is Method.SI_MODEL else 801
    try:
        k = int(n)
    except (TypeError, ValueError) as err:
        raise ParameterError(f"grid_points={n!r} must be a whole number of points") from err
    if isinstance(n, bool) or k != n or k < 5:
        raise ParameterError(f"grid_points={n!r} must be a whole number >= 5")
    if k > MAX_GRID_POINTS:
        raise ParameterError(
            f"grid_points={k} is more than the limit of {MAX_GRID_POINTS} (the grid method's "
            "error falls as 1/n: the exact method answers to 1e-9 at a fraction of the cost)"
        )
    return k


MAX_GRID_POINTS = 1_000_000


def _shifts(shifts) -> np.ndarray:
    arr = np.asarray(shifts) if not isinstance(shifts, np.ndarray) else shifts
    if arr.dtype == object or arr.dtype.kind in "USbc" or arr.dtype == bool:
        raise ParameterError(f"shifts={shifts!r} must be numbers in mm")
    try:
        u = np.array(arr, dtype=float)
    except (TypeError, ValueError) as err:
        raise ParameterError(f"shifts={shifts!r} must be numbers in mm") from err
    if u.ndim > 1:
        raise ParameterError(f"shifts has shape {u.shape}; give a 1-D sequence of positions in mm")
    if u.size > MAX_SHIFTS:
        raise ParameterError(f"{u.size} shifts is more than the limit of {MAX_SHIFTS} per sweep")
    return u.reshape(-1)


MAX_SHIFTS = 10_000_000
