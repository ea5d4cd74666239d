"""MTPE baseline (paper §6): link centres of mass against the URDF, least-energy arm angle."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.planner import plan_motion
from pipeline.planner.ik import arm_angle, global_configuration, inverse_kinematics
from pipeline.planner.kinematics import Q_LIMIT_RAD, forward_kinematics, link_frames
from pipeline.planner.mtpe import (
    LINK_COM_M,
    LINK_MASS_KG,
    link_com_heights,
    minimum_energy_arm_angle,
    potential_energy_j,
    track_local_minimum,
)
from tests.paper_model import paper_model

pybullet = pytest.importorskip("pybullet")
pybullet_data = pytest.importorskip("pybullet_data")


def test_centres_of_mass_match_pybullet():
    """Link COM heights equal pybullet's link inertial frames of model.urdf within 1e-6 m."""
    client = pybullet.connect(pybullet.DIRECT)
    try:
        robot = pybullet.loadURDF(f"{pybullet_data.getDataPath()}/kuka_iiwa/model.urdf",
                                  useFixedBase=True, physicsClientId=client)
        masses = [pybullet.getDynamicsInfo(robot, j, physicsClientId=client)[0]
                  for j in range(7)]
        np.testing.assert_allclose(masses, LINK_MASS_KG)
        rng = np.random.default_rng(3)
        for q in rng.uniform(-1, 1, (30, 7)) * Q_LIMIT_RAD:
            for j in range(7):
                pybullet.resetJointState(robot, j, float(q[j]), physicsClientId=client)
            com = np.array([pybullet.getLinkState(robot, j, computeForwardKinematics=True,
                                                  physicsClientId=client)[0]
                            for j in range(7)])
            np.testing.assert_allclose(link_com_heights(q), com[:, 2], atol=1e-6)
            # the full DH frames give the same 3-D centres
            frames = link_frames(q)
            full = np.einsum("lij,lj->li", frames[:, :3, :3], LINK_COM_M) + frames[:, :3, 3]
            np.testing.assert_allclose(full, com, atol=1e-6)
    finally:
        pybullet.disconnect(client)


def test_energy_ignores_the_vertical_base_axis_and_counts_every_kilogram():
    rng = np.random.default_rng(5)
    q = rng.uniform(-1, 1, (20, 7)) * Q_LIMIT_RAD
    turned = q.copy()
    turned[:, 0] = rng.uniform(-2.9, 2.9, 20)  # q1 turns about the base z axis
    np.testing.assert_allclose(potential_energy_j(turned), potential_energy_j(q), atol=1e-12)
    assert LINK_MASS_KG.sum() == pytest.approx(17.5)


def test_least_energy_arm_angle_beats_a_dense_grid():
    q = np.array([0.3, 0.8, -0.4, 1.3, 0.6, -0.9, 0.2])
    gc = tuple(int(x) for x in global_configuration(q))
    pose = forward_kinematics(q)[None]
    psi, energy = minimum_energy_arm_angle(pose, gc)
    grid = np.linspace(-np.pi, np.pi, 20001)
    sol = inverse_kinematics(np.repeat(pose, grid.size, 0), grid, gc, check_limits=False)
    ok = np.all(np.abs(sol) <= Q_LIMIT_RAD, axis=1)
    e_grid = potential_energy_j(sol[ok])
    assert energy[0] <= e_grid.min() + 1e-6
    q_best = inverse_kinematics(pose, psi, gc)
    assert potential_energy_j(q_best)[0] == pytest.approx(energy[0], abs=1e-9)


def test_mtpe_plan_sits_in_a_local_energy_minimum_at_every_sample():
    model = paper_model()
    start, target = (0.7, 0.0, 0.45), (0.6, 0.35, 0.75)
    hmp = plan_motion(model, "delivery", start, target, method="hmp")
    mtpe = plan_motion(model, "delivery", start, target, method="mtpe")
    np.testing.assert_allclose(mtpe.p_m, hmp.p_m, atol=1e-12)  # the same flange path
    assert mtpe.info["duration_s"] == hmp.info["duration_s"]
    assert mtpe.info["r_phi1"] is None and mtpe.info["decided_hamp_1"] is None
    assert mtpe.info["T_phi1_s"] is None
    gc = tuple(mtpe.info["global_configuration"])
    poses = forward_kinematics(mtpe.q_rad)
    psi = arm_angle(mtpe.q_rad)
    e0 = potential_energy_j(mtpe.q_rad)
    for delta in (-1e-3, 1e-3):  # neighbours: higher energy or beyond a joint limit
        q = inverse_kinematics(poses, psi + delta, gc, check_limits=False)
        inside = np.all(np.abs(q) <= Q_LIMIT_RAD, axis=1)
        assert np.all(potential_energy_j(q)[inside] >= e0[inside] - 1e-7)
    assert potential_energy_j(mtpe.q_rad).mean() <= potential_energy_j(hmp.q_rad).mean()


def test_track_local_minimum_follows_a_basin_instead_of_jumping():
    grid = np.linspace(-np.pi, np.pi, 72, endpoint=False)
    # two basins at ψ = −1 and ψ = +1 whose depths cross half-way along the path
    depth = np.linspace(-0.5, 0.5, 9)[:, None]
    energy = -np.exp(-(grid[None] - 1.0) ** 2 / 0.1) * (1 - depth) - np.exp(
        -(grid[None] + 1.0) ** 2 / 0.1) * (1 + depth)
    index = track_local_minimum(energy)
    assert np.all(np.abs(grid[index] - grid[index[0]]) < 0.1)  # stays in its basin
    assert np.argmin(energy[0]) == index[0]
    assert np.argmin(energy[-1]) != index[-1]  # the global minimum moved to the other basin
    energy[4, :] = np.inf
    assert track_local_minimum(energy)[4] == -1


def test_closed_form_energy_equals_energy_of_the_ik_joints():
    """Energy from R_03(ψ), R_47(ψ) directly = energy of the IK joints; +∞ beyond a limit."""
    from pipeline.planner.ik import arm_angle_coefficients
    from pipeline.planner.mtpe import _energy_at_arm_angles

    rng = np.random.default_rng(11)
    q = rng.uniform(-0.9, 0.9, (40, 7)) * Q_LIMIT_RAD
    poses = forward_kinematics(q)
    gcs = global_configuration(q)
    psi = rng.uniform(-np.pi, np.pi, (40, 25))
    got = _energy_at_arm_angles(arm_angle_coefficients(poses, gcs), psi)
    for i in range(40):
        sol = inverse_kinematics(np.repeat(poses[i:i + 1], 25, 0), psi[i],
                                 tuple(int(x) for x in gcs[i]), check_limits=False)
        ok = np.all(np.abs(sol) <= Q_LIMIT_RAD, axis=1)
        np.testing.assert_allclose(got[i][ok], potential_energy_j(sol[ok]), atol=1e-9)
        assert np.all(np.isinf(got[i][~ok]))


def test_mtpe_riding_a_joint_limit_stays_near_the_least_energy():
    """A delivery whose least-energy ψ rides joint limits (q2, q3, q5, q6 at their limits):
    the plan keeps inside every limit, and its energy at every sample is within 0.15 J
    (≈ 0.3 % of the links' ~53 J) of the least feasible energy of a brute-force 0.018° ψ
    grid within ±0.3 rad of its ψ (the local minimum it follows; the global one can lie in
    another basin) — the cost of the margin and of rounding the corners where ψ meets a
    limit."""
    model = paper_model()
    motion = plan_motion(model, "delivery", (0.55, -0.25, 0.45), (0.5, 0.3, 0.4),
                         method="mtpe")
    assert np.all(np.abs(motion.q_rad) <= Q_LIMIT_RAD)
    gc = tuple(motion.info["global_configuration"])
    rows = np.linspace(0, motion.t_s.size - 1, 40).round().astype(int)
    grid = np.linspace(-np.pi, np.pi, 20001)
    poses = forward_kinematics(motion.q_rad[rows])
    psi = arm_angle(motion.q_rad[rows])
    least = []
    for pose, psi_k in zip(poses, psi, strict=True):
        sol = inverse_kinematics(np.repeat(pose[None], grid.size, 0), grid, gc,
                                 check_limits=False)
        near = np.abs(np.angle(np.exp(1j * (grid - psi_k)))) <= 0.3
        ok = np.all(np.abs(sol) <= Q_LIMIT_RAD, axis=1) & near
        least.append(potential_energy_j(sol[ok]).min())
    energy = potential_energy_j(motion.q_rad[rows])
    assert np.all(energy <= np.array(least) + 0.15)
    assert np.all(energy >= np.array(least) - 1e-3)  # the grid's own step
