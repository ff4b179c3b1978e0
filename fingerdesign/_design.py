"""Designs: frozen, validated parameters of a finger, and the TOML files that hold them.

All lengths are mm. x runs across the groove, y along it, z up; the finger's
bottom (membrane) face lies at z = 0 with the body above it, the groove centred on
x = 0 (docs/schema.md). Every check runs here, before any CAD.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import reprlib
from dataclasses import dataclass, field, fields, replace
from enum import StrEnum
from pathlib import Path

import numpy as np

import rig
import strainmodel as sm
from rig import SCAN_KINDS, ScanKind

from ._errors import DesignError
from ._platetable import printed_plate
from ._values import (
    MAX_SIZE,
    MAX_TEXT,
    MIN_SIZE,
    _g,
    _num,
    _pos,
    check_name,
    own_options,
    read_toml,
)
from .bumps import bump_shape_of
from .grooves import shape_of

__all__ = [
    "Body",
    "Bump",
    "BumpKind",
    "BumpShape",
    "Design",
    "FeatureKind",
    "Groove",
    "GrooveShape",
    "Insert",
    "Membrane",
    "Scan",
    "ScanKind",
    "SurfaceFeature",
    "Target",
    "Tolerance",
    "design_table",
    "design_to_toml",
    "load_design",
]


class GrooveShape(StrEnum):
    """The SI's groove shapes (a registered shape may be any other name).

    Examples
    --------
    >>> import fingerdesign as fd
    >>> [s.value for s in fd.GrooveShape], fd.Groove("v", 3.0, 1.5).shape
    (['rect', 'v', 'round'], <GrooveShape.V: 'v'>)
    """

    RECT = "rect"
    V = "v"
    ROUND = "round"


class BumpShape(StrEnum):
    """The SI's bump shapes (a registered shape may be any other name).

    Examples
    --------
    >>> import fingerdesign as fd
    >>> fd.Bump(shape="oval", diameter_x=2.0, diameter_y=3.0, height=0.6).shape
    <BumpShape.OVAL: 'oval'>
    """

    ROUND = "round"
    OVAL = "oval"


class BumpKind(StrEnum):
    """Whether a bump stands out of the bottom face or is cut into it.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> fd.Bump(kind="divot", diameter=2.0, height=0.5).kind
    <BumpKind.DIVOT: 'divot'>
    """

    BUMP = "bump"  #: protrudes below the bottom face
    DIVOT = "divot"  #: its negative, cut into the bottom face


class FeatureKind(StrEnum):
    """The surface features a target or distractor can be (strainmodel's primitives).

    Examples
    --------
    >>> import fingerdesign as fd
    >>> fd.SurfaceFeature("triangle", width=1.0, height=0.5).kind
    <FeatureKind.TRIANGLE: 'triangle'>
    """

    CAP = "cap"  #: a spherical cap: ``width`` its base diameter
    BRAILLE = "braille"  #: a braille dot (a cap); images are predicted over ``scan.text``
    TRIANGLE = "triangle"  #: a ridge of triangular section
    SEMICIRCLE = "semicircle"  #: a half cylinder: height = width / 2
    RECTANGLE = "rectangle"  #: a step up and down


MAX_DEPTH = 10.0  #: mm: the deepest touch a design or a depth study takes


def _wait(name: str, value) -> float:
    """A time to wait in a scan: 0..3600 s (the seed's dwell is 0.5 s, its period 14 s)."""
    v = _nonneg(name, value, "s")
    if v > rig.MAX_WAIT_S:
        raise DesignError(f"{name}={_g(v)} s must be at most {_g(rig.MAX_WAIT_S)} s")
    return v


def _pretension(value) -> float:
    """``membrane.pretension``: a strain from 0 to the model's largest, ``sm.MAX_PRETENSION``."""
    v = _nonneg("membrane.pretension", value, "(strain)")
    if v > sm.MAX_PRETENSION:
        raise DesignError(
            f"membrane.pretension={_g(v)} (strain) must be at most {_g(sm.MAX_PRETENSION)} "
            "(a latex sheet tears long before)"
        )
    return v


def _tension_ratio(value) -> float:
    """``membrane.tension_ratio``: 0 to the sheet's largest, ``sm.MAX_TENSION_RATIO``."""
    v = _nonneg("membrane.tension_ratio", value, "(T_y / T_x)")
    if v > sm.MAX_TENSION_RATIO:
        raise DesignError(
            f"membrane.tension_ratio={_g(v)} (T_y / T_x) must be at most "
            f"{_g(sm.MAX_TENSION_RATIO)} (pulled across a thousand times harder than "
            "along, every strip reads one strain already)"
        )
    return v


def _nonneg(name: str, value, unit: str = "mm", printed: bool = True) -> float:
    """A number >= 0: in mm at most MAX_SIZE, and 0 or at least MIN_SIZE if ``printed``.

    Offsets and tolerances (an insert's recess, a membrane's thickness) are not printed
    and may be as small as they come.
    """
    v = _num(name, value, unit)
    if v < 0.0:
        raise DesignError(f"{name}={_g(v)} {unit} must be >= 0")
    if unit == "mm" and (v > MAX_SIZE or (printed and 0.0 < v < MIN_SIZE)):
        low = f"0 or lie in {_g(MIN_SIZE)}.." if printed else "at most "
        raise DesignError(
            f"{name}={_g(v)} mm must be {low}{_g(MAX_SIZE)} mm (a fingertip's features print "
            "at tenths of a millimetre)"
        )
    return v


def _count(name: str, value, low: int = 1, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise DesignError(f"{name}={reprlib.repr(value)} must be a whole number >= {low}")
    if high is not None and value > high:
        raise DesignError(f"{name}={reprlib.repr(value)} is more than the limit of {high}")
    return value


#: the most sensing strips a membrane carries (a sensor board's analog inputs are fewer; a
#: strip count of 10**400 overflowed the membrane's span)
MAX_STRIPS = 64


def _enum(name: str, enum, value):
    try:
        return enum(value)
    except ValueError as err:
        names = " | ".join(m.value for m in enum)
        raise DesignError(f"{name}={value!r} must be one of {names}") from err


def _scan_kind(value) -> ScanKind:
    try:
        return ScanKind.parse(value, "scan.kind")
    except rig.PlanError as err:  # (in the design files' words; an unregistered kind too)
        known = " | ".join(SCAN_KINDS)
        raise DesignError(f"scan.kind={reprlib.repr(value)} must be one of {known}") from err


def _set(obj, **values) -> None:
    for k, v in values.items():
        object.__setattr__(obj, k, v)


@dataclass(frozen=True)
class Body:
    """The finger block: ``width`` (x) x ``length`` (y) x ``height`` (z), mm.

    Parameters
    ----------
    width : float, mm
        Across the groove (x).
    length : float, mm
        Along the groove (y).
    height : float, mm
        Up (z).
    edge_radius : float, mm
        Rounding of the two bottom edges along y.
    mount_hole_diameter : float, mm
        Of the two blind holes in the top face, for the z stage; 0: none.
    mount_hole_depth : float, mm
    mount_hole_spacing : float, mm
        Along y, centre to centre; 0: one hole.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> b = fd.Body(width=12.0)
    >>> b.width, b.length, b.height
    (12.0, 20.0, 10.0)
    >>> fd.Body(width=-1)
    Traceback (most recent call last):
    ...
    fingerdesign._errors.DesignError: finger.width=-1 mm must be > 0
    """

    width: float = 14.0
    length: float = 20.0
    height: float = 10.0
    edge_radius: float = 1.0  #: rounding of the two bottom edges along y (SI Figure S10)
    mount_hole_diameter: float = 3.0  #: two blind holes in the top face, for the z-stage
    mount_hole_depth: float = 4.0
    mount_hole_spacing: float = 10.0  #: along y, centre to centre

    def __post_init__(self) -> None:
        _set(
            self,
            width=_pos("finger.width", self.width),
            length=_pos("finger.length", self.length),
            height=_pos("finger.height", self.height),
            edge_radius=_nonneg("finger.edge_radius", self.edge_radius),
            mount_hole_diameter=_nonneg("finger.mount_hole_diameter", self.mount_hole_diameter),
            mount_hole_depth=_nonneg("finger.mount_hole_depth", self.mount_hole_depth),
            mount_hole_spacing=_nonneg("finger.mount_hole_spacing", self.mount_hole_spacing),
        )
        if self.edge_radius >= min(self.height, self.width / 2):
            raise DesignError(
                f"finger.edge_radius={_g(self.edge_radius)} mm is too large for its edge: it "
                f"must be < min(finger.height, finger.width/2)="
                f"{_g(min(self.height, self.width / 2))} mm"
            )
        if self.mount_hole_diameter > 0:
            if self.mount_hole_depth >= self.height:
                raise DesignError(
                    f"finger.mount_hole_depth={_g(self.mount_hole_depth)} mm must be < "
                    f"finger.height={_g(self.height)} mm"
                )
            half = self.mount_hole_spacing / 2 + self.mount_hole_diameter / 2
            if half >= self.length / 2:
                raise DesignError(
                    f"finger.mount_hole_spacing={_g(self.mount_hole_spacing)} mm puts the "
                    f"{_g(self.mount_hole_diameter)} mm holes off the "
                    f"{_g(self.length)} mm long finger"
                )
            if 0 < self.mount_hole_spacing < self.mount_hole_diameter:
                raise DesignError(
                    f"finger.mount_hole_spacing={_g(self.mount_hole_spacing)} mm must be 0 (one "
                    f"hole) or >= finger.mount_hole_diameter={_g(self.mount_hole_diameter)} mm: "
                    "the two holes would overlap"
                )
            if self.mount_hole_diameter >= self.width:
                raise DesignError(
                    f"finger.mount_hole_diameter={_g(self.mount_hole_diameter)} mm must be < "
                    f"finger.width={_g(self.width)} mm"
                )


@dataclass(frozen=True)
class Groove:
    """A groove through the whole finger along y, centred on x = 0.

    ``shape`` names a registered shape (:mod:`fingerdesign.grooves`: rect, v, round,
    dovetail, and any a module there adds); ``width`` is its mouth in the bottom face;
    ``options`` the shape's own parameters (a mapping; those left out take the
    shape's defaults), kept as sorted (key, value) pairs.

    Parameters
    ----------
    shape : str
        A registered shape's name.
    width : float, mm
        The mouth, in the bottom face.
    depth : float, mm
    options : mapping of str to float, or tuple of (str, float)
        The shape's own parameters; kept as sorted (key, value) pairs.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> g = fd.Groove("dovetail", 3.0, 2.0, {"angle": 45.0})
    >>> g.option("angle"), round(g.span, 3)  # the undercut widens it to 7 mm at the top
    (45.0, 7.0)
    >>> fd.Groove("star", 3.0, 2.0)
    Traceback (most recent call last):
    ...
    fingerdesign._errors.DesignError: groove.shape='star' must be one of rect | v | round | dovetail
    """

    shape: str = GrooveShape.RECT
    width: float = 5.0
    depth: float = 2.0
    options: tuple = ()

    def __post_init__(self) -> None:
        kind = shape_of(self.shape)
        opts = own_options("groove", kind, self.options)
        name = GrooveShape(kind.name) if kind.name in {m.value for m in GrooveShape} else kind.name
        _set(
            self,
            shape=name,
            width=_pos("groove.width", self.width),
            depth=_pos("groove.depth", self.depth),
            options=opts,
        )
        kind.check(self)

    @property
    def kind(self):
        """The shape's class instance (its CAD, area and membrane side)."""
        return shape_of(self.shape)

    @property
    def span(self) -> float:
        """The widest the groove gets at any height, mm (its mouth, or an undercut's)."""
        return self.kind.span(self)

    def option(self, key: str) -> float:
        """One of the shape's own parameters.

        Parameters
        ----------
        key : str
            The parameter's name (e.g. a dovetail's ``"angle"``).

        Returns
        -------
        float
        """
        return dict(self.options)[key]


@dataclass(frozen=True)
class Insert:
    """A separate part filling a (rectangular) groove, with its own narrower groove.

    Parameters
    ----------
    groove_width : float, mm
        The insert's own (narrower) groove.
    clearance : float, mm
        Per side, between insert and groove wall.
    recess : float, mm
        > 0: the insert's bottom sits this far above flush; < 0: it stands proud by as
        much.
    groove_depth : float or None, mm
        Its own groove's depth; None: the insert's height less a 0.5 mm bridge.
    tilt : float, deg
        The face turned about y (positive: its +x side higher).
    profile : sequence of (x, dz), mm, or path-like
        A measured face across the insert (x from its centre, dz above ``recess``), or a
        CSV file of such points (:func:`read_face`); empty: flat (or tilted).
    crown_radius : float, mm
        A face ground round, lowest at its centre (< 0: hollow, highest there); 0: none.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> d = fd.Design(groove=fd.Groove("rect", 5.0, 2.0), insert=fd.Insert(groove_width=1.6))
    >>> d.insert.clearance, d.insert_groove_depth  # its own groove's depth, by default
    (0.1, 1.5)
    """

    groove_width: float = 1.6
    clearance: float = 0.1  #: per side, between insert and groove wall
    #: > 0: the insert's bottom sits this far above flush (the SI's ghost); < 0: it stands
    #: proud of the finger's bottom by as much (a hand-ground insert that does not fit flush)
    recess: float = 0.0
    groove_depth: float | None = None  #: default: the insert's height less a 0.5 mm bridge
    #: degrees: the insert's face turned about y (positive: its +x side higher), as one
    #: ground askew; its face then runs from recess - half * tan(tilt) to recess + ...
    tilt: float = 0.0
    #: a measured face: (x, dz) points across the insert (x from its centre, mm; dz its
    #: height above ``recess``, mm; between points a straight line), e.g. a profilometer's
    #: trace; it must cover the insert's width. Or the path of a CSV file of such points
    #: (read once, :func:`read_face`). Empty: the face is flat (or tilted)
    profile: tuple = ()
    #: mm; a face ground round: a circular arc of this radius across the insert, lowest
    #: (at ``recess``) at its centre and rising to its sides (> 0: crowned, proud in the
    #: middle); < 0: hollow (highest at its centre, falling to its sides). 0: none
    crown_radius: float = 0.0

    def __post_init__(self) -> None:
        _set(
            self,
            groove_width=_pos("insert.groove_width", self.groove_width),
            clearance=_pos("insert.clearance", self.clearance),
            recess=_num("insert.recess", self.recess),
            tilt=_num("insert.tilt", self.tilt, "deg"),
            profile=_face_points(self.profile),
            crown_radius=_num("insert.crown_radius", self.crown_radius),
        )
        if abs(self.crown_radius) > MAX_SIZE:
            raise DesignError(
                f"insert.crown_radius={_g(self.crown_radius)} mm must lie within "
                f"{_g(MAX_SIZE)} mm either way (a larger arc is flat to the print: give 0)"
            )
        if self.groove_depth is not None:
            _set(self, groove_depth=_pos("insert.groove_depth", self.groove_depth))
        if not -45.0 < self.tilt < 45.0:
            raise DesignError(
                f"insert.tilt={_g(self.tilt)} deg must lie strictly between -45 and 45 deg"
            )
        given = [
            name
            for name, on in (
                (f"insert.tilt={_g(self.tilt)} deg", self.tilt),
                ("insert.profile", self.profile),
                (f"insert.crown_radius={_g(self.crown_radius)} mm", self.crown_radius),
            )
            if on
        ]
        if len(given) > 1:
            why = (
                "a measured profile carries its own tilt and crown" if self.profile else "one face"
            )
            raise DesignError(f"{' and '.join(given)}: give one ({why})")

    @property
    def flat(self) -> bool:
        """Whether its face is flat and level (not tilted, measured or crowned)."""
        return not self.tilt and not self.profile and not self.crown_radius

    def face_between(self, lo: float, hi: float, n: int = 65) -> tuple[list, list]:
        """Its face from ``lo`` to ``hi`` (mm across it).

        The ends and every kink between, and the face's height at each (mm, above flush);
        a crowned face at ``n`` points (its centre one of them where it lies between).

        Parameters
        ----------
        lo, hi : float, mm
            Across the insert, from its centre.
        n : int
            Points of a crowned face.

        Returns
        -------
        xs, zs : list of float, mm
            Where across the insert, and the face's height there above flush.
        """
        if self.crown_radius:
            xs = np.linspace(lo, hi, max(n, 2)).tolist()
            if lo < 0.0 < hi:
                xs = sorted({*xs, 0.0})
        else:
            xs = [lo, *[x for x, _ in self.profile if lo < x < hi], hi]
        return xs, self.face(xs).tolist()

    def face(self, x) -> np.ndarray:
        """The face's height (mm, above flush: the recess) at ``x`` across the insert.

        Parameters
        ----------
        x : float or array_like, mm
            Across the insert, from its centre.

        Returns
        -------
        ndarray, mm
            The height at each ``x``, shaped as ``x``.
        """
        x = np.asarray(x, dtype=float)
        z = self.recess + x * math.tan(math.radians(self.tilt))
        if self.profile:
            px, pz = np.array(self.profile, dtype=float).T
            z = z + np.interp(x, px, pz)
        if self.crown_radius:
            r = abs(self.crown_radius)
            # r - sqrt(r^2 - x^2), without its cancellation when r >> x
            sag = x * x / (r + np.sqrt(np.maximum(r * r - x * x, 0.0)))
            z = z + math.copysign(1.0, self.crown_radius) * sag
        return z

    def face_area(self, lo: float, hi: float, top: float) -> float:
        """The area (mm^2) between its face and the height ``top`` (mm), from ``lo`` to ``hi``.

        Exact for every face: a crowned one's arc by its integral, the others' straight
        pieces by the trapezoid rule (exact on them).

        Parameters
        ----------
        lo, hi : float, mm
            Across the insert, from its centre.
        top : float, mm
            The height the area reaches up to, above flush.

        Returns
        -------
        float, mm^2
        """
        if not self.crown_radius:
            xs, zs = self.face_between(lo, hi)
            return float(np.trapezoid(top - np.array(zs), xs))
        r = abs(self.crown_radius)
        if max(abs(lo), abs(hi)) > r:
            raise DesignError(
                f"insert.crown_radius={_g(self.crown_radius)} mm: an arc across "
                f"x={_g(lo)}..{_g(hi)} mm needs a radius of {_g(max(abs(lo), abs(hi)))} mm or more"
            )

        def circle(x):  # the integral of sqrt(r^2 - x^2)
            return 0.5 * (x * math.sqrt(r * r - x * x) + r * r * math.asin(x / r))

        arc = r * (hi - lo) - (circle(hi) - circle(lo))
        return (top - self.recess) * (hi - lo) - math.copysign(1.0, self.crown_radius) * arc


#: points of a measured insert face: a profilometer's trace resampled (every point is a
#: face of the insert's solid: some thousands make OCCT's boolean take minutes)
MAX_FACE_POINTS = 500


def read_face(path) -> list:
    r"""A measured insert face from a CSV file: [[x, dz], ...] in mm.

    Two columns, x (from the insert's centre, rising) and dz (above ``insert.recess``),
    separated by commas, semicolons, tabs or spaces; a first line with no number in it
    (the columns' names) and lines starting with ``#`` are skipped. A trace of more than
    :data:`MAX_FACE_POINTS` points (a profilometer's, every micrometre) is simplified
    (Douglas-Peucker, shapely) within the smallest tolerance from 0.5 um up that leaves
    at most that many, as long as no point of the trace moves by more than
    :data:`FACE_TOLERANCE` in height; a trace that cannot be kept so is refused.

    Parameters
    ----------
    path : path-like
        The CSV file (at most 20 MiB of UTF-8 text).

    Returns
    -------
    list of [x, dz], mm
        The points, x rising; simplified to at most :data:`MAX_FACE_POINTS`.

    Examples
    --------
    >>> import pathlib, tempfile, fingerdesign as fd
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "face.csv"
    >>> _ = path.write_text("x_mm,dz_mm\n-3,0.0\n0,0.08\n3,0.0\n")
    >>> fd.read_face(path)
    [[-3.0, 0.0], [0.0, 0.08], [3.0, 0.0]]
    """
    name = f"insert.profile={reprlib.repr(str(path))}"
    if not str(path):
        raise DesignError("insert.profile='' must name a CSV file of x, dz in mm (or be a list)")
    if "\x00" in str(path) or len(str(path)) > 4096:  # (what no file system takes)
        raise DesignError(f"{name}: not a usable file name")
    # a regular file of at most MAX_FACE_BYTES, UTF-8 text: the project's input policy
    text = rig.read_text(path, "insert.profile", DesignError, MAX_FACE_BYTES)
    text = text.removeprefix("\ufeff")  # (a byte-order mark, as spreadsheets write)
    points: list = []
    first = True
    for k, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        cells = [c for c in re.split(r"[,;\s]+", line) if c]
        numbers = [_NUMBER.fullmatch(c) is not None for c in cells]
        if first and not any(numbers):  # the columns' names
            first = False
            continue
        first = False
        if not all(numbers):
            raise DesignError(
                f"{name} line {k}: {reprlib.repr(line)} is not two numbers (x, dz in mm)"
            )
        if len(cells) != 2:
            raise DesignError(
                f"{name} line {k}: {reprlib.repr(line)} has {len(cells)} columns; two are "
                "read (x, dz in mm)"
            )
        x, dz = float(cells[0]), float(cells[1])
        if not (math.isfinite(x) and math.isfinite(dz)):
            raise DesignError(f"{name} line {k}: {reprlib.repr(line)} is not finite (mm)")
        if points and x <= points[-1][0]:
            raise DesignError(
                f"{name} line {k}: x={_g(x)} mm must be > the line before's {_g(points[-1][0])} "
                "mm (the points run across the insert, in order)"
            )
        points.append([x, dz])
    if len(points) < 2:
        raise DesignError(f"{name}: {len(points)} points of x, dz (mm); a face needs two or more")
    if len(points) > MAX_FACE_POINTS:
        points = _simplified(points, name)
    return points


#: a number in a face's CSV: ASCII digits only (no 1_000, no other scripts' digits)
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
MAX_FACE_BYTES = 20 * 2**20  #: the largest face CSV read (about a million points)
FACE_TOLERANCE = MIN_SIZE  #: mm: how far simplifying may move a measured face's points


def _simplified(points: list, name: str) -> list:
    """At most MAX_FACE_POINTS of a trace's points, within the smallest tolerance that does.

    Refused when that would move a point of the trace by more than FACE_TOLERANCE in
    height (a noisy or jagged trace: smooth or resample it first).
    """
    import shapely

    xy = np.array(points, dtype=float)
    line = shapely.LineString(xy)
    tol = 5e-4
    while tol <= FACE_TOLERANCE:
        kept = np.asarray(line.simplify(tol, preserve_topology=False).coords)
        if len(kept) <= MAX_FACE_POINTS:
            moved = float(np.abs(np.interp(xy[:, 0], kept[:, 0], kept[:, 1]) - xy[:, 1]).max())
            if moved <= FACE_TOLERANCE:
                return kept.tolist()
            break
        tol *= 2.0
    raise DesignError(
        f"{name}: {len(points)} points cannot be kept to {MAX_FACE_POINTS} within "
        f"{_g(FACE_TOLERANCE)} mm of the trace (a noisy or jagged trace: smooth or resample it)"
    )


def _face_points(points) -> tuple:
    """``insert.profile`` as ((x, dz), ...): finite pairs in mm, x rising, at least two.

    A string (or path) is a CSV file's (:func:`read_face`).
    """
    if isinstance(points, str | os.PathLike):
        points = read_face(points)
    if isinstance(points, str | bytes) or not isinstance(points, list | tuple):
        raise DesignError(
            f"insert.profile={reprlib.repr(points)} must be a list of [x, dz] points in mm"
        )
    if not points:
        return ()
    if len(points) > MAX_FACE_POINTS:
        raise DesignError(
            f"insert.profile has {len(points)} points; at most {MAX_FACE_POINTS} are taken "
            "(resample the trace: a point every 10 um is finer than the print)"
        )
    out = []
    for k, pt in enumerate(points):
        if isinstance(pt, str | bytes) or not isinstance(pt, list | tuple) or len(pt) != 2:
            raise DesignError(
                f"insert.profile[{k}]={reprlib.repr(pt)} must be a pair [x, dz] in mm"
            )
        x, dz = (_num(f"insert.profile[{k}]", v) for v in pt)
        if abs(x) > MAX_SIZE or abs(dz) > MAX_SIZE:
            raise DesignError(
                f"insert.profile[{k}]=[{_g(x)}, {_g(dz)}] mm must lie within {_g(MAX_SIZE)} mm"
            )
        if out and x <= out[-1][0]:
            raise DesignError(
                f"insert.profile[{k}]: x={_g(x)} mm must be > the point before's "
                f"{_g(out[-1][0])} mm (the points run across the insert, in order)"
            )
        out.append((x, dz))
    if len(out) < 2:
        raise DesignError("insert.profile needs at least two points (or none: a flat face)")
    return tuple(out)


@dataclass(frozen=True)
class Bump:
    """A bump on the bottom face (or a divot: its negative).

    ``shape`` names a registered shape (:mod:`fingerdesign.bumps`: round, oval, and
    any a module there adds), which says which sizes it takes and checks them.

    Parameters
    ----------
    shape : str
        A registered shape's name.
    kind : BumpKind or str
        ``bump`` (protrudes) or ``divot`` (cut in).
    diameter : float or None, mm
        Round: the base diameter.
    diameter_x, diameter_y : float or None, mm
        Oval: the base's spans in x and y.
    height : float, mm
        At most half the smaller span.
    x, y : float, mm
        The centre.
    options : mapping of str to float, or tuple of (str, float)
        The shape's own parameters beyond its size (:attr:`BumpShapeType.options`; the
        SI's round and oval caps have none); kept as sorted (key, value) pairs.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> b = fd.Bump(diameter=1.5, height=0.5, x=3.5)
    >>> b.diameter_x, b.diameter_y, b.form.name
    (1.5, 1.5, 'round')
    >>> fd.Bump(diameter=1.0, height=0.8)
    Traceback (most recent call last):
    ...
    fingerdesign._errors.DesignError: bump.height=0.8 mm must be <= half its smaller base ...
    """

    shape: str = BumpShape.ROUND
    kind: BumpKind = BumpKind.BUMP
    diameter: float | None = 1.5  #: round: base diameter
    diameter_x: float | None = None  #: oval: base spans
    diameter_y: float | None = None
    height: float = 0.7
    x: float = 0.0
    y: float = 0.0
    options: tuple = ()

    def __post_init__(self) -> None:
        form = bump_shape_of(self.shape)
        name = BumpShape(form.name) if form.name in {m.value for m in BumpShape} else form.name
        _set(self, shape=name, kind=_enum("bump.kind", BumpKind, self.kind))
        _set(self, options=own_options("bump", form, self.options))
        _set(
            self,
            height=_pos("bump.height", self.height),
            x=_num("bump.x", self.x),
            y=_num("bump.y", self.y),
        )
        d, dx, dy = form.spans(self, _pos)
        _set(self, diameter=d, diameter_x=dx, diameter_y=dy)

    @property
    def form(self):
        """The shape's class instance (its CAD, section area and profile)."""
        return bump_shape_of(self.shape)

    def option(self, key: str) -> float:
        """One of the shape's own parameters.

        Parameters
        ----------
        key : str
            The parameter's name.

        Returns
        -------
        float
            Its value (the shape's default where the design left it out).
        """
        return dict(self.options)[key]


@dataclass(frozen=True)
class Membrane:
    """The sensing membrane: strips along y, and the clamp plates that hold it.

    Parameters
    ----------
    strips : int
        Sensing strips, centred on y = 0.
    strip_pitch : float, mm
        Along y.
    strip_width : float, mm
    gauge_factor : float, dR/R per strain
    gauge_length : float or None, mm
        Strain = elongation / this; None: the default of :func:`solver_kwargs`.
    clamp_plate_thickness : float, mm
        The two plates that clamp the membrane to the sides.
    clamp_plate_height : float, mm
    clamp_screw_diameter : float, mm
        Two screws per plate; 0: none.
    clamp_screw_depth : float, mm
        Into the body.
    thickness : float, mm
        > 0: the midline keeps half of it from finger and surface (the thick level).
    pretension : float, strain
        At rest on the finger; > 0 with a thickness: the elastic level.
    tension_ratio : float
        The sheet's tension across the strips over its tension along them, >= 0 (the
        sheet level's: ``[model] image = "sheet"``, or ``"auto"`` where the sheet would
        change the strips; 0: the strips on their own).

    Examples
    --------
    >>> import fingerdesign as fd
    >>> fd.Membrane().strip_offsets, fd.Membrane(strips=1).strip_offsets
    ((-2.0, 0.0, 2.0), (0.0,))
    """

    strips: int = 3
    strip_pitch: float = 2.0  #: along y, mm
    strip_width: float = 1.0
    gauge_factor: float = 14.0  #: dR/R per strain (SI: 14)
    gauge_length: float | None = None  #: strain = elongation / this; default: see fd.solver_kwargs
    clamp_plate_thickness: float = 1.0
    clamp_plate_height: float = 4.0
    clamp_screw_diameter: float = 2.0
    clamp_screw_depth: float = 3.0
    #: mm; > 0: the midline keeps thickness/2 from finger and surface (the "thick" level)
    thickness: float = 0.0
    #: strain at rest on the finger; > 0 with a thickness: the "elastic" level (slower)
    pretension: float = 0.0
    #: the tension across the strips over that along them (the sheet level's)
    tension_ratio: float = 0.0

    def __post_init__(self) -> None:
        _set(
            self,
            thickness=_nonneg("membrane.thickness", self.thickness, printed=False),
            pretension=_pretension(self.pretension),
            tension_ratio=_tension_ratio(self.tension_ratio),
            strips=_count("membrane.strips", self.strips, high=MAX_STRIPS),
            strip_pitch=_nonneg("membrane.strip_pitch", self.strip_pitch),
            strip_width=_pos("membrane.strip_width", self.strip_width),
            gauge_factor=_pos("membrane.gauge_factor", self.gauge_factor, "(dR/R per strain)"),
            clamp_plate_thickness=_pos(
                "membrane.clamp_plate_thickness", self.clamp_plate_thickness
            ),
            clamp_plate_height=_pos("membrane.clamp_plate_height", self.clamp_plate_height),
            clamp_screw_diameter=_nonneg(
                "membrane.clamp_screw_diameter", self.clamp_screw_diameter
            ),
            clamp_screw_depth=_nonneg("membrane.clamp_screw_depth", self.clamp_screw_depth),
        )
        if self.gauge_length is not None:
            _set(self, gauge_length=_pos("membrane.gauge_length", self.gauge_length))
        if self.strips > 1 and self.strip_pitch < self.strip_width:
            raise DesignError(
                f"membrane.strip_pitch={_g(self.strip_pitch)} mm must be >= "
                f"membrane.strip_width={_g(self.strip_width)} mm (strips would overlap)"
            )
        if self.clamp_screw_diameter >= self.clamp_plate_height:
            raise DesignError(
                f"membrane.clamp_screw_diameter={_g(self.clamp_screw_diameter)} mm must be < "
                f"membrane.clamp_plate_height={_g(self.clamp_plate_height)} mm"
            )

    @property
    def strip_offsets(self) -> tuple[float, ...]:
        """Y of each strip's centre, mm (strips centred on y = 0)."""
        n = self.strips
        return tuple((k - (n - 1) / 2) * self.strip_pitch for k in range(n))


@dataclass(frozen=True)
class Scan:
    """How the rig scans (used by the rig commands and image predictions).

    Parameters
    ----------
    kind : ScanKind or str
        ``discrete`` (touches) or ``continuous`` (sweeps).
    origin : (x, y), mm
        The first touch.
    pitch : float, mm
        Between touches and rows.
    nx : int
        Touches per row (a sweep's samples).
    ny : int
        Rows.
    touch_depth : float, mm
        Z travel below first contact.
    dwell : float, s
        At depth.
    period : float, s
        From one touch's start to the next's.
    text : str
        The braille plate's text (grade 1: letters, digits, spaces).
    plate_origin : (x, y) or None, mm
        The braille's first dot 1, or a printed plate's corner; None: the default.
    plate : str or None
        A printed test plate's ``NAME.plate.json``, scanned instead of ``text``.
    compliance : float, 0..1
        Share of what would press into the finger that lifts it at the rig's fixed
        height.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> s = fd.Scan(nx=12, ny=6, origin=(8.0, 5.0))
    >>> s.kind, s.pitch, s.touch_depth
    (<scan kind discrete>, 0.5, 0.5)
    """

    kind: ScanKind = ScanKind.DISCRETE
    origin: tuple[float, float] = (0.0, 0.0)
    pitch: float = 0.5
    nx: int = 66
    ny: int = 25
    touch_depth: float = 0.5  #: z travel below first contact, mm
    dwell: float = 0.5  #: s
    #: s from one touch's start to the next's (the seed's 14 s lets the sensor relax)
    period: float = 14.0
    text: str = "abc"  #: the braille plate's text (grade 1: letters, digits, spaces)
    #: the braille's first dot 1, or a printed plate's corner (mm); default for braille
    #: 15 % into the scan area, 80 % up, for a printed plate 0, 0
    plate_origin: tuple[float, float] | None = None
    #: a printed test plate's NAME.plate.json, scanned instead of ``text`` (a path; in a
    #: design file, relative to the file)
    plate: str | None = None
    #: share (0..1) of what would press into the finger that lifts it at the rig's
    #: fixed height; the rest the features take (0: the rig holds, 1: riding contact)
    compliance: float = 0.0

    def __post_init__(self) -> None:
        try:
            ox, oy = self.origin
        except (TypeError, ValueError) as err:
            raise DesignError(f"scan.origin={self.origin!r} must be [x, y] in mm") from err
        _set(
            self,
            kind=_scan_kind(self.kind),
            origin=(_num("scan.origin[0]", ox), _num("scan.origin[1]", oy)),
            pitch=_pos("scan.pitch", self.pitch),
            nx=_count("scan.nx", self.nx),
            ny=_count("scan.ny", self.ny),
            touch_depth=_pos("scan.touch_depth", self.touch_depth),
            dwell=_wait("scan.dwell", self.dwell),
            period=_wait("scan.period", self.period),
            compliance=_nonneg("scan.compliance", self.compliance, "(share)"),
        )
        import rig

        if self.pitch < rig.MIN_PITCH:
            raise DesignError(
                f"scan.pitch={_g(self.pitch)} mm is below {_g(rig.MIN_PITCH)} mm: the touches "
                "would be one spot"
            )
        for name in ("nx", "ny"):
            if getattr(self, name) > rig.MAX_COUNT:
                raise DesignError(
                    f"scan.{name}={getattr(self, name)} is more than the limit of {rig.MAX_COUNT}"
                )
        if self.nx * self.ny > rig.MAX_TOUCHES:
            raise DesignError(
                f"scan.nx * scan.ny = {self.nx * self.ny} touches (pixels) is more than the "
                f"limit of {rig.MAX_TOUCHES}"
            )
        if self.compliance > 1.0:
            raise DesignError(
                f"scan.compliance={_g(self.compliance)} (share) must lie in 0..1 "
                "(0: the rig holds its height, 1: the finger rides on what it meets)"
            )
        if not isinstance(self.text, str) or not self.text.strip():
            raise DesignError(f"scan.text={self.text!r} must be non-empty braille text")
        if self.plate is not None and not (isinstance(self.plate, str) and self.plate.strip()):
            raise DesignError(f"scan.plate={self.plate!r} must be the path of a NAME.plate.json")
        if len(self.text) > MAX_TEXT:
            raise DesignError(
                f"scan.text is {len(self.text)} characters, more than the limit of {MAX_TEXT}"
            )
        if self.plate_origin is not None:
            try:
                px, py = self.plate_origin
            except (TypeError, ValueError) as err:
                raise DesignError(
                    f"scan.plate_origin={self.plate_origin!r} must be [x, y] in mm"
                ) from err
            _set(
                self,
                plate_origin=(_num("scan.plate_origin[0]", px), _num("scan.plate_origin[1]", py)),
            )


def _feature_fields(obj, where: str) -> None:
    kind = _enum(f"{where}.kind", FeatureKind, obj.kind)
    w = _pos(f"{where}.width", obj.width)
    h = _pos(f"{where}.height", obj.height)
    if kind in (FeatureKind.CAP, FeatureKind.BRAILLE) and h > w / 2:
        raise DesignError(
            f"{where}.height={_g(h)} mm must be <= half its width ({_g(w / 2)} mm): a taller "
            "cap overhangs"
        )
    if kind is FeatureKind.SEMICIRCLE and abs(h - w / 2) > 1e-9 * max(1.0, w):
        raise DesignError(
            f"{where}.height={_g(h)} mm: a semicircle {_g(w)} mm wide is {_g(w / 2)} mm tall"
        )
    _set(obj, kind=kind, width=w, height=h)


def _feature(kind: FeatureKind, width: float, height: float):
    import strainmodel as sm

    if kind in (FeatureKind.CAP, FeatureKind.BRAILLE):
        return sm.SphericalCap(width, height)
    if kind is FeatureKind.TRIANGLE:
        return sm.Triangle(height, width / 2)
    if kind is FeatureKind.SEMICIRCLE:
        return sm.Semicircle(width / 2)
    return sm.Rectangle(width, height)


@dataclass(frozen=True)
class SurfaceFeature:
    """A feature on the scanned surface: ``kind``, base ``width`` and ``height``, mm.

    Parameters
    ----------
    kind : FeatureKind or str
    width : float, mm
        The base's width (a cap's diameter).
    height : float, mm

    Examples
    --------
    >>> import fingerdesign as fd
    >>> bump = fd.SurfaceFeature("cap", width=4.0, height=0.7)
    >>> bump.feature()  # as strainmodel models it
    SphericalCap(base_diameter=4.0, height=0.7)
    """

    kind: FeatureKind = FeatureKind.CAP
    width: float = 4.0
    height: float = 0.7

    def __post_init__(self) -> None:
        _feature_fields(self, "distractor")

    def feature(self, height: float | None = None):
        """The strainmodel feature (``height`` overrides this one's, mm).

        Parameters
        ----------
        height : float or None, mm
            None: this one's.

        Returns
        -------
        strainmodel feature
            A ``SphericalCap``, ``Triangle``, ``Semicircle`` or ``Rectangle``.
        """
        return _feature(self.kind, self.width, self.height if height is None else height)

    def describe(self) -> str:
        """The feature in words, for reports ("4 x 0.7 mm cap").

        Returns
        -------
        str
            Its width by its height, mm, and its kind.
        """
        return f"{_g(self.width)} x {_g(self.height)} mm {self.kind.value}"


@dataclass(frozen=True)
class Target:
    """What the finger is meant to see, and the depths of touch the rig will use.

    The default is the SI's braille dot (1.5 mm base, 0.7 mm tall) touched 0.3 to
    0.5 mm deep: sensitivity is judged at the shallowest depth, selectivity and ghosts
    at the deepest.

    Parameters
    ----------
    kind : FeatureKind or str
    width : float, mm
        The base's width (a cap's diameter).
    height : float, mm
    depths : (float, float), mm
        The shallowest and deepest touch.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> t = fd.Target()  # the SI's braille dot, touched 0.3 to 0.5 mm deep
    >>> t.kind, t.width, t.height, t.depths
    (<FeatureKind.BRAILLE: 'braille'>, 1.5, 0.7, (0.3, 0.5))
    """

    kind: FeatureKind = FeatureKind.BRAILLE
    width: float = 1.5
    height: float = 0.7
    depths: tuple[float, float] = (0.3, 0.5)  #: the range of touch depths, mm

    def __post_init__(self) -> None:
        _feature_fields(self, "target")
        try:
            lo, hi = self.depths
        except (TypeError, ValueError) as err:
            raise DesignError(
                f"target.depths={self.depths!r} must be [shallowest, deepest] in mm"
            ) from err
        lo, hi = _pos("target.depths[0]", lo), _pos("target.depths[1]", hi)
        if hi > MAX_DEPTH:
            raise DesignError(
                f"target.depths[1]={_g(hi)} mm must be <= {_g(MAX_DEPTH)} mm (a touch, not "
                "a plunge)"
            )
        if lo > hi:
            raise DesignError(
                f"target.depths=[{_g(lo)}, {_g(hi)}] mm must be [shallowest, deepest]"
            )
        _set(self, depths=(lo, hi))

    def feature(self, height: float | None = None):
        """The strainmodel feature (``height`` overrides this one's, mm).

        Parameters
        ----------
        height : float or None, mm
            None: this one's.

        Returns
        -------
        strainmodel feature
            A ``SphericalCap``, ``Triangle``, ``Semicircle`` or ``Rectangle``.
        """
        return _feature(self.kind, self.width, self.height if height is None else height)

    def describe(self) -> str:
        """The target in words, for reports ("1.5 x 0.7 mm braille dot").

        Returns
        -------
        str
            Its width by its height, mm, and its kind (braille: "braille dot").
        """
        name = "braille dot" if self.kind is FeatureKind.BRAILLE else self.kind.value
        return f"{_g(self.width)} x {_g(self.height)} mm {name}"


def _range(name: str, value, low: float = 0.0) -> tuple[float, float] | None:
    if value is None:
        return None
    try:
        lo, hi = value
    except (TypeError, ValueError) as err:
        raise DesignError(f"{name}={value!r} must be [low, high] in mm") from err
    lo, hi = _nonneg(f"{name}[0]", lo, printed=False), _nonneg(f"{name}[1]", hi, printed=False)
    if lo > hi:
        raise DesignError(f"{name}=[{_g(lo)}, {_g(hi)}] mm must be [low, high]")
    return (lo, hi)


MAX_SAMPLES = 1024  #: Monte Carlo draws over the tolerances, at most


@dataclass(frozen=True)
class Tolerance:
    """How far a printed finger, its membrane and the surface may differ from the design.

    Each draw of a Monte Carlo over these (uniform within each range) is one finger
    the printer might make, scanned over features as they might be; robust figures are
    percentiles over the draws (docs/search.md).

    Parameters
    ----------
    print : float, mm
        +/- on the groove's width and depth, the insert's groove width, and every
        bump's base spans and height (one draw for all the bumps: one printer).
    recess : (float, float) or None, mm
        [low, high]: the insert's recess beyond its designed one.
    thickness : (float, float) or None, mm
        The membrane's thickness range.
    feature_height : float, mm
        +/- on the target's and distractors' heights.
    samples : int or None
        Draws (2..1024); None: the fewest a convergence test accepts.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> tol = fd.Tolerance(print=0.1, recess=(0.0, 0.2))
    >>> tol.print, tol.recess
    (0.1, (0.0, 0.2))
    """

    #: +/- mm on every width and depth of the finger's grooves, its bumps' spans and heights
    print: float = 0.0
    #: mm, [low, high]: added to the insert's designed recess (a hand-fitted insert's spread)
    recess: tuple[float, float] | None = None
    thickness: tuple[float, float] | None = None  #: the membrane's thickness range, mm
    feature_height: float = 0.0  #: +/- mm on the target's and distractors' heights
    samples: int | None = None  #: draws; None: the fewest a convergence test accepts

    def __post_init__(self) -> None:
        _set(
            self,
            print=_nonneg("tolerance.print", self.print, printed=False),
            recess=_range("tolerance.recess", self.recess),
            thickness=_range("tolerance.thickness", self.thickness),
            feature_height=_nonneg("tolerance.feature_height", self.feature_height, printed=False),
        )
        if self.samples is not None:
            _set(self, samples=_count("tolerance.samples", self.samples, 2))
            if self.samples > MAX_SAMPLES:
                raise DesignError(
                    f"tolerance.samples={self.samples} is more than the limit of {MAX_SAMPLES}"
                )

    @property
    def any(self) -> bool:
        """Whether anything may differ from the design."""
        return bool(
            self.print
            or self.feature_height
            or (self.recess and self.recess[1] > 0)
            or (self.thickness and self.thickness[1] > 0)
        )


DISTRACTORS = (SurfaceFeature("cap", 4.0, 0.7), SurfaceFeature("cap", 0.6, 0.3))


@dataclass(frozen=True)
class Model:
    """How the membrane is modelled: its level, and the tolerance every answer meets.

    ``level``: ``auto`` (the cheapest level within the tolerance of the next: bending is
    minimised only where it is estimated to change the thick answer by more), ``taut``,
    ``thick`` or ``elastic``. ``tolerance``: strain, for the methods' error bounds and
    ``auto``'s choice.

    ``image``: ``auto`` (the strips, and the sheet at the positions where
    :func:`strainmodel.sheet_coupling` estimates that ``membrane.tension_ratio`` changes
    them by more than the tolerance: at ratio 0, the strips everywhere), ``strips`` (each
    strip a string along x, the levels above) or ``sheet`` (the strips as one sheet,
    :func:`strainmodel.solve_sheet` at every position, under ``membrane.tension_ratio``).
    The sheet has no thickness; its tolerance is at least 1e-5.

    Parameters
    ----------
    level : str
        ``auto``, ``taut``, ``thick`` or ``elastic``.
    tolerance : float, strain
        1e-9..0.1.
    image : str
        ``auto``, ``strips`` or ``sheet``: how the scan image is predicted.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> d = fd.Design(membrane=fd.Membrane(thickness=0.01, pretension=0.03))
    >>> fd.solver_kwargs(d.with_(model={"tolerance": 1e-3}))["tolerance"]
    0.001
    """

    level: str = "auto"
    tolerance: float = 1e-6
    image: str = "auto"

    def __post_init__(self) -> None:
        if not isinstance(self.image, str) or self.image not in MODEL_IMAGES:
            raise DesignError(
                f"model.image={reprlib.repr(self.image)} must be one of: {', '.join(MODEL_IMAGES)}"
            )
        if not isinstance(self.level, str) or self.level not in MODEL_LEVELS:
            # (the sheet is a level of images, set by model.image, not of the sections)
            hint = " (the sheet is the image's: model.image = 'sheet')"
            raise DesignError(
                f"model.level={reprlib.repr(self.level)} must be one of: {', '.join(MODEL_LEVELS)}"
                + (hint if self.level == "sheet" else "")
            )
        t = _num("model.tolerance", self.tolerance, "(strain)")
        if not 1e-9 <= t <= 0.1:
            raise DesignError(
                f"model.tolerance={_g(t)} (strain) must lie in 1e-09..0.1 (a bound on strain)"
            )
        _set(self, tolerance=t)


#: the membrane levels a design may ask for (strainmodel's, and auto)
MODEL_LEVELS = ("auto", "taut", "thick", "elastic")
#: how a scan image is predicted (fd.Model.image)
MODEL_IMAGES = ("auto", "strips", "sheet")


@dataclass(frozen=True)
class Design:
    """A whole finger design; variants with ``dataclasses.replace``.

    Parameters
    ----------
    finger : Body
    groove : Groove or None
    insert : Insert or None
        In a ``rect`` groove.
    bumps : sequence of Bump
    membrane : Membrane
    scan : Scan
    name : str
        Names the output files.
    target : Target
    distractors : sequence of SurfaceFeature
        Features the finger should not see, at least one (default: a 4 mm bump and 0.6
        mm grit).
    tolerance : Tolerance
    model : Model

    Examples
    --------
    >>> import fingerdesign as fd
    >>> d = fd.Design(groove=fd.Groove("rect", 5.0, 2.0))
    >>> d
    Design('finger': rect groove 5 x 2 mm, 3 strips)
    >>> d.with_(groove={"width": 1.6}).groove.width
    1.6
    >>> d.with_(groove={"depth": 20.0})
    Traceback (most recent call last):
    ...
    fingerdesign._errors.DesignError: groove.depth=20 mm must be < finger.height=10 mm
    """

    finger: Body = field(default_factory=Body)
    groove: Groove | None = None
    insert: Insert | None = None
    bumps: tuple[Bump, ...] = ()
    membrane: Membrane = field(default_factory=Membrane)
    scan: Scan = field(default_factory=Scan)
    name: str = "finger"
    target: Target = field(default_factory=Target)
    #: features the finger should not see (default: a 4 mm bump and 0.6 mm grit)
    distractors: tuple[SurfaceFeature, ...] = DISTRACTORS
    tolerance: Tolerance = field(default_factory=Tolerance)
    model: Model = field(default_factory=Model)

    def __post_init__(self) -> None:
        f, g, ins = self.finger, self.groove, self.insert
        check_name(self.name)
        _set(self, bumps=tuple(self.bumps), distractors=tuple(self.distractors))
        if not self.distractors:
            raise DesignError("[[distractor]]: give at least one feature the finger should ignore")
        m, lvl = self.membrane, self.model.level
        if lvl in ("thick", "elastic") and m.thickness <= 0:
            raise DesignError(f"model.level='{lvl}' needs membrane.thickness > 0 mm (it is 0)")
        if lvl == "elastic" and m.pretension <= 0:
            raise DesignError("model.level='elastic' needs membrane.pretension > 0 (it is 0)")
        if self.model.image == "sheet" and m.thickness > 0:
            raise DesignError(
                f"model.image='sheet' has no thickness yet: membrane.thickness="
                f"{_g(m.thickness)} mm must be 0 with it"
            )
        if self.model.image == "auto" and m.tension_ratio > 0 and m.thickness > 0:
            raise DesignError(
                f"membrane.tension_ratio={_g(m.tension_ratio)} (T_y / T_x) asks for the sheet, "
                f"which has no thickness yet: membrane.thickness={_g(m.thickness)} mm must be "
                "0 with it (or model.image='strips': the strips, the ratio unused)"
            )
        for k, d in enumerate(self.distractors):
            if not isinstance(d, SurfaceFeature):
                raise DesignError(f"distractor[{k}]={d!r} must be a SurfaceFeature")
        t = self.tolerance
        if t.recess is not None and t.recess[1] > 0 and ins is not None and g is not None:
            if t.recess[1] >= g.depth:
                raise DesignError(
                    f"tolerance.recess=[{_g(t.recess[0])}, {_g(t.recess[1])}] mm must stay < "
                    f"groove.depth={_g(g.depth)} mm"
                )
        if g is not None and t.print >= min(g.width, g.depth) / 2:
            raise DesignError(
                f"tolerance.print={_g(t.print)} mm must be < half the groove's smaller size "
                f"({_g(min(g.width, g.depth) / 2)} mm): larger than the feature it prints"
            )
        for k, b in enumerate(self.bumps if t.print else ()):
            low = min(b.diameter_x, b.diameter_y, 2 * b.height) / 2
            if t.print >= low:
                where = f"bump[{k}]" if len(self.bumps) > 1 else "bump"
                raise DesignError(
                    f"tolerance.print={_g(t.print)} mm must be < {where}'s height and half its "
                    f"base's smaller span ({_g(low)} mm): a drawn bump would vanish"
                )
        if t.feature_height >= min([self.target.height] + [d.height for d in self.distractors]):
            raise DesignError(
                f"tolerance.feature_height={_g(t.feature_height)} mm must be < the lowest "
                "feature's height: larger than the feature"
            )
        if g is not None:
            if g.width >= f.width - 2 * f.edge_radius:
                raise DesignError(
                    f"groove.width={_g(g.width)} mm must be < finger.width - 2 * "
                    f"finger.edge_radius={_g(f.width - 2 * f.edge_radius)} mm "
                    f"(finger.width={_g(f.width)} mm)"
                )
            if g.span > g.width and g.span >= f.width - 2 * f.edge_radius:
                opts = ", ".join(f"groove.{k}={_g(v)}" for k, v in g.options)
                raise DesignError(
                    f"groove: a {g.shape} groove {_g(g.width)} mm wide and {_g(g.depth)} mm deep"
                    f" ({opts}) spans {g.span:.4g} mm inside, which must be < finger.width - 2 * "
                    f"finger.edge_radius={_g(f.width - 2 * f.edge_radius)} mm"
                )
            if g.depth >= f.height:
                raise DesignError(
                    f"groove.depth={_g(g.depth)} mm must be < finger.height={_g(f.height)} mm"
                )
            if f.mount_hole_diameter > 0 and f.mount_hole_depth >= f.height - g.depth:
                raise DesignError(
                    f"finger.mount_hole_depth={_g(f.mount_hole_depth)} mm must be < "
                    f"finger.height - groove.depth={_g(f.height - g.depth)} mm "
                    "(the holes would break into the groove)"
                )
        if ins is not None:
            if g is None or g.shape != GrooveShape.RECT:
                raise DesignError("[insert] needs a [groove] with shape = 'rect' to sit in")
            inner = g.width - 2 * ins.clearance
            if inner <= 0:
                raise DesignError(
                    f"insert.clearance={_g(ins.clearance)} mm leaves no room for the insert: "
                    f"2 * insert.clearance must be < groove.width={_g(g.width)} mm"
                )
            if ins.groove_width >= inner:
                raise DesignError(
                    f"insert.groove_width={_g(ins.groove_width)} mm must be < groove.width - 2 * "
                    f"insert.clearance={_g(inner)} mm"
                )
            if ins.recess >= g.depth:
                raise DesignError(
                    f"insert.recess={_g(ins.recess)} mm must be < groove.depth={_g(g.depth)} mm"
                )
            if ins.recess <= -g.depth:
                raise DesignError(
                    f"insert.recess={_g(ins.recess)} mm must be > -groove.depth="
                    f"{_g(-g.depth)} mm (a proud insert stands out less than its groove is deep)"
                )
            if ins.groove_depth is not None and ins.groove_depth > g.depth - ins.recess:
                raise DesignError(
                    f"insert.groove_depth={_g(ins.groove_depth)} mm must be <= groove.depth - "
                    f"insert.recess={_g(g.depth - ins.recess)} mm"
                )
            if not ins.flat:
                self._check_face(g, ins, inner / 2)
        for k, b in enumerate(self.bumps):
            where = f"bump[{k}]" if len(self.bumps) > 1 else "bump"
            if abs(b.x) + b.diameter_x / 2 >= f.width / 2 - f.edge_radius:
                raise DesignError(
                    f"{where}.x={_g(b.x)} mm: a {_g(b.diameter_x)} mm wide bump must stay on the "
                    f"flat bottom, |x| + diameter_x/2 < {_g(f.width / 2 - f.edge_radius)} mm"
                )
            if abs(b.y) + b.diameter_y / 2 >= f.length / 2:
                raise DesignError(
                    f"{where}.y={_g(b.y)} mm: the bump must stay on the "
                    f"{_g(f.length)} mm long finger"
                )
            if g is not None and abs(b.x) - b.diameter_x / 2 < g.span / 2:
                raise DesignError(f"{where}.x={_g(b.x)} mm overlaps the {_g(g.span)} mm groove")
            if b.kind is BumpKind.DIVOT and b.height >= f.height:
                raise DesignError(
                    f"{where}.height={_g(b.height)} mm: a divot must be shallower than "
                    f"finger.height={_g(f.height)} mm"
                )
        m = self.membrane
        span = (m.strips - 1) * m.strip_pitch + m.strip_width
        if span > f.length:
            raise DesignError(
                f"membrane: {m.strips} strips at {_g(m.strip_pitch)} mm pitch span {_g(span)} mm, "
                f"more than finger.length={_g(f.length)} mm"
            )
        if m.clamp_plate_height >= f.height - f.edge_radius:
            raise DesignError(
                f"membrane.clamp_plate_height={_g(m.clamp_plate_height)} mm must be < "
                f"finger.height - finger.edge_radius={_g(f.height - f.edge_radius)} mm"
            )
        if m.clamp_screw_depth >= f.width / 2 - (g.span / 2 if g else 0.0):
            raise DesignError(
                f"membrane.clamp_screw_depth={_g(m.clamp_screw_depth)} mm would reach the groove"
            )

    def _check_face(self, g: Groove, ins: Insert, half: float) -> None:
        """A tilted, measured or crowned face's checks.

        Across the whole insert, within the groove's depth either way, and below its own
        groove's floor where that groove opens.
        """
        if ins.profile:
            what = "insert.profile"
        elif ins.crown_radius:
            what = f"insert.crown_radius={_g(ins.crown_radius)} mm"
            if abs(ins.crown_radius) <= half:
                raise DesignError(
                    f"{what} must be more than half the insert's width, {_g(half)} mm (an "
                    "arc across the whole insert)"
                )
        else:
            what = f"insert.tilt={_g(ins.tilt)} deg"
        if ins.profile and not (ins.profile[0][0] <= -half and ins.profile[-1][0] >= half):
            raise DesignError(
                f"insert.profile runs over x={_g(ins.profile[0][0])}..{_g(ins.profile[-1][0])} "
                f"mm; it must cover the insert's width, -{_g(half)}..{_g(half)} mm"
            )
        z = np.array(ins.face_between(-half, half)[1])
        if z.max() > g.depth - MIN_SIZE or z.min() <= -g.depth:
            raise DesignError(
                f"{what}: the insert's face reaches z={_g(float(z.min()))}..{_g(float(z.max()))} "
                f"mm; it must stay above -groove.depth and {_g(MIN_SIZE)} mm or more below "
                f"groove.depth={_g(g.depth)} mm (the insert as thick as it prints)"
            )
        floor = ins.recess + self.insert_groove_depth
        gw = ins.groove_width / 2
        top = max(ins.face_between(-gw, gw)[1])
        if top > floor - MIN_SIZE:
            raise DesignError(
                f"{what}: the insert's face under its own groove reaches z={_g(top)} mm; it "
                f"must stay {_g(MIN_SIZE)} mm or more below that groove's floor, z={_g(floor)} mm"
            )

    @property
    def insert_groove_depth(self) -> float:
        """Depth of the insert's own groove, mm (the default leaves a 0.5 mm bridge)."""
        ins, g = self.insert, self.groove
        if ins is None or g is None:
            raise DesignError("the design has no insert")
        if ins.groove_depth is not None:
            return ins.groove_depth
        h = g.depth - ins.recess
        return h - 0.5 if h > 1.0 else h / 2

    def with_(self, **changes) -> Design:
        """A variant, validated again.

        ``design.with_(groove=Groove(...))``, or with a table's keys as a mapping:
        ``design.with_(groove={"width": 1.6}, scan={"nx": 12})`` (the keys a design file
        takes; the rest of that table kept).

        Parameters
        ----------
        **changes
            Fields to replace: each a value, or for a table a mapping of its keys.

        Returns
        -------
        Design
        """
        kw = {}
        for key, value in changes.items():
            if isinstance(value, dict):
                cls = _SECTIONS.get(key)
                if cls is None:
                    raise DesignError(
                        f"with_({key}=...): a mapping is for a table ({', '.join(_SECTIONS)})"
                    )
                current = getattr(self, key)
                base = design_table(self)[key] if current is not None else {}
                value = _table(cls, {**(base or {}), **value}, f"[{key}]")
            kw[key] = value
        return replace(self, **kw)

    def to_dict(self) -> dict:
        """The design as nested plain values, as a design file's tables hold them.

        Returns
        -------
        dict
        """
        return design_table(self)

    @classmethod
    def from_dict(cls, data: dict, name: str = "finger") -> Design:
        """A design from a design file's tables (a parsed TOML mapping, or ``to_dict``'s).

        Parameters
        ----------
        data : dict
            The tables.
        name : str
            The design's name where ``data`` has none.

        Returns
        -------
        Design
        """
        return design_from_dict(_file_tables(data), name=name)

    def to_toml(self) -> str:
        """The design as a design file (:func:`load_design` reads it back equal).

        Returns
        -------
        str
        """
        return design_to_toml(self)

    def __repr__(self) -> str:
        g = (
            f"{self.groove.shape} groove {_g(self.groove.width)} x {_g(self.groove.depth)} mm"
            if self.groove
            else "no groove"
        )
        ins = f", insert {_g(self.insert.groove_width)} mm" if self.insert else ""
        bumps = f", {len(self.bumps)} bump(s)" if self.bumps else ""
        return f"Design({self.name!r}: {g}{ins}{bumps}, {self.membrane.strips} strips)"


def default_design() -> Design:
    """The built-in default: the SI's 5 mm groove finger (the example groove5.toml).

    Returns
    -------
    Design
        What the commands use where no design file is given.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> d = fd.default_design()
    >>> d.name, d.groove.shape.value, d.groove.width, d.groove.depth
    ('groove5', 'rect', 5.0, 2.0)
    """
    return Design(groove=Groove(width=5.0, depth=2.0), name="groove5")


_SECTIONS = {
    "finger": Body,
    "groove": Groove,
    "insert": Insert,
    "membrane": Membrane,
    "scan": Scan,
    "target": Target,
    "tolerance": Tolerance,
    "model": Model,
}


def _table(cls, data: dict, where: str):
    known = {f.name for f in fields(cls)}
    if cls in (Groove, Bump):  # the shape's own parameters sit in the same table
        known.discard("options")
        of = shape_of if cls is Groove else bump_shape_of
        kind = of(data.get("shape", cls.shape))
        opts = {k: data[k] for k in kind.options if k in data}
        data = {k: v for k, v in data.items() if k not in opts}
        if opts:
            data["options"] = opts
        known |= {"options"} if opts else set()
        for key in data:
            if key not in known:
                raise DesignError(
                    f"{where}: unknown key {key!r} (known: "
                    f"{', '.join(sorted(known | set(kind.options)))})"
                )
    for key in data:
        if key not in known:
            raise DesignError(f"{where}: unknown key {key!r} (known: {', '.join(sorted(known))})")
    kwargs = dict(data)
    for key in ("origin", "plate_origin", "depths", "recess", "thickness"):
        if cls in (Scan, Target, Tolerance) and isinstance(kwargs.get(key), list):
            kwargs[key] = tuple(kwargs[key])
    return cls(**kwargs)


def design_from_dict(data: dict, name: str = "finger") -> Design:
    """A Design from the parsed TOML tables (docs/schema.md: every key, unit and default)."""
    unknown = set(data) - set(_SECTIONS) - {"bump", "distractor", "name"}
    if unknown:
        raise DesignError(
            f"unknown table [{sorted(unknown)[0]}] (known: {', '.join(sorted(_SECTIONS))}, "
            "bump, distractor)"
        )
    kw = {}
    for key, cls in _SECTIONS.items():
        if key in data:
            if not isinstance(data[key], dict):
                raise DesignError(f"[{key}] must be a table")
            kw[key] = _table(cls, data[key], f"[{key}]")
    bumps = data.get("bump", [])
    if isinstance(bumps, dict):
        bumps = [bumps]
    if not isinstance(bumps, list) or not all(isinstance(b, dict) for b in bumps):
        raise DesignError("[bump] must be a table or an array of tables [[bump]]")
    kw["bumps"] = tuple(_table(Bump, b, f"[bump] {k}") for k, b in enumerate(bumps))
    if "distractor" in data:
        ds = data["distractor"]
        if isinstance(ds, dict):
            ds = [ds]
        if not isinstance(ds, list) or not all(isinstance(d, dict) for d in ds):
            raise DesignError("[[distractor]] must be an array of tables")
        kw["distractors"] = tuple(
            _table(SurfaceFeature, d, f"[distractor] {k}") for k, d in enumerate(ds)
        )
    return Design(name=data.get("name", name), **kw)


def load_design(path) -> Design:
    r"""Read a design from a TOML file (docs/schema.md).

    Parameters
    ----------
    path : path-like
        The TOML file; ``scan.plate`` and a CSV ``insert.profile`` in it are relative to
        it.

    Returns
    -------
    Design
        Named after the file's stem where it names none.

    Examples
    --------
    >>> import pathlib, tempfile, fingerdesign as fd
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "finger.toml"
    >>> _ = path.write_text('name = "mine"\n[groove]\nshape = "v"\nwidth = 3.0\ndepth = 1.5\n')
    >>> fd.load_design(path)
    Design('mine': v groove 3 x 1.5 mm, 3 strips)
    """
    p = Path(path)
    data, _ = read_toml(p, "design file")
    scan = data.get("scan")
    if isinstance(scan, dict) and isinstance(scan.get("plate"), str):  # relative to the file
        data = {**data, "scan": {**scan, "plate": str(p.parent / scan["plate"])}}
    ins = data.get("insert")
    if isinstance(ins, dict) and isinstance(ins.get("profile"), str) and ins["profile"]:
        data = {**data, "insert": {**ins, "profile": str(p.parent / ins["profile"])}}
    try:
        design = design_from_dict(data, name=p.stem)
        if design.scan.plate is not None:  # the printed plate it names must be one
            printed_plate(design.scan.plate)
        return design
    except DesignError as err:
        raise DesignError(f"{p.name}: {err}") from err
    except TypeError as err:
        raise DesignError(f"{p.name}: {err}") from err


#: each key's unit, as docs/schema.md gives it (a test keeps the two the same)
UNITS = {
    **dict.fromkeys(
        (
            "bump.diameter",
            "bump.diameter_x",
            "bump.diameter_y",
            "bump.height",
            "bump.x",
            "bump.y",
            "distractor.height",
            "distractor.width",
            "finger.edge_radius",
            "finger.height",
            "finger.length",
            "finger.mount_hole_depth",
            "finger.mount_hole_diameter",
            "finger.mount_hole_spacing",
            "finger.width",
            "groove.depth",
            "groove.width",
            "insert.clearance",
            "insert.crown_radius",
            "insert.groove_depth",
            "insert.groove_width",
            "insert.profile",
            "insert.recess",
            "membrane.clamp_plate_height",
            "membrane.clamp_plate_thickness",
            "membrane.clamp_screw_depth",
            "membrane.clamp_screw_diameter",
            "membrane.gauge_length",
            "membrane.strip_pitch",
            "membrane.strip_width",
            "membrane.thickness",
            "scan.origin",
            "scan.pitch",
            "scan.plate_origin",
            "scan.touch_depth",
            "target.depths",
            "target.height",
            "target.width",
            "tolerance.feature_height",
            "tolerance.print",
            "tolerance.recess",
            "tolerance.thickness",
        ),
        "mm",
    ),
    "groove.angle": "deg",
    "insert.tilt": "deg",
    "membrane.gauge_factor": "dR/R per strain",
    "membrane.pretension": "strain",
    "model.tolerance": "strain",
    "scan.dwell": "s",
    "scan.period": "s",
    "scan.compliance": "0..1",
}


def unit_of(key: str) -> str:
    """The unit of a key of :func:`design_table` ("bumps[0].x" -> "mm"; "" if none).

    Parameters
    ----------
    key : str
        A key, with indices (``"bumps[0].x"``).

    Returns
    -------
    str
    """
    k = (
        re.sub(r"\[\d+\]", "", key)
        .replace("bumps.", "bump.")
        .replace("distractors.", "distractor.")
    )
    return UNITS.get(k, "")


def design_table(design: Design) -> dict:
    """The design's parameters as nested plain values (for reports and manifests).

    Parameters
    ----------
    design : Design
        The design.

    Returns
    -------
    dict
        Its parts as tables of plain values (a shape's own parameters in its table, as a
        design file has them).

    Examples
    --------
    >>> import fingerdesign as fd
    >>> t = fd.design_table(fd.Design(groove=fd.Groove("dovetail", 3.0, 2.0, {"angle": 45})))
    >>> t["groove"]["shape"], t["groove"]["angle"], t["scan"]["kind"]
    ('dovetail', 45.0, 'discrete')
    """

    def plain(v):
        if isinstance(v, Groove | Bump):  # as a file has it: the shape's parameters in the table
            t = {f.name: plain(getattr(v, f.name)) for f in fields(v) if f.name != "options"}
            return {**t, **dict(v.options)}
        if dataclasses.is_dataclass(v):
            return {k: plain(getattr(v, f.name)) for f in fields(v) for k in [f.name]}
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [plain(x) for x in v]
        if hasattr(v, "value") and not isinstance(v, int | float | str):
            return v.value
        return v

    return plain(design)


def _file_tables(data: dict) -> dict:
    """``to_dict``'s keys as a design file has them (bumps -> bump, ...; None dropped)."""
    out = {}
    for key, value in data.items():
        if value is None or value == []:
            continue
        key = {"bumps": "bump", "distractors": "distractor"}.get(key, key)
        if isinstance(value, dict):
            value = _no_none(value)
        elif isinstance(value, list):
            value = [_no_none(v) if isinstance(v, dict) else v for v in value]
        out[key] = value
    return out


def design_to_toml(design: Design) -> str:
    """The design as a design file (``load_design`` reads it back to an equal design).

    Parameters
    ----------
    design : Design

    Returns
    -------
    str

    Examples
    --------
    >>> import fingerdesign as fd
    >>> d = fd.Design(name="g", groove=fd.Groove("rect", 5.0, 2.0))
    >>> text = fd.design_to_toml(d)
    >>> "[groove]" in text, fd.Design.from_dict(__import__("tomllib").loads(text)) == d
    (True, True)
    """
    import tomli_w

    table = _file_tables(design_table(design))
    return tomli_w.dumps({"name": table.pop("name"), **table})


def _no_none(table: dict) -> dict:
    return {k: v for k, v in table.items() if v is not None}
