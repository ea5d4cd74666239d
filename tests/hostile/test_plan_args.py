"""Hostile ``hamp plan`` arguments: a one-line error and exit 2, nothing written.

The documented limits: ``--rate`` finite in [1, 1000] Hz, ``--seed`` in [0, 2**32 − 1],
start and target finite, positions within ±10 m of the base, at most 100,000 samples
(rate × duration + 1).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.errors import PlanningError
from pipeline.model.io import write_model
from pipeline.planner.plan import plan_motion
from pipeline.planner.request import check_rate_and_seed
from tests.hostile.planning import START, TARGET, plan_cli
from tests.paper_model import paper_model

CASES = [
    (("--seed", "-1"), "--seed must be an integer in [0, 2**32 - 1], got -1"),
    (("--seed", "4294967296"), "--seed must be an integer in [0, 2**32 - 1], got 4294967296"),
    (("--rate", "inf"), "--rate must be a finite number of samples per second in [1, 1000] "
                        "Hz, got inf"),
    (("--rate", "nan"), "in [1, 1000] Hz, got nan"),
    (("--rate=-inf",), "in [1, 1000] Hz, got -inf"),
    (("--rate", "1e7"), "in [1, 1000] Hz, got 10000000.0"),
    (("--rate", "0"), "in [1, 1000] Hz, got 0.0"),
    (("--rate", "0.5"), "in [1, 1000] Hz, got 0.5"),
    (("--rate", "1000.001"), "in [1, 1000] Hz, got 1000.001"),
]


@pytest.mark.parametrize(("extra", "message"), CASES, ids=[" ".join(e) for e, _ in CASES])
def test_rate_and_seed_out_of_range(model_file, tmp_path, capsys, extra, message) -> None:
    out = tmp_path / "plan.csv"
    capsys.readouterr()
    assert plan_cli(model_file, out, *extra) == 2
    err = capsys.readouterr().err
    assert err.startswith("hamp plan: error: --") and message in err and err.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize(("extra"), [("--seed", "0"), ("--seed", "4294967295"),
                                     ("--rate", "1000")])
def test_range_ends_are_accepted(model_file, tmp_path, extra) -> None:
    assert plan_cli(model_file, tmp_path / "plan.csv", *extra) == 0


def test_lowest_rate_passes_the_argument_check() -> None:
    """1 Hz is allowed (this short reach then has 3 samples, too few for a smooth IK path)."""
    check_rate_and_seed(1.0, 0)
    check_rate_and_seed(1000, 2**32 - 1)


@pytest.mark.parametrize(("start", "target", "message"), [
    ("0.55,-0.35,nan", TARGET, "--start '0.55,-0.35,nan': every value must be a finite number"),
    (START, "0.7,inf,0.45", "--target '0.7,inf,0.45': every value must be a finite number"),
    (START, "0.7,0,0.45,nan,0,1,0", "every value must be a finite number, got nan"),
    ("q=0,0.5,0,-1,0,1,inf", TARGET, "every value must be a finite number, got inf"),
    (START, "1e308,0,0.45", "target: position [1e+308, 0.0, 0.45] m is beyond ±10 m"),
    (START, "0.7,0,-10.5", "target: position [0.7, 0.0, -10.5] m is beyond ±10 m"),
])
def test_non_finite_or_far_poses(model_file, tmp_path, capsys, start, target,
                                 message) -> None:
    capsys.readouterr()
    assert plan_cli(model_file, tmp_path / "plan.csv", start=start, target=target) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_huge_quaternion_components_are_normalised(model_file, tmp_path) -> None:
    """(1e308, 1e308, 0, 0) is the rotation of (1, 1, 0, 0)/√2: no overflow, the same plan."""
    huge, unit = tmp_path / "huge.csv", tmp_path / "unit.csv"
    assert plan_cli(model_file, huge, target="0.7,0.0,0.45,1e308,1e308,0,0") == 0
    assert plan_cli(model_file, unit, target="0.7,0.0,0.45,1,1,0,0") == 0
    assert huge.read_text() == unit.read_text()


def _model_with(tmp_path: Path, **fitts: float) -> Path:
    model = paper_model()
    model["tasks"]["pickup"]["fitts"].update(fitts)
    path = tmp_path / "custom.json"
    write_model(model, path)
    return path


def test_sample_cap_is_a_one_line_error(tmp_path, capsys) -> None:
    """a = b = 10 (the schema's largest), W = 1e-30 m: T ≈ 10 + 10·log2(2A/W) ≈ 1000 s.

    At 1000 Hz that is about 10⁶ samples, beyond the 100,000 cap: refused before sampling.
    """
    path = _model_with(tmp_path, a=10.0, b=10.0, W_m=1e-30)
    a_human = math.dist([0.55, -0.35, 0.2], [0.7, 0.0, 0.45]) * 0.6 / 0.82
    duration_s = 10.0 + 10.0 * math.log2(2 * a_human / 1e-30)
    capsys.readouterr()
    assert plan_cli(path, tmp_path / "plan.csv", "--rate", "1000") == 2
    err = capsys.readouterr().err
    assert f"the plan would have {duration_s * 1000 + 1:.0f} samples" in err
    assert "more than 100000" in err and err.count("\n") == 1


def test_arm_length_zero_is_refused(tmp_path, capsys) -> None:
    model = paper_model()
    model["tasks"]["pickup"]["swivel_model"]["arm_length_m"] = 0
    path = tmp_path / "arm0.json"
    path.write_text(json.dumps(model), encoding="utf-8")
    capsys.readouterr()
    assert plan_cli(path, tmp_path / "plan.csv") == 2
    err = capsys.readouterr().err
    assert "swivel_model/arm_length_m: 0 is less than or equal to the minimum of 0" in err
    assert "Traceback" not in err


def test_fitts_a_1e5_is_refused_before_planning(tmp_path, capsys) -> None:
    model = paper_model()
    model["tasks"]["pickup"]["fitts"]["a"] = 1e5
    path = tmp_path / "a.json"
    path.write_text(json.dumps(model), encoding="utf-8")
    capsys.readouterr()
    assert plan_cli(path, tmp_path / "plan.csv") == 2
    assert "fitts/a: 100000.0 is greater than the maximum of 10" in capsys.readouterr().err


@settings(max_examples=50, deadline=None)
@given(rate=st.one_of(st.floats(max_value=1.0, exclude_max=True),
                      st.floats(min_value=1000.0, exclude_min=True), st.just(math.nan)),
       seed=st.integers(max_value=-1) | st.integers(min_value=2**32))
def test_library_refuses_rates_and_seeds_outside_the_range(rate, seed) -> None:
    """plan_motion (no CLI) refuses them too, before any sampling."""
    model = paper_model()
    with pytest.raises(PlanningError, match=r"rate"):
        plan_motion(model, "pickup", [0.55, -0.35, 0.2], [0.7, 0.0, 0.45], rate_hz=rate)
    with pytest.raises(PlanningError, match=r"seed must be an integer in \[0, 2\*\*32 - 1\]"):
        plan_motion(model, "pickup", [0.55, -0.35, 0.2], [0.7, 0.0, 0.45], seed=seed)
