"""Replay figures (matplotlib, Agg, PNG): top view, inter-agent distances, decisions, speed/battery.

Top views use map axes: east to the right, north up, metres in the mission's local frame.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Rectangle
from matplotlib.ticker import MaxNLocator

from gcs.config.world import World
from gcs.record.flight_data import FlightData

DPI = 110
MAX_PAIR_LINES = 10  # more pairs than this are summarised (closest pair, percentiles)


def draw_world(ax: Axes, world: World | None, altitude: float | None) -> None:
    """Arena walls, obstacles and the planned leader path on a top view."""
    if world is None:
        return
    ar = world.arena
    ax.add_patch(
        Rectangle(
            (ar.east[0], ar.north[0]),
            ar.east[1] - ar.east[0],
            ar.north[1] - ar.north[0],
            fill=False,
            lw=1.5,
            color="black",
            label="arena walls",
        )
    )
    for i, c in enumerate(world.cylinders()):
        ax.add_patch(
            Circle(
                (c.center[1], c.center[0]),
                c.radius,
                color="dimgray",
                alpha=0.7,
                label="obstacle" if i == 0 else None,
            )
        )
    for s in world.spheres():
        ax.add_patch(
            Circle((s.center[1], s.center[0]), s.radius, color="dimgray", alpha=0.35, ls="--")
        )
    wps = world.waypoints_ned(altitude if altitude is not None else 1.0)
    ax.plot(wps[:, 1], wps[:, 0], "k--", lw=1, marker="x", label="leader path (plan)")


def _finish_top(ax: Axes, world: World | None) -> None:
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    if world is not None:
        ax.set_aspect("equal", adjustable="box")
        ar = world.arena
        pad = 0.3
        ax.set_xlim(ar.east[0] - pad, ar.east[1] + pad)
        ax.set_ylim(ar.north[0] - pad, ar.north[1] + pad)
    else:
        ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)


def plot_top_view(data: FlightData, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(7, 7))
    draw_world(ax, data.world, data.altitude)
    if data.leader is not None and len(data.leader):
        ax.plot(
            data.leader.v[:, 1],
            data.leader.v[:, 0],
            color="crimson",
            lw=1.2,
            alpha=0.8,
            label="leader (flown)",
        )
    many = len(data.trajectories) > MAX_PAIR_LINES
    for name, s in data.trajectories.items():
        if not len(s):
            continue
        (line,) = ax.plot(
            s.v[:, 1], s.v[:, 0], lw=0.8 if many else 1.2, label=None if many else name
        )
        ax.plot(s.v[0, 1], s.v[0, 0], "o", color=line.get_color(), ms=5)
        ax.plot(s.v[-1, 1], s.v[-1, 0], "s", color=line.get_color(), ms=5)
    _finish_top(ax, data.world)
    ax.set_title(f"{data.title}: top view (o start, \u25a0 end)")
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, path)


def plot_distances(data: FlightData, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(9, 4.5))
    series = list(data.distances.items())
    same_grid = len({len(s.t) for _, s in series}) == 1
    if len(series) <= MAX_PAIR_LINES or not same_grid:
        for label, s in series:
            ax.plot(s.t - data.t0, s.v, lw=1, label=label)
    else:
        # A large swarm has hundreds of pairs: show the closest pair and the spread instead.
        t = series[0][1].t - data.t0
        d = np.column_stack([s.v for _, s in series])
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN ticks: nothing known
            lo, med = np.nanmin(d, axis=1), np.nanmedian(d, axis=1)
            q10 = np.nanpercentile(d, 10, axis=1)
        ax.fill_between(t, q10, med, color="tab:blue", alpha=0.25, label="10th-50th percentile")
        ax.plot(t, lo, color="tab:blue", lw=1.2, label=f"closest of {len(series)} pairs")
    ax.axhline(data.d0, color="tab:green", ls="--", lw=1.2, label=f"d0 = {data.d0:g} m")
    ax.axhline(
        data.hard_min, color="tab:red", ls="-", lw=1.5, label=f"hard minimum = {data.hard_min:g} m"
    )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("distance between vehicles (m)")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.set_title(f"{data.title}: inter-agent distances")
    ax.legend(loc="upper right", fontsize=8, ncol=2)
    return _save(fig, path)


def plot_timeline(data: FlightData, path: Path) -> Path | None:
    if data.state is None or data.action is None:
        return None
    fig, axes = plt.subplots(3, 1, figsize=(9, 6), sharex=True)
    t = data.state.t - data.t0
    axes[0].step(t, data.state.v + 1, where="post", color="tab:blue")
    axes[0].set_ylabel("state (S#)")
    axes[1].step(t, data.action.v + 1, where="post", color="tab:orange")
    axes[1].set_ylabel("action (A#)")
    for ax in axes[:2]:
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    if data.gains is not None:
        axes[2].plot(t, data.gains.v[:, 0], label="k_coh")
        axes[2].plot(t, data.gains.v[:, 1], label="k_rep")
        axes[2].legend(fontsize=8)
    axes[2].set_ylabel("gain (1/s)")
    axes[2].set_xlabel("time (s)")
    for ev_t, who, text in data.events:
        for ax in axes:
            ax.axvline(ev_t - data.t0, color="tab:red", alpha=0.4, lw=0.8)
        axes[0].annotate(
            f"{who}: {text}"[:40], (ev_t - data.t0, 1), fontsize=6, rotation=90, va="bottom"
        )
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].set_title(f"{data.title}: state / action timeline (red: failsafe events)")
    return _save(fig, path)


def plot_speed_battery(data: FlightData, path: Path) -> Path:
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for name, s in data.speeds.items():
        axes[0].plot(s.t - data.t0, s.v, lw=1, label=name)
    axes[0].set_ylabel("speed (m/s)")
    twin = axes[1].twinx()
    for name, s in data.battery_v.items():
        (line,) = axes[1].plot(s.t - data.t0, s.v, lw=1, label=f"{name} V")
        pct = data.battery_pct.get(name)
        if pct is not None and len(pct):
            twin.plot(
                pct.t - data.t0, pct.v, lw=1, ls=":", color=line.get_color(), label=f"{name} %"
            )
    axes[1].set_ylabel("battery (V, solid)")
    twin.set_ylabel("remaining (%, dotted)")
    axes[1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    if data.speeds and len(data.speeds) <= MAX_PAIR_LINES:  # a swarm's legend would hide the plot
        axes[0].legend(fontsize=8, loc="upper right")
    if not data.battery_v:
        axes[1].text(
            0.5, 0.5, "no battery telemetry in the log", ha="center", transform=axes[1].transAxes
        )
    axes[0].set_title(f"{data.title}: speed and battery per vehicle")
    return _save(fig, path)


def _save(fig: plt.Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path
