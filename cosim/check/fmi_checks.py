"""The FMI-level checks: what any FMI 2.0 FMU must do to take a component's place
(``docs/contracts.md``, "What any foreign FMU must offer").

Each function runs in a child process (``cosim.check.isolation``) and returns a ``Verdict``
or raises ``Failed``. Nothing is written for one FMU: inputs, parameters, bounds, the
dependencies and the largest step come from the model description and the annotation.
Every case checks on the way that no call returns fmi2Fatal, that no OK step leaves a
non-finite output, and that a refused step changes no output.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Iterable
from functools import partial
from typing import Any, TypeVar

from ..engine.units import UnknownUnit, resolve_unit
from .fmu import (
    DISCARD,
    ERROR,
    OK,
    PATTERN,
    WARNING,
    CSInstance,
    FmuInfo,
    MEInstance,
    finite,
    new_instance,
    status_name,
)
from .isolation import in_child
from .results import Failed, Verdict, passed

N_STEPS = 12
T = TypeVar("T")


def bits(values: Iterable[Any]) -> list[bytes]:
    """Values for a bitwise comparison (doubles by their bit pattern: NaN and -0.0 too)."""
    return [struct.pack("<d", v) if isinstance(v, float) else repr(v).encode()
            for v in values]


def real_inputs(info: FmuInfo) -> list[str]:
    return [v.name for v in info.inputs if v.type == "Real"]


def profile(info: FmuInfo, k: int, alt: bool = False) -> dict[str, float]:
    """Deterministic Real inputs at step ``k``: oscillations at each input's scale, within
    its min/max (other inputs stay at their start values)."""
    out = {}
    for j, n in enumerate(real_inputs(info)):
        w = 0.31 + 0.17 * j + (0.2 if alt else 0.0)
        a = info.scale(n) * (PATTERN[j % len(PATTERN)] + (0.5 if alt else 0.0))
        out[n] = info.legal(info.variables[n], a * math.sin(w * k + 0.3 * j) + 0.2 * a)
    return out


def no_fatal(inst: CSInstance | MEInstance, where: str = "") -> None:
    if inst.fatal:
        raise Failed(f"fmi2Fatal{' ' + where if where else ''}",
                     [f"statuses {[status_name(s) for s in inst.statuses[-5:]]}"]
                     + inst.errors()[:5])


def run(inst: CSInstance, k0: int, k1: int, alt: bool = False,
        hs: list[float] | None = None) -> list[list[Any]]:
    """Steps k0..k1-1 with the profile; each must be OK with finite outputs, else Failed."""
    info = inst.info
    h0 = info.default_step
    rows, t = [], k0 * h0
    for k in range(k0, k1):
        status = inst.set_all(profile(info, k, alt))
        if status > OK:
            raise Failed(f"fmi2SetReal of the inputs at step {k} returned "
                         f"{status_name(status)}", inst.errors()[:5])
        h = hs[k % len(hs)] if hs else h0
        if not hs:
            t = k * h0  # the same time points however the steps are grouped
        status = inst.step(t, h)
        if status != OK:
            raise Failed(f"fmi2DoStep(t={t!r}, h={h!r}) returned {status_name(status)} on "
                         f"ordinary inputs", inst.errors()[:5])
        y = inst.outputs()
        if not finite(y):
            raise Failed(f"a non-finite output after an OK fmi2DoStep at t={t!r}: {y}")
        rows.append(y)
        t += h
    return rows


def flat(rows: list[list[Any]]) -> list[bytes]:
    return bits(v for r in rows for v in r)


def _first_difference(a: list[list[Any]], b: list[list[Any]], info: FmuInfo) -> str:
    names = [v.name for v in info.outputs]
    for k, (ra, rb) in enumerate(zip(a, b)):
        for n, x, y in zip(names, ra, rb):
            if bits([x]) != bits([y]):
                return f"first difference at step {k}: {n} = {x!r} against {y!r}"
    return f"{len(a)} against {len(b)} rows"


# --- fmpy's validation and the declarations ---------------------------------------------------
def validate(info: FmuInfo) -> Verdict:
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(info.path))
    if problems:
        raise Failed(f"fmpy validate: {len(problems)} problem(s): {problems[0]}", problems,
                     {"problems": problems})
    return passed("fmpy validate: no problem (schema, names, ModelStructure, start values, "
                  "causality/variability, units)")


def metadata(info: FmuInfo) -> Verdict:
    """Every variable has a description and every Real a unit this FMU or the parser knows
    (a recommended check: a warning for another tool's FMU, ``cosim.check.grades``)."""
    issues = []
    for v in info.md.modelVariables:
        if not (v.description or "").strip():
            issues.append(f"{v.name} ({v.causality}): no description")
        if v.type == "Real":
            if info.unit(v.name) == "":
                issues.append(f"{v.name} ({v.causality}): no unit")
            else:
                try:
                    resolve_unit(info.md, v)
                except UnknownUnit as exc:
                    issues.append(f"{v.name}: {exc}")
    n = len(info.md.modelVariables)
    if not issues:
        return passed(f"all {n} variables have a description, every Real a known unit")
    lacking = len({i.split(" ", 1)[0].rstrip(":") for i in issues})
    raise Failed(f"{lacking} of the {n} variables lack a description or a known unit",
                 issues, {"issues": issues})


# --- instantiate, initialize, step, terminate ------------------------------------------------
def lifecycle(info: FmuInfo) -> Verdict:
    if not info.cs:
        return _lifecycle_me(info)
    inst = CSInstance(info)
    status = inst.init()
    if status != OK:
        raise Failed(f"initialization returned {status_name(status)}", inst.errors())
    h = info.default_step
    for k in range(10):
        status = inst.step(k * h, h)
        if status != OK:
            raise Failed(f"fmi2DoStep at t={k * h!r} with the inputs at their start values "
                         f"returned {status_name(status)}", inst.errors())
        if not finite(inst.outputs()):
            raise Failed(f"non-finite outputs {inst.outputs()} at t={(k + 1) * h!r}")
    status = inst.call(inst.fmu.terminate)
    if status != OK:
        raise Failed(f"fmi2Terminate returned {status_name(status)}", inst.errors())
    inst.free()
    if inst.errors():
        raise Failed("error-status log on a plain run", inst.errors())
    return passed(f"fmi2Instantiate, SetupExperiment, Enter/ExitInitializationMode, 10 "
                  f"fmi2DoStep of {h!r} s, Terminate, FreeInstance: all fmi2OK, outputs "
                  f"finite")


def _lifecycle_me(info: FmuInfo) -> Verdict:
    inst = MEInstance(info)
    status = inst.init()
    if status == OK:
        status = inst.settle()
    if status != OK:
        raise Failed(f"initialization and the first event iteration returned "
                     f"{status_name(status)}", inst.errors())
    for t in (0.0, 1e-3, 1e-2):
        status = inst.call(inst.fmu.setTime, t)
        x, dx = inst.states(), inst.derivatives()
        if status != OK or not finite(x + dx + inst.outputs()):
            raise Failed(f"at t={t!r}: status {status_name(status)}, states {x}, "
                         f"derivatives {dx}", inst.errors())
    status = inst.call(inst.fmu.terminate)
    inst.free()
    if status != OK or inst.errors():
        raise Failed(f"fmi2Terminate returned {status_name(status)}", inst.errors())
    return passed("Model Exchange: fmi2Instantiate, initialization, event iteration, "
                  "continuous-time mode, states and derivatives finite, Terminate, "
                  "FreeInstance")


# --- direct dependencies ---------------------------------------------------------------------
def _operating_points(info: FmuInfo) -> list[dict[str, float]]:
    names = real_inputs(info)
    return [{n: info.legal(info.variables[n], level * info.scale(n)
                           * PATTERN[(j + 1) % len(PATTERN)])
             for j, n in enumerate(names)} for level in (0.0, 1e-3, 1.0, 30.0)]


def _perturbations(info: FmuInfo, name: str, base: Any) -> list[Any]:
    """Legal values near ``base``: within min/max, the other Boolean, the neighbouring
    Enumeration items."""
    v = info.variables[name]
    if v.type == "Boolean":
        return [not base]
    if v.type == "Real":
        d = 1e-3 * max(abs(base), info.scale(name))
        near: list[Any] = [base + d, base - d]
    elif v.type == "Enumeration":
        others = sorted((i for i in info.items(v) if i != base), key=lambda i: abs(i - base))
        near = others[:2]
    else:
        near = [base + 1, base - 1]
    out: list[Any] = []
    for x in (info.legal(v, x) for x in near):
        if x != base and x not in out:
            out.append(x)
    return out


def dependencies(info: FmuInfo) -> Verdict:
    """Perturb each input after fmi2Set*, before any step, at several operating points (and,
    for Co-Simulation, again after some steps); an output that moves declares the input."""
    inst = new_instance(info)
    status = inst.init()  # Model Exchange: then in event mode, where every input may be set
    if status != OK:
        raise Failed(f"initialization returned {status_name(status)}", inst.errors())
    outputs = [v.name for v in info.outputs]
    inputs = [v.name for v in info.inputs]
    seen: dict[str, set[str]] = {o: set() for o in outputs}
    problems: list[str] = []

    def probe(where: str) -> None:
        for point in _operating_points(info):
            base = {n: info.start(info.variables[n]) for n in inputs}
            base.update(point)
            if inst.set_all(base) != OK:
                raise Failed(f"setting the operating point {point} {where} was refused",
                             inst.errors())
            y0 = inst.outputs()
            for n in inputs:
                for x in _perturbations(info, n, base[n]):
                    if inst.set(n, x) != OK:
                        raise Failed(f"setting {n} = {x!r} {where} was refused", inst.errors())
                    for o, a, b in zip(outputs, y0, inst.outputs()):
                        if bits([a]) != bits([b]):
                            seen[o].add(n)
                inst.set(n, base[n])
                if bits(inst.outputs()) != bits(y0):
                    problems.append(f"{where}: the outputs did not come back when {n} was set "
                                    f"back to {base[n]!r}")

    probe("at the initial state")
    if isinstance(inst, CSInstance):
        run(inst, 0, 5)
        probe("after 5 steps")
    errors = inst.errors()
    no_fatal(inst)
    inst.free()
    declared = info.declared_dependencies()
    undeclared, unseen, rows = [], [], []
    for o in outputs:
        d = declared[o]
        d_set = set(inputs) if d is None else set(d)
        rows.append(f"{o}: declared {', '.join(sorted(d_set)) or '-'}"
                    f"{' (no dependencies attribute: all inputs)' if d is None else ''}; "
                    f"measured {', '.join(sorted(seen[o])) or '-'}")
        if seen[o] - d_set:
            undeclared.append(f"{o} moves with {', '.join(sorted(seen[o] - d_set))} within a "
                              f"communication point but does not declare it")
        if d is not None and d_set - seen[o]:
            unseen.append(f"{o} declares {', '.join(sorted(d_set - seen[o]))} but never moved "
                          f"with it here (over-declared: allowed, may make an algebraic loop)")
    data = {"measured": {o: sorted(s) for o, s in seen.items()},
            "declared": {o: (None if d is None else list(d)) for o, d in declared.items()},
            "errors": errors}
    if undeclared or problems or errors:
        raise Failed(undeclared[0] if undeclared else problems[0] if problems else
                     f"error-status log while probing: {errors[0]}",
                     undeclared + problems + errors[:5] + rows, data)
    return passed(f"{_count(len(outputs), 'output')} x {_count(len(inputs), 'input')}: every "
                  f"measured direct dependency is declared", rows, data, warnings=unseen)


def _count(n: int, what: str) -> str:
    return f"{n} {what}{'' if n == 1 else 's'}"


# --- state, reset, two instances -------------------------------------------------------------
def state(info: FmuInfo) -> Verdict:
    if not info.cs:
        return _state_me(info)
    inst = CSInstance(info)
    if inst.init() != OK:
        raise Failed("initialization refused", inst.errors())
    n1 = N_STEPS // 2
    run(inst, 0, n1)
    s = inst.fmu.getFMUstate()
    blob = bytes(inst.fmu.serializeFMUstate(s)) if info.can_serialize else None
    first = run(inst, n1, N_STEPS)
    inst.fmu.setFMUstate(s)
    second = run(inst, n1, N_STEPS)
    third = None
    if blob is not None:
        s2 = inst.fmu.deSerializeFMUstate(blob)
        inst.fmu.setFMUstate(s2)
        third = run(inst, n1, N_STEPS)
        inst.fmu.freeFMUstate(s2)
    inst.fmu.freeFMUstate(s)
    no_fatal(inst)
    errors = inst.errors()
    inst.free()
    if errors:
        raise Failed(f"error-status log around the state calls: {errors[0]}", errors)
    if flat(second) != flat(first):
        raise Failed("fmi2SetFMUstate does not restore: the steps after it differ from the "
                     "steps after fmi2GetFMUstate", [_first_difference(second, first, info)])
    if third is not None and flat(third) != flat(first):
        raise Failed("a serialized state does not restore: the steps after "
                     "fmi2DeSerializeFMUstate + fmi2SetFMUstate differ",
                     [_first_difference(third, first, info)])
    return passed(f"fmi2GetFMUstate/SetFMUstate"
                  f"{'/SerializeFMUstate/DeSerializeFMUstate' if blob is not None else ''}: "
                  f"{N_STEPS - n1} steps after the restore bitwise equal"
                  + ("" if blob is not None else " (canSerializeFMUstate is false: "
                                                 "serialization not checked)"),
                  data={"blob_bytes": len(blob) if blob is not None else None})


def _me_snapshot(inst: MEInstance) -> list[bytes]:
    return bits(inst.states() + inst.derivatives() + list(inst.outputs()))


def _me_move(inst: MEInstance, t: float, factor: float) -> None:
    inst.call(inst.fmu.setTime, t)
    inst.set_all(profile(inst.info, int(t * 100) + 1, alt=factor < 0))
    x = inst.states()
    if x:
        inst.set_states([xi + factor * (1.0 + abs(xi)) for xi in x])


def _state_me(info: FmuInfo) -> Verdict:
    inst = MEInstance(info)
    if inst.init() != OK or inst.settle() != OK:
        raise Failed("initialization refused", inst.errors())
    _me_move(inst, 0.1, 0.25)
    saved = _me_snapshot(inst)
    s = inst.fmu.getFMUstate()
    blob = bytes(inst.fmu.serializeFMUstate(s)) if info.can_serialize else None
    _me_move(inst, 0.2, -0.5)
    inst.fmu.setFMUstate(s)
    if _me_snapshot(inst) != saved:
        raise Failed("fmi2SetFMUstate does not restore states, derivatives and outputs")
    if blob is not None:
        _me_move(inst, 0.3, 0.75)
        s2 = inst.fmu.deSerializeFMUstate(blob)
        inst.fmu.setFMUstate(s2)
        if _me_snapshot(inst) != saved:
            raise Failed("a serialized state does not restore")
    no_fatal(inst)
    errors = inst.errors()
    inst.free()
    if errors:
        raise Failed(f"error-status log around the state calls: {errors[0]}", errors)
    return passed("Model Exchange: states, derivatives and outputs bitwise equal after "
                  "fmi2SetFMUstate" + (" and after a serialization round trip"
                                       if blob is not None else ""))


def _reset_me(info: FmuInfo) -> Verdict:
    fresh = MEInstance(info, "fresh")
    if fresh.init() != OK or fresh.settle() != OK:
        raise Failed("initialization refused", fresh.errors())
    expected = _me_snapshot(fresh)
    fresh.free()
    inst = MEInstance(info, "reset")
    inst.init()
    inst.settle()
    _me_move(inst, 0.2, 0.5)
    status = inst.call(inst.fmu.reset)
    if status != OK or inst.init() != OK or inst.settle() != OK:
        raise Failed(f"fmi2Reset and a new initialization were refused "
                     f"({status_name(status)})", inst.errors())
    got = _me_snapshot(inst)
    inst.free()
    if got != expected:
        raise Failed("after fmi2Reset the states, derivatives or outputs differ from a "
                     "fresh instance's")
    return passed("Model Exchange: after fmi2Reset equal to a fresh instance")


def reset(info: FmuInfo) -> Verdict:
    """One instance (an FMU may allow one per process): its first run, more steps on other
    inputs, fmi2Reset and a new initialization, then the first run again."""
    if not info.cs:
        return _reset_me(info)
    inst = CSInstance(info, "reset")
    if inst.init() != OK:
        raise Failed("initialization refused", inst.errors())
    expected = run(inst, 0, N_STEPS)
    run(inst, N_STEPS, 2 * N_STEPS + 3, alt=True)
    status = inst.call(inst.fmu.reset)
    if status != OK:
        raise Failed(f"fmi2Reset returned {status_name(status)}", inst.errors())
    if inst.init() != OK:
        raise Failed("initialization after fmi2Reset refused", inst.errors())
    rows = run(inst, 0, N_STEPS)
    no_fatal(inst)
    errors = inst.errors()
    inst.free()
    if errors:
        raise Failed(f"error-status log: {errors[0]}", errors)
    if flat(rows) != flat(expected):
        raise Failed("after fmi2Reset the run differs from the instance's first run",
                     [_first_difference(rows, expected, info)])
    return passed(f"{N_STEPS} steps, {N_STEPS + 3} more on other inputs, fmi2Reset and a new "
                  f"initialization: {N_STEPS} steps bitwise equal to the first run's")


def _two_instances_me(info: FmuInfo) -> Verdict:
    alone = []
    for k, name in enumerate(("a", "b")):
        i = MEInstance(info, name)
        i.init()
        i.settle()
        _me_move(i, 0.1 * (k + 1), 0.25 * (k + 1))
        alone.append(_me_snapshot(i))
        i.free()
    a, b = MEInstance(info, "a"), MEInstance(info, "b")
    for i in (a, b):
        i.init()
        i.settle()
    _me_move(a, 0.1, 0.25)
    _me_move(b, 0.2, 0.5)
    together = [_me_snapshot(a), _me_snapshot(b)]
    a.free()
    b.free()
    if together != alone:
        raise Failed("two instances in one process influence each other")
    return passed("Model Exchange: two instances set apart equal each alone")


def two_instances(info: FmuInfo) -> Verdict:
    if not info.cs:
        return _two_instances_me(info)
    rows_alone = []
    for alt in (False, True):
        i = CSInstance(info, "b" if alt else "a")
        if i.init() != OK:
            raise Failed("initialization refused", i.errors())
        rows_alone.append(run(i, 0, N_STEPS, alt))
        i.free()
    a, b = CSInstance(info, "a"), CSInstance(info, "b")
    if a.init() != OK or b.init() != OK:
        raise Failed("initialization of two instances refused", a.errors() + b.errors())
    ra: list[list[Any]] = []
    rb: list[list[Any]] = []
    for k in range(N_STEPS):
        ra += run(a, k, k + 1)
        rb += run(b, k, k + 1, alt=True)
    no_fatal(a)
    no_fatal(b)
    a.free()
    b.free()
    for name, got, want in (("a", ra, rows_alone[0]), ("b", rb, rows_alone[1])):
        if flat(got) != flat(want):
            raise Failed(f"instance {name} stepped beside another differs from it alone",
                         [_first_difference(got, want, info)])
    return passed(f"two instances stepped in turn ({N_STEPS} steps, different inputs) "
                  f"bitwise equal each run alone")


# --- steps -------------------------------------------------------------------------------------
def variable_steps(info: FmuInfo) -> Verdict:
    inst = CSInstance(info)
    inst.init()
    h = info.default_step
    hmax = info.max_step if info.max_step is not None else math.inf
    hs = [min(x, hmax) for x in (h, 0.5 * h, 2.0 * h, 0.3 * h, 1.7 * h)]
    rows = run(inst, 0, N_STEPS, hs=hs)
    no_fatal(inst)
    inst.free()
    return passed(f"{len(rows)} steps of {', '.join(f'{x:g}' for x in hs)} s in turn: all "
                  f"fmi2OK, outputs finite")


def zero_step(info: FmuInfo) -> Verdict:
    inst = CSInstance(info)
    inst.init()
    run(inst, 0, 4)
    h = info.default_step
    t = 4 * h
    before = inst.outputs()
    status = inst.step(t, 0.0)
    after = inst.outputs() if status < ERROR else before
    again = inst.step(t, h) if status <= WARNING else None
    no_fatal(inst, "on a step of 0")
    errors = inst.errors()
    inst.free()
    data = {"status": status, "again": again, "errors": errors}
    if bits(after) != bits(before):
        raise Failed("a step of 0 changed an output", [f"{before} -> {after}"], data)
    if status > WARNING:
        return passed(f"fmi2DoStep(t={t!r}, h=0) refused with {status_name(status)}, which "
                      f"FMI 2.0 4.2.2 allows (h must be > 0)"
                      + (f"; log {errors[0]!r}" if errors else ""), data=data)
    if again != OK or errors:
        raise Failed(f"a step of 0 accepted ({status_name(status)}), then the next step "
                     f"returned {status_name(again or 0)}", errors, data)
    return passed("fmi2DoStep with h = 0 accepted: no output changed, the next step fmi2OK",
                  data=data)


def max_step(info: FmuInfo) -> Verdict:
    hmax = info.max_step
    assert hmax is not None
    inst = CSInstance(info)
    inst.init()
    run(inst, 0, 3)
    t = 3 * info.default_step
    before = inst.outputs()
    h = math.nextafter(hmax, math.inf)
    bad = inst.step(t, h)
    after = inst.outputs()
    retry = inst.step(t, info.default_step) if bad == DISCARD else None
    no_fatal(inst, f"on a step of {h!r} s")
    errors = inst.errors()
    inst.free()
    data = {"declared": hmax, "status": bad, "retry": retry, "errors": errors}
    if bad not in (DISCARD, ERROR):
        raise Failed(f"a step of {h!r} s above the declared maximum {hmax!r} s returned "
                     f"{status_name(bad)}, not fmi2Discard", errors, data)
    if not errors:
        raise Failed(f"the step above the maximum was refused ({status_name(bad)}) without an "
                     f"error-status log", data=data)
    if bits(after) != bits(before):
        raise Failed("the refused step changed an output", [f"{before} -> {after}"], data)
    if bad == DISCARD and retry != OK:
        raise Failed(f"a shorter step after the refused one returned "
                     f"{status_name(retry or 0)}", errors, data)
    return passed(f"a step of {h!r} s (just above the declared {hmax!r} s): "
                  f"{status_name(bad)} with the log {errors[0]!r}, no output changed"
                  + (", a shorter retry fmi2OK" if bad == DISCARD else ""), data=data)


# --- bad input -------------------------------------------------------------------------------
def _names(name: str, message: str) -> bool:
    """The log names the variable (quoted, or as a whole word)."""
    import re

    return repr(name) in message or f'"{name}"' in message or re.search(
        rf"(?<![\w.]){re.escape(name)}(?![\w])", message) is not None


def non_finite_inputs(info: FmuInfo) -> Verdict:
    """NaN, +inf and -inf on each Real input: refused (at the set, or by the next step)
    with an error-status log naming the input, no output changed, never fmi2Fatal."""
    outcomes, bad = [], []
    for n in real_inputs(info):
        for value in (math.nan, math.inf, -math.inf):
            o = one_instance(info, partial(_non_finite_case, info, n, value))
            outcomes.append(o)
            errors = o["errors"]
            status, set_status = o["status"], o["set"]
            where = f"{n} = {value!r}"
            refused = set_status >= ERROR or status in (DISCARD, ERROR)
            if o["fatal"]:
                bad.append(f"{where}: fmi2Fatal")
            elif not refused:
                bad.append(f"{where}: not refused (set {status_name(set_status)}, step "
                           f"{status_name(status or 0)})")
            elif not errors or not any(_names(n, m) for m in errors):
                bad.append(f"{where}: refused without an error-status log naming {n!r}"
                           f"{': ' + errors[0] if errors else ''}")
            elif not o["unchanged"]:
                bad.append(f"{where}: the outputs changed")
    if bad:
        raise Failed(bad[0], bad, {"outcomes": outcomes})
    first = outcomes[0]["errors"][0]
    return passed(f"{len(outcomes)} cases (NaN, +inf, -inf on each Real input): refused with "
                  f"an error-status log naming the input, e.g. {first!r}",
                  data={"outcomes": outcomes})


def _non_finite_case(info: FmuInfo, n: str, value: float) -> dict[str, Any]:
    inst = CSInstance(info)
    inst.init()
    run(inst, 0, 2)
    before = inst.outputs()
    set_status = inst.set(n, value)
    after_set = inst.outputs() if set_status < ERROR else before
    status = (inst.step(2 * info.default_step, info.default_step)
              if set_status < ERROR else None)
    after = inst.outputs() if set_status < ERROR else before
    o = {"input": n, "value": value, "set": set_status, "status": status,
         "unchanged": bits(after) == bits(before) == bits(after_set),
         "errors": inst.errors(), "fatal": inst.fatal}
    inst.free()
    return o


def one_instance(info: FmuInfo, fn: Callable[[], T]) -> T:
    """``fn()`` (which makes one instance): in a process of its own for an FMU that declares
    canBeInstantiatedOnlyOncePerProcess, else here."""
    return in_child(fn) if info.once_per_process else fn()


def bound_cases(info: FmuInfo) -> list[tuple[str, Any, str]]:
    """(parameter, value, "at" | "beyond" | "nan") for every declared bound (booleans: both
    values, "at")."""
    cases: list[tuple[str, Any, str]] = []
    for v in info.parameters:
        if v.type == "Boolean":
            cases += [(v.name, False, "at"), (v.name, True, "at")]
            continue
        lo, hi = info.bounds(v)
        for b, out in ((lo, -math.inf), (hi, math.inf)):
            if not math.isfinite(b):
                continue
            cases.append((v.name, b if v.type == "Real" else int(b), "at"))
            beyond = (math.nextafter(b, out) if v.type == "Real"
                      else int(b) + (1 if out > 0 else -1))
            cases.append((v.name, beyond, "beyond"))
        if v.type == "Real":
            cases += [(v.name, math.nan, "nan"), (v.name, math.inf, "nan")]
    return cases


_KIND = {"at": "at a declared bound", "beyond": "just beyond a declared bound",
         "nan": "not finite"}


def _bound_case(info: FmuInfo, name: str, value: Any, kind: str) -> dict[str, Any]:
    h = info.default_step
    inst = CSInstance(info)
    init = inst.init({name: value})
    statuses: list[int] = []
    finite_ok, unchanged = True, True
    if init < ERROR:
        for k in range(3):
            inst.set_all(profile(info, k))
            y_set = inst.outputs()
            s = inst.step(k * h, h)
            statuses.append(s)
            y = inst.outputs()
            if s == OK:
                finite_ok &= finite(y)
            else:
                unchanged &= bits(y) == bits(y_set)
                break
    o = {"name": name, "value": value, "kind": kind, "init": init, "statuses": statuses,
         "finite": finite_ok, "unchanged": unchanged, "errors": inst.errors(),
         "fatal": inst.fatal}
    inst.free()
    return o


def parameter_bounds(info: FmuInfo) -> Verdict:
    """Each parameter at each declared bound: accepted, or refused with an error log (a
    combination may make the physics non-finite), never a non-finite output at an OK step.
    Just beyond a bound, NaN or inf: refused (at the set, at exitInitializationMode or by
    the first step) with an error-status log naming the parameter, no output changed."""
    outcomes, bad = [], []
    for name, value, kind in bound_cases(info):
        o = one_instance(info, partial(_bound_case, info, name, value, kind))
        outcomes.append(o)
        errors, statuses = o["errors"], o["statuses"]
        finite_ok, unchanged = o["finite"], o["unchanged"]
        refused = o["init"] >= ERROR or any(s != OK for s in statuses)
        where = f"{name} = {value!r} ({_KIND[kind]})"
        if o["fatal"]:
            bad.append(f"{where}: fmi2Fatal")
        elif not finite_ok:
            bad.append(f"{where}: an OK step with a non-finite output")
        elif kind == "at":
            if refused and not errors:
                bad.append(f"{where}: refused without an error-status log")
            elif refused and not unchanged:
                bad.append(f"{where}: the refused step changed an output")
            elif refused and statuses and statuses[-1] not in (DISCARD, ERROR):
                bad.append(f"{where}: step status {status_name(statuses[-1])}")
            elif not refused and errors:
                bad.append(f"{where}: accepted, but logged {errors[0]!r}")
        else:
            if not refused:
                bad.append(f"{where}: accepted, not refused")
            elif not errors or not _names(name, errors[0]):
                bad.append(f"{where}: refused without an error-status log naming it"
                           f"{': ' + errors[0] if errors else ''}")
            elif not unchanged:
                bad.append(f"{where}: the refused step changed an output")
    if bad:
        raise Failed(bad[0], bad, {"outcomes": outcomes})
    n_refused = sum(1 for o in outcomes if o["init"] >= ERROR
                    or any(s != OK for s in o["statuses"]))
    return passed(f"{len(outcomes)} cases over {len(info.parameters)} parameters: every value "
                  f"beyond a bound, NaN or inf refused naming the parameter; {n_refused} "
                  f"refused in all", data={"outcomes": outcomes})


def needs_steps(info: FmuInfo) -> str | None:
    """Why a check that judges fmi2DoStep cannot run (None: it can)."""
    if not info.cs:
        return ("needs Co-Simulation (the case is judged by fmi2DoStep); the FMU offers "
                "Model Exchange only")
    return None

