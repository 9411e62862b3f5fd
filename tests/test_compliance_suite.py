"""Compliance suite: every FMU in ``components.catalog.CATALOG``, generic cases only.

Nothing here is written for one FMU: inputs, parameters, bounds, dependencies and the maximum
step come from the kernel declarations and the model description, so an FMU added to the
catalog is covered as soon as it is built. Each case runs in a forked child
(``conftest.isolated``); a crash fails the case.

Cases: declared dependencies cover the observed ones (inputs perturbed after setReal, before
doStep, at several operating points and after some steps); two instances in one process;
reset; get/set/serialize state; variable steps; a step of 0; a step above the kernel's
max_step; each parameter at its declared bounds (accepted, or refused with an error log: the
FMU may refuse a combination that makes its physics non-finite, but never output a non-finite
value) and beyond them (refused with an error log naming it); NaN and inf inputs (refused
with an error log naming the input); doStep before initialization. In every case: no Fatal,
no OK step with a non-finite output, and a refused step changes no output.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
from conftest import DISCARD, FATAL, OK, bits, isolated
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from components.catalog import CATALOG, kernel_of
from cosim.execution import capturing_callbacks

MODELS = sorted(s.model_name for s in CATALOG)
KERNELS = {s.model_name: kernel_of(s) for s in CATALOG}
N_STEPS = 12

# Typical magnitude of an input by unit (for generic operating points).
SCALE = {"m": 1e-3, "rad": 1e-2, "m/s": 1e-2, "rad/s": 1e-1, "N": 0.1, "N.m": 0.1, "A": 0.1,
         "V": 1.0}
PATTERN = (0.7, -0.4, 1.1, -0.9, 0.3, -1.3, 0.55, -0.25)


def _error_status(logs: list[tuple[int, str]]) -> list[str]:
    return [m for s, m in logs if s >= 3]


class Fmu:
    """One instance with typed set/get (Real, Integer, Boolean) and its log captured."""

    def __init__(self, path: str, name: str = "inst") -> None:
        from fmpy import extract, read_model_description

        self.md = read_model_description(path)
        self.unzip = extract(path)
        self.var = {v.name: v for v in self.md.modelVariables}
        self.inputs = [v.name for v in self.md.modelVariables if v.causality == "input"]
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.params = [v for v in self.md.modelVariables if v.causality == "parameter"]
        self.logs: list[tuple[int, str]] = []
        self._cb = capturing_callbacks(self.logs)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(callbacks=self._cb, loggingOn=True)
        self.statuses: list[int] = []

    def _call(self, fn: Any, *args: Any) -> int:
        try:
            r = fn(*args)
            status = 0 if not isinstance(r, int) else r
        except FMICallException as exc:
            status = exc.status
        self.statuses.append(status)
        return status

    def set(self, name: str, value: Any) -> int:
        v = self.var[name]
        vr = [v.valueReference]
        if v.type == "Real":
            return self._call(self.fmu.setReal, vr, [float(value)])
        if v.type == "Integer":
            return self._call(self.fmu.setInteger, vr, [int(value)])
        return self._call(self.fmu.setBoolean, vr, [bool(value)])

    def set_inputs(self, values: dict[str, float]) -> None:
        for k, x in values.items():
            self.set(k, x)

    def outs(self) -> list[float]:
        return list(self.fmu.getReal([self.var[n].valueReference for n in self.outputs]))

    def init(self, params: dict[str, Any] | None = None) -> int:
        self._call(self.fmu.setupExperiment, None, 0.0)
        self._call(self.fmu.enterInitializationMode)
        for k, x in (params or {}).items():
            self.set(k, x)
        return self._call(self.fmu.exitInitializationMode)

    def step(self, t: float, h: float) -> int:
        return self._call(self.fmu.doStep, t, h)

    def errors(self) -> list[str]:
        return _error_status(self.logs)

    def free(self) -> None:
        # fmi2FreeInstance only: a pythonfmu library must not be unloaded and reloaded
        self.fmu.fmi2FreeInstance(self.fmu.component)


def _path(fmu_dir, model: str) -> str:
    return str(fmu_dir / f"{model}.fmu")


def scale_of(fmu: Fmu, name: str) -> float:
    return SCALE.get(fmu.var[name].unit or "", 0.1)


def profile(fmu: Fmu, k: int, alt: bool = False) -> dict[str, float]:
    """Deterministic inputs at step ``k``: oscillations at each input's typical scale."""
    out = {}
    for j, n in enumerate(fmu.inputs):
        w = 0.31 + 0.17 * j + (0.2 if alt else 0.0)
        a = scale_of(fmu, n) * (PATTERN[j % len(PATTERN)] + (0.5 if alt else 0.0))
        out[n] = a * math.sin(w * k + 0.3 * j) + 0.2 * a
    return out


def default_step(model: str) -> float:
    k = KERNELS[model]
    return min(k.default_step, k.max_step)


def run(fmu: Fmu, model: str, k0: int, k1: int, alt: bool = False,
        hs: list[float] | None = None) -> list[list[float]]:
    """Steps k0..k1-1 with the profile; every step must succeed with finite outputs."""
    h0 = default_step(model)
    rows, t = [], k0 * h0
    for k in range(k0, k1):
        fmu.set_inputs(profile(fmu, k, alt))
        h = hs[k % len(hs)] if hs else h0
        if not hs:
            t = k * h0  # the same time points however the steps are grouped
        status = fmu.step(t, h)
        assert status == OK, f"{model}: doStep at t={t!r} h={h!r}: {status}, {fmu.errors()}"
        y = fmu.outs()
        assert all(math.isfinite(v) for v in y), f"{model}: non-finite output {y} at OK step"
        rows.append(y)
        t += h
    return rows


def flat(rows: list[list[float]]) -> list[bytes]:
    return bits(v for r in rows for v in r)


def no_fatal(fmu: Fmu) -> None:
    assert FATAL not in fmu.statuses, f"fmi2Fatal in {fmu.statuses}: {fmu.errors()}"
    assert not [m for s, m in fmu.logs if s >= FATAL]


# --- declared dependencies ---------------------------------------------------------------
def operating_points(fmu: Fmu) -> list[dict[str, float]]:
    pts = []
    for level in (0.0, 1e-3, 1.0, 30.0):
        pts.append({n: level * scale_of(fmu, n) * PATTERN[(j + 1) % len(PATTERN)]
                    for j, n in enumerate(fmu.inputs)})
    return pts


def _observed_dependencies(fmu_dir, model):
    fmu = Fmu(_path(fmu_dir, model))
    assert fmu.init() == OK, fmu.errors()
    seen: dict[str, set[str]] = {o: set() for o in fmu.outputs}

    def probe() -> None:
        for base in operating_points(fmu):
            fmu.set_inputs(base)
            y0 = fmu.outs()
            for n in fmu.inputs:
                d = 1e-3 * max(abs(base[n]), scale_of(fmu, n))
                for x in (base[n] + d, base[n] - d):
                    fmu.set(n, x)
                    y = fmu.outs()
                    for o, a, b in zip(fmu.outputs, y0, y):
                        if bits([a]) != bits([b]):
                            seen[o].add(n)
                fmu.set(n, base[n])
                assert bits(fmu.outs()) == bits(y0), f"{model}: outputs not restored"

    probe()  # at the initial state
    run(fmu, model, 0, 5)
    probe()  # after some steps (a state may open a dependency)
    errors = fmu.errors()
    no_fatal(fmu)
    fmu.free()
    return {o: sorted(s) for o, s in seen.items()}, errors


@pytest.mark.parametrize("model", MODELS)
def test_observed_dependencies_are_declared(model, fmu_dir):
    observed, errors = isolated(_observed_dependencies, fmu_dir, model)
    assert errors == []
    declared = KERNELS[model].dependencies()
    for out, inputs in observed.items():
        undeclared = set(inputs) - set(declared[out])
        assert not undeclared, (f"{model}.{out} moves with {sorted(undeclared)} within a "
                                f"communication point but declares {declared[out]}")


# --- two instances, reset, state -----------------------------------------------------------
def _alone(fmu_dir, model, alt):
    fmu = Fmu(_path(fmu_dir, model))
    assert fmu.init() == OK
    rows = run(fmu, model, 0, N_STEPS, alt)
    fmu.free()
    return rows


def _two(fmu_dir, model):
    a = Fmu(_path(fmu_dir, model), "a")
    b = Fmu(_path(fmu_dir, model), "b")
    assert a.init() == OK and b.init() == OK
    ra, rb = [], []
    for k in range(N_STEPS):
        ra += run(a, model, k, k + 1)
        rb += run(b, model, k, k + 1, alt=True)
    no_fatal(a)
    no_fatal(b)
    a.free()
    b.free()
    return ra, rb


@pytest.mark.parametrize("model", MODELS)
def test_two_instances_in_one_process_are_independent(model, fmu_dir):
    alone_a = isolated(_alone, fmu_dir, model, False)
    alone_b = isolated(_alone, fmu_dir, model, True)
    ra, rb = isolated(_two, fmu_dir, model)
    assert flat(ra) == flat(alone_a)
    assert flat(rb) == flat(alone_b)


def _reset(fmu_dir, model):
    fmu = Fmu(_path(fmu_dir, model))
    assert fmu.init() == OK
    run(fmu, model, 0, N_STEPS + 3, alt=True)
    assert fmu._call(fmu.fmu.reset) == OK
    assert fmu.init() == OK
    rows = run(fmu, model, 0, N_STEPS)
    no_fatal(fmu)
    errors = fmu.errors()
    fmu.free()
    return rows, errors


@pytest.mark.parametrize("model", MODELS)
def test_reset_equals_fresh_instance(model, fmu_dir):
    rows, errors = isolated(_reset, fmu_dir, model)
    assert errors == []
    assert flat(rows) == flat(isolated(_alone, fmu_dir, model, False))


def _state(fmu_dir, model):
    fmu = Fmu(_path(fmu_dir, model))
    assert fmu.init() == OK
    n1 = N_STEPS // 2
    run(fmu, model, 0, n1)
    s = fmu.fmu.getFMUstate()
    blob = bytes(fmu.fmu.serializeFMUstate(s))
    first = run(fmu, model, n1, N_STEPS)
    fmu.fmu.setFMUstate(s)
    second = run(fmu, model, n1, N_STEPS)
    s2 = fmu.fmu.deSerializeFMUstate(blob)
    fmu.fmu.setFMUstate(s2)
    third = run(fmu, model, n1, N_STEPS)
    fmu.fmu.freeFMUstate(s)
    fmu.fmu.freeFMUstate(s2)
    no_fatal(fmu)
    errors = fmu.errors()
    fmu.free()
    return first, second, third, errors


@pytest.mark.parametrize("model", MODELS)
def test_get_set_serialize_state_round_trip(model, fmu_dir):
    first, second, third, errors = isolated(_state, fmu_dir, model)
    assert errors == []
    assert flat(second) == flat(first)
    assert flat(third) == flat(first)


# --- steps -------------------------------------------------------------------------------------
def _variable_steps(fmu_dir, model):
    fmu = Fmu(_path(fmu_dir, model))
    assert fmu.init() == OK
    h = default_step(model)
    hmax = KERNELS[model].max_step
    hs = [min(x, hmax) for x in (h, 0.5 * h, 2.0 * h, 0.3 * h, 1.7 * h)]
    rows = run(fmu, model, 0, N_STEPS, hs=hs)
    no_fatal(fmu)
    fmu.free()
    return rows


@pytest.mark.parametrize("model", MODELS)
def test_variable_steps(model, fmu_dir):
    rows = isolated(_variable_steps, fmu_dir, model)
    assert len(rows) == N_STEPS


def _zero_step(fmu_dir, model):
    fmu = Fmu(_path(fmu_dir, model))
    assert fmu.init() == OK
    run(fmu, model, 0, 4)
    t = 4 * default_step(model)
    before = fmu.outs()
    status = fmu.step(t, 0.0)
    after = fmu.outs()
    again = fmu.step(t, default_step(model))
    no_fatal(fmu)
    errors = fmu.errors()
    fmu.free()
    return before, status, after, again, errors


@pytest.mark.parametrize("model", MODELS)
def test_step_of_zero_is_accepted_and_changes_nothing(model, fmu_dir):
    before, status, after, again, errors = isolated(_zero_step, fmu_dir, model)
    assert status == OK, errors
    assert bits(after) == bits(before)
    assert again == OK and errors == []


def _too_long(fmu_dir, model):
    fmu = Fmu(_path(fmu_dir, model))
    assert fmu.init() == OK
    run(fmu, model, 0, 3)
    t = 3 * default_step(model)
    before = fmu.outs()
    hmax = KERNELS[model].max_step
    bad = fmu.step(t, math.nextafter(hmax, math.inf))
    after = fmu.outs()
    retry = fmu.step(t, default_step(model))
    no_fatal(fmu)
    errors = fmu.errors()
    fmu.free()
    return before, bad, after, retry, errors


@pytest.mark.parametrize("model", MODELS)
def test_step_above_max_step_is_discarded_with_log(model, fmu_dir):
    before, bad, after, retry, errors = isolated(_too_long, fmu_dir, model)
    assert bad == DISCARD
    assert len(errors) == 1 and "declared maximum" in errors[0], errors
    assert bits(after) == bits(before), "a refused step changed an output"
    assert retry == OK


def _before_init(fmu_dir, model):
    fmu = Fmu(_path(fmu_dir, model))
    status = fmu.step(0.0, default_step(model))
    no_fatal(fmu)
    errors = fmu.errors()
    fmu.free()
    return status, errors


@pytest.mark.parametrize("model", MODELS)
def test_do_step_before_initialization_is_refused(model, fmu_dir):
    status, errors = isolated(_before_init, fmu_dir, model)
    assert status == DISCARD
    assert errors and "before initialization" in errors[0]


# --- parameters at and beyond their bounds -------------------------------------------------
def bound_cases(model: str) -> list[tuple[str, float, str]]:
    """(parameter, value, "at" | "beyond" | "nan") for every declared bound."""
    cases = []
    for q in KERNELS[model].parameters:
        for b, out in ((q.min, -math.inf), (q.max, math.inf)):
            if not math.isfinite(b):
                continue
            cases.append((q.name, b, "at"))
            if q.kind == "boolean":
                continue
            beyond = math.nextafter(b, out) if q.kind == "real" else b + (1 if out > 0 else -1)
            cases.append((q.name, beyond, "beyond"))
        if q.kind == "real":
            cases.append((q.name, math.nan, "nan"))
            cases.append((q.name, math.inf, "nan"))
    return cases


def _bounds(fmu_dir, model):
    """Run every bound case on one instance (fmi2Reset between cases)."""
    fmu = Fmu(_path(fmu_dir, model))
    outcomes = []
    for name, value, kind in bound_cases(model):
        fmu._call(fmu.fmu.reset)
        fmu.logs.clear()
        init = fmu.init({name: value})
        statuses, finite, unchanged = [], True, True
        y_prev = fmu.outs()
        for k in range(3):
            fmu.set_inputs(profile(fmu, k))
            y_set = fmu.outs()
            s = fmu.step(k * default_step(model), default_step(model))
            statuses.append(s)
            y = fmu.outs()
            if s == OK:
                finite &= all(math.isfinite(v) for v in y)
            else:
                unchanged &= bits(y) == bits(y_set)
                break
            y_prev = y
        del y_prev
        outcomes.append({"name": name, "value": value, "kind": kind, "init": init,
                         "statuses": statuses, "finite": finite, "unchanged": unchanged,
                         "errors": fmu.errors()})
    no_fatal(fmu)
    fmu.free()
    return outcomes


def summarize(model: str, outcomes: list[dict]) -> list[str]:
    """One line per refused case (for the report)."""
    lines = []
    for o in outcomes:
        refused = any(s != OK for s in o["statuses"]) or o["init"] != OK
        if refused:
            first = o["errors"][0] if o["errors"] else "(no error log)"
            lines.append(f"{model}: {o['name']}={o['value']!r} [{o['kind']}] -> "
                         f"status {o['statuses']}: {first}")
    return lines


@pytest.mark.parametrize("model", MODELS)
def test_parameters_at_and_beyond_bounds(model, fmu_dir):
    if not bound_cases(model):
        pytest.skip(f"{model} declares no parameter bounds")
    outcomes = isolated(_bounds, fmu_dir, model)
    for o in outcomes:
        where = f"{model}.{o['name']} = {o['value']!r} ({o['kind']})"
        refused = any(s != OK for s in o["statuses"])
        assert o["finite"], f"{where}: OK step with a non-finite output"
        if o["kind"] == "at":
            # accepted, or refused (physics non-finite at an extreme) with an error log
            if refused:
                assert o["statuses"][-1] == DISCARD, where
                assert o["errors"], f"{where}: refused without an error log"
                assert o["unchanged"], f"{where}: refused step changed an output"
            else:
                assert o["errors"] == [], f"{where}: {o['errors']}"
        else:
            assert refused and o["statuses"][0] == DISCARD, f"{where}: not refused"
            assert o["errors"], f"{where}: refused without an error log"
            assert repr(o["name"]) in o["errors"][0], f"{where}: log {o['errors'][0]!r}"
            assert o["unchanged"]


# --- non-finite inputs -----------------------------------------------------------------------
def _bad_inputs(fmu_dir, model):
    fmu = Fmu(_path(fmu_dir, model))
    outcomes = []
    for n in fmu.inputs:
        for value in (math.nan, math.inf, -math.inf):
            fmu._call(fmu.fmu.reset)
            fmu.logs.clear()
            assert fmu.init() == OK
            run(fmu, model, 0, 2)
            before = fmu.outs()
            fmu.set(n, value)
            after_set = fmu.outs()
            s = fmu.step(2 * default_step(model), default_step(model))
            outcomes.append({"input": n, "value": value, "status": s,
                             "unchanged": bits(fmu.outs()) == bits(before) == bits(after_set),
                             "errors": fmu.errors()})
    no_fatal(fmu)
    fmu.free()
    return outcomes


@pytest.mark.parametrize("model", MODELS)
def test_non_finite_inputs_are_refused_naming_the_input(model, fmu_dir):
    if not KERNELS[model].inputs:
        pytest.skip(f"{model} has no inputs")
    for o in isolated(_bad_inputs, fmu_dir, model):
        where = f"{model}.{o['input']} = {o['value']!r}"
        assert o["status"] == DISCARD, where
        assert o["errors"] and repr(o["input"]) in o["errors"][0], where
        assert o["unchanged"], f"{where}: outputs changed"
