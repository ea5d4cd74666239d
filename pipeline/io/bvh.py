"""BVH files: one skeleton type, the reader, the writer and a vectorised forward kinematics.

:class:`BvhSkeleton` is the joint tree of every BVH the package reads or writes (names,
parents, OFFSETs, channel layouts, End Sites); :func:`make_skeleton` builds one from rows,
:func:`parse_bvh` / :func:`read_bvh` from a file, and :func:`format_bvh` / :func:`write_bvh`
write one with its (N, C) channel values (``hamp synth``'s participants, ``hamp plan
--bvh``'s robot arm).

Reading: the hierarchy (joint names, parents, channels, End Sites) comes from
``bvhio.readAsBvh`` (without key frames). Before bvhio sees a file, :func:`read_bvh` checks
what bvhio's parser cannot survive (empty or binary files, unbalanced braces, a missing
MOTION / ``Frames:`` / ``Frame Time:`` header: bvhio loops forever at an unexpected end of
file) so every bad file ends in one :class:`~pipeline.errors.InputError`. OFFSET values are
re-read from the text in float64 (bvhio keeps them in float32). The MOTION block is
tokenised by one ``numpy.loadtxt`` call (with ``delimiter=" "`` first, about 25 % faster on
the usual single-space frame lines, and with any whitespace when that fails; the values are
the same, see :func:`_tokenise_motion`); forward kinematics then runs over all frames at
once, joint by joint, each rotation channel applied to every frame in one vectorised step
(:func:`forward_kinematics`). Position channels *replace* the matching OFFSET component
(bvhio's reading); rotation channels compose intrinsically in file order (see
:mod:`pipeline.kinematics.rotations`).

Writing (the conventions of OptiTrack Motive and bvhio): rotation channels are Euler angles
in degrees composed in channel order as intrinsic rotations (``Zrotation Xrotation
Yrotation`` is R = Rz · Rx · Ry); tabs indent the hierarchy; every number has a fixed count
of decimals, so the same arrays always give the same bytes.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import bvhio
import numpy as np
from numpy.typing import NDArray

from pipeline.errors import InputError
from pipeline.io.files import write_atomic

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

CHANNEL_NAMES = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
#: Motive's channels of a root joint and of every other joint (rotations in Z X Y order).
ROOT_CHANNELS: tuple[str, ...] = (
    "Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
JOINT_CHANNELS: tuple[str, ...] = ("Zrotation", "Xrotation", "Yrotation")
_AXIS = {"X": 0, "Y": 1, "Z": 2}
_MOTION_LINE = re.compile(r"^[ \t]*MOTION[ \t]*$", re.MULTILINE)
_FRAMES_LINE = re.compile(r"\s*Frames:\s*(\S+)[ \t]*\n\s*Frame\s+Time:\s*(\S+)[ \t]*(?:\n|\Z)")


@dataclass(frozen=True)
class BvhSkeleton:
    """The joint tree of a BVH file, read or to be written, joints in file (= channel) order.

    Made by :func:`parse_bvh` and by :func:`make_skeleton`; :func:`format_bvh` writes it.

    Attributes
    ----------
    names
        Joint names, shape (J,); parents precede children.
    parents
        Index of each joint's parent, ``-1`` for the root, shape (J,).
    offsets
        OFFSET of each joint in its parent's frame, file units, shape (J, 3).
    channels
        Channel names of each joint, in file order.
    channel_start
        Column of each joint's first channel in a frame line, shape (J,).
    end_sites
        End Site OFFSET (file units) of each joint that has one, by joint index.
    """

    names: tuple[str, ...]
    parents: IntArray
    offsets: FloatArray
    channels: tuple[tuple[str, ...], ...]
    channel_start: IntArray
    end_sites: dict[int, FloatArray]

    def __post_init__(self) -> None:
        """Check the tree: one root first, parents before children, one row per joint."""
        n = len(self.names)
        if (self.parents.shape != (n,) or self.offsets.shape != (n, 3)
                or len(self.channels) != n or self.channel_start.shape != (n,)):
            raise ValueError(f"skeleton arrays disagree with its {n} joint names")
        if n == 0 or int(self.parents[0]) != -1:
            raise ValueError("the first joint must be the root (parent -1)")
        for i in range(1, n):
            if not 0 <= int(self.parents[i]) < i:
                raise ValueError(f"joint {self.names[i]!r}: parent index {int(self.parents[i])} "
                                 "must precede it")
        if any(not 0 <= j < n for j in self.end_sites):
            raise ValueError(f"End Site of a joint index outside 0..{n - 1}")

    @property
    def n_channels(self) -> int:
        """Values per frame line."""
        return sum(len(c) for c in self.channels)

    def channel_slice(self, joint: int) -> slice:
        """Columns of ``joint``'s channels in a frame line (an (N, C) values array)."""
        start = int(self.channel_start[joint])
        return slice(start, start + len(self.channels[joint]))

    def index(self, name: str) -> int:
        """Index of the joint named exactly ``name`` (ValueError if absent)."""
        return self.names.index(name)

    def children(self, joint: int) -> list[int]:
        """Indices of the direct children of ``joint``."""
        return [int(i) for i in np.flatnonzero(self.parents == joint)]


@dataclass(frozen=True)
class BvhRecording:
    """A parsed BVH file: hierarchy, frame time and the raw channel values (N, C)."""

    path: str
    skeleton: BvhSkeleton
    frame_time_s: float
    values: FloatArray

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.values.shape[0])


def _decode(path: Path, data: bytes) -> str:
    if not data or data.isspace():  # isspace stops at the first other byte
        raise InputError(str(path), "empty file")
    if b"\x00" in data:
        raise InputError(str(path), "binary data (NUL bytes), not BVH text")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(str(path), f"not UTF-8 text (byte {exc.start})") from exc
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    return text


def _scan_header(path: str, header: str) -> list[tuple[str, str, FloatArray]]:
    """Check the HIERARCHY text before bvhio reads it; collect float64 OFFSETs.

    Returns ``[(kind, joint, offset)]`` in file order, ``kind`` being ``"joint"`` (the
    joint's own OFFSET) or ``"end"`` (the End Site of ``joint``).
    """
    lines = header.split("\n")
    first = next((ln.split() for ln in lines if ln.split()), [])
    if first != ["HIERARCHY"]:
        raise InputError(path, "line 1: expected 'HIERARCHY'")
    depth = 0
    for number, line in enumerate(lines, start=1):
        depth += line.count("{") - line.count("}")
        if depth < 0:
            raise InputError(path, f"line {number}: unbalanced braces ('}}' without '{{')")
    if depth != 0:
        raise InputError(path, f"unbalanced braces in HIERARCHY ({depth} '{{' not closed)")
    offsets: list[tuple[str, str, FloatArray]] = []
    stack: list[str] = []  # names of the open joint blocks
    opener: tuple[str, str] | None = None  # (kind, joint) of the block about to open
    pending: tuple[str, str] | None = None  # (kind, joint) whose OFFSET comes next
    for number, line in enumerate(lines, start=1):
        tokens = line.split()
        if not tokens:
            continue
        head = tokens[0]
        if head in ("ROOT", "JOINT") and len(tokens) >= 2:
            opener = ("joint", " ".join(tokens[1:]))
        elif head == "End":
            opener = ("end", stack[-1] if stack else "")
        elif tokens == ["{"]:
            stack.append(opener[1] if opener and opener[0] == "joint" else "<end>")
            pending, opener = opener, None
        elif tokens == ["}"] and stack:
            stack.pop()
        elif head == "OFFSET":
            if pending is None:
                raise InputError(path, f"line {number}: OFFSET outside a joint")
            try:
                values = np.array([float(t) for t in tokens[1:]], dtype=np.float64)
            except ValueError as exc:
                raise InputError(path, f"line {number}: OFFSET is not numeric") from exc
            if values.shape != (3,) or not np.isfinite(values).all():
                raise InputError(path, f"line {number}: OFFSET needs 3 finite numbers")
            offsets.append((pending[0], pending[1], values))
            pending = None
    if not offsets:
        raise InputError(path, "HIERARCHY defines no joint")
    return offsets


def _skeleton_from_bvhio(path: str, offsets: list[tuple[str, str, FloatArray]]) -> BvhSkeleton:
    """Build the skeleton from bvhio's parse, with float64 offsets from the text."""
    try:
        container = bvhio.readAsBvh(path, loadKeyFrames=False)
    except (SyntaxError, ValueError, IndexError, TypeError, UnicodeDecodeError) as exc:
        detail = exc.args[0] if exc.args else type(exc).__name__
        line = ""
        if isinstance(exc, SyntaxError) and len(exc.args) > 1 and len(exc.args[1]) > 1:
            line = f"line {exc.args[1][1]}: "
        raise InputError(path, f"{line}invalid HIERARCHY: {detail}") from exc
    layout = container.Root.layout()
    joints = [entry[0] for entry in layout]
    position = {id(j): i for i, j in enumerate(joints)}
    names = tuple(str(j.Name) for j in joints)
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise InputError(path, f"duplicate joint name {name!r}")
        seen.add(name)
    parents = np.full(len(joints), -1, dtype=np.int64)
    for j in joints:
        for child in j.Children:
            parents[position[id(child)]] = position[id(j)]
    # float64 offsets, matched to bvhio's joints by file order of the OFFSET lines
    joint_offsets = [(j, v) for kind, j, v in offsets if kind == "joint"]
    if [j for j, _ in joint_offsets] != list(names):
        raise InputError(path, "HIERARCHY: OFFSET lines do not match the joints bvhio read")
    offset_array = np.stack([v for _, v in joint_offsets])
    end_sites = {names.index(j): v for kind, j, v in offsets if kind == "end" and j in names}
    channels: list[tuple[str, ...]] = []
    for name, j in zip(names, joints, strict=True):
        chans = tuple(str(c) for c in j.Channels)
        unknown = [c for c in chans if c not in CHANNEL_NAMES]
        if unknown:
            raise InputError(path, f"joint {name!r}: unknown channel name(s) {unknown} "
                             f"(known: {', '.join(CHANNEL_NAMES)})")
        if len(set(chans)) != len(chans):
            raise InputError(path, f"joint {name!r}: repeated channel in {list(chans)}")
        channels.append(chans)
    counts = np.array([len(c) for c in channels], dtype=np.int64)
    start = np.concatenate(([0], np.cumsum(counts)[:-1])).astype(np.int64)
    return BvhSkeleton(names=names, parents=parents, offsets=offset_array,
                       channels=tuple(channels), channel_start=start, end_sites=end_sites)


def _first_bad_line(lines: list[str], first_line: int, n_channels: int) -> str:
    """Describe the first malformed frame line (only called once loadtxt has failed)."""
    for k, line in enumerate(lines):
        tokens = line.split()
        if not tokens:
            continue
        if len(tokens) != n_channels:
            return (f"line {first_line + k}: expected {n_channels} values (from the CHANNELS "
                    f"lines), found {len(tokens)}")
        for col, token in enumerate(tokens, start=1):
            try:
                float(token)
            except ValueError:
                return f"line {first_line + k}: value {col} is not a number: {token[:20]!r}"
    return "MOTION data cannot be read as numbers"


def _tokenise_motion(path: str, lines: list[str], first_line: int, n_channels: int
                     ) -> FloatArray:
    """All frame lines as one (N, C) float64 array, by one ``numpy.loadtxt`` call.

    Frame lines whose values are separated by single spaces (no leading, trailing or
    doubled blanks, no tabs) are read with ``delimiter=" "``, about 25 % faster than
    splitting on any whitespace. loadtxt strips the blanks around a field and rejects an
    empty one, so when that call succeeds every field is one whitespace-free token and the
    array is the one the whitespace call gives; any other layout (or bad data) makes it
    fail, and the whitespace call reads the lines or reports the first bad one.
    ``lines`` are the frame lines (a list parses ~30 % faster than a StringIO);
    ``first_line`` is the file line number of the first of them (for messages).
    """
    if not any(line.strip() for line in lines):
        return np.zeros((0, n_channels))
    try:
        values = np.loadtxt(lines, dtype=np.float64, comments=None, ndmin=2, delimiter=" ")
    except ValueError:
        try:
            values = np.loadtxt(lines, dtype=np.float64, comments=None, ndmin=2)
        except ValueError as exc:
            raise InputError(path, _first_bad_line(lines, first_line, n_channels)) from exc
    if values.shape[1] != n_channels:
        raise InputError(path, f"expected {n_channels} values per frame (from the CHANNELS "
                         f"lines), found {values.shape[1]} on every frame line")
    return values


def parse_bvh(path: str | Path, data: bytes) -> BvhRecording:
    """Parse BVH bytes (already read from ``path``, which names the file in errors).

    bvhio re-reads ``path`` for the hierarchy, so ``data`` must be that file's content.

    Raises
    ------
    InputError
        Empty or binary file, malformed HIERARCHY, unknown channel names, duplicate joint
        names, missing or bad ``Frames:``/``Frame Time:``, zero frames, wrong count of values
        per frame, non-numeric or non-finite values, ``Frames:`` disagreeing with the data.
    """
    name = str(path)
    text = _decode(Path(path), data)
    motion = _MOTION_LINE.search(text)
    if motion is None:
        raise InputError(name, "no MOTION line (truncated file or not BVH)")
    header = text[: motion.start()]
    offsets = _scan_header(name, header)
    counts = _FRAMES_LINE.match(text, motion.end() + 1)
    if counts is None:
        raise InputError(name, "MOTION must be followed by 'Frames: N' and 'Frame Time: T'")
    motion_line = header.count("\n") + 1
    try:
        n_declared = int(counts.group(1))
        frame_time_s = float(counts.group(2))
    except ValueError as exc:
        raise InputError(name, f"line {motion_line + 1}: bad 'Frames:' or 'Frame Time:' "
                         f"value ({counts.group(1)!r}, {counts.group(2)!r})") from exc
    if not (math.isfinite(frame_time_s) and frame_time_s > 0):
        raise InputError(name, f"Frame Time must be a positive number, got {frame_time_s!r}")
    if n_declared <= 0:
        raise InputError(name, f"zero frames (Frames: {n_declared})")
    skeleton = _skeleton_from_bvhio(name, offsets)
    first_data_line = motion_line + 1 + counts.group(0).count("\n")
    # the frame lines, split from the whole text (a copy of the MOTION block costs more)
    lines = text.split("\n")[first_data_line - 1:] if counts.group(0).endswith("\n") else []
    values = _tokenise_motion(name, lines, first_data_line, skeleton.n_channels)
    if values.shape[0] != n_declared:
        kind = "truncated MOTION" if values.shape[0] < n_declared else "extra frame lines"
        raise InputError(name, f"Frames: {n_declared} but {values.shape[0]} frame lines "
                         f"({kind})")
    if not np.isfinite(values).all():
        bad = ~np.isfinite(values)
        row, col = (int(v[0]) for v in np.nonzero(bad))
        joint = int(np.searchsorted(skeleton.channel_start, col, side="right") - 1)
        channel = skeleton.channels[joint][col - int(skeleton.channel_start[joint])]
        frame_lines = [k for k, ln in enumerate(lines) if ln.strip()]
        line = first_data_line + frame_lines[row]
        raise InputError(name, f"frame {row} (line {line}): non-finite value "
                         f"{values[row, col]} in {skeleton.names[joint]}.{channel}")
    return BvhRecording(path=name, skeleton=skeleton, frame_time_s=frame_time_s, values=values)


def read_bvh(path: str | Path) -> BvhRecording:
    """Read a BVH file; see :func:`parse_bvh` for what is checked."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise InputError(str(p), f"cannot read file: {exc.strerror or exc}") from exc
    return parse_bvh(p, data)


def _required_joints(skeleton: BvhSkeleton, joints: Sequence[int]) -> list[int]:
    """The requested joints and all their ancestors, in file (topological) order."""
    needed: set[int] = set()
    for j in joints:
        k = int(j)
        while k >= 0 and k not in needed:
            needed.add(k)
            k = int(skeleton.parents[k])
    return sorted(needed)


def _turn_columns(r: FloatArray, axis: int, cos: FloatArray, sin: FloatArray) -> None:
    """In place ``R ← R @ R_axis(θ)`` for stacked matrices in (3, 3, N) layout.

    ``cos``, ``sin`` are cos θ and sin θ, shape (N,). Right-multiplying by an elementary
    rotation mixes only the two columns ⟂ the axis, so each channel costs four
    multiplications per frame instead of a full 3×3 product.
    """
    j, k = (axis + 1) % 3, (axis + 2) % 3
    col_j = r[:, j] * cos
    col_j += r[:, k] * sin
    r[:, k] *= cos
    r[:, k] -= r[:, j] * sin
    r[:, j] = col_j


def forward_kinematics(
    recording: BvhRecording,
    joints: Sequence[int] | None = None,
    frames: slice | None = None,
) -> tuple[FloatArray, FloatArray]:
    """World positions and rotations of joints over all frames at once.

    For each joint (parents first): ``R_local = Π R_axis(θ)`` over its rotation channels in
    file order (intrinsic), ``t_local`` = OFFSET with position channels replacing their
    components; ``R_world = R_parent_world @ R_local`` and
    ``p_world = p_parent_world + R_parent_world @ t_local``. Internally matrices are kept as
    (3, 3, N) so that each rotation channel is applied to the parent's world rotation as a
    column mix (:func:`_turn_columns`), vectorised over frames. Only the channels of the
    evaluated joints are touched; the cosines and sines of all their rotation channels come
    from one ``numpy.cos`` / ``numpy.sin`` call each (the trigonometry is most of the cost).

    Parameters
    ----------
    recording
        A parsed BVH file.
    joints
        Joint indices wanted (default: all). Only they and their ancestors are evaluated.
    frames
        A slice of frames (default: all).

    Returns
    -------
    positions, rotations
        Shapes (N, K, 3) in file units and (N, K, 3, 3), K = ``len(joints)``, in that order.
    """
    skeleton = recording.skeleton
    values = recording.values if frames is None else recording.values[frames]
    n = values.shape[0]
    wanted = list(range(len(skeleton.names))) if joints is None else [int(j) for j in joints]
    chain = _required_joints(skeleton, wanted)
    rotation_columns = [int(skeleton.channel_start[j]) + i for j in chain
                        for i, c in enumerate(skeleton.channels[j]) if c.endswith("rotation")]
    angles_rad = np.radians(np.ascontiguousarray(values[:, rotation_columns].T))  # (R, N)
    cos, sin = np.cos(angles_rad), np.sin(angles_rad)
    world_p: dict[int, FloatArray] = {}  # (3, N)
    world_r: dict[int, FloatArray] = {}  # (3, 3, N)
    identity = np.eye(3)[:, :, None]
    row = 0  # next row of cos / sin
    for j in chain:
        chans = skeleton.channels[j]
        start = int(skeleton.channel_start[j])
        # OFFSET components stay scalars (broadcast) unless a position channel replaces them
        t_local: list[Any] = [float(v) for v in skeleton.offsets[j]]
        for i, c in enumerate(chans):
            if c.endswith("position"):
                t_local[_AXIS[c[0]]] = values[:, start + i]
        parent = int(skeleton.parents[j])
        if parent < 0:
            p = np.empty((3, n))
            for axis, t in enumerate(t_local):
                p[axis] = t
            r = np.repeat(identity, n, axis=2)
        else:
            r_parent = world_r[parent]
            p = world_p[parent] + (r_parent[:, 0] * t_local[0] + r_parent[:, 1] * t_local[1]
                                   + r_parent[:, 2] * t_local[2])
            r = r_parent.copy()
        for c in chans:
            if c.endswith("rotation"):
                _turn_columns(r, _AXIS[c[0]], cos[row], sin[row])
                row += 1
        world_p[j], world_r[j] = p, r
    positions = np.stack([world_p[j].T for j in wanted], axis=1)
    rotations = np.stack([np.moveaxis(world_r[j], 2, 0) for j in wanted], axis=1)
    return positions, rotations


def end_site_positions(
    recording: BvhRecording, joint: int, positions: FloatArray, rotations: FloatArray
) -> FloatArray:
    """World position (file units) of ``joint``'s End Site from its world pose, (N, 3).

    ``positions`` (N, 3) and ``rotations`` (N, 3, 3) are the joint's world pose.
    """
    offset = recording.skeleton.end_sites[joint]
    return np.asarray(positions + np.einsum("nij,j->ni", rotations, offset), dtype=np.float64)


def _numbers(values: Sequence[float], precision: int) -> str:
    """Fixed-decimal text of numbers; ``+ 0.0`` writes −0.0 as 0."""
    return " ".join(f"{float(v) + 0.0:.{precision}f}" for v in values)


def _format_hierarchy(skeleton: BvhSkeleton, precision: int = 6) -> str:
    """The ``HIERARCHY`` section: tab-indented joint blocks, each joint's End Site first.

    OFFSETs (file units) are written with ``precision`` decimals; children follow in joint
    order.
    """
    lines = ["HIERARCHY"]

    def emit(j: int, depth: int) -> None:
        pad = "\t" * depth
        lines.append(f"{pad}{'ROOT' if j == 0 else 'JOINT'} {skeleton.names[j]}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}\tOFFSET {_numbers(skeleton.offsets[j].tolist(), precision)}")
        chans = skeleton.channels[j]
        lines.append(f"{pad}\tCHANNELS {len(chans)} {' '.join(chans)}".rstrip())
        if j in skeleton.end_sites:
            end = _numbers(np.asarray(skeleton.end_sites[j], dtype=np.float64).tolist(),
                           precision)
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{", f"{pad}\t\tOFFSET {end}",
                          f"{pad}\t}}"])
        for child in skeleton.children(j):
            emit(child, depth + 1)
        lines.append(f"{pad}}}")

    emit(0, 0)
    return "\n".join(lines) + "\n"


def _format_motion(values: FloatArray, frame_time_s: float, precision: int = 6,
                  frame_time_decimals: int = 8) -> str:
    """The ``MOTION`` section: frame count, frame time, one line of ``precision`` decimals a frame.

    Values are rounded to ``precision`` decimals (``numpy.round``) and −0.0 is written as 0.
    """
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2:
        raise ValueError(f"values must be (frames, channels), got shape {values.shape}")
    rounded = np.round(values, precision) + 0.0
    row = " ".join([f"%.{precision}f"] * values.shape[1])
    body = "\n".join(row % tuple(r) for r in rounded.tolist())
    return (f"MOTION\nFrames: {values.shape[0]}\n"
            f"Frame Time: {frame_time_s:.{frame_time_decimals}f}\n{body}\n")


def format_bvh(skeleton: BvhSkeleton, frame_time_s: float, values: FloatArray,
               precision: int = 6, frame_time_decimals: int = 8) -> str:
    """BVH text of a skeleton and its channel values (the inverse of :func:`parse_bvh`).

    Parameters
    ----------
    skeleton
        The hierarchy; OFFSETs and End Sites in file units.
    frame_time_s
        Seconds per frame (e.g. 1/120), written with ``frame_time_decimals`` decimals
        (8: ``0.00833333``, an error of at most 5e-9 s).
    values
        Channel values, shape (N, C) with C = ``skeleton.n_channels`` in the joints' channel
        order: positions in file units, rotations in degrees.
    precision
        Decimals of every OFFSET and channel value: a value read back differs from the one
        given by at most 0.5·10^-precision (nothing when it has no more decimals).
    frame_time_decimals
        Decimals of the frame time.

    Raises
    ------
    ValueError
        ``values`` is not (N, C).
    """
    c = skeleton.n_channels
    if np.ndim(values) != 2 or np.shape(values)[1] != c:
        raise ValueError(f"values must have {c} columns, got shape {np.shape(values)}")
    return (_format_hierarchy(skeleton, precision)
            + _format_motion(values, frame_time_s, precision, frame_time_decimals))


def write_bvh(path: str | Path, skeleton: BvhSkeleton, frame_time_s: float, values: FloatArray,
              precision: int = 6, frame_time_decimals: int = 8, *, fsync: bool = True) -> Path:
    """Write :func:`format_bvh`'s text atomically (:func:`pipeline.io.files.write_atomic`)."""
    return write_atomic(path, format_bvh(skeleton, frame_time_s, values, precision,
                                         frame_time_decimals), fsync=fsync)


def make_skeleton(joints: Sequence[tuple[str, int, Sequence[float], Sequence[str]]],
                  end_sites: Mapping[int, Sequence[float]] | None = None) -> BvhSkeleton:
    """A :class:`BvhSkeleton` from ``(name, parent, offset, channels)`` rows (parents first)."""
    channels = tuple(tuple(j[3]) for j in joints)
    counts = np.array([len(c) for c in channels], dtype=np.int64)
    return BvhSkeleton(
        names=tuple(j[0] for j in joints),
        parents=np.array([j[1] for j in joints], dtype=np.int64),
        offsets=np.array([j[2] for j in joints], dtype=np.float64).reshape(-1, 3),
        channels=channels,
        channel_start=np.concatenate(([0], np.cumsum(counts)[:-1])).astype(np.int64),
        end_sites={k: np.asarray(v, dtype=np.float64) for k, v in (end_sites or {}).items()})
