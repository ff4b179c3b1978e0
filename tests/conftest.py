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


def pytest_configure(config):
    """One section cache for the whole run, its own (never the user's): made by the
    controlling process, inherited by xdist's workers and every command the tests start."""
    if hasattr(config, "workerinput") or "FINGERDESIGN_TEST_CACHE" in os.environ:
        return
    import tempfile

    where = tempfile.mkdtemp(prefix="fingerdesign-cache-")
    os.environ["FINGERDESIGN_CACHE"] = os.environ["FINGERDESIGN_TEST_CACHE"] = where


def pytest_unconfigure(config):
    if hasattr(config, "workerinput"):
        return
    where = os.environ.pop("FINGERDESIGN_TEST_CACHE", None)
    if where:
        import shutil

        shutil.rmtree(where, ignore_errors=True)
        os.environ.pop("FINGERDESIGN_CACHE", None)
