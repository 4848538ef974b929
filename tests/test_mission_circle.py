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


def _fit(free: float) -> float:
    fp = FormationParams(
        radius_m=0.5, min_scale=0.6, max_scale=1.4, fit_clearance_m=0.25
    )  # floor 0.3
    return formation_radius(1.0, 1.0, fp, free)


@given(c=st.floats(1e-3, 10), r=st.floats(1e-3, 10), free=st.floats(-1.0, 5.0))
def test_the_circle_fits_the_free_space_and_never_collapses(
    c: float, r: float, free: float
) -> None:
    fp = FormationParams(radius_m=0.5, min_scale=0.6, max_scale=1.4, fit_clearance_m=0.25)
    R = formation_radius(c, r, fp, free)
    assert formation_radius(c, r, fp) + 1e-12 >= R  # the fit only ever contracts
    assert R >= 0.3 - 1e-12  # never below min_scale * radius_m
    # Every slot keeps the margin from the nearest surface whenever the floor allows it.
    assert max(free - 0.25, 0.3) + 1e-12 >= R
    assert formation_radius(c, r, fp, free + 0.1) >= R  # more room never shrinks the circle
    off = FormationParams(radius_m=0.5, min_scale=0.6, max_scale=1.4)
    assert formation_radius(c, r, off, free) == formation_radius(c, r, off)


def test_leader_free_space_is_the_clearance_from_the_nearest_column() -> None:
    from gcs.swarm.formation import leader_free_space
    from gcs.swarm.obstacles import ObstacleSet
    from spacetime.world import World

    world = World.model_validate(
        {
            "arena": {"north": [-10.0, 10.0], "east": [-10.0, 10.0], "ceiling": 5.0},
            "obstacles": [{"kind": "cylinder", "center": [0.0, 1.0], "radius": 0.25, "height": 3}],
            "path": {"waypoints": [[-5.0, 0.0], [5.0, 0.0]], "speed": 1.0},
        }
    )
    obs = ObstacleSet.from_world(world)
    fp = FormationParams(radius_m=0.5, fit_clearance_m=0.25)
    assert leader_free_space(np.array([0.0, 0.0, -1.0]), obs, fp) == pytest.approx(0.75)
    assert (
        leader_free_space(np.array([0.0, 0.0, -1.0]), obs, FormationParams(radius_m=0.5)) == np.inf
    )
    assert _fit(0.75) == pytest.approx(0.5) and _fit(0.45) == pytest.approx(0.3)


def _circle_radii(ticks: list, fp: FormationParams, obstacles: object) -> tuple:
    """Per tick from formed-up until the leader reaches the path's end: the desired radius, the
    measured one (mean distance from the leader), the errors and the leader's north."""
    from gcs.swarm.formation import leader_free_space

    want = np.degrees(slot_angles_rad(3, fp))  # alpha -120, bravo 120 (= -240), charlie 0
    radius_err, angle_err, radii, measured, north = [], [], [], [], []
    start = next(i for i, t in enumerate(ticks) if any("formed up" in e for e in t.events))
    for t in ticks[start:]:
        if t.leader[0] >= 3.0 - 1e-6:
            break
        if not (t.active.all() and np.all(np.isfinite(t.positions))) or t.action < 0:
            continue
        R = formation_radius(t.k_coh, t.k_rep, fp, leader_free_space(t.leader, obstacles, fp))
        d = t.positions[:, :2] - t.leader[:2]
        dist = np.hypot(d[:, 0], d[:, 1])
        radius_err.append(np.abs(dist - R))
        ang = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
        angle_err.append(np.abs((ang - want + 180.0) % 360.0 - 180.0))
        radii.append(R)
        measured.append(float(dist.mean()))
        north.append(float(t.leader[0]))
    return (
        np.array(radius_err),
        np.array(angle_err),
        np.array(radii),
        np.array(measured),
        np.array(north),
    )


@pytest.mark.slow
def test_indoor_circle_mission_holds_the_circle_and_contracts_through_the_gate(
    tmp_path: Path,
) -> None:
    from gcs.config.mission import load_mission
    from gcs.swarm.obstacles import ObstacleSet

    mission = mission_variant(tmp_path, "indoor-circle-px4.yaml")
    opts = RunOptions(
        flight_root=tmp_path / "flights", notify=lambda s: None, install_signals=False
    )
    # x3, not the x6 of the other flights: the circle is the tightest formation flown (0.69 m
    # between slots in the gate, 0.45 m of hard separation), and at x6 the simulator and the
    # loop in one process cannot hold the loop's rate on two cores (ticks up to 0.2 s apart
    # in flight time), which a real loop at its rate never sees.
    result = dry_run(mission, speed=3.0, options=opts)
    assert result.report.outcome == "completed", result.report.error
    assert result.collisions == []
    folder = result.report.folder
    assert folder is not None
    ticks = read_controller_log(folder / "controller.log")
    m = load_mission(mission)
    fp = m.controller_params().formation
    assert fp.fit_clearance_m > 0 and fp.radius_m == 0.55
    # The gate: the two columns the path passes between (north within 0.3 m of the path's line).
    gate = [o for o in m.world.obstacles if abs(o.center[1]) < 1.0 and abs(o.center[0]) < 1.0]
    assert len(gate) == 2
    gate_n = float(np.mean([o.center[0] for o in gate]))
    re, ae, radii, measured, north = _circle_radii(ticks, fp, ObstacleSet.from_world(m.world))
    assert len(radii) > 100
    print(
        f"circle: radius error median {np.median(re):.3f} m, 90th pct {np.percentile(re, 90):.3f} m; "
        f"angle error median {np.median(ae):.1f} deg, 90th pct {np.percentile(ae, 90):.1f} deg; "
        f"desired radius {radii.min():.2f}..{radii.max():.2f} m over {len(radii)} ticks; "
        f"measured radius (median) before the gate {np.median(measured[north < gate_n - 1.5]):.2f} m, "
        f"in it {np.median(measured[np.abs(north - gate_n) < 0.1]):.2f} m, "
        f"after it {np.median(measured[north > gate_n + 1.0]):.2f} m (nominal {fp.radius_m} m)"
    )
    events = "\n".join(result.report.events)
    # Nobody crosses another to reach its slot, nor comes too close in the contracted circle.
    assert "separation below" not in events, events
    assert np.median(re) <= RADIUS_TOL_M and np.percentile(re, 90) <= RADIUS_TOL_90_M
    assert np.median(ae) <= ANGLE_TOL_DEG and np.percentile(ae, 90) <= ANGLE_TOL_90_DEG
    # Contraction: in the gate the measured circle is well below nominal (the columns leave the
    # leader 0.6 m of clearance, so the desired radius is 0.4 m) ...
    in_gate = np.abs(north - gate_n) < 0.1
    assert in_gate.sum() > 5
    assert np.median(measured[in_gate]) < 0.9 * fp.radius_m
    # ... and expansion after it: back above nominal once the gate is a metre behind.
    after = north > gate_n + 1.0
    assert after.sum() > 5 and np.median(measured[after]) > fp.radius_m
    before = north < gate_n - 1.5
    assert before.sum() > 5 and np.median(measured[before]) > fp.radius_m
