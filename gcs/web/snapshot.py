"""What the page shows, as plain JSON-ready data: the scene (fixed) and the state (each frame).

Coordinates are the mission frame: ``[north, east]`` metres, altitude metres above the ground.
``scene`` is sent once per client; ``LiveSnapshots.build`` turns a running ``MissionRunner``
into one state frame and reports what changed since the last frame (mode and arming changes,
new GCS events, new STATUSTEXT) as events. It reads the runner on the loop's own thread, at
the publisher's bounded rate, and never writes to it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from gcs.rl.actions import ACTION_LABELS
from gcs.rl.states import STATE_LABELS, STATE_NAMES
from spacetime.world import Cylinder, World

if TYPE_CHECKING:
    from gcs.config.mission import MissionConfig
    from gcs.mission.runner import MissionRunner


def _r(x: float, nd: int = 3) -> float | None:
    x = float(x)
    return round(x, nd) if math.isfinite(x) else None


def _ne_alt(ned: Sequence[float] | np.ndarray) -> list[float | None]:
    """NED -> ``[north, east, altitude]``."""
    return [_r(ned[0]), _r(ned[1]), _r(-float(ned[2]))]


def world_scene(world: World | None) -> dict[str, Any]:
    if world is None:
        return {"arena": None, "obstacles": [], "path": []}
    a = world.arena
    return {
        "arena": {"north": list(a.north), "east": list(a.east), "ceiling": a.ceiling},
        "obstacles": [
            {
                "kind": o.kind,
                "center": [o.center[0], o.center[1]],
                "radius": o.radius,
                "top": o.height if isinstance(o, Cylinder) else o.center[2] + o.radius,
            }
            for o in world.obstacles
        ],
        "path": [list(wp) for wp in world.path.waypoints],
    }


def scene(
    title: str,
    vehicles: Iterable[str],
    world: World | None,
    mode: str,
    hard_min_m: float,
    land_all: bool,
) -> dict[str, Any]:
    """The fixed part of the page: ``mode`` is "live" or "replay"."""
    return {
        "type": "scene",
        "mode": mode,
        "title": title,
        "vehicles": list(vehicles),
        "hard_min_m": hard_min_m,
        "land_all": land_all,
        **world_scene(world),
    }


def mission_scene(mission: MissionConfig, land_all: bool = True) -> dict[str, Any]:
    return scene(
        mission.name,
        mission.vehicles,
        mission.world,
        "live",
        mission.safety.min_separation,
        land_all,
    )


def nearest_pair(names: Sequence[str], positions: np.ndarray) -> tuple[str, str, float] | None:
    """The closest two vehicles (3-D centre distance) among those with a known position."""
    # Plain floats and math.dist: for a handful of vehicles numpy's per-call overhead (and its
    # BLAS threads, contended by the simulator's) cost more than the arithmetic.
    rows = np.asarray(positions, dtype=float).tolist()
    known = [(names[i], p) for i, p in enumerate(rows) if all(math.isfinite(x) for x in p)]
    best: tuple[str, str, float] | None = None
    for a, (na, pa) in enumerate(known):
        for nb, pb in known[a + 1 :]:
            d = math.dist(pa, pb)
            if best is None or d < best[2]:
                best = (na, nb, d)
    return best


def swarm_fields(
    state: int, action: int, k_coh: float, k_rep: float, leader: np.ndarray | None
) -> dict[str, Any]:
    """The RL-Boids decision in the page's words (``None`` where no decision applies)."""
    has_leader = leader is not None and bool(np.all(np.isfinite(leader)))
    return {
        "state": STATE_LABELS[state] if 0 <= state < len(STATE_LABELS) else None,
        "state_name": STATE_NAMES[state] if 0 <= state < len(STATE_NAMES) else None,
        "action": ACTION_LABELS[action] if 0 <= action < len(ACTION_LABELS) else None,
        "k_coh": _r(k_coh, 4),
        "k_rep": _r(k_rep, 4),
        "leader": _ne_alt(leader) if has_leader and leader is not None else None,
    }


def pair_fields(names: Sequence[str], positions: np.ndarray) -> dict[str, Any]:
    pair = nearest_pair(names, positions)
    if pair is None:
        return {"nearest": None}
    return {"nearest": {"pair": [pair[0], pair[1]], "m": _r(pair[2])}}


def recent_rate(tick_times: Sequence[float], window_s: float) -> float:
    """Ticks per second over the last ``window_s`` of ``tick_times`` (oldest first).

    Walks back from the newest tick only as far as the window: the loop keeps 20,000 tick
    times, and copying them all at every snapshot would cost the loop more than the rest.
    """
    if not tick_times:
        return 0.0
    newest = tick_times[-1]
    oldest, n = newest, 0
    for t in reversed(tick_times):
        if newest - t > window_s:
            break
        oldest, n = t, n + 1
    return (n - 1) / (newest - oldest) if n >= 2 and newest > oldest else 0.0


class LiveSnapshots:
    """Builds state frames from a runner and reports the changes between them as events."""

    def __init__(self, emit: Any) -> None:
        self._emit = emit  # called with each new event (a dict)
        self._modes: dict[str, tuple[str, bool]] = {}
        self._notes_seen = 0
        self._texts_seen: dict[str, Any] = {}

    def build(self, r: MissionRunner, now: float) -> dict[str, Any]:
        self._events(r, now)
        names = r.names
        positions = np.full((len(names), 3), np.nan)
        vehicles = []
        for i, name in enumerate(names):
            st = r.vehicle(name).state
            sample = r.poses.latest(name) if r.poses is not None else None
            if sample is not None:
                positions[i] = sample.position_ned
            elif st.position is not None:
                positions[i] = st.position.position
            bat = st.battery.remaining_pct if st.battery is not None else None
            sp = r.loop.setpoint(name)  # None: it gets none
            vehicles.append(
                {
                    "name": name,
                    "pos": _ne_alt(positions[i]) if np.all(np.isfinite(positions[i])) else None,
                    "setpoint": None if sp is None else [_r(sp[0]), _r(sp[1]), _r(-sp[2])],
                    "mode": st.mode,
                    "armed": st.armed,
                    "landed": st.landed,
                    "battery_pct": _r(bat, 1) if bat is not None else None,
                    "heard_age_s": _r(st.stats.age(now), 2),
                    "loss_pct": _r(st.stats.loss_pct, 2),
                    "failsafe": r.monitor.status[name].value,
                }
            )
        c = r.controller
        leader = c.leader.position if c.leader is not None else None
        lat = sorted(itertools.islice(reversed(r.stats.latencies), 200))
        return {
            "type": "state",
            "t": _r(now, 2),
            "phase": r.phase,
            "abort": r.abort.reason if r.abort.level else None,
            "vehicles": vehicles,
            **swarm_fields(c.state, c.action, c.k_coh, c.k_rep, leader),
            **pair_fields(names, positions),
            "loop": {
                "rate_hz": _r(recent_rate(r.stats.tick_times, 2.0), 1),
                "target_hz": r.mission.flight.rate_hz,
                "latency_ms": _r(1e3 * lat[len(lat) // 2], 2) if lat else None,
                "overruns": r.stats.overruns,
            },
        }

    def _events(self, r: MissionRunner, now: float) -> None:
        notes = r.report.events
        failsafes = set(r.report.failsafes)
        for stamped in notes[self._notes_seen :]:
            text = stamped.split("] ", 1)[-1]
            t_s = stamped[1:].split("]", 1)[0].strip()
            try:
                t = float(t_s)
            except ValueError:
                t = now
            self._emit(
                {
                    "t": _r(t, 2),
                    "who": "gcs",
                    "kind": "failsafe" if text in failsafes else "note",
                    "text": text,
                }
            )
        self._notes_seen = len(notes)
        for name in r.names:
            st = r.vehicle(name).state
            mode = (st.mode, st.armed)
            before = self._modes.get(name)
            if before is not None and before != mode:
                if before[0] != mode[0]:
                    self._emit(
                        {
                            "t": _r(now, 2),
                            "who": name,
                            "kind": "mode",
                            "text": f"mode {before[0]} -> {mode[0]}",
                        }
                    )
                if before[1] != mode[1]:
                    self._emit(
                        {
                            "t": _r(now, 2),
                            "who": name,
                            "kind": "mode",
                            "text": "armed" if mode[1] else "disarmed",
                        }
                    )
            self._modes[name] = mode
            texts = list(st.statustext)
            last = self._texts_seen.get(name)
            start = 0
            if last is not None:
                # The vehicle keeps a bounded deque: find the last line shown, else (it has
                # been pushed out) everything received after it.
                start = next(
                    (k + 1 for k in range(len(texts) - 1, -1, -1) if texts[k] is last),
                    next(
                        (k for k, tx in enumerate(texts) if tx.received > last.received), len(texts)
                    ),
                )
            for tx in texts[start:]:
                self._emit(
                    {
                        "t": _r(tx.received, 2),
                        "who": name,
                        "kind": "statustext",
                        "text": f"{tx.severity_name.removeprefix('MAV_SEVERITY_')}: {tx.text}",
                    }
                )
            if texts:
                self._texts_seen[name] = texts[-1]
