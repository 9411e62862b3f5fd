"""The project's C test FMUs (``tests/c_fmu``): FMUs "from another tool", built with gcc.

- every variant (CS, ME, CS+ME, with and without FMU state) validates, declares what its
  binary does, and runs in fmpy;
- the CS inertia is exact for held inputs (analytic to round-off) and equals the project's
  RotatingShaft / UnitMass stepped with the same inputs once the load sign is flipped
  (flange convention: the C body adds tau_load, the project's plant subtracts F);
- the ME inertia under CVode equals the analytic motion within the solver tolerance, and
  its revolutions change at state events where the angle crosses 2 pi k;
- locked, held, mode, revolutions: Boolean and Integer variables with their own types;
- FMU state round trips, and the variant without state refuses;
- EndStop: the impact (state event) located within a stated tolerance with the state after
  it right, and the force step (time event) at its declared instant.

FMU instances live in forked children (``conftest.isolated``), as everywhere in the suite.
"""

from __future__ import annotations

import ctypes
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from c_fmu.build import (
    MODELS,
    CompilerUnavailable,
    build_c_fmu,
    fmu_file_name,
    unavailable_reason,
)
from conftest import ERROR, bits, isolated, open_fmu
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.validation import validate_fmu

from cosim.engine.execution import capturing_callbacks

REASON = unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"C test FMUs: {REASON}")

VARIANTS = [(name, ifs, state) for name, m in MODELS.items()
            for ifs in ([m.interfaces] + ([(i,) for i in m.interfaces] if len(m.interfaces) > 1
                                          else []))
            for state in (True, False)]
CS_BODIES = [("Inertia", "RotatingShaft", "tau", "tau_load", "phi", "w", "J", "phi_start",
              "w_start", "revolutions", 2 * math.pi),
             ("Mass", "UnitMass", "f", "f_load", "s", "v", "m", "s_start", "v_start",
              "metres", 1.0)]
RTOL_ME = 1e-10  # CVode relative tolerance of the ME runs (absolute: the same, nominals 1)


@pytest.fixture(scope="session")
def c_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("c_fmus")


# --- direct access to one instance ----------------------------------------------------------
class CInstance:
    """One instance of a C test FMU (CS or ME) driven through fmpy, its log captured."""

    def __init__(self, path: Path, interface: str = "cs") -> None:
        self.md = read_model_description(str(path))
        self.unzip = extract(str(path))
        self.var = {v.name: v for v in self.md.modelVariables}
        self.logs: list[tuple[int, str]] = []
        self._cb = capturing_callbacks(self.logs)
        kind = self.md.coSimulation if interface == "cs" else self.md.modelExchange
        cls = FMU2Slave if interface == "cs" else FMU2Model
        self.fmu = cls(guid=self.md.guid, unzipDirectory=self.unzip,
                       modelIdentifier=kind.modelIdentifier, instanceName="c")
        self.fmu.instantiate(callbacks=self._cb, loggingOn=True)
        self.nx = self.md.numberOfContinuousStates
        self.initialized = False  # fmi2Terminate only after initialization (FMI 2.0)

    def initialize(self, **values: Any) -> None:
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()
        self.initialized = True

    def set(self, **values: Any) -> None:
        for name, value in values.items():
            v = self.var[name]
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger,
                      "Boolean": self.fmu.setBoolean}[v.type]
            setter([v.valueReference], [value])

    def get(self, name: str) -> Any:
        v = self.var[name]
        getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger,
                  "Boolean": self.fmu.getBoolean}[v.type]
        return getter([v.valueReference])[0]

    def refused(self, call: Any, *args: Any, **kwargs: Any) -> str:
        """Run an FMI call that must fail with fmi2Error; the message it logged."""
        before = len(self.logs)
        with pytest.raises(FMICallException) as info:
            call(*args, **kwargs)
        assert info.value.status == ERROR
        errors = [m for s, m in self.logs[before:] if s >= ERROR]
        assert errors, "refused without an error-status log"
        return errors[-1]

    def states(self) -> np.ndarray:
        x = np.zeros(self.nx)
        self.fmu.getContinuousStates(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nx)
        return x

    def close(self) -> None:
        if self.initialized:
            self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.unzip, ignore_errors=True)


def me_run(path: Path, stop: float, start: dict[str, Any], **kw: Any) -> np.ndarray:
    return simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=stop,
                        start_values=start, relative_tolerance=RTOL_ME, **kw)


# --- builds -----------------------------------------------------------------------------------
@pytest.mark.parametrize("name, interfaces, state",  # the fast lane: the variants with state
                         [v if v[2] else pytest.param(*v, marks=pytest.mark.slow)
                          for v in VARIANTS])
def test_every_variant_validates_and_its_binary_has_what_it_declares(c_dir, name, interfaces,
                                                                     state):
    path = build_c_fmu(name, c_dir, interfaces, state)
    assert path.name == fmu_file_name(name, interfaces, state)
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    kinds = {"cs": md.coSimulation, "me": md.modelExchange}
    for kind, element in kinds.items():
        assert (element is not None) == (kind in interfaces), kind
        if element is not None:
            assert element.canGetAndSetFMUstate == state
            assert element.canSerializeFMUstate == state
    assert md.guid in (Path(__file__).parent / "c_fmu" / MODELS[name].description).read_text()

    def exported() -> dict[str, bool]:
        unzip = extract(str(path))
        lib = ctypes.CDLL(str(Path(unzip) / "binaries" / "linux64" / f"{name}.so"))
        shutil.rmtree(unzip)
        return {f: hasattr(lib, f) for f in ("fmi2DoStep", "fmi2GetDerivatives",
                                             "fmi2GetFMUstate")}

    symbols = isolated(exported)
    assert symbols == {"fmi2DoStep": "cs" in interfaces, "fmi2GetDerivatives": "me" in interfaces,
                       "fmi2GetFMUstate": True}
    if not state:  # the binary refuses what the description says it cannot do
        def get_state() -> str:
            c = CInstance(path, interfaces[0])
            c.initialize()
            message = c.refused(c.fmu.getFMUstate)
            c.close()
            return message

        assert "canGetAndSetFMUstate is false" in isolated(get_state)


def test_build_is_kept_when_unchanged_and_refuses_what_a_model_lacks(c_dir, monkeypatch):
    path = build_c_fmu("Inertia", c_dir)
    stamp = path.stat().st_mtime_ns
    assert build_c_fmu("Inertia", c_dir).stat().st_mtime_ns == stamp
    with pytest.raises(ValueError, match="EndStop offers interfaces"):
        build_c_fmu("EndStop", c_dir, ("cs",))
    monkeypatch.setenv("CC", "no-such-compiler-here")
    with pytest.raises(CompilerUnavailable, match="no-such-compiler-here"):
        build_c_fmu("Inertia", c_dir / "other")


@pytest.mark.parametrize("name, interface", [("Inertia", "CoSimulation"),
                                             ("Inertia", "ModelExchange"),
                                             ("Mass", "CoSimulation"),
                                             ("Mass", "ModelExchange"),
                                             ("EndStop", "ModelExchange")])
def test_fmpy_simulates_each_interface(c_dir, name, interface):
    path = build_c_fmu(name, c_dir)
    result = isolated(lambda: simulate_fmu(str(path), fmi_type=interface, stop_time=1.0))
    assert result["time"][-1] == pytest.approx(1.0)
    assert all(np.isfinite(result[n]).all() for n in result.dtype.names)


@pytest.mark.parametrize("name", list(MODELS))
def test_declared_starts_and_ranges_are_the_binary_ones(c_dir, name):
    """The hand-written description and the C variable table agree: every start value is
    what the binary holds, every declared bound is where it starts refusing (with the
    variable's name in the log), and a non-finite input is refused."""
    path = build_c_fmu(name, c_dir)

    def check() -> int:
        c = CInstance(path, MODELS[name].interfaces[0])
        checked = 0
        for v in c.md.modelVariables:
            if v.start is not None:
                start = {"Real": float, "Integer": int}.get(v.type, lambda s: s == "true")(v.start)
                assert c.get(v.name) == start, v.name
                checked += 1
            if v.causality == "parameter":
                for bound, outside in ((v.min, -1.0), (v.max, 1.0)):
                    if bound is None:
                        continue
                    b = float(bound)
                    c.set(**{v.name: int(b) if v.type == "Integer" else b})  # at the bound: ok
                    beyond = int(b + outside) if v.type == "Integer" else b + outside * (
                        abs(b) * 1e-9 + 1e-300)
                    assert v.name in c.refused(c.set, **{v.name: beyond})
                    checked += 1
                c.set(**{v.name: {"Real": float, "Integer": int}[v.type](v.start)})
            if v.causality == "input" and v.type == "Real":
                assert "not finite" in c.refused(c.set, **{v.name: math.nan})
                assert v.name in c.logs[-1][1]
        c.close()
        return checked

    assert isolated(check) >= 6  # (Stair, the smallest: 2 starts, 2 parameters' 4 bounds)


# --- the inertia in Co-Simulation ------------------------------------------------------------
def cs_run(path: Path, names: tuple[str, ...], params: dict[str, Any], inputs: dict[str, float],
           steps: list[float]) -> dict[str, list[Any]]:
    """Step a CS C FMU over ``steps`` with ``inputs`` held; every named output after each."""
    c = CInstance(path)
    c.initialize(**params)
    c.set(**inputs)
    out: dict[str, list[Any]] = {n: [c.get(n)] for n in names}
    t = 0.0
    for h in steps:
        c.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
        for n in names:
            out[n].append(c.get(n))
    c.close()
    return out


@pytest.mark.parametrize("body", CS_BODIES, ids=[b[0] for b in CS_BODIES])
def test_cs_body_under_constant_load_is_the_analytic_motion(c_dir, body):
    """x = x0 + v0 t + ((tau + tau_load) / J) t^2 / 2 after every step, fixed or variable
    steps, to round-off: the step is exact for held inputs (constant acceleration)."""
    name, _, tau, tau_load, x, v, J, x0, v0, *_ = body
    path = build_c_fmu(name, c_dir, ("cs",))
    p = {J: 0.37, x0: 0.3, v0: -1.25}
    a = (4.0 - 1.5) / p[J]
    rng = np.random.default_rng(3)
    for steps in ([1e-3] * 3000, list(rng.uniform(1e-4, 5e-3, 1000))):
        out = isolated(cs_run, path, (x, v, "a"), p, {tau: 4.0, tau_load: -1.5}, steps)
        t = np.array([math.fsum(steps[:k]) for k in range(len(steps) + 1)])  # exact sums
        x_exact = p[x0] + p[v0] * t + 0.5 * a * t**2
        v_exact = p[v0] + a * t
        scale = np.max(np.abs(x_exact))
        assert np.max(np.abs(np.array(out[x]) - x_exact)) <= 2e-15 * scale  # measured 4e-16
        assert np.max(np.abs(np.array(out[v]) - v_exact)) <= 2e-15 * np.max(np.abs(v_exact))
        assert set(out["a"]) == {a}


def test_cs_mode_1_is_one_euler_step_per_communication_step(c_dir):
    """mode = 1 (a fixed-step export): phi_N = phi0 + w0 t + a t^2 / 2 - a h t / 2, the
    explicit Euler sum, to round-off; it is not the exact motion."""
    path = build_c_fmu("Inertia", c_dir, ("cs",))
    h, n = 1e-2, 300
    out = isolated(cs_run, path, ("phi", "w"), {"J": 2.0, "mode": 1, "w_start": 0.5},
                   {"tau": 3.0}, [h] * n)
    t = h * np.arange(n + 1)
    euler = 0.5 * t + 0.75 * t**2 - 0.75 * h * t
    assert np.max(np.abs(np.array(out["phi"]) - euler)) <= 1e-13 * euler[-1]
    assert np.max(np.abs(np.array(out["w"]) - (0.5 + 1.5 * t))) <= 1e-14 * 5.0
    assert abs(out["phi"][-1] - (0.5 * 3 + 0.75 * 9)) == pytest.approx(0.75 * h * 3, rel=1e-9)


@pytest.mark.parametrize("body", CS_BODIES, ids=[b[0] for b in CS_BODIES])
def test_cs_body_equals_the_project_plant_with_the_load_sign_flipped(c_dir, fmu_dir, body):
    """The C body (J a = tau + tau_load) and the project's plant (m a = u - F), stepped with
    the same varying inputs, tau = u and tau_load = -F: equal to round-off (both are exact
    for held inputs with compensated sums; measured bitwise equal). With tau_load = +F
    (no sign flip) the load accelerates the body and the motions part."""
    name, plant, tau, tau_load, x, v, J, x0, v0, *_ = body
    path = build_c_fmu(name, c_dir, ("cs",))
    h, n = 1e-3, 2000

    def u(k: int) -> float:
        return 2.0 * math.sin(0.01 * k) + 0.3

    def friction(k: int) -> float:
        return 0.4 * math.tanh(50.0 * math.cos(0.013 * k))

    def run(sign: float) -> tuple[list[float], list[float]]:
        c = CInstance(path)
        c.initialize(**{J: 0.1, x0: 0.2, v0: -0.5})
        p = open_fmu(fmu_dir, plant, {"m": 0.1, "x0": 0.2, "v0": -0.5})
        dev, plant_x = [], []
        for k in range(n):
            c.set(**{tau: u(k), tau_load: sign * friction(k)})
            p.set(u=u(k), F=friction(k))
            got = [c.get(x), c.get(v), c.get("a")]
            want = p.get("x", "v", "a")
            dev.append(max(abs(g - w) for g, w in zip(got, want)))
            plant_x.append(want[0])
            c.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            assert p.step(k * h, h) == 0
        c.close()
        p.close()
        return dev, plant_x

    dev, xs = isolated(run, -1.0)
    assert max(dev) <= 1e-15 * max(1.0, max(map(abs, xs)))
    wrong, _ = isolated(run, 1.0)
    assert max(wrong) > 1e-2


# --- the inertia in Model Exchange -----------------------------------------------------------
@pytest.mark.parametrize("body", CS_BODIES, ids=[b[0] for b in CS_BODIES])
def test_me_body_under_cvode_is_the_analytic_motion_within_tolerance(c_dir, body):
    """CVode (fmpy, rtol = atol = 1e-10): |x - exact| <= 1e-8 (1 + max |x|) at every output
    point, and the count changes exactly where x crosses a whole period (state events)."""
    name, _, tau, tau_load, x, v, J, x0, v0, count, period = body
    path = build_c_fmu(name, c_dir, ("me",))
    p = {J: 0.5, x0: 0.3, v0: 1.0, tau: 10.0, tau_load: -2.0}
    r = isolated(me_run, path, 2.0, p, output=[x, v, count], output_interval=0.01)
    t, a = r["time"], 8.0 / p[J]
    x_exact = p[x0] + p[v0] * t + 0.5 * a * t**2
    assert np.max(np.abs(r[x] - x_exact)) <= 1e-8 * (1 + np.max(np.abs(x_exact)))
    assert np.max(np.abs(r[v] - (p[v0] + a * t))) <= 1e-8 * (1 + np.max(np.abs(r[v])))
    changed = np.nonzero(np.diff(r[count]))[0] + 1
    k = np.arange(1, len(changed) + 1)
    assert list(r[count][changed]) == list(k)  # one whole period at a time
    assert r[count][-1] == math.floor(x_exact[-1] / period)
    t_cross = (-p[v0] + np.sqrt(p[v0] ** 2 + 2 * a * (k * period - p[x0]))) / a
    assert np.max(np.abs(r["time"][changed] - t_cross)) <= 1e-8


def test_locked_holds_the_inertia_at_rest(c_dir):
    """CS: locked from step 100 to 200 stops the spinning inertia (w = 0, phi held, a = 0,
    held true after each of those steps); unlocked it starts again from rest. ME: locked
    from the start (w_start ignored), and locked at t = 0.5 by an input event (held from
    the event on)."""
    cs = build_c_fmu("Inertia", c_dir, ("cs",))
    me = build_c_fmu("Inertia", c_dir, ("me",))
    h = 1e-3

    def cs_lock() -> dict[str, list[float]]:
        c = CInstance(cs)
        c.initialize(w_start=3.0)
        c.set(tau=1.0)
        out: dict[str, list[float]] = {"phi": [], "w": [], "a": [], "held": []}
        for k in range(300):
            c.set(locked=100 <= k < 200)
            c.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            for n in out:
                out[n].append(c.get(n))
        c.close()
        return out

    out = isolated(cs_lock)
    phi, w = np.array(out["phi"]), np.array(out["w"])
    assert np.all(w[100:200] == 0.0) and np.all(phi[100:200] == phi[99])
    assert np.all(np.array(out["a"][100:200]) == 0.0)
    assert out["held"] == [int(100 <= k < 200) for k in range(300)]
    t = h * np.arange(1, 101)
    assert np.max(np.abs(phi[200:] - (phi[99] + 0.5 * t**2))) <= 1e-15 * 10
    assert np.max(np.abs(w[200:] - t)) <= 1e-15

    r = isolated(me_run, me, 1.0, {"w_start": 3.0, "tau": 1.0, "locked": True},
                 output=["phi", "w", "held"])
    assert np.all(r["phi"] == 0.0) and np.all(r["w"] == 0.0) and np.all(r["held"])
    signal = np.array([(0.0, False), (0.5, True)], dtype=[("time", float), ("locked", bool)])
    r = isolated(me_run, me, 1.0, {"w_start": 3.0}, input=signal, output=["phi", "w", "held"])
    event = np.nonzero(r["time"] == 0.5)[0]
    assert list(r["w"][event]) == [3.0, 0.0]  # recorded before and after the input event
    assert list(r["held"]) == [k >= event[1] for k in range(len(r))]
    before, after = slice(0, event[0]), slice(event[1], None)
    assert np.max(np.abs(r["w"][before] - 3.0)) <= 1e-8
    assert np.all(r["w"][after] == 0.0)
    assert np.max(np.abs(r["phi"][after] - 1.5)) <= 1e-8 * 2


def test_revolutions_counts_whole_turns_both_ways(c_dir):
    """revolutions = floor(phi / 2 pi) after every step, forwards and backwards through 0."""
    path = build_c_fmu("Inertia", c_dir, ("cs",))
    out = isolated(cs_run, path, ("phi", "revolutions"), {"w_start": 20.0}, {"tau": -4.0},
                   [1e-2] * 2000)
    revs = out["revolutions"]
    assert all(isinstance(n, int) for n in revs)
    assert revs == [math.floor(p / (2 * math.pi)) for p in out["phi"]]
    assert max(revs) == math.floor(20.0**2 / 8.0 / (2 * math.pi))  # at phi = 50 rad
    assert min(revs) == math.floor(-400.0 / (2 * math.pi))  # phi(20 s) = 400 - 800 rad


def test_integer_and_boolean_variables_keep_their_types(c_dir):
    """mode (Integer parameter), revolutions (Integer output), locked (Boolean input), held
    (Boolean output) are read and written with fmi2Get/SetInteger and fmi2Get/SetBoolean;
    an Integer outside its range, an output, a String and a value reference of no variable
    of the type are refused."""
    path = build_c_fmu("Inertia", c_dir, ("cs",))

    def check() -> list[str]:
        c = CInstance(path)
        c.fmu.setupExperiment(startTime=0.0)
        c.fmu.enterInitializationMode()
        c.set(mode=1, phi_start=-0.1)
        assert c.get("mode") == 1 and isinstance(c.get("mode"), int)
        assert c.get("revolutions") == -1  # calculated in initialization mode
        messages = [c.refused(c.set, mode=2)]
        c.fmu.exitInitializationMode()
        c.initialized = True
        c.set(locked=True)
        assert c.get("locked") == 1  # fmi2True (fmpy returns the fmi2Boolean int)
        assert c.get("held") == 0  # CS: the lock takes effect with the next step
        c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
        assert c.get("held") == 1
        messages.append(c.refused(c.fmu.setInteger, [c.var["revolutions"].valueReference], [3]))
        messages.append(c.refused(c.fmu.getInteger, [7]))
        messages.append(c.refused(c.fmu.getString, [0]))
        messages.append(c.refused(c.set, mode=0))  # fixed after initialization
        c.close()
        return messages

    m = isolated(check)
    assert "'mode' = 2 is outside its range [0, 1]" in m[0]
    assert "'revolutions' is an output" in m[1]
    assert "value reference 7" in m[2] and "no String" in m[3] and "fixed" in m[4]


def test_fmu_state_round_trip(c_dir):
    """CS: state saved at step 50 (inputs changing), restored after step 100 and after a
    serialize/deserialize: the continuation is bitwise the same. ME: restoring the state
    restores the continuous states, the count and the time."""
    cs = build_c_fmu("Inertia", c_dir, ("cs",))
    me = build_c_fmu("Inertia", c_dir, ("me",))
    h = 1e-3

    def cs_round_trip() -> list[list[bytes]]:
        c = CInstance(cs)
        c.initialize(J=0.2)

        def go(k0: int, k1: int) -> list[bytes]:
            out = []
            for k in range(k0, k1):
                c.set(tau=math.sin(0.1 * k), tau_load=-0.2, locked=k % 37 == 0)
                c.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
                out += bits([c.get("phi"), c.get("w"), c.get("revolutions")])
            return out

        go(0, 50)
        state = c.fmu.getFMUstate()
        first = go(50, 100)
        c.fmu.setFMUstate(state)
        second = go(50, 100)
        restored = c.fmu.deSerializeFMUstate(c.fmu.serializeFMUstate(state))
        c.fmu.setFMUstate(restored)
        third = go(50, 100)
        c.fmu.freeFMUstate(state)
        c.fmu.freeFMUstate(restored)
        c.close()
        return [first, second, third]

    first, second, third = isolated(cs_round_trip)
    assert first == second == third

    def me_round_trip() -> tuple[list[float], list[float]]:
        c = CInstance(me, "me")
        c.initialize(w_start=7.0)
        c.fmu.newDiscreteStates()
        c.fmu.enterContinuousTimeMode()
        state = c.fmu.getFMUstate()
        before = [*c.states(), c.get("revolutions")]
        c.fmu.setTime(1.0)
        x = np.array([10.0, 2.0])
        c.fmu.setContinuousStates(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), 2)
        c.fmu.enterEventMode()
        c.fmu.newDiscreteStates()
        moved = [*c.states(), c.get("revolutions")]
        c.fmu.setFMUstate(state)
        after = [*c.states(), c.get("revolutions")]
        c.fmu.freeFMUstate(state)
        c.close()
        assert moved == [10.0, 2.0, 1]
        return before, after

    before, after = isolated(me_round_trip)
    assert before == after == [0.0, 7.0, 0]


# --- EndStop: state and time events ----------------------------------------------------------
END = {"m": 2.0, "s_max": 0.1, "e": 0.5, "F_step": 4.0, "t_step": 0.5037, "v_min": 1e-3}


def end_stop_analytic() -> tuple[np.ndarray, np.ndarray]:
    """Impact times and the speeds before them: from rest at 0, a = F_step / m from t_step;
    each rebound leaves at e times the impact speed and returns after 2 e v / a."""
    a = END["F_step"] / END["m"]
    v = math.sqrt(2 * a * END["s_max"])
    times, speeds = [END["t_step"] + v / a], [v]
    while END["e"] * speeds[-1] > END["v_min"]:
        speeds.append(END["e"] * speeds[-1])
        times.append(times[-1] + 2 * speeds[-1] / a)
    return np.array(times), np.array(speeds)


def test_end_stop_impacts_are_located_and_the_state_after_them_is_right(c_dir):
    """Each impact is located where the indicator s_max - s is zero within 2e-9 m (CVode,
    rtol = atol = 1e-10; measured at most 9.1e-10 m): the time error times the impact speed
    v_k is below 2e-9 m (the first impact, at 0.63 m/s: measured 1.2e-10 s; the tenth, at
    1.2e-3 m/s: 6.5e-7 s, the location is ill-conditioned as the speed falls).
    Just after each, s = s_max and v = -e v_k within 1e-6 m/s; the last one leaves the mass
    resting at the stop (contact, v = 0, a = 0)."""
    path = build_c_fmu("EndStop", c_dir)
    r = isolated(me_run, path, 2.0, END, output=["s", "v", "a", "impacts", "contact"],
                 output_interval=0.01)
    times, speeds = end_stop_analytic()
    at = np.nonzero(np.diff(r["impacts"]))[0] + 1  # first row after each impact
    assert len(at) == len(times) == r["impacts"][-1]
    assert np.max(np.abs(r["time"][at] - times) * speeds) <= 2e-9
    assert abs(r["time"][at[0]] - times[0]) <= 1e-9
    assert np.all(r["time"][at - 1] == r["time"][at])  # recorded before and after the event
    assert np.all(r["s"][at] == END["s_max"])
    assert np.max(np.abs(r["v"][at[:-1]] + END["e"] * speeds[:-1])) <= 1e-6
    assert np.max(np.abs(r["v"][at - 1] - speeds)) <= 1e-6
    last = at[-1]
    assert r["contact"][last] and not r["contact"][last - 1]
    assert np.all(r["v"][last:] == 0.0) and np.all(r["s"][last:] == END["s_max"])
    assert np.all(r["a"][last:] == 0.0)


def test_force_step_is_a_time_event_at_its_declared_instant(c_dir):
    """The solver is stopped at t_step (off the output grid) by nextEventTime: a row at
    exactly t_step with a = 0 before and F_step / m after; before it the mass is at rest,
    after it s = a (t - t_step)^2 / 2 within the solver tolerance."""
    path = build_c_fmu("EndStop", c_dir)
    r = isolated(me_run, path, 0.7, END, output=["s", "a"], output_interval=0.01)
    rows = np.nonzero(r["time"] == END["t_step"])[0]
    assert len(rows) == 2
    assert r["a"][rows[0]] == 0.0 and r["a"][rows[1]] == END["F_step"] / END["m"]
    before, after = r["time"] < END["t_step"], r["time"] > END["t_step"]
    assert np.all(r["s"][before] == 0.0) and np.all(r["a"][before] == 0.0)
    a = END["F_step"] / END["m"]
    s_exact = 0.5 * a * (r["time"][after] - END["t_step"]) ** 2
    assert np.max(np.abs(r["s"][after] - s_exact)) <= 1e-8
