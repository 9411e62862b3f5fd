"""One run of a sweep, and the supervised process that runs them.

``execute(context, task)`` runs one case on the worker's ``Simulation`` (made at its first
case, then reused: fmi2Reset between runs, a fresh instance after fmi2Fatal) and returns
its row: status, one-line message, metrics, the decimated series, wall and CPU time. Every
error of a run (an FMU refusing a call, a convergence failure, a parameter outside its
range, a metric that raised) is a ``failed`` row, never an exception.

``WorkerProcess`` is a child process serving ``execute`` over a pipe. Its supervisor (the
local pool, or a Dask task) sends a case, waits for the row with a deadline and, when the
child dies (a segfault inside an FMU) or overruns the timeout (killed), records a
``crashed`` or ``timeout`` row and starts a fresh child: one bad run never costs more
than itself. ``Retries`` says whether a crashed run is submitted again.
"""

from __future__ import annotations

import faulthandler
import multiprocessing as mp
import os
import shutil
import signal
import socket
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any

from ..engine.execution import extraction_root, remove_extractions
from ..engine.master import Simulation
from ..engine.system import System
from ..errors import CosimError
from .measures import BoundMetric

OK, FAILED, TIMEOUT, CRASHED = "ok", "failed", "timeout", "crashed"
STATUSES = (OK, FAILED, TIMEOUT, CRASHED)
MESSAGE_LENGTH = 400


@dataclass(frozen=True)
class RunContext:
    """What every run of one sweep shares (sent to a worker once)."""

    id: str  # the sweep's run-definition digest: a worker keeps one Simulation per id
    system: System
    step: float
    start: float
    stop: float
    mode: str
    options: Mapping[str, Any]
    record: tuple[str, ...]  # every output the metrics and the series read
    series: tuple[str, ...]
    decimation: int
    metrics: tuple[BoundMetric, ...]


@dataclass(frozen=True)
class Task:
    """One run to make: its number, its key, its parameters {instance: {name: value}}."""

    index: int
    key: str
    parameters: Mapping[str, Mapping[str, float]]
    flat: Mapping[str, float] = field(default_factory=dict)  # by 'instance.parameter'


class WorkerError(CosimError):
    """A sweep's worker process could not be started."""


def one_line(text: str) -> str:
    """The first line of a message, cut to ``MESSAGE_LENGTH`` characters."""
    lines = [x for x in str(text).strip().splitlines() if x.strip()] or [""]
    line = " ".join(lines[0].split())
    return line if len(line) <= MESSAGE_LENGTH else line[:MESSAGE_LENGTH - 3] + "..."


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


_SIMULATIONS: dict[str, Simulation] = {}  # context id -> this process's Simulation


def simulation(context: RunContext) -> Simulation:
    """This process's Simulation of ``context`` (made at its first run, then reused)."""
    sim = _SIMULATIONS.get(context.id)
    if sim is None:
        sim = _SIMULATIONS[context.id] = Simulation(context.system, context.step, context.mode,
                                                    **dict(context.options))
    return sim


def execute(context: RunContext, task: Task) -> dict[str, Any]:
    """Run one case; its row (never raises for a failing run)."""
    wall, cpu = time.perf_counter(), time.process_time()
    row: dict[str, Any] = {"index": task.index, "key": task.key, "status": OK, "message": "",
                           "metrics": {}, "series": {}, "worker": worker_name()}
    try:
        result = simulation(context).run(context.stop, context.start, task.parameters,
                                         record=list(context.record) or None,
                                         raise_on_error=False, progress=False)
        if result.error is not None:
            row.update(status=FAILED, message=one_line(str(result.error)))
        else:
            result.info["parameters"] = dict(task.flat)
            for metric in context.metrics:
                try:
                    row["metrics"][metric.name] = metric(result)
                except Exception as exc:  # noqa: BLE001 - a user metric may raise anything
                    row["metrics"][metric.name] = None
                    row.update(status=FAILED, message=one_line(
                        f"metric {metric.name!r}: {type(exc).__name__}: {exc}"))
            if context.series:
                d = context.decimation
                row["series"] = {"time": result.time[::d].tolist(),
                                 **{n: result[n][::d].tolist() for n in context.series}}
    except CosimError as exc:  # an InputError: a parameter outside its range, ...
        row.update(status=FAILED, message=one_line(str(exc)))
    except Exception as exc:  # noqa: BLE001 - anything else fails this run, not the worker
        row.update(status=FAILED, message=one_line(f"{type(exc).__name__}: {exc}"))
    row["wall_time"] = time.perf_counter() - wall
    row["cpu_time"] = time.process_time() - cpu
    return row


Serve = Callable[[Any, Task], dict[str, Any]]  # a worker's job: (context, task) -> row


def _serve(conn: Connection, context: Any, serve: Serve = execute) -> None:
    """The child's loop: receive a task, send its row (``serve(context, task)``, a sweep's
    ``execute`` by default); end when the pipe closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the supervisor's to handle
    signal.set_wakeup_fd(-1)  # a forked child's signals must not wake the supervisor
    if not os.environ.get("PYTHONFAULTHANDLER"):  # a crash is the row's message, not a dump
        faulthandler.disable()                    # of the stack the child was forked with
    conn.send(extraction_root())  # for the supervisor to remove if it has to kill us
    parent = os.getppid()
    while True:
        try:
            while not conn.poll(1.0):
                if os.getppid() != parent:  # the supervisor died (SIGKILL): so do we
                    raise EOFError
            task = conn.recv()
        except (EOFError, OSError):
            break
        if task is None:  # the supervisor's stop (the pipe may be held open by siblings)
            break
        row = serve(context, task)
        try:
            conn.send(row)
        except OSError:  # the supervisor is gone
            break
    remove_extractions()
    os._exit(0)  # no interpreter teardown with pythonfmu libraries loaded


def failure_row(task: Task, status: str, message: str, wall: float, worker: str
                ) -> dict[str, Any]:
    return {"index": task.index, "key": task.key, "status": status, "message": message,
            "metrics": {}, "series": {}, "worker": worker, "wall_time": wall,
            "cpu_time": None}


class Retries:
    """Runs lost with their worker (a ``crashed`` row: the worker process or the Dask worker
    died, killed from outside or by a crash inside an FMU) are submitted again, up to
    ``limit`` times each, before the crash is stored; a crash that repeats is stored with
    its signal and how many times it was tried."""

    def __init__(self, limit: int = 1) -> None:
        self.limit = limit
        self.tries: dict[str, int] = {}  # run key -> resubmissions so far

    @property
    def used(self) -> int:
        """Runs submitted again at least once."""
        return len(self.tries)

    def again(self, row: dict[str, Any]) -> bool:
        """Whether ``row``'s run is to be submitted again (it crashed and has retries
        left); a crashed row that stays says how many times its run was tried."""
        if row["status"] != CRASHED:
            return False
        n = self.tries.get(row["key"], 0)
        if n < self.limit:
            self.tries[row["key"]] = n + 1
            return True
        if n:
            row["message"] = one_line(f"{row['message']} (tried {n + 1} times)")
        return False


class WorkerProcess:
    """A supervised child process running the tasks of one context, one at a time: a
    sweep's runs (``execute``), or any other ``serve(context, task) -> row`` that never
    raises (``cosim reproduce`` runs its scenarios so)."""

    def __init__(self, context: Any, method: str | None = None,
                 serve: Serve = execute) -> None:
        self.context, self.serve = context, serve
        self.method = method or default_method()
        self.process: Any = None
        self.conn: Connection | None = None
        self.task: Task | None = None
        self.started = 0.0
        self.restarts = -1
        self.root: str | None = None
        self.start()

    def start(self) -> None:
        ctx: Any = mp.get_context(self.method)
        parent, child = ctx.Pipe()
        self.process = ctx.Process(target=_serve, args=(child, self.context, self.serve),
                                   daemon=True)
        self.process.start()
        child.close()
        try:
            self.root = parent.recv()
        except (EOFError, OSError):
            raise WorkerError(f"a sweep worker process ({self.method}) died at start, "
                               f"exit status {self.process.exitcode}") from None
        self.conn = parent
        self.task = None
        self.restarts += 1

    @property
    def name(self) -> str:
        return f"{socket.gethostname()}:{self.process.pid}"

    def send(self, task: Task) -> None:
        assert self.conn is not None
        self.task, self.started = task, time.perf_counter()
        self.conn.send(task)

    def waitables(self) -> list[Any]:
        return [self.conn, self.process.sentinel]

    def collect(self) -> dict[str, Any]:
        """The row of the running task once it is ready (the child answered or died); a
        dead child gives a ``crashed`` row and is replaced."""
        assert self.conn is not None and self.task is not None
        task, wall = self.task, time.perf_counter() - self.started
        try:
            if self.conn.poll():
                row: dict[str, Any] = self.conn.recv()
                self.task = None
                return row
        except (EOFError, OSError):
            pass
        name = self.name
        self.process.join(5.0)
        code = self.process.exitcode
        how = (f"killed by {signal.Signals(-code).name}" if code is not None and code < 0
               else f"exited with status {code}")
        self.replace()
        return failure_row(task, CRASHED, f"worker process {how} during the run (a crash "
                           "inside an FMU or the worker); the worker was restarted", wall, name)

    def overdue(self, timeout: float | None) -> bool:
        return (timeout is not None and self.task is not None
                and time.perf_counter() - self.started > timeout)

    def kill_overdue(self, timeout: float) -> dict[str, Any]:
        """Kill the child that overran ``timeout``; the task's ``timeout`` row."""
        assert self.task is not None
        task, wall, name = self.task, time.perf_counter() - self.started, self.name
        self.replace()
        return failure_row(task, TIMEOUT, f"no result after {timeout:g} s (--timeout): the "
                           "worker was killed and restarted", wall, name)

    def run(self, task: Task, timeout: float | None) -> dict[str, Any]:
        """Send ``task`` and wait for its row (blocking; a Dask task's way)."""
        self.send(task)
        ready = wait(self.waitables(), timeout)
        if not ready:
            assert timeout is not None
            return self.kill_overdue(timeout)
        return self.collect()

    def replace(self) -> None:
        self.kill()
        self.start()

    def kill(self) -> None:
        """End the child now (SIGKILL) and close the pipe."""
        if self.process is not None and self.process.is_alive():
            self.process.kill()
        if self.process is not None:
            self.process.join(5.0)
        if self.conn is not None:
            self.conn.close()
            self.conn = None
        if self.root is not None:  # the killed child could not remove its extractions
            shutil.rmtree(self.root, ignore_errors=True)
            self.root = None

    def close(self) -> None:
        """Tell the child to stop (it removes its extractions), then make sure it is gone."""
        if self.conn is not None:
            try:
                self.conn.send(None)
            except OSError:
                pass
            self.conn.close()
            self.conn = None
        if self.process is not None:
            self.process.join(2.0)
            if self.process.is_alive():
                self.process.kill()
                self.process.join(2.0)
        if self.root is not None:  # removed by the child, unless it had to be killed
            shutil.rmtree(self.root, ignore_errors=True)
            self.root = None


def default_method() -> str:
    """fork where available (the parent's imports and extractions are shared, a worker
    starts in milliseconds), else spawn."""
    return "fork" if "fork" in mp.get_all_start_methods() else "spawn"


def needed_outputs(series: Sequence[str], metrics: Sequence[BoundMetric]) -> tuple[str, ...]:
    """The outputs a run must record: the series and every signal a metric reads (a user
    function that does not name what it ``reads`` may read any output: then all are
    recorded)."""
    if any(m.kind is None and m.reads is None for m in metrics):
        return ()
    names = list(series) + [n for m in metrics for n in (*m.signals.values(), *(m.reads or ()))]
    return tuple(dict.fromkeys(names))
