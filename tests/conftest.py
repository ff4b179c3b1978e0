"""Shared test settings."""

import os

from hypothesis import HealthCheck, settings

# CI draws the same examples every run (a new counterexample should come from a
# developer's run, not block a landing at random); locally every run explores anew.
settings.register_profile(
    "ci",
    max_examples=int(os.environ.get("HYPOTHESIS_EXAMPLES", "60")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=bool(os.environ.get("CI")),
)
settings.load_profile("ci")


_MADE: list[str] = []  #: the cache directory this process made (and so removes)


def pytest_configure(config):
    """One section cache for the whole run, its own (never the user's): made by the
    controlling process, inherited by xdist's workers and every command the tests start."""
    if hasattr(config, "workerinput"):
        return
    import tempfile

    where = tempfile.mkdtemp(prefix="fingerdesign-cache-")
    os.environ["FINGERDESIGN_CACHE"] = where
    _MADE.append(where)


def pytest_unconfigure(config):
    import shutil

    while _MADE:
        shutil.rmtree(_MADE.pop(), ignore_errors=True)
