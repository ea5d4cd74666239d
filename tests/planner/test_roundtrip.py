"""Round trip: a planned motion written as BVH and analysed by the pipeline
gives back T within 2 % and the decided HAMP of each phase."""

from __future__ import annotations

import duckdb
import pytest

from pipeline.config import Config
from pipeline.planner import plan_motion
from pipeline.planner.export import write_robot_bvh
from pipeline.stages import STAGES
from pipeline.stages.ingest import run_ingest
from tests.paper_model import paper_model

TURNED = (0.3574, -0.0958, 0.8924, 0.2391)
CASES = [
    # pose pairs whose human-like swivel change (18°, 26°) the iiwa can follow unmodified
    ("pickup", (0.56, -0.24, 0.16), (0.63, -0.16, 0.57, *TURNED), 0),
    ("delivery", (0.48, 0.35, 0.36), (0.44, 0.1, 0.75, *TURNED), 3),
]


@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    raw = tmp_path_factory.mktemp("raw")
    model = paper_model()
    plans = {}
    lines = ["path,participant,task,start_id,target_id,repetition,target_width_m"]
    for task, start, target, seed in CASES:
        motion = plan_motion(model, task, start, target, seed=seed)
        write_robot_bvh(motion, raw / f"{task}.bvh")
        lines.append(f"{task}.bvh,robot,{task},s,t,1,0.02")
        plans[task] = motion
    (raw / "manifest.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    con = duckdb.connect()
    config = Config()
    run_ingest(raw, con, config, workers=1, progress=False)
    for stage in STAGES[:3]:  # movements, primitives, hamps
        stage.run(con, config)
    movements = con.execute("SELECT m.*, t.task FROM movements m JOIN trials t USING "
                            "(trial_id)").df()
    hamps = con.execute("SELECT h.task, h.scope, h.hamp FROM hamps h").df()
    return plans, movements, hamps


@pytest.mark.parametrize("task", ["pickup", "delivery"])
def test_duration_comes_back_within_two_percent(analysed, task):
    plans, movements, _ = analysed
    row = movements[movements["task"] == task].iloc[0]
    assert row["status"] == "ok"
    assert row["T_s"] == pytest.approx(plans[task].info["duration_s"], rel=0.02)


@pytest.mark.parametrize("task", ["pickup", "delivery"])
def test_decided_hamps_come_back(analysed, task):
    plans, _, hamps = analysed
    got = hamps[hamps["task"] == task].set_index("scope")["hamp"]
    info = plans[task].info
    assert (got["1"], got["2"]) == (info["hamp_1"], info["hamp_2"])
    assert (info["hamp_1"], info["hamp_2"]) == (info["decided_hamp_1"], info["decided_hamp_2"])
