"""Option types shared by the subcommands: each rejects an impossible value at parse time.

An impossible option (``--speed 0``, ``--sessions -3``, ``--port 70000``) is refused before
anything is loaded, opened or armed, in one line naming the option (see ``OneLineParser``).
"""

from __future__ import annotations

import argparse
import math
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn, TypeVar

from gcs.errors import UsageError

N = TypeVar("N", int, float)


class OneLineParser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line, ``gcs CMD: problem``, with exit status 2
    (argparse's own prints the whole usage first, which buries the problem)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message} (see '{self.prog} --help')\n")


def _number(kind: Callable[[str], N], test: Callable[[N], bool], what: str) -> Callable[[str], N]:
    def parse(text: str) -> N:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not test(value):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text}")
        return value

    parse.__name__ = what  # argparse names the type in its own messages
    return parse


positive_float = _number(float, lambda v: 0 < v < math.inf, "a positive number")
nonneg_float = _number(float, lambda v: 0 <= v < math.inf, "a number >= 0")
positive_int = _number(int, lambda v: v >= 1, "a whole number >= 1")
nonneg_int = _number(int, lambda v: v >= 0, "a whole number >= 0")
port_number = _number(int, lambda v: 1 <= v <= 65535, "a port number 1-65535")


def unit_interval(lo_open: bool, hi_open: bool) -> Callable[[str], float]:
    """A float in [0, 1] with the named ends open: (0, 1] is ``unit_interval(True, False)``."""
    lo, hi = "(" if lo_open else "[", ")" if hi_open else "]"
    return _number(
        float,
        lambda v: (v > 0 if lo_open else v >= 0) and (v < 1 if hi_open else v <= 1),
        f"a number in {lo}0, 1{hi}",
    )


def writable_folder(folder: str | Path, option: str) -> Path:
    """Make sure ``folder`` exists and takes a file, before any long work writes there;
    ``option`` is how the operator named it (``--out tables/t.yaml``).

    Training or an evaluation that runs for minutes and then cannot save loses its work; this
    refuses at once instead, naming the option and the folder.
    """
    d = Path(folder)
    try:
        d.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=d):
            pass
    except OSError as exc:
        raise UsageError(f"{option}: cannot write to {d}/ ({exc.strerror or exc})") from None
    return d
