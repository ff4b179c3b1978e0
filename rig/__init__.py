"""rig: the 3-axis test rig: motion, the sensor stream, scans, recording, processing.

* :class:`MotionDriver`: G-code over any ``serial.Serial``-like port, with host-side
  :class:`SoftLimits` that no move may cross; what a firmware says differently is its
  :class:`Dialect` (GRBL 1.1, Marlin; :data:`DIALECTS`, :func:`register_dialect`);
* :class:`VirtualController`: a GRBL (or Marlin) controller simulated on a real
  pseudo-terminal, with :class:`Faults` to inject;
* scan plans (:class:`DiscretePlan`, :class:`ContinuousPlan`) with the seed's
  defaults, of a kind (:class:`ScanKind`: what a scan is made of, how it runs, lasts
  and images; :data:`SCAN_KINDS`, :func:`register_scan_kind`), and the seed's
  processing (:func:`touch_peaks`, :func:`assemble`, :func:`smooth`,
  :func:`continuous_images`, ...);
* :class:`FrameParser` for the sensor sketch's framed stream (``sensor/``) and
  :func:`read_daq` / :func:`iter_daq` for DAQ files in the SI's layout, and
  :func:`process_daq` to image them cut as the seed's R code does (:class:`DAQLayout`);
* :func:`run_scan` runs a plan with the sensor recorded to a scan directory as it
  goes (:class:`RigSetup`, resumable; read back with :class:`ScanRecord`);
  :func:`process_scan` makes its images (:class:`ScanImages`, :func:`write_images`;
  the sensor's history read from the recording and taken out: :func:`touch_history`),
  :func:`compare_images` compares them with a prediction (:class:`Comparison`);
* :class:`VirtualSensor` streams the sketch's frames with physics
  (:class:`SensorModel`) next to a :class:`VirtualController`;
* errors: :class:`RigError` (an IOError) and its kinds.
"""

from ._bringup import (
    Jogger,
    SensorReader,
    monitor,
    probe_contact,
    probe_to_mark,
    write_z_contact,
)
from ._clock import WALL, WallClock, clock_of
from ._errors import (
    AlarmError,
    ConnectionLost,
    ControllerError,
    PlanError,
    PositionLost,
    RigError,
    RigTimeout,
    SampleLoss,
    SoftLimitError,
)
from ._files import MAX_TEXT_BYTES, check_input, kind_of, read_text, read_toml
from ._kinematics import Machine
from ._limits import SoftLimits
from .dialects import DIALECTS, Dialect, Status, dialect_of, register_dialect
from .motion._driver import LineReader, MotionDriver
from .motion._setup import RigSetup, establish_position, open_port
from .processing._analysis import (
    BASELINES,
    Imaged,
    ScanImages,
    process_scan,
    save_png,
    write_images,
)
from .processing._compare import Comparison, compare_images
from .processing._daq import DAQLayout, process_daq
from .processing._history import History, touch_history
from .processing._process import (
    adc_to_volts,
    assemble,
    continuous_images,
    delta_r,
    lowpass,
    resistance,
    smooth,
    touch_peaks,
)
from .scan._kinds import SCAN_KINDS, ScanKind, register_scan_kind, scan_kind_of
from .scan._plans import (
    MAX_COUNT,
    MAX_TOUCHES,
    MAX_WAIT_S,
    MIN_PITCH,
    ContinuousPlan,
    DiscretePlan,
    Grid,
    Line,
    Touch,
    plan_dict,
    plan_from_dict,
)
from .scan._preflight import preflight, scan_resources
from .scan._record import RecordError, ScanLock, ScanRecord, read_header
from .scan._run import ScanStopped, discard_scan, run_scan
from .sensor._stream import (
    DAQError,
    Frame,
    FrameParser,
    encode_frames,
    encode_header,
    iter_daq,
    read_daq,
)
from .sim import Faults, SensorModel, SimClock, VirtualController, VirtualSensor

__all__ = [
    "BASELINES",
    "DIALECTS",
    "MAX_COUNT",
    "MAX_TEXT_BYTES",
    "MAX_TOUCHES",
    "MAX_WAIT_S",
    "MIN_PITCH",
    "SCAN_KINDS",
    "WALL",
    "AlarmError",
    "Comparison",
    "ConnectionLost",
    "ContinuousPlan",
    "ControllerError",
    "DAQError",
    "DAQLayout",
    "Dialect",
    "DiscretePlan",
    "Faults",
    "Frame",
    "FrameParser",
    "Grid",
    "History",
    "Imaged",
    "Jogger",
    "Line",
    "LineReader",
    "Machine",
    "MotionDriver",
    "PlanError",
    "PositionLost",
    "RecordError",
    "RigError",
    "RigSetup",
    "RigTimeout",
    "SampleLoss",
    "ScanImages",
    "ScanKind",
    "ScanLock",
    "ScanRecord",
    "ScanStopped",
    "SensorModel",
    "SensorReader",
    "SimClock",
    "SoftLimitError",
    "SoftLimits",
    "Status",
    "Touch",
    "VirtualController",
    "VirtualSensor",
    "WallClock",
    "adc_to_volts",
    "assemble",
    "check_input",
    "clock_of",
    "compare_images",
    "continuous_images",
    "delta_r",
    "dialect_of",
    "discard_scan",
    "encode_frames",
    "encode_header",
    "establish_position",
    "iter_daq",
    "kind_of",
    "lowpass",
    "monitor",
    "open_port",
    "plan_dict",
    "plan_from_dict",
    "preflight",
    "probe_contact",
    "probe_to_mark",
    "process_daq",
    "process_scan",
    "read_daq",
    "read_header",
    "read_text",
    "read_toml",
    "register_dialect",
    "register_scan_kind",
    "resistance",
    "run_scan",
    "save_png",
    "scan_kind_of",
    "scan_resources",
    "smooth",
    "touch_history",
    "touch_peaks",
    "write_images",
    "write_z_contact",
]
