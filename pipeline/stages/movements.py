"""Movement window and phases of each trial (paper §2.2, §3.1; docs/method.md §Movement window).

The movement runs from t0 to t0 + T. A plain threshold on the fingertip speed (5 % of its
peak) keeps only ~88.1 % of a minimum-jerk movement, so the window is made consistent with
the planner's own profile (eq. 13): the speed of a minimum-jerk reach of amplitude A is

    v(t) = (A / T) · 30 τ² (1 − τ)²,   τ = (t − t0) / T ∈ [0, 1],   0 outside,

and ``window_method = "fit"`` fits (t0, T, A) to the measured speed by least squares
(``scipy.optimize.least_squares``), started from the analytically corrected threshold window
(``"corrected"``: the crossings of k·peak lie at τ_k = (1 − √(1 − √k)) / 2 and 1 − τ_k;
the profiles are those of :mod:`pipeline.domain.profiles`).
Phase 1 ends at the peak fingertip speed: T1 = t_peak − t0, T2 = T − T1, with t_peak
the vertex of a least-squares parabola through the measured speed around its fastest frame.

Every trial gets a row; trials whose movement cannot be measured carry a status and a reason:
``too_few_frames``, ``no_movement`` (peak speed below the floor), ``no_peak`` (the speed is
highest at the first or last frame: the peak is not inside the recording), ``incomplete``
(the movement has begun before the recording starts or has not ended when it stops).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.signal import savgol_coeffs

from pipeline import tables
from pipeline.config import MovementConfig
from pipeline.domain.profiles import MINIMUM_JERK, minimum_jerk_cut_fraction, unit_speed_shape
from pipeline.stages.base import Input, Stage

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: arm_frames columns this stage reads
FRAME_COLUMNS = ("trial_id", "frame", "t_s", "f_x", "f_y", "f_z", "phi_rad", "p_speed_mps")
#: trials columns this stage reads
TRIAL_COLUMNS = ("trial_id", "participant", "task", "target_width_m", "status")


# --- grouped-array helpers shared by the analysis stages ----------------------------------

def group_starts(codes: IntArray) -> IntArray:
    """First index of each run of equal consecutive ``codes`` (rows sorted by group)."""
    codes = np.asarray(codes)
    if codes.size == 0:
        return np.zeros(0, dtype=np.intp)
    return np.flatnonzero(np.r_[True, codes[1:] != codes[:-1]])


def stacked_time(t_s: FloatArray, codes: IntArray) -> tuple[FloatArray, float]:
    """Times of many trials on one increasing axis: ``t + code · span``.

    Lets ``np.interp`` / ``np.searchsorted`` work on all trials at once; ``span`` exceeds
    every trial's time range so trials never overlap.
    """
    if t_s.size == 0:
        return t_s.astype(np.float64), 1.0
    span = float(np.nanmax(t_s) - np.nanmin(t_s)) + 10.0
    return t_s + codes * span, span


def _interp_stacked(query_s: FloatArray, query_codes: IntArray, tt: FloatArray, span: float,
                    first_s: FloatArray, last_s: FloatArray,
                    values: FloatArray) -> FloatArray:
    """Linear interpolation of per-frame ``values`` at per-trial times (clipped per trial)."""
    q = np.clip(query_s, first_s, last_s) + query_codes * span
    if values.ndim == 1:
        return np.interp(q, tt, values)
    return np.stack([np.interp(q, tt, values[:, j]) for j in range(values.shape[1])], axis=1)


# --- the window ------------------------------------------------------------------------

def fit_speed_profile(t_s: FloatArray, speed: FloatArray, start: tuple[float, float, float],
                      profile: str = MINIMUM_JERK) -> tuple[float, float, bool]:
    """Least-squares fit of a speed profile (A/T)·g((t − t0)/T) to one run of samples.

    Parameters
    ----------
    t_s, speed
        Sample times (s) and speeds (m/s or rad/s), shape (N,), N >= 4.
    start
        Initial (t0, T, A): onset (s), duration (s), area under the speed (m or rad).
    profile
        ``"minimum_jerk"`` (eq. 13, g = 30x²(1 − x)²) or ``"cosine_bell"`` (eq. 11–12,
        g = 1 − cos 2πx): :func:`pipeline.domain.profiles.unit_speed_shape`.

    Returns
    -------
    tuple
        Fitted t0 (s), T (s), and whether the fit converged to a finite, positive T.
        (``scipy.optimize.least_squares``, Levenberg–Marquardt, analytic Jacobian.)
    """

    def residuals(p: FloatArray) -> FloatArray:
        g, _ = unit_speed_shape(profile, np.clip((t_s - p[0]) / p[1], 0.0, 1.0))
        return p[2] / p[1] * g - speed

    def jacobian(p: FloatArray) -> FloatArray:
        t0, T, A = p
        x = np.clip((t_s - t0) / T, 0.0, 1.0)
        g, dg = unit_speed_shape(profile, x)
        return np.stack([-A / T**2 * dg, -A / T**2 * (g + x * dg), g / T], axis=1)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        result = least_squares(residuals, np.asarray(start, dtype=np.float64), jac=jacobian,
                               method="lm")
    t0, T, _ = result.x
    ok = bool(result.success) and bool(np.isfinite(result.x).all()) and T > 0
    return float(t0), float(T), ok


def compute_movements(frames: pd.DataFrame, trials: pd.DataFrame,
                      config: MovementConfig) -> pd.DataFrame:
    """Movement window, phases and end-point quantities of every trial (method.md §Movement window).

    Parameters
    ----------
    frames
        ``arm_frames`` rows (at least :data:`FRAME_COLUMNS`) of the trials, filtered speeds.
    trials
        ``trial_id, participant, task, target_width_m`` of the trials to analyse.
    config
        The ``[movement]`` section.

    Returns
    -------
    DataFrame
        One row per trial, columns :data:`pipeline.tables.MOVEMENTS_COLUMNS`; times in the
        recording's clock (s), positions in metres, Φ in radians. ΔΦ = |Φ(t0+T) − Φ(t0)|,
        ΔP = |P(t0+T) − P(t0)| = A, per phase with Φ(t0+T1), P(t0+T1).
    """
    frames = frames.sort_values(["trial_id", "frame"], kind="stable").reset_index(drop=True)
    ids = trials["trial_id"].to_numpy()
    lookup = pd.Index(ids)
    codes = lookup.get_indexer(frames["trial_id"])
    keep = codes >= 0
    frames = frames.loc[keep].reset_index(drop=True)
    codes = codes[keep]
    n_trials = len(ids)

    t = frames["t_s"].to_numpy(np.float64)
    v = np.nan_to_num(frames["p_speed_mps"].to_numpy(np.float64), nan=0.0)
    pos = frames[["f_x", "f_y", "f_z"]].to_numpy(np.float64)
    phi = frames["phi_rad"].to_numpy(np.float64)
    n = len(frames)

    status = np.full(n_trials, "ok", dtype=object)
    reason = np.full(n_trials, None, dtype=object)
    nan = np.full(n_trials, np.nan)
    n_frames = np.bincount(codes, minlength=n_trials)
    has = n_frames > 0

    starts = np.zeros(n_trials, dtype=np.intp)
    ends = np.zeros(n_trials, dtype=np.intp)  # inclusive
    first_idx = group_starts(codes)
    starts[codes[first_idx]] = first_idx
    ends[codes[first_idx]] = np.r_[first_idx[1:], n] - 1

    peak = nan.copy()
    ipeak = np.zeros(n_trials, dtype=np.intp)
    if n:
        where_max = pd.Series(v).groupby(codes).idxmax()  # positional: the index is a range
        ipeak[where_max.index] = where_max.to_numpy()
        peak[has] = v[ipeak[has]]

    few = n_frames < config.min_frames
    status[few] = "too_few_frames"
    reason[few] = [f"{k} frames in the recording, need at least {config.min_frames}"
                   for k in n_frames[few]]
    low = ~few & ~(peak >= config.min_peak_speed_mps)
    status[low] = "no_movement"
    reason[low] = [f"peak fingertip speed {p:.4f} m/s is below min_peak_speed_mps = "
                   f"{config.min_peak_speed_mps} m/s" for p in peak[low]]
    edge = (status == "ok") & ((ipeak == starts) | (ipeak == ends))
    status[edge] = "no_peak"
    reason[edge] = ["fingertip speed is highest at the "
                    + ("first" if i == s else "last") + " frame: the peak is not inside the "
                    "recording" for i, s in zip(ipeak[edge], starts[edge], strict=True)]

    # run of frames above k·peak that contains the peak
    k = config.onset_fraction
    thr = k * np.nan_to_num(peak)
    above = v >= thr[codes] if n else np.zeros(0, dtype=bool)
    idx = np.arange(n)
    last_below = np.maximum.accumulate(np.where(~above, idx, -1)) if n else idx
    next_below = (np.minimum.accumulate(np.where(~above, idx, n)[::-1])[::-1]
                  if n else idx)
    ok = status == "ok"
    a = np.where(ok, last_below[ipeak] + 1, 0)
    b = np.where(ok, next_below[ipeak] - 1, 0)
    touches = ok & ((a <= starts) | (b >= ends))
    status[touches] = "incomplete"
    reason[touches] = ["fingertip speed is above onset_fraction x peak at the "
                       + ("start" if aa <= s else "end") + " of the recording"
                       for aa, s in zip(a[touches], starts[touches], strict=True)]
    ok = status == "ok"

    # sub-frame threshold crossings, then the analytic minimum-jerk correction
    ta, tb = nan.copy(), nan.copy()
    ia, ib = a[ok], b[ok]
    ta[ok] = t[ia - 1] + (thr[ok] - v[ia - 1]) / (v[ia] - v[ia - 1]) * (t[ia] - t[ia - 1])
    tb[ok] = t[ib] + (v[ib] - thr[ok]) / (v[ib] - v[ib + 1]) * (t[ib + 1] - t[ib])
    tau_k = float(minimum_jerk_cut_fraction(k))
    T = (tb - ta) / (1.0 - 2.0 * tau_k)
    t0 = ta - tau_k * T
    method = np.full(n_trials, None, dtype=object)
    method[ok] = "corrected"

    if config.window_method == "fit":
        margin = config.fit_margin_fraction
        for i in np.flatnonzero(ok):  # one small least-squares problem per trial
            sl = slice(starts[i], ends[i] + 1)
            ts, vs = t[sl], v[sl]
            sel = (ts >= t0[i] - margin * T[i]) & (ts <= t0[i] + (1.0 + margin) * T[i])
            if sel.sum() < 4:
                continue
            area = float(np.trapezoid(vs[sel], ts[sel]))
            f0, fT, fit_ok = fit_speed_profile(ts[sel], vs[sel], (t0[i], T[i], area))
            if fit_ok and 0.5 * T[i] < fT < 2.0 * T[i]:
                t0[i], T[i] = f0, fT
                method[i] = "fit"

    # sub-frame peak time: vertex of a least-squares parabola (Savitzky–Golay) over
    # peak_window_frames frames centred on the fastest frame
    t_peak = nan.copy()
    ip = ipeak[ok]
    half = config.peak_window_frames // 2
    offsets = np.arange(-half, half + 1)
    window = np.clip(ip[:, None] + offsets, starts[ok][:, None], ends[ok][:, None])
    slope = v[window] @ savgol_coeffs(2 * half + 1, 2, deriv=1, use="dot")
    curvature = v[window] @ savgol_coeffs(2 * half + 1, 2, deriv=2, use="dot")
    shift = np.where(curvature < 0, -slope / np.where(curvature < 0, curvature, -1.0), 0.0)
    frame_s = t[ip + 1] - t[ip]
    t_peak[ok] = t[ip] + np.clip(shift, -half, half) * frame_s

    first_s = np.where(has, t[np.minimum(starts, max(n - 1, 0))] if n else 0.0, np.nan)
    last_s = np.where(has, t[np.minimum(ends, max(n - 1, 0))] if n else 0.0, np.nan)
    dt = np.where(has & (n_frames > 1), (last_s - first_s) / np.maximum(n_frames - 1, 1), 0.0)
    outside = ok & ((t0 < first_s - dt) | (t0 + T > last_s + dt))
    status[outside] = "incomplete"
    reason[outside] = [f"movement window [{a_:.3f}, {b_:.3f}] s extends beyond the recording "
                       f"[{c_:.3f}, {d_:.3f}] s" for a_, b_, c_, d_ in
                       zip(t0[outside], t0[outside] + T[outside], first_s[outside],
                           last_s[outside], strict=True)]
    ok = status == "ok"
    short = ok & (np.round(T / np.where(dt > 0, dt, np.inf)) + 1 < config.min_frames)
    status[short] = "too_few_frames"
    reason[short] = [f"movement window of {d:.3f} s spans fewer than {config.min_frames} "
                     "frames" for d in T[short]]
    ok = status == "ok"

    out = pd.DataFrame({"trial_id": ids})
    for col in ("participant", "task", "target_width_m"):
        out[col] = trials[col].to_numpy() if col in trials else None
    out["status"] = status
    out["reason"] = reason
    method[~ok] = None
    out["window_method"] = method
    out["peak_speed_mps"] = peak
    for name, values in (("t0_s", t0), ("T_s", T), ("t_peak_s", t_peak)):
        out[name] = np.where(ok, values, np.nan)
    out["T1_s"] = out["t_peak_s"] - out["t0_s"]
    out["T2_s"] = out["T_s"] - out["T1_s"]

    tt, span = stacked_time(t, codes)
    oi = np.flatnonzero(ok)
    cols: dict[str, FloatArray] = {}
    for label, when in (("0", t0), ("1", t_peak), ("f", t0 + T)):
        p = np.full((n_trials, 3), np.nan)
        f = np.full(n_trials, np.nan)
        if oi.size:
            p[oi] = _interp_stacked(when[oi], oi, tt, span, first_s[oi], last_s[oi], pos)
            f[oi] = _interp_stacked(when[oi], oi, tt, span, first_s[oi], last_s[oi], phi)
        cols[f"p{label}"] = p
        cols[f"phi{label}"] = f
    out["A_m"] = np.linalg.norm(cols["pf"] - cols["p0"], axis=1)
    for label in ("0", "1", "f"):
        for j, axis in enumerate("xyz"):
            out[f"p{label}_{axis}"] = cols[f"p{label}"][:, j]
    for label in ("0", "1", "f"):
        out[f"phi{label}_rad"] = cols[f"phi{label}"]
    out["delta_phi_rad"] = np.abs(cols["phif"] - cols["phi0"])
    out["delta_phi1_rad"] = np.abs(cols["phi1"] - cols["phi0"])
    out["delta_phi2_rad"] = np.abs(cols["phif"] - cols["phi1"])
    out["delta_p_m"] = out["A_m"]
    out["delta_p1_m"] = np.linalg.norm(cols["p1"] - cols["p0"], axis=1)
    out["delta_p2_m"] = np.linalg.norm(cols["pf"] - cols["p1"], axis=1)
    return out[list(tables.MOVEMENTS_COLUMNS)]


# --- the stage ------------------------------------------------------------------------

def compute(inputs: Mapping[str, pd.DataFrame], config: MovementConfig
            ) -> dict[str, pd.DataFrame]:
    """``movements`` of the ok trials (:func:`compute_movements`)."""
    trials = inputs[tables.TRIALS]
    ok = trials[trials["status"].eq("ok")].drop(columns="status").reset_index(drop=True)
    return {tables.MOVEMENTS: compute_movements(inputs[tables.ARM_FRAMES], ok, config)}


STAGE: Stage = Stage(
    name="movements",
    inputs=(Input(tables.TRIALS, TRIAL_COLUMNS, order_by=("trial_id",)),
            Input(tables.ARM_FRAMES, FRAME_COLUMNS, order_by=("trial_id", "frame"))),
    outputs=(tables.MOVEMENTS,),
    config_sections=("movement",),
    compute=compute,
)
