"""The packages meet through each other's public names only: no module of one package
imports another package's private modules (``rig._record``, ``strainmodel._solver``)."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("strainmodel", "export", "rig", "fingerdesign")


def imports(folder: Path):
    """(file, line, module) of every absolute import in the Python files under ``folder``."""
    for path in sorted(folder.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                yield path.relative_to(ROOT), node.lineno, node.module
            elif isinstance(node, ast.Import):
                for a in node.names:
                    yield path.relative_to(ROOT), node.lineno, a.name


def test_no_package_reaches_into_anothers_private_modules():
    bad = []
    for pkg in PACKAGES:
        for path, line, name in imports(ROOT / pkg):
            top, *rest = name.split(".")
            if top in PACKAGES and top != pkg and any(p.startswith("_") for p in rest):
                bad.append(f"{path}:{line} imports {name}")
    assert not bad, "\n".join(bad)


def test_the_rigs_tests_need_no_cad():
    """tests/rig runs with the rig alone: no fingerdesign, no build123d, no other
    package's tests (its strain is a synthetic field)."""
    bad = []
    for path, line, name in imports(ROOT / "tests" / "rig"):
        if name.split(".")[0] in ("fingerdesign", "build123d", "export") or (
            name.startswith("tests.") and not name.startswith("tests.rig")
        ):
            bad.append(f"{path}:{line} imports {name}")
    assert not bad, "\n".join(bad)


def test_every_subpackage_is_installed():
    """pyproject's package list finds each package directory (a registry's modules too)."""
    import tomllib

    from setuptools import find_packages

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    found = set(find_packages(ROOT, **cfg["tool"]["setuptools"]["packages"]["find"]))
    dirs = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for top in PACKAGES
        for p in (ROOT / top).rglob("__init__.py")
    }
    assert found == dirs
