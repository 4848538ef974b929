"""Where the simulated vehicle deliberately differs from the recorded factory parameters.

The reference tables (``sitl.reference``) are what the real firmware served; each entry here
changes one value (or adds a parameter the recording lacks) and says why. Keep the list short:
a simulator kinder than the real vehicle is a bug, so an override must make the simulation
*honour* something (or be no kinder), never hide a firmware behaviour.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Override:
    """One parameter the simulator serves differently from the recording, and why."""

    name: str
    value: float
    type: int | None  # MAV_PARAM_TYPE for a parameter the recording lacks; None = recorded type
    reason: str


PX4: tuple[Override, ...] = ()
ARDUPILOT: tuple[Override, ...] = ()

OVERRIDES: dict[str, tuple[Override, ...]] = {"px4": PX4, "ardupilot": ARDUPILOT}
