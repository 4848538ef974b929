"""The simulator's reference tables: what real firmware said, recorded (``../shared/golden``).

``sitl/reference/build.py`` writes ``px4.json.gz`` and ``ardupilot.json.gz`` from the
recordings; they are committed (package data), so the simulator never needs the recordings at
run time. ``table(firmware)`` is one firmware's whole table (provenance, parameters, telemetry
rates, AUTOPILOT_VERSION, HEARTBEAT states, the command/ACK/STATUSTEXT sequence of a flight);
``params(firmware)`` its parameters as (name, factory value, MAV_PARAM_TYPE). Where the
simulated vehicle must differ from the recording, ``sitl.reference.overrides`` says so, with
the reason, and ``sitl.params`` applies it.
"""

from __future__ import annotations

import functools
import gzip
import json
from importlib import resources
from typing import Any

FIRMWARES = ("px4", "ardupilot")


def number(x: float | int | str) -> float:
    """A table value as a float (the tables write NaN and infinities as "nan", "inf")."""
    return float(x)


@functools.cache
def table(firmware: str) -> dict[str, Any]:
    """The committed reference table of ``firmware`` ("px4" or "ardupilot")."""
    if firmware not in FIRMWARES:
        raise KeyError(f"no reference table for {firmware!r}")
    data = (resources.files(__name__) / f"{firmware}.json.gz").read_bytes()
    result: dict[str, Any] = json.loads(gzip.decompress(data))
    return result


def params(firmware: str) -> tuple[tuple[str, float, int], ...]:
    """Every recorded parameter: (name, factory value, MAV_PARAM_TYPE), sorted by name."""
    return tuple((n, number(v), int(t)) for n, v, t in table(firmware)["params"]["table"])


def telemetry_rates(firmware: str) -> dict[str, float]:
    """Message name -> mean rate (Hz) the vehicle sent unasked while connected."""
    return dict(table(firmware)["telemetry"]["rates_hz"])


def autopilot_version(firmware: str) -> dict[str, Any]:
    """The recorded AUTOPILOT_VERSION fields (``fields``), version and capability flags."""
    return dict(table(firmware)["autopilot_version"])


def heartbeat_states(firmware: str) -> list[dict[str, Any]]:
    """Each distinct HEARTBEAT of the recorded one-vehicle flight, in order of appearance."""
    return list(table(firmware)["heartbeats"]["states"])


def param_list_rate(firmware: str) -> float:
    """PARAM_VALUEs per second the firmware sent answering PARAM_REQUEST_LIST."""
    return float(table(firmware)["params"]["list_rate_per_s"])
