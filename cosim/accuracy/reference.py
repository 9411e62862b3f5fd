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
- continuous kernels are integrated together by one of scipy's solvers (DOP853, rtol 1e-11
  unless told), which steps to every grid point exactly: a one-step method (RK23, RK45,
  DOP853, Radau) carries on from each point with its step size and Jacobian, its derivative
  at the point refreshed where a sampled output changed there; a multistep method (BDF,
  LSODA) starts anew at every point, as an input jump asks;
- a continuous kernel with a discrete memory (GMS's stick/slip modes) commits it with
  ``accept_step`` at every step the solver accepts (its right-hand side already switches a
  stuck element at its limit to slip, so the commit does not change it there);
- a path-dependent kernel (presliding hysteresis) ends a segment wherever its reversal input
  (velocity) changes sign: the event is located on the solver's dense output (as
  ``solve_ivp`` locates it), the memory is committed there, and the solver starts anew.

The difference co-simulation minus reference is the coupling error (``docs/scenarios/metrics.md``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

import numpy as np
from scipy.integrate import BDF, DOP853, LSODA, RK23, RK45, Radau
from scipy.optimize import brentq

from components.catalog import CATALOG, kernel_of, spec
from components.kernel import Kernel

from ..engine.algorithm import FixedPoint
from ..engine.codegen import Names, closure
from ..engine.plan import Action, ExchangePlan, Set, SolveLoop
from ..engine.recorder import Result
from ..engine.system import IDENTITY, System, model_description
from ..errors import ContractError, ConvergenceError, NoReferenceError, OptionError, SolverError

LOOP_TOLERANCE = 1e-14
CATALOG_NAMES = frozenset(s.model_name for s in CATALOG)
SolverMethod = Literal["RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA"]  # solve_ivp's
SOLVERS: dict[str, Any] = {"RK23": RK23, "RK45": RK45, "DOP853": DOP853,
                           "Radau": Radau, "BDF": BDF, "LSODA": LSODA}  # OdeSolver classes
ONE_STEP = frozenset({"RK23", "RK45", "DOP853", "Radau"})  # need nothing of past steps
EVENT_TOLERANCE = 4 * np.finfo(float).eps  # as solve_ivp locates an event (brentq)
# A continued implicit solver keeps scipy's finite-difference factors from Jacobian to
# Jacobian; a state no right-hand side depends on grows its factor tenfold at each one
# (without bound: an overflow after ~300). Bounded here, a relative perturbation of 1e-3.
JAC_FACTOR_MAX = 1e-3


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
        inputs = {i.name for i in cls.inputs}  # an input's start value is held all run
        kernel = cls(**{k: v for k, v in inst.parameters.items() if k not in inputs})
        kernel.u.update({k: float(v) for k, v in inst.parameters.items() if k in inputs})
        kernels[inst.name] = kernel
    return kernels


class MonolithicReference:
    """Solve a system's kernels together; ``run`` returns a Result like the master's."""

    def __init__(self, system: System, rtol: float = 1e-11, atol: float = 1e-14,
                 method: SolverMethod = "DOP853") -> None:
        self.vs = system.validate()
        self.kernels = reference_kernels(system)
        self.continuous = [(n, len(k.continuous_state())) for n, k in self.kernels.items()
                           if k.time_behaviour == "continuous"]
        self._integrated = [self.kernels[n] for n, _ in self.continuous]
        self._accepting = [k for k in self._integrated
                           if type(k).accept_step is not Kernel.accept_step]
        self.path = [n for n, k in self.kernels.items() if k.time_behaviour == "path-dependent"]
        self.sources = dict(self.vs.sources)
        self.rtol, self.atol, self.method = rtol, atol, method
        self.names = [f"{n}.{o.name}" for n, k in self.kernels.items() for o in k.outputs]
        self.actions: tuple[Action, ...] = ()
        self.loops: dict[str, FixedPoint] = {}
        self._exchangers: dict[tuple[frozenset[str], int | None], Callable[[float], None]] = {}

    # --- evaluation -----------------------------------------------------------------------
    def _scatter(self, X: np.ndarray) -> None:
        x, i = X.tolist(), 0
        for name, size in self.continuous:
            self.kernels[name].set_continuous_state(x[i:i + size])
            i += size

    def _gather(self) -> np.ndarray:
        return np.array([v for n, _ in self.continuous
                         for v in self.kernels[n].continuous_state()])

    def _exchange(self, t: float, sample: frozenset[str] = frozenset(),
                  actions: tuple[Action, ...] | None = None) -> None:
        """Evaluate outputs in the plan's order; sampled kernels only those in ``sample``."""
        key = (sample, None if actions is None else id(actions))  # (a loop's body lives on)
        fn = self._exchangers.get(key)
        if fn is None:
            fn = self._exchangers[key] = self._compile(sample, actions)
        fn(t)

    def _compile(self, sample: frozenset[str], actions: tuple[Action, ...] | None
                 ) -> Callable[[float], None]:
        """``_exchange(t, sample, actions)`` as straight-line Python: each Set copies its
        sources' outputs into the kernel's inputs (through the connection's transform),
        each Get is the kernel's ``compute_outputs`` (a sampled kernel's only if in
        ``sample``), each loop ``_solve_loop``; dicts and methods bound once."""
        ks = self.kernels
        ns = Names(reserved=("t", "exchange"))
        ns.update(solve=self._solve_loop, sample=sample)
        lines: list[str] = []
        bind = ns.bind

        for a in self.actions if actions is None else actions:
            if isinstance(a, SolveLoop):
                lines.append(f"solve(t, sample, {bind(a, 'loop')})  # {a.label}")
                continue
            k = ks[a.instance]
            if k.sampled and a.instance not in sample:
                continue
            if isinstance(a, Set):
                u = bind(k.u, f"{a.instance}_u")
                for j, (v, (si, sv)) in enumerate(zip(a.variables, a.sources)):
                    tr = a.transforms[j] if a.transforms is not None else IDENTITY
                    x = tr.expression(f"{bind(ks[si].y, f'{si}_y')}[{sv!r}]", bind,
                                      integer=a.type != "Real")
                    lines.append(f"{u}[{v!r}] = {x}")
            else:
                lines.append(f"{bind(k.compute_outputs, f'{a.instance}_outputs')}(t)")
        what = "reference exchange" + (f" sampling {' '.join(sorted(sample))}" if sample else "")
        fn: Callable[[float], None] = closure("exchange", "t", lines, ns, what)
        return fn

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
        out: list[float] = []
        for k in self._integrated:
            out += k.derivatives(t, k.continuous_state())
        return out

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

    def _watched(self) -> list[tuple[str, str]]:
        """Outputs of sampled kernels that feed a kernel which is not sampled: the held
        inputs of the integrated part, which change only where a sampled kernel is due."""
        ks = self.kernels
        return sorted({(si, sv) for (ti, _), (si, sv) in self.sources.items()
                       if ks[si].sampled and not ks[ti].sampled})

    # --- run ------------------------------------------------------------------------------
    def run(self, stop_time: float, step: float, start_time: float = 0.0) -> Result:
        """Reference from ``start_time`` to ``stop_time`` on the grid of ``step``; a sampled
        kernel samples every ``step``, or every ``Instance.step`` where one is set."""
        n = round((stop_time - start_time) / step)
        ks = self.kernels
        self._exchangers.clear()  # compiled for the previous run's plan
        plan = ExchangePlan.build(self.vs, step, solve_loops=True)
        self.actions = plan.ordered
        self.loops = {loop.label: FixedPoint(len(loop.tear), LOOP_TOLERANCE, 200, aitken=True)
                      for loop in plan.loops}
        mult = plan.multiples
        sampled = {name: mult[name] for name, k in ks.items() if k.sampled}
        watched = self._watched()

        def due(j: int) -> frozenset[str]:
            return frozenset(name for name, m in sampled.items() if j % m == 0)

        def held() -> list[float]:
            return [ks[i].y[v] for i, v in watched]

        events = self._events()
        X = self._gather()
        times = [start_time]
        now = due(0)
        self._exchange(start_time, now)
        rows = [self._row()]
        self._n_events = 0
        solver: Any = None  # an OdeSolver
        for j in range(n):
            t0 = start_time + j * step
            t1 = start_time + (j + 1) * step
            # sampled at t0 (the exchange above), their state over their step from there
            for name in now:
                ks[name].advance(t0, sampled[name] * step)
            if len(X):
                solver = self._integrate(solver, t0, t1, X, events)
                X = solver.y
            else:
                for name in self.path:
                    ks[name].commit_path()
            before = held()
            self._scatter(X)
            now = due(j + 1)
            self._exchange(t1, now)
            if solver is not None and held() != before:  # the integrated part's inputs
                solver.f = solver.fun(t1, X)  # jump here: its derivative at t1 with them
                if isinstance(solver, Radau):
                    solver.sol = None  # no Newton guess from across the jump
            times.append(t1)
            rows.append(self._row())
        units = [""] * len(self.names)
        result = Result(np.array(times), np.array(rows), list(self.names), units)
        result.info.update(reference=True, events=self._n_events, rtol=self.rtol, step=step)
        return result

    def _solver(self, t: float, X: np.ndarray, t_bound: float) -> Any:
        solver = SOLVERS[self.method](self._rhs, t, X, t_bound, rtol=self.rtol,
                                      atol=self.atol)
        if hasattr(solver, "solve_lu") and isinstance(getattr(solver, "J", None), np.ndarray):
            _lapack_lu(solver)
        return solver

    def _integrate(self, solver: Any, t0: float, t1: float, X: np.ndarray,
                   events: list[Any]) -> Any:
        """Integrate from grid point ``t0`` (state ``X``) to ``t1`` exactly; the solver,
        stopped at ``t1``, for the next grid point."""
        if solver is None or self.method not in ONE_STEP or events:
            if events:
                self._aim(events, t0, X, t1 - t0)
            if solver is None or self.method not in ONE_STEP:
                solver = self._solver(t0, X, t1)
        solver.t_bound, solver.status = t1, "running"  # land on t1, from where it stands
        g = [e(t0, X) for e in events]
        start, watch = t0, bool(events)
        while solver.status == "running":
            solver.step()
            if solver.status == "failed":
                raise SolverError(f"monolithic reference ({self.method})", solver.t,
                                  str(solver.message))
            if self._accepting:  # commit the discrete memories where the solver stands
                self._scatter(solver.y)
                self._exchange(solver.t)
                for k in self._accepting:
                    k.accept_step()
            factor = getattr(solver, "jac_factor", None)
            if factor is not None:
                np.minimum(factor, JAC_FACTOR_MAX, out=factor)
            if not watch:
                continue
            g_new = [e(solver.t, solver.y) for e in events]
            t_e = self._event(events, g, g_new, solver)
            g = g_new
            if t_e is None:
                continue
            if t_e <= start:  # stalled on a root where it started: on without events to t1
                watch = False
                continue
            y_e = solver.dense_output()(t_e)
            self._scatter(y_e)
            self._exchange(t_e)
            for name in self.path:
                self.kernels[name].commit_path()
            self._n_events += 1
            solver = self._solver(t_e, y_e, t1)  # the memory changed: anew from the event
            if t_e >= t1:
                break
            self._aim(events, t_e, y_e, t1 - t_e)
            g = [e(t_e, y_e) for e in events]
            start = t_e
        self._scatter(solver.y)
        self._exchange(t1)
        for name in self.path:
            self.kernels[name].commit_path()
        return solver

    @staticmethod
    def _event(events: list[Any], g: list[float], g_new: list[float], solver: Any
               ) -> float | None:
        """The first terminal event within the solver's last step, located as solve_ivp
        locates it (brentq on the dense output), or None."""
        found = []
        for e, a, b in zip(events, g, g_new):
            up, down = a <= 0 <= b, a >= 0 >= b
            if (up and e.direction > 0) or (down and e.direction < 0) or (
                    (up or down) and e.direction == 0):
                sol = solver.dense_output()
                found.append(brentq(lambda t, e=e, sol=sol: e(t, sol(t)), solver.t_old,
                                    solver.t, xtol=EVENT_TOLERANCE, rtol=EVENT_TOLERANCE))
        return min(found) if found else None


def _lapack_lu(solver: Any) -> None:
    """An implicit solver's dense LU factorisation and solves (Radau, BDF) straight through
    LAPACK's getrf/getrs, the routines scipy.linalg's ``lu_factor``/``lu_solve`` call, with
    the same arguments (the solvers overwrite their own arrays), so the same numbers, but
    without those functions' per-call finiteness checks and batching wrapper (a fifth of a
    Radau step on these loops). A non-finite Jacobian then fails the Newton iteration and
    the step (a ``SolverError``), instead of a ValueError from the check."""
    from scipy.linalg import get_lapack_funcs

    factor: dict[Any, Any] = {}
    solve: dict[Any, Any] = {}

    def lu(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        solver.nlu += 1
        getrf: Any = factor.get(A.dtype)
        if getrf is None:
            getrf = factor[A.dtype] = get_lapack_funcs("getrf", (A,))
        lu_, piv, info = getrf(A, overwrite_a=True)
        if info < 0:
            raise ValueError(f"illegal value in {-info}th argument of internal getrf")
        return lu_, piv

    def solve_lu(LU: tuple[np.ndarray, np.ndarray], b: np.ndarray) -> np.ndarray:
        lu_, piv = LU
        key = (lu_.dtype, b.dtype)
        getrs: Any = solve.get(key)
        if getrs is None:
            getrs = solve[key] = get_lapack_funcs("getrs", (lu_, b))
        x, info = getrs(lu_, piv, b, trans=0, overwrite_b=True)
        if info != 0:
            raise ValueError(f"illegal value in {-info}th argument of internal getrs")
        return np.asarray(x)

    solver.lu, solver.solve_lu = lu, solve_lu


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
