"""``gcs layout --seed N --out FILE.yaml``: write a generated layout as a scenario file.

The generator is ``gcs.rl.layouts``: doorways and slots 3-8 m wide, offset openings, obstacle
fields, wall runs, single large columns and a goal near a wall, drawn from the seed, with the swarm
of a template scenario. The file loads with ``load_scenario`` and flies with ``gcs simulate``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gcs.commands._args import nonneg_int, positive_float, writable_folder
from gcs.rl.layouts import LayoutParams, generate, write_scenario
from gcs.rl.scenario import load_scenario
from spacetime.loader import ConfigError

ROOT = Path(__file__).resolve().parents[2]
TEMPLATE = ROOT / "mission_configs" / "scenarios" / "task-32.yaml"


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser("layout", help="write a generated training/evaluation layout")
    p.add_argument("--seed", type=nonneg_int, required=True, help="layout seed")
    p.add_argument(
        "--template",
        default=str(TEMPLATE),
        help="scenario whose swarm, gains, thresholds and rewards the layout takes",
    )
    p.add_argument("--scale", type=positive_float, default=1.0, help="length scale (indoor 0.2)")
    p.add_argument("--out", required=True, help="scenario YAML to write")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        writable_folder(Path(args.out).parent, f"--out {args.out}")
        template = load_scenario(args.template)
        layout = generate(args.seed, template, LayoutParams(scale=args.scale))
        path = write_scenario(layout, args.out)
    except (ConfigError, ValueError) as exc:
        print(f"gcs layout: {exc}", file=sys.stderr)
        return 2
    widths = ", ".join(f"{o.width:.1f}" for o in layout.openings) or "none"
    print(f"wrote {path}: {', '.join(layout.kinds)}; openings (m): {widths}")
    return 0
