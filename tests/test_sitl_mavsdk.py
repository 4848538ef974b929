"""MAVSDK (an independent MAVLink client, libmavsdk) accepts simulated vehicles as PX4."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

from gcs.config.mission import MissionConfig
from gcs.mission.dry_run_fleet import mission_fleet
from sitl.config import VehicleSim
from sitl.fleet import Fleet, VehicleSpec
from sitl.testing import free_udp_ports, wait_until
from spacetime.clock import ScaledClock

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import Autopilot, ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.action import Action  # noqa: E402
from mavsdk.plugins.offboard import Offboard, VelocityNedYaw  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode, LandedState, Telemetry  # noqa: E402

pytestmark = pytest.mark.slow
# MAVSDK streams offboard setpoints at 20 Hz wall time; x5 keeps that at 4 Hz of sim time,
# above PX4's 2 Hz requirement and well inside COM_OF_LOSS_T.
SPEED = 5.0
FIELD_PX4 = Path(__file__).resolve().parents[1] / "mission_configs" / "missions" / "field-px4.yaml"


@pytest.fixture
def client() -> Iterator[Mavsdk]:
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        yield sdk
    finally:
        sdk.destroy()


def _down_is(tel: Telemetry, pred: Callable[[float], bool]) -> Callable[[], bool]:
    return lambda: pred(tel.position_velocity_ned().position.down_m)


def _east_is(tel: Telemetry, pred: Callable[[float], bool]) -> Callable[[], bool]:
    return lambda: pred(tel.position_velocity_ned().position.east_m)


def _disarmed(tel: Telemetry) -> Callable[[], bool]:
    return lambda: not tel.armed()


def _is_px4(system: Any) -> Callable[[], bool]:
    return lambda: bool(system.autopilot_type() == Autopilot.PX4)


def _systems(sdk: Mavsdk, count: int, timeout: float = 5.0) -> list:
    assert wait_until(lambda: sdk.system_count() >= count, timeout), "systems discovered"
    systems = sdk.get_systems()
    assert wait_until(lambda: all(s.has_autopilot() for s in systems), timeout)
    return systems


def test_mavsdk_arms_takes_off_flies_offboard_lands(client: Mavsdk) -> None:
    gcs_port, src = free_udp_ports(2)
    spec = VehicleSpec("alpha", "px4", 1, f"udpin:127.0.0.1:{gcs_port}", (0.0, 0.0))
    spec = VehicleSpec(spec.name, spec.autopilot, 1, spec.link, sim=VehicleSim(local_port=src))
    with Fleet([spec], clock=ScaledClock(SPEED)) as fleet:
        client.add_any_connection(f"udpin://127.0.0.1:{gcs_port}")
        (system,) = _systems(client, 1)
        assert wait_until(_is_px4(system), 2.0)
        action, tel, off = Action(system), Telemetry(system), Offboard(system)
        assert wait_until(lambda: tel.flight_mode() == FlightMode.HOLD, 3.0)
        action.arm()
        assert wait_until(tel.armed, 2.0)
        action.takeoff()
        assert wait_until(lambda: tel.position_velocity_ned().position.down_m < -2.3, 5.0)
        north0 = tel.position_velocity_ned().position.north_m
        off.set_velocity_ned(VelocityNedYaw(1.5, 0.0, 0.0, 0.0))
        off.start()
        assert wait_until(lambda: tel.flight_mode() == FlightMode.OFFBOARD, 2.0)
        assert wait_until(
            lambda: tel.position_velocity_ned().position.north_m > north0 + 2.0, 4.0
        ), "MAVSDK sees the vehicle move north"
        assert tel.position_velocity_ned().velocity.north_m_s == pytest.approx(1.5, abs=0.2)
        off.stop()
        action.land()
        assert wait_until(lambda: not tel.armed(), 8.0), "PX4 disarms after landing"
        assert tel.landed_state() == LandedState.ON_GROUND
        assert fleet["alpha"].state().position[2] == pytest.approx(0.0, abs=1e-6)


def test_mavsdk_flies_three_vehicles_on_one_connection(client: Mavsdk) -> None:
    gcs_port, src = free_udp_ports(2)
    link = f"udpin:127.0.0.1:{gcs_port}"
    starts = {1: (0.0, 0.0), 2: (0.0, 3.0), 3: (0.0, -3.0)}
    specs = [
        VehicleSpec(f"v{i}", "px4", i, link, starts[i], VehicleSim(local_port=src)) for i in starts
    ]
    # Each vehicle gets its own direction; a vehicle obeying another's setpoints would show it.
    wanted = {1: (1.5, 0.0), 2: (0.0, 1.5), 3: (-1.5, 0.0)}
    with Fleet(specs, clock=ScaledClock(SPEED)) as fleet:
        client.add_any_connection(f"udpin://127.0.0.1:{gcs_port}")
        systems = _systems(client, 3)
        by_id = {}
        for s in systems:
            tel = Telemetry(s)
            assert wait_until(_down_is(tel, lambda d: d == 0.0), 2.0)
            assert wait_until(_is_px4(s), 2.0)
            by_id[s.get_system_id()] = (Action(s), tel, Offboard(s))
        assert sorted(by_id) == [1, 2, 3]
        for action, _, _ in by_id.values():
            action.arm()
            action.takeoff()
        for _, tel, _ in by_id.values():
            assert wait_until(_down_is(tel, lambda d: d < -2.3), 5.0)
        before = {i: fleet[f"v{i}"].state().position for i in by_id}
        for i, (_, _, off) in by_id.items():
            vn, ve = wanted[i]
            off.set_velocity_ned(VelocityNedYaw(vn, ve, 0.0, 0.0))
            off.start()
        time.sleep(1.0)
        for i in by_id:
            st = fleet[f"v{i}"].state()
            assert st.mode == "OFFBOARD"
            dn = st.position[0] - before[i][0]
            de = st.position[1] - before[i][1]
            vn, ve = wanted[i]
            # Displacement along its own command, nothing across it.
            assert dn * vn + de * ve > 2.0, (i, dn, de)
            assert abs(dn * ve - de * vn) < 0.3, (i, dn, de)
        for action, _, off in by_id.values():
            off.stop()
            action.land()
        for _, tel, _ in by_id.values():
            assert wait_until(_disarmed(tel), 8.0)


def field_mission_on_one_port(gcs_port: int, src_ports: list[int]) -> MissionConfig:
    """``field-px4.yaml`` (its three vehicles, map starts, site and parameters) with every
    vehicle sending to one ground-station port from its own source port, as three PX4 SITL
    instances do towards the one GCS port they all know (each a socket of its own: the three
    spellings of the loopback address keep the simulator from sharing one)."""
    raw = yaml.safe_load(FIELD_PX4.read_text(encoding="utf-8"))
    hosts = ("udpin:127.0.0.1", "udpin:localhost", "udp:127.0.0.1")
    for (name, v), host, src in zip(raw["vehicles"].items(), hosts, src_ports, strict=True):
        v["link"] = f"{host}:{gcs_port}"
        v["sim"] = {**v.get("sim", {}), "local_port": src}
        raw["vehicles"][name] = v
    return MissionConfig.model_validate(raw)


def test_mavsdk_addresses_each_field_vehicle_on_one_connection(client: Mavsdk) -> None:
    """MAVSDK sends every message to every address it heard on a connection: each simulated
    vehicle must take only what is addressed to its system id. One vehicle is armed while the
    others stay disarmed, then each flies its own direction while the others keep theirs."""
    gcs_port, *srcs = free_udp_ports(4)
    m = field_mission_on_one_port(gcs_port, srcs)
    names = {v.sysid: n for n, v in m.vehicles.items()}
    wanted = {1: (1.5, 0.0), 2: (0.0, 1.5), 3: (-1.5, 0.0)}
    with mission_fleet(m, clock=ScaledClock(SPEED)) as fleet:
        client.add_any_connection(f"udpin://127.0.0.1:{gcs_port}")
        systems = _systems(client, 3)
        by_id = {}
        for s in systems:
            assert wait_until(_is_px4(s), 2.0)
            by_id[s.get_system_id()] = (Action(s), Telemetry(s), Offboard(s))
        assert sorted(by_id) == [1, 2, 3]
        # each vehicle's local frame is its own (its EKF origin where it stands), though they
        # stand 3.8 m apart: MAVSDK's per-system telemetry comes from the right vehicle
        for _, tel, _ in by_id.values():
            assert wait_until(_east_is(tel, lambda e: abs(e) < 0.5), 3.0)
        by_id[2][0].arm()
        assert wait_until(by_id[2][1].armed, 2.0)
        time.sleep(0.5)
        assert [fleet[names[i]].state().armed for i in (1, 2, 3)] == [False, True, False]
        # ... though the arm command reached every socket: addressed to a system not behind it
        assert fleet.wire_counts["not_ours"] > 0
        for i in (1, 3):
            by_id[i][0].arm()
        for i, (action, tel, _) in by_id.items():
            assert wait_until(tel.armed, 2.0), i
            action.takeoff()
        for _, tel, _ in by_id.values():
            assert wait_until(_down_is(tel, lambda d: d < -2.3), 6.0)
        before = {i: fleet[names[i]].state().position for i in by_id}
        for i, (_, _, off) in by_id.items():
            off.set_velocity_ned(VelocityNedYaw(*wanted[i], 0.0, 0.0))
            off.start()
        time.sleep(1.0)
        for i in by_id:
            st = fleet[names[i]].state()
            assert st.mode == "OFFBOARD", (i, st.mode)
            dn, de = st.position[0] - before[i][0], st.position[1] - before[i][1]
            vn, ve = wanted[i]
            assert dn * vn + de * ve > 2.0, (i, dn, de)  # along its own command ...
            assert abs(dn * ve - de * vn) < 0.3, (i, dn, de)  # ... and nothing across it
        for action, _, off in by_id.values():
            off.stop()
            action.land()
        for _, tel, _ in by_id.values():
            assert wait_until(_disarmed(tel), 10.0)
