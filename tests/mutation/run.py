"""Mutation testing of the safety-critical modules: ``make mutation`` runs this.

Each module is mutated by mutmut in a scratch copy of the project under ``build/mutation/<name>``
with only the fast tests that exercise it, so a full run stays within reach of a 2-core machine.
mutmut's own coverage pass then narrows each mutant to the tests that reach the mutated function.
Per module it prints the score (killed / all mutants; a mutant no selected test reaches counts as
a survivor) and every survivor, and the run fails if a module is below ``--min-score``.

    python tests/mutation/run.py                 # every module
    python tests/mutation/run.py safety rules    # some of them
    python tests/mutation/run.py --list          # the modules and their tests

This file is not collected by pytest (its name does not start with ``test_``).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from fnmatch import fnmatch
from pathlib import Path

from table_mutants import run_table_mutants  # beside this file

ROOT = Path(__file__).resolve().parents[2]
SCRATCH = ROOT / "build" / "mutation"
COPIED = ("gcs", "sitl", "tests", "mission_configs", "docs", "README.md", "pyproject.toml")


@dataclass(frozen=True)
class Target:
    """One safety-critical module and the fast tests that must kill its mutants."""

    name: str
    sources: tuple[str, ...]
    tests: tuple[str, ...]
    table: str | None = None
    """A module whose rule table (module-level data, which mutmut leaves alone) is mutated too."""
    functions: tuple[str, ...] = ()
    """Only these functions (``Class.method`` or ``function``, globs allowed); empty: all."""

    def patterns(self) -> list[str]:
        """mutmut's mangled-name globs for ``functions``."""
        out = []
        for src in self.sources:
            module = src.removesuffix(".py").replace("/", ".")
            for f in self.functions:
                cls, _, name = f.rpartition(".")
                mangled = f"x\u01c1{cls}\u01c1{name}" if cls else f"x_{name}"
                out.append(f"{module}.{mangled}__mutmut_*")
        return out


TARGETS: tuple[Target, ...] = (
    Target(
        "safety",
        ("gcs/mission/safety.py",),
        (
            "tests/test_mission_controller.py",
            "tests/test_safety_walls.py",
            "tests/test_safety_close_pairs.py",
        ),
    ),
    Target(
        "failsafe",
        ("gcs/mission/failsafe.py", "gcs/mission/abort.py"),
        (
            "tests/test_mission_failsafe.py",
            "tests/test_mission_failsafe_bounds.py",
            "tests/test_mission_failsafe_frames.py",
        ),
    ),
    Target(
        "commands",
        ("gcs/link/commands.py",),
        (
            "tests/test_link_commands.py",
            "tests/test_link_commands_acks.py",
            "tests/test_link_commands_more.py",
        ),
    ),
    Target(
        "params",
        ("gcs/link/params.py", "gcs/link/param_codec.py"),
        ("tests/test_link_params.py", "tests/test_link_params_errors.py"),
    ),
    Target(
        "rules",
        ("gcs/check/rules.py", "gcs/check/audit.py", "gcs/check/enums.py"),
        (
            "tests/test_check_rule_bounds.py",
            "tests/test_check_audit_text.py",
            "tests/test_check_rules.py",
            "tests/test_check_enums.py",
            "tests/test_check_nonfinite.py",
            "tests/test_check_rc.py",
            "tests/test_check_failing_rows.py",
        ),
        table="gcs/check/rules.py",
    ),
    Target("fix", ("gcs/check/fix.py",), ("tests/test_check_fix.py",)),
    Target(
        "vehicle",
        (
            "sitl/vehicle.py",
            "sitl/vehicle_core.py",
            "sitl/vehicle_modes.py",
            "sitl/vehicle_failsafes.py",
            "sitl/vehicle_wire.py",
        ),
        (
            "tests/test_sitl_refusals.py",
            "tests/test_sitl_failsafe_actions.py",
            "tests/test_sitl_vehicle.py",
            "tests/test_sitl_battery_levels.py",
            "tests/test_sitl_rc.py",
            "tests/test_sitl_boot.py",
        ),
        # the arming, takeoff, mode and failsafe logic; telemetry, parameters, physics glue and
        # message parsing are covered by the wire and end-to-end tests instead
        functions=(
            "VehicleCore.landed",
            "VehicleModes.set_mode",
            "VehicleModes._enter",
            "VehicleModes._offboard_stream_ok",
            "VehicleModes.prearm_failure",
            "VehicleModes.arm",
            "VehicleModes.disarm",
            "VehicleFailsafes.failsafe",
            "VehicleWire._on_heartbeat",
            "VehicleWire._cmd_arm",
            "VehicleWire._refused",
            "VehicleWire._cmd_takeoff",
            "VehicleWire._cmd_land",
            "VehicleWire._cmd_rtl",
            "VehicleWire._cmd_set_mode",
            "SimVehicle.update",
            "VehicleFailsafes._check_battery",
            "VehicleFailsafes._check_rc",
            "VehicleFailsafes._check_setpoint_loss",
            "VehicleFailsafes._check_vision",
            "VehicleFailsafes._check_gcs",
            "VehicleFailsafes._check_fence",
            "VehicleFailsafes._check_landed",
        ),
    ),
    Target(
        "swarm",
        ("gcs/swarm/boids.py", "gcs/swarm/leader.py"),
        ("tests/test_swarm_laws.py", "tests/test_swarm_boids.py", "tests/test_swarm_leader.py"),
    ),
    Target(
        "qlearning",
        ("gcs/rl/qlearning.py",),
        ("tests/test_rl_qlearning.py", "tests/test_rl_qlearning_sessions.py"),
    ),
)

KILLED = {1, 3, 36, 37, -24, 24, 152, 255, -11, -9}  # a failing test, a timeout, a crash
SKIPPED = {34}


def _toml_list(items: tuple[str, ...] | list[str]) -> str:
    return "[" + ", ".join(json.dumps(i) for i in items) + "]"


def _prepare(target: Target) -> Path:
    """A scratch copy of the project whose pyproject.toml points mutmut at one module."""
    work = SCRATCH / target.name
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".hypothesis", "mutation")
    for name in COPIED:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, work / name, ignore=ignore)
        elif src.exists():
            shutil.copy2(src, work / name)
    tests = [t for t in target.tests if (ROOT / t).exists()]
    config = "\n".join(
        [
            "",
            "[tool.mutmut]",
            'source_paths = ["gcs", "sitl"]',
            f"only_mutate = {_toml_list(target.sources)}",
            f"pytest_add_cli_args_test_selection = {_toml_list(tests)}",
            'pytest_add_cli_args = ["-q", "-p", "no:cacheprovider", "-x"]',
            'also_copy = ["mission_configs", "docs", "README.md"]',
            "use_git_change_detection = false",
            # a mutant that hangs (a wait that never ends) is killed after 5x its tests' clean
            # time instead of mutmut's 15x: the link tests have many such mutants
            "timeout_multiplier = 5.0",
            # Case and "XX" wrapping of string literals mostly rewrite log and error text; the
            # strings that matter here (parameter and mode names) are also guarded by the tests
            # that look the names up, so these three kinds only add noise (docs/testing.md).
            'disable_mutation_types = ["string.upper", "string.lower", "string.wrap"]',
            "",
        ]
    )
    with (work / "pyproject.toml").open("a", encoding="utf-8") as f:
        f.write(config)
    return work


def _results(work: Path, target: Target) -> dict[str, int | None]:
    out: dict[str, int | None] = {}
    for src in target.sources:
        meta = work / "mutants" / (src + ".meta")
        if meta.exists():
            out.update(json.loads(meta.read_text(encoding="utf-8"))["exit_code_by_key"])
    return out


_DIFFS = """
import sys
from mutmut.__main__ import find_mutant, get_diff_for_mutant
for name in sys.argv[1:]:
    diff = get_diff_for_mutant(name, path=find_mutant(name).path)
    lines = [ln for ln in diff.splitlines() if ln[:1] in "+-" and ln[:3] not in ("---", "+++")]
    print("\\x00" + name + "\\n" + "\\n".join(lines))
"""


def _diffs(work: Path, names: list[str]) -> dict[str, str]:
    """Each survivor's changed lines, from one process (``mutmut show`` per mutant is slow)."""
    if not names:
        return {}
    shown = subprocess.run(
        [sys.executable, "-c", _DIFFS, *names],
        cwd=work,
        capture_output=True,
        text=True,
        check=False,
    )
    out: dict[str, str] = {}
    for block in shown.stdout.split("\x00")[1:]:
        name, _, body = block.partition("\n")
        out[name] = "\n".join("        " + ln for ln in body.strip("\n").splitlines())
    return out


def run_target(target: Target, mutmut: Path, jobs: int, verbose: bool) -> tuple[float, int]:
    work = _prepare(target)
    env = dict(os.environ, MAVLINK20="1", PYTHONDONTWRITEBYTECODE="1")
    t0 = time.monotonic()
    proc = subprocess.run(
        [str(mutmut), "run", "--max-children", str(jobs), *target.patterns()],
        cwd=work,
        env=env,
        capture_output=not verbose,
        text=True,
        check=False,
    )
    elapsed = time.monotonic() - t0
    codes = _results(work, target)
    if target.functions:
        codes = {k: v for k, v in codes.items() if any(fnmatch(k, g) for g in target.patterns())}
    if proc.returncode != 0 or not codes:
        tail = (proc.stdout or "")[-3000:] + (proc.stderr or "")[-3000:]
        print(f"{target.name}: mutmut failed (exit {proc.returncode})\n{tail}")
        return 0.0, 0
    counted = {k: v for k, v in codes.items() if v not in SKIPPED}
    survivors = sorted(k for k, v in counted.items() if v not in KILLED)
    killed = len(counted) - len(survivors)
    score = 100.0 * killed / len(counted) if counted else 100.0
    print(
        f"{target.name:10s} {score:5.1f}%  {killed}/{len(counted)} killed, "
        f"{len(survivors)} survived  ({', '.join(target.sources)}; {elapsed:.0f} s)"
    )
    diffs = _diffs(work, survivors)
    for name in survivors:
        print(f"    survived: {name}  (exit {codes[name]})")
        if diffs.get(name):
            print(diffs[name])
    if target.table is None:
        return score, len(survivors)
    t_killed, t_total, t_survivors = run_table_mutants(ROOT, target.table, target.tests, jobs)
    print(
        f"{target.name + '+':10s} {100.0 * t_killed / max(t_total, 1):5.1f}%  "
        f"{t_killed}/{t_total} table mutants killed ({target.table}: each rule's severity, "
        "mission kind, bounds, values, mask and fix)"
    )
    for desc in t_survivors:
        print(f"    survived: {desc}")
    killed += t_killed
    total = len(counted) + t_total
    score = 100.0 * killed / total if total else 100.0
    print(f"{target.name:10s} {score:5.1f}%  together")
    return score, len(survivors) + len(t_survivors)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("modules", nargs="*", help="module names (default: all)")
    ap.add_argument("--list", action="store_true", help="list the modules and their tests")
    ap.add_argument("--jobs", type=int, default=2, help="parallel mutants (default 2)")
    ap.add_argument("--min-score", type=float, default=90.0, help="fail below this (default 90)")
    ap.add_argument("--verbose", action="store_true", help="show mutmut's own output")
    args = ap.parse_args(argv)
    by_name = {t.name: t for t in TARGETS}
    if args.list:
        for t in TARGETS:
            print(f"{t.name:10s} {' '.join(t.sources)}\n{'':10s} tests: {' '.join(t.tests)}")
        return 0
    unknown = [m for m in args.modules if m not in by_name]
    if unknown:
        print(f"unknown module(s) {', '.join(unknown)}; known: {', '.join(by_name)}")
        return 2
    mutmut = Path(sys.executable).parent / "mutmut"
    if not mutmut.exists():
        print(f"mutmut not found beside {sys.executable}: install the test extra (make install)")
        return 2
    selected = [by_name[m] for m in args.modules] if args.modules else list(TARGETS)
    low = []
    for t in selected:
        score, _ = run_target(t, mutmut, args.jobs, args.verbose)
        if score < args.min_score:
            low.append(f"{t.name} {score:.1f}%")
    if low:
        print(f"below {args.min_score:.0f}%: {', '.join(low)}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
