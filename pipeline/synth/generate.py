"""Virtual participants: planted design, per-trial truth and BVH motion.

``compute_participant`` is the pure core: for one participant of one task it draws the body,
the start/target postures (planted swivel model), the durations (Fitts, eq. 8), the Φ window
that realises the planted R_Φ(R_d) relations (smooth, or Fig. 8's step: ``Relation.form``,
``TaskParams.whole_step_r_d``; two passes: Φ_M and P_M need every trial first),
the hand-rotation window, and then the frames of every trial at once (minimum-jerk P, eq. 13;
cosine-bell Φ and O, eq. 11–12), solved to joint angles so that BVH forward kinematics gives
back S, E, W, F, O and Φ. ``generate_dataset`` runs it over participants (a process pool) and
writes the files; ``pipeline.synth.truth`` assembles ``ground_truth.json``.

Noise (``noise_mm``) enters as white Gaussian noise on the nine right-arm rotation channels
(RUArm, RFArm, RHand), each joint's standard deviation noise_m / (d_j·√3) rad with d_j the
joint's distance to the fingertip along the chain, so the fingertip jitters by ≈ noise_mm
RMS. The truth (positions, Φ) is the noise-free motion.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from pipeline.errors import ConfigError
from pipeline.io.bvh import BvhSkeleton
from pipeline.kinematics.swivel import swivel_angle
from pipeline.synth.motion import (
    cosine_bell_fraction,
    elbow_position,
    hamp_from_windows,
    hand_rotation,
    hinge_frames,
    minimum_jerk_fraction,
    solve_phase_ratios,
)
from pipeline.synth.presets import SynthParams, TaskParams
from pipeline.synth.skeleton import UNIT_SCALE, UP, Body, build_skeleton, draw_body, joint_index

Array = NDArray[np.float64]
TASK_CODES = {"pickup": 1, "delivery": 2}
PARTICIPANT_PREFIX = {"pickup": "P", "delivery": "D"}
RIGHT_ARM = ("RUArm", "RFArm", "RHand")


def participant_id(task: str, index: int) -> str:
    """``P01``… for pick-up participants, ``D01``… for delivery (different people)."""
    return f"{PARTICIPANT_PREFIX[task]}{index + 1:02d}"


def world_from_body(v_body: NDArray[np.float64]) -> Array:
    """(forward, left, up) → world (x, y, z) of the Motive rest pose (left +X, up +Y, fwd +Z)."""
    v = np.asarray(v_body, dtype=np.float64)
    return np.stack([v[..., 1], v[..., 2], v[..., 0]], axis=-1)


def body_from_world(v_world: NDArray[np.float64]) -> Array:
    """World (x, y, z) → (forward, left, up)."""
    v = np.asarray(v_world, dtype=np.float64)
    return np.stack([v[..., 2], v[..., 0], v[..., 1]], axis=-1)


@dataclass(frozen=True)
class ArmGeometry:
    """The right arm of a written skeleton, metres: fixed S, segment lengths, hand offset."""

    shoulder_m: Array  # S, shape (3,)
    upper_arm_m: float
    forearm_m: float
    hand_m: float
    hand_offset_m: Array  # End Site offset in the hand frame, (3,)
    root_m: Array  # root (Hip) position, (3,)

    @property
    def arm_m(self) -> float:
        """L1 + L2."""
        return self.upper_arm_m + self.forearm_m


def arm_geometry(joints: BvhSkeleton, body: Body, unit: str, precision: int) -> ArmGeometry:
    """S and lengths as written in the file (rounded offsets), rest trunk (no rotations)."""
    scale = UNIT_SCALE[unit]
    root = np.array([0.0, round(body.hip_height_m * scale, precision), 0.0]) / scale
    chain = [joint_index(joints, k) for k in ("Ab", "Chest", "RShoulder", "RUArm")]
    s = root + sum(joints.offsets[i] for i in chain) / scale
    fa = joints.offsets[joint_index(joints, "RFArm")] / scale
    hand_index = joint_index(joints, "RHand")
    hand = joints.offsets[hand_index] / scale
    end = joints.end_sites[hand_index] / scale
    return ArmGeometry(shoulder_m=s, upper_arm_m=float(np.linalg.norm(fa)),
                       forearm_m=float(np.linalg.norm(hand)), hand_m=float(np.linalg.norm(end)),
                       hand_offset_m=end, root_m=root)


@dataclass(frozen=True)
class TaskEffects:
    """Per-participant random effects of one task, drawn once for all its participants."""

    fitts_a_offset_s: Array  # centred: their mean is exactly 0
    r_phi_offset: Array
    swivel_habit_deg: Array


def draw_task_effects(tp: TaskParams, task: str, seed: int) -> TaskEffects:
    """Participant effects of a task (a generator seeded by (seed, task))."""
    rng = np.random.default_rng([seed, TASK_CODES[task], 0])
    n = tp.n_participants
    a_off = rng.normal(0.0, tp.participant_a_sd_s, n)
    a_off = a_off - a_off.mean() if n > 1 else np.zeros(1)
    return TaskEffects(fitts_a_offset_s=a_off,
                       r_phi_offset=rng.normal(0.0, tp.r_phi_participant_sd, n),
                       swivel_habit_deg=rng.normal(0.0, tp.swivel.habit_sd_deg, n))


@dataclass
class ParticipantData:
    """One participant's generated trials: truth table columns and per-trial motion arrays."""

    participant: str
    task: str
    body: Body
    skeleton: BvhSkeleton
    geometry: ArmGeometry
    trials: dict[str, Any]  # column -> array (n_trials,) or (n_trials, k)
    motions: list[Array]  # per trial (n_frames, C) channel values, file units / degrees
    frames: dict[str, Array]  # noise-free per-frame truth, all trials concatenated
    frame_trial: NDArray[np.int64]  # trial index of each frame


def _hand_direction(f: Array, s: Array, reach_m: float, pitch_deg: tuple[float, float],
                    pitch_noise: Array, yaw_noise: Array) -> Array:
    """Wrist → fingertip direction: along S→F, tilted down more for near targets, plus noise."""
    sf = f - s
    dist = np.linalg.norm(sf, axis=-1)
    u = sf / dist[:, None]
    down = -UP - (-UP @ u.T)[:, None] * u
    down /= np.linalg.norm(down, axis=-1, keepdims=True)
    far, near = pitch_deg
    beta = np.radians(far + (near - far) * np.clip(1.0 - dist / reach_m, 0.0, 1.0)) + pitch_noise
    d = np.cos(beta)[:, None] * u + np.sin(beta)[:, None] * down
    return Rotation.from_rotvec(yaw_noise[:, None] * UP).apply(d)


def _swivel_deg(tp: TaskParams, habit_deg: float, w_rel_body: Array, noise: Array) -> Array:
    sw = tp.swivel
    phi = (sw.intercept_deg + habit_deg + sw.forward_deg * w_rel_body[:, 0]
           + sw.left_deg * w_rel_body[:, 1] + sw.up_deg * w_rel_body[:, 2] + noise)
    return np.clip(phi, *sw.limits_deg)


def _postures(rng: np.random.Generator, points_body: Array, geo: ArmGeometry, tp: TaskParams,
              scale: float, reach_m: float, limits: tuple[float, float], where: str
              ) -> tuple[Array, Array]:
    """Fingertip F and hand direction for fingertip targets (resampling unreachable wrists)."""
    n = points_body.shape[0]
    f = geo.shoulder_m + world_from_body(points_body * scale)
    pitch_sd = np.radians(tp.hand_direction_sd_deg)
    d = np.zeros((n, 3))
    todo = np.ones(n, dtype=bool)
    for _ in range(200):
        k = int(todo.sum())
        d[todo] = _hand_direction(f[todo], geo.shoulder_m, reach_m, tp.hand_pitch_deg,
                                  rng.normal(0.0, pitch_sd, k), rng.normal(0.0, pitch_sd, k))
        w = f - geo.hand_m * d
        ratio = np.linalg.norm(w - geo.shoulder_m, axis=-1) / geo.arm_m
        todo = (ratio < limits[0]) | (ratio > limits[1])
        if not todo.any():
            return f, d
    raise ConfigError(f"{where}: {int(todo.sum())} targets out of the arm's reach "
                      f"(|SW|/(L1+L2) outside {limits}); move the grid or widen reach_limits")


def _trial_design(tp: TaskParams) -> tuple[NDArray[np.int64], NDArray[np.int64],
                                           NDArray[np.int64]]:
    ids = [(s, t, r) for s in tp.start_ids for t in tp.target_ids
           for r in range(1, tp.repetitions + 1)]
    arr = np.asarray(ids, dtype=np.int64).reshape(-1, 3)
    return arr[:, 0], arr[:, 1], arr[:, 2]


def compute_participant(params: SynthParams, task: str, index: int, seed: int,
                        effects: TaskEffects | None = None) -> ParticipantData:
    """Generate every trial of one participant of one task (pure; deterministic in the seed).

    The durations T = a + b·log2(2A/W) (Fitts, eq. 8), R_d = (ΔΦ/Φ_M)/(ΔP/P_M) (eq. 7) and
    T1 = T/2 (the minimum-jerk speed peak) are written out here: independent copies of
    eq. 7, 8 and 13, the generator's oracle; do not import them from pipeline.domain (the
    planted truth must not be computed by the code under test).

    Parameters
    ----------
    params
        Planted parameters.
    task
        ``"pickup"`` or ``"delivery"``.
    index
        0-based participant index within the task.
    seed
        Data-set seed; the participant's generator is seeded by (seed, task, index + 1).
    effects
        Participant effects of the task (drawn from the seed when None).
    """
    tp: TaskParams = getattr(params, task)
    effects = effects or draw_task_effects(tp, task, seed)
    pid = participant_id(task, index)
    rng = np.random.default_rng([seed, TASK_CODES[task], index + 1])
    female = bool(rng.random() < params.female_fraction)
    body = draw_body(rng, params.stature_female_mm if female else params.stature_male_mm,
                     params.segment_cv)
    joints = build_skeleton(body, params.skeleton_naming, params.unit, params.precision)
    geo = arm_geometry(joints, body, params.unit, params.precision)
    reach = geo.arm_m + geo.hand_m
    grid_scale = reach / params.reference_reach_m
    start_id, target_id, repetition = _trial_design(tp)
    n = start_id.size

    # --- pass 1: postures, swivel angles, hand orientations, durations -----------------
    f1, d1 = _postures(rng, np.asarray(tp.targets)[target_id - 1], geo, tp, grid_scale, reach,
                       params.reach_limits, f"{pid} {task} targets")
    if task == "pickup":
        w_dir = world_from_body(np.asarray(params.rest_wrist_direction, dtype=np.float64))
        w_dir /= np.linalg.norm(w_dir)
        w0 = (geo.shoulder_m + params.rest_wrist_reach * geo.arm_m * w_dir
              + rng.normal(0.0, 0.008, (n, 3)))
        h_dir = world_from_body(np.asarray(params.rest_hand_direction, dtype=np.float64))
        d0 = h_dir / np.linalg.norm(h_dir) + rng.normal(0.0, 0.05, (n, 3))
        d0 /= np.linalg.norm(d0, axis=-1, keepdims=True)
        f0 = w0 + geo.hand_m * d0
    else:
        f0, d0 = _postures(rng, np.asarray(tp.starts)[start_id - 1], geo, tp, grid_scale, reach,
                           params.reach_limits, f"{pid} {task} starts")
    w0 = f0 - geo.hand_m * d0
    wf = f1 - geo.hand_m * d1
    s = geo.shoulder_m
    habit = float(effects.swivel_habit_deg[index])
    phi0 = np.radians(_swivel_deg(tp, habit, body_from_world(w0 - s) / geo.arm_m,
                                  rng.normal(0.0, tp.swivel.noise_sd_deg, n)))
    phif = np.radians(_swivel_deg(tp, habit, body_from_world(wf - s) / geo.arm_m,
                                  rng.normal(0.0, tp.swivel.noise_sd_deg, n)))
    e0 = elbow_position(s, w0, phi0, geo.upper_arm_m, geo.forearm_m, UP)
    ef = elbow_position(s, wf, phif, geo.upper_arm_m, geo.forearm_m, UP)
    roll_sd = np.radians(tp.hand_roll_sd_deg)
    o0 = hand_rotation(d0, np.cross(e0 - s, w0 - e0), rng.normal(0.0, roll_sd, n))
    of = hand_rotation(d1, np.cross(ef - s, wf - ef), rng.normal(0.0, roll_sd, n))

    amplitude = np.linalg.norm(f1 - f0, axis=-1)
    fitts_id = np.log2(2.0 * amplitude / tp.target_width_m)
    duration = np.maximum(tp.fitts_a_s + effects.fitts_a_offset_s[index]
                          + tp.fitts_b_s_per_bit * fitts_id
                          + rng.normal(0.0, tp.duration_sd_s, n), 0.25)

    # --- pass 2: ranges, R_d, Φ window from the planted relations ------------
    delta_phi = np.abs(phif - phi0)
    phi_m = float(delta_phi.max())
    p_m = float(amplitude.max())
    r_d = (delta_phi / phi_m) / (amplitude / p_m)
    offset = float(effects.r_phi_offset[index])
    o_late = rng.random(n) < tp.o_late_probability
    o_delay = o_late * rng.uniform(*tp.o_late_fraction, n)  # fraction of T1
    # Fig. 8's whole-movement switch: Φ lasts the whole movement (it starts with P, not O)
    phi_whole = r_d >= tp.whole_step_r_d if tp.whole_step_r_d > 0 else np.zeros(n, bool)
    phi_with_o = o_late & (rng.random(n) < tp.phi_with_late_o_probability) & ~phi_whole
    pattern = pattern_draws(tp, seed, task, index, o_late, phi_with_o)
    pattern["phi_lasts_to_end"] &= ~phi_whole  # no outlier: Φ lasts the movement anyway
    r_phi1, r_phi2, r_d1 = solve_phase_ratios(
        r_d, tp.r_phi1.as_tuple(), tp.r_phi2.as_tuple(),
        offset + rng.normal(0.0, tp.r_phi_trial_sd, n),
        offset + rng.normal(0.0, tp.r_phi_trial_sd, n),
        fixed_1=np.where(phi_whole, 1.0, np.where(phi_with_o, 1.0 - o_delay, np.nan)),
        fixed_2=np.where(phi_whole | pattern["phi_lasts_to_end"], 1.0, np.nan),
        forms=(tp.r_phi1.form, tp.r_phi2.form),
        root_draw=step_side_draws(tp, seed, task, index, n))
    r_d2 = 2.0 * r_d - r_d1
    t0 = rng.uniform(*params.rest_before_s, n)
    rest_after = rng.uniform(*params.rest_after_s, n)
    t1 = duration / 2.0  # minimum-jerk speed peak
    phi_on = t0 + (1.0 - r_phi1) * t1
    phi_off = t0 + t1 + r_phi2 * t1
    o_on = t0 + o_delay * t1
    o_end = np.where(pattern["o_ends_early"], pattern["o_early_end"],
                     rng.uniform(*tp.o_end_fraction, n))  # fraction of T
    o_off = t0 + duration - o_end * duration
    share1 = cosine_bell_fraction(r_phi1 / (r_phi1 + r_phi2))

    hamps = planted_hamps(t0, duration, (phi_on, phi_off), (o_on, o_off), params.min_segment_s)
    n_frames = np.floor((t0 + duration + rest_after) * params.frame_rate_hz).astype(np.int64) + 1
    timing = {"t0": t0, "T": duration, "phi_on": phi_on, "phi_off": phi_off, "o_on": o_on,
              "o_off": o_off}
    frames, k, local_rotations = compute_arm_frames(
        geo, timing, n_frames, params.frame_rate_hz, (f0, f1), (phi0, phif), (o0, of),
        f"{pid} {task}")
    motion = channel_values(joints, geo, local_rotations, params.noise_mm, params.unit, rng)
    motions = np.split(motion, np.cumsum(n_frames)[:-1])

    trials: dict[str, Any] = {
        "participant": np.full(n, pid), "task": np.full(n, task),
        "start_id": start_id, "target_id": target_id, "repetition": repetition,
        "target_width_m": np.full(n, tp.target_width_m), "n_frames": n_frames,
        "t0_s": t0, "T_s": duration, "T1_s": t1, "T2_s": duration - t1, "A_m": amplitude,
        "fitts_id_bits": fitts_id,
        "P0_m": f0, "Pf_m": f1, "W0_m": w0, "Wf_m": wf, "E0_m": e0, "Ef_m": ef,
        "O0_wxyz": _wxyz(o0), "Of_wxyz": _wxyz(of),
        "phi0_rad": phi0, "phif_rad": phif, "delta_phi_rad": delta_phi,
        "delta_phi1_rad": delta_phi * share1, "delta_phi2_rad": delta_phi * (1.0 - share1),
        "delta_p_m": amplitude, "delta_p1_m": amplitude / 2.0, "delta_p2_m": amplitude / 2.0,
        "r_d": r_d, "r_d1": r_d1, "r_d2": r_d2,
        "r_phi": (r_phi1 + r_phi2) / 2.0, "r_phi1": r_phi1, "r_phi2": r_phi2,
        "r_o": (o_off - o_on) / duration, "r_p": np.ones(n),
        "phi_on_s": phi_on, "phi_off_s": phi_off, "o_on_s": o_on, "o_off_s": o_off,
        "T_phi_s": phi_off - phi_on, "T_o_s": o_off - o_on,
        "phi_peak_speed_radps": 2.0 * delta_phi / (phi_off - phi_on),
        "o_late": o_late, "phi_starts_with_o": phi_with_o,
        "o_ends_early": pattern["o_ends_early"], "phi_lasts_to_end": pattern["phi_lasts_to_end"],
        "hamp_whole": hamps["whole"], "hamp_1": hamps["1"], "hamp_2": hamps["2"],
    }
    return ParticipantData(participant=pid, task=task, body=body, skeleton=joints, geometry=geo,
                           trials=trials, motions=motions, frames=frames, frame_trial=k)


def step_side_draws(tp: TaskParams, seed: int, task: str, index: int, n: int
                    ) -> NDArray[np.float64] | None:
    """Uniform draws choosing the side of a planted step a movement falls on.

    Only with a step relation (``Relation.form = "step"``): where a movement's R_d allows a
    Φ window on either side of the switch (:func:`pipeline.synth.motion.solve_phase_ratios`),
    each consistent one is equally likely. Own generator, seeded by (seed, task,
    index + 1, 2), so that no other draw changes; None for smooth relations.
    """
    if tp.r_phi1.form == "saturating" and tp.r_phi2.form == "saturating":
        return None
    return np.random.default_rng([seed, TASK_CODES[task], index + 1, 2]).random(n)


def pattern_draws(tp: TaskParams, seed: int, task: str, index: int, o_late: NDArray[np.bool_],
                  phi_with_o: NDArray[np.bool_]) -> dict[str, NDArray[Any]]:
    """Per-trial draws of the less common phase-2 patterns (one Φ window, no new law).

    ``o_ends_early``: a late hand rotation that is also short — with probability
    ``o_early_probability`` among the ``o_late`` trials O ends ``o_early_end`` (a share of T
    drawn from ``o_early_fraction``) before P instead of the usual 0–2 % (phase 2
    ΦPO-PO-P, or ΦPO-P / ΦPO-ΦP-P when O ends near or before Φ). ``phi_lasts_to_end``:
    planted outliers of the R_Φ2 relation — with probability ``phi_to_end_probability``
    among the ``o_late`` trials whose Φ does not start with O (phase 1 ΦP-ΦPO) the Φ
    window ends with P, R_Φ2 = 1 (phase 2 ΦPO, or ΦPO-ΦP with ``o_ends_early``). Both only
    on trials whose phase 1 is already not the dominant ΦPO, so the whole movement's
    dominant ΦPO-PO keeps its share; R_Φ1 there still follows its relation (x ≈ 1/2), so
    the outliers spread over R_d2 instead of crowding its top. Own generator, seeded by
    (seed, task, index + 1, 1): every other draw of a participant, and every file of a
    task whose probabilities are 0, stays as it was.
    """
    rng = np.random.default_rng([seed, TASK_CODES[task], index + 1, 1])
    n = o_late.size
    return {"o_ends_early": o_late & (rng.random(n) < tp.o_early_probability),
            "o_early_end": rng.uniform(*tp.o_early_fraction, n),
            "phi_lasts_to_end": (o_late & ~phi_with_o
                                 & (rng.random(n) < tp.phi_to_end_probability))}


def planted_hamps(t0: Array, duration: Array, phi_window: tuple[Array, Array],
                  o_window: tuple[Array, Array], min_segment_s: float
                  ) -> dict[str, NDArray[np.str_]]:
    """Planted HAMP per trial for the whole movement and each phase (T1 = T/2).

    P is active over [t0, t0 + T]; Φ and O over their windows (on, off); see
    :func:`pipeline.synth.motion.hamp_from_windows` for the merging rule.
    """
    labels: dict[str, list[str]] = {"whole": [], "1": [], "2": []}
    for i in range(t0.size):
        start, peak, end = t0[i], t0[i] + duration[i] / 2.0, t0[i] + duration[i]
        windows = {"Φ": (phi_window[0][i], phi_window[1][i]), "P": (start, end),
                   "O": (o_window[0][i], o_window[1][i])}
        for scope, (a, b) in (("whole", (start, end)), ("1", (start, peak)), ("2", (peak, end))):
            labels[scope].append(hamp_from_windows(a, b, windows, min_segment_s))
    return {scope: np.asarray(v, dtype=np.str_) for scope, v in labels.items()}


def compute_arm_frames(
    geo: ArmGeometry, timing: dict[str, Array], n_frames: NDArray[np.int64], rate_hz: float,
    fingertip: tuple[Array, Array], phi: tuple[Array, Array], hand: tuple[Rotation, Rotation],
    where: str,
) -> tuple[dict[str, Array], NDArray[np.int64], dict[str, Rotation]]:
    """Every frame of every trial at once: P (eq. 13), Φ (eq. 11), O (eq. 12), then the arm.

    Parameters
    ----------
    geo
        The participant's arm (fixed S, lengths, hand End Site offset).
    timing
        Per-trial arrays ``t0``, ``T``, ``phi_on``, ``phi_off``, ``o_on``, ``o_off`` (s).
    n_frames
        Frames per trial; frame j of a trial is at t = j / rate_hz.
    fingertip, phi, hand
        Start and target fingertip (n, 3), swivel angle (n,) and hand orientation (n,).
    where
        Names the participant in errors.

    Returns
    -------
    frames
        ``t_s``, ``S_m``, ``E_m``, ``W_m``, ``F_m`` (M, 3), ``O_wxyz`` (M, 4), ``phi_rad``.
    frame_trial
        Trial index of each of the M frames.
    local_rotations
        BVH local rotations of RUArm, RFArm, RHand (trunk and clavicle unrotated).
    """
    k = np.repeat(np.arange(n_frames.size), n_frames)
    first = np.concatenate([[0], np.cumsum(n_frames)[:-1]])
    t = (np.arange(k.size) - first[k]) / rate_hz
    f0, f1 = fingertip
    f_t = f0[k] + (f1 - f0)[k] * minimum_jerk_fraction(
        (t - timing["t0"][k]) / timing["T"][k])[:, None]
    phi_t = phi[0][k] + (phi[1] - phi[0])[k] * cosine_bell_fraction(
        (t - timing["phi_on"][k]) / (timing["phi_off"] - timing["phi_on"])[k])
    o0, of = hand
    rel = (o0.inv() * of).as_rotvec()
    o_t = o0[k] * Rotation.from_rotvec(cosine_bell_fraction(
        (t - timing["o_on"][k]) / (timing["o_off"] - timing["o_on"])[k])[:, None] * rel[k])
    w_t = f_t - o_t.apply(geo.hand_offset_m)
    s = np.broadcast_to(geo.shoulder_m, w_t.shape)
    ratio = np.linalg.norm(w_t - s, axis=-1) / geo.arm_m
    outside = (ratio >= 0.985) | (ratio <= 0.15)
    if outside.any():
        raise ConfigError(f"{where}: wrist path leaves the arm's workspace in trials "
                          f"{np.unique(k[outside]).tolist()[:5]} (|SW|/(L1+L2) in "
                          f"[{ratio.min():.3f}, {ratio.max():.3f}])")
    e_t = elbow_position(s, w_t, phi_t, geo.upper_arm_m, geo.forearm_m, UP)
    if not np.allclose(swivel_angle(s, e_t, w_t, UP, unwrap=False), phi_t, atol=1e-9):
        raise AssertionError(f"{where}: IK does not reproduce the planted swivel angle")
    upper, fore = hinge_frames(s, e_t, w_t)
    local_rotations = {"RUArm": upper, "RFArm": upper.inv() * fore, "RHand": fore.inv() * o_t}
    frames = {"t_s": t, "S_m": s, "E_m": e_t, "W_m": w_t, "F_m": f_t, "O_wxyz": _wxyz(o_t),
              "phi_rad": phi_t}
    return frames, k, local_rotations


def channel_values(joints: BvhSkeleton, geo: ArmGeometry,
                   local_rotations: dict[str, Rotation], noise_mm: float, unit: str,
                   rng: np.random.Generator) -> Array:
    """BVH channel values (M, C): static trunk and left arm, right arm from its rotations.

    Right-arm angles are Euler ZXY (the channel order) in degrees, plus white noise of sd
    noise_m / (d_j·√3) rad per channel, d_j the joint's distance to the fingertip.
    """
    n = len(local_rotations["RUArm"])
    motion = np.zeros((n, joints.n_channels))
    motion[:, joints.channel_slice(0).start + 1] = geo.root_m[1] * UNIT_SCALE[unit]
    left_arm = joints.channel_slice(joint_index(joints, "LUArm"))
    motion[:, left_arm.start] = -80.0  # left arm hanging at the side (Zrotation)
    lever = {"RUArm": geo.arm_m + geo.hand_m, "RFArm": geo.forearm_m + geo.hand_m,
             "RHand": geo.hand_m}
    noise_m = noise_mm / 1000.0
    for key in RIGHT_ARM:
        angles = local_rotations[key].as_euler("ZXY", degrees=True)
        if noise_m > 0:
            sd_deg = np.degrees(noise_m / (lever[key] * np.sqrt(3.0)))
            angles = angles + rng.normal(0.0, sd_deg, angles.shape)
        motion[:, joints.channel_slice(joint_index(joints, key))] = angles
    return motion


def _wxyz(rot: Rotation) -> Array:
    q = rot.as_quat()  # scipy: x, y, z, w
    q = np.concatenate([q[..., 3:], q[..., :3]], axis=-1)
    return np.where(q[..., :1] < 0, -q, q)
