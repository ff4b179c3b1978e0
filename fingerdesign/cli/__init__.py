"""The fingerdesign command line: thin, it parses, calls the library and prints."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import textwrap
from pathlib import Path

import rig
import strainmodel as sm

from .. import (
    DEMO_BASELINE_SCENES,
    MAX_DEPTHS,
    MAX_TEXT,
    SIM,
    Bench,
    CacheWarning,
    FingerDesignError,
    __version__,
    build,
    check_ports,
    compare_report,
    copy_examples,
    default_design,
    default_plate_origin,
    demo,
    depth_study,
    design_table,
    examples,
    examples_folder,
    export_plate,
    load_design,
    load_plate_spec,
    load_spec,
    optimize,
    plan_for,
    plate_record,
    predict_report,
    printed_plate,
    process_recording,
    scan_design,
    schema,
    sheet_level,
    sketch,
    strain_field,
    surface_record,
    virtual_rig,
    write_json,
)
from ._paths import OWN_FILES, UsageError, check_paths, input_path, output_path

BASELINES = rig.BASELINES  #: the processing's baselines, as --baseline offers them
PORT_FLAGS = ("--motion-port", "--sensor-port")  #: the ports' names in a refusal


def _fmt(check, res: dict) -> str:
    if "refused" in res:
        return f"refuses: {res['refused']}"
    v = res["value"]
    if check.unit == "strain":
        return f"{100 * v:9.4f} %  (bound {res['error_bound']:.1e}, {1e3 * res['seconds']:.1f} ms)"
    return f"{v:9.6f} {check.unit}  (bound {res['error_bound']:.1e})"


class _Progress:
    """A progress bar with rate and time left.

    On a terminal (stderr; tqdm), silent when not on one. Call it with (done, total): the
    library's progress callbacks.
    """

    def __init__(self, label: str, stream=None) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.on = bool(getattr(self.stream, "isatty", lambda: False)())
        self._bar = None

    def __call__(self, done: int, total: int) -> None:
        if not self.on:
            return
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=self.label, file=self.stream, leave=True)
        self._bar.total = total
        self._bar.update(done - self._bar.n)
        if done >= total:
            self._bar.close()
            self._bar = None


class _Bars:
    """A :class:`_Progress` bar per stage of a pipeline's ``progress(stage, done, total)``."""

    def __init__(self) -> None:
        self._bars: dict[str, _Progress] = {}

    def __call__(self, stage: str, done: int, total: int) -> None:
        self._bars.setdefault(stage, _Progress(stage))(done, total)


def cmd_predict(args) -> int:
    """``fingerdesign predict``: the design's prediction, its report and its parts."""
    import export

    out = Path(args.out)
    if out.is_dir():
        raise UsageError(f"--out {str(out)!r} is a directory; give the report's file name")
    protect = {args.design: "the design file"}
    export.check_not_input(out, protect)  # before any work
    design = load_design(args.design)
    if args.scheduler is not None:
        _check_scheduler(args.scheduler, design)
    plate = _plate_record(args)
    if plate is None and args.plate_origin is not None:  # the design's own plate, moved
        plate = plate_record(design, None, args.plate_origin)
    summary = predict_report(
        design,
        out,
        timings=args.timings,
        protect=protect,
        progress=_Bars(),
        plate=plate,
        workers=args.workers,
        scheduler=args.scheduler,
    )
    print(
        json.dumps(summary, indent=2)
        if args.json
        else f"wrote {summary['report']}: "
        f"peak strain {summary['peak_strain']:.4g}; {summary['ghosts']}"
    )
    return 0


def _check_scheduler(address: str, design) -> None:
    """``--scheduler``, checked before any work.

    Only the sheet's image runs on Dask, and the scheduler must answer: a command that
    found out after its other work, or ran without the cluster it was given, would leave
    the user guessing.
    """
    from strainmodel.parallel import client

    if not sheet_level(design):
        raise UsageError(
            f"--scheduler {address!r}: only an image at the sheet level runs on a Dask "
            f"cluster, and {design.name}'s is the strips' ([model] image = "
            f"{design.model.image!r}, [membrane] tension_ratio = "
            f"{design.membrane.tension_ratio:g}); leave --scheduler out"
        )
    try:
        client(address, 1).close()
    except sm.ParameterError as err:
        raise UsageError(
            f"--scheduler {address!r}: no Dask scheduler answers there ({err.__cause__}); "
            "start one (dask scheduler) or leave --scheduler out for a local cluster"
        ) from err.__cause__


def _add_predict(sub) -> None:
    """``fingerdesign predict``: its arguments (beside its handler)."""
    pr = sub.add_parser("predict", help="predict a design's response and write the HTML report")
    pr.add_argument("design", type=DESIGN, help=f"design file (TOML), e.g. groove5.toml{_COPIES}")
    pr.add_argument(
        "--out", required=True, type=output_path("--out"), help="the report's file, e.g. r.html"
    )
    pr.add_argument("--json", action="store_true", help="print a machine-readable summary")
    pr.add_argument(
        "--timings",
        action="store_true",
        help="add wall times to the methods table (the report then varies)",
    )
    pr.add_argument(
        "--plate",
        type=input_path("plate file"),
        default=None,
        metavar="FILE",
        help="image a printed test plate (the NAME.plate.json `fingerdesign plate` wrote)",
    )
    pr.add_argument(
        "--plate-origin",
        type=_xy,
        default=None,
        metavar="X,Y",
        help="the braille's first dot 1, or a printed plate's or a surface's corner, mm",
    )
    pr.add_argument(
        "--workers",
        type=_whole("workers", 1, MAX_WORKERS),
        default=None,
        metavar="N",
        help='processes for the scan image (at [model] image = "sheet": a local Dask cluster)',
    )
    pr.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="at the sheet level: a running Dask scheduler's address instead of a local one",
    )
    _surface_args(pr)
    pr.set_defaults(func=cmd_predict)


def cmd_demo(args) -> int:
    """``fingerdesign demo``: the whole job on the built-in design and the virtual rig."""
    res = demo(args.out, progress=_Bars())
    checks, design, files, summary = res["checks"], res["design"], res["files"], res["prediction"]
    cmp_ = res["comparison"].summary()
    if args.json:
        print(
            json.dumps(
                {
                    "checks": [c.as_dict() for c in checks],
                    "files": files,
                    "prediction": summary,
                    "scan": {k: v for k, v in res["scan"].items() if k != "seconds"},
                    "comparison": cmp_,
                },
                indent=2,
            )
        )
        return 0
    print("fingerdesign demo: the SI's reference scenes by every solver method, then the")
    print("same scenes on a cross-section of the 5 mm groove finger built in build123d")
    n = DEMO_BASELINE_SCENES
    print(
        f"(the slow grid baseline on the first {'scene' if n == 1 else f'{n} scenes'} only: "
        "benchmarks/bench_solver.py runs it on all)\n"
    )
    for c in checks:
        exp = f"{100 * c.expected:.4f} %" if c.unit == "strain" else f"{c.expected:g} {c.unit}"
        print(f"{c.name}\n  reference: {exp}")
        for method, got in c.results.items():
            print(f"  {method:12s} {_fmt(c, got)}")
        print()
    print(f"The default finger ({design.name}): built, exported and predicted:")
    for f in files:
        print(f"  {f}")
    print(f"  {summary['report']}  (open it in a browser)")
    print(f"  peak strain {summary['peak_strain']:.4g}; {summary['ghosts']}")
    sc = res["scan"]
    print(
        f"\nThe virtual rig (GRBL controller and sensor on pseudo-terminals) scanned "
        f"{sc['total']} touches into {sc['out']}:"
    )
    for line in comparison_lines(cmp_):
        print(f"  {line}")
    return 0


def _add_demo(sub) -> None:
    """``fingerdesign demo``: its arguments (beside its handler)."""
    demo = sub.add_parser(
        "demo",
        help="the main job on the built-in default: SI checks, build, export, a scan on the "
        "virtual rig, report",
    )
    demo.add_argument(
        "--out",
        type=output_path("--out", "dir"),
        default="fingerdesign-demo",
        help="directory for the files (default: ./fingerdesign-demo)",
    )
    demo.add_argument("--json", action="store_true", help="print machine-readable results")
    demo.set_defaults(func=cmd_demo)


def comparison_lines(cmp_: dict) -> list[str]:
    """What a comparison's summary says, as the demo prints it (its numbers rounded)."""
    scale = ", ".join("-" if v is None else f"{v:.3g}" for v in cmp_["scale"])
    lines = [
        f"measured vs predicted: correlation {cmp_['overall_correlation']:.3f}, fitted gauge "
        f"factor {scale}, shift {cmp_['shift_mm'][0]:.3f}, {cmp_['shift_mm'][1]:.3f} mm (x, y)"
    ]
    if "fit" in cmp_:
        lines.append(f"the world recovered from the scan: {fit_line(cmp_['fit'])}")
    return lines


def fit_line(fit: dict) -> str:
    """One line of what a fit found (value +/- sigma; '?' where the scan does not say)."""

    def pm(d: dict, fmt: str = ".3f") -> str:
        if not d["constrained"] or d["sigma"] is None:
            return f"{d['value']:{fmt}} (?)"
        return f"{d['value']:{fmt}} +/- {d['sigma']:{fmt}}"

    (ox, oy) = fit["plate_offset_mm"]
    gfs = ", ".join(pm(g, ".3g") for g in fit["gauge_factor"])
    cond = fit.get("conditioning", [])
    lost = (
        "; conditioning (the gain lost by the scan's end) "
        + ", ".join(pm(c, ".1%") if c["constrained"] else "?" for c in cond)
        if any(c["constrained"] for c in cond)
        else ""
    )
    tangled = "".join(
        f"; the scan cannot tell apart {', '.join(g)}" for g in fit.get("entangled", [])
    )
    return (
        f"correlation {fit['correlation']:.4f}; plate offset {pm(ox)}, {pm(oy)} mm (x, y), "
        f"rotation {pm(fit['plate_rotation_deg'], '.2f')} deg, contact zero "
        f"{pm(fit['contact_zero_mm'])} mm, compliance {pm(fit['compliance'], '.2f')}; "
        f"effective gauge factor {gfs}{lost}{tangled}"
    )


def cmd_build(args) -> int:
    """``fingerdesign build``: the design's parts, checked, as STL / 3MF / STEP."""
    import export

    export.check_options(args.tolerance, args.formats, args.out)  # before the build
    design = load_design(args.design)
    finger = build(design)
    manifest = export.export_parts(
        finger.solids,
        args.out,
        tolerance=args.tolerance,
        formats=args.formats,
        name=design.name,
        design=design_table(design),
        protect={args.design: "the design file"},
        turns=finger.print_turns,
    )
    if args.json:
        print(json.dumps(manifest, indent=2))
        return 0
    print(f"{design.name}: {len(manifest['parts'])} parts, chord tolerance {args.tolerance} mm")
    for part, rec in manifest["parts"].items():
        files = ", ".join(e["file"] for e in rec["files"].values())
        print(
            f"  {part:12s} {rec['mesh_volume_mm3']:9.2f} mm^3 {rec['triangles']:7d} triangles"
            f"  {files}"
        )
    for fmt, e in manifest["files"].items():
        print(f"  {fmt:12s} {e['file']}")
    print(f"  manifest     {design.name}.manifest.json in {args.out}")
    return 0


def _add_build(sub) -> None:
    """``fingerdesign build``: its arguments (beside its handler)."""
    b = sub.add_parser("build", help="build a design and export its parts (STL, 3MF, STEP)")
    b.add_argument("design", type=DESIGN, help=f"design file (TOML), e.g. groove5.toml{_COPIES}")
    _export_args(b, "stl,3mf,step")
    b.add_argument("--json", action="store_true", help="print the manifest as JSON")
    b.set_defaults(func=cmd_build)


def cmd_plate(args) -> int:
    """``fingerdesign plate``: a test plate, checked, as STL / 3MF, and its dots' table."""
    import export

    export.check_options(args.tolerance, args.formats, args.out)  # before the build
    spec = load_plate_spec(args.spec)
    manifest = export_plate(
        spec, args.out, args.tolerance, args.formats, protect={args.spec: "the plate spec"}
    )
    rec = manifest["parts"]["plate"]
    labels = spec.labels()
    kinds = {k: labels.count(k) for k in dict.fromkeys(labels)}
    print(
        f"{spec.name}: {spec.width:g} x {spec.length:g} x {spec.thickness:g} mm, "
        f"{len(labels)} dots ({', '.join(f'{n} {k}' for k, n in kinds.items())})"
    )
    files = ", ".join(e["file"] for e in rec["files"].values())
    volume, triangles = rec["mesh_volume_mm3"], rec["triangles"]
    print(f"  plate        {volume:9.2f} mm^3 {triangles:7d} triangles  {files}")
    for fmt, e in manifest["files"].items():
        print(f"  {fmt:12s} {e['file']}")
    print(f"  dots         {spec.name}.plate.json (what predictions load: fd.load_plate)")
    print(f"  manifest     {spec.name}.manifest.json in {args.out}")
    return 0


def _add_plate(sub) -> None:
    """``fingerdesign plate``: its arguments (beside its handler)."""
    pl = sub.add_parser("plate", help="build a test plate (braille, dot arrays) to print")
    pl.add_argument(
        "spec",
        type=input_path("plate spec"),
        help=f"plate spec (TOML), e.g. plate_abc.toml{_COPIES}",
    )
    _export_args(pl, "stl,3mf")
    pl.set_defaults(func=cmd_plate)


def cmd_examples(args) -> int:
    """``fingerdesign examples``: what the package carries to start from, or a copy of it."""
    if args.to is not None:
        done = copy_examples(args.to)
        print(f"copied {len(done)} files into {args.to} ({len(examples())} examples, the "
              "schema, the sensor sketch in fingersensor/); files already there kept")  # fmt: skip
        return 0
    found = examples()
    wide = max(map(len, found))
    for name, what in found.items():
        print(f"{name:{wide}s}  {textwrap.shorten(what, 100 - wide)}")
    print(f"in {examples_folder()}")
    print(f"schema: {schema()} (every key of a design file, its default and its unit)")
    print(f"sensor sketch: {sketch()} (make -C builds it for an Arduino Uno)")
    print("fingerdesign examples --to DIR copies them to edit")
    return 0


def _add_examples(sub) -> None:
    """``fingerdesign examples``: its arguments (beside its handler)."""
    ex = sub.add_parser(
        "examples",
        help="list the example designs, specs and rig files the package carries, or copy them",
    )
    ex.add_argument(
        "--to",
        type=output_path("--to", "dir"),
        default=None,
        metavar="DIR",
        help="copy them (with the schema and the sensor's sketch) into DIR, never over a file",
    )
    ex.set_defaults(func=cmd_examples)


def cmd_depths(args) -> int:
    """``fingerdesign depths``: the target's primary and ghost against the touch depth."""
    design = load_design(args.design)
    study = depth_study(design, args.depths)
    if args.json:
        print(json.dumps({"design": design.name, "depths": study.rows()}, indent=2))
        return 0
    print(f"{design.name}: the target ({design.target.describe()}) at each touch depth")
    for r in study.rows():
        line = f"  depth {r['depth_mm']:.3g} mm: primary {r['primary_strain']:.4g}"
        if r["primary_strain"] > 0:
            line += f" (target at {r['primary_at_mm']:+.2f} mm)"
        if r["ghost_strain"] > 0:
            line += f", ghost {r['ghost_strain']:.4g} (at {r['ghost_at_mm']:+.2f} mm), " + (
                f"{r['ghost_over_primary']:.3g} of the primary"
                if r["ghost_over_primary"] is not None
                else "no primary"
            )
        else:
            line += ", no ghost"
        print(line)
    return 0


def _add_depths(sub) -> None:
    """``fingerdesign depths``: its arguments (beside its handler)."""
    dp = sub.add_parser(
        "depths",
        help="the target's response and its ghost at each touch depth (does a shallower "
        "touch lose the ghost?)",
    )
    dp.add_argument("design", type=DESIGN, help=f"design file (TOML), e.g. insert16.toml{_COPIES}")
    dp.add_argument(
        "--depths",
        type=_depths,
        default=None,
        metavar="D1,D2,...",
        help="touch depths below first contact, mm (default: five across target.depths)",
    )
    dp.add_argument("--json", action="store_true", help="print machine-readable results")
    dp.set_defaults(func=cmd_depths)


MAX_DEPTH_MM = 10.0  #: the deepest touch a depth study takes, mm


def _depths(text: str) -> list[float]:
    """``--depths``: touch depths in mm, comma separated (each in 0..10 mm, at most 100)."""
    parts = text.split(",")
    if len(parts) > MAX_DEPTHS:
        raise argparse.ArgumentTypeError(f"{len(parts)} depths: give at most {MAX_DEPTHS} (mm)")
    one = _number("mm", high=MAX_DEPTH_MM)
    return [one(v.strip()) for v in parts]


_depths.range = (0.0, MAX_DEPTH_MM)  # (a test holds every typed option to a finite range)


def cmd_optimize(args) -> int:
    """``fingerdesign optimize``: the design search of a search file."""
    import os

    search = load_spec(args.spec)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {str(out)!r} is a file; give a directory")
    workers = args.workers if args.workers is not None else min(os.cpu_count() or 1, 4)
    return _optimize(args, search, out, workers)


def _add_optimize(sub) -> None:
    """``fingerdesign optimize``: its arguments (beside its handler)."""
    op = sub.add_parser(
        "optimize",
        help="search for the finger that best sees a target and ignores distractors "
        "(e.g. search_braille.toml of fingerdesign examples)",
    )
    op.add_argument(
        "spec",
        type=input_path("search file"),
        help="search file (TOML): a design file with a [search] table",
    )
    op.add_argument(
        "--out",
        required=True,
        type=output_path("--out", "dir"),
        help="directory for study.db and the results",
    )
    op.add_argument(
        "--resume", action="store_true", help="continue the study in --out (after a kill)"
    )
    op.add_argument(
        "--workers",
        type=_whole("workers", 1, MAX_WORKERS),
        default=None,
        help="local Dask worker processes (default: the cores, at most 4; 1: this process)",
    )
    op.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="a running Dask scheduler's address (e.g. tcp://host:8786) instead of a local one",
    )
    op.add_argument("--json", action="store_true", help="print the results as JSON")
    op.set_defaults(func=cmd_optimize)


def _optimize(args, search, out: Path, workers: int) -> int:
    from tqdm import tqdm

    bar = tqdm(total=search.trials, unit="trial", disable=not sys.stderr.isatty(), leave=False)

    def progress(done: int, total: int) -> None:
        bar.update(done - bar.n)

    try:
        summary = optimize(
            search,
            out,
            spec=args.spec,
            resume=args.resume,
            scheduler=args.scheduler,
            workers=workers,
            progress=progress,
        )
    finally:
        bar.close()
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    c = summary["chosen"]
    r = c["robust"]
    print(
        f"{summary['complete']} designs ({summary['not_designs']} not printable), "
        f"{summary['samples']} draws each; front of {len(summary['front'])}"
    )
    print(
        f"chosen: {c['design']}: selectivity {r['selectivity']:.3g}, ghost ratio "
        f"{r['ghost_ratio']:.3g}, sensitivity {r['sensitivity']:.3g} (robust); "
        f"{out / 'chosen.toml'}, report {out / 'report.html'}"
    )
    if summary["note"]:
        print(f"note: {summary['note']}")
    return 0


def cmd_sim(args) -> int:
    """Start the virtual rig and print its ports, so any G-code sender can drive it.

    The ports are up (and printed) before the world is computed: the sensor streams once
    its strain field is ready, a few seconds later; the controller answers at once.
    """
    import time

    design = load_design(args.design) if args.design else default_design()
    plate = _plate_record(args)
    sim = virtual_rig(
        design, speedup=args.speedup, dialect=args.dialect, later=True,
        reset_on_open=not args.no_reset,
    ).start()  # fmt: skip
    try:
        info = {"motion_port": sim.port, "sensor_port": sim.sensor.port, "dialect": args.dialect}
        print(
            json.dumps(info)
            if args.json
            else f"virtual {args.dialect} controller on {sim.port}\n"
            f"virtual sensor ({design.membrane.strips} strips, "
            f"{sim.sensor.model.rate_hz} Hz) on {sim.sensor.port}",
            flush=True,
        )
        field = strain_field(design, text=args.text, plate_origin=args.plate_origin, plate=plate)
        sim.sensor.field = field
        ready = {"ready": True, "finger": design.name, "over": _over(field.plate)}
        print(
            json.dumps(ready)
            if args.json
            else f"finger {design.name} over {_over(field.plate)}: the sensor streams; first "
            f"contact at z = 0 mm; real time at {args.speedup:g}x (Ctrl-C to stop)",
            flush=True,
        )
        deadline = time.monotonic() + args.seconds if args.seconds is not None else None
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.1)
    except KeyboardInterrupt:
        pass
    finally:
        sim.stop()
    return 0


def _add_sim(sub) -> None:
    """``fingerdesign sim``: its arguments (beside its handler)."""
    sm_ = sub.add_parser(
        "sim",
        help="start the virtual rig for another program and print its port paths (it runs "
        "in real time: a client in another process cannot wait through its clock)",
    )
    sm_.add_argument(
        "design", nargs="?", type=DESIGN, help="design file (TOML); default: the demo's finger"
    )
    sm_.add_argument(
        "--dialect",
        choices=sorted(rig.sim.BOARDS),  # (the dialects with a virtual board)
        default="grbl",
        help="the virtual controller's firmware: GRBL 1.1h or Marlin (default: grbl)",
    )
    sm_.add_argument(
        "--speedup", type=SPEEDUP, default=1.0, help="simulated seconds per real second (default 1)"
    )
    sm_.add_argument(
        "--seconds",
        type=_number("s", high=7 * 86400.0),
        default=None,
        help="stop after this long, > 0 (default: run until Ctrl-C)",
    )
    sm_.add_argument(
        "--no-reset",
        action="store_true",
        help="a board whose auto-reset is disabled: opening its port does not reset it",
    )
    _plate_args(sm_)
    sm_.add_argument("--json", action="store_true", help="print the ports as JSON")
    sm_.set_defaults(func=cmd_sim)


def _setup(args):
    return rig.RigSetup.from_toml(args.rig) if args.rig else rig.RigSetup()


def cmd_scan(args) -> int:
    """``fingerdesign scan``: scan the design's plate on the rig (or the virtual one)."""
    design = load_design(args.design)
    setup = _setup(args)
    unit = design.scan.kind.unit
    progress = _Progress(unit)

    plan = plan_for(design, setup)
    if args.dry_run:  # the checks and the figures, no port opened
        pre = rig.preflight(plan, setup, strips=design.membrane.strips)
        if args.json:
            print(json.dumps(pre, indent=2))
            return 0
        ext = pre["extents_mm"]
        print(
            f"{pre['count']} {unit} within x {ext['x'][0]:g}..{ext['x'][1]:g}, "
            f"y {ext['y'][0]:g}..{ext['y'][1]:g}, z {ext['z'][0]:g}..{ext['z'][1]:g} mm "
            f"(the deepest {pre['above_floor_mm']:g} mm above the z floor): inside the soft "
            f"limits; about {_duration(pre['seconds'])} on a real rig, a recording of about "
            f"{_bytes(pre['recording_bytes'])} ({pre['samples']:.3g} samples at 500 Hz) and "
            f"about {_bytes(pre['processing_bytes'])} of memory to process it. Nothing was "
            "opened or moved."
        )
        return 0
    if args.out is None:
        raise UsageError("--out DIR is needed (the scan directory), unless --dry-run")
    check_ports(args.motion_port, args.sensor_port, PORT_FLAGS)

    secs = rig.preflight(plan, setup)["seconds"]
    sim = "sim" in (args.motion_port, args.sensor_port)

    def log(msg: str) -> None:
        if not args.json:
            print(msg, file=sys.stderr)

    first = []

    def step(done: int, total: int) -> None:
        if not first:  # the session has begun: how long, up front
            first.append(done)
            todo = total - done
            left = secs * todo / max(total, 1)
            if sim and not args.realtime:
                took = (
                    f"about {_duration(left)} of the board's time, on the virtual rig's "
                    "simulated time: as fast as this machine goes"
                )
            elif sim:
                took = f"about {_duration(left / args.speedup)} on the virtual rig at "
                took += f"{args.speedup:g}x"
            else:
                took = f"about {_duration(left)}"
            log(
                f"scanning {todo} of {total} {unit} into {args.out}: {took} (Ctrl-C stops "
                "cleanly; --resume continues)"
            )
        progress(done, total)

    try:
        summary = scan_design(
            design,
            args.out,
            args.motion_port,
            args.sensor_port,
            setup=setup,
            resume=args.resume,
            text=args.text,
            plate_origin_mm=args.plate_origin,
            plate=_plate_record(args),
            speedup=args.speedup,
            realtime=args.realtime,
            log=log,
            progress=step,
            rezero=args.rezero,
        )
    except KeyboardInterrupt:  # the runner has lifted the finger and closed the files
        out = Path(args.out)
        done = len(rig.ScanRecord(out).completed()) if (out / "scan.json").exists() else 0
        raise KeyboardInterrupt(
            f"stopped (Ctrl-C): {done} of {plan.count} {unit} recorded in {str(out)!r}; continue "
            f"with: fingerdesign scan {args.design} --out {args.out} --resume (and the same "
            "options)"
        ) from None
    if args.json:
        print(json.dumps(summary, indent=2))
    elif args.resume and summary["done_now"] == 0:
        print(
            f"the scan in {summary['out']} is complete ({summary['total']} of "
            f"{summary['total']} {unit}): nothing to resume"
        )
    else:
        s = summary["sensor"]
        print(
            f"scanned {summary['done_now']} of {summary['total']} {unit} into {summary['out']} "
            f"({summary['samples']} samples; {s['dropped']} dropped, {s['corrupted']} corrupted)"
        )
    return 0


def _add_scan(sub) -> None:
    """``fingerdesign scan``: its arguments (beside its handler)."""
    sc = sub.add_parser("scan", help="scan a plate on the rig (the virtual rig by default)")
    sc.add_argument("design", type=DESIGN, help="design file (TOML); its [scan] table is the plan")
    sc.add_argument(
        "--motion-port", default="sim", help="G-code controller: device or pyserial URL (sim)"
    )
    sc.add_argument(
        "--sensor-port", default="sim", help="sensor board: device or pyserial URL (sim)"
    )
    sc.add_argument(
        "--out", type=output_path("--out", "dir"), help="the scan directory (written as it runs)"
    )
    sc.add_argument(
        "--dry-run",
        action="store_true",
        help="check the plan against the rig's limits and say how long it takes; open nothing",
    )
    sc.add_argument("--resume", action="store_true", help="continue a stopped scan in --out")
    sc.add_argument(
        "--rezero",
        action="store_true",
        help="the finger was put back at the rig's mark: take that as its position (a "
        "resume on a board that cannot home, after its reset)",
    )
    sc.add_argument("--rig", type=RIG, help="rig setup (TOML [rig] table: limits, heights, feeds)")
    _virtual_args(sc, 50.0)
    _plate_args(sc)
    sc.add_argument("--json", action="store_true", help="print a machine-readable summary")
    sc.set_defaults(func=cmd_scan)


def _bench(args, setup) -> Bench:
    """The bench a bring-up command opens: its ports, the design's virtual rig for "sim"."""
    sensor = getattr(args, "sensor_port", None)  # (jog opens no sensor, monitor no motion)
    motion = getattr(args, "motion_port", SIM if sensor == SIM else None)
    virtual = SIM in (motion, sensor) and getattr(args, "design", None)  # (its world's)
    design = load_design(args.design) if virtual else None
    return Bench(motion, sensor, setup, design, args.speedup, args.realtime, PORT_FLAGS)


def cmd_jog(args) -> int:
    """Jog the finger: one command per line from stdin (or --do), answered per line.

    However the session ends (quit, the end of stdin, Ctrl-C, SIGTERM, an error), the axes
    are stopped before the port is closed, and the last line says where. A refused command
    is answered and the next one taken; the status is then 2 (one line on stderr).
    """
    setup = _setup(args)
    with _bench(args, setup) as bench, bench.motion() as drv:
        jog = rig.Jogger(drv, feed=args.feed)
        commands = args.do if args.do else (line for line in sys.stdin)
        if not args.do and sys.stdin.isatty():
            print(
                "jog: x+1 y-0.5 z+2 (steps, mm), to X Y Z, here X Y Z (where the finger is), "
                "feed F, hold, resume, cancel, unlock, home, status, quit",
                flush=True,
            )
        refused = []
        for text in commands:
            if text.strip().lower() in ("quit", "exit", "q"):
                break
            try:
                answer = jog.command(text)
            except rig.PlanError as err:  # a refused command: say so, take the next
                answer = f"refused: {err}"
                refused.append(text.strip())
            if answer:
                print(answer, flush=True)
    if drv.stopped:
        print(f"stopped: {drv.stopped}", flush=True)
    if refused:  # (a script learns it from the status, not only from its answers)
        first = _one_line(repr(refused[0]))
        print(f"fingerdesign: error: jog: {len(refused)} command(s) refused, the first "
              f"{first} (each answered 'refused: ...' above)", file=sys.stderr)  # fmt: skip
        return 2
    return 0


def _add_jog(sub) -> None:
    """``fingerdesign jog``: its arguments (beside its handler)."""
    jg = sub.add_parser("jog", help="jog the finger inside the soft limits (commands on stdin)")
    jg.add_argument(
        "design", nargs="?", type=DESIGN, help="design file for the virtual rig (default: demo's)"
    )
    jg.add_argument("--motion-port", default="sim", help="controller: device or URL (sim)")
    jg.add_argument(
        "--rig", type=RIG, help="rig setup (TOML): the soft limits, the mark, the dialect"
    )
    jg.add_argument(
        "--feed",
        type=_number(
            "mm/min",
            low=0.1,
            strict=False,
            high=100_000.0,
            why=" (F0.1: the slowest a G-code line can say)",
        ),
        default=200.0,
        help="jog feed, mm/min (default 200)",
    )
    jg.add_argument("--do", action="append", help="a command instead of stdin (repeatable)")
    _virtual_args(jg, 1.0)
    jg.set_defaults(func=cmd_jog)


def cmd_probe(args) -> int:
    """Find first contact the SI's way and report it (optionally into the rig file).

    The finger is left at the rig's mark: with --write, the one the rig file now defines
    (where the next scan takes its zero).
    """
    setup = _setup(args)
    if args.write and not args.rig:
        raise UsageError("--write needs --rig FILE (the rig file to set z_contact in)")
    with _bench(args, setup) as bench, bench.motion() as drv:
        sensor = bench.sensor()
        rig.establish_position(drv, setup, resume=False, rezero=True)
        if args.at is not None:
            at = args.at
        else:
            design = getattr(bench, "design", None) or default_design()
            at = default_plate_origin(design)  # over the braille's first dot
        log = (lambda m: print(m, file=sys.stderr)) if args.verbose else (lambda m: None)
        out = rig.probe_to_mark(
            drv, sensor, setup, at, step=args.step, log=log,
            rig_file=args.rig if args.write else None,
        )  # fmt: skip
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        x, y = out["at_mm"]
        mark = ", ".join(f"{v:g}" for v in out["mark_mm"])
        written = (
            f"; written into {args.rig}: the finger is at its mark ({mark}) mm"
            if (args.write)
            else f"; the finger is back at the mark ({mark}) mm"
        )
        print(
            f"first contact at z = {out['z_contact_mm']:.3f} mm (the lowest with no signal; "
            f"the sensor rose at {out['first_signal_mm']:.3f} mm, {out['steps']} steps of "
            f"{args.step:g} mm at x {x:g} y {y:g}){written}"
        )
    return 0


def _add_probe(sub) -> None:
    """``fingerdesign probe``: its arguments (beside its handler)."""
    pb = sub.add_parser(
        "probe", help="find first contact (z_contact): lower until the sensor rises"
    )
    pb.add_argument(
        "design", nargs="?", type=DESIGN, help="design file for the virtual rig (default: demo's)"
    )
    pb.add_argument("--motion-port", default="sim", help="controller: device or URL (sim)")
    pb.add_argument("--sensor-port", default="sim", help="sensor board: device or URL (sim)")
    pb.add_argument("--rig", type=RIG, help="rig setup (TOML); --write sets its z_contact")
    pb.add_argument("--at", type=_xy, help="X,Y of the probing, mm (default: a braille dot)")
    pb.add_argument(
        "--step",
        type=_number("mm", low=0.001, strict=False, high=1.0),
        default=0.02,
        help="step down, mm (default 0.02)",
    )
    pb.add_argument("--write", action="store_true", help="write z_contact into --rig's file")
    _virtual_args(pb, 20.0)
    pb.add_argument("--verbose", action="store_true", help="print every step's signal")
    pb.add_argument("--json", action="store_true", help="print a machine-readable result")
    pb.set_defaults(func=cmd_probe)


def cmd_monitor(args) -> int:
    """The sensor's stream for a while: rate, level and noise per strip, lost frames."""
    setup = _setup(args)
    with _bench(args, setup) as bench:
        sensor = bench.sensor()
        reports = []
        for _ in range(max(1, round(args.seconds))):
            r = rig.monitor(sensor, 1.0)
            reports.append(r)
            if not args.json:
                levels = ", ".join(
                    f"{v:.3f} V +/- {n:.1f} mV"
                    for v, n in zip(r["level_v"], r["noise_mv"], strict=True)
                )
                print(
                    f"{r['rate_hz']} Hz, {r['frames']} frames; strips {levels}; "
                    f"dropped {r['dropped']}, corrupted {r['corrupted']}",
                    flush=True,
                )
    if args.json:
        print(json.dumps(reports[-1], indent=2))
    return 0


def _add_monitor(sub) -> None:
    """``fingerdesign monitor``: its arguments (beside its handler)."""
    mo = sub.add_parser("monitor", help="watch the sensor stream: rate, noise, lost frames")
    mo.add_argument(
        "design", nargs="?", type=DESIGN, help="design file for the virtual rig (default: demo's)"
    )
    mo.add_argument("--sensor-port", default="sim", help="sensor board: device or URL (sim)")
    mo.add_argument("--motion-port", default="sim", help=argparse.SUPPRESS)
    mo.add_argument("--rig", type=RIG, help="rig setup (TOML): the sensor's baud rate")
    mo.add_argument(
        "--seconds", type=_number("s", high=3600.0), default=3.0, help="how long, s (default 3)"
    )
    _virtual_args(mo, 1.0)
    mo.add_argument("--json", action="store_true", help="print the last second as JSON")
    mo.set_defaults(func=cmd_monitor)


def _bytes(n: float) -> str:
    for unit, size in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def cmd_process(args) -> int:
    """``fingerdesign process``: a recorded scan, or a DAQ file, into dR/R images."""
    import export

    src, layout, out = _source(args, {"--out": args.out})
    opts = {"baseline": args.baseline, "cutoff_hz": args.cutoff or None, "sigma": args.sigma}
    protect = _inputs(args, src)
    if layout is not None:
        out = Path(args.out) if args.out else out
        _out_dir(out, "--out" if args.out else "the images' directory")
        export.check_not_input(out, protect)
    if layout is None:
        opts["allow_gaps"] = args.allow_gaps
    images, summary = process_recording(src, out, layout, protect, **opts)
    files = summary["files"]
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(
            f"{images.recorded} of {images.expected} {images.kind.unit} processed "
            f"({images.baseline} baseline); wrote {', '.join(files)}"
        )
        for session, found in images.history.items():
            print(f"session {session}: {found.summary()}")
    return 0


def _add_process(sub) -> None:
    """``fingerdesign process``: its arguments (beside its handler)."""
    pc = sub.add_parser(
        "process", help="a recorded scan (or a DAQ file of the SI's rig) into images (PNG, npz)"
    )
    pc.add_argument(
        "path",
        type=SOURCE,
        help="a scan directory, or a DAQ file (CSV: time, then one column per strip)",
    )
    pc.add_argument(
        "--layout",
        type=LAYOUT,
        help="DAQ files: a TOML [daq] table of where the touches lie (default: the seed's)",
    )
    pc.add_argument(
        "--out",
        type=output_path("--out", "dir"),
        help="DAQ files: where to write (default: FILE's name + -images)",
    )
    pc.add_argument(
        "--baseline",
        choices=list(BASELINES),
        default="global",
        help="dR/R against the session's resting level (global, the seed's way), the "
        "level just before each touch (per_touch), or the resting level with the "
        "sensor's history, read from the recording, taken out (history: its streaks); "
        "default: global",
    )
    pc.add_argument(
        "--allow-gaps",
        action="store_true",
        help="image touches that lost sensor frames (listed as gaps) instead of refusing",
    )
    pc.add_argument(
        "--cutoff",
        type=_number("Hz", strict=False, high=250.0, why=" (half the sensor's 500 Hz)"),
        default=25.0,
        help="low-pass cutoff, Hz (0: raw; default 25)",
    )
    pc.add_argument(
        "--sigma", type=_number("pixels", high=50.0), default=None, help="Gaussian filter, pixels"
    )
    pc.add_argument("--json", action="store_true", help="print a machine-readable summary")
    pc.set_defaults(func=cmd_process)


def _source(args, daq_only: dict):
    """What ``args.path`` is.

    (path, None, path) for a scan directory, (path, its layout, where its results go) for a
    DAQ file. ``daq_only`` are the options (name: value) that only a DAQ file takes, with
    ``--layout``.
    """
    src = Path(args.path)
    if not src.exists():
        raise UsageError(f"{str(src)!r} is neither a scan directory nor a DAQ file")
    if src.is_dir():
        given = [k for k, v in {"--layout": args.layout, **daq_only}.items() if v is not None]
        if given:
            raise UsageError(f"{', '.join(given)}: for DAQ files, not a scan directory")
        return src, None, src
    layout = rig.DAQLayout.from_toml(args.layout) if args.layout else rig.DAQLayout()
    return src, layout, src.with_name(src.stem + "-images")


def _inputs(args, src: Path | None = None) -> dict:
    """The files a command reads (path -> what it is): no output may overwrite them."""
    out = {}
    for attr, label in (("design", "the design file"), ("layout", "the DAQ layout file"),
                        ("rig", "the rig file")):  # fmt: skip
        if getattr(args, attr, None):
            out[getattr(args, attr)] = label
    if src is not None and src.is_file():
        out[src] = "the DAQ recording"
    elif src is not None and src.is_dir():  # a scan directory: its own files
        for name in OWN_FILES:
            if (src / name).exists():
                out[src / name] = f"the scan's {name}"
    for attr, label in (("surface", "the surface file"), ("plate", "the plate file")):
        if getattr(args, attr, None):
            out[getattr(args, attr)] = label
    return out


def _out_dir(path: Path, what: str) -> None:
    if path.exists() and not path.is_dir():
        raise UsageError(f"{what} {str(path)!r} is a file, not a directory")


def cmd_compare(args) -> int:
    """``fingerdesign compare``: a recorded scan against the design's prediction."""
    import export

    daq_only = {
        "--text": args.text,
        "--plate": args.plate,
        "--surface": args.surface,
        "--plate-origin": args.plate_origin,
    }
    src, layout, where = _source(args, daq_only)
    if layout is None:
        rig.ScanRecord(src)  # a directory without a scan fails before the build
    design = load_design(args.design)
    out = Path(args.out) if args.out else where / "report.html"
    if out.is_dir():
        raise UsageError(f"--out {str(out)!r} is a directory; give the report's file name")
    protect = _inputs(args, src)
    export.check_not_input(out, protect)
    export.check_not_input(where / "comparison.json", protect)
    _, cmp_, _ = compare_report(
        src,
        design,
        out,
        layout,
        baseline=args.baseline,
        allow_gaps=args.allow_gaps,
        text=args.text,
        plate_origin=args.plate_origin,
        progress=_Bars(),
        plate=_plate_record(args),
    )
    summary = {**cmp_.summary(), "report": str(out)}
    where.mkdir(parents=True, exist_ok=True)
    write_json(where / "comparison.json", summary, protect)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        e = summary["peak_error_mm_mean"]

        def each(key: str, fmt: str) -> str:
            return ", ".join("-" if v is None else format(v, fmt) for v in summary[key])

        print(
            f"correlation {summary['overall_correlation']:.3f} "
            f"(per strip {each('correlation', '.3f')}); "
            f"fitted gauge factor {each('scale', '.3g')}; "
            f"shift {summary['shift_mm'][0]:.3f}, {summary['shift_mm'][1]:.3f} mm (x, y); "
            f"peaks matched {summary['peaks_matched']}/{summary['peaks_predicted']}"
            + (f", mean error {e:.3f} mm" if e is not None else "")
            + f"; wrote {out}"
        )
        if "fit" in summary:
            print(f"fitted: {fit_line(summary['fit'])}")
    return 0


#: the farthest a point given on the command line (X,Y) may lie from the origin, mm


def _add_compare(sub) -> None:
    """``fingerdesign compare``: its arguments (beside its handler)."""
    cp = sub.add_parser("compare", help="compare a recorded scan with the design's prediction")
    cp.add_argument("path", type=SOURCE, help="the scan directory, or a DAQ file of the SI's rig")
    cp.add_argument("design", type=DESIGN, help="design file (TOML)")
    cp.add_argument(
        "--layout", type=LAYOUT, help="DAQ files: a TOML [daq] table (default: the seed's)"
    )
    _plate_args(cp, "DAQ files: ")
    cp.add_argument(
        "--baseline",
        choices=list(BASELINES),
        default="history",
        help="dR/R against the session's resting level (global, the seed's way), the "
        "level just before each touch (per_touch), or the resting level with the "
        "sensor's history, read from the recording, taken out (history: its streaks, "
        "which the fit's model has not; a recording without them is as global); "
        "default: history",
    )
    cp.add_argument(
        "--allow-gaps",
        action="store_true",
        help="image touches that lost sensor frames (listed as gaps) instead of refusing",
    )
    cp.add_argument(
        "--out",
        type=output_path("--out"),
        help="the report (default: DIR/report.html, or FILE-images/report.html)",
    )
    cp.add_argument("--json", action="store_true", help="print a machine-readable summary")
    cp.set_defaults(func=cmd_compare)


MAX_XY = 10_000.0


def _xy(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y in mm") from err
    if not (math.isfinite(x) and math.isfinite(y)):
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y in mm (finite numbers)")
    if max(abs(x), abs(y)) > MAX_XY:
        raise argparse.ArgumentTypeError(f"{text!r}: X and Y must be in -{MAX_XY:g}..{MAX_XY:g} mm")
    return (x, y)


_xy.range = (-MAX_XY, MAX_XY)  # (a test holds every typed option to a finite range)


def _number(unit: str, low: float = 0.0, strict: bool = True, high: float = math.inf, why=""):
    """An argparse type.

    A finite number above ``low`` (``strict``) or at least it, and at most ``high``; the
    message names the value and the unit.
    """

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError as err:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number ({unit})") from err
        ok = math.isfinite(v) and (v > low if strict else v >= low) and v <= high
        if not ok:
            rel = ">" if strict else ">="
            rng = f"{rel} {low:g}" + (f" and <= {high:g}{why}" if high < math.inf else "")
            raise argparse.ArgumentTypeError(f"{text} {unit} must be a finite number {rng}")
        return v

    parse.range = (low, high)  # (a test holds every numeric option to a finite range)
    return parse


SPEEDUP = _number(
    "simulated s per real s",
    high=100.0,
    why=" (beyond, the virtual sensor's stream cannot keep up)",
)


def _braille_text(text: str) -> str:
    """An argparse type: braille text as a design takes it (some, at most MAX_TEXT)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"--text={text!r} must be some braille text")
    if len(text) > MAX_TEXT:
        raise argparse.ArgumentTypeError(
            f"--text is {len(text)} characters, more than the limit of {MAX_TEXT}"
        )
    return text


_braille_text.range = (1, 500)  # characters (MAX_TEXT; a test keeps the two the same)


def _whole(name: str, low: int, high: int):
    """An argparse type: a whole number in ``low..high``, named ``--name`` in its message."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError as err:
            raise argparse.ArgumentTypeError(f"--{name}={text!r} is not a whole number") from err
        if not low <= v <= high:
            raise argparse.ArgumentTypeError(f"--{name}={v} must be in {low}..{high}")
        return v

    parse.range = (low, high)
    return parse


MAX_WORKERS = 64  #: processes a command may start (Dask workers), whatever the machine
MAX_SURFACE_BYTES = 2 << 30  #: a surface file's largest size (a mesh or a height map)
DESIGN = input_path("design file")
RIG = input_path("rig file")
LAYOUT = input_path("DAQ layout file")
SOURCE = input_path("recording", "file or dir", limit=None)  # a scan directory or a DAQ file


def _mm(text: str) -> float:
    try:
        v = float(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"{text!r} is not a length in mm") from err
    if not math.isfinite(v) or abs(v) > 1000.0:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a length in mm (a finite number, at most 1000 mm)"
        )
    return v


_mm.range = (-1000.0, 1000.0)


def _virtual_args(p, speedup: float) -> None:
    """The virtual rig's clock: simulated (the default), or real time at a speed-up."""
    p.add_argument(
        "--realtime",
        action="store_true",
        help="run the virtual rig ('sim' ports) in real time at --speedup, as hardware paces "
        "(default: on simulated time, which waits for this host and gives the same "
        "recording on any machine)",
    )
    p.add_argument(
        "--speedup",
        type=SPEEDUP,
        default=speedup,
        help=f"with --realtime: simulated seconds per real second (default {speedup:g})",
    )


def _plate_args(p, prefix: str = "") -> None:
    keeps = "" if prefix else "; a resume keeps the recorded one"
    which = p.add_mutually_exclusive_group()
    which.add_argument(
        "--text",
        type=_braille_text,
        default=None,
        help=f"{prefix}the braille plate's text (default: the design's scan.text{keeps})",
    )
    which.add_argument(
        "--plate",
        type=input_path("plate file"),
        default=None,
        metavar="FILE",
        help=f"{prefix}a printed test plate (the NAME.plate.json `fingerdesign plate` wrote)",
    )
    p.add_argument(
        "--plate-origin",
        type=_xy,
        default=None,
        metavar="X,Y",
        help=f"{prefix}the braille's first dot 1, or a printed plate's or a surface's corner, "
        "mm (default: inside the scan area; a plate's corner at 0,0)",
    )
    _surface_args(p, prefix)


def _over(plate) -> str:
    """What a scan is over, in a line: braille's text, or a plate's or a surface's name."""
    import strainmodel as sm

    kind = "braille" if isinstance(plate, sm.BraillePlate) else type(plate).__name__
    return f"{kind} {plate.text!r}"


def _surface_args(p, prefix: str = "") -> None:
    """``--surface FILE`` and what it needs: a mesh or a height map to scan."""
    p.add_argument(
        "--surface",
        type=input_path("surface file", limit=MAX_SURFACE_BYTES),
        default=None,
        metavar="FILE",
        help=f"{prefix}a surface instead of a plate: a mesh (STL, 3MF, OBJ, ...) or a height "
        "map (.npy, .csv, an image), its corner at --plate-origin",
    )
    p.add_argument(
        "--surface-pitch",
        type=_number("mm", high=100.0),
        default=None,
        metavar="MM",
        help="a height map's sample spacing (required for one), or the grid a mesh's "
        "features are found on (default 0.05)",
    )
    p.add_argument(
        "--height-scale",
        type=_number("mm", high=1000.0),
        default=1.0,
        metavar="MM",
        help="a height map's mm per unit (an image's grey level 0..1; default 1)",
    )


def _plate_record(args) -> dict | None:
    """The plate ``--plate`` or the surface ``--surface`` names, at ``--plate-origin``.

    None without either.
    """
    surface, plate = getattr(args, "surface", None), getattr(args, "plate", None)
    if surface is not None and plate is not None:
        raise UsageError("--surface and --plate are two things to scan: give one")
    if surface is not None and getattr(args, "text", None) is not None:
        raise UsageError("--surface and --text are two things to scan: give one")
    corner = args.plate_origin or (0.0, 0.0)
    if surface is None:
        for flag, given in (
            ("--surface-pitch", getattr(args, "surface_pitch", None) is not None),
            ("--height-scale", getattr(args, "height_scale", 1.0) != 1.0),
        ):
            if given:  # a value that would be ignored (perhaps a mistyped run)
                raise UsageError(f"{flag} is for a --surface file: none was given")
    if surface is not None:
        return surface_record(surface, corner, args.surface_pitch, args.height_scale)
    if plate is None:
        return None

    return printed_plate(plate, corner)


def _export_args(p, formats: str) -> None:
    """``--out``, ``--tolerance`` and ``--formats`` (default ``formats``) of an export."""
    p.add_argument(
        "--out", required=True, type=output_path("--out", "dir"), help="directory to write into"
    )
    p.add_argument(
        "--tolerance",
        type=_mm,
        default=0.01,
        metavar="MM",
        help="absolute chord error of the meshes, mm (default 0.01)",
    )
    p.add_argument(
        "--formats", default=formats, help=f"comma-separated: stl, 3mf, step (default: {formats})"
    )


#: the commands, in the order `--help` lists them
COMMANDS = (
    _add_demo,
    _add_predict,
    _add_optimize,
    _add_sim,
    _add_scan,
    _add_process,
    _add_compare,
    _add_jog,
    _add_probe,
    _add_monitor,
    _add_build,
    _add_plate,
    _add_depths,
    _add_examples,
)


def build_parser() -> argparse.ArgumentParser:
    """The command line's parser: every command and its options."""
    p = _Parser(
        prog="fingerdesign",
        description="Design fingertips that filter surface features for a strain sensor.",
    )
    p.add_argument("--version", action="version", version=f"fingerdesign {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in COMMANDS:  # each command's parser, beside its handler
        add(sub)
    return p


#: where a help text's example file comes from
_COPIES = " (fingerdesign examples --to . copies the examples here)"


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """argparse.

    With a bad argument reported in one line (and status 2) like any other expected error.
    """

    def error(self, message: str):
        raise _UsageError(f"{message} (see {self.prog} --help)")


def _expected(err: Exception) -> bool:
    """An error the packages raise on purpose (their roots).

    Or the file system's: one line and status 2. (rig and export are imported only by the
    commands that use them; an error of theirs means they were.)
    """
    roots = [sm.StrainModelError, FingerDesignError, OSError]
    for module, name in (("rig", "RigError"), ("export", "ExportError")):
        if module in sys.modules:
            roots.append(getattr(sys.modules[module], name))
    return isinstance(err, tuple(roots))


#: characters: the longest error line printed (a value of 10000 characters, echoed whole,
#: made an error a screenful); its middle goes beyond
MAX_ERROR = 1000


def _one_line(text) -> str:
    r"""``text`` as one line of at most :data:`MAX_ERROR` characters, for an error.

    Line breaks (a file name with a newline in it) written as ``\n``; a message longer
    than that keeps its start and its end, the middle elided.
    """
    out = str(text).replace("\r", "\\r").replace("\n", "\\n")
    if len(out) > MAX_ERROR:
        keep = (MAX_ERROR - 5) // 2
        out = f"{out[:keep]} ... {out[-keep:]}"
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv``; its exit status (2: an expected error, in one line)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _UsageError as err:
        print(f"fingerdesign: error: {_one_line(err)}", file=sys.stderr)
        return 2
    try:
        with _terminable(), _warnings_as_lines():
            inputs = check_paths(args)  # every input what it says, no output over one
            import export

            with export.guarding(inputs):  # ... nor any file written later
                return args.func(args)
    except Terminated as err:  # SIGTERM: as a Ctrl-C, the shell's status for SIGTERM
        print(f"fingerdesign: {err}", file=sys.stderr)
        return 143
    except KeyboardInterrupt as err:  # Ctrl-C: one line, the shell's status for SIGINT
        print(f"fingerdesign: {str(err) or 'stopped (Ctrl-C)'}", file=sys.stderr)
        return 130
    except Exception as err:
        if _interrupted(err):  # Ctrl-C that surfaced as another error
            print("fingerdesign: stopped (Ctrl-C)", file=sys.stderr)
            return 130
        if not _expected(err):
            raise  # a bug, not a user's error: its traceback says where
        print(f"fingerdesign: error: {_one_line(err)}", file=sys.stderr)
        return 2


@contextlib.contextmanager
def _warnings_as_lines():
    """The package's own warnings as one line each on stderr while a command runs.

    A :class:`CacheWarning` as ``fingerdesign: warning: ...``; any other as Python shows it.
    """
    import warnings

    with warnings.catch_warnings():
        shown = warnings.showwarning

        def show(message, category, filename, lineno, file=None, line=None):
            if issubclass(category, CacheWarning):
                print(f"fingerdesign: warning: {message}", file=sys.stderr)
            else:
                shown(message, category, filename, lineno, file, line)

        warnings.showwarning = show
        yield


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is, so that it leaves as it does on Ctrl-C.

    (A motion command stops the axes on its way out; a scan closes its files.)
    """


def _on_sigterm(signum, frame) -> None:
    raise Terminated("stopped (SIGTERM)")


_ctrl_c: list[int] = []  #: the Ctrl-Cs that came while a command ran


def _on_sigint(signum, frame) -> None:
    _ctrl_c.append(signum)  # (noted: Python may lose the KeyboardInterrupt, see below)
    raise KeyboardInterrupt


def _redelivered(hook):
    """``sys.unraisablehook`` that gives an ignored Ctrl-C back to the main thread.

    A KeyboardInterrupt raised inside a weak reference's callback or a finaliser is
    not raised: Python hands it to this hook and goes on (the command would run to its
    end). The signal is sent again to the main thread, by a thread of its own a moment
    later (sent from here, its handler would run inside this hook, ignored again; a
    real signal, not a simulated one, so that a sleep or a wait in the main thread ends).
    """

    def unraisable(info) -> None:
        if issubclass(info.exc_type, KeyboardInterrupt):
            import signal
            import threading
            import time

            main = threading.main_thread().ident

            def again() -> None:
                time.sleep(0.01)  # (the callback and this hook have returned by then)
                signal.pthread_kill(main, signal.SIGINT)

            threading.Thread(target=again, daemon=True).start()
        else:
            hook(info)

    return unraisable


@contextlib.contextmanager
def _terminable():
    """SIGTERM as :class:`Terminated` while a command runs (in the main thread only).

    And each Ctrl-C noted as it raises KeyboardInterrupt, where SIGINT is Python's own (a
    command started in the background ignores it, and still does), and given back where
    Python ignored it (:func:`_redelivered`).
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = signal.signal(signal.SIGTERM, _on_sigterm)
    _ctrl_c.clear()
    ctrl_c, hook = signal.getsignal(signal.SIGINT), sys.unraisablehook
    if ctrl_c is signal.default_int_handler:
        signal.signal(signal.SIGINT, _on_sigint)
        sys.unraisablehook = _redelivered(hook)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, before)
        signal.signal(signal.SIGINT, ctrl_c)
        sys.unraisablehook = hook


def _interrupted(err: BaseException) -> bool:
    """Whether a Ctrl-C is behind ``err``.

    An extension module interrupted while it loads (OCCT's bindings take seconds) raises
    ImportError in the KeyboardInterrupt's context, which the CAD build then reports as
    its own failure; some (numpy's import of datetime) raise one without it: a Ctrl-C
    noted while the command ran counts as well.
    """
    seen = set()
    while err is not None and id(err) not in seen:
        if isinstance(err, KeyboardInterrupt):
            return True
        seen.add(id(err))
        err = err.__cause__ or err.__context__
    return bool(_ctrl_c)


def run() -> None:
    """The ``fingerdesign`` program: :func:`main`, then exit with its status.

    What is left is frozen out of the collector first (``gc.freeze``): the interpreter's
    last collections would otherwise walk every object OCCT's bindings made, about half a
    second at each exit once build123d is imported. Files are closed by then.
    """
    import gc

    status = main()
    gc.freeze()
    sys.exit(status)
