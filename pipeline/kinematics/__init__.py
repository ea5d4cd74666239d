"""Arm kinematics shared by the pipeline, the generator and the planner (NumPy, vectorised)."""

from pipeline.kinematics.swivel import swivel_angle, up_vector

__all__ = ["swivel_angle", "up_vector"]
