"""Moving the finger: the G-code driver and the rig's set-up (ports, speeds, limits, zero).

:mod:`._driver` speaks to any registered firmware (:mod:`rig.dialects`) behind one
class, :class:`MotionDriver`, and holds every move inside the host-side soft limits;
:mod:`._setup` is a bench's :class:`RigSetup` and how a session finds its zero.
"""

from ._driver import LineReader, MotionDriver
from ._setup import RigSetup, default_limits, establish_position, open_port, toml_table

__all__ = [
    "LineReader",
    "MotionDriver",
    "RigSetup",
    "default_limits",
    "establish_position",
    "open_port",
    "toml_table",
]
