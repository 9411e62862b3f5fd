"""Ctrl-C and SIGTERM during a simulation, taken between communication steps.

Under pythonfmu 0.7.0 an exception raised inside an FMU's Python callback is fmi2Fatal: a
KeyboardInterrupt (or the SystemExit of a SIGTERM handler) arriving while an FMU computes
would wreck the instance and end the run as an FMU failure. With ``install()`` (the
``cosim`` command does it) such a signal during a simulation only records itself; the
master's step loop raises at the end of the step, outside every FMU call
(KeyboardInterrupt for SIGINT, SystemExit(128 + signal) for SIGTERM), and the instances are
terminated and freed as usual. Outside a simulation the signal acts at once.

A supervisor of worker processes (a sweep) takes Ctrl-C differently: within
``stop_requests()`` the first SIGINT only sets ``StopRequest.requested`` and wakes whatever
waits on its ``fileno()``; the supervisor stops between runs, however fast they finish, and
no KeyboardInterrupt can land in the middle of its bookkeeping (or be lost in a finalizer).
A second SIGINT raises KeyboardInterrupt at once.
"""

from __future__ import annotations

import os
import select
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from typing import Any

PENDING = [0]  # the signal that arrived during a simulation (0: none; checked once per step)
_ACTIVE = [0]  # simulations running in this process


def _raise(signum: int) -> None:
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise SystemExit(128 + signum)


def _handler(signum: int, frame: Any) -> None:
    if _ACTIVE[0]:
        PENDING[0] = signum
    else:
        _raise(signum)


def install() -> None:
    """Defer SIGINT and SIGTERM to the end of the current communication step (main thread
    only)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _handler)


@contextmanager
def simulating() -> Iterator[None]:
    """Mark a simulation as running (a signal then waits for the end of its step)."""
    _ACTIVE[0] += 1
    try:
        yield
    finally:
        _ACTIVE[0] -= 1


def take() -> None:
    """Raise for the deferred signal, if one is pending."""
    signum, PENDING[0] = PENDING[0], 0
    if signum:
        _raise(signum)


class StopRequest:
    """A Ctrl-C asking a supervisor to stop between runs: ``requested`` once it came,
    ``fileno()`` readable from then on (for ``select`` or ``multiprocessing``'s ``wait``).

    The C-level signal handler writes to the pipe (``signal.set_wakeup_fd``) whichever
    thread the signal lands on, so a main thread blocked in a wait wakes even before the
    Python handler has run; the handler writes too, for a wait entered after the C-level
    byte was drained."""

    def __init__(self) -> None:
        self._read, self._write = os.pipe()
        os.set_blocking(self._read, False)
        os.set_blocking(self._write, False)
        self._requested = False

    def fileno(self) -> int:
        return self._read

    @property
    def requested(self) -> bool:
        """Whether Ctrl-C came (the pipe is drained of other signals' wake-up bytes)."""
        with suppress(BlockingIOError, OSError):
            while os.read(self._read, 512):
                pass
        if self._requested:
            self._wake()
        return self._requested

    def wait(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for a Ctrl-C; whether one came."""
        if not self.requested:
            select.select([self._read], [], [], timeout)
        return self.requested

    def _wake(self) -> None:
        with suppress(BlockingIOError, OSError):
            os.write(self._write, b"\0")

    def _handler(self, signum: int, frame: Any) -> None:
        if self._requested:
            raise KeyboardInterrupt
        self._requested = True
        self._wake()

    def close(self) -> None:
        for fd in (self._read, self._write):
            with suppress(OSError):
                os.close(fd)


@contextmanager
def stop_requests() -> Iterator[StopRequest]:
    """SIGINT as a ``StopRequest`` for the block (main thread only: elsewhere the request
    never comes, and Ctrl-C reaches the main thread as usual); the previous handler and
    wake-up fd are restored after."""
    stop = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        try:
            yield stop
        finally:
            stop.close()
        return
    old_handler = signal.signal(signal.SIGINT, stop._handler)
    old_fd = signal.set_wakeup_fd(stop._write, warn_on_full_buffer=False)
    try:
        yield stop
    finally:
        signal.set_wakeup_fd(old_fd)
        signal.signal(signal.SIGINT, old_handler)
        stop.close()
