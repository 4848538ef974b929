"""``--animate``: a GIF of the top view, vehicles moving with short trails, at a bounded frame count."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from PIL import Image

from gcs.record.flight_data import FlightData
from gcs.record.plots import _finish_top, draw_world


def write_animation(
    data: FlightData, path: Path, max_frames: int = 150, fps: int = 10, trail_s: float = 3.0
) -> Path | None:
    """Write ``path`` (GIF); None when there are no trajectories to animate."""
    tracks = {n: s for n, s in data.trajectories.items() if len(s)}
    if not tracks:
        return None
    if max_frames < 2:
        raise ValueError(f"max_frames: need at least 2, got {max_frames}")
    t_lo = min(float(s.t[0]) for s in tracks.values())
    t_hi = max(float(s.t[-1]) for s in tracks.values())
    times = np.linspace(t_lo, t_hi, max_frames if t_hi > t_lo else 2)
    fig, ax = plt.subplots(figsize=(5, 5))
    draw_world(ax, data.world, data.altitude)
    all_pos = np.vstack([s.v for s in tracks.values()])
    if data.world is None:
        ax.set_xlim(all_pos[:, 1].min() - 1, all_pos[:, 1].max() + 1)
        ax.set_ylim(all_pos[:, 0].min() - 1, all_pos[:, 0].max() + 1)
    _finish_top(ax, data.world, limits_set=data.world is None)
    dots = {n: ax.plot([], [], "o", ms=6, label=n)[0] for n in tracks}
    trails = {n: ax.plot([], [], "-", lw=1, color=dots[n].get_color())[0] for n in tracks}
    leader = (
        ax.plot([], [], "*", color="crimson", ms=10, label="leader")[0]
        if data.leader is not None
        else None
    )
    title = fig.text(0.5, 0.96, "", ha="center", va="top", fontsize=10)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize=7)

    def frame(k: int) -> None:
        now = times[k]
        for n, s in tracks.items():
            j = int(np.searchsorted(s.t, now, side="right"))
            i = int(np.searchsorted(s.t, now - trail_s))
            if j == 0:
                dots[n].set_data([], [])
                trails[n].set_data([], [])
                continue
            dots[n].set_data([s.v[j - 1, 1]], [s.v[j - 1, 0]])
            trails[n].set_data(s.v[i:j, 1], s.v[i:j, 0])
        if leader is not None and data.leader is not None and len(data.leader):
            j = max(1, int(np.searchsorted(data.leader.t, now, side="right")))
            leader.set_data([data.leader.v[j - 1, 1]], [data.leader.v[j - 1, 0]])
        title.set_text(f"{data.title}  {data.time_label.removesuffix(' (s)')} {now:6.1f} s")

    # Blitting: the static figure (walls, obstacles, axes, legend) is drawn once and only the
    # moving artists are redrawn per frame, which makes a frame ~20x cheaper than a full draw.
    moving: list[Artist] = [*dots.values(), *trails.values(), title]
    if leader is not None:
        moving.append(leader)
    for a in moving:
        a.set_animated(True)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)

    def render(k: int) -> Image.Image:
        frame(k)
        canvas.restore_region(background)
        for a in moving:
            fig.draw_artist(a)
        return Image.fromarray(np.asarray(canvas.buffer_rgba())[:, :, :3].copy())

    # One palette for all frames, taken from the last (every trail and marker drawn): building
    # a palette per frame would cost more than drawing it.
    palette = render(len(times) - 1).quantize(colors=96)
    images = [
        render(k).quantize(palette=palette, dither=Image.Dither.NONE) for k in range(len(times))
    ]
    plt.close(fig)
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    return path
