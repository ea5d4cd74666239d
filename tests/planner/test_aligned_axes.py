"""Aligned joint axes in the arm-angle IK: which reading applies near and at the singularity.

The module docstring of :mod:`pipeline.planner.ik` (*Aligned axes*, *The free split*): a
pair (a, b, c) with b near 0 keeps a's atan2 value unless a's two atan2 arguments are both
rounding noise (then a is the ψ → ψ*⁺ limit), and a = 0 where the ψ-derivatives vanish too
(the arm straight).
"""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.planner.ik import (
    arm_angle,
    feasible_arm_angle_intervals,
    global_configuration,
    inverse_kinematics,
)
from pipeline.planner.kinematics import forward_kinematics
from tests.assertions import assert_same_angle

#: The joint pairs (a, b, c) of the aligned-axes singularities: (q1, q2, q3), (q5, q6, q7).
ALIGNED = {1: (0, 1, 2), 5: (4, 5, 6)}
Q_BENT = np.array([0.3, 0.5, 0.2, 1.0, 0.4, 0.6, 0.2])
#: KUKA LBR iiwa 14 R820 data sheet: joints 3 and 5 turn ±170°.
Q3_LIMIT_RAD = Q5_LIMIT_RAD = np.radians(170.0)


def _reaches(q_ik: np.ndarray, pose: np.ndarray, atol: float = 1e-9) -> None:
    """Each joint vector (7,) or (n, 7) reaches the flange pose (4, 4): rotation entries and
    position (m) within ``atol``."""
    flange = forward_kinematics(np.atleast_2d(q_ik))[:, :3]
    np.testing.assert_allclose(flange, np.broadcast_to(pose[:3], flange.shape), atol=atol)


@pytest.mark.parametrize("c_rad", [np.pi / 2, -np.pi / 2])
@pytest.mark.parametrize("joint", [1, 5])
def test_nearly_aligned_axes_with_a_at_zero_keep_their_regular_reading(joint, c_rad):
    """b = 1e-10 with a = 0 and c = ±π/2: a's atan2 numerator is rounding noise but its
    denominator (∝ sin b cos a) is not, and c's denominator (∝ sin b cos c) is; so this is
    no free split. The IK at q's own arm angle and GC returns q: b to 1e-12, the other
    joints to 1e-9, a and c within the pose's conditioning 1e-15/|sin b| (+ 1e-9), not a
    jump of π/2 or π to the ψ → ψ*⁺ limit; the pose is reached (1e-9)."""
    a, b, c = ALIGNED[joint]
    q = Q_BENT.copy()
    q[a], q[b], q[c] = 0.0, 1e-10, c_rad
    gc = tuple(int(x) for x in global_configuration(q))
    pose = forward_kinematics(q)
    sol = inverse_kinematics(pose[None], arm_angle(q), gc, check_limits=False)[0]
    _reaches(sol, pose)
    assert abs(sol[b] - q[b]) <= 1e-12
    others = [j for j in range(7) if j not in (a, b, c)]
    np.testing.assert_allclose(sol[others], q[others], atol=1e-9)
    assert_same_angle(sol[[a, c]], q[[a, c]], atol=1e-15 / np.sin(1e-10) + 1e-9)


#: The arm straight up (q2 = q4 = 0): joints 1, 3 and 5 turn about the one vertical line,
#: which is also the shoulder–wrist line u (so the reference plane is q1° = 0).
Q_STRAIGHT_UP = np.array([0.3, 0.0, 0.2, 0.0, 0.4, 0.6, 0.2])
SIGMA_RAD = 0.9  # q1 + q3 + q5 of Q_STRAIGHT_UP: all the pose fixes of those three


@pytest.mark.parametrize("gc2", [1, -1])
def test_straight_arm_up_takes_q1_zero_and_turns_joint_3_by_the_arm_angle(gc2):
    """ψ moves neither axis of the pair (q1, q3): the documented split a = 0 (exactly).
    Turning the arm by ψ about u = z from the reference plane (q1° = q2° = q3° = 0) is then
    R_03 = Rz(ψ) R_03°: q3 = ψ (wrapped); q5 = σ − ψ (wrapped) carries the rest of the
    pose's turn about z; q2 = q4 = 0 and q6, q7 as given (1e-12); the pose is reached."""
    psi = np.linspace(-np.pi, np.pi, 13)[1:]
    pose = forward_kinematics(Q_STRAIGHT_UP)
    sol = inverse_kinematics(np.repeat(pose[None], psi.size, 0), psi, (gc2, 1, 1),
                             check_limits=False)
    _reaches(sol, pose)
    assert np.all(sol[:, 0] == 0.0)
    np.testing.assert_allclose(sol[:, [1, 3]], 0.0, atol=1e-12)
    assert_same_angle(sol[:, 2], psi, atol=1e-12)
    assert_same_angle(sol[:, 4], SIGMA_RAD - psi, atol=1e-12)
    np.testing.assert_allclose(sol[:, 5:], np.tile(Q_STRAIGHT_UP[5:], (psi.size, 1)),
                               atol=1e-12)


def test_straight_arm_up_feasible_arm_angles_in_closed_form():
    """With q1 = 0, q3 = ψ and q5 = wrap(σ − ψ) (above), the limits ±170° of q3 and q5 leave
    ψ ∈ [−170°, σ − 360° + 170°] ∪ [σ − 170°, 170°]: the gap is where σ − ψ lies between
    +170° and 360° − 170°. Ends to the bisection's 2π/360/2²⁴ rad (1e-8 here)."""
    lo3, hi3 = -Q3_LIMIT_RAD, Q3_LIMIT_RAD
    want = [[lo3, SIGMA_RAD - 2 * np.pi + Q5_LIMIT_RAD], [SIGMA_RAD - Q5_LIMIT_RAD, hi3]]
    got = feasible_arm_angle_intervals(forward_kinematics(Q_STRAIGHT_UP), (1, 1, 1))[0]
    np.testing.assert_allclose(got, want, atol=1e-8)
