"""The planned motion is continuous: the sample rate samples it and does not change it.

docs/method.md §Planner ("Continuous profile", "Safety"): the stretch, the path and the
refusal are decided on the joint path over the progress τ = t/T, so the same request at
100, 120, 200 and 250 Hz gives the same duration and the same success or refusal, and the
differences of consecutive samples — what a joint controller fed the samples sees — stay
within ``velocity_margin`` (0.95) × the data-sheet speeds and within the acceleration
limits :data:`~pipeline.planner.kinematics.QDD_LIMIT_RADPS2`, for both planners and tasks.
The bounds are the limits themselves (1e-12 relative for rounding); the durations agree
within 1 %.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pipeline.errors import PlanningError
from pipeline.model import Model
from pipeline.planner import plan_motion
from pipeline.planner.kinematics import QD_LIMIT_RADPS, QDD_LIMIT_RADPS2
from pipeline.planner.poses import check_reachable, parse_pose, pose_matrices
from tests.paper_model import paper_model

RATES_HZ = (100.0, 120.0, 200.0, 250.0)
MARGIN = 0.95  # PlannerConfig().velocity_margin, written out
#: a delivery that needed a 34.8× stretch at 120 Hz and planned at 200 Hz when the stretch
#: was decided on the samples
DELIVERY_PAIR = ((0.55, -0.25, 0.45), (0.50, 0.30, 0.40))
MODEL = Model.from_json(paper_model(), "paper_model()")


def plan_at_rates(task, start, target, method):
    """Per rate, the motion or the refusal's message."""
    out = {}
    for rate in RATES_HZ:
        try:
            out[rate] = plan_motion(MODEL, task, start, target, method=method, rate_hz=rate)
        except PlanningError as exc:
            out[rate] = str(exc)
    return out


def assert_within_limits(motion, rate_hz):
    """Differences of consecutive samples: speeds ≤ 0.95 q̇_max, accelerations ≤ q̈_max."""
    np.testing.assert_allclose(np.diff(motion.t_s), 1.0 / rate_hz, rtol=1e-9)
    speed = np.abs(np.diff(motion.q_rad, axis=0)) * rate_hz
    acc = np.abs(np.diff(motion.q_rad, 2, axis=0)) * rate_hz**2
    assert np.all(speed <= MARGIN * QD_LIMIT_RADPS * (1 + 1e-12)), speed.max(0) / QD_LIMIT_RADPS
    assert np.all(acc <= QDD_LIMIT_RADPS2 * (1 + 1e-12)), acc.max(0) / QDD_LIMIT_RADPS2


def assert_rate_independent(plans):
    """Same success or refusal (and reason) at every rate; durations within 1 %."""
    refused = {rate: p for rate, p in plans.items() if isinstance(p, str)}
    if refused:
        assert len(refused) == len(plans), {r: p if isinstance(p, str) else "planned"
                                            for r, p in plans.items()}
        assert len(set(refused.values())) == 1, refused
        return
    durations = np.array([p.info["duration_s"] for p in plans.values()])
    assert durations.max() <= 1.01 * durations.min(), durations
    for rate, motion in plans.items():
        assert_within_limits(motion, rate)
        assert 0.0 <= motion.t_s[-1] - motion.info["duration_s"] < 1.0 / rate + 1e-12


def reachable(point):
    p, o = parse_pose(list(point), "point")
    try:
        check_reachable(pose_matrices(p[None], o[None]), "point")
    except PlanningError:
        return False
    return True


workspace_point = st.tuples(st.floats(0.35, 0.8), st.floats(-0.45, 0.45), st.floats(0.1, 0.8))


@settings(max_examples=20, deadline=None)
@given(workspace_point, workspace_point)
def test_any_request_plans_the_same_motion_at_every_rate(start, target):
    """Property, both tasks and both planners: rate-independent and within the limits."""
    assume(np.linalg.norm(np.subtract(start, target)) > 0.05)
    assume(reachable(start) and reachable(target))
    for task in ("pickup", "delivery"):
        for method in ("hmp", "mtpe"):
            assert_rate_independent(plan_at_rates(task, start, target, method))


@pytest.mark.parametrize("method", ["hmp", "mtpe"])
def test_the_delivery_pair_plans_at_every_rate(method):
    plans = plan_at_rates("delivery", *DELIVERY_PAIR, method)
    assert not any(isinstance(p, str) for p in plans.values()), plans
    assert_rate_independent(plans)


@pytest.mark.parametrize("method", ["hmp", "mtpe"])
def test_a_faster_rate_adds_samples_of_the_same_motion(method):
    """At 200 Hz every second sample is a 100 Hz sample: the same joints (1e-12 rad)."""
    slow = plan_motion(MODEL, "delivery", *DELIVERY_PAIR, method=method, rate_hz=100.0)
    fast = plan_motion(MODEL, "delivery", *DELIVERY_PAIR, method=method, rate_hz=200.0)
    assert fast.info["duration_s"] == slow.info["duration_s"]
    n = min(slow.t_s.size, fast.t_s[::2].size)  # each ends at the first sample ≥ T
    np.testing.assert_allclose(fast.t_s[::2][:n], slow.t_s[:n], atol=1e-12)
    np.testing.assert_allclose(fast.q_rad[::2][:n], slow.q_rad[:n], atol=1e-12)
    np.testing.assert_allclose(fast.p_m[::2][:n], slow.p_m[:n], atol=1e-12)
