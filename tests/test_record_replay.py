"""Replay: a foreign multi-vehicle tlog and a flight folder give the right metrics and figures."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from gcs.cli import main
from gcs.record import replay as rp_mod
from gcs.record.controller_metrics import ReplayParams
from gcs.record.tlog_metrics import pair_distances
from tests.test_record_helpers import (
    FLIGHT_T0,
    ML,
    encoder,
    heartbeat,
    local_position,
    replay_cli,
    statustext,
    synthetic_flight,
    sys_status,
)

MISSION = Path(__file__).parent.parent / "mission_configs" / "missions" / "indoor-px4.yaml"
T0 = 1_765_000_000.0


def _foreign_tlog(path: Path, drop_every: int = 10) -> tuple[dict[int, np.ndarray], int]:
    """A tlog as another ground station writes it (stamp + msgbuf), 3 vehicles, lossy links.

    Vehicle ``s`` flies a straight line at north = 2 s; every ``drop_every``-th packet of
    vehicle 2 is lost on the way (packed, so its sequence number advances, but not logged).
    Returns each vehicle's logged positions and how many packets of vehicle 2 were dropped.
    """
    vehicles = {s: encoder(s) for s in (11, 12, 13)}
    qgc = encoder(255, 190)
    logged: dict[int, list[np.ndarray]] = {s: [] for s in vehicles}
    out = bytearray()

    def put(t: float, raw: bytes) -> None:
        out.extend(struct.pack(">Q", int(t * 1e6)) + raw)

    k_sent = dropped = 0
    for k in range(100):
        t = T0 + 0.1 * k
        if k % 10 == 0:
            put(t, heartbeat(qgc, gcs=True))
        for s, mav in vehicles.items():
            pos = np.array([2.0 * (s - 11), 0.05 * k, -5.0])
            packets = [local_position(mav, 100 * k, pos, np.array([0, 0.5, 0]))]
            if k % 10 == 0:
                packets += [heartbeat(mav), sys_status(mav, 12000 - k, 80 - k // 10)]
            if s == 13 and k == 50:
                packets.append(statustext(mav, ML.MAV_SEVERITY_CRITICAL, "Failsafe: battery low"))
            for i, raw in enumerate(packets):
                k_sent += 1
                if s == 12 and k_sent % drop_every == 0 and 0 < k < 99:
                    dropped += 1
                    continue
                put(t + 0.001 * i, raw)
                if i == 0:
                    logged[s].append(pos)
    path.write_bytes(bytes(out))
    return {s: np.array(v) for s, v in logged.items()}, dropped


def test_foreign_multi_vehicle_tlog(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    tlog = tmp_path / "qgc.tlog"
    logged, dropped = _foreign_tlog(tlog)
    fl = rp_mod.load_flight(tlog)
    rp = rp_mod.analyse(fl, ReplayParams())
    m = rp_mod.metrics_dict(rp)
    assert set(m["vehicles"]) == {"sys11", "sys12", "sys13"}
    assert m["tlog"]["ground_sources"] == [255]
    for s in (11, 12, 13):
        v = m["vehicles"][f"sys{s}"]
        assert v["messages"]["LOCAL_POSITION_NED"] == len(logged[s])
        assert v["messages"]["HEARTBEAT"] >= 9 and v["messages"]["SYS_STATUS"] >= 9
        assert v["duration_s"] == pytest.approx(9.9, abs=0.02)
    assert m["vehicles"]["sys11"]["lost"] == 0 and m["vehicles"]["sys13"]["lost"] == 0
    v12 = m["vehicles"]["sys12"]
    assert v12["lost"] == dropped > 0
    assert v12["link_loss_pct"] == pytest.approx(
        100 * dropped / (dropped + v12["received"]), abs=0.01
    )
    texts = m["vehicles"]["sys13"]["statustext"]
    assert texts == [
        {
            "t_s": pytest.approx(5.0, abs=0.01),
            "severity": "CRITICAL",
            "text": "Failsafe: battery low",
        }
    ]
    # Vehicles fly 2 m apart in parallel: the closest pair is 11-12 or 12-13 at 2 m.
    assert m["telemetry_min_separation"]["m"] == pytest.approx(2.0, abs=1e-6)

    assert main(["replay", str(tlog), "--animate", "--frames", "12"]) == 0
    out = capsys.readouterr().out
    assert "sys12" in out and "link loss" in out and "Failsafe: battery low" in out
    figs = tmp_path / "qgc-replay"
    for name in ("top_view.png", "distances.png", "speed_battery.png", "top_view.gif"):
        with Image.open(figs / name) as im:
            assert im.size[0] > 300 and im.size[1] > 300
    with Image.open(figs / "top_view.gif") as gif:
        assert getattr(gif, "n_frames", 1) == 12
    assert not (figs / "timeline.png").exists()  # no controller log, no decisions to show
    assert json.loads((figs / "metrics.json").read_text())["vehicles"]["sys13"]["sysid"] == 13


def test_flight_folder_replay(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "20251206T054640Z-indoor-px4"
    folder.mkdir()
    ticks = synthetic_flight(folder, MISSION)
    assert replay_cli(["replay", str(folder), "--hard-min", "0.9"]) == 0
    out = capsys.readouterr().out
    m = json.loads((folder / "replay" / "metrics.json").read_text())
    assert set(m["vehicles"]) == {"alpha", "bravo", "charlie"}
    for v in m["vehicles"].values():
        assert v["setpoint_rate_hz"] == pytest.approx(10.0, rel=0.02)
        assert v["setpoint_to_pose_ms"]["max"] == pytest.approx(3.0, abs=0.2)
        assert v["lost"] == 0
    c = m["controller"]
    pos = np.array([r.positions for r in ticks])
    d = np.linalg.norm(pos[:, :, None] - pos[:, None, :], axis=-1)
    d[:, np.arange(3), np.arange(3)] = np.inf
    assert c["min_separation_m"] == pytest.approx(d.min(), abs=1e-4)
    assert c["collisions"]["too_close"] >= 1  # the formation contracts below 0.9 m
    assert [(s["state"], s["action"]) for s in c["decisions"]] == [("S1", "A9"), ("S3", "A10")]
    # One time base: the flight clock (the first tick is at FLIGHT_T0).
    assert c["events"] == [
        {"t_s": pytest.approx(FLIGHT_T0 + 6.6), "event": "geofence breach: alpha stopped"}
    ]
    assert m["time_base"]["aligned"] and m["time_base"]["label"] == "flight time (s)"
    assert 0 < c["coverage_pct"] < 100
    assert m["thresholds"] == {"d0_m": 1.0, "hard_min_m": 0.9}
    assert "S3 A10" in out and "geofence breach: alpha stopped [safety]" in out
    for name in ("top_view.png", "distances.png", "timeline.png", "speed_battery.png"):
        assert (folder / "replay" / name).stat().st_size > 10_000


def test_obstacle_collision_is_counted_once_per_contact(tmp_path: Path) -> None:
    from gcs.config.mission import load_mission
    from gcs.record.controller_metrics import controller_metrics
    from tests.test_record_helpers import random_tick

    world = load_mission(MISSION).world
    c = world.cylinders()[0]
    rng = np.random.default_rng(0)
    base = random_tick(rng, 0.0, 1)
    ticks = []
    # Fly straight through the first cylinder and out again, then back through it.
    for k, north in enumerate(np.r_[np.linspace(-3.5, 3.5, 71), np.linspace(3.5, -3.5, 71)]):
        ticks.append(
            type(base)(
                **{
                    **base.__dict__,
                    "t": 0.1 * k,
                    "positions": [[north, c.center[1], -1.0]],
                    "active": [True],
                }
            )
        )
    params = ReplayParams()
    m = controller_metrics(ticks, ("solo",), world, params)
    crossed = [
        o
        for o in world.cylinders()
        if abs(o.center[1] - c.center[1]) < o.radius + params.body_radius
    ]
    assert len(crossed) >= 1
    assert m.collisions["obstacle"] == 2 * len(crossed)
    assert m.collisions["wall"] == 0
    assert m.min_separation == float("inf")


def test_pair_distances_do_not_bridge_a_lost_link() -> None:
    t = np.arange(0.0, 10.0, 0.1)
    a = np.column_stack([np.zeros_like(t), t, np.zeros_like(t)])
    b = a + np.array([3.0, 0.0, 0.0])
    keep = (t < 3) | (t > 7)  # b is silent from 3 s to 7 s
    pd = pair_distances({1: (t, a), 2: (t[keep], b[keep])}, rate_hz=10, max_gap_s=1.0)
    gap = (pd.t > 4.01) & (pd.t < 5.99)
    assert np.all(np.isnan(pd.distance[gap, 0]))
    assert np.allclose(pd.distance[~np.isnan(pd.distance[:, 0]), 0], 3.0)


def test_not_a_flight_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert replay_cli(["replay", str(tmp_path / "nope")]) == 2
    assert "no such flight folder or tlog file" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert replay_cli(["replay", str(tmp_path / "empty")]) == 2
    assert "neither mavlink.tlog nor controller.log" in capsys.readouterr().err


def test_replay_of_a_crashed_flight_notes_the_cut(tmp_path: Path) -> None:
    folder = tmp_path / "crashed"
    folder.mkdir()
    ticks = synthetic_flight(folder, MISSION, duration=5.0)
    for name, cut in (("mavlink.tlog", 37), ("controller.log", 101)):
        p = folder / name
        p.write_bytes(p.read_bytes()[:-cut])
    fl = rp_mod.load_flight(folder)
    rp = rp_mod.analyse(fl, ReplayParams())
    m = rp_mod.metrics_dict(rp)
    assert m["controller"]["ticks"] == len(ticks) - 1
    assert m["tlog"]["truncated_bytes"] > 0
    assert any("controller.log: last" in n for n in m["notes"])
    assert any("tlog: last" in n for n in m["notes"])


def _pose_raw(mav: object, boot_ms: int, pos: np.ndarray) -> bytes:
    return local_position(mav, boot_ms, pos, np.zeros(3))


def test_two_vehicles_sharing_a_sysid_are_told_apart_by_their_boot_clocks(tmp_path: Path) -> None:
    """A real vehicle (clock at log rate) and an intruder on the same sysid whose clock runs at a
    tenth of the rate and crosses the real one's mid-log: the intruder's poses are left out."""
    from gcs.record.tlog import TlogWriter

    real, intruder, other = encoder(1), encoder(1), encoder(2)
    path = tmp_path / "dup.tlog"
    with TlogWriter(path) as w:
        for k in range(600):
            t = T0 + 0.05 * k
            w.write(_pose_raw(real, 2_000 + 50 * k, np.array([0.01 * k, 1.0, -1.0])), t)
            w.write(_pose_raw(other, 9_000 + 50 * k, np.array([0.01 * k, 3.0, -1.0])), t + 0.001)
            if k % 3 == 0:  # crosses the real clock at k ~ 460
                w.write(_pose_raw(intruder, 25_000 + 5 * k, np.zeros(3)), t + 0.002)
    rp = rp_mod.analyse(rp_mod.load_flight(path), ReplayParams())
    tr = rp.tlog.sources[1] if rp.tlog else None
    assert tr is not None and len(tr.sources()) == 2
    pose_t, pos, _ = tr.poses()
    assert len(pose_t) == 600 and np.all(pos[:, 1] == 1.0)  # every real pose, no intruder pose
    m = rp_mod.metrics_dict(rp)
    assert m["vehicles"]["sys1"]["duplicate_sysid_sources"] == 2
    assert "sys2" in m["vehicles"] and "duplicate_sysid_sources" not in m["vehicles"]["sys2"]
    assert m["telemetry_min_separation"]["m"] == pytest.approx(2.0, abs=1e-6)
    assert any("share this system id" in n for n in m["notes"])


def test_a_reboot_is_one_source(tmp_path: Path) -> None:
    from gcs.record.tlog import TlogWriter

    mav = encoder(4)
    path = tmp_path / "reboot.tlog"
    with TlogWriter(path) as w:
        for k in range(200):
            boot = 60_000 + 100 * k if k < 100 else 100 * (k - 100)  # rebooted at k = 100
            w.write(_pose_raw(mav, boot, np.array([0.0, 0.1 * k, -1.0])), T0 + 0.1 * k)
    rp = rp_mod.analyse(rp_mod.load_flight(path), ReplayParams())
    tr = rp.tlog.sources[4] if rp.tlog else None
    assert tr is not None and len(tr.streams) == 2 and len(tr.sources()) == 1
    assert len(tr.poses()[0]) == 200
    assert "duplicate_sysid_sources" not in rp_mod.metrics_dict(rp)["vehicles"]["sys4"]


def test_a_swarm_replays_with_summarised_pairs(tmp_path: Path) -> None:
    """12 vehicles (66 pairs): the distance figure is written, the closest pair is the minimum."""
    from gcs.record.plots import plot_distances

    n = 12
    folder = tmp_path / "swarm"
    folder.mkdir()
    names = tuple(f"v{i}" for i in range(n))
    sysids = tuple(range(1, n + 1))
    ticks = synthetic_flight(folder, MISSION, names=names, sysids=sysids, duration=1.0)
    rp = rp_mod.analyse(rp_mod.load_flight(folder), ReplayParams())
    assert len(rp.data.distances) == n * (n - 1) // 2
    assert plot_distances(rp.data, folder / "distances.png").stat().st_size > 10_000
    pos = np.array([r.positions for r in ticks])
    d = np.linalg.norm(pos[:, :, None] - pos[:, None, :], axis=-1)
    d[:, np.arange(n), np.arange(n)] = np.inf
    assert rp.controller is not None and rp.controller.min_separation == pytest.approx(d.min())
