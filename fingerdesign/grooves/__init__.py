"""Groove shapes: one class per shape, one registry.

A shape owns everything that depends on it: its own parameters (beyond the width and
depth every groove has) with their units and ranges, its checks, the solid the CAD
cuts out of the body, the exact area it takes from a section, and the membrane side
it presents (what the membrane meets from below, exactly). Nothing else in
fingerdesign branches on a groove's shape.

A new shape is a new module in this package that defines a :class:`GrooveShapeType`
subclass decorated with :func:`register`; every module here is imported with the
package, so nothing else needs an edit. ``[groove] shape = "NAME"`` then selects it,
and the keys of its :attr:`~GrooveShapeType.options` are accepted in the same table.

Coordinates are the finger's: x across the groove (centred on x = 0), z up from the
bottom face (z = 0, where the membrane lies), the groove running along y.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

import strainmodel as sm

from .._errors import DesignError
from .._values import Option

__all__ = ["SHAPES", "GrooveShapeType", "Option", "register", "shape_of"]


class GrooveShapeType:
    """One groove shape.

    Subclasses set :attr:`name` (and :attr:`options`) and implement :meth:`cutter`,
    :meth:`area` and :meth:`membrane_side`; :meth:`span` and :meth:`check` have defaults.

    The methods take the :class:`~fingerdesign.Groove` (its ``width``, ``depth`` and
    ``option(key)``); ``width`` is the groove's mouth, the opening in the bottom face.
    """

    name: ClassVar[str]
    options: ClassVar[dict[str, Option]] = {}

    def span(self, groove) -> float:
        """The widest the groove gets at any height, mm (what must fit in the body)."""
        return groove.width

    def check(self, groove) -> None:
        """Constraints of this shape among its own parameters (DesignError if not)."""

    def cutter(self, bd, groove, length: float):
        """The build123d solid to cut from the body.

        The groove's section extruded along y over ``length`` (centred on y = 0), reaching
        below z = 0.
        """
        raise NotImplementedError

    def area(self, groove) -> float:
        """The area the groove takes from a section of the body, mm², exactly."""
        raise NotImplementedError

    def membrane_side(self, groove, n: int = 2001) -> tuple[np.ndarray, np.ndarray]:
        """The groove as the membrane meets it from below.

        X from -width/2 to width/2 (z = 0 at both ends): the lowest point of the body over
        each x, equal x for a wall; curves sampled at ``n`` points.
        """
        raise NotImplementedError


SHAPES = sm.Registry(
    "groove shape", "groove.shape", DesignError
)  #: name -> the shape (an instance of its class)
register = SHAPES.register  #: class decorator: make a class the shape called its ``name``
shape_of = SHAPES.of  #: the registered shape of a name, else a DesignError listing them
SHAPES.load(__name__, __path__)  # every shape module of this package
