"""Zero-lag filter and the three speeds: known answers, short trials, bad cutoffs."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.kinematics.signals import (
    angular_speed,
    fill_gaps,
    linear_speed,
    lowpass_zero_lag,
    scalar_speed,
)

DT = 1 / 120
BUTTER = (6.0, 4)  # cutoff_hz, order: the [filter] defaults


def test_filter_keeps_slow_signal_without_lag_and_removes_fast() -> None:
    t = np.arange(600) * DT
    slow = np.sin(2 * np.pi * 0.5 * t)
    fast = 0.2 * np.sin(2 * np.pi * 30 * t)
    out = lowpass_zero_lag(slow + fast, DT, *BUTTER)
    np.testing.assert_allclose(out[60:-60], slow[60:-60], atol=2e-3)  # no lag, noise gone
    assert np.argmax(out[:240]) == np.argmax(slow[:240])  # peak at the same frame


def test_filter_leaves_constant_and_the_inside_of_a_ramp() -> None:
    x = np.stack([np.full(200, 3.0), np.linspace(0, 1, 200)], axis=1)
    out = lowpass_zero_lag(x, DT, *BUTTER)
    np.testing.assert_allclose(out[:, 0], 3.0, atol=1e-9)
    # odd padding continues the ramp; the start-up transient (5e-4 at the first frame)
    # rings down below 1e-5 of the ramp height 50 frames (0.4 s) from the ends
    np.testing.assert_allclose(out[50:-50, 1], x[50:-50, 1], atol=1e-5)


@pytest.mark.parametrize("n", [0, 1, 2, 3, 10])
def test_short_trials_are_filtered_without_error(n) -> None:
    x = np.linspace(0, 1, n)
    out = lowpass_zero_lag(x, DT, *BUTTER)
    assert out.shape == (n,) and np.isfinite(out).all()


def test_cutoff_above_nyquist_is_refused() -> None:
    with pytest.raises(ValueError, match="Nyquist"):
        lowpass_zero_lag(np.zeros(100), 1 / 10, *BUTTER)


def test_no_cutoff_passes_through() -> None:
    x = np.random.default_rng(0).normal(size=30)
    np.testing.assert_array_equal(lowpass_zero_lag(x, DT, None, 4), x)


def test_uniform_linear_motion_speed() -> None:
    t = np.arange(100) * DT
    p = np.stack([0.3 * t, 0.4 * t, np.zeros_like(t)], axis=1)  # 0.5 m/s
    np.testing.assert_allclose(linear_speed(p, DT), 0.5, atol=1e-12)
    np.testing.assert_allclose(scalar_speed(-2.0 * t, DT), 2.0, atol=1e-12)


def test_constant_angular_velocity() -> None:
    t = np.arange(120) * DT
    r = Rotation.from_rotvec(np.outer(1.5 * t, [0, 0.6, 0.8]))  # 1.5 rad/s
    q = np.roll(r.as_quat(), 1, axis=1)
    np.testing.assert_allclose(angular_speed(q, DT), 1.5, atol=1e-9)
    assert angular_speed(q[:1], DT).tolist() == [0.0]


def test_fill_gaps() -> None:
    np.testing.assert_allclose(fill_gaps(np.array([np.nan, 1.0, np.nan, 3.0, np.nan])),
                               [1, 1, 2, 3, 3])
    assert np.isnan(fill_gaps(np.full(3, np.nan))).all()


def _butterworth_zero_lag_gain(f_hz: float, fc_hz: float, fs_hz: float, order: int) -> float:
    """Amplitude gain of a forward–backward digital Butterworth low-pass at ``f_hz``.

    The analog Butterworth |H(jΩ)|² = 1/(1 + (Ω/Ωc)^2n) mapped by the bilinear transform
    Ω = (2/T) tan(ω/2), ω = 2πf/fs, with the cutoff pre-warped (Oppenheim & Schafer,
    Discrete-Time Signal Processing, 3rd ed., §7.2.2 "The bilinear transformation" and its
    Butterworth design example): |H(f)|² = 1/(1 + (tan(πf/fs)/tan(πfc/fs))^2n). Filtering
    forward then backward multiplies the magnitude twice, so the amplitude gain is |H|².
    (scipy.signal.butter(..., fs=fs) pre-warps the same way: its sosfreqz |H|² agrees with
    this to 1e-15 at 1–50 Hz for 4th order, 6 Hz, 120 Hz.)
    """
    ratio = np.tan(np.pi * f_hz / fs_hz) / np.tan(np.pi * fc_hz / fs_hz)
    return float(1.0 / (1.0 + ratio ** (2 * order)))


@pytest.mark.parametrize(("f_hz", "expected_gain"), [(6.0, 0.500), (9.0, 0.035)])
def test_filter_gain_pins_the_cutoff(f_hz, expected_gain) -> None:
    """A sine at 6 Hz (the cutoff) comes out at half its amplitude, one at 9 Hz at 3.5 %.

    20 s at 120 Hz; the amplitude and phase are least-squares fitted on the middle 10 s
    (an integer number of periods, start-up transients long gone). Tolerance 1e-3 on the
    gain (the fitted gain is within 1e-15 of the closed form; a cutoff designed at 12 Hz
    gives 0.997 and 0.918).
    """
    fs = 1.0 / DT
    gain = _butterworth_zero_lag_gain(f_hz, BUTTER[0], fs, BUTTER[1])
    assert gain == pytest.approx(expected_gain, abs=5e-4)  # the closed form, rounded
    t = np.arange(2400) * DT
    out = lowpass_zero_lag(np.sin(2 * np.pi * f_hz * t), DT, *BUTTER)
    mid = slice(600, 1800)
    basis = np.stack([np.sin(2 * np.pi * f_hz * t[mid]), np.cos(2 * np.pi * f_hz * t[mid])], 1)
    (a_sin, a_cos), *_ = np.linalg.lstsq(basis, out[mid], rcond=None)
    assert np.hypot(a_sin, a_cos) == pytest.approx(gain, abs=1e-3)
    assert abs(a_cos) < 1e-3  # zero lag: no phase shift


def test_angular_speed_of_an_accelerating_turn_at_the_ends_and_inside() -> None:
    """θ(t) = 40 t² about z: the end frames take the angle to their neighbour over Δt,
    the interior frames the angle from i−1 to i+1 over 2Δt (closed form, 1e-12 rad/s)."""
    dt, n = 1 / 120, 30
    theta = 40.0 * (np.arange(n) * dt) ** 2
    q = np.stack([np.cos(theta / 2), 0 * theta, 0 * theta, np.sin(theta / 2)], axis=1)
    speed = angular_speed(q, dt)
    assert abs(speed[0] - (theta[1] - theta[0]) / dt) < 1e-12
    assert abs(speed[-1] - (theta[-1] - theta[-2]) / dt) < 1e-12
    np.testing.assert_allclose(speed[1:-1], (theta[2:] - theta[:-2]) / (2 * dt), atol=1e-12)
    two = angular_speed(q[:2], dt)
    np.testing.assert_allclose(two, [(theta[1] - theta[0]) / dt] * 2, atol=1e-12)
