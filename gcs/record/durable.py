"""An append-only binary file that survives ``kill -9``: buffered, flushed and fsync'd every second.

Writers append whole records under a lock, so a flush never splits a record; only the kernel can
cut the very last one short if the process dies inside ``write``, and every reader here tolerates
that. The flush period is wall time on purpose: durability is about how much a crash can lose in
real seconds, whatever speed the mission clock runs at.
"""

from __future__ import annotations

import atexit
import logging
import os
import threading
import weakref
from pathlib import Path
from typing import Self

from gcs.record.errors import RecordingError

FLUSH_PERIOD_S = 0.5  # half the one-second loss budget, so a slow fsync still meets it
_MAX_BUFFER = 1 << 16  # flush early when this many bytes wait, bounding memory

log = logging.getLogger(__name__)
_OPEN: weakref.WeakSet[DurableAppender] = weakref.WeakSet()


@atexit.register
def _flush_all_at_exit() -> None:
    # A normal exit that skipped close() (an exception path) still keeps the last half second.
    for appender in list(_OPEN):
        appender.close()


class DurableAppender:
    """Append bytes to ``path``; at most ``flush_period`` wall seconds of data are ever unflushed."""

    def __init__(self, path: str | Path, flush_period: float = FLUSH_PERIOD_S) -> None:
        if not flush_period > 0:
            raise ValueError(f"flush_period must be > 0, got {flush_period!r}")
        self.path = Path(path)
        try:
            self._fd = os.open(
                self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND, 0o644
            )
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot create ({exc.strerror or exc})") from exc
        self._buf = bytearray()
        self._lock = threading.Lock()
        self._closed = False
        self._stop = threading.Event()
        self.bytes_written = 0
        self.error: OSError | None = None
        self._thread = threading.Thread(
            target=_flush_loop,
            args=(weakref.ref(self), self._stop, flush_period),
            name=f"flush:{self.path.name}",
            daemon=True,
        )
        self._thread.start()
        _OPEN.add(self)

    @property
    def failing(self) -> bool:
        """A write failed (disk full, I/O error): nothing more reaches this file."""
        return self.error is not None

    @property
    def closed(self) -> bool:
        return self._closed

    def append(self, data: bytes | bytearray) -> None:
        """Queue one whole record; raises RecordingError once the file is closed or failing."""
        with self._lock:
            if self._closed:
                raise RecordingError(f"{self.path}: already closed")
            if self.error is not None:
                raise RecordingError(f"{self.path}: write failed earlier ({self.error})")
            self._buf += data
            if len(self._buf) >= _MAX_BUFFER:
                self._write_out_locked()

    def flush(self, sync: bool = True) -> None:
        """Hand buffered bytes to the kernel and, with ``sync``, to the disk."""
        with self._lock:
            if self._closed:
                return
            self._write_out_locked()
            fd = self._fd
        if sync:
            try:
                os.fsync(fd)
            except OSError as exc:  # a closed fd after a racing close() is harmless
                if not self._closed:
                    self.error = exc

    def close(self) -> None:
        """Flush, fsync and close; safe to call more than once."""
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=5.0)
        with self._lock:
            if self._closed:
                return
            self._write_out_locked()
            try:
                os.fsync(self._fd)
            except OSError as exc:
                self.error = self.error or exc
            os.close(self._fd)
            self._closed = True

    def _write_out_locked(self) -> None:
        if not self._buf or self.error is not None:
            return
        view = memoryview(self._buf)
        try:
            while view:
                n = os.write(self._fd, view)
                view = view[n:]
                self.bytes_written += n
        except OSError as exc:
            self.error = exc
            log.error("%s: write failed (%s); the rest of this log is lost", self.path, exc)
        finally:
            view.release()
            self._buf.clear()

    def __del__(self) -> None:
        if not getattr(self, "_closed", True):
            self.close()


def _flush_loop(ref: weakref.ref[DurableAppender], stop: threading.Event, period: float) -> None:
    # A weak reference lets an abandoned writer be collected (and closed by __del__).
    while not stop.wait(period):
        appender = ref()
        if appender is None:
            return
        appender.flush(sync=True)
        del appender


class DurableWriter:
    """What every log writer over a ``DurableAppender`` shares: error, flush, close, ``with``."""

    _out: DurableAppender

    @property
    def error(self) -> OSError | None:
        return self._out.error

    def flush(self) -> None:
        self._out.flush()

    def close(self) -> None:
        self._out.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
