"""What one call of the planner works from: the task's model numbers and the request.

:func:`task_inputs` reads a task of a :class:`~pipeline.model.Model` once and refuses one
the planner cannot use; :class:`PlanRequest` carries it with the poses, the rate, the seed
and the constants to every step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.errors import ModelError
from pipeline.model.types import Model, Phases, SwivelModel
from pipeline.planner.config import PlannerConfig

FloatArray = NDArray[np.float64]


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
    assert ranges.p_M_m is not None and swivel.arm_length_m is not None
    return TaskInputs(task=task, fitts_a_s=float(fitts.a), fitts_b_s_per_bit=float(fitts.b),
                      fitts_w_m=float(fitts.W_m), phi_M_rad=float(ranges.phi_M_rad),
                      p_M_m=float(ranges.p_M_m), arm_length_m=float(swivel.arm_length_m),
                      swivel_model=swivel, phases=entry.phases)


def min_segment_s(model: Model, default_s: float) -> float:
    """The analysis' ``[primitives] min_segment_s`` (s) from the provenance's config.

    The provenance stores the analysis config as a free-form object; ``default_s`` when it
    does not give the value.
    """
    primitives = model.provenance.config.get("primitives", {})
    return float(primitives.get("min_segment_s", default_s))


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

    @property
    def a_human_m(self) -> float:
        """Fitts' A (m): the hand path in human-equivalent metres."""
        return self.delta_p_m * self.scale
