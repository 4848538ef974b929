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
ARDUPILOT: tuple[Override, ...] = (
    Override(
        "VISO_DELAY_MS",
        10,
        4,  # MAV_PARAM_TYPE_INT16, AP_VisualOdom's
        "recorded with VISO_TYPE 0, where ArduPilot hides the VISO_ group; a mocap mission sets "
        "VISO_TYPE and then the firmware serves it (default 10 ms), which gcs check audits",
    ),
)

OVERRIDES: dict[str, tuple[Override, ...]] = {"px4": PX4, "ardupilot": ARDUPILOT}

# AUTOPILOT_VERSION capability flags the real firmware claims (recorded) and the simulated one
# does not, because it does not serve them; a client that trusted them would wait in vain.
CAPABILITIES_NOT_SERVED: dict[str, str] = {
    "MAV_PROTOCOL_CAPABILITY_FTP": "MAVLink FTP is answered with a NAK only (no files)",
    "MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET": "SET_ATTITUDE_TARGET is ignored",
    "MAV_PROTOCOL_CAPABILITY_MISSION_FENCE": "no fence upload: every mission list is empty",
    "MAV_PROTOCOL_CAPABILITY_MISSION_RALLY": "no rally upload: every mission list is empty",
    "MAV_PROTOCOL_CAPABILITY_TERRAIN": "no terrain data",
    "MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION": "MAV_CMD_DO_FLIGHTTERMINATION is unsupported",
    "MAV_PROTOCOL_CAPABILITY_COMPASS_CALIBRATION": "no compass to calibrate",
}
