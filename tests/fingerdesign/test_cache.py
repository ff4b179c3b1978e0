"""The section cache: a design's CAD sections and view meshes cut once per geometry and
code, read back without building; every way it can go wrong is a miss, never an error."""

import os
import subprocess
import sys
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

import fingerdesign as fd
from fingerdesign import _cache
from fingerdesign._predict import view_meshes

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def cache(tmp_path, monkeypatch):
    where = tmp_path / "cache"
    monkeypatch.setenv("FINGERDESIGN_CACHE", str(where))
    return where


def predict_in_a_new_process(example: str, out: Path, **env) -> subprocess.CompletedProcess:
    """``fingerdesign predict`` of an example design, in a process of its own, with ``env``."""
    return subprocess.run(
        [sys.executable, "-m", "fingerdesign", "predict", fd.example(example), "--out", str(out)],
        capture_output=True, text=True, env={**os.environ, **env}, cwd=ROOT, timeout=300,
    )  # fmt: skip


def entries(where: Path) -> list[Path]:
    return sorted(where.glob("*.npz")) if where.is_dir() else []


def same_profile(a, b):
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.z, b.z)


def test_a_cached_finger_reads_its_sections_and_meshes_without_building(cache):
    d = fd.Design(name="c1", groove=fd.Groove("rect", 3.0, 2.0))
    first = fd.cached_build(d)
    cut = fd.section(first, 0.5)
    assert first.built and len(entries(cache)) == 1  # a miss: built, cut, kept
    meshes = view_meshes(first)
    assert len(entries(cache)) == 2

    again = fd.cached_build(d)
    same_profile(fd.section(again, 0.5), cut)
    kept = view_meshes(again)
    assert not again.built  # nothing built: both read back
    same_profile(cut, fd.section(fd.build(d), 0.5))  # what the pure build cuts
    assert list(kept) == list(meshes) == list(again.parts)
    for name, mesh in meshes.items():
        np.testing.assert_array_equal(kept[name].vertices, mesh.vertices)
        np.testing.assert_array_equal(kept[name].faces, mesh.faces)
    # its solids when something needs them (an export), built then
    assert again.solids["body"].volume == pytest.approx(fd.build(d).solids["body"].volume)
    assert again.built and again.build_seconds > 0


def test_the_geometry_is_the_key_and_nothing_else(cache):
    d = fd.Design(name="c2", groove=fd.Groove("rect", 3.0, 2.0))
    fd.section(fd.cached_build(d), 0.0)
    # what the CAD does not read (the name, the scan, the tolerances) finds the entry
    other = d.with_(name="renamed", scan={"nx": 3, "pitch": 0.25})
    f = fd.cached_build(other)
    fd.section(f, 0.0)
    assert not f.built and len(entries(cache)) == 1
    # another groove, another y or tolerance: each its own entry, cut afresh
    for finger, y, tol in [
        (fd.cached_build(d.with_(groove={"width": 3.1})), 0.0, 1e-4),
        (fd.cached_build(d), 1.0, 1e-4),
        (fd.cached_build(d), 0.0, 1e-3),
    ]:
        same_profile(fd.section(finger, y, tol), fd.section(fd.build(finger.design), y, tol))
        assert finger.built
    assert len(entries(cache)) == 4


def test_a_damaged_entry_is_cut_again_and_rewritten(cache):
    d = fd.Design(name="c3", groove=fd.Groove("rect", 2.0, 2.0))
    want = fd.section(fd.cached_build(d), 0.0)
    (entry,) = entries(cache)
    for damage in (entry.read_bytes()[:40], b"", b"not an npz"):
        entry.write_bytes(damage)
        f = fd.cached_build(d)
        same_profile(fd.section(f, 0.0), want)
        assert f.built
        with np.load(entry) as kept:
            assert kept["x"].size == want.x.size  # written whole again
    # readable, but not a section: other arrays, other shapes or types, NaN; each a
    # miss, cut again and written over (never an error, never garbage)
    for bad in (
        {"y": np.zeros(3)},
        {"x": want.x[None, :], "z": want.z[None, :]},
        {"x": want.x.astype(str), "z": want.z},
        {"x": np.r_[want.x[:-1], np.nan], "z": want.z},
        {"x": want.x[::-1], "z": want.z},
        {"x": want.x[:1], "z": want.z[:1]},
    ):
        np.savez(entry, **bad)
        f = fd.cached_build(d)
        same_profile(fd.section(f, 0.0), want)
        assert f.built
        with np.load(entry) as kept:
            np.testing.assert_array_equal(kept["x"], want.x)
    assert not list(cache.glob("*.tmp"))  # nothing half-written left


def test_a_damaged_view_mesh_is_meshed_again(cache):
    d = fd.Design(name="c3m", groove=fd.Groove("rect", 2.0, 2.0))
    want = view_meshes(fd.cached_build(d))
    (entry,) = entries(cache)
    good = dict(np.load(entry))
    body_v, body_f = good["body.v"], good["body.f"]
    for change in (
        {"body.f": body_f + body_v.shape[0]},  # faces past the vertices
        {"body.v": np.where(np.arange(body_v.size).reshape(body_v.shape) == 0, np.nan, body_v)},
        {"body.v": body_v.ravel()},
        {"body.f": body_f.astype(float)},
        {"body.v": body_v[:0]},
    ):
        np.savez(entry, **(good | change))
        f = fd.cached_build(d)
        got = view_meshes(f)
        assert f.built
        np.testing.assert_array_equal(got["body"].faces, want["body"].faces)
        np.testing.assert_array_equal(got["body"].vertices, want["body"].vertices)


def test_a_fifo_in_place_of_an_entry_is_a_miss(cache):
    d = fd.Design(name="c3f", groove=fd.Groove("rect", 2.1, 2.0))
    name = _cache.key(d, "section", y=0.0, tolerance=1e-4)
    cache.mkdir(parents=True)
    os.mkfifo(cache / f"{name}.npz")  # read, it would block for ever
    f = fd.cached_build(d)
    same_profile(fd.section(f, 0.0), fd.section(fd.build(d), 0.0))
    assert f.built


def test_a_planted_file_at_the_temporary_name_is_never_written_through(cache, tmp_path):
    d = fd.Design(name="c3s", groove=fd.Groove("rect", 2.3, 2.0))
    name = _cache.key(d, "section", y=0.0, tolerance=1e-4)
    cache.mkdir(parents=True)
    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    for guess in (f"{name}.{os.getpid()}.tmp", f"{name}.tmp"):
        (cache / guess).symlink_to(victim)
    fd.section(fd.cached_build(d), 0.0)
    assert victim.read_text() == "keep" and (cache / f"{name}.npz").is_file()


@pytest.mark.parametrize("setting", ["off", "0", "", "OFF"])
def test_turned_off_nothing_is_kept(tmp_path, monkeypatch, setting):
    monkeypatch.setenv("FINGERDESIGN_CACHE", setting)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert _cache.cache_dir() is None
    d = fd.Design(name="c4", groove=fd.Groove("rect", 2.5, 2.0))
    f = fd.cached_build(d)
    same_profile(fd.section(f, 0.0), fd.section(fd.build(d), 0.0))
    assert not any(tmp_path.rglob("*.npz"))


def test_the_setting_is_read_without_the_spaces_around_it(tmp_path, monkeypatch):
    monkeypatch.setenv("FINGERDESIGN_CACHE", f"  {tmp_path / 'c'}\t")
    assert _cache.cache_dir() == tmp_path / "c"


def test_the_default_place_follows_xdg(tmp_path, monkeypatch):
    monkeypatch.delenv("FINGERDESIGN_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert _cache.cache_dir() == tmp_path / "xdg" / "fingerdesign"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert _cache.cache_dir() == tmp_path / "home" / ".cache" / "fingerdesign"
    # no home at all (no $HOME, no passwd entry): no cache, and no error
    monkeypatch.delenv("HOME")
    monkeypatch.setattr(Path, "home", classmethod(lambda cls: (_ for _ in ()).throw(RuntimeError)))
    assert _cache.cache_dir() is None


def test_a_cache_that_cannot_be_written_is_no_cache_and_says_so_once(tmp_path, monkeypatch):
    blocked = tmp_path / "a-file"
    blocked.write_text("in the way")
    monkeypatch.setenv("FINGERDESIGN_CACHE", str(blocked / "cache"))
    d = fd.Design(name="c5", groove=fd.Groove("rect", 2.2, 2.0))
    with pytest.warns(fd.CacheWarning) as said:
        same_profile(fd.section(fd.cached_build(d), 0.0), fd.section(fd.build(d), 0.0))
        fd.sections(fd.cached_build(d.with_(groove={"width": 2.4})), [0.0, 1.0])  # more writes
    assert len(said) == 1, [str(w.message) for w in said]
    assert f"FINGERDESIGN_CACHE='{blocked / 'cache'}' cannot be written" in str(said[0].message)
    assert blocked.read_text() == "in the way" and list(tmp_path.iterdir()) == [blocked]


def test_the_command_line_says_an_unwritable_cache_in_one_line_and_goes_on(tmp_path):
    blocked = tmp_path / "a-file"
    blocked.write_text("in the way")
    r = predict_in_a_new_process("quickscan.toml", tmp_path / "r.html",
                                 FINGERDESIGN_CACHE=str(blocked / "cache"))  # fmt: skip
    assert r.returncode == 0, r.stderr
    [line] = r.stderr.strip().splitlines()
    assert line.startswith("fingerdesign: warning: FINGERDESIGN_CACHE=") and "off" in line
    assert (tmp_path / "r.html").exists() and r.stdout.startswith("wrote ")


def test_a_shape_from_outside_the_package_is_never_cached(cache):
    """Its code is not in the key: a script that edits it would read stale sections."""
    from fingerdesign.grooves import SHAPES, register
    from fingerdesign.grooves.basic import Rect

    @register
    class Slot(Rect):
        name = "slot-outside"

    try:
        d = fd.Design(name="c6", groove=fd.Groove("slot-outside", 2.0, 2.0))
        assert _cache.key(d, "section", y=0.0, tolerance=1e-4) is None
        f = fd.cached_build(d)
        fd.section(f, 0.0)
        view_meshes(f)
        assert f.built and entries(cache) == []
    finally:
        del SHAPES["slot-outside"]


def test_the_key_follows_the_code(tmp_path, cache, monkeypatch):
    src = tmp_path / "pkg"
    src.mkdir()
    (src / "a.py").write_text("x = 1\n")
    before = _cache.source_hash([src])
    (src / "a.py").write_text("x = 2\n")
    assert _cache.source_hash([src]) != before
    (src / "a.py").write_text("x = 1\n")
    assert _cache.source_hash([src]) == before
    # a key made by other code is another entry: the old one is not read
    d = fd.Design(name="c7", groove=fd.Groove("rect", 2.4, 2.0))
    fd.section(fd.cached_build(d), 0.0)
    monkeypatch.setattr(_cache, "_code", lambda: "other code")
    f = fd.cached_build(d)
    fd.section(f, 0.0)
    assert f.built and len(entries(cache)) == 2


def test_a_shapes_option_cannot_pass_for_one_of_the_grooves_fields(cache, monkeypatch):
    """A shape in the package whose option shares a field's name (``depth``): two
    grooves of different depths are two entries, whatever the option says."""
    from fingerdesign.grooves import SHAPES, Option, register
    from fingerdesign.grooves.basic import Rect

    @register
    class Stepped(Rect):
        name = "stepped-test"
        options: ClassVar = {"depth": Option(1.0, "mm", 0.0, 2.0, "a step's depth")}

    Stepped.__module__ = "fingerdesign.grooves.stepped"  # as if it were the package's
    try:
        a = fd.Design(groove=fd.Groove("stepped-test", 3.0, 2.0, {"depth": 1.0}))
        b = fd.Design(groove=fd.Groove("stepped-test", 3.0, 1.5, {"depth": 1.0}))
        assert a.groove.depth != b.groove.depth
        assert _cache.key(a, "section", y=0.0) != _cache.key(b, "section", y=0.0)
    finally:
        del SHAPES["stepped-test"]


def test_a_cached_finger_is_its_designs_own():
    with pytest.raises(ValueError, match="a cached finger builds its own solids"):
        fd.Finger(fd.Design(groove=fd.Groove("rect", 3.0, 2.0)), {"body": None}, cached=True)


def test_a_finger_given_its_solids_names_them(tmp_path):
    """A finger made of solids (one of them alone) is sectioned and printed as what it has."""
    d = fd.load_design(fd.example("insert16.toml"))
    built = fd.build(d)
    alone = fd.Finger(d, {"body": built.solids["body"]})
    assert alone.parts == ("body",) and alone.membrane_parts == ("body",)
    assert list(alone.print_turns) == ["body"]


def test_one_build_whichever_thread_asks_first(cache):
    from concurrent.futures import ThreadPoolExecutor

    f = fd.cached_build(fd.Design(name="c8", groove=fd.Groove("rect", 2.6, 2.0)))
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda _: f.solids, range(4)))
    assert all(g is got[0] for g in got)


@pytest.mark.parametrize(
    "design",
    [
        fd.Design(groove=fd.Groove("rect", 5.0, 2.0)),
        fd.load_design(fd.example("insert16.toml")),
        fd.load_design(fd.example("bump.toml")),
    ],
    ids=["groove", "insert", "bump"],
)
def test_a_fingers_parts_are_named_before_it_is_built(design):
    lazy = fd.cached_build(design)
    assert lazy.parts == tuple(fd.build(design).solids) and not lazy.built
    assert repr(lazy) == repr(fd.build(design))


def test_a_second_prediction_in_a_new_process_loads_no_cad(cache):
    """The commands' case: a design predicted before is predicted again without
    build123d (two to three seconds of every new process)."""
    code = (
        "import sys, fingerdesign as fd\n"
        "d = fd.load_design(fd.example('quickscan.toml')).with_(scan={'nx': 4, 'ny': 2})\n"
        "p = fd.predict(d)\n"
        "print(round(float(p.peak.strain), 6), 'build123d' in sys.modules)\n"
    )
    env = {**os.environ, "FINGERDESIGN_CACHE": str(cache)}
    runs = [
        subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT
        )
        for _ in range(2)
    ]
    for r in runs:
        assert r.returncode == 0, r.stderr
    (cold, cold_cad), (warm, warm_cad) = (r.stdout.split() for r in runs)
    assert cold == warm and (cold_cad, warm_cad) == ("True", "False")


def test_the_cache_stays_under_its_cap_dropping_what_was_used_longest_ago(cache, monkeypatch):
    """Over FINGERDESIGN_CACHE_MB, a write drops the least recently used entries (a read
    counts as a use) down to three quarters of the cap; a killed writer's temporary file
    goes once it is an hour old, a live one's stays."""
    monkeypatch.setenv("FINGERDESIGN_CACHE_MB", "0.1")  # 100 kB: ten 10-kB entries
    blob = np.zeros(1250)  # 10 kB
    names = [f"{i:064x}" for i in range(11)]  # (entries are named by a hash)
    for i, n in enumerate(names[:9]):
        _cache.store(n, a=blob)
        os.utime(cache / f"{n}.npz", (1e9 + i, 1e9 + i))  # written in this order
    dead, live = cache / f"{names[1]}.123.tmp", cache / f"{names[2]}.456.tmp"
    dead.write_bytes(b"x")
    os.utime(dead, (1e9, 1e9))
    live.write_bytes(b"x")
    theirs = [cache / "notes.npz", cache / "old.tmp"]  # files not the cache's
    for f in theirs:
        f.write_bytes(blob.tobytes())
        os.utime(f, (1e8, 1e8))
    assert len(entries(cache)) == 9 + 1  # under the cap: nothing goes
    assert _cache.load(names[0]) is not None  # the oldest, used now
    _cache.store(names[9], a=blob)  # over: ten entries of 10.3 kB, and the others
    kept = {p.stem for p in entries(cache)} - {"notes"}
    assert sum(p.stat().st_size for p in entries(cache) if p.stem in kept) <= 0.75e5
    assert kept == {names[i] for i in (0, 4, 5, 6, 7, 8, 9)}  # the unused went
    assert all(f.exists() for f in theirs)  # never touched
    assert not dead.exists() and live.exists()
    _cache.store(names[10], a=blob)  # under the cap again: nothing goes
    assert len(entries(cache)) == 8 + 1
    # and the sections still come and go through it
    d = fd.Design(name="cap", groove=fd.Groove("rect", 3.0, 2.0))
    same_profile(fd.section(fd.cached_build(d), 0.0), fd.section(fd.build(d), 0.0))
    assert sum(p.stat().st_size for p in entries(cache) if p.stem != "notes") <= 1e5


def test_a_cap_below_one_entry_keeps_the_last_written_and_writes_seldom_scan(cache, monkeypatch):
    """The entry just written is never what its own write evicts (a cap below a design's
    entries kept nothing before); and the directory is measured when this process's
    count of it reaches the cap or every so many writes, not at each (30 ms at 5000
    entries)."""
    monkeypatch.setenv("FINGERDESIGN_CACHE_MB", "0.005")  # 5 kB: below one entry
    blob = np.zeros(1250)
    for i in range(3):
        _cache.store(f"{i:064x}", a=blob)
        assert [p.stem for p in entries(cache)] == [f"{i:064x}"]
    scans = []
    real = _cache._evict
    monkeypatch.setattr(_cache, "_evict", lambda *a, **k: scans.append(1) or real(*a, **k))
    monkeypatch.setenv("FINGERDESIGN_CACHE_MB", "100")
    for i in range(3, 3 + 2 * _cache._RESCAN):
        _cache.store(f"{i:064x}", a=blob[:10])
    assert len(scans) == 2 and len(entries(cache)) == 1 + 2 * _cache._RESCAN


@pytest.mark.parametrize("setting", ["lots", "0", "-5", "nan", "inf", "1e400"])
def test_a_cap_that_means_nothing_is_said_before_anything_is_cut(cache, monkeypatch, setting):
    monkeypatch.setenv("FINGERDESIGN_CACHE_MB", setting)
    d = fd.Design(name="badcap", groove=fd.Groove("rect", 3.0, 2.0))
    said = f"FINGERDESIGN_CACHE_MB='{setting}': the section cache's cap must be a finite number"
    with pytest.raises(_cache.CacheSettingError, match=said):
        fd.section(fd.cached_build(d), 0.0)
    assert not entries(cache)
    monkeypatch.setenv("FINGERDESIGN_CACHE", "off")  # off: the cap is nothing to it
    fd.section(fd.cached_build(d), 0.0)


def test_the_command_line_says_a_bad_cap_in_one_line(cache, tmp_path):
    env = {"FINGERDESIGN_CACHE": str(cache), "FINGERDESIGN_CACHE_MB": "big"}
    r = predict_in_a_new_process("groove5.toml", tmp_path / "r.html", **env)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "FINGERDESIGN_CACHE_MB='big'" in r.stderr
    assert not (tmp_path / "r.html").exists()
