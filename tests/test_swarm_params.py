"""Parameter dataclasses: frozen, and out-of-range values rejected with the field's name."""

from __future__ import annotations

import dataclasses

import pytest

from gcs.swarm import BoidsParams, ControllerParams, LeaderParams, LimitParams, ObstacleParams


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: BoidsParams(d0=0.0), r"BoidsParams\.d0"),
        (lambda: BoidsParams(d0=2.0, d_com=1.0), r"BoidsParams\.d_com .* greater than d0"),
        (lambda: BoidsParams(neighbours=0), r"BoidsParams\.neighbours"),
        (lambda: BoidsParams(neighbours=2.5), r"BoidsParams\.neighbours must be an int"),  # type: ignore[arg-type]
        (lambda: ObstacleParams(gain=-1.0), r"ObstacleParams\.gain"),
        (lambda: ObstacleParams(influence=float("nan")), r"ObstacleParams\.influence"),
        (lambda: ObstacleParams(min_distance=2.0), r"ObstacleParams\.influence .* min_distance"),
        (lambda: LeaderParams(speed=0.0), r"LeaderParams\.speed"),
        (lambda: LeaderParams(max_lag=-1.0), r"LeaderParams\.max_lag"),
        (lambda: LeaderParams(w2=-0.1), r"LeaderParams\.w2"),
        (lambda: LimitParams(max_accel=0.0), r"LimitParams\.max_accel"),
        (lambda: LimitParams(max_speed=float("inf")), r"LimitParams\.max_speed"),
        (lambda: ControllerParams(leader_max_speed=0.0), r"ControllerParams\.leader_max_speed"),
        (lambda: ControllerParams(limits=BoidsParams()), r"ControllerParams\.limits must be"),  # type: ignore[arg-type]
    ],
)
def test_out_of_range_values_name_the_field(build: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        build()  # type: ignore[operator]


def test_params_are_frozen_and_defaults_suit_three_indoor_drones() -> None:
    p = ControllerParams()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.leader_gain = 2.0  # type: ignore[misc]
    assert p.limits.max_speed <= 1.0 and p.leader.speed <= p.limits.max_speed
    assert p.boids.d0 < p.boids.d_com
    big = dataclasses.replace(p, boids=BoidsParams(d0=2.0, d_com=8.0, neighbours=7))
    assert big.boids.neighbours == 7 and big.limits == p.limits


def test_defaults_table_in_the_docs_matches_the_dataclasses() -> None:
    # docs/swarm.md lists the defaults; the dataclasses own them, so the table must follow.
    from pathlib import Path

    classes = {
        c.__name__: c
        for c in (BoidsParams, ObstacleParams, LeaderParams, LimitParams, ControllerParams)
    }
    text = (Path(__file__).parents[1] / "docs/swarm.md").read_text()
    section = text.split("## Defaults", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| `")]
    checked = set()
    for row in rows:
        names_cell, values_cell = (cell.strip() for cell in row.strip("|").split("|")[:2])
        names = [n.strip(" `") for n in names_cell.split(",")]
        cls_name, first = names[0].split(".")
        fields = [first, *names[1:]]
        values = [float(v) for v in values_cell.split(",")]
        assert len(fields) == len(values), row
        defaults = classes[cls_name]()
        for name, value in zip(fields, values, strict=True):
            assert getattr(defaults, name) == value, f"{cls_name}.{name}"
            checked.add(f"{cls_name}.{name}")
    scalar_fields = {
        f"{name}.{f.name}"
        for name, cls in classes.items()
        for f in dataclasses.fields(cls)
        if not dataclasses.is_dataclass(getattr(cls(), f.name))
    }
    assert checked == scalar_fields
