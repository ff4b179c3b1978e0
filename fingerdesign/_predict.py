"""The predicted response of a design: everything the report shows, computed once.

This is the pipeline's middle: design -> build123d solid -> section ->
strainmodel analyses. The target feature and the distractors are the design's
(``[target]``, ``[[distractor]]``; by default the SI's braille dot, about 1.5 mm base
and 0.7 mm tall, against a 4 mm bump and 0.6 mm grit); the scan image is predicted over
braille text placed inside the design's scan area, at a fixed rig height given by the
scan's touch depth. With a ``[tolerance]``, the strain curve carries the band that
printing, membrane and surface may spread it over.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

import strainmodel as sm

from . import _cache
from ._cad import Finger, cached_build
from ._depths import DepthStudy, depth_study, placement_for
from ._design import Design, unit_of
from ._draws import draws
from ._errors import DesignError
from ._records import plate_of, plate_record
from ._report import _dots_on, _summary, render_report
from ._section import analytic_section, footprint, section, sections, solver_kwargs

__all__ = [
    "Prediction",
    "predict",
    "sheet_level",
]

DOT = sm.SphericalCap(1.5, 0.7)  #: the SI's braille dot (the default target)
VIEW_TOLERANCE = 0.05  #: mm: the chord error of the parts' meshes the report shows


@dataclass
class Prediction:
    """A design's predicted response (all lengths mm, strains dimensionless).

    Parameters
    ----------
    design : Design
    profile : strainmodel.Profile
        The section at y = 0.
    kwargs : dict
        The solver's keywords (:func:`solver_kwargs`): clamps, gauge, the membrane's.
    dot : strainmodel feature
        The target, as strainmodel models it.
    positions : ndarray, mm
        The target's x in finger coordinates, for the curves.
    curve : strainmodel.Sweep
        Strain against the target's position, this design.
    comparison : dict of float to strainmodel.Sweep
        Notch width (mm) -> its sweep.
    ghosts : strainmodel.GhostReport
    peak : strainmodel.Solution
        The membrane at the strongest position.
    depth : strainmodel.DepthResponse
    touch : DepthStudy or None
        Primary and ghost against the rig's touch depth (None: no groove).
    selectivity : strainmodel.Selectivity
        Each cap's peak strain on this finger's section.
    best_width : float or None, mm
        The groove width (the insert's own, with an insert) of the variant that best tells
        the target from the distractors; None: no groove to vary.
    best_scores : ndarray
        Target over the strongest distractor, per variant.
    best_candidates : ndarray, mm
        The variants' groove widths.
    text : str
        The braille text, or a printed plate's name.
    plate : strainmodel.Surface
        What the image is over.
    image : ndarray of shape (strips, ny, nx)
        Strain.
    image_extent : (x0, x1, y0, y1), mm
        Of the pixels' centres.
    methods : list of dict
        Rows of the methods table.
    seconds : dict of str to float, s
        Each stage's time.
    placement : strainmodel.Placement or None
        Where the image's finger was held.
    level : str
        The membrane model: ``taut``, ``thick`` or ``elastic``.
    printed : dict or None
        The printed plate's or surface file's record, if any.
    band : (ndarray, ndarray) or None
        The 5th and 95th percentile strain at each position over the tolerances' draws.
    band_samples : int
        The draws.
    distractor_peaks : dict of str to float
        Each distractor's peak strain on this finger's section (riding contact).
    unit_of : callable
        A :func:`design_table` key's unit (:func:`fingerdesign._design.unit_of`).
    parts : dict of str to export.ViewMesh
        The finger's parts meshed for viewing, design coordinates.
    parts_tolerance : float, mm
        Their chord error.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 4, "ny": 2})
    >>> pred = fd.predict(d)
    >>> pred.image.shape, pred.ghosts.ghosts, pred.best_width
    ((3, 2, 4), 1, 1.6)
    """

    design: Design
    profile: sm.Profile  #: the section at y = 0
    kwargs: dict  #: clamps and gauge
    dot: sm.SphericalCap
    positions: np.ndarray  #: dot x in finger coordinates for the curves
    curve: sm.Sweep  #: strain against the dot's position, this design
    comparison: dict  #: notch width -> Sweep (SI Figure 5 kind)
    ghosts: sm.GhostReport
    peak: sm.Solution  #: the membrane at the strongest position
    depth: sm.DepthResponse
    #: primary and ghost against the rig's touch depth (None: no groove to judge by)
    touch: DepthStudy | None
    selectivity: sm.Selectivity  #: each cap's peak strain on this finger's section
    #: the groove width (the insert's own, with an insert) of the variants of this design
    #: that best tells the target from the distractors; None: no groove to vary
    best_width: float | None
    best_scores: np.ndarray  #: target over the strongest distractor, per variant
    best_candidates: np.ndarray  #: the variants' groove widths, mm
    text: str  #: the braille text, or a printed plate's name
    plate: sm.Surface  #: what the image is over (braille, a printed plate, a surface file)
    image: np.ndarray  #: (strips, ny, nx) strain
    image_extent: tuple  #: (x0, x1, y0, y1) of pixel centres
    methods: list = field(default_factory=list)  #: rows of the methods table
    seconds: dict = field(default_factory=dict)
    placement: sm.Placement | None = None  #: where the image's finger was held
    level: str = "taut"  #: the membrane model
    printed: dict | None = None  #: the printed plate's or surface file's record, if any
    #: (5th, 95th percentile) strain at each position over the tolerances' draws
    band: tuple[np.ndarray, np.ndarray] | None = None
    band_samples: int = 0
    #: each distractor's peak strain on this finger's section (riding contact)
    distractor_peaks: dict = field(default_factory=dict)
    #: a design_table key's unit ("bumps[0].x" -> "mm"), for the report's parameters
    unit_of: Callable[[str], str] = unit_of
    #: the finger's parts meshed for viewing (name -> export.ViewMesh, design coordinates)
    parts: dict = field(default_factory=dict, repr=False)
    parts_tolerance: float = VIEW_TOLERANCE  #: their chord error, mm

    def report(self, title: str | None = None, timings: bool = False, measured=None) -> str:
        """The HTML report (:func:`fingerdesign.render_report`).

        Parameters
        ----------
        title : str, optional
        timings : bool
            Show the methods' wall times.
        measured : dict, optional
            A compared scan (:func:`render_report`).

        Returns
        -------
        str
        """
        return render_report(self, title=title, timings=timings, measured=measured)

    @property
    def image_box(self) -> tuple:
        """(x0, x1, y0, y1) of the image's pixels' outer edges, mm (for ``imshow``).

        Half the scan's pitch beyond the outer pixels' centres (a one-column or one-row
        scan too).
        """
        x0, x1, y0, y1 = self.image_extent
        h = self.design.scan.pitch / 2
        return (x0 - h, x1 + h, y0 - h, y1 + h)

    def plot(self, ax=None, strip: int = 0, colorbar: bool = True, **style):
        """The predicted scan image of one strip (strain).

        With the dots marked where that strip sees them (a dot at (X, Y) is under the strip
        when the finger's centre is at (X, Y - its offset)), on ``ax`` or a new figure's
        axes (returned); ``style`` goes to ``imshow``.

        Parameters
        ----------
        ax : matplotlib Axes, optional
        strip : int
            From 0.
        colorbar : bool
        **style
            Keywords for ``imshow``.

        Returns
        -------
        matplotlib Axes
        """
        n = self.image.shape[0]
        if not (0 <= strip < n):
            raise DesignError(f"strip={strip!r}: this design has strips 0 to {n - 1}")
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure(figsize=(6, 3.2), layout="constrained").subplots()
        box = self.image_box
        im = ax.imshow(self.image[strip], origin="lower", extent=box, **({"vmin": 0} | style))
        if colorbar:
            ax.figure.colorbar(im, ax=ax, label="strain", shrink=0.9)
        _dots_on(ax, self.plate.dots, self.design.membrane.strip_offsets[strip], box)
        ax.set_title(f"{self.design.name}: strip {strip + 1} (+: the dots)", fontsize=9)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        return ax

    def _repr_html_(self) -> str:
        return _summary(self)

    def __repr__(self) -> str:
        k = int(np.argmax(self.curve.strain))
        return (
            f"Prediction({self.design.name!r}: peak strain {self.curve.strain[k]:.4g} at "
            f"x = {self.positions[k]:+.3g} mm, {self.ghosts.note}; image "
            f"{'x'.join(str(v) for v in self.image.shape)} (strips x ny x nx))"
        )


#: strip pixels from which an image is swept in more processes (with the elastic level,
#: always): below, a worker's start costs more than the share it takes
LARGE_IMAGE = 100_000


def image_workers(design: Design) -> int:
    """Processes the design's scan image is worth sweeping in: up to 2 where it is large.

    Large: the elastic level (tens of ms a position), the sheet (about half a second a
    position) over :data:`SHEET_POSITIONS` positions or more, or :data:`LARGE_IMAGE`
    strip pixels or more. One where the machine has one core.

    Parameters
    ----------
    design : Design

    Returns
    -------
    int
        1 or 2.

    Examples
    --------
    >>> import os, fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml"))
    >>> elastic = d.with_(membrane={"thickness": 0.3, "pretension": 0.03})
    >>> fd.image_workers(d), fd.image_workers(elastic) == min(2, os.cpu_count())
    (1, True)
    """
    import os

    s, m = design.scan, design.membrane
    elastic = m.thickness > 0 and m.pretension > 0
    large = s.nx * s.ny * m.strips >= LARGE_IMAGE
    sheet = sheet_level(design) and s.nx * s.ny >= SHEET_POSITIONS
    return max(1, min(2, os.cpu_count() or 1)) if (elastic or large or sheet) else 1


#: a sheet image of this many positions or more is worth a second Dask worker (its
#: start, some 3 s, is six positions' solves)
SHEET_POSITIONS = 24


def sheet_level(design: Design) -> bool:
    """Whether the design's scan image is (in part) the sheet's.

    ``[model] image = "sheet"``, or ``"auto"`` with a tension across
    (``[membrane] tension_ratio`` > 0): only such an image runs on a Dask cluster.

    Parameters
    ----------
    design : Design

    Returns
    -------
    bool

    Examples
    --------
    >>> import fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml"))
    >>> fd.sheet_level(d), fd.sheet_level(d.with_(membrane={"tension_ratio": 0.5}))
    (False, True)
    """
    image = design.model.image
    return image == "sheet" or (image == "auto" and design.membrane.tension_ratio > 0)


def scan_image(
    design: Design,
    finger: Finger,
    plate: sm.BraillePlate,
    kw: dict | None = None,
    progress=None,
    foot: sm.Footprint | None = None,
    depth: float | None = None,
    profs: list | None = None,
    workers: int = 1,
) -> np.ndarray:
    """The predicted scan image (strips, ny, nx) of the design's scan grid over ``plate``.

    A fixed rig height (:func:`placement_for`): each touch goes the scan's touch depth
    below first contact; the finger is one rigid body over the plate (its footprint).
    ``kw``, ``foot`` and ``profs`` (the strips' sections) are the finger's, computed
    from ``finger`` where not given; ``workers``: processes to sweep in
    (:func:`strainmodel.predict_image`; :func:`image_workers` says how many pay).
    """
    scan, m = design.scan, design.membrane
    if kw is None:
        kw = solver_kwargs(finger, section(finger, 0.0, tolerance=1e-4))
    if profs is None:
        profs = sections(finger, m.strip_offsets, tolerance=1e-4)
    return sm.predict_image(
        profs,
        plate,
        scan.origin,
        scan.pitch,
        scan.nx,
        scan.ny,
        m.strip_offsets,
        strip_width=m.strip_width,
        progress=progress,
        footprint=foot if foot is not None else footprint(finger),
        placement=placement_for(design, depth),
        workers=workers,
        **kw,
    )


#: the sheet's tolerance is at least this (strain): its grids halve three times at most
SHEET_TOLERANCE = 1e-5


def sheet_scan_image(
    design: Design,
    finger: Finger,
    plate,
    kw: dict,
    progress=None,
    workers: int = 1,
    scheduler: str | None = None,
    strips: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The scan image at the sheet level, its bounds, and where the sheet was solved.

    :func:`strainmodel.sheet_image` over the design's scan grid, the finger's
    footprint and strips, ``membrane.tension_ratio`` across; on a local Dask cluster of
    ``workers`` processes, or ``scheduler``'s. With ``strips`` (the strips' image,
    ``[model] image = "auto"``) the sheet is solved only where it would change them.
    """
    scan, m = design.scan, design.membrane
    return sm.sheet_image(
        footprint(finger),
        plate,
        scan.origin,
        scan.pitch,
        scan.nx,
        scan.ny,
        m.strip_offsets,
        m.strip_width,
        tension_ratio=m.tension_ratio,
        clamps=kw.get("clamps"),
        gauge=kw.get("gauge"),
        placement=placement_for(design, None),
        tolerance=max(design.model.tolerance, SHEET_TOLERANCE),
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        strips=strips,
    )


def _method_row(what: str, sw: sm.Sweep, seconds: float) -> dict:
    return {
        "analysis": what,
        "methods": dict(sorted(sw.method_counts.items())),
        "levels": dict(sorted(sw.level_counts.items())),
        "max_error_bound": float(sw.error_bound.max()),
        "seconds": seconds,
    }


def predict(
    design: Design,
    finger: Finger | None = None,
    text: str | None = None,
    progress=None,
    plate_origin=None,
    plate: dict | None = None,
    tolerance: float | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
) -> Prediction:
    """Build (if needed), section and analyse ``design``; ``progress(done, total)`` per row.

    The scan image is predicted over ``text`` in braille at ``plate_origin`` (mm;
    defaults: the design's, see :func:`braille_plate`), or over the plate a ``plate``
    record describes (:func:`plate_of`: a printed test plate). ``tolerance`` (strain):
    in place of the design's ``[model] tolerance``, every answer's error bound and the
    level ``auto`` answers at.

    Parameters
    ----------
    design : Design
    finger : Finger, optional
        Default: the design's (:func:`cached_build`).
    text : str, optional
        Braille text (default ``scan.text``).
    progress : callable, optional
        ``progress(done, total)``, as the image's rows are predicted.
    plate_origin : (x, y), optional, mm
    plate : dict, optional
        A plate record, instead of ``text`` and ``plate_origin``.
    tolerance : float, optional, strain
    workers : int, optional
        Processes for the scan image (default :func:`image_workers`'s choice); at the
        sheet level (``[model] image = "sheet"``, or ``"auto"`` under a tension ratio)
        a local Dask cluster of that many.
    scheduler : str, optional
        At the sheet level, a running Dask scheduler's address instead.

    Returns
    -------
    Prediction

    Examples
    --------
    The quick scan's finger (a 5 mm groove) over the SI's braille dot:

    >>> import fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 4, "ny": 2})
    >>> pred = fd.predict(d)
    >>> round(float(pred.peak.strain), 3), pred.ghosts.ghosts  # a ghost pair in the groove
    (0.087, 1)
    """
    t0 = time.perf_counter()
    if tolerance is not None:
        design = design.with_(model={"tolerance": tolerance})
    finger = finger if finger is not None else cached_build(design)
    prof = section(finger, 0.0, tolerance=1e-4)
    kw = solver_kwargs(finger, prof)
    seconds = {"build_and_section": time.perf_counter() - t0}
    methods = []
    half = design.finger.width / 2
    x = np.linspace(-half - 1.0, half + 1.0, 1201)

    dot = design.target.feature()
    t = time.perf_counter()
    curve = sm.position_response(prof, dot, x, **kw)
    methods.append(_method_row("strain vs position (CAD section)", curve, time.perf_counter() - t))
    g = design.groove.width if design.groove is not None else None
    ghosts = sm.ghost_analysis(x, curve.strain, groove_width=g)
    peak = curve.solution(int(np.argmax(curve.strain)))

    t = time.perf_counter()
    widths = sorted({round(w, 3) for w in ((g or 1.6) / 2, 1.6, g or 1.6, 2 * (g or 1.6))})
    xs = np.linspace(-1.0, max(widths) + 1.0, 801)
    comparison = sm.notch_comparison(dot, widths, xs)
    for w, sw in comparison.items():
        methods.append(_method_row(f"notch {w:g} mm, strain vs position", sw, 0.0))
    methods[-1]["seconds"] = time.perf_counter() - t

    t = time.perf_counter()
    y_max = np.arange(1, 8) / 10 * (dot.height / DOT.height)  # up to the target's height
    # A fixed height only limits the penetration, so strain there never exceeds riding
    # contact's: the peaks lie where the riding curve is strained (and its neighbours).
    live = np.flatnonzero(np.convolve(curve.strain > 0, np.ones(5), mode="same") > 0)
    xd = x[live][::2] if live.size >= 6 else x[::2]
    depth = sm.depth_response(prof, dot, y_max, xd, **kw)
    seconds["depth"] = time.perf_counter() - t
    t = time.perf_counter()
    # The rig's touch depth, at fixed heights: primary and ghost (a groove to judge by).
    touch = (
        depth_study(design, finger=finger, positions=x[::2], profile=prof)
        if design.groove
        else None
    )
    seconds["touch_depth"] = time.perf_counter() - t

    t = time.perf_counter()
    caps = [sm.SphericalCap(w, min(dot.height, w / 2)) for w in (0.6, 1.0, 1.5, 2.0, 3.0, 4.0)]
    # this finger's own section: each cap's peak strain as it passes under it
    xs_ = x[::4]  # 0.05 mm: the peaks to a few per cent, which these comparisons need
    peaks = np.array([sm.position_response(prof, c, xs_, **kw).strain.max() for c in caps])
    sel = sm.Selectivity(g or 0.0, np.array([2 * c.half_width for c in caps]), peaks)
    best, scores, candidates = _best_variant(design, dot, xs_)
    distractor_peaks = {
        f.describe(): float(sm.position_response(prof, f.feature(), xs_, **kw).strain.max())
        for f in design.distractors
    }
    seconds["selectivity"] = time.perf_counter() - t

    t = time.perf_counter()
    scan, m = design.scan, design.membrane
    ox, oy = scan.origin
    w_area, h_area = (scan.nx - 1) * scan.pitch, (scan.ny - 1) * scan.pitch
    if plate is None:
        plate = plate_record(design, text, plate_origin)
    plate_rec = plate if ("dots" in plate or "surface" in plate) else None  # printed, or a file
    plate = plate_of(design, plate)
    procs = image_workers(design) if workers is None else workers
    if sheet_level(design):
        strips = None
        if design.model.image == "auto":  # the strips first, the sheet where it matters
            strips = scan_image(design, finger, plate, kw)  # ms a position: in process
        image, bounds, solved = sheet_scan_image(
            design, finger, plate, kw, progress, workers=procs, scheduler=scheduler,
            strips=strips,
        )  # fmt: skip
        n_sheet = int(solved.sum()) * m.strips
        counts = {"finite elements": n_sheet, "auto": int(image.size) - n_sheet}
        levels = {"sheet": n_sheet, _level_of(design): int(image.size) - n_sheet}
        image_row = {"methods": {k: v for k, v in sorted(counts.items()) if v},
                     "levels": {k: v for k, v in sorted(levels.items()) if v},
                     "max_error_bound": float(bounds.max())}  # fmt: skip
    else:
        image = scan_image(design, finger, plate, kw, progress=progress, workers=procs)
        image_row = {"methods": {"auto": int(image.size)},
                     "levels": {_level_of(design): int(image.size)},
                     "max_error_bound": 1e-6}  # fmt: skip
    seconds["image"] = time.perf_counter() - t
    t = time.perf_counter()
    band, band_n = _band(design, x, kw)
    seconds["tolerance_band"] = time.perf_counter() - t
    methods.append(
        {
            "analysis": f"scan image {scan.nx} x {scan.ny} x {m.strips} strips",
            **image_row,
            "seconds": seconds["image"],
        }
    )
    t = time.perf_counter()
    parts = view_meshes(finger)
    seconds["parts_meshes"] = time.perf_counter() - t
    return Prediction(
        design=design,
        profile=prof,
        kwargs=kw,
        dot=dot,
        positions=x,
        curve=curve,
        comparison=comparison,
        ghosts=ghosts,
        peak=peak,
        depth=depth,
        touch=touch,
        selectivity=sel,
        best_width=best,
        best_scores=scores,
        best_candidates=candidates,
        distractor_peaks=distractor_peaks,
        text=plate.text,
        plate=plate,
        printed=plate_rec,
        image=image,
        image_extent=(ox, ox + w_area, oy, oy + h_area),
        methods=methods,
        seconds=seconds,
        placement=placement_for(design),
        level=_level_of(design),
        band=band,
        band_samples=band_n,
        parts=parts,
    )


def view_meshes(finger: Finger, tolerance: float = VIEW_TOLERANCE) -> dict:
    """The finger's parts as meshes to look at, in design coordinates.

    Unchecked and coarse: the print files are meshed and checked by
    :func:`export.export_parts`. A cached finger's (:func:`cached_build`) are read from
    the section cache where they were meshed before.
    """
    import export

    entry = _cache.key(finger.design, "view", tolerance=tolerance) if finger.cached else None
    kept = _cache.load(entry)
    names = list(finger.parts)
    if _cache.mesh_arrays(kept, names):
        return {n: export.ViewMesh(kept[f"{n}.v"], kept[f"{n}.f"]) for n in names}
    meshes = {}
    for name, solid in finger.solids.items():
        m = export.tessellate(solid, tolerance, measure=False)
        meshes[name] = export.ViewMesh(m.vertices, m.faces)
    arrays = {
        f"{n}.{a}": getattr(m, k)
        for n, m in meshes.items()
        for a, k in (("v", "vertices"), ("f", "faces"))
    }
    _cache.store(entry, **arrays)
    return meshes


def _best_variant(design: Design, dot, x: np.ndarray):
    """Variants of this design that differ only in their groove's width.

    An insert's own groove, with an insert; on their analytic sections. Returns (the width
    whose target over strongest distractor is highest, the scores, the widths); (None, [],
    []) for a finger without a groove.
    """
    from dataclasses import replace

    g, ins = design.groove, design.insert
    if g is None:
        return None, np.zeros(0), np.zeros(0)
    widths, scores = [], []
    for w in (0.8, 1.2, 1.6, 2.0, 3.0, 5.0):
        try:
            if ins is not None:
                v = design.with_(insert=replace(ins, groove_width=w))
            else:
                v = design.with_(groove=replace(g, width=w))
        except DesignError:
            continue  # not a design (too wide for the finger or the insert)
        prof = analytic_section(v)
        kw = solver_kwargs(v, prof)
        t = sm.position_response(prof, dot, x, **kw).strain.max()
        d = max(
            sm.position_response(prof, f.feature(), x, **kw).strain.max()
            for f in design.distractors
        )
        widths.append(w)
        scores.append(t / d if d > 0 else np.inf)
    if not widths:
        return None, np.zeros(0), np.zeros(0)
    scores = np.array(scores)
    return float(widths[int(np.argmax(scores))]), scores, np.array(widths)


def _band(design: Design, x: np.ndarray, kw: dict):
    """The 5th and 95th percentile of the strain curve over the tolerances' draws.

    On the analytic sections of each finger as printed; (None, 0) without tolerances.
    """
    tol = design.tolerance
    if not tol.any:
        return None, 0
    n = tol.samples if tol.samples is not None else 32
    curves = []
    for printed, target, _ in draws(design, n):
        prof = analytic_section(printed)
        curves.append(sm.position_response(prof, target, x, **solver_kwargs(printed, prof)).strain)
    c = np.array(curves)
    return (np.percentile(c, 5, axis=0), np.percentile(c, 95, axis=0)), n


def _level_of(design: Design) -> str:
    m = design.membrane
    if m.thickness > 0:
        return "elastic" if m.pretension > 0 else "thick"
    return "taut"
