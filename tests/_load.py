"""A busy machine, made by a test: processes that spin until the test is done with them.

Two per core by default (the load under which a rig paced by the wall clock lost frames
and recorded wrong images): a test that must give the same answer on a busy machine as
on a quiet one runs its work once inside :func:`cpu_hogs` and once outside.
"""

import contextlib
import os
import subprocess
import sys


@contextlib.contextmanager
def cpu_hogs(per_core: int = 2):
    """``per_core`` busy processes per core while the block runs (killed after it)."""
    n = per_core * (os.cpu_count() or 1)
    hogs = [
        subprocess.Popen([sys.executable, "-c", "while True: pass"], start_new_session=True)
        for _ in range(n)
    ]
    try:
        yield n
    finally:
        for h in hogs:
            h.kill()
        for h in hogs:
            h.wait()
