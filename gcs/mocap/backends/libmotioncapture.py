"""Vicon and VRPN through libmotioncapture (PyPI ``motioncapture``), in a child process.

``motioncapture.connect`` and ``waitForNextFrame`` block in C++ without a timeout and
without releasing the GIL, so neither the event loop nor a thread can bound them. They run
in a spawned process (``_mc_worker``); frames come back over a pipe, read by a daemon
thread that hands each to the event loop. A connect that does not answer within the
timeout kills the process and raises MocapConnectError naming host:port. If the server
vanishes mid-stream the child stays blocked, no frames arrive and the bodies go stale,
which is what the control loop's failsafe needs to see; ``close`` kills the child.
The library gives no capture timestamp, so frames are stamped on arrival.
"""

from __future__ import annotations

import asyncio
import contextlib
import multiprocessing
import threading
import time
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from typing import Any

import numpy as np

from gcs.mocap.backends import _mc_worker
from gcs.mocap.backends.base import (
    BodyFrame,
    FrameHandler,
    MocapConnectError,
    MocapFrame,
    rotation_from_wxyz,
)

POLL_S = 0.1


def frame_from_bodies(frame_number: int, bodies: list[Any]) -> MocapFrame:
    """A frame from the worker's ``[(name, (x, y, z), (w, x, y, z)), ...]``."""
    out = []
    for name, pos, quat in bodies:
        rotation = rotation_from_wxyz(quat)
        if rotation is not None:  # libmotioncapture reports lost bodies with junk attitude
            out.append(BodyFrame(str(name), np.asarray(pos, dtype=np.float64), rotation))
    return MocapFrame(frame_number, None, tuple(out))


class LibMotionCaptureBackend:
    """A libmotioncapture connection (``kind`` = ``vicon`` or ``vrpn``)."""

    def __init__(self, kind: str, host: str, port: int) -> None:
        self.kind = kind
        self.host = host
        self.port = port
        self._proc: BaseProcess | None = None
        self._conn: Connection | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._frame = 0

    @property
    def address(self) -> str:
        return f"{self.kind} {self.host}:{self.port}"

    @property
    def connected(self) -> bool:
        return self._proc is not None and self._proc.is_alive()

    async def connect(self, timeout: float) -> list[str] | None:
        ctx = multiprocessing.get_context("spawn")
        parent, child = ctx.Pipe(duplex=False)
        proc = ctx.Process(
            target=_mc_worker.run,
            args=(child, self.kind, f"{self.host}:{self.port}"),
            name=f"mocap {self.kind}",
            daemon=True,
        )
        proc.start()
        child.close()
        self._proc, self._conn = proc, parent
        deadline = time.monotonic() + timeout
        reply: Any = None
        while time.monotonic() < deadline:
            if parent.poll(0):
                try:
                    reply = parent.recv()
                except EOFError:
                    reply = ("error", "the worker process exited")
                break
            if not proc.is_alive():
                reply = ("error", f"the worker process exited with code {proc.exitcode}")
                break
            await asyncio.sleep(0.02)
        if reply is None or reply[0] != "ok":
            await self.close()
            why = f"no answer within {timeout:g} s" if reply is None else str(reply[1])
            raise MocapConnectError(f"{self.address}: {why}")
        return None

    def _read(self, loop: asyncio.AbstractEventLoop, on_frame: FrameHandler) -> None:
        conn = self._conn
        while conn is not None and not self._stop.is_set():
            try:
                if not conn.poll(POLL_S):
                    continue
                msg = conn.recv()
            except (EOFError, OSError):
                return  # worker gone: bodies go stale
            if msg[0] != "frame":
                return
            self._frame += 1
            frame = frame_from_bodies(self._frame, msg[1])
            try:
                loop.call_soon_threadsafe(on_frame, frame)
            except RuntimeError:
                return  # event loop closed

    async def start(self, on_frame: FrameHandler) -> None:
        if self._conn is None:
            raise MocapConnectError(f"{self.address}: start() before connect()")
        self._stop.clear()
        self._thread = threading.Thread(
            target=self._read,
            args=(asyncio.get_running_loop(), on_frame),
            name=f"mocap {self.kind} reader",
            daemon=True,
        )
        self._thread.start()

    async def close(self) -> None:
        self._stop.set()
        thread, self._thread = self._thread, None
        if thread is not None:
            await asyncio.to_thread(thread.join, 2 * POLL_S + 0.5)
        proc, self._proc = self._proc, None
        if proc is not None:
            proc.kill()
            await asyncio.to_thread(proc.join, 2.0)
        conn, self._conn = self._conn, None
        if conn is not None:
            with contextlib.suppress(OSError):
                conn.close()
