"""Element activity, primitive types, segments and element durations."""

from __future__ import annotations

import itertools

import duckdb
import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline import tables
from pipeline.config import Config, MovementConfig, PrimitivesConfig
from pipeline.domain.vocabulary import PRIMITIVE_TYPES
from pipeline.stages import movements as movements_stage
from pipeline.stages import primitives as primitives_stage
from pipeline.stages.movements import compute_movements
from pipeline.stages.primitives import compute_primitives, compute_segments
from tests.stages.test_movements import RATE_HZ, make_trial_frames, make_trials


def analyse(frames: pd.DataFrame, **overrides):
    ids = list(dict.fromkeys(frames["trial_id"]))
    mv = compute_movements(frames, make_trials(ids), MovementConfig())
    return mv, compute_primitives(frames, mv, PrimitivesConfig(**overrides))


def hamp_of(segments: pd.DataFrame, trial: str, scope: str) -> str:
    s = segments[(segments["trial_id"] == trial) & (segments["scope"] == scope)]
    return "-".join(s.sort_values("seq")["primitive"])


# tolerance: method.md §Movement window asks for element durations within 2 % of the generated ones
@pytest.mark.parametrize(("filtered", "noise_m"), [(False, 0.0), (True, 0.0), (True, 0.0003)])
@pytest.mark.parametrize(("T_s", "phi_frac"), [(0.8, 0.7), (1.1, 0.55), (0.6, 0.85), (0.6, 0.7)])
def test_element_durations_recovered_within_2_percent(T_s, phi_frac, filtered, noise_m):
    frames = make_trial_frames(T_s=T_s, phi=(0.0, phi_frac, 0.6), o=(0.0, 1.0, 1.2),
                               filtered=filtered, noise_m=noise_m, seed=5)
    mv, res = analyse(frames)
    d = res.element_durations.iloc[0]
    T = mv["T_s"].iloc[0]
    assert abs(d["T_phi_s"] / (phi_frac * T_s) - 1) < 0.02
    assert abs(d["T_p_s"] / T - 1) < 0.02
    assert abs(d["T_o_s"] / T - 1) < 0.02
    # Φ starts with the movement: all of phase 1, the rest in phase 2
    T1 = mv["T1_s"].iloc[0]
    assert abs(d["T_phi1_s"] / T1 - 1) < 0.02
    np.testing.assert_allclose(d["T_phi1_s"] + d["T_phi2_s"], d["T_phi_s"], rtol=1e-12)
    np.testing.assert_allclose(d["phi_onset_s"], 0.0, atol=0.02 * T_s)
    np.testing.assert_allclose(d["phi_offset_s"], phi_frac * T_s, atol=0.02 * T_s)
    assert hamp_of(res.segments, "t1", "whole") == "ΦPO-PO"
    assert hamp_of(res.segments, "t1", "1") == "ΦPO"
    assert hamp_of(res.segments, "t1", "2") == "ΦPO-PO"


@pytest.mark.parametrize("phi_s", [0.42, 0.6, 0.9])
def test_profile_fit_beats_widening_alone_on_filtered_noisy_bells(phi_s):
    # the 6 Hz filter widens a short bell's tails; the fit uses its whole shape.
    # tolerance: the fit within 1 %; widening alone is allowed up to 4 %
    errors = {}
    for fit in (True, False):
        e = []
        for seed in range(4):
            frames = make_trial_frames(T_s=1.0, phi=(0.1, phi_s, 0.5), filtered=True,
                                       noise_m=0.0005, seed=seed)
            _, res = analyse(frames, profile_fit=fit)
            e.append(abs(res.element_durations["T_phi_s"].iloc[0] / phi_s - 1))
        errors[fit] = max(e)
    assert errors[True] < 0.01
    assert errors[False] < 0.04


def test_without_profile_correction_the_bell_is_cut_short():
    frames = make_trial_frames(T_s=1.0, phi=(0.0, 0.7, 0.6))
    _, res = analyse(frames, profile_correction=False)
    # a 5 % threshold keeps only 1 - arccos(0.9)/π = 85.6 % of the cosine bell
    np.testing.assert_allclose(res.element_durations["T_phi_s"].iloc[0], 0.7 * 0.856,
                               rtol=0.01)


def test_late_swivel_gives_PO_then_PhiPO():
    frames = make_trial_frames(T_s=1.0, phi=(0.3, 0.7, 0.6))
    _, res = analyse(frames)
    assert hamp_of(res.segments, "t1", "whole") == "PO-ΦPO"
    assert hamp_of(res.segments, "t1", "1") == "PO-ΦPO"
    assert hamp_of(res.segments, "t1", "2") == "ΦPO"
    seg = res.segments[res.segments["scope"] == "whole"].sort_values("seq")
    np.testing.assert_allclose(seg["duration_s"], [0.3, 0.7], atol=0.02)
    np.testing.assert_allclose(res.element_durations["phi_onset_s"].iloc[0], 0.3, atol=0.02)


def test_still_swivel_below_floor_is_never_active():
    frames = make_trial_frames(T_s=1.0, phi=(0.0, 1.0, 0.01))  # peak Φ speed 0.02 rad/s
    _, res = analyse(frames)
    assert not res.frame_primitives["phi_active"].any()
    assert res.element_durations["T_phi_s"].iloc[0] == 0.0
    assert np.isnan(res.element_durations["phi_onset_s"].iloc[0])
    assert hamp_of(res.segments, "t1", "whole") == "PO"


def test_frame_table_covers_the_window_with_phases():
    frames = make_trial_frames(T_s=0.8)
    mv, res = analyse(frames)
    fp = res.frame_primitives
    t0, T, tpk = mv[["t0_s", "T_s", "t_peak_s"]].iloc[0]
    assert fp["t_s"].min() >= t0 and fp["t_s"].max() <= t0 + T
    assert ((fp["phase"] == 1) == (fp["t_s"] < tpk)).all()
    assert set(fp["primitive"].dropna()) <= set(PRIMITIVE_TYPES[1:])
    assert list(fp.columns) == list(tables.FRAME_PRIMITIVES_COLUMNS)
    assert list(res.element_durations.columns) == list(tables.ELEMENT_DURATIONS_COLUMNS)


def _bell_speed(t: np.ndarray, onset_s: float, duration_s: float,
                change: float) -> np.ndarray:
    """Cosine-bell speed (eq. 11–12) of a ``change`` (rad) over [onset, onset + duration] (s)."""
    x = (t - onset_s) / duration_s
    inside = (x >= 0.0) & (x <= 1.0)
    return np.where(inside, change / duration_s * (1.0 - np.cos(2.0 * np.pi * x)), 0.0)


def _minimum_jerk_speed(t: np.ndarray, onset_s: float, duration_s: float,
                        length_m: float) -> np.ndarray:
    """Minimum-jerk speed (derivative of eq. 13) over [onset, onset + duration] (s, m/s)."""
    x = np.clip((t - onset_s) / duration_s, 0.0, 1.0)
    return 30.0 * length_m / duration_s * x**2 * (1.0 - x) ** 2


# the window [t0, t0 + T] = [0.8, 1.8] s with t_peak 1.3 s; the hand moves over all of it,
# the in-window Φ bell covers [0.8, 1.3] s and the in-window O bell [1.0, 1.6] s, so the
# whole HAMP is ΦP [0.8, 1.0) - ΦPO [1.0, 1.3) - PO [1.3, 1.6) - P [1.6, 1.8]
_PRE_T0_S, _PRE_T_S, _PRE_TPK_S = 0.8, 1.0, 1.3


def _pre_window_trial(trial_id: str, fast_before: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """One 120 Hz trial whose ``fast_before`` element ('phi' or 'o') turns 2 rad in 0.3 s
    during [0.2, 0.5] s, before t0; inside the window that element is slow: Φ 0.15 rad over
    [0.8, 1.3] s (peak 0.6 rad/s), O 0.15 rad over [1.0, 1.6] s (peak 0.5 rad/s)."""
    t = np.arange(round(2.2 * RATE_HZ) + 1) / RATE_HZ
    fast = _bell_speed(t, 0.2, 0.3, 2.0)  # peak 13.3 rad/s: 5 % of it exceeds both slow peaks
    phi = _bell_speed(t, 0.8, 0.5, 0.15 if fast_before == "phi" else 0.6)
    o = _bell_speed(t, 1.0, 0.6, 0.15 if fast_before == "o" else 0.6)
    frames = pd.DataFrame({
        "trial_id": trial_id, "frame": np.arange(t.size), "t_s": t,
        "phi_speed_radps": phi + (fast if fast_before == "phi" else 0.0),
        "p_speed_mps": _minimum_jerk_speed(t, _PRE_T0_S, _PRE_T_S, 0.35),
        "o_speed_radps": o + (fast if fast_before == "o" else 0.0),
    })
    movements = pd.DataFrame({"trial_id": [trial_id], "status": ["ok"], "t0_s": [_PRE_T0_S],
                              "T_s": [_PRE_T_S], "t_peak_s": [_PRE_TPK_S]})
    return frames, movements


@pytest.mark.parametrize("fast_before", ["o", "phi"])
def test_activity_before_t0_does_not_set_the_peak(fast_before):
    # an element's threshold is 5 % of its peak inside the window (module docstring); a fast
    # turn before t0 (peak 13.3 rad/s) would lift it to 0.67 rad/s, above the slow in-window
    # bell's peak, and the slow bell would vanish.
    # tolerance: 2 % of the generated durations (method.md); segment bounds lie between frames,
    # so their durations within one frame
    frames, mv = _pre_window_trial("pre", fast_before)
    res = compute_primitives(frames, mv, PrimitivesConfig())
    d = res.element_durations.iloc[0]
    np.testing.assert_allclose(d["T_o_s"], 0.6, rtol=0.02)
    np.testing.assert_allclose(d["T_phi_s"], 0.5, rtol=0.02)
    np.testing.assert_allclose(d["T_p_s"], 1.0, rtol=0.02)
    np.testing.assert_allclose(d["phi_onset_s"], 0.0, atol=0.02)
    assert hamp_of(res.segments, "pre", "whole") == "ΦP-ΦPO-PO-P"
    seg = res.segments[res.segments["scope"] == "whole"].sort_values("seq")
    np.testing.assert_allclose(seg["duration_s"], [0.2, 0.3, 0.3, 0.2],
                               atol=1 / RATE_HZ)


def _whole_segments(types: list[str], rate_hz: float) -> pd.DataFrame:
    """Whole-scope segments of frames ``1/rate_hz`` apart whose window runs from the first
    frame to the last, so every interior frame stands for 1 frame and the end ones for ½."""
    t = np.arange(len(types)) / rate_hz
    fp = pd.DataFrame({"trial_id": "tie", "t_s": t,
                       "phase": np.where(np.arange(len(types)) < len(types) // 2, 1, 2),
                       "primitive": [p or None for p in types]})
    mv = pd.DataFrame({"trial_id": ["tie"], "t0_s": [t[0]], "T_s": [t[-1] - t[0]],
                       "t_peak_s": [t[len(types) // 2]]})
    seg = compute_segments(fp, mv, 0.05)
    return seg[seg["scope"] == "whole"].sort_values("seq")


@pytest.mark.parametrize("rate_hz", [100.0, 120.0, 128.0])
def test_short_segment_between_equal_neighbours_joins_the_preceding_one(rate_hz):
    # PO (3 frames, < 0.05 s at these rates) between ΦPO and ΦP of 9.5 frames each: a tie,
    # which goes to the preceding neighbour (module docstring). tolerance: float rounding
    whole = _whole_segments(["ΦPO"] * 10 + ["PO"] * 3 + ["ΦP"] * 10, rate_hz)
    assert list(whole["primitive"]) == ["ΦPO", "ΦP"]
    np.testing.assert_allclose(whole["duration_s"] * rate_hz, [12.5, 9.5], atol=1e-6)


def test_empty_segment_is_absorbed_before_a_shorter_active_one():
    # 10 empty frames (0.083 s, not short) are absorbed first, by ΦPO (9.5 frames) rather
    # than PO (3); then PO (3 frames, short) joins the longer ΦPO (19.5) over ΦP (14.5).
    # Absorbing the shortest first would send PO to ΦP and then the empty frames to ΦP too.
    # tolerance: float rounding
    whole = _whole_segments(["ΦPO"] * 10 + [""] * 10 + ["PO"] * 3 + ["ΦP"] * 15, RATE_HZ)
    assert list(whole["primitive"]) == ["ΦPO", "ΦP"]
    np.testing.assert_allclose(whole["duration_s"] * RATE_HZ, [22.5, 14.5], atol=1e-6)


def _frames_from_types(types_per_trial: list[list[str]], dt: float = 1 / 120):
    rows, mv = [], []
    for i, types in enumerate(types_per_trial):
        trial = f"tr{i}"
        t = 10.0 * i + np.arange(len(types)) * dt
        t0, t_end = t[0] - 0.3 * dt, t[-1] + 0.4 * dt
        tpk = t[len(types) // 2] - 0.2 * dt
        rows.append(pd.DataFrame({"trial_id": trial, "t_s": t,
                                  "phase": np.where(t < tpk, 1, 2),
                                  "primitive": [p or None for p in types]}))
        mv.append({"trial_id": trial, "t0_s": t0, "T_s": t_end - t0, "t_peak_s": tpk})
    return pd.concat(rows, ignore_index=True), pd.DataFrame(mv)


type_lists = st.lists(st.lists(st.sampled_from(PRIMITIVE_TYPES), min_size=2, max_size=60),
                      min_size=1, max_size=5)


@settings(max_examples=60, deadline=None)
@given(types_per_trial=type_lists, min_segment_s=st.sampled_from([0.0, 0.02, 0.05, 0.2]))
def test_segments_cover_every_movement_frame_exactly_once(types_per_trial, min_segment_s):
    fp, mv = _frames_from_types(types_per_trial)
    seg = compute_segments(fp, mv, min_segment_s)
    bounds = mv.set_index("trial_id")
    for (trial, scope), s in seg.groupby(["trial_id", "scope"]):
        s = s.sort_values("seq")
        b = bounds.loc[trial]
        lo, hi = {"whole": (b.t0_s, b.t0_s + b.T_s), "1": (b.t0_s, b.t_peak_s),
                  "2": (b.t_peak_s, b.t0_s + b.T_s)}[scope]
        # the segments tile the scope: contiguous, starting and ending at its bounds
        np.testing.assert_allclose(s["t_start_s"].iloc[0], lo, atol=1e-12)
        np.testing.assert_allclose(s["t_end_s"].iloc[-1], hi, atol=1e-12)
        np.testing.assert_allclose(s["t_start_s"].to_numpy()[1:], s["t_end_s"].to_numpy()[:-1],
                                   atol=1e-12)
        assert list(s["seq"]) == list(range(1, len(s) + 1))
        # each frame of the scope lies in exactly one segment
        f = fp[fp["trial_id"] == trial]
        if scope != "whole":
            f = f[f["phase"] == int(scope)]
        inside = ((f["t_s"].to_numpy()[:, None] >= s["t_start_s"].to_numpy()[None, :])
                  & (f["t_s"].to_numpy()[:, None] < s["t_end_s"].to_numpy()[None, :]))
        inside[:, -1] |= f["t_s"].to_numpy() == hi
        assert (inside.sum(axis=1) == 1).all()
        # merged: no equal neighbours; short or empty segments only when alone
        prim = s["primitive"].fillna("").to_list()
        assert all(a != b for a, b in itertools.pairwise(prim))
        if len(s) > 1:
            assert (s["duration_s"] >= min_segment_s - 1e-12).all()
            assert s["primitive"].notna().all()
    # every scope that has frames has segments
    n_scopes = sum(1 + (fp[fp.trial_id == f"tr{i}"]["phase"].nunique())
                   for i in range(len(types_per_trial)))
    assert seg.groupby(["trial_id", "scope"]).ngroups == n_scopes


def test_short_segment_joins_the_longer_neighbour():
    dt = 0.01
    types = ["ΦPO"] * 30 + ["ΦP"] * 3 + ["PO"] * 10 + [""] * 2 + ["PO"] * 5
    fp, mv = _frames_from_types([types], dt=dt)
    seg = compute_segments(fp, mv, 0.05)
    whole = seg[seg["scope"] == "whole"]
    # ΦP (0.03 s) sits between ΦPO (0.30 s) and PO (0.10 s): it joins ΦPO; the empty frames
    # join PO on either side
    assert list(whole["primitive"]) == ["ΦPO", "PO"]
    np.testing.assert_allclose(whole["duration_s"], [0.3 + 0.03 - 0.003 + 0.0, 0.17 + 0.004],
                               atol=0.006)


def test_run_writes_the_three_tables():
    frames = pd.concat([make_trial_frames("a", T_s=0.7), make_trial_frames("b", T_s=1.0)])
    con = duckdb.connect(":memory:")
    con.register("t", make_trials(["a", "b"]).assign(status="ok"))
    con.execute(f"CREATE TABLE {tables.TRIALS} AS SELECT * FROM t")
    con.register("f", frames)
    con.execute(f"CREATE TABLE {tables.ARM_FRAMES} AS SELECT * FROM f")
    movements_stage.STAGE.run(con, Config())
    counts = primitives_stage.STAGE.run(con, Config())
    assert counts[tables.ELEMENT_DURATIONS] == 2
    assert counts[tables.SEGMENTS] >= 6
    n = con.execute(f"SELECT count(*) FROM {tables.FRAME_PRIMITIVES}").fetchone()[0]
    assert n == counts[tables.FRAME_PRIMITIVES] > 0
    cols = [c[0] for c in con.execute(f"DESCRIBE {tables.SEGMENTS}").fetchall()]
    assert cols == list(tables.SEGMENTS_COLUMNS)


# --- the steps of compute_primitives, on hand-made intervals ----------------------------

def test_active_frames_are_those_inside_an_interval_ends_included():
    # frames every 0.125 s (exact in binary); intervals [0.2, 0.5] and the single instant
    # [0.625, 0.625]: frames 0.25, 0.375, 0.5 and 0.625 are inside, 0.375 is outside the window
    tt = np.arange(11) * 0.125
    in_window = np.ones(11, dtype=bool)
    in_window[3] = False
    on = primitives_stage._active_frames(tt, np.array([0.2, 0.625]), np.array([0.5, 0.625]),
                                         in_window)
    np.testing.assert_array_equal(np.flatnonzero(on), [2, 4, 5])
    none = primitives_stage._active_frames(tt, np.zeros(0), np.zeros(0), in_window)
    assert not none.any()


def test_element_durations_split_at_the_peak():
    # trial 0: window [0, 1], peak 0.4, runs [0.1, 0.3] and [0.35, 0.6] -> T = 0.45,
    # T1 = 0.2 + 0.05, T2 = 0.2; trial 1 (stacked +10): window [10.2, 11], peak 10.5, run
    # [10.6, 10.9] -> T = T2 = 0.3, T1 = 0; trial 2 has no run -> zeros
    a = np.array([0.1, 0.35, 10.6])
    b = np.array([0.3, 0.6, 10.9])
    rc = np.array([0, 0, 1])
    bounds = (np.array([0.0, 10.2, 20.0]), np.array([0.4, 10.5, 20.5]),
              np.array([1.0, 11.0, 21.0]))
    got = primitives_stage._element_durations("phi", a, b, rc, bounds, 3)
    assert list(got) == ["T_phi_s", "T_phi1_s", "T_phi2_s"]
    # tolerance: rounding of differences of stacked times of order 10 s
    np.testing.assert_allclose(got["T_phi_s"], [0.45, 0.3, 0.0], atol=1e-12)
    np.testing.assert_allclose(got["T_phi1_s"], [0.25, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(got["T_phi2_s"], [0.2, 0.3, 0.0], atol=1e-12)


def test_onset_and_offset_are_the_first_start_and_last_end_from_t0():
    a = np.array([0.1, 0.35, 10.6])
    b = np.array([0.3, 0.6, 10.9])
    rc = np.array([0, 0, 1])
    onset, offset = primitives_stage._onset_offset(a, b, rc, np.array([0.0, 10.0, 20.0]),
                                                   np.array([0.0, 0.2, 0.3]))
    # tolerance: rounding of differences of stacked times of order 10 s
    np.testing.assert_allclose(onset[:2], [0.1, 0.4], atol=1e-12)
    np.testing.assert_allclose(offset[:2], [0.6, 0.7], atol=1e-12)
    assert np.isnan(onset[2]) and np.isnan(offset[2])


def test_null_phi_speed_counts_as_inactive():
    """Φ speed NULL on frames 1.00-1.10 s inside the in-window Φ bell [0.8, 1.3] s (Φ
    ill-conditioned there, docs/method.md §Swivel conditioning): without profile correction
    those frames are not Φ-active while their neighbours inside the bell are; with the
    defaults every table equals the one of the same trial with speed 0 on those frames (the
    documented reading of NULL); and a trial whose Φ speed is NULL throughout has no Φ
    activity at all (T_Φ = 0, no onset)."""
    frames, mv = _pre_window_trial("gap", "o")
    gap = (frames["t_s"] >= 1.0 - 1e-9) & (frames["t_s"] <= 1.1 + 1e-9)
    nulls = frames.assign(phi_speed_radps=frames["phi_speed_radps"].mask(gap))
    zeros = frames.assign(phi_speed_radps=frames["phi_speed_radps"].where(~gap, 0.0))
    np.testing.assert_array_equal(primitives_stage.element_speed(nulls, "phi_speed_radps"),
                                  zeros["phi_speed_radps"].to_numpy())

    plain = compute_primitives(nulls, mv, PrimitivesConfig(profile_correction=False))
    fp = plain.frame_primitives.set_index("t_s")
    t = fp.index.to_numpy()
    assert not fp.loc[(t >= 1.0 - 1e-9) & (t <= 1.1 + 1e-9), "phi_active"].any()
    near = ((t > 0.9) & (t < 1.0 - 1e-9)) | ((t > 1.1 + 1e-9) & (t < 1.2))
    assert fp.loc[near, "phi_active"].all()

    with_null = compute_primitives(nulls, mv, PrimitivesConfig())
    with_zero = compute_primitives(zeros, mv, PrimitivesConfig())
    for got, want in zip(with_null, with_zero, strict=True):
        pd.testing.assert_frame_equal(got, want)

    none = compute_primitives(frames.assign(phi_speed_radps=np.nan), mv, PrimitivesConfig())
    d = none.element_durations.iloc[0]
    assert d["T_phi_s"] == 0.0 and np.isnan(d["phi_onset_s"])
    assert not none.frame_primitives["phi_active"].any()
