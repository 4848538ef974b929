"""Operator aborts: Ctrl+C (SIGINT) and SIGTERM, counted.

First signal: land every vehicle and wait for it (``LAND_ALL``). Second: land in place at once,
without waiting for any acknowledgement (``LAND_NOW``). The runner polls ``level``; the handler
only sets it and prints, so a signal never interrupts a half-sent command.
"""

from __future__ import annotations

import asyncio
import enum
import signal
import sys
from collections.abc import Callable


class AbortLevel(enum.IntEnum):
    NONE = 0
    LAND_ALL = 1
    LAND_NOW = 2


class Abort:
    """Abort requests, from signals or from code (tests, the runner's own failures)."""

    def __init__(self, notify: Callable[[str], None] | None = None) -> None:
        self.level = AbortLevel.NONE
        self.reason = ""
        self.changed = asyncio.Event()
        # stderr is line-buffered (Python 3.9+), so each notice shows at once
        self._notify = notify or (lambda text: print(text, file=sys.stderr))
        self._installed: list[int] = []
        self.on_request: Callable[[], None] | None = None

    def request(self, reason: str) -> None:
        self.level = AbortLevel(min(self.level + 1, AbortLevel.LAND_NOW))
        self.reason = reason
        if self.level is AbortLevel.LAND_ALL:
            self._notify(
                f"{reason}: landing every vehicle (press Ctrl+C again to land in place now)"
            )
        else:
            self._notify(f"{reason} again: landing in place NOW")
        self.changed.set()
        if self.on_request is not None:
            self.on_request()

    def install(self) -> None:
        """Route SIGINT and SIGTERM of the running loop here (main thread only)."""
        loop = asyncio.get_running_loop()
        for sig, name in ((signal.SIGINT, "Ctrl+C"), (signal.SIGTERM, "SIGTERM")):
            try:
                loop.add_signal_handler(sig, self.request, name)
                self._installed.append(sig)
            except (NotImplementedError, RuntimeError, ValueError):
                pass  # not the main thread (tests): aborts come from code

    def uninstall(self) -> None:
        loop = asyncio.get_running_loop()
        for sig in self._installed:
            loop.remove_signal_handler(sig)
        self._installed.clear()
