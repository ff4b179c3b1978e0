"""Plate records: what a scan is over, as a scan's header keeps it, and the plate it is.

A record is JSON: a design's braille (``{"text", "origin"}``), a printed plate's own
dots and shapes (``{"name", "dots", "shapes", "origin"}``: :func:`printed_plate`) or a
surface file (``{"surface", "origin", ...}``: :func:`fingerdesign.surface_record`).
:func:`plate_of` turns one into the strainmodel plate that predictions, the virtual rig
and the comparison image. Below all of them; above the design and the plates' tables.
"""

from __future__ import annotations

import numpy as np

import strainmodel as sm

from ._design import Design
from ._errors import DesignError
from ._platetable import MAX_DOTS, _xy, printed_plate, shape_from_row
from ._surfaces import load_surface
from ._values import MAX_TEXT

__all__ = [
    "braille_plate",
    "default_plate_origin",
    "load_plate",
    "plate_of",
    "plate_record",
]


def braille_plate(design: Design, text: str | None = None, origin=None) -> sm.BraillePlate:
    """The braille plate a design's scan is predicted (and simulated) over.

    ``text`` defaults to ``scan.text``; ``origin`` (the first cell's dot 1, mm, machine
    coordinates) to :func:`default_plate_origin`.
    """
    origin = default_plate_origin(design) if origin is None else origin
    text = design.scan.text if text is None else text
    return sm.BraillePlate(text, origin=(float(origin[0]), float(origin[1])))


def plate_record(design: Design, text: str | None = None, origin=None) -> dict:
    """The record of the plate ``design``'s scan is over (what a scan's header keeps).

    Its printed plate (``scan.plate``, its corner at ``origin`` or ``scan.plate_origin``,
    default 0, 0), unless ``text`` is given; else its braille ``text`` (default
    ``scan.text``) from ``origin`` (default :func:`default_plate_origin`).

    Parameters
    ----------
    design : Design
    text : str, optional
        Braille text, instead of a printed plate.
    origin : (x, y), optional, mm
        The braille's first dot 1, or the printed plate's corner, rig coordinates.

    Returns
    -------
    dict
        The record: ``{"text", "origin"}``, or a printed plate's (:func:`printed_plate`).

    Examples
    --------
    >>> import fingerdesign as fd
    >>> fd.plate_record(fd.load_design(fd.example("quickscan.toml")), "ab")
    {'text': 'ab', 'origin': [4.875, 9.6]}
    """
    scan = design.scan
    if text is None and scan.plate is not None:
        corner = origin if origin is not None else (scan.plate_origin or (0.0, 0.0))
        return printed_plate(scan.plate, tuple(corner))
    o = default_plate_origin(design) if origin is None else origin
    return {"text": scan.text if text is None else text, "origin": [float(o[0]), float(o[1])]}


def plate_of(design: Design | None, record: dict) -> sm.BraillePlate:
    """The plate a plate record describes (a scan's header keeps one: JSON).

    ``{"text": str, "origin": [x, y]}``: the design's braille dots spelling ``text``
    from ``origin`` (:func:`braille_plate`); ``{"dots": [[x, y, base, height], ...],
    "origin": [x, y], "name": str}``: a printed plate's own dots (plate mm, each its own
    cap: :func:`fingerdesign.printed_plate`) with its corner at ``origin`` (``design``
    is then not needed).

    Parameters
    ----------
    design : Design or None
        For braille text: its plate's dots.
    record : dict
        The plate record; a surface's (``{"surface", "origin", ...}``) is loaded too.

    Returns
    -------
    strainmodel.BraillePlate, strainmodel.ShapePlate or strainmodel.Surface
        A ``ShapePlate`` where the record has shapes besides its dots; for a surface
        record, the surface its file holds (:func:`load_surface`).

    Examples
    --------
    >>> import fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml"))
    >>> fd.plate_of(d, {"text": "b", "origin": [10.0, 9.0]}).dots.tolist()
    [[10.0, 9.0], [10.0, 6.5]]
    >>> p = fd.plate_of(d, {"dots": [[1, 2, 1.0, 0.3]], "origin": [10, 0], "name": "t"})
    >>> p.dots.tolist(), p.caps[0].height
    ([[11.0, 2.0]], 0.3)
    """
    if not isinstance(record, dict) or "origin" not in record:
        raise DesignError(f"plate={record!r} must be a plate record with an origin")
    # (a scan's header may be edited or damaged: each value is checked as a design's is)
    o = _xy("plate record's origin", record["origin"])
    if "surface" in record:  # a mesh or a height map (fd.surface_record)
        return load_surface(
            record["surface"], tuple(o), record.get("pitch"), record.get("height_scale", 1.0)
        )
    if "dots" not in record:
        text = record.get("text")
        if text is not None and not (isinstance(text, str) and 0 < len(text) <= MAX_TEXT):
            raise DesignError(
                f"plate record's text={text!r:.60} must be braille text of 1 to {MAX_TEXT} "
                "characters"
            )
        return braille_plate(design, text, o)
    if isinstance(record["dots"], list) and len(record["dots"]) > MAX_DOTS:
        raise DesignError(
            f"plate record: {len(record['dots'])} dots, more than a plate holds ({MAX_DOTS})"
        )
    try:
        dots = np.array(record["dots"], dtype=float).reshape(-1, 4)
        ox, oy = (float(v) for v in o)
        caps = [sm.SphericalCap(d, h) for d, h in dots[:, 2:]]
        plate = sm.BraillePlate.of_dots(dots[:, :2] + (ox, oy), caps=caps)
    except (TypeError, ValueError) as err:  # sm.ParameterError is a ValueError
        name = record.get("name", "the plate")
        raise DesignError(f"plate {name!r}: its dots are not [x, y, base, height] ({err})") from err
    if record.get("shapes"):  # hex heads, rings, steps, ridges, rods besides the dots
        name = str(record.get("name", "shapes"))
        try:
            others = [shape_from_row(row, (ox, oy)) for row in record["shapes"]]
            dots_ = [sm.Dot(xy, c) for xy, c in zip(plate.dots, caps, strict=True)]
            plate = sm.ShapePlate(dots_ + others, name)
        except (TypeError, ValueError, KeyError) as err:
            raise DesignError(f"plate {name!r}: its shapes are not a plate's ({err})") from err
    plate.text = str(record.get("name", plate.text))
    return plate


def default_plate_origin(design: Design) -> tuple[float, float]:
    """Where a design's braille starts: its first dot 1 (mm).

    Parameters
    ----------
    design : Design
        Its scan area and ``scan.plate_origin``.

    Returns
    -------
    (float, float), mm
        ``scan.plate_origin``, else 15 % into the scan area in x and 80 % up in y.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> fd.default_plate_origin(fd.Design(scan=fd.Scan(origin=(0.0, 0.0), nx=11, ny=6)))
    (0.75, 2.0)
    """
    scan = design.scan
    if scan.plate_origin is not None:
        return scan.plate_origin
    ox, oy = scan.origin
    w_area, h_area = (scan.nx - 1) * scan.pitch, (scan.ny - 1) * scan.pitch
    return (ox + 0.15 * w_area, oy + 0.8 * h_area)


def load_plate(path, origin=(0.0, 0.0)) -> sm.BraillePlate:
    """The printed plate a ``NAME.plate.json`` describes, as a strainmodel plate.

    Its dots in rig coordinates with the plate's corner (x = y = 0) at ``origin`` (mm),
    each dot its own cap (:func:`printed_plate`, then :func:`fingerdesign.plate_of`).

    Parameters
    ----------
    path : path-like
        The ``NAME.plate.json``.
    origin : (x, y), mm
        Where the plate's corner is, rig coordinates.

    Returns
    -------
    strainmodel.BraillePlate or strainmodel.ShapePlate
        A ``ShapePlate`` where the plate has shapes besides its dots.

    Examples
    --------
    >>> import json, pathlib, tempfile, fingerdesign as fd
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "p.plate.json"
    >>> spec = fd.PlateSpec(braille=(fd.BrailleText("a", origin=(8, 14)),), fiducials=False)
    >>> _ = path.write_text(json.dumps(spec.to_dict()))
    >>> plate = fd.load_plate(path, origin=(10.0, 0.0))
    >>> plate.dots.tolist(), plate.caps[0].height
    ([[18.0, 14.0]], 0.7)
    """
    return plate_of(None, printed_plate(path, origin))
