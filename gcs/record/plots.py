"""Replay figures (matplotlib, Agg, PNG): top view, inter-agent distances, decisions, speed/battery.

Top views use map axes: east to the right, north up, metres in the mission's local frame.
Every time axis shows ``FlightData.time_label`` over the same ``t_range``, so figures line up.
A legend is drawn only where something is labelled (an empty one is a matplotlib warning).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Rectangle
from matplotlib.ticker import MaxNLocator

from gcs.record.event_kinds import STYLE
from gcs.record.flight_data import FlightData
from spacetime.world import World

DPI = 110
MAX_PAIR_LINES = 10  # more pairs than this are summarised (closest pair, percentiles)
LABEL_WIDTH = 0.0095  # one rotated 6 pt line of an event label, as a fraction of the time axis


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


def _finish_top(ax: Axes, world: World | None, limits_set: bool = False) -> None:
    """Axis labels, equal scales and the arena's extent; ``limits_set``: the caller fixed them."""
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    if world is None and limits_set:
        # Fixed limits with adjustable data limits is a contradiction matplotlib logs about.
        ax.set_aspect("equal", adjustable="box")
    elif world is not None:
        ax.set_aspect("equal", adjustable="box")
        ar = world.arena
        pad = 0.3
        ax.set_xlim(ar.east[0] - pad, ar.east[1] + pad)
        ax.set_ylim(ar.north[0] - pad, ar.north[1] + pad)
    else:
        ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)


def _legend(ax: Axes, **kwargs: Any) -> None:
    """A legend, if anything on ``ax`` has a label."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, **kwargs)


def _time_axis(ax: Axes, data: FlightData, label: bool = True) -> None:
    """The shared time axis: the flight's whole span, named by its time base."""
    if label:
        ax.set_xlabel(data.time_label)
    if data.t_range is not None:
        lo, hi = data.t_range
        pad = max(0.01 * (hi - lo), 0.5)
        ax.set_xlim(lo - pad, hi + pad)


def _no_data(ax: Axes, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="dimgray")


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
    if not any(len(s) for s in data.trajectories.values()):
        _no_data(ax, "no position in the log")
    _finish_top(ax, data.world)
    ax.set_title(f"{data.title}: top view (o start, \u25a0 end)")
    _legend(ax, loc="upper right", fontsize=8)
    return _save(fig, path)


def plot_distances(data: FlightData, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(9, 4.5))
    series = list(data.distances.items())
    same_grid = len({len(s.t) for _, s in series}) == 1
    if len(series) <= MAX_PAIR_LINES or not same_grid:
        for label, s in series:
            ax.plot(s.t, s.v, lw=1, label=label)
    else:
        # A large swarm has hundreds of pairs: show the closest pair and the spread instead.
        t = series[0][1].t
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
    if not series:
        _no_data(ax, "fewer than two vehicles with positions")
    _time_axis(ax, data)
    ax.set_ylabel("distance between vehicles (m)")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.set_title(f"{data.title}: inter-agent distances")
    _legend(ax, loc="upper right", fontsize=8, ncol=2)
    return _save(fig, path)


def event_marks(
    events: list[tuple[float, str, str, str]], span: float
) -> list[tuple[float, str, str]]:
    """(time, kind, label) marks: events of one kind closer than 1% of ``span`` share a mark.

    "alpha: armed", "bravo: armed" at one moment become "armed: alpha, bravo", so a swarm's
    simultaneous notes do not print over each other.
    """
    gap = max(0.01 * span, 0.05)
    groups: list[tuple[float, float, str, list[tuple[str, str]]]] = []  # t0, t_last, kind, texts
    for t, who, text, kind in sorted(events, key=lambda e: e[0]):
        same = [g for g in groups if g[2] == kind and t - g[1] <= gap]
        if same:
            g = same[-1]
            groups[groups.index(g)] = (g[0], t, kind, [*g[3], (who, text)])
        else:
            groups.append((t, t, kind, [(who, text)]))
    marks = []
    for t0, _, kind, texts in groups:
        by_rest: dict[str, list[str]] = {}
        for who, text in texts:
            name, sep, rest = text.partition(": ")
            if who in ("gcs", "controller") and sep and " " not in name:
                by_rest.setdefault(rest, []).append(name)
            else:
                by_rest.setdefault(text if who in ("gcs", "controller") else f"{who}: {text}", [])
        parts = [
            f"{rest}: {', '.join(names)}" if names else rest for rest, names in by_rest.items()
        ]
        marks.append((t0, kind, "\n".join(parts)))
    return marks


def plot_timeline(data: FlightData, path: Path) -> Path | None:
    if data.state is None or data.action is None:
        return None
    fig, axes = plt.subplots(
        4, 1, figsize=(9, 8), sharex=True, gridspec_kw={"height_ratios": [1.3, 1, 1, 1]}
    )
    ev_ax, st_ax, ac_ax, gain_ax = axes
    t = data.state.t
    st_ax.step(t, data.state.v + 1, where="post", color="tab:blue")
    st_ax.set_ylabel("state (S#)")
    ac_ax.step(t, data.action.v + 1, where="post", color="tab:orange")
    ac_ax.set_ylabel("action (A#)")
    for ax in (st_ax, ac_ax):
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    if data.gains is not None:
        gain_ax.plot(t, data.gains.v[:, 0], label="k_coh")
        gain_ax.plot(t, data.gains.v[:, 1], label="k_rep")
        _legend(gain_ax, fontsize=8, loc="upper right")
    gain_ax.set_ylabel("gain (1/s)")
    _time_axis(gain_ax, data)
    ev_ax.set_yticks([])
    ev_ax.set_ylim(0, 1)
    ev_ax.set_ylabel("events")
    span = data.t_range[1] - data.t_range[0] if data.t_range is not None else 1.0
    marks = event_marks(data.events, span)
    free_from = float("-inf")  # labels left of this would print over the previous one
    unlabelled = 0
    for ev_t, kind, label in marks:
        colour = STYLE.get(kind, STYLE["phase"])[0]
        for ax in axes:
            ax.axvline(ev_t, color=colour, alpha=0.7, lw=1.0)
        lines = label.splitlines()
        if ev_t < free_from:
            unlabelled += 1
            continue
        free_from = ev_t + LABEL_WIDTH * span * min(len(lines), 5)
        shown = [ln if len(ln) <= 44 else ln[:43] + "\u2026" for ln in lines[:4]]
        if len(lines) > 4:
            shown.append(f"+{len(lines) - 4} more")
        ev_ax.text(
            ev_t,
            0.03,
            "\n".join(shown),
            fontsize=6,
            rotation=90,
            va="bottom",
            ha="right",
            color=colour,
            clip_on=True,
        )
    if not marks:
        _no_data(ev_ax, "no event recorded")
    if unlabelled:
        fig.text(
            0.01,
            0.005,
            f"{unlabelled} marks too close together to label (all are in the text output)",
            fontsize=7,
            ha="left",
            va="bottom",
            color="dimgray",
        )
    for ax in axes[1:]:
        ax.grid(True, alpha=0.3)
    kinds = {kind for _, kind, _ in marks}
    if kinds:
        handles = [
            Line2D([], [], color=colour, lw=1.5, label=text)
            for kind, (colour, text) in STYLE.items()
            if kind in kinds
        ]
        fig.legend(
            handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False
        )
    ev_ax.set_title(f"{data.title}: events, state / action, gains")
    return _save(fig, path, bottom=0.03 if kinds or unlabelled else 0.0)


def plot_speed_battery(data: FlightData, path: Path) -> Path:
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for name, s in data.speeds.items():
        axes[0].plot(s.t, s.v, lw=1, label=name)
    axes[0].set_ylabel("speed (m/s)")
    twin = axes[1].twinx()
    for name, s in data.battery_v.items():
        (line,) = axes[1].plot(s.t, s.v, lw=1, label=f"{name} V")
        pct = data.battery_pct.get(name)
        if pct is not None and len(pct):
            twin.plot(pct.t, pct.v, lw=1, ls=":", color=line.get_color(), label=f"{name} %")
    axes[1].set_ylabel("battery (V, solid)")
    twin.set_ylabel("remaining (%, dotted)")
    _time_axis(axes[1], data)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    if data.speeds and len(data.speeds) <= MAX_PAIR_LINES:  # a swarm's legend would hide the plot
        _legend(axes[0], fontsize=8, loc="upper right")
    if not data.speeds:
        _no_data(axes[0], "no velocity in the log")
    if not data.battery_v:
        _no_data(axes[1], "no battery telemetry in the log")
    axes[0].set_title(f"{data.title}: speed and battery per vehicle")
    return _save(fig, path)


def _save(fig: plt.Figure, path: Path, bottom: float = 0.0) -> Path:
    """Lay out (leaving ``bottom`` of the height for a figure legend) and write ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout(rect=(0, bottom, 1, 1))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path
