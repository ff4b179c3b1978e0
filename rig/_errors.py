"""Exceptions of rig: one root, an IOError like pyserial's; bad plans are ValueErrors."""

from __future__ import annotations

__all__ = [
    "AlarmError",
    "ConnectionLost",
    "ControllerError",
    "PlanError",
    "RigError",
    "RigTimeout",
    "SoftLimitError",
]

# GRBL 1.1 error and alarm codes (the subset a scan can meet), from GRBL's docs.
GRBL_ERRORS = {
    1: "G-code words consist of a letter and a value; the letter was not found",
    2: "a numeric value is missing or badly formatted",
    3: "a '$' system command was not recognised",
    8: "a '$' command needs GRBL to be idle",
    9: "G-code is locked out during an alarm or jog (unlock with $X or home with $H)",
    10: "soft limits need homing to be enabled",
    15: "the jog target exceeds the machine's travel",
    20: "an unsupported or invalid G-code command",
    22: "the feed rate has not been set",
    33: "the motion target is invalid",
}
GRBL_ALARMS = {
    1: "hard limit triggered; the position is lost, re-home",
    2: "the motion target exceeds the machine's travel (soft limit)",
    3: "reset while in motion; the position may be lost, re-home",
    4: "probe fail: the probe is not in the expected initial state",
    5: "probe fail: the probe did not contact the workpiece",
    6: "homing fail: reset during the homing cycle",
    7: "homing fail: safety door opened during homing",
    8: "homing fail: the cycle failed to clear the limit switch",
    9: "homing fail: the limit switch was not found",
}


class RigError(IOError):
    """Root of every error rig raises on purpose (an IOError, like pyserial's)."""


class RigTimeout(RigError):
    """The controller did not answer in time (the message says what was awaited)."""


class ConnectionLost(RigError):
    """The serial connection went away (a cable pulled, a board reset, a closed port)."""


class ControllerError(RigError):
    """The controller refused a line: ``error:N`` (GRBL) or ``Error:`` (Marlin)."""

    def __init__(self, code: int | None, line: str, meaning: str) -> None:
        where = f"error:{code}" if code is not None else "error"
        super().__init__(f"controller answered {where} to {line!r}: {meaning}")
        self.code = code
        self.line = line


class AlarmError(RigError):
    """The controller is in alarm (``ALARM:N``): motion stopped; unlock or re-home."""

    def __init__(self, code: int, meaning: str) -> None:
        super().__init__(f"ALARM:{code}: {meaning}")
        self.code = code


class PlanError(RigError, ValueError):
    """A bad plan or move, refused before anything moves (names the axis, value, unit)."""


class SoftLimitError(PlanError):
    """A target outside the host-side soft limits (refused before the first move)."""
