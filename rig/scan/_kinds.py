"""Scan kinds as objects: what a kind of scan is made of, how it runs, lasts and images.

A kind is a subclass of :class:`ScanKind` registered by name (:func:`register_scan_kind`);
the plans, the preflight, the runner, the recording and the processing ask it, never
its name. The two built in (the SI's discrete grid of touches and its continuous
raster) are defined with their plans (:mod:`rig.scan._plans`); their images are made in
:mod:`rig.processing._analysis`, which sets their :attr:`ScanKind.imager`.
"""

from __future__ import annotations

import dataclasses
import reprlib
from typing import ClassVar

from .._errors import PlanError
from .._named import named_of, register_named

__all__ = ["SCAN_KINDS", "ScanKind", "register_scan_kind", "scan_kind_of"]

SCAN_KINDS: dict = {}  #: name -> the registered kind


class ScanKind:
    """A kind of scan: its items, events, plan, run step, duration and images.

    Subclass it (set the class attributes, implement :meth:`run`, :meth:`duration` and
    :meth:`plan_for`), give it an :attr:`imager`, and register an instance. A kind
    equals its name (``plan.kind == "discrete"``); ``ScanKind.DISCRETE`` and
    ``ScanKind.CONTINUOUS`` are the built-in ones.

    Examples
    --------
    >>> import rig
    >>> k = rig.scan_kind_of("continuous")
    >>> k.unit, k.item, k.main_image, k.plan_type.__name__
    ('lines', 'line', 'forward', 'ContinuousPlan')
    >>> k is rig.ScanKind.CONTINUOUS, k == "continuous", sorted(rig.SCAN_KINDS)
    (True, True, ['continuous', 'discrete'])
    """

    name: ClassVar[str] = ""  #: as scan.json and a design file name it
    item: ClassVar[str] = ""  #: what the scan is made of, one (its events' prefix)
    unit: ClassVar[str] = ""  #: the same, counted ("touches")
    images: ClassVar[tuple[str, ...]] = ()  #: the images it makes, the one it is read by first
    baselines: ClassVar[tuple[str, ...]] = ("global",)  #: the baselines its imaging offers
    #: bytes of events.jsonl per item (:func:`~rig.scan_resources`)
    event_bytes: ClassVar[int] = 500
    plan_type: ClassVar[type | None] = None  #: its plan class
    #: ``imager(rec, volts, r0, options)``: a recording's images (:class:`Imaged`), set
    #: where images are made
    imager = None

    def __repr__(self) -> str:
        return f"<scan kind {self.name}>"

    def __str__(self) -> str:
        return self.name

    def __eq__(self, other) -> bool:
        """A kind equals its name and itself."""
        if isinstance(other, str):
            return self.name == other
        return self is other

    def __hash__(self) -> int:
        return hash(self.name)

    def __reduce__(self):
        return (scan_kind_of, (self.name,))  # the registered kind again, not a copy

    @classmethod
    def parse(cls, value, where: str = "kind") -> ScanKind:
        """``value`` as a registered kind (:func:`scan_kind_of`).

        Parameters
        ----------
        value : str or ScanKind
            The kind's name.
        where : str
            The field that named it, for the message.

        Returns
        -------
        ScanKind
            The registered kind.
        """
        return scan_kind_of(value, where)

    @property
    def value(self) -> str:
        """Its name (as the enum of kinds this replaced gave it).

        Returns
        -------
        str
            The kind's name.
        """
        return self.name

    @property
    def main_image(self) -> str:
        """The image a scan of this kind is read by.

        Returns
        -------
        str
            The first of :attr:`images`.
        """
        return self.images[0]

    def run(self, run, item) -> None:
        """Do one item of the plan on the rig (the runner calls it, retrying on a timeout).

        Parameters
        ----------
        run : rig.scan.KindStep
            What the step may do: ``run.plan``, ``run.event``, ``run.move``,
            ``run.idle``, ``run.dwell``, ``run.go_clear``, ``run.wait_samples`` and
            ``run.recorded``; a move outside the plan's points (what the preflight
            checked) is refused.
        item : object
            One of ``plan.items()``; its ``index`` names it in the events, which are
            ``<item>_start`` and ``<item>_done`` around it.
        """
        raise PlanError(f"scan kind {self.name!r} has no run step")

    def duration(self, plan, machine, setup) -> float:
        """How long ``plan`` takes on ``machine`` with ``setup``'s feeds.

        Parameters
        ----------
        plan : object
            A plan of this kind.
        machine : rig.Machine
            The board's rates and accelerations.
        setup : rig.RigSetup
            The bench (its travel feed).

        Returns
        -------
        float, s
            The scan's time without its baseline.
        """
        return plan.duration(machine)

    def plan_for(self, scan, setup, **common):
        """The plan of this kind a design's ``[scan]`` table asks for on ``setup``.

        Parameters
        ----------
        scan : object
            The table's values (``nx``, ``ny``, ``pitch``, ``dwell``, ``period``).
        setup : rig.RigSetup
            The bench (its feeds).
        **common
            The plan's fields shared by every kind (origin, pitch, heights).

        Returns
        -------
        object
            A plan of :attr:`plan_type`.
        """
        raise PlanError(f"scan kind {self.name!r} makes no plan of a design file's [scan]")

    def check_events(self, rec, plan) -> None:
        """Refuse a recording whose events disagree with its plan (default: none checked).

        Parameters
        ----------
        rec : rig.ScanRecord
            The recording.
        plan : object
            The plan its scan.json holds.
        """

    def image(self, rec, volts, r0, options):
        """A recording's images by this kind's :attr:`imager`.

        Parameters
        ----------
        rec : rig.ScanRecord
            The recording.
        volts : array-like of shape (samples, strips), V
            Its samples as the divider's voltages.
        r0 : callable
            ``r0(session)``: the strips' global baseline resistances (kOhm) of a session.
        options : dict
            The processing's options: baseline, cutoff_hz, r_ref, v_supply.

        Returns
        -------
        object
            What the imager gives (:class:`rig.processing._analysis.Imaged`).
        """
        if self.imager is None:
            raise PlanError(f"scan kind {self.name!r} has no imaging: set its imager")
        return self.imager(rec, volts, r0, options)


def register_scan_kind(kind: ScanKind) -> ScanKind:
    """Add a kind of scan (an instance of a :class:`ScanKind` subclass) by its name.

    Parameters
    ----------
    kind : ScanKind
        The kind; any other under a taken name is refused.

    Returns
    -------
    ScanKind
        ``kind``.

    Examples
    --------
    >>> import rig
    >>> rig.register_scan_kind("spiral")
    Traceback (most recent call last):
    ...
    rig._errors.PlanError: 'spiral' is not a ScanKind with a name
    """
    if isinstance(kind, ScanKind):
        _check_kind(kind)
    return register_named(SCAN_KINDS, kind, ScanKind, "scan kind")


#: the runner's own events' prefixes: no kind's items may be called so
RESERVED_ITEMS = ("baseline", "fwd", "back", "session", "move", "retry", "finished", "stopped")


def _check_kind(kind: ScanKind) -> None:
    """Refuse a kind the runner and the recording could not take, naming what is wrong."""
    name = reprlib.repr(kind.name)
    item = kind.item
    if not (isinstance(item, str) and item.isidentifier() and item not in RESERVED_ITEMS):
        raise PlanError(
            f"scan kind {name}: item={reprlib.repr(item)} must be a name of its own (not one "
            f"of the runner's events: {', '.join(RESERVED_ITEMS)})"
        )
    if not (isinstance(kind.unit, str) and kind.unit and kind.images):
        raise PlanError(f"scan kind {name} must say its unit and the images it makes")
    plan = kind.plan_type
    if not (isinstance(plan, type) and dataclasses.is_dataclass(plan)):
        raise PlanError(f"scan kind {name}: plan_type={plan!r} must be a plan's dataclass")
    for other in SCAN_KINDS.values():
        if other.plan_type is plan and other.name != kind.name:
            raise PlanError(
                f"scan kind {name}: its plan class {plan.__name__} is the {other.name!r} "
                "kind's (a plan's kind is its class's)"
            )


def scan_kind_of(name, where: str = "kind") -> ScanKind:
    """The registered kind ``name`` (a ScanKind as given), else a PlanError naming ``where``.

    Parameters
    ----------
    name : str or ScanKind
        The kind's name.
    where : str
        The field that named it, for the message.

    Returns
    -------
    ScanKind
        The registered kind.

    Examples
    --------
    >>> import rig
    >>> rig.scan_kind_of("discrete").unit
    'touches'
    >>> rig.scan_kind_of("spiral", "plan.kind")
    Traceback (most recent call last):
    ...
    rig._errors.PlanError: plan.kind='spiral' must be 'discrete' or 'continuous'
    """
    kind = named_of(SCAN_KINDS, name, ScanKind, where)
    if SCAN_KINDS.get(kind.name) is not kind:  # (a recording of it could not be read back)
        raise PlanError(f"{where}: the scan kind {kind!r} is not registered (register_scan_kind)")
    return kind
