"""The finger's bottom in 3-D (:class:`Footprint`).

What a rigid finger rests on, and the lift each braille dot under it gives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._errors import ParameterError, check_finite, check_positive
from ._geometry import cap_lifts
from ._offset import erode_ceiling
from ._profile import Profile

__all__ = ["Footprint"]


@dataclass(frozen=True)
class Footprint:
    """The finger's bottom in 3-D: what a rigid finger rests on.

    Bands of y (finger coordinates, mm) over each of which its section is one
    profile. A finger whose bottom does not change along y is one band
    (:meth:`uniform`).

    Parameters
    ----------
    bands : sequence of (y0, y1, Profile)
        y0 <= y1, mm. They may overlap (the lift is the highest a band gives); at
        least one.

    Examples
    --------
    >>> import strainmodel as sm
    >>> fp = sm.Footprint.uniform(sm.notch_profile(5.0), length=20.0)
    >>> [(y0, y1) for y0, y1, _ in fp.bands]
    [(-10.0, 10.0)]
    """

    bands: tuple

    def __post_init__(self) -> None:
        bands = tuple(self.bands)
        if not bands:
            raise ParameterError("Footprint.bands is empty: give (y0, y1, Profile) bands")
        out = []
        for k, band in enumerate(bands):
            try:
                y0, y1, prof = band
            except (TypeError, ValueError) as err:
                raise ParameterError(
                    f"Footprint band {k}: {band!r} must be (y0, y1, Profile)"
                ) from err
            if not isinstance(prof, Profile):
                raise ParameterError(f"Footprint band {k}: {prof!r} is not a Profile")
            y0 = check_finite(f"Footprint band {k} y0", y0)
            y1 = check_finite(f"Footprint band {k} y1", y1)
            if y1 < y0:
                raise ParameterError(f"Footprint band {k}: y0={y0:g} mm must be <= y1={y1:g} mm")
            out.append((y0, y1, prof))
        object.__setattr__(self, "bands", tuple(out))

    @classmethod
    def uniform(cls, profile: Profile, length: float) -> Footprint:
        """A finger of one section along its whole ``length`` (mm), centred on y = 0.

        Parameters
        ----------
        profile : Profile
            The finger's section.
        length : float, mm
            > 0.

        Returns
        -------
        Footprint
            One band, y = -length/2..length/2.
        """
        half = check_positive("length", length) / 2.0
        return cls(((-half, half, profile),))

    @property
    def base(self) -> float:
        """The lift on the bare plate (the finger's lowest point resting on it), mm."""
        return max(-float(p.lower(p.x).min()) for _, _, p in self.bands)

    def eroded(self, offset: float, tolerance: float) -> Footprint:
        """The footprint the midline of a membrane ``2 * offset`` thick sees.

        Each band's section eroded by ``offset`` and moved down as much (so that lifts
        keep their meaning: the finger's height above the plate).

        Parameters
        ----------
        offset : float, mm
            The membrane's half thickness.
        tolerance : float, mm
            The eroded corners' arcs sampled to this chord error.

        Returns
        -------
        Footprint
            A new footprint; this one where ``offset`` <= 0.
        """
        if offset <= 0:
            return self

        return Footprint(
            tuple(
                (y0, y1, erode_ceiling(p, offset, tolerance).shifted(dz=-offset))
                for y0, y1, p in self.bands
            )
        )

    def dot_lifts(self, plate, y: float, xs: np.ndarray, offset: float = 0.0):
        """The riding lift each dot alone gives with the finger centred at (xs, y).

        For each dot near enough, the highest over the bands of the lift its section
        nearest its centre (the tallest the band sees: caps of one sphere nest) gives,
        exactly (arcs not sampled).

        Parameters
        ----------
        plate : BraillePlate
        y : float, mm
        xs : array_like of shape (n,), mm
            The finger's x positions.
        offset : float, mm
            A membrane's half thickness: the dots are grown by it (the bands must be
            :meth:`eroded` alike).

        Returns
        -------
        ids : ndarray of int
            The dots near enough.
        lifts : ndarray of shape (len(ids), n), mm
            The lift each gives, -inf where it is out of reach.
        """
        xs = np.asarray(xs, dtype=float)
        dots = plate.dots
        R = plate.max_sphere_radius
        lo = y + min(b[0] for b in self.bands) - R
        hi = y + max(b[1] for b in self.bands) + R
        near = np.flatnonzero((dots[:, 1] > lo) & (dots[:, 1] < hi))
        lifts = np.full((near.size, xs.size), -np.inf)
        for y0, y1, prof in self.bands:  # each band's caps in one batch
            rows, caps = [], []
            for j, d in enumerate(near):
                yd = dots[d, 1]
                ys = min(max(yd, y + y0), y + y1)
                cap = plate.caps[d].section(ys - yd)
                if cap is not None:
                    rows.append(j)
                    caps.append(cap.dilated(offset) if offset > 0 else cap)
            if caps:
                h = cap_lifts(prof, caps, dots[near[rows], 0], xs)
                lifts[rows] = np.maximum(lifts[rows], h)
        return near, lifts
