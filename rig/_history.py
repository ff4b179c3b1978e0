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
decays tau_b from a quarter of a second to minutes, the coefficients c >= 0 (non-
negative least squares, after the drift, a line in time, is projected out). Where
the decays explain the levels better than the drift alone by an F test at p = 1e-3,
each touch's peak loses what the fitted history predicts at the moment of the peak;
elsewhere (a sensor without a history) nothing changes.

That is a baseline that follows the modelled residue (``baseline="history"`` of
:func:`rig.process_scan`): unlike the per-touch baseline, it does not take what decays
between the window and the peak (a fast residue of the touch before) for a level
under the peak, and it averages the noise over the whole scan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._errors import PlanError
from ._process import delta_r, lowpass, resistance

__all__ = ["History", "touch_history"]

#: s: the decays the history is built of (a quarter of a second to four minutes)
TAUS = 0.25 * 2.0 ** np.arange(11)
#: the F test's level: a history is taken out only where the recording shows one
P_VALUE = 1e-3


@dataclass(frozen=True)
class History:
    """What a scan's recording says of its sensor's history, per strip.

    ``removed`` (touches x strips, dR/R) is what :func:`touch_history` took from each
    touch's peak; ``found`` says per strip whether the recording showed a history at
    all (F test, :data:`P_VALUE`); ``weights`` (strips x 2 x decays) its coefficients
    (per unit of a touch's integral of dR/R, and of dR/R squared, over time, s) for
    the decays ``taus`` (s).

    Examples
    --------
    >>> import numpy as np, rig
    >>> h = rig.History(removed=np.array([[0.0], [0.02]]), found=np.array([True]),
    ...                 weights=np.array([[[0.0, 0.0], [0.5, 0.5]]]),
    ...                 taus=np.array([2.0, 8.0]), f_stat=np.array([40.0]))
    >>> h.summary(), h.decay_s.tolist()
    ('history: strip 0: up to 0.02 dR/R (decay ~5 s)', [5.0])
    """

    removed: np.ndarray
    found: np.ndarray
    weights: np.ndarray
    taus: np.ndarray
    f_stat: np.ndarray

    @property
    def decay_s(self) -> np.ndarray:
        """Per strip, the fitted decays' mean (weighted by their coefficients), s; NaN: none."""
        w = self.weights.sum(axis=1)
        total = w.sum(axis=1)
        mean = (w * self.taus).sum(axis=1) / np.where(total > 0, total, 1.0)
        return np.where(self.found & (total > 0), mean, np.nan)

    def as_dict(self) -> dict:
        """Plain values, per strip (for processed.json)."""
        return {
            "found": [bool(v) for v in self.found],
            "max_removed_dR_R": [float(v) for v in self.removed.max(axis=0, initial=0.0)],
            "decay_s": [None if np.isnan(v) else float(v) for v in self.decay_s],
        }

    def summary(self) -> str:
        """One line: per strip, the most it took from a peak and the mean decay."""
        parts = []
        for k, (ok, tau) in enumerate(zip(self.found, self.decay_s, strict=True)):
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

    ``before``: the samples at each touch's start taken before the finger reaches the
    plate (the levels the history is read from); ``global_baseline``: R0 per strip
    (kOhm); ``cutoff_hz``: the low-pass the peaks are taken after (as
    :func:`rig.touch_peaks`).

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
    given = [(int(a), int(b)) for a, b in segments]
    order = np.argsort([a for a, _ in given], kind="stable")  # in time
    segs = [given[i] for i in order]
    strips = volts.shape[1]
    n = len(segs)
    if n == 0:
        raise PlanError("segments is empty: no touch to process")
    if not 1 <= before:
        raise PlanError(f"before={before!r} samples must be at least 1")
    r0 = np.asarray(global_baseline, dtype=float)
    dt = 1.0 / rate_hz
    level = np.empty((n, strips))
    drives = np.empty((n, strips, 2))
    src = np.empty((n, strips))
    t_level = np.empty(n)
    t_peak = np.empty((n, strips))
    for k, (a, b) in enumerate(segs):
        r = resistance(np.asarray(volts[a:b], dtype=float), r_ref, v_supply)
        if cutoff_hz is not None and b - a > 30:
            r = lowpass(r, cutoff_hz, rate_hz)
        dr = delta_r(r, r0)
        w = min(before, b - a)
        level[k] = dr[:w].mean(axis=0)
        t_level[k] = (a + 0.5 * w) * dt
        rise = np.maximum(dr - level[k], 0.0)
        drives[k, :, 0] = rise.sum(axis=0) * dt
        drives[k, :, 1] = (rise * rise).sum(axis=0) * dt
        when = (a + np.arange(b - a)) * dt
        total = rise.sum(axis=0)
        centroid = (rise * when[:, None]).sum(axis=0) / np.where(total > 0, total, 1.0)
        src[k] = np.where(total > 0, centroid, when[-1])
        t_peak[k] = (a + np.argmax(dr, axis=0)) * dt
    found = np.zeros(strips, dtype=bool)
    weights = np.zeros((strips, 2, TAUS.size))
    removed = np.zeros((n, strips))
    f_stat = np.zeros(strips)
    for s in range(strips):
        found[s], weights[s], f_stat[s], removed[:, s] = _strip(
            level[:, s], t_level, drives[:, s], src[:, s], t_peak[:, s]
        )
    out = np.empty_like(removed)
    out[order] = removed  # (in the order given)
    return History(out, found, weights, TAUS.copy(), f_stat)


def _strip(level, t_level, drives, src, t_peak):
    """One strip's fit: (found, weights (2, decays), F, removed per touch)."""
    from scipy.optimize import nnls
    from scipy.stats import f as f_dist

    n = level.size
    nothing = (False, np.zeros((2, TAUS.size)), 0.0, np.zeros(n))
    X = _sources(TAUS, drives, src, t_level).reshape(n, -1)
    tm = t_level - t_level.mean()
    D = np.column_stack([np.ones(n), tm / max(float(np.abs(tm).max()), 1e-9)])
    q, _ = np.linalg.qr(D)
    y = level - q @ (q.T @ level)
    Xp = X - q @ (q.T @ X)
    scale = np.sqrt((Xp * Xp).sum(axis=0))
    use = scale > 1e-12 * max(float(scale.max(initial=0.0)), 1e-300)
    if n < 8 or not use.any():
        return nothing
    c = np.zeros(X.shape[1])
    c[use], _ = nnls(Xp[:, use] / scale[use], y)
    c[use] /= scale[use]
    p = int((c > 0).sum())
    dof = n - p - D.shape[1]
    if p == 0 or dof < 4:
        return nothing
    sse0 = float(y @ y)
    res = y - Xp @ c
    sse1 = float(res @ res)
    f_stat = (sse0 - sse1) / p / max(sse1 / dof, 1e-300)
    if not f_stat > f_dist.isf(P_VALUE, p, dof):
        return (False, np.zeros((2, TAUS.size)), float(f_stat), np.zeros(n))
    at_peak = _sources(TAUS, drives, src, t_peak).reshape(n, -1)
    removed = np.maximum(at_peak @ c, 0.0)
    return True, c.reshape(2, TAUS.size), float(f_stat), removed
