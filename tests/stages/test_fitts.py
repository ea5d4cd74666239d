"""Fitts' law per task (eq. 8)."""

from __future__ import annotations

import duckdb
import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline import tables
from pipeline.config import Config, FittsConfig
from pipeline.stages import fitts


def _movements(n: int, a: float, b: float, noise_s: float, task: str = "pickup",
               width_m: float | None = None, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    amplitude = rng.uniform(0.1, 0.6, n)
    w = 0.02 if width_m is None else width_m
    t = a + b * np.log2(2 * amplitude / w) + rng.normal(0, noise_s, n) if noise_s else \
        a + b * np.log2(2 * amplitude / w)
    return pd.DataFrame({"trial_id": [f"{task}{i}" for i in range(n)], "task": task,
                         "status": "ok", "T_s": t, "A_m": amplitude,
                         "target_width_m": np.nan if width_m is None else width_m})


def test_exact_line_is_recovered_with_the_default_width():
    """Noise-free T = 0.3625 + 0.1325·log2(2A/0.02) (the paper's a, b): a, b to 1e-9,
    r² = 1, W_m is the 20 mm default (manifest left it empty)."""
    out = fitts.compute_fitts(_movements(30, 0.3625, 0.1325, 0.0), FittsConfig())
    row = out.iloc[0]
    assert list(out.columns) == list(tables.FITTS_COLUMNS)
    assert row["status"] == "ok" and row["n"] == 30
    np.testing.assert_allclose([row["a"], row["b"], row["r2"]], [0.3625, 0.1325, 1.0],
                               atol=1e-9)
    assert row["W_m"] == 0.02


def test_intervals_cover_and_manifest_width_is_used():
    mv = _movements(200, 0.4, 0.12, 0.03, width_m=0.05, seed=2)
    row = fitts.compute_fitts(mv, FittsConfig()).iloc[0]
    assert row["a_lo"] < 0.4 < row["a_hi"] and row["b_lo"] < 0.12 < row["b_hi"]
    assert row["W_m"] == 0.05
    # the statsmodels fit equals the normal equations
    ident = np.log2(2 * mv["A_m"] / 0.05)
    b, a = np.polyfit(ident, mv["T_s"], 1)
    np.testing.assert_allclose([row["a"], row["b"]], [a, b], rtol=1e-9)


def test_failed_trials_excluded_and_too_few_reported():
    mv = pd.concat([_movements(20, 0.3, 0.1, 0.0),
                    _movements(3, 0.3, 0.1, 0.0, task="delivery")], ignore_index=True)
    mv.loc[mv.index[:5], ["status", "T_s"]] = ["no_peak", np.nan]
    out = fitts.compute_fitts(mv, FittsConfig(min_trials=5)).set_index("task")
    assert out.loc["pickup", "n"] == 15 and out.loc["pickup", "status"] == "ok"
    assert out.loc["delivery", "status"] == "insufficient_data"
    assert pd.isna(out.loc["delivery", "a"]) and "3 ok trials" in out.loc["delivery", "reason"]


@settings(max_examples=30, deadline=None)
@given(a=st.floats(0.0, 1.0), b=st.floats(0.01, 0.5), scale=st.floats(0.1, 10.0))
def test_scaling_distance_and_width_together_leaves_the_law_unchanged(a, b, scale):
    """log2(2A/W) is dimensionless: scaling A and W by the same factor changes nothing."""
    mv = _movements(12, a, b, 0.0, width_m=0.02, seed=1)
    scaled = mv.assign(A_m=mv["A_m"] * scale, target_width_m=mv["target_width_m"] * scale)
    p = fitts.compute_fitts(mv, FittsConfig()).iloc[0]
    q = fitts.compute_fitts(scaled, FittsConfig()).iloc[0]
    np.testing.assert_allclose([p["a"], p["b"]], [q["a"], q["b"]], rtol=1e-7, atol=1e-9)


def test_stage_run():
    con = duckdb.connect()
    con.register("mv", _movements(10, 0.3, 0.1, 0.0))
    con.execute(f"CREATE TABLE {tables.MOVEMENTS} AS SELECT * FROM mv")
    assert fitts.STAGE.run(con, Config()) == {tables.FITTS: 1}
    a, b = con.execute(f"SELECT a, b FROM {tables.FITTS}").fetchone()
    np.testing.assert_allclose([a, b], [0.3, 0.1], atol=1e-9)
