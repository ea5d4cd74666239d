"""The executors: in-process, local process pool and Dask give what a plain loop gives.

Expected results come from a plain loop over the chunks (``[fn(c, *args) for c in chunks]``);
the in-flight bound (2 × workers chunks) and the number of chunks running at once are
counted from marker files the toy functions write with ``time.monotonic()`` (one clock for
every process of the machine). One two-worker ``LocalCluster`` serves the module; its last
test closes it and checks that its worker processes are gone.
"""

from __future__ import annotations

import ctypes
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import ExitStack, nullcontext
from pathlib import Path
from typing import Any

import psutil
import pytest

from pipeline import executors
from pipeline.cli import main
from pipeline.errors import ConfigError
from pipeline.executors import (
    Executor,
    chunked,
    dask_executor,
    executor_for,
    local_executor,
)

ROOT = Path(__file__).resolve().parents[1]
WORKERS = 2


# ---------------------------------------------------------------- toy functions (picklable)


def squares(chunk: list[int], offset: int) -> list[int]:
    return [x * x + offset for x in chunk]


def slow_first(chunk: list[int], n: int) -> list[int]:
    """Early chunks take longest, so chunks finish in reverse order."""
    time.sleep(0.02 * (n - chunk[0]))
    return list(chunk)


def marked(chunk: list[int], folder: str, pause_s: float) -> list[int]:
    """Writes ``<first>.start`` on entry and ``<first>.span`` (start end) on exit."""
    start = time.monotonic()
    Path(folder, f"{chunk[0]}.start").write_text("", encoding="utf-8")
    time.sleep(pause_s)
    Path(folder, f"{chunk[0]}.span").write_text(f"{start} {time.monotonic()}",
                                                encoding="utf-8")
    return [os.getpid()]


def failing(chunk: list[int]) -> list[int]:
    if 7 in chunk:
        raise ValueError(f"task 7 is bad (chunk {chunk})")
    return list(chunk)


def sleepy(chunk: list[int], seconds: float) -> list[int]:
    """Chunk 0 returns at once, every other sleeps ``seconds``."""
    if chunk[0] != 0:
        time.sleep(seconds)
    return [os.getpid()]


# ---------------------------------------------------------------- fixtures


class Cluster:
    """The module's Dask executor and the pids of its worker processes."""

    def __init__(self) -> None:
        self.stack = ExitStack()
        self.executor: Executor = self.stack.enter_context(dask_executor(None, WORKERS))
        self.pids = {p for chunk in self.executor.map_chunks(
            _pid_after, [[i] for i in range(8)]) for p in chunk}


def _pid_after(chunk: list[int]) -> list[int]:
    time.sleep(0.1)  # long enough for both workers to take chunks
    return [os.getpid()]


@pytest.fixture(scope="module")
def cluster() -> Iterator[Cluster]:
    made = Cluster()
    yield made
    made.stack.close()


@pytest.fixture(params=["in-process", "pool", "dask"])
def executor(request: pytest.FixtureRequest) -> Iterator[Executor]:
    if request.param == "dask":
        yield request.getfixturevalue("cluster").executor
        return
    with local_executor(1 if request.param == "in-process" else WORKERS) as made:
        yield made


def _spans(folder: Path) -> list[tuple[float, float]]:
    return [tuple(map(float, p.read_text(encoding="utf-8").split()))  # type: ignore[misc]
            for p in folder.glob("*.span")]


def _most_at_once(spans: list[tuple[float, float]]) -> int:
    """Largest number of intervals that overlap (sweep over starts and ends)."""
    events = sorted([(s, 1) for s, _ in spans] + [(e, -1) for _, e in spans])
    running = most = 0
    for _, step in events:
        running += step
        most = max(most, running)
    return most


def _alive(pids: set[int], seconds: float) -> set[int]:
    """The pids still running (not zombies) ``seconds`` from now at the latest."""
    deadline = time.monotonic() + seconds
    while True:
        alive = set()
        for pid in pids:
            try:
                p = psutil.Process(pid)
                if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                    alive.add(pid)
            except psutil.NoSuchProcess:
                continue
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.05)


def _children() -> set[int]:
    """This process's child processes but multiprocessing's resource tracker."""
    return {p.pid for p in psutil.Process().children(recursive=True)
            if "resource_tracker" not in " ".join(p.cmdline())}


def _pool_pids(before: set[int]) -> set[int]:
    """The children started since ``before`` (by pid: a Dask worker of the module's cluster
    is not recognisable by its command line where setproctitle is not installed)."""
    return _children() - before


# ---------------------------------------------------------------- chunked


@pytest.mark.parametrize(("n", "workers", "size"), [
    (0, 2, 1), (1, 4, 1), (7, 2, 1), (8, 2, 1), (16, 2, 2), (100, 2, 12), (128, 2, 16),
    (1000, 2, 16), (1000, 1, 16), (40, 0, 10)])
def test_chunks_are_consecutive_and_of_the_rule_size(n, workers, size) -> None:
    # size by hand: max(1, min(16, n // (4 workers))); workers 0 counts as 1
    items = list(range(n))
    chunks = chunked(items, workers)
    assert [x for c in chunks for x in c] == items
    assert all(len(c) == size for c in chunks[:-1])
    assert not chunks or 1 <= len(chunks[-1]) <= size


def test_chunk_size_is_capped_by_max_size() -> None:
    assert [len(c) for c in chunked(list(range(100)), 1, max_size=30)] == [25, 25, 25, 25]
    assert [len(c) for c in chunked(list(range(10)), 1, max_size=4)] == [2, 2, 2, 2, 2]


# ---------------------------------------------------------------- every executor


def test_results_equal_a_plain_loop(executor) -> None:
    chunks = chunked(list(range(37)), 2)
    expected = [[x * x + 5 for x in c] for c in chunks]
    assert list(executor.map_chunks(squares, chunks, 5)) == expected


def test_results_come_in_chunk_order_whatever_order_chunks_finish(executor) -> None:
    chunks = [[i] for i in range(10)]
    assert list(executor.map_chunks(slow_first, chunks, 10)) == chunks


def test_no_chunks_give_no_results(executor) -> None:
    assert list(executor.map_chunks(squares, [], 0)) == []


def test_at_most_two_chunks_per_worker_in_flight(executor, tmp_path) -> None:
    chunks = [[i] for i in range(16)]
    ahead = []
    for i, _ in enumerate(executor.map_chunks(marked, chunks, str(tmp_path), 0.01)):
        time.sleep(0.1)  # the workers run ahead as far as the executor lets them
        ahead.append(len(list(tmp_path.glob("*.start"))) - i)  # started, not yet consumed
    bound = 2 * executor.workers
    assert max(ahead) <= bound, ahead
    if executor.workers > 1:
        assert max(ahead) > 1, ahead  # chunks did run ahead of the consumer
    assert _most_at_once(_spans(tmp_path)) <= executor.workers


def test_a_worker_exception_is_raised_with_its_message(executor) -> None:
    chunks = [[i, i + 1] for i in range(0, 20, 2)]
    with pytest.raises(ValueError, match=r"task 7 is bad \(chunk \[6, 7\]\)"):
        list(executor.map_chunks(failing, chunks))
    # the executor still works after a failed map
    assert list(executor.map_chunks(squares, [[1], [2], [3]], 0)) == [[1], [4], [9]]


# ---------------------------------------------------------------- local pool


def test_one_worker_runs_in_this_process() -> None:
    with local_executor(1) as ex:
        assert ex.workers == 1
        assert list(ex.map_chunks(sleepy, [[0], [1]], 0.0)) == [[os.getpid()]] * 2


def test_the_pool_runs_in_other_processes() -> None:
    with local_executor(WORKERS) as ex:
        assert ex.workers == WORKERS
        pids = {p for c in ex.map_chunks(_pid_after, [[i] for i in range(8)]) for p in c}
    assert os.getpid() not in pids
    assert len(pids) == WORKERS


def test_the_pool_ends_with_its_map() -> None:
    before = _children()
    with local_executor(WORKERS) as ex:
        results = ex.map_chunks(sleepy, [[i] for i in range(4)], 0.2)
        next(results)
        pids = _pool_pids(before)
        assert len(pids) == WORKERS
        assert len(list(results)) == 3  # the rest of the map
        assert _alive(pids, 0.0) == set()  # joined at the end of the map, no idle workers
        assert [len(c) for c in ex.map_chunks(_pid_after, [[1], [2]])] == [1, 1]  # a new pool


def test_closing_the_map_early_stops_the_pool_workers() -> None:
    before = _children()
    started = time.monotonic()
    with local_executor(WORKERS) as ex:
        results = ex.map_chunks(sleepy, [[i] for i in range(8)], 60.0)
        next(results)
        pids = _pool_pids(before)
        assert len(pids) == WORKERS
        results.close()
        assert _alive(pids, 5.0) == set()
    assert time.monotonic() - started < 15.0  # not the 60 s of a busy chunk


def test_an_exception_in_the_block_stops_the_pool_workers() -> None:
    before = _children()
    started = time.monotonic()
    with pytest.raises(RuntimeError, match="consumer failed"), local_executor(WORKERS) as ex:
        results = ex.map_chunks(sleepy, [[i] for i in range(8)], 60.0)
        next(results)
        pids = _pool_pids(before)
        raise RuntimeError("consumer failed")
    assert len(pids) == WORKERS
    assert _alive(pids, 5.0) == set()
    assert time.monotonic() - started < 15.0


_SIGNALLED = """
import os, signal, sys
from tests.test_executors import sleepy
from pipeline.executors import local_executor

signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))
try:
    with local_executor(2) as ex:  # one worker busy, one idle when the signal comes
        for _ in ex.map_chunks(sleepy, [[0], [1]], 60.0):
            print("ready", flush=True)
except KeyboardInterrupt:
    sys.exit(130)
"""


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 128 + signal.SIGTERM),
                                              (signal.SIGINT, 130)], ids=["SIGTERM", "SIGINT"])
def test_a_signal_to_the_driver_stops_the_pool_workers(signum, code) -> None:
    # SIGINT goes to the whole process group, as Ctrl-C does; SIGTERM to the driver only
    process = subprocess.Popen([sys.executable, "-c", _SIGNALLED], cwd=ROOT,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               start_new_session=True)
    try:
        assert process.stdout is not None
        assert process.stdout.readline() == b"ready\n"
        pids = {p.pid for p in psutil.Process(process.pid).children()}
        assert len(pids) == WORKERS
        if signum == signal.SIGINT:
            os.killpg(process.pid, signum)
        else:
            process.send_signal(signum)
        _, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == code, err
    assert b"Traceback" not in err, err.decode()
    assert _alive(pids, 5.0) == set()


def worker_signals(chunk: list[int]) -> list[tuple[object, object, int]]:
    """This process's SIGINT and SIGTERM handlers and its parent-death signal (Linux)."""
    libc = ctypes.CDLL(None, use_errno=True)
    death = ctypes.c_int(0)
    libc.prctl(2, ctypes.byref(death), 0, 0, 0)  # PR_GET_PDEATHSIG (linux/prctl.h)
    return [(signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM), death.value)]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prctl is Linux only")
def test_pool_workers_ignore_sigint_and_die_with_their_parent() -> None:
    # a driver SIGTERM handler (as the command line installs) must not be inherited
    previous = signal.signal(signal.SIGTERM, lambda *_: None)
    try:
        with local_executor(WORKERS) as ex:
            got = [r for c in ex.map_chunks(worker_signals, [[0], [1], [2]]) for r in c]
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert got == [(signal.SIG_IGN, signal.SIG_DFL, signal.SIGTERM)] * 3


def test_pool_workers_end_when_the_driver_is_killed() -> None:
    process = subprocess.Popen([sys.executable, "-c", _SIGNALLED], cwd=ROOT,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        assert process.stdout is not None
        assert process.stdout.readline() == b"ready\n"
        pids = {p.pid for p in psutil.Process(process.pid).children()}
        assert len(pids) == WORKERS
        process.kill()  # SIGKILL: nothing of the driver runs, the kernel tells the workers
        process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert _alive(pids, 5.0) == set()


# ---------------------------------------------------------------- Dask


def test_the_local_cluster_has_two_worker_processes(cluster) -> None:
    assert cluster.executor.workers == WORKERS
    assert len(cluster.pids) == WORKERS
    assert os.getpid() not in cluster.pids


def test_an_unreachable_scheduler_is_one_line_naming_it() -> None:
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    started = time.monotonic()
    with pytest.raises(ConfigError) as caught, \
            dask_executor(address, 2, connect_timeout_s=0.5):
        pass
    assert time.monotonic() - started < 10.0
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(f"--scheduler {address}: no Dask scheduler answered within 0.5 s")


def test_a_malformed_scheduler_address_is_one_line() -> None:
    with pytest.raises(ConfigError, match=r"^--scheduler nonsense::x: no Dask scheduler"), \
            dask_executor("nonsense::x", 2, connect_timeout_s=0.5):
        pass


def test_closing_a_dask_map_early_cancels_the_queued_chunks(cluster, tmp_path) -> None:
    results = cluster.executor.map_chunks(marked, [[i] for i in range(40)], str(tmp_path), 0.2)
    next(results)
    results.close()
    time.sleep(1.0)  # time for about 10 more chunks had they not been cancelled
    assert len(list(tmp_path.glob("*.start"))) <= 2 * WORKERS + WORKERS


class _DoneFuture:
    def __init__(self, value: Any) -> None:
        self.value = value

    def result(self) -> Any:
        return self.value


class _GrowingClient:
    """A stand-in ``distributed.Client`` whose cluster gains workers while a map runs."""

    status = "running"

    def __init__(self) -> None:
        self.threads, self.submitted = 1, 0

    def nthreads(self) -> dict[str, int]:
        return {f"worker-{i}": 1 for i in range(self.threads)}

    def submit(self, fn: Any, chunk: list[int], *args: Any, pure: bool) -> _DoneFuture:
        self.submitted += 1
        return _DoneFuture(fn(chunk, *args))


def test_the_dask_bound_grows_with_the_cluster() -> None:
    client = _GrowingClient()
    in_flight = []
    for i, _ in enumerate(executors._Dask(client).map_chunks(squares, [[i] for i in range(20)], 0)):
        in_flight.append(client.submitted - i)  # submitted, not yet consumed
        if i == 3:
            client.threads = 3  # jobs that started late
    assert in_flight[:4] == [2, 2, 2, 2]  # 2 x 1 worker
    assert max(in_flight) == 6  # 2 x 3 workers once they are there


# ---------------------------------------------------------------- the command line, end to end


def _run_tables(db: Path) -> dict[str, str]:
    """Content fingerprint of every table and view of a database (row order ignored)."""
    from pipeline.runner import content_fingerprint
    from pipeline.store import connect

    with connect(db) as con:
        names = [n for (n,) in con.execute(
            "SELECT table_name FROM information_schema.tables ORDER BY table_name").fetchall()]
        return {n: content_fingerprint(con, n) for n in names
                if n not in ("run_config", "stage_runs")}  # times and paths of the run


def test_hamp_run_on_the_dask_cluster_gives_the_local_pools_tables_and_model(
        cluster, analysed_set, tmp_path) -> None:
    address = cluster.executor.client.scheduler.address  # type: ignore[attr-defined]
    runs = {"local": ["--workers", "2"], "dask": ["--executor", "dask", "--scheduler", address]}
    out = {}
    for name, flags in runs.items():
        db, model = tmp_path / name / "hamp.duckdb", tmp_path / name / "model.json"
        assert main(["run", "--raw", str(analysed_set["raw"]), "--db", str(db), "--model",
                     str(model), "--no-progress", *flags]) == 0
        files = sorted(p.relative_to(db.parent).as_posix()
                       for p in (tmp_path / name / "hamp.frames").rglob("*.parquet"))
        document = json.loads(model.read_text(encoding="utf-8").replace(str(db), "DB"))
        document.pop("created")  # the export's time
        out[name] = (_run_tables(db), document, files)
    assert out["dask"][0] == out["local"][0]  # every table, frames read through the views
    assert out["dask"][2] == out["local"][2]  # the same Parquet files (content-named)
    assert out["dask"][1] == out["local"][1]  # content_sha256 included


def test_the_local_cluster_shuts_down_with_its_context(cluster) -> None:
    # last Dask test of the module: the fixture's cluster is closed here
    assert _alive(cluster.pids, 0.0) == cluster.pids
    cluster.stack.close()
    assert _alive(cluster.pids, 10.0) == set()


# ---------------------------------------------------------------- by name


def test_executor_for_names_the_local_and_dask_executors(monkeypatch) -> None:
    made: list[tuple[str | None, int]] = []

    def fake_dask(scheduler: str | None, workers: int) -> Any:
        made.append((scheduler, workers))
        return nullcontext("dask")

    monkeypatch.setattr(executors, "dask_executor", fake_dask)
    with executor_for("dask", None, 0) as ex:
        assert ex == "dask"
    with executor_for("dask", "tcp://h:8786", 3):
        pass
    assert made == [(None, os.cpu_count() or 1), ("tcp://h:8786", 3)]
    with executor_for("local", None, 1) as ex:
        assert ex.workers == 1
    with executor_for("local", None, 0) as ex:  # 0: one per CPU
        assert ex.workers == (os.cpu_count() or 1)


@pytest.mark.parametrize(("kind", "scheduler", "message"), [
    ("ray", None, "executor: unknown 'ray' (known: local, dask)"),
    ("local", "tcp://h:8786", "--scheduler tcp://h:8786 needs --executor dask")])
def test_executor_for_refuses_a_bad_combination(kind, scheduler, message) -> None:
    with pytest.raises(ConfigError) as caught:
        executor_for(kind, scheduler, 2)
    assert str(caught.value) == message


# ---------------------------------------------------------------- command line


@pytest.mark.parametrize("command", ["run", "ingest"])
def test_scheduler_without_dask_executor_is_refused_before_anything(tmp_path, capsys,
                                                                    command) -> None:
    db = tmp_path / "sub" / "hamp.duckdb"
    args = [command, "--raw", str(tmp_path / "raw"), "--db", str(db),
            "--scheduler", "tcp://127.0.0.1:8786"]
    if command == "run":
        args += ["--model", str(tmp_path / "model.json")]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err == (f"hamp {command}: error: --scheduler tcp://127.0.0.1:8786 needs "
                   "--executor dask\n")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", ["run", "ingest"])
def test_the_executor_flags_are_parsed(command) -> None:
    from pipeline.cli import build_parser

    args = build_parser().parse_args([command])
    assert (args.executor, args.scheduler) == ("local", None)
    args = build_parser().parse_args([command, "--executor", "dask", "--scheduler",
                                      "tcp://h:8786", "--workers", "3"])
    assert (args.executor, args.scheduler, args.workers) == ("dask", "tcp://h:8786", 3)
    for kind in executors.EXECUTORS:  # every executor executor_for knows can be named
        assert build_parser().parse_args([command, "--executor", kind]).executor == kind
    with pytest.raises(SystemExit):
        build_parser().parse_args([command, "--executor", "ray"])
