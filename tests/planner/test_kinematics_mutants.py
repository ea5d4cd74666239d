"""Joint-limit test and global configuration at their edges (boundaries, tolerance, shapes)."""

from __future__ import annotations

import numpy as np

from pipeline.planner.ik import global_configuration
from pipeline.planner.kinematics import within_limits

#: KUKA LBR iiwa 14 R820 data sheet: joint ranges ±170, ±120, ±170, ±120, ±170, ±120, ±175°
DATA_SHEET_LIMIT_RAD = np.radians([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0])


def test_a_joint_at_its_limit_is_inside_and_the_tolerance_widens_the_range():
    at = DATA_SHEET_LIMIT_RAD * np.array([1, -1, 1, -1, 1, -1, 1])
    assert bool(within_limits(at))
    beyond = DATA_SHEET_LIMIT_RAD + np.array([0, 0, 0, 0.01, 0, 0, 0])  # joint 4 by 0.01 rad
    assert not bool(within_limits(beyond))
    assert bool(within_limits(beyond, tol_rad=0.02))
    assert not bool(within_limits(beyond, tol_rad=0.005))


def test_one_answer_per_joint_vector_whatever_the_leading_shape():
    single = within_limits(np.zeros(7))
    assert single.shape == () and bool(single)
    q = np.zeros((2, 3, 7))
    q[1, 2, 6] = np.radians(176.0)  # joint 7 past its 175° limit
    assert within_limits(q).tolist() == [[True, True, True], [True, True, False]]


def test_zero_joints_count_as_positive_configuration():
    assert global_configuration(np.zeros(7)).tolist() == [1, 1, 1]
    q = np.array([0.0, -0.0, 0.0, -1e-300, 0.0, 2.0, 0.0])
    assert global_configuration(q).tolist() == [1, -1, 1]
