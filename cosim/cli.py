"""``cosim``: list, build, run and reproduce the paper scenarios; export and run SSP packages.

``cosim run SCENARIO`` runs a paper scenario; ``cosim study SCENARIO`` its coupling-error
study (error vs communication step per coupling algorithm); ``cosim run FILE.ssp`` runs an
SSP package (``cosim export-ssp TOPOLOGY`` writes one); ``cosim fmu-env`` prints the
environment a non-Python FMI host needs to load these pythonfmu FMUs.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .build import DEFAULT_DEST, build_all
from .report import Outcome, atomic_folder, write_metrics

RESULTS = Path("results")


def _build(force: bool = False) -> None:
    t = time.perf_counter()
    results = build_all(DEFAULT_DEST, force=force)
    built = [r.model_name for r in results if r.built]
    print(f"build: {len(results)} FMUs in {DEFAULT_DEST}/ ({len(built)} rebuilt"
          f"{': ' + ', '.join(built) if built else ''}) in {time.perf_counter() - t:.1f} s")


def _run(name: str, quick: bool) -> Outcome:
    from .scenarios import SCENARIOS

    if name not in SCENARIOS:
        raise SystemExit(f"unknown scenario {name!r}; have {sorted(SCENARIOS)}")
    module = SCENARIOS[name]
    print(f"run: {name} ({'quick' if quick else 'full'}) ...", flush=True)
    final = RESULTS / name
    # written to a temporary folder that replaces results/NAME only when the run completes
    # (an interrupted run leaves the old results whole); the study made earlier is kept
    with atomic_folder(final, keep=("study",)) as out:
        outcome = module.run(out, quick=quick)
    if outcome.report is not None:
        outcome.report = final / outcome.report.relative_to(out)
    for row in outcome.rows:
        if row["metric"].startswith("coupling error"):
            print(f"coupling error: {name} {row['case']}: {row['metric']} = "
                  f"{row['value']:.3e} {row['unit']} ({row['note']})")
    print(f"run: {name} done in {outcome.seconds:.1f} s -> {outcome.report}", flush=True)
    return outcome


def _study(name: str, quick: bool) -> float:
    """Run a scenario's coupling-error study into results/SCENARIO/study/; its time."""
    from .scenarios import SCENARIOS
    from .study import run_study

    if name not in SCENARIOS:
        raise SystemExit(f"unknown scenario {name!r}; have {sorted(SCENARIOS)}")
    module = SCENARIOS[name]
    if not getattr(module, "STUDY", ()):
        print(f"study: {name} defines no study cases")
        return 0.0
    t = time.perf_counter()
    out = RESULTS / name / "study"
    print(f"study: {name} ({'quick' if quick else 'full'}) ...", flush=True)
    run_study(module.STUDY, out, module.DEFAULT_STEP_WHY, quick=quick)
    seconds = time.perf_counter() - t
    print(f"study: {name} done in {seconds:.1f} s -> {out / 'study.md'}", flush=True)
    return seconds


def results_index(timings: list[tuple[str, float]], results: Path) -> list[str]:
    """The lines of results/README.md: per timed step of ``cosim reproduce`` (a scenario,
    its study, the libcosim parity) its time and a link, relative to ``results``, to what
    it wrote (only to a file that exists, so every link resolves)."""
    target = {f"{n} study": f"{n}/study/study.md" for n in _scenario_names()}
    target.update({n: f"{n}/report.md" for n in _scenario_names()})
    target["libcosim parity"] = "libcosim_parity.md"
    lines = ["# frictioncosim results\n", "| step | written | time [s] |", "|---|---|---|"]
    for name, seconds in timings:
        link = target.get(name)
        link = link if link and (results / link).exists() else None
        lines.append(f"| {name} | {f'[{link}]({link})' if link else '—'} | {seconds:.1f} |")
    if (results / "metrics.csv").exists():
        lines.append("\nAll metrics: [metrics.csv](metrics.csv)")
    return lines


def _scenario_names() -> list[str]:
    from .scenarios import SCENARIOS

    return list(SCENARIOS)


def _export_ssp(args: argparse.Namespace) -> int:
    from .ssp import export_topology
    from .topologies import TOPOLOGIES

    if args.list or not args.topology:
        for name, top in TOPOLOGIES.items():
            print(f"  {name:26s} step {top.step:g} s, horizon {top.stop:g} s [{top.scenario}]")
        return 0 if args.list else 2
    if args.topology not in TOPOLOGIES:
        raise SystemExit(f"unknown topology {args.topology!r}; have {sorted(TOPOLOGIES)}")
    _build()
    out = Path(args.output) if args.output else RESULTS / "ssp" / f"{args.topology}.ssp"
    path = export_topology(args.topology, out, DEFAULT_DEST)
    print(f"export-ssp: {args.topology} -> {path}")
    return 0


def _run_ssp(args: argparse.Namespace) -> int:
    from .master import simulate
    from .ssp import read_ssp

    path = Path(args.scenario)
    if not path.exists():
        raise SystemExit(f"no such SSP package: {path}")
    system, exp = read_ssp(path)
    stop = args.stop if args.stop is not None else exp.stop
    step = args.step if args.step is not None else exp.step
    if stop is None or step is None:
        raise SystemExit(f"{path}: no stop time / step in its DefaultExperiment; give "
                         f"--stop and --step")
    csv = Path(args.csv) if args.csv else RESULTS / "ssp" / f"{path.stem}.csv"
    t = time.perf_counter()
    res = simulate(system, stop, step, start_time=exp.start, mode=args.mode, csv=csv)
    print(f"run: {path} ({len(system.instances)} instances, {len(res)} points, "
          f"mode {args.mode}) in {time.perf_counter() - t:.1f} s -> {csv}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="cosim", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the scenarios and the FMUs")
    b = sub.add_parser("build", help="build every FMU into fmus/ (only changed ones)")
    b.add_argument("--force", action="store_true", help="rebuild all")
    r = sub.add_parser("run", help="build, then run one scenario into results/SCENARIO/; "
                       "or run FILE.ssp")
    r.add_argument("scenario", help="a scenario name, or an SSP package FILE.ssp")
    r.add_argument("--quick", action="store_true", help="short horizons (smoke run)")
    r.add_argument("--mode", choices=("exact", "delayed", "gauss-seidel", "iterative"),
                   default="exact", help="coupling mode for FILE.ssp (default exact)")
    r.add_argument("--stop", type=float, default=None, help="stop time for FILE.ssp [s]")
    r.add_argument("--step", type=float, default=None, help="step for FILE.ssp [s]")
    r.add_argument("--csv", default=None, help="result CSV for FILE.ssp "
                   "(default results/ssp/<name>.csv)")
    x = sub.add_parser("export-ssp", help="build, then write a topology as an SSP package")
    x.add_argument("topology", help="a registered topology name (see 'cosim export-ssp --list')"
                   , nargs="?")
    x.add_argument("-o", "--output", default=None, help="FILE.ssp (default results/ssp/NAME.ssp)")
    x.add_argument("--list", action="store_true", help="list the topology names")
    sub.add_parser("fmu-env", help="print the exports a C host needs to load these FMUs")
    st = sub.add_parser("study", help="build, then run a scenario's coupling-error study "
                        "(error vs step per algorithm) into results/SCENARIO/study/")
    st.add_argument("scenario", help="a scenario name (see 'cosim list')")
    st.add_argument("--quick", action="store_true", help="three steps instead of four")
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
    if args.command == "fmu-env":
        from .fmu_env import exports

        print(exports())
        return 0
    if args.command == "export-ssp":
        return _export_ssp(args)
    if args.command == "run" and args.scenario.endswith(".ssp"):
        return _run_ssp(args)
    if args.command in ("run", "study"):
        from .scenarios import SCENARIOS

        if args.scenario not in SCENARIOS:  # before building anything
            raise SystemExit(f"unknown scenario {args.scenario!r}; have {sorted(SCENARIOS)}")
    _build()
    if args.command == "run":
        _run(args.scenario, args.quick)
        return 0
    if args.command == "study":
        _study(args.scenario, args.quick)
        return 0
    from .scenarios import SCENARIOS

    t = time.perf_counter()
    rows, timings = [], []
    for name in SCENARIOS:
        if not args.quick:  # the study first, so the scenario's report includes its plots
            timings.append((f"{name} study", _study(name, quick=False)))
        outcome = _run(name, args.quick)
        rows += outcome.rows
        timings.append((name, outcome.seconds))
    write_metrics(RESULTS / "metrics.csv", rows)
    from .libcosim_parity import libcosim_available
    from .libcosim_parity import main as libcosim_parity

    why = libcosim_available()
    if why:
        print(f"libcosim parity: skipped ({why})")
    elif not args.quick:
        t_parity = time.perf_counter()
        libcosim_parity(["--out", str(RESULTS / "libcosim_parity.md")])
        timings.append(("libcosim parity", time.perf_counter() - t_parity))
    (RESULTS / "README.md").write_text("\n".join(results_index(timings, RESULTS)) + "\n")
    for n, s in timings:
        print(f"time: {n} {s:.1f} s")
    print(f"reproduce: done in {time.perf_counter() - t:.1f} s; metrics in "
          f"{RESULTS / 'metrics.csv'}, index in {RESULTS / 'README.md'}")
    return 0


def entry() -> None:
    """The ``cosim`` command: ``main``, then exit without interpreter teardown (see
    ``cosim.execution.exit_without_teardown``)."""
    from .execution import exit_without_teardown

    try:
        code = main()
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        if not isinstance(exc.code, int) and exc.code is not None:
            print(exc.code, file=sys.stderr)
    exit_without_teardown(code)


if __name__ == "__main__":
    entry()
