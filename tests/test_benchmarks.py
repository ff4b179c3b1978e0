"""The benchmarks that reach into private code still run (a smoke run each, into a
temporary directory): the suite does not time anything, but a benchmark that no longer
runs cannot reproduce the README's figures. (The others use the public API only, and
take minutes between them.)"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    ("script", "args", "name"),
    [
        ("bench_dense.py", [], "dense"),
        ("bench_rig.py", [], "rig"),
        ("bench_two_sided.py", ["--quick"], "two_sided"),
        ("bench_simtime.py", ["--quick"], "simtime"),
    ],
)
def test_a_benchmark_on_private_code_runs_and_writes_its_figures(tmp_path, script, args, name):
    env = {**os.environ, "FINGERDESIGN_BENCH_OUT": str(tmp_path)}
    run = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), *args],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    result = json.loads((tmp_path / f"{name}.json").read_text())
    assert result["environment"] and (tmp_path / f"{name}.png").stat().st_size > 1000
