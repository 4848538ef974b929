"""``run``: ``asyncio.run`` on an event loop whose timers keep sub-millisecond waits.

Linux's ``epoll_wait`` counts its timeout in whole milliseconds, so Python's ``EpollSelector``
rounds any shorter wait up to 1 ms, and an asyncio timer due in 0.1 ms fires 1 ms late. A loop
that answers a pose "as soon as the CPU budget pays", or waits a fraction of a millisecond for
the rest of a burst, would keep every such pose waiting that extra millisecond.

``PreciseEpollSelector`` is the plain epoll selector, except that a wait shorter than a
millisecond is a ``select()`` on the epoll descriptor itself (readable as soon as any
descriptor it watches is), whose timeout is in microseconds: it still wakes at once for a
datagram, and sleeps (no spinning) until the timer is due otherwise.
"""

from __future__ import annotations

import asyncio
import select
import selectors
from collections.abc import Coroutine
from typing import Any, TypeVar

T = TypeVar("T")

EPOLL_RESOLUTION_S = 1e-3
"""The granularity of ``epoll_wait``'s timeout."""


class PreciseEpollSelector(selectors.EpollSelector):
    """An epoll selector whose sub-millisecond timeouts are kept (see the module docstring)."""

    _precise = True  # False once select() refused the epoll descriptor (over FD_SETSIZE)

    def select(self, timeout: float | None = None) -> list[tuple[selectors.SelectorKey, int]]:
        if self._precise and timeout is not None and 0.0 < timeout < EPOLL_RESOLUTION_S:
            # readable when any registered descriptor has an event: then a zero-timeout epoll
            # collects the events (the same list the plain selector would return)
            try:
                select.select([self.fileno()], [], [], timeout)
                timeout = 0.0
            except ValueError:  # a descriptor select() cannot take: epoll's milliseconds then
                self._precise = False
        return super().select(timeout)


def new_event_loop() -> asyncio.AbstractEventLoop:
    """An event loop on ``PreciseEpollSelector`` where epoll exists, else the default one."""
    if hasattr(selectors, "EpollSelector"):
        return asyncio.SelectorEventLoop(PreciseEpollSelector())
    return asyncio.new_event_loop()


def run(main: Coroutine[Any, Any, T]) -> T:
    """``asyncio.run(main)`` on ``new_event_loop()``."""
    with asyncio.Runner(loop_factory=new_event_loop) as runner:
        return runner.run(main)
