"""Duration laws of the swivel-angle primitive (paper §4, eq. 7; docs/method.md §Movement window).

Per trial: the duration ratios R_Φ = T_Φ/T, R_P = T_P/T, R_O = T_O/T and per phase
R_Φ1 = T_Φ1/T1, R_Φ2 = T_Φ2/T2; the ranges Φ_M, P_M (largest ΔΦ, ΔP among a participant's
ok trials of a task) and R_d = (ΔΦ/Φ_M)/(ΔP/P_M) (eq. 7), R_d1 and R_d2 with the per-phase
changes and the same Φ_M, P_M. A movement whose Φ is ill-conditioned
(``movements.phi_status`` 'ill_conditioned', docs/method.md §Swivel conditioning) is left
out of these Φ statistics unless ``[swivel] include_ill_conditioned``: its row gets status
``ill_conditioned``, no R_Φ, ΔΦ or R_d, and it is not one of the participant's trials for
Φ_M, P_M and the single-trial rule. A NULL ``phi_status`` (data from before the rule)
counts as ok.

Per task and scope (whole movement, phase 1, phase 2): the R_Φ–R_d band of paper Fig. 6 as
quantile regressions (statsmodels ``QuantReg``) on a piecewise-linear basis in R_d with
breaks at the knots, so that linear interpolation between the knot values *is* the fitted
curve; and the saturation R_d — the breakpoint of a rise-then-plateau (segmented) least
squares fit, with a bootstrap 95 % interval (paper §4.2 reads 1.8 and 1.6 off its plots);
and Fig. 8's decision threshold — the R_d from which Φ lasting the scope (every primitive of
its HAMP has Φ) is the majority, the threshold rule with the fewest wrong decisions, phases
estimated among the movements below the whole movement's threshold, with a bootstrap 95 %
interval (docs/method.md §Decision thresholds).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy import stats
from statsmodels.regression.quantile_regression import QuantReg
from statsmodels.tools.sm_exceptions import IterationLimitWarning

from pipeline import schema, tables
from pipeline.config import BandsConfig, SwivelConfig
from pipeline.domain import laws
from pipeline.domain.vocabulary import PHI, SCOPES
from pipeline.schema import typed
from pipeline.stages.base import Input, Stage

# scope -> (R_d column, R_Φ column) of the durations table
SCOPE_COLUMNS: dict[str, tuple[str, str]] = {
    "whole": ("r_d", "r_phi"),
    "1": ("r_d1", "r_phi1"),
    "2": ("r_d2", "r_phi2"),
}
_GRID_SIZE = 241  # candidate breakpoints of the segmented fit
# floor of the residual scale of the outlier test: R_Φ's own resolution, one 120 Hz frame in
# a movement of about a second (noise-free data would otherwise flag every point off the grid)
_MIN_RESIDUAL_SCALE = 0.01
# QuantReg's IRLS stopping tolerance: 1e-4 moves the knot values by < 0.002 (R_Φ's own
# resolution is 0.01) against the default 1e-6, with 8x fewer iterations on 5,000 trials
_QR_TOLERANCE = 1e-4
#: ``movements.phi_status`` (and ``durations.status``) of a movement whose Φ is ill-conditioned
PHI_ILL_CONDITIONED = "ill_conditioned"
#: the Φ statistics an ill-conditioned movement does not get (NULL)
_PHI_COLUMNS = ("r_phi", "r_phi1", "r_phi2", "delta_phi_rad", "delta_phi1_rad",
                "delta_phi2_rad")


def _ratio(num: pd.Series, den: pd.Series) -> pd.Series:
    """num/den with NaN where the denominator is not a positive finite number."""
    den = den.astype(float)
    return (num.astype(float) / den.where(den > 0)).astype(float)


def phi_ill_conditioned(movements: pd.DataFrame, include_ill_conditioned: bool
                        ) -> NDArray[np.bool_]:
    """Movements left out of the Φ statistics (docs/method.md §Swivel conditioning).

    Those with ``phi_status`` 'ill_conditioned', unless ``include_ill_conditioned``; a NULL
    or missing ``phi_status`` (data from before the rule) counts as ok.
    """
    if include_ill_conditioned or "phi_status" not in movements.columns:
        return np.zeros(len(movements), dtype=np.bool_)
    return np.asarray(movements["phi_status"].eq(PHI_ILL_CONDITIONED).fillna(False),
                      dtype=np.bool_)


def compute_durations(movements: pd.DataFrame, element_durations: pd.DataFrame, *,
                      include_ill_conditioned: bool = False) -> pd.DataFrame:
    """Duration ratios and R_d per trial (paper §4.1, eq. 7; docs/method.md §Movement window).

    Parameters
    ----------
    movements
        The ``movements`` table: ``trial_id, participant, task, status, reason, T_s, T1_s,
        T2_s, delta_phi_rad, delta_phi1_rad, delta_phi2_rad, delta_p_m, delta_p1_m,
        delta_p2_m`` (seconds, radians, metres), optionally ``phi_status`` and
        ``phi_ill_share``.
    element_durations
        The ``element_durations`` table: ``trial_id, T_phi_s, T_p_s, T_o_s, T_phi1_s,
        T_phi2_s`` (seconds).
    include_ill_conditioned
        ``[swivel] include_ill_conditioned``: keep movements whose Φ is ill-conditioned.

    Returns
    -------
    DataFrame
        One row per movement, columns ``tables.DURATIONS_COLUMNS``. ``status`` is the
        movement's own status when it is not ``ok``; ``single_trial`` when the participant
        has one ok trial of the task (Φ_M = ΔΦ and P_M = ΔP, so R_d ≡ 1 carries no
        information and is NULL); ``no_r_d`` when Φ_M, P_M or ΔP is zero;
        ``ill_conditioned`` for an ok movement left out by :func:`phi_ill_conditioned`
        (R_Φ, ΔΦ, Φ_M, P_M and R_d NULL; R_P, R_O and ΔP kept). Ratios are NULL where a
        duration is missing or a denominator is zero.
    """
    d = movements.merge(element_durations, on="trial_id", how="left", validate="one_to_one")
    ill = d["status"].eq("ok") & phi_ill_conditioned(d, include_ill_conditioned)
    ok = d["status"].eq("ok") & ~ill
    out = pd.DataFrame({c: d[c] for c in ("trial_id", "participant", "task")})
    out["status"] = d["status"].astype(str)
    out["reason"] = d["reason"].astype(object).where(~d["status"].eq("ok"), None)
    for ratio, num, den in (("r_phi", "T_phi_s", "T_s"), ("r_p", "T_p_s", "T_s"),
                            ("r_o", "T_o_s", "T_s"), ("r_phi1", "T_phi1_s", "T1_s"),
                            ("r_phi2", "T_phi2_s", "T2_s")):
        out[ratio] = _ratio(d[num], d[den]).where(ok | ill)
    changes = ("delta_phi_rad", "delta_phi1_rad", "delta_phi2_rad",
               "delta_p_m", "delta_p1_m", "delta_p2_m")
    for c in changes:
        out[c] = d[c].astype(float).where(ok | ill)
    out.loc[ill, list(_PHI_COLUMNS)] = np.nan

    groups = out.loc[ok].groupby(["participant", "task"], dropna=False)
    out["phi_M_rad"] = groups["delta_phi_rad"].transform("max")
    out["p_M_m"] = groups["delta_p_m"].transform("max")
    n_ok = groups["trial_id"].transform("count").reindex(out.index)

    for rd, dphi, dp in (("r_d", "delta_phi_rad", "delta_p_m"),
                         ("r_d1", "delta_phi1_rad", "delta_p1_m"),
                         ("r_d2", "delta_phi2_rad", "delta_p2_m")):
        out[rd] = laws.r_d(out[dphi], out["phi_M_rad"], out[dp], out["p_M_m"])

    single = ok & n_ok.eq(1)
    no_range = ok & ~single & ~(out["phi_M_rad"].gt(0) & out["p_M_m"].gt(0)
                                & out["delta_p_m"].gt(0))
    out.loc[single | no_range, ["r_d", "r_d1", "r_d2"]] = np.nan
    out.loc[single, "status"] = "single_trial"
    out.loc[single, "reason"] = ("the participant has a single ok trial of this task: "
                                 "Φ_M and P_M are that trial's own changes, R_d is undefined")
    out.loc[no_range, "status"] = "no_r_d"
    out.loc[no_range, "reason"] = "Φ_M, P_M or ΔP is zero: R_d (eq. 7) is undefined"
    if ill.any():
        share = (d["phi_ill_share"].astype(float) if "phi_ill_share" in d.columns
                 else pd.Series(np.nan, index=d.index))
        out.loc[ill, "status"] = PHI_ILL_CONDITIONED
        out.loc[ill, "reason"] = [
            f"Φ ill-conditioned on {'' if np.isnan(x) else f'{x:.0%} of '}the movement "
            "(elbow nearly straight or shoulder-wrist line nearly vertical): left out of "
            "R_Φ, Φ_M, P_M and R_d ([swivel] include_ill_conditioned)" for x in share[ill]]
    out = out.loc[:, list(tables.DURATIONS_COLUMNS)].reset_index(drop=True)
    return typed(out, schema.DURATIONS)


def _hinge_basis(x: NDArray[np.float64], knots: NDArray[np.float64]) -> NDArray[np.float64]:
    """Piecewise-linear basis [1, x, (x − k)+ for the interior knots], shape (N, K)."""
    interior = knots[1:-1]
    return np.column_stack([np.ones_like(x), x, np.maximum(x[:, None] - interior, 0.0)])


def fit_band(r_d: NDArray[np.float64], r_phi: NDArray[np.float64], config: BandsConfig
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Quantile curves of R_Φ over R_d on knots (paper Fig. 6).

    Parameters
    ----------
    r_d, r_phi
        Shape (N,), finite.
    config
        ``quantiles`` (lo, median, hi), ``n_knots``, ``min_trials_per_knot``,
        ``knot_quantile_range``.

    Returns
    -------
    knots, values
        Knots in R_d, shape (K,), at evenly spaced quantiles of ``r_d``, K = ``n_knots`` or
        fewer so that there are at least ``min_trials_per_knot`` trials per knot (a median
        on fewer trials wanders by more than the band's own width); the fitted
        quantiles of R_Φ at the knots, shape (3, K), non-crossing (sorted per knot, the
        rearrangement of Chernozhukov et al. 2010) and clipped to [0, 1].
    """
    q_lo, q_hi = config.knot_quantile_range
    n_knots = max(3, min(config.n_knots, r_d.size // config.min_trials_per_knot))
    knots = np.unique(np.quantile(r_d, np.linspace(q_lo, q_hi, n_knots)))
    if knots.size < 2:
        raise ValueError("R_d takes a single value: no band can be fitted")
    exog = _hinge_basis(r_d, knots)  # trials beyond the end knots inform the end segments
    at_knots = _hinge_basis(knots, knots)
    values = np.empty((len(config.quantiles), knots.size))
    model = QuantReg(r_phi, exog)
    # the covariance statsmodels computes after the fit (unused here) divides by zero when
    # the residuals vanish; the quantile coefficients themselves are unaffected
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", IterationLimitWarning)
        for i, q in enumerate(config.quantiles):
            values[i] = at_knots @ model.fit(q=q, max_iter=2000, p_tol=_QR_TOLERANCE).params
    return knots, np.clip(np.sort(values, axis=0), 0.0, 1.0)


def _segmented_sse(xs: NDArray[np.float64], ys: NDArray[np.float64],
                   weights: NDArray[np.float64], grid: NDArray[np.float64]
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Least squares of y = c + s·min(x − b, 0) for every breakpoint b of ``grid``.

    ``xs`` is sorted; ``weights`` (B, N) are bootstrap counts (a row of ones is the plain
    fit). Prefix sums give every breakpoint's normal equations at once, O(B·(N + G)).
    Returns SSE, slope s and plateau c, each (B, G); SSE is the constant fit's where s ≤ 0.
    """
    zero = np.zeros((weights.shape[0], 1))

    def prefix(v: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.concatenate([zero, np.cumsum(weights * v, axis=1)], axis=1)

    idx = np.searchsorted(xs, grid)  # points left of b: x < b
    sw, sx, sxx = prefix(np.ones_like(xs)), prefix(xs), prefix(xs * xs)
    sy, sxy = prefix(ys), prefix(xs * ys)
    w_tot, y_tot, yy_tot = sw[:, -1:], sy[:, -1:], prefix(ys * ys)[:, -1:]
    b = grid[None, :]
    su = sx[:, idx] - b * sw[:, idx]  # Σ w u with u = min(x − b, 0)
    suu = sxx[:, idx] - 2 * b * sx[:, idx] + b * b * sw[:, idx]
    suy = sxy[:, idx] - b * sy[:, idx]
    var_u = suu - su * su / w_tot
    cov = suy - su * y_tot / w_tot
    sst = yy_tot - y_tot * y_tot / w_tot
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = np.where(var_u > 1e-12 * w_tot, cov / var_u, 0.0)
    rising = slope > 0
    sse = np.where(rising, sst - slope * cov, sst)
    plateau = (y_tot - slope * su) / w_tot
    return sse, slope, plateau


def fit_saturation(r_d: NDArray[np.float64], r_phi: NDArray[np.float64], config: BandsConfig,
                   span: tuple[float, float]) -> dict[str, Any]:
    """Saturation R_d: the breakpoint b of R_Φ = c + s·min(R_d − b, 0) (paper §4.2).

    The breakpoint is found by grid search over ``span`` (the band's knot range), each
    candidate solved by least squares. Trials whose residual exceeds ``config.outlier_mad``
    robust standard deviations (1.4826·MAD, at least 0.01) of that first fit are left out
    and the fit is repeated (one trial whose Φ was not detected has the leverage to move b
    by 0.1). The 95 % interval is the percentile interval of the breakpoints of
    ``config.n_bootstrap`` resamples of the remaining trials.

    Returns
    -------
    dict
        ``status``: ``ok``; ``flat`` when the rise-then-plateau does not beat a constant at
        level ``config.saturation_alpha`` (F-test, 2 extra parameters) — R_Φ is saturated
        over the whole range and ``saturation_r_d`` is the range's lower end; ``no_plateau``
        when the best breakpoint is the range's upper end (R_Φ still rising, no saturation
        seen: ``saturation_r_d`` None). Plus ``reason``, ``saturation_r_d`` and its ``_lo``,
        ``_hi``, ``saturation_r_phi`` (plateau c), ``slope`` (s), ``p_value`` and
        ``n_outliers``.
    """
    order = np.argsort(r_d, kind="stable")
    xs, ys = r_d[order], r_phi[order]
    grid = np.linspace(span[0], span[1], _GRID_SIZE)
    sse, slope, plateau = _segmented_sse(xs, ys, np.ones((1, xs.size)), grid)
    j = int(np.argmin(sse[0]))
    resid = ys - (plateau[0, j] + slope[0, j] * np.minimum(xs - grid[j], 0.0))
    mad = float(np.median(np.abs(resid - np.median(resid))))
    scale = max(1.4826 * mad, _MIN_RESIDUAL_SCALE)
    keep = np.abs(resid - np.median(resid)) <= config.outlier_mad * scale
    n_outliers = int(xs.size - keep.sum())
    xs, ys = xs[keep], ys[keep]
    n = xs.size
    rng = np.random.default_rng(config.seed)
    boot = rng.multinomial(n, np.full(n, 1.0 / n), size=config.n_bootstrap).astype(float)
    weights = np.vstack([np.ones((1, n)), boot])
    sse, slope, plateau = _segmented_sse(xs, ys, weights, grid)
    best = np.argmin(sse, axis=1)
    sse0 = float(np.sum((ys - ys.mean()) ** 2))
    sse1 = float(sse[0, best[0]])
    dof = n - 3
    if sse0 <= 1e-12 * n or dof <= 0:  # constant R_Φ (or too few points): nothing rises
        p_value = 1.0
    else:
        f_stat = ((sse0 - sse1) / 2) / (sse1 / dof) if sse1 > 0 else np.inf
        p_value = float(stats.f.sf(f_stat, 2, dof))
    result: dict[str, Any] = {
        "status": "ok", "reason": None, "saturation_r_d": float(grid[best[0]]),
        "saturation_r_d_lo": None, "saturation_r_d_hi": None,
        "saturation_r_phi": float(plateau[0, best[0]]), "slope": float(slope[0, best[0]]),
        "p_value": p_value, "n_outliers": n_outliers,
    }
    if p_value >= config.saturation_alpha or slope[0, best[0]] <= 0:
        result.update(status="flat", saturation_r_d=float(span[0]), slope=0.0,
                      saturation_r_phi=float(ys.mean()),
                      reason=f"no rise of R_Φ with R_d (F-test p = {p_value:.3g}): "
                             "saturated over the whole R_d range")
        return result
    if best[0] == grid.size - 1:
        result.update(status="no_plateau", saturation_r_d=None,
                      reason="R_Φ still rises at the top of the R_d range: no saturation seen")
        return result
    lo, hi = np.percentile(grid[best[1:]], [2.5, 97.5])
    result.update(saturation_r_d_lo=float(lo), saturation_r_d_hi=float(hi))
    return result


#: ``r_phi_saturation.decision_status`` (docs/method.md §Decision thresholds)
DECISION_STATUSES = ("ok", "always", "no_switch", "insufficient_data")
# a HAMP primitive without Φ: a token between dashes (or the ends) that has no Φ
_PHI_FREE_PRIMITIVE = rf"(?:^|-)[^-{PHI}]+(?=-|$)"


def phi_lasts_the_scope(hamps: pd.DataFrame) -> pd.DataFrame:
    """Whether Φ lasts each trial's scope: every primitive of its HAMP has Φ active.

    ``ΦPO``, ``ΦP-ΦPO`` or ``ΦPO-ΦP`` (a late or early hand rotation) count; ``PO-ΦPO`` does
    not: Φ-free time longer than ``[primitives] min_segment_s`` survived the segmentation
    (docs/method.md §Segments, §Decision thresholds).

    Parameters
    ----------
    hamps
        The ``hamps`` table: ``trial_id, scope, hamp``.

    Returns
    -------
    DataFrame
        ``trial_id, scope, phi_lasts`` (bool), one row per HAMP.
    """
    hamp = hamps["hamp"].astype(str)
    lasts = ~hamp.str.contains(_PHI_FREE_PRIMITIVE, regex=True)
    return pd.DataFrame({"trial_id": hamps["trial_id"].astype(str).to_numpy(),
                         "scope": hamps["scope"].astype(str).to_numpy(),
                         "phi_lasts": lasts.to_numpy(dtype=bool)})


def _threshold_errors(ys: NDArray[np.float64], weights: NDArray[np.float64]
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Wrong decisions of the rule "Φ lasts iff R_d ≥ cut" at every cut k = 0 … N.

    ``ys`` (N,) are 0/1 in ascending R_d, ``weights`` (B, N) bootstrap counts (a row of ones
    is the plain data); cut k decides not-ΦPO for the first k movements and ΦPO for the
    rest. Prefix sums give every cut at once, O(B·N). Returns the weighted errors, the
    Φ-lasting weight at and above the cut and the weight there, each (B, N + 1).
    """
    zero = np.zeros((weights.shape[0], 1))
    ones_below = np.concatenate([zero, np.cumsum(weights * ys, axis=1)], axis=1)
    w_below = np.concatenate([zero, np.cumsum(weights, axis=1)], axis=1)
    ones_above = ones_below[:, -1:] - ones_below
    w_above = w_below[:, -1:] - w_below
    return ones_below + (w_above - ones_above), ones_above, w_above


def _central_minimum(errors: NDArray[np.float64]) -> NDArray[np.int64]:
    """Per row, the middle one of the cuts with the fewest errors.

    Ties (a range of equally good cuts) take the centre; of an even count the lower one.
    """
    is_min = errors <= errors.min(axis=1, keepdims=True)
    count = np.cumsum(is_min, axis=1)
    middle = (count[:, -1:] + 1) // 2
    return np.asarray(np.argmax(count >= middle, axis=1), dtype=np.int64)


def fit_decision(r_d: NDArray[np.float64], phi_lasts: NDArray[np.bool_], config: BandsConfig
                 ) -> dict[str, Any]:
    """Fig. 8's threshold: R_d from which Φ lasting the scope is the majority (paper §5.2).

    The threshold rule "ΦPO iff R_d ≥ c" with the fewest wrong decisions on the data (the
    maximum-score estimator of a threshold): its population value is where P(Φ lasts | R_d)
    crosses 1/2 for any monotone P, whatever the levels below and above, and it is exact for
    a step (separated data, where a logistic fit has no estimate). c is the midpoint between
    the movements on either side of the best cut (the centre of a tie). The 95 % interval
    is the percentile interval of ``config.n_bootstrap`` resamples (``config.seed``), a
    resample without a switch counting as the largest R_d.

    Parameters
    ----------
    r_d, phi_lasts
        Shape (N,): R_d of the scope and whether Φ lasts it (:func:`phi_lasts_the_scope`).
    config
        ``min_trials``, ``n_bootstrap``, ``seed``, ``saturation_alpha`` (level of the
        binomial test).

    Returns
    -------
    dict
        ``decision_status``: ``ok``; ``always`` when Φ lasts in the majority from the lowest
        R_d on (``decision_r_d`` = the lowest R_d); ``no_switch`` when no threshold leaves a
        Φ-lasting majority at and above it that a one-sided binomial test against 1/2 finds
        at level ``saturation_alpha`` (``decision_r_d`` None); ``insufficient_data`` under
        ``min_trials`` movements. Plus ``decision_reason``, ``decision_n``,
        ``decision_n_phi_lasts``, ``decision_r_d`` and its ``_lo``, ``_hi``,
        ``decision_error_rate`` and ``decision_p_value``.
    """
    keep = np.isfinite(r_d)
    order = np.argsort(r_d[keep], kind="stable")
    xs = r_d[keep][order]
    ys = np.asarray(phi_lasts, dtype=bool)[keep][order].astype(float)
    n = xs.size
    result: dict[str, Any] = {
        "decision_status": "insufficient_data", "decision_reason": None, "decision_n": n,
        "decision_n_phi_lasts": int(ys.sum()), "decision_r_d": None, "decision_r_d_lo": None,
        "decision_r_d_hi": None, "decision_error_rate": None, "decision_p_value": None}
    if n < config.min_trials:
        return result | {"decision_reason": f"{n} movements with R_d and a HAMP (at least "
                                            f"{config.min_trials} are needed)"}
    rng = np.random.default_rng(config.seed)
    boot = rng.multinomial(n, np.full(n, 1.0 / n), size=config.n_bootstrap).astype(float)
    errors, ones_above, w_above = _threshold_errors(ys, np.vstack([np.ones((1, n)), boot]))
    tied = np.concatenate([[False], xs[1:] <= xs[:-1], [False]])  # no cut inside a tie
    errors[:, tied] = np.inf
    best = _central_minimum(errors)
    # cut k: the lowest R_d (k = 0), between the movements k − 1 and k, past the largest
    cuts = np.concatenate([xs[:1], 0.5 * (xs[:-1] + xs[1:]), xs[-1:]])
    k = int(best[0])
    above, lasting = round(w_above[0, k]), round(ones_above[0, k])
    p_value = float(stats.binom.sf(lasting - 1, above, 0.5)) if above else 1.0
    result.update(decision_error_rate=float(errors[0, k]) / n, decision_p_value=p_value)
    if k == n or p_value >= config.saturation_alpha:
        reason = ("Φ lasts the scope in no majority of the movements above any R_d"
                  if k == n else
                  f"{lasting} of the {above} movements from R_d {cuts[k]:.3g} on have Φ "
                  f"lasting the scope: no significant majority (binomial p = {p_value:.3g})")
        return result | {"decision_status": "no_switch", "decision_reason": reason}
    lo, hi = np.percentile(cuts[best[1:]], [2.5, 97.5])
    result.update(decision_status="ok", decision_r_d=float(cuts[k]),
                  decision_r_d_lo=float(lo), decision_r_d_hi=float(hi))
    if k == 0:
        result.update(decision_status="always",
                      decision_reason="Φ lasts the scope in the majority of the movements "
                                      "from the lowest R_d on: ΦPO throughout")
    return result


def _scope_decisions(of_task: pd.DataFrame, lasts: pd.DataFrame | None, config: BandsConfig
                     ) -> dict[str, dict[str, Any]]:
    """:func:`fit_decision` per scope, nested as Fig. 8.

    The phases are estimated among the movements below the whole movement's threshold
    (none when its status is ``always``), all of them when it has none.
    """
    out: dict[str, dict[str, Any]] = {}
    below = np.ones(len(of_task), dtype=bool)
    for scope in SCOPES:
        x_col = SCOPE_COLUMNS[scope][0]
        if lasts is None:
            y = np.zeros(len(of_task), dtype=bool)
            has = np.zeros(len(of_task), dtype=bool)
        else:
            col = lasts.get(scope)
            values = (pd.Series(np.nan, index=of_task.index) if col is None else
                      of_task["trial_id"].astype(str).map(col))
            has = values.notna().to_numpy()
            y = values.eq(True).to_numpy(dtype=bool)
        use = has & below if scope != "whole" else has
        fit = fit_decision(of_task[x_col].to_numpy(dtype=float)[use], y[use], config)
        if fit["decision_status"] == "insufficient_data" and lasts is None:
            fit["decision_reason"] = "no HAMPs (the hamps table is empty)"
        elif fit["decision_status"] == "insufficient_data" and scope != "whole" \
                and not below.all():
            fit["decision_reason"] = (f"{fit['decision_reason']}, among the movements below "
                                      "the whole-movement threshold")
        out[scope] = fit
        if scope == "whole" and fit["decision_status"] in ("ok", "always"):
            below = of_task["r_d"].to_numpy(dtype=float) < fit["decision_r_d"]
    return out


def compute_r_phi_bands(durations: pd.DataFrame, config: BandsConfig,
                        hamps: pd.DataFrame | None = None
                        ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """R_Φ–R_d bands and saturation per task and scope (paper Fig. 6, §4.2).

    Parameters
    ----------
    durations
        The ``durations`` table (:func:`compute_durations`); only ``status == 'ok'`` rows
        with finite R_d and R_Φ of the scope are used.
    config
        The ``[bands]`` section.

    Returns
    -------
    bands, saturation
        ``bands``: columns ``tables.R_PHI_BANDS_COLUMNS``, one row per knot of every fitted
        task and scope. ``saturation``: ``tables.R_PHI_SATURATION_COLUMNS``, one row per task
        and scope; ``status`` is ``insufficient_data`` (with the count in ``reason``) when
        fewer than ``config.min_trials`` trials qualify, and then no band rows exist;
        ``decision_*`` are Fig. 8's thresholds (:func:`fit_decision`) from ``hamps``
        (``trial_id, scope, hamp``; None or empty: ``insufficient_data``).
    """
    band_rows: list[pd.DataFrame] = []
    sat_rows: list[dict[str, Any]] = []
    ok = durations[durations["status"].eq("ok")]
    lasts = None
    if hamps is not None and len(hamps):
        lasts = phi_lasts_the_scope(hamps).pivot(index="trial_id", columns="scope",
                                                 values="phi_lasts")
    for task in sorted(durations["task"].dropna().unique()):
        of_task = ok[ok["task"].eq(task)]
        decisions = _scope_decisions(of_task, lasts, config)
        for scope in SCOPES:
            x_col, y_col = SCOPE_COLUMNS[scope]
            x = of_task[x_col].to_numpy(dtype=float)
            y = of_task[y_col].to_numpy(dtype=float)
            keep = np.isfinite(x) & np.isfinite(y)
            x, y = x[keep], y[keep]
            row: dict[str, Any] = {"task": task, "scope": scope, "n": int(x.size),
                                   **decisions[scope]}
            if x.size < config.min_trials or np.unique(x).size < 3:
                sat_rows.append(row | {
                    "status": "insufficient_data",
                    "reason": f"{x.size} trials with R_d and R_Φ (at least "
                              f"{config.min_trials} distinct are needed): band not fitted"})
                continue
            knots, values = fit_band(x, y, config)
            band_rows.append(pd.DataFrame({
                "task": task, "scope": scope, "knot": np.arange(knots.size), "r_d": knots,
                "lo": values[0], "median": values[1], "hi": values[2]}))
            sat_rows.append(row | fit_saturation(x, y, config, (knots[0], knots[-1])))
    bands = (pd.concat(band_rows, ignore_index=True) if band_rows
             else pd.DataFrame(columns=list(tables.R_PHI_BANDS_COLUMNS)))
    saturation = pd.DataFrame(sat_rows, columns=list(tables.R_PHI_SATURATION_COLUMNS))
    return (typed(bands.loc[:, list(tables.R_PHI_BANDS_COLUMNS)], schema.R_PHI_BANDS),
            typed(saturation, schema.R_PHI_SATURATION))


#: movements columns this stage reads
MOVEMENT_COLUMNS = ("trial_id", "participant", "task", "status", "reason", "phi_status",
                    "phi_ill_share", "T_s", "T1_s", "T2_s", "delta_phi_rad", "delta_phi1_rad",
                    "delta_phi2_rad", "delta_p_m", "delta_p1_m", "delta_p2_m")
#: element_durations columns this stage reads
ELEMENT_COLUMNS = ("trial_id", "T_phi_s", "T_p_s", "T_o_s", "T_phi1_s", "T_phi2_s")
#: hamps columns this stage reads (for the decision thresholds)
HAMP_COLUMNS = ("trial_id", "scope", "hamp")


def compute(inputs: Mapping[str, pd.DataFrame], config: BandsConfig,
            swivel: SwivelConfig) -> dict[str, pd.DataFrame]:
    """``durations`` (:func:`compute_durations`), its bands, saturation and decisions."""
    durations = compute_durations(inputs[tables.MOVEMENTS], inputs[tables.ELEMENT_DURATIONS],
                                  include_ill_conditioned=swivel.include_ill_conditioned)
    bands, saturation = compute_r_phi_bands(durations, config, inputs.get(tables.HAMPS))
    return {tables.DURATIONS: durations, tables.R_PHI_BANDS: bands,
            tables.R_PHI_SATURATION: saturation}


STAGE: Stage = Stage(
    name="durations",
    inputs=(Input(tables.MOVEMENTS, MOVEMENT_COLUMNS, order_by=("trial_id",)),
            Input(tables.ELEMENT_DURATIONS, ELEMENT_COLUMNS, order_by=("trial_id",)),
            Input(tables.HAMPS, HAMP_COLUMNS, order_by=("trial_id", "scope"), optional=True)),
    outputs=(tables.DURATIONS, tables.R_PHI_BANDS, tables.R_PHI_SATURATION),
    config_sections=("bands", "swivel"),
    compute=compute,
)
