"""Design search: from a target feature to the finger to print (docs/search.md).

A search file is a design file (its ``[finger]``, ``[membrane]``, ``[scan]``,
``[target]``, ``[[distractor]]`` and ``[tolerance]`` tables) plus a ``[search]`` table
that declares the design space: groove, insert and bump families with ranges, the
printer's limits and the study's size. Each candidate is judged by :func:`evaluate`
on its analytic section (no CAD), robustly: percentiles over a Monte Carlo of the
tolerances, whose draw count a convergence test chooses. :func:`run_study` searches
with Optuna (TPE, multi-objective) on SQLite storage, so a study resumes after a kill;
evaluations run on Dask (a local cluster, or ``scheduler`` for an existing one), in
batches whose trials depend only on the seed and what was finished before them, so
the same seed gives the same trials on one worker or many. The final candidates are
checked on real build123d sections before one is chosen.
"""

from __future__ import annotations

import hashlib
import json
import math
import reprlib
import time
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

import strainmodel as sm

from ._cad import build
from ._design import (
    Bump,
    Design,
    DesignError,
    Groove,
    Insert,
    design_from_dict,
    design_table,
    design_to_toml,
    load_design,
)
from ._draws import draws
from ._errors import FingerDesignError
from ._predict import predict
from ._report import render_report
from ._section import analytic_section, section, solver_kwargs
from ._values import _g, _num, read_toml
from .bumps import SHAPES as BUMP_SHAPES
from .grooves import SHAPES

__all__ = [
    "Family",
    "Objectives",
    "Search",
    "SearchError",
    "Study",
    "evaluate",
    "load_spec",
    "run_study",
]

OBJECTIVES = ("selectivity", "ghost_ratio", "sensitivity")  #: what the front trades
DIRECTIONS = ("maximize", "minimize", "maximize")
#: each objective's robust statistic: the percentile of the draws that is worst for it
PERCENTILE = {"selectivity": 5, "ghost_ratio": 95, "sensitivity": 5, "localisation": 95}
MAX_SELECTIVITY = 1e3  #: a distractor that never strains the membrane: capped here
MAX_TRIALS = 10_000
_SAMPLE_STEPS = (8, 16, 32, 64, 128, 256)  #: the convergence test's draw counts
_CONVERGED = 0.05  #: relative change of every robust figure from N to 2N draws
_STEP = 0.05  #: mm between the feature's positions along a sweep


class SearchError(FingerDesignError, ValueError):
    """A search file or study that cannot be run (names the field or the file)."""


@dataclass(frozen=True)
class Family:
    """One kind of finger to search: ``groove``, ``insert`` or ``bump``.

    With the ranges (``[low, high]``, mm) or choices (groove ``shape``) of its parameters.
    """

    name: str
    params: tuple  #: sorted (key, [low, high] or [choices]) pairs

    PARAMS = {  # noqa: RUF012 - a class constant
        "groove": {"shape": "choices", "width": "mm", "depth": "mm"},
        "insert": {"groove_width": "mm", "recess": "mm"},
        "bump": {"shape": "choices", "diameter": "mm", "height": "mm"},
    }
    #: each family's registry of shapes, and the shapes it searches unless told
    REGISTRIES = {"groove": (SHAPES, ["rect"]), "bump": (BUMP_SHAPES, ["round"])}  # noqa: RUF012


@dataclass(frozen=True)
class Search:
    """A search: the base design, the families to try, the printer and the study.

    Parameters
    ----------
    base : Design
        The design every candidate varies.
    families : tuple of Family
    trials : int
        Trials in the study, in all.
    batch : int
        Trials asked together and evaluated in parallel.
    seed : int
    min_wall : float, mm
        The thinnest wall beside a groove or in an insert.
    nozzle : float, mm
        Nothing narrower than this prints.
    max_ghost : float
        The chosen design's robust ghost ratio, at most.
    verify : int
        Front members checked on build123d sections.
    agree : float
        Analytic and CAD figures must agree within this (relative).
    fingerprint : str
        Of the file's text: a resumed study must be the same search.
    strips : tuple
        The strips' layout, searched with every family: ``(("gap", (lo, hi)), ("width",
        (lo, hi)))``, mm; empty: the base design's.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> search = fd.load_spec(fd.example("search_braille.toml"))
    >>> search.trials, [f.name for f in search.families]
    (48, ['groove', 'insert'])
    """

    base: Design
    families: tuple[Family, ...]
    trials: int = 64  #: trials in the study, in all
    batch: int = 8  #: trials asked together and evaluated in parallel
    seed: int = 0
    min_wall: float = 0.8  #: mm: the thinnest wall beside a groove or in an insert
    nozzle: float = 0.4  #: mm: nothing narrower than this prints
    max_ghost: float = 0.2  #: the chosen design's robust ghost ratio, at most
    verify: int = 3  #: front members checked on build123d sections
    agree: float = 0.02  #: analytic and CAD figures must agree within this (relative)
    fingerprint: str = ""  #: of the file's text: a resumed study must be the same search
    #: the strips' layout, searched with every family: (("gap", (lo, hi)), ("width", ...))
    strips: tuple = ()


def _pair(where: str, value, unit: str = "mm") -> tuple[float, float]:
    if (
        not isinstance(value, list)
        or len(value) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    ):
        raise SearchError(f"{where}={value!r} must be [low, high] in {unit}")
    try:
        lo, hi = float(value[0]), float(value[1])
    except OverflowError:  # a TOML integer of hundreds of digits
        raise SearchError(f"{where}={reprlib.repr(value)} {unit} must be finite") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo < 0 or lo > hi:
        raise SearchError(f"{where}=[{_g(lo)}, {_g(hi)}] {unit} must be finite, >= 0, low <= high")
    return (lo, hi)


def _scalar(where: str, value, unit: str = "mm") -> float:
    """A finite number >= 0 (a setting, not a range: its message shows one number)."""
    try:
        v = _num(where, value, unit)
    except DesignError as err:  # (a search file's error, as the rest of it says)
        raise SearchError(str(err)) from None
    if v < 0:
        raise SearchError(f"{where}={_g(v)} {unit} must be a finite number >= 0")
    return v


def _whole(where: str, value, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise SearchError(f"{where}={value!r} must be a whole number in {low}..{high}")
    return value


def _shape_options(registry, shapes) -> dict:
    """The options of the ``shapes`` (name -> [(shape, Option)]), to be varied."""
    out: dict = {}
    for name in shapes:
        for key, opt in registry[name].options.items():
            out.setdefault(key, []).append((name, opt))
    return out


def _option_range(where: str, value, options) -> tuple[float, float]:
    """``[low, high]`` inside each shape's own range for the option (strictly)."""
    unit = options[0][1].unit
    if not (isinstance(value, list) and len(value) == 2):
        raise SearchError(f"{where}={value!r} must be [low, high] in {unit}")
    try:
        lo, hi = options[0][1].check(where, value[0]), options[0][1].check(where, value[1])
        for _, opt in options[1:]:  # (another shape's option of the same name)
            opt.check(where, lo)
            opt.check(where, hi)
    except DesignError as err:
        raise SearchError(f"{err} (the shape's own range)") from err
    if lo > hi:
        raise SearchError(f"{where}=[{_g(lo)}, {_g(hi)}] {unit}: low must be <= high")
    return (lo, hi)


def _family(name: str, table) -> Family:
    where = f"search.{name}"
    if not isinstance(table, dict):
        raise SearchError(f"[{where}] must be a table")
    known = dict(Family.PARAMS[name])
    options: dict = {}
    registry, usual = Family.REGISTRIES.get(name, ({}, []))
    if "shape" in known:  # the shapes' own options may be varied too ([search.groove] angle)
        shapes = table.get("shape", usual)
        if isinstance(shapes, list):
            given = (s for s in shapes if isinstance(s, str) and s in registry)
            options = _shape_options(registry, given)
            known.update(dict.fromkeys(options, "option"))
    params = {}
    for key, value in table.items():
        if key not in known:
            raise SearchError(f"{where}: unknown key {key!r} (known: {', '.join(known)})")
        if known[key] == "choices":
            if not isinstance(value, list) or not value:
                raise SearchError(f"{where}.{key}={value!r} must be a non-empty list")
            for v in value:
                if not isinstance(v, str) or v not in registry:
                    names = " | ".join(registry)
                    raise SearchError(f"{where}.{key}: {v!r} must be one of {names}")
                if name == "bump":
                    _check_sized_by_diameter(where, v)
            params[key] = sorted(set(value))
        elif known[key] == "option":
            params[key] = list(_option_range(f"{where}.{key}", value, options[key]))
        else:
            params[key] = list(_pair(f"{where}.{key}", value))
    defaults = {
        "groove": {"shape": ["rect"], "width": [0.8, 5.0], "depth": [2.0, 2.0]},
        "insert": {"groove_width": [0.8, 3.0], "recess": [0.0, 0.0]},
        "bump": {"diameter": [1.0, 4.0], "height": [0.3, 1.0]},
    }[name]
    for key, value in defaults.items():
        params.setdefault(key, value)
    for key in ("width", "depth", "groove_width", "diameter", "height"):
        if key in params and params[key][0] <= 0:
            raise SearchError(f"{where}.{key}={params[key]!r} mm: sizes must be > 0")
    return Family(name, tuple(sorted((k, tuple(v)) for k, v in params.items())))


def _check_sized_by_diameter(where: str, shape: str) -> None:
    """Refuse a bump shape not sized by one diameter (an oval's two spans).

    The bump family varies one diameter and a height: such a shape cannot be one of its
    candidates.
    """
    try:
        Bump(shape=shape, diameter=2.0, height=0.5)
    except DesignError as err:
        raise SearchError(
            f"{where}.shape: {shape!r} is not sized by one diameter (the bump family varies "
            f"diameter and height): {err}"
        ) from err


def _strips(table) -> tuple:
    """``[search.strips]``: the strips' ``width`` and the ``gap`` between them, mm."""
    if not isinstance(table, dict):
        raise SearchError("[search.strips] must be a table")
    out = {}
    for key, value in table.items():
        if key not in ("width", "gap"):
            raise SearchError(f"search.strips: unknown key {key!r} (known: width, gap)")
        out[key] = _pair(f"search.strips.{key}", value)
    if "width" in out and out["width"][0] <= 0:
        raise SearchError(f"search.strips.width={list(out['width'])!r} mm: must be > 0")
    out.setdefault("width", (1.0, 1.0))
    out.setdefault("gap", (1.0, 1.0))
    return tuple(sorted(out.items()))


def search_from_dict(data: dict, name: str = "search", text: str = "") -> Search:
    """A :class:`Search` from a parsed search file (docs/search.md)."""
    data = dict(data)
    table = data.pop("search", None)
    if not isinstance(table, dict):
        raise SearchError("a search file needs a [search] table (docs/search.md)")
    try:
        base = design_from_dict(data, name=name)
    except DesignError as err:
        raise SearchError(str(err)) from err
    table = dict(table)
    fams = tuple(_family(k, table.pop(k)) for k in list(table) if k in Family.PARAMS)
    strips = _strips(table.pop("strips")) if "strips" in table else ()
    if not fams:
        raise SearchError(
            "search: an empty design space: declare [search.groove], [search.insert] or "
            "[search.bump]"
        )
    settings = {
        "trials": lambda v: _whole("search.trials", v, 1, MAX_TRIALS),
        "batch": lambda v: _whole("search.batch", v, 1, 256),
        "seed": lambda v: _whole("search.seed", v, 0, 2**31 - 1),
        "verify": lambda v: _whole("search.verify", v, 1, 20),
        "min_wall": lambda v: _scalar("search.min_wall", v),
        "nozzle": lambda v: _scalar("search.nozzle", v),
        "max_ghost": lambda v: _scalar("search.max_ghost", v, "(ratio)"),
        "agree": lambda v: _scalar("search.agree", v, "(relative)"),
    }
    kw = {}
    for key, value in table.items():
        if key not in settings:
            known = ", ".join([*settings, *Family.PARAMS, "strips"])
            raise SearchError(f"search: unknown key {key!r} (known: {known})")
        kw[key] = settings[key](value)
    if kw.get("nozzle", 0.4) <= 0:
        raise SearchError("search.nozzle must be > 0 mm")
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
    s = Search(base=base, families=fams, fingerprint=digest, strips=strips, **kw)
    _check_reachable(s)
    return s


def load_spec(path) -> Search:
    """Read a search file: a design file with a ``[search]`` table (docs/search.md).

    Parameters
    ----------
    path : path-like
        The TOML file; its stem names the base design where it names none.

    Returns
    -------
    Search

    Examples
    --------
    >>> import fingerdesign as fd
    >>> search = fd.load_spec(fd.example("search_braille.toml"))
    >>> search.base.target, search.max_ghost
    (Target(kind=<FeatureKind.BRAILLE: 'braille'>, width=1.5, height=0.7, depths=(0.3, 0.5)), 0.2)
    """
    p = Path(path)
    data, text = read_toml(p, "search file", SearchError)
    try:
        return search_from_dict(data, name=data.get("name", p.stem), text=text)
    except (SearchError, DesignError, TypeError) as err:
        raise SearchError(f"{p.name}: {err}") from err


# -- candidates -----------------------------------------------------------------------


def suggest(trial, search: Search) -> dict:
    """The trial's parameters (Optuna's define-by-run: each family its own)."""
    fams = {f.name: f for f in search.families}
    family = trial.suggest_categorical("family", sorted(fams))
    out = {"family": family}
    for key, rng in fams[family].params:
        name = f"{family}.{key}"
        if key == "shape":
            out[name] = trial.suggest_categorical(name, list(rng))
        elif rng[0] == rng[1]:
            out[name] = rng[0]
        else:
            out[name] = trial.suggest_float(name, rng[0], rng[1])
    for key, rng in search.strips:  # the strips go with every family
        name = f"strips.{key}"
        out[name] = rng[0] if rng[0] == rng[1] else trial.suggest_float(name, rng[0], rng[1])
    return out


def candidate(search: Search, params: dict) -> Design:
    """The design a trial's parameters stand for; DesignError if it is not printable."""
    base, fam = search.base, params["family"]
    f = base.finger
    flat = f.width - 2 * f.edge_radius  # the bottom the grooves must fit in, mm
    # sizes to the hundredth of a millimetre (a tenth of what a printer resolves); a
    # shape's own options as drawn (their units are their own)
    sizes = Family.PARAMS[fam]
    p = {
        k.split(".", 1)[1]: round(v, 2) if isinstance(v, float) and k.split(".", 1)[1] in sizes
        else v
        for k, v in params.items()
        if k.startswith(f"{fam}.")
    }  # fmt: skip
    for key, rng in next(f for f in search.families if f.name == fam).params:
        if key != "shape" and rng[0] == rng[1]:
            p.setdefault(key, rng[0])  # a fixed value: not a parameter of the trial
    if fam == "groove":  # (with the options of its shape the family varies)
        own = {k: p[k] for k in SHAPES[p["shape"]].options if k in p}
        g = Groove(p["shape"], p["width"], p["depth"], own)
        if g.width < search.nozzle:
            raise DesignError(
                f"groove.width={_g(g.width)} mm is narrower than the nozzle "
                f"({_g(search.nozzle)} mm)"
            )
        wall = (flat - g.span) / 2
        if wall < search.min_wall:
            raise DesignError(
                f"groove.width={_g(g.width)} mm leaves {_g(wall)} mm walls, less than "
                f"search.min_wall={_g(search.min_wall)} mm"
            )
        d = base.with_(groove=g, insert=None, bumps=(), name=f"{base.name}-groove")
    elif fam == "insert":
        outer = base.groove if base.groove is not None and base.groove.shape == "rect" else None
        outer = outer or Groove("rect", 5.0, 2.0)
        clearance = base.insert.clearance if base.insert is not None else 0.1
        ins = Insert(groove_width=p["groove_width"], clearance=clearance, recess=p["recess"])
        if ins.groove_width < search.nozzle:
            raise DesignError(
                f"insert.groove_width={_g(ins.groove_width)} mm is narrower than the nozzle "
                f"({_g(search.nozzle)} mm)"
            )
        wall = (outer.width - 2 * clearance - ins.groove_width) / 2
        if wall < search.min_wall:
            raise DesignError(
                f"insert.groove_width={_g(ins.groove_width)} mm leaves {_g(wall)} mm insert "
                f"walls, less than search.min_wall={_g(search.min_wall)} mm"
            )
        d = base.with_(groove=outer, insert=ins, bumps=(), name=f"{base.name}-insert")
    else:  # (a file's [search.bump] without shapes: round, not a parameter of the trial)
        shape = p.get("shape", "round")
        own = {k: p[k] for k in BUMP_SHAPES[shape].options if k in p}
        b = Bump(shape=shape, diameter=p["diameter"], height=p["height"], options=own)
        if b.diameter < 2 * search.nozzle:
            raise DesignError(
                f"bump.diameter={_g(b.diameter)} mm is under two nozzle widths "
                f"({_g(2 * search.nozzle)} mm)"
            )
        d = base.with_(groove=None, insert=None, bumps=(b,), name=f"{base.name}-bump")
    if search.strips:
        s = dict(search.strips)
        w = round(params.get("strips.width", s["width"][0]), 2)
        gap = round(params.get("strips.gap", s["gap"][0]), 2)
        d = d.with_(membrane=replace(d.membrane, strip_width=w, strip_pitch=round(w + gap, 2)))
    return d


def _check_reachable(search: Search) -> None:
    """Refuse a search in which no design can see the target (one line, the field)."""
    t = search.base.target
    if t.depths[1] >= t.height:
        raise SearchError(
            f"target.depths=[{_g(t.depths[0])}, {_g(t.depths[1])}] mm: a touch as deep as "
            f"the {_g(t.height)} mm target is tall presses the finger's face into the "
            "surface; no design sees the target there"
        )
    tol = search.base.tolerance
    if tol.print and tol.print >= t.width / 2:
        raise SearchError(
            f"tolerance.print={_g(tol.print)} mm is larger than the target "
            f"({_g(t.width)} mm wide): no print can resolve it"
        )


# -- objectives -----------------------------------------------------------------------


@dataclass(frozen=True)
class Objectives:
    """A design's figures, robust over the tolerances (docs/search.md: formulas).

    ``robust[name]`` is the percentile of the draws worst for that figure
    (:data:`PERCENTILE`); ``bounds[name]`` its 90 % distribution-free interval (from
    the order statistics); ``nominal`` the figures of the design as drawn; ``draws``
    every draw's figures.
    """

    robust: dict
    bounds: dict
    nominal: dict
    draws: dict
    samples: int

    def values(self) -> tuple[float, ...]:
        """The robust figures the study trades (:data:`OBJECTIVES`), in order."""
        return tuple(self.robust[k] for k in OBJECTIVES)

    def to_dict(self) -> dict:
        return {
            "robust": self.robust,
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "nominal": self.nominal,
            "samples": self.samples,
        }


def figures(
    design: Design, target: sm.Feature, distractors, profile=None, coverage: bool = False
) -> dict:
    """The four figures of one finger over one surface (analytic section, y = 0).

    The rig holds the finger at a fixed height, a depth below the target's first
    contact (``scan.compliance`` of the give is the finger's); distractors are met at
    the same height. ``sensitivity``: the target's peak strain at the shallowest depth;
    ``selectivity``: its peak over the strongest distractor's, at the deepest;
    ``ghost_ratio``: the strongest secondary peak over the main one, at the deepest;
    ``localisation``: the main peak's full width at half maximum, mm. ``profile``:
    the section to use instead (the CAD one, to verify). ``coverage``: a round target
    may lie anywhere across the strips, so sensitivity is the worst over its centre's
    offset from the nearest strip (0, a quarter and half the pitch), each strip seeing
    the target's section at its own y averaged over its width (docs/search.md).
    """
    prof = analytic_section(design) if profile is None else profile
    kw = solver_kwargs(design, prof)
    half = design.finger.width / 2
    x = np.arange(-half - 1.0, half + 1.0 + _STEP / 2, _STEP)
    lo, hi = design.target.depths
    m, phi = design.membrane, design.scan.compliance

    def curve(feature, depth):
        place = sm.FixedHeight(target.height + m.thickness - depth, compliance=phi)
        return sm.sweep(prof, sm.Plate([(feature, 0.0)]), -x, placement=place, **kw).strain

    shallow = curve(target, lo)
    if coverage and isinstance(target, sm.SphericalCap):
        sens = _covered(design, target, curve, lo)
    else:
        sens = float(shallow.max())
    deep = curve(target, hi) if hi != lo else shallow
    worst = max(float(curve(d, hi).max()) for d in distractors)
    peak = float(deep.max())
    sel = peak / worst if worst > 0 else MAX_SELECTIVITY
    ghosts = sm.ghost_analysis(x, deep) if peak > 0 else None
    ratio = 0.0
    if ghosts is not None and len(ghosts.heights) > 1:
        h = np.sort(ghosts.heights)[::-1]
        ratio = float(h[1] / h[0])
    return {
        "selectivity": float(min(sel, MAX_SELECTIVITY)),
        "ghost_ratio": ratio,
        "sensitivity": sens,
        "localisation": _fwhm(x, deep),
    }


_GAUSS = np.polynomial.legendre.leggauss(3)  #: across a strip's width


def _covered(design: Design, target: sm.SphericalCap, curve, depth: float) -> float:
    """The worst peak strain a strip records of the target, over its offset.

    The target centre's offset from the nearest strip; a strip records its width's
    average of the target's sections.
    """
    m = design.membrane
    a, h = target.base_diameter / 2, target.height
    big = (a * a + h * h) / (2 * h)
    half = m.strip_pitch / 2 if m.strips > 1 else m.strip_width / 2
    nodes, weights = _GAUSS
    worst = math.inf
    for centre in (0.0, half / 2, half):
        acc = None
        for node, wt in zip(nodes, weights, strict=True):
            dy = abs(centre + node * m.strip_width / 2)
            if dy >= a:
                s = 0.0
            else:
                hs = math.sqrt(big * big - dy * dy) - (big - h)
                cut = sm.SphericalCap(2 * math.sqrt(a * a - dy * dy), max(hs, 1e-6))
                s = curve(cut, depth)
            acc = wt / 2 * s if acc is None else acc + wt / 2 * s
        worst = min(worst, float(np.max(acc)))
    return worst


def _fwhm(x: np.ndarray, s: np.ndarray) -> float:
    i = int(np.argmax(s))
    if s[i] <= 0:
        return float("nan")
    above = s >= s[i] / 2
    left = i
    while left > 0 and above[left - 1]:
        left -= 1
    right = i
    while right < len(s) - 1 and above[right + 1]:
        right += 1
    return float(x[right] - x[left] + (x[1] - x[0]))


def _quantile_bounds(values: np.ndarray, q: float) -> tuple[float, float]:
    """A 90 % distribution-free interval for the q-quantile (order statistics)."""
    from scipy.stats import binom

    v = np.sort(values)
    n = len(v)
    if n < 2:
        return (float(v[0]), float(v[0]))
    lo = int(binom.ppf(0.05, n, q))
    hi = int(binom.ppf(0.95, n, q))
    return (float(v[max(lo - 1, 0)]), float(v[min(hi, n - 1)]))


def _robust(per_draw: dict) -> tuple[dict, dict]:
    robust, bounds = {}, {}
    for k, q in PERCENTILE.items():
        v = np.asarray(per_draw[k], dtype=float)
        v = v[np.isfinite(v)]
        if v.size == 0:
            robust[k], bounds[k] = float("nan"), (float("nan"), float("nan"))
            continue
        robust[k] = float(np.percentile(v, q, method="inverted_cdf"))
        bounds[k] = _quantile_bounds(v, q / 100)
    return robust, bounds


def evaluate(
    design: Design, samples: int | None = None, seed: int = 0, coverage: bool = False
) -> Objectives:
    """The design's figures (:func:`figures`), robust over its ``[tolerance]``.

    ``samples`` Monte Carlo draws (default ``tolerance.samples``, else
    :func:`choose_samples`); a design without tolerances is one draw.

    Parameters
    ----------
    design : Design
    samples : int, optional
        Monte Carlo draws.
    seed : int
        Of the draws.
    coverage : bool
        Sensitivity as the worst over the target's offset from the nearest strip
        (:func:`figures`).

    Returns
    -------
    Objectives

    Examples
    --------
    >>> import fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml"))
    >>> ob = fd.evaluate(d)
    >>> sorted(ob.nominal), round(ob.nominal["selectivity"], 2)
    (['ghost_ratio', 'localisation', 'selectivity', 'sensitivity'], 1.72)
    """
    tol = design.tolerance
    if samples is None:
        samples = (
            tol.samples if tol.samples is not None else choose_samples(design, seed, coverage)[0]
        )
    feats = [d.feature() for d in design.distractors]
    nominal = figures(design, design.target.feature(), feats, coverage=coverage)
    if not tol.any:
        per = {k: [v] for k, v in nominal.items()}
        robust, bounds = _robust(per)
        return Objectives(robust, bounds, nominal, per, 1)
    per = {k: [] for k in PERCENTILE}
    for printed, tgt, dis in draws(design, samples, seed):
        for k, v in figures(printed, tgt, dis, coverage=coverage).items():
            per[k].append(v)
    robust, bounds = _robust(per)
    return Objectives(robust, bounds, nominal, per, samples)


def choose_samples(design: Design, seed: int = 0, coverage: bool = False) -> tuple[int, dict]:
    """The fewest draws (8, 16, ... 256) at which the robust figures settle.

    They change by at most 5 % (relative, or 1e-3 absolute) when the draws are doubled;
    returns (count, the figures at each count tried).
    """
    if not design.tolerance.any:
        return 1, {}
    per = {k: [] for k in PERCENTILE}
    done = 0
    history = {}

    def upto(n):
        nonlocal done
        for printed, tgt, dis in draws(design, n, seed)[done:]:
            for k, v in figures(printed, tgt, dis, coverage=coverage).items():
                per[k].append(v)
        done = n
        return _robust({k: v[:n] for k, v in per.items()})[0]

    prev = upto(_SAMPLE_STEPS[0])
    history[_SAMPLE_STEPS[0]] = prev
    for n in _SAMPLE_STEPS[1:]:
        cur = upto(n)
        history[n] = cur
        if all(
            abs(cur[k] - prev[k]) <= max(_CONVERGED * abs(cur[k]), 1e-3)
            for k in OBJECTIVES
            if math.isfinite(cur[k]) and math.isfinite(prev[k])
        ):
            return n // 2, history
        prev = cur
    return _SAMPLE_STEPS[-1], history


# -- the study --------------------------------------------------------------------------


def _evaluate_params(search: Search, params: dict, samples: int) -> dict:
    """One trial, on a worker: its figures, or why it is not a design."""
    try:
        d = candidate(search, params)
    except DesignError as err:
        return {"error": str(err)}
    t = time.perf_counter()
    obj = evaluate(d, samples=samples, seed=search.seed, coverage=bool(search.strips))
    return {"objectives": obj.to_dict(), "seconds": time.perf_counter() - t}


@dataclass
class Study:
    """What :func:`run_study` found: every trial, the front, the chosen design.

    Parameters
    ----------
    search : Search
    trials : list of dict
        Every trial: ``number``, ``params``, ``state``, ``values``, ``objectives``,
        ``error``.
    front : list of dict
        The non-dominated complete trials (by robust figures).
    chosen : dict or None
        The front's trial chosen.
    chosen_design : Design or None
    samples : int
        Monte Carlo draws per trial.
    convergence : dict
        The convergence test's figures at each draw count tried.
    verified : list of dict
        Analytic against CAD figures of the front members checked (:func:`verify`).
    fingers : dict of int to Finger
        Trial number -> its built finger, of those checked.
    note : str
        Why no design was chosen, or why the chosen one ghosts more than allowed.
    seconds : float, s

    Examples
    --------
    >>> import dataclasses, pathlib, tempfile, fingerdesign as fd
    >>> search = dataclasses.replace(fd.load_spec(fd.example("search_braille.toml")),
    ...                              trials=2, batch=2, verify=1)
    >>> study = fd.run_study(search, pathlib.Path(tempfile.mkdtemp()), workers=1)
    >>> len(study.trials), study.chosen_design is not None
    (2, True)
    """

    search: Search
    trials: list  #: dicts: number, params, state, values, objectives, error
    front: list  #: the non-dominated complete trials (by robust figures)
    chosen: dict | None
    chosen_design: Design | None
    samples: int
    convergence: dict
    verified: list = field(default_factory=list)  #: analytic vs CAD figures
    fingers: dict = field(default_factory=dict, repr=False)  #: trial -> the built Finger
    note: str = ""
    seconds: float = 0.0


def _sampler(search: Search, number: int):
    import optuna

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.samplers.TPESampler(
            seed=(search.seed * 1_000_003 + number) % 2**32,
            multivariate=True,
            group=True,
            n_startup_trials=min(2 * search.batch, max(search.trials // 3, 1)),
        )


def _client(scheduler: str | None, workers: int):
    """A Dask client.

    ``scheduler``'s cluster, else a local one of ``workers`` processes; None for one worker
    (evaluated in this process).
    """
    if scheduler is None and workers <= 1:
        return None
    from strainmodel.parallel import client

    try:
        return client(scheduler, workers, timeout="10s")
    except sm.ParameterError as err:
        raise SearchError(
            f"--scheduler {scheduler!r}: no Dask scheduler answers there ({err.__cause__}); "
            "start one (dask scheduler) or leave --scheduler out for a local cluster"
        ) from err.__cause__


def _open_study(search: Search, out: Path, resume: bool):
    import optuna

    import rig

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    db = out / "study.db"
    if db.exists() and not resume:
        raise SearchError(
            f"{str(out)!r} already holds a study (study.db): --resume it or choose another --out"
        )
    if resume and not db.exists():
        raise SearchError(f"--resume: {str(out)!r} holds no study.db to resume")
    out.mkdir(parents=True, exist_ok=True)
    if db.exists():
        rig.check_input(db, "study", SearchError, limit=None)
    try:
        storage = optuna.storages.RDBStorage(f"sqlite:///{db}")
        study = optuna.create_study(
            study_name="search",
            storage=storage,
            directions=list(DIRECTIONS),
            load_if_exists=True,
        )
    except Exception as err:  # SQLAlchemy's and Optuna's errors of a damaged database
        raise SearchError(
            f"{str(db)!r} cannot be read as a study ({type(err).__name__}): it is damaged; "
            "start a new study with another --out"
        ) from err
    got = study.user_attrs.get("fingerprint")
    if got is None:
        study.set_user_attr("fingerprint", search.fingerprint)
    elif got != search.fingerprint:
        raise SearchError(
            f"--resume: the study in {str(out)!r} was started from another search file "
            "(its text changed): start a new study with another --out"
        )
    return study, storage


def run_study(
    search: Search,
    out,
    resume: bool = False,
    scheduler: str | None = None,
    workers: int = 2,
    progress=None,
    stop_after: int | None = None,
    locked: bool = False,
) -> Study:
    """Search ``search``'s design space; the study lives in ``out/study.db``.

    ``workers`` local Dask processes (1: in this process), or ``scheduler``: the
    address of a running Dask scheduler. ``progress(done, total)`` after each batch.
    ``stop_after``: end after that many trials are finished (a partial study, to be
    resumed). The same seed gives the same trials whatever the workers. One writer at a
    time: ``out`` is locked while the study runs (``locked``: the caller holds its lock),
    and a study killed at any moment resumes to the same trials.

    Parameters
    ----------
    search : Search
    out : path-like
        The study's directory.
    resume : bool
        Go on with the study in ``out`` (the same search file).
    scheduler : str, optional
        A Dask scheduler's address.
    workers : int
        Local Dask processes, 1 to 64.
    progress : callable, optional
        ``progress(done, total)``.
    stop_after : int, optional
        Trials finished.
    locked : bool
        The caller holds ``out``'s lock.

    Returns
    -------
    Study
        Its ``verified`` empty: :func:`verify` checks the front on CAD sections.

    Examples
    --------
    A two-trial search in this process (no Dask workers):

    >>> import dataclasses, pathlib, tempfile, fingerdesign as fd
    >>> search = dataclasses.replace(fd.load_spec(fd.example("search_braille.toml")),
    ...                              trials=2, batch=2, verify=1)
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> study = fd.run_study(search, out, workers=1)
    >>> sorted(p.name for p in out.iterdir()), len(study.front) >= 1
    (['study.db'], True)
    """
    t0 = time.perf_counter()
    out = Path(out)
    _check_workers(workers)
    client = _client(scheduler, workers)  # first: a scheduler not there leaves nothing behind
    try:
        lock = None if locked else study_lock(out)  # one writer of the study at a time
    except SearchError:
        _close_client(client)
        raise
    try:
        return _run(search, out, resume, client, progress, stop_after, t0)
    finally:
        _close_client(client)
        if lock is not None:
            lock.release()


def check_scheduler(scheduler: str) -> None:
    """Refuse (a SearchError) a Dask scheduler address where none answers."""
    _close_client(_client(scheduler, 1))


def study_lock(out):
    """The lock of the study in ``out``, held (a SearchError naming the holder if it is)."""
    import rig

    try:
        return rig.ScanLock(out, "study").acquire()
    except rig.RecordError as err:
        raise SearchError(str(err)) from err


def _check_workers(workers) -> None:
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= 64:
        raise SearchError(f"workers={workers!r} must be a whole number in 1..64")


def _close_client(client) -> None:
    if client is not None:
        cluster = client.cluster
        client.close()
        if cluster is not None:
            cluster.close()


def _run(search: Search, out: Path, resume: bool, client, progress, stop_after, t0) -> Study:
    """:func:`run_study`'s work, its client started and its directory locked."""
    study, storage = _open_study(search, out, resume)
    samples = study.user_attrs.get("samples")
    history = study.user_attrs.get("convergence", {})
    if samples is None:
        tol = search.base.tolerance
        if tol.samples is not None or not tol.any:
            samples = tol.samples if tol.any else 1
        else:  # the convergence test, on the family midpoints' first design
            probe = _probe(search)
            samples, history = choose_samples(probe, search.seed, bool(search.strips))
            history = {str(k): v for k, v in history.items()}
        study.set_user_attr("samples", samples)
        study.set_user_attr("convergence", history)
    _repair(study, storage, search)
    while True:
        trials = study.get_trials(deepcopy=False)
        finished = [t for t in trials if t.state.is_finished()]
        if progress is not None:
            progress(len(finished), search.trials)
        if len(finished) >= search.trials or (
            stop_after is not None and len(finished) >= stop_after
        ):
            break
        # a batch's trials are all asked before any is told, so each depends only
        # on the seed, its number and the batches before it (and a resume after a
        # kill re-evaluates the asked ones as they were)
        start = len(finished) // search.batch * search.batch
        end = min(start + search.batch, search.trials)
        pending = [(t.number, t.params) for t in trials if not t.state.is_finished()]
        while len(trials) < end:
            study.sampler = _sampler(search, len(trials))
            trial = study.ask()
            pending.append((trial.number, suggest(trial, search)))
            trials = study.get_trials(deepcopy=False)
        results = _map(client, search, [p for _, p in pending], samples)
        for (number, _), res in zip(pending, results, strict=True):
            _tell(study, storage, number, res)
    return _summarise(study, search, samples, history, time.perf_counter() - t0)


def _tell(study, storage, number: int, res: dict) -> None:
    """Store trial ``number``'s evaluation ``res`` (its figures, or its error) and tell it."""
    import optuna

    tid = storage.get_trial_id_from_study_id_trial_number(
        storage.get_study_id_from_name("search"), number
    )
    if "error" in res:
        storage.set_trial_user_attr(tid, "error", res["error"])
        study.tell(number, state=optuna.trial.TrialState.FAIL)
        return
    obj = res["objectives"]
    storage.set_trial_user_attr(tid, "objectives", obj)
    storage.set_trial_user_attr(tid, "seconds", res["seconds"])
    study.tell(number, [obj["robust"][k] for k in OBJECTIVES])


def _repair(study, storage, search: Search) -> None:
    """Give a trial left half-asked by a kill the parameters it would have had.

    A batch's trials are asked one after the other (each a row, then one row per
    parameter): a kill between leaves a running trial with some of its parameters or
    none. Its parameters are what the same sampler (seeded by the trial's number) draws
    with the same history, so they are drawn again in a copy of the study in memory (the
    finished trials, and the running ones before it), and the missing ones written into
    the stored trial: the resumed study goes on with the same trials as one never killed.
    """
    trials = study.get_trials(deepcopy=False)
    for t in trials:
        if t.state.is_finished():
            continue
        want, dists = _asked(search, trials, t.number, study.directions)
        missing = [k for k in dists if k not in t.params]  # (fixed ones: none)
        if not missing:
            continue
        sid = storage.get_study_id_from_name("search")
        tid = storage.get_trial_id_from_study_id_trial_number(sid, t.number)
        for name in missing:
            dist = dists[name]
            storage.set_trial_param(tid, name, dist.to_internal_repr(want[name]), dist)
        trials = study.get_trials(deepcopy=False)


def _asked(search: Search, trials: list, number: int, directions) -> tuple[dict, dict]:
    """Trial ``number``'s parameters, given the trials before it, and their distributions."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    copy = optuna.create_study(directions=directions, sampler=_sampler(search, number))
    for t in trials:
        if t.number >= number:
            break
        if t.state.is_finished():
            copy.add_trial(t)
        else:  # a running one (asked, its evaluation lost): there as it was
            copy.add_trial(
                optuna.trial.create_trial(
                    params=t.params, distributions=t.distributions, values=None,
                    state=optuna.trial.TrialState.RUNNING,
                )
            )  # fmt: skip
    trial = copy.ask()
    return suggest(trial, search), dict(trial.distributions)


def _map(client, search: Search, params: list, samples: int) -> list:
    """Evaluate the batch: on the Dask cluster, else here (the same function)."""
    if client is None:
        return [_evaluate_params(search, p, samples) for p in params]
    futures = client.map(
        _evaluate_params, [search] * len(params), params, [samples] * len(params), pure=False
    )
    return client.gather(futures)


def _probe(search: Search) -> Design:
    """A representative design for the convergence test: the first family's middle."""
    fam = search.families[0]
    params = {"family": fam.name}
    for key, rng in fam.params:
        params[f"{fam.name}.{key}"] = rng[0] if key == "shape" else (rng[0] + rng[1]) / 2
    try:
        return candidate(search, params)
    except DesignError:
        return (
            search.base
            if search.base.groove or search.base.bumps
            else replace(search.base, groove=Groove("rect", 1.6, 2.0))
        )


def _dominates(a, b) -> bool:
    sa = [v if d == "maximize" else -v for v, d in zip(a, DIRECTIONS, strict=True)]
    sb = [v if d == "maximize" else -v for v, d in zip(b, DIRECTIONS, strict=True)]
    return all(x >= y for x, y in zip(sa, sb, strict=True)) and sa != sb


def _summarise(study, search: Search, samples: int, history: dict, seconds: float) -> Study:
    rows = []
    for t in sorted(study.get_trials(deepcopy=False), key=lambda t: t.number):
        rows.append(
            {
                "number": t.number,
                "params": dict(t.params),
                "state": t.state.name,
                "values": list(t.values) if t.values is not None else None,
                "objectives": t.user_attrs.get("objectives"),
                "error": t.user_attrs.get("error"),
            }
        )
    done = [r for r in rows if r["values"] is not None]
    front = [r for r in done if not any(_dominates(o["values"], r["values"]) for o in done)]
    # one of each set of equal points (a design found twice)
    seen, unique = set(), []
    for r in front:
        key = tuple(round(v, 9) for v in r["values"])
        if key not in seen:
            seen.add(key)
            unique.append(r)
    st = Study(search, rows, unique, None, None, samples, history, seconds=seconds)
    _choose(st)
    return st


def _rank(rows: list, max_ghost: float) -> list:
    """Front members best first.

    Within the ghost limit by selectivity then sensitivity, the rest after them by ghost
    ratio.
    """
    ok = [r for r in rows if r["values"][1] <= max_ghost]
    rest = [r for r in rows if r["values"][1] > max_ghost]
    ok.sort(key=lambda r: (-r["values"][0], -r["values"][2]))
    rest.sort(key=lambda r: (r["values"][1], -r["values"][0]))
    return ok + rest


def _choose(st: Study) -> None:
    s = st.search
    ranked = _rank(st.front, s.max_ghost)
    if not ranked:
        st.note = "no trial produced a design: see the trials' errors"
        return
    if max(r["values"][2] for r in ranked) <= 0:
        st.note = "no design in the search space sees the target (its strain is 0 at every depth)"
        return
    st.chosen = ranked[0]
    st.chosen_design = candidate(s, st.chosen["params"])
    if st.chosen["values"][1] > s.max_ghost:
        st.note = (
            f"no design on the front keeps the robust ghost ratio <= {s.max_ghost:g}; "
            "chosen: the least ghosting"
        )


def verify(st: Study) -> list:
    """Check the best front members on real build123d sections.

    Their nominal figures on the CAD section against the analytic one, within
    ``search.agree``; a disagreement is a SearchError, not a silent pick.
    """
    s = st.search
    out = []
    for r in _rank(st.front, s.max_ghost)[: s.verify]:
        d = candidate(s, r["params"])
        target = d.target.feature()
        dis = [x.feature() for x in d.distractors]
        cov = bool(s.strips)
        analytic = figures(d, target, dis, coverage=cov)
        finger = st.fingers[r["number"]] = build(d)
        cad = figures(d, target, dis, section(finger, 0.0, tolerance=1e-4), coverage=cov)
        rec = {"number": r["number"], "analytic": analytic, "cad": cad}
        for k in OBJECTIVES:
            a, c = analytic[k], cad[k]
            if abs(a - c) > s.agree * max(abs(a), abs(c), 1.0 if k == "ghost_ratio" else 1e-3):
                raise SearchError(
                    f"trial {r['number']} ({_describe(r['params'])}): {k} is {a:.4g} on the "
                    f"analytic section but {c:.4g} on the CAD section (search.agree={s.agree:g})"
                )
        out.append(rec)
    st.verified = out
    return out


def _describe(params: dict) -> str:
    fam = params["family"]
    bits = [
        f"{k.split('.', 1)[1]}={v:.3g}" if isinstance(v, float) else f"{k.split('.', 1)[1]}={v}"
        for k, v in sorted(params.items())
        if k.startswith(fam + ".")
    ]
    strips = [
        f"strip {k.split('.', 1)[1]}={v:.3g}"
        for k, v in sorted(params.items())
        if k.startswith("strips.")
    ]
    return f"{fam} " + ", ".join(bits + strips)


def front_table(st: Study) -> list[dict]:
    """The front as plain rows (front.json)."""
    ranked = _rank(st.front, st.search.max_ghost)
    return [
        {
            "rank": k + 1,
            "trial": r["number"],
            "design": _describe(r["params"]),
            "params": r["params"],
            **{name: r["objectives"]["robust"][name] for name in PERCENTILE},
            "bounds": r["objectives"]["bounds"],
            "nominal": r["objectives"]["nominal"],
        }
        for k, r in enumerate(ranked)
    ]


def optimize(
    search: Search,
    out,
    spec=None,
    resume: bool = False,
    scheduler: str | None = None,
    workers: int = 2,
    progress=None,
) -> dict:
    """The design search end to end, as ``fingerdesign optimize`` runs it.

    A scheduler that does not answer is refused before ``out`` is made; the study in
    ``out`` is locked from before it runs until its results are written
    (:func:`run_study`, then :func:`write_results`).

    Parameters
    ----------
    search : Search
        The search (:func:`load_spec`).
    out : path-like
        The study's directory (``study.db``) and its results'.
    spec : path-like, optional
        The search file it was read from: no result is written over it.
    resume : bool
        Go on with the study in ``out``.
    scheduler : str, optional
        A running Dask scheduler's address, instead of local workers.
    workers : int
        Local Dask processes, 1 to 64 (1: this process).
    progress : callable, optional
        ``progress(done, total)`` after each batch of trials.

    Returns
    -------
    dict
        The results' summary (:func:`write_results`).

    Examples
    --------
    >>> import pathlib, tempfile, fingerdesign as fd
    >>> search = fd.load_spec(fd.example("search_braille.toml"))
    >>> fd.optimize(search, pathlib.Path(tempfile.mkdtemp()), workers=0)
    Traceback (most recent call last):
    ...
    fingerdesign._search.SearchError: workers=0 must be a whole number in 1..64
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SearchError(f"out={str(out)!r} is a file; give a directory")
    _check_workers(workers)
    if scheduler is not None:  # one that does not answer: refused before out is made
        check_scheduler(scheduler)
    lock = study_lock(out)  # the study and its results: one writer, until the end
    try:
        st = run_study(
            search,
            out,
            resume=resume,
            scheduler=scheduler,
            locked=True,
            workers=workers,
            progress=progress,
        )
        return write_results(st, out, protect={spec: "the search file"} if spec else ())
    finally:
        lock.release()


def write_results(st: Study, out, protect=()) -> dict:
    """Verify the chosen design on build123d sections.

    Then write, in ``out``: the chosen design (``chosen.toml``), the front (``front.json``,
    ``front.png``), the chosen design's report (``report.html``, with the tolerance bands)
    and its parts (``parts/``: STL, 3MF). Returns a summary.
    """
    import export

    out = Path(out)
    if st.chosen_design is None:
        raise SearchError(f"the study in {str(out)!r} found no design: {st.note}")
    verified = verify(st)
    chosen = st.chosen_design
    text = design_to_toml(chosen)
    export.atomic_write(out / "chosen.toml", text.encode("utf-8"), protect=protect)
    again = load_design(out / "chosen.toml")  # the file must say what was chosen
    if again != chosen:  # pragma: no cover - a writer bug
        raise SearchError("chosen.toml does not read back as the chosen design")
    failed = [r for r in st.trials if r["state"] == "FAIL"]
    summary = {
        "trials": len(st.trials),
        "complete": sum(r["state"] == "COMPLETE" for r in st.trials),
        "not_designs": len(failed),
        "samples": st.samples,
        "convergence": st.convergence,
        "objectives": {k: {"percentile": PERCENTILE[k]} for k in PERCENTILE},
        "front": front_table(st),
        "chosen": {
            "trial": st.chosen["number"],
            "design": _describe(st.chosen["params"]),
            "file": "chosen.toml",
            **st.chosen["objectives"],
        },
        "verified": verified,
        "note": st.note,
        "seconds": st.seconds,
    }
    export.atomic_write(
        out / "front.json", (json.dumps(summary, indent=2) + "\n").encode(), protect=protect
    )
    export.atomic_write(out / "front.png", _front_chart(st), protect=protect)
    finger = st.fingers.get(st.chosen["number"]) or build(chosen)  # verified: built
    pred = predict(chosen, finger=finger)
    page = render_report(pred)
    export.atomic_write(out / "report.html", page.encode("utf-8"), protect=protect)
    manifest = export.export_parts(
        finger.solids,
        out / "parts",
        formats=("stl", "3mf"),
        name=chosen.name,
        design=design_table(chosen),
        protect=protect,
        turns=finger.print_turns,
    )
    summary["parts"] = sorted(e["file"] for e in manifest["files"].values())
    return summary


def _front_chart(st: Study) -> bytes:
    """Selectivity against ghost ratio, coloured by sensitivity; the chosen ringed."""
    import io

    from matplotlib.figure import Figure  # no pyplot: the session's backend is left alone

    done = [r for r in st.trials if r["values"] is not None]
    fig = Figure(figsize=(6.4, 4.2), dpi=200, layout="constrained")
    ax = fig.subplots()
    if done:
        v = np.array([r["values"] for r in done])
        ax.scatter(v[:, 1], v[:, 0], s=10, c="0.75", label="trials")
        f = np.array([r["values"] for r in st.front])
        sc = ax.scatter(f[:, 1], f[:, 0], s=28, c=f[:, 2], cmap="viridis", label="front")
        fig.colorbar(
            sc, ax=ax, label=f"sensitivity: strain at {st.search.base.target.depths[0]:g} mm (p5)"
        )
        if st.chosen is not None:
            c = st.chosen["values"]
            ax.scatter(
                [c[1]], [c[0]], s=140, facecolors="none", edgecolors="tab:red", label="chosen"
            )
        ax.set_yscale("log")
        ax.legend(fontsize=8)
    ax.set_xlabel("ghost ratio (strongest ghost / main peak, p95)")
    ax.set_ylabel("selectivity (target / strongest distractor, p5)")
    ax.set_title(
        f"{len(done)} designs, robust over {st.samples} draws of the tolerances", fontsize=9
    )
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()
