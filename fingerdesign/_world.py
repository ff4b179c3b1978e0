"""The virtual rig's world: a design's finger over braille, as a strain field.

The virtual sensor asks, at every sample, what strain each strip sees with the finger
at machine (x, y) pressed ``depth`` below first contact. strainmodel answers that on
a grid (the design's scan grid with a margin, at a few depths) and the field
interpolates it: bilinear in x and y, linear in depth. On the scan grid at the scan's
touch depth the field is exactly the predicted image, so a discrete scan of the
virtual rig measures what :func:`predict` predicts, through the sensor's physics.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

import strainmodel as sm

from ._cad import Finger, build
from ._design import Design
from ._predict import DOT, braille_plate
from ._section import section, sections, solver_kwargs

__all__ = ["StrainField", "strain_field"]


@dataclass(frozen=True)
class StrainField:
    """Strain per strip on a grid: ``values[d, iy, ix, strip]`` at (depths, ys, xs)."""

    xs: np.ndarray  #: mm
    ys: np.ndarray  #: mm
    depths: np.ndarray  #: mm below first contact, from 0
    values: np.ndarray
    plate: sm.BraillePlate

    def __call__(self, x, y, depth) -> np.ndarray:
        """Strain of shape (n, strips) at arrays x, y (mm) and depth (mm); 0 off the grid.

        Depth is clamped to the grid's deepest level (the scan's touch depth): the
        soft limits' z floor keeps a finger from going much deeper.
        """
        d = np.clip(np.asarray(depth, dtype=float), 0.0, self.depths[-1])
        pts = np.column_stack(np.broadcast_arrays(d, np.asarray(y, float), np.asarray(x, float)))
        return self._interp(pts)

    @cached_property
    def _interp(self):
        from scipy.interpolate import RegularGridInterpolator

        return RegularGridInterpolator(
            (self.depths, self.ys, self.xs), self.values, bounds_error=False, fill_value=0.0
        )


def strain_field(
    design: Design,
    finger: Finger | None = None,
    text: str | None = None,
    plate_origin=None,
    levels: int = 2,
    margin: int = 2,
    progress=None,
) -> StrainField:
    """The strain field of ``design`` over braille ``text`` (placed as :func:`predict` does).

    ``levels`` depths between 0 and the scan's touch depth are solved (0 itself is
    no contact: no strain); ``margin`` grid steps are added around the scan area.
    """
    finger = finger if finger is not None else build(design)
    scan, m = design.scan, design.membrane
    prof = section(finger, 0.0, tolerance=1e-4)
    kw = solver_kwargs(finger, prof)
    profs = sections(finger, m.strip_offsets, tolerance=1e-4)
    plate = braille_plate(design, text, plate_origin)
    h = scan.pitch
    ox, oy = scan.origin[0] - margin * h, scan.origin[1] - margin * h
    nx, ny = scan.nx + 2 * margin, scan.ny + 2 * margin
    depths = scan.touch_depth * np.arange(levels + 1) / levels
    values = np.zeros((levels + 1, ny, nx, m.strips))
    for k, d in enumerate(depths[1:], start=1):
        img = sm.predict_image(
            profs,
            plate,
            (ox, oy),
            h,
            nx,
            ny,
            m.strip_offsets,
            strip_width=m.strip_width,
            min_lift=DOT.height - d,
            **kw,
        )
        values[k] = np.moveaxis(img, 0, -1)
        if progress is not None:
            progress(k, levels)
    return StrainField(ox + h * np.arange(nx), oy + h * np.arange(ny), depths, values, plate)


def virtual_rig(
    design: Design,
    field: StrainField | None = None,
    speedup: float = 20.0,
    faults=None,
    model=None,
    z_contact: float = 0.0,
    dialect: str = "grbl",
):
    """A virtual GRBL rig with ``design``'s finger over braille: controller and sensor.

    Returns a started :class:`rig.VirtualController`; its sensor is ``.sensor`` (port
    paths ``.port`` and ``.sensor.port``). Stop it with ``.stop()`` (or use ``with``).
    """
    import rig

    field = field if field is not None else strain_field(design)
    m = design.membrane
    if model is None:
        r0 = rig.SensorModel().r0  # strips differ a little, as made by hand
        model = rig.SensorModel(
            gauge_factor=m.gauge_factor,
            r0=tuple(r0[k % len(r0)] + 2.0 * (k // len(r0)) for k in range(m.strips)),
        )
    sensor = rig.VirtualSensor(field, model, z_contact=z_contact, faults=faults)
    return rig.VirtualController(dialect=dialect, speedup=speedup, faults=faults, sensor=sensor)
