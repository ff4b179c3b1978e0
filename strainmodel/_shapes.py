"""Shapes standing on a plate, with exact sections: what else a finger scans.

Each shape is a solid on the plate z = 0 whose section by any plane y = const is a set
of 2-D features the solver knows exactly: a flat-topped prism (a hexagonal bolt head, a
block, a step, a ridge) cuts into :class:`Rectangle` pieces, a ring into one or two, a dot
into a :class:`SphericalCap`, a rod lying along y into a :class:`Tube` and one lying
along x into a Rectangle. A finger's band over a range of y meets the highest of those
sections, also exactly (:meth:`Shape.band`): the 3-D lift needs no sampling.

A :class:`ShapePlate` holds shapes (at most touching in plan view) and is a
:class:`~strainmodel.Surface`: predicted images take it as they take braille. A
groove pattern cut into a plate is its ridges standing on the grooves' floor: heights
are above the lowest level.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._errors import ParameterError, check_finite, check_positive, fmt
from ._features import Feature, Plate, Rectangle, SphericalCap, Tube
from ._geometry import lift, plate_lift
from ._offset import dilate_floor
from ._surfaces import Surface

__all__ = [
    "Cylinder",
    "Dot",
    "Prism",
    "Ring",
    "Shape",
    "ShapePlate",
    "block",
    "hex_head",
    "ridges",
    "step",
]

_EPS = 1e-12


class Shape:
    """A solid standing on the plate (plan-view mm, z up) with exact sections.

    Subclasses give ``bounds`` (x0, x1, y0, y1), :meth:`section` and :meth:`band`, and
    :meth:`outline` (its plan view as a shapely geometry, for overlap checks).

    Examples
    --------
    >>> import strainmodel as sm
    >>> head = sm.hex_head((0, 0), 4.0, 1.0)
    >>> isinstance(head, sm.Shape), [round(f.width, 3) for f, _ in head.band(-2.0, 0.5)]
    (True, [4.619])
    """

    height: float

    def section(self, y: float) -> list[tuple[Feature, float]]:
        """Its section at ``y``: (feature, x of its centre) pieces, left to right.

        Parameters
        ----------
        y : float, mm

        Returns
        -------
        list of (Feature, float)
            The pieces, x in mm; empty where ``y`` misses the shape.
        """
        raise NotImplementedError  # pragma: no cover - abstract

    def band(self, ya: float, yb: float) -> list[tuple[Feature, float]]:
        """The highest of its sections over y in [``ya``, ``yb``], as pieces.

        What a finger's band over that range of y rests on.

        Parameters
        ----------
        ya, yb : float, mm
            The range, ya <= yb.

        Returns
        -------
        list of (Feature, float)
            (feature, x of its centre) pieces, x in mm, left to right; empty where the
            range misses the shape.
        """
        raise NotImplementedError  # pragma: no cover - abstract

    def outline(self):  # pragma: no cover - abstract
        """Its plan view as a shapely geometry (for the overlap checks).

        Returns
        -------
        shapely geometry
            In plan-view mm.
        """
        raise NotImplementedError

    def moved(self, offset, rotation_deg: float = 0.0, about=(0.0, 0.0)) -> Shape:
        """The shape turned by ``rotation_deg`` about ``about``, then moved by ``offset``.

        Parameters
        ----------
        offset : (dx, dy), mm
        rotation_deg : float, deg
            Counter-clockwise.
        about : (x, y), mm

        Returns
        -------
        Shape
            A new shape of the same kind.
        """
        raise NotImplementedError  # pragma: no cover - abstract


def _place(point, offset, rotation_deg: float, about) -> tuple[float, float]:
    """``point`` turned about ``about`` by ``rotation_deg``, then moved by ``offset`` (mm)."""
    (x, y), (ax, ay), (ox, oy) = point, about, offset
    th = math.radians(rotation_deg)
    c, s_ = math.cos(th), math.sin(th)
    return ax + c * (x - ax) - s_ * (y - ay) + ox, ay + s_ * (x - ax) + c * (y - ay) + oy


def _interval_pieces(intervals, height: float) -> list[tuple[Feature, float]]:
    """Flat-topped pieces of ``height`` over x-intervals (merged where they meet)."""
    out, cur = [], None
    for a, b in sorted(intervals):
        if b - a <= _EPS:
            continue
        if cur is not None and a <= cur[1] + _EPS:
            cur[1] = max(cur[1], b)
            continue
        if cur is not None:
            out.append(tuple(cur))
        cur = [a, b]
    if cur is not None:
        out.append(tuple(cur))
    return [(Rectangle(b - a, height), (a + b) / 2.0) for a, b in out]


@dataclass(frozen=True)
class Prism(Shape):
    """A flat-topped prism on a convex plan-view polygon (a bolt head, a block, a step).

    Parameters
    ----------
    vertices : sequence of (x, y), mm
        The polygon's corners in order (either way round), convex.
    height : float, mm

    Examples
    --------
    >>> import strainmodel as sm
    >>> sq = sm.Prism(((0, 0), (2, 0), (2, 1), (0, 1)), 0.5)
    >>> [(f.width, x) for f, x in sq.section(0.5)], sq.section(1.5)
    ([(2.0, 1.0)], [])
    """

    vertices: tuple
    height: float

    def __post_init__(self) -> None:
        try:
            v = np.array(self.vertices, dtype=float).reshape(-1, 2)
        except (TypeError, ValueError) as err:
            raise ParameterError(
                f"Prism.vertices={self.vertices!r} must be (x, y) pairs, mm"
            ) from err
        if v.shape[0] < 3 or not np.isfinite(v).all():
            raise ParameterError("Prism.vertices must be at least 3 finite (x, y) corners, mm")
        e = np.roll(v, -1, axis=0) - v
        cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
        if not ((cross >= -1e-12).all() or (cross <= 1e-12).all()) or abs(cross.sum()) <= 1e-12:
            raise ParameterError("Prism.vertices must make a convex polygon of some area")
        object.__setattr__(self, "vertices", tuple(map(tuple, v.tolist())))
        object.__setattr__(self, "height", check_positive("Prism.height", self.height))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x0, x1, y0, y1): its polygon's extent, mm."""
        v = np.array(self.vertices)
        return (
            float(v[:, 0].min()),
            float(v[:, 0].max()),
            float(v[:, 1].min()),
            float(v[:, 1].max()),
        )

    def _x_range(self, ya: float, yb: float) -> tuple[float, float] | None:
        """The x extent of the polygon's part with ya <= y <= yb (None: it misses)."""
        v = np.array(self.vertices)
        w = np.roll(v, -1, axis=0)
        xs = list(v[(v[:, 1] >= ya) & (v[:, 1] <= yb), 0])
        for yc in (ya, yb):
            lo, hi = np.minimum(v[:, 1], w[:, 1]), np.maximum(v[:, 1], w[:, 1])
            k = (lo <= yc) & (hi >= yc) & (hi > lo)
            t = (yc - v[k, 1]) / (w[k, 1] - v[k, 1])
            xs += list(v[k, 0] + t * (w[k, 0] - v[k, 0]))
        if not xs:
            return None
        return float(min(xs)), float(max(xs))

    def section(self, y: float) -> list[tuple[Feature, float]]:
        """Its section at ``y``: one flat-topped piece across the polygon.

        Parameters
        ----------
        y : float, mm

        Returns
        -------
        list of (Feature, float)
            (Rectangle, x of its centre), x in mm; empty where ``y`` misses it.
        """
        r = self._x_range(float(y), float(y))
        return [] if r is None else _interval_pieces([r], self.height)

    def band(self, ya: float, yb: float) -> list[tuple[Feature, float]]:
        """One flat-topped piece across the polygon's part with y in [``ya``, ``yb``].

        Parameters
        ----------
        ya, yb : float, mm
            The range, ya <= yb.

        Returns
        -------
        list of (Feature, float)
            (Rectangle, x of its centre), x in mm; empty where the range misses it.
        """
        r = self._x_range(float(ya), float(yb))
        return [] if r is None else _interval_pieces([r], self.height)

    def outline(self):
        """Its polygon.

        Returns
        -------
        shapely.Polygon
        """
        import shapely

        return shapely.Polygon(self.vertices)

    def moved(self, offset, rotation_deg: float = 0.0, about=(0.0, 0.0)) -> Prism:
        """Its corners turned by ``rotation_deg`` about ``about``, then moved by ``offset``.

        Parameters
        ----------
        offset : (dx, dy), mm
        rotation_deg : float, deg
            Counter-clockwise.
        about : (x, y), mm

        Returns
        -------
        Prism
            Of the same height.
        """
        return Prism(
            tuple(_place(v, offset, rotation_deg, about) for v in self.vertices), self.height
        )


def _rotated(points, centre, rotation_deg: float) -> tuple:
    th = math.radians(check_finite("rotation_deg", rotation_deg, "deg"))
    c, s = math.cos(th), math.sin(th)
    cx, cy = centre
    return tuple((cx + c * x - s * y, cy + s * x + c * y) for x, y in points)


def _xy(name: str, value) -> tuple[float, float]:
    try:
        x, y = value
    except (TypeError, ValueError) as err:
        raise ParameterError(f"{name}={value!r} must be (x, y) in mm") from err
    return check_finite(f"{name} (x)", x), check_finite(f"{name} (y)", y)


def hex_head(centre, across_flats: float, height: float, rotation_deg: float = 0.0) -> Prism:
    """A hexagonal bolt head: a prism ``across_flats`` wide, two flats parallel to x at 0 deg.

    Parameters
    ----------
    centre : (x, y), mm
    across_flats : float, mm
    height : float, mm
    rotation_deg : float, deg
        Counter-clockwise about the centre.

    Returns
    -------
    Prism

    Examples
    --------
    >>> import strainmodel as sm
    >>> h = sm.hex_head((0, 0), 10.0, 4.0)
    >>> [round(f.width, 4) for f, _ in h.section(0.0)]  # across the corners
    [11.547]
    """
    s = check_positive("across_flats", across_flats) / math.sqrt(3.0)  # side = circumradius
    pts = [
        (s * math.cos(math.radians(a)), s * math.sin(math.radians(a))) for a in range(0, 360, 60)
    ]
    return Prism(_rotated(pts, _xy("centre", centre), rotation_deg), height)


def block(centre, width: float, length: float, height: float, rotation_deg: float = 0.0) -> Prism:
    """A rectangular block ``width`` (x) by ``length`` (y) before its rotation.

    Parameters
    ----------
    centre : (x, y), mm
    width, length : float, mm
    height : float, mm
    rotation_deg : float, deg
        Counter-clockwise about the centre.

    Returns
    -------
    Prism

    Examples
    --------
    >>> import strainmodel as sm
    >>> [f.width for f, _ in sm.block((0, 0), 2.0, 1.0, 0.3).section(0.2)]
    [2.0]
    """
    w = check_positive("width", width) / 2.0
    ln = check_positive("length", length) / 2.0
    pts = [(-w, -ln), (w, -ln), (w, ln), (-w, ln)]
    return Prism(_rotated(pts, _xy("centre", centre), rotation_deg), height)


def step(edge, height: float, direction_deg: float, reach: float, width: float) -> Prism:
    """A step up of ``height``: the plate rises past a straight ``edge`` through a point.

    A step is bounded like the plate it is on.

    Parameters
    ----------
    edge : (x, y), mm
        The point: the middle of the edge.
    height : float, mm
    direction_deg : float, deg
        Where the raised side lies, across the edge (0: +x).
    reach : float, mm
        How deep the raised side is from the edge.
    width : float, mm
        How long it is along the edge.

    Returns
    -------
    Prism

    Examples
    --------
    >>> import strainmodel as sm
    >>> s = sm.step((5.0, 0.0), 0.5, 0.0, reach=10.0, width=20.0)  # up at x = 5
    >>> [(f.width, x) for f, x in s.section(3.0)]
    [(10.0, 10.0)]
    """
    r = check_positive("reach", reach)
    w = check_positive("width", width) / 2.0
    ex, ey = _xy("edge", edge)
    pts = [(0.0, -w), (r, -w), (r, w), (0.0, w)]
    return Prism(_rotated(pts, (ex, ey), direction_deg), height)


def ridges(origin, count: int, pitch: float, width: float, length: float, height: float,
           rotation_deg: float = 0.0) -> list[Prism]:  # fmt: skip
    """Parallel ridges: ``count`` blocks ``width`` wide, ``pitch`` apart, ``length`` long.

    A groove pattern of grooves ``g`` wide is ridges ``pitch - g`` wide on the grooves'
    floor.

    Parameters
    ----------
    origin : (x, y), mm
        The first ridge's centre.
    count : int
        >= 1.
    pitch : float, mm
        Centre to centre.
    width : float, mm
        Each ridge's, <= ``pitch``.
    length : float, mm
    height : float, mm
    rotation_deg : float, deg
        Counter-clockwise about ``origin``. At 0 each ridge runs along y and they
        follow one another along +x.

    Returns
    -------
    list of Prism
        The ridges, from ``origin`` on.

    Examples
    --------
    >>> import strainmodel as sm
    >>> rs = sm.ridges((0, 0), 3, 1.0, 0.4, 5.0, 0.2)
    >>> [round(x, 6) for r in rs for _, x in r.section(0.0)]
    [0.0, 1.0, 2.0]
    """
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 1:
        raise ParameterError(f"count={count!r} must be a whole number of ridges >= 1")
    p = check_positive("pitch", pitch)
    w = check_positive("width", width)
    if w > p:
        raise ParameterError(f"width={fmt(w)} mm must be <= pitch={fmt(p)} mm (ridges overlap)")
    ox, oy = _xy("origin", origin)
    th = math.radians(check_finite("rotation_deg", rotation_deg, "deg"))
    return [
        block(
            (ox + k * p * math.cos(th), oy + k * p * math.sin(th)), w, length, height, rotation_deg
        )
        for k in range(int(count))
    ]


@dataclass(frozen=True)
class Ring(Shape):
    """A flat-topped ring (a washer): ``outer`` and ``inner`` diameters, ``height``, mm.

    Parameters
    ----------
    centre : (x, y), mm
    outer, inner : float, mm
        Diameters, inner < outer.
    height : float, mm

    Examples
    --------
    Cut through its hole, then past it:

    >>> import strainmodel as sm
    >>> ring = sm.Ring((0.0, 0.0), 6.0, 4.0, 0.5)
    >>> [(f.width, x) for f, x in ring.section(0.0)], [f.width for f, _ in ring.section(2.5)]
    ([(1.0, -2.5), (1.0, 2.5)], [3.3166247903554])
    """

    centre: tuple
    outer: float
    inner: float
    height: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _xy("Ring.centre", self.centre))
        do = check_positive("Ring.outer", self.outer)
        di = check_positive("Ring.inner", self.inner)
        if di >= do:
            raise ParameterError(f"Ring.inner={fmt(di)} mm must be < outer={fmt(do)} mm")
        object.__setattr__(self, "outer", do)
        object.__setattr__(self, "inner", di)
        object.__setattr__(self, "height", check_positive("Ring.height", self.height))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x0, x1, y0, y1): the square about its outer circle, mm."""
        (x, y), r = self.centre, self.outer / 2.0
        return x - r, x + r, y - r, y + r

    def _pieces(self, near: float, far: float) -> list[tuple[Feature, float]]:
        """Pieces over a y range whose distances from the centre are ``near``..``far``."""
        ro, ri = self.outer / 2.0, self.inner / 2.0
        if near >= ro:
            return []
        a = math.sqrt(ro * ro - near * near)
        g = math.sqrt(ri * ri - far * far) if far < ri else 0.0
        xc = self.centre[0]
        if g <= 0.0:
            return _interval_pieces([(xc - a, xc + a)], self.height)
        return _interval_pieces([(xc - a, xc - g), (xc + g, xc + a)], self.height)

    def section(self, y: float) -> list[tuple[Feature, float]]:
        """Its section at ``y``: one flat-topped piece across it, two where ``y`` cuts its hole.

        Parameters
        ----------
        y : float, mm

        Returns
        -------
        list of (Feature, float)
            (Rectangle, x of its centre) pieces, x in mm, left to right; empty where ``y``
            misses it.
        """
        d = abs(float(y) - self.centre[1])
        return self._pieces(d, d)

    def band(self, ya: float, yb: float) -> list[tuple[Feature, float]]:
        """Its pieces over y in [``ya``, ``yb``]: its widest chord there less its hole's narrowest.

        Parameters
        ----------
        ya, yb : float, mm
            The range, ya <= yb.

        Returns
        -------
        list of (Feature, float)
            (Rectangle, x of its centre) pieces, x in mm, left to right (two where the hole
            spans the whole range); empty where the range misses it.
        """
        yc = self.centre[1]
        near = 0.0 if ya <= yc <= yb else min(abs(ya - yc), abs(yb - yc))
        return self._pieces(near, max(abs(ya - yc), abs(yb - yc)))

    def outline(self):
        """Its outer disc less its hole.

        Returns
        -------
        shapely.Polygon
        """
        import shapely

        c = shapely.Point(self.centre)
        return c.buffer(self.outer / 2.0, 256).difference(c.buffer(self.inner / 2.0, 256))

    def moved(self, offset, rotation_deg: float = 0.0, about=(0.0, 0.0)) -> Ring:
        """Its centre turned by ``rotation_deg`` about ``about``, then moved by ``offset``.

        Parameters
        ----------
        offset : (dx, dy), mm
        rotation_deg : float, deg
            Counter-clockwise.
        about : (x, y), mm

        Returns
        -------
        Ring
            Of the same diameters and height.
        """
        c = _place(self.centre, offset, rotation_deg, about)
        return Ring(c, self.outer, self.inner, self.height)


@dataclass(frozen=True)
class Dot(Shape):
    """A spherical cap (a braille dot) centred at ``centre``.

    Parameters
    ----------
    centre : (x, y), mm
    cap : SphericalCap

    Examples
    --------
    >>> import strainmodel as sm
    >>> d = sm.Dot((1.0, 0.0), sm.SphericalCap(1.5, 0.7))
    >>> [(round(f.height, 3), x) for f, x in d.section(0.3)]
    [(0.638, 1.0)]
    """

    centre: tuple
    cap: SphericalCap

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _xy("Dot.centre", self.centre))
        if not isinstance(self.cap, SphericalCap):
            raise ParameterError(f"Dot.cap={self.cap!r} must be a SphericalCap")

    @property
    def height(self) -> float:  # type: ignore[override]
        """Its cap's height, mm."""
        return self.cap.height

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x0, x1, y0, y1): the square about its cap's base, mm."""
        (x, y), a = self.centre, self.cap.half_width
        return x - a, x + a, y - a, y + a

    def section(self, y: float) -> list[tuple[Feature, float]]:
        """Its cap's section at ``y`` (:meth:`SphericalCap.section`), at the dot's x.

        Parameters
        ----------
        y : float, mm

        Returns
        -------
        list of (Feature, float)
            One (SphericalCap, x of the dot's centre), x in mm; empty where ``y`` misses the
            cap.
        """
        c = self.cap.section(float(y) - self.centre[1])
        return [] if c is None else [(c, self.centre[0])]

    def band(self, ya: float, yb: float) -> list[tuple[Feature, float]]:
        """Its section at the y in [``ya``, ``yb``] nearest its centre: the highest there.

        A sphere's caps nest, so the nearest section holds every other.

        Parameters
        ----------
        ya, yb : float, mm
            The range, ya <= yb.

        Returns
        -------
        list of (Feature, float)
            As :meth:`section` gives it.
        """
        yc = self.centre[1]
        return self.section(min(max(yc, ya), yb))  # caps of one sphere nest: the nearest

    def outline(self):
        """Its cap's base circle.

        Returns
        -------
        shapely.Polygon
        """
        import shapely

        return shapely.Point(self.centre).buffer(self.cap.half_width, 256)

    def moved(self, offset, rotation_deg: float = 0.0, about=(0.0, 0.0)) -> Dot:
        """Its centre turned by ``rotation_deg`` about ``about``, then moved by ``offset``.

        Parameters
        ----------
        offset : (dx, dy), mm
        rotation_deg : float, deg
            Counter-clockwise.
        about : (x, y), mm

        Returns
        -------
        Dot
            With the same cap.
        """
        return Dot(_place(self.centre, offset, rotation_deg, about), self.cap)


@dataclass(frozen=True)
class Cylinder(Shape):
    """A rod of ``radius`` and ``length`` lying on the plate, its axis along x or y.

    Along y its sections are one circle (a :class:`Tube`) all its length; along x each
    is flat-topped at the rod's height at that y.

    Parameters
    ----------
    centre : (x, y), mm
        The middle of its axis, in plan view.
    radius : float, mm
    length : float, mm
    axis : {"x", "y"}
    sink : float, mm
        How far it is sunk into the plate, 0..radius (a printed rod needs a seam of
        some width to stand on; 0: resting on it along a line).

    Examples
    --------
    >>> import strainmodel as sm
    >>> rod = sm.Cylinder((0.0, 0.0), 0.5, 10.0, axis="y")
    >>> [(type(f).__name__, f.height) for f, _ in rod.section(4.0)], rod.section(6.0)
    ([('Tube', 1.0)], [])
    """

    centre: tuple
    radius: float
    length: float
    axis: str = "y"
    sink: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _xy("Cylinder.centre", self.centre))
        r = check_positive("Cylinder.radius", self.radius)
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "length", check_positive("Cylinder.length", self.length))
        if self.axis not in ("x", "y"):
            raise ParameterError(
                f"Cylinder.axis={self.axis!r} must be 'x' or 'y' (a rod at another angle has "
                "elliptic sections: give it as a mesh)"
            )
        d = check_finite("Cylinder.sink", self.sink)
        if not 0.0 <= d <= r:
            raise ParameterError(f"Cylinder.sink={fmt(d)} mm must be 0..radius={fmt(r)} mm")
        object.__setattr__(self, "sink", d)

    @property
    def height(self) -> float:  # type: ignore[override]
        """The rod's top above the plate: its diameter less ``sink``, mm."""
        return 2.0 * self.radius - self.sink

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x0, x1, y0, y1): its plan view, its length along its axis, its diameter across, mm."""
        (x, y), r, h = self.centre, self.radius, self.length / 2.0
        return (x - h, x + h, y - r, y + r) if self.axis == "x" else (x - r, x + r, y - h, y + h)

    def section(self, y: float) -> list[tuple[Feature, float]]:
        """Its section at ``y``: :meth:`band` over y = ``y`` alone.

        Parameters
        ----------
        y : float, mm

        Returns
        -------
        list of (Feature, float)
            One (feature, x of the centre), x in mm; empty where ``y`` misses the rod.
        """
        return self.band(float(y), float(y))

    def band(self, ya: float, yb: float) -> list[tuple[Feature, float]]:
        """Its highest section over y in [``ya``, ``yb``].

        Along y: one Tube (its circle's centre ``radius - sink`` above the plate) wherever
        the range meets the rod. Along x: one Rectangle as long as the rod and as tall as
        the rod is at the y of the range nearest its axis.

        Parameters
        ----------
        ya, yb : float, mm
            The range, ya <= yb.

        Returns
        -------
        list of (Feature, float)
            One (feature, x of the rod's centre), x in mm; empty where the range misses it.
        """
        _, _, y0, y1 = self.bounds
        if yb < y0 or ya > y1:
            return []
        r, rise = self.radius, self.radius - self.sink
        if self.axis == "y":
            return [(Tube(r, rise), self.centre[0])]
        yc = self.centre[1]
        d = 0.0 if ya <= yc <= yb else min(abs(ya - yc), abs(yb - yc))
        if d >= r:
            return []
        return [(Rectangle(self.length, rise + math.sqrt(r * r - d * d)), self.centre[0])]

    def outline(self):
        """Its plan-view rectangle (:attr:`bounds`).

        Returns
        -------
        shapely.Polygon
        """
        import shapely

        x0, x1, y0, y1 = self.bounds
        return shapely.box(x0, y0, x1, y1)

    def moved(self, offset, rotation_deg: float = 0.0, about=(0.0, 0.0)) -> Cylinder:
        """Its centre placed so; its axis stays along x or y.

        A turn of a few tenths of a degree moves a 10 mm rod's ends by hundredths of a
        mm: that is left out.

        Parameters
        ----------
        offset : (dx, dy), mm
        rotation_deg : float, deg
            Counter-clockwise; moves the centre only.
        about : (x, y), mm

        Returns
        -------
        Cylinder
            The centre turned about ``about``, then moved by ``offset``.
        """
        c = _place(self.centre, offset, rotation_deg, about)
        return Cylinder(c, self.radius, self.length, self.axis, self.sink)


def first_overlap(shapes) -> tuple[int, int] | None:
    """The first two of ``shapes`` whose plan views overlap (touching is not), or None."""
    import shapely

    outlines = [s.outline() for s in shapes]
    tree = shapely.STRtree(outlines)
    for i, j in sorted(zip(*tree.query(outlines, predicate="intersects"), strict=True)):
        if i < j and outlines[i].intersection(outlines[j]).area > 1e-9:
            return int(i), int(j)
    return None


class ShapePlate(Surface):
    """A flat plate carrying shapes (:class:`Shape`), a :class:`~strainmodel.Surface`.

    Parameters
    ----------
    shapes : sequence of Shape
        They may touch in plan view, not overlap (each stands on the plate).
    name : str
        What it is called in a report.
    check : bool
        Whether to check that no two overlap (shapely).

    Examples
    --------
    A bolt head and a ring:

    >>> import strainmodel as sm
    >>> plate = sm.ShapePlate([sm.hex_head((0, 0), 5.0, 2.0), sm.Ring((10, 0), 6.0, 3.0, 1.0)])
    >>> sec, ids = plate.section_features(0.0, -20, 20)
    >>> sec, ids  # the head across its corners, the ring either side of its hole
    (Plate(3 features), [0, 1, 1])
    """

    def __init__(self, shapes, name: str = "shapes", check: bool = True) -> None:
        shapes = list(shapes)
        for k, s in enumerate(shapes):
            if not isinstance(s, Shape):
                raise ParameterError(f"shape {k}: {s!r} is not a strainmodel Shape")
        self.shapes = shapes
        self.name = self.text = str(name)
        if check:
            self._check_overlaps()
        b = np.array([s.bounds for s in shapes]).reshape(-1, 4)
        self._y0, self._y1 = b[:, 2], b[:, 3]

    def __repr__(self) -> str:
        return f"ShapePlate({self.name!r}, {len(self.shapes)} shapes)"

    @property
    def dots(self) -> np.ndarray:
        """The centres of its :class:`Dot` shapes (as a braille plate's ``dots``), mm."""
        return np.array([s.centre for s in self.shapes if isinstance(s, Dot)]).reshape(-1, 2)

    @property
    def caps(self) -> list[SphericalCap]:
        """Each :class:`Dot`'s cap, in the order of :attr:`dots`."""
        return [s.cap for s in self.shapes if isinstance(s, Dot)]

    def varied(self, offset=(0.0, 0.0), rotation_deg: float = 0.0, heights=None) -> ShapePlate:
        """The plate as it might really lie (as :meth:`BraillePlate.varied`).

        Parameters
        ----------
        offset : (dx, dy), mm
            Every shape moved by it, after the turn.
        rotation_deg : float, deg
            Every shape turned counter-clockwise about the first dot's centre (else the
            first shape's first corner or centre).
        heights : array_like of shape (n_dots,), mm, optional
            The dots' own heights, one per :class:`Dot` (at most its base's radius).

        Returns
        -------
        ShapePlate
            A new plate, of the same name and text.
        """
        ox, oy = (check_finite("offset", v) for v in offset)
        rot = check_finite("rotation_deg", rotation_deg, "deg")
        dots = self.dots
        if len(dots):
            about = tuple(dots[0])
        elif self.shapes:
            first = self.shapes[0]
            about = first.vertices[0] if isinstance(first, Prism) else first.centre
        else:
            about = (0.0, 0.0)
        h = None
        if heights is not None:
            h = iter(np.asarray(heights, dtype=float).reshape(-1))
            if np.size(heights) != len(dots):
                raise ParameterError(f"heights has {np.size(heights)} values for {len(dots)} dots")
        out = []
        for shape in self.shapes:
            moved = shape.moved((ox, oy), rot, about)
            if h is not None and isinstance(moved, Dot):
                c = moved.cap
                moved = Dot(
                    moved.centre,
                    SphericalCap(c.base_diameter, min(float(next(h)), c.base_diameter / 2)),
                )
            out.append(moved)
        plate = ShapePlate(out, self.name, check=False)  # a rigid motion keeps them apart
        plate.text = self.text
        return plate

    @staticmethod
    def overlapping(shapes) -> tuple[int, int] | None:
        """The first two of ``shapes`` whose plan views overlap (touching is not), or None.

        Parameters
        ----------
        shapes : sequence of Shape

        Returns
        -------
        (int, int) or None
            Their indices, i < j.
        """
        return first_overlap(shapes)

    def _check_overlaps(self) -> None:
        pair = first_overlap(self.shapes)
        if pair is not None:
            i, j = pair
            raise ParameterError(
                f"shapes {i} and {j} overlap ({self.shapes[i]!r} and {self.shapes[j]!r}); "
                "shapes stand side by side on the plate"
            )

    def _near(self, ya: float, yb: float) -> np.ndarray:
        return np.flatnonzero((self._y1 >= ya) & (self._y0 <= yb))

    def section_features(self, y: float, lo: float = 0.0, hi: float = 0.0):
        """(section, shape indices): the Plate of its shapes' sections at ``y``, left to right.

        (:class:`~strainmodel.Surface`'s question.)

        Parameters
        ----------
        y : float, mm
        lo, hi : float, mm
            Not used: a Plate is unbounded in x.

        Returns
        -------
        section : Plate
            The shapes' pieces at ``y`` (:meth:`Shape.section`).
        ids : list of int
            The shape each of the section's features is a piece of, in the order of their
            centres.
        """
        items = [(f, x, int(k)) for k in self._near(y, y) for f, x in self.shapes[k].section(y)]
        items.sort(key=lambda t: t[1])
        return Plate([(f, x) for f, x, _ in items]), [k for _, _, k in items]

    def feature_lifts(self, footprint, y: float, xs, offset: float = 0.0, tolerance: float = 1e-4):
        """(shape indices, lifts): the riding lift each shape near the finger alone gives.

        Exact: each of the footprint's bands rests on the shape's :meth:`Shape.band` over
        the band's range of y.

        Parameters
        ----------
        footprint : Footprint
            The finger's bottom, centred at (``xs``, ``y``).
        y : float, mm
        xs : array_like of shape (n,), mm
            The finger's x positions.
        offset : float, mm
            A membrane's half thickness: the shapes' pieces are grown by it.
        tolerance : float, mm
            Grown curves sampled to it (where ``offset`` > 0).

        Returns
        -------
        ids : ndarray of int
            The shapes whose extent in y meets the footprint's.
        lifts : ndarray of shape (len(ids), n), mm
            -inf where the shape is out of reach.
        """
        xs = np.asarray(xs, dtype=float)
        lo = y + min(b[0] for b in footprint.bands)
        hi = y + max(b[1] for b in footprint.bands)
        near = self._near(lo, hi)
        lifts = np.full((near.size, xs.size), -np.inf)
        for j, k in enumerate(near):
            shape = self.shapes[k]
            for y0, y1, prof in footprint.bands:
                pieces = shape.band(y + y0, y + y1)
                if not pieces:
                    continue
                left = min(x - f.half_width for f, x in pieces)
                right = max(x + f.half_width for f, x in pieces)
                fx0, fx1 = prof.span
                # In reach: the feature as grown (by the membrane's offset) under the band.
                sel = np.flatnonzero((right + offset > fx0 + xs) & (left - offset < fx1 + xs))
                if not sel.size:
                    continue
                if offset > 0:
                    grown = Plate(pieces).profile(left - 1.0, right + 1.0, tolerance)
                    h = lift(
                        prof, dilate_floor(grown, offset, tolerance).shifted(dz=-offset), xs[sel]
                    )
                else:
                    h = plate_lift(prof, Plate(pieces), xs[sel])
                lifts[j, sel] = np.maximum(lifts[j, sel], h)
        return near, lifts
