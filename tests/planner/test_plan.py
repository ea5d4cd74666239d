"""Human-like planner (paper §5): safety, Fitts duration, HAMP decision, R_Φ draws, errors."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pipeline.domain.profiles import (
    cosine_bell_progress,
    minimum_jerk_position,
    orientation_profile,
)
from pipeline.errors import ModelError, PlanningError
from pipeline.model import PhaseModel, RPhiBand, SwivelModel
from pipeline.model.io import validate_model
from pipeline.planner import PlannedMotion, plan_motion
from pipeline.planner.decision import decide_hamp, phi_lasts_the_phase
from pipeline.planner.ik import swivel_from_joints
from pipeline.planner.kinematics import (
    ARM_LENGTH_M,
    D_BS_M,
    Q_LIMIT_RAD,
    QD_LIMIT_RADPS,
    QDD_LIMIT_RADPS2,
    forward_kinematics,
)
from pipeline.planner.poses import DEFAULT_ORIENTATION_WXYZ
from pipeline.planner.posture import human_like_swivel_rad
from pipeline.planner.timing import band_interval
from tests.paper_model import paper_model

PICKUP = ((0.55, -0.35, 0.2), (0.7, 0.0, 0.45))
DELIVERY = ((0.7, 0.0, 0.45), (0.6, 0.35, 0.75))
# a pair whose human-like swivel change (26°) the iiwa follows unmodified
WIDE_DELIVERY = ((0.48, 0.35, 0.36), (0.44, 0.1, 0.75))
# the default orientation turned 30° about the base z axis: O changes during the motion
TURNED = (0.3574, -0.0958, 0.8924, 0.2391)


@pytest.fixture
def model():
    m = paper_model()
    validate_model(m, "paper_model()")
    return m


def quaternion_matrix(q):
    w, x, y, z = np.asarray(q) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def assert_safe(motion: PlannedMotion, rate_hz: float = 120.0) -> None:
    n = motion.t_s.size
    for name in ("q_rad", "phi_rad", "p_m", "o_wxyz"):
        assert np.all(np.isfinite(getattr(motion, name))), name
    assert motion.q_rad.shape == (n, 7) and motion.p_m.shape == (n, 3)
    np.testing.assert_allclose(np.diff(motion.t_s), 1.0 / rate_hz, rtol=1e-9)
    assert np.all(np.abs(motion.q_rad) <= Q_LIMIT_RAD + 1e-12)
    # what a controller sees: differences of consecutive samples (default margin 0.95)
    dt = 1.0 / rate_hz
    assert np.all(np.abs(np.diff(motion.q_rad, axis=0)) / dt <= 0.95 * QD_LIMIT_RADPS)
    assert np.all(np.abs(np.diff(motion.q_rad, 2, axis=0)) / dt**2 <= QDD_LIMIT_RADPS2)
    # the joints reach the planned flange poses (1e-9 m / 1e-9) and Φ is the robot's own
    flange = forward_kinematics(motion.q_rad)
    np.testing.assert_allclose(flange[:, :3, 3], motion.p_m, atol=1e-9)
    rot = np.stack([quaternion_matrix(o) for o in motion.o_wxyz])
    np.testing.assert_allclose(flange[:, :3, :3], rot, atol=1e-9)
    np.testing.assert_allclose(swivel_from_joints(motion.q_rad), motion.phi_rad, atol=1e-12)


@pytest.mark.parametrize("task, poses", [("pickup", PICKUP), ("delivery", DELIVERY)])
@pytest.mark.parametrize("method", ["hmp", "mtpe"])
@pytest.mark.parametrize("turned", [False, True])
def test_plans_are_safe(model, task, poses, method, turned):
    target = (*poses[1], *TURNED) if turned else poses[1]
    motion = plan_motion(model, task, poses[0], target, method=method)
    assert_safe(motion)
    np.testing.assert_allclose(motion.p_m[0], poses[0], atol=1e-12)
    np.testing.assert_allclose(motion.p_m[-1], poses[1], atol=1e-12)
    assert motion.info["method"] == method and motion.info["task"] == task
    assert set(np.unique(motion.phase)) == {1, 2}


def fitts_duration_s(model, task, start, target):
    fitts = model["tasks"][task]["fitts"]
    scale = model["tasks"][task]["swivel_model"]["arm_length_m"] / ARM_LENGTH_M
    a_m = np.linalg.norm(np.subtract(target, start)) * scale
    return fitts["a"] + fitts["b"] * np.log2(2 * a_m / fitts["W_m"])


def test_duration_follows_fitts_and_phases_split_at_half(model):
    model["tasks"]["pickup"]["fitts"]["a"] += 1.0  # slow enough for the joints: no stretch
    motion = plan_motion(model, "pickup", *PICKUP)
    info = motion.info
    assert info["stretch_factor"] == 1.0
    expected = fitts_duration_s(model, "pickup", *PICKUP)
    assert info["fitts_duration_s"] == pytest.approx(expected, rel=1e-12)
    # T itself (not rounded to the rate); the last sample is the first at or after it
    assert info["duration_s"] == pytest.approx(expected, rel=1e-12)
    assert 0.0 <= motion.t_s[-1] - info["duration_s"] < 1.0 / 120
    np.testing.assert_allclose(motion.p_m[-1], PICKUP[1], atol=1e-12)  # at rest there
    assert info["T1_s"] == pytest.approx(info["duration_s"] / 2, abs=1e-12)
    # the flange follows the minimum-jerk profile (eq. 13): peak speed at T1
    speed = np.linalg.norm(np.gradient(motion.p_m, motion.t_s, axis=0), axis=1)
    assert abs(motion.t_s[np.argmax(speed)] - info["T1_s"]) <= 1 / 120 + 1e-12


def test_phi_window_is_placed_by_the_hamps(model):
    """Phase-1 PO-ΦPO: Φ starts late; phase-2 ΦPO-PO: Φ stops early; one bell between."""
    motion = plan_motion(model, "delivery", *DELIVERY, seed=3)
    info = motion.info
    assert (info["decided_hamp_1"], info["decided_hamp_2"]) == ("PO-ΦPO", "ΦPO-PO")
    onset = info["T1_s"] * (1 - info["r_phi1"])
    offset = info["T1_s"] + info["r_phi2"] * info["T2_s"]
    assert info["phi_onset_s"] == pytest.approx(onset, abs=1e-12)
    assert info["phi_onset_s"] + info["phi_duration_s"] == pytest.approx(offset, abs=1e-12)
    phi0, phif = info["phi_static_rad"][0], info["phi_static_rad"][2]
    expected = phi0 + (phif - phi0) * cosine_bell_progress(motion.t_s, onset, offset - onset)
    assert info["phi_projected_max_rad"] == 0.0  # the bell is feasible throughout
    np.testing.assert_allclose(motion.phi_rad, expected, atol=1e-9)
    labels = motion.primitive
    assert labels[0] == "P" and labels[-1] == "P"  # default orientation kept: no O
    assert info["hamp_1"] == "P-ΦP" and info["hamp_2"] == "ΦP-P"
    assert info["hamp_whole"] == "P-ΦP-P" and info["decided_hamp_whole"] is None


def test_saturated_whole_movement_gives_phi_po_everywhere(model):
    m = copy.deepcopy(model)
    m["tasks"]["delivery"]["phases"]["whole"]["r_phi_band"].update(saturation_r_d=0.0,
                                                                     saturation_r_phi=0.99)
    motion = plan_motion(m, "delivery", WIDE_DELIVERY[0], (*WIDE_DELIVERY[1], *TURNED))
    info = motion.info
    assert info["hamp_whole"] == info["decided_hamp_whole"] == "ΦPO"
    assert (info["hamp_1"], info["hamp_2"]) == ("ΦPO", "ΦPO")
    assert info["r_phi1"] == 1.0 and info["r_phi2"] == 1.0
    assert set(motion.primitive[1:-1]) == {"ΦPO"}


def test_a_swivel_change_below_the_noise_floor_is_no_primitive(model):
    m = copy.deepcopy(model)
    swivel = m["tasks"]["delivery"]["swivel_model"]
    swivel["coefficients_rad"] = [0.1 * c for c in swivel["coefficients_rad"]]
    motion = plan_motion(m, "delivery", *DELIVERY)
    info = motion.info
    delta = abs(info["phi_static_rad"][2] - info["phi_static_rad"][0])
    assert 2 * delta / info["phi_duration_s"] < 0.05  # peak Φ speed below the floor
    assert (info["hamp_1"], info["hamp_2"]) == ("P", "P")
    assert info["decided_hamp_1"] == "PO-ΦPO"  # the decision itself is unchanged


HAMP_CASES = [
    # (saturation_r_d, plateau R_Φ, selected, r_d, phase, T_k, expected); min segment 0.05 s
    (1.8, 0.97, ["PO-ΦPO"], 1.9, "1", 0.5, "ΦPO"),  # saturated, Φ-free part 15 ms
    (1.8, 0.97, ["PO-ΦPO"], 1.7, "1", 0.5, "PO-ΦPO"),
    (1.0, 0.97, ["PO-ΦPO"], 1.7, "1", 0.5, "ΦPO"),  # the threshold is read from the model
    (1.0, 0.97, ["PO-ΦPO"], 1.7, "1", 2.0, "PO-ΦPO"),  # 60 ms without Φ: not ΦPO
    (0.6, 0.80, ["ΦPO-PO"], 0.9, "2", 0.5, "ΦPO-PO"),  # pick-up phase 2: plateau at 0.8
    (None, None, ["ΦPO"], 5.0, "1", 0.5, "ΦPO"),
    (None, None, ["ΦPO-PO"], 0.3, "2", 0.5, "ΦPO-PO"),
    (1.6, 0.95, ["ΦPO", "ΦPO-PO"], 0.3, "2", 0.5, "ΦPO-PO"),
    (None, None, ["ΦPO-PO"], 0.3, "1", 0.5, "PO-ΦPO"),  # not composable in phase 1
    # Fig. 8 tests R_d ≥ threshold: a value exactly on it is on the ΦPO side
    (1.8, 0.97, ["PO-ΦPO"], 1.8, "1", 0.5, "ΦPO"),
    (1.6, 0.97, ["ΦPO-PO"], 1.6, "2", 0.5, "ΦPO"),
    (1.6, 0.97, ["ΦPO-PO"], np.nextafter(1.6, 0.0), "2", 0.5, "ΦPO-PO"),
]


def phase_of(selected, mpcsi, saturation=None, plateau=None, knots=(), median=()):
    """A phase of the model with only what Fig. 8 reads (no band curves unless given)."""
    band = RPhiBand(r_d=tuple(knots), lo=tuple(median), median=tuple(median),
                    hi=tuple(median), saturation_r_d=saturation, saturation_r_phi=plateau)
    return PhaseModel(hamp_frequencies={}, connection_frequencies={}, mpcsi=mpcsi,
                      selected=tuple(selected), r_phi_band=band)


@pytest.mark.parametrize("saturation, plateau, selected, r_d, phase, t_k, expected", HAMP_CASES)
def test_decide_hamp(saturation, plateau, selected, r_d, phase, t_k, expected):
    phase_model = phase_of(selected, {"PO-ΦPO": 0.4, "ΦPO-PO": 0.5, "ΦPO": 0.1}, saturation,
                           plateau)
    assert decide_hamp(phase_model, r_d, phase, t_k, 0.05) == expected


def test_plateau_falls_back_to_the_band_median():
    phase = phase_of([], {}, 1.0, None, knots=(0.0, 2.0), median=(0.6, 0.99))
    assert phi_lasts_the_phase(phase, 2.0, 1.0, 0.05)  # 10 ms without Φ
    assert not phi_lasts_the_phase(phase, 1.2, 1.0, 0.05)  # median 0.837


def test_a_saturation_without_plateau_or_knots_is_a_model_error():
    with pytest.raises(ModelError, match="plateau"):
        decide_hamp(phase_of(["ΦPO"], {}, 1.0, None), 2.0, "1", 0.5)


def test_decide_hamp_refuses_a_phase_it_cannot_compose():
    with pytest.raises(ModelError, match="phase 1"):
        decide_hamp(phase_of(["Φ-PO"], {"Φ-PO": 1.0}), 0.5, "1")


def test_r_phi_is_drawn_inside_the_band_with_the_seed(model):
    draws = []
    for seed in range(12):
        info = plan_motion(model, "delivery", *DELIVERY, seed=seed).info
        band1 = RPhiBand.from_json(model["tasks"]["delivery"]["phases"]["1"]["r_phi_band"])
        band2 = RPhiBand.from_json(model["tasks"]["delivery"]["phases"]["2"]["r_phi_band"])
        lo1, hi1 = band_interval(band1, info["r_d1"])
        lo2, hi2 = band_interval(band2, info["r_d2"])
        assert lo1 <= info["r_phi1"] <= hi1 and lo2 <= info["r_phi2"] <= hi2
        draws.append(info["r_phi1"])
    assert len(set(draws)) == 12
    again = plan_motion(model, "delivery", *DELIVERY, seed=5)
    first = plan_motion(model, "delivery", *DELIVERY, seed=5)
    np.testing.assert_array_equal(again.q_rad, first.q_rad)


def test_band_interval_interpolates_between_knots():
    band = RPhiBand(r_d=(0.0, 1.0, 2.0), lo=(0.2, 0.4, 0.8), median=(0.25, 0.5, 0.9),
                    hi=(0.3, 0.6, 1.0), saturation_r_d=None)
    assert band_interval(band, 0.5) == pytest.approx((0.3, 0.45))
    assert band_interval(band, 9.0) == pytest.approx((0.8, 1.0))


def test_human_like_swivel_known_answer(model):
    swivel = model["tasks"]["pickup"]["swivel_model"]
    wrist = np.array([[ARM_LENGTH_M, 0.0, D_BS_M], [0.0, 0.5 * ARM_LENGTH_M, D_BS_M]])
    phi = human_like_swivel_rad(SwivelModel.from_json(swivel), wrist)
    c = swivel["coefficients_rad"]
    np.testing.assert_allclose(phi, [swivel["intercept_rad"] + c[0],
                                     swivel["intercept_rad"] + 0.5 * c[1]], atol=1e-12)


def test_time_is_stretched_uniformly_when_joints_would_be_too_fast(model):
    m = copy.deepcopy(model)
    m["tasks"]["pickup"]["fitts"].update(a=0.2, b=0.05)
    motion = plan_motion(m, "pickup", *PICKUP)
    assert motion.info["stretch_factor"] > 1.0
    assert_safe(motion)
    assert motion.info["duration_s"] == pytest.approx(
        motion.info["fitts_duration_s"] * motion.info["stretch_factor"], rel=1e-12)
    m["tasks"]["pickup"]["fitts"].update(a=0.01, b=0.001)
    with pytest.raises(PlanningError, match="time stretch"):
        plan_motion(m, "pickup", *PICKUP)


@pytest.mark.parametrize("mutate, error, message", [
    (lambda m: m.update(schema_version="2.0.0"), ModelError, "major version"),
    (lambda m: m.update(schema_version="0.9.0"), ModelError, "major version"),
    (lambda m: m.update(schema_version="10.0.0"), ModelError, "major version"),
    (lambda m: m["tasks"].pop("pickup"), ModelError, "no data for task 'pickup'"),
    (lambda m: m["tasks"]["pickup"].update(status="insufficient_data", reasons=["n < 20"]),
     ModelError, "insufficient_data: n < 20"),
    (lambda m: m["tasks"]["pickup"]["fitts"].update(a=None), ModelError, "fitts.a"),
    (lambda m: m["tasks"]["pickup"]["swivel_model"].update(inputs=["sideways", "up", "x"]),
     ModelError, "unknown"),
])
def test_bad_models_are_refused(model, mutate, error, message):
    mutate(model)
    with pytest.raises(error, match=message):
        plan_motion(model, "pickup", *PICKUP)


@pytest.mark.parametrize("start, target, message", [
    ((0.55, -0.35, 0.2), (1.5, 0.0, 0.4), "target pose unreachable"),
    ((0.0, 0.0, 2.0), (0.7, 0.0, 0.45), "start pose unreachable"),
    ((0.7, 0.0, 0.45), (0.7, 0.0, 0.45), "coincide"),
    ((0.7, 0.0), (0.7, 0.0, 0.45), "X,Y,Z"),
])
def test_bad_poses_are_refused(model, start, target, message):
    with pytest.raises(PlanningError, match=message):
        plan_motion(model, "pickup", start, target)


def test_infeasible_human_like_postures_are_moved_to_the_nearest_feasible_swivel(model):
    """An elbow as low as the human model wants (Φ ≈ −20°) breaks q2's limit on the iiwa."""
    m = copy.deepcopy(model)
    m["tasks"]["pickup"]["swivel_model"].update(intercept_rad=-0.35)
    motion = plan_motion(m, "pickup", *PICKUP)
    assert_safe(motion)
    info = motion.info
    wanted, held = np.array(info["phi_human_like_rad"]), np.array(info["phi_static_rad"])
    assert abs(held[0] - wanted[0]) > np.deg2rad(5)  # the start is moved ...
    np.testing.assert_allclose(held[1:], wanted[1:], atol=1e-12)  # feasible ones are kept
    margin = Q_LIMIT_RAD - np.abs(motion.q_rad[0])
    assert 0.0 < margin.min() < np.deg2rad(2.5)  # ... to just inside a limit
    assert info["phi_start_rad"] == pytest.approx(held[0], abs=1e-9)


def test_a_start_joint_vector_is_kept_exactly(model):
    target = (*WIDE_DELIVERY[1], *TURNED)
    first = plan_motion(model, "delivery", WIDE_DELIVERY[0], target)
    q0 = first.q_rad[0] + np.array([0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 0.1])  # another ψ, q7
    motion = plan_motion(model, "delivery", None, target, start_joints_rad=q0)
    assert_safe(motion)
    np.testing.assert_allclose(motion.q_rad[0], q0, atol=1e-9)
    np.testing.assert_allclose(motion.phi_rad[0], swivel_from_joints(q0)[0], atol=1e-12)
    np.testing.assert_allclose(motion.p_m[-1], WIDE_DELIVERY[1], atol=1e-12)
    with pytest.raises(PlanningError, match="joint 4"):
        plan_motion(model, "delivery", None, WIDE_DELIVERY[1],
                    start_joints_rad=[0, 0, 0, 2.2, 0, 0, 0])
    with pytest.raises(PlanningError, match="start pose or start joints"):
        plan_motion(model, "delivery", None, WIDE_DELIVERY[1])


def test_bad_method_and_rate(model):
    with pytest.raises(PlanningError, match="method"):
        plan_motion(model, "pickup", *PICKUP, method="rrt")
    with pytest.raises(PlanningError, match="rate"):
        plan_motion(model, "pickup", *PICKUP, rate_hz=0.0)


def test_profiles_known_values():
    t = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(cosine_bell_progress(t, 0.0, 1.0),
                               [0.0, 0.25 - 1 / (2 * np.pi), 0.5, 0.75 + 1 / (2 * np.pi), 1.0],
                               atol=1e-15)
    p = minimum_jerk_position(np.linspace(0, 2, 2001), [0, 0, 0], [1, 0, 0], 2.0)
    speed = np.gradient(p[:, 0], 0.001)
    assert speed.max() == pytest.approx(1.875 / 2.0, rel=1e-5)  # 15/8 · ΔP/T at τ = 1/2
    o = orientation_profile(t, DEFAULT_ORIENTATION_WXYZ, TURNED, 1.0)
    np.testing.assert_allclose(np.linalg.norm(o, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(o[0], DEFAULT_ORIENTATION_WXYZ, atol=1e-12)
    np.testing.assert_allclose(o[-1], np.asarray(TURNED) / np.linalg.norm(TURNED), atol=1e-12)
    # halfway along the bell: half the rotation angle
    half = abs(np.dot(o[2], DEFAULT_ORIENTATION_WXYZ))
    full = abs(np.dot(o[-1], DEFAULT_ORIENTATION_WXYZ))
    assert 2 * np.arccos(half) == pytest.approx(np.arccos(full), rel=1e-9)


workspace_point = st.tuples(st.floats(0.35, 0.8), st.floats(-0.45, 0.45), st.floats(0.1, 0.8))


@settings(max_examples=30, deadline=None)
@given(workspace_point, workspace_point, st.booleans(), st.sampled_from(["hmp", "mtpe"]),
       st.integers(0, 1000))
def test_any_plan_is_safe_or_refused(start, target, turned, method, seed):
    """Property: for any start/target the planner returns a safe motion or a PlanningError."""
    assume(np.linalg.norm(np.subtract(start, target)) > 0.05)
    model = paper_model()
    goal = (*target, *TURNED) if turned else target
    try:
        motion = plan_motion(model, "delivery", start, goal, method=method, seed=seed)
    except PlanningError as exc:
        assert str(exc)  # a reason is given
        return
    assert_safe(motion)
    assert motion.info["stretch_factor"] >= 1.0
