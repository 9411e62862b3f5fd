"""The master: run a system on a fixed communication step (FMPy-style pipeline).

``simulate`` reads like the FMI standard: validate the topology, instantiate, setup the
experiment, enter initialization, set parameters, propagate outputs in dependency order, exit
initialization, then loop (step every FMU, exchange, record), terminate and free. An FMU that
refuses a call stops the run with an ``FMUCallError`` (instance, function, time, its log); the
rows recorded before it are kept on ``error.result`` and written to ``csv`` if given.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .algorithm import FixedStepAlgorithm, Options, exchange_order, rate_multiples
from .errors import OptionError, RunError
from .execution import Execution
from .recorder import Recorder, Result
from .system import System


def n_steps(start_time: float, stop_time: float, step: float) -> int:
    """Number of communication steps; the horizon must be a whole number of steps."""
    n = round((stop_time - start_time) / step)
    if n < 1 or abs(n * step - (stop_time - start_time)) > 1e-9 * max(1.0, abs(stop_time)):
        raise OptionError(f"horizon {stop_time - start_time!r} s is not a whole number of "
                         f"steps of {step!r} s")
    return n


def simulate(
    system: System,
    stop_time: float,
    step: float,
    start_time: float = 0.0,
    mode: str = "exact",
    record: list[str] | None = None,
    decimation: int = 1,
    csv: str | Path | None = None,
    progress: bool | str = False,
    raise_on_error: bool = True,
    algebraic_loops: str = "error",
    tolerance: float = 1e-10,
    max_iterations: int = 100,
    extrapolation: int = 0,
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
    progress : show a progress bar (a string is used as its label).
    algebraic_loops : "error" (a loop of direct dependencies is a TopologyError), "iterate"
        (fixed-point iteration of set/get) or "aitken" (with Aitken relaxation).
    tolerance, max_iterations : convergence of loop and step iterations: every iterated
        value within ``tolerance * (1 + |value|)``; more iterations are a ConvergenceError.
    extrapolation : 0 holds each input over a step; 1 sets continuous inputs from
        continuous outputs to their linear extrapolation at the step's midpoint.

    Each instance steps at its own ``Instance.step`` (a whole multiple of ``step``) if set.
    """
    options = Options(mode, algebraic_loops, tolerance, max_iterations, extrapolation)
    vs = system.validate()
    # a cycle of direct dependencies or a bad instance step is an error before instantiation
    exchange_order(vs, solve_loops=options.algebraic_loops != "error")
    rate_multiples(vs, step)
    n = n_steps(start_time, stop_time, step)
    execution = Execution(vs)
    recorder = algorithm = None
    error: RunError | None = None
    bar = None
    try:
        execution.instantiate()
        algorithm = FixedStepAlgorithm(execution, options, step, start_time)
        columns = None
        if record is not None:
            missing = [r for r in record if r not in algorithm.slot]
            if missing:
                raise OptionError(f"cannot record {missing}: not outputs of the system")
            columns = [algorithm.slot[r] for r in record]
        recorder = Recorder(algorithm.names, algorithm.units, n + 1, columns, decimation)
        values = np.frombuffer(algorithm.values, dtype=np.float64)
        execution.setup_and_enter_initialization(start_time, stop_time)
        algorithm.initialize(start_time)
        execution.exit_initialization(start_time)
        algorithm.start_stepping(start_time)
        recorder.record(0, start_time, values)
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=n, desc=progress if isinstance(progress, str) else "cosim",
                       unit="step", mininterval=0.5, leave=False)
        chunk = max(1, n // 200)
        advance = algorithm.advance
        t = start_time
        for k in range(n):
            # t_next - t is exact here, so an FMU's own clock t + h lands on t_next exactly
            t_next = start_time + (k + 1) * step
            advance(k, t, t_next)
            recorder.record(k + 1, t_next, values)
            t = t_next
            if bar is not None and (k + 1) % chunk == 0:
                bar.update(chunk)
    except RunError as exc:
        error = exc
    finally:
        if bar is not None:
            bar.close()
        if algorithm is not None:
            algorithm.free()
        execution.terminate_and_free(stop_time)
    result = recorder.result(error) if recorder else Result(np.empty(0), np.empty((0, 0)), [],
                                                            [], error)
    result.info.update(mode=options.mode, step=step, start_time=start_time,
                       stop_time=stop_time, extrapolation=extrapolation,
                       iterations=algorithm.iterations if algorithm else 0)
    if csv is not None:
        result.to_csv(csv)
    if error is not None and raise_on_error:
        error.result = result
        raise error
    return result
