"""Movements of a recording and the analysed movement's window and phases.

Paper §2.2, §3.1; docs/method.md §Movement window and §Movements of a recording.

A recording may hold several movements (idle time, a reach, a withdrawal ...). Every one of
them, rest → motion → rest, is found from the fingertip speed (peaks at least
``min_peak_speed_mps`` high, separated where the speed dips below ``separation_fraction`` ×
the lower of two peaks; ``scipy.signal.find_peaks`` with the peaks' prominences) and written
to ``submovements``; the analysed one is chosen by the manifest's search window, the object
recording (pick-up: the movement ending nearest the object; delivery: the movement carrying
it) or ``[movement] select``, and its window and phases go to ``movements``.

Each movement runs from t0 to t0 + T. A plain threshold on the fingertip speed (5 % of its
peak) keeps only ~88.1 % of a minimum-jerk movement, so the window is made consistent with
the planner's own profile (eq. 13): the speed of a minimum-jerk reach of amplitude A is

    v(t) = (A / T) · 30 τ² (1 − τ)²,   τ = (t − t0) / T ∈ [0, 1],   0 outside,

and ``window_method = "fit"`` fits (t0, T, A) to the measured speed by least squares
(``scipy.optimize.least_squares``), started from the analytically corrected threshold window
(``"corrected"``: the crossings of k·peak lie at τ_k = (1 − √(1 − √k)) / 2 and 1 − τ_k;
the profiles are those of :mod:`pipeline.domain.profiles`). Where the hand does not come to
rest between two movements the window ends at the dip between them, and k there is the dip's
speed over the movement's peak.
Phase 1 ends at the peak fingertip speed: T1 = t_peak − t0, T2 = T − T1, with t_peak
the vertex of a least-squares parabola through the measured speed around its fastest frame.

Every analysed trial gets a row; trials whose movement cannot be measured carry a status and
a reason: ``too_few_frames``, ``no_movement`` (peak speed below the floor, or no movement in
the search window), ``no_peak`` (the speed is highest at the first or last frame: the peak
is not inside the recording), ``incomplete`` (the movement has begun before the recording
starts or has not ended when it stops).
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.signal import find_peaks, savgol_coeffs

from pipeline import tables
from pipeline.config import MovementConfig, QualityConfig, SwivelConfig
from pipeline.domain.profiles import MINIMUM_JERK, minimum_jerk_cut_fraction, unit_speed_shape
from pipeline.domain.vocabulary import analysed_statuses
from pipeline.stages.base import Input, Stage

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
ObjectArray = NDArray[np.object_]

BoolArray = NDArray[np.bool_]

#: arm_frames columns this stage reads
FRAME_COLUMNS = ("trial_id", "frame", "t_s", "f_x", "f_y", "f_z", "phi_rad", "p_speed_mps",
                 "excluded", "phi_conditioned")
#: trials columns this stage reads
TRIAL_COLUMNS = ("trial_id", "participant", "task", "target_width_m", "status", "t_start_s",
                 "t_end_s", "object_path")
#: object_frames columns this stage reads
OBJECT_COLUMNS = ("trial_id", "frame", "t_s", "o_x", "o_y", "o_z")
#: ``movements.selected_by``: how the analysed movement was chosen (docs/method.md
#: §Movements of a recording)
SELECTED_BY = ("only", "fastest", "first", "last", "largest", "object_nearest",
               "object_carried")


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
    v: FloatArray  # fingertip speed |dP/dt|, m/s, NaN and excluded frames read as 0
    pos: FloatArray  # fingertip position F, m, shape (n, 3)
    phi: FloatArray  # swivel angle Φ, rad
    excluded: BoolArray  # outside the analysed span (rest pose); NULL read as False
    phi_conditioned: BoolArray  # Φ well defined; NULL read as True
    frame: IntArray  # arm_frames.frame


class _Layout(NamedTuple):
    """Where each trial's frames lie in :class:`_Frames` (one entry per trial)."""

    n_frames: IntArray
    starts: IntArray  # index of the first frame (0 for a trial without frames)
    ends: IntArray  # index of the last frame, inclusive (0 without frames)
    first_s: FloatArray  # time of the first frame, s (NaN without frames)
    last_s: FloatArray  # time of the last frame, s (NaN without frames)
    dt: FloatArray  # mean frame interval, s (0 with fewer than two frames)


def _flag_column(frames: pd.DataFrame, name: str, missing: bool) -> BoolArray:
    """A BOOLEAN column of ``frames`` as a bool array, NULL (or no column) read as ``missing``."""
    if name not in frames:
        return np.full(len(frames), missing)
    return frames[name].astype("boolean").fillna(missing).to_numpy(bool)


def _frame_arrays(frames: pd.DataFrame, ids: NDArray[Any]) -> _Frames:
    """Per-frame time (s), fingertip speed (m/s), F (m), Φ (rad) and flags of the trials ``ids``.

    Frames are put in the order of ``ids``, then of frame, and those of other trials dropped;
    a missing speed, and every speed of an excluded frame, counts as 0 (docs/method.md
    §Movement window, step 1; §Movements of a recording). ``excluded`` NULL or absent reads
    as False, ``phi_conditioned`` NULL or absent as True (data written before the flags
    existed).
    """
    codes = pd.Index(ids).get_indexer(frames["trial_id"])
    keep = codes >= 0
    frames = frames.loc[keep].assign(_trial=codes[keep])
    frames = frames.sort_values(["_trial", "frame"], kind="stable").reset_index(drop=True)
    codes = frames["_trial"].to_numpy(np.intp)
    excluded = _flag_column(frames, "excluded", False)
    v = np.nan_to_num(frames["p_speed_mps"].to_numpy(np.float64), nan=0.0)
    return _Frames(codes=codes,
                   t=frames["t_s"].to_numpy(np.float64),
                   v=np.where(excluded, 0.0, v),
                   pos=frames[["f_x", "f_y", "f_z"]].to_numpy(np.float64),
                   phi=frames["phi_rad"].to_numpy(np.float64),
                   excluded=excluded,
                   phi_conditioned=_flag_column(frames, "phi_conditioned", True),
                   frame=frames["frame"].to_numpy(np.int64))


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


def _recording_status(layout: _Layout, peak: FloatArray, min_frames: int,
                      min_peak_speed_mps: float) -> tuple[ObjectArray, ObjectArray]:
    """Status and reason of each trial from its recording alone (§Movement window, step 1).

    ``too_few_frames`` under ``min_frames`` frames, then ``no_movement`` when the peak speed is
    below ``min_peak_speed_mps`` (m/s) or missing; else ``"ok"`` with reason None (whether a
    peak lies inside the recording is decided per movement, :func:`_fallback_status`).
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


def _corrected_window(ta: FloatArray, tb: FloatArray, onset_fraction: float | FloatArray,
                      end_fraction: float | FloatArray | None = None
                      ) -> tuple[FloatArray, FloatArray]:
    """Onset t0 (s) and duration T (s) of a minimum-jerk reach crossing k·peak at t_a, t_b.

    A minimum-jerk speed (eq. 13) is below k·peak for τ_k = (1 − √(1 − √k))/2 of T at each
    end, so T = (t_b − t_a)/(1 − 2τ_k) and t0 = t_a − τ_k·T (§Movement window, step 3).
    With ``end_fraction`` the rising crossing is at k_a = ``onset_fraction`` and the falling
    one at k_b (scalars or per-movement arrays; §Movements of a recording, a window ending at
    a dip): T = (t_b − t_a)/(1 − τ_a − τ_b), t0 = t_a − τ_a·T.
    """
    tau_a = minimum_jerk_cut_fraction(onset_fraction)
    tau_b = tau_a if end_fraction is None else minimum_jerk_cut_fraction(end_fraction)
    T = (tb - ta) / (1.0 - (tau_a + tau_b))
    return ta - tau_a * T, T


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
                times: Mapping[str, FloatArray],
                owner: IntArray | None = None) -> dict[str, FloatArray]:
    """F (m, shape (n, 3)) and Φ (rad) at per-row times (s), of each ``ok`` row.

    docs/method.md §Phases: linear interpolation in the stored samples, the times clipped to
    the trial's recording. A row is a trial, or with ``owner`` (the trial of each row) a
    movement. ``times`` maps a label (``"0"``, ``"1"``, ``"f"``) to the times; the result has
    ``"p<label>"`` and ``"phi<label>"``, NaN for rows not ``ok``.
    """
    tt, span = stacked_time(frames.t, frames.codes)
    oi = np.flatnonzero(ok)
    codes = oi if owner is None else np.asarray(owner)[oi]
    first_s, last_s = layout.first_s[codes], layout.last_s[codes]
    out: dict[str, FloatArray] = {}
    for label, when in times.items():
        p = np.full((ok.size, 3), np.nan)
        f = np.full(ok.size, np.nan)
        if oi.size:
            p[oi] = _interp_stacked(when[oi], codes, tt, span, first_s, last_s, frames.pos)
            f[oi] = _interp_stacked(when[oi], codes, tt, span, first_s, last_s, frames.phi)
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


# --- the movements of a recording ------------------------------------------------------

class _Spans(NamedTuple):
    """The analysed span of each trial: its frames outside the excluded rest poses."""

    first: IntArray  # index of the span's first frame in :class:`_Frames` (0 without one)
    last: IntArray  # index of its last frame, inclusive (0 without one)
    has: BoolArray  # the trial has a frame that is not excluded


def _spans(frames: _Frames, layout: _Layout) -> _Spans:
    """First and last frame (indices into ``frames``) of each trial that are not excluded.

    §Movements of a recording: ``excluded`` marks a leading or trailing rest pose, so the
    span is one run; without excluded frames it is the whole recording.
    """
    n_trials = layout.n_frames.size
    kept = np.flatnonzero(~frames.excluded)
    counts = np.bincount(frames.codes[kept], minlength=n_trials)
    has = counts > 0
    first = np.zeros(n_trials, dtype=np.intp)
    last = np.zeros(n_trials, dtype=np.intp)
    if kept.size:
        starts = group_starts(frames.codes[kept])
        trial = frames.codes[kept][starts]
        first[trial] = kept[starts]
        last[trial] = kept[np.r_[starts[1:], kept.size] - 1]
    return _Spans(first, last, has)


class _Movements(NamedTuple):
    """The movements found in the trials (one entry per movement, in trial and time order).

    Each movement owns a region of its trial's frames: from the span's first frame, or the
    dip after the previous movement, to the dip before the next one, or the span's last frame.
    """

    trial: IntArray  # position of the movement's trial among the analysed trials
    ipeak: IntArray  # its fastest frame (the first on ties), index into :class:`_Frames`
    start: IntArray  # first frame of its region, inclusive
    end: IntArray  # last frame of its region, inclusive
    dip_before: BoolArray  # the region starts at the dip after the previous movement
    dip_after: BoolArray  # the region ends at the dip before the next movement


def _separated_peaks(v: FloatArray, min_peak_speed_mps: float,
                     separation_fraction: float) -> IntArray:
    """Frames (indices into ``v``) of the peaks that stand for separate movements.

    §Movements of a recording: local maxima of the speed ``v`` (m/s) at least
    ``min_peak_speed_mps`` high whose prominence exceeds (1 − ``separation_fraction``) × their
    height (``scipy.signal.find_peaks``): on each side the speed falls below
    ``separation_fraction`` × the peak before it reaches a higher one (or the end). ``v`` is
    padded with a 0 at each end, so that a peak at the first or last frame counts (its
    movement is then ``incomplete``).
    """
    padded = np.r_[0.0, v, 0.0]
    peaks, props = find_peaks(padded, height=min_peak_speed_mps, prominence=(None, None))
    keep = props["prominences"] > (1.0 - separation_fraction) * props["peak_heights"]
    return np.asarray(peaks[keep] - 1, dtype=np.intp)


def _dip(v: FloatArray) -> int:
    """Index of the lowest value of ``v``: the middle one of the frames sharing the minimum."""
    lowest = np.flatnonzero(v == v.min())
    return int(lowest[lowest.size // 2])


def _detect_movements(frames: _Frames, spans: _Spans, analysed: BoolArray,
                      config: MovementConfig) -> _Movements:
    """Every movement of the ``analysed`` trials (§Movements of a recording).

    Per trial (a loop: one ``find_peaks`` per trial) over its span: the separated peaks
    (:func:`_separated_peaks`); between two neighbours the region boundary is the dip, the
    slowest frame between them; each movement's fastest frame is the first maximum of its
    region.
    """
    trial, ipeak, start, end, before, after = [], [], [], [], [], []
    for i in np.flatnonzero(analysed & spans.has):
        lo, hi = int(spans.first[i]), int(spans.last[i])
        v = frames.v[lo:hi + 1]
        peaks = _separated_peaks(v, config.min_peak_speed_mps, config.separation_fraction)
        if not peaks.size:
            continue
        dips = [a + _dip(v[a:b + 1]) for a, b in itertools.pairwise(peaks)]
        bounds_lo = np.r_[0, dips].astype(np.intp)
        bounds_hi = np.r_[dips, v.size - 1].astype(np.intp)
        for a, b in zip(bounds_lo, bounds_hi, strict=True):
            ipeak.append(lo + a + int(np.argmax(v[a:b + 1])))
        trial.append(np.full(peaks.size, i, dtype=np.intp))
        start.append(lo + bounds_lo)
        end.append(lo + bounds_hi)
        dip = np.ones(peaks.size, dtype=bool)
        before.append(np.r_[False, dip[1:]])
        after.append(np.r_[dip[1:], False])

    def cat(parts: list[Any], dtype: Any) -> Any:
        return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype=dtype)

    return _Movements(trial=cat(trial, np.intp), ipeak=np.asarray(ipeak, dtype=np.intp),
                      start=cat(start, np.intp), end=cat(end, np.intp),
                      dip_before=cat(before, bool), dip_after=cat(after, bool))


class _Windows(NamedTuple):
    """Window and status of each movement (one entry per movement)."""

    status: ObjectArray  # ok | incomplete | too_few_frames
    reason: ObjectArray  # why, when not ok
    peak: FloatArray  # peak fingertip speed, m/s
    t0: FloatArray  # onset, s (NaN where no window could be formed)
    T: FloatArray  # duration, s
    t_peak: FloatArray  # time of the peak speed, s
    fitted: BoolArray  # the minimum-jerk fit was kept
    peak_at_edge: BoolArray  # the fastest frame is the span's first or last frame


def _movement_windows(frames: _Frames, layout: _Layout, spans: _Spans, mov: _Movements,
                      config: MovementConfig) -> _Windows:
    """The window procedure of §Movement window, steps 2–4, for every movement.

    Each movement's region is copied out of ``frames`` and handled as a recording of its own
    by the per-trial steps (:func:`_run_around_peak`, :func:`_threshold_crossings`,
    :func:`_corrected_window`, :func:`_fitted_window`, :func:`_peak_time`), with two
    differences: a threshold run that reaches a dip ends there (the crossing is the dip's
    frame and its k the dip's speed over the peak; §Movements of a recording), and the window
    is checked against the trial's span (:func:`_window_status`), not the region.
    """
    m = mov.trial.size
    lengths = mov.end - mov.start + 1
    offsets = np.cumsum(lengths) - lengths
    idx = np.arange(int(lengths.sum())) - np.repeat(offsets - mov.start, lengths)
    codes = np.repeat(np.arange(m), lengths)
    t, v = frames.t[idx], frames.v[idx]
    region = _trial_layout(codes, t, m)
    ipeak = offsets + (mov.ipeak - mov.start)
    peak = v[ipeak]
    status = np.full(m, "ok", dtype=object)
    reason = np.full(m, None, dtype=object)

    k = config.onset_fraction
    threshold = k * peak
    first, last = _run_around_peak(v, codes, threshold, ipeak, np.ones(m, dtype=bool))
    first = np.maximum(first, region.starts)
    last = np.minimum(last, region.ends)
    edges = region._replace(starts=np.where(mov.dip_before, -1, region.starts),
                            ends=np.where(mov.dip_after, t.size, region.ends))
    status, reason = _run_status(status, reason, first, last, edges)
    ok = status == "ok"
    at_dip_a = ok & (first <= region.starts)
    at_dip_b = ok & (last >= region.ends)
    with np.errstate(divide="ignore", invalid="ignore"):
        ta, tb = _threshold_crossings(t, v, threshold, first, last, ok)
        k_a = np.where(at_dip_a, v[first] / peak, k)
        k_b = np.where(at_dip_b, v[last] / peak, k)
    ta = np.where(at_dip_a, t[first], ta)
    tb = np.where(at_dip_b, t[last], tb)
    t0, T = _corrected_window(ta, tb, k_a, k_b)
    fitted = np.zeros(m, dtype=bool)
    if config.window_method == "fit":
        t0, T, fitted = _fitted_window(t, v, region, t0, T, ok, config.fit_margin_fraction)
    interior = (ipeak > region.starts) & (ipeak < region.ends)
    t_peak = np.where(interior, _peak_time(t, v, ipeak, region, interior,
                                           config.peak_window_frames), t[ipeak])
    span = _Layout(n_frames=layout.n_frames[mov.trial], starts=spans.first[mov.trial],
                   ends=spans.last[mov.trial], first_s=frames.t[spans.first[mov.trial]],
                   last_s=frames.t[spans.last[mov.trial]], dt=layout.dt[mov.trial])
    status, reason = _window_status(status, reason, t0, T, span, config.min_frames)
    edge = (mov.ipeak == span.starts) | (mov.ipeak == span.ends)
    return _Windows(status, reason, peak, t0, T, t_peak, fitted, edge)


def _object_positions(frames: _Frames, ids: NDArray[Any],
                      objects: pd.DataFrame | None) -> tuple[FloatArray, BoolArray]:
    """The object's position O (m, shape (n_frames, 3)) on the arm frames; which trials have one.

    ``object_frames`` rows are matched to ``arm_frames`` by trial and frame number; O is NaN
    on frames without a (finite) object position. A trial has an object when one of its
    frames has.
    """
    o = np.full((frames.t.size, 3), np.nan)
    if objects is not None and len(objects) and frames.t.size:
        key = pd.MultiIndex.from_arrays([frames.codes, frames.frame])
        codes = pd.Index(ids).get_indexer(objects["trial_id"])
        keep = codes >= 0
        at = key.get_indexer(pd.MultiIndex.from_arrays(
            [codes[keep], objects["frame"].to_numpy(np.int64)[keep]]))
        found = at >= 0
        o[at[found]] = objects[["o_x", "o_y", "o_z"]].to_numpy(np.float64)[keep][found]
    finite = np.isfinite(o).all(axis=1)
    has = np.bincount(frames.codes[finite], minlength=ids.size) > 0
    return o, has


def _frame_bounds(frames: _Frames, owner: IntArray, t_lo: FloatArray,
                  t_hi: FloatArray) -> tuple[IntArray, IntArray]:
    """First and one-past-last frame (indices into ``frames``) with t in [t_lo, t_hi] (s).

    Per row of trial ``owner`` (``np.searchsorted`` on the stacked clock); NaN bounds give an
    empty range.
    """
    tt, span = stacked_time(frames.t, frames.codes)
    good = np.isfinite(t_lo) & np.isfinite(t_hi)
    lo = np.searchsorted(tt, np.where(good, t_lo, 0.0) + owner * span, side="left")
    hi = np.searchsorted(tt, np.where(good, t_hi, 0.0) + owner * span, side="right")
    return np.where(good, lo, 0), np.where(good, np.maximum(hi, lo), 0)


def _object_measures(frames: _Frames, layout: _Layout, mov: _Movements, win: _Windows,
                     p0: FloatArray, pf: FloatArray, o: FloatArray, has_object: BoolArray,
                     carry_distance_m: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``object_distance_m``, ``object_approach_m`` and ``object_carried_m`` of each movement.

    §Movements of a recording: the distance |F(t0 + T) − O(t0 + T)| (O interpolated linearly
    between frames, NaN where it is missing), how much nearer the object the fingertip ends
    than it starts, |F(t0) − O(t0)| − |F(t0 + T) − O(t0 + T)|, and the object's path length
    Σ|O_i − O_{i−1}|
    over consecutive frames inside [t0, t0 + T] that both have the object within
    ``carry_distance_m`` of the fingertip. NaN for movements of trials without an object or
    without a window.
    """
    m = mov.trial.size
    distance = np.full(m, np.nan)
    approach = np.full(m, np.nan)
    carried = np.full(m, np.nan)
    rows = np.flatnonzero(has_object[mov.trial] & np.isfinite(win.t0) & np.isfinite(win.T))
    if not rows.size:
        return distance, approach, carried
    owner = mov.trial[rows]
    tt, span = stacked_time(frames.t, frames.codes)

    def object_at(t_s: FloatArray) -> FloatArray:
        return _interp_stacked(t_s, owner, tt, span, layout.first_s[owner],
                               layout.last_s[owner], o)

    distance[rows] = np.linalg.norm(pf[rows] - object_at(win.t0[rows] + win.T[rows]), axis=1)
    approach[rows] = np.linalg.norm(p0[rows] - object_at(win.t0[rows]), axis=1) - distance[rows]
    with np.errstate(invalid="ignore"):
        near = np.linalg.norm(frames.pos - o, axis=1) <= carry_distance_m
    step = np.zeros(frames.t.size)
    if frames.t.size > 1:
        same = frames.codes[1:] == frames.codes[:-1]
        moved = np.linalg.norm(o[1:] - o[:-1], axis=1)
        step[1:] = np.where(same & near[1:] & near[:-1], moved, 0.0)
    cum = np.r_[0.0, np.cumsum(np.nan_to_num(step))]
    lo, hi = _frame_bounds(frames, owner, win.t0[rows], win.t0[rows] + win.T[rows])
    # steps i in (lo, hi): both frames of the step inside the window
    carried[rows] = np.where(hi > lo, cum[np.maximum(hi, 1)] - cum[np.minimum(lo + 1, hi)],
                             0.0)
    return distance, approach, carried


def _choose(rows: IntArray, rule: str, seq: IntArray, peak: FloatArray,
            amplitude: FloatArray) -> int:
    """The movement (an element of ``rows``) that ``[movement] select`` = ``rule`` picks.

    ``fastest``: highest peak speed; ``first`` / ``last``: earliest / latest in the
    recording; ``largest``: largest amplitude A. Ties: the earliest.
    """
    if rule == "first":
        return int(rows[np.argmin(seq[rows])])
    if rule == "last":
        return int(rows[np.argmax(seq[rows])])
    values = amplitude if rule == "largest" else peak
    return int(rows[np.argmax(values[rows])])


def _nearest_object(rows: IntArray, distance: FloatArray, approach: FloatArray,
                    carry_distance_m: float) -> int:
    """The pick-up's reach among ``rows``: ending at the object, approaching it most.

    Of the movements ending within ``carry_distance_m`` of the object (within grasp), the one
    that brings the fingertip nearest from farthest (largest approach), so that a corrective
    final movement of a few centimetres does not stand for the reach; without such a
    movement, the one ending nearest.
    """
    reached = rows[distance[rows] <= carry_distance_m]
    if reached.size and np.isfinite(approach[reached]).any():
        return int(reached[np.nanargmax(approach[reached])])
    return int(rows[np.nanargmin(distance[rows])])


def _select(trials: pd.DataFrame, mov: _Movements, win: _Windows, in_window: BoolArray,
            measures: tuple[FloatArray, FloatArray, FloatArray], amplitude: FloatArray,
            has_object: BoolArray, config: MovementConfig
            ) -> tuple[IntArray, ObjectArray, IntArray]:
    """The analysed movement of each trial (index into the movements, −1 for none).

    §Movements of a recording: candidates are the ``ok`` movements with their peak in the
    search window; one candidate is ``only``; with an object recording a pick-up takes the
    reach to the object (``object_nearest``, :func:`_nearest_object`), a delivery the one
    carrying it farthest (``object_carried``, when that is > 0); else ``[movement] select``.
    ``measures`` are the movements' object distance, approach and carried path (m). Also
    returns ``selected_by`` and the number of candidates per trial.
    """
    distance, approach, carried = measures
    rule = config.select
    n_trials = len(trials)
    selected = np.full(n_trials, -1, dtype=np.intp)
    selected_by = np.full(n_trials, None, dtype=object)
    candidate = (win.status == "ok") & in_window
    n_candidates = np.bincount(mov.trial[candidate], minlength=n_trials)
    tasks = (trials["task"].to_numpy(object) if "task" in trials
             else np.full(n_trials, None, dtype=object))
    named = (trials["object_path"].notna().to_numpy() if "object_path" in trials
             else np.ones(n_trials, dtype=bool))
    seq = np.arange(mov.trial.size)
    for i in np.flatnonzero(n_candidates):
        rows = np.flatnonzero(candidate & (mov.trial == i))
        choice, how = -1, rule
        if rows.size == 1:
            choice, how = int(rows[0]), "only"
        elif has_object[i] and named[i] and tasks[i] == "pickup" \
                and np.isfinite(distance[rows]).any():
            choice = _nearest_object(rows, distance, approach, config.carry_distance_m)
            how = "object_nearest"
        elif has_object[i] and named[i] and tasks[i] == "delivery" \
                and np.nanmax(np.r_[carried[rows], 0.0]) > 0.0:
            choice, how = int(rows[np.nanargmax(carried[rows])]), "object_carried"
        else:
            choice = _choose(rows, rule, seq, win.peak, amplitude)
        selected[i], selected_by[i] = choice, how
    return selected, selected_by, n_candidates


def _fallback_status(status: ObjectArray, reason: ObjectArray, peak: FloatArray,
                     selected: IntArray, mov: _Movements, win: _Windows,
                     in_window: BoolArray, spans: _Spans, layout: _Layout,
                     window_text: ObjectArray) -> tuple[ObjectArray, ObjectArray, FloatArray]:
    """Status, reason and peak speed (m/s) of trials with a movement but no candidate.

    §Movements of a recording: the fastest movement in the search window speaks for the
    trial — ``no_peak`` when its fastest frame is the first or last of the span, else its own
    status (``incomplete``, ``too_few_frames``) and reason; ``no_movement`` when no movement
    has its peak in the window. Trials already not ok, or with a selection, are unchanged.
    """
    status, reason, peak = status.copy(), reason.copy(), peak.copy()
    for i in np.flatnonzero((status == "ok") & (selected < 0)):
        rows = np.flatnonzero((mov.trial == i) & in_window)
        if not rows.size:
            status[i] = "no_movement"
            reason[i] = (f"no movement with its peak inside the search window "
                         f"{window_text[i]} ({int((mov.trial == i).sum())} outside it)")
            continue
        j = int(rows[np.argmax(win.peak[rows])])
        peak[i] = win.peak[j]
        if win.peak_at_edge[j]:
            which = "first" if mov.ipeak[j] == spans.first[i] else "last"
            where = ("recording" if spans.first[i] == layout.starts[i]
                     and spans.last[i] == layout.ends[i] else "analysed span")
            status[i] = "no_peak"
            reason[i] = (f"fingertip speed is highest at the {which} frame: the peak is not "
                         f"inside the {where}")
        else:
            status[i], reason[i] = win.status[j], win.reason[j]
    return status, reason, peak


def _phi_ill_share(frames: _Frames, ok: BoolArray, t0: FloatArray, T: FloatArray
                   ) -> FloatArray:
    """Share of the frames in [t0, t0 + T] with Φ ill-defined (``phi_conditioned`` False).

    docs/method.md §Swivel conditioning; NaN for trials not ``ok`` or without frames there.
    """
    share = np.full(ok.size, np.nan)
    oi = np.flatnonzero(ok)
    if not oi.size:
        return share
    lo, hi = _frame_bounds(frames, oi, t0[oi], t0[oi] + T[oi])
    cum = np.r_[0, np.cumsum(~frames.phi_conditioned)]
    count = hi - lo
    with np.errstate(invalid="ignore", divide="ignore"):
        share[oi] = np.where(count > 0, (cum[hi] - cum[lo]) / count, np.nan)
    return share


def _window_text(trials: pd.DataFrame) -> tuple[FloatArray, FloatArray, ObjectArray]:
    """The manifest's search window per trial: start, end (s; ±inf when not given), text."""
    n = len(trials)
    lo = (pd.to_numeric(trials["t_start_s"], errors="coerce").to_numpy(np.float64)
          if "t_start_s" in trials else np.full(n, np.nan))
    hi = (pd.to_numeric(trials["t_end_s"], errors="coerce").to_numpy(np.float64)
          if "t_end_s" in trials else np.full(n, np.nan))
    text = np.array([f"[{'-inf' if np.isnan(a) else f'{a:.3f}'}, "
                     f"{'inf' if np.isnan(b) else f'{b:.3f}'}] s" for a, b in zip(lo, hi,
                                                                               strict=True)],
                    dtype=object)
    return np.where(np.isnan(lo), -np.inf, lo), np.where(np.isnan(hi), np.inf, hi), text


def _submovement_table(trials: pd.DataFrame, mov: _Movements, win: _Windows,
                       points: Mapping[str, FloatArray],
                       measures: tuple[FloatArray, FloatArray, FloatArray],
                       in_window: BoolArray, selected: IntArray) -> pd.DataFrame:
    """The ``submovements`` rows (:data:`pipeline.tables.SUBMOVEMENTS_COLUMNS`)."""
    distance, approach, carried = measures
    m = mov.trial.size
    starts = group_starts(mov.trial)
    seq = np.arange(m) - np.repeat(starts, np.diff(np.r_[starts, m])) if m else np.zeros(0)
    chosen = np.zeros(m, dtype=bool)
    chosen[selected[selected >= 0]] = True
    p0, pf = points["p0"], points["pf"]
    out = pd.DataFrame({
        "trial_id": trials["trial_id"].to_numpy()[mov.trial], "seq": seq.astype(np.int64),
        "status": win.status, "t0_s": win.t0, "T_s": win.T, "t_peak_s": win.t_peak,
        "A_m": np.linalg.norm(pf - p0, axis=1), "peak_speed_mps": win.peak,
        "p0_x": p0[:, 0], "p0_y": p0[:, 1], "p0_z": p0[:, 2],
        "pf_x": pf[:, 0], "pf_y": pf[:, 1], "pf_z": pf[:, 2],
        "object_distance_m": distance, "object_approach_m": approach,
        "object_carried_m": carried,
        "in_window": in_window, "selected": chosen})
    return out[list(tables.SUBMOVEMENTS_COLUMNS)]


def compute_movement_tables(frames: pd.DataFrame, trials: pd.DataFrame,
                            config: MovementConfig, objects: pd.DataFrame | None = None,
                            swivel: SwivelConfig | None = None) -> dict[str, pd.DataFrame]:
    """Every movement of each trial and the analysed one's window and phases.

    docs/method.md §Movement window, §Phases, §Movements of a recording.

    Parameters
    ----------
    frames
        ``arm_frames`` rows (at least :data:`FRAME_COLUMNS`; ``excluded`` and
        ``phi_conditioned`` may be absent) of the trials, filtered speeds.
    trials
        ``trial_id, participant, task, target_width_m`` of the trials to analyse, and
        optionally ``t_start_s, t_end_s`` (search window, s) and ``object_path``.
    config
        The ``[movement]`` section.
    objects
        ``object_frames`` rows (:data:`OBJECT_COLUMNS`), or None.
    swivel
        The ``[swivel]`` section (``max_ill_share``); defaults when None.

    Returns
    -------
    dict
        ``movements``: one row per trial, :data:`pipeline.tables.MOVEMENTS_COLUMNS`; times in
        the recording's clock (s), positions in metres, Φ in radians. ΔΦ = |Φ(t0+T) − Φ(t0)|,
        ΔP = |P(t0+T) − P(t0)| = A, per phase with Φ(t0+T1), P(t0+T1); ΔΦ NULL when Φ is
        ill-defined over more than ``max_ill_share`` of the window. ``submovements``: one row
        per movement found, :data:`pipeline.tables.SUBMOVEMENTS_COLUMNS`.
    """
    swivel = swivel or SwivelConfig()
    n_trials = len(trials)
    ids = trials["trial_id"].to_numpy()
    fr = _frame_arrays(frames, ids)
    layout = _trial_layout(fr.codes, fr.t, n_trials)
    spans = _spans(fr, layout)
    _, peak = _fastest_frames(fr.v, fr.codes, n_trials)
    status, reason = _recording_status(layout, peak, config.min_frames,
                                       config.min_peak_speed_mps)

    mov = _detect_movements(fr, spans, status == "ok", config)
    win = _movement_windows(fr, layout, spans, mov, config)
    has_window = np.isfinite(win.t0) & np.isfinite(win.T)
    mpoints = _end_points(fr, layout, has_window, {"0": win.t0, "f": win.t0 + win.T},
                          owner=mov.trial)
    o, has_object = _object_positions(fr, ids, objects)
    distance, approach, carried = _object_measures(fr, layout, mov, win, mpoints["p0"],
                                                   mpoints["pf"], o, has_object,
                                                   config.carry_distance_m)
    t_lo, t_hi, window_text = _window_text(trials)
    t_fastest = fr.t[mov.ipeak]
    in_window = (t_fastest >= t_lo[mov.trial]) & (t_fastest <= t_hi[mov.trial])
    amplitude = np.linalg.norm(mpoints["pf"] - mpoints["p0"], axis=1)
    selected, selected_by, n_candidates = _select(
        trials, mov, win, in_window, (distance, approach, carried), amplitude, has_object,
        config)
    status, reason, peak = _fallback_status(status, reason, peak, selected, mov, win,
                                            in_window, spans, layout, window_text)

    ok = status == "ok"
    pick = np.where(ok, selected, 0)

    def chosen(values: NDArray[Any]) -> FloatArray:
        return np.where(ok, values[pick], np.nan) if values.size else np.full(n_trials, np.nan)

    t0, T, t_peak = chosen(win.t0), chosen(win.T), chosen(win.t_peak)
    peak = np.where(ok, chosen(win.peak), peak)
    method = np.full(n_trials, None, dtype=object)
    fitted = ok & (win.fitted[pick] if win.fitted.size else False)
    method[ok] = "corrected"
    method[fitted] = "fit"
    T1, T2 = _phase_durations(t0, T, t_peak)
    points = _end_points(fr, layout, ok, {"0": t0, "1": t_peak, "f": t0 + T})
    changes = _end_point_changes(points)
    ill_share = _phi_ill_share(fr, ok, t0, T)
    ill = ok & (ill_share > swivel.max_ill_share)
    phi_status = np.full(n_trials, None, dtype=object)
    phi_status[ok] = "ok"
    phi_status[ill] = "ill_conditioned"
    if not swivel.include_ill_conditioned:
        for name in ("delta_phi_rad", "delta_phi1_rad", "delta_phi2_rad"):
            changes[name] = np.where(ill, np.nan, changes[name])
    movements = _movement_table(trials, {
        "status": status, "reason": reason, "selected_by": selected_by,
        "n_submovements": n_candidates.astype(np.int64), "phi_status": phi_status,
        "phi_ill_share": ill_share, "window_method": method, "peak_speed_mps": peak,
        "t0_s": t0, "T_s": T, "t_peak_s": t_peak, "T1_s": T1, "T2_s": T2, **changes})
    submovements = _submovement_table(trials, mov, win, mpoints, (distance, approach, carried),
                                      in_window, np.where(ok, selected, -1))
    return {tables.MOVEMENTS: movements, tables.SUBMOVEMENTS: submovements}


def compute_movements(frames: pd.DataFrame, trials: pd.DataFrame,
                      config: MovementConfig) -> pd.DataFrame:
    """The ``movements`` table of :func:`compute_movement_tables` (no object recordings)."""
    return compute_movement_tables(frames, trials, config)[tables.MOVEMENTS]


# --- the stage ------------------------------------------------------------------------

def analysed_trials(trials: pd.DataFrame, quality: QualityConfig) -> pd.DataFrame:
    """The trials the analysis takes: status ok, plus suspect with ``include_suspect``.

    docs/method.md §Movements of a recording; the ``status`` column is dropped.
    """
    keep = trials["status"].isin(analysed_statuses(quality.include_suspect))
    return trials[keep].drop(columns="status").reset_index(drop=True)


def compute(inputs: Mapping[str, pd.DataFrame], movement: MovementConfig,
            quality: QualityConfig, swivel: SwivelConfig) -> dict[str, pd.DataFrame]:
    """``movements`` and ``submovements`` of the analysed trials (:func:`compute_movement_tables`).

    ``object_frames`` absent from ``inputs`` reads as empty.
    """
    trials = analysed_trials(inputs[tables.TRIALS], quality)
    return compute_movement_tables(inputs[tables.ARM_FRAMES], trials, movement,
                                   inputs.get(tables.OBJECT_FRAMES), swivel)


STAGE: Stage = Stage(
    name="movements",
    inputs=(Input(tables.TRIALS, TRIAL_COLUMNS, order_by=("trial_id",)),
            Input(tables.ARM_FRAMES, FRAME_COLUMNS, order_by=("trial_id", "frame")),
            Input(tables.OBJECT_FRAMES, OBJECT_COLUMNS, order_by=("trial_id", "frame"),
                  optional=True)),
    outputs=(tables.MOVEMENTS, tables.SUBMOVEMENTS),
    config_sections=("movement", "quality", "swivel"),
    compute=compute,
)
