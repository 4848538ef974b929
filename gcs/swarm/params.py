"""Parameters of the swarm controller: frozen, range-checked, and the only place defaults live.

The defaults suit the paper's real-robot experiment (Section 5): three small quadcopters in a
room, about a metre apart, flying at walking pace. A larger simulated swarm (Section 4, 32
agents) uses the same classes with other values, e.g.
``BoidsParams(d0=2.0, d_com=8.0, neighbours=7)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


def _check(cls: str, name: str, value: float, *, lo: float = 0.0, strict: bool = True) -> None:
    ok = math.isfinite(value) and (value > lo if strict else value >= lo)
    if not ok:
        op = ">" if strict else ">="
        raise ValueError(f"{cls}.{name} must be finite and {op} {lo}, got {value!r}")


@dataclass(frozen=True)
class BoidsParams:
    """Cohesion/repulsion geometry (paper Section 2.1, eqs 1-3).

    Attributes:
        d0: distance at which cohesion and repulsion balance, m (``d0`` in eqs 1-2).
        d_com: communication distance; no interaction at or beyond it, m (``d_com``).
        neighbours: size of the topological neighbourhood ``|N_i|`` (eq 3): each agent
            interacts with this many nearest agents, further limited to those within ``d_com``.
    """

    d0: float = 1.0
    d_com: float = 4.0
    neighbours: int = 6

    def __post_init__(self) -> None:
        _check("BoidsParams", "d0", self.d0)
        _check("BoidsParams", "d_com", self.d_com)
        if not self.d_com > self.d0:
            raise ValueError(
                f"BoidsParams.d_com ({self.d_com}) must be greater than d0 ({self.d0})"
            )
        if isinstance(self.neighbours, bool) or not isinstance(self.neighbours, int):
            raise ValueError(f"BoidsParams.neighbours must be an int, got {self.neighbours!r}")
        if self.neighbours < 1:
            raise ValueError(f"BoidsParams.neighbours must be >= 1, got {self.neighbours}")


@dataclass(frozen=True)
class ObstacleParams:
    """Repulsion from obstacle surfaces and arena walls (Khatib-style potential field).

    The paper lists obstacle avoidance as a goal but gives no formula; see ``obstacles.py``.

    Attributes:
        influence: distance from an obstacle surface within which it repels, m.
        wall_influence: distance from an arena wall (including floor and ceiling) within
            which it repels, m.
        gain: strength ``eta`` of the potential, m^4/s: the repulsive speed at surface
            distance ``rho`` is ``gain * (1/rho - 1/influence) / rho**2``.
        min_distance: surface distance below which ``rho`` is clamped, so the push stays
            finite on or inside a surface, m.
    """

    influence: float = 1.0
    wall_influence: float = 0.8
    gain: float = 0.05
    min_distance: float = 0.05

    def __post_init__(self) -> None:
        for name in ("influence", "wall_influence", "min_distance"):
            _check("ObstacleParams", name, getattr(self, name))
        _check("ObstacleParams", "gain", self.gain, strict=False)
        for name in ("influence", "wall_influence"):
            if not getattr(self, name) > self.min_distance:
                raise ValueError(
                    f"ObstacleParams.{name} ({getattr(self, name)}) must be greater than "
                    f"min_distance ({self.min_distance})"
                )


@dataclass(frozen=True)
class LeaderParams:
    """The migrating virtual leader and the direction term (paper Section 2.2, eqs 5-11).

    Attributes:
        speed: leader speed along its waypoint path, m/s.
        max_lag: the leader waits (does not advance) while the swarm centroid is farther than
            this from it, m. This is the "pinning": the leader pulls the swarm forward and is
            restrained by it.
        arrive_tolerance: the path is done once the leader is at the last waypoint and the
            swarm centroid is within this distance of it, m.
        w1: weight of the direction towards the leader, ``D_vl`` (eq 11), dimensionless.
        w2: weight of the neighbour repulsion ``R`` (eq 11), m.
        soft_radius: ``D_vl`` (eq 8) is a unit vector beyond this distance from the leader
            and shrinks linearly to zero inside it, so it is continuous at the leader, m.
        repulsion_floor: distances below this are clamped in ``R_n`` (eq 9), keeping it finite
            for coincident agents, m.
    """

    speed: float = 0.5
    max_lag: float = 1.5
    arrive_tolerance: float = 0.3
    w1: float = 1.0
    w2: float = 0.2
    soft_radius: float = 1.0
    repulsion_floor: float = 0.2

    def __post_init__(self) -> None:
        for name in ("speed", "max_lag", "arrive_tolerance", "soft_radius", "repulsion_floor"):
            _check("LeaderParams", name, getattr(self, name))
        for name in ("w1", "w2"):
            _check("LeaderParams", name, getattr(self, name), strict=False)


@dataclass(frozen=True)
class LimitParams:
    """Vehicle limits applied to every velocity command.

    Attributes:
        max_speed: largest horizontal (north-east) speed, m/s.
        max_vertical_speed: largest vertical speed, up or down, m/s.
        max_accel: largest change of the commanded velocity per second, m/s^2.
    """

    max_speed: float = 1.0
    max_vertical_speed: float = 0.5
    max_accel: float = 2.0

    def __post_init__(self) -> None:
        for name in ("max_speed", "max_vertical_speed", "max_accel"):
            _check("LimitParams", name, getattr(self, name))


@dataclass(frozen=True)
class FormationParams:
    """Section 5's circular formation around the virtual leader (off while ``radius_m`` is 0).

    Agent ``i`` of ``N`` (in mission order, among the vehicles flown) has its slot at the
    desired angle ``phase_deg + 360 i / N`` (north = 0, east = 90; ``- 360 i / N`` with
    ``westward``, so that mission order can follow the start points round) and the desired distance
    ``R`` from the leader, so neighbours on the circle are ``2 R sin(pi / N)`` apart. ``R`` is
    ``radius_m`` scaled by the learned gains: ``x = log(k_rep / k_coh) / log(ratio_span)``
    clipped to [-1, 1]; ``R = radius_m * (1 + x (max_scale - 1))`` for ``x > 0`` (expansion)
    and ``radius_m * (1 + x (1 - min_scale))`` for ``x < 0`` (contraction).

    Attributes:
        radius_m: nominal distance of every slot from the leader, m (0 = no formation).
        gain_per_s: speed towards the slot per metre of error, 1/s.
        phase_deg: desired angle of the first agent, degrees.
        min_scale: radius factor at the strongest contraction (0 < min_scale <= 1).
        max_scale: radius factor at the strongest expansion (>= 1).
        ratio_span: the gain ratio at which the factor saturates (> 1).
        westward: slots follow mission order from north towards west instead of east.
        fit_clearance_m: when > 0, the circle contracts to fit the free space around the leader
            (Section 5's drones adjust "their positions relative to the virtual leader and
            obstacles"): ``R`` is at most the leader's clearance (distance to the nearest
            obstacle surface or wall) less this margin, and at least ``min_scale * radius_m``,
            so a passage narrower than the circle contracts it and it widens again after;
            0 = off (the radius follows the gains alone).
    """

    radius_m: float = 0.0
    gain_per_s: float = 1.0
    phase_deg: float = 0.0
    min_scale: float = 0.5
    max_scale: float = 1.5
    ratio_span: float = 50.0
    westward: bool = False
    fit_clearance_m: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.westward, bool):
            raise ValueError(
                f"FormationParams.westward must be true or false, got {self.westward!r}"
            )
        _check("FormationParams", "radius_m", self.radius_m, strict=False)
        _check("FormationParams", "gain_per_s", self.gain_per_s)
        _check("FormationParams", "phase_deg", self.phase_deg, lo=-1e9)
        _check("FormationParams", "min_scale", self.min_scale)
        if self.min_scale > 1:
            raise ValueError(f"FormationParams.min_scale must be <= 1, got {self.min_scale!r}")
        _check("FormationParams", "max_scale", self.max_scale, lo=1.0, strict=False)
        _check("FormationParams", "ratio_span", self.ratio_span, lo=1.0)
        _check("FormationParams", "fit_clearance_m", self.fit_clearance_m, strict=False)

    @property
    def enabled(self) -> bool:
        return self.radius_m > 0


@dataclass(frozen=True)
class ControllerParams:
    """Everything ``velocity_command`` needs besides the state and the learned gains.

    Attributes:
        boids: eqs 1-3 geometry.
        obstacles: obstacle and wall repulsion.
        leader: virtual leader and eqs 8-11.
        limits: speed and acceleration limits.
        leader_gain: speed per unit of the direction term ``D`` (eq 11), m/s.
        leader_max_speed: the pull towards the leader (``leader_gain * w1 * D_vl``) is saturated
            at this speed, m/s.
        formation: the circular formation (off by default).
    """

    boids: BoidsParams = field(default_factory=BoidsParams)
    obstacles: ObstacleParams = field(default_factory=ObstacleParams)
    leader: LeaderParams = field(default_factory=LeaderParams)
    limits: LimitParams = field(default_factory=LimitParams)
    leader_gain: float = 0.5
    leader_max_speed: float = 0.8
    formation: FormationParams = field(default_factory=FormationParams)

    def __post_init__(self) -> None:
        _check("ControllerParams", "leader_gain", self.leader_gain, strict=False)
        _check("ControllerParams", "leader_max_speed", self.leader_max_speed)
        for name, cls in (
            ("boids", BoidsParams),
            ("obstacles", ObstacleParams),
            ("leader", LeaderParams),
            ("limits", LimitParams),
            ("formation", FormationParams),
        ):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(
                    f"ControllerParams.{name} must be a {cls.__name__}, "
                    f"got {type(getattr(self, name)).__name__}"
                )
