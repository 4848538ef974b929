"""Forward each vehicle's mocap pose to that vehicle's autopilot as external vision.

PX4's EKF2 fuses external vision from VISION_POSITION_ESTIMATE or from ODOMETRY with
``frame_id = MAV_FRAME_LOCAL_FRD`` (not ATT_POS_MOCAP); ArduPilot's EKF3 takes either too.
The arena frame is NED-like but its x axis is the arena's "north", not true north, which is
exactly what LOCAL_FRD declares. Each message is sent through ``send(vehicle, msg)`` to the
one vehicle whose pose it is (routing is the link layer's job: one link per vehicle).

Timing: forwarding is driven by new pose samples (no extra timer latency) and limited per
vehicle to ``rate_hz`` (a frame is forwarded when at least 80 % of the period has passed,
so 100 Hz mocap gives an even 50 Hz and jitter does not halve the rate). Stale or frozen
poses are never forwarded: the autopilot must see the gap and fall back. ``time_usec`` is
the capture time: by default in UNIX microseconds on the GCS clock; with ``stamp`` (the mission
runner passes the links' ``gcs.link.vehicle_clock``) in each vehicle's own clock once TIMESYNC
has measured it.
The reset counter goes up when a vehicle's pose comes back after being stale, telling the
EKF to expect a jump. Covariance: diagonal from ``position_std_m`` / ``attitude_std_rad``
(upper-triangle row-major, 21 floats); unknown velocity is NaN with NaN covariance.
SET_GPS_GLOBAL_ORIGIN goes once to each vehicle at start when an origin is configured
(ArduPilot cannot start its EKF without one; PX4 needs it for global position).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

# Importing anything under gcs runs gcs/__init__, which sets MAVLINK20=1 before pymavlink.
from pymavlink.dialects.v20 import common as mavlink

from gcs.config.mocap import ForwardKind, MocapConfig, Origin
from gcs.pose.source import PoseSample, PoseSource
from spacetime.clock import Clock
from spacetime.frames import quat_to_euler_rpy

LOG = logging.getLogger(__name__)

Sender = Callable[[str, mavlink.MAVLink_message], None]
"""``send(vehicle_name, message)``: deliver one MAVLink message to one vehicle."""

# Indices of the diagonal in a 6x6 upper triangle stored row by row (21 floats).
_DIAG = (0, 6, 11, 15, 18, 20)
_NAN21 = [math.nan] + [0.0] * 20
RATE_SLACK = 0.8


def covariance_21(position_std: float, attitude_std: float) -> list[float]:
    """Upper-triangular 6x6 covariance (x, y, z, roll, pitch, yaw) with a diagonal only."""
    cov = [0.0] * 21
    for k, i in enumerate(_DIAG):
        cov[i] = position_std**2 if k < 3 else attitude_std**2
    return cov


@dataclass
class _VehicleState:
    last_sent: float = -math.inf
    last_frame: int = -1
    last_fresh: float = -math.inf
    was_stale: bool = True
    ever_sent: bool = False
    reset_counter: int = 0
    sent: int = 0
    errors: int = 0


class PoseForwarder:
    """Sends each vehicle's fresh poses to that vehicle only, at a bounded rate."""

    def __init__(
        self,
        source: PoseSource,
        send: Sender,
        clock: Clock,
        *,
        kind: ForwardKind = "odometry",
        rate_hz: float = 50.0,
        stale_after_s: float = 0.2,
        position_std_m: float = 0.005,
        attitude_std_rad: float = 0.02,
        origin: Origin | None = None,
        sysids: Mapping[str, int] | None = None,
        stamp: Callable[[str, float], int] | None = None,
    ) -> None:
        if not 0 < rate_hz <= 100:
            raise ValueError(f"rate_hz: must be in (0, 100], got {rate_hz!r}")
        if origin is not None and sysids is None:
            raise ValueError("sysids: needed to address SET_GPS_GLOBAL_ORIGIN to each vehicle")
        self._source = source
        self._send = send
        self._clock = clock
        self.kind = kind
        self._min_interval = RATE_SLACK / rate_hz
        self._stale_after = stale_after_s
        self._cov = covariance_21(position_std_m, attitude_std_rad)
        self._origin = origin
        self._sysids = dict(sysids or {})
        self._stamp = stamp
        self._state = {v: _VehicleState() for v in source.vehicles}
        self._unregister: Callable[[], None] | None = None

    @classmethod
    def from_config(
        cls,
        config: MocapConfig,
        source: PoseSource,
        send: Sender,
        clock: Clock,
        sysids: Mapping[str, int] | None = None,
        stamp: Callable[[str, float], int] | None = None,
    ) -> PoseForwarder:
        return cls(
            source,
            send,
            clock,
            kind=config.forward,
            rate_hz=config.rate_hz,
            stale_after_s=config.stale_after_s,
            position_std_m=config.position_std_m,
            attitude_std_rad=config.attitude_std_rad,
            origin=config.origin,
            sysids=sysids,
            stamp=stamp,
        )

    # --- lifecycle ----------------------------------------------------------------------

    def start(self) -> None:
        """Send the EKF origin (if configured) and begin forwarding new samples."""
        if self._unregister is not None:
            return
        if self._origin is not None:
            self.send_origin()
        self._unregister = self._source.on_pose(self._on_pose)

    def stop(self) -> None:
        if self._unregister is not None:
            self._unregister()
            self._unregister = None

    def send_origin(self) -> None:
        """SET_GPS_GLOBAL_ORIGIN to every vehicle, each addressed to its own sysid."""
        o = self._origin
        if o is None:
            return
        usec = round(self._clock.wall() * 1e6)
        for vehicle in self._state:
            if vehicle not in self._sysids:
                raise ValueError(f"sysids: no system id for vehicle {vehicle!r}")
            msg = mavlink.MAVLink_set_gps_global_origin_message(
                self._sysids[vehicle],
                round(o.lat * 1e7),
                round(o.lon * 1e7),
                round(o.alt * 1000),
                usec,
            )
            self._deliver(vehicle, msg)

    # --- forwarding ---------------------------------------------------------------------

    def _on_pose(self, vehicle: str, sample: PoseSample) -> None:
        st = self._state.get(vehicle)
        if st is None:
            return
        now = self._clock.now()
        if not self._source.is_fresh(vehicle, now, self._stale_after):
            st.was_stale = True
            return
        if now - st.last_fresh > self._stale_after:
            st.was_stale = True  # a silent gap: no sample at all for longer than the limit
        st.last_fresh = now
        if now - st.last_sent < self._min_interval or sample.frame_number == st.last_frame:
            return
        if st.was_stale and st.ever_sent:
            st.reset_counter = (st.reset_counter + 1) % 256
        st.was_stale = False
        msg = self.build(sample, st.reset_counter, vehicle)
        st.last_sent, st.last_frame, st.ever_sent = now, sample.frame_number, True
        if self._deliver(vehicle, msg):
            st.sent += 1
        else:
            st.errors += 1

    def _deliver(self, vehicle: str, msg: mavlink.MAVLink_message) -> bool:
        try:
            self._send(vehicle, msg)
        except Exception as exc:  # a broken link must not stop the other vehicles' poses
            LOG.warning("mocap forward to %s failed: %s", vehicle, exc)
            return False
        return True

    def capture_usec(self, sample: PoseSample, vehicle: str | None = None) -> int:
        """The sample's capture time for ``vehicle``: ``stamp``'s, else UNIX microseconds."""
        if self._stamp is not None and vehicle is not None:
            return self._stamp(vehicle, sample.t_capture)
        return round((self._clock.wall() - (self._clock.now() - sample.t_capture)) * 1e6)

    def build(
        self, sample: PoseSample, reset_counter: int = 0, vehicle: str | None = None
    ) -> mavlink.MAVLink_message:
        """The MAVLink message carrying ``sample`` to ``vehicle`` (no I/O)."""
        x, y, z = (float(v) for v in sample.position_ned)
        usec = self.capture_usec(sample, vehicle)
        q = sample.quaternion_wxyz
        if self.kind == "vision_position_estimate":
            roll, pitch, yaw = (math.nan,) * 3 if q is None else quat_to_euler_rpy(q)
            return mavlink.MAVLink_vision_position_estimate_message(
                usec, x, y, z, roll, pitch, yaw, self._cov, reset_counter
            )
        quat = [math.nan, 0.0, 0.0, 0.0] if q is None else [float(v) for v in q]
        return mavlink.MAVLink_odometry_message(
            usec,
            mavlink.MAV_FRAME_LOCAL_FRD,
            mavlink.MAV_FRAME_BODY_FRD,
            x,
            y,
            z,
            quat,
            math.nan,
            math.nan,
            math.nan,
            math.nan,
            math.nan,
            math.nan,
            self._cov,
            _NAN21,
            reset_counter,
            mavlink.MAV_ESTIMATOR_TYPE_MOCAP,
            100,
        )

    def counts(self, vehicle: str) -> tuple[int, int, int]:
        """(messages sent, send errors, reset counter) for ``vehicle``."""
        st = self._state[vehicle]
        return st.sent, st.errors, st.reset_counter


def check_forwarding_links(
    bodies: Mapping[str, str], links: Mapping[str, str], sysids: Mapping[str, int]
) -> None:
    """Refuse to forward when two tracked vehicles share one link URL.

    VISION_POSITION_ESTIMATE and ODOMETRY carry no target system: on a shared link every
    autopilot would fuse every vehicle's pose. ``links``/``sysids`` are keyed by vehicle name.
    Raises ValueError naming the vehicles and the URL.
    """
    by_url: dict[str, list[str]] = {}
    for vehicle in bodies:
        if vehicle not in links or vehicle not in sysids:
            raise ValueError(f"mocap.bodies.{vehicle}: no such vehicle in the mission")
        by_url.setdefault(links[vehicle], []).append(vehicle)
    for url, names in by_url.items():
        if len(names) > 1:
            raise ValueError(
                f"vehicles {', '.join(names)} share link {url}: external-vision messages have "
                "no target system, so each tracked vehicle needs a link of its own to forward"
            )
