"""Talk to the vehicles for the audit: identify each and read its parameters.

``run_check`` connects through ``gcs.link`` (a ``LinkManager`` of the mission's links, the
caller's or its own), waits for every vehicle's HEARTBEAT, asks for AUTOPILOT_VERSION, notes
from the raw packets whether the vehicle speaks MAVLink 2 and signs, reads the parameters the
rules name (by name, with the link layer's retries), and judges it all with ``gcs.check.audit``.
A vehicle heard on its link under another system id than the mission's is still identified
(under the id it uses) so the report can say which id it has. ``CheckSession`` keeps the
links open between a check and ``gcs.check.fix.apply_fix``.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field

from pymavlink import mavutil
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

from gcs.check.audit import evaluate
from gcs.check.context import mission_context
from gcs.check.identity import AUTOPILOT_IDS, ROW_PARAMS, identity_checks, swarm_checks
from gcs.check.model import MissionContext, VehicleInfo, Verdict
from gcs.check.report import CheckReport, VehicleReport
from gcs.check.rules import RULES, Rule, rules_for
from gcs.check.vision_delay import (
    PipelineLatency,
    combine,
    latency_row,
    measure_mocap_leg,
    sample_mocap_leg,
)
from gcs.config.mission import MissionConfig
from gcs.link import (
    CommandDenied,
    CommandPolicy,
    CommandTimeout,
    LinkManager,
    ParamError,
    ParamPolicy,
    Vehicle,
    VehicleState,
    attach_strategy,
    param_read,
    request_message,
)
from gcs.link.connection import Link
from gcs.link.timesync import TimesyncResult, measure
from gcs.link.waiting import wait_until
from gcs.pose.source import PoseSource
from spacetime.clock import Clock

_mav = mavutil.mavlink


@dataclass(frozen=True)
class CheckPolicy:
    """Timeouts (clock seconds) of the audit's exchanges."""

    heartbeat_timeout: float = 5.0
    params: ParamPolicy = field(default_factory=lambda: ParamPolicy(timeout=1.0, attempts=3))
    version: CommandPolicy = field(default_factory=lambda: CommandPolicy(timeout=1.0, attempts=2))
    armed_fresh_s: float = 3.0
    """A write needs a HEARTBEAT at most this old, to know the vehicle is disarmed."""
    timesync_count: int = 10
    """TIMESYNC exchanges per vehicle (the shortest round trip is kept; 0 = none)."""
    mocap_sample_s: float = 1.0
    """How long a mocap mission's poses are sampled for the vision delay (0 = not at all)."""
    mocap_connect_s: float = 3.0
    """Give up reaching the mission's mocap server after this long (the check's own)."""


DEFAULT_CHECK_POLICY = CheckPolicy()

MAX_SILENT_READS = 3
"""Stop reading after this many parameters in a row got no answer and none ever did."""

ParamProgress = Callable[[str, int, int], None]
"""``progress(vehicle, done, total)`` while parameters are read."""


# -- what the raw packets say about the protocol ------------------------------------------------


@dataclass
class _Wire:
    """Per (link, system id): the MAVLink version and signing of the packets heard."""

    seen: dict[tuple[str, int], tuple[int, bool]] = field(default_factory=dict)

    def tap_for(self, url: str) -> Callable[[str, bytes, float], None]:
        def tap(direction: str, raw: bytes, _t: float) -> None:
            if direction != "in" or len(raw) < 6:
                return
            if raw[0] == _mav.PROTOCOL_MARKER_V2:
                self.seen[(url, raw[5])] = (2, bool(raw[2] & _mav.MAVLINK_IFLAG_SIGNED))
            elif raw[0] == _mav.PROTOCOL_MARKER_V1:
                self.seen[(url, raw[3])] = (1, False)

        return tap


# -- one vehicle ------------------------------------------------------------------------------


@dataclass
class _Probe:
    """A vehicle under audit: its handle, the state answering for it, and what was found."""

    vehicle: Vehicle
    state: VehicleState | None = None
    error: str | None = None
    params: dict[str, float] = field(default_factory=dict)


def _heard(state: VehicleState, clock: Clock, within: float) -> bool:
    hb = state.heartbeat
    return hb is not None and clock.now() - hb.received <= within


async def _find(
    probe: _Probe,
    claimed: set[tuple[str, int]],
    policy: CheckPolicy,
    adopted: VehicleState | None = None,
) -> None:
    """Wait for the vehicle's heartbeat; adopt the one other system id heard on its link.

    ``adopted`` is the state found for this vehicle under another id by an earlier check.
    """
    v = probe.vehicle
    link, clock = v.link, v.link.clock
    t = policy.heartbeat_timeout
    if link.error is not None or not link.is_open:
        probe.error = f"link {link.url}: {link.error or 'not open'}"
        return
    candidates = [v.state] if adopted is None else [v.state, adopted]
    if await wait_until(clock, lambda: any(_heard(s, clock, t) for s in candidates), t):
        probe.state = next(s for s in candidates if _heard(s, clock, t))
        attach_strategy(probe.state)  # its parameter encoding, if AUTOPILOT_VERSION is silent
        return
    strangers = [s for s in link.unknown_systems if (link.url, s) not in claimed]
    if len(strangers) == 1:
        sysid = strangers[0]
        claimed.add((link.url, sysid))
        state = link.vehicles.get(sysid) or link.attach(sysid, v.name)
        if await wait_until(clock, lambda: _heard(state, clock, t), t):
            probe.state = state
            attach_strategy(state)
            return
    heard = sorted(link.unknown_systems)
    extra = f"; heard system id(s) {heard} there instead" if heard else ""
    probe.error = f"no HEARTBEAT from system id {v.sysid} on {link.url} within {t:g} s{extra}"


async def _read_version(link: Link, state: VehicleState, policy: CheckPolicy) -> int | None:
    if state.version is None:
        with contextlib.suppress(CommandDenied, CommandTimeout, ParamError):
            await request_message(
                link, state, _mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, policy=policy.version
            )
    return None if state.version is None else state.version.flight_sw_version


async def _read_params(
    link: Link,
    state: VehicleState,
    rules: Sequence[Rule],
    name: str,
    policy: CheckPolicy,
    progress: ParamProgress | None,
) -> dict[str, float]:
    """Read each rule's parameter (an alias only when the first name is unknown)."""
    groups: list[tuple[str, ...]] = []
    for r in rules:
        if r.names not in groups:
            groups.append(r.names)
    out: dict[str, float] = {}
    silent = 0
    for i, names in enumerate(groups):
        for n in names:
            try:
                pv = await param_read(link, state, n, policy=policy.params)
            except ParamError:
                continue
            out[n] = float(pv.value)
            break
        silent = 0 if out else silent + 1
        if progress is not None:
            progress(name, i + 1, len(groups))
        if silent >= MAX_SILENT_READS:
            break  # not one answer: the vehicle is not serving parameters to us at all
    return out


def _info(probe: _Probe, wire: _Wire, version: int | None) -> VehicleInfo:
    v = probe.vehicle
    s = probe.state
    if s is None or s.heartbeat is None:
        return VehicleInfo(name=v.name, link=v.link.url, reachable=False, error=probe.error)
    mav_version, signed = wire.seen.get((v.link.url, s.sysid), (None, None))
    return VehicleInfo(
        name=v.name,
        link=v.link.url,
        reachable=True,
        sysid=s.sysid,
        autopilot=s.heartbeat.autopilot,
        vehicle_type=s.heartbeat.type,
        flight_sw_version=version,
        mavlink_version=mav_version,
        signed=signed,
        armed=s.armed,
    )


ROW_TIMESYNC = "time sync"


def _timesync_row(name: str, result: TimesyncResult | None) -> Verdict:
    if result is None:
        return Verdict(
            name,
            ROW_TIMESYNC,
            None,
            "TIMESYNC answers",
            "warn",
            "no TIMESYNC answer: the link's share of the vision delay cannot be measured",
        )
    return Verdict(
        name,
        ROW_TIMESYNC,
        f"{result.one_way_s * 1e3:.1f} ms one way",
        "TIMESYNC answers",
        "ok",
        result.describe(),
    )


# -- the session: links held open between a check and a fix ----------------------------------


class CheckSession:
    """Links to the mission's vehicles for one or more checks and fixes.

    With ``manager`` (the mission runner's, already open) the session borrows it and leaves it
    open; its only lasting trace is that a vehicle heard under another system id is attached
    to its link under that id. Otherwise it opens its own manager from the mission and closes
    it on exit. With a ``signing`` section in the mission its own links sign what they send and
    still accept unsigned packets, so that a vehicle that does not sign is reported, not unheard.
    """

    def __init__(
        self,
        mission: MissionConfig,
        clock: Clock,
        *,
        manager: LinkManager | None = None,
        context: MissionContext | None = None,
        rules: Sequence[Rule] = RULES,
        policy: CheckPolicy = DEFAULT_CHECK_POLICY,
        pose_source: PoseSource | None = None,
    ) -> None:
        self.mission = mission
        self.pose_source = pose_source  # a started mocap source (the flight's) to sample
        self.clock = clock
        self.context = context or mission_context(mission)
        self.rules = tuple(rules)
        self.policy = policy
        self._own = manager is None
        self.manager = manager or LinkManager.from_mission(mission, clock)
        self._wire = _Wire()
        self._states: dict[str, VehicleState] = {}
        self._untap: list[Callable[[], None]] = []

    async def __aenter__(self) -> CheckSession:
        if self._own:
            await self.manager.open()
            signing = getattr(self.mission, "signing", None)
            if signing is not None:
                # sign what we send, but hear unsigned vehicles too: the audit reports them
                # (SETUP_SIGNING is the mission runner's business, not the audit's)
                self.manager.enable_signing(signing.load_key(), signing.link_id, True)
        self._untap = [
            link.add_tap(self._wire.tap_for(url)) for url, link in self.manager.links.items()
        ]
        return self

    async def __aexit__(self, *exc: object) -> None:
        for remove in self._untap:
            remove()
        self._untap = []
        if self._own:
            await self.manager.close()

    async def check(self, progress: ParamProgress | None = None) -> CheckReport:
        """Identify every vehicle, read its parameters, and judge it."""
        probes = {
            n: _Probe(v) for n, v in self.manager.vehicles.items() if n in self.context.vehicles
        }
        claimed = {(v.link.url, v.sysid) for v in self.manager.vehicles.values()}
        claimed |= {(self.manager.vehicles[n].link.url, s.sysid) for n, s in self._states.items()}
        # ``claimed`` is updated before any await, so two vehicles never adopt one stranger
        await asyncio.gather(
            *(_find(p, claimed, self.policy, self._states.get(n)) for n, p in probes.items())
        )

        synced: dict[str, TimesyncResult | None] = {}
        mocap = asyncio.create_task(self._mocap_leg(), name="check-mocap-leg")

        async def audit(p: _Probe) -> tuple[VehicleInfo, dict[str, float]]:
            if p.state is None:
                return _info(p, self._wire, None), {}
            link = p.vehicle.link
            version = await _read_version(link, p.state, self.policy)
            if self.policy.timesync_count > 0:
                synced[p.vehicle.name] = await measure(
                    link, p.state, self.clock, count=self.policy.timesync_count
                )
                # the runner's links (when borrowed) stamp this vehicle's poses in its clock
                ts = synced[p.vehicle.name]
                offset = None if ts is None else ts.offset_ns
                self.manager.vehicle_clocks.measured(link.url, p.state.sysid, offset)
            plan = self.context.vehicles[p.vehicle.name]
            info = _info(p, self._wire, version)
            if info.autopilot != AUTOPILOT_IDS[plan.autopilot]:
                return info, {}  # another firmware: its parameters would all be "missing"
            rules = rules_for(plan.autopilot, self.rules)
            params = await _read_params(link, p.state, rules, p.vehicle.name, self.policy, progress)
            return info, params

        try:
            results = await asyncio.gather(*(audit(p) for p in probes.values()))
        finally:
            legs, no_legs = await mocap
        latencies = combine(legs, synced)
        infos = {name: r[0] for name, r in zip(probes, results, strict=True)}
        self._states = {n: p.state for n, p in probes.items() if p.state is not None}
        swarm = swarm_checks(infos, self.context)
        vehicles: dict[str, VehicleReport] = {}
        for name, (info, params) in zip(probes, results, strict=True):
            rows: list[Verdict] = identity_checks(info, self.context)
            rows += [v for v in swarm if v.vehicle == name]
            if name in synced:
                rows.append(_timesync_row(name, synced[name]))
            wrong_firmware = info.autopilot != AUTOPILOT_IDS[self.context.vehicles[name].autopilot]
            if info.reachable and wrong_firmware:
                pass  # the autopilot row already fails; its parameters mean nothing here
            elif info.reachable and not params:
                rows.append(
                    Verdict(
                        name,
                        ROW_PARAMS,
                        None,
                        "PARAM_VALUE answers",
                        "fail",
                        "the vehicle answers no parameter request: signing key mismatch, or "
                        "the link carries telemetry only",
                    )
                )
            elif info.reachable:
                lat = latencies.get(name)
                if self.context.pose_source == "mocap":
                    why = no_legs if name not in legs else "no TIMESYNC answer"
                    plan = self.context.vehicles[name]
                    rows.append(latency_row(name, plan.autopilot, lat, why or "no pose"))
                rows += evaluate(self.rules, params, info, self._with_latency(name, lat))
            vehicles[name] = VehicleReport(name, info, params, tuple(rows))
        return CheckReport(self.context, vehicles)

    async def _mocap_leg(self) -> tuple[dict[str, float], str]:
        """Each vehicle's mocap leg of the vision delay, or why there is none."""
        if self.context.pose_source != "mocap" or self.policy.mocap_sample_s <= 0:
            return {}, "not sampled"
        if self.pose_source is not None:
            legs = await sample_mocap_leg(self.pose_source, self.clock, self.policy.mocap_sample_s)
            return legs, "" if legs else "no pose from the flight's pose source"
        mocap = getattr(self.mission, "mocap", None)
        if mocap is None:
            return {}, "the mission has no mocap section to sample"
        return await measure_mocap_leg(
            mocap, self.clock, self.policy.mocap_sample_s, self.policy.mocap_connect_s
        )

    def _with_latency(self, name: str, lat: PipelineLatency | None) -> MissionContext:
        """The context with ``name``'s measured vision-delay numbers among its references."""
        if lat is None:
            return self.context
        plan = self.context.vehicles[name]
        plan = dataclasses.replace(plan, refs={**plan.refs, **lat.refs(plan.autopilot)})
        return dataclasses.replace(self.context, vehicles={**self.context.vehicles, name: plan})

    def state_of(self, vehicle: str) -> tuple[Link, VehicleState] | None:
        """The link and state that answered for ``vehicle`` in the last check."""
        s = self._states.get(vehicle)
        if s is None:
            return None
        return self.manager.vehicles[vehicle].link, s


async def run_check(
    mission: MissionConfig,
    clock: Clock,
    *,
    manager: LinkManager | None = None,
    context: MissionContext | None = None,
    policy: CheckPolicy = DEFAULT_CHECK_POLICY,
    progress: ParamProgress | None = None,
    pose_source: PoseSource | None = None,
) -> CheckReport:
    """Audit every vehicle of ``mission`` once (the preflight entry point)."""
    async with CheckSession(
        mission, clock, manager=manager, context=context, policy=policy, pose_source=pose_source
    ) as s:
        return await s.check(progress)


# -- the progress bar ----------------------------------------------------------------------------


@contextlib.contextmanager
def param_progress(
    console: Console, vehicles: Mapping[str, object]
) -> Iterator[ParamProgress | None]:
    """A rich progress bar per vehicle when ``console`` is a terminal, else no callback."""
    if not console.is_terminal:
        yield None
        return
    bar = Progress(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), console=console
    )
    tasks = {n: bar.add_task(f"{n}: parameters", total=None) for n in vehicles}

    def update(name: str, done: int, total: int) -> None:
        if name in tasks:
            bar.update(tasks[name], completed=done, total=total)

    with bar:
        yield update
