"""spacetime.event_loop: an epoll selector that keeps sub-millisecond timeouts (its precision
is ``bench/bench_timer.py``'s figure; here, what it does and that it misses no event)."""

from __future__ import annotations

import asyncio
import select
import socket
from typing import Any

import pytest

from spacetime import event_loop
from spacetime.event_loop import PreciseEpollSelector


def _pair() -> tuple[socket.socket, socket.socket]:
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    return rx, tx


def test_a_sub_millisecond_wait_still_returns_the_ready_events() -> None:
    rx, tx = _pair()
    sel = PreciseEpollSelector()
    try:
        sel.register(rx, 1, "rx")  # selectors.EVENT_READ
        assert sel.select(0.0003) == []  # nothing ready: the wait times out, no event
        tx.sendto(b"pose", rx.getsockname())
        events = sel.select(0.0003)
        assert [key.data for key, _ in events] == ["rx"]
        assert sel.select(None) != []  # still readable (nothing read): level-triggered
    finally:
        sel.close()
        rx.close()
        tx.close()


@pytest.mark.parametrize(
    ("timeout", "precise"), [(0.0003, True), (0.0009, True), (0.0, False), (0.002, False)]
)
def test_only_a_wait_shorter_than_epolls_millisecond_goes_through_select(
    monkeypatch: pytest.MonkeyPatch, timeout: float, precise: bool
) -> None:
    seen: list[Any] = []
    real = select.select

    def spy(r: Any, w: Any, x: Any, t: float) -> Any:
        seen.append(t)
        return real(r, w, x, t)

    monkeypatch.setattr(event_loop.select, "select", spy)
    sel = PreciseEpollSelector()
    try:
        sel.select(timeout)
    finally:
        sel.close()
    assert seen == ([timeout] if precise else [])


def test_run_runs_the_coroutine_on_the_precise_selector() -> None:
    async def main() -> str:
        loop = asyncio.get_running_loop()
        await asyncio.sleep(0.0002)  # a sub-millisecond timer fires
        return type(loop._selector).__name__  # type: ignore[attr-defined]

    assert event_loop.run(main()) == "PreciseEpollSelector"


def test_a_descriptor_select_cannot_take_falls_back_to_epolls_milliseconds(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``select()`` refuses a descriptor over ``FD_SETSIZE`` (a process with over a thousand
    files open when its loop was made): the selector then waits as plain epoll does, and still
    returns the ready events, instead of raising out of the event loop."""
    rx, tx = _pair()
    sel = PreciseEpollSelector()
    calls: list[float] = []

    def refuse(r: Any, w: Any, x: Any, t: float) -> Any:
        calls.append(t)
        raise ValueError("filedescriptor out of range in select()")

    monkeypatch.setattr(event_loop.select, "select", refuse)
    try:
        sel.register(rx, 1, "rx")
        tx.sendto(b"pose", rx.getsockname())
        assert [key.data for key, _ in sel.select(0.0003)] == ["rx"]
        assert [key.data for key, _ in sel.select(0.0003)] == ["rx"]
        assert calls == [0.0003]  # refused once, then not asked again
    finally:
        sel.close()
        rx.close()
        tx.close()
