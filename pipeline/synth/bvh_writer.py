"""A general BVH writer: skeleton list + (N, C) motion array + frame time → BVH text.

Conventions (the ones OptiTrack Motive and bvhio use): a joint's rotation channels are Euler
angles in degrees, composed in channel order as intrinsic rotations, e.g. ``Zrotation
Xrotation Yrotation`` is R = Rz · Rx · Ry; a joint's world pose is its parent's world pose
times (translate(offset) · R). Numbers are written with a fixed format so that the same
arrays always give the same bytes. Used by ``hamp synth`` and reusable for the robot BVH.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pipeline.io.files import write_atomic

ROOT_CHANNELS: tuple[str, ...] = (
    "Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
JOINT_CHANNELS: tuple[str, ...] = ("Zrotation", "Xrotation", "Yrotation")


@dataclass(frozen=True)
class BvhJoint:
    """One joint of a BVH hierarchy.

    Parameters
    ----------
    name
        Joint name as written after ``ROOT`` / ``JOINT``.
    parent
        Index of the parent in the joint list (−1 for the root; parents come first).
    offset
        Offset from the parent joint in the parent's frame, file units, shape (3,).
    channels
        Channel names in file order (root: 6, others: 3 rotations).
    end_site
        Offset of an ``End Site`` child, or None when the joint has none.
    """

    name: str
    parent: int
    offset: tuple[float, float, float]
    channels: tuple[str, ...] = JOINT_CHANNELS
    end_site: tuple[float, float, float] | None = None


def channel_slices(joints: Sequence[BvhJoint]) -> dict[str, slice]:
    """Column range of each joint's channels in the motion array, keyed by joint name."""
    out: dict[str, slice] = {}
    start = 0
    for joint in joints:
        out[joint.name] = slice(start, start + len(joint.channels))
        start += len(joint.channels)
    return out


def _check_hierarchy(joints: Sequence[BvhJoint]) -> None:
    if not joints or joints[0].parent != -1:
        raise ValueError("the first joint must be the root (parent -1)")
    for i, joint in enumerate(joints[1:], start=1):
        if not 0 <= joint.parent < i:
            raise ValueError(f"joint {joint.name!r}: parent index {joint.parent} must precede it")


def _fmt3(values: Sequence[float], precision: int) -> str:
    return " ".join(f"{v + 0.0:.{precision}f}" for v in values)


def format_hierarchy(joints: Sequence[BvhJoint], precision: int = 6) -> str:
    """The ``HIERARCHY`` section of a BVH file (tabs for indentation, like Motive)."""
    _check_hierarchy(joints)
    children: dict[int, list[int]] = {i: [] for i in range(len(joints))}
    for i, joint in enumerate(joints[1:], start=1):
        children[joint.parent].append(i)
    lines = ["HIERARCHY"]

    def emit(i: int, depth: int) -> None:
        joint = joints[i]
        pad = "\t" * depth
        lines.append(f"{pad}{'ROOT' if i == 0 else 'JOINT'} {joint.name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}\tOFFSET {_fmt3(joint.offset, precision)}")
        lines.append(f"{pad}\tCHANNELS {len(joint.channels)} {' '.join(joint.channels)}")
        if joint.end_site is not None:
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{",
                          f"{pad}\t\tOFFSET {_fmt3(joint.end_site, precision)}", f"{pad}\t}}"])
        for child in children[i]:
            emit(child, depth + 1)
        lines.append(f"{pad}}}")

    emit(0, 0)
    return "\n".join(lines) + "\n"


def format_motion(motion: NDArray[np.float64], frame_time_s: float, precision: int = 6) -> str:
    """The ``MOTION`` section: frame count, frame time (8 decimals) and one line per frame."""
    motion = np.asarray(motion, dtype=np.float64)
    if motion.ndim != 2:
        raise ValueError(f"motion must be (frames, channels), got shape {motion.shape}")
    # + 0.0 turns -0.0 into 0.0 so that a value's text never depends on the sign of zero
    rounded = np.round(motion, precision) + 0.0
    row = " ".join([f"%.{precision}f"] * motion.shape[1])
    body = "\n".join(row % tuple(r) for r in rounded.tolist())
    return f"MOTION\nFrames: {motion.shape[0]}\nFrame Time: {frame_time_s:.8f}\n{body}\n"


def format_bvh(joints: Sequence[BvhJoint], motion: NDArray[np.float64], frame_time_s: float,
               precision: int = 6) -> str:
    """Whole BVH text of a skeleton and its motion.

    Parameters
    ----------
    joints
        The hierarchy, parents before children.
    motion
        Channel values, shape (N, C) with C the total channel count, in the joints' order:
        positions in file units, rotations in degrees.
    frame_time_s
        Seconds per frame (e.g. 1/120).
    precision
        Decimals of every number written.
    """
    n_channels = sum(len(j.channels) for j in joints)
    if np.ndim(motion) != 2 or np.shape(motion)[1] != n_channels:
        raise ValueError(f"motion must have {n_channels} columns, got shape {np.shape(motion)}")
    return format_hierarchy(joints, precision) + format_motion(motion, frame_time_s, precision)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write a UTF-8 text file atomically (:func:`pipeline.io.files.write_atomic`)."""
    write_atomic(path, text)


def write_bvh(path: str | Path, joints: Sequence[BvhJoint], motion: NDArray[np.float64],
              frame_time_s: float, precision: int = 6) -> None:
    """Write a BVH file atomically (see :func:`format_bvh`)."""
    write_text_atomic(path, format_bvh(joints, motion, frame_time_s, precision))
