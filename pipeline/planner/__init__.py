"""KUKA LBR iiwa 14 R820 planner: kinematics, arm-angle IK, human-like planner, MTPE.

Reads only the model file. Public API (docs/architecture.md "Planner API"):
:func:`plan_motion` → :class:`PlannedMotion`, and :func:`pipeline.planner.kinematics.arm_points`.

The steps of paper Fig. 7, one module each: :mod:`.posture` (static human-like postures),
:mod:`.decision` (R_d, eq. 7, and the HAMP decision, Fig. 8), :mod:`.timing` (durations,
eq. 8–10, and the re-timing), :mod:`.hmp` / :mod:`.mtpe` (the arm angle along the path,
two :class:`~pipeline.planner.strategy.ArmAngleStrategy`), :mod:`.plan` (the core that
runs them) and :mod:`.diagnostics` (the JSON sidecar).
"""

from pipeline.planner.kinematics import arm_points
from pipeline.planner.plan import PlannedMotion, plan_motion

__all__ = ["PlannedMotion", "arm_points", "plan_motion"]
