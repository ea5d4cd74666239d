"""``hamp export --parquet``: every table as Parquet, per-frame tables partitioned."""

from __future__ import annotations

import hashlib
from pathlib import Path

import duckdb
import pytest

from pipeline import tables
from pipeline.errors import InputError
from pipeline.parquet import MARKER, export_parquet
from tests.recordings import analyse, generate_small_set


@pytest.fixture(scope="module")
def analysed(tmp_path_factory) -> duckdb.DuckDBPyConnection:
    root = tmp_path_factory.mktemp("raw")
    generate_small_set(root)
    return analyse(root)


def _digests(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_every_table_is_written_and_the_frames_read_back_by_partition(analysed, tmp_path):
    out = tmp_path / "pq"
    rows = export_parquet(analysed, out)
    n_frames = analysed.execute(f"SELECT count(*) FROM {tables.ARM_FRAMES}").fetchone()[0]
    assert rows[tables.ARM_FRAMES] == n_frames > 0
    assert (out / MARKER).is_file() and (out / f"{tables.MOVEMENTS}.parquet").is_file()
    # the folders are the hive partitions task=…/participant=… of the trials
    parts = {(p.parent.name, p.name) for p in (out / tables.ARM_FRAMES).glob("*/*")}
    expected = {(f"task={t}", f"participant={q}") for t, q in analysed.execute(
        f"SELECT DISTINCT task, participant FROM {tables.TRIALS}").fetchall()}
    assert parts == expected
    glob = out / tables.ARM_FRAMES / "*" / "*" / "*.parquet"
    read = duckdb.sql(f"SELECT task, count(*) FROM read_parquet('{glob}', "
                      "hive_partitioning = true) GROUP BY task ORDER BY task").fetchall()
    by_task = analysed.execute(
        f"SELECT t.task, count(*) FROM {tables.ARM_FRAMES} f JOIN {tables.TRIALS} t "
        "USING (trial_id) GROUP BY t.task ORDER BY t.task").fetchall()
    assert read == by_task and sum(n for _, n in read) == n_frames
    # values survive: the movements table equals the database's
    back = duckdb.sql(f"SELECT * FROM '{out / tables.MOVEMENTS}.parquet' ORDER BY trial_id")
    assert back.fetchall() == analysed.execute(
        f"SELECT * FROM {tables.MOVEMENTS} ORDER BY trial_id").fetchall()


def test_same_database_same_bytes_and_an_earlier_export_is_replaced(analysed, tmp_path):
    first, second = tmp_path / "a", tmp_path / "b"
    export_parquet(analysed, first)
    export_parquet(analysed, second)
    assert _digests(first) == _digests(second)
    export_parquet(analysed, first)  # over an earlier export: replaced, same files
    assert _digests(first) == _digests(second)
    assert not list(tmp_path.glob(".a.*"))  # no temporary folder left


def test_a_folder_that_is_not_an_export_is_never_replaced(analysed, tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    with pytest.raises(InputError, match="is not a Parquet export"):
        export_parquet(analysed, out)
    assert (out / "notes.txt").read_text() == "keep me"
    with pytest.raises(InputError, match="no trials"):
        export_parquet(duckdb.connect(), tmp_path / "empty")
