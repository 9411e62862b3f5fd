"""Ctrl-C and SIGTERM during a simulation, taken between communication steps.

Under pythonfmu 0.7.0 an exception raised inside an FMU's Python callback is fmi2Fatal: a
KeyboardInterrupt (or the SystemExit of a SIGTERM handler) arriving while an FMU computes
would wreck the instance and end the run as an FMU failure. With ``install()`` (the
``cosim`` command does it) such a signal during a simulation only records itself; the
master's step loop raises at the end of the step, outside every FMU call
(KeyboardInterrupt for SIGINT, SystemExit(128 + signal) for SIGTERM), and the instances are
terminated and freed as usual. Outside a simulation the signal acts at once.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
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
