"""Progress in a log: sparse lines (one per tenth of the total), nothing for a short run,
and the process's label prefix on every line (``cosim reproduce --jobs``' workers)."""

from __future__ import annotations

import io

import pytest

from cosim.progress import Progress, label_runs


@pytest.fixture
def prefix():
    yield label_runs
    label_runs("")


def test_a_log_gets_one_line_per_tenth_not_one_per_update():
    log = io.StringIO()
    p = Progress(1000, "loop", stream=log, delay=0.0, interval=1e9)
    for _ in range(1000):
        p.update()
    lines = log.getvalue().splitlines()
    assert [line.split(":")[1].split()[0] for line in lines] == \
        [f"{k}/1000" for k in range(100, 1001, 100)]
    assert "\r" not in log.getvalue()


def test_a_run_shorter_than_the_delay_shows_nothing():
    log = io.StringIO()
    p = Progress(10, "short", stream=log, delay=60.0)
    for _ in range(10):
        p.update()
    assert log.getvalue() == ""


def test_every_label_of_a_worker_names_its_scenario(prefix):
    prefix("hdd_ptos: ")
    log = io.StringIO()
    p = Progress(2, "run", stream=log, delay=0.0)
    p.update(2)
    assert log.getvalue().startswith("hdd_ptos: run: 2/2 steps")
