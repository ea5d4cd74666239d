"""Builders of the takes labs bring, for the end-to-end tests of real recordings.

Two sources, both made here (nothing is copied from the shared samples):

- *Generated BVH takes*: a small virtual-participant set (:mod:`pipeline.synth`, the
  Motive 21-joint skeleton: Y up, facing +Z, symmetric about its local plane x = 0 with
  L ↔ R swapped), read back as channel values and edited (rest frame, glitch, bend, turn,
  mirror image), then written again with :func:`pipeline.io.bvh.format_bvh`.
- *Motive bone-CSV takes*: a person facing +x (Z up) whose right arm turns rigidly about
  the lateral axis through the shoulder by θ(t), a sum of minimum-jerk steps (paper eq.
  13). Every arm point then moves on a circle about that axis, so the fingertip speed is
  r_F·|θ̇| (r_F its distance from the axis) — exactly a minimum-jerk bell of duration T —
  and the chord A = 2 r_F sin(Θ/2) is the amplitude: closed forms for the movement window.

Mirror image about the body's sagittal plane (the plane through the root, normal the
root's local x axis R x̂): S = T(r) R M R⁻¹ T(−r), M = diag(−1, 1, 1). For the root joint
S R M = R and S r = r: its channels are unchanged. Every other joint of the symmetric
skeleton takes its twin's local rotation conjugated by M (M Rz(a) M = Rz(−a), M Rx(a) M =
Rx(a), M Ry(a) M = Ry(−a)): its Z and Y rotation channels negated, X kept.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import duckdb
import numpy as np
import pandas as pd

from pipeline.config import Config
from pipeline.io import motive_csv
from pipeline.io.bvh import BvhSkeleton, format_bvh, make_skeleton, read_bvh
from pipeline.runner import run_stages
from pipeline.stages import INGEST, durations, fitts, hamps, movements, primitives
from pipeline.stages.base import IngestStage, Recordings, Stage
from pipeline.synth.dataset import generate_dataset
from pipeline.synth.presets import apply_overrides, preset

RATE_HZ = 120.0
DT = 1.0 / RATE_HZ
MANIFEST = ("path", "participant", "task", "start_id", "target_id", "repetition",
            "target_width_m")
#: ingest, then the analysis stages up to the duration ratios and Fitts' law
ANALYSIS: tuple[Stage | IngestStage, ...] = (
    INGEST, movements.STAGE, primitives.STAGE, hamps.STAGE, durations.STAGE, fitts.STAGE)
#: a small generated set: 5 pick-ups (P01) and 4 deliveries (D01), 0.5 mm marker noise
SMALL_SET = ("pickup.n_participants=1", "delivery.n_participants=1",
             "pickup.target_ids=1,20,36,73,108", "delivery.start_ids=1,10",
             "delivery.target_ids=3,13")


# ------------------------------------------------------------------ running the pipeline


def write_manifest(root: Path, rows: Sequence[Mapping[str, object]]) -> None:
    """``root/manifest.csv`` of ``rows`` (the required columns, plus any optional ones)."""
    extra = [k for r in rows for k in r if k not in MANIFEST]
    columns = [*MANIFEST, *dict.fromkeys(extra)]
    lines = [",".join(columns)]
    lines += [",".join("" if r.get(c) is None else str(r.get(c)) for c in columns)
              for r in rows]
    (root / "manifest.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


def analyse(root: Path, config: Config | None = None,
            con: duckdb.DuckDBPyConnection | None = None,
            stages: Sequence[Stage | IngestStage] = ANALYSIS) -> duckdb.DuckDBPyConnection:
    """Ingest ``root`` and run ``stages`` on an in-memory DuckDB (or ``con``), serially."""
    con = duckdb.connect() if con is None else con
    run_stages(con, config or Config(), stages, recordings=Recordings(root), workers=1,
               progress=False)
    return con


# ------------------------------------------------------------------ generated BVH takes


@dataclass(frozen=True)
class Take:
    """Channel values of a BVH take and its skeleton (file units, degrees)."""

    skeleton: BvhSkeleton
    values: np.ndarray
    frame_time_s: float

    def columns(self, joint: str) -> slice:
        """The channel columns of ``joint`` (root: X Y Z position, Z X Y rotation)."""
        return self.skeleton.channel_slice(self.skeleton.index(joint))

    def text(self) -> str:
        """The BVH file (9 decimals: the generator's 6 are kept exactly)."""
        return format_bvh(self.skeleton, self.frame_time_s, self.values, precision=9)

    def write(self, path: Path) -> Path:
        """Write the take to ``path`` (folders made)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.text(), encoding="utf-8")
        return path

    def with_values(self, values: np.ndarray) -> Take:
        """The same skeleton with other channel values."""
        return Take(self.skeleton, values, self.frame_time_s)


def generate_small_set(out: Path, seed: int = 5) -> pd.DataFrame:
    """Generate :data:`SMALL_SET` under ``out``; its manifest rows (strings)."""
    generate_dataset(out, apply_overrides(preset("demo"), list(SMALL_SET)), seed=seed,
                     preset_name="demo", workers=1, heldout=False)
    return pd.read_csv(out / "manifest.csv", dtype=str, keep_default_na=False)


def read_take(path: Path) -> Take:
    """A BVH file's skeleton and channel values."""
    rec = read_bvh(path)
    return Take(rec.skeleton, np.array(rec.values, dtype=np.float64), rec.frame_time_s)


def placed(take: Take, x_m: float, z_m: float, yaw_deg: float) -> Take:
    """The take with its root moved to (x, ·, z) and turned by ``yaw`` about Y (constant)."""
    values = take.values.copy()
    root = take.columns(take.skeleton.names[0])
    values[:, root.start] = x_m
    values[:, root.start + 2] = z_m
    values[:, root.start + 5] = yaw_deg
    return take.with_values(values)


def twin(name: str) -> str:
    """The joint's counterpart on the other side (``RHand`` ↔ ``LHand``; itself if central)."""
    side = {"L": "R", "R": "L"}
    return side[name[0]] + name[1:] if name[:1] in side and name[1:2].isupper() else name


def sagittal_mirror(take: Take) -> Take:
    """The mirror image about the body's sagittal plane (module docstring).

    The root's channels are kept; every other joint takes its twin's channels with the Z
    and Y rotations negated. The left arm then performs the mirror image of what the right
    arm did, in the same place.
    """
    sk = take.skeleton
    out = take.values.copy()
    sign = {"Zrotation": -1.0, "Xrotation": 1.0, "Yrotation": -1.0}
    for j, name in enumerate(sk.names):
        if sk.parents[j] < 0:
            continue
        factors = np.array([sign[c] for c in sk.channels[j]])
        out[:, take.columns(name)] = take.values[:, take.columns(twin(name))] * factors
    return take.with_values(out)


def without_legs(take: Take) -> Take:
    """The take on a skeleton without thighs, shins, feet and toes (channels dropped)."""
    sk = take.skeleton
    keep = [i for i, n in enumerate(sk.names) if not n.endswith(("Thigh", "Shin", "Foot", "Toe"))]
    rows = [(sk.names[i], keep.index(int(sk.parents[i])) if sk.parents[i] >= 0 else -1,
             tuple(sk.offsets[i]), sk.channels[i]) for i in keep]
    ends = {keep.index(i): tuple(v) for i, v in sk.end_sites.items() if i in keep}
    cols = np.concatenate([np.arange(sk.n_channels)[sk.channel_slice(i)] for i in keep])
    return Take(make_skeleton(rows, ends), take.values[:, cols], take.frame_time_s)


# ------------------------------------------------------------------ Motive bone-CSV takes


def min_jerk_fraction(x: np.ndarray) -> np.ndarray:
    """10τ³ − 15τ⁴ + 6τ⁵ of eq. 13, τ clipped to [0, 1]."""
    x = np.clip(x, 0.0, 1.0)
    return np.asarray(10 * x**3 - 15 * x**4 + 6 * x**5)


@dataclass(frozen=True)
class Step:
    """One minimum-jerk step of the arm's rotation: onset (s), duration (s), angle (deg)."""

    t0_s: float
    T_s: float
    angle_deg: float


#: the rotating arm (m): shoulder S, upper arm 20° forward of straight down, forearm 70°
#: (elbow flexion 50°), hand along the forearm (Motive CSV: F = W + 0.08 m)
SHOULDER = np.array([0.0, -0.2, 1.4])
UPPER_ARM_M, FOREARM_M, HAND_M = 0.28, 0.25, 0.08
UPPER_DEG, FORE_DEG = 20.0, 70.0


def _down_forward(alpha_rad: np.ndarray) -> np.ndarray:
    """Unit vectors (N, 3) at ``alpha`` from straight down (−z) toward forward (+x)."""
    return np.stack([np.sin(alpha_rad), np.zeros_like(alpha_rad), -np.cos(alpha_rad)], axis=1)


def arm_angle_rad(steps: Sequence[Step], n_frames: int) -> np.ndarray:
    """θ(t) per frame (rad): the sum of the steps' minimum-jerk rises (negative: back)."""
    t = np.arange(n_frames) * DT
    theta = np.zeros(n_frames)
    for s in steps:
        theta += np.radians(s.angle_deg) * min_jerk_fraction((t - s.t0_s) / s.T_s)
    return theta


def fingertip_radius_m() -> float:
    """r_F: the fingertip's distance from the rotation axis (the lateral line through S)."""
    e = UPPER_ARM_M * _down_forward(np.radians([UPPER_DEG]))[0]
    f = e + (FOREARM_M + HAND_M) * _down_forward(np.radians([FORE_DEG]))[0]
    return float(np.hypot(f[0], f[2]))


def fingertip_at(angle_deg: float) -> np.ndarray:
    """Closed-form fingertip F (m) of :func:`motive_bones` with the arm turned by θ."""
    theta = np.radians([angle_deg])
    e = UPPER_ARM_M * _down_forward(np.radians(UPPER_DEG) + theta)[0]
    return np.asarray(SHOULDER + e + (FOREARM_M + HAND_M)
                      * _down_forward(np.radians(FORE_DEG) + theta)[0])


def chord_m(angle_deg: float) -> float:
    """Closed-form amplitude of a step: A = 2 r_F sin(Θ/2)."""
    return 2.0 * fingertip_radius_m() * abs(np.sin(np.radians(angle_deg) / 2))


def motive_bones(steps: Sequence[Step], n_frames: int) -> dict[str, np.ndarray]:
    """Rows x, y, z, qx, qy, qz, qw (N, 7) of the eight bones a reading opens.

    The right arm turns about −y through S by θ(t) (:func:`arm_angle_rad`): RUArm at S,
    RFArm at E, RHand at W with its local −x axis along the forearm (the bone turned
    about y by −(90° + 70° + θ)); the left arm hangs still 0.4 m to the left; hip and head
    on the vertical through the body's middle; the other bones' rotations the identity.
    """
    theta = arm_angle_rad(steps, n_frames)
    e = SHOULDER + UPPER_ARM_M * _down_forward(np.radians(UPPER_DEG) + theta)
    w = e + FOREARM_M * _down_forward(np.radians(FORE_DEG) + theta)
    beta = -(np.radians(90.0 + FORE_DEG) + theta)  # Ry(β)(−x̂) = forearm direction
    hand_q = np.stack([np.zeros(n_frames), np.sin(beta / 2), np.zeros(n_frames),
                       np.cos(beta / 2)], axis=1)
    identity = np.tile([0.0, 0.0, 0.0, 1.0], (n_frames, 1))

    def still(p: Sequence[float] | np.ndarray) -> np.ndarray:
        return np.hstack([np.tile(np.asarray(p, dtype=float), (n_frames, 1)), identity])

    return {"hip": still((0.0, 0.0, 1.0)), "head": still((0.0, 0.0, 1.65)),
            "RUArm": still(SHOULDER), "RFArm": np.hstack([e, identity]),
            "RHand": np.hstack([w, hand_q]), "LUArm": still((0.0, 0.2, 1.4)),
            "LFArm": still((0.0, 0.2, 1.12)), "LHand": still((0.0, 0.2, 0.87))}


def write_motive(prefix: Path, bones: Mapping[str, np.ndarray],
                 empty_cells: Mapping[str, Sequence[int]] | None = None,
                 blank_rows: Sequence[int] = ()) -> Path:
    """Write ``<prefix>_<Bone>_pose_saved.csv`` files; returns ``prefix``.

    ``empty_cells`` maps a bone to the frames Motive could not solve (written ``,,,,,,``);
    ``blank_rows`` are frames written as empty lines in every bone file (dropped frames).
    """
    prefix.parent.mkdir(parents=True, exist_ok=True)
    for bone, rows in bones.items():
        lines = [",".join(f"{v:.9f}" for v in r) for r in rows]
        for i in (empty_cells or {}).get(bone, ()):
            lines[i] = ",,,,,,"
        for i in blank_rows:
            lines[i] = ""
        text = ",".join(motive_csv.HEADER) + "\n" + "\n".join(lines) + "\n"
        motive_csv.bone_path(prefix, bone).write_text(text, encoding="utf-8")
    return prefix
