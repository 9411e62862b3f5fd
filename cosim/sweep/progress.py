"""Progress of a sweep: a bar with rate and ETA on a terminal, sparse lines elsewhere."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO


class SweepProgress:
    """Counts finished runs (and failed ones); ``update(status)`` after each row.

    On a terminal a tqdm bar (runs/s, ETA, failed count); otherwise (a log, CI) one line
    at most every ``interval`` seconds and at each tenth of the runs.
    """

    def __init__(self, total: int, label: str = "sweep", enabled: bool = True,
                 stream: TextIO | None = None, interval: float = 30.0) -> None:
        self.total, self.label, self.enabled = total, label, enabled
        self.stream = stream or sys.stderr
        self.interval = interval
        self.done = self.failed = 0
        self.t0 = time.perf_counter()
        self.last_line = self.t0
        self.next_tenth = 1
        self.bar: Any = None
        if enabled and total and self.stream.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=label, unit="run", file=self.stream,
                            mininterval=0.5, dynamic_ncols=True)

    def update(self, status: str) -> None:
        self.done += 1
        self.failed += status != "ok"
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.set_postfix_str(f"{self.failed} failed", refresh=False)
            self.bar.update(1)
            return
        now = time.perf_counter()
        tenth = self.done * 10 >= self.next_tenth * self.total
        if tenth or now - self.last_line >= self.interval or self.done == self.total:
            while self.next_tenth * self.total <= self.done * 10:
                self.next_tenth += 1
            self.last_line = now
            print(self.line(), file=self.stream, flush=True)

    def line(self) -> str:
        """``label: done/total runs (f failed), r runs/s, ETA s``."""
        elapsed = time.perf_counter() - self.t0
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = self.total - self.done
        eta = f"ETA {left / rate:.0f} s" if rate > 0 and left else f"{elapsed:.1f} s"
        return (f"{self.label}: {self.done}/{self.total} runs ({self.failed} failed), "
                f"{rate:.2f} runs/s, {eta}")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
