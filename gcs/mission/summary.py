"""The end-of-flight summary an operator reads in the terminal."""

from __future__ import annotations

from rich.console import Console
from rich.table import Table

from gcs.mission.runner import FlightReport


def print_summary(report: FlightReport, console: Console | None = None) -> None:
    console = console or Console()
    verdict = "[green]OK[/green]" if report.ok else "[red]NOT OK[/red]"
    console.print(f"\n[bold]{report.mission}[/bold]: {report.outcome} {verdict}")
    if report.error:
        console.print(f"[red]{report.error}[/red]")
    table = Table(title="vehicles", show_lines=False)
    for col in (
        "vehicle",
        "failsafe",
        "mode",
        "armed",
        "landed",
        "battery",
        "position NED",
        "loss",
    ):
        table.add_column(col)
    for name, v in report.vehicles.items():
        pos = v.get("position")
        table.add_row(
            name,
            str(v.get("status")),
            str(v.get("mode")),
            "yes" if v.get("armed") else "no",
            "yes" if v.get("landed") else "[red]no[/red]",
            "-" if v.get("battery_pct") is None else f"{v['battery_pct']:.0f}%",
            "-" if pos is None else " ".join(f"{x:+.2f}" for x in pos),
            f"{v.get('link_loss_pct', 0):.1f}%",
        )
    if report.vehicles:
        console.print(table)
    if report.loop is not None and report.loop.ticks:
        lp = report.loop
        console.print(
            f"control loop: {lp.ticks} ticks at {lp.rate_hz:.1f} Hz, pose-to-setpoint latency "
            f"median {lp.latency_median_ms:.2f} ms, p99 {lp.latency_p99_ms:.2f} ms, "
            f"{lp.overruns} late ticks"
        )
    if report.failsafes:
        console.print("failsafes and safety events:")
        for f in report.failsafes:
            console.print(f"  - {f}")
    console.print(f"flight time {report.flight_time_s:.1f} s; log: {report.folder}")
