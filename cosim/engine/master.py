"""The master: run a system on a fixed communication step (FMPy-style pipeline).

``simulate`` reads like the FMI standard: validate the topology, instantiate, setup the
experiment, enter initialization, set parameters, propagate outputs in dependency order, exit
initialization, then loop (step every FMU, exchange, record), terminate and free. An FMU that
refuses a call stops the run with an ``FMUCallError`` (instance, function, time, its log); the
rows recorded before it are kept on ``error.result`` and written to ``csv`` if given; a run
stopped by Ctrl-C, SIGTERM or an unexpected exception writes its partial CSV too (marked
``# partial result: run interrupted ...``) before the exception goes on.

``Simulation`` is the same pipeline kept alive: one instantiation, many runs (fmi2Reset in
between), each with its own parameters: what a sweep needs.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .. import interrupt
from ..errors import OptionError, RunAborted, RunError, Terminated, TopologyError
from ..progress import long_runs_reported
from .algorithm import ALGORITHMS, Options, algorithm_for
from .execution import Execution
from .finite import NON_FINITE, FiniteCheck
from .model_exchange import SLAVES
from .observer import BLOCK, Observer, ProgressBar, Run, steps_observed
from .plan import ExchangePlan, Get
from .recorder import Recorder, Result
from .system import System, ValidatedSystem, check_parameter

LOG = logging.getLogger("cosim")
UNCONNECTED = ("warn", "error", "ignore")  # what an input no connection feeds does
MAX_STEPS = 2**53  # beyond it start + k * step no longer lands on the grid (float64)


def unconnected_inputs(vs: ValidatedSystem, policy: str = "warn") -> list[str]:
    """The inputs no connection feeds and the system gives no start value, as
    ``instance.variable = start`` (they stay at the FMU's start value all run): logged
    once at WARNING (``policy="warn"``), a ``TopologyError`` (``"error"``) or nothing
    (``"ignore"``)."""
    if policy not in UNCONNECTED:
        raise OptionError(f"unconnected={policy!r}; choose from {UNCONNECTED}")
    open_inputs = [f"{i.name}.{v.name} = {v.start if v.start is not None else '(no start)'}"
                   for i in vs.system.instances for v in vs.descriptions[i.name].modelVariables
                   if v.causality == "input" and (i.name, v.name) not in vs.sources
                   and v.name not in i.parameters]
    if open_inputs and policy == "error":
        raise TopologyError(f"inputs that no connection feeds and no start value is given "
                            f"for: {', '.join(open_inputs)} (connect them, give them a value, "
                            f"or unconnected='warn')")
    if open_inputs and policy == "warn":
        LOG.warning("inputs that no connection feeds, held at their FMU's start value: %s",
                    ", ".join(open_inputs))
    return open_inputs


def n_steps(start_time: float, stop_time: float, step: float) -> int:
    """Number of communication steps; the step must be a positive finite time and the
    horizon a whole number of steps, at most ``MAX_STEPS`` (an ``OptionError`` says which
    is wrong)."""
    for name, value in (("start time", start_time), ("stop time", stop_time), ("step", step)):
        try:
            finite = math.isfinite(value)
        except TypeError:
            finite = False
        if not finite:
            raise OptionError(f"{name} {value!r} s is not a finite time")
    if step <= 0:
        raise OptionError(f"step {step!r} s is not positive")
    if stop_time <= start_time:
        raise OptionError(f"stop time {stop_time!r} s is not after the start time "
                          f"{start_time!r} s")
    ratio = (stop_time - start_time) / step
    if not ratio <= MAX_STEPS:  # inf included
        raise OptionError(f"horizon {stop_time - start_time!r} s in steps of {step!r} s is "
                          f"{ratio:.3g} communication steps: more than 2**53, where the time "
                          f"grid is no longer exact")
    n = round(ratio)
    if n < 1 or abs(n * step - (stop_time - start_time)) > 1e-9 * max(1.0, abs(stop_time)):
        raise OptionError(f"horizon {stop_time - start_time!r} s is not a whole number of "
                          f"steps of {step!r} s")
    return n


class Simulation:
    """A system instantiated once and run many times on one communication step.

    The plan is built once; the first ``run`` instantiates the FMUs, every later one resets
    them (``fmi2Reset``; an instance that ended in fmi2Fatal is freed and instantiated
    anew), so a sweep pays set-up once per worker, not per run. Per run, parameters may be
    overridden (``parameters={"friction": {"Fc": 1.2}}``), checked like the system's own
    before anything is called. ``close()`` (or the ``with`` block) frees the instances.
    """

    def __init__(self, system: System, step: float, mode: str = "exact",
                 algebraic_loops: str = "error", tolerance: float = 1e-10,
                 max_iterations: int = 100, extrapolation: int = 0,
                 backend: str = "compiled", unconnected: str = "warn",
                 non_finite: str = "error") -> None:
        self.options = Options(mode, algebraic_loops, tolerance, max_iterations,
                               extrapolation, backend)
        if non_finite not in NON_FINITE:
            raise OptionError(f"non_finite={non_finite!r}; choose from {NON_FINITE}")
        n_steps(0.0, step, step)  # a positive finite step
        self.step, self.non_finite = step, non_finite
        self.vs = system.validate()
        self.unconnected = unconnected_inputs(self.vs, unconnected)
        self.plan = ExchangePlan.build(self.vs, step, self.options.solve_loops)
        ALGORITHMS[self.options.mode].check(self.plan)
        self.execution: Execution | None = None  # made at the first run
        self.runs = 0

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Free every instance (the FMU libraries stay loaded for the process)."""
        if self.execution is not None:
            self.execution.free()

    def parameters(self, overrides: Mapping[str, Mapping[str, Any]] | None
                   ) -> dict[str, dict[str, Any]]:
        """Each instance's parameters with ``overrides`` applied (a TopologyError names an
        unknown instance or parameter, or a value outside its declared range)."""
        merged = {i.name: dict(i.parameters) for i in self.vs.system.instances}
        for name, values in (overrides or {}).items():
            if name not in merged:
                raise TopologyError(f"no instance named {name!r} (parameters {dict(values)})")
            for pname, value in values.items():
                check_parameter(name, self.vs.variables[name], pname, value)
            merged[name].update(values)
        return merged

    def run(self, stop_time: float, start_time: float = 0.0,
            parameters: Mapping[str, Mapping[str, Any]] | None = None,
            record: Sequence[str] | None = None, decimation: int = 1,
            csv: str | Path | None = None, progress: bool | str | None = None,
            raise_on_error: bool = True, observers: Sequence[Observer] = (),
            csv_points: int | None = None) -> Result:
        """One run from ``start_time`` to ``stop_time`` (see ``simulate`` for the options)."""
        step, options, plan = self.step, self.options, self.plan
        n = n_steps(start_time, stop_time, step)
        values = self.parameters(parameters)
        recorder = Recorder(record, decimation)
        watchers: list[Observer] = [recorder, *observers]
        if self.non_finite != "ignore":
            watchers.insert(1, FiniteCheck(self.non_finite, recorder))
        if progress is None:  # the caller's default: the CLI shows every long run
            progress = long_runs_reported()
        if progress:
            watchers.append(ProgressBar(progress if isinstance(progress, str) else "run"))
        for w in watchers:
            w.prepare(plan)
        recorder.check_size(n)  # before any FMU is instantiated or any buffer allocated
        if self.execution is None:
            self.execution = Execution(self.vs, slaves=SLAVES)
        execution = self.execution
        algorithm = None
        error: RunError | None = None
        ended: Terminated | None = None
        aborted: BaseException | None = None  # a signal or a bug: re-raised after the CSV
        try:
            if self.runs:
                execution.reset(start_time)
            else:
                execution.instantiate()
            self.runs += 1
            algorithm = algorithm_for(execution, plan, options, step, start_time)
            execution.setup_and_enter_initialization(start_time, stop_time, values)
            algorithm.initialize(start_time)
            execution.exit_initialization(start_time)
            algorithm.start_stepping(start_time)
            run = Run(plan, execution, algorithm, algorithm.view, start_time, stop_time, step,
                      n)
            for w in watchers:
                w.simulation_initialized(run)
            observed = [w for w in watchers if steps_observed(w)]
            complete = [w.step_complete for w in observed if not w.sparse]
            sparse = [w.step_complete for w in observed if w.sparse]
            advance = algorithm.step
            pending = interrupt.PENDING
            t = start_time
            with interrupt.simulating():
                for first in range(0, n, BLOCK):  # blocks of steps: sparse observers after each
                    for k in range(first, min(first + BLOCK, n)):
                        # t_next - t is exact here, so an FMU's own clock t + h lands on t_next
                        t_next = start_time + (k + 1) * step
                        advance(k, t, t_next)
                        for observe in complete:
                            observe(k + 1, t_next)
                        t = t_next
                        if pending[0]:  # Ctrl-C, taken between steps (cosim.interrupt)
                            interrupt.take()
                    for observe in sparse:
                        observe(k + 1, t)
        except Terminated as exc:
            ended = exc
            error = self._last_point(algorithm, exc, recorder, stop_time)
        except RunError as exc:
            error = exc
        except BaseException as exc:  # Ctrl-C, SIGTERM, a bug: the partial CSV still goes out
            aborted = exc
            error = RunAborted(exc, float(recorder.time[recorder.rows - 1]) if recorder.rows
                               else start_time)
        finally:
            if algorithm is not None:
                algorithm.free()
            execution.terminate(stop_time)
            for w in watchers:
                w.simulation_finished(error)
        result = recorder.result(error)
        result.info.update(mode=options.mode, step=step, start_time=start_time,
                           stop_time=stop_time, extrapolation=options.extrapolation,
                           iterations=algorithm.iterations if algorithm else 0)
        if ended is not None:
            result.info.update(terminated_by=ended.instance, terminated_at=ended.time)
        if csv is not None:
            try:
                write_result(result, csv, csv_points)
            except OSError as exc:  # the signal or the bug stays what is reported
                if aborted is None:
                    raise
                LOG.error("the partial result could not be written to %s: %s", csv, exc)
        if aborted is not None:
            raise aborted
        if error is not None and raise_on_error:
            error.result = result
            raise error
        return result

    def _last_point(self, algorithm: Any, end: Terminated, recorder: Recorder,
                    stop_time: float) -> RunError | None:
        """An FMU ended the simulation (``Terminated``): the outputs as they stand recorded
        at the time it ended, as fmpy does for one FMU: every instance's read anew, except
        an instance that ended in an event iteration, whose values from before the event
        are kept (the event's new values never take effect); a failure to read them is the
        run's error."""
        LOG.warning("%s, before the stop time %r s: the run ends there", end, stop_time)
        if algorithm is None:
            return None
        keep = end.instance if end.at_event else None
        try:
            algorithm.compile([a for a in self.plan.delayed
                               if isinstance(a, Get) and a.instance != keep])(end.time)
        except RunError as exc:
            return exc
        recorder.sample(end.time)
        return None


def write_result(result: Result, csv: str | Path, csv_points: int | None = None) -> Path:
    """The CSV of a result; with ``csv_points``, at most about that many rows in it (a
    plotting resolution) and every point in a Parquet file beside it (``.parquet``)."""
    path = result.to_csv(csv, max_rows=csv_points)
    if csv_points is not None and len(result) > csv_points:
        result.to_parquet(Path(csv).with_suffix(".parquet"))
    return path


def simulate(
    system: System,
    stop_time: float,
    step: float,
    start_time: float = 0.0,
    mode: str = "exact",
    record: list[str] | None = None,
    decimation: int = 1,
    csv: str | Path | None = None,
    progress: bool | str | None = None,
    raise_on_error: bool = True,
    algebraic_loops: str = "error",
    tolerance: float = 1e-10,
    max_iterations: int = 100,
    extrapolation: int = 0,
    observers: Sequence[Observer] = (),
    csv_points: int | None = None,
    backend: str = "compiled",
    unconnected: str = "warn",
    non_finite: str = "error",
) -> Result:
    """Co-simulate ``system`` from ``start_time`` to ``stop_time`` with communication ``step``.

    Parameters
    ----------
    mode : "exact" (Jacobi, dependency-ordered exchange, no artificial delay; alias
        "jacobi"), "delayed" (libcosim's step-then-transfer), "gauss-seidel" or "iterative"
        (re-take each step from saved FMU states until its end values converge).
    record : outputs to keep as ``"instance.variable"`` (default: every output).
    decimation : keep every N-th communication point.
    csv : write the result (also a partial one) to this file.
    csv_points : at most about this many rows in the CSV (every k-th point and the last),
        every point then also in a Parquet file beside it (same name, ``.parquet``).
    progress : show the run's progress (a string is used as its label; a bar on a terminal,
        sparse lines in a log, nothing for a run of a few seconds); None: as the ``cosim``
        command set it (``cosim.progress.report_long_runs``), else off.
    algebraic_loops : "error" (a loop of direct dependencies is a TopologyError), "iterate"
        (fixed-point iteration of set/get) or "aitken" (with Aitken relaxation).
    tolerance, max_iterations : convergence of loop and step iterations: every iterated
        value within ``tolerance * (1 + |value|)``; more iterations are a ConvergenceError.
    extrapolation : 0 holds each input over a step; 1 sets continuous inputs from
        continuous outputs to their linear extrapolation at the step's midpoint.
    observers : more observers of the run (``cosim.observer``), e.g. a ``DoStepCounter``.
    backend : "compiled" (the generated hot path, ``cosim.hotpath``) or "plain" (the plain
        interpreter of the exchange plan, ``cosim.interpreter``: the same calls and the same
        bits, much slower; for debugging a suspect result).
    unconnected : an input that no connection feeds and the system gives no start value
        (it keeps the FMU's start value all run): "warn" (listed once at WARNING), "error"
        (a TopologyError before anything is instantiated) or "ignore".
    non_finite : an output that turns NaN or infinite: "error" (the run stops with a
        ``NonFiniteError`` naming instance, variable and time; the partial result kept),
        "warn" (said once, the run goes on) or "ignore".

    An FMU that ends the simulation before ``stop_time`` (fmi2Discard with fmi2Terminated
    in Co-Simulation, terminateSimulation in Model Exchange) ends the run cleanly at that
    time: the result's last point is there, ``result.info["terminated_by"]`` and
    ``["terminated_at"]`` say which instance and when, and a WARNING line says so.

    Each instance steps at its own ``Instance.step`` (a whole multiple of ``step``) if set.
    Every input error (options, grid, topology, names to record) is raised before any FMU
    is instantiated; a run error carries the partial result (``error.result``). One run of
    a ``Simulation``, freed at the end.
    """
    options = Options(mode, algebraic_loops, tolerance, max_iterations, extrapolation, backend)
    n_steps(start_time, stop_time, step)
    with Simulation(system, step, options.mode, algebraic_loops, tolerance, max_iterations,
                    extrapolation, backend, unconnected, non_finite) as sim:
        return sim.run(stop_time, start_time, record=record, decimation=decimation, csv=csv,
                       progress=progress, raise_on_error=raise_on_error, observers=observers,
                       csv_points=csv_points)
