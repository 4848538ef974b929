"""Vicon and VRPN through libmotioncapture (PyPI ``motioncapture``).

``motioncapture.connect(kind, {"hostname": "host:port"})`` and ``waitForNextFrame()`` both
block with no timeout of their own: connect runs under ``run_blocking`` (thread + timeout)
and frames are read by a daemon thread that hands each one to the event loop. If the server
vanishes mid-stream the reader may stay blocked; the bodies then go stale, which is what the
control loop's failsafe needs to see. The library gives no capture timestamp, so frames are
stamped on arrival. Its quaternions are objects with ``.w .x .y .z``.
"""

from __future__ import annotations

import asyncio
import threading
from typing import Any

import numpy as np

from gcs.mocap.backends.base import (
    BodyFrame,
    FrameHandler,
    MocapConnectError,
    MocapFrame,
    run_blocking,
)
from gcs.mocap.frames import quat_to_matrix


def _import() -> Any:
    try:
        import motioncapture
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise MocapConnectError(f"the 'motioncapture' package is not installed ({exc})") from None
    return motioncapture


class LibMotionCaptureBackend:
    """A libmotioncapture connection (``kind`` = ``vicon`` or ``vrpn``)."""

    def __init__(self, kind: str, host: str, port: int) -> None:
        self.kind = kind
        self.host = host
        self.port = port
        self._mc: Any = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._frame = 0

    @property
    def address(self) -> str:
        return f"{self.kind} {self.host}:{self.port}"

    @property
    def connected(self) -> bool:
        return self._mc is not None

    async def connect(self, timeout: float) -> list[str] | None:
        lib = _import()
        args = {"hostname": f"{self.host}:{self.port}"}
        try:
            self._mc = await run_blocking(
                lambda: lib.connect(self.kind, args), timeout, self.address
            )
        except MocapConnectError:
            raise
        except Exception as exc:
            raise MocapConnectError(f"{self.address}: {exc}") from None
        return None

    def _read(self, loop: asyncio.AbstractEventLoop, on_frame: FrameHandler) -> None:
        mc = self._mc
        while not self._stop.is_set() and mc is not None:
            try:
                mc.waitForNextFrame()
                items = list(mc.rigidBodies.items())
            except Exception:
                return  # connection gone: bodies go stale
            self._frame += 1
            bodies = tuple(
                BodyFrame(
                    str(name),
                    np.asarray(body.position, dtype=np.float64),
                    quat_to_matrix(
                        [body.rotation.w, body.rotation.x, body.rotation.y, body.rotation.z]
                    ),
                )
                for name, body in items
            )
            frame = MocapFrame(self._frame, None, bodies)
            try:
                loop.call_soon_threadsafe(on_frame, frame)
            except RuntimeError:
                return  # event loop closed

    async def start(self, on_frame: FrameHandler) -> None:
        if self._mc is None:
            raise MocapConnectError(f"{self.address}: start() before connect()")
        self._stop.clear()
        loop = asyncio.get_running_loop()
        self._thread = threading.Thread(
            target=self._read, args=(loop, on_frame), name=f"mocap {self.kind}", daemon=True
        )
        self._thread.start()

    async def close(self) -> None:
        self._stop.set()
        self._mc = None
        # The reader may be blocked inside waitForNextFrame; it is a daemon thread and exits
        # on its next frame or with the process.
        self._thread = None
