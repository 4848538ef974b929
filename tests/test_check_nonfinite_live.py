"""``gcs check`` over a live link fails a parameter the vehicle holds as NaN.

Real PX4 v1.16 stores and echoes NaN written by PARAM_SET (``../shared/golden/README.md``).
The echo must reach the audit through the link (which once dropped non-finite PARAM_VALUEs as
corrupt, so the live check saw a parameter gone missing: a warning, not a failure) and the
audit must fail it. The simulated PX4 stores NaN as the real one does.
"""

from __future__ import annotations

import asyncio
import math
from pathlib import Path

import pytest
from pymavlink import mavutil

from gcs.check.context import mission_context
from gcs.check.report import CheckReport
from gcs.check.run import CheckSession
from gcs.config.mission import load_mission
from gcs.mission.dry_run_fleet import mission_fleet
from spacetime.clock import ScaledClock
from tests.test_check_sitl import POLICY, SPEED, _mission, _worst

M = mavutil.mavlink
pytestmark = pytest.mark.slow


def test_a_parameter_held_as_nan_fails_the_live_check(tmp_path: Path) -> None:
    mission = load_mission(_mission(tmp_path, "px4"))
    ctx = mission_context(mission, pose_source="mocap", site="indoor")
    clock = ScaledClock(SPEED)

    async def scenario() -> tuple[CheckReport, float]:
        async with CheckSession(mission, clock, context=ctx, policy=POLICY) as s:
            await s.check()
            found = s.state_of("alpha")
            assert found is not None
            link, state = found
            link.send(
                link.mav.param_set_encode(
                    1, 1, b"COM_OF_LOSS_T", math.nan, M.MAV_PARAM_TYPE_REAL32
                ),
                state,
            )
            await asyncio.sleep(1.0 / SPEED)
            return await s.check(), float(state.params["COM_OF_LOSS_T"].value)

    with mission_fleet(mission, clock):
        report, held = asyncio.run(scenario())
    assert math.isnan(held)
    assert _worst(report, "alpha", "COM_OF_LOSS_T") == "fail"
