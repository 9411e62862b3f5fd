"""``cosim``: list, build, run and reproduce the paper scenarios."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .build import DEFAULT_DEST, build_all
from .report import write_metrics

RESULTS = Path("results")


def _build(force: bool = False) -> None:
    t = time.perf_counter()
    results = build_all(DEFAULT_DEST, force=force)
    built = [r.model_name for r in results if r.built]
    print(f"build: {len(results)} FMUs in {DEFAULT_DEST}/ ({len(built)} rebuilt"
          f"{': ' + ', '.join(built) if built else ''}) in {time.perf_counter() - t:.1f} s")


def _run(name: str, quick: bool) -> object:
    from .scenarios import SCENARIOS

    if name not in SCENARIOS:
        raise SystemExit(f"unknown scenario {name!r}; have {sorted(SCENARIOS)}")
    module = SCENARIOS[name]
    print(f"run: {name} ({'quick' if quick else 'full'}) ...", flush=True)
    outcome = module.run(RESULTS / name, quick=quick)
    for row in outcome.rows:
        if row["metric"].startswith("coupling error"):
            print(f"coupling error: {name} {row['case']}: {row['metric']} = "
                  f"{row['value']:.3e} {row['unit']} ({row['note']})")
    print(f"run: {name} done in {outcome.seconds:.1f} s -> {outcome.report}", flush=True)
    return outcome


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="cosim", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the scenarios and the FMUs")
    b = sub.add_parser("build", help="build every FMU into fmus/ (only changed ones)")
    b.add_argument("--force", action="store_true", help="rebuild all")
    r = sub.add_parser("run", help="build, then run one scenario into results/SCENARIO/")
    r.add_argument("scenario")
    r.add_argument("--quick", action="store_true", help="short horizons (smoke run)")
    rep = sub.add_parser("reproduce", help="build, run every scenario, write results/")
    rep.add_argument("--quick", action="store_true", help="short horizons (smoke run)")
    args = parser.parse_args(argv)

    if args.command == "list":
        from components.catalog import CATALOG

        from .scenarios import SCENARIOS

        print("scenarios:")
        for name, m in SCENARIOS.items():
            print(f"  {name:20s} {m.TITLE}")
        print("FMUs:")
        for s in CATALOG:
            print(f"  {s.model_name:34s} {s.adapter} [{s.domain}]")
        return 0
    if args.command == "build":
        _build(args.force)
        return 0
    _build()
    if args.command == "run":
        _run(args.scenario, args.quick)
        return 0
    from .scenarios import SCENARIOS

    t = time.perf_counter()
    rows, timings = [], []
    for name in SCENARIOS:
        outcome = _run(name, args.quick)
        rows += outcome.rows
        timings.append((name, outcome.seconds))
    write_metrics(RESULTS / "metrics.csv", rows)
    index = ["# frictioncosim results\n", "| scenario | report | time [s] |", "|---|---|---|"]
    index += [f"| {n} | [{n}/report.md]({n}/report.md) | {s:.1f} |" for n, s in timings]
    (RESULTS / "README.md").write_text("\n".join(index) + "\n")
    for n, s in timings:
        print(f"time: {n} {s:.1f} s")
    print(f"reproduce: done in {time.perf_counter() - t:.1f} s; metrics in "
          f"{RESULTS / 'metrics.csv'}, index in {RESULTS / 'README.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
