"""Ingest: recordings (BVH, Motive CSV) → the ``trials`` and ``arm_frames`` tables (SPEC §1–2).

Pure part: :func:`read_recording` turns one file into an :class:`ArmRecording` (S, E, W, F
in metres, the wrist's world rotation, unit, up axis, body forward) and
:func:`compute_arm_frames` turns that into the per-frame table (hand orientation O as a
sign-continuous quaternion, swivel angle Φ, and the speeds after a zero-lag low-pass).
I/O edge: :func:`run_ingest` discovers the recordings of a dataset root, reads the changed
ones in a process pool and writes whole trials in transactions (delete their rows, insert
the new ones; several trials per commit, see ``WRITE_BATCH_FRAMES``), so a crash followed by
a rerun leaves the same tables. A trial is unchanged
when its ``ingest_hash`` (file bytes + manifest row + ingest-relevant config) is the same.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections import deque
from collections.abc import Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import duckdb
import numpy as np
import pandas as pd
from numpy.typing import NDArray
from tqdm import tqdm

from pipeline import __version__
from pipeline.config import Config, config_json, load_config
from pipeline.errors import ConfigError, InputError
from pipeline.io import motive_csv
from pipeline.io.bvh import (
    BvhRecording,
    end_site_positions,
    forward_kinematics,
    parse_bvh,
    read_bvh,
)
from pipeline.io.manifest import RecordingEntry, discover_recordings
from pipeline.io.profiles import (
    PROFILES,
    SkeletonProfile,
    detect_profile,
    detect_unit,
    up_axis_from_points,
)
from pipeline.kinematics import swivel_angle, up_vector
from pipeline.kinematics.rotations import (
    make_sign_continuous,
    matrix_from_quaternion,
    quaternion_from_matrix,
)
from pipeline.kinematics.signals import (
    angular_speed,
    fill_gaps,
    linear_speed,
    lowpass_zero_lag,
    scalar_speed,
)
from pipeline.store import store_run_config
from pipeline.tables import ARM_FRAMES, ARM_FRAMES_COLUMNS, TRIALS, TRIALS_COLUMNS

FloatArray = NDArray[np.float64]

ZERO_LENGTH_FRACTION = 1e-6  # End Sites shorter than this × upper arm count as zero length
# Whole trials are committed together in batches of at most this many frames / trials: each
# DuckDB commit syncs its log (tens of ms), which would dominate many short trials; the
# batch bounds the memory held beyond the file being read (~20 MB at 100,000 frames).
WRITE_BATCH_FRAMES = 100_000
WRITE_BATCH_TRIALS = 256

_TRIALS_TYPES = {
    "trial_id": "VARCHAR PRIMARY KEY", "path": "VARCHAR", "sha256": "VARCHAR",
    "participant": "VARCHAR", "task": "VARCHAR", "start_id": "VARCHAR",
    "target_id": "VARCHAR", "repetition": "INTEGER", "target_width_m": "DOUBLE",
    "source_format": "VARCHAR", "profile": "VARCHAR", "unit_scale_m": "DOUBLE",
    "up_axis": "VARCHAR", "fwd_x": "DOUBLE", "fwd_y": "DOUBLE", "fwd_z": "DOUBLE",
    "n_frames": "INTEGER", "frame_time_s": "DOUBLE", "status": "VARCHAR", "error": "VARCHAR",
    "tip_source": "VARCHAR", "notes": "VARCHAR", "ingest_hash": "VARCHAR",
}
_ARM_TYPES = {c: "DOUBLE" for c in ARM_FRAMES_COLUMNS} | {
    "trial_id": "VARCHAR", "frame": "INTEGER"}


@dataclass(frozen=True)
class ArmRecording:
    """The right arm of one recording, in metres and the file's world axes.

    Attributes
    ----------
    path
        The file (or Motive CSV prefix) it came from, for error messages.
    source_format, profile
        ``"bvh"`` | ``"motive-csv"``, and the skeleton profile name.
    unit_scale_m, up_axis
        Metres per file unit and the up-axis label (``"+y"`` …), detected or declared.
    forward
        Unit horizontal body forward vector, shape (3,) (docs/architecture.md "Frames").
    frame_time_s
        Sampling interval (s).
    shoulder, elbow, wrist, fingertip
        S, E, W, F world positions (m), shape (N, 3) each.
    wrist_rotation
        World rotation of the wrist joint (hand orientation O), shape (N, 3, 3).
    tip_source
        How F was found (see ``pipeline.tables.TRIALS_COLUMNS``).
    notes
        Warnings that did not stop the trial.
    """

    path: str
    source_format: str
    profile: str
    unit_scale_m: float
    up_axis: str
    forward: FloatArray
    frame_time_s: float
    shoulder: FloatArray
    elbow: FloatArray
    wrist: FloatArray
    fingertip: FloatArray
    wrist_rotation: FloatArray
    tip_source: str
    notes: tuple[str, ...] = ()

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.shoulder.shape[0])


def body_forward(path: str, left: FloatArray, right: FloatArray, up_axis: str) -> FloatArray:
    """Unit horizontal forward = normalise((L − R) × up), L/R the shoulder joints at frame 0.

    Raises
    ------
    InputError
        When L − R is (nearly) vertical.
    """
    fwd = np.cross(np.asarray(left) - np.asarray(right), up_vector(up_axis))
    norm = float(np.linalg.norm(fwd))
    if not norm > 1e-9 * max(1.0, float(np.linalg.norm(np.asarray(left) - right))):
        raise InputError(path, "left and right shoulders are aligned with the up axis at "
                         "frame 0: no body forward direction")
    return np.asarray(fwd / norm, dtype=np.float64)


def _fingertip(rec: BvhRecording, profile: SkeletonProfile, wrist: int, upper_arm: float
               ) -> tuple[int, str, str | None]:
    """Where the fingertip F is: (joint, how, note).

    F is that joint's End Site unless ``how`` is ``"finger_joint"`` (the joint itself) or
    ``"wrist"`` (W, no fingertip).
    """
    sk = rec.skeleton
    tiny = ZERO_LENGTH_FRACTION * upper_arm

    def has_tip(j: int) -> bool:
        return j in sk.end_sites and float(np.linalg.norm(sk.end_sites[j])) > tiny

    for chain in profile.finger_chains:
        last = wrist
        for name in chain:
            if name in sk.names and int(sk.parents[sk.index(name)]) == last:
                last = sk.index(name)
            else:
                break
        if last == wrist:
            continue
        if has_tip(last):
            return last, "finger_chain", None
        return last, "finger_joint", (f"End Site after {sk.names[last]} missing or zero "
                                      f"length: F = joint {sk.names[last]}")
    if has_tip(wrist):
        return wrist, "end_site", None
    return wrist, "wrist", (f"End Site after wrist {sk.names[wrist]} missing or zero length: "
                            "F = W (no fingertip)")


def _bvh_arm(path: str, config: Config, data: bytes | None = None) -> ArmRecording:
    rec = read_bvh(path) if data is None else parse_bvh(path, data)
    sk = rec.skeleton
    profile = detect_profile(path, sk.names, sk.parents, config.ingest.profile)
    s, e, w = (sk.index(n) for n in (profile.shoulder, profile.elbow, profile.wrist))
    # frame 0 of the joints that fix unit, up axis and forward (not the whole skeleton)
    first = [s, e, w] + [sk.index(n) for n in (profile.head, profile.pelvis,
                                               profile.left_shoulder) if n in sk.names]
    pose0, _ = forward_kinematics(rec, joints=first, frames=slice(0, 1))
    p0 = dict(zip(first, pose0[0], strict=True))
    upper_arm = float(np.linalg.norm(p0[e] - p0[s]))
    forearm = float(np.linalg.norm(p0[w] - p0[e]))
    head_pelvis = (float(np.linalg.norm(p0[sk.index(profile.head)] - p0[sk.index(profile.pelvis)]))
                   if profile.head in sk.names and profile.pelvis in sk.names else None)
    unit = config.ingest.unit if config.ingest.unit != "auto" else profile.unit
    _, scale = detect_unit(path, upper_arm, unit, forearm=forearm, head_pelvis=head_pelvis)
    up = config.ingest.up_axis if config.ingest.up_axis != "auto" else profile.up_axis
    if up == "auto":
        if not (profile.head in sk.names and profile.pelvis in sk.names):
            raise InputError(path, f"profile {profile.name!r}: no {profile.head or 'head'} / "
                             f"{profile.pelvis or 'pelvis'} joint to detect the up axis; "
                             "set [ingest] up_axis")
        up = up_axis_from_points(path, p0[sk.index(profile.head)], p0[sk.index(profile.pelvis)])
    if profile.left_shoulder in sk.names:
        forward = body_forward(path, p0[sk.index(profile.left_shoulder)], p0[s], up)
    elif profile.forward_axis:
        forward = up_vector(profile.forward_axis)
    else:
        raise InputError(path, f"no left shoulder joint {profile.left_shoulder!r}: "
                         "cannot derive the body forward direction")
    tip, tip_source, note = _fingertip(rec, profile, w, upper_arm)
    positions, rotations = forward_kinematics(rec, joints=[s, e, w, tip])
    if tip_source in ("finger_chain", "end_site"):
        fingertip = end_site_positions(rec, tip, positions[:, 3], rotations[:, 3])
    else:
        fingertip = positions[:, 3]
    return ArmRecording(
        path=path, source_format="bvh", profile=profile.name, unit_scale_m=scale, up_axis=up,
        forward=forward, frame_time_s=rec.frame_time_s, shoulder=positions[:, 0] * scale,
        elbow=positions[:, 1] * scale, wrist=positions[:, 2] * scale,
        fingertip=fingertip * scale, wrist_rotation=rotations[:, 2], tip_source=tip_source,
        notes=(note,) if note else ())


def _motive_arm(prefix: str, config: Config) -> ArmRecording:
    bones = motive_csv.read_motive_bones(prefix)
    pos, quat = bones.positions, bones.quaternions_wxyz
    _, scale = detect_unit(
        prefix, float(np.linalg.norm(pos["RFArm"][0] - pos["RUArm"][0])), config.ingest.unit,
        forearm=float(np.linalg.norm(pos["RHand"][0] - pos["RFArm"][0])),
        head_pelvis=float(np.linalg.norm(pos["head"][0] - pos["hip"][0])))
    up = config.ingest.up_axis
    if up == "auto":
        up = up_axis_from_points(prefix, pos["head"][0], pos["hip"][0])
    forward = body_forward(prefix, pos["LUArm"][0], pos["RUArm"][0], up)
    hand = matrix_from_quaternion(quat["RHand"])
    wrist = pos["RHand"] * scale
    tip = wrist + config.ingest.motive_hand_length_m * (hand @ motive_csv.HAND_AXIS_LOCAL)
    return ArmRecording(
        path=prefix, source_format="motive-csv", profile="motive", unit_scale_m=scale,
        up_axis=up, forward=forward, frame_time_s=config.ingest.motive_frame_time_s,
        shoulder=pos["RUArm"] * scale, elbow=pos["RFArm"] * scale, wrist=wrist, fingertip=tip,
        wrist_rotation=hand, tip_source="hand_length",
        notes=(f"F = W + {config.ingest.motive_hand_length_m:g} m along the RHand bone's "
               "local -x axis",))


def read_recording(path: str | Path, source_format: str, config: Config,
                   data: bytes | None = None) -> ArmRecording:
    """Read one recording into an :class:`ArmRecording` (pure apart from reading the file).

    Parameters
    ----------
    path
        A BVH file, or a Motive CSV prefix (``dir/giver`` for ``dir/giver_<Bone>_pose_saved.csv``).
    source_format
        ``"bvh"`` or ``"motive-csv"``.
    config
        ``[ingest]`` gives profile, unit, up axis and the Motive hand length.
    data
        The BVH file's bytes when the caller has read them already (the file is then not
        read again, apart from bvhio's parse of the hierarchy); ignored for Motive CSV.

    Raises
    ------
    InputError
        For every file that cannot be read or mapped; the message names the file and problem.
    """
    name = str(path)
    if source_format == "bvh":
        return _bvh_arm(name, config, data)
    if source_format == "motive-csv":
        return _motive_arm(name, config)
    raise InputError(name, f"unknown source format {source_format!r}")


def compute_arm_frames(recording: ArmRecording, config: Config, trial_id: str = ""
                       ) -> pd.DataFrame:
    """The ``arm_frames`` rows of one recording (SPEC §2), as a DataFrame.

    The values are :func:`arm_frame_columns`; ``trial_id`` fills the first column.

    Returns
    -------
    DataFrame
        Columns :data:`pipeline.tables.ARM_FRAMES_COLUMNS`, one row per frame.

    Raises
    ------
    InputError
        When the filter cutoff is not below the recording's Nyquist frequency.
    """
    columns = arm_frame_columns(recording, config)
    n = recording.n_frames
    data: dict[str, Any] = {
        "trial_id": pd.Categorical.from_codes(np.zeros(n, dtype=np.int8),
                                              categories=pd.Index([trial_id]))} | columns
    return pd.DataFrame(data, columns=list(ARM_FRAMES_COLUMNS))


def arm_frame_columns(recording: ArmRecording, config: Config) -> dict[str, NDArray[Any]]:
    """The ``arm_frames`` values of one recording (SPEC §2), one NumPy column per field.

    Positions are stored as read; Φ is ``swivel_angle(S, E, W, up)`` unwrapped (NaN where the
    arm is straight or SW vertical). Speeds come from low-passed signals
    (:func:`~pipeline.kinematics.signals.lowpass_zero_lag`, ``[filter]``): |dP/dt| of F (m/s),
    |dΦ/dt| of Φ with NaN gaps interpolated (rad/s), and the hand angular speed from
    consecutive filtered, renormalised quaternions (rad/s).

    Returns
    -------
    dict
        The columns of :data:`pipeline.tables.ARM_FRAMES_COLUMNS` after ``trial_id``, in
        that order, each of shape (N,): ``frame`` int32, the others float64.

    Raises
    ------
    InputError
        When the filter cutoff is not below the recording's Nyquist frequency.
    """
    n = recording.n_frames
    dt = recording.frame_time_s
    q = make_sign_continuous(quaternion_from_matrix(recording.wrist_rotation))
    up = up_vector(recording.up_axis)
    phi = swivel_angle(recording.shoulder, recording.elbow, recording.wrist, up)
    phi = np.atleast_1d(phi)
    try:
        # F, O and Φ filtered as the columns of one array (one filter call, column by
        # column the same values as three calls)
        signals = [recording.fingertip, q]
        if np.isfinite(phi).any():
            signals.append(fill_gaps(phi)[:, None])
        filtered = lowpass_zero_lag(np.hstack(signals), dt, config.filter)
        p_f, q_f = filtered[:, :3], filtered[:, 3:7]
        phi_f = filtered[:, 7] if filtered.shape[1] > 7 else phi
    except ValueError as exc:
        raise InputError(recording.path, str(exc)) from exc
    q_f = q_f / np.linalg.norm(q_f, axis=1, keepdims=True)
    data: dict[str, NDArray[Any]] = {
        "frame": np.arange(n, dtype=np.int32),
        "t_s": np.arange(n) * dt,
    }
    for prefix, points in (("s", recording.shoulder), ("e", recording.elbow),
                           ("w", recording.wrist), ("f", recording.fingertip)):
        for k, axis in enumerate("xyz"):
            data[f"{prefix}_{axis}"] = points[:, k]
    for k, comp in enumerate("wxyz"):
        data[f"q_{comp}"] = q[:, k]
    data["phi_rad"] = phi
    data["p_speed_mps"] = linear_speed(p_f, dt)
    data["phi_speed_radps"] = scalar_speed(phi_f, dt)
    data["o_speed_radps"] = angular_speed(q_f, dt)
    return data


# --- I/O edge ------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Task:
    entry: RecordingEntry
    absolute: str
    trial_id: str
    hash_salt: str  # manifest row | ingest settings | version: hashed with the file's sha256
    known_hash: str | None  # the ingest_hash stored for this trial, None when new


@dataclass(frozen=True)
class TrialFrames:
    """The ``arm_frames`` rows of one trial: its id and its :func:`arm_frame_columns`."""

    trial_id: str
    columns: dict[str, NDArray[Any]]

    @property
    def n_frames(self) -> int:
        """Number of frames (rows)."""
        return int(self.columns["frame"].shape[0])


@dataclass(frozen=True)
class _Outcome:
    """What processing one task gave; ``row`` is None when the trial is unchanged."""

    trial_id: str
    path: str
    row: dict[str, Any] | None
    frames: TrialFrames | None


@dataclass
class IngestSummary:
    """What :func:`run_ingest` did: counts, and the reason for every skipped trial."""

    n_read: int = 0
    n_skipped: int = 0
    n_unchanged: int = 0
    n_removed: int = 0
    n_frames: int = 0
    skipped: list[tuple[str, str]] = field(default_factory=list)  # (path, reason)
    notes: list[str] = field(default_factory=list)
    duration_s: float = 0.0

    def format(self) -> str:
        """Human-readable summary, printed at the end of ``hamp ingest``."""
        lines = [f"ingest: {self.n_read} trials read ({self.n_frames} frames), "
                 f"{self.n_skipped} skipped, {self.n_unchanged} unchanged, "
                 f"{self.n_removed} removed, {self.duration_s:.1f} s"]
        lines += [f"  note: {n}" for n in self.notes]
        lines += [f"  skipped {p}: {r}" for p, r in self.skipped]
        return "\n".join(lines)


def trial_id_of(rel_path: str) -> str:
    """Stable trial id: the first 16 hex digits of sha256 of the relative path."""
    return hashlib.sha256(rel_path.encode("utf-8")).hexdigest()[:16]


def _recording_bytes(task: _Task) -> bytes | None:
    """The bytes of a one-file recording, or None.

    None for a Motive CSV prefix, a manifest error or an unreadable file (which the reader
    then reports).
    """
    if task.entry.error is not None or task.entry.source_format == "motive-csv":
        return None
    try:
        return Path(task.absolute).read_bytes()
    except OSError:
        return None


def _sha256_of(task: _Task, data: bytes | None) -> str:
    """The recording's sha256 ("" for a manifest error or an unreadable file)."""
    if task.entry.error is not None:
        return ""
    if task.entry.source_format == "motive-csv":
        return motive_csv.motive_sha256(Path(task.absolute))
    return "" if data is None else hashlib.sha256(data).hexdigest()


def _ingest_config_json(config: Config) -> str:
    return config_json(config, "ingest") + config_json(config, "filter")


def _trial_row(task: _Task, sha256: str, ingest_hash: str, **values: Any) -> dict[str, Any]:
    e = task.entry
    row: dict[str, Any] = dict.fromkeys(TRIALS_COLUMNS)
    row.update(trial_id=task.trial_id, path=e.path, sha256=sha256,
               participant=e.participant, task=e.task, start_id=e.start_id,
               target_id=e.target_id, repetition=e.repetition,
               target_width_m=e.target_width_m, source_format=e.source_format,
               ingest_hash=ingest_hash)
    row.update(values)
    return row


def _process(task: _Task, config: Config) -> _Outcome:
    """Hash one recording and, unless unchanged, read it: its trials row and frames.

    The file is read once: its bytes are hashed and, when the trial is new or changed,
    parsed. ``row`` is None when the ``ingest_hash`` equals the stored one (nothing is
    parsed then); ``frames`` is None when the trial is skipped.
    """
    data = _recording_bytes(task)
    sha = _sha256_of(task, data)
    ingest_hash = hashlib.sha256(f"{sha}|{task.hash_salt}".encode()).hexdigest()
    if ingest_hash == task.known_hash:
        return _Outcome(task.trial_id, task.entry.path, None, None)

    def row_of(**values: Any) -> dict[str, Any]:
        return _trial_row(task, sha, ingest_hash, **values)

    if task.entry.error is not None:
        return _Outcome(task.trial_id, task.entry.path,
                        row_of(status="skipped", error=task.entry.error), None)
    try:
        arm = read_recording(task.absolute, task.entry.source_format, config, data)
        del data  # only the arrays from here on
        columns = arm_frame_columns(arm, config)
    except InputError as exc:
        reason = exc.reason if exc.path == task.absolute else str(exc)
        return _Outcome(task.trial_id, task.entry.path, row_of(status="skipped", error=reason),
                        None)
    notes = list(arm.notes)
    if task.entry.participant is None and task.entry.task is None:
        notes.append("participant and task unknown (no manifest)")
    row = row_of(
        profile=arm.profile, unit_scale_m=arm.unit_scale_m, up_axis=arm.up_axis,
        fwd_x=float(arm.forward[0]), fwd_y=float(arm.forward[1]), fwd_z=float(arm.forward[2]),
        n_frames=arm.n_frames, frame_time_s=arm.frame_time_s, status="ok",
        tip_source=arm.tip_source, notes="; ".join(notes) or None)
    return _Outcome(task.trial_id, task.entry.path, row, TrialFrames(task.trial_id, columns))


def _process_chunk(tasks: list[_Task], config: Config) -> list[_Outcome]:
    return [_process(task, config) for task in tasks]


def create_tables(con: duckdb.DuckDBPyConnection) -> None:
    """Create ``trials``, ``arm_frames`` and ``run_config`` if they do not exist.

    Tables of an older layout (other columns) are dropped and recreated, so that the next
    ingest re-reads every trial into the current columns. All of it is one transaction (one
    commit to sync instead of one per statement).
    """
    con.execute("BEGIN TRANSACTION")
    try:
        # duckdb_tables() and a LIMIT 0 query: information_schema.columns costs ~15 ms to
        # bind on a fresh connection
        existing = {name for (name,) in con.execute(
            "SELECT table_name FROM duckdb_tables() WHERE database_name = current_database() "
            "AND schema_name = current_schema() AND table_name IN (?, ?)",
            [TRIALS, ARM_FRAMES]).fetchall()}
        for table, columns in ((TRIALS, TRIALS_COLUMNS), (ARM_FRAMES, ARM_FRAMES_COLUMNS)):
            if table not in existing:
                continue
            found = tuple(d[0] for d in con.execute(f"SELECT * FROM {table} LIMIT 0").description)
            if found != columns:
                con.execute(f"DROP TABLE IF EXISTS {TRIALS}")
                con.execute(f"DROP TABLE IF EXISTS {ARM_FRAMES}")
                break
        cols = ", ".join(f"{c} {_TRIALS_TYPES[c]}" for c in TRIALS_COLUMNS)
        con.execute(f"CREATE TABLE IF NOT EXISTS {TRIALS} ({cols})")
        cols = ", ".join(f"{c} {_ARM_TYPES[c]}" for c in ARM_FRAMES_COLUMNS)
        con.execute(f"CREATE TABLE IF NOT EXISTS {ARM_FRAMES} ({cols})")
        con.execute("COMMIT")
    except BaseException:
        con.execute("ROLLBACK")
        raise


def write_trials(con: duckdb.DuckDBPyConnection, rows: list[dict[str, Any]],
                 frames: list[TrialFrames], replace: list[str]) -> None:
    """Write whole trials in one transaction: delete the ``replace`` ids' rows, insert all.

    Every trial is written completely or not at all (a crash rolls the transaction back), so
    a rerun after a crash finds each trial either fully present or absent. The frames go
    to DuckDB as plain NumPy columns (one array per column for the whole batch); trial ids
    are a list parameter indexed by a per-row int32, not a string or categorical column.
    """
    trials = pd.DataFrame(rows, columns=list(TRIALS_COLUMNS))
    con.execute("BEGIN TRANSACTION")
    try:
        if replace:
            ids = pd.DataFrame({"trial_id": replace})
            con.register("_ingest_ids", ids)
            for table in (ARM_FRAMES, TRIALS):
                con.execute(f"DELETE FROM {table} WHERE trial_id IN "
                            "(SELECT trial_id FROM _ingest_ids)")
            con.unregister("_ingest_ids")
        con.register("_ingest_trials", trials)
        con.execute(f"INSERT INTO {TRIALS} SELECT * FROM _ingest_trials")
        con.unregister("_ingest_trials")
        if frames:
            counts = [f.n_frames for f in frames]
            batch = {"trial_index": np.repeat(np.arange(1, len(frames) + 1, dtype=np.int32),
                                              counts)}
            for c in ARM_FRAMES_COLUMNS[1:]:
                batch[c] = np.concatenate([f.columns[c] for f in frames])  # contiguous
            con.register("_ingest_frames", batch)
            con.execute(f"INSERT INTO {ARM_FRAMES} SELECT (?::VARCHAR[])[trial_index], "
                        f"{', '.join(ARM_FRAMES_COLUMNS[1:])} FROM _ingest_frames",
                        [[f.trial_id for f in frames]])
            con.unregister("_ingest_frames")
        con.execute("COMMIT")
    except BaseException:
        con.execute("ROLLBACK")
        raise


def _results(tasks: list[_Task], config: Config, workers: int) -> Iterator[_Outcome]:
    """Per-task outcomes in task order, serially or from a process pool.

    With a pool at most ``2 × workers`` chunks are in flight, so memory stays bounded by a
    few files whatever the size of the data set.
    """
    if workers <= 1 or len(tasks) <= 1:
        for task in tasks:
            yield _process(task, config)
        return
    size = max(1, min(16, len(tasks) // (4 * workers)))  # fewer round trips per file
    chunks = [tasks[i:i + size] for i in range(0, len(tasks), size)]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        in_flight: deque[Future[list[_Outcome]]] = deque()
        for chunk in chunks:
            in_flight.append(pool.submit(_process_chunk, chunk, config))
            if len(in_flight) >= 2 * workers:
                yield from in_flight.popleft().result()
        while in_flight:
            yield from in_flight.popleft().result()


# DuckDB settings while run_ingest writes (restored after; both are database-wide):
# - threads: the appends are below one row group and gained nothing from more threads, whose
#   scheduling cost ~5-10 % of the benchmark's ingest on a busy 2-core machine;
# - checkpoint_threshold: so small that every commit checkpoints straight into the database
#   file instead of first writing its rows to the write-ahead log (which the checkpoint at
#   close then writes a second time); ~20 % less DuckDB time for the benchmark's 36,000
#   frames, equally durable.
_WRITE_SETTINGS: dict[str, Any] = {"threads": 1, "checkpoint_threshold": "1KB"}


@contextmanager
def _duckdb_settings(con: duckdb.DuckDBPyConnection, settings: dict[str, Any]
                     ) -> Iterator[None]:
    """Run the block with the given DuckDB settings, then restore their previous values."""
    before = {}
    for name in settings:
        row = con.execute("SELECT current_setting(?)", [name]).fetchone()
        if row is not None:
            before[name] = row[0]
    for name, value in settings.items():
        con.execute(f"SET {name} = ?", [value])
    try:
        yield
    finally:
        for name, value in before.items():
            con.execute(f"SET {name} = ?", [value])


def run_ingest(raw_dir: str | Path, con: duckdb.DuckDBPyConnection, config: Config, *,
               workers: int | None = None, progress: bool = True) -> IngestSummary:
    """Ingest every recording of ``raw_dir`` into ``trials`` and ``arm_frames``.

    Every file is read once: its sha256 (with the manifest row and the ingest-relevant
    config, the ``ingest_hash``) decides whether the trial is unchanged, and a changed or new
    one is parsed from the same bytes (in a process pool of ``workers``, default ``[ingest]
    workers``, 0 = CPUs). Each is written in whole in a transaction shared with a bounded
    batch of other trials (never part of a trial); trials no longer in the dataset are
    removed. Meanwhile DuckDB runs on one thread and checkpoints at every commit instead of
    writing a write-ahead log (``_WRITE_SETTINGS``, restored after). The effective config
    is stored in ``run_config`` (key ``config``), with this run's summary (key ``ingest``).

    Raises
    ------
    InputError
        When the dataset root is not a folder or its manifest header is bad.
    ConfigError
        For an unknown ``[ingest] profile``.
    """
    started = time.perf_counter()
    if config.ingest.profile != "auto" and config.ingest.profile not in PROFILES:
        raise ConfigError(f"[ingest] profile: unknown {config.ingest.profile!r} "
                          f"(known: auto, {', '.join(PROFILES)})")
    root = Path(raw_dir)
    entries, has_manifest = discover_recordings(root)
    create_tables(con)
    known = dict(con.execute(f"SELECT trial_id, ingest_hash FROM {TRIALS}").fetchall())
    summary = IngestSummary()
    if not has_manifest:
        summary.notes.append(f"no manifest.csv in {root}: {len(entries)} recordings found, "
                             "participant and task unknown")
    settings = _ingest_config_json(config)
    tasks: list[_Task] = []
    for entry in entries:
        meta = json.dumps([entry.path, entry.source_format, entry.participant, entry.task,
                           entry.start_id, entry.target_id, entry.repetition,
                           entry.target_width_m, entry.error])
        trial_id = trial_id_of(entry.path)
        tasks.append(_Task(entry=entry, absolute=str(root / entry.path), trial_id=trial_id,
                           hash_salt=f"{meta}|{settings}|{__version__}",
                           known_hash=known.get(trial_id)))
    n_workers = config.ingest.workers if workers is None else workers
    n_workers = n_workers or (os.cpu_count() or 1)
    bar = tqdm(total=len(tasks), desc="ingest", unit="file", disable=not progress,
               file=sys.stderr)
    pending_rows: list[dict[str, Any]] = []
    pending_frames: list[TrialFrames] = []
    n_pending = 0

    def flush() -> None:
        nonlocal n_pending
        if pending_rows:
            replace = [r["trial_id"] for r in pending_rows if r["trial_id"] in known]
            write_trials(con, pending_rows, pending_frames, replace)
        pending_rows.clear()
        pending_frames.clear()
        n_pending = 0

    with _duckdb_settings(con, _WRITE_SETTINGS):
        for outcome in _results(tasks, config, n_workers):
            bar.update(1)
            row = outcome.row
            if row is None:
                summary.n_unchanged += 1
                status = con.execute(f"SELECT status, error FROM {TRIALS} WHERE trial_id = ?",
                                     [outcome.trial_id]).fetchone()
                if status is not None and status[0] == "skipped":
                    summary.skipped.append((outcome.path, f"{status[1]} (unchanged)"))
                continue
            pending_rows.append(row)
            if outcome.frames is not None:
                pending_frames.append(outcome.frames)
                n_pending += outcome.frames.n_frames
            if n_pending >= WRITE_BATCH_FRAMES or len(pending_rows) >= WRITE_BATCH_TRIALS:
                flush()
            if row["status"] == "ok":
                summary.n_read += 1
                summary.n_frames += int(row["n_frames"])
            else:
                summary.n_skipped += 1
                summary.skipped.append((row["path"], row["error"]))
        flush()
        bar.close()
        current = {t.trial_id for t in tasks}
        stale = [t for t in known if t not in current]
        if stale:
            con.execute("BEGIN TRANSACTION")
            for trial_id in stale:
                con.execute(f"DELETE FROM {ARM_FRAMES} WHERE trial_id = ?", [trial_id])
                con.execute(f"DELETE FROM {TRIALS} WHERE trial_id = ?", [trial_id])
            con.execute("COMMIT")
    summary.n_removed = len(stale)
    summary.duration_s = time.perf_counter() - started
    record = {"read": summary.n_read, "skipped": summary.n_skipped,
              "unchanged": summary.n_unchanged, "removed": summary.n_removed,
              "raw_dir": str(root), "pipeline_version": __version__}
    store_run_config(con, config, ingest=json.dumps(record, sort_keys=True))
    return summary


def cli_main(args: Any) -> int:
    """``hamp ingest``: args ``raw``, ``db``, ``config``, ``workers``, ``no_progress``."""
    config = load_config(args.config)
    db = Path(args.db)
    db.parent.mkdir(parents=True, exist_ok=True)
    con = duckdb.connect(str(db))
    try:
        summary = run_ingest(args.raw, con, config, workers=args.workers,
                             progress=not args.no_progress)
    finally:
        con.close()
    print(summary.format())
    return 0
