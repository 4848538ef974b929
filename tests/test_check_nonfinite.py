"""``gcs check`` fails a NaN or an infinity in any audited parameter.

PX4 v1.16 stores and echoes whatever float PARAM_SET sends (../shared/golden/README.md), so a
vehicle can hold NaN or inf; what its code then does is undefined C++ (a NaN COM_OF_LOSS_T on
PX4 SITL: the offboard loss never fires, tests/test_sitl_param_semantics.py). The audit says
so on one line that names the vehicle and the parameter, whatever the rules would allow.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from gcs.check.audit import evaluate
from gcs.check.model import MissionContext
from gcs.check.report import CheckReport, VehicleReport, audit_passes, exit_status, verdict_lines
from gcs.check.rules import RULES
from sitl.params import ARDUPILOT_PARAMS, PX4_PARAMS
from tests.test_check_rules import _ctx, _defaults, _info

NONFINITE = st.sampled_from([math.nan, math.inf, -math.inf])
_TABLES = {"px4": PX4_PARAMS, "ardupilot": ARDUPILOT_PARAMS}


def _audited_in(ctx: MissionContext, autopilot: str) -> list[str]:
    params = _defaults(_TABLES[autopilot])
    return [v.parameter for v in evaluate(RULES, params, _info(), ctx) if v.value is not None]


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
@given(data=st.data(), value=NONFINITE)
@example(data=None, value=math.nan)
def test_a_nonfinite_value_fails_whatever_the_rules_allow(
    autopilot: str, data: st.DataObject | None, value: float
) -> None:
    ctx = _ctx(autopilot)
    audited = _audited_in(ctx, autopilot)
    assert audited, "the context switches rules on"
    name = audited[0] if data is None else data.draw(st.sampled_from(audited))
    params = _defaults(_TABLES[autopilot]) | {name: value}
    verdicts = {v.parameter: v for v in evaluate(RULES, params, _info(), ctx)}
    v = verdicts[name]
    assert v.verdict == "fail" and v.vehicle == "alpha"
    assert v.fix is None or math.isfinite(v.fix)
    report = CheckReport(ctx, {"alpha": VehicleReport("alpha", _info(), params, (v,))})
    assert not audit_passes(report) and exit_status(report) == 1
    (line,) = verdict_lines(report)
    assert line.startswith(f"alpha: {name} = ") and "\n" not in line
    assert "not a number the firmware can act on" in line


def test_px4_loss_time_of_nan_or_inf_fails_though_its_rules_bound_it_only_partly() -> None:
    ctx = _ctx("px4")
    for value in (math.nan, math.inf, -math.inf):
        params = _defaults(PX4_PARAMS) | {"COM_OF_LOSS_T": value}
        (v,) = [x for x in evaluate(RULES, params, _info(), ctx) if x.parameter == "COM_OF_LOSS_T"]
        assert v.verdict == "fail"
        assert v.fix is not None and 0 < v.fix <= 1.0  # --fix writes a usable loss time
    finite = {v.parameter: v for v in evaluate(RULES, _defaults(PX4_PARAMS), _info(), ctx)}
    assert finite["COM_OF_LOSS_T"].verdict == "ok"  # the factory 1 s passes
