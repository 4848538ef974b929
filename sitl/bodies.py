"""The physical side of a fleet: every vehicle's kinematic state and command as rows of arrays.

``Bodies`` owns the arrays and steps them with ``sitl.physics``; each vehicle holds a ``Body``
(its row) through which it reads its true pose and writes its command.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sitl import physics
from sitl.config import LimitsConfig


class Bodies:
    """N point-mass quadcopters stepped together."""

    def __init__(
        self,
        starts_ned: np.ndarray,
        limits: Sequence[LimitsConfig],
        wind_ned: Sequence[float],
        gust_std: float,
        accel_std: Sequence[float],
        rng: np.random.Generator,
    ) -> None:
        n = len(limits)
        if starts_ned.shape != (n, 3):
            raise ValueError(f"starts_ned: expected shape ({n}, 3), got {starts_ned.shape}")
        self.n = n
        self.state = physics.State(
            pos=starts_ned.astype(float).copy(),
            vel=np.zeros((n, 3)),
            acc=np.zeros((n, 3)),
            yaw=np.zeros(n),
            yaw_rate=np.zeros(n),
        )
        self.cmd = physics.empty_command(n)
        self.limits = physics.Limits(
            max_xy=np.array([lim.max_speed_xy_m_s for lim in limits]),
            max_up=np.array([lim.max_speed_up_m_s for lim in limits]),
            max_down=np.array([lim.max_speed_down_m_s for lim in limits]),
            max_acc=np.array([lim.max_accel_m_s2 for lim in limits]),
            max_yaw_rate=np.radians([lim.max_yaw_rate_deg_s for lim in limits]),
            kp=np.array([lim.pos_gain for lim in limits]),
            kv=np.array([lim.vel_gain for lim in limits]),
            drag=np.array([lim.drag_per_s for lim in limits]),
        )
        self.radius = np.array([lim.radius_m for lim in limits])
        self.wind = np.tile(np.asarray(wind_ned, dtype=float), (n, 1))
        self.gust_std = float(gust_std)
        self.accel_std = np.asarray(accel_std, dtype=float)
        self.rng = rng
        self.time = 0.0
        self.impact = np.zeros(n)
        self._attitude: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def step(self, dt: float) -> None:
        wind = self.wind
        if self.gust_std > 0:
            wind = wind + self.rng.normal(0.0, self.gust_std, (self.n, 3))
        noise = None
        if np.any(self.accel_std > 0):
            noise = self.rng.normal(0.0, 1.0, (self.n, 3)) * self.accel_std[:, None]
        before = self.state
        self.state = physics.step(before, self.cmd, self.limits, wind, dt, noise)
        touched = (before.pos[:, 2] < 0.0) & (self.state.pos[:, 2] >= 0.0)
        self.impact = np.maximum(
            self.impact, np.where(touched, np.maximum(before.vel[:, 2], 0.0), 0.0)
        )
        self._attitude = None
        self.time += dt

    def attitude(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(roll (N,), pitch (N,), quaternion wxyz (N, 4)) of the current state, cached."""
        if self._attitude is None:
            s = self.state
            roll, pitch = physics.tilt_from_accel(s.acc, s.yaw)
            att = (roll, pitch, physics.euler_to_quat(roll, pitch, s.yaw))
            self._attitude = att
            return att
        return self._attitude

    def body(self, index: int) -> Body:
        return Body(self, index)


class Body:
    """One vehicle's row of ``Bodies``."""

    def __init__(self, bodies: Bodies, index: int) -> None:
        if not 0 <= index < bodies.n:
            raise ValueError(f"index {index} out of range for {bodies.n} bodies")
        self._b = bodies
        self.index = index

    @property
    def pos(self) -> np.ndarray:
        return self._b.state.pos[self.index].copy()

    @property
    def vel(self) -> np.ndarray:
        return self._b.state.vel[self.index].copy()

    @property
    def acc(self) -> np.ndarray:
        return self._b.state.acc[self.index].copy()

    @property
    def yaw(self) -> float:
        return float(self._b.state.yaw[self.index])

    @property
    def yaw_rate(self) -> float:
        return float(self._b.state.yaw_rate[self.index])

    def resting_near_ground(self, max_alt: float, max_speed: float) -> bool:
        """Below ``max_alt`` and slower than ``max_speed`` (the land detector's test)."""
        s = self._b.state
        i = self.index
        if -s.pos[i, 2] >= max_alt:
            return False
        vx, vy, vz = s.vel[i]
        return bool(vx * vx + vy * vy + vz * vz < max_speed * max_speed)

    def attitude(self) -> tuple[float, float, np.ndarray]:
        """(roll, pitch, quaternion wxyz) the airframe holds now."""
        roll, pitch, quat = self._b.attitude()
        i = self.index
        return float(roll[i]), float(pitch[i]), quat[i]

    @property
    def radius(self) -> float:
        return float(self._b.radius[self.index])

    def command(
        self,
        motors: bool,
        pos: Sequence[float] | np.ndarray = (np.nan, np.nan, np.nan),
        vel: Sequence[float] | np.ndarray = (np.nan, np.nan, np.nan),
        acc: Sequence[float] | np.ndarray = (np.nan, np.nan, np.nan),
        yaw: float = np.nan,
        yaw_rate: float = np.nan,
    ) -> None:
        c = self._b.cmd
        i = self.index
        c.pos[i] = pos
        c.vel[i] = vel
        c.acc[i] = acc
        c.yaw[i] = yaw
        c.yaw_rate[i] = yaw_rate
        c.motors[i] = motors

    def teleport(self, pos: Sequence[float] | np.ndarray) -> None:
        """Place the vehicle at rest at ``pos`` (a reboot on the ground, a test setup)."""
        s = self._b.state
        s.pos[self.index] = pos
        s.vel[self.index] = 0.0
        s.acc[self.index] = 0.0
