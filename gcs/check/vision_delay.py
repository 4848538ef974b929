"""The vision delay each autopilot should assume, from what ``gcs check`` measures.

The pipeline a pose travels, capture to autopilot, and how each leg is measured:

- **mocap leg** (exposure -> the GCS has the pose): ``t_received - t_capture`` of the pose
  source's samples over ``CheckPolicy.mocap_sample_s``, the median per vehicle. ``gcs check``
  reads the mission's mocap server for that long (the mission runner's own check reads the
  flight's pose source instead). For OptiTrack the capture time counts Motive's own
  processing (each NatNet frame's mid-exposure and transmit stamps); for Qualisys, Vicon and
  VRPN the fastest frame is taken as instantaneous, so the leg is a lower bound: their
  processing latency is not in their streams.
- **GCS leg** (pose -> message sent): a pose is forwarded inside the callback that publishes
  it, with no queue; not measured (well under a millisecond).
- **link leg** (sent -> autopilot): half the shortest TIMESYNC round trip
  (``gcs.link.timesync.measure``).

The pipeline latency is the sum of the mocap and link legs. What each firmware needs:

- ArduPilot: it keeps only the jitter of a pose's stamp (``correct_offboard_timestamp``), so it
  fuses the pose as if taken when it arrived: ``VISO_DELAY_MS`` = the whole pipeline latency.
- PX4: the GCS stamps the capture time in PX4's own clock (``gcs.link.vehicle_clock``) and PX4
  uses that stamp once its TIMESYNC has converged, which needs exchanges faster than 10 ms
  (``MAX_RTT_SAMPLE`` of PX4's ``Timesync``). Then ``EKF2_EV_DELAY`` should be what the stamp
  does not cover: 0 (the mocap leg's unmeasured part is the fastest frame's network delivery,
  below a millisecond on a lab network). Over a slower link PX4 stamps each pose on arrival,
  and ``EKF2_EV_DELAY`` = the whole pipeline latency.

The rules (``gcs.check.rules``) accept the needed value within ``max(TOLERANCE_MS, 25 %)``
and ``--fix`` writes it, rounded to 1 ms and kept inside the parameter's range. Without both
measurements the rules are not applied and the report says why.
"""

from __future__ import annotations

import asyncio
import contextlib
import statistics
from collections.abc import Mapping
from dataclasses import dataclass

from gcs.check.model import Verdict
from gcs.check.rules import EV_DELAY, EV_DELAY_HI, EV_DELAY_LO
from gcs.config.mocap import MocapConfig
from gcs.link.timesync import TimesyncResult
from gcs.mocap.backends import MocapConnectError
from gcs.pose.source import PoseSample, PoseSource
from spacetime.clock import Clock

TOLERANCE_MS = 5.0  # the smallest accepted difference; below it a pose moves < 5 mm at 1 m/s
TOLERANCE_FRACTION = 0.25
PX4_CONVERGES_BELOW_S = 0.010  # PX4 Timesync MAX_RTT_SAMPLE: slower exchanges are not used
RANGE_MS = {"px4": (0.0, 300.0), "ardupilot": (0.0, 250.0)}  # EKF2_EV_DELAY, VISO_DELAY_MS
REF_NEEDED, REF_LO, REF_HI = EV_DELAY.name, EV_DELAY_LO.name, EV_DELAY_HI.name
ROW_VISION_DELAY = "vision delay"


@dataclass(frozen=True)
class PipelineLatency:
    """One vehicle's measured legs (s) and what its autopilot should assume (ms)."""

    mocap_s: float
    link_s: float
    link_rtt_s: float

    @property
    def total_s(self) -> float:
        return self.mocap_s + self.link_s

    def needed_ms(self, autopilot: str) -> float:
        """The delay ``autopilot`` should be told (before rounding and clamping)."""
        if autopilot == "px4" and self.link_rtt_s < PX4_CONVERGES_BELOW_S:
            return 0.0  # PX4 fuses at the capture time the GCS stamped
        return self.total_s * 1e3

    def refs(self, autopilot: str) -> dict[str, float]:
        lo_range, hi_range = RANGE_MS[autopilot]
        need = min(max(round(self.needed_ms(autopilot)), lo_range), hi_range)
        tol = max(TOLERANCE_MS, TOLERANCE_FRACTION * need)
        return {
            REF_NEEDED: float(need),
            REF_LO: max(lo_range, need - tol),
            REF_HI: min(hi_range, need + tol),
        }

    def describe(self, autopilot: str) -> str:
        legs = (
            f"pipeline {self.total_s * 1e3:.1f} ms: mocap {self.mocap_s * 1e3:.1f} ms + "
            f"link {self.link_s * 1e3:.1f} ms"
        )
        if autopilot == "px4" and self.link_rtt_s < PX4_CONVERGES_BELOW_S:
            return legs + "; PX4 fuses at the capture time the GCS stamps (TIMESYNC < 10 ms)"
        if autopilot == "px4":
            return legs + "; TIMESYNC >= 10 ms: PX4 stamps poses on arrival"
        return legs + "; ArduPilot fuses a pose as if taken on arrival"


def latency_row(
    vehicle: str, autopilot: str, latency: PipelineLatency | None, missing: str
) -> Verdict:
    """The report's row saying what was measured (or why the delay rules were not applied)."""
    if latency is None:
        return Verdict(
            vehicle,
            ROW_VISION_DELAY,
            None,
            "measured pipeline latency",
            "warn",
            f"not measured ({missing}): the vision delay parameter is not checked",
        )
    return Verdict(
        vehicle,
        ROW_VISION_DELAY,
        f"{latency.needed_ms(autopilot):.0f} ms to set",
        "measured pipeline latency",
        "ok",
        latency.describe(autopilot),
    )


def combine(
    mocap_s: Mapping[str, float], synced: Mapping[str, TimesyncResult | None]
) -> dict[str, PipelineLatency]:
    """Each vehicle with both legs measured."""
    out = {}
    for name, leg in mocap_s.items():
        ts = synced.get(name)
        if ts is not None:
            out[name] = PipelineLatency(leg, ts.one_way_s, ts.rtt_s)
    return out


async def sample_mocap_leg(source: PoseSource, clock: Clock, duration_s: float) -> dict[str, float]:
    """Median ``t_received - t_capture`` per vehicle of a started source over ``duration_s``."""
    ages: dict[str, list[float]] = {}

    def on_pose(vehicle: str, s: PoseSample) -> None:
        ages.setdefault(vehicle, []).append(s.t_received - s.t_capture)

    stop = source.on_pose(on_pose)
    try:
        await clock.sleep(duration_s)
    finally:
        stop()
    return {v: statistics.median(a) for v, a in ages.items() if a}


async def measure_mocap_leg(
    config: MocapConfig, clock: Clock, duration_s: float, connect_timeout_s: float
) -> tuple[dict[str, float], str]:
    """Connect to the mission's mocap server, sample, disconnect: (legs, why none if empty)."""
    from gcs.mocap.source import make_pose_source

    cfg = config.model_copy(
        update={"connect_timeout_s": min(config.connect_timeout_s, connect_timeout_s)}
    )
    source = make_pose_source(cfg, clock)
    try:
        await source.start()
    except (MocapConnectError, OSError) as exc:
        return {}, f"mocap server: {exc}"
    try:
        legs = await sample_mocap_leg(source, clock, duration_s)
    finally:
        with contextlib.suppress(Exception):
            await asyncio.wait_for(source.stop(), 5.0)
    return legs, "" if legs else f"no pose from the mocap server in {duration_s:g} s"
