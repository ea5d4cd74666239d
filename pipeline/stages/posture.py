"""Static human-like swivel angle as a function of the target (paper §5.1).

The planner needs the swivel angle Φ of a human-like static posture at the start and at the
target. Model (in the spirit of Zanchettin et al. 2013, linear in the wrist position):

    Φ = c0 + c_f·x_f + c_l·x_l + c_u·x_u,    x = (W − S) / L  in the body frame,

with S and W the shoulder and wrist, L = |E − S| + |W − E| the arm length of that posture,
and (x_f, x_l, x_u) the components along the trial's body axes forward, left (= up ×
forward) and up (docs/architecture.md "Frames"). Φ is the swivel angle (docs/method.md)
(:func:`pipeline.kinematics.swivel.swivel_angle`) of the posture. The static postures are
the frames at the start and end of every ok movement (t0 and t0 + T). Postures where Φ is
ill-conditioned are left out, by the rule of ``arm_frames.phi_conditioned`` with the
``[swivel]`` thresholds (:func:`pipeline.kinematics.swivel.phi_conditioned`; docs/method.md
§Swivel conditioning): an elbow bent less than ``min_elbow_flexion_deg`` (no arm plane) or a
shoulder–wrist line within ``min_sw_tilt_deg`` of vertical (Φ's reference direction, −up
projected ⟂ SW, undefined). It is evaluated on the posture's own joints, so the model
follows the ``[swivel]`` settings it is run with.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from pipeline import schema, tables
from pipeline.config import PostureConfig, SwivelConfig
from pipeline.domain.angles import wrap_angle
from pipeline.kinematics.swivel import (
    phi_conditioned_from_angles,
    swivel_angle,
    swivel_conditioning,
    up_vector,
)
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


class PostureFeatures(NamedTuple):
    """What the swivel model needs of N static postures (:func:`posture_features`)."""

    x: NDArray[np.float64]  # (N, 3): (W − S)/L along forward, left, up
    phi_rad: NDArray[np.float64]  # (N,): Φ (eq. 1), wrapped to (−π, π]
    arm_length_m: NDArray[np.float64]  # (N,): L = |E − S| + |W − E|
    elbow_flexion_deg: NDArray[np.float64]  # (N,): 0 = straight arm
    sw_tilt_deg: NDArray[np.float64]  # (N,): SW from the vertical, 0 = vertical


def posture_features(postures: pd.DataFrame) -> PostureFeatures:
    """Body-frame wrist position, Φ, arm length and the conditioning of static postures.

    Parameters
    ----------
    postures
        Rows with ``up_axis, fwd_x..fwd_z, s_x..s_z, e_x..e_z, w_x..w_z`` (metres).

    Returns
    -------
    PostureFeatures
        ``x`` (N, 3), Φ (N,) in (−π, π], L (N,) in metres, and the elbow flexion and SW tilt
        (N,) in degrees of :func:`pipeline.kinematics.swivel.swivel_conditioning`.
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
    flexion, tilt = swivel_conditioning(s, e, w, up)
    phi = np.full(len(postures), np.nan)
    for i, axis in enumerate(labels):  # swivel_angle takes one up vector per call
        rows = which == i
        phi[rows] = swivel_angle(s[rows], e[rows], w[rows], up_vector(axis), unwrap=False)
    return PostureFeatures(x, phi, length, np.atleast_1d(flexion), np.atleast_1d(tilt))


def usable_postures(features: PostureFeatures, swivel: SwivelConfig) -> NDArray[np.bool_]:
    """Postures the model is fitted on: finite x and Φ, Φ conditioned (``[swivel]``).

    The rule of ``arm_frames.phi_conditioned``
    (:func:`pipeline.kinematics.swivel.phi_conditioned_from_angles`): elbow flexion at least
    ``min_elbow_flexion_deg`` and SW tilt at least ``min_sw_tilt_deg``, both positive.
    """
    f = features
    conditioned = phi_conditioned_from_angles(
        f.elbow_flexion_deg, f.sw_tilt_deg, min_elbow_flexion_deg=swivel.min_elbow_flexion_deg,
        min_sw_tilt_deg=swivel.min_sw_tilt_deg)
    return np.asarray(np.isfinite(f.phi_rad) & np.all(np.isfinite(f.x), axis=1) & conditioned)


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


def compute_swivel_model(postures: pd.DataFrame, config: PostureConfig,
                         swivel: SwivelConfig | None = None
                         ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The static swivel-angle model per task.

    Parameters
    ----------
    postures
        Static postures (:func:`static_postures`): ``trial_id, task, up_axis,
        fwd_x..fwd_z, s_x..w_z``.
    config
        The ``[posture]`` section.
    swivel
        The ``[swivel]`` section (its conditioning thresholds, :func:`usable_postures`);
        None: its defaults.

    Returns
    -------
    terms, fit
        ``terms``: ``tables.SWIVEL_MODEL_COLUMNS``, one row per task and term of ``TERMS``
        (radians per unit of normalised wrist position). ``fit``:
        ``tables.SWIVEL_MODEL_FIT_COLUMNS``, one row per task; ``insufficient_data`` with a
        reason when fewer than ``config.min_postures`` usable postures remain.
    """
    swivel = SwivelConfig() if swivel is None else swivel
    features = posture_features(postures)
    x, phi, length = features.x, features.phi_rad, features.arm_length_m
    usable = usable_postures(features, swivel)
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
                          f"{config.min_postures} from 2 trials needed; postures with "
                          f"the elbow bent less than {swivel.min_elbow_flexion_deg} deg "
                          "or the shoulder-wrist line within "
                          f"{swivel.min_sw_tilt_deg} deg of vertical are excluded)"})
            continue
        fit = fit_swivel_model(x[rows], phi[rows], postures.loc[rows, "trial_id"].to_numpy(),
                               config)
        term_rows += [{"task": task, "term": t, "coefficient_rad": float(c)}
                      for t, c in zip(TERMS, fit.pop("coefficients_rad"), strict=True)]
        fit_rows.append(base | fit | {"status": "ok", "reason": None})
    terms = pd.DataFrame(term_rows, columns=list(tables.SWIVEL_MODEL_COLUMNS))
    fits = pd.DataFrame(fit_rows, columns=list(tables.SWIVEL_MODEL_FIT_COLUMNS))
    return typed(terms, schema.SWIVEL_MODEL), typed(fits, schema.SWIVEL_MODEL_FIT)


def compute(inputs: Mapping[str, pd.DataFrame], config: PostureConfig,
            swivel: SwivelConfig) -> dict[str, pd.DataFrame]:
    """``swivel_model`` and its fit from the static postures of the ok movements."""
    postures = static_postures(inputs[tables.MOVEMENTS], inputs[tables.TRIALS],
                               inputs[tables.ARM_FRAMES])
    terms, fits = compute_swivel_model(postures, config, swivel)
    return {tables.SWIVEL_MODEL: terms, tables.SWIVEL_MODEL_FIT: fits}


STAGE: Stage = Stage(
    name="posture",
    inputs=(Input(tables.MOVEMENTS, ("trial_id", "task", "status", "t0_s", "T_s"),
                  order_by=("trial_id",)),
            Input(tables.ARM_FRAMES, ("trial_id", "t_s", *_JOINTS),
                  order_by=("trial_id", "frame")),
            Input(tables.TRIALS, ("trial_id", *_BODY), order_by=("trial_id",))),
    outputs=(tables.SWIVEL_MODEL, tables.SWIVEL_MODEL_FIT),
    config_sections=("posture", "swivel"),
    compute=compute,
)
