"""The comparison's files: metrics CSV, RULA series CSV, JSON and Fig. 10 / Fig. 12 PNGs.

The numbers come from :mod:`pipeline.evaluation.human`; this module only writes them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.domain.vocabulary import TASKS
from pipeline.evaluation.compare import TrialComparison
from pipeline.evaluation.heldout import HumanChoice
from pipeline.evaluation.human import comparison_summary
from pipeline.reports.figures import plot_joint_trajectories, plot_rula_series, save_figure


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
