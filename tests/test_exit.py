"""Hosts exit cleanly after loading the built FMUs (the patched pythonfmu export library).

- The C host (``tests/c_host/fmi2_host.c``) under valgrind: no invalid read or write; the
  library as pythonfmu ships it shows the use after free in ``finalizePythonInterpreter``
  at every exit (the contrast that makes the check meaningful).
- A Python host (a plain script running the presliding loop with the master) under
  valgrind, and both hosts' exits counted over 200 runs each: no abort, no signal.
- The ``cosim`` command exits through a normal interpreter exit with ``main``'s code.

All but the last are marked slow (about 2 minutes together).

``bench/bench_exit.py`` counts 500 exits per host, patched and as shipped.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import pythonfmu
from conftest import REPO
from fmpy import extract, read_model_description

from cosim.build.fmu_env import environment

GCC = shutil.which("gcc")
VALGRIND = shutil.which("valgrind")
SHIPPED = (Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64"
           / "libpythonfmu-export.so")
PYTHON_HOST = """
import dataclasses, sys
from pathlib import Path
from cosim.master import simulate
from cosim.topologies.presliding import presliding_loop
simulate(dataclasses.replace(presliding_loop(), fmu_dir=Path(sys.argv[1])), 0.05, 1e-3)
"""


def invalid_accesses(valgrind_log: str) -> list[str]:
    """The 'Invalid read/write' reports of a valgrind log, each with its first frames.

    Left out: the loader's own over-read in ``is_dst`` (strncmp on an RPATH string while
    dlopen maps a library), which valgrind reports for ``python -c "import numpy"`` as well.
    """
    reports = re.split(r"==\d+== (?=Invalid (?:read|write))", valgrind_log)[1:]
    out = []
    for r in reports:
        head = "\n".join(r.splitlines()[:4])
        if "is_dst (dl-load.c" not in head:
            out.append(head)
    return out


@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    if GCC is None:
        pytest.skip("gcc is not installed")
    exe = tmp_path_factory.mktemp("c_host") / "fmi2_host"
    subprocess.run([GCC, "-O1", "-o", str(exe), str(REPO / "tests" / "c_host" / "fmi2_host.c"),
                    "-ldl"], check=True, capture_output=True, timeout=120)
    return exe


def c_host_run(exe: Path, fmu_dir: Path, where: Path, binary: bytes | None = None,
               valgrind: bool = False) -> subprocess.CompletedProcess:
    """Run the C host on UnitMass extracted to ``where`` (its library replaced by
    ``binary`` if given): 100 steps of 1 ms, then terminate, free, return from main."""
    fmu = fmu_dir / "UnitMass.fmu"
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    if not where.exists():
        extract(str(fmu), unzipdir=str(where))
    lib = where / "binaries" / "linux64" / "UnitMass.so"
    if binary is not None:
        lib.write_bytes(binary)
    args = [str(exe), str(lib), "UnitMass", md.guid, "file://" + str(where / "resources"),
            "0.001", "100", str(vr["u"]), "2.0", str(vr["x"])]
    env = {**os.environ, **environment()}
    if valgrind:
        args = [VALGRIND, "--error-limit=no"] + args
        env["PYTHONMALLOC"] = "malloc"
    return subprocess.run(args, env=env, capture_output=True, text=True, timeout=600)


@pytest.mark.slow
@pytest.mark.skipif(VALGRIND is None, reason="valgrind is not installed")
def test_c_host_exit_has_no_invalid_access_under_valgrind(c_host, fmu_dir, tmp_path):
    patched = c_host_run(c_host, fmu_dir, tmp_path / "patched", valgrind=True)
    assert patched.returncode == 0, patched.stderr[-2000:]
    assert "ERROR SUMMARY" in patched.stderr
    assert invalid_accesses(patched.stderr) == []
    shipped = c_host_run(c_host, fmu_dir, tmp_path / "shipped", SHIPPED.read_bytes(),
                         valgrind=True)
    found = invalid_accesses(shipped.stderr)
    assert found and all("finalizePythonInterpreter" in r for r in found), found


@pytest.mark.slow
@pytest.mark.skipif(VALGRIND is None, reason="valgrind is not installed")
def test_python_host_exit_has_no_invalid_access_under_valgrind(fmu_dir):
    run = subprocess.run([VALGRIND, "--error-limit=no", sys.executable, "-c", PYTHON_HOST,
                          str(fmu_dir)], cwd=REPO, env={**os.environ, "PYTHONMALLOC": "malloc"},
                         capture_output=True, text=True, timeout=1800)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "ERROR SUMMARY" in run.stderr
    assert invalid_accesses(run.stderr) == []


def _abnormal(runs: list[subprocess.CompletedProcess]) -> list[str]:
    return [f"exit {r.returncode}: {r.stderr.strip().splitlines()[-1:]}" for r in runs
            if r.returncode != 0]


@pytest.mark.slow
def test_python_host_exits_cleanly_200_times(fmu_dir):
    runs = [subprocess.run([sys.executable, "-c", PYTHON_HOST, str(fmu_dir)], cwd=REPO,
                           capture_output=True, text=True, timeout=300) for _ in range(200)]
    assert _abnormal(runs) == []


@pytest.mark.slow
def test_c_host_exits_cleanly_200_times(c_host, fmu_dir, tmp_path):
    runs = [c_host_run(c_host, fmu_dir, tmp_path / "UnitMass") for _ in range(200)]
    assert _abnormal(runs) == []
    assert all(float(r.stdout.split()[1]) == pytest.approx(0.01) for r in runs)  # u t^2 / 2


@pytest.mark.slow
def test_cosim_command_exit_codes():
    ok = subprocess.run([sys.executable, "-m", "cosim.cli", "list"], cwd=REPO,
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0 and "UnitMass" in ok.stdout, ok.stderr
    bad = subprocess.run([sys.executable, "-m", "cosim.cli", "run", "no_such_scenario"],
                         cwd=REPO, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2  # bad input (the CLI's exit-code table, README)
    assert "unknown scenario 'no_such_scenario'" in bad.stderr
    assert "Traceback" not in bad.stderr
