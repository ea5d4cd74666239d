"""KUKA LBR iiwa 14 R820 planner: kinematics, arm-angle IK, human-like planner, MTPE."""
