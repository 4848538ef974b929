"""What a vehicle is doing, in one word an operator can trust, for the live view and the summary.

The failsafe state machine says ``flying`` for every vehicle it has not held, landed or dropped,
including one standing disarmed on the ground; telemetry alone does not know about failsafes.
This module puts the two together so neither table claims more than is known.
"""

from __future__ import annotations

from gcs.link.vehicle_state import VehicleState
from gcs.mission.failsafe import Status


def activity(state: VehicleState, failsafe: Status, heard: bool) -> str:
    """``never heard``, ``landed``, ``on ground, armed``, ``holding``, ``landing``, ``dropped``
    or ``flying``: the failsafe's state where it acted, else what telemetry shows."""
    if not heard:
        return "never heard"
    if failsafe is Status.DROPPED:
        return "dropped"
    if state.landed:
        return "on ground, armed" if state.armed else "landed"
    if failsafe is not Status.FLYING:
        return failsafe.value
    return "flying" if state.armed else "airborne, disarmed"
