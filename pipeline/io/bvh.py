"""BVH files: one skeleton type, the reader, the writer and a vectorised forward kinematics.

:class:`BvhSkeleton` is the joint tree of every BVH the package reads or writes (names,
parents, OFFSETs, channel layouts, End Sites); :func:`make_skeleton` builds one from rows,
:func:`parse_bvh` / :func:`read_bvh` from a file, and :func:`format_bvh` / :func:`write_bvh`
write one with its (N, C) channel values (``hamp synth``'s participants, ``hamp plan
--bvh``'s robot arm).

Reading: the bytes are checked first (size, empty, binary, UTF-8; a UTF-8 byte order mark
is dropped), then the HIERARCHY text is read line by line, without recursion, into joint
names, parents, float64 OFFSETs, channels and End Sites (:func:`_parse_hierarchy`, the
grammar bvhio reads). Every bound on a hostile file is a module constant and is checked
before the work it protects: the file size from ``os.stat`` before the file is read
(:data:`MAX_FILE_BYTES`), the count and length of HIERARCHY lines before they are split,
the nesting depth, joint count and name length while the tree is read, the ``Frames:``
count, the ``Frame Time`` range and the length of every frame line before the MOTION block
is tokenised. The MOTION block is tokenised by one polars ``read_csv`` call when it is at
least :data:`POLARS_MIN_BYTES` and made only of numbers and blanks (:meth:`_Motion.block`;
~3x faster than numpy on a trial-sized file), else — and whenever polars refuses it or
finds a value missing — by one ``numpy.loadtxt`` call (with ``delimiter=" "`` first, and
with any whitespace when that fails, see :func:`_tokenise_motion`), which also words every
error; the values are the same bit for bit either way. :func:`parse_bvh_batch` reads many
files at once, their MOTION blocks tokenised together by one polars call per channel count
(~5x faster than numpy per file on trial-sized files; docs/method.md §Tokenising). The
HIERARCHY of the last few distinct headers is remembered (:func:`_cached_hierarchy`).
Forward kinematics then runs over all frames at once, the joints of one depth together,
each rotation channel applied to every frame in one vectorised step
(:func:`forward_kinematics`). Position channels *replace* the matching OFFSET component
(bvhio's reading); rotation channels compose intrinsically in file order (see
:mod:`pipeline.kinematics.rotations`). Every bad file ends in one
:class:`~pipeline.errors.InputError` whose reason quotes file content only through
:func:`sanitise`.

Writing (the conventions of OptiTrack Motive and bvhio): rotation channels are Euler angles
in degrees composed in channel order as intrinsic rotations (``Zrotation Xrotation
Yrotation`` is R = Rz · Rx · Ry); tabs indent the hierarchy; every number has a fixed count
of decimals, so the same arrays always give the same bytes.
"""

from __future__ import annotations

import itertools
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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

#: Largest recording file read (BVH, and each Motive CSV bone file), bytes: 512 MiB, about
#: 800,000 frames of a 66-channel skeleton at ~10 characters a value. A larger file is
#: refused from its ``os.stat`` size before it is read.
MAX_FILE_BYTES = 512 * 2**20
#: Joint blocks nested in one another (the root is level 1; End Sites do not count).
MAX_DEPTH = 256
#: Joints in one HIERARCHY.
MAX_JOINTS = 1000
#: Characters of one joint name.
MAX_NAME_CHARS = 256
#: Characters of one HIERARCHY line (a JOINT line at the deepest level with 4-space indents
#: and the longest name has 1,286).
MAX_HEADER_LINE_CHARS = 4096
#: Lines of the HIERARCHY section, blank ones included (a joint with an End Site takes 9).
MAX_HEADER_LINES = 16 * MAX_JOINTS
#: Frames of one recording (2.3 h at 120 Hz).
MAX_FRAMES = 1_000_000
#: Characters a frame line may spend on one value with its separator: a frame line longer
#: than (channels × this) is refused before it is tokenised.
MAX_VALUE_CHARS = 64
#: The accepted ``Frame Time``, seconds: 1e-4 s to 1 s, i.e. 10 kHz down to 1 Hz.
FRAME_TIME_RANGE_S = (1e-4, 1.0)
#: Characters of file content (a name, a token) quoted in a message.
MESSAGE_CHARS = 80

_AXIS = {"X": 0, "Y": 1, "Z": 2}
_MOTION_LINE = re.compile(r"^[ \t]*MOTION[ \t]*$", re.MULTILINE)
_FRAMES_LINE = re.compile(r"\s*Frames:\s*(\S+)[ \t]*\n\s*Frame\s+Time:\s*(\S+)[ \t]*(?:\n|\Z)")
_LONG_HEADER_LINE = re.compile(rf"^[^\n]{{{MAX_HEADER_LINE_CHARS + 1}}}", re.MULTILINE)
_JOINT_LINE_START = re.compile(r"[ \t]*(?:ROOT|JOINT)[ \t]+")
_EXPECTED = {  # what the HIERARCHY reader expects next, for messages
    "HIERARCHY": "'HIERARCHY'", "ROOT": "'ROOT <name>'", "member": "JOINT, End Site or '}'",
    "{joint": "'{'", "{end": "'{'", "offset joint": "'OFFSET x y z'",
    "offset end": "'OFFSET x y z'", "CHANNELS": "'CHANNELS <n> <names>'",
    "}end": "'}' closing the End Site", "done": "MOTION after the ROOT joint's block",
}


def sanitise(text: str, limit: int = MESSAGE_CHARS) -> str:
    r"""``text`` (a name or token from a file) quoted for a one-line message.

    Written as by ``repr``: control and other non-printable characters (ANSI escape codes,
    newlines, bidirectional overrides) appear escaped (``\x1b``, ``\n``, ``\u202e``), so
    a file cannot write to the terminal through a message; a text longer than ``limit``
    characters is cut to its first ``limit``, followed by ``…``.
    """
    if len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}…"


def check_file_size(path: str | Path, size: int | None = None) -> None:
    """Refuse a file of more than :data:`MAX_FILE_BYTES` bytes, before it is read.

    ``size`` is the length of bytes already read; without it the size comes from
    ``os.stat`` (a file that cannot be stat'ed passes: its read reports why).

    Raises
    ------
    InputError
        The file is too large.
    """
    if size is None:
        try:
            size = os.stat(path).st_size
        except OSError:
            return
    if size > MAX_FILE_BYTES:
        raise InputError(str(path), f"file of {size} bytes, more than the {MAX_FILE_BYTES} "
                         f"bytes ({MAX_FILE_BYTES / 2**20:g} MiB) read from one file")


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

def _decode(path: str, data: bytes) -> str:
    """The file's text: UTF-8 without a byte order mark, LF line ends."""
    check_file_size(path, len(data))
    if b"\x00" in data:
        raise InputError(path, "binary data (NUL bytes), not BVH text")
    try:
        text = data.decode("utf-8-sig")  # drops a leading byte order mark
    except UnicodeDecodeError as exc:
        raise InputError(path, f"not UTF-8 text (byte {exc.start})") from exc
    if not text or text.isspace():  # isspace stops at the first other character
        raise InputError(path, "empty file")
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    return text


def _find_motion(path: str, text: str) -> re.Match[str]:
    """The ``MOTION`` line: the first line that is that word alone, blanks around it.

    Line by line, at most :data:`MAX_HEADER_LINES` + 1 of them (the HIERARCHY is bounded):
    each line is matched from its start (a few characters unless it opens with MOTION) and
    ``str.find`` jumps to the next, so a long line or a flood of lines costs one pass in C.

    First, the lines of the first few occurrences of the word (``str.find``) are tried: the
    first of them that is a MOTION line within those lines is the answer (any earlier
    MOTION line would hold an earlier occurrence); else the line-by-line walk decides, and
    words every error.

    Raises
    ------
    InputError
        No MOTION line, or none within the lines a HIERARCHY may take.
    """
    at = text.find("MOTION")
    for _ in range(8):
        if at < 0:
            break
        start = text.rfind("\n", 0, at) + 1
        line = _MOTION_LINE.match(text, start)
        if line is not None:
            if text.count("\n", 0, start) <= MAX_HEADER_LINES:
                return line
            break
        at = text.find("MOTION", at + 1)
    pos = 0
    for _ in range(MAX_HEADER_LINES + 1):
        line = _MOTION_LINE.match(text, pos)
        if line is not None:
            return line
        newline = text.find("\n", pos)
        if newline < 0:
            raise InputError(path, "no MOTION line (truncated file or not BVH)")
        pos = newline + 1
    raise InputError(path, f"no MOTION line in the first {MAX_HEADER_LINES + 1} lines (a "
                     f"HIERARCHY of at most {MAX_JOINTS} joints takes at most "
                     f"{MAX_HEADER_LINES})")


def _check_header_text(path: str, text: str, end: int) -> None:
    """Bound the HIERARCHY text ``text[:end]`` before it is split into lines.

    Lines of at most :data:`MAX_HEADER_LINE_CHARS` characters (their count is bounded by
    :func:`_find_motion`); a ROOT/JOINT line that is too long is reported as a too-long
    joint name.
    """
    long = _LONG_HEADER_LINE.search(text, 0, end)
    if long is None:
        return
    start = long.start()
    stop = text.find("\n", start, end)
    stop = end if stop < 0 else stop
    number = text.count("\n", 0, start) + 1
    joint = _JOINT_LINE_START.match(text, start, stop)
    if joint is not None:  # the name's length and head, without copying the line
        name_end = stop
        while name_end > joint.end() and text[name_end - 1] in " \t":
            name_end -= 1
        head = text[joint.end():min(name_end, joint.end() + MESSAGE_CHARS + 1)]
        raise InputError(path, f"line {number}: joint name of {name_end - joint.end()} "
                         f"characters (at most {MAX_NAME_CHARS}): {sanitise(head)}")
    raise InputError(path, f"line {number}: HIERARCHY line of {stop - start} characters "
                     f"(at most {MAX_HEADER_LINE_CHARS}): {sanitise(text[start:start + 81])}")


def _check_braces(path: str, lines: list[str]) -> None:
    """The first word is ``HIERARCHY`` and the braces balance (a quick look before parsing)."""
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


def _joint_name(path: str, number: int, tokens: list[str]) -> str:
    """The name of a ``ROOT <name>`` / ``JOINT <name>`` line: one word, ≤ MAX_NAME_CHARS."""
    if len(tokens) != 2:
        what = "without a name" if len(tokens) < 2 else (
            f"with a name of several words: {sanitise(' '.join(tokens[1:]))}")
        raise InputError(path, f"line {number}: {tokens[0]} {what}")
    name = tokens[1]
    if len(name) > MAX_NAME_CHARS:
        raise InputError(path, f"line {number}: joint name of {len(name)} characters (at "
                         f"most {MAX_NAME_CHARS}): {sanitise(name)}")
    return name


def _offset(path: str, number: int, tokens: list[str]) -> FloatArray:
    """The float64 values of an ``OFFSET x y z`` line."""
    try:
        values = np.array([float(t) for t in tokens[1:]], dtype=np.float64)
    except ValueError as exc:
        raise InputError(path, f"line {number}: OFFSET is not numeric") from exc
    if values.shape != (3,) or not np.isfinite(values).all():
        raise InputError(path, f"line {number}: OFFSET needs 3 finite numbers")
    return values


def _channels(path: str, number: int, tokens: list[str], joint: str) -> tuple[str, ...]:
    """The channel names of a ``CHANNELS <n> <names>`` line, checked against CHANNEL_NAMES."""
    try:
        count = int(tokens[1]) if len(tokens) > 1 else -1
    except ValueError:
        count = -1
    if count < 0:
        raise InputError(path, f"line {number}: joint {sanitise(joint)}: CHANNELS needs a "
                         "channel count")
    chans = tuple(tokens[2:])
    if count != len(chans):
        raise InputError(path, f"line {number}: joint {sanitise(joint)}: CHANNELS {count} "
                         f"but {len(chans)} channel names")
    unknown = [c for c in chans if c not in CHANNEL_NAMES]
    if unknown:
        listed = ", ".join(sanitise(c) for c in unknown[:6]) + (", …" if len(unknown) > 6
                                                                 else "")
        raise InputError(path, f"line {number}: joint {sanitise(joint)}: unknown channel "
                         f"name(s) [{listed}] (known: {', '.join(CHANNEL_NAMES)})")
    if len(set(chans)) != len(chans):
        raise InputError(path, f"line {number}: joint {sanitise(joint)}: repeated channel "
                         f"in {list(chans)}")
    return chans


def _parse_hierarchy(path: str, header: str) -> BvhSkeleton:
    """The joint tree of the HIERARCHY text, read line by line (no recursion).

    The grammar bvhio reads: ``HIERARCHY``; ``ROOT <name>`` and its block ``{``, ``OFFSET x
    y z``, ``CHANNELS <n> <names>``, then in any order ``JOINT <name>`` blocks (the same
    layout) and ``End Site`` blocks ``{ OFFSET x y z }``, then ``}``; nothing after the
    root's block. OFFSETs are float64 from the text; a joint with several End Sites keeps
    the last. Nesting, joint count and names are bounded by :data:`MAX_DEPTH`,
    :data:`MAX_JOINTS` and :data:`MAX_NAME_CHARS`; names must be unique.
    """
    lines = header.split("\n")
    _check_braces(path, lines)
    names: list[str] = []
    parents: list[int] = []
    offsets: list[FloatArray] = []
    channels: list[tuple[str, ...]] = []
    end_sites: dict[int, FloatArray] = {}
    seen: set[str] = set()
    stack: list[int] = []  # the open joint blocks, innermost last
    expect = "HIERARCHY"
    for number, line in enumerate(lines, start=1):
        tokens = line.split()
        if not tokens:
            continue
        head = tokens[0]
        if expect == "HIERARCHY" and tokens == ["HIERARCHY"]:
            expect = "ROOT"
        elif head == ("ROOT" if expect == "ROOT" else "JOINT") and expect in ("ROOT", "member"):
            name = _joint_name(path, number, tokens)
            if len(names) == MAX_JOINTS:
                raise InputError(path, f"line {number}: more than {MAX_JOINTS} joints")
            if len(stack) == MAX_DEPTH:
                raise InputError(path, f"line {number}: hierarchy nested deeper than "
                                 f"{MAX_DEPTH} joints")
            if name in seen:
                raise InputError(path, f"line {number}: duplicate joint name {sanitise(name)}")
            seen.add(name)
            names.append(name)
            parents.append(stack[-1] if stack else -1)
            expect = "{joint"
        elif expect == "member" and head == "End":
            expect = "{end"
        elif expect == "member" and tokens == ["}"]:
            stack.pop()
            expect = "member" if stack else "done"
        elif expect in ("{joint", "{end") and tokens == ["{"]:
            if expect == "{joint":
                stack.append(len(names) - 1)
            expect = "offset " + expect[1:]
        elif expect in ("offset joint", "offset end") and head == "OFFSET":
            values = _offset(path, number, tokens)
            if expect == "offset joint":
                offsets.append(values)
                expect = "CHANNELS"
            else:
                end_sites[stack[-1]] = values
                expect = "}end"
        elif expect == "CHANNELS" and head == "CHANNELS":
            channels.append(_channels(path, number, tokens, names[-1]))
            expect = "member"
        elif expect == "}end" and tokens == ["}"]:
            expect = "member"
        else:
            raise InputError(path, f"line {number}: expected {_EXPECTED[expect]}, found "
                             f"{sanitise(line.strip())}")
    if not names:
        raise InputError(path, "HIERARCHY defines no joint")
    if expect != "done":
        raise InputError(path, f"HIERARCHY ends before MOTION where {_EXPECTED[expect]} was "
                         "expected")
    counts = np.array([len(c) for c in channels], dtype=np.int64)
    return BvhSkeleton(
        names=tuple(names), parents=np.array(parents, dtype=np.int64),
        offsets=np.stack(offsets), channels=tuple(channels),
        channel_start=np.concatenate(([0], np.cumsum(counts)[:-1])).astype(np.int64),
        end_sites=end_sites)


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
                return (f"line {first_line + k}: value {col} is not a number: "
                        f"{sanitise(token, 20)}")
    return "MOTION data cannot be read as numbers"


def check_line_lengths(path: str, text: str, start: int, first_line: int, n_values: int
                       ) -> None:
    """Refuse a line of ``text[start:]`` longer than ``n_values`` × :data:`MAX_VALUE_CHARS`.

    Run on the data lines (BVH frame lines, Motive CSV rows; ``first_line`` is the file line
    number of the first) before anything is split or tokenised, and without copying: each
    step finds the last line end within the next ``limit + 1`` characters, so a line longer
    than the limit is a step without a line end, and a file of one 200 MB line costs no
    more memory than its text.

    Raises
    ------
    InputError
        Naming the first line that is too long and its length.
    """
    limit = n_values * MAX_VALUE_CHARS
    pos, end = start, len(text)
    while end - pos > limit:
        newline = text.rfind("\n", pos, pos + limit + 1)
        if newline < 0:
            stop = text.find("\n", pos)
            length = (end if stop < 0 else stop) - pos
            number = first_line + text.count("\n", start, pos)
            raise InputError(path, f"line {number}: line of {length} characters, more than "
                             f"{n_values} values take (at most {MAX_VALUE_CHARS} characters "
                             "each)")
        pos = newline + 1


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


#: MOTION blocks of at least this many bytes are tokenised by polars, smaller ones by
#: numpy.loadtxt: a polars call costs ~0.5 ms whatever its size, loadtxt ~30 µs plus
#: ~20 ns a byte, so they break even near 30 KB (~45 frames of 66 channels; measured with
#: benchmarks/ingest.py, docs/method.md §Tokenising).
POLARS_MIN_BYTES = 32 * 1024
#: Bytes of MOTION blocks tokenised by one polars call in :func:`parse_bvh_batch` (larger
#: groups are split), bounding the concatenated buffer and its parsed copy.
POLARS_BATCH_BYTES = 64 * 2**20
#: The bytes of a MOTION block polars may tokenise: digits, signs, point, exponent, spaces,
#: tabs and LF. Any other byte (the letters of ``nan`` / ``inf``, another control
#: character, a non-ASCII character; ``\r`` is gone after decoding) leaves the block to
#: numpy.loadtxt.
_POLARS_BYTES = b"0123456789.-+eE \t\n"
_TAB_TO_SPACE = bytes.maketrans(b"\t", b" ")
_POLARS_SCHEMAS: dict[tuple[int, bool, bool], dict[str, Any]] = {}
_polars_pid: int | None = None  # the process that first called polars


def _polars_usable() -> bool:
    """Whether polars may tokenise in this process.

    Not in a child forked from a process that had already called polars: its thread pool
    is not there after ``fork`` and a polars call could wait for it for ever, so such a
    child tokenises with numpy.loadtxt (same values). :func:`polars_started` marks a
    process as one that called polars.
    """
    return _polars_pid is None or _polars_pid == os.getpid()


def polars_started() -> None:
    """Note that this process calls polars (before each call; see :func:`_polars_usable`)."""
    global _polars_pid
    if _polars_pid is None:
        _polars_pid = os.getpid()


@dataclass(frozen=True)
class _Motion:
    """A BVH file read and checked up to its frame lines (everything but tokenising).

    ``lines_start`` is the offset in ``text`` of the first frame line and ``first_line``
    its line number; ``has_lines`` is False when ``Frame Time:`` ends the text;
    ``n_newlines`` counts the line ends from ``lines_start`` on.
    """

    path: str
    skeleton: BvhSkeleton
    frame_time_s: float
    n_declared: int
    text: str
    lines_start: int
    first_line: int
    has_lines: bool
    n_newlines: int

    def block(self) -> bytes | None:
        """The frame lines as ASCII bytes when polars may tokenise them, else None.

        A block polars may read has no byte outside :data:`_POLARS_BYTES` and exactly
        ``n_declared`` lines (an LF after the last one or not). When its first line has a
        tab or a run of blanks (OptiTrack Motive separates values by four spaces), every
        tab becomes a space and every run of spaces one space: the tokens and lines, all
        numpy.loadtxt reads, stay the same. Other doubled, leading or trailing spaces and
        blank lines need no search here: polars reads them as empty values and
        :func:`_polars_values` gives up on any. On the rest polars and numpy.loadtxt take
        the same tokens and give the same float64 of each (both correctly rounded;
        tests/io/test_bvh_batch.py); any other block is read (or refused, with its line) by
        :func:`_tokenise_motion`.
        """
        if not self.has_lines:
            return None
        try:
            block = self.text[self.lines_start:].encode("ascii")
        except UnicodeEncodeError:
            return None
        if block.translate(None, _POLARS_BYTES):
            return None
        end = block.find(b"\n")
        first = block if end < 0 else block[:end]
        if b"\t" in first or b"  " in first:  # tabs or runs of spaces: one space each
            block = block.translate(_TAB_TO_SPACE)
            while b"  " in block:
                block = block.replace(b"    ", b" ").replace(b"  ", b" ")
        rows = self.n_newlines + (not block.endswith(b"\n"))
        if rows != self.n_declared:
            return None
        return block


_HIERARCHY_CACHE: dict[str, BvhSkeleton] = {}
_HIERARCHY_CACHE_SIZE = 16


def _cached_hierarchy(path: str, header: str) -> BvhSkeleton:
    """:func:`_parse_hierarchy` of ``header``, remembered for the last few distinct headers.

    The files of one capture share their HIERARCHY text, and reading it is a third of a
    trial-sized file's parse; a skeleton is immutable (frozen, arrays read-only), so the
    same object serves every file with that text. A header that fails is not remembered.
    """
    skeleton = _HIERARCHY_CACHE.get(header)
    if skeleton is None:
        skeleton = _parse_hierarchy(path, header)
        for array in (skeleton.parents, skeleton.offsets, skeleton.channel_start,
                      *skeleton.end_sites.values()):
            array.flags.writeable = False
        if len(_HIERARCHY_CACHE) >= _HIERARCHY_CACHE_SIZE:
            del _HIERARCHY_CACHE[next(iter(_HIERARCHY_CACHE))]
        _HIERARCHY_CACHE[header] = skeleton
    return skeleton


def _read_motion_header(path: str | Path, data: bytes) -> _Motion:
    """Every check of :func:`parse_bvh` before tokenising: bytes, HIERARCHY, counts, lengths."""
    name = str(path)
    text = _decode(name, data)
    motion = _find_motion(name, text)
    _check_header_text(name, text, motion.start())
    header = text[: motion.start()]
    skeleton = _cached_hierarchy(name, header)
    counts = _FRAMES_LINE.match(text, motion.end() + 1)
    if counts is None:
        raise InputError(name, "MOTION must be followed by 'Frames: N' and 'Frame Time: T'")
    motion_line = header.count("\n") + 1
    try:
        n_declared = int(counts.group(1))
        frame_time_s = float(counts.group(2))
    except ValueError as exc:
        raise InputError(name, f"line {motion_line + 1}: bad 'Frames:' or 'Frame Time:' "
                         f"value ({sanitise(counts.group(1))}, "
                         f"{sanitise(counts.group(2))})") from exc
    low, high = FRAME_TIME_RANGE_S
    if not low <= frame_time_s <= high:  # also NaN
        raise InputError(name, f"Frame Time {frame_time_s!r} s outside {low:g} s to "
                         f"{high:g} s ({1 / high:g} Hz to {1 / low:g} Hz)")
    if n_declared <= 0:
        raise InputError(name, f"zero frames (Frames: {n_declared})")
    if n_declared > MAX_FRAMES:
        raise InputError(name, f"Frames: {n_declared}, more than the {MAX_FRAMES} frames "
                         "read from one file")
    first_data_line = motion_line + 1 + counts.group(0).count("\n")
    data_start = counts.end()
    n_lines = text.count("\n", data_start) + 1
    if n_lines > 2 * n_declared + 100:  # bounds the list of lines below
        raise InputError(name, f"{n_lines} lines after 'Frame Time:' for Frames: "
                         f"{n_declared} (blank lines included)")
    check_line_lengths(name, text, data_start, first_data_line, skeleton.n_channels)
    return _Motion(name, skeleton, frame_time_s, n_declared, text, data_start,
                   first_data_line, counts.group(0).endswith("\n"), n_lines - 1)


def _layout(block: bytes) -> tuple[bool, bool]:
    """Whether the first frame line of ``block`` starts and ends with a space.

    Exporters often end every frame line with one space (and a few start them with one);
    polars reads such a blank as an empty value before or after the C values, so it is
    given a column of its own (:func:`_polars_values`).
    """
    end = block.find(b"\n")
    end = len(block) if end < 0 else end
    return block[:1] == b" ", block[end - 1:end] == b" "


def _polars_values(block: bytes, n_channels: int, n_rows: int,
                   layout: tuple[bool, bool] = (False, False)) -> FloatArray | None:
    """The (n_rows, n_channels) float64 values of a block by one polars call.

    ``layout`` (:func:`_layout`) adds an empty column before and/or after the values. None
    when polars refuses the block, its row count differs, a value is missing (an empty
    field: a doubled, leading or trailing space where the first line has none, a blank
    line, a short line) or a layout column holds a value: the caller then reads the
    file(s) with numpy.loadtxt, which reports the first bad line.
    """
    import polars as pl  # here: ~0.2 s of start-up, paid only by a process that tokenises

    polars_started()
    lead, trail = layout
    key = (n_channels, lead, trail)
    schema = _POLARS_SCHEMAS.get(key)
    if schema is None:
        names = ["lead"] * lead + [f"c{i}" for i in range(n_channels)] + ["trail"] * trail
        schema = _POLARS_SCHEMAS.setdefault(key, dict.fromkeys(names, pl.Float64))
    try:
        frame = pl.read_csv(block, has_header=False, separator=" ", schema=schema,
                            quote_char=None, comment_prefix=None, raise_if_empty=True)
    except (pl.exceptions.PolarsError, ValueError):
        return None
    nulls = frame.null_count().row(0)
    empty = (nulls[0] == n_rows if lead else True) and (nulls[-1] == n_rows if trail else True)
    if frame.height != n_rows or not empty or sum(nulls[lead:len(nulls) - trail]):
        return None
    if lead or trail:
        frame = frame.select([f"c{i}" for i in range(n_channels)])
    values = np.asarray(frame.to_numpy(order="c"), dtype=np.float64)
    return values if values.flags.writeable else values.copy()


def _finish_recording(motion: _Motion, values: FloatArray | None = None) -> BvhRecording:
    """The :class:`BvhRecording` of ``motion`` and its values (tokenised here when None)."""
    if values is None:
        block = motion.block()
        if (block is not None and len(block) >= POLARS_MIN_BYTES and _polars_usable()):
            values = _polars_values(block, motion.skeleton.n_channels, motion.n_declared,
                                    _layout(block))
    if values is None:
        # the frame lines, split from the whole text (a copy of the MOTION block costs more)
        lines = motion.text.split("\n")[motion.first_line - 1:] if motion.has_lines else []
        values = _tokenise_motion(motion.path, lines, motion.first_line,
                                  motion.skeleton.n_channels)
    if values.shape[0] != motion.n_declared:
        kind = "truncated MOTION" if values.shape[0] < motion.n_declared else "extra frame lines"
        raise InputError(motion.path, f"Frames: {motion.n_declared} but {values.shape[0]} "
                         f"frame lines ({kind})")
    return BvhRecording(path=motion.path, skeleton=motion.skeleton,
                        frame_time_s=motion.frame_time_s, values=values)


def parse_bvh(path: str | Path, data: bytes) -> BvhRecording:
    """Parse BVH bytes (already read from ``path``, which names the file in errors).

    The MOTION block is tokenised by polars when it is at least :data:`POLARS_MIN_BYTES`
    and laid out as polars and numpy.loadtxt read alike (:meth:`_Motion.block`), else by
    numpy.loadtxt (:func:`_tokenise_motion`); the values are the same either way.

    Raises
    ------
    InputError
        A file of more than :data:`MAX_FILE_BYTES`; empty or binary file, not UTF-8;
        malformed HIERARCHY (unbalanced braces, a line out of place, more than
        :data:`MAX_HEADER_LINES` lines or a line of more than :data:`MAX_HEADER_LINE_CHARS`
        characters, nesting deeper than :data:`MAX_DEPTH`, more than :data:`MAX_JOINTS`
        joints, a name longer than :data:`MAX_NAME_CHARS`, unknown channel names, duplicate
        joint names); missing or bad ``Frames:`` / ``Frame Time:``, zero or more than
        :data:`MAX_FRAMES` frames, a frame time outside :data:`FRAME_TIME_RANGE_S`; a frame
        line longer than channels × :data:`MAX_VALUE_CHARS`, wrong count of values per
        frame, non-numeric values, ``Frames:`` disagreeing with the data. A ``nan`` or
        ``inf`` channel value is kept: it marks a frame the exporter could not solve, which
        the reader of the arm flags invalid and ingest fills (docs/method.md §Data quality).
    """
    return _finish_recording(_read_motion_header(path, data))


def parse_bvh_batch(items: Sequence[tuple[str, bytes]]) -> list[BvhRecording | InputError]:
    """Parse several BVH files, tokenising their MOTION blocks together.

    Each file's header is read and checked as by :func:`parse_bvh`; the frame lines of all
    files with the same number of channels whose blocks polars reads as numpy.loadtxt does
    (:meth:`_Motion.block`) are concatenated and tokenised by ONE polars call (at most
    :data:`POLARS_BATCH_BYTES` a call) and split back by row counts. Every other file, and
    every file of a call that polars refuses, goes through :func:`parse_bvh`'s own path.
    So each result is exactly what ``parse_bvh(path, data)`` returns, or the
    :class:`~pipeline.errors.InputError` it raises (same message, file and line).

    Parameters
    ----------
    items
        ``(path, bytes)`` of each file, ``path`` naming it in errors.

    Returns
    -------
    list
        One :class:`BvhRecording` or :class:`~pipeline.errors.InputError` per item, in
        order.
    """
    results: list[BvhRecording | InputError | None] = [None] * len(items)
    motions: dict[int, _Motion] = {}
    groups: dict[tuple[int, bool, bool], list[tuple[int, bytes]]] = {}
    for k, (path, data) in enumerate(items):
        try:
            motion = _read_motion_header(path, data)
        except InputError as exc:
            results[k] = exc
            continue
        motions[k] = motion
        block = motion.block()
        if block is not None:
            if not block.endswith(b"\n"):
                block += b"\n"
            key = (motion.skeleton.n_channels, *_layout(block))
            groups.setdefault(key, []).append((k, block))
    batched: dict[int, FloatArray] = {}
    usable = _polars_usable() and sum(len(b) for g in groups.values() for _, b in g) \
        >= POLARS_MIN_BYTES
    for (n_channels, *layout), members in groups.items() if usable else ():
        start = 0
        while start < len(members):
            stop, size = start, 0
            while stop < len(members) and (stop == start or size + len(members[stop][1])
                                           <= POLARS_BATCH_BYTES):
                size += len(members[stop][1])
                stop += 1
            part = members[start:stop]
            rows = [motions[k].n_declared for k, _ in part]
            values = _polars_values(b"".join(b for _, b in part), n_channels, sum(rows),
                                    (layout[0], layout[1]))
            if values is not None:
                bounds = np.cumsum([0, *rows])
                for (k, _), a, b in zip(part, bounds[:-1], bounds[1:], strict=True):
                    batched[k] = values[a:b].copy()  # each recording owns its values
            start = stop
    for k, motion in motions.items():
        try:
            results[k] = _finish_recording(motion, batched.get(k))
        except InputError as exc:
            results[k] = exc
    assert all(r is not None for r in results)
    return [r for r in results if r is not None]


def read_bvh(path: str | Path) -> BvhRecording:
    """Read a BVH file (its size checked first); see :func:`parse_bvh` for what is checked."""
    p = Path(path)
    check_file_size(p)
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
    """In place ``R ← R @ R_axis(θ)`` for stacked matrices in (…, 3, 3, N) layout.

    ``cos``, ``sin`` are cos θ and sin θ, shape (…, N) (one row per matrix of the stack).
    Right-multiplying by an elementary rotation mixes only the two columns ⟂ the axis, so
    each channel costs four multiplications per frame instead of a full 3×3 product.
    """
    j, k = (axis + 1) % 3, (axis + 2) % 3
    c, s = cos[..., None, :], sin[..., None, :]
    col_j = r[..., j, :] * c
    col_j += r[..., k, :] * s
    r[..., k, :] *= c
    r[..., k, :] -= r[..., j, :] * s
    r[..., j, :] = col_j


#: Frames forward kinematics evaluates at once: every step is per frame, so blocks bound
#: the working arrays (joints × 12 values a frame) without changing a value.
FK_BLOCK_FRAMES = 8192


def _fk_levels(skeleton: BvhSkeleton, chain: list[int]) -> list[list[int]]:
    """The non-root joints of ``chain`` by depth below the root (parents one level up)."""
    depth: dict[int, int] = {}
    levels: list[list[int]] = []
    for j in chain:
        parent = int(skeleton.parents[j])
        depth[j] = 0 if parent < 0 else depth[parent] + 1
        if depth[j] > 0:
            if depth[j] > len(levels):
                levels.append([])
            levels[depth[j] - 1].append(j)
    return levels


def forward_kinematics(
    recording: BvhRecording,
    joints: Sequence[int] | None = None,
    frames: slice | None = None,
    *,
    rotation_joints: Sequence[int] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """World positions and rotations of joints over all frames at once.

    For each joint (parents first): ``R_local = Π R_axis(θ)`` over its rotation channels in
    file order (intrinsic), ``t_local`` = OFFSET with position channels replacing their
    components; ``R_world = R_parent_world @ R_local`` and
    ``p_world = p_parent_world + R_parent_world @ t_local``. Internally matrices are kept as
    (3, 3, N) so that each rotation channel is applied to the parent's world rotation as a
    column mix (:func:`_turn_columns`), vectorised over frames and over all the joints of
    one depth below the root (a trial-sized file costs a few numpy calls per level, not per
    joint; every value is the same as joint by joint). Only the channels of the evaluated
    joints are touched, and the rotation channels only of joints whose world rotation is
    returned or moves a child; the cosines and sines of all of them come from one
    ``numpy.cos`` / ``numpy.sin`` call each. Frames go :data:`FK_BLOCK_FRAMES` at a time.

    Parameters
    ----------
    recording
        A parsed BVH file.
    joints
        Joint indices wanted (default: all). Only they and their ancestors are evaluated.
    frames
        A slice of frames (default: all).
    rotation_joints
        The joints, among ``joints``, whose world rotations are returned (default: all of
        ``joints``; fewer save copying rotations no one reads).

    Returns
    -------
    positions, rotations
        Shapes (N, K, 3) in file units and (N, L, 3, 3), K = ``len(joints)``, L =
        ``len(rotation_joints)``, in that order.

    Raises
    ------
    ValueError
        A rotation joint that is not among ``joints``.
    """
    skeleton = recording.skeleton
    values = recording.values if frames is None else recording.values[frames]
    n = values.shape[0]
    wanted = list(range(len(skeleton.names))) if joints is None else [int(j) for j in joints]
    turned = wanted if rotation_joints is None else [int(j) for j in rotation_joints]
    if not set(turned) <= set(wanted):
        raise ValueError(f"rotation joints {sorted(set(turned) - set(wanted))} are not among "
                         f"the joints {wanted}")
    chain = _required_joints(skeleton, wanted)  # starts with the root
    rotation_columns: list[int] = []
    turns: dict[int, list[tuple[int, int]]] = {}  # joint -> (axis, row of cos / sin) in order
    positions_of: dict[int, list[tuple[int, int]]] = {}  # joint -> (axis, value column)
    # a joint's own rotation moves only its children and its returned rotation: a joint
    # with neither (a leaf whose position alone is wanted) keeps its channels unturned
    rotated = set(turned) | {int(skeleton.parents[j]) for j in chain[1:]}
    for j in chain:
        start = int(skeleton.channel_start[j])
        for i, c in enumerate(skeleton.channels[j]):
            if c.endswith("rotation"):
                if j in rotated:
                    turns.setdefault(j, []).append((_AXIS[c[0]], len(rotation_columns)))
                    rotation_columns.append(start + i)
            else:
                positions_of.setdefault(j, []).append((_AXIS[c[0]], start + i))
    angles_rad = np.radians(np.ascontiguousarray(values[:, rotation_columns].T))  # (R, N)
    cos, sin = np.cos(angles_rad), np.sin(angles_rad)
    levels = _fk_levels(skeleton, chain)
    # where each joint's pose is kept: (depth, row) in the arrays of its level (a parent is
    # always one level up, so a level's poses start as one gather from the level above)
    where = {chain[0]: (0, 0)}
    for depth, level in enumerate(levels, start=1):
        where.update({j: (depth, i) for i, j in enumerate(level)})
    offsets = np.asarray(skeleton.offsets, dtype=np.float64)
    out_p = np.empty((n, len(wanted), 3))
    out_r = np.empty((n, len(turned), 3, 3))
    for b0 in range(0, n, FK_BLOCK_FRAMES):
        b1 = min(n, b0 + FK_BLOCK_FRAMES)
        block = values[b0:b1]
        m = b1 - b0
        root = chain[0]
        p = np.empty((1, 3, m))
        p[0] = offsets[root][:, None]
        for axis, col in positions_of.get(root, []):
            p[0, axis] = block[:, col]
        r = np.empty((1, 3, 3, m))
        r[0] = np.eye(3)[:, :, None]
        for axis, row in turns.get(root, []):
            _turn_columns(r[0], axis, cos[row, b0:b1], sin[row, b0:b1])
        world_p, world_r = [p], [r]  # per level: (L, 3, m), (L, 3, 3, m)
        for level in levels:
            parents = [where[int(skeleton.parents[j])][1] for j in level]
            r = world_r[-1][parents]  # the parents' rotations, then turned in place
            t = offsets[level][:, :, None]  # (L, 3, 1): OFFSETs, unless position channels
            if any(j in positions_of for j in level):
                t = np.repeat(t, m, axis=2)
                for i, j in enumerate(level):
                    for axis, col in positions_of.get(j, []):
                        t[i, axis] = block[:, col]
            world_p.append(world_p[-1][parents] + (
                r[:, :, 0] * t[:, 0:1] + r[:, :, 1] * t[:, 1:2] + r[:, :, 2] * t[:, 2:3]))
            for step in range(max((len(turns.get(j, [])) for j in level), default=0)):
                groups: dict[int, list[int]] = {}  # axis -> members of the level
                for i, j in enumerate(level):
                    if step < len(turns.get(j, [])):
                        groups.setdefault(turns[j][step][0], []).append(i)
                for axis, members in groups.items():
                    rows = [turns[level[i]][step][1] for i in members]
                    if len(members) == len(level):
                        _turn_columns(r, axis, cos[rows, b0:b1], sin[rows, b0:b1])
                    else:
                        part = r[members]
                        _turn_columns(part, axis, cos[rows, b0:b1], sin[rows, b0:b1])
                        r[members] = part
            world_r.append(r)
        for k, j in enumerate(wanted):
            depth, i = where[j]
            out_p[b0:b1, k] = world_p[depth][i].T
        for k, j in enumerate(turned):
            depth, i = where[j]
            out_r[b0:b1, k] = world_r[depth][i].transpose(2, 0, 1)
    return out_p, out_r


def forward_kinematics_batch(recordings: Sequence[BvhRecording], joints: Sequence[int], *,
                             rotation_joints: Sequence[int] | None = None
                             ) -> list[tuple[FloatArray, FloatArray]]:
    """:func:`forward_kinematics` of several recordings of one skeleton, in one call.

    Their frames are stacked and evaluated together (every step of the forward kinematics
    is per frame, so each frame's values are those of its own recording's call, bit for
    bit: tests/io/test_bvh_fk_batch.py), then split back. Returns (positions, rotations)
    of each recording, shapes (N_i, K, 3) and (N_i, L, 3, 3) (``rotation_joints`` as for
    :func:`forward_kinematics`).

    Raises
    ------
    ValueError
        When the recordings do not share one skeleton (the same joints and channels).
    """
    if not recordings:
        return []
    first = recordings[0].skeleton
    for rec in recordings[1:]:
        sk = rec.skeleton
        if sk is not first and (sk.names != first.names or sk.channels != first.channels
                                or not np.array_equal(sk.parents, first.parents)
                                or not np.array_equal(sk.offsets, first.offsets)):
            raise ValueError(f"{rec.path}: another skeleton than {recordings[0].path}")
    if len(recordings) == 1:
        return [forward_kinematics(recordings[0], joints=joints,
                                   rotation_joints=rotation_joints)]
    stacked = BvhRecording(recordings[0].path, first, recordings[0].frame_time_s,
                           np.concatenate([r.values for r in recordings]))
    positions, rotations = forward_kinematics(stacked, joints=joints,
                                              rotation_joints=rotation_joints)
    bounds = np.cumsum([0, *(r.n_frames for r in recordings)]).tolist()
    return [(positions[a:b], rotations[a:b]) for a, b in itertools.pairwise(bounds)]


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
