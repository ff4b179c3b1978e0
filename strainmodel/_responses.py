"""Predicted responses: what a designer asks of a finger (numpy).

* :func:`position_response` and :func:`notch_comparison`: strain against the
  feature's position (the paper's Figure 5 kind of chart);
* :func:`ghost_analysis`: peaks, their spacing, and the feature size the spacing
  gives for a feature smaller than the groove (SI, "Groove dimensions");
* :func:`depth_response`: peak strain against the depth of contact y_max with its
  quadratic fit and R^2 (SI Figures S11, S12);
* :func:`selectivity` and :func:`best_groove_width`: peak strain against feature
  width, and the groove width that best separates a target from distractors.

Positions are the feature's x in finger coordinates (mm): the finger is shifted by
minus that much.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._errors import ParameterError, as_coordinates, check_positive, fmt
from ._features import Feature, Plate, notch_profile
from ._profile import Profile
from .solver import Sweep, sweep

__all__ = [
    "DepthResponse",
    "GhostReport",
    "Selectivity",
    "best_groove_width",
    "depth_response",
    "ghost_analysis",
    "notch_comparison",
    "position_response",
    "selectivity",
]


def _positions(positions) -> np.ndarray:
    x = as_coordinates("positions", positions)
    if x.size < 3:
        raise ParameterError(f"positions has {x.size} point(s); a response needs at least 3")
    if not np.all(np.isfinite(x)) or np.any(np.diff(x) <= 0):
        raise ParameterError("positions must be finite and increasing (mm)")
    return x


def position_response(finger: Profile, feature: Feature, positions, **kw) -> Sweep:
    """Strain with ``feature`` at each x in ``positions`` (the SI's position curves).

    Parameters
    ----------
    finger : Profile
        The finger's section, mm.
    feature : Feature
    positions : array_like of shape (n,), mm
        The feature's x in finger coordinates, increasing.
    **kw
        Passed to :func:`sweep` (clamps, gauge, min_lift, method, ...).

    Returns
    -------
    Sweep
        Its ``shifts`` are ``-positions`` (the finger moves, the feature stays).

    Examples
    --------
    A 0.7 mm semicircle through a 5 mm notch peaks 0.7 mm from each corner:

    >>> import numpy as np, strainmodel as sm
    >>> x = np.linspace(-1, 6, 141)
    >>> sw = sm.position_response(sm.notch_profile(5.0), sm.Semicircle(0.7), x,
    ...                           clamps=(0, 5), gauge=5)
    >>> round(float(sw.strain.max()), 4), round(float(x[np.argmax(sw.strain)]), 2)
    (0.0913, 0.7)
    """
    x = _positions(positions)
    return sweep(finger, Plate([(feature, 0.0)]), -x, **kw)


def notch_comparison(feature: Feature, widths, positions, depth: float = 10.0, **kw):
    """Strain against the feature's position under rectangular notches of several widths.

    Parameters
    ----------
    feature : Feature
    widths : sequence of float, mm
        The notches' widths.
    positions : array_like of shape (n,), mm
        The feature's x from each notch's left corner (the SI's x1), increasing.
    depth : float, mm
        The notches' depth.
    **kw
        Passed to :func:`sweep`; the clamps are at the corners and the gauge is the
        width, as in the SI's scenes.

    Returns
    -------
    dict of float to Sweep
        One sweep per width.

    Examples
    --------
    The SI's Figure 5: a matched notch (1.4 mm) stretches most.

    >>> import numpy as np, strainmodel as sm
    >>> cmp = sm.notch_comparison(sm.Semicircle(0.7), [1.4, 5.0], [0.35, 0.7, 1.0])
    >>> {w: np.round(sw.strain * 100, 2).tolist() for w, sw in cmp.items()}
    {1.4: [1.48, 57.08, 2.42], 5.0: [0.35, 9.13, 6.37]}
    """
    x = _positions(positions)
    out = {}
    for w in widths:
        b = check_positive("width", w)
        out[b] = sweep(
            notch_profile(b, depth), Plate([(feature, 0.0)]), -x, clamps=(0.0, b), gauge=b, **kw
        )
    return out


@dataclass(frozen=True)
class GhostReport:
    """Peaks of a strain-against-position curve and what their spacing says.

    What :func:`ghost_analysis` finds.

    Parameters
    ----------
    positions : ndarray of shape (k,), mm
        x of each peak, increasing.
    heights : ndarray of shape (k,)
        Strain at each peak.
    spacing : float or None, mm
        Distance between the two outermost peaks (None: one peak or none).
    feature_width : float or None, mm
        Groove width - spacing, for two peaks in a groove of known width (else None).
    note : str
        What the peaks say, in a sentence.

    Examples
    --------
    >>> import numpy as np, strainmodel as sm
    >>> g = sm.ghost_analysis([0.0, 1.0, 2.0, 3.0, 4.0], [0.0, 0.5, 0.1, 0.5, 0.0])
    >>> g.ghosts, g.positions.tolist(), g.spacing
    (1, [1.0, 3.0], 2.0)
    """

    positions: np.ndarray  #: x of each peak, mm
    heights: np.ndarray  #: strain at each peak
    spacing: float | None  #: distance between the two outermost peaks, mm (None: one peak)
    feature_width: float | None  #: groove width - spacing, for two peaks in a groove, mm
    note: str

    @property
    def ghosts(self) -> int:
        """Peaks beyond the first: each is a ghost of the same feature."""
        return max(len(self.positions) - 1, 0)


def _prominent_peaks(s: np.ndarray, prominence: float) -> np.ndarray:
    """The indices of ``s``'s local maxima that stand out by at least ``prominence``.

    As ``scipy.signal.find_peaks(s, prominence=prominence, plateau_size=1)`` finds them
    (a plateau is one peak, at its middle, rounded down; a peak's prominence is its
    height over the higher of the lowest points on each side before a higher value or
    the end), which the tests check it against. Written here because importing
    scipy.signal takes about 1.5 s (it rewrites its functions' docstrings at import),
    a third of a `fingerdesign predict`, for a search of a curve of a few hundred values.
    """
    if s.size < 3:
        return np.zeros(0, dtype=int)
    # Runs of equal values; a run higher than both its neighbours is a peak.
    start = np.concatenate([[0], np.flatnonzero(np.diff(s) != 0) + 1])
    end = np.concatenate([start[1:] - 1, [s.size - 1]])
    v = s[start]
    top = np.flatnonzero((v[1:-1] > v[:-2]) & (v[1:-1] > v[2:])) + 1
    keep = []
    for k in top:
        h = v[k]
        higher = np.flatnonzero(v[:k] > h)
        left = v[higher[-1] + 1 if higher.size else 0 : k].min()
        higher = np.flatnonzero(v[k + 1 :] > h)
        right = v[k + 1 : k + 1 + higher[0] if higher.size else v.size].min()
        if h - max(left, right) >= prominence:
            keep.append((start[k] + end[k]) // 2)
    return np.array(keep, dtype=int)


def ghost_analysis(
    positions, strain, groove_width: float | None = None, rel_height: float = 0.05
) -> GhostReport:
    """Find the peaks of ``strain`` against ``positions`` (mm) and read their spacing.

    A feature smaller than the groove gives two peaks, each where it first (or last)
    fully indents the membrane, at about its own width from each groove edge; so the
    groove width minus the peak spacing estimates the feature's width. A feature that
    matches the groove gives a single peak. Peaks lower than ``rel_height`` times the
    highest, or standing out of the dip to a neighbour by less, are ignored; a plateau
    counts once.

    Parameters
    ----------
    positions : array_like of shape (n,), mm
        Increasing.
    strain : array_like of shape (n,)
        Finite.
    groove_width : float, mm, optional
        For two peaks, the feature's width is then estimated.
    rel_height : float
        The share of the highest peak a peak must reach and stand out by.

    Returns
    -------
    GhostReport

    Examples
    --------
    >>> import numpy as np, strainmodel as sm
    >>> x = np.linspace(-1, 6, 141)
    >>> sw = sm.position_response(sm.notch_profile(5.0), sm.Semicircle(0.7), x,
    ...                           clamps=(0, 5), gauge=5)
    >>> g = sm.ghost_analysis(x, sw.strain, groove_width=5.0)
    >>> g.ghosts, np.round(g.positions, 2).tolist(), round(g.feature_width, 2)
    (1, [0.7, 4.3], 1.4)
    """
    x = _positions(positions)
    s = as_coordinates("strain", strain, "(strain)")
    if s.shape != x.shape:
        raise ParameterError(f"strain has {s.size} values for {x.size} positions")
    if not np.isfinite(s).all():
        i = int(np.flatnonzero(~np.isfinite(s))[0])
        raise ParameterError(
            f"strain[{i}]={float(s[i])!r} at x={x[i]:g} mm: strains must be finite"
        )
    top = float(s.max(initial=0.0))
    if top <= 0.0:
        return GhostReport(np.zeros(0), np.zeros(0), None, None, "no strain: nothing in reach")
    # Peaks at the ends count too; a peak must stand out of the dip to its neighbour by
    # rel_height of the highest (two peaks a hair apart, a feature that nearly
    # matches the groove, are one).
    padded = np.concatenate([[0.0], s, [0.0]])
    idx = list(_prominent_peaks(padded, rel_height * top) - 1)
    # Prominence cannot part twin peaks of equal height: merge neighbours whose dip is
    # shallower than rel_height of the highest, keeping the higher (the first of equal
    # twins, as argmax does): a peak is where the curve is highest, its height the
    # curve's there, so a report's peak, its position and its strain are one point.
    k = 0
    while k + 1 < len(idx):
        i, j = idx[k], idx[k + 1]
        if min(s[i], s[j]) - s[i : j + 1].min() < rel_height * top:
            idx[k : k + 2] = [i if s[i] >= s[j] else j]
        else:
            k += 1
    idx = np.array(idx, dtype=int)
    px, ph = x[idx], s[idx]
    if px.size == 1:
        return GhostReport(
            px, ph, None, None, "one peak: the feature matches the groove (no ghost)"
        )
    spacing = float(px[-1] - px[0])
    width = None
    note = f"{px.size} peaks, {spacing:.3g} mm apart: ghosts of one feature"
    if groove_width is not None and px.size == 2:
        width = float(groove_width) - spacing
        note += (
            f"; the feature is smaller than the {fmt(float(groove_width))} mm groove, "
            f"about {width:.3g} mm wide"
        )
    return GhostReport(px, ph, spacing, width, note)


@dataclass(frozen=True)
class DepthResponse:
    """Peak strain against the depth of contact, and its quadratic fit.

    What :func:`depth_response` gives.

    Parameters
    ----------
    y_max : ndarray of shape (n,), mm
        The penetration limits.
    peak_strain : ndarray of shape (n,)
        The peak strain at each.
    coefficients : ndarray of shape (3,)
        Quadratic a, b, c of strain = a y^2 + b y + c.
    r_squared : float
        The fit's R^2.

    Examples
    --------
    >>> import numpy as np, strainmodel as sm
    >>> d = sm.DepthResponse(np.array([1.0, 2.0, 3.0]), np.array([1.0, 4.0, 9.0]),
    ...                      np.array([1.0, 0.0, 0.0]), 1.0)
    >>> float(d.fitted(4.0))
    16.0
    """

    y_max: np.ndarray  #: penetration limits, mm
    peak_strain: np.ndarray
    coefficients: np.ndarray  #: quadratic a, b, c of strain = a y^2 + b y + c
    r_squared: float

    def fitted(self, y) -> np.ndarray:
        """The quadratic fit at depths ``y``, mm.

        Parameters
        ----------
        y : float or array_like, mm

        Returns
        -------
        ndarray of y's shape
            The fitted strain.
        """
        return np.polyval(self.coefficients, y)


def depth_response(finger: Profile, feature: Feature, y_max, positions, **kw) -> DepthResponse:
    """Peak strain over ``positions`` for each penetration limit in ``y_max`` (mm).

    A fixed rig height: the lift is at least ``feature.height - y_max`` (SI,
    "Nonlinear Amplification"). Fits a quadratic and reports its R^2.

    Parameters
    ----------
    finger : Profile
    feature : Feature
    y_max : sequence of float, mm
        At least three depths > 0.
    positions : array_like of shape (n,), mm
        The feature's x in finger coordinates, over which the peak is taken.
    **kw
        Passed to :func:`sweep`.

    Returns
    -------
    DepthResponse

    Examples
    --------
    A braille dot pressed 0.2 to 0.7 mm into a 5 mm groove: the peak grows about
    quadratically.

    >>> import numpy as np, strainmodel as sm
    >>> d = sm.depth_response(sm.notch_profile(5.0), sm.SphericalCap(1.5, 0.7),
    ...                       [0.2, 0.4, 0.6, 0.7], np.linspace(-1, 6, 71),
    ...                       clamps=(0, 5), gauge=5)
    >>> np.round(d.peak_strain * 100, 2).tolist(), round(d.r_squared, 3)
    ([1.02, 3.11, 5.99, 8.05], 0.999)
    """
    y = np.asarray(y_max, dtype=float).reshape(-1)
    if y.size < 3 or np.any(y <= 0) or not np.all(np.isfinite(y)):
        raise ParameterError("y_max needs at least 3 finite depths > 0 mm")
    x = _positions(positions)
    peaks = np.array(
        [
            sweep(
                finger, Plate([(feature, 0.0)]), -x, min_lift=feature.height - v, **kw
            ).strain.max()
            for v in y
        ]
    )
    c = np.polyfit(y, peaks, 2)
    resid = peaks - np.polyval(c, y)
    ss = float(np.sum((peaks - peaks.mean()) ** 2))
    r2 = 1.0 - float(np.sum(resid**2)) / ss if ss > 0 else 1.0
    return DepthResponse(y, peaks, c, r2)


@dataclass(frozen=True)
class Selectivity:
    """Peak strain of each feature under one groove (:func:`selectivity`).

    Parameters
    ----------
    groove_width : float, mm
        The rectangular notch's width.
    widths : ndarray of shape (n,), mm
        The features' base widths.
    peak_strain : ndarray of shape (n,)
        Each feature's peak strain under the groove.

    Examples
    --------
    >>> import numpy as np, strainmodel as sm
    >>> s = sm.Selectivity(1.6, np.array([1.0, 3.0]), np.array([0.25, 0.02]))
    >>> float(s.widths[np.argmax(s.peak_strain)])  # the one it stretches most for
    1.0
    """

    groove_width: float
    widths: np.ndarray  #: the features' base widths, mm
    peak_strain: np.ndarray


def _peak_under_groove(feature: Feature, groove_width: float, depth: float, **kw) -> float:
    b = groove_width
    span = b + 2 * feature.half_width
    x = np.linspace(-feature.half_width, b + feature.half_width, max(201, int(span / 0.01)))
    return float(
        sweep(
            notch_profile(b, depth), Plate([(feature, 0.0)]), -x, clamps=(0.0, b), gauge=b, **kw
        ).strain.max()
    )


def selectivity(groove_width: float, features, depth: float = 10.0, **kw) -> Selectivity:
    """Peak strain of each feature (e.g. caps of growing width) under one groove.

    Parameters
    ----------
    groove_width : float, mm
        A rectangular notch's width (clamps at its corners, gauge the width).
    features : sequence of Feature
    depth : float, mm
        The notch's depth.
    **kw
        Passed to :func:`sweep`.

    Returns
    -------
    Selectivity

    Examples
    --------
    A 1.6 mm groove passes dots up to its width and filters wider ones out:

    >>> import numpy as np, strainmodel as sm
    >>> sel = sm.selectivity(1.6, [sm.SphericalCap(w, 0.5) for w in (1.0, 1.6, 3.0)])
    >>> sel.widths.tolist(), np.round(sel.peak_strain * 100, 1).tolist()
    ([1.0, 1.6, 3.0], [24.9, 23.2, 1.8])
    """
    b = check_positive("groove_width", groove_width)
    feats = list(features)
    if not feats:
        raise ParameterError("features is empty: give the features to compare")
    peaks = np.array([_peak_under_groove(f, b, depth, **kw) for f in feats])
    return Selectivity(b, np.array([2 * f.half_width for f in feats]), peaks)


def best_groove_width(target: Feature, distractors, widths, depth: float = 10.0, **kw):
    """The groove width (of ``widths``, mm) that best tells ``target`` from ``distractors``.

    The score is the target's peak strain over the largest distractor's peak
    strain: a groove is selective when the target stretches the membrane most.

    Parameters
    ----------
    target : Feature
    distractors : sequence of Feature
    widths : sequence of float, mm
        The rectangular grooves to try.
    depth : float, mm
        Their depth.
    **kw
        Passed to :func:`sweep`.

    Returns
    -------
    best : float, mm
        The width of the highest score.
    scores : ndarray of shape (len(widths),)

    Examples
    --------
    A braille dot against a wide bump:

    >>> import numpy as np, strainmodel as sm
    >>> best, scores = sm.best_groove_width(sm.SphericalCap(1.5, 0.7),
    ...                                     [sm.SphericalCap(4.0, 0.7)], [1.0, 1.6, 3.0])
    >>> best, np.round(scores, 1).tolist()
    (1.6, [22.9, 42.1, 4.1])
    """
    ws = np.asarray(widths, dtype=float).reshape(-1)
    if ws.size == 0 or np.any(ws <= 0):
        raise ParameterError("widths must be groove widths > 0 mm")
    ds = list(distractors)
    if not ds:
        raise ParameterError("distractors is empty: give the features to tell the target from")
    scores = []
    for b in ws:
        t = _peak_under_groove(target, b, depth, **kw)
        d = max(_peak_under_groove(f, b, depth, **kw) for f in ds)
        scores.append(t / d if d > 0 else np.inf)
    scores = np.array(scores)
    return float(ws[int(np.argmax(scores))]), scores
