"""Queries the exploration notebook needs more than once (notebooks/01-explore.ipynb)."""

from __future__ import annotations

from typing import Any

import duckdb
import pandas as pd

from pipeline import tables
from pipeline.errors import InputError


def trial_counts(con: duckdb.DuckDBPyConnection) -> pd.DataFrame:
    """Trials per task and status, with the number of frames."""
    return con.execute(
        f"SELECT task, status, count(*) AS trials, sum(n_frames) AS frames "
        f"FROM {tables.TRIALS} GROUP BY task, status ORDER BY task, status").df()


def first_ok_trial(con: duckdb.DuckDBPyConnection, task: str) -> str:
    """The first (by trial id) trial of a task with an ok movement window."""
    row = con.execute(
        f"SELECT m.trial_id FROM {tables.MOVEMENTS} m JOIN {tables.TRIALS} t USING (trial_id) "
        "WHERE m.status = 'ok' AND t.task = ? ORDER BY m.trial_id LIMIT 1", [task]).fetchone()
    if row is None:
        raise InputError("", f"no ok {task} movement in the database")
    return str(row[0])


def trial_overview(con: duckdb.DuckDBPyConnection, trial_id: str
                   ) -> tuple[pd.DataFrame, pd.DataFrame, dict[str, Any]]:
    """A trial's ``arm_frames``, its ``segments`` and its ``movements`` row."""
    frames = con.execute(f"SELECT * FROM {tables.ARM_FRAMES} WHERE trial_id = ? ORDER BY frame",
                         [trial_id]).df()
    segments = con.execute(f"SELECT * FROM {tables.SEGMENTS} WHERE trial_id = ? "
                           "ORDER BY scope, seq", [trial_id]).df()
    movement = con.execute(f"SELECT * FROM {tables.MOVEMENTS} WHERE trial_id = ?",
                           [trial_id]).df()
    if frames.empty or movement.empty:
        raise InputError("", f"trial {trial_id!r} has no frames or no movement row")
    return frames, segments, {str(k): v for k, v in movement.iloc[0].to_dict().items()}
