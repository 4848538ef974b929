"""``gcs check`` end to end against the simulator on 127.0.0.1 (sped-up clock).

Fresh simulated vehicles carry their firmware's real defaults, so an indoor mocap mission
fails on them; ``--fix`` corrects them and a second audit passes. A vehicle configured with
another vehicle's system id and a vehicle that is not there are reported by name, and nothing
is written to an armed vehicle.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
import yaml

from gcs.check.context import mission_context
from gcs.check.fix import apply_fix
from gcs.check.model import Verdict
from gcs.check.report import CheckReport, audit_passes, exit_status, failure_rows
from gcs.check.run import CheckPolicy, CheckSession, run_check
from gcs.config.mission import MissionConfig, load_mission
from gcs.config.signing import SigningKey
from gcs.link import LinkManager, ParamPolicy
from gcs.mission.dry_run_fleet import mission_fleet, sim_section, vehicle_sim
from sitl.fleet import Fleet, VehicleSpec
from sitl.testing import free_udp_ports
from spacetime.clock import ScaledClock

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "mission_configs" / "missions" / "indoor-px4.yaml"
SPEED = 5.0
# Clock-second timeouts shrink with SPEED: keep them loose enough for a loaded 2-core machine.
POLICY = CheckPolicy(
    heartbeat_timeout=15.0, params=ParamPolicy(timeout=3.0, attempts=3), armed_fresh_s=10.0
)


def _mission(tmp_path: Path, autopilot: str = "px4", **sim_params: dict[str, float]) -> Path:
    """The shipped indoor mission on free loopback ports, with optional per-vehicle params."""
    data: dict[str, Any] = yaml.safe_load(MISSION.read_text())
    if data.get("qtable"):  # the copy lives elsewhere: keep the reference valid
        data["qtable"] = str((MISSION.parent / data["qtable"]).resolve())
    ports = free_udp_ports(2 * len(data["vehicles"]))
    for i, (name, v) in enumerate(data["vehicles"].items()):
        v["autopilot"] = autopilot
        v["link"] = f"udpin:127.0.0.1:{ports[2 * i]}"
        v["sim"] = {"local_port": ports[2 * i + 1]}
        if name in sim_params:
            v["sim"]["params"] = sim_params[name]
    p = tmp_path / "mission.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@contextmanager
def _fleet(
    mission: MissionConfig, clock: ScaledClock, specs: list[VehicleSpec] | None = None
) -> Iterator[Fleet]:
    fleet = (
        Fleet(specs, mission.world, clock, sim_section(mission))
        if specs is not None
        else mission_fleet(mission, clock)
    )
    with fleet:
        yield fleet


def _rows(report: CheckReport, vehicle: str) -> dict[str, list[Verdict]]:
    out: dict[str, list[Verdict]] = {}
    for v in report.vehicles[vehicle].verdicts:
        out.setdefault(v.parameter, []).append(v)
    return out


def _worst(report: CheckReport, vehicle: str, parameter: str) -> str:
    rows = _rows(report, vehicle)[parameter]
    return max((r.verdict for r in rows), key=("ok", "warn", "fail").index)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_unsafe_defaults_fail_and_fix_makes_the_second_check_pass(
    tmp_path: Path, autopilot: str
) -> None:
    mission = load_mission(_mission(tmp_path, autopilot))
    ctx = mission_context(mission, pose_source="mocap", site="indoor")
    clock = ScaledClock(SPEED)
    must_fail = (
        (
            "COM_OBL_RC_ACT",
            "COM_RCL_EXCEPT",
            "COM_RC_IN_MODE",
            "EKF2_EV_CTRL",
            "EKF2_HGT_REF",
            "COM_LOW_BAT_ACT",  # 3 (Return at critical) as PX4 SITL ships it
        )
        if autopilot == "px4"
        else (
            "VISO_TYPE",
            "EK3_SRC1_POSXY",
            "EK3_SRC1_YAW",
            "FENCE_ACTION",
            "BATT_FS_CRT_ACT",  # 0 (None) with no pilot
            "BATT_LOW_VOLT",  # 10.5 V, a 3S level, on the simulated 4S pack
        )
    )

    async def scenario(fleet: Fleet) -> tuple[CheckReport, CheckReport, int]:
        async with CheckSession(mission, clock, context=ctx, policy=POLICY) as s:
            first = await s.check()
            fixed = await apply_fix(first, s, yes=True)
            second = await s.check()
            return first, second, len(fixed.written)

    with _fleet(mission, clock) as fleet:
        first, second, written = asyncio.run(scenario(fleet))
        for name in mission.vehicles:
            for param in must_fail:
                assert _worst(first, name, param) == "fail", (name, param)
                assert _worst(second, name, param) == "ok", (name, param)
        assert not audit_passes(first) and exit_status(first) == 1
        assert audit_passes(second), [str(v) for v in second.failures()]
        assert written >= len(must_fail) * len(mission.vehicles)
        # the simulator itself holds the new values (not only our cache)
        if autopilot == "px4":
            assert fleet["alpha"].param("COM_RCL_EXCEPT") == 4
            assert fleet["bravo"].param("EKF2_EV_CTRL") == 11
            assert fleet["charlie"].param("COM_LOW_BAT_ACT") == 2
        else:
            assert fleet["alpha"].param("EK3_SRC1_POSXY") == 6
            # 3.6 V a cell of the simulated 4S pack, the value derived from the mission's pack
            assert fleet["bravo"].param("BATT_LOW_VOLT") == pytest.approx(14.4, abs=1e-5)
            assert fleet["charlie"].param("BATT_FS_CRT_ACT") == 1
    assert first.vehicles["alpha"].info.flight_sw_version is not None  # AUTOPILOT_VERSION read


def test_duplicate_system_id_and_unreachable_vehicle_are_named(tmp_path: Path) -> None:
    mission = load_mission(_mission(tmp_path))
    ctx = mission_context(mission, pose_source="mocap", site="indoor")
    clock = ScaledClock(SPEED)
    alpha, bravo = mission.vehicles["alpha"], mission.vehicles["bravo"]
    specs = [  # bravo was set up with alpha's system id; charlie is not switched on
        VehicleSpec("alpha", "px4", 1, alpha.link, alpha.start, vehicle_sim(alpha.sim)),
        VehicleSpec("bravo", "px4", 1, bravo.link, bravo.start, vehicle_sim(bravo.sim)),
    ]
    with _fleet(mission, clock, specs):
        report = asyncio.run(run_check(mission, clock, context=ctx, policy=POLICY))
    a, b, c = (_rows(report, n) for n in ("alpha", "bravo", "charlie"))
    assert any(v.verdict == "fail" and "bravo" in v.why for v in a["system id"])
    assert any(v.verdict == "fail" and "alpha" in v.why for v in b["system id"])
    assert any("says system id 1" in v.why for v in b["system id"])
    link = c["link"][0]
    assert link.verdict == "fail" and link.vehicle == "charlie"
    assert mission.vehicles["charlie"].link.removeprefix("udpin:") in link.why
    assert not report.vehicles["charlie"].info.reachable
    assert exit_status(report) == 1


def test_no_parameter_is_written_to_an_armed_vehicle(tmp_path: Path) -> None:
    # outdoors (GPS) so the simulated vehicle may arm; no auto-disarm while we check
    path = _mission(tmp_path, alpha={"COM_DISARM_PRFLT": 0.0})
    mission = load_mission(path)
    ctx = mission_context(mission, pose_source="mocap", site="indoor")
    clock = ScaledClock(SPEED)

    async def scenario(fleet: Fleet) -> Any:
        async with CheckSession(mission, clock, context=ctx, policy=POLICY) as s:
            await s.manager.wait_connected(POLICY.heartbeat_timeout)
            await s.manager.vehicle("alpha").arm()
            report = await s.check()
            assert report.vehicles["alpha"].info.armed
            return await apply_fix(report, s, yes=True)

    with _fleet(mission, clock) as fleet:
        before = {n: fleet["alpha"].param(n) for n in ("COM_RCL_EXCEPT", "EKF2_EV_CTRL")}
        result = asyncio.run(scenario(fleet))
        after = {n: fleet["alpha"].param(n) for n in before}
        assert fleet["alpha"].state().armed
        assert fleet["bravo"].param("COM_RCL_EXCEPT") == 4
    assert after == before
    alpha = [o for o in result.outcomes if o.vehicle == "alpha"]
    assert alpha and all(o.status == "refused" and "is armed" in o.message for o in alpha), alpha
    bravo = [o for o in result.outcomes if o.vehicle == "bravo"]
    assert bravo and all(o.status == "written" for o in bravo), bravo


def test_cli_exit_status_and_json_report(tmp_path: Path) -> None:
    from gcs.cli import main

    path = _mission(tmp_path)
    mission = load_mission(path)
    out = tmp_path / "report.json"
    with _fleet(mission, ScaledClock(SPEED)):
        status = main(["check", str(path), "--pose-source", "mocap", "--json", str(out)])
        fixed = main(["check", str(path), "--pose-source", "mocap", "--fix", "--yes"])
    assert status == 1
    assert fixed == 0  # the second audit, after --fix, passes
    report = json.loads(out.read_text())
    assert report["passes"] is False
    rows = {v["parameter"]: v for v in report["vehicles"]["alpha"]["verdicts"]}
    assert rows["COM_RCL_EXCEPT"]["verdict"] == "fail" and rows["COM_RCL_EXCEPT"]["fix"] == 4
    assert report["vehicles"]["bravo"]["info"]["firmware"].startswith("1.14")


def test_a_vehicle_running_other_firmware_is_named_and_not_audited(tmp_path: Path) -> None:
    mission = load_mission(_mission(tmp_path))  # the mission says px4 everywhere
    ctx = mission_context(mission, pose_source="mocap", site="indoor")
    clock = ScaledClock(SPEED)
    specs = [
        VehicleSpec(
            n, "ardupilot" if n == "bravo" else "px4", v.sysid, v.link, v.start, vehicle_sim(v.sim)
        )
        for n, v in mission.vehicles.items()
    ]
    with _fleet(mission, clock, specs):
        report = asyncio.run(run_check(mission, clock, context=ctx, policy=POLICY))
    bravo = _rows(report, "bravo")
    assert bravo["autopilot"][0].verdict == "fail" and "ARDUPILOTMEGA" in bravo["autopilot"][0].why
    assert "COM_OBL_RC_ACT" not in bravo and not report.vehicles["bravo"].params
    assert "COM_OBL_RC_ACT" in _rows(report, "alpha")


def test_preflight_borrows_the_runners_open_links(tmp_path: Path) -> None:
    mission = load_mission(_mission(tmp_path))
    clock = ScaledClock(SPEED)

    async def scenario() -> tuple[CheckReport, bool]:
        async with LinkManager.from_mission(mission, clock) as manager:
            report = await run_check(mission, clock, manager=manager, policy=POLICY)
            return report, all(link.is_open for link in manager.links.values())

    with _fleet(mission, clock):
        report, still_open = asyncio.run(scenario())
    assert still_open
    assert not audit_passes(report)
    rows = failure_rows(report)
    assert any(v == "charlie" and c == "audit COM_RCL_EXCEPT" for v, c, _ in rows)
    assert all(detail for _, _, detail in rows)


def test_fix_writes_nothing_when_declined_or_when_a_vehicle_goes_quiet(tmp_path: Path) -> None:
    mission = load_mission(_mission(tmp_path))
    ctx = mission_context(mission, pose_source="mocap", site="indoor")
    clock = ScaledClock(SPEED)
    questions: list[str] = []

    def decline(question: str) -> bool:
        questions.append(question)
        return False

    async def scenario(fleet: Fleet) -> tuple[Any, Any]:
        async with CheckSession(mission, clock, context=ctx, policy=POLICY) as s:
            report = await s.check()
            declined = await apply_fix(report, s, confirm=decline)
            fleet["alpha"].cut_link()
            await clock.sleep(POLICY.armed_fresh_s + 1.0)
            quiet = await apply_fix(report, s, yes=True)
            return declined, quiet

    with _fleet(mission, clock) as fleet:
        before = fleet["alpha"].param("COM_RCL_EXCEPT")
        declined, quiet = asyncio.run(scenario(fleet))
        assert fleet["alpha"].param("COM_RCL_EXCEPT") == before
        assert fleet["bravo"].param("COM_RCL_EXCEPT") == 4  # written by the second, --yes run
    assert questions and all(o.status == "skipped" for o in declined.outcomes)
    alpha = [o for o in quiet.outcomes if o.vehicle == "alpha"]
    assert alpha and all(o.status == "refused" and "no fresh HEARTBEAT" in o.message for o in alpha)


def test_a_vehicle_that_signs_for_an_unsigned_mission_is_named(tmp_path: Path) -> None:
    data = yaml.safe_load(_mission(tmp_path).read_text())
    data["vehicles"]["alpha"]["sim"]["signing_key"] = "hex:" + "ab" * 32
    path = tmp_path / "signed.yaml"
    path.write_text(yaml.safe_dump(data))
    mission = load_mission(path)
    ctx = mission_context(mission, pose_source="mocap", site="indoor")
    clock = ScaledClock(SPEED)
    policy = CheckPolicy(heartbeat_timeout=4.0, params=ParamPolicy(timeout=0.5, attempts=1))
    with _fleet(mission, clock):
        report = asyncio.run(run_check(mission, clock, context=ctx, policy=policy))
    alpha = _rows(report, "alpha")
    assert alpha["signing"][0].verdict == "fail" and "signs" in alpha["signing"][0].why
    assert alpha["parameters"][0].verdict == "fail"  # it ignores our unsigned requests
    assert _rows(report, "bravo")["signing"][0].verdict == "ok"


def test_a_signing_mission_names_the_vehicle_that_does_not_sign(tmp_path: Path) -> None:
    data = yaml.safe_load(_mission(tmp_path).read_text())
    data["vehicles"]["alpha"]["sim"]["signing_key"] = "hex:" + "cd" * 32
    path = tmp_path / "signed.yaml"
    path.write_text(yaml.safe_dump(data))
    mission = load_mission(path)
    ctx = mission_context(mission, pose_source="mocap", site="indoor", signing=True)
    clock = ScaledClock(SPEED)

    async def scenario() -> CheckReport:
        async with LinkManager.from_mission(mission, clock) as manager:
            manager.enable_signing(SigningKey(bytes([0xCD] * 32)), 0, accept_unsigned=True)
            return await run_check(mission, clock, manager=manager, context=ctx, policy=POLICY)

    with _fleet(mission, clock):
        report = asyncio.run(scenario())
    alpha, bravo = _rows(report, "alpha"), _rows(report, "bravo")
    assert alpha["signing"][0].verdict == "ok"
    assert alpha["COM_RCL_EXCEPT"][0].verdict == "fail"  # signed requests answered
    assert bravo["signing"][0].verdict == "fail" and "does not" in bravo["signing"][0].why


def test_the_missions_signing_section_is_used_and_checked(tmp_path: Path) -> None:
    key = "5e" * 32
    data = yaml.safe_load(_mission(tmp_path).read_text())
    data["signing"] = {"key": key}
    data["vehicles"]["alpha"]["sim"]["signing_key"] = "hex:" + key
    path = tmp_path / "signed.yaml"
    path.write_text(yaml.safe_dump(data))
    mission = load_mission(path)
    ctx = mission_context(mission, pose_source="mocap")
    assert ctx.signing  # inferred from the signing: section
    clock = ScaledClock(SPEED)
    with _fleet(mission, clock):
        report = asyncio.run(run_check(mission, clock, context=ctx, policy=POLICY))
    alpha, bravo = _rows(report, "alpha"), _rows(report, "bravo")
    assert alpha["signing"][0].verdict == "ok" and "COM_RCL_EXCEPT" in alpha
    assert bravo["signing"][0].verdict == "fail" and "does not" in bravo["signing"][0].why
