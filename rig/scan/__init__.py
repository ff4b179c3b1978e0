"""A scan: its plan, the checks before it moves, the run, and its recording on disk.

:mod:`._kinds` (kinds of scan as objects: :class:`ScanKind`, a registry),
:mod:`._plans` (the discrete grid of touches and the continuous raster, and their kinds),
:mod:`._preflight` (a plan checked against the set-up before anything moves),
:mod:`._run` (the plan's moves on the rig with the sensor recorded, resumable),
:mod:`._recorder` (the sensor-reading thread) and :mod:`._record` (the scan's files).
"""

from ._kinds import SCAN_KINDS, ScanKind, register_scan_kind, scan_kind_of
from ._plans import (
    ContinuousPlan,
    DiscretePlan,
    Grid,
    Line,
    Touch,
    plan_dict,
    plan_from_dict,
)
from ._preflight import preflight, scan_resources
from ._record import RecordedTouch, ScanLock, ScanRecord, ScanWriter, read_header, sample_dtype
from ._recorder import SensorRecorder
from ._run import KindStep, ScanStopped, discard_scan, run_scan

__all__ = [
    "SCAN_KINDS",
    "ContinuousPlan",
    "DiscretePlan",
    "Grid",
    "KindStep",
    "Line",
    "RecordedTouch",
    "ScanKind",
    "ScanLock",
    "ScanRecord",
    "ScanStopped",
    "ScanWriter",
    "SensorRecorder",
    "Touch",
    "discard_scan",
    "plan_dict",
    "plan_from_dict",
    "preflight",
    "read_header",
    "register_scan_kind",
    "run_scan",
    "sample_dtype",
    "scan_kind_of",
    "scan_resources",
]
