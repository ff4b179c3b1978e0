"""The rig's setup: its ports, speeds, soft limits and how it finds its zero.

:class:`RigSetup` is one bench as a rig file describes it; :func:`open_port` opens
its ports and :func:`establish_position` makes the finger's position known (home, or
the mark) before anything moves.
"""

from __future__ import annotations

import numbers
import reprlib
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from .._checks import MIN_FEED, _finite, _several
from .._clock import clock_of
from .._errors import ConnectionLost, PlanError, PositionLost
from .._files import read_toml
from .._limits import SoftLimits
from ..dialects import dialect_of
from ._driver import MotionDriver

__all__ = ["RigSetup", "default_limits", "establish_position", "open_port", "toml_table"]


def default_limits(z_contact: float = 0.0) -> dict:
    """The default soft limits around first contact at ``z_contact`` (mm).

    A braille plate's dots are 0.7 mm tall, so the
    floor keeps the finger 0.05 mm above its base.

    Parameters
    ----------
    z_contact : float, mm
        Where the finger first touches the plate.

    Returns
    -------
    dict
        :class:`rig.SoftLimits`' fields: ``x``, ``y``, ``z`` (low, high) and
        ``z_floor``, mm.
    """
    zc = float(z_contact)
    return {
        "x": (-5.0, 105.0),
        "y": (-5.0, 105.0),
        "z": (zc - 5.0, zc + 20.0),
        "z_floor": zc - 0.65,
    }


#: (name, unit, low, high) of the setup's bounded numbers: low excluded, high included.
#: Beyond these a bench is mistyped (an hour's poll would hang every wait; the feeds and
#: the lift are checked against the board and the limits before a scan, too).
_BOUNDS = (
    ("feed", "mm/min", 0.0, 100_000.0),
    ("sweep_feed", "mm/min", 0.0, 100_000.0),
    ("timeout", "s", 0.0, 600.0),
    ("clearance", "mm", 0.0, 100.0),
    ("baseline_s", "s", 0.0, 600.0),
    ("poll", "s", 0.0, 1.0),
    ("mark_tolerance", "mm", 0.0, 10.0),
)


def _limits(table: dict | None, z_contact: float) -> SoftLimits:
    """Soft limits from a mapping (a file's table).

    What it names, and the defaults at ``z_contact`` for the rest.
    """
    if not isinstance(table, dict | None):
        raise PlanError(f"rig.limits={table!r} must be a table of x, y, z, z_floor")
    lim = default_limits(z_contact)
    for k, v in (table or {}).items():
        if k not in lim:
            raise PlanError(f"rig.limits.{k}: unknown key (x, y, z, z_floor)")
        if k == "z_floor":
            lim[k] = _finite(f"rig.limits.{k}", v, "mm")
            continue
        lim[k] = _several(f"rig.limits.{k}", v, "[low, high]")
    return SoftLimits(**lim)


@dataclass(frozen=True)
class RigSetup:
    """The bench: limits, heights, speeds, ports' settings (mm, mm/min, s).

    Parameters
    ----------
    limits : SoftLimits or dict, optional
        Default :func:`default_limits` at ``z_contact``; a mapping sets the axes it names.
    z_contact : float, mm
        The z at which the finger first touches the plate.
    clearance : float, mm
        The lift above first contact between touches.
    feed : float, mm/min
        Travel and touch feed (stock GRBL's maximum rate).
    sweep_feed : float, mm/min
        Continuous sweeps' feed (SI: 33 mm in 50 s).
    dialect : str or Dialect
        The controller's firmware (:data:`rig.DIALECTS`); kept by its name.
    motion_baud, sensor_baud : int, baud
        The controller's and the sensor's ports.
    timeout : float, s
        For any one controller answer.
    retries : int
        Per touch or line, after a lost or garbled reply.
    baseline_s : float, s
        Sensor time recorded before the first touch (per session).
    zero : {"auto", "home", "mark"}
        How the position is established at each session's start: "home" (the board's
        homing cycle; needs $22=1), "mark" (the finger stands at ``mark`` when the scan
        starts: its owner put it there), or "auto": home a GRBL board with $22=1, else
        mark.
    mark : (float, float, float), mm, optional
        The mark, in the plan's frame; default above the origin at clearance height.
    poll : float, s
        Status polling while waiting for motion to finish.
    mark_tolerance : float, mm
        How far from the mark a board that kept its position (not reset by the port's
        opening) may say the finger is when a scan takes its zero there.
    max_lost : float
        The share of the sensor's frames a scan may lose (dropped or corrupted) before it
        stops, in 0..1.

    Examples
    --------
    >>> import rig
    >>> s = rig.RigSetup(z_contact=2.0)
    >>> s.feed, s.limits.z_floor  # the floor follows first contact, 0.65 mm below it
    (500.0, 1.35)
    >>> rig.RigSetup(feed=-3)
    Traceback (most recent call last):
    ...
    rig._errors.PlanError: rig.feed=-3 mm/min must be a number > 0 and <= 100000
    """

    #: default: :func:`default_limits` at z_contact; a mapping sets the axes it names
    limits: SoftLimits | dict | None = None
    z_contact: float = 0.0  #: z at which the finger first touches the plate
    clearance: float = 1.0  #: lift above first contact between touches
    feed: float = 500.0  #: travel and touch feed, mm/min (stock GRBL's maximum rate)
    sweep_feed: float = 39.6  #: continuous sweeps (SI: 33 mm in 50 s)
    dialect: str = "grbl"  #: the controller's firmware (:data:`rig.DIALECTS`)
    motion_baud: int = 115200
    sensor_baud: int = 500000
    timeout: float = 5.0  #: for any one controller answer
    retries: int = 3  #: per touch or line, after a lost or garbled reply
    baseline_s: float = 1.0  #: sensor time recorded before the first touch (per session)
    #: how the position is established at each session's start: "home" (the board's
    #: homing cycle; needs $22=1), "mark" (the finger stands at ``mark`` when the scan
    #: starts: its owner put it there), or "auto": home a GRBL board with $22=1, else mark
    zero: str = "auto"
    #: the mark, in the plan's frame (mm); default above the origin at clearance height
    mark: tuple[float, float, float] | None = None
    poll: float = 0.05  #: status polling while waiting for motion to finish
    #: how far from the mark a board that kept its position (not reset by the port's
    #: opening) may say the finger is when a scan takes its zero there, mm
    mark_tolerance: float = 0.05
    #: the share of the sensor's frames a scan may lose (dropped or corrupted) before it
    #: stops: 1 %, at 500 Hz five frames a second, which the seed's touches (a peak over
    #: hundreds of samples) shrug off; more means a busy host or a bad cable
    max_lost: float = 0.01

    def __post_init__(self) -> None:
        zc = _finite("rig.z_contact", self.z_contact, "mm")
        if abs(zc) > 1000.0:
            raise PlanError(f"rig.z_contact={zc:g} mm must lie in -1000..1000 mm")
        if not isinstance(self.limits, SoftLimits):
            object.__setattr__(self, "limits", _limits(self.limits, self.z_contact))
        for name, unit, low, high in _BOUNDS:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not low < v <= high:
                raise PlanError(
                    f"rig.{name}={v!r} {unit} must be a number > {low:g} and <= {high:g}"
                )
        for name in ("feed", "sweep_feed"):  # (a feed of 1e-300 planned for 1e296 hours)
            if getattr(self, name) < MIN_FEED:
                raise PlanError(
                    f"rig.{name}={getattr(self, name)!r} mm/min must be at least {MIN_FEED:g} "
                    f"mm/min (F{MIN_FEED:g}: the slowest a G-code line can say)"
                )
        # a registered firmware's name (a Dialect given is kept by its name: JSON)
        object.__setattr__(self, "dialect", dialect_of(self.dialect, "rig.dialect").name)
        for name in ("motion_baud", "sensor_baud"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Integral) or not 50 <= v <= 4e6:
                raise PlanError(f"rig.{name}={v!r} baud must be a whole number in 50..4000000")
        r = self.retries
        if isinstance(r, bool) or not isinstance(r, numbers.Integral) or not 0 <= r <= 100:
            raise PlanError(f"rig.retries={r!r} must be a whole number in 0..100")
        v = self.max_lost
        if not (isinstance(v, int | float) and not isinstance(v, bool) and 0 <= v < 1):
            raise PlanError(f"rig.max_lost={v!r} must be a fraction of the frames, 0 <= x < 1")
        if self.zero not in ("auto", "home", "mark"):
            raise PlanError(f"rig.zero={self.zero!r} must be 'auto', 'home' or 'mark'")
        if self.mark is None:
            object.__setattr__(self, "mark", (0.0, 0.0, self.z_contact + self.clearance))
        object.__setattr__(self, "mark", _several("rig.mark", self.mark, "[x, y, z]"))

    @classmethod
    def from_toml(cls, path) -> RigSetup:
        """A ``[rig]`` table (and ``[rig.limits]``) from a TOML file; unknown keys refused.

        Limits the table leaves out keep the defaults' (:func:`default_limits` at the
        file's z_contact: a file that sets only x and y still has the z floor).

        Parameters
        ----------
        path : str or path-like
            The rig file.

        Returns
        -------
        RigSetup
        """
        return cls(**toml_table(path, "rig", cls, renamed={"home": "zero"}))

    def as_dict(self) -> dict:
        """The setup as plain data (its limits a mapping too), as a recording's header keeps it.

        Returns
        -------
        dict
        """
        d = asdict(self)
        d["limits"] = asdict(self.limits)
        return d


def toml_table(path, name: str, cls, renamed: dict | None = None) -> dict:
    """The ``[name]`` table of a TOML file (or the whole file) for dataclass ``cls``.

    An unreadable file or a key ``cls`` lacks is a PlanError naming the file (a key that was
    ``renamed`` says what it became).

    Parameters
    ----------
    path : path-like
        The TOML file.
    name : str
        The table (``"rig"``, ``"daq"``); a file without it is the table itself.
    cls : type
        The dataclass whose fields the table may hold.
    renamed : dict of str to str, optional
        Old key -> its new name, refused saying so.

    Returns
    -------
    dict
        The table's keys and values.
    """
    p = Path(path)
    data, _ = read_toml(p, f"{name} file", PlanError)
    table = data.get(name, data)
    if not isinstance(table, dict):  # (``rig = 5``: a value, not the table)
        raise PlanError(
            f"{name} file {p.name}: {name} must be a table ([{name}] and its keys), "
            f"not {reprlib.repr(table)}"
        )
    for old, new in (renamed or {}).items():
        if old in table:
            raise PlanError(
                f"{name} file {p.name}: {name}.{old} is now {name}.{new} "
                "('auto', 'home' or 'mark'; stock GRBL cannot home)"
            )
    bad = sorted(set(table) - {f.name for f in fields(cls)})
    if bad:
        raise PlanError(f"{name} file {p.name}: unknown key(s) {', '.join(bad)}")
    return table


def open_port(url: str, baud: int):
    """A rig port (a device path or a pyserial URL) opened at ``baud``.

    A ConnectionLost naming it if it cannot be. The port of a virtual rig in this process
    on simulated time is introduced to the rig's clock before it opens (:func:`clock_of`),
    so that the rig waits for this host from the start.

    Parameters
    ----------
    url : str
        A device path or a pyserial URL.
    baud : int, baud

    Returns
    -------
    serial.Serial
        Open, with a read timeout of 0.02 s.

    Examples
    --------
    >>> import rig
    >>> with rig.VirtualController() as board:
    ...     port = rig.open_port(board.port, 115200)
    ...     port.close()
    >>> rig.open_port("/no/such/port", 115200)
    Traceback (most recent call last):
    ...
    rig._errors.ConnectionLost: cannot open port '/no/such/port': ...
    """
    import serial

    try:
        port = serial.serial_for_url(url, baudrate=baud, timeout=0.02, do_not_open=True)
        clock_of(url).attach(port)
        port.open()
        return port
    except (serial.SerialException, ValueError) as err:
        raise ConnectionLost(f"cannot open port {url!r}: {err}") from err


def establish_position(
    drv: MotionDriver,
    setup: RigSetup,
    resume: bool = False,
    rezero: bool = True,
    check_mark: bool = False,
) -> None:
    """Know where the finger is before anything moves.

    Home, or take the mark as ``setup.zero`` says.

    Parameters
    ----------
    drv : MotionDriver
        Connected.
    setup : RigSetup
        Its ``zero``, ``mark`` and ``mark_tolerance``.
    resume : bool
        A resumed scan: a board that cannot home then needs ``rezero``.
    rezero : bool
        The owner's word that the finger is back at the mark (on a resume).
    check_mark : bool
        A scan's: a board that kept its position over the port's opening (not reset by
        it) must say that the finger stands at the mark, within ``setup.mark_tolerance``:
        else a PositionLost says where it is and how to get it there.

    Examples
    --------
    A stock board cannot home: the finger is where its owner put it, the setup's mark.

    >>> import rig
    >>> with rig.VirtualController(speedup=20, start=(0, 0, 1)) as board:
    ...     drv = rig.MotionDriver(rig.open_port(board.port, 115200), rig.SoftLimits())
    ...     _ = drv.connect()
    ...     rig.establish_position(drv, rig.RigSetup())
    ...     drv.position
    ...     drv.close()
    (0.0, 0.0, 1.0)
    """
    mode = setup.zero
    if mode == "auto":  # a printer's G28 drives z to its endstop, through a plate on
        # its bed: only a GRBL rig that has homing switches homes unasked
        mode = "home" if drv.homing_enabled and drv.dialect.homes_unasked else "mark"
    if mode == "home":
        drv.home()  # GRBL takes $H in alarm (homing enabled starts in alarm)
        return
    if resume and not rezero:
        mx, my, mz = setup.mark
        raise PositionLost(
            f"the board was reset when its port opened and it cannot home ({drv.no_homing}): "
            f"its position is lost. Put the finger back at the mark ({mx:g}, {my:g}, {mz:g}) "
            "mm (fingerdesign jog), then resume with --rezero"
        )
    drv.unlock()  # homing off: a board in alarm (a reset in motion) is unlocked
    if drv.dialect.keeps_position and check_mark and not drv.reset_by_open:
        _at_the_mark(drv, setup)  # it kept its position: it knows where the finger is
    drv.set_zero(*setup.mark)


def _at_the_mark(drv: MotionDriver, setup: RigSetup) -> None:
    """Refuse to take the zero at the mark where the board says the finger is elsewhere."""
    s = drv.status()
    off = max(abs(a - b) for a, b in zip((s.x, s.y, s.z), setup.mark, strict=True))
    if off > setup.mark_tolerance:
        mx, my, mz = setup.mark
        raise PositionLost(
            f"the board says the finger is at x {s.x:.3f} y {s.y:.3f} z {s.z:.3f} mm, "
            f"{off:.3f} mm from the rig's mark ({mx:g}, {my:g}, {mz:g}) mm (more than "
            f"rig.mark_tolerance={setup.mark_tolerance:g} mm): move it to the mark first "
            f"(fingerdesign jog: to {mx:g} {my:g} {mz:g}), then scan"
        )
