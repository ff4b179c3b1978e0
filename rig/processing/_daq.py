"""Scans recorded by a DAQ (the SI's rig), cut by fixed periods as the seed's R code does.

The SI recorded the strips' voltages with a DAQ (SignalExpress) while an Arduino
moved the rig on its own clock, so the recording has no motion events: the R code
cuts it into touches (or sweeps) at fixed sample counts, with constants fudged to
the clocks' mismatch. :class:`DAQLayout` holds those constants (the seed's by
default) and :func:`process_daq` makes the same images as :func:`process_scan`
from a DAQ file in the SI's layout (a time column, one voltage column per strip).
The file is read in chunks into a temporary memory map, so memory stays bounded.

Where the R code differs, on purpose: images are in the rig's frame (row iy is y
up, as :func:`strainmodel.predict_image`; the R code flips and rotates them to plot
them); the global baseline is the mean of the ``baseline_samples`` before the first
touch (the SI's text; the code takes one sample, and divides by another touch's);
continuous sweeps are resampled to ``nx`` pixels at constant speed.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._checks import _several
from .._errors import PlanError
from ..motion._setup import toml_table
from ..scan._plans import MAX_TOUCHES, ScanKind, _count, _pos
from ..sensor._stream import DAQError, iter_daq
from ._analysis import ScanImages, check_circuit, check_options
from ._history import touch_history
from ._process import assemble, continuous_images, resistance, smooth, touch_peaks

__all__ = ["DAQLayout", "process_daq"]

# The R code's constants, per kind (samples at 500 Hz).
_SEED = {
    ScanKind.DISCRETE: {"ny": 25, "skip": 99, "offset": 1000},
    ScanKind.CONTINUOUS: {"ny": 24, "skip": 0, "offset": 54986},
}


MAX_SAMPLES = 10**10  #: sample counts in a layout (the SI's file: 1.27e7 rows)


@dataclass(frozen=True)
class DAQLayout:
    """Where the touches or sweeps lie in a DAQ recording (sample counts).

    Discrete: touch (ix, iy), in the order the rig made them (along x, then the
    next row), is the ``period`` samples from ``skip + offset + (iy * nx + ix) *
    period + iy * row_delay``. Continuous: line k's forward sweep is the ``sweep``
    samples from ``skip + offset + k * step``, its backward sweep the ``sweep``
    after.

    Parameters
    ----------
    kind : ScanKind or str
        "discrete" or "continuous".
    nx : int
        Touches per row, or pixels per sweep.
    ny : int, optional
        Rows of touches, or lines; default the seed's for the kind (discrete 25;
        continuous 24: the R code images lines 1 to 24 of 25).
    pitch : float, mm
    origin : (float, float), mm
        The first touch (or sweep start).
    rate_hz : float, Hz
        The DAQ's sample rate.
    skip : int, samples, optional
        Rows dropped at the start (the DAQ's start-up); default the seed's for the kind
        (discrete 99, continuous 0).
    offset : int, samples, optional
        Samples after those before the first touch or sweep; default the seed's for the
        kind (discrete 1000, continuous 54986).
    period : int, samples
        Per touch.
    row_delay : int, samples
        More samples after each row (the return travel).
    sweep : int, samples
        Per sweep.
    step : int, samples
        Per line (at least two sweeps).
    baseline_samples : int
        The global baseline's samples (before the first touch or sweep), and a per-touch
        baseline's (each touch's first).

    Examples
    --------
    >>> import rig
    >>> lay = rig.DAQLayout(nx=5, ny=3, period=60, row_delay=40, skip=9, offset=50)
    >>> lay.samples_needed(), lay.touches()[:2]
    (1039, [(59, 119), (119, 179)])
    """

    kind: ScanKind = ScanKind.DISCRETE
    nx: int = 66  #: touches per row, or pixels per sweep
    ny: int | None = None  #: rows of touches, or lines
    pitch: float = 0.5  #: mm
    origin: tuple[float, float] = (0.0, 0.0)  #: the first touch (or sweep start), mm
    rate_hz: float = 500.0
    skip: int | None = None  #: rows dropped at the start (the DAQ's start-up)
    offset: int | None = None  #: samples after those before the first touch or sweep
    period: int = 6999  #: samples per touch
    row_delay: int = 49990  #: more samples after each row (the return travel)
    sweep: int = 24994  #: samples per sweep
    step: int = 54986  #: samples per line
    baseline_samples: int = 400

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", ScanKind.parse(self.kind, "daq.kind"))
        if self.kind not in _SEED:  # the SI's DAQ recorded its two kinds of scan
            raise PlanError(
                f"daq.kind={self.kind.name!r} has no DAQ layout (one of "
                f"{' or '.join(repr(k.name) for k in _SEED)})"
            )
        for name, v in _SEED[self.kind].items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, v)
        for name in ("nx", "ny"):
            object.__setattr__(self, name, _count(f"daq.{name}", getattr(self, name)))
        if self.nx * self.ny > MAX_TOUCHES:
            raise PlanError(
                f"daq.nx * daq.ny = {self.nx * self.ny} is more than the limit of {MAX_TOUCHES}"
            )
        for name in ("period", "sweep", "step", "baseline_samples"):
            v = _count(f"daq.{name}", getattr(self, name), MAX_SAMPLES)
            object.__setattr__(self, name, v)
        for name in ("skip", "offset", "row_delay"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or int(v) != v or v < 0:
                raise PlanError(f"daq.{name}={v!r} samples must be a whole number >= 0")
            if v > MAX_SAMPLES:
                raise PlanError(f"daq.{name}={int(v)} samples is more than {MAX_SAMPLES}")
            object.__setattr__(self, name, int(v))
        for name, unit, high in (("pitch", "mm", 1000.0), ("rate_hz", "Hz", 1e6)):
            v = _pos(f"daq.{name}", getattr(self, name), unit)
            if v > high:  # a rig's pitch and a DAQ's sampling rate, not typos
                raise PlanError(f"daq.{name}={v:g} {unit} is more than {high:g} {unit}")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "origin", _several("daq.origin", self.origin, "(x, y)"))
        if self.kind is ScanKind.CONTINUOUS and self.step < 2 * self.sweep:
            raise PlanError(
                f"daq.step={self.step} samples is shorter than a line's two sweeps "
                f"(2 x daq.sweep={self.sweep} samples)"
            )

    @classmethod
    def from_toml(cls, path) -> DAQLayout:
        """A ``[daq]`` table of a TOML file (or the whole file); unknown keys refused.

        Parameters
        ----------
        path : str or path-like

        Returns
        -------
        DAQLayout
        """
        return cls(**toml_table(path, "daq", cls))

    @property
    def first(self) -> int:
        """The first touch's (or sweep's) first sample."""
        return self.skip + self.offset

    def touches(self) -> list[tuple[int, int]]:
        """(start, stop) sample indices of every touch, in the rig's order.

        Returns
        -------
        list of (int, int)
        """
        out = []
        for iy in range(self.ny):
            for ix in range(self.nx):
                a = self.first + (iy * self.nx + ix) * self.period + iy * self.row_delay
                out.append((a, a + self.period))
        return out

    def sweeps(self) -> list[tuple[int, int, int, int]]:
        """(fwd_start, fwd_stop, back_start, back_stop) of every line.

        Returns
        -------
        list of (int, int, int, int)
            Sample indices.
        """
        out = []
        for k in range(self.ny):
            a = self.first + k * self.step
            out.append((a, a + self.sweep, a + self.sweep, a + 2 * self.sweep))
        return out

    def samples_needed(self) -> int:
        """The samples the layout reads: up to the last touch's (or sweep's) end.

        Returns
        -------
        int
        """
        if self.kind is ScanKind.DISCRETE:
            n = self.nx * self.ny
            return self.first + n * self.period + (self.ny - 1) * self.row_delay
        return self.first + (self.ny - 1) * self.step + 2 * self.sweep


def _load(path: Path, tmp: Path, v_supply: float = 5.0) -> np.ndarray:
    """The DAQ file's voltages as a float32 memory map in ``tmp``.

    Read in chunks, each value checked: finite, strictly between 0 and ``v_supply`` (a divider
    at a rail is a shorted or open strip, and its resistance is not a number).
    """
    chunks = iter_daq(path)
    raw = tmp / "volts.f32"
    rows, strips = 0, None
    with raw.open("wb") as fh:
        for t, v in chunks:
            bad = ~np.isfinite(t) | ~(np.isfinite(v) & (v > 0) & (v < v_supply)).all(axis=1)
            if bad.any():
                k = int(np.flatnonzero(bad)[0])
                raise DAQError(
                    f"{path.name}: sample {rows + k + 1} (t={float(t[k]):g} s, volts "
                    f"{', '.join(f'{e:g}' for e in v[k])}) must be finite, the volts strictly "
                    f"between 0 and {v_supply:g} V (at a rail the strip is shorted or open)"
                )
            strips = v.shape[1]
            fh.write(np.ascontiguousarray(v, dtype=np.float32).tobytes())
            rows += v.shape[0]
    if not rows:
        raise DAQError(f"{path.name}: holds no samples")
    return np.memmap(raw, dtype=np.float32, mode="r", shape=(rows, strips))


def process_daq(
    path,
    layout: DAQLayout | None = None,
    baseline: str = "global",
    cutoff_hz: float | None = 25.0,
    sigma: float | None = None,
    r_ref: float = 30.0,
    v_supply: float = 5.0,
) -> ScanImages:
    """The images of a scan in a DAQ file, cut by ``layout`` (the seed's by default).

    Parameters
    ----------
    path : str or path-like
        The DAQ file, in the SI's layout (:func:`rig.iter_daq`).
    layout : DAQLayout, optional
        Default the seed's.
    baseline : {"global", "per_touch", "history"}
        "global" (the samples before the first touch), "per_touch" (each touch's first
        ``layout.baseline_samples``; discrete only) or "history" (the global one with the
        sensor's history, read from each touch's first ``layout.baseline_samples``,
        taken out: :func:`rig.touch_history`).
    cutoff_hz : float, Hz, optional
        As :func:`process_scan`.
    sigma : float, pixels, optional
        As :func:`process_scan`.
    r_ref : float, kOhm
        As :func:`process_scan`.
    v_supply : float, V
        The divider's supply: every voltage must lie strictly between 0 and it.

    Returns
    -------
    ScanImages
        Every touch (or line) of the layout counted as recorded.

    Examples
    --------
    A recording of 3 touches in a row (one strip), laid out as the seed's R code reads it:

    >>> import numpy as np, pathlib, tempfile, rig
    >>> lay = rig.DAQLayout(nx=3, ny=1, period=60, row_delay=0, skip=0, offset=50)
    >>> v = np.full((lay.samples_needed() + 10, 1), 2.5)
    >>> v[50 + 60 + 20 : 50 + 60 + 40] = 5 * 33 / (30 + 33)  # the second touch: 33 kOhm
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "scan.csv"
    >>> np.savetxt(path, np.column_stack([np.arange(len(v)) / 500, v]), delimiter=",",
    ...            header="Time,strip1", comments="")
    >>> images = rig.process_daq(path, lay, cutoff_hz=None)
    >>> np.round(images.main[0, 0], 3).tolist()
    [0.0, 0.1, 0.0]
    """
    lay = layout or DAQLayout()
    check_options(lay.kind, baseline, cutoff_hz, sigma, lay.rate_hz)
    check_circuit(r_ref, v_supply)
    if baseline != "global" and lay.baseline_samples >= lay.period:
        raise PlanError(
            f"daq.baseline_samples={lay.baseline_samples} must be fewer than a touch's "
            f"daq.period={lay.period} samples for a {baseline} baseline"
        )
    if baseline != "per_touch" and lay.first < 1:
        raise PlanError(
            "a global baseline needs samples before the first touch: "
            f"daq.skip + daq.offset = {lay.first} samples"
        )
    p = Path(path)
    need = lay.samples_needed()
    # before reading: a row is at least "t,v\n", so a file this short cannot hold them
    size = p.stat().st_size if p.is_file() else None
    with tempfile.TemporaryDirectory(prefix="fingerdesign-daq-") as tmp:
        volts = _load(p, Path(tmp), v_supply) if size is None or size >= 4 * need else None
        if volts is None or volts.shape[0] < need:
            rows = f"{volts.shape[0]} samples" if volts is not None else f"{size} bytes"
            what = lay.kind.unit
            raise DAQError(
                f"{p.name} holds {rows}; the layout's {lay.nx} x {lay.ny} "
                f"{what} need {need} (daq.period={lay.period}, daq.row_delay={lay.row_delay}, "
                f"daq.sweep={lay.sweep}, daq.step={lay.step}, daq.skip={lay.skip}, "
                f"daq.offset={lay.offset} samples)"
            )
        r0 = None
        history = {}
        if baseline != "per_touch":  # the samples before the first touch (or sweep)
            lead = volts[lay.first - min(lay.baseline_samples, lay.first) : lay.first]
            r0 = resistance(np.asarray(lead), r_ref, v_supply).mean(axis=0)
        h, (ox, oy) = lay.pitch, lay.origin
        if lay.kind is ScanKind.DISCRETE:
            values = touch_peaks(
                volts,
                lay.touches(),
                baseline="per_touch" if baseline == "per_touch" else "global",
                baseline_samples=lay.baseline_samples,
                global_baseline=r0,
                cutoff_hz=cutoff_hz,
                rate_hz=lay.rate_hz,
                r_ref=r_ref,
                v_supply=v_supply,
            )
            if baseline == "history":
                found = touch_history(
                    volts, lay.touches(), lay.baseline_samples, r0, lay.rate_hz, cutoff_hz,
                    r_ref, v_supply,
                )  # fmt: skip
                values -= found.removed
                history[1] = found
            n = lay.nx * lay.ny
            idx = np.arange(n)
            images = {"touch": assemble(values, idx % lay.nx, idx // lay.nx, lay.nx, lay.ny)}
        else:
            fwd, back = continuous_images(volts, lay.sweeps(), lay.nx, r0, r_ref, v_supply)
            images = {"forward": fwd, "backward": back}
            n = lay.ny
        del volts  # the memory map, before its directory goes
    if sigma is not None:
        images = {k: smooth(v, sigma) for k, v in images.items()}
    return ScanImages(
        kind=lay.kind,
        images=images,
        extent=(ox, ox + (lay.nx - 1) * h, oy, oy + (lay.ny - 1) * h),
        pitch=h,
        expected=n,
        recorded=n,
        baseline=baseline,
        history=history,
    )
