"""Bad input: the FMUs refuse it without going Fatal, and the master reports it precisely.

FMU level (fmpy directly): a bad parameter, a non-finite input or an unknown value
reference is logged at error status naming the variable and the value, and the next doStep
is Discard. Master level: bad topology data is a TopologyError naming the instance,
parameter or connection before any FMU is instantiated; an FMU refusing mid-run is a
CosimError naming the instance and the time, carrying (and writing) the rows recorded
before it.
"""

from __future__ import annotations

import csv
import math

import pytest
from conftest import DISCARD, ERROR, OK, in_dir, isolated, open_fmu

from components.catalog import CATALOG, kernel_of
from cosim.engine.master import simulate
from cosim.engine.recorder import time_text
from cosim.engine.system import Connection, Instance, System
from cosim.errors import CosimError, TopologyError


def _error_logs(logs):
    return [m for s, m in logs if s >= ERROR]


# --- FMU level --------------------------------------------------------------------------
def _init_and_step(fmu_dir, model, params, inputs=None, h=1e-3, steps=2):
    """Initialize with ``params``, set ``inputs``, try ``steps`` doSteps; statuses + log."""
    with open_fmu(fmu_dir, model, params) as inst:
        inst.set(**(inputs or {}))
        statuses = [inst.step(k * h, h) for k in range(steps)]
        return statuses, list(inst.logs)


BAD_PARAMETERS = [
    ("UnitMass", "m", -1.0),
    ("UnitMass", "m", 0.0),
    ("UnitMass", "m", math.nan),
    ("UnitMass", "x0", math.inf),
    ("PreslidingFrictionTranslational", "S", 0.0),
    ("PreslidingFrictionTranslational", "Fc", -1.0),
    ("PIDTranslational", "b", 2.0),
    ("PIDTranslational", "Tf", -0.1),
    ("FirstOrderPresliding", "Ki", 0.0),
    ("FirstOrderPresliding", "B", -5.0),
    ("StepTranslational", "height", 1e13),
]


@pytest.mark.parametrize("model,name,value", BAD_PARAMETERS,
                         ids=[f"{m}.{n}={v}" for m, n, v in BAD_PARAMETERS])
def test_bad_parameter_is_logged_and_step_discarded(fmu_dir, model, name, value):
    statuses, logs = isolated(_init_and_step, fmu_dir, model, {name: value})
    errors = _error_logs(logs)
    assert errors, "no error-status log for a bad parameter"
    assert f"'{name}'" in errors[0] and repr(float(value)) in errors[0], errors[0]
    assert all(s < 4 for s, _ in logs), "a bad parameter must not be Fatal"
    # refused, and refused again: the instance stays unusable
    assert statuses == [DISCARD, DISCARD]
    assert any("refusing doStep" in m for m in errors)


BAD_INPUTS = [
    ("UnitMass", "u", math.nan),
    ("UnitMass", "F", math.inf),
    ("PreslidingFrictionTranslational", "x", math.nan),
    ("PIDTranslational", "y", -math.inf),
    ("FirstOrderPresliding", "x_ref", math.nan),
]


@pytest.mark.parametrize("model,name,value", BAD_INPUTS,
                         ids=[f"{m}.{n}={v}" for m, n, v in BAD_INPUTS])
def test_non_finite_input_is_logged_and_step_discarded(fmu_dir, model, name, value):
    statuses, logs = isolated(_init_and_step, fmu_dir, model, {}, {name: value})
    errors = _error_logs(logs)
    assert errors, "no error-status log for a non-finite input"
    assert f"'{name}'" in errors[0] and repr(float(value)) in errors[0], errors[0]
    assert statuses == [DISCARD, DISCARD]


def _unknown_reference(fmu_dir, model, op):
    with open_fmu(fmu_dir, model) as inst:
        bad = max(inst.vr.values()) + 100
        if op == "set":
            inst.fmu.setReal([bad], [1.25])
            value = None
        else:
            value = inst.fmu.getReal([bad])[0]
        return bad, value, inst.step(0.0, 1e-3), list(inst.logs)


@pytest.mark.parametrize("op", ["set", "get"])
def test_unknown_value_reference_is_logged_and_step_discarded(fmu_dir, op):
    bad, value, status, logs = isolated(_unknown_reference, fmu_dir, "UnitMass", op)
    errors = _error_logs(logs)
    assert errors and f"value reference {bad}" in errors[0], errors
    if op == "set":
        assert "1.25" in errors[0]
    else:
        assert math.isnan(value)
    assert status == DISCARD


def _step_before_initialization(fmu_dir, model):
    with open_fmu(fmu_dir, model, initialize=False) as inst:
        return inst.step(0.0, 1e-3), list(inst.logs)


@pytest.mark.parametrize("model", ["UnitMass", "PIDTranslational"])
def test_do_step_before_initialization_is_refused(fmu_dir, model):
    status, logs = isolated(_step_before_initialization, fmu_dir, model)
    assert status == DISCARD  # refused, not Fatal
    errors = _error_logs(logs)
    assert errors and "before initialization" in errors[0]


def _parameter_after_initialization(fmu_dir):
    with open_fmu(fmu_dir, "UnitMass", {"m": 2.0}) as inst:
        inst.set(m=3.0)
        return inst.get("m")[0], inst.step(0.0, 1e-3), list(inst.logs)


def test_parameter_change_after_initialization_is_refused(fmu_dir):
    m, status, logs = isolated(_parameter_after_initialization, fmu_dir)
    assert m == 2.0
    assert status == DISCARD
    errors = _error_logs(logs)
    assert errors and "'m'" in errors[0] and "3.0" in errors[0]


def _too_long_step(fmu_dir, model, h_bad, h_ok):
    with open_fmu(fmu_dir, model) as inst:
        before = inst.get_outputs()
        bad = inst.step(0.0, h_bad)
        negative = inst.step(0.0, -h_ok)
        after_bad = inst.get_outputs()
        retry = inst.step(0.0, h_ok)  # a discarded step may be retried shorter
        return before, bad, negative, after_bad, retry, list(inst.logs)


MAX_STEPS = {s.model_name: kernel_of(s).max_step for s in CATALOG}


@pytest.mark.parametrize("model", sorted(MAX_STEPS))
def test_step_above_max_step_is_discarded_with_log(fmu_dir, model):
    h_max = MAX_STEPS[model]
    before, bad, negative, after_bad, retry, logs = isolated(
        _too_long_step, fmu_dir, model, 2.0 * h_max, min(h_max, 1e-3))
    assert bad == DISCARD
    assert negative == DISCARD
    errors = _error_logs(logs)
    assert len(errors) == 2
    assert repr(2.0 * h_max) in errors[0] and repr(h_max) in errors[0], errors[0]
    assert after_bad == before  # the refused step changed nothing
    assert retry == OK


def test_pid_u_min_above_u_max_refused_by_fmu(fmu_dir):
    statuses, logs = isolated(_init_and_step, fmu_dir, "PIDTranslational",
                              {"u_min": 5.0, "u_max": 1.0})
    errors = _error_logs(logs)
    assert errors and "u_min" in errors[0] and "u_max" in errors[0]
    assert "5.0" in errors[0] and "1.0" in errors[0]
    assert statuses == [DISCARD, DISCARD]


def test_pid_limits_accepted_in_any_setting_order(fmu_dir):
    statuses, logs = isolated(_init_and_step, fmu_dir, "PIDTranslational",
                              {"u_min": 2e12, "u_max": 3e12}, {"r": 1.0})
    assert _error_logs(logs) == []
    assert statuses == [OK, OK]


# --- master level: topology data ---------------------------------------------------------
def _mass_pid(fmu_dir, mass_params=None, pid_params=None, extra=()):
    return System(
        (Instance("pid", "PIDTranslational", pid_params or {}),
         Instance("mass", "UnitMass", mass_params or {})),
        (Connection("pid.u", "mass.u"), Connection("mass.x", "pid.y")) + tuple(extra),
        fmu_dir=fmu_dir)


BAD_TOPOLOGY_PARAMETERS = [
    ({"m": -1.0}, ["'mass'", "'m'", "-1.0", "range"]),
    ({"m": math.nan}, ["'mass'", "'m'", "nan", "not finite"]),
    ({"v0": math.inf}, ["'mass'", "'v0'", "inf"]),
    ({"mass_kg": 1.0}, ["'mass'", "'mass_kg'", "unknown parameter"]),
    ({"u": 1.0}, ["mass.u", "fed by the connection", "start value (1.0)"]),
    ({"x": 1.0}, ["'mass'", "'x'", "causality 'output'", "parameter or an input"]),
    ({"m": "heavy"}, ["'mass'", "'m'", "'heavy'", "not a number"]),
]


@pytest.mark.parametrize("params,words", BAD_TOPOLOGY_PARAMETERS,
                         ids=[str(p) for p, _ in BAD_TOPOLOGY_PARAMETERS])
def test_bad_parameter_in_system_is_topology_error(fmu_dir, no_instantiation, params,
                                                     words):
    with pytest.raises(TopologyError) as info:
        simulate(_mass_pid(fmu_dir, mass_params=params), 0.01, 1e-3)
    for w in words:
        assert w in str(info.value)


BAD_CONNECTIONS = [
    (Connection("mass.xx", "pid.r"), "no variable 'xx'"),
    (Connection("ghost.x", "pid.r"), "no instance named 'ghost'"),
    (Connection("mass.u", "pid.r"), "causality 'input'"),  # input -> input
    (Connection("mass.x", "mass.v"), "causality 'output'"),  # output -> output
    (Connection("mass.x", "pid.Kp"), "causality 'parameter'"),
    (Connection("mass.v", "pid.r"), "unit 'm/s' (m.s-1) does not match unit 'm' (m)"),
    (Connection("pid.u", "mass.F"), None),  # fine: checks the case below is not vacuous
    (Connection("pid.e", "pid.y"), "already fed by mass.x"),
    (Connection("massx", "pid.r"), "not 'instance.variable'"),
]


@pytest.mark.parametrize("connection,words", BAD_CONNECTIONS,
                         ids=[str(c) for c, _ in BAD_CONNECTIONS])
def test_bad_connection_is_topology_error_naming_it(fmu_dir, connection, words):
    system = _mass_pid(fmu_dir, extra=[connection])
    if words is None:
        system.validate()
        return
    with pytest.raises(TopologyError) as info:
        system.validate()
    message = str(info.value)
    assert str(connection) in message
    assert words in message


def test_bad_connection_stops_master_before_instantiation(fmu_dir, no_instantiation):
    with pytest.raises(TopologyError, match="mass.v -> pid.r"):
        simulate(_mass_pid(fmu_dir, extra=[Connection("mass.v", "pid.r")]), 0.01, 1e-3)


# --- master level: an FMU refusing during the run -----------------------------------------
def _failing_run(system, stop, step, csv_path):
    try:
        simulate(system, stop, step, csv=csv_path)
    except CosimError as err:
        return {"instance": err.instance, "function": err.function, "time": err.time,
                "status": err.status, "messages": err.messages, "text": str(err),
                "time_rows": err.result.time, "x": err.result["mass.x"],
                "names": err.result.names, "data": err.result.data}
    return None


def _divergent_loop(fmu_dir):
    """A 'spring' of 1e15 N/m on 1e-12 kg at h = 1 ms: |x| grows by ~5e20 per step, so the
    mass position overflows after about 15 steps and the mass refuses the step."""
    return _mass_pid(fmu_dir, mass_params={"m": 1e-12, "x0": 1.0},
                     pid_params={"Kp": 1e15, "u_min": -1e300, "u_max": 1e300})


def test_fmu_refusing_mid_run_raises_cosim_error_with_partial_result(fmu_dir, tmp_path):
    out = tmp_path / "partial.csv"
    h = 1e-3
    err = isolated(_failing_run, _divergent_loop(fmu_dir), 1.0, h, out)
    assert err is not None, "the divergent loop ran to the end without any FMU refusing"
    assert err["instance"] == "mass"
    assert err["function"] == "fmi2DoStep"
    assert err["status"] == "discard"
    assert "'mass'" in err["text"] and repr(err["time"]) in err["text"]
    assert "non-finite" in " ".join(err["messages"])
    # the growth factor ~ Kp h^2 / (2 m) = 5e20 per step overflows a double (1.8e308)
    # after about 308 / 20.7 ~ 15 steps: well inside the run, well after its start
    assert 5 * h < err["time"] < 0.1
    times = err["time_rows"]
    assert len(times) > 1
    assert times[0] == 0.0
    assert all(t <= err["time"] + 1e-12 for t in times)
    assert times[-1] == pytest.approx(err["time"], abs=1e-12)
    assert all(math.isfinite(x) for x in err["x"])
    # the CSV says it is partial, naming the error, then holds exactly the recorded rows
    with out.open() as f:
        rows = list(csv.reader(f))
    mark = ",".join(rows.pop(0))
    assert mark.startswith("# partial result: ") and "'mass'" in mark and "fmi2DoStep" in mark
    assert rows[0][0] == "time [s]" and "mass.x [m]" in rows[0]
    assert len(rows) - 1 == len(times)
    for row, t, data in zip(rows[1:], times, err["data"]):
        assert row[0] == time_text(t) and abs(float(row[0]) - t) <= 1e-15 * max(1.0, t)
        assert [float(v) for v in row[1:]] == pytest.approx(list(data), nan_ok=True, rel=0)


def test_pid_limits_inconsistent_fail_run_at_first_step(fmu_dir, tmp_path):
    """u_min > u_max passes the master's range check (each in [-1e300, 1e300]); the PID
    kernel rejects it in reset, the adapter logs that and refuses the first step."""
    out = tmp_path / "minmax.csv"
    system = _mass_pid(fmu_dir, pid_params={"u_min": 5.0, "u_max": 1.0})
    system.validate()  # the range check alone accepts it
    err = isolated(_failing_run, system, 0.1, 1e-3, out)
    assert err is not None
    assert err["instance"] == "pid"
    assert err["function"] == "fmi2DoStep"
    assert err["time"] == 0.0
    assert any("u_min" in m and "u_max" in m for m in err["messages"])
    assert list(err["time_rows"]) == [0.0]
    with out.open() as f:
        lines = f.read().splitlines()
    assert lines[0].startswith("# partial result: ") and "u_min" in lines[0]
    assert len(lines) == 3  # the partial-result line, the header, the initial row


def _master_run_ok(system, stop, step):
    res = simulate(system, stop, step)
    return res.time, res["pid.u"]


def test_master_runs_pid_with_valid_limits_in_any_order(fmu_dir):
    system = _mass_pid(fmu_dir, pid_params={"u_min": 2e12, "u_max": 3e12})
    time, u = isolated(_master_run_ok, in_dir(system, fmu_dir), 0.01, 1e-3)
    assert len(time) == 11
    assert all(v >= 2e12 for v in u)
