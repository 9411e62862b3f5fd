"""``cosim``: list, build, run and reproduce the paper scenarios; export and run SSP packages.

``cosim run SCENARIO`` runs a paper scenario; ``cosim study SCENARIO`` its coupling-error
study (error vs communication step per coupling algorithm); ``cosim run FILE.ssp`` (or
``FILE.ssd``, or a folder) runs an SSP package (``cosim export-ssp TOPOLOGY`` writes one);
``cosim sweep SPEC`` runs a sweep spec (many runs, locally or on a Dask cluster);
``cosim fmu-env`` prints the environment a non-Python FMI host needs to load these pythonfmu
FMUs.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from .build import DEFAULT_DEST, build_all
from .report import Outcome, write_metrics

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
    outcome = module.run(RESULTS / name, quick=quick)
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
    path = export_topology(args.topology, out, DEFAULT_DEST, parameter_files=args.ssv)
    print(f"export-ssp: {args.topology} -> {path}")
    return 0


def _is_package(arg: str) -> bool:
    """``cosim run ARG`` names an SSP package (FILE.ssp, FILE.ssd or a folder), not a
    scenario."""
    if Path(arg).suffix.lower() in (".ssp", ".ssd"):
        return True
    if not Path(arg).is_dir():
        return False
    from .scenarios import SCENARIOS

    return arg not in SCENARIOS


def _run_ssp(args: argparse.Namespace) -> int:
    """Run an SSP package; a malformed one raises the TopologyError naming element and
    file. The package's private extraction is removed when the run ends, also on error."""
    from .master import simulate
    from .ssp import open_ssp

    path = Path(args.scenario)
    if not path.exists():
        raise SystemExit(f"no such SSP package: {path}")
    with open_ssp(path) as opened:
        system, exp = opened.system, opened.experiment
        stop = args.stop if args.stop is not None else exp.stop
        step = args.step if args.step is not None else exp.step
        if stop is None or step is None:
            raise SystemExit(f"{path}: no stop time or step in the package (SSP 1.0 has no "
                             f"standard step; none of the step annotations this reader "
                             f"knows is there): give --stop and --step")
        name = path.resolve().name if path.is_dir() else path.stem
        csv = Path(args.csv) if args.csv else RESULTS / "ssp" / f"{name}.csv"
        t = time.perf_counter()
        res = simulate(system, stop, step, start_time=exp.start, mode=args.mode, csv=csv)
    print(f"run: {path} ({len(system.instances)} instances, {len(res)} points, "
          f"mode {args.mode}) in {time.perf_counter() - t:.1f} s -> {csv}")
    return 0


def _sweep(args: argparse.Namespace) -> int:
    """``cosim sweep SPEC``: build, run the spec's runs not yet stored, print the summary.

    A bad spec raises an InputError (a SpecError) naming the file and the key."""
    from .sweep import load_spec, run_sweep

    spec = load_spec(args.spec)  # before building anything
    _build()
    res = run_sweep(spec, out=args.out, workers=args.workers, scheduler=args.scheduler,
                    timeout=args.timeout, plots=not args.no_plots)
    print(f"sweep: {res.spec.name}: {res.ran} runs made, {res.skipped} already stored, "
          f"{res.total} in the spec ({res.executor}) in {res.seconds:.1f} s -> {res.path}")
    if res.summary:
        print(res.summary)
    if res.interrupted:
        print(f"sweep: interrupted; {res.table.num_rows} of {res.total} runs stored in "
              f"{res.dataset}; run the same command again to resume", file=sys.stderr)
        return 130
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="cosim", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the scenarios and the FMUs")
    b = sub.add_parser("build", help="build every FMU into fmus/ (only changed ones)")
    b.add_argument("--force", action="store_true", help="rebuild all")
    r = sub.add_parser("run", help="build, then run one scenario into results/SCENARIO/; "
                       "or run an SSP package (FILE.ssp, FILE.ssd or a folder)")
    r.add_argument("scenario", help="a scenario name, or an SSP package: FILE.ssp, FILE.ssd "
                   "or a folder with SystemStructure.ssd")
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
    x.add_argument("--ssv", action="store_true", help="parameters in one .ssv file per "
                   "component beside the SSD (default: inline)")
    sub.add_parser("fmu-env", help="print the exports a C host needs to load these FMUs")
    st = sub.add_parser("study", help="build, then run a scenario's coupling-error study "
                        "(error vs step per algorithm) into results/SCENARIO/study/")
    st.add_argument("scenario", help="a scenario name (see 'cosim list')")
    st.add_argument("--quick", action="store_true", help="three steps instead of four")
    sw = sub.add_parser("sweep", help="build, then run a sweep spec (TOML) into a Parquet "
                        "dataset; a rerun skips the runs already stored")
    sw.add_argument("spec", help="the sweep spec, a TOML file (see README, 'Sweeps')")
    sw.add_argument("--out", default=None, help="output directory: the Parquet dataset in "
                    "OUT/runs/, summary.md, plots/ (default results/sweeps/<spec name>)")
    sw.add_argument("--workers", type=int, default=None,
                    help="local worker processes (default one per core)")
    sw.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                    help="run on this Dask scheduler's cluster (the 'cluster' extra)")
    sw.add_argument("--timeout", type=float, default=None,
                    help="seconds a run may take before its worker is killed")
    sw.add_argument("--no-plots", action="store_true", help="no summary table and plots")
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
        for entry in CATALOG:
            print(f"  {entry.model_name:34s} {entry.adapter} [{entry.domain}]")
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
    if args.command == "sweep":
        return _sweep(args)
    if args.command == "run" and _is_package(args.scenario):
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
    index = ["# frictioncosim results\n", "| scenario | report | time [s] |", "|---|---|---|"]
    index += [f"| {n} | [{n}/report.md]({n}/report.md) | {s:.1f} |" for n, s in timings]
    from .libcosim_parity import libcosim_available
    from .libcosim_parity import main as libcosim_parity

    why = libcosim_available()
    if why:
        print(f"libcosim parity: skipped ({why})")
    elif not args.quick:
        t_parity = time.perf_counter()
        libcosim_parity(["--out", str(RESULTS / "libcosim_parity.md")])
        timings.append(("libcosim parity", time.perf_counter() - t_parity))
        index.append("\nSecond master: [libcosim parity](libcosim_parity.md)")
    (RESULTS / "README.md").write_text("\n".join(index) + "\n")
    for n, s in timings:
        print(f"time: {n} {s:.1f} s")
    print(f"reproduce: done in {time.perf_counter() - t:.1f} s; metrics in "
          f"{RESULTS / 'metrics.csv'}, index in {RESULTS / 'README.md'}")
    return 0


def _terminated(signum: int, frame: object) -> None:
    raise SystemExit(128 + signum)


def entry() -> None:
    """The ``cosim`` command: ``main``'s exit code, through a normal interpreter exit.

    The FMUs' export library is patched so that its exit-time destructors are sound
    (``cosim.pythonfmu_patch``), so no path needs to skip teardown any more. SIGTERM ends the
    command like an error would (exit 143), so the ``atexit`` handlers still remove the
    temporary folders (``cosim.tempdirs``).
    """
    signal.signal(signal.SIGTERM, _terminated)
    sys.exit(main())


if __name__ == "__main__":
    entry()
