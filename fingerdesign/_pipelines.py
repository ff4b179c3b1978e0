"""The commands' pipelines, for the command line and for scripts alike.

Each one runs a whole job and returns what it made; none prints. Long work reports
through ``progress(stage, done, total)`` (``stage``: "scan image rows", "virtual scan
touches"), which the command line turns into progress bars.

* :func:`predict_report`: a design's prediction and its HTML report;
* :func:`demo`: the SI's scenes by every method, the default finger built, exported
  and predicted, and a scan of it on the virtual rig compared with the prediction;
* :func:`compare_report`: a recorded scan (or a DAQ file) against the prediction.
"""

from __future__ import annotations

import os
from contextlib import nullcontext
from dataclasses import replace
from pathlib import Path

from ._cad import Finger, build
from ._demo import cad_checks, si_checks
from ._design import Design, default_design, design_table
from ._fit import fit_workers

__all__ = ["DEMO_BASELINE_SCENES", "compare_report", "demo", "demo_scan", "predict_report"]

DEMO_BASELINE_SCENES = 1  #: the demo runs the grid baseline on this many SI scenes
#: processes the fits of the commands use (a fit's Jacobian columns in parallel)
WORKERS = max(1, min(2, os.cpu_count() or 1))


def _stage(progress, stage: str):
    """``progress`` for one stage as the library's (done, total) callbacks take it."""
    if progress is None:
        return None
    return lambda done, total: progress(stage, done, total)


def predict_report(
    design: Design,
    out_html,
    finger: Finger | None = None,
    timings: bool = False,
    measured: dict | None = None,
    protect=(),
    progress=None,
    plate: dict | None = None,
    prediction=None,
) -> dict:
    """Predict ``design`` and write its report to ``out_html``.

    Written atomically, never over anything in ``protect``; returns a summary of what it
    found. ``plate``: a plate record to image instead of the design's braille
    (:func:`printed_plate`); ``prediction``: the design's :class:`Prediction` over that
    plate if already made (it is then not made again).

    Examples
    --------
    >>> import pathlib, tempfile, fingerdesign as fd
    >>> d = fd.load_design("examples/quickscan.toml").with_(scan={"nx": 4, "ny": 2})
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "report.html"
    >>> summary = fd.predict_report(d, out)
    >>> out.exists(), summary["ghosts"][:7]
    (True, '2 peaks')
    """
    import export

    from ._predict import predict
    from ._report import render_report

    pred = prediction or predict(
        design, finger=finger, progress=_stage(progress, "scan image rows"), plate=plate
    )
    page = render_report(pred, timings=timings, measured=measured)
    export.atomic_write(Path(out_html), page.encode("utf-8"), protect=protect)
    return {
        "report": str(out_html),
        "ghosts": pred.ghosts.note,
        "peak_strain": float(pred.curve.strain.max()),
        "depth_r_squared": pred.depth.r_squared,
        "best_groove_width_mm": pred.best_width,
    }


def demo_window(design: Design) -> Design:
    """The demo's scan: a 12 x 6 window of the default plate, touches back to back."""
    from ._predict import default_plate_origin

    return replace(
        design,
        scan=replace(
            design.scan,
            origin=(8.0, 5.0),
            nx=12,
            ny=6,
            plate_origin=default_plate_origin(design),
            period=0.0,  # the virtual sensor relaxes in 0.4 s: no need for the SI's 14 s
        ),
    )


def demo_scan(
    design: Design, finger: Finger, out, progress=None, meanwhile=None, workers=WORKERS
) -> dict:
    """The virtual rig scans :func:`demo_window` of ``design`` into ``out``.

    Afresh (a scan already there is discarded), over a twin of the world; processed and
    compared (``workers``: the fit's, see :func:`fit_scan`; a number of them start with
    the scan, idle until it ends). ``meanwhile``: work (a function of nothing) for this
    thread while the scan runs in another, which mostly waits on simulated motion; what
    it returns is the result's ``"meanwhile"``.
    """
    from concurrent.futures import ThreadPoolExecutor

    import rig

    from ._rigrun import compare_scan, scan_design
    from ._world import Twin, strain_field

    out = Path(out)
    window = demo_window(design)
    rig.discard_scan(out)
    field = strain_field(window, finger, twin=Twin())  # what a real world hides
    own = isinstance(workers, int) and workers > 1
    with fit_workers(workers) if own else nullcontext(workers) as fitting:
        with ThreadPoolExecutor(1, thread_name_prefix="virtual-scan") as scanner:
            scanning = scanner.submit(
                scan_design,
                window,
                out,
                field=field,
                progress=_stage(progress, "virtual scan touches"),
            )
            other = meanwhile() if meanwhile is not None else None
            summary = scanning.result()
        images, cmp_ = compare_scan(out, window, finger=finger, workers=fitting)
    files = rig.write_images(images, out)
    return {
        "scan": summary,
        "images": images,
        "comparison": cmp_,
        "files": files,
        "meanwhile": other,
    }


def demo(out, progress=None) -> dict:
    """The demo's whole job into the directory ``out``.

    The checks (``Check`` objects), the files written, the prediction's summary, the scan's
    and its comparison. The finger is exported and predicted while the virtual rig scans;
    the fit's processes start first, while the finger is built.

    Examples
    --------
    The README's first command as a function (a quarter of a minute: the SI's checks, a
    finger built and exported, its report, a virtual scan compared); the suite runs it
    through the command line.

    >>> import pathlib, tempfile, fingerdesign as fd
    >>> result = fd.demo(pathlib.Path(tempfile.mkdtemp()))  # doctest: +SKIP
    >>> result["comparison"].fit.correlation > 0.99  # doctest: +SKIP
    True
    """
    import export

    from ._predict import predict

    out = Path(out)
    export.check_options(0.01, "stl,3mf,step", out)
    design = default_design()
    finger = build(design)
    checks = si_checks(baseline_scenes=DEMO_BASELINE_SCENES) + cad_checks(finger)

    def export_and_predict():
        manifest = export.export_parts(
            finger.solids,
            out,
            tolerance=0.01,
            name=design.name,
            design=design_table(design),
            turns=finger.print_turns,
        )
        return manifest, predict(
            design, finger=finger, progress=_stage(progress, "scan image rows")
        )

    scan = demo_scan(design, finger, out / "scan", progress, meanwhile=export_and_predict)
    manifest, prediction = scan["meanwhile"]
    measured = {
        "images": scan["images"],
        "comparison": scan["comparison"],
        "source": "the virtual rig's scan (demo window)",
    }
    summary = predict_report(
        design, out / "report.html", finger, measured=measured, prediction=prediction
    )
    files = sorted(
        str(out / e["file"]) for rec in manifest["parts"].values() for e in rec["files"].values()
    )
    files += sorted(str(out / e["file"]) for e in manifest["files"].values())
    files.append(str(out / f"{design.name}.manifest.json"))
    files += scan["files"]
    return {
        "checks": checks,
        "design": design,
        "files": files,
        "prediction": summary,
        "scan": scan["scan"],
        "comparison": scan["comparison"],
    }


def compare_report(
    source,
    design: Design,
    out_html,
    layout=None,
    baseline: str = "global",
    allow_gaps: bool = False,
    text: str | None = None,
    plate_origin=None,
    progress=None,
    plate: dict | None = None,
):
    """Process a recorded scan and compare it with ``design``'s prediction.

    A scan directory (over the plate its header records), or with a ``layout`` a DAQ
    file (over ``text`` at ``plate_origin``, or a ``plate`` record); the report is written
    to ``out_html``. Returns (images, comparison, the prediction's summary).

    Examples
    --------
    >>> import pathlib, tempfile, fingerdesign as fd
    >>> d = fd.load_design("examples/quickscan.toml").with_(scan={"nx": 4, "ny": 2})
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> _ = fd.scan_design(d, tmp / "scan")
    >>> images, c, summary = fd.compare_report(tmp / "scan", d, tmp / "compare.html")
    >>> (tmp / "compare.html").exists(), images.recorded
    (True, 8)
    """
    import rig

    from ._predict import plate_record
    from ._rigrun import compare_daq, compare_scan, daq_design, scanned_plate

    finger = build(design)
    if layout is None:
        images, cmp_ = compare_scan(source, design, baseline, finger, allow_gaps, workers=WORKERS)
        scanned = scanned_plate(rig.read_header(source), design)
    else:  # the plate decided once, as compare_daq would: over the layout's grid
        scanned = plate or plate_record(daq_design(design, layout), text, plate_origin)
        images, cmp_ = compare_daq(
            source, design, layout, baseline, finger=finger, workers=WORKERS, plate=scanned
        )
    Path(out_html).parent.mkdir(parents=True, exist_ok=True)
    summary = predict_report(  # its prediction over the plate that was scanned
        design,
        out_html,
        finger,
        measured={"images": images, "comparison": cmp_, "source": str(source)},
        progress=progress,
        plate=scanned,
    )
    return images, cmp_, summary
