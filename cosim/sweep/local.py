"""The default executor: a pool of supervised worker processes on this machine.

One ``WorkerProcess`` per core (forked where available: the FMU extractions and imports of
the parent are shared and a worker starts in milliseconds); the pool hands each idle
worker the next case and waits on every busy worker's pipe and process sentinel at once,
with the nearest deadline as the wait's timeout, and on a Ctrl-C's ``StopRequest``. A
worker that dies is recorded as a ``crashed`` row and replaced, one that overruns the
timeout is killed and replaced: the rest of the sweep goes on. A case whose worker died is
sent again while its ``Retries`` allow.
"""

from __future__ import annotations

import os
import time
from collections import deque
from collections.abc import Iterable, Iterator
from multiprocessing.connection import wait
from typing import Any

from ..interrupt import StopRequest
from .worker import Retries, Serve, Task, WorkerProcess, execute


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def cpu_since(start: os.times_result) -> tuple[float, float]:
    """CPU seconds since ``start`` (an ``os.times()``): this process's, and its children's
    (the worker processes that have ended and been waited for, with their own children)."""
    now = os.times()
    return (now.user - start.user + now.system - start.system,
            now.children_user - start.children_user
            + now.children_system - start.children_system)


class LocalPool:
    """``workers`` supervised processes (default: one per core) running one sweep's tasks
    (or, with ``serve``, any job's: see ``WorkerProcess``)."""

    def __init__(self, context: Any, workers: int | None = None,
                 timeout: float | None = None, method: str | None = None,
                 serve: Serve = execute) -> None:
        self.context, self.timeout, self.method, self.serve = context, timeout, method, serve
        self.n = workers or cores()
        self.workers: list[WorkerProcess] = []

    @property
    def description(self) -> str:
        return f"local pool, {self.n} worker process{'es' if self.n > 1 else ''}"

    def run(self, tasks: Iterable[Task], stop: StopRequest | None = None,
            retries: Retries | None = None) -> Iterator[dict[str, Any]]:
        """Yield each task's row as it completes (in completion order); a task whose worker
        died is sent again (before the others) while ``retries`` allow; once ``stop`` is
        requested, no task is sent and the rows already finished are the last."""
        pending = iter(tasks)
        again: deque[Task] = deque()
        if not self.workers:
            self.workers = [WorkerProcess(self.context, self.method, self.serve)
                            for _ in range(self.n)]
        idle = list(self.workers)
        busy: list[WorkerProcess] = []
        exhausted = False
        wake = [] if stop is None else [stop]
        while stop is None or not stop.requested:
            while idle and (again or not exhausted):
                task = again.popleft() if again else next(pending, None)
                if task is None:
                    exhausted = True
                    break
                w = idle.pop()
                w.send(task)
                busy.append(w)
            if not busy:
                return
            ready = set(wait([x for w in busy for x in w.waitables()] + wake,
                             self._wait_time(busy)))
            for w in list(busy):
                task = w.task
                if ready.intersection(w.waitables()):
                    row = w.collect()
                elif self.timeout is not None and w.overdue(self.timeout):
                    row = w.kill_overdue(self.timeout)
                else:
                    continue
                busy.remove(w)
                idle.append(w)
                if task is not None and retries is not None and retries.again(row):
                    again.append(task)
                    continue
                yield row

    def _wait_time(self, busy: list[WorkerProcess]) -> float | None:
        if self.timeout is None:
            return None
        now = time.perf_counter()
        return max(0.0, min(w.started + self.timeout - now for w in busy)) + 1e-3

    def close(self) -> None:
        """End every worker: an idle one exits by itself, a busy one (Ctrl-C) is killed
        and its case rerun on resume."""
        for w in self.workers:
            if w.task is None:
                w.close()
            else:
                w.kill()
        self.workers = []
