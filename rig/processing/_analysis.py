"""A recorded scan into the seed's images: segmentation by events, then its processing.

:func:`process_scan` reads a scan directory (:class:`ScanRecord`), cuts the samples
into touches (or sweeps) by the recorded motion events, and runs the seed's chain
(:mod:`rig.processing._process`): V -> R -> dR/R against a global baseline (the session's
samples before its first touch) or a per-touch one (each touch's samples before the
finger reaches the plate), low-pass, peak per touch, image, optional Gaussian.
Samples are read touch by touch from the memory map, so memory stays bounded.
:func:`save_png` draws images with a colour bar and axes in mm.
"""

from __future__ import annotations

import io
import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._errors import PlanError
from .._files import atomic_write
from .._plot import axes, image
from ..scan._plans import ScanKind
from ..scan._record import RecordError, ScanRecord
from ._history import touch_history
from ._process import (
    adc_to_volts,
    assemble,
    check_cutoff,
    continuous_images,
    resistance,
    smooth,
    touch_peaks,
)

__all__ = ["BASELINES", "Imaged", "ScanImages", "process_scan", "save_png"]

#: a discrete scan's baselines: the level before the first touch ("global", the SI's
#: images), the level before each touch ("per_touch", its Figure S18), or the global
#: one plus the sensor's history as the recording shows it ("history":
#: :mod:`rig.processing._history`)
BASELINES = ("global", "per_touch", "history")


class _Volts:
    """The recording's ADC counts as volts, converted slice by slice (nothing loaded)."""

    def __init__(self, adc: np.ndarray, v_ref: float) -> None:
        self.adc, self.v_ref = adc, v_ref
        self.shape = adc.shape

    def __getitem__(self, key) -> np.ndarray:
        return adc_to_volts(self.adc[key], self.v_ref)


@dataclass
class ScanImages:
    """The images of one scan: dR/R per strip, shape (strips, ny, nx), row iy is y up.

    Parameters
    ----------
    kind : ScanKind
    images : dict of str to ndarray of shape (strips, ny, nx)
        "touch" (discrete) or "forward" and "backward" (continuous), dR/R.
    extent : (float, float, float, float), mm
        (x0, x1, y0, y1) of the pixel centres.
    pitch : float, mm
    expected : int
        Touches (or lines) in the plan.
    recorded : int
        Complete ones found.
    missing : list of int
        The indices of those not found.
    baseline : str
        The baseline the peaks are against (:data:`BASELINES`).
    sessions : int
        The sessions the recorded ones came from.
    gaps : dict of int to int
        Touches (lines) recorded with frames lost: index -> frames (``allow_gaps=True``).
    history : dict of int to History
        Baseline "history": what each session's recording said of the sensor's history,
        by session.

    Examples
    --------
    >>> import numpy as np, rig
    >>> img = rig.ScanImages(rig.ScanKind.DISCRETE, {"touch": np.zeros((3, 2, 4))},
    ...                      extent=(0.0, 1.5, 0.0, 0.5), pitch=0.5, expected=8, recorded=8)
    >>> img
    ScanImages(discrete, 3x2x4 (strips x ny x nx) at 0.5 mm, 8 of 8 recorded, baseline global)
    >>> img.box  # the pixels' outer edges, for imshow
    (-0.25, 1.75, -0.25, 0.75)
    """

    kind: ScanKind
    images: dict  #: "touch" (discrete) or "forward" and "backward" (continuous)
    extent: tuple  #: (x0, x1, y0, y1) of the pixel centres, mm
    pitch: float  #: mm
    expected: int  #: touches (or lines) in the plan
    recorded: int  #: complete ones found
    missing: list = field(default_factory=list)  #: their indices
    baseline: str = "global"
    sessions: int = 1
    #: touches (lines) recorded with frames lost: index -> frames (allow_gaps=True)
    gaps: dict = field(default_factory=dict)
    #: baseline "history": what each session's recording said of the sensor's history
    #: (:class:`rig.History`, by session)
    history: dict = field(default_factory=dict)

    @property
    def main(self) -> np.ndarray:
        """The image to compare: the touches' (discrete) or the forward sweeps'."""
        return self.images[self.kind.main_image]

    @property
    def box(self) -> tuple:
        """(x0, x1, y0, y1) of the pixels' outer edges, mm (for ``imshow``'s extent)."""
        x0, x1, y0, y1 = self.extent
        h = self.pitch / 2
        return (x0 - h, x1 + h, y0 - h, y1 + h)

    def plot(self, ax=None, strip: int = 0, which: str | None = None, **style):
        """One strip's image (``which``: a key of ``images``, default the main one).

        In dR/R, untouched pixels grey, with a colour bar.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Default a new figure's axes.
        strip : int
            From 0.
        which : str, optional
            A key of ``images``; default the main one.
        **style
            To ``imshow`` (``vmin``, ``vmax``, ``cmap``: a colormap or its name).

        Returns
        -------
        matplotlib.axes.Axes
            ``ax``, or the new figure's.
        """
        key = which or self.kind.main_image
        if key not in self.images:
            raise PlanError(f"which={key!r}: this scan's images are {sorted(self.images)}")
        img = self.images[key]
        if not (0 <= strip < img.shape[0]):
            raise PlanError(f"strip={strip!r}: this scan has strips 0 to {img.shape[0] - 1}")
        return image(axes(ax), img[strip], self.box, "dR/R", f"{key}: strip {strip + 1}", **style)

    def _repr_png_(self) -> bytes:
        return save_png(self.main, self.extent, self.pitch, self.kind)

    def __repr__(self) -> str:
        shape = "x".join(str(v) for v in self.main.shape)
        return (
            f"ScanImages({self.kind.value}, {shape} (strips x ny x nx) at {self.pitch:g} mm, "
            f"{self.recorded} of {self.expected} recorded, baseline {self.baseline})"
        )

    def summary(self) -> dict:
        """The figures processed.json holds: counts, grid, largest dR/R per image.

        Returns
        -------
        dict
            ``kind``, ``expected``, ``recorded``, ``missing``, ``sessions``, ``baseline``,
            ``gaps``, ``extent_mm``, ``pitch_mm``, ``max_dR_R`` (per image; None: no
            value) and, where found, ``history`` (:meth:`History.as_dict`, by session).
        """
        return {
            "kind": self.kind.value,
            "expected": self.expected,
            "recorded": self.recorded,
            "missing": self.missing,
            "sessions": self.sessions,
            "baseline": self.baseline,
            "gaps": {str(k): v for k, v in self.gaps.items()},
            "extent_mm": list(self.extent),
            "pitch_mm": self.pitch,
            "max_dR_R": {k: _finite_max(v) for k, v in self.images.items()},
            **({"history": {str(k): h.as_dict() for k, h in self.history.items()}}
               if self.history else {}),
        }  # fmt: skip


def _finite_max(image) -> float | None:
    """The image's largest finite value (None: none), a plain JSON number."""
    v = np.asarray(image, dtype=float)
    v = v[np.isfinite(v)]
    return float(v.max()) if v.size else None


def process_scan(
    path,
    baseline: str = "global",
    cutoff_hz: float | None = 25.0,
    sigma: float | None = None,
    r_ref: float = 30.0,
    v_supply: float = 5.0,
    allow_gaps: bool = False,
) -> ScanImages:
    """The images of the scan recorded in ``path`` (see the module's docstring).

    A touch (line) whose samples lost frames (the sensor's sequence numbers jump) is
    refused, unless ``allow_gaps``.

    Parameters
    ----------
    path : str or path-like
        The scan directory (:class:`ScanRecord`).
    baseline : {"global", "per_touch", "history"}
        (:data:`BASELINES`) The level before the first touch ("global"), before each
        touch ("per_touch"), or the global one with the sensor's history, as the
        recording shows it, taken out of every peak ("history": its streaks; what it
        found is in ``history``, by session). Continuous scans: "global" only.
    cutoff_hz : float, Hz, optional
        Low-pass before each touch's peak; None: raw samples.
    sigma : float, pixels, optional
        The SI's optional Gaussian filter; None: none.
    r_ref : float, kOhm
        The divider's reference resistor.
    v_supply : float, V
        The divider's supply (the ADC's reference too).
    allow_gaps : bool
        Image a touch (line) that lost frames, listed in ``gaps``, rather than refuse
        the scan.

    Returns
    -------
    ScanImages

    Examples
    --------
    A plate that stretches every strip by 1 % wherever the finger presses it:

    >>> import numpy as np, pathlib, tempfile, rig
    >>> def field(x, y, depth):
    ...     return 0.01 * (np.asarray(depth)[:, None] > 0) * np.ones((1, 3))
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "scan"
    >>> with rig.VirtualController(speedup=20, sensor=rig.VirtualSensor(field),
    ...                            start=(0, 0, 1)) as board:  # 20x: a loaded host's jitter
    ...     _ = rig.run_scan(rig.DiscretePlan(nx=3, ny=1, period=0.0), out, board.port,
    ...                      board.sensor.port)
    >>> images = rig.process_scan(out)
    >>> images.recorded, images.main.shape
    (3, (3, 1, 3))
    >>> bool(np.all(np.abs(images.main - 0.164) < 0.01))  # 14 x 1 %, and the overshoot
    True
    """
    check_circuit(r_ref, v_supply)
    rec = ScanRecord(path)
    plan = rec.plan
    rec.kind.check_events(rec, plan)
    volts = _Volts(rec.samples["adc"], v_supply)
    rate = rec.rate_hz
    check_options(rec.kind, baseline, cutoff_hz, sigma, rate)

    def r0(s: int) -> np.ndarray:
        a, b = rec.baseline(s)
        if b - a < 2:
            raise RecordError(f"session {s}: the baseline holds {b - a} samples")
        return resistance(volts[a:b], r_ref, v_supply).mean(axis=0)

    options = {"baseline": baseline, "cutoff_hz": cutoff_hz, "r_ref": r_ref, "v_supply": v_supply}
    made = rec.kind.image(rec, volts, r0, options)
    images, n, done, gaps = made.images, made.expected, made.done, made.gaps
    gaps = {i: g for i, g in sorted(gaps.items()) if g}
    if gaps and not allow_gaps:
        unit = rec.kind.unit
        first = ", ".join(f"{i} ({g} frames)" for i, g in list(gaps.items())[:3])
        raise RecordError(
            f"{str(rec.path)!r}: {len(gaps)} {unit} lost sensor frames while recorded ({first}"
            f"{', ...' if len(gaps) > 3 else ''}): their peaks may be wrong; process with "
            "allow_gaps=True (--allow-gaps) to image them, flagged"
        )
    if sigma is not None:
        images = {k: smooth(v, sigma) for k, v in images.items()}
    return ScanImages(
        kind=rec.kind,
        images=images,
        extent=plan.grid.extent,
        pitch=plan.pitch,
        expected=n,
        recorded=len(done),
        missing=sorted(set(range(n)) - done),
        baseline=baseline,
        sessions=len(made.sessions),
        gaps=gaps,
        history=made.history,
    )


@dataclass
class Imaged:
    """What a kind's imager makes of a recording (:meth:`rig.ScanKind.image`).

    Parameters
    ----------
    images : dict of str to ndarray of shape (strips, ny, nx)
        dR/R images by name (the kind's :attr:`~rig.ScanKind.images`).
    expected : int
        The items (touches, lines) the plan has.
    done : set of int
        The items recorded completely.
    sessions : set of int
        The sessions they were recorded in.
    gaps : dict of int to int
        Frames lost while an item was recorded, by item (zeros allowed).
    history : dict
        The sensor's history found, by session (a history baseline only).

    Examples
    --------
    >>> import numpy as np, rig
    >>> made = rig.Imaged({"touch": np.zeros((1, 1, 2))}, expected=2, done={0, 1},
    ...                   sessions={1}, gaps={0: 0, 1: 0})
    >>> sorted(made.images), made.expected - len(made.done)
    (['touch'], 0)
    """

    images: dict
    expected: int
    done: set
    sessions: set
    gaps: dict
    history: dict = field(default_factory=dict)


def _touch_images(rec: ScanRecord, volts, r0, options: dict) -> Imaged:
    """A discrete scan's image: each touch's peak dR/R, a pixel each."""
    plan, rate, baseline = rec.plan, rec.rate_hz, options["baseline"]
    r_ref, v_supply = options["r_ref"], options["v_supply"]
    touches = rec.touches()
    n = plan.nx * plan.ny
    if not touches:
        raise RecordError(f"{str(rec.path)!r} holds no complete touch")
    values = np.full((n, rec.strips), np.nan)
    history: dict = {}
    # Samples before the finger reaches the plate (descending the clearance).
    before = int(0.8 * rate * plan.clearance / (plan.feed / 60.0))
    for s in sorted({t.session for t in touches}):
        group = [t for t in touches if t.session == s]
        segs = [(t.start, t.stop) for t in group]
        if min(b - a for a, b in segs) < 2:
            raise RecordError(f"session {s}: a touch holds fewer than 2 samples")
        window = max(1, min(before, min(b - a for a, b in segs) // 4))
        kw = {"global_baseline": r0(s)} if baseline != "per_touch" else {}
        if baseline == "per_touch":
            kw["baseline_samples"] = window
        peaks = touch_peaks(
            volts,
            segs,
            baseline="per_touch" if baseline == "per_touch" else "global",
            cutoff_hz=options["cutoff_hz"],
            rate_hz=rate,
            r_ref=r_ref,
            v_supply=v_supply,
            **kw,
        )
        if baseline == "history":
            found = touch_history(
                volts, segs, window, kw["global_baseline"], rate, options["cutoff_hz"], r_ref,
                v_supply,
            )  # fmt: skip
            peaks -= found.removed
            history[s] = found
        values[[t.index for t in group]] = peaks
    ix = np.arange(n) % plan.nx
    iy = np.arange(n) // plan.nx
    return Imaged(
        images={"touch": assemble(values, ix, iy, plan.nx, plan.ny)},
        expected=n,
        done={t.index for t in touches},
        sessions={t.session for t in touches},
        gaps={t.index: _lost(rec, t.start, t.stop) for t in touches},
        history=history,
    )


def _line_images(rec: ScanRecord, volts, r0, options: dict) -> Imaged:
    """A continuous scan's images: each line's forward and backward sweep."""
    plan = rec.plan
    sweeps = rec.sweeps()
    if not sweeps:
        raise RecordError(f"{str(rec.path)!r} holds no complete line")
    n, nx = plan.grid.ny, plan.grid.nx
    fwd = np.full((rec.strips, n, nx), np.nan)
    back = np.full_like(fwd, np.nan)
    for s in sorted({v[0] for v in sweeps.values()}):
        lines = [i for i, v in sweeps.items() if v[0] == s]
        f, b = continuous_images(
            volts, [sweeps[i][1:] for i in lines], nx, r0(s), options["r_ref"], options["v_supply"]
        )
        fwd[:, lines], back[:, lines] = f, b
    return Imaged(
        images={"forward": fwd, "backward": back},
        expected=n,
        done=set(sweeps),
        sessions={v[0] for v in sweeps.values()},
        gaps={i: _lost(rec, v[1], v[4]) for i, v in sweeps.items()},
    )


ScanKind.DISCRETE.imager = _touch_images  # (an instance attribute: called unbound)
ScanKind.CONTINUOUS.imager = _line_images


def _lost(rec: ScanRecord, a: int, b: int) -> int:
    """Frames the sensor sent but the recording lacks between samples a and b.

    Its sequence numbers jump there.
    """
    if b - a < 2:
        return 0
    step = np.diff(rec.samples["seq"][a:b].astype(np.int64)) % (1 << 32)  # seq wraps
    return int((step - 1).sum())


def check_options(
    kind: ScanKind, baseline: str, cutoff_hz: float | None, sigma: float | None, rate_hz: float
) -> None:
    """Processing options for a scan of ``kind``.

    The baseline (continuous scans have only a global one), the low-pass cutoff (Hz, below
    Nyquist), the Gaussian's sigma (px, > 0).
    """
    if baseline not in BASELINES:
        raise PlanError(f"baseline={baseline!r} must be one of {', '.join(map(repr, BASELINES))}")
    k = ScanKind.parse(kind, "kind")
    if baseline not in k.baselines:
        if len(k.baselines) == 1:
            only = f"a {k.baselines[0]} baseline (baseline={k.baselines[0]!r})"
        else:
            only = "baseline=" + " or ".join(map(repr, k.baselines))
        raise PlanError(f"{k.name} scans use {only}")
    if cutoff_hz is not None:
        check_cutoff(cutoff_hz, rate_hz)
    if sigma is not None and not (math.isfinite(sigma) and 0 < sigma <= MAX_SIGMA):
        raise PlanError(f"sigma={sigma!r} px must be > 0 and at most {MAX_SIGMA:g} px")


#: px: the widest Gaussian filter (an image is tens of pixels; 1e300 was numpy's "Maximum
#: allowed size exceeded")
MAX_SIGMA = 100.0


def check_circuit(r_ref, v_supply) -> None:
    """The divider's reference resistor (kOhm) and supply (V): finite numbers > 0.

    (0 or NaN made every pixel NaN, returned as an image.)
    """
    for name, v, unit in (("r_ref", r_ref, "kOhm"), ("v_supply", v_supply, "V")):
        ok = isinstance(v, numbers.Real) and not isinstance(v, bool | np.bool_)
        ok = ok and math.isfinite(v)
        if not (ok and v > 0):
            raise PlanError(f"{name}={v!r} {unit} must be a finite number > 0")


def save_png(
    image: np.ndarray, extent, pitch: float, title: str, label: str = "dR/R", unit: str = "mm"
) -> bytes:
    r"""PNG bytes.

    One panel per strip on one colour scale (strips compared: noise on a quiet strip must
    not look as bright as a dot on another), untouched pixels drawn as missing (grey), axes
    in mm (y up). No pyplot: the session's backend is kept.

    Parameters
    ----------
    image : ndarray of shape (strips, ny, nx)
        NaN: untouched.
    extent : (float, float, float, float), mm
        (x0, x1, y0, y1) of the pixel centres.
    pitch : float, mm
    title : str
        Each panel's, before ": strip k".
    label : str
        The colour bar's.
    unit : str
        The axes'.

    Returns
    -------
    bytes
        The PNG (150 dpi).

    Examples
    --------
    >>> import numpy as np, rig
    >>> png = rig.save_png(np.random.default_rng(0).random((3, 2, 4)), (0.0, 1.5, 0.0, 0.5),
    ...                    0.5, "touch")
    >>> png[:4]
    b'\x89PNG'
    """
    import matplotlib
    from matplotlib.figure import Figure

    img = np.asarray(image, dtype=float)
    x0, x1, y0, y1 = extent
    box = (x0 - pitch / 2, x1 + pitch / 2, y0 - pitch / 2, y1 + pitch / 2)
    n = img.shape[0]
    width = max(3.0, (x1 - x0 + pitch) / max(y1 - y0 + pitch, 1e-9) * 2.2)
    fig = Figure(figsize=(min(width + 1.5, 10.0), 2.4 * n), layout="constrained")
    axes = fig.subplots(n, 1, squeeze=False)
    finite = img[np.isfinite(img)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.8")
    for k, ax in enumerate(axes[:, 0]):
        im = ax.imshow(
            np.ma.masked_invalid(img[k]),
            origin="lower",
            extent=box,
            cmap=cmap,
            aspect="equal",
            vmin=lo,
            vmax=hi if hi > lo else lo + 1e-12,
        )
        ax.set_title(f"{title}: strip {k + 1}", fontsize=9)
        ax.set_xlabel(f"x ({unit})")
        ax.set_ylabel(f"y ({unit})")
    fig.colorbar(im, ax=axes[:, 0].tolist(), label=f"{label} (all strips)", shrink=0.9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=150, metadata={"Software": None})
    return buf.getvalue()


def write_images(images: ScanImages, out: Path) -> list[str]:
    """``images.npz`` and one PNG per image into ``out`` (each written atomically).

    Parameters
    ----------
    images : ScanImages
    out : str or path-like
        An existing directory.

    Returns
    -------
    list of str
        The files written: ``images.npz``, then ``<name>.png`` per image.

    Examples
    --------
    >>> import numpy as np, pathlib, tempfile, rig
    >>> img = rig.ScanImages(rig.ScanKind.DISCRETE, {"touch": np.zeros((3, 2, 4))},
    ...                      extent=(0.0, 1.5, 0.0, 0.5), pitch=0.5, expected=8, recorded=8)
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> [pathlib.Path(f).name for f in rig.write_images(img, out)]
    ['images.npz', 'touch.png']
    """
    out = Path(out)
    written = []
    buf = io.BytesIO()
    np.savez(buf, **images.images, extent=np.array(images.extent), pitch=images.pitch)
    for name, data in [("images.npz", buf.getvalue())] + [
        (f"{k}.png", save_png(v, images.extent, images.pitch, k)) for k, v in images.images.items()
    ]:
        written.append(str(atomic_write(out / name, data)))
    return written
