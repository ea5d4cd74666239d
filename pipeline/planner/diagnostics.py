"""The plan's diagnostics: typed, and serialised to the JSON sidecar (``PlannedMotion.info``).

:class:`PlanDiagnostics` holds what one plan decided and measured; :class:`StaticReport`
how far its static postures are from the human-like ones. :meth:`PlanDiagnostics.to_info`
gives the sidecar's keys (docs/architecture.md), each with the JSON value it always had.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pipeline.planner.decision import HampDecision, MovementRatios
from pipeline.planner.timing import PhiRatios, Timing


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


@dataclass(frozen=True, slots=True)
class StaticReport:
    """Sidecar fields saying how far the plan's static postures are from the human-like ones.

    Per pose (start, phase boundary, target): ``phi_least_error_rad`` = the least |static Φ
    − human-like Φ| any GC allows there (None when no GC reaches the poses);
    ``phi_human_like_feasible`` = whether the human-like Φ itself is held (within the
    margin); ``phi_static_error_rad`` = static Φ − human-like Φ of the plan's GC;
    ``phi_limited_by`` = for a moved posture, the joint that sits at its limit there
    (``"q2"``...). ``global_configuration_rank`` = the GC's place among the GCs ordered by
    the move at start and target (0 = the least); ``global_configurations_rejected`` = the
    better-ranked GCs whose plan failed, with the reason. The last three are None when the
    plan has no static postures.
    """

    phi_least_error_rad: tuple[float | None, ...]
    phi_human_like_feasible: tuple[bool, ...]
    global_configurations_rejected: tuple[str, ...]
    phi_static_error_rad: tuple[float, ...] | None = None
    phi_limited_by: tuple[str | None, ...] | None = None
    global_configuration_rank: int | None = None

    def to_info(self) -> dict[str, Any]:
        """The sidecar's static-posture keys."""
        return {
            "phi_least_error_rad": list(self.phi_least_error_rad),
            "phi_human_like_feasible": list(self.phi_human_like_feasible),
            "global_configurations_rejected": list(self.global_configurations_rejected),
            "phi_static_error_rad": None if self.phi_static_error_rad is None
            else list(self.phi_static_error_rad),
            "phi_limited_by": None if self.phi_limited_by is None else list(self.phi_limited_by),
            "global_configuration_rank": self.global_configuration_rank,
        }


@dataclass(frozen=True, slots=True)
class PlanDiagnostics:
    """What one plan decided and measured (the JSON sidecar, :meth:`to_info`).

    Attributes
    ----------
    method, task, seed, rate_hz
        The request.
    timing
        T, T1 and the Φ window of the sampling kept (s).
    fitts_duration_s
        Fitts' T (s, eq. 8) before any stretch.
    hamps
        The HAMPs of the planned motion as the analysis labels them: whole, phase 1,
        phase 2 (they can differ from the decision where an element has nothing to do,
        e.g. O when the orientation does not change).
    decision
        The Fig. 8 decision, None for a strategy that does not decide HAMPs (MTPE).
    ratios
        R_d, R_d1, R_d2 (eq. 7) of the static postures (NaN without them).
    phi
        R_Φ1, R_Φ2 (eq. 9–10), None for a strategy that does not time Φ.
    stretch_factor, max_joint_speed_ratio
        The uniform time stretch and the largest |q̇| / q̇_max of the plan.
    phi_start_rad, phi_target_rad
        The robot's Φ at the first and last sample.
    phi_human_like_rad, phi_static_rad
        Human-like and static Φ at start, phase boundary and target (NaN: none).
    phi_projected_max_rad
        Largest move of the wanted arm angle into the feasible set along the path.
    A_human_m, human_scale
        Fitts' A (m, human-equivalent) and k = L_h / L_r.
    global_configuration
        The plan's GC.
    start, target
        The flange poses X, Y, Z, QW, QX, QY, QZ.
    static
        The static-posture report, attached once the plan is chosen.
    """

    method: str
    task: str
    seed: int
    rate_hz: float
    timing: Timing
    fitts_duration_s: float
    hamps: tuple[str, str, str]
    decision: HampDecision | None
    ratios: MovementRatios
    phi: PhiRatios | None
    stretch_factor: float
    max_joint_speed_ratio: float
    phi_start_rad: float
    phi_target_rad: float
    phi_human_like_rad: tuple[float, ...]
    phi_static_rad: tuple[float, float, float]
    phi_projected_max_rad: float
    A_human_m: float
    human_scale: float
    global_configuration: tuple[int, int, int]
    start: tuple[float, ...]
    target: tuple[float, ...]
    static: StaticReport | None = None

    def to_info(self) -> dict[str, Any]:
        """The JSON sidecar: every key ``hamp plan`` writes, in its order."""
        timing, phi, decision = self.timing, self.phi, self.decision
        info: dict[str, Any] = {
            "method": self.method, "task": self.task, "seed": self.seed,
            "rate_hz": self.rate_hz, "duration_s": timing.duration_s,
            "fitts_duration_s": self.fitts_duration_s, "T1_s": timing.t1_s,
            "T2_s": timing.t2_s,
            # hamp_*: the HAMPs of the planned motion as the analysis labels them;
            # decided_*: the Fig. 8 decision
            "hamp_whole": self.hamps[0], "hamp_1": self.hamps[1], "hamp_2": self.hamps[2],
            "decided_hamp_whole": decision.whole if decision else None,
            "decided_hamp_1": decision.phase_1 if decision else None,
            "decided_hamp_2": decision.phase_2 if decision else None,
            "r_d": _finite_or_none(self.ratios.r_d), "r_d1": _finite_or_none(self.ratios.r_d1),
            "r_d2": _finite_or_none(self.ratios.r_d2),
            "r_phi1": phi.r_phi1 if phi else None, "r_phi2": phi.r_phi2 if phi else None,
            "T_phi1_s": phi.r_phi1 * timing.t1_s if phi else None,
            "T_phi2_s": phi.r_phi2 * timing.t2_s if phi else None,
            "phi_onset_s": timing.phi_onset_s, "phi_duration_s": timing.phi_duration_s,
            "stretch_factor": self.stretch_factor,
            "max_joint_speed_ratio": self.max_joint_speed_ratio,
            "phi_start_rad": self.phi_start_rad, "phi_target_rad": self.phi_target_rad,
            "phi_human_like_rad": list(self.phi_human_like_rad),
            "phi_static_rad": [_finite_or_none(x) for x in self.phi_static_rad],
            "phi_projected_max_rad": self.phi_projected_max_rad,
            "A_human_m": self.A_human_m, "human_scale": self.human_scale,
            "global_configuration": list(self.global_configuration),
            "start": list(self.start), "target": list(self.target),
        }
        if self.static is not None:
            info.update(self.static.to_info())
        return info
