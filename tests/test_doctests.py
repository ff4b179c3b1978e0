"""The examples in the docstrings run and give what they show: every module of the
packages that holds one is run here, so a new example is tested without a list."""

import doctest
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("strainmodel", "export", "rig", "fingerdesign")
MODULES = sorted(
    ".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
    for pkg in PACKAGES
    for p in (ROOT / pkg).rglob("*.py")
    if ">>> " in p.read_text(encoding="utf-8")
)


def test_the_examples_are_found():
    assert {"rig.scan._plans", "fingerdesign._section", "strainmodel._braille"} <= set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name, tmp_path, monkeypatch):
    """... from a directory that is not the repository's: their files come through the
    package (fd.example), and what they write lands in a temporary directory."""
    monkeypatch.chdir(tmp_path)
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert res.attempted > 0 and res.failed == 0


#: packages whose every public class and function carries a numpydoc ``Examples``
#: section (ruff's D rules check their docstrings' form)
DOCUMENTED = ("strainmodel", "export", "rig", "fingerdesign")


@pytest.mark.parametrize("pkg", DOCUMENTED)
def test_every_public_callable_shows_an_example(pkg):
    import inspect

    mod = importlib.import_module(pkg)
    bare = []
    for name in mod.__all__:
        obj = getattr(mod, name)
        if not callable(obj) or (isinstance(obj, type) and issubclass(obj, BaseException)):
            continue  # data, and the error classes (their messages are their examples)
        doc = inspect.getdoc(obj) or ""
        if "Examples\n--------" not in doc or ">>> " not in doc:
            bare.append(name)
    assert not bare, f"{pkg}: no runnable example in {', '.join(bare)}"
