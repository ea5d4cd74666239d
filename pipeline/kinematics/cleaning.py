"""Data quality of the joint tracks of one recording: gaps, glitches, rest poses.

:func:`clean_tracks` marks the frames that cannot be analysed (docs/method.md §Data
quality) and fills them, so that nothing downstream sees NaN:

- *invalid* frames: flagged by the reader, a non-finite coordinate or rotation, or a
  coordinate beyond ``max_abs_position_m``;
- *jumps*: between consecutive valid frames, a joint of ``jump_keys`` moving faster than
  ``max_joint_speed_mps`` (displacement over the time between the two frames);
- *glitches*: a stretch of at most ``max_gap_frames`` frames with a jump on either side
  (a teleport out and back; or a jump on one side and a gap on the other), and a longer
  block, at most ``max_rest_pose_share`` of the frames, whose jump back undoes its jump out
  (a long glitch);
- a *rest pose*: the frames before the first jump (or after the last) of the recording's
  longest jump-free block, when they are at most ``max_rest_pose_share`` of the frames —
  another posture reached in one jump (a T pose in frame 0) — excluded from the span.

Invalid frames are filled by linear interpolation between valid neighbours (positions,
``numpy.interp``) and by slerp (rotations), holding the nearest valid value at the ends.
Numbers in, arrays out: nothing here reads files or configuration.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from pipeline.kinematics.signals import fill_gaps

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
BoolArray = NDArray[np.bool_]

#: Runs of frames named one by one in a note; more are summarised as "…".
NOTE_RUNS = 3
#: Passes of the glitch search (each removes the glitches the previous one exposed; real
#: glitches need 1–3, the bound keeps a hostile file's cost at a few passes over N).
MAX_GLITCH_PASSES = 32


@dataclass(frozen=True)
class CleanedTracks:
    """The tracks of one recording after :func:`clean_tracks` (docs/method.md §Data quality).

    Attributes
    ----------
    tracks
        The same keys as given, each (N, 3) m, invalid frames filled (linear interpolation
        between valid neighbours, the nearest valid value held at the ends).
    rotation
        (N, 3, 3), invalid frames filled by slerp between valid neighbours (held at the
        ends), or None when no rotation was given.
    span
        First and last analysed frame (inclusive), after leading and trailing rest-pose
        frames are excluded.
    interpolated
        (N,) bool: frames whose values were filled.
    n_leading, n_trailing
        Frames excluded as a rest pose before and after the span.
    long_gaps
        (first, last) frame of every run inside the span that makes the trial suspect:
        invalid runs longer than ``max_gap_frames`` (filled) and jump-bounded blocks that
        are neither a glitch nor a rest pose (left as recorded).
    notes
        One line per finding, for the trial's notes.
    """

    tracks: dict[str, FloatArray]
    rotation: FloatArray | None
    span: tuple[int, int]
    interpolated: BoolArray
    n_leading: int
    n_trailing: int
    long_gaps: tuple[tuple[int, int], ...]
    notes: tuple[str, ...]


@dataclass(frozen=True)
class _Blocks:
    """Jump-free blocks of the valid frames: block k runs from ``first[k]`` to ``last[k]``.

    ``speed[k]`` is the jump speed (m/s) between block k and block k + 1.
    """

    first: IntArray
    last: IntArray
    speed: FloatArray

    @property
    def extent(self) -> IntArray:
        """Frames from each block's first to its last frame (invalid ones inside included)."""
        return np.asarray(self.last - self.first + 1, dtype=np.intp)


def _segments(points: FloatArray, ok: BoolArray, frame_time_s: float, max_speed: float
              ) -> tuple[_Blocks, BoolArray]:
    """Split the valid frames at jumps and at invalid runs: ``points`` (N, K, 3), ``ok`` (N,).

    The speed between consecutive valid frames i < j is the largest |p_j − p_i| over the K
    points divided by (j − i) × ``frame_time_s``; above ``max_speed`` it is a jump. Returns
    the segments (``speed[k]`` between segment k and k + 1) and which boundaries are jumps.
    """
    idx = np.flatnonzero(ok)
    if idx.size < 2:
        return _Blocks(idx[:1].copy(), idx[:1].copy(), np.empty(0)), np.zeros(0, dtype=bool)
    step = np.linalg.norm(np.diff(points[idx], axis=0), axis=2).max(axis=1)
    speed = step / (np.diff(idx) * frame_time_s)
    jump = speed > max_speed
    cut = np.flatnonzero(jump | (np.diff(idx) > 1))
    first = idx[np.concatenate([[0], cut + 1])]
    last = idx[np.concatenate([cut, [idx.size - 1]])]
    return _Blocks(first, last, speed[cut]), jump[cut]


def _blocks(points: FloatArray, ok: BoolArray, frame_time_s: float, max_speed: float,
            segments: tuple[_Blocks, BoolArray] | None = None) -> _Blocks:
    """Split the valid frames at jumps only (invalid runs stay inside a block).

    ``segments`` is :func:`_segments` of the same arguments when the caller has it.
    """
    seg, jump = _segments(points, ok, frame_time_s, max_speed) if segments is None \
        else segments
    cut = np.flatnonzero(jump)
    return _Blocks(seg.first[np.concatenate([[0], cut + 1])],
                   seg.last[np.concatenate([cut, [seg.first.size - 1]])], seg.speed[cut])


def _glitches(points: FloatArray, ok: BoolArray, frame_time_s: float, max_speed: float,
              max_frames: int) -> tuple[BoolArray, tuple[_Blocks, BoolArray] | None]:
    """Frames of short glitches (teleports): (N,) bool, repeated until none is left.

    At most :data:`MAX_GLITCH_PASSES` passes.

    A segment (valid frames between jumps and invalid runs) spanning at most ``max_frames``
    frames, neither the first nor the last, is a glitch when it has a jump on either side,
    or a jump on one side and an invalid run on the other and the valid frames around it
    are no jump apart. Also returns :func:`_segments` of ``ok`` without the glitch frames
    (None when the passes ran out before it was computed), so that it is not redone.
    """
    n = ok.size
    found = np.zeros(n, dtype=bool)
    for _ in range(MAX_GLITCH_PASSES):
        seg, jump = _segments(points, ok & ~found, frame_time_s, max_speed)
        k = np.arange(1, seg.first.size - 1)
        k = k[seg.extent[k] <= max_frames]
        if k.size == 0:
            return found, (seg, jump)
        before, after = seg.last[k - 1], seg.first[k + 1]
        span = np.linalg.norm(points[after] - points[before], axis=2).max(axis=1)
        bridged = span <= max_speed * frame_time_s * (after - before)
        both, either = jump[k - 1] & jump[k], jump[k - 1] | jump[k]
        hit = k[both | (either & bridged)]
        if hit.size == 0:
            return found, (seg, jump)
        found |= _mark(n, seg.first[hit], seg.last[hit])
    return found, None


def _mark(n: int, first: IntArray, last: IntArray) -> BoolArray:
    """(n,) bool, True on the frames ``first[k]..last[k]`` (inclusive) of every k."""
    edges = np.zeros(n + 1, dtype=np.int64)
    np.add.at(edges, first, 1)
    np.add.at(edges, last + 1, -1)
    return np.asarray(np.cumsum(edges[:n]) > 0)


def _runs(mask: BoolArray) -> tuple[IntArray, IntArray]:
    """First and last frame (inclusive) of every run of True in ``mask``."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1


def _frames(first: IntArray, last: IntArray) -> str:
    """``120-122, 300, …`` for the runs of frames given."""
    parts = [f"{a}" if a == b else f"{a}-{b}" for a, b in zip(first[:NOTE_RUNS].tolist(),
                                                            last[:NOTE_RUNS].tolist(),
                                                            strict=True)]
    return ", ".join(parts) + (", …" if first.size > NOTE_RUNS else "")


def _frame_range(a: int, b: int, verb: tuple[str, str] | None = None) -> str:
    """``frame 0`` or ``frames 3-9``, followed by ``verb`` (singular, plural) if given."""
    if verb is None:
        return f"frame {a}" if a == b else f"frames {a}-{b}"
    return f"frame {a} {verb[0]}" if a == b else f"frames {a}-{b} {verb[1]}"


def _excursions(points: FloatArray, blocks: _Blocks, frame_time_s: float, max_speed: float,
                max_frames: float) -> tuple[IntArray, IntArray]:
    """Interior blocks that are a long glitch: jumped into and back out of, the jumps undone.

    Block k (neither the first, the last nor the longest block) is a long glitch when it
    spans at most ``max_frames`` frames and the jump back out of it undoes the jump into it:
    |d_in + d_out| ≤ ``max_speed`` × (time across the two jumps) for every point, d the
    displacement across a jump.
    """
    first, last = blocks.first, blocks.last
    k = np.arange(1, first.size - 1)
    if k.size == 0:
        return k, k
    d_in = points[first[k]] - points[last[k - 1]]
    d_out = points[first[k + 1]] - points[last[k]]
    residual = np.linalg.norm(d_in + d_out, axis=2).max(axis=1)
    budget = max_speed * frame_time_s * ((first[k] - last[k - 1]) + (first[k + 1] - last[k]))
    extent = blocks.extent
    glitch = ((residual <= budget) & (extent[k] <= max_frames)
              & (k != int(np.argmax(extent))))
    return first[k[glitch]], last[k[glitch]]


def _check_arguments(frame_time_s: float, max_gap_frames: int, max_joint_speed_mps: float,
                     max_abs_position_m: float, max_rest_pose_share: float) -> None:
    """Refuse numbers outside their meaning (the config's ranges are narrower)."""
    positive = {"frame_time_s": frame_time_s, "max_joint_speed_mps": max_joint_speed_mps,
                "max_abs_position_m": max_abs_position_m}
    for name, value in positive.items():
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    if int(max_gap_frames) != max_gap_frames or max_gap_frames < 0:
        raise ValueError(f"max_gap_frames must be a whole number >= 0, got {max_gap_frames!r}")
    if not 0.0 <= max_rest_pose_share <= 1.0:
        raise ValueError(f"max_rest_pose_share must be in [0, 1], got {max_rest_pose_share!r}")


def _fill_rotation(rotation: FloatArray, bad: BoolArray) -> FloatArray:
    """Slerp every invalid frame between its valid neighbours; hold the nearest at the ends.

    R(τ) = R_a · exp(τ log(R_aᵀ R_b)), τ = (i − a) / (b − a), a < i < b the valid neighbours
    of frame i (the shorter arc, as :class:`scipy.spatial.transform.Slerp`).
    """
    out = rotation.copy()
    ok_idx = np.flatnonzero(~bad)
    bad_idx = np.flatnonzero(bad)
    if bad_idx.size == 0:
        return out
    pos = np.searchsorted(ok_idx, bad_idx)
    before = bad_idx < ok_idx[0]
    after = bad_idx > ok_idx[-1]
    out[bad_idx[before]] = rotation[ok_idx[0]]
    out[bad_idx[after]] = rotation[ok_idx[-1]]
    inner = ~(before | after)
    if inner.any():
        i = bad_idx[inner]
        a, b = ok_idx[pos[inner] - 1], ok_idx[pos[inner]]
        tau = (i - a) / (b - a)
        r_a = Rotation.from_matrix(rotation[a])
        rel = r_a.inv() * Rotation.from_matrix(rotation[b])
        out[i] = (r_a * Rotation.from_rotvec(tau[:, None] * rel.as_rotvec())).as_matrix()
    return out


def clean_tracks(tracks: Mapping[str, ArrayLike], *, frame_time_s: float,
                 valid: ArrayLike | None = None, rotation: ArrayLike | None = None,
                 max_gap_frames: int, max_joint_speed_mps: float, max_abs_position_m: float,
                 max_rest_pose_share: float, jump_keys: Sequence[str] | None = None
                 ) -> CleanedTracks:
    """Find invalid frames, glitches and rest poses of one recording; fill and exclude them.

    The rules, in order (docs/method.md §Data quality):

    1. A frame is invalid where ``valid`` is False, any coordinate of any track is
       non-finite or beyond ±``max_abs_position_m``, or ``rotation`` is non-finite.
    2. Between consecutive valid frames i < j, a *jump* is a point of ``jump_keys`` moving
       faster than ``max_joint_speed_mps`` (|p_j − p_i| / ((j − i) Δt)); the jumps split
       the valid frames into jump-free blocks.
    3. A stretch of valid frames spanning at most ``max_gap_frames`` frames, neither at the
       start nor at the end, is a glitch (teleport), invalid, when it has a jump on either
       side, or a jump on one side and invalid frames on the other while the valid frames
       around it are no jump apart; repeated until no glitch is left.
    4. Of the remaining blocks, one with a jump on either side spanning at most
       ``max_rest_pose_share`` × N frames, not the longest block, whose jump back undoes its
       jump out (the displacements across the two jumps cancel to within what the joints
       may move in that time) is a long glitch: invalid.
    5. The longest remaining block is the recording. The longest run of blocks before it
       ending at most ``max_rest_pose_share`` × N frames into the recording, and likewise
       after it, is another posture reached in one jump (rest / T pose): excluded from
       ``span``. Any other block inside the span is reported in ``long_gaps``, as recorded.
    6. Invalid frames are filled: positions by linear interpolation between the valid
       neighbours (the nearest valid value held before the first and after the last),
       the rotation by slerp. Invalid runs inside the span longer than ``max_gap_frames``
       are listed in ``long_gaps``.

    Parameters
    ----------
    tracks
        Points per frame, (N, 3) m each (e.g. ``{"S": …, "E": …, "W": …}``).
    frame_time_s
        Sampling interval Δt (s).
    valid
        (N,) bool from the reader (False: the source values are absurd), or None.
    rotation
        (N, 3, 3) rotation per frame (the hand orientation O), or None.
    max_gap_frames
        Longest invalid run that is a gap (interpolated without making the trial suspect),
        and longest glitch bounded by jumps (``[ingest] max_gap_frames``).
    max_joint_speed_mps
        Above this frame-to-frame speed a point jumps (``[ingest] max_joint_speed_mps``).
    max_abs_position_m
        Coordinates beyond ± this are invalid (``[ingest] max_abs_position_m``).
    max_rest_pose_share
        Largest share of the frames excluded as a rest pose at either end, and of a long
        glitch (``[ingest] max_rest_pose_share``).
    jump_keys
        The tracks whose speed makes a jump (default: all).

    Raises
    ------
    ValueError
        Tracks of different or wrong shapes, an unknown jump key, numbers out of range, or
        no valid frame at all (``"no valid frames"``).
    """
    _check_arguments(frame_time_s, max_gap_frames, max_joint_speed_mps, max_abs_position_m,
                     max_rest_pose_share)
    names = list(tracks)
    if not names:
        raise ValueError("no tracks given")
    arrays = {k: np.array(tracks[k], dtype=np.float64) for k in names}
    n = arrays[names[0]].shape[0] if arrays[names[0]].ndim else 0
    for key, arr in arrays.items():
        if arr.shape != (n, 3):
            raise ValueError(f"track {key!r}: shape {arr.shape}, expected ({n}, 3)")
    keys = names if jump_keys is None else list(jump_keys)
    unknown = [k for k in keys if k not in arrays]
    if unknown or not keys:
        raise ValueError(f"jump_keys {unknown or keys!r} not among the tracks {names!r}")
    points = np.stack([arrays[k] for k in names], axis=1)  # (N, T, 3)

    bad: BoolArray = np.asarray(~np.isfinite(points).all(axis=(1, 2))
                                | (np.abs(points) > max_abs_position_m).any(axis=(1, 2)))
    if valid is not None:
        flags = np.asarray(valid, dtype=bool)
        if flags.shape != (n,):
            raise ValueError(f"valid: shape {flags.shape}, expected ({n},)")
        bad |= ~flags
    rot: FloatArray | None = None
    if rotation is not None:
        rot = np.array(rotation, dtype=np.float64)
        if rot.shape != (n, 3, 3):
            raise ValueError(f"rotation: shape {rot.shape}, expected ({n}, 3, 3)")
        bad |= ~np.isfinite(rot).all(axis=(1, 2))
    if n == 0 or bad.all():
        raise ValueError("no valid frames" + (" (zero frames)" if n == 0 else ""))
    absurd = bad.copy()

    jumping = points[:, [names.index(k) for k in keys]]
    jumping = np.where(bad[:, None, None], 0.0, jumping)  # invalid frames never compared

    def blocks_of(ok: BoolArray, segments: tuple[_Blocks, BoolArray] | None = None
                  ) -> _Blocks:
        return _blocks(jumping, ok, frame_time_s, max_joint_speed_mps, segments)

    notes: list[str] = []
    # 3. teleports: short stretches jumped into and out of
    teleport, segments = _glitches(jumping, ~bad, frame_time_s, max_joint_speed_mps,
                                   max_gap_frames)
    bad |= teleport
    if segments is not None and segments[0].first.size == 1 and not bad.any():
        # every frame valid and no jump: no glitch, rest pose or gap; nothing to fill
        return CleanedTracks(tracks=arrays, rotation=rot, span=(0, n - 1), interpolated=bad,
                             n_leading=0, n_trailing=0, long_gaps=(), notes=())
    # 4. long glitches: longer blocks jumped into and back out of
    b = blocks_of(~bad, segments)  # the glitch search's last split is that of ~bad
    g_first, g_last = _excursions(jumping, b, frame_time_s, max_joint_speed_mps,
                                  max_rest_pose_share * n)
    long_glitch = _mark(n, g_first, g_last) & ~bad
    # 5. rest poses at either end of the longest block; other blocks reported
    if long_glitch.any():
        bad |= long_glitch
        b = blocks_of(~bad)
    extent = b.extent
    main = int(np.argmax(extent))
    share = max_rest_pose_share * n
    start, stop = 0, n - 1
    lead = np.flatnonzero(b.first[1:main + 1] <= share)
    if lead.size:
        start = int(b.first[lead[-1] + 1])
        notes.append(f"{_frame_range(0, start - 1, ('is', 'are'))} another posture (rest/T "
                     f"pose) reached in one jump of {b.speed[lead[-1]]:.3g} m/s: excluded")
    tail = np.flatnonzero(n - 1 - b.last[main:-1] <= share)
    if tail.size:
        stop = int(b.last[main + tail[0]])
        notes.append(f"{_frame_range(stop + 1, n - 1, ('is', 'are'))} another posture "
                     f"(rest/T pose) reached in one jump of {b.speed[main + tail[0]]:.3g} "
                     "m/s: excluded")
    in_span = np.flatnonzero((b.first >= start) & (b.last <= stop))
    odd = in_span[in_span != main]
    gaps: list[tuple[int, int]] = [(int(f), int(la)) for f, la in
                                   zip(b.first[odd], b.last[odd], strict=True)]
    if 0 < odd.size <= NOTE_RUNS:
        for k in odd.tolist():
            jump = b.speed[k - 1] if k > main else b.speed[k]
            verb = ("is", "are")
            notes.append(f"{_frame_range(int(b.first[k]), int(b.last[k]), verb)} cut off by "
                         f"a jump of {jump:.3g} m/s that is neither a glitch nor a rest pose: "
                         "left as recorded, trial suspect")
    elif odd.size:
        notes.append(f"{odd.size} blocks of frames ({_frames(b.first[odd], b.last[odd])}) "
                     "are cut off by jumps that are neither a glitch nor a rest pose: left as "
                     "recorded, trial suspect")

    # 6. fill
    out = {}
    any_bad = bool(bad.any())
    for key, arr in arrays.items():
        if not any_bad:  # nothing to fill: the copy made above
            out[key] = arr
            continue
        holed = np.where(bad[:, None], np.nan, arr)
        out[key] = np.stack([fill_gaps(holed[:, c]) for c in range(3)], axis=1)
    if rot is not None:
        rot = _fill_rotation(rot, bad)

    for mask, what in ((absurd, "invalid frames (flagged, non-finite or beyond "
                                f"±{max_abs_position_m:g} m)"),
                       (teleport, f"glitch frames (a jump faster than {max_joint_speed_mps:g} "
                                  "m/s out and back)"),
                       (long_glitch, "long-glitch frames (jumped into and back out of)")):
        if mask.any():
            f, la = _runs(mask)
            notes.append(f"{int(mask.sum())} {what} interpolated (frames {_frames(f, la)})")
    f, la = _runs(bad[start:stop + 1])
    long = (la - f + 1) > max_gap_frames
    f, la = f[long] + start, la[long] + start
    gaps.extend(zip(f.tolist(), la.tolist(), strict=True))
    if f.size == 1:
        notes.append(f"{_frame_range(int(f[0]), int(la[0]))}: {int(la[0] - f[0]) + 1} invalid "
                     f"frames in a row, more than max_gap_frames {max_gap_frames}: filled, "
                     "trial suspect")
    elif f.size:
        notes.append(f"{f.size} runs of invalid frames longer than max_gap_frames "
                     f"{max_gap_frames} (frames {_frames(f, la)}): filled, trial suspect")
    return CleanedTracks(
        tracks=out, rotation=rot, span=(start, stop), interpolated=bad, n_leading=start,
        n_trailing=n - 1 - stop, long_gaps=tuple(sorted(gaps)), notes=tuple(notes))
