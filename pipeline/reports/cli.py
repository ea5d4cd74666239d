"""``hamp report`` and ``hamp compare``: the files of an analysis and of the comparison.

``hamp report`` makes the figures, the comparison, the GIF and ``index.html``; every part
that cannot be made (a table missing, a task without trials, a plan the robot cannot
execute) is left out with its reason written on the page, the rest is still made.
``hamp compare`` writes the comparison of a human trial (or one per task) with the planners
(:mod:`pipeline.reports.comparison`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import duckdb
import pandas as pd

from pipeline import tables
from pipeline.config import Config, load_config
from pipeline.domain.vocabulary import TASKS, TRIAL_SUSPECT
from pipeline.errors import HampError, InputError
from pipeline.evaluation.data import connect, read_table
from pipeline.evaluation.heldout import HumanTrials, given_trial
from pipeline.evaluation.human import (
    HeldoutComparison,
    compare_default_trials,
    compare_heldout_trials,
    compare_trial,
    comparison_summary,
    mapping_note,
    placement_of_trials,
)
from pipeline.reports import figures
from pipeline.reports.comparison import paired_table, write_comparison, write_heldout_comparison
from pipeline.reports.figures import save_figure
from pipeline.reports.html import Section, render_index
from pipeline.store import has_table

HANDOVER_SAMPLE = Path("data") / "motive-csv" / "kth-handover-sample"


def default_handover_dir() -> Path:
    """The shared KTH handover sample next to the project checkout (``../shared/data/...``)."""
    return Path(__file__).resolve().parents[2].parent / "shared" / HANDOVER_SAMPLE


def _numbers(frame: pd.DataFrame, columns: list[str]) -> pd.DataFrame:
    return frame.loc[:, [c for c in columns if c in frame.columns]].reset_index(drop=True)


def _cleaned_frames(con: duckdb.DuckDBPyConnection) -> pd.DataFrame:
    """Per trial with any, the frames ``arm_frames`` flags excluded or interpolated."""
    if not has_table(con, tables.ARM_FRAMES):
        return pd.DataFrame()
    flags = {d[0] for d in con.execute(f"SELECT * FROM {tables.ARM_FRAMES} LIMIT 0").description}
    if not {"excluded", "interpolated"} <= flags:  # a database from before the flags
        return pd.DataFrame()
    return con.execute(
        f"SELECT t.path, count_if(f.excluded) AS excluded, "
        f"count_if(f.interpolated) AS interpolated, t.notes "
        f"FROM {tables.ARM_FRAMES} f JOIN {tables.TRIALS} t USING (trial_id) "
        "GROUP BY t.path, t.notes HAVING count_if(f.excluded OR f.interpolated) > 0 "
        "ORDER BY t.path").df()


def quality_section(con: duckdb.DuckDBPyConnection, out: Path) -> Section:
    """Data quality: the checks per trial, the suspect trials, frames cleaned, selection."""
    trials = read_table(con, tables.TRIALS)
    checks = read_table(con, tables.TRIAL_QUALITY)
    movements = read_table(con, tables.MOVEMENTS)
    section = Section("Data quality (docs/method.md §Data quality)")
    section.paragraphs.append(
        "Every recording is checked before analysis: segment lengths against "
        "anthropometric ranges and their constancy, the forearm/upper-arm ratio, the two "
        "wrists being two tracks, the frames interpolated over gaps and glitches, and the "
        "share of frames on which the swivel angle is ill-defined. A trial failing a hard "
        "check is suspect and left out of the model unless [quality] include_suspect.")
    if "status" in trials:
        suspect = trials[trials["status"].eq(TRIAL_SUSPECT)]
        if not suspect.empty:
            section.tables.append(("Suspect trials", _numbers(suspect, ["path", "error"])))
    cleaned = _cleaned_frames(con)
    if not cleaned.empty:
        section.tables.append(("Frames excluded (rest pose) or interpolated (gaps, glitches)",
                               cleaned))
    src = save_figure(figures.plot_quality(checks, movements), out / "quality.png")
    section.figures.append((src.name, "Trials passing and failing each check (left); how "
                                      "the analysed movement of each recording was chosen "
                                      "among its movements (right)."))
    return section


def analysis_sections(con: duckdb.DuckDBPyConnection, out: Path, config: Config
                      ) -> list[Section]:
    """Tables I–III, Fig. 3–6 and the Fitts fit, from the analysis tables."""
    t = {name: read_table(con, name) for name in (
        tables.TRIALS, tables.MOVEMENTS, tables.HAMP_FREQUENCIES, tables.MPCSI_MEANS,
        tables.DURATIONS, tables.R_PHI_BANDS, tables.R_PHI_SATURATION, tables.FITTS)}
    sections: list[Section] = []

    data = Section("Data")
    trials, movements = t[tables.TRIALS], t[tables.MOVEMENTS]
    if not trials.empty:
        counts = trials.groupby(["task", "status"], dropna=False).size().rename("trials")
        data.tables.append(("Trials read", counts.reset_index()))
    if not movements.empty:
        status = movements.groupby(["task", "status"], dropna=False).size().rename("movements")
        data.tables.append(("Movement windows (method.md §Movement window)", status.reset_index()))
    sections.append(data)
    sections.append(quality_section(con, out))

    freq = t[tables.HAMP_FREQUENCIES]
    hamp = Section("HAMPs (paper Tables I–III)")
    if freq.empty:
        hamp.notes.append(f"no table {tables.HAMP_FREQUENCIES}: run `hamp run` first")
    for name in ("I", "II", "III"):
        src = save_figure(figures.plot_hamp_table(freq, name), out / f"table_{name}.png")
        hamp.figures.append((src.name, f"Table {name} as a bar chart of the top-5 HAMPs."))
    sections.append(hamp)

    means = t[tables.MPCSI_MEANS]
    mpcsi = Section("HAMP selection by MPCSI (paper Fig. 3, eq. 2–6)")
    if not means.empty and "selected" in means:
        chosen = means[means["selected"].astype(bool)]
        mpcsi.tables.append(("Selected HAMPs", _numbers(chosen, ["task", "phase", "hamp",
                                                                 "frequency", "mean_mpcsi"])))
    src = save_figure(figures.plot_mpcsi(means if not means.empty else pd.DataFrame(
        columns=["task", "phase", "hamp", "mean_mpcsi", "selected"])), out / "fig3_mpcsi.png")
    mpcsi.figures.append((src.name, "Fig. 3: mean MPCSI of the top HAMPs per phase; the "
                                    "selected HAMPs have a black frame."))
    sections.append(mpcsi)

    durations, bands, sat = t[tables.DURATIONS], t[tables.R_PHI_BANDS], t[tables.R_PHI_SATURATION]
    dur = Section("Durations of the primitive elements (paper Fig. 4–6, eq. 7)")
    if durations.empty:
        dur.notes.append(f"no table {tables.DURATIONS}: run `hamp run` first")
        durations = pd.DataFrame(columns=["task", "participant", "r_phi", "r_p", "r_o",
                                          "delta_phi_rad", "r_d", "r_d1", "r_d2", "r_phi1",
                                          "r_phi2"])
    else:
        if "status" in durations:
            durations = durations[durations["status"] == "ok"]
        summary = durations.groupby("task")[["r_phi", "r_p", "r_o"]].median().reset_index()
        dur.tables.append(("Median duration ratios", summary))
    if not sat.empty:
        dur.tables.append(("Saturation of R_Φ (segmented fit, 95 % bootstrap interval)",
                           _numbers(sat, ["task", "scope", "status", "n", "saturation_r_d",
                                          "saturation_r_d_lo", "saturation_r_d_hi",
                                          "saturation_r_phi"])))
    for fig, name, caption in (
            (figures.plot_duration_ratios(durations), "fig4_duration_ratios.png",
             "Fig. 4: R_Φ, R_P, R_O histograms."),
            (figures.plot_r_phi_vs_delta_phi(durations), "fig5_r_phi_delta_phi.png",
             "Fig. 5: R_Φ against ΔΦ, all trials and, per task, the two participants with "
             "most trials."),
            (figures.plot_r_phi_vs_r_d(durations, bands if not bands.empty else pd.DataFrame(
                columns=list(tables.R_PHI_BANDS_COLUMNS)), sat), "fig6_r_phi_r_d.png",
             "Fig. 6: R_Φ against R_d, whole movement and per phase, with the fitted band "
             "(lo–hi quantiles, median) and the saturation R_d.")):
        dur.figures.append((save_figure(fig, out / name).name, caption))
    sections.append(dur)

    fitts = t[tables.FITTS]
    law = Section("Fitts' law (eq. 8)")
    if fitts.empty:
        law.notes.append(f"no table {tables.FITTS}: run `hamp run` first")
        fitts = pd.DataFrame(columns=list(tables.FITTS_COLUMNS))
    else:
        law.tables.append(("T = a + b log2(2A/W)", _numbers(
            fitts, ["task", "status", "a", "a_lo", "a_hi", "b", "b_lo", "b_hi", "r2", "n",
                    "W_m"])))
    moves = movements if not movements.empty else pd.DataFrame(
        columns=["task", "status", "A_m", "T_s", "target_width_m"])
    src = save_figure(figures.plot_fitts(moves, fitts, config.fitts.default_width_m),
                      out / "fitts.png")
    law.figures.append((src.name, "Movement time against the index of difficulty, the "
                                  "least-squares line and its 95 % interval (paper: a = "
                                  "0.3625 s, b = 0.1325 s/bit)."))
    sections.append(law)
    return sections


def comparison_section(con: duckdb.DuckDBPyConnection, model_path: str, out: Path, seed: int,
                       animation: bool, raw_dir: str | Path = "data/raw", *,
                       verify_checksum: bool = True) -> Section:
    """Every held-out reach against HMP and MTPE, Fig. 10, Fig. 12 and the GIF.

    With a held-out set (``raw_dir/heldout``) every held-out reach is compared as by
    ``hamp compare --all`` (:func:`~pipeline.evaluation.human.compare_heldout_trials`, the
    same files): the distributions per metric and task and the paired statistics. Fig. 10
    and 12 show the default trials of ``hamp compare`` without ``--trial``: held out when
    that folder exists, else from the database (said so).
    """
    from pipeline.model.io import load_model

    section = Section("Human arm against HMP and MTPE (paper §6, Fig. 10 and Fig. 12)")
    section.paragraphs.append(
        "The human start and target are mapped into the robot base frame: the body frame "
        "(forward, left, up) at the shoulder becomes the base frame, the wrist offset from "
        "the shoulder is scaled by robot arm length / human arm length, and per task the "
        "human shoulder is placed (moved forward and up from joint 2, the workspace scaled) "
        "where the task's reaches — start, target and the straight line between them — "
        "fall into the iiwa's dexterous region (elbow 20–110°, upper arm at most 110° from "
        "up, 15° off the joint-1 axis; one grid-search fit per task on all its human trials, "
        "docs/method.md §RULA evaluation). A reach the iiwa still cannot plan is turned "
        "30–60° away from straight down and raised in 5 cm steps (the variant is given per "
        "trial). Numbers are on normalised time τ = (t − t0)/T. The human trials are "
        "held-out virtual participants (the data set's heldout/ folder, ingested and "
        "windowed like the rest but never part of the fit) when there are any, else a "
        "trial of the analysed database, which the model was fitted with.")
    try:
        model = load_model(model_path, verify_checksum=verify_checksum)
    except HampError as exc:
        section.notes.append(f"no comparison: {exc}")
        return section

    def task_failed(task: str, exc: HampError) -> None:
        section.notes.append(f"{task}: no comparison: {exc}")

    try:
        with HumanTrials(con, raw_dir, "") as chooser:
            planned = None
            if chooser.heldout_con is not None:
                result = compare_heldout_trials(con, model, raw_dir, seed, "", chooser=chooser,
                                                workers=None)
                planned = result.runs
                heldout_tables(section, result, out)
            else:
                section.notes.append(f"no held-out set ({Path(raw_dir) / 'heldout'}): no "
                                     "distributions over held-out reaches")
            runs, humans = compare_default_trials(con, model, list(TASKS), raw_dir, seed, "",
                                                  on_error=task_failed, chooser=chooser,
                                                  planned=planned)
    except HampError as exc:  # the held-out folder could not be read at all
        section.notes.append(f"no comparison: {exc}")
        return section
    for task in TASKS:
        if task in humans:
            section.paragraphs.append(f"{task}: trial {humans[task].trial_id}: "
                                      f"{humans[task].note}.")
    if not runs:
        return section
    written = write_comparison(runs, out, humans)
    summary = comparison_summary(runs, humans)
    for run in runs:
        info = summary[run.task]
        missing = info["mapping"].get("not_planned") or {}
        for method, reason in missing.items():
            section.notes.append(f"{run.task}: {method} could not be planned: {reason}")
        metrics = run.result.metrics.copy()
        held = "held out" if humans[run.task].held_out else "NOT held out (fitted data)"
        section.tables.append((
            f"{run.task}: trial {run.trial_id} ({held}), "
            f"scale k = {info['mapping']['scale_k']:.2f}, {info['mapping']['variant']} "
            f"({mapping_note(info['mapping'])}), durations "
            + ", ".join(f"{k} {v:.2f} s" for k, v in info["duration_s"].items()), metrics))
    section.figures.append((written["fig10"].name, "Fig. 10: RULA scores of the human arm and "
                                                   "the robot (upper arm, forearm, wrist, total)."))
    for run in runs:
        section.figures.append((written[f"fig12_{run.task}"].name,
                                f"Fig. 12: the first four joints, {run.task}; the area between "
                                "joints 1 and 3 is shaded."))
    if animation and "hmp" in runs[-1].robots:
        from pipeline.reports.animation import animate_arms

        run = runs[-1]
        gif = animate_arms(run.human, run.robots["hmp"], out / "arms.gif",
                           title=f"{run.task}: human (left) and robot HMP plan (right)")
        section.figures.append((gif.name, "Animation: the human trial and the same task "
                                          "planned for the robot."))
    return section


def heldout_tables(section: Section, result: HeldoutComparison, out: Path) -> None:
    """The held-out reaches in the section: files, mapping counts, paired statistics, plots."""
    written = write_heldout_comparison(result, out)
    summary = result.summary
    counts = []
    for task, info in summary["tasks"].items():
        m, pl = info["mapping"], info["mapping"]["placement"]
        counts.append({"task": task, "trials": m["n"], "direct": m["n_direct"],
                       "turned": m["n_turned"], "lifted": m["n_lifted"],
                       "unreachable": m["n_unreachable"], "flange fixed": m["n_flange_fixed"],
                       "paired": info["n_paired"], "left out": info["n_unpaired"],
                       "placement forward (m)": pl["offset_m"][0],
                       "placement up (m)": pl["offset_m"][2], "scale": pl["scale"],
                       "reaches in region": f"{pl['n_inside']} / {pl['n_reaches']} "
                                            f"(unfitted {pl['n_inside_unfitted']})",
                       "median stretch HMP": info["medians"]["hmp"]["stretch_factor"],
                       "median stretch MTPE": info["medians"]["mtpe"]["stretch_factor"]})
        for row in info["unpaired"]:
            section.notes.append(f"{task}: trial {row['trial_id']} ({row['method']}) left out "
                                 f"of the paired statistics: {row['status']}: {row['reason']}")
    section.paragraphs.append(
        f"Every held-out reach ({written['trials'].name}, {written['summary'].name}, the same "
        "numbers as `hamp compare --all`): per task and metric the median of HMP − MTPE "
        "paired by trial, its 95 % bootstrap interval and the Wilcoxon signed-rank p-value; "
        "a trial one method cannot plan is left out of the pairs and listed below.")
    section.tables.append(("How the held-out reaches were mapped", pd.DataFrame(counts)))
    ci = summary["statistics"]["ci"]
    for task in summary["tasks"]:
        section.tables.append((f"{task}: HMP − MTPE paired by trial ({ci})",
                               paired_table(summary, task)))
    src = save_figure(figures.plot_paired_distributions(result.trials),
                      out / "comparison_distributions.png")
    section.figures.append((src.name, "HMP against MTPE over the held-out reaches, per task "
                                      "and metric (a box per method, a dot per trial, the "
                                      "two plans of a trial joined)."))


def handover_section(handover_dir: Path, out: Path, config: Config) -> tuple[Section,
                                                                              dict[str, Any]]:
    """The real handover through the analysis, its figure and findings."""
    from pipeline.reports.handover import analyse_handover, handover_summary, plot_handover

    section = Section("A real handover (KTH Motive sample)")
    if not handover_dir.is_dir():
        section.notes.append(f"{handover_dir}: handover sample not found; section skipped")
        return section, {}
    result = analyse_handover(handover_dir, config)
    summary = handover_summary(result)
    rows, moves = [], []
    for role, s in summary.items():
        rows.append({"person": role, "task": s["task"], "status": s["status"],
                     "chosen by": s["selected_by"], "t0_s": s["t0_s"], "T_s": s["T_s"],
                     "T1_s": s["T1_s"], "A_m": s["A_m"], "ΔΦ_deg": s["delta_phi_deg"],
                     "Φ": s["phi_status"],
                     "HAMP phase 1": s["hamps"].get("1"), "HAMP phase 2": s["hamps"].get("2"),
                     "HAMP whole": s["hamps"].get("whole"),
                     "mean RULA total": s["rula_mean_in_window"]["total"],
                     "min elbow flexion (deg)": s["elbow_flexion_min_deg"],
                     "min SW tilt from vertical (deg)": s["sw_tilt_min_deg"]})
        moves += [{"person": role, **m} for m in s["movements"]]
        if s["phi_status"] == "ill_conditioned":
            section.notes.append(
                f"{role}: the swivel angle is ill-defined over {100 * s['phi_ill_share']:.0f} % "
                "of the analysed movement (a near-straight elbow or a near-vertical "
                "shoulder–wrist line): its ΔΦ is not a swivel motion and is left out.")
        if s["quality_failed"]:
            section.notes.append(f"{role}: data-quality checks failed: "
                                 + ", ".join(s["quality_failed"]))
    section.paragraphs.append(
        "Giver and taker go through the same stages as the trials, each with the baton as "
        "its object: every movement of the recording is found, the analysed one chosen by "
        "the baton (the giver's delivery carries it, the taker's pick-up ends at it), its "
        "window fitted, split at the peak speed, typed frame by frame and merged into a "
        "HAMP per phase; RULA is scored over the whole recording (the grey band is the "
        "analysed movement).")
    section.tables.append(("What the analysis found", pd.DataFrame(rows)))
    section.tables.append(("Every movement found", pd.DataFrame(moves)))
    src = save_figure(plot_handover(result), out / "handover.png")
    section.figures.append((src.name, "Speeds with the primitive segments and the phase "
                                      "boundary (top); RULA over time (bottom)."))
    (out / "handover.json").write_text(json.dumps(summary, indent=2, ensure_ascii=False) + "\n",
                                       encoding="utf-8")
    return section, summary


def build_report(db: str, model: str, out_dir: str | Path, *, animation: bool = True,
                 handover_dir: Path | None = None, config: Config | None = None,
                 seed: int = 0, raw_dir: str | Path = "data/raw",
                 verify_checksum: bool = True) -> Path:
    """Make every figure and ``index.html`` in ``out_dir``; returns the page's path.

    ``raw_dir`` is the data set's root: its ``heldout/`` folder gives the comparison's
    human trials. ``verify_checksum=False`` (``--ignore-checksum``) lets the comparison read
    a model whose ``content_sha256`` does not match its content.
    """
    config = config or Config()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with connect(db) as con:
        sections = analysis_sections(con, out, config)
        sections.append(comparison_section(con, model, out, seed, animation, raw_dir,
                                           verify_checksum=verify_checksum))
    section, _ = handover_section(handover_dir or default_handover_dir(), out, config)
    sections.append(section)
    intro = [f"Database {db}, model {model}. Figures follow the paper's numbering; "
             "tables of the paper are drawn as bar charts."]
    page = out / "index.html"
    page.write_text(render_index("HAMP analysis report", intro, sections), encoding="utf-8")
    return page


def cli_main(args: argparse.Namespace) -> int:
    """``hamp report``: args ``db``, ``model``, ``out``, ``raw``, ``no_animation``, ``handover``.

    Also ``seed`` (of the comparison's plans) and ``config`` when present.
    """
    handover = getattr(args, "handover", None)
    page = build_report(args.db, args.model, args.out, animation=not args.no_animation,
                        handover_dir=Path(handover) if handover else None,
                        config=load_config(getattr(args, "config", None)),
                        seed=int(getattr(args, "seed", 0)),
                        raw_dir=getattr(args, "raw", "data/raw"),
                        verify_checksum=not getattr(args, "ignore_checksum", False))
    n_png = len(list(Path(args.out).glob("*.png")))
    print(f"wrote {page} ({n_png} figures)")
    return 0


def _print_paired(summary: dict[str, Any]) -> None:
    """The paired statistics of ``hamp compare --all`` as a table on stdout."""
    for task, info in summary["tasks"].items():
        m = info["mapping"]
        print(f"{task}: {info['n_trials']} trials, {info['n_paired']} paired "
              f"({info['n_unpaired']} left out); mapping: {m['n_direct']} direct, "
              f"{m['n_turned']} turned, {m['n_lifted']} lifted, {m['n_unreachable']} "
              f"unreachable")
        print(paired_table(summary, task).to_string(index=False))


def cli_compare(args: argparse.Namespace) -> int:
    """``hamp compare``: a human trial (or one per task, or ``--all``) against HMP and MTPE.

    Without ``--trial`` the human trial of each task is a held-out one from
    ``RAW/heldout`` (``--raw``, default data/raw), else a trial of the database (then said
    to be part of the fitted data). ``--all`` compares every held-out reach and writes
    ``comparison_trials.csv`` and ``comparison_summary.json``. ``--placement shoulder``
    maps without the per-task placement fit.
    """
    from pipeline.model.io import load_model

    fit = getattr(args, "placement", "fitted") == "fitted"
    raw = getattr(args, "raw", "data/raw")
    every = bool(getattr(args, "all", False))
    if every and args.trial is not None:
        raise InputError("", "give --trial ID or --all, not both")
    model = load_model(args.model, verify_checksum=not getattr(args, "ignore_checksum", False))
    tasks = [args.task] if args.task else list(TASKS)
    with connect(args.db) as con:
        if every:
            result = compare_heldout_trials(
                con, model, raw, args.seed, args.db, tasks, fit_mapping=fit,
                progress=not getattr(args, "no_progress", False),
                workers=getattr(args, "workers", None))
            written = write_heldout_comparison(result, args.out)
            _print_paired(result.summary)
            print(f"wrote {', '.join(str(p) for p in written.values())}")
            return 0
        with HumanTrials(con, raw, args.db) as chooser:
            if args.trial is not None:
                choice = given_trial(con, args.trial, args.db)
                placement = None
                if choice.task in TASKS:
                    source_con, origin = chooser.trials_con(choice.task)
                    placement = placement_of_trials(source_con, choice.task, origin, fit)
                runs = [compare_trial(con, model, args.trial, args.seed, args.db, placement)]
                humans = {runs[0].task: choice}
            else:
                runs, humans = compare_default_trials(con, model, tasks, raw, args.seed,
                                                      args.db, fit_mapping=fit,
                                                      chooser=chooser)
    written = write_comparison(runs, args.out, humans)
    for run in runs:
        print(f"{run.task} trial {run.trial_id}: {humans[run.task].note}")
        print(run.result.metrics.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    print(f"wrote {', '.join(str(p) for p in written.values())}")
    return 0


__all__ = ["build_report", "cli_compare", "cli_main", "default_handover_dir"]
