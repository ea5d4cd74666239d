"""``hamp compare --all``: the paired statistics, the placement fit, the files, failures kept."""

from __future__ import annotations

import csv
import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from pipeline.cli import main
from pipeline.errors import PlanningError
from pipeline.evaluation import human
from pipeline.evaluation.compare import (
    PLACEMENT_FORWARD_M,
    PLACEMENT_SCALES,
    PLACEMENT_UP_M,
    DexterousRegion,
    fit_placement,
    in_dexterous_region,
    paired_statistic,
    paired_statistics,
    reach_points,
)
from pipeline.evaluation.human import TRIAL_COLUMNS, heldout_summary, trial_rows

L_R = 0.82  # the iiwa's shoulder–wrist length d3 + d5 (m)
D3, D5 = 0.42, 0.40


# --- paired statistics against numpy / scipy on planted numbers --------------------------

def test_paired_statistic_against_numpy_and_scipy() -> None:
    """Median by numpy, interval by scipy.stats.bootstrap (another resampler), p by
    scipy.stats.wilcoxon: the same numbers within the bootstrap's Monte-Carlo error."""
    rng = np.random.default_rng(42)
    d = np.round(rng.normal(0.4, 1.0, 25), 2)
    out = paired_statistic(d, seed=3)
    assert out["n_pairs"] == 25 and out["reason"] is None
    assert out["median_diff"] == pytest.approx(float(np.median(d)), abs=1e-12)
    ref = stats.bootstrap((d,), np.median, n_resamples=10_000, method="percentile",
                          confidence_level=0.95, rng=np.random.default_rng(7))
    spacing = float(np.median(np.diff(np.sort(d))))  # one order statistic of the median
    assert out["ci_lo"] == pytest.approx(ref.confidence_interval.low, abs=3 * spacing + 0.02)
    assert out["ci_hi"] == pytest.approx(ref.confidence_interval.high, abs=3 * spacing + 0.02)
    assert out["ci_lo"] <= out["median_diff"] <= out["ci_hi"]
    assert out["p_value"] == pytest.approx(float(stats.wilcoxon(d).pvalue), rel=1e-12)
    # the same seed gives the same interval
    assert paired_statistic(d, seed=3)["ci_lo"] == out["ci_lo"]


def test_wilcoxon_exact_value_by_hand() -> None:
    """Six positive differences: the signed-rank statistic's exact two-sided p is 2/2⁶."""
    out = paired_statistic([0.5, 1.0, 1.5, 2.0, 2.5, 3.0])
    assert out["p_value"] == pytest.approx(2 / 64, abs=1e-12)
    assert out["median_diff"] == pytest.approx(1.75)


@pytest.mark.parametrize(("d", "n_pairs", "median", "has_ci", "reason"), [
    ([0.0] * 8, 8, 0.0, True, "all differences are zero"),
    ([0.0, 0.0, 1.0, -2.0, 0.5], 5, 0.0, True, "3 non-zero difference(s), fewer than 6"),
    ([1.5], 1, 1.5, False, "one pair"),
    ([], 0, None, False, "no trial"),
    ([np.nan, np.inf, 2.0], 1, 2.0, False, "one pair"),
    ([1e-16, -2e-16, 0.0, 3e-17, -1e-16, 2e-16, 1e-16], 7, 0.0, True,
     "all differences are zero"),  # rounding of equal numbers is no difference
])
def test_paired_statistic_says_why_a_number_is_missing(d: list[float], n_pairs: int,
                                                       median: float | None, has_ci: bool,
                                                       reason: str) -> None:
    out = paired_statistic(d)
    assert out["n_pairs"] == n_pairs and out["median_diff"] == median
    assert out["p_value"] is None and reason in out["reason"]
    assert (out["ci_lo"] is not None) == has_ci


def _planted_trials() -> pd.DataFrame:
    """Eight trials: HMP = MTPE − 1 + noise on swivel; trial t7's MTPE was not planned."""
    rows = []
    rng = np.random.default_rng(0)
    for i in range(8):
        base = 30.0 + 5 * i
        noise = rng.normal(0.0, 0.2)
        rows.append({"trial_id": f"t{i}", "task": "delivery", "method": "hmp", "status": "ok",
                     "swivel_rms_deg": base - 1.0 + noise, "rula_corr_total": np.nan
                     if i == 0 else 0.5})
        rows.append({"trial_id": f"t{i}", "task": "delivery", "method": "mtpe",
                     "status": "ok" if i < 7 else "not_planned",
                     "swivel_rms_deg": base if i < 7 else np.nan,
                     "rula_corr_total": 0.5})
    return pd.DataFrame(rows)


def test_paired_statistics_pair_by_trial_and_leave_out_unplanned() -> None:
    trials = _planted_trials()
    out = paired_statistics(trials, ("swivel_rms_deg", "rula_corr_total"), seed=1)
    hmp = trials[trials["method"] == "hmp"].set_index("trial_id")["swivel_rms_deg"]
    mtpe = trials[trials["method"] == "mtpe"].set_index("trial_id")["swivel_rms_deg"]
    d = (hmp - mtpe).iloc[:7].to_numpy()  # t7 has no MTPE plan
    s = out["swivel_rms_deg"]
    assert s["n_pairs"] == 7
    assert s["median_diff"] == pytest.approx(float(np.median(d)), abs=1e-12)
    assert s["p_value"] == pytest.approx(float(stats.wilcoxon(d).pvalue), rel=1e-12)
    assert s["median_hmp"] == pytest.approx(float(np.median(hmp.iloc[:7])))
    corr = out["rula_corr_total"]  # t0's HMP correlation is NaN: 6 pairs, all zero
    assert corr["n_pairs"] == 6 and corr["p_value"] is None and "zero" in corr["reason"]


# --- the dexterous region and the placement fit ------------------------------------------

def _alpha_deg(r: float) -> float:
    """Angle at the shoulder between the upper arm and SW (law of cosines), degrees."""
    return float(np.degrees(np.arccos((D3**2 + r**2 - D5**2) / (2 * D3 * r))))


@pytest.mark.parametrize(("theta_deg", "r", "inside"), [
    (90.0, 0.60, True),     # horizontal, elbow half bent
    (90.0, 0.82, False),    # a straight arm (q4 = 0 < 20°)
    (90.0, 0.45, False),    # elbow beyond 110°: |SW|(110°) = 0.4706 m
    (150.0, 0.50, True),    # θ − α = 150 − 50.6 = 99.4° ≤ 110°
    (165.0, 0.75, False),   # θ − α = 165 − 23.2 = 141.8°: joint 2 cannot lower the arm
    (180.0, 0.60, False),   # on the joint-1 axis
    (10.0, 0.60, False),    # within 15° of the joint-1 axis
])
def test_dexterous_region_by_hand(theta_deg: float, r: float, inside: bool) -> None:
    t = np.radians(theta_deg)
    sw = r * np.array([np.sin(t), 0.0, np.cos(t)])
    assert bool(in_dexterous_region(sw)) is inside
    if theta_deg in (150.0, 165.0):
        assert _alpha_deg(r) == pytest.approx(50.6 if r == 0.5 else 23.2, abs=0.1)
    lo, hi = DexterousRegion().radii_m()
    assert lo == pytest.approx(np.sqrt(D3**2 + D5**2 + 2 * D3 * D5 * np.cos(np.radians(110))))
    assert hi == pytest.approx(np.sqrt(D3**2 + D5**2 + 2 * D3 * D5 * np.cos(np.radians(20))))


def _planted_workspace() -> np.ndarray:
    """Six radial robot reaches (m, shoulder frame) from 1 cm inside the smallest |SW| to
    1 cm inside the largest, forward, back, left, right, up-forward, up-back: any other
    scale, or any shift, pushes one of them out of the region."""
    lo, hi = DexterousRegion().radii_m()
    dirs = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0.6, 0, 0.8],
                     [-0.6, 0, 0.8]], dtype=float)
    return np.stack([(lo + 0.01) * dirs, (hi - 0.01) * dirs], axis=1)


@settings(max_examples=25, deadline=None)
@given(scale=st.sampled_from(PLACEMENT_SCALES), forward=st.sampled_from(PLACEMENT_FORWARD_M),
       up=st.sampled_from(PLACEMENT_UP_M))
def test_fit_recovers_a_planted_placement(scale: float, forward: float, up: float) -> None:
    """Human offsets x made from the planted workspace by the inverse mapping
    x = (W − c) / (s L_r): the fit finds s and c again, and every reach is inside."""
    sw = _planted_workspace()
    assert in_dexterous_region(reach_points(sw)).all()
    offset = np.array([forward, 0.0, up])
    x = (sw - offset) / (scale * L_R)
    fit = fit_placement(x)
    assert fit.scale == pytest.approx(scale)
    np.testing.assert_allclose(fit.offset_m, offset, atol=1e-12)
    assert (fit.n_reaches, fit.n_inside) == (6, 6)
    unfitted = in_dexterous_region(reach_points(x * L_R)).all(axis=1).sum()
    assert fit.n_inside_unfitted == unfitted


def test_fit_keeps_a_workspace_that_is_already_inside() -> None:
    fit = fit_placement(_planted_workspace() / L_R)
    assert (fit.scale, fit.offset_m) == (1.0, (0.0, 0.0, 0.0))
    assert fit.n_inside == fit.n_inside_unfitted == 6


def test_fit_takes_the_least_change_among_ties() -> None:
    """A short reach 2 cm inside the smallest |SW|, straight forward: scaling down cannot
    help, moving up 5 cm leaves it at 0.453 m < 0.471 m; moving it 5 cm forward is the
    smallest change that works (|c| / L_r = 0.061), though many larger ones work too."""
    lo, _ = DexterousRegion().radii_m()
    x = np.array([[[lo - 0.02, 0.0, 0.0], [lo - 0.02, 0.01, 0.0]]]) / L_R
    fit = fit_placement(x)
    assert fit.n_inside == 1 and fit.n_inside_unfitted == 0
    assert fit.scale == 1.0
    np.testing.assert_allclose(fit.offset_m, [0.05, 0.0, 0.0], atol=1e-12)


def test_fit_raises_a_hanging_start() -> None:
    """Reaches from a hanging arm (0.9 arm lengths, 15° forward of straight down) to the
    front: none is inside unfitted, all are once the shoulder is placed."""
    start = 0.9 * np.array([np.sin(np.radians(15)), 0.0, -np.cos(np.radians(15))])
    targets = np.array([[0.6, y, z] for y in (-0.2, 0.0, 0.2) for z in (-0.2, 0.0, 0.2)])
    x = np.stack([np.broadcast_to(start, targets.shape), targets], axis=1)
    fit = fit_placement(x)
    assert fit.n_inside_unfitted == 0 and fit.n_inside == len(targets)
    placed = np.asarray(fit.offset_m) + fit.scale * L_R * reach_points(x)
    r = np.linalg.norm(placed, axis=-1)
    theta = np.degrees(np.arccos(placed[..., 2] / r))
    alpha = np.degrees(np.arccos((D3**2 + r**2 - D5**2) / (2 * D3 * r)))
    lo, hi = DexterousRegion().radii_m()
    assert ((r >= lo) & (r <= hi) & (theta - alpha <= 110.0)).all()
    assert fit.offset_m[2] > 0  # raised


# --- rows of a compared trial ------------------------------------------------------------

def test_a_method_that_cannot_plan_is_a_row_with_its_reason() -> None:
    from pipeline.evaluation.compare import compare_human_trial
    from tests.evaluation.test_compare import reach
    from tests.paper_model import paper_model

    run = compare_human_trial(reach(), paper_model(), "delivery", seed=0)
    only_hmp = dataclasses.replace(run, plans={"hmp": run.plans["hmp"]},
                                   mapping={**run.mapping, "not_planned": {"mtpe": "planted"}})
    rows = pd.DataFrame(trial_rows(only_hmp, "D90", True), columns=list(TRIAL_COLUMNS))
    assert list(rows["method"]) == ["hmp", "mtpe"]
    assert list(rows["status"]) == ["ok", "not_planned"]
    assert rows.loc[1, "reason"] == "planted"
    hmp = rows.iloc[0]
    duration = run.plans["hmp"].t_s[-1] - run.plans["hmp"].t_s[0]
    assert hmp["duration_ratio"] == pytest.approx(duration / (reach().t_s[-1]))
    assert hmp["stretch_factor"] == run.plans["hmp"].info["stretch_factor"]
    summary = heldout_summary(rows, {}, seed=0)["tasks"]["delivery"]
    assert (summary["n_trials"], summary["n_paired"], summary["n_unpaired"]) == (1, 0, 1)
    assert summary["unpaired"][0]["reason"] == "planted"
    assert summary["mapping"]["n_mtpe_not_planned"] == 1


# --- the command on a small held-out set -------------------------------------------------

def small_heldout(raw: Path, out: Path, per_participant: int) -> Path:
    """A data-set root whose heldout/ keeps the first trials of each held-out person."""
    shutil.copytree(raw / "heldout", out / "heldout")
    with (raw / "heldout" / "manifest.csv").open(newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        fields, rows = reader.fieldnames, list(reader)
    kept: list[dict[str, str]] = []
    seen: dict[str, int] = {}
    for row in rows:
        seen[row["participant"]] = seen.get(row["participant"], 0) + 1
        if seen[row["participant"]] <= per_participant:
            kept.append(row)
    with (out / "heldout" / "manifest.csv").open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(fields or []))
        writer.writeheader()
        writer.writerows(kept)
    return out


SUMMARY_KEYS = {"median_diff", "ci_lo", "ci_hi", "p_value", "n_pairs", "reason"}
MAPPING_KEYS = {"n", "n_direct", "n_turned", "n_lifted", "n_unreachable", "placement"}


def test_compare_all_writes_both_files(analysed_set: dict[str, Path], tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    raw = small_heldout(analysed_set["raw"], tmp_path / "raw", per_participant=1)
    out = tmp_path / "cmp"
    code = main(["compare", "--all", "--db", str(analysed_set["db"]), "--model",
                 str(analysed_set["model"]), "--raw", str(raw), "--out", str(out)])
    text = capsys.readouterr()
    assert code == 0, text.err
    assert "compare: 100%" in text.err  # the progress bar, on stderr
    trials = pd.read_csv(out / "comparison_trials.csv")
    assert list(trials.columns) == list(TRIAL_COLUMNS)
    assert {"trial_id", "task", "method", "swivel_rms_deg", "rula_mad_total",
            "rula_corr_total", "phi_profile_distance", "p_profile_distance",
            "stretch_factor", "mapping_note"} <= set(trials.columns)
    assert len(trials) == 2 * 6  # 3 people × 1 trial × 2 tasks, both methods
    assert set(trials["method"]) == {"hmp", "mtpe"} and trials["held_out"].all()
    assert set(trials["participant"]) == {"P90", "P91", "P92", "D90", "D91", "D92"}
    summary = json.loads((out / "comparison_summary.json").read_text(encoding="utf-8"))
    for task in ("pickup", "delivery"):
        info = summary["tasks"][task]
        assert MAPPING_KEYS <= set(info["mapping"]) and info["mapping"]["n"] == 3
        assert info["n_trials"] == 3 and info["n_paired"] + info["n_unpaired"] == 3
        assert info["mapping"]["placement"]["fitted"] is True
        for metric in ("rula_mad_total", "rula_corr_total", "swivel_rms_deg",
                       "phi_profile_distance", "p_profile_distance", "stretch_factor"):
            assert SUMMARY_KEYS <= set(info["metrics"][metric])
            # three pairs at most: too few for the Wilcoxon test, said so
            assert info["metrics"][metric]["p_value"] is None
    assert "pickup:" in text.out and "median_diff" in text.out
    # planned in one process (the default used a pool of one per CPU): the same rows
    serial = tmp_path / "serial"
    assert main(["compare", "--all", "--task", "delivery", "--workers", "1", "--no-progress",
                 "--db", str(analysed_set["db"]), "--model", str(analysed_set["model"]),
                 "--raw", str(raw), "--out", str(serial)]) == 0
    pd.testing.assert_frame_equal(
        pd.read_csv(serial / "comparison_trials.csv"),
        trials[trials["task"] == "delivery"].reset_index(drop=True))


def test_compare_all_reports_a_trial_it_cannot_plan(analysed_set: dict[str, Path],
                                                    tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """The planner refuses one held-out trial: a row per method with the reason, left out of
    the pairs and counted, the other trials compared as usual."""
    raw = small_heldout(analysed_set["raw"], tmp_path / "raw", per_participant=1)
    planned = human.compare_human_trial
    refused: list[str] = []

    def refuse_first(h, model, task, seed=0, thresholds=None, placement=None):
        if task == "delivery" and not refused:
            refused.append(str(h.extra["trial_id"]))
            raise PlanningError("planted: start pose unreachable")
        return planned(h, model, task, seed, thresholds, placement)

    monkeypatch.setattr(human, "compare_human_trial", refuse_first)
    out = tmp_path / "cmp"
    assert main(["compare", "--all", "--task", "delivery", "--no-progress", "--workers", "1",
                 "--db",
                 str(analysed_set["db"]), "--model", str(analysed_set["model"]), "--raw",
                 str(raw), "--out", str(out)]) == 0
    trials = pd.read_csv(out / "comparison_trials.csv", keep_default_na=False)
    bad = trials[trials["trial_id"] == refused[0]]
    assert list(bad["method"]) == ["hmp", "mtpe"]
    assert set(bad["status"]) == {"unreachable"}
    assert bad["reason"].str.contains("planted: start pose unreachable").all()
    assert set(trials["task"]) == {"delivery"} and trials["trial_id"].nunique() == 3
    info = json.loads((out / "comparison_summary.json").read_text(encoding="utf-8")
                      )["tasks"]["delivery"]
    paired = int(trials[trials["status"] == "ok"].groupby("trial_id")["method"].nunique()
                 .eq(2).sum())
    assert paired >= 1 and info["n_paired"] == paired and info["n_unpaired"] == 3 - paired
    assert refused[0] in {r["trial_id"] for r in info["unpaired"]}
    assert info["mapping"]["n_unreachable"] >= 1
    assert all(m["n_pairs"] <= info["n_paired"] for m in info["metrics"].values())


def test_compare_all_needs_a_heldout_set(analysed_set: dict[str, Path], tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["compare", "--all", "--db", str(analysed_set["db"]), "--model",
                 str(analysed_set["model"]), "--raw", str(tmp_path), "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err
    assert "heldout" in err and "manifest.csv" in err and "no held-out set" in err
    code = main(["compare", "--all", "--trial", "x", "--db", str(analysed_set["db"]),
                 "--model", str(analysed_set["model"])])
    assert code == 2 and "not both" in capsys.readouterr().err
