"""Comparison of a human movement with planned robot motions (paper §6): known answers."""

from __future__ import annotations

import argparse
from pathlib import Path

import duckdb
import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pipeline import tables
from pipeline.errors import InputError
from pipeline.evaluation.cli import cli_rula
from pipeline.evaluation.compare import (
    compute_comparison,
    map_to_robot,
    path_progress,
    progress,
    resample_scores,
    robot_poses_from_human,
)
from pipeline.evaluation.data import read_robot_csv, robot_motion_from_joints
from pipeline.kinematics.arm_motion import ArmMotion, TrunkFrame
from pipeline.kinematics.swivel import swivel_angle

Z_UP = TrunkFrame(up=(0.0, 0.0, 1.0), forward=(1.0, 0.0, 0.0))


def reach(duration_s: float = 1.0, rate_hz: float = 120.0, phi_offset_rad: float = 0.0,
          trunk: TrunkFrame = Z_UP) -> ArmMotion:
    """A minimum-jerk reach of a z-up arm: wrist from low-front to high-front-left."""
    t = np.arange(0.0, duration_s + 1e-9, 1.0 / rate_hz)
    tau = t / duration_s
    s_ = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    s = np.tile([0.0, 0.0, 1.4], (len(t), 1))
    w = s + np.array([0.30, -0.05, -0.40]) + np.outer(s_, [0.15, 0.20, 0.35])
    e = s + 0.5 * (w - s) + np.array([0.0, -0.05, -0.12])
    hand = Rotation.from_euler("y", -60.0 * s_[:, None], degrees=True)
    f = w + hand.apply([0.0, 0.0, -0.18])
    phi = swivel_angle(s, e, w, trunk.up) + phi_offset_rad
    return ArmMotion(t, s, e, w, f, hand.as_quat(scalar_first=True), phi, trunk,
                     extra={"trial_id": "reach"})


def test_identical_motion_has_zero_distance() -> None:
    human = reach()
    out = compute_comparison(human, {"hmp": human}).metrics.iloc[0]
    for column in ("rula_mad_upper_arm", "rula_mad_lower_arm", "rula_mad_wrist",
                   "rula_mad_total", "swivel_rms_deg", "phi_profile_distance",
                   "p_profile_distance"):
        assert out[column] == pytest.approx(0.0, abs=1e-12), column


def test_slower_copy_is_the_same_on_normalised_time() -> None:
    """Time normalisation: a 1.6 s copy of a 1 s reach differs by < 1e-3 (interpolation)."""
    out = compute_comparison(reach(1.0), {"slow": reach(1.6)}).metrics.iloc[0]
    assert out["swivel_rms_deg"] < 1e-2
    assert out["phi_profile_distance"] < 1e-3
    assert out["p_profile_distance"] < 1e-3
    assert out["rula_mad_total"] < 0.05  # integer scores: at most a frame of lag per change


def test_swivel_offset_shows_in_rms_not_in_profile() -> None:
    out = compute_comparison(reach(), {"off": reach(phi_offset_rad=np.radians(10.0))})
    row = out.metrics.iloc[0]
    assert row["swivel_rms_deg"] == pytest.approx(10.0, abs=1e-9)
    assert row["phi_profile_distance"] == pytest.approx(0.0, abs=1e-9)


def test_rula_correlation_of_an_identical_trend_is_one() -> None:
    human = reach()
    metrics = compute_comparison(human, {"same": human}).metrics.iloc[0]
    rula = compute_comparison(human, {}).rula["human"]
    for part in ("upper_arm", "lower_arm", "wrist", "total"):
        if rula[part].nunique() > 1:
            assert metrics[f"rula_corr_{part}"] == pytest.approx(1.0)
        else:  # a constant series has no trend: NaN, never a made-up number
            assert np.isnan(metrics[f"rula_corr_{part}"])


def test_progress_profiles() -> None:
    np.testing.assert_allclose(progress(np.array([1.0, 2.0, 3.0])), [0.0, 0.5, 1.0])
    assert np.isnan(progress(np.array([2.0, 2.0]))).all()
    p = np.array([[0.0, 0.0, 0.0], [0.3, 0.4, 0.0], [0.6, 0.8, 0.0]])
    np.testing.assert_allclose(path_progress(p), [0.0, 0.5, 1.0])


def test_resampled_scores_take_the_earlier_frame() -> None:
    scores = pd.DataFrame({"total": [3, 4, 5, 6, 7]})
    out = resample_scores(np.array([0.0, 0.25, 0.5, 0.75, 1.0]), scores, n=9)
    np.testing.assert_array_equal(out["total"], [3, 3, 4, 4, 5, 5, 6, 6, 7])


def test_map_to_robot_known_answer() -> None:
    """A y-up human facing +z: forward → base x, left → base y, up → base z, scaled by k."""
    trunk = TrunkFrame(up=(0.0, 1.0, 0.0), forward=(0.0, 0.0, 1.0))  # left = up × fwd = +x
    shoulder = np.array([0.2, 1.5, 0.1])
    points = shoulder + np.array([[0.0, 0.0, 0.1], [0.1, 0.0, 0.0], [0.0, -0.2, 0.0]])
    out = map_to_robot(points, shoulder, trunk, np.array([0.0, 0.0, 0.36]), 2.0)
    np.testing.assert_allclose(out, [[0.2, 0.0, 0.36], [0.0, 0.2, 0.36], [0.0, 0.0, -0.04]],
                               atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(yaw=st.floats(-180.0, 180.0), lift=st.floats(0.0, 0.4))
def test_robot_poses_scale_the_wrist_and_place_the_flange(yaw: float, lift: float) -> None:
    """|W_r − S_r| (before the lift) = k |W_h − S_h|; flange = wrist + 0.126 m along its z."""
    turn = Rotation.from_euler("z", yaw, degrees=True)
    base = reach()
    trunk = TrunkFrame(up=(0.0, 0.0, 1.0), forward=tuple(turn.apply([1.0, 0.0, 0.0])))
    human = ArmMotion(base.t_s, *(turn.apply(x) for x in (base.s, base.e, base.w, base.f)),
                      (turn * Rotation.from_quat(base.o_wxyz, scalar_first=True)
                       ).as_quat(scalar_first=True), base.phi_rad, trunk)
    shoulder = np.array([0.0, 0.0, 0.36])
    neutral = np.array([np.sqrt(0.5), 0.0, np.sqrt(0.5), 0.0])
    start, target, k = robot_poses_from_human(human, shoulder, 0.82, 0.126, neutral, True, lift)
    arm = np.mean(np.linalg.norm(base.e - base.s, axis=1) + np.linalg.norm(base.w - base.e,
                                                                           axis=1))
    assert k == pytest.approx(0.82 / arm)
    for pose, frame in ((start, 0), (target, -1)):
        z_axis = Rotation.from_quat(pose[3:], scalar_first=True).apply([0.0, 0.0, 1.0])
        wrist = pose[:3] - 0.126 * z_axis - [0.0, 0.0, lift]
        np.testing.assert_allclose(np.linalg.norm(wrist - shoulder),
                                   k * np.linalg.norm(base.w[frame] - base.s[frame]), rtol=1e-9)
    np.testing.assert_allclose(start[3:], neutral, atol=1e-12)
    # the flange turns by the hand's 60° turn
    relative = (Rotation.from_quat(target[3:], scalar_first=True)
                * Rotation.from_quat(start[3:], scalar_first=True).inv())
    assert np.degrees(relative.magnitude()) == pytest.approx(60.0, abs=1e-6)


def test_robot_motion_from_joints_zero_configuration() -> None:
    """q = 0: the iiwa points straight up; S, E, W, F on the z axis at 0.36, 0.78, 1.18, 1.306."""
    motion = robot_motion_from_joints(np.array([0.0, 0.1]), np.zeros((2, 7)))
    np.testing.assert_allclose(motion.s[0], [0, 0, 0.36], atol=1e-12)
    np.testing.assert_allclose(motion.e[0], [0, 0, 0.78], atol=1e-12)
    np.testing.assert_allclose(motion.w[0], [0, 0, 1.18], atol=1e-12)
    np.testing.assert_allclose(motion.f[0], [0, 0, 1.306], atol=1e-12)
    np.testing.assert_allclose(np.abs(motion.o_wxyz[0]), [1, 0, 0, 0], atol=1e-12)


def test_read_robot_csv_round_trip_and_errors(tmp_path: Path) -> None:
    q = np.linspace(0, 0.5, 7 * 5).reshape(5, 7)
    frame = pd.DataFrame(q, columns=[f"q{i}_rad" for i in range(1, 8)])
    frame.insert(0, "t_s", np.arange(5) / 120.0)
    good = tmp_path / "plan.csv"
    frame.to_csv(good, index=False)
    motion = read_robot_csv(good)
    np.testing.assert_allclose(motion.q_rad, q)
    bad = tmp_path / "bad.csv"
    frame.drop(columns=["q7_rad", "t_s"]).to_csv(bad, index=False)
    with pytest.raises(InputError, match=r"bad\.csv.*no column t_s.*q7"):
        read_robot_csv(bad)
    with pytest.raises(InputError, match="not found"):
        read_robot_csv(tmp_path / "missing.csv")


def _tiny_db(path: Path, motion: ArmMotion) -> None:
    frames = pd.DataFrame({"trial_id": "t1", "frame": np.arange(len(motion.t_s)),
                           "t_s": motion.t_s})
    for name, pts in (("s", motion.s), ("e", motion.e), ("w", motion.w), ("f", motion.f)):
        for k, axis in enumerate("xyz"):
            frames[f"{name}_{axis}"] = pts[:, k]
    for k, c in enumerate("wxyz"):
        frames[f"q_{c}"] = motion.o_wxyz[:, k]
    frames["phi_rad"] = motion.phi_rad
    trials = pd.DataFrame([{"trial_id": "t1", "participant": "P01", "task": "pickup",
                            "up_axis": "+z", "fwd_x": 1.0, "fwd_y": 0.0, "fwd_z": 0.0}])
    with duckdb.connect(str(path)) as con:
        con.register("trials_df", trials)
        con.register("frames_df", frames)
        con.execute(f"CREATE TABLE {tables.TRIALS} AS SELECT * FROM trials_df")
        con.execute(f"CREATE TABLE {tables.ARM_FRAMES} AS SELECT * FROM frames_df")


def test_cli_rula_of_a_trial_and_a_robot_csv(tmp_path: Path) -> None:
    motion = reach()
    db = tmp_path / "hamp.duckdb"
    _tiny_db(db, motion)
    out = tmp_path / "rula.csv"
    args = argparse.Namespace(db=str(db), trial="t1", robot_csv=None, out=str(out))
    assert cli_rula(args) == 0
    scores = pd.read_csv(out)
    assert len(scores) == len(motion.t_s)
    assert {"frame", "t_s", "upper_arm", "lower_arm", "wrist", "table_a", "total"} <= set(
        scores.columns)
    with pytest.raises(InputError, match="not in table trials"):
        cli_rula(argparse.Namespace(db=str(db), trial="nope", robot_csv=None, out=str(out)))
    with pytest.raises(InputError, match="exactly one"):
        cli_rula(argparse.Namespace(db=str(db), trial=None, robot_csv=None, out=None))


def test_planned_comparison_with_the_paper_model(tmp_path: Path) -> None:
    """End to end with the planner and the paper-number model: HMP planned, numbers finite;
    the plan's trajectory CSV (``hamp plan`` format) scores with ``hamp rula --robot-csv``."""
    from pipeline.evaluation.compare import compare_human_trial
    from pipeline.planner.export import write_trajectory
    from tests.paper_model import paper_model

    run = compare_human_trial(reach(), paper_model(), "delivery", seed=0)
    csv = tmp_path / "plan.csv"
    write_trajectory(run.plans["hmp"], csv)
    out = tmp_path / "robot_rula.csv"
    assert cli_rula(argparse.Namespace(db="", trial=None, robot_csv=str(csv), out=str(out))) == 0
    scores = pd.read_csv(out)
    np.testing.assert_array_equal(scores["total"], run.result.rula["hmp"]["total"])
    assert "hmp" in run.plans
    row = run.result.metrics.set_index("method").loc["hmp"]
    assert np.isfinite(row["swivel_rms_deg"])
    assert 0.0 <= row["rula_mad_total"] <= 8.0
    assert row["p_profile_distance"] < 0.05  # both follow a minimum-jerk path in P
    assert run.mapping["scale_k"] > 1.0


def test_tilt_from_down_keeps_length_and_heading() -> None:
    from pipeline.evaluation.compare import _tilt_from_down

    offsets = np.array([[0.0, 0.0, -0.8], [0.1, 0.1, -0.5], [0.5, 0.0, 0.1]])
    out = _tilt_from_down(offsets, np.radians(30.0))
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), np.linalg.norm(offsets, axis=1))
    np.testing.assert_allclose(out[0], [0.8 * np.sin(np.radians(30)), 0.0,
                                        -0.8 * np.cos(np.radians(30))], atol=1e-12)
    from_down = np.degrees(np.arccos(-out[1, 2] / np.linalg.norm(out[1])))
    assert from_down == pytest.approx(30.0)
    assert np.arctan2(out[1, 1], out[1, 0]) == pytest.approx(np.pi / 4)  # heading kept
    np.testing.assert_allclose(out[2], offsets[2])  # far from down: unchanged


def test_robot_pointing_straight_up_scores_by_hand() -> None:
    """iiwa at q = 0 (arm straight up): upper arm 180° → 4, straight elbow → 2, wrist in line
    and untwisted → 1 and 1; Table A (4, 2, 1, 1) = 4; total 4 + 2 + 1 = 7."""
    from pipeline.evaluation.rula import compute_rula

    m = robot_motion_from_joints(np.array([0.0, 0.1]), np.zeros((2, 7)))
    out = compute_rula(m.s, m.e, m.w, m.f, m.o_wxyz, m.trunk).iloc[1]
    assert out["upper_arm_angle_deg"] == pytest.approx(180.0)
    assert (out["upper_arm"], out["lower_arm"], out["wrist"], out["wrist_twist"]) == (4, 2, 1, 1)
    assert (out["table_a"], out["total"]) == (4, 7)


def test_cli_rula_robot_mounting(tmp_path: Path) -> None:
    """q = 0 on a ceiling-mounted robot (down = +z): the arm hangs, upper arm 0° → 1."""
    frame = pd.DataFrame(np.zeros((3, 7)), columns=[f"q{i}" for i in range(1, 8)])
    frame.insert(0, "t_s", np.arange(3) / 120.0)
    csv = tmp_path / "plan.csv"
    frame.to_csv(csv, index=False)
    out = tmp_path / "rula.csv"

    def run(down: str) -> pd.DataFrame:
        args = argparse.Namespace(db="", trial=None, robot_csv=str(csv), out=str(out),
                                  robot_down=down, robot_forward="1,0,0")
        assert cli_rula(args) == 0
        return pd.read_csv(out)

    assert set(run("0,0,-1")["upper_arm"]) == {4}
    assert set(run("0,0,1")["upper_arm"]) == {1}
    with pytest.raises(InputError, match="--robot-down"):
        run("0,0")
    with pytest.raises(InputError, match="parallel"):
        run("1,0,0")
