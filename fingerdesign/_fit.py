"""What a scan says about the world the prediction assumed.

The parameters a scan can recover, with their uncertainties.

A measured dR/R image differs from the predicted strain image by what the prediction
cannot know: where the plate really lies (an offset and a small rotation), how deep
the touches really were (the contact zero: the rig's z of first contact is set by
hand), how much the rig gives (the compliance phi of a fixed height), and each
strip's gauge factor and offset. :func:`fit_scan` finds them by least squares
(``scipy.optimize.least_squares``): the nonlinear ones (offset, rotation, contact
zero, phi) by predicting the image again for each trial (the plate moved exactly, not
the image shifted), the per-strip gauge factor and offset in closed form for each
trial (variable projection). Each scanned dot's height is fitted too: dots differ by
tens of micrometres (the SI's own), and strain grows steeply with how far a dot
reaches into the groove, so a dot a little taller would otherwise pass for a strip
of a higher gauge factor. A dot's height and the contact zero act alike (only how far
the dot reaches past the finger matters), so each dot's height is known before the
scan to :data:`DOT_PRIOR` (a prior), which separates them as far as the scan allows.
Each strip's gain may fall over the scan with the membrane's conditioning (its
exposure so far, :data:`CONDITIONING_TOUCHES`): a linear term too, kept where an F test
at the optimum finds it (:func:`_conditioned`).

The optimiser's Jacobian is by forward differences (a step of a thousandth, a hundredth
for the contact zero, phi and the dots' heights, of the parameter or of 1, whichever is
larger); with ``workers`` > 1 its columns (one image prediction each, the fit's main
cost) are predicted in that many spawned processes at once, to the same numbers, and in
this process too: it takes the columns no worker has begun (so a pool of one process
already warm, as the demo's helper, halves the time on two cores).

Uncertainties (one standard deviation) come from central differences at the optimum,
the residuals' scatter with their correlation between neighbouring pixels counted, and
the dots' prior (:func:`_uncertainty`). Directions of the parameters the scan cannot
see are found from the Fisher information's eigenvectors: their parameters are reported
as not constrained, and groups of parameters the scan cannot tell apart as
:attr:`Fit.entangled` (e.g. the contact zero and the heights of dots a scan reaches
only at its edges). A parameter whose uncertainty is a quarter of
its range or more is not constrained either. :func:`fit_coverage` checks the error bars
on twins drawn at random. What is left, the residual map, is what the model leaves out.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import time
from concurrent.futures import Executor
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np

from ._design import Design
from ._errors import DesignError
from ._predict import scan_image
from ._records import plate_of
from ._section import footprint, section, sections, solver_kwargs

__all__ = ["Fit", "Fitted", "fit_scan", "fit_workers"]


@dataclass(frozen=True)
class Fitted:
    """A recovered value with its one-sigma uncertainty (NaN: not constrained).

    Parameters
    ----------
    value : float
    sigma : float
        One standard deviation, in ``unit``; NaN: not constrained.
    unit : str
    constrained : bool
        Whether the scan pins it down.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> fd.Fitted(0.31, 0.02, "mm")
    Fitted(value=0.31, sigma=0.02, unit='mm', constrained=True)
    """

    value: float
    sigma: float
    unit: str
    constrained: bool = True

    def as_dict(self) -> dict:
        """The value as a dict for a report, to 6 decimals.

        Returns
        -------
        dict
            ``value``, ``sigma`` (None where it is not finite), ``unit``, ``constrained``.
        """
        return {
            "value": round(float(self.value), 6),
            "sigma": None if not np.isfinite(self.sigma) else round(float(self.sigma), 6),
            "unit": self.unit,
            "constrained": self.constrained,
        }


@dataclass
class Fit:
    """The parameters a scan recovered (see the module's docstring).

    Parameters
    ----------
    plate_offset : (Fitted, Fitted), mm
        (x, y): where the plate really lies.
    plate_rotation : Fitted, deg
    contact_zero : Fitted, mm
        How much deeper than commanded every touch was.
    compliance : Fitted
        Phi.
    gauge_factor : list of Fitted, dR/R per strain
        Per strip, at the scan's start.
    offset : list of Fitted, dR/R
        Per strip.
    correlation : float
        Measured against the fitted prediction, all strips.
    residual : ndarray of shape (strips, ny, nx), dR/R
        Measured - fitted.
    fitted : ndarray of shape (strips, ny, nx), dR/R
        The fitted prediction.
    dot_heights : list of Fitted, mm
        Per scanned dot.
    dots : ndarray of shape (n, 2), mm
        The scanned dots' (x, y), as the plate record has them.
    fitted_dots : ndarray of shape (n, 2), mm
        The same dots where the fit puts them.
    strip_offsets : tuple of float, mm
        Each strip's y relative to the finger's centre.
    entangled : list
        Groups of parameters (by name) the scan cannot tell apart.
    conditioning : list of Fitted
        Per strip, the share of its start's gain lost by the scan's end.
    evaluations : int
        Image predictions made.
    seconds : float, s
        The fit's.

    Examples
    --------
    >>> import pathlib, tempfile, fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 4, "ny": 2})
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "scan"
    >>> _ = fd.scan_design(d, out)
    >>> fit = fd.compare_scan(out, d)[1].fit
    >>> fit.plate_offset[0].unit, len(fit.gauge_factor), fit.correlation > 0.9
    ('mm', 3, True)
    """

    plate_offset: tuple[Fitted, Fitted]  #: (x, y), mm, where the plate really lies
    plate_rotation: Fitted  #: deg
    contact_zero: Fitted  #: mm deeper than commanded
    compliance: Fitted  #: phi
    gauge_factor: list[Fitted]  #: per strip, dR/R per strain, at the scan's start
    offset: list[Fitted]  #: per strip, dR/R
    correlation: float  #: measured against the fitted prediction, all strips
    residual: np.ndarray = field(repr=False)  #: measured - fitted, dR/R (strips, ny, nx)
    fitted: np.ndarray = field(repr=False)  #: the fitted prediction, dR/R
    dot_heights: list[Fitted] = field(default_factory=list)  #: per scanned dot, mm
    dots: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  #: their (x, y), mm
    #: the same dots where the fit puts them (the plate moved and turned), mm
    fitted_dots: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    #: each strip's y relative to the finger's centre, mm (where a strip sees a dot)
    strip_offsets: tuple = ()
    #: groups of parameters (by name) this scan cannot tell apart: a combination of them
    #: known to no better than a unit of their scale (their sigmas include that trade)
    entangled: list = field(default_factory=list)
    #: per strip, the share of its start's gain lost by the scan's end (the membrane's
    #: conditioning: :data:`CONDITIONING_TOUCHES`)
    conditioning: list = field(default_factory=list)
    evaluations: int = 0
    seconds: float = 0.0

    def summary(self) -> dict:
        """What the scan recovered, as a dict for a report (each value as :meth:`Fitted.as_dict`).

        Returns
        -------
        dict
            Each parameter by its name and unit (``plate_offset_mm``, ``gauge_factor``, ...),
            the entangled groups, the correlation, the residual's RMS (dR/R), the
            evaluations and the seconds.
        """
        return {
            "plate_offset_mm": [v.as_dict() for v in self.plate_offset],
            "plate_rotation_deg": self.plate_rotation.as_dict(),
            "contact_zero_mm": self.contact_zero.as_dict(),
            "compliance": self.compliance.as_dict(),
            "gauge_factor": [g.as_dict() for g in self.gauge_factor],
            "conditioning": [v.as_dict() for v in self.conditioning],
            "offset": [o.as_dict() for o in self.offset],
            "dot_heights_mm": [h.as_dict() for h in self.dot_heights],
            "entangled": [list(g) for g in self.entangled],
            "correlation": round(float(self.correlation), 4),
            "residual_rms": float(np.sqrt(np.nanmean(self.residual**2))),
            "evaluations": self.evaluations,
            "seconds": round(self.seconds, 2),
        }


class _Model:
    """The predicted image for trial parameters.

    With everything that does not depend on them computed once.
    """

    def __init__(self, design: Design, finger, plate: dict) -> None:
        self.design = design  # (not the finger: the model is pickled to the workers)
        m = design.membrane
        prof = section(finger, 0.0, tolerance=1e-4)
        self.kw = solver_kwargs(finger, prof)
        self.profs = sections(finger, m.strip_offsets, tolerance=1e-4)
        self.foot = footprint(finger)
        self.plate = plate_of(design, plate)
        self.nominal = np.array([c.height for c in self.plate.caps])  #: each dot's own
        self.calls = 0
        #: the strips' gains fall with the membrane's conditioning (:func:`_conditioned`)
        self.conditioned = False

        scan = design.scan
        x0, y0 = scan.origin
        x1, y1 = x0 + (scan.nx - 1) * scan.pitch, y0 + (scan.ny - 1) * scan.pitch
        reach = design.finger.width / 2 + 1.0
        span = max(abs(o) for o in m.strip_offsets) + m.strip_width + 1.0
        dots = self.plate.dots
        self.seen = np.flatnonzero(
            (dots[:, 0] > x0 - reach)
            & (dots[:, 0] < x1 + reach)
            & (dots[:, 1] > y0 - span)
            & (dots[:, 1] < y1 + span)
        )

    def image(self, dx, dy, rot, zero, phi, dh=None) -> np.ndarray:
        self.calls += 1
        d, scan, m = self.design, self.design.scan, self.design.membrane
        heights = self.nominal.copy()
        if dh is not None and self.seen.size:
            heights[self.seen] += dh
        world = replace(d, scan=replace(scan, compliance=float(np.clip(phi, 0.0, 1.0))))
        depth = scan.touch_depth + zero
        if depth <= 0:
            return np.zeros((m.strips, scan.ny, scan.nx))
        plate = self.plate.varied((dx, dy), rot, heights)
        return scan_image(
            world, None, plate, self.kw, foot=self.foot, depth=depth, profs=self.profs
        )


#: the membrane's conditioning as the fit models it: its gain falls over the scan by a
#: share that grows as 1 - exp(-X / X0), X the strip's exposure so far in full touches
#: (its predicted strain summed over the touches before, in scan order, over its
#: largest), for each X0 here: one, a drop over the first few touches (the SI's S17: a
#: large drop after the first set; two, 1 and 4 touches, traded with the plate's turn)
CONDITIONING_TOUCHES = (2.0,)


@dataclass(frozen=True)
class _Linear:
    """Per strip: measured = g * p * (1 - conditioning so far) + c, by least squares."""

    g: np.ndarray  #: the gain at the scan's start (a fresh membrane)
    c: np.ndarray  #: the offset
    sg: np.ndarray  #: their sigmas (the residuals' scatter, as if white)
    sc: np.ndarray
    loss: np.ndarray  #: the share of the start's gain lost by the scan's end
    sloss: np.ndarray  #: its sigma
    res: np.ndarray  #: measured - fitted
    fitted: np.ndarray  #: the fitted image


def _worked(p: np.ndarray) -> np.ndarray:
    """1 - exp(-X / X0) per pixel and per X0 of :data:`CONDITIONING_TOUCHES`: (n, k)."""
    flat = np.maximum(np.nan_to_num(p.ravel()), 0.0)  # in scan order: rows of x, y up
    top = float(flat.max(initial=0.0))
    x = (np.cumsum(flat) - flat) / (top if top > 0 else 1.0)
    return 1.0 - np.exp(-x[:, None] / np.asarray(CONDITIONING_TOUCHES)[None, :])


def _linear(measured: np.ndarray, predicted: np.ndarray, conditioned: bool = False) -> _Linear:
    """Per strip, measured = g * predicted (* (1 - its conditioning so far)) + c.

    With ``conditioned``, the conditioning as :data:`CONDITIONING_TOUCHES` (a linear term
    each, so all is linear least squares over the touched pixels).
    """
    k = measured.shape[0]
    g, c, loss = np.zeros(k), np.zeros(k), np.zeros(k)
    sg, sc, sloss = np.full(k, np.nan), np.full(k, np.nan), np.full(k, np.nan)
    res = np.full(measured.shape, np.nan)
    fitted = np.zeros(measured.shape)
    nb = len(CONDITIONING_TOUCHES) if conditioned else 0
    for i in range(k):
        ok = np.isfinite(measured[i])
        p_all = predicted[i].ravel()
        q_all = _worked(predicted[i]) if nb else np.zeros((p_all.size, 0))
        p, y, q = p_all[ok.ravel()], measured[i][ok], q_all[ok.ravel()]
        lit = p > 0.1 * max(float(np.abs(p).max(initial=0.0)), 1e-300)
        if nb and (lit.sum() < 3 or float(np.ptp(q[lit], axis=0).min()) < 0.1):
            # the touches that see something all about as worked (the first ones not
            # measured): the term would be the gain itself
            q_all, q = q_all[:, :0], q[:, :0]
        if p.size < 3 + q.shape[1]:  # too few pixels for the conditioning's terms too
            q_all, q = q_all[:, :0], q[:, :0]
        if p.size < 3:
            continue
        A = np.c_[p, np.ones(p.size), p[:, None] * q]
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        g[i], c[i] = coef[:2]
        h = coef[2:]
        fitted[i] = (np.c_[p_all, np.ones(p_all.size), p_all[:, None] * q_all] @ coef).reshape(
            measured[i].shape
        )
        r = y - A @ coef
        res[i][ok] = r
        end = q_all[-1]
        loss[i] = -float(h @ end) / g[i] if g[i] != 0 and h.size else 0.0
        dof = max(p.size - A.shape[1], 1)
        s2 = float(r @ r) / dof
        try:
            cov = s2 * np.linalg.inv(A.T @ A)
        except np.linalg.LinAlgError:
            continue
        if not np.all(np.isfinite(cov)):
            continue
        sg[i], sc[i] = np.sqrt(np.diag(cov))[:2]
        if g[i] != 0 and h.size:  # the delta method: d loss / d (g, c, h)
            a = np.r_[float(h @ end) / g[i] ** 2, 0.0, -end / g[i]]
            sloss[i] = float(np.sqrt(max(a @ cov @ a, 0.0)))
    return _Linear(g, c, sg, sc, loss, sloss, res, fitted)


#: mm, one sigma: a dot's height before the scan says more (the SI's dots differ by
#: tens of micrometres). Without it, a dot's height and the contact zero would trade
#: against each other freely (only how far a dot reaches past the finger matters).
DOT_PRIOR = 0.03
#: a prior's row in the optimiser weighs like a residual of this share of the image's
#: scatter (the residuals' scale is the image's; their noise is known only at the end)
PRIOR_WEIGHT = 0.01


@dataclass(frozen=True)
class _Uncertainty:
    """What the scan says about the nonlinear parameters (see :func:`_uncertainty`)."""

    sigma: np.ndarray  #: one sigma per parameter, inf where the scan leaves it free
    inflation: float  #: the residuals' variance per independent one (their correlation)
    noise: float  #: a residual's variance, times the inflation, (dR/R)^2
    entangled: list  #: groups of parameter names the scan cannot tell apart
    scale: np.ndarray = field(repr=False)
    vectors: np.ndarray = field(repr=False)  #: the Fisher information's, scaled
    values: np.ndarray = field(repr=False)  #: its eigenvalues (0 where free)

    def spread(self, jg: np.ndarray, g: np.ndarray) -> np.ndarray:
        """The variance that the parameters' uncertainty gives ``g`` (``jg``: dg/dtheta).

        Infinite where a direction the scan leaves free changes ``g`` by more than a
        thousandth of it per unit of the parameters' scale.
        """
        proj = jg @ (self.scale[:, None] * self.vectors)
        free = self.values == 0
        var = (proj[:, ~free] ** 2 / self.values[~free]).sum(axis=1)
        moved = (np.abs(proj[:, free]) > 1e-3 * np.abs(g)[:, None]).any(axis=1)
        return np.where(moved, np.inf, var)


def _inflation(res: np.ndarray) -> float:
    """The residuals' variance per independent one: (1 + r) / (1 - r) along x and along y.

    r the correlation between neighbouring pixels (an AR(1) model), clipped to 0..0.9.
    """

    def rho(a, b) -> float:
        both = np.isfinite(a) & np.isfinite(b)
        den = np.sqrt((a[both] ** 2).sum() * (b[both] ** 2).sum())
        return float(np.clip((a[both] * b[both]).sum() / den, 0.0, 0.9)) if den > 0 else 0.0

    rx, ry = rho(res[..., :-1], res[..., 1:]), rho(res[:, :-1, :], res[:, 1:, :])
    return (1 + rx) / (1 - rx) * (1 + ry) / (1 - ry)


#: the F test's level for the conditioning term (:func:`_conditioned`)
CONDITIONING_P = 1e-3


def _conditioned(y: np.ndarray, pred: np.ndarray) -> bool:
    """Whether the scan shows the membrane's conditioning (:data:`CONDITIONING_TOUCHES`).

    Its term, added to the gain and offset, explains a strip's residuals better by an F
    test at :data:`CONDITIONING_P`, the residuals' correlation counted (their sums over
    :func:`_inflation` values each).
    """
    from scipy.stats import f as f_dist

    plain, more = _linear(y, pred, False), _linear(y, pred, True)
    nb = len(CONDITIONING_TOUCHES)
    level = CONDITIONING_P / y.shape[0]  # (any of the strips: Bonferroni)
    for k in range(y.shape[0]):
        infl = _inflation(more.res[k : k + 1])  # (the larger model's: what it leaves)
        r0, r1 = plain.res[k], more.res[k]
        ok = np.isfinite(r0) & np.isfinite(r1)
        dof = ok.sum() / infl - 2 - nb
        sse0, sse1 = float((r0[ok] ** 2).sum()), float((r1[ok] ** 2).sum())
        if dof < 3 or sse1 <= 0 or not np.isfinite(sse0):
            continue
        stat = (sse0 - sse1) / nb / (sse1 / dof)
        if stat > f_dist.isf(level, nb, dof):
            return True
    return False


def _uncertainty(
    J: np.ndarray, res: np.ndarray, scale, labels, nd: int, per_strip: int = 2
) -> _Uncertainty:
    """The parameters' uncertainties from the Jacobian ``J`` of the residuals (dR/R).

    The residuals' scatter ``res`` (strips, ny, nx) with their correlation between
    neighbouring pixels counted (what the model leaves out, e.g. the sensor's residue of
    the touch before, is not white noise: an AR(1) variance inflation along x and y);
    each dot's height known to :data:`DOT_PRIOR` before the scan; ``per_strip`` linear
    parameters fitted per strip (gain and offset, and the conditioning's). The Fisher
    information is taken apart into its eigenvectors (scaled by ``scale``): a direction
    with no information (below 1e-9 of the largest) leaves every parameter in it free
    (sigma inf); a direction known to no better than one unit of the scale names its
    parameters (loadings of 0.3 or more, two or more of them) as entangled.
    """
    n = J.shape[1]
    ok = np.isfinite(res)
    live = int(sum(ok[k].sum() >= 3 for k in range(res.shape[0])))
    dof = max(int(ok.sum()) - n - per_strip * live, 1)
    s2 = float(np.nansum(res**2)) / dof
    inflation = _inflation(res)
    F = J.T @ J / max(s2 * inflation, 1e-300)
    scale = np.asarray(scale, dtype=float)
    # a parameter the scan does not see at all (a dot no touch reaches): what was known
    unseen = np.diag(F) * scale**2 <= 1e-12 * max(float((np.diag(F) * scale**2).max()), 1e-300)
    F[unseen, :] = F[:, unseen] = 0.0
    F[n - nd :, n - nd :] += np.eye(nd) / DOT_PRIOR**2
    Fs = F * np.outer(scale, scale)
    lam, V = np.linalg.eigh(Fs)
    free = lam <= 1e-9 * max(float(lam.max()), 1e-300)
    lam = np.where(free, 0.0, lam)
    var = (V[:, ~free] ** 2 / lam[~free]).sum(axis=1) * scale**2
    sigma = np.where((V[:, free] ** 2).sum(axis=1) > 1e-6, np.inf, np.sqrt(var))
    groups: list[set] = []  # parameters in one such direction, directions sharing one merged
    for k in np.flatnonzero(free | (lam < 1.0)):  # (lam < 1: sigma over a unit of scale)
        members = set(np.flatnonzero((np.abs(V[:, k]) >= 0.3) & ~unseen).tolist())
        if len(members) < 2:
            continue
        for g in [g for g in groups if g & members]:
            groups.remove(g)
            members |= g
        groups.append(members)
    groups = sorted(tuple(labels[i] for i in sorted(g)) for g in groups)
    return _Uncertainty(sigma, inflation, s2 * inflation, groups, scale, V, lam)


def _residuals(model: _Model, y: np.ndarray, weight: float, theta: np.ndarray, gains: bool = False):
    """The fit's weighted residuals at ``theta``, the per-strip gain and offset out.

    ``theta``: dx, dy, rot, zero, phi; then each seen dot's height change. With ``gains``
    also the per-strip gain and offset found there: (residuals, gains, offsets).
    """
    head, dh = theta[:5], theta[5:]
    lin = _linear(y, model.image(*head, dh), model.conditioned)
    # one residual per measured pixel, whatever theta (the optimiser's Jacobian keeps its
    # rows): a strip too small to fit (its residuals NaN) counts as none
    r = np.nan_to_num(lin.res[np.isfinite(y)], nan=0.0) * weight
    # each dot's height within DOT_PRIOR of its nominal one (see the module's docstring)
    r = np.concatenate([r, PRIOR_WEIGHT * dh / DOT_PRIOR])
    return (r, lin.g, lin.c) if gains else r


_WORKER: tuple | None = None  #: (key, (model, y, weight)) in a spawned worker: the last fit's


def _warm() -> None:
    """A worker's start: what a fit's residuals need, imported before the first is asked."""
    import scipy.optimize  # noqa: F401

    import strainmodel  # noqa: F401


def _worker_residuals(task: tuple) -> np.ndarray:
    """The residuals at ``theta`` of the fit ``state`` (pickled; unpickled once per fit).

    With ``gains``, and the gains and offsets there (:func:`_residuals`).
    """
    global _WORKER
    key, state, theta, gains = task
    if _WORKER is None or _WORKER[0] != key:
        _WORKER = (key, pickle.loads(state))
    return _residuals(*_WORKER[1], theta, gains)


class _Shared:
    """The residuals at a list of points: by a pool's workers, and here meanwhile.

    Every point is submitted; this process then takes, from the last, each one that no
    worker has begun (its future still cancellable), so that neither side waits while
    the other has work left. ``local(q, gains)`` computes one here, to the same numbers.
    """

    def __init__(self, pool: Executor, key: bytes, state: bytes, local) -> None:
        self.pool, self.key, self.state, self.local = pool, key, state, local
        self.remote = 0  #: image predictions the workers made

    def __call__(self, points: list, gains: bool = False) -> list:
        futures = [
            self.pool.submit(_worker_residuals, (self.key, self.state, q, gains)) for q in points
        ]
        out = [None] * len(points)
        for i in reversed(range(len(points))):
            if futures[i].cancel():
                out[i] = self.local(points[i], gains)
        self.remote += sum(r is None for r in out)
        return [r if r is not None else f.result() for r, f in zip(out, futures, strict=True)]


def fit_workers(workers: int):
    """``workers`` spawned processes for :func:`fit_scan`'s Jacobian, started now.

    A ``concurrent.futures`` executor (close it with ``shutdown()`` or ``with``): made
    ahead, its processes start while other work goes on, and several fits share them.
    Spawned, never forked: OCCT may be loaded here.

    Parameters
    ----------
    workers : int
        Processes, 1 to 64.

    Returns
    -------
    concurrent.futures.ProcessPoolExecutor

    Examples
    --------
    >>> import concurrent.futures, fingerdesign as fd
    >>> with fd.fit_workers(2) as pool:  # then fit_scan(..., workers=pool)
    ...     isinstance(pool, concurrent.futures.Executor)
    True
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    _check_workers(workers, pools=False)
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=multiprocessing.get_context("spawn"), initializer=_warm
    )
    for _ in range(workers):  # each submission starts a process, up to the pool's size
        pool.submit(int)
    return pool


def _check_workers(workers, pools: bool = True) -> None:
    if pools and isinstance(workers, Executor):
        return
    if not (isinstance(workers, int) and 1 <= workers <= 64):
        raise DesignError(f"workers={workers!r} must be a whole number of processes, 1 to 64")


def default_workers() -> int:
    """Processes a comparison's fit starts when none are given (``compare``, the demo's scan).

    ``$FINGERDESIGN_WORKERS``, 1 to 64 (one where other work already keeps every core
    busy: a test suite on as many processes as cores, where each fit's spawned processes
    cost more in imports than they gain), else two, or one on a one-core machine.
    """
    text = os.environ.get("FINGERDESIGN_WORKERS")
    if text is None or not text.strip():
        return max(1, min(2, os.cpu_count() or 1))
    try:
        n = int(text)
    except ValueError:
        n = 0
    if not 1 <= n <= 64:
        raise DesignError(
            f"FINGERDESIGN_WORKERS={text!r} must be a whole number of processes, 1 to 64"
        )
    return n


@contextmanager
def started(workers):
    """``workers`` as :func:`fit_scan` takes them, their processes started now.

    A number above one: a pool of that many (:func:`fit_workers`), shut down at the
    block's end; one, or a pool already started: as given.
    """
    _check_workers(workers)
    if isinstance(workers, Executor) or workers == 1:
        yield workers
        return
    pool = fit_workers(workers)
    try:
        yield pool
    finally:
        pool.shutdown(cancel_futures=True)


class _Jacobian:
    """Forward differences, step ``rel * max(1, |x|)`` (turned back at an upper bound).

    The columns predicted by ``evaluate`` (a list of points in, their residuals out: in this
    process or in a pool's workers, the same numbers either way); the residuals at the point
    itself are the ones just computed.
    """

    def __init__(self, evaluate, fun, rel: np.ndarray, hi: np.ndarray) -> None:
        self.evaluate, self.fun, self.rel, self.hi = evaluate, fun, rel, hi
        self.calls = 0  #: image predictions made for the columns

    def __call__(self, x: np.ndarray) -> np.ndarray:
        f0 = self.fun.at(x)
        h = self.rel * np.maximum(1.0, np.abs(x))
        h = np.where(x + h > self.hi, -h, h)
        h = (x + h) - x  # the step as the points really take it
        points = list(x + np.diag(h))  # row i: x with its i-th parameter stepped
        self.calls += len(points)
        cols = self.evaluate(points)
        return np.column_stack([(c - f0) / d for c, d in zip(cols, h, strict=True)])


class _Cached:
    """The residual function, remembering its last point (for the Jacobian's f0)."""

    def __init__(self, fn) -> None:
        self.fn, self.x, self.f = fn, None, None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        self.x, self.f = x.copy(), self.fn(x)
        return self.f

    def at(self, x: np.ndarray) -> np.ndarray:
        return self.f if self.x is not None and np.array_equal(x, self.x) else self(x)


TURNS = (-1.2, -0.8, -0.4, 0.4, 0.8, 1.2)  #: deg: the turns tried from a fit's optimum


def _turned(model: _Model, theta: np.ndarray, lo, hi) -> list:
    """``theta`` with the plate turned by each of :data:`TURNS` more, about the scan's centre.

    The plate turns about its first dot, which may lie far from the scan: a turn then
    moves the window's dots as an offset would, and a fit can settle in a minimum turned
    the wrong way (on twins drawn at random, one in 24 did, 12 sigmas off, its cost
    twice the truth's). Each turn keeps the window's centre where ``theta`` has it; the
    fit tries again from the best turn if its cost is within half as much again of the
    optimum's (its other values are not fitted to the turn) and keeps the lower.
    """
    scan = model.design.scan
    centre = np.array(scan.origin) + scan.pitch * np.array([scan.nx - 1, scan.ny - 1]) / 2
    o = model.plate.dots[0] if len(model.plate.dots) else np.zeros(2)
    rel = centre - o - theta[:2]  # from the turn's pivot to the dot theta puts at the centre
    out = []
    for turn in TURNS:
        c, s_ = np.cos(np.radians(turn)), np.sin(np.radians(turn))
        p = theta.copy()
        p[:2] = centre - o - np.array([c * rel[0] - s_ * rel[1], s_ * rel[0] + c * rel[1]])
        p[2] = theta[2] + turn
        out.append(np.clip(p, lo + 1e-9, hi - 1e-9))
    return out


def fit_scan(
    measured: np.ndarray,
    design: Design,
    plate: dict,
    finger,
    shift_mm: tuple[float, float] = (0.0, 0.0),
    workers=1,
) -> Fit:
    """Recover the world a scan was made in from its measured dR/R image.

    The plate's placement, the contact zero, the rig's compliance and each strip's gauge
    factor and offset, from a measured dR/R image (strips, ny, nx) of ``design``'s scan
    grid over ``plate`` (a plate record: :func:`plate_of`).


    ``shift_mm``: a first guess of the plate's offset (x, y), e.g. from the images'
    alignment (:func:`rig.compare_images`). ``workers``: processes for the Jacobian
    (spawned: a script calling this with ``workers`` > 1 needs the usual
    ``if __name__ == "__main__":`` guard), or a pool of them already started
    (:func:`fit_workers`); the same answer as with one.

    Parameters
    ----------
    measured : ndarray of shape (strips, ny, nx), dR/R
        On ``design``'s scan grid.
    design : Design
    plate : dict
        The plate record.
    finger : Finger
        The design's.
    shift_mm : (x, y), mm
        A first guess of the plate's offset.
    workers : int or concurrent.futures.Executor
        1 to 64 processes, or a pool (:func:`fit_workers`).

    Returns
    -------
    Fit

    Examples
    --------
    >>> import pathlib, tempfile, fingerdesign as fd, rig
    >>> d = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 4, "ny": 2})
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "scan"
    >>> _ = fd.scan_design(d, out)
    >>> measured = rig.process_scan(out).main
    >>> plate = rig.read_header(out)["plate"]
    >>> fit = fd.fit_scan(measured, d, plate, fd.build(d))
    >>> fit.correlation > 0.9, fit.plate_offset[0].unit
    (True, 'mm')
    """
    from scipy.optimize import least_squares

    _check_workers(workers)
    t0 = time.perf_counter()
    model = _Model(design, finger, plate)
    y = np.asarray(measured, dtype=float)
    weight = 1.0 / max(float(np.nanstd(y)), 1e-12)
    phi0 = design.scan.compliance
    model.conditioned = True  # (see below: where the scan does not show it, it goes)

    nd = model.seen.size
    scatter = 0.15  # mm: the dots' heights are fitted within this of the nominal

    def raw(theta, gains=False):
        return _residuals(model, y, weight, theta, gains)

    fun = _Cached(raw)

    lo = np.concatenate([[-3.0, -3.0, -5.0, -0.3, 0.0], np.full(nd, -scatter)])
    hi = np.concatenate([[3.0, 3.0, 5.0, 0.3, 1.0], np.full(nd, scatter)])
    x0 = np.concatenate([[shift_mm[0], shift_mm[1], 0.0, 0.0, phi0], np.zeros(nd)])
    x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
    rel = np.concatenate([[1e-3, 1e-3, 1e-3, 1e-2, 1e-2], np.full(nd, 1e-2)])
    scale = np.concatenate([[0.1, 0.1, 0.5, 0.05, 0.2], np.full(nd, 0.02)])
    with started(workers) as pool:

        def evaluator():
            """The residuals at a list of points (the model as it now is)."""
            if not isinstance(pool, Executor):
                return lambda pts, gains=False: [raw(q, gains) for q in pts]
            state = pickle.dumps((model, y, weight))
            key = hashlib.sha256(state).digest()  # the fit's: the workers unpickle it once
            return _Shared(pool, key, state, raw)

        shared = evaluator()
        remote = 0  # image predictions made by workers for an earlier model's evaluator
        jac = _Jacobian(shared, fun, rel, hi)
        solve = partial(
            least_squares,
            fun,
            jac=jac,
            bounds=(lo, hi),
            x_scale=scale,
            max_nfev=40 * (5 + nd),
            # the scaled step to 1e-3 and the cost to 1e-4: half the image predictions
            # of the default 1e-8; over twins drawn at random (fit_coverage) the truth
            # lies within the reported sigmas as often as with 1e-6 (ten times looser
            # stops short: two sigma covered 80 %, not 90 %)
            xtol=1e-3,
            ftol=1e-4,
        )
        sol = solve(x0)
        for _ in range(2):  # a minimum turned the wrong way? (see _turned)
            # each turn's offset set by a step of Gauss-Newton on the optimum's Jacobian
            # (the offset is known to micrometres: the centre kept is not close enough)
            tries = _turned(model, sol.x, lo, hi)
            j2 = sol.jac[:, :2]
            for t, r in zip(tries, shared(tries), strict=True):
                t[:2] = np.clip(t[:2] - np.linalg.lstsq(j2, r, rcond=None)[0], lo[:2], hi[:2])
            costs = [0.5 * float(r @ r) for r in shared(tries)]
            if min(costs) >= 1.5 * sol.cost:  # (close: the turn's other values not fitted)
                break
            again = solve(tries[int(np.argmin(costs))])
            if again.cost >= sol.cost:
                break
            sol = again
        # the membrane's conditioning is in the model from the start (left out, it would
        # pass for a turned plate, and a fit without it turns the plate to explain it);
        # where the scan does not show it, it goes, and the fit goes on from there (kept
        # where it was, with the smaller model's error bars, twins drawn at random were
        # covered within two sigmas 86 % of the time, not 92 %)
        if not _conditioned(y, model.image(*sol.x[:5], sol.x[5:])):
            model.conditioned = False
            remote += getattr(shared, "remote", 0)
            shared, fun = evaluator(), _Cached(raw)
            jac = _Jacobian(shared, fun, rel, hi)
            sol = least_squares(
                fun, sol.x, jac=jac, bounds=(lo, hi), x_scale=scale, max_nfev=40 * (5 + nd),
                xtol=1e-3, ftol=1e-4,
            )  # fmt: skip
        theta = sol.x
        # the uncertainties from central differences at the optimum (a tenth of each
        # parameter's scale: second order, where the optimiser's forward steps are first);
        # their ends give each strip's gain there too
        step = 0.1 * scale
        up, down = np.minimum(theta + step, hi), np.maximum(theta - step, lo)
        ends = shared([*(theta + np.diag(up - theta)), *(theta + np.diag(down - theta))], True)
    n = theta.size
    width = up - down
    J = np.column_stack([(ends[i][0] - ends[n + i][0]) / width[i] for i in range(n)])
    Jg = np.column_stack([(ends[i][1] - ends[n + i][1]) / width[i] for i in range(n)])
    labels = ["plate offset x", "plate offset y", "plate rotation", "contact zero", "compliance"]
    labels += [
        f"the height of the dot at ({x:.1f}, {y:.1f}) mm" for x, y in model.plate.dots[model.seen]
    ]
    J = J[: J.shape[0] - nd] / weight  # (dR/R per parameter; the priors' rows apart)

    pred = model.image(*theta[:5], theta[5:])
    lin = _linear(y, pred, model.conditioned)
    per_strip = 2 + (len(CONDITIONING_TOUCHES) if model.conditioned else 0)
    unc = _uncertainty(J, lin.res, scale, labels, nd, per_strip)
    g, c, sg, sc = lin.g, lin.c, lin.sg, lin.sc
    dh = theta[5:]
    sig, infl = unc.sigma, unc.inflation
    span = hi - lo
    names = ("mm", "mm", "deg", "mm", "(share)")
    out = [
        Fitted(float(v), float(s), u, bool(np.isfinite(s) and s < 0.25 * w))
        for v, s, u, w in zip(theta[:5], sig[:5], names, span[:5], strict=True)
    ]
    heights = [  # constrained where the scan halves what was known before it
        Fitted(float(model.nominal[d] + v), float(s), "mm", bool(s < 0.5 * DOT_PRIOR))
        for d, v, s in zip(model.seen, dh, sig[5:], strict=True)
    ]
    # a strip's gain and offset: their own scatter, and what the parameters' leaves them
    sg_total = np.sqrt(sg**2 * infl + unc.spread(Jg, g))
    gains = [
        Fitted(float(v), float(e), "(dR/R per strain)", bool(np.isfinite(e) and e < 0.25 * abs(v)))
        for v, e in zip(g, sg_total, strict=True)
    ]
    fitted = lin.fitted
    conditioning = [  # (not in the model: not measured, no claim)
        Fitted(float(v), float(e * np.sqrt(infl)), "(share)", bool(np.isfinite(e) and e < 0.1))
        for v, e in zip(lin.loss, lin.sloss, strict=True)
    ]
    ok = np.isfinite(y)
    a, b = y[ok] - y[ok].mean(), fitted[ok] - fitted[ok].mean()
    den = np.sqrt((a * a).sum() * (b * b).sum())
    corr = float((a * b).sum() / den) if den > 0 else float("nan")
    return Fit(
        plate_offset=(out[0], out[1]),
        plate_rotation=out[2],
        contact_zero=out[3],
        compliance=out[4],
        gauge_factor=gains,
        offset=[
            Fitted(float(v), float(s), "(dR/R)", bool(np.isfinite(s)))
            for v, s in zip(c, sc * np.sqrt(infl), strict=True)
        ],
        entangled=unc.entangled,
        conditioning=conditioning,
        dot_heights=heights,
        dots=model.plate.dots[model.seen].copy(),
        fitted_dots=model.plate.varied((theta[0], theta[1]), theta[2]).dots[model.seen],
        strip_offsets=tuple(design.membrane.strip_offsets),
        correlation=corr,
        residual=y - fitted,
        fitted=fitted,
        evaluations=model.calls + remote + (shared.remote if isinstance(pool, Executor) else 0),
        seconds=time.perf_counter() - t0,
    )
