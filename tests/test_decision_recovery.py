"""End to end: Fig. 8's decision thresholds recovered from `hamp synth` data (both forms).

Two small data sets (the demo design, 4 + 4 participants, 416 trials, the generator's
default 0.5 mm noise, seed 1), each generated and analysed once per module:

- ``step``: Fig. 8's switch planted (docs/method.md §Decision thresholds). Delivery: the
  whole movement at R_d = 1.6, phase 1 at 1.5, phase 2 at 1.7; pick-up: phase 1 at 1.0
  (R_Φ1 0.85 → 1), phase 2 at 0.6 to R_Φ2 = 0.8, which never lasts the phase. Phase
  thresholds are estimated among the movements below the whole-movement one; below 1.6 a
  phase-2 movement whose Φ does not last has R_d2 ≈ R_d < 1.6 (both ratios low, x ≈ 1/2),
  so a phase threshold above the whole one leaves a gap of data (here 1.6–1.7, 0.05 of
  error at most), and 1.5 + 1.7 ≥ 2 × 1.6 keeps both phases from lasting below 1.6 (which
  would be a second way to a ΦPO whole movement).
- ``smooth``: today's rise-then-plateau, with the R_Φ scatter reduced (trial SD 0.01, no
  participant offsets) and no late hand rotations, so that whether Φ lasts a phase depends
  on R_dk and T_k alone and the planted threshold is sharp: the R_dk where
  r0 + (r_sat − r0)·R_dk/r_d_sat reaches 1 − min_segment_s/T_k (T_k = the median planted
  T/2), in closed form; for the whole movement the smallest R_d at which both noise-free
  planted phases leave less than min_segment_s without Φ (the generator's own fixed point,
  :func:`pipeline.synth.motion.solve_phase_ratios`). Delivery phase 1 saturates at 1.2 so
  that its threshold (1.08) lies below the whole movement's (1.59).

Tolerances: decision thresholds within 0.1 of the planted ones. On seeds 1–4 the largest
error was 0.084 (step, delivery phase 1: ~140 movements below 1.6, of which ~25 with Φ
lasting) and 0.044 (smooth). The hinge's saturation (the rise-then-plateau break) within
0.15 of the planted r_d_sat where the planted relation is continuous (as in
tests/test_recovery.py); on the step data it is 0.1–0.55 too high (reported, not tested).
"""

from __future__ import annotations

import json
from pathlib import Path

import duckdb
import numpy as np
import pandas as pd
import pytest

from pipeline.cli import main as hamp
from pipeline.model import load_model
from pipeline.synth.motion import solve_phase_ratios

VARIANTS = {
    "step": ["delivery.r_phi1.form=step", "delivery.r_phi1.r_d_sat=1.5",
             "delivery.r_phi2.form=step", "delivery.r_phi2.r_d_sat=1.7",
             "delivery.whole_step_r_d=1.6", "pickup.r_phi1.form=step",
             "pickup.r_phi2.form=step"],
    "smooth": ["delivery.r_phi1.r_d_sat=1.2"] + [
        f"{task}.{key}" for task in ("pickup", "delivery")
        for key in ("r_phi_trial_sd=0.01", "r_phi_participant_sd=0", "o_late_probability=0")],
}
TOLERANCE_R_D = 0.1
HINGE_TOLERANCE_R_D = 0.15


def _analysed(variant: str, root: Path) -> dict:
    raw = root / "raw"
    sets = [arg for item in VARIANTS[variant] for arg in ("--set", item)]
    assert hamp(["synth", "--out", str(raw), "--preset", "demo", "--seed", "1",
                 "--no-progress", *sets]) == 0
    db, model = root / "hamp.duckdb", root / "model.json"
    assert hamp(["run", "--raw", str(raw), "--db", str(db), "--model", str(model),
                 "--no-progress"]) == 0
    with duckdb.connect(str(db), read_only=True) as con:
        sat = con.execute("SELECT * FROM r_phi_saturation").df()
    truth = json.loads((raw / "ground_truth.json").read_text(encoding="utf-8"))
    return {"sat": sat.set_index(["task", "scope"]), "truth": truth,
            "model": load_model(model)}


@pytest.fixture(scope="module")
def step(tmp_path_factory):
    return _analysed("step", tmp_path_factory.mktemp("decision-step"))


@pytest.fixture(scope="module")
def smooth(tmp_path_factory):
    return _analysed("smooth", tmp_path_factory.mktemp("decision-smooth"))


def _planted_smooth_thresholds(truth: dict, task: str) -> dict[str, float | None]:
    """The planted R_d from which Φ lasts each scope (module docstring), None if never."""
    relations = truth["tasks"][task]["r_phi_relations"]
    t_s = np.array([r["T_s"] for r in truth["trials"] if r["task"] == task])
    min_segment_s = truth["planted"]["min_segment_s"]
    t_k = float(np.median(t_s)) / 2
    level = 1 - min_segment_s / t_k
    out: dict[str, float | None] = {}
    for k in ("1", "2"):
        r = relations[k]
        out[k] = (r["r_d_sat"] * (level - r["r0"]) / (r["r_sat"] - r["r0"])
                  if r["r0"] < level <= r["r_sat"] else None)
    r_d = np.linspace(0.01, 4.0, 4000)
    laws = [(relations[k]["r0"], relations[k]["r_sat"], relations[k]["r_d_sat"])
            for k in ("1", "2")]
    r1, r2, _ = solve_phase_ratios(r_d, laws[0], laws[1], 0.0, 0.0)
    lasts = ((1 - r1) * t_k < min_segment_s) & ((1 - r2) * t_k < min_segment_s)
    out["whole"] = float(r_d[np.argmax(lasts)]) if lasts.any() else None
    return out


@pytest.mark.parametrize(("task", "scope"), [("delivery", "whole"), ("delivery", "1"),
                                             ("delivery", "2"), ("pickup", "1")])
def test_planted_steps_are_found_within_0_1(step, task, scope):
    relation = step["truth"]["tasks"][task]["r_phi_relations"][scope]
    assert relation["relation_form"] == "step"
    row = step["sat"].loc[(task, scope)]
    assert row["decision_status"] == "ok"
    assert row["decision_r_d"] == pytest.approx(relation["decision_r_d"], abs=TOLERANCE_R_D)
    band = step["model"]["tasks"][task]["phases"][scope]["r_phi_band"]
    assert band["decision_r_d"] == pytest.approx(row["decision_r_d"], rel=1e-9)
    lo, hi = band["decision_r_d_ci95"]
    assert lo <= band["decision_r_d"] <= hi


def test_a_step_to_0_8_and_its_whole_movement_have_no_switch(step):
    """Pick-up phase 2 steps to R_Φ2 = 0.8: 0.2·T2 ≈ 0.1 s without Φ survives the
    segmentation, Φ never lasts the phase, nor (so) the whole movement."""
    for scope in ("whole", "2"):
        row = step["sat"].loc[("pickup", scope)]
        assert row["decision_status"] == "no_switch" and pd.isna(row["decision_r_d"])
        band = step["model"]["tasks"]["pickup"]["phases"][scope]["r_phi_band"]
        assert band["decision_status"] == "no_switch" and band["decision_r_d"] is None


def test_phase_thresholds_are_estimated_below_the_whole_movement_one(step):
    sat = step["sat"]
    whole = sat.loc[("delivery", "whole")]
    for scope in ("1", "2"):
        assert sat.loc[("delivery", scope), "decision_n"] < whole["decision_n"] == 200
    assert sat.loc[("pickup", "1"), "decision_n"] == 216  # no whole-movement threshold


@pytest.mark.parametrize(("task", "scope"), [("delivery", "whole"), ("delivery", "1")])
def test_smooth_thresholds_are_found_within_0_1(smooth, task, scope):
    planted = _planted_smooth_thresholds(smooth["truth"], task)[scope]
    assert planted is not None
    row = smooth["sat"].loc[(task, scope)]
    assert row["decision_status"] == "ok"
    assert row["decision_r_d"] == pytest.approx(planted, abs=TOLERANCE_R_D)


def test_smooth_scopes_where_phi_does_not_last_have_no_switch(smooth):
    """Pick-up phase 2 saturates at 0.8 (so the whole movement never has Φ throughout);
    delivery phase 2 reaches its threshold (1.50) about where the whole movement does
    (1.59): below the latter almost no movement has Φ lasting phase 2."""
    for task, scope in (("pickup", "2"), ("pickup", "whole"), ("delivery", "2")):
        assert smooth["sat"].loc[(task, scope), "decision_status"] == "no_switch"
    assert _planted_smooth_thresholds(smooth["truth"], "pickup")["2"] is None
    pickup_1 = smooth["sat"].loc[("pickup", "1")]  # 1.0 + noise from R_d1 ≈ 0.42 on
    assert pickup_1["decision_status"] == "ok"
    assert pickup_1["decision_n_phi_lasts"] >= 0.95 * pickup_1["decision_n"]


@pytest.mark.parametrize(("task", "scope"), [("delivery", "1"), ("delivery", "2"),
                                             ("pickup", "1"), ("pickup", "2")])
def test_the_hinge_finds_a_continuous_saturation_within_0_15(smooth, task, scope):
    relation = smooth["truth"]["tasks"][task]["r_phi_relations"][scope]
    assert "relation_form" not in relation  # the smooth default
    row = smooth["sat"].loc[(task, scope)]
    assert row["status"] == "ok"
    assert row["saturation_r_d"] == pytest.approx(relation["r_d_sat"], abs=HINGE_TOLERANCE_R_D)
