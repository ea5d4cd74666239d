"""Skeleton profiles: exact joint-name maps of the right-arm chain, unit and up axis.

A profile names the shoulder joint S, elbow E and wrist W of the right arm and of the left
arm (:func:`arm_chain`), the finger chains whose end is the fingertip F, the head, pelvis
and foot joints (for the up axis) and, where the convention fixes them, the unit and up
axis. Joints are matched by exact name, never by substring. Profiles
are detected from the joint names (:func:`detect_profile`): every profile whose S/E/W and
signature joints are all present, in the right parent-to-child order, is a candidate; the
most specific one (most signature joints) wins. Beware of ``RightShoulder``: it is the
clavicle in MotionBuilder names (``fbx``, ``cmu-mb``) and the shoulder joint S in the
collar/3ds Max names (``cmu-max``, ``mocapbank``). Units that the profile and ``[ingest]``
leave open are detected from the body's size over the valid frames (:func:`detect_unit`),
the up axis from head − pelvis and head − feet over the valid frames (:func:`detect_up_axis`,
docs/method.md §Up axis).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pipeline.domain.vocabulary import UP_AXIS_LABELS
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
#: the detected up axis should hold in at least this share of the frames, else a note (and
#: a declared axis gets a note when a cue points elsewhere in this share): a take bent over
#: in more than half its frames with no foot joints to overrule gives 1/2 to 2/3; one bent
#: over for its first 30 % gives 70 %
UP_AXIS_MIN_SHARE = 2 / 3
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
    left_shoulder, left_elbow, left_wrist, left_finger_chains
        The same joints of the left arm, or ``""`` / ``()`` (the left shoulder also gives
        the body forward direction).
    head, pelvis
        Joints whose difference gives the up axis and the unit, or ``""``.
    feet
        Foot (ankle) joints whose mean point gives the head − feet cue of the up axis;
        those present in the file are used.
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
    left_elbow: str = ""
    left_wrist: str = ""
    left_finger_chains: tuple[tuple[str, ...], ...] = ()
    head: str = ""
    pelvis: str = ""
    feet: tuple[str, ...] = ()
    signature: tuple[str, ...] = ()
    unit: str = "auto"
    up_axis: str = "auto"
    forward_axis: str = ""

    @property
    def required(self) -> tuple[str, ...]:
        """Joints that must be present for the profile to apply."""
        return (self.shoulder, self.elbow, self.wrist, *self.signature)


@dataclass(frozen=True)
class ArmChain:
    """The joints of the arm read (S, E, W, finger chains) and of the opposite side.

    ``other_shoulder`` and ``other_wrist`` are the other arm's shoulder and wrist joint
    names, ``""`` when the profile has none.
    """

    arm: str
    shoulder: str
    elbow: str
    wrist: str
    finger_chains: tuple[tuple[str, ...], ...]
    other_shoulder: str
    other_wrist: str


def _mb(prefix: str = "") -> dict[str, Any]:
    """MotionBuilder-style right/left arm names, optionally prefixed (Mixamo)."""
    return {"shoulder": f"{prefix}RightArm", "elbow": f"{prefix}RightForeArm",
            "wrist": f"{prefix}RightHand", "left_shoulder": f"{prefix}LeftArm",
            "left_elbow": f"{prefix}LeftForeArm", "left_wrist": f"{prefix}LeftHand",
            "head": f"{prefix}Head", "pelvis": f"{prefix}Hips",
            "feet": (f"{prefix}LeftFoot", f"{prefix}RightFoot")}


def _collar(**extra: Any) -> dict[str, Any]:
    """The collar/3ds Max names: ``*Shoulder`` is S, ``*Elbow`` E, ``*Wrist`` W."""
    return {"shoulder": "RightShoulder", "elbow": "RightElbow", "wrist": "RightWrist",
            "left_shoulder": "LeftShoulder", "left_elbow": "LeftElbow",
            "left_wrist": "LeftWrist", "head": "Head", "pelvis": "Hips",
            "feet": ("LeftAnkle", "RightAnkle"), **extra}


PROFILES: dict[str, SkeletonProfile] = {p.name: p for p in (
    SkeletonProfile(
        name="motive", shoulder="RUArm", elbow="RFArm", wrist="RHand",
        left_shoulder="LUArm", left_elbow="LFArm", left_wrist="LHand", head="Head",
        pelvis="Hip", feet=("LFoot", "RFoot"), signature=("Hip", "Ab", "Chest", "RShoulder")),
    SkeletonProfile(
        name="fbx", **_mb(), signature=("Hips", "Spine", "RightShoulder"),
        finger_chains=(("RightHandMiddle1", "RightHandMiddle2", "RightHandMiddle3"),
                       ("RightHand_End",)),
        left_finger_chains=(("LeftHandMiddle1", "LeftHandMiddle2", "LeftHandMiddle3"),
                            ("LeftHand_End",))),
    SkeletonProfile(
        name="cmu-mb", **_mb(),
        signature=("Hips", "LowerBack", "RHipJoint", "RightShoulder"),
        finger_chains=(("RightFingerBase", "RightHandIndex1"),),
        left_finger_chains=(("LeftFingerBase", "LeftHandIndex1"),)),
    SkeletonProfile(
        name="cmu-max", **_collar(
            signature=("RightCollar", "lowerback", "RHipJoint", "rhand"),
            finger_chains=(("rhand", "RFingers"),), left_finger_chains=(("lhand", "LFingers"),))),
    SkeletonProfile(
        name="mocapbank", **_collar(signature=("Hips", "RightCollar"))),
    SkeletonProfile(
        name="classic", shoulder="RightUpArm", elbow="RightLowArm", wrist="RightHand",
        left_shoulder="LeftUpArm", left_elbow="LeftLowArm", left_wrist="LeftHand",
        head="Head", pelvis="Hips", feet=("LeftFoot", "RightFoot"),
        signature=("Hips", "RightCollar")),
    SkeletonProfile(
        name="bandai", shoulder="UpperArm_R", elbow="LowerArm_R", wrist="Hand_R",
        left_shoulder="UpperArm_L", left_elbow="LowerArm_L", left_wrist="Hand_L",
        head="Head", pelvis="Hips", feet=("Foot_L", "Foot_R"),
        signature=("joint_Root", "Hips", "Shoulder_R")),
    SkeletonProfile(
        name="mixamo", **_mb("mixamorig:"),
        signature=("mixamorig:Hips", "mixamorig:RightShoulder"),
        finger_chains=(("mixamorig:RightHandMiddle1", "mixamorig:RightHandMiddle2",
                        "mixamorig:RightHandMiddle3", "mixamorig:RightHandMiddle4"),),
        left_finger_chains=(("mixamorig:LeftHandMiddle1", "mixamorig:LeftHandMiddle2",
                             "mixamorig:LeftHandMiddle3", "mixamorig:LeftHandMiddle4"),)),
    SkeletonProfile(
        name="iclone-cc", shoulder="CC_Base_R_Upperarm", elbow="CC_Base_R_Forearm",
        wrist="CC_Base_R_Hand", left_shoulder="CC_Base_L_Upperarm",
        left_elbow="CC_Base_L_Forearm", left_wrist="CC_Base_L_Hand", head="CC_Base_Head",
        pelvis="CC_Base_Hip", feet=("CC_Base_L_Foot", "CC_Base_R_Foot"),
        signature=("CC_Base_Hip", "CC_Base_R_Clavicle"),
        finger_chains=(("CC_Base_R_Mid1", "CC_Base_R_Mid2", "CC_Base_R_Mid3"),),
        left_finger_chains=(("CC_Base_L_Mid1", "CC_Base_L_Mid2", "CC_Base_L_Mid3"),)),
    SkeletonProfile(
        name="hamp-robot", shoulder="RobotShoulder", elbow="RobotElbow", wrist="RobotWrist",
        signature=("RobotBase",), unit="m", up_axis="+z", forward_axis="+x"),
)}


def _is_chain(names: tuple[str, ...], parents: NDArray[np.int64], joints: tuple[str, ...]
              ) -> bool:
    """Whether every joint of ``joints`` is present and each is above the next in the tree."""
    if not all(n in names for n in joints):
        return False
    index = [names.index(n) for n in joints]

    def above(a: int, b: int) -> bool:
        k = int(parents[b])
        while k >= 0:
            if k == a:
                return True
            k = int(parents[k])
        return False

    return all(above(a, b) for a, b in itertools.pairwise(index))


def _matches(profile: SkeletonProfile, names: tuple[str, ...], parents: NDArray[np.int64]
             ) -> bool:
    """All required joints present and S above E above W in the tree."""
    return (all(n in names for n in profile.required)
            and _is_chain(names, parents, (profile.shoulder, profile.elbow, profile.wrist)))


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


def arm_chain(path: str, profile: SkeletonProfile, arm: str, names: tuple[str, ...],
              parents: NDArray[np.int64]) -> ArmChain:
    """The joints of the ``arm`` (``"right"`` or ``"left"``) read from a skeleton.

    Raises
    ------
    InputError
        An arm that is neither right nor left; ``"left"`` with a profile that names no left
        arm, or whose left shoulder, elbow and wrist are not a chain in this skeleton.
    """
    if arm == "right":
        return ArmChain("right", profile.shoulder, profile.elbow, profile.wrist,
                        profile.finger_chains, profile.left_shoulder, profile.left_wrist)
    if arm != "left":
        raise InputError(path, f"arm must be 'right' or 'left', got {sanitise(arm)}")
    joints = (profile.left_shoulder, profile.left_elbow, profile.left_wrist)
    if not all(joints):
        raise InputError(path, f"no left arm in profile {profile.name!r}")
    if not _is_chain(names, parents, joints):
        missing = [n for n in joints if n not in names]
        raise InputError(path, f"no left arm in profile {profile.name!r}: "
                         + (f"missing joints {missing}" if missing else
                            f"{' → '.join(joints)} is not a chain"))
    return ArmChain("left", *joints, profile.left_finger_chains, profile.shoulder,
                    profile.wrist)


def stature_estimates_m(lengths: Mapping[str, float]) -> dict[str, float]:
    """Stature H (m) that segment lengths imply, under each unit of :data:`UNIT_SCALES_M`.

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


def _consistent_segments(own: dict[str, float]) -> tuple[str, ...] | None:
    """The segments whose stature estimates (``own``) agree within SEGMENT_LOG_SPREAD.

    All of them when they agree; else, with three segments, the two that agree when exactly
    one pair does (one segment is not the body part it should be — e.g. a right hand that
    is the left hand's track — and the data-quality checks flag it); else None.
    """
    def agree(names: tuple[str, ...]) -> bool:
        values = [own[n] for n in names]
        return bool(np.log(max(values) / min(values)) <= SEGMENT_LOG_SPREAD)

    names = tuple(own)
    if agree(names):
        return names
    if len(names) < 3:
        return None
    pairs = [tuple(n for n in names if n != left_out) for left_out in names]
    fitting = [p for p in pairs if agree(p)]
    return fitting[0] if len(fitting) == 1 else None


def detect_unit(path: str, upper_arm: float, unit: str = "auto", *,
                forearm: float | None = None, head_pelvis: float | None = None
                ) -> tuple[str, float]:
    """Unit label and metres per file unit: declared, or detected from the body's size.

    A declared ``unit`` (``[ingest] unit`` or the profile's) always wins and is not checked.
    Detection uses the lengths in file units (medians over the valid frames) of the upper
    arm |S E|, the forearm |E W| and the head − pelvis distance, as fractions of stature H
    from Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed. (2009),
    Fig. 4.1: upper arm 0.186 H, forearm 0.146 H, head − pelvis = chin height 0.870 H − hip
    height 0.530 H = 0.340 H (:data:`STATURE_RATIOS`). Every comparison is a ratio in log space:

    1. Consistency (unit-free): the segments' own stature estimates l_i / r_i must agree
       within a factor exp(:data:`SEGMENT_LOG_SPREAD`) = 2 (for the arm: forearm / upper arm
       within 0.39–1.57 around Winter's 0.785). When one of three does not fit and the
       other two do, the unit comes from those two (the odd segment is left to the
       data-quality checks: docs/method.md §Data quality); otherwise S, E, W (or head,
       pelvis) are not the body parts the profile says.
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
        |S E|, median over the valid frames (file units).
    unit
        ``"auto"`` or a key of :data:`UNIT_SCALES_M`.
    forearm, head_pelvis
        |E W| and |head − pelvis|, medians likewise (file units), or None when not available.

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
    kept = _consistent_segments(own)
    if kept is None:
        ratio = (f"; forearm/upper arm {lengths['forearm'] / lengths['upper_arm']:.2f}, "
                 f"typical {STATURE_RATIOS['forearm'] / STATURE_RATIOS['upper_arm']:.2f}"
                 if "forearm" in lengths else "")
        raise InputError(path, f"cannot detect the unit: the segment lengths ({described} "
                         f"file units{ratio}) do not fit one body; check the skeleton "
                         "profile or set [ingest] unit")
    stature = stature_estimates_m({k: lengths[k] for k in kept})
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


def axis_codes(vectors: FloatArray) -> NDArray[np.int64]:
    """Index into :data:`UP_AXIS_LABELS` of the dominant signed axis of each row, (N, 3) → (N,).

    The axis of the largest |component| and its sign (``+x`` = 0 … ``+z`` = 2, ``-x`` = 3 …);
    -1 for a row that is zero or not finite.
    """
    v = np.asarray(vectors, dtype=np.float64).reshape(-1, 3)
    k = np.argmax(np.abs(v), axis=1)
    dominant = v[np.arange(v.shape[0]), k]
    codes = k + 3 * (dominant < 0)
    usable = np.isfinite(v).all(axis=1) & (dominant != 0)
    return np.where(usable, codes, -1).astype(np.int64)


@dataclass(frozen=True)
class UpCue:
    """One piece of evidence for the up axis (docs/method.md §Up axis).

    ``label`` is the signed axis the cue points along; ``share`` the fraction of the frames
    used in which that cue's own per-frame vector has ``label`` as its dominant axis.
    """

    name: str
    label: str
    share: float


def _median_cue(name: str, vectors: FloatArray, codes: NDArray[np.int64] | None = None
                ) -> UpCue | None:
    """The dominant axis of the median unit vector of ``vectors``, with its per-frame share.

    ``codes`` is :func:`axis_codes` of ``vectors`` when the caller has it.
    """
    if codes is None:
        codes = axis_codes(vectors)
    usable = codes >= 0
    if not usable.any():
        return None
    v = vectors[usable]
    unit = v / np.linalg.norm(v, axis=1, keepdims=True)
    code = int(axis_codes(np.median(unit, axis=0))[0])
    if code < 0:
        return None
    return UpCue(name, UP_AXIS_LABELS[code], float(np.mean(codes[usable] == code)))


def up_cues(head: FloatArray, pelvis: FloatArray, feet: FloatArray | None = None
            ) -> list[UpCue]:
    """The up-axis cues of a recording's (valid) frames, (N, 3) each, any length unit.

    1. ``head-pelvis median``: the median direction of head − pelvis;
    2. ``head-feet median``: the median direction of head − the feet's mean point (when
       ``feet`` is given);
    3. ``head-pelvis per frame``: the signed axis that head − pelvis points along in most
       frames.

    Frames where a vector is zero or not finite are left out of that cue.
    """
    trunk = np.asarray(head, dtype=np.float64) - np.asarray(pelvis, dtype=np.float64)
    trunk_codes = axis_codes(trunk)
    cues = [_median_cue("head-pelvis median", trunk, trunk_codes)]
    if feet is not None:
        cues.append(_median_cue("head-feet median", np.asarray(head) - np.asarray(feet)))
    codes = trunk_codes[trunk_codes >= 0]
    if codes.size:
        counts = np.bincount(codes, minlength=len(UP_AXIS_LABELS))
        top = int(np.argmax(counts))
        cues.append(UpCue("head-pelvis per frame", UP_AXIS_LABELS[top],
                          float(counts[top] / codes.size)))
    return [c for c in cues if c is not None]


def _described(cues: list[UpCue]) -> str:
    return ", ".join(f"{c.name} {c.label} ({100 * c.share:.0f} % of frames)" for c in cues)


def detect_up_axis(path: str, head: FloatArray, pelvis: FloatArray,
                   feet: FloatArray | None = None, declared: str | None = None
                   ) -> tuple[str, tuple[str, ...]]:
    """Up-axis label and notes, from evidence over all the frames given (docs/method.md §Up axis).

    The cues are those of :func:`up_cues`; the axis is that of the cue with the largest
    share (ties: head − feet, then the head − pelvis median, then per frame). A note is
    added when the cues do not all point along it, or when it holds in fewer than
    :data:`UP_AXIS_MIN_SHARE` of the frames. A ``declared`` label wins; a note is added
    when the strongest cue points along another axis in at least that share of the frames.

    Parameters
    ----------
    path
        The recording, for messages.
    head, pelvis, feet
        Positions over the valid frames, shape (N, 3) each; ``feet`` the feet's mean point
        or None.
    declared
        The up axis given by the manifest, ``[ingest] up_axis`` or the profile, or None.

    Raises
    ------
    InputError
        Nothing declared and no frame with head and pelvis apart.
    """
    cues = up_cues(head, pelvis, feet)
    order = {"head-feet median": 0, "head-pelvis median": 1, "head-pelvis per frame": 2}
    best = max(cues, key=lambda c: (c.share, -order[c.name]), default=None)
    if declared is not None:
        if best is not None and best.label != declared and best.share >= UP_AXIS_MIN_SHARE:
            return declared, (f"declared up axis {declared} disagrees with the recording: "
                              f"{_described(cues)}",)
        return declared, ()
    if best is None:
        raise InputError(path, "cannot detect the up axis: no valid frame with head and pelvis "
                         "apart; set [ingest] up_axis")
    notes: tuple[str, ...] = ()
    if any(c.label != best.label for c in cues) or best.share < UP_AXIS_MIN_SHARE:
        notes = (f"up axis {best.label} from the {best.name} cue; {_described(cues)}",)
    return best.label, notes
