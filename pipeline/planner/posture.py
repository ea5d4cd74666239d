"""Step 1 of the planner (paper §5, Fig. 7): static human-like postures.

The model's swivel model gives the human-like Φ at the wrist positions of start, phase
boundary and target (:func:`human_like_swivel_rad`); per global configuration (GC) the
robot holds the feasible Φ nearest to it (:func:`static_posture_candidates`), and
:func:`static_report` says in the sidecar how far that is from the human-like one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pipeline.domain.angles import wrap_angle
from pipeline.errors import ModelError
from pipeline.model.types import SwivelModel
from pipeline.planner.config import FEASIBLE_MARGIN_RAD
from pipeline.planner.diagnostics import StaticReport
from pipeline.planner.ik import (
    GLOBAL_CONFIGURATIONS,
    arm_angle_coefficients,
    arm_angle_from_swivel,
    inverse_kinematics,
    project_to_feasible_arm_angle,
)
from pipeline.planner.kinematics import ARM_LENGTH_M, D_BS_M, Q_LIMIT_RAD

FloatArray = NDArray[np.float64]

#: Names of the swivel model's body-frame inputs (pipeline.stages.posture: x_f, x_l, x_u)
#: → base-frame axis (x forward, y left, z up).
SWIVEL_INPUT_AXES = {"x_f": 0, "x_l": 1, "x_u": 2, "forward": 0, "left": 1, "up": 2}


def human_like_swivel_rad(swivel_model: SwivelModel, wrist_m: ArrayLike) -> FloatArray:
    """Static human-like Φ (rad) at robot wrist positions (N, 3), base frame.

    The model's form: Φ = intercept_rad + Σ c_i x_i with x the wrist position relative to the
    shoulder divided by the arm length, in the body frame (inputs ``x_f, x_l, x_u`` =
    forward, left, up, as ``pipeline.stages.posture`` exports them; the robot base frame's
    x, y, z). The robot's x uses its own shoulder and arm length (d3 + d5).

    Raises
    ------
    ModelError
        No intercept, as many coefficients as inputs, or an input name not in
        :data:`SWIVEL_INPUT_AXES`.
    """
    inputs = swivel_model.inputs or ()
    coefficients = swivel_model.coefficients_rad or ()
    if len(inputs) != len(coefficients):
        raise ModelError(f"swivel_model has {len(inputs)} inputs but {len(coefficients)} "
                         "coefficients")
    unknown = [name for name in inputs if name not in SWIVEL_INPUT_AXES]
    if unknown:
        raise ModelError(f"swivel_model inputs {unknown} unknown (known: "
                         f"{', '.join(SWIVEL_INPUT_AXES)})")
    if swivel_model.intercept_rad is None:
        raise ModelError("swivel_model lacks intercept_rad")
    w = np.atleast_2d(np.asarray(wrist_m, dtype=np.float64))
    x = (w - np.array([0.0, 0.0, D_BS_M])) / ARM_LENGTH_M
    phi = np.full(w.shape[0], float(swivel_model.intercept_rad))
    for name, c in zip(inputs, coefficients, strict=True):
        phi = phi + float(c) * x[:, SWIVEL_INPUT_AXES[name]]
    return phi


@dataclass(frozen=True, slots=True)
class StaticPostures:
    """Static swivel angles at start, phase boundary and target in one global configuration.

    ``cost_rad`` = |ΔΦ| at start + target (what the plan holds there), ``mid_cost_rad`` the
    same at the phase boundary (a tie-break: it only enters R_d1, R_d2); ΔΦ = the static Φ
    minus the human-like one, 0 where the human-like Φ is feasible.
    """

    gc: tuple[int, int, int]
    phi_rad: tuple[float, float, float]
    cost_rad: float
    mid_cost_rad: float = 0.0


def tolerant_order(keys: Sequence[Sequence[float]], abs_tol: Sequence[float],
                   rel_tol: Sequence[float] | None = None) -> list[int]:
    """Indices of ``keys`` in lexicographic order, values within a tolerance counted equal.

    Repeatedly, among the entries left: those whose first value is within
    ``abs_tol[0] + rel_tol[0] * |least|`` of the least are tied; of these, those whose second
    value is within its tolerance of their least; and so on; the first (lowest index) of
    the last tied set comes next. Why: GCs that mirror each other give equal costs in exact
    arithmetic, and without a tolerance the rounding of two equal numbers picks the GC (and
    any change to the arithmetic changes the plan). Without ties this is the lexicographic
    order.
    """
    rel = rel_tol if rel_tol is not None else [0.0] * len(abs_tol)
    remaining = list(range(len(keys)))
    order = []
    while remaining:
        tied = remaining
        for level, (a, r) in enumerate(zip(abs_tol, rel, strict=True)):
            least = min(keys[i][level] for i in tied)
            tied = [i for i in tied if keys[i][level] <= least + a + r * abs(least)]
        order.append(tied[0])
        remaining.remove(tied[0])
    return order


#: Two GCs' moves at start + target (rad) within this are equal, so that the phase boundary
#: decides between GCs that differ there by a hair only.
COST_TIE_RAD = 1e-6
#: Two moves at the phase boundary, or two projections of the Φ bell (rad), within this are
#: equal: mirror GCs give the same Φ in exact arithmetic and differ by rounding (~1e-15).
SWIVEL_TIE_RAD = 1e-9


def static_posture_candidates(poses: FloatArray, phi_wanted_rad: FloatArray,
                              margin_rad: float = FEASIBLE_MARGIN_RAD
                              ) -> list[StaticPostures]:
    """Per GC the feasible static swivel angles nearest to the human-like ones, best first.

    Parameters
    ----------
    poses
        Flange poses at start, phase boundary and target, shape (3, 4, 4).
    phi_wanted_rad
        The human-like static Φ at those poses, shape (3,).
    margin_rad
        Arm-angle margin kept inside the feasible set (``PlannerConfig.feasible_margin_rad``).

    Returns
    -------
    list
        One entry per GC that reaches all three poses, sorted by the move at start and
        target Σ|Φ_robot − Φ_wanted| (0 when the human-like postures are feasible), then by
        the move at the phase boundary, moves within :data:`COST_TIE_RAD` and
        :data:`SWIVEL_TIE_RAD` counted equal, then in GC order: the first is the GC closest
        to the human at start and target (within ``margin_rad`` of the least move any GC
        allows).
    """
    n_gc = len(GLOBAL_CONFIGURATIONS)
    gcs = np.repeat(np.asarray(GLOBAL_CONFIGURATIONS), poses.shape[0], axis=0)
    poses_all = np.tile(poses, (n_gc, 1, 1))  # every GC × every pose in one batch
    wanted = np.tile(phi_wanted_rad, n_gc)
    coef = arm_angle_coefficients(poses_all, gcs)
    psi_wanted = arm_angle_from_swivel(wanted, poses_all, gcs[:, 1], coef)
    psi = project_to_feasible_arm_angle(poses_all, psi_wanted, gcs, margin_rad, coef=coef)
    phi = (wanted + wrap_angle(psi - psi_wanted)).reshape(n_gc, -1)
    reached = np.all(np.isfinite(phi), axis=1)
    move = np.abs(phi - phi_wanted_rad)
    cost, mid_cost = (move[:, 0] + move[:, -1]).tolist(), move[:, 1:-1].sum(axis=1).tolist()
    out = [StaticPostures(gc, tuple(phi[k].tolist()), cost[k], mid_cost[k])
           for k, gc in enumerate(GLOBAL_CONFIGURATIONS) if reached[k]]
    order = tolerant_order([(c.cost_rad, c.mid_cost_rad) for c in out],
                           abs_tol=(COST_TIE_RAD, SWIVEL_TIE_RAD))
    return [out[k] for k in order]


def static_report(phi_wanted_rad: FloatArray, margin_rad: float, poses: FloatArray,
                  every_gc: list[StaticPostures], chosen: StaticPostures | None,
                  rejected: list[str]) -> StaticReport:
    """How far the plan's static postures are from the human-like ones (the sidecar's part).

    Per pose (start, phase boundary, target): the static Φ − human-like Φ of the plan's GC;
    the least |error| any GC allows there; whether the human-like Φ itself is held (within
    the margin); for a moved posture, the joint that sits at its limit there. Then the
    GC's place among the GCs ordered by the move at start and target (0 = the least) and
    the better-ranked GCs whose plan failed, with the reason (:class:`StaticReport`).
    """
    tol = margin_rad + 1e-6
    if every_gc:
        least = np.min([np.abs(wrap_angle(np.asarray(c.phi_rad) - phi_wanted_rad))
                        for c in every_gc], axis=0)
    else:
        least = np.full(3, np.nan)
    least_error = tuple(float(x) if np.isfinite(x) else None for x in least)
    feasible = tuple(bool(x <= tol) for x in least)
    if chosen is None:
        return StaticReport(least_error, feasible, tuple(rejected))
    error = wrap_angle(np.asarray(chosen.phi_rad) - phi_wanted_rad)
    limited: list[str | None] = [None, None, None]
    moved = np.flatnonzero(np.abs(error) > tol)
    if moved.size:  # the joint nearest its limit in each moved posture
        psi = arm_angle_from_swivel(np.asarray(chosen.phi_rad)[moved], poses[moved],
                                    chosen.gc[1])
        q = inverse_kinematics(poses[moved], psi, chosen.gc, check_limits=False)
        for k, row in zip(moved, q, strict=True):
            limited[k] = f"q{int(np.argmin(Q_LIMIT_RAD - np.abs(row))) + 1}"
    keys = [c.gc for c in every_gc]
    return StaticReport(least_error, feasible, tuple(rejected),
                        phi_static_error_rad=tuple(float(x) for x in error),
                        phi_limited_by=tuple(limited),
                        global_configuration_rank=keys.index(chosen.gc)
                        if chosen.gc in keys else None)
