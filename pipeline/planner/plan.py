"""The human-like motion planner of paper §5 (Fig. 7) and the MTPE baseline of §6.

Steps of :func:`plan_motion`, each in its module:

1. Static human-like postures (:mod:`.posture`): Φ at start, phase boundary and target from
   the model's ``swivel_model``, moved to the nearest feasible Φ per global configuration.
2. R_d, R_d1, R_d2 (eq. 7) with the model's ``phi_M_rad``, ``p_M_m`` (:mod:`.decision`).
3. The HAMPs (Fig. 8, :func:`~pipeline.planner.decision.decide_hamps`), thresholds = the
   bands' ``decision_r_d`` (``saturation_r_d`` for a schema-1.0 model file): the whole
   movement first, then each phase.
4. Durations (:mod:`.timing`): T by Fitts (eq. 8), T1 = T2 = T/2 (peak speed of the
   symmetric minimum-jerk P), T_Φk = R_Φk T_k (eq. 9–10) with R_Φk drawn uniformly inside
   the band at R_dk.
5. Profiles (eq. 11–13) → flange poses and the arm angle by the method's
   :class:`~pipeline.planner.strategy.ArmAngleStrategy` (:mod:`.hmp`: Φ(t) → ψ(t) in one
   global configuration; :mod:`.mtpe`: least potential energy) → the continuous joint path
   over the progress τ = t/T on a fixed grid (:mod:`.trajectory`), the uniform time stretch
   its joint speeds (× ``velocity_margin``) and accelerations need (:mod:`.timing`), then
   the samples at the rate and the sidecar (:mod:`.diagnostics`). The rate only samples
   the motion: duration, path and refusal are the same at every rate.

Human → robot scaling: the robot's arm length ``L_r = d3 + d5 = 0.82 m`` stands for the
model's ``arm_length_m`` ``L_h``; robot distances are multiplied by ``k = L_h / L_r`` to
give the human-equivalent distances of Fitts' A and of ΔP in R_d, and the posture model's
inputs (wrist − shoulder)/arm length are the same dimensionless numbers for both.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pipeline.domain.angles import wrap_angle
from pipeline.domain.patterns import hamp_of_labels
from pipeline.domain.profiles import orientation_profile
from pipeline.errors import ModelError, PlanningError
from pipeline.model.types import Model
from pipeline.planner.config import FEASIBLE_MARGIN_RAD, PlannerConfig
from pipeline.planner.decision import decide_hamp, movement_ratios, phi_lasts_the_phase
from pipeline.planner.diagnostics import PlanDiagnostics
from pipeline.planner.hmp import HmpStrategy
from pipeline.planner.ik import (
    arm_angle_coefficients,
    global_configuration,
    shoulder_wrist,
    swivel_from_joints,
)
from pipeline.planner.kinematics import ARM_LENGTH_M
from pipeline.planner.memory import keep_heap_pad
from pipeline.planner.motion import Attempt, PlannedMotion
from pipeline.planner.mtpe import MtpeStrategy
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
from pipeline.planner.strategy import ArmAngleStrategy
from pipeline.planner.timing import Timing, allocate, band_interval, fitts_duration_s, retime
from pipeline.planner.trajectory import (
    JointSolution,
    SampledMotion,
    check_continuous,
    flange_path,
    joints_along,
    progress_grid,
    sample_flange_path,
)

__all__ = ["DEFAULT_ORIENTATION_WXYZ", "FEASIBLE_MARGIN_RAD", "STRATEGIES", "PlannedMotion",
           "PlannerConfig", "StaticPostures", "band_interval", "decide_hamp",
           "human_like_swivel_rad", "parse_pose", "phi_lasts_the_phase", "plan_motion",
           "pose_matrices", "static_posture_candidates"]

FloatArray = NDArray[np.float64]

#: The arm-angle strategies by method name, each built from the planner's constants.
STRATEGIES: Mapping[str, Callable[[PlannerConfig], ArmAngleStrategy]] = {
    "hmp": HmpStrategy, "mtpe": MtpeStrategy}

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
        Sample rate (Hz); the samples are t = 0, 1/rate, … up to the first at or after T
        (the motion rests at the target from T on).
    seed
        Seed of the R_Φ draws (eq. 9–10).
    start_joints_rad
        A start joint vector (7,) instead of a start pose (method.md §Planner): the HMP plan starts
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
        Unreachable start/target, no feasible arm angle, a stretch for the joint speed and
        acceleration limits beyond ``config.max_stretch_factor`` (``max_stretch_factor_mtpe``
        for MTPE).
    """
    keep_heap_pad()
    config = config or _default_config()
    if method not in STRATEGIES:
        raise PlanningError(f"method must be {' or '.join(map(repr, STRATEGIES))}, got "
                            f"{method!r}")
    strategy = STRATEGIES[method](config)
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
    chosen = strategy.select(candidates, lambda postures: _attempt(req, strategy, postures))
    report = static_report(req.phi_wanted_rad, req.margin_rad, poses, every_gc,
                           chosen.postures, list(chosen.rejected))
    diagnostics = replace(chosen.attempt.diagnostics, static=report)
    return replace(chosen.attempt.motion, info=diagnostics.to_info())


@functools.cache
def _default_config() -> PlannerConfig:
    """The default constants, checked once (the dataclass is frozen)."""
    return PlannerConfig()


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


def _hamp(labels: NDArray[np.str_]) -> str:
    """:func:`~pipeline.domain.patterns.hamp_of_labels` of per-sample labels, read per run."""
    starts = np.ones(labels.shape, dtype=bool)
    starts[1:] = labels[1:] != labels[:-1]
    return hamp_of_labels(labels[starts])  # the first label of each run: the same merge


def _attempt(req: PlanRequest, strategy: ArmAngleStrategy, postures: StaticPostures | None
             ) -> Attempt:
    """Steps 2–5 of the planner for one choice of static postures (GC and Φ values)."""
    inputs = req.inputs
    if inputs.phi_M_rad <= 0 or inputs.p_M_m <= 0:
        raise ModelError(f"task {inputs.task!r}: ranges phi_M_rad and p_M_m must be positive")
    phi_static = postures.phi_rad if postures else _NO_POSTURES
    ratios = movement_ratios(phi_static, req.a_human_m, inputs.phi_M_rad, inputs.p_M_m)
    duration_fitts_s = fitts_duration_s(inputs, req.a_human_m)
    phi_plan = strategy.allocate(req, postures, ratios, duration_fitts_s)

    phi = phi_plan.ratios if phi_plan else None
    fitts_timing = allocate(duration_fitts_s, phi)
    grid = progress_grid(req.config.profile_intervals)
    profile_path = flange_path(grid * duration_fitts_s, duration_fitts_s, req.p0, req.pf,
                               req.o0, req.of)
    joint_path = strategy.joint_path(req, postures, fitts_timing, profile_path)
    if not np.all(np.isfinite(joint_path.q_rad)):
        raise PlanningError("the inverse kinematics returned non-finite joints")
    check_continuous(joint_path.q_rad, joint_path.gc, req.config.max_joint_step_rad)

    def sample(timing: Timing) -> SampledMotion:
        path = sample_flange_path(timing.duration_s, req.rate_hz, req.p0, req.pf, req.o0,
                                  req.of)
        coef = arm_angle_coefficients(path.poses, joint_path.gc)
        psi, wanted = joint_path.arm_angles(path.progress, path.poses, coef)
        q, psi = joints_along(joint_path.gc, psi, path.poses, coef)
        if not np.all(np.isfinite(q)):
            raise PlanningError("the inverse kinematics returned non-finite joints")
        projected = 0.0
        if joint_path.wanted is not None:
            projected = float(np.max(np.abs(wrap_angle(psi - wanted))))
        return SampledMotion(path, JointSolution(q, joint_path.gc, projected))

    retimed = retime(joint_path, sample, duration_fitts_s, req.rate_hz, phi,
                     strategy.max_stretch, req.config)
    timing, path, joints = retimed.timing, retimed.sampled.path, retimed.sampled.joints
    phi_robot = swivel_from_joints(joints.q_rad)
    phase = np.where(path.t_s < timing.t1_s - 1e-9, 1, 2)
    o_changes = bool(abs(float(np.dot(req.o0, req.of))) < 1.0 - 1e-12)
    labels = strategy.labels(req, postures, timing, path.t_s, phi_robot, o_changes)
    diagnostics = PlanDiagnostics(
        method=req.method, task=inputs.task, seed=req.seed, rate_hz=req.rate_hz,
        timing=timing, fitts_duration_s=duration_fitts_s,
        hamps=(_hamp(labels), _hamp(labels[phase == 1]), _hamp(labels[phase == 2])),
        decision=phi_plan.decision if phi_plan else None, ratios=ratios,
        phi=phi_plan.ratios if phi_plan else None, stretch_factor=retimed.stretch,
        max_joint_speed_ratio=retimed.speed_ratio, phi_start_rad=float(phi_robot[0]),
        phi_target_rad=float(phi_robot[-1]),
        phi_human_like_rad=tuple(float(x) for x in req.phi_wanted_rad),
        phi_static_rad=phi_static, phi_projected_max_rad=joints.projected_rad,
        A_human_m=req.a_human_m, human_scale=req.scale, global_configuration=joints.gc,
        start=(*req.p0.tolist(), *req.o0.tolist()),
        target=(*req.pf.tolist(), *req.of.tolist()))
    motion = PlannedMotion(t_s=path.t_s, q_rad=joints.q_rad, phi_rad=phi_robot, p_m=path.p_m,
                           o_wxyz=path.o_wxyz, phase=phase, primitive=labels)
    return Attempt(motion, diagnostics, joint_path.projected_rad)
