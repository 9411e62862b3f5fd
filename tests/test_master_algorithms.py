"""Master algorithms: coupling modes and their orders, input extrapolation, multi-rate,
algebraic loops.

The smooth test loop is a unit mass on a linear spring-damper (two FMUs, the force a direct
feedthrough of x and v), checked against the closed-form damped oscillation. Theory for the
held-input (zero-order-hold) couplings: the force is held over each step, a local error
O(h^2), so the global error is first order in h (Jacobi, delayed, Gauss-Seidel). Linear
extrapolation to the step's midpoint (Adams-Bashforth 2 for the force) and the converged
iterative step with trapezoidal held inputs have local error O(h^3): second order.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import in_dir, isolated

from cosim.accuracy.reference import MonolithicReference, coupling_error
from cosim.engine.master import simulate
from cosim.engine.plan import algebraic_loops
from cosim.engine.system import Connection, Instance, System
from cosim.errors import ConvergenceError, TopologyError
from cosim.topologies.presliding import presliding_loop

K, D, X0 = (2.0 * math.pi) ** 2, 1.0, 0.5  # N/m, N.s/m, m on 1 kg


def oscillator(fmu_dir) -> System:
    return System(
        (Instance("mass", "UnitMass", {"m": 1.0, "x0": X0, "v0": 0.0}),
         Instance("spring", "SpringDamperTranslational", {"k": K, "d": D})),
        (Connection("mass.x", "spring.x"), Connection("mass.v", "spring.v"),
         Connection("spring.F", "mass.F")),
        fmu_dir=fmu_dir)


def exact_x(t: np.ndarray) -> np.ndarray:
    wn, zeta = math.sqrt(K), D / (2.0 * math.sqrt(K))
    wd = wn * math.sqrt(1.0 - zeta**2)
    return np.exp(-zeta * wn * t) * X0 * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))


def _run_error(fmu_dir, h, mode, extrapolation):
    res = simulate(oscillator(fmu_dir), 1.0, h, mode=mode, extrapolation=extrapolation)
    return (float(np.max(np.abs(res["mass.x"] - exact_x(res.time)))),
            res.info["iterations"] / round(1.0 / h))


ORDERS = [("exact", 0, 1), ("delayed", 0, 1), ("gauss-seidel", 0, 1), ("exact", 1, 2),
          ("iterative", 0, 2)]
# the fast lane: the hold and the trapezoidal iteration (multi-rate: the hold); the slow lane
# every mode
SLOW = pytest.mark.slow
LANES = [o if o[0] in ("exact", "iterative") and o[1] == 0 else pytest.param(*o, marks=SLOW)
         for o in ORDERS]
MULTIRATE_LANES = [lane if o[0] == "exact" and o[1] == 0 else pytest.param(*o, marks=SLOW)
                   for o, lane in zip(ORDERS, LANES) if o[0] != "delayed"]


@pytest.mark.parametrize("mode,extrapolation,order", LANES)
def test_observed_order_matches_theory_on_the_damped_oscillator(fmu_dir, mode, extrapolation,
                                                                order):
    hs = [1 / 100, 1 / 200, 1 / 400, 1 / 800]
    runs = [isolated(_run_error, fmu_dir, h, mode, extrapolation) for h in hs]
    errors = [e for e, _ in runs]
    observed = [math.log2(errors[i] / errors[i + 1]) for i in range(len(hs) - 1)]
    assert all(abs(p - order) < 0.25 for p in observed[1:]), (errors, observed)
    if mode == "iterative":  # it did re-take steps, and converged within a few iterations
        assert all(1.0 <= it <= 10.0 for _, it in runs), runs


def test_extrapolation_and_iteration_beat_the_hold_at_equal_step(fmu_dir):
    h = 1 / 200
    hold = isolated(_run_error, fmu_dir, h, "exact", 0)[0]
    assert isolated(_run_error, fmu_dir, h, "exact", 1)[0] < 0.1 * hold
    assert isolated(_run_error, fmu_dir, h, "iterative", 0)[0] < 0.1 * hold


def test_extrapolation_leaves_discrete_signals_alone(fmu_dir):
    """The presliding loop's PID is sampled (discrete): its output and its sampled inputs
    are never extrapolated, so with extrapolation the PID still sees the exact x(t_k)."""
    system = in_dir(presliding_loop(S=1e3), fmu_dir)

    def run():
        res = simulate(system, 0.05, 1e-3, extrapolation=1)
        return res["mass.x"], res["pid.e"], res["reference.r"]

    x, e, r = isolated(run)
    assert np.array_equal(e, r - x)


# --- multi-rate -------------------------------------------------------------------------
def _multirate(fmu_dir, pid_step, h, stop):
    system = in_dir(presliding_loop(S=1e3), fmu_dir).replace_instance("pid", step=pid_step)
    res = simulate(system, stop, h)
    return res.time, res["mass.x"], res["pid.u"]


def test_a_slow_instance_holds_its_output_between_its_steps(fmu_dir):
    t, x, u = isolated(_multirate, fmu_dir, 1e-3, 1e-4, 0.05)
    blocks = u[:-1].reshape(-1, 10)
    assert np.all(blocks == blocks[:, :1])  # held over each 1 ms PID period
    assert len(np.unique(blocks[:, 0])) > 10  # and it does change from period to period
    assert np.all(np.diff(x[20:200]) != 0)  # while the mass moves at every 0.1 ms point


def test_every_instance_slow_equals_the_single_rate_run(fmu_dir):
    system = in_dir(presliding_loop(S=1e3), fmu_dir)

    def run():
        slow = System(tuple(Instance(i.name, i.fmu, i.parameters, 2e-3)
                            for i in system.instances), system.connections, system.fmu_dir)
        a = simulate(slow, 0.2, 1e-3)
        b = simulate(system, 0.2, 2e-3)
        return a["mass.x"][::2], b["mass.x"]

    a, b = isolated(run)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-18)


def _multirate_error(fmu_dir, h, mode, extrapolation):
    system = in_dir(presliding_loop(S=1e3), fmu_dir).replace_instance("pid", step=1e-3)
    res = simulate(system, 0.3, h, mode=mode, extrapolation=extrapolation)
    return res["mass.x"]


@pytest.fixture(scope="module")
def presliding_reference(fmu_dir):
    """PID sampled every 1 ms, outputs on the finest grid used (0.125 ms)."""
    system = in_dir(presliding_loop(S=1e3), fmu_dir).replace_instance("pid", step=1e-3)
    ref = MonolithicReference(system).run(0.3, 1e-3 / 8)
    assert np.all(ref["mass.v"] >= 0)  # no reversal: the friction force is smooth in time
    return ref["mass.x"]


@pytest.mark.parametrize("mode,extrapolation,order", MULTIRATE_LANES)
def test_multirate_coupling_error_order_against_the_reference(fmu_dir, presliding_reference,
                                                             mode, extrapolation, order):
    """PID at its own 1 ms, mass and friction at h: the reference samples the PID every
    1 ms too, so the coupling error is the mass-friction coupling alone and must fall with
    the order of the algorithm. (Not so in delayed mode: there the PID acts on the position
    of its previous sample, 1 ms old at every h.)"""
    errors = []
    for j in (1, 2, 3):
        x = isolated(_multirate_error, fmu_dir, 1e-3 / 2**j, mode, extrapolation)
        errors.append(float(np.max(np.abs(x - presliding_reference[::2 ** (3 - j)]))))
    observed = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(abs(p - order) < 0.3 for p in observed), (errors, observed)


def test_an_instance_step_that_is_no_multiple_is_refused_before_instantiation(
        fmu_dir, no_instantiation):
    system = in_dir(presliding_loop(S=1e3), fmu_dir).replace_instance("pid", step=1.5e-3)
    with pytest.raises(TopologyError, match="pid.*not a whole multiple"):
        simulate(system, 0.01, 1e-3)


# --- algebraic loops --------------------------------------------------------------------
def gain_loop(fmu_dir, a, b, u0=1.0) -> System:
    """y_A = a (u0 + u_A), y_B = -b u_B, y_B -> u_A, y_A -> u_B: y_A = a u0 / (1 + a b)."""
    return System(
        (Instance("A", "Gain", {"K": a, "y0": a * u0}), Instance("B", "Gain", {"K": -b})),
        (Connection("B.y", "A.u"), Connection("A.y", "B.u")), fmu_dir=fmu_dir)


def test_the_loop_is_found_from_the_declared_dependencies(fmu_dir):
    assert algebraic_loops(gain_loop(fmu_dir, 0.5, 0.5).validate()) == [[("A", "y"),
                                                                          ("B", "y")]]
    assert algebraic_loops(oscillator(fmu_dir).validate()) == []


@pytest.mark.parametrize("solver,a,b", [("iterate", 0.5, 0.5), ("aitken", 0.5, 0.5),
                                        ("aitken", 2.0, 1.5)])
def test_fixed_point_of_two_gains(fmu_dir, solver, a, b):
    def run():
        res = simulate(gain_loop(fmu_dir, a, b), 0.01, 1e-3, algebraic_loops=solver,
                       tolerance=1e-13)
        return res["A.y"], res["B.y"], res.info["iterations"]

    ya, yb, iterations = isolated(run)
    expected = a / (1.0 + a * b)
    np.testing.assert_allclose(ya, expected, rtol=1e-12)
    np.testing.assert_allclose(yb, -b * expected, rtol=1e-12)
    if solver == "aitken":  # a linear map: at most three evaluations to the fixed point
        assert iterations <= 3 + len(ya)


def test_a_diverging_loop_is_an_error_naming_its_variables_and_time(fmu_dir):
    def run():
        try:
            simulate(gain_loop(fmu_dir, 2.0, 1.5), 0.01, 1e-3, algebraic_loops="iterate",
                     max_iterations=30)
        except ConvergenceError as exc:
            return str(exc), exc.time, exc.result is not None
        return None

    message, time, kept = isolated(run)
    assert "A.y" in message and "B.y" in message and "t = 0.0 s" in message
    assert time == 0.0 and kept


def test_the_reference_solves_the_same_loop(fmu_dir):
    res = MonolithicReference(gain_loop(fmu_dir, 2.0, 1.5)).run(0.01, 1e-3)
    np.testing.assert_allclose(res["A.y"], 2.0 / 4.0, rtol=1e-12)


def test_a_loop_is_still_an_error_by_default(fmu_dir, no_instantiation):
    with pytest.raises(TopologyError, match="algebraic loop.*A.y"):
        simulate(gain_loop(fmu_dir, 0.5, 0.5), 0.01, 1e-3)


def test_coupling_error_helper_sees_the_oscillator_hold(fmu_dir):
    """The monolithic reference of the oscillator is the closed form (both continuous)."""
    ref = MonolithicReference(oscillator(fmu_dir)).run(1.0, 1e-2)
    np.testing.assert_allclose(ref["mass.x"], exact_x(ref.time), atol=1e-9)

    def run():
        return simulate(oscillator(fmu_dir), 1.0, 1e-2)

    err = coupling_error(isolated(run), ref, "mass.x")
    assert 0 < err["max_abs"] < 0.1
