"""Braille plates in 3-D and the scan image a finger is predicted to record over one.

A plate is built from text with a grade-1 braille table (letters and digits) at
standard cell dimensions; its dots are spherical caps. A scan image is predicted
section by section (docs/model.md): with the finger at (X, Y) each sensing strip sees
the plate's section across the groove at its own y, averaged over its width, and
3-D caps give analytic circular sections.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np

from ._errors import (
    MAX_LENGTH,
    ParameterError,
    check_coordinate,
    check_count,
    check_finite,
    check_positive,
    check_scan_grid,
    fmt,
)
from ._features import Plate, SphericalCap
from ._footprint import Footprint
from ._placement import Placed, Placement, Riding, check_placement
from ._profile import Profile
from ._shapes import ShapePlate
from ._sheet import check_tension_ratio
from ._surfaces import Surface
from .levels import LEVELS, Level
from .solver._scene import _Scene, _shifts

__all__ = ["BRAILLE", "BraillePlate", "Footprint", "predict_image"]

# Grade-1 braille: dots 1-2-3 run down the left column, 4-5-6 down the right.
BRAILLE = {
    "a": (1,),
    "b": (1, 2),
    "c": (1, 4),
    "d": (1, 4, 5),
    "e": (1, 5),
    "f": (1, 2, 4),
    "g": (1, 2, 4, 5),
    "h": (1, 2, 5),
    "i": (2, 4),
    "j": (2, 4, 5),
    "k": (1, 3),
    "l": (1, 2, 3),
    "m": (1, 3, 4),
    "n": (1, 3, 4, 5),
    "o": (1, 3, 5),
    "p": (1, 2, 3, 4),
    "q": (1, 2, 3, 4, 5),
    "r": (1, 2, 3, 5),
    "s": (2, 3, 4),
    "t": (2, 3, 4, 5),
    "u": (1, 3, 6),
    "v": (1, 2, 3, 6),
    "w": (2, 4, 5, 6),
    "x": (1, 3, 4, 6),
    "y": (1, 3, 4, 5, 6),
    "z": (1, 3, 5, 6),
    " ": (),
}
NUMBER_SIGN = (3, 4, 5, 6)
DIGITS = dict(zip("1234567890", "abcdefghij", strict=True))
_DOT_XY = {1: (0, 0), 2: (0, 1), 3: (0, 2), 4: (1, 0), 5: (1, 1), 6: (1, 2)}


class BraillePlate(Surface):
    r"""A flat plate with braille text in spherical-cap dots (mm).

    Text runs along +x from ``origin`` (the first cell's dot 1); lines of text
    (``\n``) go down in -y by ``line_pitch``. Letters are lower-cased; a run of digits
    takes one number sign.

    Parameters
    ----------
    text : str
        Grade 1 braille (letters, digits, space, common punctuation).
    origin : (float, float), mm
        The first cell's dot 1.
    dot : SphericalCap, optional
        Default the SI's dots (about 1.5 mm base, 0.7 mm tall).
    dot_pitch, cell_pitch, line_pitch : float, mm
        Between dots of a cell (2.5), cells (6.2) and lines (10).

    Examples
    --------
    "a" is dot 1, "b" dots 1 and 2 (2.5 mm below):

    >>> import strainmodel as sm
    >>> plate = sm.BraillePlate("ab")
    >>> plate, plate.dots.tolist()
    (BraillePlate('ab', 3 dots), [[0.0, 0.0], [6.2, 0.0], [6.2, -2.5]])
    >>> [round(x, 2) for _, x, _ in plate.section_items(0.0)]  # what y = 0 cuts
    [0.0, 6.2]
    """

    def __init__(
        self,
        text: str,
        origin=(0.0, 0.0),
        dot: SphericalCap | None = None,
        dot_pitch: float = 2.5,
        cell_pitch: float = 6.2,
        line_pitch: float = 10.0,
    ):
        self.dot = dot if dot is not None else SphericalCap(1.5, 0.7)
        if not isinstance(self.dot, SphericalCap):
            raise ParameterError(f"dot={dot!r} must be a SphericalCap")
        p = check_positive("dot_pitch", dot_pitch)
        c = check_positive("cell_pitch", cell_pitch)
        lp = check_positive("line_pitch", line_pitch)
        if p < self.dot.base_diameter:
            raise ParameterError(
                f"dot_pitch={p:g} mm must be >= the dot's base diameter "
                f"{self.dot.base_diameter:g} mm (dots would overlap)"
            )
        if c < p + self.dot.base_diameter:
            raise ParameterError(f"cell_pitch={c:g} mm is too small for dot_pitch={p:g} mm")
        self.text = text
        dots = []
        for row, line in enumerate(text.split("\n")):
            cells = []
            in_number = False
            for ch in line.lower():
                if ch in DIGITS:
                    if not in_number:
                        cells.append(NUMBER_SIGN)
                        in_number = True
                    cells.append(BRAILLE[DIGITS[ch]])
                    continue
                in_number = False
                if ch not in BRAILLE:
                    raise ParameterError(
                        f"text: {ch!r} has no grade-1 braille cell here (letters, digits, space)"
                    )
                cells.append(BRAILLE[ch])
            for k, cell in enumerate(cells):
                for d in cell:
                    i, j = _DOT_XY[d]
                    dots.append((origin[0] + k * c + i * p, origin[1] - row * lp - j * p))
        self.dots = np.array(dots, dtype=float).reshape(-1, 2)
        self.caps = [self.dot] * len(self.dots)  #: each dot's own cap (see :meth:`varied`)

    def __repr__(self) -> str:
        return f"BraillePlate({self.text!r}, {len(self.dots)} dots)"

    @classmethod
    def of_dots(cls, dots, dot: SphericalCap | None = None, caps=None) -> BraillePlate:
        """A plate of ``dots`` (x, y) mm placed anywhere, not as braille text.

        Parameters
        ----------
        dots : array_like of shape (n, 2), mm
            The dots' centres (x, y), finite.
        dot : SphericalCap, optional
            Every dot's shape; default the SI's dots (about 1.5 mm base, 0.7 mm tall).
        caps : sequence of SphericalCap, optional
            Each dot its own shape instead, one per dot.

        Returns
        -------
        BraillePlate
            Its text "n dots".

        Examples
        --------
        >>> import strainmodel as sm
        >>> p = sm.BraillePlate.of_dots([(0, 0), (4, 0)],
        ...                             caps=[sm.SphericalCap(1.0, 0.3), sm.SphericalCap(2.0, 0.7)])
        >>> [round(c.half_width, 2) for c, _, _ in p.section_items(0.0)]
        [0.5, 1.0]
        """
        pts = np.asarray(dots, dtype=float).reshape(-1, 2)
        if not np.all(np.isfinite(pts)):
            raise ParameterError("dots must be finite (x, y) pairs in mm")
        out = cls("", dot=dot)
        out.text = f"{len(pts)} dots"
        out.dots = pts
        if caps is None:
            out.caps = [out.dot] * len(pts)
        else:
            out.caps = list(caps)
            if len(out.caps) != len(pts) or not all(isinstance(c, SphericalCap) for c in out.caps):
                raise ParameterError(
                    f"caps must be one SphericalCap per dot ({len(out.caps)} for {len(pts)})"
                )
        return out

    def varied(self, offset=(0.0, 0.0), rotation_deg: float = 0.0, heights=None) -> BraillePlate:
        """The same plate as it might really lie.

        Turned first, then moved.

        Parameters
        ----------
        offset : (dx, dy), mm
            The move.
        rotation_deg : float, deg
            The turn, counter-clockwise about the plate's first dot (the braille's
            origin where the first cell has dot 1).
        heights : array_like of shape (n_dots,), mm, optional
            Each dot's own height, on its own base (at most the base's radius); a
            plate's dots are not all alike. Default: the caps kept.

        Returns
        -------
        BraillePlate
            A new plate; this one is unchanged.
        """
        out = object.__new__(BraillePlate)
        out.__dict__.update(self.__dict__)
        th = np.radians(check_finite("rotation_deg", rotation_deg, "deg"))
        ox, oy = (check_finite("offset", v) for v in offset)
        o = self.dots[0] if len(self.dots) else np.zeros(2)
        rel = self.dots - o
        c, s_ = np.cos(th), np.sin(th)
        rot = np.c_[c * rel[:, 0] - s_ * rel[:, 1], s_ * rel[:, 0] + c * rel[:, 1]]
        out.dots = rot + o + np.array([ox, oy])
        if heights is not None:
            h = np.asarray(heights, dtype=float).reshape(-1)
            if h.size != len(self.dots):
                raise ParameterError(f"heights has {h.size} values for {len(self.dots)} dots")
            out.caps = [
                SphericalCap(c.base_diameter, min(float(v), c.base_diameter / 2))
                for c, v in zip(self.caps, h, strict=True)
            ]
        return out

    @property
    def max_sphere_radius(self) -> float:
        """The largest radius of the spheres its dots' caps are cut from (none: its dot's), mm."""
        return max((c.sphere_radius for c in self.caps), default=self.dot.sphere_radius)

    def section(self, y: float) -> Plate:
        """The plate's section at ``y`` (mm): one circular cap section per dot it cuts.

        Parameters
        ----------
        y : float, mm

        Returns
        -------
        Plate
            The cap sections, each at its dot's x.
        """
        return Plate([(c, x) for c, x, _ in self.section_items(y)])

    def section_features(self, y: float, lo: float = 0.0, hi: float = 0.0):
        """(section, dot indices): the Plate of cap sections at ``y``, its dots in its order.

        (:class:`~strainmodel.Surface`'s question.)

        Parameters
        ----------
        y : float, mm
        lo, hi : float, mm
            Not used: a Plate is unbounded in x.

        Returns
        -------
        section : Plate
            The cap sections at ``y``.
        ids : list of int
            The dot each of the section's features is a section of, in the order of
            their centres.
        """
        items = sorted(self.section_items(y), key=lambda t: t[1])
        return Plate([(c, x) for c, x, _ in items]), [d for _, _, d in items]

    def feature_lifts(self, footprint, y: float, xs, offset: float = 0.0, tolerance: float = 1e-4):
        """(dot indices, lifts): :meth:`Footprint.dot_lifts` (caps are exact: no sampling).

        Parameters
        ----------
        footprint : Footprint
            The finger's bottom, centred at (``xs``, ``y``).
        y : float, mm
        xs : array_like of shape (n,), mm
            The finger's x positions.
        offset : float, mm
            A membrane's half thickness: the dots are grown by it.
        tolerance : float, mm
            Not used (nothing is sampled).

        Returns
        -------
        ids : ndarray of int
            The dots near enough to the footprint.
        lifts : ndarray of shape (len(ids), n), mm
            The riding lift each alone gives, -inf where out of reach.
        """
        return footprint.dot_lifts(self, y, xs, offset)

    def section_items(self, y: float) -> list[tuple[SphericalCap, float, int]]:
        """(cap section, x of its centre, index of its dot) for every dot ``y`` cuts.

        Parameters
        ----------
        y : float, mm

        Returns
        -------
        list of (SphericalCap, float, int)
            One triple per dot cut, in the order of the dots.
        """
        near = np.flatnonzero(np.abs(self.dots[:, 1] - y) < self.max_sphere_radius)
        items = []
        for d in near:
            x, yd = self.dots[d]
            s = self.caps[d].section(y - yd)
            if s is not None:
                items.append((s, float(x), int(d)))
        return items


#: Gauss-Legendre points across a strip at most (a smooth average needs a few)
MAX_WIDTH_SAMPLES = 64


def _origin(origin) -> tuple[float, float]:
    """An image's first position (x, y), mm: two finite numbers."""
    if not isinstance(origin, list | tuple | np.ndarray) or len(origin) != 2:
        raise ParameterError(f"origin={origin!r} must be (x, y) in mm")
    return check_coordinate("origin[0]", origin[0]), check_coordinate("origin[1]", origin[1])


def predict_image(
    profiles,
    plate: Surface,
    origin,
    pitch: float,
    nx: int,
    ny: int,
    strip_offsets,
    strip_width: float = 0.0,
    width_samples: int = 3,
    progress=None,
    footprint: Footprint | None = None,
    placement: Placement | None = None,
    workers: int = 1,
    **kw,
) -> np.ndarray:
    """The strain image each sensing strip records over ``plate``.

    The finger is one rigid body: at each position (X, Y) its lift comes from the whole
    3-D plate under its ``footprint`` (every dot under it, not only those the strips
    cross), and under a fixed rig height each dot sinks as a whole by what it alone
    would have lifted the finger beyond the height held (see :mod:`strainmodel`'s
    placements). Each strip then sees the plate's section across the groove at its own
    y, averaged over its width, with the dots sunk as placed.

    Parameters
    ----------
    profiles : Profile or sequence of Profile
        The finger's section for each strip (one Profile serves all).
    plate : BraillePlate, ShapePlate, HeightMap or any :class:`~strainmodel.Surface`
        What is scanned: braille's caps and a plate's shapes exactly, a height map from
        its samples (a mesh, ``fingerdesign.MeshSurface``, exactly for its triangles).
    origin : (x, y), mm
        The first scan position (the groove's centre).
    pitch : float, mm
        The scan step in x and y.
    nx, ny : int
        Positions in x and in y, >= 1.
    strip_offsets : sequence of float, mm
        Each strip's y relative to the finger's centre.
    strip_width : float, mm
        The strain is averaged over it; 0: each strip's centre line only.
    width_samples : int
        Gauss-Legendre points across a strip's width (1: its centre line only).
    progress : callable(done, total), optional
        Called as the work proceeds, with the sweeps done and their total.
    footprint : Footprint, optional
        The finger's bottom for its lift; default: each strip's section over the
        strip's width (a finger as long as its strips).
    placement : Riding or FixedHeight, optional
        Default riding contact (with ``min_lift`` from ``kw`` as its floor).
    workers : int
        Processes to sweep in (spawned, each given a share of the sweeps; a script
        calling this with ``workers`` > 1 needs the usual ``if __name__ ==
        "__main__":`` guard). The same numbers as with one; worth it where the image
        takes seconds (fine pitches, the elastic level), not where it takes less than
        a worker's start (about 0.5 s).
    **kw
        Passed to :func:`sweep` (clamps, gauge, min_lift, method, tolerance,
        thickness, pretension, level). ``level="sheet"``: the strips as one sheet
        (:func:`solve_sheet` at each position, ``tension_ratio`` across, ``span`` its
        extent in y, ``tolerance`` default 1e-4), on a local Dask cluster of
        ``workers`` processes or the one whose scheduler is at ``scheduler``.

    Returns
    -------
    ndarray of shape (n_strips, ny, nx)
        Strain; row i is y = origin_y + i * pitch.

    Examples
    --------
    >>> import strainmodel as sm
    >>> finger = sm.notch_profile(5.0, margin=4.5)
    >>> img = sm.predict_image(finger, sm.BraillePlate("a"), (-3.0, 0.0), 0.5, 13, 1,
    ...                        [0.0], placement=sm.FixedHeight(0.2), clamps=(-4.5, 9.5),
    ...                        gauge=5.0)
    >>> img.shape, bool(img.max() > 0.01)
    ((1, 1, 13), True)
    """
    if isinstance(strip_offsets, str | bytes) or not hasattr(strip_offsets, "__len__"):
        raise ParameterError(f"strip_offsets={strip_offsets!r} must be a sequence of y in mm")
    offsets = [check_coordinate(f"strip_offsets[{i}]", v) for i, v in enumerate(strip_offsets)]
    if isinstance(profiles, Profile):
        profiles = [profiles] * len(offsets)
    profiles = list(profiles)
    if not isinstance(plate, Surface):
        raise ParameterError(
            f"plate={plate!r} must be a strainmodel.BraillePlate, HeightMap or other Surface"
        )
    if len(profiles) != len(offsets):
        raise ParameterError(f"{len(profiles)} profiles for {len(offsets)} strips")
    h, nx, ny = check_scan_grid(pitch, nx, ny, workers)
    origin = _origin(origin)
    strip_width = check_finite("strip_width", strip_width)
    if not 0.0 <= strip_width <= MAX_LENGTH:
        raise ParameterError(f"strip_width={fmt(strip_width)} mm must be 0 to {MAX_LENGTH:g} mm")
    width_samples = check_count("width_samples", width_samples, "points", MAX_WIDTH_SAMPLES)
    place_ = check_placement(placement, kw.pop("min_lift", None))
    if strip_width > 0 and width_samples > 1:
        nodes, weights = np.polynomial.legendre.leggauss(int(width_samples))
        dys, ws = nodes * strip_width / 2, weights / 2
    else:
        dys, ws = np.zeros(1), np.ones(1)
    if footprint is None:
        half = max(strip_width / 2.0, 1e-9)
        footprint = Footprint(
            tuple((o - half, o + half, p) for o, p in zip(offsets, profiles, strict=True))
        )
    ratio, scheduler = kw.pop("tension_ratio", None), kw.pop("scheduler", None)
    level = Level.parse(kw.get("level", "auto"))
    if level is Level.AUTO and ratio is not None:
        ratio = check_tension_ratio(ratio)  # (before the strips' image is made)
        if ratio == 0.0:  # the sheet at ratio 0 is the strips, exactly
            ratio = None
    own = _image_level(level, ratio)
    if own is not None:  # a level that answers images itself (the sheet)
        own.check_keywords(kw)  # (before any work: under auto, the strips' image)
        strips = None
        if level is Level.AUTO:  # the strips first: the sheet only where it changes them
            strips = predict_image(
                profiles, plate, origin, h, nx, ny, offsets, strip_width, width_samples,
                footprint=footprint, placement=place_,
                **{k: v for k, v in kw.items() if k != "span"},
            )  # fmt: skip
        return own.image(
            footprint, plate, origin, h, nx, ny, offsets, strip_width, place_, ratio,
            scheduler, workers, progress, kw, strips,
        )  # fmt: skip
    if ratio is not None or scheduler is not None:
        name = "tension_ratio" if ratio is not None else "scheduler"
        raise ParameterError(f"{name} is the sheet level's: give level='sheet' or 'auto' with it")
    xs = origin[0] + h * np.arange(nx)
    check_coordinate("origin[0] + pitch * (nx - 1)", xs[-1])  # (the image's far corner)
    check_coordinate("origin[1] + pitch * (ny - 1)", origin[1] + h * (ny - 1))
    _shifts(xs)
    image = np.zeros((len(offsets), ny, nx))
    # The lift is the level's corridor's (the thick levels': the bands eroded, dots grown).
    first = _scene(profiles[0], kw)
    r = first.offset
    tol = kw.get("tolerance", 1e-6) * float(kw.get("gauge") or 1.0) / np.pi

    if r > 0 and isinstance(plate, BraillePlate | ShapePlate):
        # Features grown by t under the bands as they are, lifted t more, give the same
        # lifts as features grown by t/2 under the bands eroded by t/2 (the corridor's
        # two offsets make one; the taut twin of the solver's scenes): caps exactly,
        # without the eroded bands' sampled arcs; shapes with one sampled offset, not two.
        grow, raise_ = 2.0 * r, 2.0 * r
    else:
        footprint, grow, raise_ = footprint.eroded(r, tol), r, 0.0
    base = footprint.base + raise_
    # Strips of a uniform finger have equal sections: solve each distinct one once.
    same: dict = {}
    profiles = [same.setdefault((q.x.tobytes(), q.z.tobytes()), q) for q in profiles]
    distinct = list(same.values())  # a job names its finger section by index here
    index = {id(q): i for i, q in enumerate(distinct)}
    # Per row: the finger's lift and each dot's sinking, from the whole footprint.
    rows = []
    row_ys = origin[1] + h * np.arange(ny)
    for y, (near, lifts) in zip(
        row_ys, plate.lifts_at(footprint, row_ys, xs, grow, tol), strict=True
    ):
        lifts = lifts + raise_
        riding = np.maximum(lifts.max(axis=0, initial=-np.inf), base)
        lift = np.maximum(place_.combine(riding), base)
        sinks = np.where(np.isfinite(lifts), np.maximum(lifts - lift[None, :], 0.0), 0.0)
        if not place_.yields:
            sinks = np.zeros_like(sinks)
        rows.append((y, near, lift, sinks))
    # Group the (row, strip, width sample) triples that cut the plate at one y with one
    # profile: each group is one sweep over all their positions.
    groups: dict = {}
    for iy, (y, _, _, _) in enumerate(rows):
        for k, (prof, off) in enumerate(zip(profiles, offsets, strict=True)):
            for j, dy in enumerate(dys):
                key = (id(prof), round(y + off + dy, 9))
                groups.setdefault(key, (prof, []))[1].append((iy, k, j))
    jobs = []  # (profile, section, positions, placed) of each group: one sweep each
    reach = (
        xs[0] + min(p.span[0] for p in distinct) - 1.0,
        xs[-1] + max(p.span[1] for p in distinct) + 1.0,
    )
    cuts = plate.sections_at([ys for _, ys in groups], *reach)
    for (sec, order), (prof, members) in zip(cuts, groups.values(), strict=True):
        lifts, sink_cols = [], []
        for iy, _, _ in members:
            _, near, lift, sinks = rows[iy]
            pos = {int(d): i for i, d in enumerate(near)}
            col = np.zeros((len(order), nx))
            for f, d in enumerate(order):
                if d in pos:
                    col[f] = sinks[pos[d]]
            lifts.append(lift)
            sink_cols.append(col)
        u = np.tile(xs, len(members))
        sinks_all = np.concatenate(sink_cols, axis=1) if order else np.zeros((0, u.size))
        placed = Placed(np.concatenate(lifts), sinks_all if place_.yields else None, base)
        jobs.append((index[id(prof)], sec, u, placed))

    members_of = [members for _, members in groups.values()]
    if first.model.refines:  # its own method per position: the cost is per position, and
        parts = [[(g, 0, job[2].size)] for g, job in enumerate(jobs)]  # workers share sweeps
    else:
        jobs, parts = _side_by_side(jobs, reach, r)

    def add(c: int, strain: np.ndarray) -> None:
        for g, a, b in parts[c]:
            members = members_of[g]
            rows = strain[a:b].reshape(len(members), nx)
            for (iy, k, j), row in zip(members, rows, strict=True):
                image[k, iy] += ws[j] * row

    if workers == 1 or len(jobs) < 2:
        scenes = {index[id(profiles[0])]: first}
        for c, job in enumerate(jobs):
            add(c, _sweep_job(job, distinct, kw, scenes))
            if progress is not None:
                progress(c + 1, len(jobs))
        return image
    done, strains = 0, [None] * len(jobs)
    for idx, part in _in_workers(jobs, distinct, kw, int(workers)):
        for g, strain in zip(idx, part, strict=True):
            strains[g] = strain
        done += len(idx)
        if progress is not None:
            progress(done, len(jobs))
    for g, strain in enumerate(strains):  # summed in the serial order: the same numbers
        add(g, strain)
    return image


def _image_level(level, ratio):
    """The level that answers this image itself (the sheet), or None: the strips'.

    A level named (``images``: its own), or under ``auto`` with a tension across the
    strips the highest such level.
    """
    if level is not Level.AUTO:
        return level.model if level.model.images else None
    if ratio is None:
        return None
    return max((m for m in LEVELS.values() if m.images), key=lambda m: m.rank, default=None)


#: at most this many positions, feature sinkings (features x positions) and mm of x in
#: one sweep of sections side by side
_SIDE_POSITIONS = 2048
_SIDE_SINKS = 1_000_000
_SIDE_SPAN = 1000.0


def _side_by_side(jobs: list, reach: tuple[float, float], offset: float):
    """Sweeps over Plate sections merged: the sections laid side by side along x.

    Each job is (finger section index, section, positions, placed). A sweep's fixed cost
    (a few hundred small numpy operations) dwarfs the work of a dozen positions, and an
    image has a sweep per (row, strip, width sample). The solver is translation
    invariant, so the sections under one finger section are laid out along x a period
    apart, each with the features that reach into its ``reach`` (the x its finger
    positions span, and a membrane's ``offset`` beyond) and its positions moved with
    it, and swept as one: the period is the reach and the widest feature twice over, so
    no section's features meet another's, nor any position another's features. Profile
    sections (height maps, meshes) keep their own sweeps: a profile's features are its
    runs above its lowest level, which joining sections of other levels would change.
    A merge holds at most :data:`_SIDE_POSITIONS` positions, :data:`_SIDE_SINKS` entries
    of the sinkings (features x positions) and :data:`_SIDE_SPAN` mm of x (rounding
    grows with x: the merge is centred on the sections' own x).

    Returns the merged jobs and, per merged job, its parts: (job index, first, end) of
    the positions that are each original job's.
    """
    lo, hi = reach
    pad = 2.0 * offset + 1.0
    out: list = []
    parts: list = []
    open_: dict = {}  # finger section index -> _Merge

    def period(widest: float) -> float:
        return (hi - lo) + 2.0 * (widest + pad) + 1.0

    def flush(k: int) -> None:
        mg = open_.pop(k)
        if len(mg.members) == 1:
            g, job, _ = mg.members[0]
            out.append(job)
            parts.append([(g, 0, job[2].size)])
            return
        step = period(mg.widest)
        middle = (len(mg.members) - 1) / 2.0
        yields = any(job[3].sinks is not None for _, job, _ in mg.members)
        block = np.zeros((mg.features, mg.positions)) if yields else None
        items, us, lifts, part, a, row = [], [], [], [], 0, 0
        for m, (g, (_, sec, u, placed), keep) in enumerate(mg.members):
            shift = (m - middle) * step
            items += [(sec.features[i], float(sec.centres[i]) + shift) for i in keep]
            us.append(u + shift)
            lifts.append(placed.lift)
            if block is not None and placed.sinks is not None:
                block[row : row + keep.size, a : a + u.size] = placed.sinks[keep]
            row += keep.size
            part.append((g, a, a + u.size))
            a += u.size
        placed = Placed(np.concatenate(lifts), block, mg.members[0][1][3].base)
        out.append((k, Plate(items), np.concatenate(us), placed))
        parts.append(part)

    for g, job in enumerate(jobs):
        k, sec, u, _ = job
        if not isinstance(sec, Plate):
            out.append(job)
            parts.append([(g, 0, u.size)])
            continue
        left, right = sec.extents if len(sec) else (np.zeros(0), np.zeros(0))
        keep = np.flatnonzero((right > lo - pad) & (left < hi + pad))
        widest = float((right - left)[keep].max(initial=0.0))
        mg = open_.get(k)
        if mg is not None:
            n, f = mg.positions + u.size, mg.features + keep.size
            span = (len(mg.members) + 1) * period(max(mg.widest, widest))
            if n > _SIDE_POSITIONS or n * f > _SIDE_SINKS or span > _SIDE_SPAN:
                flush(k)
        mg = open_.setdefault(k, _Merge())
        mg.members.append((g, job, keep))
        mg.positions += u.size
        mg.features += keep.size
        mg.widest = max(mg.widest, widest)
    for k in list(open_):
        flush(k)
    return out, parts


@dataclass
class _Merge:
    """Jobs being gathered for one sweep side by side (:func:`_side_by_side`)."""

    members: list = field(default_factory=list)  #: (job index, job, kept features)
    positions: int = 0
    features: int = 0
    widest: float = 0.0  #: mm, the widest kept feature


#: the scene arguments :func:`_scene` takes from an image's keywords (with their defaults)
_SCENE_ARGS = (
    ("clamps", None),
    ("gauge", None),
    ("method", "auto"),
    ("tolerance", 1e-6),
    ("grid_points", None),
    ("thickness", 0.0),
    ("pretension", 0.0),
    ("level", "auto"),
)
#: the finger sections' scenes last built (a fit makes hundreds of images of one finger,
#: and each built its scenes again: about 5 % of its time); the oldest go first
_SCENES: dict = {}
SCENES_KEPT = 8
_SCENES_LOCK = threading.Lock()


def _frozen(value):
    """A scene argument as a key: its exact numbers (an array's bytes), else itself."""
    if isinstance(value, str | int | float | type(None)):
        return (type(value), value)
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):
        a = None
    if a is not None and a.dtype.kind in "biuf":
        return (a.dtype.str, a.shape, a.tobytes())
    try:
        hash(value)
    except TypeError:
        return object()  # (equal to nothing: its scene is never shared)
    return (type(value), value)


def _scene(profile: Profile, kw: dict):
    """The solver's scene of one finger section, with no surface yet.

    The same scene for the same section and arguments (a scene is built to be put over
    many surfaces: :meth:`~strainmodel.solver._scene._Scene.with_surface`), among the
    :data:`SCENES_KEPT` last.
    """
    a = [kw.get(k, d) for k, d in _SCENE_ARGS]
    key = (type(profile), profile.x.tobytes(), profile.z.tobytes(), *map(_frozen, a))
    with _SCENES_LOCK:
        scene = _SCENES.pop(key, None)
        if scene is not None:
            _SCENES[key] = scene  # (the newest again)
            return scene
    clamps, gauge, method, tol, grid, thickness, pretension, level = a
    scene = _Scene.build(
        profile, Plate([]), clamps, gauge, None, method, tol, grid, Riding(), thickness,
        pretension, level,
    )  # fmt: skip
    with _SCENES_LOCK:
        _SCENES[key] = scene
        while len(_SCENES) > SCENES_KEPT:
            _SCENES.pop(next(iter(_SCENES)))
    return scene


def _sweep_job(job, profiles: list, kw: dict, scenes: dict) -> np.ndarray:
    """One group's strains: its section under finger section ``profiles[k]``, all positions.

    ``scenes``: the scene of each finger section, built the first time one is needed.
    """
    k, sec, u, placed = job
    if k not in scenes:
        scenes[k] = _scene(profiles[k], kw)
    return scenes[k].with_surface(sec).sweep(u, placed).strain


def _sweep_jobs(jobs, profiles: list, kw: dict) -> list[np.ndarray]:
    """A worker's share of the jobs (its scenes built once for them)."""
    scenes: dict = {}
    return [_sweep_job(job, profiles, kw, scenes) for job in jobs]


def _in_workers(jobs, profiles: list, kw: dict, workers: int):
    """(indices, strains) of the jobs, in shares swept by ``workers`` spawned processes.

    Shares of about equal work, several per worker so that one slow share does not hold
    the rest up; as they finish. A job's work is taken as its positions times the
    features its section cuts plus one (a section with no dot costs next to nothing),
    the largest placed first, each in the share with least so far.
    """
    import heapq
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    cost = [job[2].size * (1 + len(job[1])) for job in jobs]
    n = min(len(jobs), 4 * workers)
    heap = [(0, i) for i in range(n)]
    members: list[list[int]] = [[] for _ in range(n)]
    for j in sorted(range(len(jobs)), key=lambda j: -cost[j]):
        total, i = heapq.heappop(heap)
        members[i].append(j)
        heapq.heappush(heap, (total + cost[j], i))
    shares = [np.array(sorted(m)) for m in members if m]
    ctx = multiprocessing.get_context("spawn")  # never forked: a caller may hold OCCT or threads
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = {pool.submit(_sweep_jobs, [jobs[i] for i in s], profiles, kw): s for s in shares}
        for f in as_completed(futures):
            yield futures[f], f.result()
