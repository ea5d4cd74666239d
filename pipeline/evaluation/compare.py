"""Human arm against the robot under both planners (paper §6, Fig. 10 and Fig. 12).

A human trial's movement window gives the start and target of the wrist; they are mapped
into the robot base frame (:func:`robot_poses_from_human`): the human body frame at the
shoulder S (forward, left, up) becomes the base frame (x, y, z), the wrist offset from S is
scaled by k = scale · L_r / L_h (robot arm length over the human's) and added to the robot's
shoulder (joint 2) moved by the placement offset. The placement (offset, scale) of a task is
fitted once on the start and target wrists of all its human trials so that they fall into
the iiwa's dexterous region (:func:`fit_placement`, :func:`in_dexterous_region`); without a
fit it is the shoulder on joint 2 at scale 1. The same start/target are planned by HMP and
MTPE (:func:`pipeline.planner.plan_motion`) and the three motions are compared on a
normalised time grid τ = (t − t0)/T ∈ [0, 1]:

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
from numpy.typing import ArrayLike, NDArray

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

def human_arm_length_m(human: ArmMotion) -> float:
    """The human's arm length L_h = |SE| + |EW| (m), mean over the frames."""
    return float(np.mean(np.linalg.norm(human.e - human.s, axis=1)
                         + np.linalg.norm(human.w - human.e, axis=1)))


def wrist_offsets(human: ArmMotion) -> FloatArray:
    """Start and target wrist relative to the shoulder, body frame, over L_h; shape (2, 3).

    Rows: first and last frame; columns forward, left, up (dimensionless, the swivel
    model's x of method.md §Swivel model).
    """
    up, fwd, left = human.trunk.axes()
    body = np.stack([fwd, left, up])
    ends = [0, len(human.t_s) - 1]
    return np.asarray((human.w[ends] - human.s[ends]) @ body.T / human_arm_length_m(human),
                      dtype=np.float64)


@dataclass(frozen=True)
class DexterousRegion:
    """Shoulder–wrist vectors the iiwa takes with room to spare (method.md §RULA evaluation).

    A wrist W, relative to the robot's shoulder S (joint 2), r = |SW|, θ its angle from the
    base's up axis, is inside when

    - the elbow q4 = ±(180° − ∠SEW) lies in ``q4_deg`` (|SW|² = d3² + d5² + 2 d3 d5 cos q4:
      neither a stretched arm nor the joint-4 limit);
    - the upper arm can point at most ``q2_max_deg`` from up (joint 2 stops at 120°): the
      upper arm turns on a cone of half-angle α about SW (cos α = (d3² + r² − d5²) / (2 d3 r)),
      so θ − α ≤ ``q2_max_deg``;
    - SW is at least ``axis_cone_deg`` away from the joint-1 axis (θ and 180° − θ), where
      the arm angle is undefined.
    """

    q4_deg: tuple[float, float] = (20.0, 110.0)
    q2_max_deg: float = 110.0
    axis_cone_deg: float = 15.0

    def radii_m(self) -> tuple[float, float]:
        """Smallest and largest |SW| (m) of the region (from ``q4_deg``)."""
        from pipeline.planner.kinematics import D_EW_M, D_SE_M

        lo, hi = (float(np.sqrt(D_SE_M**2 + D_EW_M**2 + 2 * D_SE_M * D_EW_M
                                * np.cos(np.radians(q)))) for q in self.q4_deg[::-1])
        return lo, hi

    def contains(self, sw_m: ArrayLike) -> NDArray[np.bool_]:
        """Which shoulder–wrist vectors (..., 3), base frame, metres, are inside."""
        from pipeline.planner.kinematics import D_EW_M, D_SE_M

        v = np.asarray(sw_m, dtype=np.float64)
        r = np.linalg.norm(v, axis=-1)
        r_safe = np.maximum(r, 1e-12)
        theta = np.degrees(np.arccos(np.clip(v[..., 2] / r_safe, -1.0, 1.0)))
        alpha = np.degrees(np.arccos(np.clip((D_SE_M**2 + r_safe**2 - D_EW_M**2)
                                             / (2.0 * D_SE_M * r_safe), -1.0, 1.0)))
        lo, hi = self.radii_m()
        return np.asarray((r >= lo) & (r <= hi) & (theta - alpha <= self.q2_max_deg)
                          & (theta >= self.axis_cone_deg)
                          & (theta <= 180.0 - self.axis_cone_deg), dtype=np.bool_)


def in_dexterous_region(sw_m: ArrayLike, region: DexterousRegion | None = None
                        ) -> NDArray[np.bool_]:
    """Which shoulder–wrist vectors (..., 3) (m, base frame) lie in the dexterous region."""
    return (region or DexterousRegion()).contains(sw_m)


#: Where a reach is checked: start (0), target (1) and between them on the straight line.
PATH_FRACTIONS: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0)
#: The placement grid of :func:`fit_placement`: scale, then offsets forward and up (m).
PLACEMENT_SCALES: tuple[float, ...] = tuple(np.round(np.arange(1.0, 0.599, -0.05), 2))
PLACEMENT_FORWARD_M: tuple[float, ...] = tuple(np.round(np.arange(-0.10, 0.301, 0.05), 2))
PLACEMENT_UP_M: tuple[float, ...] = tuple(np.round(np.arange(0.0, 0.401, 0.05), 2))


@dataclass(frozen=True)
class Placement:
    """Where the human shoulder sits in the robot base frame, and the workspace scale.

    The robot wrist of a human wrist offset x (body frame, over L_h) is
    W = S_robot + ``offset_m`` + ``scale`` · L_r · x (m, base frame). Of the ``n_reaches``
    fitted, ``n_inside`` lie wholly in the dexterous region (start, target and the points
    of :data:`PATH_FRACTIONS` between them) with this placement, ``n_inside_unfitted`` with
    the unfitted one (offset 0, scale 1).
    """

    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: float = 1.0
    fitted: bool = False
    n_reaches: int = 0
    n_inside: int = 0
    n_inside_unfitted: int = 0

    def as_dict(self) -> dict[str, Any]:
        """JSON-able fields."""
        return {"offset_m": list(self.offset_m), "scale": self.scale, "fitted": self.fitted,
                "n_reaches": self.n_reaches, "n_inside": self.n_inside,
                "n_inside_unfitted": self.n_inside_unfitted}


def reach_points(offsets: ArrayLike) -> FloatArray:
    """Points of :data:`PATH_FRACTIONS` on each reach's straight line, shape (N, F, 3).

    ``offsets`` (N, 2, 3): start and target of N reaches (:func:`wrist_offsets`).
    """
    x = np.asarray(offsets, dtype=np.float64).reshape(-1, 2, 3)
    fractions = np.asarray(PATH_FRACTIONS)[None, :, None]
    return np.asarray(x[:, :1] + fractions * (x[:, 1:] - x[:, :1]), dtype=np.float64)


def fit_placement(offsets: ArrayLike, region: DexterousRegion | None = None
                  ) -> Placement:
    """The placement of a task that puts most of its reaches into the dexterous region.

    A grid search over the task's reaches together (no per-trial tuning): scale s in
    :data:`PLACEMENT_SCALES`, the shoulder moved forward by c_x in
    :data:`PLACEMENT_FORWARD_M` and up by c_z in :data:`PLACEMENT_UP_M` (no sideways move:
    the region is symmetric about the base's x–z plane). A reach counts when its start,
    target and the straight line between them (:func:`reach_points`) are inside. The most
    reaches inside wins, then the most points inside, then the least change
    |1 − s| + |(c_x, c_z)| / L_r, then the first in grid order (largest s, smallest c).

    Parameters
    ----------
    offsets
        Start and target wrist offsets from the shoulder over L_h (:func:`wrist_offsets`)
        of every human trial of the task, shape (N, 2, 3), body frame (forward, left, up).
    """
    from pipeline.planner.kinematics import ARM_LENGTH_M

    x = reach_points(offsets)  # (N, F, 3)
    grid = np.array([(s, cx, cz) for s in PLACEMENT_SCALES for cx in PLACEMENT_FORWARD_M
                     for cz in PLACEMENT_UP_M])  # (G, 3)
    shift = np.column_stack([grid[:, 1], np.zeros(len(grid)), grid[:, 2]])
    sw = shift[:, None, None, :] + grid[:, 0, None, None, None] * ARM_LENGTH_M * x[None]
    inside = in_dexterous_region(sw, region)  # (G, N, F)
    n_reaches = inside.all(axis=2).sum(axis=1)
    n_points = inside.sum(axis=(1, 2))
    change = np.abs(1.0 - grid[:, 0]) + np.hypot(grid[:, 1], grid[:, 2]) / ARM_LENGTH_M
    best = int(np.lexsort((np.arange(len(grid)), np.round(change, 9), -n_points,
                           -n_reaches))[0])
    unfitted = int(in_dexterous_region(ARM_LENGTH_M * x, region).all(axis=1).sum())
    s, cx, cz = (float(v) for v in grid[best])
    return Placement((cx, 0.0, cz), s, True, len(x), int(n_reaches[best]), unfitted)


def robot_poses_from_human(human: ArmMotion, robot_shoulder_m: FloatArray,
                           robot_arm_length_m: float, flange_offset_m: float,
                           neutral_wxyz: FloatArray, turn_with_hand: bool = True,
                           lift_m: float = 0.0, min_from_down_deg: float = 0.0,
                           placement_offset_m: ArrayLike = (0.0, 0.0, 0.0)
                           ) -> tuple[FloatArray, FloatArray, float]:
    """Start and target flange poses (7,) = X, Y, Z, QW, QX, QY, QZ for a human movement.

    The human wrist relative to the shoulder, in the body frame (forward, left, up), scaled
    by k = robot arm length / human arm length (|SE| + |EW|, mean over the window), plus
    ``placement_offset_m`` gives the robot wrist relative to its shoulder in the base frame
    (x, y, z), raised by ``lift_m``; a shoulder–wrist direction closer than
    ``min_from_down_deg`` to straight down is turned away from it (keeping its heading) to
    that angle. The flange starts in ``neutral_wxyz`` and, with ``turn_with_hand``, turns by
    the hand's rotation from start to target (expressed in the base frame); the flange lies
    ``flange_offset_m`` beyond the wrist along its z axis.

    Returns
    -------
    start, target, k
    """
    from scipy.spatial.transform import Rotation

    up, fwd, left = human.trunk.axes()
    body = np.stack([fwd, left, up])
    k = robot_arm_length_m / human_arm_length_m(human)
    ends = [0, len(human.t_s) - 1]
    offsets = (np.asarray(placement_offset_m, dtype=np.float64)
               + k * (human.w[ends] - human.s[ends]) @ body.T)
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


def mapping_variant(min_from_down_deg: float, lift_m: float) -> str:
    """``"direct"``, ``"turned"`` (away from straight down only) or ``"lifted"`` (raised)."""
    if lift_m > 0:
        return "lifted"
    return "turned" if min_from_down_deg > 0 else "direct"


def plan_like_human(human: ArmMotion, model: dict[str, Any], task: str, seed: int = 0,
                    methods: tuple[str, ...] = METHODS, lifts_m: tuple[float, ...] = LIFTS_M,
                    tilts_deg: tuple[float, ...] = TILTS_DEG, placement: Placement | None = None
                    ) -> tuple[dict[str, Any], dict[str, Any]]:
    """Plan the human's start/target for the robot with each method.

    The mapping of :func:`robot_poses_from_human` with the task's ``placement`` (default:
    the shoulder on joint 2, scale 1) is tried as is and then, since the human's hanging or
    low starts can be outside the iiwa's joint-2 range, with the task turned away from
    straight down (``tilts_deg``) and raised (``lifts_m``), the flange turning like the hand
    or fixed; the first variant every method can plan is used and recorded in ``mapping``.
    When none is, the first variant the first method (HMP) can plan is used and the other
    methods' failures are listed in ``mapping["not_planned"]``.

    Returns
    -------
    plans, mapping
        Method → :class:`pipeline.planner.plan.PlannedMotion`; the mapping used (start,
        target, scale ``k``, ``lift_m``, ``turn_with_hand``, ``variant`` of
        :func:`mapping_variant`, the ``placement``, the failures before it).

    Raises
    ------
    PlanningError
        When no variant can be planned by the first method (the last reasons are listed).
    """
    from pipeline.errors import PlanningError
    from pipeline.planner.kinematics import ARM_LENGTH_M, D_BS_M, D_WF_M
    from pipeline.planner.plan import DEFAULT_ORIENTATION_WXYZ, plan_motion

    placement = placement or Placement()
    shoulder = np.array([0.0, 0.0, D_BS_M])
    rate_hz = 1.0 / float(np.median(np.diff(human.t_s)))
    failures: list[str] = []
    partial: tuple[dict[str, Any], dict[str, Any]] | None = None
    variants = [(tilt, lift, turn) for tilt in tilts_deg for lift in lifts_m
                for turn in (True, False)]
    for tilt, lift, turn in variants:
        start, target, k = robot_poses_from_human(
            human, shoulder, placement.scale * ARM_LENGTH_M, D_WF_M,
            np.asarray(DEFAULT_ORIENTATION_WXYZ, dtype=np.float64), turn, lift, tilt,
            placement.offset_m)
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
                   "turn_with_hand": turn, "variant": mapping_variant(tilt, lift),
                   "placement": placement.as_dict(), "rate_hz": rate_hz,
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
                        thresholds: RulaThresholds | None = None,
                        placement: Placement | None = None) -> TrialComparison:
    """Plan a human movement's start/target with HMP and MTPE and compare (paper §6).

    ``human`` is the movement window t0 … t0 + T of the trial; ``placement`` that of its
    task (:func:`fit_placement`; default unfitted).
    """
    from pipeline.evaluation.data import robot_motion_from_joints

    plans, mapping = plan_like_human(human, model, task, seed, placement=placement)
    robots = {m: robot_motion_from_joints(p.t_s, p.q_rad) for m, p in plans.items()}
    result = compute_comparison(human, robots, thresholds)
    return TrialComparison(str(human.extra.get("trial_id", "")), task, human, robots, plans,
                           mapping, result)


# --- paired statistics over the held-out reaches ----------------------------------------

#: Per-trial numbers compared between the methods (HMP − MTPE, paired by trial).
PAIRED_METRICS: tuple[str, ...] = (*METRIC_COLUMNS[1:], "stretch_factor", "duration_ratio")
BOOTSTRAP_RESAMPLES = 10_000
CONFIDENCE = 0.95
#: Fewest non-zero differences for the Wilcoxon signed-rank test: with 6 the two-sided exact
#: test can first reach p < 0.05 (p = 2/2⁶ = 0.031).
MIN_WILCOXON_PAIRS = 6
#: A paired difference smaller than this is rounding (e.g. the same P(t) of both methods
#: resampled), counted as zero: far below any metric's resolution (profile distances ~1e-3).
ZERO_DIFFERENCE = 1e-9


def paired_statistic(differences: ArrayLike, seed: int = 0,
                     n_resamples: int = BOOTSTRAP_RESAMPLES) -> dict[str, Any]:
    """Median, bootstrap interval and Wilcoxon p-value of paired differences (HMP − MTPE).

    ``median_diff`` is the median of the finite differences; ``ci_lo``, ``ci_hi`` the
    percentile interval (:data:`CONFIDENCE`) of the median over ``n_resamples`` resamples
    with replacement (``numpy.random.default_rng(seed)``); ``p_value`` is
    ``scipy.stats.wilcoxon`` with its defaults (two-sided, zero differences dropped), after
    differences below :data:`ZERO_DIFFERENCE` in size are set to zero (rounding). A
    number that cannot be computed is None and ``reason`` says why: no pairs, one pair (no
    interval), all differences zero, fewer than :data:`MIN_WILCOXON_PAIRS` non-zero ones.
    """
    from scipy.stats import wilcoxon

    d = np.asarray(differences, dtype=np.float64).ravel()
    d = d[np.isfinite(d)]
    d = np.where(np.abs(d) < ZERO_DIFFERENCE, 0.0, d)
    out: dict[str, Any] = {"n_pairs": int(d.size), "median_diff": None, "ci_lo": None,
                           "ci_hi": None, "p_value": None, "reason": None}
    if d.size == 0:
        out["reason"] = "no trial has this number for both methods"
        return out
    out["median_diff"] = float(np.median(d))
    reasons = []
    if d.size >= 2:
        rng = np.random.default_rng(seed)
        medians = np.median(d[rng.integers(0, d.size, size=(n_resamples, d.size))], axis=1)
        tail = 100.0 * (1.0 - CONFIDENCE) / 2.0
        out["ci_lo"], out["ci_hi"] = (float(v) for v in np.percentile(medians,
                                                                     [tail, 100.0 - tail]))
    else:
        reasons.append("one pair: no bootstrap interval")
    n_nonzero = int(np.count_nonzero(d))
    if n_nonzero == 0:
        reasons.append("all differences are zero: no Wilcoxon test")
    elif n_nonzero < MIN_WILCOXON_PAIRS:
        reasons.append(f"{n_nonzero} non-zero difference(s), fewer than "
                       f"{MIN_WILCOXON_PAIRS}: no Wilcoxon test")
    else:
        out["p_value"] = float(wilcoxon(d).pvalue)
    out["reason"] = "; ".join(reasons) or None
    return out


def paired_statistics(trials: pd.DataFrame, metrics: tuple[str, ...] = PAIRED_METRICS,
                      seed: int = 0, n_resamples: int = BOOTSTRAP_RESAMPLES
                      ) -> dict[str, dict[str, Any]]:
    """Per metric :func:`paired_statistic` of HMP − MTPE over the planned trials.

    ``trials`` has one row per trial and method (columns ``trial_id``, ``method``,
    ``status`` and the ``metrics``); only trials with status ``ok`` for both ``hmp`` and
    ``mtpe`` are paired. Each entry also gives the medians per method over the pairs.
    """
    ok = trials[trials["status"] == "ok"]
    wide = {m: ok[ok["method"] == m].set_index("trial_id") for m in METHODS}
    both = wide["hmp"].index.intersection(wide["mtpe"].index)
    out: dict[str, dict[str, Any]] = {}
    for metric in metrics:
        hmp = wide["hmp"].loc[both, metric].to_numpy(dtype=np.float64)
        mtpe = wide["mtpe"].loc[both, metric].to_numpy(dtype=np.float64)
        finite = np.isfinite(hmp) & np.isfinite(mtpe)
        entry = paired_statistic(hmp - mtpe, seed, n_resamples)
        entry["median_hmp"] = float(np.median(hmp[finite])) if finite.any() else None
        entry["median_mtpe"] = float(np.median(mtpe[finite])) if finite.any() else None
        out[metric] = entry
    return out
