"""The simulator's origin and home, field by field against the real-firmware recordings.

``<clone>/../shared/golden/*/connect-vehicle-N.tlog`` hold what PX4 v1.16 SIH and ArduCopter 4.7
SITL answered when a GCS asked for HOME_POSITION and GPS_GLOBAL_ORIGIN
(MAV_CMD_REQUEST_MESSAGE). A simulated vehicle standing where the recorded one stood must answer
the same way: the same fields, in the same order relative to its COMMAND_ACK, with the same
values within GPS noise, and its LOCAL_POSITION_NED near (0, 0) because its frame starts at its
own origin.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink import mavutil

from sitl.config import SimSection, WorldOrigin
from sitl.fleet import Fleet, VehicleSpec
from sitl.geo import geodetic_to_ned
from sitl.testing import as_received, run_for
from spacetime.clock import ManualClock

M = mavutil.mavlink
GOLDEN = Path(__file__).resolve().parents[1].parent / "shared" / "golden"
FOLDERS = {"px4": "px4-1.16.0-sih", "ardupilot": "ardupilot-copter-4.7.0-dev-sitl"}
HOMES = {"px4": (47.397742, 8.545594, 488.0), "ardupilot": (-35.363261, 149.165230, 584.0)}
GPS_NOISE_M = 0.5  # the recorded origins and homes lie this close to the configured homes

pytestmark = pytest.mark.skipif(
    not GOLDEN.is_dir(), reason=f"the real-firmware recordings are not here ({GOLDEN})"
)


def recorded(firmware: str, index: int) -> list[Any]:
    path = GOLDEN / FOLDERS[firmware] / f"connect-vehicle-{index + 1}.tlog"
    if not path.is_file():
        pytest.skip(f"recording {path} is missing")
    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    out = []
    while (m := conn.recv_match()) is not None:
        out.append(m)
    conn.close()
    return out


def first(msgs: list[Any], mtype: str) -> Any:
    return next(m for m in msgs if m.get_type() == mtype)


def fleet_at(firmware: str, index: int) -> Fleet:
    lat, lon, alt = HOMES[firmware]
    east = geodetic_to_ned(lat, lon + 0.00005 * index, alt, lat, lon, alt)[1]
    spec = VehicleSpec("v", firmware, index + 1, "udpin:127.0.0.1:1", start_ne=(0.0, east))
    sim = SimSection(origin=WorldOrigin(lat_deg=lat, lon_deg=lon, alt_m=alt))
    return Fleet([spec], clock=ManualClock(), sim=sim, network=False)


def distance_m(a: Any, b: Any, lat_f: str, lon_f: str) -> float:
    """Horizontal distance between two messages' positions (degE7 fields), m."""
    lat0 = getattr(a, lat_f) * 1e-7
    n, e, _ = geodetic_to_ned(
        getattr(b, lat_f) * 1e-7, getattr(b, lon_f) * 1e-7, 0, lat0, getattr(a, lon_f) * 1e-7, 0
    )
    return math.hypot(n, e)


def ask(fleet: Fleet, msg_id: int) -> list[str]:
    fleet.deliver(
        "v", as_received(M.MAVLink_command_long_message(1, 1, 512, 0, msg_id, 0, 0, 0, 0, 0, 0))
    )
    return [m.get_type() for m in fleet.take_sent("v")]


@pytest.mark.parametrize("firmware", sorted(FOLDERS))
@pytest.mark.parametrize("index", [0, 1, 2])
def test_origin_and_home_answer_like_the_recording(firmware: str, index: int) -> None:
    rec = recorded(firmware, index)
    fleet = fleet_at(firmware, index)
    run_for(fleet, 3.0)
    fleet.take_sent("v")
    gcs_hb = as_received(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, 8, 0, 0, 0, 3))
    fleet.deliver("v", gcs_hb)
    unasked = [m.get_type() for m in fleet.take_sent("v")]
    # ArduPilot volunteers origin and home when a GCS appears; PX4 does not
    rec_unasked = {m.get_type() for m in rec[:5]} & {"GPS_GLOBAL_ORIGIN", "HOME_POSITION"}
    assert set(unasked) & {"GPS_GLOBAL_ORIGIN", "HOME_POSITION"} == rec_unasked

    # answer before or after the COMMAND_ACK, as the firmware does
    # (the answer is the recording's last GPS_GLOBAL_ORIGIN: ArduPilot's first one was unasked)
    ack_at = next(i for i, m in enumerate(rec) if m.get_type() == "COMMAND_ACK")
    answer_at = max(i for i, m in enumerate(rec) if m.get_type() == "GPS_GLOBAL_ORIGIN")
    before = {"GPS_GLOBAL_ORIGIN", "HOME_POSITION"} if answer_at < ack_at else set()
    for msg_id, mtype in (
        (M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, "GPS_GLOBAL_ORIGIN"),
        (M.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION"),
    ):
        sent = ask(fleet, msg_id)
        assert mtype in sent and "COMMAND_ACK" in sent
        assert (sent.index(mtype) < sent.index("COMMAND_ACK")) == (mtype in before), (sent, before)

    fleet.deliver(
        "v", as_received(M.MAVLink_command_long_message(1, 1, 512, 0, 49, 0, 0, 0, 0, 0, 0))
    )
    fleet.deliver(
        "v", as_received(M.MAVLink_command_long_message(1, 1, 512, 0, 242, 0, 0, 0, 0, 0, 0))
    )
    run_for(fleet, 1.0)
    sim = fleet.take_sent("v")
    for mtype in ("GPS_GLOBAL_ORIGIN", "HOME_POSITION", "LOCAL_POSITION_NED", "GPS_RAW_INT"):
        mine, real = first(sim, mtype), first(rec, mtype)
        assert mine.get_fieldnames() == real.get_fieldnames(), mtype
    o_sim, o_rec = first(sim, "GPS_GLOBAL_ORIGIN"), first(rec, "GPS_GLOBAL_ORIGIN")
    assert distance_m(o_sim, o_rec, "latitude", "longitude") < GPS_NOISE_M
    assert abs(o_sim.altitude - o_rec.altitude) / 1000 < GPS_NOISE_M
    h_sim, h_rec = first(sim, "HOME_POSITION"), first(rec, "HOME_POSITION")
    assert distance_m(h_sim, h_rec, "latitude", "longitude") < GPS_NOISE_M
    # home's x, y, z are in the vehicle's own frame: small, like the firmware's
    for h in (h_sim, h_rec):
        assert math.hypot(h.x, h.y) < GPS_NOISE_M
    # the attitude at home: PX4 a unit quaternion, ArduPilot NaN
    assert all(math.isnan(q) for q in h_rec.q) == all(math.isnan(q) for q in h_sim.q)
    if not math.isnan(h_sim.q[0]):
        assert np.linalg.norm(h_sim.q) == pytest.approx(1.0)
    # the local frame starts at the vehicle's own origin, 0-9 m from the others'
    for lp in (first(sim, "LOCAL_POSITION_NED"), first(rec, "LOCAL_POSITION_NED")):
        assert math.hypot(lp.x, lp.y) < 0.4
    assert first(sim, "GPS_RAW_INT").fix_type == first(rec, "GPS_RAW_INT").fix_type
