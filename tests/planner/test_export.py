"""``hamp plan --format ros2-yaml``: a JointTrajectory-shaped YAML with the CSV's samples.

Tolerances: positions equal the CSV's exactly once printed with the CSV's ``%.10g``;
``sec + nanosec·1e-9`` within 1 ns of the CSV's ``t_s``; velocities and accelerations
within 1e-6 rad/s (rad/s²) of the documented finite differences recomputed here from the
YAML's own positions and times; the quadratic closed forms within 1e-9 relative.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.cli import main
from pipeline.model.io import write_model
from pipeline.planner import plan_motion
from pipeline.planner.export import joint_derivatives, joint_trajectory, time_from_start
from pipeline.planner.kinematics import QD_LIMIT_RADPS, QDD_LIMIT_RADPS2
from tests.paper_model import paper_model

Q_COLUMNS = [f"q{i}" for i in range(1, 8)]


@pytest.fixture(scope="module")
def both_formats(tmp_path_factory):
    """The same plan (seed 4) written as CSV and as ROS 2 YAML, with both sidecars."""
    tmp = tmp_path_factory.mktemp("formats")
    model = tmp / "model.json"
    write_model(paper_model(), model)
    args = ["plan", "--model", str(model), "--task", "pickup", "--start", "0.55,-0.35,0.2",
            "--target", "0.7,0.0,0.45,0.3574,-0.0958,0.8924,0.2391", "--seed", "4"]
    assert main([*args, "--out", str(tmp / "csv" / "plan.csv")]) == 0
    assert main([*args, "--format", "ros2-yaml", "--out", str(tmp / "yaml" / "plan.yaml")]) == 0
    return tmp


def read_pair(tmp):
    frame = pd.read_csv(tmp / "csv" / "plan.csv")
    doc = yaml.safe_load((tmp / "yaml" / "plan.yaml").read_text(encoding="utf-8"))
    return frame, doc


def test_default_format_is_csv_and_both_sidecars_agree(both_formats):
    frame, _ = read_pair(both_formats)
    assert list(frame.columns) == ["t_s", *Q_COLUMNS, "phi_rad", "p_x", "p_y", "p_z", "o_w",
                                   "o_x", "o_y", "o_z", "phase", "primitive"]
    csv_info = json.loads((both_formats / "csv" / "plan.json").read_text(encoding="utf-8"))
    yaml_info = json.loads((both_formats / "yaml" / "plan.json").read_text(encoding="utf-8"))
    assert csv_info["seed"] == 4 and yaml_info == csv_info


def test_yaml_has_the_csv_samples(both_formats):
    frame, doc = read_pair(both_formats)
    assert list(doc) == ["joint_names", "points"]
    assert doc["joint_names"] == [f"lbr_iiwa_joint_{i}" for i in range(1, 8)]
    points = doc["points"]
    assert len(points) == len(frame)
    assert all(list(p) == ["positions", "velocities", "accelerations", "time_from_start"]
               for p in points)
    q = np.array([p["positions"] for p in points])
    assert q.shape == (len(frame), 7)
    printed = np.vectorize(lambda v: float(f"{v:.10g}"))(q)
    np.testing.assert_array_equal(printed, frame[Q_COLUMNS].to_numpy())
    sec = np.array([p["time_from_start"]["sec"] for p in points])
    nsec = np.array([p["time_from_start"]["nanosec"] for p in points])
    assert all(type(p["time_from_start"]["sec"]) is int
               and type(p["time_from_start"]["nanosec"]) is int for p in points)
    assert ((nsec >= 0) & (nsec < 1_000_000_000)).all() and (sec >= 0).all()
    np.testing.assert_allclose(sec + nsec * 1e-9, frame["t_s"].to_numpy(), rtol=0, atol=1e-9)


def test_yaml_velocities_and_accelerations_are_differences_of_the_positions(both_formats):
    _, doc = read_pair(both_formats)
    points = doc["points"]
    q = np.array([p["positions"] for p in points])
    t = np.array([p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9
                  for p in points])
    v = np.array([p["velocities"] for p in points])
    a = np.array([p["accelerations"] for p in points])
    assert v.shape == a.shape == q.shape
    expected_v = np.empty_like(q)
    expected_v[1:-1] = (q[2:] - q[:-2]) / (t[2:] - t[:-2])[:, None]
    expected_v[0] = (q[1] - q[0]) / (t[1] - t[0])
    expected_v[-1] = (q[-1] - q[-2]) / (t[-1] - t[-2])
    np.testing.assert_allclose(v, expected_v, rtol=0, atol=1e-6)
    dt = np.diff(t).mean()
    expected_a = (q[2:] - 2 * q[1:-1] + q[:-2]) / dt**2
    np.testing.assert_allclose(a[1:-1], expected_a, rtol=0, atol=1e-6 * max(1, abs(a).max()))
    np.testing.assert_allclose(a[[0, -1]], a[[1, -2]], rtol=0, atol=0)
    # the plan starts and ends at rest (eq. 11–13 bell profiles)
    assert np.abs(v[[0, -1]]).max() < 0.05 * np.abs(v).max()


@settings(max_examples=50, deadline=None)
@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(-3, 3), st.integers(3, 40),
       st.sampled_from([1.0, 120.0, 1000.0]))
def test_derivatives_of_a_quadratic(a, b, c, n, rate):
    """q = a t² + b t + c: central differences exact inside, one-sided off by a·Δt."""
    t = np.arange(n) / rate
    q = np.repeat((a * t**2 + b * t + c)[:, None], 7, axis=1)
    vel, acc = joint_derivatives(t, q)
    dt = 1.0 / rate
    expected = 2 * a * t + b
    expected[0] += a * dt
    expected[-1] -= a * dt
    scale = abs(a) + abs(b) + abs(c) + 1
    np.testing.assert_allclose(vel, np.repeat(expected[:, None], 7, axis=1), rtol=0,
                               atol=1e-9 * scale * rate)
    np.testing.assert_allclose(acc, 2 * a, rtol=0, atol=1e-9 * scale * rate**2)


@given(st.floats(0, 1e5, allow_nan=False))
def test_time_from_start_is_a_duration(t):
    d = time_from_start(t)
    assert 0 <= d["nanosec"] < 1_000_000_000 and d["sec"] >= 0
    assert abs(d["sec"] + d["nanosec"] * 1e-9 - t) <= 1e-9 + 1e-15 * t


@pytest.mark.parametrize(("t", "sec", "nanosec"), [
    (0.0, 0, 0), (1 / 120, 0, 8_333_333), (2.5, 2, 500_000_000),
    (1.9999999999, 2, 0), (3.0000000004, 3, 0), (7.25000000051, 7, 250_000_001)])
def test_time_from_start_worked_values(t, sec, nanosec):
    assert time_from_start(t) == {"sec": sec, "nanosec": nanosec}


@pytest.mark.parametrize("method", ["hmp", "mtpe"])
@pytest.mark.parametrize("rate_hz", [100.0, 250.0])
def test_yaml_velocities_and_accelerations_keep_the_margins(method, rate_hz):
    """The YAML's finite differences (central inside, one-sided at the ends) are means of
    consecutive-sample differences: within 0.95 × the speed limits and within the
    acceleration limits (1e-12 relative for rounding)."""
    motion = plan_motion(paper_model(), "delivery", (0.55, -0.25, 0.45), (0.5, 0.3, 0.4),
                         method=method, rate_hz=rate_hz)
    points = joint_trajectory(motion)["points"]
    vel = np.array([p["velocities"] for p in points])
    acc = np.array([p["accelerations"] for p in points])
    assert np.all(np.abs(vel) <= 0.95 * QD_LIMIT_RADPS * (1 + 1e-12))
    assert np.all(np.abs(acc) <= QDD_LIMIT_RADPS2 * (1 + 1e-12))
    assert np.abs(vel).max() > 0.1  # a moving plan (rad/s)
