"""The human-like motion planner of paper §5 (Fig. 7) and the MTPE baseline of §6.

Steps of :func:`plan_motion` for ``method="hmp"``:

1. Static human-like postures: Φ at start, phase boundary and target from the model's
   ``swivel_model`` (:func:`human_like_swivel_rad`).
2. ΔΦ, ΔP and R_d, R_d1, R_d2 (eq. 7) with the model's ``phi_M_rad``, ``p_M_m``.
3. HAMP per phase (Fig. 8, :func:`decide_hamp`), thresholds = the bands' ``saturation_r_d``.
4. Durations: T by Fitts (eq. 8), T1 = T2 = T/2 (peak speed of the symmetric minimum-jerk
   P), T_Φk = R_Φk T_k (eq. 9–10) with R_Φk drawn uniformly inside the band at R_dk.
5. Profiles (eq. 11–13) → flange poses and Φ(t) → ψ(t) → joints by the arm-angle IK in one
   global configuration, then the joint speed check (uniform time stretch if needed).

Human → robot scaling: the robot's arm length ``L_r = d3 + d5 = 0.82 m`` stands for the
model's ``arm_length_m`` ``L_h``; robot distances are multiplied by ``k = L_h / L_r`` to
give the human-equivalent distances of Fitts' A and of ΔP in R_d, and the posture model's
inputs (wrist − shoulder)/arm length are the same dimensionless numbers for both.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from pipeline.domain import laws
from pipeline.domain.angles import wrap_angle
from pipeline.domain.patterns import format_hamp, hamp_of_labels, primitive_labels
from pipeline.domain.profiles import (
    minimum_jerk_position,
    orientation_profile,
    peak_time_s,
    swivel_profile,
)
from pipeline.domain.vocabulary import FULL
from pipeline.errors import ModelError, PlanningError
from pipeline.kinematics.rotations import quaternion_from_matrix
from pipeline.model.io import check_schema_version
from pipeline.planner.ik import (
    GLOBAL_CONFIGURATIONS,
    arm_angle,
    arm_angle_coefficients,
    arm_angle_from_swivel,
    elbow_joint_rad,
    global_configuration,
    inverse_kinematics,
    project_path_to_feasible_arm_angle,
    project_to_feasible_arm_angle,
    shoulder_wrist,
    swivel_from_joints,
)
from pipeline.planner.kinematics import (
    ARM_LENGTH_M,
    D_BS_M,
    Q_LIMIT_RAD,
    QD_LIMIT_RADPS,
    forward_kinematics,
)
from pipeline.planner.mtpe import (
    energy_on_arm_angle_grid,
    minimum_energy_arm_angle,
    track_local_minimum,
)

FloatArray = NDArray[np.float64]

#: Default flange orientation when a pose gives none: the flange rotated 135° about base y
#: from pointing up, i.e. its z axis forward and down at 45° (x, z) = (1, −1)/√2: a hand
#: reaching forward over a table, away from the wrist singularity (q6 = 0) of a flange in
#: line with a horizontal forearm.
DEFAULT_ORIENTATION_WXYZ = (float(np.cos(3 * np.pi / 8)), 0.0, float(np.sin(3 * np.pi / 8)),
                            0.0)
#: Largest uniform time stretch accepted before the plan is refused.
MAX_STRETCH_FACTOR = 4.0
#: The same for the MTPE baseline, whose least-energy arm angle can swing fast where the
#: energy is nearly flat in ψ (a slower baseline is still a valid comparison).
MAX_STRETCH_FACTOR_MTPE = 12.0
#: Largest joint step (rad) between consecutive samples before the IK is called discontinuous.
MAX_JOINT_STEP_RAD = 0.2
#: Φ counts as active above 5 % of its peak speed and above this floor (the pipeline's).
PHI_ACTIVE_FLOOR_RADPS = 0.05
#: The analysis' shortest segment when the model's provenance does not give it (s).
DEFAULT_MIN_SEGMENT_S = 0.05
#: Path samples on which the MTPE planner compares the global configurations.
MTPE_SELECTION_SAMPLES = 16
#: Arm-angle distance kept from the feasible set's boundary (a joint limit): a wanted ψ
#: closer to a boundary than this, or beyond it, is moved to this distance inside
#: (:func:`pipeline.planner.ik.project_to_feasible_arm_angle`, continuous in the wanted ψ).
#: Small, so that a static posture the robot cannot hold is moved no further than needed.
FEASIBLE_MARGIN_RAD = np.deg2rad(0.25)
#: Names of the swivel model's body-frame inputs (pipeline.stages.posture: x_f, x_l, x_u)
#: → base-frame axis (x forward, y left, z up).
SWIVEL_INPUT_AXES = {"x_f": 0, "x_l": 1, "x_u": 2, "forward": 0, "left": 1, "up": 2}


@dataclass(frozen=True)
class PlannedMotion:
    """A planned joint trajectory with the primitives beside it (docs/architecture.md).

    Attributes
    ----------
    t_s
        Sample times (s), shape (N,).
    q_rad
        Joint angles q1…q7 (rad), shape (N, 7).
    phi_rad
        Swivel angle Φ of the robot triangle (SPEC §2, up = base z), shape (N,).
    p_m
        Flange position (m, base frame), shape (N, 3).
    o_wxyz
        Flange orientation, unit quaternions w, x, y, z, shape (N, 4).
    phase
        1 before the peak flange speed (t < T1), 2 from it on, shape (N,).
    primitive
        Active elements of each sample (``"ΦPO"``, ``"PO"``...), shape (N,).
    info
        The JSON sidecar: method, task, seed, durations, HAMPs, ratios, stretch factor...
    """

    t_s: FloatArray
    q_rad: FloatArray
    phi_rad: FloatArray
    p_m: FloatArray
    o_wxyz: FloatArray
    phase: NDArray[np.int_]
    primitive: NDArray[np.str_]
    info: dict[str, Any] = field(default_factory=dict)


# --- reading the model --------------------------------------------------------------------

def task_model(model: dict[str, Any], task: str) -> dict[str, Any]:
    """The model's entry for ``task``; :class:`ModelError` if absent, unusable or unknown."""
    check_schema_version(model)
    tasks = model.get("tasks", {})
    if task not in tasks:
        raise ModelError(f"the model has no data for task {task!r} (it has "
                         f"{', '.join(sorted(tasks)) or 'none'})")
    entry: dict[str, Any] = tasks[task]
    if entry.get("status") == "insufficient_data":
        raise ModelError(f"the model marks task {task!r} insufficient_data: "
                         f"{'; '.join(entry.get('reasons', [])) or 'no reason given'}")
    missing = [name for name, value in (
        ("fitts.a", entry["fitts"]["a"]), ("fitts.b", entry["fitts"]["b"]),
        ("ranges.phi_M_rad", entry["ranges"]["phi_M_rad"]),
        ("ranges.p_M_m", entry["ranges"]["p_M_m"]),
        ("swivel_model.arm_length_m", entry["swivel_model"].get("arm_length_m")),
        ("swivel_model.intercept_rad", entry["swivel_model"].get("intercept_rad")),
    ) if value is None]
    if missing:
        raise ModelError(f"task {task!r}: the model lacks {', '.join(missing)}")
    return entry


def human_like_swivel_rad(swivel_model: dict[str, Any], wrist_m: ArrayLike) -> FloatArray:
    """Static human-like Φ (rad) at robot wrist positions (N, 3), base frame.

    The model's form: Φ = intercept_rad + Σ c_i x_i with x the wrist position relative to the
    shoulder divided by the arm length, in the body frame (inputs ``x_f, x_l, x_u`` =
    forward, left, up, as ``pipeline.stages.posture`` exports them; the robot base frame's
    x, y, z). The robot's x uses its own shoulder and arm length (d3 + d5).
    """
    inputs = swivel_model.get("inputs", [])
    coefficients = swivel_model.get("coefficients_rad", [])
    if len(inputs) != len(coefficients):
        raise ModelError(f"swivel_model has {len(inputs)} inputs but {len(coefficients)} "
                         "coefficients")
    unknown = [name for name in inputs if name not in SWIVEL_INPUT_AXES]
    if unknown:
        raise ModelError(f"swivel_model inputs {unknown} unknown (known: "
                         f"{', '.join(SWIVEL_INPUT_AXES)})")
    w = np.atleast_2d(np.asarray(wrist_m, dtype=np.float64))
    x = (w - np.array([0.0, 0.0, D_BS_M])) / ARM_LENGTH_M
    phi = np.full(w.shape[0], float(swivel_model["intercept_rad"]))
    for name, c in zip(inputs, coefficients, strict=True):
        phi = phi + float(c) * x[:, SWIVEL_INPUT_AXES[name]]
    return phi


def band_interval(band: dict[str, Any], r_d: float) -> tuple[float, float]:
    """[lo, hi] of R_Φ at R_d, linear between the band's knots, constant beyond them."""
    knots = np.asarray(band["r_d"], dtype=np.float64)
    if knots.size == 0 or len(band["lo"]) != knots.size or len(band["hi"]) != knots.size:
        raise ModelError("r_phi_band has no knots (or lo/hi of another length)")
    return laws.band_interval(r_d, knots, band["lo"], band["hi"])


def _phi_placement_ok(hamp: str, phase: str) -> bool:
    """Whether a phase HAMP is ΦPO or a PO/ΦPO pair with Φ at the phase-boundary side."""
    wanted = {"1": ["PO", FULL], "2": [FULL, "PO"]}[phase]
    return hamp == format_hamp(wanted)


def phi_lasts_the_phase(phase_model: dict[str, Any], r_d: float, phase_duration_s: float,
                        min_segment_s: float) -> bool:
    """Whether R_d has reached the band's saturation with R_Φ so close to 1 that Φ spans it.

    Fig. 8's test ``R_d ≥ saturation_r_d``, read as the paper does ("the duration of the
    primitive Φ is close to the total duration"): the plateau R_Φ (``saturation_r_phi``, else
    the band median at R_d) must leave a Φ-free part (1 − R_Φ)·T_k shorter than the
    analysis' shortest segment ``min_segment_s``, which the analysis would merge into ΦPO.
    A plateau at ≈ 0.8 (the paper's pick-up phase 2) is saturated but not ΦPO.
    """
    band = phase_model["r_phi_band"]
    saturation = band.get("saturation_r_d")
    if saturation is None or r_d < float(saturation):
        return False
    plateau = band.get("saturation_r_phi")
    if plateau is None:
        if not band.get("r_d") or len(band.get("median", [])) != len(band["r_d"]):
            raise ModelError("r_phi_band has a saturation_r_d but neither saturation_r_phi "
                             "nor knots to read the plateau from")
        plateau = laws.band_value(r_d, band["r_d"], band["median"])
    return (1.0 - float(plateau)) * phase_duration_s < min_segment_s


def decide_hamp(phase_model: dict[str, Any], r_d: float, phase: str,
                phase_duration_s: float = 0.0,
                min_segment_s: float = DEFAULT_MIN_SEGMENT_S) -> str:
    """HAMP of one phase (paper Fig. 8).

    ``ΦPO`` when :func:`phi_lasts_the_phase`; otherwise the first of the phase's
    ``selected`` HAMPs that places Φ on the phase-boundary side — phase 1 ``PO-ΦPO`` (Φ
    starts late), phase 2 ``ΦPO-PO`` (Φ stops early) — so that Φ forms one window across the
    phases; else ``ΦPO`` when it is selected; else the first such HAMP among the others by
    mean MPCSI.

    Parameters
    ----------
    phase_model
        ``tasks.<task>.phases.<phase>`` of the model.
    r_d
        R_dk of the phase (eq. 7).
    phase
        ``"1"`` or ``"2"``.
    phase_duration_s, min_segment_s
        T_k and the analysis' shortest segment (model provenance ``[primitives]``).

    Raises
    ------
    ModelError
        When the phase offers no HAMP the planner can compose.
    """
    if phi_lasts_the_phase(phase_model, r_d, phase_duration_s, min_segment_s):
        return FULL
    mpcsi: dict[str, float] = phase_model.get("mpcsi", {})
    selected = list(phase_model.get("selected", []))
    others = sorted((h for h in mpcsi if h not in selected), key=lambda h: -float(mpcsi[h]))
    for hamp in selected:
        if _phi_placement_ok(hamp, phase):
            return hamp
    if FULL in selected:
        return FULL
    for hamp in others:
        if _phi_placement_ok(hamp, phase):
            return hamp
    ranked = selected + others
    raise ModelError(f"phase {phase}: none of the model's HAMPs {ranked} can be planned "
                     f"(expected ΦPO or {'PO-ΦPO' if phase == '1' else 'ΦPO-PO'})")


# --- poses --------------------------------------------------------------------------------

def parse_pose(values: Sequence[float], name: str) -> tuple[FloatArray, FloatArray]:
    """Position (3,) and unit quaternion w, x, y, z (4,) of ``X,Y,Z[,QW,QX,QY,QZ]``."""
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size not in (3, 7) or not np.all(np.isfinite(v)):
        raise PlanningError(f"{name}: expected X,Y,Z or X,Y,Z,QW,QX,QY,QZ (finite), got "
                            f"{v.size} values")
    quat = np.asarray(DEFAULT_ORIENTATION_WXYZ) if v.size == 3 else v[3:]
    norm = float(np.linalg.norm(quat))
    if norm < 1e-9:
        raise PlanningError(f"{name}: orientation quaternion has zero length")
    return v[:3].copy(), np.asarray(quat / norm, dtype=np.float64)


def pose_matrices(p_m: FloatArray, o_wxyz: FloatArray) -> FloatArray:
    """Homogeneous flange poses (N, 4, 4) from positions (N, 3) and quaternions (N, 4)."""
    w, x, y, z = (o_wxyz / np.linalg.norm(o_wxyz, axis=1, keepdims=True)).T
    t = np.zeros((p_m.shape[0], 4, 4))
    t[:, 0, :3] = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], 1)
    t[:, 1, :3] = np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], 1)
    t[:, 2, :3] = np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], 1)
    t[:, :3, 3] = p_m
    t[:, 3, 3] = 1.0
    return t


def quaternion_wxyz_from_matrix(rotation: FloatArray) -> list[float]:
    """Unit quaternion w, x, y, z (w ≥ 0) of one rotation matrix (3, 3)."""
    quat = quaternion_from_matrix(rotation[None])[0]
    return [float(x) for x in (quat if quat[0] >= 0 else -quat)]


def _check_reachable(pose: FloatArray, name: str) -> None:
    s, w = shoulder_wrist(pose)
    try:
        elbow_joint_rad(w - s, 1)
    except PlanningError as exc:
        raise PlanningError(f"{name} pose unreachable: {exc}") from None


# --- the plan -----------------------------------------------------------------------------

@dataclass(frozen=True)
class _Timing:
    duration_s: float
    t1_s: float
    phi_onset_s: float
    phi_duration_s: float


def _sample_times(duration_s: float, rate_hz: float) -> FloatArray:
    n = round(duration_s * rate_hz)
    return np.arange(n + 1) / rate_hz


def _primitive_labels(t_s: FloatArray, timing: _Timing, o_changes: bool, delta_phi_rad: float
                      ) -> NDArray[np.str_]:
    """Active elements per sample, in the order Φ, P, O (SPEC §4).

    Φ is active inside its bell window, unless the bell's peak speed 2|ΔΦ|/T_Φ stays below
    ``PHI_ACTIVE_FLOOR_RADPS`` (the pipeline's noise floor): such a Φ is not a primitive.
    """
    visible = timing.phi_duration_s > 0 and (
        2.0 * abs(delta_phi_rad) / timing.phi_duration_s >= PHI_ACTIVE_FLOOR_RADPS)
    phi_on = (t_s >= timing.phi_onset_s - 1e-9) & (
        t_s <= timing.phi_onset_s + timing.phi_duration_s + 1e-9) & visible
    return primitive_labels(phi_on, True, o_changes)


@dataclass(frozen=True)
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

    @property
    def key(self) -> tuple[float, float]:
        """Sort key: start + target first (to 1e-6 rad, so that ties fall to the middle)."""
        return (round(self.cost_rad, 6), self.mid_cost_rad)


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
        Arm-angle margin kept inside the feasible set (``FEASIBLE_MARGIN_RAD``).

    Returns
    -------
    list
        One entry per GC that reaches all three poses, sorted by the move at start and
        target Σ|Φ_robot − Φ_wanted| (0 when the human-like postures are feasible), then by
        the move at the phase boundary: the first is the GC closest to the human at start
        and target (within ``margin_rad`` of the least move any GC allows).
    """
    n_gc = len(GLOBAL_CONFIGURATIONS)
    gcs = np.repeat(np.asarray(GLOBAL_CONFIGURATIONS), poses.shape[0], axis=0)
    poses_all = np.tile(poses, (n_gc, 1, 1))  # every GC × every pose in one batch
    wanted = np.tile(phi_wanted_rad, n_gc)
    coef = arm_angle_coefficients(poses_all, gcs)
    psi_wanted = arm_angle_from_swivel(wanted, poses_all, gcs[:, 1], coef)
    psi = project_to_feasible_arm_angle(poses_all, psi_wanted, gcs, margin_rad, coef=coef)
    phi = (wanted + wrap_angle(psi - psi_wanted)).reshape(n_gc, -1)
    out = []
    for k, gc in enumerate(GLOBAL_CONFIGURATIONS):
        if not np.all(np.isfinite(phi[k])):
            continue
        move = np.abs(phi[k] - phi_wanted_rad)
        out.append(StaticPostures(gc, (float(phi[k, 0]), float(phi[k, 1]), float(phi[k, 2])),
                                  float(move[0] + move[-1]), float(move[1:-1].sum())))
    return sorted(out, key=lambda c: c.key)


def _draw_ratio(rng: np.random.Generator, band: dict[str, Any], r_d: float) -> float:
    lo, hi = band_interval(band, r_d)
    return float(np.clip(rng.uniform(lo, hi), 0.0, 1.0))


def _min_segment_s(model: dict[str, Any]) -> float:
    """The analysis' ``[primitives] min_segment_s`` from the model's provenance (or 0.05 s)."""
    config = model.get("provenance", {}).get("config", {})
    value = config.get("primitives", {}).get("min_segment_s", DEFAULT_MIN_SEGMENT_S)
    return float(value)


@dataclass(frozen=True)
class _Request:
    entry: dict[str, Any]
    task: str
    method: str
    rate_hz: float
    seed: int
    p0: FloatArray
    pf: FloatArray
    o0: FloatArray
    of: FloatArray
    scale: float
    delta_p_m: float
    phi_wanted_rad: FloatArray
    min_segment_s: float
    margin_rad: float = float(FEASIBLE_MARGIN_RAD)


def plan_motion(model: dict[str, Any], task: str, start: Sequence[float] | None,
                target: Sequence[float], method: str = "hmp", rate_hz: float = 120.0,
                seed: int = 0, *, start_joints_rad: ArrayLike | None = None
                ) -> PlannedMotion:
    """Plan a human-like (or MTPE) iiwa joint trajectory from a model (paper §5–6).

    Parameters
    ----------
    model
        The model file's content (``pipeline.model.load_model``).
    task
        ``"pickup"`` or ``"delivery"``.
    start, target
        Flange poses ``X, Y, Z[, QW, QX, QY, QZ]`` (base frame, m); without a quaternion
        the flange points forward and down (``DEFAULT_ORIENTATION_WXYZ``). ``start`` may be
        None when ``start_joints_rad`` is given.
    method
        ``"hmp"`` (paper §5) or ``"mtpe"`` (§6: same P(t), O(t) and duration T; ψ of least
        potential energy at every sample).
    rate_hz
        Sample rate (Hz).
    seed
        Seed of the R_Φ draws (eq. 9–10).
    start_joints_rad
        A start joint vector (7,) instead of a start pose (SPEC §6): the HMP plan starts
        exactly there, in its global configuration and with its swivel angle as Φ0; MTPE
        takes only its flange pose (its joints follow the least-energy posture).

    Returns
    -------
    PlannedMotion

    Raises
    ------
    ModelError
        Unknown major schema version, task absent or marked insufficient, unusable band.
    PlanningError
        Unreachable start/target, no feasible arm angle, a joint-speed stretch beyond
        ``MAX_STRETCH_FACTOR`` (``MAX_STRETCH_FACTOR_MTPE`` for MTPE).
    """
    if method not in ("hmp", "mtpe"):
        raise PlanningError(f"method must be 'hmp' or 'mtpe', got {method!r}")
    if not rate_hz > 0:
        raise PlanningError(f"rate must be positive, got {rate_hz}")
    entry = task_model(model, task)
    q_start = None
    if start_joints_rad is not None:
        q_start = np.asarray(start_joints_rad, dtype=np.float64).reshape(-1)
        if q_start.size != 7 or not np.all(np.isfinite(q_start)):
            raise PlanningError(f"start joints: expected 7 finite angles, got {q_start.size}")
        if np.any(np.abs(q_start) > Q_LIMIT_RAD):
            j = int(np.argmax(np.abs(q_start) - Q_LIMIT_RAD))
            raise PlanningError(f"start joints: joint {j + 1} at "
                                f"{np.rad2deg(q_start[j]):.1f}° is beyond its limit")
        flange = forward_kinematics(q_start)
        start = [*flange[:3, 3], *quaternion_wxyz_from_matrix(flange[:3, :3])]
    elif start is None:
        raise PlanningError("start: give a start pose or start joints")
    p0, o0 = parse_pose(start, "start")
    pf, of = parse_pose(target, "target")
    if float(np.dot(o0, of)) < 0.0:
        of = -of  # the same rotation, on o0's hemisphere
    o_mid = orientation_profile(np.array([0.5]), o0, of, 1.0)[0]
    poses = pose_matrices(np.stack([p0, (p0 + pf) / 2.0, pf]), np.stack([o0, o_mid, of]))
    _check_reachable(poses[:1], "start")
    _check_reachable(poses[2:], "target")
    delta_p_m = float(np.linalg.norm(pf - p0))
    if delta_p_m <= 1e-6:
        raise PlanningError("start and target positions coincide: nothing to plan")
    _, wrists = shoulder_wrist(poses)
    margin_rad = 0.0 if q_start is not None else float(FEASIBLE_MARGIN_RAD)
    request = _Request(entry, task, method, float(rate_hz), int(seed), p0, pf, o0, of,
                       float(entry["swivel_model"]["arm_length_m"]) / ARM_LENGTH_M,
                       delta_p_m, human_like_swivel_rad(entry["swivel_model"], wrists),
                       _min_segment_s(model), margin_rad)
    if q_start is not None:  # the start posture is given: its GC and its Φ
        phi_start = float(swivel_from_joints(q_start)[0])
        request = replace(request, phi_wanted_rad=np.concatenate(
            [[phi_start], request.phi_wanted_rad[1:]]))
    every_gc = static_posture_candidates(poses, request.phi_wanted_rad, margin_rad)
    candidates = every_gc
    if q_start is not None:
        gc_start = tuple(int(x) for x in global_configuration(q_start))
        candidates = [c for c in every_gc if c.gc == gc_start]
    if method == "mtpe":
        motion = _plan(request, candidates[0] if candidates else None)
        motion.info.update(_static_report(request, poses, every_gc,
                                          candidates[0] if candidates else None, []))
        return motion
    if not candidates:
        raise PlanningError("no global configuration reaches start, phase boundary and "
                            "target within the joint limits")
    rejected: list[str] = []
    best: tuple[PlannedMotion, StaticPostures] | None = None
    for candidate in candidates:
        if best is not None and candidate.key[0] > best[1].key[0]:
            break  # only GCs as close to the human at start and target compete on the path
        try:
            motion = _plan_either_way_round(request, candidate)
        except PlanningError as exc:
            rejected.append(f"GC {candidate.gc}: {exc}")
            continue
        if best is None or (motion.info["phi_projected_max_rad"]
                            < best[0].info["phi_projected_max_rad"]):
            best = (motion, candidate)
        if best[0].info["phi_projected_max_rad"] == 0.0:
            break  # the planned Φ profile is followed exactly
    if best is None:
        raise PlanningError("no global configuration gives a feasible plan: "
                            + "; ".join(rejected[:3]))
    motion, chosen = best
    motion.info.update(_static_report(request, poses, every_gc, chosen, rejected))
    return motion


def _static_report(req: _Request, poses: FloatArray, every_gc: list[StaticPostures],
                   chosen: StaticPostures | None, rejected: list[str]) -> dict[str, Any]:
    """Sidecar fields saying how far the plan's static postures are from the human-like ones.

    Per pose (start, phase boundary, target): ``phi_static_error_rad`` = static Φ − human-like
    Φ of the plan's GC; ``phi_least_error_rad`` = the least |error| any GC allows there;
    ``phi_human_like_feasible`` = whether the human-like Φ itself is held (within the margin);
    ``phi_limited_by`` = for a moved posture, the joint that sits at its limit there
    (``"q2"``...). ``global_configuration_rank`` = the GC's place among the GCs ordered by
    the move at start and target (0 = the least); ``global_configurations_rejected`` = the
    better-ranked GCs whose plan failed, with the reason.
    """
    wanted = req.phi_wanted_rad
    tol = req.margin_rad + 1e-6
    if every_gc:
        least = np.min([np.abs(wrap_angle(np.asarray(c.phi_rad) - wanted)) for c in every_gc],
                       axis=0)
    else:
        least = np.full(3, np.nan)
    report: dict[str, Any] = {
        "phi_least_error_rad": [float(x) if np.isfinite(x) else None for x in least],
        "phi_human_like_feasible": [bool(x <= tol) for x in least],
        "global_configurations_rejected": rejected,
    }
    if chosen is None:
        return {**report, "phi_static_error_rad": None, "phi_limited_by": None,
                "global_configuration_rank": None}
    error = wrap_angle(np.asarray(chosen.phi_rad) - wanted)
    limited: list[str | None] = [None, None, None]
    moved = np.flatnonzero(np.abs(error) > tol)
    if moved.size:  # the joint nearest its limit in each moved posture
        psi = arm_angle_from_swivel(np.asarray(chosen.phi_rad)[moved], poses[moved],
                                    chosen.gc[1])
        q = inverse_kinematics(poses[moved], psi, chosen.gc, check_limits=False)
        for k, row in zip(moved, q, strict=True):
            limited[k] = f"q{int(np.argmin(Q_LIMIT_RAD - np.abs(row))) + 1}"
    keys = [c.gc for c in every_gc]
    return {**report, "phi_static_error_rad": [float(x) for x in error],
            "phi_limited_by": limited,
            "global_configuration_rank": keys.index(chosen.gc) if chosen.gc in keys else None}


def _plan_either_way_round(req: _Request, postures: StaticPostures) -> PlannedMotion:
    """:func:`_plan`, and the other way round from Φ0 to Φf when that one is not followed.

    Φ is an angle: the bell from Φ0 to Φf (|Φf − Φ0| < 2π) and the one to Φf ∓ 2π reach the
    same target posture, turning the elbow the other way round the shoulder–wrist line.
    Where the first crosses the infeasible arm angles (the plan fails, or its Φ is moved off
    the bell) the second is planned too and the better kept: feasible, then the least
    projection, then the first.
    """
    try:
        first: PlannedMotion | None = _plan(req, postures)
        error: PlanningError | None = None
    except PlanningError as exc:
        first, error = None, exc
    if first is not None and first.info["phi_projected_max_rad"] == 0.0:
        return first
    phi0, phi_mid, phif = postures.phi_rad
    turn = 2.0 * np.pi * (1.0 if phif < phi0 else -1.0)
    other = replace(postures, phi_rad=(phi0, phi_mid, phif + turn))
    try:
        second = _plan(req, other)
    except PlanningError:
        if first is None:
            assert error is not None
            raise error from None
        return first
    if first is None or (second.info["phi_projected_max_rad"]
                         < first.info["phi_projected_max_rad"]):
        return second
    return first


def _plan(req: _Request, postures: StaticPostures | None) -> PlannedMotion:
    """Steps 2–5 of the planner for one choice of static postures (GC and Φ values)."""
    entry, phases = req.entry, req.entry["phases"]
    a_human_m = req.delta_p_m * req.scale
    phi_m, p_m = float(entry["ranges"]["phi_M_rad"]), float(entry["ranges"]["p_M_m"])
    if phi_m <= 0 or p_m <= 0:
        raise ModelError(f"task {req.task!r}: ranges phi_M_rad and p_M_m must be positive")

    def r_d_of(d_phi: float, d_p: float) -> float:
        return float(laws.r_d(abs(d_phi), phi_m, d_p, p_m))  # eq. 7

    phi0, phi_mid, phif = postures.phi_rad if postures else (np.nan, np.nan, np.nan)
    r_d = r_d_of(phif - phi0, a_human_m)
    r_d1 = r_d_of(phi_mid - phi0, a_human_m / 2.0)
    r_d2 = r_d_of(phif - phi_mid, a_human_m / 2.0)
    hamp_whole = hamp_1 = hamp_2 = None
    r_phi1 = r_phi2 = 1.0
    fitts = entry["fitts"]  # eq. 8
    duration_fitts_s = float(laws.fitts_duration(float(fitts["a"]), float(fitts["b"]),
                                                 a_human_m, float(fitts["W_m"])))
    if not duration_fitts_s > 0:
        raise PlanningError(f"Fitts' law gives a non-positive duration "
                            f"({duration_fitts_s:.3f} s) for A = {a_human_m:.3f} m")
    if postures is not None and req.method == "hmp":  # Fig. 8
        min_segment_s = req.min_segment_s
        if phi_lasts_the_phase(phases["whole"], r_d, duration_fitts_s, min_segment_s):
            hamp_whole = hamp_1 = hamp_2 = FULL
        else:
            half_s = peak_time_s(duration_fitts_s)
            hamp_1 = decide_hamp(phases["1"], r_d1, "1", half_s, min_segment_s)
            hamp_2 = decide_hamp(phases["2"], r_d2, "2", half_s, min_segment_s)
        rng = np.random.default_rng(req.seed)  # eq. 9–10
        if hamp_1 != FULL:
            r_phi1 = _draw_ratio(rng, phases["1"]["r_phi_band"], r_d1)
        if hamp_2 != FULL:
            r_phi2 = _draw_ratio(rng, phases["2"]["r_phi_band"], r_d2)

    stretch = 1.0
    max_stretch = MAX_STRETCH_FACTOR_MTPE if req.method == "mtpe" else MAX_STRETCH_FACTOR
    mtpe_previous: tuple[tuple[int, int, int], FloatArray, FloatArray] | None = None
    for _ in range(6):  # at most a few re-timings after a joint-speed violation
        duration_s = max(round(duration_fitts_s * stretch * req.rate_hz), 2) / req.rate_hz
        t1_s = peak_time_s(duration_s)
        timing = _Timing(duration_s, t1_s, t1_s * (1.0 - r_phi1),
                         t1_s * r_phi1 + (duration_s - t1_s) * r_phi2)
        t_s, q, gc, p_path, o_path, projected_rad = _sample_motion(req, timing, postures,
                                                                   mtpe_previous)
        if req.method == "mtpe":  # re-timings keep the configuration and start from this ψ
            mtpe_previous = (gc, t_s / timing.duration_s, np.unwrap(arm_angle(q)))
        qd = np.gradient(q, 1.0 / req.rate_hz, axis=0)
        speed_ratio = float(np.max(np.abs(qd) / QD_LIMIT_RADPS))
        if speed_ratio <= 1.0:
            break
        stretch *= speed_ratio * 1.03
        if stretch > max_stretch:
            raise PlanningError(f"the duration needs a {stretch:.1f}× time stretch to respect "
                                f"the joint speed limits (more than {max_stretch}×)")
    else:
        raise PlanningError("joint speed limits still exceeded after re-timing")
    _check_continuous(q, gc)

    phi_robot = swivel_from_joints(q)
    phase = np.where(t_s < timing.t1_s - 1e-9, 1, 2)
    o_changes = bool(abs(float(np.dot(req.o0, req.of))) < 1.0 - 1e-12)
    if req.method == "hmp":
        labels = _primitive_labels(t_s, timing, o_changes, phif - phi0)
    else:
        phi_speed = np.abs(np.gradient(phi_robot, t_s))
        active = phi_speed > max(0.05 * float(phi_speed.max()), PHI_ACTIVE_FLOOR_RADPS)
        # runs shorter than the analysis' shortest segment are merged, as the analysis does
        width = max(round(req.min_segment_s * req.rate_hz), 1)
        structure = np.ones(width, dtype=bool)
        active = ndimage.binary_closing(ndimage.binary_opening(active, structure), structure)
        labels = primitive_labels(active, True, o_changes)

    hmp = req.method == "hmp"

    def finite_or_none(x: float) -> float | None:
        return float(x) if np.isfinite(x) else None

    info: dict[str, Any] = {
        "method": req.method, "task": req.task, "seed": req.seed, "rate_hz": req.rate_hz,
        "duration_s": timing.duration_s, "fitts_duration_s": duration_fitts_s,
        "T1_s": timing.t1_s, "T2_s": timing.duration_s - timing.t1_s,
        # hamp_*: the HAMPs of the planned motion as the analysis labels them; decided_*:
        # the Fig. 8 decision (they differ where an element has nothing to do, e.g. O)
        "hamp_whole": hamp_of_labels(labels),
        "hamp_1": hamp_of_labels(labels[phase == 1]), "hamp_2": hamp_of_labels(labels[phase == 2]),
        "decided_hamp_whole": hamp_whole, "decided_hamp_1": hamp_1, "decided_hamp_2": hamp_2,
        "r_d": finite_or_none(r_d), "r_d1": finite_or_none(r_d1),
        "r_d2": finite_or_none(r_d2),
        "r_phi1": r_phi1 if hmp else None, "r_phi2": r_phi2 if hmp else None,
        "T_phi1_s": r_phi1 * timing.t1_s if hmp else None,
        "T_phi2_s": r_phi2 * (timing.duration_s - timing.t1_s) if hmp else None,
        "phi_onset_s": timing.phi_onset_s if hmp else None,
        "phi_duration_s": timing.phi_duration_s if hmp else None,
        "stretch_factor": stretch, "max_joint_speed_ratio": speed_ratio,
        "phi_start_rad": float(phi_robot[0]), "phi_target_rad": float(phi_robot[-1]),
        "phi_human_like_rad": [float(x) for x in req.phi_wanted_rad],
        "phi_static_rad": [finite_or_none(x) for x in (phi0, phi_mid, phif)],
        "phi_projected_max_rad": projected_rad,
        "A_human_m": a_human_m, "human_scale": req.scale,
        "global_configuration": list(gc),
        "start": [*req.p0.tolist(), *req.o0.tolist()],
        "target": [*req.pf.tolist(), *req.of.tolist()],
    }
    return PlannedMotion(t_s=t_s, q_rad=q, phi_rad=phi_robot, p_m=p_path, o_wxyz=o_path,
                         phase=phase, primitive=labels, info=info)


_Sampled = tuple[FloatArray, FloatArray, tuple[int, int, int], FloatArray, FloatArray, float]


def _sample_motion(req: _Request, timing: _Timing, postures: StaticPostures | None,
                   mtpe_previous: tuple[tuple[int, int, int], FloatArray, FloatArray] | None
                   = None) -> _Sampled:
    """Profiles (eq. 11–13) sampled at the rate, and the joints by the arm-angle IK.

    For MTPE, ``mtpe_previous`` = (GC, progress t/T, ψ) of an earlier timing of the same
    path: the re-timed path keeps that GC and starts its search from that ψ.
    """
    t_s = _sample_times(timing.duration_s, req.rate_hz)
    p_path = minimum_jerk_position(t_s, req.p0, req.pf, timing.duration_s)
    o_path = orientation_profile(t_s, req.o0, req.of, timing.duration_s)
    poses = pose_matrices(p_path, o_path)
    projected_rad = 0.0
    if req.method == "hmp":
        assert postures is not None
        gc = postures.gc
        phi = swivel_profile(t_s, postures.phi_rad[0], postures.phi_rad[2],
                             timing.phi_onset_s, timing.phi_duration_s)
        coef = arm_angle_coefficients(poses, gc)  # once for Φ°, the projection and the IK
        psi_wanted = arm_angle_from_swivel(phi, poses, gc[1], coef)
        psi = project_path_to_feasible_arm_angle(poses, psi_wanted, gc, req.margin_rad, coef)
        if not np.all(np.isfinite(psi)):
            i = int(np.flatnonzero(~np.isfinite(psi))[0])
            raise PlanningError(f"GC {gc}: no arm angle is feasible at sample {i}")
        q = inverse_kinematics(poses, psi, gc, coef=coef)
        projected_rad = float(np.max(np.abs(wrap_angle(psi - psi_wanted))))
    elif mtpe_previous is not None:
        gc, progress, psi_previous = mtpe_previous
        guess = np.interp(t_s / timing.duration_s, progress, psi_previous)
        # the same path re-timed: the interpolated optimum is already within ~1e-6 rad
        coef = arm_angle_coefficients(poses, gc)
        psi, _ = minimum_energy_arm_angle(poses, gc, psi_guess_rad=guess, n_refine=3,
                                          initial_step_rad=1e-4, coef=coef)
        lost = ~np.isfinite(psi)  # a guess just outside a limit: the wider search
        if lost.any():
            psi[lost], _ = minimum_energy_arm_angle(poses[lost], gc, psi_guess_rad=guess[lost])
        if not np.all(np.isfinite(psi)):
            raise PlanningError(f"MTPE: GC {gc} has no feasible arm angle after re-timing")
        q = inverse_kinematics(poses, psi, gc, coef=coef)
    else:
        q, gc = _minimum_energy_joints(poses, 1.0 / req.rate_hz)
    if not np.all(np.isfinite(q)):
        raise PlanningError("the inverse kinematics returned non-finite joints")
    return t_s, q, gc, p_path, o_path, projected_rad


def _check_continuous(q: FloatArray, gc: tuple[int, int, int]) -> None:
    step = np.abs(np.diff(q, axis=0))
    if step.size and float(step.max()) > MAX_JOINT_STEP_RAD:
        i, j = np.unravel_index(np.argmax(step), step.shape)
        raise PlanningError(f"GC {gc}: joint {j + 1} jumps by {np.rad2deg(step[i, j]):.1f}° "
                            f"between samples {i} and {i + 1} (a singularity on the path)")


def _minimum_energy_joints(poses: FloatArray, dt_s: float,
                           gcs: Sequence[tuple[int, int, int]] = GLOBAL_CONFIGURATIONS
                           ) -> tuple[FloatArray, tuple[int, int, int]]:
    """MTPE: per sample the least-energy feasible ψ, followed continuously, best GC.

    On a subsample of the path every GC's energy is evaluated on a ψ grid and its least-energy
    ψ followed from the start's global minimum through the nearest local minima
    (:func:`track_local_minimum`); GCs within the joint speed limits come first, then the
    least mean energy. The winner's ψ, interpolated to every sample, is refined there by
    :func:`minimum_energy_arm_angle` (a local search); a GC whose full path needs more than
    ``MAX_STRETCH_FACTOR_MTPE`` is passed over for the next.
    """
    stride = max(1, poses.shape[0] // MTPE_SELECTION_SAMPLES)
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
    fallback: tuple[float, FloatArray, tuple[int, int, int]] | None = None
    for _, gc, psi_coarse in sorted(ranked, key=lambda r: r[0]):
        guess = np.interp(np.arange(poses.shape[0]), coarse_index, np.unwrap(psi_coarse))
        coef = arm_angle_coefficients(poses, gc)
        psi, energy = minimum_energy_arm_angle(poses, gc, psi_guess_rad=guess, coef=coef)
        if not np.all(np.isfinite(energy)):
            continue
        q = inverse_kinematics(poses, psi, gc, check_limits=True, coef=coef)
        ratio = float(np.max(np.abs(np.gradient(q, dt_s, axis=0)) / QD_LIMIT_RADPS))
        if ratio <= MAX_STRETCH_FACTOR_MTPE / 1.05:
            _check_continuous(q, gc)
            return q, gc
        if fallback is None or ratio < fallback[0]:
            fallback = (ratio, q, gc)
    if fallback is not None:  # the re-timing will refuse it with the stretch it needs
        return fallback[1], fallback[2]
    raise PlanningError("MTPE: no global configuration has a feasible, continuous "
                        "least-energy arm angle along the whole path")
