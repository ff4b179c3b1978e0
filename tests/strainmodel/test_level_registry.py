"""Membrane levels as a registry: one module each, asked the same questions."""

import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import strainmodel as sm
from strainmodel.levels import LEVELS, MembraneLevel

ROOT = Path(sm.__file__).parent


def test_each_level_is_a_module_and_a_member_in_rank_order():
    assert list(LEVELS) == ["taut", "thick", "elastic", "sheet"]
    assert [lv.value for lv in sm.Level] == ["auto", *LEVELS]
    for name, model in LEVELS.items():
        assert isinstance(model, MembraneLevel) and sm.Level(name).model is model
        assert (ROOT / "levels" / f"{name}.py").is_file()
    with pytest.raises(ValueError, match="no rank"):
        _ = sm.Level.AUTO.rank


@pytest.mark.parametrize(
    ("t", "eps0", "level"), [(0.0, 0.0, "taut"), (0.3, 0.0, "thick"), (0.3, 0.03, "elastic")]
)
def test_auto_is_the_highest_usable_level(t, eps0, level):
    notch, dot = sm.notch_profile(5.0), sm.Plate([(sm.Semicircle(0.7), 0.0)])
    sw = sm.sweep(notch, dot, [-1.0], clamps=(0, 5), gauge=5, thickness=t, pretension=eps0)
    assert sw.levels.tolist() == [level]


NEW_LEVEL = '''
"""A toy level for the test: the taut answer's elongation doubled, where asked."""

import dataclasses

from . import MembraneLevel, register


@register
class Doubled(MembraneLevel):
    name = "doubled"
    rank = 3
    answers_as = "taut"
    needs = "pretension > 1"
    refines = True

    def usable(self, thickness, pretension):
        return pretension > 1.0

    def refine(self, scene, shifts, placed, length, bound, methods, levels, turning, rest):
        length[:] = rest + 2.0 * (length - rest)
        levels[:] = self.name

    def solve_one(self, scene, u):
        from .. import Level, Method

        sol = scene.solve_one(u, Method.AUTO)
        dl = 2.0 * sol.elongation
        new = {"length": sol.rest_length + dl, "elongation": dl, "strain": dl / sol.gauge}
        return dataclasses.replace(sol, **new, level=Level(self.name))
'''

SCRIPT = """
import strainmodel as sm
notch, dot = sm.notch_profile(5.0), sm.Plate([(sm.Semicircle(0.7), 0.0)])
kw = dict(clamps=(0, 5), gauge=5)
plain = sm.solve(notch, dot, -1.0, **kw).strain
new = sm.solve(notch, dot, -1.0, pretension=2.0, **kw)
print(sm.Level.DOUBLED.rank, new.level.value, round(new.strain / plain, 9))
try:
    sm.solve(notch, dot, -1.0, level="doubled", **kw)
except sm.ParameterError as err:
    print(err)
"""


def test_a_new_level_is_one_new_module(tmp_path):
    """A copy of the package with one module added: the enum, auto and errors know it."""
    shutil.copytree(ROOT, tmp_path / "strainmodel", ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / "strainmodel" / "levels" / "doubled.py").write_text(textwrap.dedent(NEW_LEVEL))
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
        env={"PYTHONPATH": str(tmp_path), "PATH": ""},
    ).stdout.splitlines()
    assert out == [
        "3 doubled 2.0",
        "level='doubled' needs pretension > 1 (thickness=0 mm, pretension=0)",
    ]


def test_the_levels_own_their_corridor():
    """Only the thick levels offset the geometry; a new surface is offset again."""
    from strainmodel.solver._scene import _Scene

    notch, dot = sm.notch_profile(5.0), sm.Plate([(sm.Semicircle(0.7), 0.0)])
    args = (notch, dot, (0, 5), 5, None, "auto", 1e-6, None)
    taut = _Scene.build(*args)
    thick = _Scene.build(*args, None, 0.3)
    assert taut.offset == 0 and taut.finger is notch
    assert thick.offset == pytest.approx(0.15)
    assert thick.surface.features[0].circle[1] == pytest.approx(0.85)  # r + t/2
    other = thick.with_surface(sm.Plate([(sm.Semicircle(0.5), 0.0)]))
    assert other.surface.features[0].circle[1] == pytest.approx(0.65)
    assert np.isclose(other.rest_length, thick.rest_length)


def test_the_sheet_is_a_level_of_images_not_of_sections():
    """``Level.SHEET`` is registered as the others are; it answers images, and names why not
    a section (which has no y: the sheet there is the strips)."""
    assert [name for name, m in LEVELS.items() if m.images] == ["sheet"]
    notch, dot = sm.notch_profile(5.0), sm.Plate([(sm.Semicircle(0.7), 0.0)])
    with pytest.raises(sm.ParameterError, match="level='sheet' needs a finger's footprint"):
        sm.solve(notch, dot, -1.0, clamps=(0, 5), gauge=5, level=sm.Level.SHEET)
    with pytest.raises(sm.ParameterError, match=r"tension_ratio=2000 \(T_y / T_x\)"):
        sm.MembraneParameters(tension_ratio=2000.0)
    groove = sm.notch_profile(5.0, margin=4.5)
    fp = sm.Footprint.uniform(groove, 8.0)
    plate, place = sm.BraillePlate("a"), sm.FixedHeight(0.2)
    scan = (groove, plate, (-3.0, 0.0), 0.5, 2, 1, [0.0, 2.0])
    kw = dict(strip_width=1.0, footprint=fp, placement=place, tension_ratio=1.0, tolerance=1e-3)
    by_enum = sm.predict_image(*scan, level=sm.Level.SHEET, **kw)
    by_name = sm.predict_image(*scan, level="sheet", **kw)
    direct, _, solved = sm.sheet_image(
        fp, plate, (-3.0, 0.0), 0.5, 2, 1, [0.0, 2.0], 1.0, tension_ratio=1.0,
        placement=place, tolerance=1e-3,
    )  # fmt: skip
    assert solved.all() and np.array_equal(by_enum, direct) and np.array_equal(by_name, direct)
    strips = sm.predict_image(*scan, strip_width=1.0, footprint=fp, placement=place)
    assert not np.allclose(direct, strips, atol=1e-4)  # (the sheet is not the strips here)
