"""KUKA LBR iiwa 14 R820 planner: kinematics, arm-angle IK, human-like planner, MTPE.

Reads only the model file (SPEC §5–6). Public API (docs/architecture.md "Planner API"):
:func:`plan_motion` → :class:`PlannedMotion`, and :func:`pipeline.planner.kinematics.arm_points`.
"""

from pipeline.planner.kinematics import arm_points
from pipeline.planner.plan import PlannedMotion, plan_motion

__all__ = ["PlannedMotion", "arm_points", "plan_motion"]
