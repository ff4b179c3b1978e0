"""Whether a fit's error bars can be believed: its coverage over twins drawn at random.

A fit reports each parameter it recovers with one standard deviation. Those are honest
when, over many worlds whose true parameters are known, the truth lies within one sigma
of the reported value about 68 % of the time and within two about 95 %. The virtual
rig's twins (:class:`Twin`) are such worlds: :func:`fit_coverage` draws ``twins`` of
them at random (plate offset and rotation, contact zero, compliance, each dot's height,
each strip's gauge factor), scans each through the virtual rig, fits it, and counts.

A parameter the fit reports as not constrained (or entangled with others) makes no claim
and is counted apart. The sensor is ``"ideal"`` (noise and ADC steps only) or
``"history"``: each twin's sensor history drawn at random too (:func:`draw_sensor`:
overshoot, residual, streaking, conditioning). The gauge factors are counted only with
the ideal sensor: with a history what the fit calls the gauge factor is an effective one
(the peak's gain included), which the twin does not define.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._cad import cached_build
from ._design import Design
from ._errors import DesignError
from ._records import braille_plate
from ._rigrun import compare_scan, plan_for
from ._world import Twin, strain_field, virtual_rig

__all__ = ["Coverage", "fit_coverage"]

SENSORS = ("ideal", "history")


@dataclass
class Coverage:
    """What :func:`fit_coverage` found: per parameter kind, the truth's distance in sigmas.

    ``z``: kind -> the (value - truth) / sigma of every constrained parameter of that kind
    over the twins; ``unconstrained``: kind -> how many made no claim.

    Parameters
    ----------
    twins : int
        Worlds drawn.
    sensor : str
        ``"ideal"`` or ``"history"``.
    z : dict of str to list of float
        Kind -> (value - truth) / sigma of each constrained parameter.
    unconstrained : dict of str to int
        Kind -> how many made no claim.
    correlations : list of float
        Each twin's fitted correlation.
    seconds : list of float, s
        Each twin's fit.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> cov = fd.Coverage(twins=2, sensor="ideal", z={"plate offset": [0.5, -1.5, 0.2, 2.5]})
    >>> cov.within(1.0), cov.within(2.0), round(cov.tolerance(0.683), 2)
    (0.5, 0.75, 0.7)
    """

    twins: int
    sensor: str
    z: dict = field(default_factory=dict)
    unconstrained: dict = field(default_factory=dict)
    correlations: list = field(default_factory=list)  #: each twin's fitted correlation
    seconds: list = field(default_factory=list)  #: each twin's fit, s

    @property
    def all_z(self) -> np.ndarray:
        """Every kind's (value - truth) / sigma in one array, kind after kind."""
        return np.concatenate([np.asarray(v, dtype=float) for v in self.z.values()] or [[]])

    def within(self, k: float, kind: str | None = None) -> float:
        """The share of constrained parameters (of ``kind``, else all) within ``k`` sigma.

        Parameters
        ----------
        k : float
            Sigmas.
        kind : str, optional
            A parameter kind (``"plate offset"``, ...); None: all.

        Returns
        -------
        float
            0..1; NaN where none was counted.
        """
        z = self.all_z if kind is None else np.asarray(self.z.get(kind, []), dtype=float)
        return float(np.mean(np.abs(z) <= k)) if z.size else math.nan

    def tolerance(self, p: float, kind: str | None = None, sigmas: float = 3.0) -> float:
        """How far from ``p`` the share may fall by chance alone (``sigmas`` binomial sd).

        Over the values counted, each taken as independent: one twin's values share its
        scan, so the true spread is somewhat wider.

        Parameters
        ----------
        p : float
            The share expected (0.683 within one sigma, 0.954 within two).
        kind : str, optional
            A parameter kind; None: all.
        sigmas : float
            Binomial standard deviations.

        Returns
        -------
        float
        """
        z = self.all_z if kind is None else np.asarray(self.z.get(kind, []), dtype=float)
        return sigmas * math.sqrt(p * (1 - p) / max(z.size, 1))

    def summary(self) -> dict:
        """What it found, as a dict for a report: the shares within one and two sigma.

        Returns
        -------
        dict
            ``twins``, ``sensor``, ``within_1_sigma``, ``within_2_sigma`` (all kinds),
            ``fit_seconds_median`` (None without fits) and ``per_kind``: kind -> ``n``, the
            two shares and how many were ``unconstrained``.
        """
        kinds = {k: len(v) for k, v in self.z.items()}
        return {
            "twins": self.twins,
            "sensor": self.sensor,
            "within_1_sigma": round(self.within(1.0), 3),
            "within_2_sigma": round(self.within(2.0), 3),
            "fit_seconds_median": (
                round(float(np.median(self.seconds)), 2) if self.seconds else None
            ),
            "per_kind": {
                k: {
                    "n": n,
                    "within_1_sigma": round(self.within(1.0, k), 3),
                    "within_2_sigma": round(self.within(2.0, k), 3),
                    "unconstrained": self.unconstrained.get(k, 0),
                }
                for k, n in kinds.items()
            },
        }


def draw_twin(rng: np.random.Generator, strips: int) -> Twin:
    """A twin with its hidden parameters drawn at random (ranges a hand-set rig has)."""
    return Twin(
        plate_offset=(float(rng.uniform(-0.4, 0.4)), float(rng.uniform(-0.4, 0.4))),
        plate_rotation=float(rng.uniform(-1.0, 1.0)),
        contact_zero=float(rng.uniform(0.0, 0.08)),
        compliance=float(rng.uniform(0.0, 0.2)),
        gauge_factors=tuple(float(g) for g in rng.uniform(0.9, 1.1, strips)),
        seed=int(rng.integers(1 << 31)),
    )


def draw_sensor(rng: np.random.Generator, gauge_factor, seed: int):
    """A virtual sensor with its history drawn at random about the defaults.

    Overshoot 0.2-0.5, residual 0.05-0.25, relaxation 0.2-0.8 s, streaking 0-0.2 per s
    decaying over 10-40 s, conditioning 0-0.2 over 0.01-0.1 strain s.
    """
    import rig

    return rig.SensorModel(
        gauge_factor=gauge_factor,
        overshoot=float(rng.uniform(0.2, 0.5)),
        residual=float(rng.uniform(0.05, 0.25)),
        relax_s=float(rng.uniform(0.2, 0.8)),
        streak=float(rng.uniform(0.0, 0.2)),
        streak_s=float(rng.uniform(10.0, 40.0)),
        mullins=float(rng.uniform(0.0, 0.2)),
        mullins_exposure=float(rng.uniform(0.01, 0.1)),
        seed=seed,
    )


def fit_coverage(
    design: Design, twins: int = 24, sensor: str = "ideal", seed: int = 0, finger=None
) -> Coverage:
    """Draw ``twins`` worlds, scan each with the virtual rig, fit it, and count.

    ``design``'s scan (its window, touch depth) over its braille; ``sensor``: "ideal" (the
    sensor's noise and steps only) or "history" (a history drawn at random for each twin:
    :func:`draw_sensor`). Each scan is compared as ``compare`` does (the history baseline).
    A twin's scan and fit take a few seconds on the demo's window.

    Parameters
    ----------
    design : Design
    twins : int
        1 to 10000.
    sensor : {"ideal", "history"}
    seed : int
        Of the twins' and the sensors' draws.
    finger : Finger, optional
        Default: the design's (:func:`cached_build`).

    Returns
    -------
    Coverage

    Examples
    --------
    >>> import fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 4, "ny": 2})
    >>> cov = fd.fit_coverage(d, twins=1)
    >>> cov.twins, cov.sensor, len(cov.correlations)
    (1, 'ideal', 1)
    """
    import rig

    if isinstance(twins, bool) or not (isinstance(twins, int) and 1 <= twins <= 10_000):
        raise DesignError(f"twins={twins!r} must be a whole number of worlds, 1 to 10000")
    if sensor not in SENSORS:
        raise DesignError(f"sensor={sensor!r} must be one of {', '.join(SENSORS)}")
    finger = cached_build(design) if finger is None else finger
    rng = np.random.default_rng(seed)
    nominal = braille_plate(design)
    out = Coverage(twins, sensor)

    def count(kind: str, fitted, truth: float) -> None:
        if not fitted.constrained or not np.isfinite(fitted.sigma) or fitted.sigma <= 0:
            out.unconstrained[kind] = out.unconstrained.get(kind, 0) + 1
            return
        out.z.setdefault(kind, []).append((fitted.value - truth) / fitted.sigma)

    setup = rig.RigSetup()
    with tempfile.TemporaryDirectory() as tmp:
        for n in range(twins):
            twin = draw_twin(rng, design.membrane.strips)
            gf = twin.strip_gauge_factors(design)
            model = (
                rig.SensorModel(gauge_factor=gf).without_history()
                if sensor == "ideal"
                else draw_sensor(rng, gf, n)
            )
            where = Path(tmp) / f"twin{n}"
            field_ = strain_field(design, finger, twin=twin)
            with virtual_rig(design, field_, model=model) as sim:
                rig.run_scan(plan_for(design, setup), where, sim.port, sim.sensor.port, setup)
            fit = compare_scan(where, design, finger=finger)[1].fit
            out.correlations.append(fit.correlation)
            out.seconds.append(fit.seconds)
            for got, true in zip(fit.plate_offset, twin.plate_offset, strict=True):
                count("plate offset", got, true)
            count("plate rotation", fit.plate_rotation, twin.plate_rotation)
            count("contact zero", fit.contact_zero, twin.contact_zero)
            count("compliance", fit.compliance, twin.compliance)
            heights = twin.heights(np.array([c.height for c in nominal.caps]))
            for h, xy in zip(fit.dot_heights, fit.dots, strict=True):
                k = int(np.argmin(np.hypot(*(nominal.dots - xy).T)))
                count("dot height", h, float(heights[k]))
            if sensor == "ideal":
                for got, true in zip(fit.gauge_factor, gf, strict=True):
                    if got.value != 0.0:  # (a strip the window does not reach: no claim)
                        count("gauge factor", got, true)
    return out
