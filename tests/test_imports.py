"""The packages meet through each other's public names only: no module of one package
imports another package's private modules (``rig.scan._record``, ``strainmodel.solver._scene``);
inside a package the modules stand in layers, without an import circle. And every
third-party package imported is declared in pyproject."""

import ast
import re
from pathlib import Path

import pytest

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


def cli_private_uses(paths) -> list:
    """Where the files ``paths`` (the CLI's) use a private name of the packages.

    An import of a private module (``import rig.scan._record``, ``from rig import _plans``,
    ``from .. import _design``) or of a name not in the package's ``__all__``, and an
    attribute with a private name on anything reached from a package (``rig._x``,
    ``sm.solver._scene``); the CLI's own modules (``from . import``) are its own.
    """
    import importlib

    def public(pkg: str, name: str) -> bool:
        mod = importlib.import_module(pkg)
        return not name.startswith("_") or name in getattr(mod, "__all__", ())

    bad = []
    for path in paths:
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        aliases = set()  # local names bound to a package or one of its modules
        for node in ast.walk(tree):
            where = f"{path.name}:{getattr(node, 'lineno', 0)}"
            if isinstance(node, ast.Import):
                for a in node.names:
                    parts = a.name.split(".")
                    if parts[0] in PACKAGES:
                        aliases.add(a.asname or parts[0])
                        if any(p.startswith("_") for p in parts[1:]):
                            bad.append(f"{where} imports {a.name}")
            elif isinstance(node, ast.ImportFrom) and node.level != 1:
                mod = "fingerdesign" + (f".{node.module}" if node.module else "")
                mod = mod if node.level == 2 else node.module or ""
                parts = mod.split(".")
                if parts[0] not in PACKAGES:
                    continue
                if any(p.startswith("_") for p in parts[1:]):
                    bad.append(f"{where} imports {mod}")
                    continue
                for a in node.names:
                    if not public(mod, a.name):
                        bad.append(f"{where} imports {a.name} from {mod}, not in its __all__")
                    aliases.add(a.asname or a.name)
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr.startswith("_"):
                if node.attr.startswith("__") and node.attr.endswith("__"):
                    continue
                root = node.value
                while isinstance(root, ast.Attribute):
                    root = root.value
                if isinstance(root, ast.Name) and root.id in aliases:
                    bad.append(f"{path.name}:{node.lineno} uses {ast.unparse(node)}")
    return bad


def test_the_command_line_imports_only_public_names():
    """fingerdesign.cli takes the library as its users do: the packages' public names
    (and its own modules, fingerdesign/cli/: the paths' policy), nothing private."""
    bad = cli_private_uses(sorted((ROOT / "fingerdesign" / "cli").glob("*.py")))
    assert not bad, "\n".join(bad)


def test_a_private_use_is_found(tmp_path):
    """(The check itself, on a file of the kinds of private use it must see.)"""
    probe = tmp_path / "probe.py"
    probe.write_text(
        "import fingerdesign._design\n"
        "import rig.scan._record as rr\n"
        "from rig import _plans\n"
        "from fingerdesign import _search\n"
        "from .. import _design, design_table\n"
        "from ..grooves import SHAPES\n"
        "from . import _paths\n"
        "import strainmodel as sm\n"
        "import rig\n"
        "x = sm.solver._scene\n"
        "y = rig.scan._record.ScanWriter\n"
        "z = rig.__version__ if hasattr(rig, '__version__') else rig.MotionDriver\n"
    )
    found = cli_private_uses([probe])
    said = "\n".join(found)
    for what in ("fingerdesign._design", "rig.scan._record", "_plans from rig",
                 "_search from fingerdesign", "fingerdesign._design", "sm.solver._scene",
                 "uses rig.scan._record"):  # fmt: skip
        assert what in said, what
    for fine in ("_paths", "design_table", "__version__", "grooves", "MotionDriver"):
        assert fine not in said, fine


def _module_names(pkg: str) -> dict:
    """Each module of ``pkg`` (dotted name) and its file; a package is its __init__."""
    out = {}
    for path in (ROOT / pkg).rglob("*.py"):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _own_imports(pkg: str):
    """(module, its file, import node, modules of ``pkg`` it names) for every import."""
    mods = _module_names(pkg)
    for m, path in mods.items():
        here = m.split(".") if path.name == "__init__.py" else m.split(".")[:-1]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.ImportFrom):
                base = here[: len(here) - node.level + 1] if node.level else []
                mod = ".".join(base + ([node.module] if node.module else []))
                subs = [f"{mod}.{a.name}" for a in node.names if f"{mod}.{a.name}" in mods]
                targets = subs if node.module is None and subs else [mod, *subs]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            yield m, path, node, [t for t in targets if t in mods and t != m]


def package_imports(pkg: str) -> dict:
    """module -> {module of the same package it imports: first line}, every import.

    At the top of a file and inside functions alike (a function-level import is still
    an edge: it only waits to be taken). ``from . import x`` is an edge to the module x.
    A package that hands its ``__path__`` to a registry (which imports every module in
    it, once the package has defined what they register with) imports each of its
    modules (line 0); those modules' imports of the package itself, to register, are the
    plug-in's way in, not an edge back.
    """
    mods = _module_names(pkg)
    edges: dict = {m: {} for m in mods}
    registries = set()
    for m, path in mods.items():
        if path.name == "__init__.py" and "__path__" in path.read_text(encoding="utf-8"):
            registries.add(m)
            for sub in mods:
                if sub.rpartition(".")[0] == m:
                    edges[m].setdefault(sub, 0)
    for m, _, node, targets in _own_imports(pkg):
        for t in targets:
            for w in _runs(m, t, mods):
                if not (w in registries and m.rpartition(".")[0] == w):
                    edges[m].setdefault(w, node.lineno)
    return edges


def _runs(m: str, t: str, mods) -> list:
    """The modules that ``m`` importing ``t`` runs: ``t``, and first each package on the
    way to it (importing a.b.c runs a.b's __init__) that ``m`` is not itself inside."""
    parts = t.split(".")
    ways = [".".join(parts[:k]) for k in range(1, len(parts))] + [t]
    return [w for w in ways if w in mods and w != m and not m.startswith(w + ".")]


def circles(edges: dict) -> list:
    """The strongly connected components of more than one module (Tarjan's)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while (w := stack.pop()) != v:
                on.discard(w)
                comp.append(w)
            on.discard(v)
            out.append(sorted([v, *comp]))

    for v in edges:
        if v not in index:
            visit(v)
    return [c for c in out if len(c) > 1]


@pytest.mark.parametrize("pkg", PACKAGES)
def test_no_package_has_an_import_circle(pkg):
    """Each package's modules import one another in layers: no module reaches, through
    any chain of imports (at the top or inside a function), back to itself."""
    edges = package_imports(pkg)
    found = circles(edges)
    said = [
        ", ".join(f"{a} -> {b} (line {edges[a][b]})" for a in c for b in edges[a] if b in c)
        for c in found
    ]
    assert not found, "\n".join(said)


def test_a_function_level_import_of_an_own_module_says_why():
    """Every package's __init__ imports all its modules, so importing one inside a
    function saves no start-up time: it hides a circle. One that must wait (for a
    registry that loads its modules as the package starts) says so on its line:
    ``# lazy: <why>``."""
    bad = []
    for pkg in PACKAGES:
        for _, path, node, targets in _own_imports(pkg):
            if not targets or node.col_offset == 0:  # (at the top of the file)
                continue
            line = path.read_text(encoding="utf-8").splitlines()[node.lineno - 1]
            if "# lazy: " not in line:
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno}: {line.strip()}")
    assert not bad, "\n".join(bad)


def test_a_circle_is_found():
    """(The check itself: a circle of three, a chain beside it.)"""
    edges = {"a": {"b": 1}, "b": {"c": 2}, "c": {"a": 3}, "d": {"a": 4}, "e": {}}
    assert circles(edges) == [["a", "b", "c"]]
    assert circles({"a": {"b": 1}, "b": {}}) == []
    # a registry's discovery is an edge: the solver, the levels and a level that would
    # import the solver back form one
    levels = package_imports("strainmodel")
    assert "strainmodel.levels.elastic" in levels["strainmodel.levels"]
    assert "strainmodel.levels" not in levels["strainmodel.levels.elastic"]
    levels["strainmodel.levels.elastic"]["strainmodel.solver._scene"] = 1
    loop = {"strainmodel.solver._scene", "strainmodel.levels", "strainmodel.levels.elastic"}
    assert any(loop <= set(c) for c in circles(levels))
    # importing a package's module runs the package's __init__ first: an edge to it
    mods = _module_names("rig")
    assert _runs("rig.motion._driver", "rig.dialects._base", mods) == [
        "rig.dialects",
        "rig.dialects._base",
    ]
    assert _runs("rig.dialects.grbl", "rig.dialects._base", mods) == ["rig.dialects._base"]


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
