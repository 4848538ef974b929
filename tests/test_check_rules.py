"""The audit's pure parts: rule conditions, derived fixes, verdicts, identity and swarm checks."""

from __future__ import annotations

import math
import struct
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink import mavutil

from gcs.check.audit import evaluate, fix_value, fixes, holds
from gcs.check.battery import battery_refs
from gcs.check.context import fence_refs, mission_context
from gcs.check.identity import identity_checks, swarm_checks
from gcs.check.model import MissionContext, VehicleInfo, VehiclePlan
from gcs.check.names import decode_version, encode_version, firmware_string
from gcs.check.report import CheckReport, VehicleReport, audit_passes, exit_status
from gcs.check.rules import RULES, Autopilot, Ref, Rule, parameter_names, resolve, rules_for
from gcs.check.vision_delay import PipelineLatency
from gcs.config.mission import load_mission
from sitl.params import ARDUPILOT_PARAMS, PX4_PARAMS, ParamSpec

_mav = mavutil.mavlink
MISSION = Path(__file__).resolve().parents[1] / "mission_configs" / "missions" / "indoor-px4.yaml"

REFS = {
    "sysid": 3.0,
    "fence_radius_m": 8.5,
    "fence_radius_max_m": 17.0,
    "fence_alt_m": 3.5,
    "fence_alt_max_m": 7.0,
    "ceiling_m": 3.0,
}
_M = load_mission(MISSION)
REFS.update(battery_refs(_M, _M.vehicles["alpha"]))  # the indoor mission's pack and flight
# a measured vision pipeline: 18 ms of mocap, 4 ms of a link too slow for PX4's TIMESYNC
REFS.update(PipelineLatency(0.018, 0.004, 0.020).refs("ardupilot"))

values = st.one_of(
    st.integers(min_value=-5, max_value=300).map(float),
    st.floats(min_value=-1e4, max_value=1e4, allow_nan=False),
)


def _ctx(autopilot: Autopilot = "px4", **kw: Any) -> MissionContext:
    refs = {k: v for k, v in REFS.items() if k != "sysid"}
    plan = VehiclePlan("alpha", autopilot, "udpin:127.0.0.1:14540", 3, refs)
    base: dict[str, Any] = {
        "mission": "t",
        "pose_source": "mocap",
        "site": "indoor",
        "rc": False,
        "signing": False,
    }
    return MissionContext(vehicles={"alpha": plan}, **(base | kw))


def _info(name: str = "alpha", **kw: Any) -> VehicleInfo:
    base = VehicleInfo(
        name=name,
        link="udpin:127.0.0.1:14540",
        reachable=True,
        sysid=3,
        autopilot=_mav.MAV_AUTOPILOT_PX4,
        vehicle_type=_mav.MAV_TYPE_QUADROTOR,
        flight_sw_version=encode_version(1, 15, 2),
        mavlink_version=2,
        signed=False,
        armed=False,
    )
    return replace(base, **kw)


def _defaults(table: tuple[ParamSpec, ...]) -> dict[str, float]:
    return {s.name: float(s.default) for s in table}


# -- rules as data ----------------------------------------------------------------------------


def test_table_covers_the_parameters_the_mission_depends_on() -> None:
    px4 = set(parameter_names("px4"))
    ap = set(parameter_names("ardupilot"))
    for name in [
        "COM_OF_LOSS_T",
        "COM_OBL_RC_ACT",
        "COM_RC_IN_MODE",
        "COM_RCL_EXCEPT",
        "EKF2_EV_CTRL",
        "EKF2_HGT_REF",
        "EKF2_GPS_CTRL",
        "MAV_SYS_ID",
        "GF_ACTION",
        "GF_MAX_HOR_DIST",
        "GF_MAX_VER_DIST",
        "NAV_DLL_ACT",
    ]:
        assert name in px4, name
    for name in [
        "GUID_TIMEOUT",
        "VISO_TYPE",
        "EK3_SRC1_POSXY",
        "EK3_SRC1_VELXY",
        "EK3_SRC1_POSZ",
        "EK3_SRC1_YAW",
        "FS_GCS_ENABLE",
        "ARMING_CHECK",
        "FENCE_ENABLE",
        "FENCE_ACTION",
        "FENCE_ALT_MAX",
        "FENCE_RADIUS",
        "SYSID_THISMAV",
        "MAV_SYSID",
    ]:
        assert name in ap, name


def test_every_rule_has_a_reason_and_the_simulator_serves_its_parameter() -> None:
    served = {"px4": set(_defaults(PX4_PARAMS)), "ardupilot": set(_defaults(ARDUPILOT_PARAMS))}
    for r in RULES:
        assert len(r.why) > 20, r
        assert "\n" not in r.why
        assert set(r.names) & served[r.autopilot], f"simulator lacks {r.param}"


def test_bad_rules_are_refused() -> None:
    with pytest.raises(ValueError, match="exactly one"):
        Rule("px4", "X", "equals", "fail", "why", values=(1, 2))
    with pytest.raises(ValueError, match="positive mask"):
        Rule("px4", "X", "bits_set", "fail", "why")
    with pytest.raises(ValueError, match="cannot derive"):
        Rule("px4", "X", "none_of", "fail", "why", values=(1,))
    with pytest.raises(KeyError, match="nope"):
        resolve(Ref("nope"), {})


@given(rule=st.sampled_from(RULES), value=values)
def test_the_fix_of_a_rule_satisfies_it(rule: Rule, value: float) -> None:
    assert holds(rule, fix_value(rule, value, REFS), REFS)


@given(
    autopilot=st.sampled_from(["px4", "ardupilot"]),
    pose=st.sampled_from(["mocap", "gps"]),
    site=st.sampled_from(["indoor", "outdoor"]),
    rc=st.booleans(),
    raw=st.dictionaries(
        st.sampled_from(parameter_names("px4") + parameter_names("ardupilot")), values
    ),
)
def test_applying_every_fix_leaves_nothing_to_fix(
    autopilot: Autopilot, pose: str, site: str, rc: bool, raw: dict[str, float]
) -> None:
    """Rules on one parameter never contradict each other: their fixes converge to ok."""
    ctx = _ctx(autopilot, pose_source=pose, site=site, rc=rc)
    params = _defaults(PX4_PARAMS if autopilot == "px4" else ARDUPILOT_PARAMS) | raw
    fixed = dict(params) | fixes(RULES, params, "alpha", ctx)
    again = evaluate(RULES, fixed, _info(), ctx)
    assert all(v.verdict == "ok" for v in again if v.value is not None), [
        v for v in again if v.verdict != "ok"
    ]
    broken = [
        v
        for v in evaluate(RULES, params, _info(), ctx)
        if v.verdict != "ok" and v.value is not None
    ]
    assert all(v.fix is not None for v in broken)


@given(st.floats(min_value=0.3, max_value=1.0))
def test_float32_read_back_stays_inside_a_range(x: float) -> None:
    f32 = struct.unpack("<f", struct.pack("<f", x))[0]
    rule = next(r for r in RULES if r.param == "COM_OF_LOSS_T" and r.severity == "warn")
    assert holds(rule, f32, REFS)


def test_nan_never_satisfies_a_rule() -> None:
    assert not any(holds(r, math.nan, REFS) for r in RULES)


# -- verdicts on one vehicle -------------------------------------------------------------------


def test_px4_defaults_fail_indoors_without_rc_naming_each_parameter() -> None:
    verdicts = {v.parameter: v for v in evaluate(RULES, _defaults(PX4_PARAMS), _info(), _ctx())}
    for name in ("COM_OBL_RC_ACT", "COM_RCL_EXCEPT", "EKF2_EV_CTRL", "EKF2_HGT_REF", "MAV_SYS_ID"):
        assert verdicts[name].verdict == "fail", verdicts[name]
        assert verdicts[name].vehicle == "alpha"
    assert verdicts["COM_RCL_EXCEPT"].fix == 4  # bit 2 (offboard) set on top of 0
    assert verdicts["MAV_SYS_ID"].fix == 3 and verdicts["MAV_SYS_ID"].reboot
    assert verdicts["COM_OF_LOSS_T"].verdict == "ok"  # default 1 s is fine
    assert verdicts["NAV_DLL_ACT"].verdict == "warn"  # disabled by default
    assert "Position" in verdicts["COM_OBL_RC_ACT"].why


def test_ardupilot_defaults_fail_on_mocap_sources() -> None:
    verdicts = {
        v.parameter: v
        for v in evaluate(RULES, _defaults(ARDUPILOT_PARAMS), _info(), _ctx("ardupilot"))
    }
    for name in ("VISO_TYPE", "EK3_SRC1_POSXY", "EK3_SRC1_YAW", "FENCE_ACTION", "MAV_SYSID"):
        assert verdicts[name].verdict == "fail", verdicts[name]
    assert verdicts["EK3_SRC1_POSXY"].fix == 6
    assert verdicts["GUID_TIMEOUT"].verdict == "warn"  # 3 s passes the hard limit, not indoors
    assert verdicts["FENCE_RADIUS"].fix == REFS["fence_radius_m"]


def test_the_pose_source_switches_estimator_rules() -> None:
    params = _defaults(PX4_PARAMS)
    mocap = {v.parameter: v for v in evaluate(RULES, params, _info(), _ctx())}
    gps = {
        v.parameter: v
        for v in evaluate(RULES, params, _info(), _ctx(pose_source="gps", site="outdoor"))
    }
    assert mocap["EKF2_HGT_REF"].verdict == "fail"
    assert gps["EKF2_HGT_REF"].verdict == "ok"  # GPS height (1) outdoors
    assert gps["EKF2_GPS_CTRL"].verdict == "ok"
    assert "EKF2_EV_CTRL" not in gps


def test_rc_bound_drops_the_no_rc_rules() -> None:
    params = _defaults(PX4_PARAMS) | {"COM_RC_IN_MODE": 4.0}
    with_rc = {v.parameter: v for v in evaluate(RULES, params, _info(), _ctx(rc=True))}
    without = {v.parameter: v for v in evaluate(RULES, params, _info(), _ctx())}
    assert "COM_RCL_EXCEPT" not in with_rc and "COM_RCL_EXCEPT" in without
    # 4 (manual control disabled) is what no RC needs, and what a safety pilot cannot have
    assert without["COM_RC_IN_MODE"].verdict == "ok"
    assert with_rc["COM_RC_IN_MODE"].verdict == "fail" and with_rc["COM_RC_IN_MODE"].fix == 0
    assert "COM_RC_OVERRIDE" in with_rc and "COM_RC_OVERRIDE" not in without


def test_a_missing_parameter_warns_and_an_alias_is_accepted() -> None:
    params = _defaults(ARDUPILOT_PARAMS)  # ArduCopter 4.7: MAV_SYSID
    params["SYSID_THISMAV"] = params.pop("MAV_SYSID")  # as a 4.5 firmware names it
    params.pop("GUID_TIMEOUT")
    verdicts = {v.parameter: v for v in evaluate(RULES, params, _info(), _ctx("ardupilot"))}
    assert verdicts["SYSID_THISMAV"].verdict == "fail"  # 1, the mission says 3
    assert verdicts["GUID_TIMEOUT"].verdict == "warn" and verdicts["GUID_TIMEOUT"].value is None


def test_worst_rule_wins_and_says_why() -> None:
    params = _defaults(PX4_PARAMS) | {"COM_OBL_RC_ACT": 5.0}  # Hold: allowed, not recommended
    v = next(v for v in evaluate(RULES, params, _info(), _ctx()) if v.parameter == "COM_OBL_RC_ACT")
    assert v.verdict == "warn" and v.fix == 4
    params["COM_OBL_RC_ACT"] = 3.0  # Return, indoors
    v = next(v for v in evaluate(RULES, params, _info(), _ctx()) if v.parameter == "COM_OBL_RC_ACT")
    assert v.verdict == "fail" and "ceiling" in v.why


# -- identity and swarm -----------------------------------------------------------------------


def test_identity_of_a_good_vehicle_is_ok() -> None:
    assert all(v.verdict == "ok" for v in identity_checks(_info(), _ctx()))


@pytest.mark.parametrize(
    ("change", "row", "verdict", "text"),
    [
        ({"reachable": False, "error": None}, "link", "fail", "udpin:127.0.0.1:14540"),
        ({"sysid": 7}, "system id", "fail", "says system id 7"),
        ({"autopilot": _mav.MAV_AUTOPILOT_ARDUPILOTMEGA}, "autopilot", "fail", "ARDUPILOTMEGA"),
        ({"mavlink_version": 1}, "MAVLink version", "fail", "MAVLink 1"),
        ({"signed": True}, "signing", "fail", "signs its packets"),
        ({"flight_sw_version": encode_version(1, 9, 0)}, "firmware", "warn", "1.9.0"),
        ({"flight_sw_version": None}, "firmware", "warn", "unknown"),
        ({"vehicle_type": _mav.MAV_TYPE_FIXED_WING}, "vehicle type", "warn", "multirotor"),
    ],
)
def test_identity_problems_are_named(
    change: dict[str, Any], row: str, verdict: str, text: str
) -> None:
    rows = {v.parameter: v for v in identity_checks(_info(**change), _ctx())}
    assert rows[row].verdict == verdict
    assert text in rows[row].why or text in str(rows[row].value)
    assert rows[row].vehicle == "alpha"


def test_mission_signing_with_an_unsigned_vehicle_fails() -> None:
    rows = {v.parameter: v for v in identity_checks(_info(signed=False), _ctx(signing=True))}
    assert rows["signing"].verdict == "fail" and "does not" in rows["signing"].why


def test_duplicate_heartbeat_sysids_name_both_vehicles() -> None:
    infos = {n: _info(n, sysid=s) for n, s in (("alpha", 1), ("bravo", 1), ("charlie", 2))}
    rows = swarm_checks(infos, _ctx())
    assert {v.vehicle for v in rows} == {"alpha", "bravo"}
    assert all(v.verdict == "fail" for v in rows)
    assert "bravo" in next(v.why for v in rows if v.vehicle == "alpha")


@given(
    st.integers(0, 255),
    st.integers(0, 255),
    st.integers(0, 255),
    st.sampled_from([0, 64, 128, 192, 255]),
)
def test_firmware_version_round_trips(major: int, minor: int, patch: int, kind: int) -> None:
    v = encode_version(major, minor, patch, kind)
    assert decode_version(v) == (major, minor, patch, kind)
    assert str(firmware_string(v)).startswith(f"{major}.{minor}.{patch}")
    assert (kind != 255) == ("-" in str(firmware_string(v)))


# -- mission context and report --------------------------------------------------------------


def test_mission_context_from_the_shipped_mission() -> None:
    m = load_mission(MISSION)
    ctx = mission_context(m, pose_source="mocap")
    assert ctx.site == "indoor" and ctx.pose_source == "mocap" and not ctx.rc
    assert {p.sysid for p in ctx.vehicles.values()} == {1, 2, 3}
    assert mission_context(m, site="outdoor").site == "outdoor"
    assert mission_context(m).site == "indoor"  # site.kind: indoor
    # The site says where the mission flies, not the height of the arena.
    high = m.world.arena.model_copy(update={"ceiling": 40.0})
    m_high = m.model_copy(update={"world": m.world.model_copy(update={"arena": high})})
    assert mission_context(m_high).site == "indoor"
    out = m.site.model_copy(
        update={"kind": "outdoor", "lat_deg": 47.0, "lon_deg": 8.0, "alt_amsl_m": 400.0}
    )
    m_out = m.model_copy(update={"site": out})
    assert mission_context(m_out).site == "outdoor" and mission_context(m_out).pose_source == "gps"
    field = load_mission(MISSION.parent / "field-px4.yaml")
    assert mission_context(field).site == "outdoor"


@given(n=st.floats(-10, 10), e=st.floats(-10, 10), ceiling=st.floats(0.5, 50), w=st.floats(1, 40))
def test_fence_reaches_every_arena_corner(n: float, e: float, ceiling: float, w: float) -> None:
    m = load_mission(MISSION).model_copy(deep=True)
    arena = m.world.arena.model_copy(
        update={"north": (n - w, n + w), "east": (e - w, e + w), "ceiling": ceiling}
    )
    m = m.model_copy(update={"world": m.world.model_copy(update={"arena": arena})})
    refs = fence_refs(m, (n, e))
    assert refs["fence_radius_m"] >= math.hypot(w, w)
    assert refs["fence_alt_m"] > ceiling
    assert refs["fence_radius_max_m"] > refs["fence_radius_m"]


def test_report_passes_only_without_fail() -> None:
    ctx = _ctx()
    good = VehicleReport("alpha", _info(), {}, tuple(identity_checks(_info(), ctx)))
    report = CheckReport(ctx, {"alpha": good})
    assert audit_passes(report) and exit_status(report) == 0
    bad = VehicleReport("alpha", _info(sysid=9), {}, tuple(identity_checks(_info(sysid=9), ctx)))
    report = CheckReport(ctx, {"alpha": bad})
    assert not audit_passes(report) and exit_status(report) == 1
    assert report.to_json()["passes"] is False


def test_rules_for_selects_one_autopilot() -> None:
    assert all(r.autopilot == "px4" for r in rules_for("px4"))
    assert all(r.autopilot == "ardupilot" for r in rules_for("ardupilot"))


def test_progress_bar_only_on_a_terminal() -> None:
    import io

    from rich.console import Console

    from gcs.check.run import param_progress

    with param_progress(Console(file=io.StringIO()), {"alpha": 1}) as cb:
        assert cb is None
    out = io.StringIO()
    with param_progress(Console(file=out, force_terminal=True, width=60), {"alpha": 1}) as cb:
        assert cb is not None
        cb("alpha", 17, 17)
        cb("nobody", 1, 2)  # a vehicle without a bar is ignored
    assert "17/17" in out.getvalue()
