"""Thin I/O of the evaluation: a human trial from DuckDB, a robot trajectory CSV.

The DuckDB store is opened read-only; SQL takes its values as parameters.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import duckdb
import numpy as np
import pandas as pd

from pipeline import tables
from pipeline.errors import InputError
from pipeline.evaluation.rula import robot_trunk_frame
from pipeline.kinematics.arm_motion import ArmMotion, TrunkFrame
from pipeline.kinematics.rotations import make_sign_continuous, quaternion_from_matrix
from pipeline.kinematics.swivel import swivel_angle, up_vector
from pipeline.store import connect as store_connect
from pipeline.store import has_table

POINT_COLUMNS = {name: [f"{name.lower()}_{a}" for a in "xyz"] for name in "SEWF"}
QUAT_COLUMNS = ["q_w", "q_x", "q_y", "q_z"]


def connect(db: str | Path) -> duckdb.DuckDBPyConnection:
    """Open the store read-only, its frame views on the folder beside it (store.connect).

    :class:`InputError` when it does not exist or lacks its per-frame Parquet files.
    """
    path = Path(db)
    if not path.is_file():
        raise InputError(str(path), "database not found (run `hamp run` first)")
    return store_connect(path)


def read_table(con: duckdb.DuckDBPyConnection, name: str) -> pd.DataFrame:
    """A whole table as a DataFrame (empty when absent). ``name`` is a tables.py constant."""
    if not has_table(con, name):
        return pd.DataFrame()
    return con.execute(f"SELECT * FROM {name}").df()  # name: a pipeline.tables constant


def read_trial(con: duckdb.DuckDBPyConnection, trial_id: str, source: str = ""
               ) -> tuple[dict[str, Any], pd.DataFrame]:
    """The ``trials`` row and the ``arm_frames`` rows (ordered by frame) of one trial."""
    trial = con.execute(f"SELECT * FROM {tables.TRIALS} WHERE trial_id = ?", [trial_id]).df()
    if trial.empty:
        raise InputError(source, f"trial {trial_id!r} is not in table {tables.TRIALS}")
    frames = con.execute(f"SELECT * FROM {tables.ARM_FRAMES} WHERE trial_id = ? ORDER BY frame",
                         [trial_id]).df()
    if frames.empty:
        raise InputError(source, f"trial {trial_id!r} has no rows in {tables.ARM_FRAMES}")
    return {str(k): v for k, v in trial.iloc[0].to_dict().items()}, frames


def human_trunk_frame(trial: dict[str, Any]) -> TrunkFrame:
    """Trunk frame of a trial: its up axis and recorded body forward (``fwd_*``)."""
    up = up_vector(str(trial["up_axis"]))
    fwd = (float(trial["fwd_x"]), float(trial["fwd_y"]), float(trial["fwd_z"]))
    return TrunkFrame(up=(float(up[0]), float(up[1]), float(up[2])), forward=fwd)


def human_motion(trial: dict[str, Any], frames: pd.DataFrame) -> ArmMotion:
    """An :class:`ArmMotion` of a trial's ``arm_frames`` rows."""
    points = {k: frames[c].to_numpy(dtype=np.float64) for k, c in POINT_COLUMNS.items()}
    return ArmMotion(frames["t_s"].to_numpy(dtype=np.float64), points["S"], points["E"],
                     points["W"], points["F"], frames[QUAT_COLUMNS].to_numpy(dtype=np.float64),
                     frames["phi_rad"].to_numpy(dtype=np.float64), human_trunk_frame(trial),
                     extra={"trial_id": trial["trial_id"], "task": trial.get("task"),
                            "participant": trial.get("participant")})


def robot_motion_from_joints(t_s: np.ndarray, q_rad: np.ndarray,
                             trunk: TrunkFrame | None = None) -> ArmMotion:
    """Robot arm motion from joints: S, E, W, F and the flange orientation by FK, Φ."""
    from pipeline.planner.kinematics import arm_points, forward_kinematics

    q = np.asarray(q_rad, dtype=np.float64)
    trunk = trunk or robot_trunk_frame()
    pts = arm_points(q)
    o = make_sign_continuous(quaternion_from_matrix(forward_kinematics(q)[:, :3, :3]))
    phi = swivel_angle(pts["S"], pts["E"], pts["W"], trunk.up)
    return ArmMotion(np.asarray(t_s, dtype=np.float64), pts["S"], pts["E"], pts["W"], pts["F"],
                     o, phi, trunk, q)


def read_robot_csv(path: str | Path, trunk: TrunkFrame | None = None) -> ArmMotion:
    """A trajectory CSV of ``hamp plan``: a time column ``t_s`` and joints ``q1…q7``.

    Joint columns may be named ``q1`` … ``q7`` or ``q1_rad`` … ``q7_rad`` (radians).
    """
    path = Path(path)
    try:
        table = pd.read_csv(path)
    except FileNotFoundError:
        raise InputError(str(path), "robot trajectory CSV not found") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputError(str(path), f"not a readable CSV: {exc}") from None
    joints: dict[int, str] = {}
    for column in table.columns:
        match = re.fullmatch(r"q([1-7])(_rad)?", str(column).strip())
        if match:
            joints[int(match.group(1))] = str(column)
    missing = [f"q{i}" for i in range(1, 8) if i not in joints]
    problems = []
    if "t_s" not in table.columns:
        problems.append("no column t_s")
    if missing:
        problems.append(f"no joint column(s) {', '.join(missing)} (q1..q7 or q1_rad..q7_rad)")
    if problems:
        raise InputError(str(path), "; ".join(problems) + f"; columns are {list(table.columns)}")
    q = table[[joints[i] for i in range(1, 8)]].to_numpy(dtype=np.float64)
    t = table["t_s"].to_numpy(dtype=np.float64)
    if not (np.isfinite(q).all() and np.isfinite(t).all()):
        bad = int(np.flatnonzero(~(np.isfinite(q).all(axis=1) & np.isfinite(t)))[0])
        raise InputError(str(path), f"line {bad + 2}: non-finite time or joint value")
    if len(t) < 2:
        raise InputError(str(path), f"expected at least 2 samples, found {len(t)}")
    return robot_motion_from_joints(t, q, trunk)
