"""The mission frame: geodesy, the site: section, frames learnt and watched, takeoff conventions,
and the failsafe a moved origin triggers (pure, no sockets)."""

from __future__ import annotations

import asyncio
import math
from pathlib import Path
from typing import Any

import numpy as np
import pymap3d
import pytest
import yaml
from hypothesis import example, given
from hypothesis import strategies as st
from pymavlink import mavutil

from gcs.config.mission import MissionConfig, load_mission
from gcs.config.safety import SafetyParams
from gcs.geo import Geodetic, TangentFrame, VehicleFrame, geodetic_to_ned, ned_to_geodetic
from gcs.link.autopilot import ArduPilotStrategy, Px4Strategy
from gcs.link.vehicle_state import VehicleState
from gcs.mission.failsafe import Action, FailsafeMonitor, Observation, Status
from gcs.mission.preflight import check_separation, check_vehicle
from gcs.pose.mission_frames import MissionFrames, home_origin, reported_origin
from spacetime.loader import ConfigError

M = mavutil.mavlink
MISSIONS = Path(__file__).resolve().parents[1] / "mission_configs" / "missions"
SITE = Geodetic(47.397742, 8.545594, 488.0)

lat = st.floats(-80, 80)
lon = st.floats(-179, 179)
offset = st.floats(-2000, 2000)
metres = st.floats(-500, 500)


@given(
    lat=lat,
    lon=lon,
    dn=offset,
    de=offset,
    dd=st.floats(-50, 50),
    p=st.tuples(metres, metres, metres),
)
@example(lat=-35.363261, lon=149.16523, dn=0.0, de=4.5, dd=0.0, p=(10.0, -3.0, -3.0))
def test_a_local_pose_in_the_mission_frame_is_the_geodetic_chain(
    lat: float, lon: float, dn: float, de: float, dd: float, p: tuple[float, float, float]
) -> None:
    """The affine map equals local -> WGS-84 -> mission NED, point by point, and inverts."""
    site = Geodetic(lat, lon, 100.0)
    origin = ned_to_geodetic((dn, de, dd), site)
    frame = VehicleFrame.between(origin, site)
    local = np.array(p)
    chain = geodetic_to_ned(ned_to_geodetic(local, origin), site)
    assert np.allclose(frame.to_mission(local), chain, atol=1e-3)
    assert np.allclose(frame.to_local(frame.to_mission(local)), local, atol=1e-9)
    v = np.array([1.0, -2.0, 0.5])
    assert np.allclose(frame.velocity_to_local(frame.velocity_to_mission(v)), v, atol=1e-12)
    # a rotation: lengths are kept
    assert math.isclose(np.linalg.norm(frame.velocity_to_mission(v)), np.linalg.norm(v))


def test_geodesy_is_pymap3d_wgs84() -> None:
    # 0.00005 deg of longitude at 47.4 N is 3.775 m on the ellipsoid (a sphere of the equator's
    # radius says 3.769 m: the hand-written formula this replaces)
    east = geodetic_to_ned(Geodetic(47.397742, 8.545644, 488.0), SITE)[1]
    assert east == pytest.approx(
        pymap3d.geodetic2ned(47.397742, 8.545644, 488.0, 47.397742, 8.545594, 488.0)[1]
    )
    assert east == pytest.approx(3.7748, abs=1e-3)


def write(tmp_path: Path, mutate: Any) -> Path:
    data = yaml.safe_load((MISSIONS / "field-px4.yaml").read_text())
    mutate(data)
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize(
    ("mutate", "words"),
    [
        (lambda d: d["site"].pop("lat_deg"), ["site", "lat_deg missing"]),
        (lambda d: d["site"].update(kind="garden"), ["site.kind"]),
        (lambda d: d["site"].update(alt_m=3), ["site.alt_m", "unknown key"]),
        (lambda d: d["site"].update(lat_deg=91), ["site.lat_deg"]),
        (
            lambda d: d.update(site={"kind": "indoor"}),
            ["vehicles.alpha.start", "needs a site with lat_deg"],
        ),
        (
            lambda d: d["vehicles"]["bravo"].update(start={"lat_deg": 47.5, "lon_deg": 8.5}),
            ["vehicles.bravo.start", "outside the arena"],
        ),
        (
            lambda d: d.update(
                mocap={"system": "qualisys", "host": "127.0.0.1", "bodies": {"alpha": "a"}}
            ),
            ["site.kind"],
        ),
    ],
)
def test_bad_sites_and_starts_name_the_yaml_path(
    tmp_path: Path, mutate: Any, words: list[str]
) -> None:
    with pytest.raises(ConfigError) as err:
        load_mission(write(tmp_path, mutate))
    for w in words:
        assert w in str(err.value), str(err.value)


def test_starts_on_the_map_are_mission_frame_metres() -> None:
    m = load_mission(MISSIONS / "field-px4.yaml")
    assert m.site.outdoor
    assert m.start_ne("alpha") == pytest.approx((0.0, 0.0), abs=1e-6)
    assert m.start_ne("bravo") == pytest.approx((0.0, 3.7748), abs=1e-3)
    assert m.start_ne("charlie") == pytest.approx((0.0, 7.5496), abs=1e-3)
    assert load_mission(MISSIONS / "indoor-px4.yaml").site.kind == "indoor"


def state_at(origin: Geodetic, local: tuple[float, float, float], site: Geodetic) -> VehicleState:
    """A vehicle with that EKF origin, standing at ``local`` in its frame, home there."""
    s = VehicleState(name="alpha", sysid=1)
    hb = M.MAVLink_heartbeat_message(2, M.MAV_AUTOPILOT_PX4, 0, 0, 3, 3)
    s.handle(hb, 0.0)
    s.handle(_origin_msg(origin), 0.0)
    home = ned_to_geodetic(local, origin)
    s.handle(
        M.MAVLink_home_position_message(
            round(home.lat_deg * 1e7),
            round(home.lon_deg * 1e7),
            round(home.alt_amsl_m * 1e3),
            *local,
            [1, 0, 0, 0],
            0,
            0,
            0,
        ),
        0.0,
    )
    s.handle(M.MAVLink_local_position_ned_message(5000, *local, 0, 0, 0), 0.0)
    s.handle(M.MAVLink_gps_raw_int_message(0, 3, 0, 0, 0, 0, 0, 0, 0, 10), 0.0)
    s.handle(M.MAVLink_sys_status_message(0, 0, 0, 0, 16000, 0, 90, 0, 0, 0, 0, 0, 0), 0.0)
    return s


def _origin_msg(o: Geodetic) -> Any:
    return M.MAVLink_gps_global_origin_message(
        round(o.lat_deg * 1e7), round(o.lon_deg * 1e7), round(o.alt_amsl_m * 1e3), 0
    )


def field() -> MissionConfig:
    return load_mission(MISSIONS / "field-px4.yaml")


def test_a_new_home_in_the_same_frame_is_no_origin_change_but_a_new_origin_is() -> None:
    m = field()
    origin = ned_to_geodetic((0.0, 3.77, 0.0), SITE)
    s = state_at(origin, (0.2, 0.1, 0.0), SITE)
    frames = MissionFrames(m)
    frame = frames.learn("bravo", s)
    assert frame is not None and frames.source("bravo") == "GPS_GLOBAL_ORIGIN"
    assert frames.position("bravo", s) == pytest.approx([0.2, 3.87, 0.0], abs=0.01)
    # PX4 at arming: a new home 0.3 m away, in the same frame
    s2 = state_at(origin, (0.5, 0.1, -0.1), SITE)
    assert frames.watch("bravo", s2, 1.0) is None
    # an EKF reset: the origin 4 m north
    s2.handle(_origin_msg(ned_to_geodetic((4.0, 0.0, 0.0), origin)), 2.0)
    move = frames.watch("bravo", s2, 2.0)
    assert move is not None and "4.0 m" in move.reason and move.since == 2.0
    assert frames.watch("bravo", s2, 3.0) is move  # latched


def test_a_reboot_is_a_new_frame() -> None:
    frames = MissionFrames(field())
    s = state_at(SITE, (0.0, 0.0, 0.0), SITE)
    frames.learn("alpha", s)
    s.handle(M.MAVLink_local_position_ned_message(100, 0, 0, 0, 0, 0, 0), 1.0)  # clock went back
    move = frames.watch("alpha", s, 1.0)
    assert move is not None and "rebooted" in move.reason


def test_home_alone_places_the_frame() -> None:
    origin = ned_to_geodetic((1.0, -2.0, 0.3), SITE)
    s = state_at(origin, (0.4, 0.2, -0.1), SITE)
    s.origin = None
    implied = home_origin(s)
    assert implied is not None
    assert np.linalg.norm(geodetic_to_ned(implied, origin)) < 0.01
    frames = MissionFrames(field())
    assert frames.learn("alpha", s) is not None and frames.source("alpha") == "HOME_POSITION"


def test_preflight_in_the_mission_frame_names_each_vehicle() -> None:
    m = field()
    frames = MissionFrames(m)
    states = {}
    for name, (n, e) in (("alpha", (0.0, 0.0)), ("bravo", (0.0, 3.77)), ("charlie", (0.0, 7.54))):
        states[name] = state_at(ned_to_geodetic((n, e, 0.0), SITE), (0.1, -0.1, 0.0), SITE)
        frames.learn(name, states[name])
    for name, s in states.items():
        assert check_vehicle(name, s, m, 0.5, frames) == [], name
    assert check_separation(states, m, frames) == []
    # the same states without the frames: all at about (0, 0), as the issue saw on real SITL
    naive = check_separation(states, m)
    assert len(naive) == 3 and all("0.00 m apart" in str(f) for f in naive)
    # no origin, no fix
    lost = VehicleState(name="charlie", sysid=3)
    lost.heartbeat = states["charlie"].heartbeat
    lost.position = states["charlie"].position
    fresh = MissionFrames(m)
    got = [str(f) for f in check_vehicle("charlie", lost, m, 0.5, fresh)]
    assert "charlie: EKF origin: unknown" in " ".join(got)
    assert any(g.startswith("charlie: GPS: no GPS_RAW_INT") for g in got)
    # a site altitude far from the ground
    high = m.model_copy(update={"site": m.site.model_copy(update={"alt_amsl_m": 500.0})})
    hf = MissionFrames(high)
    hf.learn("alpha", states["alpha"])
    assert any(
        "site altitude" in str(f) for f in check_vehicle("alpha", states["alpha"], high, 0.5, hf)
    )


@given(home=st.floats(-400, 5000), alt=st.floats(1, 100))
def test_takeoff_param7_follows_each_autopilots_convention(home: float, alt: float) -> None:
    s = VehicleState(name="alpha", sysid=1)
    s.handle(
        M.MAVLink_home_position_message(0, 0, round(home * 1000), 0, 0, 0, [1, 0, 0, 0], 0, 0, 0), 0
    )
    home_m = s.home.altitude_amsl_m  # type: ignore[union-attr]

    async def both() -> tuple[float, float, float, float]:
        px4, ap = Px4Strategy(), ArduPilotStrategy()
        link: Any = None  # home is known: no request goes out
        return (
            await px4.takeoff_param7(link, s, home_m + alt, "amsl"),
            await ap.takeoff_param7(link, s, home_m + alt, "amsl"),
            await px4.takeoff_param7(link, s, alt, "home"),
            await ap.takeoff_param7(link, s, alt, "home"),
        )

    px4_amsl, ap_amsl, px4_home, ap_home = asyncio.run(both())
    assert Px4Strategy.takeoff_param7_amsl and not ArduPilotStrategy.takeoff_param7_amsl
    assert px4_amsl == pytest.approx(home_m + alt) and px4_home == pytest.approx(home_m + alt)
    assert ap_amsl == pytest.approx(alt, abs=1e-6) and ap_home == pytest.approx(alt)


def test_a_moved_frame_holds_then_lands_and_never_flies_again() -> None:
    mon = FailsafeMonitor(["a", "b"], SafetyParams(origin_hold_s=1.0))
    ok = Observation(pose_age=0.0, heard_age=0.0, battery_fraction=0.9)
    moved = Observation(0.0, 0.0, 0.9, frame_moved_age=0.0, frame_moved_reason="EKF origin moved")
    d = mon.update({"a": moved, "b": ok})
    assert [(x.vehicle, x.action) for x in d] == [("a", Action.HOLD)]
    assert "EKF origin moved" in d[0].reason
    assert mon.update({"a": Observation(0.0, 0.0, 0.9, 0.5, "x"), "b": ok}) == []
    d = mon.update({"a": Observation(0.0, 0.0, 0.9, 1.0, "EKF origin moved"), "b": ok})
    assert [(x.vehicle, x.action) for x in d] == [("a", Action.LAND)]
    assert mon.status == {"a": Status.LANDING, "b": Status.FLYING}
    assert mon.update({"a": ok, "b": ok}) == []


def test_an_origin_that_moved_before_takeoff_is_refused() -> None:
    m = field()
    frames = MissionFrames(m)
    s = state_at(SITE, (0.0, 0.0, 0.0), SITE)
    frames.learn("alpha", s)
    assert check_vehicle("alpha", s, m, 0.5, frames) == []
    s.handle(_origin_msg(ned_to_geodetic((0.0, 3.0, 0.0), SITE)), 0.4)
    frames.watch("alpha", s, 0.4)
    got = [str(f) for f in check_vehicle("alpha", s, m, 0.5, frames)]
    assert any(g.startswith("alpha: EKF origin: changed since connect") for g in got), got


def _global(s: VehicleState, where: Geodetic, boot_ms: int, t: float) -> None:
    s.handle(
        M.MAVLink_global_position_int_message(
            boot_ms,
            round(where.lat_deg * 1e7),
            round(where.lon_deg * 1e7),
            round(where.alt_amsl_m * 1e3),
            0,
            0,
            0,
            0,
            0,
        ),
        t,
    )


def test_a_silent_origin_move_shows_as_global_and_local_disagreeing() -> None:
    frames = MissionFrames(field())
    s = state_at(SITE, (1.0, 2.0, 0.0), SITE)
    frames.learn("alpha", s)
    here = ned_to_geodetic((1.0, 2.0, 0.0), SITE)
    for k in range(10):  # in agreement: quiet
        _global(s, here, 5000, float(k))
        assert frames.watch("alpha", s, float(k)) is None
    # the local frame jumped 3 m (the origin moved) but no origin message came
    s.handle(M.MAVLink_local_position_ned_message(5100, -2.0, 2.0, 0.0, 0, 0, 0), 10.0)
    got = [
        frames.watch("alpha", s, 10.0 + k)
        for k in range(6)
        if _global(s, here, 5100, 10.0 + k) is None
    ]
    assert got[:4] == [None] * 4  # one glitch is not a move: five in a row are
    move = frames.moved("alpha")
    assert move is not None and "GLOBAL_POSITION_INT is 3.0 m" in move.reason


def _home_msg(home: Geodetic, local: tuple[float, float, float]) -> Any:
    return M.MAVLink_home_position_message(
        round(home.lat_deg * 1e7),
        round(home.lon_deg * 1e7),
        round(home.alt_amsl_m * 1e3),
        *local,
        [1, 0, 0, 0],
        0,
        0,
        0,
    )


STEP = st.tuples(st.sampled_from(["origin", "home", "global"]), st.floats(0.0, 6.0))


@given(st.lists(STEP, max_size=12))
@example([("global", 0.0), ("home", 0.5), ("global", 0.0), ("origin", 4.0)])
@example([("home", 4.0), ("global", 0.0), ("global", 0.0)])
def test_a_moved_origin_is_seen_on_the_first_pose_after_it_whatever_came_between(
    steps: list[tuple[str, float]],
) -> None:
    """``watch`` keeps the origin and home checks it has passed (they cost ~0.1 ms a pose); a
    new GPS_GLOBAL_ORIGIN or HOME_POSITION is checked afresh, however many GLOBAL_POSITION_INTs
    came between: the move is reported at the first watch where an unremembered check
    (``home_origin``/``reported_origin`` against the frame) says so."""
    m = field()
    tol = m.site.origin_tolerance_m
    frames = MissionFrames(m)
    s = state_at(SITE, (1.0, 2.0, 0.0), SITE)
    frame = frames.learn("alpha", s)
    assert frame is not None
    here = ned_to_geodetic((1.0, 2.0, 0.0), SITE)
    expected_at = None
    for k, (kind, shift) in enumerate(steps):
        t = float(k + 1)
        moved_origin = ned_to_geodetic((shift, 0.0, 0.0), SITE)  # an origin ``shift`` m north
        if kind == "origin":
            s.handle(_origin_msg(moved_origin), t)
        elif kind == "home":  # a home whose local coordinates imply that origin
            local = (0.3, -0.2, 0.0)
            s.handle(_home_msg(ned_to_geodetic(local, moved_origin), local), t)
        else:  # the fused position, in agreement with the local one
            _global(s, here, 5000, t)
        got = frames.watch("alpha", s, t)
        if expected_at is None:
            origin, implied = reported_origin(s), home_origin(s)
            far = [g for g in (origin, implied) if g is not None and frame.origin_distance(g) > tol]
            expected_at = t if far else None
        assert (got is not None) == (expected_at is not None)
        if got is not None:
            assert got.since == expected_at  # latched at the first


@given(lat=lat, lon=lon, dn=offset, de=offset, dd=st.floats(-500, 500))
@example(lat=47.397742, lon=8.545594, dn=0.0, de=0.0, dd=0.0)
def test_a_tangent_frame_places_points_as_geodetic_to_ned(
    lat: float, lon: float, dn: float, de: float, dd: float
) -> None:
    site = Geodetic(lat, lon, 400.0)
    point = ned_to_geodetic((dn, de, dd), site)
    got = TangentFrame.at(site).ned(point)
    assert np.allclose(got, geodetic_to_ned(point, site), rtol=0.0, atol=1e-6)
    assert np.allclose(got, (dn, de, dd), rtol=0.0, atol=1e-3)


@given(st.lists(st.tuples(metres, metres, metres), min_size=1, max_size=5))
def test_the_identity_frame_converts_to_the_same_values(points: list[tuple[float, ...]]) -> None:
    """Indoors every conversion is the identity: equal values (a copy, never the caller's
    array), for one point and for several."""
    frame = VehicleFrame.identity()
    arr = np.array(points)
    for p in (arr[0], arr):
        for convert in (frame.to_mission, frame.to_local, frame.velocity_to_mission,
                        frame.velocity_to_local):  # fmt: skip
            got = convert(p)
            assert got.dtype == np.float64 and got.shape == p.shape and got is not p
            assert np.array_equal(got, p @ np.eye(3))
