"""The live status view while flying: one row per vehicle, the loop's rate and latency.

It fits the terminal: at 100 columns or more each vehicle is one line; narrower, the position
and the setpoint stack in one column (two lines per vehicle) so nothing wraps mid-number.
"""

from __future__ import annotations

import asyncio
from collections.abc import Iterable
from typing import TYPE_CHECKING

from rich import box
from rich.console import Console
from rich.live import Live
from rich.table import Table

from gcs.mission.activity import activity

if TYPE_CHECKING:
    from gcs.mission.runner import MissionRunner

REFRESH_HZ = 4.0
WIDE_COLUMNS = 100


def _triple(values: Iterable[float]) -> str:
    return "[" + ", ".join(f"{x:+.2f}" for x in values) + "]"


def status_table(r: MissionRunner, width: int = WIDE_COLUMNS) -> Table:
    """The view for a terminal ``width`` columns wide (stacked below ``WIDE_COLUMNS``)."""
    now = r.clock.now()
    lp = r.stats
    lat = list(lp.latencies)[-200:]
    lat_ms = 1e3 * sorted(lat)[len(lat) // 2] if lat else float("nan")
    title = (
        f"{r.mission.name} - {r.phase} - t={now:.1f} s - loop {lp.rate(window=2.0):.0f} Hz, "
        f"latency {lat_ms:.2f} ms"
    )
    wide = width >= WIDE_COLUMNS
    t = Table(title=title, box=box.SIMPLE_HEAD, pad_edge=False, show_edge=False)
    t.add_column("vehicle", no_wrap=True)
    t.add_column("state", no_wrap=True)
    t.add_column("mode", no_wrap=True, overflow="ellipsis", max_width=14)
    t.add_column("batt", justify="right", no_wrap=True)
    if wide:
        t.add_column("position NED m", no_wrap=True)
        t.add_column("setpoint m/s", no_wrap=True)
    else:
        t.add_column("pos m / set m/s", no_wrap=True)
    t.add_column("link", no_wrap=True)
    for name in r.names:
        veh = r.vehicle(name)
        st = veh.state
        pos = r.frames.position(name, st)  # in the mission frame
        sp = r.loop.setpoint(name)  # None: it gets none
        state = activity(st, r.monitor.status[name], heard=veh.connected)
        battery = (
            "-"
            if st.battery is None or st.battery.remaining_pct is None
            else f"{st.battery.remaining_pct:.0f}%"
        )
        pos_s = "-" if pos is None else _triple(pos)
        sp_s = "-" if sp is None else _triple(sp)
        age = st.stats.age(now)
        link = "never" if age == float("inf") else f"{age:.1f} s {st.stats.loss_pct:.0f}%"
        cells = [pos_s, sp_s] if wide else [f"{pos_s}\n{sp_s}"]
        t.add_row(name, state, st.mode if veh.connected else "-", battery, *cells, link)
    t.caption = dropped_caption(r)
    return t


def dropped_caption(r: MissionRunner) -> str | None:
    """What the links dropped so far, busiest source first (None when nothing was)."""
    if r.manager is None:
        return None
    rows = r.manager.drop_report()
    signing = sum(ln.unsigned_rejected + ln.bad_signatures for ln in r.manager.links.values())
    if not rows and not signing:
        return None
    parts = [f"{row['text']}" for row in rows[:3]]
    if len(rows) > 3:
        parts.append(f"{len(rows) - 3} more sources")
    if signing:
        parts.append(f"{signing} unsigned or badly signed packets")
    return "dropped: " + "; ".join(parts)


async def live_status(runner: MissionRunner) -> None:
    """Redraw the table at ``REFRESH_HZ`` wall-clock Hz until cancelled."""
    console = Console()
    with Live(
        status_table(runner, console.width),
        console=console,
        refresh_per_second=REFRESH_HZ,
        transient=False,
    ) as live:
        while True:
            await asyncio.sleep(1.0 / REFRESH_HZ)
            live.update(status_table(runner, console.width))
