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

from typing import Any, Literal

import numpy as np
from scipy.integrate import solve_ivp

from components.catalog import CATALOG, kernel_of, spec
from components.kernel import Kernel

from .algorithm import FixedPoint
from .errors import ContractError, ConvergenceError, NoReferenceError, OptionError
from .plan import Action, ExchangePlan, Set, SolveLoop
from .recorder import Result
from .system import System, model_description

LOOP_TOLERANCE = 1e-14
CATALOG_NAMES = frozenset(s.model_name for s in CATALOG)
SolverMethod = Literal["RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA"]  # solve_ivp's


def missing_kernels(system: System) -> list[str]:
    """Instances whose FMU no kernel of this project describes (an FMU from another tool,
    or one not built by ``cosim build``): with any, there is no monolithic reference."""
    out = []
    for inst in system.instances:
        md = model_description(inst.fmu_path(system.fmu_dir))
        built_here = (md.generationTool or "").startswith("frictioncosim build")
        if not built_here or md.modelName not in CATALOG_NAMES:
            out.append(inst.name)
    return out


def reference_kernels(system: System) -> dict[str, Kernel]:
    """One kernel per instance, with its parameters, from the catalog entry of its FMU.

    An FMU that no kernel describes is a ``NoReferenceError`` naming the instances (the
    coupling error is then estimated by step halving, ``cosim.richardson``). A kernel whose
    declared time behaviour and hooks do not match would be silently wrong in the
    reference (a continuous state never integrated): a ``ContractError`` names the
    instance, the kernel and the missing hook.
    """
    foreign = missing_kernels(system)
    if foreign:
        raise NoReferenceError(f"no monolithic reference: no kernel of this project "
                               f"describes the FMU of {', '.join(map(repr, foreign))}")
    kernels = {}
    for inst in system.instances:
        model = model_description(inst.fmu_path(system.fmu_dir)).modelName
        cls = kernel_of(spec(model))
        problems = cls.hook_problems()
        if problems:
            raise ContractError(f"instance {inst.name!r}: kernel {cls.__name__} of {model} "
                                + "; ".join(problems) + ": no monolithic reference")
        kernels[inst.name] = cls(**inst.parameters)
    return kernels


class MonolithicReference:
    """Solve a system's kernels together; ``run`` returns a Result like the master's."""

    def __init__(self, system: System, rtol: float = 1e-11, atol: float = 1e-14,
                 method: SolverMethod = "DOP853") -> None:
        self.vs = system.validate()
        self.kernels = reference_kernels(system)
        self.continuous = [(n, len(k.continuous_state())) for n, k in self.kernels.items()
                           if k.time_behaviour == "continuous"]
        self.path = [n for n, k in self.kernels.items() if k.time_behaviour == "path-dependent"]
        self.sources = dict(self.vs.sources)
        self.rtol, self.atol, self.method = rtol, atol, method
        self.names = [f"{n}.{o.name}" for n, k in self.kernels.items() for o in k.outputs]
        self.actions: tuple[Action, ...] = ()
        self.loops: dict[str, FixedPoint] = {}

    # --- evaluation -----------------------------------------------------------------------
    def _scatter(self, X: np.ndarray) -> None:
        i = 0
        for name, size in self.continuous:
            self.kernels[name].set_continuous_state(list(X[i:i + size]))
            i += size

    def _gather(self) -> np.ndarray:
        return np.array([v for n, _ in self.continuous
                         for v in self.kernels[n].continuous_state()])

    def _exchange(self, t: float, sample: frozenset[str] = frozenset(),
                  actions: tuple[Action, ...] | None = None) -> None:
        """Evaluate outputs in the plan's order; sampled kernels only those in ``sample``."""
        ks = self.kernels
        for a in self.actions if actions is None else actions:
            if isinstance(a, SolveLoop):
                self._solve_loop(t, sample, a)
                continue
            k = ks[a.instance]
            if isinstance(a, Set):
                if k.sampled and a.instance not in sample:
                    continue
                if a.transforms is None:
                    for v, (si, sv) in zip(a.variables, a.sources):
                        k.u[v] = ks[si].y[sv]
                else:
                    for v, (si, sv), tr in zip(a.variables, a.sources, a.transforms):
                        k.u[v] = tr.gain * ks[si].y[sv] + tr.bias
            elif a.instance in sample or not k.sampled:
                k.compute_outputs(t)

    def _solve_loop(self, t: float, sample: frozenset[str], loop: SolveLoop) -> None:
        outs, solver = loop.tear, self.loops[loop.label]
        ks = self.kernels

        def evaluate(x: np.ndarray, out: np.ndarray) -> None:
            for (i, v), xi in zip(outs, x):
                ks[i].y[v] = float(xi)
            self._exchange(t, sample, loop.body)
            out[:] = [ks[i].y[v] for i, v in outs]

        x = np.array([ks[i].y[v] for i, v in outs])
        if solver.solve(evaluate, x) < 0:
            raise ConvergenceError(f"reference: algebraic loop {loop.label}",
                                   [f"{i}.{v}" for i, v in outs], t, solver.max_iterations,
                                   solver.residual, solver.tolerance)

    def _rhs(self, t: float, X: np.ndarray) -> list[float]:
        self._scatter(X)
        self._exchange(t)
        return [d for n, _ in self.continuous
                for d in self.kernels[n].derivatives(t, self.kernels[n].continuous_state())]

    def _events(self) -> list[Any]:
        events: list[Any] = []
        for name in self.path:
            k = self.kernels[name]
            reversal = k.reversal_input
            assert reversal is not None  # checked by Kernel.hook_problems

            def g(t: float, X: np.ndarray, k: Kernel = k, reversal: str = reversal) -> float:
                self._scatter(X)
                self._exchange(t)
                return k.u[reversal]

            g.terminal = True  # type: ignore[attr-defined]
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
        return [k.y[o.name] for k in self.kernels.values() for o in k.outputs]

    # --- run ------------------------------------------------------------------------------
    def run(self, stop_time: float, step: float, start_time: float = 0.0) -> Result:
        """Reference from ``start_time`` to ``stop_time`` on the grid of ``step``; a sampled
        kernel samples every ``step``, or every ``Instance.step`` where one is set."""
        n = round((stop_time - start_time) / step)
        ks = self.kernels
        plan = ExchangePlan.build(self.vs, step, solve_loops=True)
        self.actions = plan.ordered
        self.loops = {loop.label: FixedPoint(len(loop.tear), LOOP_TOLERANCE, 200, aitken=True)
                      for loop in plan.loops}
        mult = plan.multiples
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
                for name in self.path:
                    ks[name].commit_path()
                n_events += sol.status == 1
            if not len(X):
                for name in self.path:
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
