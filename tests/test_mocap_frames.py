"""Mocap axes <-> NED: rotations are proper, round trips hold, known axes land where they must."""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from spacetime.frames import (
    FrameConverter,
    matrix_to_quat,
    ned_from_mocap,
    qtm_matrix,
    qtm_rotation9,
    quat_from_xyzw,
    quat_to_euler_rpy,
    quat_to_matrix,
)

UPS = ["y", "z"]
FORWARDS = ["x", "-x", "y", "-y", "z", "-z"]
CONVENTIONS = [(u, f) for u, f in itertools.product(UPS, FORWARDS) if f.lstrip("-") != u]

vec3 = st.lists(st.floats(-50, 50, allow_nan=False), min_size=3, max_size=3).map(np.array)
quats = (
    st.lists(st.floats(-1, 1, allow_nan=False), min_size=4, max_size=4)
    .map(np.array)
    .filter(lambda q: float(np.linalg.norm(q)) > 0.1)
)
conventions = st.sampled_from(CONVENTIONS)


@pytest.mark.parametrize(("up", "forward"), CONVENTIONS)
def test_every_convention_is_a_proper_rotation(up: str, forward: str) -> None:
    r = ned_from_mocap(up, forward)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_forward_parallel_to_up_is_rejected_with_both_names() -> None:
    with pytest.raises(ValueError, match=r"forward_axis '-y'.*up_axis 'y'"):
        ned_from_mocap("y", "-y")
    with pytest.raises(ValueError, match="axis 'w'"):
        ned_from_mocap("z", "w")


def test_known_axes_optitrack_y_up() -> None:
    conv = FrameConverter("y", "x")
    # PX4's documented OptiTrack mapping: x_ned = x, y_ned = z, z_ned = -y.
    np.testing.assert_allclose(conv.position_to_ned([1.0, 2.0, 3.0]), [1.0, 3.0, -2.0])
    # Mocap "up" is NED "up" (negative down) whichever forward axis is chosen.
    for fwd in ["x", "-x", "z", "-z"]:
        np.testing.assert_allclose(FrameConverter("y", fwd).position_to_ned([0, 1, 0]), [0, 0, -1])


def test_known_axes_qualisys_z_up() -> None:
    conv = FrameConverter("z", "x")
    np.testing.assert_allclose(conv.position_to_ned([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])
    # A body yawed +90 deg about mocap up (counter-clockwise seen from above, FLU) faces
    # west in NED: yaw -90 deg.
    r_body = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    _, _, yaw = quat_to_euler_rpy(conv.rotation_to_ned(r_body))
    assert np.degrees(yaw) == pytest.approx(-90.0)


def test_level_body_defined_facing_north_is_identity() -> None:
    for up, fwd in CONVENTIONS:
        q = FrameConverter(up, fwd).rotation_to_ned(np.eye(3))
        np.testing.assert_allclose(q, [1, 0, 0, 0], atol=1e-12)


@given(conventions, vec3)
def test_position_round_trip_and_norm(conv_axes: tuple[str, str], p: np.ndarray) -> None:
    conv = FrameConverter(*conv_axes)
    ned = conv.position_to_ned(p)
    assert np.linalg.norm(ned) == pytest.approx(np.linalg.norm(p), abs=1e-9)
    np.testing.assert_allclose(conv.position_from_ned(ned), p, atol=1e-9)


@given(conventions, quats)
def test_attitude_round_trip(conv_axes: tuple[str, str], q: np.ndarray) -> None:
    conv = FrameConverter(*conv_axes)
    r_mocap = conv.rotation_from_ned(q)
    q_back = conv.rotation_to_ned(r_mocap)
    qn = q / np.linalg.norm(q)
    # q and -q are the same rotation.
    assert min(np.linalg.norm(q_back - qn), np.linalg.norm(q_back + qn)) < 1e-9


@given(conventions, quats, vec3)
def test_rotating_a_vector_commutes_with_the_frame_change(
    conv_axes: tuple[str, str], q: np.ndarray, v_body: np.ndarray
) -> None:
    """A body vector seen in mocap then converted equals the converted pose applied in NED."""
    conv = FrameConverter(*conv_axes)
    r_mocap = quat_to_matrix(q)
    v_mocap_world = r_mocap @ v_body  # body axes coincide with world axes when defined
    q_ned = conv.quat_to_ned(q)
    v_ned_expected = conv.position_to_ned(v_mocap_world)
    v_body_frd = conv.position_to_ned(v_body)
    np.testing.assert_allclose(quat_to_matrix(q_ned) @ v_body_frd, v_ned_expected, atol=1e-9)


@given(quats)
def test_matrix_quat_agree_with_scipy(q: np.ndarray) -> None:
    qn = q / np.linalg.norm(q)
    expected = Rotation.from_quat([qn[1], qn[2], qn[3], qn[0]]).as_matrix()  # scipy: xyzw
    np.testing.assert_allclose(quat_to_matrix(q), expected, atol=1e-12)
    back = matrix_to_quat(expected)
    assert back[0] >= 0
    assert min(np.linalg.norm(back - qn), np.linalg.norm(back + qn)) < 1e-9


@given(quats)
def test_euler_matches_scipy_zyx(q: np.ndarray) -> None:
    qn = q / np.linalg.norm(q)
    rot = Rotation.from_quat([qn[1], qn[2], qn[3], qn[0]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy warns at gimbal lock, skipped below
        yaw, pitch, roll = rot.as_euler("ZYX")
    r, p, y = quat_to_euler_rpy(qn)
    if abs(abs(pitch) - np.pi / 2) > 1e-3:  # away from gimbal lock
        diff = np.array([r, p, y]) - np.array([roll, pitch, yaw])
        wrapped = (diff + np.pi) % (2 * np.pi) - np.pi  # +pi and -pi are the same angle
        np.testing.assert_allclose(wrapped, 0.0, atol=1e-7)


@given(quats)
def test_library_formats_round_trip(q: np.ndarray) -> None:
    m = quat_to_matrix(q)
    np.testing.assert_allclose(qtm_matrix(qtm_rotation9(m)), m, atol=1e-12)
    # Column by column: the second float is the (row 1, column 0) entry.
    assert qtm_rotation9(m)[1] == pytest.approx(m[1, 0])
    np.testing.assert_array_equal(quat_from_xyzw([q[1], q[2], q[3], q[0]]), q)


def test_bad_shapes_name_the_argument() -> None:
    with pytest.raises(ValueError, match="p_mocap"):
        FrameConverter("z", "x").position_to_ned([1.0, 2.0])
    with pytest.raises(ValueError, match="rotation9"):
        qtm_matrix([1.0] * 8)
    with pytest.raises(ValueError, match="q_wxyz"):
        quat_to_matrix([0.0, 0.0, 0.0, 0.0])
