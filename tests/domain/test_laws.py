"""Fitts' law (eq. 8), R_d (eq. 7) and the R_Φ band lookup (Fig. 6)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.domain.laws import (
    band_interval,
    band_value,
    fitts_distance,
    fitts_duration,
    index_of_difficulty,
    r_d,
)


def test_fitts_with_the_paper_numbers():
    # paper §5.3: a = 0.3625 s, b = 0.1325 s/bit; A = 0.4 m, W = 20 mm: ID = log2(40) bits
    assert index_of_difficulty(0.4, 0.02) == pytest.approx(math.log2(40), rel=1e-15)
    assert fitts_duration(0.3625, 0.1325, 0.4, 0.02) == pytest.approx(
        0.3625 + 0.1325 * math.log2(40), rel=1e-15)
    # 2A = W is zero bits: T = a
    assert fitts_duration(0.3625, 0.1325, 0.01, 0.02) == pytest.approx(0.3625, abs=1e-15)
    np.testing.assert_allclose(index_of_difficulty([0.04, 0.08], 0.02), [2.0, 3.0], atol=1e-15)


@settings(max_examples=100, deadline=None)
@given(a=st.floats(0.0, 1.0), b=st.floats(0.01, 0.5), dist=st.floats(0.01, 2.0),
       width=st.floats(0.005, 0.1))
def test_fitts_distance_inverts_the_duration(a, b, dist, width):
    # tolerance: exp2/log2 round trip, 1e-12 relative
    t = fitts_duration(a, b, dist, width)
    assert fitts_distance(a, b, t, width) == pytest.approx(dist, rel=1e-12)


def test_r_d_worked_values():
    # (0.5/1.0)/(0.2/0.4) = 1; (0.9/1.2)/(0.15/0.3) = 0.75/0.5 = 1.5
    np.testing.assert_allclose(r_d([0.5, 0.9], [1.0, 1.2], [0.2, 0.15], [0.4, 0.3]), [1.0, 1.5],
                               rtol=1e-15)


def test_r_d_is_undefined_without_positive_ranges_or_path():
    got = r_d([0.5, 0.5, 0.5, np.nan], [0.0, 1.0, 1.0, 1.0], [0.2, 0.2, 0.0, 0.2],
              [0.4, -1.0, 0.4, 0.4])
    assert np.isnan(got).all()


@settings(max_examples=100, deadline=None)
@given(dphi=st.floats(0.0, 2.0), phi_m=st.floats(0.01, 2.0), dp=st.floats(0.01, 1.0),
       p_m=st.floats(0.01, 1.0), k=st.floats(0.1, 10.0))
def test_r_d_depends_on_the_shares_only(dphi, phi_m, dp, p_m, k):
    # scaling a change and its range together leaves R_d unchanged (1e-12 relative)
    assert r_d(dphi * k, phi_m * k, dp, p_m) == pytest.approx(r_d(dphi, phi_m, dp, p_m),
                                                              rel=1e-12, abs=1e-300)
    assert r_d(dphi, phi_m, dp * k, p_m * k) == pytest.approx(r_d(dphi, phi_m, dp, p_m),
                                                              rel=1e-12, abs=1e-300)


def test_band_lookup_is_linear_between_knots_and_constant_beyond():
    knots, lo, hi = [0.0, 1.0, 2.0], [0.2, 0.6, 0.8], [0.4, 0.9, 1.0]
    assert band_value(0.5, knots, lo) == pytest.approx(0.4, abs=1e-15)
    assert band_value(1.5, knots, lo) == pytest.approx(0.7, abs=1e-15)
    assert band_value(-3.0, knots, lo) == 0.2 and band_value(9.0, knots, lo) == 0.8
    assert band_interval(0.5, knots, lo, hi) == pytest.approx((0.4, 0.65), abs=1e-15)
    # curves given the other way round still give [lower, upper]
    assert band_interval(0.5, knots, hi, lo) == pytest.approx((0.4, 0.65), abs=1e-15)


def test_fitts_distance_widens_float32_durations_before_the_arithmetic():
    # A = (W/2)·2^((T − a)/b) at the float32 durations' exact float64 values, to 1e-13
    # relative; float32 arithmetic would be off by ~1e-7 (the float32 epsilon)
    t32 = np.array([0.5, 0.7], dtype=np.float32)
    a, b, w = 0.3, 0.1, 0.02
    got = fitts_distance(a, b, t32, w)
    assert got.dtype == np.float64
    np.testing.assert_allclose(got, [w / 2 * 2.0 ** ((float(t) - a) / b) for t in t32],
                               rtol=1e-13)
