"""Result files a person opens: a CSV at a plotting resolution with round time stamps, and
every point in a Parquet file beside it, with units, types and a partial run's error."""

from __future__ import annotations

import csv

import numpy as np
import pyarrow.parquet as pq
from conftest import in_dir, isolated

from cosim.engine.master import simulate
from cosim.engine.recorder import Result
from cosim.topologies.presliding import presliding_loop


def _run(system, path):
    res = simulate(system, 1.0, 1e-3, record=["mass.x", "pid.u"], csv=path, csv_points=100)
    return res.time, res.data


def test_a_decimated_csv_and_a_full_parquet(fmu_dir, tmp_path):
    path = tmp_path / "loop.csv"
    time, data = isolated(_run, in_dir(presliding_loop(S=1e3), fmu_dir), path)
    rows = list(csv.reader(path.open()))[1:]
    assert len(rows) == 92 and rows[-1][0] == "1"  # every 11th point (1001 / 100) and the last
    assert [r[0] for r in rows[:3]] == ["0", "0.011", "0.022"]
    np.testing.assert_array_equal([float(r[1]) for r in rows[:-1]], data[::11, 0])
    table = pq.read_table(tmp_path / "loop.parquet")
    assert table.num_rows == len(time) == 1001
    np.testing.assert_array_equal(table.column("time").to_numpy(), time)
    np.testing.assert_array_equal(table.column("mass.x").to_numpy(), data[:, 0])
    assert table.schema.field("pid.u").metadata[b"unit"] == b"N"


def test_parquet_keeps_types_and_says_a_result_is_partial(tmp_path):
    res = Result(np.array([0.0, 0.5]), np.array([[1.5, 3.0, 1.0], [2.5, 4.0, 0.0]]),
                 ["a.x", "a.n", "a.on"], ["m", "", ""], RuntimeError("stopped at 0.5 s"),
                 types=["Real", "Integer", "Boolean"])
    table = pq.read_table(res.to_parquet(tmp_path / "p.parquet"))
    assert [str(f.type) for f in table.schema] == ["double", "double", "int64", "bool"]
    assert table.column("a.n").to_pylist() == [3, 4]
    assert table.column("a.on").to_pylist() == [True, False]
    assert table.schema.metadata[b"partial"] == b"stopped at 0.5 s"
