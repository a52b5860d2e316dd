"""Many independent calls at once, one forked process per core.

The negotiation of a large team plans a hundred missions at a time (each calibration
round, each rebalance); on 2 cores that is half the time with two processes. Forked
workers inherit the caller's memory — the fleet file, the survey and its transformer —
so only each task and its result cross a pipe.

A fork is safe only from a process that runs one thread (a forked child inherits the
locks the other threads held, and none of their owners): :func:`can_fork` says whether
this one does; the caller runs its calls in process otherwise (``fleet run``'s
takeovers, beside the link threads).

    >>> with ForkPool(abs, processes=2) as pool:
    ...     pool.map([-1, -2, 3]) if pool.forked else [1, 2, 3]
    [1, 2, 3]
"""

from __future__ import annotations

import functools
import multiprocessing
import os
import threading
from collections.abc import Callable, Sequence
from multiprocessing.pool import Pool
from typing import Any

__all__ = ["ForkPool", "can_fork"]

_WORK: Callable[[Any], Any] | None = None
"""The function the forked workers call: set before they fork, inherited by them."""


WORKER_NICENESS = 10
"""The workers run this much nicer than the caller: the caller's own work goes on while
they plan (the bargains, whose pieces they are given as they are settled), and it is
what everything else waits for."""


def _start_worker() -> None:
    os.nice(WORKER_NICENESS)


def _call(task: Any) -> Any:
    assert _WORK is not None, "set by ForkPool before its workers fork"
    return _WORK(task)


def can_fork() -> bool:
    """Whether this process may fork workers: the platform forks, more than one core,
    and no thread but this one."""
    return ("fork" in multiprocessing.get_all_start_methods()
            and (os.cpu_count() or 1) > 1 and threading.active_count() == 1)


class ForkPool:
    """``work`` over many tasks in forked workers (:attr:`forked`), or in this process
    when it may not fork; the results in the tasks' order either way. ``work`` and the
    data it reads are the workers' as they were when the pool opened."""

    def __init__(self, work: Callable[[Any], Any], processes: int | None = None) -> None:
        global _WORK
        self._work = work
        self._pool: Pool | None = None
        if can_fork():
            _WORK = work
            self._pool = multiprocessing.get_context("fork").Pool(
                processes or min(os.cpu_count() or 1, 4), initializer=_start_worker)

    @property
    def forked(self) -> bool:
        return self._pool is not None

    def map(self, tasks: Sequence[Any]) -> list[Any]:
        if self._pool is None or len(tasks) < 2:
            return [self._work(t) for t in tasks]
        return self._pool.map(_call, tasks, chunksize=1)

    def submit(self, task: Any) -> Callable[[], Any]:
        """``work(task)``, started on a worker now (after the tasks already given); the
        function returned waits for its result, or raises what the call raised. In
        this process, the call runs when its result is asked for.

            >>> with ForkPool(abs, processes=2) as pool:
            ...     result = pool.submit(-4)
            ...     result()
            4
        """
        if self._pool is None:
            return functools.partial(self._work, task)
        return self._pool.apply_async(_call, (task,)).get

    def close(self, discard: bool = False) -> None:
        """Wait for the workers' tasks, then end them (``discard``: end them now, the
        tasks not finished with them)."""
        global _WORK
        if self._pool is not None:
            if discard:
                self._pool.terminate()
            else:
                self._pool.close()
            self._pool.join()
            self._pool = None
            _WORK = None

    def __enter__(self) -> ForkPool:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pool is not None and exc[0] is not None:
            self._pool.terminate()  # an error (Ctrl-C): the workers' calls are not waited for
        self.close()
