"""The DuckDB store: typed reads and writes of the tables of :mod:`pipeline.schema`.

Analysis stages read declared columns (:func:`read_table`) and replace their output tables
in one transaction (:func:`write_tables`: each table created from its schema DDL, the
frame's columns inserted by name). Ingest writes whole trials in transactions
(:func:`write_trials`): a trial's rows are deleted and inserted together, so a crash leaves
every trial either fully present or absent. The runner and ingest record the effective
config in ``run_config`` (:func:`store_run_config`) and the runs in ``stage_runs``.

The command line opens the database with :func:`open_database`: a file that is not a
DuckDB database is refused before DuckDB touches it, and DuckDB's errors for a database
locked by another process, a corrupt file or a full disk become one-line
:class:`~pipeline.errors.InputError` messages (:func:`database_error`). Temporary files of
interrupted atomic writes beside a file are removed by :func:`remove_stale_temps`.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import duckdb
import numpy as np
import pandas as pd
from numpy.typing import NDArray

from pipeline import __version__, schema
from pipeline.config import Config, config_json
from pipeline.errors import HampError, InputError
from pipeline.tables import (
    ARM_FRAMES,
    ARM_FRAMES_COLUMNS,
    OBJECT_FRAMES,
    OBJECT_FRAMES_COLUMNS,
    TRIAL_QUALITY,
    TRIAL_QUALITY_COLUMNS,
    TRIALS,
    TRIALS_COLUMNS,
)

#: the tables ingest writes, trial by trial (``trials`` last, so that a trial's rows are
#: deleted before the row that names it)
INGEST_TABLES: tuple[str, ...] = (ARM_FRAMES, OBJECT_FRAMES, TRIAL_QUALITY, TRIALS)

# DuckDB settings while ingest writes (restored after; both are database-wide):
# - threads: the appends are below one row group and gained nothing from more threads, whose
#   scheduling cost ~5-10 % of the benchmark's ingest on a busy 2-core machine;
# - checkpoint_threshold: so small that every commit checkpoints straight into the database
#   file instead of first writing its rows to the write-ahead log (which the checkpoint at
#   close then writes a second time); ~20 % less DuckDB time for the benchmark's 36,000
#   frames, equally durable.
WRITE_SETTINGS: dict[str, Any] = {"threads": 1, "checkpoint_threshold": "1KB"}


def _rollback(con: duckdb.DuckDBPyConnection) -> None:
    """Roll the open transaction back; nothing to do when a failed COMMIT already ended it.

    DuckDB ends the transaction itself when its COMMIT fails (a full disk); a ROLLBACK then
    raises and would hide the error that matters.
    """
    try:
        con.execute("ROLLBACK")
    except duckdb.TransactionException:
        pass


def ensure_run_config(con: duckdb.DuckDBPyConnection) -> None:
    """Create ``run_config`` (key, value) if it is not there."""
    con.execute(schema.RUN_CONFIG.ddl(if_not_exists=True))


def ensure_stage_runs(con: duckdb.DuckDBPyConnection) -> None:
    """Create ``stage_runs`` (stage, input_hash, rows, duration_s, finished_at) if needed."""
    con.execute(schema.STAGE_RUNS.ddl(if_not_exists=True))


def store_run_config(con: duckdb.DuckDBPyConnection, config: Config, **metadata: str) -> None:
    """Store the effective config (canonical JSON) and run metadata in ``run_config``."""
    ensure_run_config(con)
    values = {"config": config_json(config), "pipeline_version": __version__} | metadata
    for key, value in values.items():
        con.execute(f"INSERT OR REPLACE INTO {schema.RUN_CONFIG.name} VALUES (?, ?)",
                    [key, value])


@dataclass(frozen=True)
class TrialFrames:
    """The per-frame and per-check rows of one trial, beside its ``trials`` row.

    ``columns`` maps every name of :data:`pipeline.tables.ARM_FRAMES_COLUMNS` but the first
    to an (N,) array (:func:`pipeline.kinematics.arm_frames.arm_frame_columns`);
    ``objects`` likewise for ``object_frames`` (None without an object recording);
    ``quality`` holds the ``trial_quality`` rows as (check, value, limit, passed).
    """

    trial_id: str
    columns: dict[str, NDArray[Any]]
    objects: dict[str, NDArray[Any]] | None = None
    quality: tuple[tuple[str, float, str, bool], ...] = ()

    @property
    def n_frames(self) -> int:
        """Number of frames (rows)."""
        return int(self.columns["frame"].shape[0])


def create_tables(con: duckdb.DuckDBPyConnection) -> None:
    """Create the :data:`INGEST_TABLES` that do not exist.

    When one of them has an older layout (other columns) all are dropped and recreated, so
    that the next ingest re-reads every trial into the current columns. All of it is one
    transaction (one commit to sync instead of one per statement).
    """
    con.execute("BEGIN TRANSACTION")
    try:
        # duckdb_tables() and a LIMIT 0 query: information_schema.columns costs ~15 ms to
        # bind on a fresh connection
        existing = {name for (name,) in con.execute(
            "SELECT table_name FROM duckdb_tables() WHERE database_name = current_database() "
            "AND schema_name = current_schema() AND table_name IN (SELECT unnest(?))",
            [list(INGEST_TABLES)]).fetchall()}
        for table in INGEST_TABLES:
            if table not in existing:
                continue
            found = tuple(d[0] for d in
                          con.execute(f'SELECT * FROM "{table}" LIMIT 0').description)
            if found != schema.table(table).column_names:
                for name in INGEST_TABLES:
                    con.execute(f'DROP TABLE IF EXISTS "{name}"')
                break
        for table in INGEST_TABLES:
            con.execute(schema.table(table).ddl(if_not_exists=True))
        con.execute("COMMIT")
    except BaseException:
        _rollback(con)
        raise


def ingest_hashes(con: duckdb.DuckDBPyConnection) -> dict[str, str]:
    """Trial id → the ``ingest_hash`` stored with it in ``trials``."""
    return dict(con.execute(f"SELECT trial_id, ingest_hash FROM {TRIALS}").fetchall())


def known_trials(con: duckdb.DuckDBPyConnection) -> dict[str, str]:
    """Trial id → its stored ``status`` (``ok`` | ``skipped``) for every row of ``trials``."""
    return dict(con.execute(f"SELECT trial_id, status FROM {TRIALS}").fetchall())


def trial_status(con: duckdb.DuckDBPyConnection, trial_id: str) -> tuple[str, str | None] | None:
    """(status, error) of a stored trial, or None when it is not in ``trials``."""
    row = con.execute(f"SELECT status, error FROM {TRIALS} WHERE trial_id = ?",
                      [trial_id]).fetchone()
    return None if row is None else (row[0], row[1])


def write_trials(con: duckdb.DuckDBPyConnection, rows: list[dict[str, Any]],
                 frames: list[TrialFrames], replace: list[str]) -> None:
    """Write whole trials in one transaction: delete the ``replace`` ids' rows, insert all.

    Every trial is written completely or not at all (a crash rolls the transaction back), so
    a rerun after a crash finds each trial either fully present or absent. The frames go
    to DuckDB as plain NumPy columns (one array per column for the whole batch); trial ids
    are a list parameter indexed by a per-row int32, not a string or categorical column.
    """
    trials = pd.DataFrame(rows, columns=list(TRIALS_COLUMNS))
    quality = pd.DataFrame([(f.trial_id, *q) for f in frames for q in f.quality],
                           columns=list(TRIAL_QUALITY_COLUMNS))
    con.execute("BEGIN TRANSACTION")
    try:
        if replace:
            ids = pd.DataFrame({"trial_id": replace})
            con.register("_ingest_ids", ids)
            for table in INGEST_TABLES:
                con.execute(f'DELETE FROM "{table}" WHERE trial_id IN '
                            "(SELECT trial_id FROM _ingest_ids)")
            con.unregister("_ingest_ids")
        for table, frame in ((TRIALS, trials), (TRIAL_QUALITY, quality)):
            if frame.empty:
                continue
            con.register("_ingest_rows", frame)
            con.execute(f'INSERT INTO "{table}" SELECT * FROM _ingest_rows')
            con.unregister("_ingest_rows")
        _insert_frames(con, ARM_FRAMES, ARM_FRAMES_COLUMNS,
                       [(f.trial_id, f.columns) for f in frames])
        _insert_frames(con, OBJECT_FRAMES, OBJECT_FRAMES_COLUMNS,
                       [(f.trial_id, f.objects) for f in frames if f.objects is not None])
        con.execute("COMMIT")
    except BaseException:
        _rollback(con)
        raise


def _insert_frames(con: duckdb.DuckDBPyConnection, table: str, columns: tuple[str, ...],
                   trials: list[tuple[str, dict[str, NDArray[Any]]]]) -> None:
    """Insert per-frame rows of several trials: ``columns[1:]`` concatenated, ids indexed."""
    if not trials:
        return
    counts = [int(cols["frame"].shape[0]) for _, cols in trials]
    batch = {"trial_index": np.repeat(np.arange(1, len(trials) + 1, dtype=np.int32), counts)}
    for c in columns[1:]:
        batch[c] = np.concatenate([cols[c] for _, cols in trials])  # contiguous
    con.register("_ingest_frames", batch)
    con.execute(f'INSERT INTO "{table}" SELECT (?::VARCHAR[])[trial_index], '
                f"{_quoted(columns[1:])} FROM _ingest_frames", [[t for t, _ in trials]])
    con.unregister("_ingest_frames")


def delete_trials(con: duckdb.DuckDBPyConnection, trial_ids: list[str]) -> None:
    """Remove every row of the trials from the :data:`INGEST_TABLES`, in one transaction."""
    if not trial_ids:
        return
    con.execute("BEGIN TRANSACTION")
    try:
        for trial_id in trial_ids:
            for table in INGEST_TABLES:
                con.execute(f'DELETE FROM "{table}" WHERE trial_id = ?', [trial_id])
        con.execute("COMMIT")
    except BaseException:
        _rollback(con)
        raise


def _quoted(names: tuple[str, ...]) -> str:
    return ", ".join(f'"{c}"' for c in names)


def has_table(con: duckdb.DuckDBPyConnection, name: str) -> bool:
    """Whether the store has a table ``name``."""
    rows = con.execute("SELECT count(*) FROM information_schema.tables WHERE table_name = ?",
                       [name]).fetchone()
    return bool(rows and rows[0])


def read_table(con: duckdb.DuckDBPyConnection, table: str, columns: tuple[str, ...],
               order_by: tuple[str, ...] = (), *, optional: bool = False) -> pd.DataFrame:
    """``SELECT columns FROM table [ORDER BY order_by]`` as a DataFrame.

    ``optional``: a table the store does not have reads as no rows (typed as the schema).

    Raises
    ------
    KeyError
        When the schema's table has no such column (a stage declaring a wrong input).
    """
    of = schema.table(table)
    for name in (*columns, *order_by):
        of.column(name)
    if optional and not has_table(con, table):  # no rows, typed as DuckDB reads the table
        cast = ", ".join(f'CAST(NULL AS {of.types[c]}) AS "{c}"' for c in columns)
        return con.execute(f"SELECT {cast} WHERE false").df()
    order = f" ORDER BY {_quoted(order_by)}" if order_by else ""
    return con.execute(f'SELECT {_quoted(columns)} FROM "{table}"{order}').df()


def write_tables(con: duckdb.DuckDBPyConnection, frames: Mapping[str, pd.DataFrame], *,
                 before_commit: Callable[[dict[str, int]], None] | None = None
                 ) -> dict[str, int]:
    """Replace each table with its frame inside one transaction; returns row counts.

    Each table is created from its :mod:`pipeline.schema` DDL (so its columns, their order
    and types are the schema's whether or not the frame has rows) and the frame's columns
    are inserted by name, cast to those types. ``before_commit(rows)`` runs last inside the
    transaction. On any error nothing is changed.

    Raises
    ------
    ValueError
        When a frame's columns are not exactly its table's (the message names both).
    """
    rows = {name: len(frame) for name, frame in frames.items()}
    con.execute("BEGIN TRANSACTION")
    try:
        for name, frame in frames.items():
            of = schema.table(name)
            if sorted(map(str, frame.columns)) != sorted(of.column_names):
                raise ValueError(f"{name}: frame columns {list(frame.columns)} are not the "
                                 f"schema's {list(of.column_names)}")
            con.register("_stage_frame", frame)
            con.execute(of.ddl(replace=True))
            con.execute(f'INSERT INTO "{name}" SELECT {_quoted(of.column_names)} '
                        "FROM _stage_frame")
            con.unregister("_stage_frame")
        if before_commit is not None:
            before_commit(rows)
        con.execute("COMMIT")
    except BaseException:
        _rollback(con)
        raise
    return rows


@contextmanager
def duckdb_settings(con: duckdb.DuckDBPyConnection, settings: dict[str, Any]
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


#: the first bytes of a DuckDB database file: 8 bytes of checksum, then this magic
DUCKDB_MAGIC = b"DUCK"
_LOCK_HOLDER = re.compile(r"Conflicting lock is held in (.*?) \(PID (\d+)\)")
_CORRUPT = ("Corrupt database file", "not a valid DuckDB database file",
            "Could not read enough bytes", "database file with version number",
            "Serialization Error")


def check_database_file(path: str | Path) -> None:
    """Refuse an existing ``path`` that is not a DuckDB database file (before connecting).

    A DuckDB file has :data:`DUCKDB_MAGIC` at bytes 8-11. Anything else (an empty file, a
    SQLite or CSV file, a folder) would be refused by DuckDB with a traceback, or, for a
    SQLite file, opened through an extension; it is left untouched.

    Raises
    ------
    InputError
        Naming the file and what it is.
    """
    path = Path(path)
    if not os.path.lexists(path):
        return
    what = "not a DuckDB database"
    hint = "nothing was changed; give another --db or move the file away"
    if path.is_dir():
        raise InputError(str(path), f"a folder, {what}; {hint}")
    try:
        with path.open("rb") as handle:
            head = handle.read(12)
    except OSError as exc:
        raise InputError(str(path), f"cannot read the database: {exc.strerror or exc}") from exc
    if head[8:12] != DUCKDB_MAGIC:
        kind = "an empty file" if not head else "no DuckDB header"
        raise InputError(str(path), f"{what} ({kind}); {hint}")


def database_error(path: str | Path, exc: BaseException) -> InputError | None:
    """The one-line error for a DuckDB error that is not a bug, else None.

    A lock held by another process (with its program and PID when DuckDB's message names
    them), a full disk (the failed transaction was rolled back), a corrupt or foreign file.
    """
    if not isinstance(exc, duckdb.Error):
        return None
    text = str(exc)
    if "Could not set lock on file" in text:
        holder = _LOCK_HOLDER.search(text)
        who = f" (PID {holder.group(2)}, {holder.group(1)})" if holder else ""
        return InputError(str(path), f"the database is in use by another process{who}: "
                                     "close its connection (a notebook, another hamp command) "
                                     "and retry; nothing was changed")
    if "No space left on device" in text or "Disk full" in text:
        return InputError(str(path), "disk full (No space left on device): the transaction "
                                     "was rolled back; free some space and rerun")
    if any(marker in text for marker in _CORRUPT):
        first = text.splitlines()[0]
        return InputError(str(path), f"not a readable DuckDB database ({first}); restore it "
                                     "from a backup or give a new --db")
    return None


@contextmanager
def open_database(path: str | Path, *, read_only: bool = False
                  ) -> Iterator[duckdb.DuckDBPyConnection]:
    """A connection to the database file ``path`` for a command, closed after the block.

    The file is checked first (:func:`check_database_file`). In the block, the errors
    :func:`database_error` knows become its :class:`~pipeline.errors.InputError`; others
    propagate unchanged. A database this call created is deleted again when the block ends
    in a :class:`~pipeline.errors.HampError` (a refused run leaves no new file behind).
    """
    path = Path(path)
    check_database_file(path)
    fresh = not os.path.lexists(path)
    try:
        try:
            con = duckdb.connect(str(path), read_only=read_only)
        except duckdb.Error as exc:
            known = database_error(path, exc)
            if known is None:
                raise
            raise known from exc
        try:
            yield con
        finally:
            con.close()
    except duckdb.Error as exc:
        known = database_error(path, exc)
        if known is None:
            raise
        if fresh:
            _remove_database(path)
        raise known from exc
    except HampError:
        if fresh:
            _remove_database(path)
        raise


def _remove_database(path: Path) -> None:
    for name in (path, path.with_name(path.name + ".wal")):
        name.unlink(missing_ok=True)


def remove_stale_temps(path: str | Path) -> list[Path]:
    """Remove the temporary files of interrupted atomic writes of ``path``; return them.

    Those are ``.{name}.{12 hex digits}.tmp`` beside it
    (:func:`pipeline.io.files.temp_name`). Call it while holding the database lock, so that
    no other ``hamp`` command of the same database is writing one.
    """
    path = Path(path)
    pattern = re.compile(rf"\.{re.escape(path.name)}\.[0-9a-f]{{12}}\.tmp")
    removed: list[Path] = []
    try:
        names = os.listdir(path.parent if str(path.parent) else ".")
    except OSError:
        return removed
    for name in names:
        if pattern.fullmatch(name):
            stale = path.with_name(name)
            try:
                stale.unlink()
            except FileNotFoundError:
                continue
            removed.append(stale)
    return removed
