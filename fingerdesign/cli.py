"""The fingerdesign command line: thin, it parses, calls the library and prints."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import strainmodel as sm

from . import __version__
from ._demo import cad_checks, si_checks


def _fmt(check, res: dict) -> str:
    if "refused" in res:
        return f"refuses: {res['refused']}"
    v = res["value"]
    if check.unit == "strain":
        return f"{100 * v:9.4f} %  (bound {res['error_bound']:.1e}, {1e3 * res['seconds']:.1f} ms)"
    return f"{v:9.6f} {check.unit}  (bound {res['error_bound']:.1e})"


class _Progress:
    """A one-line progress bar on a terminal (stderr); silent when not on one."""

    def __init__(self, label: str, stream=None) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.on = bool(getattr(self.stream, "isatty", lambda: False)())

    def __call__(self, done: int, total: int) -> None:
        if not self.on:
            return
        n = 30 * done // max(total, 1)
        end = "\n" if done >= total else ""
        self.stream.write(f"\r{self.label} [{'#' * n}{'.' * (30 - n)}] {done}/{total}{end}")
        self.stream.flush()


def _predict_and_report(design, finger, out_html: Path, timings: bool = False) -> dict:
    import export

    from ._design import design_table
    from ._predict import predict

    pred = predict(design, finger=finger, progress=_Progress("scan image rows"))
    page = export.render_report(pred, design_table(design), timings=timings)
    export.atomic_write(out_html, page.encode("utf-8"))
    return {
        "report": str(out_html),
        "ghosts": pred.ghosts.note,
        "peak_strain": float(pred.curve.strain.max()),
        "depth_r_squared": pred.depth.r_squared,
        "best_groove_width_mm": pred.best_width,
    }


def cmd_predict(args) -> int:
    from ._design import load_design

    out = Path(args.out)
    if out.is_dir():
        raise ValueError(f"--out {str(out)!r} is a directory; give the report's file name")
    design = load_design(args.design)
    summary = _predict_and_report(design, None, out, timings=args.timings)
    print(
        json.dumps(summary, indent=2)
        if args.json
        else f"wrote {summary['report']}: "
        f"peak strain {summary['peak_strain']:.4g}; {summary['ghosts']}"
    )
    return 0


def cmd_demo(args) -> int:
    import export

    from ._cad import build
    from ._design import Design, Groove, design_table

    out = Path(args.out)
    export.check_options(0.01, "stl,3mf,step", out)
    checks = si_checks() + cad_checks()
    design = Design(groove=Groove(width=5.0, depth=2.0), name="groove5")
    finger = build(design)
    manifest = export.export_parts(
        finger.solids,
        out,
        tolerance=0.01,
        name=design.name,
        design=design_table(design),
    )
    summary = _predict_and_report(design, finger, out / "report.html")
    files = sorted(
        str(out / e["file"]) for rec in manifest["parts"].values() for e in rec["files"].values()
    )
    files += sorted(str(out / e["file"]) for e in manifest["files"].values())
    files.append(str(out / f"{design.name}.manifest.json"))
    if args.json:
        print(
            json.dumps(
                {"checks": [c.as_dict() for c in checks], "files": files, "prediction": summary},
                indent=2,
            )
        )
        return 0
    print("fingerdesign demo: the SI's reference scenes by every solver method, then the")
    print("same scenes on a cross-section of the 5 mm groove finger built in build123d\n")
    for c in checks:
        exp = f"{100 * c.expected:.4f} %" if c.unit == "strain" else f"{c.expected:g} {c.unit}"
        print(f"{c.name}\n  reference: {exp}")
        for method, res in c.results.items():
            print(f"  {method:12s} {_fmt(c, res)}")
        print()
    print(f"The default finger ({design.name}): built, exported and predicted:")
    for f in files:
        print(f"  {f}")
    print(f"  {summary['report']}  (open it in a browser)")
    print(f"  peak strain {summary['peak_strain']:.4g}; {summary['ghosts']}")
    return 0


def cmd_build(args) -> int:
    import export

    from ._cad import build
    from ._design import design_table, load_design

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


def cmd_sim(args) -> int:
    """Start the virtual rig and print its port, so any G-code sender can drive it."""
    import time

    import rig

    sim = rig.VirtualController(dialect=args.dialect, speedup=args.speedup).start()
    try:
        info = {"motion_port": sim.port, "dialect": args.dialect}
        print(
            json.dumps(info)
            if args.json
            else f"virtual {args.dialect} controller on {sim.port} (Ctrl-C to stop)",
            flush=True,
        )
        deadline = time.monotonic() + args.seconds if args.seconds else None
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.1)
    except KeyboardInterrupt:
        pass
    finally:
        sim.stop()
    return 0


def _mm(text: str) -> float:
    try:
        return float(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"{text!r} is not a length in mm") from err


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="fingerdesign",
        description="Design fingertips that filter surface features for a strain sensor.",
    )
    p.add_argument("--version", action="version", version=f"fingerdesign {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    demo = sub.add_parser(
        "demo", help="the main job on the built-in default: SI checks, build, export, report"
    )
    demo.add_argument(
        "--out",
        default="fingerdesign-demo",
        help="directory for the files (default: ./fingerdesign-demo)",
    )
    demo.add_argument("--json", action="store_true", help="print machine-readable results")
    demo.set_defaults(func=cmd_demo)
    pr = sub.add_parser("predict", help="predict a design's response and write the HTML report")
    pr.add_argument("design", help="design file (TOML), e.g. examples/groove5.toml")
    pr.add_argument("--out", required=True, help="the report's file, e.g. report.html")
    pr.add_argument("--json", action="store_true", help="print a machine-readable summary")
    pr.add_argument(
        "--timings",
        action="store_true",
        help="add wall times to the methods table (the report then varies)",
    )
    pr.set_defaults(func=cmd_predict)
    sm_ = sub.add_parser("sim", help="start the virtual rig and print its port paths")
    sm_.add_argument("--dialect", choices=["grbl", "marlin"], default="grbl")
    sm_.add_argument(
        "--speedup", type=float, default=1.0, help="simulated seconds per real second (default 1)"
    )
    sm_.add_argument(
        "--seconds",
        type=float,
        default=0.0,
        help="stop after this long (default: run until Ctrl-C)",
    )
    sm_.add_argument("--json", action="store_true", help="print the ports as JSON")
    sm_.set_defaults(func=cmd_sim)
    b = sub.add_parser("build", help="build a design and export its parts (STL, 3MF, STEP)")
    b.add_argument("design", help="design file (TOML), e.g. examples/groove5.toml")
    b.add_argument("--out", required=True, help="directory to write into")
    b.add_argument(
        "--tolerance",
        type=_mm,
        default=0.01,
        metavar="MM",
        help="absolute chord error of the meshes, mm (default 0.01)",
    )
    b.add_argument(
        "--formats", default="stl,3mf,step", help="comma-separated: stl, 3mf, step (default: all)"
    )
    b.add_argument("--json", action="store_true", help="print the manifest as JSON")
    b.set_defaults(func=cmd_build)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (sm.StrainModelError, ValueError, OSError) as err:  # expected: one line, status 2
        print(f"fingerdesign: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
