"""Section 5's circular formation: the pure slot geometry, and a dry-run of the shipped
indoor-circle mission with three vehicles holding the circle while it expands and contracts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcs.mission.runner import RunOptions
from gcs.record.controller_log import read_controller_log
from gcs.swarm.formation import circle_slots, formation_radius, slot_angles_rad
from gcs.swarm.params import FormationParams
from tests.flight_helpers import dry_run_on_a_busy_machine as dry_run
from tests.flight_helpers import mission_variant

# Stated tolerance of the circle in the dry run (docs/swarm.md, "Circular formation"), over the
# flight from the leader's start to the end of its path; the tail beyond the 90th percentile is
# a drone bending round a column.
RADIUS_TOL_M = 0.15  # median distance error from the desired radius
RADIUS_TOL_90_M = 0.25  # 90th percentile
ANGLE_TOL_DEG = 15.0  # median angle error from the slots' angles
ANGLE_TOL_90_DEG = 35.0  # 90th percentile


@given(
    n=st.integers(1, 12),
    radius=st.floats(0.1, 10.0),
    phase=st.floats(-360, 360),
    westward=st.booleans(),
    lead=st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(-5, 0)),
)
def test_slots_sit_at_the_desired_distance_and_angles(
    n: int, radius: float, phase: float, westward: bool, lead: tuple[float, float, float]
) -> None:
    fp = FormationParams(radius_m=1.0, phase_deg=phase, westward=westward)
    leader = np.array(lead)
    s = circle_slots(leader, n, radius, fp)
    d = s - leader
    np.testing.assert_allclose(np.hypot(d[:, 0], d[:, 1]), radius, rtol=1e-9)
    assert np.allclose(d[:, 2], 0.0)
    if n > 1:
        gaps = np.linalg.norm(np.roll(s, -1, axis=0) - s, axis=1)
        np.testing.assert_allclose(gaps, 2 * radius * np.sin(np.pi / n), rtol=1e-6, atol=1e-9)
        ang = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
        step = -360.0 / n if westward else 360.0 / n
        err = (ang - phase - step * np.arange(n) + 180.0) % 360.0 - 180.0
        np.testing.assert_allclose(err, 0.0, atol=1e-6)


@given(c=st.floats(1e-3, 10), r=st.floats(1e-3, 10))
def test_radius_grows_with_repulsion_and_stays_within_its_limits(c: float, r: float) -> None:
    fp = FormationParams(radius_m=2.0, min_scale=0.5, max_scale=1.5)
    R = formation_radius(c, r, fp)
    assert 1.0 - 1e-9 <= R <= 3.0 + 1e-9
    assert formation_radius(c, r * 2, fp) >= R  # more repulsion never shrinks the circle
    assert formation_radius(1.0, 1.0, fp) == pytest.approx(2.0)


def test_bad_formation_values_are_refused() -> None:
    with pytest.raises(ValueError, match="min_scale"):
        FormationParams(radius_m=1.0, min_scale=1.5)
    with pytest.raises(ValueError, match="radius_m"):
        FormationParams(radius_m=-1.0)


@pytest.mark.slow
def test_indoor_circle_mission_holds_the_circle_and_breathes(tmp_path: Path) -> None:
    mission = mission_variant(tmp_path, "indoor-circle-px4.yaml")
    opts = RunOptions(
        flight_root=tmp_path / "flights", notify=lambda s: None, install_signals=False
    )
    result = dry_run(mission, speed=6.0, options=opts)
    assert result.report.outcome == "completed", result.report.error
    assert result.collisions == []
    events = "\n".join(result.report.events)
    assert "separation below" not in events, events  # nobody crosses another to reach its slot
    folder = result.report.folder
    assert folder is not None
    ticks = read_controller_log(folder / "controller.log")
    fp = FormationParams(
        radius_m=0.5, gain_per_s=3.0, phase_deg=-120.0, westward=True, min_scale=0.6, max_scale=1.4
    )
    want = np.degrees(slot_angles_rad(3, fp))  # alpha -120, bravo 120 (= -240), charlie 0
    radius_err, angle_err, radii = [], [], []
    # From the leader's start along the path (formed up) until it reaches the last waypoint.
    start = next(i for i, t in enumerate(ticks) if any("formed up" in e for e in t.events))
    for t in ticks[start:]:
        if t.leader[0] >= 3.0 - 1e-6:
            break
        if not (t.active.all() and np.all(np.isfinite(t.positions))) or t.action < 0:
            continue
        R = formation_radius(t.k_coh, t.k_rep, fp)
        d = t.positions[:, :2] - t.leader[:2]
        radius_err.append(np.abs(np.hypot(d[:, 0], d[:, 1]) - R))
        ang = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
        angle_err.append(np.abs((ang - want + 180.0) % 360.0 - 180.0))
        radii.append(R)
    assert len(radii) > 100
    re, ae = np.array(radius_err), np.array(angle_err)
    print(
        f"circle: radius error median {np.median(re):.3f} m, 90th pct {np.percentile(re, 90):.3f} m; "
        f"angle error median {np.median(ae):.1f} deg, 90th pct {np.percentile(ae, 90):.1f} deg; "
        f"desired radius {min(radii):.2f}..{max(radii):.2f} m over {len(radii)} ticks"
    )
    assert np.median(re) <= RADIUS_TOL_M and np.percentile(re, 90) <= RADIUS_TOL_90_M
    assert np.median(ae) <= ANGLE_TOL_DEG and np.percentile(ae, 90) <= ANGLE_TOL_90_DEG
    # The learned gains widened and narrowed the circle as the situation changed.
    steps = np.diff(radii)
    assert np.any(steps > 0.01) and np.any(steps < -0.01)
