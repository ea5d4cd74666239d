"""The human-like motion planner of paper §5 (Fig. 7) and the MTPE baseline of §6.

Steps of :func:`plan_motion`, each in its module:

1. Static human-like postures (:mod:`.posture`): Φ at start, phase boundary and target from
   the model's ``swivel_model``, moved to the nearest feasible Φ per global configuration.
2. R_d, R_d1, R_d2 (eq. 7) with the model's ``phi_M_rad``, ``p_M_m`` (:mod:`.decision`).
3. The HAMPs (Fig. 8, :func:`~pipeline.planner.decision.decide_hamps`), thresholds = the
   bands' ``saturation_r_d``: the whole movement first, then each phase.
4. Durations (:mod:`.timing`): T by Fitts (eq. 8), T1 = T2 = T/2 (peak speed of the
   symmetric minimum-jerk P), T_Φk = R_Φk T_k (eq. 9–10) with R_Φk drawn uniformly inside
   the band at R_dk.
5. Profiles (eq. 11–13) → flange poses and the arm angle by the method's
   :class:`~pipeline.planner.strategy.ArmAngleStrategy` (:mod:`.hmp`: Φ(t) → ψ(t) in one
   global configuration; :mod:`.mtpe`: least potential energy) → joints, then the joint
   speed check (uniform time stretch if needed) and the sidecar (:mod:`.diagnostics`).

Human → robot scaling: the robot's arm length ``L_r = d3 + d5 = 0.82 m`` stands for the
model's ``arm_length_m`` ``L_h``; robot distances are multiplied by ``k = L_h / L_r`` to
give the human-equivalent distances of Fitts' A and of ΔP in R_d, and the posture model's
inputs (wrist − shoulder)/arm length are the same dimensionless numbers for both.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from pipeline.domain.angles import wrap_angle
from pipeline.domain.patterns import hamp_of_labels, primitive_labels
from pipeline.domain.profiles import orientation_profile, swivel_profile
from pipeline.errors import ModelError, PlanningError
from pipeline.model.types import Model
from pipeline.planner.config import FEASIBLE_MARGIN_RAD, PlannerConfig
from pipeline.planner.decision import (
    HampDecision,
    decide_hamp,
    decide_hamps,
    movement_ratios,
    phi_lasts_the_phase,
)
from pipeline.planner.diagnostics import PlanDiagnostics
from pipeline.planner.ik import (
    GLOBAL_CONFIGURATIONS,
    arm_angle,
    arm_angle_coefficients,
    arm_angle_from_swivel,
    global_configuration,
    inverse_kinematics,
    project_path_to_feasible_arm_angle,
    shoulder_wrist,
    swivel_from_joints,
)
from pipeline.planner.kinematics import ARM_LENGTH_M, QD_LIMIT_RADPS
from pipeline.planner.motion import Attempt, PlannedMotion
from pipeline.planner.mtpe import (
    energy_on_arm_angle_grid,
    minimum_energy_arm_angle,
    track_local_minimum,
)
from pipeline.planner.poses import (
    DEFAULT_ORIENTATION_WXYZ,
    check_reachable,
    parse_pose,
    pose_matrices,
    start_from_joints,
)
from pipeline.planner.posture import (
    StaticPostures,
    human_like_swivel_rad,
    static_posture_candidates,
    static_report,
)
from pipeline.planner.request import PlanRequest, min_segment_s, task_inputs
from pipeline.planner.timing import (
    PhiRatios,
    Timing,
    band_interval,
    draw_phi_ratios,
    fitts_duration_s,
    retime,
)
from pipeline.planner.trajectory import (
    FlangePath,
    JointSolution,
    SampledMotion,
    check_continuous,
    joint_speed_ratio,
    sample_flange_path,
)

__all__ = ["DEFAULT_ORIENTATION_WXYZ", "FEASIBLE_MARGIN_RAD", "PlannedMotion",
           "PlannerConfig", "StaticPostures", "band_interval", "decide_hamp",
           "human_like_swivel_rad", "parse_pose", "phi_lasts_the_phase", "plan_motion",
           "pose_matrices", "static_posture_candidates"]

FloatArray = NDArray[np.float64]

_NO_POSTURES = (np.nan, np.nan, np.nan)


def plan_motion(model: Mapping[str, Any] | Model, task: str, start: Sequence[float] | None,
                target: Sequence[float], method: str = "hmp", rate_hz: float = 120.0,
                seed: int = 0, *, start_joints_rad: ArrayLike | None = None,
                config: PlannerConfig | None = None) -> PlannedMotion:
    """Plan a human-like (or MTPE) iiwa joint trajectory from a model (paper §5–6).

    Parameters
    ----------
    model
        The model file's content (``pipeline.model.load_model``), or it parsed
        (:meth:`pipeline.model.Model.from_json`).
    task
        ``"pickup"`` or ``"delivery"``.
    start, target
        Flange poses ``X, Y, Z[, QW, QX, QY, QZ]`` (base frame, m); without a quaternion
        the flange points forward and down (``DEFAULT_ORIENTATION_WXYZ``). ``start`` may be
        None when ``start_joints_rad`` is given.
    method
        ``"hmp"`` (paper §5) or ``"mtpe"`` (§6: same P(t), O(t) and duration T; ψ of least
        potential energy at every sample), a key of :data:`STRATEGIES`.
    rate_hz
        Sample rate (Hz).
    seed
        Seed of the R_Φ draws (eq. 9–10).
    start_joints_rad
        A start joint vector (7,) instead of a start pose (SPEC §6): the HMP plan starts
        exactly there, in its global configuration and with its swivel angle as Φ0; MTPE
        takes only its flange pose (its joints follow the least-energy posture).
    config
        The planner's constants (default :class:`PlannerConfig`).

    Returns
    -------
    PlannedMotion

    Raises
    ------
    ModelError
        Unknown major schema version, a schema violation, task absent or marked
        insufficient, unusable band.
    PlanningError
        Unreachable start/target, no feasible arm angle, a joint-speed stretch beyond
        ``config.max_stretch_factor`` (``max_stretch_factor_mtpe`` for MTPE).
    """
    config = config or PlannerConfig()
    if method not in ("hmp", "mtpe"):
        raise PlanningError(f"method must be 'hmp' or 'mtpe', got {method!r}")
    if not rate_hz > 0:
        raise PlanningError(f"rate must be positive, got {rate_hz}")
    parsed = model if isinstance(model, Model) else Model.from_json(model)
    req, poses, q_start = _request(parsed, task, start, target, method, rate_hz, seed,
                                   start_joints_rad, config)
    every_gc = static_posture_candidates(poses, req.phi_wanted_rad, req.margin_rad)
    candidates = every_gc
    if q_start is not None:  # the start posture is given: its GC
        gc_start = tuple(int(x) for x in global_configuration(q_start))
        candidates = [c for c in every_gc if c.gc == gc_start]
    if method == "mtpe":
        postures = candidates[0] if candidates else None
        attempt, rejected = _attempt(req, postures), list[str]()
    else:
        attempt, postures, rejected = _select_hmp(req, candidates)
    report = static_report(req.phi_wanted_rad, req.margin_rad, poses, every_gc, postures,
                           rejected)
    diagnostics = replace(attempt.diagnostics, static=report)
    return replace(attempt.motion, info=diagnostics.to_info())


def _request(model: Model, task: str, start: Sequence[float] | None, target: Sequence[float],
             method: str, rate_hz: float, seed: int, start_joints_rad: ArrayLike | None,
             config: PlannerConfig) -> tuple[PlanRequest, FloatArray, FloatArray | None]:
    """The checked request, and the flange poses and start joints it came from.

    Returns the request, the flange poses at start, phase boundary and target (3, 4, 4),
    and the start joints (None: a start pose was given). Checked in this order: the task's
    model numbers, the start joints, the poses, their reach, their distance, the swivel model.
    """
    inputs = task_inputs(model, task)
    q_start = None
    if start_joints_rad is not None:
        q_start, start = start_from_joints(start_joints_rad)
    elif start is None:
        raise PlanningError("start: give a start pose or start joints")
    p0, o0 = parse_pose(start, "start")
    pf, of = parse_pose(target, "target")
    if float(np.dot(o0, of)) < 0.0:
        of = -of  # the same rotation, on o0's hemisphere
    o_mid = orientation_profile(np.array([0.5]), o0, of, 1.0)[0]
    poses = pose_matrices(np.stack([p0, (p0 + pf) / 2.0, pf]), np.stack([o0, o_mid, of]))
    check_reachable(poses[:1], "start")
    check_reachable(poses[2:], "target")
    delta_p_m = float(np.linalg.norm(pf - p0))
    if delta_p_m <= 1e-6:
        raise PlanningError("start and target positions coincide: nothing to plan")
    _, wrists = shoulder_wrist(poses)
    phi_wanted = human_like_swivel_rad(inputs.swivel_model, wrists)
    if q_start is not None:  # the start posture is given: its Φ
        phi_wanted = np.concatenate([[float(swivel_from_joints(q_start)[0])], phi_wanted[1:]])
    req = PlanRequest(inputs=inputs, method=method, rate_hz=float(rate_hz), seed=int(seed),
                      p0=p0, pf=pf, o0=o0, of=of, scale=inputs.arm_length_m / ARM_LENGTH_M,
                      delta_p_m=delta_p_m, phi_wanted_rad=phi_wanted,
                      min_segment_s=min_segment_s(model, config.default_min_segment_s),
                      margin_rad=0.0 if q_start is not None else config.feasible_margin_rad,
                      config=config)
    return req, poses, q_start


def _attempt(req: PlanRequest, postures: StaticPostures | None) -> Attempt:
    """Steps 2–5 of the planner for one choice of static postures (GC and Φ values)."""
    inputs = req.inputs
    if inputs.phi_M_rad <= 0 or inputs.p_M_m <= 0:
        raise ModelError(f"task {inputs.task!r}: ranges phi_M_rad and p_M_m must be positive")
    phi_static = postures.phi_rad if postures else _NO_POSTURES
    ratios = movement_ratios(phi_static, req.a_human_m, inputs.phi_M_rad, inputs.p_M_m)
    duration_fitts_s = fitts_duration_s(inputs, req.a_human_m)
    phi_plan: tuple[HampDecision, PhiRatios] | None = None
    if req.method == "hmp":
        decision = decide_hamps(inputs.phases, ratios, duration_fitts_s, req.min_segment_s)
        phi_plan = (decision, draw_phi_ratios(inputs.phases, decision, ratios, req.seed))

    def sample(timing: Any, previous: SampledMotion | None) -> SampledMotion:
        path = sample_flange_path(timing.duration_s, req.rate_hz, req.p0, req.pf, req.o0,
                                  req.of)
        if req.method == "hmp":
            assert postures is not None
            joints = _solve_hmp(req, postures, timing, path)
        elif previous is None:
            joints = _minimum_energy_joints(path.poses, 1.0 / req.rate_hz, req.config)
        else:
            joints = _retimed_minimum_energy_joints(path.poses, path.t_s / timing.duration_s,
                                                    previous)
        if not np.all(np.isfinite(joints.q_rad)):
            raise PlanningError("the inverse kinematics returned non-finite joints")
        return SampledMotion(path, joints)

    retimed = retime(sample, duration_fitts_s, req.rate_hz,
                     phi_plan[1] if phi_plan else None,
                     req.config.max_stretch_factor_mtpe if req.method == "mtpe"
                     else req.config.max_stretch_factor, req.config)
    timing, path, joints = retimed.timing, retimed.sampled.path, retimed.sampled.joints
    check_continuous(joints.q_rad, joints.gc, req.config.max_joint_step_rad)
    phi_robot = swivel_from_joints(joints.q_rad)
    phase = np.where(path.t_s < timing.t1_s - 1e-9, 1, 2)
    o_changes = bool(abs(float(np.dot(req.o0, req.of))) < 1.0 - 1e-12)
    if req.method == "hmp":
        assert postures is not None
        labels = _labels_hmp(req, postures, timing, path.t_s, o_changes)
    else:
        labels = _labels_mtpe(req, path.t_s, phi_robot, o_changes)
    diagnostics = PlanDiagnostics(
        method=req.method, task=inputs.task, seed=req.seed, rate_hz=req.rate_hz,
        timing=timing, fitts_duration_s=duration_fitts_s,
        hamps=(hamp_of_labels(labels), hamp_of_labels(labels[phase == 1]),
               hamp_of_labels(labels[phase == 2])),
        decision=phi_plan[0] if phi_plan else None, ratios=ratios,
        phi=phi_plan[1] if phi_plan else None, stretch_factor=retimed.stretch,
        max_joint_speed_ratio=retimed.speed_ratio, phi_start_rad=float(phi_robot[0]),
        phi_target_rad=float(phi_robot[-1]),
        phi_human_like_rad=tuple(float(x) for x in req.phi_wanted_rad),
        phi_static_rad=phi_static, phi_projected_max_rad=joints.projected_rad,
        A_human_m=req.a_human_m, human_scale=req.scale, global_configuration=joints.gc,
        start=(*req.p0.tolist(), *req.o0.tolist()),
        target=(*req.pf.tolist(), *req.of.tolist()))
    motion = PlannedMotion(t_s=path.t_s, q_rad=joints.q_rad, phi_rad=phi_robot, p_m=path.p_m,
                           o_wxyz=path.o_wxyz, phase=phase, primitive=labels)
    return Attempt(motion, diagnostics)


def _select_hmp(req: PlanRequest, candidates: Sequence[StaticPostures]
                ) -> tuple[Attempt, StaticPostures, list[str]]:
    """The GC closest to the human at start and target whose plan follows Φ best.

    Only GCs as close as the first at start and target compete; among them the least
    projection of the Φ bell wins (the first that follows it exactly ends the search).
    A GC whose plan fails is skipped and reported.
    """
    if not candidates:
        raise PlanningError("no global configuration reaches start, phase boundary and "
                            "target within the joint limits")
    rejected: list[str] = []
    best: tuple[Attempt, StaticPostures] | None = None
    for candidate in candidates:
        if best is not None and candidate.key[0] > best[1].key[0]:
            break  # only GCs as close to the human at start and target compete
        try:
            attempt = _either_way_round(req, candidate)
        except PlanningError as exc:
            rejected.append(f"GC {candidate.gc}: {exc}")
            continue
        if best is None or attempt.projected_rad < best[0].projected_rad:
            best = (attempt, candidate)
        if best[0].projected_rad == 0.0:
            break  # the planned Φ profile is followed exactly
    if best is None:
        raise PlanningError("no global configuration gives a feasible plan: "
                            + "; ".join(rejected[:3]))
    return best[0], best[1], rejected

def _either_way_round(req: PlanRequest, postures: StaticPostures) -> Attempt:
    """``plan``, and the other way round from Φ0 to Φf when that one is not followed.

    Φ is an angle: the bell from Φ0 to Φf (|Φf − Φ0| < 2π) and the one to Φf ∓ 2π reach
    the same target posture, turning the elbow the other way round the shoulder–wrist
    line. Where the first crosses the infeasible arm angles (the plan fails, or its Φ is
    moved off the bell) the second is planned too and the better kept: feasible, then
    the least projection, then the first.
    """
    try:
        first: Attempt | None = _attempt(req, postures)
        error: PlanningError | None = None
    except PlanningError as exc:
        first, error = None, exc
    if first is not None and first.projected_rad == 0.0:
        return first
    phi0, phi_mid, phif = postures.phi_rad
    turn = 2.0 * np.pi * (1.0 if phif < phi0 else -1.0)
    try:
        second = _attempt(req, replace(postures, phi_rad=(phi0, phi_mid, phif + turn)))
    except PlanningError:
        if first is None:
            assert error is not None
            raise error from None
        return first
    if first is None or second.projected_rad < first.projected_rad:
        return second
    return first


def _solve_hmp(req: PlanRequest, postures: StaticPostures, timing: Timing, path: FlangePath
               ) -> JointSolution:
    """ψ(t) of the Φ bell in the postures' GC, moved inside the feasible set, then the IK."""
    assert timing.phi_onset_s is not None
    assert timing.phi_duration_s is not None
    gc, poses = postures.gc, path.poses
    phi = swivel_profile(path.t_s, postures.phi_rad[0], postures.phi_rad[2],
                         timing.phi_onset_s, timing.phi_duration_s)
    coef = arm_angle_coefficients(poses, gc)  # once for Φ°, the projection and the IK
    psi_wanted = arm_angle_from_swivel(phi, poses, gc[1], coef)
    psi = project_path_to_feasible_arm_angle(poses, psi_wanted, gc, req.margin_rad, coef)
    if not np.all(np.isfinite(psi)):
        i = int(np.flatnonzero(~np.isfinite(psi))[0])
        raise PlanningError(f"GC {gc}: no arm angle is feasible at sample {i}")
    q = inverse_kinematics(poses, psi, gc, coef=coef)
    return JointSolution(q, gc, float(np.max(np.abs(wrap_angle(psi - psi_wanted)))))


def _labels_hmp(req: PlanRequest, postures: StaticPostures, timing: Timing, t_s: FloatArray,
                o_changes: bool) -> NDArray[np.str_]:
    """Φ active inside its bell window, P throughout, O where the orientation changes.

    A bell whose peak speed 2|ΔΦ|/T_Φ stays below ``config.phi_active_floor_radps`` (the
    analysis' noise floor) is not a primitive.
    """
    assert timing.phi_onset_s is not None
    assert timing.phi_duration_s is not None
    delta_phi_rad = postures.phi_rad[2] - postures.phi_rad[0]
    onset, duration = timing.phi_onset_s, timing.phi_duration_s
    visible = duration > 0 and (
        2.0 * abs(delta_phi_rad) / duration >= req.config.phi_active_floor_radps)
    phi_on = (t_s >= onset - 1e-9) & (t_s <= onset + duration + 1e-9) & visible
    return primitive_labels(phi_on, True, o_changes)


def _minimum_energy_joints(poses: FloatArray, dt_s: float, config: PlannerConfig,
                          gcs: Sequence[tuple[int, int, int]] = GLOBAL_CONFIGURATIONS
                          ) -> JointSolution:
    """MTPE: per sample the least-energy feasible ψ, followed continuously, best GC.

    On a subsample of the path (``config.mtpe_selection_samples``) every GC's energy is
    evaluated on a ψ grid and its least-energy ψ followed from the start's global minimum
    through the nearest local minima (:func:`track_local_minimum`); GCs within the joint
    speed limits come first, then the least mean energy. The winner's ψ, interpolated to
    every sample, is refined there by :func:`minimum_energy_arm_angle` (a local search); a GC
    whose full path is faster than ``max_stretch_factor_mtpe / mtpe_accept_margin`` times
    the joint speed limits is passed over for the next (the fastest-but-least one is kept
    when none is, for the re-timing to refuse with the stretch it needs).

    Raises
    ------
    PlanningError
        No GC has a feasible, continuous least-energy arm angle along the whole path.
    """
    stride = max(1, poses.shape[0] // config.mtpe_selection_samples)
    coarse_index = np.unique(np.append(np.arange(0, poses.shape[0], stride),
                                       poses.shape[0] - 1))
    coarse = poses[coarse_index]
    n_c = coarse.shape[0]
    coarse_all = np.tile(coarse, (len(gcs), 1, 1))  # every GC × the subsample in one batch
    gc_rows = np.repeat(np.asarray(gcs), n_c, axis=0)
    coef_all = arm_angle_coefficients(coarse_all, gc_rows)
    grid, energy_all = energy_on_arm_angle_grid(coarse_all, gc_rows, coef=coef_all)
    index_all = track_local_minimum(energy_all.reshape(len(gcs), n_c, -1)).ravel()
    q_all = inverse_kinematics(coarse_all, grid[index_all], gcs[0], check_limits=False,
                               coef=coef_all)  # each GC's rows in its own GC
    ranked = []
    for k, gc in enumerate(gcs):  # compare the GCs on the subsample, then solve in full
        energy_k = energy_all[k * n_c:(k + 1) * n_c]
        index = index_all[k * n_c:(k + 1) * n_c]
        if np.any(index < 0):
            continue
        psi = grid[index]
        q = q_all[k * n_c:(k + 1) * n_c]
        speed = (np.abs(np.diff(q, axis=0)) / (dt_s * np.diff(coarse_index)[:, None])
                 if n_c > 1 else np.zeros((1, 7)))
        energy = energy_k[np.arange(n_c), index]
        key = (max(float(np.max(speed / QD_LIMIT_RADPS)), 1.0), float(energy.mean()))
        ranked.append((key, gc, psi))  # no stretch first, then least energy
    accept = config.max_stretch_factor_mtpe / config.mtpe_accept_margin
    fallback: tuple[float, FloatArray, tuple[int, int, int]] | None = None
    for _, gc, psi_coarse in sorted(ranked, key=lambda r: r[0]):
        guess = np.interp(np.arange(poses.shape[0]), coarse_index, np.unwrap(psi_coarse))
        coef = arm_angle_coefficients(poses, gc)
        psi, energy = minimum_energy_arm_angle(poses, gc, psi_guess_rad=guess, coef=coef)
        if not np.all(np.isfinite(energy)):
            continue
        q = inverse_kinematics(poses, psi, gc, check_limits=True, coef=coef)
        ratio = joint_speed_ratio(q, dt_s)
        if ratio <= accept:
            check_continuous(q, gc, config.max_joint_step_rad)
            return JointSolution(q, gc)
        if fallback is None or ratio < fallback[0]:
            fallback = (ratio, q, gc)
    if fallback is not None:  # the re-timing will refuse it with the stretch it needs
        return JointSolution(fallback[1], fallback[2])
    raise PlanningError("MTPE: no global configuration has a feasible, continuous "
                        "least-energy arm angle along the whole path")


def _retimed_minimum_energy_joints(poses: FloatArray, progress: FloatArray,
                                  previous: SampledMotion) -> JointSolution:
    """The least-energy joints of a re-timed path, from the previous timing's solution.

    The path is the same, so the previous ψ interpolated at the same progress t/T is
    already within ~1e-6 rad of the optimum: a short local search in the previous GC; a
    guess just outside a limit falls back to the wider search.
    """
    gc = previous.joints.gc
    guess = np.interp(progress, previous.path.t_s / previous.path.duration_s,
                      np.unwrap(arm_angle(previous.joints.q_rad)))
    coef = arm_angle_coefficients(poses, gc)
    psi, _ = minimum_energy_arm_angle(poses, gc, psi_guess_rad=guess, n_refine=3,
                                      initial_step_rad=1e-4, coef=coef)
    lost = ~np.isfinite(psi)
    if lost.any():
        psi[lost], _ = minimum_energy_arm_angle(poses[lost], gc, psi_guess_rad=guess[lost])
    if not np.all(np.isfinite(psi)):
        raise PlanningError(f"MTPE: GC {gc} has no feasible arm angle after re-timing")
    return JointSolution(inverse_kinematics(poses, psi, gc, coef=coef), gc)


def _labels_mtpe(req: PlanRequest, t_s: FloatArray, phi_rad: FloatArray, o_changes: bool
                 ) -> NDArray[np.str_]:
    """Φ active where its measured speed is above the analysis' thresholds.

    Above ``config.phi_active_fraction`` of its peak speed and
    ``config.phi_active_floor_radps``; runs shorter than the analysis' shortest segment
    are merged (opening then closing), as the analysis does.
    """
    phi_speed = np.abs(np.gradient(phi_rad, t_s))
    active = phi_speed > max(req.config.phi_active_fraction * float(phi_speed.max()),
                             req.config.phi_active_floor_radps)
    width = max(round(req.min_segment_s * req.rate_hz), 1)
    structure = np.ones(width, dtype=bool)
    active = ndimage.binary_closing(ndimage.binary_opening(active, structure), structure)
    return primitive_labels(active, True, o_changes)
