"""Things registered by name: the controllers' dialects, the kinds of scan.

One way to add one and one way to look one up, each refusal a PlanError naming the field.
"""

from __future__ import annotations

import reprlib

from ._errors import PlanError

__all__ = ["named_of", "register_named"]


def register_named(table: dict, thing, base: type, what: str):
    """Add ``thing`` (an instance of ``base`` with a ``name``) to ``table``; return it.

    Another under a taken name is refused: it would change what every user of the name
    gets (and a kind or dialect equals only itself).
    """
    if not (isinstance(thing, base) and isinstance(thing.name, str) and thing.name):
        raise PlanError(f"{reprlib.repr(thing)} is not a {base.__name__} with a name")
    held = table.get(thing.name)
    if held is not None and held is not thing:
        raise PlanError(f"a {what} called {thing.name!r} is registered already ({held!r})")
    table[thing.name] = thing
    return thing


def named_of(table: dict, name, base: type, where: str):
    """The thing ``table`` holds as ``name`` (a ``base`` as given), else a PlanError."""
    if isinstance(name, base):
        return name
    if isinstance(name, str) and name in table:
        return table[name]
    names = [repr(n) for n in table]
    said = " or ".join(names) if len(names) <= 2 else ", ".join(names[:-1]) + " or " + names[-1]
    raise PlanError(f"{where}={reprlib.repr(name)} must be {said}")
