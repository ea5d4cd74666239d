"""Human arm against the robot under both planners (paper §6, Fig. 10 and Fig. 12).

A human trial's movement window gives the start and target of the fingertip; they are
mapped into the robot base frame (:func:`map_to_robot`): the human body frame at the
shoulder S at t0 (forward, left, up) becomes the base frame (x, y, z) at the robot's
shoulder, and distances from S are scaled by the ratio of the robot's shoulder-to-flange
length to the human's shoulder-to-fingertip length, so a target at the edge of the human's
reach is at the edge of the robot's. The same start/target are planned by HMP and MTPE
(:func:`pipeline.planner.plan_motion`) and the three motions are compared on a normalised
time grid τ = (t − t0)/T ∈ [0, 1]:

- RULA series (upper arm, forearm, wrist, total) and the mean absolute RULA difference
  to the human;
- the Pearson correlation of the RULA trends (NaN when a series is constant);
- the RMS swivel-angle difference Φ_robot(τ) − Φ_human(τ) in degrees;
- profile distances: the RMS over τ of the difference of the *progress* profiles
  (Φ(τ) − Φ(0))/(Φ(1) − Φ(0)) and |P(τ) − P(0)| / |P(1) − P(0)| (dimensionless; 0 = same
  time course, whatever the amplitude or duration).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from pipeline.evaluation.rula import SCORE_COLUMNS, RulaThresholds, compute_rula
from pipeline.kinematics.arm_motion import ArmMotion, TrunkFrame

FloatArray = NDArray[np.float64]
ArrayLikeFloat = FloatArray | pd.Series
N_SAMPLES = 101  # points of the normalised time grid
METHODS: tuple[str, ...] = ("hmp", "mtpe")
METRIC_COLUMNS: tuple[str, ...] = (
    "method", "rula_mad_upper_arm", "rula_mad_lower_arm", "rula_mad_wrist", "rula_mad_total",
    "rula_corr_upper_arm", "rula_corr_lower_arm", "rula_corr_wrist", "rula_corr_total",
    "swivel_rms_deg", "phi_profile_distance", "p_profile_distance",
)


def map_to_robot(points: FloatArray, human_shoulder: FloatArray, trunk: TrunkFrame,
                 robot_shoulder: FloatArray, scale: float) -> FloatArray:
    """Map human positions (N, 3) into the robot base frame.

    p_robot = S_robot + scale · [forward, left, up]ᵀ (p − S_human), metres.
    """
    up, fwd, left = trunk.axes()
    body = np.stack([fwd, left, up])  # rows: base x, y, z in human world coordinates
    return np.asarray(robot_shoulder + scale * (np.atleast_2d(points) - human_shoulder) @ body.T,
                      dtype=np.float64)


def normalised_time(t_s: FloatArray, n: int = N_SAMPLES) -> tuple[FloatArray, FloatArray]:
    """Normalised time τ of each frame and the common grid (n,) on [0, 1]."""
    span = float(t_s[-1] - t_s[0])
    tau = (t_s - t_s[0]) / span if span > 0 else np.zeros_like(t_s)
    return tau, np.linspace(0.0, 1.0, n)


def resample(t_s: FloatArray, values: ArrayLikeFloat, n: int = N_SAMPLES) -> FloatArray:
    """Linear resampling of (N,) or (N, k) values onto the normalised grid (n,)/(n, k)."""
    tau, grid = normalised_time(np.asarray(t_s, dtype=np.float64), n)
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 1:
        return np.interp(grid, tau, v)
    return np.stack([np.interp(grid, tau, v[:, k]) for k in range(v.shape[1])], axis=1)


def resample_scores(t_s: FloatArray, scores: pd.DataFrame, n: int = N_SAMPLES) -> pd.DataFrame:
    """Integer RULA scores on the normalised grid: the score of the nearest earlier frame."""
    tau, grid = normalised_time(np.asarray(t_s, dtype=np.float64), n)
    index = np.clip(np.searchsorted(tau, grid + 1e-12, side="right") - 1, 0, len(tau) - 1)
    return scores.iloc[index].reset_index(drop=True)


def progress(values: FloatArray) -> FloatArray:
    """Progress profile (v(τ) − v(0)) / (v(1) − v(0)) of a scalar series; NaN if v(1) = v(0)."""
    change = values[-1] - values[0]
    if abs(change) < 1e-12:
        return np.full_like(values, np.nan)
    return (values - values[0]) / change


def path_progress(p: FloatArray) -> FloatArray:
    """Progress |P(τ) − P(0)| / |P(1) − P(0)| of a position series (n, 3)."""
    total = float(np.linalg.norm(p[-1] - p[0]))
    if total < 1e-12:
        return np.full(len(p), np.nan)
    return np.asarray(np.linalg.norm(p - p[0], axis=1) / total, dtype=np.float64)


def _rms(x: FloatArray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if np.isfinite(x).all() else float("nan")


def _corr(a: FloatArray, b: FloatArray) -> float:
    if np.std(a) == 0 or np.std(b) == 0:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def rula_series(motion: ArmMotion, thresholds: RulaThresholds | None = None) -> pd.DataFrame:
    """Per-frame RULA of an arm motion, with ``t_s``."""
    scores = compute_rula(motion.s, motion.e, motion.w, motion.f, motion.o_wxyz, motion.trunk,
                          thresholds)
    scores.insert(0, "t_s", motion.t_s)
    return scores


@dataclass(frozen=True)
class Comparison:
    """The result of :func:`compute_comparison`."""

    metrics: pd.DataFrame  # one row per method, :data:`METRIC_COLUMNS`
    rula: dict[str, pd.DataFrame]  # "human", "hmp", "mtpe" -> per-frame RULA (own frames)
    rula_normalised: dict[str, pd.DataFrame]  # the same on the normalised grid
    phi_deg: dict[str, FloatArray]  # on the normalised grid


def compute_comparison(human: ArmMotion, robots: dict[str, ArmMotion],
                       thresholds: RulaThresholds | None = None, n: int = N_SAMPLES
                       ) -> Comparison:
    """Compare robot motions with a human one (paper §6).

    Parameters
    ----------
    human
        The human movement, cut to its window t0 … t0 + T.
    robots
        Planner name → planned motion (the whole plan).
    n
        Points of the normalised time grid.

    Returns
    -------
    Comparison
        Metrics per method (see the module docstring) and the RULA series.
    """
    rula = {"human": rula_series(human, thresholds)}
    normal = {"human": resample_scores(human.t_s, rula["human"], n)}
    phi = {"human": np.degrees(resample(human.t_s, human.phi_rad, n))}
    p_human = resample(human.t_s, human.f, n)
    rows = []
    for name, robot in robots.items():
        rula[name] = rula_series(robot, thresholds)
        normal[name] = resample_scores(robot.t_s, rula[name], n)
        phi[name] = np.degrees(resample(robot.t_s, robot.phi_rad, n))
        p_robot = resample(robot.t_s, robot.f, n)
        row: dict[str, Any] = {"method": name}
        for column in SCORE_COLUMNS:
            h = normal["human"][column].to_numpy(dtype=float)
            r = normal[name][column].to_numpy(dtype=float)
            row[f"rula_mad_{column}"] = float(np.mean(np.abs(r - h)))
            row[f"rula_corr_{column}"] = _corr(h, r)
        row["swivel_rms_deg"] = _rms(phi[name] - phi["human"])
        row["phi_profile_distance"] = _rms(progress(phi[name]) - progress(phi["human"]))
        row["p_profile_distance"] = _rms(path_progress(p_robot) - path_progress(p_human))
        rows.append(row)
    metrics = pd.DataFrame(rows, columns=list(METRIC_COLUMNS))
    return Comparison(metrics, rula, normal, phi)


# --- the same task for the robot ---------------------------------------------------------

def robot_poses_from_human(human: ArmMotion, robot_shoulder_m: FloatArray,
                           robot_arm_length_m: float, flange_offset_m: float,
                           neutral_wxyz: FloatArray, turn_with_hand: bool = True,
                           lift_m: float = 0.0, min_from_down_deg: float = 0.0
                           ) -> tuple[FloatArray, FloatArray, float]:
    """Start and target flange poses (7,) = X, Y, Z, QW, QX, QY, QZ for a human movement.

    The human wrist relative to the shoulder, in the body frame (forward, left, up), scaled
    by k = robot arm length / human arm length (|SE| + |EW|, mean over the window), gives
    the robot wrist relative to its shoulder in the base frame (x, y, z), raised by
    ``lift_m``; a shoulder–wrist direction closer than ``min_from_down_deg`` to straight
    down is turned away from it (keeping its heading) to that angle. The flange starts in
    ``neutral_wxyz`` and, with ``turn_with_hand``, turns by the hand's rotation from start
    to target (expressed in the base frame); the flange lies ``flange_offset_m`` beyond the
    wrist along its z axis.

    Returns
    -------
    start, target, k
    """
    from scipy.spatial.transform import Rotation

    up, fwd, left = human.trunk.axes()
    body = np.stack([fwd, left, up])
    arm_m = float(np.mean(np.linalg.norm(human.e - human.s, axis=1)
                          + np.linalg.norm(human.w - human.e, axis=1)))
    k = robot_arm_length_m / arm_m
    ends = [0, len(human.t_s) - 1]
    offsets = k * (human.w[ends] - human.s[ends]) @ body.T
    offsets = _tilt_from_down(offsets, np.radians(min_from_down_deg))
    wrists = robot_shoulder_m + offsets
    wrists[:, 2] += lift_m
    neutral = Rotation.from_quat(neutral_wxyz, scalar_first=True)
    flange = [neutral, neutral]
    if turn_with_hand:
        hand = Rotation.from_quat(human.o_wxyz[ends], scalar_first=True)
        to_base = Rotation.from_matrix(body)
        flange[1] = to_base * hand[1] * hand[0].inv() * to_base.inv() * neutral
    poses = []
    for wrist, rot in zip(wrists, flange, strict=True):
        z_axis = rot.apply([0.0, 0.0, 1.0])
        poses.append(np.concatenate([wrist + flange_offset_m * z_axis,
                                     rot.as_quat(scalar_first=True)]))
    return poses[0], poses[1], k


def _tilt_from_down(offsets: FloatArray, min_rad: float) -> FloatArray:
    """Turn vectors (N, 3) closer than ``min_rad`` to −z up to that angle.

    Length and heading are kept; a vector pointing straight down turns towards +x.
    """
    length = np.linalg.norm(offsets, axis=1)
    from_down = np.arccos(np.clip(-offsets[:, 2] / np.maximum(length, 1e-12), -1.0, 1.0))
    heading = np.arctan2(offsets[:, 1], offsets[:, 0])
    heading = np.where(np.hypot(offsets[:, 0], offsets[:, 1]) < 1e-9, 0.0, heading)
    angle = np.maximum(from_down, min_rad)
    turned = np.column_stack([np.sin(angle) * np.cos(heading), np.sin(angle) * np.sin(heading),
                              -np.cos(angle)]) * length[:, None]
    return np.where((from_down < min_rad)[:, None], turned, offsets)


TILTS_DEG: tuple[float, ...] = (0.0, 30.0, 45.0, 60.0)
LIFTS_M: tuple[float, ...] = tuple(np.round(np.arange(0.0, 0.41, 0.05), 2))


def plan_like_human(human: ArmMotion, model: dict[str, Any], task: str, seed: int = 0,
                    methods: tuple[str, ...] = METHODS, lifts_m: tuple[float, ...] = LIFTS_M,
                    tilts_deg: tuple[float, ...] = TILTS_DEG
                    ) -> tuple[dict[str, Any], dict[str, Any]]:
    """Plan the human's start/target for the robot with each method.

    The mapping of :func:`robot_poses_from_human` is tried as is and then, since the
    human's hanging or low starts are outside the iiwa's joint-2 range, with the task
    turned away from straight down (``tilts_deg``) and raised (``lifts_m``), the flange
    turning like the hand or fixed; the first variant every method can plan is used and
    recorded in ``mapping``. When none is, the first variant the first method (HMP) can
    plan is used and the other methods' failures are listed in ``mapping["not_planned"]``.

    Returns
    -------
    plans, mapping
        Method → :class:`pipeline.planner.plan.PlannedMotion`; the mapping used (start,
        target, scale ``k``, ``lift_m``, ``turn_with_hand``, the failures before it).

    Raises
    ------
    PlanningError
        When no variant can be planned by the first method (the last reasons are listed).
    """
    from pipeline.errors import PlanningError
    from pipeline.planner.kinematics import ARM_LENGTH_M, D_BS_M, D_WF_M
    from pipeline.planner.plan import DEFAULT_ORIENTATION_WXYZ, plan_motion

    rate_hz = 1.0 / float(np.median(np.diff(human.t_s)))
    failures: list[str] = []
    partial: tuple[dict[str, Any], dict[str, Any]] | None = None
    variants = [(tilt, lift, turn) for tilt in tilts_deg for lift in lifts_m
                for turn in (True, False)]
    for tilt, lift, turn in variants:
        start, target, k = robot_poses_from_human(
            human, np.array([0.0, 0.0, D_BS_M]), ARM_LENGTH_M, D_WF_M,
            np.asarray(DEFAULT_ORIENTATION_WXYZ, dtype=np.float64), turn, lift, tilt)
        plans: dict[str, Any] = {}
        missing: dict[str, str] = {}
        for method in methods:
            try:
                plans[method] = plan_motion(model, task, start.tolist(), target.tolist(),
                                            method=method, rate_hz=rate_hz, seed=seed)
            except PlanningError as exc:
                missing[method] = str(exc)
                failures.append(f"{method}, tilt {tilt:.0f}°, lift {lift:.2f} m, "
                                f"turn_with_hand={turn}: {exc}")
                if method == methods[0]:
                    break
        mapping = {"start": start.tolist(), "target": target.tolist(), "scale_k": k,
                   "lift_m": float(lift), "min_from_down_deg": float(tilt),
                   "turn_with_hand": turn, "rate_hz": rate_hz,
                   "n_failed_variants": len(failures), "not_planned": missing}
        if not missing:
            return plans, mapping
        if partial is None and methods[0] in plans:
            partial = (plans, mapping)
    if partial is not None:
        return partial
    raise PlanningError("the human's start/target cannot be planned for the robot by "
                        f"{methods[0]}:\n  " + "\n  ".join(failures[-4:]))


@dataclass(frozen=True)
class TrialComparison:
    """One human trial against both planners: the inputs, plans and result."""

    trial_id: str
    task: str
    human: ArmMotion
    robots: dict[str, ArmMotion]
    plans: dict[str, Any]
    mapping: dict[str, Any]
    result: Comparison


def compare_human_trial(human: ArmMotion, model: dict[str, Any], task: str, seed: int = 0,
                        thresholds: RulaThresholds | None = None) -> TrialComparison:
    """Plan a human movement's start/target with HMP and MTPE and compare (paper §6).

    ``human`` is the movement window t0 … t0 + T of the trial.
    """
    from pipeline.evaluation.data import robot_motion_from_joints

    plans, mapping = plan_like_human(human, model, task, seed)
    robots = {m: robot_motion_from_joints(p.t_s, p.q_rad) for m, p in plans.items()}
    result = compute_comparison(human, robots, thresholds)
    return TrialComparison(str(human.extra.get("trial_id", "")), task, human, robots, plans,
                           mapping, result)
