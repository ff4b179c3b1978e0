"""The command line as a child process that a test's Ctrl-C (SIGINT) reaches.

A shell that runs the suite in the background ignores SIGINT in what it starts (as
non-interactive shells do for `cmd &`), and an ignored signal stays ignored in every
child: a SIGINT sent by a test would then do nothing. The child therefore installs
Python's own handler before it runs the command.
"""

import sys

CLI = [
    sys.executable,
    "-c",
    "import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
    "sys.argv[0] = 'fingerdesign'; runpy.run_module('fingerdesign', run_name='__main__')",
]
