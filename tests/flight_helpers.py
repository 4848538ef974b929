"""Helpers for end-to-end flights against the simulator: mission variants on fresh ports."""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1] / "mission_configs" / "missions"
# Each test gets its own block of ports so that sockets of one flight never meet another's.
_blocks = itertools.count(
    int(os.environ.get("GCS_TEST_PORT_BASE", "23000")) + os.getpid() % 50 * 200, 40
)


def mission_variant(
    tmp_path: Path,
    base: str = "indoor-px4.yaml",
    mutate: Callable[[dict[str, Any]], None] | None = None,
    rate_hz: float = 25.0,
) -> Path:
    """A copy of ``base`` in ``tmp_path`` on unused ports, at ``rate_hz``, then ``mutate``d."""
    # through JSON so that YAML anchors (shared sim sections) become independent copies
    data = json.loads(json.dumps(yaml.safe_load((ROOT / base).read_text())))
    port = next(_blocks)
    for i, v in enumerate(data["vehicles"].values()):
        scheme, host, _ = v["link"].split(":")
        v["link"] = f"{scheme}:{host}:{port + 10 * i if scheme == 'tcp' else port + i}"
        v.setdefault("sim", {})["local_port"] = port + 20 + i
    data["flight"]["rate_hz"] = rate_hz
    data["qtable"] = str((ROOT.parent / "qtables" / "trained-indoor-3.yaml").resolve())
    if mutate is not None:
        mutate(data)
    out = tmp_path / f"{data['name']}.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out
