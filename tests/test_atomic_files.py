"""Result files are whole or absent: a writer killed (kill -9) at any point of a CSV write
leaves the old file or the whole new one under the target name, never a truncated one; a
failed write (a full disk) leaves the old file; Ctrl-C and SIGTERM during a run leave its
partial CSV, marked, in place of an older result."""

from __future__ import annotations

import csv
import errno
import os
import random
import signal
from pathlib import Path

import numpy as np
import pytest
from conftest import in_dir, isolated
from cosim.master import simulate
from cosim.observer import Observer
from cosim.recorder import Result

from cosim import atomic, interrupt
from cosim.topologies.presliding import presliding_loop

ROWS = 500


def _result(version: int) -> Result:
    """A result whose every value is ``version``: a file mixing two writes shows."""
    return Result(np.arange(ROWS) * 1e-3, np.full((ROWS, 3), float(version)),
                  ["a.x", "a.v", "a.F"], ["m", "m/s", "N"])


def _versions(path: Path) -> set[float]:
    """The values of a CSV written from ``_result``, checking it is whole (every row)."""
    rows = list(csv.reader(path.open()))
    assert rows[0] == ["time [s]", "a.x [m]", "a.v [m/s]", "a.F [N]"]
    assert len(rows) == ROWS + 1 and rows[-1][0] == "0.499", f"{len(rows)} rows"
    return {float(v) for r in rows[1:] for v in r[1:]}


def _write_killed_at(path: Path, version: int, row: int | None) -> int:
    """Fork a child that writes ``_result(version)`` to ``path`` and kills itself with
    SIGKILL when the CSV writer reaches ``row`` (None: at the rename); its exit status."""
    pid = os.fork()
    if pid == 0:  # child: never returns
        try:
            real_writer = csv.writer

            def writer(f, *args, **kwargs):  # type: ignore[no-untyped-def]
                inner = real_writer(f, *args, **kwargs)

                class Killing:
                    n = 0

                    def writerow(self, r):  # type: ignore[no-untyped-def]
                        if self.n == row:
                            f.flush()  # what was written so far is on the disk
                            os.kill(os.getpid(), signal.SIGKILL)
                        self.n += 1
                        return inner.writerow(r)

                return Killing()

            def replace(*args):  # type: ignore[no-untyped-def]
                os.kill(os.getpid(), signal.SIGKILL)

            csv.writer = writer  # type: ignore[assignment]
            if row is None:
                atomic.os.replace = replace  # type: ignore[assignment]
            _result(version).to_csv(path)
        finally:
            os._exit(3)
    _, status = os.waitpid(pid, 0)
    return status


def test_kill_9_at_random_points_of_50_csv_writes_never_truncates(tmp_path):
    path = tmp_path / "run.csv"
    _result(0).to_csv(path)
    rng = random.Random(32)
    current = 0
    for version in range(1, 51):
        row = None if version % 10 == 0 else rng.randrange(ROWS + 1)
        status = _write_killed_at(path, version, row)
        assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL
        assert _versions(path) == {current}  # the old file, whole
        if version % 7 == 0:  # now and then a write that completes
            _result(version).to_csv(path)
            current = version
            assert _versions(path) == {version}
    leftovers = [p.name for p in tmp_path.iterdir() if p.name != "run.csv"]
    _result(99).to_csv(path)  # the next write removes the killed writers' temporary files
    assert leftovers and sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]


def test_a_write_failing_midway_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "run.csv"
    _result(1).to_csv(path)
    real_writer = csv.writer

    def full_disk(f, *args, **kwargs):  # type: ignore[no-untyped-def]
        inner = real_writer(f, *args, **kwargs)

        class Full:
            n = 0

            def writerow(self, r):  # type: ignore[no-untyped-def]
                self.n += 1
                if self.n == ROWS // 2:
                    raise OSError(errno.ENOSPC, "No space left on device")
                return inner.writerow(r)

        return Full()

    monkeypatch.setattr(csv, "writer", full_disk)
    with pytest.raises(OSError, match="No space"):
        _result(2).to_csv(path)
    monkeypatch.undo()
    assert _versions(path) == {1.0}
    assert [p.name for p in tmp_path.iterdir()] == ["run.csv"]


class _SignalAt(Observer):
    """Sends this process ``signum`` at communication point ``k`` (a Ctrl-C, a kill)."""

    def __init__(self, signum: int, k: int) -> None:
        self.signum, self.k = signum, k

    def step_complete(self, k: int, t: float) -> None:
        if k == self.k:
            os.kill(os.getpid(), self.signum)


def _interrupted_run(system, path: Path, signum: int) -> str:
    interrupt.install()
    try:
        simulate(system, 1.0, 1e-3, record=["mass.x"], csv=path,
                 observers=[_SignalAt(signum, 100)])
    except KeyboardInterrupt:
        return "KeyboardInterrupt"
    except SystemExit as exc:
        return f"SystemExit({exc.code})"
    return "finished"


@pytest.mark.parametrize(("signum", "raised", "said"), [
    (signal.SIGINT, "KeyboardInterrupt", "run interrupted (SIGINT) after t = 0.1 s"),
    (signal.SIGTERM, "SystemExit(143)", "run terminated (signal 15) after t = 0.1 s"),
])
def test_sigint_and_sigterm_leave_a_marked_partial_csv(fmu_dir, tmp_path, signum, raised,
                                                        said):
    path = tmp_path / "run.csv"
    path.write_text("time [s],mass.x [m]\n0,0\n")  # an older run's result
    system = in_dir(presliding_loop(S=1e3), fmu_dir)
    assert isolated(_interrupted_run, system, path, signum) == raised
    lines = path.read_text().splitlines()
    assert lines[0] == f"# partial result: {said}"
    assert lines[1] == "time [s],mass.x [m]"
    assert len(lines) == 2 + 101 and lines[-1].startswith("0.1,")  # points 0 .. 100
