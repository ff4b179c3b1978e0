"""The fingerdesign command line: thin, it parses, calls the library and prints."""

from __future__ import annotations

import argparse
import json
import sys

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


def cmd_demo(args) -> int:
    checks = si_checks() + cad_checks()
    if args.json:
        print(json.dumps({"checks": [c.as_dict() for c in checks]}, indent=2))
        return 0
    print("fingerdesign demo: the SI's reference scenes by every solver method, then the")
    print("same scenes on a cross-section of the 5 mm groove finger built in build123d\n")
    for c in checks:
        exp = f"{100 * c.expected:.4f} %" if c.unit == "strain" else f"{c.expected:g} {c.unit}"
        print(f"{c.name}\n  reference: {exp}")
        for method, res in c.results.items():
            print(f"  {method:12s} {_fmt(c, res)}")
        print()
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="fingerdesign",
        description="Design fingertips that filter surface features for a strain sensor.",
    )
    p.add_argument("--version", action="version", version=f"fingerdesign {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    demo = sub.add_parser("demo", help="run the main job on the built-in default and print it")
    demo.add_argument("--json", action="store_true", help="print machine-readable results")
    demo.set_defaults(func=cmd_demo)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (sm.StrainModelError, ValueError, OSError) as err:
        print(f"fingerdesign: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
