"""Minimum-total-potential-energy (MTPE) arm angle: the baseline planner of paper §6.

At every sample of the end-effector path the arm angle ψ is the one, inside the joint-limit
feasible set, that minimises the links' total gravitational potential energy
``E = g Σ m_i z_i`` (z_i the height of link i's centre of mass), as in the MTPE planner the
paper compares with (its ref. [7]).

Link masses and centres of mass are the ``<inertial>`` values of pybullet's
``pybullet_data/kuka_iiwa/model.urdf`` (links 1–7: 4, 4, 3, 2.7, 1.7, 1.8, 0.3 kg), whose
joint frames coincide with the DH chain of :mod:`pipeline.planner.kinematics` up to a
constant rotation per link; the centres below are those URDF values re-expressed in the DH
link frames (checked against pybullet in ``tests/test_planner_mtpe.py``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pipeline.planner.ik import _joints_from_coefficients, arm_angle_coefficients
from pipeline.planner.kinematics import DH_ALPHA_RAD, DH_D_M, Q_LIMIT_RAD

FloatArray = NDArray[np.float64]

GRAVITY_MPS2 = 9.81
#: Link masses (kg), URDF inertials of links 1–7.
LINK_MASS_KG = np.array([4.0, 4.0, 3.0, 2.7, 1.7, 1.8, 0.3])
#: Link centres of mass (m) in DH frames 1–7 (from the URDF inertial origins).
LINK_COM_M = np.array([
    [0.0, 0.0825, -0.03],
    [-0.0003, 0.042, 0.059],
    [0.0, -0.0855, -0.03],
    [0.0, -0.034, 0.067],
    [-0.0001, 0.1395, -0.021],
    [0.0, 0.0004, 0.0006],
    [0.0, 0.0, -0.025],
])


def link_com_heights(q: ArrayLike) -> FloatArray:
    """Heights z (m, base frame) of the seven links' centres of mass, shape (..., 7).

    Only the third row of each ``R_{0,i}`` is propagated (``row_i = row_{i-1} Rz(q_i)
    Rx(α_i)``), which is all the energy needs; vectorised over any leading shape.
    """
    q_ = np.asarray(q, dtype=np.float64)
    shape = q_.shape[:-1]
    r0, r1, r2 = np.zeros(shape), np.zeros(shape), np.ones(shape)
    z_origin = np.zeros(shape)
    heights = np.empty(q_.shape)
    ca, sa = np.cos(DH_ALPHA_RAD), np.sin(DH_ALPHA_RAD)
    for i in range(7):  # over the 7 links, vectorised over samples
        z_origin = z_origin + DH_D_M[i] * r2
        c, s = np.cos(q_[..., i]), np.sin(q_[..., i])
        a, b = r0 * c + r1 * s, -r0 * s + r1 * c
        r0, r1, r2 = a, b * ca[i] + r2 * sa[i], -b * sa[i] + r2 * ca[i]
        com = LINK_COM_M[i]
        heights[..., i] = z_origin + r0 * com[0] + r1 * com[1] + r2 * com[2]
    return heights


def potential_energy_j(q: ArrayLike) -> FloatArray:
    """Total gravitational potential energy (J) of the links, joint vectors (..., 7)."""
    return np.asarray(GRAVITY_MPS2 * link_com_heights(q) @ LINK_MASS_KG, dtype=np.float64)


def minimum_energy_arm_angle(pose: ArrayLike, gc: tuple[int, int, int], n_grid: int = 48,
                             n_refine: int = 30) -> tuple[FloatArray, FloatArray]:
    """Per pose, the feasible arm angle ψ (rad) of least potential energy.

    A uniform grid of ``n_grid`` ψ values finds the best feasible grid point; a golden-section
    search in the grid cell either side refines it (infeasible ψ count as +∞), vectorised
    over poses.

    Parameters
    ----------
    pose
        Flange poses (base frame), shape (N, 4, 4).
    gc
        Global configuration (sign q2, sign q4, sign q6).
    n_grid, n_refine
        Grid size and golden-section steps.

    Returns
    -------
    psi_rad, energy_j
        Shape (N,) each; NaN / +∞ where no ψ on the grid is feasible.
    """
    t = np.asarray(pose, dtype=np.float64).reshape(-1, 4, 4)
    coef = arm_angle_coefficients(t, gc)
    step = 2.0 * np.pi / n_grid
    grid = -np.pi + step * np.arange(n_grid)

    def energy(psi: FloatArray) -> FloatArray:
        q = _joints_from_coefficients(coef, psi)
        e = potential_energy_j(q)
        return np.where(np.all(np.abs(q) <= Q_LIMIT_RAD, axis=-1), e, np.inf)

    e_grid = energy(np.broadcast_to(grid, (t.shape[0], n_grid)))
    j = np.argmin(e_grid, axis=1)
    best_psi = grid[j]
    best_e = e_grid[np.arange(t.shape[0]), j]
    lo, hi = best_psi - step, best_psi + step
    ratio = (np.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    f1, f2 = energy(x1), energy(x2)
    for _ in range(n_refine):  # golden-section steps, vectorised over poses
        left = f1 < f2
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        x2n = np.where(left, x1, lo + ratio * (hi - lo))
        x1n = np.where(left, hi - ratio * (hi - lo), x2)
        fn = energy(np.where(left, x1n, x2n))
        f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
        x1, x2 = x1n, x2n
        for x, f in ((x1, f1), (x2, f2)):
            better = f < best_e
            best_psi = np.where(better, x, best_psi)
            best_e = np.where(better, f, best_e)
    best_psi = np.where(np.isfinite(best_e), best_psi, np.nan)
    return np.asarray(best_psi, dtype=np.float64), np.asarray(best_e, dtype=np.float64)
