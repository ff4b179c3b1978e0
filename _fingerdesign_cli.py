"""The ``fingerdesign`` command's first step: a Ctrl-C while it loads is one line too.

The console script imports this module, which loads nothing of the project's, and only
then the command line (:mod:`fingerdesign.cli`: its packages take a few tenths of a
second to import). A Ctrl-C in that time, or before the command's own handling begins,
ends the program as the command does for a Ctrl-C: one line on stderr, status 130 (an
interrupted import would otherwise print its traceback).
"""

import sys


def run() -> None:
    """Import the command line and run it (:func:`fingerdesign.cli.run`)."""
    try:
        from fingerdesign.cli import run as command

        command()
    except KeyboardInterrupt:
        print("fingerdesign: stopped (Ctrl-C)", file=sys.stderr)
        sys.exit(130)
