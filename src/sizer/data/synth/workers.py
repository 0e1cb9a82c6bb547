"""Worker processes for the generator, over plain pipes.

`multiprocessing.Pool` hands out work through queues guarded by POSIX
named semaphores (`/dev/shm/sem.mp-*`); when the generator and its
resource tracker are killed together (a job's time limit, `kill -9` of the
process group) nothing unlinks them, and every such run leaked a few. Pipes
go with the processes that hold them. Workers are spawned (a fresh
interpreter each, one thread, so a sample is the same bytes whatever the
worker count) and end when their parent does: the initializer receives the
parent's pid for that (`_die_with` in `generate`), and a closed pipe ends
the serving loop.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any, TypeVar

__all__ = ["imap_unordered"]

Job = TypeVar("Job")
Result = TypeVar("Result")


def _serve(
    connection: Connection,
    parent: int,
    initializer: Callable[[int], None],
    function: Callable[[Any], Any],
) -> None:
    initializer(parent)
    while True:
        try:
            job = connection.recv()
        except EOFError:  # the parent is gone
            return
        if job is None:
            return
        try:
            connection.send((True, function(job)))
        except Exception as error:  # re-raised in the parent, as Pool does
            connection.send((False, error))


def imap_unordered(
    function: Callable[[Job], Result],
    jobs: Sequence[Job],
    workers: int,
    initializer: Callable[[int], None],
    stop: Callable[[], bool] | None = None,
) -> Iterator[Result]:
    """`function(job)` for every job in `workers` spawned processes, each
    result as soon as it is ready. `function` and `initializer` must be
    importable module-level functions; a worker's exception is re-raised
    here, and a worker that dies is a RuntimeError. Once `stop()` is true
    no new job starts: the jobs in flight finish and the rest are left."""
    context = multiprocessing.get_context("spawn")
    pending = iter(jobs)
    processes: dict[Connection, Any] = {}
    try:
        for _ in range(min(workers, len(jobs))):
            ours, theirs = context.Pipe()
            process = context.Process(
                target=_serve, args=(theirs, os.getpid(), initializer, function), daemon=True
            )
            process.start()
            theirs.close()
            processes[ours] = process
            ours.send(next(pending))
        busy = set(processes)
        while busy:
            for connection in wait(list(busy)):
                assert isinstance(connection, Connection)
                try:
                    ok, value = connection.recv()
                except EOFError:
                    process = processes[connection]
                    process.join(timeout=5)
                    raise RuntimeError(
                        f"a generator worker died (exit code {process.exitcode})"
                    ) from None
                if not ok:
                    raise value
                yield value
                job = None if stop is not None and stop() else next(pending, None)
                connection.send(job)  # None ends that worker
                if job is None:
                    busy.discard(connection)
    finally:
        for connection, process in processes.items():
            connection.close()
            process.join(timeout=10)
            if process.is_alive():
                process.terminate()
                process.join()
