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
the dot reaches past the finger matters), so the dots' heights are taken to average
their nominal one and the contact zero carries the common part.

The Jacobian is by forward differences (a step of a thousandth, a hundredth for the
contact zero, phi and the dots' heights, of the parameter or of 1, whichever is
larger); with ``workers`` > 1 its columns (one image prediction each, the fit's main
cost) are predicted in that many spawned processes at once, to the same numbers, and in
this process too: it takes the columns no worker has begun (so a pool of one process
already warm, as the demo's helper, halves the time on two cores).

Uncertainties are one standard deviation from the Jacobian at the optimum and the
residuals' scatter; a parameter whose uncertainty is a quarter of its range or more
is reported as not constrained by the scan (phi, where no dot
presses the finger's margins while another is in the groove). What is left, the
residual map, is what the model leaves out.
"""

from __future__ import annotations

import hashlib
import pickle
import time
from concurrent.futures import Executor
from contextlib import contextmanager
from dataclasses import dataclass, field, replace

import numpy as np

from ._design import Design
from ._errors import DesignError
from ._predict import plate_of, scan_image
from ._section import footprint, section, sections, solver_kwargs

__all__ = ["Fit", "Fitted", "fit_scan", "fit_workers"]


@dataclass(frozen=True)
class Fitted:
    """A recovered value with its one-sigma uncertainty (NaN: not constrained).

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
        return {
            "value": round(float(self.value), 6),
            "sigma": None if not np.isfinite(self.sigma) else round(float(self.sigma), 6),
            "unit": self.unit,
            "constrained": self.constrained,
        }


@dataclass
class Fit:
    """The parameters a scan recovered (see the module's docstring).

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
    gauge_factor: list[Fitted]  #: per strip, dR/R per strain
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
    evaluations: int = 0
    seconds: float = 0.0

    def summary(self) -> dict:
        return {
            "plate_offset_mm": [v.as_dict() for v in self.plate_offset],
            "plate_rotation_deg": self.plate_rotation.as_dict(),
            "contact_zero_mm": self.contact_zero.as_dict(),
            "compliance": self.compliance.as_dict(),
            "gauge_factor": [g.as_dict() for g in self.gauge_factor],
            "offset": [o.as_dict() for o in self.offset],
            "dot_heights_mm": [h.as_dict() for h in self.dot_heights],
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


def _linear(measured: np.ndarray, predicted: np.ndarray):
    """Per strip, measured = g * predicted + c.

    By least squares over the touched pixels: (g, c, their sigmas, residuals).
    """
    k = measured.shape[0]
    g = np.zeros(k)
    c = np.zeros(k)
    sg = np.full(k, np.nan)
    sc = np.full(k, np.nan)
    res = np.full(measured.shape, np.nan)
    for i in range(k):
        ok = np.isfinite(measured[i])
        p, y = predicted[i][ok], measured[i][ok]
        if p.size < 3:
            continue
        A = np.c_[p, np.ones(p.size)]
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        g[i], c[i] = coef
        r = y - A @ coef
        res[i][ok] = r
        dof = max(p.size - 2, 1)
        s2 = float(r @ r) / dof
        try:
            cov = s2 * np.linalg.inv(A.T @ A)
            sg[i], sc[i] = np.sqrt(np.diag(cov))
        except np.linalg.LinAlgError:
            pass
    return g, c, sg, sc, res


def _residuals(model: _Model, y: np.ndarray, weight: float, theta: np.ndarray) -> np.ndarray:
    """The fit's weighted residuals at ``theta``, the per-strip gain and offset out.

    ``theta``: dx, dy, rot, zero, phi; then each seen dot's height change.
    """
    head, dh = theta[:5], theta[5:]
    *_, res = _linear(y, model.image(*head, dh))
    r = res[np.isfinite(res)] * weight
    # The dots' heights average their nominal one (see the module's docstring).
    tie = np.array([dh.mean() / 0.002]) if dh.size else np.zeros(0)
    return np.concatenate([r, tie])


_WORKER: tuple | None = None  #: (key, (model, y, weight)) in a spawned worker: the last fit's


def _warm() -> None:
    """A worker's start: what a fit's residuals need, imported before the first is asked."""
    import scipy.optimize  # noqa: F401

    import strainmodel  # noqa: F401


def _worker_residuals(task: tuple) -> np.ndarray:
    """The residuals at ``theta`` of the fit ``state`` (pickled; unpickled once per fit)."""
    global _WORKER
    key, state, theta = task
    if _WORKER is None or _WORKER[0] != key:
        _WORKER = (key, pickle.loads(state))
    return _residuals(*_WORKER[1], theta)


class _Shared:
    """The residuals at a list of points: by a pool's workers, and here meanwhile.

    Every point is submitted; this process then takes, from the last, each one that no
    worker has begun (its future still cancellable), so that neither side waits while
    the other has work left. ``local`` computes one here, to the same numbers.
    """

    def __init__(self, pool: Executor, key: bytes, state: bytes, local) -> None:
        self.pool, self.key, self.state, self.local = pool, key, state, local
        self.remote = 0  #: image predictions the workers made

    def __call__(self, points: list) -> list:
        futures = [self.pool.submit(_worker_residuals, (self.key, self.state, q)) for q in points]
        out = [None] * len(points)
        for i in reversed(range(len(points))):
            if futures[i].cancel():
                out[i] = self.local(points[i])
        self.remote += sum(r is None for r in out)
        return [r if r is not None else f.result() for r, f in zip(out, futures, strict=True)]


def fit_workers(workers: int):
    """``workers`` spawned processes for :func:`fit_scan`'s Jacobian, started now.

    A ``concurrent.futures`` executor (close it with ``shutdown()`` or ``with``): made
    ahead, its processes start while other work goes on, and several fits share them.
    Spawned, never forked: OCCT may be loaded here.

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

    nd = model.seen.size
    scatter = 0.15  # mm: the dots' heights are fitted within this of the nominal

    def raw(theta):
        return _residuals(model, y, weight, theta)

    fun = _Cached(raw)

    lo = np.concatenate([[-3.0, -3.0, -5.0, -0.3, 0.0], np.full(nd, -scatter)])
    hi = np.concatenate([[3.0, 3.0, 5.0, 0.3, 1.0], np.full(nd, scatter)])
    x0 = np.concatenate([[shift_mm[0], shift_mm[1], 0.0, 0.0, phi0], np.zeros(nd)])
    x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
    rel = np.concatenate([[1e-3, 1e-3, 1e-3, 1e-2, 1e-2], np.full(nd, 1e-2)])
    with started(workers) as pool:
        if not isinstance(pool, Executor):
            jac = _Jacobian(lambda pts: [raw(q) for q in pts], fun, rel, hi)
        else:
            state = pickle.dumps((model, y, weight))
            key = hashlib.sha256(state).digest()  # the fit's: the workers unpickle it once
            shared = _Shared(pool, key, state, raw)
            jac = _Jacobian(shared, fun, rel, hi)
        sol = least_squares(
            fun,
            x0,
            jac=jac,
            bounds=(lo, hi),
            x_scale=np.concatenate([[0.1, 0.1, 0.5, 0.05, 0.2], np.full(nd, 0.02)]),
            max_nfev=40 * (5 + nd),
            # the scaled step (x_scale: a tenth of a millimetre, half a degree, ...) to
            # 1e-3 and the cost to 1e-4: far below the uncertainties the scan gives, and
            # about half the image predictions of the default 1e-8
            xtol=1e-3,
            ftol=1e-4,
        )
    theta = sol.x
    head, dh = theta[:5], theta[5:]
    pred = model.image(*head, dh)
    g, c, sg, sc, _ = _linear(y, pred)
    r = sol.fun[: sol.fun.size - (1 if nd else 0)] / weight
    dof = max(r.size - theta.size - 2 * y.shape[0], 1)
    s2 = float(r @ r) / dof
    J = sol.jac[: r.size] / weight
    try:
        cov = s2 * np.linalg.pinv(J.T @ J)
        sig = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:  # pragma: no cover - pinv does not raise on finite input
        sig = np.full(theta.size, np.nan)
    span = hi - lo
    names = ("mm", "mm", "deg", "mm", "(share)")
    out = [
        Fitted(float(v), float(s), u, bool(np.isfinite(s) and s < 0.25 * w))
        for v, s, u, w in zip(theta[:5], sig[:5], names, span[:5], strict=True)
    ]
    heights = [  # a dot the scan barely touches is reported, not constrained
        Fitted(float(model.nominal[d] + v), float(s), "mm",
               bool(np.isfinite(s) and s < 0.25 * w))
        for d, v, s, w in zip(model.seen, dh, sig[5:], span[5:], strict=True)
    ]  # fmt: skip
    fitted = g[:, None, None] * pred + c[:, None, None]
    ok = np.isfinite(y)
    a, b = y[ok] - y[ok].mean(), fitted[ok] - fitted[ok].mean()
    den = np.sqrt((a * a).sum() * (b * b).sum())
    corr = float((a * b).sum() / den) if den > 0 else float("nan")
    return Fit(
        plate_offset=(out[0], out[1]),
        plate_rotation=out[2],
        contact_zero=out[3],
        compliance=out[4],
        gauge_factor=[
            Fitted(float(v), float(s), "(dR/R per strain)") for v, s in zip(g, sg, strict=True)
        ],
        offset=[Fitted(float(v), float(s), "(dR/R)") for v, s in zip(c, sc, strict=True)],
        dot_heights=heights,
        dots=model.plate.dots[model.seen].copy(),
        fitted_dots=model.plate.varied((theta[0], theta[1]), theta[2]).dots[model.seen],
        strip_offsets=tuple(design.membrane.strip_offsets),
        correlation=corr,
        residual=y - fitted,
        fitted=fitted,
        evaluations=model.calls + (shared.remote if isinstance(pool, Executor) else 0),
        seconds=time.perf_counter() - t0,
    )
