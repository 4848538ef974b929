"""Test-wide setup: MAVLink 2 before pymavlink is imported anywhere, hypothesis profiles."""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
