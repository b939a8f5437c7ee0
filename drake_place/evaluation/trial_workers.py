"""Experiment jobs (a robot trial, a scene) each run in a fresh worker process.

A long experiment run in one process keeps growing (a Table III run reached 13.7 GB after 108
trials and was killed by the kernel): a worker's diagrams, clouds and caches are freed when it
ends. A worker that dies (a crash, the kernel's OOM killer) fails its own job only, reported as
an error, and the experiment goes on. With `workers` > 1, jobs run side by side.

Jobs are (function, arguments) pairs; the function must be importable at module level (workers
are spawned, not forked) and return something picklable.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Sequence
from multiprocessing.connection import wait


def _Work(connection, function, arguments) -> None:
    try:
        connection.send(("ok", function(*arguments)))
    except Exception as e:  # Reported to the parent, which records it.
        connection.send(("error", f"{type(e).__name__}: {' '.join(str(e).split())[:500]}"))
    finally:
        connection.close()


def RunJobs(
    jobs: Sequence[tuple[Callable, tuple]],
    workers: int,
    on_done: Callable[[int, str, object], None],
) -> None:
    """Runs `jobs` (function, arguments), at most `workers` at a time, each in a process of its
    own; calls on_done(index, "ok", result) or on_done(index, "error", message) as each ends."""
    if workers < 1:
        raise ValueError(f"workers {workers}: expected at least 1")
    context = multiprocessing.get_context("spawn")
    pending = list(enumerate(jobs))
    running: dict[int, tuple] = {}
    try:
        while pending or running:
            while pending and len(running) < workers:
                index, (function, arguments) = pending.pop(0)
                receiver, sender = context.Pipe(duplex=False)
                process = context.Process(target=_Work, args=(sender, function, arguments))
                process.start()
                sender.close()
                running[index] = (process, receiver)
            ready = set(wait([r for _, r in running.values()]))
            for index, (process, receiver) in list(running.items()):
                if receiver not in ready:
                    continue
                try:
                    status, value = receiver.recv()
                except EOFError:
                    process.join()
                    status, value = "error", f"the worker died (exit code {process.exitcode})"
                process.join()
                receiver.close()
                del running[index]
                on_done(index, status, value)
    finally:
        for process, _ in running.values():
            process.terminate()
            process.join()
