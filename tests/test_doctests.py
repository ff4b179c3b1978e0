"""The examples in the public docstrings run and give what they show."""

import doctest
import importlib

import pytest

MODULES = ["fingerdesign._section", "export._export", "strainmodel._braille"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert res.attempted > 0 and res.failed == 0
