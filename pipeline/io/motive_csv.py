"""OptiTrack Motive bone-pose CSV export: one file per bone, header ``x,y,z,q0,q1,q2,q3``.

A recording is a *prefix*: ``<dir>/<person>`` names the files
``<dir>/<person>_<Bone>_pose_saved.csv`` (e.g. ``giver_RHand_pose_saved.csv``), one per
Motive bone (``hip, ab, chest, neck, head, LShoulder, LUArm, LFArm, LHand, RShoulder, RUArm,
RFArm, RHand``). Positions are metres and the bone position is its proximal joint
(RUArm = shoulder S, RFArm = elbow E, RHand = wrist W).

Quaternion order, read off the KTH handover sample (docs/decisions.md): ``q0, q1, q2, q3``
are ``x, y, z, w`` (scalar last). With that reading every arm bone's local −x axis points
along its segment to the next joint in every frame (RUArm → RFArm, RFArm → RHand,
RShoulder → RUArm: mean local direction (−1, 0, 0), spread < 1e-4); reading q0 as w gives
a direction that wanders by 0.1–0.6 over the trial. The hand bone's local −x axis is
therefore taken as the wrist → fingertip direction.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pipeline.errors import InputError

FloatArray = NDArray[np.float64]

HEADER = ("x", "y", "z", "q0", "q1", "q2", "q3")
SUFFIX = "_pose_saved.csv"
ARM_BONES = ("RUArm", "RFArm", "RHand", "LUArm", "head", "hip")
HAND_AXIS_LOCAL = np.array([-1.0, 0.0, 0.0])  # wrist -> fingertip in the RHand bone frame
UNIT_QUATERNION_TOLERANCE = 1e-3


@dataclass(frozen=True)
class MotiveBones:
    """Poses of the bones of one person: position (N, 3) m and quaternion w, x, y, z (N, 4)."""

    prefix: str
    positions: dict[str, FloatArray]
    quaternions_wxyz: dict[str, FloatArray]
    sha256: str

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(next(iter(self.positions.values())).shape[0])


def bone_path(prefix: str | Path, bone: str) -> Path:
    """The CSV file of ``bone`` for a recording prefix such as ``dir/giver``."""
    p = Path(prefix)
    return p.with_name(f"{p.name}_{bone}{SUFFIX}")


def prefix_of(path: str | Path) -> Path | None:
    """The recording prefix of a ``<person>_RHand_pose_saved.csv`` file, else None."""
    p = Path(path)
    tail = f"_RHand{SUFFIX}"
    if p.name.endswith(tail) and len(p.name) > len(tail):
        return p.with_name(p.name[: -len(tail)])
    return None


def _read_bone(path: Path) -> FloatArray:
    try:
        data = path.read_bytes()
    except FileNotFoundError as exc:
        raise InputError(str(path), "bone file missing") from exc
    except OSError as exc:
        raise InputError(str(path), f"cannot read file: {exc.strerror or exc}") from exc
    if not data.strip():
        raise InputError(str(path), "empty file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(str(path), f"not UTF-8 text (byte {exc.start})") from exc
    first, _, body = text.partition("\n")
    header = tuple(t.strip() for t in first.strip().split(","))
    if header != HEADER:
        raise InputError(str(path), f"line 1: expected header {','.join(HEADER)}, "
                         f"got {first.strip()[:60]!r}")
    if not body.strip():
        raise InputError(str(path), "zero frames")
    try:
        values = np.loadtxt(body.splitlines(), delimiter=",", dtype=np.float64, ndmin=2,
                            comments=None)
    except ValueError as exc:
        raise InputError(str(path), f"bad data: {str(exc).split(';')[0]}") from exc
    if values.shape[0] == 0:
        raise InputError(str(path), "zero frames")
    if values.shape[1] != len(HEADER):
        raise InputError(str(path), f"expected {len(HEADER)} values per row, "
                         f"found {values.shape[1]}")
    bad = np.flatnonzero(~np.isfinite(values).all(axis=1))
    if bad.size:
        raise InputError(str(path), f"line {bad[0] + 2}: non-finite value (lost tracking?)")
    norms = np.linalg.norm(values[:, 3:], axis=1)
    off = np.flatnonzero(np.abs(norms - 1.0) > UNIT_QUATERNION_TOLERANCE)
    if off.size:
        raise InputError(str(path), f"line {off[0] + 2}: quaternion norm {norms[off[0]]:.4f},"
                         " expected 1")
    return values


def read_motive_bones(prefix: str | Path, bones: tuple[str, ...] = ARM_BONES) -> MotiveBones:
    """Read the bone CSVs of one person (``prefix`` like ``dir/giver``).

    The sha256 covers the bytes of the files read, in ``bones`` order.

    Raises
    ------
    InputError
        A missing, empty or malformed bone file, non-finite values, non-unit quaternions,
        or bones with different numbers of frames.
    """
    digest = hashlib.sha256()
    positions: dict[str, FloatArray] = {}
    quaternions: dict[str, FloatArray] = {}
    counts: dict[str, int] = {}
    for bone in bones:
        path = bone_path(prefix, bone)
        values = _read_bone(path)
        digest.update(path.read_bytes())
        positions[bone] = values[:, :3]
        # q0..q3 = x, y, z, w in this export (module docstring): reorder to w, x, y, z
        quaternions[bone] = np.concatenate([values[:, 6:7], values[:, 3:6]], axis=1)
        counts[bone] = values.shape[0]
    if len(set(counts.values())) > 1:
        raise InputError(str(prefix), f"bones have different numbers of frames: {counts}")
    return MotiveBones(prefix=str(prefix), positions=positions, quaternions_wxyz=quaternions,
                       sha256=digest.hexdigest())


def motive_sha256(prefix: str | Path, bones: tuple[str, ...] = ARM_BONES) -> str:
    """sha256 over the bytes of the bone files of a recording (missing files: skipped)."""
    digest = hashlib.sha256()
    for bone in bones:
        path = bone_path(prefix, bone)
        if path.is_file():
            digest.update(path.read_bytes())
    return digest.hexdigest()
