"""Where the real-firmware recordings are (``<clone>/../shared/golden``) and how tests read them.

Every test that uses them skips, with the path in its reason, on a clone without the shared
folder beside it.
"""

from __future__ import annotations

from pathlib import Path

import pytest

GOLDEN = Path(__file__).resolve().parents[1].parent / "shared" / "golden"
FOLDERS = {"px4": "px4-1.16.0-sih", "ardupilot": "ardupilot-copter-4.7.0-dev-sitl"}

needs_golden = pytest.mark.skipif(
    not GOLDEN.is_dir(),
    reason=f"the real-firmware recordings are not here ({GOLDEN}: the shared folder beside "
    "the clone)",
)


def recording(firmware: str, name: str) -> Path:
    """The path of one recording; skips the test when that file is missing."""
    path = GOLDEN / FOLDERS[firmware] / name
    if not path.is_file():
        pytest.skip(f"recording {path} is missing")
    return path
