"""How the arm angle is chosen along the path: the one interface the planner's core calls.

The core (:mod:`pipeline.planner.plan`) runs the same steps for every method — static
postures, R_d, durations, the stretch on the continuous path, sampling, checks, sidecar —
and asks an :class:`ArmAngleStrategy` for the parts that differ: which static postures to plan from
(:meth:`~ArmAngleStrategy.select`), whether and how Φ is timed
(:meth:`~ArmAngleStrategy.allocate`), the continuous joint path along the flange path
(:meth:`~ArmAngleStrategy.joint_path`) and the primitive labels
(:meth:`~ArmAngleStrategy.labels`).
Implementations: :class:`pipeline.planner.hmp.HmpStrategy` (paper §5) and
:class:`pipeline.planner.mtpe.MtpeStrategy` (the baseline of §6).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from pipeline.planner.decision import HampDecision, MovementRatios
    from pipeline.planner.motion import Attempt
    from pipeline.planner.posture import StaticPostures
    from pipeline.planner.request import PlanRequest
    from pipeline.planner.timing import PhiRatios, Timing
    from pipeline.planner.trajectory import FlangePath, JointPath

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class PhiPlan:
    """The Fig. 8 decision and the R_Φ ratios (eq. 9–10) that time Φ's window."""

    decision: HampDecision
    ratios: PhiRatios


@dataclass(frozen=True, slots=True)
class Selection:
    """What a strategy's selection keeps.

    The attempt, the static postures it was planned from (None: none), and the
    better-ranked global configurations that failed, with the reason.
    """

    attempt: Attempt
    postures: StaticPostures | None
    rejected: tuple[str, ...]


#: Plans one attempt from a choice of static postures (None: without static postures).
PlanFn = Callable[["StaticPostures | None"], "Attempt"]


class ArmAngleStrategy(Protocol):
    """What the planner's core needs from a method of choosing the arm angle ψ."""

    @property
    def max_stretch(self) -> float:
        """Largest uniform time stretch accepted before the plan is refused."""
        ...

    def select(self, candidates: Sequence[StaticPostures], plan: PlanFn) -> Selection:
        """Plan from the static-posture candidates (best first) and keep one attempt.

        Raises
        ------
        PlanningError
            When no candidate gives a plan.
        """
        ...

    def allocate(self, req: PlanRequest, postures: StaticPostures | None,
                 ratios: MovementRatios, fitts_duration_s: float) -> PhiPlan | None:
        """The HAMP decision and R_Φ ratios, or None when Φ is not timed."""
        ...

    def joint_path(self, req: PlanRequest, postures: StaticPostures | None, timing: Timing,
                   path: FlangePath) -> JointPath:
        """The continuous joint path along the flange path on the progress grid.

        ``timing`` is the plan's at Fitts' T and ``path`` the flange path at the progress grid
        times τ_k·T; the returned path's ψ(τ) does not depend on T.

        Raises
        ------
        PlanningError
            No feasible arm angle along the path.
        """
        ...

    def labels(self, req: PlanRequest, postures: StaticPostures | None, timing: Timing,
               t_s: FloatArray, phi_rad: FloatArray, o_changes: bool) -> NDArray[np.str_]:
        """Primitive type of each sample (active elements in the order Φ, P, O)."""
        ...
