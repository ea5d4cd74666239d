"""Human trials of a database against the robot planners (paper §6): load, window, compare.

A trial's ``arm_frames`` cut to its movement window t0 … t0 + T (table ``movements``) is
compared with the HMP and MTPE plans of the same start and target
(:func:`pipeline.evaluation.compare.compare_human_trial`). Without a given trial, one
default trial per task is taken, held out from the fitted data when the data set has a
``heldout/`` folder (:class:`pipeline.evaluation.heldout.HumanTrials`). The numbers are
returned as JSON-able dictionaries (:func:`comparison_summary`); files and figures are
written by :mod:`pipeline.reports.comparison`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import duckdb
import numpy as np

from pipeline import tables
from pipeline.domain.vocabulary import TASKS
from pipeline.errors import HampError, InputError
from pipeline.evaluation.compare import TrialComparison, compare_human_trial
from pipeline.evaluation.data import human_motion, read_trial
from pipeline.evaluation.heldout import HumanChoice, HumanTrials
from pipeline.store import has_table


def movement_window(con: duckdb.DuckDBPyConnection, trial_id: str, source: str
                    ) -> tuple[float, float]:
    """(t0_s, t0_s + T_s) of an ok movement; :class:`InputError` otherwise."""
    if not has_table(con, tables.MOVEMENTS):
        raise InputError(source, f"no table {tables.MOVEMENTS}: run `hamp run` first")
    row = con.execute(f"SELECT status, reason, t0_s, T_s FROM {tables.MOVEMENTS} "
                      "WHERE trial_id = ?", [trial_id]).fetchone()
    if row is None:
        raise InputError(source, f"trial {trial_id!r} is not in {tables.MOVEMENTS}")
    if row[0] != "ok":
        raise InputError(source, f"trial {trial_id!r} has no usable movement ({row[0]}: "
                                 f"{row[1]})")
    return float(row[2]), float(row[2]) + float(row[3])


def compare_trial(con: duckdb.DuckDBPyConnection, model: dict[str, Any], trial_id: str,
                  seed: int, source: str) -> TrialComparison:
    """Load a trial's movement window and compare it with both planners."""
    trial, frames = read_trial(con, trial_id, source)
    task = str(trial["task"])
    if task not in TASKS:
        raise InputError(source, f"trial {trial_id!r} has task {task!r}, not pickup/delivery")
    t0, t1 = movement_window(con, trial_id, source)
    human = human_motion(trial, frames).window(t0, t1)
    return compare_human_trial(human, model, task, seed)


def comparison_summary(runs: list[TrialComparison],
                       humans: dict[str, HumanChoice] | None = None) -> dict[str, Any]:
    """JSON-able numbers of the comparisons (metrics per task and method, the mapping).

    ``humans`` (per task) says where each human trial came from and whether it was held out.
    Non-finite metrics are None.
    """
    out: dict[str, Any] = {}
    for run in runs:
        metrics = run.result.metrics.set_index("method")
        human = (humans or {}).get(run.task)
        out[run.task] = {
            "trial_id": run.trial_id,
            "human": None if human is None else human.as_dict(),
            "mapping": run.mapping,
            "duration_s": {"human": float(run.human.t_s[-1] - run.human.t_s[0]),
                           **{m: float(p.t_s[-1] - p.t_s[0]) for m, p in run.plans.items()}},
            "hamps": {m: [p.info.get("hamp_1"), p.info.get("hamp_2")]
                      for m, p in run.plans.items()},
            "metrics": {m: {k: (None if not np.isfinite(v) else float(v))
                            for k, v in row.items()} for m, row in metrics.iterrows()},
        }
    return out


def compare_default_trials(con: duckdb.DuckDBPyConnection, model: dict[str, Any],
                           tasks: list[str], raw_dir: str | Path, seed: int, source: str,
                           on_error: Callable[[str, HampError], None] | None = None
                           ) -> tuple[list[TrialComparison], dict[str, HumanChoice]]:
    """Compare one default human trial per task: held out (``raw_dir/heldout``) if possible.

    ``on_error(task, exc)``, when given, receives a task's :class:`HampError` and the other
    tasks go on; otherwise the error is raised.
    """
    runs: list[TrialComparison] = []
    humans: dict[str, HumanChoice] = {}
    with HumanTrials(con, raw_dir, source) as chooser:
        for task in tasks:
            try:
                human_con, choice = chooser.choose(task)
                humans[task] = choice
                runs.append(compare_trial(human_con, model, choice.trial_id, seed,
                                          choice.origin))
            except HampError as exc:
                if on_error is None:
                    raise
                on_error(task, exc)
    return runs, humans
