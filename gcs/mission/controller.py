"""The control law of a flight, one tick at a time: poses in, velocity setpoints out.

Pure and deterministic (no clock, no I/O): the runner calls ``step`` with what it measured, and
``gcs replay --rerun`` calls the same ``step`` with what was recorded, so the same inputs give
the same setpoints bit for bit.

One tick: centroid of the flying vehicles -> virtual leader (eqs 5-6, held during form-up, then
migrating along the path and waiting when the swarm lags) -> every ``decision_period`` the
leader's situation is classified (S1..S5) and the Q-table's greedy action (in the row of the
flying vehicles' swarm class too, for a fileversion 2 table: ``gcs.rl.swarm_state``; or, with a
mission's ``dqn:``, the Deep Q-learning network's greedy action of that state) gives the gains ->
``gcs.swarm.velocity_command`` (Boids eqs 1-3 + leader term eq 11 + obstacle repulsion, speed and
acceleration limits) -> ``gcs.mission.safety.safety_filter`` (geofence, hard separation, obstacle
clearance). Vehicles that are not ``active`` (held, landing, dropped) get zero velocity and are
left out of the formation, but still count for separation.

Form-up (not in the paper, needed on real vehicles that take off apart): the leader starts at the
centroid of the flying vehicles and does not migrate until every one is within
``flight.formup_radius`` of it, or ``flight.formup_timeout_s`` has passed since the first tick.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gcs.config.mission import MissionConfig
from gcs.mission.safety import safety_filter
from gcs.record.records import TickRecord
from gcs.rl.dqn import DQNPolicy, load_dqn, observation
from gcs.rl.env import leader_heading
from gcs.rl.geometry import Geometry
from gcs.rl.qtable import QTable, load_qtable
from gcs.rl.states import StateParams, features, state_from_features
from gcs.rl.swarm_state import swarm_features
from gcs.swarm import (
    LeaderState,
    ObstacleSet,
    centroid,
    leader_start,
    leader_step,
    velocity_command,
)
from spacetime.loader import ConfigError

MIN_DT_S = 1e-6
"""The shortest time step a tick is given (two ticks in one clock instant)."""


def load_mission_qtable(mission: MissionConfig, mission_path: str | Path) -> QTable | None:
    """The Q-table a mission names (None: fixed gains); a bad file names the mission's key too."""
    if not mission.qtable:
        return None
    try:
        return load_qtable(mission.qtable)
    except ConfigError as exc:
        raise ConfigError(f"{mission_path}: qtable: {exc}") from None


def load_mission_dqn(mission: MissionConfig, mission_path: str | Path) -> DQNPolicy | None:
    """The DQN network a mission names (None: none); a bad file names the mission's key too."""
    if not mission.dqn:
        return None
    try:
        return DQNPolicy(load_dqn(mission.dqn), mission.flight.base_gain)
    except ValueError as exc:
        raise ConfigError(f"{mission_path}: dqn: {exc}") from None


def fixed_gains(ratio: float, base_gain: float) -> tuple[float, float]:
    """``(k_coh, k_rep)`` with ``k_coh / k_rep = ratio``, the larger of the two at ``base_gain``."""
    if ratio >= 1.0:
        return base_gain, base_gain / ratio
    return base_gain * ratio, base_gain


class Controller:
    """Per-tick RL-Boids controller of a mission (see the module docstring)."""

    def __init__(
        self,
        mission: MissionConfig,
        qtable: QTable | str | Path | None = None,
        state_params: StateParams | None = None,
        dqn: DQNPolicy | str | Path | None = None,
    ) -> None:
        self.mission = mission
        self.names = list(mission.vehicles)
        self.n = len(self.names)
        f = mission.flight
        self.params = mission.controller_params()
        self.safety = mission.safety
        self.obstacles = ObstacleSet.from_world(mission.world)
        self.geometry = Geometry.from_world(mission.world, f.altitude)
        self.waypoints = mission.world.waypoints_ned(f.altitude)
        self.arena_lo = mission.world.arena.lo_ned()
        self.arena_hi = mission.world.arena.hi_ned()
        if isinstance(qtable, str | Path):
            qtable = load_qtable(qtable)
        self.qtable = qtable
        if isinstance(dqn, str | Path):
            dqn = DQNPolicy(load_dqn(dqn), f.base_gain)
        if qtable is not None and dqn is not None:
            raise ValueError("Controller: a Q-table or a DQN network, not both")
        self.dqn = dqn
        learned = qtable.state_params if qtable is not None else None
        if dqn is not None:
            learned = dqn.state_params
        self.state_params = state_params or learned or StateParams()
        self.nominal_dt = 1.0 / f.rate_hz
        self.leader: LeaderState | None = None
        self.migrating = False
        self.t0: float | None = None
        self.last_t: float | None = None
        self.next_decision = -np.inf
        self.state, self.action = -1, -1
        self.k_coh, self.k_rep = fixed_gains(f.fixed_ratio, f.base_gain)
        self.previous = np.zeros((self.n, 3))

    @property
    def done(self) -> bool:
        """The leader has finished the path and the swarm has arrived."""
        return self.leader is not None and self.leader.done

    def _dt(self, t: float) -> float:
        if self.last_t is None:
            return self.nominal_dt
        # The time since the last tick, whatever it is: the loop answers poses one by one, so
        # ticks may come far closer together than a period, and the leader and the acceleration
        # limit must follow the clock, not the tick count. Bounded above so that a stalled tick
        # never turns into a jump of the leader or the limits; above zero for the limits' sake
        # (two ticks in one clock instant).
        return float(np.clip(t - self.last_t, MIN_DT_S, 4.0 * self.nominal_dt))

    def _decide(self, t: float, flying: np.ndarray) -> None:
        assert self.leader is not None
        heading = leader_heading(self.leader, self.waypoints)
        feats = features(self.leader.position, heading, self.geometry, self.state_params)
        self.state = state_from_features(feats, self.state_params)
        f = self.mission.flight
        if self.dqn is not None:
            x = observation(
                self.state,
                feats,
                flying,
                self.leader.position,
                self.params.boids.d0,
                self.state_params,
            )
            self.action, self.k_coh, self.k_rep = self.dqn.choose_observed(self.state, x)
        elif self.qtable is not None:
            # A table with the swarm-state extension reads the row of the flying vehicles'
            # configuration too (gcs.rl.swarm_state); any other table reads the state's row.
            swarm = (
                swarm_features(flying, self.leader.position)
                if self.qtable.swarm_params is not None
                else None
            )
            row = self.qtable.row(self.state, swarm)
            self.action = self.qtable.greedy_action(row)
            self.k_coh, self.k_rep = self.qtable.action_gains(row, self.action, f.base_gain)
        else:
            self.action = -1
        self.next_decision = t + f.decision_period

    def step(
        self, t: float, positions: np.ndarray, velocities: np.ndarray, active: np.ndarray
    ) -> TickRecord:
        """One tick at clock time ``t`` for the mission's vehicles, in mission order.

        ``positions``/``velocities`` are ``(N, 3)`` local NED (NaN where unknown); ``active``
        ``(N,)`` bool marks the vehicles the formation flies.
        """
        p = np.asarray(positions, dtype=float)
        v = np.asarray(velocities, dtype=float)
        act = np.asarray(active, dtype=bool)
        if p.shape != (self.n, 3) or v.shape != (self.n, 3) or act.shape != (self.n,):
            raise ValueError(
                f"step: expected positions/velocities ({self.n}, 3) and active ({self.n},), "
                f"got {p.shape}, {v.shape}, {act.shape}"
            )
        act = act & np.all(np.isfinite(p), axis=1)
        dt = self._dt(t)
        events: list[str] = []
        commanded = np.zeros((self.n, 3))
        sent = np.zeros((self.n, 3))
        if self.t0 is None:
            self.t0 = t
        if act.any():
            c = centroid(p[act])
            if self.leader is None:
                self.leader = leader_start(self.waypoints, c)
            f = self.mission.flight
            if not self.migrating:
                spread = float(np.max(np.linalg.norm(p[act] - self.leader.position, axis=1)))
                if spread <= f.formup_radius or t - self.t0 >= f.formup_timeout_s:
                    self.migrating = True
                    events.append(f"formed up (spread {spread:.2f} m): leader migrating")
            else:
                self.leader = leader_step(self.leader, self.waypoints, c, dt, self.params.leader)
            if t >= self.next_decision:
                self._decide(t, p[act])
            commanded[act] = velocity_command(
                p[act],
                self.previous[act],
                self.leader.position,
                self.obstacles,
                self.k_coh,
                self.k_rep,
                self.params,
                dt,
            )
            known = np.all(np.isfinite(p), axis=1)
            safe = safety_filter(
                np.where(known[:, None], p, 1e9),
                commanded,
                act,
                self.obstacles,
                self.arena_lo,
                self.arena_hi,
                self.safety,
            )
            sent = np.where(act[:, None], safe.velocity, 0.0)
            events += [f"geofence breach: {self.names[i]} stopped" for i in safe.geofence_breach]
            events += [
                f"separation below {self.safety.min_separation} m: "
                f"{self.names[i]}-{self.names[j]} closing motion stopped"
                for i, j in safe.too_close
            ]
        self.previous = sent
        self.last_t = t
        leader = self.leader.position if self.leader is not None else np.full(3, np.nan)
        return TickRecord(
            t=t,
            positions=p,
            velocities=v,
            active=act,
            leader=leader,
            state=self.state,
            action=self.action,
            k_coh=self.k_coh,
            k_rep=self.k_rep,
            commanded=commanded,
            sent=sent,
            events=tuple(events),
        )
