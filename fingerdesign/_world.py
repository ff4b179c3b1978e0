"""The virtual rig's world: a design's finger over braille, as a strain field.

By default the world is a *twin* (:class:`Twin`): the finger as designed over a plate
as real plates are, with what a prediction does not know: dots of scattered heights,
the plate placed a little off and turned, a contact zero off the rig's, a rig that
gives a little, strips of their own gauge factors. Comparing a scan of it with the
prediction then tests the comparison, which must find those parameters again.

The virtual sensor asks, at every sample, what strain each strip sees with the finger
at machine (x, y) pressed ``depth`` below first contact. strainmodel answers that on
a grid (the design's scan grid with a margin, at a few depths) and the field
interpolates it: bilinear in x and y, linear in depth. On the scan grid at the scan's
touch depth the field is exactly the predicted image, so a discrete scan of the
virtual rig measures what :func:`predict` predicts, through the sensor's physics.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

import strainmodel as sm

from ._cad import Finger, cached_build
from ._depths import placement_for
from ._design import Design
from ._records import plate_of, plate_record
from ._section import footprint, section, sections, solver_kwargs

__all__ = ["StrainField", "Twin", "strain_field"]


@dataclass(frozen=True)
class Twin:
    """What the virtual rig's world has that the prediction does not know (mm, deg).

    ``dot_scatter``: each dot's height is drawn uniformly within +/- this of the
    nominal (the SI: dots differing by ~50 um); ``plate_offset`` and
    ``plate_rotation``: where the plate really lies against where it is said to be;
    ``contact_zero``: how much deeper than commanded every touch is (the rig's z of
    first contact is off by that much); ``compliance``: the rig's own give (the share
    phi of :class:`strainmodel.FixedHeight`); ``gauge_factors``: each strip's factor
    relative to the design's (cycled over the strips). ``thickness`` and
    ``pretension`` (None: the design's) give the twin another membrane; a membrane
    unlike the prediction's changes the strain's shape, not only its scale, so a
    comparison cannot tell it from the gauge factor (see docs/model.md).

    Parameters
    ----------
    dot_scatter : float, mm
    plate_offset : (dx, dy), mm
    plate_rotation : float, deg
    contact_zero : float, mm
    compliance : float, 0..1
    gauge_factors : tuple of float
        Relative to the design's gauge factor, one per strip (cycled).
    thickness : float or None, mm
    pretension : float or None, strain
    seed : int
        Of the dots' scatter.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> twin = fd.Twin()  # what the virtual rig's world has that the prediction lacks
    >>> twin.plate_offset, twin.contact_zero, twin.compliance
    ((0.3, -0.2), 0.04, 0.1)
    >>> d = fd.load_design(fd.example("quickscan.toml"))
    >>> [round(g, 2) for g in twin.strip_gauge_factors(d)]  # the strips differ
    [13.02, 14.0, 14.84]
    """

    dot_scatter: float = 0.05
    plate_offset: tuple[float, float] = (0.3, -0.2)
    plate_rotation: float = 0.5
    contact_zero: float = 0.04
    compliance: float = 0.1
    gauge_factors: tuple[float, ...] = (0.93, 1.0, 1.06)
    thickness: float | None = None
    pretension: float | None = None
    seed: int = 1

    def heights(self, nominal: np.ndarray) -> np.ndarray:
        """The dots' heights as the twin's plate has them: each nominal one, scattered.

        Parameters
        ----------
        nominal : ndarray, mm
            The dots' nominal heights.

        Returns
        -------
        ndarray, mm
            The same draw for every call (``seed``).
        """
        rng = np.random.default_rng(self.seed)
        return nominal + rng.uniform(-self.dot_scatter, self.dot_scatter, nominal.size)

    def design(self, design: Design) -> Design:
        """The design as the twin's world has it: its rig's give, its membrane.

        Parameters
        ----------
        design : Design

        Returns
        -------
        Design
            ``scan.compliance`` the twin's, and its membrane's thickness and pretension where
            it sets them.
        """
        m = design.membrane
        membrane = replace(
            m,
            thickness=m.thickness if self.thickness is None else self.thickness,
            pretension=m.pretension if self.pretension is None else self.pretension,
        )
        return replace(
            design, membrane=membrane, scan=replace(design.scan, compliance=self.compliance)
        )

    def plate(self, plate: sm.BraillePlate) -> sm.BraillePlate:
        """The plate as the twin's world has it: moved, turned, its dots' heights scattered.

        Parameters
        ----------
        plate : strainmodel.BraillePlate
            As the design says it lies.

        Returns
        -------
        strainmodel.BraillePlate
            Turned by ``plate_rotation`` and moved by ``plate_offset``
            (:meth:`~strainmodel.BraillePlate.varied`), each dot's height scattered
            about its own (:meth:`heights`).
        """
        nominal = np.array([c.height for c in plate.caps])  # each dot its own
        return plate.varied(self.plate_offset, self.plate_rotation, self.heights(nominal))

    def strip_gauge_factors(self, design: Design) -> tuple[float, ...]:
        """Each strip's gauge factor in the twin's world: the design's times the strip's own.

        Parameters
        ----------
        design : Design

        Returns
        -------
        tuple of float
            One per strip, ``gauge_factors`` cycled over them (none given: 1).
        """
        g = self.gauge_factors or (1.0,)
        gf = design.membrane.gauge_factor
        return tuple(gf * g[k % len(g)] for k in range(design.membrane.strips))


IDEAL = None  #: no twin: the virtual rig measures exactly the prediction (pipeline tests)


@dataclass(frozen=True)
class StrainField:
    """Strain per strip on a grid: ``values[d, iy, ix, strip]`` at (depths, ys, xs).

    Parameters
    ----------
    xs, ys : ndarray, mm
        The grid, evenly spaced and increasing.
    depths : ndarray, mm
        Below first contact, from 0; evenly spaced and increasing.
    values : ndarray of shape (len(depths), len(ys), len(xs), strips)
        Strain.
    plate : strainmodel.BraillePlate
        The plate as the world has it.
    twin : Twin or None
        What the world hides (None: the prediction's world).

    Examples
    --------
    >>> import fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 4, "ny": 2})
    >>> field = fd.strain_field(d)
    >>> field.values.shape  # (depths, ny, nx, strips) with a margin of pixels around
    (3, 6, 8, 3)
    >>> field([9.0], [6.0], [0.5]).shape  # strain at (x, y) pressed 0.5 mm: one per strip
    (1, 3)
    """

    xs: np.ndarray  #: mm
    ys: np.ndarray  #: mm
    depths: np.ndarray  #: mm below first contact, from 0
    values: np.ndarray
    plate: sm.BraillePlate  #: the plate as the world has it
    twin: Twin | None = None  #: what the world hides (None: the prediction's world)

    def __post_init__(self) -> None:
        """The axes must be evenly spaced (the field interpolates on a regular grid)."""
        for name in ("depths", "ys", "xs"):
            a = np.asarray(getattr(self, name), dtype=float)
            step = np.diff(a)
            if a.size < 2 or not (step > 0).all() or np.ptp(step) > 1e-9 * max(1.0, step[0]):
                raise ValueError(f"StrainField.{name} must be evenly spaced, increasing mm")

    def __call__(self, x, y, depth) -> np.ndarray:
        """Strain of shape (n, strips) at arrays x, y (mm) and depth (mm); 0 off the grid.

        Linear in each of depth, y and x (scipy.ndimage.map_coordinates, order 1). Depth is
        clamped to the grid's deepest level (the scan's touch depth): the soft limits' z
        floor keeps a finger from going much deeper. Above the grid's first level (depth
        0, commanded first contact) the strain falls linearly to none where the world's
        finger first touches: at once for the prediction's world, ``twin.contact_zero``
        higher for a twin's, which touches that much deeper than commanded.
        """
        from scipy.ndimage import map_coordinates

        depth = np.asarray(depth, dtype=float)
        d = np.clip(depth, 0.0, self.depths[-1])
        coords = np.broadcast_arrays(d, np.asarray(y, dtype=float), np.asarray(x, dtype=float))
        at = np.array(  # fractional grid indices
            [
                (a.ravel() - axis[0]) / (axis[1] - axis[0])
                for a, axis in zip(coords, (self.depths, self.ys, self.xs), strict=True)
            ]
        )
        v = self.values
        out = np.column_stack(
            [
                map_coordinates(v[..., k], at, order=1, mode="constant", cval=0.0)
                for k in range(v.shape[-1])
            ]
        ).reshape(-1, v.shape[-1])
        above = depth.ravel() < 0.0
        if above.any():  # above commanded contact: down to none where the finger first touches
            zero = 0.0 if self.twin is None else max(0.0, float(self.twin.contact_zero))
            share = np.clip(1.0 + depth.ravel() / zero, 0.0, 1.0) if zero > 0 else 0.0
            out[above] *= np.broadcast_to(share, above.shape)[above][:, None]
        return out


def strain_field(
    design: Design,
    finger: Finger | None = None,
    text: str | None = None,
    plate_origin=None,
    levels: int = 2,
    margin: int = 2,
    progress=None,
    twin: Twin | None = IDEAL,
    plate: dict | None = None,
) -> StrainField:
    """The strain field of ``design`` over braille ``text`` (placed as :func:`predict` does).

    Or over the plate a ``plate`` record describes (:func:`plate_of`: a printed plate).

    ``levels`` depths between 0 and the scan's touch depth are solved (0 itself is
    no contact: no strain, unless a twin touches deeper than commanded); ``margin``
    grid steps are added around the scan area. ``twin``: the world as a twin has it
    (:class:`Twin`); None: exactly the prediction's world.

    Parameters
    ----------
    design : Design
    finger : Finger, optional
        Default: the design's (:func:`cached_build`).
    text : str, optional
        Braille text (default ``scan.text``).
    plate_origin : (x, y), optional, mm
        As :func:`plate_record`'s ``origin``.
    levels : int
        Depths solved above 0.
    margin : int
        Grid steps added on each side of the scan area.
    progress : callable, optional
        ``progress(done, total)`` after each depth solved.
    twin : Twin or None
    plate : dict, optional
        A plate record, instead of ``text`` and ``plate_origin``.

    Returns
    -------
    StrainField

    Examples
    --------
    >>> import numpy as np, fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 4, "ny": 2})
    >>> field = fd.strain_field(d, twin=None)  # the prediction's own world
    >>> float(field([9.0], [6.0], [-0.5]).max())  # above the plate: nothing
    0.0
    """
    finger = finger if finger is not None else cached_build(design)
    world = design if twin is None else twin.design(design)
    scan, m = world.scan, world.membrane
    prof = section(finger, 0.0, tolerance=1e-4)
    kw = solver_kwargs(world, prof)
    profs = sections(finger, m.strip_offsets, tolerance=1e-4)
    if plate is None:
        plate = plate_record(design, text, plate_origin)
    plate = plate_of(design, plate)
    if twin is not None:
        plate = twin.plate(plate)
    h = scan.pitch
    ox, oy = scan.origin[0] - margin * h, scan.origin[1] - margin * h
    nx, ny = scan.nx + 2 * margin, scan.ny + 2 * margin
    depths = scan.touch_depth * np.arange(levels + 1) / levels
    values = np.zeros((levels + 1, ny, nx, m.strips))
    foot = footprint(finger)
    zero = 0.0 if twin is None else twin.contact_zero
    for k, d in enumerate(depths):
        if d + zero <= 0.0:
            continue  # no contact: no strain
        img = sm.predict_image(
            profs,
            plate,
            (ox, oy),
            h,
            nx,
            ny,
            m.strip_offsets,
            strip_width=m.strip_width,
            footprint=foot,
            placement=placement_for(world, d + zero),
            **kw,
        )
        values[k] = np.moveaxis(img, 0, -1)
        if progress is not None:
            progress(k + 1, levels + 1)
    return StrainField(ox + h * np.arange(nx), oy + h * np.arange(ny), depths, values, plate, twin)


def virtual_rig(
    design: Design,
    field: StrainField | None = None,
    speedup: float = 50.0,
    faults=None,
    model=None,
    z_contact: float = 0.0,
    dialect: str = "grbl",
    start=None,
    settings: dict | None = None,
    work_offset=(0.0, 0.0, 0.0),
    realtime: bool = False,
    later: bool = False,
    reset_on_open: bool = True,
):
    """A virtual GRBL rig with ``design``'s finger over braille: controller and sensor.

    Returns a :class:`rig.VirtualController` (not started); its sensor is ``.sensor`` (port
    paths ``.port`` and ``.sensor.port``). Start it with ``.start()`` and stop it with
    ``.stop()`` (or use ``with``). It runs on simulated time for a host in this process
    that opens its ports with :func:`rig.open_port`, in real time (``speedup``) for any
    other client, and for all with ``realtime``. ``later``: the field is not given yet;
    the sensor starts streaming once it is set (``.sensor.field``), so that the ports can
    be up before the world is computed (its sensor is then the design's, no twin's).
    The board is a stock GRBL 1.1 (``settings`` changes its ``$`` settings) whose axes
    stand at ``start`` when it powers up (default the rig's mark: above the origin at
    ``z_contact`` + 1 mm, where its owner put the finger).

    Parameters
    ----------
    design : Design
    field : StrainField, optional
        The world; default :func:`strain_field` with a default :class:`Twin`.
    speedup : float
        Simulated seconds per real second, where the rig runs in real time.
    faults : rig.Faults, optional
        Faults the controller and sensor inject.
    model : rig.SensorModel, optional
        Default: the design's gauge factor (the twin's per strip), strips of slightly
        different resistance.
    z_contact : float, mm
        The z of first contact.
    dialect : str
        A dialect with a virtual board: ``"grbl"`` or ``"marlin"``.
    start : (x, y, z), optional, mm
        Where the axes stand at power-up.
    settings : dict, optional
        GRBL ``$`` settings unlike the stock ones.
    work_offset : (x, y, z), mm
        The G54 work offset the board holds.
    realtime : bool
        Pace every client by the wall clock.
    later : bool
        The field is set later (``.sensor.field``).
    reset_on_open : bool
        Opening the port resets the board.

    Returns
    -------
    rig.VirtualController
        Not started.

    Examples
    --------
    >>> import fingerdesign as fd, rig
    >>> d = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 4, "ny": 2})
    >>> with fd.virtual_rig(d) as sim:
    ...     drv = rig.MotionDriver(rig.open_port(sim.port, 115200), rig.SoftLimits())
    ...     drv.connect()
    ...     drv.close()
    "Grbl 1.1h ['$' for help]"
    """
    import rig

    if field is None and not later:
        field = strain_field(design, twin=Twin())
    m = design.membrane
    if model is None:
        r0 = rig.SensorModel().r0  # strips differ a little, as made by hand
        twin = None if field is None else field.twin
        model = rig.SensorModel(
            gauge_factor=m.gauge_factor if twin is None else twin.strip_gauge_factors(design),
            r0=tuple(r0[k % len(r0)] + 2.0 * (k // len(r0)) for k in range(m.strips)),
        )
    sensor = rig.VirtualSensor(field, model, z_contact=z_contact, faults=faults)
    if start is None:
        start = (0.0, 0.0, z_contact + 1.0)
    return rig.VirtualController(
        dialect=dialect,
        speedup=speedup,
        faults=faults,
        sensor=sensor,
        start=start,
        settings=settings,
        work_offset=work_offset,
        realtime=realtime,
        reset_on_open=reset_on_open,
    )
