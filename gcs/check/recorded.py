"""The audit over a telemetry log instead of a live link: ``gcs check MISSION --from-tlog FILE``.

A ``.tlog`` that holds a vehicle's PARAM_VALUE answers (a parameter download, or the reads
``gcs fly`` makes before it arms) is a parameter set as the vehicle reported it. Each packet of
the vehicle's autopilot component goes through the vehicle state's own handlers, the path a
live link takes: the HEARTBEAT picks the autopilot strategy, AUTOPILOT_VERSION its parameter
encoding, and PARAM_VALUE is decoded as on the wire (PX4's integers byte-wise). Several logs
are read in order, a later value replacing an earlier one (factory values from a connect log,
then what a flight log read after ``--fix``). The verdicts are those of ``gcs.check.audit``,
with the identity and swarm rows from what the log says of the vehicle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink import mavutil

from gcs.check.audit import evaluate
from gcs.check.identity import identity_checks, swarm_checks
from gcs.check.model import MissionContext, VehicleInfo, Verdict
from gcs.check.report import CheckReport, VehicleReport
from gcs.check.rules import RULES, Rule
from gcs.link.autopilot import attach_strategy
from gcs.link.vehicle_state import VehicleState
from gcs.record.errors import RecordingError
from gcs.record.tlog import read_tlog_raw

_mav = mavutil.mavlink


@dataclass
class RecordedVehicle:
    """What the logs said of one system id: its state as a link would have built it."""

    sysid: int
    state: VehicleState
    params: dict[str, float] = field(default_factory=dict)
    """Every PARAM_VALUE heard, decoded (the last value of each name wins)."""
    param_count: int | None = None

    @property
    def heard(self) -> bool:
        return self.state.heartbeat is not None


def read_recorded(paths: Sequence[str | Path], sysid: int, name: str = "") -> RecordedVehicle:
    """Replay the packets of ``sysid``'s autopilot (component 1) from ``paths``, in order."""
    state = VehicleState(name=name or f"sysid {sysid}", sysid=sysid)
    out = RecordedVehicle(sysid=sysid, state=state)
    for path in paths:
        if not Path(path).is_file():
            raise RecordingError(f"{path}: no such tlog file")
        for rec in read_tlog_raw(path):
            m = rec.msg
            if m is None or m.get_srcSystem() != sysid:
                continue
            if m.get_srcComponent() != _mav.MAV_COMP_ID_AUTOPILOT1:
                continue
            first_beat = state.heartbeat is None
            if not state.handle(m, rec.t):
                continue
            if first_beat and state.heartbeat is not None:
                attach_strategy(state)
            if m.get_type() == "PARAM_VALUE":
                pv = state.params[m.param_id.rstrip("\x00")]
                out.params[pv.name] = float(pv.value)
                out.param_count = pv.count
    return out


def recorded_info(rec: RecordedVehicle, name: str, link: str) -> VehicleInfo:
    hb = rec.state.heartbeat
    if hb is None:
        return VehicleInfo(
            name=name, link=link, reachable=False, error=f"no HEARTBEAT of sysid {rec.sysid}"
        )
    version = rec.state.version
    return VehicleInfo(
        name=name,
        link=link,
        reachable=True,
        sysid=rec.sysid,
        autopilot=hb.autopilot,
        vehicle_type=hb.type,
        flight_sw_version=None if version is None else version.flight_sw_version,
        mavlink_version=2,  # a tlog of MAVLink 2 frames (the reader parses v2 only when set)
        armed=hb.armed,
    )


def check_recorded(
    paths: Sequence[str | Path],
    context: MissionContext,
    rules: Sequence[Rule] = RULES,
) -> CheckReport:
    """The audit of every mission vehicle whose sysid speaks in ``paths``."""
    link = ", ".join(str(p) for p in paths)
    infos: dict[str, VehicleInfo] = {}
    recs: dict[str, RecordedVehicle] = {}
    for name, plan in context.vehicles.items():
        recs[name] = read_recorded(paths, plan.sysid, name)
        infos[name] = recorded_info(recs[name], name, link)
    swarm = swarm_checks(infos, context)
    vehicles: dict[str, VehicleReport] = {}
    for name, rec in recs.items():
        info = infos[name]
        rows: list[Verdict] = identity_checks(info, context)
        rows += [v for v in swarm if v.vehicle == name]
        if rec.params:
            rows += evaluate(rules, rec.params, info, context)
        vehicles[name] = VehicleReport(name, info, dict(rec.params), tuple(rows))
    return CheckReport(context, vehicles)
