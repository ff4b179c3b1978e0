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

from contextlib import nullcontext
from dataclasses import replace
from pathlib import Path

from ._cad import Finger, cached_build
from ._demo import cad_checks, si_checks
from ._design import Design, default_design, design_table
from ._errors import FingerDesignError
from ._fit import default_workers, started
from ._predict import predict
from ._records import default_plate_origin, plate_record
from ._report import Draft, render_report
from ._rigrun import (
    _compare,
    compare_daq,
    compare_scan,
    daq_design,
    recorded_design,
    scan_design,
    scanned_plate,
    usable_baseline,
)
from ._world import Twin, strain_field

__all__ = [
    "DEMO_BASELINE_SCENES",
    "DemoStopped",
    "compare_report",
    "demo",
    "demo_scan",
    "predict_report",
    "process_recording",
    "write_json",
]

DEMO_BASELINE_SCENES = 1  #: the demo runs the grid baseline on this many SI scenes
SCAN_STAGE = "virtual scan touches"  #: the virtual scan's progress stage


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
    workers: int | None = None,
    scheduler: str | None = None,
) -> dict:
    """Predict ``design`` and write its report to ``out_html``.

    Written atomically, never over anything in ``protect``; returns a summary of what it
    found. ``plate``: a plate record to image instead of the design's braille
    (:func:`printed_plate`).

    Parameters
    ----------
    design : Design
    out_html : path-like
    finger : Finger, optional
        Default: the design's (:func:`cached_build`).
    timings : bool
        Show the methods' wall times.
    measured : dict, optional
        A compared scan (:func:`render_report`).
    protect : mapping or sequence of paths
    progress : callable, optional
        ``progress(stage, done, total)``.
    plate : dict, optional
    workers, scheduler : optional
        For the scan image, as :func:`predict` takes them.

    Returns
    -------
    dict
        ``report`` (its path), ``ghosts``, ``peak_strain``, ``depth_r_squared`` and
        ``best_groove_width_mm``.

    Examples
    --------
    >>> import pathlib, tempfile, fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 4, "ny": 2})
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "report.html"
    >>> summary = fd.predict_report(d, out)
    >>> out.exists(), summary["ghosts"][:7]
    (True, '2 peaks')
    """
    pred = predict(
        design,
        finger=finger,
        progress=_stage(progress, "scan image rows"),
        plate=plate,
        workers=workers,
        scheduler=scheduler,
    )
    page = render_report(pred, timings=timings, measured=measured)
    return _written(pred, page, out_html, protect)


def _written(pred, page: str, out_html, protect=()) -> dict:
    """The report ``page`` of ``pred`` written to ``out_html``; what it found."""
    import export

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


def demo_scan(design: Design, finger: Finger, out, progress=None, workers=None) -> dict:
    """The virtual rig scans :func:`demo_window` of ``design`` into ``out``.

    Afresh (a scan already there is discarded), over a twin of the world; processed and
    compared (``workers``: the fit's, see :func:`fit_scan`; default
    :func:`default_workers`).
    """
    workers = default_workers() if workers is None else workers
    out = Path(out)
    window, field = _demo_world(design, finger, out)
    summary = scan_design(window, out, field=field, progress=_stage(progress, SCAN_STAGE))
    return {"scan": summary, **_compared(out, window, finger, workers)}


def _demo_world(design: Design, finger: Finger, out: Path):
    """The demo's scan window and its virtual world's strain field; ``out`` emptied."""
    import rig

    window = demo_window(design)
    rig.discard_scan(out)
    return window, strain_field(window, finger, twin=Twin())  # what a real world hides


def _compared(out: Path, window: Design, finger: Finger, workers, helper=None) -> dict:
    """The scan in ``out`` processed, compared with ``window``'s prediction, its images drawn.

    The images are drawn while the fit runs: by the ``helper`` (:class:`_Helper`), else in
    a thread (the fit mostly waits on its workers).
    """
    from concurrent.futures import ThreadPoolExecutor

    import rig

    with (
        started(workers) as fitting,
        nullcontext(helper) if helper else ThreadPoolExecutor(1) as writer,
    ):
        # the twin's sensor streaks: taken out, as compare does
        images = rig.process_scan(out, baseline=usable_baseline("history", window.scan.kind))
        writing = writer.submit(rig.write_images, images, out)
        variant, plate = recorded_design(out, window)
        cmp_ = _compare(images, variant, plate, finger, str(out), workers=fitting)
        files = writing.result()
    return {"images": images, "comparison": cmp_, "files": files}


class _Helper:
    """A spawned process for the demo's work that needs no CAD, and its progress.

    Started first, it imports what it needs while the finger is built; then it takes
    the SI's checks, the virtual rig's scan and drawing its images, so that none shares
    this process's interpreter (a scan's host waits on the board's replies: work here
    would delay them and stretch the scan; drawing would slow the fit here). Its jobs'
    progress reaches ``progress`` as it comes.
    """

    def __init__(self, progress=None) -> None:
        import multiprocessing
        import threading
        from concurrent.futures import ProcessPoolExecutor

        ctx = multiprocessing.get_context("spawn")  # never forked: OCCT may be loaded
        self._news = ctx.SimpleQueue()
        self._pool = ProcessPoolExecutor(
            1, mp_context=ctx, initializer=_helper_start, initargs=(self._news,)
        )
        self._progress = progress
        self._closed = False
        self._pool.submit(int)  # its process starts now
        self._relay = threading.Thread(target=self._pass_on, name="helper-progress", daemon=True)
        self._relay.start()

    @property
    def pool(self):
        """Its executor (one process): e.g. a fit's workers (:func:`fit_scan`)."""
        return self._pool

    def submit(self, fn, *args, **kwargs):
        """``fn(*args, **kwargs)`` in the helper: a future of its result.

        A Ctrl-C stops the job (the scan stops as a scan does); between jobs the helper
        ignores it (the command says what stopped, in one line, not the helper's wait).
        """
        return self._pool.submit(_interruptible, fn, args, kwargs)

    def _pass_on(self) -> None:
        while (news := self._news.get()) is not None:
            if self._progress is not None:
                self._progress(*news)

    def close(self) -> None:
        """Wait for the job running (none is started after), then stop the helper (once)."""
        if self._closed:
            return
        self._closed = True
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._news.put(None)
        self._relay.join(timeout=5)


_NEWS = None  #: in the helper: where its jobs' progress goes


def _helper_start(news) -> None:
    """The helper's start: where its jobs' progress goes; Ctrl-C ignored between jobs.

    (The pool unpickling this imported its package, the scan's modules too, while the
    finger is built.)
    """
    import signal

    global _NEWS
    _NEWS = news
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _interruptible(fn, args, kwargs):
    """``fn(*args, **kwargs)`` with Ctrl-C raising KeyboardInterrupt while it runs."""
    import signal

    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        return fn(*args, **kwargs)
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _helper_scan(window: Design, out: str, field) -> dict:
    """The helper's job: the virtual rig scans ``window`` over ``field`` into ``out``."""

    def progress(done: int, total: int) -> None:
        _NEWS.put((SCAN_STAGE, done, total))

    return scan_design(window, Path(out), field=field, progress=progress)


class _Background:
    """``job()`` in a thread of this process once ``wait()`` has returned; its result.

    (A daemon: a demo stopped meanwhile does not wait for it at exit.)
    """

    def __init__(self, job, wait) -> None:
        import threading

        self._out: dict = {}
        self._thread = threading.Thread(target=self._run, args=(job, wait), daemon=True)
        self._thread.start()

    def _run(self, job, wait) -> None:
        try:
            wait()
            self._out["value"] = job()
        except BaseException as err:  # (handed to the caller of result)
            self._out["error"] = err

    def result(self):
        """The job's value, or what it raised (what ``wait`` raised: first)."""
        self._thread.join()
        if "error" in self._out:
            raise self._out["error"]
        return self._out["value"]


def demo(out, progress=None) -> dict:
    """The demo's whole job into the directory ``out``.

    The checks (``Check`` objects), the files written, the prediction's summary, the scan's
    and its comparison. The SI's checks and the virtual rig's scan run in a helper process
    (:class:`_Helper`); while it scans, the finger is exported and predicted and its
    report drawn here, and the fit's processes start.

    Parameters
    ----------
    out : path-like
        The directory.
    progress : callable, optional
        ``progress(stage, done, total)``.

    Returns
    -------
    dict
        ``checks``, ``design``, ``files``, ``prediction``, ``scan`` and ``comparison``.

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

    out = Path(out)
    export.check_options(0.01, "stl,3mf,step", out)
    helper = _Helper(progress)
    try:
        return _demo(out, progress, helper)
    except (KeyboardInterrupt, ValueError, OSError, FingerDesignError) as err:
        helper.close()  # (its scan stops first: what it recorded is then what is said)
        raise _stopped(err, out) from err
    finally:
        helper.close()


class DemoStopped(FingerDesignError, RuntimeError):
    """The demo stopped before its end; what it had finished is kept (the message says)."""


def _stopped(err: BaseException, out: Path) -> BaseException:
    """``err`` as the demo says it: what stopped, what it finished, what to run next.

    A Ctrl-C stays a KeyboardInterrupt (the command line's status 130).
    """
    import rig

    finished = _finished(out)
    again = f"run `fingerdesign demo --out {out}` again (it starts afresh, its scan too)"
    if isinstance(err, KeyboardInterrupt):
        return KeyboardInterrupt(f"stopped (Ctrl-C); {finished}; {again}")
    why = f"its virtual scan stopped: {err.reason}" if isinstance(err, rig.ScanStopped) else err
    return DemoStopped(f"the demo stopped ({why}); {finished}; {again}")


def _finished(out: Path) -> str:
    """What the demo's directory holds, in a few words."""
    if not out.is_dir():
        return f"nothing was written into {out}"
    files = sorted(p.name for p in out.iterdir() if p.is_file())
    done = f"{len(files)} file(s) in {out} ({', '.join(files)})" if files else f"no file in {out}"
    scan = out / "scan"
    if (scan / "scan.json").exists():
        import rig

        try:
            rec = rig.ScanRecord(scan)
            done += f", and {len(rec.completed())} of {rec.plan.count} touches in {scan}"
        except rig.RigError:
            done += f", and a part of a scan in {scan}"
    return f"it had finished {done}"


def _demo(out: Path, progress, helper: _Helper) -> dict:
    import export

    checking = helper.submit(si_checks, baseline_scenes=DEMO_BASELINE_SCENES)
    design = default_design()
    finger = cached_build(design)  # (its world's sections cut, or read from the cache)
    window, field = _demo_world(design, finger, out / "scan")
    scanning = helper.submit(_helper_scan, window, str(out / "scan"), field)
    # the fit starts as soon as the scan is in (its sections are cached: no CAD), beside
    # the export, the prediction and the report's figures here (the command: 9.9 -> 9.4 s)
    comparing = _Background(
        lambda: _compared(out / "scan", window, finger, helper.pool, helper), scanning.result
    )
    manifest = export.export_parts(
        finger.solids,
        out,
        tolerance=0.01,
        name=design.name,
        design=design_table(design),
        turns=finger.print_turns,
    )
    pred = predict(design, finger=finger, progress=_stage(progress, "scan image rows"))
    draft = Draft(pred)
    checks = checking.result() + cad_checks(finger)
    # the fit's image predictions shared between this process and the helper, already
    # warm: on two cores, spawning workers would cost more in imports than they save
    scan = {"scan": scanning.result(), **comparing.result()}
    measured = {
        "images": scan["images"],
        "comparison": scan["comparison"],
        "source": "the virtual rig's scan (demo window)",
    }
    summary = _written(pred, draft.page(measured), out / "report.html")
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
    baseline: str = "history",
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

    ``baseline``: "history" by default (:data:`rig.BASELINES`): the fit's model has no
    sensor history, so its streaks are taken out first where the recording shows them
    (a recording without them is imaged as with the global baseline); a scan without
    touches to read it from (continuous, or a DAQ layout whose per-touch window is not
    shorter than a touch) is imaged with the global one, and the images say which.

    Parameters
    ----------
    source : path-like
        A scan directory, or with ``layout`` a DAQ file.
    design : Design
    out_html : path-like
    layout : rig.DAQLayout, optional
    baseline : str
        One of :data:`rig.BASELINES`.
    allow_gaps : bool
        A scan's (:func:`rig.process_scan`).
    text : str, optional
        A DAQ file's braille text (default ``scan.text``).
    plate_origin : (x, y), optional, mm
        Where that braille starts.
    plate : dict, optional
        A DAQ file's plate record, instead of ``text`` and ``plate_origin``.
    progress : callable, optional
        ``progress(stage, done, total)``.

    Returns
    -------
    images : rig.ScanImages
    comparison : rig.Comparison
    summary : dict
        :func:`predict_report`'s.

    Examples
    --------
    >>> import pathlib, tempfile, fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 4, "ny": 2})
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> _ = fd.scan_design(d, tmp / "scan")
    >>> images, c, summary = fd.compare_report(tmp / "scan", d, tmp / "compare.html")
    >>> (tmp / "compare.html").exists(), images.recorded
    (True, 8)
    """
    import rig

    if layout is None:  # (a directory without a scan is refused before anything starts)
        scanned = scanned_plate(rig.read_header(source), design)
    else:  # the plate decided once, as compare_daq would: over the layout's grid
        scanned = plate or plate_record(daq_design(design, layout), text, plate_origin)
    # first: its processes start while the finger is cut
    with started(default_workers()) as workers:
        finger = cached_build(design)
        if layout is None:
            images, cmp_ = compare_scan(
                source, design, baseline, finger, allow_gaps, workers=workers
            )
        else:
            images, cmp_ = compare_daq(
                source, design, layout, baseline, finger=finger, workers=workers, plate=scanned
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


def write_json(path, data: dict, protect=()) -> None:
    """``data`` as JSON into ``path``, atomically, never over anything in ``protect``.

    Parameters
    ----------
    path : path-like
    data : dict
    protect : mapping or sequence of paths

    Examples
    --------
    >>> import json, pathlib, tempfile, fingerdesign as fd
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "out.json"
    >>> fd.write_json(path, {"a": 1})
    >>> json.loads(path.read_text())
    {'a': 1}
    """
    import json

    import export

    export.atomic_write(Path(path), (json.dumps(data, indent=2) + "\n").encode("utf-8"),
                        protect=protect)  # fmt: skip


def process_recording(source, out, layout=None, protect=(), **options):
    """A recorded scan (or, with a DAQ ``layout``, a DAQ file) into images in ``out``.

    The images (PNG, ``images.npz``) and ``processed.json`` (what was found and written),
    none over anything in ``protect``; ``options``: :func:`rig.process_scan`'s (a DAQ
    file's: :func:`rig.process_daq`'s). Returns (the images, the summary written).

    Parameters
    ----------
    source : path-like
        A scan directory, or with ``layout`` a DAQ file.
    out : path-like
        The directory.
    layout : rig.DAQLayout, optional
    protect : mapping or sequence of paths
    **options
        :func:`rig.process_scan`'s keywords (:func:`rig.process_daq`'s with ``layout``).

    Returns
    -------
    images : rig.ScanImages
    summary : dict
        What ``processed.json`` holds.

    Examples
    --------
    >>> import json, pathlib, tempfile, fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 4, "ny": 2})
    >>> scan = pathlib.Path(tempfile.mkdtemp()) / "scan"
    >>> _ = fd.scan_design(d, scan)
    >>> images, summary = fd.process_recording(scan, scan)
    >>> json.loads((scan / "processed.json").read_text())["recorded"], images.recorded
    (8, 8)
    """
    import export
    import rig

    out = Path(out)
    src = Path(source)
    protect = dict(protect) if isinstance(protect, dict) else dict.fromkeys(protect, "an input")
    if src.is_file():  # (a DAQ file: the recording itself is never written over)
        protect.setdefault(src, "the DAQ recording")
    if layout is None:
        images = rig.process_scan(source, **options)
    else:  # a DAQ file in the SI's layout, cut as the seed's R code does
        images = rig.process_daq(source, layout, **options)
        out.mkdir(parents=True, exist_ok=True)
    # every file it writes, and the temporary one beside each, checked before the first
    for name in ["images.npz", "processed.json", *(f"{k}.png" for k in images.images)]:
        export.check_not_input(out / name, protect)
        export.check_not_input(out / f"{name}.tmp", protect)
    files = rig.write_images(images, out)
    summary = {**images.summary(), "files": files}
    write_json(out / "processed.json", summary, protect)
    return images, summary
