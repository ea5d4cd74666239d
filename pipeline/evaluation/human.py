"""Human trials of a database against the robot planners (paper §6): load, window, compare.

A trial's ``arm_frames`` cut to its movement window t0 … t0 + T (table ``movements``) is
compared with the HMP and MTPE plans of the same start and target
(:func:`pipeline.evaluation.compare.compare_human_trial`), mapped into the robot base frame
with the task's placement, fitted on the start and target wrists of all the task's human
trials (:func:`task_placement`). Without a given trial, one default trial per task is
taken, held out from the fitted data when the data set has a ``heldout/`` folder
(:class:`pipeline.evaluation.heldout.HumanTrials`); :func:`compare_heldout_trials`
(``hamp compare --all``, the report) plans every held-out reach and gives one row per trial
and method with the paired statistics HMP − MTPE. The numbers are returned as JSON-able
dictionaries and DataFrames; files and figures are written by
:mod:`pipeline.reports.comparison`.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import duckdb
import numpy as np
import pandas as pd

from pipeline import tables
from pipeline.domain.vocabulary import TASKS
from pipeline.errors import HampError, InputError
from pipeline.evaluation.compare import (
    BOOTSTRAP_RESAMPLES,
    CONFIDENCE,
    METHODS,
    METRIC_COLUMNS,
    MIN_WILCOXON_PAIRS,
    PAIRED_METRICS,
    Placement,
    TrialComparison,
    compare_human_trial,
    fit_placement,
    paired_statistics,
    wrist_offsets,
)
from pipeline.evaluation.data import human_motion, read_trial
from pipeline.evaluation.heldout import HumanChoice, HumanTrials, ok_trials, participants
from pipeline.io.manifest import HELDOUT_DIR
from pipeline.kinematics.arm_motion import ArmMotion
from pipeline.store import has_table

#: Columns of ``comparison_trials.csv``: one row per held-out trial and method.
TRIAL_COLUMNS: tuple[str, ...] = (
    "trial_id", "task", "participant", "held_out", "method", "status", "reason",
    *METRIC_COLUMNS[1:], "stretch_factor", "duration_s", "human_duration_s",
    "duration_ratio", "variant", "scale_k", "lift_m", "min_from_down_deg", "turn_with_hand",
    "mapping_note",
)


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


def human_window(con: duckdb.DuckDBPyConnection, trial_id: str, source: str
                 ) -> tuple[str, ArmMotion]:
    """The task and the movement window t0 … t0 + T of a trial's arm."""
    trial, frames = read_trial(con, trial_id, source)
    task = str(trial["task"])
    if task not in TASKS:
        raise InputError(source, f"trial {trial_id!r} has task {task!r}, not pickup/delivery")
    t0, t1 = movement_window(con, trial_id, source)
    return task, human_motion(trial, frames).window(t0, t1)


def task_placement(humans: Sequence[ArmMotion], fit: bool = True) -> Placement:
    """The placement of a task: fitted on its trials' start and target wrists, or unfitted.

    :func:`pipeline.evaluation.compare.fit_placement` of every trial's
    :func:`~pipeline.evaluation.compare.wrist_offsets`; unfitted (the shoulder on joint 2,
    scale 1, its reaches in the dexterous region counted) with ``fit=False`` or without
    trials.
    """
    if not humans:
        return Placement()
    fitted = fit_placement(np.stack([wrist_offsets(h) for h in humans]))
    if fit:
        return fitted
    return Placement(n_reaches=fitted.n_reaches, n_inside=fitted.n_inside_unfitted,
                     n_inside_unfitted=fitted.n_inside_unfitted)


def placement_of_trials(con: duckdb.DuckDBPyConnection, task: str, source: str,
                        fit: bool = True) -> Placement:
    """:func:`task_placement` of every ok trial of ``task`` in ``con``."""
    if not fit:
        return Placement()
    return task_placement([human_window(con, trial_id, source)[1]
                           for trial_id, _ in ok_trials(con, task)])


def compare_trial(con: duckdb.DuckDBPyConnection, model: dict[str, Any], trial_id: str,
                  seed: int, source: str, placement: Placement | None = None
                  ) -> TrialComparison:
    """Load a trial's movement window and compare it with both planners."""
    task, human = human_window(con, trial_id, source)
    return compare_human_trial(human, model, task, seed, placement=placement)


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
                           on_error: Callable[[str, HampError], None] | None = None, *,
                           fit_mapping: bool = True, chooser: HumanTrials | None = None,
                           planned: Mapping[str, TrialComparison] | None = None
                           ) -> tuple[list[TrialComparison], dict[str, HumanChoice]]:
    """Compare one default human trial per task: held out (``raw_dir/heldout``) if possible.

    The task's placement is fitted on all the task's trials of the same source
    (:func:`placement_of_trials`) unless ``fit_mapping`` is False. ``on_error(task, exc)``,
    when given, receives a task's :class:`HampError` and the other tasks go on; otherwise
    the error is raised. ``chooser`` is an open :class:`HumanTrials` to use (else one is
    opened on ``con`` and ``raw_dir``); a trial already compared in ``planned`` (trial id →
    comparison) is taken from there.
    """
    if chooser is None:
        with HumanTrials(con, raw_dir, source) as opened:
            return compare_default_trials(con, model, tasks, raw_dir, seed, source, on_error,
                                          fit_mapping=fit_mapping, chooser=opened,
                                          planned=planned)
    runs: list[TrialComparison] = []
    humans: dict[str, HumanChoice] = {}
    for task in tasks:
        try:
            human_con, choice = chooser.choose(task)
            humans[task] = choice
            if planned is not None and choice.trial_id in planned:
                runs.append(planned[choice.trial_id])
                continue
            placement = placement_of_trials(human_con, task, choice.origin, fit_mapping)
            runs.append(compare_trial(human_con, model, choice.trial_id, seed, choice.origin,
                                      placement))
        except HampError as exc:
            if on_error is None:
                raise
            on_error(task, exc)
    return runs, humans


# --- every held-out reach -----------------------------------------------------------------

@dataclass(frozen=True)
class HeldoutComparison:
    """The result of :func:`compare_heldout_trials`."""

    trials: pd.DataFrame  # one row per trial and method, :data:`TRIAL_COLUMNS`
    summary: dict[str, Any]  # :func:`heldout_summary`
    runs: dict[str, TrialComparison]  # trial id → comparison, the trials HMP could plan
    placements: dict[str, Placement]  # per task


def mapping_note(mapping: Mapping[str, Any]) -> str:
    """One phrase for the mapping a trial was planned with, e.g. ``turned 30° from down``."""
    parts = [str(mapping.get("variant", ""))]
    if mapping.get("min_from_down_deg"):
        parts.append(f"turned ≥ {mapping['min_from_down_deg']:.0f}° from straight down")
    if mapping.get("lift_m"):
        parts.append(f"raised {mapping['lift_m']:.2f} m")
    if not mapping.get("turn_with_hand", True):
        parts.append("flange orientation fixed")
    placement = mapping.get("placement") or {}
    if placement.get("fitted"):
        off = placement["offset_m"]
        parts.append(f"placement +{off[0]:.2f} m forward, +{off[2]:.2f} m up, "
                     f"scale {placement['scale']:.2f}")
    return "; ".join(p for p in parts if p)


def trial_rows(run: TrialComparison, participant: str, held_out: bool
               ) -> list[dict[str, Any]]:
    """The rows of :data:`TRIAL_COLUMNS` of a compared trial, one per method.

    A method the trial could not be planned with has status ``not_planned`` and its reason.
    """
    human_s = float(run.human.t_s[-1] - run.human.t_s[0])
    metrics = run.result.metrics.set_index("method")
    mapping = run.mapping
    common = {"trial_id": run.trial_id, "task": run.task, "participant": participant,
              "held_out": held_out, "human_duration_s": human_s,
              "variant": mapping["variant"], "scale_k": mapping["scale_k"],
              "lift_m": mapping["lift_m"], "min_from_down_deg": mapping["min_from_down_deg"],
              "turn_with_hand": mapping["turn_with_hand"], "mapping_note": mapping_note(mapping)}
    rows = []
    for method in METHODS:
        row: dict[str, Any] = {**common, "method": method}
        plan = run.plans.get(method)
        if plan is None:
            row.update(status="not_planned",
                       reason=str(mapping["not_planned"].get(method, "not planned")))
        else:
            duration = float(plan.t_s[-1] - plan.t_s[0])
            row.update({str(k): v for k, v in metrics.loc[method].items()})
            row.update(status="ok", reason="",
                       stretch_factor=float(plan.info.get("stretch_factor", np.nan)),
                       duration_s=duration,
                       duration_ratio=duration / human_s if human_s > 0 else np.nan)
        rows.append(row)
    return rows


def failed_rows(trial_id: str, task: str, participant: str, held_out: bool, status: str,
                reason: str) -> list[dict[str, Any]]:
    """Rows of a trial no method could be compared on (``unreachable`` or ``error``)."""
    return [{"trial_id": trial_id, "task": task, "participant": participant,
             "held_out": held_out, "method": method, "status": status, "reason": reason}
            for method in METHODS]


def mapping_counts(trials: pd.DataFrame) -> dict[str, int]:
    """How a task's trials were mapped: n, direct, turned, lifted, unreachable (HMP rows).

    ``n_unreachable``: no variant of the mapping could be planned by HMP;
    ``n_flange_fixed``: planned only with the flange orientation fixed;
    ``n_mtpe_not_planned``: planned by HMP but not by MTPE; ``n_error``: the human trial
    could not be read.
    """
    hmp = trials[trials["method"] == "hmp"]
    mtpe = trials[trials["method"] == "mtpe"]
    ok = hmp[hmp["status"] == "ok"]
    return {"n": len(hmp),
            "n_direct": int((ok["variant"] == "direct").sum()),
            "n_turned": int((ok["variant"] == "turned").sum()),
            "n_lifted": int((ok["variant"] == "lifted").sum()),
            "n_unreachable": int(hmp["status"].isin(["unreachable", "not_planned"]).sum()),
            "n_flange_fixed": int((~ok["turn_with_hand"].astype(bool)).sum()),
            "n_mtpe_not_planned": int(((mtpe["status"] == "not_planned")
                                       & mtpe["trial_id"].isin(ok["trial_id"])).sum()),
            "n_error": int((hmp["status"] == "error").sum())}


def _median(values: pd.Series) -> float | None:
    finite = values.to_numpy(dtype=np.float64)
    finite = finite[np.isfinite(finite)]
    return float(np.median(finite)) if finite.size else None


def heldout_summary(trials: pd.DataFrame, placements: Mapping[str, Placement], seed: int,
                    origin: str = "") -> dict[str, Any]:
    """The numbers of ``comparison_summary.json``: mapping counts and paired statistics.

    Per task: the mapping counts (:func:`mapping_counts`) and placement, the medians of the
    stretch factor and duration ratio per method, and per metric the paired statistics of
    HMP − MTPE (:func:`pipeline.evaluation.compare.paired_statistics`). Trials without an
    ``ok`` row for both methods are left out of the pairs; they are counted
    (``n_unpaired``) and listed with their reasons (``unpaired``).
    """
    out: dict[str, Any] = {
        "heldout": origin,
        "statistics": {
            "difference": "HMP − MTPE of each trial (paired by trial)",
            "median_diff": "median of the differences",
            "ci": f"{100 * CONFIDENCE:.0f} % percentile bootstrap interval of the median, "
                  f"{BOOTSTRAP_RESAMPLES} resamples, numpy.random.default_rng({seed})",
            "p_value": "scipy.stats.wilcoxon with its defaults (two-sided, zero "
                       "differences dropped); null with a reason when all differences are "
                       f"zero or fewer than {MIN_WILCOXON_PAIRS} are non-zero",
            "seed": seed,
        },
        "tasks": {},
    }
    for task in TASKS:
        rows = trials[trials["task"] == task]
        if rows.empty:
            continue
        ok = rows[rows["status"] == "ok"]
        paired = set(ok.loc[ok["method"] == "hmp", "trial_id"]) & set(
            ok.loc[ok["method"] == "mtpe", "trial_id"])
        unpaired = rows[~rows["trial_id"].isin(paired) & (rows["status"] != "ok")]
        placement = placements.get(task, Placement())
        out["tasks"][task] = {
            "n_trials": int(rows["trial_id"].nunique()),
            "n_paired": len(paired),
            "n_unpaired": int(rows["trial_id"].nunique()) - len(paired),
            "unpaired": [{"trial_id": r.trial_id, "method": r.method, "status": r.status,
                          "reason": r.reason} for r in unpaired.itertuples()],
            "mapping": {**mapping_counts(rows), "placement": placement.as_dict()},
            "medians": {m: {k: _median(ok.loc[ok["method"] == m, k])
                            for k in ("stretch_factor", "duration_ratio")} for m in METHODS},
            "metrics": paired_statistics(rows, PAIRED_METRICS, seed),
        }
    return out


def _compare_job(human: ArmMotion, model: dict[str, Any], task: str, seed: int,
                 placement: Placement) -> tuple[TrialComparison | None, str]:
    """One trial of :func:`compare_heldout_trials`: the comparison, or why there is none."""
    try:
        return compare_human_trial(human, model, task, seed, placement=placement), ""
    except HampError as exc:
        return None, str(exc)


def compare_heldout_trials(con: duckdb.DuckDBPyConnection, model: dict[str, Any],
                           raw_dir: str | Path, seed: int, source: str,
                           tasks: Sequence[str] = TASKS, *, fit_mapping: bool = True,
                           progress: bool = False, chooser: HumanTrials | None = None,
                           workers: int | None = 1) -> HeldoutComparison:
    """Plan every held-out reach with HMP and MTPE and compare each with its human (§6).

    Every ok movement of ``raw_dir/heldout`` per task is mapped with the task's placement
    (fitted on all of them, :func:`task_placement`), planned by both methods
    (:func:`~pipeline.evaluation.compare.compare_human_trial`) and compared; a trial or a
    method that cannot be planned is a row with its reason, never dropped. A progress bar
    over the trials goes to stderr with ``progress``. ``workers`` processes plan the trials
    (1: in this process; 0 or None: one per CPU); the result does not depend on it.

    Raises
    ------
    InputError
        When the data set has no held-out set (``raw_dir/heldout/manifest.csv``).
    """
    if chooser is None:
        with HumanTrials(con, raw_dir, source) as opened:
            return compare_heldout_trials(con, model, raw_dir, seed, source, tasks,
                                          fit_mapping=fit_mapping, progress=progress,
                                          chooser=opened, workers=workers)
    from tqdm import tqdm

    held = chooser.heldout_con
    if held is None:
        raise InputError(str(Path(raw_dir) / HELDOUT_DIR / "manifest.csv"),
                         "no held-out set: `hamp compare --all` compares the held-out "
                         "reaches (`hamp synth` writes them)")
    origin = str(chooser.folder)
    fitted = participants(con)
    rows: list[dict[str, Any]] = []
    placements: dict[str, Placement] = {}
    jobs: list[tuple[str, str, str, ArmMotion]] = []  # task, trial id, participant, human
    for task in tasks:
        humans: list[ArmMotion] = []
        for trial_id, pid in ok_trials(held, task):
            try:
                humans.append(human_window(held, trial_id, origin)[1])
            except HampError as exc:
                rows += failed_rows(trial_id, task, pid, pid not in fitted, "error", str(exc))
            else:
                jobs.append((task, trial_id, pid, humans[-1]))
        placements[task] = task_placement(humans, fit_mapping)
    n_workers = min(workers or os.cpu_count() or 1, max(len(jobs), 1))
    results: list[tuple[TrialComparison | None, str]] = []
    with tqdm(total=len(jobs), desc="compare", unit="trial", file=sys.stderr,
              disable=not progress) as bar:
        if n_workers <= 1:
            for task, _, _, h in jobs:
                results.append(_compare_job(h, model, task, seed, placements[task]))
                bar.update(1)
        else:
            with ProcessPoolExecutor(max_workers=n_workers) as pool:
                futures = [pool.submit(_compare_job, h, model, task, seed, placements[task])
                           for task, _, _, h in jobs]
                for _ in as_completed(futures):
                    bar.update(1)
                results = [f.result() for f in futures]
    runs: dict[str, TrialComparison] = {}
    for (task, trial_id, pid, _), (run, reason) in zip(jobs, results, strict=True):
        if run is None:
            rows += failed_rows(trial_id, task, pid, pid not in fitted, "unreachable", reason)
        else:
            runs[trial_id] = run
            rows += trial_rows(run, pid, pid not in fitted)
    order = {trial_id: i for i, (_, trial_id, _, _) in enumerate(jobs)}
    trials = pd.DataFrame(rows, columns=list(TRIAL_COLUMNS))
    trials = trials.iloc[np.lexsort((trials["method"].map(METHODS.index).to_numpy(),
                                     trials["trial_id"].map(order).fillna(-1).to_numpy(),
                                     trials["task"].map(list(TASKS).index).to_numpy()))]
    trials = trials.reset_index(drop=True)
    return HeldoutComparison(trials, heldout_summary(trials, placements, seed, origin), runs,
                             placements)
