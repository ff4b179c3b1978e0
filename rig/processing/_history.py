"""The sensor's history read from a discrete scan's own recording, and taken out.

A stretched latex strip does not return at once to its resistance: what a touch
leaves decays over seconds to minutes and adds to the touches after it (the SI's
streaking). What each touch leaves shows before the next one, in the samples taken
while the finger comes down (the per-touch baseline's window). So the recording
itself measures the response: each touch's level before contact is regressed on what
the touches before it did, through a bank of decays

    level_k = sum_b sum_d c_bd * sum_{j<k} u_jd * exp(-(t_k - s_j) / tau_b) + drift,

with u_j1 the touch's integral of dR/R over time and u_j2 that of its square (a
residue that grows with depth faster than the signal), s_j its centroid in time, the
decays tau_b from a quarter of a second to a minute, the coefficients c >= 0 (non-
negative least squares, after the drift, a line between knots ten touches and two
minutes apart at least, is projected out). The levels are the raw samples' mean (a
zero-phase low-pass would reach back into them from the touch's own rise); a touch
whose window is at the rail is left out of the fit. Where the decays explain the
levels better than the drift alone by an F test at p = 1e-3 (the levels' correlation
from one touch to the next counted: a baseline that wanders is not a history), each
touch's peak loses what the fitted history predicts at the moment of the peak;
elsewhere (a sensor without a history) nothing changes. The drift itself is not taken
out. A touch counts as a source only where it rises clear of the windows' noise (four
of its sds, or a thousandth of the strip's largest rise): a baseline drifting within
a touch would otherwise pass for one.

That is a baseline that follows the modelled residue (``baseline="history"`` of
:func:`rig.process_scan`): unlike the per-touch baseline, it does not take what decays
between the window and the peak (a fast residue of the touch before) for a level
under the peak, and it averages the noise over the whole scan.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from .._errors import PlanError
from ._process import delta_r, lowpass, resistance

__all__ = ["History", "touch_history"]

#: s: the decays the history is built of (a quarter of a second to a minute: slower
#: ones would pass for the baseline's drift, which the knots take)
TAUS = 0.25 * 2.0 ** np.arange(9)
#: the F test's level: a history is taken out only where the recording shows one
P_VALUE = 1e-3


@dataclass(frozen=True)
class History:
    """What a scan's recording says of its sensor's history, per strip.

    Parameters
    ----------
    removed : ndarray of shape (touches, strips)
        What :func:`touch_history` took from each touch's peak, dR/R.
    found : ndarray of bool, shape (strips,)
        Whether the recording showed a history at all (F test, :data:`P_VALUE`).
    weights : ndarray of shape (strips, 2, decays)
        Its coefficients (per unit of a touch's integral of dR/R, and of dR/R squared,
        over time, s) for the decays ``taus``.
    taus : ndarray of shape (decays,), s
        The decays.
    f_stat : ndarray of shape (strips,)
        The F statistic of the decays against the drift alone (0 where untested).
    tested : ndarray of bool, shape (strips,)
        Whether there were touches enough to tell (:data:`MIN_TOUCHES` with a level
        before contact).

    Examples
    --------
    >>> import numpy as np, rig
    >>> h = rig.History(removed=np.array([[0.0], [0.02]]), found=np.array([True]),
    ...                 weights=np.array([[[0.0, 0.0], [0.5, 0.5]]]),
    ...                 taus=np.array([2.0, 8.0]), f_stat=np.array([40.0]),
    ...                 tested=np.array([True]))
    >>> h.summary(), h.decay_s.tolist()
    ('history: strip 0: up to 0.02 dR/R (decay ~5 s)', [5.0])
    """

    removed: np.ndarray
    found: np.ndarray
    weights: np.ndarray
    taus: np.ndarray
    f_stat: np.ndarray
    #: per strip, whether there were touches enough to tell (:data:`MIN_TOUCHES` with a
    #: level before contact)
    tested: np.ndarray

    @property
    def decay_s(self) -> np.ndarray:
        """Per strip, the fitted decays' mean (weighted by their coefficients), s; NaN: none."""
        w = self.weights.sum(axis=1)
        total = w.sum(axis=1)
        mean = (w * self.taus).sum(axis=1) / np.where(total > 0, total, 1.0)
        return np.where(self.found & (total > 0), mean, np.nan)

    def as_dict(self) -> dict:
        """Plain values, per strip (for processed.json).

        Returns
        -------
        dict
            ``tested``, ``found``, ``max_removed_dR_R`` and ``decay_s`` (None: none), each
            a list with one value per strip.
        """
        return {
            "tested": [bool(v) for v in self.tested],
            "found": [bool(v) for v in self.found],
            "max_removed_dR_R": [float(v) for v in self.removed.max(axis=0, initial=0.0)],
            "decay_s": [None if np.isnan(v) else float(v) for v in self.decay_s],
        }

    def summary(self) -> str:
        """One line: per strip, the most it took from a peak and the mean decay.

        Returns
        -------
        str
        """
        parts = []
        for k, (ok, tau) in enumerate(zip(self.found, self.decay_s, strict=True)):
            if not self.tested[k]:
                parts.append(f"strip {k}: too few touches to tell")
                continue
            if not ok:
                parts.append(f"strip {k}: none")
                continue
            most = float(self.removed[:, k].max(initial=0.0))
            parts.append(f"strip {k}: up to {most:.3g} dR/R (decay ~{tau:.3g} s)")
        return "history: " + "; ".join(parts)


def _sources(decays: np.ndarray, drives: np.ndarray, src: np.ndarray, at: np.ndarray):
    """sum_{j: src_j < at_k} drives_j * exp(-(at_k - src_j) / tau) for every k and tau.

    ``drives`` (n, m), ``src`` and ``at`` (n,) in time order with src_j < at_{j+1}:
    a recursion over the touches (the state decays from one moment to the next),
    (n, m, decays) out.
    """
    n, m = drives.shape
    out = np.zeros((n, m, decays.size))
    state = np.zeros((m, decays.size))  # at at_{k-1}, from the touches before it
    last = None
    for k in range(n):
        if k:
            # the touch k - 1 joins at its centroid, then all decays to at_k
            state = state * np.exp(-(at[k] - last) / decays)
            state += drives[k - 1][:, None] * np.exp(-(at[k] - src[k - 1]) / decays)
        out[k] = state
        last = at[k]
    return out


def touch_history(
    volts,
    segments,
    before: int,
    global_baseline,
    rate_hz: float,
    cutoff_hz: float | None = None,
    r_ref: float = 30.0,
    v_supply: float = 5.0,
) -> History:
    """The history of the touches ``segments`` and what it adds to each one's peak.

    Parameters
    ----------
    volts : array_like of shape (n_samples, strips), V
        Or a memory map of it.
    segments : sequence of (start, stop)
        Sample indices, one pair per touch.
    before : int
        The samples at each touch's start taken before the finger reaches the plate
        (the levels the history is read from).
    global_baseline : float or array_like of shape (strips,), kOhm
        R0 per strip.
    rate_hz : float, Hz
        The samples' rate.
    cutoff_hz : float, Hz, optional
        The low-pass the peaks are taken after (as :func:`rig.touch_peaks`); None: raw.
    r_ref : float, kOhm
        The divider's reference resistor (:func:`rig.resistance`).
    v_supply : float, V
        The divider's supply.

    Returns
    -------
    History
        Its ``removed`` in the order of ``segments``.

    Examples
    --------
    Forty touches 2 s apart (one strip; every other one strong), each leaving a tenth
    of its integral of dR/R (per s) that decays over 8 s:

    >>> import numpy as np, rig
    >>> rate, n, per = 100.0, 40, 200
    >>> t = np.arange(n * per) / rate
    >>> touch, residue = np.zeros_like(t), np.zeros_like(t)
    >>> for k in range(n):
    ...     touch[(t >= 2 * k + 0.5) & (t < 2 * k + 1)] = 0.2 if k % 2 == 0 else 0.02
    ...     after = t >= 2 * k + 0.75
    ...     left = 0.1 * (0.2 if k % 2 == 0 else 0.02) * 0.5
    ...     residue[after] += left * np.exp(-(t[after] - 2 * k - 0.75) / 8.0)
    >>> r = 30.0 * (1 + touch + residue)
    >>> volts = (5.0 * r / (r + 30.0))[:, None]
    >>> h = rig.touch_history(volts, [(k * per, (k + 1) * per) for k in range(n)], before=40,
    ...                       global_baseline=np.array([30.0]), rate_hz=rate)
    >>> bool(h.found[0])
    True
    >>> peak = (2 * np.arange(n) + 0.5) * rate  # each touch's first sample at the plate
    >>> err = h.removed[:, 0] - residue[peak.astype(int)]
    >>> bool(np.abs(err).max() < 0.02 * residue.max())  # what it took out: the residue
    True

    On the same touches without a residue, it finds none and takes out nothing:

    >>> r = 30.0 * (1 + touch)
    >>> h = rig.touch_history((5.0 * r / (r + 30.0))[:, None], [(k * per, (k + 1) * per)
    ...                       for k in range(n)], 40, np.array([30.0]), rate)
    >>> bool(h.found[0]), float(h.removed.max())
    (False, 0.0)
    """
    volts_shape = getattr(volts, "shape", ())
    if len(volts_shape) != 2:
        raise PlanError(f"volts has shape {volts_shape}: it must be (samples, strips)")
    total, strips = volts_shape
    if not (isinstance(rate_hz, int | float) and not isinstance(rate_hz, bool)) or not (
        math.isfinite(rate_hz) and rate_hz > 0
    ):
        raise PlanError(f"rate_hz={rate_hz!r} Hz must be a finite number > 0")
    if not (isinstance(before, int | np.integer) and not isinstance(before, bool) and before >= 1):
        raise PlanError(f"before={before!r} samples must be a whole number of at least 1")
    r0 = np.asarray(global_baseline, dtype=float)
    if r0.ndim > 1 or (r0.ndim == 1 and r0.size not in (1, strips)):
        raise PlanError(f"global_baseline holds {r0.size} values for {strips} strips")
    if not np.all(np.isfinite(r0) & (r0 > 0)):
        raise PlanError(f"global_baseline={r0.tolist()!r} kOhm must be finite and > 0")
    given = [(int(a), int(b)) for a, b in segments]
    if not given:
        raise PlanError("segments is empty: no touch to process")
    for k, (a, b) in enumerate(given):
        if not 0 <= a < b <= total:
            raise PlanError(f"touch {k}: samples {a}..{b} lie outside the recording (0..{total})")
    order = np.argsort([a for a, _ in given], kind="stable")  # in time
    segs = [given[i] for i in order]
    n = len(segs)
    dt = 1.0 / rate_hz
    level = np.empty((n, strips))
    drives = np.empty((n, strips, 2))
    src = np.empty((n, strips))
    t_level = np.empty(n)
    t_peak = np.empty((n, strips))

    def samples(a: int, b: int) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            raw = delta_r(resistance(np.asarray(volts[a:b], dtype=float), r_ref, v_supply), r0)
        return np.where(np.isfinite(raw), raw, np.nan)  # (a sample at the rail: none)

    # First each touch's level (the raw samples' mean in its window: a zero-phase
    # low-pass would reach back into them from the touch's own rise), their noise and
    # how far the touch rises above it; then what each touch does, counting only where
    # it rises clear of the noise (a baseline drifting within a touch would otherwise
    # pass for a touch, and the next level's rise for its residue).
    noise = np.empty((n, strips))
    top = np.zeros(strips)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # (a window all at the rail)
        for k, (a, b) in enumerate(segs):
            raw = samples(a, b)
            w = min(before, b - a)
            level[k] = np.nanmean(raw[:w], axis=0)
            noise[k] = np.nanstd(raw[:w], axis=0)
            t_level[k] = (a + 0.5 * w) * dt
            top = np.fmax(top, np.nanmax(raw - level[k], axis=0))
        floor = np.maximum(4.0 * np.nan_to_num(np.nanmedian(noise, axis=0)), 1e-3 * top)
    for k, (a, b) in enumerate(segs):
        raw = samples(a, b)
        up = np.nan_to_num(raw - level[k])
        rise = np.where(up > floor, up, 0.0)
        drives[k, :, 0] = rise.sum(axis=0) * dt
        drives[k, :, 1] = (rise * rise).sum(axis=0) * dt
        when = (a + np.arange(b - a)) * dt
        mass = rise.sum(axis=0)
        centroid = (rise * when[:, None]).sum(axis=0) / np.where(mass > 0, mass, 1.0)
        src[k] = np.where(mass > 0, centroid, when[-1])
        peaked = np.nan_to_num(raw, nan=-np.inf)
        if cutoff_hz is not None and b - a > 30:  # the peak where touch_peaks takes it
            peaked = lowpass(np.nan_to_num(raw), cutoff_hz, rate_hz)
        t_peak[k] = (a + np.argmax(peaked, axis=0)) * dt
    found = np.zeros(strips, dtype=bool)
    tested = np.zeros(strips, dtype=bool)
    weights = np.zeros((strips, 2, TAUS.size))
    removed = np.zeros((n, strips))
    f_stat = np.zeros(strips)
    for s in range(strips):
        tested[s], found[s], weights[s], f_stat[s], removed[:, s] = _strip(
            level[:, s], t_level, drives[:, s], src[:, s], t_peak[:, s]
        )
    out = np.empty_like(removed)
    out[order] = removed  # (in the order given)
    return History(out, found, weights, TAUS.copy(), f_stat, tested)


#: the drift the levels are fitted with beside the history: a line between knots this
#: many touches apart, and at least :data:`KNOT_S` (slower wander of the baseline is not
#: taken for a history; faster would take the residue's own decay)
KNOT_TOUCHES = 10
KNOT_S = 120.0  #: s
#: the fewest touches with a level to tell a history from noise
MIN_TOUCHES = 12


def _drift_basis(t: np.ndarray) -> np.ndarray:
    """A line between knots (hat functions; :data:`KNOT_TOUCHES`, :data:`KNOT_S`), (n, k)."""
    n = t.size
    spans = min(n // KNOT_TOUCHES, int((t.max() - t.min()) // KNOT_S))
    knots = np.unique(np.quantile(t, np.linspace(0.0, 1.0, max(1, spans) + 1)))
    if knots.size < 2:
        return np.ones((n, 1))
    eye = np.eye(knots.size)
    return np.column_stack([np.interp(t, knots, eye[j]) for j in range(knots.size)])


def _strip(level, t_level, drives, src, t_peak):
    """One strip's fit: (tested, found, weights (2, decays), F, removed per touch).

    Touches without a level (their window at the rail) are left out of the fit, not out
    of the sources.
    """
    from scipy.optimize import nnls
    from scipy.stats import f as f_dist

    n = level.size
    blank = np.zeros((2, TAUS.size))
    keep = np.isfinite(level)
    m = int(keep.sum())
    if m < MIN_TOUCHES:
        return False, False, blank, 0.0, np.zeros(n)
    X = _sources(TAUS, drives, src, t_level).reshape(n, -1)[keep]
    D = _drift_basis(t_level[keep])
    q, _ = np.linalg.qr(D)
    y = level[keep] - q @ (q.T @ level[keep])
    Xp = X - q @ (q.T @ X)
    scale = np.sqrt((Xp * Xp).sum(axis=0))
    use = scale > 1e-12 * max(float(scale.max(initial=0.0)), 1e-300)
    if not use.any():
        return True, False, blank, 0.0, np.zeros(n)
    c = np.zeros(X.shape[1])
    c[use], _ = nnls(Xp[:, use] / scale[use], y)
    c[use] /= scale[use]
    p = int((c > 0).sum())
    dof = m - p - D.shape[1]
    if p == 0 or dof < 4:
        return True, False, blank, 0.0, np.zeros(n)
    sse0 = float(y @ y)
    res = y - Xp @ c
    sse1 = float(res @ res)
    # levels correlated from one touch to the next beyond the drift (a baseline that
    # wanders between its knots) count as fewer independent values: the correlation of
    # the drift's residuals, which a history shares (its F is then larger by far)
    lag = float(y[1:] @ y[:-1]) / max(sse0, 1e-300)
    rho = min(max(lag, 0.0), 0.9)
    f_stat = (sse0 - sse1) / p / max(sse1 / dof, 1e-300) * (1 - rho) / (1 + rho)
    if not f_stat > f_dist.isf(P_VALUE, p, dof):
        return True, False, blank, float(f_stat), np.zeros(n)
    at_peak = _sources(TAUS, drives, src, t_peak).reshape(n, -1)
    removed = np.maximum(at_peak @ c, 0.0)
    return True, True, c.reshape(2, TAUS.size), float(f_stat), removed
