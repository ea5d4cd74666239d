"""The comparison's files: metrics CSV, RULA series CSV, JSON and Fig. 10 / Fig. 12 PNGs.

Also those of every held-out reach (``hamp compare --all``, the report):
``comparison_trials.csv`` and ``comparison_summary.json``. The numbers come from
:mod:`pipeline.evaluation.human`; this module only writes them.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline.domain.vocabulary import TASKS
from pipeline.evaluation.compare import TrialComparison
from pipeline.evaluation.heldout import HumanChoice
from pipeline.evaluation.human import HeldoutComparison, comparison_summary
from pipeline.reports.figures import plot_joint_trajectories, plot_rula_series, save_figure

TRIALS_CSV = "comparison_trials.csv"
SUMMARY_JSON = "comparison_summary.json"


def _json_ready(value: Any) -> Any:
    """Non-finite floats as None, numpy scalars as Python numbers (strict JSON)."""
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def paired_table(summary: dict[str, Any], task: str) -> pd.DataFrame:
    """The paired statistics of one task of ``comparison_summary.json`` as a table.

    One row per metric: pairs, median per method, median HMP − MTPE, its interval, the
    Wilcoxon p-value and why a number is missing.
    """
    rows = [{"metric": metric, "n_pairs": s["n_pairs"], "median_hmp": s["median_hmp"],
             "median_mtpe": s["median_mtpe"], "median_diff": s["median_diff"],
             "ci_lo": s["ci_lo"], "ci_hi": s["ci_hi"], "p_value": s["p_value"],
             "note": s["reason"] or ""}
            for metric, s in summary["tasks"][task]["metrics"].items()]
    return pd.DataFrame(rows)


def write_heldout_comparison(result: HeldoutComparison, out_dir: str | Path
                             ) -> dict[str, Path]:
    """Write the files of every held-out reach into ``out_dir``.

    ``comparison_trials.csv``: one row per trial and method; ``comparison_summary.json``:
    the mapping counts and paired statistics per task.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = {"trials": out / TRIALS_CSV, "summary": out / SUMMARY_JSON}
    result.trials.to_csv(written["trials"], index=False, float_format="%.6g")
    written["summary"].write_text(json.dumps(_json_ready(result.summary), indent=2,
                                             ensure_ascii=False, allow_nan=False) + "\n",
                                  encoding="utf-8")
    return written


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
