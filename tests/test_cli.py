"""The ``cosim`` command with the mistakes people make: one line naming the problem and the
documented exit code, never a traceback; outputs where the user said, not in the current
directory.

Every case runs the real command (``python -m cosim.cli``, the same ``entry`` as the
installed ``cosim`` script) in a fresh process, from an empty working directory, with the
results folder pointed at a temporary one. The cases run a few at a time (each is a
process start).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from conftest import isolated

REPO = Path(__file__).resolve().parent.parent


def cosim(args: list[str], cwd: Path, results: Path, fmu_dir: Path,
          timeout: float = 300) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "COSIM_RESULTS_DIR": str(results), "COSIM_FMU_DIR": str(fmu_dir)}
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory, fmu_dir: Path) -> dict[str, Path]:
    """Bad files of every kind, and a working directory that must stay empty."""
    d = tmp_path_factory.mktemp("cli")
    (d / "garbage.fmu").write_text("not a zip")
    with zipfile.ZipFile(d / "empty.fmu", "w") as z:
        z.writestr("readme.txt", "a zip without modelDescription.xml")
    with zipfile.ZipFile(d / "empty.ssp", "w") as z:
        z.writestr("readme.txt", "a zip without SystemStructure.ssd")
    (d / "bad.toml").write_text("topology = [unclosed\n")
    (d / "unknown.toml").write_text('topology = "presliding"\nstopp = 1.0\n')
    (d / "escape.toml").write_text('name = "../../escape"\ntopology = "presliding"\n')
    (d / "no_step.ssd").write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/'
        'SystemStructureDescription" version="1.0" name="s"><ssd:System name="s">'
        '<ssd:Elements><ssd:Component name="g" source="Gain.fmu"/></ssd:Elements>'
        '</ssd:System></ssd:SystemStructureDescription>\n')
    (d / "Gain.fmu").write_bytes((fmu_dir / "Gain.fmu").read_bytes())
    work = d / "work"
    work.mkdir()
    return {"dir": d, "work": work, "results": d / "results", "fmus": fmu_dir}


MASS = "{fmus}/UnitMass.fmu"
BAD_INPUTS = [
    # (arguments, words the one line must contain)
    (["run", "nope"], "unknown scenario 'nope'"),
    (["run"], "the following arguments are required: target"),
    (["bogus"], "invalid choice: 'bogus'"),
    (["run", "presliding_pid", "--step", "1e-3"], "--step: applies to an SSP package or an FMU"),
    (["run", "presliding_pid", "--mode", "delayed"], "--mode: applies to an SSP package"),
    (["run", MASS, "--step", "0"], "'0' is not a positive time"),
    (["run", MASS, "--step", "-0.001"], "'-0.001' is not a positive time"),
    (["run", MASS, "--step", "-1e-3"], "argument --step: expected one argument"),
    (["run", MASS, "--step", "nan"], "'nan' is not a finite time"),
    (["run", MASS, "--stop", "inf"], "'inf' is not a finite time"),
    (["run", MASS, "--stop", "abc"], "'abc' is not a number"),
    (["run", MASS, "--start", "1", "--stop", "0.5"], "stop time 0.5 s is not after the start"),
    (["run", MASS, "--stop", "1", "--step", "0.3"], "not a whole number of steps of 0.3 s"),
    (["run", MASS, "--stop", "1e300", "--step", "1e-300"], "more than 2**53"),
    (["run", MASS, "--mode", "nope"], "argument --mode: invalid choice: 'nope'"),
    (["run", MASS, "--record", "UnitMass.nope"], "cannot record ['UnitMass.nope']"),
    (["run", MASS, "--start-values", "m"], "NAME VALUE pairs; 'm' has no value"),
    (["run", MASS, "--start-values", "m", "-1"], "'m' = -1 outside its declared range"),
    (["run", MASS, "--start-values", "mass", "1"], "unknown parameter 'mass'"),
    (["run", MASS, "--start-values", "x", "1"], "'x' has causality 'output'"),
    (["run", MASS, "--start-values", "m", "heavy"], "'m' = 'heavy' is a string"),
    (["run", "{fmus}/VelocitySensorRotational.fmu", "--start-values", "seed", "1.5"],
     "'seed' = 1.5 is not a whole number"),
    (["run", MASS, "--step", "0.1", "--stop", "1", "--output-interval", "0.15"],
     "--output-interval 0.15 s is not a whole multiple"),
    (["run", MASS, "--quick"], "--quick: applies to a paper scenario"),
    (["run", "{dir}/missing.fmu"], "no such FMU file"),
    (["run", "{dir}/garbage.fmu"], "garbage.fmu: not an FMU"),
    (["run", "{dir}/empty.fmu"], "empty.fmu"),
    (["run", MASS, "--csv", "/proc/cosim/out.csv"], "/proc/cosim"),
    (["run", "{dir}/missing.ssp"], "missing.ssp"),
    (["run", "{dir}/empty.ssp"], "SystemStructure.ssd"),
    (["run", "{dir}/no_step.ssd"], "give --stop and --step"),
    (["run", "{dir}/no_step.ssd", "--stop", "1", "--step", "1e-3", "--start-values", "K", "1"],
     "--start-values applies to an FMU run"),
    (["run", "{dir}/no_step.ssd", "--stop", "1", "--step", "1e-3", "--interface", "me"],
     "--interface: applies to an FMU run"),
    (["run", MASS, "--interface", "fmi"], "argument --interface: invalid choice: 'fmi'"),
    (["run", MASS, "--interface", "me"], "UnitMass.fmu is not a Model Exchange FMU"),
    (["run", MASS, "--algebraic-loops", "solve"], "--algebraic-loops: invalid choice"),
    (["run", "presliding_pid", "--algebraic-loops", "iterate"],
     "--algebraic-loops: applies to an SSP package or an FMU run"),
    (["export-ssp"], "give a topology name"),
    (["export-ssp", "nope"], "unknown topology 'nope'"),
    (["study", "nope"], "unknown scenario 'nope'"),
    (["sweep", "{dir}/missing.toml"], "no such sweep spec"),
    (["sweep", "{dir}/bad.toml"], "not valid TOML"),
    (["sweep", "{dir}/unknown.toml"], "stopp"),
    (["sweep", "{dir}/escape.toml"], "'../../escape' is not a plain folder name"),
    (["sweep", "{dir}/unknown.toml", "--workers", "0"], "'0' is not at least 1"),
    (["sweep", "{dir}/unknown.toml", "--timeout", "-1"], "'-1' is not a positive time"),
    (["reproduce", "--jobs", "0"], "'0' is not at least 1"),
    (["reproduce", "--jobs", "two"], "'two' is not a whole number"),
    (["info", "{dir}/missing.fmu"], "no such FMU file"),
    (["info", "{dir}/garbage.fmu"], "not an FMU"),
    (["validate", "{dir}/garbage.fmu"], "not an FMU"),
    (["--log-level", "loud", "list"], "argument --log-level: invalid choice: 'loud'"),
]


def _fill(args: list[str], files: dict[str, Path]) -> list[str]:
    return [a.format(dir=files["dir"], fmus=files["fmus"]) for a in args]


# The fast lane runs three cases (a step, a start value, a corrupt FMU); the slow lane the
# rest.
FAST_BAD_INPUTS = {"'0' is not a positive time", "unknown parameter 'mass'", "empty.fmu"}
assert FAST_BAD_INPUTS <= {words for _, words in BAD_INPUTS}


@pytest.mark.parametrize("lane", ["fast", pytest.param("rest", marks=pytest.mark.slow)])
def test_every_bad_input_is_one_line_and_exit_code_2(files, lane):
    cases = [case for case in BAD_INPUTS if (case[1] in FAST_BAD_INPUTS) == (lane == "fast")]
    with ThreadPoolExecutor(max_workers=3) as pool:
        runs = list(pool.map(lambda case: cosim(_fill(case[0], files), files["work"],
                                                files["results"], files["fmus"]),
                             cases))
    assert len(BAD_INPUTS) >= 30 and cases
    for (args, words), p in zip(cases, runs):
        lines = p.stderr.strip().splitlines()
        assert p.returncode == 2, (args, p.returncode, p.stderr)
        assert len(lines) == 1 and lines[0].startswith("cosim: error: "), (args, p.stderr)
        assert "Traceback" not in p.stderr and words in lines[0], (args, words, lines)
    assert list(files["work"].iterdir()) == []  # nothing landed in the working directory


def test_a_run_that_fails_exits_1_and_keeps_its_partial_result(files):
    """A 1e-12 kg mass under 1e300 N overflows: the FMU refuses the step (exit 1); its
    infinite acceleration, which would stop the run first, is let through here."""
    csv = files["dir"] / "fail.csv"
    p = cosim(["run", f"{files['fmus']}/UnitMass.fmu", "--start-values", "m", "1e-12", "u",
               "1e300", "--stop", "1", "--step", "0.1", "--csv", str(csv), "--non-finite",
               "ignore"],
              files["work"], files["results"], files["fmus"])
    assert p.returncode == 1, p.stderr
    (line,) = p.stderr.strip().splitlines()
    assert "fmi2DoStep returned fmi2Discard" in line and "'UnitMass'" in line
    assert csv.read_text().startswith("# partial result:")


def test_a_single_fmu_run_lands_where_the_user_said(files):
    out = files["dir"] / "elsewhere"
    p = cosim(["--output-dir", str(out), "run", f"{files['fmus']}/UnitMass.fmu",
               "--start-values", "u", "2", "m", "4", "--stop", "1", "--step", "0.1",
               "--output-interval", "0.2", "--record", "UnitMass.x", "--mode", "jacobi"],
              files["work"], files["results"], files["fmus"])
    assert p.returncode == 0, p.stderr
    lines = (out / "runs" / "UnitMass.csv").read_text().splitlines()
    assert lines[0] == "time [s],UnitMass.x [m]"
    rows = [tuple(map(float, line.split(","))) for line in lines[1:]]
    assert [t for t, _ in rows] == [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]  # round time stamps
    assert all(abs(x - 0.25 * t * t) < 1e-15 for t, x in rows)  # x = (u / m) t^2 / 2
    assert list(files["work"].iterdir()) == []


def test_version_help_and_info(files):
    v = cosim(["--version"], files["work"], files["results"], files["fmus"])
    assert v.returncode == 0 and v.stdout.startswith("cosim ")
    h = cosim(["--help"], files["work"], files["results"], files["fmus"])
    assert h.returncode == 0 and "Exit codes: 0 success" in h.stdout and "``" not in h.stdout
    i = cosim(["info", f"{files['fmus']}/Gain.fmu"], files["work"], files["results"],
              files["fmus"])
    assert i.returncode == 0 and "Co-Simulation" in i.stdout and " K " in i.stdout
    val = cosim(["validate", f"{files['fmus']}/Gain.fmu"], files["work"], files["results"],
                files["fmus"])
    assert val.returncode == 0 and "valid" in val.stdout


@pytest.mark.slow
def test_ctrl_c_exits_130(files):
    env = {**os.environ, "COSIM_RESULTS_DIR": str(files["results"]),
           "COSIM_FMU_DIR": str(files["fmus"])}
    p = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", "presliding_pid"],
                         cwd=files["work"], env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    time.sleep(8.0)  # built, and well into the runs
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert err.strip().splitlines()[-1] == "cosim: interrupted"


@pytest.mark.slow
def test_a_package_run_reports_its_coupling_error(files):
    ssp = files["dir"] / "pre.ssp"
    x = cosim(["export-ssp", "presliding", "-o", str(ssp)], files["work"], files["results"],
              files["fmus"])
    assert x.returncode == 0, x.stderr
    p = cosim(["run", str(ssp), "--stop", "0.3", "--coupling-error", "mass.x"], files["work"],
              files["results"], files["fmus"])
    assert p.returncode == 0, p.stderr
    line = next(s for s in p.stdout.splitlines() if s.startswith("coupling error: mass.x"))
    assert "monolithic reference" in line and float(line.split("max ")[1].split()[0]) < 1e-5


def _scenarios_into(results: Path, names: list[str], jobs: int) -> dict[str, list[dict]]:
    """``cosim reproduce``'s scenario step (quick) into ``results``: metric rows by
    scenario."""
    from cosim.reproduce import run_scenarios

    os.environ["COSIM_RESULTS_DIR"] = str(results)
    done = run_scenarios(names, True, jobs)
    return {name: outcome.rows for name, (_, outcome) in zip(names, done)}


@pytest.mark.slow
def test_reproduce_jobs_give_the_results_of_one_job(tmp_path, fmu_dir, monkeypatch):
    """Two scenarios in two worker processes of the sweep's pool write what one scenario run
    in the calling process writes: the same metric rows and the same time series, bit for
    bit; each scenario's rows in its own order."""
    monkeypatch.setenv("COSIM_FMU_DIR", str(fmu_dir))
    two = isolated(_scenarios_into, tmp_path / "two", ["hdd_ptos", "tustin_ekf"], 2)
    one = isolated(_scenarios_into, tmp_path / "one", ["tustin_ekf"], 1)
    assert list(two) == ["hdd_ptos", "tustin_ekf"]
    assert two["hdd_ptos"] and all(r["scenario"] == "hdd_ptos" for r in two["hdd_ptos"])
    assert repr(two["tustin_ekf"]) == repr(one["tustin_ekf"])  # nan == nan, as written
    series = sorted(f.name for f in (tmp_path / "one" / "tustin_ekf").glob("*.csv"))
    assert "sine_wfc.csv" in series
    for name in series:
        assert (tmp_path / "two" / "tustin_ekf" / name).read_bytes() == \
            (tmp_path / "one" / "tustin_ekf" / name).read_bytes(), name
