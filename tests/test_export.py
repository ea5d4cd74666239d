"""Model export: keys, schema, determinism, tasks the data cannot support."""

from __future__ import annotations

import hashlib
import json

import duckdb
import numpy as np
import pandas as pd
import pytest

from pipeline import tables
from pipeline.config import Config, config_to_dict
from pipeline.errors import InputError, ModelError
from pipeline.export import build_model, export_model, read_model_tables
from pipeline.model import Model, load_model, validate_model
from pipeline.model.io import SCHEMA_VERSION
from pipeline.stages.durations import compute_r_phi_bands

PHASE_KEYS = {"hamp_frequencies", "connection_frequencies", "mpcsi", "selected",
                   "r_phi_band"}
BAND_KEYS = {"r_d", "lo", "median", "hi", "saturation_r_d"}


def _analysis_tables(n: int = 60, tasks: tuple[str, ...] = ("pickup", "delivery"),
                     decision_r_d: float | None = None) -> dict[str, pd.DataFrame]:
    """Small but complete analysis tables with known values.

    ``decision_r_d``: HAMPs whose Φ lasts every scope from that R_d on (a Fig. 8 step); None:
    no HAMPs, the decisions are ``insufficient_data``.
    """
    rng = np.random.default_rng(0)
    trials, movements, durations, fitts, terms, fits = [], [], [], [], [], []
    freq, conn, means = [], [], []
    for task in tasks:
        ids = [f"{task}{i:03d}" for i in range(n)]
        trials.append(pd.DataFrame({"trial_id": ids, "sha256": [hashlib.sha256(i.encode())
                                                                 .hexdigest() for i in ids],
                                    "status": "ok", "error": None, "task": task}))
        movements.append(pd.DataFrame({"trial_id": ids, "task": task, "status": "ok"}))
        r_d = rng.uniform(0.2, 3, n)
        durations.append(pd.DataFrame({
            "trial_id": ids, "participant": [f"p{i % 3}" for i in range(n)], "task": task,
            "status": "ok", "reason": None, "r_phi": 0.9 + 0.1 * np.minimum(r_d - 1.6, 0),
            "r_p": 0.97, "r_o": 0.95, "r_phi1": 1.0, "r_phi2": 0.7, "r_d": r_d, "r_d1": r_d,
            "r_d2": r_d, "phi_M_rad": [0.5, 0.7, 0.9][0] + 0.2 * (np.arange(n) % 3),
            "p_M_m": 0.4}))
        fitts.append({"task": task, "status": "ok", "reason": None, "a": 0.3625,
                      "b": 0.1325, "a_lo": 0.3, "a_hi": 0.4, "b_lo": 0.12, "b_hi": 0.14,
                      "r2": 0.8, "n": n, "W_m": 0.02})
        terms += [{"task": task, "term": t, "coefficient_rad": c}
                  for t, c in zip(("intercept", "forward", "left", "up"), (0.4, -0.5, 0.3, 0.8),
                                  strict=True)]
        fits.append({"task": task, "status": "ok", "reason": None, "n": 2 * n,
                     "n_heldout": 24, "arm_length_m": 0.57, "rms_error_deg": 4.0,
                     "heldout_rms_error_deg": 4.5})
        for scope, hamps in (("whole", ["ΦPO", "PO-ΦPO"]), ("1", ["ΦPO", "PO-ΦPO"]),
                             ("2", ["ΦPO-PO", "ΦPO"])):
            freq += [{"task": task, "scope": scope, "hamp": h, "count": c, "frequency": f,
                      "rank": r} for h, c, f, r in zip(hamps, (45, 15), (0.75, 0.25), (1, 2),
                                                       strict=True)]
            conn.append({"task": task, "scope": scope, "connection": "ΦPO-", "frequency": 1.0})
            means += [{"task": task, "phase": scope, "hamp": h, "mean_mpcsi": m,
                       "similarity_mean": m, "selected": s}
                      for h, m, s in zip(hamps, (0.8, 0.5), (True, False), strict=True)]
    dur = pd.concat(durations, ignore_index=True)
    hamp_table = None if decision_r_d is None else pd.DataFrame([
        {"trial_id": row.trial_id, "scope": scope,
         "hamp": "ΦPO" if getattr(row, col) >= decision_r_d else "PO-ΦPO-PO"}
        for row in dur.itertuples() for scope, col in (("whole", "r_d"), ("1", "r_d1"),
                                                       ("2", "r_d2"))])
    bands, sat = compute_r_phi_bands(dur, Config().bands, hamp_table)
    return {
        tables.TRIALS: pd.concat(trials, ignore_index=True),
        tables.MOVEMENTS: pd.concat(movements, ignore_index=True),
        tables.DURATIONS: dur, tables.R_PHI_BANDS: bands, tables.R_PHI_SATURATION: sat,
        tables.FITTS: pd.DataFrame(fitts), tables.SWIVEL_MODEL: pd.DataFrame(terms),
        tables.SWIVEL_MODEL_FIT: pd.DataFrame(fits),
        tables.HAMP_FREQUENCIES: pd.DataFrame(freq),
        tables.CONNECTION_FREQUENCIES: pd.DataFrame(conn),
        tables.MPCSI_MEANS: pd.DataFrame(means),
    }


def test_model_has_the_spec_keys_and_validates(tmp_path):
    t = _analysis_tables()
    written = export_model_from(t, tmp_path / "model.json")
    model = load_model(tmp_path / "model.json")
    assert model == written
    assert model["schema_version"] == SCHEMA_VERSION
    assert {"pipeline_version", "created", "provenance", "tasks"} <= set(model)
    prov = model["provenance"]
    assert {"dataset_sha256", "n_trials", "n_skipped", "config"} <= set(prov)
    assert prov["n_trials"] == 120 and prov["n_skipped"] == 0
    expected = hashlib.sha256("\n".join(sorted(t[tables.TRIALS]["sha256"])).encode()).hexdigest()
    assert prov["dataset_sha256"] == expected
    for task in ("pickup", "delivery"):
        entry = model["tasks"][task]
        assert entry["status"] == "ok" and entry["reasons"] == []
        assert {"a", "b", "W_m", "n", "r2"} <= set(entry["fitts"])
        assert entry["fitts"]["a"] == 0.3625 and entry["fitts"]["b_ci95"] == [0.12, 0.14]
        # Φ_M per participant 0.5, 0.7, 0.9 -> median 0.7
        assert entry["ranges"]["phi_M_rad"] == pytest.approx(0.7)
        assert entry["ranges"]["p_M_m"] == pytest.approx(0.4)
        assert entry["swivel_model"]["coefficients_rad"] == [-0.5, 0.3, 0.8]
        assert entry["swivel_model"]["intercept_rad"] == 0.4
        assert set(entry["phases"]) == {"whole", "1", "2"}
        for scope, phase in entry["phases"].items():
            assert PHASE_KEYS <= set(phase)
            assert BAND_KEYS <= set(phase["r_phi_band"])
            assert len(phase["r_phi_band"]["r_d"]) == 3  # 60 trials: the minimum of 3 knots
            assert phase["selected"] == (["ΦPO-PO"] if scope == "2" else ["ΦPO"])
            assert sum(phase["hamp_frequencies"].values()) == pytest.approx(1.0)
        sat = entry["phases"]["whole"]["r_phi_band"]["saturation_r_d"]
        assert sat == pytest.approx(1.6, abs=0.05)  # planted noise-free breakpoint
        assert entry["phases"]["1"]["r_phi_band"]["status"] == "flat"  # R_Φ1 ≡ 1


def export_model_from(t, path):
    con = duckdb.connect()
    for name, frame in t.items():
        con.register("_f", frame)
        con.execute(f'CREATE TABLE "{name}" AS SELECT * FROM _f')
        con.unregister("_f")
    return export_model(con, path, config_to_dict(Config()))


def test_same_tables_same_bytes_and_row_order_does_not_matter(tmp_path, monkeypatch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "0")
    t = _analysis_tables()
    export_model_from(t, tmp_path / "a.json")
    shuffled = {k: v.sample(frac=1.0, random_state=3) for k, v in t.items()}
    export_model_from(shuffled, tmp_path / "b.json")
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()


def test_task_without_enough_data_says_so():
    t = _analysis_tables(n=8)  # below [bands] min_trials = 20
    for name in (tables.FITTS,):
        frame = t[name].copy()
        frame.loc[frame["task"] == "delivery", ["status", "reason", "a", "b", "r2"]] = [
            "insufficient_data", "3 ok trials with distinct distances", np.nan, np.nan, np.nan]
        t[name] = frame
    model = build_model(t, config_to_dict(Config()))
    validate_model(dict(model, schema_version=SCHEMA_VERSION, created="1970-01-01T00:00:00Z"))
    pickup, delivery = model["tasks"]["pickup"], model["tasks"]["delivery"]
    assert pickup["status"] == "partial"  # Fitts and HAMPs fine, bands not fitted
    assert any("r_phi_band" in r and "8 trials" in r for r in pickup["reasons"])
    band = pickup["phases"]["2"]["r_phi_band"]
    assert band["saturation_r_d"] is None and band["r_d"] == []
    assert delivery["status"] == "insufficient_data"
    assert delivery["fitts"]["a"] is None and delivery["fitts"]["a_ci95"] is None
    assert any(r.startswith("fitts: 3 ok trials") for r in delivery["reasons"])


def test_only_tasks_present_are_exported_and_skips_are_counted():
    t = _analysis_tables(tasks=("pickup",))
    extra = pd.DataFrame({"trial_id": ["bad1", "bad2"], "sha256": ["0" * 64, "1" * 64],
                          "status": "skipped", "error": "no right arm", "task": "pickup"})
    t[tables.TRIALS] = pd.concat([t[tables.TRIALS], extra], ignore_index=True)
    model = build_model(t, config_to_dict(Config()))
    assert set(model["tasks"]) == {"pickup"}
    assert model["provenance"]["n_skipped"] == 2
    assert model["provenance"]["skipped_reasons"] == {"no right arm": 2}
    json.dumps(model)  # plain JSON types only


def test_missing_table_is_an_input_error():
    con = duckdb.connect()
    con.execute(f"CREATE TABLE {tables.TRIALS} (trial_id VARCHAR)")
    with pytest.raises(InputError, match="missing: run `hamp run`") as err:
        read_model_tables(con, "db.duckdb")
    assert "db.duckdb" in str(err.value) and tables.MPCSI_MEANS in str(err.value)


@pytest.mark.parametrize(("version", "accepted"), [
    ("1.0.0", True), ("1.7.3", True), ("0.9.0", False), ("2.0.0", False), ("10.0.0", False),
    ("", False), ("v1.0.0", False),
])
def test_load_model_reads_only_its_own_major_version(tmp_path, version, accepted):
    """Minor versions only add keys; any other major (older or newer) is refused."""
    path = tmp_path / "model.json"
    model = export_model_from(_analysis_tables(), path)
    model["schema_version"] = version
    path.write_text(json.dumps(model), encoding="utf-8")
    # the edit invalidates content_sha256; this test is about the version gate alone
    if accepted:
        assert load_model(path, verify_checksum=False)["schema_version"] == version
    else:
        with pytest.raises(ModelError, match="major version"):
            load_model(path, verify_checksum=False)


def test_decision_thresholds_are_exported_and_round_trip(tmp_path):
    """Φ lasts every scope from R_d = 1.5 on: each band carries decision_r_d between the
    movements either side of 1.5 (R_d uniform on [0.2, 3], 60 per task: within 0.2), its
    interval and status; the phases are estimated below the whole-movement threshold, so
    they have no switch (all R_dk = R_d there are below it). The file is schema 1.1 and
    parses to the same dict. Without HAMPs the status is insufficient_data."""
    path = tmp_path / "model.json"
    written = export_model_from(_analysis_tables(decision_r_d=1.5), path)
    model = load_model(path)
    assert model == written and model["schema_version"] == SCHEMA_VERSION == "1.1.0"
    assert Model.from_json(model).to_json() == model
    for task in ("pickup", "delivery"):
        r_d = np.sort(_analysis_tables(decision_r_d=1.5)[tables.DURATIONS].query(
            "task == @task")["r_d"].to_numpy())
        gap = (r_d[r_d < 1.5].max() + r_d[r_d >= 1.5].min()) / 2
        whole = model["tasks"][task]["phases"]["whole"]["r_phi_band"]
        assert whole["decision_status"] == "ok" and whole["decision_reason"] is None
        assert whole["decision_r_d"] == pytest.approx(gap, abs=1e-9)
        lo, hi = whole["decision_r_d_ci95"]
        assert lo <= whole["decision_r_d"] <= hi and whole["decision_n"] == 60
        for scope in ("1", "2"):
            band = model["tasks"][task]["phases"][scope]["r_phi_band"]
            assert band["decision_status"] == "no_switch" and band["decision_r_d"] is None
            assert band["decision_n"] == int((r_d < gap).sum())
    bare = build_model(_analysis_tables(), config_to_dict(Config()))
    band = bare["tasks"]["pickup"]["phases"]["1"]["r_phi_band"]
    assert band["decision_status"] == "insufficient_data" and band["decision_r_d"] is None
    assert band["decision_reason"] == "no HAMPs (the hamps table is empty)"


def test_decision_keys_follow_the_saturation_table():
    """The decision columns of r_phi_saturation reach the band as they are; an all-NULL
    interval is null; a task without a saturation row gets insufficient_data."""
    t = _analysis_tables()
    sat = t[tables.R_PHI_SATURATION].copy()
    pick = sat["task"].eq("delivery") & sat["scope"].eq("2")
    sat.loc[pick, ["decision_status", "decision_r_d", "decision_r_d_lo", "decision_r_d_hi",
                   "decision_n"]] = ["always", 0.25, 0.2, 0.3, 42]
    sat.loc[pick, "decision_reason"] = "from the lowest R_d on"
    t[tables.R_PHI_SATURATION] = sat[~(sat["task"].eq("pickup") & sat["scope"].eq("1"))]
    model = build_model(t, config_to_dict(Config()))
    band = model["tasks"]["delivery"]["phases"]["2"]["r_phi_band"]
    assert (band["decision_status"], band["decision_r_d"], band["decision_r_d_ci95"],
            band["decision_n"], band["decision_reason"]) == (
        "always", 0.25, [0.2, 0.3], 42, "from the lowest R_d on")
    missing = model["tasks"]["pickup"]["phases"]["1"]["r_phi_band"]
    assert missing["decision_status"] == "insufficient_data" and missing["decision_n"] == 0
    validate_model(dict(model, schema_version=SCHEMA_VERSION, created="1970-01-01T00:00:00Z"))


def test_range_reasons_say_why_the_ranges_are_missing() -> None:
    """No ok durations: the most common durations reason is named, not a guess."""
    import pandas as pd

    from pipeline.export import _range_reasons
    from pipeline.model import Ranges

    none = Ranges(phi_M_rad=None, p_M_m=None, n_participants=0, statistic="median")
    rows = pd.DataFrame({"status": ["no_r_d", "no_r_d", "single_trial"],
                         "reason": ["Φ_M = 0: the participant's Φ never changed"] * 2
                         + ["one ok trial"]})
    assert _range_reasons(rows, none) == [
        "ranges: no trial with ok durations: most trials Φ_M = 0: the participant's Φ never "
        "changed (2) (Φ_M, P_M undefined)"]
    ok = rows.assign(status=["ok", "no_r_d", "no_r_d"])
    assert _range_reasons(ok, none) == [
        "ranges: Φ_M or P_M undefined for every participant with ok durations"]
    defined = Ranges(phi_M_rad=0.5, p_M_m=0.3, n_participants=2, statistic="median")
    assert _range_reasons(rows, defined) == []
