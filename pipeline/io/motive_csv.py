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

Occlusion gaps (docs/method.md §Data quality): Motive writes a frame it could not solve as
empty cells (``,,,,,,``). An empty or blank cell is read as NaN and an empty or blank row
between rows as a frame of NaN (blank lines at the end of a file are no frames); a bone
file up to 10 % shorter than the longest of the recording is padded at the end with NaN
rows. Nothing is interpolated here (:mod:`pipeline.kinematics.cleaning` does that); text
that is not a number is still an error naming the file, line and column.

Tokenising: a bone file of at least :data:`pipeline.io.bvh.POLARS_MIN_BYTES` whose rows are
numbers, commas and line ends only is read by one polars call (:func:`_polars_rows`, ~2.5x
faster than numpy.loadtxt on the KTH sample), every other one — and every error — by
numpy.loadtxt; the values and missing cells are the same (docs/method.md §Tokenising).
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pipeline.errors import InputError
from pipeline.io import bvh
from pipeline.io.bvh import MAX_FRAMES, check_file_size, check_line_lengths, sanitise

FloatArray = NDArray[np.float64]

HEADER = ("x", "y", "z", "q0", "q1", "q2", "q3")
SUFFIX = "_pose_saved.csv"
#: the bones a right arm's reading needs (S, E, W, the left shoulder, head and hip)
ARM_BONES = ("RUArm", "RFArm", "RHand", "LUArm", "head", "hip")
#: every bone a recording's reading may open (either arm, the other wrist): hashed together
#: as the recording's content and confined to the dataset root
RECORDING_BONES = (*ARM_BONES, "LFArm", "LHand")
HAND_AXIS_LOCAL = np.array([-1.0, 0.0, 0.0])  # wrist -> fingertip in the RHand bone frame
UNIT_QUATERNION_TOLERANCE = 1e-3
#: Largest |x|, |y|, |z| of a bone position accepted, in the file's unit (metres in
#: Motive's export: 10 km, far beyond any capture volume, also in mm, 10 m).
MAX_ABS_POSITION = 1e4
#: Largest share of the frames a bone file may lack against the longest bone file of the
#: recording (it is padded with missing frames at the end); a shorter file is refused.
MAX_SHORT_SHARE = 0.1
#: A line with an empty or blank cell (or no cell at all).
_MISSING_CELL = re.compile(r"^\s*(?:,|$)|,\s*(?:,|$)", re.MULTILINE)
#: The bytes of data rows polars may read (:func:`_polars_rows`).
_POLARS_BYTES = b"0123456789.-+eE,\n"


@dataclass(frozen=True)
class MotiveBones:
    """Poses of the bones of one person: position (N, 3) m and quaternion w, x, y, z (N, 4).

    Missing values (empty cells, empty rows, rows padded to the longest bone file) are NaN;
    ``missing_rows`` counts the frames of each bone with a missing value and ``notes`` says
    what was read as missing or padded.
    """

    prefix: str
    positions: dict[str, FloatArray]
    quaternions_wxyz: dict[str, FloatArray]
    sha256: str
    missing_rows: dict[str, int] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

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


def _read_bone(path: Path) -> tuple[FloatArray, bytes]:
    """The (N, 7) values of one bone file, NaN where a cell or row is missing, and its bytes.

    The size is checked before the file is read (:func:`pipeline.io.bvh.check_file_size`), a
    UTF-8 byte order mark is dropped, and every row is bounded in length before it is
    tokenised (:func:`pipeline.io.bvh.check_line_lengths`). An empty or blank cell is NaN, an
    empty or blank row between rows a frame of NaN; blank lines at the end are no frames. A
    position beyond :data:`MAX_ABS_POSITION`, a written non-finite value (``nan``, ``inf``)
    or text that is not a number is refused with its line and column.
    """
    name = str(path)
    check_file_size(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError as exc:
        raise InputError(name, "bone file missing") from exc
    except OSError as exc:
        raise InputError(name, f"cannot read file: {exc.strerror or exc}") from exc
    check_file_size(path, len(data))  # it may have grown since the stat
    try:
        text = data.decode("utf-8-sig")  # drops a leading byte order mark
    except UnicodeDecodeError as exc:
        raise InputError(name, f"not UTF-8 text (byte {exc.start})") from exc
    if not text or text.isspace():
        raise InputError(name, "empty file")
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    check_line_lengths(name, text, 0, 1, len(HEADER))  # the header line is shorter
    n_lines = text.count("\n")
    if n_lines > 2 * MAX_FRAMES + 100:  # bounds the list of lines below
        raise InputError(name, f"{n_lines} lines, more than the {MAX_FRAMES} frames read "
                         "from one file take")
    first, _, body = text.rstrip().partition("\n")  # blank lines at the end are no frames
    lines = body.split("\n") if body else []
    if tuple(t.strip() for t in first.split(",")) != HEADER:
        raise InputError(name, f"line 1: expected header {','.join(HEADER)}, "
                         f"got {sanitise(first.strip())}")
    if not lines:
        raise InputError(name, "zero frames")
    if len(lines) > MAX_FRAMES:
        raise InputError(name, f"{len(lines)} frames, more than the {MAX_FRAMES} read from one "
                         "file")
    read = _polars_rows(body, lines) if len(body) >= bvh.POLARS_MIN_BYTES else None
    if read is not None:
        values, missing = read
    else:
        missing = _mark_missing(body, lines)
        try:
            values = np.loadtxt(lines, delimiter=",", dtype=np.float64, ndmin=2,
                                comments=None)
        except ValueError as exc:
            raise InputError(name, f"bad data: {_first_bad_row(lines)}") from exc
    if values.shape != (len(lines), len(HEADER)):
        raise InputError(name, f"expected {len(HEADER)} values per row, "
                         f"found {values.shape[1]}")
    if missing.all(axis=1).all():
        raise InputError(name, f"no values: all {len(lines)} rows are empty")
    bad = np.flatnonzero((~np.isfinite(values) & ~missing).any(axis=1))
    if bad.size:
        row = int(bad[0])
        col = int(np.flatnonzero(~np.isfinite(values[row]) & ~missing[row])[0])
        raise InputError(name, f"line {row + 2}: non-finite {HEADER[col]} = "
                         f"{values[row, col]} (lost tracking?)")
    with np.errstate(invalid="ignore"):
        far = np.abs(values[:, :3]) > MAX_ABS_POSITION  # NaN: False
        bad = np.flatnonzero(far.any(axis=1))
        if bad.size:
            row = int(bad[0])
            col = int(np.flatnonzero(far[row])[0])
            raise InputError(name, f"line {row + 2}: {HEADER[col]} = {values[row, col]:g}, "
                             f"beyond ±{MAX_ABS_POSITION:g} (metres in Motive's export): not a "
                             "tracked position")
        norms = np.linalg.norm(values[:, 3:], axis=1)
        off = np.flatnonzero(np.abs(norms - 1.0) > UNIT_QUATERNION_TOLERANCE)  # NaN: False
    if off.size:
        raise InputError(name, f"line {int(off[0]) + 2}: quaternion norm "
                         f"{norms[off[0]]:.4f}, expected 1")
    return values, data


def _polars_rows(body: str, lines: list[str]) -> tuple[FloatArray, NDArray[np.bool_]] | None:
    """The (N, 7) values and missing cells of the data rows ``body`` by one polars call.

    Only for a body of digits, signs, points, exponents, commas and LF (no blank, no
    letter: a written ``nan`` or a cell with spaces is left to numpy.loadtxt, as is every
    error). polars reads an empty cell, and every cell of an empty row, as a missing value,
    as :func:`_mark_missing` does; a row with fewer than 7 cells would also read as
    missing ones, so each row with a missing value must be empty or have 7 cells. None
    when any of this fails: the caller reads ``lines`` with numpy.loadtxt, which reports
    the bad row. The values are numpy.loadtxt's, bit for bit (docs/method.md §Tokenising).
    """
    if not bvh._polars_usable():
        return None
    try:
        block = body.encode("ascii")
    except UnicodeEncodeError:
        return None
    if block.translate(None, _POLARS_BYTES):
        return None
    import polars as pl  # here, not at import: ~0.2 s of start-up

    bvh.polars_started()
    try:
        frame = pl.read_csv(block, has_header=False, separator=",",
                            schema=dict.fromkeys(HEADER, pl.Float64),
                            quote_char=None, comment_prefix=None, raise_if_empty=True)
    except (pl.exceptions.PolarsError, ValueError):
        return None
    if frame.height != len(lines):
        return None
    values = np.asarray(frame.to_numpy(order="c"), dtype=np.float64)
    if not values.flags.writeable:
        values = values.copy()
    missing = np.isnan(values)  # no letters: every NaN is an empty cell
    for k in np.flatnonzero(missing.any(axis=1)):
        if lines[k] and lines[k].count(",") != len(HEADER) - 1:
            return None
    return values, missing


def _mark_missing(body: str, lines: list[str]) -> NDArray[np.bool_]:
    """(N, 7) bool of the empty or blank cells of ``lines``, rewritten ``nan`` in place.

    ``body`` is the text of ``lines``. A blank row becomes 7 missing cells; a row with
    another number of cells is left as it is (:func:`_first_bad_row` names it). Only rows
    with an empty cell are split, and none when ``body`` has none.
    """
    missing = np.zeros((len(lines), len(HEADER)), dtype=bool)
    if _MISSING_CELL.search(body) is None:  # the usual file: nothing missing
        return missing
    for k in [k for k, line in enumerate(lines) if _MISSING_CELL.search(line)]:
        fields = lines[k].split(",")
        if len(fields) == 1:  # a blank row: a missing frame
            fields = [""] * len(HEADER)
        if len(fields) != len(HEADER):
            continue
        empty = [not f.strip() for f in fields]
        missing[k] = empty
        lines[k] = ",".join("nan" if e else f for f, e in zip(fields, empty, strict=True))
    return missing


def _first_bad_row(lines: list[str]) -> str:
    """Describe the first malformed data row (only called once loadtxt has failed)."""
    for k, line in enumerate(lines):
        fields = line.split(",")
        if len(fields) != len(HEADER):
            return f"line {k + 2}: expected {len(HEADER)} values, found {len(fields)}"
        for column, cell in zip(HEADER, fields, strict=True):
            try:
                float(cell)
            except ValueError:
                return f"line {k + 2}: {column} is not a number: {sanitise(cell, 20)}"
    return "rows cannot be read as numbers"


def read_motive_bones(prefix: str | Path, bones: tuple[str, ...] = ARM_BONES) -> MotiveBones:
    """Read the bone CSVs of one person (``prefix`` like ``dir/giver``).

    The sha256 covers the bytes of the files read, in ``bones`` order. Missing cells and
    rows are NaN; a bone file at most :data:`MAX_SHORT_SHARE` of the frames shorter than the
    longest is padded with NaN rows at the end (both said in ``notes``).

    Raises
    ------
    InputError
        A missing, empty or malformed bone file, written non-finite values, non-unit
        quaternions, a file without any value, or a bone file more than
        :data:`MAX_SHORT_SHARE` of the frames shorter than the longest.
    """
    digest = hashlib.sha256()
    table: dict[str, FloatArray] = {}
    for bone in bones:
        values, data = _read_bone(bone_path(prefix, bone))
        digest.update(data)
        table[bone] = values
    counts = {bone: v.shape[0] for bone, v in table.items()}
    longest = max(counts, key=lambda b: counts[b])
    n = counts[longest]
    notes: list[str] = []
    missing_rows: dict[str, int] = {}
    for bone, values in table.items():
        short = n - values.shape[0]
        if short > MAX_SHORT_SHARE * n:
            raise InputError(str(bone_path(prefix, bone)),
                             f"bone files have different numbers of frames: "
                             f"{values.shape[0]} here, {n} in {longest} (more than "
                             f"{MAX_SHORT_SHARE:.0%} fewer)")
        gaps = int(np.isnan(values).any(axis=1).sum())
        if gaps:
            notes.append(f"{bone}: {gaps} frames with missing values (empty cells or rows) "
                         "read as NaN")
        if short:
            values = np.concatenate([values, np.full((short, len(HEADER)), np.nan)])
            table[bone] = values
            notes.append(f"{bone}: {short} rows fewer than {longest} ({n}): padded with "
                         "missing frames at the end")
        missing_rows[bone] = gaps + short
    positions = {bone: v[:, :3] for bone, v in table.items()}
    # q0..q3 = x, y, z, w in this export (module docstring): reorder to w, x, y, z
    quaternions = {bone: np.concatenate([v[:, 6:7], v[:, 3:6]], axis=1)
                   for bone, v in table.items()}
    return MotiveBones(prefix=str(prefix), positions=positions, quaternions_wxyz=quaternions,
                       sha256=digest.hexdigest(), missing_rows=missing_rows,
                       notes=tuple(notes))


def motive_sha256(prefix: str | Path, bones: tuple[str, ...] = RECORDING_BONES) -> str:
    """sha256 over the bytes of the bone files of a recording.

    Missing files are skipped; a file larger than :data:`~pipeline.io.bvh.MAX_FILE_BYTES` is
    not read (its name and size are hashed instead, and the reader refuses it).
    """
    digest = hashlib.sha256()
    for bone in bones:
        path = bone_path(prefix, bone)
        if not path.is_file():
            continue
        size = path.stat().st_size
        if size > bvh.MAX_FILE_BYTES:  # not read: the reader refuses it
            digest.update(f"{bone}: {size} bytes".encode())
        else:
            digest.update(path.read_bytes())
    return digest.hexdigest()
