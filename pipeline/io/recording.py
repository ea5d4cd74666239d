"""One recording (BVH file or Motive CSV prefix) → one arm: :func:`read_recording`.

The file is parsed (:mod:`pipeline.io.bvh`, :mod:`pipeline.io.motive_csv`), its skeleton
profile detected by joint names (:mod:`pipeline.io.profiles`), and S, E, W, F and the
wrist's world rotation of the right arm (or the left, :func:`read_recording` ``arm``) are
taken out, with the opposite wrist and, when given, the object's position per frame
(:mod:`pipeline.io.objects`). Frames whose source values are absurd (non-finite, a BVH
rotation channel beyond ``[ingest] max_abs_angle_deg``, a position beyond
``max_abs_position_m``) are marked invalid (``ArmRecording.valid``) and left out of
everything detected here: the unit (median segment lengths, :func:`detect_unit`), the up
axis (evidence over all valid frames, docs/method.md §Up axis) and the body forward
direction (median shoulder line). Positions are scaled to metres and stay in the file's
world axes; a left arm is mirrored about the body's sagittal plane into the right-arm
convention (docs/method.md §Left arm), so that the swivel angle Φ (paper eq. 1) and the
hand orientation O are measured the same way for both (:mod:`pipeline.kinematics.arm_frames`).
:func:`read_bvh_recordings` reads several parsed BVH files at once, the forward kinematics
of those of one skeleton in one call, each result what :func:`read_recording` gives.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pipeline.config import Config
from pipeline.domain.vocabulary import ARMS, UP_AXIS_LABELS
from pipeline.errors import InputError
from pipeline.io import motive_csv
from pipeline.io.bvh import (
    BvhRecording,
    BvhSkeleton,
    end_site_positions,
    forward_kinematics,
    forward_kinematics_batch,
    parse_bvh,
    read_bvh,
    sanitise,
)
from pipeline.io.objects import read_object_positions
from pipeline.io.profiles import (
    ArmChain,
    SkeletonProfile,
    arm_chain,
    detect_profile,
    detect_unit,
    detect_up_axis,
)
from pipeline.kinematics.rotations import matrix_from_quaternion
from pipeline.kinematics.swivel import up_vector

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

ZERO_LENGTH_FRACTION = 1e-6  # End Sites shorter than this × upper arm count as zero length
#: wrist → fingertip in the LHand bone frame of a Motive export: every left-arm bone's local
#: +x axis points along its segment (KTH sample: LShoulder → LUArm, LUArm → LFArm, LFArm →
#: LHand mean local direction (1, 0, 0)), the mirror of the right arm's −x
LEFT_HAND_AXIS_LOCAL = np.array([1.0, 0.0, 0.0])


@dataclass(frozen=True)
class ArmRecording:
    """One arm of one recording, in metres and the file's world axes (a left arm mirrored).

    Attributes
    ----------
    path
        The file (or Motive CSV prefix) it came from, for error messages.
    source_format, profile
        ``"bvh"`` | ``"motive-csv"``, and the skeleton profile name.
    unit_scale_m, up_axis
        Metres per file unit and the up-axis label (``"+y"`` …), detected or declared.
    forward
        Unit horizontal body forward vector, shape (3,) (docs/architecture.md "Frames").
    frame_time_s
        Sampling interval (s).
    shoulder, elbow, wrist, fingertip
        S, E, W, F world positions (m), shape (N, 3) each.
    wrist_rotation
        World rotation of the wrist joint (hand orientation O), shape (N, 3, 3).
    tip_source
        How F was found (see ``pipeline.tables.TRIALS_COLUMNS``).
    notes
        Warnings that did not stop the trial.
    arm
        ``"right"``, or ``"left"``: the left arm mirrored into the right-arm convention
        (docs/method.md §Left arm).
    valid
        (N,) bool, False on frames whose source values are absurd (non-finite, a BVH
        rotation channel beyond ``[ingest] max_abs_angle_deg``, a position beyond
        ``max_abs_position_m``); None: every frame valid.
    other_wrist
        The opposite arm's wrist (N, 3), m, same axes and mirror; None when the skeleton
        has no opposite wrist.
    object_position
        The object recording's position per frame (N, 3), m, same axes and mirror, NaN
        where missing; None without an object recording.
    """

    path: str
    source_format: str
    profile: str
    unit_scale_m: float
    up_axis: str
    forward: FloatArray
    frame_time_s: float
    shoulder: FloatArray
    elbow: FloatArray
    wrist: FloatArray
    fingertip: FloatArray
    wrist_rotation: FloatArray
    tip_source: str
    notes: tuple[str, ...] = ()
    arm: str = "right"
    valid: BoolArray | None = None
    other_wrist: FloatArray | None = None
    object_position: FloatArray | None = None

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.shoulder.shape[0])


def body_forward(path: str, left: FloatArray, right: FloatArray, up_axis: str) -> FloatArray:
    """Unit horizontal forward = normalise(median(L − R) × up), L/R the shoulder joints.

    ``left`` and ``right`` are (N, 3) over the valid frames (or (3,)); the median is taken
    per component over the frames where both are finite.

    Raises
    ------
    InputError
        When no frame has both shoulders, or median(L − R) is (nearly) vertical.
    """
    d = np.atleast_2d(np.asarray(left, dtype=np.float64) - np.asarray(right, dtype=np.float64))
    d = d[np.isfinite(d).all(axis=1)]
    if d.shape[0] == 0:
        raise InputError(path, "no valid frame with both shoulders: no body forward direction")
    shoulder_line = np.median(d, axis=0)
    fwd = np.cross(shoulder_line, up_vector(up_axis))
    norm = float(np.linalg.norm(fwd))
    if not norm > 1e-9 * max(1.0, float(np.linalg.norm(shoulder_line))):
        raise InputError(path, "left and right shoulders are aligned with the up axis: no body "
                         "forward direction")
    return np.asarray(fwd / norm, dtype=np.float64)


def sagittal_plane(up_axis: str, forward: FloatArray, left: FloatArray, right: FloatArray
                   ) -> tuple[FloatArray, FloatArray]:
    """(point c, unit normal n) of the body's sagittal plane (docs/method.md §Left arm).

    n = up × forward, the body's lateral (left) axis, i.e. the shoulder line made
    horizontal; c = the median mid-shoulder point (L + R)/2 over the frames given (the
    valid ones) where both shoulders are finite.
    """
    normal = np.cross(up_vector(up_axis), forward)
    normal = normal / np.linalg.norm(normal)
    mid = (np.atleast_2d(left) + np.atleast_2d(right)) / 2.0
    mid = mid[np.isfinite(mid).all(axis=1)]
    return np.median(mid, axis=0), np.asarray(normal, dtype=np.float64)


def mirror_points(points: FloatArray, point: FloatArray, normal: FloatArray) -> FloatArray:
    """Reflection p' = p − 2((p − c)·n) n of points (…, 3) about the plane (c, unit n)."""
    p = np.asarray(points, dtype=np.float64)
    return np.asarray(p - 2.0 * ((p - point) @ normal)[..., None] * normal, dtype=np.float64)


def mirror_rotations(rotations: FloatArray, normal: FloatArray) -> FloatArray:
    """R' = M R M of rotations (N, 3, 3), M = I − 2 n nᵀ the reflection: again proper rotations."""
    m = np.eye(3) - 2.0 * np.outer(normal, normal)
    return np.asarray(m @ np.asarray(rotations, dtype=np.float64) @ m, dtype=np.float64)


def _declared_up(path: str, up_axis: str | None, config_up: str, profile_up: str = "auto"
                 ) -> str | None:
    """The declared up axis: the manifest's, else ``[ingest] up_axis``, else the profile's."""
    for label in (up_axis, config_up, profile_up):
        if label is None or label == "auto":
            continue
        if label not in UP_AXIS_LABELS:
            raise InputError(path, f"up axis must be one of {', '.join(UP_AXIS_LABELS)}, got "
                             f"{sanitise(label)}")
        return label
    return None


def _lengths_over(a: FloatArray, b: FloatArray, frames: BoolArray) -> FloatArray:
    """|a − b| over ``frames``, the non-finite ones (absurd frames) left out."""
    with np.errstate(over="ignore", invalid="ignore"):  # a 1e308 frame: inf, dropped below
        lengths = np.linalg.norm(a[frames] - b[frames], axis=1)
    return lengths[np.isfinite(lengths)]


def _median_length(a: FloatArray, b: FloatArray, frames: BoolArray) -> float:
    """Median |a − b| over ``frames`` (NaN when there is none; absurd frames drop out)."""
    lengths = _lengths_over(a, b, frames)
    return float(np.median(lengths)) if lengths.size else float("nan")


def _median_lengths(pairs: list[tuple[FloatArray, FloatArray]], frames: BoolArray
                    ) -> list[float]:
    """:func:`_median_length` of each pair; lengths of one frame count in one median call.

    Row by row of their stack, ``numpy.median`` gives each length's own median (the same
    order statistics and mean; lengths are never −0).
    """
    lengths = [_lengths_over(a, b, frames) for a, b in pairs]
    if len({x.size for x in lengths}) == 1 and lengths[0].size:
        return [float(m) for m in np.median(np.stack(lengths), axis=1)]
    return [float(np.median(x)) if x.size else float("nan") for x in lengths]


def _invalid_note(valid: BoolArray) -> tuple[str, ...]:
    bad = int(np.count_nonzero(~valid))
    if bad == 0:
        return ()
    return (f"{bad} of {valid.size} frames invalid (non-finite or absurd source values)",)


def _fingertip_joint(sk: BvhSkeleton, chains: tuple[tuple[str, ...], ...], wrist: int) -> int:
    """The deepest joint reached along the first finger chain below W that starts, else W."""
    for chain in chains:
        last = wrist
        for name in chain:
            if name in sk.names and int(sk.parents[sk.index(name)]) == last:
                last = sk.index(name)
            else:
                break
        if last != wrist:
            return last
    return wrist


def _tip_source(sk: BvhSkeleton, tip: int, wrist: int, upper_arm: float
                ) -> tuple[str, str | None]:
    """How F is found at joint ``tip`` and a note: its End Site, the joint, or W."""
    tiny = ZERO_LENGTH_FRACTION * upper_arm
    has_tip = tip in sk.end_sites and float(np.linalg.norm(sk.end_sites[tip])) > tiny
    if tip != wrist:
        if has_tip:
            return "finger_chain", None
        return "finger_joint", (f"End Site after {sk.names[tip]} missing or zero length: "
                                f"F = joint {sk.names[tip]}")
    if has_tip:
        return "end_site", None
    return "wrist", (f"End Site after wrist {sk.names[wrist]} missing or zero length: "
                     "F = W (no fingertip)")


def _rotation_channels(rec: BvhRecording) -> BoolArray:
    """Which columns of the motion array are rotation channels (read-only)."""
    return _rotation_mask(rec.skeleton.channels)


@lru_cache(maxsize=16)
def _rotation_mask(channels: tuple[tuple[str, ...], ...]) -> BoolArray:
    """:func:`_rotation_channels` of a channel layout (the files of a capture share one)."""
    mask = np.array([c.endswith("rotation") for chans in channels for c in chans], dtype=bool)
    mask.flags.writeable = False
    return mask


def bvh_valid_frames(rec: BvhRecording, max_abs_angle_deg: float) -> BoolArray:
    """(N,) frames with every motion channel finite and every |rotation| ≤ the limit (deg).

    Vectorised over the motion array; the position bound needs the unit
    (:func:`bvh_positions_within`).
    """
    values = rec.values
    rotation = _rotation_channels(rec)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(values).all(axis=1)
        if rotation.any():
            ok &= (np.abs(values[:, rotation]) <= max_abs_angle_deg).all(axis=1)
    return np.asarray(ok, dtype=bool)


def bvh_positions_within(rec: BvhRecording, max_abs_position_m: float,
                         unit_scale_m: float) -> BoolArray:
    """(N,) frames with every position channel × ``unit_scale_m`` within ±the limit (m).

    A non-finite value is not within.
    """
    position = ~_rotation_channels(rec)
    if not position.any():
        return np.ones(rec.values.shape[0], dtype=bool)
    with np.errstate(invalid="ignore", over="ignore"):
        inside = np.abs(rec.values[:, position]) * unit_scale_m <= max_abs_position_m
    return np.asarray(inside.all(axis=1), dtype=bool)


#: (the arm as read, not yet mirrored, without its object; the left and the right
#: shoulder tracks (m), which fix the sagittal plane of a left arm)
_Read = tuple[ArmRecording, FloatArray | None, FloatArray | None]


def _finish(read: _Read, arm: str, object_path: str | Path | None) -> ArmRecording:
    """The :class:`ArmRecording`: the object read, a left arm mirrored (§Left arm)."""
    t, left_shoulder, right_shoulder = read
    notes = list(t.notes)
    obj = None
    if object_path is not None:
        obj, object_notes = read_object_positions(object_path, t.n_frames, t.frame_time_s,
                                                  t.unit_scale_m)
        notes += object_notes
    points = [t.shoulder, t.elbow, t.wrist, t.fingertip, t.other_wrist, obj]
    rotation = t.wrist_rotation
    if arm == "left":
        assert left_shoulder is not None and right_shoulder is not None and t.valid is not None
        c, n = sagittal_plane(t.up_axis, t.forward, left_shoulder[t.valid],
                              right_shoulder[t.valid])
        points = [None if p is None else mirror_points(p, c, n) for p in points]
        rotation = mirror_rotations(rotation, n)
    s, e, w, f, other, obj = points
    assert s is not None and e is not None and w is not None and f is not None
    return replace(t, shoulder=s, elbow=e, wrist=w, fingertip=f, wrist_rotation=rotation,
                   notes=tuple(notes), arm=arm, other_wrist=other, object_position=obj)


@dataclass(frozen=True)
class _BvhJoints:
    """The joints of a BVH skeleton that one arm is read from (:func:`_bvh_joints`).

    ``joints`` lists the forward kinematics' joints: S, E, W, the fingertip joint, then
    those of ``extra`` (opposite shoulder and wrist, head, pelvis; the ones present) and
    the feet.
    """

    profile: SkeletonProfile
    wrist: int
    tip: int
    extra: tuple[str, ...]
    n_feet: int
    joints: tuple[int, ...]


def _bvh_joints(path: str, rec: BvhRecording, config: Config, arm: str) -> _BvhJoints:
    """The profile of ``rec`` and the joints its ``arm`` is read from (InputError if none)."""
    sk = rec.skeleton
    profile = detect_profile(path, sk.names, sk.parents, config.ingest.profile)
    chain: ArmChain = arm_chain(path, profile, arm, sk.names, sk.parents)
    s, e, w = (sk.index(n) for n in (chain.shoulder, chain.elbow, chain.wrist))
    tip = _fingertip_joint(sk, chain.finger_chains, w)
    extra = {key: sk.index(name) for key, name in (
        ("other_shoulder", chain.other_shoulder), ("other_wrist", chain.other_wrist),
        ("head", profile.head), ("pelvis", profile.pelvis)) if name and name in sk.names}
    feet = [sk.index(n) for n in profile.feet if n in sk.names]
    return _BvhJoints(profile, w, tip, tuple(extra), len(feet),
                      (s, e, w, tip, *extra.values(), *feet))


def _bvh_kinematics(rec: BvhRecording, found: _BvhJoints) -> tuple[FloatArray, FloatArray]:
    """:func:`~pipeline.io.bvh.forward_kinematics` of the joints (overflow to inf allowed).

    The positions of ``found.joints``; the rotations of W and the fingertip joint.
    """
    with np.errstate(invalid="ignore", over="ignore"):
        return forward_kinematics(rec, joints=list(found.joints),
                                  rotation_joints=[found.wrist, found.tip])


def _bvh_tracks(path: str, config: Config, data: bytes | None, arm: str,
                up_axis: str | None, parsed: BvhRecording | None = None,
                kinematics: tuple[BvhRecording, _BvhJoints, FloatArray, FloatArray] | None
                = None) -> _Read:
    """The arm of a BVH recording; ``kinematics``: its parse, joints and their world poses.

    The poses are :func:`_bvh_kinematics`'s: positions of every joint found, rotations of
    W and the fingertip joint.

    ``kinematics`` is what :func:`read_bvh_recordings` computed for several recordings at
    once; without it the file is parsed (unless ``parsed``) and its joints evaluated here.
    """
    if kinematics is not None:
        rec, found, positions, rotations = kinematics
    else:
        if parsed is not None:
            rec = parsed
        else:
            rec = read_bvh(path) if data is None else parse_bvh(path, data)
        found = _bvh_joints(path, rec, config, arm)
        positions, rotations = _bvh_kinematics(rec, found)
    sk = rec.skeleton
    profile, w, tip, joints = found.profile, found.wrist, found.tip, found.joints
    column = {key: 4 + i for i, key in enumerate(found.extra)}
    track = {key: positions[:, col] for key, col in column.items()}
    sane = bvh_valid_frames(rec, config.ingest.max_abs_angle_deg)
    if not sane.any():
        raise InputError(path, "no valid frame: every frame has a non-finite or absurd channel "
                         "value ([ingest] max_abs_angle_deg)")
    pairs = [(positions[:, 1], positions[:, 0]), (positions[:, 2], positions[:, 1])]
    if "head" in track and "pelvis" in track:
        pairs.append((track["head"], track["pelvis"]))
    upper_arm, forearm, *rest = _median_lengths(pairs, sane)
    head_pelvis = rest[0] if rest else None
    unit = config.ingest.unit if config.ingest.unit != "auto" else profile.unit
    _, scale = detect_unit(path, upper_arm, unit, forearm=forearm, head_pelvis=head_pelvis)
    valid = sane & bvh_positions_within(rec, config.ingest.max_abs_position_m, scale)
    if not valid.any():
        raise InputError(path, "no valid frame: every frame has a non-finite or absurd channel "
                         "value ([ingest] max_abs_angle_deg, max_abs_position_m)")
    declared = _declared_up(path, up_axis, config.ingest.up_axis, profile.up_axis)
    notes: list[str] = []
    if "head" in track and "pelvis" in track:
        foot = positions[valid, len(joints) - found.n_feet:].mean(axis=1) if found.n_feet \
            else None
        up, up_notes = detect_up_axis(path, track["head"][valid], track["pelvis"][valid],
                                      foot, declared)
        notes += up_notes
    elif declared is not None:
        up = declared
    else:
        raise InputError(path, f"profile {profile.name!r}: no {profile.head or 'head'} / "
                         f"{profile.pelvis or 'pelvis'} joint to detect the up axis; set "
                         "[ingest] up_axis")
    shoulder = positions[:, 0] * scale
    other_shoulder = track["other_shoulder"] * scale if "other_shoulder" in track else None
    left, right = (other_shoulder, shoulder) if arm == "right" else (shoulder, other_shoulder)
    if left is not None and right is not None:
        forward = body_forward(path, left[valid], right[valid], up)
    elif profile.forward_axis:
        forward = up_vector(profile.forward_axis)
    else:
        raise InputError(path, f"no left shoulder joint {profile.left_shoulder!r}: "
                         "cannot derive the body forward direction")
    tip_source, note = _tip_source(sk, tip, w, upper_arm)
    if tip_source in ("finger_chain", "end_site"):
        fingertip = end_site_positions(rec, tip, positions[:, 3], rotations[:, 1])
    else:
        fingertip = positions[:, 3]
    return ArmRecording(
        path=path, source_format="bvh", profile=profile.name, unit_scale_m=scale, up_axis=up,
        forward=forward, frame_time_s=rec.frame_time_s, shoulder=shoulder,
        elbow=positions[:, 1] * scale, wrist=positions[:, 2] * scale,
        fingertip=fingertip * scale, wrist_rotation=rotations[:, 0], tip_source=tip_source,
        notes=(*((note,) if note else ()), *notes, *_invalid_note(valid)), valid=valid,
        other_wrist=track["other_wrist"] * scale if "other_wrist" in track else None), \
        left, right


def _rotation_matrices(q_wxyz: FloatArray) -> FloatArray:
    """Rotation matrices of quaternions (N, 4); NaN rows where a quaternion is missing."""
    q = np.asarray(q_wxyz, dtype=np.float64)
    usable = np.isfinite(q).all(axis=1) & (np.linalg.norm(np.nan_to_num(q), axis=1) > 0)
    out = np.full((q.shape[0], 3, 3), np.nan)
    if usable.any():
        out[usable] = matrix_from_quaternion(q[usable])
    return out


def _motive_tracks(prefix: str, config: Config, arm: str, up_axis: str | None) -> _Read:
    if arm not in ARMS:
        raise InputError(prefix, f"arm must be 'right' or 'left', got {sanitise(arm)}")
    side, other = ("R", "L") if arm == "right" else ("L", "R")
    upper, fore, hand = f"{side}UArm", f"{side}FArm", f"{side}Hand"
    bones = motive_csv.read_motive_bones(prefix, (upper, fore, hand, f"{other}UArm", "head",
                                                  "hip"))
    pos, quat = bones.positions, bones.quaternions_wxyz
    notes: list[str] = []
    other_wrist = None
    if motive_csv.bone_path(prefix, f"{other}Hand").is_file():
        try:
            other_bone = motive_csv.read_motive_bones(prefix, (f"{other}Hand",))
        except InputError as exc:
            notes.append(f"opposite wrist not read: {exc}")
        else:
            if other_bone.n_frames == bones.n_frames:
                other_wrist = other_bone.positions[f"{other}Hand"]
            else:
                notes.append(f"opposite wrist not read: {other_bone.n_frames} frames, the arm "
                             f"{bones.n_frames}")
    with np.errstate(invalid="ignore"):
        finite = np.ones(bones.n_frames, dtype=bool)
        for bone in (upper, fore, hand):
            finite &= np.isfinite(pos[bone]).all(axis=1)
        finite &= np.isfinite(quat[hand]).all(axis=1)
        _, scale = detect_unit(
            prefix, _median_length(pos[fore], pos[upper], finite), config.ingest.unit,
            forearm=_median_length(pos[hand], pos[fore], finite),
            head_pelvis=_median_length(pos["head"], pos["hip"], finite))
        valid = finite.copy()
        for bone in (upper, fore, hand):
            valid &= (np.abs(pos[bone]) * scale <= config.ingest.max_abs_position_m).all(axis=1)
    if not valid.any():
        raise InputError(prefix, "no valid frame: the arm bones are missing or beyond [ingest] "
                         "max_abs_position_m in every frame")
    declared = _declared_up(prefix, up_axis, config.ingest.up_axis)
    up, up_notes = detect_up_axis(prefix, pos["head"][valid], pos["hip"][valid], None, declared)
    shoulder, other_shoulder = pos[upper] * scale, pos[f"{other}UArm"] * scale
    left, right = (other_shoulder, shoulder) if arm == "right" else (shoulder, other_shoulder)
    forward = body_forward(prefix, left[valid], right[valid], up)
    rotation = _rotation_matrices(quat[hand])
    axis = motive_csv.HAND_AXIS_LOCAL if arm == "right" else LEFT_HAND_AXIS_LOCAL
    wrist = pos[hand] * scale
    tip = wrist + config.ingest.motive_hand_length_m * (rotation @ axis)
    sign = "-" if axis[0] < 0 else "+"
    return ArmRecording(
        path=prefix, source_format="motive-csv", profile="motive", unit_scale_m=scale,
        up_axis=up, forward=forward, frame_time_s=config.ingest.motive_frame_time_s,
        shoulder=shoulder, elbow=pos[fore] * scale, wrist=wrist, fingertip=tip,
        wrist_rotation=rotation, tip_source="hand_length",
        notes=(f"F = W + {config.ingest.motive_hand_length_m:g} m along the {hand} bone's "
               f"local {sign}x axis", *up_notes, *notes, *_invalid_note(valid)),
        valid=valid, other_wrist=None if other_wrist is None else other_wrist * scale), \
        left, right


def read_recording(path: str | Path, source_format: str, config: Config,
                   data: bytes | None = None, *, arm: str = "right",
                   up_axis: str | None = None, object_path: str | Path | None = None,
                   parsed: BvhRecording | None = None) -> ArmRecording:
    """Read one arm of a recording into an :class:`ArmRecording` (pure apart from reading).

    Parameters
    ----------
    path
        A BVH file, or a Motive CSV prefix (``dir/giver`` for ``dir/giver_<Bone>_pose_saved.csv``).
    source_format
        ``"bvh"`` or ``"motive-csv"``.
    config
        ``[ingest]`` gives profile, unit, up axis, the Motive hand length and frame time,
        and the bounds of a valid frame (``max_abs_angle_deg``, ``max_abs_position_m``).
    data
        The BVH file's bytes when the caller has read them already (the file is then not
        read again); ignored for Motive CSV.
    arm
        ``"right"`` or ``"left"`` (manifest ``arm``): a left arm is read from the profile's
        left chain and mirrored about the body's sagittal plane (docs/method.md §Left arm).
    up_axis
        The manifest's declared up axis (``"+x"`` … ``"-z"``), or None; it wins over
        ``[ingest] up_axis`` and the profile's (docs/method.md §Up axis).
    object_path
        The object's pose recording (:func:`pipeline.io.objects.read_object_positions`),
        or None.
    parsed
        The BVH file already parsed (:func:`pipeline.io.bvh.parse_bvh_batch`, which ingest
        runs on a chunk of files): used instead of ``data`` or the file, which are then not
        read. It must be the parse of ``path`` (its errors name ``path``); BVH only.

    Raises
    ------
    InputError
        For every file that cannot be read or mapped; the message names the file and problem.
    """
    name = str(path)
    if parsed is not None and source_format != "bvh":
        raise ValueError(f"parsed= is a BVH recording, not {source_format!r}")
    if source_format == "bvh":
        tracks = _bvh_tracks(name, config, data, arm, up_axis, parsed)
    elif source_format == "motive-csv":
        tracks = _motive_tracks(name, config, arm, up_axis)
    else:
        raise InputError(name, f"unknown source format {source_format!r}")
    return _finish(tracks, arm, object_path)


@dataclass(frozen=True)
class BvhRequest:
    """One parsed BVH recording to read an arm from (:func:`read_bvh_recordings`).

    The arguments of :func:`read_recording` for a BVH file given as ``parsed``.
    """

    path: str
    parsed: BvhRecording
    arm: str = "right"
    up_axis: str | None = None
    object_path: str | Path | None = None


def read_bvh_recordings(requests: Sequence[BvhRequest], config: Config
                        ) -> list[ArmRecording | InputError]:
    """:func:`read_recording` of several parsed BVH files, their forward kinematics together.

    The recordings of one skeleton (the same parsed HIERARCHY) whose arm needs the same
    joints are evaluated by one :func:`~pipeline.io.bvh.forward_kinematics_batch` call;
    everything else is done per recording as :func:`read_recording` does it, so each result
    is the :class:`ArmRecording` it returns, or the :class:`~pipeline.errors.InputError` it
    raises.
    """
    results: list[ArmRecording | InputError | None] = [None] * len(requests)
    found: dict[int, _BvhJoints] = {}
    for k, req in enumerate(requests):
        try:
            found[k] = _bvh_joints(req.path, req.parsed, config, req.arm)
        except InputError as exc:
            results[k] = exc
    groups: dict[tuple[int, tuple[int, ...]], list[int]] = {}
    for k, chosen in found.items():
        groups.setdefault((id(requests[k].parsed.skeleton), chosen.joints), []).append(k)
    for (_, joints), members in groups.items():
        with np.errstate(invalid="ignore", over="ignore"):
            chosen = found[members[0]]
            poses = forward_kinematics_batch([requests[k].parsed for k in members], joints,
                                             rotation_joints=[chosen.wrist, chosen.tip])
        for k, (positions, rotations) in zip(members, poses, strict=True):
            req = requests[k]
            try:
                read = _bvh_tracks(req.path, config, None, req.arm, req.up_axis,
                                   kinematics=(req.parsed, found[k], positions, rotations))
                results[k] = _finish(read, req.arm, req.object_path)
            except InputError as exc:
                results[k] = exc
    assert all(r is not None for r in results)
    return [r for r in results if r is not None]
