"""Per-frame tables as a Parquet dataset beside a database file, behind views.

Expected values come from the in-memory path (plain DuckDB tables, the layout before the
dataset), from the schema's declared columns and types, and from hand computations.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import duckdb
import pandas as pd
import pytest

from pipeline import schema, store, tables
from pipeline.config import Config, FilterConfig
from pipeline.errors import InputError
from pipeline.parquet import export_parquet
from pipeline.runner import content_fingerprint, table_fingerprint
from pipeline.stages.ingest import run_ingest
from pipeline.store import (
    DATASET_TABLES,
    create_tables,
    dataset_paths,
    frame_group,
    frames_folder_of,
    partition_folder,
    write_tables,
)
from tests.stages.test_ingest import GOOD_ROWS, HEADER, make_dataset, motive_text

FRAME_ORDER = "ORDER BY trial_id, frame"


def _frames(con: duckdb.DuckDBPyConnection, table: str = tables.ARM_FRAMES) -> pd.DataFrame:
    return con.execute(f'SELECT * FROM "{table}" {FRAME_ORDER}').df()


def _files(db: Path) -> dict[str, str]:
    """Relative path → sha256 of every file of the database's dataset folder."""
    folder = frames_folder_of(db)
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _kind(con: duckdb.DuckDBPyConnection, name: str) -> str:
    row = con.execute("SELECT table_type FROM information_schema.tables WHERE table_name = ?",
                      [name]).fetchone()
    return row[0]


def _five_trials(root: Path) -> Path:
    """Four good recordings of two participants (two of P02 share a file) and one refused."""
    make_dataset(root, GOOD_ROWS)
    (root / "p02").mkdir(exist_ok=True)
    (root / "p02" / "c.bvh").write_text(motive_text(45, 30.0))
    (root / "p02" / "d.bvh").write_text(motive_text(35, 15.0))
    (root / "manifest.csv").write_text(HEADER + "".join(
        r + "\n" for r in [*GOOD_ROWS, "p02/c.bvh,P02,pickup,s1,t3,1,0.02",
                           "p02/d.bvh,P02,pickup,s1,t3,2,0.02"]))
    return root


@pytest.fixture()
def raw(tmp_path: Path) -> Path:
    return _five_trials(tmp_path / "raw")


def _ingest(raw: Path, db: Path | None, config: Config | None = None, **kw
            ) -> duckdb.DuckDBPyConnection:
    con = duckdb.connect(str(db)) if db is not None else duckdb.connect()
    run_ingest(raw, con, config or Config(), workers=kw.pop("workers", 1), progress=False, **kw)
    return con


def test_a_database_file_keeps_the_frames_as_hive_partitioned_parquet_behind_views(raw, tmp_path):
    memory = _ingest(raw, None)
    db = tmp_path / "db" / "hamp.duckdb"
    db.parent.mkdir()
    con = _ingest(raw, db)
    for name in (tables.ARM_FRAMES, tables.OBJECT_FRAMES):
        assert _kind(memory, name) == "BASE TABLE"
        assert _kind(con, name) == "VIEW"
        declared = [(c.name, c.duckdb_type) for c in schema.table(name).columns]
        assert con.execute(f'SELECT * FROM "{name}" LIMIT 0').description is not None
        got = con.execute("SELECT column_name, data_type FROM information_schema.columns "
                          "WHERE table_name = ? ORDER BY ordinal_position", [name]).fetchall()
        assert got == declared
    pd.testing.assert_frame_equal(_frames(con), _frames(memory))
    assert len(_frames(con)) == 40 + 50 + 45 + 35  # a, b, c, d.bvh; bad.bvh refused
    files = sorted(_files(db))
    # one partition per (task, participant), the trials of a group in one file
    assert [f.rsplit("/", 1)[0] for f in files] == [
        "arm_frames/task=delivery/participant=P01", "arm_frames/task=pickup/participant=P01",
        "arm_frames/task=pickup/participant=P02"]
    assert all(f.rsplit("/", 1)[1].startswith("g0-0-") for f in files)
    # files are named by the sha256 of their bytes
    for path, digest in _files(db).items():
        assert path.endswith(f"-{digest[:16]}.parquet")
    assert {p.name for p in tmp_path.iterdir()} == {"raw", "db"}  # nothing written elsewhere
    assert {p.name for p in db.parent.iterdir()} <= {"hamp.duckdb", "hamp.duckdb.wal",
                                                     "hamp.frames"}


def test_an_empty_dataset_has_typed_views_without_rows(tmp_path):
    con = duckdb.connect(str(tmp_path / "hamp.duckdb"))
    create_tables(con)
    for name in (tables.ARM_FRAMES, tables.OBJECT_FRAMES):
        assert _kind(con, name) == "VIEW"
        assert con.execute(f'SELECT count(*) FROM "{name}"').fetchone() == (0,)
        got = con.execute("SELECT column_name, data_type FROM information_schema.columns "
                          "WHERE table_name = ? ORDER BY ordinal_position", [name]).fetchall()
        assert got == [(c.name, c.duckdb_type) for c in schema.table(name).columns]
        assert dataset_paths(con, name) == []
    assert not frames_folder_of(tmp_path / "hamp.duckdb").exists()


def test_the_same_input_gives_the_same_files_whatever_the_workers(raw, tmp_path):
    one, two = tmp_path / "one" / "a.duckdb", tmp_path / "two" / "b.duckdb"
    one.parent.mkdir()
    two.parent.mkdir()
    _ingest(raw, one).close()
    _ingest(raw, two, workers=2).close()
    assert _files(one) == _files(two) != {}


def test_a_changed_trial_replaces_its_groups_file_and_the_old_one_is_removed(raw, tmp_path):
    db = tmp_path / "hamp.duckdb"
    con = _ingest(raw, db)
    before = _files(db)
    fingerprint = table_fingerprint(con, tables.ARM_FRAMES)
    (raw / "p02" / "c.bvh").write_text(motive_text(60, 25.0))  # shares a file with d.bvh
    summary = run_ingest(raw, con, Config(), workers=1, progress=False)
    assert (summary.n_read, summary.n_unchanged) == (1, 4)
    after = _files(db)
    changed = {p for p in before if p not in after}
    assert [p.split("/")[2] for p in changed] == ["participant=P02"]
    assert len(after) == len(before)  # the old file is gone, the others kept
    assert {p: d for p, d in after.items() if p in before} == \
        {p: d for p, d in before.items() if p not in changed}
    assert table_fingerprint(con, tables.ARM_FRAMES) != fingerprint
    memory = _ingest(raw, None)
    pd.testing.assert_frame_equal(_frames(con), _frames(memory))
    assert len(_frames(con)) == 40 + 50 + 60 + 35  # d.bvh's rows kept from the old file


def test_fingerprint_of_a_view_is_its_file_list_and_follows_the_content(raw, tmp_path):
    db = tmp_path / "hamp.duckdb"
    con = _ingest(raw, db)
    first = table_fingerprint(con, tables.ARM_FRAMES)
    content = content_fingerprint(con, tables.ARM_FRAMES)
    run_ingest(raw, con, Config(), workers=1, progress=False)  # nothing changed
    assert table_fingerprint(con, tables.ARM_FRAMES) == first
    run_ingest(raw, con, Config(filter=FilterConfig(cutoff_hz=5.0)), workers=1, progress=False)
    assert table_fingerprint(con, tables.ARM_FRAMES) != first
    assert content_fingerprint(con, tables.ARM_FRAMES) != content
    # the view's fingerprint reads no row: a listed file that is no Parquet file any more
    # does not change it (only a rewrite under a new name, i.e. new content, does)
    again = table_fingerprint(con, tables.ARM_FRAMES)
    path = frames_folder_of(db) / dataset_paths(con, tables.ARM_FRAMES)[0]
    path.write_bytes(b"not parquet")
    assert table_fingerprint(con, tables.ARM_FRAMES) == again


def test_a_trial_no_longer_named_leaves_its_file(raw, tmp_path):
    db = tmp_path / "hamp.duckdb"
    con = _ingest(raw, db)
    rows = (raw / "manifest.csv").read_text().splitlines()
    (raw / "manifest.csv").write_text("\n".join(r for r in rows if "p02/c.bvh" not in r) + "\n")
    summary = run_ingest(raw, con, Config(), workers=1, progress=False)
    assert summary.n_removed == 1
    assert len([p for p in _files(db) if "participant=P02" in p]) == 1  # d.bvh's, rewritten
    assert len(_frames(con)) == 40 + 50 + 35
    assert con.execute(f"SELECT count(*) FROM {tables.TRIALS}").fetchone() == (4,)
    pd.testing.assert_frame_equal(_frames(con), _frames(_ingest(raw, None)))


def test_crash_leftovers_are_removed_by_the_next_ingest(raw, tmp_path):
    db = tmp_path / "hamp.duckdb"
    _ingest(raw, db).close()
    listed = _files(db)
    folder = frames_folder_of(db)
    orphan = folder / "arm_frames" / "task=pickup" / "participant=P01" / "g0-0-0123.parquet"
    temp = folder / "arm_frames" / "task=x" / "participant=y" / ".g0-0.0123456789ab.tmp"
    temp.parent.mkdir(parents=True)
    for path in (orphan, temp):
        path.write_bytes(b"left by a killed worker")
    con = duckdb.connect(str(db))
    run_ingest(raw, con, Config(), workers=1, progress=False)
    assert _files(db) == listed
    assert not (folder / "arm_frames" / "task=x").exists()


def test_a_killed_ingest_rerun_gives_the_same_tables_and_bytes(analysed_set, tmp_path):
    """``hamp ingest`` killed (SIGKILL) once its first files exist, then rerun."""
    raw = analysed_set["raw"]
    clean, crashed = tmp_path / "clean" / "hamp.duckdb", tmp_path / "crash" / "hamp.duckdb"
    hamp = [sys.executable, "-m", "pipeline", "ingest", "--raw", str(raw), "--workers", "1",
            "--no-progress", "--db"]
    subprocess.run([*hamp, str(clean)], check=True, capture_output=True)
    proc = subprocess.Popen([*hamp, str(crashed)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    folder = frames_folder_of(crashed)
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        if folder.is_dir() and len(list(folder.rglob("*.parquet"))) >= 2:
            break
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, "ingest finished before it was killed"
    subprocess.run([*hamp, str(crashed)], check=True, capture_output=True)
    assert _files(crashed) == _files(clean)
    with duckdb.connect(str(clean), read_only=True) as a, \
            duckdb.connect(str(crashed), read_only=True) as b:
        for name in (*store.INGEST_TABLES,):
            order = FRAME_ORDER if name in DATASET_TABLES else "ORDER BY ALL"
            query = f'SELECT * EXCLUDE (notes) FROM "{name}" {order}' if name == tables.TRIALS \
                else f'SELECT * FROM "{name}" {order}'
            pd.testing.assert_frame_equal(a.execute(query).df(), b.execute(query).df())


def test_a_moved_database_folder_is_read_through_the_store(raw, tmp_path):
    db = tmp_path / "a" / "hamp.duckdb"
    db.parent.mkdir()
    _ingest(raw, db).close()
    with duckdb.connect(str(db), read_only=True) as con:
        expected = _frames(con)
    moved = tmp_path / "b"
    shutil.move(db.parent, moved)
    with duckdb.connect(str(moved / "hamp.duckdb"), read_only=True) as con, \
            pytest.raises(duckdb.IOException):
        _frames(con)  # plain DuckDB: the views still name the old folder
    with store.connect(moved / "hamp.duckdb") as con:  # read-only: temporary views
        pd.testing.assert_frame_equal(_frames(con), expected)
    with store.open_database(moved / "hamp.duckdb"):  # writable: the views are re-pointed
        pass
    with duckdb.connect(str(moved / "hamp.duckdb"), read_only=True) as con:
        pd.testing.assert_frame_equal(_frames(con), expected)
    copy = tmp_path / "c" / "copy.duckdb"
    copy.parent.mkdir()
    store.copy_database(moved / "hamp.duckdb", copy)
    shutil.rmtree(moved)  # the copy reads its own files
    with store.connect(copy) as con:
        pd.testing.assert_frame_equal(_frames(con), expected)


def test_a_database_copied_without_its_frames_folder_is_refused_naming_it(raw, tmp_path):
    db = tmp_path / "a" / "hamp.duckdb"
    db.parent.mkdir()
    _ingest(raw, db).close()
    lone = tmp_path / "b" / "hamp.duckdb"
    lone.parent.mkdir()
    shutil.copyfile(db, lone)  # the file only: its views list files that are not beside it
    for open_it in (store.connect, store.open_database):
        with pytest.raises(InputError) as caught, open_it(lone):
            pass
        message = str(caught.value)
        assert message.startswith(f"{lone}: ") and "\n" not in message
        assert str(tmp_path / "b" / "hamp.frames") in message and ".frames folder" in message
    with store.connect(db) as con:  # the original is untouched and still reads
        assert len(_frames(con)) > 0


def _primitives_frame(trial_ids: list[str], n: int = 3) -> pd.DataFrame:
    rows = [(t, f, f / 100, 1 + (f > 0), f % 2 == 0, True, False, "ΦP" if f % 2 == 0 else "P")
            for t in trial_ids for f in range(n)]
    return pd.DataFrame(rows, columns=list(tables.FRAME_PRIMITIVES_COLUMNS))


def test_a_stage_writes_its_frames_as_parquet_and_replaces_them(raw, tmp_path):
    db = tmp_path / "hamp.duckdb"
    con = _ingest(raw, db)
    ids = [t for (t,) in con.execute(f"SELECT trial_id FROM {tables.TRIALS} "
                                     "WHERE status = 'ok' ORDER BY 1").fetchall()]
    frame = _primitives_frame(ids)
    write_tables(con, {tables.FRAME_PRIMITIVES: frame})
    assert _kind(con, tables.FRAME_PRIMITIVES) == "VIEW"
    got = _frames(con, tables.FRAME_PRIMITIVES)
    assert got["phase"].dtype == "int8" and got["frame"].dtype == "int32"  # TINYINT, INTEGER
    pd.testing.assert_frame_equal(got, frame.astype({"frame": "int32", "phase": "int8"}))
    first = {p for p in _files(db) if p.startswith("frame_primitives/")}
    assert len(first) == 3  # one file per task and participant
    # a failing commit leaves the old view and files, and no new file
    smaller = _primitives_frame(ids[:1])

    def fail(_rows):
        raise RuntimeError("before commit")

    with pytest.raises(RuntimeError):
        write_tables(con, {tables.FRAME_PRIMITIVES: smaller}, before_commit=fail)
    assert {p for p in _files(db) if p.startswith("frame_primitives/")} == first
    write_tables(con, {tables.FRAME_PRIMITIVES: smaller})
    assert len(_frames(con, tables.FRAME_PRIMITIVES)) == 3
    assert len([p for p in _files(db) if p.startswith("frame_primitives/")]) == 1
    write_tables(con, {tables.FRAME_PRIMITIVES: smaller.iloc[:0]})  # no rows: typed, empty
    assert con.execute(f"SELECT count(*) FROM {tables.FRAME_PRIMITIVES}").fetchone() == (0,)
    assert not [p for p in _files(db) if p.startswith("frame_primitives/")]


def test_an_older_database_with_frame_tables_is_read_again_into_the_dataset(raw, tmp_path):
    db = tmp_path / "hamp.duckdb"
    con = duckdb.connect(str(db))
    for name in store.INGEST_TABLES:
        con.execute(schema.table(name).ddl())
    con.execute(f"INSERT INTO {tables.TRIALS} (trial_id, ingest_hash) VALUES ('old', 'x')")
    summary = run_ingest(raw, con, Config(), workers=1, progress=False, prune=True)
    assert summary.n_read == 4 and summary.n_unchanged == 0
    assert _kind(con, tables.ARM_FRAMES) == "VIEW"
    pd.testing.assert_frame_equal(_frames(con), _frames(_ingest(raw, None)))


def test_hostile_partition_values_stay_inside_the_dataset_folder():
    assert partition_folder(None, None) == "task=unknown/participant=unknown"
    assert partition_folder("..", ".") == "task=%2E%2E/participant=%2E"
    assert partition_folder("a/../../b", "x y") == "task=a%2F..%2F..%2Fb/participant=x%20y"
    assert partition_folder("", "P01") == "task=/participant=P01"


def test_a_large_partition_is_split_by_the_leading_bits_of_the_trial_id(monkeypatch):
    monkeypatch.setattr(store, "TRIALS_PER_FILE", 64)
    assert frame_group("f000aaaa", "p", 64) == "p/g0-0"  # fits: one group
    assert frame_group("f000aaaa", "p", 65) == "p/g1-1"  # 0xf000 >> 15 = 1
    assert frame_group("7fffaaaa", "p", 65) == "p/g1-0"
    assert frame_group("f000aaaa", "p", 257) == "p/g3-7"  # 257 / 2**3 <= 64; 0xf000 >> 13
    assert frame_group("2000aaaa", "p", 257) == "p/g3-1"


def test_a_partition_of_large_recordings_is_split_by_their_bytes(monkeypatch):
    monkeypatch.setattr(store, "TRIALS_PER_FILE", 64)
    monkeypatch.setattr(store, "GROUP_RECORDING_BYTES", 256)
    assert frame_group("f000aaaa", "p", 10, 256) == "p/g0-0"  # at the bound: one group
    assert frame_group("f000aaaa", "p", 10, 600) == "p/g2-3"  # 600 / 2**2 <= 256; 0xf000 >> 14
    assert frame_group("f000aaaa", "p", 200, 600) == "p/g2-3"  # both rules give b = 2
    assert frame_group("f000aaaa", "p", 300, 600) == "p/g3-7"  # the count rule: 300 / 8 <= 64


def test_export_parquet_reads_the_views_of_a_database_file(raw, tmp_path):
    db = tmp_path / "hamp.duckdb"
    con = _ingest(raw, db)
    rows = export_parquet(con, tmp_path / "pq")
    assert rows[tables.ARM_FRAMES] == 40 + 50 + 45 + 35
    back = duckdb.sql(f"SELECT * EXCLUDE (task, participant) FROM read_parquet("
                      f"'{tmp_path / 'pq' / 'arm_frames'}/*/*/*.parquet') {FRAME_ORDER}").df()
    pd.testing.assert_frame_equal(back, _frames(con))
    assert os.path.isdir(tmp_path / "pq" / "arm_frames" / "task=pickup" / "participant=P02")
