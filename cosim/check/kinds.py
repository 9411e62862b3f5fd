"""The plant, controller and source contracts' behaviour.

- ``plant.linear-model``: the response to known held inputs follows a stated linear model,
  the one the FMU declares (``LinearModel`` in its vendor annotation) or else the rigid
  body of the contract, x' = v, v' = a = (u - F) / m (with the contract's mass parameter,
  ``--map m=J`` for another name, and the mapped signs, e.g. ``--map F=-tau_load`` for the
  Modelica flange convention). The model is affine in its states and inputs (checked); it
  is integrated exactly for inputs held over each step (the matrix exponential of the
  augmented system) and every state and algebraic output must agree to 1e-9 of its peak.
  An explicit-Euler export, off by O(h) per step, fails it;
- ``controller.error``: with r and y held, the error output e equals r - y;
- ``source.signal``: over its DefaultExperiment (at most 2000 steps) every step is OK and
  the signal finite.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.linalg import expm

from .contracts import Binding
from .expressions import Expression
from .fmi_checks import profile, real_inputs
from .fmu import OK, CSInstance, FmuInfo, finite, status_name
from .results import Failed, Verdict, passed

RIGID_BODY = ((("x", "v"), ("v", "(u - F) / m")), (("a", "(u - F) / m"),))
N_PLANT_STEPS = 50


def model_names(info: FmuInfo, b: Binding) -> set[str]:
    """Names a linear model may use: parameters, inputs, outputs, the contract's names."""
    return ({v.name for v in info.parameters} | {v.name for v in info.inputs}
            | {v.name for v in info.outputs} | set(b.ports))


class _Plant:
    """Reads and writes by FMU name or contract name (with the contract's sign)."""

    def __init__(self, info: FmuInfo, b: Binding) -> None:
        self.info, self.b = info, b
        self.inst = CSInstance(info)
        status = self.inst.init()
        if status != OK:
            raise Failed(f"initialization returned {status_name(status)}", self.inst.errors())
        names = [v.name for v in info.parameters if v.type in ("Real", "Integer", "Boolean")]
        self.params = {n: float(x) for n, x in zip(names, self.inst.get(names))}

    def read(self, name: str) -> float:
        if self.b.has(name):
            return self.b.sign(name) * float(self.inst.get([self.b.fmu(name)])[0])
        return float(self.inst.get([name])[0])

    def namespace(self, states: dict[str, float], inputs: dict[str, float]) -> dict[str, float]:
        values = dict(self.params)
        values.update(inputs)
        for port, (fmu, sign) in self.b.ports.items():
            if fmu in inputs:
                values[port] = sign * inputs[fmu]
            elif fmu in self.params:
                values[port] = sign * self.params[fmu]
        values.update(states)
        return values


def linear_model(info: FmuInfo, b: Binding, derivatives: list[tuple[str, Expression]],
                 algebraic: list[tuple[str, Expression]], source: str) -> Verdict:
    plant = _Plant(info, b)
    states = [s for s, _ in derivatives]
    inputs = real_inputs(info)
    n, m = len(states), len(inputs)

    def f(s: np.ndarray, w: np.ndarray) -> np.ndarray:
        ns = plant.namespace(dict(zip(states, s)), dict(zip(inputs, w)))
        return np.array([e(ns) for _, e in derivatives])

    zero_s, zero_w = np.zeros(n), np.zeros(m)
    c = f(zero_s, zero_w)
    A = np.column_stack([f(np.eye(n)[i], zero_w) - c for i in range(n)]) if n else \
        np.zeros((0, 0))
    B = np.column_stack([f(zero_s, np.eye(m)[j]) - c for j in range(m)]) if m else \
        np.zeros((n, 0))
    s_test, w_test = np.linspace(0.3, 1.7, n), np.linspace(-0.8, 0.9, m)
    if not np.allclose(f(s_test, w_test), A @ s_test + B @ w_test + c, rtol=1e-12,
                       atol=1e-300):
        raise Failed(f"the {source} is not affine in its states and inputs")
    M = np.zeros((n + m + 1, n + m + 1))
    M[:n, :n], M[:n, n:n + m], M[:n, -1] = A, B, c

    h0 = info.default_step
    cap = info.max_step if info.max_step is not None else math.inf
    pattern = (1.0, 0.5, 2.0, 0.3, 1.7) if info.can_vary_step else (1.0,)
    s = np.array([plant.read(x) for x in states])
    t = 0.0
    got: dict[str, list[float]] = {name: [] for name in states + [a for a, _ in algebraic]}
    want: dict[str, list[float]] = {name: [] for name in got}
    for k in range(N_PLANT_STEPS):
        w = profile(info, k)
        status = plant.inst.set_all(w)
        ns = plant.namespace(dict(zip(states, s)), w)
        for name, value in zip(states, s):
            got[name].append(plant.read(name))
            want[name].append(float(value))
        for name, e in algebraic:
            got[name].append(plant.read(name))
            want[name].append(e(ns))
        h = min(h0 * pattern[k % len(pattern)], cap)
        status = plant.inst.step(t, h)
        if status != OK:
            raise Failed(f"fmi2DoStep(t={t!r}, h={h!r}) returned {status_name(status)}",
                         plant.inst.errors())
        z = np.concatenate([s, [w[i] for i in inputs], [1.0]])
        s = (expm(M * h) @ z)[:n]
        t += h
    plant.inst.free()
    rows, worst = [], (0.0, "")
    for name in got:
        g, x = np.array(got[name]), np.array(want[name])
        if not finite(list(map(float, g))):
            raise Failed(f"{name} is not finite")
        peak = max(float(np.max(np.abs(x))), 1e-300)
        dev = float(np.max(np.abs(g - x)))
        rows.append(f"{name}: max deviation {dev:.3g} of peak {peak:.3g}")
        if dev / peak > worst[0]:
            worst = (dev / peak, name)
        if not dev <= 1e-9 * peak:
            k = int(np.argmax(np.abs(g - x)))
            raise Failed(f"{name} departs from the {source}: {float(g[k])!r} against "
                         f"{float(x[k])!r} at step {k} (max deviation {dev:.3g}, "
                         f"{dev / peak:.2g} of its peak)", rows, {"deviation": dev / peak})
    return passed(f"{N_PLANT_STEPS} steps of held inputs follow the {source} (worst "
                  f"{worst[1]}: {worst[0]:.2g} of its peak)", rows, {"deviation": worst[0]})


def controller_error(info: FmuInfo, b: Binding) -> Verdict:
    inst = CSInstance(info)
    if inst.init() != OK:
        raise Failed("initialization refused", inst.errors())
    scale = info.scale(b.fmu("y"))
    r, y = 0.7 * scale, -0.4 * scale
    values: dict[str, Any] = {b.fmu("r"): b.sign("r") * r, b.fmu("y"): b.sign("y") * y}
    for port in ("r_dot", "y_dot"):
        if b.has(port):
            values[b.fmu(port)] = 0.0
    h = info.default_step
    es = []
    for k in range(5):
        inst.set_all(values)
        status = inst.step(k * h, h)
        if status != OK:
            raise Failed(f"fmi2DoStep returned {status_name(status)}", inst.errors())
        es.append(b.sign("e") * float(inst.get([b.fmu("e")])[0]))
    inst.free()
    if not abs(es[-1] - (r - y)) <= 1e-12 * (abs(r) + abs(y)):
        raise Failed(f"with r = {r!r} and y = {y!r} held, e = {es[-1]!r}, not r - y = "
                     f"{r - y!r}", [f"e over 5 steps: {es}"])
    return passed(f"with r = {r:g} and y = {y:g} held for 5 steps, e = r - y")


def source_signal(info: FmuInfo, b: Binding) -> Verdict:
    inst = CSInstance(info)
    if inst.init() != OK:
        raise Failed("initialization refused", inst.errors())
    h = info.default_step
    n = max(1, min(2000, round(info.default_stop / h)))
    values = [b.sign("r") * float(inst.get([b.fmu("r")])[0])]
    for k in range(n):
        status = inst.step(k * h, h)
        if status != OK:
            raise Failed(f"fmi2DoStep at t={k * h!r} returned {status_name(status)}",
                         inst.errors())
        values.append(b.sign("r") * float(inst.get([b.fmu("r")])[0]))
    errors = inst.errors()
    inst.free()
    if not finite(values) or errors:
        raise Failed("the signal is not finite" if not finite(values) else errors[0], errors)
    return passed(f"{n} steps of {h:g} s: r finite, in [{min(values):.4g}, {max(values):.4g}]",
                  data={"min": min(values), "max": max(values)})
