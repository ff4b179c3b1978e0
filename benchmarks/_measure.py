"""What the benchmarks share: timing a run and tracing the memory of another."""

from __future__ import annotations

import time
import tracemalloc


def timed(fn):
    """(wall time of one run in s, peak traced memory of another in bytes, its result).

    Two runs, because tracing slows a run down.
    """
    t = time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return dt, peak, out
