"""Rotation helpers: vectorised Euler vs scipy, quaternion conventions, angles between."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from pipeline.kinematics.rotations import (
    make_sign_continuous,
    matrix_from_axis_angle,
    matrix_from_intrinsic_euler,
    matrix_from_quaternion,
    quaternion_from_matrix,
    rotation_angle_between,
)
from tests.assertions import assert_same_rotation

ORDERS = ["ZXY", "ZYX", "XYZ", "YXZ", "XZY", "YZX", "ZX", "Y", "ZXZ"]


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(ORDERS), arrays(np.float64, (5, 3), elements=st.floats(-360, 360)))
def test_euler_matches_scipy_intrinsic(order, angles) -> None:
    angles = angles[:, : len(order)]
    ours = matrix_from_intrinsic_euler(order, angles)
    ref = Rotation.from_euler(order.upper(), angles, degrees=True).as_matrix()
    np.testing.assert_allclose(ours, ref.reshape(ours.shape), atol=1e-12)


def test_euler_known_answer_and_gimbal_lock() -> None:
    # ZXY with X = 90°: Z and Y turn about the same world axis (gimbal lock); still exact
    m = matrix_from_intrinsic_euler("ZXY", np.array([[30.0, 90.0, 60.0], [90.0, 90.0, 0.0]]))
    np.testing.assert_allclose(m[0], m[1], atol=1e-12)  # only Z + Y = 90° matters
    np.testing.assert_allclose(matrix_from_intrinsic_euler("", np.zeros((2, 0))),
                               np.tile(np.eye(3), (2, 1, 1)))
    np.testing.assert_allclose(matrix_from_intrinsic_euler("Z", np.array([[90.0]]))[0] @
                               [1, 0, 0], [0, 1, 0], atol=1e-12)



def test_single_precision_angles_are_computed_in_double() -> None:
    """A float32 angle (as a single-precision parser gives it) is widened exactly to float64
    before any arithmetic: Rz(θ) = [[cos θ, -sin θ, 0], [sin θ, cos θ, 0], [0, 0, 1]] of the
    float64 value, to 1e-15 (float32 arithmetic would be off by ~1e-8)."""
    theta = np.float64(np.float32(0.3))
    c, s = np.cos(theta), np.sin(theta)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    got = matrix_from_axis_angle("Z", np.array([0.3], dtype=np.float32))
    np.testing.assert_allclose(got[0], rz, rtol=0, atol=1e-15)
    deg = np.float64(np.float32(17.3))
    a = deg * np.pi / 180.0
    ry = np.array([[np.cos(a), 0.0, np.sin(a)], [0.0, 1.0, 0.0], [-np.sin(a), 0.0, np.cos(a)]])
    got = matrix_from_intrinsic_euler("Y", np.array([[17.3]], dtype=np.float32))
    np.testing.assert_allclose(got[0], ry, rtol=0, atol=1e-15)


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_quaternion_round_trip_and_order(seed) -> None:
    r = Rotation.random(6, random_state=seed)
    q = quaternion_from_matrix(r.as_matrix())
    assert_same_rotation(q, np.roll(r.as_quat(), 1, axis=1), atol=1e-12)  # w first
    np.testing.assert_allclose(matrix_from_quaternion(q), r.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(matrix_from_quaternion(-q), r.as_matrix(), atol=1e-12)


def test_identity_quaternion_is_w_first() -> None:
    np.testing.assert_allclose(quaternion_from_matrix(np.eye(3)[None]), [[1, 0, 0, 0]])


@settings(max_examples=50, deadline=None)
@given(arrays(np.int8, 40, elements=st.sampled_from([-1, 1])))
def test_sign_continuity_undoes_random_flips(signs) -> None:
    t = np.linspace(0, 3 * np.pi, 40)
    smooth = np.stack([np.cos(t / 2), np.sin(t / 2), 0 * t, 0 * t], axis=1)  # about x
    fixed = make_sign_continuous(smooth * signs[:, None])
    assert (np.einsum("ij,ij->i", fixed[1:], fixed[:-1]) >= 0).all()
    assert_same_rotation(fixed, smooth, atol=1e-12)
    assert fixed[0, 0] >= 0


@pytest.mark.parametrize("angle", [0.0, 1e-7, 0.3, np.pi / 2, np.pi - 1e-6])
def test_rotation_angle_between(angle) -> None:
    a = Rotation.from_rotvec([0.2, -0.1, 0.4])
    b = Rotation.from_rotvec(angle * np.array([0.0, 0.6, 0.8])) * a
    qa, qb = (np.roll(x.as_quat()[None], 1, axis=1) for x in (a, b))
    np.testing.assert_allclose(rotation_angle_between(qa, qb), angle, atol=1e-12)
    np.testing.assert_allclose(rotation_angle_between(qa, -qb), angle, atol=1e-12)
