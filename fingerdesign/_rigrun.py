"""A design's scan on the rig, and its comparison with the prediction.

:func:`scan_design` turns the design's ``[scan]`` into a rig plan and runs it with
:func:`rig.run_scan`; a port named ``"sim"`` is the virtual rig (the design's finger
over braille, :func:`virtual_rig`). :func:`compare_scan` processes a recorded scan
and compares it with the design's predicted image over the same plate and grid.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import rig

from ._cad import cached_build
from ._design import Design, default_design, design_table
from ._errors import DesignError
from ._fit import fit_scan
from ._predict import scan_image
from ._records import plate_of, plate_record
from ._world import Twin, strain_field, virtual_rig

__all__ = ["Bench", "check_ports", "compare_daq", "compare_scan", "plan_for", "scan_design"]

SIM = "sim"
TWIN = Twin()  #: the virtual rig's world by default


def plan_for(design: Design, setup: rig.RigSetup):
    """The rig plan of the design's scan (heights and speeds from the rig setup).

    Parameters
    ----------
    design : Design
    setup : rig.RigSetup
        Its first contact's z, clearance and feeds.

    Returns
    -------
    rig.DiscretePlan or rig.ContinuousPlan
        By ``scan.kind``.

    Examples
    --------
    >>> import fingerdesign as fd, rig
    >>> d = fd.load_design(fd.example("quickscan.toml"))
    >>> plan = fd.plan_for(d, rig.RigSetup())
    >>> plan.count, plan.origin, plan.z_touch
    (72, (8.0, 5.0), -0.5)
    """
    s = design.scan
    common = {
        "origin": s.origin,
        "pitch": s.pitch,
        "z_contact": setup.z_contact,
        "touch_depth": s.touch_depth,
        "clearance": setup.clearance,
    }
    return s.kind.plan_for(s, setup, **common)


def _scan_plate_record(
    out: Path, design: Design, text: str | None, origin, plate=None, resume: bool = False
) -> dict:
    """The plate a scan is of: as recorded (a resume), else as given, else the default.

    ``origin`` is the braille's origin (the first cell's dot 1 position), mm; ``plate`` a
    plate record (:func:`plate_of`: a printed plate). A ``resume`` given another plate
    than its scan's is refused: the scan goes on over the plate it began on.
    """
    given_none = plate is None and text is None and origin is None
    recorded = None
    if (given_none or resume) and (out / "scan.json").exists():
        recorded = rig.read_header(out).get("plate")
    if given_none and recorded:
        return recorded
    if plate is not None:
        plate_of(design, plate)  # a bad record is refused before anything is written
        given = plate
    else:
        given = plate_record(design, text, origin)
    if resume and recorded and given != recorded:
        name = recorded.get("name") or repr(recorded.get("text"))
        raise DesignError(
            f"--resume: the scan in {str(out)!r} is of the plate {name} as recorded; "
            "resume it without --text, --plate and --plate-origin, or scan afresh"
        )
    return given


def check_ports(motion_port, sensor_port, names=("motion_port", "sensor_port")) -> None:
    """Refuse a virtual sensor beside a real controller (it feels the virtual one's motion).

    ``names``: the two ports' names in the message (the command line's options: their
    flags).

    Parameters
    ----------
    motion_port, sensor_port : str
        Serial ports, or ``"sim"``.
    names : (str, str)

    Examples
    --------
    >>> import fingerdesign as fd
    >>> fd.check_ports("sim", "sim"), fd.check_ports("/dev/ttyACM0", "/dev/ttyUSB0")
    (None, None)
    >>> fd.check_ports("/dev/ttyACM0", "sim")
    Traceback (most recent call last):
    ...
    fingerdesign._errors.DesignError: sensor_port='sim' needs motion_port='sim': ...
    """
    if sensor_port == SIM and motion_port != SIM:
        motion, sensor = (f"{n} sim" if n.startswith("--") else f"{n}='sim'" for n in names)
        raise DesignError(
            f"{sensor} needs {motion}: the virtual sensor feels the virtual controller's "
            f"motion, not the rig on {motion_port!r}"
        )


class Bench:
    """The rig's ports for a session: the real ones, or the virtual rig where one is "sim".

    What the bring-up commands (``jog``, ``probe``, ``monitor``) open. The virtual rig's
    world is ``design``'s (default: the demo's finger) over the twin's plate, its first
    contact at z 0 (the rig file's ``z_contact`` is what a probe finds, not the world's
    truth), the finger starting at the setup's mark; on simulated time, or with
    ``realtime`` in real time at ``speedup``.

    Parameters
    ----------
    motion_port, sensor_port : str
        Serial ports, or ``"sim"`` (:func:`check_ports`).
    setup : rig.RigSetup, optional
    design : Design, optional
    speedup : float
    realtime : bool
    names : (str, str)
        The ports' names in a refusal (:func:`check_ports`).

    Examples
    --------
    >>> import fingerdesign as fd
    >>> with fd.Bench("sim", "sim") as bench, bench.motion() as drv:
    ...     drv.dialect.name, drv.status().state
    ('grbl', 'Idle')
    """

    def __init__(self, motion_port=SIM, sensor_port=SIM, setup=None, design=None,
                 speedup: float = 50.0, realtime: bool = False,
                 names=("motion_port", "sensor_port")) -> None:  # fmt: skip
        check_ports(motion_port, sensor_port, names)
        self.motion_port, self.sensor_port = motion_port, sensor_port
        self.setup = setup or rig.RigSetup()
        self.design, self.speedup, self.realtime = design, speedup, realtime
        self.sim = None  #: the virtual rig, while one runs

    def __enter__(self) -> Bench:
        if SIM in (self.motion_port, self.sensor_port):
            design = self.design or default_design()
            self.sim = virtual_rig(
                design, strain_field(design, twin=Twin()), speedup=self.speedup,
                dialect=self.setup.dialect, z_contact=0.0, start=self.setup.mark,
                realtime=self.realtime,
            ).start()  # fmt: skip
        return self

    def motion(self) -> rig.MotionDriver:
        """The motion driver on the controller's port, connected.

        Returns
        -------
        rig.MotionDriver
        """
        port = self.sim.port if self.motion_port == SIM else self.motion_port
        drv = rig.MotionDriver(
            rig.open_port(port, self.setup.motion_baud), self.setup.limits,
            dialect=self.setup.dialect, timeout=self.setup.timeout,
        )  # fmt: skip
        drv.connect()
        return drv

    def sensor(self) -> rig.SensorReader:
        """A reader of the sensor's port.

        Returns
        -------
        rig.SensorReader
        """
        port = self.sim.sensor.port if self.sensor_port == SIM else self.sensor_port
        return rig.SensorReader(rig.open_port(port, self.setup.sensor_baud))

    def __exit__(self, *exc) -> None:
        if self.sim is not None:
            self.sim.stop()
            self.sim = None


def scan_design(
    design: Design,
    out,
    motion_port: str = SIM,
    sensor_port: str = SIM,
    setup: rig.RigSetup | None = None,
    resume: bool = False,
    text: str | None = None,
    plate_origin_mm=None,
    plate: dict | None = None,
    speedup: float = 50.0,
    realtime: bool = False,
    faults: rig.Faults | None = None,
    field=None,
    log=lambda msg: None,
    twin: Twin | None = TWIN,
    rezero: bool = False,
    progress=None,
) -> dict:
    """Scan ``design``'s plate; ports ``"sim"`` run the virtual rig (``faults``).

    The virtual rig runs on simulated time (as fast as this machine goes, the same
    recording at any load), or with ``realtime`` in real time at ``speedup``.

    ``field``: the virtual rig's :class:`StrainField` if already computed (it must be
    of this design and plate); else one is computed over ``twin``'s world (None: the
    prediction's own). The plate is the design's braille (``text`` from
    ``plate_origin_mm``), or a ``plate`` record (:func:`printed_plate`); the scan's
    header keeps it. ``progress(done, total)`` and ``log``: see :func:`rig.run_scan`.

    Parameters
    ----------
    design : Design
    out : path-like
        The scan's directory.
    motion_port, sensor_port : str
        Serial ports, or ``"sim"``.
    setup : rig.RigSetup, optional
        Default: ``rig.RigSetup()``.
    resume : bool
        Go on with the scan in ``out``, over the plate it began on.
    text : str, optional
        Braille text (default ``scan.text``).
    plate_origin_mm : (x, y), optional, mm
        The braille's first dot 1 (or a printed plate's corner), rig coordinates.
    plate : dict, optional
        A plate record, instead of ``text`` and ``plate_origin_mm``.
    speedup : float
        Simulated seconds per real second, with ``realtime``.
    realtime : bool
    faults : rig.Faults, optional
        The virtual rig's.
    field : StrainField, optional
    twin : Twin or None
    log : callable
        ``log(msg)``.
    rezero : bool
        On a resume: the finger was put back at the mark (:func:`rig.run_scan`).
    progress : callable, optional
        ``progress(done, total)``.

    Returns
    -------
    dict
        :func:`rig.run_scan`'s summary.

    Examples
    --------
    An 8-touch window of the quick scan on the virtual rig:

    >>> import pathlib, tempfile, fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 4, "ny": 2})
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "scan"
    >>> summary = fd.scan_design(d, out)  # ports "sim": the virtual rig
    >>> summary["done_now"], summary["kind"]
    (8, 'discrete')
    """
    setup = setup or rig.RigSetup()
    out = Path(out)
    check_ports(motion_port, sensor_port)
    if not (speedup > 0 and speedup < float("inf")):
        raise DesignError(f"speedup={speedup!r} must be > 0 (simulated s per real s)")
    plan = plan_for(design, setup)
    setup.limits.check_plan(plan.points())  # before the virtual world is computed
    if resume and not (out / "scan.json").exists():
        raise rig.RecordError(f"--resume: {str(out)!r} holds no scan to resume")
    plate = _scan_plate_record(out, design, text, plate_origin_mm, plate, resume)
    about = {"design": design_table(design), "plate": plate}
    sim = None
    if SIM in (motion_port, sensor_port):
        if field is None:
            field = strain_field(design, plate=plate, twin=twin)
        sim = virtual_rig(
            design,
            field,
            speedup=speedup,
            faults=faults,
            z_contact=setup.z_contact,
            dialect=setup.dialect,
            start=setup.mark,
            realtime=realtime,
        ).start()
        about["virtual"] = {
            "clock": "realtime" if realtime else "simulated",
            **({"speedup": speedup} if realtime else {}),
            "faults": repr(faults) if faults else None,
        }
        motion_port = sim.port if motion_port == SIM else motion_port
        sensor_port = sim.sensor.port if sensor_port == SIM else sensor_port
    try:
        return rig.run_scan(
            plan,
            out,
            motion_port,
            sensor_port,
            setup=setup,
            resume=resume,
            about=about,
            strips=design.membrane.strips,
            log=log,
            progress=progress,
            rezero=rezero or (resume and sim is not None and motion_port == sim.port),
        )
    finally:
        if sim is not None:
            sim.stop()


def recorded_design(path, design: Design) -> tuple[Design, dict]:
    """``design`` with the recorded plan's grid as its scan, and the recorded plate."""
    rec = rig.ScanRecord(path)
    plan = rec.plan
    g = plan.grid
    scan = replace(
        design.scan,
        kind=plan.kind,
        origin=g.origin,
        pitch=g.pitch,
        nx=g.nx,
        ny=g.ny,
        touch_depth=plan.touch_depth,
    )
    return replace(design, scan=scan), scanned_plate(rec.header, design)


def scanned_plate(header: dict, design: Design) -> dict:
    """The plate record a scan's header keeps (a scan older than that: the design's)."""
    return header.get("plate") or plate_record(design)


def compare_scan(
    path,
    design: Design,
    baseline: str = "history",
    finger=None,
    allow_gaps: bool = False,
    workers=1,
) -> tuple[rig.ScanImages, rig.Comparison]:
    """Process the scan in ``path`` and compare it with ``design``'s predicted image.

    The prediction uses the recorded plan's grid and the recorded plate, so the
    images correspond pixel for pixel before the fine alignment. ``baseline``: see
    :func:`compare_report`. ``allow_gaps``: see
    :func:`rig.process_scan`; ``workers``: see :func:`fit_scan`.

    Parameters
    ----------
    path : path-like
        The scan's directory.
    design : Design
    baseline : str
        One of :data:`rig.BASELINES`; "history" falls back to "global" for a continuous
        scan.
    finger : Finger, optional
        Default: the recorded variant's (:func:`cached_build`).
    allow_gaps : bool
    workers : int or concurrent.futures.Executor

    Returns
    -------
    images : rig.ScanImages
    comparison : rig.Comparison
        With its ``fit`` (:class:`Fit`).

    Examples
    --------
    >>> import pathlib, tempfile, fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 4, "ny": 2})
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "scan"
    >>> _ = fd.scan_design(d, out)
    >>> images, c = fd.compare_scan(out, d)
    >>> images.recorded, c.overall > 0.9, len(c.fit.gauge_factor)
    (8, True, 3)
    """
    baseline = usable_baseline(baseline, rig.read_header(path)["plan"]["kind"])
    images = rig.process_scan(path, baseline=baseline, allow_gaps=allow_gaps)
    variant, plate = recorded_design(path, design)
    return images, _compare(images, variant, plate, finger, str(path), workers=workers)


def compare_daq(
    path,
    design: Design,
    layout: rig.DAQLayout | None = None,
    baseline: str = "history",
    text: str | None = None,
    plate_origin_mm=None,
    finger=None,
    workers=1,
    plate: dict | None = None,
) -> tuple[rig.ScanImages, rig.Comparison]:
    """Process a DAQ recording of the SI's rig and compare it with ``design``'s prediction.

    By :func:`rig.process_daq`, over the layout's grid; ``baseline``: see
    :func:`compare_report`.

    The plate is ``text`` at ``plate_origin_mm`` (the braille's first dot 1, in the
    rig's frame), by default the design's ``scan.text`` and plate origin; or a ``plate``
    record (:func:`printed_plate`).

    Parameters
    ----------
    path : path-like
        The DAQ recording.
    design : Design
    layout : rig.DAQLayout, optional
        Default: ``rig.DAQLayout()``.
    baseline : str
        One of :data:`rig.BASELINES`.
    text : str, optional
    plate_origin_mm : (x, y), optional, mm
    finger : Finger, optional
    workers : int or concurrent.futures.Executor
    plate : dict, optional
        A plate record, instead of ``text`` and ``plate_origin_mm``.

    Returns
    -------
    images : rig.ScanImages
    comparison : rig.Comparison
        With its ``fit`` (:class:`Fit`).

    Examples
    --------
    A DAQ recording laid out as the seed's R code reads it, made here from the
    prediction itself (14 times its strain, each touch 20 samples in), over the quick
    scan's window:

    >>> import numpy as np, pathlib, tempfile, fingerdesign as fd, rig
    >>> d = fd.load_design(fd.example("quickscan.toml"))
    >>> lay = rig.DAQLayout(nx=12, ny=6, origin=(8.0, 5.0), period=60, row_delay=40,
    ...                     skip=0, offset=50)
    >>> strain = fd.predict(d).image  # (strips, ny, nx)
    >>> v = np.full((lay.samples_needed() + 10, 3), 2.5)
    >>> for k, (a, b) in enumerate(lay.touches()):
    ...     r = 30 * (1 + 14 * strain[:, k // 12, k % 12])  # kOhm
    ...     v[a + 20 : a + 40] = 5 * r / (30 + r)
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "scan.csv"
    >>> np.savetxt(path, np.column_stack([np.arange(len(v)) / 500, v]), delimiter=",",
    ...            header="Time,s1,s2,s3", comments="")
    >>> images, c = fd.compare_daq(path, d, lay)
    >>> images.main.shape, round(c.overall, 3)
    ((3, 6, 12), 1.0)
    """
    lay = layout or rig.DAQLayout()
    variant = daq_design(design, lay)
    baseline = usable_baseline(baseline, lay.kind, lay.baseline_samples < lay.period)
    images = rig.process_daq(path, lay, baseline=baseline)
    if plate is None:
        plate = plate_record(variant, text, plate_origin_mm)
    return images, _compare(images, variant, plate, finger, Path(path).name, workers=workers)


def usable_baseline(baseline: str, kind, windowed: bool = True) -> str:
    """``baseline``, or the global one where a "history" has nothing to be read from.

    The history is read from each touch's samples before contact: a continuous scan has
    none, nor a DAQ layout whose per-touch window is not shorter than a touch
    (``windowed`` False). The images say which baseline they have.
    """
    if baseline == "history" and ("history" not in rig.ScanKind.parse(kind, "kind").baselines
                                  or not windowed):  # fmt: skip
        return "global"
    return baseline


def daq_design(design: Design, layout: rig.DAQLayout) -> Design:
    """``design`` with a DAQ layout's grid as its scan."""
    grid = {"kind": layout.kind, "origin": layout.origin, "pitch": layout.pitch}
    return replace(design, scan=replace(design.scan, nx=layout.nx, ny=layout.ny, **grid))


def _compare(
    images, variant: Design, plate: dict, finger, source: str, fit: bool = True, workers=1
) -> rig.Comparison:
    """The measured images against the prediction of ``variant``'s grid over ``plate``."""
    strips = images.main.shape[0]
    if strips != variant.membrane.strips:
        raise rig.RecordError(
            f"{source} holds {strips} strip(s); the design {variant.name!r} has "
            f"membrane.strips={variant.membrane.strips}"
        )
    finger = finger if finger is not None else cached_build(variant)
    predicted = scan_image(variant, finger, plate_of(variant, plate))
    cmp_ = rig.compare_images(images.main, predicted, images.pitch)
    if fit:
        dx, dy = cmp_.shift_mm
        cmp_.fit = fit_scan(images.main, variant, plate, finger, shift_mm=(dx, dy), workers=workers)
    return cmp_
