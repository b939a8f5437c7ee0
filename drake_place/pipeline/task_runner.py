"""`TaskRunner`: one function over many argument tuples, in this process, on local worker
processes, or on an existing dask.distributed cluster (`--workers N`, `--scheduler URL`)."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context

from drake_place.errors import UserError


class SchedulerError(UserError):
    """The dask scheduler given cannot be reached."""


class TaskRunner:
    """Runs a function over argument tuples: in-process (`workers` <= 1), on a pool of
    `workers` spawned processes, or on the dask cluster at `scheduler` (tcp://HOST:PORT)."""

    def __init__(self, workers: int, scheduler: str | None = None):
        self._client = None
        self._pool = None
        if scheduler:
            from distributed import Client

            try:
                self._client = Client(scheduler, timeout="20s")
            except OSError as e:
                raise SchedulerError(f"--scheduler {scheduler}: cannot connect ({e})") from e
        elif workers > 1:
            self._pool = ProcessPoolExecutor(workers, mp_context=get_context("spawn"))

    def map(self, fn: Callable, argument_tuples: Iterable[tuple]) -> Iterator[tuple[int, object]]:
        """Yields (index, result) as each call finishes (in any order)."""
        argument_tuples = list(argument_tuples)
        if self._client is not None:
            from distributed import as_completed as dask_completed

            futures = [self._client.submit(fn, *a, pure=False) for a in argument_tuples]
            index = {f.key: i for i, f in enumerate(futures)}
            for future in dask_completed(futures):
                yield index[future.key], future.result()
        elif self._pool is not None:
            futures = {self._pool.submit(fn, *a): i for i, a in enumerate(argument_tuples)}
            for future in as_completed(futures):
                yield futures[future], future.result()
        else:
            for i, a in enumerate(argument_tuples):
                yield i, fn(*a)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
        if self._client is not None:
            self._client.close()
