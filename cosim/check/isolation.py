"""Every check runs in a forked child process, so that a crash or a hang is a result.

The parent never loads the FMU's binary: it forks a child, the child runs the checks given
to it one after another and streams two messages per check through a pipe (``start``, then
``done`` with the result). The parent waits on the pipe with a deadline per check. When the
child dies (a signal, an exit) or the check in progress passes its ``timeout``, that check
is the one that failed (its signal or its timeout), the child is killed and the checks not
started yet go to a fresh child. So with ``share=True`` (several checks per child, fewer
processes) a check still never runs in a process that a crash or hang has touched;
``share=False`` gives every check a fresh process of its own.

CPU time: each result's ``cpu`` is the child's ``time.process_time()`` over that check; the
total of the children (``os.wait4``'s resource usage, killed children included) is
returned beside the results.

``in_child(fn)`` runs one piece of a check in a grandchild: for an FMU that declares
canBeInstantiatedOnlyOncePerProcess, a check that needs several instances gives each its
own process.
"""

from __future__ import annotations

import faulthandler
import os
import pickle
import select
import signal
import struct
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from .. import tempdirs
from .results import CheckResult, Failed, Verdict

_HEADER = struct.Struct("<Q")
T = TypeVar("T")


@dataclass(frozen=True)
class Task:
    """One check to run: its name and level, and the function that does it (called in the
    child with no arguments; it returns a ``Verdict`` or raises ``Failed``)."""

    name: str
    level: str
    run: Callable[[], Verdict]


def _execute(task: Task) -> CheckResult:
    t0 = time.process_time()
    try:
        v = task.run()
        status, summary, details, data = v.status, v.summary, v.details, v.data
    except Failed as exc:
        status, summary, details, data = "fail", exc.summary, exc.details, exc.data
    except Exception as exc:  # noqa: BLE001 - an FMU (or fmpy) misbehaving unforeseen
        status = "fail"
        summary = f"the check stopped on {type(exc).__name__}: {exc}"
        details, data = tuple(traceback.format_exc().splitlines()[-6:]), {}
    return CheckResult(task.name, task.level, status, summary, tuple(details), dict(data),
                       time.process_time() - t0)


def _send(fd: int, message: Any) -> None:
    try:
        data = pickle.dumps(message)
    except Exception as exc:  # noqa: BLE001 - a result that does not pickle
        name = message[1] if len(message) > 1 else "?"
        data = pickle.dumps(("done", name, CheckResult(
            name, "fmi", "fail", f"the check's result could not be sent: {exc}")))
    payload = _HEADER.pack(len(data)) + data
    while payload:
        payload = payload[os.write(fd, payload):]


def _child(tasks: Sequence[Task], fd: int) -> None:
    """The child: every FMU message printed goes to stderr (stdout carries the report); a
    crash is reported by the parent, not dumped by faulthandler (which pytest enables)."""
    faulthandler.disable()
    os.dup2(2, 1)
    try:
        for task in tasks:
            _send(fd, ("start", task.name))
            _send(fd, ("done", task.name, _execute(task)))
    finally:
        sys.stdout.flush()
        tempdirs.remove_own()  # os._exit skips atexit
        os._exit(0)


def in_child(fn: Callable[[], T]) -> T:
    """``fn()`` in a forked child of this check's process, its result sent back pickled; a
    ``Failed`` it raises is raised here, a crash becomes ``Failed`` naming the signal (the
    child dies with this process: a timeout of the check kills it too)."""
    sys.stdout.flush()
    sys.stderr.flush()
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        _die_with_parent()
        try:
            message: Any = ("ok", fn())
        except Failed as exc:
            message = ("failed", exc.summary, exc.details, exc.data)
        except BaseException as exc:  # noqa: BLE001 - reported to the parent
            message = ("failed", f"stopped on {type(exc).__name__}: {exc}", (), {})
        try:
            _send(w, message)
        finally:
            os._exit(0)
    os.close(w)
    chunks = []
    try:
        while chunk := os.read(r, 1 << 16):
            chunks.append(chunk)
    finally:
        os.close(r)
        _, status = os.waitpid(pid, 0)
    data = b"".join(chunks)
    if len(data) < _HEADER.size:
        raise Failed(_describe(status).replace("the check's process", "an instance's process"))
    message = pickle.loads(data[_HEADER.size:])
    if message[0] == "failed":
        raise Failed(message[1], message[2], message[3])
    result: T = message[1]
    return result


def _die_with_parent() -> None:
    """Linux: the kernel kills this process when its parent dies (else: nothing)."""
    try:
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _describe(status: int) -> str:
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        try:
            name = signal.Signals(sig).name
        except ValueError:
            name = f"signal {sig}"
        return f"the check's process was killed by {name}"
    return f"the check's process exited with status {os.WEXITSTATUS(status)} without a result"


def _cpu(rusage: Any) -> float:
    return float(rusage.ru_utime + rusage.ru_stime)


def run_tasks(tasks: Sequence[Task], timeout: float, share: bool = True
              ) -> tuple[list[CheckResult], float]:
    """Run ``tasks`` in forked children; their results in order and the children's CPU [s]."""
    results: dict[str, CheckResult] = {}
    pending = list(tasks)
    cpu = 0.0
    while pending:
        batch = pending if share else pending[:1]
        done, cpu_child = _run_batch(batch, timeout)
        cpu += cpu_child
        results.update(done)
        pending = [t for t in pending if t.name not in results]
    return [results[t.name] for t in tasks], cpu


def _run_batch(batch: Sequence[Task], timeout: float) -> tuple[dict[str, CheckResult], float]:
    """One child for ``batch``: the results it gave, the culprit's if it died or hung
    (the tasks after it are left for the next child), and its CPU."""
    sys.stdout.flush()
    sys.stderr.flush()
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        _child(batch, w)
    os.close(w)
    level = {t.name: t.level for t in batch}
    done: dict[str, CheckResult] = {}
    running: str | None = None
    deadline = time.monotonic() + timeout
    buffer = b""
    outcome: str | None = None  # why the child ended early
    try:
        while True:
            wait = deadline - time.monotonic()
            if wait <= 0:
                outcome = f"timeout: no result after {timeout:g} s (the check hangs)"
                break
            ready, _, _ = select.select([r], [], [], wait)
            if not ready:
                continue
            chunk = os.read(r, 1 << 16)
            if not chunk:
                break
            buffer += chunk
            while len(buffer) >= _HEADER.size:
                (n,) = _HEADER.unpack_from(buffer)
                if len(buffer) < _HEADER.size + n:
                    break
                message = pickle.loads(buffer[_HEADER.size:_HEADER.size + n])
                buffer = buffer[_HEADER.size + n:]
                if message[0] == "start":
                    running = message[1]
                    deadline = time.monotonic() + timeout
                else:
                    done[message[1]] = message[2]
                    running = None
    except BaseException:  # interrupted or terminated: the child must not outlive us
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        raise
    finally:
        os.close(r)
    if outcome is not None:
        os.kill(pid, signal.SIGKILL)
    _, status, rusage = os.wait4(pid, 0)
    if outcome is None and running is not None:
        outcome = _describe(status)
    if outcome is not None:
        culprit = running
        if culprit is None:  # died (or hung) before its first check started
            culprit = next(t.name for t in batch if t.name not in done)
        done[culprit] = CheckResult(culprit, level[culprit], "fail", outcome,
                                    data={"crash": outcome})
    elif len(done) < len(batch):  # exited between checks, none running: the next one
        culprit = next(t.name for t in batch if t.name not in done)
        done[culprit] = CheckResult(culprit, level[culprit], "fail", _describe(status),
                                    data={"crash": _describe(status)})
    return done, _cpu(rusage)
