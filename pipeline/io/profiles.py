"""Skeleton profiles: exact joint-name maps of the right-arm chain, unit and up axis.

A profile names the shoulder joint S, elbow E and wrist W of the right arm, the finger
chains whose end is the fingertip F, the left shoulder joint (for the body forward
direction), the head and pelvis joints (for the up axis) and, where the convention fixes
them, the unit and up axis. Joints are matched by exact name, never by substring. Profiles
are detected from the joint names (:func:`detect_profile`): every profile whose S/E/W and
signature joints are all present, in the right parent-to-child order, is a candidate; the
most specific one (most signature joints) wins. Beware of ``RightShoulder``: it is the
clavicle in MotionBuilder names (``fbx``, ``cmu-mb``) and the shoulder joint S in the
collar/3ds Max names (``cmu-max``, ``mocapbank``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.errors import InputError

FloatArray = NDArray[np.float64]

# metres per file unit; "cmu" = the CMU cgspeed unit, (1/0.45) inch
UNIT_SCALES_M: dict[str, float] = {
    "m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "cmu": 0.0254 / 0.45,
}
TYPICAL_UPPER_ARM_M = 0.30  # unit detection: the scale that brings |S E| closest to this
UPPER_ARM_RANGE_M = (0.12, 0.6)  # plausible adult upper-arm lengths after scaling
_UP_LABELS = ("+x", "+y", "+z", "-x", "-y", "-z")


@dataclass(frozen=True)
class SkeletonProfile:
    """Exact-name map of one skeleton convention.

    Attributes
    ----------
    name
        Profile name used in ``trials.profile`` and ``[ingest] profile``.
    shoulder, elbow, wrist
        Joint names of S, E, W (right arm).
    finger_chains
        Chains of joint names below W, in order of preference (middle finger first); F is
        the End Site after the deepest joint reached, else that joint; with no chain F is
        W's End Site.
    left_shoulder
        The left arm's shoulder joint (the counterpart of S), or ``""``.
    head, pelvis
        Joints whose frame-0 difference gives the up axis, or ``""``.
    signature
        Further joints that must all exist for detection (they tell look-alikes apart).
    unit
        ``"auto"`` or a key of :data:`UNIT_SCALES_M`.
    up_axis
        ``"auto"`` or a label such as ``"+z"``.
    forward_axis
        Declared body forward axis used when there is no left shoulder, or ``""``.
    """

    name: str
    shoulder: str
    elbow: str
    wrist: str
    finger_chains: tuple[tuple[str, ...], ...] = ()
    left_shoulder: str = ""
    head: str = ""
    pelvis: str = ""
    signature: tuple[str, ...] = ()
    unit: str = "auto"
    up_axis: str = "auto"
    forward_axis: str = ""

    @property
    def required(self) -> tuple[str, ...]:
        """Joints that must be present for the profile to apply."""
        return (self.shoulder, self.elbow, self.wrist, *self.signature)


def _mb(prefix: str = "") -> dict[str, str]:
    """MotionBuilder-style right/left arm names, optionally prefixed (Mixamo)."""
    return {"shoulder": f"{prefix}RightArm", "elbow": f"{prefix}RightForeArm",
            "wrist": f"{prefix}RightHand", "left_shoulder": f"{prefix}LeftArm",
            "head": f"{prefix}Head", "pelvis": f"{prefix}Hips"}


PROFILES: dict[str, SkeletonProfile] = {p.name: p for p in (
    SkeletonProfile(
        name="motive", shoulder="RUArm", elbow="RFArm", wrist="RHand",
        left_shoulder="LUArm", head="Head", pelvis="Hip",
        signature=("Hip", "Ab", "Chest", "RShoulder")),
    SkeletonProfile(
        name="fbx", **_mb(), signature=("Hips", "Spine", "RightShoulder"),
        finger_chains=(("RightHandMiddle1", "RightHandMiddle2", "RightHandMiddle3"),
                       ("RightHand_End",))),
    SkeletonProfile(
        name="cmu-mb", **_mb(), signature=("Hips", "LowerBack", "RHipJoint", "RightShoulder"),
        finger_chains=(("RightFingerBase", "RightHandIndex1"),)),
    SkeletonProfile(
        name="cmu-max", shoulder="RightShoulder", elbow="RightElbow", wrist="RightWrist",
        left_shoulder="LeftShoulder", head="Head", pelvis="Hips",
        signature=("RightCollar", "lowerback", "RHipJoint", "rhand"),
        finger_chains=(("rhand", "RFingers"),)),
    SkeletonProfile(
        name="mocapbank", shoulder="RightShoulder", elbow="RightElbow", wrist="RightWrist",
        left_shoulder="LeftShoulder", head="Head", pelvis="Hips",
        signature=("Hips", "RightCollar")),
    SkeletonProfile(
        name="classic", shoulder="RightUpArm", elbow="RightLowArm", wrist="RightHand",
        left_shoulder="LeftUpArm", head="Head", pelvis="Hips",
        signature=("Hips", "RightCollar")),
    SkeletonProfile(
        name="bandai", shoulder="UpperArm_R", elbow="LowerArm_R", wrist="Hand_R",
        left_shoulder="UpperArm_L", head="Head", pelvis="Hips",
        signature=("joint_Root", "Hips", "Shoulder_R")),
    SkeletonProfile(
        name="mixamo", **_mb("mixamorig:"),
        signature=("mixamorig:Hips", "mixamorig:RightShoulder"),
        finger_chains=(("mixamorig:RightHandMiddle1", "mixamorig:RightHandMiddle2",
                        "mixamorig:RightHandMiddle3", "mixamorig:RightHandMiddle4"),)),
    SkeletonProfile(
        name="iclone-cc", shoulder="CC_Base_R_Upperarm", elbow="CC_Base_R_Forearm",
        wrist="CC_Base_R_Hand", left_shoulder="CC_Base_L_Upperarm", head="CC_Base_Head",
        pelvis="CC_Base_Hip", signature=("CC_Base_Hip", "CC_Base_R_Clavicle"),
        finger_chains=(("CC_Base_R_Mid1", "CC_Base_R_Mid2", "CC_Base_R_Mid3"),)),
    SkeletonProfile(
        name="hamp-robot", shoulder="RobotShoulder", elbow="RobotElbow", wrist="RobotWrist",
        signature=("RobotBase",), unit="m", up_axis="+z", forward_axis="+x"),
)}


def _matches(profile: SkeletonProfile, names: tuple[str, ...], parents: NDArray[np.int64]
             ) -> bool:
    """All required joints present and S above E above W in the tree."""
    if not all(n in names for n in profile.required):
        return False
    s, e, w = (names.index(n) for n in (profile.shoulder, profile.elbow, profile.wrist))

    def above(a: int, b: int) -> bool:
        k = int(parents[b])
        while k >= 0:
            if k == a:
                return True
            k = int(parents[k])
        return False

    return above(s, e) and above(e, w)


def detect_profile(path: str, names: tuple[str, ...], parents: NDArray[np.int64],
                   requested: str = "auto") -> SkeletonProfile:
    """The profile of a skeleton: ``requested`` (checked) or detected from joint names.

    Raises
    ------
    InputError
        Unknown requested profile, a requested profile that does not fit, no profile
        fitting (no right arm), or two equally specific profiles fitting.
    """
    if requested != "auto":
        if requested not in PROFILES:
            raise InputError(path, f"unknown skeleton profile {requested!r} "
                             f"(known: {', '.join(PROFILES)})")
        profile = PROFILES[requested]
        if not _matches(profile, names, parents):
            missing = [n for n in profile.required if n not in names]
            raise InputError(path, f"profile {requested!r} does not fit: "
                             + (f"missing joints {missing}" if missing else
                                f"{profile.shoulder} → {profile.elbow} → {profile.wrist} "
                                "is not a chain"))
        return profile
    fits = [p for p in PROFILES.values() if _matches(p, names, parents)]
    if not fits:
        raise InputError(path, "no right arm: no skeleton profile matches the joint names "
                         f"({', '.join(names[:6])}{' …' if len(names) > 6 else ''})")
    best = max(len(p.signature) for p in fits)
    top = [p for p in fits if len(p.signature) == best]
    if len(top) > 1:
        raise InputError(path, f"ambiguous skeleton: profiles {[p.name for p in top]} all fit;"
                         " choose one with [ingest] profile")
    return top[0]


def unit_scale_from_upper_arm(path: str, upper_arm_length: float, unit: str = "auto"
                              ) -> tuple[str, float]:
    """Unit label and metres per file unit, declared or detected from the upper arm |S E|.

    Auto-detection picks the unit of :data:`UNIT_SCALES_M` whose scaled length is closest
    (in log ratio) to :data:`TYPICAL_UPPER_ARM_M`.

    Raises
    ------
    InputError
        Unknown unit label, or no unit giving a plausible upper-arm length.
    """
    if unit != "auto":
        if unit not in UNIT_SCALES_M:
            raise InputError(path, f"unknown unit {unit!r} (known: {', '.join(UNIT_SCALES_M)})")
        return unit, UNIT_SCALES_M[unit]
    if not (np.isfinite(upper_arm_length) and upper_arm_length > 0):
        raise InputError(path, "zero-length upper arm: cannot detect the unit")
    label = min(UNIT_SCALES_M, key=lambda u: abs(np.log(upper_arm_length * UNIT_SCALES_M[u]
                                                        / TYPICAL_UPPER_ARM_M)))
    length_m = upper_arm_length * UNIT_SCALES_M[label]
    if not UPPER_ARM_RANGE_M[0] <= length_m <= UPPER_ARM_RANGE_M[1]:
        raise InputError(path, f"cannot detect the unit: upper arm is {upper_arm_length:g} "
                         "file units; set [ingest] unit")
    return label, UNIT_SCALES_M[label]


def up_axis_from_points(path: str, head: FloatArray, pelvis: FloatArray) -> str:
    """Up-axis label (``"+y"`` …) of the dominant component of head − pelvis (frame 0).

    Raises
    ------
    InputError
        When no axis dominates (|largest component| < 0.7 of the length).
    """
    d = np.asarray(head, dtype=np.float64) - np.asarray(pelvis, dtype=np.float64)
    length = float(np.linalg.norm(d))
    k = int(np.argmax(np.abs(d)))
    if length == 0 or abs(d[k]) < 0.7 * length:
        raise InputError(path, "cannot detect the up axis from head and pelvis at frame 0; "
                         "set [ingest] up_axis")
    return ("+" if d[k] > 0 else "-") + "xyz"[k]


def check_up_label(path: str, label: str) -> str:
    """Validate an up-axis label."""
    if label not in _UP_LABELS:
        raise InputError(path, f"up axis must be one of {', '.join(_UP_LABELS)}, got {label!r}")
    return label
