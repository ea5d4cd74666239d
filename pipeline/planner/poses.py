"""Flange poses of a planning request: parsing, homogeneous matrices, reachability.

A pose is ``X, Y, Z[, QW, QX, QY, QZ]`` in the robot base frame (m; unit quaternion w, x,
y, z), or a start joint vector whose flange pose is computed (docs/method.md §Planner).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pipeline.errors import PlanningError
from pipeline.kinematics.rotations import quaternion_from_matrix
from pipeline.planner.ik import elbow_joint_rad, shoulder_wrist
from pipeline.planner.kinematics import Q_LIMIT_RAD, forward_kinematics

FloatArray = NDArray[np.float64]

#: Default flange orientation when a pose gives none: the flange rotated 135° about base y
#: from pointing up, i.e. its z axis forward and down at 45° (x, z) = (1, −1)/√2: a hand
#: reaching forward over a table, away from the wrist singularity (q6 = 0) of a flange in
#: line with a horizontal forearm.
DEFAULT_ORIENTATION_WXYZ = (float(np.cos(3 * np.pi / 8)), 0.0, float(np.sin(3 * np.pi / 8)),
                            0.0)


#: Largest |X|, |Y|, |Z| (m) of a pose: ten times the iiwa's reach, so that a typo is told
#: apart from an unreachable pose without overflowing the arithmetic.
MAX_POSITION_M = 10.0


def parse_pose(values: Sequence[float], name: str) -> tuple[FloatArray, FloatArray]:
    """Position (3,) and unit quaternion w, x, y, z (4,) of ``X,Y,Z[,QW,QX,QY,QZ]``.

    Raises
    ------
    PlanningError
        Not 3 or 7 values, a value not finite, a coordinate beyond ±:data:`MAX_POSITION_M`,
        or a quaternion of (nearly) zero length.
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size not in (3, 7) or not np.isfinite(v).all():
        raise PlanningError(f"{name}: expected X,Y,Z or X,Y,Z,QW,QX,QY,QZ (finite), got "
                            f"{v.size} values {v.tolist()}")
    if (np.abs(v[:3]) > MAX_POSITION_M).any():
        raise PlanningError(f"{name}: position {v[:3].tolist()} m is beyond ±{MAX_POSITION_M:g} "
                            "m of the robot base")
    quat = np.asarray(DEFAULT_ORIENTATION_WXYZ) if v.size == 3 else v[3:]
    scale = float(np.abs(quat).max())
    if scale > 1e150:  # components so large that the sum of squares would overflow
        quat = quat / scale
    norm = float(np.sqrt(quat.dot(quat)))  # np.linalg.norm's arithmetic
    if norm < 1e-9:
        raise PlanningError(f"{name}: orientation quaternion has zero length")
    return v[:3].copy(), np.asarray(quat / norm, dtype=np.float64)


def pose_matrices(p_m: FloatArray, o_wxyz: FloatArray) -> FloatArray:
    """Homogeneous flange poses (N, 4, 4) from positions (N, 3) and quaternions (N, 4)."""
    # np.linalg.norm's arithmetic, without its wrapper
    w, x, y, z = (o_wxyz / np.sqrt(np.add.reduce(o_wxyz * o_wxyz, axis=1, keepdims=True))).T
    t = np.zeros((p_m.shape[0], 4, 4))
    t[:, 0, 0], t[:, 0, 1], t[:, 0, 2] = (1 - 2 * (y * y + z * z), 2 * (x * y - w * z),
                                          2 * (x * z + w * y))
    t[:, 1, 0], t[:, 1, 1], t[:, 1, 2] = (2 * (x * y + w * z), 1 - 2 * (x * x + z * z),
                                          2 * (y * z - w * x))
    t[:, 2, 0], t[:, 2, 1], t[:, 2, 2] = (2 * (x * z - w * y), 2 * (y * z + w * x),
                                          1 - 2 * (x * x + y * y))
    t[:, :3, 3] = p_m
    t[:, 3, 3] = 1.0
    return t


def quaternion_wxyz_from_matrix(rotation: FloatArray) -> list[float]:
    """Unit quaternion w, x, y, z (w ≥ 0) of one rotation matrix (3, 3)."""
    quat = quaternion_from_matrix(rotation[None])[0]
    return [float(x) for x in (quat if quat[0] >= 0 else -quat)]


def check_reachable(pose: FloatArray, name: str) -> None:
    """:class:`PlanningError` naming ``name`` when the wrist of ``pose`` (1, 4, 4) is too far."""
    s, w = shoulder_wrist(pose)
    try:
        elbow_joint_rad(w - s, 1)
    except PlanningError as exc:
        raise PlanningError(f"{name} pose unreachable: {exc}") from None


def start_from_joints(start_joints_rad: ArrayLike) -> tuple[FloatArray, list[float]]:
    """A start joint vector (7,) checked against the limits, and its flange pose.

    Returns
    -------
    q_rad, pose
        The joints (rad) and the flange pose ``X, Y, Z, QW, QX, QY, QZ`` they reach.

    Raises
    ------
    PlanningError
        Not 7 finite angles, or a joint beyond its limit.
    """
    q = np.asarray(start_joints_rad, dtype=np.float64).reshape(-1)
    if q.size != 7 or not np.all(np.isfinite(q)):
        raise PlanningError(f"start joints: expected 7 finite angles, got {q.size}")
    if np.any(np.abs(q) > Q_LIMIT_RAD):
        j = int(np.argmax(np.abs(q) - Q_LIMIT_RAD))
        raise PlanningError(f"start joints: joint {j + 1} at "
                            f"{np.rad2deg(q[j]):.1f}° is beyond its limit")
    flange = forward_kinematics(q)
    return q, [*flange[:3, 3], *quaternion_wxyz_from_matrix(flange[:3, :3])]
