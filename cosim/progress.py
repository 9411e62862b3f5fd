"""Progress of a long run, the same everywhere: a bar on a terminal, sparse lines in a log.

``Progress(total, label, unit)`` counts ``update(n)``. On a terminal it is a tqdm bar (rate,
ETA) on stderr; elsewhere (a log file, CI) one line at most every ``interval`` seconds and
at each tenth of the total, so a log is never flooded with carriage returns. Nothing is
shown for a run that ends within ``delay`` seconds.

The ``cosim`` command turns on progress for every simulation (``report_long_runs(True)``):
each ``simulate`` / ``Simulation.run`` longer than ``delay`` then shows it, scenario runs
included, without the scenario code asking.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

_LONG_RUNS = [False]  # whether every simulation reports its progress (the CLI's choice)


def report_long_runs(on: bool = True) -> None:
    """Make every simulation show its progress when it lasts longer than a few seconds."""
    _LONG_RUNS[0] = on


def long_runs_reported() -> bool:
    return _LONG_RUNS[0]


_PREFIX = [""]  # put before every label of this process (a worker's scenario name)


def label_runs(prefix: str) -> None:
    """Start every progress label of this process with ``prefix`` (e.g. ``"hdd_ptos: "``),
    so that the lines of processes running side by side say whose they are."""
    _PREFIX[0] = prefix


class Progress:
    """A counter of ``total`` units shown as a bar (terminal) or as sparse lines (log)."""

    def __init__(self, total: int, label: str = "cosim", unit: str = "step",
                 stream: TextIO | None = None, interval: float = 30.0,
                 delay: float = 5.0, enabled: bool = True) -> None:
        self.total, self.label, self.unit = total, _PREFIX[0] + label, unit
        self.stream = stream or sys.stderr
        self.interval, self.delay, self.enabled = interval, delay, enabled
        self.done = 0
        self.postfix = ""
        self.t0 = time.perf_counter()
        self.last_line = self.t0
        self.next_tenth = 1
        self.bar: Any = None
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        if enabled and total and self.tty:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=self.label, unit=unit, file=self.stream,
                            mininterval=0.5, dynamic_ncols=True, delay=delay, leave=False)

    def update(self, n: int = 1, postfix: str = "") -> None:
        """``n`` more units done (``postfix``: a short note, e.g. the failures so far)."""
        self.done += n
        self.postfix = postfix
        if not self.enabled:
            return
        if self.bar is not None:
            if postfix:
                self.bar.set_postfix_str(postfix, refresh=False)
            self.bar.update(n)
            return
        now = time.perf_counter()
        if now - self.t0 < self.delay and self.done < self.total:
            return
        tenth = self.done * 10 >= self.next_tenth * self.total
        if tenth or now - self.last_line >= self.interval or self.done == self.total:
            while self.next_tenth * self.total <= self.done * 10:
                self.next_tenth += 1
            self.last_line = now
            if now - self.t0 >= self.delay:
                print(self.line(), file=self.stream, flush=True)

    def line(self) -> str:
        """``label: done/total units (postfix), rate units/s, ETA s``."""
        elapsed = time.perf_counter() - self.t0
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = self.total - self.done
        eta = f"ETA {left / rate:.0f} s" if rate > 0 and left else f"{elapsed:.1f} s"
        note = f" ({self.postfix})" if self.postfix else ""
        return (f"{self.label}: {self.done}/{self.total} {self.unit}s{note}, "
                f"{rate:.3g} {self.unit}s/s, {eta}")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
