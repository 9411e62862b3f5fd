"""Runs that never go silently wrong.

- An input that no connection feeds and the system gives no value is named at WARNING
  (once per simulation), refused with ``unconnected="error"``, passed over with "ignore";
  an input given a start value (as an SSP package gives one) is not named.
- An output that turns NaN stops the run with a ``NonFiniteError`` naming instance,
  variable and the first recorded time it was not finite, the partial result kept
  (``non_finite="warn"`` lets it go on); the CLI exits 1 with the partial CSV.
- An FMU that ends the simulation (the C ``Stair``: fmi2Discard + fmi2Terminated in CS,
  terminateSimulation in ME at t = 9 s) ends the run cleanly there, equal to fmpy's own
  result, exit 0.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from c_fmu.build import CompilerUnavailable, build_c_fmu
from conftest import in_dir, isolated

from cosim.engine.master import simulate
from cosim.engine.system import Connection, Instance, System
from cosim.errors import NonFiniteError, OptionError, TopologyError
from cosim.topologies.presliding import presliding_loop


@pytest.fixture(scope="module")
def stair(tmp_path_factory: pytest.TempPathFactory) -> Path:
    try:
        return build_c_fmu("Stair", tmp_path_factory.mktemp("stair"))
    except CompilerUnavailable as exc:
        pytest.skip(str(exc))


def frictionless(fmu_dir: Path) -> System:
    """The presliding loop with the friction force's connection into the mass forgotten."""
    loop = in_dir(presliding_loop(S=1e3), fmu_dir)
    return System(loop.instances, tuple(c for c in loop.connections if c.target != "mass.F"),
                  fmu_dir)


def _warnings(system: System, **kw) -> list[str]:
    """The WARNING lines of a short run of ``system``."""
    lines: list[str] = []

    class Keep(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            lines.append(record.getMessage())

    handler = Keep(logging.WARNING)
    logging.getLogger("cosim").addHandler(handler)
    try:
        simulate(system, 0.01, 1e-3, **kw)
    finally:
        logging.getLogger("cosim").removeHandler(handler)
    return lines


# --- unconnected inputs -------------------------------------------------------------------
def test_an_input_left_unconnected_is_named_once(fmu_dir):
    lines = [m for m in isolated(_warnings, frictionless(fmu_dir)) if "no connection" in m]
    assert len(lines) == 1 and lines[0].endswith(": mass.F = 0.0"), lines
    assert isolated(_warnings, frictionless(fmu_dir), unconnected="ignore") == []


def test_an_input_given_a_start_value_is_not_named(fmu_dir):
    loop = frictionless(fmu_dir).with_parameters("mass", F=0.0)
    assert [m for m in isolated(_warnings, loop) if "no connection" in m] == []


def test_unconnected_error_refuses_before_instantiation(fmu_dir, no_instantiation):
    with pytest.raises(TopologyError, match=r"mass\.F = 0\.0"):
        simulate(frictionless(fmu_dir), 0.01, 1e-3, unconnected="error")
    with pytest.raises(OptionError, match="unconnected='sometimes'"):
        simulate(frictionless(fmu_dir), 0.01, 1e-3, unconnected="sometimes")


# --- non-finite values --------------------------------------------------------------------
def _nan_run(stair: Path, name: str = "stair", **kw) -> dict:
    system = System((Instance(name, str(stair), {"t_nan": 3.1, "t_end": 100.0}),))
    try:
        res = simulate(system, 10.0, 0.1, **kw)
    except NonFiniteError as exc:
        return {"error": str(exc), "instance": exc.instance, "variable": exc.variable,
                "time": exc.time, "rows": len(exc.result), "last": float(exc.result.time[-1]),
                "y": exc.result[f"{name}.y"].tolist()}
    return {"error": None, "rows": len(res), "y": res[f"{name}.y"].tolist()}


def test_a_nan_output_stops_the_run_naming_instance_variable_and_time(stair):
    out = isolated(_nan_run, stair)
    assert (out["instance"], out["variable"]) == ("stair", "y")
    assert out["time"] == pytest.approx(3.1, abs=1e-12)  # the first NaN point, not the check's
    assert "'y' = nan at t = 3.1" in out["error"] and "instance 'stair'" in out["error"]
    assert out["last"] <= 3.1 + 1.6 + 1e-9 and out["rows"] >= 32  # what ran is kept
    assert np.isnan(out["y"][-1]) and np.isfinite(out["y"][:31]).all()


def test_a_nan_output_of_an_instance_named_with_dots_names_it_whole(stair):
    """An SSP's nested instance (``Drive.stair``): its name is not cut at the dot."""
    out = isolated(_nan_run, stair, "Drive.stair")
    assert (out["instance"], out["variable"]) == ("Drive.stair", "y"), out


def test_non_finite_warn_lets_the_run_go_on(stair):
    out = isolated(_nan_run, stair, non_finite="warn")
    assert out["error"] is None and out["rows"] == 101 and np.isnan(out["y"][-1])


def test_a_finite_run_is_untouched_by_the_check(fmu_dir):
    loop = in_dir(presliding_loop(S=1e3), fmu_dir)

    def both() -> bool:
        a = simulate(loop, 0.5, 1e-3)
        b = simulate(loop, 0.5, 1e-3, non_finite="ignore")
        return a.data.tobytes() == b.data.tobytes()

    assert isolated(both)


# --- an FMU that ends the simulation ------------------------------------------------------
def _ended(stair: Path, interface: str) -> dict:
    from fmpy import simulate_fmu

    res = simulate(System((Instance("stair", str(stair), interface=interface),)), 10.0, 0.2)
    ref = simulate_fmu(str(stair), stop_time=10.0, output_interval=0.2,
                       fmi_type={"cs": "CoSimulation", "me": "ModelExchange"}[interface])
    times, first = np.unique(ref["time"], return_index=True)  # ME: an event's two rows
    last = np.append(first[1:] - 1, len(ref) - 1)  # the value after each time's event
    return {"time": res.time.tolist(), "counter": res["stair.counter"].tolist(),
            "info": res.info, "ref_time": times.tolist(),
            "ref_counter": ref["counter"][last].astype(float).tolist()}


@pytest.mark.parametrize("interface", ["cs", "me"])
def test_an_fmu_that_ends_the_simulation_ends_the_run_cleanly(stair, interface):
    out = isolated(_ended, stair, interface)
    assert out["time"][-1] == pytest.approx(9.0) and len(out["time"]) == 46
    assert out["info"]["terminated_by"] == "stair" and out["info"]["terminated_at"] == 9.0
    np.testing.assert_allclose(out["time"], out["ref_time"], rtol=0, atol=1e-12)
    assert out["counter"] == out["ref_counter"]  # fmpy's result, the last point included


def _in_a_loop(stair: Path, add: Path) -> dict:
    system = System((Instance("stair", str(stair)), Instance("add", str(add), {"k1": 2.0})),
                    (Connection("stair.counter", "add.u1"),))
    res = simulate(system, 10.0, 0.5, unconnected="ignore")
    return {"time": res.time[-1], "counter": res["stair.counter"][-1], "y": res["add.y"][-1]}


def test_an_fmu_ending_the_simulation_in_a_loop_keeps_every_instance_s_last_point(stair,
                                                                                 tmp_path):
    add = build_c_fmu("Add", tmp_path, ("cs",))
    out = isolated(_in_a_loop, stair, add)
    # the step 8.5 -> 9 ended it; the sum has the counter of the last exchange (8.5 s)
    assert out == {"time": 9.0, "counter": 9.0, "y": 16.0}


def _cli(args: list[str], results: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "COSIM_RESULTS_DIR": str(results)}
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], env=env,
                          capture_output=True, text=True, timeout=300)


def test_the_cli_ends_cleanly_with_the_fmu_and_stops_on_nan(stair, tmp_path):
    csv = tmp_path / "stair.csv"
    ended = _cli(["run", str(stair), "--csv", str(csv)], tmp_path)
    assert ended.returncode == 0, ended.stderr
    assert "ended at t = 9.0 s by instance 'Stair'" in ended.stdout
    assert "ended the simulation at t = 9.0 s" in ended.stderr
    assert csv.read_text().splitlines()[-1].startswith("9,")
    nan = _cli(["run", str(stair), "--start-values", "t_nan", "2", "--csv", str(csv)],
               tmp_path)
    assert nan.returncode == 1 and "output 'y' = nan at t = 2.0 s" in nan.stderr, nan.stderr
    assert csv.read_text().startswith("# partial result:")
    go_on = _cli(["run", str(stair), "--start-values", "t_nan", "2", "--non-finite", "warn",
                  "--csv", str(csv)], tmp_path)
    assert go_on.returncode == 0 and "the run goes on" in go_on.stderr, go_on.stderr


# --- an FMU refusing a call made through fmpy's wrappers ------------------------------------
def _refused_setup(fmu_dir: Path) -> str:
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    def refuse(self, *args, **kwargs):
        raise FMICallException("fmi2EnterInitializationMode", 3)

    FMU2Slave.enterInitializationMode = refuse  # (a forked child)
    try:
        simulate(in_dir(presliding_loop(S=1e3), fmu_dir), 0.01, 1e-3)
    except Exception as exc:  # noqa: BLE001 - the kind of error is the finding
        return f"{type(exc).__name__}: {exc}"
    return "no error"


def test_a_call_refused_through_fmpy_s_wrapper_is_an_fmu_call_error(fmu_dir):
    """fmpy's wrappers raise fmpy.fmi1.FMICallException (fmpy.fmi2 has no such name)."""
    out = isolated(_refused_setup, fmu_dir)
    assert out.startswith("FMUCallError: FMU instance 'reference': enterInitializationMode "
                          "returned fmi2Error at t = 0.0 s"), out
