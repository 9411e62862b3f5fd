"""Memory per create/run/free cycle of an FMU, and where what remains comes from.

A cycle is what the master does with one FMU in a long-lived process: ``Execution``
(``fmi2Instantiate``), setup and initialization, 100 ``fmi2DoStep`` of 1 ms, terminate,
``fmi2FreeInstance`` (the library stays loaded, as in ``cosim.execution``). Each measurement
runs in a fresh process (``--reps``, interleaved with the whole-system cycle): 300 warm-up
cycles, then ``--cycles`` measured ones, reporting per cycle

- RSS growth (``/proc/self/statm``; the target is < 1 KiB),
- pymalloc blocks still allocated (``sys.getallocatedblocks``),
- CPU time (``time.process_time``);

min and median over the processes, with the load average. A second row runs the 4-FMU
presliding loop with ``cosim.master.simulate`` per cycle (4 instantiations).

The attribution recomputes, from the objects themselves, what pythonfmu 0.7.0's
``findClass`` (PySlaveInstance.cpp) leaks at every ``fmi2Instantiate`` of a built FMU: the
``PySequence_List`` of the MRO it inspects (line 89), ``PyObject_Repr`` and
``PyUnicode_AsUTF8String`` of every class in it (line 94), ``PyUnicode_AsUTF8String`` of the
class name (line 101). Line 148's string is released by ``KernelSlave`` and line 116 is
patched (cosim/build/pythonfmu_patch.py); ``--fmu-dir`` measures FMUs built otherwise (an older
build), for comparison.

    python bench/bench_leak.py                  # about 1 minute
    python bench/bench_leak.py --reps 3 --cycles 2000
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

WARMUP = 300
MODEL = "UnitMass"


def _rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _cycle_one(vs):
    from cosim.engine.execution import Execution

    ex = Execution(vs)
    ex.instantiate()
    ex.setup_and_enter_initialization(0.0, 0.1)
    ex.exit_initialization(0.0)
    s = ex.slaves["m"]
    for k in range(100):
        s.fmi2DoStep(k * 1e-3, 1e-3)
    ex.terminate_and_free(0.1)


def attribution(model: str) -> list[tuple[str, int, int]]:
    """(source line, bytes, blocks) pythonfmu's findClass leaks per instantiation."""
    module = sys.modules.get(model)
    found = getattr(module, "_Found", None) or getattr(module, model, None)
    if found is None:
        return []
    mro = found.__mro__
    rows = [  # sys.getsizeof counts a list's item array and its GC header
        ("89: PySequence_List(__mro__), never released", sys.getsizeof(list(mro)), 2),
        ("94: PyObject_Repr(item) per MRO class",
         sum(sys.getsizeof(repr(c)) for c in mro), len(mro)),
        ("94: PyUnicode_AsUTF8String(repr) per MRO class",
         sum(sys.getsizeof(repr(c).encode()) for c in mro), len(mro)),
        ("101: PyUnicode_AsUTF8String(class name)", sys.getsizeof(model.encode()), 1),
    ]
    return rows


def worker(kind: str, fmu_dir: Path, cycles: int) -> dict:
    import dataclasses
    import gc

    from cosim.engine.system import Instance, System

    if kind == "one":
        vs = System((Instance("m", MODEL, {}),), (), fmu_dir=fmu_dir).validate()

        def cycle():
            _cycle_one(vs)
    else:
        from cosim.engine.master import simulate
        from cosim.topologies.presliding import presliding_loop

        loop = dataclasses.replace(presliding_loop(), fmu_dir=fmu_dir)

        def cycle():
            simulate(loop, 0.1, 1e-3)
    for _ in range(WARMUP):
        cycle()
    gc.collect()
    r0, b0, t0 = _rss(), sys.getallocatedblocks(), time.process_time()
    for _ in range(cycles):
        cycle()
    gc.collect()
    t1, r1, b1 = time.process_time(), _rss(), sys.getallocatedblocks()
    return {"rss": (r1 - r0) / cycles, "blocks": (b1 - b0) / cycles,
            "cpu_ms": 1e3 * (t1 - t0) / cycles, "attribution": attribution(MODEL),
            "sys_path": len(sys.path)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=5, help="fresh processes per cycle kind")
    ap.add_argument("--cycles", type=int, default=1000, help="measured cycles per process")
    ap.add_argument("--fmu-dir", default=None, help="FMUs to measure (default: build them)")
    ap.add_argument("--worker", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        kind, fmu_dir, cycles = args.worker
        print(json.dumps(worker(kind, Path(fmu_dir), int(cycles))))
        return 0
    if args.fmu_dir is None:
        from cosim.build import build_all

        build_all(ROOT / "fmus")
    fmu_dir = Path(args.fmu_dir or ROOT / "fmus").resolve()
    load0 = os.getloadavg()
    results: dict[str, list[dict]] = {"one": [], "loop": []}
    for _ in range(args.reps):
        for kind in results:  # interleaved
            out = subprocess.run([sys.executable, __file__, "--worker", kind, str(fmu_dir),
                                  str(args.cycles)], capture_output=True, text=True,
                                 check=True, cwd=ROOT)
            results[kind].append(json.loads(out.stdout.strip().splitlines()[-1]))
    load1 = os.getloadavg()
    print(f"bench_leak: {args.reps} processes x {args.cycles} cycles after {WARMUP} warm-up, "
          f"FMUs in {fmu_dir}; load {load0[0]:.2f} -> {load1[0]:.2f}")
    print("| cycle | RSS/cycle min [B] | median [B] | target | pymalloc blocks/cycle | "
          "CPU/cycle median [ms] |")
    print("|---|---|---|---|---|---|")
    names = {"one": f"{MODEL}: instantiate, init, 100 doSteps, terminate, free",
             "loop": "presliding loop simulate() (4 FMUs), 100 steps"}
    for kind, rs in results.items():
        rss = [r["rss"] for r in rs]
        target = "< 1024 per FMU" if kind == "one" else f"< {4 * 1024} (4 FMUs)"
        print(f"| {names[kind]} | {min(rss):.0f} | {statistics.median(rss):.0f} | {target} | "
              f"{statistics.median(r['blocks'] for r in rs):.2f} | "
              f"{statistics.median(r['cpu_ms'] for r in rs):.2f} |")
    rows = results["one"][0]["attribution"]
    if rows:
        total_b = sum(b for _, b, _ in rows)
        total_n = sum(n for _, _, n in rows)
        print(f"\nWhat pythonfmu 0.7.0 leaks per fmi2Instantiate of {MODEL} "
              f"(PySlaveInstance.cpp line: object sizes, before allocator rounding):")
        print("| line | bytes | blocks |\n|---|---|---|")
        for line, b, n in rows:
            print(f"| {line} | {b} | {n} |")
        print(f"| all | {total_b} | {total_n} |")
        measured = statistics.median(r["blocks"] for r in results["one"])
        print(f"\nmeasured pymalloc blocks per cycle {measured:.2f} vs attributed {total_n}; "
              f"sys.path length after the run: {results['one'][0]['sys_path']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
