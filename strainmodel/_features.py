"""Surface features (triangle, semicircle, spherical cap, rectangle), plates and notches."""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from ._errors import ParameterError, check_finite, check_positive, fmt
from ._profile import MAX_POINTS, Profile

__all__ = [
    "Feature",
    "Plate",
    "Rectangle",
    "Semicircle",
    "SphericalCap",
    "Triangle",
    "Tube",
    "notch_profile",
]


class Feature:
    """A feature on a plate, centred at x = 0 with its base on z = 0.

    Subclasses give ``height`` and ``half_width`` (mm), ``profile(tolerance)``
    and ``height_at(x)``; circular ones also ``circle`` = (z_centre, radius).

    Examples
    --------
    >>> import strainmodel as sm
    >>> [isinstance(f, sm.Feature) for f in (sm.Triangle(0.5, 1.0), sm.Semicircle(0.7))]
    [True, True]
    >>> round(float(sm.Semicircle(0.7).max_height(0.3, 2.0)), 4)  # the highest on [0.3, 2]
    0.6325
    """

    height: float
    half_width: float
    circle: tuple[float, float] | None = None

    def profile(self, tolerance: float = 1e-4) -> Profile:  # pragma: no cover - abstract
        """The feature's section as a Profile, its curves sampled to ``tolerance``.

        Parameters
        ----------
        tolerance : float, mm
            The largest chord error, > 0.

        Returns
        -------
        Profile
            From one base corner to the other, at z = 0 at both.
        """
        raise NotImplementedError

    def height_at(self, x) -> np.ndarray:  # pragma: no cover - abstract
        """The feature's height at ``x``, exact (vectorised).

        Parameters
        ----------
        x : float or array_like, mm
            In the feature's x (its centre at 0).

        Returns
        -------
        ndarray of x's shape, mm
            0 off the base.
        """
        raise NotImplementedError

    def max_height(self, lo, hi) -> np.ndarray:
        """Highest point of the feature over x in [lo, hi] (mm, vectorised; 0 off the base).

        Every primitive rises monotonically to its apex at x = 0 and falls after it.

        Parameters
        ----------
        lo, hi : float or array_like, mm
            The interval's ends in the feature's x, broadcast together.

        Returns
        -------
        ndarray, mm
            The highest z, of lo's and hi's broadcast shape.
        """
        lo = np.asarray(lo, dtype=float)
        hi = np.asarray(hi, dtype=float)
        inside = (lo <= 0.0) & (hi >= 0.0)
        near = np.where(hi < 0.0, hi, lo)
        return np.where(inside, self.height, self.height_at(near))

    def slope_at(self, x) -> np.ndarray:
        """dz/dx of the feature at x (the SI's df/dx); NaN where it has no slope.

        Parameters
        ----------
        x : float or array_like, mm
            In the feature's x (its centre at 0).

        Returns
        -------
        ndarray of x's shape
            The slope; 0 off the base, NaN at its corners.
        """
        raise NotImplementedError  # pragma: no cover - abstract

    def lowered(self, depth: float) -> Feature | None:
        """The feature sunk ``depth`` mm into the plate, its shape kept.

        A feature that yields as a whole (a hollow dome, a dot on a compliant support)
        does this under a finger.

        Parameters
        ----------
        depth : float, mm
            How far it sinks; <= 0 leaves it as it is.

        Returns
        -------
        Feature or None
            The part that stays above z = 0 (None once it is gone).
        """
        raise NotImplementedError  # pragma: no cover - abstract

    def key_points(self) -> tuple[np.ndarray, np.ndarray]:
        """Corners of the feature (x, z), mm.

        With arc tangents they hold every maximum of (feature - line).

        Returns
        -------
        x : ndarray of shape (n,), mm
            The corners' x, non-decreasing.
        z : ndarray of shape (n,), mm
            Their z.
        """
        p = self.profile(max(self.height, self.half_width))
        return p.x, p.z


def _tolerance(tolerance: float) -> float:
    return check_positive("tolerance", tolerance, "mm")


@dataclass(frozen=True)
class Triangle(Feature):
    """An isosceles triangle (a ridge's section).

    Parameters
    ----------
    height : float, mm
    half_width : float, mm
        Half its base.

    Examples
    --------
    >>> import strainmodel as sm
    >>> t = sm.Triangle(0.5, 1.0)
    >>> float(t.height_at(0.5)), t.profile().x.tolist()
    (0.25, [-1.0, 0.0, 1.0])
    """

    height: float
    half_width: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", check_positive("Triangle.height", self.height))
        object.__setattr__(
            self, "half_width", check_positive("Triangle.half_width", self.half_width)
        )

    def profile(self, tolerance: float = 1e-4) -> Profile:
        """Exact polyline (three points); ``tolerance`` is accepted for uniformity.

        Parameters
        ----------
        tolerance : float, mm
            Must be > 0; not used.

        Returns
        -------
        Profile
            Base corners and apex, named "triangle".
        """
        _tolerance(tolerance)
        w = self.half_width
        return Profile([-w, 0.0, w], [0.0, self.height, 0.0], "triangle")

    def height_at(self, x) -> np.ndarray:
        """The triangle's height at ``x``: linear from the apex down to the base corners.

        Parameters
        ----------
        x : float or array_like, mm
            In the feature's x (its centre at 0).

        Returns
        -------
        ndarray of x's shape, mm
            0 off the base.
        """
        x = np.asarray(x, dtype=float)
        return np.maximum(0.0, self.height * (1.0 - np.abs(x) / self.half_width))

    def lowered(self, depth: float) -> Triangle | None:
        """The triangle sunk ``depth`` mm: a similar triangle, ``depth`` less tall.

        Parameters
        ----------
        depth : float, mm
            How far it sinks; <= 0 leaves it as it is.

        Returns
        -------
        Triangle or None
            None once ``depth`` reaches its height.
        """
        d = float(depth)
        if d <= 0.0:
            return self
        if d >= self.height:
            return None
        return Triangle(self.height - d, self.half_width * (1.0 - d / self.height))

    def slope_at(self, x) -> np.ndarray:
        """The flanks' slopes, +/- height / half_width; NaN at the apex and the base corners.

        Parameters
        ----------
        x : float or array_like, mm
            In the feature's x (its centre at 0).

        Returns
        -------
        ndarray of x's shape
            The slope; 0 off the base.
        """
        x = np.asarray(x, dtype=float)
        k = self.height / self.half_width
        s = np.where(np.abs(x) < self.half_width, -np.sign(x) * k, 0.0)
        # No slope at the apex and the base corners.
        return np.where((x == 0) | (np.abs(x) == self.half_width), np.nan, s)


@dataclass(frozen=True)
class Rectangle(Feature):
    """A rectangle: vertical walls, a flat top (a step up and down).

    Parameters
    ----------
    width, height : float, mm

    Examples
    --------
    >>> import strainmodel as sm
    >>> r = sm.Rectangle(1.0, 0.3)
    >>> r.half_width, sm.Plate([(r, 2.0)]).height_at([2.4, 2.6]).tolist()
    (0.5, [0.3, 0.0])
    """

    width: float
    height: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", check_positive("Rectangle.width", self.width))
        object.__setattr__(self, "height", check_positive("Rectangle.height", self.height))

    @property
    def half_width(self) -> float:  # type: ignore[override]
        """Half its width, mm."""
        return self.width / 2.0

    def profile(self, tolerance: float = 1e-4) -> Profile:
        """Exact polyline with two vertical walls; ``tolerance`` is accepted for uniformity.

        Parameters
        ----------
        tolerance : float, mm
            Must be > 0; not used.

        Returns
        -------
        Profile
            Four points, named "rectangle".
        """
        _tolerance(tolerance)
        w = self.width / 2.0
        h = self.height
        return Profile([-w, -w, w, w], [0.0, h, h, 0.0], "rectangle")

    def height_at(self, x) -> np.ndarray:
        """The rectangle's height at ``x``: its height on the base, the walls included.

        Parameters
        ----------
        x : float or array_like, mm
            In the feature's x (its centre at 0).

        Returns
        -------
        ndarray of x's shape, mm
            0 off the base.
        """
        x = np.asarray(x, dtype=float)
        return np.where(np.abs(x) <= self.width / 2.0, self.height, 0.0)

    def slope_at(self, x) -> np.ndarray:
        """Its slope: 0 on the top and off it, NaN at the walls.

        Parameters
        ----------
        x : float or array_like, mm
            In the feature's x (its centre at 0).

        Returns
        -------
        ndarray of x's shape
        """
        x = np.asarray(x, dtype=float)
        return np.where(np.abs(x) == self.width / 2.0, np.nan, 0.0)

    def lowered(self, depth: float) -> Rectangle | None:
        """The rectangle sunk ``depth`` mm: as wide, ``depth`` less tall.

        Parameters
        ----------
        depth : float, mm
            How far it sinks; <= 0 leaves it as it is.

        Returns
        -------
        Rectangle or None
            None once ``depth`` reaches its height.
        """
        d = float(depth)
        if d <= 0.0:
            return self
        if d >= self.height:
            return None
        return Rectangle(self.width, self.height - d)


class _Arc(Feature):
    """A feature whose top is a circular arc: centre (0, zc), radius R, base |x| <= a."""

    @property
    def circle(self) -> tuple[float, float]:  # type: ignore[override]
        return self._zc, self._radius

    def profile(self, tolerance: float = 1e-4) -> Profile:
        """The arc sampled with chord error <= ``tolerance`` (mm); apex and base exact."""
        tol = _tolerance(tolerance)
        zc, r = self._zc, self._radius
        a = self.half_width
        # numpy's arctan2 and arcsin, not math's: a batch of caps is sampled by the same
        # ufuncs (strainmodel.solver._scene._sunk_caps), and where numpy's loops are its own
        # (SIMD ones, on AVX-512) they may differ from the C library's in the last bit
        half_angle = float(np.arctan2(a, -zc))  # from the top to a base corner
        # the chord of angle s errs by r (1 - cos s/2) = 2 r sin^2(s/4) <= tol
        step = float(4.0 * np.arcsin(np.sqrt(tol / (2.0 * r)))) if tol < 2.0 * r else half_angle
        m = max(1, math.ceil(half_angle / step))  # segments on each side of the apex
        if 2 * m + 1 > MAX_POINTS:
            raise ParameterError(
                f"tolerance={tol:.3g} mm on an arc of radius {fmt(r)} mm needs {2 * m + 1:.3g} "
                f"points, more than the limit of {MAX_POINTS} (a coarser tolerance)"
            )
        t = np.linspace(-half_angle, half_angle, 2 * m + 1)
        x = r * np.sin(t)
        z = zc + r * np.cos(t)
        x[0], x[-1], x[m] = -a, a, 0.0
        z[0], z[-1], z[m] = 0.0, 0.0, self.height
        return Profile(x, z, type(self).__name__.lower())

    def height_at(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        zc, r = self._zc, self._radius
        inside = np.abs(x) < self.half_width
        return np.where(inside, zc + np.sqrt(np.maximum(r * r - x * x, 0.0)), 0.0)

    def lowered(self, depth: float) -> Feature | None:
        d = float(depth)
        if d <= 0.0:
            return self
        if d >= self.height:
            return None
        zc, r = self._zc - d, self._radius
        a = math.sqrt(max(r * r - zc * zc, 0.0))
        h = self.height - d
        if a <= 0.0 or h <= 0.0:  # sunk to within rounding of its top: nothing stands
            return None
        return SphericalCap(2.0 * a, min(h, a))

    def dilated(self, offset: float) -> SphericalCap:
        """The arc grown by ``offset`` mm (an offset curve: radius + offset, same centre).

        Standing on the plate raised by ``offset``: a cap of the same height on a
        sphere of radius + offset. A membrane of thickness 2 * offset sees its
        midline's floor so.
        """
        t = float(offset)
        zc, r = self._zc, self._radius + t
        a = math.sqrt(max(r * r - (zc - t) ** 2, 0.0))
        return SphericalCap(2.0 * a, self.height)

    def slope_at(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        r = self._radius
        inside = np.abs(x) < self.half_width
        root = np.sqrt(np.maximum(r * r - x * x, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            s = -x / root
        return np.where(inside, s, np.where(np.abs(x) == self.half_width, np.nan, 0.0))


@dataclass(frozen=True)
class Semicircle(_Arc):
    """Half of a circle standing on the plate (the SI's hemisphere's section).

    Parameters
    ----------
    radius : float, mm
        Also its height and half-width.

    Examples
    --------
    >>> import strainmodel as sm
    >>> c = sm.Semicircle(0.7)
    >>> c.height, c.half_width, c.circle  # (z of the centre, radius)
    (0.7, 0.7, (0.0, 0.7))
    """

    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", check_positive("Semicircle.radius", self.radius))

    @property
    def height(self) -> float:  # type: ignore[override]
        """Its radius, mm."""
        return self.radius

    @property
    def half_width(self) -> float:  # type: ignore[override]
        """Its radius, mm."""
        return self.radius

    @property
    def _zc(self) -> float:
        return 0.0

    @property
    def _radius(self) -> float:
        return self.radius


@dataclass(frozen=True)
class SphericalCap(_Arc):
    """A spherical cap (a braille dot), sectioned through its centre.

    Its section through the centre is a circular segment of radius
    R = (a^2 + h^2) / (2 h), a = base_diameter / 2.

    Parameters
    ----------
    base_diameter : float, mm
    height : float, mm
        At most a (a taller cap overhangs and is no function of x).

    Examples
    --------
    >>> import strainmodel as sm
    >>> dot = sm.SphericalCap(1.5, 0.7)
    >>> round(dot.circle[1], 4), float(dot.height_at(0.0))  # R, and the apex
    (0.7518, 0.7)
    """

    base_diameter: float
    height: float

    def __post_init__(self) -> None:
        d = check_positive("SphericalCap.base_diameter", self.base_diameter)
        h = check_positive("SphericalCap.height", self.height)
        if h > d / 2.0:
            raise ParameterError(
                f"SphericalCap.height={fmt(h)} mm must be <= base_diameter/2={fmt(d / 2)} mm "
                "(a taller cap overhangs)"
            )
        object.__setattr__(self, "base_diameter", d)
        object.__setattr__(self, "height", h)

    @property
    def half_width(self) -> float:  # type: ignore[override]
        """Half its base diameter, mm."""
        return self.base_diameter / 2.0

    @property
    def sphere_radius(self) -> float:
        """Radius of the sphere the cap is cut from, mm."""
        a = self.base_diameter / 2.0
        return (a * a + self.height**2) / (2.0 * self.height)

    @property
    def _radius(self) -> float:
        return self.sphere_radius

    @property
    def _zc(self) -> float:
        return self.height - self.sphere_radius

    def section(self, offset: float) -> SphericalCap | None:
        """The cap's section in a plane ``offset`` mm from its centre (None if it misses).

        Parameters
        ----------
        offset : float, mm
            The plane's distance from the cap's centre, either sign.

        Returns
        -------
        SphericalCap or None
            The smaller cap cut there, None where the plane misses the cap.
        """
        r2 = self.sphere_radius**2 - float(offset) ** 2
        if r2 <= 0.0:
            return None
        h = self._zc + math.sqrt(r2)
        if h <= 0.0:
            return None
        a = math.sqrt(max(r2 - self._zc**2, 0.0))
        return SphericalCap(2.0 * a, min(h, a))


@dataclass(frozen=True)
class Tube(_Arc):
    """A rod lying on the plate, cut across its axis: a circle with sheer sides below it.

    The circle of ``radius`` has its centre ``rise`` above the plate (default the radius:
    resting on it); from above, a membrane meets its upper half and, below the equator,
    sides that fall straight to the plate (what is under the rod is hidden).

    Parameters
    ----------
    radius : float, mm
    rise : float, mm
        0 <= rise <= radius; 0 is a :class:`Semicircle`.

    Examples
    --------
    >>> import strainmodel as sm
    >>> rod = sm.Tube(0.5)
    >>> rod.height, rod.half_width, rod.circle, round(float(rod.height_at(0.4)), 6)
    (1.0, 0.5, (0.5, 0.5), 0.8)
    """

    radius: float
    rise: float | None = None

    def __post_init__(self) -> None:
        r = check_positive("Tube.radius", self.radius)
        rise = r if self.rise is None else check_finite("Tube.rise", self.rise)
        if not 0.0 <= rise <= r:
            raise ParameterError(f"Tube.rise={fmt(rise)} mm must be 0..radius={fmt(r)} mm")
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "rise", rise)

    @property
    def height(self) -> float:  # type: ignore[override]
        """The top of its circle: ``rise`` plus the radius, mm."""
        return self.rise + self.radius

    @property
    def half_width(self) -> float:  # type: ignore[override]
        """Its radius, mm."""
        return self.radius

    @property
    def _zc(self) -> float:
        return self.rise

    @property
    def _radius(self) -> float:
        return self.radius

    def profile(self, tolerance: float = 1e-4) -> Profile:
        """Its sides and upper half-circle, the arc's chord error <= ``tolerance`` (mm).

        Parameters
        ----------
        tolerance : float, mm
            The largest chord error, > 0.

        Returns
        -------
        Profile
            Named "tube"; with ``rise`` > 0, the sides are vertical walls down to z = 0.
        """
        tol = _tolerance(tolerance)
        r, zc = self.radius, self.rise
        step = 4.0 * math.asin(math.sqrt(tol / (2.0 * r))) if tol < 2.0 * r else math.pi / 2
        m = max(1, math.ceil((math.pi / 2) / step))
        if 2 * m + 3 > MAX_POINTS:
            raise ParameterError(
                f"tolerance={tol:.3g} mm on an arc of radius {fmt(r)} mm needs {2 * m + 3:.3g} "
                f"points, more than the limit of {MAX_POINTS} (a coarser tolerance)"
            )
        t = np.linspace(-math.pi / 2, math.pi / 2, 2 * m + 1)
        x, z = r * np.sin(t), zc + r * np.cos(t)
        x[0], x[-1], x[m], z[0], z[-1], z[m] = -r, r, 0.0, zc, zc, self.height
        if zc > 0.0:
            x, z = np.r_[-r, x, r], np.r_[0.0, z, 0.0]
        return Profile(x, z, "tube")

    def key_points(self) -> tuple[np.ndarray, np.ndarray]:
        """Its corners: the feet and tops of its sides, and its apex.

        Returns
        -------
        x : ndarray of shape (5,), mm
            -radius, -radius, 0, radius, radius.
        z : ndarray of shape (5,), mm
            0, rise, rise + radius, rise, 0.
        """
        r, zc = self.radius, self.rise
        return np.array([-r, -r, 0.0, r, r]), np.array([0.0, zc, zc + r, zc, 0.0])

    def lowered(self, depth: float) -> Feature | None:
        """The tube sunk ``depth`` mm: less rise, then its semicircle sunk by the rest.

        Parameters
        ----------
        depth : float, mm
            How far it sinks; <= 0 leaves it as it is.

        Returns
        -------
        Feature or None
            A Tube while ``depth`` < ``rise``; beyond, what :meth:`Semicircle.lowered` leaves
            of a semicircle of its radius (None once it is gone).
        """
        d = float(depth)
        if d <= 0.0:
            return self
        if d < self.rise:
            return Tube(self.radius, self.rise - d)
        return Semicircle(self.radius).lowered(d - self.rise)

    def dilated(self, offset: float) -> Feature:
        """Grown by ``offset`` mm and moved down as much (the base kept).

        The circle's radius + offset about its centre, its sides moved out as far.

        Parameters
        ----------
        offset : float, mm
            How much it grows (half a membrane's thickness).

        Returns
        -------
        Tube or SphericalCap
            A tube while the centre stays on or above the plate, else the cap of the
            grown circle above it, of the same height.
        """
        t = float(offset)
        r, zc = self.radius + t, self.rise - t
        if zc >= 0.0:
            return Tube(r, zc)
        return SphericalCap(2.0 * math.sqrt(r * r - zc * zc), self.height)


class Plate:
    """A flat plate at z = 0 carrying features, unbounded in x.

    Parameters
    ----------
    features : sequence of (Feature, float)
        Each feature with the x of its centre (mm). Bases may touch, not overlap.

    Examples
    --------
    >>> import strainmodel as sm
    >>> plate = sm.Plate([(sm.Semicircle(0.7), 1.0), (sm.Rectangle(1.0, 0.3), 4.0)])
    >>> plate.height_at([1.0, 4.0, 6.0]).tolist()
    [0.7, 0.3, 0.0]
    """

    __slots__ = ("_centres", "_features")

    def __init__(self, features=()) -> None:
        items = []
        for k, item in enumerate(features):
            try:
                feature, xc = item
            except (TypeError, ValueError) as err:
                raise ParameterError(
                    f"Plate feature {k}: {item!r} must be a (feature, x_centre) pair"
                ) from err
            if not isinstance(feature, Feature):
                raise ParameterError(f"Plate feature {k}: {feature!r} is not a feature")
            items.append((feature, check_finite(f"Plate feature {k} x_centre", xc)))
        items.sort(key=lambda fx: fx[1])
        for (f0, x0), (f1, x1) in pairwise(items):
            if x0 + f0.half_width > x1 - f1.half_width + 1e-12:
                raise ParameterError(
                    f"Plate features at x={fmt(x0)} mm and x={fmt(x1)} mm overlap "
                    f"(bases {fmt(2 * f0.half_width)} mm and {fmt(2 * f1.half_width)} mm wide)"
                )
        self._features = tuple(f for f, _ in items)
        self._centres = np.array([x for _, x in items], dtype=float)

    @property
    def features(self) -> tuple[Feature, ...]:
        """Its features, in the order of their centres (:attr:`centres`)."""
        return self._features

    @property
    def centres(self) -> np.ndarray:
        """X of each feature's centre, mm, ascending."""
        return self._centres

    def __len__(self) -> int:
        return len(self._features)

    def __repr__(self) -> str:
        return f"Plate({len(self)} features)"

    @property
    def extents(self) -> tuple[np.ndarray, np.ndarray]:
        """(left, right) x of each feature's base, mm."""
        hw = np.array([f.half_width for f in self._features], dtype=float)
        return self._centres - hw, self._centres + hw

    def height_at(self, x) -> np.ndarray:
        """Surface height at x (mm), exact.

        Parameters
        ----------
        x : float or array_like, mm

        Returns
        -------
        ndarray of x's shape, mm
            The highest feature's z there, 0 on the bare plate.
        """
        x = np.asarray(x, dtype=float)
        out = np.zeros(x.size)
        if not self._features:
            return out.reshape(x.shape)
        # Each point against the features whose bases hold it (the last starting at or
        # before it, and where two bases touch, the one before): sorted searches, so the
        # work grows with the points plus the features, not with their product.
        flat = x.reshape(-1)
        left, right = self.extents
        k = np.searchsorted(left, flat, side="right") - 1
        for back in (0, 1):
            j = k - back
            hit = np.flatnonzero((j >= 0) & (flat <= right[np.maximum(j, 0)]))
            if hit.size == 0:
                continue
            order = np.argsort(j[hit], kind="stable")
            hit = hit[order]
            jj = j[hit]
            cuts = np.flatnonzero(np.diff(jj)) + 1
            for a, b in zip(np.r_[0, cuts], np.r_[cuts, hit.size], strict=True):
                f = int(jj[a])
                pts = hit[a:b]
                h = self._features[f].height_at(flat[pts] - self._centres[f])
                out[pts] = np.maximum(out[pts], h)
        return out.reshape(x.shape)

    def profile(self, lo: float, hi: float, tolerance: float = 1e-4) -> Profile:
        """The plate as a Profile covering at least [lo, hi] mm, curves to ``tolerance`` mm.

        Features that overlap the range are included whole, so the span may be wider.

        Parameters
        ----------
        lo, hi : float, mm
            The range, lo < hi.
        tolerance : float, mm
            The curves' largest chord error, > 0.

        Returns
        -------
        Profile
            Named "surface".
        """
        lo = check_finite("lo", lo)
        hi = check_finite("hi", hi)
        if hi <= lo:
            raise ParameterError(f"Plate.profile range {fmt(lo)}..{fmt(hi)} mm is empty")
        left, right = self.extents
        keep = (right > lo) & (left < hi)
        xs = [np.array([min(lo, left[keep].min(initial=lo))])]
        zs = [np.zeros(1)]
        for k in np.flatnonzero(keep):
            p = self._features[k].profile(tolerance)
            xs.append(p.x + self._centres[k])
            zs.append(p.z)
        xs.append(np.array([max(hi, right[keep].max(initial=hi))]))
        zs.append(np.zeros(1))
        # Touching bases meet at one x up to rounding: keep x non-decreasing, and where
        # two walls meet keep only the ends of the run (the floor between them is a
        # crack of no width).
        x = np.maximum.accumulate(np.concatenate(xs))
        z = np.concatenate(zs)
        same_prev = np.r_[False, x[1:] == x[:-1]]
        same_next = np.r_[x[1:] == x[:-1], False]
        keep = ~(same_prev & same_next)
        return Profile(x[keep], z[keep], "surface")


def notch_profile(width: float, depth: float = 10.0, margin: float = 3.0) -> Profile:
    """A finger bottom with a rectangular notch on [0, width] (the SI's scenes).

    Parameters
    ----------
    width : float, mm
        The notch's width b.
    depth : float, mm
        How deep it is (the SI's scenes: deep enough never to be reached).
    margin : float, mm
        The flat bottom (z = 0) on either side.

    Returns
    -------
    Profile
        The finger's section, named "finger".

    Examples
    --------
    >>> import strainmodel as sm
    >>> p = sm.notch_profile(5.0, depth=2.0)
    >>> p.x.tolist(), p.z.tolist()
    ([-3.0, 0.0, 0.0, 5.0, 5.0, 8.0], [0.0, 0.0, 2.0, 2.0, 0.0, 0.0])
    """
    b = check_positive("width", width)
    d = check_positive("depth", depth)
    m = float(margin)
    if not (m >= 0.0 and math.isfinite(m)):
        raise ParameterError(f"margin={fmt(m)} mm must be finite and >= 0")
    x = [0.0, 0.0, b, b]
    z = [0.0, d, d, 0.0]
    if m > 0.0:
        x = [-m, *x, b + m]
        z = [0.0, *z, 0.0]
    return Profile(x, z, "finger")
