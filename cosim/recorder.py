"""Recording: preallocated arrays filled at each communication point, written as CSV with units."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass
class Result:
    """Recorded time series: ``time`` [s] and one column per ``"instance.variable"``.

    ``error`` holds the run error (``cosim.errors.RunError``) that stopped the run early, if
    any; the rows recorded before it are kept.
    """

    time: np.ndarray
    data: np.ndarray
    names: list[str]
    units: list[str]
    error: Exception | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            return self.data[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"no recorded variable {name!r}; have {self.names}") from None

    def __len__(self) -> int:
        return len(self.time)

    def to_structured(self) -> np.ndarray:
        """A structured numpy array with a named field per column, ``time`` first."""
        dtype = [("time", float)] + [(n, float) for n in self.names]
        out = np.empty(len(self.time), dtype=dtype)
        out["time"] = self.time
        for j, n in enumerate(self.names):
            out[n] = self.data[:, j]
        return out

    def to_csv(self, path: str | Path) -> Path:
        """Write ``time [s], name [unit], ...`` and one row per communication point.

        A partial result (``error`` set) starts with one line ``# partial result: <error>``
        before the header, so the file itself says the run stopped early (pandas:
        ``read_csv(path, comment="#")``).
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("w", newline="") as f:
            if self.error is not None:
                f.write("# partial result: " + " ".join(str(self.error).split()) + "\n")
            w = csv.writer(f)
            w.writerow(["time [s]"] + [f"{n} [{u}]" for n, u in zip(self.names, self.units)])
            for t, row in zip(self.time, self.data):
                w.writerow([repr(float(t))] + [repr(float(v)) for v in row])
        return path


class Recorder:
    """Keeps every ``decimation``-th communication point of the chosen output slots."""

    def __init__(self, names: list[str], units: list[str], n_points: int,
                 columns: list[int] | None = None, decimation: int = 1) -> None:
        self.columns = list(range(len(names))) if columns is None else list(columns)
        self.names = [names[c] for c in self.columns]
        self.units = [units[c] for c in self.columns]
        self.decimation = max(1, int(decimation))
        rows = (n_points - 1) // self.decimation + 1
        self.time = np.empty(rows)
        self.data = np.empty((rows, len(self.columns)))
        self.all_columns = self.columns == list(range(len(names)))
        self._take = np.array(self.columns, dtype=np.intp)
        self._row = np.empty(len(self.columns))
        self.rows = 0

    def record(self, k: int, t: float, values: np.ndarray) -> None:
        """Record point ``k`` (time ``t``) from the master's output buffer view."""
        if k % self.decimation:
            return
        r = self.rows
        self.time[r] = t
        if self.all_columns:
            self.data[r] = values
        else:  # into a preallocated row: no array is created per step
            self.data[r] = np.take(values, self._take, out=self._row)
        self.rows = r + 1

    def result(self, error: Exception | None = None) -> Result:
        r = self.rows
        return Result(self.time[:r].copy(), self.data[:r].copy(), self.names, self.units, error)
