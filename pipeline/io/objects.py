"""The object's pose recording (manifest ``object_path``) → its position per frame.

:func:`read_object_positions` reads one of three formats, told apart by the file name:

- ``*.bvh``: the position of the file's root joint (forward kinematics of the root,
  :mod:`pipeline.io.bvh`), times ``unit_scale_m`` (the arm recording's metres per file unit),
  one sample per BVH frame at the BVH's own frame time;
- ``*.csv``: a header naming the columns ``x``, ``y``, ``z`` (metres) and optionally ``t_s``
  (seconds from the arm recording's first frame), in any order; other columns, such as the
  quaternion ``q0 … q3`` of a Motive rigid-body export (``baton_pose_saved.csv``), are
  ignored. An empty cell (Motive's lost tracking) or a non-finite value is NaN;
- any other path is a Motive rigid-body prefix: ``dir/baton`` reads ``dir/baton_pose_saved.csv``.

The samples are aligned with the arm recording's N frames at t_k = k · frame time:

- with ``t_s`` (strictly increasing), and for a BVH whose frame time differs from the
  recording's, each coordinate is interpolated linearly at t_k (``numpy.interp``); frames
  before the first or after the last sample are NaN, and so is a frame between a NaN sample
  and its neighbour (a gap stays a gap);
- otherwise row k is frame k: a recording with fewer rows is padded with NaN, one with more
  is cut, each with a note.

Positions stay in the file's axes, which must be the arm recording's (docs/method.md
§Movements of a recording). Reading is bounded like the other readers: the file size
(:data:`pipeline.io.bvh.MAX_FILE_BYTES`) before reading, the header and row lengths before
splitting, at most :data:`pipeline.io.bvh.MAX_FRAMES` rows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pipeline.errors import InputError
from pipeline.io.bvh import (
    MAX_FRAMES,
    MAX_HEADER_LINE_CHARS,
    check_file_size,
    check_line_lengths,
    forward_kinematics,
    read_bvh,
    sanitise,
)

FloatArray = NDArray[np.float64]

POSE_SUFFIX = "_pose_saved.csv"
#: columns of a CSV object recording: positions (m) and the optional time (s)
POSITION_COLUMNS = ("x", "y", "z")
TIME_COLUMN = "t_s"
#: two frame times closer than this (relative) are the same sampling
FRAME_TIME_RTOL = 1e-6


def object_file(path: str | Path) -> Path:
    """The file an object path names: itself (``*.bvh``, ``*.csv``) or ``<path>_pose_saved.csv``."""
    p = Path(path)
    if p.suffix.lower() in (".bvh", ".csv") or not p.name:
        return p
    return p.with_name(p.name + POSE_SUFFIX)


def _read_text(path: Path) -> str:
    """The file's text (size bounded first, UTF-8 with an optional byte order mark, LF)."""
    name = str(path)
    check_file_size(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(name, f"cannot read object recording: {exc.strerror or exc}") from exc
    check_file_size(path, len(data))
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(name, f"not UTF-8 text (byte {exc.start})") from exc
    if not text or text.isspace():
        raise InputError(name, "empty file")
    return text.replace("\r\n", "\n").replace("\r", "\n") if "\r" in text else text


def _header(name: str, text: str) -> tuple[list[str], int]:
    """The column names of the header line and where the data starts."""
    newline = text.find("\n")
    end = len(text) if newline < 0 else newline
    if end > MAX_HEADER_LINE_CHARS:
        raise InputError(name, f"line 1: header of {end} characters (at most "
                         f"{MAX_HEADER_LINE_CHARS})")
    columns = [c.strip() for c in text[:end].split(",")]
    missing = [c for c in POSITION_COLUMNS if c not in columns]
    repeated = sorted({c for c in columns if columns.count(c) > 1})
    if missing or repeated:
        problem = (f"no column {', '.join(missing)}" if missing else
                   f"repeated column {', '.join(repeated)}")
        raise InputError(name, f"line 1: {problem}: an object recording has the columns x, y, "
                         f"z (m) and optionally t_s (s); got {sanitise(text[:end].strip())}")
    return columns, end + 1


def _values(name: str, lines: list[str], numbers: list[int], n_columns: int) -> FloatArray:
    """The (rows, columns) floats of the data lines (file line ``numbers``); empty cell = NaN."""
    rows = [line.split(",") for line in lines]
    for number, row in zip(numbers, rows, strict=True):
        if len(row) != n_columns:
            raise InputError(name, f"line {number}: expected {n_columns} values, "
                             f"found {len(row)}")
    cells = np.char.strip(np.array(rows, dtype=str).reshape(len(rows), n_columns))
    cells = np.where(cells == "", "nan", cells)
    try:
        values = cells.astype(np.float64)
    except ValueError:
        for number, row in zip(numbers, cells, strict=True):
            for j, cell in enumerate(row):
                try:
                    float(cell)
                except ValueError:
                    raise InputError(name, f"line {number}: column {j + 1} is not a number: "
                                     f"{sanitise(str(cell), 20)}") from None
        raise
    values[~np.isfinite(values)] = np.nan
    return values


def _read_csv(path: Path) -> tuple[FloatArray, FloatArray | None]:
    """Positions (rows, 3) in the file's unit and the times (rows,) or None."""
    name = str(path)
    text = _read_text(path)
    columns, start = _header(name, text)
    check_line_lengths(name, text, start, 2, len(columns))
    if text.count("\n", start) > 2 * MAX_FRAMES + 100:
        raise InputError(name, f"more than the {MAX_FRAMES} rows read from one file")
    numbered = [(k, line) for k, line in enumerate(text[start:].split("\n"), start=2)
                if line.strip()]
    if not numbered:
        raise InputError(name, "no data rows")
    if len(numbered) > MAX_FRAMES:
        raise InputError(name, f"{len(numbered)} rows, more than the {MAX_FRAMES} read from "
                         "one file")
    numbers = [k for k, _ in numbered]
    values = _values(name, [line for _, line in numbered], numbers, len(columns))
    xyz = values[:, [columns.index(c) for c in POSITION_COLUMNS]]
    if TIME_COLUMN not in columns:
        return xyz, None
    t = values[:, columns.index(TIME_COLUMN)]
    if not np.isfinite(t).all():
        bad = numbers[int(np.flatnonzero(~np.isfinite(t))[0])]
        raise InputError(name, f"line {bad}: t_s is empty or not finite")
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        raise InputError(name, f"line {numbers[int(back[0]) + 1]}: t_s must increase from row "
                         "to row")
    return xyz, t


def _resampled(xyz: FloatArray, t: FloatArray, frame_times: FloatArray) -> FloatArray:
    """Each coordinate interpolated at ``frame_times``; NaN outside ``t`` and beside a NaN."""
    return np.stack([np.interp(frame_times, t, xyz[:, j], left=np.nan, right=np.nan)
                     for j in range(3)], axis=1)


def _by_frame(name: str, xyz: FloatArray, n_frames: int) -> tuple[FloatArray, list[str]]:
    """Row k = frame k: NaN padded or cut to ``n_frames``, with a note when it is."""
    rows = xyz.shape[0]
    if rows == n_frames:
        return xyz, []
    if rows > n_frames:
        return xyz[:n_frames], [f"object recording {name}: {rows} samples for {n_frames} "
                                f"frames: the last {rows - n_frames} left out"]
    padded = np.full((n_frames, 3), np.nan)
    padded[:rows] = xyz
    return padded, [f"object recording {name}: {rows} samples for {n_frames} frames: the "
                    f"last {n_frames - rows} frames have no object position"]


def read_object_positions(path: str | Path, n_frames: int, frame_time_s: float,
                          unit_scale_m: float) -> tuple[FloatArray, tuple[str, ...]]:
    """The object's position at each frame of an arm recording (module docstring).

    Parameters
    ----------
    path
        A ``*.bvh`` or ``*.csv`` object recording, or a Motive rigid-body prefix.
    n_frames, frame_time_s
        The arm recording's frame count and sampling interval (s).
    unit_scale_m
        Metres per file unit of a BVH object recording (a CSV is in metres).

    Returns
    -------
    positions, notes
        Shape (n_frames, 3), metres, NaN where the object is missing; notes on padding,
        cutting or resampling.

    Raises
    ------
    InputError
        Naming the file: missing, unreadable, too large, not UTF-8, a header without x, y,
        z, a row with another number of values or a cell that is not a number, a t_s that
        is not finite or does not increase.
    """
    file = object_file(path)
    name = str(file)
    frame_times = np.arange(n_frames, dtype=np.float64) * frame_time_s
    if file.suffix.lower() == ".bvh":
        rec = read_bvh(file)
        with np.errstate(invalid="ignore", over="ignore"):
            positions, _ = forward_kinematics(rec, joints=[0])
        xyz = positions[:, 0] * unit_scale_m
        if abs(rec.frame_time_s - frame_time_s) <= FRAME_TIME_RTOL * frame_time_s:
            out, notes = _by_frame(name, xyz, n_frames)
            return out, tuple(notes)
        bvh_times = np.arange(rec.n_frames, dtype=np.float64) * rec.frame_time_s
        return _resampled(xyz, bvh_times, frame_times), (
            f"object recording {name}: frame time {rec.frame_time_s:g} s resampled to "
            f"the recording's {frame_time_s:g} s",)
    if not file.is_file():
        raise InputError(name, "object recording not found")
    xyz, t = _read_csv(file)
    if t is None:
        out, notes = _by_frame(name, xyz, n_frames)
        return out, tuple(notes)
    return _resampled(xyz, t, frame_times), ()
