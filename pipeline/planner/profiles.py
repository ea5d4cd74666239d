"""Primitive profiles of the planner (paper eq. 11–13), as normalised progress s ∈ [0, 1].

- Φ and O (eq. 11–12): the speed is a cosine bell ``(A/2)(1 − cos(2πt/T))`` with
  ``A = 2Δ/T``; integrated, the progress is ``s = x − sin(2πx)/(2π)``, x = t/T.
- P (eq. 13): the minimum-jerk profile, progress ``10τ³ − 15τ⁴ + 6τ⁵``. The printed eq. 13
  reads ``(P0 − Pf)(60τ³ − 30τ⁴ − 30τ²)/T_p``, which is the minimum-jerk speed
  ``(Pf − P0)(30τ² − 60τ³ + 30τ⁴)/T_p`` with its signs garbled; the latter is used. Its
  peak speed is at τ = 1/2, so phase 1 of a symmetric minimum-jerk P lasts T/2.
- O between two unit quaternions moves along the great circle (slerp) with a bell progress.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def _window(t_s: ArrayLike, start_s: float, duration_s: float) -> FloatArray:
    t = np.asarray(t_s, dtype=np.float64)
    if duration_s <= 0.0:
        return np.where(t >= start_s, 1.0, 0.0)
    return np.asarray(np.clip((t - start_s) / duration_s, 0.0, 1.0), dtype=np.float64)


def bell_progress(t_s: ArrayLike, start_s: float, duration_s: float) -> FloatArray:
    """Progress of a cosine-bell speed profile (eq. 11–12): 0 before, 1 after the window."""
    x = _window(t_s, start_s, duration_s)
    return np.asarray(x - np.sin(2.0 * np.pi * x) / (2.0 * np.pi), dtype=np.float64)


def minimum_jerk_progress(t_s: ArrayLike, start_s: float, duration_s: float) -> FloatArray:
    """Progress ``10τ³ − 15τ⁴ + 6τ⁵`` of the minimum-jerk profile (eq. 13)."""
    tau = _window(t_s, start_s, duration_s)
    return np.asarray(tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2), dtype=np.float64)


def minimum_jerk_position(t_s: ArrayLike, p0_m: ArrayLike, pf_m: ArrayLike,
                          duration_s: float) -> FloatArray:
    """P(t) from P0 to Pf (m) over [0, duration_s] by eq. 13; shape (N, 3)."""
    p0, pf = np.asarray(p0_m, dtype=np.float64), np.asarray(pf_m, dtype=np.float64)
    s = minimum_jerk_progress(t_s, 0.0, duration_s)
    return np.asarray(p0 + s[:, None] * (pf - p0), dtype=np.float64)


def swivel_profile(t_s: ArrayLike, phi0_rad: float, phif_rad: float, onset_s: float,
                   duration_s: float) -> FloatArray:
    """Φ(t) (rad): a cosine-bell change from Φ0 to Φf in [onset, onset + duration] (eq. 11)."""
    s = bell_progress(t_s, onset_s, duration_s)
    return np.asarray(phi0_rad + s * (phif_rad - phi0_rad), dtype=np.float64)


def orientation_profile(t_s: ArrayLike, o0_wxyz: ArrayLike, of_wxyz: ArrayLike,
                        duration_s: float) -> FloatArray:
    """O(t) as unit quaternions w, x, y, z (N, 4): slerp along a cosine bell (eq. 12).

    ``O(s) = sin((1 − s)θ)/sin θ · O0 + sin(sθ)/sin θ · Of`` with cos θ = |O0·Of| (Of's sign
    taken on O0's hemisphere, the shorter way), s the bell progress. The result starts at
    ``o0_wxyz`` as given and is sign-continuous.
    """
    o0 = np.asarray(o0_wxyz, dtype=np.float64)
    of = np.asarray(of_wxyz, dtype=np.float64)
    o0, of = o0 / np.linalg.norm(o0), of / np.linalg.norm(of)
    dot = float(np.dot(o0, of))
    if dot < 0.0:
        of, dot = -of, -dot
    s = bell_progress(t_s, 0.0, duration_s)[:, None]
    theta = float(np.arccos(min(dot, 1.0)))
    if theta < 1e-9:
        return np.asarray(np.broadcast_to(o0, (s.shape[0], 4)).copy(), dtype=np.float64)
    out = (np.sin((1.0 - s) * theta) * o0 + np.sin(s * theta) * of) / np.sin(theta)
    return np.asarray(out / np.linalg.norm(out, axis=1, keepdims=True), dtype=np.float64)
