"""Feasible arm-angle intervals of several poses at once: an interval across ±π beside a pose
the configuration cannot reach, in one call, checked against the IK at each grid arm angle."""

from __future__ import annotations

import numpy as np

from pipeline.planner.ik import arm_angle, feasible_arm_angle_intervals, inverse_kinematics
from pipeline.planner.kinematics import Q_LIMIT_RAD, forward_kinematics

GC = (-1, 1, 1)
#: joint vectors of GC (-1, 1, 1) whose feasible set has an interval across ±π
ACROSS_PI = ([0.5, -0.61, -0.58, 1.47, -1.46, 0.46, -2.29],
             [0.43, -0.76, 0.92, 1.13, 2.36, 0.51, -2.17])


def _unreachable() -> np.ndarray:
    """A flange pose in reach of the arm that GC (-1, 1, 1) reaches at no arm angle."""
    return forward_kinematics(np.array([0.01, 0.96, 0.79, 2.18, -1.84, 1.6, -1.15]))


def _membership_by_ik(pose: np.ndarray, psi: np.ndarray) -> np.ndarray:
    q = inverse_kinematics(np.repeat(pose[None], psi.size, 0), psi, GC, check_limits=False)
    return np.all(np.abs(q) <= Q_LIMIT_RAD, axis=1)


def test_intervals_of_a_batch_are_those_of_each_pose_and_of_the_ik():
    poses = np.stack([forward_kinematics(np.array(ACROSS_PI[0])), _unreachable(),
                      forward_kinematics(np.array(ACROSS_PI[1])), _unreachable(),
                      forward_kinematics(np.array(ACROSS_PI[0]))])
    batch = feasible_arm_angle_intervals(poses, GC)
    assert len(batch) == 5
    psi = np.linspace(-np.pi, np.pi, 181)[:-1] + 0.013  # off the search grid
    for i in (1, 3):
        assert batch[i].shape == (0, 2)  # K = 0: this GC cannot reach the pose
        assert not _membership_by_ik(poses[i], psi).any()
    for i in (0, 2, 4):
        single = feasible_arm_angle_intervals(poses[i], GC)[0]
        np.testing.assert_allclose(batch[i], single, rtol=0, atol=1e-12)
        assert (batch[i][:, 1] > np.pi).any()  # one interval crosses ±π, given with hi > π
        member = np.zeros(psi.size, dtype=bool)
        for lo, hi in batch[i]:
            member |= (psi - lo) % (2 * np.pi) <= hi - lo
        np.testing.assert_array_equal(member, _membership_by_ik(poses[i], psi))


def test_arm_angle_reads_low_precision_joints_as_float64():
    """ψ of float32 / float16 joints is ψ of the same numbers as float64, bit for bit.

    The joints are read as float64 first (documented for every planner input), so the
    precision of the caller's array cannot leak into ψ; reading q4 at float32 moved ψ by
    ~1e-11 rad.
    """
    rng = np.random.default_rng(7)
    q = rng.uniform(-2.0, 2.0, size=(50, 7))
    for dtype in (np.float32, np.float16):
        low = q.astype(dtype)
        np.testing.assert_array_equal(arm_angle(low), arm_angle(low.astype(np.float64)))
