"""The package stands alone: its wheel, installed into a new environment and run from a
directory that is not the repository, finds everything its help and its docstrings point
at (the examples, the schema, the sensor's sketch) and runs the main job.

The new environment gets this one's dependencies as a plain path (a ``.pth`` line, so
this environment's editable install of fingerdesign is not seen), and fingerdesign from
the wheel alone.
"""

import shutil
import subprocess
import sys
import sysconfig
import tarfile
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CARRIED = {  # what the package must carry besides its code
    "fingerdesign/examples/groove5.toml",
    "fingerdesign/examples/quickscan.toml",
    "fingerdesign/examples/rig.toml",
    "fingerdesign/schema.md",
    "rig/firmware/fingersensor/fingersensor.ino",
    "rig/firmware/fingersensor/Makefile",
}
SKIP = shutil.ignore_patterns(
    ".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".*_cache", ".hypothesis",
    "fingerdesign-demo", "build-uno",
)  # fmt: skip


def run(argv, cwd, timeout=600):
    res = subprocess.run(
        [str(a) for a in argv], cwd=cwd, capture_output=True, text=True, timeout=timeout,
        env={"PATH": "/usr/bin:/bin", "HOME": str(cwd)},
    )  # fmt: skip
    assert res.returncode == 0, (argv, res.stdout[-2000:], res.stderr[-2000:])
    return res.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(the new environment's python, its fingerdesign command, the built dist directory)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src, dist = tmp / "src", tmp / "dist"
    shutil.copytree(ROOT, src, symlinks=True, ignore=SKIP)  # (a build writes into its tree)
    build = "from setuptools import build_meta as b; b.build_wheel('{0}'); b.build_sdist('{0}')"
    run([sys.executable, "-c", build.format(dist)], cwd=src)
    venv = tmp / "venv"
    run([sys._base_executable, "-m", "venv", "--without-pip", venv], cwd=tmp)
    python = venv / "bin" / "python"
    site = run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp)
    (Path(site.strip()) / "_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    (wheel,) = dist.glob("*.whl")
    run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--no-index",
         "--quiet", "--disable-pip-version-check", wheel], cwd=tmp)  # fmt: skip
    return python, venv / "bin" / "fingerdesign", dist


def test_the_wheel_and_the_sdist_carry_the_examples_the_sketch_and_the_license(installed):
    _, _, dist = installed
    (wheel,) = dist.glob("*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert CARRIED <= names
    assert any(n.endswith(".dist-info/licenses/LICENSE") or n.endswith("/LICENSE") for n in names)
    (sdist,) = dist.glob("*.tar.gz")
    with tarfile.open(sdist) as tar:
        inside = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    assert CARRIED <= inside and "LICENSE" in inside


def test_installed_it_runs_from_anywhere(installed, tmp_path):
    python, fingerdesign, _ = installed
    where = run([python, "-c", "import fingerdesign; print(fingerdesign.__file__)"], tmp_path)
    assert str(ROOT) not in where and "site-packages" in where
    listing = run([fingerdesign, "examples"], tmp_path)
    assert "groove5.toml" in listing and "site-packages" in listing
    # --help names the examples as the command that copies them, and they are there
    helped = " ".join(run([fingerdesign, "predict", "--help"], tmp_path).split())
    assert "groove5.toml (fingerdesign examples --to . copies the examples here)" in helped
    run([fingerdesign, "examples", "--to", "."], tmp_path)
    assert (tmp_path / "groove5.toml").is_file() and (tmp_path / "fingersensor").is_dir()
    said = run([fingerdesign, "predict", "groove5.toml", "--out", "r.html"], tmp_path)
    assert "ghosts of one feature" in said and (tmp_path / "r.html").stat().st_size > 10_000
    # the docstring examples find their files through the package (they failed from /tmp)
    doctests = (
        "import doctest, sys, fingerdesign._examples as e, fingerdesign._predict as p\n"
        "flags = doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS\n"
        "res = [doctest.testmod(m, optionflags=flags) for m in (e, p)]\n"
        "print(res); sys.exit(sum(r.failed for r in res) or not all(r.attempted for r in res))"
    )
    run([python, "-c", doctests], tmp_path)


def test_installed_the_first_command_runs_the_main_job(installed, tmp_path):
    _, fingerdesign, _ = installed
    said = run([fingerdesign, "demo", "--out", "demo"], tmp_path)
    assert "measured vs predicted: correlation" in said
    assert (tmp_path / "demo" / "report.html").is_file()
