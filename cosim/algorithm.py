"""Coupling algorithms: how values are exchanged at a communication point.

- ``exact`` (default): the set/get calls follow a topological order of the variable-level
  feedthrough graph (output -> connected input, input -> the outputs that depend on it
  directly, from ModelStructure). An output with direct feedthrough is read only after every
  input it depends on has been set, so a sampled loop gets no artificial one-step delay.
- ``delayed``: get every output, then set every input (libcosim's fixed-step algorithm: step
  all, then transfer), so a direct feedthrough sees its input one step late.

Both then step every FMU over the same communication step. A cycle of direct dependencies is
an error naming its variables (an algebraic loop, solved by the master-algorithm issue).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .execution import Execution, Slave
from .system import TopologyError, ValidatedSystem

MODES = ("exact", "delayed")

Node = tuple[str, str, str]  # ("out" | "in", instance, variable)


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


def exchange_order(vs: ValidatedSystem) -> list[tuple[str, str, list[str]]]:
    """Batched exchange actions ``(kind, instance, variables)`` in dependency order.

    Outputs are read in waves of the output-level dependency graph (an output waits for the
    outputs feeding the inputs it depends on directly). Each input is set as late as its
    instance allows: just before a read of that instance, together with every other input
    of it whose source is already read, or at the end. Within a wave, an instance whose
    outputs feed another member of the wave is read first, so their inputs merge into one
    fmi2SetReal.
    """
    graph = feedthrough_graph(vs)
    indeg = {n: 0 for n in graph}
    for succ in graph.values():
        for n in succ:
            indeg[n] += 1
    order, ready = [], sorted(n for n, d in indeg.items() if d == 0)
    while ready:
        node = ready.pop(0)
        order.append(node)
        for n in graph[node]:
            indeg[n] -= 1
            if indeg[n] == 0:
                ready.append(n)
    if len(order) < len(graph):
        cycle = _find_cycle(graph, set(graph) - set(order))
        names = " -> ".join(f"{i}.{v}" for _, i, v in cycle)
        raise TopologyError(
            f"algebraic loop (cycle of direct dependencies): {names}; "
            f"break it with a state or a delay, or use a master that iterates")

    deps = {i.name: vs.direct_dependencies(i.name) for i in vs.system.instances}
    level: dict[tuple[str, str], int] = {}
    for kind, inst, var in order:  # topological, so sources come first
        if kind == "out":
            feeding = [level[vs.sources[(inst, i)]] for i in deps[inst][var]
                       if (inst, i) in vs.sources]
            level[(inst, var)] = 1 + max(feeding, default=-1)
    pending = {i.name: [tv for (ti, tv) in vs.sources if ti == i.name]
               for i in vs.system.instances}
    read: set[tuple[str, str]] = set()
    actions: list[tuple[str, str, list[str]]] = []
    for wave in range(1 + max(level.values(), default=-1)):
        members: dict[str, list[str]] = {}
        for (inst, var), lv in level.items():
            if lv == wave:
                members.setdefault(inst, []).append(var)

        for inst in sorted(members, key=lambda n: (-_feeds(vs, members, n), n)):
            ready_inputs = [v for v in pending[inst] if vs.sources[(inst, v)] in read]
            if ready_inputs:
                actions.append(("set", inst, sorted(ready_inputs)))
                pending[inst] = [v for v in pending[inst] if v not in ready_inputs]
            actions.append(("get", inst, sorted(members[inst])))
            read.update((inst, v) for v in members[inst])
    for inst, inputs in pending.items():
        if inputs:
            actions.append(("set", inst, sorted(inputs)))
    return actions


@dataclass
class _Call:
    """One preallocated fmi2SetReal/fmi2GetReal call and the buffer slots it uses."""

    slave: Slave
    is_set: bool
    vr: Any
    val: Any
    n: int
    slots: tuple[int, ...]


class FixedStepAlgorithm:
    """Exchange (``exact`` or ``delayed``) then step every FMU, on a fixed step.

    ``values`` is one ctypes buffer holding every output of every instance; ``slot`` maps
    ``"instance.output"`` to its index there.
    """

    def __init__(self, execution: Execution, mode: str = "exact") -> None:
        if mode not in MODES:
            raise ValueError(f"unknown coupling mode {mode!r}; choose from {MODES}")
        self.mode = mode
        self.execution = execution
        vs = execution.vs
        self.names = [f"{i.name}.{v.name}" for i in vs.system.instances for v in vs.outputs(i.name)]
        self.units = [vs.unit(*n.split(".", 1)) for n in self.names]
        self.slot = {n: k for k, n in enumerate(self.names)}
        _, self.values = execution.buffers(len(self.names))
        self.ordered = [self._call(*a) for a in exchange_order(vs)]
        gets = [("get", i.name, [v.name for v in vs.outputs(i.name)])
                for i in vs.system.instances if vs.outputs(i.name)]
        sets: dict[str, list[str]] = {}
        for ti, tv in vs.sources:
            sets.setdefault(ti, []).append(tv)
        self.delayed = [self._call(*g) for g in gets] + [
            self._call("set", i, vars_) for i, vars_ in sets.items()]
        self.slaves = list(execution.slaves.values())

    def _call(self, kind: str, inst: str, variables: list[str]) -> _Call:
        vs = self.execution.vs
        vr, val = self.execution.buffers(len(variables))
        slots = []
        for j, var in enumerate(variables):
            vr[j] = vs.variables[inst][var].valueReference
            src = (inst, var) if kind == "get" else vs.sources[(inst, var)]
            slots.append(self.slot[f"{src[0]}.{src[1]}"])
        return _Call(self.execution.slaves[inst], kind == "set", vr, val, len(variables),
                     tuple(slots))

    def _run(self, calls: list[_Call], t: float) -> None:
        values = self.values
        for c in calls:
            val = c.val
            if c.is_set:
                for j, k in enumerate(c.slots):
                    val[j] = values[k]
                c.slave.fmi2SetReal(c.vr, c.n, val, t)
            else:
                c.slave.fmi2GetReal(c.vr, c.n, val, t)
                for j, k in enumerate(c.slots):
                    values[k] = val[j]

    def initialize(self, t: float) -> None:
        """Propagate outputs in dependency order (during initialization mode, in both modes)."""
        self._run(self.ordered, t)

    def exchange(self, t: float) -> None:
        self._run(self.ordered if self.mode == "exact" else self.delayed, t)

    def step(self, t: float, h: float) -> None:
        for s in self.slaves:
            s.fmi2DoStep(t, h)
