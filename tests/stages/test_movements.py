"""Movement window and phases on generated minimum-jerk reaches with known T."""

from __future__ import annotations

import duckdb
import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq
from scipy.signal import butter, filtfilt

from pipeline import schema, tables
from pipeline.config import Config, MovementConfig
from pipeline.domain.profiles import (
    cosine_bell_cut_fraction,
    minimum_jerk_cut_fraction,
    minimum_jerk_speed,
)
from pipeline.stages import movements
from pipeline.stages.movements import STAGE, compute_movements

RATE_HZ = 120.0


def _minimum_jerk_position(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return 10 * x**3 - 15 * x**4 + 6 * x**5


def _cosine_bell_angle(x: np.ndarray) -> np.ndarray:
    """Integral of the cosine-bell speed of eq. 11–12, normalised to rise from 0 to 1."""
    x = np.clip(x, 0.0, 1.0)
    return x - np.sin(2 * np.pi * x) / (2 * np.pi)


def make_trial_frames(trial_id: str = "t1", *, T_s: float = 0.8, pre_s: float = 0.5,
                      post_s: float = 0.5, A_m: float = 0.35, phi=(0.0, 0.8, 0.6),
                      o=(0.0, 1.0, 1.2), noise_m: float = 0.0, filtered: bool = False,
                      seed: int = 0, p0=(0.1, 0.2, 0.3), phi0_rad: float = 0.4,
                      t_start_s: float = 0.0) -> pd.DataFrame:
    """``arm_frames``-shaped rows of one generated reach.

    The fingertip follows a minimum-jerk path (eq. 13) from ``p0`` over ``A_m`` during
    [pre_s, pre_s + T_s]; Φ and the hand rotation angle follow cosine-bell speeds (eq. 11–12)
    given as (onset as a fraction of T, duration as a fraction of T, change in rad). With
    ``filtered`` the signals pass the pipeline's default zero-lag 4th-order 6 Hz Butterworth
    before differentiation, as the ingest stage does.
    """
    rng = np.random.default_rng(seed)
    n = round((pre_s + T_s + post_s) * RATE_HZ) + 1
    t = t_start_s + np.arange(n) / RATE_HZ
    x = (t - t_start_s - pre_s) / T_s
    direction = np.array([0.6, 0.0, 0.8])
    pos = np.asarray(p0) + A_m * _minimum_jerk_position(x)[:, None] * direction
    ph = phi0_rad + phi[2] * _cosine_bell_angle((x - phi[0]) / phi[1])
    ang = o[2] * _cosine_bell_angle((x - o[0]) / o[1])
    if noise_m:
        pos = pos + rng.normal(0.0, noise_m, pos.shape)
        ph = ph + rng.normal(0.0, noise_m * 3.0, n)  # ~1 mm on a 0.3 m elbow radius
        ang = ang + rng.normal(0.0, noise_m * 10.0, n)  # ~1 mm on a 0.1 m hand
    if filtered:
        b, a = butter(4, 6.0 / (RATE_HZ / 2))
        pos = filtfilt(b, a, pos, axis=0)
        ph = filtfilt(b, a, ph)
        ang = filtfilt(b, a, ang)
    return pd.DataFrame({
        "trial_id": trial_id, "frame": np.arange(n), "t_s": t,
        "f_x": pos[:, 0], "f_y": pos[:, 1], "f_z": pos[:, 2], "phi_rad": ph,
        "p_speed_mps": np.linalg.norm(np.gradient(pos, t, axis=0), axis=1),
        "phi_speed_radps": np.abs(np.gradient(ph, t)),
        "o_speed_radps": np.abs(np.gradient(ang, t)),
        "excluded": False, "interpolated": False, "phi_conditioned": True,
    })


def make_trials(ids, task: str = "pickup") -> pd.DataFrame:
    return pd.DataFrame({"trial_id": list(ids), "participant": "p1", "task": task,
                         "target_width_m": 0.02, "t_start_s": np.nan, "t_end_s": np.nan,
                         "object_path": pd.Series([None] * len(list(ids)), dtype=object)})


def analyse(frames: pd.DataFrame, **overrides) -> pd.DataFrame:
    ids = list(dict.fromkeys(frames["trial_id"]))
    return compute_movements(frames, make_trials(ids), MovementConfig(**overrides))


def test_cut_fractions_match_the_known_fractions():
    # a 5 % threshold keeps 88.1 % of a minimum-jerk movement and 85.6 % of a cosine bell
    np.testing.assert_allclose(1 - 2 * minimum_jerk_cut_fraction(0.05), 0.8811, atol=1e-4)
    np.testing.assert_allclose(1 - 2 * cosine_bell_cut_fraction(0.05), 0.8564, atol=1e-4)
    tau = minimum_jerk_cut_fraction(0.2)
    speed = minimum_jerk_speed(np.array([tau, 0.5]), 0.0, 1.0, 1.0)
    np.testing.assert_allclose(speed[0] / speed[1], 0.2, rtol=1e-12)


def test_minimum_jerk_speed_integrates_to_the_amplitude():
    t = np.linspace(-0.2, 1.5, 20001)
    v = minimum_jerk_speed(t, 0.1, 1.2, 0.4)
    np.testing.assert_allclose(np.trapezoid(v, t), 0.4, rtol=1e-6)
    np.testing.assert_allclose(v.max(), 1.875 * 0.4 / 1.2, rtol=1e-6)


# tolerance: docs/method.md §Movement window asks for T within 2 %; t0 within 1 % of T
@pytest.mark.parametrize("T_s", [0.5, 0.8, 1.2])
@pytest.mark.parametrize(("filtered", "noise_m"), [(False, 0.0), (True, 0.0), (True, 0.0005)])
def test_fit_recovers_T_within_2_percent(T_s, filtered, noise_m):
    frames = make_trial_frames(T_s=T_s, filtered=filtered, noise_m=noise_m, seed=3)
    row = analyse(frames).iloc[0]
    assert row["status"] == "ok", row["reason"]
    assert row["window_method"] == "fit"
    assert abs(row["T_s"] / T_s - 1) < 0.02
    assert abs(row["t0_s"] - 0.5) < 0.01 * T_s


@pytest.mark.parametrize("T_s", [0.5, 0.8, 1.2])
def test_corrected_threshold_recovers_T_without_filtering(T_s):
    # the analytic correction alone: exact up to the sub-frame interpolation of the crossings
    row = analyse(make_trial_frames(T_s=T_s), window_method="corrected").iloc[0]
    assert row["window_method"] == "corrected"
    assert abs(row["T_s"] / T_s - 1) < 0.01


def test_plain_threshold_would_lose_twelve_percent():
    frames = make_trial_frames(T_s=1.0)
    v = frames["p_speed_mps"].to_numpy()
    kept = (v >= 0.05 * v.max()).sum() / RATE_HZ
    np.testing.assert_allclose(kept, 0.881, atol=2 / RATE_HZ)


def test_phases_end_points_and_changes():
    T_s, A_m = 0.9, 0.3
    frames = make_trial_frames(T_s=T_s, A_m=A_m, phi=(0.0, 1.0, 0.6), p0=(0.1, 0.2, 0.3))
    row = analyse(frames).iloc[0]
    # symmetric min-jerk: peak at the middle; parabolic interpolation within 2 ms
    assert abs(row["t_peak_s"] - (0.5 + T_s / 2)) < 0.002
    np.testing.assert_allclose(row["T1_s"] + row["T2_s"], row["T_s"], rtol=1e-12)
    np.testing.assert_allclose(row["T1_s"], T_s / 2, atol=0.01)
    np.testing.assert_allclose(row["A_m"], A_m, rtol=0.01)
    np.testing.assert_allclose(row["delta_p_m"], row["A_m"], rtol=1e-12)
    np.testing.assert_allclose(row["delta_p1_m"], A_m / 2, rtol=0.02)
    np.testing.assert_allclose([row["p0_x"], row["p0_y"], row["p0_z"]], [0.1, 0.2, 0.3],
                               atol=1e-3)
    np.testing.assert_allclose([row["pf_x"], row["pf_z"]], [0.1 + 0.6 * A_m, 0.3 + 0.8 * A_m],
                               atol=2e-3)
    # Φ spans the whole movement: ΔΦ = 0.6 rad, half of it by the peak
    np.testing.assert_allclose(row["delta_phi_rad"], 0.6, atol=0.01)
    np.testing.assert_allclose(row["delta_phi1_rad"], 0.3, atol=0.01)
    np.testing.assert_allclose(row["phi0_rad"], 0.4, atol=0.01)


@settings(max_examples=25, deadline=None)
@given(T_s=st.floats(0.4, 1.6), pre_s=st.floats(0.3, 1.0), A_m=st.floats(0.05, 0.6),
       t_start_s=st.floats(-5.0, 50.0))
def test_T_recovered_for_any_reach(T_s, pre_s, A_m, t_start_s):
    frames = make_trial_frames(T_s=T_s, pre_s=pre_s, A_m=A_m, t_start_s=t_start_s)
    row = analyse(frames).iloc[0]
    assert row["status"] == "ok"
    assert abs(row["T_s"] / T_s - 1) < 0.02
    assert abs(row["t0_s"] - (t_start_s + pre_s)) < 0.01 * T_s
    assert row["t0_s"] < row["t_peak_s"] < row["t0_s"] + row["T_s"]


def test_bad_trials_get_a_status_and_a_reason():
    ok = make_trial_frames("ok", T_s=0.8)
    still = make_trial_frames("still", A_m=0.002)  # peak ~ 0.005 m/s
    cut = make_trial_frames("cut", T_s=0.8)
    cut = cut[cut["t_s"] < 0.5 + 0.3]  # recording stops before the peak speed
    late = make_trial_frames("late", T_s=0.8)
    late = late[late["t_s"] > 0.5 + 0.1]  # recording starts mid-movement, before the peak
    short = make_trial_frames("short").iloc[:5]
    frames = pd.concat([ok, still, cut, late, short], ignore_index=True)
    ids = ["ok", "still", "cut", "late", "short", "absent"]
    out = compute_movements(frames, make_trials(ids), MovementConfig()).set_index("trial_id")
    assert list(out.index) == ids
    assert out.loc["ok", "status"] == "ok"
    expected = {"still": "no_movement", "cut": "no_peak", "late": "incomplete",
                "short": "too_few_frames", "absent": "too_few_frames"}
    for trial, status in expected.items():
        assert out.loc[trial, "status"] == status, (trial, out.loc[trial, "reason"])
        assert isinstance(out.loc[trial, "reason"], str) and out.loc[trial, "reason"]
        assert np.isnan(out.loc[trial, "T_s"])
    assert "below min_peak_speed_mps" in out.loc["still", "reason"]
    assert pd.isna(out.loc["ok", "reason"])
    assert list(out.reset_index().columns) == list(tables.MOVEMENTS_COLUMNS)


def test_movement_running_past_the_end_is_incomplete():
    frames = make_trial_frames("end", T_s=0.8, post_s=0.5)
    frames = frames[frames["t_s"] < 0.5 + 0.7]  # stops at 7/8 of the movement
    row = analyse(frames).iloc[0]
    assert row["status"] == "incomplete"


def _store(frames: pd.DataFrame, trials: pd.DataFrame) -> duckdb.DuckDBPyConnection:
    """In-memory store: the schema's ingest tables (object_frames empty), rows by name."""
    con = duckdb.connect(":memory:")
    for table, rows in ((schema.TRIALS, trials), (schema.ARM_FRAMES, frames),
                        (schema.OBJECT_FRAMES, None)):
        con.execute(table.ddl())
        if rows is not None:
            con.register("rows", rows)
            con.execute(f'INSERT INTO "{table.name}" BY NAME SELECT * FROM rows')
            con.unregister("rows")
    return con


def test_run_writes_the_movements_table():
    frames = pd.concat([make_trial_frames("a", T_s=0.7), make_trial_frames("b", T_s=1.1)])
    trials = make_trials(["a", "b"])
    con = _store(frames, pd.concat([trials, pd.DataFrame(
        {"trial_id": ["bad"], "participant": "p1", "task": "pickup",
         "target_width_m": 0.02})]).assign(status=["ok", "ok", "ok"]))
    con.execute(f"UPDATE {tables.TRIALS} SET status = 'skipped' WHERE trial_id = 'bad'")
    counts = STAGE.run(con, Config())
    assert counts == {tables.MOVEMENTS: 2, tables.SUBMOVEMENTS: 2}
    got = con.execute(f"SELECT trial_id, status, T_s FROM {tables.MOVEMENTS} "
                      "ORDER BY trial_id").fetchall()
    assert [g[0] for g in got] == ["a", "b"]
    np.testing.assert_allclose([g[2] for g in got], [0.7, 1.1], rtol=0.02)
    cols = [c[0] for c in con.execute(f"DESCRIBE {tables.MOVEMENTS}").fetchall()]
    assert cols == list(tables.MOVEMENTS_COLUMNS)


def test_peak_time_is_robust_to_noise():
    # filtered 0.5 mm noise: t_peak within 3 % of T1 (~12 ms) of the planted peak t0 + T/2;
    # the 11-frame parabola beats the 3-frame one on average
    T_s = 0.8
    errors: dict[int, list[float]] = {3: [], 11: []}
    for seed in range(8):
        frames = make_trial_frames(T_s=T_s, filtered=True, noise_m=0.0005, seed=seed)
        for w in errors:
            row = analyse(frames, peak_window_frames=w).iloc[0]
            errors[w].append(abs(row["t_peak_s"] - (0.5 + T_s / 2)))
    assert max(errors[11]) < 0.03 * T_s / 2
    assert np.mean(errors[11]) < np.mean(errors[3])


# --- the steps of compute_movements, on hand-made arrays --------------------------------

def _layout(t_s: np.ndarray, codes: np.ndarray, n_trials: int):
    return movements._trial_layout(codes, t_s, n_trials)


def _closed_form_minimum_jerk_speed(t: np.ndarray, t0: float, T: float, A: float) -> np.ndarray:
    """Eq. 13 differentiated: (A/T)·30τ²(1 − τ)², τ = (t − t0)/T in [0, 1], else 0."""
    tau = np.clip((t - t0) / T, 0.0, 1.0)
    return A / T * 30 * tau**2 * (1 - tau) ** 2


def test_run_around_peak_and_its_crossings_on_triangles():
    # trial a: 0 0 1 2 3 4 3 2 1 0 0 at 10 Hz, threshold 2.5 -> run = frames 4..6,
    # crossings midway: 0.35 s and 0.65 s. Trial b: an earlier blip (3 at frame 1) above its
    # threshold 2.75 is not part of the run around the peak 5.5 (frames 5, 6); crossings at
    # t4 + 0.1 * (2.75 - 1)/(5 - 1) and t6 + 0.1 * (5.5 - 2.75)/(5.5 - 1). Trial c is not ok.
    va = [0, 0, 1, 2, 3, 4, 3, 2, 1, 0, 0]
    vb = [0, 3, 0, 0, 1, 5, 5.5, 1, 0, 0, 0]
    vc = [0, 1, 2, 1, 0]
    v = np.array(va + vb + vc, dtype=float)
    codes = np.repeat([0, 1, 2], [11, 11, 5])
    t = np.r_[np.arange(11) * 0.1, 10 + np.arange(11) * 0.1, 20 + np.arange(5) * 0.1]
    threshold = np.array([2.5, 2.75, 1.0])
    ipeak = np.array([5, 11 + 6, 22 + 2])
    ok = np.array([True, True, False])
    first, last = movements._run_around_peak(v, codes, threshold, ipeak, ok)
    np.testing.assert_array_equal(first, [4, 11 + 5, 0])
    np.testing.assert_array_equal(last, [6, 11 + 6, 0])
    ta, tb = movements._threshold_crossings(t, v, threshold, first, last, ok)
    # tolerance: rounding of a few float operations on times of order 10 s
    np.testing.assert_allclose(ta[:2], [0.35, 10.4 + 0.1 * 1.75 / 4], atol=1e-12)
    np.testing.assert_allclose(tb[:2], [0.65, 10.6 + 0.1 * 2.75 / 4.5], atol=1e-12)
    assert np.isnan(ta[2]) and np.isnan(tb[2])


@settings(max_examples=60, deadline=None)
@given(speeds=st.lists(st.lists(st.floats(0.0, 2.0), min_size=1, max_size=15),
                       min_size=1, max_size=4),
       fraction=st.floats(0.01, 1.0))
def test_run_around_peak_is_the_maximal_run_above_threshold(speeds, fraction):
    # the documented rule: every frame of the run is >= its trial's threshold, it contains the
    # fastest frame, and the frames just before and after it (if any) are below threshold
    v = np.concatenate([np.asarray(s, dtype=float) for s in speeds])
    codes = np.repeat(np.arange(len(speeds)), [len(s) for s in speeds])
    starts = np.r_[0, np.cumsum([len(s) for s in speeds])[:-1]]
    ipeak = np.array([st_ + int(np.argmax(s)) for st_, s in zip(starts, speeds, strict=True)])
    threshold = fraction * v[ipeak]
    ok = np.ones(len(speeds), dtype=bool)
    first, last = movements._run_around_peak(v, codes, threshold, ipeak, ok)
    frame_threshold = threshold[codes]
    for i in range(len(speeds)):
        assert first[i] <= ipeak[i] <= last[i]
        assert (v[first[i]:last[i] + 1] >= frame_threshold[first[i]:last[i] + 1]).all()
        if first[i] > 0:
            assert v[first[i] - 1] < frame_threshold[first[i] - 1]
        if last[i] < v.size - 1:
            assert v[last[i] + 1] < frame_threshold[last[i] + 1]


@pytest.mark.parametrize("k", [0.02, 0.05, 0.2])
def test_corrected_window_inverts_the_minimum_jerk_crossings(k):
    # τ_k solved numerically from the normalised speed 16τ²(1 − τ)² = k of eq. 13
    t0, T = 0.3, 0.8
    tau = brentq(lambda x: 16 * x**2 * (1 - x) ** 2 - k, 0.0, 0.5, xtol=1e-15)
    got_t0, got_T = movements._corrected_window(np.array([t0 + tau * T]),
                                                np.array([t0 + (1 - tau) * T]), k)
    # tolerance: brentq's 1e-15 root and rounding
    np.testing.assert_allclose(got_T, [T], rtol=1e-12)
    np.testing.assert_allclose(got_t0, [t0], atol=1e-12)


def test_peak_time_is_the_vertex_of_a_sampled_parabola():
    # a degree-2 least-squares fit reproduces a parabola exactly: the vertex, 0.37 frame
    # after frame 20, comes back to rounding; a flat speed keeps the fastest frame's time
    t = 2.0 + np.arange(41) / RATE_HZ
    vertex = t[20] + 0.37 / RATE_HZ
    v = np.r_[2.0 - 50.0 * (t - vertex) ** 2, np.ones(41)]
    t2 = np.r_[t, 5.0 + np.arange(41) / RATE_HZ]
    codes = np.repeat([0, 1], 41)
    layout = _layout(t2, codes, 2)
    ipeak = np.array([20, 41 + 20])
    ok = np.array([True, True])
    t_peak = movements._peak_time(t2, v, ipeak, layout, ok, 11)
    np.testing.assert_allclose(t_peak, [vertex, t2[41 + 20]], atol=1e-9)  # 1 ns: rounding


def test_fit_is_kept_only_within_half_to_twice_the_start_duration():
    # exact minimum-jerk samples (T = 0.8 s): started at T = 0.84 s the fit finds 0.8 s and is
    # kept; started at 0.35 s it also finds 0.8 s (> 2 × 0.35), so the start window stands;
    # started at 0.01 s fewer than 4 frames enter the fit and the start window stands
    t = np.arange(0.0, 2.0, 1 / RATE_HZ)
    v = _closed_form_minimum_jerk_speed(t, 0.5, 0.8, 0.3)
    t3 = np.r_[t, 10 + t, 20 + t]
    v3 = np.r_[v, v, v]
    codes = np.repeat([0, 1, 2], t.size)
    layout = _layout(t3, codes, 3)
    t0 = np.array([0.51, 10.5, 20.5])
    T = np.array([0.84, 0.35, 0.01])
    ok = np.ones(3, dtype=bool)
    got_t0, got_T, fitted = movements._fitted_window(t3, v3, layout, t0, T, ok, 0.25)
    np.testing.assert_array_equal(fitted, [True, False, False])
    np.testing.assert_allclose([got_t0[0], got_T[0]], [0.5, 0.8], atol=1e-6)  # exact data
    np.testing.assert_array_equal(got_t0[1:], t0[1:])
    np.testing.assert_array_equal(got_T[1:], T[1:])


def test_window_may_reach_one_frame_beyond_the_recording():
    # recording 0..1 s at 100 Hz; the rule: incomplete when the window reaches more than one
    # frame (0.01 s) beyond it; then too_few_frames when round(T/dt) + 1 < 10
    t = np.arange(101) * 0.01
    cases = [(-0.009, 0.5, "ok"), (-0.011, 0.5, "incomplete"), (0.6, 0.409, "ok"),
             (0.6, 0.42, "incomplete"), (0.2, 0.08, "too_few_frames"), (0.2, 0.09, "ok")]
    n = len(cases)
    codes = np.repeat(np.arange(n), t.size)
    t_all = np.tile(t, n)
    layout = _layout(t_all, codes, n)
    status = np.full(n, "ok", dtype=object)
    reason = np.full(n, None, dtype=object)
    t0 = np.array([c[0] for c in cases])
    T = np.array([c[1] for c in cases])
    got, why = movements._window_status(status, reason, t0, T, layout, 10)
    assert list(got) == [c[2] for c in cases]
    assert [r is None for r in why] == [c[2] == "ok" for c in cases]
    assert list(status) == ["ok"] * n  # the input is not changed


def test_trials_without_any_frames_are_too_few_frames():
    frames = make_trial_frames("a").iloc[:0]
    out = compute_movements(frames, make_trials(["a", "b"]), MovementConfig())
    assert list(out["status"]) == ["too_few_frames", "too_few_frames"]
    assert list(out["reason"]) == ["0 frames in the recording, need at least 10"] * 2
    assert out["T_s"].isna().all()
