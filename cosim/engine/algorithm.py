"""Coupling algorithms: how FMUs step and exchange values on a fixed grid, one class per mode.

Each algorithm binds an ``ExchangePlan`` (``cosim.plan``) to an ``Execution``'s instances
and buffers, and implements one small protocol (as libcosim's ``algorithm``):
``initialize(t)`` (propagate outputs during initialization mode), ``start(t)`` (the
exchange right after it), ``step(k, t, t_next)`` (communication step ``k``: step the FMUs
due at ``t``, exchange at ``t_next``) and ``free()``.

- ``Jacobi`` (``exact``, alias ``jacobi``): every FMU steps on inputs held from the step's
  start, then the dependency-ordered exchange: an output with direct feedthrough is read only
  after every input it depends on has been set, so a sampled loop gets no artificial delay.
  Options: input extrapolation, multi-rate.
- ``Delayed`` (``delayed``): get every output, then set every input (libcosim's fixed-step
  algorithm: step all, then transfer), so a direct feedthrough sees its input one step late.
- ``GaussSeidel`` (``gauss-seidel``): the FMUs step one after another in the system's
  order, each on the end values of those already stepped; then the ordered exchange.
- ``Iterative`` (``iterative``): each step is re-taken from the saved FMU states with
  trapezoidal held inputs until the step's end values converge (strong coupling).

Every mode solves the plan's algebraic loops (``SolveLoop``) by fixed-point iteration
wherever they occur in an exchange, and runs multi-rate (instances due per phase).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from fmpy import fmi2 as f2

from ..errors import ConvergenceError, OptionError
from .execution import Execution, Slave
from .hotpath import Compiler
from .interpreter import Interpreter, step_size
from .plan import Action, ExchangePlan, Phase, Set, SolveLoop, action_instances
from .system import IDENTITY, Transform

ALIASES = {"jacobi": "exact"}
LOOP_SOLVERS = ("error", "iterate", "aitken")
BACKENDS = ("compiled", "plain")  # generated straight-line code, or the plain interpreter


@dataclass(frozen=True)
class Options:
    """Coupling options (see ``cosim.master.simulate``); checked when made."""

    mode: str = "exact"
    algebraic_loops: str = "error"
    tolerance: float = 1e-10
    max_iterations: int = 100
    extrapolation: int = 0
    backend: str = "compiled"

    def __post_init__(self) -> None:
        mode = ALIASES.get(self.mode, self.mode)
        if mode not in MODES:
            raise OptionError(f"unknown coupling mode {self.mode!r}; choose from "
                              f"{MODES + tuple(ALIASES)}")
        object.__setattr__(self, "mode", mode)
        if self.algebraic_loops not in LOOP_SOLVERS:
            raise OptionError(f"algebraic_loops={self.algebraic_loops!r}; choose from "
                              f"{LOOP_SOLVERS}")
        if self.extrapolation not in (0, 1):
            raise OptionError(f"extrapolation={self.extrapolation!r}: 0 (hold) or 1 (linear)")
        if self.extrapolation and not ALGORITHMS[mode].extrapolates:
            raise OptionError(f"input extrapolation applies to the Jacobi modes (exact, "
                              f"delayed), not to {mode!r}")
        if self.backend not in BACKENDS:
            raise OptionError(f"backend={self.backend!r}; choose from {BACKENDS}")
        if not (self.tolerance > 0 and self.max_iterations >= 1):
            raise OptionError("tolerance must be > 0 and max_iterations >= 1")

    @property
    def solve_loops(self) -> bool:
        return self.algebraic_loops != "error"


class FixedPoint:
    """Fixed-point iteration x = g(x), plain or with Aitken's dynamic relaxation.

    Aitken (Irons-Tuck, as in Kuettler and Wall 2008): with the residual r = g(x) - x,
    x <- x + w r and w_k = -w_{k-1} (r_{k-1} . (r_k - r_{k-1})) / |r_k - r_{k-1}|^2; for a
    linear map it reaches the fixed point in two steps even where plain iteration diverges.
    Converged when max |r_i| <= tolerance (1 + |g(x)_i|). Work arrays are preallocated.
    """

    def __init__(self, n: int, tolerance: float, max_iterations: int, aitken: bool) -> None:
        self.tolerance, self.max_iterations, self.aitken = tolerance, max_iterations, aitken
        self.gx, self.r, self.r_prev, self.dr, self.work = (np.empty(n) for _ in range(5))
        self.ok = np.empty(n, dtype=bool)
        self.residual = 0.0

    def solve(self, evaluate: Callable[[np.ndarray, np.ndarray], None], x: np.ndarray) -> int:
        """Iterate from ``x`` (updated in place); the iterations used, or -1 if none
        converged within ``max_iterations`` (``self.residual`` then tells how far)."""
        gx, r, r_prev, dr, work = self.gx, self.r, self.r_prev, self.dr, self.work
        w = 1.0
        for it in range(1, self.max_iterations + 1):
            evaluate(x, gx)
            np.subtract(gx, x, out=r)
            np.abs(gx, out=work)
            work *= self.tolerance
            work += self.tolerance
            np.abs(r, out=dr)
            self.residual = float(dr.max(initial=0.0))
            if not np.isfinite(self.residual):
                return -1
            if np.less_equal(dr, work, out=self.ok).all():
                x[:] = gx
                return it
            if self.aitken and it > 1:
                np.subtract(r, r_prev, out=dr)
                den = float(dr @ dr)
                if den > 0.0:
                    w = -w * float(r_prev @ dr) / den
            r_prev[:] = r
            r *= w
            x += r
        return -1


# --- bound calls ------------------------------------------------------------------------------
@dataclass
class _Call:
    """A plan action bound to its instance for the few places that move values themselves
    (input extrapolation, the iterative mode's held inputs): a preallocated fmi2Get/fmi2Set
    call of its type (``fmi``) and the buffer slots it uses. Everything else runs through the
    compiled hot path (``cosim.hotpath``).

    ``plain``: a Real set whose connections are all the identity (the values are copied);
    otherwise ``put`` applies each connection's transform (``Transform.apply``).
    """

    slave: Slave
    is_set: bool
    vr: Any
    val: Any
    n: int
    slots: tuple[int, ...]
    fmi: Callable[[Any, int, Any, float], None]
    plain: bool = True
    transforms: tuple[Transform, ...] = ()
    integer: bool = False  # the buffer holds fmi2Integer / fmi2Boolean values

    def put(self, j: int, x: float) -> None:
        """Store source value ``x`` as the call's ``j``-th value, transformed."""
        if self.plain:
            self.val[j] = x
        else:
            tr = self.transforms[j] if self.transforms else IDENTITY
            self.val[j] = tr.apply(x, self.integer)


@dataclass
class _BoundLoop:
    action: SolveLoop
    slots: np.ndarray
    x: np.ndarray
    solver: FixedPoint
    evaluate: Callable[[np.ndarray, np.ndarray], None]


class CouplingAlgorithm:
    """The plan bound to an execution: buffers, compiled exchanges, loop solving;
    subclasses step.

    ``values`` is one ctypes buffer holding every output of every instance (``view``: the
    same memory as a numpy array), in the plan's slot order. Every exchange (and the step
    of the Jacobi modes) is a compiled hot-path function (``cosim.hotpath``), or with
    ``Options.backend == "plain"`` a function of the plain interpreter
    (``cosim.interpreter``) making the same calls.
    """

    mode: ClassVar[str]
    extrapolates: ClassVar[bool] = False  # supports input extrapolation

    def __init__(self, execution: Execution, plan: ExchangePlan, options: Options,
                 step: float, start_time: float = 0.0) -> None:
        self.execution, self.plan, self.options = execution, plan, options
        self.h, self.start = step, start_time
        _, self.values = execution.buffers(len(plan.names))
        self.view = np.frombuffer(self.values, dtype=np.float64)
        self.iterations = 0  # loop and step iterations, summed over the run
        self._bound: dict[Action, _Call] = {}
        self._sites: list[tuple[Slave, str]] = []  # (instance, function) per call site
        self._loops: list[_BoundLoop] = []
        self._loop_of: dict[SolveLoop, int] = {}
        self._compiled: dict[tuple[Any, ...], Callable[..., None]] = {}
        self._t = start_time
        self.slaves = [execution.slaves[i.name] for i in plan.vs.system.instances]
        for i in plan.vs.system.instances:  # an FMU that cannot vary its step gets it exactly
            execution.slaves[i.name].nominal_step = (
                plan.multiples[i.name] * step if plan.vs.fixed_step(i.name) else 0.0)
        self.ordered = self.compile(plan.ordered)
        # per phase: the exchange after the due instances' step
        self.exchanges = self.per_phase(lambda k: self.compile(self.phase_exchange(k)))

    @classmethod
    def check(cls, plan: ExchangePlan) -> None:
        """Refuse, before instantiation, a system this mode cannot run (OptionError)."""

    def per_phase(self, make: Callable[[int], Any]) -> list[Any]:
        """``make(k)`` for every phase k of the period, made once per pattern of due
        instances at k and k + 1 (the plan shares one ``Phase`` per pattern)."""
        plan, made = self.plan, {}
        out = []
        for k in range(plan.period):
            key = (id(plan.phase(k)), id(plan.phase(k + 1)))
            if key not in made:
                made[key] = make(k)
            out.append(made[key])
        return out

    def phase_exchange(self, k: int) -> Sequence[Action]:
        """The exchange at a communication point of phase ``k`` (the due instances' part)."""
        return self.plan.phase(k).ordered

    # --- compiled calls -----------------------------------------------------------------------
    def _compiler(self, what: str, instances: Sequence[str]) -> Compiler:
        """A compiler for one function, named in tracebacks ``<cosim MODE what: INSTANCES>``."""
        return Compiler(self.values, self._sites, self._fail, self._loop_index, self._solve,
                        f"{self.mode} {what}: {' '.join(dict.fromkeys(instances))}")

    def _interpreter(self) -> Interpreter:
        return Interpreter(self.values, self._loop_index, self._solve)

    def compile(self, actions: Sequence[Action]) -> Callable[[float], None]:
        """``actions`` at time t as one hot-path function ``exchange(t)`` (compiled once
        per distinct sequence and shared)."""
        key = ("exchange", tuple(actions))
        fn = self._compiled.get(key)
        if fn is None:
            slaves = self.execution.slaves
            if self.options.backend == "plain":
                fn = self._interpreter().exchange(actions, slaves)
            else:
                c = self._compiler("exchange", [i for a in actions for i in action_instances(a)])
                for a in actions:
                    c.action(a, slaves, "t")
                fn = c.function("exchange", "t")
            self._compiled[key] = fn
        return fn

    def compile_step(self, due: Phase, exchange: Sequence[Action], multirate: bool
                     ) -> Callable[[int, float, float], None]:
        """``step(k, t, t_next)``: fmi2DoStep of the instances ``due``, at one rate over
        ``t_next - t``, multi-rate to each one's next point (``interpreter.step_size``),
        then ``exchange`` at t_next, as one hot-path function."""
        key = ("step", due.due, tuple(exchange))
        fn = self._compiled.get(key)
        if fn is None:
            slaves, multiples = self.execution.slaves, self.plan.multiples
            if self.options.backend == "plain":
                fn = self._interpreter().step(
                    [(slaves[name], multiples[name]) for name in due.due], exchange, slaves,
                    self.start, self.h, multirate)
            else:
                c = self._compiler("step", [*due.due, *(i for a in exchange
                                                        for i in action_instances(a))])
                c.ns.update(S=self.start, D=self.h)
                for name in due.due:  # the expression of interpreter.step_size
                    c.do_step(slaves[name], "t", f"S + (k + {multiples[name]}) * D - t"
                              if multirate else "t_next - t")
                for a in exchange:
                    c.action(a, slaves, "t_next")
                fn = c.function("step", "k, t, t_next")
            self._compiled[key] = fn
        return fn

    def _fail(self, site: int, status: int, t: float) -> None:
        """A call at ``site`` returned ``status`` (above fmi2Warning): its FMUCallError."""
        slave, function = self._sites[site]
        slave.check(function, status, t)

    def bind(self, actions: Sequence[Action]) -> list[_Call]:
        """Bound calls of ``actions`` (Get and Set); an action is bound once, its call shared."""
        return [self._bind(a) for a in actions]

    def _bind(self, action: Action) -> _Call:
        call = self._bound.get(action)
        if call is not None:
            return call
        assert not isinstance(action, SolveLoop)
        vr, val = self.execution.buffers(len(action.variables), action.type)
        for j, ref in enumerate(action.value_references):
            vr[j] = ref
        slave = self.execution.slaves[action.instance]
        is_set = isinstance(action, Set)
        transforms = action.transforms if isinstance(action, Set) else None
        call = _Call(slave, is_set, vr, val, len(action.variables), action.slots,
                     slave.accessor("Set" if is_set else "Get", action.type),
                     plain=action.type == "Real" and transforms is None,
                     transforms=transforms or (), integer=action.type != "Real")
        self._bound[action] = call
        return call

    # --- algebraic loops ----------------------------------------------------------------------
    def _loop_index(self, action: SolveLoop) -> int:
        """The number of ``action``'s bound loop (its body compiled once)."""
        index = self._loop_of.get(action)
        if index is not None:
            return index
        body = self.compile(action.body)
        slots = np.array(action.tear_slots)
        view = self.view

        def evaluate(x: np.ndarray, out: np.ndarray) -> None:
            view[slots] = x
            body(self._t)
            np.take(view, slots, out=out)

        o = self.options
        self._loops.append(_BoundLoop(action, slots, np.empty(len(slots)),
                                      FixedPoint(len(slots), o.tolerance, o.max_iterations,
                                                 o.algebraic_loops == "aitken"), evaluate))
        index = self._loop_of[action] = len(self._loops) - 1
        return index

    def _solve(self, index: int, t: float) -> None:
        loop = self._loops[index]
        self._t = t
        np.take(self.view, loop.slots, out=loop.x)
        it = loop.solver.solve(loop.evaluate, loop.x)
        if it < 0:
            raise ConvergenceError(f"algebraic loop ({self.options.algebraic_loops})",
                                   loop.action.label.split(" -> "), t,
                                   loop.solver.max_iterations, loop.solver.residual,
                                   loop.solver.tolerance)
        self.iterations += it

    # --- the protocol -----------------------------------------------------------------------
    def initialize(self, t: float) -> None:
        """Propagate outputs in dependency order (during initialization mode, every mode)."""
        self.ordered(t)

    def start_stepping(self, t: float) -> None:
        """The exchange right after initialization (every instance is due at the start)."""
        self.exchanges[0](t)

    def step(self, k: int, t: float, t_next: float) -> None:
        """Communication step ``k``: step the instances due at ``t``, exchange at ``t_next``."""
        raise NotImplementedError

    def free(self) -> None:
        """Release what the algorithm holds in the FMUs (saved states)."""


class Jacobi(CouplingAlgorithm):
    """Every due FMU steps on inputs held from the step's start, then the ordered exchange
    (optionally with continuous inputs extrapolated linearly to the step's midpoint).

    Each phase's doSteps and the next phase's exchange are one compiled function; at one
    rate without extrapolation that function is the step itself (``step(k, t, t_next)``,
    no Python layer between the master's loop and the FMI calls).
    """

    mode = "exact"
    extrapolates = True

    def __init__(self, execution: Execution, plan: ExchangePlan, options: Options,
                 step: float, start_time: float = 0.0) -> None:
        super().__init__(execution, plan, options, step, start_time)
        self.extrapolator = (Extrapolator(self, plan) if options.extrapolation else None)
        period = plan.period
        if period == 1:
            self.steps = [self.compile_step(plan.phase(0), self.phase_exchange(0), False)]
        else:
            self.steps = self.per_phase(lambda k: self.compile_step(
                plan.phase(k), self.phase_exchange((k + 1) % period), True))
        if self.extrapolator is None and period == 1:
            self.step = self.steps[0]  # type: ignore[method-assign,assignment]

    def start_stepping(self, t: float) -> None:
        super().start_stepping(t)
        if self.extrapolator is not None:
            self.extrapolator.record(0, t)

    def step(self, k: int, t: float, t_next: float) -> None:
        ex = self.extrapolator
        if ex is not None:
            ex.extrapolate(k, t)
        self.steps[k % self.plan.period](k, t, t_next)
        if ex is not None:
            ex.record(k + 1, t_next)


class Delayed(Jacobi):
    """libcosim's fixed-step algorithm: step all, then read every output and set every
    input, so a direct feedthrough sees its input one step late."""

    mode = "delayed"

    def phase_exchange(self, k: int) -> Sequence[Action]:
        return self.plan.phase(k).delayed


class Extrapolator:
    """Linear extrapolation of continuous inputs from continuous, not held, outputs.

    An input is held over its FMU's step, so it is set to the extrapolated value at the
    step's midpoint, u(t_s) + (u(t_s) - u(t_s - H_s)) / H_s * (t + H/2 - t_s), from the
    source's last two communication points t_s - H_s, t_s (first point: held): second order
    for smooth signals, against first for the plain hold. Discrete inputs and held outputs
    (the plan's ``held``: sample-and-hold signals and what only passes them on) are never
    extrapolated.
    """

    def __init__(self, algorithm: CouplingAlgorithm, plan: ExchangePlan) -> None:
        vs, m = plan.vs, plan.multiples
        self.h, self.values = algorithm.h, algorithm.values
        targets: dict[str, list[tuple[str, tuple[str, str]]]] = {}
        for (ti, tv), src in sorted(vs.sources.items()):
            if vs.continuous(ti, tv) and src not in plan.held:
                targets.setdefault(ti, []).append((tv, src))
        # source slot -> [last, previous, time of last, points seen]
        self.history: dict[int, list[float]] = {}
        self.calls: list[tuple[_Call, list[int], int]] = []
        for ti, pairs in targets.items():
            (call,) = algorithm.bind(plan.write(ti, [tv for tv, _ in pairs]))  # all Real
            for k in call.slots:
                self.history.setdefault(k, [0.0, 0.0, 0.0, 0])
            self.calls.append((call, [m[src[0]] for _, src in pairs], m[ti]))
        self.source_multiple = {plan.slot[f"{s[0]}.{s[1]}"]: m[s[0]]
                                for pairs in targets.values() for _, s in pairs}

    def record(self, k: int, t: float) -> None:
        """Keep the sources' values at communication point ``k`` (where each is due)."""
        values = self.values
        for slot, hist in self.history.items():
            if k % self.source_multiple[slot] == 0:
                hist[1] = hist[0]
                hist[0] = values[slot]
                hist[2] = t
                hist[3] += 1

    def extrapolate(self, k: int, t: float) -> None:
        """Set every extrapolated input of the instances due at ``k``."""
        h, history = self.h, self.history
        for call, src_mult, mult in self.calls:
            if k % mult:
                continue
            val = call.val
            mid = t + 0.5 * mult * h
            for j, slot in enumerate(call.slots):
                last, prev, t_last, seen = history[slot]
                slope = (last - prev) / (src_mult[j] * h) if seen > 1 else 0.0
                call.put(j, last + slope * (mid - t_last))
            call.slave.fmi2SetReal(call.vr, call.n, val, t)


class GaussSeidel(CouplingAlgorithm):
    """Step the due instances one after another in the system's order; each is given the
    outputs of those already stepped (their values at the step's end) before it steps. The
    exchange at the step's end then makes every direct feedthrough consistent. A slower
    instance's end values wait for its own exchange."""

    mode = "gauss-seidel"

    def __init__(self, execution: Execution, plan: ExchangePlan, options: Options,
                 step: float, start_time: float = 0.0) -> None:
        super().__init__(execution, plan, options, step, start_time)
        vs, m = plan.vs, plan.multiples
        self.sequences: list[list[tuple[Callable[[float], None], Slave, int,
                                        Callable[[float], None]]]] = []
        for p in range(plan.period):
            seq = []
            for inst in vs.system.instances:
                name = inst.name
                if p % m[name]:
                    continue
                inputs = vs.connected_inputs(name)
                outputs = [v.name for v in vs.outputs(name)]
                sets = plan.write(name, inputs) if inputs else []
                gets = plan.read(name, outputs) if outputs and m[name] == 1 else []
                seq.append((self.compile(sets), execution.slaves[name], m[name],
                            self.compile(gets)))
            self.sequences.append(seq)

    def step(self, k: int, t: float, t_next: float) -> None:
        h, start = self.h, self.start
        for sets, slave, mult, gets in self.sequences[k % self.plan.period]:
            sets(t)
            slave.fmi2DoStep(t, step_size(start, h, k, mult, t))
            gets(t_next)
        self.exchanges[(k + 1) % self.plan.period](t_next)


class Iterative(CouplingAlgorithm):
    """Re-take each step from the saved FMU states until the end values converge.

    Iteration 0 holds the inputs at their values at t (as Jacobi); iteration i holds each
    continuous input from a continuous, not held source at the mean of the source's value
    at t and its end value from iteration i-1 (trapezoidal: second order), any other input
    at its value at t. Multi-rate: only instances at the master's step are re-taken; a
    slower one steps once per its own step on inputs held from its start.
    """

    mode = "iterative"

    @classmethod
    def check(cls, plan: ExchangePlan) -> None:
        """Every instance at the master's step is re-taken from a saved FMU state."""
        vs = plan.vs
        for inst in vs.system.instances:
            if plan.multiples[inst.name] == 1 and not vs.can_get_and_set_state(inst.name):
                raise OptionError(
                    f"mode 'iterative' re-takes each step from saved FMU states, but instance "
                    f"{inst.name!r} ({inst.fmu_path(vs.system.fmu_dir).name}) declares "
                    f"canGetAndSetFMUstate=\"false\"; use 'exact' or 'gauss-seidel'")

    def __init__(self, execution: Execution, plan: ExchangePlan, options: Options,
                 step: float, start_time: float = 0.0) -> None:
        super().__init__(execution, plan, options, step, start_time)
        vs, m = plan.vs, plan.multiples
        n = len(plan.names)
        self.v0, self.v_prev, self.v_diff, self.v_tol = (np.empty(n) for _ in range(4))
        self.v_ok = np.empty(n, dtype=bool)
        fast = [i.name for i in vs.system.instances if m[i.name] == 1]
        self.states = [(execution.slaves[i], f2.fmi2FMUstate()) for i in fast]
        self.slow = [[(execution.slaves[i.name], m[i.name]) for i in vs.system.instances
                      if m[i.name] > 1 and p % m[i.name] == 0] for p in range(plan.period)]
        self.held: list[tuple[_Call, list[bool]]] = []
        for ti in fast:
            for action in plan.write(ti, vs.connected_inputs(ti)):
                mean = [src not in plan.held and vs.continuous(ti, tv) and m[src[0]] == 1
                        for tv, src in zip(action.variables, action.sources)]
                self.held.append((self._bind(action), mean))

    def step(self, k: int, t: float, t_next: float) -> None:
        h, view, o = t_next - t, self.view, self.options
        exchange = self.exchanges[(k + 1) % self.plan.period]
        np.copyto(self.v0, view)
        for s, state in self.states:  # a fresh copy each step (FMI 2.0 leaves reuse optional)
            if state:
                s.fmi2FreeFMUstate(state, t)
                state.value = None
            s.fmi2GetFMUstate(state, t)
        for s, mult in self.slow[k % self.plan.period]:
            s.fmi2DoStep(t, step_size(self.start, self.h, k, mult, t))
        for s, _ in self.states:
            s.fmi2DoStep(t, h)
        exchange(t_next)
        v0, values = self.v0, self.values
        for it in range(1, o.max_iterations + 1):
            np.copyto(self.v_prev, view)
            for s, state in self.states:
                s.fmi2SetFMUstate(state, t)
            for call, mean in self.held:
                for j, slot in enumerate(call.slots):
                    call.put(j, 0.5 * (v0[slot] + values[slot]) if mean[j] else v0[slot])
                call.fmi(call.vr, call.n, call.val, t)
            for s, _ in self.states:
                s.fmi2DoStep(t, h)
            exchange(t_next)
            np.subtract(view, self.v_prev, out=self.v_diff)
            np.abs(self.v_diff, out=self.v_diff)
            np.abs(view, out=self.v_tol)
            self.v_tol *= o.tolerance
            self.v_tol += o.tolerance
            if np.less_equal(self.v_diff, self.v_tol, out=self.v_ok).all():
                self.iterations += it
                return
        worst = int(np.argmax(self.v_diff - self.v_tol))
        raise ConvergenceError("iterative step", [self.plan.names[worst]], t, o.max_iterations,
                               float(self.v_diff[worst]), o.tolerance)

    def free(self) -> None:
        """Release the saved FMU states."""
        for s, state in self.states:
            if state and s.fmu is not None and not s.failed and not s.fatal:
                s.fmi2FreeFMUstate(state, 0.0)
                state.value = None


ALGORITHMS: dict[str, type[CouplingAlgorithm]] = {
    cls.mode: cls for cls in (Jacobi, Delayed, GaussSeidel, Iterative)}
MODES = tuple(ALGORITHMS)  # the coupling modes, by name (and ALIASES)


def algorithm_for(execution: Execution, plan: ExchangePlan, options: Options, step: float,
                  start_time: float = 0.0) -> CouplingAlgorithm:
    """The coupling algorithm of ``options.mode`` over ``plan``."""
    return ALGORITHMS[options.mode](execution, plan, options, step, start_time)
