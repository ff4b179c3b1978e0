"""A printed plate's table (``NAME.plate.json``): its dots and shapes, read and written.

What ``fingerdesign plate`` writes beside the meshes and what a design file's
``scan.plate`` names: every dot's centre, base and height, and each other shape as a
row (:func:`shape_record`, :func:`shape_from_row`). Below the designs (which check the table
they name), the plates (which write it) and the plate records (which read it).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import rig
import strainmodel as sm

from ._errors import DesignError
from ._values import _num

__all__ = ["MAX_DOTS", "printed_plate", "shape_from_row", "shape_record"]

MAX_DOTS = 10_000  #: dots on one plate (a plate of braille holds a few hundred)


def _xy(name: str, value) -> tuple[float, float]:
    if not (isinstance(value, list | tuple) and len(value) == 2):
        raise DesignError(f"{name}={value!r} must be [x, y] in mm")
    return (_num(f"{name}[0]", value[0]), _num(f"{name}[1]", value[1]))


def shape_record(shape) -> dict:
    """A strainmodel shape as a plate table's row (JSON; :func:`shape_from_row` reads it back)."""
    if isinstance(shape, sm.Prism):
        return {
            "kind": "prism",
            "vertices": [list(v) for v in shape.vertices],
            "height": shape.height,
        }
    if isinstance(shape, sm.Ring):
        return {"kind": "ring", "centre": list(shape.centre), "outer": shape.outer,
                "inner": shape.inner, "height": shape.height}  # fmt: skip
    if isinstance(shape, sm.Cylinder):
        return {"kind": "rod", "centre": list(shape.centre), "radius": shape.radius,
                "length": shape.length, "axis": shape.axis, "sink": shape.sink}  # fmt: skip
    raise DesignError(f"{shape!r} has no plate-table row")  # pragma: no cover - all are above


def shape_from_row(row: dict, origin=(0.0, 0.0)):
    """The strainmodel shape a plate table's row describes, moved by ``origin`` (mm)."""
    kind = row.get("kind") if isinstance(row, dict) else None
    ox, oy = origin
    if kind == "prism":
        return sm.Prism(tuple((x + ox, y + oy) for x, y in row["vertices"]), row["height"])
    if kind == "ring":
        (x, y) = row["centre"]
        return sm.Ring((x + ox, y + oy), row["outer"], row["inner"], row["height"])
    if kind == "rod":
        (x, y) = row["centre"]
        return sm.Cylinder((x + ox, y + oy), row["radius"], row["length"], row["axis"], row["sink"])
    raise DesignError(f"a plate table's shape {row!r} is not a prism, ring or rod")


def printed_plate(path, origin=(0.0, 0.0)) -> dict:
    """The plate record of a printed plate: its ``NAME.plate.json`` placed at ``origin``.

    ``{"name", "dots": [[x, y, base, height], ...], "origin": [x, y]}``: the dots in
    plate mm, the plate's corner (x = y = 0) at ``origin`` (rig mm). What a scan's
    header keeps, and what :func:`fingerdesign.plate_of` (predictions, the virtual rig,
    the comparison) turns into a strainmodel plate.

    Parameters
    ----------
    path : path-like
        The ``NAME.plate.json``.
    origin : (x, y), mm
        Where the plate's corner is, rig coordinates.

    Returns
    -------
    dict
        The plate record; ``shapes`` too where the plate has any.

    Examples
    --------
    >>> import json, pathlib, tempfile, fingerdesign as fd
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "p.plate.json"
    >>> spec = fd.PlateSpec(braille=(fd.BrailleText("a", origin=(8, 14)),), fiducials=False)
    >>> _ = path.write_text(json.dumps(spec.to_dict()))
    >>> fd.printed_plate(path, origin=(10.0, 0.0))
    {'name': 'plate', 'dots': [[8.0, 14.0, 1.5, 0.7]], 'origin': [10.0, 0.0]}
    """
    p = Path(path)
    text = rig.read_text(p, "plate file", DesignError)  # a regular file, UTF-8, <= 16 MiB
    try:
        table = json.loads(text)
        rows = [[float(d[k]) for k in ("x", "y", "base", "height")] for d in table["dots"]]
        name = str(table.get("name", p.stem))
    except (OSError, UnicodeDecodeError) as err:
        raise DesignError(f"plate file {str(p)!r} cannot be read: {err}") from err
    except (ValueError, KeyError, TypeError, AttributeError, RecursionError) as err:
        raise DesignError(f"plate file {str(p)!r} is not a plate's table ({err!r})") from err
    ox, oy = _xy("origin", list(origin) if isinstance(origin, tuple) else origin)
    if len(rows) > MAX_DOTS:
        raise DesignError(f"plate file {str(p)!r} holds {len(rows)} dots, more than {MAX_DOTS}")
    bad = [r for r in rows if not all(map(math.isfinite, r)) or r[2] <= 0 or r[3] <= 0]
    if bad:
        raise DesignError(
            f"plate file {str(p)!r}: a dot {bad[0]} is not [x, y, base > 0, height > 0] mm"
        )
    record = {"name": name, "dots": rows, "origin": [ox, oy]}
    shapes = table.get("shapes", [])
    if shapes:
        if not isinstance(shapes, list) or len(shapes) > MAX_DOTS:
            raise DesignError(f"plate file {str(p)!r}: its shapes must be a list of rows")
        for row in shapes:
            try:
                shape_from_row(row)
            except (sm.ParameterError, KeyError, TypeError, ValueError) as err:
                raise DesignError(
                    f"plate file {str(p)!r}: a shape {row!r} is not one ({err})"
                ) from err
        record["shapes"] = [
            {k: v for k, v in row.items() if k != "of"} for row in shapes
        ]  # fmt: skip
    return record
