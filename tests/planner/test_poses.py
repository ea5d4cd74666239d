"""Start joints and flange quaternions of the planner's requests: checks, shapes, signs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pipeline.errors import PlanningError
from pipeline.planner.kinematics import forward_kinematics, within_limits
from pipeline.planner.poses import quaternion_wxyz_from_matrix, start_from_joints

#: KUKA LBR iiwa 14 R820 data sheet: joint ranges ±170, ±120, ±170, ±120, ±170, ±120, ±175°
DATA_SHEET_LIMIT_RAD = np.radians([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0])
Q_BENT = np.array([0.3, 0.5, 0.2, 1.0, 0.4, 0.6, 0.2])


def rx(angle_rad: float) -> np.ndarray:
    """Rotation matrix about the x axis (closed form)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


@pytest.mark.parametrize("angle_deg", [-170.0, -30.0, 30.0, 170.0])
def test_quaternion_of_a_turn_about_x_is_the_half_angle_form(angle_deg):
    """Rx(θ), |θ| < 180°: q = (cos θ/2, sin θ/2, 0, 0), w > 0 (1e-12), whichever sign of
    x; at ±170° the matrix reader (Shepperd's largest-diagonal branch) may return −q."""
    half = np.radians(angle_deg) / 2.0
    got = quaternion_wxyz_from_matrix(rx(np.radians(angle_deg)))
    assert isinstance(got, list) and all(type(x) is float for x in got)
    np.testing.assert_allclose(got, [np.cos(half), np.sin(half), 0.0, 0.0], atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0),
       st.floats(1e-3, np.pi - 1e-3))
def test_quaternion_is_scipys_rotation_vector_quaternion(x, y, z, angle_rad):
    """A rotation by θ ∈ (0, π) about any axis: w = cos(θ/2) > 0 and (x, y, z) =
    sin(θ/2)·axis, as scipy's from_rotvec gives it (1e-12)."""
    axis = np.array([x, y, z])
    if np.linalg.norm(axis) < 1e-3:
        axis = np.array([0.0, 0.0, 1.0])
    rotvec = angle_rad * axis / np.linalg.norm(axis)
    want = np.roll(Rotation.from_rotvec(rotvec).as_quat(), 1)  # x y z w -> w x y z
    got = quaternion_wxyz_from_matrix(Rotation.from_rotvec(rotvec).as_matrix())
    assert got[0] > 0.0
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_start_joints_give_their_flange_pose_in_float64():
    """Integer or float32 joints are read as float64 radians; the pose is the flange's
    forward kinematics (1e-12 m) with the w ≥ 0 quaternion of its rotation."""
    for given_q in ([0, 0, 0, 1, 0, 0, 0], Q_BENT.astype(np.float32)):
        q, pose = start_from_joints(given_q)
        assert q.dtype == np.float64 and q.shape == (7,)
        np.testing.assert_array_equal(q, np.asarray(given_q, dtype=np.float64))
        flange = forward_kinematics(np.asarray(given_q, dtype=np.float64))
        np.testing.assert_allclose(pose[:3], flange[:3, 3], atol=1e-12)
        assert pose[3] >= 0.0
        want = np.roll(Rotation.from_matrix(flange[:3, :3]).as_quat(canonical=True), 1)
        np.testing.assert_allclose(pose[3:], want, atol=1e-12)


@pytest.mark.parametrize("shape", [(1, 7), (7, 1)])
def test_start_joints_of_any_shape_with_seven_values(shape):
    """A (1, 7) row (e.g. ``q_rad[:1]`` of an earlier motion) is the same start as (7,)."""
    q, pose = start_from_joints(Q_BENT.reshape(shape))
    want_q, want_pose = start_from_joints(Q_BENT)
    assert q.shape == (7,)
    np.testing.assert_array_equal(q, want_q)
    np.testing.assert_allclose(pose, want_pose, atol=0.0)


@pytest.mark.parametrize("bad", [
    np.zeros(6),  # too few
    np.zeros(8),  # too many
    [0.0, 0.0, np.nan, 0.0, 0.0, 0.0, 0.0],  # NaN
    [0.0, 0.0, 0.0, np.inf, 0.0, 0.0, 0.0],  # inf (also beyond the limit)
    [0.0, 0.0, 0.0, 0.0, 0.0, -np.inf, 0.0],
])
def test_start_joints_that_are_not_seven_finite_angles_are_refused(bad):
    with pytest.raises(PlanningError, match="start joints"):
        start_from_joints(bad)


def test_a_start_at_a_joint_limit_is_inside_and_just_beyond_is_refused():
    """The planner's limit rule (``within_limits``: |q| ≤ limit): every joint exactly at its
    data-sheet limit is a valid start; one ulp beyond is not."""
    at = DATA_SHEET_LIMIT_RAD * np.array([1, -1, 1, -1, 1, -1, 1])
    assert bool(within_limits(at))
    q, _ = start_from_joints(at)
    np.testing.assert_array_equal(q, at)
    beyond = at.copy()
    beyond[3] = np.nextafter(beyond[3], -np.inf)  # joint 4 one ulp past −120°
    with pytest.raises(PlanningError, match="joint 4"):
        start_from_joints(beyond)


def test_the_error_names_the_joint_beyond_its_limit():
    """q4 = 121° (1° past its ±120° limit) next to q7 = 170° (inside ±175°, but the larger
    angle with the larger limit): joint 4 is the one named."""
    q = np.zeros(7)
    q[3], q[6] = np.radians(121.0), np.radians(170.0)
    with pytest.raises(PlanningError, match="joint 4"):
        start_from_joints(q)
