"""The SI's reference scenes, solved by every method: the demo's content."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

import strainmodel as sm

from ._cad import Finger, build
from ._design import default_design
from ._section import section, solver_kwargs

__all__ = ["Check", "cad_checks", "si_checks"]

METHODS = ("closed_form", "exact", "si_model", "grid")
BASELINE = "grid"  #: the slow baseline (a quarter to half a second a scene)


@dataclass(frozen=True)
class Check:
    """One reference value of the SI and what each method gives for it."""

    name: str
    expected: float  # the SI's value (strain, dimensionless; or mm for peaks, R^2 for fits)
    unit: str
    results: dict  # method -> {"value", "error_bound", "seconds"} or {"refused": reason}

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "expected": self.expected,
            "unit": self.unit,
            "results": self.results,
        }


def _notch(b):
    return sm.notch_profile(b), {"clamps": (0.0, b), "gauge": b}


def _run(fn) -> dict:
    t = time.perf_counter()
    try:
        r = fn()
    except sm.MethodNotApplicable as err:
        return {"refused": err.reason}
    return {
        "value": float(r.strain),
        "error_bound": float(r.error_bound),
        "seconds": time.perf_counter() - t,
    }


def si_checks(baseline_scenes: int | None = None) -> list[Check]:
    """Solve the SI's scenes (Modeling section) by every method and return the checks.

    ``baseline_scenes``: run the slow grid baseline on that many scenes only (the
    first ones; None: on all).

    Parameters
    ----------
    baseline_scenes : int, optional
        How many scenes (the first ones) the grid baseline runs on; None: all.

    Returns
    -------
    list of Check
        One per reference value: the SI's value and each method's result (or refusal).

    Examples
    --------
    >>> import fingerdesign as fd
    >>> checks = fd.si_checks(baseline_scenes=0)
    >>> len(checks), checks[0].name, checks[0].expected
    (7, 'triangle h=1, b=3h, x1=h/2 (eq. 13/16)', 0.08554)
    >>> round(checks[0].results["closed_form"]["value"], 5)  # the SI's eq. 13/16
    0.08554
    """
    out = []

    def methods():  # for the next scene, the len(out)-th
        if baseline_scenes is not None and len(out) >= baseline_scenes:
            return tuple(m for m in METHODS if m != BASELINE)
        return METHODS

    finger, kw = _notch(3.0)
    tri = sm.Plate([(sm.Triangle(1.0, 1.0), 0.5)])
    out.append(
        Check(
            "triangle h=1, b=3h, x1=h/2 (eq. 13/16)",
            0.08554,
            "strain",
            {m: _run(lambda m=m: sm.solve(finger, tri, **kw, method=m)) for m in methods()},
        )
    )
    finger, kw = _notch(5.0)
    for x1, value in ((0.35, 0.00349), (1.0, 0.06367), (2.0, 0.04117)):
        plate = sm.Plate([(sm.Semicircle(0.7), x1)])
        out.append(
            Check(
                f"semicircle r=0.7, b=5, x1={x1:g} (eq. 22-32)",
                value,
                "strain",
                {
                    m: _run(lambda m=m, p=plate: sm.solve(finger, p, **kw, method=m))
                    for m in methods()
                },
            )
        )
    rect = sm.Plate([(sm.Rectangle(1.0, 0.7), 0.0)])
    x1 = 2.5  # right edge from the left corner
    L = 1.0 + np.hypot(0.7, x1 - 1.0) + np.hypot(0.7, 5.0 - x1)
    out.append(
        Check(
            "rectangle w=1, h=0.7, b=5, x1=2.5 (eq. 33-34)",
            float((L - 5.0) / 5.0),
            "strain",
            {
                m: _run(lambda m=m: sm.solve(finger, rect, -(x1 - 0.5), **kw, method=m))
                for m in methods()
            },
        )
    )
    # Peaks of the semicircle sweep at x1 = r from each edge.
    x = np.linspace(0.0, 5.0, 2001)
    t = time.perf_counter()
    sw = sm.sweep(finger, sm.Plate([(sm.Semicircle(0.7), 0.0)]), -x, **kw)
    s = sw.strain
    peaks = x[1:-1][(s[1:-1] > s[:-2]) & (s[1:-1] >= s[2:])]
    out.append(
        Check(
            "semicircle peak nearest the left edge (x1 = r)",
            0.7,
            "mm",
            {
                "auto": {
                    "value": float(peaks[0]),
                    "error_bound": float(x[1] - x[0]),
                    "seconds": time.perf_counter() - t,
                }
            },
        )
    )
    # Depth of contact: quadratic peak strain in y_max (Figures S11, S12).
    finger, kw = _notch(1.6)
    plate = sm.Plate([(sm.Semicircle(0.7), 0.0)])
    y = np.arange(1, 8) / 10
    xs = np.linspace(0.0, 1.6, 801)
    t = time.perf_counter()
    peak = np.array([sm.sweep(finger, plate, -xs, **kw, min_lift=0.7 - v).strain.max() for v in y])
    fit = np.polyval(np.polyfit(y, peak, 2), y)
    r2 = 1 - np.sum((peak - fit) ** 2) / np.sum((peak - peak.mean()) ** 2)
    out.append(
        Check(
            "fixed offset r=0.7, b=1.6: quadratic fit of peak strain vs y_max, R^2",
            0.9999,
            "R^2",
            {"auto": {"value": float(r2), "error_bound": 1e-4, "seconds": time.perf_counter() - t}},
        )
    )
    return out


def cad_checks(finger=None) -> list[Check]:
    """Build the SI's 5 mm groove finger as a solid, section it and solve on the section.

    The strain predicted from the CAD section must equal the closed form on the
    ideal notch (the finger's rounded edges and clamps change no elongation).
    ``finger``: the default design already built (its build is then not timed again).
    """
    t = time.perf_counter()
    timed = "build_and_section_seconds" if finger is None else "section_seconds"
    finger = build(default_design()) if finger is None else finger
    if finger.cached:  # cut by OCCT here, not read from the section cache: this checks it
        finger = Finger(finger.design, finger.solids)
    prof = section(finger, 0.0, tolerance=1e-4)
    cad_s = time.perf_counter() - t
    kw = solver_kwargs(finger, prof)
    out = []
    for x1 in (0.35, 1.0, 2.0):
        closed = sm.solve(
            sm.notch_profile(5.0),
            sm.Plate([(sm.Semicircle(0.7), x1)]),
            clamps=(0.0, 5.0),
            gauge=5.0,
            method="closed_form",
        ).strain
        plate = sm.Plate([(sm.Semicircle(0.7), -2.5 + x1)])
        # exact, not auto: auto would take the closed form here too (the section is the notch)
        res = _run(lambda plate=plate: sm.solve(prof, plate, method="exact", **kw))
        res[timed] = cad_s
        out.append(
            Check(
                f"CAD groove5 section, semicircle r=0.7 at x1={x1:g}",
                float(closed),
                "strain",
                {"exact on the CAD section": res},
            )
        )
    return out
