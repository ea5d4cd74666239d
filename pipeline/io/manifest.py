r"""The dataset manifest (README §Input layout) and the recordings of a raw folder.

``manifest.csv`` has the columns ``path,participant,task,start_id,target_id,repetition,
target_width_m`` and any of the optional columns ``t_start_s``, ``t_end_s``,
``object_path``, ``arm``, ``up_axis`` (:data:`OPTIONAL_COLUMNS`), in any order; a missing,
unknown or repeated column refuses the whole manifest.
``path`` (relative to the dataset root) names a BVH file or a
Motive CSV recording: the ``<person>_RHand_pose_saved.csv`` file or the ``<dir>/<person>``
prefix of its bone files. Without a manifest every ``*.bvh`` and every
``*_RHand_pose_saved.csv`` under the root is a recording with participant and task unknown
(symbolic links to folders are not followed; a folder that cannot be listed stops the run).

Rules for a row; a row that breaks one is a skipped trial whose ``error`` names the manifest
line, the path and the rule, and the other rows go through:

- ``path`` is normalised (``\`` to ``/``, ``./`` and ``a/..`` removed; an absolute path
  inside the root made relative), so one file spelled two ways is one trial; two rows that
  name the same file (also through a symbolic link) are both refused as duplicates.
- ``path`` must resolve inside the root, symbolic links followed (``../x.bvh``, ``/etc/x``,
  a link to a file elsewhere are refused and never opened nor hashed) unless
  ``allow_outside`` (``--allow-outside-raw``). The manifest itself must be inside the root.
- ``task`` is ``pickup``, ``delivery`` or empty; ``repetition`` an integer in
  :data:`REPETITION_RANGE` (0 to 2³¹ − 1, a DuckDB INTEGER); ``target_width_m`` a number
  of metres in :data:`TARGET_WIDTH_RANGE_M` (1 mm to 1 m: the target width W of paper
  eq. 8, whose log₂(2D/W) a width outside that range would make meaningless) or empty for
  the Fitts default. ``participant``, ``start_id`` and ``target_id`` are free text labels.
- ``t_start_s``, ``t_end_s`` (the movement search window, seconds from the recording's
  first frame): empty, or a finite number ≥ 0; with both, ``t_end_s`` > ``t_start_s``.
- ``object_path`` (the object's pose recording, relative to the root like ``path``): a
  Motive rigid-body prefix (``baton`` for ``baton_pose_saved.csv``), a
  ``*_pose_saved.csv`` or other ``*.csv`` file, or a ``*.bvh`` file
  (:mod:`pipeline.io.objects`), or empty. It is normalised like ``path`` and stored as the
  file it names (``baton`` → ``baton_pose_saved.csv``); it must resolve inside the root,
  links followed (never opened otherwise, unless ``allow_outside``), and be a regular
  file.
- ``arm``: ``right`` (also when empty) or ``left`` (docs/method.md §Left arm).
- ``up_axis``: empty (detected, docs/method.md §Up axis) or one of ``+x +y +z -x -y -z``
  (:data:`pipeline.domain.vocabulary.UP_AXIS_LABELS`), which wins over ``[ingest]
  up_axis``.

A message names the manifest line, the column and the value (``manifest.csv line 4:
t_end_s must be greater than t_start_s (3), got '2'``).
"""

from __future__ import annotations

import csv
import io
import math
import os
import posixpath
import re
import stat
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from pipeline.domain.vocabulary import ARMS, TASKS, UP_AXIS_LABELS
from pipeline.errors import InputError, printable, printable_name
from pipeline.io import motive_csv
from pipeline.io.objects import object_file

MANIFEST_NAME = "manifest.csv"
# ROOT/heldout/: recordings held out of the analysis, with their own manifest.csv (never
# named by ROOT/manifest.csv); the comparison's default human trials come from there
HELDOUT_DIR = "heldout"
MANIFEST_COLUMNS = ("path", "participant", "task", "start_id", "target_id", "repetition",
                    "target_width_m")
#: columns a manifest may add after :data:`MANIFEST_COLUMNS`, in any order
OPTIONAL_COLUMNS = ("t_start_s", "t_end_s", "object_path", "arm", "up_axis")
#: accepted ``target_width_m``, metres, both ends included (1 mm to 1 m)
TARGET_WIDTH_RANGE_M = (0.001, 1.0)
#: accepted ``repetition``, both ends included (the range of a DuckDB INTEGER from 0)
REPETITION_RANGE = (0, 2**31 - 1)
_INTEGER = re.compile(r"[+-]?[0-9]+")
OUTSIDE_HINT = "not read (--allow-outside-raw reads it)"


@dataclass(frozen=True)
class RecordingEntry:
    """One recording to ingest, with its manifest metadata (None = unknown).

    ``error`` is set when the manifest row itself is bad; the trial is then recorded as
    skipped with that reason.
    """

    path: str  # relative to the dataset root, POSIX separators
    source_format: str  # "bvh" | "motive-csv"
    participant: str | None = None
    task: str | None = None
    start_id: str | None = None
    target_id: str | None = None
    repetition: int | None = None
    target_width_m: float | None = None
    error: str | None = None
    t_start_s: float | None = None
    t_end_s: float | None = None
    object_path: str | None = None  # the object file, relative to the root, POSIX separators
    arm: str = "right"
    up_axis: str | None = None


def _within(path: str, folder: str) -> bool:
    """Whether the absolute ``path`` is ``folder`` or below it (both normalised)."""
    try:
        return os.path.commonpath([path, folder]) == folder
    except ValueError:  # different drives
        return False


def normalise_path(root: Path, text: str) -> tuple[str, bool]:
    """(normalised path, whether it is lexically inside ``root``) of a manifest path.

    Backslashes become ``/``; ``.`` and ``a/..`` are removed; an absolute path inside the
    root (as given or with its symbolic links resolved) becomes relative to it. Symbolic
    links below the root are not looked at here (:func:`outside_problem` does).
    """
    rel = text.strip().replace("\\", "/")
    if posixpath.isabs(rel):
        absolute = posixpath.normpath(rel)
        for base in dict.fromkeys((os.path.abspath(root), os.path.realpath(root))):
            if _within(absolute, base):
                inside = posixpath.relpath(absolute, base)
                return inside, inside != "."
        return absolute, False
    rel = posixpath.normpath(rel) if rel else rel
    return rel, rel not in ("", ".", "..") and not rel.startswith("../")


def _targets(rel: str, source_format: str) -> list[str]:
    """The files (or prefix) of a recording that reading it opens, relative to the root."""
    if source_format == "motive-csv":
        return [rel, *(motive_csv.bone_path(rel, b).as_posix() for b in motive_csv.RECORDING_BONES)]
    return [rel]


def outside_problem(root: Path, rel: str, source_format: str) -> str | None:
    """Why a normalised path is outside ``root`` (its links followed), or None when inside."""
    real_root = os.path.realpath(root)
    for target in _targets(rel, source_format):
        real = os.path.realpath(os.path.join(root, target))
        if not _within(real, real_root):
            return (f"{printable_name(rel)} resolves to {printable_name(real)}, outside the "
                    f"raw folder {printable_name(real_root)}; {OUTSIDE_HINT}")
    return None


def _format_of(root: Path, rel: str) -> tuple[str, str]:
    """(source_format, normalised relative path) of a manifest path."""
    if rel.lower().endswith(".bvh"):
        return "bvh", rel
    prefix = motive_csv.prefix_of(rel)
    if prefix is not None:
        return "motive-csv", prefix.as_posix()
    if motive_csv.bone_path(root / rel, "RHand").is_file():
        return "motive-csv", rel
    return "bvh", rel


def _file_problem(root: Path, rel: str, source_format: str) -> str | None:
    """Why the recording's file is not there to read, or None (one ``stat``, no open)."""
    target = root / rel if source_format == "bvh" else \
        motive_csv.bone_path(root / rel, "RHand")
    try:
        mode = os.stat(target).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return f"file not found: {printable_name(rel)}"
    except OSError as exc:
        return f"cannot read {printable_name(rel)}: {exc.strerror or exc}"
    if not stat.S_ISREG(mode):
        return f"not a regular file: {printable_name(rel)}"
    return None


def locate(root: Path, text: str, allow_outside: bool = False
           ) -> tuple[str, str, str | None, str]:
    """(path, source_format, problem, identity) of a recording path under ``root``.

    ``path`` is normalised (:func:`normalise_path`); ``problem`` says why it cannot be read
    (empty, outside the root, not found, not a regular file) or is None; ``identity`` is the
    real path of the file when it is there (so two spellings of one file are seen as one),
    else ``path``. A path outside the root is only looked at with ``allow_outside``.
    """
    if "\x00" in text:
        return text, "bvh", "path contains a NUL character", text
    rel, inside = normalise_path(root, text)
    if rel in ("", "."):
        return rel, "bvh", "empty path: a manifest path names a file below the root", rel
    if not inside and not allow_outside:
        return rel, "bvh", (f"{printable_name(rel)} is outside the raw folder "
                            f"{printable_name(os.path.abspath(root))}; {OUTSIDE_HINT}"), rel
    if not allow_outside:
        problem = outside_problem(root, rel, "bvh")  # before any stat of the target
        if problem is not None:
            return rel, "bvh", problem, rel
    source_format, rel = _format_of(root, rel)
    if not allow_outside and source_format == "motive-csv":
        problem = outside_problem(root, rel, source_format)
        if problem is not None:
            return rel, source_format, problem, rel
    problem = _file_problem(root, rel, source_format)
    identity = rel if problem is not None else os.path.realpath(os.path.join(root, rel))
    return rel, source_format, problem, identity


def locate_object(root: Path, text: str, allow_outside: bool = False) -> tuple[str, str | None]:
    """(normalised file path, problem) of a manifest ``object_path`` under ``root``.

    The path is normalised like a recording's (:func:`normalise_path`) and turned into the
    file it names (:func:`pipeline.io.objects.object_file`: a prefix ``baton`` is
    ``baton_pose_saved.csv``). ``problem`` says why it cannot be read (outside the root,
    its links followed, unless ``allow_outside``; not found; not a regular file) or is
    None. Nothing outside the root is looked at unless ``allow_outside``.
    """
    if "\x00" in text:
        return text, "object_path contains a NUL character"
    rel, inside = normalise_path(root, text)
    if rel in ("", "."):
        return rel, "empty object_path: it names a file below the root"
    if not inside and not allow_outside:
        return rel, (f"object_path {printable_name(rel)} is outside the raw folder "
                     f"{printable_name(os.path.abspath(root))}; {OUTSIDE_HINT}")
    rel = object_file(rel).as_posix()
    if not allow_outside:
        problem = outside_problem(root, rel, "bvh")  # before any stat of the target
        if problem is not None:
            return rel, f"object_path {problem}"
    problem = _file_problem(root, rel, "bvh")
    return rel, None if problem is None else f"object_path: {problem}"


def confine(root: Path, entry: RecordingEntry, allow_outside: bool = False) -> RecordingEntry:
    """A given entry, its path normalised; outside ``root`` it gets an ``error`` saying so.

    Unless ``allow_outside``, an entry that resolves outside the root (its links followed)
    is refused that way; the file is then never opened. Its ``object_path``, if any, is
    checked the same way (:func:`locate_object`), and must exist.
    """
    if "\x00" in entry.path:
        return replace(entry, error=entry.error or "path contains a NUL character")
    rel, inside = normalise_path(root, entry.path)
    problem = None
    if not inside and not allow_outside:
        problem = (f"{printable_name(rel)} is outside the raw folder "
                   f"{printable_name(os.path.abspath(root))}; {OUTSIDE_HINT}")
    elif not allow_outside:
        problem = outside_problem(root, rel, entry.source_format)
    object_path = entry.object_path
    if object_path is not None:
        object_path, object_problem = locate_object(root, object_path, allow_outside)
        problem = problem or object_problem
    return replace(entry, path=rel, object_path=object_path, error=entry.error or problem)


def _shown(value: str) -> str:
    """A manifest value quoted for a message (control characters escaped, cut at 40)."""
    return f"'{printable(value.strip(), 40)}'"


def _number_problems(row: dict[str, str]) -> tuple[int | None, float | None, list[str]]:
    """(repetition, target_width_m, problems) of a row; a value that breaks a rule is None."""
    problems: list[str] = []
    repetition: int | None = None
    text = row["repetition"].strip()
    if text:
        lo, hi = REPETITION_RANGE
        if not _INTEGER.fullmatch(text):
            problems.append(f"repetition must be an integer, got {_shown(text)}")
        elif len(text) > 12 or not lo <= int(text) <= hi:
            problems.append(f"repetition must be between {lo} and {hi}, got {_shown(text)}")
        else:
            repetition = int(text)
    width: float | None = None
    text = row["target_width_m"].strip()
    if text:
        lo_m, hi_m = TARGET_WIDTH_RANGE_M
        try:
            value = float(text)
        except ValueError:
            problems.append(f"target_width_m must be a number, got {_shown(text)}")
        else:
            if not (math.isfinite(value) and value > 0):
                problems.append(f"target_width_m must be > 0, got {_shown(text)}")
            elif not lo_m <= value <= hi_m:
                problems.append(f"target_width_m must be between {lo_m:g} and {hi_m:g} m "
                                f"(1 mm to 1 m), got {_shown(text)}")
            else:
                width = value
    return repetition, width, problems


def _seconds(row: dict[str, str], key: str, problems: list[str]) -> float | None:
    """A window bound (s): empty, or a finite number ≥ 0; a bad one is added to ``problems``."""
    text = row.get(key, "").strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        problems.append(f"{key} must be a number of seconds, got {_shown(text)}")
        return None
    if not (math.isfinite(value) and value >= 0):
        problems.append(f"{key} must be a finite number of seconds >= 0, got {_shown(text)}")
        return None
    return value


def _optional_values(root: Path, row: dict[str, str], allow_outside: bool
                     ) -> tuple[dict[str, Any], list[str]]:
    """The optional columns of a row (:data:`OPTIONAL_COLUMNS`) and the problems found."""
    problems: list[str] = []
    start = _seconds(row, "t_start_s", problems)
    end = _seconds(row, "t_end_s", problems)
    if start is not None and end is not None and not end > start:
        problems.append(f"t_end_s must be greater than t_start_s ({start:g}), got "
                        f"{_shown(row['t_end_s'])}")
        end = None
    arm = row.get("arm", "").strip() or "right"
    if arm not in ARMS:
        problems.append(f"arm must be one of {', '.join(ARMS)}, got {_shown(arm)}")
        arm = "right"
    up_axis = row.get("up_axis", "").strip() or None
    if up_axis is not None and up_axis not in UP_AXIS_LABELS:
        problems.append(f"up_axis must be one of {', '.join(UP_AXIS_LABELS)}, got "
                        f"{_shown(up_axis)}")
        up_axis = None
    object_path = None
    text = row.get("object_path", "")
    if text.strip():
        object_path, problem = locate_object(root, text, allow_outside)
        if problem is not None:
            problems.append(problem)
    return ({"t_start_s": start, "t_end_s": end, "arm": arm, "up_axis": up_axis,
             "object_path": object_path}, problems)


def _row_entry(root: Path, manifest: Path, number: int, row: dict[str, str],
               allow_outside: bool) -> tuple[RecordingEntry, str]:
    """The entry of one manifest row and the identity of its file (for duplicates)."""
    rel, source_format, problem, identity = locate(root, row["path"], allow_outside)
    problems: list[str] = []
    task = row["task"].strip() or None
    if task is not None and task not in TASKS:
        problems.append(f"task must be one of {', '.join(TASKS)}, got {_shown(task)}")
    repetition, width, number_problems = _number_problems(row)
    problems += number_problems
    optional, optional_problems = _optional_values(root, row, allow_outside)
    problems += optional_problems
    if problem is not None:
        problems.append(problem)
    error = (f"{manifest.name} line {number}: " + "; ".join(problems)) if problems else None

    def text(key: str) -> str | None:
        return row[key].strip() or None

    return RecordingEntry(path=rel, source_format=source_format,
                          participant=text("participant"), task=task,
                          start_id=text("start_id"), target_id=text("target_id"),
                          repetition=repetition, target_width_m=width, error=error,
                          **optional), identity


def _inside_root(root: Path, manifest: Path, allow_outside: bool) -> None:
    if not allow_outside:
        real = os.path.realpath(manifest)
        if not _within(real, os.path.realpath(root)):
            raise InputError(str(manifest), f"resolves to {real}, outside the raw folder; "
                                            f"{OUTSIDE_HINT}")


def read_manifest(path: str | Path, *, allow_outside: bool = False) -> list[RecordingEntry]:
    """Recordings named by a manifest, in row order; bad rows carry their ``error``.

    Rows naming the same file (after normalising the path, or through a symbolic link) give
    one entry, at the first row's path, whose ``error`` names every line. The rules of a
    row are those of the module docstring.

    Raises
    ------
    InputError
        Unreadable manifest, a manifest that is a link to a file outside its folder (unless
        ``allow_outside``), or a header that is not :data:`MANIFEST_COLUMNS` plus any of
        :data:`OPTIONAL_COLUMNS` (missing, unknown or repeated columns).
    """
    manifest = Path(path)
    root = manifest.parent
    _inside_root(root, manifest, allow_outside)
    try:
        text = manifest.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(str(manifest), f"cannot read manifest: {exc}") from exc
    reader = csv.DictReader(io.StringIO(text))
    header = tuple(h.strip() for h in (reader.fieldnames or ()))
    missing = [c for c in MANIFEST_COLUMNS if c not in header]
    unknown = [c for c in header if c not in (*MANIFEST_COLUMNS, *OPTIONAL_COLUMNS)]
    repeated = sorted({c for c in header if header.count(c) > 1})
    if missing or unknown or repeated:
        parts = [f"missing columns {missing}" if missing else "",
                 f"unknown columns {unknown}" if unknown else "",
                 f"repeated columns {repeated}" if repeated else ""]
        raise InputError(str(manifest), "line 1: bad header: " + "; ".join(p for p in parts if p)
                         + f" (expected {','.join(MANIFEST_COLUMNS)}, then optionally any of "
                         f"{','.join(OPTIONAL_COLUMNS)})")
    reader.fieldnames = list(header)
    entries: dict[str, RecordingEntry] = {}
    lines: dict[str, list[int]] = {}
    for number, row in enumerate(reader, start=2):
        if None in row or any(v is None for v in row.values()):
            rel = normalise_path(root, row.get("path") or "")[0] or f"<line {number}>"
            entries.setdefault(rel, RecordingEntry(
                path=rel, source_format="bvh",
                error=f"{manifest.name} line {number}: expected {len(header)} fields"))
            lines.setdefault(rel, []).append(number)
            continue
        if not any((v or "").strip() for v in row.values()):
            continue
        entry, identity = _row_entry(root, manifest, number, row, allow_outside)
        lines.setdefault(identity, []).append(number)
        entries.setdefault(identity, entry)
    result = []
    for key, entry in entries.items():
        if len(lines[key]) > 1:
            entry = RecordingEntry(path=entry.path, source_format=entry.source_format,
                                   error=f"{manifest.name}: duplicate path "
                                   f"'{printable_name(entry.path)}' on lines "
                                   + ", ".join(map(str, lines[key])))
        result.append(entry)
    return result


def _walk_error(error: OSError) -> None:
    name = error.filename if error.filename is not None else ""
    raise InputError(str(name), f"cannot read folder: {error.strerror or error}: the raw "
                                "folder must be readable throughout") from error


def discover_recordings(root: str | Path, *, allow_outside: bool = False
                        ) -> tuple[list[RecordingEntry], bool]:
    """The recordings of a dataset root and whether a manifest named them.

    With ``manifest.csv`` present its rows are used; otherwise every ``*.bvh`` and every
    Motive ``*_RHand_pose_saved.csv`` prefix below the root, sorted, metadata unknown (a
    link to a file outside the root is an entry with its ``error``, unless
    ``allow_outside``).

    Raises
    ------
    InputError
        When the root is not a folder, or it or a folder below it cannot be listed (a
        recording left unseen would otherwise be removed from the database).
    """
    base = Path(root)
    if not base.is_dir():
        raise InputError(str(base), "dataset root is not a folder")
    manifest = base / MANIFEST_NAME
    if manifest.is_file() or manifest.is_symlink():
        return read_manifest(manifest, allow_outside=allow_outside), True
    if not os.access(base, os.R_OK | os.X_OK):
        raise InputError(str(base), "cannot read folder: permission denied")
    found: list[tuple[Path, RecordingEntry]] = []
    for folder, _dirs, files in os.walk(base, onerror=_walk_error):
        for name in files:
            p = Path(folder) / name
            if not p.is_file():
                continue
            rel = p.relative_to(base).as_posix()
            if p.suffix.lower() == ".bvh":
                entry = RecordingEntry(path=rel, source_format="bvh")
            elif (prefix := motive_csv.prefix_of(rel)) is not None:
                entry = RecordingEntry(path=prefix.as_posix(), source_format="motive-csv")
            else:
                continue
            if not allow_outside:
                problem = outside_problem(base, entry.path, entry.source_format)
                entry = replace(entry, error=problem) if problem else entry
            found.append((p, entry))
    found.sort(key=lambda item: item[0])
    return [entry for _, entry in found], False
