"""Recording: an observer filling preallocated arrays at each communication point; results
written as CSV with units."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..atomic import open_replacing, replacing
from ..errors import OptionError, UnknownNameError
from .observer import Observer, Run

if TYPE_CHECKING:
    from .plan import ExchangePlan

RECORD_LIMIT = 2**30  # [bytes] a run's recorded values at most (their result copy doubles it)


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

    def rows(self, max_rows: int | None = None) -> np.ndarray:
        """Indices of the rows to write: all, or every k-th with the last (at most about
        ``max_rows``: a plotting resolution)."""
        n = len(self.time)
        if max_rows is None or n <= max_rows:
            return np.arange(n)
        stride = -(-n // max_rows)
        idx = np.arange(0, n, stride)
        return idx if idx[-1] == n - 1 else np.append(idx, n - 1)

    def to_csv(self, path: str | Path, max_rows: int | None = None) -> Path:
        """Write ``time [s], name [unit], ...`` and one row per communication point (or,
        with ``max_rows``, every k-th and the last); a column that is not Real says its
        type (``name [unit] (Integer)``) and holds whole numbers (Boolean: 0 or 1).

        A partial result (``error`` set) starts with one line ``# partial result: <error>``
        before the header, so the file itself says the run stopped early (pandas:
        ``read_csv(path, comment="#")``). The file is written whole or not at all
        (``cosim.atomic``): the old file stays until the new one is complete.
        """
        path = Path(path)
        keep = self.rows(max_rows)
        types = [self.type(n) for n in self.names]
        header = [f"{n} [{u}]" + ("" if t == "Real" else f" ({t})")
                  for n, u, t in zip(self.names, self.units, types)]
        real = [t == "Real" for t in types]
        with open_replacing(path) as f:
            if self.error is not None:
                f.write("# partial result: " + " ".join(str(self.error).split()) + "\n")
            w = csv.writer(f)
            w.writerow(["time [s]"] + header)
            for t, row in zip(self.time[keep], self.data[keep]):
                w.writerow([time_text(t)] + [repr(float(v)) if r else str(int(v))
                                               for v, r in zip(row, real)])
        return path

    def to_parquet(self, path: str | Path) -> Path:
        """Write every point as Parquet (pyarrow, zstd): a ``time`` column [s] and one per
        output with its type (float64, int64, bool); each field's metadata holds its unit
        and FMI type, the file's the error of a partial result (``partial``) and ``info``."""
        import json

        import pyarrow as pa
        import pyarrow.parquet as pq

        path = Path(path)
        arrow = {"Real": pa.float64(), "Integer": pa.int64(), "Boolean": pa.bool_()}
        fields = [pa.field("time", pa.float64(), metadata={"unit": "s"})]
        columns = [pa.array(self.time)]
        for j, (name, unit) in enumerate(zip(self.names, self.units)):
            kind = self.type(name)
            fields.append(pa.field(name, arrow[kind], metadata={"unit": unit, "type": kind}))
            values = self.data[:, j]
            columns.append(pa.array(values if kind == "Real" else
                                    values.astype(np.int64 if kind == "Integer" else bool)))
        meta = {"info": json.dumps(self.info, default=str)}
        if self.error is not None:
            meta["partial"] = " ".join(str(self.error).split())
        table = pa.Table.from_arrays(columns, schema=pa.schema(fields, metadata=meta))
        held, smooth = _encodings(table)
        with replacing(path) as tmp:
            pq.write_table(table, tmp, compression="zstd", compression_level=9,
                           use_dictionary=held, use_byte_stream_split=smooth)
        return path


def _encodings(table: Any) -> tuple[list[str], list[str]]:
    """Parquet encodings per column, both lossless: a dictionary for a column of few
    distinct values (held outputs, flags), byte-stream split for the other floats (a
    continuous signal: zstd then finds the exponent bytes alike). Together with zstd level 9
    they cut a DDVC run's file by 40% against dictionary encoding alone (7.6 -> 4.6 MB)."""
    import pyarrow as pa

    held, smooth = [], []
    for name, column in zip(table.column_names, table.columns):
        if len(np.unique(column.to_numpy())) * 20 < max(len(column), 1):
            held.append(name)
        elif column.type == pa.float64():
            smooth.append(name)
    return held, smooth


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

    def buffer_rows(self, n_steps: int) -> int:
        """Rows kept for a run of ``n_steps``: every ``decimation``-th point, point 0, and
        the point where an FMU ended the run."""
        return n_steps // self.decimation + 2

    def check_size(self, n_steps: int) -> None:
        """Refuse (``OptionError``) a run whose buffers, rows x (columns + time) x 8
        bytes, would pass ``RECORD_LIMIT``: said before anything is allocated."""
        rows = self.buffer_rows(n_steps)
        need = rows * (len(self.columns) + 1) * 8
        if need > RECORD_LIMIT:
            raise OptionError(
                f"recording {rows} points x {len(self.columns) + 1} columns would need "
                f"{need / 2**30:.3g} GiB, more than the limit of {RECORD_LIMIT / 2**30:g} GiB:"
                f" record fewer points (an output interval, decimation) or fewer outputs "
                f"(--record), or a shorter horizon")

    def simulation_initialized(self, run: Run) -> None:
        rows = self.buffer_rows(run.n_steps)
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

    def sample(self, t: float) -> None:
        """Record the output buffer at time ``t`` whatever the decimation (the point where
        an FMU ended the run), unless ``t`` is the last time recorded."""
        if not (self.rows and self.time[self.rows - 1] == t):
            self.step_complete(0, t)

    def column(self, slot: int) -> int | None:
        """The recorded column of output slot ``slot`` (None: not recorded)."""
        return self.columns.index(slot) if slot in self.columns else None

    def result(self, error: Exception | None = None) -> Result:
        r = self.rows
        return Result(self.time[:r].copy(), self.data[:r].copy(), list(self.names),
                      list(self.units), error, types=list(self.types))
