"""Executors: run a module-level function over chunks of work, here or on a Dask cluster.

An :class:`Executor` maps ``fn(chunk, *args)`` over chunks and yields the results in chunk
order, with at most ``2 × workers`` chunks in flight, so the driver's memory stays bounded
by a few chunks whatever the size of the data set. When the consumer stops early (an
exception, ``close()`` of the iterator, SIGTERM turned into ``SystemExit``) the queued chunks
are cancelled and the workers stopped.

- :func:`local_executor`: in this process (one worker), or a process pool whose workers
  ignore SIGINT (the driver stops them), get SIGTERM when the driver dies (Linux
  ``PR_SET_PDEATHSIG``) and are terminated when the driver stops for any reason.
- :func:`dask_executor`: a ``distributed`` client of a running scheduler, or of a
  ``LocalCluster`` of worker processes started and closed with the context.
- :func:`chunked`: the chunks of a list of tasks for a number of workers.
- :func:`executor_for`: one of them by name, as ``hamp run --executor`` gives it.

docs/cluster.md tells how to run on a cluster and where the data must live.

``fn`` must be importable by the workers (a module-level function of ``pipeline``); its
arguments and results cross process boundaries by pickling, so they should be small.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
from collections import deque
from collections.abc import Callable, Generator, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import AbstractContextManager as ContextManager
from contextlib import contextmanager
from typing import Any, Protocol, TypeVar

from pipeline.errors import ConfigError, printable

T = TypeVar("T")
R = TypeVar("R")

#: chunks in flight per worker: one computing, one queued, so no worker waits for the driver
IN_FLIGHT_PER_WORKER = 2
#: largest chunk :func:`chunked` makes (fewer round trips per task; smaller memory peaks)
MAX_CHUNK = 16
#: seconds :func:`dask_executor` waits for a scheduler to answer
CONNECT_TIMEOUT_S = 10.0
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


class Executor(Protocol):
    """Runs ``fn(chunk, *args)`` for every chunk; ``workers`` chunks at a time at most."""

    @property
    def workers(self) -> int:
        """How many chunks the executor computes at once."""
        ...

    def map_chunks(self, fn: Callable[..., list[R]], chunks: Sequence[list[T]],
                   *args: Any) -> Generator[list[R]]:
        """``fn(chunk, *args)`` for every chunk, results yielded in chunk order.

        At most ``2 × workers`` chunks in flight (memory bounded); when the consumer stops
        early (exception, ``close()``, SIGTERM) queued work is cancelled and workers stop.
        """
        ...


def chunked(items: Sequence[T], workers: int, max_size: int = MAX_CHUNK) -> list[list[T]]:
    """``items`` in consecutive chunks, about four per worker, at most ``max_size`` long.

    Size ``max(1, min(max_size, len(items) // (4 × workers)))``: enough chunks to balance
    the workers' load, few enough round trips per task.
    """
    size = max(1, min(max_size, len(items) // (4 * max(1, workers))))
    return [list(items[i:i + size]) for i in range(0, len(items), size)]


# ---------------------------------------------------------------- local: here or a pool


class _InProcess:
    """One worker: every chunk computed in this process when the consumer asks for it."""

    workers = 1

    def map_chunks(self, fn: Callable[..., list[R]], chunks: Sequence[list[T]],
                   *args: Any) -> Generator[list[R]]:
        for chunk in chunks:
            yield fn(chunk, *args)


def _die_with_parent() -> None:
    """Ask the kernel to send this process SIGTERM when its parent dies (Linux only)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - no prctl in this libc
        pass


def _worker_init(parent_pid: int) -> None:
    """Set up a pool worker: SIGINT ignored, default SIGTERM, dies with its parent.

    Ctrl-C reaches the whole process group; the parent then stops the workers itself, so
    they print no traceback of their own. The parent's SIGTERM handler (inherited through
    ``fork``) is reset. When the parent died before ``prctl`` took effect, exit at once.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent()
    if os.getppid() != parent_pid:
        os._exit(1)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel the queued chunks and terminate the pool's workers now (no waiting)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5)


class _Pool:
    """``workers`` processes, started by a map of more than one chunk and ended with it."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None
        self._open = 0  # maps started and not finished

    def map_chunks(self, fn: Callable[..., list[R]], chunks: Sequence[list[T]],
                   *args: Any) -> Generator[list[R]]:
        if len(chunks) <= 1:  # no pool start-up for a single chunk
            yield from _InProcess().map_chunks(fn, chunks, *args)
            return
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                             initializer=_worker_init,
                                             initargs=(os.getpid(),))
        pool = self._pool
        self._open += 1
        in_flight: deque[Future[list[R]]] = deque()
        try:
            for chunk in chunks:
                in_flight.append(pool.submit(fn, chunk, *args))
                if len(in_flight) >= IN_FLIGHT_PER_WORKER * self.workers:
                    yield in_flight.popleft().result()
            while in_flight:
                yield in_flight.popleft().result()
        except BaseException:  # GeneratorExit (close), SystemExit (SIGTERM), Ctrl-C, errors
            self._open -= 1
            self.stop()
            raise
        self._open -= 1
        if not self._open:  # no idle workers holding memory between maps
            self.close()

    def stop(self) -> None:
        """Terminate the workers now; a later map starts a new pool."""
        if self._pool is not None:
            _stop(self._pool)
            self._pool = None

    def close(self) -> None:
        """Shut the pool down: wait for idle workers, terminate them if a map is unfinished."""
        if self._open:
            self.stop()
        elif self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


@contextmanager
def local_executor(workers: int) -> Iterator[Executor]:
    """An executor on this machine: in-process for ``workers <= 1``, else a process pool.

    The pool of ``workers`` processes starts with a map of more than one chunk (a single
    chunk is computed in this process) and ends with it, so no idle worker holds memory
    between maps. Its workers ignore SIGINT, get SIGTERM when this process dies (Linux) and
    are terminated when a map stops early or the block exits with an exception (Ctrl-C,
    ``SystemExit`` from a SIGTERM handler).
    """
    if workers <= 1:
        yield _InProcess()
        return
    pool = _Pool(workers)
    try:
        yield pool
    except BaseException:
        pool.stop()
        raise
    pool.close()


# ---------------------------------------------------------------- Dask


class _Dask:
    """Chunks as tasks of a ``distributed`` client; ``workers``: the cluster's threads."""

    def __init__(self, client: Any) -> None:
        self.client = client

    @property
    def workers(self) -> int:
        """Worker threads the scheduler knows now (at least 1; a cluster may still grow)."""
        return max(1, sum(self.client.nthreads().values()))

    def map_chunks(self, fn: Callable[..., list[R]], chunks: Sequence[list[T]],
                   *args: Any) -> Generator[list[R]]:
        in_flight: deque[Any] = deque()
        bound = IN_FLIGHT_PER_WORKER * self.workers
        try:
            for chunk in chunks:
                in_flight.append(self.client.submit(fn, chunk, *args, pure=False))
                if len(in_flight) >= bound:  # the cluster may have grown meanwhile
                    bound = IN_FLIGHT_PER_WORKER * self.workers
                if len(in_flight) >= bound:
                    yield in_flight.popleft().result()
            while in_flight:
                yield in_flight.popleft().result()
        except BaseException:
            if in_flight and self.client.status == "running":
                self.client.cancel(list(in_flight))
            raise


def _connect(scheduler: str, timeout_s: float) -> Any:
    """A client of the scheduler at ``scheduler``; ConfigError when none answers."""
    from distributed import Client

    try:
        return Client(scheduler, timeout=timeout_s, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        reason = printable(str(exc).splitlines()[0] if str(exc) else type(exc).__name__, 200)
        raise ConfigError(f"--scheduler {printable(scheduler, 200)}: no Dask scheduler "
                          f"answered within {timeout_s:g} s ({reason})") from None


@contextmanager
def dask_executor(scheduler: str | None, workers: int, *,
                  connect_timeout_s: float = CONNECT_TIMEOUT_S) -> Iterator[Executor]:
    """An executor on a Dask cluster: the scheduler at ``scheduler``, or a local cluster.

    ``scheduler`` None: a ``LocalCluster`` of ``workers`` worker processes (``<= 0``: one
    per CPU) with one thread each and no dashboard, started here and closed when the block
    exits. Else a client of that running scheduler (``tcp://host:8786``); its workers are
    the cluster's, and stay running after the block (only this run's tasks are cancelled).
    Worker-side exceptions are raised again here by the map.

    Raises
    ------
    ConfigError
        One line naming the address, when no scheduler answers it within
        ``connect_timeout_s`` or it is not an address.
    """
    from distributed import Client, LocalCluster

    if scheduler is not None:
        client = _connect(scheduler, connect_timeout_s)
        try:
            yield _Dask(client)
        finally:
            client.close()
        return
    n = workers if workers > 0 else (os.cpu_count() or 1)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    try:
        client = Client(cluster, set_as_default=False)
        try:
            yield _Dask(client)
        finally:
            client.close()
    finally:
        cluster.close()


#: the executors :func:`executor_for` knows (``hamp run --executor``)
EXECUTORS = ("local", "dask")


def executor_for(kind: str, scheduler: str | None, workers: int) -> ContextManager[Executor]:
    """The executor a command line names: ``--executor``, ``--scheduler``, ``--workers``.

    ``workers`` 0 means one per CPU. ``local``: :func:`local_executor`; ``dask``:
    :func:`dask_executor` (a local cluster of ``workers`` processes without a scheduler).

    Raises
    ------
    ConfigError
        For an unknown kind, or a scheduler with the local executor.
    """
    if kind not in EXECUTORS:
        raise ConfigError(f"executor: unknown {printable(kind, 40)!r} "
                          f"(known: {', '.join(EXECUTORS)})")
    n = workers if workers > 0 else (os.cpu_count() or 1)
    if kind == "dask":
        return dask_executor(scheduler, n)
    if scheduler is not None:
        raise ConfigError(f"--scheduler {printable(scheduler, 200)} needs --executor dask")
    return local_executor(n)
