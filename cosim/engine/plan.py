"""The exchange plan: what is exchanged at a communication point, in which order, as data.

``ExchangePlan.build(vs, step, solve_loops)`` computes once, from a validated system and
before anything is instantiated, everything a coupling algorithm (``cosim.algorithm``) and
the monolithic reference (``cosim.reference``) need to know about the exchange:

- the output slots (every output of every instance, in system order) with names and units;
- each instance's step as a whole multiple of the master's (``multiples``) and the common
  period of the multi-rate pattern;
- the dependency-ordered exchange (``ordered``) and libcosim's get-all-then-set-all exchange
  (``delayed``) as typed actions: ``Get`` (read outputs into slots), ``Set`` (write inputs
  from their sources' slots), ``SolveLoop`` (an algebraic loop: its body and tear variables);
- per phase of the period, the instances due there and their part of both exchanges;
- the held outputs (piecewise constant between communication points: never extrapolated).

Every problem of the topology found here (an algebraic loop the options do not allow, an
instance step that is not a whole multiple of the master's, incommensurate steps) is a
``TopologyError`` naming it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from math import gcd

from ..errors import TopologyError
from .system import EXCHANGED, Transform, ValidatedSystem

Var = tuple[str, str]  # (instance, variable)
Node = tuple[str, str, str]  # ("out" | "in", instance, variable)

MAX_PERIOD = 100_000  # master steps in one multi-rate period


@dataclass(frozen=True)
class Get:
    """Read ``variables`` of ``instance``, all of FMI type ``type`` (one fmi2GetReal,
    fmi2GetInteger or fmi2GetBoolean call), into the output ``slots``."""

    instance: str
    variables: tuple[str, ...]
    value_references: tuple[int, ...]
    slots: tuple[int, ...]
    type: str = "Real"


@dataclass(frozen=True)
class Set:
    """Write ``variables`` of ``instance``, all of FMI type ``type`` (one fmi2Set call),
    from their ``sources``, whose values are in the output ``slots``; ``transforms`` (None:
    all the identity) is what each connection does to its value on the way."""

    instance: str
    variables: tuple[str, ...]
    value_references: tuple[int, ...]
    sources: tuple[Var, ...]
    slots: tuple[int, ...]
    type: str = "Real"
    transforms: tuple[Transform, ...] | None = None


@dataclass(frozen=True)
class SolveLoop:
    """An algebraic loop: one pass of ``body`` maps the tear variables' values (in
    ``tear_slots``) to new ones; the loop is solved when they are a fixed point."""

    label: str
    body: tuple[Get | Set, ...]
    tear: tuple[Var, ...]
    tear_slots: tuple[int, ...]

    @property
    def instances(self) -> tuple[str, ...]:
        return tuple(sorted({a.instance for a in self.body}))


Action = Get | Set | SolveLoop


def action_instances(action: Action) -> tuple[str, ...]:
    """The instances an action calls."""
    return action.instances if isinstance(action, SolveLoop) else (action.instance,)


@dataclass(frozen=True)
class Phase:
    """Phase ``p`` of the multi-rate period: the instances due at communication points
    ``k`` with ``k % period == p`` (they step there, over their own step, and take part in
    the exchange there), and their part of the ordered and of the delayed exchange."""

    due: tuple[str, ...]
    ordered: tuple[Action, ...]
    delayed: tuple[Action, ...]


@dataclass(frozen=True, eq=False)
class ExchangePlan:
    """What is exchanged, in which order, at every phase of the period (see module doc)."""

    vs: ValidatedSystem
    outputs: tuple[Var, ...]
    names: tuple[str, ...]  # "instance.variable" per output slot
    units: tuple[str, ...]
    types: tuple[str, ...]  # FMI type per output slot (the buffer holds every value as a float)
    slot: dict[str, int]
    multiples: dict[str, int]
    period: int
    ordered: tuple[Action, ...]
    delayed: tuple[Action, ...]
    phases: tuple[Phase, ...]
    held: frozenset[Var]
    loops: tuple[SolveLoop, ...]

    @classmethod
    def build(cls, vs: ValidatedSystem, step: float, solve_loops: bool = False
              ) -> ExchangePlan:
        """The plan of ``vs`` at master step ``step`` [s]; loops are solved only if told."""
        outputs = tuple((i.name, v.name) for i in vs.system.instances for v in vs.outputs(i.name))
        names = tuple(f"{i}.{v}" for i, v in outputs)
        slot = {n: k for k, n in enumerate(names)}
        multiples = rate_multiples(vs, step)
        ordered = tuple(exchange_order(vs, slot, solve_loops))
        delayed = tuple(_delayed_order(vs, slot))
        loops = tuple(a for a in ordered if isinstance(a, SolveLoop))
        for loop in loops:
            rates = {multiples[i] for i in loop.instances}
            if len(rates) > 1:
                raise TopologyError(f"algebraic loop {loop.label}: its instances run at "
                                    f"different steps")
        period = 1
        for m in multiples.values():
            period = period * m // gcd(period, m)
        if period > MAX_PERIOD:
            raise TopologyError(f"instance steps {multiples} have a common period of {period} "
                                f"master steps: choose commensurate steps")
        patterns: dict[tuple[str, ...], Phase] = {}
        phases = []
        for p in range(period):
            due = tuple(n for n, m in multiples.items() if p % m == 0)
            if due not in patterns:
                patterns[due] = Phase(due, _due_part(ordered, due), _due_part(delayed, due))
            phases.append(patterns[due])
        units = tuple(vs.unit(i, v) for i, v in outputs)
        types = tuple(vs.type(i, v) for i, v in outputs)
        return cls(vs, outputs, names, units, types, slot, multiples, period, ordered, delayed,
                   tuple(phases), frozenset(held_outputs(vs)), loops)

    def phase(self, k: int) -> Phase:
        """The phase of communication point ``k``."""
        return self.phases[k % self.period]

    def read(self, instance: str, variables: Sequence[str]) -> list[Get]:
        """Actions reading ``variables`` (outputs) of ``instance``, one per FMI type."""
        return _get(self.vs, self.slot, instance, variables)

    def write(self, instance: str, variables: Sequence[str]) -> list[Set]:
        """Actions setting ``variables`` (connected inputs) of ``instance``, one per type."""
        return _set(self.vs, self.slot, instance, variables)


def _due_part(actions: tuple[Action, ...], due: tuple[str, ...]) -> tuple[Action, ...]:
    """The actions of the instances in ``due`` (a loop's instances share one rate)."""
    return tuple(a for a in actions if action_instances(a)[0] in due)


# --- graphs ---------------------------------------------------------------------------------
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
    path: list[Node] = []
    index: dict[Node, int] = {}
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


def strong_components(graph: dict[Var, list[Var]]) -> list[list[Var]]:
    """Tarjan's strongly connected components, iteratively (sinks first)."""
    index: dict[Var, int] = {}
    low: dict[Var, int] = {}
    on_stack: set[Var] = set()
    stack: list[Var] = []
    out: list[list[Var]] = []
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
    return sorted(c for c in strong_components(graph)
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


# --- exchange orders --------------------------------------------------------------------------
def _by_type(vs: ValidatedSystem, inst: str, variables: Sequence[str]
             ) -> list[tuple[str, tuple[str, ...]]]:
    """``variables`` grouped by FMI type (Real, Integer, Boolean), order kept within each."""
    groups = [(t, tuple(v for v in variables if vs.type(inst, v) == t)) for t in EXCHANGED]
    return [(t, names) for t, names in groups if names]


def _get(vs: ValidatedSystem, slot: dict[str, int], inst: str, variables: Sequence[str]
         ) -> list[Get]:
    return [Get(inst, names, tuple(vs.variables[inst][v].valueReference for v in names),
                tuple(slot[f"{inst}.{v}"] for v in names), t)
            for t, names in _by_type(vs, inst, variables)]


def _set(vs: ValidatedSystem, slot: dict[str, int], inst: str, variables: Sequence[str]
         ) -> list[Set]:
    out = []
    for t, names in _by_type(vs, inst, variables):
        sources = tuple(vs.sources[(inst, v)] for v in names)
        transforms = tuple(vs.transform(inst, v) for v in names)
        out.append(Set(inst, names, tuple(vs.variables[inst][v].valueReference for v in names),
                       sources, tuple(slot[f"{si}.{sv}"] for si, sv in sources), t,
                       None if all(x.identity for x in transforms) else transforms))
    return out


def exchange_order(vs: ValidatedSystem, slot: dict[str, int], solve_loops: bool = False
                   ) -> list[Action]:
    """The exchange as batched ``Get`` and ``Set`` actions in dependency order.

    Outputs are read in waves of the output-level dependency graph (an output waits for the
    outputs feeding the inputs it depends on directly). Each input is set as late as its
    instance allows: just before a read of that instance, together with every other input
    of it whose source is already read, or at the end. Within a wave, an instance whose
    outputs feed another member of the wave is read first, so their inputs merge into one
    fmi2Set call.

    An algebraic loop is a TopologyError naming its variables, unless ``solve_loops``: then
    each loop is one ``SolveLoop`` whose body (set the loop's inputs, read its outputs, tear
    variables last) the algorithm repeats until a fixed point.
    """
    graph = output_graph(vs)
    comps = strong_components(graph)  # sinks first: reversed, it is a topological order
    loops = [c for c in comps if len(c) > 1 or c[0] in graph[c[0]]]
    if loops and not solve_loops:
        raise TopologyError(
            f"algebraic loop (cycle of direct dependencies): {_cycle_message(vs)}; break it "
            f"with a state or a delay, or let the master iterate (algebraic_loops='iterate'; "
            f"cosim run --algebraic-loops iterate)")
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
            actions.extend(_set(vs, slot, inst, sorted(ready_inputs)))
            pending[inst] = [v for v in pending[inst] if v not in ready_inputs]

    for wave in range(1 + max(level.values(), default=-1)):
        members: dict[str, list[str]] = {}
        for (inst, var), lv in level.items():
            if lv == wave and (inst, var) not in in_loop:
                members.setdefault(inst, []).append(var)
        for inst in sorted(members, key=lambda n: (-_feeds(vs, members, n), n)):
            set_ready(inst)
            actions += _get(vs, slot, inst, sorted(members[inst]))
            read.update((inst, v) for v in members[inst])
        for loop in loops:
            if level[loop[0]] != wave:
                continue
            insts = sorted({i for i, _ in loop})
            for inst in insts:
                set_ready(inst)
            body: list[Get | Set] = []
            sequence, tear = _loop_sequence(loop, graph)
            for inst, var in sequence:
                deps = vs.direct_dependencies(inst)[var]
                inner = sorted(v for v in deps if (inst, v) in vs.sources
                               and vs.sources[(inst, v)] in loop)
                if inner:
                    body += _set(vs, slot, inst, inner)
                body += _get(vs, slot, inst, [var])
            done = {(a.instance, v) for a in body if isinstance(a, Set) for v in a.variables}
            for inst in insts:
                pending[inst] = [v for v in pending[inst] if (inst, v) not in done]
            read.update(loop)
            label = " -> ".join(f"{i}.{v}" for i, v in loop)
            actions.append(SolveLoop(label, tuple(body), tuple(tear),
                                     tuple(slot[f"{i}.{v}"] for i, v in tear)))
    for inst, inputs in pending.items():
        if inputs:
            actions += _set(vs, slot, inst, sorted(inputs))
    return actions


def _delayed_order(vs: ValidatedSystem, slot: dict[str, int]) -> list[Action]:
    """libcosim's exchange: read every output, then set every connected input."""
    actions: list[Action] = []
    for inst in vs.system.instances:
        actions += _get(vs, slot, inst.name, [v.name for v in vs.outputs(inst.name)])
    sets: dict[str, list[str]] = {}
    for ti, tv in vs.sources:
        sets.setdefault(ti, []).append(tv)
    for target, inputs in sets.items():
        actions += _set(vs, slot, target, inputs)
    return actions
