"""What the master's safety nets and its one definition of a connection cost, in CPU time.

1. The non-finite check (``cosim.engine.finite.FiniteCheck``, issue 28): the presliding loop
   (4 pythonfmu FMUs, h = 1 ms, every output recorded) with ``non_finite="error"`` (the
   default: the check on) against ``non_finite="ignore"`` (no check observer at all).
   Target: the check costs < 3 % (judged on the mins).
2. The master against a checkout before a change (``--before REV``, default the commit
   before issue 25's ``Transform``/interpreter work): the same loop, this tree against
   that one's (``git archive``), both with every output recorded. Target: within noise
   (the ratio's min and median around 1).

Each case runs in a fresh process (``bench/loops.py --worker master``), the cases
interleaved round after round so the machine's load hits them alike; min / median of CPU
microseconds per FMU-step over the rounds, with the 1-minute load at start and end.

    python bench/bench_checks.py [--steps N] [--reps R] [--before REV]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH))

import loops  # noqa: E402
from bench_master import before_tree  # noqa: E402

BEFORE = "0ee9aa8"  # main before issue 25 (Transform, plain interpreter)
CHECK_TARGET = 0.03


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--before", default=BEFORE, help="the checkout to compare the master with")
    a = ap.parse_args()
    args = ("master", "--system", "presliding", "--steps", str(a.steps))
    cases = [loops.Case("check on", (*args, "--non-finite", "error")),
             loops.Case("check off", (*args, "--non-finite", "ignore")),
             loops.Case("before", args, root=before_tree(a.before))]
    start = os.getloadavg()[0]
    runs = loops.interleaved(cases, a.reps)
    us = {label: loops.per_fmu_step(r) for label, r in runs.items()}
    print(f"\nload {start:.2f} -> {os.getloadavg()[0]:.2f}; {a.reps} rounds of {a.steps} steps")
    for label, xs in us.items():
        lo, med = loops.min_median(xs)
        print(f"  {label:10s} {lo:6.2f} / {med:6.2f} us per FMU-step (min / median)")
    on, off, before = (loops.min_median(us[k]) for k in ("check on", "check off", "before"))
    cost = (on[0] / off[0] - 1, on[1] / off[1] - 1)
    print(f"non-finite check: {cost[0]:+.1%} / {cost[1]:+.1%} (target < {CHECK_TARGET:.0%}): "
          f"{'met' if cost[0] < CHECK_TARGET else 'NOT met'}")
    print(f"master now (check on) / before {a.before}: {on[0] / before[0]:.3f} / "
          f"{on[1] / before[1]:.3f}; check off / before: {off[0] / before[0]:.3f} / "
          f"{off[1] / before[1]:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
