"""Helpers for end-to-end flights against the simulator: mission variants on fresh ports."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from sitl.testing import free_tcp_port, free_udp_ports

ROOT = Path(__file__).resolve().parents[1] / "mission_configs" / "missions"


def mission_variant(
    tmp_path: Path,
    base: str = "indoor-px4.yaml",
    mutate: Callable[[dict[str, Any]], None] | None = None,
    rate_hz: float = 25.0,
) -> Path:
    """A copy of ``base`` in ``tmp_path`` on unused ports, at ``rate_hz``, then ``mutate``d."""
    # through JSON so that YAML anchors (shared sim sections) become independent copies
    data = json.loads(json.dumps(yaml.safe_load((ROOT / base).read_text())))
    # Ports the OS says are free, never a fixed block: another test run, a real PX4 or
    # ArduPilot SITL or anything else on the machine may hold any given range.
    vehicles = list(data["vehicles"].values())
    udp = iter(free_udp_ports(2 * len(vehicles)))
    for v in vehicles:
        scheme, host, _ = v["link"].split(":")
        v["link"] = f"{scheme}:{host}:{free_tcp_port() if scheme == 'tcp' else next(udp)}"
        v.setdefault("sim", {})["local_port"] = next(udp)
    data["flight"]["rate_hz"] = rate_hz
    data["qtable"] = str((ROOT.parent / "qtables" / "trained-indoor-3.yaml").resolve())
    if mutate is not None:
        mutate(data)
    out = tmp_path / f"{data['name']}.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


def paced_speed(nominal: float, floor: float = 1.5) -> float:
    """``nominal`` scaled down by how busy the machine is (load average per core, at least 1).

    A dry run at x6 needs most of a core; with two CPU hogs beside the suite on two cores it
    gets a third of one, and every pose arrives late. Slowing the simulated time keeps what
    the flight tests check (the runner's logic) independent of the machine's load.
    """
    cores = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except OSError:
        return nominal
    return max(min(nominal, floor), nominal * cores / max(load, cores))


def dry_run_on_a_busy_machine(
    mission: Path, speed: float, options: Any = None, **kwargs: Any
) -> Any:
    """``gcs.mission.dry_run.dry_run`` at ``paced_speed(speed)`` on an ``ElasticClock``: the
    flight tests are about the runner's logic, so neither a busy machine nor a moment in which
    the suite's process gets no CPU may turn into a simulated link outage or a stale pose."""
    from gcs.mission.dry_run import dry_run
    from spacetime.clock import ElasticClock

    paced = paced_speed(speed)
    return dry_run(mission, paced, options, clock=ElasticClock(paced, max_gap_s=0.02), **kwargs)
