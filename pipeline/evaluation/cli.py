"""``hamp rula`` and ``hamp compare``: thin wiring of files to the evaluation functions."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import duckdb
import numpy as np
import pandas as pd

from pipeline import tables
from pipeline.domain.vocabulary import TASKS
from pipeline.errors import HampError, InputError
from pipeline.evaluation.compare import (
    ArmMotion,
    TrialComparison,
    compare_human_trial,
    rula_series,
)
from pipeline.evaluation.data import (
    connect,
    has_table,
    human_motion,
    read_robot_csv,
    read_trial,
)
from pipeline.evaluation.heldout import HumanChoice, HumanTrials, first_ok_trial, given_trial
from pipeline.evaluation.rula import robot_trunk_frame
from pipeline.reports.figures import plot_joint_trajectories, plot_rula_series, save_figure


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


def default_trial(con: duckdb.DuckDBPyConnection, task: str, source: str) -> str:
    """The fallback human trial of a task in ``con`` (see :class:`HumanTrials`).

    The participant whose id sorts last, its first ok movement (by start, target,
    repetition, trial id). On the analysed database this trial was part of the fitted data.
    """
    found = first_ok_trial(con, task)
    if found is None:
        raise InputError(source, f"no ok {task} movement in the database")
    return found[0]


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


def write_comparison(runs: list[TrialComparison], out_dir: str | Path,
                     humans: dict[str, HumanChoice] | None = None) -> dict[str, Path]:
    """Write the comparison's CSVs, JSON and Fig. 10 / Fig. 12 PNGs into ``out_dir``.

    With ``humans`` the metrics CSV also has ``participant`` and ``held_out`` per row.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    runs = sorted(runs, key=lambda r: TASKS.index(r.task))
    frames = []
    for r in runs:
        frame = r.result.metrics.assign(task=r.task, trial_id=r.trial_id)
        if humans and r.task in humans:
            frame = frame.assign(participant=humans[r.task].participant,
                                 held_out=humans[r.task].held_out)
        frames.append(frame)
    metrics = pd.concat(frames, ignore_index=True)
    written["metrics"] = out / "comparison.csv"
    metrics.to_csv(written["metrics"], index=False, float_format="%.6g")
    series = pd.concat([pd.concat([frame.assign(series=name, task=r.task)
                                   for name, frame in r.result.rula.items()])
                        for r in runs], ignore_index=True)
    written["rula"] = out / "comparison_rula.csv"
    series.to_csv(written["rula"], index=False, float_format="%.6g")
    written["json"] = out / "comparison.json"
    written["json"].write_text(json.dumps(comparison_summary(runs, humans), indent=2,
                                          ensure_ascii=False) + "\n", encoding="utf-8")
    # Fig. 10: pick-up then delivery, each on its normalised time (pick-up 0–1, delivery 1–2)
    names = list(runs[0].result.rula_normalised)
    joined = {n: pd.concat([r.result.rula_normalised[n].assign(
        x=i + np.linspace(0.0, 1.0, len(r.result.rula_normalised[n])))
        for i, r in enumerate(runs)], ignore_index=True) for n in names}
    fig = plot_rula_series(joined, boundary=1.0 if len(runs) > 1 else None,
                           title="Fig. 10. RULA scores: " + " then ".join(r.task for r in runs),
                           x_label=" | ".join(f"{r.task} {i}–{i + 1}" for i, r in
                                              enumerate(runs)) + "  (normalised time)")
    written["fig10"] = save_figure(fig, out / "fig10_rula.png")
    for r in runs:
        fig = plot_joint_trajectories({m: p.t_s for m, p in r.plans.items()},
                                      {m: p.q_rad for m, p in r.plans.items()},
                                      title=f"Fig. 12. The first four joints, {r.task}")
        written[f"fig12_{r.task}"] = save_figure(fig, out / f"fig12_joints_{r.task}.png")
    return written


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


def cli_compare(args: argparse.Namespace) -> int:
    """``hamp compare``: a human trial (or one per task) against HMP and MTPE.

    Without ``--trial`` the human trial of each task is a held-out one from
    ``RAW/heldout`` (``--raw``, default data/raw), else a trial of the database (then said
    to be part of the fitted data).
    """
    from pipeline.model.io import load_model

    model = load_model(args.model)
    with connect(args.db) as con:
        if args.trial is not None:
            choice = given_trial(con, args.trial, args.db)
            runs = [compare_trial(con, model, args.trial, args.seed, args.db)]
            humans = {runs[0].task: choice}
        else:
            tasks = [args.task] if args.task else list(TASKS)
            runs, humans = compare_default_trials(con, model, tasks,
                                                  getattr(args, "raw", "data/raw"),
                                                  args.seed, args.db)
    written = write_comparison(runs, args.out, humans)
    for run in runs:
        print(f"{run.task} trial {run.trial_id}: {humans[run.task].note}")
        print(run.result.metrics.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    print(f"wrote {', '.join(str(p) for p in written.values())}")
    return 0
