"""The swarm-through-scenario simulator used for training, ``gcs simulate`` and ``gcs evaluate``.

One control step (period ``dt``): every agent gets ``gcs.swarm.velocity_command`` with the current
gains, positions integrate ``p += dt * u`` (eq 4 with a velocity setpoint held for one period),
then the virtual leader migrates along the path, waiting while the swarm lags (``leader_step``).
The vehicles are ideal velocity followers: the command's speed and acceleration limits are the
only dynamics.

One decision (period ``decision_period``): the leader's situation is classified (S1..S5), an action
(or fixed gains) is applied for ``steps_per_decision`` control steps, and the reward of the state
in which the action was chosen is computed from the positions at the end of the period; any
contact during the period is a failure (-1). A session ends when the leader has finished its path
and the swarm has arrived, or at the scenario's time limit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gcs.rl.actions import N_ACTIONS, ORDER_3A, PAPER_ACTIONS, ActionSet, ColumnOrder
from gcs.rl.actions import gains as action_gains
from gcs.rl.kernels import Kernel, contacts_arrays, leader_arrays
from gcs.rl.kernels import available as kernels_available
from gcs.rl.metrics import CollisionCounter, Contacts, CoverageGrid, RunMetrics, contacts
from gcs.rl.rewards import reward
from gcs.rl.scenario import ScenarioConfig
from gcs.rl.states import N_STATES, StateFeatures, features, state_from_features
from gcs.rl.swarm_state import (
    N_CLASSES,
    SwarmFeatures,
    SwarmStateParams,
    row_index,
    swarm_class,
    swarm_features,
)
from gcs.rl.task import FieldMode, count_stragglers, field_params, straggler_distance
from gcs.swarm import (
    LeaderState,
    ObstacleSet,
    centroid,
    leader_start,
    leader_step,
    velocity_command,
)


def leader_heading(leader: LeaderState, waypoints: np.ndarray) -> np.ndarray:
    """Unit ``(3,)`` direction the leader is heading in (the last segment's once it is done)."""
    wps = np.asarray(waypoints, dtype=float)
    seg = min(leader.segment, len(wps))
    targets = [wps[i] - leader.position for i in range(seg, len(wps))]
    if len(wps) > 1:
        targets.append(wps[-1] - wps[-2])
    for d in targets:
        n = float(np.linalg.norm(d[:2]))
        if n > 1e-9:
            return np.asarray(d / n)
    return np.array([1.0, 0.0, 0.0])


@dataclass(frozen=True)
class Decision:
    """One entry of the state/action timeline."""

    t: float
    state: int
    action: int  # -1 when the gains were fixed rather than chosen
    k_coh: float
    k_rep: float
    reward: float
    features: StateFeatures
    row: int = -1  # the table row (state + 5 * swarm class; the state without the extension)


@dataclass
class Trace:
    """What a recorded run keeps for figures: ``(T, N, 3)`` positions and ``(T, 3)`` leader."""

    times: list[float] = field(default_factory=list)
    positions: list[np.ndarray] = field(default_factory=list)
    leader: list[np.ndarray] = field(default_factory=list)


class SwarmEnv:
    """The scenario as an ``Environment`` for ``gcs.rl.qlearning.train`` (and for plain runs).

    The state it hands the learner is the table *row*: the S1..S5 index, or with ``swarm_state``
    (``gcs.rl.swarm_state``) ``state + 5 * swarm class``, 20 rows. ``self.state`` is always the
    geometric S1..S5 index, which chooses the actions' gains and the reward.
    """

    n_actions = N_ACTIONS

    def __init__(
        self,
        scenario: ScenarioConfig,
        record: bool = False,
        coverage: bool = False,
        order: ColumnOrder = ORDER_3A,
        field: FieldMode = "full",
        kernel: str = "numpy",
        swarm_state: SwarmStateParams | None = None,
        action_set: ActionSet = PAPER_ACTIONS,
    ):
        self.scenario = scenario
        self.order = order
        self.action_set = action_set
        self.swarm_state = swarm_state
        self.field = field
        # ``field``: the obstacle field as the scenario declares it, or weakened to a last-resort
        # layer so that the gains must do the avoiding (gcs.rl.task).
        self.params = field_params(scenario.controller_params(), field, scenario.agents.radius)
        self.obstacles = ObstacleSet.from_world(scenario.world)
        self.geometry = scenario.geometry()
        self.waypoints = scenario.waypoints_ned()
        self.state_params = scenario.state_params()
        self.reward_params = scenario.reward_params()
        self.dt = scenario.dt
        self.k_steps = scenario.steps_per_decision
        self.radius = scenario.agents.radius
        self.record = record
        self.with_coverage = coverage
        self._started = False
        # ``kernel``: "numpy" (the reference, default) or "numba" (gcs.rl.kernels: the same
        # step compiled; agrees to rounding, not bit for bit, so one run uses one of them).
        if kernel not in ("numpy", "numba"):
            raise ValueError(f"kernel: expected 'numpy' or 'numba', got {kernel!r}")
        self._kernel: Kernel | None = None
        if kernel == "numba":
            if not kernels_available():
                raise ValueError("kernel 'numba': numba is not installed (pip install numba)")
            self._kernel = Kernel(self.params, self.obstacles, self.dt)

    # -- session -------------------------------------------------------------------------------
    def reset(self, rng: np.random.Generator) -> int:
        self.positions = self.scenario.spawn_positions(rng)
        self.velocity = np.zeros_like(self.positions)
        self.leader = leader_start(self.waypoints, centroid(self.positions))
        self.t = 0.0
        self.steps = 0
        self.over = False
        self.failed = False
        self.time_to_complete: float | None = None
        self.total_reward = 0.0
        self.timeline: list[Decision] = []
        self.counter = CollisionCounter(len(self.positions))
        self.counter.update(contacts(self.positions, self.geometry, self.radius))
        self.coverage = (
            CoverageGrid(self.geometry, self.scenario.coverage_radius)
            if self.with_coverage
            else None
        )
        self.trace = Trace()
        self._observe()
        self.classify()
        self._started = True
        return self.row

    @property
    def n_states(self) -> int:
        """Rows of the table this environment trains (5, or 20 with the swarm extension)."""
        return N_STATES * (N_CLASSES if self.swarm_state is not None else 1)

    def classify(self) -> int:
        """Classify the situation now (what a live controller does each decision); the row."""
        h = leader_heading(self.leader, self.waypoints)
        self.features = features(self.leader.position, h, self.geometry, self.state_params)
        self.state = state_from_features(self.features, self.state_params)
        self.swarm: SwarmFeatures | None = None
        self.row = self.state
        if self.swarm_state is not None:
            self.swarm = swarm_features(self.positions, self.leader.position)
            self.row = row_index(self.state, swarm_class(self.swarm, self.swarm_state))
        return self.row

    def _observe(self) -> None:
        if self.coverage is not None:
            self.coverage.mark(self.positions)
        if self.record:
            self.trace.times.append(self.t)
            self.trace.positions.append(self.positions.copy())
            self.trace.leader.append(np.array(self.leader.position))

    # -- steps ---------------------------------------------------------------------------------
    def step(self, action: int) -> tuple[float, int, bool]:
        """Apply action ``action`` (0..10) of the current state for one decision period."""
        if not self._started:
            raise RuntimeError("reset() must be called before step()")
        kc, kr = action_gains(
            self.state, action, self.scenario.base_gain, self.order, self.action_set
        )
        return self.step_gains(kc, kr, action)

    def step_gains(self, k_coh: float, k_rep: float, action: int = -1) -> tuple[float, int, bool]:
        """Fly one decision period with fixed gains; return ``(reward, next_row, over)``."""
        if not self._started:
            raise RuntimeError("reset() must be called before step()")
        if self.over:
            raise RuntimeError("the session is over; call reset()")
        state, row, t0, failed = self.state, self.row, self.t, False
        gap = float("inf")
        if self._kernel is not None:
            failed, gap = self._compiled_period(k_coh, k_rep)
        for _ in range(self.k_steps if self._kernel is None else 0):
            self.velocity = velocity_command(
                self.positions,
                self.velocity,
                self.leader.position,
                self.obstacles,
                k_coh,
                k_rep,
                self.params,
                self.dt,
            )
            self.positions = self.positions + self.dt * self.velocity
            # Eqs 5-6 with uniform weights; the mean directly, this loop is the training cost.
            self.leader = leader_step(
                self.leader,
                self.waypoints,
                self.positions.mean(axis=0),
                self.dt,
                self.params.leader,
            )
            self.t += self.dt
            self.steps += 1
            c = contacts(self.positions, self.geometry, self.radius)
            self.counter.update(c)
            failed = failed or c.any
            gap = min(gap, c.obstacle_gap)
            self._observe()
            if self.leader.done:
                self.time_to_complete = self.t
                break
        r = reward(
            state,
            self.positions,
            self.geometry.wall_clearance(self.positions),
            self.params.boids.d0,
            self.reward_params,
            failed,
            lag=float(np.linalg.norm(self.positions.mean(axis=0)[:2] - self.leader.position[:2])),
            min_obstacle_clearance=gap,
        )
        self.failed = r == self.reward_params.failure_reward
        self.total_reward += r
        self.timeline.append(Decision(t0, state, action, k_coh, k_rep, r, self.features, row))
        self.over = self.leader.done or self.t >= self.scenario.duration - 1e-9
        self.classify()
        return r, self.row, self.over

    def _compiled_period(self, k_coh: float, k_rep: float) -> tuple[bool, float]:
        """The control steps of one decision period with the compiled kernels."""
        assert self._kernel is not None
        kern, g, lp = self._kernel, self.geometry, self.params.leader
        pos = np.array(self.leader.position)
        seg, done = self.leader.segment, self.leader.done
        failed, gap = False, float("inf")
        if self.coverage is None and not self.record:
            # Nothing to observe per step: the whole period in one compiled call.
            ctr = self.counter
            out = kern.period(
                self.positions, self.velocity, pos, seg, done, k_coh, k_rep, self.k_steps,
                g, self.radius, self.waypoints, ctr._prev, ctr._counts,
            )  # fmt: skip
            self.positions, self.velocity, pos, seg, done, failed, gap, min_d, taken = out[:9]
            ctr._prev, ctr._counts = out[9], out[10]
            ctr.min_distance = min(ctr.min_distance, float(min_d))
            for _ in range(int(taken)):
                self.t += self.dt  # one addition per step, as the per-step path does
            self.steps += int(taken)
            if done:
                self.time_to_complete = self.t
            self.leader = LeaderState(position=pos, segment=int(seg), done=bool(done))
            return bool(failed), float(gap)
        for _ in range(self.k_steps):
            self.velocity = kern.velocity(self.positions, self.velocity, pos, k_coh, k_rep)
            self.positions = self.positions + self.dt * self.velocity
            pos, seg, done = leader_arrays(
                pos, seg, done, self.waypoints, self.positions.mean(axis=0), self.dt,
                lp.speed, lp.max_lag, lp.arrive_tolerance,
            )  # fmt: skip
            self.t += self.dt
            self.steps += 1
            flags, nearest, step_gap = contacts_arrays(
                self.positions, g.discs, g.lo, g.hi, self.radius
            )
            c = Contacts(flags, nearest if len(self.positions) > 1 else float("inf"), step_gap)
            self.counter.update(c)
            failed = failed or c.any
            gap = min(gap, step_gap)
            if self.coverage is not None or self.record:
                self.leader = LeaderState(position=pos, segment=seg, done=done)
                self._observe()
            if done:
                self.time_to_complete = self.t
                break
        self.leader = LeaderState(position=pos, segment=seg, done=done)
        return failed, gap

    def metrics(self) -> RunMetrics:
        return RunMetrics(
            coverage=self.coverage.efficiency() if self.coverage is not None else float("nan"),
            collisions_obstacle=self.counter.counts["obstacle"],
            collisions_wall=self.counter.counts["wall"],
            collisions_agent=self.counter.counts["agent"],
            min_distance=self.counter.min_distance,
            time_to_complete=self.time_to_complete,
            sim_time=self.t,
            total_reward=self.total_reward,
            decisions=len(self.timeline),
            stragglers=count_stragglers(
                self.positions,
                self.waypoints[-1],
                straggler_distance(self.params.boids.d0, len(self.positions)),
            ),
        )
