"""Arm-angle IK (Shimizu 2008): round trips, global configurations, feasible ψ, swivel map."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pipeline.errors import PlanningError
from pipeline.planner.ik import (
    GLOBAL_CONFIGURATIONS,
    arm_angle,
    arm_angle_from_swivel,
    feasible_arm_angle_intervals,
    global_configuration,
    inverse_kinematics,
    project_to_feasible_arm_angle,
    swivel_from_joints,
    swivel_offset_rad,
)
from pipeline.planner.kinematics import Q_LIMIT_RAD, arm_points, forward_kinematics

unit = st.floats(-1.0, 1.0, allow_nan=False)
joint_vectors = st.tuples(*[unit] * 7).map(lambda u: np.asarray(u) * (Q_LIMIT_RAD - 1e-3))
# at most 90 % of each range: the feasible set around q is then wider than the 1° grid step
inner_joint_vectors = st.tuples(*[unit] * 7).map(lambda u: np.asarray(u) * 0.9 * Q_LIMIT_RAD)


def away_from_singularities(q: np.ndarray) -> bool:
    """|sin q2|, |sin q4|, |sin q6| ≥ 0.1 and the shoulder–wrist line not near vertical."""
    pts = arm_points(q)
    sw = pts["W"] - pts["S"]
    return bool(np.all(np.abs(np.sin(q[[1, 3, 5]])) > 0.1)
                and np.hypot(sw[0], sw[1]) > 0.05 * np.linalg.norm(sw))


def wrap(a):
    return np.angle(np.exp(1j * np.asarray(a)))


def test_eight_global_configurations():
    assert len(set(GLOBAL_CONFIGURATIONS)) == 8
    q = np.array([0.1, -0.5, 0.2, 0.7, 0.0, -0.3, 0.0])
    assert global_configuration(q).tolist() == [-1, 1, -1]


@settings(max_examples=300, deadline=None)
@given(joint_vectors)
def test_round_trip_q_pose_gc_psi(q):
    """q → (pose, GC, ψ) → IK → q to 1e-9 rad away from singularities."""
    assume(away_from_singularities(q))
    gc = tuple(int(x) for x in global_configuration(q))
    q_back = inverse_kinematics(forward_kinematics(q), arm_angle(q), gc)
    np.testing.assert_allclose(q_back[0], q, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(joint_vectors, st.sampled_from(GLOBAL_CONFIGURATIONS), st.floats(-np.pi, np.pi))
def test_every_returned_solution_reaches_the_pose_within_limits(q, gc, psi):
    pose = forward_kinematics(q)
    assume(away_from_singularities(q))
    try:
        q_ik = inverse_kinematics(pose, psi, gc)
    except PlanningError as exc:
        assert "limit" in str(exc)
        return
    assert np.all(np.abs(q_ik) <= Q_LIMIT_RAD + 1e-12)
    np.testing.assert_allclose(forward_kinematics(q_ik)[0], pose, atol=1e-9)
    assert global_configuration(q_ik)[0].tolist() == list(gc)


def test_out_of_reach_pose_is_refused():
    pose = np.eye(4)
    pose[:3, 3] = [1.2, 0.0, 0.36]
    with pytest.raises(PlanningError, match="out of reach"):
        inverse_kinematics(pose, 0.0, (1, 1, 1))


def test_infeasible_arm_angle_is_refused():
    q = np.array([0.0, 0.6, 0.0, 1.2, 0.0, 0.8, 0.0])
    pose = forward_kinematics(q)
    psi = np.linspace(-np.pi, np.pi, 73)
    solutions = inverse_kinematics(np.repeat(pose[None], psi.size, 0), psi, (1, 1, 1),
                                   check_limits=False)
    bad = np.flatnonzero(np.any(np.abs(solutions) > Q_LIMIT_RAD, axis=1))
    assert bad.size > 0
    with pytest.raises(PlanningError, match=r"joint \d at .*beyond"):
        inverse_kinematics(pose, psi[bad[0]], (1, 1, 1))


@settings(max_examples=40, deadline=None)
@given(inner_joint_vectors)
def test_feasible_intervals_contain_feasible_and_exclude_infeasible_arm_angles(q):
    assume(away_from_singularities(q))
    gc = tuple(int(x) for x in global_configuration(q))
    pose = forward_kinematics(q)
    intervals = feasible_arm_angle_intervals(pose, gc)[0]
    psi_q = arm_angle(q)[0]
    assert any((psi_q - lo) % (2 * np.pi) <= hi - lo + 1e-9 for lo, hi in intervals)
    grid = np.linspace(-np.pi, np.pi, 181)
    sol = inverse_kinematics(np.repeat(pose[None], grid.size, 0), grid, gc, check_limits=False)
    ok = np.all(np.abs(sol) <= Q_LIMIT_RAD, axis=1)
    member = np.zeros(grid.size, dtype=bool)
    for lo, hi in intervals:
        member |= (grid - lo) % (2 * np.pi) <= (hi - lo) + 1e-9
    np.testing.assert_array_equal(member, ok)
    # the interval ends are on the limits: a joint sits at its bound there (within 1e-6 rad)
    full_circle = intervals[:, 1] - intervals[:, 0] >= 2 * np.pi - 1e-6
    ends = intervals[~full_circle].ravel()
    if ends.size:
        poses = np.repeat(pose[None], ends.size, 0)
        q_end = inverse_kinematics(poses, ends, gc, check_limits=False)
        gap = np.min(np.abs(Q_LIMIT_RAD - np.abs(q_end)), axis=1)
        assert np.all(gap < 1e-6)


@settings(max_examples=100, deadline=None)
@given(joint_vectors, st.floats(-np.pi, np.pi))
def test_human_swivel_maps_to_the_arm_angle(q, phi):
    """Φ (SPEC §2, up = z) of the IK solution for ψ = Φ − Φ°(W) is the wanted Φ."""
    assume(away_from_singularities(q))
    pose = forward_kinematics(q)
    gc = tuple(int(x) for x in global_configuration(q))
    psi = arm_angle_from_swivel(np.array([phi]), pose, gc[1])
    q_phi = inverse_kinematics(pose, psi, gc, check_limits=False)
    assert abs(wrap(swivel_from_joints(q_phi)[0] - phi)) < 1e-9
    # and Φ of the original pose is Φ° + its own arm angle
    assert abs(wrap(swivel_from_joints(q)[0] - swivel_offset_rad(pose, gc[1])[0]
                    - arm_angle(q)[0])) < 1e-9


def test_swivel_offset_depends_on_the_wrist_only():
    """Two flange poses with the same wrist point have the same Φ° (reference plane q3 = 0)."""
    q = np.array([0.4, 0.7, -0.3, 1.1, 0.5, -0.9, 0.2])
    q_other = inverse_kinematics(forward_kinematics(q), 0.8, (1, 1, -1), check_limits=False)
    pts_a, pts_b = arm_points(q), arm_points(q_other[0])
    np.testing.assert_allclose(pts_a["W"], pts_b["W"], atol=1e-12)
    pose_b = np.eye(4)
    rot = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
    pose_b[:3, :3] = rot
    pose_b[:3, 3] = pts_a["W"] + 0.126 * rot[:, 2]
    np.testing.assert_allclose(swivel_offset_rad(forward_kinematics(q), 1),
                               swivel_offset_rad(pose_b, 1), atol=1e-12)
    # with q3 = 0 the elbow lies in the vertical plane through S and W: Φ° is 0 or π
    assert min(abs(wrap(swivel_offset_rad(pose_b, 1)[0])),
               abs(wrap(swivel_offset_rad(pose_b, 1)[0] - np.pi))) < 1e-9


def test_projection_keeps_feasible_and_moves_infeasible_arm_angles():
    q = np.array([0.0, 0.6, 0.0, 1.2, 0.0, 0.8, 0.0])
    pose = np.repeat(forward_kinematics(q)[None], 73, 0)
    psi = np.linspace(-np.pi, np.pi, 73)
    out = project_to_feasible_arm_angle(pose, psi, (1, 1, 1), margin_rad=0.0)
    sol = inverse_kinematics(pose, out, (1, 1, 1), check_limits=False)
    assert np.all(np.abs(sol) <= Q_LIMIT_RAD + 1e-9)
    raw = inverse_kinematics(pose, psi, (1, 1, 1), check_limits=False)
    ok = np.all(np.abs(raw) <= Q_LIMIT_RAD, axis=1)
    np.testing.assert_array_equal(out[ok], psi[ok])
    # moved ones land on the boundary of the nearest interval
    gap = np.min(np.abs(Q_LIMIT_RAD - np.abs(sol[~ok])), axis=1)
    assert np.all(gap < 1e-6)
