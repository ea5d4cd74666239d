"""Duration laws of the paper: Fitts' law (eq. 8), R_d (eq. 7) and the R_Φ band (Fig. 6).

Units: distances A, W, ΔP, P_M in metres, angles ΔΦ, Φ_M in radians, times in seconds,
the index of difficulty in bits.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def index_of_difficulty(a_m: ArrayLike, w_m: ArrayLike) -> FloatArray:
    """Index of difficulty log2(2A/W) in bits (eq. 8), the regressor of Fitts' law.

    Parameters
    ----------
    a_m, w_m
        Movement distance A and target width W (m), broadcastable shapes.
    """
    return np.asarray(np.log2(2.0 * np.asarray(a_m, dtype=float) / np.asarray(w_m, dtype=float)))


def fitts_duration(a_s: float, b_s_per_bit: float, a_m: ArrayLike, w_m: ArrayLike
                   ) -> FloatArray:
    """Movement time T = a + b·log2(2A/W) (s) by Fitts' law (eq. 8).

    Parameters
    ----------
    a_s, b_s_per_bit
        Intercept (s) and slope (s/bit).
    a_m, w_m
        Distance A and target width W (m), broadcastable shapes.
    """
    return np.asarray(a_s + b_s_per_bit * index_of_difficulty(a_m, w_m))


def fitts_distance(a_s: float, b_s_per_bit: float, duration_s: ArrayLike, w_m: ArrayLike
                   ) -> FloatArray:
    """The distance A (m) that Fitts' law (eq. 8) gives the duration T: (W/2)·2^((T − a)/b).

    Inverse of :func:`fitts_duration` for b ≠ 0.
    """
    t = np.asarray(duration_s, dtype=float)
    return np.asarray(np.asarray(w_m, dtype=float) / 2.0 * 2.0 ** ((t - a_s) / b_s_per_bit))


def _ratio(num: ArrayLike, den: ArrayLike) -> FloatArray:
    """num/den with NaN where the denominator is not a positive number."""
    d = np.asarray(den, dtype=float)
    return np.asarray(np.asarray(num, dtype=float) / np.where(d > 0, d, np.nan))


def r_d(delta_phi_rad: ArrayLike, phi_m_rad: ArrayLike, delta_p_m: ArrayLike,
        p_m_m: ArrayLike) -> FloatArray:
    """R_d = (ΔΦ/Φ_M)/(ΔP/P_M) (eq. 7), the relative swivel change per relative hand path.

    Parameters
    ----------
    delta_phi_rad, phi_m_rad
        Swivel-angle change ΔΦ and the range Φ_M (rad; the largest ΔΦ of the participant's
        trials of the task).
    delta_p_m, p_m_m
        Hand path ΔP and its range P_M (m), likewise.

    Returns
    -------
    ndarray
        R_d (dimensionless), broadcast shape; NaN where Φ_M, P_M or ΔP/P_M is not a positive
        number (R_d is undefined there).
    """
    return _ratio(_ratio(delta_phi_rad, phi_m_rad), _ratio(delta_p_m, p_m_m))


def band_value(r_d_value: float, knots: ArrayLike, values: ArrayLike) -> float:
    """A quantile curve of the R_Φ band (Fig. 6) at R_d: linear between knots, constant beyond.

    Parameters
    ----------
    r_d_value
        R_d (eq. 7).
    knots, values
        The band's knots in R_d (increasing) and the curve's R_Φ there, same length.
    """
    return float(np.interp(r_d_value, np.asarray(knots, dtype=np.float64),
                           np.asarray(values, dtype=np.float64)))


def band_interval(r_d_value: float, knots: ArrayLike, lo: ArrayLike, hi: ArrayLike
                  ) -> tuple[float, float]:
    """[lo, hi] of R_Φ at R_d (the range eq. 9–10 draw R_Φk from), by :func:`band_value`."""
    low, high = band_value(r_d_value, knots, lo), band_value(r_d_value, knots, hi)
    return min(low, high), max(low, high)
