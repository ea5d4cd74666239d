"""Per-frame arm kinematics of one recording: the ``arm_frames`` values (NumPy, vectorised).

From the shoulder S, elbow E, wrist W and fingertip F positions and the wrist's world
rotation: the hand position P = F and orientation O (a sign-continuous unit quaternion),
the swivel angle Φ of the arm triangle about the shoulder–wrist line (paper eq. 1, unwrapped),
and the three speeds |dP/dt|, |dΦ/dt| and the hand's angular speed taken after a zero-lag
low-pass (:func:`~pipeline.kinematics.signals.lowpass_zero_lag`). Everything is given as
arrays and numbers; nothing here reads files or configuration.
:func:`arm_frame_columns_batch` takes several recordings (:class:`ArmTrack`) at once, the
per-frame steps over their stacked frames; :func:`arm_frame_columns` is it for one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pipeline.kinematics.rotations import make_sign_continuous, quaternion_from_matrix
from pipeline.kinematics.signals import (
    angular_speed,
    fill_gaps,
    linear_speed,
    lowpass_zero_lag,
    scalar_speed,
)
from pipeline.kinematics.swivel import phi_conditioned, swivel_angle, unwrap_finite
from pipeline.tables import ARM_FRAMES_COLUMNS

if TYPE_CHECKING:
    import pandas as pd

FloatArray = NDArray[np.float64]


def _span_slice(span: tuple[int, int] | None, n: int) -> slice:
    """The analysed frames ``first .. last`` (inclusive) as a slice (all when ``span`` is None).

    Raises
    ------
    ValueError
        When the span is not 0 ≤ first ≤ last < n.
    """
    if span is None:
        return slice(0, n)
    first, last = (int(i) for i in span)
    if not 0 <= first <= last < n:
        raise ValueError(f"span {tuple(span)} must be (first, last) frames with "
                         f"0 <= first <= last < {n}")
    return slice(first, last + 1)


@dataclass(frozen=True)
class ArmTrack:
    """The inputs of one recording's ``arm_frames`` values (:func:`arm_frame_columns_batch`).

    The arguments of :func:`arm_frame_columns` that differ from recording to recording:
    S, E, W, F (N, 3) m, the wrist's world rotations (N, 3, 3), Δt (s), the unit up vector
    (3,), the analysed span and the interpolated frames.
    """

    shoulder: FloatArray
    elbow: FloatArray
    wrist: FloatArray
    fingertip: FloatArray
    wrist_rotation: FloatArray
    frame_time_s: float
    up: FloatArray
    span: tuple[int, int] | None = None
    interpolated: NDArray[np.bool_] | None = None


def arm_frame_columns(shoulder: FloatArray, elbow: FloatArray, wrist: FloatArray,
                      fingertip: FloatArray, wrist_rotation: FloatArray, *,
                      frame_time_s: float, up: ArrayLike, cutoff_hz: float | None,
                      order: int, span: tuple[int, int] | None = None,
                      interpolated: NDArray[np.bool_] | None = None,
                      min_elbow_flexion_deg: float = 0.0,
                      min_sw_tilt_deg: float = 0.0) -> dict[str, NDArray[Any]]:
    """The ``arm_frames`` values of one recording, one NumPy column per field.

    Positions are stored as given; O is the wrist rotation as a quaternion (w, x, y, z),
    sign-continuous from frame to frame; Φ is ``swivel_angle(S, E, W, up)`` (paper eq. 1)
    unwrapped, NaN where the arm is straight or SW is vertical. The speeds come from
    low-passed signals of the analysed span only (docs/method.md §Filtering and speeds):
    |dP/dt| of F (m/s), |dΦ/dt| of Φ (rad/s) and the hand's angular speed from consecutive
    filtered, renormalised quaternions (rad/s); outside the span they are NaN. Φ enters its
    filter only on conditioned frames (:func:`~pipeline.kinematics.swivel.phi_conditioned`,
    docs/method.md §Swivel conditioning): the others are gaps, linearly interpolated after
    Φ is unwrapped over the conditioned frames, and get a NaN |dΦ/dt|.

    Parameters
    ----------
    shoulder, elbow, wrist, fingertip
        S, E, W, F positions (m), shape (N, 3) each.
    wrist_rotation
        World rotation matrices of the wrist (hand orientation O), shape (N, 3, 3).
    frame_time_s
        Sampling interval (s).
    up
        Unit up vector of the positions' frame, shape (3,).
    cutoff_hz, order
        Butterworth cutoff (Hz) and order of the zero-lag low-pass; ``cutoff_hz=None``
        takes the speeds of the unfiltered signals.
    span
        The first and last analysed frame, both included (a leading or trailing rest pose
        left out; :class:`~pipeline.kinematics.cleaning.CleanedTracks` ``span``); None:
        every frame.
    interpolated
        (N,) bool, the frames whose positions were interpolated over a gap or glitch
        (stored as given); None: none.
    min_elbow_flexion_deg, min_sw_tilt_deg
        ``[swivel]`` thresholds of the conditioning (deg); 0 leaves out only the frames
        where Φ is undefined.

    Returns
    -------
    dict
        The columns of :data:`pipeline.tables.ARM_FRAMES_COLUMNS` after ``trial_id``, in
        that order, each of shape (N,): ``frame`` int32, ``excluded``, ``interpolated``
        and ``phi_conditioned`` bool, the others float64.

    Raises
    ------
    ValueError
        When the cutoff is not below the Nyquist frequency 1 / (2 ``frame_time_s``), the
        span is not inside the frames or ``interpolated`` is not of shape (N,).
    """
    track = ArmTrack(shoulder, elbow, wrist, fingertip, wrist_rotation, frame_time_s,
                     np.asarray(up, dtype=np.float64), span, interpolated)
    (columns,) = arm_frame_columns_batch([track], cutoff_hz=cutoff_hz, order=order,
                                         min_elbow_flexion_deg=min_elbow_flexion_deg,
                                         min_sw_tilt_deg=min_sw_tilt_deg)
    if isinstance(columns, ValueError):
        raise columns
    return columns


def _checked(track: ArmTrack) -> tuple[int, slice, NDArray[np.bool_]]:
    """Frames, the analysed span as a slice and the interpolated frames (N,) of a track.

    Raises
    ------
    ValueError
        A span outside the frames, or ``interpolated`` not of shape (N,).
    """
    n = int(np.shape(track.shoulder)[0])
    inside = _span_slice(track.span, n)
    if track.interpolated is None:
        return n, inside, np.zeros(n, dtype=np.bool_)
    interpolated = np.asarray(track.interpolated, dtype=np.bool_)
    if interpolated.shape != (n,):
        raise ValueError(f"interpolated has shape {interpolated.shape}, expected ({n},)")
    return n, inside, interpolated


def _stacked(tracks: Sequence[ArmTrack], name: str) -> FloatArray:
    """One field of several tracks, their frames one after another."""
    return np.concatenate([np.asarray(getattr(t, name), dtype=np.float64) for t in tracks])


def arm_frame_columns_batch(tracks: Sequence[ArmTrack], *, cutoff_hz: float | None,
                            order: int, min_elbow_flexion_deg: float = 0.0,
                            min_sw_tilt_deg: float = 0.0
                            ) -> list[dict[str, NDArray[Any]] | ValueError]:
    """:func:`arm_frame_columns` of several recordings, their per-frame steps together.

    What is computed frame by frame (O as a quaternion, Φ before it is unwrapped, the
    conditioning) runs once over the frames of all tracks stacked (those with one up
    vector together); what runs along time (sign continuity, unwrapping, gap filling, the
    speeds) runs per track, so nothing crosses from one recording into the next; the
    low-pass filters the spans of one length and Δt as the columns of one array (column by
    column the same values as one call each). Each result is the dict
    :func:`arm_frame_columns` returns for that track, bit for bit, or the ValueError it
    raises.
    """
    results: list[dict[str, NDArray[Any]] | ValueError | None] = [None] * len(tracks)
    checked: dict[int, tuple[int, slice, NDArray[np.bool_]]] = {}
    for k, track in enumerate(tracks):
        try:
            checked[k] = _checked(track)
        except ValueError as exc:
            results[k] = exc
    ok = list(checked)
    bounds = np.cumsum([0, *(checked[k][0] for k in ok)]).tolist()
    start = dict(zip(ok, bounds[:-1], strict=True))
    quaternions = quaternion_from_matrix(_stacked([tracks[k] for k in ok], "wrist_rotation")) \
        if ok else np.empty((0, 4))
    by_up: dict[bytes, list[int]] = {}
    for k in ok:
        by_up.setdefault(np.asarray(tracks[k].up, dtype=np.float64).tobytes(), []).append(k)
    phis: dict[int, FloatArray] = {}
    conditioning: dict[int, NDArray[np.bool_]] = {}
    for members in by_up.values():
        group = [tracks[k] for k in members]
        s, e, w = (_stacked(group, name) for name in ("shoulder", "elbow", "wrist"))
        up = group[0].up
        phi_all = np.atleast_1d(swivel_angle(s, e, w, up, unwrap=False))
        cond_all = np.atleast_1d(phi_conditioned(
            s, e, w, up, min_elbow_flexion_deg=min_elbow_flexion_deg,
            min_sw_tilt_deg=min_sw_tilt_deg)) & np.isfinite(phi_all)
        at = 0
        for k in members:
            n = checked[k][0]
            phis[k] = unwrap_finite(phi_all[at:at + n])
            conditioning[k] = cond_all[at:at + n]
            at += n
    # the signals to filter of each track: F, O and Φ as the columns of one array
    signals: dict[int, FloatArray] = {}
    quats: dict[int, FloatArray] = {}
    phi_span: dict[int, FloatArray] = {}
    for k in ok:
        n, inside, _ = checked[k]
        q = make_sign_continuous(quaternions[start[k]:start[k] + n])
        quats[k] = q
        # Φ of the span's conditioned frames, unwrapped over them (a jump of more than π
        # across an ill-conditioned stretch is the reference turning, not the elbow); gaps
        # filled
        phi_in = unwrap_finite(np.where(conditioning[k][inside], phis[k][inside], np.nan))
        phi_span[k] = phi_in
        parts = [np.asarray(tracks[k].fingertip)[inside], q[inside]]
        if np.isfinite(phi_in).any():
            parts.append(fill_gaps(phi_in)[:, None])
        signals[k] = np.hstack(parts)
    by_length: dict[tuple[int, float], list[int]] = {}
    for k in ok:
        by_length.setdefault((signals[k].shape[0], float(tracks[k].frame_time_s)),
                             []).append(k)
    filtered: dict[int, FloatArray] = {}
    for (_, dt), members in by_length.items():
        try:
            together = lowpass_zero_lag(np.hstack([signals[k] for k in members]), dt,
                                        cutoff_hz, order)
        except ValueError as exc:
            for k in members:
                results[k] = exc
            continue
        at = 0
        for k in members:
            width = signals[k].shape[1]
            filtered[k] = together[:, at:at + width]
            at += width
    for k, f in filtered.items():
        track = tracks[k]
        n, inside, interpolated = checked[k]
        results[k] = _columns(track, n, inside, interpolated, quats[k], phis[k],
                              conditioning[k], f, phi_span[k])
    assert all(r is not None for r in results)
    return [r for r in results if r is not None]


def _columns(track: ArmTrack, n: int, inside: slice, interpolated: NDArray[np.bool_],
             q: FloatArray, phi: FloatArray, conditioned: NDArray[np.bool_],
             filtered: FloatArray, phi_in: FloatArray) -> dict[str, NDArray[Any]]:
    """The ``arm_frames`` columns of one track from its per-frame values and filtered span."""
    dt = track.frame_time_s
    p_f, q_f = filtered[:, :3], filtered[:, 3:7]
    phi_f = filtered[:, 7] if filtered.shape[1] > 7 else phi_in
    q_f = q_f / np.linalg.norm(q_f, axis=1, keepdims=True)
    data: dict[str, NDArray[Any]] = {
        "frame": np.arange(n, dtype=np.int32),
        "t_s": np.arange(n) * dt,
    }
    for prefix, points in (("s", track.shoulder), ("e", track.elbow), ("w", track.wrist),
                           ("f", track.fingertip)):
        for k, axis in enumerate("xyz"):
            data[f"{prefix}_{axis}"] = points[:, k]
    for k, comp in enumerate("wxyz"):
        data[f"q_{comp}"] = q[:, k]
    data["phi_rad"] = phi
    for name, speed in (("p_speed_mps", linear_speed(p_f, dt)),
                        ("phi_speed_radps", scalar_speed(phi_f, dt)),
                        ("o_speed_radps", angular_speed(q_f, dt))):
        column = np.full(n, np.nan)
        column[inside] = speed
        data[name] = column
    data["phi_speed_radps"][~conditioned] = np.nan
    excluded = np.ones(n, dtype=np.bool_)
    excluded[inside] = False
    data["excluded"] = excluded
    data["interpolated"] = interpolated
    data["phi_conditioned"] = conditioned
    return data


def compute_arm_frames(shoulder: FloatArray, elbow: FloatArray, wrist: FloatArray,
                       fingertip: FloatArray, wrist_rotation: FloatArray, *,
                       frame_time_s: float, up: ArrayLike, cutoff_hz: float | None,
                       order: int, trial_id: str = "", span: tuple[int, int] | None = None,
                       interpolated: NDArray[np.bool_] | None = None,
                       min_elbow_flexion_deg: float = 0.0,
                       min_sw_tilt_deg: float = 0.0) -> pd.DataFrame:
    """The ``arm_frames`` rows of one recording as a DataFrame.

    The values are :func:`arm_frame_columns` (same parameters); ``trial_id`` fills the
    first column (a one-category categorical).

    Returns
    -------
    DataFrame
        Columns :data:`pipeline.tables.ARM_FRAMES_COLUMNS`, one row per frame.

    Raises
    ------
    ValueError
        When the cutoff is not below the Nyquist frequency, or for a bad span or
        ``interpolated``.
    """
    import pandas as pd  # here: the ingest path builds NumPy columns, never a DataFrame

    columns = arm_frame_columns(shoulder, elbow, wrist, fingertip, wrist_rotation,
                                frame_time_s=frame_time_s, up=up, cutoff_hz=cutoff_hz,
                                order=order, span=span, interpolated=interpolated,
                                min_elbow_flexion_deg=min_elbow_flexion_deg,
                                min_sw_tilt_deg=min_sw_tilt_deg)
    n = int(np.shape(shoulder)[0])
    data: dict[str, Any] = {
        "trial_id": pd.Categorical.from_codes(np.zeros(n, dtype=np.int8),
                                              categories=pd.Index([trial_id]))} | columns
    return pd.DataFrame(data, columns=list(ARM_FRAMES_COLUMNS))
