"""One recording (BVH file or Motive CSV prefix) → the right arm: :func:`read_recording`.

The file is parsed (:mod:`pipeline.io.bvh`, :mod:`pipeline.io.motive_csv`), its skeleton
profile detected by joint names (:mod:`pipeline.io.profiles`), and S, E, W, F and the
wrist's world rotation are taken out. Positions are scaled to metres by the detected (or
declared) unit and stay in the file's world axes; the up axis and the body forward
direction at frame 0 are detected alongside, so that the swivel angle Φ (paper eq. 1) and
the hand orientation O can be measured in the recording's own frame later
(:mod:`pipeline.kinematics.arm_frames`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pipeline.config import Config
from pipeline.errors import InputError
from pipeline.io import motive_csv
from pipeline.io.bvh import (
    BvhRecording,
    end_site_positions,
    forward_kinematics,
    parse_bvh,
    read_bvh,
)
from pipeline.io.profiles import (
    SkeletonProfile,
    detect_profile,
    detect_unit,
    up_axis_from_points,
)
from pipeline.kinematics.rotations import matrix_from_quaternion
from pipeline.kinematics.swivel import up_vector

FloatArray = NDArray[np.float64]

ZERO_LENGTH_FRACTION = 1e-6  # End Sites shorter than this × upper arm count as zero length


@dataclass(frozen=True)
class ArmRecording:
    """The right arm of one recording, in metres and the file's world axes.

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

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.shoulder.shape[0])


def body_forward(path: str, left: FloatArray, right: FloatArray, up_axis: str) -> FloatArray:
    """Unit horizontal forward = normalise((L − R) × up), L/R the shoulder joints at frame 0.

    Raises
    ------
    InputError
        When L − R is (nearly) vertical.
    """
    fwd = np.cross(np.asarray(left) - np.asarray(right), up_vector(up_axis))
    norm = float(np.linalg.norm(fwd))
    if not norm > 1e-9 * max(1.0, float(np.linalg.norm(np.asarray(left) - right))):
        raise InputError(path, "left and right shoulders are aligned with the up axis at "
                         "frame 0: no body forward direction")
    return np.asarray(fwd / norm, dtype=np.float64)


def _fingertip(rec: BvhRecording, profile: SkeletonProfile, wrist: int, upper_arm: float
               ) -> tuple[int, str, str | None]:
    """Where the fingertip F is: (joint, how, note).

    F is that joint's End Site unless ``how`` is ``"finger_joint"`` (the joint itself) or
    ``"wrist"`` (W, no fingertip).
    """
    sk = rec.skeleton
    tiny = ZERO_LENGTH_FRACTION * upper_arm

    def has_tip(j: int) -> bool:
        return j in sk.end_sites and float(np.linalg.norm(sk.end_sites[j])) > tiny

    for chain in profile.finger_chains:
        last = wrist
        for name in chain:
            if name in sk.names and int(sk.parents[sk.index(name)]) == last:
                last = sk.index(name)
            else:
                break
        if last == wrist:
            continue
        if has_tip(last):
            return last, "finger_chain", None
        return last, "finger_joint", (f"End Site after {sk.names[last]} missing or zero "
                                      f"length: F = joint {sk.names[last]}")
    if has_tip(wrist):
        return wrist, "end_site", None
    return wrist, "wrist", (f"End Site after wrist {sk.names[wrist]} missing or zero length: "
                            "F = W (no fingertip)")
def _bvh_arm(path: str, config: Config, data: bytes | None = None) -> ArmRecording:
    rec = read_bvh(path) if data is None else parse_bvh(path, data)
    sk = rec.skeleton
    profile = detect_profile(path, sk.names, sk.parents, config.ingest.profile)
    s, e, w = (sk.index(n) for n in (profile.shoulder, profile.elbow, profile.wrist))
    # frame 0 of the joints that fix unit, up axis and forward (not the whole skeleton)
    first = [s, e, w] + [sk.index(n) for n in (profile.head, profile.pelvis,
                                               profile.left_shoulder) if n in sk.names]
    pose0, _ = forward_kinematics(rec, joints=first, frames=slice(0, 1))
    p0 = dict(zip(first, pose0[0], strict=True))
    upper_arm = float(np.linalg.norm(p0[e] - p0[s]))
    forearm = float(np.linalg.norm(p0[w] - p0[e]))
    head_pelvis = (float(np.linalg.norm(p0[sk.index(profile.head)] - p0[sk.index(profile.pelvis)]))
                   if profile.head in sk.names and profile.pelvis in sk.names else None)
    unit = config.ingest.unit if config.ingest.unit != "auto" else profile.unit
    _, scale = detect_unit(path, upper_arm, unit, forearm=forearm, head_pelvis=head_pelvis)
    up = config.ingest.up_axis if config.ingest.up_axis != "auto" else profile.up_axis
    if up == "auto":
        if not (profile.head in sk.names and profile.pelvis in sk.names):
            raise InputError(path, f"profile {profile.name!r}: no {profile.head or 'head'} / "
                             f"{profile.pelvis or 'pelvis'} joint to detect the up axis; "
                             "set [ingest] up_axis")
        up = up_axis_from_points(path, p0[sk.index(profile.head)], p0[sk.index(profile.pelvis)])
    if profile.left_shoulder in sk.names:
        forward = body_forward(path, p0[sk.index(profile.left_shoulder)], p0[s], up)
    elif profile.forward_axis:
        forward = up_vector(profile.forward_axis)
    else:
        raise InputError(path, f"no left shoulder joint {profile.left_shoulder!r}: "
                         "cannot derive the body forward direction")
    tip, tip_source, note = _fingertip(rec, profile, w, upper_arm)
    positions, rotations = forward_kinematics(rec, joints=[s, e, w, tip])
    if tip_source in ("finger_chain", "end_site"):
        fingertip = end_site_positions(rec, tip, positions[:, 3], rotations[:, 3])
    else:
        fingertip = positions[:, 3]
    return ArmRecording(
        path=path, source_format="bvh", profile=profile.name, unit_scale_m=scale, up_axis=up,
        forward=forward, frame_time_s=rec.frame_time_s, shoulder=positions[:, 0] * scale,
        elbow=positions[:, 1] * scale, wrist=positions[:, 2] * scale,
        fingertip=fingertip * scale, wrist_rotation=rotations[:, 2], tip_source=tip_source,
        notes=(note,) if note else ())


def _motive_arm(prefix: str, config: Config) -> ArmRecording:
    bones = motive_csv.read_motive_bones(prefix)
    pos, quat = bones.positions, bones.quaternions_wxyz
    _, scale = detect_unit(
        prefix, float(np.linalg.norm(pos["RFArm"][0] - pos["RUArm"][0])), config.ingest.unit,
        forearm=float(np.linalg.norm(pos["RHand"][0] - pos["RFArm"][0])),
        head_pelvis=float(np.linalg.norm(pos["head"][0] - pos["hip"][0])))
    up = config.ingest.up_axis
    if up == "auto":
        up = up_axis_from_points(prefix, pos["head"][0], pos["hip"][0])
    forward = body_forward(prefix, pos["LUArm"][0], pos["RUArm"][0], up)
    hand = matrix_from_quaternion(quat["RHand"])
    wrist = pos["RHand"] * scale
    tip = wrist + config.ingest.motive_hand_length_m * (hand @ motive_csv.HAND_AXIS_LOCAL)
    return ArmRecording(
        path=prefix, source_format="motive-csv", profile="motive", unit_scale_m=scale,
        up_axis=up, forward=forward, frame_time_s=config.ingest.motive_frame_time_s,
        shoulder=pos["RUArm"] * scale, elbow=pos["RFArm"] * scale, wrist=wrist, fingertip=tip,
        wrist_rotation=hand, tip_source="hand_length",
        notes=(f"F = W + {config.ingest.motive_hand_length_m:g} m along the RHand bone's "
               "local -x axis",))


def read_recording(path: str | Path, source_format: str, config: Config,
                   data: bytes | None = None) -> ArmRecording:
    """Read one recording into an :class:`ArmRecording` (pure apart from reading the file).

    Parameters
    ----------
    path
        A BVH file, or a Motive CSV prefix (``dir/giver`` for ``dir/giver_<Bone>_pose_saved.csv``).
    source_format
        ``"bvh"`` or ``"motive-csv"``.
    config
        ``[ingest]`` gives profile, unit, up axis and the Motive hand length.
    data
        The BVH file's bytes when the caller has read them already (the file is then not
        read again); ignored for Motive CSV.

    Raises
    ------
    InputError
        For every file that cannot be read or mapped; the message names the file and problem.
    """
    name = str(path)
    if source_format == "bvh":
        return _bvh_arm(name, config, data)
    if source_format == "motive-csv":
        return _motive_arm(name, config)
    raise InputError(name, f"unknown source format {source_format!r}")
