"""Predicted responses: what a designer asks of a finger (pure numpy; scipy for peaks).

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
from ._solver import Sweep, sweep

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
    """Strain with ``feature`` at each x in ``positions`` (finger coordinates, mm).

    Keyword arguments go to :func:`sweep` (clamps, gauge, min_lift, method, ...).
    """
    x = _positions(positions)
    return sweep(finger, Plate([(feature, 0.0)]), -x, **kw)


def notch_comparison(feature: Feature, widths, positions, depth: float = 10.0, **kw):
    """Strain against the feature's position under rectangular notches of several widths.

    Returns {width: Sweep}; positions are measured from each notch's left corner
    (the SI's x1), clamps at the corners and gauge = width, as in the SI's scenes.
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
    """Peaks of a strain-against-position curve and what their spacing says."""

    positions: np.ndarray  #: x of each peak, mm
    heights: np.ndarray  #: strain at each peak
    spacing: float | None  #: distance between the two outermost peaks, mm (None: one peak)
    feature_width: float | None  #: groove width - spacing, for two peaks in a groove, mm
    note: str

    @property
    def ghosts(self) -> int:
        """Peaks beyond the first: each is a ghost of the same feature."""
        return max(len(self.positions) - 1, 0)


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
    """
    from scipy.signal import find_peaks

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
    idx, _ = find_peaks(padded, prominence=rel_height * top, plateau_size=1)
    idx = list(idx - 1)
    # Prominence cannot part twin peaks of equal height: merge neighbours whose dip is
    # shallower than rel_height of the highest (keeping the middle of equal twins).
    k = 0
    while k + 1 < len(idx):
        i, j = idx[k], idx[k + 1]
        if min(s[i], s[j]) - s[i : j + 1].min() < rel_height * top:
            idx[k : k + 2] = [(i + j) // 2 if s[i] == s[j] else (i if s[i] > s[j] else j)]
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
    """Peak strain against the depth of contact, and its quadratic fit."""

    y_max: np.ndarray  #: penetration limits, mm
    peak_strain: np.ndarray
    coefficients: np.ndarray  #: quadratic a, b, c of strain = a y^2 + b y + c
    r_squared: float

    def fitted(self, y) -> np.ndarray:
        return np.polyval(self.coefficients, y)


def depth_response(finger: Profile, feature: Feature, y_max, positions, **kw) -> DepthResponse:
    """Peak strain over ``positions`` for each penetration limit in ``y_max`` (mm).

    A fixed rig height: the lift is at least ``feature.height - y_max`` (SI,
    "Nonlinear Amplification"). Fits a quadratic and reports its R^2.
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
    """Peak strain of each feature under one groove."""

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
    """Peak strain of each feature (e.g. caps of growing width) under one groove."""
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
    Returns (best width, scores array).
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
