"""Static human-like swivel angle as a function of the target (paper §5.1).

The planner needs the swivel angle Φ of a human-like static posture at the start and at the
target. Model (in the spirit of Zanchettin et al. 2013, linear in the wrist position):

    Φ = c0 + c_f·x_f + c_l·x_l + c_u·x_u,    x = (W − S) / L  in the body frame,

with S and W the shoulder and wrist, L = |E − S| + |W − E| the arm length of that posture,
and (x_f, x_l, x_u) the components along the trial's body axes forward, left (= up ×
forward) and up (docs/architecture.md "Frames"). Φ is the swivel angle (docs/method.md)
(:func:`pipeline.kinematics.swivel.swivel_angle`) of the posture. The static postures are
the frames at the start and end of every ok movement (t0 and t0 + T). Postures whose
shoulder–wrist line is within ``[posture] min_sw_tilt_deg`` of vertical are left out: there
Φ's reference direction (−up projected ⟂ SW) is ill-conditioned.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from pipeline import schema, tables
from pipeline.config import PostureConfig
from pipeline.domain.angles import wrap_angle
from pipeline.kinematics.swivel import swivel_angle, up_vector
from pipeline.schema import typed
from pipeline.stages.base import Input, Stage

TERMS: tuple[str, ...] = ("intercept", "forward", "left", "up")
FORM = "phi_rad = intercept + forward*x_f + left*x_l + up*x_u; x = (W - S)/arm_length_m"
INPUTS: tuple[str, ...] = ("x_f", "x_l", "x_u")

_JOINTS = ("s_x", "s_y", "s_z", "e_x", "e_y", "e_z", "w_x", "w_y", "w_z")
_BODY = ("up_axis", "fwd_x", "fwd_y", "fwd_z")
#: a posture's time may pass its frame's by this much (s): the frame at or just before it
_AT_OR_BEFORE_S = 1e-6


def static_postures(movements: pd.DataFrame, trials: pd.DataFrame, frames: pd.DataFrame
                    ) -> pd.DataFrame:
    """The start and end posture of every ok movement, with the trial's body axes.

    Parameters
    ----------
    movements
        ``trial_id, task, status, t0_s, T_s`` (s).
    trials
        ``trial_id, up_axis, fwd_x, fwd_y, fwd_z``.
    frames
        ``arm_frames``: ``trial_id, t_s`` and the joints ``s_x .. w_z`` (m).

    Returns
    -------
    DataFrame
        ``trial_id, task, pose, t_s, up_axis, fwd_x..fwd_z, s_x..w_z``, two rows per ok
        movement with frames (``pose`` 'start' at t0, then 'end' at t0 + T), by trial id. A
        pose's frame is the last one at or before its time (the time clamped to the
        recording; ``_AT_OR_BEFORE_S`` absorbs rounding), ``t_s`` that frame's time.
    """
    columns = ["trial_id", "task", "pose", "t_s", *_BODY, *_JOINTS]
    codes, ids = pd.factorize(frames["trial_id"])
    t = frames["t_s"].to_numpy(np.float64)
    step, dt = np.diff(codes), np.diff(t)
    order = (np.arange(codes.size) if np.all((step > 0) | ((step == 0) & (dt >= 0)))
             else np.lexsort((t, codes)))  # frames by trial, then time
    codes, t = codes[order], t[order]
    first = np.searchsorted(codes, np.arange(len(ids)), side="left")
    last = np.searchsorted(codes, np.arange(len(ids)), side="right") - 1

    ok = movements[movements["status"].eq("ok") & movements["trial_id"].isin(ids)
                   & movements["trial_id"].isin(trials["trial_id"])]
    ok = ok.sort_values("trial_id", kind="stable")
    code = np.repeat(pd.Index(ids).get_indexer(pd.Index(ok["trial_id"])), 2)
    t0 = ok["t0_s"].to_numpy(np.float64)
    when = np.column_stack([t0, t0 + ok["T_s"].to_numpy(np.float64)]).ravel()
    when = np.minimum(np.maximum(when, t[first[code]]), t[last[code]]) + _AT_OR_BEFORE_S
    picked = np.array([lo + int(np.searchsorted(t[lo:hi + 1], w, side="right")) - 1
                       for lo, hi, w in zip(first[code], last[code], when, strict=True)],
                      dtype=np.intp)
    rows = order[picked]
    body = trials.drop_duplicates("trial_id").set_index("trial_id").loc[
        ok["trial_id"].repeat(2), list(_BODY)]
    out = pd.DataFrame({
        "trial_id": ok["trial_id"].repeat(2).to_numpy(),
        "task": ok["task"].repeat(2).to_numpy(),
        "pose": np.tile(np.array(["start", "end"], dtype=object), len(ok)),
        "t_s": t[picked],
        **{c: body[c].to_numpy() for c in _BODY},
        **{c: frames[c].to_numpy(np.float64)[rows] for c in _JOINTS},
    })
    return out[columns]


def posture_features(postures: pd.DataFrame) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                       NDArray[np.float64], NDArray[np.float64]]:
    """Body-frame wrist position, Φ, arm length and shoulder–wrist tilt of static postures.

    Parameters
    ----------
    postures
        Rows with ``up_axis, fwd_x..fwd_z, s_x..s_z, e_x..e_z, w_x..w_z`` (metres).

    Returns
    -------
    x, phi_rad, arm_length_m, tilt_deg
        ``x`` (N, 3): (W − S)/L along forward, left, up; Φ (N,) in (−π, π]; L (N,);
        the angle (N,) between SW and the vertical, degrees.
    """
    s = postures[["s_x", "s_y", "s_z"]].to_numpy(dtype=float)
    e = postures[["e_x", "e_y", "e_z"]].to_numpy(dtype=float)
    w = postures[["w_x", "w_y", "w_z"]].to_numpy(dtype=float)
    labels, which = np.unique(postures["up_axis"].to_numpy(dtype=str), return_inverse=True)
    up = np.stack([up_vector(a) for a in labels])[which] if len(postures) else np.zeros((0, 3))
    fwd = postures[["fwd_x", "fwd_y", "fwd_z"]].to_numpy(dtype=float)
    left = np.cross(up, fwd)
    length = np.linalg.norm(e - s, axis=1) + np.linalg.norm(w - e, axis=1)
    sw = w - s
    x = np.stack([np.sum(sw * axis, axis=1) for axis in (fwd, left, up)], axis=1)
    x = x / length[:, None]
    with np.errstate(invalid="ignore"):
        cos_tilt = np.abs(np.sum(sw * up, axis=1)) / np.linalg.norm(sw, axis=1)
    tilt = np.degrees(np.arccos(np.clip(cos_tilt, 0.0, 1.0)))
    phi = np.full(len(postures), np.nan)
    for i, axis in enumerate(labels):  # swivel_angle takes one up vector per call
        rows = which == i
        phi[rows] = swivel_angle(s[rows], e[rows], w[rows], up_vector(axis), unwrap=False)
    return x, phi, length, tilt


def _wrapped_rms_deg(residual_rad: NDArray[np.float64]) -> float:
    wrapped = wrap_angle(residual_rad)
    return float(np.degrees(np.sqrt(np.mean(wrapped**2))))


def _design(x: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.column_stack([np.ones(len(x)), x])


def fit_swivel_model(x: NDArray[np.float64], phi_rad: NDArray[np.float64],
                     groups: NDArray[Any], config: PostureConfig) -> dict[str, Any]:
    """Least-squares fit of Φ on [1, x] with an in-sample and a held-out RMS error.

    Parameters
    ----------
    x, phi_rad
        Features (N, 3) and swivel angles (N,) of the postures.
    groups
        (N,) trial ids: the postures of one trial are held out together, a random
        ``config.holdout_fraction`` of the trials (seed ``config.seed``).

    Returns
    -------
    dict
        ``coefficients_rad`` (4,) fitted on all postures (order ``TERMS``),
        ``rms_error_deg`` of that fit, ``heldout_rms_error_deg`` of a fit on the others,
        ``n``, ``n_heldout``.
    """
    design = _design(x)
    coef = np.linalg.lstsq(design, phi_rad, rcond=None)[0]
    trials = np.unique(groups)
    rng = np.random.default_rng(config.seed)
    n_out = max(1, round(config.holdout_fraction * trials.size))
    held = np.isin(groups, rng.choice(trials, size=n_out, replace=False))
    train_coef = np.linalg.lstsq(design[~held], phi_rad[~held], rcond=None)[0]
    return {
        "coefficients_rad": coef,
        "rms_error_deg": _wrapped_rms_deg(phi_rad - design @ coef),
        "heldout_rms_error_deg": _wrapped_rms_deg(phi_rad[held] - design[held] @ train_coef),
        "n": int(phi_rad.size), "n_heldout": int(held.sum()),
    }


def compute_swivel_model(postures: pd.DataFrame, config: PostureConfig
                         ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The static swivel-angle model per task.

    Parameters
    ----------
    postures
        Static postures (:func:`static_postures`): ``trial_id, task, up_axis,
        fwd_x..fwd_z, s_x..w_z``.
    config
        The ``[posture]`` section.

    Returns
    -------
    terms, fit
        ``terms``: ``tables.SWIVEL_MODEL_COLUMNS``, one row per task and term of ``TERMS``
        (radians per unit of normalised wrist position). ``fit``:
        ``tables.SWIVEL_MODEL_FIT_COLUMNS``, one row per task; ``insufficient_data`` with a
        reason when fewer than ``config.min_postures`` usable postures remain.
    """
    x, phi, length, tilt = posture_features(postures)
    usable = np.isfinite(phi) & np.all(np.isfinite(x), axis=1) & (tilt >= config.min_sw_tilt_deg)
    term_rows: list[dict[str, Any]] = []
    fit_rows: list[dict[str, Any]] = []
    tasks = postures["task"].to_numpy()
    for task in sorted(postures["task"].dropna().unique()):
        rows = usable & (tasks == task)
        n_trials = postures.loc[rows, "trial_id"].nunique()
        base: dict[str, Any] = {"task": task, "n": int(rows.sum()),
                                "arm_length_m": float(np.median(length[rows]))
                                if rows.any() else None}
        if rows.sum() < config.min_postures or n_trials < 2:
            fit_rows.append(base | {
                "status": "insufficient_data",
                "reason": f"{int(rows.sum())} usable static postures (at least "
                          f"{config.min_postures} from 2 trials needed; postures with the "
                          f"shoulder-wrist line within {config.min_sw_tilt_deg} deg of "
                          "vertical are excluded)"})
            continue
        fit = fit_swivel_model(x[rows], phi[rows], postures.loc[rows, "trial_id"].to_numpy(),
                               config)
        term_rows += [{"task": task, "term": t, "coefficient_rad": float(c)}
                      for t, c in zip(TERMS, fit.pop("coefficients_rad"), strict=True)]
        fit_rows.append(base | fit | {"status": "ok", "reason": None})
    terms = pd.DataFrame(term_rows, columns=list(tables.SWIVEL_MODEL_COLUMNS))
    fits = pd.DataFrame(fit_rows, columns=list(tables.SWIVEL_MODEL_FIT_COLUMNS))
    return typed(terms, schema.SWIVEL_MODEL), typed(fits, schema.SWIVEL_MODEL_FIT)


def compute(inputs: Mapping[str, pd.DataFrame], config: PostureConfig
            ) -> dict[str, pd.DataFrame]:
    """``swivel_model`` and its fit from the static postures of the ok movements."""
    postures = static_postures(inputs[tables.MOVEMENTS], inputs[tables.TRIALS],
                               inputs[tables.ARM_FRAMES])
    terms, fits = compute_swivel_model(postures, config)
    return {tables.SWIVEL_MODEL: terms, tables.SWIVEL_MODEL_FIT: fits}


STAGE: Stage = Stage(
    name="posture",
    inputs=(Input(tables.MOVEMENTS, ("trial_id", "task", "status", "t0_s", "T_s"),
                  order_by=("trial_id",)),
            Input(tables.ARM_FRAMES, ("trial_id", "t_s", *_JOINTS),
                  order_by=("trial_id", "frame")),
            Input(tables.TRIALS, ("trial_id", *_BODY), order_by=("trial_id",))),
    outputs=(tables.SWIVEL_MODEL, tables.SWIVEL_MODEL_FIT),
    config_sections=("posture",),
    compute=compute,
)
