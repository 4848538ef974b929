"""pymavlink flies simulated PX4 and ArduPilot vehicles over real loopback sockets."""

from __future__ import annotations

import math
import time

import pytest
from pymavlink import mavutil

from gcs.config.mission import MissionConfig
from gcs.mission.dry_run_fleet import mission_fleet
from sitl.personality_ardupilot import COPTER_MODE_GUIDED
from sitl.personality_px4 import PX4_CUSTOM_MAIN_MODE_OFFBOARD, px4_custom_mode
from sitl.testing import Gcs, VelocityStream, free_tcp_port, free_udp_ports, wait_until
from spacetime.clock import ScaledClock

M = mavutil.mavlink
CUSTOM = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
pytestmark = pytest.mark.slow


def mission(vehicles: dict[str, dict]) -> MissionConfig:
    return MissionConfig.model_validate(
        {
            "fileversion": 1,
            "name": "sitl-test",
            "world": {
                "arena": {"north": [-20, 20], "east": [-20, 20], "ceiling": 30},
                "path": {"waypoints": [[0, 0]]},
            },
            "vehicles": vehicles,
        }
    )


def test_px4_arm_takeoff_offboard_failsafe_land() -> None:
    gcs_port, src_port = free_udp_ports(2)
    m = mission(
        {
            "alpha": {
                "autopilot": "px4",
                "link": f"udpin:127.0.0.1:{gcs_port}",
                "sysid": 1,
                "start": [0, 0],
                "sim": {"local_port": src_port},
            }
        }
    )
    speed = 10.0
    with (
        mission_fleet(m, clock=ScaledClock(speed)) as fleet,
        Gcs(f"udpin:127.0.0.1:{gcs_port}") as gcs,
    ):
        hb = gcs.heartbeat_from(1)
        assert hb is not None and hb.autopilot == M.MAV_AUTOPILOT_PX4
        assert hb.type == M.MAV_TYPE_QUADROTOR
        assert gcs.command(1, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        nan = math.nan
        result = gcs.command(1, M.MAV_CMD_NAV_TAKEOFF, nan, 0, 0, nan, nan, nan, nan)
        assert result == M.MAV_RESULT_ACCEPTED
        # NaN altitude: PX4 climbs to MIS_TAKEOFF_ALT (2.5 m) and then holds.
        pos = gcs.recv("LOCAL_POSITION_NED", 5.0, lambda p: p.z < -2.3)
        assert pos is not None
        assert wait_until(lambda: fleet["alpha"].state().mode == "AUTO_LOITER", 3.0)
        # No setpoint stream yet: OFFBOARD is refused the PX4 way.
        offboard = (CUSTOM, PX4_CUSTOM_MAIN_MODE_OFFBOARD, 0)
        assert gcs.command(1, M.MAV_CMD_DO_SET_MODE, *offboard) == (
            M.MAV_RESULT_TEMPORARILY_REJECTED
        )
        stream = VelocityStream(gcs, 1, (2.0, 0.0, 0.0), hz=50).start()
        # PX4 wants the stream seen for a while first; on a loaded machine the stream thread
        # may take longer than planned to get there, so ask again within a bounded wait.
        assert wait_until(
            lambda: gcs.command(1, M.MAV_CMD_DO_SET_MODE, *offboard) == M.MAV_RESULT_ACCEPTED,
            10.0,
        )
        hb = gcs.recv("HEARTBEAT", 2.0, lambda h: h.custom_mode == px4_custom_mode(6))
        assert hb is not None
        start_n = fleet["alpha"].state().position[0]
        moved = gcs.recv("LOCAL_POSITION_NED", 2.0, lambda p: p.x > start_n + 2.0 and p.vx > 1.0)
        assert moved is not None
        stream.stop()
        # Stop streaming: after COM_OF_LOSS_T (1 s sim) PX4 runs COM_OBL_RC_ACT=0 (Position).
        assert wait_until(lambda: fleet["alpha"].state().mode == "POSCTL", 3.0)
        fs = [e for e in fleet.events if e.kind == "failsafe"]
        assert fs, "failsafe event"
        delay = fs[-1].time - fleet["alpha"].vehicle.last_setpoint_time
        # Fires once COM_OF_LOSS_T has passed, within one simulator tick of it.
        assert 1.0 <= delay <= 1.1, delay
        text = gcs.recv("STATUSTEXT", 2.0, lambda s: "Failsafe" in s.text)
        assert text is not None
        assert gcs.command(1, M.MAV_CMD_NAV_LAND) == M.MAV_RESULT_ACCEPTED
        ext = gcs.recv(
            "EXTENDED_SYS_STATE", 5.0, lambda s: s.landed_state == M.MAV_LANDED_STATE_LANDING
        )
        assert ext is not None
        # PX4 disarms COM_DISARM_LAND (2 s) after touchdown.
        disarmed = gcs.recv(
            "HEARTBEAT",
            10.0,
            lambda h: h.get_srcSystem() == 1 and not h.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED,
        )
        assert disarmed is not None
        assert fleet["alpha"].state().position[2] == pytest.approx(0.0, abs=1e-6)


def test_ardupilot_guided_takeoff_velocity_land_over_tcp() -> None:
    port = free_tcp_port()
    m = mission(
        {
            "bravo": {
                "autopilot": "ardupilot",
                "link": f"tcp:127.0.0.1:{port}",
                "sysid": 7,
                "start": [1, 1],
            }
        }
    )
    with mission_fleet(m, clock=ScaledClock(10)) as fleet, Gcs(f"tcp:127.0.0.1:{port}") as gcs:
        hb = gcs.heartbeat_from(7)
        assert hb is not None and hb.autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA
        # Takeoff outside GUIDED / disarmed: ArduPilot answers FAILED.
        assert gcs.command(7, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 3) == M.MAV_RESULT_FAILED
        assert gcs.command(7, M.MAV_CMD_DO_SET_MODE, CUSTOM, COPTER_MODE_GUIDED) == 0
        assert gcs.command(7, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        assert gcs.command(7, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 3) == 0
        up = gcs.recv("GLOBAL_POSITION_INT", 5.0, lambda g: g.relative_alt > 2900)
        assert up is not None
        e0 = fleet["bravo"].state().position[1]
        t_end = time.monotonic() + 0.4
        while time.monotonic() < t_end:
            gcs.velocity(7, 0.0, 1.5, 0.0)
            time.sleep(0.05)
        moved = gcs.recv("LOCAL_POSITION_NED", 2.0, lambda p: p.y > e0 + 1.0)
        assert moved is not None
        assert gcs.command(7, M.MAV_CMD_NAV_LAND) == M.MAV_RESULT_ACCEPTED
        down = gcs.recv(
            "HEARTBEAT",
            10.0,
            lambda h: h.get_srcSystem() == 7 and not h.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED,
        )
        assert down is not None
        assert fleet["bravo"].state().mode == "LAND"
