"""Benchmark of the sweep engine: runs per second per executor, set-up per run.

Every figure is measured in a fresh process of this script (``--worker CASE``), the cases
interleaved over ``--reps`` rounds (so a change of machine load hits every case alike);
min and median over the rounds are printed with the 1-minute load average before and after
each measurement. CPU time is ``time.process_time`` in the process that spends it.

1. Runs per second of the presliding loop (``presliding``: 1 s at 1 ms, 1000 steps, every
   output recorded, metrics RMD and peak error) over ``--runs`` stiffnesses, by
   - ``local-1``, ``local-2``: the local pool with 1 and 2 worker processes;
   - ``cluster-2``: a 2-worker ``LocalCluster`` (threads_per_worker=1), started before the
     clock starts.
   The executor is timed on its own (``prepare`` and the start of the cluster outside the
   clock; the pool's start-up and the first instantiation in each worker inside it):
   ``wall`` runs/s over all runs, ``steady`` runs/s over the second half of the rows (start-up
   excluded), ``CPU/run`` the median of the rows' ``cpu_time`` (worker-side
   ``process_time`` of one run). Target: steady local-2 / local-1 >= 1.9 on an idle 2-core
   machine.
2. Set-up per run: a run of one 1 ms step (so nearly all of it is set-up and teardown),
   repeated ``--setup-runs`` times in one process after a warm-up, either on one reused
   ``Simulation`` (fmi2Reset, setup, initialization, terminate) or as a fresh ``simulate``
   each time (FMU2Slave, fmi2Instantiate, ..., fmi2FreeInstance; the libraries stay
   loaded). Target: < 2 ms with reuse.

    python bench/bench_sweep.py [--runs 40] [--reps 3] [--setup-runs 200]
        [--out results/bench_sweep.md]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

EXECUTORS = ("local-1", "local-2", "cluster-2")
SETUPS = ("setup-reused", "setup-fresh")


def load() -> float:
    return os.getloadavg()[0]


def spec(runs: int) -> Any:
    from cosim.sweep import MetricSpec, SweepSpec, Values

    return SweepSpec(topology="presliding", fmu_dir=ROOT / "fmus", stop=1.0, step=1e-3,
                     name="bench", parameters={"friction.S": Values(tuple(
                         1e3 * (1.0 + k / runs) for k in range(runs)))},
                     metrics=(MetricSpec("rmd", "rmd"), MetricSpec("peak", "peak_error")),
                     signals={"error": "pid.e"})


def executor_case(case: str, runs: int) -> dict[str, Any]:
    """One executor over ``runs`` runs, timed in this (fresh) process."""
    from cosim.sweep.runner import prepare

    prepared = prepare(spec(runs).with_seed())
    cluster = None
    if case.startswith("cluster"):
        from cosim.sweep.cluster import DaskPool, local_cluster

        cluster = local_cluster(int(case.split("-")[1]))
        pool: Any = DaskPool(prepared.context, cluster.scheduler_address)
    else:
        from cosim.sweep.local import LocalPool

        pool = LocalPool(prepared.context, int(case.split("-")[1]))
    l0, c0, t0 = load(), time.process_time(), time.perf_counter()
    stamps, cpu, statuses = [], [], []
    for row in pool.run(prepared.tasks):
        stamps.append(time.perf_counter() - t0)
        cpu.append(row["cpu_time"])
        statuses.append(row["status"])
    wall = time.perf_counter() - t0
    parent_cpu = time.process_time() - c0
    pool.close()
    if cluster is not None:
        cluster.close()
    half = len(stamps) // 2
    return {"case": case, "runs": len(stamps), "ok": statuses.count("ok"), "wall": wall,
            "rate": len(stamps) / wall,
            "steady": (len(stamps) - half) / (stamps[-1] - stamps[half - 1]),
            "cpu_per_run": statistics.median(c for c in cpu if c is not None),
            "parent_cpu": parent_cpu, "load": (l0, load())}


def setup_case(case: str, n: int) -> dict[str, Any]:
    """Set-up per run: ``n`` runs of one step, reused Simulation or fresh simulate."""
    import dataclasses

    from cosim.engine.master import Simulation, simulate
    from cosim.topologies.presliding import presliding_loop

    system = dataclasses.replace(presliding_loop(1e3), fmu_dir=ROOT / "fmus")
    l0 = load()
    walls, cpus = [], []
    with Simulation(system, 1e-3) as sim:
        for k in range(n + 5):  # the first five warm up (libraries, extractions, caches)
            t, c = time.perf_counter(), time.process_time()
            if case == "setup-reused":
                sim.run(1e-3)
            else:
                simulate(system, 1e-3, 1e-3)
            if k >= 5:
                walls.append(time.perf_counter() - t)
                cpus.append(time.process_time() - c)
    return {"case": case, "runs": n, "wall_min": min(walls),
            "wall_median": statistics.median(walls), "cpu_min": min(cpus),
            "cpu_median": statistics.median(cpus), "load": (l0, load())}


def fresh(case: str, args: argparse.Namespace) -> dict[str, Any]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "r.json"
        subprocess.run([sys.executable, __file__, "--worker", case, "--runs", str(args.runs),
                        "--setup-runs", str(args.setup_runs), "--result", str(out)],
                       check=True, env=env, cwd=ROOT)
        return dict(json.loads(out.read_text()))


def spread(values: list[float], digits: str = ".3g") -> str:
    return f"{min(values):{digits}} / {statistics.median(values):{digits}}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=40)
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--setup-runs", type=int, default=200)
    p.add_argument("--out", default=str(ROOT / "results" / "bench_sweep.md"))
    p.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    p.add_argument("--result", default=None, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker:  # a normal exit: the patched export library's teardown is sound
        r = setup_case(args.worker, args.setup_runs) if args.worker in SETUPS else \
            executor_case(args.worker, args.runs)
        Path(args.result).write_text(json.dumps(r))
        return

    from cosim.build import build_all

    build_all(ROOT / "fmus")
    results: dict[str, list[dict[str, Any]]] = {c: [] for c in EXECUTORS + SETUPS}
    for rep in range(args.reps):
        for case in EXECUTORS + SETUPS:
            r = fresh(case, args)
            results[case].append(r)
            print(f"round {rep + 1}: {case}: " + ", ".join(
                f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                for k, v in r.items() if k != "case"), flush=True)

    def loads(case: str) -> str:
        ls = [x for r in results[case] for x in r["load"]]
        return f"{min(ls):.2f}-{max(ls):.2f}"

    lines = [f"# Sweep benchmark ({os.cpu_count()} cores, {args.reps} rounds, fresh "
             f"processes, interleaved; min / median)", "",
             f"Presliding loop, 1 s at 1 ms (1000 steps), {args.runs} runs per case.", "",
             "| executor | wall runs/s | steady runs/s | CPU per run [ms] | supervisor CPU "
             "[s] | ok runs | load (1 min) |", "|---|---|---|---|---|---|---|"]
    for case in EXECUTORS:
        rs = results[case]
        lines.append(
            f"| {case} | {spread([r['rate'] for r in rs])} | "
            f"{spread([r['steady'] for r in rs])} | "
            f"{spread([1e3 * r['cpu_per_run'] for r in rs])} | "
            f"{spread([r['parent_cpu'] for r in rs])} | "
            f"{min(r['ok'] for r in rs)}/{args.runs} | {loads(case)} |")
    s1 = [r["steady"] for r in results["local-1"]]
    s2 = [r["steady"] for r in results["local-2"]]
    sc = [r["steady"] for r in results["cluster-2"]]
    ratio = [b / a for a, b in zip(s1, s2)]
    ratio_c = [b / a for a, b in zip(s1, sc)]
    cpu1 = statistics.median(r["cpu_per_run"] for r in results["local-1"])
    cpu2 = statistics.median(r["cpu_per_run"] for r in results["local-2"])
    lines += ["", f"Speed-up, steady runs/s, local-2 / local-1 per round: {spread(ratio)} "
              f"(max {max(ratio):.3g}; target >= 1.9 on an idle machine); cluster-2 / "
              f"local-1: {spread(ratio_c)}.",
              f"CPU per run with 2 workers / with 1: {cpu2 / cpu1:.3g} (1 = the second "
              "worker adds no work per run: what is missing from 2x in wall time is CPU "
              "the machine's other load took).", "",
              "| set-up per run (one 1 ms step) | wall [ms] | CPU [ms] | load (1 min) |",
              "|---|---|---|---|"]
    for case in SETUPS:
        rs = results[case]
        lines.append(f"| {case} | {spread([1e3 * r['wall_min'] for r in rs])} (min) / "
                     f"{spread([1e3 * r['wall_median'] for r in rs])} (median) | "
                     f"{spread([1e3 * r['cpu_min'] for r in rs])} (min) / "
                     f"{spread([1e3 * r['cpu_median'] for r in rs])} (median) | "
                     f"{loads(case)} |")
    reused = statistics.median(r["cpu_median"] for r in results["setup-reused"]) * 1e3
    lines += ["", f"Set-up with reuse, median CPU {reused:.3g} ms per run (target < 2 ms): "
              f"{'met' if reused < 2.0 else 'NOT met'}."]
    text = "\n".join(lines) + "\n"
    print("\n" + text)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(f"-> {out}")


if __name__ == "__main__":
    main()
