"""What every mocap backend provides, and the thread-plus-timeout wrapper for blocking clients.

Frames are in the mocap system's own axes: positions in metres, attitude as the 3x3 rotation
of the rigid body's axes in the mocap world. Only tracked bodies appear in a frame; a body
the system lost is simply absent (it then goes stale in the pose buffer).
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spacetime.frames import quat_to_matrix

T = TypeVar("T")


class MocapConnectError(ConnectionError):
    """The mocap server could not be reached or refused us; the message names host:port."""


@dataclass(frozen=True, slots=True)
class BodyFrame:
    """One tracked rigid body in one frame (mocap axes, metres)."""

    name: str
    position_m: NDArray[np.float64]
    rotation: NDArray[np.float64] | None


@dataclass(frozen=True, slots=True)
class MocapFrame:
    """One frame from the server; ``timestamp_s`` is on the server's clock (None if absent).

    ``latency_s``: how old the frame already was when the server sent it (exposure to
    transmit), when the protocol says so (NatNet's own stamps); None otherwise.
    """

    frame_number: int
    timestamp_s: float | None
    bodies: tuple[BodyFrame, ...]
    latency_s: float | None = None


FrameHandler = Callable[[MocapFrame], None]


def rotation_from_wxyz(q_wxyz: ArrayLike) -> NDArray[np.float64] | None:
    """Rotation matrix of a library's quaternion, or None when it is not a rotation (zero/NaN)."""
    q = np.asarray(q_wxyz, dtype=np.float64)
    n = float(q @ q) if q.shape == (4,) else math.nan
    if not (math.isfinite(n) and n > 1e-12):
        return None
    return quat_to_matrix(q)


class MocapBackend(Protocol):
    """A connection to one mocap server."""

    @property
    def address(self) -> str:
        """``system host:port`` for messages."""
        ...

    @property
    def connected(self) -> bool: ...

    async def connect(self, timeout: float) -> list[str] | None:
        """Connect within ``timeout`` s; returns the rigid-body names the server knows
        (None when the protocol only reveals them with the frames). Raises MocapConnectError."""
        ...

    async def start(self, on_frame: FrameHandler) -> None:
        """Begin streaming; ``on_frame`` is always called in the event loop's thread."""
        ...

    async def close(self) -> None:
        """Stop streaming and disconnect; safe to call twice."""
        ...


async def run_blocking(fn: Callable[[], T], timeout: float, what: str) -> T:
    """Run a blocking library call in a daemon thread; raise MocapConnectError after ``timeout``.

    Some client libraries block without a timeout of their own. On time-out the thread is
    abandoned (daemon: it cannot keep the process alive) and the GCS carries on.
    """
    loop = asyncio.get_running_loop()
    fut: asyncio.Future[T] = loop.create_future()

    def deliver(ok: bool, value: object) -> None:
        if fut.done():
            return
        if ok:
            fut.set_result(value)  # type: ignore[arg-type]
        else:
            assert isinstance(value, BaseException)
            fut.set_exception(value)

    def body() -> None:
        try:
            result: object = fn()
            ok = True
        except BaseException as exc:  # handed to the awaiting task
            result, ok = exc, False
        # RuntimeError: the loop closed while we were blocked; nobody is waiting any more.
        with contextlib.suppress(RuntimeError):
            loop.call_soon_threadsafe(deliver, ok, result)

    threading.Thread(target=body, name=f"mocap-connect {what}", daemon=True).start()
    try:
        return await asyncio.wait_for(fut, timeout)
    except TimeoutError:
        raise MocapConnectError(f"{what}: no answer within {timeout:g} s") from None
