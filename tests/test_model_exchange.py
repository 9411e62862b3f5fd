"""Model Exchange FMUs in the loops (``cosim.model_exchange``): the C test FMUs of
``tests/c_fmu`` run through their ME interface under the master's solvers.

- the Tustin/EKF and presliding loops with the C inertia / mass as ME equal the CS version
  and the Python plant within the solver's tolerance, for CVODE, scipy BDF and Radau;
- the end stop's impacts (state events) are located within the stated tolerance and the
  rebound is right; the force step (time event) comes at t_step, on or off the grid;
- a discrete input (``locked``) set at a communication point goes through event mode, a
  continuous input's jump that moves an indicator across 0 is an event, step events and
  the FMU's termination request are handled; Integer and Boolean outputs keep their types;
- the iterative mode is refused for an ME FMU without FMU state and converges with it;
  Gauss-Seidel and multi-rate run an ME instance; non-finite states and a location coarser
  than stated are SolverErrors with the partial result.

Tolerance of the loop comparisons, from rtol and atol: the inputs jump at every
communication point, so the solver restarts there and each communication step adds a local
error that its error test keeps within about rtol |x| + atol per state (an RMS norm over
the two states: within sqrt(2) of it). Over N steps the deviation from the exact CS plant
is bounded by ``2 N (rtol max|x| + atol)`` (``loop_bound``); measured: at most 0.76 of it
(CVODE, the Tustin angle over 2 s), Radau (order 5, exact for the plants' quadratic motion
between communication points) at round-off.

FMU instances live in forked children (``conftest.isolated``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from c_fmu.build import build_c_fmu, unavailable_reason
from conftest import in_dir, isolated

from cosim.engine.master import Simulation, simulate
from cosim.engine.model_exchange import MESlave, MESolver, ScipyIntegrator
from cosim.engine.system import Connection, Instance, System
from cosim.errors import FMUCallError, OptionError, SolverError, TopologyError
from cosim.topologies.presliding import presliding_loop
from cosim.topologies.tustin import shaft_loop

REASON = unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"C test FMUs: {REASON}")

# The fast lane runs CVODE; scipy's BDF (the slowest: Python-level steps, restarted per
# communication step) and Radau run in the slow lane.
METHODS = ["cvode", pytest.param("BDF", marks=pytest.mark.slow),
           pytest.param("Radau", marks=pytest.mark.slow)]
STEP = 1e-3


@pytest.fixture(scope="module")
def c_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("c_me")


def loop_bound(n_steps: int, peak: float, solver: MESolver) -> float:
    """The deviation a restarted solver may accumulate over ``n_steps`` (module docstring)."""
    return 2.0 * n_steps * (solver.rtol * peak + solver.atol)


def tustin(fmu_dir: Path, inertia: Path | None, **me: Any) -> System:
    """The Tustin/EKF loop (sine, compensated); with the C inertia if given."""
    base = in_dir(shaft_loop("sine", compensated=True), fmu_dir)
    if inertia is None:
        return base
    shaft = base.instance("shaft").parameters
    return base.swap_fmu("shaft", str(inertia),
                         {"J": shaft["m"], "phi_start": shaft["x0"], "w_start": shaft["v0"]},
                         ports={"x": "phi", "v": "w", "u": "tau", "F": "tau_load"},
                         factors={"tau_load": -1.0}, **me)


def presliding(fmu_dir: Path, mass: Path | None, **me: Any) -> System:
    """The presliding loop (S = 1e3); with the C mass if given."""
    base = in_dir(presliding_loop(S=1e3), fmu_dir)
    if mass is None:
        return base
    p = base.instance("mass").parameters
    return base.swap_fmu("mass", str(mass), {"m": p["m"], "s_start": p["x0"],
                                             "v_start": p["v0"]},
                         ports={"x": "s", "u": "f", "F": "f_load"},
                         factors={"f_load": -1.0}, **me)


def _runs(systems: list[System], stop: float, mode: str = "exact",
          names: tuple[str, ...] = (), **options: Any) -> list[dict[str, np.ndarray]]:
    out = []
    for system in systems:
        res = simulate(system, stop, STEP, mode=mode, **options)
        out.append({n: res[n] for n in names if n in res.names}
                   | {"iterations": np.array(res.info["iterations"])})
    return out


def assert_within_bound(me: np.ndarray, cs: np.ndarray, solver: MESolver, what: str) -> float:
    deviation = float(np.max(np.abs(me - cs)))
    bound = loop_bound(len(cs) - 1, float(np.max(np.abs(cs))), solver)
    assert deviation <= bound, (what, deviation, bound)
    return deviation


# --- the interface and the solver are topology data ------------------------------------------
def test_cosim_run_of_one_fmu_takes_the_interface_asked_for(c_dir, tmp_path):
    """``cosim run FILE.fmu --interface cs|me`` on the C mass (both interfaces) under a held
    force f = 2 N, m = 1 kg: its Co-Simulation in mode 1 takes one explicit Euler step per
    communication step, s(1) = f/m h^2 N (N - 1) / 2 = 0.99 m at h = 0.01 s; its Model
    Exchange (mode is Co-Simulation only) runs under the master's solver: s(1) = 1 m."""
    import csv

    from cosim.cli import main

    mass = build_c_fmu("Mass", c_dir)
    final = {}
    for interface in ("cs", "me"):
        out = tmp_path / f"{interface}.csv"
        assert isolated(main, ["run", str(mass), "--interface", interface, "--start-values",
                               "f", "2", "mode", "1", "--stop", "1", "--step", "0.01",
                               "--csv", str(out)]) == 0
        with open(out, newline="") as f:
            rows = list(csv.reader(f))
        final[interface] = float(rows[-1][rows[0].index("Mass.s [m]")])
    assert final["cs"] == pytest.approx(0.99, rel=1e-12)
    assert final["me"] == pytest.approx(1.0, rel=1e-6)


def test_interface_is_chosen_and_checked_before_instantiation(fmu_dir, c_dir, no_instantiation):
    both = build_c_fmu("Inertia", c_dir)
    me_only = build_c_fmu("Inertia", c_dir, ("me",))
    cs_only = build_c_fmu("Inertia", c_dir, ("cs",))

    def interface(fmu: Path, **kw: Any) -> str:
        return System((Instance("i", str(fmu), **kw),)).validate().interfaces["i"]

    assert interface(both) == "cs"  # Co-Simulation preferred
    assert interface(both, interface="me") == "me"
    assert interface(me_only) == "me"  # the only interface it has
    assert interface(me_only, solver=MESolver("Radau")) == "me"
    vs = System((Instance("i", str(me_only)),)).validate()
    assert not vs.fixed_step("i") and vs.can_get_and_set_state("i")
    with pytest.raises(TopologyError, match=r"instance 'i': Inertia_cs.fmu is not a Model "
                                            r"Exchange FMU \(it offers cs\)"):
        interface(cs_only, interface="me")
    with pytest.raises(TopologyError, match="Inertia_me.fmu is not a co-simulation FMU"):
        interface(me_only, interface="cs")
    with pytest.raises(TopologyError, match="interface 'ModelExchange'; choose 'cs'"):
        interface(both, interface="ModelExchange")
    with pytest.raises(TopologyError, match="solver settings apply to Model Exchange"):
        interface(both, solver=MESolver())
    with pytest.raises(TopologyError, match="solver 'cvode' is not an MESolver"):
        interface(me_only, solver="cvode")
    with pytest.raises(TopologyError, match="unknown method 'euler'"):
        MESolver("euler")
    with pytest.raises(TopologyError, match="rtol = 0.0 is not a positive number"):
        MESolver(rtol=0.0)
    loop = tustin(fmu_dir, both)
    assert loop.replace_instance("shaft", interface="me").instance("shaft").interface == "me"
    with pytest.raises(TopologyError):  # nothing instantiated for a bad system
        simulate(loop.replace_instance("shaft", interface="xx"), 0.1, STEP)


# --- the paper loops with the ME plant ---------------------------------------------------------
@pytest.mark.slow  # the presliding loop's ME mass stands for it in the fast lane
@pytest.mark.parametrize("method", METHODS)
def test_tustin_loop_with_the_me_inertia_equals_cs_and_python(fmu_dir, c_dir, method):
    inertia = build_c_fmu("Inertia", c_dir)
    solver = MESolver(method)
    names = ("shaft.phi", "shaft.w", "shaft.x", "shaft.v", "pid.u")
    py, cs, me = isolated(_runs, [tustin(fmu_dir, None), tustin(fmu_dir, inertia),
                                  tustin(fmu_dir, inertia, interface="me", solver=solver)],
                          1.0, names=names)
    np.testing.assert_array_equal(cs["shaft.phi"], py["shaft.x"])  # (test_foreign_plant)
    assert_within_bound(me["shaft.phi"], cs["shaft.phi"], solver, "phi vs CS")
    assert_within_bound(me["shaft.w"], cs["shaft.w"], solver, "w vs CS")
    assert_within_bound(me["shaft.phi"], py["shaft.x"], solver, "phi vs RotatingShaft")
    assert_within_bound(me["shaft.w"], py["shaft.v"], solver, "w vs RotatingShaft")
    assert np.max(np.abs(cs["shaft.w"])) > 0.5  # the loop moved


@pytest.mark.parametrize("method", METHODS)
def test_presliding_loop_with_the_me_mass_equals_cs_and_python(fmu_dir, c_dir, method):
    mass = build_c_fmu("Mass", c_dir, ("me",))
    mass_cs = build_c_fmu("Mass", c_dir, ("cs",))
    solver = MESolver(method)
    names = ("mass.s", "mass.v", "mass.x")
    py, cs, me = isolated(_runs, [presliding(fmu_dir, None), presliding(fmu_dir, mass_cs),
                                  presliding(fmu_dir, mass, solver=solver)], 1.0, names=names)
    assert_within_bound(me["mass.s"], cs["mass.s"], solver, "s vs CS")
    assert_within_bound(me["mass.v"], cs["mass.v"], solver, "v vs CS")
    assert_within_bound(me["mass.s"], py["mass.x"], solver, "s vs UnitMass")
    assert_within_bound(me["mass.v"], py["mass.v"], solver, "v vs UnitMass")
    assert abs(cs["mass.s"][-1]) < 1e-2 < abs(cs["mass.s"][0])  # the step was made


@pytest.mark.parametrize("case", ["gauss-seidel", pytest.param("delayed", marks=pytest.mark.slow),
                                  pytest.param("pid at 2 ms", marks=pytest.mark.slow),
                                  "mass at 2 ms"])
@pytest.mark.parametrize("method", ["cvode", pytest.param("Radau", marks=pytest.mark.slow)])
def test_other_modes_and_multi_rate_with_an_me_instance(fmu_dir, c_dir, case, method):
    mass = build_c_fmu("Mass", c_dir)
    solver = MESolver(method)
    cs, me = presliding(fmu_dir, mass), presliding(fmu_dir, mass, interface="me", solver=solver)
    mode = case if case in ("gauss-seidel", "delayed") else "exact"
    if mode == "exact":
        slow = case.split()[0]
        cs, me = cs.replace_instance(slow, step=2e-3), me.replace_instance(slow, step=2e-3)
    cs_run, me_run = isolated(_runs, [cs, me], 0.5, mode, names=("mass.s", "mass.v"))
    assert_within_bound(me_run["mass.s"], cs_run["mass.s"], solver, f"{case} s")
    assert_within_bound(me_run["mass.v"], cs_run["mass.v"], solver, f"{case} v")


# --- the iterative mode ------------------------------------------------------------------------
def test_iterative_mode_is_refused_for_an_me_fmu_without_state(fmu_dir, c_dir, no_instantiation):
    nostate = build_c_fmu("Mass", c_dir, ("me",), can_get_set_state=False)
    with pytest.raises(OptionError, match=r"instance 'mass' \(Mass_me_nostate.fmu\) declares "
                                          r"canGetAndSetFMUstate=\"false\""):
        simulate(presliding(fmu_dir, nostate), 0.1, STEP, mode="iterative")


@pytest.mark.parametrize("solver", [pytest.param(MESolver("cvode", rtol=1e-12, atol=1e-14),
                                                 id="cvode"),
                                    pytest.param(MESolver("Radau"), id="Radau",
                                                 marks=pytest.mark.slow)])
def test_iterative_mode_with_an_me_instance_converges(fmu_dir, c_dir, solver):
    """Each step is re-taken from the saved FMU state (and the wrapper's bookkeeping) with
    the solver restarted: it converges like the CS mass (iterations within 2 %) and lands
    within the solver's bound. The step's end values move by about the solver's local error
    between re-takes (its internal steps adapt to the inputs), so the iteration's tolerance
    (1e-10 here) must lie above what the loop makes of that: CVODE at rtol 1e-10 does not
    converge here at tolerance 1e-7 (measured), at 1e-12 it does."""
    mass = build_c_fmu("Mass", c_dir)
    cs, me = isolated(_runs, [presliding(fmu_dir, mass),
                              presliding(fmu_dir, mass, interface="me", solver=solver)],
                      0.3, "iterative", names=("mass.s", "mass.v"))
    assert_within_bound(me["mass.s"], cs["mass.s"], solver, "s")
    assert_within_bound(me["mass.v"], cs["mass.v"], solver, "v")
    assert abs(int(me["iterations"]) - int(cs["iterations"])) <= 0.02 * int(cs["iterations"])


# --- state events: the end stop ----------------------------------------------------------------
def _stop_run(system: System, stop: float, step: float = STEP
              ) -> tuple[dict[str, np.ndarray], list[str], list[tuple[float, str]]]:
    with Simulation(system, step) as sim:
        res = sim.run(stop)
        slave = sim.execution.slaves["stop"]  # type: ignore[union-attr]
        assert isinstance(slave, MESlave)
        events = list(slave.events)
    return {n: res[n] for n in res.names} | {"time": res.time}, res.types, events


def end_stop(fmu: Path, solver: MESolver, **parameters: float) -> System:
    return System((Instance("stop", str(fmu), parameters, solver=solver),))


@pytest.mark.parametrize("method", METHODS)
def test_impact_in_free_flight_is_located_within_the_event_tolerance(c_dir, method):
    """s = v0 t reaches s_max = 0.1234 at t_i = 0.1234 s (off the 1 ms grid); every method
    integrates the straight line exactly, so the event time is off by the location alone:
    |t_e - t_i| <= event_tolerance. After it v = -e v0 and s = s_max - e v0 (t - t_e), within
    e v0 event_tolerance of s_max - e v0 (t - t_i)."""
    solver = MESolver(method)
    fmu = build_c_fmu("EndStop", c_dir)
    r, types, events = isolated(_stop_run, end_stop(fmu, solver, s_max=0.1234, v_start=1.0,
                                                    F_step=0.0, e=0.5), 0.4)
    (t_e, kind), = events  # (the force step, at 0.5 s, lies beyond the horizon)
    assert kind == "state"
    assert abs(t_e - 0.1234) <= solver.event_tolerance
    t = r["time"]
    after = t > t_e
    np.testing.assert_allclose(r["stop.v"][after], -0.5, rtol=0, atol=1e-13)
    np.testing.assert_allclose(r["stop.s"][after], 0.1234 - 0.5 * (t[after] - 0.1234),
                               rtol=0, atol=0.5 * solver.event_tolerance + 1e-15)  # e v0 dt
    np.testing.assert_allclose(r["stop.s"][~after], t[~after], rtol=0, atol=1e-12)
    assert list(r["stop.impacts"]) == [float(x) for x in after]
    assert not np.any(r["stop.contact"])  # e v0 = 0.5 m/s > v_min: it flies off again


@pytest.mark.parametrize("method", METHODS)
def test_bouncing_to_rest_every_impact_and_rebound_are_right(c_dir, method):
    """Under a constant force (a = 2 from t = 0) the mass bounces on the stop with e = 0.5:
    impact k at the analytic t_k with speed v_k = 2 sqrt(0.1) e^(k-1), rebound -e v_k, until
    the rebound falls to v_min = 1e-3 (the tenth impact): then contact (Boolean) and
    impacts (Integer) = 10. The impact location is ill-conditioned as the speed falls, so
    the tolerance is on the indicator: |t_e - t_k| v_k <= event_tolerance v_k plus the
    solver's position error over the flight, 2 N (rtol s_max + atol)."""
    solver = MESolver(method)
    fmu = build_c_fmu("EndStop", c_dir)
    r, types, events = isolated(_stop_run, end_stop(fmu, solver, s_max=0.1, F_step=2.0,
                                                    t_step=0.0, e=0.5), 1.5)
    impacts = [t for t, kind in events if kind == "state"]
    speeds = 2.0 * math.sqrt(0.1) * 0.5 ** np.arange(10)
    t_k = math.sqrt(0.1) + np.concatenate(([0.0], np.cumsum(speeds[1:])))  # 2 v / a
    assert len(impacts) == 10
    n = round(t_k[-1] / STEP)
    position_error = loop_bound(n, 0.1, solver)
    assert np.all(np.abs(impacts - t_k) * speeds <= solver.event_tolerance * speeds
                  + position_error), np.abs(impacts - t_k) * speeds
    t = r["time"]
    first = (t > impacts[0]) & (t < impacts[1])  # the first rebound: v = -e v_1 + a (t - t_1)
    np.testing.assert_allclose(r["stop.v"][first], -0.5 * speeds[0] + 2.0 * (t[first] - t_k[0]),
                               rtol=0, atol=1e-6)
    assert r["stop.impacts"][-1] == 10.0 and np.all(np.diff(r["stop.impacts"]) >= 0)
    resting = t > impacts[-1]
    assert np.all(r["stop.contact"][resting] == 1.0) and np.all(r["stop.contact"][~resting] == 0)
    assert np.all(r["stop.s"][resting] == 0.1) and np.all(r["stop.v"][resting] == 0.0)
    names = list(r)
    assert types[names.index("stop.impacts")] == "Integer"
    assert types[names.index("stop.contact")] == "Boolean"


# --- time events -------------------------------------------------------------------------------
@pytest.mark.parametrize("t_step", [0.5003, 0.5, math.nextafter(0.5, 1.0)],
                         ids=["off the grid", "on the grid", "a clock tick after the grid"])
@pytest.mark.parametrize("method", METHODS)
def test_the_force_step_comes_at_t_step(c_dir, method, t_step):
    """F(t) = 2 N from t_step on (nextEventTime): s = (t - t_step)^2 after it, within the
    solver's bound; at 0.501 instead of 0.5003 s would be off by 6e-4 m. On the grid the
    row at t_step already shows the step (a communication point's values are those after
    its events); one clock tick (1.1e-16 s) after a grid point it belongs to that point: the
    FMU is set to t_step itself for it (the FMU checks t >= t_step; at the grid point it
    would not step and the event would repeat)."""
    solver = MESolver(method)
    fmu = build_c_fmu("EndStop", c_dir)
    r, _, events = isolated(_stop_run, end_stop(fmu, solver, s_max=10.0, t_step=t_step), 1.0)
    assert events == [(t_step, "time")]  # at exactly t_step
    t = r["time"]
    s = np.where(t < t_step, 0.0, (t - t_step) ** 2)
    assert np.max(np.abs(r["stop.s"] - s)) <= loop_bound(len(t), 0.25, solver)
    assert np.max(np.abs(r["stop.v"] - np.where(t < t_step, 0.0, 2.0 * (t - t_step)))) <= 1e-12
    np.testing.assert_array_equal(r["stop.a"], np.where(t < t_step - 1e-12, 0.0, 2.0))


# --- input events ------------------------------------------------------------------------------
def locking(fmu_dir: Path, stop: Path, inertia: Path) -> System:
    """The end stop (e = 0: resting from its impact at 0.1234 s) locks the ME inertia,
    driven by 2 N.m (phi = t^2), through contact -> locked (Boolean); impacts (Integer) ->
    a unitless Gain (Integer -> Real)."""
    return System(
        (Instance("drive", "Gain", {"K": 0.0, "y0": 2.0}),
         Instance("stop", str(stop), {"s_max": 0.1234, "v_start": 1.0, "F_step": 0.0,
                                      "e": 0.0}),
         Instance("inertia", str(inertia), {"J": 1.0}, interface="me"),
         Instance("count", "Gain", {"K": 3.0})),
        (Connection("drive.y", "inertia.tau"), Connection("stop.contact", "inertia.locked"),
         Connection("stop.impacts", "count.u")), fmu_dir=fmu_dir)


def _locking_run(system: System, mode: str) -> dict[str, Any]:
    with Simulation(system, STEP, mode=mode) as sim:
        res = sim.run(0.3)
        slaves = sim.execution.slaves  # type: ignore[union-attr]
        events = {n: list(slaves[n].events) for n in ("stop", "inertia")}  # type: ignore[attr-defined]
    return {n: res[n] for n in res.names} | {"time": res.time, "events": events,
                                             "types": dict(zip(res.names, res.types))}


@pytest.mark.parametrize("mode, t_lock, held_row",
                         [("exact", 0.124, 0), ("delayed", 0.124, 1),
                          ("gauss-seidel", 0.123, 1), ("iterative", 0.124, 0)])
def test_a_discrete_input_is_set_in_event_mode(fmu_dir, c_dir, mode, t_lock, held_row):
    """contact turns true at the impact (0.1234 s); the master sets locked at the next
    communication point, 0.124 s (Gauss-Seidel: before the inertia's step from 0.123 s, on
    the end value of the stop stepped before it). The C inertia refuses a change of locked
    in continuous-time mode, so the run only goes through if the wrapper enters event mode;
    the event iteration zeroes w (the solver restarts from it): phi = t_lock^2 from then on,
    held true from that row (delayed: the next row, it reads before it sets)."""
    stop = build_c_fmu("EndStop", c_dir)
    inertia = build_c_fmu("Inertia", c_dir)
    r = isolated(_locking_run, locking(fmu_dir, stop, inertia), mode)
    assert r["events"]["inertia"] == [(pytest.approx(t_lock, abs=1e-15), "input")]
    (t_impact, kind), = r["events"]["stop"]  # once, also in the iterative mode's re-takes
    assert kind == "state" and abs(t_impact - 0.1234) <= 1e-10
    t = r["time"]
    k = int(round(t_lock / STEP))
    before, after = t < t_lock - 1e-12, t > t_lock + 1e-12
    tolerance = loop_bound(k, t_lock**2, MESolver())
    assert np.max(np.abs(r["inertia.phi"][before] - t[before] ** 2)) <= tolerance
    assert np.max(np.abs(r["inertia.phi"][after] - t_lock**2)) <= tolerance
    assert np.all(r["inertia.w"][after] == 0.0)
    assert np.all(r["inertia.held"][k + held_row:] == 1.0)
    assert np.all(r["inertia.held"][:k + held_row] == 0.0)
    assert r["types"]["stop.contact"] == "Boolean" and r["types"]["inertia.held"] == "Boolean"
    assert r["types"]["stop.impacts"] == "Integer" and r["types"]["count.y"] == "Real"
    lag = 1 if mode == "delayed" else 0  # a direct feedthrough sees its input a step late
    np.testing.assert_array_equal(r["count.y"][lag:], 3.0 * r["stop.impacts"][:len(t) - lag])


def _release(fmu_dir: Path, stop: Path, method: str) -> System:
    """Resting at the stop (e = 0) pushed by f = +1 N; f steps to -1 N at 0.3003 s (held
    by the master until the point 0.301 s)."""
    return System(
        (Instance("step", "StepTranslational", {"height": -2.0, "offset": 1.0,
                                                "t_step": 0.3003}),
         Instance("g", "Gain", {"K": 1.0}),
         Instance("stop", str(stop), {"s_max": 0.1, "v_start": 1.0, "F_step": 0.0, "e": 0.0},
                  solver=MESolver(method))),
        (Connection("step.r", "g.u"), Connection("g.y", "stop.f")), fmu_dir=fmu_dir)


@pytest.mark.parametrize("method", METHODS)
def test_a_continuous_input_jump_across_an_indicator_is_an_event(fmu_dir, c_dir, method):
    """In contact the indicator is the net force: f jumping from +1 to -1 N at the
    communication point 0.301 s moves it across 0 with no time passing, which no solver
    sees; the wrapper takes it as an input event there and the mass leaves the stop:
    s = 0.1 - (t - 0.301)^2 / 2. (Without it the mass would stay at the stop.)"""
    stop = build_c_fmu("EndStop", c_dir)
    r, _, events = isolated(_stop_run, _release(fmu_dir, stop, method), 0.5)
    t_i = math.sqrt(1.2) - 1.0  # s = t + t^2 / 2 reaches 0.1
    assert [k for _, k in events] == ["state", "input", "time"]
    assert abs(events[0][0] - t_i) <= 1e-9 and events[1][0] == pytest.approx(0.301, abs=1e-15)
    t = r["time"]
    s = np.where(t < t_i, t + t**2 / 2, np.where(t <= 0.301, 0.1, 0.1 - 0.5 * (t - 0.301)**2))
    assert np.max(np.abs(r["stop.s"] - s)) <= 1e-8
    assert list(r["stop.contact"][[95, 96, 300, 301]]) == [0.0, 1.0, 1.0, 0.0]  # at 0.301


# --- step events, termination, failures ------------------------------------------------------
def _with_completed_step_hook(system: System, after: float, flag: str, stop: float
                              ) -> tuple[list[tuple[float, str]], Any]:
    """Run with the FMU's fmi2CompletedIntegratorStep answer changed: after ``after`` s it
    asks once for a step event (``flag="enter"``) or for termination (``"terminate"``)."""
    original = MESlave.instantiate

    def instantiate(self: MESlave, logging_on: bool = True) -> None:
        original(self, logging_on)
        real = self._me["CompletedIntegratorStep"]
        asked = []

        def completed(c: Any, no_rollback: Any, enter: Any, terminate: Any) -> int:
            status = real(c, no_rollback, enter, terminate)
            if self._book.time > after and not asked:
                asked.append(self._book.time)
                (self._enter if flag == "enter" else self._terminate).value = 1
            return status

        self._me["CompletedIntegratorStep"] = completed

    MESlave.instantiate = instantiate  # type: ignore[method-assign]  # (a forked child)
    with Simulation(system, STEP) as sim:
        res = sim.run(stop)
        return list(sim.execution.slaves["stop"].events), (res["stop.s"], res.time, res.info)


@pytest.mark.parametrize("method", ["cvode", pytest.param("Radau", marks=pytest.mark.slow)])
def test_a_step_event_and_a_termination_request(c_dir, method):
    """A step event (fmi2CompletedIntegratorStep's enterEventMode) is handled at the
    completed step that asks for it, the motion going on unchanged; terminateSimulation ends
    the run cleanly at that completed step (FMI 2.0, 3.2.2), its values there the last point,
    the rows before kept."""
    fmu = build_c_fmu("EndStop", c_dir)
    system = end_stop(fmu, MESolver(method), s_max=10.0, t_step=0.0)  # s = t^2
    events, (s, _, _) = isolated(_with_completed_step_hook, system, 0.25, "enter", 0.5)
    (t_event, kind), = events
    assert kind == "step" and 0.25 < t_event <= 0.25 + STEP
    t = np.arange(501) * STEP
    assert np.max(np.abs(s - t**2)) <= loop_bound(500, 0.25, MESolver(method))
    _, (s, times, info) = isolated(_with_completed_step_hook, system, 0.25, "terminate", 0.5)
    end = info["terminated_at"]
    assert info["terminated_by"] == "stop" and 0.25 < end <= 0.25 + STEP
    assert len(times) == 252 and times[-2] == pytest.approx(0.25) and times[-1] == end
    assert abs(s[-1] - end**2) <= loop_bound(251, 0.25, MESolver(method))  # read at the end


def _diverging(fmu_dir: Path, stop: Path, method: str) -> tuple[str, str, float, int]:
    """Positive velocity feedback f = 1e4 v on 1 g: v grows 1e4-fold per step until the
    solver's states overflow (no stop within reach)."""
    system = System(
        (Instance("g", "Gain", {"K": 1e4}),
         Instance("stop", str(stop), {"m": 1e-3, "v_start": 1.0, "s_max": 1e300,
                                      "F_step": 0.0}, solver=MESolver(method))),
        (Connection("stop.v", "g.u"), Connection("g.y", "stop.f")), fmu_dir=fmu_dir)
    with pytest.raises(SolverError) as info:
        simulate(system, 1.0, STEP)
    err = info.value
    return type(err).__name__, str(err), err.time, len(err.result.time)


@pytest.mark.parametrize("method", METHODS)
def test_non_finite_states_end_the_run_with_a_solver_error(fmu_dir, c_dir, method):
    stop = build_c_fmu("EndStop", c_dir)
    kind, message, time, rows = isolated(_diverging, fmu_dir, stop, method)
    assert message.startswith(f"instance 'stop': fmi2DoStep ({method}) failed at t = ")
    assert "is not finite" in message and 0.05 < time < 0.1
    assert rows == round(time / STEP) + 1  # every row up to the failing step


def _coarse(system: System) -> str:
    """The scipy integrator bisecting to 1e-4 s while the instance states 1e-10 s."""
    original = ScipyIntegrator.__init__

    def coarse(self: ScipyIntegrator, *args: Any) -> None:
        original(self, *args)
        self.settings = MESolver(self.settings.method, event_tolerance=1e-4)

    ScipyIntegrator.__init__ = coarse  # type: ignore[method-assign]  # (a forked child)
    with pytest.raises(SolverError) as info:
        simulate(system, 0.3, STEP)
    return str(info.value)


def test_a_state_event_located_coarser_than_stated_is_refused(c_dir):
    fmu = build_c_fmu("EndStop", c_dir)
    system = end_stop(fmu, MESolver("Radau"), s_max=0.1234, v_start=1.0, F_step=0.0)
    message = isolated(_coarse, system)
    assert message.startswith("instance 'stop': fmi2DoStep (Radau) failed at t = 0.1234")
    assert "not located within the stated tolerance" in message


def _twice(system: System) -> list[tuple[Any, list[tuple[float, str]]]]:
    out = []
    with Simulation(system, STEP) as sim:
        for _ in range(2):
            res = sim.run(1.5)
            out.append(([res[n].tobytes() for n in res.names],
                        list(sim.execution.slaves["stop"].events)))  # type: ignore
    return out


def test_a_reset_me_instance_runs_like_a_fresh_one(c_dir):
    """fmi2Reset between the runs of a Simulation: the bouncing run again, bitwise, with the
    same events (the wrapper's bookkeeping cleared with it)."""
    fmu = build_c_fmu("EndStop", c_dir)
    first, second = isolated(_twice, end_stop(fmu, MESolver(), s_max=0.1, F_step=2.0,
                                              t_step=0.0))
    assert len(first[1]) == 10 and first == second


def _refused(system: System) -> tuple[str, str, str, str, int]:
    with pytest.raises(FMUCallError) as info:
        simulate(system, 0.1, STEP)
    e = info.value
    return e.instance, e.function, e.status, " ".join(e.messages), len(e.result.time)


def test_an_fmu_refusal_stays_an_fmu_call_error(c_dir):
    """The FMU's own refusal (a start beyond the stop, refused where the FMU first computes
    from its parameters: the master's first read in initialization mode) is an FMUCallError
    with the FMU's status, function and log, not a solver failure."""
    fmu = build_c_fmu("EndStop", c_dir)
    instance, function, status, log, rows = isolated(_refused,
                                                     end_stop(fmu, MESolver(), s_start=0.2))
    assert (instance, function, status, rows) == ("stop", "fmi2GetReal", "error", 0)
    assert "s_start > s_max" in log
