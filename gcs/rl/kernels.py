"""Compiled (numba) kernels for the training simulator's control step, with numpy as reference.

Training flies thousands of episodes of hundreds of control steps; in numpy each step is some
forty array calls on 32 x 32 and 32 x 60 arrays, and the call overhead, not the arithmetic, is
the cost. These kernels compute the same things in one compiled loop each:

- ``velocity``: ``gcs.swarm.velocity_command`` without the circular formation (Boids eqs 1-3 and
  eq 9's push apart over the topological neighbourhood, the saturated leader pull, the Khatib
  field of cylinders, spheres and the six walls, then the acceleration and speed limits);
- ``contacts``: ``gcs.rl.metrics.contacts`` (flags, nearest pair, smallest obstacle gap);
- ``leader``: ``gcs.swarm.leader_step``.

The numpy functions stay the reference: ``tests/test_rl_kernels.py`` checks that both agree to
rounding on random swarms, obstacles and gains. They are not bit-identical (sums run in another
order), so a simulator uses one or the other for a whole run: ``SwarmEnv(kernel="numba")``;
the default stays numpy, and every shipped result is unchanged. Without numba installed
(it is an optional extra, ``pip install -e '.[fast]'``) ``available()`` is False and callers use
numpy.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gcs.swarm.obstacles import ObstacleSet
from gcs.swarm.params import ControllerParams

try:  # numba is an optional extra: training is faster with it, nothing needs it.
    from numba import njit

    _HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is missing
    _HAVE_NUMBA = False

    def njit(*_a: Any, **_k: Any) -> Any:  # type: ignore[no-redef]
        def wrap(f: Any) -> Any:
            return f

        return wrap


_TINY = 1e-12
_COINCIDENT = 1e-9


def available() -> bool:
    return _HAVE_NUMBA


@njit(cache=True, fastmath=False)
def _khatib(rho: float, rho0: float, gain: float, min_d: float) -> float:
    inv = min(max(rho, min_d), rho0)
    inv = 1.0 / inv
    return gain * (inv - 1.0 / rho0) * inv * inv


@njit(cache=True, fastmath=False)
def _velocity(
    p: np.ndarray,
    prev: np.ndarray,
    lp: np.ndarray,
    kc: float,
    kr: float,
    sc: np.ndarray,  # scalars, see _scalars
    cyl: np.ndarray,  # (M, 4): north, east, radius, top (NED down)
    sph: np.ndarray,  # (K, 4): north, east, down, radius
    box: np.ndarray,  # (2, 3): lo, hi (or empty for no walls)
) -> np.ndarray:
    n = p.shape[0]
    d0, d_com, k = sc[0], sc[1], int(sc[2])
    lg, w1, w2, soft, floor, lms = sc[3], sc[4], sc[5], sc[6], sc[7], sc[8]
    infl, winfl, gain, min_d = sc[9], sc[10], sc[11], sc[12]
    vmax, vzmax, amax, dt = sc[13], sc[14], sc[15], sc[16]
    u = np.zeros((n, 3))
    kk = min(k, n - 1)
    d2 = np.empty(n)
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        for j in range(n):
            dx = p[j, 0] - p[i, 0]
            dy = p[j, 1] - p[i, 1]
            dz = p[j, 2] - p[i, 2]
            d2[j] = dx * dx + dy * dy + dz * dz if j != i else np.inf
        if kk >= n - 1:
            cnt = 0
            for j in range(n):
                if j != i:
                    order[cnt] = j
                    cnt += 1
        else:
            # The kk nearest by insertion into a sorted buffer (ties keep the lower index).
            cnt = 0
            for j in range(n):
                if j == i:
                    continue
                dj = d2[j]
                if cnt == kk and not dj < d2[order[kk - 1]]:
                    continue
                pos = cnt if cnt < kk else kk - 1
                while pos > 0 and d2[order[pos - 1]] > dj:
                    order[pos] = order[pos - 1]
                    pos -= 1
                order[pos] = j
                if cnt < kk:
                    cnt += 1
        for m in range(cnt):
            j = order[m]
            if not d2[j] < d_com * d_com:
                continue
            d = math.sqrt(d2[j])
            f = kc * (d - d0) if d > d0 else -kr * (d0 - d)
            f -= (lg * w2) / max(d, floor)
            if d > _COINCIDENT:
                u[i, 0] += f * (p[j, 0] - p[i, 0]) / d
                u[i, 1] += f * (p[j, 1] - p[i, 1]) / d
                u[i, 2] += f * (p[j, 2] - p[i, 2]) / d
            else:
                u[i, 0] += f * (1.0 if j > i else -1.0)
        # Leader pull, saturated.
        tx, ty, tz = lp[0] - p[i, 0], lp[1] - p[i, 1], lp[2] - p[i, 2]
        dist = math.sqrt(tx * tx + ty * ty + tz * tz)
        s = min(lg * w1 / max(dist, soft), lms / max(dist, _TINY))
        u[i, 0] += tx * s
        u[i, 1] += ty * s
        u[i, 2] += tz * s
        # Cylinders.
        for m in range(cyl.shape[0]):
            dn = p[i, 0] - cyl[m, 0]
            de = p[i, 1] - cyl[m, 1]
            r = math.hypot(dn, de)
            dx = r - cyl[m, 2]
            dz = cyl[m, 3] - p[i, 2]
            if dx > 0 and dz > 0:
                h = math.hypot(dx, dz)
                sdf, radial, up = h, dx / h, dz / h
            else:
                sdf = max(dx, dz)
                radial = 1.0 if dx >= dz else 0.0
                up = 1.0 - radial
            if not sdf < infl:
                continue
            mag = _khatib(sdf, infl, gain, min_d)
            push = mag * radial
            if r <= _TINY:
                u[i, 0] += push
            else:
                u[i, 0] += push / r * dn
                u[i, 1] += push / r * de
            u[i, 2] -= mag * up
        # Spheres.
        for m in range(sph.shape[0]):
            ex = p[i, 0] - sph[m, 0]
            ey = p[i, 1] - sph[m, 1]
            ez = p[i, 2] - sph[m, 2]
            r = math.sqrt(ex * ex + ey * ey + ez * ez)
            sdf = r - sph[m, 3]
            if not sdf < infl:
                continue
            mag = _khatib(sdf, infl, gain, min_d)
            if r <= _TINY:
                u[i, 2] -= mag
            else:
                u[i, 0] += mag / r * ex
                u[i, 1] += mag / r * ey
                u[i, 2] += mag / r * ez
        # Walls: faces lo (push +axis) and hi (push -axis).
        if box.shape[0] == 2:
            for c in range(3):
                lo = p[i, c] - box[0, c]
                if lo < winfl:
                    u[i, c] += _khatib(lo, winfl, gain, min_d)
                hi = box[1, c] - p[i, c]
                if hi < winfl:
                    u[i, c] -= _khatib(hi, winfl, gain, min_d)
    # Limits: acceleration, then the speed box.
    max_dv = amax * dt
    out = np.empty((n, 3))
    for i in range(n):
        dvx, dvy, dvz = u[i, 0] - prev[i, 0], u[i, 1] - prev[i, 1], u[i, 2] - prev[i, 2]
        nrm = math.sqrt(dvx * dvx + dvy * dvy + dvz * dvz)
        s = max_dv / max(nrm, max_dv)
        vx, vy, vz = prev[i, 0] + dvx * s, prev[i, 1] + dvy * s, prev[i, 2] + dvz * s
        h = math.hypot(vx, vy)
        s = vmax / max(h, vmax)
        out[i, 0] = vx * s
        out[i, 1] = vy * s
        out[i, 2] = min(max(vz, -vzmax), vzmax)
    return out


@njit(cache=True, fastmath=False)
def _contacts(p: np.ndarray, discs: np.ndarray, lo: np.ndarray, hi: np.ndarray, radius: float):
    n = p.shape[0]
    flags = np.zeros((3, n), dtype=np.bool_)
    nearest_all = np.inf
    gap = np.inf
    for i in range(n):
        nearest = np.inf
        for j in range(n):
            if j == i:
                continue
            dx = p[j, 0] - p[i, 0]
            dy = p[j, 1] - p[i, 1]
            dz = p[j, 2] - p[i, 2]
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            if d < nearest:
                nearest = d
        flags[2, i] = nearest < 2.0 * radius
        nearest_all = min(nearest_all, nearest)
        for m in range(discs.shape[0]):
            g = math.hypot(p[i, 0] - discs[m, 0], p[i, 1] - discs[m, 1]) - (discs[m, 2] + radius)
            if g < 0:
                flags[0, i] = True
            gap = min(gap, g)
        w = min(p[i, 0] - lo[0], p[i, 1] - lo[1], hi[0] - p[i, 0], hi[1] - p[i, 1])
        flags[1, i] = w < radius
    return flags, nearest_all, gap


@njit(cache=True, fastmath=False)
def _leader(pos, segment, done, wps, c, dt, speed, max_lag, tol):
    if done:
        return pos, segment, done
    pos = pos.copy()
    n_wp = wps.shape[0]
    step = dt * speed
    if math.sqrt(((c - pos) ** 2).sum()) <= max_lag:
        while step > 0.0 and segment < n_wp:
            to = wps[segment] - pos
            dist = math.sqrt((to**2).sum())
            if dist <= step:
                pos = wps[segment].copy()
                step -= dist
                segment += 1
            else:
                pos = pos + to * (step / dist)
                step = 0.0
    done = segment >= n_wp and math.sqrt(((c - wps[-1]) ** 2).sum()) <= tol
    return pos, segment, done


@njit(cache=True, fastmath=False)
def _period(p, v, lpos, seg, done, kc, kr, steps, sc, cyl, sph, box, discs, lo2, hi2, radius,
            wps, lead, prev_flags, counts):  # fmt: skip
    """Up to ``steps`` control steps fused: command, integrate, leader, contacts, onsets."""
    dt = sc[16]
    failed = False
    gap = np.inf
    min_dist = np.inf
    taken = 0
    n = p.shape[0]
    for _ in range(steps):
        v = _velocity(p, v, lpos, kc, kr, sc, cyl, sph, box)
        p = p + dt * v
        c = np.zeros(3)
        for i in range(n):
            c += p[i]
        c /= n
        lpos, seg, done = _leader(lpos, seg, done, wps, c, dt, lead[0], lead[1], lead[2])
        flags, nearest, g = _contacts(p, discs, lo2, hi2, radius)
        for kind in range(3):
            for i in range(n):
                if flags[kind, i] and not prev_flags[kind, i]:
                    counts[kind] += 1
                if flags[kind, i]:
                    failed = True
        prev_flags = flags
        min_dist = min(min_dist, nearest)
        gap = min(gap, g)
        taken += 1
        if done:
            break
    return p, v, lpos, seg, done, failed, gap, min_dist, taken, prev_flags, counts


class Kernel:
    """The compiled step for one scenario's parameters and obstacles."""

    def __init__(self, params: ControllerParams, obstacles: ObstacleSet, dt: float) -> None:
        if params.formation.enabled:
            raise ValueError("the compiled kernel has no circular formation; use numpy")
        b, ld, o, lim = params.boids, params.leader, params.obstacles, params.limits
        self.scalars = np.array(
            [
                b.d0, b.d_com, float(b.neighbours), params.leader_gain, ld.w1, ld.w2,
                ld.soft_radius, ld.repulsion_floor, params.leader_max_speed,
                o.influence, o.wall_influence, o.gain, o.min_distance,
                lim.max_speed, lim.max_vertical_speed, lim.max_accel, dt,
            ],
            dtype=np.float64,
        )  # fmt: skip
        self.cyl = np.column_stack(
            [obstacles.cylinder_centres, obstacles.cylinder_radii, obstacles.cylinder_tops]
        ).reshape(-1, 4)
        self.sph = np.column_stack([obstacles.sphere_centres, obstacles.sphere_radii]).reshape(
            -1, 4
        )
        if obstacles.arena_lo is not None and obstacles.arena_hi is not None:
            self.box = np.stack([obstacles.arena_lo, obstacles.arena_hi])
        else:
            self.box = np.zeros((0, 3))
        self.leader_params = ld
        self.lead = np.array([ld.speed, ld.max_lag, ld.arrive_tolerance])

    def velocity(
        self, p: np.ndarray, prev: np.ndarray, lp: np.ndarray, kc: float, kr: float
    ) -> np.ndarray:
        return np.asarray(
            _velocity(p, prev, lp, float(kc), float(kr), self.scalars, self.cyl, self.sph, self.box)
        )

    def period(self, p, v, lpos, seg, done, kc, kr, steps, geometry, radius, wps, prev, counts):  # fmt: skip
        return _period(
            p, v, lpos, seg, done, float(kc), float(kr), int(steps), self.scalars, self.cyl,
            self.sph, self.box, geometry.discs.reshape(-1, 3), geometry.lo, geometry.hi,
            float(radius), wps, self.lead, prev, counts,
        )  # fmt: skip


def contacts_arrays(
    p: np.ndarray, discs: np.ndarray, lo: np.ndarray, hi: np.ndarray, radius: float
) -> tuple[np.ndarray, float, float]:
    flags, nearest, gap = _contacts(p, discs.reshape(-1, 3), lo, hi, float(radius))
    return flags, float(nearest), float(gap)


def leader_arrays(
    pos: np.ndarray, segment: int, done: bool, wps: np.ndarray, centroid: np.ndarray,
    dt: float, speed: float, max_lag: float, tol: float,
) -> tuple[np.ndarray, int, bool]:  # fmt: skip
    out = _leader(pos, segment, done, wps, centroid, dt, speed, max_lag, tol)
    return out[0], int(out[1]), bool(out[2])
