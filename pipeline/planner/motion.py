"""The planner's answer (:class:`PlannedMotion`) and one attempt at it (:class:`Attempt`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pipeline.planner.diagnostics import PlanDiagnostics

FloatArray = NDArray[np.float64]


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
        Swivel angle Φ of the robot triangle (method.md §Swivel angle, up = base z), shape (N,).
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
        (:meth:`pipeline.planner.diagnostics.PlanDiagnostics.to_info`).
    """

    t_s: FloatArray
    q_rad: FloatArray
    phi_rad: FloatArray
    p_m: FloatArray
    o_wxyz: FloatArray
    phase: NDArray[np.int_]
    primitive: NDArray[np.str_]
    info: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class Attempt:
    """One plan for one choice of static postures: the motion and its diagnostics.

    The motion's ``info`` is still empty: the sidecar is written once the plan is chosen.
    ``projected_rad`` is the largest move of the wanted arm angle into the feasible set on
    the continuous path's progress grid (rad; 0 = followed exactly), which the strategies
    compare (independent of the sample rate; the sidecar gives it at the samples).
    """

    motion: PlannedMotion
    diagnostics: PlanDiagnostics
    projected_rad: float = 0.0

