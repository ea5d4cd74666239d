"""Arm-angle IK (Shimizu 2008): round trips, global configurations, feasible ψ, swivel map."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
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
from pipeline.planner.kinematics import D_EW_M, D_SE_M, Q_LIMIT_RAD, arm_points, forward_kinematics
from tests.assertions import assert_same_angle

#: Distance (rad) of the generated joint vectors from the singularities: |q2|, |q4|, |q6| and
#: the angle between the shoulder–wrist line and the vertical (either way) are ≥ this.
MARGIN_RAD = 0.1
unit = st.floats(0.0, 1.0, allow_nan=False)


def shoulder_angle_rad(q4: float) -> float:
    """β: the angle at S between S→E and S→W of the triangle with sides d3, d5 and elbow q4."""
    return float(np.arctan2(D_EW_M * np.sin(abs(q4)), D_SE_M + D_EW_M * np.cos(q4)))


def _in_union(u: float, intervals: list[tuple[float, float]]) -> float:
    """The point a fraction u ∈ [0, 1] along the total length of disjoint intervals."""
    spans = [(lo, hi) for lo, hi in intervals if hi > lo]
    length = u * sum(hi - lo for lo, hi in spans)
    for lo, hi in spans:
        if length <= hi - lo:
            return lo + length
        length -= hi - lo
    return spans[-1][1]


@st.composite
def regular_joint_vectors(draw, scale: float = 1.0) -> np.ndarray:
    """Joint vectors inside ``scale`` × the limits (and 1e-3 rad inside them), away from
    every singularity of the arm-angle IK by construction (no filtering).

    |q4| ∈ [m, top] (elbow bent) and |q6| ∈ [m, top] (joints 5 and 7 not aligned). Upper arm
    S→E is tilted |q2| from the vertical; S→W lies on a cone of half-angle β(q4) about it
    (q3 turns it round), so its tilt ranges over [||q2| − β|, |q2| + β]. Drawing |q2| from
    [m, β − m] ∪ [β + m, π − m − β] (and ≤ top) keeps that tilt in [m, π − m]: the
    shoulder–wrist line is never within m of vertical, up or down, for any q3.
    """
    top = np.minimum(scale * Q_LIMIT_RAD, Q_LIMIT_RAD - 1e-3)
    q = np.array([(2.0 * draw(unit) - 1.0) * top[j] for j in range(7)])
    for j in (3, 5):
        q[j] = draw(st.sampled_from((1.0, -1.0))) * (MARGIN_RAD + draw(unit)
                                                      * (top[j] - MARGIN_RAD))
    beta = shoulder_angle_rad(q[3])
    upper = min(float(top[1]), np.pi - MARGIN_RAD - beta)
    q2 = _in_union(draw(unit), [(MARGIN_RAD, beta - MARGIN_RAD),
                                (max(MARGIN_RAD, beta + MARGIN_RAD), upper)])
    q[1] = draw(st.sampled_from((1.0, -1.0))) * q2
    return q


def tilt_from_vertical_rad(q: np.ndarray) -> float:
    """Angle between the shoulder–wrist line and the base z axis (rad), in [0, π]."""
    pts = arm_points(q)
    sw = pts["W"] - pts["S"]
    return float(np.arccos(np.clip(sw[2] / np.linalg.norm(sw), -1.0, 1.0)))


def wrap(a):
    return np.angle(np.exp(1j * np.asarray(a)))


def test_eight_global_configurations():
    assert len(set(GLOBAL_CONFIGURATIONS)) == 8
    q = np.array([0.1, -0.5, 0.2, 0.7, 0.0, -0.3, 0.0])
    assert global_configuration(q).tolist() == [-1, 1, -1]


@settings(max_examples=300, deadline=None)
@given(st.data(), st.sampled_from((1.0, 0.9)))
def test_generated_joint_vectors_are_regular(data, scale):
    """The strategy's claim, checked on forward kinematics: inside the scaled limits,
    |q2|, |q4|, |q6| ≥ m and the shoulder–wrist line at least m (less 1e-9 rad) from
    vertical."""
    q = data.draw(regular_joint_vectors(scale=scale))
    assert np.all(np.abs(q) <= np.minimum(scale * Q_LIMIT_RAD, Q_LIMIT_RAD - 1e-3) + 1e-12)
    assert np.all(np.abs(q[[1, 3, 5]]) >= MARGIN_RAD - 1e-12)
    assert MARGIN_RAD - 1e-9 <= tilt_from_vertical_rad(q) <= np.pi - MARGIN_RAD + 1e-9


def test_joint_vector_strategy_reaches_the_tilt_margin():
    """The union for |q2| is tight: its ends put the shoulder–wrist line exactly m from
    vertical (q3 = 0 or π folds the cone onto the upper arm's plane)."""
    q4 = 1.0
    beta = shoulder_angle_rad(q4)
    for q2, q3 in [(beta + MARGIN_RAD, 0.0), (beta - MARGIN_RAD, 0.0)]:
        q = np.array([0.3, q2, q3, q4, 0.4, 0.7, 0.2])
        assert tilt_from_vertical_rad(q) == pytest.approx(MARGIN_RAD, abs=1e-12)
    q = np.array([0.3, np.pi - MARGIN_RAD - beta, np.pi, q4, 0.4, 0.7, 0.2])
    assert tilt_from_vertical_rad(q) == pytest.approx(np.pi - MARGIN_RAD, abs=1e-12)


PSI_GRID = np.linspace(-np.pi, np.pi, 25)


def _solutions(q: np.ndarray, gc: tuple[int, int, int], psi: np.ndarray = PSI_GRID):
    pose = forward_kinematics(q)
    sol = inverse_kinematics(np.repeat(pose[None], psi.size, 0), psi, gc, check_limits=False)
    return pose, sol


def test_vertical_shoulder_wrist_line_takes_the_q1_zero_reference_plane():
    """SW vertical (the shoulder singularity): the reference plane is q1° = 0, so every arm
    angle is reached and ψ is the arm's turn from the x–z plane: with GC2 = +1 the solution
    is (q1, q2, q3) = (ψ, β, 0), with GC2 = −1 it is (ψ + π, −β, π); tolerances 1e-9."""
    q4 = 1.0
    beta = shoulder_angle_rad(q4)  # q2 = β with q3 = 0 folds the wrist onto the vertical
    q = np.array([0.3, beta, 0.0, q4, 0.4, 0.7, 0.2])
    assert tilt_from_vertical_rad(q) < 1e-12
    assert arm_angle(q)[0] == pytest.approx(q[0], abs=1e-9)
    for gc2, q1_shift, q3 in [(1, 0.0, 0.0), (-1, np.pi, np.pi)]:
        pose, sol = _solutions(q, (gc2, 1, 1))
        np.testing.assert_allclose(forward_kinematics(sol) - pose, 0.0, atol=1e-9)  # every ψ
        assert_same_angle(sol[:, 0] - PSI_GRID - q1_shift, 0.0, atol=1e-9)
        np.testing.assert_allclose(sol[:, 1], gc2 * beta, atol=1e-9)
        assert_same_angle(sol[:, 2] - q3, 0.0, atol=1e-9)
        np.testing.assert_allclose(sol[:, 3], q4, atol=1e-9)


@pytest.mark.parametrize("tilt_rad", [1e-9, 1e-6, 1e-3])
def test_nearly_vertical_shoulder_wrist_line_still_reaches_the_pose(tilt_rad):
    """Just off vertical the reference plane jumps to the SW azimuth; every ψ still solves."""
    q4 = 1.0
    q = np.array([0.3, shoulder_angle_rad(q4) + tilt_rad, 0.0, q4, 0.4, 0.7, 0.2])
    for gc in [(1, 1, 1), (-1, 1, -1)]:
        pose, sol = _solutions(q, gc)
        np.testing.assert_allclose(forward_kinematics(sol) - pose, 0.0, atol=1e-9)  # every ψ


def test_straight_arm_has_q4_zero_and_psi_turns_joint_3_against_joint_5():
    """|SW| = d3 + d5: q4 = GC4 · arccos(1 − rounding), within 1e-7 of 0 (arccos near 1
    turns the ~1e-15 rounding of cos q4 into √(2·1e-15) ≈ 4e-8). Joints 3 and 5 are then
    on one line (SW), so ψ turns q3 by ψ and q5 back by as much; q1, q2, q6, q7 stay; every
    solution reaches the pose (1e-9)."""
    q = np.array([0.3, 0.5, 0.2, 0.0, 0.4, 0.7, 0.2])
    for gc4 in (1, -1):
        pose, sol = _solutions(q, (1, gc4, 1))
        np.testing.assert_allclose(forward_kinematics(sol) - pose, 0.0, atol=1e-9)  # every ψ
        assert np.all(np.abs(sol[:, 3]) < 1e-7) and np.all(gc4 * sol[:, 3] >= 0.0)
        np.testing.assert_allclose(sol[:, [0, 1, 5, 6]], np.tile(q[[0, 1, 5, 6]], (25, 1)),
                                   atol=1e-7)
        assert_same_angle(sol[:, 2] + sol[:, 4] - q[2] - q[4], 0.0, atol=1e-7)
        assert_same_angle(np.diff(sol[:, 2]) - np.diff(PSI_GRID), 0.0,
                                   atol=1e-7)


#: The joint pairs (a, b, c) of the aligned-axes singularities: (q1, q2, q3), (q5, q6, q7).
ALIGNED = {1: (0, 1, 2), 5: (4, 5, 6)}
Q_BENT = np.array([0.3, 0.5, 0.2, 1.0, 0.4, 0.6, 0.2])


def rotation_error_rad(r_a: np.ndarray, r_b: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotations r_aᵀ r_b (..., 3, 3): ‖R_a − R_b‖_F = 2√2 sin(θ/2), which
    stays accurate for small θ (unlike the arccos of the trace)."""
    frob = np.linalg.norm(np.asarray(r_a) - np.asarray(r_b), axis=(-2, -1))
    return 2.0 * np.arcsin(np.minimum(frob / (2.0 * np.sqrt(2.0)), 1.0))


def assert_reaches(q_ik: np.ndarray, pose: np.ndarray, atol: float = 1e-9) -> None:
    """Every joint vector (n, 7) reaches the flange pose: position (m) and rotation angle
    (rad) within ``atol``."""
    flange = forward_kinematics(q_ik)
    np.testing.assert_allclose(flange[:, :3, 3] - pose[:3, 3], 0.0, atol=atol)
    np.testing.assert_array_less(rotation_error_rad(flange[:, :3, :3], pose[:3, :3]), atol)


def _aligned(joint: int, gc_sign: int, gc4: int = 1) -> tuple[np.ndarray, tuple]:
    """Q_BENT with q[joint] = 0 and q4 of sign ``gc4``; the GC has ``gc_sign`` for the joint."""
    q = Q_BENT.copy()
    q[joint] = 0.0
    q[3] *= gc4
    gc = [1, gc4, 1]
    gc[0 if joint == 1 else 2] = gc_sign
    return q, tuple(gc)


@pytest.mark.parametrize("gc4", [1, -1])
@pytest.mark.parametrize("gc_sign", [1, -1])
@pytest.mark.parametrize("joint", [1, 5])
def test_aligned_wrist_or_shoulder_axes_still_reach_the_pose(joint, gc_sign, gc4):
    """q2 = 0 (or q6 = 0): only q1 + q3 (q5 + q7) is fixed by the pose. At the arm angle ψ*
    of q (the singularity itself) the IK returns b = 0 (1e-12), the other joints of q, the
    sum a + c of q (1e-9, mod 2π), and reaches the pose; so does every ψ around it
    (± 1e-12 … 1e-3) and on a grid (1e-9 m, 1e-9 rad).

    The split is the documented ψ → ψ*⁺ limit, in closed form: dR/dψ = [u]× R, so at ψ* the
    flange axis z7 = z4 (the forearm) moves, seen from frame 4, by −R_04ᵀ(u × z4) =
    (0, u·x4, 0) per radian (u lies in the arm plane, y4 = −z3 is its normal): q5 =
    atan2(GC6·u·x4, 0), with u·x4 ∝ d3 sin q4, i.e. q5 = GC4·GC6·π/2. Likewise the upper arm
    y3 (vertical) tilts along u × y3 = α z3 with α ∝ −d5 sin q4: q3 = −GC2·GC4·π/2."""
    q, gc = _aligned(joint, gc_sign, gc4)
    pose = forward_kinematics(q)
    psi_star = arm_angle(q)[0]
    offsets = np.array([0.0, 1e-12, -1e-12, 1e-9, -1e-9, 1e-6, -1e-6, 1e-3, -1e-3])
    psi = np.concatenate([psi_star + offsets, PSI_GRID])
    _, sol = _solutions(q, gc, psi)
    assert_reaches(sol, pose)
    a, b, c = ALIGNED[joint]
    assert abs(sol[0, b]) <= 1e-12
    others = [j for j in range(7) if j not in (a, b, c)]
    np.testing.assert_allclose(sol[0, others], q[others], atol=1e-9)
    assert_same_angle(sol[0, a] + sol[0, c], q[a] + q[c], atol=1e-9)
    if joint == 5:
        assert_same_angle(sol[0, 4], gc4 * gc_sign * np.pi / 2, atol=1e-12)
    else:
        assert_same_angle(sol[0, 2], -gc_sign * gc4 * np.pi / 2, atol=1e-12)


@pytest.mark.parametrize("delta", [1e-9, 1e-6])
@pytest.mark.parametrize("gc_sign", [1, -1])
@pytest.mark.parametrize("joint", [1, 5])
def test_split_at_aligned_axes_is_the_limit_from_above_in_the_arm_angle(joint, gc_sign, delta):
    """The documented convention: at ψ* the split (a, c) is the limit of the regular solution
    as ψ decreases to ψ*; from below, the same GC's solution is (a + π, c + π) (mod 2π).

    ψ* ± δ turns joint 3's (5's) axis off joint 1's (7's) by |b| ≤ δ (a rotation by δ about
    the shoulder–wrist line moves a unit axis by at most δ), b of the GC's sign. The jumps
    of a and c against the limit are bounded by the rounding of their atan2 arguments
    (~1e-15) over their size |sin b|, plus a drift 10·δ; the other joints move by ≤ 10·δ."""
    q, gc = _aligned(joint, gc_sign)
    pose = forward_kinematics(q)
    psi_star = arm_angle(q)[0]
    _, sol = _solutions(q, gc, psi_star + np.array([0.0, delta, -delta]))
    assert_reaches(sol, pose)
    a, b, c = ALIGNED[joint]
    above, below = sol[1], sol[2]
    for side in (above, below):
        assert 0.0 < gc_sign * side[b] <= delta * (1.0 + 1e-6)
    tol = 1e-15 / np.abs(np.sin(sol[1:, b])) + 10.0 * delta
    assert_same_angle(above[[a, c]], sol[0, [a, c]], atol=tol[0])
    assert_same_angle(below[[a, c]], sol[0, [a, c]] + np.pi, atol=tol[1])
    others = [j for j in range(7) if j not in (a, c)]
    np.testing.assert_allclose(sol[1:, others], np.tile(sol[0, others], (2, 1)),
                               atol=10.0 * delta)


@pytest.mark.parametrize("b_rad", [1e-9, -1e-9, 1e-6, -1e-6])
@pytest.mark.parametrize("joint", [1, 5])
def test_nearly_aligned_axes_round_trip(joint, b_rad):
    """q2 (or q6) = ±1e-9, ±1e-6 in q's own GC: the IK reaches the pose (1e-9 m, 1e-9 rad),
    returns b to 1e-12 (the arccos alone loses √1e-16 ≈ 1e-8 there) and the other joints and
    a + c to 1e-9; a and c themselves within the pose's own conditioning, 1e-15/|sin b|
    (+ 1e-9): no jump away from the regular neighbourhood."""
    q = Q_BENT.copy()
    q[joint] = b_rad
    gc = tuple(int(x) for x in global_configuration(q))
    pose, sol = _solutions(q, gc, arm_angle(q))
    assert_reaches(sol, pose)
    a, b, c = ALIGNED[joint]
    assert abs(sol[0, b] - b_rad) <= 1e-12
    others = [j for j in range(7) if j not in (a, b, c)]
    np.testing.assert_allclose(sol[0, others], q[others], atol=1e-9)
    assert_same_angle(sol[0, a] + sol[0, c], q[a] + q[c], atol=1e-9)
    assert_same_angle(sol[0, [a, c]], q[[a, c]], atol=1e-15 / abs(np.sin(b_rad)) + 1e-9)


@pytest.mark.parametrize("joint", [1, 5])
def test_anti_aligned_axes_reach_the_pose(joint):
    """q2 (or q6) = π, beyond the ±120° limit (check_limits off): joints 1 and 3 (5 and 7)
    point opposite ways, only a − c is fixed; the IK reaches the pose (1e-9 m, 1e-9 rad)
    with |b| = π (1e-12) and a − c of q (1e-9, mod 2π), at ψ* and around it."""
    q = Q_BENT.copy()
    q[joint] = np.pi
    pose = forward_kinematics(q)
    psi = arm_angle(q)[0] + np.array([0.0, 1e-9, -1e-9, 1e-6])
    _, sol = _solutions(q, (1, 1, 1), psi)
    assert_reaches(sol, pose)
    a, b, c = ALIGNED[joint]
    assert abs(sol[0, b] - np.pi) <= 1e-12
    assert_same_angle(sol[0, a] - sol[0, c], q[a] - q[c], atol=1e-9)


def test_feasibility_at_aligned_axes_agrees_with_the_ik():
    """Poses with q3 = 0 and q6 = 0 (or q2 = 0) have their singular arm angle ψ* on the
    feasibility grid: q3 = 0 puts the elbow in the vertical plane through S and W, the
    reference plane (ψ* = 0) or that plane turned half round (ψ* = ±π, the grid's −π). ψ*
    is inside the feasible intervals exactly when the IK's joint vector there is inside the
    limits."""
    rng = np.random.default_rng(7)
    n = 120
    q = rng.uniform(-1.0, 1.0, (n, 7)) * np.minimum(Q_LIMIT_RAD, 3.0)
    q[:, 3] = np.sign(q[:, 3]) * (0.3 + 0.8 * np.abs(q[:, 3]) / 3.0)  # elbow bent
    q[:, 1] = np.sign(q[:, 1]) * (0.3 + 0.8 * np.abs(q[:, 1]) / 3.0)
    q[:, 2] = 0.0
    q[n // 2:, 1] = 0.0  # the shoulder pair aligned in half, the wrist pair in the other
    q[:n // 2, 5] = 0.0
    member = np.empty(n, dtype=bool)
    inside = np.empty(n, dtype=bool)
    for i in range(n):
        gc = tuple(int(x) for x in global_configuration(q[i]))
        pose = forward_kinematics(q[i])
        psi_star = 0.0 if abs(arm_angle(q[i])[0]) < 1.0 else -np.pi
        q0 = inverse_kinematics(pose, psi_star, gc, check_limits=False)[0]
        assert min(abs(q0[1]), abs(q0[5])) <= 1e-12  # the singularity
        inside[i] = np.all(np.abs(q0) <= Q_LIMIT_RAD)
        intervals = feasible_arm_angle_intervals(pose, gc)[0]
        # an interval end from bisection may lie ~1e-16 past the grid point: 1e-12 slack
        member[i] = any((psi_star - lo + 1e-12) % (2 * np.pi) <= hi - lo + 2e-12
                        for lo, hi in intervals)
    assert 0 < inside.sum() < n  # both kinds occur
    np.testing.assert_array_equal(member, inside)


def test_swivel_of_minus_pi_from_the_offset_is_pi():
    """A wrist in the base x–z plane has Φ° = 0 (the reference elbow in that vertical plane,
    exactly); Φ = −π is then ψ = −π, returned as π: the documented range is (−π, π]."""
    pose = np.eye(4)
    pose[:3, :3] = np.diag([1.0, -1.0, -1.0])
    pose[:3, 3] = [0.5, 0.0, 0.4]
    assert swivel_offset_rad(pose, 1)[0] == 0.0
    assert arm_angle_from_swivel(np.array([-np.pi]), pose, 1)[0] == np.pi


def test_swivel_at_plus_and_minus_pi_gives_one_solution():
    """Φ = π and Φ = −π are one elbow position (the highest): the same ψ up to 2π, the same
    joints (1e-12), Φ of the result ≡ π (1e-9); and Φ = π ∓ 1e-9 lands 1e-9 away (no jump
    across the wrap)."""
    q = np.array([0.3, 0.5, 0.2, 1.0, 0.4, 0.6, 0.2])
    pose = forward_kinematics(q)
    phi = np.array([np.pi, -np.pi, np.pi - 1e-9, -np.pi + 1e-9])
    poses = np.repeat(pose[None], phi.size, 0)
    psi = arm_angle_from_swivel(phi, poses, 1)
    assert np.all(np.abs(psi) <= np.pi)
    assert abs(wrap(psi[0] - psi[1])) < 1e-12
    sol = inverse_kinematics(poses, psi, (1, 1, 1), check_limits=False)
    np.testing.assert_allclose(sol[0], sol[1], atol=1e-12)
    assert_same_angle(swivel_from_joints(sol) - phi, 0.0, atol=1e-9)
    np.testing.assert_allclose(sol[2:], np.tile(sol[0], (2, 1)), atol=1e-7)
    # ψ = ±π directly: one solution
    np.testing.assert_allclose(*inverse_kinematics(poses[:2], [np.pi, -np.pi], (1, 1, 1),
                                                   check_limits=False), atol=1e-12)


@settings(max_examples=300, deadline=None)
@given(regular_joint_vectors())
def test_round_trip_q_pose_gc_psi(q):
    """q → (pose, GC, ψ) → IK → q to 1e-9 rad away from singularities."""
    gc = tuple(int(x) for x in global_configuration(q))
    q_back = inverse_kinematics(forward_kinematics(q), arm_angle(q), gc)
    np.testing.assert_allclose(q_back[0], q, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(regular_joint_vectors(), st.sampled_from(GLOBAL_CONFIGURATIONS), st.floats(-np.pi, np.pi))
def test_every_returned_solution_reaches_the_pose_within_limits(q, gc, psi):
    pose = forward_kinematics(q)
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
# at most 90 % of each range: the feasible set around q is then wider than the 1° grid step
@given(regular_joint_vectors(scale=0.9))
def test_feasible_intervals_contain_feasible_and_exclude_infeasible_arm_angles(q):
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
@given(regular_joint_vectors(), st.floats(-np.pi, np.pi))
def test_human_swivel_maps_to_the_arm_angle(q, phi):
    """Φ (method.md §Swivel angle, up = z) of the IK solution for ψ = Φ − Φ°(W) is the wanted Φ."""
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
