"""The pose-source interface: what the control loop reads to know where each vehicle is.

Conventions (the same for every source):

- position: local NED, metres, shape (3,), float64.
- velocity: the same NED frame, metres per second, shape (3,), float64, for the instant
  ``t_capture`` on the same clock; a component is NaN while the source has no estimate
  (a finite-difference source's first sample, or one after a gap of ``VELOCITY_GAP_S``).
  Telemetry sources pass the autopilot's own estimate; sources that measure positions only
  (mocap, the mock) differentiate them over capture times (``differentiated_velocity``).
- attitude: unit quaternion, Hamilton convention, **scalar first** ``(w, x, y, z)``, rotating
  body FRD vectors into NED (``v_ned = q * v_frd * q^-1``); ``None`` when the source has no
  attitude (position-only telemetry).
- times: seconds of the injected ``spacetime.clock`` clock. ``t_capture`` is when the pose was
  measured (mapped to our clock by the source), ``t_received`` when the GCS got it;
  ``t_received - t_capture`` is the latency.

Freshness: the newest sample wins (an older frame arriving late is dropped). A vehicle's
*pose age* is how long ago its pose last carried new information: time since the newest
sample arrived, or, when a source repeats bit-identical values for longer than
``frozen_after`` (a frozen rigid body), time since the values last changed. A vehicle with no
sample has an infinite age. ``is_fresh`` and ``stale_vehicles`` compare that age with a limit.

``PoseBuffer`` implements all of this once; sources own a buffer and feed it with
``publish``. It is single-threaded: sources that receive on other threads hand samples over
to the event loop first.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from types import TracebackType
from typing import Protocol, Self, runtime_checkable

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
LOG = logging.getLogger(__name__)

VELOCITY_GAP_S = 0.5
"""Two samples further apart than this (capture clock s) give no finite-difference velocity."""
VELOCITY_SMOOTHING_S = 0.05
"""Time constant of the first-order filter over finite-difference velocities (clock s): enough
to calm the jitter of arrival-stamped frames, short against the control period's tens of ms."""


@dataclass(frozen=True, slots=True)
class PoseSample:
    """One measured pose of one vehicle (see the module docstring for frames and units)."""

    position_ned: FloatArray
    quaternion_wxyz: FloatArray | None
    t_capture: float
    t_received: float
    frame_number: int
    # Keyword-only and without a default: every source says what it knows of the velocity.
    velocity_ned_m_s: FloatArray = field(kw_only=True)

    def __post_init__(self) -> None:
        # a telemetry source's arrays are float64 (3,) already: then nothing is converted or set
        pos = self.position_ned
        if type(pos) is not np.ndarray or pos.dtype != np.float64:
            pos = np.asarray(pos, dtype=np.float64)
            object.__setattr__(self, "position_ned", pos)
        if pos.shape != (3,):
            raise ValueError(f"position_ned: expected shape (3,), got {pos.shape}")
        vel = self.velocity_ned_m_s
        if type(vel) is not np.ndarray or vel.dtype != np.float64:
            vel = np.asarray(vel, dtype=np.float64)
            object.__setattr__(self, "velocity_ned_m_s", vel)
        if vel.shape != (3,):
            raise ValueError(f"velocity_ned_m_s: expected shape (3,), got {vel.shape}")
        if self.quaternion_wxyz is not None:
            q = np.asarray(self.quaternion_wxyz, dtype=np.float64)
            if q.shape != (4,):
                raise ValueError(f"quaternion_wxyz: expected shape (4,), got {q.shape}")
            object.__setattr__(self, "quaternion_wxyz", q)

    @property
    def latency(self) -> float:
        """Seconds from capture to reception."""
        return self.t_received - self.t_capture

    def same_pose(self, other: PoseSample) -> bool:
        """True when both samples carry bit-identical position and attitude.

        The velocity is not compared: it is the autopilot's own estimate or derived from the
        positions, and a frozen body is one whose measurement stopped changing.
        """
        # compared as Python floats: what np.array_equal does for these fixed shapes (0.0 equals
        # -0.0, NaN equals nothing) at a seventh of its cost on every pose
        if self.position_ned.tolist() != other.position_ned.tolist():
            return False
        if self.quaternion_wxyz is None or other.quaternion_wxyz is None:
            return self.quaternion_wxyz is None and other.quaternion_wxyz is None
        return bool(self.quaternion_wxyz.tolist() == other.quaternion_wxyz.tolist())


UNKNOWN_VELOCITY = np.full(3, np.nan)
"""The velocity of a sample whose source has no estimate (copied by ``PoseSample``)."""


def differentiated_velocity(
    previous: PoseSample | None, position_ned: FloatArray, t_capture: float
) -> FloatArray:
    """The velocity (NED m/s) at ``t_capture`` from positions alone, for position-only sources.

    The finite difference from ``previous`` (the vehicle's newest sample so far) over their
    capture times, smoothed with time constant ``VELOCITY_SMOOTHING_S`` against the previous
    estimate. NaN without a previous sample or after a gap over ``VELOCITY_GAP_S``; a sample
    captured at the same instant as ``previous`` keeps its estimate.
    """
    if previous is None:
        return UNKNOWN_VELOCITY.copy()
    dt = t_capture - previous.t_capture
    if dt <= 0.0:
        return np.array(previous.velocity_ned_m_s)
    if dt > VELOCITY_GAP_S:
        return UNKNOWN_VELOCITY.copy()
    raw = (np.asarray(position_ned, dtype=np.float64) - previous.position_ned) / dt
    before = previous.velocity_ned_m_s
    if not np.all(np.isfinite(before)):
        return raw
    return before + (dt / (VELOCITY_SMOOTHING_S + dt)) * (raw - before)


PoseCallback = Callable[[str, PoseSample], None]
"""Called with ``(vehicle_name, sample)`` for every accepted sample, in the event loop."""


@runtime_checkable
class PoseSource(Protocol):
    """What the control loop needs from any source of vehicle poses."""

    @property
    def vehicles(self) -> tuple[str, ...]:
        """Names of the vehicles this source reports on."""
        ...

    async def start(self) -> None:
        """Connect and begin receiving; raises a clear error (naming host:port) on failure."""
        ...

    async def stop(self) -> None:
        """Stop receiving and release sockets/threads; safe to call twice."""
        ...

    async def __aenter__(self) -> PoseSource: ...

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None: ...

    def latest(self, vehicle: str) -> PoseSample | None:
        """The newest sample for ``vehicle`` (None before the first one)."""
        ...

    def pose_age(self, vehicle: str, now: float) -> float:
        """Seconds since ``vehicle``'s pose last carried new information (inf if never)."""
        ...

    def is_fresh(self, vehicle: str, now: float, max_age: float) -> bool:
        """``pose_age(vehicle, now) <= max_age``."""
        ...

    def stale_vehicles(self, now: float, max_age: float) -> list[str]:
        """Vehicles whose pose age exceeds ``max_age``, in ``vehicles`` order."""
        ...

    def on_pose(self, callback: PoseCallback) -> Callable[[], None]:
        """Register ``callback`` for new samples; returns a function that unregisters it."""
        ...


@dataclass(slots=True)
class _Track:
    latest: PoseSample | None = None
    t_changed: float = -math.inf
    arrivals: deque[float] = field(default_factory=lambda: deque(maxlen=64))
    latencies: deque[float] = field(default_factory=lambda: deque(maxlen=64))
    dropped_old: int = 0


@dataclass(frozen=True, slots=True)
class TrackStats:
    """Live figures for one vehicle (for ``gcs mocap`` and logs)."""

    rate_hz: float
    latency_median_s: float
    samples: int
    dropped_old: int


class PoseBuffer:
    """Newest sample per vehicle, freshness rules and callbacks; the core of every source.

    ``frozen_after``: seconds of bit-identical repeated poses after which the vehicle counts
    as stale (None disables it, e.g. for a deliberately static mock).
    """

    def __init__(self, vehicles: Iterable[str], frozen_after: float | None = None) -> None:
        names = tuple(vehicles)
        if not names:
            raise ValueError("vehicles: at least one vehicle name is required")
        if len(set(names)) != len(names):
            raise ValueError(f"vehicles: duplicate names in {list(names)}")
        if frozen_after is not None and not frozen_after > 0:
            raise ValueError(f"frozen_after: must be > 0 s or None, got {frozen_after!r}")
        self._vehicles = names
        self._frozen_after = frozen_after
        self._tracks: dict[str, _Track] = {n: _Track() for n in names}
        self._callbacks: list[PoseCallback] = []
        self._counts: dict[str, int] = dict.fromkeys(names, 0)
        self.callback_errors = 0

    @property
    def vehicles(self) -> tuple[str, ...]:
        return self._vehicles

    @property
    def frozen_after(self) -> float | None:
        return self._frozen_after

    def _track(self, vehicle: str) -> _Track:
        try:
            return self._tracks[vehicle]
        except KeyError:
            raise KeyError(
                f"vehicle {vehicle!r} is not known to this pose source "
                f"(known: {', '.join(self._vehicles)})"
            ) from None

    def publish(self, vehicle: str, sample: PoseSample) -> bool:
        """Offer a sample; returns False (and drops it) when it is older than the newest."""
        tr = self._track(vehicle)
        prev = tr.latest
        if prev is not None and sample.t_capture < prev.t_capture:
            tr.dropped_old += 1
            return False
        if prev is None or not sample.same_pose(prev):
            tr.t_changed = sample.t_received
        tr.latest = sample
        tr.arrivals.append(sample.t_received)
        tr.latencies.append(sample.latency)
        self._counts[vehicle] += 1
        for cb in tuple(self._callbacks):
            try:
                cb(vehicle, sample)
            except Exception:
                # A failing consumer must not take the source down with it (the call comes
                # from inside the mocap client's receive path) nor starve the others.
                self.callback_errors += 1
                LOG.exception("pose callback %r failed for %s", cb, vehicle)
        return True

    def latest(self, vehicle: str) -> PoseSample | None:
        return self._track(vehicle).latest

    def pose_age(self, vehicle: str, now: float) -> float:
        tr = self._track(vehicle)
        if tr.latest is None:
            return math.inf
        since_received = now - tr.latest.t_received
        if self._frozen_after is not None:
            since_changed = now - tr.t_changed
            if since_changed > self._frozen_after:
                return max(since_received, since_changed)
        return since_received

    def is_fresh(self, vehicle: str, now: float, max_age: float) -> bool:
        return self.pose_age(vehicle, now) <= max_age

    def stale_vehicles(self, now: float, max_age: float) -> list[str]:
        return [v for v in self._vehicles if not self.is_fresh(v, now, max_age)]

    def on_pose(self, callback: PoseCallback) -> Callable[[], None]:
        self._callbacks.append(callback)

        def unregister() -> None:
            if callback in self._callbacks:
                self._callbacks.remove(callback)

        return unregister

    def stats(self, vehicle: str) -> TrackStats:
        """Arrival rate over the last samples and median latency."""
        tr = self._track(vehicle)
        arr = tr.arrivals
        rate = (len(arr) - 1) / (arr[-1] - arr[0]) if len(arr) >= 2 and arr[-1] > arr[0] else 0.0
        lat = float(np.median(tr.latencies)) if tr.latencies else math.nan
        return TrackStats(rate, lat, self._counts[vehicle], tr.dropped_old)


class BufferedPoseSource:
    """Base for sources that keep their samples in a ``PoseBuffer`` (``self.buffer``).

    Subclasses implement ``start`` and ``stop``; everything read-side is delegated here so
    every source answers freshness questions identically.
    """

    def __init__(self, buffer: PoseBuffer) -> None:
        self.buffer = buffer

    @property
    def vehicles(self) -> tuple[str, ...]:
        return self.buffer.vehicles

    async def start(self) -> None:
        raise NotImplementedError

    async def stop(self) -> None:
        raise NotImplementedError

    async def __aenter__(self) -> Self:
        await self.start()
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        await self.stop()

    def latest(self, vehicle: str) -> PoseSample | None:
        return self.buffer.latest(vehicle)

    def pose_age(self, vehicle: str, now: float) -> float:
        return self.buffer.pose_age(vehicle, now)

    def is_fresh(self, vehicle: str, now: float, max_age: float) -> bool:
        return self.buffer.is_fresh(vehicle, now, max_age)

    def stale_vehicles(self, now: float, max_age: float) -> list[str]:
        return self.buffer.stale_vehicles(now, max_age)

    def on_pose(self, callback: PoseCallback) -> Callable[[], None]:
        return self.buffer.on_pose(callback)

    def stats(self, vehicle: str) -> TrackStats:
        return self.buffer.stats(vehicle)
