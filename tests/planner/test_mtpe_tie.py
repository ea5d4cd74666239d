"""MTPE's order of global configurations: ties of equal numbers are broken by a rule.

Mirror global configurations reach the same limiting joint speed (a GC6 flip leaves q1–q4
unchanged), so their stretch keys are equal in exact arithmetic and differ by rounding
only; the order must not depend on that rounding.
"""

from __future__ import annotations

import numpy as np

from pipeline.planner.ik import arm_angle_coefficients, inverse_kinematics
from pipeline.planner.kinematics import forward_kinematics
from pipeline.planner.mtpe import (
    ENERGY_TIE_J,
    STRETCH_TIE_REL,
    _energy_at_arm_angles,
    rank_configurations,
)


def test_ties_within_the_tolerances_fall_to_energy_then_to_the_first():
    """Hand-worked: stretch 0.9 first; of the three at stretch ≈ 1, index 1, then 2, then 0.

    Index 1's stretch is 1e-12 above 1.0 (rounding, within STRETCH_TIE_REL), so it ties
    with 0 and 2; its energy is 1e-12 J above index 2's 49 J (within ENERGY_TIE_J), so the
    two tie and the first, index 1, comes next; then 2 (49 J), then 0 (50 J). Plain
    lexicographic sorting would give [3, 2, 0, 1] (the rounding decides).
    """
    keys = [(1.0, 50.0), (1.0 + 1e-12, 49.0 + 1e-12), (1.0, 49.0), (0.9, 60.0)]
    assert sorted(range(4), key=lambda i: keys[i]) == [3, 2, 0, 1]
    assert rank_configurations(keys) == [3, 1, 2, 0]


def test_real_differences_keep_the_lexicographic_order():
    """Beyond the tolerances: least stretch, then least energy, as sorting gives."""
    keys = [(1.0 + 1e-6, 10.0), (1.0, 50.0), (1.0, 50.0 - 1e-6), (2.0, 1.0)]
    assert rank_configurations(keys) == [2, 1, 0, 3]
    assert rank_configurations([]) == []
    assert 1e-9 <= ENERGY_TIE_J and STRETCH_TIE_REL <= 1e-9


def test_wrist_mirror_configurations_tie_on_the_shoulder_joints_only():
    """GC (1, 1, −1) is GC (1, 1, 1) with q5, q7 turned by π and −q6 (the same wrist centre).

    q1–q4 agree (to rounding): a stretch set by one of them is the same number in both
    GCs up to rounding, hence the relative tolerance. Link 5's centre of mass lies off its
    axis (0.14 m), so the energies differ by far more than ENERGY_TIE_J.
    """
    q = np.array([0.3, 0.7, -0.4, 1.1, 0.5, 0.9, 0.2])
    pose = forward_kinematics(q)[None]
    q_a = inverse_kinematics(pose, 0.2, (1, 1, 1), check_limits=False)[0]
    q_b = inverse_kinematics(pose, 0.2, (1, 1, -1), check_limits=False)[0]
    np.testing.assert_allclose(q_b[:4], q_a[:4], atol=1e-12)
    np.testing.assert_allclose(q_b[5], -q_a[5], atol=1e-12)
    np.testing.assert_allclose(np.cos(q_b[[4, 6]]), -np.cos(q_a[[4, 6]]), atol=1e-12)
    e_a, e_b = (_energy_at_arm_angles(arm_angle_coefficients(pose, gc), np.array([0.2]))[0]
                for gc in ((1, 1, 1), (1, 1, -1)))
    assert abs(e_a - e_b) > 1e3 * ENERGY_TIE_J
