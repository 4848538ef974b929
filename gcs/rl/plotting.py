"""Figures of a simulated run: the top view (like the paper's Figure 4) and a GIF animation.

The top view puts north to the right along the corridor and east downwards, as seen from above.
It shows the arena, the obstacles at flight altitude, the leader's path, every agent's trajectory
and snapshots of the swarm, each with its formation circle (radius of gyration about the centroid)
so that expansion and contraction read at a glance. A strip below shows the state timeline and
the chosen repulsion/cohesion ratio. Rendering uses the Agg backend (no display needed).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Rectangle

from gcs.rl.env import Decision, SwarmEnv
from gcs.rl.states import STATE_LABELS, STATE_NAMES

STATE_COLOURS = ("#4daf4a", "#e41a1c", "#ff7f00", "#377eb8", "#984ea3")


def radius_of_gyration(positions: np.ndarray) -> float:
    p = np.asarray(positions, dtype=float)[:, :2]
    return float(np.sqrt(np.mean(np.sum((p - p.mean(axis=0)) ** 2, axis=1))))


def _world(ax: Axes, env: SwarmEnv) -> None:
    g = env.geometry
    ax.add_patch(
        Rectangle((g.lo[0], g.lo[1]), *(g.hi - g.lo), fill=False, lw=2.0, ec="black", label="walls")
    )
    for k, (n, e, r) in enumerate(g.discs):
        ax.add_patch(Circle((n, e), r, fc="0.55", ec="0.25", label="obstacles" if k == 0 else None))
    wps = env.waypoints
    ax.plot(wps[:, 0], wps[:, 1], "k--", lw=1.0, label="leader path")
    ax.set_xlim(g.lo[0] - 1, g.hi[0] + 1)
    ax.set_ylim(g.hi[1] + 1, g.lo[1] - 1)  # east points down when north points right
    ax.set_aspect("equal")
    ax.set_xlabel("north (m)")
    ax.set_ylabel("east (m)")


def _snapshot_indices(n_frames: int, count: int) -> list[int]:
    return sorted({round(float(x)) for x in np.linspace(0, n_frames - 1, count)})


def _decision_at(timeline: list[Decision], t: float) -> Decision | None:
    current = None
    for d in timeline:
        if d.t <= t + 1e-9:
            current = d
    return current


def top_view(env: SwarmEnv, path: str | Path, title: str, snapshots: int = 7) -> Path:
    """Write the top-view PNG of a recorded run (``SwarmEnv(record=True)``) to ``path``."""
    tr = env.trace
    if not tr.positions:
        raise ValueError("env: the run was not recorded (use SwarmEnv(record=True))")
    pos = np.stack(tr.positions)
    times = np.array(tr.times)
    leader = np.stack(tr.leader)
    g = env.geometry
    aspect = float(g.hi[1] - g.lo[1] + 2.0) / float(g.hi[0] - g.lo[0] + 2.0)
    fig_w = 13.0
    top_h = max(2.5, fig_w * aspect)
    if top_h > 7.0:  # a room rather than a corridor: keep the figure on one screen
        top_h = 7.0
        fig_w = max(8.0, top_h / aspect)
    fig, (ax, ax_t) = plt.subplots(
        2, 1, figsize=(fig_w, top_h + 2.6), gridspec_kw={"height_ratios": [top_h, 2.0]}
    )
    _world(ax, env)
    for i in range(pos.shape[1]):
        ax.plot(pos[:, i, 0], pos[:, i, 1], lw=0.5, color="tab:blue", alpha=0.35)
    ax.plot(leader[:, 0], leader[:, 1], color="black", lw=1.2, alpha=0.6, label="virtual leader")
    cmap = plt.get_cmap("viridis")
    # Fewer snapshots when the swarm travels only a few of its own sizes, so labels do not pile up.
    travel = float(np.sum(np.linalg.norm(np.diff(leader[:, :2], axis=0), axis=1)))
    size = float(np.mean([radius_of_gyration(p) for p in pos[:: max(1, len(pos) // 20)]]))
    count = int(np.clip(travel / max(3.0 * size, 1e-6), 3, snapshots))
    idx = _snapshot_indices(len(times), count)
    radii = [radius_of_gyration(pos[k]) for k in idx]
    for j, k in enumerate(idx):
        colour = cmap(j / max(len(idx) - 1, 1))
        c = pos[k, :, :2].mean(axis=0)
        ax.scatter(
            pos[k, :, 0], pos[k, :, 1], s=14, color=colour, edgecolor="black", lw=0.3, zorder=4
        )
        ax.add_patch(Circle(tuple(c), radii[j], fill=False, ls=":", lw=1.2, ec=colour, zorder=3))
        d = _decision_at(env.timeline, float(times[k]))
        trend = ""
        if j > 0:
            trend = " expand" if radii[j] > radii[j - 1] * 1.05 else ""
            trend = " contract" if radii[j] < radii[j - 1] / 1.05 else trend
        label = f"t={times[k]:.0f}s"
        if d is not None:
            label += f"\n{STATE_LABELS[d.state]}" + (f"/A{d.action + 1}" if d.action >= 0 else "")
        label += f"\nRg {radii[j]:.1f} m{trend}"
        above = j % 2 == 0  # alternate above and below the formation circle
        ax.annotate(
            label,
            (c[0], c[1] - radii[j] if above else c[1] + radii[j]),
            textcoords="offset points",
            xytext=(0, 4 if above else -4),
            ha="center",
            va="bottom" if above else "top",
            fontsize=7,
            color="black",
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": colour, "alpha": 0.85},
            zorder=5,
        )
    # Above the map, so it never hides a snapshot label.
    ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=7, ncol=4, framealpha=0.9)
    fig.suptitle(title, fontsize=10)
    _timeline(ax_t, env.timeline, float(times[-1]))
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _timeline(ax: Axes, timeline: list[Decision], t_end: float) -> None:
    for k, d in enumerate(timeline):
        t1 = timeline[k + 1].t if k + 1 < len(timeline) else t_end
        ax.axvspan(d.t, t1, ymin=0, ymax=1, color=STATE_COLOURS[d.state], alpha=0.25, lw=0)
    ts = [d.t for d in timeline] + [t_end]
    ratio = [np.log10(d.k_rep / d.k_coh) for d in timeline]
    ax.step(ts, [*ratio, ratio[-1]] if ratio else [0, 0], where="post", color="black", lw=1.2)
    ax.axhline(0.0, color="0.5", lw=0.6)
    fails = [d.t for d in timeline if d.reward < 0]
    ax.plot(fails, np.full(len(fails), 1.85), "x", color="red", ms=4, label="reward -1")
    ax.set_ylim(-2.0, 2.0)
    ax.set_xlim(0, t_end)
    ax.set_yticks([-1.5, -1, 0, 1, 1.5])
    ax.set_yticklabels(["coh 30x", "coh 10x", "equal", "rep 10x", "rep 30x"], fontsize=7)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("gain ratio", fontsize=8)
    handles = [
        Rectangle((0, 0), 1, 1, color=c, alpha=0.4, label=f"{lab} {nm}")
        for lab, nm, c in zip(STATE_LABELS, STATE_NAMES, STATE_COLOURS, strict=True)
    ]
    ax.legend(
        handles=[*handles, *ax.get_legend_handles_labels()[0]],
        loc="lower left",
        fontsize=7,
        ncol=6,
        framealpha=0.9,
    )


def animate(env: SwarmEnv, path: str | Path, title: str, max_frames: int = 100) -> Path:
    """Write a GIF of a recorded run, at most ``max_frames`` frames (10 per second)."""
    tr = env.trace
    if not tr.positions:
        raise ValueError("env: the run was not recorded (use SwarmEnv(record=True))")
    pos = np.stack(tr.positions)
    leader = np.stack(tr.leader)
    times = np.array(tr.times)
    step = max(1, int(np.ceil(len(times) / max_frames)))
    frames = list(range(0, len(times), step))
    g = env.geometry
    aspect = float((g.hi[1] - g.lo[1]) / (g.hi[0] - g.lo[0]))
    fig, ax = plt.subplots(figsize=(10, max(2.5, 10 * aspect + 0.8)))
    _world(ax, env)
    dots = ax.scatter(pos[0, :, 0], pos[0, :, 1], s=12, color="tab:blue", zorder=4)
    (lead,) = ax.plot([leader[0, 0]], [leader[0, 1]], "k*", ms=10, zorder=5)
    text = ax.set_title(title, fontsize=9)

    def update(k: int) -> tuple[Artist, ...]:
        dots.set_offsets(pos[k, :, :2])
        lead.set_data([leader[k, 0]], [leader[k, 1]])
        d = _decision_at(env.timeline, float(times[k]))
        state = f" {STATE_LABELS[d.state]} {STATE_NAMES[d.state]}" if d is not None else ""
        text.set_text(f"{title}  t={times[k]:.1f}s{state}")
        return dots, lead, text

    anim = FuncAnimation(fig, update, frames=frames, blit=False)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    anim.save(out, writer=PillowWriter(fps=10), dpi=72)
    plt.close(fig)
    return out
