"""Point-mass quadcopter dynamics for N vehicles at once, as pure functions over numpy arrays.

Each vehicle tracks a setpoint given per axis as position, velocity and/or acceleration (NaN
where the axis is not commanded), through a P position loop and a P velocity loop, with
bounded horizontal/vertical speed and bounded acceleration. Air drag pulls the velocity
towards the wind. Motors off means free fall until the ground (down = 0) stops it; a vehicle
on the ground stays there until it commands a climb. Frames: local NED, SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRAVITY = 9.80665


@dataclass(frozen=True)
class Limits:
    """Per-vehicle envelope, each field an ``(N,)`` array."""

    max_xy: np.ndarray
    max_up: np.ndarray
    max_down: np.ndarray
    max_acc: np.ndarray
    max_yaw_rate: np.ndarray
    kp: np.ndarray
    kv: np.ndarray
    drag: np.ndarray

    @property
    def n(self) -> int:
        return int(self.max_xy.shape[0])


@dataclass(frozen=True)
class State:
    """Kinematic state: ``pos``, ``vel``, ``acc`` ``(N, 3)``; ``yaw``, ``yaw_rate`` ``(N,)``."""

    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray


@dataclass(frozen=True)
class Command:
    """What each vehicle asks for; NaN = not commanded. ``motors`` ``(N,)`` bool."""

    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray
    motors: np.ndarray


def _check(name: str, arr: np.ndarray, shape: tuple[int, ...]) -> None:
    if arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")


def wrap_pi(a: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi)."""
    return (a + np.pi) % (2 * np.pi) - np.pi


def step(
    state: State,
    cmd: Command,
    limits: Limits,
    wind: np.ndarray,
    dt: float,
    accel_noise: np.ndarray | None = None,
) -> State:
    """Advance every vehicle by ``dt`` seconds; returns the new state.

    ``wind`` is ``(N, 3)`` NED m/s; ``accel_noise`` an optional ``(N, 3)`` disturbance drawn by
    the caller from its generator (so this stays deterministic).
    """
    n = limits.n
    for name, arr in (("pos", state.pos), ("vel", state.vel), ("wind", wind)):
        _check(name, arr, (n, 3))
    for name, arr in (("cmd.pos", cmd.pos), ("cmd.vel", cmd.vel), ("cmd.acc", cmd.acc)):
        _check(name, arr, (n, 3))
    _check("cmd.motors", cmd.motors, (n,))
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt!r}")

    pos_set = ~np.isnan(cmd.pos)
    vel_set = ~np.isnan(cmd.vel)
    acc_set = ~np.isnan(cmd.acc)
    pos_term = np.where(pos_set, limits.kp[:, None] * (cmd.pos - state.pos), 0.0)
    vel_cmd = pos_term + np.where(vel_set, cmd.vel, 0.0)
    # Horizontal speed bound keeps the direction; vertical is bounded separately (up != down).
    hspeed = np.hypot(vel_cmd[:, 0], vel_cmd[:, 1])
    scale = np.where(hspeed > limits.max_xy, limits.max_xy / np.maximum(hspeed, 1e-9), 1.0)
    vel_cmd[:, 0] *= scale
    vel_cmd[:, 1] *= scale
    vel_cmd[:, 2] = np.clip(vel_cmd[:, 2], -limits.max_up, limits.max_down)
    # An axis commanded by acceleration alone is not velocity-controlled.
    acc_only = acc_set & ~pos_set & ~vel_set
    acc_cmd = np.where(acc_only, 0.0, limits.kv[:, None] * (vel_cmd - state.vel))
    acc_cmd = acc_cmd + np.where(acc_set, cmd.acc, 0.0)
    norm = np.linalg.norm(acc_cmd, axis=1)
    acc_cmd *= np.where(norm > limits.max_acc, limits.max_acc / np.maximum(norm, 1e-9), 1.0)[
        :, None
    ]

    drag = limits.drag[:, None] * (wind - state.vel)
    # The controller cancels the drag of its own airspeed in still air; wind remains a
    # disturbance that the velocity loop only partly rejects.
    acc_cmd = acc_cmd + limits.drag[:, None] * state.vel
    motors = cmd.motors.astype(bool)
    gravity = np.zeros((n, 3))
    gravity[:, 2] = GRAVITY
    acc = np.where(motors[:, None], acc_cmd + drag, gravity + drag)
    if accel_noise is not None:
        _check("accel_noise", accel_noise, (n, 3))
        acc = acc + np.where(motors[:, None], accel_noise, 0.0)

    vel = state.vel + acc * dt
    pos = state.pos + vel * dt
    # The ground carries the vehicle: no sinking, no sliding while resting on it.
    on_ground = pos[:, 2] >= 0.0
    resting = on_ground & ((vel[:, 2] >= 0.0) | ~motors)
    pos[:, 2] = np.where(on_ground, 0.0, pos[:, 2])
    vel = np.where(resting[:, None], 0.0, vel)
    acc = np.where(resting[:, None], 0.0, acc)

    yaw_set = ~np.isnan(cmd.yaw)
    yaw_target_rate = np.where(
        yaw_set, 2.0 * wrap_pi(np.where(yaw_set, cmd.yaw, 0.0) - state.yaw), 0.0
    )
    rate_set = ~yaw_set & ~np.isnan(cmd.yaw_rate)
    yaw_target_rate = np.where(rate_set, cmd.yaw_rate, yaw_target_rate)
    yaw_rate = np.where(motors & ~resting, yaw_target_rate, 0.0)
    yaw_rate = np.clip(yaw_rate, -limits.max_yaw_rate, limits.max_yaw_rate)
    yaw = wrap_pi(state.yaw + yaw_rate * dt)
    return State(pos=pos, vel=vel, acc=acc, yaw=yaw, yaw_rate=yaw_rate)


def tilt_from_accel(acc: np.ndarray, yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roll and pitch (rad) a multicopter holds to produce horizontal ``acc`` ``(N, 3)``."""
    c, s = np.cos(yaw), np.sin(yaw)
    fwd = c * acc[:, 0] + s * acc[:, 1]
    right = -s * acc[:, 0] + c * acc[:, 1]
    thrust = np.maximum(GRAVITY - acc[:, 2], 0.1)
    pitch = -np.arctan2(fwd, thrust)
    roll = np.arctan2(right * np.cos(pitch), thrust)
    return roll, pitch


def euler_to_quat(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """ZYX Euler angles to quaternions ``(N, 4)`` in w, x, y, z order."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )


def empty_command(n: int) -> Command:
    nan3 = np.full((n, 3), np.nan)
    return Command(
        pos=nan3.copy(),
        vel=nan3.copy(),
        acc=nan3.copy(),
        yaw=np.full(n, np.nan),
        yaw_rate=np.full(n, np.nan),
        motors=np.zeros(n, dtype=bool),
    )
