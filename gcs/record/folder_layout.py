"""What a flight folder holds, by name, and how its summary reads: shared by the writer and replay.

The writer (``gcs.record.flight_folder``) fills a folder; replay (``gcs.record.replay``) reads
one. Both take the file names and the summary's text form from here, so that reading a folder
does not import the code that writes one (which computes its summary through replay).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

TLOG_NAME = "mavlink.tlog"
CONTROLLER_LOG_NAME = "controller.log"
MISSION_NAME = "mission.yaml"
QTABLE_NAME = "qtable.yaml"
DQN_NAME = "dqn.json"
EVENTS_NAME = "events.log"
SUMMARY_JSON = "summary.json"
SUMMARY_TXT = "summary.txt"


def format_summary(summary: Mapping[str, Any], indent: int = 0) -> str:
    """Indented ``key: value`` lines for a (nested) summary mapping."""
    lines: list[str] = []
    pad = "  " * indent
    for k, v in summary.items():
        if isinstance(v, Mapping):
            lines.append(f"{pad}{k}:")
            lines.append(format_summary(v, indent + 1).rstrip("\n"))
        elif isinstance(v, list | tuple) and v and isinstance(v[0], Mapping):
            lines.append(f"{pad}{k}:")
            for item in v:
                lines.append(f"{pad}  - " + ", ".join(f"{ik}={iv}" for ik, iv in item.items()))
        else:
            lines.append(f"{pad}{k}: {v}")
    return "\n".join(lines) + "\n"
