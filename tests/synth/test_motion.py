"""Planted motion model of the generator: profiles, Φ-window solving, HAMP labels, arm IK."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pipeline.errors import ConfigError
from pipeline.kinematics.swivel import swivel_angle
from pipeline.synth.generate import compute_participant
from pipeline.synth.motion import (
    cosine_bell_fraction,
    elbow_position,
    hamp_from_windows,
    hand_rotation,
    hinge_frames,
    minimum_jerk_fraction,
    planted_ratio,
    saturating_ratio,
    solve_phase_ratios,
    step_ratio,
)
from pipeline.synth.presets import apply_overrides, preset
from pipeline.synth.truth import planted_parameters, task_truth

UP = np.array([0.0, 1.0, 0.0])


def test_minimum_jerk_known_values_and_peak_at_half():
    np.testing.assert_allclose(minimum_jerk_fraction([-1.0, 0.0, 0.5, 1.0, 2.0]),
                               [0.0, 0.0, 0.5, 1.0, 1.0], atol=1e-15)
    tau = np.linspace(0.0, 1.0, 10001)
    speed = np.gradient(minimum_jerk_fraction(tau), tau)
    assert abs(tau[np.argmax(speed)] - 0.5) < 1e-4
    np.testing.assert_allclose(speed.max(), 1.875, rtol=1e-6)  # 30/16, eq. 13 at τ = 1/2
    np.testing.assert_allclose(speed, speed[::-1], atol=1e-6)  # symmetric: T1 = T2


def test_cosine_bell_fraction_has_the_bell_velocity_of_eq_11():
    x = np.linspace(0.0, 1.0, 20001)
    frac = cosine_bell_fraction(x)
    np.testing.assert_allclose(frac[[0, 10000, -1]], [0.0, 0.5, 1.0], atol=1e-15)
    np.testing.assert_allclose(np.gradient(frac, x)[1:-1], (1 - np.cos(2 * np.pi * x))[1:-1],
                               atol=1e-6)


@pytest.mark.parametrize(("r_d", "expected"), [(0.0, 0.4), (0.9, 0.65), (1.8, 0.9), (3.0, 0.9)])
def test_saturating_ratio_known_values(r_d, expected):
    np.testing.assert_allclose(saturating_ratio(r_d, 0.4, 0.9, 1.8), expected, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(r_d=st.floats(0.0, 4.0), o1=st.floats(-0.2, 0.2), o2=st.floats(-0.2, 0.2),
       r0=st.floats(0.2, 0.9), r_sat=st.floats(0.5, 1.0), r_d_sat=st.floats(0.3, 2.5))
def test_solved_ratios_obey_the_planted_relation_and_eq_7(r_d, o1, o2, r0, r_sat, r_d_sat):
    rel = (r0, r_sat, r_d_sat)
    r1, r2, rd1 = solve_phase_ratios(np.array([r_d]), rel, rel, np.array([o1]), np.array([o2]))
    # the ratios the windows realise give back the R_d1 they were drawn at (fixed point)
    np.testing.assert_allclose(rd1, 2 * r_d * cosine_bell_fraction(r1 / (r1 + r2)), atol=1e-12)
    np.testing.assert_allclose(r1, np.clip(saturating_ratio(rd1, *rel) + o1, 0.2, 1.0),
                               atol=1e-9)
    np.testing.assert_allclose(r2, np.clip(saturating_ratio(2 * r_d - rd1, *rel) + o2, 0.2, 1.0),
                               atol=1e-9)


@pytest.mark.parametrize(("phi", "o", "span", "expected"), [
    ((0.0, 1.0), (0.0, 1.0), (0.0, 1.0), "ΦPO"),
    ((0.2, 1.0), (0.0, 1.0), (0.0, 1.0), "PO-ΦPO"),
    ((0.0, 0.7), (0.0, 1.0), (0.0, 1.0), "ΦPO-PO"),
    ((0.2, 0.7), (0.0, 1.0), (0.0, 1.0), "PO-ΦPO-PO"),
    ((0.0, 1.0), (0.2, 1.0), (0.0, 1.0), "ΦP-ΦPO"),
    ((0.2, 1.0), (0.2, 1.0), (0.0, 1.0), "P-ΦPO"),
    ((0.3, 1.0), (0.1, 1.0), (0.0, 1.0), "P-PO-ΦPO"),
    ((0.03, 1.0), (0.0, 1.0), (0.0, 1.0), "ΦPO"),  # a 30 ms PO is below 50 ms: merged
    ((0.03, 0.5), (0.0, 1.0), (0.5, 1.0), "PO"),  # phase 2 of a window that ended at T1
    ((0.2, 0.7), (0.0, 1.0), (0.5, 1.0), "ΦPO-PO"),
    # phase 2 of the less common planted patterns (O ends early, Φ lasts to the end)
    ((0.2, 0.8), (0.0, 0.9), (0.5, 1.0), "ΦPO-PO-P"),
    ((0.2, 0.85), (0.0, 0.88), (0.5, 1.0), "ΦPO-P"),  # a 30 ms PO joins the longer ΦPO
    ((0.2, 0.8), (0.0, 0.7), (0.5, 1.0), "ΦPO-ΦP-P"),
    ((0.2, 1.0), (0.0, 0.9), (0.5, 1.0), "ΦPO-ΦP"),
    ((0.2, 1.0), (0.0, 1.0), (0.5, 1.0), "ΦPO"),
])
def test_hamp_from_windows_table(phi, o, span, expected):
    windows = {"Φ": phi, "P": (0.0, 1.0), "O": o}
    assert hamp_from_windows(span[0], span[1], windows, 0.05) == expected


def _arm_cases():
    return st.tuples(
        st.floats(0.25, 0.34), st.floats(0.22, 0.30),  # L1, L2
        st.floats(0.35, 0.95),  # |SW| / (L1 + L2)
        st.floats(-0.9, 0.9), st.floats(0.0, 2 * np.pi),  # SW elevation (not vertical), azimuth
        st.floats(-3.0, 3.0))  # Φ


@settings(max_examples=80, deadline=None)
@given(case=_arm_cases())
def test_elbow_position_inverts_swivel_angle(case):
    l1, l2, reach, elev, azim, phi = case
    d = reach * (l1 + l2)
    d = float(np.clip(d, abs(l1 - l2) + 1e-3, l1 + l2 - 1e-3))
    u = np.array([np.cos(elev) * np.cos(azim), np.sin(elev), np.cos(elev) * np.sin(azim)])
    s = np.array([[0.1, 1.4, -0.2]])
    w = s + d * u
    e = elbow_position(s, w, np.array([phi]), l1, l2, UP)
    np.testing.assert_allclose(np.linalg.norm(e - s), l1, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(w - e), l2, atol=1e-12)
    got = swivel_angle(s, e, w, UP, unwrap=False)
    np.testing.assert_allclose(np.angle(np.exp(1j * (got - phi))), 0.0, atol=1e-9)


def test_elbow_position_rejects_unreachable_wrist_and_vertical_arm():
    s = np.zeros((1, 3))
    with pytest.raises(ValueError, match="out of reach"):
        elbow_position(s, np.array([[0.0, 0.0, 0.7]]), np.zeros(1), 0.3, 0.25, UP)
    with pytest.raises(ValueError, match="vertical"):
        elbow_position(s, np.array([[0.0, -0.4, 0.0]]), np.zeros(1), 0.3, 0.25, UP)


@settings(max_examples=50, deadline=None)
@given(case=_arm_cases())
def test_hinge_frames_make_the_elbow_a_pure_hinge(case):
    l1, l2, reach, elev, azim, phi = case
    d = float(np.clip(reach * (l1 + l2), abs(l1 - l2) + 1e-2, l1 + l2 - 1e-2))
    u = np.array([np.cos(elev) * np.cos(azim), np.sin(elev), np.cos(elev) * np.sin(azim)])
    s = np.zeros((1, 3))
    w = d * u[None]
    e = elbow_position(s, w, np.array([phi]), l1, l2, UP)
    upper, fore = hinge_frames(s, e, w)
    np.testing.assert_allclose(upper.apply([-l1, 0.0, 0.0]), e - s, atol=1e-12)
    np.testing.assert_allclose(fore.apply([-l2, 0.0, 0.0]), w - e, atol=1e-12)
    rotvec = (upper.inv() * fore).as_rotvec()
    np.testing.assert_allclose(rotvec[:, [0, 2]], 0.0, atol=1e-9)  # about local y only
    assert rotvec[0, 1] > 0  # flexion is positive about the hinge axis


def test_hand_rotation_points_local_minus_x_along_the_hand():
    direction = np.array([[0.0, -0.6, 0.8], [1.0, 0.0, 0.0]])
    hinge = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    rot = hand_rotation(direction, hinge, np.array([0.3, -0.5]))
    np.testing.assert_allclose(rot.apply([-1.0, 0.0, 0.0]), direction, atol=1e-12)
    no_roll = hand_rotation(direction, hinge, np.zeros(2))
    angle = (no_roll.inv() * rot).magnitude()
    np.testing.assert_allclose(angle, [0.3, 0.5], atol=1e-12)
    assert isinstance(rot, Rotation)


def test_fixed_phase_1_ratio_overrides_the_relation_and_stays_consistent():
    rel = (0.5, 0.95, 1.8)
    r1, r2, rd1 = solve_phase_ratios(np.array([0.8, 0.8]), rel, rel, np.zeros(2), np.zeros(2),
                                     fixed_1=np.array([0.7, np.nan]))
    assert r1[0] == 0.7 and r1[1] == pytest.approx(saturating_ratio(rd1[1], *rel), abs=1e-9)
    np.testing.assert_allclose(rd1, 2 * 0.8 * cosine_bell_fraction(r1 / (r1 + r2)), atol=1e-12)


def test_fixed_phase_2_ratio_overrides_the_relation_and_stays_consistent():
    """A Φ window that lasts to the end of the movement: R_Φ2 = 1, R_Φ1 still planted."""
    rel = (0.35, 0.8, 0.6)
    r_d = np.array([0.3, 0.3, 1.2])
    r1, r2, rd1 = solve_phase_ratios(r_d, rel, rel, np.zeros(3), np.zeros(3),
                                     fixed_2=np.array([1.0, np.nan, 1.0]))
    np.testing.assert_array_equal(r2[[0, 2]], 1.0)
    assert r2[1] == pytest.approx(saturating_ratio(2 * 0.3 - rd1[1], *rel), abs=1e-9)
    np.testing.assert_allclose(r1, saturating_ratio(rd1, *rel), atol=1e-9)
    np.testing.assert_allclose(rd1, 2 * r_d * cosine_bell_fraction(r1 / (r1 + r2)), atol=1e-12)
    both = solve_phase_ratios(r_d, rel, rel, np.zeros(3), np.zeros(3),
                              fixed_1=np.full(3, 0.7), fixed_2=np.ones(3))
    np.testing.assert_array_equal(both[0], 0.7)
    np.testing.assert_array_equal(both[1], 1.0)


# --- Fig. 8's step relations (docs/method.md §Decision thresholds) ----------------------

def test_step_ratio_and_planted_ratio_known_values():
    """A step at 1.5 from 0.45 to 0.95: r0 below (plus the scatter, clipped), r_sat exactly
    at and above (no scatter); the smooth form is the clipped saturating ratio."""
    rel = (0.45, 0.95, 1.5)
    np.testing.assert_array_equal(step_ratio([0.0, 1.49, 1.5, 3.0], *rel),
                                  [0.45, 0.45, 0.95, 0.95])
    got = planted_ratio([1.0, 1.0, 1.5, 2.0], rel, "step", [0.05, -0.4, 0.05, -0.3],
                        (0.2, 1.0))
    np.testing.assert_allclose(got, [0.5, 0.2, 0.95, 0.95], atol=1e-15)
    smooth = planted_ratio([0.75, 3.0], rel, "saturating", [0.0, 0.1], (0.2, 1.0))
    np.testing.assert_allclose(smooth, [0.45 + 0.5 * 0.5, 1.0], atol=1e-15)
    with pytest.raises(ValueError, match="unknown relation form 'smooth'"):
        planted_ratio([1.0], rel, "smooth", [0.0], (0.2, 1.0))


def _g(x: float) -> float:
    """Share of ΔΦ done in phase 1, x − sin(2πx)/(2π) (eq. 11 integrated)."""
    return x - np.sin(2 * np.pi * x) / (2 * np.pi)


@pytest.mark.parametrize(("r_d", "draw", "expected_rd1"), [
    (0.8, 0.9, 0.8),  # only below the step: x = 0.45/0.9 = 1/2, R_d1 = R_d
    (2.0, 0.0, 2 * 2.0 * _g(0.95 / 1.4)),  # only above: x = 0.95/(0.95 + 0.45)
    (1.2, 0.0, 1.2),  # both consistent: the draw picks the lower ...
    (1.2, 0.99, 2 * 1.2 * _g(0.95 / 1.4)),  # ... or the upper root
])
def test_step_relation_roots_in_closed_form(r_d, draw, expected_rd1):
    """Phase 1 a step at R_d1 = 1.5 (0.45 → 0.95), R_Φ2 fixed at 0.45. Below the step the
    root is R_d1 = 2·R_d·g(1/2) = R_d, above it 2·R_d·g(0.95/1.4) = 1.644·R_d; at R_d = 1.2
    both lie on their own side (1.2 < 1.5 ≤ 1.973) and ``root_draw`` chooses."""
    r1, r2, rd1 = solve_phase_ratios(np.array([r_d]), (0.45, 0.95, 1.5), (0.45, 0.9, 1.0),
                                     np.zeros(1), np.zeros(1), fixed_2=np.array([0.45]),
                                     forms=("step", "saturating"), root_draw=np.array([draw]))
    np.testing.assert_allclose(rd1, expected_rd1, atol=1e-12)
    assert r1[0] == (0.95 if expected_rd1 >= 1.5 else 0.45) and r2[0] == 0.45


@settings(max_examples=60, deadline=None)
@given(r_d=st.floats(0.05, 3.5), o1=st.floats(-0.1, 0.1), o2=st.floats(-0.1, 0.1),
       c1=st.floats(0.5, 2.5), c2=st.floats(0.5, 2.5), draw=st.floats(0.0, 0.999),
       form_2=st.sampled_from(["step", "saturating"]))
def test_step_solutions_obey_the_planted_relations_and_eq_7(r_d, o1, o2, c1, c2, draw,
                                                             form_2):
    """Property: whatever root is drawn, the ratios are the planted ones at the R_d1, R_d2
    they realise (off a break by more than 1e-9) and give back that R_d1 (fixed point)."""
    rel_1, rel_2 = (0.45, 0.95, c1), (0.4, 0.93, c2)
    r1, r2, rd1 = solve_phase_ratios(np.array([r_d]), rel_1, rel_2, np.array([o1]),
                                     np.array([o2]), forms=("step", form_2),
                                     root_draw=np.array([draw]))
    np.testing.assert_allclose(rd1, 2 * r_d * cosine_bell_fraction(r1 / (r1 + r2)), atol=1e-12)
    rd2 = 2 * r_d - rd1
    assume(abs(rd1[0] - c1) > 1e-9 and abs(rd2[0] - c2) > 1e-9)
    np.testing.assert_allclose(r1, planted_ratio(rd1, rel_1, "step", o1, (0.2, 1.0)),
                               atol=1e-9)
    np.testing.assert_allclose(r2, planted_ratio(rd2, rel_2, form_2, o2, (0.2, 1.0)),
                               atol=1e-9)


def test_explicit_saturating_forms_change_nothing():
    rel = (0.45, 0.95, 1.8)
    r_d = np.linspace(0.1, 3.0, 50)
    offsets = np.linspace(-0.05, 0.05, 50)
    plain = solve_phase_ratios(r_d, rel, rel, offsets, -offsets)
    explicit = solve_phase_ratios(r_d, rel, rel, offsets, -offsets,
                                  forms=("saturating", "saturating"),
                                  root_draw=np.full(50, 0.9))
    for a, b in zip(plain, explicit, strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_generator_plants_the_steps_and_the_truth_says_so():
    """Delivery with phase 1 a step at 1.2 and the whole movement at 1.6: movements with
    R_d ≥ 1.6 have R_Φ1 = R_Φ2 = 1 and Φ in every primitive of their planted HAMPs; below
    it R_Φ1 = r_sat = 0.95 exactly where R_d1 ≥ 1.2 and r0 + scatter (< 0.7) elsewhere
    (none of these trials has a late hand rotation: o_late_probability = 0)."""
    params = apply_overrides(preset("demo"), [
        "delivery.r_phi1.form=step", "delivery.r_phi1.r_d_sat=1.2",
        "delivery.whole_step_r_d=1.6", "delivery.o_late_probability=0"])
    trials = compute_participant(params, "delivery", 0, 1).trials
    whole = trials["r_d"] >= 1.6
    assert 0 < whole.sum() < whole.size
    np.testing.assert_array_equal(trials["r_phi1"][whole], 1.0)
    np.testing.assert_array_equal(trials["r_phi2"][whole], 1.0)
    assert all(all("Φ" in p for p in h.split("-")) for h in trials["hamp_whole"][whole])
    above = ~whole & (trials["r_d1"] >= 1.2)
    assert above.any() and (~whole & ~above).any()
    np.testing.assert_array_equal(trials["r_phi1"][above], 0.95)
    assert np.all(trials["r_phi1"][~whole & ~above] < 0.7)
    relations = task_truth(params.delivery, [], "delivery")["r_phi_relations"]
    assert relations["1"]["relation_form"] == "step" and relations["1"]["decision_r_d"] == 1.2
    assert relations["whole"]["decision_r_d"] == 1.6 and "relation_form" not in relations["2"]
    planted = planted_parameters(params)["delivery"]
    assert planted["r_phi1"]["form"] == "step" and planted["whole_step_r_d"] == 1.6
    default = planted_parameters(preset("demo"))
    assert "form" not in default["delivery"]["r_phi1"]
    assert "whole_step_r_d" not in default["pickup"]


@pytest.mark.parametrize(("assignment", "message"), [
    ("pickup.r_phi2.form=smooth", "pickup.r_phi2.form must be one of saturating, step"),
    ("delivery.whole_step_r_d=-1", "delivery.whole_step_r_d must be >= 0"),
])
def test_bad_step_settings_are_refused(assignment, message):
    with pytest.raises(ConfigError, match=message):
        apply_overrides(preset("demo"), [assignment])
