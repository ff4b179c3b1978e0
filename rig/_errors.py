"""Exceptions of rig: one root, an IOError like pyserial's; bad plans are ValueErrors."""

from __future__ import annotations

__all__ = [
    "AlarmError",
    "ConnectionLost",
    "ControllerError",
    "PlanError",
    "PositionLost",
    "RecordError",
    "RigError",
    "RigTimeout",
    "SoftLimitError",
]


class RigError(IOError):
    """Root of every error rig raises on purpose (an IOError, like pyserial's)."""


class RigTimeout(RigError):
    """The controller did not answer in time (the message says what was awaited)."""


class ConnectionLost(RigError):
    """The serial connection went away (a cable pulled, a board reset, a closed port)."""


class SampleLoss(RigError):
    """The sensor lost more of its frames than the setup allows (``rig.max_lost``)."""


class PositionLost(RigError):
    """The controller reset (a banner: power, a port opened, a fault).

    Its position is unknown until homed or zeroed at the mark again, and nothing moves
    before that.
    """


class ControllerError(RigError):
    """The controller refused a line: ``error:N`` (GRBL) or ``Error:`` (Marlin).

    Parameters
    ----------
    code : int or None
        GRBL's error number; None for Marlin's ``Error:``, which has none.
    line : str
        The line the controller refused.
    meaning : str
        What the code means, in words (for the message).
    """

    def __init__(self, code: int | None, line: str, meaning: str) -> None:
        where = f"error:{code}" if code is not None else "error"
        super().__init__(f"controller answered {where} to {line!r}: {meaning}")
        self.code = code
        self.line = line


class AlarmError(RigError):
    """The controller is in alarm (``ALARM:N``): motion stopped; unlock or re-home.

    Parameters
    ----------
    code : int
        The alarm's number, N.
    meaning : str
        What the alarm means, in words (for the message).
    """

    def __init__(self, code: int, meaning: str) -> None:
        super().__init__(f"ALARM:{code}: {meaning}")
        self.code = code


class PlanError(RigError, ValueError):
    """A bad plan or move, refused before anything moves (names the axis, value, unit)."""


class SoftLimitError(PlanError):
    """A target outside the host-side soft limits (refused before the first move)."""


class RecordError(RigError, ValueError):
    """A scan directory that cannot be read or resumed (names the file)."""
