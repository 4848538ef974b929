"""The end-of-flight summary an operator reads in the terminal (it fits 80 columns)."""

from __future__ import annotations

from typing import Any

from rich import box
from rich.console import Console
from rich.table import Table

from gcs.mission.runner import FlightReport


def _fmt_position(pos: list[float] | None) -> str:
    return "-" if pos is None else " ".join(f"{x:+.2f}" for x in pos)


def _fmt_pct(value: float | None, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}f}%"


def vehicles_table(vehicles: dict[str, dict[str, Any]]) -> Table:
    """One row per vehicle: what it is doing, its failsafe, mode, battery, where, link loss."""
    table = Table(
        title="vehicles",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        show_edge=False,
        collapse_padding=True,
        title_justify="left",
    )
    table.add_column("vehicle", no_wrap=True)
    table.add_column("state", no_wrap=True)
    table.add_column("failsafe", no_wrap=True)
    table.add_column("mode", overflow="ellipsis", no_wrap=True, max_width=12)
    table.add_column("battery", justify="right", no_wrap=True)
    table.add_column("position NED m", no_wrap=True)
    table.add_column("loss", justify="right", no_wrap=True)
    for name, v in vehicles.items():
        state = str(v.get("state", "-"))
        # Colour only where it means something: a vehicle not safely on the ground at the end.
        style = "" if state in ("landed", "never heard") else "red"
        status = str(v.get("status", "-"))
        table.add_row(
            name,
            f"[{style}]{state}[/{style}]" if style else state,
            status if status in ("ok", "-") else f"[yellow]{status}[/yellow]",
            str(v.get("mode") or "-"),
            _fmt_pct(v.get("battery_pct"), 0),
            _fmt_position(v.get("position")),
            _fmt_pct(v.get("link_loss_pct"), 1),
        )
    return table


def print_summary(report: FlightReport, console: Console | None = None) -> None:
    console = console or Console()
    verdict = "[green]OK[/green]" if report.ok else "[red]NOT OK[/red]"
    console.print(f"\n[bold]{report.mission}[/bold]: {report.outcome} {verdict}")
    if report.error:
        console.print(report.error, style="red", markup=False)
    if report.vehicles:
        console.print(vehicles_table(report.vehicles))
    if report.loop is not None and report.loop.ticks:
        lp = report.loop
        console.print(
            f"control loop: {lp.ticks} ticks at {lp.rate_hz:.1f} Hz, pose-to-setpoint latency "
            f"median {lp.latency_median_ms:.2f} ms, p99 {lp.latency_p99_ms:.2f} ms (the oldest "
            f"answered pose's wait: median {lp.wait_median_ms:.2f} ms, p99 "
            f"{lp.wait_p99_ms:.2f} ms), {lp.overruns} late ticks"
        )
    if report.link_drops or report.signing_drops:
        console.print("dropped at the links (not from a pinned vehicle address, or not signed):")
        for row in report.link_drops:
            console.print(f"  - {row['link']}: {row['text']}")
        for url, n in report.signing_drops.items():
            console.print(
                f"  - {url}: {n['unsigned']} unsigned, {n['bad_signature']} badly signed packets"
            )
    if report.failsafes:
        console.print("failsafes and safety events:")
        for f in report.failsafes:
            console.print(f"  - {f}", markup=False)
    console.print(f"flight time {report.flight_time_s:.1f} s; log: {report.folder}", markup=False)
