"""Processing as the seed's R scripts do it: V -> R -> dR/R, peak per touch, images.

Samples are segmented by recorded motion events (each touch's or sweep's sample
index range), not by fixed periods. All functions are numpy on arrays; a recording
can be processed touch by touch from a memory map, so memory stays bounded.
"""

from __future__ import annotations

import numpy as np

from .._errors import PlanError

__all__ = [
    "adc_to_volts",
    "assemble",
    "continuous_images",
    "delta_r",
    "lowpass",
    "resistance",
    "smooth",
    "touch_peaks",
]


def adc_to_volts(counts, v_ref: float = 5.0, bits: int = 10) -> np.ndarray:
    """ADC counts to volts (an Arduino's 10-bit ADC on a 5 V reference).

    Parameters
    ----------
    counts : array_like
        ADC counts, any shape.
    v_ref : float, V
        The ADC's reference: the volts of its top count.
    bits : int
        The ADC's resolution.

    Returns
    -------
    ndarray, V
        Of the shape of ``counts``.

    Examples
    --------
    >>> import numpy as np, rig
    >>> rig.adc_to_volts(np.array([0, 1023])).tolist()
    [0.0, 5.0]
    """
    return np.asarray(counts, dtype=float) * (v_ref / (2**bits - 1))


def resistance(volts, r_ref: float = 30.0, v_supply: float = 5.0) -> np.ndarray:
    """The strip's resistance (kOhm) from the divider voltage: R = R_ref V / (V_s - V).

    Parameters
    ----------
    volts : array_like, V
        The divider's voltage across the strip, any shape.
    r_ref : float, kOhm
        The divider's reference resistor.
    v_supply : float, V
        The divider's supply.

    Returns
    -------
    ndarray, kOhm
        Of the shape of ``volts`` (inf at the supply voltage).

    Examples
    --------
    >>> import numpy as np, rig
    >>> rig.resistance(np.array([2.5])).tolist()  # half the supply: R = R_ref
    [30.0]
    """
    v = np.asarray(volts, dtype=float)
    with np.errstate(divide="ignore"):
        return r_ref * v / (v_supply - v)


def delta_r(r, r0) -> np.ndarray:
    """dR/R against the baseline resistance r0.

    Parameters
    ----------
    r : array_like, kOhm
    r0 : float or array_like, kOhm
        The baseline, broadcast against ``r`` (one per strip).

    Returns
    -------
    ndarray
        (r - r0) / r0.

    Examples
    --------
    >>> import numpy as np, rig
    >>> np.round(rig.delta_r(np.array([33.0]), np.array([30.0])), 3).tolist()
    [0.1]
    """
    return (np.asarray(r, dtype=float) - r0) / r0


#: the lowest cutoff, as a share of the samples' rate (0.05 Hz at 500 Hz): below it a
#: Butterworth filter's sections are rounding (at 1e-6 of the rate its output was four
#: times its input; lower, its initial state is singular), and a touch of a second would
#: be filtered away anyway
MIN_CUTOFF_SHARE = 1e-4


def check_cutoff(cutoff_hz: float, rate_hz: float) -> None:
    """Refuse a low-pass cutoff outside [:data:`MIN_CUTOFF_SHARE` * rate, rate / 2) (Hz)."""
    low = MIN_CUTOFF_SHARE * rate_hz
    if not (low <= cutoff_hz < rate_hz / 2):
        raise PlanError(
            f"cutoff_hz={cutoff_hz:g} Hz must be at least {low:g} Hz (rate/"
            f"{1 / MIN_CUTOFF_SHARE:g}: below it the filter is rounding, and a touch's "
            f"signal would be filtered away) and below {rate_hz / 2:g} Hz (rate/2, the "
            "Nyquist frequency)"
        )


def lowpass(x, cutoff_hz: float, rate_hz: float, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth low-pass along axis 0 (the SI's filtered touch, Fig. S14).

    Parameters
    ----------
    x : array_like of shape (n, ...)
        Samples along axis 0.
    cutoff_hz : float, Hz
        From :data:`MIN_CUTOFF_SHARE` of ``rate_hz`` to below half of it.
    rate_hz : float, Hz
        The samples' rate.
    order : int
        The Butterworth filter's order.

    Returns
    -------
    ndarray
        Of the shape of ``x``.

    Examples
    --------
    >>> import numpy as np, rig
    >>> step = np.r_[np.zeros(50), np.ones(50)]
    >>> np.round(rig.lowpass(step, 25.0, 500.0)[[45, 50, 55]], 2).tolist()
    [0.1, 0.55, 0.96]
    """
    from scipy.signal import butter, sosfiltfilt

    check_cutoff(cutoff_hz, rate_hz)
    sos = butter(order, cutoff_hz, fs=rate_hz, output="sos")
    x = np.asarray(x, dtype=float)
    pad = min(3 * (2 * order + 1), x.shape[0] - 1)
    return sosfiltfilt(sos, x, axis=0, padlen=max(pad, 0))


def touch_peaks(
    volts,
    segments,
    baseline: str = "global",
    baseline_samples: int = 400,
    global_baseline=None,
    cutoff_hz: float | None = None,
    rate_hz: float = 500.0,
    r_ref: float = 30.0,
    v_supply: float = 5.0,
):
    """Peak dR/R of every touch (n_touches x strips).

    Parameters
    ----------
    volts : ndarray of shape (n_samples, strips), V
        Or a memory map of it.
    segments : sequence of (start, stop)
        Sample indices, one pair per touch.
    baseline : {"global", "per_touch"}
        "global" (the resistance before the first touch, as the SI's images) or
        "per_touch" (the mean of each touch's first ``baseline_samples``, SI Figure S18).
    baseline_samples : int
        The per-touch baseline's samples, and the global baseline's (before the first
        touch) when ``global_baseline`` is not given.
    global_baseline : array_like of shape (strips,), kOhm, optional
        The global baseline resistance per strip; default the mean of the
        ``baseline_samples`` samples before the first touch.
    cutoff_hz : float, Hz, optional
        Low-pass each touch before taking its peak; None: raw.
    rate_hz : float, Hz
        The samples' rate (for the low-pass).
    r_ref : float, kOhm
        The divider's reference resistor (:func:`resistance`).
    v_supply : float, V
        The divider's supply.

    Returns
    -------
    ndarray of shape (n_touches, strips)
        Each touch's highest dR/R, per strip.

    Examples
    --------
    Two touches of 100 samples on one strip (a 30 kOhm divider at 5 V); in the second
    the strip's resistance rises from 30 to 33 kOhm:

    >>> import numpy as np, rig
    >>> v = np.full((200, 1), 2.5)
    >>> v[130:160] = 5 * 33 / (30 + 33)
    >>> touches = [(0, 100), (100, 200)]
    >>> np.round(rig.touch_peaks(v, touches, baseline="per_touch", baseline_samples=20),
    ...          3).tolist()
    [[0.0], [0.1]]
    """
    if baseline not in ("global", "per_touch"):
        raise PlanError(f"baseline={baseline!r} must be 'global' or 'per_touch'")
    segs = [(int(a), int(b)) for a, b in segments]
    if not segs:
        raise PlanError("segments is empty: no touch to process")
    strips = volts.shape[1]
    if baseline == "global" and global_baseline is None:
        a0 = segs[0][0]
        lo = max(0, a0 - baseline_samples)
        if a0 <= lo:
            raise PlanError("no samples before the first touch for a global baseline")
        global_baseline = resistance(np.asarray(volts[lo:a0]), r_ref, v_supply).mean(axis=0)
    out = np.empty((len(segs), strips))
    for k, (a, b) in enumerate(segs):
        if not 0 <= a < b <= volts.shape[0]:
            raise PlanError(f"touch {k}: samples {a}..{b} lie outside the recording")
    # Touches of equal length go through the filter together (one call per block keeps
    # the low-pass fast); memory stays bounded by the block.
    k = 0
    while k < len(segs):
        n = segs[k][1] - segs[k][0]
        j = k
        while j < len(segs) and j - k < 64 and segs[j][1] - segs[j][0] == n:
            j += 1
        block = np.stack([np.asarray(volts[a:b]) for a, b in segs[k:j]], axis=1)
        r = resistance(block, r_ref, v_supply)  # (n, touches, strips)
        if cutoff_hz is not None and n > 30:
            r = lowpass(r, cutoff_hz, rate_hz)
        if baseline == "global":
            r0 = global_baseline
        else:
            r0 = r[:baseline_samples].mean(axis=0)
        out[k:j] = delta_r(r, r0).max(axis=0)
        k = j
    return out


def assemble(values, ix, iy, nx: int, ny: int) -> np.ndarray:
    """Per-touch values (n x strips) into images (strips, ny, nx); row iy is y up.

    The same orientation as ``strainmodel.predict_image``: pixel (iy, ix) is the
    touch at (origin_x + ix * pitch, origin_y + iy * pitch). Untouched pixels are NaN.

    Parameters
    ----------
    values : array_like of shape (n, strips)
        One row per touch.
    ix, iy : array_like of int, shape (n,)
        Each touch's pixel column and row.
    nx, ny : int
        The image's columns and rows.

    Returns
    -------
    ndarray of shape (strips, ny, nx)

    Examples
    --------
    >>> import numpy as np, rig
    >>> values = np.array([[1.0], [2.0], [3.0], [4.0]])  # four touches, one strip
    >>> rig.assemble(values, np.array([0, 1, 0, 1]), np.array([0, 0, 1, 1]), 2, 2).tolist()
    [[[1.0, 2.0], [3.0, 4.0]]]
    """
    v = np.asarray(values, dtype=float)
    img = np.full((v.shape[1], ny, nx), np.nan)
    img[:, np.asarray(iy), np.asarray(ix)] = v.T
    return img


def smooth(image, sigma: float = 1.0) -> np.ndarray:
    """The SI's optional 2-D Gaussian filter (sigma in pixels) of each strip's image.

    Pixels without a value (NaN: a touch not recorded) stay without one and do not count
    as zeros: each pixel is the Gaussian-weighted mean of the recorded pixels around it
    (the weights renormalised), which is the plain filter where nothing is missing.

    Parameters
    ----------
    image : array_like of shape (strips, ny, nx)
    sigma : float, pixels
        The Gaussian's standard deviation.

    Returns
    -------
    ndarray of shape (strips, ny, nx)
        NaN where ``image`` is.

    Examples
    --------
    >>> import numpy as np, rig
    >>> dot = np.zeros((1, 5, 5)); dot[0, 2, 2] = 1.0
    >>> np.round(rig.smooth(dot, 1.0)[0, 2], 3).tolist()
    [0.022, 0.097, 0.159, 0.097, 0.022]
    """
    from scipy.ndimage import gaussian_filter

    img = np.asarray(image, dtype=float)
    out = np.full(img.shape, np.nan)
    for k, s in enumerate(img):
        seen = np.isfinite(s)
        num = gaussian_filter(np.where(seen, s, 0.0), sigma, mode="nearest")
        den = gaussian_filter(seen.astype(float), sigma, mode="nearest")
        out[k][seen] = num[seen] / den[seen]
    return out


def continuous_images(volts, sweeps, nx: int, r0=None, r_ref: float = 30.0, v_supply: float = 5.0):
    """Forward and backward images (strips, lines, nx) from a continuous raster.

    Each sweep is resampled to ``nx`` positions at constant speed, the backward one
    reversed so both images share the forward orientation.

    Parameters
    ----------
    volts : array_like of shape (n_samples, strips), V
        Or a memory map of it.
    sweeps : sequence of (int, int, int, int)
        Per line, (fwd_start, fwd_stop, back_start, back_stop) sample indices.
    nx : int
        Positions along a line.
    r0 : array_like of shape (strips,), kOhm, optional
        The baseline resistance; default the mean of the 100 samples before the first
        sweep.
    r_ref : float, kOhm
        The divider's reference resistor (:func:`resistance`).
    v_supply : float, V
        The divider's supply.

    Returns
    -------
    forward : ndarray of shape (strips, lines, nx)
        dR/R.
    backward : ndarray of shape (strips, lines, nx)
        dR/R, in the forward orientation.

    Examples
    --------
    One line of a raster, one strip: the forward sweep's samples rise where the feature is.

    >>> import numpy as np, rig
    >>> v = np.full((40, 1), 2.5)
    >>> v[5:10] = 5 * 33 / (30 + 33)  # 33 kOhm under the feature, going forward
    >>> fwd, back = rig.continuous_images(v, [(0, 20, 20, 40)], nx=4, r0=np.array([30.0]))
    >>> np.round(fwd[0, 0], 3).tolist(), np.round(back[0, 0], 3).tolist()
    ([0.0, 0.1, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0])
    """
    sw = [tuple(int(v) for v in s) for s in sweeps]
    if not sw:
        raise PlanError("sweeps is empty")
    if r0 is None:
        a = sw[0][0]
        r0 = resistance(np.asarray(volts[max(0, a - 100) : max(a, 1)]), r_ref, v_supply).mean(0)
    strips = volts.shape[1]
    fwd = np.empty((strips, len(sw), nx))
    back = np.empty_like(fwd)
    for k, (a, b, c, d) in enumerate(sw):
        for img, (s, e), flip in ((fwd, (a, b), False), (back, (c, d), True)):
            dr = delta_r(resistance(np.asarray(volts[s:e]), r_ref, v_supply), r0)
            t = np.linspace(0.0, 1.0, dr.shape[0])
            q = np.linspace(0.0, 1.0, nx)
            row = np.stack([np.interp(q, t, dr[:, j]) for j in range(strips)])
            img[:, k] = row[:, ::-1] if flip else row
    return fwd, back
