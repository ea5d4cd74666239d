"""What one call of the planner works from: the task's model numbers and the request.

:func:`task_inputs` reads a task of a :class:`~pipeline.model.Model` once and refuses one
the planner cannot use; :class:`PlanRequest` carries it with the poses, the rate, the seed
and the constants to every step.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.domain import laws
from pipeline.errors import ModelError, PlanningError
from pipeline.model.types import Model, Phases, SwivelModel
from pipeline.planner.config import PlannerConfig

FloatArray = NDArray[np.float64]

#: Sample rates (Hz) the planner accepts: 1 Hz (a sample per second) to 1 kHz (the iiwa's
#: fastest control cycle); with :data:`MAX_SAMPLES` this bounds a plan's arrays.
RATE_RANGE_HZ = (1.0, 1000.0)

#: Seeds of the R_Φ draws are in [0, SEED_LIMIT) (one 32-bit word).
SEED_LIMIT = 2**32

#: The analysis' ``[primitives] min_segment_s`` range (s), as its config allows it.
MIN_SEGMENT_RANGE_S = (0.0, 10.0)

#: Most samples a plan may have (rate × duration + 1): 100,000 is 100 s at 1 kHz or 14 min at
#: 120 Hz, far beyond a reach (an MTPE plan stretched 12× at 1 kHz has ~36,000), and bounds
#: the memory of the per-sample arrays whatever the model's Fitts coefficients and the rate
#: (measured: 0.55 GB for MTPE, 0.35 GB for HMP at 99,000 samples).
MAX_SAMPLES = 100_000


def check_sample_count(duration_s: float, rate_hz: float) -> None:
    """Refuse a sampling of ``duration_s`` (s) at ``rate_hz`` (Hz) beyond :data:`MAX_SAMPLES`.

    Raises
    ------
    PlanningError
        Naming the duration, the rate and the limit, before anything is allocated.
    """
    n_samples = duration_s * rate_hz + 1
    if not n_samples <= MAX_SAMPLES:
        raise PlanningError(f"the plan would have {n_samples:.0f} samples ({duration_s:.3g} s "
                            f"at {rate_hz:g} Hz), more than {MAX_SAMPLES}: lower the rate "
                            "or check the model's Fitts coefficients")


@dataclass(frozen=True, slots=True)
class TaskInputs:
    """The model numbers of one task the planner needs, each present.

    Attributes
    ----------
    task
        ``"pickup"`` or ``"delivery"``.
    fitts_a_s, fitts_b_s_per_bit, fitts_w_m
        Fitts' law (eq. 8): intercept (s), slope (s/bit), target width W (m).
    phi_M_rad, p_M_m
        The ranges Φ_M (rad) and P_M (m) of R_d (eq. 7).
    arm_length_m
        The human arm length L_h the swivel model and the distances are scaled by.
    swivel_model
        The static human-like posture model
        (:func:`~pipeline.planner.posture.human_like_swivel_rad`).
    phases
        HAMP statistics and R_Φ bands of the whole movement and its two phases (Fig. 8).
    """

    task: str
    fitts_a_s: float
    fitts_b_s_per_bit: float
    fitts_w_m: float
    phi_M_rad: float
    p_M_m: float
    arm_length_m: float
    swivel_model: SwivelModel
    phases: Phases


def task_inputs(model: Model, task: str) -> TaskInputs:
    """The planner's inputs of ``task``; :class:`ModelError` if absent, unusable or incomplete."""
    if task not in model.tasks:
        raise ModelError(f"the model has no data for task {task!r} (it has "
                         f"{', '.join(sorted(model.tasks)) or 'none'})")
    entry = model.tasks[task]
    if entry.status == "insufficient_data":
        raise ModelError(f"the model marks task {task!r} insufficient_data: "
                         f"{'; '.join(entry.reasons or ()) or 'no reason given'}")
    fitts, ranges, swivel = entry.fitts, entry.ranges, entry.swivel_model
    values = {"fitts.a": fitts.a, "fitts.b": fitts.b, "ranges.phi_M_rad": ranges.phi_M_rad,
              "ranges.p_M_m": ranges.p_M_m, "swivel_model.arm_length_m": swivel.arm_length_m,
              "swivel_model.intercept_rad": swivel.intercept_rad}
    missing = [name for name, value in values.items() if value is None]
    if missing:
        raise ModelError(f"task {task!r}: the model lacks {', '.join(missing)}")
    assert fitts.a is not None and fitts.b is not None and ranges.phi_M_rad is not None
    if not fitts.b > 0:
        raise ModelError(f"task {task!r}: fitts.b must be positive to plan (a longer reach "
                         f"takes longer, eq. 8), got {fitts.b}")
    assert ranges.p_M_m is not None and swivel.arm_length_m is not None
    return TaskInputs(task=task, fitts_a_s=float(fitts.a), fitts_b_s_per_bit=float(fitts.b),
                      fitts_w_m=float(fitts.W_m), phi_M_rad=float(ranges.phi_M_rad),
                      p_M_m=float(ranges.p_M_m), arm_length_m=float(swivel.arm_length_m),
                      swivel_model=swivel, phases=entry.phases)


def min_segment_s(model: Model, default_s: float) -> float:
    """The analysis' ``[primitives] min_segment_s`` (s) from the provenance's config.

    The provenance stores the analysis config as a free-form object; ``default_s`` when it
    does not give the value.

    Raises
    ------
    ModelError
        A value that is not a number in the analysis config's range [0, 10] s.
    """
    primitives = model.provenance.config.get("primitives", {})
    value = primitives.get("min_segment_s", default_s) if isinstance(primitives, Mapping) \
        else default_s
    lo, hi = MIN_SEGMENT_RANGE_S
    if (not isinstance(value, int | float) or isinstance(value, bool)
            or not lo <= value <= hi):
        raise ModelError(f"provenance.config.primitives.min_segment_s must be a number in "
                         f"[{lo:g}, {hi:g}] s, got {value!r}")
    return float(value)


def check_rate_and_seed(rate_hz: float, seed: int, rate_name: str = "rate_hz",
                        seed_name: str = "seed") -> None:
    """Refuse a sample rate outside :data:`RATE_RANGE_HZ` or a seed outside [0, 2³²).

    ``rate_name`` and ``seed_name`` are what the message calls them (``--rate``, ``--seed``
    on the command line).

    Raises
    ------
    PlanningError
        Naming the value and the allowed range.
    """
    lo, hi = RATE_RANGE_HZ
    if (isinstance(rate_hz, bool) or not isinstance(rate_hz, int | float)
            or not math.isfinite(rate_hz) or not lo <= rate_hz <= hi):
        raise PlanningError(f"{rate_name} must be a finite number of samples per second in "
                            f"[{lo:g}, {hi:g}] Hz, got {rate_hz!r}")
    if (isinstance(seed, bool) or not isinstance(seed, int | np.integer)
            or not 0 <= seed < SEED_LIMIT):
        raise PlanningError(f"{seed_name} must be an integer in [0, 2**32 - 1], got {seed!r}")


@dataclass(frozen=True, slots=True)
class PlanRequest:
    """One planning request, checked: model inputs, poses, rate, seed and constants.

    Attributes
    ----------
    inputs
        The task's model numbers.
    method
        The arm-angle strategy's name (``"hmp"`` or ``"mtpe"``).
    rate_hz, seed
        Sample rate (Hz) and the seed of the R_Φ draws (eq. 9–10).
    p0, pf, o0, of
        Start and target flange positions (m) and unit quaternions w, x, y, z (``of`` on
        ``o0``'s hemisphere).
    scale
        k = L_h / L_r: robot distances times k are the human-equivalent distances.
    delta_p_m
        |pf − p0| (m, robot).
    phi_wanted_rad
        Human-like static Φ (rad) at start, phase boundary and target (start: the start
        joints' own Φ when they are given).
    min_segment_s
        The analysis' shortest segment (s).
    margin_rad
        Arm-angle margin kept inside the feasible set (0 when the start joints are given).
    config
        The planner's constants.
    """

    inputs: TaskInputs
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
    margin_rad: float
    config: PlannerConfig

    def __post_init__(self) -> None:
        """Check the rate, the seed and the samples of Fitts' duration at the rate.

        The duration is T of eq. 8 before any re-timing (the re-timing checks its own
        samplings); a T that is not positive is refused later, by the timing step.
        """
        check_rate_and_seed(self.rate_hz, self.seed)
        duration_s = float(laws.fitts_duration(
            self.inputs.fitts_a_s, self.inputs.fitts_b_s_per_bit, self.a_human_m,
            self.inputs.fitts_w_m))
        if duration_s > 0:
            check_sample_count(duration_s, self.rate_hz)

    @property
    def a_human_m(self) -> float:
        """Fitts' A (m): the hand path in human-equivalent metres."""
        return self.delta_p_m * self.scale
