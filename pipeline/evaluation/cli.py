"""``hamp rula``: thin wiring of a trial or a robot CSV to the RULA scores."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.errors import InputError
from pipeline.evaluation.compare import rula_series
from pipeline.evaluation.data import connect, human_motion, read_robot_csv, read_trial
from pipeline.evaluation.rula import robot_trunk_frame
from pipeline.kinematics.arm_motion import ArmMotion


def rula_frame(motion: ArmMotion) -> pd.DataFrame:
    """Per-frame RULA scores of a motion with ``frame`` and ``t_s`` in front."""
    scores = rula_series(motion)
    scores.insert(0, "frame", np.arange(len(motion.t_s)))
    return scores


def _write_csv(frame: pd.DataFrame, out: str | None) -> None:
    if out is None:
        frame.to_csv(sys.stdout, index=False, float_format="%.6g")
        return
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    frame.to_csv(out, index=False, float_format="%.6g")


def _vector(text: str, name: str) -> tuple[float, float, float]:
    """Three comma-separated numbers, e.g. ``0,0,-1``."""
    try:
        values = [float(v) for v in str(text).split(",")]
    except ValueError:
        values = []
    if len(values) != 3 or not np.all(np.isfinite(values)) or not np.any(values):
        raise InputError("", f"{name}: expected three numbers X,Y,Z (not all zero), got {text!r}")
    return values[0], values[1], values[2]


def cli_rula(args: argparse.Namespace) -> int:
    """``hamp rula``: per-frame RULA of a human trial (``--trial``) or a robot CSV.

    The robot's trunk frame is its mounting: ``--robot-down`` and ``--robot-forward`` in the
    base frame (default z up, x forward).
    """
    if (args.trial is None) == (args.robot_csv is None):
        raise InputError("", "give exactly one of --trial ID or --robot-csv FILE")
    if args.robot_csv is not None:
        down = _vector(getattr(args, "robot_down", "0,0,-1"), "--robot-down")
        forward = _vector(getattr(args, "robot_forward", "1,0,0"), "--robot-forward")
        try:
            trunk = robot_trunk_frame(down, forward)
            trunk.axes()
        except ValueError as exc:
            raise InputError("", f"robot mounting: {exc}") from None
        motion = read_robot_csv(args.robot_csv, trunk)
    else:
        with connect(args.db) as con:
            motion = human_motion(*read_trial(con, args.trial, args.db))
    _write_csv(rula_frame(motion), args.out)
    return 0
