"""What every dialect has: the base class and the registry (:mod:`rig.dialects`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .._errors import ControllerError
from .._named import named_of, register_named

__all__ = ["DIALECTS", "Dialect", "Status", "dialect_of", "register_dialect"]


@dataclass(frozen=True)
class Status:
    """The controller's state and the position in the work frame (the plan's).

    Parameters
    ----------
    state : str
        As the board reports it ("Idle", "Run", "Hold", "Jog", "Alarm", ...; Marlin
        reports none: "Idle" once its moves have finished).
    x, y, z : float, mm
        The position in the work frame.
    mpos : (float, float, float), mm, optional
        The machine position, when known.
    sub : int, optional
        GRBL's substate (``Hold:0`` a hold complete, ``Hold:1`` stopping).

    Examples
    --------
    >>> import rig
    >>> with rig.VirtualController(speedup=20, start=(0, 0, 1)) as board:
    ...     drv = rig.MotionDriver(rig.open_port(board.port, 115200), rig.SoftLimits())
    ...     _ = drv.connect()
    ...     drv.status().state
    ...     drv.close()
    'Idle'
    """

    state: str
    x: float
    y: float
    z: float
    mpos: tuple[float, float, float] | None = None
    sub: int | None = None  #: GRBL's substate (Hold:0 a hold complete, Hold:1 stopping)


class Dialect:
    """A firmware's G-code as the driver meets it (subclass it, then register it).

    The methods take the driver (``drv``: its port, clock, settings and state) and do
    what the firmware documents; the driver calls them where the firmwares differ.

    Examples
    --------
    A firmware that speaks GRBL's protocol behind its own greeting:

    >>> import rig
    >>> class Hal(rig.dialects.Grbl):
    ...     name, banner = "hal-example", "GrblHAL"
    >>> hal = rig.register_dialect(Hal())
    >>> rig.dialect_of("hal-example").greets("GrblHAL 1.1f ['$' or '$$' for help]")
    True
    >>> del rig.DIALECTS["hal-example"]
    """

    name: ClassVar[str] = ""  #: as setups, the command line and scan headers name it
    banner: ClassVar[str] = ""  #: what its greeting line starts with
    wake: ClassVar[bytes] = b""  #: asks a board whose greeting was missed to greet again
    hold_bytes: ClassVar[bytes] = b""  #: feed hold (none: the driver refuses a hold)
    resume_bytes: ClassVar[bytes] = b""  #: resume from a hold
    reset_bytes: ClassVar[bytes] = b""  #: soft reset
    #: whether the set-up's ``zero = "auto"`` homes it where it can (a printer's homing
    #: drives z to its endstop through a plate on its bed: not unasked)
    homes_unasked: ClassVar[bool] = False
    #: whether a board the port's opening did not reset still knows where the finger is
    #: (GRBL: its work offset lives in EEPROM), so that a scan checks it is at the mark
    keeps_position: ClassVar[bool] = False

    def __repr__(self) -> str:
        return f"<dialect {self.name}>"

    def __str__(self) -> str:
        return self.name

    @property
    def value(self) -> str:
        """Its name (as the enum of dialects this replaced gave it)."""
        return self.name

    def __eq__(self, other) -> bool:
        """A dialect equals its name (``drv.dialect == "grbl"``) and itself."""
        if isinstance(other, str):
            return self.name == other
        return self is other

    def __hash__(self) -> int:
        return hash(self.name)

    # -- greeting and settings --------------------------------------------------------
    def greets(self, line: str) -> bool:
        """Whether ``line`` is the board's greeting (:meth:`MotionDriver.connect` waits).

        Parameters
        ----------
        line : str
            A line the board sent.

        Returns
        -------
        bool
            Default: it starts with :attr:`banner`.
        """
        return line.startswith(self.banner)

    def was_reset(self, line: str) -> bool:
        """Whether ``line``, mid-session, says the board reset (its position lost).

        Parameters
        ----------
        line : str
            A line the board sent.

        Returns
        -------
        bool
            Default: it starts with :attr:`banner`.
        """
        return line.startswith(self.banner)

    def read_settings(self, drv) -> None:
        """After the greeting: read the board's settings into ``drv`` (its kinematics).

        Parameters
        ----------
        drv : MotionDriver
            Connected; its ``settings``, ``machine`` and ``wco`` are set.
        """
        raise NotImplementedError

    def read_offsets(self, drv) -> None:
        """Read the board's work offsets into ``drv.wco`` (default: none to read).

        Parameters
        ----------
        drv : MotionDriver
        """

    def homing_enabled(self, drv) -> bool:
        """Whether the board can home (as its settings say, where they say it).

        Parameters
        ----------
        drv : MotionDriver
            Its settings read (:meth:`read_settings`).

        Returns
        -------
        bool
        """
        raise NotImplementedError

    def no_homing(self, drv) -> str:
        """Why the board cannot home, as it said it.

        Parameters
        ----------
        drv : MotionDriver

        Returns
        -------
        str
            A clause, for the driver's errors.
        """
        return f"{self.name} has no homing cycle"

    # -- lines --------------------------------------------------------------------------
    def frame(self, drv, line: str) -> bytes:
        """``line`` as it goes on the wire.

        Parameters
        ----------
        drv : MotionDriver
        line : str
            One G-code line, without its ending.

        Returns
        -------
        bytes
            Default: the line, LF ended, ASCII.
        """
        return (line + "\n").encode("ascii")

    def refuses(self, reply: str) -> bool:
        """Whether an ``error`` reply refuses the line (not a complaint before a resend).

        Parameters
        ----------
        reply : str
            A reply that starts with ``error``.

        Returns
        -------
        bool
            Default: always.
        """
        return True

    def garbled(self, reply: str) -> bool:
        """Whether ``reply`` is nothing the firmware sends (a line garbled on the wire).

        Parameters
        ----------
        reply : str
            A reply to a line sent (not ok, an error it refuses, nor an alarm).

        Returns
        -------
        bool
            Default: never.
        """
        return False

    def resend(self, drv, reply: str, line: str) -> bytes | None:
        """The line framed afresh if ``reply`` asks for it again, else None.

        Parameters
        ----------
        drv : MotionDriver
        reply : str
            A reply to ``line``.
        line : str
            The line sent, unframed.

        Returns
        -------
        bytes or None
            What to write again (default: never asked for).
        """
        return None

    def answered(self, drv) -> None:
        """The line just sent was answered ``ok`` (default: nothing to keep).

        Parameters
        ----------
        drv : MotionDriver
        """

    def error(self, reply: str, line: str) -> ControllerError:
        """The error a refused line raises.

        Parameters
        ----------
        reply : str
            An ``error`` reply that :meth:`refuses` the line.
        line : str
            The line refused.

        Returns
        -------
        ControllerError
            Default: no code, the reply's text after its colon.
        """
        return ControllerError(None, line, reply.split(":", 1)[-1].strip())

    def rate_name(self, axis: int) -> str:
        """The board's setting of ``axis``' maximum rate, as its owner would change it.

        Parameters
        ----------
        axis : int
            0, 1, 2 for x, y, z.

        Returns
        -------
        str
        """
        raise NotImplementedError

    # -- position and motion --------------------------------------------------------------
    def home(self, drv) -> None:
        """Run the board's homing cycle (the driver then reads where the axes are).

        Parameters
        ----------
        drv : MotionDriver
        """
        raise NotImplementedError

    def unlock(self, drv) -> None:
        """Clear an alarm lock where the firmware has one (default: none).

        Parameters
        ----------
        drv : MotionDriver
        """

    def set_zero(self, drv, x: float, y: float, z: float) -> None:
        """Tell the board that the finger is now at (x, y, z) in the work frame.

        Parameters
        ----------
        drv : MotionDriver
        x, y, z : float, mm
            The mark, checked against the soft limits already.
        """
        raise NotImplementedError

    def check_travel(self, drv, pts) -> None:
        """Refuse a plan (n x 3, work mm) the board's own travel cannot reach.

        Parameters
        ----------
        drv : MotionDriver
        pts : ndarray (n, 3), mm
            The plan's points in the work frame.
        """

    def check_target(self, drv, target) -> None:
        """Refuse one move's target (work mm) outside the board's travel.

        Where that is known without asking the board (default: not known).

        Parameters
        ----------
        drv : MotionDriver
        target : (float, float, float), mm
            The move's end in the work frame.
        """

    def dwell_line(self, seconds: float) -> str:
        """The line that pauses ``seconds`` once the moves queued have finished (``G4``).

        Parameters
        ----------
        seconds : float, s

        Returns
        -------
        str
        """
        raise NotImplementedError

    def wait_idle(self, drv, timeout: float, poll: float):
        """Wait until motion has really finished (``ok`` only means queued).

        Parameters
        ----------
        drv : MotionDriver
        timeout : float, s
            On ``drv.clock``.
        poll : float, s
            Between status reports, where the firmware is asked for them.

        Returns
        -------
        Status
            Where the axes stand.
        """
        raise NotImplementedError

    def status(self, drv):
        """The state and the work position, as the board reports them.

        Parameters
        ----------
        drv : MotionDriver

        Returns
        -------
        Status
        """
        raise NotImplementedError

    def stop(self, drv, timeout: float) -> str:
        """Stop the axes where they are, as the firmware documents it.

        Parameters
        ----------
        drv : MotionDriver
            Its ``position`` set to None where the stop loses it.
        timeout : float, s
            How long the axes may take to stop.

        Returns
        -------
        str
            What it did, in words (:meth:`MotionDriver.stop`).
        """
        raise NotImplementedError

    def jog_cancel(self, drv) -> None:
        """Cancel a jog where the firmware has jogs (default: none).

        Parameters
        ----------
        drv : MotionDriver
        """

    def blind_step(self, drv, dz: float, feed: float) -> None:
        """Step up ``dz`` mm with the position unknown (relative; bring-up's jog).

        Parameters
        ----------
        drv : MotionDriver
        dz : float, mm
            The step in z (bring-up's: up, positive).
        feed : float, mm/min
        """
        raise NotImplementedError


def first_outside(pts, lo, hi):
    """The first axis on which points (n x 3) leave the box ``lo``..``hi``: (axis, value).

    None if none does (1e-9 mm of slack).
    """
    for i in range(3):
        v0, v1 = float(pts[:, i].min()), float(pts[:, i].max())
        if v0 < lo[i] - 1e-9 or v1 > hi[i] + 1e-9:
            return i, v0 if v0 < lo[i] - 1e-9 else v1
    return None


DIALECTS: dict[str, Dialect] = {}  #: name -> the registered dialect


def register_dialect(dialect: Dialect) -> Dialect:
    """Add a firmware's dialect (an instance of a :class:`Dialect` subclass) by its name.

    Parameters
    ----------
    dialect : Dialect
        An instance with a ``name``; any other under a taken name is refused.

    Returns
    -------
    Dialect
        ``dialect``, now in :data:`DIALECTS`.

    Examples
    --------
    >>> import rig
    >>> rig.register_dialect("grbl")
    Traceback (most recent call last):
    ...
    rig._errors.PlanError: 'grbl' is not a Dialect with a name
    """
    # (replacing a firmware's dialect would change every driver's: refused)
    return register_named(DIALECTS, dialect, Dialect, "dialect")


def dialect_of(name, where: str = "dialect") -> Dialect:
    """The registered dialect ``name`` (a Dialect as given), else a PlanError naming ``where``.

    Parameters
    ----------
    name : str or Dialect
        A registered name (:data:`DIALECTS`), or a Dialect, returned as it is.
    where : str
        What gave the name, for the error ("rig.dialect").

    Returns
    -------
    Dialect

    Examples
    --------
    >>> import rig
    >>> rig.dialect_of("grbl").name, rig.dialect_of("marlin").dwell_line(0.5)
    ('grbl', 'G4 P500')
    >>> rig.dialect_of("smoothie", "rig.dialect")
    Traceback (most recent call last):
    ...
    rig._errors.PlanError: rig.dialect='smoothie' must be 'grbl' or 'marlin'
    """
    return named_of(DIALECTS, name, Dialect, where)
