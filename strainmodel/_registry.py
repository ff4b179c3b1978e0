"""One way to register a kind of thing: the membrane levels, groove, bump and plate shapes.

A registry maps a name to one instance (a class registered is instantiated once); its
lookup refuses an unknown name with the caller's error, naming the field and the names
it knows; :meth:`Registry.load` imports every module of a package, each of which
registers what it defines.
"""

from __future__ import annotations

import importlib
import pkgutil

from ._errors import ParameterError

__all__ = ["Registry"]


class Registry(dict):
    """Things of one kind by name: a dict of name to an instance.

    Parameters
    ----------
    what : str
        What its things are, for messages ("groove shape").
    field : str
        The field that names one ("groove.shape"), for messages.
    error : type
        The exception an unknown name raises (a ValueError subclass).
    key : str
        The attribute that is a thing's name (``name``; a plate shape's ``table``).

    Examples
    --------
    >>> import strainmodel as sm
    >>> reg = sm.Registry("widget", "part.widget")
    >>> @reg.register
    ... class Round:
    ...     name = "round"
    >>> type(reg.of("round")).__name__
    'Round'
    >>> reg.of("square")
    Traceback (most recent call last):
    ...
    strainmodel._errors.ParameterError: part.widget='square' must be one of round
    """

    def __init__(self, what: str, field: str, error: type = ParameterError, key: str = "name"):
        super().__init__()
        self.what, self.field, self.error, self.key = what, field, error, key

    def register(self, thing):
        """Register ``thing`` by its name; return it.

        Parameters
        ----------
        thing : type or object
            A class (as a decorator): one instance of it is registered. An instance:
            itself. Its name is its ``key`` attribute, a non-empty str.

        Returns
        -------
        type or object
            ``thing`` as given.
        """
        made = thing() if isinstance(thing, type) else thing
        name = getattr(made, self.key, None)
        if not (isinstance(name, str) and name):
            what = thing.__name__ if isinstance(thing, type) else repr(thing)
            raise TypeError(f"{what} must set a {self.key} to be registered as a {self.what}")
        if name in self and self[name] is not made:
            # (a class registered again, its module reloaded, replaces its instance)
            old = type(self[name])
            again = isinstance(thing, type) and (old.__module__, old.__qualname__) == (
                thing.__module__,
                thing.__qualname__,
            )
            if not again:
                raise TypeError(f"a {self.what} called {name!r} is registered already")
        self[name] = made
        return thing

    def of(self, name):
        """The thing registered as ``name``, else ``error`` listing the names known.

        Parameters
        ----------
        name : str

        Returns
        -------
        object
            The instance registered.
        """
        if isinstance(name, str) and name in self:
            return self[name]
        raise self.error(f"{self.field}={name!r} must be one of {' | '.join(self)}")

    def load(self, package: str, path) -> None:
        """Import every module of ``package`` (at ``path``): each registers its things.

        Parameters
        ----------
        package : str
            The package's dotted name (its ``__name__``).
        path : list of str
            Where its modules are (its ``__path__``).
        """
        for m in pkgutil.iter_modules(path):
            importlib.import_module(f"{package}.{m.name}")
