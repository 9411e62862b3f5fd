"""A loop's co-simulation computed on its kernels, in this process, without FMI.

For a loop whose every FMU is a kernel of this project (``reference_kernels``), the
co-simulation in mode exact at one rate can be computed without the FMI layer: each kernel
called exactly as its FMU adapter calls it (``components.fmu.KernelSlave``: a set writes the
inputs as doubles and recomputes the outputs at the instance's time; a step is ``advance(t,
h)`` then ``compute_outputs(t + h)``; the adapter's checks: a step within ``[0, max_step]``,
finite inputs, finite outputs), in the master's exchange order (``ExchangePlan.ordered``)
and on the master's clock (``t_next = t0 + (k + 1) h``, each step ``t_next - t``). The
numbers are the co-simulation's, bitwise (``tests/test_kernel_loop.py`` checks it on the
scenario loops), at a fraction of the cost (the FMI C layer and the adapter are three
quarters of a step of the presliding loop): for studies of millions of steps, such as the
presliding step refinement. Anything the master would do otherwise (another mode,
multi-rate, algebraic loops, transforms, non-Real signals) is an ``OptionError``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..engine.codegen import closure
from ..engine.master import n_steps
from ..engine.plan import ExchangePlan, Get, Set
from ..engine.recorder import Result
from ..engine.system import System
from ..errors import OptionError, RunError
from ..progress import Progress, long_runs_reported
from .reference import reference_kernels


class KernelRunError(RunError):
    """A kernel refused what its FMU would refuse (a non-finite value, a step above its
    maximum): the instance, the time, why."""


def simulate_kernels(system: System, stop_time: float, step: float,
                     record: Sequence[str] | None = None, decimation: int = 1,
                     progress: bool | str | None = None) -> Result:
    """``cosim.master.simulate(system, stop_time, step, record=..., decimation=...,
    progress=...)`` in mode exact, computed on the kernels (module docstring): the same
    ``Result``, bitwise."""
    n = n_steps(0.0, stop_time, step)
    vs = system.validate()
    plan = ExchangePlan.build(vs, step)
    if plan.period != 1:
        raise OptionError("the kernel loop runs one rate: no instance step of its own")
    for a in plan.ordered:
        if not isinstance(a, (Get, Set)) or a.type != "Real" or (
                isinstance(a, Set) and a.transforms is not None):
            raise OptionError(f"the kernel loop moves plain Real values only, not {a}")
    names = list(plan.names) if record is None else list(record)
    missing = [r for r in names if r not in plan.slot]
    if missing:
        raise OptionError(f"cannot record {missing}: not outputs of the system")
    kernels = reference_kernels(system)
    run = _compile(plan, kernels, [plan.slot[r] for r in names])
    dec = max(1, int(decimation))
    rows: list[tuple[float, ...]] = []
    if progress is None:  # the caller's default, as the master's
        progress = long_runs_reported()
    bar = Progress(n, progress if isinstance(progress, str) else "run", "step",
                   enabled=bool(progress))
    chunk = max(1, n // 200)
    try:
        run(n, step, dec, rows, chunk, bar.update)
    finally:
        bar.close()
    data = np.array(rows, dtype=float)
    result = Result(data[:, 0].copy(), data[:, 1:].copy(), names,
                    [plan.units[plan.slot[r]] for r in names],
                    types=[plan.types[plan.slot[r]] for r in names])
    result.info.update(mode="exact", step=step, start_time=0.0, stop_time=stop_time,
                       extrapolation=0, iterations=0, kernels=True)
    return result


def _refuse(instance: str, t: float, why: str) -> None:
    raise KernelRunError(f"instance {instance!r} at t = {t!r} s: {why}")


def _compile(plan: ExchangePlan, kernels: dict[str, Any], recorded: list[int]) -> Any:
    """``run(n, h, dec, rows)``: initialization and n steps as straight-line Python."""
    ns: dict[str, Any] = {"isfinite": math.isfinite, "refuse": _refuse}
    p = {name: f"k{j}" for j, name in enumerate(kernels)}
    for name, k in kernels.items():
        q = p[name]
        ns.update({f"{q}_u": k.u, f"{q}_y": k.y, f"{q}_co": k.compute_outputs,
                   f"{q}_adv": k.advance, f"{q}_max": float(k.max_step)})
    var = {slot: f"v{slot}" for slot in range(len(plan.names))}

    def check(name: str) -> str:
        return (f"if not isfinite(sum({p[name]}_y.values())): refuse({name!r}, tt, "
                f"'a non-finite output')")

    exchange: list[str] = []
    for a in plan.ordered:
        assert isinstance(a, (Get, Set))  # (checked by simulate_kernels)
        q = p[a.instance]
        if isinstance(a, Get):
            exchange += [f"{var[k]} = {q}_y[{v!r}]" for v, k in zip(a.variables, a.slots)]
        else:
            values = ", ".join(var[k] for k in a.slots)
            exchange += [f"if not isfinite(sum(({values},))): refuse({a.instance!r}, tt, "
                         f"'a non-finite input')"]
            exchange += [f"{q}_u[{v!r}] = float({var[k]})" for v, k in zip(a.variables, a.slots)]
            exchange += [f"{q}_co(tt)", check(a.instance)]
    checks = [check(n) for n in kernels]
    step = ["t = tn", "tn = (k + 1) * h", "d = tn - t", "tt = t + d"]
    for name in kernels:
        q = p[name]
        step += [f"if not 0.0 <= d <= {q}_max: refuse({name!r}, t, 'a step above its "
                 f"maximum')", f"{q}_adv(t, d)", f"{q}_co(tt)"]
    record = f"rows.append((tn, {', '.join(var[k] for k in recorded)},))"
    init = [f"{p[n]}_co(tt)" for n in kernels]  # the outputs after the parameters
    init += exchange + checks + [f"{p[n]}_co(tt)" for n in kernels]  # exitInitializationMode
    init += exchange + checks
    body = (["tt = tn = 0.0"] + init + ["rows.append((0.0, " + ", ".join(
        var[k] for k in recorded) + ",))", "for k in range(n):"]
        + ["    " + line for line in step + checks + exchange]
        + ["    if (k + 1) % dec == 0:", "        " + record,
           "    if (k + 1) % chunk == 0:", "        tick(chunk)"])
    return closure("run", "n, h, dec, rows, chunk, tick", body, ns, "kernel loop")
