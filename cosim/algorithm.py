"""Coupling algorithms: how values are exchanged at a communication point, and how FMUs step.

Exchange at a communication point:

- ``exact`` (default; alias ``jacobi``): the set/get calls follow a topological order of the
  variable-level feedthrough graph (output -> connected input, input -> the outputs that
  depend on it directly, from ModelStructure). An output with direct feedthrough is read
  only after every input it depends on has been set, so a sampled loop gets no artificial
  one-step delay. Then every FMU steps on inputs held from the step's start (Jacobi).
- ``delayed``: get every output, then set every input (libcosim's fixed-step algorithm: step
  all, then transfer), so a direct feedthrough sees its input one step late.
- ``gauss-seidel``: the FMUs step one after another in the system's order, each on the end
  values of those already stepped; then the exact exchange.
- ``iterative``: each step is re-taken from the saved FMU states with trapezoidal held inputs
  until the step's end values converge (strong coupling).

An algebraic loop (a strongly connected group of outputs through direct dependencies) is an
error naming its variables, or (``algebraic_loops="iterate"`` or ``"aitken"``) solved at
every communication point by fixed-point iteration of set/get. Instances may run at their own
step (multi-rate, Jacobi modes), and continuous inputs may be extrapolated linearly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from math import gcd
from typing import Any

import numpy as np
from fmpy import fmi2 as f2

from .errors import ConvergenceError, OptionError, TopologyError
from .execution import Execution, Slave
from .system import ValidatedSystem

MODES = ("exact", "delayed", "gauss-seidel", "iterative")
ALIASES = {"jacobi": "exact"}
LOOP_SOLVERS = ("error", "iterate", "aitken")

Node = tuple[str, str, str]  # ("out" | "in", instance, variable)
Var = tuple[str, str]  # (instance, variable)
Action = tuple[str, str, Any]  # ("set" | "get", instance, [variables]) or ("loop", label, Loop)


@dataclass(frozen=True)
class Loop:
    """An algebraic loop: one pass of ``body`` (set/get actions) maps the tear variables'
    values to new ones; the loop is solved when they are a fixed point."""

    label: str
    body: tuple[Action, ...]
    tear: tuple[Var, ...]


def feedthrough_graph(vs: ValidatedSystem) -> dict[Node, list[Node]]:
    """Edges of the variable-level dependency graph at one communication point."""
    graph: dict[Node, list[Node]] = {}
    for inst in vs.system.instances:
        deps = vs.direct_dependencies(inst.name)
        for out in deps:
            graph.setdefault(("out", inst.name, out), [])
    for (ti, tv), (si, sv) in vs.sources.items():
        graph[("out", si, sv)].append(("in", ti, tv))
        successors = graph.setdefault(("in", ti, tv), [])
        for out, inputs in vs.direct_dependencies(ti).items():
            if tv in inputs:
                successors.append(("out", ti, out))
    return graph


def _find_cycle(graph: dict[Node, list[Node]], nodes: set[Node]) -> list[Node]:
    """One cycle among ``nodes`` (Kahn's leftovers: cycles and what lies downstream of them)."""
    nodes = set(nodes)
    while True:  # prune nodes with no successor left: they are downstream, not on a cycle
        dead = {n for n in nodes if not any(m in nodes for m in graph[n])}
        if not dead:
            break
        nodes -= dead
    start = min(nodes)
    path, index = [], {}
    node = start
    while node not in index:
        index[node] = len(path)
        path.append(node)
        node = min(n for n in graph[node] if n in nodes)
    return path[index[node]:] + [node]


def _feeds(vs: ValidatedSystem, members: dict[str, list[str]], inst: str) -> int:
    """How many inputs of the other ``members`` the outputs of ``inst`` feed."""
    outs = {(inst, v) for v in members[inst]}
    return sum(1 for (ti, _), src in vs.sources.items()
               if src in outs and ti in members and ti != inst)


def _strong_components(graph: dict[Node, list[Node]]) -> list[list[Node]]:
    """Tarjan's strongly connected components, iteratively (sinks first)."""
    index: dict[Node, int] = {}
    low: dict[Node, int] = {}
    on_stack: set[Node] = set()
    stack: list[Node] = []
    out: list[list[Node]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, successors = work[-1]
            for m in successors:
                if m not in index:
                    index[m] = low[m] = len(index)
                    stack.append(m)
                    on_stack.add(m)
                    work.append((m, iter(sorted(graph[m]))))
                    break
                if m in on_stack:
                    low[node] = min(low[node], index[m])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    comp = []
                    while True:
                        m = stack.pop()
                        on_stack.discard(m)
                        comp.append(m)
                        if m == node:
                            break
                    out.append(sorted(comp))
    return out


def output_graph(vs: ValidatedSystem) -> dict[Var, list[Var]]:
    """Output A -> output B when A feeds an input that B depends on directly."""
    graph: dict[Var, list[Var]] = {}
    for inst in vs.system.instances:
        for out, inputs in vs.direct_dependencies(inst.name).items():
            graph.setdefault((inst.name, out), [])
            for i in inputs:
                if (inst.name, i) in vs.sources:
                    graph.setdefault(vs.sources[(inst.name, i)], []).append((inst.name, out))
    return graph


def algebraic_loops(vs: ValidatedSystem) -> list[list[Var]]:
    """The algebraic loops: strongly connected groups of outputs through direct dependencies."""
    graph = output_graph(vs)
    return sorted(c for c in _strong_components(graph)
                  if len(c) > 1 or c[0] in graph[c[0]])


def _loop_sequence(loop: list[Var], graph: dict[Var, list[Var]]
                   ) -> tuple[list[Var], list[Var]]:
    """The loop's outputs in evaluation order (tear variables last), and the tear variables.

    Tear variables are chosen greedily (the output with most in x out edges in what is
    still cyclic, until no cycle is left); with them fixed the others follow in dependency
    order, so one pass of the body is x_tear -> g(x_tear) (Gauss-Seidel within the loop,
    and a fixed point in the tear variables only: a scalar one for a single loop).
    """
    members = set(loop)
    succ = {v: [w for w in graph[v] if w in members] for v in loop}
    tear: list[Var] = []
    while True:
        core = members - set(tear)
        while True:  # prune what has no predecessor or no successor left: not on a cycle
            pred = {v: [u for u in core if v in succ[u]] for v in core}
            dead = {v for v in core if not pred[v] or not any(w in core for w in succ[v])}
            if not dead:
                break
            core -= dead
        if not core:
            break
        tear.append(max(sorted(core), key=lambda v: len(pred[v]) * sum(w in core
                                                                        for w in succ[v])))
    rest = members - set(tear)
    order: list[Var] = []
    while rest:  # acyclic once the tear variables are removed
        ready = sorted(v for v in rest if not any(v in succ[u] for u in rest))
        order += ready
        rest -= set(ready)
    return order + sorted(tear), sorted(tear)


def held_outputs(vs: ValidatedSystem) -> set[Var]:
    """Outputs that are piecewise constant between communication points: declared discrete,
    or with direct dependencies that all come from held outputs or unconnected inputs (a
    saturation or a sum of sampled signals). Holding them is exact; extrapolating them would
    not be. An FMU with a state behind such an output is held too: conservative (first order
    instead of second), never wrong."""
    held = {(i.name, v.name) for i in vs.system.instances for v in vs.outputs(i.name)
            if not vs.continuous(i.name, v.name)}
    deps = {i.name: vs.direct_dependencies(i.name) for i in vs.system.instances}
    changed = True
    while changed:
        changed = False
        for inst, outs in deps.items():
            for out, inputs in outs.items():
                if (inst, out) in held or not inputs:
                    continue
                if all((inst, u) not in vs.sources or vs.sources[(inst, u)] in held
                       for u in inputs):
                    held.add((inst, out))
                    changed = True
    return held


def _cycle_message(vs: ValidatedSystem) -> str:
    graph = feedthrough_graph(vs)
    cycle = _find_cycle(graph, set(graph))
    return " -> ".join(f"{i}.{v}" for _, i, v in cycle)


def exchange_order(vs: ValidatedSystem, solve_loops: bool = False) -> list[Action]:
    """Batched exchange actions ``(kind, instance, variables)`` in dependency order.

    Outputs are read in waves of the output-level dependency graph (an output waits for the
    outputs feeding the inputs it depends on directly). Each input is set as late as its
    instance allows: just before a read of that instance, together with every other input
    of it whose source is already read, or at the end. Within a wave, an instance whose
    outputs feed another member of the wave is read first, so their inputs merge into one
    fmi2SetReal.

    An algebraic loop is a TopologyError naming its variables, unless ``solve_loops``: then
    each loop is one action ``("loop", label, Loop)`` whose body (set the loop's inputs,
    read its outputs, tear variables last) the algorithm repeats until a fixed point.
    """
    graph = output_graph(vs)
    comps = _strong_components(graph)  # sinks first: reversed, it is a topological order
    loops = [c for c in comps if len(c) > 1 or c[0] in graph[c[0]]]
    if loops and not solve_loops:
        raise TopologyError(
            f"algebraic loop (cycle of direct dependencies): {_cycle_message(vs)}; break it "
            f"with a state or a delay, or let the master iterate (algebraic_loops='iterate')")
    comp_of = {v: j for j, c in enumerate(comps) for v in c}
    level: dict[Var, int] = {}
    for j in reversed(range(len(comps))):
        preds = [level[a] for a, succ in graph.items() for b in succ
                 if comp_of[b] == j and comp_of[a] != j]
        for v in comps[j]:
            level[v] = 1 + max(preds, default=-1)
    in_loop = {v: tuple(c) for c in loops for v in c}

    pending = {i.name: vs.connected_inputs(i.name) for i in vs.system.instances}
    read: set[Var] = set()
    actions: list[Action] = []

    def set_ready(inst: str) -> None:
        ready_inputs = [v for v in pending[inst] if vs.sources[(inst, v)] in read]
        if ready_inputs:
            actions.append(("set", inst, sorted(ready_inputs)))
            pending[inst] = [v for v in pending[inst] if v not in ready_inputs]

    for wave in range(1 + max(level.values(), default=-1)):
        members: dict[str, list[str]] = {}
        for (inst, var), lv in level.items():
            if lv == wave and (inst, var) not in in_loop:
                members.setdefault(inst, []).append(var)
        for inst in sorted(members, key=lambda n: (-_feeds(vs, members, n), n)):
            set_ready(inst)
            actions.append(("get", inst, sorted(members[inst])))
            read.update((inst, v) for v in members[inst])
        for loop in loops:
            if level[loop[0]] != wave:
                continue
            insts = sorted({i for i, _ in loop})
            for inst in insts:
                set_ready(inst)
            body: list[Action] = []
            sequence, tear = _loop_sequence(loop, graph)
            for inst, var in sequence:
                deps = vs.direct_dependencies(inst)[var]
                inner = sorted(v for v in deps if (inst, v) in vs.sources
                               and vs.sources[(inst, v)] in loop)
                if inner:
                    body.append(("set", inst, inner))
                body.append(("get", inst, [var]))
            done = {(i, v) for kind, i, vars_ in body if kind == "set" for v in vars_}
            for inst in insts:
                pending[inst] = [v for v in pending[inst] if (inst, v) not in done]
            read.update(loop)
            label = " -> ".join(f"{i}.{v}" for i, v in loop)
            actions.append(("loop", label, Loop(label, tuple(body), tuple(tear))))
    for inst, inputs in pending.items():
        if inputs:
            actions.append(("set", inst, sorted(inputs)))
    return actions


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


@dataclass
class _Call:
    """One preallocated fmi2SetReal/fmi2GetReal call and the buffer slots it uses.

    A loop action is a ``_Call`` with ``loop`` set (its body, slots and solver).
    """

    slave: Slave | None
    is_set: bool
    vr: Any
    val: Any
    n: int
    slots: tuple[int, ...]
    loop: _Loop | None = None


@dataclass
class _Loop:
    label: str
    body: list[_Call]
    slots: np.ndarray
    x: np.ndarray
    solver: FixedPoint
    evaluate: Callable[[np.ndarray, np.ndarray], None] | None = None


@dataclass(frozen=True)
class Options:
    """Coupling options of ``FixedStepAlgorithm`` (see ``cosim.master.simulate``)."""

    mode: str = "exact"
    algebraic_loops: str = "error"
    tolerance: float = 1e-10
    max_iterations: int = 100
    extrapolation: int = 0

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
        if self.extrapolation and mode not in ("exact", "delayed"):
            raise OptionError(f"input extrapolation applies to the Jacobi modes (exact, "
                             f"delayed), not to {mode!r}")
        if not (self.tolerance > 0 and self.max_iterations >= 1):
            raise OptionError("tolerance must be > 0 and max_iterations >= 1")


def rate_multiples(vs: ValidatedSystem, step: float) -> dict[str, int]:
    """Each instance's step as a whole multiple of the master's ``step``."""
    out = {}
    for inst in vs.system.instances:
        H = step if inst.step is None else inst.step
        m = round(H / step)
        if m < 1 or abs(m * step - H) > 1e-9 * H:
            raise TopologyError(f"instance {inst.name!r}: step {H!r} s is not a whole multiple "
                                f"of the communication step {step!r} s")
        out[inst.name] = m
    return out


class FixedStepAlgorithm:
    """Exchange and step on a fixed grid: Jacobi (``exact``, ``delayed``), ``gauss-seidel``
    or ``iterative`` step coupling; multi-rate, algebraic loops, input extrapolation.

    ``values`` is one ctypes buffer holding every output of every instance; ``slot`` maps
    ``"instance.output"`` to its index there. ``advance(k, t, t_next)`` performs
    communication step ``k``: step the FMUs due at ``t``, then exchange at ``t_next``.
    """

    def __init__(self, execution: Execution, options: Options | str = "exact",
                 step: float = 1.0, start_time: float = 0.0) -> None:
        opts = Options(mode=options) if isinstance(options, str) else options
        self.options = opts
        self.mode = opts.mode
        self.execution = execution
        self.h, self.start = step, start_time
        vs = execution.vs
        self.names = [f"{i.name}.{v.name}" for i in vs.system.instances for v in vs.outputs(i.name)]
        self.units = [vs.unit(*n.split(".", 1)) for n in self.names]
        self.slot = {n: k for k, n in enumerate(self.names)}
        _, self.values = execution.buffers(len(self.names))
        self.view = np.frombuffer(self.values, dtype=np.float64)
        self.iterations = 0  # loop and step iterations, summed over the run
        self.multiples = rate_multiples(vs, step)
        solve = opts.algebraic_loops != "error"
        ordered = exchange_order(vs, solve_loops=solve)
        self.ordered = [self._call(*a) for a in ordered]
        gets = [("get", i.name, [v.name for v in vs.outputs(i.name)])
                for i in vs.system.instances if vs.outputs(i.name)]
        sets: dict[str, list[str]] = {}
        for ti, tv in vs.sources:
            sets.setdefault(ti, []).append(tv)
        delayed = [("get", *g[1:]) for g in gets] + [("set", i, v) for i, v in sets.items()]
        self.delayed = [self._call(*a) for a in delayed]
        self.slaves = list(execution.slaves.values())
        self.exchange_calls = self.ordered if self.mode != "delayed" else self.delayed
        self.period = 1
        for m in self.multiples.values():
            self.period = self.period * m // gcd(self.period, m)
        if self.period > 1:
            self._setup_multirate(ordered if self.mode != "delayed" else delayed)
        self._setup_extrapolation()
        jacobi = self._advance_jacobi_extrapolated if self.extrapolated else self._advance_jacobi
        self.advance = {"exact": jacobi, "delayed": jacobi,
                        "gauss-seidel": self._advance_gauss_seidel,
                        "iterative": self._advance_iterative}[self.mode]
        if self.period > 1 and self.mode in ("exact", "delayed"):
            self.advance = self._advance_multirate
        if self.mode == "gauss-seidel":
            self._setup_gauss_seidel()
        if self.mode == "iterative":
            self._setup_iterative()

    # --- preallocated calls ---------------------------------------------------------------
    def _call(self, kind: str, inst: str, variables: list) -> _Call:
        if kind == "loop":
            return self._loop_call(inst, variables)
        vs = self.execution.vs
        vr, val = self.execution.buffers(len(variables))
        slots = []
        for j, var in enumerate(variables):
            vr[j] = vs.variables[inst][var].valueReference
            src = (inst, var) if kind == "get" else vs.sources[(inst, var)]
            slots.append(self.slot[f"{src[0]}.{src[1]}"])
        return _Call(self.execution.slaves[inst], kind == "set", vr, val, len(variables),
                     tuple(slots))

    def _loop_call(self, label: str, spec: Loop) -> _Call:
        calls = [self._call(*a) for a in spec.body]
        slots = np.array([self.slot[f"{i}.{v}"] for i, v in spec.tear])
        o = self.options
        loop = _Loop(label, calls, slots, np.empty(len(slots)),
                     FixedPoint(len(slots), o.tolerance, o.max_iterations,
                                o.algebraic_loops == "aitken"))
        view = self.view

        def evaluate(x: np.ndarray, out: np.ndarray) -> None:
            view[slots] = x
            self._run(calls, self._t)
            np.take(view, slots, out=out)

        loop.evaluate = evaluate
        return _Call(None, False, None, None, 0, (), loop)

    def _solve(self, loop: _Loop, t: float) -> None:
        self._t = t
        np.take(self.view, loop.slots, out=loop.x)
        it = loop.solver.solve(loop.evaluate, loop.x)
        if it < 0:
            raise ConvergenceError(f"algebraic loop ({self.options.algebraic_loops})",
                                   loop.label.split(" -> "), t, loop.solver.max_iterations,
                                   loop.solver.residual, loop.solver.tolerance)
        self.iterations += it

    def _run(self, calls: list[_Call], t: float) -> None:
        values = self.values
        for c in calls:
            val = c.val
            if c.is_set:
                for j, k in enumerate(c.slots):
                    val[j] = values[k]
                c.slave.fmi2SetReal(c.vr, c.n, val, t)
            elif c.loop is None:
                c.slave.fmi2GetReal(c.vr, c.n, val, t)
                for j, k in enumerate(c.slots):
                    values[k] = val[j]
            else:
                self._solve(c.loop, t)

    # --- the phases of a run --------------------------------------------------------------
    def initialize(self, t: float) -> None:
        """Propagate outputs in dependency order (during initialization mode, in all modes)."""
        self._run(self.ordered, t)

    def exchange(self, t: float) -> None:
        self._run(self.exchange_calls, t)

    def start_stepping(self, t: float) -> None:
        """The exchange right after initialization (every instance is due at the start)."""
        self.exchange(t)
        if self.extrapolated:
            self._record_history(0, t)

    def _advance_jacobi(self, k: int, t: float, t_next: float) -> None:
        h = t_next - t
        for s in self.slaves:
            s.fmi2DoStep(t, h)
        self._run(self.exchange_calls, t_next)

    def _advance_jacobi_extrapolated(self, k: int, t: float, t_next: float) -> None:
        self._extrapolate(k, t)
        self._advance_jacobi(k, t, t_next)
        self._record_history(k + 1, t_next)

    # --- multi-rate -----------------------------------------------------------------------
    def _setup_multirate(self, actions: list[Action]) -> None:
        """Per phase of the common period: the exchange of the due instances and the steppers.

        An instance of multiple m is due at every m-th point: its inputs are set and its
        outputs read only there, so between its steps it holds its outputs and others hold
        its inputs (zero-order hold).
        """
        m = self.multiples
        for kind, label, spec in actions:
            if kind == "loop":
                rates = {m[i] for _, i, _ in spec.body}
                if len(rates) > 1:
                    raise TopologyError(f"algebraic loop {label}: its instances run at "
                                        f"different steps")
        if self.period > 100_000:
            raise TopologyError(f"instance steps {m} have a common period of {self.period} "
                                f"master steps: choose commensurate steps")
        patterns: dict[tuple[str, ...], tuple[list[_Call], list[tuple[Slave, int]]]] = {}
        self.phases = []
        for p in range(self.period):
            due = tuple(n for n, mult in m.items() if p % mult == 0)
            if due not in patterns:
                calls = [self._call(kind, i, v) for kind, i, v in actions
                         if (i if kind != "loop" else v.body[0][1]) in due]
                steppers = [(self.execution.slaves[n], m[n]) for n in due]
                patterns[due] = (calls, steppers)
            self.phases.append(patterns[due])

    def _advance_multirate(self, k: int, t: float, t_next: float) -> None:
        if self.extrapolated:
            self._extrapolate(k, t)
        h, start = self.h, self.start
        for s, mult in self.phases[k % self.period][1]:
            s.fmi2DoStep(t, start + (k + mult) * h - t)
        self._run(self.phases[(k + 1) % self.period][0], t_next)
        if self.extrapolated:
            self._record_history(k + 1, t_next)

    # --- input extrapolation --------------------------------------------------------------
    def _setup_extrapolation(self) -> None:
        """Linear extrapolation of continuous inputs from continuous, not held, outputs.

        An input is held over its FMU's step, so it is set to the extrapolated value at the
        step's midpoint, u(t_s) + (u(t_s) - u(t_s - H_s)) / H_s * (t + H/2 - t_s), from the
        source's last two communication points t_s - H_s, t_s (first point: held): second
        order for smooth signals, against first for the plain hold. Discrete inputs and held
        outputs (``held_outputs``: sample-and-hold signals and what only passes them on) are
        never extrapolated.
        """
        self.extrapolated: list[tuple[_Call, list[int], list[int]]] = []
        if not self.options.extrapolation:
            return
        vs, m = self.execution.vs, self.multiples
        held = held_outputs(vs)
        targets: dict[str, list[tuple[str, tuple[str, str]]]] = {}
        for (ti, tv), src in sorted(vs.sources.items()):
            if vs.continuous(ti, tv) and src not in held:
                targets.setdefault(ti, []).append((tv, src))
        self.history = {}  # source slot -> [last, previous, time of last, points seen]
        for ti, pairs in targets.items():
            call = self._call("set", ti, [tv for tv, _ in pairs])
            for k in call.slots:
                self.history.setdefault(k, [0.0, 0.0, 0.0, 0])
            src_mult = [m[src[0]] for _, src in pairs]
            self.extrapolated.append((call, src_mult, [m[ti]]))
        self.source_multiple = {self.slot[f"{s[0]}.{s[1]}"]: m[s[0]]
                                for pairs in targets.values() for _, s in pairs}

    def _record_history(self, k: int, t: float) -> None:
        values = self.values
        for slot, hist in self.history.items():
            if k % self.source_multiple[slot] == 0:
                hist[1] = hist[0]
                hist[0] = values[slot]
                hist[2] = t
                hist[3] += 1

    def _extrapolate(self, k: int, t: float) -> None:
        h, history = self.h, self.history
        for call, src_mult, (mult,) in self.extrapolated:
            if k % mult:
                continue
            val = call.val
            mid = t + 0.5 * mult * h
            for j, slot in enumerate(call.slots):
                last, prev, t_last, seen = history[slot]
                slope = (last - prev) / (src_mult[j] * h) if seen > 1 else 0.0
                val[j] = last + slope * (mid - t_last)
            call.slave.fmi2SetReal(call.vr, call.n, val, t)

    # --- Gauss-Seidel ---------------------------------------------------------------------
    def _setup_gauss_seidel(self) -> None:
        """Step the due instances one after another in the system's order; each is given
        the outputs of those already stepped (their values at the step's end) before it
        steps. The exchange at the step's end then makes every direct feedthrough
        consistent."""
        vs, m = self.execution.vs, self.multiples
        self.sequences = []
        for p in range(self.period):
            seq = []
            for inst in vs.system.instances:
                if p % m[inst.name]:
                    continue
                inputs = vs.connected_inputs(inst.name)
                outputs = [v.name for v in vs.outputs(inst.name)]
                seq.append(([self._call("set", inst.name, inputs)] if inputs else [],
                            self.execution.slaves[inst.name], m[inst.name],
                            # a slower instance's end values wait for its own exchange
                            [self._call("get", inst.name, outputs)]
                            if outputs and m[inst.name] == 1 else []))
            self.sequences.append(seq)

    def _exchange_calls(self, k: int) -> list[_Call]:
        """The exchange at communication point ``k`` (the due instances' part if multi-rate)."""
        return self.phases[k % self.period][0] if self.period > 1 else self.ordered

    def _advance_gauss_seidel(self, k: int, t: float, t_next: float) -> None:
        h, start = self.h, self.start
        for sets, slave, mult, gets in self.sequences[k % self.period]:
            self._run(sets, t)
            slave.fmi2DoStep(t, start + (k + mult) * h - t)
            self._run(gets, t_next)
        self._run(self._exchange_calls(k + 1), t_next)

    # --- iterative step coupling ----------------------------------------------------------
    def _setup_iterative(self) -> None:
        """Re-take each step from the saved FMU states until the end values converge.

        Iteration 0 holds the inputs at their values at t (as Jacobi); iteration i holds
        each continuous input from a continuous, not held source at the mean of the
        source's value at t and its end value from iteration i-1 (trapezoidal: second
        order), any other input at its value at t. Multi-rate: only instances at the
        master's step are re-taken; a slower one steps once per its own step on inputs held
        from its start.
        """
        vs, m = self.execution.vs, self.multiples
        n = len(self.names)
        self.v0, self.v_prev, self.v_diff, self.v_tol = (np.empty(n) for _ in range(4))
        self.v_ok = np.empty(n, dtype=bool)
        fast = [i.name for i in vs.system.instances if m[i.name] == 1]
        held = held_outputs(vs)
        self.states = [(self.execution.slaves[i], f2.fmi2FMUstate()) for i in fast]
        self.slow = [[(self.execution.slaves[i.name], m[i.name]) for i in vs.system.instances
                      if m[i.name] > 1 and p % m[i.name] == 0] for p in range(self.period)]
        self.held = []
        for ti in fast:
            inputs = vs.connected_inputs(ti)
            if not inputs:
                continue
            call = self._call("set", ti, inputs)
            mean = [vs.sources[(ti, tv)] not in held and vs.continuous(ti, tv)
                    and m[vs.sources[(ti, tv)][0]] == 1 for tv in inputs]
            self.held.append((call, mean))

    def _advance_iterative(self, k: int, t: float, t_next: float) -> None:
        h, view, o = t_next - t, self.view, self.options
        exchange = self._exchange_calls(k + 1)
        np.copyto(self.v0, view)
        for s, state in self.states:  # a fresh copy each step (FMI 2.0 leaves reuse optional)
            if state:
                s.fmi2FreeFMUstate(state, t)
                state.value = None
            s.fmi2GetFMUstate(state, t)
        for s, mult in self.slow[k % self.period]:
            s.fmi2DoStep(t, self.start + (k + mult) * self.h - t)
        for s, _ in self.states:
            s.fmi2DoStep(t, h)
        self._run(exchange, t_next)
        v0, values = self.v0, self.values
        for it in range(1, o.max_iterations + 1):
            np.copyto(self.v_prev, view)
            for s, state in self.states:
                s.fmi2SetFMUstate(state, t)
            for call, mean in self.held:
                val = call.val
                for j, slot in enumerate(call.slots):
                    val[j] = 0.5 * (v0[slot] + values[slot]) if mean[j] else v0[slot]
                call.slave.fmi2SetReal(call.vr, call.n, val, t)
            for s, _ in self.states:
                s.fmi2DoStep(t, h)
            self._run(exchange, t_next)
            np.subtract(view, self.v_prev, out=self.v_diff)
            np.abs(self.v_diff, out=self.v_diff)
            np.abs(view, out=self.v_tol)
            self.v_tol *= o.tolerance
            self.v_tol += o.tolerance
            if np.less_equal(self.v_diff, self.v_tol, out=self.v_ok).all():
                self.iterations += it
                return
        worst = int(np.argmax(self.v_diff - self.v_tol))
        raise ConvergenceError("iterative step", [self.names[worst]], t, o.max_iterations,
                               float(self.v_diff[worst]), o.tolerance)

    def free(self) -> None:
        """Release saved FMU states (iterative mode)."""
        for s, state in getattr(self, "states", []):
            if state and s.fmu is not None and not s.failed and not s.fatal:
                s.fmi2FreeFMUstate(state, 0.0)
                state.value = None
