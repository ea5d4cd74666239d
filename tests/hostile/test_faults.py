"""Faults around a run: a locked, corrupt or foreign database, a full disk, signals.

What each must give (the command line's documented behaviour): one line on stderr,
``hamp <command>: error: …``, exit 2, no traceback, and the database and model as they
were; an unexpected exception one line ``internal error: …; rerun with --debug`` and exit
1 (the traceback only with ``--debug``). Pool workers end with their parent: after SIGTERM,
SIGINT or SIGKILL of ``hamp run`` during ingest none is left 5 s later. Temporary files of
interrupted atomic writes (``.{name}.{12 hex}.tmp``) beside the model and the database are
removed by the next run.
"""

from __future__ import annotations

import errno
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import duckdb
import psutil
import pytest

from pipeline import runner, store
from pipeline.cli import main
from pipeline.io import files
from tests.hostile.test_manifest import copy_set, one_error_line, sha256_of, table_digests

ROOT = Path(__file__).resolve().parents[2]
HAMP = [sys.executable, "-m", "pipeline"]


@pytest.fixture
def work(analysed_set, tmp_path) -> dict[str, Any]:
    return copy_set(analysed_set, tmp_path)


def run_args(work: dict[str, Any], *extra: str) -> list[str]:
    return ["run", "--raw", str(work["raw"]), "--db", str(work["db"]), "--model",
            str(work["model"]), "--workers", "1", "--no-progress", *extra]


def assert_unchanged(work: dict[str, Any]) -> None:
    assert table_digests(work["db"]) == work["tables"]
    assert sha256_of(work["model"]) == work["model_sha"]


# ---------------------------------------------------------------- the database lock


@pytest.mark.parametrize("read_only", [True, False], ids=["notebook-reading", "writer"])
@pytest.mark.parametrize("command", ["run", "export", "ingest"])
def test_a_database_held_by_another_process_is_one_line_naming_its_pid(
        work, capsys, read_only, command) -> None:
    holder = subprocess.Popen(
        [sys.executable, "-c", "import duckdb, sys\n"
         f"con = duckdb.connect(sys.argv[1], read_only={read_only})\n"
         "print('held', flush=True)\nsys.stdin.read()\n", str(work["db"])],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        args = {"run": run_args(work),
                "export": ["export", "--db", str(work["db"]), "--model", str(work["model"])],
                "ingest": ["ingest", "--raw", str(work["raw"]), "--db", str(work["db"]),
                           "--no-progress"]}[command]
        code = main(args)
        err = capsys.readouterr().err
    finally:
        holder.communicate("", timeout=30)
    if command == "export" and read_only:  # two readers share the file
        assert code == 0
        return
    assert code == 2
    line = one_error_line(err)
    assert line.startswith(f"hamp {command}: error: {work['db']}: the database is in use by "
                           f"another process (PID {holder.pid}, ")
    assert line.endswith("): close its connection (a notebook, another hamp command) and "
                         "retry; nothing was changed")
    assert_unchanged(work)


def test_a_second_hamp_run_is_refused_while_the_first_ingests(work, capsys) -> None:
    fresh = work["tmp"] / "fresh.duckdb"
    first = subprocess.Popen(
        [*HAMP, "run", "--raw", str(work["raw"]), "--db", str(fresh), "--model",
         str(work["tmp"] / "fresh.json"), "--workers", "2", "--no-progress"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        workers = _pool_workers(first, 2)
        code = main(["run", "--raw", str(work["raw"]), "--db", str(fresh), "--model",
                     str(work["tmp"] / "second.json"), "--workers", "1", "--no-progress"])
        line = one_error_line(capsys.readouterr().err)
        assert first.poll() is None, "the first run ended before the second one started"
    finally:
        first.kill()  # the parent dies: its workers must follow
        first.wait(timeout=30)
    assert code == 2 and f"in use by another process (PID {first.pid}, " in line
    assert not (work["tmp"] / "second.json").exists()
    assert _alive_after(workers, 5.0) == []


# ---------------------------------------------------------------- corrupt or foreign --db


def _corrupt_header(data: bytes) -> bytes:
    return data[:4096] + b"\x17" * 4096 + data[8192:]  # the first database header block


@pytest.mark.parametrize(("make", "reason"), [
    (lambda db: b"path,x\n1,2\n" * 100, "not a DuckDB database (no DuckDB header)"),
    (lambda db: b"SQLite format 3\x00" + bytes(4096), "not a DuckDB database (no DuckDB header)"),
    (lambda db: b"", "not a DuckDB database (an empty file)"),
    (lambda db: _corrupt_header(db), "not a readable DuckDB database (IO Error: Corrupt database "
                                     "file: computed checksum "),
    (lambda db: db[: len(db) // 2], "not a readable DuckDB database (IO Error: Could not read "
                                    "enough bytes from file "),
], ids=["csv", "sqlite", "empty", "bad-checksum", "truncated"])
def test_a_corrupt_or_foreign_db_is_one_line_and_left_as_it_is(work, capsys, make,
                                                               reason) -> None:
    bad = work["tmp"] / "bad.duckdb"
    content = make(work["db"].read_bytes())
    bad.write_bytes(content)
    code = main(["run", "--raw", str(work["raw"]), "--db", str(bad), "--model",
                 str(work["model"]), "--workers", "1", "--no-progress"])
    line = one_error_line(capsys.readouterr().err)
    assert code == 2 and line.startswith(f"hamp run: error: {bad}: {reason}")
    assert bad.read_bytes() == content
    assert sha256_of(work["model"]) == work["model_sha"]
    assert not bad.with_name("bad.duckdb.wal").exists()


def test_a_foreign_db_is_refused_by_export_too(work, capsys) -> None:
    bad = work["tmp"] / "bad.duckdb"
    bad.write_bytes(b"SQLite format 3\x00" + bytes(4096))
    assert main(["export", "--db", str(bad), "--model", str(work["model"])]) == 2
    assert one_error_line(capsys.readouterr().err) == (
        f"hamp export: error: {bad}: not a DuckDB database (no DuckDB header); nothing was "
        "changed; give another --db or move the file away")


# ---------------------------------------------------------------- a full disk


def test_disk_full_while_writing_the_model_keeps_the_old_model(work, capsys,
                                                               monkeypatch) -> None:
    def no_space(fd: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(files.os, "fsync", no_space)  # the model's write_atomic
    code = main(run_args(work))
    line = one_error_line(capsys.readouterr().err)
    assert code == 2
    assert line == (f"hamp run: error: {work['model']}: disk full (No space left on device): "
                    "the model file was not replaced; free some space and rerun")
    assert sha256_of(work["model"]) == work["model_sha"]
    assert [p.name for p in work["tmp"].iterdir() if p.name.endswith(".tmp")] == []


def test_disk_full_elsewhere_is_one_line_too(work, capsys, monkeypatch) -> None:
    """An ENOSPC the toolkit does not expect (here: from the runner) is still one line."""
    def no_space(*args: Any, **kwargs: Any) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(work["tmp"] / "x"))

    monkeypatch.setattr(runner, "store_run_config", no_space)
    assert main(run_args(work)) == 2
    assert one_error_line(capsys.readouterr().err) == (
        f"hamp run: error: {work['tmp'] / 'x'}: No space left on device; the file being "
        "written was not replaced")


@pytest.fixture
def small_tmpfs(tmp_path):
    """A 24 MB tmpfs (root only; skipped where ``mount`` is not allowed)."""
    mount = tmp_path / "tmpfs"
    mount.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a tmpfs needs root")
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=24m", "tmpfs", str(mount)],
                          capture_output=True, check=False)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs: {done.stderr.decode().strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def _fill(folder: Path) -> Path:
    """Fill the file system of ``folder`` to the last page; return the filler file."""
    filler = folder / "filler"
    with filler.open("wb", buffering=0) as handle:
        for size in (1 << 20, 4096, 1):
            try:
                while True:
                    handle.write(b"\0" * size)
            except OSError as exc:
                assert exc.errno == errno.ENOSPC
    return filler


def test_a_commit_failing_on_a_full_disk_raises_that_error(work, small_tmpfs) -> None:
    """DuckDB ends the transaction when COMMIT fails; the store must not hide the error
    under a second one ("cannot rollback - no transaction is active")."""
    db = small_tmpfs / "hamp.duckdb"
    store.copy_database(work["db"], db)
    with duckdb.connect(str(db)) as con:
        movements = con.execute("SELECT * FROM movements").df()
        _fill(small_tmpfs)
        with pytest.raises(duckdb.Error, match="No space left on device"):
            store.write_tables(con, {"movements": movements})


def test_disk_full_in_duckdb_rolls_back_and_is_one_line(work, capsys, small_tmpfs) -> None:
    db, model = small_tmpfs / "hamp.duckdb", small_tmpfs / "model.json"
    store.copy_database(work["db"], db)
    shutil.copyfile(work["model"], model)
    filler = _fill(small_tmpfs)
    code = main(["run", "--raw", str(work["raw"]), "--db", str(db), "--model", str(model),
                 "--workers", "1", "--no-progress", "--force"])
    line = one_error_line(capsys.readouterr().err)
    filler.unlink()
    assert code == 2 and line == (f"hamp run: error: {db}: disk full (No space left on "
                                  "device): the transaction was rolled back; free some "
                                  "space and rerun")
    assert sha256_of(model) == work["model_sha"]
    after = table_digests(db)
    analysis = {n for n in after if n not in ("run_config", "stage_runs")}
    assert {n: after[n] for n in analysis} == {n: work["tables"][n] for n in analysis}
    assert main(["run", "--raw", str(work["raw"]), "--db", str(db), "--model", str(model),
                 "--workers", "1", "--no-progress"]) == 0


# ---------------------------------------------------------------- unexpected exceptions


def test_an_internal_error_is_one_line_and_the_traceback_needs_debug(work, capsys,
                                                                      monkeypatch) -> None:
    def broken(*args: Any, **kwargs: Any) -> None:
        raise RuntimeError("boom\nsecond line")

    monkeypatch.setattr(runner, "run_stages", broken)
    assert main(run_args(work)) == 1
    assert one_error_line(capsys.readouterr().err) == (
        "hamp run: internal error: RuntimeError: boom\\nsecond line; rerun with --debug for "
        "the traceback")
    with pytest.raises(RuntimeError, match="boom"):
        main(["--debug", *run_args(work)])


# ---------------------------------------------------------------- signals and workers


def _pool_workers(process: subprocess.Popen[bytes], n: int, timeout: float = 120.0
                  ) -> list[psutil.Process]:
    """The ``n`` pool workers of a running ``hamp run`` (waits until they are there)."""
    parent = psutil.Process(process.pid)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        children = parent.children(recursive=True)
        if len(children) >= n:
            return children
        assert process.poll() is None, "hamp run ended before its pool started"
        time.sleep(0.01)
    raise AssertionError(f"no {n} pool workers after {timeout} s")


def _alive_after(processes: list[psutil.Process], seconds: float) -> list[int]:
    """Pids of the processes still running (not zombies) ``seconds`` from now at the latest."""
    deadline = time.monotonic() + seconds
    while True:
        alive = []
        for p in processes:
            try:
                if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                    alive.append(p.pid)
            except psutil.NoSuchProcess:
                continue
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.05)


@pytest.mark.parametrize(("signum", "exit_code"), [
    (signal.SIGTERM, 128 + signal.SIGTERM), (signal.SIGINT, 130),
    (signal.SIGKILL, -signal.SIGKILL)], ids=["SIGTERM", "SIGINT", "SIGKILL"])
def test_no_pool_worker_outlives_hamp_run(work, signum, exit_code) -> None:
    db = work["tmp"] / "fresh.duckdb"
    process = subprocess.Popen(
        [*HAMP, "run", "--raw", str(work["raw"]), "--db", str(db), "--model",
         str(work["tmp"] / "fresh.json"), "--workers", "2", "--no-progress"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        workers = _pool_workers(process, 2)
        process.send_signal(signum)
        _, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == exit_code, err
    assert b"Traceback" not in err
    assert _alive_after(workers, 5.0) == []
    if signum == signal.SIGTERM:  # the interrupted run resumes
        assert main(["run", "--raw", str(work["raw"]), "--db", str(db), "--model",
                     str(work["tmp"] / "fresh.json"), "--workers", "1", "--no-progress"]) == 0
        fresh = table_digests(db)
        assert {n: fresh[n] for n in ("trials", "arm_frames", "movements")} == {
            n: work["tables"][n] for n in ("trials", "arm_frames", "movements")}


# ---------------------------------------------------------------- left-over temp files


def test_temp_files_of_interrupted_writes_are_removed_by_the_next_run(work) -> None:
    stale = [work["model"].with_name(".model.json.0123456789ab.tmp"),
             work["db"].with_name(".hamp.duckdb.abcdef012345.tmp")]
    kept = [work["model"].with_name(".model.json.notours.tmp"),
            work["model"].with_name("model.json.0123456789ab.tmp"),
            work["model"].with_name(".other.json.0123456789ab.tmp")]
    for path in stale + kept:
        path.write_text("{", encoding="utf-8")
    assert main(run_args(work)) == 0
    assert [p.exists() for p in stale] == [False, False]
    assert [p.exists() for p in kept] == [True, True, True]


def test_a_write_interrupted_by_a_signal_leaves_no_temp_file(tmp_path, monkeypatch) -> None:
    target = tmp_path / "model.json"

    def interrupted(fd: int) -> None:
        raise SystemExit(128 + signal.SIGTERM)  # what the SIGTERM handler raises

    monkeypatch.setattr(files.os, "fsync", interrupted)
    with pytest.raises(SystemExit):
        files.write_atomic(target, "{}")
    assert list(tmp_path.iterdir()) == []
