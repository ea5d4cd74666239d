"""``hamp export --parquet DIR``: every table of the store as Parquet, for Arrow tools.

The per-frame tables (:data:`FRAME_TABLES`) become hive-partitioned datasets
``DIR/<table>/task=<task>/participant=<participant>/*.parquet`` (a trial's task and
participant from ``trials``; ``unknown`` where the manifest gave none), so polars, pyarrow,
Spark or DuckDB read one participant without touching the rest; every other table is one file
``DIR/<table>.parquet``. Rows are written in the table's key order, so the same database
gives the same files. The export is built in a temporary folder beside ``DIR`` and then takes
its place: an interrupted export leaves the previous one as it was, and a ``DIR`` that is not
an earlier export (no :data:`MARKER` file) is never replaced.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import duckdb

from pipeline import __version__, schema, tables
from pipeline.errors import InputError
from pipeline.store import has_table

#: per-frame tables, partitioned by task and participant, and the columns that order them
FRAME_TABLES: dict[str, tuple[str, ...]] = {
    tables.ARM_FRAMES: ("trial_id", "frame"),
    tables.OBJECT_FRAMES: ("trial_id", "frame"),
    tables.FRAME_PRIMITIVES: ("trial_id", "frame"),
}
#: the file that marks a folder as a Parquet export of this toolkit (what it holds, JSON)
MARKER = "_hamp_export.json"
UNKNOWN = "unknown"  # partition value of a trial without task or participant


def _order(table: schema.Table, prefix: str = "") -> str:
    """ORDER BY list: the frame tables' keys, else every column (a stable total order)."""
    names = FRAME_TABLES.get(table.name) or table.column_names
    return ", ".join(f'{prefix}"{c}"' for c in names)


def _literal(path: Path) -> str:
    """A path as an SQL string literal."""
    return "'" + str(path).replace("'", "''") + "'"


def _copy_frames(con: duckdb.DuckDBPyConnection, table: schema.Table, out: Path) -> None:
    columns = ", ".join(f'f."{c}"' for c in table.column_names)
    con.execute(
        f"COPY (SELECT {columns}, coalesce(t.task, '{UNKNOWN}') AS task, "
        f"coalesce(t.participant, '{UNKNOWN}') AS participant "
        f'FROM "{table.name}" f JOIN {tables.TRIALS} t USING (trial_id) '
        f"ORDER BY {_order(table, 'f.')}) "
        f"TO {_literal(out / table.name)} (FORMAT PARQUET, PARTITION_BY (task, participant))")


def export_parquet(con: duckdb.DuckDBPyConnection, out_dir: str | Path) -> dict[str, int]:
    """Write every table the store has under ``out_dir``; rows written per table.

    Raises
    ------
    InputError
        When ``out_dir`` exists and is not an earlier export (it is not replaced), or the
        store has no ``trials`` table (nothing has been ingested).
    """
    out = Path(out_dir)
    if out.exists() and not (out / MARKER).is_file():
        raise InputError(str(out), f"exists and is not a Parquet export (no {MARKER}); "
                                   "choose a new folder or remove it")
    if not has_table(con, tables.TRIALS):
        raise InputError(str(out), "the database has no trials: run `hamp run` first")
    out.parent.mkdir(parents=True, exist_ok=True)
    rows: dict[str, int] = {}
    work = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        for table in schema.TABLES:
            if not has_table(con, table.name):
                continue
            count = con.execute(f'SELECT count(*) FROM "{table.name}"').fetchone()
            rows[table.name] = int(count[0]) if count else 0
            if table.name in FRAME_TABLES:
                _copy_frames(con, table, work)
            else:
                con.execute(f'COPY (SELECT * FROM "{table.name}" ORDER BY {_order(table)}) '
                            f"TO {_literal(work / (table.name + '.parquet'))} "
                            "(FORMAT PARQUET)")
        marker = {"pipeline_version": __version__, "rows": rows,
                  "partitioned": {t: ["task", "participant"] for t in FRAME_TABLES
                                  if t in rows}}
        (work / MARKER).write_text(json.dumps(marker, indent=1, sort_keys=True) + "\n",
                                   encoding="utf-8")
        if out.exists():
            old = out.with_name(f".{out.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            out.rename(old)
            work.rename(out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            work.rename(out)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    return rows
