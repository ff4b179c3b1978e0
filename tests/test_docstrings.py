"""Every public callable documents its parameters and what it returns (numpydoc).

Public: what a package's ``__all__`` names, and the public methods and properties its
classes define themselves (inherited ones are checked where they are defined). Checked
by numpydoc's own validation, for the errors a reader meets: no docstring at all
(GL08), a parameter left undocumented (PR01), one documented that is not there (PR02),
and a function that returns a value without a Returns section (RT01).
"""

from __future__ import annotations

import enum
import importlib
import inspect

import pytest
from numpydoc.validate import validate

PACKAGES = [
    "fingerdesign",
    "strainmodel",
    "strainmodel.levels",
    "strainmodel.solver",
    "rig",
    "rig.dialects",
    "rig.motion",
    "rig.processing",
    "rig.scan",
    "rig.sensor",
    "rig.sim",
    "export",
]
CHECKED = ("GL08", "PR01", "PR02", "RT01")


def _public(package: str):
    mod = importlib.import_module(package)
    seen = set()
    for name in mod.__all__:
        obj = getattr(mod, name)
        if not (inspect.isclass(obj) or inspect.isfunction(obj)):
            continue
        if not getattr(obj, "__module__", "").startswith(package.split(".")[0]):
            continue
        path = f"{obj.__module__}.{obj.__qualname__}"
        if path in seen:
            continue
        seen.add(path)
        if not (inspect.isclass(obj) and issubclass(obj, enum.Enum)):
            yield path  # (an enum's signature is Enum's functional API, not its own)
        if inspect.isclass(obj):
            for attr, value in vars(obj).items():
                if attr.startswith("_"):
                    continue
                if isinstance(value, (staticmethod, classmethod)):
                    value = value.__func__
                if inspect.isfunction(value) or isinstance(value, property):
                    yield f"{path}.{attr}"


CALLABLES = sorted({p for pkg in PACKAGES for p in _public(pkg)})


def test_the_public_api_is_found():
    assert len(CALLABLES) > 300
    assert "strainmodel.solver._api.solve" in CALLABLES


@pytest.mark.parametrize("path", CALLABLES)
def test_numpydoc(path):
    errors = [f"{code}: {msg}" for code, msg in validate(path)["errors"] if code in CHECKED]
    assert not errors, f"{path}: " + "; ".join(errors)
