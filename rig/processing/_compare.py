"""Measured against predicted: alignment, the fitted scale and offset, correlation, peaks.

The rig's origin is set by hand, so the measured image can sit a fraction of a pixel
off the prediction: :func:`compare_images` shifts the prediction (cubic spline, all
strips together) to the shift where the strips correlate best on average (integer
search, then a sub-pixel Nelder-Mead refinement). It then fits measured = scale * predicted +
offset per strip: the scale is the effective gauge factor (dR/R per strain, the SI's
14 plus the sensor's dynamics), the offset the SI's unknown initial offset. Peak
positions are the features' centroids (connected regions above half the image's
maximum, weighted by the signal), and each predicted one is matched to the nearest
measured one. A strip whose prediction is flat (no feature reaches it) has no
correlation (NaN) and is left out of the overall one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._errors import PlanError
from .._plot import axes, image
from ._analysis import save_png

__all__ = ["Comparison", "compare_images", "peaks"]


@dataclass
class Comparison:
    """A measured image against a predicted one: the fit, per strip and overall.

    Parameters
    ----------
    shift_px : (float, float), pixels
        (dx, dy) applied to the prediction.
    shift_mm : (float, float), mm
        The same, (dx, dy).
    scale : ndarray of shape (strips,)
        Measured dR/R per predicted strain (NaN: flat).
    offset : ndarray of shape (strips,)
        dR/R (NaN: flat).
    correlation : ndarray of shape (strips,)
        After alignment (NaN: flat).
    overall : float
        The correlation of the measurement with the fitted prediction, all strips
        together.
    residual_rms : float
        Of measured - (scale * predicted + offset), dR/R.
    peak_errors_mm : ndarray, mm
        One per matched predicted peak.
    peaks_predicted, peaks_matched : int
        The predicted peaks, and those with a measured one near enough.
    fitted : ndarray of shape (strips, ny, nx)
        Scale * aligned prediction + offset, like the measured image.
    fit : object, optional
        A model fit of the world's parameters, if the caller made one (its
        ``summary()`` goes into :meth:`summary`).
    measured : ndarray of shape (strips, ny, nx), optional
        The measured image compared, dR/R.

    Examples
    --------
    >>> import numpy as np, rig
    >>> pred = np.zeros((1, 9, 9)); pred[0, 4, 4] = 0.01  # one dot, strain
    >>> c = rig.compare_images(14 * pred, pred, pitch=0.5)  # measured: 14 x the strain
    >>> round(float(c.scale[0]), 2), c.shift_mm, round(c.overall, 3)
    (14.0, (0.0, 0.0), 1.0)
    """

    shift_px: tuple[float, float]  #: (dx, dy) applied to the prediction, pixels
    shift_mm: tuple[float, float]  #: (dx, dy), mm
    scale: np.ndarray  #: per strip, measured dR/R per predicted strain (NaN: flat)
    offset: np.ndarray  #: per strip, dR/R (NaN: flat)
    correlation: np.ndarray  #: per strip, after alignment (NaN: flat)
    overall: float  #: of the measurement with the fitted prediction, all strips together
    residual_rms: float  #: of measured - (scale * predicted + offset), dR/R
    peak_errors_mm: np.ndarray  #: per matched predicted peak
    peaks_predicted: int
    peaks_matched: int
    fitted: np.ndarray  #: scale * aligned prediction + offset, like the measured image
    #: a model fit of the world's parameters, if the caller made one (its summary())
    fit: object = None
    measured: np.ndarray | None = None  #: the measured image compared, dR/R

    def plot(self, ax=None, strip: int = 0, what: str = "residual", extent=None, **style):
        """One strip's ``what`` ("measured", "fitted" or "residual" = measured - fitted).

        In dR/R, with a colour bar (the residual on a diverging scale about 0).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Default a new figure's axes.
        strip : int
            From 0.
        what : {"measured", "fitted", "residual"}
        extent : (float, float, float, float), mm, optional
            (x0, x1, y0, y1) of the pixel centres (e.g. ``ScanImages.extent``); None: axes
            in pixels.
        **style
            To ``imshow`` (``vmin``, ``vmax``, ``cmap``: a colormap or its name).

        Returns
        -------
        matplotlib.axes.Axes
            ``ax``, or the new figure's.
        """
        if what not in ("measured", "fitted", "residual"):
            raise PlanError(f"what={what!r} must be 'measured', 'fitted' or 'residual'")
        if what != "fitted" and self.measured is None:
            raise PlanError(f"what={what!r}: this comparison holds no measured image")
        n, ny, nx = self.fitted.shape
        if not (0 <= strip < n):
            raise PlanError(f"strip={strip!r}: this comparison has strips 0 to {n - 1}")
        img = {
            "fitted": lambda: self.fitted[strip],
            "measured": lambda: self.measured[strip],
            "residual": lambda: self.measured[strip] - self.fitted[strip],
        }[what]()
        if extent is None:
            box = (-0.5, nx - 0.5, -0.5, ny - 0.5)
        else:
            x0, x1, y0, y1 = (float(v) for v in extent)
            hx, hy = (x1 - x0) / max(nx - 1, 1) / 2, (y1 - y0) / max(ny - 1, 1) / 2
            box = (x0 - hx, x1 + hx, y0 - hy, y1 + hy)
        if what == "residual":
            r = float(np.nanmax(np.abs(img))) if np.isfinite(img).any() else 1.0
            style = {"cmap": "RdBu_r", "vmin": -r, "vmax": r} | style
        ax = image(axes(ax), img, box, "dR/R", f"strip {strip + 1}: {what}", **style)
        if extent is None:
            ax.set_xlabel("x (pixels)")
            ax.set_ylabel("y (pixels)")
        return ax

    def _repr_png_(self) -> bytes:
        _, ny, nx = self.fitted.shape
        what = "residual" if self.measured is not None else "fitted"
        img = self.measured - self.fitted if self.measured is not None else self.fitted
        return save_png(img, (0, nx - 1, 0, ny - 1), 1.0, what, unit="pixels")

    def __repr__(self) -> str:
        corr = ", ".join("-" if np.isnan(v) else f"{v:.3f}" for v in self.correlation)
        return (
            f"Comparison(correlation {self.overall:.3f} (per strip {corr}), shift "
            f"({self.shift_mm[0]:.3f}, {self.shift_mm[1]:.3f}) mm, peaks matched "
            f"{self.peaks_matched}/{self.peaks_predicted})"
        )

    def summary(self) -> dict:
        """The comparison's figures as plain values (None: a flat strip, or no peak).

        Returns
        -------
        dict
            ``fit`` (where there is one), ``shift_mm``, ``scale``, ``offset``,
            ``correlation`` (per strip), ``overall_correlation``, ``residual_rms``,
            ``peaks_predicted``, ``peaks_matched``, ``peak_error_mm_mean`` and
            ``peak_error_mm_max``.
        """
        e = self.peak_errors_mm
        extra = {"fit": self.fit.summary()} if self.fit is not None else {}
        return extra | {
            "shift_mm": [round(v, 4) for v in self.shift_mm],
            "scale": [None if np.isnan(v) else round(float(v), 4) for v in self.scale],
            "offset": [None if np.isnan(v) else round(float(v), 5) for v in self.offset],
            "correlation": [None if np.isnan(v) else round(float(v), 4) for v in self.correlation],
            "overall_correlation": round(self.overall, 4),
            "residual_rms": float(self.residual_rms),
            "peaks_predicted": self.peaks_predicted,
            "peaks_matched": self.peaks_matched,
            "peak_error_mm_mean": float(e.mean()) if e.size else None,
            "peak_error_mm_max": float(e.max()) if e.size else None,
        }


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson's correlation; NaN when either is flat."""
    a, b = a - a.mean(), b - b.mean()
    d = np.sqrt((a * a).sum() * (b * b).sum())
    return float((a * b).sum() / d) if d > 0 else float("nan")


def _shifted(pred: np.ndarray, dy: float, dx: float) -> np.ndarray:
    from scipy.ndimage import shift

    return np.stack([shift(p, (dy, dx), order=3, mode="nearest") for p in pred])


def peaks(img: np.ndarray, frac: float = 0.5) -> np.ndarray:
    """Sub-pixel (row, col) of each feature.

    The centroid of every connected region above ``frac`` of the image's maximum
    (8-connected), weighted by the signal above that threshold.

    Parameters
    ----------
    img : array-like of shape (ny, nx)
        One strip's image (NaN: no value).
    frac : float
        The threshold, a share of the image's maximum.

    Returns
    -------
    ndarray of shape (features, 2), px
        Each region's (row, col); none where the image has no positive value.
    """
    from scipy.ndimage import center_of_mass, label

    a = np.nan_to_num(np.asarray(img, dtype=float), nan=0.0)
    top = a.max()
    if not top > 0:
        return np.zeros((0, 2))
    # weights fall to 0 at the threshold, so pixels at a region's edge hardly bias it
    w = np.clip(a - frac * top, 0.0, None)
    regions, n = label(w > 0, structure=np.ones((3, 3)))
    if n == 0:
        return np.zeros((0, 2))
    return np.array(center_of_mass(w, regions, range(1, n + 1)), dtype=float).reshape(-1, 2)


def compare_images(
    measured, predicted, pitch: float, max_shift: int = 3, match_px: float = 2.0
) -> Comparison:
    """Compare a measured dR/R image with a predicted strain image (both strips x ny x nx).

    Pixels the measurement lacks (NaN) are left out of every fit.

    Parameters
    ----------
    measured : array_like of shape (strips, ny, nx)
        dR/R; NaN where not measured.
    predicted : array_like of shape (strips, ny, nx)
        Strain, on the same grid; not flat.
    pitch : float, mm
        The grid's.
    max_shift : int, pixels
        The largest shift tried, in x and in y.
    match_px : float, pixels
        How near a measured peak must be to match a predicted one.

    Returns
    -------
    Comparison

    Examples
    --------
    The measurement one pixel to the right of the prediction: the shift finds it.

    >>> import numpy as np, rig
    >>> pred = np.zeros((1, 9, 9)); pred[0, 4, 4] = 0.01
    >>> c = rig.compare_images(np.roll(14 * pred, 1, axis=2), pred, pitch=0.5)
    >>> c.shift_px, c.peaks_matched, round(c.overall, 3)
    ((1.0, 0.0), 1, 1.0)
    """
    m = np.asarray(measured, dtype=float)
    p = np.asarray(predicted, dtype=float)
    if m.shape != p.shape or m.ndim != 3:
        raise PlanError(f"measured {m.shape} and predicted {p.shape} images differ in shape")
    ok = np.isfinite(m)
    if ok.sum() < 4:
        raise PlanError("the measured image has fewer than 4 pixels")
    if not np.any(p != p.flat[0]):
        raise PlanError("the predicted image is flat: nothing to align or correlate")

    live = np.array([np.ptp(q) > 0 for q in p])  # strips some feature reaches
    use = ok & live[:, None, None]

    def score(d) -> float:  # the strips' mean correlation (each has its own scale)
        q = _shifted(p, d[0], d[1])
        return -float(np.mean([_corr(m[k][ok[k]], q[k][ok[k]]) for k in np.flatnonzero(live)]))

    from scipy.optimize import minimize

    grid = [
        (dy, dx)
        for dy in range(-max_shift, max_shift + 1)
        for dx in range(-max_shift, max_shift + 1)
    ]
    best = min(grid, key=score)
    # a simplex half a pixel wide around the best integer shift: scipy's default steps
    # 5 % of each coordinate, which is 0.00025 px for a zero one and stalls there
    simplex = np.array(best, float) + np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 0.5]])
    res = minimize(
        score,
        simplex[0],
        method="Nelder-Mead",
        options={"xatol": 0.01, "fatol": 1e-6, "initial_simplex": simplex},
    )
    d = res.x if res.fun <= score(best) else np.array(best, float)
    d = np.clip(d, -max_shift, max_shift)
    ps = _shifted(p, d[0], d[1])
    strips = m.shape[0]
    scale, offset, corr = np.zeros(strips), np.zeros(strips), np.zeros(strips)
    fitted = np.empty_like(m)
    for k in range(strips):
        sel = ok[k]
        if not live[k]:  # nothing to fit: the strip's prediction is flat
            scale[k] = offset[k] = corr[k] = np.nan
            fitted[k] = np.nanmean(m[k])
            continue
        a = np.column_stack([ps[k][sel], np.ones(sel.sum())])
        (scale[k], offset[k]), *_ = np.linalg.lstsq(a, m[k][sel], rcond=None)
        corr[k] = _corr(m[k][sel], ps[k][sel])
        fitted[k] = scale[k] * ps[k] + offset[k]
    resid = (m - fitted)[ok]
    errs, n_pred = [], 0
    for k in np.flatnonzero(live):
        pp, mp = peaks(fitted[k]), peaks(np.where(ok[k], m[k], np.nan))
        n_pred += len(pp)
        for q in pp:
            if len(mp):
                dist = np.hypot(*(mp - q).T).min()
                if dist <= match_px:
                    errs.append(dist * pitch)
    return Comparison(
        shift_px=(float(d[1]), float(d[0])),  # x before y, as everywhere outside arrays
        shift_mm=(float(d[1] * pitch), float(d[0] * pitch)),
        scale=scale,
        offset=offset,
        correlation=corr,
        overall=_corr(m[use], fitted[use]),
        residual_rms=float(np.sqrt(np.mean(resid**2))),
        peak_errors_mm=np.array(errs),
        peaks_predicted=n_pred,
        peaks_matched=len(errs),
        fitted=fitted,
        measured=m,
    )
