"""Cosine bell (eq. 11–12) and minimum jerk (eq. 13): progress, speed, cuts, peak time."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.domain.profiles import (
    COSINE_BELL,
    MINIMUM_JERK,
    PROFILES,
    cosine_bell_cut_fraction,
    cosine_bell_progress,
    cosine_bell_speed,
    minimum_jerk_cut_fraction,
    minimum_jerk_position,
    minimum_jerk_progress,
    minimum_jerk_speed,
    normalised_time,
    orientation_profile,
    peak_time_s,
    swivel_profile,
    unit_speed_shape,
)


def test_minimum_jerk_speed_peaks_at_15_8_of_the_mean_speed_at_half_time():
    # closed form: 30 τ²(1 − τ)² at τ = 1/2 is 30/16 = 1.875 (A/T the mean speed)
    t0, T, A = 0.3, 1.2, 0.4
    assert minimum_jerk_speed(t0 + T / 2, t0, T, A) == pytest.approx(1.875 * A / T, rel=1e-12)
    t = np.linspace(t0, t0 + T, 24001)
    v = minimum_jerk_speed(t, t0, T, A)
    assert t[np.argmax(v)] == pytest.approx(t0 + peak_time_s(T), abs=T / 24000)
    assert peak_time_s(T) == T / 2
    # outside the movement the hand rests; the area is the path length (trapezoid, 1e-7)
    assert minimum_jerk_speed(np.array([t0 - 0.1, t0 + T + 0.1]), t0, T, A).tolist() == [0, 0]
    assert np.trapezoid(v, t) == pytest.approx(A, rel=1e-7)


def test_cosine_bell_is_above_half_its_peak_for_exactly_half_its_duration():
    # (1 − cos 2πx)/2 > 1/2 ⟺ cos 2πx < 0 ⟺ x ∈ (1/4, 3/4)
    assert 1.0 - 2.0 * cosine_bell_cut_fraction(0.5) == pytest.approx(0.5, abs=1e-15)
    t0, T, A = 0.1, 0.8, 0.6
    t = np.linspace(t0, t0 + T, 80001)
    v = cosine_bell_speed(t, t0, T, A)
    assert v.max() == pytest.approx(2.0 * A / T, rel=1e-12)  # peak 2A/T at T/2
    # fraction of samples above half the peak: 1/2 to within one sample spacing
    assert np.mean(v > 0.5 * v.max()) == pytest.approx(0.5, abs=2 / t.size)
    assert np.trapezoid(v, t) == pytest.approx(A, rel=1e-9)


def test_cut_fractions_at_the_usual_5_percent_threshold():
    # 1 − 2τ_k of minimum jerk and 1 − arccos(0.9)/π of the bell, to 4 digits
    assert 1 - 2 * minimum_jerk_cut_fraction(0.05) == pytest.approx(0.8811, abs=1e-4)
    assert 1 - 2 * cosine_bell_cut_fraction(0.05) == pytest.approx(0.8564, abs=1e-4)
    assert minimum_jerk_cut_fraction(1.0) == pytest.approx(0.5, abs=1e-15)
    assert cosine_bell_cut_fraction(1.0) == pytest.approx(0.5, abs=1e-15)
    assert minimum_jerk_cut_fraction(0.0) == 0.0 and cosine_bell_cut_fraction(0.0) == 0.0


@settings(max_examples=100, deadline=None)
@given(k=st.floats(1e-6, 1.0))
def test_the_speed_at_the_cut_fraction_is_k_times_the_peak(k):
    # tolerance: sqrt and arccos near k = 1 lose precision: 1e-9 relative to the peak
    tau = float(minimum_jerk_cut_fraction(k))
    v = minimum_jerk_speed(np.array([tau, 1 - tau, 0.5]), 0.0, 1.0, 1.0)
    np.testing.assert_allclose(v[:2] / v[2], k, atol=1e-9)
    x = float(cosine_bell_cut_fraction(k))
    b = cosine_bell_speed(np.array([x, 1 - x, 0.5]), 0.0, 1.0, 1.0)
    np.testing.assert_allclose(b[:2] / b[2], k, atol=1e-9)


def test_progress_known_values():
    x = np.array([-0.5, 0.0, 0.25, 0.5, 0.75, 1.0, 1.5])
    np.testing.assert_allclose(
        cosine_bell_progress(x),
        [0.0, 0.0, 0.25 - 1 / (2 * np.pi), 0.5, 0.75 + 1 / (2 * np.pi), 1.0, 1.0], atol=1e-15)
    # 10/64 − 15/256 + 6/1024 at τ = 1/4, by symmetry 1 − that at 3/4
    np.testing.assert_allclose(minimum_jerk_progress(x),
                               [0.0, 0.0, 0.103515625, 0.5, 0.896484375, 1.0, 1.0], atol=1e-15)
    # a window [2, 4] s: halfway at 3 s
    assert cosine_bell_progress(3.0, 2.0, 2.0) == pytest.approx(0.5, abs=1e-15)
    assert minimum_jerk_progress(3.0, 2.0, 2.0) == pytest.approx(0.5, abs=1e-15)


def test_a_zero_duration_is_a_step():
    t = np.array([0.9, 1.0, 1.1])
    assert normalised_time(t, 1.0, 0.0).tolist() == [0.0, 1.0, 1.0]
    assert cosine_bell_progress(t, 1.0, 0.0).tolist() == [0.0, 1.0, 1.0]


@pytest.mark.parametrize("profile", PROFILES)
def test_speed_shapes_have_unit_area_and_their_derivative(profile):
    # tolerances: trapezoid and central differences on 20,001 points
    x = np.linspace(0.0, 1.0, 20001)
    g, dg = unit_speed_shape(profile, x)
    assert np.trapezoid(g, x) == pytest.approx(1.0, rel=1e-8)
    np.testing.assert_allclose(np.gradient(g, x)[1:-1], dg[1:-1], atol=1e-6)
    progress = cosine_bell_progress if profile == COSINE_BELL else minimum_jerk_progress
    np.testing.assert_allclose(np.gradient(progress(x), x)[1:-1], g[1:-1], atol=1e-6)


def test_unknown_profile_is_refused():
    with pytest.raises(ValueError, match="unknown speed profile"):
        unit_speed_shape("trapezoid", np.zeros(3))
    assert MINIMUM_JERK in PROFILES


ROUNDING = 32 * np.finfo(float).eps  # 4 ulps of 15, the largest term of the polynomial


@settings(max_examples=60, deadline=None)
@given(start=st.floats(-2, 2), duration=st.floats(0.05, 3.0))
def test_progress_rises_from_0_to_1(start, duration):
    t = np.linspace(start - 1, start + duration + 1, 401)
    for progress in (cosine_bell_progress, minimum_jerk_progress):
        s = progress(t, start, duration)
        # rounding: τ³(10 − 15τ + 6τ²) near τ = 1 sums terms up to 15 in size, so its value
        # can sit an ulp or two of 15 (1.8e-15 each) above 1 just before the clipped end
        assert np.all(np.diff(s) >= -ROUNDING) and s[0] == 0.0 and s[-1] == 1.0
        assert np.all((s >= 0.0) & (s <= 1.0 + ROUNDING))


def test_planner_profiles_move_between_the_end_points():
    t = np.array([0.0, 0.5, 1.0, 2.0])
    p = minimum_jerk_position(t, [0, 0, 0], [0.2, 0.4, 0.0], 2.0)
    np.testing.assert_allclose(p[[0, 2, 3]], [[0, 0, 0], [0.1, 0.2, 0.0], [0.2, 0.4, 0.0]],
                               atol=1e-15)
    phi = swivel_profile(t, 0.2, 1.0, 0.5, 1.0)
    np.testing.assert_allclose(phi, [0.2, 0.2, 0.6, 1.0], atol=1e-15)
    # a 90° turn about z: halfway along the bell (t = T/2) the turn is 45°
    o = orientation_profile(np.array([0.0, 0.5, 1.0]), [1, 0, 0, 0],
                            [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)], 1.0)
    np.testing.assert_allclose(o[1], [np.cos(np.pi / 8), 0, 0, np.sin(np.pi / 8)], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(o, axis=1), 1.0, atol=1e-15)
