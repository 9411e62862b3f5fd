"""Monolithic reference: the same kernels and connections in one solver run.

The system data that drives the co-simulation is mapped back to the kernels (via the catalog)
and solved without co-simulation coupling:

- sampled kernels (discrete controllers) compute their outputs at the same instants as the
  co-simulation's communication points of their instance (its own ``step`` if multi-rate)
  and hold them; their state advances exactly as in the FMU;
- every other output is evaluated continuously inside the right-hand side, in the same
  dependency order the master uses (so a friction force follows x(t) within the step rather
  than being held);
- an algebraic loop is solved by the same fixed-point iteration as the master's, to a tight
  tolerance, wherever outputs are evaluated;
- continuous kernels are integrated together by ``solve_ivp`` (DOP853, rtol 1e-11 unless told);
- a path-dependent kernel (presliding hysteresis) ends a segment wherever its reversal input
  (velocity) changes sign: an event stops the integration there, its memory is committed,
  and integration resumes.

The difference co-simulation minus reference is the coupling error (``docs/scenarios/metrics.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from components.catalog import spec
from components.kernel import Kernel

from .algorithm import FixedPoint, Loop, exchange_order, rate_multiples
from .build import kernel_of
from .errors import ConvergenceError, OptionError
from .recorder import Result
from .system import System, ValidatedSystem

LOOP_TOLERANCE = 1e-14


@dataclass
class _Plan:
    vs: ValidatedSystem
    kernels: dict[str, Kernel]
    actions: list[tuple[str, str, list]]
    sources: dict[tuple[str, str], tuple[str, str]]
    continuous: list[tuple[str, int]]  # instance, state size
    path: list[str]  # path-dependent instances
    loops: dict[str, tuple[list[tuple[str, str]], FixedPoint]]  # label -> tear, solver


def _plan(system: System) -> _Plan:
    vs = system.validate()
    kernels = {}
    for inst in system.instances:
        model = inst.fmu_path(system.fmu_dir).stem
        kernels[inst.name] = kernel_of(spec(model))(**inst.parameters)
    continuous = [(n, len(k.continuous_state())) for n, k in kernels.items()
                  if k.continuous_state()]
    path = [n for n, k in kernels.items() if k.reversal_input]
    actions = exchange_order(vs, solve_loops=True)
    loops = {}
    for kind, label, loop in actions:
        if kind == "loop":
            loops[label] = (list(loop.tear),
                            FixedPoint(len(loop.tear), LOOP_TOLERANCE, 200, aitken=True))
    return _Plan(vs, kernels, actions, dict(vs.sources), continuous, path, loops)


class MonolithicReference:
    """Solve a system's kernels together; ``run`` returns a Result like the master's."""

    def __init__(self, system: System, rtol: float = 1e-11, atol: float = 1e-14,
                 method: str = "DOP853") -> None:
        self.plan = _plan(system)
        self.rtol, self.atol, self.method = rtol, atol, method
        self.names = [f"{n}.{o.name}" for n, k in self.plan.kernels.items() for o in k.outputs]

    # --- evaluation -----------------------------------------------------------------------
    def _scatter(self, X: np.ndarray) -> None:
        i = 0
        for name, size in self.plan.continuous:
            self.plan.kernels[name].set_continuous_state(list(X[i:i + size]))
            i += size

    def _gather(self) -> np.ndarray:
        return np.array([v for n, _ in self.plan.continuous
                         for v in self.plan.kernels[n].continuous_state()])

    def _exchange(self, t: float, sample: frozenset[str] = frozenset(),
                  actions: list | None = None) -> None:
        """Evaluate outputs in dependency order; sampled kernels only those in ``sample``."""
        ks = self.plan.kernels
        for kind, inst, variables in self.plan.actions if actions is None else actions:
            if kind == "loop":
                self._solve_loop(t, sample, inst, variables)
                continue
            k = ks[inst]
            if kind == "set":
                if k.sampled and inst not in sample:
                    continue
                for v in variables:
                    si, sv = self.plan.sources[(inst, v)]
                    k.u[v] = ks[si].y[sv]
            elif inst in sample or not k.sampled:
                k.compute_outputs(t)

    def _solve_loop(self, t: float, sample: frozenset[str], label: str, loop: Loop) -> None:
        outs, solver = self.plan.loops[label]
        body = list(loop.body)
        ks = self.plan.kernels

        def evaluate(x: np.ndarray, out: np.ndarray) -> None:
            for (i, v), xi in zip(outs, x):
                ks[i].y[v] = float(xi)
            self._exchange(t, sample, body)
            out[:] = [ks[i].y[v] for i, v in outs]

        x = np.array([ks[i].y[v] for i, v in outs])
        if solver.solve(evaluate, x) < 0:
            raise ConvergenceError(f"reference: algebraic loop {label}",
                                   [f"{i}.{v}" for i, v in outs], t, solver.max_iterations,
                                   solver.residual, solver.tolerance)

    def _rhs(self, t: float, X: np.ndarray) -> list[float]:
        self._scatter(X)
        self._exchange(t)
        return [d for n, _ in self.plan.continuous
                for d in self.plan.kernels[n].derivatives(t, self.plan.kernels[n]
                                                          .continuous_state())]

    def _events(self) -> list:
        events = []
        for name in self.plan.path:
            k = self.plan.kernels[name]

            def g(t: float, X: np.ndarray, k: Kernel = k) -> float:
                self._scatter(X)
                self._exchange(t)
                return k.u[k.reversal_input]

            g.terminal = True
            events.append(g)
        return events

    def _aim(self, events: list, t: float, X: np.ndarray, span: float) -> None:
        """Point each reversal event at the next sign change of its input.

        Where the input is exactly zero (at rest, or just at a reversal), its sign is taken
        a moment later along the current derivative.
        """
        for g in events:
            sign = np.sign(g(t, X))
            if sign == 0:
                eps = 1e-9 * span
                sign = np.sign(g(t + eps, X + eps * np.asarray(self._rhs(t, X))))
            g.direction = -sign

    def _row(self) -> list[float]:
        return [k.y[o.name] for k in self.plan.kernels.values() for o in k.outputs]

    # --- run ------------------------------------------------------------------------------
    def run(self, stop_time: float, step: float, start_time: float = 0.0) -> Result:
        """Reference from ``start_time`` to ``stop_time`` on the grid of ``step``; a sampled
        kernel samples every ``step``, or every ``Instance.step`` where one is set."""
        n = round((stop_time - start_time) / step)
        ks = self.plan.kernels
        mult = rate_multiples(self.plan.vs, step)
        sampled = {name: mult[name] for name, k in ks.items() if k.sampled}

        def due(j: int) -> frozenset[str]:
            return frozenset(name for name, m in sampled.items() if j % m == 0)

        events = self._events()
        X = self._gather()
        times = [start_time]
        now = due(0)
        self._exchange(start_time, now)
        rows = [self._row()]
        n_events = 0
        for j in range(n):
            t0 = start_time + j * step
            t1 = start_time + (j + 1) * step
            # sample: outputs of discrete kernels from the state at t0, then their update
            self._scatter(X)
            self._exchange(t0, now)
            for name in now:
                ks[name].advance(t0, sampled[name] * step)
            t = t0
            while t < t1 and len(X):
                self._aim(events, t, X, t1 - t)
                sol = solve_ivp(self._rhs, (t, t1), X, method=self.method, rtol=self.rtol,
                                atol=self.atol, events=events or None)
                if sol.status == 1 and sol.t[-1] <= t:  # stalled on a root at the start
                    sol = solve_ivp(self._rhs, (t, t1), X, method=self.method,
                                    rtol=self.rtol, atol=self.atol)
                X = sol.y[:, -1]
                t = float(sol.t[-1])
                self._scatter(X)
                self._exchange(t)
                for name in self.plan.path:
                    ks[name].commit_path()
                n_events += sol.status == 1
            if not len(X):
                for name in self.plan.path:
                    ks[name].commit_path()
            self._scatter(X)
            now = due(j + 1)
            self._exchange(t1, now)
            times.append(t1)
            rows.append(self._row())
        units = [""] * len(self.names)
        result = Result(np.array(times), np.array(rows), list(self.names), units)
        result.info.update(reference=True, events=n_events, rtol=self.rtol, step=step)
        return result


def coupling_error(cosim: Result, reference: Result, name: str) -> dict[str, float]:
    """Max |y_cosim - y_ref| over the common grid, absolute and relative to max |y_ref|."""
    m = min(len(cosim), len(reference))
    if not np.allclose(cosim.time[:m], reference.time[:m], rtol=0, atol=1e-9):
        raise OptionError("co-simulation and reference are not on the same grid")
    d = np.abs(cosim[name][:m] - reference[name][:m])
    scale = float(np.max(np.abs(reference[name][:m])))
    i = int(np.argmax(d))
    return {"max_abs": float(d[i]), "at_time": float(cosim.time[i]),
            "relative": float(d[i] / scale) if scale > 0 else float("nan")}
