"""End to end: `hamp synth` → `hamp run` → model file, against the planted truth (item 10).

One small data set (the demo design: 4 + 4 participants, 416 trials, zero marker noise) is
generated and analysed once per session; the same checks run on the generator's default
0.5 mm noise as a slow test (``-m slow``). Tolerances and why:

- T within 2 % per trial: the movement window's requirement (method.md) at zero noise
  (checked with noise too: the window is a fit of the whole speed profile).
- Fitts a, b within 5 % of an OLS fit of the *planted* per-trial durations on the planted
  index of difficulty: both fits see the same sampling noise, so the difference is the
  pipeline's own error (T and A estimates), not the data set's.
- The planted dominant HAMP of each phase is among the selected: the generator plants it
  with a frequency of at least 0.5, MPCSI must find it.
- R_Φ median within 0.02 of the same quantile fit on the planted per-trial (R_d, R_Φ): the
  pipeline's own error (per-trial R_Φ errors are ~0.003). Within 0.05 of the planted
  relation at every knot where the relation describes the data (see the test): the
  participant offsets (SD 0.03, four participants, each covering its own part of the R_d
  range) shift a local median by up to ~0.03 and the per-trial scatter (SD 0.03) over ~30
  trials per knot by ~0.01; 0.05 leaves room for both.
- Saturation R_d within 0.15 of the planted one: the bootstrap 95 % interval on 200 trials
  is about ±0.1 wide; and within 0.05 of the same fit on the planted per-trial values (the
  pipeline's own error; on the paper preset the two differ by at most 0.012).
- Swivel model terms within 5° of the planted ones: participant habit (SD 4°) and posture
  noise (SD 2.5°) over 250–400 postures; held-out RMS below 7° (≈ 1.5 × √(4² + 2.5²)).
"""

from __future__ import annotations

import json
from pathlib import Path

import duckdb
import numpy as np
import pandas as pd
import pytest

from pipeline.cli import main as hamp
from pipeline.config import BandsConfig
from pipeline.model import load_model
from pipeline.stages.durations import fit_band, fit_saturation
from pipeline.stages.ingest import trial_id_of

PHASE_COLUMNS = {"1": "r_d1", "2": "r_d2"}


@pytest.fixture(scope="session")
def demo_data(tmp_path_factory):
    """``demo_data(noise_mm)``: the demo set of seed 1 at that marker noise, made once."""
    made: dict[float, Path] = {}

    def make(noise_mm: float) -> Path:
        if noise_mm not in made:
            raw = tmp_path_factory.mktemp(f"demo-{noise_mm}") / "raw"
            assert hamp(["synth", "--out", str(raw), "--preset", "demo", "--seed", "1",
                         "--noise-mm", str(noise_mm), "--no-progress"]) == 0
            made[noise_mm] = raw
        return made[noise_mm]

    return make


@pytest.fixture(scope="session", params=[
    pytest.param(0.0, id="noise-0mm"),
    pytest.param(0.5, id="noise-0.5mm", marks=pytest.mark.slow),  # the generator's default
])
def recovered(request, demo_data, tmp_path_factory):
    noise_mm = request.param
    raw = demo_data(noise_mm)
    root = tmp_path_factory.mktemp(f"recovery-{noise_mm}")
    db, model = root / "hamp.duckdb", root / "model.json"
    assert hamp(["run", "--raw", str(raw), "--db", str(db), "--model", str(model),
                 "--no-progress"]) == 0
    truth = json.loads((raw / "ground_truth.json").read_text(encoding="utf-8"))
    trials = pd.DataFrame(truth["trials"])
    trials["trial_id"] = trials["path"].map(trial_id_of)
    return {"raw": raw, "db": db, "model_path": model, "model": load_model(model),
            "truth": truth, "trials": trials, "noise_mm": noise_mm}


def _table(recovered, name: str) -> pd.DataFrame:
    with duckdb.connect(str(recovered["db"]), read_only=True) as con:
        return con.execute(f"SELECT * FROM {name}").df()


def test_every_trial_analysed_and_T_within_2_percent(recovered):
    mv = _table(recovered, "movements").merge(recovered["trials"], on="trial_id",
                                              suffixes=("", "_true"))
    assert len(mv) == len(recovered["trials"]) and (mv["status"] == "ok").all()
    np.testing.assert_allclose(mv["T_s"], mv["T_s_true"], rtol=0.02)
    if recovered["noise_mm"] == 0:  # the peak of a noisy speed moves by a few frames
        np.testing.assert_allclose(mv["T1_s"], mv["T1_s_true"], rtol=0.02)
    assert recovered["model"]["provenance"]["n_trials"] == len(mv)


@pytest.mark.parametrize("task", ["pickup", "delivery"])
def test_fitts_within_5_percent_of_ols_on_planted_durations(recovered, task):
    t = recovered["trials"][recovered["trials"]["task"] == task]
    b_true, a_true = np.polyfit(t["fitts_id_bits"], t["T_s"], 1)
    fitts = recovered["model"]["tasks"][task]["fitts"]
    assert fitts["n"] == len(t) and fitts["W_m"] == pytest.approx(0.02)
    np.testing.assert_allclose([fitts["a"], fitts["b"]], [a_true, b_true], rtol=0.05)


@pytest.mark.parametrize("task", ["pickup", "delivery"])
@pytest.mark.parametrize("scope", ["whole", "1", "2"])
def test_planted_dominant_hamp_selected(recovered, task, scope):
    planted = recovered["truth"]["tasks"][task]["hamp_frequencies"][scope]
    dominant = max(planted, key=planted.get)
    phase = recovered["model"]["tasks"][task]["phases"][scope]
    assert dominant in phase["selected"], (dominant, phase["selected"])
    assert phase["hamp_frequencies"][dominant] == pytest.approx(planted[dominant], abs=0.05)


def _planted_relation(relation: dict, r_d: np.ndarray) -> np.ndarray:
    value = relation["r0"] + (relation["r_sat"] - relation["r0"]) * np.minimum(
        np.maximum(r_d, 0) / relation["r_d_sat"], 1.0)
    return np.clip(value, 0.2, 1.0)


@pytest.mark.parametrize("task", ["pickup", "delivery"])
@pytest.mark.parametrize("scope", ["1", "2"])
def test_r_phi_band_median_and_saturation_match_the_planted_relation(recovered, task, scope):
    relation = recovered["truth"]["tasks"][task]["r_phi_relations"][scope]
    band = recovered["model"]["tasks"][task]["phases"][scope]["r_phi_band"]
    knots, median = np.asarray(band["r_d"]), np.asarray(band["median"])
    assert len(knots) == min(12, band["n"] // 30) and band["status"] == "ok"
    # the pipeline's own error: the same fit on the planted per-trial (R_d, R_Φ)
    t = recovered["trials"][recovered["trials"]["task"] == task]
    r_d, r_phi = t[PHASE_COLUMNS[scope]].to_numpy(), t[f"r_phi{scope}"].to_numpy()
    ref_knots, ref = fit_band(r_d, r_phi, BandsConfig())
    np.testing.assert_allclose(median, np.interp(knots, ref_knots, ref[1]), atol=0.02)
    # the planted relation, where it describes the data: trials whose Φ window starts with a
    # late hand rotation get their R_Φ1 from that delay instead (ground truth `o_late`);
    # knots whose 30 nearest trials are a third or more of those are not held to it
    late = t["o_late"].to_numpy(dtype=bool)
    share = np.array([late[np.argsort(np.abs(r_d - k))[:30]].mean() for k in knots])
    described = share < 1 / 3 if scope == "1" else np.ones(knots.size, dtype=bool)
    assert described.sum() >= knots.size // 2
    np.testing.assert_allclose(median[described],
                               _planted_relation(relation, knots)[described], atol=0.05)
    assert np.all(np.asarray(band["lo"]) <= band["median"])
    assert np.all(np.asarray(band["median"]) <= band["hi"])
    assert knots[0] < relation["r_d_sat"] < knots[-1]
    assert band["saturation_r_d"] == pytest.approx(relation["r_d_sat"], abs=0.15)
    ref_sat = fit_saturation(r_d, r_phi, BandsConfig(n_bootstrap=20), (ref_knots[0],
                                                                      ref_knots[-1]))
    assert band["saturation_r_d"] == pytest.approx(ref_sat["saturation_r_d"], abs=0.05)


@pytest.mark.parametrize("task", ["pickup", "delivery"])
def test_swivel_model_and_ranges(recovered, task):
    planted = recovered["truth"]["tasks"][task]["swivel_model"]
    model = recovered["model"]["tasks"][task]
    sw = model["swivel_model"]
    fitted = np.degrees([sw["intercept_rad"], *sw["coefficients_rad"]])
    expected = [planted["intercept_deg"], planted["forward_deg"], planted["left_deg"],
                planted["up_deg"]]
    np.testing.assert_allclose(fitted, expected, atol=5.0)
    assert sw["heldout_rms_error_deg"] < 7.0
    people = pd.DataFrame.from_dict(recovered["truth"]["participants"], orient="index")
    people = people[people["task"] == task]
    assert model["ranges"]["phi_M_rad"] == pytest.approx(people["phi_M_rad"].median(), rel=0.02)
    assert model["ranges"]["p_M_m"] == pytest.approx(people["p_M_m"].median(), rel=0.02)
    assert model["status"] == "ok" and model["reasons"] == []


def test_rerun_skips_every_stage_and_keeps_the_model(recovered, capsys):
    before = recovered["model"]["content_sha256"]
    out_model = Path(recovered["model_path"]).with_name("model2.json")
    assert hamp(["run", "--raw", str(recovered["raw"]), "--db", str(recovered["db"]),
                 "--model", str(out_model), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert printed.count("skipped (inputs unchanged)") == 7
    assert load_model(out_model)["content_sha256"] == before


def test_bad_data_gets_statuses_and_the_model_says_what_it_could_not_fit(demo_data, tmp_path,
                                                                          capsys):
    """Item 11 end to end: a participant with a single trial (Φ_M undefined), a task with too
    few trials to fit, and a file that cannot be read, in one data set."""
    source = demo_data(0.0)
    manifest = pd.read_csv(source / "manifest.csv", dtype=str)
    pickup = manifest[manifest["task"] == "pickup"]
    single = pickup[pickup["participant"] == "P01"].head(1)
    keep = pd.concat([pickup[pickup["participant"] != "P01"], single,
                      manifest[manifest["task"] == "delivery"].head(3)])
    root = tmp_path / "raw"
    root.mkdir()
    for folder in {p.split("/")[0] for p in keep["path"]}:
        (root / folder).symlink_to(source / folder)
    (root / "broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n", encoding="utf-8")
    broken = pd.DataFrame([{"path": "broken.bvh", "participant": "P09", "task": "pickup",
                            "start_id": "0", "target_id": "1", "repetition": "1",
                            "target_width_m": ""}])
    pd.concat([keep, broken]).to_csv(root / "manifest.csv", index=False)
    db, model_path = tmp_path / "hamp.duckdb", tmp_path / "model.json"
    # the folders are links to the generated set elsewhere: reading them needs the flag
    assert hamp(["run", "--raw", str(root), "--db", str(db), "--model", str(model_path),
                 "--no-progress", "--allow-outside-raw"]) == 0
    printed = capsys.readouterr().out
    model = load_model(model_path)
    assert model["provenance"]["n_skipped"] == 1 and "1 skipped" in printed
    with duckdb.connect(str(db), read_only=True) as con:
        status = con.execute("SELECT status FROM durations WHERE participant = 'P01'"
                             ).fetchall()
    assert status == [("single_trial",)]
    delivery = model["tasks"]["delivery"]
    assert delivery["status"] == "insufficient_data" and delivery["fitts"]["a"] is None
    assert any(r.startswith("fitts: 3 ok trials") for r in delivery["reasons"])
    assert all(p["r_phi_band"]["saturation_r_d"] is None
               for p in delivery["phases"].values())
    assert "delivery: insufficient_data" in printed
    assert model["tasks"]["pickup"]["status"] == "ok"
