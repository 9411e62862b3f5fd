"""``SweepResult``: what a sweep left, as the runner returns it and the report reads it."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa

from .spec import Distribution, SweepSpec
from .worker import CRASHED, OK, STATUSES

DATASET = "runs"  # the Parquet dataset's directory inside a sweep's output directory


@dataclass
class SweepResult:
    """What a sweep left: its output directory (the dataset in ``runs/``, ``summary.md``,
    ``plots/``), the rows of this spec, what ran and what not."""

    path: Path
    table: pa.Table
    spec: SweepSpec
    total: int
    ran: int
    skipped: int
    interrupted: bool
    executor: str
    seconds: float
    summary: str = ""
    plots: list[Path] = field(default_factory=list)
    retried: int = 0  # runs submitted again after their worker was lost
    seed_source: str = "spec"  # where the seed came from: spec, drawn or recorded

    @property
    def dataset(self) -> Path:
        """The Parquet dataset's directory."""
        return self.path / DATASET

    def rows(self) -> list[dict[str, Any]]:
        """One dict per run, in run order."""
        return list(self.table.to_pylist())

    def counts(self) -> dict[str, int]:
        """Rows per status."""
        status = self.table.column("status").to_pylist()
        return {s: status.count(s) for s in STATUSES}

    @property
    def all_ok(self) -> bool:
        """Every run of the spec stored, and ok."""
        return self.table.num_rows == self.total and self.counts()[OK] == self.total

    @property
    def seed_note(self) -> str:
        """Where the seed of the draws came from, if the spec draws any ('' if not)."""
        if not any(isinstance(v, Distribution) for v in self.spec.parameters.values()):
            return ""
        if self.seed_source == "drawn":
            return (f"seed {self.spec.seed} drawn (give seed = {self.spec.seed} in the spec "
                    "to repeat these draws)")
        if self.seed_source == "recorded":
            return f"seed {self.spec.seed}, as recorded with the runs stored before"
        return f"seed {self.spec.seed}, from the spec"

    def outcome(self) -> str:
        """One line: the stored runs per status, the retries, what to do next."""
        c = self.counts()
        counts = ", ".join(f"{n} {s}" for s, n in c.items())
        retried = f"; {self.retried} lost with their worker and run again" \
            if self.retried else ""
        if self.interrupted:
            return (f"interrupted; {self.table.num_rows} of {self.total} runs stored in "
                    f"{self.dataset} ({counts}{retried}); run the same command again to "
                    "resume")
        if self.all_ok:
            return f"all {self.total} runs ok{retried}"
        bad = self.total - c[OK]
        hint = "; --retry-crashed runs the crashed ones again" if c[CRASHED] else ""
        where = "summary.md and the dataset's" if self.summary else "the dataset's"
        return (f"{bad} of {self.total} runs not ok ({counts}{retried}): the reasons are in "
                f"{where} message column{hint}")
