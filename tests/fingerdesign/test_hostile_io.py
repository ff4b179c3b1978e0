"""Hostile input, third round: the commands added lately (surfaces, plates, the search,
jog and probe) keep the promises the others keep (docs/promises.md): nothing an input is
written over, special files and loops refused naming what they are, every file reader's
trouble one line, every count and every numeric flag bounded before the work.

Each finding of the red team that found them is a test here; the classes behind them
(an output inside an input, a path that is not a regular file, a number without a
bound) are checked over every command by walking the command line's own options.
"""

import argparse
import os
import re
import struct
import subprocess
import sys
import time
import zlib

import numpy as np
import pytest

import fingerdesign as fd
import strainmodel as sm
from fingerdesign.cli import _braille_text, build_parser, main
from fingerdesign.cli import _paths as _io
from tests.fingerdesign.test_cli import EXAMPLES

QUICK = str(EXAMPLES / "quickscan.toml")


def one_line(capsys, argv, status=2) -> str:
    assert main([str(a) for a in argv]) == status
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("fingerdesign: error: "), err
    return lines[0]


# -- nothing an input is written over ------------------------------------------------------
@pytest.mark.parametrize(
    ("record", "said"),
    [
        ({"text": 5, "origin": [1, 2]}, "plate record's text=5 must be braille text of 1 to"),
        ({"text": "a" * 100_000, "origin": [0, 0]}, "must be braille text of 1 to 500"),
        ({"text": "abc", "origin": "ab"}, "plate record's origin='ab' must be \\[x, y\\] in mm"),
        ({"text": "abc", "origin": [float("nan"), 0]}, r"origin\[0\]=nan mm must be finite"),
        ({"dots": [[0, 0, 1, 0.3]] * 10_001, "origin": [0, 0]}, "10001 dots, more than a"),
    ],
)
def test_a_plate_record_a_scan_header_holds_is_checked_as_a_design_is(record, said):
    """A header edited or damaged: each value refused by name (a traceback from compare,
    or 100 000 dots computed for minutes)."""
    with pytest.raises(fd.DesignError, match=said):
        fd.plate_of(fd.load_design(QUICK), record)


def test_sim_for_no_time_is_refused_not_run_for_ever(capsys):
    line = one_line(capsys, ["sim", "--seconds", "0"])
    assert "--seconds: 0 s must be a finite number > 0" in line


def test_a_plate_file_a_design_names_is_held_to_the_inputs_policy(capsys, tmp_path):
    """``[scan] plate`` is read as every input is: a FIFO (a hang) or /dev/zero (all the
    memory) is refused by what it is, in one line."""
    fifo = tmp_path / "p.plate.json"
    os.mkfifo(fifo)
    for plate, kind in ((fifo, "a FIFO"), ("/dev/zero", "a character device")):
        design = tmp_path / "d.toml"
        design.write_text(f'[scan]\nplate = "{plate}"\n', encoding="utf-8")
        line = one_line(capsys, ["scan", design, "--dry-run"])
        assert f"plate file '{plate}' is {kind}" in line


def test_a_scan_is_not_recorded_into_files_a_directory_holds_without_a_header(capsys, tmp_path):
    """A directory with events.jsonl or samples.bin but no scan.json is no scan to resume,
    and a fresh scan would append to them (its recording unreadable) or, stopped before
    its header, remove them: refused, the files as they were."""
    for name in ("events.jsonl", "samples.bin"):
        out = tmp_path / name.split(".")[0]
        out.mkdir()
        (out / name).write_bytes(b"precious\n")
        line = one_line(capsys, ["scan", QUICK, "--out", out])
        assert f"holds {name} but no scan.json" in line
        assert [p.name for p in out.iterdir()] == [name]
        assert (out / name).read_bytes() == b"precious\n"


def test_an_output_that_is_a_fifo_is_refused_and_kept(capsys, tmp_path):
    """A device or a FIFO is not replaced by a file: its kind is said, the node stays
    (``--out /dev/null``, run as root, replaced the device with a file). A FIFO here: a
    test must not risk a device."""
    import stat

    import export
    from rig._files import atomic_write

    fifo = tmp_path / "r.html"
    os.mkfifo(fifo)
    line = one_line(capsys, ["predict", QUICK, "--out", fifo])
    assert "is a FIFO (a named pipe), not a regular file" in line
    scan = tmp_path / "scan"
    scan.mkdir()
    os.mkfifo(scan / "scan.json")
    line = one_line(capsys, ["scan", QUICK, "--out", scan])
    assert "scan.json" in line and "not a regular file" in line
    with pytest.raises(export.WriteError, match="is a FIFO"):
        export.atomic_write(fifo, b"x")
    with pytest.raises(OSError, match="is a FIFO"):
        atomic_write(fifo, b"x")
    assert stat.S_ISFIFO(fifo.stat().st_mode) and stat.S_ISFIFO((scan / "scan.json").stat().st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.html", "scan"]


def test_predict_does_not_write_its_report_over_its_surface_or_plate(capsys, tmp_path):
    victim = tmp_path / "victim.npy"
    np.save(victim, np.zeros((10, 10)))
    before = victim.read_bytes()
    line = one_line(capsys, ["predict", QUICK, "--surface", victim, "--surface-pitch", "0.5",
                             "--out", victim])  # fmt: skip
    assert "which writing would destroy" in line and victim.read_bytes() == before
    plate = tmp_path / "p.plate.json"
    assert main(["plate", str(EXAMPLES / "plate_abc.toml"), "--out", str(tmp_path / "pl"),
                 "--formats", "stl"]) == 0  # fmt: skip
    capsys.readouterr()
    made = next((tmp_path / "pl").glob("*.plate.json"))
    plate.write_bytes(made.read_bytes())
    before = plate.read_bytes()
    line = one_line(capsys, ["predict", QUICK, "--plate", plate, "--out", plate])
    assert "which writing would destroy" in line and plate.read_bytes() == before


def test_an_output_inside_an_input_directory_is_not_one_of_its_files(capsys, tmp_path):
    out = tmp_path / "scan"
    d = fd.load_design(QUICK).with_(scan={"nx": 3, "ny": 1})
    fd.scan_design(d, out)
    before = (out / "events.jsonl").read_bytes()
    line = one_line(capsys, ["compare", out, QUICK, "--out", out / "events.jsonl"])
    assert "events.jsonl" in line and (out / "events.jsonl").read_bytes() == before


def test_plate_refuses_to_write_its_set_over_its_own_spec_before_writing_anything(capsys, tmp_path):
    own = tmp_path / "own"
    own.mkdir()
    spec = own / "x.toml"
    spec.write_text('name = "x"\ntext = "ab"\n')
    (own / "x.plate.json").write_text("{}")  # (what the set would overwrite)
    line = one_line(capsys, ["plate", own / "x.plate.json", "--out", own])
    assert "x.plate.json" in line
    assert sorted(p.name for p in own.iterdir()) == ["x.plate.json", "x.toml"]  # nothing new


def test_a_written_file_keeps_its_mode_and_a_read_only_one_is_refused(capsys, tmp_path):
    report = tmp_path / "r.html"
    report.write_text("mine")
    report.chmod(0o640)
    assert main(["predict", QUICK, "--out", str(report)]) == 0
    assert report.stat().st_mode & 0o777 == 0o640 and report.read_text() != "mine"
    capsys.readouterr()
    report.write_text("mine")
    report.chmod(0o444)
    line = one_line(capsys, ["predict", QUICK, "--out", report])
    assert "read-only (mode 0444)" in line and report.read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.html"]  # no temporary left


def test_no_file_a_command_writes_replaces_an_input_whatever_its_name(tmp_path):
    """The guard behind the policy: a directory output's files, named only as they are
    written, are held to it as well (here the design, named as the set's STEP file)."""
    import export

    design = tmp_path / "x.step"
    design.write_text("the design")
    with export.guarding(_io.check_paths([_io.input_path("design file")(str(design))])):
        with pytest.raises(export.WriteError, match=r"it is the design file .*x\.step"):
            export.atomic_write(tmp_path / "." / "x.step", b"a set's file")
    assert design.read_text() == "the design"
    export.atomic_write(design, b"after the command")  # (the guard is the command's only)


def test_a_scan_never_writes_its_own_files_over_an_input(capsys, tmp_path):
    """The scan's files are appended, trimmed and removed without atomic_write: a design
    file where the scan's events.jsonl would go is refused before anything opens."""
    d = tmp_path / "d"
    d.mkdir()
    design = d / "events.jsonl"
    design.write_text((EXAMPLES / "quickscan.toml").read_text())
    line = one_line(capsys, ["scan", design, "--out", d])
    assert "events.jsonl" in line and "which writing would destroy" in line
    assert sorted(p.name for p in d.iterdir()) == ["events.jsonl"]
    assert design.read_text() == (EXAMPLES / "quickscan.toml").read_text()


def test_examples_are_copied_whole_or_not_at_all(capsys, tmp_path):
    (tmp_path / "fingersensor").write_text("a file where the sketch's directory goes")
    (tmp_path / "bump.toml").symlink_to(tmp_path / "nowhere")
    line = one_line(capsys, ["examples", "--to", tmp_path])
    assert "fingersensor" in line and "bump.toml" in line and "nothing was copied" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bump.toml", "fingersensor"]


def test_symbolic_link_loops_are_refused_in_one_line(capsys, tmp_path):
    loop = tmp_path / "loop.html"
    loop.symlink_to(loop)
    assert "cannot be resolved" in one_line(capsys, ["predict", QUICK, "--out", loop])
    loopd = tmp_path / "loopd"
    loopd.symlink_to(loopd)
    line = one_line(capsys, ["plate", EXAMPLES / "plate_abc.toml", "--out", loopd])
    assert "cannot be resolved" in line or "symbolic link that loops" in line


# -- special files, sizes, decoding ------------------------------------------------------------
def test_special_files_are_refused_naming_what_they_are(capsys, tmp_path):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    assert "is a FIFO" in one_line(capsys, ["plate", fifo, "--out", tmp_path / "o"])
    assert "is a character device" in one_line(capsys, ["predict", "/dev/zero", "--out",
                                                         tmp_path / "r.html"])  # fmt: skip
    assert "is a character device" in one_line(capsys, ["jog", "--rig", "/dev/zero",
                                                         "--do", "status"])  # fmt: skip
    line = one_line(capsys, ["predict", QUICK, "--surface", fifo, "--surface-pitch", "0.5",
                             "--out", tmp_path / "r.html"])  # fmt: skip
    assert "is a FIFO" in line and "does not exist" not in line
    line = one_line(capsys, ["predict", QUICK, "--surface", "/dev/zero", "--out",
                             tmp_path / "r.html"])  # fmt: skip
    assert "is a character device" in line


def test_a_rig_file_that_is_not_utf8_is_one_line(capsys, tmp_path):
    bad = tmp_path / "rig.toml"
    bad.write_bytes(b"[rig]\nz_contact = 0.0  # caf\xe9\n")
    line = one_line(capsys, ["scan", QUICK, "--rig", bad, "--dry-run"])
    assert "is not UTF-8 text (byte 0xe9" in line


def test_deeply_nested_toml_is_one_line(capsys, tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    assert "nests arrays or tables" in one_line(capsys, ["predict", deep, "--out",
                                                          tmp_path / "r.html"])  # fmt: skip
    assert "nests arrays or tables" in one_line(capsys, ["scan", QUICK, "--rig", deep,
                                                          "--dry-run"])  # fmt: skip


# -- the fourth red team's: numbers past Python's reading, tables that are values ----------
HUGE = "9" * 5000  # (an integer of more than 4300 digits: int() refuses it, json and tomllib too)
BIG = "1" + "0" * 400  # (10**400: an integer beyond the doubles)


@pytest.mark.parametrize(
    ("rig_text", "says"),
    [
        (f"[rig]\nz_contact = {HUGE}\n", "cannot be read: it holds an integer of more than 4300"),
        (f"[rig]\nz_contact = {BIG}\n", r"rig.z_contact=1000.*0 mm must be a finite number"),
        (f"[rig.limits]\nz_floor = {BIG}\n", r"z_floor=1000.*0 mm must be a finite number"),
        ("rig = 5\n", r"rig file rig.toml: rig must be a table \(\[rig\] and its keys\), not 5"),
        ("rig = [1, 2]\n", r"rig must be a table \(\[rig\] and its keys\), not \[1, 2\]"),
        ('rig = "abc"\n', r"rig must be a table \(\[rig\] and its keys\), not 'abc'"),
    ],
)
def test_a_rig_file_of_numbers_past_reading_or_no_table_is_one_line(capsys, tmp_path, rig_text,
                                                                    says):  # fmt: skip
    """Each a traceback before (Python's ValueError of a 5000-digit integer, an
    OverflowError of 10**400, a TypeError of ``rig = 5``)."""
    f = tmp_path / "rig.toml"
    f.write_text(rig_text)
    line = one_line(capsys, ["scan", QUICK, "--rig", f, "--dry-run"])
    assert re.search(says, line), line
    assert len(line) < 400  # (the number shortened, not echoed whole)


@pytest.mark.parametrize(
    ("old", "new", "says"),
    [
        ("strips = 3", f"strips = {HUGE}", "cannot be read: it holds an integer of more than 4300"),
        ("strips = 3", f"strips = {BIG}", r"membrane.strips=1000.*0 is more than the limit of 64"),
    ],
)
def test_a_design_of_numbers_past_reading_is_one_line(capsys, tmp_path, old, new, says):
    text = (EXAMPLES / "quickscan.toml").read_text()
    assert old in text
    f = tmp_path / "d.toml"
    f.write_text(text.replace(old, new))
    for argv in (["depths", f], ["build", f, "--out", tmp_path / "out"]):
        line = one_line(capsys, argv)
        assert re.search(says, line) and len(line) < 400, line
    assert not (tmp_path / "out").exists()


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A small virtual scan (quickscan, 3 x 2), to be damaged in copies."""
    out = tmp_path_factory.mktemp("rec") / "scan"
    fd.scan_design(fd.load_design(QUICK).with_(scan={"nx": 3, "ny": 2}), out)
    return out


def _damaged(recording, tmp_path, header=None, event=None):
    import json
    import shutil

    rec = tmp_path / "dmg"
    shutil.copytree(recording, rec)
    if header is not None:
        h = json.loads((rec / "scan.json").read_text())
        header(h)
        (rec / "scan.json").write_text(json.dumps(h))
    if event is not None:
        lines = (rec / "events.jsonl").read_text().splitlines()
        lines = [event(line) for line in lines]
        (rec / "events.jsonl").write_text("\n".join(lines) + "\n")
    return rec


def _set_plan(key, value):
    return lambda h: h["plan"].__setitem__(key, value)


def _epoch(value):
    def edit(line):
        return line.replace('"sensor_epoch":', f'"sensor_epoch":{value},"was":', 1)

    return edit


@pytest.mark.parametrize(
    ("header", "event", "says"),
    [
        (
            None,
            lambda line: line.replace('"i":0', f'"i":{HUGE}', 1),
            r"events.jsonl' line \d+: not JSON \(ValueError: it holds an integer of more than 4300",
        ),
        (_set_plan("pitch", 1e308), None, r"pitch=1e\+308 mm must be at most 10000 mm"),
        (_set_plan("origin", [1e308, 1e308]), None, r"origin\[0\]=1e\+308 mm must be within"),
        (
            _set_plan("origin", [9999.5, 0.0]),
            None,
            r"origin\[0\] \+ pitch \* \(nx - 1\)=10000.5 mm must be within \+/-10000 mm",
        ),
        (_set_plan("nx", int(BIG)), None, r"nx=1000.*0 is more than the limit of 10000"),
        (None, _epoch("NaN"), r"session \d+: sensor_epoch=nan must be a time >= 0 s; the file"),
        (None, _epoch('"abc"'), r"session \d+: sensor_epoch='abc' must be a time >= 0 s"),
    ],
)
def test_a_damaged_recording_is_one_line_naming_the_damage(capsys, tmp_path, recording, header,
                                                           event, says):  # fmt: skip
    """process and compare: each a traceback before (a 5000-digit number in an event, a
    plan of pitch 1e308 that matplotlib's axes could not draw), or "holds no complete
    touch" for a session's damaged sensor_epoch."""
    rec = _damaged(recording, tmp_path, header, event)
    before = {p.name: p.read_bytes() for p in rec.iterdir() if p.is_file()}
    for argv in (["process", rec], ["compare", rec, QUICK, "--out", tmp_path / "r.html"]):
        line = one_line(capsys, argv)
        assert re.search(says, line) and len(line) < 400, line
    assert {p.name: p.read_bytes() for p in rec.iterdir() if p.is_file()} == before
    assert not (tmp_path / "r.html").exists()


def test_an_output_under_a_regular_file_is_refused_saying_so(capsys, tmp_path):
    """'[Errno 17] File exists' (compare) and "cannot write 'afile/r.html': File exists"
    (predict, where r.html did not exist) before."""
    (tmp_path / "afile").write_text("")
    for argv in (["predict", QUICK, "--out", tmp_path / "afile" / "r.html"],
                 ["build", QUICK, "--out", tmp_path / "afile" / "sub" / "parts"]):  # fmt: skip
        line = one_line(capsys, argv)
        assert re.search(r"cannot be written: '.*afile' is a regular file, not a directory", line)


def test_an_error_is_one_line_of_at_most_a_thousand_characters(capsys, tmp_path):
    """A file name with a newline in it (the error two lines), a name of 10 000 characters
    (the error a screenful)."""
    text = (EXAMPLES / "quickscan.toml").read_text()
    f = tmp_path / "a\nb.toml"
    f.write_text("\n".join(ln for ln in text.splitlines() if not ln.startswith("name")))
    assert "a\\nb.toml" in one_line(capsys, ["depths", f])
    g = tmp_path / "long.toml"
    g.write_text(text.replace('name = "quickscan"', 'name = "' + "x" * 10_000 + '"'))
    line = one_line(capsys, ["depths", g])
    assert len(line) <= 1000 + len("fingerdesign: error: ") and " ... " in line


def npy_header(shape) -> bytes:
    head = repr({"descr": "<f8", "fortran_order": False, "shape": shape}).encode()
    head += b" " * (-(len(head) + 11) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(head)) + head


def png_header(width: int, height: int) -> bytes:
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    return (b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + chunk
            + struct.pack(">I", zlib.crc32(chunk)))  # fmt: skip


@pytest.mark.parametrize(
    ("name", "data", "says"),
    [
        ("empty.npy", b"", "cannot be read as a height map"),
        ("huge.npy", npy_header((100_000, 100_000)), "10000000000 samples"),
        ("huge.png", png_header(100_000, 100_000), "10000000000 samples"),
    ],
)
def test_a_height_map_file_is_checked_before_it_is_decoded(capsys, tmp_path, name, data, says):
    path = tmp_path / name
    path.write_bytes(data)
    line = one_line(capsys, ["predict", QUICK, "--surface", path, "--surface-pitch", "0.5",
                             "--out", tmp_path / "r.html"])  # fmt: skip
    assert says in line


def test_a_mesh_too_large_is_one_line_without_warnings(capsys, tmp_path):
    import trimesh

    mesh = trimesh.creation.box((1e38, 1e38, 1e38))
    path = tmp_path / "huge.stl"
    mesh.export(path)
    assert "mm" in one_line(capsys, ["predict", QUICK, "--surface", path, "--out",
                                     tmp_path / "r.html"])  # fmt: skip


def test_an_inside_out_mesh_is_the_surface_the_right_way_out_is(tmp_path):
    import trimesh

    base = trimesh.creation.box((20.0, 20.0, 1.0))
    block = trimesh.creation.box((3.0, 3.0, 1.5))
    block.apply_translation((0.0, 0.0, 1.25))  # on the base: its top 1.5 mm above the base's
    plate = trimesh.util.concatenate([base, block])
    right, wrong = tmp_path / "right.stl", tmp_path / "wrong.stl"
    plate.export(right)
    inside_out = plate.copy()
    inside_out.invert()  # every winding reversed
    inside_out.export(wrong)
    a, b = fd.load_surface(right), fd.load_surface(wrong)  # (their corner at 0, 0)
    ra, rb = a.section(10.0, 0.0, 20.0), b.section(10.0, 0.0, 20.0)
    assert float(np.ptp(ra.z)) == pytest.approx(1.5, abs=1e-6)
    assert float(np.ptp(rb.z)) == pytest.approx(1.5, abs=1e-6)


def test_a_masked_height_map_is_refused_naming_its_mask():
    z = np.ma.masked_array(np.zeros((5, 5)), mask=np.eye(5, dtype=bool))
    with pytest.raises(sm.ParameterError, match=r"masked array"):
        sm.HeightMap(z, 0.5)


# -- counts and numbers bounded before the work ---------------------------------------------
def test_shapes_per_plate_are_bounded_before_they_are_built(tmp_path):
    spec = tmp_path / "ridges.toml"
    spec.write_text('name = "r"\n' + '[[ridges]]\norigin = [2.0, 2.0]\nlength = 5.0\n'
                    'width = 0.5\nheight = 0.3\npitch = 1.0\ncount = 10000\n' * 40)  # fmt: skip
    t = time.monotonic()
    with pytest.raises(fd.DesignError, match=r"ridges\[1\]: the plate's shapes number 20000"):
        fd.load_plate_spec(spec)
    assert time.monotonic() - t < 30  # (counted, not made: 400 000 ridges took minutes)


def test_braille_text_is_bounded_as_written(tmp_path):
    spec = tmp_path / "long.toml"
    spec.write_text('name = "long"\n[[braille]]\ntext = "a' + " " * 599 + '"\n')
    with pytest.raises(fd.DesignError, match=r"500 characters"):
        fd.load_plate_spec(spec)


def test_jog_feeds_are_what_the_board_runs(capsys):
    assert main(["jog", "--do", "feed 1e9", "--do", "feed 0.001", "--do", "here 0 0 1",
                 "--do", "feed 100", "--do", "x+1"]) == 2  # fmt: skip
    captured = capsys.readouterr()
    out = captured.out.splitlines()
    assert captured.err == "fingerdesign: error: jog: 2 command(s) refused, the first " \
        "'feed 1e9' (each answered 'refused: ...' above)\n"  # fmt: skip
    assert out[0].startswith("refused: feed=1e+09 mm/min must be in 0.1..")
    assert out[1].startswith("refused: feed=0.001 mm/min must be in 0.1..")
    assert out[-1] == "at x 1.000 y 0.000 z 1.000 mm"


@pytest.mark.parametrize(
    "argv",
    [
        ["process", "DIR", "--sigma", "1e6"],
        ["optimize", str(EXAMPLES / "search_braille.toml"), "--out", "o", "--workers", "1000000"],
        ["probe", "--step", "1e-9"],
        ["monitor", "--seconds", "1e9"],
        ["predict", QUICK, "--out", "r.html", "--plate-origin", "1e308,1e308"],
    ],
    ids=["sigma", "workers", "probe-step", "monitor-seconds", "plate-origin"],
)
def test_numeric_flags_are_bounded(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "must be" in err


def test_every_option_of_every_command_is_declared(capsys):
    """The classes, not the cases: every path option is an input or an output (the policy
    checks it), every number has a finite range."""
    from fingerdesign._design import MAX_TEXT

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    paths = {"design", "out", "rig", "layout", "plate", "surface", "spec", "path", "to"}
    for name, p in sub.choices.items():
        for a in p._actions:
            t = a.type
            if t is None or t is str or a.choices is not None:
                assert a.dest not in paths, (name, a.dest)  # (a path typed as nothing)
                continue
            made = t("x") if getattr(t, "range", None) is None else None
            if isinstance(made, _io.InputPath | _io.OutputPath):
                continue
            # anything else a flag takes is a value in a stated, finite range
            low, high = t.range
            assert np.isfinite(low) and np.isfinite(high), (name, a.dest)
            assert a.dest not in paths, (name, a.dest)
    assert _braille_text.range == (1, MAX_TEXT)


# -- the search's study store ---------------------------------------------------------------
def test_a_scheduler_that_is_not_there_is_refused_before_a_study_is_written(capsys, tmp_path):
    out = tmp_path / "study"
    line = one_line(capsys, ["optimize", EXAMPLES / "search_braille.toml", "--out", out,
                             "--scheduler", "http://x:1"])  # fmt: skip
    assert "--scheduler" in line and not out.exists()  # (not even its directory)


def test_predict_refuses_a_scheduler_it_would_not_use_or_cannot_reach_before_any_work(
    capsys, tmp_path
):
    """At the strips' level nothing runs on Dask: a cluster given is refused, not ignored;
    at the sheet's, one that does not answer is refused before the prediction (as the
    command line names it, --scheduler)."""
    report = tmp_path / "r.html"
    line = one_line(capsys, ["predict", QUICK, "--out", report, "--scheduler", "tcp://x:1"])
    assert "--scheduler 'tcp://x:1'" in line and "sheet level" in line
    assert "tension_ratio = 0" in line
    sheet = tmp_path / "sheet.toml"
    text = (EXAMPLES / "quickscan.toml").read_text(encoding="utf-8")
    sheet.write_text(text.replace("[membrane]", "[membrane]\ntension_ratio = 0.5", 1))
    assert "tension_ratio = 0.5" in sheet.read_text(encoding="utf-8")
    line = one_line(capsys, ["predict", sheet, "--out", report, "--scheduler", "no port"])
    assert "--scheduler 'no port': no Dask scheduler answers there" in line
    assert not report.exists()


def test_a_damaged_study_is_refused_in_one_line(capsys, tmp_path):
    out = tmp_path / "study"
    out.mkdir()
    (out / "study.db").write_bytes(b"this is not a database" * 100)
    line = one_line(capsys, ["optimize", EXAMPLES / "search_braille.toml", "--out", out,
                             "--resume", "--workers", "1"])  # fmt: skip
    assert "study.db" in line


def test_one_study_writer_at_a_time(capsys, tmp_path):
    out = tmp_path / "study"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import rig, sys, time; lock = rig.ScanLock(sys.argv[1], "
         "'study').acquire(); print('locked', flush=True); time.sleep(60)", str(out)],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "locked"
        line = one_line(capsys, ["optimize", EXAMPLES / "search_braille.toml", "--out", out,
                                 "--workers", "1"])  # fmt: skip
        assert "is being written by another study" in line and f"pid {holder.pid}" in line
    finally:
        holder.kill()
        holder.communicate()


# -- held out: the same classes through other doors -------------------------------------------
@pytest.mark.parametrize("text", ["", "   ", "a" * 501], ids=["empty", "blank", "long"])
def test_text_on_the_command_line_is_what_a_design_takes(capsys, text):
    line = one_line(capsys, ["scan", QUICK, "--text", text, "--dry-run"])
    assert "--text" in line


@pytest.mark.parametrize("key", ["dwell", "period"])
@pytest.mark.parametrize("value", ["1e300", "-1", "nan"])
def test_an_enormous_wait_is_refused_before_a_plan_is_made(capsys, tmp_path, key, value):
    lines = (EXAMPLES / "quickscan.toml").read_text().splitlines()
    lines = [ln for ln in lines if not ln.startswith(f"{key} =")]
    at = lines.index("[scan]") + 1
    design = tmp_path / "wait.toml"
    design.write_text("\n".join([*lines[:at], f"{key} = {value}", *lines[at:]]))
    line = one_line(capsys, ["scan", design, "--dry-run"])
    assert f"scan.{key}" in line and " s" in line


def test_the_fits_processes_are_set_in_the_environment_or_refused_by_name(monkeypatch):
    """``$FINGERDESIGN_WORKERS``: how many processes a comparison's fit starts (unset or
    empty: two, or one on a one-core machine); anything but 1 to 64 is refused by name."""
    from fingerdesign._fit import default_workers

    monkeypatch.delenv("FINGERDESIGN_WORKERS", raising=False)
    assert default_workers() == max(1, min(2, os.cpu_count() or 1))
    monkeypatch.setenv("FINGERDESIGN_WORKERS", " ")
    assert default_workers() == max(1, min(2, os.cpu_count() or 1))
    for text, n in (("1", 1), ("3", 3), (" 64 ", 64)):
        monkeypatch.setenv("FINGERDESIGN_WORKERS", text)
        assert default_workers() == n
    for text in ("0", "65", "two", "1.5", "-1", "1e3"):
        monkeypatch.setenv("FINGERDESIGN_WORKERS", text)
        with pytest.raises(fd.DesignError) as err:
            default_workers()
        assert str(err.value) == (
            f"FINGERDESIGN_WORKERS={text!r} must be a whole number of processes, 1 to 64"
        )


@pytest.mark.parametrize("name", ["samples.bin", "events.jsonl", "scan.json"])
def test_a_record_file_that_is_a_directory_is_one_line_naming_it(capsys, tmp_path, recording,
                                                                name):  # fmt: skip
    """process and compare (samples.bin a directory said "[Errno 21] Is a directory")."""
    import shutil

    rec = _damaged(recording, tmp_path)
    (rec / name).unlink()
    (rec / name).mkdir()
    for argv in (["process", rec], ["compare", rec, QUICK, "--out", tmp_path / "r.html"]):
        line = one_line(capsys, argv)
        assert re.search(
            rf"{re.escape(name)}' cannot be read: (it is a directory|Is a direc)", line
        )
        assert "Errno" not in line, line
    shutil.rmtree(rec / name)
    assert not (tmp_path / "r.html").exists()


def test_samples_that_are_a_link_to_nothing_are_refused_not_read_as_none(
    capsys, tmp_path, recording
):
    """(a red team's: a dangling link was read as a recording of no samples)"""
    rec = _damaged(recording, tmp_path)
    (rec / "samples.bin").unlink()
    (rec / "samples.bin").symlink_to(tmp_path / "nowhere.bin")
    line = one_line(capsys, ["process", rec])
    assert "samples.bin' cannot be read: it is a link to nothing" in line, line
