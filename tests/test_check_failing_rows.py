"""Every way a parameter can fail the audit gives a row with the same facts in it.

A value outside the rules, a value the firmware does not define (``gcs/check/enums.py``) and
NaN or an infinity (``test_check_nonfinite.py``) each fail by their own path through
``audit.evaluate``. Whatever the path, the row names the vehicle and the value it holds, says
what the rules need as the row says once the value is right, and marks a fix that only takes
effect after a reboot as the parameter's other failing rows do; one failing parameter never
stops the others being judged; and a check that did not measure the vision pipeline leaves
only the vision-delay row out.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator

import pytest

from gcs.check.audit import evaluate
from gcs.check.enums import ENUMS
from gcs.check.model import MissionContext, VehiclePlan, Verdict
from gcs.check.rules import MEASURED_REFS, RULES, Autopilot
from sitl.params import ARDUPILOT_PARAMS, PX4_PARAMS
from tests.test_check_rules import _ctx, _defaults, _info

_TABLES = {"px4": PX4_PARAMS, "ardupilot": ARDUPILOT_PARAMS}
BOTH: list[Autopilot] = ["px4", "ardupilot"]
KINDS = list(itertools.product(("mocap", "gps"), ("indoor", "outdoor"), (False, True)))
# finite values tried to find one that fails a parameter's rules by its bounds
PROBES = [-1e6, -100.0, -1.0, 0.0, 0.05, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 60.0, 100.0, 1e6]


def _rows(autopilot: Autopilot, ctx: MissionContext, **held: float) -> dict[str, Verdict]:
    params = _defaults(_TABLES[autopilot]) | held
    return {v.parameter: v for v in evaluate(RULES, params, _info(), ctx)}


def _undefined_value(autopilot: Autopilot, name: str) -> float:
    values = ENUMS[autopilot][name]
    return float(max(values) + 1)


def _contexts() -> Iterator[tuple[Autopilot, MissionContext]]:
    for autopilot in BOTH:
        for pose, site, rc in KINDS:
            yield autopilot, _ctx(autopilot, pose_source=pose, site=site, rc=rc)


def _bounds_reboot(autopilot: Autopilot, ctx: MissionContext, name: str) -> bool | None:
    """The reboot flag of a row failing by its bounds (finite, defined), if a probe finds one."""
    for probe in PROBES:
        if name in ENUMS[autopilot] and int(probe) not in ENUMS[autopilot][name]:
            continue
        row = _rows(autopilot, ctx, **{name: probe})[name]
        if row.verdict != "ok":
            return row.reboot
    return None


def _check_row(row: Verdict, held: float, autopilot: Autopilot, ctx: MissionContext) -> None:
    assert row.verdict == "fail" and row.vehicle == "alpha"
    assert row.value is not None
    assert row.value == held or (math.isnan(held) and math.isnan(float(row.value)))
    if row.fix is not None:
        fixed = _rows(autopilot, ctx, **{row.parameter: row.fix})[row.parameter]
        assert fixed.verdict == "ok", f"{row.parameter}: the fix {row.fix} is accepted"
        assert row.needed == fixed.needed, "the same need as the row once the value is right"


def test_an_undefined_or_nonfinite_value_fails_with_the_facts_of_its_row() -> None:
    reboots = 0
    for autopilot, ctx in _contexts():
        judged = _rows(autopilot, ctx)
        for name in judged:
            if judged[name].value is None:
                continue  # not reported: a warning of its own
            held_values = [math.nan, math.inf, -math.inf]
            if name in ENUMS[autopilot]:
                held_values.append(_undefined_value(autopilot, name))
            bounds_reboot = _bounds_reboot(autopilot, ctx, name)
            for held in held_values:
                rows = _rows(autopilot, ctx, **{name: held})
                row = rows[name]
                _check_row(row, held, autopilot, ctx)
                if bounds_reboot is not None:
                    assert row.reboot is bounds_reboot, f"{name} = {held}: reboot as the others"
                    reboots += bounds_reboot
                # the other parameters are judged as before
                others = {k: v for k, v in rows.items() if k != name}
                assert others == {k: v for k, v in judged.items() if k != name}
    assert reboots > 0, "some parameter's fix needs a reboot (else the flag is not checked)"


@pytest.mark.parametrize("autopilot", BOTH)
def test_a_check_without_a_measured_pipeline_leaves_out_only_the_vision_delay(
    autopilot: Autopilot,
) -> None:
    measured = _ctx(autopilot)
    plan = measured.vehicles["alpha"]
    assert set(plan.refs) >= MEASURED_REFS, "the test's plan carries a measured pipeline"
    refs = {k: v for k, v in plan.refs.items() if k not in MEASURED_REFS}
    unmeasured = MissionContext(
        vehicles={"alpha": VehiclePlan("alpha", autopilot, plan.link, plan.sysid, refs)},
        mission="t",
        pose_source="mocap",
        site="indoor",
        rc=False,
        signing=False,
    )
    with_delay = _rows(autopilot, measured)
    without = _rows(autopilot, unmeasured)
    delay = {"px4": "EKF2_EV_DELAY", "ardupilot": "VISO_DELAY_MS"}[autopilot]
    assert delay in with_delay and set(with_delay) - set(without) == {delay}
    assert {k: v for k, v in with_delay.items() if k != delay} == without
