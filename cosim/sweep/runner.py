"""``run_sweep``: a spec's runs, on the local pool or a Dask cluster, into a dataset.

Before any worker starts, the spec is resolved and checked against the system (topology,
options and plan as ``Simulation`` builds them, parameter names and ranges against the
FMUs' declared min and max, the signals of every metric, the series), the runs are listed
and keyed (topology, run settings, metrics, parameters and provenance) and the keys
already in the output dataset are skipped: a killed sweep resumes where it stopped. Rows
are stored as they come; Ctrl-C is taken between runs (``cosim.interrupt.stop_requests``:
no run is sent after it, however fast the runs finish), stops the workers, keeps every row
that was done and says how to resume. A run lost with its worker is submitted again
(``Retries``, ``retries`` times) before it is stored as crashed; ``retry_crashed`` makes
the stored crashed runs again.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import pyarrow as pa

from .. import paths
from ..engine.master import Simulation, n_steps
from ..engine.system import check_parameter
from ..errors import TopologyError
from ..interrupt import stop_requests
from ..provenance import provenance
from .measures import bind
from .progress import SweepProgress
from .result import DATASET, SweepResult
from .spec import (
    Case,
    SweepSpec,
    Values,
    cases,
    digest,
    load_spec,
    resolve_topology,
    spec_from_dict,
    system_data,
)
from .store import SERIES, ResultStore, make_schema
from .worker import CRASHED, Retries, RunContext, Task, needed_outputs


@dataclass
class Prepared:
    """A spec made ready to run: context, schema, tasks (every run, keyed)."""

    spec: SweepSpec
    context: RunContext
    schema: pa.Schema
    cases: list[Case]
    tasks: list[Task]
    provenance: dict[str, Any]


def as_spec(spec: SweepSpec | str | Path | Mapping[str, Any]) -> SweepSpec:
    if isinstance(spec, SweepSpec):
        from .spec import check

        check(spec)
        return spec
    if isinstance(spec, str | Path):
        return load_spec(spec)
    return spec_from_dict(spec)


def prepare(spec: SweepSpec) -> Prepared:
    """Resolve and check everything that can be checked before a run (SpecError or
    another InputError otherwise) and key every run."""
    topo = resolve_topology(spec)
    sim = Simulation(topo.system, topo.step, spec.mode, **dict(spec.options))
    vs, plan = sim.vs, sim.plan
    units = dict(zip(plan.names, plan.units))
    all_cases = cases(spec)
    for name in spec.parameters:
        inst, _, pname = name.partition(".")
        key = f"parameters.{name!r}"
        if inst not in vs.variables:
            raise spec.fail(key, f"no instance {inst!r} (have {sorted(vs.variables)})")
        v = vs.variables[inst].get(pname)
        if v is None or v.causality != "parameter":
            have = sorted(n for n, x in vs.variables[inst].items() if x.causality == "parameter")
            raise spec.fail(key, f"{inst!r} has no parameter {pname!r} (have {have})")
        check_range(spec, name, vs.variables[inst], [c.values[name] for c in all_cases])
    for s in spec.series:
        if s not in units:
            raise spec.fail("series.record", f"{s!r} is not an output (outputs: "
                            f"{sorted(units)})")
    n_steps(topo.start, topo.stop, topo.step)  # an OptionError for a bad horizon
    metrics = bind(spec, units)
    run = {"step": topo.step, "start": topo.start, "stop": topo.stop, "mode": sim.options.mode,
           "options": dict(spec.options), "series": list(spec.series),
           "decimation": spec.decimation}
    prov = provenance(topo.system)
    definition = {"system": system_data(topo.system), "run": run,
                  "metrics": [{"name": m.name, "kind": m.kind, "signals": dict(m.signals),
                               "options": {k: repr(v) for k, v in m.options.items()},
                               "function": m.function if isinstance(m.function, str) or
                               m.function is None else
                               f"{m.function.__module__}:{m.function.__qualname__}",
                               **({"reads": list(m.reads)} if m.reads is not None else {})}
                              for m in metrics],
                  "provenance": digest(prov)}
    base = digest(definition)
    context = RunContext(base, topo.system, topo.step, topo.start, topo.stop, sim.options.mode,
                         dict(spec.options), needed_outputs(spec.series, metrics),
                         tuple(spec.series), spec.decimation, metrics)
    tasks = [Task(c.index, digest({"definition": base,
                                   "parameters": {k: repr(v) for k, v in c.values.items()}}),
                  c.nested(), dict(c.values)) for c in all_cases]
    param_units = {}
    for name in spec.parameters:
        inst, _, pname = name.partition(".")
        param_units[name] = vs.unit(inst, pname)
    meta = {"spec": spec.as_dict(), "seed": spec.seed, "provenance": prov, "runs": len(tasks),
            "definition": base, "run": run}
    series_units = {"time": "s", **{s: units[s] for s in spec.series}} if spec.series else {}
    schema = make_schema(param_units, {m.name: m.unit for m in metrics}, series_units, meta)
    return Prepared(spec, context, schema, all_cases, tasks, prov)


def check_range(spec: SweepSpec, name: str, variables: Mapping[str, Any],
                drawn: list[float]) -> None:
    """Every value parameter ``name`` may take within the FMU's declared min and max: a
    list's values and a distribution's bounds; where a normal distribution is not truncated
    and the FMU declares a bound, the values ``drawn`` for the runs. A SpecError naming the
    key otherwise, before any run rather than as failed runs."""
    inst, _, pname = name.partition(".")
    key = f"parameters.{name!r}"
    v = spec.parameters[name]
    if isinstance(v, Values):
        ends = [("", x) for x in v.values]
    else:
        ends = [("low", v.low), ("high", v.high)]
    for side, x in ends:
        if side and not math.isfinite(x):  # an untruncated normal distribution
            declared = variables[pname].min if side == "low" else variables[pname].max
            if declared is None:
                continue
            x, bound = (min(drawn) if side == "low" else max(drawn)), float(declared)
            if (x < bound) if side == "low" else (x > bound):
                raise spec.fail(f"{key}.{side}", f"missing: a draw of {x!r} lies "
                                f"{'below' if side == 'low' else 'above'} the declared "
                                f"{'min' if side == 'low' else 'max'} {bound!r} of {name}; "
                                f"truncate the distribution there ({side} = {bound!r})")
            continue
        try:
            check_parameter(inst, dict(variables), pname, x)
        except TopologyError as exc:
            raise spec.fail(key, str(exc)) from None


def run_sweep(spec: SweepSpec | str | Path | Mapping[str, Any], out: str | Path | None = None,
              workers: int | None = None, scheduler: str | None = None,
              timeout: float | None = None, progress: bool = True, plots: bool = True,
              flush_interval: float = 1.0, retries: int = 1,
              retry_crashed: bool = False) -> SweepResult:
    """Run every run of ``spec`` not already in ``out`` and return the spec's rows.

    Parameters
    ----------
    spec : a ``SweepSpec``, a TOML file or the TOML's data as a dict.
    out : the output directory (default ``results/sweeps/<spec name>``): the Parquet
        dataset in ``out/runs/``, ``summary.md`` and ``plots/`` beside it.
    workers : local worker processes (default one per core); ignored with ``scheduler``.
    scheduler : ``"tcp://HOST:PORT"`` of a Dask scheduler: run there instead.
    timeout : seconds a run may take before its worker is killed (default the spec's).
    progress : a progress bar (a terminal) or sparse progress lines (elsewhere).
    plots : write the summary table and the plots into ``out`` at the end.
    flush_interval : at most this many seconds of finished rows are held in memory.
    retries : times a run lost with its worker (``crashed``) is submitted again before it
        is stored as crashed (on Dask, after the scheduler's own ``allowed_failures``).
    retry_crashed : run again the runs stored as crashed; their new rows replace them.
    """
    t0 = time.perf_counter()
    spec = as_spec(spec)
    path = Path(out) if out is not None else paths.results_dir() / "sweeps" / spec.name
    described = path / DATASET / "_sweep.json"
    seed_source = "spec" if spec.seed is not None else "drawn"
    if spec.seed is None and described.exists():  # resume with the same draws
        recorded = json.loads(described.read_text()).get("seed")
        if recorded is not None:
            spec, seed_source = replace(spec, seed=int(recorded)), "recorded"
    spec = spec.with_seed()
    prepared = prepare(spec)
    store = ResultStore(path / DATASET, prepared.schema, flush_interval)
    done = store.done(redo=(CRASHED,) if retry_crashed else ())
    todo = [t for t in prepared.tasks if t.key not in done]
    timeout = spec.timeout if timeout is None else timeout
    executor: Any
    if scheduler is not None:
        from .cluster import DaskPool

        executor = DaskPool(prepared.context, scheduler, timeout)
    else:
        from .local import LocalPool

        executor = LocalPool(prepared.context, workers, timeout)
    store.write_description({"spec": spec.as_dict(), "seed": spec.seed,
                             "provenance": prepared.provenance,
                             "runs": len(prepared.tasks), "executor": executor.description})
    by_index = {c.index: c for c in prepared.cases}
    bar = SweepProgress(len(todo), spec.name, progress)
    ran, interrupted, lost = 0, False, Retries(retries)
    try:
        with stop_requests() as stop:
            for row in executor.run(todo, stop, lost):
                store.add(flat_row(row, by_index[row["index"]], prepared))
                bar.finished(row["status"])
                ran += 1
            interrupted = stop.requested and ran < len(todo)
    except KeyboardInterrupt:  # a second Ctrl-C, or one outside the main thread
        interrupted = True
    finally:
        store.flush()
        executor.close()
        bar.close()
    if retry_crashed:
        store.drop_replaced()
    table = store.read(t.key for t in prepared.tasks)
    result = SweepResult(path, table, spec, len(prepared.tasks), ran,
                         len(prepared.tasks) - len(todo), interrupted, executor.description,
                         time.perf_counter() - t0, retried=lost.used, seed_source=seed_source)
    if plots and table.num_rows:
        from .plots import write_report

        result.summary, result.plots = write_report(result)
    return result


def flat_row(row: Mapping[str, Any], case: Case, prepared: Prepared) -> dict[str, Any]:
    """A worker's row as the dataset's columns: run fields, parameters, metrics, series."""
    out: dict[str, Any] = {k: row.get(k) for k in
                           ("index", "key", "status", "message", "wall_time", "cpu_time",
                            "worker")}
    out.update(case.values)
    for m in prepared.context.metrics:
        out[m.name] = row["metrics"].get(m.name)
    for name in prepared.schema.names:
        if name.startswith(SERIES):
            out[name] = row["series"].get(name[len(SERIES):])
    return out
