"""Zero-lag low-pass filtering and the hand, swivel and orientation speeds (vectorised)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfiltfilt

from pipeline.kinematics.rotations import rotation_angle_between

FloatArray = NDArray[np.float64]


@lru_cache(maxsize=32)
def _butter_sos(order: int, cutoff_hz: float, rate_hz: float) -> FloatArray:
    """Second-order sections of a Butterworth low-pass (cached: designed once per setting)."""
    sos = butter(order, cutoff_hz, btype="low", fs=rate_hz, output="sos")
    sos.setflags(write=False)
    return np.asarray(sos, dtype=np.float64)


def lowpass_zero_lag(signal: FloatArray, frame_time_s: float, cutoff_hz: float | None,
                     order: int) -> FloatArray:
    """Zero-lag Butterworth low-pass along the frame axis (forward–backward, ``sosfiltfilt``).

    The forward–backward pass doubles the effective order and cancels the phase lag. Trials
    shorter than scipy's default padding are filtered with the padding cut to ``N − 1``;
    with fewer than 2 frames, or ``cutoff_hz=None``, the signal is returned unchanged.

    Parameters
    ----------
    signal
        Shape (N,) or (N, K), finite.
    frame_time_s
        Sampling interval (s).
    cutoff_hz
        Cutoff frequency (Hz), or None for no filtering.
    order
        Order of the Butterworth design (of each pass).

    Raises
    ------
    ValueError
        When the cutoff is not below the Nyquist frequency of the recording.
    """
    x = np.asarray(signal, dtype=np.float64)
    n = x.shape[0]
    if cutoff_hz is None or n < 2:
        return x.copy()
    nyquist_hz = 0.5 / frame_time_s
    if cutoff_hz >= nyquist_hz:
        raise ValueError(f"[filter] cutoff_hz {cutoff_hz:g} Hz is not below the Nyquist "
                         f"frequency {nyquist_hz:g} Hz of this recording")
    sos = _butter_sos(order, cutoff_hz, 1.0 / frame_time_s).copy()
    # scipy's default pad length for sosfiltfilt
    default_pad = 3 * (2 * len(sos) + 1 - min(int((sos[:, 2] == 0).sum()),
                                              int((sos[:, 5] == 0).sum())))
    return np.asarray(sosfiltfilt(sos, x, axis=0, padlen=min(default_pad, n - 1)),
                      dtype=np.float64)


def fill_gaps(signal: FloatArray) -> FloatArray:
    """Linear interpolation over NaN samples (ends held at the nearest finite value), (N,).

    Returns all-NaN unchanged when no sample is finite.
    """
    x = np.asarray(signal, dtype=np.float64).copy()
    finite = np.isfinite(x)
    if finite.all() or not finite.any():
        return x
    idx = np.arange(x.size)
    x[~finite] = np.interp(idx[~finite], idx[finite], x[finite])
    return x


def linear_speed(points: FloatArray, frame_time_s: float) -> FloatArray:
    """|dP/dt| by central differences (one-sided at the ends), (N, 3) -> (N,), units/s."""
    p = np.asarray(points, dtype=np.float64)
    if p.shape[0] < 2:
        return np.zeros(p.shape[0])
    return np.asarray(np.linalg.norm(np.gradient(p, frame_time_s, axis=0), axis=1),
                      dtype=np.float64)


def scalar_speed(values: FloatArray, frame_time_s: float) -> FloatArray:
    """|dΦ/dt| by central differences (one-sided at the ends), (N,) -> (N,), units/s."""
    v = np.asarray(values, dtype=np.float64)
    if v.shape[0] < 2:
        return np.zeros(v.shape[0])
    return np.asarray(np.abs(np.gradient(v, frame_time_s)), dtype=np.float64)


def angular_speed(q_wxyz: FloatArray, frame_time_s: float) -> FloatArray:
    """Angular speed (rad/s) from consecutive orientations, (N, 4) -> (N,).

    Interior frames: the rotation angle from frame i−1 to i+1 over 2·Δt; end frames: the
    angle to the neighbour over Δt (the same stencil as :func:`numpy.gradient`).
    """
    q = np.asarray(q_wxyz, dtype=np.float64)
    n = q.shape[0]
    if n < 2:
        return np.zeros(n)
    # the pairs (i−1, i+1) of the interior, (0, 1) and (N−2, N−1): one call (row by row
    # the same angles as one call each)
    angle = rotation_angle_between(np.concatenate([q[:-2], q[:1], q[-2:-1]]),
                                   np.concatenate([q[2:], q[1:2], q[-1:]]))
    out = np.empty(n)
    out[1:-1] = angle[:-2] / (2.0 * frame_time_s)
    out[0] = angle[-2] / frame_time_s
    out[-1] = angle[-1] / frame_time_s
    return out
