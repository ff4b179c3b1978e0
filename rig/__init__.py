"""rig: the 3-axis test rig (motion and the sensor stream; scans and processing next).

* :class:`MotionDriver`: G-code over any ``serial.Serial``-like port, GRBL 1.1 and
  Marlin dialects, with host-side :class:`SoftLimits` that no move may cross;
* :class:`VirtualController`: a GRBL (or Marlin) controller simulated on a real
  pseudo-terminal, with :class:`Faults` to inject;
* :class:`FrameParser` for the sensor sketch's framed stream (``sensor/``) and
  :func:`read_daq` / :func:`iter_daq` for DAQ files in the SI's layout;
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
from ._sensor import DAQError, Frame, FrameParser, iter_daq, read_daq
from ._virtual import Faults, VirtualController

__all__ = [
    "AlarmError",
    "ConnectionLost",
    "ControllerError",
    "DAQError",
    "Dialect",
    "Faults",
    "Frame",
    "FrameParser",
    "LineReader",
    "MotionDriver",
    "PlanError",
    "RigError",
    "RigTimeout",
    "SoftLimitError",
    "SoftLimits",
    "Status",
    "VirtualController",
    "iter_daq",
    "read_daq",
]
