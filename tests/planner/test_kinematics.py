"""iiwa 14 R820 kinematics: DH constants, FK against pybullet's URDF, arm points."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pipeline.planner.kinematics import (
    ARM_LENGTH_M,
    Q_LIMIT_RAD,
    QD_LIMIT_RADPS,
    arm_points,
    forward_kinematics,
    link_frames,
    within_limits,
)

pybullet = pytest.importorskip("pybullet")
pybullet_data = pytest.importorskip("pybullet_data")


@pytest.fixture(scope="module")
def urdf_robot():
    """pybullet's kuka_iiwa/model.urdf (the 14 R820 up to link 7) in DIRECT mode."""
    client = pybullet.connect(pybullet.DIRECT)
    robot = pybullet.loadURDF(f"{pybullet_data.getDataPath()}/kuka_iiwa/model.urdf",
                              useFixedBase=True, physicsClientId=client)
    yield client, robot
    pybullet.disconnect(client)


def urdf_link_frames(urdf_robot, q):
    client, robot = urdf_robot
    for j in range(7):
        pybullet.resetJointState(robot, j, float(q[j]), physicsClientId=client)
    states = [pybullet.getLinkState(robot, j, computeForwardKinematics=True,
                                    physicsClientId=client) for j in range(7)]
    pos = np.array([s[4] for s in states])
    rot = np.array([np.reshape(pybullet.getMatrixFromQuaternion(s[5]), (3, 3))
                    for s in states])
    com = np.array([s[0] for s in states])
    return pos, rot, com


def test_data_sheet_values():
    np.testing.assert_allclose(np.rad2deg(Q_LIMIT_RAD), [170, 120, 170, 120, 170, 120, 175])
    np.testing.assert_allclose(np.rad2deg(QD_LIMIT_RADPS), [85, 85, 100, 75, 130, 135, 135])
    assert ARM_LENGTH_M == pytest.approx(0.82)


def test_zero_configuration_points_straight_up():
    pts = arm_points(np.zeros(7))
    np.testing.assert_allclose(pts["S"], [0, 0, 0.36], atol=1e-15)
    np.testing.assert_allclose(pts["E"], [0, 0, 0.78], atol=1e-15)
    np.testing.assert_allclose(pts["W"], [0, 0, 1.18], atol=1e-15)
    np.testing.assert_allclose(pts["F"], [0, 0, 1.306], atol=1e-15)


def test_elbow_at_ninety_degrees():
    # q2 = 90°: upper arm along +x (frame-2 z = (c1 s2, s1 s2, c2)); q4 = 90° folds the forearm
    q = np.array([0, np.pi / 2, 0, 0, 0, 0, 0.0])
    pts = arm_points(q)
    np.testing.assert_allclose(pts["E"], [0.42, 0, 0.36], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(pts["W"] - pts["E"]), 0.40, atol=1e-12)


def test_link_positions_match_the_urdf(urdf_robot):
    """Joint centres and the link-7 frame agree with pybullet within 1e-6 m (100 vectors)."""
    rng = np.random.default_rng(7)
    q_all = rng.uniform(-1.0, 1.0, (100, 7)) * Q_LIMIT_RAD
    frames = link_frames(q_all)
    for q, f in zip(q_all, frames, strict=True):
        pos, rot, _ = urdf_link_frames(urdf_robot, q)
        s, e, w = f[0, :3, 3], f[2, :3, 3], f[4, :3, 3]
        z7 = f[6, :3, 2]
        np.testing.assert_allclose(pos[1], s, atol=1e-6)   # URDF link 2 = joint-2 centre
        np.testing.assert_allclose(pos[3], e, atol=1e-6)   # link 4 = elbow
        np.testing.assert_allclose(pos[5], w, atol=1e-6)   # link 6 = wrist
        np.testing.assert_allclose(pos[2], s + 0.2045 * (e - s) / 0.42, atol=1e-6)
        np.testing.assert_allclose(pos[4], e + 0.1845 * (w - e) / 0.40, atol=1e-6)
        # the URDF ends at link 7, 0.045 m short of the flange, same orientation
        np.testing.assert_allclose(pos[6], f[6, :3, 3] - 0.045 * z7, atol=1e-6)
        np.testing.assert_allclose(rot[6], f[6, :3, :3], atol=1e-6)


@settings(max_examples=50, deadline=None)
@given(arrays(np.float64, (5, 7), elements=st.floats(-3.0, 3.0)))
def test_vectorised_fk_matches_single_poses(q):
    batch = forward_kinematics(q)
    single = np.stack([forward_kinematics(row) for row in q])
    np.testing.assert_allclose(batch, single, atol=1e-14)
    rot = batch[:, :3, :3]
    np.testing.assert_allclose(rot @ np.swapaxes(rot, 1, 2), np.broadcast_to(np.eye(3), rot.shape),
                               atol=1e-12)


def test_within_limits():
    q = np.zeros((3, 7))
    q[1, 3] = np.deg2rad(121.0)
    q[2, 6] = -np.deg2rad(174.9)
    assert within_limits(q).tolist() == [True, False, True]


def test_wrong_joint_count_is_refused():
    with pytest.raises(ValueError, match="7 values"):
        forward_kinematics(np.zeros(6))
