"""Shimizu's A, B, C (ik.shimizu_matrices) against a rotation built independently.

R_03(ψ) = R_u(ψ) R_03° with R_u(ψ) the rotation by ψ about the unit shoulder–wrist line
(scipy's rotation vector, not Rodrigues' formula as written in the code), and
R_47(ψ) = R_34ᵀ R_03(ψ)ᵀ R_07 with R_34 read from the DH chain's forward kinematics.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pipeline.planner.ik import arm_angle_coefficients
from pipeline.planner.kinematics import Q_LIMIT_RAD, dh_transforms, forward_kinematics


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-0.9, 0.9), min_size=7, max_size=7),
       st.floats(-np.pi, np.pi), st.sampled_from([(1, 1, 1), (-1, -1, 1), (1, -1, -1)]))
def test_r03_and_r47_are_the_turned_reference_arm(fractions, psi, gc):
    q = np.asarray(fractions) * Q_LIMIT_RAD
    q[3] = gc[1] * max(abs(q[3]), 0.3)  # an elbow bent in the GC's sense (u, R_03° regular)
    pose = forward_kinematics(q)[None]
    coef = arm_angle_coefficients(pose, gc)
    a, b, c = coef["flat"][0]  # (18,) each: R_03 then R_47, row by row
    r03 = (a * np.sin(psi) + b * np.cos(psi) + c)[:9].reshape(3, 3)
    r47 = (a * np.sin(psi) + b * np.cos(psi) + c)[9:].reshape(3, 3)
    turn = Rotation.from_rotvec(psi * coef["u"][0]).as_matrix()
    np.testing.assert_allclose(r03, turn @ coef["R_ref"][0], atol=1e-12)
    r34 = dh_transforms(np.r_[0, 0, 0, coef["q4"][0], 0, 0, 0])[3, :3, :3]
    np.testing.assert_allclose(r47, r34.T @ r03.T @ pose[0, :3, :3], atol=1e-12)
