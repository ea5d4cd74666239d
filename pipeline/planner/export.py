"""Writing a planned motion: trajectory CSV or ROS 2 YAML, JSON sidecar, and a robot-arm BVH.

CSV columns: ``t_s, q1 … q7`` (rad), ``phi_rad``, ``p_x, p_y, p_z`` (flange, base
frame, m), ``o_w, o_x, o_y, o_z`` (flange orientation), ``phase``, ``primitive``.

ROS 2 YAML: one ``trajectory_msgs/msg/JointTrajectory``-shaped mapping (no header) with
``joint_names`` (:data:`JOINT_NAMES`) and ``points``, one per CSV row: ``positions`` (rad),
``velocities`` (rad/s), ``accelerations`` (rad/s²) and ``time_from_start: {sec, nanosec}``
(integers, ``nanosec`` in [0, 10⁹), ``t_s`` rounded to the nearest nanosecond). The planner
keeps no joint velocities, so both are finite differences of the sampled positions
(:func:`joint_derivatives`): a central difference is the mean of two consecutive-sample
differences and an end one is one of them, so the velocities keep the plan's
``velocity_margin`` × the speed limits, and the second differences its acceleration limits
(docs/method.md §Planner, "Safety").

BVH (docs/architecture.md "Robot BVH"): Z-up, metres, the plan's rate; ``RobotBase`` (6
channels, static) → ``RobotShoulder`` (S) → ``RobotElbow`` (E) → ``RobotWrist`` (W) → End
Site (the flange, 0 0 0.126 in the wrist frame). Each joint's frame is a DH frame whose z axis
runs along the next bone: the shoulder's is DH frame 2 (upper arm), the elbow's DH frame 4
(forearm) and the wrist's the flange frame 7, so the wrist's world rotation is the flange
orientation. Rotations are written as intrinsic ``Zrotation Xrotation Yrotation`` degrees.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml
from scipy.spatial.transform import Rotation

from pipeline.io.bvh import JOINT_CHANNELS, ROOT_CHANNELS, make_skeleton, write_bvh
from pipeline.io.files import write_atomic
from pipeline.planner.kinematics import D_BS_M, D_EW_M, D_SE_M, D_WF_M, link_frames
from pipeline.planner.plan import PlannedMotion

#: Column names of the trajectory CSV, in order.
CSV_COLUMNS = ("t_s", *(f"q{i}" for i in range(1, 8)), "phi_rad", "p_x", "p_y", "p_z",
               "o_w", "o_x", "o_y", "o_z", "phase", "primitive")

#: Joint names of the YAML, A1…A7 in order: those of the KUKA iiwa URDF the kinematics tests
#: load (pybullet's ``kuka_iiwa/model.urdf``; the project names the joints nowhere else).
JOINT_NAMES = tuple(f"lbr_iiwa_joint_{i}" for i in range(1, 8))

#: The ``--format`` choices of ``hamp plan``.
FORMATS = ("csv", "ros2-yaml")

#: The robot arm's BVH skeleton (metres): base, S, E, W and the flange as the wrist's End Site.
ROBOT_SKELETON = make_skeleton(
    [("RobotBase", -1, (0.0, 0.0, 0.0), ROOT_CHANNELS),
     ("RobotShoulder", 0, (0.0, 0.0, D_BS_M), JOINT_CHANNELS),
     ("RobotElbow", 1, (0.0, 0.0, D_SE_M), JOINT_CHANNELS),
     ("RobotWrist", 2, (0.0, 0.0, D_EW_M), JOINT_CHANNELS)],
    {3: (0.0, 0.0, D_WF_M)})


def trajectory_frame(motion: PlannedMotion) -> pd.DataFrame:
    """The trajectory as a DataFrame with :data:`CSV_COLUMNS`."""
    data = np.column_stack([motion.t_s, motion.q_rad, motion.phi_rad, motion.p_m,
                            motion.o_wxyz])
    frame = pd.DataFrame(data, columns=list(CSV_COLUMNS[:-2]))
    frame["phase"] = motion.phase.astype(int)
    frame["primitive"] = motion.primitive.astype(str)
    return frame


def sidecar_path(csv_path: str | Path) -> Path:
    """``FILE.json`` beside ``FILE.csv`` (or ``FILE.yaml``)."""
    return Path(csv_path).with_suffix(".json")


def write_trajectory(motion: PlannedMotion, csv_path: str | Path) -> Path:
    """Write the CSV and its JSON sidecar atomically; returns the sidecar's path."""
    csv_path = Path(csv_path)
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    text = trajectory_frame(motion).to_csv(index=False, float_format="%.10g",
                                           lineterminator="\n")
    write_atomic(csv_path, text)
    return _write_sidecar(motion, csv_path)


def joint_derivatives(t_s: np.ndarray, q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint velocities (rad/s) and accelerations (rad/s²) by finite differences, (N, 7) each.

    Velocities: central differences inside, ``(q[i+1] − q[i−1]) / (t[i+1] − t[i−1])`` on a
    uniform grid (:func:`numpy.gradient`, second order also on an uneven one), one-sided
    first-order differences at the two ends; on a uniform grid each is a mean of the
    consecutive-sample differences the planner bounds
    (:func:`pipeline.planner.trajectory.finite_difference_ratios`). Accelerations: the
    three-point second difference inside, ``(q[i+1] − 2 q[i] + q[i−1]) / Δt²`` (its
    uneven-grid form), and at each end the value of its neighbour, i.e. the one-sided second
    difference of the first (last) three samples. Both are exact for positions quadratic in
    time except the end velocities, which are off by ``a·Δt`` (``a`` the acceleration).
    Fewer than 3 samples: zero accelerations (and zero velocities for one sample).
    """
    t = np.asarray(t_s, dtype=float)
    q = np.asarray(q_rad, dtype=float)
    vel, acc = np.zeros_like(q), np.zeros_like(q)
    if q.shape[0] >= 2:
        vel = np.gradient(q, t, axis=0)
    if q.shape[0] >= 3:
        h0, h1 = np.diff(t)[:-1, None], np.diff(t)[1:, None]
        acc[1:-1] = 2.0 * (h0 * q[2:] - (h0 + h1) * q[1:-1] + h1 * q[:-2]) / (h0 * h1 * (h0 + h1))
        acc[0], acc[-1] = acc[1], acc[-2]
    return vel, acc


def time_from_start(t_s: float) -> dict[str, int]:
    """``builtin_interfaces/Duration`` of a time (s ≥ 0): whole ``sec`` and ``nanosec`` in [0, 1e9).

    The time is rounded to the nearest nanosecond first, so ``sec + nanosec·1e-9`` is within
    0.5 ns of ``t_s`` (plus the float's own rounding).
    """
    sec, nanosec = divmod(round(float(t_s) * 1e9), 1_000_000_000)
    return {"sec": int(sec), "nanosec": int(nanosec)}


def joint_trajectory(motion: PlannedMotion) -> dict[str, Any]:
    """The motion as a ``JointTrajectory``-shaped mapping (see the module docstring)."""
    vel, acc = joint_derivatives(motion.t_s, motion.q_rad)
    points = [{"positions": [float(v) for v in q], "velocities": [float(v) for v in qd],
               "accelerations": [float(v) for v in qdd], "time_from_start": time_from_start(t)}
              for t, q, qd, qdd in zip(motion.t_s, motion.q_rad, vel, acc, strict=True)]
    return {"joint_names": list(JOINT_NAMES), "points": points}


def write_joint_trajectory_yaml(motion: PlannedMotion, yaml_path: str | Path) -> Path:
    """Write the ROS 2 YAML and its JSON sidecar atomically; returns the sidecar's path."""
    yaml_path = Path(yaml_path)
    text = yaml.safe_dump(joint_trajectory(motion), sort_keys=False, default_flow_style=None)
    write_atomic(yaml_path, text)
    return _write_sidecar(motion, yaml_path)


def _write_sidecar(motion: PlannedMotion, out_path: Path) -> Path:
    side = sidecar_path(out_path)
    write_atomic(side, json.dumps(motion.info, indent=2, sort_keys=True,
                                  ensure_ascii=False) + "\n")
    return side


def robot_bvh_motion(q_rad: np.ndarray) -> np.ndarray:
    """BVH channel values (N, 15) of joint vectors (N, 7): static root, then 3 ZXY each."""
    frames = link_frames(np.atleast_2d(q_rad))
    r02, r04, r07 = frames[:, 1, :3, :3], frames[:, 3, :3, :3], frames[:, 6, :3, :3]
    local = [r02, np.swapaxes(r02, 1, 2) @ r04, np.swapaxes(r04, 1, 2) @ r07]
    euler = [np.unwrap(Rotation.from_matrix(m).as_euler("ZXY", degrees=True), period=360.0,
                       axis=0) for m in local]
    root = np.zeros((frames.shape[0], 6))
    return np.concatenate([root, *euler], axis=1)


def write_robot_bvh(motion: PlannedMotion, path: str | Path) -> None:
    """Write the motion as a BVH of the robot arm (``hamp-robot`` skeleton profile)."""
    rate = float(motion.info.get("rate_hz", 1.0 / float(np.diff(motion.t_s[:2])[0])))
    write_bvh(path, ROBOT_SKELETON, 1.0 / rate, robot_bvh_motion(motion.q_rad))
