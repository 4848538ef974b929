"""Physics, world contacts, parameters and simulator config: invariants and clear errors."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcs.mission.dry_run_fleet import mission_fleet
from sitl import physics
from sitl.config import LimitsConfig, VehicleSim, resolve_signing_key
from sitl.fleet import Fleet, VehicleSpec
from sitl.params import INT32, decode_bytewise, encode_bytewise
from sitl.world import contacts
from spacetime.clock import ManualClock
from spacetime.world import World

LIM = LimitsConfig()


def limits(n: int) -> physics.Limits:
    def full(v: float) -> np.ndarray:
        return np.full(n, v)

    return physics.Limits(
        max_xy=full(LIM.max_speed_xy_m_s),
        max_up=full(LIM.max_speed_up_m_s),
        max_down=full(LIM.max_speed_down_m_s),
        max_acc=full(LIM.max_accel_m_s2),
        max_yaw_rate=full(np.radians(LIM.max_yaw_rate_deg_s)),
        kp=full(LIM.pos_gain),
        kv=full(LIM.vel_gain),
        drag=full(LIM.drag_per_s),
    )


def state(pos: np.ndarray) -> physics.State:
    n = len(pos)
    return physics.State(pos, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n), np.zeros(n))


finite = st.floats(-50, 50, allow_nan=False)


@given(st.lists(st.tuples(finite, finite, finite), min_size=1, max_size=6))
def test_speed_and_acceleration_stay_within_the_envelope(targets: list) -> None:
    n = len(targets)
    s = state(np.tile([0.0, 0.0, -10.0], (n, 1)))
    cmd = physics.empty_command(n)
    cmd.vel[:] = np.array(targets)
    cmd.motors[:] = True
    lim = limits(n)
    wind = np.zeros((n, 3))
    for _ in range(200):
        s = physics.step(s, cmd, lim, wind, 0.02)
        assert np.all(np.hypot(s.vel[:, 0], s.vel[:, 1]) <= LIM.max_speed_xy_m_s + 1e-6)
        assert np.all(s.vel[:, 2] >= -LIM.max_speed_up_m_s - 1e-6)
        assert np.all(s.vel[:, 2] <= LIM.max_speed_down_m_s + 1e-6)
        assert np.all(np.linalg.norm(s.acc, axis=1) <= LIM.max_accel_m_s2 + 1e-6)
        assert np.all(s.pos[:, 2] <= 0.0)


@given(st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-1.4, 1.4)))
def test_velocity_setpoint_is_tracked_in_still_air(v: tuple[float, float, float]) -> None:
    s = state(np.array([[0.0, 0.0, -20.0]]))
    cmd = physics.empty_command(1)
    cmd.vel[0] = v
    cmd.motors[0] = True
    for _ in range(300):
        s = physics.step(s, cmd, limits(1), np.zeros((1, 3)), 0.02)
    np.testing.assert_allclose(s.vel[0], v, atol=1e-3)


def test_position_setpoint_converges_and_wind_pushes_off() -> None:
    s = state(np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0]]))
    cmd = physics.empty_command(2)
    cmd.pos[:] = [3.0, -2.0, -2.0]
    cmd.motors[:] = True
    wind = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    for _ in range(1500):
        s = physics.step(s, cmd, limits(2), wind, 0.02)
    np.testing.assert_allclose(s.pos[0], [3.0, -2.0, -2.0], atol=1e-3)
    assert s.pos[1, 0] > 3.05, "steady wind leaves a downwind offset"


def test_motors_off_falls_and_rests_on_the_ground() -> None:
    s = state(np.array([[1.0, 2.0, -5.0]]))
    cmd = physics.empty_command(1)
    hit = 0.0
    for _ in range(200):
        before = s.vel[0, 2]
        s = physics.step(s, cmd, limits(1), np.zeros((1, 3)), 0.01)
        if s.pos[0, 2] == 0.0 and hit == 0.0:
            hit = before
    assert s.pos[0, 2] == 0.0 and np.all(s.vel == 0.0)
    # Air drag makes the impact a little slower than a fall in vacuum.
    vacuum = np.sqrt(2 * physics.GRAVITY * 5.0)
    assert 0.8 * vacuum < hit < vacuum


def test_shape_errors_name_the_argument() -> None:
    cmd = physics.empty_command(2)
    with pytest.raises(ValueError, match="pos"):
        physics.step(state(np.zeros((3, 3))), cmd, limits(2), np.zeros((2, 3)), 0.01)
    with pytest.raises(ValueError, match="wind"):
        physics.step(state(np.zeros((2, 3))), cmd, limits(2), np.zeros((3, 3)), 0.01)


@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-np.pi, np.pi))
def test_attitude_quaternion_is_unit_and_tilts_into_the_acceleration(
    an: float, ae: float, yaw: float
) -> None:
    acc = np.array([[an, ae, 0.0]])
    roll, pitch = physics.tilt_from_accel(acc, np.array([yaw]))
    q = physics.euler_to_quat(roll, pitch, np.array([yaw]))
    assert np.linalg.norm(q[0]) == pytest.approx(1.0)
    forward = np.cos(yaw) * an + np.sin(yaw) * ae
    if abs(forward) > 0.1:
        assert np.sign(pitch[0]) == -np.sign(forward), "nose down to accelerate forward"


WORLD = World.model_validate(
    {
        "arena": {"north": [-5, 5], "east": [-5, 5], "ceiling": 3},
        "obstacles": [
            {"kind": "cylinder", "center": [1, 1], "radius": 0.3, "height": 2},
            {"kind": "sphere", "center": [-2, -2, 1.5], "radius": 0.5},
        ],
        "path": {"waypoints": [[0, 0]]},
    }
)


@pytest.mark.parametrize(
    ("pos", "kind"),
    [
        ([1.0, 1.3, -1.0], "obstacle"),
        ([-2.0, -2.2, -1.5], "obstacle"),
        ([4.9, 0.0, -1.0], "wall"),
        ([0.0, 0.0, -2.95], "ceiling"),
    ],
)
def test_contacts_with_the_world(pos: list[float], kind: str) -> None:
    found = contacts(np.array([pos]), np.zeros(1), WORLD, np.array([0.15]))
    assert [c.kind for c in found] == [kind]


def test_no_contact_in_free_space_and_vehicles_touch_each_other() -> None:
    pos = np.array([[0.0, 0.0, -1.0], [0.0, 3.0, -1.0], [0.0, 3.2, -1.0]])
    found = contacts(pos, np.zeros(3), WORLD, np.full(3, 0.15))
    assert sorted((c.index, c.kind) for c in found) == [(1, "vehicle"), (2, "vehicle")]
    assert contacts(pos[:1], np.zeros(1), WORLD, np.array([0.15])) == []
    hard = contacts(np.zeros((1, 3)), np.array([3.0]), None, np.array([0.15]))
    assert [c.kind for c in hard] == ["ground"]


def _signalling_nan_bits(v: int) -> bool:
    bits = v & 0xFFFFFFFF
    return (bits & 0x7F800000) == 0x7F800000 and bits & 0x7FFFFF != 0 and not bits & 0x400000


@given(st.integers(-(2**31), 2**31 - 1).filter(lambda v: not _signalling_nan_bits(v)))
def test_px4_bytewise_integer_encoding_round_trips(v: int) -> None:
    # Python floats quieten signalling NaNs, so int32s with those bit patterns
    # (-8388607..-4194305 and 2139095041..2143289343) cannot cross any Python MAVLink
    # stack byte-wise; no PX4 parameter takes such values.
    assert decode_bytewise(encode_bytewise(v, INT32), INT32) == v


def test_signing_key_sources(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert resolve_signing_key("hex:" + "ab" * 32) == bytes.fromhex("ab" * 32)
    monkeypatch.setenv("SITL_TEST_KEY", "swarm passphrase")
    expected = hashlib.sha256(b"swarm passphrase").digest()
    assert resolve_signing_key("env:SITL_TEST_KEY") == expected
    f = tmp_path / "key"
    f.write_text("swarm passphrase\n")
    assert resolve_signing_key(f"file:{f}") == expected
    with pytest.raises(ValueError, match="NOT_SET_ANYWHERE"):
        resolve_signing_key("env:NOT_SET_ANYWHERE")
    with pytest.raises(ValueError, match="64 hex"):
        VehicleSim(signing_key="hex:abc")


def test_unknown_parameter_override_names_vehicle_and_parameter() -> None:
    spec = VehicleSpec(
        "delta", "px4", 4, "udpin:127.0.0.1:1", sim=VehicleSim(params={"GUID_TIMEOUT": 1})
    )
    with pytest.raises(ValueError, match=r"delta.*GUID_TIMEOUT"):
        Fleet([spec], clock=ManualClock(), network=False)


def test_bad_autopilot_and_link_name_the_vehicle() -> None:
    with pytest.raises(ValueError, match=r"echo.*inav"):
        Fleet(
            [VehicleSpec("echo", "inav", 5, "udpin:127.0.0.1:1")],
            clock=ManualClock(),
            network=False,
        )
    with pytest.raises(ValueError, match=r"foxtrot.*loopback"):
        Fleet([VehicleSpec("foxtrot", "px4", 6, "udpin:192.0.2.1:14540")], clock=ManualClock())


def test_true_poses_report_every_vehicle() -> None:
    specs = [
        VehicleSpec(n, "px4", i + 1, "udpin:127.0.0.1:1", (float(i), 0.0))
        for i, n in enumerate("ab")
    ]
    fleet = Fleet(specs, clock=ManualClock(), network=False)
    fleet.step(0.02)
    poses = fleet.true_poses()
    assert set(poses) == {"a", "b"}
    pos, quat, t = poses["b"]
    np.testing.assert_allclose(pos, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(quat, [1.0, 0.0, 0.0, 0.0], atol=1e-12)
    assert t == pytest.approx(0.02)


def test_mission_yaml_sim_sections_reach_the_fleet(tmp_path: Path) -> None:
    from gcs.config.mission import load_mission
    from spacetime.loader import ConfigError

    text = """
fileversion: 1
name: sim-sections
world:
  arena: {north: [-5, 5], east: [-5, 5], ceiling: 3}
  path: {waypoints: [[0, 0]]}
sim:
  seed: 7
  physics_hz: 100
  rates: {local_position_ned: 50}
  wind_ned_m_s: [1.0, 0.0, 0.0]
vehicles:
  alpha:
    autopilot: ardupilot
    link: "udpin:127.0.0.1:14540"
    sysid: 3
    start: [0, 0]
    sim:
      indoor: true
      params: {VISO_TYPE: 1, EK3_SRC1_POSXY: 6, GUID_TIMEOUT: 1.5}
      faults: {loss_pct: 10, mocap_dropout: {at_s: 5, duration_s: 1}}
"""
    path = tmp_path / "m.yaml"
    path.write_text(text)
    fleet = mission_fleet(load_mission(path), clock=ManualClock(), network=False)
    h = fleet["alpha"]
    assert h.param("GUID_TIMEOUT") == 1.5 and h.param("MAV_SYSID") == 3
    assert h.link_stats.loss_pct == 10
    assert fleet.sim.physics_hz == 100 and fleet.sim.seed == 7
    assert not h.state().position_valid, "indoor without vision yet"
    path.write_text(text.replace("loss_pct: 10", "loss_pct: 140"))
    with pytest.raises(ConfigError, match=r"vehicles\.alpha\.sim\.faults\.loss_pct"):
        load_mission(path)
