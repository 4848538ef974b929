"""The mission runner: connect, preflight, arm, take off, form up, fly the path, land, disarm.

One asyncio TaskGroup owns every task of a flight (the control loop, the status view, landing
commands); nothing outlives ``run``. The same code flies real vehicles (``gcs fly``) and
simulated ones (``gcs dry-run``): only the links' far ends differ.

The control loop (``gcs.mission.control_loop.ControlLoop``) is the only sender of setpoints
and owns the stream: the phases call ``hover`` (before the offboard switch: PX4 needs a stream
before OFFBOARD), ``start`` (the formation) and ``stop`` (the landing) on it. It streams to
every vehicle that is armed and not landing, at ``flight.rate_hz`` at least and never faster
than 1.5x the rate, checking takeovers and failsafes every tick.

Frames: the controller, the preflight and the summary see every position in the mission frame
(``gcs.pose.mission_frames``): outdoors each vehicle's origin is asked for at connect time, its
local estimate placed through it, and watched in flight (asked again every
``ORIGIN_POLL_S``); a vehicle whose origin moves holds, then lands. Velocity setpoints stay
local NED; the takeoff altitude goes to each autopilot as mission height above the site, in
that autopilot's own convention (its strategy's).

Failsafes (``gcs.mission.failsafe``) act per vehicle: a held vehicle gets zero velocity, a
landing one gets LAND and no more setpoints, a dropped one (link lost) gets no more setpoints,
so its own offboard-loss failsafe takes over; the rest fly on. A vehicle that leaves its
external mode without being asked (a safety pilot's switch, a kill switch, its own failsafe;
``gcs.mission.takeover``) is taken over: no more setpoints, never commanded again, and the
others continue, hold or land as the mission's ``rc.on_takeover`` says.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import json
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pymavlink import mavutil

from gcs.check.report import failure_rows, verdict_lines
from gcs.check.run import run_check
from gcs.config.mission import MissionConfig
from gcs.link import LinkManager
from gcs.link.errors import (
    CommandDenied,
    CommandTimeout,
    LinkError,
    LinkOpenError,
    ModeChangeFailed,
)
from gcs.link.vehicle import Vehicle
from gcs.mission.abort import Abort, AbortLevel
from gcs.mission.activity import activity
from gcs.mission.control_loop import ControlLoop, LoopHooks
from gcs.mission.controller import Controller, load_mission_dqn, load_mission_qtable
from gcs.mission.failsafe import FailsafeMonitor, Status
from gcs.mission.loop_stats import LoopFigures
from gcs.mission.preflight import (
    CheckFailure,
    PreflightFailed,
    check_separation,
    check_vehicle,
    mission_position,
)
from gcs.mission.takeover import Takeover, TakeoverWatch
from gcs.pose.mavlink_source import MavlinkPoseSource
from gcs.pose.mission_frames import MissionFrames
from gcs.pose.source import PoseSource
from gcs.record.controller_log import ControllerLogWriter
from gcs.record.flight_folder import FlightFolder
from gcs.rl.qtable import QTable
from spacetime.clock import Clock

_M = mavutil.mavlink

ALTITUDE_TOLERANCE_M = 0.25
BUSY_RETRIES = 3  # rounds of a rejected-for-now or unanswered arm/takeoff/mode change
BUSY_PAUSE_S = 0.5
TELEMETRY_RATES_HZ = {
    _M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0,
    _M.MAVLINK_MSG_ID_SYS_STATUS: 2.0,
    _M.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    _M.MAVLINK_MSG_ID_ATTITUDE: 10.0,
}


STATUSTEXT_RECENT_S = 3.0  # a vehicle's message this recent explains why it left our control
# Outdoors: where each vehicle's frame starts (asked for at connect time) and how it is kept.
GPS_TELEMETRY_RATES_HZ = {
    _M.MAVLINK_MSG_ID_GPS_RAW_INT: 2.0,
    _M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0,
    _M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
}
ORIGIN_POLL_S = 2.0  # in flight, GPS_GLOBAL_ORIGIN is asked for again this often (clock s)


TEARDOWN_TIMEOUT_S = 5.0  # wall seconds any connect or teardown step may take


async def _bounded(aw: Any, what: str, note: Callable[[str], None]) -> None:
    """Await ``aw`` for at most ``TEARDOWN_TIMEOUT_S``; a step that hangs is reported, not waited."""
    try:
        async with asyncio.timeout(TEARDOWN_TIMEOUT_S):
            await aw
    except TimeoutError:
        note(f"{what} took over {TEARDOWN_TIMEOUT_S} s: abandoned")


class MissionFailed(RuntimeError):
    """The mission could not be flown as planned (the vehicles were landed)."""


# A vehicle's summary entry when it was never heard: nothing is known of it, so it claims
# nothing (not "ok", not "0% loss").
NEVER_HEARD: dict[str, Any] = {
    "state": "never heard",
    "status": "-",
    "mode": None,
    "armed": None,
    "landed": None,
    "battery_pct": None,
    "position": None,
    "link_loss_pct": None,
}


def describe_error(exc: BaseException) -> str:
    """An error for the operator: its message (which names the vehicle), not its class."""
    text = str(exc).strip()
    if text:
        return text
    return "timed out" if isinstance(exc, TimeoutError) else type(exc).__name__


@dataclass
class FlightReport:
    """What happened, for the summary, the exit status and the tests."""

    mission: str
    folder: Path | None
    outcome: str = "not started"
    completed: bool = False
    aborted: str = ""
    error: str = ""
    vehicles: dict[str, dict[str, Any]] = field(default_factory=dict)
    failsafes: list[str] = field(default_factory=list)
    takeovers: list[dict[str, Any]] = field(default_factory=list)  # who left our control when
    events: list[str] = field(default_factory=list)
    link_drops: list[dict[str, Any]] = field(default_factory=list)
    """Per link and source address: datagrams and spoofed packets dropped (``Link.drop_report``)."""
    signing_drops: dict[str, dict[str, int]] = field(default_factory=dict)
    """Per link: unsigned and badly signed packets dropped on a signing mission."""
    loop: LoopFigures | None = None
    flight_time_s: float = 0.0

    @property
    def all_landed(self) -> bool:
        return all(v.get("landed") and not v.get("armed") for v in self.vehicles.values())

    @property
    def ok(self) -> bool:
        return self.completed and self.all_landed and not self.error

    def as_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["folder"] = str(self.folder) if self.folder else None
        d["all_landed"] = self.all_landed
        d["ok"] = self.ok
        return d


@dataclass
class RunOptions:
    """How to run: where logs go, who to tell, and hooks for the CLI and the tests."""

    flight_root: Path = Path("flights")
    notify: Callable[[str], None] = print
    status: Callable[[MissionRunner], Any] | None = None
    install_signals: bool = True
    pose_source: Callable[[LinkManager, Clock], PoseSource] | None = None
    abort: Abort | None = None
    # The parameter audit of ``gcs check``: "refuse" any fail (gcs fly), "warn" (report only),
    # or "off".
    audit: str = "refuse"
    # Called after every control tick with the runner and the clock time; it must return at
    # once (the web view publishes a snapshot from here at a bounded rate).
    on_tick: Callable[[MissionRunner, float], None] | None = None
    # Called once in the flight's event loop when the links exist, before they open (the web
    # view shows the vehicles during connection and preflight from here); returns at once.
    on_start: Callable[[MissionRunner], None] | None = None


class MissionRunner:
    """Flies ``mission`` with ``clock``; ``run()`` returns a ``FlightReport``."""

    def __init__(
        self,
        mission: MissionConfig,
        mission_path: str | Path,
        clock: Clock,
        options: RunOptions | None = None,
    ) -> None:
        self.mission = mission
        self.mission_path = Path(mission_path)
        self.clock = clock
        self.opts = options or RunOptions()
        self.names = list(mission.vehicles)
        self.qtable: QTable | None = load_mission_qtable(mission, mission_path)
        self.controller = Controller(
            mission, self.qtable, dqn=load_mission_dqn(mission, mission_path)
        )
        self.monitor = FailsafeMonitor(self.names, mission.safety)
        self.watch = TakeoverWatch()
        self._after_takeover: str | None = None  # "hold" / "land": what the others now do
        self._hold_until = 0.0
        self.frames = MissionFrames(mission)
        self.abort = self.opts.abort or Abort(self.opts.notify)
        self.phase = "preflight"
        self.report = FlightReport(mission=mission.name, folder=None)
        self.manager: LinkManager | None = None
        self.poses: PoseSource | None = None
        self.loop = ControlLoop(
            self.names,
            mission.flight.rate_hz,
            mission.safety.stale_pose_hold_s,
            clock,
            self.vehicle,
            self.frames,
            self.monitor,
            self.watch,
            self.controller,
            LoopHooks(
                note=lambda text, failsafe: self.note(text, failsafe=failsafe),
                on_takeover=self._on_takeover,
                on_land=self._start_landing,
                on_tick=self._after_tick,
            ),
        )
        self.stats = self.loop.stats
        self._landing_tasks: dict[str, asyncio.Task[None]] = {}
        self._ctl_log: ControllerLogWriter | None = None
        self._folder: FlightFolder | None = None
        # Links stamp the tlog with clock.wall(), ticks carry clock.now(); the difference is
        # constant, recorded in the controller log and used for events.log.
        self._clock_offset_s = self.clock.wall() - self.clock.now()
        self._disarming: set[str] = set()
        self._run_task: asyncio.Task[Any] | None = None
        self._tg: asyncio.TaskGroup | None = None
        self.abort.on_request = self._on_abort

    # -- helpers ---------------------------------------------------------------------------------
    def _on_abort(self) -> None:
        """With nothing airborne there is nothing to land: an abort ends the run at once."""
        if self.phase in ("connecting", "preflight", "done") and self._run_task is not None:
            self._run_task.cancel()

    def vehicle(self, name: str) -> Vehicle:
        assert self.manager is not None
        return self.manager.vehicle(name)

    def note(self, text: str, failsafe: bool = False) -> None:
        now = self.clock.now()
        stamp = f"[{now:7.2f}] {text}"
        self.report.events.append(stamp)
        if failsafe:
            self.report.failsafes.append(text)
        if self._folder is not None:
            # One reading of the clock for both stamps: a second one, under load, came tens of
            # milliseconds later and the summary and events.log disagreed.
            self._folder.events.write("gcs", text, t_wall=now + self._clock_offset_s)
        self.opts.notify(stamp)

    # -- the flight ------------------------------------------------------------------------------
    async def run(self) -> FlightReport:
        folder = FlightFolder.start(
            self.mission_path,
            self.mission.name,
            self.names,
            root=self.opts.flight_root,
            qtable_path=self.mission.qtable,
            dqn_path=self.mission.dqn,
            clock_offset_s=self._clock_offset_s,
        )
        self._folder = folder
        self.report.folder = folder.path
        self.opts.notify(f"flight log: {folder.path}")
        assert folder.tlog is not None and folder.controller_log is not None
        self._ctl_log = folder.controller_log
        manager = LinkManager.from_mission(self.mission, self.clock)
        manager.add_tap(folder.tlog.tap)
        # pins, re-pins, strangers, spoofs and drop bursts go to the events log and the report
        manager.add_event_listener(self.note)
        self.manager = manager
        if self.opts.on_start is not None:
            self.opts.on_start(self)
        if self.opts.install_signals:
            self.abort.install()
        t_start = self.clock.now()
        try:
            await manager.open()
            try:
                if self.opts.pose_source is not None:
                    self.poses = self.opts.pose_source(manager, self.clock)
                else:
                    self.poses = MavlinkPoseSource(manager, self.clock, frames=self.frames)
                async with asyncio.timeout(TEARDOWN_TIMEOUT_S):
                    await self.poses.start()
                try:
                    self.loop.attach(self.poses, self._ctl_log)
                    self._run_task = asyncio.current_task()
                    await self._fly()
                finally:
                    self.phase = "done"
                    await _bounded(self.poses.stop(), "stopping the pose source", self.note)
            finally:
                await _bounded(manager.close(), "closing the links", self.note)
        except asyncio.CancelledError:
            self.report.outcome = "interrupted"
            self.report.error = f"interrupted ({self.abort.reason}) with no vehicle airborne"
        except LinkOpenError as exc:
            # Nothing was reached, so nothing flew: an operator's setting (a port in use, a
            # missing device), reported by the CLI as bad input, after the folder is closed.
            self.report.outcome = "links could not open"
            self.report.error = str(exc)
            raise
        except PreflightFailed as exc:
            self.report.outcome = "preflight refused"
            self.report.error = str(exc)
        except (LinkError, MissionFailed, TimeoutError) as exc:
            self.report.outcome = "failed"
            self.report.error = describe_error(exc)
        finally:
            if self.opts.install_signals:
                self.abort.uninstall()
            self.report.flight_time_s = self.clock.now() - t_start
            self.report.loop = self.stats.figures()
            self._final_states()
            self._folder = None
            folder.finish(self.report.as_dict())
        return self.report

    async def _fly(self) -> None:
        f = self.mission.flight
        manager = self.manager
        assert manager is not None
        self.phase = "connecting"
        signing = self.mission.signing
        if signing is not None and not signing.setup_vehicles:
            # Vehicles that hold the key already: check signatures from the first packet on, so
            # that a vehicle's address is pinned on a signed HEARTBEAT only.
            manager.start_signing(signing, self.mission_path.parent)
        self.note(
            f"waiting up to {f.connect_timeout_s:g} s for a heartbeat from "
            + ", ".join(
                f"{n} (sysid {v.sysid} on {v.link})" for n, v in self.mission.vehicles.items()
            )
        )
        await manager.wait_connected(
            f.connect_timeout_s,
            on_heard=lambda v: self.note(f"{v.name}: heard ({v.strategy.name}, sysid {v.sysid})"),
        )
        if signing is not None:
            if signing.setup_vehicles:
                # The key is loaded here and handed to the links only; never printed or logged.
                manager.start_signing(signing, self.mission_path.parent)
            self.note("MAVLink 2 signing on for every link")
        for name in self.names:
            _ = self.vehicle(name).strategy  # WrongAutopilot names the vehicle
        await self._request_telemetry()
        await self._learn_origins()
        await self._preflight()
        if self.abort.level:
            self.report.outcome = "aborted before takeoff"
            self.report.aborted = self.abort.reason
            return
        async with asyncio.TaskGroup() as tg:
            self._tg = tg
            loop = tg.create_task(
                self._guarded("control loop", self.loop.run()), name="control-loop"
            )
            watch = (
                tg.create_task(
                    self._guarded("origin watch", self._poll_origins()), name="origin-watch"
                )
                if self.frames.outdoor
                else None
            )
            view = (
                tg.create_task(
                    self._guarded("status view", self._status_task()), name="status-view"
                )
                if self.opts.status
                else None
            )
            try:
                await self._takeoff_all()
                await self._offboard_all()
                await self._formation_flight()
            except (LinkError, MissionFailed, TimeoutError) as exc:
                if self.abort.level:
                    self.report.aborted = self.abort.reason
                else:
                    self.report.error = describe_error(exc)
                    self.note(f"mission failed: {self.report.error}; landing every vehicle")
            finally:
                await self._land_all()
                self.phase = "done"
                loop.cancel()
                if watch is not None:
                    watch.cancel()
                if view is not None:
                    view.cancel()
        if self.report.error:
            self.report.outcome = "failed (landed)"
        elif self.report.aborted:
            self.report.outcome = f"aborted ({self.report.aborted})"
        elif not self.report.completed:
            self.report.outcome = "incomplete"
        else:
            self.report.outcome = "completed"

    async def _request_telemetry(self) -> None:
        rates = {_M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self.mission.flight.rate_hz}
        rates.update(TELEMETRY_RATES_HZ)
        if self.frames.outdoor:
            rates.update(GPS_TELEMETRY_RATES_HZ)

        async def one(name: str) -> None:
            # one request at a time per vehicle (an ACK names only the command), the vehicles
            # side by side: 250 vehicles in sequence were 1250 round trips before takeoff
            veh = self.vehicle(name)
            for msg_id, hz in rates.items():
                try:
                    await veh.set_message_interval(msg_id, hz)
                except LinkError as exc:
                    self.note(f"{name}: could not set the rate of message {msg_id}: {exc}")

        await asyncio.gather(*(one(n) for n in self.names))

    async def _learn_origins(self) -> None:
        """Outdoors: ask every vehicle where its local frame starts, and place it."""
        if not self.frames.outdoor:
            return

        async def one(name: str) -> None:
            veh = self.vehicle(name)
            for msg_id in (_M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, _M.MAVLINK_MSG_ID_HOME_POSITION):
                try:
                    await veh.request_message(msg_id)
                except LinkError as exc:
                    self.note(f"{name}: no answer to the request for message {msg_id}: {exc}")
            frame = self.frames.learn(name, veh.state)
            if frame is not None and frame.origin is not None:
                o, t = frame.origin, frame.offset
                self.note(
                    f"{name}: EKF origin {o.lat_deg:.7f}, {o.lon_deg:.7f}, {o.alt_amsl_m:.2f} m "
                    f"AMSL ({self.frames.source(name)}): [{t[0]:.2f}, {t[1]:.2f}, {t[2]:.2f}] "
                    "in the mission frame"
                )

        await asyncio.gather(*(one(n) for n in self.names))

    async def _poll_origins(self) -> None:
        """In flight: ask for every flying vehicle's origin again (ArduPilot does not announce a
        new one); what comes back is checked by the pose source (``MissionFrames.watch``)."""
        while True:
            await self.clock.sleep(ORIGIN_POLL_S)
            for name in self.monitor.flying():
                with contextlib.suppress(LinkError):
                    await self.vehicle(name).request_message(_M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
                self.frames.watch(name, self.vehicle(name).state, self.clock.now())

    async def _preflight(self) -> None:
        self.phase = "preflight"
        # Position, battery and landed state need a moment of telemetry after the rate requests.
        await self.clock.sleep(1.0)
        now = self.clock.now()
        states = {n: self.vehicle(n).state for n in self.names}
        frames = self.frames
        failures = [
            c for n in self.names for c in check_vehicle(n, states[n], self.mission, now, frames)
        ]
        failures += check_separation(states, self.mission, frames)
        for n in self.names:
            where = mission_position(n, states[n], frames)
            if where is not None:
                sn, se = self.mission.start_ne(n)
                self.note(
                    f"{n}: at [{where[0]:.2f}, {where[1]:.2f}, {where[2]:.2f}] in the mission "
                    f"frame (start [{sn:.2f}, {se:.2f}])"
                )
        if self.opts.audit != "off":
            failures += await self._audit()
        if failures:
            raise PreflightFailed(failures)
        self.note("preflight passed: " + ", ".join(self.names))

    async def _audit(self) -> list[CheckFailure]:
        """The autopilot parameter audit (``gcs check``) over this flight's own links."""
        assert self.manager is not None
        # the flight's own pose source gives the mocap leg of the vision delay
        report = await run_check(
            self.mission, self.clock, manager=self.manager, pose_source=self.poses
        )
        if self._folder is not None:
            (self._folder.path / "check.json").write_text(
                json.dumps(report.to_json(), indent=2, default=str) + "\n"
            )
        rows = [CheckFailure(v, c, d) for v, c, d in failure_rows(report)]
        if rows and self.opts.audit == "warn":
            for r in rows:
                self.note(f"audit (not enforced in this run): {r}")
            return []
        if not rows:
            warnings = verdict_lines(report, "warn")
            self.note(
                "parameter audit passed"
                + (f" with {len(warnings)} warning(s):" if warnings else "")
            )
            for line in warnings:
                self.note(f"  audit warning: {line}")
        return rows

    # -- phases ----------------------------------------------------------------------------------
    async def _takeoff_all(self) -> None:
        f = self.mission.flight
        self.phase = "takeoff"

        async def one(name: str) -> None:
            veh = self.vehicle(name)
            await self._again_if_busy(veh.arm, name, "arm")
            self.note(f"{name}: armed")
            await self._again_if_busy(lambda: self._takeoff(veh), name, "takeoff")
            self.note(f"{name}: taking off to {f.altitude} m")

        await asyncio.gather(*(one(n) for n in self.names))
        ok = await self._wait_all(self._at_altitude, f.takeoff_timeout_s)
        if not ok:
            low = [n for n in self.names if not self._at_altitude(n)]
            raise MissionFailed(f"takeoff: {', '.join(low)} did not reach {f.altitude} m in time")
        self.note(f"all at {f.altitude} m")

    async def _takeoff(self, veh: Vehicle) -> None:
        site = self.mission.site
        if site.outdoor and site.alt_amsl_m is not None:
            # The mission altitude is a height above the site; each autopilot gets it in its
            # own convention (PX4: AMSL, ArduPilot: above its home), converted by its strategy.
            await veh.takeoff(site.alt_amsl_m + self.mission.flight.altitude, "amsl")
        else:
            await veh.takeoff(self.mission.flight.altitude)

    async def _again_if_busy(
        self, request: Callable[[], Awaitable[None]], name: str, what: str
    ) -> None:
        """``request()``, again while the vehicle answers TEMPORARILY_REJECTED or not at all.

        That result means "not now" (PX4 uses it while, say, its estimator settles or before it
        has seen a fresh setpoint); a timeout on a lossy link means the request or every answer
        was lost. Any other refusal is final.
        """
        for attempt in range(BUSY_RETRIES + 1):
            try:
                await request()
                return
            except CommandDenied as exc:
                if exc.result != _M.MAV_RESULT_TEMPORARILY_REJECTED or attempt == BUSY_RETRIES:
                    raise
                self.note(f"{name}: {what} temporarily rejected; trying again")
                await self.clock.sleep(BUSY_PAUSE_S)
            except (CommandTimeout, ModeChangeFailed) as exc:
                # A lossy link: the request or its answer was lost every time; ask again.
                if attempt == BUSY_RETRIES:
                    raise
                self.note(f"{name}: {what}: {exc}; trying again")

    def _altitude(self, name: str) -> float | None:
        """Height above the mission frame's origin (indoors: above the vehicle's own origin)."""
        pos = self.frames.position(name, self.vehicle(name).state)
        return None if pos is None else -float(pos[2])

    def _at_altitude(self, name: str) -> bool:
        alt = self._altitude(name)
        return alt is not None and abs(alt - self.mission.flight.altitude) < ALTITUDE_TOLERANCE_M

    async def _offboard_all(self) -> None:
        self.phase = "offboard"
        # The stream runs (zero velocity: hover) before the switch, as PX4 requires.
        self.loop.hover(self.monitor.flying())
        await self.clock.sleep(1.2)
        await asyncio.gather(
            *(
                self._again_if_busy(self.vehicle(n).start_offboard, n, "offboard")
                for n in self.names
            )
        )
        for n in self.names:
            self.note(f"{n}: {self.vehicle(n).state.mode}")

    async def _formation_flight(self) -> None:
        f = self.mission.flight
        self.phase = "formation"
        self.loop.start()
        t_end = self.clock.now() + f.mission_timeout_s
        while True:
            if self.abort.level:
                self.report.aborted = self.abort.reason
                return
            if self.controller.done:
                self.report.completed = True
                self.note("path flown: the swarm has arrived")
                return
            if self._after_takeover == "land":
                self.note("a vehicle was taken over: landing the others (rc.on_takeover: land)")
                return
            if self._after_takeover == "hold" and self.clock.now() >= self._hold_until:
                self.note("held after a takeover (rc.on_takeover: hold): landing the others")
                return
            if not self.monitor.flying():
                raise MissionFailed("no vehicle left in the formation")
            if self.clock.now() > t_end:
                raise MissionFailed(f"the path was not flown within {f.mission_timeout_s} s")
            await self.clock.sleep(0.05)

    async def _land_all(self) -> None:
        f = self.mission.flight
        self.phase = "landing"
        # a dropped vehicle is out of reach, a taken-over one in someone else's hands
        airborne = [
            n
            for n in self.names
            if self.monitor.status[n] not in (Status.DROPPED, Status.TAKEN_OVER)
        ]
        # An orderly stop hovers a moment so the swarm is still before it descends; then no
        # vehicle gets another setpoint.
        await self.loop.stop(hover_s=1.0 if self.abort.level < AbortLevel.LAND_NOW else 0.0)
        for n in airborne:
            why = (
                "abort"
                if self.abort.level
                else "mission failed"
                if self.report.error
                else "mission end"
            )
            self._start_landing(n, why)
        deadline = self.clock.now() + f.land_timeout_s
        while self.clock.now() < deadline:
            pending = [
                n
                for n in airborne
                if not (self.vehicle(n).state.landed and not self.vehicle(n).state.armed)
            ]
            if not pending:
                break
            for n in pending:
                st = self.vehicle(n).state
                if st.landed and st.armed and n not in self._disarming:
                    self._disarming.add(n)
                    with contextlib.suppress(LinkError):
                        await self.vehicle(n).disarm()
            await self.clock.sleep(0.1)
        for task in self._landing_tasks.values():
            if not task.done():
                task.cancel()
        still = [n for n in airborne if not self.vehicle(n).state.landed]
        if still:
            self.note(f"not landed within {f.land_timeout_s} s: {', '.join(still)}", failsafe=True)
        else:
            self.note("all landed")

    async def _guarded(self, what: str, task: Awaitable[None]) -> None:
        """One of the flight's background tasks. An error it did not expect lands every
        vehicle (an abort, with the error reported): raised into the flight's task group, it
        would cancel the flight and shut the group, and no LAND could be sent any more."""
        try:
            await task
        except Exception as exc:  # CancelledError is no Exception: a cancel still ends it
            text = f"internal error in the {what}: {type(exc).__name__}: {exc}"
            self.report.error = self.report.error or text
            self.note(f"{text}; landing every vehicle", failsafe=True)
            if not self.abort.level:
                self.abort.request(text)

    def _start_landing(self, name: str, why: str) -> None:
        self.loop.drop(name)
        self.watch.release(name)  # our own LAND is no takeover
        task = self._landing_tasks.get(name)
        if task is not None and not task.done():
            return
        assert self._tg is not None, "landings are only started while the flight's tasks run"
        self._landing_tasks[name] = self._tg.create_task(
            self._land_one(name, why), name=f"land-{name}"
        )

    async def _land_one(self, name: str, why: str) -> None:
        try:
            await self.vehicle(name).land()
            self.note(f"{name}: landing ({why})")
        except LinkError as exc:
            self.note(f"{name}: LAND not confirmed ({exc}); retrying", failsafe=True)
            await self.clock.sleep(0.5)
            with contextlib.suppress(LinkError):
                await self.vehicle(name).land()

    async def _wait_all(self, pred: Callable[[str], bool], timeout: float) -> bool:
        deadline = self.clock.now() + timeout
        while self.clock.now() < deadline:
            if self.abort.level:
                raise MissionFailed(f"aborted ({self.abort.reason})")
            if all(pred(n) for n in self.names if not self.monitor.status[n].final):
                return True
            await self.clock.sleep(0.05)
        return False

    def _after_tick(self, now: float) -> None:
        if self.opts.on_tick is not None:
            self.opts.on_tick(self, now)

    # -- takeovers ----------------------------------------------------------------------------
    def _on_takeover(self, name: str, found: Takeover, now: float) -> None:
        """Report a vehicle the control loop took out of the stream, and apply rc.on_takeover."""
        st = self.vehicle(name).state
        said = [m.text for m in st.statustext if now - m.received < STATUSTEXT_RECENT_S]
        why = found.reason + (f"; it said: {said[-1]}" if said else "")
        self.report.takeovers.append(
            {
                "vehicle": name,
                "t": round(found.t, 2),
                "mode": found.mode,
                "landing": found.landing,
                "why": why,
            }
        )
        what = "LAND" if found.landing else "TAKEN OVER"
        # the summary lists failsafes without their stamps: say when in the text
        self.note(f"{name}: {what}: {why} (at {found.t:.1f} s)", failsafe=True)
        if found.landing:
            return  # its own failsafe, not a pilot: the others carry on
        rc = self.mission.rc
        then = rc.on_takeover if rc is not None else "continue"
        if then != "continue" and self._after_takeover is None:
            self._after_takeover = then
            self._hold_until = now + (rc.hold_s if rc is not None else 0.0)
            self.note(f"the others: {then} (rc.on_takeover)")
            if then == "hold":
                self.loop.hold()

    # -- reporting -------------------------------------------------------------------------------
    async def _status_task(self) -> None:
        assert self.opts.status is not None
        await self.opts.status(self)

    def _final_states(self) -> None:
        if self.manager is None:
            return
        self.report.link_drops = self.manager.drop_report()
        self.report.signing_drops = {
            link.url: {"unsigned": link.unsigned_rejected, "bad_signature": link.bad_signatures}
            for link in self.manager.links.values()
            if link.unsigned_rejected or link.bad_signatures
        }
        for name in self.names:
            veh = self.manager.vehicle(name)
            st = veh.state
            if not veh.connected:
                self.report.vehicles[name] = dict(NEVER_HEARD)
                continue
            pos = self.frames.position(name, st)
            fs = self.monitor.status[name]
            moved = self.frames.moved(name)
            self.report.vehicles[name] = {
                "state": activity(st, fs, heard=True),
                # the failsafe state: "ok" unless a failsafe held, landed or dropped the vehicle
                "status": "ok" if fs is Status.FLYING else fs.value,
                "mode": st.mode,
                "armed": st.armed,
                "landed": st.landed,
                "battery_pct": st.battery.remaining_pct if st.battery else None,
                # in the mission frame
                "position": [round(float(x), 3) for x in pos] if pos is not None else None,
                "link_loss_pct": round(st.stats.loss_pct, 2),
            }
            if moved is not None:
                self.report.vehicles[name]["frame"] = moved.reason
