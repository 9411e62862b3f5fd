"""The cluster executor: the same runs on a Dask distributed cluster (``scheduler=``).

On connecting, every worker's Python and frictioncosim versions and source hash are
compared with the client's (a mismatch is an ``OptionError`` naming the worker and both
versions) and the FMUs are made available: a worker that sees the client's FMU file at
the same path with the same sha256 (a shared file system) uses it, every other worker gets
a copy (in its temporary directory, named by the hash, so a restarted worker finds it
again). No setting of the scheduler is changed: it may serve other clients.

Each task runs a chunk of cases exactly as the local pool runs them: in a ``WorkerProcess``
that the Dask worker keeps per thread (started by forkserver, a clean child of a threaded process),
so a segfault or a hang costs the child, never the Dask worker, and the instances are
reused from task to task. A task whose Dask worker died anyway (out of memory, killed) is
first rerun by the scheduler itself, up to its ``allowed_failures`` (the
``distributed.scheduler.allowed-failures`` setting, 3 by default) times; when the scheduler
gives up (``KilledWorker``) the client submits the cases again, up to ``--retries`` times
(``Retries``), and only then are they ``crashed`` rows. A case survives
(allowed_failures + 1) x (retries + 1) - 1 worker deaths.
"""

from __future__ import annotations

import hashlib
import multiprocessing as mp
import os
import platform
import sys
import tempfile
import threading
import time
import uuid
from collections import deque
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..errors import OptionError
from ..interrupt import StopRequest
from ..provenance import sources_hash, version
from .worker import (
    CRASHED,
    FAILED,
    Retries,
    RunContext,
    Task,
    WorkerProcess,
    failure_row,
    one_line,
)

INSTALL = "pip install 'frictioncosim[cluster]'"
SHIPPED = "frictioncosim-fmus"
POLL = 0.05  # s between looks at the finished tasks and at a Ctrl-C


def import_distributed() -> Any:
    """The ``distributed`` module, or an OptionError naming the extra to install."""
    try:
        import distributed
    except ImportError:
        raise OptionError(f"a Dask scheduler was given but Dask is not installed: {INSTALL} "
                          "(the 'cluster' extra)") from None
    return distributed


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def worker_info() -> dict[str, str]:
    """What a worker must share with the client (run on every worker)."""
    return {"python": platform.python_version(), "frictioncosim": version(),
            "sources": sources_hash(), "host": platform.node(), "platform": sys.platform}


def check_workers(infos: Mapping[str, Mapping[str, str]], scheduler: str) -> None:
    """An OptionError naming the first worker whose Python (major.minor), frictioncosim
    version or sources differ from this process's."""
    if not infos:
        raise OptionError(f"the Dask scheduler at {scheduler} has no workers")
    mine = worker_info()
    for address, theirs in sorted(infos.items()):
        same = (theirs["python"].split(".")[:2] == mine["python"].split(".")[:2]
                and theirs["frictioncosim"] == mine["frictioncosim"]
                and theirs["sources"] == mine["sources"])
        if not same:
            raise OptionError(
                f"Dask worker {address} runs Python {theirs['python']}, frictioncosim "
                f"{theirs['frictioncosim']} (sources {theirs['sources'][:12]}); this client "
                f"Python {mine['python']}, frictioncosim {mine['frictioncosim']} (sources "
                f"{mine['sources'][:12]}): install the same versions on every worker")


def shipped_path(digest: str, name: str) -> Path:
    return Path(tempfile.gettempdir()) / SHIPPED / digest[:24] / name


_VERIFIED: dict[tuple[str, str], bool] = {}


def fmu_on_worker(digest: str, original: str) -> Path | None:
    """Where this worker has the FMU of hash ``digest``: the client's path if it holds the
    same file (shared file system), else a shipped copy; None if neither."""
    p = Path(original)
    if (original, digest) not in _VERIFIED:
        _VERIFIED[(original, digest)] = p.is_file() and sha256(p) == digest
    if _VERIFIED[(original, digest)]:
        return p
    copy = shipped_path(digest, p.name)
    return copy if copy.is_file() else None


def missing_fmus(fmus: Mapping[str, str]) -> list[str]:
    """Hashes (of ``{hash: client path}``) this worker has no file for (run on workers)."""
    return [d for d, original in fmus.items() if fmu_on_worker(d, original) is None]


def receive_fmus(files: Mapping[str, tuple[str, bytes]]) -> int:
    """Write shipped FMUs ``{hash: (name, bytes)}`` (run on workers); how many written."""
    for digest, (name, data) in files.items():
        target = shipped_path(digest, name)
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(f".{name}.{uuid.uuid4().hex}.tmp")
        tmp.write_bytes(data)
        os.replace(tmp, target)
    return len(files)


_LOCAL: dict[str, RunContext] = {}
_RUNNERS: dict[tuple[str, int], WorkerProcess] = {}


def localized(context: RunContext, fmus: Mapping[str, tuple[str, str]]) -> RunContext:
    """``context`` with each instance's FMU at this worker's copy ({instance: (hash, path)})."""
    local = _LOCAL.get(context.id)
    if local is None:
        instances = []
        for inst in context.system.instances:
            digest, original = fmus[inst.name]
            path = fmu_on_worker(digest, original)
            if path is None:
                raise OptionError(f"FMU {Path(original).name} (sha256 {digest[:12]}) is not on "
                                  f"Dask worker {platform.node()}")
            instances.append(replace(inst, fmu=str(path), parameters=dict(inst.parameters)))
        system = replace(context.system, instances=tuple(instances))
        local = _LOCAL[context.id] = replace(context, system=system)
    return local


def run_tasks(context: RunContext, fmus: Mapping[str, tuple[str, str]], tasks: list[Task],
              timeout: float | None) -> list[dict[str, Any]]:
    """A Dask task: a few cases, one after the other, in this worker thread's supervised
    child process (each with its own timeout; a crash costs only its case)."""
    local = localized(context, fmus)
    slot = (context.id, threading.get_ident())
    runner = _RUNNERS.get(slot)
    if runner is None:
        # A Dask worker runs as a daemonic process, and multiprocessing refuses children of
        # a daemon lest they outlive it; ours watch their parent and exit with it.
        mp.current_process().daemon = False
        runner = _RUNNERS[slot] = WorkerProcess(local, "forkserver")
    return [runner.run(task, timeout) for task in tasks]


class DaskPool:
    """Runs a sweep's tasks on the Dask cluster at ``scheduler`` (``tcp://HOST:PORT``)."""

    def __init__(self, context: RunContext, scheduler: str, timeout: float | None = None
                 ) -> None:
        distributed = import_distributed()
        self.context, self.scheduler, self.timeout = context, scheduler, timeout
        try:
            self.client = distributed.Client(scheduler, timeout=30, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise OptionError(f"cannot connect to the Dask scheduler at {scheduler}: "
                              f"{exc}") from None
        try:
            try:
                infos = self.client.run(worker_info)
            except Exception as exc:  # noqa: BLE001 - a worker without frictioncosim
                raise OptionError(f"cannot run frictioncosim on the Dask workers at "
                                  f"{scheduler} (is it installed there?): "
                                  f"{one_line(str(exc))}") from None
            check_workers(infos, scheduler)
            self.fmus = self._ship_fmus()
            self.n = sum(self.client.nthreads().values())
            self.workers = len(infos)
            self.context_future = self.client.scatter(context, broadcast=True, hash=False)
        except BaseException:
            self.client.close()
            raise

    @property
    def description(self) -> str:
        how = "shared path verified" if self.shared else "FMUs shipped"
        return (f"Dask cluster at {self.scheduler}, {self.workers} workers, {self.n} threads "
                f"({how})")

    def _ship_fmus(self) -> dict[str, tuple[str, str]]:
        """{instance: (sha256, client path)}; copies sent to the workers that lack them."""
        fmus: dict[str, tuple[str, str]] = {}
        for inst in self.context.system.instances:
            path = inst.fmu_path(self.context.system.fmu_dir).resolve()
            fmus[inst.name] = (sha256(path), str(path))
        by_hash = {d: p for d, p in fmus.values()}
        lacking = self.client.run(missing_fmus, by_hash)
        self.shared = not any(lacking.values())
        for address, digests in lacking.items():
            if digests:
                files = {d: (Path(by_hash[d]).name, Path(by_hash[d]).read_bytes())
                         for d in digests}
                self.client.run(receive_fmus, files, workers=[address])
        still = {a: d for a, d in self.client.run(missing_fmus, by_hash).items() if d}
        if still:
            raise OptionError(f"the FMUs could not be shipped to Dask workers {sorted(still)}")
        return fmus

    def run(self, tasks: Iterable[Task], stop: StopRequest | None = None,
            retries: Retries | None = None) -> Iterator[dict[str, Any]]:
        """Yield each case's row as its Dask task completes; a case lost with its worker
        (``KilledWorker``, or a crashed child) is submitted again while ``retries`` allow;
        once ``stop`` is requested nothing more is submitted and the tasks in flight are
        cancelled.

        Cases go in chunks (a run of the presliding loop takes ~40 ms, below what a Dask
        task should cost to be worth its round trip): about four chunks per thread, at
        most 16 cases each, at most two chunks per thread in flight."""
        distributed = import_distributed()
        todo = list(tasks)
        size = max(1, min(16, len(todo) // (4 * max(1, self.n))))
        chunks = deque(todo[i:i + size] for i in range(0, len(todo), size))
        futures: dict[Any, list[Task]] = {}
        done = distributed.as_completed(loop=self.client.loop)

        def submit() -> None:
            if not chunks:
                return
            chunk = chunks.popleft()
            f = self.client.submit(run_tasks, self.context_future, self.fmus, chunk,
                                   self.timeout, pure=False, retries=0,
                                   key=f"frictioncosim-runs-{chunk[0].index}-"
                                       f"{uuid.uuid4().hex}")
            futures[f] = chunk
            done.add(f)

        for _ in range(2 * max(1, self.n)):
            submit()
        try:
            while futures and not (stop is not None and stop.requested):
                if not done.has_ready():
                    if stop is not None:
                        stop.wait(POLL)
                    else:
                        time.sleep(POLL)
                    continue
                f = next(done)
                chunk = futures.pop(f)
                try:
                    rows = f.result()
                except distributed.KilledWorker:
                    rows = [failure_row(t, CRASHED, "the Dask worker died during the run",
                                        float("nan"), "") for t in chunk]
                except Exception as exc:  # noqa: BLE001 - any task error becomes its rows
                    rows = [failure_row(t, FAILED, one_line(f"{type(exc).__name__}: {exc}"),
                                        float("nan"), "") for t in chunk]
                lost = {t.key for t, row in zip(chunk, rows)
                        if retries is not None and retries.again(row)}
                if lost:
                    chunks.appendleft([t for t in chunk if t.key in lost])
                submit()
                yield from (row for row in rows if row["key"] not in lost)
        finally:
            if futures:
                self.client.cancel(list(futures))

    def close(self) -> None:
        self.client.close()


def local_cluster(workers: int = 2, allowed_failures: int = 0, **kwargs: Any) -> Any:
    """A ``LocalCluster`` of ``workers`` processes with one thread each, no dashboard and
    its scheduler's ``allowed_failures`` (by default no rerun by the scheduler of a task
    whose worker died) (tests and benchmarks; ``kwargs`` go to it)."""
    distributed = import_distributed()
    import dask

    with dask.config.set({"distributed.scheduler.allowed-failures": allowed_failures}):
        return distributed.LocalCluster(n_workers=workers, threads_per_worker=1,
                                        processes=True, dashboard_address=None, **kwargs)
