"""Hostile and careless input: every design file is a design or one clean error; no
command writes over its inputs or outside --out; bounds hold before any work."""

import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fingerdesign as fd
import rig
from fingerdesign.cli import main
from tests.fingerdesign.test_cli import EXAMPLES

# -- fuzzing design files --------------------------------------------------------------
KEYS = {
    "finger": ["width", "length", "height", "edge_radius", "mount_hole_diameter"],
    "groove": ["shape", "width", "depth", "angle"],
    "insert": ["groove_width", "clearance", "recess", "groove_depth"],
    "membrane": ["strips", "strip_pitch", "strip_width", "gauge_factor", "thickness"],
    "scan": ["kind", "origin", "pitch", "nx", "ny", "touch_depth", "text", "compliance"],
    "bump": ["kind", "diameter", "height", "x", "y"],
}
scalars = st.one_of(
    st.integers(-(10**12), 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from(
        ["rect", "v", "round", "dovetail", "discrete", "continuous", "bump", "divot", "../x"]
    ),
)
values = st.one_of(scalars, st.lists(scalars, max_size=3))


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string is a JSON string
    return "[" + ", ".join(toml_value(e) for e in v) + "]"


@st.composite
def design_files(draw) -> str:
    lines = []
    if draw(st.booleans()):
        lines.append(f"name = {toml_value(draw(values))}")
    for table in draw(st.lists(st.sampled_from([*KEYS, "nonsense"]), unique=True, max_size=4)):
        lines.append(f"[{table}]")
        keys = [*KEYS.get(table, ["what"]), "unknown_key"]
        for key in draw(st.lists(st.sampled_from(keys), unique=True, max_size=4)):
            lines.append(f"{key} = {toml_value(draw(values))}")
    return "\n".join(lines) + "\n"


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=design_files())
def test_a_design_file_is_a_design_or_one_clean_error(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("d") / "fuzz.toml"
    path.write_text(text, encoding="utf-8")
    try:
        design = fd.load_design(path)
    except fd.DesignError as err:
        msg = str(err)
        assert msg and "\n" not in msg and "Traceback" not in msg
        return
    assert isinstance(design, fd.Design)
    try:  # what a valid design implies is bounded and checked too
        rig.preflight(fd.plan_for(design, rig.RigSetup()), rig.RigSetup())
    except rig.PlanError:
        pass


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (b"\xff\xfe[\x00f\x00", "is not UTF-8 text (byte 0xff at offset 0)"),  # UTF-16
        (b"name = 'a'\n\x00\x01", "is not text (it holds NUL bytes)"),
        (b'name = "../escaped"\n', "name='../escaped' must be a plain file name"),
        (b'name = "/any/dir/x"\n', "name='/any/dir/x' must be a plain file name"),
        (b"name = [1, 2]\n", "name=[1, 2] must be a plain file name"),
        (b"[groove]\nwidth = 1e-9\ndepth = 2.0\n", "groove.width=1e-09 mm must lie in 0.01..1000"),
        (b"[scan]\nnx = 1000000000\n", "scan.nx=1000000000 is more than the limit of 10000"),
        (b"[scan]\npitch = 1e-12\n", "scan.pitch=1e-12 mm must lie in 0.01..1000 mm"),
        (b"[finger]\nwidth = true\n", "finger.width=True must be a number in mm"),
    ],
)
def test_bad_design_files_are_named(tmp_path, capsys, data, message):
    path = tmp_path / "bad.toml"
    path.write_bytes(data)
    assert main(["build", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists() and not list(tmp_path.parent.glob("escaped*"))


# -- outputs never over inputs, never outside --out ------------------------------------
def test_predict_refuses_to_overwrite_its_design(tmp_path, capsys):
    design = tmp_path / "v.toml"
    design.write_text((EXAMPLES / "groove5.toml").read_text())
    before = design.read_bytes()
    for out in (design, tmp_path / "." / "v.toml"):
        assert main(["predict", str(design), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "is the design file" in err and "which writing would destroy" in err
    link = tmp_path / "report.html"
    link.symlink_to(design)
    assert main(["predict", str(design), "--out", str(link)]) == 2
    assert "is the design file" in capsys.readouterr().err
    assert design.read_bytes() == before


def test_compare_refuses_to_overwrite_its_inputs(tmp_path, capsys):
    daq = tmp_path / "scan.csv"
    daq.write_text("t,a\n0,1\n")
    design = EXAMPLES / "groove5.toml"
    assert main(["compare", str(daq), str(design), "--out", str(daq)]) == 2
    assert f"is the recording '{daq}'" in capsys.readouterr().err
    assert daq.read_text() == "t,a\n0,1\n"


def test_build_writes_its_set_all_or_nothing(tmp_path):
    """A rebuild leaves the old complete set or the new one; leftovers of a run that
    was killed (a staging directory, temporary files) are cleaned by the next."""
    import export

    out = tmp_path / "out"
    assert (
        main(["build", str(EXAMPLES / "groove5.toml"), "--out", str(out), "--formats", "stl"]) == 0
    )
    manifest = json.loads((out / "groove5.manifest.json").read_text())
    # what a kill mid-rebuild leaves behind
    (out / ".groove5.manifest.json.abc.staging").mkdir()
    (out / ".groove5.manifest.json.abc.staging" / "groove5_body.stl").write_bytes(b"half")
    (out / ".groove5_body.stl.xyz.part").write_bytes(b"torn")
    (out / "mine.txt").write_text("the user's own file")
    assert (
        main(["build", str(EXAMPLES / "groove5.toml"), "--out", str(out), "--formats", "stl"]) == 0
    )
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["mine.txt", "groove5.manifest.json"] + [
        e["files"]["stl"]["file"] for e in manifest["parts"].values()
    ])  # fmt: skip
    new = json.loads((out / "groove5.manifest.json").read_text())
    for rec in new["parts"].values():  # the manifest vouches for every file beside it
        f = rec["files"]["stl"]
        assert export._writers.sha256((out / f["file"]).read_bytes()) == f["sha256"]
    with pytest.raises(export.ExportParameterError, match=r"outside"):
        export.write_set(out, {"../x.stl": b"", "m.json": b""}, "m.json")
    assert not (tmp_path / "x.stl").exists()


def test_an_output_directory_that_is_a_file_is_named(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["scan", str(EXAMPLES / "quickscan.toml"), "--out", str(f)]) == 2
    assert f"--out '{f}' is a regular file, not a directory" in capsys.readouterr().err
    assert f.read_text() == "x"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["scan", "Q", "--out", "s", "--plate-origin", "nan,nan"],
         "argument --plate-origin: 'nan,nan' is not X,Y in mm (finite numbers)"),
        (["scan", "Q", "--out", "s", "--speedup", "0"],
         "argument --speedup: 0 simulated s per real s must be a finite number > 0 and <= 100"),
        (["scan", "Q", "--out", "s", "--speedup", "200"], "must be a finite number > 0 and <= 100"),
        (["sim", "--seconds", "-1"], "argument --seconds: -1 s must be a finite number > 0"),
        (["sim", "--seconds", "inf"], "argument --seconds: inf s must be a finite number > 0"),
        (["predict", "Q", "--out", "r.html", "--unknown"], "unrecognized arguments: --unknown"),
        (["build"], "the following arguments are required: design"),
    ],
)  # fmt: skip
def test_bad_flags_are_one_line_and_status_2(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    argv = [str(EXAMPLES / "quickscan.toml") if a == "Q" else a for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("fingerdesign: error: ") and err.count("\n") == 1, err
    assert message in err
    assert list(tmp_path.iterdir()) == []  # nothing written


@pytest.mark.parametrize(
    ("row", "message"),
    [
        ("0.004,0,0,0", r"sample 3 \(t=.* s, volts 0, 0, 0\) must be finite, the volts strictly"),
        ("0.004,2.5,nan,2.5", r"sample 3 \(t=.* s, volts 2.5, nan, 2.5\) must be finite"),
        ("0.004,2.5,5,2.5", r"sample 3 .* strictly between 0 and 5 V \(at a rail"),
        ("nan,2.5,2.5,2.5", r"sample 3 \(t=nan s"),
    ],
)
def test_daq_volts_are_checked_row_by_row(tmp_path, row, message):
    path = tmp_path / "scan.csv"
    good = "\n".join(f"{k * 0.002:g},2.5,2.5,2.5" for k in range(40))
    rows = good.split("\n")
    rows[2] = row
    path.write_text("t,v1,v2,v3\n" + "\n".join(rows) + "\n")
    lay = rig.DAQLayout(nx=2, ny=1, period=10, skip=0, offset=10)
    with pytest.raises(rig.DAQError, match=r"^scan.csv: " + message):
        rig.process_daq(path, lay)


def test_a_bug_is_not_passed_off_as_a_users_error(tmp_path, monkeypatch):
    """Only the packages' own errors (and the file system's) become one line and status
    2; a plain ValueError from a bug keeps its traceback."""
    import fingerdesign.cli as cli

    def broken(args):
        raise ValueError("operands could not be broadcast together")

    monkeypatch.setattr(cli, "cmd_predict", broken)
    with pytest.raises(ValueError, match="operands could not be broadcast"):
        cli.main(["predict", str(EXAMPLES / "groove5.toml"), "--out", str(tmp_path / "r.html")])
