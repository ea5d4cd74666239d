"""Step 4 of the planner (paper §5, eq. 8–10): the durations, and the re-timing for speed.

- T by Fitts' law (eq. 8) on the human-equivalent distance (:func:`fitts_duration_s`).
- T1 = T2 = T/2: the minimum-jerk hand path (eq. 13) peaks at half time.
- T_Φk = R_Φk·T_k (eq. 9–10), R_Φk drawn uniformly inside the model's R_Φ band at R_dk
  (:func:`draw_phi_ratios`); Φ's window runs from T1·(1 − R_Φ1) to T1 + R_Φ2·T2, so that
  it ends phase 1 and starts phase 2 (:func:`allocate`).
- The plan is sampled at the rate; when a joint would exceed its speed limit, the whole
  movement is slowed by one uniform time stretch (:func:`retime`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pipeline.domain import laws
from pipeline.domain.profiles import peak_time_s
from pipeline.domain.vocabulary import FULL
from pipeline.errors import ModelError, PlanningError
from pipeline.model.types import Phases, RPhiBand
from pipeline.planner.config import PlannerConfig
from pipeline.planner.decision import HampDecision, MovementRatios
from pipeline.planner.request import TaskInputs, check_sample_count
from pipeline.planner.trajectory import SampledMotion, joint_speed_ratio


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
    """The durations of one sampling of the plan (s).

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


@dataclass(frozen=True, slots=True)
class Retimed:
    """The sampling that respects the joint speed limits.

    ``stretch`` is the uniform time stretch it took (1 = Fitts' T), ``speed_ratio`` its
    largest |q̇| / q̇_max (≤ 1).
    """

    timing: Timing
    sampled: SampledMotion
    stretch: float
    speed_ratio: float


def retime(sample: Callable[[Timing, SampledMotion | None], SampledMotion],
           fitts_duration_s: float, rate_hz: float, phi: PhiRatios | None,
           max_stretch: float, config: PlannerConfig) -> Retimed:
    """Sample the plan at Fitts' T, and slow it down uniformly until the joints keep up.

    Why: T comes from the human (eq. 8) and the robot's joints have speed limits the human's
    do not; the paper's motion is defined up to its time scale, so every duration (T, T1,
    T_Φk) is stretched by the same factor, which keeps the profiles' shapes, the phase split
    and R_Φk. Each attempt rounds T to whole samples (at least 2), samples, and measures the
    joints' speed ratio r; r > 1 multiplies the stretch by r·``config.retime_overshoot``.

    Parameters
    ----------
    sample
        Samples the plan for a timing; its second argument is the previous attempt (None
        at first), which a strategy may start from.
    fitts_duration_s, rate_hz
        Fitts' T (s) and the sample rate (Hz).
    phi
        R_Φ1, R_Φ2 of the Φ window, or None (no Φ timing).
    max_stretch
        Largest stretch accepted.
    config
        ``retime_attempts`` and ``retime_overshoot``.

    Raises
    ------
    PlanningError
        The stretch needed exceeds ``max_stretch``, the joints are still too fast after
        ``config.retime_attempts`` samplings, or a sampling would have more than
        :data:`~pipeline.planner.request.MAX_SAMPLES` samples
        (:func:`~pipeline.planner.request.check_sample_count`).
    """
    stretch = 1.0
    previous: SampledMotion | None = None
    for _ in range(config.retime_attempts):
        check_sample_count(fitts_duration_s * stretch, rate_hz)
        duration_s = max(round(fitts_duration_s * stretch * rate_hz), 2) / rate_hz
        timing = allocate(duration_s, phi)
        previous = sample(timing, previous)
        speed_ratio = joint_speed_ratio(previous.joints.q_rad, 1.0 / rate_hz)
        if speed_ratio <= 1.0:
            return Retimed(timing, previous, stretch, speed_ratio)
        stretch *= speed_ratio * config.retime_overshoot
        if stretch > max_stretch:
            raise PlanningError(f"the duration needs a {stretch:.1f}× time stretch to respect "
                                f"the joint speed limits (more than {max_stretch}×)")
    raise PlanningError("joint speed limits still exceeded after re-timing")
