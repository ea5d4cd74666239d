"""Skeleton profiles: exact joint-name maps of the right-arm chain, unit and up axis.

A profile names the shoulder joint S, elbow E and wrist W of the right arm, the finger
chains whose end is the fingertip F, the left shoulder joint (for the body forward
direction), the head and pelvis joints (for the up axis) and, where the convention fixes
them, the unit and up axis. Joints are matched by exact name, never by substring. Profiles
are detected from the joint names (:func:`detect_profile`): every profile whose S/E/W and
signature joints are all present, in the right parent-to-child order, is a candidate; the
most specific one (most signature joints) wins. Beware of ``RightShoulder``: it is the
clavicle in MotionBuilder names (``fbx``, ``cmu-mb``) and the shoulder joint S in the
collar/3ds Max names (``cmu-max``, ``mocapbank``). Units that the profile and ``[ingest]``
leave open are detected from the body's size at frame 0 (:func:`detect_unit`), the up axis
from head − pelvis (:func:`up_axis_from_points`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.errors import InputError
from pipeline.io.bvh import sanitise

FloatArray = NDArray[np.float64]

# metres per file unit; "cmu" = the CMU cgspeed unit, (1/0.45) inch
UNIT_SCALES_M: dict[str, float] = {
    "m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "cmu": 0.0254 / 0.45,
}
# Unit detection (:func:`detect_unit`). Segment lengths as fractions of stature H, Winter,
# Biomechanics and Motor Control of Human Movement, 4th ed. (2009), Fig. 4.1; head - pelvis
# is chin height 0.870 H - hip height 0.530 H.
STATURE_RATIOS: dict[str, float] = {"upper_arm": 0.186, "forearm": 0.146, "head_pelvis": 0.340}
TYPICAL_STATURE_M = 1.70  # geometric middle of the adult range 1.45-2.0 m
STATURE_LOG_TOLERANCE = 0.45  # plausible: |log(H / 1.70 m)| <= this, H in 1.08-2.67 m
SEGMENT_LOG_SPREAD = float(np.log(2.0))  # the segments' own H estimates agree within ×2
_SEGMENT_LABELS = {"upper_arm": "upper arm", "forearm": "forearm",
                   "head_pelvis": "head-pelvis"}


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
                         f"({', '.join(sanitise(n) for n in names[:6])}"
                         f"{' …' if len(names) > 6 else ''})")
    best = max(len(p.signature) for p in fits)
    top = [p for p in fits if len(p.signature) == best]
    if len(top) > 1:
        raise InputError(path, f"ambiguous skeleton: profiles {[p.name for p in top]} all fit;"
                         " choose one with [ingest] profile")
    return top[0]


def stature_estimates_m(lengths: Mapping[str, float]) -> dict[str, float]:
    """Stature H (m) that frame-0 segment lengths imply, under each unit of :data:`UNIT_SCALES_M`.

    Each length l_i (file units) with stature ratio r_i (:data:`STATURE_RATIOS`) estimates
    log H = log(l_i · scale / r_i); the joint estimate is the mean of these logs (every
    segment weighs the same: one segment off by a factor k moves H by k^(1/n)).

    Parameters
    ----------
    lengths
        Keys of :data:`STATURE_RATIOS` → positive length in file units.
    """
    log_h = float(np.mean([np.log(v / STATURE_RATIOS[k]) for k, v in lengths.items()]))
    return {u: float(np.exp(log_h) * s) for u, s in UNIT_SCALES_M.items()}


def detect_unit(path: str, upper_arm: float, unit: str = "auto", *,
                forearm: float | None = None, head_pelvis: float | None = None
                ) -> tuple[str, float]:
    """Unit label and metres per file unit: declared, or detected from the body's size.

    A declared ``unit`` (``[ingest] unit`` or the profile's) always wins and is not checked.
    Detection uses the frame-0 lengths in file units of the upper arm |S E|, the forearm
    |E W| and the head − pelvis distance, as fractions of stature H from Winter,
    *Biomechanics and Motor Control of Human Movement*, 4th ed. (2009), Fig. 4.1: upper arm
    0.186 H, forearm 0.146 H, head − pelvis = chin height 0.870 H − hip height 0.530 H =
    0.340 H (:data:`STATURE_RATIOS`). Every comparison is a ratio in log space:

    1. Consistency (unit-free): the segments' own stature estimates l_i / r_i must agree
       within a factor exp(:data:`SEGMENT_LOG_SPREAD`) = 2 (for the arm: forearm / upper arm
       within 0.39–1.57 around Winter's 0.785); else S, E, W (or head, pelvis) are not the
       body parts the profile says.
    2. Plausibility: a unit is plausible when the joint stature estimate H_u
       (:func:`stature_estimates_m`) lies within a factor exp(:data:`STATURE_LOG_TOLERANCE`)
       of :data:`TYPICAL_STATURE_M`, i.e. 1.08–2.67 m: the adult range 1.45–2.0 m widened by
       where mocap skeletons put their joints (a segment ratio off Winter's by up to ±15 %;
       real skeletons give H_u 1.2–1.8 m).
    3. Exactly one plausible unit is the answer. None (the best still implausible) or two
       (nearly equally plausible: e.g. a 1.15 m person in inches or a 2.56 m one in CMU
       units) is refused, naming the candidate units. Units are ≥ a factor 2.22 apart
       (in/cmu), so a skeleton with H in 1.45–2.0 m and segment ratios within ±15 % of
       Winter's always has exactly one.

    Parameters
    ----------
    path
        The recording, for error messages.
    upper_arm
        |S E| at frame 0 (file units).
    unit
        ``"auto"`` or a key of :data:`UNIT_SCALES_M`.
    forearm, head_pelvis
        |E W| and |head − pelvis| at frame 0 (file units), or None when not available.

    Raises
    ------
    InputError
        Unknown unit label; a zero or non-finite length; segments that do not fit one body;
        no plausible unit or more than one (the message names them: set ``[ingest] unit``).
    """
    if unit != "auto":
        if unit not in UNIT_SCALES_M:
            raise InputError(path, f"unknown unit {unit!r} (known: {', '.join(UNIT_SCALES_M)})")
        return unit, UNIT_SCALES_M[unit]
    given = {"upper_arm": upper_arm, "forearm": forearm, "head_pelvis": head_pelvis}
    lengths = {k: float(v) for k, v in given.items() if v is not None}
    for name, length in lengths.items():
        if not (np.isfinite(length) and length > 0):
            raise InputError(path, f"zero-length or non-finite {_SEGMENT_LABELS[name]}: "
                             "cannot detect the unit; set [ingest] unit")
    described = ", ".join(f"{_SEGMENT_LABELS[k]} {v:g}" for k, v in lengths.items())
    own = {k: v / STATURE_RATIOS[k] for k, v in lengths.items()}
    if np.log(max(own.values()) / min(own.values())) > SEGMENT_LOG_SPREAD:
        ratio = (f"; forearm/upper arm {lengths['forearm'] / lengths['upper_arm']:.2f}, "
                 f"typical {STATURE_RATIOS['forearm'] / STATURE_RATIOS['upper_arm']:.2f}"
                 if "forearm" in lengths else "")
        raise InputError(path, f"cannot detect the unit: the segment lengths ({described} "
                         f"file units{ratio}) do not fit one body; check the skeleton "
                         "profile or set [ingest] unit")
    stature = stature_estimates_m(lengths)
    off = {u: abs(float(np.log(h / TYPICAL_STATURE_M))) for u, h in stature.items()}
    plausible = [u for u in UNIT_SCALES_M if off[u] <= STATURE_LOG_TOLERANCE]
    if len(plausible) == 1:
        return plausible[0], UNIT_SCALES_M[plausible[0]]
    candidates = plausible or sorted(UNIT_SCALES_M, key=off.__getitem__)[:2]
    listed = " or ".join(f"{u} (stature {stature[u]:.2f} m)" for u in candidates)
    if plausible:
        raise InputError(path, f"ambiguous unit: {described} file units read as {listed} are "
                         "both plausible; set [ingest] unit")
    raise InputError(path, f"cannot detect the unit: no unit gives a plausible adult "
                     f"({described} file units read as {listed}); set [ingest] unit")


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

