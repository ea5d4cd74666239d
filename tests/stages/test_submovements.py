"""Every movement of a recording, and the choice of the analysed one.

docs/method.md §Movements of a recording. The speed traces are planted from closed forms:
sums of minimum-jerk bells (eq. 13, v = A/T·30τ²(1 − τ)²); the fingertip moves along each
bell's own direction by A·(10τ³ − 15τ⁴ + 6τ⁵).
"""

from __future__ import annotations

import duckdb
import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from pipeline import schema, tables
from pipeline.config import Config, MovementConfig, QualityConfig, SwivelConfig
from pipeline.stages import movements
from pipeline.stages.movements import STAGE, compute, compute_movement_tables
from tests.shared_data import SHARED_DATA

RATE_HZ = 120.0
FRAME_S = 1.0 / RATE_HZ
KTH = SHARED_DATA / "motive-csv" / "kth-handover-sample"


def _unit_speed(x: np.ndarray) -> np.ndarray:
    """g(τ) = 30τ²(1 − τ)² of eq. 13 (τ clipped to [0, 1])."""
    x = np.clip(x, 0.0, 1.0)
    return 30 * x**2 * (1 - x) ** 2


def _unit_position(x: np.ndarray) -> np.ndarray:
    """∫g = 10τ³ − 15τ⁴ + 6τ⁵ (τ clipped to [0, 1])."""
    x = np.clip(x, 0.0, 1.0)
    return 10 * x**3 - 15 * x**4 + 6 * x**5


def reach_frames(bells, duration_s: float, trial_id: str = "t", p_start=(0.0, 0.0, 0.0),
                 directions=None, phi_per_m: float = 2.0) -> pd.DataFrame:
    """``arm_frames`` rows of minimum-jerk bells ``(t0 s, T s, A m)``, planted speed.

    The speed column is the sum of the bells' speeds; the fingertip moves A along each
    bell's unit direction (default +x, then alternately −x: reach, withdraw, ...); Φ grows
    by ``phi_per_m`` rad per metre travelled.
    """
    t = np.arange(round(duration_s * RATE_HZ) + 1) / RATE_HZ
    if directions is None:
        directions = [(1.0, 0.0, 0.0) if i % 2 == 0 else (-1.0, 0.0, 0.0)
                      for i in range(len(bells))]
    pos = np.tile(np.asarray(p_start, dtype=float), (t.size, 1))
    v = np.zeros(t.size)
    travelled = np.zeros(t.size)
    for (t0, T, A), d in zip(bells, directions, strict=True):
        x = (t - t0) / T
        v = v + A / T * _unit_speed(x)
        pos = pos + A * _unit_position(x)[:, None] * np.asarray(d, dtype=float)
        travelled = travelled + A * _unit_position(x)
    return pd.DataFrame({
        "trial_id": trial_id, "frame": np.arange(t.size), "t_s": t,
        "f_x": pos[:, 0], "f_y": pos[:, 1], "f_z": pos[:, 2],
        "phi_rad": phi_per_m * travelled, "p_speed_mps": v,
        "excluded": False, "phi_conditioned": True})


def trial_rows(ids, task="pickup", t_start_s=np.nan, t_end_s=np.nan, object_path=None):
    return pd.DataFrame({"trial_id": list(ids), "participant": "p1", "task": task,
                         "target_width_m": 0.02, "t_start_s": t_start_s, "t_end_s": t_end_s,
                         "object_path": object_path})


def analyse(frames, trials=None, objects=None, swivel=None, **overrides):
    if trials is None:
        trials = trial_rows(list(dict.fromkeys(frames["trial_id"])))
    out = compute_movement_tables(frames, trials, MovementConfig(**overrides), objects,
                                  swivel)
    return out[tables.MOVEMENTS], out[tables.SUBMOVEMENTS]


def object_rows(frames: pd.DataFrame, position: np.ndarray) -> pd.DataFrame:
    return pd.DataFrame({"trial_id": frames["trial_id"].to_numpy(),
                         "frame": frames["frame"].to_numpy(), "t_s": frames["t_s"].to_numpy(),
                         "o_x": position[:, 0], "o_y": position[:, 1], "o_z": position[:, 2]})


# --- detection ------------------------------------------------------------------------

def test_two_separated_reaches_are_two_movements_within_a_frame():
    planted = [(0.5, 0.8, 0.3), (2.0, 1.0, 0.4)]
    mv, sub = analyse(reach_frames(planted, 3.5))
    assert list(sub["status"]) == ["ok", "ok"]
    assert list(sub["seq"]) == [0, 1]
    for (t0, T, A), (_, row) in zip(planted, sub.iterrows(), strict=True):
        assert abs(row["t0_s"] - t0) < FRAME_S
        assert abs(row["T_s"] - T) < FRAME_S
        # peak speed of eq. 13 is 1.875 A/T at the middle; A = |Pf − P0| (reach, then back)
        np.testing.assert_allclose(row["peak_speed_mps"], 1.875 * A / T, rtol=1e-3)
        assert abs(row["t_peak_s"] - (t0 + T / 2)) < 0.002
        np.testing.assert_allclose(row["A_m"], A, rtol=0.01)
    assert sub["in_window"].all()
    # fastest: the second reach (0.75 m/s against 0.70 m/s)
    assert list(sub["selected"]) == [False, True]
    row = mv.iloc[0]
    assert (row["status"], row["selected_by"], row["n_submovements"]) == ("ok", "fastest", 2)
    assert row["t0_s"] == sub["t0_s"].iloc[1] and row["T_s"] == sub["T_s"].iloc[1]
    np.testing.assert_allclose([row["p0_x"], row["pf_x"]], [0.3, 0.3 - 0.4], atol=1e-3)


def _overlap_for_dip(dip_fraction: float, T: float) -> float:
    """Onset spacing of two equal bells whose sum dips to ``dip_fraction`` × their peak.

    By symmetry the dip is midway, at τ = (1 + δ)/2 of each bell (δ = spacing / T), where the
    sum is 2·g(τ); the peak of one bell is g(1/2) = 1.875 (eq. 13).
    """
    tau = brentq(lambda x: 2 * _unit_speed(np.array(x)) - dip_fraction * 1.875, 0.5, 1.0,
                 xtol=1e-14)
    return (2 * tau - 1) * T


def test_reach_and_withdraw_without_rest_are_two_movements():
    T, A = 0.8, 0.3
    d = _overlap_for_dip(0.3, T)
    frames = reach_frames([(0.5, T, A), (0.5 + d, T, A)], 3.0)
    # the planted trace does dip to 30 % of a peak between them
    v = frames["p_speed_mps"].to_numpy()
    between = (frames["t_s"] > 0.5 + T / 2) & (frames["t_s"] < 0.5 + d + T / 2)
    np.testing.assert_allclose(v[between].min() / v.max(), 0.3, atol=0.01)
    _, sub = analyse(frames)
    assert list(sub["status"]) == ["ok", "ok"]
    # the neighbour's overlap biases each fit slightly; the outer ends stay within ~1 frame
    # and the durations within 5 % of T
    assert abs(sub["t0_s"].iloc[0] - 0.5) < 1.0 * FRAME_S
    end = sub["t0_s"].iloc[1] + sub["T_s"].iloc[1]
    assert abs(end - (0.5 + d + T)) < 1.0 * FRAME_S
    np.testing.assert_allclose(sub["T_s"], [T, T], rtol=0.05)
    # the first window ends after the second begins: the hand never came to rest
    assert sub["t0_s"].iloc[0] + sub["T_s"].iloc[0] > sub["t0_s"].iloc[1]


def test_window_ending_at_a_dip_takes_the_dip_as_its_crossing():
    # window_method = "corrected": the first movement's rising crossing of 5 % of its peak
    # lies at τ_0.05 of the planted bell (the second is still 0 there); its run ends at the
    # dip frame, read as a crossing of k_b = v_dip / peak, so (method.md §Movements of a
    # recording) T = (t_dip − t_a)/(1 − τ_0.05 − τ_kb), with τ_k solving 16τ²(1 − τ)² = k
    T, A = 0.8, 0.3
    d = _overlap_for_dip(0.3, T)
    frames = reach_frames([(0.5, T, A), (0.5 + d, T, A)], 3.0)
    t, v = frames["t_s"].to_numpy(), frames["p_speed_mps"].to_numpy()
    between = np.flatnonzero((t > 0.5 + T / 2) & (t < 0.5 + d + T / 2))
    i_dip = between[np.argmin(v[between])]
    peak = v[t < 0.5 + T / 2 + 0.05].max()

    def tau(k):
        return brentq(lambda x: 16 * x**2 * (1 - x) ** 2 - k, 0.0, 0.5, xtol=1e-15)

    t_a = 0.5 + tau(0.05 * peak / (1.875 * A / T)) * T  # the bell's own 5 % crossing
    expected_T = (t[i_dip] - t_a) / (1 - tau(0.05) - tau(v[i_dip] / peak))
    _, sub = analyse(frames, window_method="corrected")
    # tolerance: the linear interpolation of the rising crossing between frames (~0.1 ms
    # on this flank), scaled by 1/(1 − τ_a − τ_b) ≈ 1.5
    np.testing.assert_allclose(sub["T_s"].iloc[0], expected_T, atol=5e-4)
    np.testing.assert_allclose(sub["t0_s"].iloc[0], t_a - tau(0.05) * expected_T, atol=5e-4)


def test_a_shallow_dip_does_not_separate():
    # dip to 60 % of the peaks, above separation_fraction = 0.5: one movement; with
    # separation_fraction = 0.7 it is two
    T, A = 0.8, 0.3
    frames = reach_frames([(0.5, T, A), (0.5 + _overlap_for_dip(0.6, T), T, A)], 3.0)
    assert len(analyse(frames)[1]) == 1
    assert len(analyse(frames, separation_fraction=0.7)[1]) == 2


def test_idle_noise_alone_is_no_movement():
    rng = np.random.default_rng(5)
    frames = reach_frames([], 4.0)
    frames["p_speed_mps"] = rng.uniform(0.0, 0.04, len(frames))  # below 0.05 m/s
    mv, sub = analyse(frames)
    assert sub.empty
    assert mv["status"].iloc[0] == "no_movement"
    assert mv["n_submovements"].iloc[0] == 0 and pd.isna(mv["selected_by"].iloc[0])
    assert list(sub.columns) == list(tables.SUBMOVEMENTS_COLUMNS)


def test_idle_noise_around_a_reach_leaves_one_movement():
    rng = np.random.default_rng(6)
    frames = reach_frames([(1.5, 0.9, 0.35)], 4.0)
    frames["p_speed_mps"] += rng.uniform(0.0, 0.02, len(frames))
    mv, sub = analyse(frames)
    assert len(sub) == 1 and mv["selected_by"].iloc[0] == "only"
    assert abs(mv["T_s"].iloc[0] / 0.9 - 1) < 0.02  # method.md §Movement window: 2 %


def _falls_below(side, h: float, f: float) -> bool:
    """Walking outward, the speed drops below f·h before it exceeds h (False if it never does)."""
    for x in side:
        if x > h:
            return False
        if x < f * h:
            return True
    return False


@settings(max_examples=200, deadline=None)
@given(v=st.lists(st.floats(0.0, 2.0), min_size=1, max_size=25),
       f=st.floats(0.05, 0.95), floor=st.floats(0.0, 1.0))
def test_separated_peaks_follow_the_documented_rule(v, f, floor):
    # brute force of method.md §Movements of a recording: a local maximum (plateaus: one
    # frame) at least `floor` high is a movement when, on each side, the speed falls below
    # f × its height before it reaches a higher speed (or the recording's end, read as 0)
    v = np.asarray(v)
    padded = np.r_[0.0, v, 0.0]
    got = set(movements._separated_peaks(v, floor, f).tolist())
    expected = set()
    i = 1
    while i < padded.size - 1:
        j = i
        while j + 1 < padded.size - 1 and padded[j + 1] == padded[i]:
            j += 1  # plateau i..j
        h = padded[i]
        if padded[i - 1] < h and padded[j + 1] < h and h >= floor:
            if _falls_below(padded[i - 1::-1], h, f) and _falls_below(padded[j + 1:], h, f):
                expected.add(int((i + j) // 2) - 1)
        i = j + 1
    assert got == expected


# --- the window of a movement -----------------------------------------------------------

@pytest.mark.parametrize(("k_a", "k_b"), [(0.05, 0.3), (0.2, 0.05), (0.1, 0.45)])
def test_corrected_window_with_a_different_fraction_at_each_end(k_a, k_b):
    # the crossings of k_a·peak (rising) and k_b·peak (falling) of eq. 13, solved numerically
    t0, T = 0.4, 0.9
    tau_a = brentq(lambda x: 16 * x**2 * (1 - x) ** 2 - k_a, 0.0, 0.5, xtol=1e-15)
    tau_b = brentq(lambda x: 16 * x**2 * (1 - x) ** 2 - k_b, 0.0, 0.5, xtol=1e-15)
    got_t0, got_T = movements._corrected_window(np.array([t0 + tau_a * T]),
                                                np.array([t0 + (1 - tau_b) * T]),
                                                np.array([k_a]), np.array([k_b]))
    np.testing.assert_allclose(got_T, [T], rtol=1e-12)  # brentq's root and rounding
    np.testing.assert_allclose(got_t0, [t0], atol=1e-12)


def test_excluded_leading_frames_with_a_huge_speed_are_not_a_movement():
    frames = reach_frames([(1.0, 0.8, 0.3)], 2.5)
    frames.loc[:4, "p_speed_mps"] = 25.0  # a rest pose snapping into the take
    _, sub = analyse(frames)
    assert len(sub) == 2 and sub["status"].iloc[0] == "incomplete"  # unflagged: a movement
    frames["excluded"] = frames["frame"] < 5
    mv, sub = analyse(frames)
    assert list(sub["status"]) == ["ok"]
    assert abs(sub["t0_s"].iloc[0] - 1.0) < FRAME_S
    assert mv["peak_speed_mps"].iloc[0] < 1.0
    frames.loc[:4, "p_speed_mps"] = np.nan  # as ingest writes them: NULL
    assert list(analyse(frames)[1]["status"]) == ["ok"]


def test_excluded_frames_do_not_lift_an_idle_recording_above_the_floor():
    frames = reach_frames([], 3.0)
    frames["p_speed_mps"] = 0.01
    frames.loc[:4, ["p_speed_mps", "excluded"]] = [40.0, True]
    mv, sub = analyse(frames)
    assert sub.empty and mv["status"].iloc[0] == "no_movement"
    assert "0.0100 m/s is below min_peak_speed_mps" in mv["reason"].iloc[0]


def test_movement_under_way_at_the_start_of_the_span_is_incomplete():
    # the span starts (after 0.6 s of excluded rest pose) at 0.7 s, inside a reach from
    # 0.5 s: incomplete; the later reach is analysed
    frames = reach_frames([(0.5, 0.8, 0.3), (2.0, 0.8, 0.3)], 3.2)
    frames["excluded"] = frames["t_s"] < 0.7 - 1e-9
    mv, sub = analyse(frames)
    assert list(sub["status"]) == ["incomplete", "ok"]
    assert (mv["selected_by"].iloc[0], mv["n_submovements"].iloc[0]) == ("only", 1)
    assert abs(mv["t0_s"].iloc[0] - 2.0) < FRAME_S


def test_a_trial_without_an_ok_movement_keeps_a_status():
    # one reach cut by the end of the recording before its peak: no_peak, as with one window
    frames = reach_frames([(0.5, 0.8, 0.3)], 0.5 + 0.3)
    mv, sub = analyse(frames)
    assert list(sub["status"]) == ["incomplete"]
    assert mv["status"].iloc[0] == "no_peak" and "last frame" in mv["reason"].iloc[0]
    assert mv[["t0_s", "T_s"]].isna().all(axis=None) and not sub["selected"].any()
    # the peak inside, the end cut off: incomplete, with the reason of the movement
    frames = reach_frames([(0.5, 0.8, 0.3)], 0.5 + 0.7)
    mv, _ = analyse(frames)
    assert mv["status"].iloc[0] == "incomplete" and isinstance(mv["reason"].iloc[0], str)


def test_trials_in_any_order():
    # rows follow the trials' order, whatever the order of their ids and of the frames
    frames = pd.concat([reach_frames([(0.5, 0.8, 0.3)], 2.0, "a"),
                        reach_frames([(0.4, 1.1, 0.2)], 2.0, "b")]).iloc[::-1]
    mv, sub = analyse(frames, trials=trial_rows(["b", "a"]))
    assert list(mv["trial_id"]) == ["b", "a"] and list(sub["trial_id"]) == ["b", "a"]
    np.testing.assert_allclose(mv["t0_s"], [0.4, 0.5], atol=FRAME_S)
    np.testing.assert_allclose(mv["T_s"], [1.1, 0.8], atol=FRAME_S)
    np.testing.assert_allclose(mv["A_m"], [0.2, 0.3], rtol=0.01)


# --- selection --------------------------------------------------------------------------

# four reaches: (t0 s, T s, A m) -> peak 1.875 A/T: 0.47, 0.94, 0.78, 0.47 m/s
FOUR = [(0.5, 0.4, 0.1), (1.5, 0.6, 0.3), (2.8, 1.2, 0.5), (4.6, 0.8, 0.2)]


@pytest.mark.parametrize(("rule", "expected"),
                         [("fastest", 1), ("first", 0), ("last", 3), ("largest", 2)])
def test_select_rule_picks_the_documented_movement(rule, expected):
    mv, sub = analyse(reach_frames(FOUR, 6.0), select=rule)
    assert list(sub["status"]) == ["ok"] * 4
    assert list(sub["selected"]) == [i == expected for i in range(4)]
    row = mv.iloc[0]
    assert (row["selected_by"], row["n_submovements"]) == (rule, 4)
    t0, T, A = FOUR[expected]
    assert abs(row["t0_s"] - t0) < FRAME_S and abs(row["T_s"] - T) < FRAME_S
    np.testing.assert_allclose(row["A_m"], A, rtol=0.01)


def test_search_window_restricts_the_candidates():
    frames = reach_frames(FOUR, 6.0)
    # peaks at 0.7, 1.8, 3.4, 5.0 s: a window 3.0-4.0 s holds only the third
    mv, sub = analyse(frames, trials=trial_rows(["t"], t_start_s=3.0, t_end_s=4.0))
    assert list(sub["in_window"]) == [False, False, True, False]
    assert list(sub["selected"]) == [False, False, True, False]
    assert (mv["selected_by"].iloc[0], mv["n_submovements"].iloc[0]) == ("only", 1)
    # an open end: from 1.0 s on, three candidates, the fastest is the second reach
    mv, sub = analyse(frames, trials=trial_rows(["t"], t_start_s=1.0))
    assert list(sub["in_window"]) == [False, True, True, True]
    assert (mv["selected_by"].iloc[0], mv["n_submovements"].iloc[0]) == ("fastest", 3)
    # nothing inside: no_movement, the reason names the window
    mv, _ = analyse(frames, trials=trial_rows(["t"], t_start_s=5.5, t_end_s=5.9))
    assert mv["status"].iloc[0] == "no_movement"
    assert "[5.500, 5.900] s" in mv["reason"].iloc[0]


def _two_reaches_and_an_object():
    """A fast reach along +x to (0.3, 0, 0), then a slower one along +y to (0.3, 0.4, 0)."""
    bells = [(0.5, 0.6, 0.3), (2.0, 1.0, 0.4)]
    frames = reach_frames(bells, 3.5, directions=[(1, 0, 0), (0, 1, 0)])
    return bells, frames


def test_pickup_takes_the_movement_ending_nearest_the_object():
    _, frames = _two_reaches_and_an_object()
    obj = np.tile([0.3, 0.45, 0.0], (len(frames), 1))  # 5 cm beyond the second end point
    trials = trial_rows(["t"], task="pickup", object_path="obj.csv")
    mv, sub = analyse(frames, trials=trials, objects=object_rows(frames, obj))
    # |F(t0+T) − O|: (0.3, 0, 0) to (0.3, 0.45, 0) and (0.3, 0.4, 0) to it
    np.testing.assert_allclose(sub["object_distance_m"], [0.45, 0.05], atol=1e-3)
    assert list(sub["selected"]) == [False, True]
    assert mv["selected_by"].iloc[0] == "object_nearest"
    # the same object on a trial that names no object recording: the rule (fastest)
    mv, sub = analyse(frames, trials=trial_rows(["t"]), objects=object_rows(frames, obj))
    assert mv["selected_by"].iloc[0] == "fastest" and list(sub["selected"]) == [True, False]


def test_pickup_takes_the_reach_not_a_corrective_movement_after_it():
    """A 0.4 m reach ending 6 cm short of the object, then a 4 cm correction ending 2 cm
    from it: both end within carry_distance_m (0.3 m); the reach approaches by
    |(0.3,0.46)-(0.3,0)| - 0.06 = 0.40 m, the correction by 0.06 - 0.02 = 0.04 m."""
    bells = [(0.5, 1.0, 0.4), (2.0, 0.4, 0.04)]
    frames = reach_frames(bells, 3.0, directions=[(0, 1, 0), (0, 1, 0)])
    obj = np.tile([0.0, 0.46, 0.0], (len(frames), 1))
    trials = trial_rows(["t"], task="pickup", object_path="obj.csv")
    mv, sub = analyse(frames, trials=trials, objects=object_rows(frames, obj))
    np.testing.assert_allclose(sub["object_distance_m"], [0.06, 0.02], atol=1e-3)
    np.testing.assert_allclose(sub["object_approach_m"], [0.40, 0.04], atol=1e-3)
    assert list(sub["selected"]) == [True, False]
    assert mv["selected_by"].iloc[0] == "object_nearest"
    # beyond grasp (carry_distance_m = 0.05 m): only the correction ends within it
    mv, sub = analyse(frames, trials=trials, objects=object_rows(frames, obj),
                      carry_distance_m=0.05)
    assert list(sub["selected"]) == [False, True]


def test_delivery_takes_the_movement_carrying_the_object():
    bells, frames = _two_reaches_and_an_object()
    f = frames[["f_x", "f_y", "f_z"]].to_numpy()
    t = frames["t_s"].to_numpy()
    # the object rides 0.1 m above the fingertip during the second reach; before it lies
    # 1 m away (the first reach does not move it), after it stays where it was put
    t0, T, A = bells[1]
    held = (t >= t0) & (t <= t0 + T)
    lift = np.array([0.0, 0.0, 0.1])
    obj = np.where(held[:, None], f + lift, np.nan)
    obj[t < t0] = f[held][0] + lift
    obj[t < t0 - 0.5] = [1.3, 0.0, 0.0]
    obj[t > t0 + T] = f[held][-1] + lift
    trials = trial_rows(["t"], task="delivery", object_path="obj.csv")
    mv, sub = analyse(frames, trials=trials, objects=object_rows(frames, obj))
    # carried: the second reach's straight path, A = 0.4 m (its window is the planted one
    # within a frame, where the speed is ~0); the first carries nothing
    np.testing.assert_allclose(sub["object_carried_m"], [0.0, A], atol=1e-3)
    np.testing.assert_allclose(sub["object_distance_m"].iloc[1], 0.1, atol=1e-3)
    assert list(sub["selected"]) == [False, True]
    assert mv["selected_by"].iloc[0] == "object_carried"
    # the object 1 m away until the middle of the reach, then 0.1 m above the fingertip:
    # the jump is no travel with the hand, the rest is A·(1 − s(1/2)) = A/2
    late = obj.copy()
    late[t < t0 + T / 2] = [1.3, 0.0, 0.0]
    _, sub = analyse(frames, trials=trials, objects=object_rows(frames, late))
    np.testing.assert_allclose(sub["object_carried_m"].iloc[1], A / 2, atol=0.01)
    # carried only beyond carry_distance_m = 0.05: nothing counts, the rule decides
    mv, sub = analyse(frames, trials=trials, objects=object_rows(frames, obj),
                      carry_distance_m=0.05)
    assert (sub["object_carried_m"] == 0).all()
    assert mv["selected_by"].iloc[0] == "fastest" and list(sub["selected"]) == [True, False]


# --- Φ conditioning ---------------------------------------------------------------------

@pytest.mark.parametrize(("ill_share", "status"), [(0.1, "ok"), (0.3, "ill_conditioned")])
def test_phi_status_from_the_share_of_ill_conditioned_frames(ill_share, status):
    frames = reach_frames([(0.5, 1.0, 0.3)], 2.0)
    t = frames["t_s"].to_numpy()
    # frames in [0.5, 1.5] s: 121 (120 Hz, both ends included); the first ill_share of them
    inside = np.flatnonzero((t >= 0.5 - 1e-9) & (t <= 1.5 + 1e-9))
    n_ill = round(ill_share * inside.size)
    frames["phi_conditioned"] = True
    frames.loc[inside[:n_ill], "phi_conditioned"] = False
    frames.loc[:10, "phi_conditioned"] = False  # outside the window: not counted
    mv, _ = analyse(frames)
    row = mv.iloc[0]
    assert abs(row["t0_s"] - 0.5) < 1e-6 and abs(row["T_s"] - 1.0) < 1e-6  # exact data
    np.testing.assert_allclose(row["phi_ill_share"], n_ill / inside.size, rtol=1e-12)
    assert row["phi_status"] == status
    # Φ = 2 rad/m × 0.3 m = 0.6 rad over the reach: kept at the ends; ΔΦ only when ok
    np.testing.assert_allclose([row["phi0_rad"], row["phif_rad"]], [0.0, 0.6], atol=1e-6)
    if status == "ok":
        np.testing.assert_allclose(row["delta_phi_rad"], 0.6, atol=1e-6)
    else:
        assert row[["delta_phi_rad", "delta_phi1_rad", "delta_phi2_rad"]].isna().all()
    # [swivel] include_ill_conditioned keeps ΔΦ (the status still says it)
    kept = analyse(frames, swivel=SwivelConfig(include_ill_conditioned=True))[0].iloc[0]
    assert kept["phi_status"] == status
    np.testing.assert_allclose(kept["delta_phi_rad"], 0.6, atol=1e-6)


def test_phi_conditioned_null_counts_as_conditioned():
    frames = reach_frames([(0.5, 1.0, 0.3)], 2.0)
    frames["phi_conditioned"] = pd.array([None] * len(frames), dtype="boolean")
    row = analyse(frames)[0].iloc[0]
    assert (row["phi_ill_share"], row["phi_status"]) == (0.0, "ok")


# --- the stage --------------------------------------------------------------------------

def _store(frames: pd.DataFrame, trials: pd.DataFrame,
           objects: pd.DataFrame | None = None) -> duckdb.DuckDBPyConnection:
    """An in-memory store with the schema's ingest tables, the frames inserted by name."""
    con = duckdb.connect(":memory:")
    for table, frame in ((schema.TRIALS, trials), (schema.ARM_FRAMES, frames),
                         (schema.OBJECT_FRAMES, objects)):
        con.execute(table.ddl())
        if frame is not None:
            con.register("rows", frame)
            con.execute(f'INSERT INTO "{table.name}" BY NAME SELECT * FROM rows')
            con.unregister("rows")
    return con


def test_stage_writes_both_tables_and_takes_suspect_trials_on_request():
    frames = pd.concat([reach_frames(FOUR, 6.0, "a"), reach_frames([(0.5, 0.8, 0.3)], 2.0, "b"),
                        reach_frames([(0.5, 0.7, 0.3)], 2.0, "c")])
    trials = trial_rows(["a", "b", "c"]).assign(status=["ok", "suspect", "skipped"])
    con = _store(frames, trials)
    assert STAGE.run(con, Config()) == {tables.MOVEMENTS: 1, tables.SUBMOVEMENTS: 4}
    for table in (tables.MOVEMENTS, tables.SUBMOVEMENTS):
        cols = [c[0] for c in con.execute(f"DESCRIBE {table}").fetchall()]
        assert cols == list(schema.table(table).column_names)
    got = con.execute(f"SELECT trial_id, seq, selected FROM {tables.SUBMOVEMENTS} "
                      "ORDER BY trial_id, seq").fetchall()
    assert got == [("a", 0, False), ("a", 1, True), ("a", 2, False), ("a", 3, False)]
    config = Config(quality=QualityConfig(include_suspect=True))
    assert STAGE.run(con, config) == {tables.MOVEMENTS: 2, tables.SUBMOVEMENTS: 5}
    assert STAGE.config_sections == ("movement", "quality", "swivel")


def test_compute_without_an_object_frames_input():
    frames = reach_frames([(0.5, 0.8, 0.3)], 2.0)
    inputs = {tables.TRIALS: trial_rows(["t"]).assign(status="ok"),
              tables.ARM_FRAMES: frames}
    out = compute(inputs, MovementConfig(), QualityConfig(), SwivelConfig())
    assert out[tables.MOVEMENTS]["status"].tolist() == ["ok"]
    assert out[tables.SUBMOVEMENTS]["object_distance_m"].isna().all()


# --- a real handover ------------------------------------------------------------------

def _wrench_grip(path) -> tuple[np.ndarray, np.ndarray]:
    """Time (s, 120 Hz) and |F| (N) of a Wrench_*_saved.csv (Fx, Fy, Fz first)."""
    force = np.genfromtxt(path, delimiter=",", skip_header=1)[:, :3]
    return np.arange(force.shape[0]) / RATE_HZ, np.linalg.norm(force, axis=1)


def _crossing(t: np.ndarray, f: np.ndarray, level: float, rising: bool, after_s: float) -> float:
    above = f >= level
    edge = (above[1:] & ~above[:-1]) if rising else (~above[1:] & above[:-1])
    return float(t[1:][edge & (t[1:] > after_s)][0])


@pytest.fixture(scope="module")
def handover():
    """Giver (delivery) and taker (pickup) of the KTH sample with the baton as the object."""
    if not KTH.is_dir():
        pytest.skip(f"{KTH} not found: the KTH handover sample is not available")
    from pipeline.io.manifest import RecordingEntry
    from pipeline.runner import run_stages
    from pipeline.stages import INGEST, Recordings

    entries = tuple(RecordingEntry(path=role, source_format="motive-csv", participant=role,
                                   task=task)
                    for role, task in (("giver", "delivery"), ("taker", "pickup")))
    with duckdb.connect() as con:  # ingest alone: the baton is read here, independently
        run_stages(con, Config(), (INGEST,), recordings=Recordings(KTH, entries), workers=1,
                   progress=False)
        recordings = {}
        for _, row in con.execute("SELECT * FROM trials").df().iterrows():
            recordings[str(row["participant"])] = (row.to_dict(), con.execute(
                "SELECT * FROM arm_frames WHERE trial_id = ? ORDER BY frame",
                [row["trial_id"]]).df())
    baton = np.genfromtxt(KTH / "baton_pose_saved.csv", delimiter=",", skip_header=1)[:, :3]
    frames, trials, objects = [], [], []
    for trial, arm in recordings.values():
        frames.append(arm)
        trials.append(trial_rows([trial["trial_id"]], task=trial["task"],
                                 object_path="baton_pose_saved.csv"))
        n = min(len(arm), len(baton))
        objects.append(pd.DataFrame({
            "trial_id": trial["trial_id"], "frame": np.arange(n),
            "t_s": np.arange(n) * float(trial["frame_time_s"]),
            "o_x": baton[:n, 0], "o_y": baton[:n, 1], "o_z": baton[:n, 2]}))
    ids = {role: trial["trial_id"] for role, (trial, _) in recordings.items()}
    out = compute_movement_tables(pd.concat(frames, ignore_index=True),
                                  pd.concat(trials, ignore_index=True), MovementConfig(),
                                  pd.concat(objects, ignore_index=True), SwivelConfig())
    mv = out[tables.MOVEMENTS].set_index("trial_id")
    sub = out[tables.SUBMOVEMENTS]
    arms = {role: arm for role, (_, arm) in recordings.items()}
    return {role: (mv.loc[i], sub[sub["trial_id"].eq(i)].reset_index(drop=True), arms[role])
            for role, i in ids.items()}, baton


def test_handover_giver_analyses_the_carrying_movement(handover):
    roles, baton = handover
    row, sub, arm = roles["giver"]
    t_grip, grip = _wrench_grip(KTH / "Wrench_giver_saved.csv")
    # the giver's own grip: 15-23 N while holding, ~0.1 N once released
    grasp = _crossing(t_grip, grip, 5.0, rising=True, after_s=1.5)  # 1.908 s
    release = _crossing(t_grip, grip, 5.0, rising=False, after_s=grasp)  # 3.467 s
    assert 1.85 < grasp < 1.95 and 3.4 < release < 3.55
    assert grip[(t_grip > 2.1) & (t_grip < 3.1)].min() > 15.0
    assert grip[np.abs(t_grip - 3.75) < 0.05].max() < 0.5

    assert (row["status"], row["selected_by"]) == ("ok", "object_carried")
    t0, end, t_peak = row["t0_s"], row["t0_s"] + row["T_s"], row["t_peak_s"]
    # its peak between grasp and release, its end before the release; its onset the hand
    # closing on the baton, at most 0.25 s before the grip reaches 5 N
    assert grasp < t_peak < release and end < release
    assert grasp - 0.25 < t0 < grasp
    # the baton travels with the hand: wrist 0.85 -> 1.10 m high (±3 cm), the baton's centre
    # 0.21 m (±2 cm) from the wrist throughout the held part of the window
    t = arm["t_s"].to_numpy()
    w = arm[["w_x", "w_y", "w_z"]].to_numpy()
    np.testing.assert_allclose(np.interp([t0, end], t, w[:, 2]), [0.85, 1.10], atol=0.03)
    held = (t >= max(t0, grasp)) & (t <= end)
    np.testing.assert_allclose(np.linalg.norm(w[held] - baton[:t.size][held], axis=1), 0.21,
                               atol=0.02)
    chosen = sub[sub["selected"]].iloc[0]
    assert chosen["object_carried_m"] > 0.4
    # the empty-hand withdrawal 3.66-4.57 s (±0.05 s) is found, faster, and not chosen
    withdrawal = sub[(sub["t0_s"] - 3.66).abs() < 0.05]
    assert len(withdrawal) == 1
    w_row = withdrawal.iloc[0]
    assert abs(w_row["t0_s"] + w_row["T_s"] - 4.57) < 0.05
    assert w_row["status"] == "ok" and not w_row["selected"]
    assert w_row["peak_speed_mps"] > chosen["peak_speed_mps"]
    assert w_row["object_carried_m"] < 0.5 * chosen["object_carried_m"]


def test_handover_taker_analyses_the_movement_ending_at_the_baton(handover):
    roles, _ = handover
    row, sub, _ = roles["taker"]
    t_grip, grip = _wrench_grip(KTH / "Wrench_taker_saved.csv")
    grasp = _crossing(t_grip, grip, 5.0, rising=True, after_s=1.0)  # 3.300 s
    assert 3.25 < grasp < 3.35
    assert (row["status"], row["selected_by"]) == ("ok", "object_nearest")
    chosen = sub[sub["selected"]].iloc[0]
    candidates = sub[(sub["status"] == "ok") & sub["in_window"]]
    # the reach (peak ~2.39 s, 0.78 m/s) brings the fingertip from ~0.9 m to within 0.15 m of
    # the baton's centre and ends 0.2-0.4 s before the grip closes (5 N at 3.30 s); the
    # corrective movement of a few centimetres after it (ending at the grasp, 17 mm nearer)
    # is found but is not the reach
    assert abs(chosen["t_peak_s"] - 2.39) < 0.05
    assert 0.2 < grasp - (chosen["t0_s"] + chosen["T_s"]) < 0.4
    assert chosen["object_distance_m"] < 0.15
    assert chosen["object_approach_m"] > 0.6
    near = candidates[candidates["object_distance_m"] <= 0.3]
    assert chosen["object_approach_m"] == near["object_approach_m"].max()
    final = candidates[(candidates["t0_s"] + candidates["T_s"] - grasp).abs() < 0.1]
    assert len(final) == 1 and final["object_approach_m"].iloc[0] < 0.05


def test_handover_report(handover):
    # the detected movements of each person, for the record (pytest -s shows them)
    roles, _ = handover
    for role, (row, sub, _) in roles.items():
        print(f"\n{role}: selected_by {row['selected_by']}, "
              f"{row['n_submovements']} candidates")
        for _, s in sub.iterrows():
            print(f"  {s['seq']} {s['status']:<10} t0 {s['t0_s']:6.3f} T {s['T_s']:6.3f} "
                  f"peak {s['t_peak_s']:6.3f} s {s['peak_speed_mps']:5.3f} m/s "
                  f"dist {s['object_distance_m']:6.3f} carried {s['object_carried_m']:6.3f}"
                  f"{'  <- selected' if s['selected'] else ''}")
    assert all(len(sub) >= 3 for _, sub, _ in roles.values())

