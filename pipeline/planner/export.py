"""Writing a planned motion: trajectory CSV, JSON sidecar, and a BVH of the robot arm.

CSV columns: ``t_s, q1 … q7`` (rad), ``phi_rad``, ``p_x, p_y, p_z`` (flange, base
frame, m), ``o_w, o_x, o_y, o_z`` (flange orientation), ``phase``, ``primitive``.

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

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from pipeline.io.bvh import JOINT_CHANNELS, ROOT_CHANNELS, make_skeleton, write_bvh
from pipeline.io.files import write_atomic
from pipeline.planner.kinematics import D_BS_M, D_EW_M, D_SE_M, D_WF_M, link_frames
from pipeline.planner.plan import PlannedMotion

#: Column names of the trajectory CSV, in order.
CSV_COLUMNS = ("t_s", *(f"q{i}" for i in range(1, 8)), "phi_rad", "p_x", "p_y", "p_z",
               "o_w", "o_x", "o_y", "o_z", "phase", "primitive")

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
    """``FILE.json`` beside ``FILE.csv``."""
    return Path(csv_path).with_suffix(".json")


def write_trajectory(motion: PlannedMotion, csv_path: str | Path) -> Path:
    """Write the CSV and its JSON sidecar atomically; returns the sidecar's path."""
    csv_path = Path(csv_path)
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    text = trajectory_frame(motion).to_csv(index=False, float_format="%.10g",
                                           lineterminator="\n")
    write_atomic(csv_path, text)
    side = sidecar_path(csv_path)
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
