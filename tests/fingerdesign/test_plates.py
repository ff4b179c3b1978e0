"""Test plates: specs checked by field, real solids equal to the analytic dots, files a
slicer takes, and the printed dots read back for predictions."""

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import fingerdesign as fd
import strainmodel as sm

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "plate_abc.toml"


@pytest.fixture(scope="module")
def spec():
    return fd.load_plate_spec(EXAMPLE)


@pytest.fixture(scope="module")
def part(spec):
    return fd.build_plate(spec)["plate"]


def test_the_example_spec_lays_out_its_features(spec):
    labels = spec.labels()
    assert labels.count("fiducial") == 3 and labels.count("braille 'abc'") == 5
    assert labels.count("dot array 1") == 8
    fid = spec.dots()[:3, :2].tolist()
    assert fid == [[2.5, 2.5], [37.5, 2.5], [2.5, 22.5]]  # an L: offset and rotation
    # the braille is strainmodel's own text layout at the preset's pitches
    braille = spec.dots()[3:8, :2]
    assert np.allclose(braille, sm.BraillePlate("abc", (8.0, 18.0)).dots)
    arr = spec.dots()[8:]
    assert sorted(set(arr[:, 2])) == [0.8, 1.0, 1.5, 2.0] and sorted(set(arr[:, 3])) == [0.2, 0.4]


@pytest.mark.parametrize("preset", sorted(fd.PRESETS))
def test_each_preset_is_a_printable_braille(preset):
    d = fd.PRESETS[preset]
    s = fd.PlateSpec(braille=(fd.BrailleText("ab\ncd", origin=(6, 20), preset=preset),))
    dots = s.dots()[3:]
    assert np.all(dots[:, 2] == d.base) and np.all(dots[:, 3] == d.height)
    assert d.height <= d.base / 2 and d.dot_pitch > d.base  # caps, apart
    ys = sorted(set(np.round(dots[:, 1], 9)))
    assert ys[-1] - ys[-2] == pytest.approx(d.dot_pitch)  # within a cell
    assert ys[-1] - ys[0] == pytest.approx(d.line_pitch + d.dot_pitch)  # "d" a line down


def test_the_solid_is_the_slab_and_its_caps(spec, part):
    caps = sum(math.pi * h * (3 * (d / 2) ** 2 + h * h) / 6 for _, _, d, h in spec.dots())
    assert part.is_valid
    assert part.volume == pytest.approx(spec.width * spec.length * spec.thickness + caps, rel=1e-9)
    box = part.bounding_box()
    assert (box.min.Z, box.max.Z) == pytest.approx((0.0, spec.thickness + 0.7))
    assert (box.size.X, box.size.Y) == pytest.approx((spec.width, spec.length))


@pytest.mark.parametrize("y", [18.0, 17.5, 5.0, 9.3, 2.5])
def test_sections_of_the_built_plate_are_the_analytic_caps(spec, part, y):
    """Through dot rows and off their centres: the OCCT section equals the caps."""
    prof = fd.section(part, y, tolerance=1e-4, side="top")  # z negated: a ceiling
    table = spec.to_dict()
    plate = sm.BraillePlate.of_dots(
        [(d["x"], d["y"]) for d in table["dots"]],
        caps=[sm.SphericalCap(d["base"], d["height"]) for d in table["dots"]],
    )
    sec = plate.section(y)
    assert len(sec) > 0
    top = -prof.z - spec.thickness
    inside = (prof.x > 1e-6) & (prof.x < spec.width - 1e-6)
    assert np.abs(top[inside] - sec.height_at(prof.x[inside])).max() < 1e-7  # on the arcs
    # between vertices: the true caps within the chord tolerance of the polyline
    import shapely

    x = np.linspace(0.05, spec.width - 0.05, 4001)
    line = shapely.LineString(np.column_stack([prof.x, top]))
    true = shapely.points(np.column_stack([x, sec.height_at(x)]))
    assert shapely.distance(line, true).max() <= 1.01e-4


def test_the_printed_dots_read_back_as_the_prediction_plate(spec, tmp_path):
    path = tmp_path / "p.plate.json"
    path.write_text(json.dumps(spec.to_dict()))
    plate = fd.load_plate(path, origin=(3.0, -1.0))
    assert np.allclose(plate.dots, spec.dots()[:, :2] + (3.0, -1.0))
    assert [(c.base_diameter, c.height) for c in plate.caps] == [
        (d, h) for d, h in spec.dots()[:, 2:].tolist()
    ]
    # a strip over the braille row sees the caps the solid has
    prof = sm.notch_profile(5.0, margin=4.0)
    img = sm.predict_image(prof, plate, (0.0, 17.0), 0.5, 60, 1, [0.0], clamps=(-4, 9), gauge=5)
    assert img.max() > 0.01


def test_a_broken_plate_file_is_refused(tmp_path):
    path = tmp_path / "p.plate.json"
    path.write_text('{"dots": [{"x": 1}]}')
    with pytest.raises(fd.DesignError, match=r"is not a plate's table"):
        fd.load_plate(path)
    with pytest.raises(fd.DesignError, match=r"plate file '.*missing.json' does not exist"):
        fd.load_plate(tmp_path / "missing.json")
    for dots, message in (
        ([{"x": 1, "y": 2, "base": 1.0, "height": float("nan")}], r"is not \[x, y, base > 0"),
        ([{"x": 1, "y": 2, "base": 1.0, "height": 0.9}], r"its dots are not"),  # overhangs
        ([{"x": 0, "y": 0, "base": 1.0, "height": 0.2}] * 10_001, r"holds 10001 dots"),
    ):
        path.write_text(json.dumps({"name": "p", "dots": dots}))
        with pytest.raises(fd.DesignError, match=message):
            fd.load_plate(path)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            {"plate": {"width": 10.0}},
            r"braille\[0\]: a dot at \(14.2, 18\) mm .* plate's edge",
        ),
        (
            {"dots": [{"origin": [8.0, 18.0], "diameters": [1.0], "heights": [0.3], "pitch": 4}]},
            r"braille\[0\] and dots\[0\]: the dots at \(8, 18\) and \(8, 18\) mm overlap",
        ),
        (
            {"dots": [{"origin": [10, 6], "diameters": [0.3], "heights": [0.1], "pitch": 4}]},
            r"dots\[0\]: a dot at \(10, 6\) mm has a base of 0.3 mm, below .* plate.nozzle=0.4",
        ),
        (
            {"dots": [{"origin": [10, 6], "diameters": [1.0], "heights": [0.6], "pitch": 4}]},
            r"dots\[0\]: .* 0.6 mm tall on a 1 mm base",
        ),
        (
            {"dots": [{"origin": [10, 6], "diameters": [1.0, 1.5], "heights": [0.3], "pitch": 1}]},
            r"dots\[0\]: the dots .* overlap by 0.25 mm",
        ),
        ({"braille": [{"text": "abc", "preset": "paper"}]}, r"braille\[0\].preset='paper'"),
        ({"braille": [{"text": "a€"}]}, r"braille\[0\].text: '€' has no grade-1 braille"),
        ({"braille": [{"text": "a", "origin": [1]}]}, r"braille\[0\].origin=\[1\] must be"),
        ({"plate": {"thickness": -1}}, r"plate.thickness=-1 mm must be > 0"),
        ({"plate": {"depth": 1}}, r"plate.depth is not a key"),
        ({"fiducials": {"inset": 0.5}}, r"fiducials: a dot at \(0.5, 0.5\) mm .* past"),
        ({"extra": {}}, r"unknown table 'extra'"),
        ({"name": "../elsewhere"}, r"name='../elsewhere' must be a plain file name"),
        (
            {"dots": [{"diameters": [1.0] * 200, "heights": [0.2] * 200, "pitch": 4}]},
            r"dots\[0\]: 200 diameters x 200 heights is more than the 10000 dots",
        ),
        ({"braille": [{"text": "a" * 2000}]}, r"braille\[0\].text is 2000 characters, more than"),
        ({"braille": {"text": "a"}}, r"braille must be an array of tables"),
        ({"fiducials": {"enabled": "yes"}}, r"fiducials.enabled='yes' must be true or false"),
    ],
)
def test_bad_specs_are_refused_naming_the_field(tmp_path, edit, message):
    import tomllib

    data = tomllib.loads(EXAMPLE.read_text())
    for key, value in edit.items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key] = {**data[key], **value}
        else:
            data[key] = value
    path = tmp_path / "bad.toml"
    path.write_text(_toml(data))
    with pytest.raises(fd.DesignError, match=message):
        fd.load_plate_spec(path)


def _toml(data: dict) -> str:
    """Just enough TOML for these specs."""

    def val(v):
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(v)

    lines = [f"{k} = {val(v)}" for k, v in data.items() if not isinstance(v, dict | list)]
    for k, v in data.items():
        if isinstance(v, dict):
            lines += [f"[{k}]"] + [f"{a} = {val(b)}" for a, b in v.items()]
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for row in v:
                lines += [f"[[{k}]]"] + [f"{a} = {val(b)}" for a, b in row.items()]
    return "\n".join(lines) + "\n"


def test_the_command_writes_the_plate_and_refuses_a_bad_spec_in_one_line(tmp_path):
    out = tmp_path / "out"
    run = subprocess.run(
        [sys.executable, "-m", "fingerdesign", "plate", str(EXAMPLE), "--out", str(out)],
        capture_output=True, text=True, cwd=ROOT, check=False, timeout=300,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert "16 dots (3 fiducial, 5 braille 'abc', 8 dot array 1)" in run.stdout
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "plate-abc.3mf", "plate-abc.manifest.json", "plate-abc.plate.json", "plate-abc_plate.stl",
    ]  # fmt: skip
    table = json.loads((out / "plate-abc.plate.json").read_text())
    assert len(table["dots"]) == 16 and table["plate"]["width"] == 40.0
    bad = tmp_path / "bad.toml"
    bad.write_text(EXAMPLE.read_text().replace("nozzle = 0.4", "nozzle = 1.2"))
    run = subprocess.run(
        [sys.executable, "-m", "fingerdesign", "plate", str(bad), "--out", str(tmp_path / "b")],
        capture_output=True, text=True, cwd=ROOT, check=False, timeout=300,
    )  # fmt: skip
    assert run.returncode == 2
    assert (
        run.stderr.count("\n") == 1 and "below the nozzle's width plate.nozzle=1.2 mm" in run.stderr
    )
    assert not (tmp_path / "b").exists()  # nothing written


@pytest.mark.debian
@pytest.mark.parametrize("example", ["plate_abc.toml", "plate_shapes.toml"])
def test_the_plate_slices_in_prusaslicer(example, tmp_path):
    assert shutil.which("prusa-slicer"), "scripts/setup installs Debian's prusa-slicer"
    spec = fd.load_plate_spec(ROOT / "examples" / example)
    fd.export_plate(spec, tmp_path, 0.01, "stl")
    gcode = tmp_path / "plate.gcode"
    sl = subprocess.run(
        ["prusa-slicer", "--export-gcode", str(tmp_path / f"{spec.name}_plate.stl"), "--output",
         str(gcode)],
        capture_output=True, text=True, check=False, timeout=180,
    )  # fmt: skip
    assert sl.returncode == 0, sl.stdout + sl.stderr
    assert ";LAYER_CHANGE" in gcode.read_text()


def test_the_docs_table_is_the_spec_and_its_defaults():
    """docs/plates.md lists every key the loader takes, with the dataclasses' defaults."""
    import re

    text = (ROOT / "docs" / "plates.md").read_text().split("## The spec")[1].split("\n## ")[0]
    rows = re.findall(r"^\| `([^|]+)` \|([^|]*)\|", text, flags=re.M)
    listed = {}
    for keys, default in rows:
        table = re.match(r"\[+(\w+)\]+ ", keys)
        prefix = table[1] + "." if table else ""
        for k in re.findall(r"`?(\w+)`?", keys[table.end() if table else 0 :]):
            listed[prefix + k] = default.strip()
    spec, text_, arr = fd.PlateSpec(), fd.BrailleText("a"), fd.DotArray()
    from fingerdesign._plates import REQUIRED, SHAPE_KINDS

    shape_keys = {f"{t}.{k}": v for t, kind in SHAPE_KINDS.items() for k, v in kind.keys.items()}
    assert set(listed) == {
        "name", "plate.width", "plate.length", "plate.thickness", "plate.nozzle",
        "braille.text", "braille.origin", "braille.preset", "dots.origin", "dots.diameters",
        "dots.heights", "dots.pitch", "fiducials.enabled", "fiducials.diameter",
        "fiducials.height", "fiducials.inset", *shape_keys,
    }  # fmt: skip
    for key, default in shape_keys.items():  # each shape kind's keys as registered
        shown = (
            ""
            if default is REQUIRED
            else f'"{default}"'
            if isinstance(default, str)
            else f"{default:g}"
        )
        assert listed[key] == shown, key
    assert listed["name"] == "the file's stem"
    assert listed["plate.width"] == f"{spec.width:g}, {spec.length:g}, {spec.thickness:g}"
    assert listed["plate.nozzle"] == f"{spec.nozzle:g}"
    assert listed["braille.origin"] == f"[{text_.origin[0]:g}, {text_.origin[1]:g}]"
    assert listed["braille.preset"] == f'"{text_.preset}"'
    assert listed["dots.diameters"] == "[" + ", ".join(f"{v:g}" for v in arr.diameters) + "]"
    assert listed["dots.heights"] == "[" + ", ".join(f"{v:g}" for v in arr.heights) + "]"
    assert listed["dots.pitch"] == f"{arr.pitch:g}"
    assert listed["fiducials.diameter"] == f"{spec.fiducial_diameter:g}, {spec.fiducial_height:g}"
    assert listed["fiducials.inset"] == f"{spec.fiducial_inset:g}"


def test_a_printed_plate_is_scanned_and_compared_over_its_own_dots(tmp_path):
    """The virtual rig scans the printed dots; the header keeps them; compare uses them."""
    spec = fd.PlateSpec(
        name="grid", width=12.0, length=10.0, fiducials=False,
        arrays=(fd.DotArray(origin=(3, 3), diameters=(1.2, 1.5), heights=(0.3, 0.5), pitch=3),),
    )  # fmt: skip
    path = tmp_path / "grid.plate.json"
    path.write_text(json.dumps(spec.to_dict()))
    rec = fd.printed_plate(path, origin=(6.5, 2.0))  # dots at x 9.5, 12.5; y 5, 8
    d = fd.load_design(ROOT / "examples" / "quickscan.toml").with_(scan={"nx": 10, "ny": 5})
    out = tmp_path / "scan"
    fd.scan_design(d, out, plate=rec)
    import rig

    assert rig.read_header(out)["plate"] == rec
    _, c, _ = fd.compare_report(out, d, tmp_path / "compare.html")
    assert c.overall > 0.8 and c.fit.correlation > 0.95  # the fit sees what the twin hid
    assert "The printed plate &#x27;grid&#x27; (4 dots" in (tmp_path / "compare.html").read_text()
    ox, oy = c.fit.plate_offset  # the twin's plate lies (0.3, -0.2) mm off
    assert (ox.value, oy.value) == pytest.approx((0.3, -0.2), abs=0.1)
    heights = sorted(round(h.value, 1) for h in c.fit.dot_heights if h.constrained)
    assert heights and set(heights) <= {0.3, 0.4, 0.5}  # each dot its own, within scatter
    pred = fd.predict(d, plate=rec)
    assert pred.text == "grid" and len(pred.plate.dots) == 4
    with pytest.raises(fd.DesignError, match=r"plate 'grid': its dots are not"):
        fd.scan_design(d, tmp_path / "bad", plate={**rec, "dots": [[1, 2, 1.0, 0.9]]})
    assert not (tmp_path / "bad").exists()


def test_the_commands_take_a_printed_plate(spec, tmp_path):
    fd.export_plate(spec, tmp_path / "plate", 0.05, "stl")
    table = tmp_path / "plate" / "plate-abc.plate.json"
    report = tmp_path / "r.html"
    base = [
        sys.executable,
        "-m",
        "fingerdesign",
        "predict",
        str(ROOT / "examples" / "quickscan.toml"),
    ]
    run = subprocess.run(
        [*base, "--out", str(report), "--plate", str(table), "--plate-origin", "0,-13"],
        capture_output=True, text=True, cwd=ROOT, check=False, timeout=300,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert "The printed plate &#x27;plate-abc&#x27; (16 dots" in report.read_text()
    run = subprocess.run(
        [sys.executable, "-m", "fingerdesign", "sim", "--text", "ab", "--plate", str(table)],
        capture_output=True, text=True, cwd=ROOT, check=False, timeout=60,
    )  # fmt: skip
    assert run.returncode == 2 and "not allowed with argument" in run.stderr
    assert run.stderr.count("\n") == 1


def test_a_resume_over_another_plate_is_refused(tmp_path):
    d = fd.load_design(ROOT / "examples" / "quickscan.toml").with_(scan={"nx": 2, "ny": 1})
    out = tmp_path / "scan"
    fd.scan_design(d, out, text="ab")
    rec = {"name": "grid", "dots": [[3.0, 3.0, 1.2, 0.3]], "origin": [6.0, 2.0]}
    with pytest.raises(fd.DesignError, match=r"--resume: the scan in .* of the plate 'ab'"):
        fd.scan_design(d, out, resume=True, plate=rec)
    with pytest.raises(fd.DesignError, match=r"--resume: the scan"):
        fd.scan_design(d, out, resume=True, text="abc")
    assert fd.scan_design(d, out, resume=True)["done_now"] == 0  # the recorded plate: done
    assert fd.scan_design(d, out, resume=True, text="ab")["done_now"] == 0  # the same one


def test_a_design_file_names_its_printed_plate(spec, tmp_path):
    """[scan] plate (relative to the design file): every use takes the printed dots."""
    (tmp_path / "plates").mkdir()
    (tmp_path / "plates" / "abc.plate.json").write_text(json.dumps(spec.to_dict()))
    text = (ROOT / "examples" / "quickscan.toml").read_text()
    assert "[scan]" in text
    path = tmp_path / "finger.toml"
    import re

    text = re.sub(r"(?m)^plate_origin = .*$", "plate_origin = [0, -13]", text)
    path.write_text(text.replace("[scan]", '[scan]\nplate = "plates/abc.plate.json"'))
    d = fd.load_design(path)
    rec = fd.plate_record(d)
    assert rec["name"] == "plate-abc" and rec["origin"] == [0.0, -13.0] and len(rec["dots"]) == 16
    assert fd.plate_record(d, "ab")["text"] == "ab"  # a text given still wins
    pred = fd.predict(d.with_(scan={"nx": 4, "ny": 2}))
    assert pred.printed == rec and pred.text == "plate-abc"
    field = fd.strain_field(d.with_(scan={"nx": 2, "ny": 1}), twin=None)
    assert np.isfinite(field.values).all()
    path.write_text(text.replace("[scan]", '[scan]\nplate = "plates/missing.plate.json"'))
    with pytest.raises(fd.DesignError, match=r"finger.toml: plate file .*missing.plate.json"):
        fd.load_design(path)
