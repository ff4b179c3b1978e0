"""rig: the 3-axis test rig (motion and the sensor stream; scans and processing next).

* :class:`MotionDriver`: G-code over any ``serial.Serial``-like port, GRBL 1.1 and
  Marlin dialects, with host-side :class:`SoftLimits` that no move may cross;
* :class:`VirtualController`: a GRBL (or Marlin) controller simulated on a real
  pseudo-terminal, with :class:`Faults` to inject;
* scan plans (:class:`DiscretePlan`, :class:`ContinuousPlan`) with the seed's
  defaults, and the seed's processing (:func:`touch_peaks`, :func:`assemble`,
  :func:`smooth`, :func:`continuous_images`, ...);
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
from ._plans import ContinuousPlan, DiscretePlan, Line, Touch
from ._process import (
    adc_to_volts,
    assemble,
    continuous_images,
    delta_r,
    lowpass,
    resistance,
    smooth,
    touch_peaks,
)
from ._sensor import DAQError, Frame, FrameParser, iter_daq, read_daq
from ._virtual import Faults, VirtualController

__all__ = [
    "AlarmError",
    "ConnectionLost",
    "ContinuousPlan",
    "ControllerError",
    "DAQError",
    "Dialect",
    "DiscretePlan",
    "Faults",
    "Frame",
    "FrameParser",
    "Line",
    "LineReader",
    "MotionDriver",
    "PlanError",
    "RigError",
    "RigTimeout",
    "SoftLimitError",
    "SoftLimits",
    "Status",
    "Touch",
    "VirtualController",
    "adc_to_volts",
    "assemble",
    "continuous_images",
    "delta_r",
    "iter_daq",
    "lowpass",
    "read_daq",
    "resistance",
    "smooth",
    "touch_peaks",
]
