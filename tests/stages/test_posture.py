"""Static swivel-angle model: Φ linear in the body-frame wrist position (paper §5.1)."""

from __future__ import annotations

import duckdb
import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pipeline import tables
from pipeline.config import Config, PostureConfig, SwivelConfig
from pipeline.kinematics.swivel import up_vector
from pipeline.stages import posture

UPPER_M, FORE_M = 0.30, 0.27
PLANTED = np.array([0.4, -0.5, 0.3, 0.8])  # intercept, forward, left, up (rad)


def _elbow(s: np.ndarray, w: np.ndarray, phi: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Elbow position giving swivel angle phi (method.md §Swivel angle construction, inverted)."""
    sw = w - s
    d = np.linalg.norm(sw, axis=1, keepdims=True)
    u = sw / d
    along = (UPPER_M**2 - FORE_M**2 + d**2) / (2 * d)
    radius = np.sqrt(UPPER_M**2 - along**2)
    down = -up / np.linalg.norm(up)
    r_ref = down - np.sum(down * u, axis=1, keepdims=True) * u
    r_ref /= np.linalg.norm(r_ref, axis=1, keepdims=True)
    r_e = np.cos(phi)[:, None] * r_ref + np.sin(phi)[:, None] * np.cross(u, r_ref)
    return s + along * u + radius * r_e


def _postures(n_trials: int, *, up_axis: str = "+y", yaw_deg: float = 0.0,
              noise_rad: float = 0.0, seed: int = 0, task: str = "delivery") -> pd.DataFrame:
    """Two postures per trial, wrist in front of a shoulder at (0.1, 1.4, -0.2) m (world)."""
    rng = np.random.default_rng(seed)
    up = up_vector(up_axis)
    base_fwd = np.array([1.0, 0, 0]) if abs(up[0]) < 0.5 else np.array([0, 0, 1.0])
    fwd = Rotation.from_rotvec(np.radians(yaw_deg) * up).apply(base_fwd)
    left = np.cross(up, fwd)
    n = 2 * n_trials
    x = np.column_stack([rng.uniform(0.3, 0.8, n), rng.uniform(-0.5, 0.2, n),
                         rng.uniform(-0.4, 0.3, n)])
    length = UPPER_M + FORE_M
    x *= np.minimum(1.0, 0.95 / np.linalg.norm(x, axis=1))[:, None]  # reachable
    s = np.tile([0.1, 1.4, -0.2], (n, 1))
    w = s + length * (x[:, :1] * fwd + x[:, 1:2] * left + x[:, 2:] * up)
    phi = PLANTED[0] + x @ PLANTED[1:] + rng.normal(0, noise_rad, n)
    e = _elbow(s, w, phi, np.tile(up, (n, 1)))
    frame = pd.DataFrame(np.hstack([s, e, w]), columns=[
        "s_x", "s_y", "s_z", "e_x", "e_y", "e_z", "w_x", "w_y", "w_z"])
    frame.insert(0, "trial_id", [f"t{i // 2}" for i in range(n)])
    frame.insert(1, "task", task)
    frame["up_axis"] = up_axis
    frame[["fwd_x", "fwd_y", "fwd_z"]] = fwd
    return frame


def test_elbow_construction_gives_the_planted_swivel_angle():
    frame = _postures(20, seed=4)
    x, phi, length, _, _ = posture.posture_features(frame)
    np.testing.assert_allclose(phi, PLANTED[0] + x @ PLANTED[1:], atol=1e-9)
    np.testing.assert_allclose(length, UPPER_M + FORE_M, atol=1e-9)


def test_noise_free_coefficients_recovered_for_y_and_z_up():
    frame = pd.concat([_postures(30, up_axis="+y", yaw_deg=35, task="pickup"),
                       _postures(30, up_axis="+z", yaw_deg=-70, seed=1)], ignore_index=True)
    terms, fit = posture.compute_swivel_model(frame, PostureConfig())
    assert list(terms.columns) == list(tables.SWIVEL_MODEL_COLUMNS)
    for task in ("pickup", "delivery"):
        coef = terms[terms["task"] == task].set_index("term").loc[list(posture.TERMS)]
        np.testing.assert_allclose(coef["coefficient_rad"], PLANTED, atol=1e-8)
    fit = fit.set_index("task")
    assert (fit["status"] == "ok").all() and (fit["n"] == 60).all()
    assert (fit["n_heldout"] == 12).all()  # 20 % of 30 trials, both postures each
    np.testing.assert_allclose(fit[["rms_error_deg", "heldout_rms_error_deg"]], 0, atol=1e-6)
    np.testing.assert_allclose(fit["arm_length_m"], UPPER_M + FORE_M, atol=1e-9)


def test_noise_level_is_what_the_errors_report():
    """Φ noise σ = 3° on 400 trials: in-sample RMS within 10 % of 3°, held-out RMS within
    20 % (80 trials held out), coefficients within 0.02 rad."""
    frame = _postures(400, noise_rad=np.radians(3.0), seed=7)
    terms, fit = posture.compute_swivel_model(frame, PostureConfig())
    row = fit.iloc[0]
    np.testing.assert_allclose(row["rms_error_deg"], 3.0, rtol=0.1)
    np.testing.assert_allclose(row["heldout_rms_error_deg"], 3.0, rtol=0.2)
    np.testing.assert_allclose(terms["coefficient_rad"], PLANTED, atol=0.02)


def test_vertical_arm_postures_excluded_and_too_few_reported():
    frame = _postures(3, seed=2)
    hanging = frame.iloc[:1].copy()
    hanging[["w_x", "w_y", "w_z"]] = hanging[["s_x", "s_y", "s_z"]].to_numpy() - [0, 0.5, 0]
    hanging[["e_x", "e_y", "e_z"]] = hanging[["s_x", "s_y", "s_z"]].to_numpy() - [0.1, 0.25, 0]
    features = posture.posture_features(hanging)
    # by hand: SW straight down (tilt 0); ES = (0.1, 0.25), EW = (-0.1, -0.25) rotated: the
    # elbow's flexion is 2·atan(0.1/0.25) = 43.6° (well bent), so only the tilt rule applies
    np.testing.assert_allclose(features.sw_tilt_deg, 0.0, atol=1e-9)
    np.testing.assert_allclose(features.elbow_flexion_deg,
                               np.degrees(2 * np.arctan(0.1 / 0.25)), atol=1e-9)
    terms, fit = posture.compute_swivel_model(pd.concat([frame, hanging]), PostureConfig())
    assert terms.empty
    assert fit.iloc[0]["status"] == "insufficient_data" and fit.iloc[0]["n"] == 6
    assert "6 usable static postures" in fit.iloc[0]["reason"]


def _tilted_and_straight(n_trials: int) -> pd.DataFrame:
    """Planted postures plus one with SW 10° off vertical (elbow bent 60°) and one with a
    nearly straight arm (elbow flexion 10°, SW horizontal), both of the same trial."""
    frame = _postures(n_trials, seed=6)
    s = frame[["s_x", "s_y", "s_z"]].to_numpy()[:2]
    t = np.radians(8.0)
    sw_tilted = 0.5 * np.array([np.sin(t), -np.cos(t), 0.0])  # 8° from straight down
    sw_flat = np.array([0.5, 0.0, 0.0])
    rows = frame.iloc[:2].copy()
    e, w = np.empty((2, 3)), np.empty((2, 3))
    for i, (sw, flexion_deg) in enumerate(((sw_tilted, 60.0), (sw_flat, 10.0))):
        half = np.radians(180.0 - flexion_deg) / 2  # |ES| = |EW|: E above SW's midpoint
        e[i] = s[i] + sw / 2 + (0.25 / np.tan(half)) * np.array([0.0, 0.0, 1.0])
        w[i] = s[i] + sw
    rows[["e_x", "e_y", "e_z"]] = e
    rows[["w_x", "w_y", "w_z"]] = w
    return pd.concat([frame, rows], ignore_index=True)


def test_ill_conditioned_postures_follow_the_swivel_thresholds():
    """[swivel] min_sw_tilt_deg and min_elbow_flexion_deg are the posture rule (one home
    for each threshold): at the defaults (SW tilt 10°, flexion 15°) both planted postures (8°
    tilt, 10° flexion) are out (n = 2·12 = 24); lowering the
    tilt threshold to 5° brings back the tilted one, lowering the flexion threshold to 5°
    the straight one."""
    frame = _tilted_and_straight(12)
    features = posture.posture_features(frame.iloc[-2:])
    np.testing.assert_allclose(features.sw_tilt_deg, [8.0, 90.0], atol=1e-9)
    np.testing.assert_allclose(features.elbow_flexion_deg, [60.0, 10.0], atol=1e-9)
    cases = [(SwivelConfig(), 24), (SwivelConfig(min_sw_tilt_deg=5.0), 25),
             (SwivelConfig(min_elbow_flexion_deg=5.0), 25),
             (SwivelConfig(min_sw_tilt_deg=5.0, min_elbow_flexion_deg=5.0), 26)]
    for swivel, n in cases:
        _, fit = posture.compute_swivel_model(frame, PostureConfig(), swivel)
        assert fit.iloc[0]["n"] == n, swivel
    # without a [swivel] section: its defaults (10°, 15°)
    _, fit = posture.compute_swivel_model(frame, PostureConfig())
    assert fit.iloc[0]["n"] == 24
    _, fit = posture.compute_swivel_model(frame.iloc[:2].assign(task="delivery"),
                                          PostureConfig(), SwivelConfig(min_sw_tilt_deg=20.0))
    assert "within 20.0 deg of vertical" in fit.iloc[0]["reason"]
    assert "bent less than 15.0 deg" in fit.iloc[0]["reason"]


def test_stage_takes_the_swivel_section():
    assert posture.STAGE.config_sections == ("posture", "swivel")
    assert not hasattr(PostureConfig(), "min_sw_tilt_deg")


@settings(max_examples=30, deadline=None)
@given(yaw=st.floats(-180, 180), shift=st.lists(st.floats(-5, 5), min_size=3, max_size=3),
       seed=st.integers(0, 1000))
def test_features_invariant_to_body_heading_and_position(yaw, shift, seed):
    """Turning the participant about the vertical (forward turns with them) and moving them
    changes neither the body-frame wrist position nor Φ."""
    a = _postures(4, seed=seed)
    rot = Rotation.from_rotvec(np.radians(yaw) * up_vector("+y"))
    b = a.copy()
    for joint in "sew":
        cols = [f"{joint}_x", f"{joint}_y", f"{joint}_z"]
        b[cols] = rot.apply(a[cols].to_numpy(dtype=float, copy=True)) + np.asarray(shift)
    fwd = ["fwd_x", "fwd_y", "fwd_z"]
    b[fwd] = rot.apply(a[fwd].to_numpy(dtype=float, copy=True))
    xa, pa, _, fa, ta = posture.posture_features(a)
    xb, pb, _, fb, tb = posture.posture_features(b)
    np.testing.assert_allclose(xa, xb, atol=1e-9)
    np.testing.assert_allclose(np.angle(np.exp(1j * (pa - pb))), 0, atol=1e-9)
    np.testing.assert_allclose(np.c_[fa, ta], np.c_[fb, tb], atol=1e-9)


def test_stage_reads_postures_at_movement_start_and_end():
    """Tiny DuckDB: per trial 5 frames at 0.1 s; movement from 0.1 s to 0.3 s. The stage
    must pick frames 1 and 3 (the planted postures), not the others (garbage)."""
    frame = _postures(12, seed=3)
    rows = []
    joints = ["s_x", "s_y", "s_z", "e_x", "e_y", "e_z", "w_x", "w_y", "w_z"]
    garbage = dict.fromkeys(joints, 9.0)
    for tid, group in frame.groupby("trial_id", sort=True):
        start, end = group.iloc[0][joints].to_dict(), group.iloc[1][joints].to_dict()
        for k in range(5):
            src = start if k == 1 else end if k == 3 else garbage
            rows.append({"trial_id": tid, "frame": k, "t_s": 0.1 * k} | src)
    con = duckdb.connect()
    con.register("af", pd.DataFrame(rows))
    con.execute(f"CREATE TABLE {tables.ARM_FRAMES} AS SELECT * FROM af")
    trials = frame.groupby("trial_id").first().reset_index()[
        ["trial_id", "up_axis", "fwd_x", "fwd_y", "fwd_z"]]
    con.register("tr", trials)
    con.execute(f"CREATE TABLE {tables.TRIALS} AS SELECT * FROM tr")
    mv = trials[["trial_id"]].assign(task="delivery", status="ok", t0_s=0.1, T_s=0.2)
    mv.loc[0, "status"] = "no_peak"
    con.register("mv", mv)
    con.execute(f"CREATE TABLE {tables.MOVEMENTS} AS SELECT * FROM mv")
    counts = posture.STAGE.run(con, Config())
    assert counts == {tables.SWIVEL_MODEL: 4, tables.SWIVEL_MODEL_FIT: 1}
    n, rms = con.execute(f"SELECT n, rms_error_deg FROM {tables.SWIVEL_MODEL_FIT}").fetchone()
    assert n == 22 and rms < 1e-6
    coef = con.execute(f"SELECT coefficient_rad FROM {tables.SWIVEL_MODEL} "
                       "ORDER BY list_position(['intercept','forward','left','up'], term)"
                       ).fetchall()
    np.testing.assert_allclose([c for (c,) in coef], PLANTED, atol=1e-8)


def test_held_out_trials_follow_the_fraction_and_the_seed():
    """The held-out set is round(fraction × trials) distinct trials, at least one, with all
    their postures (two per trial here), drawn from ``seed`` (the same every call):
    10 trials × 0.5 → 5 trials = 10 postures; 2 trials × 0.2 → round(0.4) = 0 → 1 trial."""
    rng = np.random.default_rng(3)
    x = rng.uniform(-0.5, 0.5, (20, 3))
    phi = PLANTED[0] + x @ PLANTED[1:] + rng.normal(0, 0.05, 20)
    groups = np.repeat([f"t{i}" for i in range(10)], 2)
    for seed in range(5):
        config = PostureConfig(holdout_fraction=0.5, seed=seed)
        fit = posture.fit_swivel_model(x, phi, groups, config)
        assert fit["n"] == 20 and fit["n_heldout"] == 10, seed
        again = posture.fit_swivel_model(x, phi, groups, config)
        assert again["heldout_rms_error_deg"] == fit["heldout_rms_error_deg"]
    two = posture.fit_swivel_model(x[:4], phi[:4], groups[:4], PostureConfig())
    assert two["n"] == 4 and two["n_heldout"] == 2


def test_two_trials_are_enough_one_is_not():
    """The model needs ``min_postures`` usable postures from at least 2 trials: 10 noise-free
    postures split 6 + 4 over two trials fit (planted coefficients back to 1e-8); the same
    postures as one trial are reported as insufficient."""
    frame = _postures(5, seed=5)
    frame["trial_id"] = ["a"] * 6 + ["b"] * 4
    terms, fit = posture.compute_swivel_model(frame, PostureConfig())
    assert fit["status"].tolist() == ["ok"] and fit["n"].tolist() == [10]
    np.testing.assert_allclose(terms["coefficient_rad"], PLANTED, atol=1e-8)
    frame["trial_id"] = "a"
    terms, fit = posture.compute_swivel_model(frame, PostureConfig())
    assert fit["status"].tolist() == ["insufficient_data"] and terms.empty
    # a task without a model does not stop the next one ("delivery" before "pickup")
    both = pd.concat([frame, _postures(5, seed=6, task="pickup")], ignore_index=True)
    terms, fit = posture.compute_swivel_model(both, PostureConfig())
    assert fit["task"].tolist() == ["delivery", "pickup"]
    assert fit["status"].tolist() == ["insufficient_data", "ok"]
    assert terms["task"].tolist() == ["pickup"] * 4


def test_no_postures_give_empty_features():
    features = posture.posture_features(_postures(1).iloc[:0])
    assert features.x.shape == (0, 3) and features.phi_rad.shape == (0,)
