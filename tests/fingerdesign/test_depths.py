"""The touch depth study (S22b, S22d): the target's primary and its ghost at each depth,
from the library and the command line; bad depths are one clean line."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import fingerdesign as fd
from fingerdesign.cli import main

ROOT = Path(__file__).resolve().parents[2]
INSERT16 = fd.load_design(fd.example("insert16.toml"))


def test_the_recessed_inserts_ghost_stays_while_its_primary_falls():
    """The SI's S22d question on its insert (0.2 mm recessed): the ghost 2 mm off the dot
    is the dot pressed against the insert's outer part, the same at every depth past the
    recess, while the dot in the insert's groove falls: the ratio rises (the SI saw it
    fall; docs/model.md says why the model differs)."""
    s = fd.depth_study(INSERT16, [0.5, 0.4, 0.3])
    np.testing.assert_allclose(s.primary, [0.104, 0.058, 0.028], atol=1e-3)
    np.testing.assert_allclose(s.ghost, 0.0343, atol=5e-4)
    assert np.all(np.abs(s.primary_at) < 0.8 + 0.75)  # over the insert's own groove
    assert np.all((np.abs(s.ghost_at) > 1.8) & (np.abs(s.ghost_at) < 2.2))
    assert (np.diff(s.ratio) > 0).all()
    rows = s.rows()
    assert [r["depth_mm"] for r in rows] == [0.5, 0.4, 0.3]
    assert rows[0]["ghost_over_primary"] == pytest.approx(s.ghost[0] / s.primary[0])


def test_a_flush_insert_and_the_wide_groove_have_no_ghost_a_proud_one_has():
    # flush: only the clearance slots beside the insert (0.1 mm) let the dot in, a little
    flush = fd.depth_study(INSERT16.with_(insert={"recess": 0.0}), [0.5, 0.3])
    assert np.all(flush.primary > 0.02) and np.all(flush.ratio < 2e-3)
    wide = fd.depth_study(fd.load_design(fd.example("groove5.toml")), [0.5])
    assert wide.ghost[0] == 0 and np.isnan(wide.ghost_at[0]) and wide.primary[0] > 0.04
    # proud: the depth counts from where its face meets the dot, so the dot in its groove
    # sees what it sees in a flush insert's; the ghost is the dot beside its edges
    proud = fd.depth_study(INSERT16.with_(insert={"recess": -0.2}), [0.5, 0.3])
    np.testing.assert_allclose(proud.primary, flush.primary, rtol=1e-9)
    assert np.all(proud.ghost > 0.01) and np.all(np.abs(proud.ghost_at) > 2.4)


def test_its_default_depths_span_the_targets_and_bad_ones_are_refused():
    s = fd.depth_study(INSERT16)
    np.testing.assert_allclose(s.depths, np.linspace(*INSERT16.target.depths, 5))
    for bad, match in [
        ([], r"depths: 0 given; give 1 to 100"),
        ([0.3, float("nan")], r"depths\[1\]=nan mm must be a finite touch depth"),
        ([0.0], r"depths\[0\]=0 mm must be"),
        ([11.0], r"depths\[0\]=11 mm must be"),
        ([True], r"depths\[0\]=True must be a number in mm"),
        ("0.3", r"depths='0.3' must be a list"),
        ([0.3] * 101, r"depths: 101 given"),
        ({0.3, 0.5}, r"depths=\{0.3, 0.5\} must be a list"),
    ]:
        with pytest.raises(fd.DesignError, match=match):
            fd.depth_study(INSERT16, bad)
    for bad, match in [
        (["a", "b", "c"], r"must be 3 to 100000 real numbers"),
        ([1j, 0.0, 1.0], r"must be 3 to 100000 real numbers"),
        ([0.0, np.nan, 1.0], r"every one must be a finite number"),
        ([0.0, 2.0, 1.0], r"each above the last"),
        ([[0.0, 1.0, 2.0]], r"in a row"),
    ]:
        with pytest.raises(fd.DesignError, match=match):
            fd.depth_study(INSERT16, [0.5], positions=bad)
    far = fd.depth_study(INSERT16, [0.5], positions=[1e3, 2e3, 3e3]).rows()[0]
    assert far["primary_strain"] == 0 and far["primary_at_mm"] is None
    assert far["ghost_at_mm"] is None and far["ghost_over_primary"] is None
    with pytest.raises(fd.DesignError, match=r"the depth study needs a \[groove\]"):
        fd.depth_study(fd.load_design(fd.example("bump.toml")))


def test_the_command_prints_each_depth_and_json(capsys):
    design = str(ROOT / "examples" / "insert16.toml")
    assert main(["depths", design, "--depths", "0.5,0.3"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("insert16: the target (")
    assert out[1].startswith("  depth 0.5 mm: primary 0.1035 (target at ")
    assert "ghost 0.03434 (at -1.99 mm), 0.332 of the primary" in out[1]
    assert main(["depths", design, "--depths", "0.5", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["design"] == "insert16" and rec["depths"][0]["depth_mm"] == 0.5
    flush = subprocess.run(
        [sys.executable, "-m", "fingerdesign", "depths", str(ROOT / "examples" / "groove5.toml"),
         "--depths", "0.5"],
        capture_output=True, text=True, cwd=ROOT, check=False,
    )  # fmt: skip
    assert flush.returncode == 0 and "no ghost" in flush.stdout


@pytest.mark.parametrize(
    ("depths", "message"),
    [
        ("nan", r"nan mm must be a finite number > 0 and <= 10"),
        ("0", r"0 mm must be a finite number > 0"),
        ("11", r"11 mm must be a finite number > 0 and <= 10"),
        ("0.3,a", r"'a' is not a number \(mm\)"),
        (",".join(["0.3"] * 101), r"101 depths: give at most 100"),
    ],
)
def test_bad_depths_on_the_command_line_are_one_line(capsys, depths, message):
    import re

    design = str(ROOT / "examples" / "insert16.toml")
    assert main(["depths", design, "--depths", depths]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(message, err), err
    assert main(["depths", str(ROOT / "examples" / "bump.toml")]) == 2
    assert "needs a [groove]" in capsys.readouterr().err
