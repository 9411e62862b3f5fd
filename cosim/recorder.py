"""Recording: an observer filling preallocated arrays at each communication point; results
written as CSV with units."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import OptionError, UnknownNameError
from .observer import Observer, Run

if TYPE_CHECKING:
    from .plan import ExchangePlan


@dataclass
class Result:
    """Recorded time series: ``time`` [s] and one column per ``"instance.variable"``.

    ``error`` holds the run error (``cosim.errors.RunError``) that stopped the run early, if
    any; the rows recorded before it are kept. ``types`` gives each column's FMI type
    (Real, Integer, Boolean; empty: all Real): every value is held as a float, exactly.
    """

    time: np.ndarray
    data: np.ndarray
    names: list[str]
    units: list[str]
    error: Exception | None = None
    info: dict[str, Any] = field(default_factory=dict)
    types: list[str] = field(default_factory=list)

    def type(self, name: str) -> str:
        """The FMI type of column ``name``."""
        return self.types[self.names.index(name)] if self.types else "Real"

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            return self.data[:, self.names.index(name)]
        except ValueError:
            raise UnknownNameError(f"no recorded variable {name!r}; have {self.names}"
                                   ) from None

    def __len__(self) -> int:
        return len(self.time)

    def to_structured(self) -> np.ndarray:
        """A structured numpy array with a named field per column, ``time`` first (Integer
        columns as int64, Boolean as bool)."""
        kinds = {"Real": float, "Integer": np.int64, "Boolean": bool}
        dtype = [("time", float)] + [(n, kinds[self.type(n)]) for n in self.names]
        out = np.empty(len(self.time), dtype=dtype)
        out["time"] = self.time
        for j, n in enumerate(self.names):
            out[n] = self.data[:, j]
        return out

    def to_csv(self, path: str | Path) -> Path:
        """Write ``time [s], name [unit], ...`` and one row per communication point; a
        column that is not Real says its type (``name [unit] (Integer)``) and holds whole
        numbers (Boolean: 0 or 1).

        A partial result (``error`` set) starts with one line ``# partial result: <error>``
        before the header, so the file itself says the run stopped early (pandas:
        ``read_csv(path, comment="#")``).
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        types = [self.type(n) for n in self.names]
        header = [f"{n} [{u}]" + ("" if t == "Real" else f" ({t})")
                  for n, u, t in zip(self.names, self.units, types)]
        real = [t == "Real" for t in types]
        with path.open("w", newline="") as f:
            if self.error is not None:
                f.write("# partial result: " + " ".join(str(self.error).split()) + "\n")
            w = csv.writer(f)
            w.writerow(["time [s]"] + header)
            for t, row in zip(self.time, self.data):
                w.writerow([time_text(t)] + [repr(float(v)) if r else str(int(v))
                                               for v, r in zip(row, real)])
        return path


def time_text(t: float) -> str:
    """A communication point as written: 15 significant digits, so grid points read as
    they were meant (``0.0003``, not ``0.00030000000000000003``)."""
    return format(float(t), ".15g")


class Recorder(Observer):
    """Keeps every ``decimation``-th communication point of the chosen outputs (an observer).

    ``record`` names outputs as ``"instance.variable"`` (default: every output); a name the
    plan does not have is an ``OptionError`` before anything is instantiated. The arrays are
    allocated once the run's length is known; a point is one row copy, no allocation.
    """

    def __init__(self, record: Sequence[str] | None = None, decimation: int = 1) -> None:
        self.record_names = None if record is None else list(record)
        self.decimation = max(1, int(decimation))
        self.names: list[str] = []
        self.units: list[str] = []
        self.types: list[str] = []
        self.rows = 0
        self.time = np.empty(0)
        self.data = np.empty((0, 0))
        self.values = np.empty(0)

    def prepare(self, plan: ExchangePlan) -> None:
        if self.record_names is None:
            self.columns = list(range(len(plan.names)))
        else:
            missing = [r for r in self.record_names if r not in plan.slot]
            if missing:
                raise OptionError(f"cannot record {missing}: not outputs of the system")
            self.columns = [plan.slot[r] for r in self.record_names]
        self.names = [plan.names[c] for c in self.columns]
        self.units = [plan.units[c] for c in self.columns]
        self.types = [plan.types[c] for c in self.columns]
        self.all_columns = self.columns == list(range(len(plan.names)))
        self._take = np.array(self.columns, dtype=np.intp)
        self._row = np.empty(len(self.columns))

    def simulation_initialized(self, run: Run) -> None:
        rows = run.n_steps // self.decimation + 1
        self.time = np.empty(rows)
        self.data = np.empty((rows, len(self.columns)))
        self.values = run.values
        self.rows = 0
        self.step_complete(0, run.start_time)

    def step_complete(self, k: int, t: float) -> None:
        """Record point ``k`` (time ``t``) from the master's output buffer."""
        if k % self.decimation:
            return
        r = self.rows
        self.time[r] = t
        if self.all_columns:
            self.data[r] = self.values
        else:  # into a preallocated row: no array is created per step
            self.data[r] = np.take(self.values, self._take, out=self._row)
        self.rows = r + 1

    def result(self, error: Exception | None = None) -> Result:
        r = self.rows
        return Result(self.time[:r].copy(), self.data[:r].copy(), list(self.names),
                      list(self.units), error, types=list(self.types))
