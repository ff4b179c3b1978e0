"""rig: the 3-axis test rig (motion so far: the sensor, scans and processing come next).

* :class:`MotionDriver`: G-code over any ``serial.Serial``-like port, GRBL 1.1 and
  Marlin dialects, with host-side :class:`SoftLimits` that no move may cross;
* :class:`VirtualController`: a GRBL (or Marlin) controller simulated on a real
  pseudo-terminal, with :class:`Faults` to inject;
* errors: :class:`RigError` (an IOError) and its kinds.
"""

from ._errors import (
    AlarmError,
    ConnectionLost,
    ControllerError,
    PlanError,
    RigError,
    RigTimeout,
    SoftLimitError,
)
from ._limits import SoftLimits
from ._motion import Dialect, LineReader, MotionDriver, Status
from ._virtual import Faults, VirtualController

__all__ = [
    "AlarmError",
    "ConnectionLost",
    "ControllerError",
    "Dialect",
    "Faults",
    "LineReader",
    "MotionDriver",
    "PlanError",
    "RigError",
    "RigTimeout",
    "SoftLimitError",
    "SoftLimits",
    "Status",
    "VirtualController",
]
