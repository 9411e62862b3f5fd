"""The results of a sweep: a Parquet dataset that only grows, one row per run.

The dataset is a directory of Parquet files (``part-*.parquet``), each written whole under a
hidden name and renamed into place, so a sweep killed at any moment leaves only complete
files; rows are flushed as they complete (at most ``flush_interval`` seconds apart), so a
kill loses at most that much work, which the next run of the spec redoes. A crashed run made
again (``--retry-crashed``) replaces its old row: the parts holding one are rewritten
without it (``drop_replaced``), in place, whole or not at all. Every file
carries the spec, the seed and the provenance as schema metadata
(``frictioncosim.sweep``), and every column its role and unit as field metadata; the
directory's ``_sweep.json`` holds the last spec run into it, for people. Any Parquet reader
opens the directory as one table (``pyarrow.parquet.read_table(path)``, pandas, polars,
DuckDB; names starting with ``_`` or ``.`` are skipped).
"""

from __future__ import annotations

import json
import os
import signal
import time
import uuid
from collections.abc import Collection, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from .spec import SpecError

META_KEY = b"frictioncosim.sweep"
SERIES = "series:"
RUN_FIELDS = (
    ("index", pa.int64(), "", "the run's number in the spec"),
    ("key", pa.string(), "", "sha256 of topology, run settings, metrics, parameters, "
     "provenance"),
    ("status", pa.string(), "", "ok, failed, timeout or crashed"),
    ("message", pa.string(), "", "one line: why the run failed"),
    ("wall_time", pa.float64(), "s", "wall-clock time of the run in its worker"),
    ("cpu_time", pa.float64(), "s", "CPU time of the run in its worker (null if lost)"),
    ("worker", pa.string(), "", "host:pid of the worker process"),
)


def field(name: str, kind: pa.DataType, role: str, unit: str, description: str = ""
          ) -> pa.Field:
    return pa.field(name, kind, metadata={"role": role, "unit": unit,
                                          "description": description})


def make_schema(parameters: Mapping[str, str], metrics: Mapping[str, str],
                series: Mapping[str, str], metadata: Mapping[str, Any]) -> pa.Schema:
    """The rows' schema: run fields, parameters, metrics and series (name -> unit each)."""
    fields = [field(n, k, "run", u, d) for n, k, u, d in RUN_FIELDS]
    fields += [field(n, pa.float64(), "parameter", u) for n, u in parameters.items()]
    fields += [field(n, pa.float64(), "metric", u) for n, u in metrics.items()]
    fields += [field(SERIES + n, pa.list_(pa.float64()), "series", u)
               for n, u in series.items()]
    return pa.schema(fields, metadata={META_KEY: json.dumps(metadata, default=str)})


def shape(schema: pa.Schema) -> list[tuple[str, str, str]]:
    """What two datasets must share to be one: each column's name, type and unit."""
    return [(f.name, f"list<{f.type.value_type}>" if pa.types.is_list(f.type) else str(f.type),
             (f.metadata or {}).get(b"unit", b"").decode()) for f in schema]


class ResultStore:
    """Rows of one dataset directory: what is done, appending, reading back."""

    def __init__(self, directory: Path, schema: pa.Schema, flush_interval: float = 1.0
                 ) -> None:
        self.directory = Path(directory)
        self.schema = schema
        self.flush_interval = flush_interval
        self.buffer: list[dict[str, Any]] = []
        self.last_flush = time.monotonic()
        self.directory.mkdir(parents=True, exist_ok=True)
        for part in self.parts()[:1]:
            old = pq.read_schema(part)
            if shape(old) != shape(schema):
                theirs, ours = dict(_columns(old)), dict(_columns(schema))
                diff = sorted(set(theirs.items()) ^ set(ours.items()))
                raise SpecError(
                    f"{self.directory} holds the rows of another sweep (its columns differ: "
                    f"{diff[0][0]!r}); give another output directory")

    def parts(self) -> list[Path]:
        return sorted(self.directory.glob("part-*.parquet"))

    def done(self, redo: Collection[str] = ()) -> set[str]:
        """Keys of every row stored, but those whose status is in ``redo``."""
        keys: set[str] = set()
        for part in self.parts():
            t = pq.read_table(part, columns=["key", "status"])
            keys.update(k for k, s in zip(t.column("key").to_pylist(),
                                          t.column("status").to_pylist()) if s not in redo)
        return keys

    def add(self, row: Mapping[str, Any]) -> None:
        """Buffer one row; flush when the last flush is ``flush_interval`` s old."""
        self.buffer.append(dict(row))
        if time.monotonic() - self.last_flush >= self.flush_interval:
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows as one new part file (atomically: hidden, renamed)."""
        self.last_flush = time.monotonic()
        if not self.buffer:
            return
        table = pa.Table.from_pylist(self.buffer, schema=self.schema)
        name = f"part-{time.time_ns():020d}-{os.getpid()}-{uuid.uuid4().hex[:8]}.parquet"
        with interrupts_held():  # a Ctrl-C lands after the rows are both written and let go
            self._write(table, self.directory / name)
            self.buffer = []

    def _write(self, table: pa.Table, path: Path) -> None:
        """``table`` as the part file ``path``, whole or not at all (hidden, renamed)."""
        tmp = path.with_name(f".{path.name}.tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, path)

    def drop_replaced(self) -> int:
        """Remove each row that a later row of the same key replaces (a crashed run made
        again): every part holding one is rewritten without it, in place and atomically,
        so the dataset keeps one row per run for any reader. How many rows went."""
        parts = self.parts()
        keys = [pq.read_table(p, columns=["key"]).column("key").to_pylist() for p in parts]
        last = {k: (i, j) for i, ks in enumerate(keys) for j, k in enumerate(ks)}
        dropped = 0
        for i, (part, ks) in enumerate(zip(parts, keys)):
            keep = [j for j, k in enumerate(ks) if last[k] == (i, j)]
            if len(keep) == len(ks):
                continue
            with interrupts_held():
                if keep:
                    self._write(pq.read_table(part, schema=self.schema).take(keep), part)
                else:
                    part.unlink()
            dropped += len(ks) - len(keep)
        return dropped

    def read(self, keys: Iterable[str] | None = None) -> pa.Table:
        """Every stored row (or those with ``keys``), one per key (the latest), in run
        order."""
        parts = self.parts()
        if not parts:
            return self.schema.empty_table()
        table = pa.concat_tables([pq.read_table(p, schema=self.schema) for p in parts])
        wanted = None if keys is None else set(keys)
        latest = {key: i for i, key in enumerate(table.column("key").to_pylist())
                  if wanted is None or key in wanted}
        table = table.take(sorted(latest.values()))
        order = sorted(range(table.num_rows), key=table.column("index").to_pylist().__getitem__)
        return table.take(order).replace_schema_metadata(self.schema.metadata)

    def write_description(self, data: Mapping[str, Any]) -> None:
        """``_sweep.json``: the last spec, seed and provenance run into this directory."""
        path = self.directory / "_sweep.json"
        tmp = path.with_name("._sweep.json.tmp")
        tmp.write_text(json.dumps(data, indent=2, default=str) + "\n")
        os.replace(tmp, path)


@contextmanager
def interrupts_held() -> Iterator[None]:
    """SIGINT held back (where the platform can) while the block runs, delivered after."""
    mask = getattr(signal, "pthread_sigmask", None)
    if mask is None:
        yield
        return
    old = mask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        mask(signal.SIG_SETMASK, old)


def _columns(schema: pa.Schema) -> Sequence[tuple[str, tuple[str, str]]]:
    return [(n, (t, u)) for n, t, u in shape(schema)]


def metadata(table: pa.Table) -> dict[str, Any]:
    """The ``frictioncosim.sweep`` metadata of a table read from a dataset."""
    raw = (table.schema.metadata or {}).get(META_KEY)
    return {} if raw is None else dict(json.loads(raw))


def units(schema: pa.Schema) -> dict[str, str]:
    """Column name -> unit."""
    return {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in schema}


def roles(schema: pa.Schema) -> dict[str, str]:
    """Column name -> role (run, parameter, metric, series)."""
    return {f.name: (f.metadata or {}).get(b"role", b"").decode() for f in schema}
