"""CPU per FMU-step of each friction FMU against LuGre's (issue 33: within 2x for N <= 10).

Each friction FMU alone, driven through its FMI C interface as the master's generated loop
drives an FMU (``bench/loops.py`` ``bare``: preallocated ctypes buffers, fmi2SetReal of x, v,
F_applied, fmi2DoStep, fmi2GetReal of F) along a prescribed motion x = A sin(w t) that
crosses presliding and sliding twice per period (A = 100 um, 5 Hz, 1 ms steps), at the
presliding-loop scale (1 N, 1e5 N/m contact). Every case runs in a fresh process (timed with
``time.process_time`` around the stepping loop only), the cases interleaved round after
round; min and median per FMU-step with the 1-minute load, and the ratio to LuGre's (min
over min, median over median). Maxwell-slip and GMS run at N = 1, 5 and 10.

    python bench/bench_friction.py [--steps N] [--reps R]
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

BENCH = Path(__file__).resolve().parent
if str(BENCH) not in sys.path:
    sys.path.insert(0, str(BENCH))

import loops  # noqa: E402

STIFF = {"sigma0": 1e5, "sigma1": 300.0, "sigma2": 0.0, "Fc": 1.0, "Fs": 1.2, "vs": 1e-2}
CASES: dict[str, tuple[str, dict[str, float]]] = {
    "LuGre": ("LuGreTranslational", {**STIFF, "z0": 0.0}),
    "Karnopp": ("KarnoppFrictionTranslational", {"Fc": 1.0, "Fs": 1.2, "vs": 1e-2}),
    "Dahl": ("DahlTranslational", {"sigma0": 1e5, "Fc": 1.0}),
    "ElastoPlastic": ("ElastoPlasticTranslational", {**STIFF, "beta": 0.5}),
    **{f"MaxwellSlip N={n}": ("MaxwellSlipTranslational", {"N": n}) for n in (1, 5, 10)},
    **{f"GMS N={n}": ("GMSTranslational", {"N": n}) for n in (1, 5, 10)},
}
AMPLITUDE, FREQUENCY, STEP = 1e-4, 5.0, 1e-3


def worker(label: str, steps: int) -> dict[str, Any]:
    """One case: instantiate as the master does, then the timed stepping loop."""
    from fmpy import fmi2 as f2

    from cosim.engine.execution import Execution
    from cosim.engine.system import Instance, System

    model, params = CASES[label]
    vs = System((Instance("friction", model, params),)).validate()
    ex = Execution(vs, logging_on=False)
    ex.instantiate()
    try:
        ex.setup_and_enter_initialization(0.0, steps * STEP)
        ex.exit_initialization(0.0)
        s = ex.slaves["friction"]
        var = vs.variables["friction"]
        set_real, do_step, get_real = (s._lean[f"fmi2{n}"] for n in ("SetReal", "DoStep",
                                                                      "GetReal"))
        c = s.handle
        vr_in = (f2.fmi2ValueReference * 3)(*(var[n].valueReference for n in ("x", "v",
                                                                            "F_applied")))
        vr_out = (f2.fmi2ValueReference * 1)(var["F"].valueReference)
        n_in, n_out = ctypes.c_size_t(3), ctypes.c_size_t(1)
        u, y = (ctypes.c_double * 3)(), (ctypes.c_double * 1)()
        T, H, ONE = ctypes.c_double(), ctypes.c_double(), f2.fmi2Boolean(f2.fmi2True)
        w = 2.0 * math.pi * FREQUENCY
        xs = [AMPLITUDE * math.sin(w * k * STEP) for k in range(steps + 1)]
        bad, work = 0, 0.0
        t0 = time.process_time()
        for k in range(steps):
            u[0], u[1] = xs[k], (xs[k + 1] - xs[k]) / STEP
            bad |= set_real(c, vr_in, n_in, u)
            T.value, H.value = k * STEP, STEP
            bad |= do_step(c, T, H, ONE)
            bad |= get_real(c, vr_out, n_out, y)
            work += y[0] * (xs[k + 1] - xs[k])
        cpu = time.process_time() - t0
        if bad > 1:
            raise RuntimeError(f"{label}: an FMI call returned above fmi2Warning")
        ex.terminate(steps * STEP)
    finally:
        ex.free()
    return {"cpu": cpu, "fmus": 1, "steps": steps, "work": work}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--reps", type=int, default=5, help="rounds of fresh processes")
    args = ap.parse_args(argv)
    from cosim.build import build_all

    built = [b.model_name for b in build_all(only=sorted({m for m, _ in CASES.values()}))
             if b.built]
    print(f"build_all: rebuilt {built or 'none'}")
    load0 = os.getloadavg()[0]
    cases = [loops.Case(label, (label, str(args.steps)), script=Path(__file__).resolve())
             for label in CASES]
    runs = loops.interleaved(cases, args.reps)
    per = {label: loops.min_median(loops.per_fmu_step(runs[label])) for label in CASES}
    base = per["LuGre"]
    print(f"\n{args.steps} steps of {STEP:g} s per run, {args.reps} rounds of fresh processes; "
          f"load {load0:.2f} at start, {os.getloadavg()[0]:.2f} at end")
    print(f"{'model':<18}{'us CPU/FMU-step min':>21}{'median':>9}{'/ LuGre min':>13}"
          f"{'median':>9}{'work/cycle':>12}  <= 2x?")
    for label, (lo, med) in per.items():
        work = runs[label][0]["work"] / (args.steps * STEP * FREQUENCY)
        ok = lo / base[0] <= 2.0
        print(f"{label:<18}{lo:>21.2f}{med:>9.2f}{lo / base[0]:>13.2f}{med / base[1]:>9.2f}"
              f"{work:>12.3g}  {'yes' if ok else 'NO'}")
    return 0


if __name__ == "__main__":
    if sys.argv[1:2] == ["--worker"]:
        print(json.dumps(worker(sys.argv[2], int(sys.argv[3]))), flush=True)
        raise SystemExit(0)
    raise SystemExit(main())
