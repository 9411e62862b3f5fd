"""Progress of a sweep: ``cosim.progress.Progress`` counting runs, with the failures."""

from __future__ import annotations

from typing import TextIO

from ..progress import Progress


class SweepProgress(Progress):
    """Counts finished runs (and failed ones); ``finished(status)`` after each row."""

    def __init__(self, total: int, label: str = "sweep", enabled: bool = True,
                 stream: TextIO | None = None, interval: float = 30.0) -> None:
        super().__init__(total, label, "run", stream, interval, delay=0.0, enabled=enabled)
        self.failed = 0

    def finished(self, status: str) -> None:
        """One more run done, with its row's status."""
        self.failed += status != "ok"
        self.update(1, f"{self.failed} failed")
