"""The sweep engine (cosim.sweep): specs, sampling, runs equal to single simulations,
resuming a killed sweep, fault isolation, the Dask path.

The sweep's worker processes are forked children of the test process; the test process
itself never instantiates an FMU (the reference simulations run in ``isolated`` children).
"""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import sweep_faults
from conftest import REPO, bits, in_dir, isolated

from cosim.errors import InputError, OptionError
from cosim.sweep import SpecError, SweepSpec, cases, load_spec, run_sweep
from cosim.sweep.cluster import (
    check_workers,
    fmu_on_worker,
    import_distributed,
    missing_fmus,
    receive_fmus,
    sha256,
    worker_info,
)
from cosim.sweep.spec import Distribution, MetricSpec, Values

SIGNALS = {"error": "pid.e", "output": "mass.x", "velocity": "mass.v",
           "reference": "reference.r"}
SERIES = ("mass.x", "mass.v", "pid.u", "friction.F")
METRICS = tuple(MetricSpec(n, n) for n in ("rmd", "peak_error", "steady_state_error",
                                            "dead_zone", "stick_slip_time"))
TIMING = ("wall_time", "cpu_time", "worker")


def grid_spec(fmu_dir: Path, **changes) -> SweepSpec:
    """20 runs of the presliding loop: 5 stiffnesses x 4 integral gains, 0.2 s at 1 ms."""
    spec = SweepSpec(
        topology="presliding", fmu_dir=fmu_dir, stop=0.2, name="grid",
        parameters={"friction.S": Values((1e2, 3e2, 1e3, 3e3, 1e4), log=True),
                    "pid.Ki": Values((2e4, 2.2e4, 2.4e4, 2.6e4))},
        metrics=METRICS, signals=SIGNALS, series=SERIES)
    return replace(spec, **changes)


def same_rows(a: list[dict], b: list[dict]) -> list[str]:
    """Differences between two row lists, timing and worker aside (floats bitwise)."""
    out = []
    if len(a) != len(b):
        return [f"{len(a)} rows != {len(b)} rows"]
    for ra, rb in zip(a, b):
        for k in ra:
            if k in TIMING:
                continue
            x, y = ra[k], rb[k]
            if isinstance(x, float) or isinstance(x, list):
                x, y = bits(x if isinstance(x, list) else [x]), \
                    bits(y if isinstance(y, list) else [y]) if y is not None else None
            if x != y:
                out.append(f"run {ra['index']}: {k}: {ra[k]!r} != {rb[k]!r}")
    return out


# --- the spec, as data (no FMU) -----------------------------------------------------------
def test_a_toml_spec_reads_into_its_parts(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("""
topology = "presliding"
stop = 0.5
samples = 8
seed = 3
sampling = "monte-carlo"
timeout = 30
[parameters]
"friction.S" = {start = 1e2, stop = 1e4, num = 3, scale = "log"}
"pid.Ki" = [2e4, 2.4e4]
"friction.Fc" = {distribution = "normal", mean = 1.0, std = 0.1, low = 0.5}
"mass.m" = {distribution = "log-uniform", low = 0.5, high = 2.0}
[signals]
error = "pid.e"
[metrics]
rmd = {}
"late peak" = {kind = "peak_error", t_from = 0.1}
mine = {function = "sweep_faults:faulty", unit = "m"}
[series]
record = ["mass.x"]
decimation = 5
""")
    spec = load_spec(path)
    assert spec.parameters["friction.S"] == Values((1e2, 1e3, 1e4), log=True)
    assert spec.parameters["friction.Fc"] == Distribution("normal", 0.5, math.inf, 1.0, 0.1)
    assert [m.name for m in spec.metrics] == ["rmd", "late peak", "mine"]
    assert spec.metrics[1].kind == "peak_error" and spec.metrics[1].options == {"t_from": 0.1}
    assert (spec.samples, spec.seed, spec.timeout, spec.decimation) == (8, 3, 30.0, 5)
    runs = cases(spec)
    assert len(runs) == 3 * 2 * 8 and [c.index for c in runs] == list(range(48))
    fc = np.array([c.values["friction.Fc"] for c in runs])
    m = np.array([c.values["mass.m"] for c in runs])
    assert fc.min() >= 0.5 and 0.5 <= m.min() and m.max() <= 2.0
    # every grid point gets the same draws (common random numbers)
    assert np.array_equal(fc[:8], fc[8:16]) and np.array_equal(m[:8], m[-8:])
    assert runs[0].nested()["friction"] == {"S": 100.0, "Fc": fc[0]}


@pytest.mark.parametrize("text,key", [
    ('topology = "presliding"\nstops = 1', "stops"),
    ('stop = 1', "topology"),
    ('topology = "presliding"\n[parameters]\nS = [1, 2]', "parameters.S"),
    ('topology = "presliding"\n[parameters]\n"friction.S" = {distribution = "gamma"}',
     "parameters.'friction.S'.distribution"),
    ('topology = "presliding"\n[parameters]\n"friction.S" = {distribution = "uniform", '
     'low = 2, high = 1}\n', "parameters.'friction.S'.low"),
    ('topology = "presliding"\n[parameters]\n"friction.S" = {distribution = "uniform", '
     'low = 1, high = 2}\n', "samples"),
    ('topology = "presliding"\n[metrics]\nrms = {}', "metrics.rms"),
    ('topology = "presliding"\n[metrics]\nrmd = {band = 1}', "metrics.rmd.band"),
    ('topology = "presliding"\nsampling = "sobol"', "sampling"),
    ('topology = "presliding"\n[metrics]\nx = {function = "nope:f"}', "metrics.x.function"),
    ('topology = [1', "not valid TOML"),
    ('topology = "presliding"', "metrics: missing"),
])
def test_a_bad_spec_is_one_input_error_naming_file_and_key(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text + "\n")
    with pytest.raises(SpecError) as info:
        load_spec(path)
    assert isinstance(info.value, InputError)
    assert str(info.value).startswith(f"{path}: ") and key in str(info.value)
    assert "\n" not in str(info.value)


def test_checks_against_the_system_come_before_any_worker(fmu_dir, tmp_path):
    """Unknown parameter, output or signal, a value outside the FMU's declared range: a
    SpecError, and nothing stored."""
    for changes, key in [
        ({"parameters": {"friction.Q": Values((1.0,))}}, "'friction.Q'"),
        ({"parameters": {"fiction.S": Values((1.0,))}}, "'fiction.S'"),
        ({"series": ("mass.y",)}, "series.record"),
        ({"signals": {"error": "pid.err"}}, "signals.error"),
        ({"signals": {}}, "signals.error"),
        ({"topology": "presliding_nope"}, "topology"),
        ({"parameters": {"friction.Fc": Values((1.0, -1.0))}},
         r"parameters\.'friction\.Fc': instance 'friction': parameter 'Fc' = -1\.0 outside "
         r"its declared range \[0\.0, "),
        ({"parameters": {"friction.Fc": Distribution("uniform", -0.5, 1.0)}, "samples": 2},
         r"parameters\.'friction\.Fc': .*'Fc' = -0\.5 outside"),
        ({"parameters": {"friction.Fc": Distribution("normal", mean=0.0, std=1.0)},
          "samples": 8}, r"parameters\.'friction\.Fc'\.low: missing: a draw of -\d.* lies "
         r"below the declared min 0\.0 of friction\.Fc; truncate the distribution there"),
    ]:
        with pytest.raises(SpecError, match=key):
            run_sweep(grid_spec(fmu_dir, **changes), out=tmp_path / "x", progress=False)
    assert not (tmp_path / "x").exists()


def test_latin_hypercube_draws_are_stratified_and_repeat_with_the_seed():
    spec = SweepSpec(topology="presliding", samples=50, seed=11, parameters={
        "friction.S": Distribution("log-uniform", 1e2, 1e4),
        "friction.Fc": Distribution("uniform", 0.5, 1.5)})
    runs = cases(spec)
    fc = np.array([c.values["friction.Fc"] for c in runs])
    logs = np.log10([c.values["friction.S"] for c in runs])
    # one draw in each of the 50 equal-probability strata of every parameter
    assert sorted(np.floor((fc - 0.5) * 50).astype(int)) == list(range(50))
    assert sorted(np.floor((logs - 2.0) / 2.0 * 50).astype(int)) == list(range(50))
    assert [c.values for c in cases(spec)] == [c.values for c in runs]
    other = cases(replace(spec, seed=12))
    assert all(a.values != b.values for a, b in zip(runs, other))
    mc = cases(replace(spec, sampling="monte-carlo"))
    assert sorted(np.floor((np.array([c.values["friction.Fc"] for c in mc]) - 0.5) * 50)
                  .astype(int)) != list(range(50))  # 50 independent draws: not stratified


# --- runs equal single simulations --------------------------------------------------------
def _fresh_runs(fmu_dir, rows):
    """Each row's run as one fresh simulate call: (series bits, metric values) per run."""
    from cosim.engine.master import simulate
    from cosim.sweep.measures import bind
    from cosim.topologies.presliding import presliding_loop

    spec = grid_spec(fmu_dir)
    system = in_dir(presliding_loop(1e3), fmu_dir)
    out = []
    for row in rows:
        s = system.with_parameters("friction", S=row["friction.S"]) \
            .with_parameters("pid", Ki=row["pid.Ki"])
        res = simulate(s, 0.2, 1e-3)
        metrics = bind(spec, dict(zip(res.names, res.units)))
        out.append(({n: bits(res[n]) for n in SERIES}, bits(res.time),
                    {m.name: m(res) for m in metrics}))
    return out


def test_a_20_run_grid_equals_20_single_simulate_calls_bitwise(fmu_dir, tmp_path):
    res = run_sweep(grid_spec(fmu_dir), out=tmp_path / "grid", workers=2, progress=False,
                    plots=False)
    rows = res.rows()
    assert res.counts()["ok"] == 20 and res.ran == 20 and [r["index"] for r in rows] == \
        list(range(20))
    assert len({r["worker"] for r in rows}) <= 2  # 20 runs on 2 reused Simulations
    fresh = isolated(_fresh_runs, fmu_dir, rows)
    for row, (series, time_bits, metrics) in zip(rows, fresh):
        assert bits(row["series:time"]) == time_bits
        for n in SERIES:
            assert bits(row[f"series:{n}"]) == series[n], (row["index"], n)
        for name, value in metrics.items():
            assert bits([row[name]]) == bits([value]), (row["index"], name)
    # the parameters moved the results: the grid is not 20 copies of one run
    assert len({r["rmd"] for r in rows}) == 20


def test_a_user_metric_that_names_what_it_reads_records_only_that(fmu_dir, tmp_path):
    one = {"friction.S": Values((1e3,))}
    reads = MetricSpec("n", function="sweep_faults:outputs_seen",
                       options={"reads": ["pid.e", "mass.x"]})
    res = run_sweep(grid_spec(fmu_dir, parameters=one, series=(), metrics=(reads,)),
                    out=tmp_path / "reads", workers=1, progress=False, plots=False)
    assert res.rows()[0]["n"] == 2.0
    anything = MetricSpec("n", function="sweep_faults:outputs_seen")
    res = run_sweep(grid_spec(fmu_dir, parameters=one, series=(), metrics=(anything,)),
                    out=tmp_path / "all", workers=1, progress=False, plots=False)
    from cosim.engine.master import Simulation
    from cosim.topologies.presliding import presliding_loop

    outputs = Simulation(in_dir(presliding_loop(1e3), fmu_dir), 1e-3).plan.names
    assert res.rows()[0]["n"] == len(outputs) > 2  # nothing instantiated in this process
    wrong = MetricSpec("n", function="sweep_faults:outputs_seen", options={"reads": ["pid.x"]})
    with pytest.raises(SpecError, match=r"metrics\.n\.reads: 'pid.x' is not an output"):
        run_sweep(grid_spec(fmu_dir, parameters=one, metrics=(wrong,)), out=tmp_path / "w",
                  progress=False)


@pytest.mark.slow
def test_the_dataset_carries_spec_seed_provenance_and_units(fmu_dir, tmp_path):
    spec = grid_spec(fmu_dir, parameters={"friction.S": Values((1e3,))})
    res = run_sweep(spec, out=tmp_path / "one", workers=1, progress=False)
    table = pq.read_table(tmp_path / "one" / "runs")
    import json

    meta = json.loads(table.schema.metadata[b"frictioncosim.sweep"])
    assert meta["spec"]["topology"] == "presliding" and meta["runs"] == 1
    assert meta["provenance"]["fmus"]["friction"]["model"] == \
        "PreslidingFrictionTranslational"
    assert meta["provenance"]["project"] == "frictioncosim"
    units = {f.name: f.metadata[b"unit"].decode() for f in table.schema}
    assert units["friction.S"] == "1/m" and units["rmd"] == "m" and units["dead_zone"] == "s"
    assert units["series:mass.v"] == "m/s"
    assert (tmp_path / "one" / "summary.md").exists() and len(res.plots) == 1 + len(METRICS)
    assert "| rmd | m | 1 |" in res.summary


def _lhs_spec(fmu_dir, seed):
    return SweepSpec(topology="presliding", fmu_dir=fmu_dir, stop=0.1, samples=6, seed=seed,
                     parameters={"friction.S": Distribution("log-uniform", 1e2, 1e4),
                                 "friction.Fc": Distribution("uniform", 0.5, 1.5)},
                     metrics=METRICS[:2], signals=SIGNALS, name="lhs")


@pytest.mark.slow
def test_the_same_seed_gives_the_same_rows(fmu_dir, tmp_path):
    a = run_sweep(_lhs_spec(fmu_dir, 5), out=tmp_path / "a", workers=2, progress=False,
                  plots=False).rows()
    b = run_sweep(_lhs_spec(fmu_dir, 5), out=tmp_path / "b", workers=1, progress=False,
                  plots=False).rows()
    assert same_rows(a, b) == []
    c = run_sweep(_lhs_spec(fmu_dir, 6), out=tmp_path / "c", workers=1, progress=False,
                  plots=False).rows()
    assert all(x["friction.S"] != y["friction.S"] for x, y in zip(a, c))
    assert all(x["key"] != y["key"] for x, y in zip(a, c))


def test_a_spec_without_seed_records_one_and_resumes_with_it(fmu_dir, tmp_path):
    spec = replace(_lhs_spec(fmu_dir, 0), seed=None, samples=2)
    first = run_sweep(spec, out=tmp_path / "s", workers=1, progress=False, plots=False)
    assert first.spec.seed is not None and first.ran == 2
    from cosim.sweep.plots import summary

    seed = first.spec.seed
    assert first.seed_note == f"seed {seed} drawn (give seed = {seed} in the spec to repeat " \
        "these draws)"
    assert f"\nSeed {seed} drawn (give seed = {seed} in the spec" in summary(first)
    again = run_sweep(spec, out=tmp_path / "s", workers=1, progress=False, plots=False)
    assert again.spec.seed == first.spec.seed and again.ran == 0 and again.skipped == 2
    assert again.seed_note == f"seed {seed}, as recorded with the runs stored before"


# --- a killed sweep resumes -----------------------------------------------------------------
KILL_SCRIPT = """
import sys
from pathlib import Path
from cosim.sweep import run_sweep
from sweep_faults import kill_spec
r = run_sweep(kill_spec(Path(sys.argv[1]), Path(sys.argv[3])), out=sys.argv[2], workers=2,
              progress=False, plots=False, flush_interval=0.0)
print("interrupted" if r.interrupted else "complete", r.ran, flush=True)
"""
FREE = 3  # runs let through the gate before the stop


def _start_and_stop(fmu_dir: Path, out: Path, gate: Path, sig: int
                    ) -> subprocess.CompletedProcess:
    """Start the sweep in a process with ``FREE`` tickets at its gate; once those runs are
    stored and both workers hold a run at the gate, send ``sig``, then open the gate (the
    two runs in flight may now finish at once: the sweep must stop all the same)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), str(REPO / "tests")])}
    held = sweep_faults.Gate(gate)
    held.tickets(FREE)
    proc = subprocess.Popen([sys.executable, "-c", KILL_SCRIPT, str(fmu_dir), str(out),
                             str(gate)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, start_new_session=True)
    try:
        deadline = time.monotonic() + 300.0
        while time.monotonic() < deadline and proc.poll() is None:
            parts = list((out / "runs").glob("part-*.parquet"))
            if sum(pq.read_metadata(p).num_rows for p in parts) >= FREE \
                    and held.waiting() >= 2:
                break
            time.sleep(0.05)
        assert proc.poll() is None, f"the sweep ended before it could be stopped: " \
            f"{proc.communicate()}"
        os.kill(proc.pid, sig)
    finally:
        held.open()
    stdout, stderr = proc.communicate(timeout=120)
    orphans = _wait_group_gone(proc.pid, 10.0)  # the workers notice and exit by themselves
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr + orphans)


def _wait_group_gone(pgid: int, seconds: float) -> str:
    """'' once no process of group ``pgid`` is left; after ``seconds`` kill them and say so."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return ""
        time.sleep(0.1)
    os.killpg(pgid, signal.SIGKILL)
    return "ORPHANED WORKERS"


def _raw_rows(out: Path) -> list[dict]:
    return pq.read_table(out / "runs", columns=["index", "key", "wall_time", "rmd"]).to_pylist()


@pytest.mark.parametrize("sig", [pytest.param(signal.SIGKILL, id="SIGKILL", marks=pytest.mark.slow),
                                 pytest.param(signal.SIGINT, id="Ctrl-C",
                                              marks=pytest.mark.slow)])
def test_a_stopped_sweep_resumes_without_rerunning_or_duplicating(fmu_dir, tmp_path, sig):
    out, gate = tmp_path / "kill", tmp_path / "gate"
    stopped = _start_and_stop(fmu_dir, out, gate, sig)
    if sig == signal.SIGINT:  # a clean stop: the rows are flushed, the workers ended
        assert stopped.returncode == 0 and stopped.stdout.startswith("interrupted"), \
            (stopped.stdout, stopped.stderr)
    else:
        assert stopped.returncode == -signal.SIGKILL
    assert "ORPHANED WORKERS" not in stopped.stderr
    before = _raw_rows(out)
    # the free runs, and at most the two that were held at the gate: nothing sent after
    assert FREE <= len(before) <= FREE + 2, len(before)
    res = run_sweep(sweep_faults.kill_spec(fmu_dir, gate), out=out, workers=2,
                    progress=False, plots=False)
    assert res.skipped == len(before) and res.ran == 24 - len(before)
    after = _raw_rows(out)
    keys = [r["key"] for r in after]
    assert len(keys) == len(set(keys)) == 24  # nothing duplicated, nothing missing
    assert sorted(r["index"] for r in after) == list(range(24))
    kept = {r["key"]: r for r in after}
    for r in before:  # the rows done before the stop were not rerun
        assert kept[r["key"]] == r
    assert [r["index"] for r in res.rows()] == list(range(24))


def _kill_the_held_worker(spec: SweepSpec, gate: sweep_faults.Gate, out: Path, **kwargs):
    """``run_sweep(spec)`` (one worker) in a thread; SIGKILL the worker process as soon as it
    holds a run at ``gate``, then open the gate; the sweep's result."""
    import threading

    done: dict = {}
    thread = threading.Thread(target=lambda: done.update(result=run_sweep(
        spec, out=out, workers=1, progress=False, plots=False, **kwargs)))
    thread.start()
    try:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and thread.is_alive() and not gate.waiting():
            time.sleep(0.02)
        marks = list(gate.folder.glob("waiting-*"))
        assert marks, "no run was held at the gate"
        os.kill(int(marks[0].name.split("-")[1]), signal.SIGKILL)
    finally:
        gate.open()
        thread.join(120.0)
    return done["result"]


@pytest.mark.slow
def test_a_run_whose_worker_is_killed_from_outside_is_run_again(fmu_dir, tmp_path):
    gate = sweep_faults.Gate(tmp_path / "gate")
    gate.tickets(1)  # the first run passes, the second is held and its worker killed
    spec = replace(sweep_faults.kill_spec(fmu_dir, gate.folder),
                   parameters={"friction.S": Values((1e3, 1e4))}, stop=0.1)
    res = _kill_the_held_worker(spec, gate, tmp_path / "again")
    assert res.all_ok and res.ran == 2 and res.retried == 1
    assert res.outcome() == "all 2 runs ok; 1 lost with their worker and run again"


@pytest.mark.slow
def test_without_retries_the_lost_run_is_crashed_and_retry_crashed_makes_it(fmu_dir,
                                                                             tmp_path):
    gate = sweep_faults.Gate(tmp_path / "gate")
    gate.tickets(1)
    spec = replace(sweep_faults.kill_spec(fmu_dir, gate.folder),
                   parameters={"friction.S": Values((1e3, 1e4))}, stop=0.1)
    out = tmp_path / "crashed"
    res = _kill_the_held_worker(spec, gate, out, retries=0)
    crashed = [r for r in res.rows() if r["status"] == "crashed"]
    assert len(crashed) == 1 and "killed by SIGKILL" in crashed[0]["message"]
    assert not res.all_ok and res.outcome().startswith("1 of 2 runs not ok (1 ok, 0 failed, "
                                                       "0 timeout, 1 crashed)")
    assert res.outcome().endswith("--retry-crashed runs the crashed ones again")
    kept = {r["key"]: r for r in _raw_rows(out)}
    again = run_sweep(spec, out=out, workers=1, progress=False, plots=False,
                      retry_crashed=True)
    assert again.all_ok and again.ran == 1 and again.skipped == 1
    rows = _raw_rows(out)  # the new row replaced the crashed one: one row per run
    assert sorted(r["index"] for r in rows) == [0, 1] and len({r["key"] for r in rows}) == 2
    ok = next(k for k, r in kept.items() if r["index"] != crashed[0]["index"])
    assert {r["key"]: r for r in rows}[ok] == kept[ok]  # the ok run was not made again


# --- fault isolation ------------------------------------------------------------------------
def _fault_spec(fmu_dir: Path, kd: tuple[float, ...], u_min: tuple[float, ...]) -> SweepSpec:
    return SweepSpec(topology=sweep_faults.loop, arguments={"fmu_dir": str(fmu_dir)},
                     stop=0.2, step=1e-3, name="faults",
                     parameters={"pid.Kd": Values(kd), "pid.u_min": Values(u_min)},
                     metrics=(MetricSpec("rmd", "rmd"),
                              MetricSpec("final", function="sweep_faults:faulty",
                                         options={"unit": "m"})),
                     signals=SIGNALS)


@pytest.mark.slow
def test_a_failing_run_a_hang_and_a_worker_crash_are_recorded_and_the_rest_completes(
        fmu_dir, tmp_path):
    F = sweep_faults
    kd = (90.0, F.CRASH, F.HANG, F.RAISE, 89.0, 88.0)
    res = run_sweep(_fault_spec(fmu_dir, kd, (-1e12, F.INCONSISTENT)), out=tmp_path / "f",
                    workers=2, timeout=4.0, progress=False)
    rows = {(r["pid.Kd"], r["pid.u_min"]): r for r in res.rows()}
    assert len(rows) == 12 and res.ran == 12
    for d in kd:  # the FMU refuses inconsistent limits (the metrics are never reached)
        r = rows[(d, F.INCONSISTENT)]
        assert r["status"] == "failed" and r["rmd"] is None
        assert r["message"].startswith("FMU instance 'pid': fmi2DoStep returned fmi2Discard "
                                       "at t = 0.0 s: pid: inconsistent parameters: u_min")
    r = rows[(F.CRASH, -1e12)]  # a crash that repeats when the run is made again
    assert r["status"] == "crashed" and "killed by SIGSEGV" in r["message"]
    assert r["message"].endswith("(tried 2 times)") and res.retried == 1
    assert r["cpu_time"] is None
    r = rows[(F.HANG, -1e12)]
    assert r["status"] == "timeout" and "no result after 4 s" in r["message"]
    assert r["wall_time"] >= 4.0
    r = rows[(F.RAISE, -1e12)]
    assert r["status"] == "failed" and "metric 'final': ValueError: an injected" in \
        r["message"]
    for r in res.rows():
        assert "\n" not in r["message"] and len(r["message"]) <= 400
    ok = [rows[(d, -1e12)] for d in (90.0, 89.0, 88.0)]
    assert all(r["status"] == "ok" and r["final"] >= 0 for r in ok)
    # the runs after the faults (on reset or restarted workers) equal a sweep without them
    clean = run_sweep(_fault_spec(fmu_dir, (90.0, 89.0, 88.0), (-1e12,)),
                      out=tmp_path / "clean", workers=1, progress=False, plots=False)
    for r, c in zip(ok, clean.rows()):
        assert (bits([r["rmd"], r["final"]]) == bits([c["rmd"], c["final"]]))
    # the failed runs are listed in the summary and marked in the plots
    assert "Failed runs (9)" in res.summary and "killed by SIGSEGV" in res.summary
    assert "1 lost with their worker and run again" in res.summary
    assert any(p.name == "rmd_heatmap.png" for p in res.plots)


# --- the Dask path ------------------------------------------------------------------------
def test_a_worker_with_other_versions_is_refused_by_name():
    mine = worker_info()
    check_workers({"tcp://a:1": mine}, "tcp://s:8786")
    other = {**mine, "python": "3.9.1"}
    with pytest.raises(OptionError, match=r"tcp://b:2 runs Python 3\.9\.1.*install the same"):
        check_workers({"tcp://a:1": mine, "tcp://b:2": other}, "tcp://s:8786")
    with pytest.raises(OptionError, match="frictioncosim 0.0.0"):
        check_workers({"tcp://a:1": {**mine, "frictioncosim": "0.0.0"}}, "tcp://s:8786")
    with pytest.raises(OptionError, match="has no workers"):
        check_workers({}, "tcp://s:8786")


def test_without_dask_the_scheduler_option_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(OptionError, match=r"frictioncosim\[cluster\]"):
        import_distributed()


def test_an_fmu_not_on_a_shared_path_is_shipped_by_hash(fmu_dir, tmp_path):
    src = fmu_dir / "UnitMass.fmu"
    digest = sha256(src)
    assert missing_fmus({digest: str(src)}) == []  # same file, same path: used in place
    gone = str(tmp_path / "elsewhere" / "UnitMass.fmu")
    if fmu_on_worker(digest, gone) is None:
        assert missing_fmus({digest: gone}) == [digest]
        receive_fmus({digest: ("UnitMass.fmu", src.read_bytes())})
    shipped = fmu_on_worker(digest, gone)
    assert shipped is not None and sha256(shipped) == digest


def _cluster_vs_pool(fmu_dir: Path, out: Path) -> tuple[list[str], str, dict, str]:
    from cosim.sweep.cluster import local_cluster

    spec = grid_spec(fmu_dir, parameters={"friction.S": Values((1e2, 1e3, 1e4), log=True),
                                          "pid.Ki": Values((2e4, 2.4e4))}, stop=0.1)
    pool = run_sweep(spec, out=out / "pool", workers=2, progress=False, plots=False)
    env = {"PYTHONPATH": os.pathsep.join([str(REPO), str(REPO / "tests")])}
    with local_cluster(2, allowed_failures=2, env=env) as cluster:
        dask = run_sweep(spec, out=out / "dask", scheduler=cluster.scheduler_address,
                         progress=False, plots=False)
        faults = run_sweep(_fault_spec(fmu_dir, (90.0, sweep_faults.CRASH,
                                                 sweep_faults.HANG, 89.0), (-1e12,)),
                           out=out / "faults", scheduler=cluster.scheduler_address,
                           timeout=3.0, progress=False, plots=False)
        allowed = cluster.scheduler.allowed_failures
    statuses = {r["pid.Kd"]: r["status"] for r in faults.rows()}
    return same_rows(pool.rows(), dask.rows()), dask.executor, statuses, \
        f"{pool.counts()} allowed_failures={allowed}"


@pytest.mark.slow
def test_the_local_cluster_gives_the_same_rows_as_the_local_pool(fmu_dir, tmp_path):
    differences, executor, statuses, counts = isolated(_cluster_vs_pool, fmu_dir, tmp_path)
    assert "ok': 6" in counts
    assert counts.endswith("allowed_failures=2")  # the scheduler's setting left as it was
    assert differences == []
    assert executor.startswith("Dask cluster at tcp://") and "2 workers" in executor
    assert statuses == {90.0: "ok", sweep_faults.CRASH: "crashed",
                        sweep_faults.HANG: "timeout", 89.0: "ok"}


SCHEDULER_STATE = """
import json, sys
import dask
from distributed import Client
with Client(sys.argv[1], timeout=60) as client:
    client.wait_for_workers(int(sys.argv[2]), timeout=120)
    state = client.run_on_scheduler(lambda dask_scheduler: {
        "allowed_failures": dask_scheduler.allowed_failures,
        "config": repr(sorted(dask.config.get("distributed.scheduler").items()))})
    print(json.dumps({"workers": len(client.scheduler_info()["workers"]), **state}))
"""


def _scheduler_state(address: str, workers: int, env: dict) -> dict:
    import json

    out = subprocess.run([sys.executable, "-c", SCHEDULER_STATE, address, str(workers)],
                         env=env, capture_output=True, text=True, timeout=180, check=True)
    return json.loads(out.stdout)


@pytest.mark.slow
def test_a_dask_worker_killed_mid_sweep_costs_no_run_and_changes_no_scheduler_setting(
        fmu_dir, tmp_path):
    """A scheduler that never reruns a task itself (allowed-failures 0), two `dask worker`
    processes on loopback; one is killed while both hold a run: the client's own retry
    makes the lost runs on the other, and the scheduler is left as it was."""
    import json

    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), str(REPO / "tests")]),
           "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0"}
    procs: list[subprocess.Popen] = []

    def dask(*args: str) -> subprocess.Popen:
        log = open(tmp_path / f"dask-{len(procs)}.log", "w")  # noqa: SIM115 - the process's
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", *args], env=env,
                                      stdout=log, stderr=log, start_new_session=True))
        return procs[-1]

    gate = sweep_faults.Gate(tmp_path / "gate")
    spec = tmp_path / "dask_kill.toml"
    spec.write_text(f"""
topology = "presliding"
fmu_dir = "{fmu_dir}"
stop = 0.1
[parameters]
"friction.S" = {{start = 1e2, stop = 1e4, num = 8, scale = "log"}}
[signals]
error = "pid.e"
[metrics]
rmd = {{}}
gated = {{function = "sweep_faults:gated", gate = "{gate.folder}"}}
""")
    try:
        scheduler_file = tmp_path / "scheduler.json"
        dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(scheduler_file))
        deadline = time.monotonic() + 120.0
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())["address"]
        workers = [dask("worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                        "--host", "127.0.0.1") for _ in range(2)]
        before = _scheduler_state(address, 2, env)
        assert before["workers"] == 2 and before["allowed_failures"] == 0
        sweep = subprocess.Popen([sys.executable, "-m", "cosim", "sweep", str(spec), "--out",
                                  str(tmp_path / "out"), "--scheduler", address,
                                  "--no-plots"], env=env, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True, start_new_session=True)
        procs.append(sweep)
        try:
            deadline = time.monotonic() + 300.0
            while time.monotonic() < deadline and sweep.poll() is None \
                    and gate.waiting() < 2:
                time.sleep(0.05)
            assert gate.waiting() == 2, "the two workers never both held a run"
            workers[0].kill()  # SIGKILL: the worker and the run it holds are gone
            workers[0].wait(30)
        finally:
            gate.open()
        stdout, stderr = sweep.communicate(timeout=300)
        assert sweep.returncode == 0, (stdout, stderr)
        last = stdout.strip().splitlines()[-1]
        assert re.fullmatch(r"sweep: dask_kill: all 8 runs ok; \d+ lost with their worker and "
                            r"run again", last), last
        rows = pq.read_table(tmp_path / "out" / "runs").to_pylist()
        assert len(rows) == len({r["key"] for r in rows}) == 8
        assert all(r["status"] == "ok" for r in rows)
        after = _scheduler_state(address, 1, env)
        assert after == {**before, "workers": 1}
    finally:
        for proc in procs:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait(30)


# --- the command ----------------------------------------------------------------------------
@pytest.mark.slow
def test_cosim_sweep_runs_a_toml_spec_and_a_rerun_makes_nothing(fmu_dir, tmp_path, capsys,
                                                                 monkeypatch):
    from cosim.cli import main

    monkeypatch.chdir(tmp_path)  # the FMU folder is the project's, whatever the cwd
    spec = tmp_path / "s.toml"
    spec.write_text(f"""
topology = "presliding"
stop = 0.1
fmu_dir = "{fmu_dir}"
[parameters]
"friction.S" = [1e3, 1e4]
[signals]
error = "pid.e"
[metrics]
rmd = {{}}
""")
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--no-plots"]) == 0
    printed = capsys.readouterr().out
    assert "2 runs made, 0 already stored, 2 in the spec" in printed
    assert pq.read_table(out / "runs").num_rows == 2
    assert main(["sweep", str(spec), "--out", str(out), "--no-plots"]) == 0
    assert "0 runs made, 2 already stored" in capsys.readouterr().out
    spec.write_text(spec.read_text().replace("rmd = {}", "rmd = {band = 1}"))
    assert main(["sweep", str(spec), "--out", str(out)]) == 2  # bad input, one line
    assert re.search(r"^cosim: error: .*s\.toml: metrics\.rmd\.band: not an option",
                     capsys.readouterr().err)


def test_a_sweep_with_one_failing_run_exits_1_and_says_so_last(fmu_dir, tmp_path, capsys,
                                                                monkeypatch):
    from cosim import cli

    monkeypatch.setattr(cli, "build_fmus", lambda: None)  # the fixture built the FMUs
    spec = tmp_path / "one_fails.toml"
    spec.write_text(f"""
topology = "sweep_faults:loop"
arguments = {{fmu_dir = "{fmu_dir}"}}
stop = 0.02
step = 1e-3
[parameters]
"pid.Kd" = [90.0, {sweep_faults.RAISE}]
[signals]
error = "pid.e"
[metrics]
final = {{function = "sweep_faults:faulty"}}
""")
    code = cli.main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--workers", "1",
                     "--no-plots"])
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert code == 1
    assert last.startswith("sweep: one_fails: 1 of 2 runs not ok (1 ok, 1 failed, 0 timeout, "
                           "0 crashed)"), last


def test_the_readme_spec_is_a_valid_sweep(fmu_dir, tmp_path):
    from cosim.sweep import prepare

    text = (REPO / "README.md").read_text()
    block = text.split("## Sweeps", 1)[1].split("```toml\n", 1)[1].split("```", 1)[0]
    (tmp_path / "readme.toml").write_text(block)
    spec = load_spec(tmp_path / "readme.toml")
    prepared = prepare(replace(spec, fmu_dir=fmu_dir))  # checked against the system
    assert len(prepared.tasks) == 3 * 64 == len({t.key for t in prepared.tasks})
    assert [m.name for m in prepared.context.metrics] == [
        "rmd", "peak_error", "steady_state_error", "dead_zone", "stick_slip_time"]
