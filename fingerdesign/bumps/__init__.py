"""Bump shapes: one class per shape, one registry (as the groove shapes are).

A bump stands on the finger's bottom face (a divot is its negative, cut into it). Its
shape owns everything that depends on it: which of the bump's size parameters it
takes and their checks, the solid the CAD adds or cuts, the exact area its section at
a given y has, how far OCCT's section of it may stray, and its exact profile at y for
the analytic sections. Nothing else in fingerdesign branches on a bump's shape.

A new shape is a new module in this package that defines a :class:`BumpShapeType`
subclass decorated with :func:`register`; every module here is imported with the
package. ``[[bump]] shape = "NAME"`` then selects it, and the keys of its
:attr:`~BumpShapeType.options` are accepted in the same table.

Coordinates are the finger's: x across, y along, z up from the bottom face (z = 0);
a bump hangs below it (z < 0), a divot rises into the body. A bump's ``x`` and ``y``
are its centre.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

import strainmodel as sm

from .._errors import DesignError
from .._values import Option

__all__ = ["SHAPES", "BumpShapeType", "Option", "bump_shape_of", "register"]


class BumpShapeType:
    """One bump shape.

    Subclasses set :attr:`name` (and :attr:`options`) and implement :meth:`spans`,
    :meth:`solid`, :meth:`section_area` and :meth:`profile`; :meth:`area_slack` has a
    default.

    The methods take the :class:`~fingerdesign.Bump` (its base's spans ``diameter_x``,
    ``diameter_y`` and ``diameter`` where one number gives both, ``height``, ``x``,
    ``y``, and ``option(key)``: the shape's own parameters) with its size already
    checked by :meth:`spans`.
    """

    name: ClassVar[str]
    #: the shape's own parameters (name -> :class:`Option`), each
    #: a key of its ``[[bump]]`` table
    options: ClassVar[dict[str, Option]] = {}

    def spans(self, bump, length) -> tuple[float | None, float, float]:
        """(diameter, diameter_x, diameter_y).

        The bump's checked size, mm (its base's spans along x and y; ``diameter`` where one
        number gives both, else None), each length passed through ``length(field, value)``
        (the design's check of a length); a DesignError names a missing or bad field.
        ``bump.height`` is checked already.
        """
        raise NotImplementedError

    def solid(self, bd, bump, downward: bool):
        """The build123d solid of the bump at its place.

        Below z = 0 when ``downward`` (a bump, added to the body), above it otherwise (a
        divot, cut).
        """
        raise NotImplementedError

    def section_area(self, bump, y: float) -> float:
        """The area of the bump's section by the plane at ``y``.

        Mm², exactly (0 where the plane misses it).
        """
        raise NotImplementedError

    def area_slack(self, bump) -> float:
        """How far OCCT's section area of the bump may be from :meth:`section_area`.

        Mm² (beyond the usual relative tolerance): 0 for an exact B-rep.
        """
        return 0.0

    def profile(self, bump, y: float, n: int) -> tuple[np.ndarray, np.ndarray] | None:
        """The bump's section at ``y``.

        (x, height below the bottom face) from its one edge to the other, zero at both,
        ``n`` points; None where the plane misses it. A DesignError if the shape has no
        exact profile there.
        """
        raise NotImplementedError


SHAPES = sm.Registry(
    "bump shape", "bump.shape", DesignError
)  #: name -> the shape (an instance of its class)
register = SHAPES.register  #: class decorator: make a class the shape called its ``name``
bump_shape_of = SHAPES.of  #: the registered shape of a name, else a DesignError listing them
SHAPES.load(__name__, __path__)  # every shape module of this package
