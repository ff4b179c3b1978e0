"""Surfaces in 3-D: what a scan image needs of the thing a finger moves over.

:func:`strainmodel.predict_image` asks a surface three things (:class:`Surface`): its
section across the groove at a strip's y (a :class:`Plate` of exact features, or a
:class:`Profile`), which of its 3-D features each feature of that section belongs to,
and the riding lift each 3-D feature alone gives a rigid finger's whole footprint
(under a fixed rig height each feature sinks as a whole by what it alone would have
lifted the finger past the height held). A :class:`~strainmodel.BraillePlate` answers
analytically; a :class:`HeightMap` (a profilometer's or a depth camera's grid, or a
mesh rasterised) answers from its samples.

Heights are measured from the surface's base level, its lowest point: the plate every
placement's heights are relative to. A height map's features are its connected regions
above the base (by more than ``threshold``), eight-connected.
"""

from __future__ import annotations

import math

import numpy as np

from ._envelope import without_collinear
from ._errors import ParameterError, check_finite, check_positive, fmt
from ._geometry import lift
from ._offset import dilate_floor
from ._placement import profile_features
from ._profile import Profile

__all__ = ["HeightMap", "Surface"]

MAX_PIXELS = 40_000_000  #: samples in one height map (a 0.01 mm grid of 60 x 60 mm is 36 M)


class Surface:
    """What :func:`strainmodel.predict_image` needs of a 3-D surface (mm, z up).

    ``x`` runs across the finger's groove, ``y`` along it; heights are above the
    surface's base level (z = 0 of every placement). A new kind of surface subclasses
    this and answers :meth:`section_features` and :meth:`feature_lifts`.

    Examples
    --------
    Braille is one (its sections exact caps); so is a height map:

    >>> import numpy as np, strainmodel as sm
    >>> plate = sm.BraillePlate("a")
    >>> isinstance(plate, sm.Surface), plate.section_features(0.0, -5.0, 5.0)
    (True, (Plate(1 features), [0]))
    """

    #: what it is called in a report
    text = "surface"
    #: the centres (x, y) of its dots, where it has any (images mark them), mm
    dots = np.zeros((0, 2))

    def section_features(self, y: float, lo: float, hi: float):
        """(section, ids): the section at ``y`` covering x = ``lo``..``hi`` at least.

        Parameters
        ----------
        y : float, mm
        lo, hi : float, mm
            The x the section must cover.

        Returns
        -------
        section : Plate or Profile
        ids : list of int
            ``ids[k]``: the 3-D feature (as :meth:`feature_lifts` numbers them) the
            section's k-th feature belongs to (a Plate's in the order of its centres, a
            Profile's runs above its lowest level from left to right), or -1 for none.
        """
        raise NotImplementedError  # pragma: no cover - abstract

    def lifts_at(self, footprint, ys, xs, offset: float = 0.0, tolerance: float = 1e-4) -> list:
        """:meth:`feature_lifts` at each of ``ys`` (a surface may answer them at once).

        Parameters
        ----------
        footprint : Footprint
        ys : sequence of float, mm
            The y of each call.
        xs : array_like of shape (n,), mm
        offset, tolerance : float, mm
            As for :meth:`feature_lifts`.

        Returns
        -------
        list of (ids, lifts)
            One pair per y.
        """
        return [self.feature_lifts(footprint, float(y), xs, offset, tolerance) for y in ys]

    def sections_at(self, ys, lo: float, hi: float) -> list:
        """:meth:`section_features` at each of ``ys`` (a surface may answer them at once).

        Parameters
        ----------
        ys : sequence of float, mm
            The y of each call.
        lo, hi : float, mm
            As for :meth:`section_features`.

        Returns
        -------
        list of (section, ids)
            One pair per y.
        """
        return [self.section_features(float(y), lo, hi) for y in ys]

    def feature_lifts(self, footprint, y: float, xs: np.ndarray, offset: float = 0.0,
                      tolerance: float = 1e-4):  # fmt: skip
        """(ids, lifts): the riding lift each 3-D feature near the finger alone gives.

        Parameters
        ----------
        footprint : Footprint
            The finger's bottom, centred at (``xs``, ``y``).
        y : float, mm
        xs : ndarray of shape (n,), mm
        offset : float, mm
            A membrane's half thickness: the features are grown by it (the footprint
            is eroded alike by the caller).
        tolerance : float, mm
            Curves sampled to it.

        Returns
        -------
        ids : ndarray of int
            The 3-D features near the finger.
        lifts : ndarray of shape (len(ids), n), mm
            -inf where the feature is out of reach.
        """
        raise NotImplementedError  # pragma: no cover - abstract


class HeightMap(Surface):
    """A surface sampled on a regular grid: ``z[i, j]`` at (x0 + j dx, y0 + i dy), mm.

    Between samples the surface is bilinear; off the grid it is the base level.
    Sections are the grid's rows interpolated at the section's y; the riding lift is
    exact for the samples (a flat maximum along the footprint's bands in y, then the
    exact lift of each band's section over the row maxima in x): within the grid's
    pitch of the surface it samples.

    Parameters
    ----------
    z : array_like of shape (ny, nx), mm
        Heights; shifted so that the lowest is 0 (``base_level`` keeps what it was).
    pitch : float or (dx, dy), mm
    origin : (x0, y0), mm
        Where ``z[0, 0]`` is.
    threshold : float, mm
        Heights this close to the base are the base (a trace's noise floor): what
        separates one feature from the next.
    name : str

    Examples
    --------
    A 1 mm square block 0.5 mm tall in the middle of a 0.1 mm grid:

    >>> import numpy as np, strainmodel as sm
    >>> z = np.zeros((41, 41)); z[15:26, 15:26] = 0.5
    >>> hm = sm.HeightMap(z, 0.1, origin=(-2.0, -2.0))
    >>> hm, hm.features
    (HeightMap('height map', 41 x 41 at 0.1 x 0.1 mm), 1)
    >>> sec, ids = hm.section_features(0.0, -3.0, 3.0)
    >>> float(sec.upper(0.0)), ids
    (0.5, [0])
    """

    def __init__(self, z, pitch, origin=(0.0, 0.0), threshold: float = 1e-6,
                 name: str = "height map") -> None:  # fmt: skip
        from scipy import ndimage

        if isinstance(z, np.ma.MaskedArray) and np.ma.is_masked(z):
            raise ParameterError(
                f"{name}: z is a masked array with {int(np.ma.count_masked(z))} samples "
                "masked: a height map has a height everywhere (fill them: z.filled(base))"
            )
        try:
            given = np.asarray(z)
        except (TypeError, ValueError) as err:  # a ragged list
            raise ParameterError(f"{name}: z must be a 2-D array of heights in mm") from err
        if given.dtype.kind not in "iuf":  # not bools, complex numbers, strings or objects
            raise ParameterError(
                f"{name}: z must hold real heights in mm, not {given.dtype} values"
            )
        a = np.array(given, dtype=float)
        if a.ndim != 2 or a.shape[0] < 2 or a.shape[1] < 2:
            raise ParameterError(
                f"{name}: z has shape {a.shape}; a height map is 2-D, at least 2 x 2 samples"
            )
        if a.size > MAX_PIXELS:
            raise ParameterError(
                f"{name}: {a.shape[0]} x {a.shape[1]} samples is more than the limit of "
                f"{MAX_PIXELS} (resample it)"
            )
        bad = ~np.isfinite(a)
        if bad.any():
            i, j = (int(v) for v in np.argwhere(bad)[0])
            raise ParameterError(f"{name}: z[{i}, {j}]={fmt(float(a[i, j]))} mm must be finite")
        px, py = _pair(name, "pitch", (pitch, pitch) if np.ndim(pitch) == 0 else pitch)
        self.dx, self.dy = check_positive("pitch (x)", px), check_positive("pitch (y)", py)
        ox, oy = _pair(name, "origin", origin)
        self.x0, self.y0 = check_finite("origin (x)", ox), check_finite("origin (y)", oy)
        thr = check_finite("threshold", threshold)
        if thr < 0:
            raise ParameterError(f"threshold={fmt(thr)} mm must be >= 0")
        self.name = self.text = str(name)
        self.threshold = thr
        self.base_level = float(a.min())
        a -= self.base_level
        a[a <= thr] = 0.0
        a.setflags(write=False)
        self.z = a
        self.xs = self.x0 + self.dx * np.arange(a.shape[1])
        self.labels, n = ndimage.label(a > 0.0, structure=np.ones((3, 3), dtype=bool))
        self.features = int(n)
        self._boxes = ndimage.find_objects(self.labels)

    def __repr__(self) -> str:
        ny, nx = self.z.shape
        return f"HeightMap({self.name!r}, {ny} x {nx} at {self.dx:g} x {self.dy:g} mm)"

    caps: tuple = ()  #: no caps of its own (a plate of dots has them)
    MAX_PIXELS = MAX_PIXELS  #: samples in one height map

    @staticmethod
    def section_profile(x, z, lo: float, hi: float, name: str = "section") -> Profile:
        """A section's vertices (heights above the base) as a Profile over ``lo``..``hi``.

        Extended at the base beyond them; vertices that say nothing dropped.

        Parameters
        ----------
        x, z : array_like of shape (n,), mm
            The vertices, x non-decreasing.
        lo, hi : float, mm
            The x the profile must cover.
        name : str
            The profile's.

        Returns
        -------
        Profile
        """
        return _padded(x, z, lo, hi, name)

    def varied(self, offset=(0.0, 0.0), rotation_deg: float = 0.0, heights=None) -> HeightMap:
        """The surface as it might really lie, resampled on the same pitch.

        Parameters
        ----------
        offset : (dx, dy), mm
            The move, after the turn.
        rotation_deg : float, deg
            The turn, counter-clockwise about its grid's corner (x0, y0).
        heights : array_like, optional
            For plates of dots; a height map has none, so any given must be empty.

        Returns
        -------
        HeightMap
            A new map (bilinear resampling where turned).
        """
        from scipy import ndimage

        if heights is not None and np.size(heights):
            raise ParameterError(f"heights: a height map has no dots ({np.size(heights)} given)")
        ox, oy = (check_finite("offset", v) for v in offset)
        th = math.radians(check_finite("rotation_deg", rotation_deg, "deg"))
        if th == 0.0:
            z = self.z
            x0, y0 = self.x0, self.y0
        else:
            ny, nx = self.z.shape
            w, h = (nx - 1) * self.dx, (ny - 1) * self.dy
            c, s_ = math.cos(th), math.sin(th)
            corners = np.array([[0, 0], [w, 0], [0, h], [w, h]])
            rx = c * corners[:, 0] - s_ * corners[:, 1]
            ry = s_ * corners[:, 0] + c * corners[:, 1]
            gx = rx.min() + self.dx * np.arange(int(np.ceil((rx.max() - rx.min()) / self.dx)) + 1)
            gy = ry.min() + self.dy * np.arange(int(np.ceil((ry.max() - ry.min()) / self.dy)) + 1)
            X, Y = np.meshgrid(gx, gy)
            u = c * X + s_ * Y  # back into the grid's own frame
            v = -s_ * X + c * Y
            z = ndimage.map_coordinates(self.z, [v / self.dy, u / self.dx], order=1, cval=0.0)
            x0, y0 = self.x0 + gx[0], self.y0 + gy[0]
        out = HeightMap(z + self.base_level, (self.dx, self.dy), (x0 + ox, y0 + oy),
                        self.threshold, self.name)  # fmt: skip
        return out

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the grid, mm."""
        ny, nx = self.z.shape
        return self.x0, self.x0 + (nx - 1) * self.dx, self.y0, self.y0 + (ny - 1) * self.dy

    # -- sections ---------------------------------------------------------------------
    def _row(self, y: float, z: np.ndarray | None = None) -> np.ndarray:
        """The grid's heights along x at ``y``, interpolated between rows (0 off the grid)."""
        z = self.z if z is None else z
        f = (y - self.y0) / self.dy
        if f < 0.0 or f > z.shape[0] - 1:
            return np.zeros(z.shape[1])
        return _lerp_row(z, f)

    def section(self, y: float, lo: float, hi: float) -> Profile:
        """The surface's section at ``y`` (mm) as a Profile covering x = ``lo``..``hi``.

        Parameters
        ----------
        y : float, mm
        lo, hi : float, mm

        Returns
        -------
        Profile
            Heights above the base, interpolated between rows; 0 off the grid.
        """
        return _padded(self.xs, self._row(float(y)), lo, hi, self.name)

    def section_features(self, y: float, lo: float, hi: float):
        """(section, ids): :meth:`section` at ``y``, and the 3-D feature of each of its runs.

        Parameters
        ----------
        y : float, mm
        lo, hi : float, mm
            The x the section must cover.

        Returns
        -------
        section : Profile
            Heights above the base.
        ids : list of int
            Per run above the base, left to right: the feature (numbered as
            :meth:`feature_lifts` numbers them) of the highest sample near it in the rows
            either side of ``y``, or -1 for none.
        """
        return self._with_ids(self.section(y, lo, hi), float(y))

    def _with_ids(self, sec: Profile, y: float):
        """(section, the 3-D feature of each of its runs)."""
        return sec, [self._feature_at(sec, span, y) for span in profile_features(sec)]

    def _feature_at(self, sec: Profile, span: tuple[int, int], y: float) -> int:
        """The 3-D feature a section's run (its vertices ``span``) belongs to, or -1."""
        i, j = span
        f = (y - self.y0) / self.dy
        ny = self.z.shape[0]
        rows = sorted({min(max(math.floor(f), 0), ny - 1), min(max(math.ceil(f), 0), ny - 1)})
        c0 = int(np.searchsorted(self.xs, sec.x[i], side="left")) - 1
        c1 = int(np.searchsorted(self.xs, sec.x[j], side="right")) + 1
        c0, c1 = max(c0, 0), min(c1, self.xs.size)
        lab = self.labels[rows, c0:c1]
        zz = np.where(lab > 0, self.z[rows, c0:c1], -np.inf)
        if c1 <= c0 or not np.isfinite(zz).any():
            return -1
        return int(lab.flat[int(np.argmax(zz))]) - 1

    # -- lifts ------------------------------------------------------------------------
    def _band_lift(self, prof: Profile, x, m, xs, offset: float, tolerance: float):
        """The riding lift of a band's section ``prof`` at ``xs`` over a band maximum.

        ``m`` at ``x``: one feature's heights above the base; grown by a membrane's
        ``offset``.
        """
        surf = Profile(x, m, self.name)
        if offset > 0:  # grown, its base kept (as the footprint is moved down)
            surf = dilate_floor(surf, offset, tolerance).shifted(dz=-offset)
        return lift(prof, surf, xs)

    def feature_lifts(self, footprint, y: float, xs: np.ndarray, offset: float = 0.0,
                      tolerance: float = 1e-4):  # fmt: skip
        """(ids, lifts): the riding lift each feature near the finger alone gives.

        Per feature and band, the feature's highest over the band's range of y at each grid
        column (bilinear between rows), then the exact lift of the band's section over that.

        Parameters
        ----------
        footprint : Footprint
            The finger's bottom, centred at (``xs``, ``y``).
        y : float, mm
        xs : ndarray of shape (n,), mm
        offset : float, mm
            A membrane's half thickness: the features are grown by it.
        tolerance : float, mm
            Grown curves sampled to it.

        Returns
        -------
        ids : ndarray of int
            The features (connected regions above the base, from 0) near the finger.
        lifts : ndarray of shape (len(ids), n), mm
            -inf where the feature is out of reach.
        """
        xs = np.asarray(xs, dtype=float)
        y = float(y)
        b0 = min(b[0] for b in footprint.bands)
        b1 = max(b[1] for b in footprint.bands)
        ids, rows = [], []
        for k, box in enumerate(self._boxes):
            if box is None:
                continue
            rs, cs = box
            ya, yb = self.y0 + (rs.start - 1) * self.dy, self.y0 + rs.stop * self.dy
            if yb <= y + b0 or ya >= y + b1:
                continue
            r0, r1 = max(rs.start - 1, 0), min(rs.stop + 1, self.z.shape[0])
            c0, c1 = max(cs.start - 1, 0), min(cs.stop + 1, self.z.shape[1])
            own = np.where(self.labels[r0:r1, c0:c1] == k + 1, self.z[r0:r1, c0:c1], 0.0)
            sub = _Window(self, r0, own)
            xcol = self.xs[c0:c1]
            out = np.full(xs.size, -np.inf)
            for y0, y1, prof in footprint.bands:
                m = sub.band_max(y + y0, y + y1)
                if m is None or not (m > 0.0).any():
                    continue
                fx0, fx1 = prof.span
                sel = np.flatnonzero((xcol[-1] > fx0 + xs) & (xcol[0] < fx1 + xs))
                if not sel.size:
                    continue
                h = self._band_lift(prof, xcol, m, xs[sel], offset, tolerance)
                out[sel] = np.maximum(out[sel], h)
            if np.isfinite(out).any():
                ids.append(k)
                rows.append(out)
        if not ids:
            return np.zeros(0, dtype=int), np.zeros((0, xs.size))
        return np.array(ids), np.array(rows)


def _pair(name: str, key: str, value) -> tuple:
    """``value`` as an (x, y) pair, or a ParameterError naming ``key``."""
    try:
        x, y = value
    except (TypeError, ValueError) as err:
        raise ParameterError(f"{name}: {key}={value!r} must be (x, y) in mm") from err
    return x, y


class _Window:
    """A block of a height map's rows (from grid row ``r0``) for one feature's lift."""

    def __init__(self, hm: HeightMap, r0: int, z: np.ndarray) -> None:
        self.hm, self.r0, self.z = hm, r0, z

    def band_max(self, a: float, b: float) -> np.ndarray | None:
        """Max over y in [a, b] of the block's bilinear surface, per column (None: off it)."""
        hm, z = self.hm, self.z
        fa = (a - hm.y0) / hm.dy - self.r0
        fb = (b - hm.y0) / hm.dy - self.r0
        n = z.shape[0]
        if fb < 0.0 or fa > n - 1:
            return None
        fa, fb = max(fa, 0.0), min(fb, n - 1.0)
        i0, i1 = math.ceil(fa), math.floor(fb)
        parts = [_lerp_row(z, fa), _lerp_row(z, fb)]
        if i1 >= i0:
            parts.append(z[i0 : i1 + 1].max(axis=0))
        return np.max(parts, axis=0)


def _lerp_row(z: np.ndarray, f: float) -> np.ndarray:
    """Row ``f`` (fractional, 0 <= f <= rows - 1) of ``z``, linear between its rows."""
    if z.shape[0] == 1:
        return z[0]
    i = min(math.floor(f), z.shape[0] - 2)
    t = f - i
    return (1.0 - t) * z[i] + t * z[i + 1]


def _padded(x: np.ndarray, z: np.ndarray, lo: float, hi: float, name: str) -> Profile:
    """A section's vertices extended at the base level to cover ``lo``..``hi``.

    Collinear interior vertices are dropped (a flat plate's samples say nothing), so a
    section costs what its shape holds.
    """
    x, z = without_collinear(np.asarray(x, dtype=float), np.asarray(z, dtype=float))
    xs, zs = [x], [z]
    if lo < x[0]:
        xs.insert(0, np.array([lo, x[0]]) if z[0] > 0 else np.array([lo]))
        zs.insert(0, np.zeros(2) if z[0] > 0 else np.zeros(1))
    if hi > x[-1]:
        xs.append(np.array([x[-1], hi]) if z[-1] > 0 else np.array([hi]))
        zs.append(np.zeros(2) if z[-1] > 0 else np.zeros(1))
    return Profile(np.concatenate(xs), np.concatenate(zs), name)
