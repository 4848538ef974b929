"""The vision delay ``gcs check`` derives from the measured pipeline, and says to set.

Pure: what each firmware needs of a measured pipeline, its accepted bounds and the value
``--fix`` writes. In the simulator: a simulated Motive whose frames say they left 20 ms after
exposure, links with known injected delays, and the audit reading both legs back within a few
milliseconds, judging ``EKF2_EV_DELAY`` / ``VISO_DELAY_MS`` by them and fixing them.
"""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import example, given
from hypothesis import strategies as st

from gcs.check.audit import holds
from gcs.check.fix import apply_fix
from gcs.check.rules import VISION_DELAY_RULES
from gcs.check.run import CheckPolicy, CheckSession
from gcs.check.vision_delay import (
    PX4_CONVERGES_BELOW_S,
    RANGE_MS,
    REF_HI,
    REF_LO,
    REF_NEEDED,
    ROW_VISION_DELAY,
    TOLERANCE_MS,
    PipelineLatency,
)
from gcs.config.mission import load_mission
from gcs.link import ParamPolicy
from gcs.mission.dry_run_mocap import fleet_feed
from sitl.natnet_server import NatNetServer
from spacetime.clock import ScaledClock
from tests.test_check_sitl import _fleet, _mission

seconds = st.floats(min_value=0.0, max_value=0.5)


@given(mocap=seconds, link=seconds, rtt=seconds, autopilot=st.sampled_from(["px4", "ardupilot"]))
@example(mocap=0.02, link=0.004, rtt=PX4_CONVERGES_BELOW_S, autopilot="px4")  # just too slow
@example(mocap=0.4, link=0.3, rtt=0.6, autopilot="ardupilot")  # beyond VISO_DELAY_MS's range
def test_the_needed_delay_is_inside_its_bounds_and_the_parameters_range(
    mocap: float, link: float, rtt: float, autopilot: str
) -> None:
    lat = PipelineLatency(mocap, link, rtt)
    refs = lat.refs(autopilot)
    lo, hi = RANGE_MS[autopilot]
    assert lo <= refs[REF_LO] <= refs[REF_NEEDED] <= refs[REF_HI] <= hi
    if lo < refs[REF_NEEDED] < hi:  # unclamped: at least 5 ms of slack either side in range
        assert refs[REF_HI] - refs[REF_NEEDED] >= min(TOLERANCE_MS, hi - refs[REF_NEEDED])
    fast_px4 = autopilot == "px4" and rtt < PX4_CONVERGES_BELOW_S
    want = 0.0 if fast_px4 else min(hi, round((mocap + link) * 1e3))
    assert refs[REF_NEEDED] == want
    # the value --fix writes satisfies the rule it fixes
    rule = next(r for r in VISION_DELAY_RULES if r.autopilot == autopilot)
    assert holds(rule, refs[REF_NEEDED], refs)


def test_what_each_firmware_is_told() -> None:
    slow = PipelineLatency(0.020, 0.008, 0.016)  # TIMESYNC too slow for PX4 to converge
    fast = PipelineLatency(0.020, 0.001, 0.002)
    assert slow.needed_ms("px4") == pytest.approx(28.0)
    assert slow.needed_ms("ardupilot") == pytest.approx(28.0)
    assert fast.needed_ms("px4") == 0.0  # PX4 fuses at the stamped capture time
    assert fast.needed_ms("ardupilot") == pytest.approx(21.0)
    assert "on arrival" in slow.describe("px4") and "capture time" in fast.describe("px4")


# --- in the simulator ---------------------------------------------------------------------

SPEED = 1.0  # measured legs are in clock time: a busy machine adds its lag times the speed
POLICY = CheckPolicy(
    heartbeat_timeout=4.0,
    params=ParamPolicy(timeout=3.0, attempts=3),
    armed_fresh_s=10.0,
    timesync_count=20,
    mocap_sample_s=1.5,
)
MOTIVE_MS = 20.0
LINK_MS = {"alpha": 8.0, "bravo": 0.0, "charlie": 3.0}


BODIES = {"alpha": "cf1", "bravo": "cf2", "charlie": "cf3"}


def _with_mocap(path: Path, port: int) -> Path:
    """The mission at ``path`` with an OptiTrack section pointing at ``port``."""
    data: dict[str, Any] = yaml.safe_load(path.read_text())
    data["mocap"] = {
        "system": "optitrack",
        "host": "127.0.0.1",
        "port": port,
        "up_axis": "y",
        "bodies": BODIES,
    }
    out = path.with_name("mocap-mission.yaml")
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_gcs_check_measures_the_pipeline_and_fixes_the_delay(
    tmp_path: Path, autopilot: str
) -> None:
    clock = ScaledClock(SPEED)
    path = _mission(tmp_path, autopilot)
    first = load_mission(path)  # the simulated vehicles, before the server has its port

    async def scenario(fleet: Any) -> tuple[Any, Any, Any]:
        server = NatNetServer(
            fleet_feed(fleet.true_poses, BODIES),
            list(BODIES.values()),
            latency_ms=MOTIVE_MS,
            clock=clock,
            rate_hz=100,
        )
        await server.start()
        try:
            mission = load_mission(_with_mocap(path, server.port))
            async with CheckSession(mission, clock, policy=POLICY) as s:
                before = await s.check()
                fixed = await apply_fix(before, s, yes=True)
                after = await s.check()
            return before, fixed, after
        finally:
            await server.stop()

    with _fleet(first, clock) as fleet:
        for name, ms in LINK_MS.items():
            fleet[name].set_latency(ms)
        before, fixed, after = asyncio.run(scenario(fleet))
    param = "EKF2_EV_DELAY" if autopilot == "px4" else "VISO_DELAY_MS"
    for name, link_ms in LINK_MS.items():
        rows = {v.parameter: v for v in before.vehicles[name].verdicts}
        row = rows[ROW_VISION_DELAY]
        assert row.verdict == "ok", row
        pipeline_ms = MOTIVE_MS + link_ms
        fast_px4 = autopilot == "px4" and 2 * link_ms < PX4_CONVERGES_BELOW_S * 1e3
        want = 0.0 if fast_px4 else pipeline_ms
        # the value to set, measured: Motive's stamped 20 ms plus the injected one-way delay
        # (and a busy machine's scheduling, which only ever adds)
        got = float(str(row.value).split()[0])
        assert want - 1.5 <= got <= want + 10.0, (name, row)
        judged = rows[param]
        default = 0.0 if autopilot == "px4" else 10.0
        assert judged.value == default
        if abs(default - got) > max(TOLERANCE_MS, 0.25 * got):
            assert judged.verdict == "warn" and judged.fix == pytest.approx(got, abs=0.5)
        else:
            assert judged.verdict == "ok"
        again = {v.parameter: v for v in after.vehicles[name].verdicts}[param]
        assert again.verdict == "ok", again
    written = {o.vehicle for o in fixed.outcomes if o.status == "written"}
    assert written, fixed.outcomes
