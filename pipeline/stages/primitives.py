"""Per-frame primitive types, segments and element durations (paper §2.1–2.2; method.md §Segments).

Element activity. Inside the movement window an element (Φ, P, O) is active on a frame when
its speed exceeds max(active_fraction × the element's own peak in the window, its absolute
noise floor). A NULL speed — Φ's on frames where Φ is ill-conditioned
(``arm_frames.phi_conditioned`` false, docs/method.md §Swivel conditioning), any speed
outside the analysed span — counts as speed 0 (:func:`element_speed`): the element is
inactive there, the frame does not raise the element's peak, and a profile fit over it sees
0. A threshold cuts the slow ends off every profile, so with ``profile_correction`` each
active run [a, b] (sub-frame crossings) is widened to the whole profile it is part of:
a cosine bell (Φ, O; eq. 11–12) is above k·peak for a fraction 1 − arccos(1 − 2k)/π of its
duration, a minimum-jerk speed (P; eq. 13) for 1 − 2τ_k (:mod:`pipeline.domain.profiles`),
so the run grows by x_k·(b − a)/(1 − 2x_k) at each end, k = threshold/peak (capped at 0.5). With
``profile_fit`` each widened run that does not already cover the window is then refined by a
least-squares fit of its profile (onset, duration, area; :func:`.movements.fit_speed_profile`),
which the low-pass filter's widened tails bias less than the threshold. Runs are clipped to
the window and overlapping runs united. T_Φ, T_P, T_O are the lengths of the
united runs; T_Φ1, T_Φ2 ... their overlaps with phase 1 = [t0, t0 + T1) and 2 = [t0 + T1, t0 + T].

Primitive types and segments. A frame's type lists its active elements in the order Φ, P, O
(``ΦPO``, ``PO`` ...). Each frame stands for the time from the midpoint with its predecessor to
the midpoint with its successor, clipped to the scope ('whole', '1', '2'), so the segments of a
scope tile it exactly. Adjacent equal types merge; then, one at a time per scope, the segment
to absorb is chosen — frames with no active element first, then the shortest segment below
``min_segment_s`` (ties: the earliest) — and joins the neighbour with an active element that
lasts longer (ties: the preceding one); equal neighbours merge again. A scope keeps at least
one segment.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from pipeline import tables
from pipeline.config import PrimitivesConfig
from pipeline.domain.profiles import (
    COSINE_BELL,
    MINIMUM_JERK,
    cosine_bell_cut_fraction,
    minimum_jerk_cut_fraction,
)
from pipeline.domain.vocabulary import ACTIVITY_WEIGHTS, PRIMITIVE_TYPES, SCOPES
from pipeline.stages.base import Input, Stage
from pipeline.stages.movements import fit_speed_profile, group_starts, stacked_time

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: arm_frames columns this stage reads
FRAME_COLUMNS = ("trial_id", "frame", "t_s", "phi_speed_radps", "p_speed_mps", "o_speed_radps")

#: movements columns this stage reads
MOVEMENT_COLUMNS = ("trial_id", "status", "t0_s", "T_s", "t_peak_s")
_MAX_CUT_K = 0.5  # threshold/peak above this is not widened further (x_k = 1/4 for a bell)
_FIT_MARGIN = 0.25  # frames this fraction of a run's duration either side enter its fit
_COVER_TOLERANCE = 0.01  # a widened run this close to both window ends is not fitted


class Primitives(NamedTuple):
    """The three tables of the primitives stage."""

    frame_primitives: pd.DataFrame
    segments: pd.DataFrame
    element_durations: pd.DataFrame


class _Element(NamedTuple):
    name: str  # column suffix in element_durations
    column: str
    floor: float
    cut_fraction: Callable[[FloatArray], FloatArray]
    profile: str  # speed profile name for movements.fit_speed_profile


def _elements(config: PrimitivesConfig) -> tuple[_Element, ...]:
    return (
        _Element("phi", "phi_speed_radps", config.phi_floor_radps, cosine_bell_cut_fraction,
                 COSINE_BELL),
        _Element("p", "p_speed_mps", config.p_floor_mps, minimum_jerk_cut_fraction,
                 MINIMUM_JERK),
        _Element("o", "o_speed_radps", config.o_floor_radps, cosine_bell_cut_fraction,
                 COSINE_BELL),
    )


def element_speed(frames: pd.DataFrame, column: str) -> FloatArray:
    """An element's speed per frame, NULL (NaN) read as 0: inactive (module docstring).

    ``arm_frames`` stores a NULL Φ speed where Φ is ill-conditioned and NULL speeds
    outside the analysed span; there is no speed to compare with the threshold, so the
    element is inactive on those frames. Units as the column (rad/s, m/s).
    """
    return np.nan_to_num(frames[column].to_numpy(np.float64), nan=0.0)


def _fit_runs(tt: FloatArray, speed: FloatArray, span: float, rc: IntArray, on: FloatArray,
              off: FloatArray, t0: FloatArray, t1: FloatArray,
              profile: str) -> tuple[FloatArray, FloatArray]:
    """Refine widened runs [on, off] by a least-squares fit of the element's profile.

    Only runs whose widened interval does not already cover the window (to within 1 % of its
    duration at either end) are fitted: the result is clipped to the window anyway. A fit is
    kept when it converges, its duration is within [0.5, 2] of the widened one and its onset
    moves by less than half of that.
    """
    on, off = on.copy(), off.copy()
    length = off - on
    tol = _COVER_TOLERANCE * (t1[rc] - t0[rc])
    todo = np.flatnonzero(((on > t0[rc] + tol) | (off < t1[rc] - tol))
                          & (off > t0[rc]) & (on < t1[rc]))
    lo = np.searchsorted(tt, on - _FIT_MARGIN * length + rc * span)
    hi = np.searchsorted(tt, off + _FIT_MARGIN * length + rc * span, side="right")
    for r in todo:  # one small least-squares problem per active run
        if hi[r] - lo[r] < 6:
            continue
        ts = tt[lo[r]:hi[r]] - rc[r] * span
        vs = speed[lo[r]:hi[r]]
        area = float(np.trapezoid(vs, ts))
        f0, fT, ok = fit_speed_profile(ts, vs, (on[r], length[r], area), profile)
        if ok and 0.5 * length[r] < fT < 2.0 * length[r] and abs(f0 - on[r]) < 0.5 * length[r]:
            on[r], off[r] = f0, f0 + fT
    return on, off


def _active_intervals(t: FloatArray, tt: FloatArray, speed: FloatArray, codes: IntArray,
                      in_window: NDArray[np.bool_], t0: FloatArray, t1: FloatArray,
                      element: _Element, config: PrimitivesConfig,
                      span: float) -> tuple[FloatArray, FloatArray, IntArray]:
    """United active intervals of one element: stacked start, stacked end, trial code."""
    n_trials = t0.size
    peak = np.zeros(n_trials)
    np.maximum.at(peak, codes[in_window], speed[in_window])
    thr = np.maximum(config.active_fraction * peak, element.floor)
    above = speed > thr[codes]
    prev_same = np.r_[False, codes[1:] == codes[:-1]]
    next_same = np.r_[codes[:-1] == codes[1:], False]
    prev_above = np.r_[False, above[:-1]] & prev_same
    next_above = np.r_[above[1:], False] & next_same
    rs = np.flatnonzero(above & ~prev_above)
    re = np.flatnonzero(above & ~next_above)
    rc = codes[rs]
    th = thr[rc]
    ta = t[rs].copy()
    inner = prev_same[rs]
    i = rs[inner]
    ta[inner] = (t[i - 1]
                 + (th[inner] - speed[i - 1]) / (speed[i] - speed[i - 1]) * (t[i] - t[i - 1]))
    tb = t[re].copy()
    inner = next_same[re]
    i = re[inner]
    tb[inner] = t[i] + (speed[i] - th[inner]) / (speed[i] - speed[i + 1]) * (t[i + 1] - t[i])
    if config.profile_correction:
        k = np.minimum(th / np.where(peak[rc] > 0, peak[rc], np.inf), _MAX_CUT_K)
        x = element.cut_fraction(k)
        grow = x * (tb - ta) / (1.0 - 2.0 * x)
        ta, tb = ta - grow, tb + grow
        if config.profile_fit:
            ta, tb = _fit_runs(tt, speed, span, rc, ta, tb, t0, t1, element.profile)
    ta = np.maximum(ta, t0[rc])
    tb = np.minimum(tb, t1[rc])
    keep = tb > ta
    a = ta[keep] + rc[keep] * span
    b = tb[keep] + rc[keep] * span
    rc = rc[keep]
    if a.size == 0:
        return a, b, rc
    reach = np.maximum.accumulate(b)
    new = np.r_[True, a[1:] > reach[:-1]]
    first = np.flatnonzero(new)
    return a[first], np.maximum.reduceat(b, first), rc[first]


def _overlap(a: FloatArray, b: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    return np.clip(np.minimum(b, hi) - np.maximum(a, lo), 0.0, None)


def _merge_short(g: IntArray, typ: IntArray, start: FloatArray, end: FloatArray,
                 min_segment_s: float) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
    """Coalesce equal neighbours and absorb empty / short segments (module docstring rule)."""

    def coalesce(g: IntArray, typ: IntArray, start: FloatArray,
                 end: FloatArray) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
        new = np.flatnonzero(np.r_[True, (g[1:] != g[:-1]) | (typ[1:] != typ[:-1])])
        return g[new], typ[new], np.minimum.reduceat(start, new), np.maximum.reduceat(end, new)

    g, typ, start, end = coalesce(g, typ, start, end)
    while g.size:  # one absorption per scope and round; rounds <= segments of a scope
        first = np.r_[True, g[1:] != g[:-1]]
        last = np.r_[g[1:] != g[:-1], True]
        gid = np.cumsum(first) - 1
        count = np.bincount(gid)[gid]
        dur = end - start
        cand = np.flatnonzero(((dur < min_segment_s) | (typ == 0)) & (count > 1))
        if cand.size == 0:
            break
        cand = cand[np.lexsort((cand, dur[cand], typ[cand] != 0, gid[cand]))]
        pick = cand[np.r_[True, gid[cand][1:] != gid[cand][:-1]]]
        prev = np.maximum(pick - 1, 0)
        nxt = np.minimum(pick + 1, g.size - 1)
        score_prev = np.where(first[pick], -np.inf, (typ[prev] != 0) * 1e9 + dur[prev])
        score_next = np.where(last[pick], -np.inf, (typ[nxt] != 0) * 1e9 + dur[nxt])
        target = np.where(score_next > score_prev, nxt, prev)
        typ = typ.copy()
        typ[pick] = typ[target]
        g, typ, start, end = coalesce(g, typ, start, end)
    return g, typ, start, end


def compute_segments(frame_primitives: pd.DataFrame, movements: pd.DataFrame,
                     min_segment_s: float) -> pd.DataFrame:
    """Segments of equal primitive type per trial and scope (docs/method.md §Segments).

    Parameters
    ----------
    frame_primitives
        ``trial_id, t_s, phase, primitive`` of the movement frames (primitive NULL when no
        element is active).
    movements
        ``trial_id, t0_s, T_s, t_peak_s`` of the same trials.
    min_segment_s
        Shorter segments are absorbed by a neighbour (module docstring).

    Returns
    -------
    DataFrame
        :data:`pipeline.tables.SEGMENTS_COLUMNS`; ``seq`` counts from 1 in time order; the
        segments of a scope tile [t0, t0 + T], [t0, t_peak) or [t_peak, t0 + T].
    """
    mv = movements.set_index("trial_id")
    fp = frame_primitives.sort_values(["trial_id", "t_s"], kind="stable")
    ids = pd.Index(fp["trial_id"].unique())
    codes = ids.get_indexer(fp["trial_id"])
    t = fp["t_s"].to_numpy(np.float64)
    phase = fp["phase"].to_numpy()
    prim = fp["primitive"].astype(object).where(fp["primitive"].notna(), "").to_numpy()
    typ_all = pd.Index(PRIMITIVE_TYPES).get_indexer(pd.Index(prim))
    if (typ_all < 0).any():
        bad = sorted(set(prim[typ_all < 0]))
        raise ValueError(f"unknown primitive types {bad}; expected one of {PRIMITIVE_TYPES}")
    t0 = mv.loc[ids, "t0_s"].to_numpy(np.float64)
    t_end = t0 + mv.loc[ids, "T_s"].to_numpy(np.float64)
    t_pk = mv.loc[ids, "t_peak_s"].to_numpy(np.float64)
    bounds = {"whole": (t0, t_end), "1": (t0, t_pk), "2": (t_pk, t_end)}

    parts = []
    for s_i, scope in enumerate(SCOPES):
        sel = np.ones(len(t), bool) if scope == "whole" else phase == int(scope)
        c, ts, ty = codes[sel], t[sel], typ_all[sel]
        if c.size == 0:
            continue
        lo, hi = bounds[scope][0][c], bounds[scope][1][c]
        same_prev = np.r_[False, c[1:] == c[:-1]]
        mid = np.r_[ts[0], (ts[1:] + ts[:-1]) / 2]
        start = np.where(same_prev, mid, lo)
        end = np.where(np.r_[same_prev[1:], False], np.r_[start[1:], 0.0], hi)
        g, typ, st, en = _merge_short(c * len(SCOPES) + s_i, ty, start, end, min_segment_s)
        parts.append(pd.DataFrame({"g": g, "typ": typ, "t_start_s": st, "t_end_s": en}))
    if not parts:
        return pd.DataFrame({c: pd.Series(dtype=object) for c in tables.SEGMENTS_COLUMNS})
    # g = trial code · 3 + scope index: sorting by g orders by trial, then whole, 1, 2
    seg = pd.concat(parts, ignore_index=True).sort_values(["g", "t_start_s"], kind="stable")
    g = seg["g"].to_numpy()
    out = pd.DataFrame({
        "trial_id": ids.to_numpy()[g // len(SCOPES)],
        "scope": np.asarray(SCOPES, dtype=object)[g % len(SCOPES)],
        "seq": seg.groupby("g", sort=False).cumcount().to_numpy() + 1,
        "primitive": np.asarray(PRIMITIVE_TYPES, dtype=object)[seg["typ"].to_numpy()],
        "t_start_s": seg["t_start_s"].to_numpy(),
        "t_end_s": seg["t_end_s"].to_numpy(),
    })
    out["primitive"] = out["primitive"].where(out["primitive"] != "", None)
    out["duration_s"] = out["t_end_s"] - out["t_start_s"]
    return out[list(tables.SEGMENTS_COLUMNS)].reset_index(drop=True)


def _movement_frames(frames: pd.DataFrame, ids: pd.Index) -> pd.DataFrame:
    """The frames of the trials ``ids`` in trial and frame order."""
    return frames[frames["trial_id"].isin(ids)].sort_values(["trial_id", "frame"],
                                                            kind="stable")


def _active_frames(tt: FloatArray, a: FloatArray, b: FloatArray,
                   in_window: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Whether each frame lies in one of an element's united active intervals.

    ``tt`` are the frames' stacked times (s, :func:`.movements.stacked_time`), [a, b] the
    sorted, disjoint stacked intervals of :func:`_active_intervals` (ends included); frames
    outside the movement window are never active (docs/method.md §Element activity and
    durations).
    """
    if not a.size:
        return in_window & False
    j = np.searchsorted(a, tt, side="right") - 1
    return (j >= 0) & (tt <= b[np.maximum(j, 0)]) & in_window


def _element_durations(name: str, a: FloatArray, b: FloatArray, rc: IntArray,
                       bounds: tuple[FloatArray, FloatArray, FloatArray],
                       n_trials: int) -> dict[str, NDArray[Any]]:
    """T_x, T_x1, T_x2 (s) of one element: its active time in the window and in each phase.

    ``a``, ``b`` are its united active intervals (stacked times, s) of trials ``rc``;
    ``bounds`` the stacked t0, t_peak and t0 + T of every trial. Phase 1 is [t0, t_peak),
    phase 2 [t_peak, t0 + T] (docs/method.md §Element activity and durations, §Phases).
    """
    lo, pk, hi = (x[rc] for x in bounds)
    return {f"T_{name}_s": np.bincount(rc, b - a, minlength=n_trials),
            f"T_{name}1_s": np.bincount(rc, _overlap(a, b, lo, pk), minlength=n_trials),
            f"T_{name}2_s": np.bincount(rc, _overlap(a, b, pk, hi), minlength=n_trials)}


def _onset_offset(a: FloatArray, b: FloatArray, rc: IntArray, shift: NDArray[np.floating[Any]],
                  t0: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Start of the first and end of the last active interval of each trial, from t0 (s).

    ``a``, ``b`` are stacked times (s) sorted by trial ``rc``, ``shift`` each trial's stacking
    offset (s), ``t0`` its window onset (s). NaN for a trial without an interval
    (``phi_onset_s``, ``phi_offset_s``; docs/method.md §Element activity and durations).
    """
    n_trials = t0.size
    onset = np.full(n_trials, np.nan)
    offset = np.full(n_trials, np.nan)
    if rc.size:
        firsts = group_starts(rc)
        lasts = np.r_[firsts[1:], rc.size] - 1
        onset[rc[firsts]] = a[firsts] - shift[rc[firsts]] - t0[rc[firsts]]
        offset[rc[lasts]] = b[lasts] - shift[rc[lasts]] - t0[rc[lasts]]
    return onset, offset


def _frame_table(frames: pd.DataFrame, in_window: NDArray[np.bool_], bits: IntArray,
                 active: Mapping[str, NDArray[np.bool_]], phase: NDArray[np.int8]) -> pd.DataFrame:
    """``frame_primitives`` rows of the movement frames (docs/method.md §Primitive types).

    ``bits`` is the per-frame sum of :data:`ACTIVITY_WEIGHTS` of the active elements, an
    index into :data:`PRIMITIVE_TYPES`; no active element gives primitive None.
    """
    w = in_window
    prim = np.asarray(PRIMITIVE_TYPES, dtype=object)[bits[w]]  # a new array
    prim[prim == ""] = None
    return pd.DataFrame({
        "trial_id": frames["trial_id"].to_numpy()[w],
        "frame": frames["frame"].to_numpy()[w],
        "t_s": frames["t_s"].to_numpy(np.float64)[w],
        "phase": phase[w],
        "phi_active": active["phi"][w],
        "p_active": active["p"][w],
        "o_active": active["o"][w],
        "primitive": prim,
    })[list(tables.FRAME_PRIMITIVES_COLUMNS)]


def compute_primitives(frames: pd.DataFrame, movements: pd.DataFrame,
                       config: PrimitivesConfig) -> Primitives:
    """Element activity, per-frame primitive types, segments and element durations.

    Parameters
    ----------
    frames
        ``arm_frames`` rows with :data:`FRAME_COLUMNS` (filtered speeds: rad/s, m/s, rad/s).
    movements
        The ``movements`` table; only rows with status 'ok' are used.
    config
        The ``[primitives]`` section.

    Returns
    -------
    Primitives
        ``frame_primitives`` (movement frames only, phase 1 before t_peak, 2 from it),
        ``segments`` (:func:`compute_segments`) and ``element_durations`` (s; onsets and
        offsets relative to t0, NaN when Φ is never active).
    """
    mv = movements[movements["status"] == "ok"].reset_index(drop=True)
    ids = pd.Index(mv["trial_id"])
    n_ids = len(ids)
    frames = _movement_frames(frames, ids)
    codes = ids.get_indexer(frames["trial_id"])
    t = frames["t_s"].to_numpy(np.float64)
    t0 = mv["t0_s"].to_numpy(np.float64)
    t1 = t0 + mv["T_s"].to_numpy(np.float64)
    t_pk = mv["t_peak_s"].to_numpy(np.float64)
    in_window = (t >= t0[codes]) & (t <= t1[codes])
    tt, span = stacked_time(t, codes)
    shift = np.arange(n_ids) * span
    stacked_bounds = (t0 + shift, t_pk + shift, t1 + shift)

    bits = np.zeros(len(t), dtype=np.intp)
    active: dict[str, NDArray[np.bool_]] = {}
    durations: dict[str, NDArray[np.generic]] = {"trial_id": ids.to_numpy()}
    for weight, element in zip(ACTIVITY_WEIGHTS, _elements(config), strict=True):
        speed = element_speed(frames, element.column)
        a, b, rc = _active_intervals(t, tt, speed, codes, in_window, t0, t1, element, config,
                                     span)
        active[element.name] = _active_frames(tt, a, b, in_window)
        bits += weight * active[element.name]
        durations.update(_element_durations(element.name, a, b, rc, stacked_bounds, n_ids))
        if element.name == "phi":
            durations["phi_onset_s"], durations["phi_offset_s"] = _onset_offset(
                a, b, rc, shift, t0)

    phase = np.where(t < t_pk[codes], 1, 2).astype(np.int8)
    frame_primitives = _frame_table(frames, in_window, bits, active, phase)
    segments = compute_segments(frame_primitives, mv, config.min_segment_s)
    return Primitives(frame_primitives, segments,
                      pd.DataFrame(durations)[list(tables.ELEMENT_DURATIONS_COLUMNS)])


def compute(inputs: Mapping[str, pd.DataFrame], config: PrimitivesConfig
            ) -> dict[str, pd.DataFrame]:
    """The three primitive tables (:func:`compute_primitives`)."""
    result = compute_primitives(inputs[tables.ARM_FRAMES], inputs[tables.MOVEMENTS], config)
    return {tables.FRAME_PRIMITIVES: result.frame_primitives,
            tables.SEGMENTS: result.segments,
            tables.ELEMENT_DURATIONS: result.element_durations}


STAGE: Stage = Stage(
    name="primitives",
    inputs=(Input(tables.ARM_FRAMES, FRAME_COLUMNS, order_by=("trial_id", "frame")),
            Input(tables.MOVEMENTS, MOVEMENT_COLUMNS, order_by=("trial_id",))),
    outputs=(tables.FRAME_PRIMITIVES, tables.SEGMENTS, tables.ELEMENT_DURATIONS),
    config_sections=("primitives",),
    compute=compute,
)
