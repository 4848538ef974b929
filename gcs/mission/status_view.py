"""The live status view while flying: one row per vehicle, the loop's rate and latency."""

from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING

from rich.live import Live
from rich.table import Table

if TYPE_CHECKING:
    from gcs.mission.runner import MissionRunner

REFRESH_HZ = 4.0


def status_table(r: MissionRunner) -> Table:
    now = r.clock.now()
    lp = r.stats
    lat = list(lp.latencies)[-200:]
    lat_ms = 1e3 * sorted(lat)[len(lat) // 2] if lat else float("nan")
    title = (
        f"{r.mission.name} - {r.phase} - t={now:.1f} s - loop {lp.rate(window=2.0):.0f} Hz, "
        f"latency {lat_ms:.2f} ms"
    )
    t = Table(title=title)
    for col in (
        "vehicle",
        "mode",
        "armed",
        "battery",
        "position NED",
        "setpoint",
        "link",
        "status",
    ):
        t.add_column(col)
    for name in r.names:
        st = r.vehicle(name).state
        pos = st.position
        sp = r.last_sent[name]
        t.add_row(
            name,
            st.mode,
            "yes" if st.armed else "no",
            "-"
            if st.battery is None or st.battery.remaining_pct is None
            else f"{st.battery.remaining_pct:.0f}%",
            "-" if pos is None else "[" + ", ".join(f"{x:+.2f}" for x in pos.position) + "]",
            ("[" + ", ".join(f"{x:+.2f}" for x in sp) + "]") if name in r.streaming else "-",
            f"{st.stats.age(now):.1f} s, {st.stats.loss_pct:.0f}% loss",
            r.monitor.status[name].value,
        )
    return t


async def live_status(runner: MissionRunner) -> None:
    """Redraw the table at ``REFRESH_HZ`` wall-clock Hz until cancelled."""
    with Live(status_table(runner), refresh_per_second=REFRESH_HZ, transient=False) as live:
        while True:
            await asyncio.sleep(1.0 / REFRESH_HZ)
            live.update(status_table(runner))
