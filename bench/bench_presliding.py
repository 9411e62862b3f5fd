"""What each layer of a co-simulated loop costs, in CPU time (default: the presliding loop).

The layers of ``bench/loops.py``, each computing the same trajectory, each in a fresh
process and timed alone (``time.process_time`` around its stepping loop), the variants
interleaved over ``--reps`` rounds; min and median per FMU-step with the load:

- ``kernels``: the kernels alone, called as the adapter calls them (no FMI);
- ``adapters``: the pythonfmu adapters called from Python as pythonfmu's C++ layer calls
  them (no FMI C layer);
- ``bare``: the master's fmi2DoStep / GetReal / SetReal calls in generated straight-line
  code on preallocated buffers;
- ``master``: ``cosim.master.simulate`` (exact, every output recorded).

The split per communication step (kernels, + adapters, + the C layer, + the master) is
taken from the mins; the final value of every output is compared bitwise across the
variants.

    python bench/bench_presliding.py [--system presliding|hdd|c-chain] [--steps N]
        [--reps R] [--show-code] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import sys
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
if str(BENCH) not in sys.path:
    sys.path.insert(0, str(BENCH))

import loops  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--system", choices=sorted(loops.SYSTEMS), default="presliding")
    ap.add_argument("--steps", type=int, default=20000, help="communication steps")
    ap.add_argument("--reps", type=int, default=3, help="rounds of fresh processes")
    ap.add_argument("--show-code", action="store_true", help="print the generated loops")
    ap.add_argument("--profile", action="store_true",
                    help="also one master run under cProfile (CPU timer), top entries")
    args = ap.parse_args(argv)
    from cosim.build import build_all

    built = [b.model_name for b in build_all() if b.built]
    print(f"build_all: rebuilt {built or 'none'}")
    variants = ["kernels", "adapters", "bare", "master"]
    if args.system == "c-chain":  # C FMUs: no kernels, no adapters
        variants = ["bare", "master"]
    factory, step = loops.SYSTEMS[args.system]
    if args.show_code:
        for v in variants[:-1]:
            print(loops.VARIANTS[v](factory(), step, 10)["source"])
    load0 = os.getloadavg()[0]
    cases = [loops.Case(v, (v, "--system", args.system, "--steps", str(args.steps)))
             for v in variants]
    runs = loops.interleaved(cases, args.reps)
    per = {v: loops.per_fmu_step(runs[v]) for v in variants}
    fmus = runs[variants[0]][0]["fmus"]
    print(f"\n{args.system}: {fmus} FMUs, {args.steps} steps of {step:g} s; {args.reps} "
          f"rounds of fresh processes; load {load0:.2f} at start, "
          f"{os.getloadavg()[0]:.2f} at end")
    print(f"{'variant':<10}{'us CPU/FMU-step min':>21}{'median':>9}{'x bare (min)':>14}")
    lows = {v: min(per[v]) for v in variants}
    for v in variants:
        print(f"{v:<10}{lows[v]:>21.2f}{loops.min_median(per[v])[1]:>9.2f}"
              f"{lows[v] / lows['bare']:>14.2f}")
    layers, prev = [], 0.0
    for v in variants:
        layers.append(f"{'+ ' if prev else ''}{v} {(lows[v] - prev) * fmus:.1f} us")
        prev = lows[v]
    print("per communication step (mins): " + ", ".join(layers)
          + f" = {lows['master'] * fmus:.1f} us")
    finals = {v: runs[v][0]["final"] for v in variants}
    same = all(f == finals["master"] for f in finals.values())
    print(f"final value of every output: bitwise the same in every variant: "
          f"{'yes' if same else 'NO'}")
    if args.profile:
        from cosim.engine.master import simulate

        system = factory()
        simulate(system, 100 * step, step)
        prof = cProfile.Profile(time.process_time)
        prof.enable()
        simulate(system, args.steps * step, step)
        prof.disable()
        print("\ncProfile of one master run (CPU timer; inflates Python calls):")
        pstats.Stats(prof, stream=sys.stdout).sort_stats("tottime").print_stats(15)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
