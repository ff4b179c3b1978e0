"""The command line: the main job runs, bad use exits 2 with one line."""

import json
import subprocess
import sys

import pytest

from fingerdesign.cli import main


def test_demo_prints_the_si_scenes(capsys):
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    assert "triangle h=1, b=3h" in out and "8.5539 %" in out
    assert "6.3666 %" in out and "refuses: the feature has vertical walls" in out
    assert "CAD groove5 section, semicircle r=0.7 at x1=1" in out


def test_demo_json_is_machine_readable(capsys):
    assert main(["demo", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    tri = data["checks"][0]
    cad = [c for c in data["checks"] if c["name"].startswith("CAD")]
    assert len(cad) == 3
    for c in cad:
        (res,) = c["results"].values()
        assert abs(res["value"] - c["expected"]) < 1e-5
    assert tri["expected"] == 0.08554
    assert abs(tri["results"]["closed_form"]["value"] - 0.0855388) < 1e-6
    r2 = next(c for c in data["checks"] if c["unit"] == "R^2")
    assert r2["results"]["auto"]["value"] >= 0.999


@pytest.mark.parametrize("argv", [["bogus"], [], ["demo", "--frobnicate"]])
def test_bad_usage_exits_2_without_a_traceback(argv):
    out = subprocess.run(
        [sys.executable, "-m", "fingerdesign", *argv], capture_output=True, text=True, check=False
    )
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert out.stderr.strip().splitlines()[-1].startswith("fingerdesign: error:")


@pytest.mark.parametrize("module", ["fingerdesign", "fingerdesign.cli"])
def test_importing_does_not_load_build123d(module):
    code = f"import sys, {module}; print('build123d' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
