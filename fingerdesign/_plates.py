"""Test plates to print: braille text, graded dot arrays and corner fiducials.

A plate is a flat slab with spherical-cap dots on its top, the features a finger is
checked on, printed on the same printer as the finger. Its spec (TOML, docs/plates.md)
gives the slab and the features in plate coordinates: mm, x across the plate's width
from its left edge, y along its length from its near edge, the dots standing on its
top face. What is printed is written beside the meshes (``NAME.plate.json``: every
dot's centre, base and height), and :func:`load_plate` reads it back as the
:class:`strainmodel.BraillePlate` a prediction takes, so that it sees exactly the
printed geometry.

Braille dimensions come as presets: ``si`` (the SI's plate, strainmodel's default:
1.5 mm base, 0.7 mm tall, 2.5 / 6.2 / 10 mm between dots, cells and lines), ``nls``
(the Library of Congress NLS paper-braille specification's nominal values: 1.45 mm,
0.48 mm, 2.34 / 6.22 / 10.16 mm) and ``ada`` (US ADA signage, the middle of its ranges:
1.55 mm, 0.75 mm, 2.4 / 6.85 / 10.1 mm). Fiducials are three larger caps in an L at
the plate's corners (near left, near right, far left), so that a scan finds the plate's
offset and its rotation without ambiguity.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import strainmodel as sm

from ._design import Bump
from ._errors import DesignError
from ._platetable import MAX_DOTS, _xy, shape_record
from ._values import MAX_TEXT, _g, _num, _pos, check_name, read_toml
from .bumps import bump_shape_of

__all__ = [
    "PRESETS",
    "BrailleDims",
    "BrailleText",
    "DotArray",
    "PlateSpec",
    "build_plate",
    "export_plate",
    "load_plate_spec",
]


@dataclass(frozen=True)
class BrailleDims:
    """A braille standard's dots and spacing, mm.

    Parameters
    ----------
    base : float, mm
        The dot's base diameter.
    height : float, mm
        The dot's.
    dot_pitch : float, mm
        Between the dots of a cell.
    cell_pitch : float, mm
        Between cells.
    line_pitch : float, mm
        Between lines.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> fd.PRESETS["nls"].height
    0.48
    """

    base: float  #: the dot's base diameter
    height: float
    dot_pitch: float  #: between the dots of a cell
    cell_pitch: float  #: between cells
    line_pitch: float  #: between lines


MAX_SHAPES = 10_000  #: other shapes on one plate (ridges, rings, ...: each table's count)

PRESETS = {
    "si": BrailleDims(1.5, 0.7, 2.5, 6.2, 10.0),
    "nls": BrailleDims(1.45, 0.48, 2.34, 6.22, 10.16),
    "ada": BrailleDims(1.55, 0.75, 2.4, 6.85, 10.1),
}


def _preset(value, name: str) -> BrailleDims:
    if value not in PRESETS:
        raise DesignError(f"{name}={value!r} must be one of {' | '.join(PRESETS)}")
    return PRESETS[value]


@dataclass(frozen=True)
class BrailleText:
    """Grade-1 braille ``text`` whose first cell's dot 1 is at ``origin`` (plate mm).

    Parameters
    ----------
    text : str
    origin : (x, y), mm
        The first cell's dot 1, plate coordinates.
    preset : str
        A key of :data:`PRESETS`: ``si``, ``nls`` or ``ada``.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> fd.BrailleText("ab", origin=(5.0, 20.0), preset="ada").dims.cell_pitch
    6.85
    """

    text: str
    origin: tuple[float, float] = (5.0, 20.0)
    preset: str = "si"

    @property
    def dims(self) -> BrailleDims:
        """The preset's dimensions (a DesignError for an unknown preset)."""
        return _preset(self.preset, "preset")

    def dots(self, name: str) -> np.ndarray:
        """Its dots as rows (x, y, base diameter, height); ``name`` for messages.

        Parameters
        ----------
        name : str
            Where it is in the spec (``"braille[0]"``), for messages.

        Returns
        -------
        ndarray of shape (n, 4), mm
            A row per dot: x, y, base diameter, height.
        """
        if not isinstance(self.text, str) or not self.text.strip():
            raise DesignError(f"{name}.text={self.text!r} must be some braille text")
        if len(self.text) > MAX_TEXT:  # (as written: spaces take their cells too)
            raise DesignError(
                f"{name}.text is {len(self.text)} characters, more than the limit of "
                f"{MAX_TEXT} characters"
            )
        if len(self.text) * 6 > MAX_DOTS:
            raise DesignError(
                f"{name}.text has {len(self.text)} characters: more than a plate of "
                f"{MAX_DOTS} dots holds"
            )
        d = _preset(self.preset, f"{name}.preset")
        ox, oy = _xy(f"{name}.origin", self.origin)
        try:
            plate = sm.BraillePlate(
                self.text, (ox, oy), sm.SphericalCap(d.base, d.height), d.dot_pitch,
                d.cell_pitch, d.line_pitch,
            )  # fmt: skip
        except sm.ParameterError as err:
            raise DesignError(f"{name}.{err}") from err
        n = len(plate.dots)
        return np.column_stack([plate.dots, np.full(n, d.base), np.full(n, d.height)])


@dataclass(frozen=True)
class DotArray:
    """A graded array: a row per height (along y), a column per base diameter (along x).

    ``origin`` is the first dot's centre (plate mm), ``pitch`` the distance between
    neighbouring centres.

    Parameters
    ----------
    origin : (x, y), mm
        The first dot's centre, plate coordinates.
    diameters : sequence of float, mm
        The base diameters, one per column.
    heights : sequence of float, mm
        The heights, one per row.
    pitch : float, mm
        Between neighbouring centres.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> a = fd.DotArray(origin=(5, 5), diameters=(1.0, 2.0), heights=(0.3, 0.5), pitch=4)
    >>> a.dots("dots[0]").tolist()[:2]
    [[5.0, 5.0, 1.0, 0.3], [9.0, 5.0, 2.0, 0.3]]
    """

    origin: tuple[float, float] = (5.0, 5.0)
    diameters: tuple[float, ...] = (1.0, 1.5, 2.0)
    heights: tuple[float, ...] = (0.3, 0.5, 0.7)
    pitch: float = 4.0

    def dots(self, name: str) -> np.ndarray:
        """Its dots as rows (x, y, base diameter, height); ``name`` for messages.

        Parameters
        ----------
        name : str
            Where it is in the spec (``"dots[0]"``), for messages.

        Returns
        -------
        ndarray of shape (n, 4), mm
            A row per dot: x, y, base diameter, height.
        """
        ox, oy = _xy(f"{name}.origin", self.origin)
        pitch = _pos(f"{name}.pitch", self.pitch)
        ds, hs = (
            _list(f"{name}.{key}", vals)
            for key, vals in (("diameters", self.diameters), ("heights", self.heights))
        )
        if len(ds) * len(hs) > MAX_DOTS:
            raise DesignError(
                f"{name}: {len(ds)} diameters x {len(hs)} heights is more than the "
                f"{MAX_DOTS} dots a plate takes"
            )
        ds = [_pos(f"{name}.diameters[{i}]", v) for i, v in enumerate(ds)]
        hs = [_pos(f"{name}.heights[{i}]", v) for i, v in enumerate(hs)]
        rows = []
        for j, h in enumerate(hs):
            for i, d in enumerate(ds):
                rows.append((ox + i * pitch, oy + j * pitch, d, h))
        return np.array(rows, dtype=float)


def _list(name: str, value) -> list:
    if not (isinstance(value, list | tuple) and value):
        raise DesignError(f"{name}={value!r} must be a list of numbers in mm")
    return list(value)


# -- shapes other than dots: a table per kind, each a registered maker ------------------
@dataclass(frozen=True)
class ShapeKind:
    """A kind of shape a plate spec takes: its TOML table, its keys, and how it is made.

    ``keys``: key -> default (``REQUIRED`` for none); ``make(params)`` turns the
    checked values into strainmodel shapes; ``narrowest(params)`` is the thinnest part
    the printer must lay down (checked against the nozzle), mm. Registered by its
    ``table`` (:func:`register_shape`, :data:`SHAPE_KINDS`), as grooves and bumps are.

    Parameters
    ----------
    table : str
        Its TOML table in a plate spec (``[[table]]``).
    keys : dict
        Key -> default (``REQUIRED`` for none).
    make : callable
        ``make(params)``: the list of strainmodel shapes the checked values make.
    narrowest : callable
        ``narrowest(params)``: the thinnest part to print, mm.
    about : str
        What it is, for messages.

    Examples
    --------
    A square pad, ``[[pads]]`` in a plate spec:

    >>> import fingerdesign as fd, strainmodel as sm
    >>> pad = fd.ShapeKind(
    ...     "pads", {"centre": fd.REQUIRED, "side": fd.REQUIRED, "height": 0.5},
    ...     lambda p: [sm.block(p["centre"], p["side"], p["side"], p["height"])],
    ...     lambda p: p["side"], "a square pad")
    >>> _ = fd.register_shape(pad)
    >>> spec = fd.PlateSpec(shapes=(("pads", {"centre": (20.0, 12.0), "side": 2.0}),))
    >>> [label for label, _ in spec.other_shapes()]
    ['pads[0]']
    >>> del fd.SHAPE_KINDS["pads"]
    """

    table: str
    keys: dict
    make: Callable
    narrowest: Callable
    about: str = ""


REQUIRED = object()  #: a shape key without a default
#: a plate spec's table -> the kind of shape it takes
SHAPE_KINDS = sm.Registry("kind of plate shape", "a plate spec's table", DesignError, "table")


def register_shape(kind: ShapeKind) -> ShapeKind:
    """Add a kind of shape to plate specs (its ``[[table]]``), as the bumps and grooves do.

    Parameters
    ----------
    kind : ShapeKind

    Returns
    -------
    ShapeKind
        ``kind``.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> sorted(fd.SHAPE_KINDS)
    ['hex', 'ridges', 'rings', 'rods', 'steps']
    >>> fd.register_shape(fd.SHAPE_KINDS["hex"]).table
    'hex'
    """
    return SHAPE_KINDS.register(kind)


register_shape(ShapeKind(
    "hex", {"centre": REQUIRED, "across_flats": REQUIRED, "height": REQUIRED, "rotation": 0.0},
    lambda p: [sm.hex_head(p["centre"], p["across_flats"], p["height"], p["rotation"])],
    lambda p: p["across_flats"], "a hexagonal bolt head (flats parallel to x at rotation 0 deg)",
))  # fmt: skip
register_shape(ShapeKind(
    "rings", {"centre": REQUIRED, "outer": REQUIRED, "inner": REQUIRED, "height": REQUIRED},
    lambda p: [sm.Ring(p["centre"], p["outer"], p["inner"], p["height"])],
    lambda p: (p["outer"] - p["inner"]) / 2, "a flat ring (a washer): its wall is the narrowest",
))  # fmt: skip
register_shape(ShapeKind(
    "steps", {"edge": REQUIRED, "height": REQUIRED, "direction": 0.0, "reach": REQUIRED,
              "width": REQUIRED},
    lambda p: [sm.step(p["edge"], p["height"], p["direction"], p["reach"], p["width"])],
    lambda p: min(p["reach"], p["width"]), "a step up past an edge, towards direction (deg)",
))  # fmt: skip
register_shape(ShapeKind(
    "ridges", {"origin": REQUIRED, "count": REQUIRED, "pitch": REQUIRED, "width": REQUIRED,
               "length": REQUIRED, "height": REQUIRED, "rotation": 0.0},
    lambda p: sm.ridges(p["origin"], p["count"], p["pitch"], p["width"], p["length"],
                        p["height"], p["rotation"]),
    lambda p: min(p["width"], p["pitch"] - p["width"] if p["pitch"] > p["width"] else p["width"]),
    "parallel ridges along y at rotation 0 deg (a groove pattern: ridges on its floor)",
))  # fmt: skip
register_shape(ShapeKind(
    "rods", {"centre": REQUIRED, "radius": REQUIRED, "length": REQUIRED, "axis": "y",
             "sink": 0.2},
    lambda p: [sm.Cylinder(p["centre"], p["radius"], p["length"], p["axis"], p["sink"])],
    lambda p: 2 * math.sqrt(max(2 * p["radius"] * p["sink"] - p["sink"] ** 2, 0.0)),
    "a rod lying along x or y, sunk into the plate (its seam must print)",
))  # fmt: skip


def _shape_params(kind: ShapeKind, where: str, given: dict) -> dict:
    """``given`` checked against ``kind``'s keys: numbers, points, the axis."""
    if not isinstance(given, dict):
        raise DesignError(f"{where} must be a table")
    bad = sorted(set(given) - set(kind.keys))
    if bad:
        raise DesignError(f"{where}.{bad[0]} is not a key ({', '.join(kind.keys)})")
    out = {}
    for key, default in kind.keys.items():
        if key not in given and default is REQUIRED:
            raise DesignError(f"{where}.{key} is missing ({kind.about})")
        v = given.get(key, default)
        name = f"{where}.{key}"
        if key in ("centre", "origin", "edge"):
            out[key] = _xy(name, list(v) if isinstance(v, tuple) else v)
        elif key == "axis":
            out[key] = v
        elif key == "count":
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_DOTS:
                raise DesignError(f"{name}={v!r} must be a whole number 1..{MAX_DOTS}")
            out[key] = v
        elif key in ("rotation", "direction"):
            out[key] = _num(name, v, "deg")
        elif key == "sink":
            out[key] = _num(name, v)
        else:
            out[key] = _pos(name, v)
    return out


@dataclass(frozen=True)
class PlateSpec:
    """A test plate: the slab, its features and the printer's nozzle (mm).

    Parameters
    ----------
    name : str
        Names the output files.
    width : float, mm
        Along x.
    length : float, mm
        Along y.
    thickness : float, mm
        The slab's.
    nozzle : float, mm
        The printer's nozzle: a dot's base or a shape's narrowest part narrower than this
        is refused.
    braille : tuple of BrailleText
    arrays : tuple of DotArray
    fiducials : bool
        Three caps in an L at the corners.
    fiducial_diameter, fiducial_height : float, mm
    fiducial_inset : float, mm
        From the edges to the fiducials' centres.
    shapes : tuple of (str, dict)
        Other shapes: (table, params) pairs, a table of :data:`SHAPE_KINDS` each.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> spec = fd.PlateSpec(braille=(fd.BrailleText("ab", origin=(8, 14)),))
    >>> spec.dots().shape, spec.labels()[:1]  # 3 fiducials, 3 dots of braille
    ((6, 4), ['fiducial'])
    """

    name: str = "plate"
    width: float = 40.0  #: along x
    length: float = 25.0  #: along y
    thickness: float = 2.0
    nozzle: float = 0.4  #: a dot's base narrower than this would not print
    braille: tuple[BrailleText, ...] = ()
    arrays: tuple[DotArray, ...] = ()
    fiducials: bool = True
    fiducial_diameter: float = 2.0
    fiducial_height: float = 0.7
    fiducial_inset: float = 2.5  #: from the edges to the fiducials' centres
    #: other shapes: (table, params) pairs, a table of :data:`SHAPE_KINDS` each
    shapes: tuple = ()
    _parts: list = field(default_factory=list, init=False, repr=False, compare=False)
    _shapes: list = field(default_factory=list, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for key in ("width", "length", "thickness", "nozzle"):
            _pos(f"plate.{key}", getattr(self, key))
        check_name(self.name)
        parts = []
        if self.fiducials:
            d = _pos("fiducials.diameter", self.fiducial_diameter)
            h = _pos("fiducials.height", self.fiducial_height)
            e = _pos("fiducials.inset", self.fiducial_inset)
            for x, y in ((e, e), (self.width - e, e), (e, self.length - e)):
                parts.append(("fiducial", "fiducials", np.array([[x, y, d, h]])))
        for i, b in enumerate(self.braille):
            parts.append((f"braille {b.text!r}", f"braille[{i}]", b.dots(f"braille[{i}]")))
        for i, a in enumerate(self.arrays):
            parts.append((f"dot array {i + 1}", f"dots[{i}]", a.dots(f"dots[{i}]")))
        total = sum(len(p[2]) for p in parts)
        if total > MAX_DOTS:
            raise DesignError(f"the plate has {total} dots: more than the {MAX_DOTS} it takes")
        self._parts.extend(parts)
        self._check(parts)
        self._shapes.extend(self._checked_shapes())

    def _checked_shapes(self) -> list:
        """(label, strainmodel shape) of every other shape: made, printable, on the plate.

        Their number is counted from the tables first (a table's ``count``), and bounded,
        before any is made.
        """
        out, count, tables, total = [], {}, [], 0
        for table, given in self.shapes:
            kind = SHAPE_KINDS.get(table)
            if kind is None:
                raise DesignError(f"no kind of shape {table!r} ({', '.join(SHAPE_KINDS)})")
            where = f"{table}[{count.setdefault(table, 0)}]"
            count[table] += 1
            p = _shape_params(kind, where, given)
            total += int(p.get("count", 1))
            if total > MAX_SHAPES:
                raise DesignError(
                    f"{where}: the plate's shapes number {total} with it, more than the "
                    f"{MAX_SHAPES} a plate takes"
                )
            tables.append((kind, where, p))
        for kind, where, p in tables:
            try:
                made = kind.make(p)
            except sm.ParameterError as err:
                raise DesignError(f"{where}: {err}") from err
            if kind.narrowest(p) < self.nozzle:
                raise DesignError(
                    f"{where}: its narrowest part is {_g(kind.narrowest(p))} mm, below the "
                    f"nozzle's width plate.nozzle={_g(self.nozzle)} mm: it would not print"
                )
            for shape in made:
                x0, x1, y0, y1 = shape.bounds
                if x0 < -1e-9 or y0 < -1e-9 or x1 > self.width + 1e-9 or y1 > self.length + 1e-9:
                    raise DesignError(
                        f"{where}: it reaches past the plate's edge (x {_g(x0)}..{_g(x1)}, "
                        f"y {_g(y0)}..{_g(y1)} mm on a {_g(self.width)} x {_g(self.length)} mm "
                        "plate)"
                    )
                out.append((where, shape))
        if out:
            labels = [w for w, _ in out] + [w for _, w, rows in self._parts for _ in rows]
            dots = [sm.Dot((x, y), sm.SphericalCap(d, h)) for x, y, d, h in self.dots()]
            pair = sm.ShapePlate.overlapping([sh for _, sh in out] + dots)
            if pair is not None:
                i, j = pair
                raise DesignError(
                    f"{labels[i]} and {labels[j]} overlap: shapes stand apart on the plate"
                )
        return out

    def _check(self, parts) -> None:
        for _, where, rows in parts:
            for x, y, d, h in rows:
                at = f"a dot at ({_g(x)}, {_g(y)}) mm"
                if d < self.nozzle:
                    raise DesignError(
                        f"{where}: {at} has a base of {_g(d)} mm, below the nozzle's width "
                        f"plate.nozzle={_g(self.nozzle)} mm: it would not print"
                    )
                if h > d / 2:
                    raise DesignError(
                        f"{where}: {at} is {_g(h)} mm tall on a {_g(d)} mm base: a cap taller "
                        "than half its base overhangs"
                    )
                r = d / 2
                if x - r < 0 or y - r < 0 or x + r > self.width or y + r > self.length:
                    raise DesignError(
                        f"{where}: {at} (base {_g(d)} mm) reaches past the plate's edge "
                        f"(plate.width={_g(self.width)} mm, plate.length={_g(self.length)} mm)"
                    )
        rows = np.concatenate([p[2] for p in parts]) if parts else np.zeros((0, 4))
        owner = [p[1] for p in parts for _ in range(len(p[2]))]
        if len(rows) > 1:
            from scipy.spatial import cKDTree

            pairs = cKDTree(rows[:, :2]).query_pairs(rows[:, 2].max())
            for i, j in sorted(pairs):
                gap = math.dist(rows[i, :2], rows[j, :2]) - (rows[i, 2] + rows[j, 2]) / 2
                if gap < 0:
                    where = owner[i] if owner[i] == owner[j] else f"{owner[i]} and {owner[j]}"
                    raise DesignError(
                        f"{where}: the dots at ({_g(rows[i, 0])}, {_g(rows[i, 1])}) and "
                        f"({_g(rows[j, 0])}, {_g(rows[j, 1])}) mm overlap by {_g(-gap)} mm"
                    )

    def dots(self) -> np.ndarray:
        """Every dot as rows (x, y, base diameter, height), plate mm.

        Returns
        -------
        ndarray of shape (n, 4), mm
            Fiducials first, then the braille and the arrays in order.
        """
        return np.concatenate([p[2] for p in self._parts]) if self._parts else np.zeros((0, 4))

    def labels(self) -> list[str]:
        """What each of :meth:`dots` belongs to ("fiducial", "braille 'abc'", ...).

        Returns
        -------
        list of str
            One per row of :meth:`dots`.
        """
        return [p[0] for p in self._parts for _ in range(len(p[2]))]

    def other_shapes(self) -> list:
        """(label, strainmodel shape) of each shape that is not a dot ("hex[0]", ...).

        Returns
        -------
        list of (str, strainmodel shape)
        """
        return list(self._shapes)

    def to_dict(self) -> dict:
        """The plate as printed: its slab and every dot (the ``NAME.plate.json`` table).

        Returns
        -------
        dict
            ``name``, ``plate`` (width, length, thickness), ``units``, ``dots`` (x, y, base,
            height and what each is of) and ``shapes``.
        """
        return {
            "name": self.name,
            "plate": {"width": self.width, "length": self.length, "thickness": self.thickness},
            "units": "mm; x across the width from the left edge, y from the near edge",
            "dots": [
                {"x": x, "y": y, "base": d, "height": h, "of": lab}
                for (x, y, d, h), lab in zip(self.dots().tolist(), self.labels(), strict=True)
            ],
            "shapes": [shape_record(sh) | {"of": lab} for lab, sh in self._shapes],
        }


def _spec_from_dict(data: dict, name: str) -> PlateSpec:
    if not isinstance(data, dict):
        raise DesignError("a plate spec is a TOML table")
    known = {"name", "plate", "braille", "dots", "fiducials", *SHAPE_KINDS}
    extra = sorted(set(data) - known)
    if extra:
        has = ", ".join(sorted(known))
        raise DesignError(f"unknown table {extra[0]!r} (a plate spec has {has})")

    def table(key, value, fields):
        if not isinstance(value, dict):
            raise DesignError(f"{key} must be a table")
        bad = sorted(set(value) - set(fields))
        if bad:
            raise DesignError(f"{key}.{bad[0]} is not a key ({', '.join(fields)})")
        return value

    plate = table("plate", data.get("plate", {}), ("width", "length", "thickness", "nozzle"))
    fid = table("fiducials", data.get("fiducials", {}), ("enabled", "diameter", "height", "inset"))
    braille = data.get("braille", [])
    arrays = data.get("dots", [])
    for key, rows in (("braille", braille), ("dots", arrays)):
        if not isinstance(rows, list):
            raise DesignError(f"{key} must be an array of tables ([[{key}]])")
    texts = tuple(
        BrailleText(**table(f"braille[{i}]", b, ("text", "origin", "preset")))
        for i, b in enumerate(braille)
    )
    grids = tuple(
        DotArray(**table(f"dots[{i}]", a, ("origin", "diameters", "heights", "pitch")))
        for i, a in enumerate(arrays)
    )
    enabled = fid.get("enabled", True)
    if not isinstance(enabled, bool):
        raise DesignError(f"fiducials.enabled={enabled!r} must be true or false")
    kw = {f"fiducial_{k}": fid[k] for k in ("diameter", "height", "inset") if k in fid}
    shapes = []
    for table in SHAPE_KINDS:
        rows = data.get(table, [])
        if not isinstance(rows, list):
            raise DesignError(f"{table} must be an array of tables ([[{table}]])")
        shapes += [(table, row) for row in rows]
    return PlateSpec(
        name=data.get("name", name), **plate, braille=texts, arrays=grids, fiducials=enabled,
        shapes=tuple(shapes), **kw,
    )  # fmt: skip


def load_plate_spec(path) -> PlateSpec:
    """Read a plate spec from a TOML file (docs/plates.md).

    Parameters
    ----------
    path : path-like
        The TOML file; its stem names the plate where it names none.

    Returns
    -------
    PlateSpec

    Examples
    --------
    >>> import fingerdesign as fd
    >>> spec = fd.load_plate_spec(fd.example("plate_abc.toml"))
    >>> spec.name, len(spec.dots())
    ('plate-abc', 16)
    """
    p = Path(path)
    data, _ = read_toml(p, "plate spec")
    try:
        return _spec_from_dict(data, p.stem)
    except (DesignError, TypeError) as err:
        raise DesignError(f"{p.name}: {err}") from err


def build_plate(spec: PlateSpec) -> dict:
    """The plate as build123d solids, ``{"plate": Part}``: the slab and its dots, one solid.

    Its bottom at z = 0, the dots on its top face (z = ``spec.thickness``).

    Parameters
    ----------
    spec : PlateSpec

    Returns
    -------
    dict of str to build123d Part
        ``{"plate": Part}``, mm.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> part = fd.build_plate(fd.PlateSpec(fiducials=False))["plate"]
    >>> round(part.volume, 3), part.is_valid
    (2000.0, True)
    """
    import build123d as bd

    slab = bd.Box(
        spec.width, spec.length, spec.thickness, align=(bd.Align.MIN, bd.Align.MIN, bd.Align.MIN)
    )
    cap = bump_shape_of("round")
    dots = [
        bd.Pos(0, 0, spec.thickness)
        * cap.solid(bd, Bump(diameter=d, height=h, x=x, y=y), downward=False)
        for x, y, d, h in spec.dots()
    ]
    others = [_solid(bd, shape, spec.thickness) for _, shape in spec.other_shapes()]
    solids = dots + others
    part = slab + solids if solids else slab  # one boolean for all of them
    return {"plate": part}


def _solid(bd, shape, top: float):
    """A strainmodel shape as a build123d solid standing on the slab's top at z = ``top``."""
    if isinstance(shape, sm.Prism):
        face = bd.Polygon(*shape.vertices, align=None)
        return bd.Pos(0, 0, top) * bd.extrude(face, amount=shape.height)
    if isinstance(shape, sm.Ring):
        a = (bd.Align.CENTER, bd.Align.CENTER, bd.Align.MIN)
        ring = bd.Cylinder(shape.outer / 2, shape.height, align=a) - bd.Cylinder(
            shape.inner / 2, shape.height, align=a
        )
        return bd.Pos(*shape.centre, top) * ring
    rise = shape.radius - shape.sink  # a rod: its axis this high above the slab's top
    turn = bd.Rot(90, 0, 0) if shape.axis == "y" else bd.Rot(0, 90, 0)
    return bd.Pos(*shape.centre, top + rise) * turn * bd.Cylinder(shape.radius, shape.length)


def export_plate(spec: PlateSpec, out_dir, tolerance: float = 0.01, formats="stl,3mf", protect=()):
    """Build, mesh, check and write the plate, and ``NAME.plate.json`` beside it.

    Returns the manifest (as :func:`export.export_parts`; ``protect``: inputs no output
    may overwrite). The plate prints as it lies, its bottom on the bed.

    Parameters
    ----------
    spec : PlateSpec
    out_dir : path-like
        The directory to write into.
    tolerance : float, mm
        The meshes' chord error.
    formats : str or sequence of str
        Of ``stl``, ``3mf``, ``step`` (a string: comma-separated).
    protect : mapping or sequence of paths
        Inputs no output may overwrite.

    Returns
    -------
    dict
        The manifest.

    Examples
    --------
    >>> import pathlib, tempfile, fingerdesign as fd
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> m = fd.export_plate(fd.load_plate_spec(fd.example("plate_abc.toml")), out, 0.05)
    >>> sorted(p.name for p in out.iterdir())[:3]
    ['plate-abc.3mf', 'plate-abc.manifest.json', 'plate-abc.plate.json']
    """
    import export

    tol, fmts, out = export.check_options(tolerance, formats, out_dir)  # before the build
    table = spec.to_dict()
    manifest = export.export_parts(
        build_plate(spec), out, tolerance=tol, formats=fmts, name=spec.name,
        design={"plate": table["plate"], "dots": len(table["dots"])}, protect=protect,
    )  # fmt: skip
    text = json.dumps(table, indent=1) + "\n"
    export.atomic_write(out / f"{spec.name}.plate.json", text.encode("utf-8"), protect=protect)
    return manifest
