"""Simulator settings that a mission file may carry (``sim:`` and ``vehicles.NAME.sim:``).

Placeholder: the simulator work fills these in (faults, noise, wind, indoor mode...).
"""

from __future__ import annotations

from gcs.config.loader import FrozenModel


class VehicleSim(FrozenModel):
    """Per-vehicle simulator settings."""


class SimSection(FrozenModel):
    """Fleet-wide simulator settings."""
