"""End-to-end: virtual participants (``hamp synth``) ingested give back the planted arm."""

import json

import duckdb
import numpy as np
import pytest

from pipeline import cli
from pipeline.config import Config
from pipeline.stages.ingest import run_ingest, trial_id_of
from pipeline.tables import ARM_FRAMES, TRIALS

pytest.importorskip("pipeline.synth.cli", reason="the generator is not installed")


@pytest.mark.slow
def test_planted_arm_quantities_are_recovered(tmp_path) -> None:
    raw = tmp_path / "raw"
    assert cli.main(["synth", "--out", str(raw), "--preset", "demo", "--seed", "3",
                     "--no-progress"]) == 0
    truth = json.loads((raw / "ground_truth.json").read_text())
    con = duckdb.connect()
    summary = run_ingest(raw, con, Config(), workers=1, progress=False)
    assert summary.n_skipped == 0 and summary.n_read == len(truth["trials"])
    trials = con.execute(f"SELECT DISTINCT profile, up_axis, unit_scale_m FROM {TRIALS}"
                         ).fetchall()
    assert trials == [("motive", "+y", 1.0)]
    frames = con.execute(f"SELECT * FROM {ARM_FRAMES}").df().set_index(["trial_id", "frame"])
    rate_hz = truth["planted"]["frame_rate_hz"]
    p_err, w_err, phi_err, o_err = [], [], [], []
    for t in truth["trials"]:
        tid = trial_id_of(t["path"])
        start = frames.loc[(tid, round(t["t0_s"] * rate_hz))]
        end = frames.loc[(tid, round((t["t0_s"] + t["T_s"]) * rate_hz))]
        p_err += [np.linalg.norm(start[["f_x", "f_y", "f_z"]].to_numpy(float) - t["P0_m"]),
                  np.linalg.norm(end[["f_x", "f_y", "f_z"]].to_numpy(float) - t["Pf_m"])]
        w_err.append(np.linalg.norm(start[["w_x", "w_y", "w_z"]].to_numpy(float) - t["W0_m"]))
        phi_err += [abs(np.angle(np.exp(1j * (start.phi_rad - t["phi0_rad"])))),
                    abs(np.angle(np.exp(1j * (end.phi_rad - t["phif_rad"]))))]
        q = start[["q_w", "q_x", "q_y", "q_z"]].to_numpy(float)
        o_err.append(2 * np.arccos(min(1.0, abs(float(q @ np.array(t["O0_wxyz"]))))))
    # planted values are at t0, t0 + T (between frames) with 0.5 mm marker noise: measured
    # medians 0.5 mm (P), 0.6 mrad (Φ), 2.7 mrad (O); bounds are ~3× the worst case seen
    assert np.median(p_err) < 1e-3 and np.max(p_err) < 5e-3
    assert np.max(w_err) < 3e-3
    assert np.median(phi_err) < 2e-3 and np.max(phi_err) < 0.02
    assert np.median(o_err) < 6e-3 and np.max(o_err) < 0.03
