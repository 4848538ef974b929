"""The mocap: section: defaults, validation errors that name the YAML key, mock source."""

from __future__ import annotations

import asyncio
import math
from pathlib import Path

import numpy as np
import pytest

from gcs.config.mocap import MocapConfig, load_mocap_file
from gcs.mocap.source import MocapPoseSource, make_pose_source
from gcs.pose.mock import MockPoseSource
from spacetime.clock import ScaledClock
from spacetime.loader import ConfigError


def write(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "mocap.yaml"
    p.write_text("fileversion: 1\nmocap:\n" + body, encoding="utf-8")
    return p


def test_minimal_file_gets_per_system_defaults(tmp_path: Path) -> None:
    cfg = load_mocap_file(write(tmp_path, "  system: qualisys\n  bodies: {alpha: cf1}\n"))
    assert cfg.server_port == 22223
    assert (cfg.up_axis, cfg.forward_axis, cfg.forward) == ("z", "x", "odometry")
    assert 30 <= cfg.rate_hz <= 50
    opti = MocapConfig(system="optitrack", bodies={"a": "b"}, up_axis="y")
    assert opti.server_port == 1510


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ("  system: qualisys\n  bodies: {alpha: cf1, bravo: cf1}\n", "mocap.bodies"),
        ("  system: qualisys\n  bodies: {alpha: cf1}\n  rate_hz: 200\n", "mocap.rate_hz"),
        ("  system: qualisys\n  bodies: {alpha: cf1}\n  forward_axis: -z\n", "forward_axis"),
        ("  system: qualisys\n  bodies: {alpha: cf1}\n  up_axs: y\n", "mocap.up_axs: unknown key"),
        ("  system: motive\n  bodies: {alpha: cf1}\n", "mocap.system"),
        ("  system: mock\n  bodies: {alpha: cf1}\n", "no pose given"),
        (
            "  system: vicon\n  bodies: {alpha: cf1}\n  origin: {lat: 95, lon: 0, alt: 0}\n",
            "mocap.origin.lat",
        ),
    ],
)
def test_bad_files_name_the_problem(tmp_path: Path, body: str, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle.replace(".", r"\.")):
        load_mocap_file(write(tmp_path, body))


def test_check_vehicles_names_the_missing_one() -> None:
    cfg = MocapConfig(system="qualisys", bodies={"alpha": "cf1", "delta": "cf4"})
    cfg.check_vehicles(["alpha", "delta"])
    with pytest.raises(ConfigError, match=r"mocap\.bodies\.delta"):
        cfg.check_vehicles(["alpha", "bravo"])


def test_make_pose_source_picks_the_backend() -> None:
    clock = ScaledClock(10.0)
    real = make_pose_source(MocapConfig(system="qualisys", bodies={"a": "b"}), clock)
    assert isinstance(real, MocapPoseSource)
    cfg = MocapConfig.model_validate(
        {
            "system": "mock",
            "bodies": {"alpha": "cf1"},
            "mock": {"cf1": {"position": [1.0, 2.0, -1.0], "yaw_deg": 90}},
        }
    )
    src = make_pose_source(cfg, clock)
    assert isinstance(src, MockPoseSource)

    async def run() -> None:
        async with src:
            await clock.sleep(0.2)
        s = src.latest("alpha")
        assert s is not None and s.quaternion_wxyz is not None
        np.testing.assert_allclose(s.position_ned, [1.0, 2.0, -1.0])
        assert s.quaternion_wxyz[3] == pytest.approx(math.sin(math.radians(45)))

    asyncio.run(run())
