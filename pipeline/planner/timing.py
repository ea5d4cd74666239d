"""Step 4 of the planner (paper §5, eq. 8–10): the durations, and the re-timing for speed.

- T by Fitts' law (eq. 8) on the human-equivalent distance (:func:`fitts_duration_s`).
- T1 = T2 = T/2: the minimum-jerk hand path (eq. 13) peaks at half time.
- T_Φk = R_Φk·T_k (eq. 9–10), R_Φk drawn uniformly inside the model's R_Φ band at R_dk
  (:func:`draw_phi_ratios`); Φ's window runs from T1·(1 − R_Φ1) to T1 + R_Φ2·T2, so that
  it ends phase 1 and starts phase 2 (:func:`allocate`).
- When a joint would exceed its speed or acceleration limit, the whole movement is slowed
  by one uniform time stretch, decided on the continuous joint path (:func:`retime`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.domain import laws
from pipeline.domain.profiles import peak_time_s
from pipeline.domain.vocabulary import FULL
from pipeline.errors import ModelError, PlanningError
from pipeline.model.types import Phases, RPhiBand
from pipeline.planner.config import PlannerConfig
from pipeline.planner.decision import HampDecision, MovementRatios
from pipeline.planner.kinematics import QD_LIMIT_RADPS, QDD_LIMIT_RADPS2
from pipeline.planner.request import TaskInputs, check_sample_count
from pipeline.planner.trajectory import JointPath, SampledMotion, finite_difference_ratios


def fitts_duration_s(inputs: TaskInputs, a_human_m: float) -> float:
    """T = a + b·log2(2A/W) (s, eq. 8) of a hand path A (m, human-equivalent).

    Raises
    ------
    PlanningError
        When the law gives no positive duration (A too short for the fitted a, b).
    """
    duration_s = float(laws.fitts_duration(inputs.fitts_a_s, inputs.fitts_b_s_per_bit,
                                           a_human_m, inputs.fitts_w_m))
    if not duration_s > 0:
        raise PlanningError(f"Fitts' law gives a non-positive duration "
                            f"({duration_s:.3f} s) for A = {a_human_m:.3f} m")
    return duration_s


def band_interval(band: RPhiBand, r_d: float) -> tuple[float, float]:
    """[lo, hi] of R_Φ at R_d, linear between the band's knots, constant beyond them."""
    if not band.r_d:
        raise ModelError("r_phi_band has no knots to draw R_Φ from")
    return laws.band_interval(r_d, band.r_d, band.lo, band.hi)


@dataclass(frozen=True, slots=True)
class PhiRatios:
    """R_Φ1, R_Φ2 (eq. 9–10): the part of each phase Φ is active in (1 = all of it)."""

    r_phi1: float
    r_phi2: float


def _draw_ratio(rng: np.random.Generator, band: RPhiBand, r_d: float) -> float:
    lo, hi = band_interval(band, r_d)
    return float(np.clip(rng.uniform(lo, hi), 0.0, 1.0))


def draw_phi_ratios(phases: Phases, decision: HampDecision, ratios: MovementRatios,
                    seed: int) -> PhiRatios:
    """R_Φ1, R_Φ2 drawn uniformly inside the phases' bands at R_d1, R_d2 (eq. 9–10).

    A phase decided ΦPO keeps Φ throughout (R_Φk = 1, no draw); phase 1 draws first, from
    one generator seeded with ``seed``.
    """
    rng = np.random.default_rng(seed)
    r_phi1 = r_phi2 = 1.0
    if decision.phase_1 != FULL:
        r_phi1 = _draw_ratio(rng, phases.phase_1.r_phi_band, ratios.r_d1)
    if decision.phase_2 != FULL:
        r_phi2 = _draw_ratio(rng, phases.phase_2.r_phi_band, ratios.r_d2)
    return PhiRatios(r_phi1, r_phi2)


@dataclass(frozen=True, slots=True)
class Timing:
    """The durations of the plan (s).

    ``phi_onset_s`` and ``phi_duration_s`` place Φ's bell (eq. 11–12); None for a strategy
    that does not time Φ (MTPE).
    """

    duration_s: float
    t1_s: float
    phi_onset_s: float | None = None
    phi_duration_s: float | None = None

    @property
    def t2_s(self) -> float:
        """T2 = T − T1 (s)."""
        return self.duration_s - self.t1_s


def allocate(duration_s: float, phi: PhiRatios | None) -> Timing:
    """T1 = T/2 at the peak hand speed; Φ from T1·(1 − R_Φ1) for T1·R_Φ1 + T2·R_Φ2 (eq. 9–10)."""
    t1_s = peak_time_s(duration_s)
    if phi is None:
        return Timing(duration_s, t1_s)
    return Timing(duration_s, t1_s, t1_s * (1.0 - phi.r_phi1),
                  t1_s * phi.r_phi1 + (duration_s - t1_s) * phi.r_phi2)


#: Relative headroom of the limits on the progress grid: a sampled finite difference can
#: land nearer a peak than the grid's points do (by ~h²/12 of its curvature, below 1e-4 for
#: the smoothing widths allowed); the samples are checked all the same (:func:`retime`).
GRID_HEADROOM = 1e-3


def peak_per_joint(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per column, the largest value refined by the parabola through it and its neighbours.

    ``values`` (K, 7) sampled on a uniform grid; the vertex of the parabola through the
    largest value and its two neighbours estimates the peak between the grid points (the
    value itself at an end, or where the three points do not bend down).
    """
    v = np.asarray(values, dtype=np.float64)
    k = np.argmax(v, axis=0)
    cols = np.arange(v.shape[1])
    peak = v[k, cols]
    inner = (k > 0) & (k < v.shape[0] - 1)
    if not inner.any():
        return peak
    km = np.maximum(k - 1, 0)  # k is an index into the rows: only the ends need a clip
    kp = np.minimum(k + 1, v.shape[0] - 1)
    y0, y1, y2 = v[km, cols], peak, v[kp, cols]
    bend = 2.0 * y1 - y0 - y2
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = y1 + (y2 - y0) ** 2 / (8.0 * bend)
    return np.asarray(np.where(inner & (bend > 0), np.maximum(vertex, peak), peak),
                      dtype=np.float64)


def limit_stretch(q_rad: NDArray[np.float64], fitts_duration_s: float,
                  velocity_margin: float) -> tuple[float, str]:
    """The smallest uniform stretch s ≥ 1 of T at which a joint path keeps within its limits.

    ``q_rad`` (n + 1, 7) is the continuous joint path on the progress grid τ_k = k/n
    (:func:`~pipeline.planner.trajectory.progress_grid`); it does not depend on T, so at
    duration T its speeds are (Δq/Δτ)/T and its accelerations (Δ²q/Δτ²)/T². The stretch is
    the least s with max |Δq|/(Δτ s T) ≤ ``velocity_margin``·q̇_max and
    max |Δ²q|/(Δτ s T)² ≤ q̈_max (:data:`~pipeline.planner.kinematics.QDD_LIMIT_RADPS2`),
    per joint, the maxima refined between the grid points (:func:`peak_per_joint`) and
    with :data:`GRID_HEADROOM`; no sample rate enters.

    Returns
    -------
    stretch, limited_by
        s, and what sets it: ``""`` (none, s = 1) or e.g. ``"joint 4 speed"``.
    """
    q = np.asarray(q_rad, dtype=np.float64)
    n = q.shape[0] - 1
    speed = peak_per_joint(np.abs(np.diff(q, axis=0))) * n  # |dq/dτ| (rad per unit τ)
    acc = (peak_per_joint(np.abs(np.diff(q, 2, axis=0))) * n * n if n >= 2
           else np.zeros(q.shape[1]))
    headroom = 1.0 - GRID_HEADROOM
    needed_speed = speed / (velocity_margin * headroom * QD_LIMIT_RADPS) / fitts_duration_s
    needed_acc = np.sqrt(acc / (headroom * QDD_LIMIT_RADPS2)) / fitts_duration_s
    j_speed, j_acc = int(np.argmax(needed_speed)), int(np.argmax(needed_acc))
    stretch = max(1.0, float(needed_speed[j_speed]), float(needed_acc[j_acc]))
    if stretch == 1.0:
        return 1.0, ""
    if needed_speed[j_speed] >= needed_acc[j_acc]:
        return stretch, f"joint {j_speed + 1} speed"
    return stretch, f"joint {j_acc + 1} acceleration"


@dataclass(frozen=True, slots=True)
class Retimed:
    """The sampling that respects the joint limits.

    ``stretch`` is the uniform time stretch it took (1 = Fitts' T), ``speed_ratio`` its
    largest finite-difference |Δq|/(Δt q̇_max) (≤ ``velocity_margin``).
    """

    timing: Timing
    sampled: SampledMotion
    stretch: float
    speed_ratio: float


def check_stretch(stretch: float, max_stretch: float, limited_by: str) -> None:
    """:class:`PlanningError` when ``stretch`` exceeds ``max_stretch``, naming the limit."""
    if stretch > max_stretch:
        raise PlanningError(f"the duration needs a {stretch:.1f}× time stretch to respect "
                            f"the joint speed and acceleration limits ({limited_by}; more "
                            f"than {max_stretch}×)")


def retime(path: JointPath, sample: Callable[[Timing], SampledMotion], fitts_duration_s: float,
           rate_hz: float, phi: PhiRatios | None, max_stretch: float,
           config: PlannerConfig) -> Retimed:
    """Stretch Fitts' T for the joint limits on the continuous path, then sample it.

    Why: T comes from the human (eq. 8) and the robot's joints have speed and acceleration
    limits the human's do not; the paper's motion is defined up to its time scale, so every
    duration (T, T1, T_Φk) is stretched by the same factor, which keeps the profiles'
    shapes, the phase split and R_Φk. The stretch is decided on the continuous joint path
    (:func:`limit_stretch`), so the motion is the same at every rate; it is then sampled at
    the rate (``sample``). A finite difference of consecutive samples is a mean of q̇ over
    the sample period (a second difference a weighted mean of q̈), so it stays within the
    continuous path's bounds; the samples are still checked, and a sampling above a bound
    (the progress grid misses a peak between its points by a hair) stretches by that
    excess and samples again.

    Parameters
    ----------
    path
        The continuous joint path (:class:`~pipeline.planner.trajectory.JointPath`).
    sample
        Samples the plan for a timing at the rate.
    fitts_duration_s, rate_hz
        Fitts' T (s) and the sample rate (Hz).
    phi
        R_Φ1, R_Φ2 of the Φ window, or None (no Φ timing).
    max_stretch
        Largest stretch accepted.
    config
        ``velocity_margin`` and ``retime_attempts``.

    Raises
    ------
    PlanningError
        The stretch needed exceeds ``max_stretch``, the samples still exceed a bound after
        ``config.retime_attempts`` samplings, or a sampling would have more than
        :data:`~pipeline.planner.request.MAX_SAMPLES` samples
        (:func:`~pipeline.planner.request.check_sample_count`).
    """
    stretch, limited_by = limit_stretch(path.q_rad, fitts_duration_s, config.velocity_margin)
    for _ in range(config.retime_attempts):
        check_stretch(stretch, max_stretch, limited_by)
        check_sample_count(fitts_duration_s * stretch, rate_hz)
        timing = allocate(fitts_duration_s * stretch, phi)
        sampled = sample(timing)
        speed, acc = finite_difference_ratios(sampled.joints.q_rad, 1.0 / rate_hz)
        excess = max(float(np.max(speed)) / config.velocity_margin,
                     float(np.sqrt(np.max(acc))))
        if excess <= 1.0:
            return Retimed(timing, sampled, stretch, float(np.max(speed)))
        stretch *= excess * (1.0 + GRID_HEADROOM)
        limited_by = "the samples"
    raise PlanningError("the joint speed or acceleration limits are still exceeded after "
                        "re-timing")
