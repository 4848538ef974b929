"""Bounded waits in clock time: for a future, a matching message, or a state predicate.

Every wait of the link layer goes through here so that each one has a timeout measured on the
injected clock (a ``ScaledClock(10)`` makes a 1 s timeout last 0.1 s of wall time).
"""

from __future__ import annotations

import asyncio
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

from spacetime.clock import Clock

if TYPE_CHECKING:
    from gcs.link.connection import Link
    from gcs.link.vehicle_state import VehicleState

T = TypeVar("T")

POLL_HZ = 50.0
"""Rate (clock Hz) at which ``wait_until`` re-checks a state predicate."""


async def wait_future(fut: asyncio.Future[T], timeout: float, clock: Clock) -> T | None:
    """The future's result, or ``None`` if ``timeout`` clock seconds pass first."""
    if fut.done():
        return fut.result()
    sleeper: asyncio.Future[Any] = asyncio.ensure_future(clock.sleep(timeout))
    waiting: set[asyncio.Future[Any]] = {fut, sleeper}
    try:
        await asyncio.wait(waiting, return_when=asyncio.FIRST_COMPLETED)
    finally:
        sleeper.cancel()
    if fut.done():
        return fut.result()
    return None


class MessageWaiter:
    """Queues the messages of ``msg_type`` from ``state`` that satisfy ``match``, in arrival order.

    Subscribe *before* sending the request so an answer that comes back fast is not missed; use
    as a context manager so the subscription always ends.
    """

    def __init__(
        self,
        link: Link,
        state: VehicleState,
        msg_type: str,
        match: Callable[[Any], bool] = lambda m: True,
    ) -> None:
        self._link = link
        self._match = match
        self._queue: deque[Any] = deque()
        self._fut: asyncio.Future[None] | None = None
        self._unsub = link.subscribe(msg_type, self._on_msg, sysid=state.sysid)

    def _on_msg(self, state: VehicleState, msg: Any) -> None:
        if self._match(msg):
            self._queue.append(msg)
            if self._fut is not None and not self._fut.done():
                self._fut.set_result(None)

    async def wait(self, timeout: float) -> Any | None:
        """The next matching message, or ``None`` after ``timeout`` clock seconds."""
        if not self._queue:
            self._fut = asyncio.get_running_loop().create_future()
            await wait_future(self._fut, timeout, self._link.clock)
            self._fut = None
        return self._queue.popleft() if self._queue else None

    def close(self) -> None:
        self._unsub()
        if self._fut is not None and not self._fut.done():
            self._fut.cancel()

    def __enter__(self) -> MessageWaiter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


async def wait_until(
    clock: Clock, predicate: Callable[[], bool], timeout: float, poll_hz: float = POLL_HZ
) -> bool:
    """Re-check ``predicate`` at ``poll_hz`` until it holds (True) or ``timeout`` passes (False)."""
    deadline = clock.now() + timeout
    while True:
        if predicate():
            return True
        if clock.now() >= deadline:
            return False
        await clock.sleep(min(1.0 / poll_hz, max(0.0, deadline - clock.now())))
