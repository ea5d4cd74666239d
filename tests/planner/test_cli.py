"""``hamp plan``: CSV columns, JSON sidecar, refusal exit status, robot BVH read back by ingest."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pipeline.cli import main
from pipeline.config import Config
from pipeline.model.io import write_model
from pipeline.planner.export import CSV_COLUMNS
from pipeline.planner.kinematics import arm_points, forward_kinematics
from tests.paper_model import paper_model

SIDECAR_KEYS = {"method", "task", "seed", "duration_s", "T1_s", "T2_s", "hamp_1", "hamp_2",
                "r_phi1", "r_phi2", "stretch_factor", "phi_start_rad", "phi_target_rad"}


@pytest.fixture
def model_path(tmp_path):
    path = tmp_path / "model.json"
    write_model(paper_model(), path)
    return path


def run_plan(model_path, out, *extra):
    return main(["plan", "--model", str(model_path), "--task", "pickup",
                 "--start", "0.55,-0.35,0.2",
                 "--target", "0.7,0.0,0.45,0.3574,-0.0958,0.8924,0.2391",
                 "--out", str(out), *extra])


@pytest.mark.parametrize("method", ["hmp", "mtpe"])
def test_csv_and_sidecar(model_path, tmp_path, method):
    out = tmp_path / "plan.csv"
    assert run_plan(model_path, out, "--method", method, "--seed", "4") == 0
    frame = pd.read_csv(out)
    assert tuple(frame.columns) == CSV_COLUMNS
    assert frame["phase"].isin([1, 2]).all()
    assert frame.notna().all().all()
    info = json.loads((tmp_path / "plan.json").read_text(encoding="utf-8"))
    assert SIDECAR_KEYS <= set(info)
    assert info["method"] == method and info["seed"] == 4
    # the last sample is the first at or after T (the motion rests at the target from T on)
    assert 0.0 <= frame["t_s"].iloc[-1] - info["duration_s"] < 1.0 / 120 + 1e-9
    q = frame[[f"q{i}" for i in range(1, 8)]].to_numpy()
    np.testing.assert_allclose(arm_points(q)["F"], frame[["p_x", "p_y", "p_z"]].to_numpy(),
                               atol=1e-8)


def test_start_joint_vector(model_path, tmp_path):
    first = tmp_path / "first.csv"
    assert run_plan(model_path, first) == 0
    q0 = pd.read_csv(first)[[f"q{i}" for i in range(1, 8)]].to_numpy()[0]
    out = tmp_path / "from_joints.csv"
    code = main(["plan", "--model", str(model_path), "--task", "pickup",
                 "--start", "q=" + ",".join(f"{v:.12f}" for v in q0),
                 "--target", "0.7,0.0,0.45,0.3574,-0.0958,0.8924,0.2391", "--out", str(out)])
    assert code == 0
    q = pd.read_csv(out)[[f"q{i}" for i in range(1, 8)]].to_numpy()
    np.testing.assert_allclose(q[0], q0, atol=1e-9)


def test_refusal_exits_non_zero_with_one_line(model_path, tmp_path, capsys):
    code = main(["plan", "--model", str(model_path), "--task", "pickup", "--start",
                 "0.55,-0.35,0.2", "--target", "1.6,0,0.4", "--out", str(tmp_path / "x.csv")])
    assert code != 0
    err = capsys.readouterr().err.strip()
    assert err.startswith("hamp plan: error:") and "unreachable" in err
    assert len(err.splitlines()) == 1
    assert not (tmp_path / "x.csv").exists()
    code = main(["plan", "--model", str(model_path), "--task", "pickup", "--start", "a,b,c",
                 "--target", "0.7,0,0.45", "--out", str(tmp_path / "x.csv")])
    assert code != 0 and "--start" in capsys.readouterr().err


def test_robot_bvh_is_read_back_by_ingest(model_path, tmp_path):
    """The BVH's S, E, W, F (ingest's own FK and hamp-robot profile) are the robot's."""
    from pipeline.io.recording import read_recording

    out, bvh = tmp_path / "plan.csv", tmp_path / "plan.bvh"
    assert run_plan(model_path, out, "--bvh", str(bvh)) == 0
    frame = pd.read_csv(out)
    q = frame[[f"q{i}" for i in range(1, 8)]].to_numpy()
    rec = read_recording(bvh, "bvh", Config())
    expected = arm_points(q)
    assert rec.profile == "hamp-robot" and rec.up_axis == "+z"
    assert rec.frame_time_s == pytest.approx(1 / 120, abs=1e-8)
    for key, name in (("S", "shoulder"), ("E", "elbow"), ("W", "wrist"), ("F", "fingertip")):
        np.testing.assert_allclose(getattr(rec, name), expected[key], atol=1e-5, err_msg=key)
    # the wrist's world rotation is the flange orientation
    flange = forward_kinematics(q)[:, :3, :3]
    np.testing.assert_allclose(rec.wrist_rotation, flange, atol=1e-5)
