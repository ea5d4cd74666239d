"""The dataset manifest (README §Input layout) and the recordings of a raw folder.

``manifest.csv`` has exactly the columns ``path,participant,task,start_id,target_id,
repetition,target_width_m``. ``path`` (relative to the dataset root) names a BVH file or a
Motive CSV recording: the ``<person>_RHand_pose_saved.csv`` file or the ``<dir>/<person>``
prefix of its bone files. Without a manifest every ``*.bvh`` and every
``*_RHand_pose_saved.csv`` under the root is a recording with participant and task unknown.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

from pipeline.errors import InputError
from pipeline.io import motive_csv

MANIFEST_NAME = "manifest.csv"
# ROOT/heldout/: recordings held out of the analysis, with their own manifest.csv (never
# named by ROOT/manifest.csv); the comparison's default human trials come from there
HELDOUT_DIR = "heldout"
MANIFEST_COLUMNS = ("path", "participant", "task", "start_id", "target_id", "repetition",
                    "target_width_m")
TASKS = ("pickup", "delivery")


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


def _row_entry(root: Path, manifest: Path, number: int, row: dict[str, str]
               ) -> RecordingEntry:
    rel = row["path"].strip().replace("\\", "/")
    source_format, rel = _format_of(root, rel)
    problems: list[str] = []
    task = row["task"].strip() or None
    if task is not None and task not in TASKS:
        problems.append(f"task must be one of {', '.join(TASKS)}, got {task!r}")
    repetition: int | None = None
    if row["repetition"].strip():
        try:
            repetition = int(row["repetition"])
        except ValueError:
            problems.append(f"repetition must be an integer, got {row['repetition']!r}")
    width: float | None = None
    if row["target_width_m"].strip():
        try:
            width = float(row["target_width_m"])
            if not (math.isfinite(width) and width > 0):
                problems.append(f"target_width_m must be > 0, got {row['target_width_m']!r}")
        except ValueError:
            problems.append(f"target_width_m must be a number, got {row['target_width_m']!r}")
    target = root / rel
    exists = target.is_file() if source_format == "bvh" else \
        motive_csv.bone_path(target, "RHand").is_file()
    if not exists:
        problems.append(f"file not found: {rel}")
    error = (f"{manifest.name} line {number}: " + "; ".join(problems)) if problems else None

    def text(key: str) -> str | None:
        return row[key].strip() or None

    return RecordingEntry(path=rel, source_format=source_format,
                          participant=text("participant"), task=task,
                          start_id=text("start_id"), target_id=text("target_id"),
                          repetition=repetition, target_width_m=width, error=error)


def read_manifest(path: str | Path) -> list[RecordingEntry]:
    """Recordings named by a manifest, in row order; bad rows carry their ``error``.

    A path named twice gives one entry whose ``error`` names both lines.

    Raises
    ------
    InputError
        Unreadable manifest, or a header that is not exactly :data:`MANIFEST_COLUMNS`
        (missing, unknown or repeated columns).
    """
    manifest = Path(path)
    root = manifest.parent
    try:
        text = manifest.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(str(manifest), f"cannot read manifest: {exc}") from exc
    reader = csv.DictReader(io.StringIO(text))
    header = tuple(h.strip() for h in (reader.fieldnames or ()))
    missing = [c for c in MANIFEST_COLUMNS if c not in header]
    unknown = [c for c in header if c not in MANIFEST_COLUMNS]
    repeated = sorted({c for c in header if header.count(c) > 1})
    if missing or unknown or repeated:
        parts = [f"missing columns {missing}" if missing else "",
                 f"unknown columns {unknown}" if unknown else "",
                 f"repeated columns {repeated}" if repeated else ""]
        raise InputError(str(manifest), "line 1: bad header: " + "; ".join(p for p in parts if p)
                         + f" (expected {','.join(MANIFEST_COLUMNS)})")
    reader.fieldnames = list(header)
    entries: dict[str, RecordingEntry] = {}
    lines: dict[str, list[int]] = {}
    for number, row in enumerate(reader, start=2):
        if None in row or any(v is None for v in row.values()):
            rel = (row.get("path") or "").strip() or f"<line {number}>"
            entries.setdefault(rel, RecordingEntry(
                path=rel, source_format="bvh",
                error=f"{manifest.name} line {number}: expected {len(MANIFEST_COLUMNS)} fields"))
            lines.setdefault(rel, []).append(number)
            continue
        if not any((v or "").strip() for v in row.values()):
            continue
        entry = _row_entry(root, manifest, number, row)
        lines.setdefault(entry.path, []).append(number)
        entries.setdefault(entry.path, entry)
    result = []
    for rel, entry in entries.items():
        if len(lines[rel]) > 1:
            entry = RecordingEntry(path=rel, source_format=entry.source_format,
                                   error=f"{manifest.name}: duplicate path {rel!r} on lines "
                                   + ", ".join(map(str, lines[rel])))
        result.append(entry)
    return result


def discover_recordings(root: str | Path) -> tuple[list[RecordingEntry], bool]:
    """The recordings of a dataset root and whether a manifest named them.

    With ``manifest.csv`` present its rows are used; otherwise every ``*.bvh`` and every
    Motive ``*_RHand_pose_saved.csv`` prefix below the root, sorted, metadata unknown.
    """
    base = Path(root)
    if not base.is_dir():
        raise InputError(str(base), "dataset root is not a folder")
    manifest = base / MANIFEST_NAME
    if manifest.is_file():
        return read_manifest(manifest), True
    found: list[RecordingEntry] = []
    for p in sorted(base.rglob("*")):
        if not p.is_file():
            continue
        rel = p.relative_to(base).as_posix()
        if p.suffix.lower() == ".bvh":
            found.append(RecordingEntry(path=rel, source_format="bvh"))
        elif (prefix := motive_csv.prefix_of(rel)) is not None:
            found.append(RecordingEntry(path=prefix.as_posix(), source_format="motive-csv"))
    return found, False
