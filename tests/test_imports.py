"""The packages meet through each other's public names only: no module of one package
imports another package's private modules (``rig._record``, ``strainmodel._solver``).
And every third-party package imported is declared in pyproject."""

import ast
import re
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
    package's tests (its strain is a synthetic field); the suite's helpers (tests._*)
    are none of those."""
    bad = []
    for path, line, name in imports(ROOT / "tests" / "rig"):
        if name.split(".")[0] in ("fingerdesign", "build123d", "export") or (
            name.startswith("tests.") and not name.startswith(("tests.rig", "tests._"))
        ):  # (tests._*: the suite's own helpers, CAD-free)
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


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def test_every_package_imported_is_declared():
    """Each third-party module the project's code, tests and benchmarks import comes from a
    distribution pyproject declares (dependencies or the test extras), not from one that
    only another package happens to bring along."""
    import importlib.metadata as md
    import sys
    import tomllib

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    wanted = cfg["dependencies"] + cfg["optional-dependencies"]["test"]
    declared = {_canonical(re.split(r"[<>=!~\[; ]", d, maxsplit=1)[0]) for d in wanted}
    provides = md.packages_distributions()  # top-level module -> distributions

    def distributions(top: str) -> set[str]:
        found = set(provides.get(top, ()))
        if not found:  # a lone extension module (manifold3d) is not mapped: its own name?
            try:
                found = {md.distribution(top).metadata["Name"]}
            except md.PackageNotFoundError:
                pass
        return {_canonical(d) for d in found}

    ours = set(PACKAGES) | {"tests", "benchmarks"}
    missing = set()
    for folder in (*PACKAGES, "tests", "benchmarks", "scripts"):
        for path, line, name in imports(ROOT / folder):
            top = name.split(".")[0]
            if top in ours or top in sys.stdlib_module_names or top.startswith("_"):
                continue
            dists = distributions(top)
            if not dists & declared:
                missing.add(f"{top} ({', '.join(sorted(dists)) or 'not installed'}): {path}:{line}")
    assert not missing, "\n".join(sorted(missing))
