"""A registry of shapes of one kind: groove shapes, bump shapes.

By name, filled by a class decorator, looked up with an error that names the design's
field.
"""

from __future__ import annotations

import importlib
import pkgutil

from ._errors import DesignError

__all__ = ["Registry"]


class Registry(dict):
    """Shapes of one kind by name (a dict of name to an instance of the shape's class).

    Parameters
    ----------
    what : str
        What its shapes are, for messages ("groove shape").
    field : str
        The design's field that names one ("groove.shape").

    Examples
    --------
    >>> from fingerdesign._registry import Registry
    >>> reg = Registry("widget", "part.widget")
    >>> @reg.register
    ... class Round:
    ...     name = "round"
    >>> type(reg.of("round")).__name__
    'Round'
    >>> reg.of("square")
    Traceback (most recent call last):
    ...
    fingerdesign._errors.DesignError: part.widget='square' must be one of round
    """

    def __init__(self, what: str, field: str) -> None:
        super().__init__()
        self.what, self.field = what, field

    def register(self, cls: type) -> type:
        """Class decorator: make ``cls`` (an instance of it) the shape called ``cls.name``."""
        if not (isinstance(getattr(cls, "name", None), str) and cls.name):
            raise TypeError(f"{cls.__name__} must set a name to be registered")
        if cls.name in self and type(self[cls.name]) is not cls:
            raise TypeError(f"a {self.what} called {cls.name!r} is registered already")
        self[cls.name] = cls()
        return cls

    def of(self, name):
        """The registered shape called ``name``, else a DesignError listing them."""
        if isinstance(name, str) and name in self:
            return self[name]
        raise DesignError(f"{self.field}={name!r} must be one of {' | '.join(self)}")

    def load(self, package: str, path) -> None:
        """Import every module of ``package`` (at ``path``): each registers its shapes."""
        for m in pkgutil.iter_modules(path):
            importlib.import_module(f"{package}.{m.name}")
