"""Test-wide setup: MAVLink 2 before pymavlink is imported anywhere, hypothesis profiles."""

from __future__ import annotations

import os
from collections.abc import Iterator

os.environ.setdefault("MAVLINK20", "1")

from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


import pytest  # noqa: E402

from tests.sitl_ports import PortHolder, enabled, hold_sitl_ports  # noqa: E402


@pytest.fixture(scope="session")
def _sitl_port_holder() -> Iterator[PortHolder | None]:
    if not enabled():
        yield None
        return
    with hold_sitl_ports() as holder:
        yield holder


@pytest.fixture(autouse=True)
def _sitl_ports_held(_sitl_port_holder: PortHolder | None) -> None:
    """Every test runs while the lab's SITL ports are taken (see ``tests/sitl_ports.py``)."""
    if _sitl_port_holder is not None:
        _sitl_port_holder.refresh()
