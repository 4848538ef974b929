"""``gcs check`` over the recorded parameter sets gives the verdicts it gave the live vehicles.

The connect recordings hold each vehicle's full parameter download with factory values; the PX4
flight recording holds the reads ``gcs fly`` made after ``gcs check --fix`` had written its
fixes. Nothing here names a parameter: what ``--fix`` changed is what differs between the two
recordings, and the audit must have failed (or warned about) exactly those in the factory set,
proposed a fix for each, and pass every one of them in the fixed set.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import pytest

from gcs.check import recorded
from gcs.check.audit import fixes
from gcs.check.context import mission_context
from gcs.check.model import MissionContext, Verdict
from gcs.check.report import EXIT_FAIL, CheckReport, exit_status
from gcs.check.rules import RULES
from gcs.cli import main
from gcs.config.mission import load_mission
from tests.golden_data import needs_golden, recording

pytestmark = needs_golden

MISSIONS = {"px4": "field-px4", "ardupilot": "field-ardupilot"}


@cache
def _read(paths: tuple[Path, ...], sysid: int) -> recorded.RecordedVehicle:
    return recorded.read_recorded(paths, sysid)


def read_recorded(paths: list[Path], sysid: int) -> recorded.RecordedVehicle:
    return _read(tuple(paths), sysid)


@cache
def _check(paths: tuple[Path, ...], firmware: str) -> CheckReport:
    return recorded.check_recorded(paths, context(firmware))


def check_recorded(paths: list[Path], ctx: MissionContext) -> CheckReport:
    firmware = next(iter(ctx.vehicles.values())).autopilot
    return _check(tuple(paths), firmware)


def context(firmware: str) -> MissionContext:
    return mission_context(load_mission(f"mission_configs/missions/{MISSIONS[firmware]}.yaml"))


@pytest.mark.parametrize("firmware", ["px4", "ardupilot"])
@pytest.mark.parametrize("n", [1, 2, 3])
def test_factory_download_is_whole_and_decoded(firmware: str, n: int) -> None:
    rec = read_recorded([recording(firmware, f"connect-vehicle-{n}.tlog")], n)
    assert rec.param_count is not None
    # every parameter of the download arrived: PX4 adds _HASH_CHECK outside the count, and a
    # value that changes later is sent again with index 65535 (ArduPilot's STAT_RUNTIME)
    indices = {p.index for p in rec.state.params.values()}
    names = {k for k in rec.params if k != "_HASH_CHECK"}
    assert len(names) == rec.param_count
    assert indices - {65535} <= set(range(rec.param_count))
    # the system id parameter is the recording's own source system, decoded as an integer
    sysid_param = "MAV_SYS_ID" if firmware == "px4" else "MAV_SYSID"  # 4.7: was SYSID_THISMAV
    assert rec.params[sysid_param] == n
    assert float(rec.params[sysid_param]).is_integer()


def test_px4_fix_changed_what_the_factory_audit_faulted() -> None:
    factory = read_recorded([recording("px4", "connect-vehicle-1.tlog")], 1)
    flown = read_recorded([recording("px4", "flight-one-vehicle.tlog")], 1)
    assert flown.params, "the flight recording holds no parameter reads"
    ctx = context("px4")
    changed = {n for n, v in flown.params.items() if v != factory.params[n]}
    proposed = fixes(RULES, factory.params, "alpha", ctx)
    assert changed, "the flight's reads equal the factory values: --fix changed nothing?"
    # what --fix wrote (the reads that differ) is what the factory audit wanted to fix ...
    assert changed == set(proposed) & set(flown.params)
    factory_rows = rows(check_recorded([recording("px4", "connect-vehicle-1.tlog")], ctx))
    assert all(factory_rows[n].verdict != "ok" for n in changed)
    assert any(factory_rows[n].verdict == "fail" for n in changed)
    # ... and every rule on a parameter the flight read passes after the fix
    both = [recording("px4", "connect-vehicle-1.tlog"), recording("px4", "flight-one-vehicle.tlog")]
    fixed_rows = rows(check_recorded(both, ctx))
    for name in flown.params:
        if name in fixed_rows:
            assert fixed_rows[name].verdict == "ok", fixed_rows[name]

    # the vehicle flew: the audit that let it take off failed nothing
    assert check_recorded(both, ctx).vehicles["alpha"].outcome != "fail"
    assert (
        check_recorded([recording("px4", "connect-vehicle-1.tlog")], ctx).vehicles["alpha"].outcome
        == "fail"
    )


@pytest.mark.parametrize("firmware", ["px4", "ardupilot"])
def test_three_factory_vehicles_get_one_verdict(firmware: str) -> None:
    """Three instances of one firmware with factory values: the same verdict on every rule."""
    ctx = context(firmware)
    names = list(ctx.vehicles)
    paths = [recording(firmware, f"connect-vehicle-{n}.tlog") for n in (1, 2, 3)]
    report = check_recorded(paths, ctx)
    verdicts = [
        {v.parameter: v.verdict for v in report.vehicles[n].verdicts if v.parameter in RULE_PARAMS}
        for n in names
    ]
    assert verdicts[0] and verdicts[0] == verdicts[1] == verdicts[2]
    # a vehicle with factory parameters is not fit for the mission: the live audit failed it
    assert exit_status(report) == EXIT_FAIL


def test_ardupilot_flight_flew_factory_values() -> None:
    """README: ArduPilot's flights ran on factory values, so the flight's reads are the factory's."""
    factory = read_recorded([recording("ardupilot", "connect-vehicle-1.tlog")], 1)
    flown = read_recorded([recording("ardupilot", "flight-one-vehicle.tlog")], 1)
    audited = set(flown.params) & RULE_PARAMS
    assert audited
    assert {n: flown.params[n] for n in audited} == {n: factory.params[n] for n in audited}
    ctx = context("ardupilot")
    before = rows(check_recorded([recording("ardupilot", "connect-vehicle-1.tlog")], ctx))
    after = rows(
        check_recorded(
            [
                recording("ardupilot", "connect-vehicle-1.tlog"),
                recording("ardupilot", "flight-one-vehicle.tlog"),
            ],
            ctx,
        )
    )
    assert {n: v.verdict for n, v in before.items()} == {n: v.verdict for n, v in after.items()}


def test_cli_from_tlog(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``gcs check --from-tlog``: the factory PX4 fails, the fixed set's JSON holds the fixed
    values and fails nothing on the vehicle; ``--fix`` with a log is refused in one line."""
    factory = str(recording("px4", "connect-vehicle-1.tlog"))
    flight = str(recording("px4", "flight-one-vehicle.tlog"))
    mission = f"mission_configs/missions/{MISSIONS['px4']}.yaml"
    out = tmp_path / "r.json"
    cmd = ["check", mission, "--from-tlog", factory]
    assert main([*cmd, "--from-tlog", flight, "--json", str(out)]) in (0, 1)
    alpha = json.loads(out.read_text())["vehicles"]["alpha"]
    assert alpha["outcome"] != "fail"
    flown = read_recorded([Path(flight)], 1).params
    assert all(alpha["params"][n] == v for n, v in flown.items())
    assert main([*cmd, "--json", str(out)]) == EXIT_FAIL
    assert json.loads(out.read_text())["vehicles"]["alpha"]["outcome"] == "fail"
    capsys.readouterr()
    assert main([*cmd, "--fix"]) == 2
    said = capsys.readouterr()
    assert "--from-tlog" in said.out + said.err
    assert len((said.out + said.err).strip().splitlines()) <= 2


RULE_PARAMS = {n for r in RULES for n in r.names}


def rows(report: CheckReport) -> dict[str, Verdict]:
    return {v.parameter: v for v in report.vehicles["alpha"].verdicts}
