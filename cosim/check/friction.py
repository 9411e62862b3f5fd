"""The friction contract's behaviour: zero at rest, finite, bounded, passive, odd.

All through the contract's ports (mapped names and signs, ``cosim.check.contracts``), from
fresh instances at the FMU's start parameters (the finite-output fuzz also draws
parameters), driven by hypothesis (derandomized: the same examples every run, no database).

- ``zero_at_rest``: at the start position, v = 0 and F_applied = 0, F = 0 at initialization
  and over ten steps;
- ``finite``: finite parameters (around the start values, inside the declared ranges) and
  finite inputs of any sign and magnitude 1e-6..1e2 with steps up to the largest: every step
  fmi2OK, every output finite, no error log;
- ``bounded``: |F| <= the declared bound (an expression over parameters and inputs, or
  ``--bound``) at every communication point of random input sequences;
- ``passive``: over closed displacement paths (start position, up to five waypoints at
  10^-8..1 position units with speeds 10^-5..10 per second, in half decades, at least the
  leg over 16 of the largest steps, back to the start), inside the declared region (a
  speed limit; inputs held, F_applied = 0), the work ∮F dx >= 0. Each leg is driven at
  constant speed on a geometric grid of steps (short first steps: a dynamic model's
  transient after a reversal); the work per step is the trapezoid of F at its start
  (after the inputs are set) and at its end (after the position is set to where the step
  took it, the speed still held). The same path on the grid with every step halved gives
  the discretization estimate E = |W_h - W_h/2|. A path fails when W_h/2 < -(E + 1e-9
  ∮|F||dx|); hypothesis shrinks a failing path to a short one;
- ``odd``: (declared) the input sequence mirrored about the start position (x -> 2 x_s - x,
  v -> -v, F_applied -> -F_applied) gives -F at every point, to 1e-12 relative.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from hypothesis import HealthCheck, Phase, Verbosity, given, settings
from hypothesis import strategies as st

from .contracts import Binding
from .expressions import Expression
from .fmu import OK, CSInstance, FmuInfo, finite, status_name
from .results import Failed, Verdict, passed, skipped

CONTRACT_INPUTS = ("x", "v", "F_applied")
STEP_CHOICES = (0.0, 1e-6, 1e-5, 1e-3, 1e-2, 0.1)
GRID_STEPS, GRID_RATIO = 16, 1.4


def _settings(examples: int) -> Callable[[Any], Any]:
    """Derandomized, no database, quiet; a failure is shrunk but not explained (the explain
    phase reruns hundreds of variations of the shrunk example)."""
    return settings(max_examples=examples, deadline=None, derandomize=True, database=None,
                    suppress_health_check=list(HealthCheck), verbosity=Verbosity.quiet,
                    report_multiple_bugs=False, print_blob=False,
                    phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.shrink])


class Counterexample(AssertionError):
    """A drawn example that breaks the property (hypothesis shrinks it, then raises it)."""


@dataclass
class Rig:
    """One friction instance driven through the contract's ports."""

    info: FmuInfo
    b: Binding
    inst: CSInstance
    params: dict[str, float]

    @classmethod
    def open(cls, info: FmuInfo, b: Binding, params: dict[str, float] | None = None) -> Rig:
        inst = CSInstance(info)
        status = inst.init(params or {})
        if status != OK:
            raise Failed(f"initialization{' with ' + str(params) if params else ''} returned "
                         f"{status_name(status)}", inst.errors())
        names = [v.name for v in info.parameters if v.type in ("Real", "Integer", "Boolean")]
        values = inst.get(names)
        return cls(info, b, inst, {n: float(x) for n, x in zip(names, values)})

    def start(self, port: str) -> float:
        """The contract value of an input at its start value."""
        if not self.b.has(port):
            return 0.0
        return self.b.sign(port) * float(self.info.start(self.info.variables[self.b.fmu(port)]))

    def set(self, **contract: float) -> int:
        worst = OK
        for port, value in contract.items():
            if self.b.has(port):
                worst = max(worst, self.inst.set(self.b.fmu(port), self.b.sign(port) * value))
        return worst

    def force(self) -> float:
        return self.b.sign("F") * float(self.inst.get([self.b.fmu("F")])[0])

    def namespace(self, contract: dict[str, float]) -> dict[str, float]:
        """Names for an expression: parameters, the FMU's inputs, the contract's ports."""
        values = dict(self.params)
        for port, value in contract.items():
            if self.b.has(port):
                values[self.b.fmu(port)] = self.b.sign(port) * value
            values[port] = value
        for port in CONTRACT_INPUTS:
            values.setdefault(port, 0.0)
        return values

    def close(self) -> None:
        self.inst.free()


def names_for(info: FmuInfo, b: Binding) -> set[str]:
    """What a declared expression may name: parameters, inputs, the contract's inputs."""
    return {v.name for v in info.parameters} | {v.name for v in info.inputs} | set(
        CONTRACT_INPUTS)


def max_step(info: FmuInfo) -> float:
    return info.max_step if info.max_step is not None else 1.0


# --- zero at rest ----------------------------------------------------------------------------
def zero_at_rest(info: FmuInfo, b: Binding, bound: Expression | None) -> Verdict:
    rig = Rig.open(info, b)
    x_s = rig.start("x")
    rig.set(x=x_s, v=0.0, F_applied=0.0)
    scale = 1.0
    if bound is not None:
        scale = max(scale, abs(bound(rig.namespace({"x": x_s, "v": 0.0, "F_applied": 0.0}))))
    tol = 1e-12 * scale
    forces = [rig.force()]
    h = info.default_step
    for k in range(10):
        status = rig.inst.step(k * h, h)
        if status != OK:
            raise Failed(f"a step at rest returned {status_name(status)}", rig.inst.errors())
        forces.append(rig.force())
    rig.close()
    worst = max(abs(f) for f in forces)
    if not worst <= tol:
        raise Failed(f"at rest (x = {x_s!r}, v = 0, F_applied = 0) from the initial state F = "
                     f"{forces[0]!r}, max |F| over 10 steps {worst!r} (allowed {tol:g})",
                     data={"forces": forces})
    return passed(f"at rest with F_applied = 0: max |F| = {worst!r} over initialization and 10 "
                  f"steps of {h:g} s", data={"forces": forces})


# --- finite outputs --------------------------------------------------------------------------
def _magnitudes() -> Any:
    return st.builds(lambda s, e: s * 10.0 ** e, st.sampled_from([-1.0, 1.0]),
                     st.floats(-6.0, 2.0)) | st.just(0.0)


def _input_sequences(hmax: float) -> Any:
    step = st.tuples(st.fixed_dictionaries({n: _magnitudes() for n in CONTRACT_INPUTS}),
                     st.sampled_from(STEP_CHOICES + (hmax,)).map(lambda h: min(h, hmax)))
    return st.lists(step, min_size=1, max_size=25)


def _parameters(info: FmuInfo) -> Any:
    """Each Real parameter: its start value times 10^U(-2, 2) (U(-1, 1) 1e-3 if it starts at
    0), clipped into its declared range."""
    def around(start: float, lo: float, hi: float) -> Any:
        def value(e: float) -> float:
            x = start * 10.0 ** e if start != 0.0 else e * 1e-3
            return min(max(x, lo), hi)

        return st.floats(-2.0, 2.0).map(value) if start != 0.0 else \
            st.floats(-1.0, 1.0).map(value)

    return st.fixed_dictionaries({
        v.name: around(float(info.start(v)), *info.bounds(v)) for v in info.parameters
        if v.type == "Real" and v.variability in ("fixed", "tunable")})


def finite_outputs(info: FmuInfo, b: Binding, examples: int) -> Verdict:
    hmax = max_step(info)
    count = [0]

    @_settings(examples)
    @given(params=_parameters(info), steps=_input_sequences(hmax))
    def prop(params: dict[str, float], steps: list[tuple[dict[str, float], float]]) -> None:
        count[0] += 1
        rig = Rig.open(info, b, params)
        t = 0.0
        try:
            for k, (u, h) in enumerate(steps):
                rig.set(**u)
                status = rig.inst.step(t, h)
                y = rig.inst.outputs()
                if status != OK or not finite(y) or rig.inst.errors():
                    raise Counterexample(
                        f"parameters {params}, step {k} of {len(steps)} (t = {t!r}, h = {h!r}, "
                        f"inputs {u}): {status_name(status)}, outputs {y}, log "
                        f"{rig.inst.errors()[:1]}")
                t += h
        finally:
            rig.close()

    try:
        prop()
    except Counterexample as exc:
        raise Failed(f"finite inputs gave a refused step or a non-finite output: {exc}") \
            from None
    return passed(f"{count[0]} examples of drawn parameters and 1-25 finite inputs (|u| "
                  f"1e-6..1e2, steps 0..{hmax:g} s): every step fmi2OK, outputs finite, no log",
                  data={"examples": count[0]})


# --- bounded ---------------------------------------------------------------------------------
def bounded(info: FmuInfo, b: Binding, bound: Expression, examples: int) -> Verdict:
    hmax = max_step(info)
    count = [0]
    worst = [0.0]

    @_settings(examples)
    @given(steps=_input_sequences(hmax))
    def prop(steps: list[tuple[dict[str, float], float]]) -> None:
        count[0] += 1
        rig = Rig.open(info, b)
        t = 0.0
        try:
            for k, (u, h) in enumerate(steps):
                rig.set(**u)
                limit = bound(rig.namespace(u))
                for when in ("after the inputs were set", "after the step"):
                    F = rig.force()
                    if limit > 0:
                        worst[0] = max(worst[0], abs(F) / limit)
                    if not abs(F) <= limit * (1 + 1e-9):
                        raise Counterexample(
                            f"|F| = {abs(F)!r} > {bound.text} = {limit!r} at step {k} {when} "
                            f"(t = {t!r}, inputs {u}; inputs before: "
                            f"{[s[0] for s in steps[:k]]})")
                    if when == "after the inputs were set":
                        if rig.inst.step(t, h) != OK:
                            return  # a refused step is not this check's to judge
                t += h
        finally:
            rig.close()

    try:
        prop()
    except Counterexample as exc:
        raise Failed(f"the force exceeds its declared bound: {exc}") from None
    return passed(f"|F| <= {bound.text} at every point of {count[0]} random input sequences "
                  f"(largest |F| / bound {worst[0]:.3g})",
                  data={"examples": count[0], "worst_ratio": worst[0]})


# --- passive ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Path:
    """A closed path: from the start position through ``waypoints`` and back, each leg at
    its speed (position units per second)."""

    start: float
    waypoints: tuple[float, ...]
    speeds: tuple[float, ...]  # one per leg, the closing leg included

    def legs(self) -> list[tuple[float, float, float]]:
        points = (self.start,) + self.waypoints + (self.start,)
        return [(a, b, s) for a, b, s in zip(points, points[1:], self.speeds)]

    def __str__(self) -> str:
        legs = " -> ".join(f"{b!r} at {s:.3g}/s" for _, b, s in self.legs())
        return f"x = {self.start!r} -> {legs}"


def _grid(duration: float, hmax: float, halve: bool) -> list[float]:
    q, n = GRID_RATIO, GRID_STEPS
    hs = [duration * q ** i * (q - 1.0) / (q ** n - 1.0) for i in range(n)]
    out = []
    for h in hs:
        pieces = max(2 if halve else 1, math.ceil(h / hmax))
        out += [h / pieces] * pieces
    return out


def _work(info: FmuInfo, b: Binding, path: Path, hold: dict[str, float], hmax: float,
          halve: bool) -> tuple[float, float]:
    """(∮F dx, ∮|F||dx|) over ``path`` from a fresh instance."""
    rig = Rig.open(info, b)
    try:
        for name, value in hold.items():  # the FMU's own inputs
            rig.inst.set(name, value)
        t, W, S, x = 0.0, 0.0, 0.0, path.start
        for a, end, speed in path.legs():
            hs = _grid(abs(end - a) / speed, hmax, halve)
            v = math.copysign(speed, end - a)
            for i, h in enumerate(hs):
                rig.set(x=x, v=v)
                F0 = rig.force()
                status = rig.inst.step(t, h)
                if status != OK:
                    raise Failed(f"the FMU refused a step on a closed path ({path}; step at t = "
                                 f"{t!r}, h = {h!r}): {status_name(status)}", rig.inst.errors())
                x1 = end if i == len(hs) - 1 else x + v * h
                rig.set(x=x1)
                F1 = rig.force()
                W += 0.5 * (F0 + F1) * (x1 - x)
                S += 0.5 * (abs(F0) + abs(F1)) * abs(x1 - x)
                x, t = x1, t + h
        return W, S
    finally:
        rig.close()


def passive(info: FmuInfo, b: Binding, region_speed: Expression | None,
            hold: dict[str, float], examples: int) -> Verdict:
    hmax = max_step(info)
    probe = Rig.open(info, b)
    x_s = probe.start("x")
    vmax = region_speed(probe.namespace({})) if region_speed is not None else math.inf
    probe.close()
    if not vmax > 0:
        raise Failed(f"the declared passive region {region_speed.text if region_speed else ''}"
                     f" = {vmax!r} admits no motion")
    # half decades (integers shrink fast, toward a leg of 1 at 1 per second)
    leg = st.tuples(st.sampled_from([1.0, -1.0]), st.integers(-16, 0).map(lambda i: i / 2),
                    st.integers(-10, 2).map(lambda i: i / 2))
    count = [0, 0]  # examples, of which judged against the coarse grid too

    def speed(log_speed: float, a: float, b: float) -> float:
        """The drawn speed, at least fast enough to take the leg in GRID_STEPS steps of the
        largest step, at most the region's."""
        return min(max(10.0 ** log_speed, abs(b - a) / (GRID_STEPS * hmax)), vmax)

    def make(legs: list[tuple[float, float, float]], closing: float) -> Path:
        x, points, speeds = x_s, [], []
        for sign, e, s in legs:
            points.append(x + sign * 10.0 ** e)
            speeds.append(speed(s, x, points[-1]))
            x = points[-1]
        return Path(x_s, tuple(points), tuple(speeds) + (speed(closing, x, x_s),))

    @_settings(examples)
    @given(legs=st.lists(leg, min_size=1, max_size=5),
           closing=st.integers(-10, 2).map(lambda i: i / 2))
    def prop(legs: list[tuple[float, float, float]], closing: float) -> None:
        count[0] += 1
        path = make(legs, closing)
        W, S = _work(info, b, path, hold, hmax, halve=True)
        E = 0.0
        if W < -1e-9 * S:  # the coarse grid only where the estimate can decide
            count[1] += 1
            E = abs(W - _work(info, b, path, hold, hmax, halve=False)[0])
        allowed = E + 1e-9 * S
        if W < -allowed:
            raise Counterexample(f"∮F dx = {W!r} < 0 over {path} (discretization estimate "
                                 f"{E:.3g}, ∮|F||dx| = {S:.3g}): the friction produces "
                                 f"energy")

    try:
        prop()
    except Counterexample as exc:
        raise Failed(f"not passive: {exc}", data={"examples": count[0]}) from None
    region = (f"|v| <= {region_speed.text} = {vmax:.3g}" if region_speed is not None
              else "any speed")
    held = ", ".join(f"{k} = {v!r}" for k, v in hold.items()) or "none"
    return passed(f"∮F dx >= 0 over {count[0]} random closed paths (1-5 waypoints, |dx| "
                  f"1e-8..1, {region}; held: {held})",
                  [f"work step: trapezoid of F on a geometric grid ({GRID_STEPS} steps per "
                   f"leg, ratio {GRID_RATIO}), judged against the halved grid"],
                  data={"examples": count[0], "refined": count[1], "vmax": vmax})


# --- odd ---------------------------------------------------------------------------------------
def odd(info: FmuInfo, b: Binding, examples: int) -> Verdict:
    hmax = max_step(info)
    count = [0]

    @_settings(examples)
    @given(steps=_input_sequences(hmax))
    def prop(steps: list[tuple[dict[str, float], float]]) -> None:
        count[0] += 1
        a, m = Rig.open(info, b), Rig.open(info, b)
        x_s = a.start("x")
        t = 0.0
        try:
            for k, (u, h) in enumerate(steps):
                a.set(**u)
                m.set(x=2 * x_s - u["x"], v=-u["v"], F_applied=-u["F_applied"])
                for when in ("after the inputs were set", "after the step"):
                    Fa, Fm = a.force(), m.force()
                    if not abs(Fa + Fm) <= 1e-12 * max(abs(Fa), abs(Fm)):
                        raise Counterexample(f"F = {Fa!r}, mirrored {Fm!r} at step {k} {when} "
                                             f"(inputs {[s[0] for s in steps[:k + 1]]})")
                    if when == "after the inputs were set":
                        if a.inst.step(t, h) != OK or m.inst.step(t, h) != OK:
                            return
                t += h
        finally:
            a.close()
            m.close()

    try:
        prop()
    except Counterexample as exc:
        raise Failed(f"not odd: {exc}") from None
    return passed(f"F(mirrored inputs) = -F at every point of {count[0]} random input "
                  f"sequences (to 1e-12 relative)", data={"examples": count[0]})


def needs(b: Binding, ports: tuple[str, ...]) -> Verdict | None:
    missing = [p for p in ports if not b.has(p)]
    return skipped(f"the FMU has no {', '.join(missing)}") if missing else None
