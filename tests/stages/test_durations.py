"""Duration laws: ratios, R_d (eq. 7), R_Φ–R_d bands and saturation (paper §4, Fig. 6)."""

from __future__ import annotations

import dataclasses

import duckdb
import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline import tables
from pipeline.config import BandsConfig, Config
from pipeline.stages import durations as dur


def _movements(rows: list[dict]) -> pd.DataFrame:
    base = {"status": "ok", "reason": None, "phi_status": "ok", "phi_ill_share": 0.0,
            "T_s": 1.0, "T1_s": 0.5, "T2_s": 0.5, "delta_phi1_rad": 0.1,
            "delta_phi2_rad": 0.1, "delta_p1_m": 0.1, "delta_p2_m": 0.1}
    return pd.DataFrame([base | r for r in rows])


def _elements(trial_ids: list[str]) -> pd.DataFrame:
    return pd.DataFrame({"trial_id": trial_ids, "T_phi_s": 0.6, "T_p_s": 0.95, "T_o_s": 0.9,
                         "T_phi1_s": 0.5, "T_phi2_s": 0.2})


def test_r_d_known_answer_and_statuses():
    mv = _movements([
        {"trial_id": "a", "participant": "p1", "task": "pickup", "delta_phi_rad": 0.5,
         "delta_p_m": 0.4, "delta_phi1_rad": 0.25, "delta_p1_m": 0.1},
        {"trial_id": "b", "participant": "p1", "task": "pickup", "delta_phi_rad": 1.0,
         "delta_p_m": 0.2},
        {"trial_id": "c", "participant": "p2", "task": "pickup", "delta_phi_rad": 0.3,
         "delta_p_m": 0.3},
        {"trial_id": "d", "participant": "p1", "task": "pickup", "status": "no_peak",
         "reason": "peak at the end of the recording", "delta_phi_rad": 9.0, "delta_p_m": 9.0},
    ])
    out = dur.compute_durations(mv, _elements(["a", "b", "c", "d"])).set_index("trial_id")
    assert list(out.reset_index().columns) == list(tables.DURATIONS_COLUMNS)
    # Φ_M = 1.0, P_M = 0.4 (the failed trial d does not count)
    np.testing.assert_allclose(out.loc[["a", "b"], "phi_M_rad"], 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out.loc[["a", "b"], "p_M_m"], 0.4, rtol=0, atol=1e-12)
    # R_d(a) = (0.5/1)/(0.4/0.4) = 0.5, R_d(b) = (1/1)/(0.2/0.4) = 2, R_d1(a) = 0.25/0.25 = 1
    np.testing.assert_allclose(out.loc[["a", "b"], "r_d"], [0.5, 2.0], rtol=1e-12)
    np.testing.assert_allclose(out.loc["a", "r_d1"], 1.0, rtol=1e-12)
    np.testing.assert_allclose(out.loc["a", ["r_phi", "r_p", "r_o", "r_phi1", "r_phi2"]],
                               [0.6, 0.95, 0.9, 1.0, 0.4], rtol=1e-12)
    assert out.loc["c", "status"] == "single_trial" and pd.isna(out.loc["c", "r_d"])
    assert "single ok trial" in out.loc["c", "reason"]
    assert out.loc["d", "status"] == "no_peak" and pd.isna(out.loc["d", "r_phi"])
    assert out.loc["d", "reason"] == "peak at the end of the recording"


def _with_ill_conditioned(phi_status_of_ok: object = "ok") -> pd.DataFrame:
    """Participant p1: a, b as in test_r_d_known_answer_and_statuses; c ill-conditioned with
    the largest changes (ΔΦ 5 rad, a flip through the singularity, ΔP 1 m); p2: e ok, f
    ill-conditioned (so e is p2's only conditioned trial)."""
    return _movements([
        {"trial_id": "a", "participant": "p1", "task": "pickup", "delta_phi_rad": 0.5,
         "delta_p_m": 0.4, "phi_status": phi_status_of_ok},
        {"trial_id": "b", "participant": "p1", "task": "pickup", "delta_phi_rad": 1.0,
         "delta_p_m": 0.2, "phi_status": phi_status_of_ok},
        {"trial_id": "c", "participant": "p1", "task": "pickup", "delta_phi_rad": 5.0,
         "delta_p_m": 1.0, "phi_status": "ill_conditioned", "phi_ill_share": 0.35},
        {"trial_id": "e", "participant": "p2", "task": "pickup", "delta_phi_rad": 0.3,
         "delta_p_m": 0.3, "phi_status": phi_status_of_ok},
        {"trial_id": "f", "participant": "p2", "task": "pickup", "delta_phi_rad": 0.6,
         "delta_p_m": 0.5, "phi_status": "ill_conditioned", "phi_ill_share": 0.5},
    ])


@pytest.mark.parametrize("phi_status_of_ok", ["ok", None])
def test_ill_conditioned_movements_stay_out_of_the_phi_statistics(phi_status_of_ok):
    """c and f are left out: status ill_conditioned (reason with the share), no R_Φ, ΔΦ or
    R_d; Φ_M = 1.0 and P_M = 0.4 of p1 are those of a and b alone (c's 5 rad and 1 m would
    give R_d(a) = (0.5/5)/(0.4/1) = 0.25 instead of 0.5), and e is p2's single trial. R_P,
    R_O and ΔP of c are kept. A NULL phi_status (old data) counts as ok."""
    # as read from the store: a string column, NULL as pd.NA
    mv = _with_ill_conditioned(phi_status_of_ok).astype({"phi_status": "string"})
    out = dur.compute_durations(mv, _elements(list(mv["trial_id"]))).set_index("trial_id")
    assert (out.loc[["c", "f"], "status"] == "ill_conditioned").all()
    assert "35% of the movement" in out.loc["c", "reason"]
    assert "include_ill_conditioned" in out.loc["c", "reason"]
    assert out.loc[["c", "f"], ["r_phi", "r_phi1", "r_phi2", "delta_phi_rad", "r_d", "r_d1",
                                "phi_M_rad", "p_M_m"]].isna().all().all()
    np.testing.assert_allclose(out.loc["c", ["r_p", "r_o", "delta_p_m"]], [0.95, 0.9, 1.0],
                               rtol=1e-12)
    np.testing.assert_allclose(out.loc[["a", "b"], "phi_M_rad"], 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out.loc[["a", "b"], "p_M_m"], 0.4, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out.loc[["a", "b"], "r_d"], [0.5, 2.0], rtol=1e-12)
    assert out.loc["e", "status"] == "single_trial"


def test_include_ill_conditioned_keeps_them():
    """[swivel] include_ill_conditioned: c and f count like any ok movement: p1's Φ_M = 5,
    P_M = 1, R_d(a) = (0.5/5)/(0.4/1) = 0.25, R_d(c) = 1; p2 has two trials."""
    mv = _with_ill_conditioned()
    out = dur.compute_durations(mv, _elements(list(mv["trial_id"])),
                                include_ill_conditioned=True).set_index("trial_id")
    assert (out["status"] == "ok").all()
    np.testing.assert_allclose(out.loc[["a", "b", "c"], "phi_M_rad"], 5.0, rtol=1e-12)
    np.testing.assert_allclose(out.loc[["a", "c"], "r_d"], [0.25, 1.0], rtol=1e-12)


def test_stage_leaves_ill_conditioned_movements_out_of_the_bands():
    """Through the stage: 40 ok movements of one participant with R_Φ = 0.6 (T_Φ 0.6 s)
    and 20 ill-conditioned ones with R_Φ = 0.1. The band's median R_Φ is 0.6 at every knot
    (tolerance 1e-6) and n = 40; with include_ill_conditioned n = 60."""
    rows = [{"trial_id": f"t{i:02d}", "participant": "p", "task": "delivery",
             "delta_phi_rad": 0.1 + 0.02 * i, "delta_p_m": 0.3,
             "phi_status": "ill_conditioned" if i >= 40 else "ok"} for i in range(60)]
    mv = _movements(rows)
    el = _elements(list(mv["trial_id"]))
    el.loc[40:, "T_phi_s"] = 0.1
    con = duckdb.connect()
    con.register("mv", mv)
    con.execute(f"CREATE TABLE {tables.MOVEMENTS} AS SELECT * FROM mv")
    con.register("el", el)
    con.execute(f"CREATE TABLE {tables.ELEMENT_DURATIONS} AS SELECT * FROM el")
    config = Config(bands=BandsConfig(n_bootstrap=40))
    dur.STAGE.run(con, config)
    n, = con.execute(f"SELECT n FROM {tables.R_PHI_SATURATION} WHERE scope = 'whole'"
                     ).fetchone()
    medians = con.execute(f"SELECT median FROM {tables.R_PHI_BANDS} WHERE scope = 'whole'"
                          ).fetchall()
    assert n == 40
    np.testing.assert_allclose([m for (m,) in medians], 0.6, atol=1e-6)
    assert dur.STAGE.config_sections == ("bands", "swivel")
    dur.STAGE.run(con, dataclasses.replace(
        config, swivel=dataclasses.replace(config.swivel, include_ill_conditioned=True)))
    n, = con.execute(f"SELECT n FROM {tables.R_PHI_SATURATION} WHERE scope = 'whole'"
                     ).fetchone()
    assert n == 60


def test_zero_change_gives_no_r_d():
    mv = _movements([
        {"trial_id": "a", "participant": "p1", "task": "delivery", "delta_phi_rad": 0.0,
         "delta_p_m": 0.3},
        {"trial_id": "b", "participant": "p1", "task": "delivery", "delta_phi_rad": 0.0,
         "delta_p_m": 0.2},
    ])
    out = dur.compute_durations(mv, _elements(["a", "b"]))
    assert (out["status"] == "no_r_d").all() and out["r_d"].isna().all()


@settings(max_examples=40, deadline=None)
@given(phi_scale=st.floats(0.01, 100.0), p_scale=st.floats(0.01, 100.0),
       seed=st.integers(0, 2**16))
def test_r_d_invariant_to_participant_units(phi_scale, p_scale, seed):
    """Eq. 7 normalises by the participant's own ranges: scaling all ΔΦ or all ΔP of a
    participant leaves R_d unchanged (the point of R_d, paper §4.1)."""
    rng = np.random.default_rng(seed)
    n = 6
    rows = [{"trial_id": str(i), "participant": "p", "task": "pickup",
             "delta_phi_rad": rng.uniform(0.05, 1.0), "delta_p_m": rng.uniform(0.05, 0.5)}
            for i in range(n)]
    mv = _movements(rows)
    scaled = mv.assign(delta_phi_rad=mv["delta_phi_rad"] * phi_scale,
                       delta_p_m=mv["delta_p_m"] * p_scale)
    el = _elements([str(i) for i in range(n)])
    a = dur.compute_durations(mv, el)["r_d"].to_numpy()
    b = dur.compute_durations(scaled, el)["r_d"].to_numpy()
    np.testing.assert_allclose(a, b, rtol=1e-9)
    assert np.nanmax(a) <= 1.0 / np.min(mv["delta_p_m"] / mv["delta_p_m"].max()) + 1e-9


def _planted(n: int, breakpoint: float, plateau: float, slope: float, noise: float,
             seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    r_d = rng.uniform(0.2, 3.0, n)
    r_phi = plateau + slope * np.minimum(r_d - breakpoint, 0) + rng.uniform(-noise, noise, n)
    return r_d, r_phi


def test_segmented_sse_matches_scalar_least_squares():
    r_d, r_phi = _planted(300, 1.6, 0.92, 0.3, 0.04)
    order = np.argsort(r_d)
    xs, ys = r_d[order], r_phi[order]
    grid = np.array([0.8, 1.3, 2.2])
    sse, slope, plateau = dur._segmented_sse(xs, ys, np.ones((1, xs.size)), grid)
    for j, b in enumerate(grid):
        design = np.column_stack([np.ones_like(xs), np.minimum(xs - b, 0)])
        coef, res, *_ = np.linalg.lstsq(design, ys, rcond=None)
        np.testing.assert_allclose([plateau[0, j], slope[0, j]], coef, rtol=1e-9)
        np.testing.assert_allclose(sse[0, j], res[0], rtol=1e-9)


@pytest.mark.parametrize(("breakpoint", "plateau"), [(1.8, 0.90), (1.6, 0.92), (1.2, 0.8)])
def test_saturation_recovers_planted_breakpoint(breakpoint, plateau):
    """600 trials, uniform noise ±0.04 (the paper's ±4 %): the breakpoint is found within
    0.1 and inside its bootstrap interval; the plateau level within 0.01."""
    r_d, r_phi = _planted(600, breakpoint, plateau, 0.3, 0.04, seed=3)
    fit = dur.fit_saturation(r_d, r_phi, BandsConfig(n_bootstrap=100), (0.3, 2.9))
    assert fit["status"] == "ok" and fit["p_value"] < 1e-6
    assert abs(fit["saturation_r_d"] - breakpoint) < 0.1
    assert fit["saturation_r_d_lo"] <= breakpoint <= fit["saturation_r_d_hi"]
    assert abs(fit["saturation_r_phi"] - plateau) < 0.01
    assert abs(fit["slope"] - 0.3) < 0.05


def test_saturation_ignores_a_gross_outlier():
    """One trial with R_Φ = 0 at the lowest R_d (Φ not detected) has the leverage to tilt a
    least-squares rise; the robust refit leaves it out and keeps the clean breakpoint."""
    r_d, r_phi = _planted(200, 1.8, 0.95, 0.28, 0.04, seed=8)
    clean = dur.fit_saturation(r_d, r_phi, BandsConfig(n_bootstrap=20), (0.3, 2.9))
    dirty = dur.fit_saturation(np.append(r_d, 0.05), np.append(r_phi, 0.0),
                               BandsConfig(n_bootstrap=20), (0.3, 2.9))
    assert dirty["n_outliers"] >= 1
    assert abs(dirty["saturation_r_d"] - clean["saturation_r_d"]) < 0.02


def test_saturation_flat_and_still_rising():
    rng = np.random.default_rng(1)
    r_d = rng.uniform(0.2, 3.0, 400)
    flat = dur.fit_saturation(r_d, 0.98 + rng.uniform(-0.02, 0.02, 400), BandsConfig(),
                              (0.3, 2.9))
    assert flat["status"] == "flat" and flat["saturation_r_d"] == 0.3
    exact = dur.fit_saturation(r_d, np.ones(400), BandsConfig(), (0.3, 2.9))
    assert exact["status"] == "flat" and exact["saturation_r_phi"] == 1.0
    rising = dur.fit_saturation(r_d, 0.3 + 0.2 * r_d + rng.uniform(-0.02, 0.02, 400),
                                BandsConfig(), (0.3, 2.9))
    assert rising["status"] == "no_plateau" and rising["saturation_r_d"] is None


def test_band_median_and_spread_follow_planted_relation():
    """Uniform noise ±0.04: the 10/50/90 % quantiles are the curve −0.032, +0, +0.032.
    With 2,000 trials the fitted quantiles are within 0.015 of them at every knot."""
    bp, plateau, slope = 1.6, 0.92, 0.3
    r_d, r_phi = _planted(2000, bp, plateau, slope, 0.04, seed=5)
    knots, values = dur.fit_band(r_d, r_phi, BandsConfig())
    truth = plateau + slope * np.minimum(knots - bp, 0)
    for offset, fitted in zip((-0.032, 0.0, 0.032), values, strict=True):
        np.testing.assert_allclose(fitted, truth + offset, atol=0.015)
    assert np.all(np.diff(knots) > 0) and np.all(np.diff(values, axis=0) >= 0)


def _durations_frame(n: int, task: str = "delivery") -> pd.DataFrame:
    r_d, r_phi = _planted(n, 1.6, 0.92, 0.3, 0.04, seed=2)
    r_d1, r_phi1 = _planted(n, 1.8, 0.95, 0.3, 0.04, seed=3)
    r_d2, r_phi2 = _planted(n, 1.6, 0.93, 0.3, 0.04, seed=4)
    return pd.DataFrame({"trial_id": [f"t{i}" for i in range(n)], "participant": "p",
                         "task": task, "status": "ok", "reason": None, "r_d": r_d,
                         "r_phi": r_phi, "r_d1": r_d1, "r_phi1": r_phi1, "r_d2": r_d2,
                         "r_phi2": r_phi2})


def test_bands_per_task_and_scope_and_too_few_trials():
    frame = pd.concat([_durations_frame(300), _durations_frame(10, "pickup")])
    bands, sat = dur.compute_r_phi_bands(frame, BandsConfig(n_bootstrap=50))
    assert list(bands.columns) == list(tables.R_PHI_BANDS_COLUMNS)
    assert list(sat.columns) == list(tables.R_PHI_SATURATION_COLUMNS)
    assert set(bands["task"]) == {"delivery"}
    assert (bands.groupby("scope").size() == 10).all()  # 300 trials / 30 per knot
    sat = sat.set_index(["task", "scope"])
    np.testing.assert_allclose(sat.loc[("delivery", "1"), "saturation_r_d"], 1.8, atol=0.15)
    np.testing.assert_allclose(sat.loc[("delivery", "2"), "saturation_r_d"], 1.6, atol=0.15)
    pickup = sat.loc["pickup"]
    assert (pickup["status"] == "insufficient_data").all()
    assert pickup["saturation_r_d"].isna().all()
    assert "10 trials" in pickup.loc["whole", "reason"]


def test_stage_run_writes_typed_tables():
    con = duckdb.connect()
    mv = _movements([{"trial_id": f"t{i}", "participant": f"p{i % 3}", "task": "pickup",
                      "delta_phi_rad": 0.1 + 0.01 * i, "delta_p_m": 0.3 - 0.005 * i}
                     for i in range(30)])
    con.register("mv", mv)
    con.execute(f"CREATE TABLE {tables.MOVEMENTS} AS SELECT * FROM mv")
    con.register("el", _elements(list(mv["trial_id"])))
    con.execute(f"CREATE TABLE {tables.ELEMENT_DURATIONS} AS SELECT * FROM el")
    rows = dur.STAGE.run(con, Config())
    assert rows[tables.DURATIONS] == 30
    types = dict(con.execute(f"SELECT column_name, data_type FROM information_schema.columns "
                             f"WHERE table_name = '{tables.R_PHI_SATURATION}'").fetchall())
    assert types["saturation_r_d"] == "DOUBLE" and types["reason"] == "VARCHAR"


# --- Fig. 8's decision thresholds (docs/method.md §Decision thresholds) ------------------

@pytest.mark.parametrize(("hamp", "lasts"), [
    ("ΦPO", True), ("ΦP-ΦPO", True), ("ΦPO-ΦP", True), ("Φ-ΦPO-ΦO", True), ("Φ", True),
    ("PO-ΦPO", False), ("ΦPO-PO", False), ("P-ΦPO", False), ("ΦPO-PO-P", False), ("PO", False),
])
def test_phi_lasts_the_scope_when_every_primitive_has_phi(hamp, lasts):
    out = dur.phi_lasts_the_scope(pd.DataFrame({"trial_id": ["t"], "scope": ["1"],
                                                "hamp": [hamp]}))
    assert out["phi_lasts"].tolist() == [lasts]


def test_threshold_errors_match_a_count_per_cut():
    """Errors of "ΦPO iff R_d ≥ cut" at cut k counted one by one: Φ-lasting movements below
    (k first ones) plus not-lasting ones at and above, with bootstrap weights."""
    rng = np.random.default_rng(4)
    ys = (rng.random(25) < 0.5).astype(float)
    weights = rng.integers(0, 3, (3, 25)).astype(float)
    errors, ones_above, w_above = dur._threshold_errors(ys, weights)
    for b in range(3):
        for k in range(26):
            w, y = weights[b], ys
            expected = np.sum(w[:k] * y[:k]) + np.sum(w[k:] * (1 - y[k:]))
            assert errors[b, k] == pytest.approx(expected, abs=1e-12)
            assert ones_above[b, k] == pytest.approx(np.sum(w[k:] * y[k:]), abs=1e-12)
            assert w_above[b, k] == pytest.approx(np.sum(w[k:]), abs=1e-12)


def test_decision_of_a_planted_step_is_the_midpoint_of_its_gap():
    """Φ lasts exactly from R_d = 1.6 on; the movements nearest the switch are at 1.59 and
    1.61, so the threshold with no wrong decision is their midpoint 1.6 (1e-12), every
    resample's too (the interval is [1.6 − 0.02, 1.6 + 0.02] at most), error rate 0."""
    r_d = np.concatenate([np.linspace(0.2, 1.59, 140), np.linspace(1.61, 3.0, 140)])
    fit = dur.fit_decision(r_d, r_d >= 1.6, BandsConfig(n_bootstrap=100))
    assert fit["decision_status"] == "ok" and fit["decision_reason"] is None
    assert fit["decision_r_d"] == pytest.approx(1.6, abs=1e-12)
    assert 1.58 <= fit["decision_r_d_lo"] <= 1.6 <= fit["decision_r_d_hi"] <= 1.62
    assert fit["decision_error_rate"] == 0.0 and fit["decision_p_value"] < 1e-30
    assert (fit["decision_n"], fit["decision_n_phi_lasts"]) == (280, 140)


def test_decision_with_misdecided_movements_counts_them():
    """The same step with 4 of the lasting movements above 2.5 planted as not lasting and 3
    below 0.5 as lasting: the best threshold is still 1.6, and 7 of 280 are misdecided."""
    r_d = np.concatenate([np.linspace(0.2, 1.59, 140), np.linspace(1.61, 3.0, 140)])
    lasts = r_d >= 1.6
    lasts[[-1, -3, -5, -7]] = False
    lasts[[0, 2, 4]] = True
    fit = dur.fit_decision(r_d, lasts, BandsConfig(n_bootstrap=50))
    assert fit["decision_r_d"] == pytest.approx(1.6, abs=1e-12)
    assert fit["decision_error_rate"] == pytest.approx(7 / 280, abs=1e-12)


@pytest.mark.parametrize(("level", "width", "expected"), [
    # symmetric logistic 0 → 1: P = 1/2 at its centre
    (1.0, 0.1, 1.2),
    # an 85 % plateau, P = 0.85·Φ((R_d − 1.5)/0.15): P = 1/2 at 1.5 + 0.15·Φ⁻¹(0.5/0.85)
    (0.85, 0.15, 1.5 + 0.15 * 0.22301),
])
def test_decision_finds_where_a_smooth_probability_crosses_one_half(level, width, expected):
    """4,000 movements, R_d uniform on [0.2, 3]: the estimate is within 0.06 of the planted
    crossing (about 3 SD of the estimator there, 0.02, found by simulation) and inside its
    bootstrap interval. A logistic fit would be biased by 0.2 on the 85 % plateau."""
    from scipy.stats import norm

    rng = np.random.default_rng(11)
    r_d = rng.uniform(0.2, 3.0, 4000)
    if level == 1.0:
        p = 1.0 / (1.0 + np.exp(-(r_d - 1.2) / width))
    else:
        p = level * norm.cdf((r_d - 1.5) / width)
        assert norm.ppf(0.5 / 0.85) == pytest.approx(0.22301, abs=1e-5)
    fit = dur.fit_decision(r_d, rng.random(4000) < p, BandsConfig(n_bootstrap=100))
    assert fit["decision_status"] == "ok"
    assert fit["decision_r_d"] == pytest.approx(expected, abs=0.06)
    assert fit["decision_r_d_lo"] <= expected <= fit["decision_r_d_hi"]


def test_decision_statuses():
    rng = np.random.default_rng(2)
    r_d = rng.uniform(0.2, 3.0, 300)
    cfg = BandsConfig(n_bootstrap=40)
    always = dur.fit_decision(r_d, np.ones(300, bool), cfg)
    assert always["decision_status"] == "always"
    assert always["decision_r_d"] == r_d.min()  # every R_d of the data decides ΦPO
    never = dur.fit_decision(r_d, rng.random(300) < 0.2, cfg)
    assert never["decision_status"] == "no_switch" and never["decision_r_d"] is None
    # three lasting movements at the very top: a majority, but no significant one (p = 1/8)
    top = r_d >= np.sort(r_d)[-3]
    spike = dur.fit_decision(r_d, top, cfg)
    assert spike["decision_status"] == "no_switch" and spike["decision_r_d"] is None
    assert spike["decision_p_value"] == pytest.approx(0.125, abs=1e-12)
    assert "binomial p = 0.125" in spike["decision_reason"]
    few = dur.fit_decision(r_d[:19], top[:19], cfg)
    assert few["decision_status"] == "insufficient_data" and "19 movements" in \
        few["decision_reason"]
    nan = dur.fit_decision(np.full(30, np.nan), np.ones(30, bool), cfg)
    assert nan["decision_status"] == "insufficient_data" and nan["decision_n"] == 0


def test_decision_bootstrap_is_seeded():
    rng = np.random.default_rng(5)
    r_d = rng.uniform(0.2, 3.0, 200)
    lasts = rng.random(200) < 1 / (1 + np.exp(-(r_d - 1.5) / 0.2))
    a = dur.fit_decision(r_d, lasts, BandsConfig(n_bootstrap=60, seed=3))
    b = dur.fit_decision(r_d, lasts, BandsConfig(n_bootstrap=60, seed=3))
    c = dur.fit_decision(r_d, lasts, BandsConfig(n_bootstrap=60, seed=4))
    assert a == b
    assert (a["decision_r_d_lo"], a["decision_r_d_hi"]) != (c["decision_r_d_lo"],
                                                            c["decision_r_d_hi"])


def _stepped_hamps(frame: pd.DataFrame, thresholds: dict[str, float],
                   above_whole_phase_1: str) -> pd.DataFrame:
    """HAMPs with Φ lasting each scope from its threshold on; movements at or above the
    whole-movement threshold get ``above_whole_phase_1`` as phase 1."""
    rows = []
    for _, r in frame.iterrows():
        whole = r["r_d"] >= thresholds["whole"]
        for scope, col, yes, no in (("whole", "r_d", "ΦPO", "PO-ΦPO-PO"),
                                    ("1", "r_d1", "ΦPO", "PO-ΦPO"),
                                    ("2", "r_d2", "ΦPO", "ΦPO-PO")):
            hamp = yes if r[col] >= thresholds[scope] else no
            if scope == "1" and whole:
                hamp = above_whole_phase_1
            rows.append({"trial_id": r["trial_id"], "scope": scope, "hamp": hamp})
    return pd.DataFrame(rows)


def test_phase_thresholds_are_estimated_below_the_whole_movement_one():
    """Fig. 8 nests the tests: whole at 1.6, phase 1 at 1.2, phase 2 at 1.0. Above the
    whole threshold phase 1 is planted *not* lasting (PO-ΦPO): counted, they would push the
    phase-1 threshold up; below 1.6 only, it is 1.2 (within the spacing of 300 uniform R_d1,
    0.05) and decision_n is the number of movements below 1.6."""
    frame = _durations_frame(300)
    hamps = _stepped_hamps(frame, {"whole": 1.6, "1": 1.2, "2": 1.0}, "PO-ΦPO")
    _, sat = dur.compute_r_phi_bands(frame, BandsConfig(n_bootstrap=50), hamps)
    sat = sat.set_index("scope")
    assert list(sat["decision_status"]) == ["ok", "ok", "ok"]
    assert sat.loc["whole", "decision_r_d"] == pytest.approx(1.6, abs=0.05)
    assert sat.loc["1", "decision_r_d"] == pytest.approx(1.2, abs=0.05)
    assert sat.loc["2", "decision_r_d"] == pytest.approx(1.0, abs=0.05)
    below = int((frame["r_d"] < sat.loc["whole", "decision_r_d"]).sum())
    assert sat.loc["1", "decision_n"] == sat.loc["2", "decision_n"] == below < 300
    assert sat.loc["whole", "decision_n"] == 300
    # without HAMPs there is nothing to decide on
    _, none = dur.compute_r_phi_bands(frame, BandsConfig(n_bootstrap=20))
    assert (none["decision_status"] == "insufficient_data").all()
    assert none["decision_reason"].eq("no HAMPs (the hamps table is empty)").all()


def test_always_at_the_whole_movement_leaves_no_phase_to_decide():
    frame = _durations_frame(100)
    hamps = _stepped_hamps(frame, {"whole": 0.0, "1": 1.2, "2": 1.0}, "ΦPO")
    _, sat = dur.compute_r_phi_bands(frame, BandsConfig(n_bootstrap=20), hamps)
    sat = sat.set_index("scope")
    assert sat.loc["whole", "decision_status"] == "always"
    assert (sat.loc[["1", "2"], "decision_status"] == "insufficient_data").all()
    assert "below the whole-movement threshold" in sat.loc["1", "decision_reason"]


def test_stage_reads_the_hamps_when_the_store_has_them():
    """Through the stage: without a hamps table the decision is insufficient_data; with
    one (whole-movement Φ lasting from R_d = 0.5 on; R_d = (0.1 + 0.02 i)/1.28 of 60
    movements with equal ΔP) it is the midpoint between the movements either side."""
    rows = [{"trial_id": f"t{i:02d}", "participant": "p", "task": "delivery",
             "delta_phi_rad": 0.1 + 0.02 * i, "delta_p_m": 0.3} for i in range(60)]
    mv = _movements(rows)
    con = duckdb.connect()
    for name, frame in ((tables.MOVEMENTS, mv),
                        (tables.ELEMENT_DURATIONS, _elements(list(mv["trial_id"])))):
        con.register("f", frame)
        con.execute(f"CREATE TABLE {name} AS SELECT * FROM f")
        con.unregister("f")
    dur.STAGE.run(con, Config(bands=BandsConfig(n_bootstrap=40)))
    status, = con.execute(f"SELECT decision_status FROM {tables.R_PHI_SATURATION} "
                          "WHERE scope = 'whole'").fetchone()
    assert status == "insufficient_data"  # no hamps table: read as no rows
    r_d = (0.1 + 0.02 * np.arange(60)) / (0.1 + 0.02 * 59)  # Φ_M = the largest ΔΦ, ΔP = P_M
    hamps = pd.DataFrame({"trial_id": mv["trial_id"], "scope": "whole",
                          "hamp": np.where(r_d >= 0.5, "ΦPO", "PO-ΦPO-PO")})
    con.register("f", hamps)
    con.execute(f"CREATE TABLE {tables.HAMPS} AS SELECT * FROM f")
    dur.STAGE.run(con, Config(bands=BandsConfig(n_bootstrap=40)))
    got = con.execute(f"SELECT decision_status, decision_r_d, decision_n FROM "
                      f"{tables.R_PHI_SATURATION} WHERE scope = 'whole'").fetchone()
    first_above = r_d[r_d >= 0.5].min()
    assert got[0] == "ok" and got[2] == 60
    assert got[1] == pytest.approx((first_above + r_d[r_d < 0.5].max()) / 2, abs=1e-12)
    assert dur.HAMP_COLUMNS == ("trial_id", "scope", "hamp")
