"""Speed profiles of the primitives (paper eq. 11–13) and the planner's profiles built on them.

- Φ and O (eq. 11–12): a cosine bell. Over a duration T the speed is
  ``(A/T)(1 − cos 2πx)``, x = (t − t0)/T ∈ [0, 1], A the whole change (the paper's A_Φ/2 is
  this A/T); its progress is ``s = x − sin(2πx)/(2π)``.
- P (eq. 13): minimum jerk, speed ``(A/T)·30τ²(1 − τ)²``, progress ``10τ³ − 15τ⁴ + 6τ⁵``.
  The printed eq. 13 reads ``(P0 − Pf)(60τ³ − 30τ⁴ − 30τ²)/T_p``, which is the minimum-jerk
  speed ``(Pf − P0)(30τ² − 60τ³ + 30τ⁴)/T_p`` with its signs garbled; the latter is used.

Both speeds are symmetric with their peak at half the duration (so phase 1 of a minimum-jerk
P lasts T/2), the minimum-jerk peak being 15/8·A/T and the bell's 2·A/T. A threshold at k·peak
cuts a fraction off each end of a profile (:func:`minimum_jerk_cut_fraction`,
:func:`cosine_bell_cut_fraction`). Times in s, the change A in the element's unit (m, rad).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

#: profile names (``pipeline.stages.movements.fit_speed_profile``)
MINIMUM_JERK, COSINE_BELL = "minimum_jerk", "cosine_bell"
PROFILES: tuple[str, ...] = (MINIMUM_JERK, COSINE_BELL)
#: peak speed time of either profile as a fraction of its duration
PEAK_FRACTION = 0.5


def normalised_time(t_s: ArrayLike, start_s: float = 0.0, duration_s: float = 1.0
                    ) -> FloatArray:
    """Normalised time x = (t − start)/duration in [0, 1]; a step at ``start`` if duration ≤ 0."""
    t = np.asarray(t_s, dtype=np.float64)
    if duration_s <= 0.0:
        return np.where(t >= start_s, 1.0, 0.0)
    return np.asarray(np.clip((t - start_s) / duration_s, 0.0, 1.0), dtype=np.float64)


def peak_time_s(duration_s: float) -> float:
    """Time of the peak speed after the onset (s): T/2 for either profile (T1 of eq. 9)."""
    return duration_s / 2.0


# --- progress ---------------------------------------------------------------------------

def cosine_bell_progress(t_s: ArrayLike, start_s: float = 0.0, duration_s: float = 1.0
                         ) -> FloatArray:
    """Progress s ∈ [0, 1] of a cosine-bell speed (eq. 11–12): x − sin(2πx)/(2π).

    Parameters
    ----------
    t_s
        Times (s), any shape; with the defaults, x itself.
    start_s, duration_s
        The bell's onset and duration (s); 0 before, 1 after it.
    """
    x = normalised_time(t_s, start_s, duration_s)
    return np.asarray(x - np.sin(2.0 * np.pi * x) / (2.0 * np.pi), dtype=np.float64)


def minimum_jerk_progress(t_s: ArrayLike, start_s: float = 0.0, duration_s: float = 1.0
                          ) -> FloatArray:
    """Progress s ∈ [0, 1] of a minimum-jerk movement (eq. 13): 10τ³ − 15τ⁴ + 6τ⁵.

    Parameters
    ----------
    t_s
        Times (s), any shape; with the defaults, τ itself.
    start_s, duration_s
        Onset and duration (s); 0 before, 1 after the movement.
    """
    tau = normalised_time(t_s, start_s, duration_s)
    return np.asarray(tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2), dtype=np.float64)


# --- speed ------------------------------------------------------------------------------

def minimum_jerk_shape(x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Unit-area minimum-jerk speed g(x) = 30x²(1 − x)² on x ∈ [0, 1] and dg/dx (eq. 13)."""
    return 30.0 * x**2 * (1.0 - x) ** 2, 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)


def cosine_bell_shape(x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Unit-area cosine-bell speed g(x) = 1 − cos 2πx on x ∈ [0, 1] and dg/dx (eq. 11–12)."""
    return 1.0 - np.cos(2.0 * np.pi * x), 2.0 * np.pi * np.sin(2.0 * np.pi * x)


def unit_speed_shape(profile: str, x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """g(x) and dg/dx of ``profile`` (:data:`MINIMUM_JERK` or :data:`COSINE_BELL`).

    The speed of a profile of duration T and change A is (A/T)·g((t − t0)/T); x is expected
    in [0, 1] (clip it: g and dg/dx vanish at both ends).

    Raises
    ------
    ValueError
        For an unknown profile name.
    """
    if profile == MINIMUM_JERK:
        return minimum_jerk_shape(x)
    if profile == COSINE_BELL:
        return cosine_bell_shape(x)
    raise ValueError(f"unknown speed profile {profile!r}")


def minimum_jerk_speed(t_s: ArrayLike, t0_s: float, T_s: float, A_m: float) -> FloatArray:
    """Speed of a minimum-jerk movement (derivative of eq. 13's position profile).

    Parameters
    ----------
    t_s
        Times (s), any shape.
    t0_s, T_s, A_m
        Onset (s), duration (s, > 0) and path length (m).

    Returns
    -------
    ndarray
        Speed (m/s), ``(A/T)·30τ²(1 − τ)²`` inside the movement, 0 outside; the peak is
        15/8·A/T at τ = 1/2.
    """
    tau = np.clip((np.asarray(t_s, dtype=np.float64) - t0_s) / T_s, 0.0, 1.0)
    return np.asarray(A_m / T_s * 30.0 * tau**2 * (1.0 - tau) ** 2, dtype=np.float64)


def cosine_bell_speed(t_s: ArrayLike, t0_s: float, T_s: float, A: float) -> FloatArray:
    """Speed of a cosine-bell change (eq. 11–12).

    Parameters
    ----------
    t_s
        Times (s), any shape.
    t0_s, T_s, A
        Onset (s), duration (s, > 0) and the whole change (rad, or m).

    Returns
    -------
    ndarray
        Speed (A/T)(1 − cos 2πx) inside the window, 0 outside (rad/s); the peak is 2·A/T at
        x = 1/2.
    """
    x = np.clip((np.asarray(t_s, dtype=np.float64) - t0_s) / T_s, 0.0, 1.0)
    return np.asarray(A / T_s * (1.0 - np.cos(2.0 * np.pi * x)), dtype=np.float64)


# --- threshold cuts ---------------------------------------------------------------------

def minimum_jerk_cut_fraction(k: float | FloatArray) -> FloatArray:
    """Fraction τ_k of a minimum-jerk movement's duration below k·peak speed at each end.

    Solves 16 τ²(1 − τ)² = k (the speed normalised to its peak) for τ < 1/2:
    τ_k = (1 − √(1 − √k))/2, so the fraction above k·peak is 1 − 2τ_k (≈ 0.881 at k = 0.05).
    """
    k_ = np.asarray(k, dtype=np.float64)
    return np.asarray((1.0 - np.sqrt(1.0 - np.sqrt(k_))) / 2.0)


def cosine_bell_cut_fraction(k: float | FloatArray) -> FloatArray:
    """Fraction x_k of a cosine bell's duration below k·peak speed at each end (eq. 11–12).

    The bell (1 − cos 2πx)/2 exceeds k for x ∈ (x_k, 1 − x_k), x_k = arccos(1 − 2k)/(2π),
    so the fraction above k is 1 − arccos(1 − 2k)/π (≈ 0.856 at k = 0.05, 1/2 at k = 1/2).
    """
    k_ = np.asarray(k, dtype=np.float64)
    return np.asarray(np.arccos(1.0 - 2.0 * k_) / (2.0 * np.pi))


# --- the planner's profiles -------------------------------------------------------------

def minimum_jerk_position(t_s: ArrayLike, p0_m: ArrayLike, pf_m: ArrayLike,
                          duration_s: float) -> FloatArray:
    """P(t) from P0 to Pf (m) over [0, duration_s] by eq. 13; shape (N, 3)."""
    p0, pf = np.asarray(p0_m, dtype=np.float64), np.asarray(pf_m, dtype=np.float64)
    s = minimum_jerk_progress(t_s, 0.0, duration_s)
    return np.asarray(p0 + s[:, None] * (pf - p0), dtype=np.float64)


def swivel_profile(t_s: ArrayLike, phi0_rad: float, phif_rad: float, onset_s: float,
                   duration_s: float) -> FloatArray:
    """Φ(t) (rad): a cosine-bell change from Φ0 to Φf in [onset, onset + duration] (eq. 11)."""
    s = cosine_bell_progress(t_s, onset_s, duration_s)
    return np.asarray(phi0_rad + s * (phif_rad - phi0_rad), dtype=np.float64)


def orientation_profile(t_s: ArrayLike, o0_wxyz: ArrayLike, of_wxyz: ArrayLike,
                        duration_s: float) -> FloatArray:
    """O(t) as unit quaternions w, x, y, z (N, 4): slerp along a cosine bell (eq. 12).

    ``O(s) = sin((1 − s)θ)/sin θ · O0 + sin(sθ)/sin θ · Of`` with cos θ = |O0·Of| (Of's sign
    taken on O0's hemisphere, the shorter way), s the bell progress over [0, duration_s].
    The result starts at ``o0_wxyz`` as given and is sign-continuous.
    """
    o0 = np.asarray(o0_wxyz, dtype=np.float64)
    of = np.asarray(of_wxyz, dtype=np.float64)
    o0, of = o0 / np.linalg.norm(o0), of / np.linalg.norm(of)
    dot = float(np.dot(o0, of))
    if dot < 0.0:
        of, dot = -of, -dot
    s = cosine_bell_progress(t_s, 0.0, duration_s)[:, None]
    theta = float(np.arccos(min(dot, 1.0)))
    if theta < 1e-9:
        return np.asarray(np.broadcast_to(o0, (s.shape[0], 4)).copy(), dtype=np.float64)
    out = (np.sin((1.0 - s) * theta) * o0 + np.sin(s * theta) * of) / np.sin(theta)
    return np.asarray(out / np.linalg.norm(out, axis=1, keepdims=True), dtype=np.float64)
