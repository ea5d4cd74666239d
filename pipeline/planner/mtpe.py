"""Minimum-total-potential-energy (MTPE) arm angle: the baseline planner of paper §6.

Along the end-effector path the arm angle ψ is the one, inside the joint-limit feasible set,
that minimises the links' total gravitational potential energy ``E = g Σ m_i z_i`` (z_i the
height of link i's centre of mass), as in the MTPE planner the paper compares with (its
ref. [7]); where that ψ rides a joint limit it is kept ``feasible_margin_rad`` inside and its
corners are rounded, so the joints keep bounded accelerations (docs/method.md §MTPE
baseline).

Link masses and centres of mass are the ``<inertial>`` values of pybullet's
``pybullet_data/kuka_iiwa/model.urdf`` (links 1–7: 4, 4, 3, 2.7, 1.7, 1.8, 0.3 kg), whose
joint frames coincide with the DH chain of :mod:`pipeline.planner.kinematics` up to a
constant rotation per link; the centres below are those URDF values re-expressed in the DH
link frames (checked against pybullet in ``tests/test_planner_mtpe.py``).

:class:`MtpeStrategy` is the baseline's
:class:`~pipeline.planner.strategy.ArmAngleStrategy`: the same flange path and duration as
the human-like plan, ψ of least energy along it (:func:`minimum_energy_path`), its corners
at the joint limits smoothed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from pipeline.domain.patterns import primitive_labels
from pipeline.errors import PlanningError
from pipeline.planner.config import PlannerConfig
from pipeline.planner.decision import MovementRatios
from pipeline.planner.ik import (
    GLOBAL_CONFIGURATIONS,
    GcLike,
    arm_angle_coefficients,
    inverse_kinematics,
    project_path_to_feasible_arm_angle,
)
from pipeline.planner.kinematics import DH_ALPHA_RAD, DH_D_M, Q_LIMIT_RAD, QD_LIMIT_RADPS
from pipeline.planner.posture import StaticPostures, tolerant_order
from pipeline.planner.request import PlanRequest
from pipeline.planner.strategy import PlanFn, Selection
from pipeline.planner.timing import Timing, limit_stretch
from pipeline.planner.trajectory import (
    FlangePath,
    JointPath,
    check_continuous,
    joints_along,
    smooth_over_progress,
    smoothed_move_into_feasible,
)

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
    return _com_heights_from_cos_sin(np.cos(q_), np.sin(q_))


def _com_heights_from_cos_sin(cos_q: FloatArray, sin_q: FloatArray) -> FloatArray:
    return _com_heights([cos_q[..., i] for i in range(1, 6)],
                        [sin_q[..., i] for i in range(1, 6)], cos_q.shape[:-1])


def _com_heights(cos_q: list[FloatArray], sin_q: list[FloatArray], shape: tuple[int, ...]
                 ) -> FloatArray:
    """COM heights (..., 7) from the cosines and sines of q2 … q6 (broadcasting to ``shape``).

    Only the third row of each ``R_{0,i}`` is propagated (``row_i = row_{i-1} Rz(q_i)
    Rx(α_i)``). q1 and q7 do not change a height: joint 1 turns about the base z axis and
    link 7's centre lies on its own z axis, with α7 = 0. Terms with a zero factor (d_i = 0,
    a zero COM coordinate, the q1 and q7 terms) are left out: they add exact zeros, so the
    values are those of the full propagation.
    """
    ca, sa = _COS_ALPHA, _SIN_ALPHA
    heights = np.empty((*shape, 7))
    r0: FloatArray | float = 0.0  # z row of R_01
    r1: FloatArray | float = float(sa[0])
    r2: FloatArray | float = float(ca[0])
    z: FloatArray | float = float(DH_D_M[0])
    heights[..., 0] = _com_height(z, (r0, r1, r2), LINK_COM_M[0])
    for i in range(1, 6):  # links 2–6, vectorised over samples
        if DH_D_M[i]:
            z = z + DH_D_M[i] * r2
        c, s = cos_q[i - 1], sin_q[i - 1]
        a, b = r0 * c + r1 * s, r1 * c - r0 * s
        if sa[i] == 1.0:  # sin α = ±1 exactly: its products are sign changes, written so
            r0, r1, r2 = a, b * ca[i] + r2, r2 * ca[i] - b
        elif sa[i] == -1.0:
            r0, r1, r2 = a, b * ca[i] - r2, r2 * ca[i] + b
        else:
            r0, r1, r2 = a, b * ca[i] + r2 * sa[i], r2 * ca[i] - b * sa[i]
        heights[..., i] = _com_height(z, (r0, r1, r2), LINK_COM_M[i])
    z = z + DH_D_M[6] * r2  # link 7: α7 = 0 keeps the z row's third entry, COM on z7
    heights[..., 6] = z + r2 * LINK_COM_M[6, 2]
    return heights


def _com_height(z: FloatArray | float, row: tuple[FloatArray | float, ...],
                com: FloatArray) -> FloatArray | float:
    """Height ``z + row · com`` (m), summed in that order, without com's zero coordinates."""
    for r, c in zip(row, com, strict=True):
        if c:
            z = z + r * c
    return z


def potential_energy_j(q: ArrayLike) -> FloatArray:
    """Total gravitational potential energy (J) of the links, joint vectors (..., 7)."""
    return np.asarray(GRAVITY_MPS2 * link_com_heights(q) @ LINK_MASS_KG, dtype=np.float64)


_COS_LIMIT = np.cos(Q_LIMIT_RAD)  # |q| ≤ limit ⟺ cos q ≥ cos(limit), every limit being < π
_COS_ALPHA, _SIN_ALPHA = np.cos(DH_ALPHA_RAD), np.sin(DH_ALPHA_RAD)
#: The entries of R_03 (0) and R_47 (1) the energy needs: R03[0,1], [1,1], [2,0], [2,1],
#: [2,2]; R47[0,2], [1,2], [2,0], [2,1], [2,2].
_WHICH = np.array([0, 0, 0, 0, 0, 1, 1, 1, 1, 1])
_ROWS = np.array([0, 1, 2, 2, 2, 0, 1, 2, 2, 2])
_COLS = np.array([1, 1, 0, 1, 2, 2, 2, 0, 1, 2])
#: ... of which these 8 (R03[1,1] and R47[2,1] are not read), into R_03, R_47 flattened
#: side by side (``arm_angle_coefficients``' ``flat``).
_ENERGY_FLAT = (9 * _WHICH + 3 * _ROWS + _COLS)[[0, 2, 3, 4, 5, 6, 7, 9]]


def _energy_terms(coef: dict[str, FloatArray]) -> dict[str, FloatArray]:
    """Per-pose parts of :func:`_energy_at_arm_angles`, computed once per pose set.

    ``K`` (3, 8, N): the A, B, C parts of the entries 0, 2, 3, 4, 5, 6, 7, 9 of
    :data:`_WHICH` (1 and 8 are not needed), each times the GC sign it is read with
    (GC2·R03[0,1], −GC2·R03[2,0], R03[2,1], −GC2·R03[2,2], GC6·R47[0,2], GC6·R47[1,2],
    −GC6·R47[2,0], R47[2,2]): ±1, so the entries at ψ are the signed ones exactly.
    """
    gc2, gc6 = coef["gc"][:, 0], coef["gc"][:, 2]
    one = np.ones_like(gc2)
    signs = np.stack([gc2, -gc2, one, -gc2, gc6, gc6, -gc6, one])  # (8, N)
    k = coef["flat"][:, :, _ENERGY_FLAT].transpose(1, 2, 0)
    return {"K": np.ascontiguousarray(k * signs), "gc2": gc2, "gc6": gc6,
            "cos4": np.cos(coef["q4"]), "sin4": np.sin(coef["q4"])}


def _energy_at_arm_angles(coef: dict[str, FloatArray], psi: FloatArray) -> FloatArray:
    """Potential energy (J) at arm angles ψ (N,) or (N, M); +∞ where a joint leaves its limit.

    The joints' cosines and sines come straight from Shimizu's R_03(ψ), R_47(ψ) (e.g.
    cos q1 = GC2·R03[0,1]/|sin q2|), so no angle is computed: same values as
    ``potential_energy_j(inverse_kinematics(...))`` at a fraction of the cost. ``coef``:
    :func:`~pipeline.planner.ik.arm_angle_coefficients` (or its :func:`_energy_terms`).
    """
    terms = coef if "cos4" in coef else _energy_terms(coef)
    extra = (slice(None),) + (None,) * (psi.ndim - 1)
    k0, k1, k2 = terms["K"]
    sin, cos = np.sin(psi), np.cos(psi)

    def entry(j: int) -> FloatArray:  # signed entry j of _energy_terms' 8 at ψ
        return np.asarray(k0[j][extra] * sin + k1[j][extra] * cos + k2[j][extra])

    gc2, gc6 = terms["gc2"][extra], terms["gc6"][extra]
    c2 = np.minimum(np.maximum(entry(2), -1.0), 1.0)
    n2 = np.maximum(np.sqrt(1.0 - c2 * c2), 1e-12)
    c6 = np.minimum(np.maximum(entry(7), -1.0), 1.0)
    n6 = np.maximum(np.sqrt(1.0 - c6 * c6), 1e-12)
    shape = c2.shape
    cos4, sin4 = terms["cos4"][extra], terms["sin4"][extra]
    cos_q = [entry(0) / n2, c2, entry(1) / n2, cos4, entry(4) / n6, c6, entry(6) / n6]
    sin_q = [gc2 * n2, entry(3) / n2, sin4, entry(5) / n6, gc6 * n6]  # q2–q6
    energy = GRAVITY_MPS2 * _com_heights(cos_q[1:6], sin_q, shape) @ LINK_MASS_KG
    feasible = cos_q[0] >= _COS_LIMIT[0]
    for i in (1, 2, 4, 5, 6):
        feasible &= cos_q[i] >= _COS_LIMIT[i]
    feasible &= (terms["cos4"] >= _COS_LIMIT[3])[extra]
    return np.where(feasible, energy, np.inf)


def minimum_energy_arm_angle(pose: ArrayLike, gc: GcLike, n_grid: int = 48,
                             n_refine: int = 6, psi_guess_rad: ArrayLike | None = None,
                             initial_step_rad: float | None = None,
                             coef: dict[str, FloatArray] | None = None
                             ) -> tuple[FloatArray, FloatArray]:
    """Per pose, the feasible arm angle ψ (rad) of least potential energy.

    A uniform grid of ``n_grid`` ψ values finds the best feasible grid point (or
    ``psi_guess_rad`` is taken instead, e.g. interpolated from a coarser path). Each
    refinement step then evaluates 9 points ψ + h·(−4 … 4) (h from a quarter of the grid
    step), moves to the best feasible one and divides h by 4, so a minimum on a feasibility
    boundary is approached too; a last parabola through the best point and its neighbours
    gives the vertex when that is better. Infeasible ψ count as +∞. Vectorised over poses.

    Parameters
    ----------
    pose
        Flange poses (base frame), shape (N, 4, 4).
    gc
        Global configuration (sign q2, sign q4, sign q6), (3,) or one per pose (N, 3).
    n_grid, n_refine
        Grid size and refinement steps (final spacing: grid step / 4**(n_refine + 1)).
    psi_guess_rad
        Optional starting arm angles (N,), replacing the grid search.
    initial_step_rad
        First refinement spacing h (default a quarter of the grid step); smaller for a
        guess known to be close.
    coef
        Optional :func:`~pipeline.planner.ik.arm_angle_coefficients` of these poses and GC.

    Returns
    -------
    psi_rad, energy_j
        Shape (N,) each; NaN / +∞ where no ψ on the grid is feasible.
    """
    t = np.asarray(pose, dtype=np.float64).reshape(-1, 4, 4)
    terms = _energy_terms(arm_angle_coefficients(t, gc) if coef is None else coef)
    step = 2.0 * np.pi / n_grid
    grid = -np.pi + step * np.arange(n_grid)

    def energy(psi: FloatArray) -> FloatArray:
        return _energy_at_arm_angles(terms, psi)

    rows = np.arange(t.shape[0])
    if psi_guess_rad is None:
        e_grid = energy(np.broadcast_to(grid, (t.shape[0], n_grid)))
        j = np.argmin(e_grid, axis=1)
        best_psi, best_e = grid[j], e_grid[rows, j]
    else:
        best_psi = np.asarray(psi_guess_rad, dtype=np.float64).copy()
        best_e = energy(best_psi)
    offsets = np.arange(-4.0, 5.0)
    h = step / 4.0 if initial_step_rad is None else float(initial_step_rad)
    for _ in range(n_refine):  # pattern steps, vectorised over poses
        candidates = best_psi[:, None] + h * offsets
        e = energy(candidates)
        k = np.argmin(e, axis=1)
        better = e[rows, k] < best_e
        best_psi = np.where(better, candidates[rows, k], best_psi)
        best_e = np.where(better, e[rows, k], best_e)
        h /= 4.0
    e3 = energy(best_psi[:, None] + h * np.array([-1.0, 0.0, 1.0]))
    with np.errstate(invalid="ignore"):
        curvature = e3[:, 0] - 2.0 * e3[:, 1] + e3[:, 2]
        shift = 0.5 * h * (e3[:, 0] - e3[:, 2]) / np.where(curvature > 0, curvature, 1.0)
    vertex = best_psi + np.where(np.isfinite(curvature) & (curvature > 0),
                                 np.clip(shift, -h, h), 0.0)
    e_v = energy(vertex)
    better = e_v < best_e
    best_psi, best_e = np.where(better, vertex, best_psi), np.where(better, e_v, best_e)
    best_psi = np.where(np.isfinite(best_e), best_psi, np.nan)
    return np.asarray(best_psi, dtype=np.float64), np.asarray(best_e, dtype=np.float64)


def energy_on_arm_angle_grid(pose: ArrayLike, gc: GcLike, n_grid: int = 48,
                             coef: dict[str, FloatArray] | None = None
                             ) -> tuple[FloatArray, FloatArray]:
    """Potential energy (J) of every pose × every ψ of a uniform grid over [−π, π).

    ``coef``: optional :func:`~pipeline.planner.ik.arm_angle_coefficients` of these poses.

    Returns
    -------
    grid_rad, energy_j
        Shapes (M,) and (N, M); +∞ where a joint leaves its limits.
    """
    t = np.asarray(pose, dtype=np.float64).reshape(-1, 4, 4)
    if coef is None:
        coef = arm_angle_coefficients(t, gc)
    grid = -np.pi + 2.0 * np.pi / n_grid * np.arange(n_grid)
    energy = _energy_at_arm_angles(coef, np.broadcast_to(grid, (t.shape[0], n_grid)))
    return np.asarray(grid, dtype=np.float64), np.asarray(energy, dtype=np.float64)


def track_local_minimum(energy_j: FloatArray) -> NDArray[np.intp]:
    """Grid index of the least-energy ψ followed continuously along a path.

    The first pose takes its global minimum; each later pose the local minimum (a finite
    grid value not above its two neighbours) nearest, around the circle, to the previous
    one (the lowest index of equally near ones). A per-sample global minimum jumps between
    basins whose energies cross (the iiwa's energy is nearly flat in ψ); the followed one
    only jumps when its basin disappears. Loops over the (few) poses of a coarse subsample,
    vectorised over the grid and over paths.

    Parameters
    ----------
    energy_j
        Energies on a ψ grid, shape (N, M) or, for G paths at once, (G, N, M); +∞ where
        infeasible.

    Returns
    -------
    ndarray
        Indices (N,) or (G, N) into the grid, −1 where a pose has no feasible ψ.
    """
    e = energy_j if energy_j.ndim == 3 else energy_j[None]
    g, n, m = e.shape
    finite = np.isfinite(e)
    local = finite & (e <= np.roll(e, 1, axis=2)) & (e <= np.roll(e, -1, axis=2))
    has_local = np.asarray(local.any(axis=2), dtype=bool)
    best = np.where(finite.any(axis=2), np.argmin(e, axis=2), -1)  # (G, N)
    index = np.arange(m)
    gap = np.abs((index[None, :] - index[:, None] + m // 2) % m - m // 2)  # circular (M, M)
    out = np.empty((g, n), dtype=np.intp)
    previous = best[:, 0]
    out[:, 0] = previous
    paths = np.arange(g)
    for i in range(1, n):  # over the coarse poses only
        nearest = np.argmin(np.where(local[:, i], gap[previous], m), axis=1)
        follow = has_local[:, i] & (previous >= 0)
        previous = np.where(follow, nearest, best[paths, i])
        out[:, i] = previous
    return out if energy_j.ndim == 3 else out[0]


#: Two GCs' stretch keys (:func:`minimum_energy_path`) within this relative difference are
#: equal. Mirror GCs reach the same limiting joint speed (a GC6 flip leaves q1–q4 as they
#: are; a GC2 flip turns q1, q3 by π): equal in exact arithmetic, their computed speeds
#: differ by rounding (~1e-15 relative), which would otherwise pick the GC.
STRETCH_TIE_REL = 1e-9
#: Two GCs' mean energies (J) within this are equal. The energies are sums of ~100 J computed
#: to ~1e-13 J; two GCs that truly differ differ by far more (the least gap seen on the
#: identity requests is 7e-4 J).
ENERGY_TIE_J = 1e-9


def rank_configurations(keys: Sequence[tuple[float, float]]) -> list[int]:
    """The order in which MTPE tries GCs: least stretch, then least energy, then the first.

    ``keys`` are (stretch key, mean energy (J)) per GC, in :data:`GLOBAL_CONFIGURATIONS`
    order; stretches within :data:`STRETCH_TIE_REL` (relative) and energies within
    :data:`ENERGY_TIE_J` count as equal (:func:`~pipeline.planner.posture.tolerant_order`).
    """
    return tolerant_order(keys, abs_tol=(0.0, ENERGY_TIE_J), rel_tol=(STRETCH_TIE_REL, 0.0))


def minimum_energy_path(poses: FloatArray, progress: FloatArray, fitts_duration_s: float,
                        config: PlannerConfig,
                        gcs: Sequence[tuple[int, int, int]] = GLOBAL_CONFIGURATIONS
                        ) -> JointPath:
    """MTPE on the progress grid: the least-energy feasible ψ, followed continuously, best GC.

    On a subsample of the grid (``config.mtpe_selection_samples`` intervals, at fixed
    progress values) every GC's energy is evaluated on a ψ grid and its least-energy ψ
    followed from the start's global minimum through the nearest local minima
    (:func:`track_local_minimum`); GCs within the joint speed limits at Fitts' T come
    first, then the least mean energy, equal ones (within rounding) in GC order
    (:func:`rank_configurations`). The winner's ψ, interpolated to every grid point, is
    refined there by :func:`minimum_energy_arm_angle` (a local search), kept
    ``config.feasible_margin_rad`` inside the feasible set and smoothed over ±
    ``config.arm_angle_smoothing`` of the progress
    (:func:`~pipeline.planner.trajectory.smooth_over_progress`): the least-energy ψ rides
    joint limits, with a corner where it meets or leaves one. A GC whose path needs a
    stretch above ``max_stretch_factor_mtpe / mtpe_accept_margin`` for the joint limits
    (:func:`~pipeline.planner.timing.limit_stretch`) is passed over for the next (the one
    needing the least is kept when none is, for the re-timing to refuse with the stretch it
    needs).

    Parameters
    ----------
    poses
        Flange poses at the progress grid (n + 1, 4, 4).
    progress
        The grid τ_k (n + 1,).
    fitts_duration_s
        Fitts' T (s), for the speeds the GCs are compared at.
    config
        The planner's constants.
    gcs
        The global configurations to try.

    Raises
    ------
    PlanningError
        No GC has a feasible, continuous least-energy arm angle along the whole path.
    """
    n = poses.shape[0] - 1
    coarse_index = np.unique(np.round(
        np.linspace(0, n, config.mtpe_selection_samples + 1)).astype(np.intp))
    coarse = poses[coarse_index]
    n_c = coarse.shape[0]
    coarse_all = np.tile(coarse, (len(gcs), 1, 1))  # every GC × the subsample in one batch
    gc_rows = np.repeat(np.asarray(gcs), n_c, axis=0)
    coef_all = arm_angle_coefficients(coarse_all, gc_rows)
    grid, energy_all = energy_on_arm_angle_grid(coarse_all, gc_rows, coef=coef_all)
    index_all = track_local_minimum(energy_all.reshape(len(gcs), n_c, -1)).ravel()
    q_all = inverse_kinematics(coarse_all, grid[index_all], gcs[0], check_limits=False,
                               coef=coef_all)  # each GC's rows in its own GC
    dt_coarse_s = np.diff(progress[coarse_index])[:, None] * fitts_duration_s
    ranked = []
    for k, gc in enumerate(gcs):  # compare the GCs on the subsample, then solve in full
        energy_k = energy_all[k * n_c:(k + 1) * n_c]
        index = index_all[k * n_c:(k + 1) * n_c]
        if np.any(index < 0):
            continue
        psi = grid[index]
        q = q_all[k * n_c:(k + 1) * n_c]
        speed = (np.abs(np.diff(q, axis=0)) / dt_coarse_s if n_c > 1 else np.zeros((1, 7)))
        energy = energy_k[np.arange(n_c), index]
        key = (max(float(np.max(speed / QD_LIMIT_RADPS)), 1.0), float(energy.mean()))
        ranked.append((key, gc, psi))  # no stretch first, then least energy
    accept = config.max_stretch_factor_mtpe / config.mtpe_accept_margin
    fallback: tuple[float, JointPath] | None = None
    for i in rank_configurations([key for key, _, _ in ranked]):
        _, gc, psi_coarse = ranked[i]
        guess = np.interp(np.arange(n + 1), coarse_index, np.unwrap(psi_coarse))
        coef = arm_angle_coefficients(poses, gc)
        psi, energy = minimum_energy_arm_angle(poses, gc, psi_guess_rad=guess, coef=coef)
        if not np.all(np.isfinite(energy)):
            continue
        psi = project_path_to_feasible_arm_angle(poses, psi, gc, config.feasible_margin_rad,
                                                 coef, n_bisect=30)
        if not np.all(np.isfinite(psi)):
            continue
        knots = smoothed_move_into_feasible(
            poses, gc, np.zeros(n + 1), np.unwrap(psi), config.feasible_margin_rad,
            config.arm_angle_smoothing, coef)
        correction = partial(smooth_over_progress, knots, config.arm_angle_smoothing)
        q, _ = joints_along(gc, correction(progress), poses, coef)
        path = JointPath(progress, q, gc, correction)
        stretch, _ = limit_stretch(q, fitts_duration_s, config.velocity_margin)
        if stretch <= accept:
            check_continuous(q, gc, config.max_joint_step_rad)
            return path
        if fallback is None or stretch < fallback[0]:
            fallback = (stretch, path)
    if fallback is not None:  # the re-timing will refuse it with the stretch it needs
        return fallback[1]
    raise PlanningError("MTPE: no global configuration has a feasible, continuous "
                        "least-energy arm angle along the whole path")


@dataclass(frozen=True, slots=True)
class MtpeStrategy:
    """The MTPE baseline's :class:`~pipeline.planner.strategy.ArmAngleStrategy`."""

    config: PlannerConfig

    @property
    def max_stretch(self) -> float:
        """``config.max_stretch_factor_mtpe``."""
        return self.config.max_stretch_factor_mtpe

    def select(self, candidates: Sequence[StaticPostures], plan: PlanFn) -> Selection:
        """One plan; the best static postures (if any) only enter R_d and the report."""
        postures = candidates[0] if candidates else None
        return Selection(plan(postures), postures, ())

    def allocate(self, req: PlanRequest, postures: StaticPostures | None,
                 ratios: MovementRatios, fitts_duration_s: float) -> None:
        """None: MTPE neither decides HAMPs nor times Φ."""
        return None

    def joint_path(self, req: PlanRequest, postures: StaticPostures | None, timing: Timing,
                   path: FlangePath) -> JointPath:
        """The least-energy joint path (:func:`minimum_energy_path`) at Fitts' T."""
        return minimum_energy_path(path.poses, path.progress, timing.duration_s, self.config)

    def labels(self, req: PlanRequest, postures: StaticPostures | None, timing: Timing,
               t_s: FloatArray, phi_rad: FloatArray, o_changes: bool) -> NDArray[np.str_]:
        """Φ active where its measured speed is above the analysis' thresholds.

        Above ``config.phi_active_fraction`` of its peak speed and
        ``config.phi_active_floor_radps``; runs shorter than the analysis' shortest segment
        are merged (opening then closing), as the analysis does.
        """
        phi_speed = np.abs(np.gradient(phi_rad, t_s))
        active = phi_speed > max(self.config.phi_active_fraction * float(phi_speed.max()),
                                 self.config.phi_active_floor_radps)
        width = max(round(req.min_segment_s * req.rate_hz), 1)
        structure = np.ones(width, dtype=bool)
        active = ndimage.binary_closing(ndimage.binary_opening(active, structure), structure)
        return primitive_labels(active, True, o_changes)
