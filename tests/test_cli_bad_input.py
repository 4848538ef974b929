"""Every subcommand against every kind of bad input: one or two lines, the place, exit 2.

The table is the contract of the CLI's one error path (``gcs.cli``): whatever an operator gets
wrong (a file, a YAML key, an option, a port someone else holds, a log that is not a log), the
answer names the problem and where it is, exits with status 2 and shows no traceback. None of
these cases opens a link to a vehicle, so none can arm one.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from gcs.cli import main
from tests.flight_helpers import mission_variant

CONFIGS = Path(__file__).resolve().parents[1] / "mission_configs"
SCENARIO = CONFIGS / "scenarios" / "indoor-3.yaml"


@dataclass
class Files:
    """Bad (and a few good) inputs written into one test's folder."""

    root: Path
    held: list[socket.socket]

    def write(self, name: str, data: bytes | str) -> str:
        p = self.root / name
        p.write_bytes(data if isinstance(data, bytes) else data.encode())
        return str(p)

    def mission(self, mutate: Callable[[dict], None] | None = None, name: str = "m") -> str:
        src = mission_variant(self.root, "indoor-px4.yaml", mutate)
        dst = self.root / f"{name}.yaml"
        src.rename(dst)
        return str(dst)

    def hold_udp(self) -> int:
        """A UDP port on 127.0.0.1 that this test holds (someone else's, as far as gcs knows)."""
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        self.held.append(s)
        return int(s.getsockname()[1])


@pytest.fixture
def files(tmp_path: Path) -> Iterator[Files]:
    f = Files(tmp_path, [])
    yield f
    for s in f.held:
        s.close()


BINARY = bytes(range(256)) * 8


def _missing(f: Files) -> tuple[str, str]:
    return str(f.root / "nope.yaml"), "nope.yaml"


def _binary(f: Files) -> tuple[str, str]:
    return f.write("binary.yaml", BINARY), "binary.yaml"


def _bad_yaml(f: Files) -> tuple[str, str]:
    return f.write("bad.yaml", "fileversion: 1\nname: [unclosed\n"), "line 3"


def _top_level_list(f: Files) -> tuple[str, str]:
    return f.write("list.yaml", "- 1\n- 2\n"), "list.yaml"


def _fileversion(f: Files) -> tuple[str, str]:
    return f.write("fv.yaml", "fileversion: 9\n"), "fileversion"


def _mission_unknown_key(f: Files) -> tuple[str, str]:
    def typo(d: dict) -> None:
        d["flight"]["altitud"] = d["flight"].pop("altitude")

    return f.mission(typo), "flight.altitud"


def _mission_garbage_qtable(f: Files) -> tuple[str, str]:
    table = f.write("table.yaml", BINARY[:300])

    def point(d: dict) -> None:
        d["qtable"] = table

    return f.mission(point), "qtable"


def _mission_garbage_dqn(f: Files) -> tuple[str, str]:
    network = f.write("network.json", BINARY[:300])

    def point(d: dict) -> None:
        d.pop("qtable", None)
        d["dqn"] = network

    return f.mission(point), "dqn"


def _scenario_unknown_key(f: Files) -> tuple[str, str]:
    data = yaml.safe_load(SCENARIO.read_text())
    data["swarm_size"] = 3
    return f.write("scenario.yaml", yaml.safe_dump(data)), "swarm_size"


FILE_CASES = {
    "missing file": _missing,
    "binary file": _binary,
    "bad YAML": _bad_yaml,
    "a list, not a mapping": _top_level_list,
    "unsupported fileversion": _fileversion,
}
MISSION_COMMANDS = {
    "fly": lambda m: ["fly", "--yes", m],
    "dry-run": lambda m: ["dry-run", "--quiet", m],
    "check": lambda m: ["check", m, "--timeout", "1"],
    "sitl": lambda m: ["sitl", m, "--duration", "1"],
    "mocap": lambda m: ["mocap", m, "--duration", "1"],
}
SCENARIO_COMMANDS = {
    "simulate": lambda s, out: ["simulate", s, "--out", out],
    "train": lambda s, out: ["train", s, "--out", f"{out}/t.yaml", "--sessions", "1"],
    "evaluate": lambda s, out: ["evaluate", "--scenario", s, "--seeds", "1", "--out", f"{out}/r"],
    "layout": lambda s, out: ["layout", "--seed", "0", "--template", s, "--out", f"{out}/g.yaml"],
    "train --layouts": lambda s, out: [
        "train",
        s,
        "--layouts",
        "2",
        "--episodes",
        "1",
        "--workers",
        "1",
        "--out",
        f"{out}/t.yaml",
    ],
    "evaluate --task": lambda s, out: [
        "evaluate",
        "--task",
        "--task-template",
        s,
        "--out",
        f"{out}/r",
    ],
}


def _folder(f: Files, name: str) -> Path:
    d = f.root / name
    d.mkdir()
    return d


def _option_cases(f: Files) -> dict[str, tuple[list[str], str]]:
    mission = f.mission()
    sc = str(SCENARIO)
    out = str(f.root / "out")
    garbage = f.write("garbage.yaml", BINARY[:100])
    unwritable = f.write("a-file", "not a folder") + "/sub"
    return {
        "dry-run --speed 0": (["dry-run", mission, "--speed", "0"], "--speed"),
        "dry-run --speed nan": (["dry-run", mission, "--speed", "nan"], "--speed"),
        "dry-run --speed abc": (["dry-run", mission, "--speed", "abc"], "--speed"),
        "sitl --vehicles 0": (["sitl", "--vehicles", "0"], "--vehicles"),
        "sitl --vehicles 300": (["sitl", "--vehicles", "300"], "--vehicles"),
        "sitl --port 70000": (["sitl", "--port", "70000"], "--port"),
        "sitl mission and --vehicles": (["sitl", mission, "--vehicles", "2"], "--vehicles"),
        "check --timeout 0": (["check", mission, "--timeout", "0"], "--timeout"),
        "mocap --duration -1": (["mocap", mission, "--duration", "-1"], "--duration"),
        "mocap without a mocap section": (["mocap", mission, "--duration", "1"], "mocap"),
        "fly without a terminal": (["fly", mission], "--yes"),
        "train --sessions 0": (["train", sc, "--out", f"{out}/t.yaml", "--sessions", "0"], "--sessions"),
        "train --alpha 0": (["train", sc, "--out", f"{out}/t.yaml", "--alpha", "0"], "--alpha"),
        "train --gamma 1": (["train", sc, "--out", f"{out}/t.yaml", "--gamma", "1"], "--gamma"),
        "train --seed -1": (["train", sc, "--out", f"{out}/t.yaml", "--seed", "-1"], "--seed"),
        "train to an unwritable folder": (["train", sc, "--out", f"{unwritable}/t.yaml"], "--out"),
        "simulate --seed -1": (["simulate", sc, "--out", out, "--seed", "-1"], "--seed"),
        "simulate garbage --qtable": (["simulate", sc, "--out", out, "--qtable", garbage], "garbage.yaml"),
        "simulate to an unwritable folder": (["simulate", sc, "--out", unwritable], "--out"),
        "evaluate --seeds 0": (["evaluate", "--seeds", "0"], "--seeds"),
        "layout --seed -1": (["layout", "--seed", "-1", "--out", f"{out}/g.yaml"], "--seed"),
        "layout --scale 0": (["layout", "--seed", "1", "--scale", "0", "--out", f"{out}/g.yaml"], "--scale"),
        "train --layouts 0": (["train", sc, "--layouts", "0", "--out", f"{out}/t.yaml"], "--layouts"),
        "train --layouts --method dqn": (
            ["train", sc, "--layouts", "2", "--method", "dqn", "--out", f"{out}/t.yaml"], "--layouts"
        ),
        "train --swarm-state without --layouts": (
            ["train", sc, "--swarm-state", "--out", f"{out}/t.yaml"], "--swarm-state"
        ),
        "train --actions other": (
            ["train", sc, "--layouts", "2", "--actions", "other", "--out", f"{out}/t.yaml"], "--actions"
        ),
        "evaluate --task garbage --task-table": (
            ["evaluate", "--task", "--task-table", garbage, "--out", f"{out}/r"], "garbage.yaml"
        ),
        "evaluate --tuning-seeds 0": (["evaluate", "--tuning-seeds", "0"], "--tuning-seeds"),
        "evaluate garbage --trained": (["evaluate", "--trained", garbage, "--out", f"{out}/r"], "garbage.yaml"),
        "evaluate garbage --dqn": (["evaluate", "--dqn", garbage, "--out", f"{out}/r"], "garbage.yaml"),
        "evaluate garbage --layouts-table": (
            ["evaluate", "--layouts-table", garbage, "--out", f"{out}/r"], "garbage.yaml"
        ),
        "train --column-order 3c": (["train", sc, "--out", f"{out}/t.yaml", "--column-order", "3c"], "--column-order"),
        "train --method dqn --gamma 1": (["train", sc, "--out", f"{out}/t.json", "--method", "dqn", "--gamma", "1"], "--gamma"),
        "train on two scenarios": (["train", sc, sc, "--out", f"{out}/t.yaml"], "scenario"),
        "train --method dqn on five scenarios": (["train", *[sc] * 5, "--out", f"{out}/t.json", "--method", "dqn"], "--method dqn"),
        "evaluate to an unwritable folder": (["evaluate", "--out", f"{unwritable}/r.md"], "--out"),
        "replay a missing flight": (["replay", str(f.root / "no-such-flight")], "no-such-flight"),
        "replay random bytes named .tlog": (["replay", f.write("random.tlog", BINARY)], "random.tlog"),
        "replay an empty .tlog": (["replay", f.write("empty.tlog", b"")], "empty.tlog"),
        "replay an empty folder": (["replay", str(_folder(f, "empty-flight"))], "empty-flight"),
        "replay --animate --frames 0": (["replay", mission, "--animate", "--frames", "0"], "--frames"),
        "replay --d0 -1": (["replay", mission, "--d0", "-1"], "--d0"),
        "replay --hard-min nan": (["replay", mission, "--hard-min", "nan"], "--hard-min"),
        "replay --qtable without --rerun": (["replay", str(f.root), "--qtable", garbage], "--rerun"),
        "unknown option": (["dry-run", mission, "--sped", "2"], "--sped"),
        "unknown command": (["fli", mission], "fli"),
    }  # fmt: skip


def _port_cases(f: Files) -> dict[str, tuple[list[str], str]]:
    """Someone else holds a port the mission needs (a SITL instance, another gcs)."""
    sim_port = f.hold_udp()

    def sim_side(d: dict) -> None:
        next(iter(d["vehicles"].values()))["sim"]["local_port"] = sim_port

    gcs_port = f.hold_udp()

    def gcs_side(d: dict) -> None:
        next(iter(d["vehicles"].values()))["link"] = f"udpin:127.0.0.1:{gcs_port}"

    sim_taken = f.mission(sim_side, "sim-taken")
    gcs_taken = f.mission(gcs_side, "gcs-taken")
    return {
        "dry-run: the simulator's port is taken": (["dry-run", "--quiet", sim_taken], str(sim_port)),
        "sitl: the simulator's port is taken": (["sitl", sim_taken, "--duration", "1"], str(sim_port)),
        "check: the GCS port is taken": (["check", gcs_taken, "--timeout", "1"], str(gcs_port)),
        "fly: the GCS port is taken": (["fly", "--yes", gcs_taken, "--flights", str(f.root / "fl")], str(gcs_port)),
    }  # fmt: skip


def run_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    try:
        status = main(argv)
    except SystemExit as exc:  # argparse's refusals
        status = int(exc.code or 0)
    out = capsys.readouterr()
    return status, out.out + out.err


def assert_refused(status: int, text: str, place: str, argv: list[str]) -> None:
    assert "Traceback" not in text, text
    assert status == 2, f"{argv}: exit {status}\n{text}"
    assert place in text, f"{argv}: {place!r} not named in\n{text}"
    assert "internal error" not in text, text


@pytest.mark.parametrize("command", list(MISSION_COMMANDS))
@pytest.mark.parametrize(
    "case",
    [*FILE_CASES, "unknown key", "unreadable Q-table", "unreadable DQN network"],
    ids=lambda c: c.replace(" ", "-"),
)
def test_mission_commands_refuse_bad_files(
    files: Files, capsys: pytest.CaptureFixture[str], command: str, case: str
) -> None:
    make = {
        **FILE_CASES,
        "unknown key": _mission_unknown_key,
        "unreadable Q-table": _mission_garbage_qtable,
        "unreadable DQN network": _mission_garbage_dqn,
    }[case]
    if case.startswith("unreadable") and command in ("sitl", "mocap"):
        pytest.skip(f"{command} does not fly the mission's policy")
    path, place = make(files)
    argv = MISSION_COMMANDS[command](path)
    if command in ("fly", "dry-run"):
        argv += ["--flights", str(files.root / "flights")]
    status, text = run_cli(argv, capsys)
    assert_refused(status, text, place, argv)


@pytest.mark.parametrize("command", list(SCENARIO_COMMANDS))
@pytest.mark.parametrize("case", [*FILE_CASES, "unknown key"], ids=lambda c: c.replace(" ", "-"))
def test_scenario_commands_refuse_bad_files(
    files: Files, capsys: pytest.CaptureFixture[str], command: str, case: str
) -> None:
    make = {**FILE_CASES, "unknown key": _scenario_unknown_key}[case]
    path, place = make(files)
    argv = SCENARIO_COMMANDS[command](path, str(files.root / "out"))
    status, text = run_cli(argv, capsys)
    assert_refused(status, text, place, argv)


OPTION_CASE_NAMES = [
    "dry-run --speed 0", "dry-run --speed nan", "dry-run --speed abc", "sitl --vehicles 0",
    "sitl --vehicles 300", "sitl --port 70000", "sitl mission and --vehicles",
    "check --timeout 0", "mocap --duration -1", "mocap without a mocap section",
    "fly without a terminal", "train --sessions 0", "train --alpha 0", "train --gamma 1",
    "train --seed -1", "train to an unwritable folder", "simulate --seed -1",
    "simulate garbage --qtable", "simulate to an unwritable folder", "evaluate --seeds 0",
    "evaluate --tuning-seeds 0", "evaluate garbage --trained", "evaluate to an unwritable folder",
    "evaluate garbage --dqn", "evaluate garbage --layouts-table", "layout --seed -1", "layout --scale 0", "train --layouts 0",
    "train --layouts --method dqn", "evaluate --task garbage --task-table",
    "train --swarm-state without --layouts", "train --actions other",
    "train --column-order 3c", "train --method dqn --gamma 1",
    "train on two scenarios", "train --method dqn on five scenarios",
    "replay a missing flight", "replay random bytes named .tlog", "replay an empty .tlog",
    "replay an empty folder", "replay --animate --frames 0", "replay --d0 -1",
    "replay --hard-min nan", "replay --qtable without --rerun", "unknown option",
    "unknown command",
]  # fmt: skip


@pytest.mark.parametrize("case", OPTION_CASE_NAMES)
def test_impossible_options_are_refused(
    files: Files, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, case: str
) -> None:
    monkeypatch.setattr(sys.stdin, "isatty", lambda: False)
    argv, place = _option_cases(files)[case]
    status, text = run_cli(argv, capsys)
    assert_refused(status, text, place, argv)


@pytest.mark.parametrize(
    "case",
    [
        "dry-run: the simulator's port is taken",
        "sitl: the simulator's port is taken",
        "check: the GCS port is taken",
        "fly: the GCS port is taken",
    ],
)
def test_a_port_in_use_is_named(
    files: Files, capsys: pytest.CaptureFixture[str], case: str
) -> None:
    argv, place = _port_cases(files)[case]
    status, text = run_cli(argv, capsys)
    assert_refused(status, text, place, argv)
    assert "in use" in text


def test_an_unexpected_error_is_one_line_without_debug(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A bug is still no traceback: one line, exit 1, and --debug shows the traceback."""
    import gcs.commands.simulate as sim

    def broken(*_: object, **__: object) -> None:
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(sim, "simulate_command", broken)
    status, text = run_cli(["simulate", str(SCENARIO)], capsys)
    assert status == 1
    assert "internal error: ZeroDivisionError" in text and "--debug" in text
    assert "Traceback" not in text
    with pytest.raises(ZeroDivisionError):
        main(["--debug", "simulate", str(SCENARIO)])


def test_the_installed_command_prints_no_traceback(files: Files) -> None:
    """The real entry point (a new process), for the case that used to end in one."""
    path, _ = _binary(files)
    env = {**os.environ, "MAVLINK20": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "gcs.cli", "dry-run", path],
        capture_output=True, text=True, timeout=120, env=env, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert "binary.yaml" in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) <= 2, proc.stderr
