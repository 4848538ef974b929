"""Test-wide setup: MAVLink 2 before pymavlink is imported anywhere, hypothesis profiles."""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


import pytest  # noqa: E402

from tests.sitl_ports import enabled, hold_sitl_ports  # noqa: E402


@pytest.fixture(scope="session", autouse=True)
def _sitl_ports_held() -> object:
    """Every test runs while the lab's SITL ports are taken (see ``tests/sitl_ports.py``)."""
    if not enabled():
        yield None
        return
    with hold_sitl_ports() as held:
        yield held
