"""Frame conversion between a motion-capture system's axes and local NED: the one place.

A mocap world frame is right-handed and described by two of its axes:

- ``up_axis``: the axis pointing up, ``"y"`` (OptiTrack Motive's default) or ``"z"``
  (Qualisys QTM and Vicon default).
- ``forward_axis``: the signed mocap axis that points to the arena's *north* (NED x), e.g.
  ``"x"`` or ``"-z"``; it must be horizontal (perpendicular to ``up_axis``).

Then ``north = forward``, ``down = -up`` and ``east = down x north``; the rows of
``ned_from_mocap`` are those three unit vectors in mocap coordinates, so
``p_ned = R @ p_mocap``. With Y-up and forward ``x`` this is the mapping PX4's
documentation gives for OptiTrack (``x_ned = x, y_ned = z, z_ned = -y``); with Z-up and
forward ``x`` it is FLU to FRD (``x, -y, -z``).

Attitude: mocap systems report the rotation of the rigid body's own axes in the mocap
world. Rigid bodies are assumed to be defined (in QTM/Motive/Tracker) with the vehicle level
and facing north, so their body axes coincide with the world axes at that moment; the body
FRD -> NED rotation is then ``R @ R_mocap_body @ R.T``.

Quaternions are Hamilton, **scalar first** ``(w, x, y, z)`` everywhere in the GCS.
What each library hands over: qtm-rt gives a 3x3 rotation matrix as 9 floats stored column
by column; natnet (OptiTrack) gives ``(qx, qy, qz, qw)`` (scalar last); libmotioncapture
(``motioncapture``) gives a Quaternion object with ``.w .x .y .z``; scipy's ``Rotation``
uses scalar last. Converters for each live here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
UpAxis = Literal["y", "z"]
SignedAxis = Literal["x", "-x", "y", "-y", "z", "-z"]

_AXIS = {"x": 0, "y": 1, "z": 2}


def _unit(axis: str) -> FloatArray:
    sign = -1.0 if axis.startswith("-") else 1.0
    name = axis.lstrip("+-")
    if name not in _AXIS:
        raise ValueError(f"axis {axis!r}: expected one of x, y, z with an optional '-'")
    v = np.zeros(3)
    v[_AXIS[name]] = sign
    return v


def ned_from_mocap(up_axis: str, forward_axis: str) -> FloatArray:
    """The 3x3 rotation taking mocap-world coordinates to NED (``p_ned = R @ p_mocap``)."""
    up = _unit(up_axis)
    north = _unit(forward_axis)
    if abs(float(up @ north)) > 0.5:
        raise ValueError(
            f"forward_axis {forward_axis!r} must be horizontal: it is parallel to "
            f"up_axis {up_axis!r}"
        )
    down = -up
    east = np.cross(down, north)
    return np.vstack([north, east, down])


def _as_vec(v: ArrayLike, n: int, name: str) -> FloatArray:
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {a.shape}")
    return a


def _as_matrix(m: ArrayLike, name: str) -> FloatArray:
    a = np.asarray(m, dtype=np.float64)
    if a.shape != (3, 3):
        raise ValueError(f"{name}: expected shape (3, 3), got {a.shape}")
    return a


# --- quaternion <-> matrix (scalar first) -------------------------------------------------


def quat_to_matrix(q_wxyz: ArrayLike) -> FloatArray:
    """Rotation matrix of a (not necessarily normalised) quaternion ``(w, x, y, z)``."""
    q = _as_vec(q_wxyz, 4, "q_wxyz")
    n = float(q @ q)
    if not n > 0 or not math.isfinite(n):
        raise ValueError(f"q_wxyz: not a usable quaternion: {q.tolist()}")
    w, x, y, z = q / math.sqrt(n)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(m: ArrayLike) -> FloatArray:
    """Unit quaternion ``(w, x, y, z)`` with ``w >= 0`` of a rotation matrix (Shepperd)."""
    r = _as_matrix(m, "m")
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = np.array(
            [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
        )
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = np.array(
            [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
        )
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = np.array(
            [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
        )
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = np.array(
            [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
        )
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def quat_to_euler_rpy(q_wxyz: ArrayLike) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in radians, aerospace Z-Y-X order, as MAVLink messages carry them."""
    r = quat_to_matrix(q_wxyz)
    pitch = -math.asin(max(-1.0, min(1.0, float(r[2, 0]))))
    roll = math.atan2(float(r[2, 1]), float(r[2, 2]))
    yaw = math.atan2(float(r[1, 0]), float(r[0, 0]))
    return roll, pitch, yaw


# --- library formats ----------------------------------------------------------------------


def qtm_matrix(rotation9: Sequence[float]) -> FloatArray:
    """qtm-rt's 9 rotation floats (column by column) as a 3x3 matrix."""
    a = np.asarray(rotation9, dtype=np.float64)
    if a.shape != (9,):
        raise ValueError(f"rotation9: expected 9 values, got shape {a.shape}")
    return a.reshape(3, 3, order="F")


def qtm_rotation9(m: ArrayLike) -> list[float]:
    """A 3x3 matrix as the 9 floats QTM sends (column by column)."""
    return [float(v) for v in _as_matrix(m, "m").reshape(9, order="F")]


def quat_from_xyzw(q_xyzw: Sequence[float]) -> FloatArray:
    """natnet / scipy order ``(x, y, z, w)`` to ``(w, x, y, z)``."""
    x, y, z, w = _as_vec(q_xyzw, 4, "q_xyzw")
    return np.array([w, x, y, z])


# --- mocap <-> NED --------------------------------------------------------------------------


class FrameConverter:
    """Converts poses between one mocap world frame and NED (positions in metres)."""

    def __init__(self, up_axis: str, forward_axis: str) -> None:
        self.up_axis = up_axis
        self.forward_axis = forward_axis
        self.r = ned_from_mocap(up_axis, forward_axis)

    def position_to_ned(self, p_mocap: ArrayLike) -> FloatArray:
        return self.r @ _as_vec(p_mocap, 3, "p_mocap")

    def position_from_ned(self, p_ned: ArrayLike) -> FloatArray:
        return self.r.T @ _as_vec(p_ned, 3, "p_ned")

    def rotation_to_ned(self, r_mocap_body: ArrayLike) -> FloatArray:
        """Body-in-mocap rotation matrix to the body FRD -> NED quaternion ``(w, x, y, z)``."""
        rm = _as_matrix(r_mocap_body, "r_mocap_body")
        return matrix_to_quat(self.r @ rm @ self.r.T)

    def quat_to_ned(self, q_mocap_wxyz: ArrayLike) -> FloatArray:
        return self.rotation_to_ned(quat_to_matrix(q_mocap_wxyz))

    def rotation_from_ned(self, q_ned_wxyz: ArrayLike) -> FloatArray:
        """Body FRD -> NED quaternion to the rigid body's rotation matrix in mocap axes."""
        return self.r.T @ quat_to_matrix(q_ned_wxyz) @ self.r
