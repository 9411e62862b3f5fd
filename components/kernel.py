"""Kernel declarations: the one place a component's physics and interface live.

A kernel is a plain Python class: declared parameters, inputs and outputs (with the inputs each
output depends on directly), a state, and three methods:

- ``reset()``: the initial state from the parameters;
- ``compute_outputs(t)``: ``self.y`` from the state and the inputs ``self.u`` at time ``t``;
- ``advance(t, h)``: the state from ``t`` to ``t + h`` with the inputs held (zero-order hold).

The same kernel serves the FMU adapter (``components/fmu.py``), the monolithic reference
(``cosim/accuracy/reference.py``) and the tests. Units may be templates such as ``"{force}"`` that a
*domain* (translational, rotational, ...) resolves, so one kernel can be built as several FMUs
that differ only in units.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any, ClassVar

# Unit names per mechanical domain, used in unit templates such as "{force}/{position}".
MECHANICAL_DOMAINS: dict[str, dict[str, str]] = {
    "translational": {
        "position": "m",
        "velocity": "m/s",
        "acceleration": "m/s2",
        "force": "N",
        "inertia": "kg",
        "stiffness": "N/m",
        "damping": "N.s/m",
        "per_position": "1/m",
        "per_velocity": "s/m",
    },
    "rotational": {
        "position": "rad",
        "velocity": "rad/s",
        "acceleration": "rad/s2",
        "force": "N.m",
        "inertia": "kg.m2",
        "stiffness": "N.m/rad",
        "damping": "N.m.s/rad",
        "per_position": "1/rad",
        "per_velocity": "s/rad",
    },
}


@dataclass(frozen=True)
class Parameter:
    """A tunable-before-initialization constant of a kernel.

    ``min`` and ``max`` are inclusive and become the FMI ``min``/``max`` attributes; values
    outside them are rejected by the FMU (error log, then Discard) and by the master.
    ``kind`` is ``"real"``, ``"integer"`` or ``"boolean"``.
    """

    name: str
    default: float
    unit: str
    description: str
    symbol: str = ""
    min: float = -math.inf
    max: float = math.inf
    kind: str = "real"

    def problem(self, value: Any) -> str | None:
        """Why ``value`` is not acceptable for this parameter, or None."""
        try:
            v = float(value)
        except (TypeError, ValueError):
            return f"parameter {self.name!r} = {value!r} is not a number"
        if not math.isfinite(v):
            return f"parameter {self.name!r} = {v!r} is not finite"
        if v < self.min or v > self.max:
            return (
                f"parameter {self.name!r} = {v!r} is outside its range "
                f"[{self.min!r}, {self.max!r}]"
            )
        if self.kind == "boolean" and v not in (0.0, 1.0):
            return f"parameter {self.name!r} = {v!r} is not a boolean"
        if self.kind == "integer" and v != math.floor(v):
            return f"parameter {self.name!r} = {v!r} is not an integer"
        return None


@dataclass(frozen=True)
class Port:
    """An input or output of a kernel (always a Real).

    ``depends_on`` (outputs only) names the inputs this output depends on directly, i.e.
    within one communication point; it becomes the ModelStructure ``dependencies``.
    ``discrete`` marks a piecewise-constant signal (a step, a square wave); every port of a
    ``sampled`` kernel is discrete anyway. The master never extrapolates a discrete signal.
    """

    name: str
    unit: str
    description: str
    start: float = 0.0
    symbol: str = ""
    depends_on: tuple[str, ...] = ()
    discrete: bool = False


@dataclass(frozen=True)
class Contract:
    """What a kernel states about the interface contract it honours (``docs/contracts.md``),
    beyond its variables, so that ``cosim check`` can hold the FMU to it. The build writes it
    into the model description (``VendorAnnotations``, tool ``org.frictioncosim``).

    Expressions are arithmetic over the kernel's parameter and input names (``+ - * / **``,
    ``abs``, ``min``, ``max``, ``exp``, ``sqrt``), evaluated at the parameters the FMU runs
    with and the inputs of the moment.

    - ``kind``: ``friction``, ``plant``, ``controller`` or ``source``;
    - friction: ``force_bound`` bounds |F| at every communication point from the initial
      state; ``passive_speed`` bounds |v| on the closed paths over which the model is
      passive ("" for any speed), with the inputs ``passive_hold`` held (F_applied = 0);
      ``odd``: the mirrored input path (about the start position) gives -F;
    - plant: a linear model, ``derivatives`` (state output, its derivative) and
      ``algebraic`` (output, its value), that the FMU's response to held inputs follows.
    """

    kind: str
    force_bound: str = ""
    passive_speed: str = ""
    passive_hold: tuple[tuple[str, float], ...] = ()
    odd: bool = False
    derivatives: tuple[tuple[str, str], ...] = ()
    algebraic: tuple[tuple[str, str], ...] = ()


TIME_BEHAVIOURS = ("continuous", "sampled", "algebraic", "path-dependent")
# What the monolithic reference calls, per time behaviour (cosim/accuracy/reference.py):
# - continuous: a state integrated by the reference's solver, with the inputs evaluated
#   continuously;
# - sampled: a discrete controller, its outputs computed at its sample instants and held,
#   ``advance`` called there (no extra hook);
# - algebraic: no state, outputs from inputs, parameters and time (no extra hook);
# - path-dependent: rate-independent memory, a segment ended where ``reversal_input``
#   changes sign and committed there.
REFERENCE_HOOKS: dict[str, tuple[str, ...]] = {
    "continuous": ("continuous_state", "set_continuous_state", "derivatives"),
    "path-dependent": ("commit_path",),
}


def resolve_unit(template: str, domain: dict[str, str]) -> str:
    """Fill a unit template such as ``"{force}/{position}"`` from a domain's unit names."""
    return template.format(**domain) if "{" in template else template


def neumaier_add(total: float, comp: float, x: float) -> tuple[float, float]:
    """Compensated (Kahan-Babuska-Neumaier) summation step: ``total + comp`` carries the sum.

    Used for integrator and position states whose increments fall below one ulp of the sum
    (presliding spec, "Floating point").
    """
    t = total + x
    if abs(total) >= abs(x):
        comp += (total - t) + x
    else:
        comp += (x - t) + total
    return t, comp


class Kernel:
    """Base class of every component kernel.

    Subclasses set the class declarations and implement ``reset``, ``compute_outputs`` and
    ``advance``; the whole mutable state lives in ``self.state`` (JSON-safe: floats, ints,
    bools, lists and dicts of them), so saving and restoring it is generic.
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    parameters: ClassVar[tuple[Parameter, ...]] = ()
    inputs: ClassVar[tuple[Port, ...]] = ()
    outputs: ClassVar[tuple[Port, ...]] = ()
    # Domains this kernel can be built for (name -> unit names); {} means units are literal.
    domains: ClassVar[dict[str, dict[str, str]]] = {}
    # Largest communication step the kernel integrates correctly [s].
    max_step: ClassVar[float] = 1.0
    # How the outputs evolve between communication points (one of TIME_BEHAVIOURS); it tells
    # the monolithic reference how to treat the kernel and which hooks it must provide.
    time_behaviour: ClassVar[str] = ""
    # Outputs are sampled at communication points and held in between (discrete controllers);
    # derived from ``time_behaviour``.
    sampled: ClassVar[bool] = False
    # An input whose sign changes end a monotone path segment (path-dependent kernels).
    reversal_input: ClassVar[str | None] = None
    # The interface contract the kernel states it honours, for ``cosim check`` (None: the
    # check infers the kind from the ports and holds it to the contract's generic parts).
    contract: ClassVar[Contract | None] = None
    # The step the kernel is meant to run at [s] (DefaultExperiment stepSize).
    default_step: ClassVar[float] = 1e-3
    default_stop: ClassVar[float] = 1.0

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.sampled = cls.time_behaviour == "sampled"

    def __init__(self, **params: float) -> None:
        self.p: dict[str, float] = {q.name: float(q.default) for q in self.parameters}
        unknown = set(params) - set(self.p)
        if unknown:
            raise KeyError(f"{self.name}: unknown parameter(s) {sorted(unknown)}")
        problems = [m for q in self.parameters if q.name in params
                    if (m := q.problem(params[q.name]))]
        if problems:
            raise ValueError(f"{self.name}: " + "; ".join(problems))
        self.p.update({k: float(v) for k, v in params.items()})
        self.u: dict[str, float] = {i.name: float(i.start) for i in self.inputs}
        self.y: dict[str, float] = {o.name: 0.0 for o in self.outputs}
        self.state: dict[str, Any] = {}
        self.reset()

    # --- to implement -------------------------------------------------------------------
    def reset(self) -> None:
        """Set ``self.state`` to the initial state for the current parameters."""
        raise NotImplementedError

    def compute_outputs(self, t: float) -> None:
        """Fill ``self.y`` from ``self.state`` and ``self.u``."""
        raise NotImplementedError

    def advance(self, t: float, h: float) -> None:
        """Advance ``self.state`` from ``t`` to ``t + h`` with ``self.u`` held."""
        raise NotImplementedError

    # --- for the monolithic reference (continuous kernels and path memories) -------------
    def continuous_state(self) -> list[float]:
        """The continuous state vector ([] for kernels without one)."""
        return []

    def set_continuous_state(self, x: list[float]) -> None:
        """Overwrite the continuous state vector."""

    def derivatives(self, t: float, x: list[float]) -> list[float]:
        """``dx/dt`` at ``(t, x)`` with ``self.u`` held."""
        return []

    def commit_path(self) -> None:
        """End a monotone path segment at the current inputs (path-dependent kernels)."""

    def accept_step(self) -> None:
        """Commit a discrete memory (stick/slip modes) at a point the reference's solver
        accepted, its state and inputs set there (continuous kernels that have one; GMS)."""

    # --- generic ------------------------------------------------------------------------
    @classmethod
    def hook_problems(cls) -> list[str]:
        """What does not match between the declared ``time_behaviour`` and the hooks the
        kernel provides (empty when they match); the reference refuses such a kernel."""
        behaviour = cls.time_behaviour
        if behaviour not in TIME_BEHAVIOURS:
            return [f"declares no time behaviour (time_behaviour = {behaviour!r}; one of "
                    f"{', '.join(TIME_BEHAVIOURS)})"]

        def provided(hook: str) -> bool:
            return getattr(cls, hook) is not getattr(Kernel, hook)

        problems = []
        for behaviour_, hooks in REFERENCE_HOOKS.items():
            for hook in hooks:
                if behaviour == behaviour_ and not provided(hook):
                    problems.append(f"is {behaviour} but does not implement the reference "
                                    f"hook {hook}()")
                elif behaviour != behaviour_ and hook == "derivatives" and provided(hook):
                    problems.append(f"is {behaviour} but implements derivatives() (declare "
                                    f"it continuous)")
        if behaviour == "path-dependent" and cls.reversal_input is None:
            problems.append("is path-dependent but names no reversal_input")
        if behaviour != "path-dependent" and cls.reversal_input is not None:
            problems.append(f"is {behaviour} but names a reversal_input (declare it "
                            f"path-dependent)")
        return problems

    @classmethod
    def dependencies(cls) -> dict[str, tuple[str, ...]]:
        """Output name -> inputs it depends on directly."""
        return {o.name: o.depends_on for o in cls.outputs}

    def get_state(self) -> dict[str, Any]:
        """A deep, JSON-safe copy of the whole state, inputs included."""
        return {"state": copy.deepcopy(self.state), "u": dict(self.u)}

    def set_state(self, saved: dict[str, Any]) -> None:
        """Restore a state produced by ``get_state``."""
        self.state = copy.deepcopy(saved["state"])
        self.u.update(saved["u"])


class ContinuousKernel(Kernel):
    """A kernel given by ``x' = f(t, x, u)``, integrated by classical RK4 with sub-steps.

    Suited to non-stiff dynamics: each ``advance`` takes ``ceil(h / internal_step)`` equal
    RK4 steps. The state vector is ``self.state["x"]``; compensated sums keep increments
    below one ulp of the state (``self.state["c"]``).
    """

    internal_step: ClassVar[float] = 1e-3
    time_behaviour = "continuous"

    def continuous_state(self) -> list[float]:
        return [a + b for a, b in zip(self.state["x"], self.state["c"])]

    def set_continuous_state(self, x: list[float]) -> None:
        self.state["x"] = [float(v) for v in x]
        self.state["c"] = [0.0] * len(x)

    def advance(self, t: float, h: float) -> None:
        if h <= 0.0:
            return
        n = max(1, math.ceil(h / self.internal_step - 1e-9))
        dt = h / n
        x = self.state["x"]
        c = self.state["c"]
        f = self.derivatives
        for k in range(n):
            tk = t + k * dt
            xk = [a + b for a, b in zip(x, c)]
            k1 = f(tk, xk)
            k2 = f(tk + dt / 2, [a + dt / 2 * b for a, b in zip(xk, k1)])
            k3 = f(tk + dt / 2, [a + dt / 2 * b for a, b in zip(xk, k2)])
            k4 = f(tk + dt, [a + dt * b for a, b in zip(xk, k3)])
            for i in range(len(x)):
                inc = dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                x[i], c[i] = neumaier_add(x[i], c[i], inc)
