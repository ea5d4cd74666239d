"""The paper's tables and figures as plots of the analysis tables (matplotlib, no pyplot).

Each ``plot_…`` function takes the DataFrames of the analysis tables (columns in
:mod:`pipeline.tables`) and returns a :class:`matplotlib.figure.Figure`; nothing here
reads files or keeps global state. ``save_figure`` writes a PNG.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import statsmodels.api as sm
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from pipeline.domain.laws import index_of_difficulty
from pipeline.domain.vocabulary import PHASES, SCOPES, TASKS

TASK_TITLES = {"pickup": "Pick-up", "delivery": "Delivery"}
SCOPE_TITLES = {"whole": "whole movement", "1": "phase 1", "2": "phase 2"}
# scope -> (R_d column, R_Φ column) of the durations table (paper Fig. 6)
SCOPE_RATIO_COLUMNS = {"whole": ("r_d", "r_phi"), "1": ("r_d1", "r_phi1"), "2": ("r_d2", "r_phi2")}
SERIES_COLOURS = {"human": "tab:red", "hmp": "tab:blue", "mtpe": "tab:green"}
SERIES_LABELS = {"human": "human arm", "hmp": "HMP (proposed)", "mtpe": "MTPE baseline"}
RULA_PANELS = (("upper_arm", "(a) upper arm"), ("lower_arm", "(b) forearm"),
               ("wrist", "(c) wrist"), ("total", "(d) total"))


def save_figure(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` as a PNG (parent folders created) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    return path


def _no_data(ax: Axes, what: str) -> None:
    ax.text(0.5, 0.5, f"no {what}", ha="center", va="center", transform=ax.transAxes,
            color="0.4")
    ax.set_xticks([])
    ax.set_yticks([])


def _top(frame: pd.DataFrame, task: str, scope: str, n: int) -> pd.DataFrame:
    rows = frame[(frame["task"] == task) & (frame["scope"].astype(str) == scope)]
    return rows.sort_values("frequency", ascending=False).head(n)


def _hamp_bars(ax: Axes, rows: pd.DataFrame, title: str, colour: str) -> None:
    if rows.empty:
        _no_data(ax, "HAMPs")
        ax.set_title(title)
        return
    percent = 100.0 * rows["frequency"].to_numpy(dtype=float)
    y = np.arange(len(rows))
    ax.barh(y, percent, color=colour)
    ax.set_yticks(y, rows["hamp"].tolist())
    ax.invert_yaxis()
    for yi, p in zip(y, percent, strict=True):
        ax.text(float(p), float(yi), f" {p:.1f} %", va="center", fontsize=8)
    ax.set_xlim(0, max(percent.max() * 1.3, 1.0))
    ax.set_xlabel("share of trials (%)")
    ax.set_title(title)


def plot_hamp_table(hamp_frequencies: pd.DataFrame, table: str, n: int = 5) -> Figure:
    """Paper Tables I–III as bar charts of the top-``n`` HAMPs.

    Parameters
    ----------
    hamp_frequencies
        The ``hamp_frequencies`` table (``task, scope, hamp, frequency``).
    table
        ``"I"``: whole movement, both tasks; ``"II"``: pick-up per phase; ``"III"``:
        delivery per phase.
    """
    panels = {"I": [("pickup", "whole"), ("delivery", "whole")],
              "II": [("pickup", "1"), ("pickup", "2")],
              "III": [("delivery", "1"), ("delivery", "2")]}[table]
    fig = Figure(figsize=(10, 3.2), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, (task, scope), colour in zip(axes, panels, ("tab:blue", "tab:orange"), strict=True):
        _hamp_bars(ax, _top(hamp_frequencies, task, scope, n),
                   f"{TASK_TITLES[task]}, {SCOPE_TITLES[scope]}", colour)
    caption = {"I": "Table I. The top five HAMPs (whole movement)",
               "II": "Table II. Pick-up: the top five HAMPs in each phase",
               "III": "Table III. Delivery: the top five HAMPs in each phase"}[table]
    fig.suptitle(caption)
    return fig


def plot_mpcsi(mpcsi_means: pd.DataFrame, n: int = 6) -> Figure:
    """Paper Fig. 3: mean MPCSI (eq. 6) of the top-``n`` HAMPs per task and phase.

    Selected HAMPs are drawn with a thick black frame (the paper's black boxes).
    """
    fig = Figure(figsize=(11, 6.5), layout="constrained")
    axes = fig.subplots(2, 2)
    letters = iter("abcd")
    for row, task in enumerate(TASKS):
        for col, phase in enumerate(PHASES):
            ax = axes[row, col]
            rows = mpcsi_means[(mpcsi_means["task"] == task)
                               & (mpcsi_means["phase"].astype(str) == phase)]
            rows = rows.sort_values("mean_mpcsi", ascending=False).head(n)
            ax.set_title(f"({next(letters)}) {TASK_TITLES[task]}, phase {phase}")
            if rows.empty:
                _no_data(ax, "MPCSI")
                continue
            x = np.arange(len(rows))
            selected = rows["selected"].astype(bool).to_numpy()
            bars = ax.bar(x, rows["mean_mpcsi"].to_numpy(dtype=float),
                          color=np.where(selected, "tab:orange", "tab:gray").tolist())
            for bar, sel in zip(bars, selected, strict=True):
                if sel:
                    bar.set_edgecolor("black")
                    bar.set_linewidth(2.5)
            ax.set_xticks(x, rows["hamp"].tolist(), rotation=25, ha="right", fontsize=8)
            lo = float(rows["mean_mpcsi"].min())
            ax.set_ylim(max(0.0, lo - 0.1), 1.0)
            ax.set_ylabel("mean MPCSI")
    fig.suptitle("Fig. 3. Mean MPCSI of the HAMPs (selected: black frame)")
    return fig


def plot_duration_ratios(durations: pd.DataFrame) -> Figure:
    """Paper Fig. 4: histograms of R_Φ, R_P and R_O (element duration / total duration)."""
    fig = Figure(figsize=(11, 3.6), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    bins = np.linspace(0.0, 1.0, 21)
    for ax, task, letter in zip(axes, TASKS, "ab", strict=True):
        rows = durations[durations["task"] == task]
        ax.set_title(f"({letter}) {TASK_TITLES[task]}")
        if rows.empty:
            _no_data(ax, "trials")
            continue
        for column, label, colour in (("r_phi", "R_Φ", "tab:blue"), ("r_p", "R_P", "tab:orange"),
                                      ("r_o", "R_O", "tab:green")):
            values = rows[column].to_numpy(dtype=float)
            values = values[np.isfinite(values)]
            ax.hist(np.clip(values, 0.0, 1.0), bins=bins, alpha=0.55, label=label, color=colour)
        ax.set_xlabel("element duration / total duration")
        ax.legend()
    axes[0].set_ylabel("trials")
    fig.suptitle("Fig. 4. Duration ratios of the primitive elements")
    return fig


def plot_r_phi_vs_delta_phi(durations: pd.DataFrame, n_participants: int = 2) -> Figure:
    """Paper Fig. 5: R_Φ against ΔΦ, all trials (a, b) and single participants (c, d).

    (c, d) overlay, per task, the ``n_participants`` participants with most trials, so the
    individual differences the paper points out (§4.1) show side by side.
    """
    fig = Figure(figsize=(11, 7), layout="constrained")
    axes = fig.subplots(2, 2)
    ok = durations[np.isfinite(durations["r_phi"].to_numpy(dtype=float))]
    for col, task in enumerate(TASKS):
        rows = ok[ok["task"] == task]
        top, bottom = axes[0, col], axes[1, col]
        top.set_title(f"({'ab'[col]}) {TASK_TITLES[task]}, all participants")
        bottom.set_title(f"({'cd'[col]}) {TASK_TITLES[task]}, single participants")
        if rows.empty:
            _no_data(top, "trials")
            _no_data(bottom, "trials")
            continue
        top.scatter(np.degrees(rows["delta_phi_rad"].to_numpy(dtype=float)), rows["r_phi"],
                    s=6, alpha=0.4, color="tab:blue")
        for who in rows["participant"].value_counts().index[:n_participants]:
            mine = rows[rows["participant"] == who]
            bottom.scatter(np.degrees(mine["delta_phi_rad"].to_numpy(dtype=float)),
                           mine["r_phi"], s=10, alpha=0.7, label=f"participant {who}")
        bottom.legend(fontsize=8)
        for ax in (top, bottom):
            ax.set_xlabel("ΔΦ (deg)")
            ax.set_ylabel("R_Φ")
    fig.suptitle("Fig. 5. R_Φ against the swivel-angle change ΔΦ")
    return fig


def plot_r_phi_vs_r_d(durations: pd.DataFrame, bands: pd.DataFrame,
                      saturation: pd.DataFrame | None = None) -> Figure:
    """Paper Fig. 6: R_Φ against R_d (eq. 7), whole movement and per phase, both tasks.

    Scatter of the trials, the fitted quantile band (lo–hi shaded, median line) and the
    saturation R_d (dashed vertical line, its bootstrap interval shaded) where fitted.
    """
    fig = Figure(figsize=(13, 7.5), layout="constrained")
    axes = fig.subplots(2, 3, sharey=True)
    letters = iter("abcdef")
    for row, task in enumerate(TASKS):
        for col, scope in enumerate(SCOPES):
            ax = axes[row, col]
            x_col, y_col = SCOPE_RATIO_COLUMNS[scope]
            rows = durations[durations["task"] == task]
            x = rows[x_col].to_numpy(dtype=float)
            y = rows[y_col].to_numpy(dtype=float)
            keep = np.isfinite(x) & np.isfinite(y)
            ax.set_title(f"({next(letters)}) {TASK_TITLES[task]}, {SCOPE_TITLES[scope]}")
            if not keep.any():
                _no_data(ax, "trials")
                continue
            ax.scatter(x[keep], y[keep], s=5, alpha=0.3, color="0.35", label="trials")
            band = bands[(bands["task"] == task) & (bands["scope"].astype(str) == scope)]
            if not band.empty:
                band = band.sort_values("r_d")
                ax.fill_between(band["r_d"], band["lo"], band["hi"], color="tab:blue",
                                alpha=0.25, label="band (lo–hi)")
                ax.plot(band["r_d"], band["median"], color="tab:blue", label="median")
            if saturation is not None and not saturation.empty:
                sat = saturation[(saturation["task"] == task)
                                 & (saturation["scope"].astype(str) == scope)]
                if not sat.empty and np.isfinite(float(sat["saturation_r_d"].iloc[0])):
                    r = sat.iloc[0]
                    ax.axvline(float(r["saturation_r_d"]), color="tab:red", ls="--",
                               label=f"saturation R_d = {float(r['saturation_r_d']):.2f}")
                    if np.isfinite(float(r["saturation_r_d_lo"])):
                        ax.axvspan(float(r["saturation_r_d_lo"]), float(r["saturation_r_d_hi"]),
                                   color="tab:red", alpha=0.1)
            ax.set_xlabel({"whole": "R_d", "1": "R_d1", "2": "R_d2"}[scope])
            ax.set_ylabel({"whole": "R_Φ", "1": "R_Φ1", "2": "R_Φ2"}[scope])
            ax.legend(fontsize=7, loc="lower right")
    fig.suptitle("Fig. 6. R_Φ against R_d with the fitted bands and saturation")
    return fig


def plot_fitts(movements: pd.DataFrame, fitts: pd.DataFrame, default_width_m: float = 0.02
               ) -> Figure:
    """Fitts' law (eq. 8): T against log2(2A/W) per task, the fit and its 95 % interval.

    The line is the ``fitts`` table's a + b·ID; the shaded band is the 95 % confidence band
    of the least-squares line through the plotted trials (statsmodels OLS).
    """
    fig = Figure(figsize=(11, 4), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, task, letter in zip(axes, TASKS, "ab", strict=True):
        rows = movements[(movements["task"] == task) & (movements["status"] == "ok")]
        ax.set_title(f"({letter}) {TASK_TITLES[task]}")
        if rows.empty:
            _no_data(ax, "movements")
            continue
        width = (rows["target_width_m"].astype(float).fillna(default_width_m).to_numpy()
                 if "target_width_m" in rows else np.full(len(rows), default_width_m))
        ident = index_of_difficulty(rows["A_m"].to_numpy(dtype=float), width)
        ax.scatter(ident, rows["T_s"], s=6, alpha=0.35, color="0.35", label="trials")
        fit = fitts[(fitts["task"] == task)]
        if not fit.empty and np.isfinite(float(fit["a"].iloc[0])):
            r = fit.iloc[0]
            grid = np.linspace(ident.min(), ident.max(), 50)
            label = (f"T = {float(r['a']):.3f} + {float(r['b']):.3f}·ID"
                     f"  (R² {float(r['r2']):.2f})")
            ax.plot(grid, float(r["a"]) + float(r["b"]) * grid, color="tab:blue", label=label)
            if len(ident) > 2:
                design = np.column_stack([np.ones_like(ident), ident])
                ols = sm.OLS(rows["T_s"].to_numpy(dtype=float), design).fit()
                band = ols.get_prediction(np.column_stack([np.ones_like(grid), grid]))
                lo, hi = band.conf_int(alpha=0.05).T
                ax.fill_between(grid, lo, hi, color="tab:blue", alpha=0.25,
                                label="95 % confidence band of the line")
        ax.set_xlabel("index of difficulty log2(2A/W) (bit)")
        ax.set_ylabel("movement time T (s)")
        ax.legend(fontsize=8)
    fig.suptitle("Fitts' law (eq. 8)")
    return fig


def plot_rula_series(series: dict[str, pd.DataFrame], boundary: float | None = None,
                     title: str = "Fig. 10. RULA scores over the handover",
                     x_label: str = "frame") -> Figure:
    """Paper Fig. 10: RULA upper arm, forearm, wrist and total over time.

    Parameters
    ----------
    series
        ``{"human": scores, "hmp": scores, "mtpe": scores}``, each with the RULA score
        columns (:data:`pipeline.evaluation.rula.SCORE_COLUMNS`), one row per sample, and an
        optional ``x`` column (else the row number is used).
    boundary
        Where the pick-up ends and the delivery begins (dotted vertical line), if both.
    """
    fig = Figure(figsize=(11, 7), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    for ax, (column, label) in zip(axes.ravel(), RULA_PANELS, strict=True):
        for name, scores in series.items():
            x = scores["x"] if "x" in scores else np.arange(len(scores))
            ax.step(x, scores[column], where="post", color=SERIES_COLOURS.get(name),
                    label=SERIES_LABELS.get(name, name), lw=1.4)
        if boundary is not None:
            ax.axvline(boundary, color="0.5", ls=":")
        ax.set_title(label)
        ax.set_ylabel("RULA score")
        ax.yaxis.get_major_locator().set_params(integer=True)
    for ax in axes[1]:
        ax.set_xlabel(x_label)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    return fig


def plot_joint_trajectories(t_s: dict[str, np.ndarray], q_rad: dict[str, np.ndarray],
                            title: str = "Fig. 12. The first four joint trajectories") -> Figure:
    """Paper Fig. 12: joints 1–4 of each planner; the area between joints 1 and 3 shaded.

    Parameters
    ----------
    t_s, q_rad
        Per planner (``"hmp"``, ``"mtpe"``): time (N,) in s and joints (N, 7) in rad.
    """
    names = list(q_rad)
    fig = Figure(figsize=(11, 3.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(names), sharey=True))
    for ax, name, letter in zip(axes, names, "abcd", strict=False):
        q = np.degrees(np.asarray(q_rad[name])[:, :4])
        t = np.asarray(t_s[name])
        for j in range(4):
            ax.plot(t, q[:, j], label=f"joint {j + 1}")
        ax.fill_between(t, q[:, 0], q[:, 2], color="tab:purple", alpha=0.15,
                        label="between joints 1 and 3")
        ax.set_title(f"({letter}) {SERIES_LABELS.get(name, name)}")
        ax.set_xlabel("t (s)")
    axes[0].set_ylabel("joint angle (deg)")
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    return fig


def plot_speed_segments(frames: pd.DataFrame, segments: pd.DataFrame,
                        t_peak_s: float | None = None, title: str = "") -> Figure:
    """One trial's speeds |dP/dt|, |dΦ/dt|, hand angular speed, primitive segments shaded.

    Parameters
    ----------
    frames
        ``arm_frames`` rows of the trial (``t_s, p_speed_mps, phi_speed_radps,
        o_speed_radps``).
    segments
        Its ``segments`` rows (``scope, primitive, t_start_s, t_end_s``); the per-phase
        scopes are shaded when present, else the whole movement.
    t_peak_s
        The phase boundary (peak fingertip speed), drawn as a vertical line.
    """
    fig = Figure(figsize=(10, 4), layout="constrained")
    ax = fig.subplots()
    ax.plot(frames["t_s"], frames["p_speed_mps"], label="|dP/dt| (m/s)", color="black")
    ax.plot(frames["t_s"], frames["phi_speed_radps"], label="|dΦ/dt| (rad/s)", color="tab:blue")
    ax.plot(frames["t_s"], frames["o_speed_radps"], label="|ω| hand (rad/s)", color="tab:green")
    scoped = segments[segments["scope"].astype(str).isin(PHASES)]
    shown = scoped if not scoped.empty else segments[segments["scope"] == "whole"]
    kinds = sorted(shown["primitive"].unique().tolist())
    palette = dict(zip(kinds, ("#fdd49e", "#c7e9c0", "#c6dbef", "#dadaeb", "#fcbba1",
                               "#d9d9d9", "#fff7bc"), strict=False))
    for kind in kinds:
        for _, seg in shown[shown["primitive"] == kind].iterrows():
            ax.axvspan(seg["t_start_s"], seg["t_end_s"], color=palette[kind], alpha=0.7,
                       label=kind)
    if t_peak_s is not None:
        ax.axvline(t_peak_s, color="tab:red", ls="--", label="phase boundary (peak speed)")
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    ax.legend(unique.values(), unique.keys(), fontsize=8, ncol=2)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("speed")
    ax.set_title(title)
    return fig


def plot_hamp_frequency_bars(hamp_frequencies: pd.DataFrame, task: str, n: int = 8) -> Figure:
    """HAMP frequency bars of one task, whole movement and each phase."""
    fig = Figure(figsize=(13, 3.4), layout="constrained")
    axes = fig.subplots(1, 3)
    for ax, scope, colour in zip(axes, SCOPES,
                                 ("tab:blue", "tab:orange", "tab:green"), strict=True):
        _hamp_bars(ax, _top(hamp_frequencies, task, scope, n),
                   f"{TASK_TITLES.get(task, task)}, {SCOPE_TITLES[scope]}", colour)
    return fig


def plot_quality(trial_quality: pd.DataFrame, movements: pd.DataFrame) -> Figure:
    """Data quality: trials failing each check, and how the analysed movement was chosen."""
    fig = Figure(figsize=(11, 3.8), layout="constrained")
    ax_checks, ax_selected = fig.subplots(1, 2)
    if trial_quality.empty:
        _no_data(ax_checks, "trial_quality")
    else:
        passed = trial_quality["passed"].astype(bool)
        counts = pd.DataFrame({"failed": (~passed).groupby(trial_quality["check"]).sum(),
                               "passed": passed.groupby(trial_quality["check"]).sum()})
        y = np.arange(len(counts))
        ax_checks.barh(y, counts["passed"], color="#c7e9c0", label="passed")
        ax_checks.barh(y, counts["failed"], left=counts["passed"], color="#fb6a4a",
                       label="failed")
        ax_checks.set_yticks(y, counts.index.tolist(), fontsize=8)
        ax_checks.set_xlabel("trials")
        ax_checks.set_title("Data-quality checks", fontsize=10)
        ax_checks.legend(fontsize=8)
    if movements.empty or "selected_by" not in movements:
        _no_data(ax_selected, "movements.selected_by")
    else:
        chosen = movements["selected_by"].fillna("none (no movement)").astype(str)
        table = pd.crosstab(chosen, movements["task"].fillna("unknown").astype(str))
        left = np.zeros(len(table))
        for task in table.columns:
            ax_selected.barh(np.arange(len(table)), table[task], left=left, label=task)
            left += table[task].to_numpy()
        ax_selected.set_yticks(np.arange(len(table)), table.index.tolist(), fontsize=8)
        ax_selected.set_xlabel("trials")
        ax_selected.set_title("How the analysed movement was chosen", fontsize=10)
        ax_selected.legend(fontsize=8)
    return fig


#: Metrics drawn by :func:`plot_paired_distributions` (columns of comparison_trials.csv).
DISTRIBUTION_METRICS: tuple[tuple[str, str], ...] = (
    ("rula_mad_total", "mean |ΔRULA total|"), ("rula_corr_total", "r of RULA total"),
    ("swivel_rms_deg", "RMS ΔΦ (deg)"), ("phi_profile_distance", "Φ(t) profile distance"),
    ("p_profile_distance", "P(t) profile distance"), ("stretch_factor", "time stretch"))


def plot_paired_distributions(trials: pd.DataFrame,
                              metrics: tuple[tuple[str, str], ...] = DISTRIBUTION_METRICS
                              ) -> Figure:
    """HMP against MTPE over the held-out reaches: one box plot per task and metric.

    Parameters
    ----------
    trials
        ``comparison_trials.csv``: one row per trial and method (``task``, ``method``,
        ``status``, the metric columns); only ``ok`` rows are drawn, each as a dot over its
        method's box, the two dots of a trial joined by a grey line.
    metrics
        (column, axis label) pairs, one column of panels each.
    """
    tasks = [t for t in TASKS if t in set(trials.get("task", pd.Series(dtype=str)))] or [
        TASKS[0]]
    fig = Figure(figsize=(2.6 * len(metrics), 3.3 * len(tasks)), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(tasks), len(metrics), squeeze=False))
    ok = trials[trials["status"] == "ok"] if "status" in trials else trials.iloc[:0]
    methods = ("hmp", "mtpe")
    for row, task in enumerate(tasks):
        rows = ok[ok["task"] == task]
        wide = {m: rows[rows["method"] == m].set_index("trial_id") for m in methods}
        for col, (column, label) in enumerate(metrics):
            ax = axes[row, col]
            values = [wide[m][column].to_numpy(dtype=float) for m in methods]
            values = [v[np.isfinite(v)] for v in values]
            if not any(v.size for v in values):
                _no_data(ax, f"{TASK_TITLES.get(task, task)}: no {column}")
                continue
            box = ax.boxplot([v if v.size else [np.nan] for v in values], widths=0.5,
                             patch_artist=True, showfliers=False)
            for patch, m in zip(box["boxes"], methods, strict=True):
                patch.set_facecolor(SERIES_COLOURS[m])
                patch.set_alpha(0.35)
            both = wide["hmp"].index.intersection(wide["mtpe"].index)
            pairs = np.column_stack([wide[m].loc[both, column].to_numpy(dtype=float)
                                     for m in methods])
            for y in pairs:
                ax.plot([1, 2], y, color="0.6", lw=0.5, alpha=0.6)
            for k, (m, v) in enumerate(zip(methods, values, strict=True), start=1):
                ax.plot(np.full(v.size, k), v, "o", ms=3, color=SERIES_COLOURS[m])
            ax.set_xticks([1, 2], ["HMP", "MTPE"])
            ax.set_title(f"{TASK_TITLES.get(task, task)}: {label}", fontsize=9)
    fig.suptitle("Held-out reaches: HMP against MTPE (one dot per trial, pairs joined)")
    return fig
