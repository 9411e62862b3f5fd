"""The master: convergence, coupling error against the monolithic reference, exchange order,
algebraic loops, recording.

Every co-simulation runs in a forked child (``conftest.isolated``); the monolithic
reference uses the kernels only and runs in-process.
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from conftest import REPO, in_dir, isolated

import cosim.engine.master
from cosim.accuracy.reference import MonolithicReference, coupling_error
from cosim.engine.master import simulate
from cosim.engine.recorder import time_text
from cosim.engine.system import Connection, Instance, System
from cosim.errors import TopologyError
from cosim.topologies.presliding import FC, KD, KI, KP, presliding_loop

# --- mass-spring loop: order of the sampled (zero-order-hold) coupling -------------------
K_SPRING = (2.0 * math.pi) ** 2  # N/m on 1 kg: period 1 s
X0_SPRING = 0.5


def spring_system(fmu_dir) -> System:
    """x'' = -k x from a unit mass and a PID used as a spring (u = Kp (b r - y), r = 0)."""
    return System(
        (Instance("mass", "UnitMass", {"m": 1.0, "x0": X0_SPRING, "v0": 0.0}),
         Instance("spring", "PIDTranslational",
                  {"Kp": K_SPRING, "Ki": 0.0, "Kd": 0.0, "b": 1.0})),
        (Connection("spring.u", "mass.u"), Connection("mass.x", "spring.y")),
        fmu_dir=fmu_dir)


def _spring_run(fmu_dir, h, mode):
    res = simulate(spring_system(fmu_dir), 1.0, h, mode=mode)
    return res.time, res["mass.x"], res["spring.u"]


def _spring_error(t, x):
    return float(np.max(np.abs(x - X0_SPRING * np.cos(math.sqrt(K_SPRING) * t))))


def test_spring_loop_converges_first_order_in_exact_mode(fmu_dir):
    """The spring force is sampled and held over a step, the mass integrated exactly: the
    one-step map has determinant 1 + k h^2 / 2, an amplitude drift of O(h) over a period, so
    the error against x0 cos(w t) must halve with h (measured orders 1.07, 1.04, 1.02)."""
    hs = [1 / 50, 1 / 100, 1 / 200, 1 / 400]
    errors = []
    for h in hs:
        t, x, u = isolated(_spring_run, fmu_dir, h, "exact")
        assert len(t) == round(1.0 / h) + 1
        assert np.array_equal(u, -K_SPRING * x)  # same-row feedthrough: u = -k x
        errors.append(_spring_error(t, x))
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(len(hs) - 1)]
    assert all(0.8 <= p <= 1.3 for p in orders), (errors, orders)
    assert errors[-1] < 0.05 * X0_SPRING  # and it does converge to the cosine


def test_spring_loop_delayed_mode_runs_and_differs(fmu_dir):
    h = 1 / 200
    t, x_exact, _ = isolated(_spring_run, fmu_dir, h, "exact")
    t_d, x_delayed, u_delayed = isolated(_spring_run, fmu_dir, h, "delayed")
    assert np.array_equal(t, t_d)
    assert np.all(np.isfinite(x_delayed))
    # delayed: u is read before y is set, so it acts on the previous row's position
    assert np.array_equal(u_delayed[1:], -K_SPRING * x_delayed[:-1])
    assert not np.array_equal(u_delayed[1:], -K_SPRING * x_delayed[1:])
    e_exact, e_delayed = _spring_error(t, x_exact), _spring_error(t, x_delayed)
    # the extra step of delay is a visibly different (here: larger) coupling error
    # (measured at h = 1/200: 0.025 exact, 0.080 delayed)
    assert np.max(np.abs(x_exact - x_delayed)) > 0.1 * e_exact
    assert e_delayed > 1.5 * e_exact
    assert e_delayed < 0.5 * X0_SPRING  # but it still follows the oscillation


# --- presliding loop against the monolithic reference --------------------------------------
def _presliding_run(fmu_dir, stop, h, mode="exact", S=1e3):
    res = simulate(in_dir(presliding_loop(S=S), fmu_dir), stop, h, mode=mode)
    return res


def _first_reversal(v: np.ndarray) -> int:
    """Index of the last row before the first sign change of v (v(0) = 0 excluded), or the
    last row if v keeps its sign over the whole run."""
    for j in range(1, len(v) - 1):
        if v[j] * v[j + 1] < 0.0:
            return j
    return len(v) - 1


def test_presliding_loop_matches_reference_until_first_reversal(fmu_dir):
    """Coupling error on mass.x up to the first velocity reversal of the reference.

    The reference samples the PID at the same instants, so the difference is the friction
    force held over each step. F rises from 0 to Fc within the presliding distance 1/S
    during the first steps and is then saturated: holding it costs an impulse of about
    Fc h / 2, i.e. a velocity error ~ Fc h / (2 m) (measured 6.1e-4 m/s at h = 1 ms), which
    the loop (slowest pole 20 /s, tau = 0.05 s) turns into a position error of at most
    ~ Fc h tau / (2 m) = 2.5e-5 m at h = 1 ms. Measured max |dx| up to the reversal at
    t = 0.104 s: 4.7e-6 m at h = 1 ms, 2.1e-6 m at h = 0.5 ms (first order). Tolerance:
    that O(h) bound, 5x the measurement. (With the I-PD loop in the paper's coordinates,
    see the shifted-loop test below, there is no reversal within 0.12 s and the measured
    errors over the whole horizon are 3.9e-6 m and 1.9e-6 m: the same bound holds.)
    """
    stop = 0.12
    errors = {}
    for h in (1e-3, 5e-4):
        system = in_dir(presliding_loop(S=1e3), fmu_dir)
        ref = MonolithicReference(system).run(stop, h)
        i = _first_reversal(ref["mass.v"])
        assert ref.time[i] > 0.05  # a long enough stretch is compared
        co = isolated(_presliding_run, fmu_dir, stop, h)
        assert np.array_equal(co.time, ref.time)
        d = np.abs(co["mass.x"][:i + 1] - ref["mass.x"][:i + 1])
        errors[h] = float(d.max())
        bound = FC * h * (1 / 20.0) / 2.0
        assert errors[h] < bound, f"h = {h}: max |dx| = {errors[h]:.3g} m > {bound:.3g} m"
        ce = coupling_error(co, ref, "mass.x")
        assert ce["max_abs"] >= errors[h]  # over the whole run, at least as large
    ratio = errors[1e-3] / errors[5e-4]
    assert 1.5 < ratio < 3.0, f"halving h divided the error by {ratio:.3g}, not ~2"


def _loop_reference(fmu_dir, stop, h, **kw):
    return MonolithicReference(in_dir(presliding_loop(S=1e3, **kw), fmu_dir)).run(stop, h)


def test_shifted_presliding_loop_has_the_same_dynamics(fmu_dir):
    """The spec runs the paper's loop (rest at 0, step to 1) shifted by -1 only for floating
    point resolution: the dynamics must be the same, x_shifted = x_paper - 1."""
    shifted = _loop_reference(fmu_dir, 0.3, 1e-3)
    paper = _loop_reference(fmu_dir, 0.3, 1e-3, x_start=0.0, x_ref=1.0)
    assert paper["pid.u"][0] == 0.0  # the paper's loop starts with no actuation
    assert shifted["pid.u"][0] == pytest.approx(paper["pid.u"][0], abs=1e-9)
    assert np.allclose(shifted["mass.x"], paper["mass.x"] - 1.0, rtol=0, atol=1e-9)


# --- exchange order ----------------------------------------------------------------------
def _both_modes(fmu_dir):
    out = {}
    for mode in ("exact", "delayed"):
        res = _presliding_run(fmu_dir, 0.05, 1e-3, mode)
        out[mode] = {n: res[n] for n in ("reference.r", "pid.e", "pid.u", "mass.x",
                                         "mass.v", "friction.F")}
        out[mode]["time"] = res.time
    return out


@pytest.fixture(scope="module")
def both_modes(fmu_dir):
    return isolated(_both_modes, fmu_dir)


def _pid_law(r, x, v, h):
    """u_k = Kp (b r_k - x_k) + Ki (I0 + sum_{j<k} (r_j - x_j) h) - Kd v_k (forward sum,
    r' = 0 unconnected), with the loop's own PID parameters (b = c = 0: the I-PD)."""
    p = presliding_loop().instance("pid").parameters
    assert (p["Kp"], p["Ki"], p["Kd"], p["c"], p["Tf"]) == (KP, KI, KD, 0.0, 0.0)
    e = r - x
    integral = p.get("I0", 0.0) + np.concatenate([[0.0], np.cumsum(e[:-1] * h)])
    return KP * (p.get("b", 1.0) * r - x) + KI * integral - KD * v


def test_exact_mode_has_no_artificial_delay(both_modes):
    d = both_modes["exact"]
    # the controller sees the mass position of the same communication point, bit for bit
    assert np.array_equal(d["pid.e"], d["reference.r"] - d["mass.x"])
    u = _pid_law(d["reference.r"], d["mass.x"], d["mass.v"], 1e-3)
    assert np.allclose(d["pid.u"], u, rtol=1e-12, atol=1e-8)


def test_delayed_mode_lags_one_row(both_modes):
    d = both_modes["delayed"]
    r, x, e = d["reference.r"], d["mass.x"], d["pid.e"]
    assert e[0] == r[0] - x[0]  # initialization is dependency-ordered in both modes
    assert np.array_equal(e[1:], r[:-1] - x[:-1])
    assert np.mean(e[1:] != r[1:] - x[1:]) > 0.9
    assert not np.allclose(d["mass.x"], both_modes["exact"]["mass.x"], rtol=0, atol=1e-6)


def test_self_loop_is_topology_error_naming_variables(fmu_dir, no_instantiation):
    """reduced.e depends directly on reduced.x_ref: feeding it back is an algebraic loop."""
    system = System((Instance("reduced", "FirstOrderPresliding"),),
                    (Connection("reduced.e", "reduced.x_ref"),), fmu_dir=fmu_dir)
    with pytest.raises(TopologyError) as info:
        simulate(system, 0.01, 1e-3)
    message = str(info.value)
    assert "algebraic loop" in message
    assert "reduced.e" in message and "reduced.x_ref" in message


def test_algebraic_loop_is_topology_error_naming_variables(fmu_dir, no_instantiation):
    """p1.e depends on p1.y directly and feeds p2.y, whose p2.e feeds p1.y: a cycle."""
    system = System(
        (Instance("p1", "PIDTranslational"), Instance("p2", "PIDTranslational")),
        (Connection("p1.e", "p2.y"), Connection("p2.e", "p1.y")), fmu_dir=fmu_dir)
    system.validate()  # the data itself is consistent: only the cycle is wrong
    with pytest.raises(TopologyError) as info:
        simulate(system, 0.01, 1e-3)
    message = str(info.value)
    assert "algebraic loop" in message
    for name in ("p1.e", "p2.y", "p2.e", "p1.y"):
        assert name in message


def test_feedback_through_a_state_is_not_an_algebraic_loop(fmu_dir):
    from cosim.engine.plan import ExchangePlan, Get

    vs = spring_system(fmu_dir).validate()
    plan = ExchangePlan.build(vs, 1e-3)  # mass.x has no direct dependency: no cycle
    flat = [("get" if isinstance(a, Get) else "set", a.instance, v)
            for a in plan.ordered for v in a.variables]
    # mass.x is read before spring.y is set, spring.u read after it, mass.u set last
    pos = {item: i for i, item in enumerate(flat)}
    assert pos[("get", "mass", "x")] < pos[("set", "spring", "y")]
    assert pos[("set", "spring", "y")] < pos[("get", "spring", "u")]
    assert pos[("get", "spring", "u")] < pos[("set", "mass", "u")]
    assert pos[("set", "mass", "u")] < pos[("get", "mass", "a")]


def _step_source(fmu_dir, t_step, stop, h):
    system = System((Instance("ref", "StepTranslational", {"t_step": t_step, "height": 1.0}),),
                    (), fmu_dir=fmu_dir)
    res = simulate(system, stop, h)
    return res.time, res["ref.r"]


@pytest.mark.parametrize("t_step", [0.25, 0.3, 1.026])
def test_step_source_switches_at_the_recorded_time(fmu_dir, t_step):
    """r = height * [t >= t_step] at every recorded communication point."""
    time, r = isolated(_step_source, fmu_dir, t_step, round(t_step + 0.01, 6), 1e-3)
    expected = np.where(time >= t_step, 1.0, 0.0)
    assert np.array_equal(r, expected), time[r != expected]


# --- recording -------------------------------------------------------------------------------
def _recorded(fmu_dir, csv_path):
    full = _presliding_run(fmu_dir, 0.02, 1e-3)
    full.to_csv(csv_path)
    part = simulate(in_dir(presliding_loop(), fmu_dir), 0.02, 1e-3,
                    record=["mass.x", "friction.F"], decimation=5, csv=csv_path.with_name(
                        "part.csv"))
    return full, part


def test_csv_has_units_in_header_and_the_recorded_rows(fmu_dir, tmp_path):
    path = tmp_path / "run.csv"
    full, part = isolated(_recorded, fmu_dir, path)
    with path.open() as f:
        rows = list(csv.reader(f))
    header = rows[0]
    assert header[0] == "time [s]"
    for col in ("mass.x [m]", "mass.v [m/s]", "mass.a [m/s2]", "pid.u [N]", "pid.e [m]",
                "friction.F [N]", "reference.r [m]"):
        assert col in header
    assert len(rows) == 1 + 21
    data = np.array([[float(v) for v in row] for row in rows[1:]])
    assert [row[0] for row in rows[1:]] == [time_text(t) for t in full.time]  # rounded
    np.testing.assert_allclose(data[:, 0], full.time, rtol=1e-15, atol=0)
    assert np.array_equal(data[:, header.index("mass.x [m]")], full["mass.x"])
    # record + decimation: the chosen columns of every 5th point, same values
    assert part.names == ["mass.x", "friction.F"]
    assert np.array_equal(part.time, full.time[::5])
    assert np.array_equal(part["friction.F"], full["friction.F"][::5])
    with tmp_path.joinpath("part.csv").open() as f:
        assert next(csv.reader(f)) == ["time [s]", "mass.x [m]", "friction.F [N]"]


def test_horizon_must_be_whole_number_of_steps(fmu_dir, monkeypatch):
    monkeypatch.setattr(cosim.engine.master, "Execution", None)  # never reached
    with pytest.raises(ValueError, match="whole number of steps"):
        simulate(spring_system(fmu_dir), 0.0105, 1e-3)


# --- several runs and instances in one (fresh) process ----------------------------------------
SCRIPT = textwrap.dedent("""
    import sys
    from pathlib import Path
    import dataclasses
    from cosim.master import simulate
    from cosim.system import Connection, Instance, System
    from cosim.topologies.presliding import presliding_loop

    fmus = Path(sys.argv[1])
    loop = dataclasses.replace(presliding_loop(), fmu_dir=fmus)
    a = simulate(loop, 0.02, 1e-3)
    b = simulate(loop, 0.02, 1e-3)
    assert (a.data == b.data).all(), "second run of the same system differs"
    two = System((Instance("ref", "StepTranslational", {"height": 1.0}),
                  Instance("p1", "PIDTranslational", {"Kp": 2.0}),
                  Instance("p2", "PIDTranslational", {"Kp": 3.0})),
                 (Connection("ref.r", "p1.r"), Connection("ref.r", "p2.r")), fmu_dir=fmus)
    c = simulate(two, 0.01, 1e-3)
    assert list(c["p1.u"]) == [2.0] * 11 and list(c["p2.u"]) == [3.0] * 11, "shared state"
    print("ok", a["mass.x"][-1].hex(), flush=True)
    # and a normal interpreter exit (the patched export library's destructors are sound)
""")


def test_repeated_runs_and_two_instances_in_one_fresh_process(fmu_dir):
    """A plain script (nothing imported but the master) runs a system twice and a system
    with two instances of one FMU, then exits normally: neither the pythonfmu 0.7.0
    globals-release crash nor its exit-time abort may come back."""
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(fmu_dir)], cwd=REPO,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    assert proc.stdout.startswith("ok ")
