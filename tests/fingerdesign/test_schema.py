"""docs/schema.md lists every key a design file takes, with its default."""

import dataclasses
import json
import re
from pathlib import Path

import fingerdesign as fd
from fingerdesign import grooves
from fingerdesign._design import _SECTIONS

DOC = Path(__file__).resolve().parents[2] / "docs" / "schema.md"


def documented() -> dict[str, str]:
    rows = re.findall(r"^\| `([a-z_.]+)` \| ([^|]*) \|", DOC.read_text(encoding="utf-8"), re.M)
    return {key: default.strip() for key, default in rows}


def test_every_key_of_a_design_file_is_documented_with_its_default():
    doc = documented()
    tables = {**_SECTIONS, "bump": fd.Bump, "distractor": fd.SurfaceFeature}
    keys = {"name"}
    for table, cls in tables.items():
        for f in dataclasses.fields(cls):
            if f.name == "options":  # the shapes' own keys, below
                continue
            key = f"{table}.{f.name}"
            keys.add(key)
            assert key in doc, f"{key} is not in docs/schema.md"
            default = f.default
            if default is None or default is dataclasses.MISSING:
                continue  # described in words (derived from other keys)
            if hasattr(default, "value"):  # an enum
                default = default.value
            if isinstance(default, tuple):
                default = list(default)
            assert json.loads(doc[key]) == default, f"{key}: {doc[key]} != {default!r}"
    for shape in grooves.SHAPES.values():
        for opt_name, opt in shape.options.items():
            key = f"groove.{opt_name}"
            keys.add(key)
            assert key in doc and float(doc[key]) == opt.default, key
    assert set(doc) == keys, f"documented but not a key: {sorted(set(doc) - keys)}"


def test_the_units_the_report_shows_are_the_documented_ones():
    from fingerdesign._design import UNITS

    rows = re.findall(
        r"^\| `([a-z_.]+)` \| [^|]* \| ([^|]*) \|", DOC.read_text(encoding="utf-8"), re.M
    )
    assert {k: u.strip() for k, u in rows if u.strip()} == UNITS
