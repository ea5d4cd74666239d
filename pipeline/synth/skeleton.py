"""The virtual participant's body: anthropometry and the Motive 21-joint skeleton.

Segment lengths are fractions of stature H from Winter, *Biomechanics and Motor Control of
Human Movement*, 4th ed. (2009), Fig. 4.1 (e.g. upper arm 0.186 H, forearm 0.146 H, hand
0.108 H, shoulder height 0.818 H, shoulder width 0.259 H); stature is drawn from the adult
distribution of GB/T 10000-1988 *Human dimensions of Chinese adults* (18–60 years: men
P50 1678 mm, P5–P95 1583–1775 mm; women P50 1570 mm, P5–P95 1484–1659 mm), since the
paper's participants were recorded in China. Each segment gets an individual deviation
from Winter's ratio (coefficient of variation ``segment_cv``).

The rest pose is Motive's: Y up, the person faces +Z, arms straight out sideways (right arm
toward −X), every rotation zero. Body frame: forward +Z, left +X, up +Y. The skeleton is a
:class:`pipeline.io.bvh.BvhSkeleton`, the type the BVH reader returns and the writer takes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pipeline.io.bvh import JOINT_CHANNELS, ROOT_CHANNELS, BvhSkeleton, make_skeleton

UP = np.array([0.0, 1.0, 0.0])

# canonical joint keys (Motive names) and their FBX / MotionBuilder names, parents first
MOTIVE_TO_FBX: dict[str, str] = {
    "Hip": "Hips", "Ab": "Spine", "Chest": "Spine1", "Neck": "Neck", "Head": "Head",
    "LShoulder": "LeftShoulder", "LUArm": "LeftArm", "LFArm": "LeftForeArm",
    "LHand": "LeftHand",
    "RShoulder": "RightShoulder", "RUArm": "RightArm", "RFArm": "RightForeArm",
    "RHand": "RightHand",
    "LThigh": "LeftUpLeg", "LShin": "LeftLeg", "LFoot": "LeftFoot", "LToe": "LeftToeBase",
    "RThigh": "RightUpLeg", "RShin": "RightLeg", "RFoot": "RightFoot", "RToe": "RightToeBase",
}
UNIT_SCALE: dict[str, float] = {"m": 1.0, "cm": 100.0}  # file units per metre

# Winter (2009) Fig. 4.1: segment lengths / heights as fractions of stature
WINTER_RATIOS: dict[str, float] = {
    "upper_arm": 0.186, "forearm": 0.146, "hand": 0.108,
    "shoulder_height": 0.818, "shoulder_width": 0.259, "hip_height": 0.530,
    "hip_width": 0.191, "knee_height": 0.285, "ankle_height": 0.039, "foot_length": 0.152,
    "chin_height": 0.870,
}


@dataclass(frozen=True)
class Body:
    """One participant's dimensions in metres (the arm segments are the ones the analysis sees).

    ``clavicle_m`` is the chest-to-shoulder (S) offset; S = chest + clavicle in the rest pose.
    """

    stature_m: float
    upper_arm_m: float
    forearm_m: float
    hand_m: float
    shoulder_height_m: float
    shoulder_half_width_m: float
    hip_height_m: float
    hip_half_width_m: float
    thigh_m: float
    shank_m: float
    ankle_height_m: float
    foot_length_m: float

    @property
    def arm_m(self) -> float:
        """Upper arm + forearm: the normalising length of the posture model."""
        return self.upper_arm_m + self.forearm_m

    def segment_lengths(self) -> dict[str, float]:
        """Right-arm segment lengths (m): S–E, E–W, W–F."""
        return {"upper_arm": self.upper_arm_m, "forearm": self.forearm_m, "hand": self.hand_m}


def draw_body(rng: np.random.Generator, stature_mm: tuple[float, float],
              segment_cv: float) -> Body:
    """Draw a body: stature ~ N(mean, sd) (mm), each Winter ratio × (1 + N(0, segment_cv))."""
    stature = float(rng.normal(stature_mm[0], stature_mm[1])) / 1000.0
    names = ("upper_arm", "forearm", "hand", "shoulder_height", "shoulder_width",
             "hip_height", "hip_width", "knee_height", "ankle_height", "foot_length")
    dev = 1.0 + segment_cv * rng.standard_normal(len(names))
    r = {n: WINTER_RATIOS[n] * stature * d for n, d in zip(names, dev, strict=True)}
    return Body(
        stature_m=stature, upper_arm_m=r["upper_arm"], forearm_m=r["forearm"], hand_m=r["hand"],
        shoulder_height_m=r["shoulder_height"], shoulder_half_width_m=r["shoulder_width"] / 2,
        hip_height_m=r["hip_height"], hip_half_width_m=r["hip_width"] / 2,
        thigh_m=r["hip_height"] - r["knee_height"], shank_m=r["knee_height"] - r["ankle_height"],
        ankle_height_m=r["ankle_height"], foot_length_m=r["foot_length"])


def _rounded(v: Sequence[float], scale: float, precision: int) -> tuple[float, float, float]:
    a, b, c = (round(float(x) * scale, precision) + 0.0 for x in v)
    return (a, b, c)


def build_skeleton(body: Body, naming: str = "motive", unit: str = "m",
                   precision: int = 6) -> BvhSkeleton:
    """The 21-joint Motive skeleton of a body, offsets in file units rounded as written.

    Parameters
    ----------
    body
        Dimensions in metres.
    naming
        ``"motive"`` (Hip, Ab, Chest, …, RUArm, RFArm, RHand) or ``"fbx"`` (Hips, Spine, …).
    unit
        ``"m"`` or ``"cm"`` (file units).
    precision
        Decimals written in the file; offsets are rounded to them here so that the written
        skeleton and the one the generator computes with are the same.
    """
    if naming not in ("motive", "fbx"):
        raise ValueError(f"skeleton naming must be 'motive' or 'fbx', got {naming!r}")
    if unit not in UNIT_SCALE:
        raise ValueError(f"unit must be one of {sorted(UNIT_SCALE)}, got {unit!r}")
    s = UNIT_SCALE[unit]
    h = body.stature_m
    chest_y = 0.71 * h  # rest heights of the trunk joints (Winter: chin 0.870 H)
    ab_y = body.hip_height_m + 0.045 * h
    neck_y = 0.835 * h
    head_y = WINTER_RATIOS["chin_height"] * h
    # left side; the right side mirrors x (toward −X)
    clav_root = np.array([0.02 * h, body.shoulder_height_m - 0.008 * h - chest_y, 0.0])
    clav = np.array([body.shoulder_half_width_m - 0.02 * h, 0.008 * h, 0.0])
    toe_y = body.ankle_height_m
    spec: list[tuple[str, str, Sequence[float], Sequence[float] | None]] = [
        ("Hip", "", (0.0, 0.0, 0.0), None),
        ("Ab", "Hip", (0.0, ab_y - body.hip_height_m, 0.0), None),
        ("Chest", "Ab", (0.0, chest_y - ab_y, 0.0), None),
        ("Neck", "Chest", (0.0, neck_y - chest_y, 0.0), None),
        ("Head", "Neck", (0.0, head_y - neck_y, 0.01 * h), (0.0, (1.0 - 0.870) * h, 0.0)),
    ]
    for side, sign in (("L", 1.0), ("R", -1.0)):
        m = np.array([sign, 1.0, 1.0])
        spec += [
            (f"{side}Shoulder", "Chest", clav_root * m, None),
            (f"{side}UArm", f"{side}Shoulder", clav * m, None),
            (f"{side}FArm", f"{side}UArm", (sign * body.upper_arm_m, 0.0, 0.0), None),
            (f"{side}Hand", f"{side}FArm", (sign * body.forearm_m, 0.0, 0.0),
             (sign * body.hand_m, 0.0, 0.0)),
        ]
    for side, sign in (("L", 1.0), ("R", -1.0)):
        spec += [
            (f"{side}Thigh", "Hip", (sign * body.hip_half_width_m, 0.0, 0.0), None),
            (f"{side}Shin", f"{side}Thigh", (0.0, -body.thigh_m, 0.0), None),
            (f"{side}Foot", f"{side}Shin", (0.0, -body.shank_m, 0.0), None),
            (f"{side}Toe", f"{side}Foot", (0.0, -0.8 * toe_y, 0.75 * body.foot_length_m),
             (0.0, 0.0, 0.25 * body.foot_length_m)),
        ]
    index = {key: i for i, (key, *_rest) in enumerate(spec)}
    rows = [(key if naming == "motive" else MOTIVE_TO_FBX[key], index[parent] if parent else -1,
             _rounded(offset, s, precision), JOINT_CHANNELS if parent else ROOT_CHANNELS)
            for key, parent, offset, _end in spec]
    ends = {i: _rounded(end, s, precision) for i, (*_rest, end) in enumerate(spec)
            if end is not None}
    return make_skeleton(rows, ends)


def joint_index(skeleton: BvhSkeleton, key: str) -> int:
    """Index of a joint by its canonical (Motive) key, whatever the naming of the skeleton."""
    for candidate in (key, MOTIVE_TO_FBX.get(key, key)):
        if candidate in skeleton.names:
            return skeleton.index(candidate)
    raise KeyError(f"joint {key!r} not in the skeleton ({', '.join(skeleton.names)})")
