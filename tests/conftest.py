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
