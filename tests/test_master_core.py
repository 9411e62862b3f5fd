"""The master's core: the typed exchange plan, one class per coupling mode, observers, the
error hierarchy, and kernels whose declared time behaviour must match their hooks.

The plan is checked as data (before anything is instantiated); the observers against what
the algorithms must have done (fmi2DoStep counts follow from the multi-rate pattern and the
iterations); the errors by their classes and what they name.
"""

from __future__ import annotations

import math

import pytest
from conftest import in_dir, isolated

from components.catalog import CATALOG, kernel_of
from components.friction.lugre import LuGre
from components.kernel import Kernel, Parameter, Port
from cosim.accuracy.reference import MonolithicReference
from cosim.engine.algorithm import ALGORITHMS, Delayed, GaussSeidel, Iterative, Jacobi, Options
from cosim.engine.master import simulate
from cosim.engine.observer import DoStepCounter, Observer
from cosim.engine.plan import ExchangePlan, Get, Set, SolveLoop
from cosim.engine.system import Connection, Instance, System
from cosim.errors import (
    ContractError,
    ConvergenceError,
    CosimError,
    FMUCallError,
    InputError,
    OptionError,
    RunError,
    TopologyError,
)
from cosim.topologies.presliding import presliding_loop


def multirate_loop(fmu_dir, pid_step: float = 3e-3) -> System:
    """The presliding loop with its PID at ``pid_step`` (the rest at the master's step)."""
    return in_dir(presliding_loop(S=1e3), fmu_dir).replace_instance("pid", step=pid_step)


def gain_loop(fmu_dir) -> System:
    return System(
        (Instance("A", "Gain", {"K": 0.5, "y0": 0.5}), Instance("B", "Gain", {"K": -0.5})),
        (Connection("B.y", "A.u"), Connection("A.y", "B.u")), fmu_dir=fmu_dir)


# --- the plan, as data --------------------------------------------------------------------
def test_the_plan_is_typed_and_every_input_is_set_from_its_source(fmu_dir):
    system = in_dir(presliding_loop(S=1e3), fmu_dir)
    vs = system.validate()
    plan = ExchangePlan.build(vs, 1e-3)
    assert all(isinstance(a, Get | Set) for a in plan.ordered + plan.delayed)
    for actions in (plan.ordered, plan.delayed):
        sets = {(a.instance, v): (src, slot) for a in actions if isinstance(a, Set)
                for v, src, slot in zip(a.variables, a.sources, a.slots)}
        assert set(sets) == set(vs.sources)  # every connected input exactly once
        for target, (src, slot) in sets.items():
            assert vs.sources[target] == src and plan.names[slot] == "{}.{}".format(*src)
        reads = [(a.instance, v) for a in actions if isinstance(a, Get) for v in a.variables]
        assert len(reads) == len(set(reads)) == len(plan.outputs)
    for a in plan.ordered:  # value references are the model description's
        for v, ref in zip(a.variables, a.value_references):
            assert vs.variables[a.instance][v].valueReference == ref
    # delayed: every read comes before every write
    kinds = ["get" if isinstance(a, Get) else "set" for a in plan.delayed]
    assert kinds == sorted(kinds)


def test_multirate_phases_list_the_due_instances_and_their_exchange(fmu_dir):
    plan = ExchangePlan.build(multirate_loop(fmu_dir).validate(), 1e-3)
    assert plan.multiples["pid"] == 3 and plan.period == 3
    assert "pid" in plan.phases[0].due
    for p in (1, 2):
        assert "pid" not in plan.phases[p].due and "mass" in plan.phases[p].due
        assert all(a.instance != "pid" for a in plan.phases[p].ordered
                   if not isinstance(a, SolveLoop))
    assert plan.phase(4) is plan.phases[1]
    assert plan.phases[1] is plan.phases[2]  # same due set: one shared phase


def test_loops_become_solve_actions_only_when_allowed(fmu_dir):
    vs = gain_loop(fmu_dir).validate()
    with pytest.raises(TopologyError, match="algebraic loop"):
        ExchangePlan.build(vs, 1e-3)
    plan = ExchangePlan.build(vs, 1e-3, solve_loops=True)
    (loop,) = plan.loops
    assert loop in plan.ordered and set(loop.instances) == {"A", "B"}
    assert [plan.names[s] for s in loop.tear_slots] == [f"{i}.{v}" for i, v in loop.tear]


def test_topology_errors_of_the_plan_come_before_instantiation(fmu_dir, no_instantiation):
    loop = gain_loop(fmu_dir).replace_instance("B", step=2e-3)
    with pytest.raises(TopologyError, match="different steps"):
        simulate(loop, 0.01, 1e-3, algebraic_loops="iterate")
    odd = multirate_loop(fmu_dir, pid_step=1e-3 * 99_991)  # a prime multiple
    odd = odd.replace_instance("reference", step=1e-3 * 99_989)
    with pytest.raises(TopologyError, match="common period"):
        simulate(odd, 0.01, 1e-3)
    with pytest.raises(TopologyError, match="whole multiple"):
        simulate(multirate_loop(fmu_dir, pid_step=2.5e-3), 0.01, 1e-3)


# --- one class per mode -------------------------------------------------------------------
def test_each_mode_has_its_own_class():
    assert {m: cls for m, cls in ALGORITHMS.items()} == {
        "exact": Jacobi, "delayed": Delayed, "gauss-seidel": GaussSeidel,
        "iterative": Iterative}
    assert Options("jacobi").mode == "exact"
    for mode in ("gauss-seidel", "iterative"):
        with pytest.raises(OptionError, match="extrapolation applies"):
            Options(mode, extrapolation=1)


# --- observers ----------------------------------------------------------------------------
class _Log(Observer):
    """Records the hooks it gets."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def prepare(self, plan):
        self.calls.append(("prepare", len(plan.names)))

    def simulation_initialized(self, run):
        self.calls.append(("initialized", run.n_steps, float(run.values[0])))

    def step_complete(self, k, t):
        self.calls.append(("step", k, t))

    def simulation_finished(self, error):
        self.calls.append(("finished", type(error).__name__ if error else None))


def _observe(system, stop, step, **options):
    counter, log = DoStepCounter(), _Log()
    try:
        res = simulate(system, stop, step, observers=[counter, log], **options)
        iterations, error = res.info["iterations"], None
    except CosimError as exc:
        iterations, error = 0, type(exc).__name__
    return counter.per_instance, counter.total, log.calls, iterations, error


def test_the_step_counter_sees_the_multirate_pattern(fmu_dir):
    per, total, calls, _, error = isolated(_observe, multirate_loop(fmu_dir), 0.03, 1e-3)
    assert error is None
    assert per == {"reference": 30, "pid": 10, "mass": 30, "friction": 30} and total == 100
    assert calls[0][0] == "prepare" and calls[1][:2] == ("initialized", 30)
    steps = [c for c in calls if c[0] == "step"]
    assert [k for _, k, _ in steps] == list(range(1, 31))
    assert math.isclose(steps[-1][2], 0.03)
    assert calls[-1] == ("finished", None)


def test_the_step_counter_counts_retaken_steps(fmu_dir):
    system = in_dir(presliding_loop(S=1e3), fmu_dir)
    per, total, _, iterations, error = isolated(_observe, system, 0.01, 1e-3, mode="iterative")
    assert error is None and iterations >= 10  # at least one re-take per step
    assert total == 4 * (10 + iterations)  # every instance at the master's step re-takes


def test_observers_are_told_of_a_failed_run(fmu_dir):
    """A 1e15 N/m 'spring' on 1e-12 kg overflows the mass position after ~15 steps."""
    system = in_dir(presliding_loop(S=1e3), fmu_dir)
    system = system.with_parameters("mass", m=1e-12).with_parameters(
        "pid", Kp=1e15, u_min=-1e300, u_max=1e300)
    per, total, calls, _, error = isolated(_observe, system, 1.0, 1e-3)
    assert error == "FMUCallError"
    assert calls[-1] == ("finished", "FMUCallError")
    assert 0 < total < 4 * 1000  # it stopped early, and the counter says how far it got


# --- errors -------------------------------------------------------------------------------
@pytest.mark.parametrize("stop,step,match", [
    (1.0, 0.0, "not positive"), (1.0, -1e-3, "not positive"),
    (1.0, math.nan, "not a finite time"), (math.inf, 1e-3, "not a finite time"),
    (0.0, 1e-3, "not after the start"), (1.0, 0.3, "whole number of steps"),
])
def test_a_bad_grid_is_an_option_error_before_instantiation(fmu_dir, no_instantiation, stop,
                                                            step, match):
    with pytest.raises(OptionError, match=match):
        simulate(in_dir(presliding_loop(S=1e3), fmu_dir), stop, step)


def test_the_error_families():
    assert issubclass(TopologyError, InputError) and issubclass(OptionError, InputError)
    assert issubclass(ContractError, InputError) and issubclass(InputError, ValueError)
    assert issubclass(FMUCallError, RunError) and issubclass(ConvergenceError, RunError)
    assert not issubclass(ConvergenceError, FMUCallError)  # no invented FMI status
    e = FMUCallError("pid", "fmi2DoStep", 0.5, 2, ["refused"])
    assert (e.status, e.status_code) == ("discard", 2) and "t = 0.5 s" in str(e)
    c = ConvergenceError("loop", ["A.y", "B.y"], 0.0, 30, 1.0, 1e-10)
    assert c.instances == ["A", "B"] and not hasattr(c, "status")


def test_an_unknown_output_to_record_is_an_option_error(fmu_dir, no_instantiation):
    with pytest.raises(OptionError, match="cannot record"):
        simulate(in_dir(presliding_loop(S=1e3), fmu_dir), 0.01, 1e-3, record=["mass.nope"])


# --- time behaviour -----------------------------------------------------------------------
@pytest.mark.parametrize("entry", CATALOG, ids=lambda e: e.model_name)
def test_every_catalog_kernel_declares_a_time_behaviour_its_hooks_match(entry):
    assert kernel_of(entry).hook_problems() == []


class Dahl(Kernel):
    """A Dahl friction written from the docs, without ``set_continuous_state``."""

    name = "Dahl"
    time_behaviour = "continuous"
    parameters = (Parameter("sigma0", 1e5, "N/m", "stiffness"), Parameter("Fc", 1.0, "N", "Fc"))
    inputs = (Port("v", "m/s", "velocity"),)
    outputs = (Port("F", "N", "friction force"),)

    def reset(self) -> None:
        self.state = {"F": 0.0}

    def compute_outputs(self, t: float) -> None:
        self.y["F"] = self.state["F"]

    def advance(self, t: float, h: float) -> None:
        self.state["F"] += h * self.derivatives(t, [self.state["F"]])[0]

    def continuous_state(self) -> list[float]:
        return [self.state["F"]]

    def derivatives(self, t: float, x: list[float]) -> list[float]:
        v = self.u["v"]
        return [self.p["sigma0"] * v * (1.0 - x[0] / self.p["Fc"] * math.copysign(1.0, v))]


def test_a_kernel_missing_a_reference_hook_is_named():
    (problem,) = Dahl.hook_problems()
    assert "set_continuous_state" in problem and "continuous" in problem

    class Undeclared(Dahl):
        time_behaviour = ""

    assert "declares no time behaviour" in Undeclared.hook_problems()[0]

    class Sampled(LuGre):
        time_behaviour = "sampled"

    assert any("derivatives" in p for p in Sampled.hook_problems())


def test_the_reference_refuses_a_kernel_whose_hooks_do_not_match(fmu_dir, monkeypatch):
    import cosim.accuracy.reference

    real = cosim.accuracy.reference.kernel_of

    def with_dahl(entry):
        return Dahl if entry.model_name == "PreslidingFrictionTranslational" else real(entry)

    monkeypatch.setattr(cosim.accuracy.reference, "kernel_of", with_dahl)
    with pytest.raises(ContractError, match="'friction'.*set_continuous_state"):
        MonolithicReference(in_dir(presliding_loop(S=1e3), fmu_dir))


# --- one instantiation, many runs ---------------------------------------------------------
def _reused_runs(system):
    from cosim.engine.master import Simulation

    diverge = {"mass": {"m": 1e-12}, "pid": {"Kp": 1e15, "u_min": -1e300, "u_max": 1e300}}
    with Simulation(system, 1e-3) as sim:
        first = sim.run(0.3).data
        stiff = sim.run(0.3, parameters={"friction": {"S": 1e4}}).data
        failed = sim.run(0.3, parameters=diverge, raise_on_error=False)
        again = sim.run(0.3).data
        runs = sim.runs
    fresh = simulate(system, 0.3, 1e-3).data
    fresh_stiff = simulate(system.with_parameters("friction", S=1e4), 0.3, 1e-3).data
    return (first.tobytes() == fresh.tobytes(), stiff.tobytes() == fresh_stiff.tobytes(),
            type(failed.error).__name__, again.tobytes() == fresh.tobytes(), runs)


def test_a_reset_instance_runs_bitwise_like_a_fresh_one_also_after_a_failed_run(fmu_dir):
    same, same_stiff, failed, same_after, runs = isolated(
        _reused_runs, in_dir(presliding_loop(S=1e3), fmu_dir))
    assert failed == "FMUCallError" and runs == 4
    assert same and same_stiff and same_after


def _many_reused_runs(system):
    """Six rounds on one Simulation, each a different stiffness, a failed run between them
    (an FMU refusing fmi2DoStep, or inconsistent PID limits); every good run compared with
    a fresh simulate of the same parameters."""
    from cosim.engine.master import Simulation

    failures = ({"mass": {"m": 1e-12}, "pid": {"Kp": 1e15, "u_min": -1e300, "u_max": 1e300}},
                {"pid": {"u_min": 1e13, "u_max": 1e12}})
    same, errors = [], []
    with Simulation(system, 1e-3) as sim:
        for k, S in enumerate((1e2, 3e2, 1e3, 3e3, 1e4, 3e4)):
            reused = sim.run(0.1, parameters={"friction": {"S": S}}).data
            fresh = simulate(system.with_parameters("friction", S=S), 0.1, 1e-3).data
            same.append(reused.tobytes() == fresh.tobytes())
            failed = sim.run(0.1, parameters=failures[k % 2], raise_on_error=False)
            errors.append(type(failed.error).__name__)
    return same, errors


def test_a_reset_instance_runs_bitwise_like_a_fresh_one_run_after_run(fmu_dir):
    same, errors = isolated(_many_reused_runs, in_dir(presliding_loop(S=1e3), fmu_dir))
    assert errors == ["FMUCallError"] * 6
    assert same == [True] * 6


def test_per_run_parameters_are_checked_before_any_call(fmu_dir, no_instantiation):
    from cosim.engine.master import Simulation

    sim = Simulation(in_dir(presliding_loop(S=1e3), fmu_dir), 1e-3)
    with pytest.raises(TopologyError, match="'S' = -1.0 outside its declared range"):
        sim.run(0.1, parameters={"friction": {"S": -1.0}})
    with pytest.raises(TopologyError, match="no instance named 'fiction'"):
        sim.run(0.1, parameters={"fiction": {"S": 1e4}})
    with pytest.raises(OptionError, match="whole number of steps"):
        sim.run(0.1005)
