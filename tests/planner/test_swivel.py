"""The HMP plan's swivel angle follows the human-like Φ (paper §6, Fig. 9).

Where the iiwa's joint limits allow the human-like Φ at start and target the plan holds it
(within 0.5°), and along the path Φ(t) is the planned bell wherever the bell is feasible
(farther than twice the arm-angle smoothing width from where it is not);
where they do not, the sidecar says so and the move is the least any global configuration
allows. The reference is a brute force independent of the planner's projection: every GC on
a 0.05° arm-angle grid, Φ of each feasible joint vector by docs/method.md §Swivel angle.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from pipeline.domain.profiles import cosine_bell_progress
from pipeline.errors import PlanningError
from pipeline.model.io import validate_model
from pipeline.planner import plan_motion
from pipeline.planner.config import FEASIBLE_MARGIN_RAD, PlannerConfig
from pipeline.planner.ik import (
    GLOBAL_CONFIGURATIONS,
    arm_angle_from_swivel,
    feasible_arm_angle_intervals,
    inverse_kinematics,
    project_to_feasible_arm_angle,
    swivel_from_joints,
)
from pipeline.planner.kinematics import Q_LIMIT_RAD, forward_kinematics
from pipeline.planner.poses import pose_matrices
from tests.paper_model import paper_model

TOL_RAD = np.deg2rad(0.5)
GRID = np.linspace(-np.pi, np.pi, 7200, endpoint=False)  # 0.05° of arm angle
Q = (0.3827, 0.0, 0.9239, 0.0)  # the default orientation, written out
# start/target pairs of `hamp compare` with the demo model (the human's fingertip mapped
# to the robot): low, hanging starts the iiwa's q2 (±120°) cannot hold elbow-down
EVAL_PICKUP = ((0.4585, 0.0181, -0.3198, *Q),
               (0.4500, -0.3444, 0.0770, 0.5063, 0.2326, 0.8126, -0.1712))
EVAL_DELIVERY = ((0.5221, -0.2172, 0.1054, *Q),
                 (0.5326, -0.1174, 0.3403, 0.5278, -0.0374, 0.8469, -0.0534))
# reaches whose target human-like Φ is feasible in the best GC, but whose plan fell back to
# another GC (target 2.4° and 14.7° off) when a 2° margin made the projected path jump
FALLBACK_DELIVERY = ((0.6238, 0.2047, 0.0971, *Q), (0.6881, 0.3460, 0.2053, *Q))
FALLBACK_PICKUP = ((0.2694, 0.0035, -0.2841, *Q), (0.5403, -0.3491, 0.3244, *Q))
CASES = [("pickup", EVAL_PICKUP), ("delivery", EVAL_DELIVERY),
         ("delivery", FALLBACK_DELIVERY), ("pickup", FALLBACK_PICKUP),
         ("delivery", ((0.7, 0.0, 0.45), (0.6, 0.35, 0.75))),
         ("pickup", ((0.55, -0.35, 0.2), (0.7, 0.0, 0.45)))]


DEMO_SWIVEL = {
    "pickup": {"arm_length_m": 0.549436, "intercept_rad": -0.8446777833,
               "inputs": ["x_f", "x_l", "x_u"],
               "coefficients_rad": [-0.009889742638, -0.3491579358, -0.5351354594]},
    "delivery": {"arm_length_m": 0.572601, "intercept_rad": -0.7870538574,
                 "inputs": ["x_f", "x_l", "x_u"],
                 "coefficients_rad": [0.00253657627, -0.08890898185, -1.193073696]},
}


def wrap(a):
    return np.angle(np.exp(1j * np.asarray(a)))


@pytest.fixture(scope="module")
def demo_model():
    """The paper model with the swivel models `hamp run` fits to the demo data (seed 1)."""
    m = paper_model()
    for task, swivel in DEMO_SWIVEL.items():  # the paper model shares one dict: replace it
        m["tasks"][task]["swivel_model"] = {**m["tasks"][task]["swivel_model"], **swivel}
    validate_model(m, "demo-like model")
    return m


def reachable_swivels(pose):
    """Per GC, the swivel angles Φ of every feasible arm angle on GRID at one flange pose."""
    out = {}
    poses = np.repeat(pose[None], GRID.size, axis=0)
    for gc in GLOBAL_CONFIGURATIONS:
        try:
            q = inverse_kinematics(poses, GRID, gc, check_limits=False)
        except PlanningError:
            continue
        ok = np.all(np.abs(q) <= Q_LIMIT_RAD, axis=1)
        out[gc] = swivel_from_joints(q[ok]) if ok.any() else np.empty(0)
    return out


def least_moves(motion):
    """Brute force: per GC the least |Φ − Φ_human-like| at start and at target."""
    wanted = np.asarray(motion.info["phi_human_like_rad"])[[0, 2]]
    ends = forward_kinematics(motion.q_rad[[0, -1]])
    moves = {}
    per_pose = [reachable_swivels(pose) for pose in ends]
    for gc in GLOBAL_CONFIGURATIONS:
        if all(gc in p and p[gc].size for p in per_pose):
            moves[gc] = np.array([np.min(np.abs(wrap(p[gc] - w)))
                                  for p, w in zip(per_pose, wanted, strict=True)])
    return moves


PATH_GRID = np.linspace(-np.pi, np.pi, 1440, endpoint=False)  # 0.25° of arm angle


def reaches_the_path(motion, gc):
    """Brute force: ``gc`` has a feasible arm angle on PATH_GRID at every pose of the path.

    The flange path is the same in every GC, so a GC that misses one of its poses (here
    typically near the phase boundary) cannot be planned, however well it fits the ends.
    """
    poses = pose_matrices(motion.p_m, motion.o_wxyz)
    n, m = poses.shape[0], PATH_GRID.size
    try:
        q = inverse_kinematics(np.repeat(poses, m, axis=0), np.tile(PATH_GRID, n), gc,
                               check_limits=False)
    except PlanningError:
        return False
    ok = np.all(np.abs(q) <= Q_LIMIT_RAD, axis=1).reshape(n, m)
    return bool(ok.any(axis=1).all())


def check_tracking(motion):
    """The plan's Φ against the brute force (ends) and against its own bell (path)."""
    info = motion.info
    wanted = np.asarray(info["phi_human_like_rad"])
    error = np.abs(wrap(motion.phi_rad[[0, -1]] - wanted[[0, 2]]))
    moves = least_moves(motion)
    least_each = np.min(np.stack(list(moves.values())), axis=0)  # any GC, pose by pose
    # start + target: no GC allows a smaller move at both ends (beyond margin and grid
    # step) unless its plan failed (too fast, a singularity: the sidecar names it) or it
    # misses a pose on the way
    rejected = " ".join(info["global_configurations_rejected"])
    grid_tol = np.deg2rad(0.05)
    bound = error.sum() - 2 * (FEASIBLE_MARGIN_RAD + grid_tol) - 1e-9
    better = [gc for gc, m in moves.items() if m.sum() < bound and f"GC {gc}:" not in rejected]
    assert not [gc for gc in better if reaches_the_path(motion, gc)], (error.sum(), moves)
    for k, pose in enumerate((0, 2)):
        if least_each[k] <= grid_tol:  # the human-like Φ is feasible: it is held
            assert error[k] <= TOL_RAD, (k, np.rad2deg(error[k]))
            assert info["phi_human_like_feasible"][pose]
            assert info["phi_limited_by"][pose] is None
        if least_each[k] > 2 * grid_tol + FEASIBLE_MARGIN_RAD:  # infeasible: it says so
            assert not info["phi_human_like_feasible"][pose]
            assert info["phi_limited_by"][pose] in {f"q{j}" for j in range(1, 8)}
            reported = info["phi_least_error_rad"][pose]  # the least move (+ the margin)
            assert least_each[k] - grid_tol <= reported
            assert reported <= least_each[k] + FEASIBLE_MARGIN_RAD + grid_tol
    static = np.asarray(info["phi_static_rad"])
    np.testing.assert_allclose(info["phi_static_error_rad"], wrap(static - wanted), atol=1e-12)
    np.testing.assert_allclose(motion.phi_rad[[0, -1]], static[[0, 2]], atol=1e-9)
    # along the path: the bell from the static Φ0 to Φf, moved only where it is infeasible
    bell = static[0] + (static[2] - static[0]) * cosine_bell_progress(
        motion.t_s, info["phi_onset_s"], info["phi_duration_s"])
    gap = np.abs(motion.phi_rad - bell)
    assert gap.max() == pytest.approx(info["phi_projected_max_rad"], abs=1e-9)
    # the bell is kept exactly farther than twice the smoothing width (progress) from any
    # sample where it is infeasible or within the margin of a limit; no move is larger than
    # the deepest such one plus the margin
    poses = pose_matrices(motion.p_m, motion.o_wxyz)
    gc = tuple(info["global_configuration"])
    psi_bell = arm_angle_from_swivel(bell, poses, gc[1])
    held = project_to_feasible_arm_angle(poses, psi_bell, gc, FEASIBLE_MARGIN_RAD)
    moved = np.abs(wrap(held - psi_bell)) > 1e-12
    progress = np.minimum(motion.t_s / info["duration_s"], 1.0)
    width = PlannerConfig().arm_angle_smoothing
    if moved.any():
        near = np.min(np.abs(progress[:, None] - progress[moved][None, :]), axis=1)
        assert np.all(gap[near > 2 * width] <= 1e-9)
        assert gap.max() <= np.max(np.abs(wrap(held - psi_bell))) + FEASIBLE_MARGIN_RAD
    else:
        assert gap.max() <= 1e-9
    return error


@pytest.mark.parametrize("task, poses", CASES)
def test_the_plan_holds_the_human_like_swivel_or_the_nearest_feasible(demo_model, task,
                                                                      poses):
    motion = plan_motion(demo_model, task, *poses)
    check_tracking(motion)
    assert motion.info["global_configuration"] in [list(gc) for gc in GLOBAL_CONFIGURATIONS]


def test_the_evaluation_reaches_say_that_q2_limits_the_hanging_start(demo_model):
    """`hamp compare`'s pick-up: Φ ≈ −27° needs the upper arm 60° below the horizontal."""
    motion = plan_motion(demo_model, "pickup", *EVAL_PICKUP)
    info = motion.info
    assert info["phi_human_like_feasible"][0] is False
    assert info["phi_limited_by"][0] == "q2"
    assert np.abs(motion.q_rad[0, 1]) == pytest.approx(Q_LIMIT_RAD[1], abs=np.deg2rad(1))


def test_a_feasible_target_is_not_given_up_for_another_configuration(demo_model):
    """Regression: the 2° margin made the projected path jump where it re-entered the
    feasible set; the best GC then needed a 4.8× stretch and the plan fell back to a GC
    whose target Φ was 2.4° (pick-up: 14.7°) from the human-like one."""
    for task, poses in (("delivery", FALLBACK_DELIVERY), ("pickup", FALLBACK_PICKUP)):
        motion = plan_motion(demo_model, task, *poses)
        wanted = motion.info["phi_human_like_rad"][2]
        assert abs(wrap(motion.phi_rad[-1] - wanted)) <= TOL_RAD
        # GCs tied at the ends come in GC order, and one of them may fail on the way (a
        # singularity): the rank is not pinned, the held target Φ is the regression's point
        assert motion.info["phi_human_like_feasible"][2] is True


workspace_point = st.tuples(st.floats(0.25, 0.75), st.floats(-0.45, 0.45),
                            st.floats(-0.3, 0.8))


@settings(max_examples=25, deadline=None)
@given(workspace_point, workspace_point, st.sampled_from(["pickup", "delivery"]),
       st.integers(0, 100))
# the two GCs that fit both ends best miss the poses around the phase boundary
@example(start=(0.5, -0.3828125, 0.0), target=(0.375, 0.4375, -0.28125), task="delivery",
         seed=0)
def test_any_plan_tracks_the_human_like_swivel_as_far_as_the_limits_allow(start, target,
                                                                          task, seed):
    assume(np.linalg.norm(np.subtract(start, target)) > 0.1)
    model = paper_model()
    for name, swivel in DEMO_SWIVEL.items():
        model["tasks"][name]["swivel_model"] = {**model["tasks"][name]["swivel_model"],
                                                **swivel}
    try:
        motion = plan_motion(model, task, start, target, seed=seed)
    except PlanningError:
        return
    check_tracking(motion)


def test_projection_is_continuous_where_the_path_leaves_the_feasible_set():
    """A wanted ψ sweeping across a boundary: no jump of the margin at the boundary."""
    q = np.array([0.0, 0.6, 0.0, 1.2, 0.0, 0.8, 0.0])
    pose = forward_kinematics(q)
    _, hi = next(iv for iv in feasible_arm_angle_intervals(pose, (1, 1, 1))[0]
                  if iv[0] <= 0.0 <= iv[1])
    step = np.deg2rad(0.01)
    psi = np.arange(hi - np.deg2rad(5.0), hi + np.deg2rad(5.0), step)
    poses = np.repeat(pose[None], psi.size, axis=0)
    margin = np.deg2rad(2.0)
    out = project_to_feasible_arm_angle(poses, psi, (1, 1, 1), margin_rad=margin)
    assert np.max(np.abs(np.diff(out))) <= step + 1e-6
    np.testing.assert_allclose(out[psi <= hi - margin - 1e-6],
                               psi[psi <= hi - margin - 1e-6])  # deep inside: kept
    np.testing.assert_allclose(out[psi >= hi - margin + 1e-6], hi - margin, atol=1e-5)
    sol = inverse_kinematics(poses, out, (1, 1, 1), check_limits=False)
    assert np.all(np.abs(sol) <= Q_LIMIT_RAD)
