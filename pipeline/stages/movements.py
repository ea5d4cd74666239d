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
from typing import Any, NamedTuple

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
ObjectArray = NDArray[np.object_]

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


class _Frames(NamedTuple):
    """The analysed trials' frames in trial and frame order (one entry per frame)."""

    codes: IntArray  # position of the frame's trial among the analysed trials
    t: FloatArray  # time, s
    v: FloatArray  # fingertip speed |dP/dt|, m/s, NaN read as 0
    pos: FloatArray  # fingertip position F, m, shape (n, 3)
    phi: FloatArray  # swivel angle Φ, rad


class _Layout(NamedTuple):
    """Where each trial's frames lie in :class:`_Frames` (one entry per trial)."""

    n_frames: IntArray
    starts: IntArray  # index of the first frame (0 for a trial without frames)
    ends: IntArray  # index of the last frame, inclusive (0 without frames)
    first_s: FloatArray  # time of the first frame, s (NaN without frames)
    last_s: FloatArray  # time of the last frame, s (NaN without frames)
    dt: FloatArray  # mean frame interval, s (0 with fewer than two frames)


def _frame_arrays(frames: pd.DataFrame, ids: NDArray[Any]) -> _Frames:
    """Per-frame time (s), fingertip speed (m/s), F (m) and Φ (rad) of the trials ``ids``.

    Frames are put in trial and frame order and those of other trials dropped; a missing
    speed counts as 0 (docs/method.md §Movement window, step 1).
    """
    frames = frames.sort_values(["trial_id", "frame"], kind="stable").reset_index(drop=True)
    codes = pd.Index(ids).get_indexer(frames["trial_id"])
    keep = codes >= 0
    frames = frames.loc[keep].reset_index(drop=True)
    return _Frames(codes=codes[keep],
                   t=frames["t_s"].to_numpy(np.float64),
                   v=np.nan_to_num(frames["p_speed_mps"].to_numpy(np.float64), nan=0.0),
                   pos=frames[["f_x", "f_y", "f_z"]].to_numpy(np.float64),
                   phi=frames["phi_rad"].to_numpy(np.float64))


def _trial_layout(codes: IntArray, t_s: FloatArray, n_trials: int) -> _Layout:
    """Frame count, first/last frame index and time (s), mean frame interval (s) per trial.

    ``codes`` are the frames' trial positions, sorted; ``t_s`` their times.
    """
    n = codes.size
    n_frames = np.bincount(codes, minlength=n_trials)
    has = n_frames > 0
    starts = np.zeros(n_trials, dtype=np.intp)
    ends = np.zeros(n_trials, dtype=np.intp)
    first_idx = group_starts(codes)
    starts[codes[first_idx]] = first_idx
    ends[codes[first_idx]] = np.r_[first_idx[1:], n] - 1
    first_s = np.where(has, t_s[np.minimum(starts, max(n - 1, 0))] if n else 0.0, np.nan)
    last_s = np.where(has, t_s[np.minimum(ends, max(n - 1, 0))] if n else 0.0, np.nan)
    dt = np.where(has & (n_frames > 1), (last_s - first_s) / np.maximum(n_frames - 1, 1), 0.0)
    return _Layout(n_frames, starts, ends, first_s, last_s, dt)


def _fastest_frames(v: FloatArray, codes: IntArray,
                    n_trials: int) -> tuple[IntArray, FloatArray]:
    """Index of each trial's fastest frame (the first on ties) and its speed (m/s).

    docs/method.md §Movement window, step 1; trials without frames get index 0 and NaN.
    """
    ipeak = np.zeros(n_trials, dtype=np.intp)
    peak = np.full(n_trials, np.nan)
    if v.size:
        where_max = pd.Series(v).groupby(codes).idxmax()  # positional: the index is a range
        ipeak[where_max.index] = where_max.to_numpy()
        peak[where_max.index] = v[ipeak[where_max.index]]
    return ipeak, peak


def _flag(status: ObjectArray, reason: ObjectArray, mask: NDArray[np.bool_], label: str,
          texts: list[str]) -> tuple[ObjectArray, ObjectArray]:
    """Copies of ``status`` and ``reason`` with ``label`` and ``texts`` on the masked trials."""
    status, reason = status.copy(), reason.copy()
    status[mask] = label
    reason[mask] = texts
    return status, reason


def _recording_status(layout: _Layout, ipeak: IntArray, peak: FloatArray, min_frames: int,
                      min_peak_speed_mps: float) -> tuple[ObjectArray, ObjectArray]:
    """Status and reason of each trial from its recording alone (§Movement window, step 1).

    ``too_few_frames`` under ``min_frames`` frames, then ``no_movement`` when the peak speed is
    below ``min_peak_speed_mps`` (m/s) or missing, then ``no_peak`` when the fastest frame is
    the first or last one; else ``"ok"`` with reason None.
    """
    n_trials = layout.n_frames.size
    status = np.full(n_trials, "ok", dtype=object)
    reason = np.full(n_trials, None, dtype=object)
    few = layout.n_frames < min_frames
    status, reason = _flag(status, reason, few, "too_few_frames", [
        f"{k} frames in the recording, need at least {min_frames}"
        for k in layout.n_frames[few]])
    low = ~few & ~(peak >= min_peak_speed_mps)
    status, reason = _flag(status, reason, low, "no_movement", [
        f"peak fingertip speed {p:.4f} m/s is below min_peak_speed_mps = "
        f"{min_peak_speed_mps} m/s" for p in peak[low]])
    edge = (status == "ok") & ((ipeak == layout.starts) | (ipeak == layout.ends))
    status, reason = _flag(status, reason, edge, "no_peak", [
        "fingertip speed is highest at the " + ("first" if i == s else "last")
        + " frame: the peak is not inside the recording"
        for i, s in zip(ipeak[edge], layout.starts[edge], strict=True)])
    return status, reason


def _run_around_peak(v: FloatArray, codes: IntArray, threshold: FloatArray, ipeak: IntArray,
                     ok: NDArray[np.bool_]) -> tuple[IntArray, IntArray]:
    """First and last frame (inclusive) of the run with speed ≥ threshold around the peak.

    The run is the longest stretch of consecutive frames with ``v >= threshold`` (m/s, per
    trial) that contains frame ``ipeak`` (§Movement window, step 2). It is searched over all
    frames at once, so it may run into a neighbouring trial; :func:`_run_status` marks such
    runs. Both indices are 0 for trials not ``ok``.
    """
    n = v.size
    above = v >= threshold[codes]
    idx = np.arange(n)
    last_below = np.maximum.accumulate(np.where(~above, idx, -1))
    next_below = np.minimum.accumulate(np.where(~above, idx, n)[::-1])[::-1]
    first = np.zeros(ok.size, dtype=np.intp)
    last = np.zeros(ok.size, dtype=np.intp)
    first[ok] = last_below[ipeak[ok]] + 1
    last[ok] = next_below[ipeak[ok]] - 1
    return first, last


def _run_status(status: ObjectArray, reason: ObjectArray, first: IntArray, last: IntArray,
                layout: _Layout) -> tuple[ObjectArray, ObjectArray]:
    """``incomplete`` where the run around the peak reaches the recording's first or last frame.

    §Movement window, step 2: the movement has begun before the recording starts or has not
    ended when it stops.
    """
    touches = (status == "ok") & ((first <= layout.starts) | (last >= layout.ends))
    return _flag(status, reason, touches, "incomplete", [
        "fingertip speed is above onset_fraction x peak at the "
        + ("start" if f <= s else "end") + " of the recording"
        for f, s in zip(first[touches], layout.starts[touches], strict=True)])


def _threshold_crossings(t_s: FloatArray, v: FloatArray, threshold: FloatArray,
                         first: IntArray, last: IntArray,
                         ok: NDArray[np.bool_]) -> tuple[FloatArray, FloatArray]:
    """Sub-frame times t_a, t_b (s) at which the speed crosses the threshold (m/s).

    Linear interpolation between frames ``first − 1`` and ``first`` (rising) and ``last`` and
    ``last + 1`` (falling) of the run around the peak (§Movement window, step 2). NaN for
    trials not ``ok``.
    """
    ta = np.full(ok.size, np.nan)
    tb = np.full(ok.size, np.nan)
    ia, ib, thr = first[ok], last[ok], threshold[ok]
    ta[ok] = t_s[ia - 1] + (thr - v[ia - 1]) / (v[ia] - v[ia - 1]) * (t_s[ia] - t_s[ia - 1])
    tb[ok] = t_s[ib] + (v[ib] - thr) / (v[ib] - v[ib + 1]) * (t_s[ib + 1] - t_s[ib])
    return ta, tb


def _corrected_window(ta: FloatArray, tb: FloatArray,
                      onset_fraction: float) -> tuple[FloatArray, FloatArray]:
    """Onset t0 (s) and duration T (s) of a minimum-jerk reach crossing k·peak at t_a, t_b.

    A minimum-jerk speed (eq. 13) is below k·peak for τ_k = (1 − √(1 − √k))/2 of T at each
    end, so T = (t_b − t_a)/(1 − 2τ_k) and t0 = t_a − τ_k·T (§Movement window, step 3).
    """
    tau_k = float(minimum_jerk_cut_fraction(onset_fraction))
    T = (tb - ta) / (1.0 - 2.0 * tau_k)
    return ta - tau_k * T, T


def _fitted_window(t_s: FloatArray, v: FloatArray, layout: _Layout, t0: FloatArray,
                   T: FloatArray, ok: NDArray[np.bool_],
                   margin: float) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Window (t0, T in s) of a minimum-jerk least-squares fit, else the start window.

    §Movement window, step 4: per ``ok`` trial, :func:`fit_speed_profile` of eq. 13 to the
    frames within ``margin``·T of the start window [t0, t0 + T] (at least 4 frames), started
    from it with the area under the speed as A. The fit is kept when it converges with
    0.5·T < T_fit < 2·T; the third array says where it was kept.
    """
    t0, T = t0.copy(), T.copy()
    fitted = np.zeros(ok.size, dtype=bool)
    for i in np.flatnonzero(ok):  # one small least-squares problem per trial
        sl = slice(layout.starts[i], layout.ends[i] + 1)
        ts, vs = t_s[sl], v[sl]
        sel = (ts >= t0[i] - margin * T[i]) & (ts <= t0[i] + (1.0 + margin) * T[i])
        if sel.sum() < 4:
            continue
        area = float(np.trapezoid(vs[sel], ts[sel]))
        f0, fT, fit_ok = fit_speed_profile(ts[sel], vs[sel], (t0[i], T[i], area))
        if fit_ok and 0.5 * T[i] < fT < 2.0 * T[i]:
            t0[i], T[i] = f0, fT
            fitted[i] = True
    return t0, T, fitted


def _peak_time(t_s: FloatArray, v: FloatArray, ipeak: IntArray, layout: _Layout,
               ok: NDArray[np.bool_], window_frames: int) -> FloatArray:
    """Sub-frame time t_peak (s) of the peak speed: vertex of a least-squares parabola.

    docs/method.md §Phases: the parabola (Savitzky–Golay, degree 2) runs through the measured
    speed over ``window_frames`` frames centred on the fastest frame (indices clipped to the
    trial); its vertex is used when the parabola opens downwards and lies within the window,
    else the nearest window end or the fastest frame itself. NaN for trials not ``ok``.
    """
    t_peak = np.full(ok.size, np.nan)
    ip = ipeak[ok]
    half = window_frames // 2
    offsets = np.arange(-half, half + 1)
    window = np.clip(ip[:, None] + offsets, layout.starts[ok][:, None], layout.ends[ok][:, None])
    slope = v[window] @ savgol_coeffs(2 * half + 1, 2, deriv=1, use="dot")
    curvature = v[window] @ savgol_coeffs(2 * half + 1, 2, deriv=2, use="dot")
    shift = np.where(curvature < 0, -slope / np.where(curvature < 0, curvature, -1.0), 0.0)
    frame_s = t_s[ip + 1] - t_s[ip]
    t_peak[ok] = t_s[ip] + np.clip(shift, -half, half) * frame_s
    return t_peak


def _window_status(status: ObjectArray, reason: ObjectArray, t0: FloatArray, T: FloatArray,
                   layout: _Layout, min_frames: int) -> tuple[ObjectArray, ObjectArray]:
    """``incomplete`` / ``too_few_frames`` from the movement window [t0, t0 + T] (s).

    §Movement window, step 4: a window reaching more than one frame interval beyond the
    recording is ``incomplete``; then one spanning fewer than ``min_frames`` frames
    (round(T/dt) + 1) is ``too_few_frames``.
    """
    first_s, last_s, dt = layout.first_s, layout.last_s, layout.dt
    outside = (status == "ok") & ((t0 < first_s - dt) | (t0 + T > last_s + dt))
    status, reason = _flag(status, reason, outside, "incomplete", [
        f"movement window [{a:.3f}, {b:.3f}] s extends beyond the recording "
        f"[{c:.3f}, {d:.3f}] s" for a, b, c, d in
        zip(t0[outside], t0[outside] + T[outside], first_s[outside], last_s[outside],
            strict=True)])
    short = (status == "ok") & (np.round(T / np.where(dt > 0, dt, np.inf)) + 1 < min_frames)
    return _flag(status, reason, short, "too_few_frames", [
        f"movement window of {d:.3f} s spans fewer than {min_frames} frames" for d in T[short]])


def _end_points(frames: _Frames, layout: _Layout, ok: NDArray[np.bool_],
                times: Mapping[str, FloatArray]) -> dict[str, FloatArray]:
    """F (m, shape (n_trials, 3)) and Φ (rad) of each ``ok`` trial at per-trial times (s).

    docs/method.md §Phases: linear interpolation in the stored samples, the times clipped to
    the trial's recording. ``times`` maps a label (``"0"``, ``"1"``, ``"f"``) to the times;
    the result has ``"p<label>"`` and ``"phi<label>"``, NaN for trials not ``ok``.
    """
    tt, span = stacked_time(frames.t, frames.codes)
    oi = np.flatnonzero(ok)
    first_s, last_s = layout.first_s[oi], layout.last_s[oi]
    out: dict[str, FloatArray] = {}
    for label, when in times.items():
        p = np.full((ok.size, 3), np.nan)
        f = np.full(ok.size, np.nan)
        if oi.size:
            p[oi] = _interp_stacked(when[oi], oi, tt, span, first_s, last_s, frames.pos)
            f[oi] = _interp_stacked(when[oi], oi, tt, span, first_s, last_s, frames.phi)
        out[f"p{label}"] = p
        out[f"phi{label}"] = f
    return out


def _phase_durations(t0: FloatArray, T: FloatArray,
                     t_peak: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Phase durations T1 = t_peak − t0 and T2 = T − T1 (s) (paper §3.1; method.md §Phases)."""
    T1 = t_peak - t0
    return T1, T - T1


def _end_point_changes(points: Mapping[str, FloatArray]) -> dict[str, FloatArray]:
    """Changes of P (m) and Φ (rad) over the movement and its phases (method.md §Phases).

    From :func:`_end_points` at t0 (``0``), t_peak (``1``) and t0 + T (``f``):
    A = ΔP = |Pf − P0|, ΔP1 = |P1 − P0|, ΔP2 = |Pf − P1|, ΔΦ = |Φf − Φ0|, ΔΦ1 = |Φ1 − Φ0|,
    ΔΦ2 = |Φf − Φ1|; plus the coordinates ``p0_x`` ... and ``phi0_rad`` ... themselves.
    """
    p0, p1, pf = points["p0"], points["p1"], points["pf"]
    phi0, phi1, phif = points["phi0"], points["phi1"], points["phif"]
    amplitude = np.linalg.norm(pf - p0, axis=1)
    out = {"A_m": amplitude}
    for label in ("0", "1", "f"):
        for j, axis in enumerate("xyz"):
            out[f"p{label}_{axis}"] = points[f"p{label}"][:, j]
        out[f"phi{label}_rad"] = points[f"phi{label}"]
    out["delta_phi_rad"] = np.abs(phif - phi0)
    out["delta_phi1_rad"] = np.abs(phi1 - phi0)
    out["delta_phi2_rad"] = np.abs(phif - phi1)
    out["delta_p_m"] = amplitude
    out["delta_p1_m"] = np.linalg.norm(p1 - p0, axis=1)
    out["delta_p2_m"] = np.linalg.norm(pf - p1, axis=1)
    return out


def _movement_table(trials: pd.DataFrame,
                    columns: Mapping[str, NDArray[np.generic]]) -> pd.DataFrame:
    """The ``movements`` rows: the trials' identifying columns, then ``columns``.

    Returns :data:`pipeline.tables.MOVEMENTS_COLUMNS` in order; ``participant``, ``task`` and
    ``target_width_m`` are None when ``trials`` lacks them.
    """
    out = pd.DataFrame({"trial_id": trials["trial_id"].to_numpy()})
    for col in ("participant", "task", "target_width_m"):
        out[col] = trials[col].to_numpy() if col in trials else None
    for name, values in columns.items():
        out[name] = values
    return out[list(tables.MOVEMENTS_COLUMNS)]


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
    n_trials = len(trials)
    fr = _frame_arrays(frames, trials["trial_id"].to_numpy())
    layout = _trial_layout(fr.codes, fr.t, n_trials)
    ipeak, peak = _fastest_frames(fr.v, fr.codes, n_trials)
    status, reason = _recording_status(layout, ipeak, peak, config.min_frames,
                                       config.min_peak_speed_mps)

    threshold = config.onset_fraction * np.nan_to_num(peak)
    first, last = _run_around_peak(fr.v, fr.codes, threshold, ipeak, status == "ok")
    status, reason = _run_status(status, reason, first, last, layout)
    ok = status == "ok"
    ta, tb = _threshold_crossings(fr.t, fr.v, threshold, first, last, ok)
    t0, T = _corrected_window(ta, tb, config.onset_fraction)
    fitted = np.zeros(n_trials, dtype=bool)
    if config.window_method == "fit":
        t0, T, fitted = _fitted_window(fr.t, fr.v, layout, t0, T, ok,
                                       config.fit_margin_fraction)
    t_peak = _peak_time(fr.t, fr.v, ipeak, layout, ok, config.peak_window_frames)
    status, reason = _window_status(status, reason, t0, T, layout, config.min_frames)

    ok = status == "ok"
    t0, T, t_peak = (np.where(ok, x, np.nan) for x in (t0, T, t_peak))
    method = np.full(n_trials, None, dtype=object)
    method[ok] = "corrected"
    method[ok & fitted] = "fit"
    T1, T2 = _phase_durations(t0, T, t_peak)
    points = _end_points(fr, layout, ok, {"0": t0, "1": t_peak, "f": t0 + T})
    return _movement_table(trials, {
        "status": status, "reason": reason, "window_method": method, "peak_speed_mps": peak,
        "t0_s": t0, "T_s": T, "t_peak_s": t_peak, "T1_s": T1, "T2_s": T2,
        **_end_point_changes(points)})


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
