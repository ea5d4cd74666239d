"""The sampled flange path (eq. 11–13) and the joint trajectory solved along it.

Also the joint-space checks every plan passes: the speed ratio and the continuity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.domain.profiles import minimum_jerk_position, orientation_profile
from pipeline.errors import PlanningError
from pipeline.planner.kinematics import QD_LIMIT_RADPS
from pipeline.planner.poses import pose_matrices

FloatArray = NDArray[np.float64]


def sample_times(duration_s: float, rate_hz: float) -> FloatArray:
    """Sample times 0, 1/rate, … (s) of a movement of ``duration_s`` (a whole number of samples)."""
    n = round(duration_s * rate_hz)
    return np.arange(n + 1) / rate_hz


@dataclass(frozen=True, slots=True)
class FlangePath:
    """The flange path sampled at the rate: P by minimum jerk (eq. 13), O by the cosine bell.

    Attributes
    ----------
    duration_s
        T (s); ``t_s[-1]``.
    t_s
        Sample times (s), shape (N,).
    p_m, o_wxyz
        Flange positions (m, base frame) (N, 3) and unit quaternions w, x, y, z (N, 4).
    poses
        The same as homogeneous poses (N, 4, 4).
    """

    duration_s: float
    t_s: FloatArray
    p_m: FloatArray
    o_wxyz: FloatArray
    poses: FloatArray


def sample_flange_path(duration_s: float, rate_hz: float, p0: FloatArray, pf: FloatArray,
                       o0: FloatArray, of: FloatArray) -> FlangePath:
    """:class:`FlangePath` from ``p0, o0`` to ``pf, of`` in ``duration_s`` at ``rate_hz``."""
    t_s = sample_times(duration_s, rate_hz)
    p_path = minimum_jerk_position(t_s, p0, pf, duration_s)
    o_path = orientation_profile(t_s, o0, of, duration_s)
    return FlangePath(duration_s, t_s, p_path, o_path, pose_matrices(p_path, o_path))


@dataclass(frozen=True, slots=True)
class JointSolution:
    """Joints along a flange path, as an arm-angle strategy solved them.

    Attributes
    ----------
    q_rad
        Joint angles q1…q7 (rad), shape (N, 7).
    gc
        The global configuration (sign q2, sign q4, sign q6) they stay in.
    projected_rad
        Largest move of the wanted arm angle into the feasible set (rad; 0 when the wanted
        one was followed exactly, and for a strategy without a wanted one).
    """

    q_rad: FloatArray
    gc: tuple[int, int, int]
    projected_rad: float = 0.0


@dataclass(frozen=True, slots=True)
class SampledMotion:
    """One sampling of a plan: the flange path and the joints solved along it."""

    path: FlangePath
    joints: JointSolution


def joint_speed_ratio(q_rad: FloatArray, dt_s: float) -> float:
    """Largest |q̇| / q̇_max over samples and joints (> 1: a joint exceeds its speed limit)."""
    return float(np.max(np.abs(np.gradient(q_rad, dt_s, axis=0)) / QD_LIMIT_RADPS))


def check_continuous(q_rad: FloatArray, gc: tuple[int, int, int], max_step_rad: float) -> None:
    """:class:`PlanningError` when a joint steps by more than ``max_step_rad`` between samples."""
    step = np.abs(np.diff(q_rad, axis=0))
    if step.size and float(step.max()) > max_step_rad:
        i, j = np.unravel_index(np.argmax(step), step.shape)
        raise PlanningError(f"GC {gc}: joint {j + 1} jumps by {np.rad2deg(step[i, j]):.1f}° "
                            f"between samples {i} and {i + 1} (a singularity on the path)")
