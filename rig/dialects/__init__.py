"""Controller dialects: what a firmware says differently, one module each.

:class:`Dialect` is what the motion driver (:class:`rig.MotionDriver`), the bring-up
commands and the set-up (:func:`rig.establish_position`) ask a firmware for: its banner,
how a line is framed, its settings, status, homing, unlock, zero, dwell, stop, hold and
reset, and how a blind step is jogged. The driver holds the rest: soft limits, the
position, the queue's time, what an answer means. A firmware is one module that
defines a subclass and registers an instance (:func:`register_dialect`) once it is
imported (the two built in are imported here; a user's module, by the user's code); its
virtual board, for the virtual rig, is registered beside the boards
(:func:`rig.sim.register_board`).

Examples
--------
>>> import rig
>>> sorted(rig.DIALECTS), rig.dialect_of("marlin").banner
(['grbl', 'marlin'], 'start')
"""

from ._base import DIALECTS, Dialect, Status, dialect_of, register_dialect
from .grbl import Grbl
from .marlin import Marlin

__all__ = ["DIALECTS", "Dialect", "Grbl", "Marlin", "Status", "dialect_of", "register_dialect"]

# (the names of the enum of dialects this package replaced)
Dialect.GRBL = DIALECTS["grbl"]
Dialect.MARLIN = DIALECTS["marlin"]
