"""cosim: build the FMUs, run the paper scenarios, co-simulate SSP packages and single FMUs.

Commands (cosim COMMAND --help for each):
  list         the scenarios and the FMUs
  build        build every FMU (only changed or damaged ones)
  run          a paper scenario, an SSP package (FILE.ssp, FILE.ssd, a folder) or one FMU
  study        a scenario's coupling-error study (error vs step, every coupling algorithm)
  reproduce    every study and scenario (quick or full), the index of results, the metrics
  sweep        a sweep spec (TOML) or a robustness study: many runs, locally or on Dask
  export-ssp   write a registered topology as an SSP package
  info         what an FMU declares
  validate     check FMUs against the FMI 2.0 standard (fmpy's validation)
  check        the compliance suite on one FMU, against the contract it claims
  fmu-env      the environment a non-Python FMI host needs to load these FMUs

The FMU folder is --fmu-dir, else $COSIM_FMU_DIR, else the project's fmus/; results go
under --output-dir, else $COSIM_RESULTS_DIR, else the project's results/ (never the
current directory).

Exit codes: 0 success; 1 a run that started and failed (an FMU refused a call, an
iteration did not converge; a sweep with any run not ok); 2 bad input (arguments, topology,
files); 130 interrupted (Ctrl-C); 143 terminated (SIGTERM).
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import sys
import time
import traceback
import zipfile
from collections.abc import Callable, Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any, NoReturn

from . import interrupt, paths
from .errors import InputError, OptionError, RunError
from .reproduce import (
    build_fmus,
    coupling_error_study,
    one_line,
    reproduce,
    run_scenario,
    scenario,
)

LOG = logging.getLogger("cosim")
EXIT_OK, EXIT_RUN_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


class UsageError(InputError):
    """The command line is wrong (argparse's complaint, one line)."""


class _Parser(argparse.ArgumentParser):
    """argparse that raises one UsageError line instead of printing usage and exiting."""

    def error(self, message: str) -> NoReturn:
        where = f"{self.prog}: " if " " in self.prog else ""  # a command's parser names it
        raise UsageError(f"{where}{message} (see '{self.prog} --help')")


# --- the steps shared by commands -------------------------------------------------------
# --- argument checks ----------------------------------------------------------------------
def _time(text: str) -> float:
    """A finite time [s] on the command line."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite time")
    return value


def _positive(text: str) -> float:
    value = _time(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive time")
    return value


def _at_least(least: int) -> Callable[[str], int]:
    """An argparse type: a whole number of at least ``least``."""
    def whole(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if value < least:
            raise argparse.ArgumentTypeError(f"{text!r} is not at least {least}")
        return value

    return whole


_count = _at_least(1)


def _start_values(pairs: Sequence[str] | None) -> dict[str, Any]:
    """``NAME VALUE ...`` as start values: true/false, whole numbers, numbers, or text."""
    pairs = list(pairs or [])
    if len(pairs) % 2:
        raise OptionError(f"--start-values takes NAME VALUE pairs; {pairs[-1]!r} has no "
                          f"value")
    out: dict[str, Any] = {}
    for name, text in zip(pairs[::2], pairs[1::2]):
        low = text.lower()
        value: Any
        if low in ("true", "false"):
            value = low == "true"
        else:
            try:
                value = int(text)
            except ValueError:
                try:
                    value = float(text)
                except ValueError:
                    value = text
        out[name] = value
    return out


def _decimation(interval: float | None, step: float) -> int:
    """The recorder's decimation for ``--output-interval`` (a whole multiple of the step)."""
    if interval is None:
        return 1
    k = round(interval / step)
    if k < 1 or abs(k * step - interval) > 1e-9 * interval:
        raise OptionError(f"--output-interval {interval!r} s is not a whole multiple of the "
                          f"communication step {step!r} s")
    return k


def _refuse(args: argparse.Namespace, names: Sequence[str], why: str) -> None:
    """An option given where it does not apply is an error, never silently ignored."""
    given = [n for n in names if getattr(args, n.replace("-", "_"), None) not in (None, False)]
    if given:
        raise OptionError(f"{', '.join('--' + n for n in given)}: {why}")


def _existing_file(path: Path, what: str) -> Path:
    if not path.exists():
        raise OptionError(f"no such {what}: {path}")
    return path


def _fmu_file(path: Path) -> Path:
    """An FMU file that exists and is a zip archive (a one-line error otherwise)."""
    _existing_file(path, "FMU file")
    if not zipfile.is_zipfile(path):
        raise OptionError(f"{path}: not an FMU (an FMU is a zip archive)")
    return path


# --- commands -------------------------------------------------------------------------------
def cmd_list(args: argparse.Namespace) -> int:
    from components.catalog import CATALOG

    from .scenarios import SCENARIOS
    from .topologies import TOPOLOGIES

    print("scenarios:")
    for name, m in SCENARIOS.items():
        print(f"  {name:20s} {m.TITLE}")
    from .studies import studies

    print("robustness studies (cosim sweep NAME [--quick]):")
    for name, m in studies().items():
        print(f"  {name:26s} {m.TITLE}")
    print("topologies (cosim export-ssp NAME):")
    for name, top in TOPOLOGIES.items():
        print(f"  {name:26s} step {top.step:g} s, horizon {top.stop:g} s [{top.scenario}]")
    print("FMUs:")
    for entry in CATALOG:
        print(f"  {entry.model_name:34s} {entry.adapter} [{entry.domain}]")
    return EXIT_OK


def cmd_build(args: argparse.Namespace) -> int:
    build_fmus(args.force)
    return EXIT_OK


def cmd_fmu_env(args: argparse.Namespace) -> int:
    from .build.fmu_env import exports

    print(exports())
    return EXIT_OK


def cmd_run(args: argparse.Namespace) -> int:
    target = args.target
    if target.lower().endswith(".fmu"):
        return _run_fmu(args)
    if _is_package(target):
        return _run_package(args)
    scenario(target)  # before building anything
    _refuse(args, ["mode", "stop", "step", "start", "csv", "record", "start-values",
                   "output-interval", "coupling-error", "algebraic-loops", "interface",
                   "unconnected", "non-finite"],
            f"applies to an SSP package or an FMU run, not to the scenario {target!r} (its "
            f"horizons and steps are the paper's; use --quick for short ones)")
    build_fmus()
    run_scenario(target, args.quick)
    return EXIT_OK


def _is_package(arg: str) -> bool:
    """``cosim run ARG`` names an SSP package (FILE.ssp, FILE.ssd or a folder)."""
    if Path(arg).suffix.lower() in (".ssp", ".ssd"):
        return True
    from .scenarios import SCENARIOS

    return Path(arg).is_dir() and arg not in SCENARIOS


def _simulate_and_write(system: Any, args: argparse.Namespace, stop: float, step: float,
                        start: float, name: str, what: str, unconnected: str = "warn") -> int:
    from .engine.master import simulate

    csv = Path(args.csv) if args.csv else paths.results_dir() / "runs" / f"{name}.csv"
    loops = args.algebraic_loops or "error"
    t = time.perf_counter()
    res = simulate(system, stop, step, start_time=start, mode=args.mode or "exact",
                   record=args.record, decimation=_decimation(args.output_interval, step),
                   csv=csv, progress=name, algebraic_loops=loops,
                   unconnected=args.unconnected or unconnected,
                   non_finite=args.non_finite or "error")
    ended = (f", ended at t = {res.info['terminated_at']!r} s by instance "
             f"{res.info['terminated_by']!r}" if "terminated_by" in res.info else "")
    print(f"run: {what} ({len(system.instances)} instances, {len(res)} points, mode "
          f"{res.info['mode']}{ended}) in {time.perf_counter() - t:.1f} s -> {csv}")
    for output in args.coupling_error or ():
        from .accuracy.richardson import estimate_coupling_error

        est = estimate_coupling_error(system, stop, step, output, mode=args.mode or "exact",
                                      algebraic_loops=loops)
        order = f", observed order {est['order']:.2f}" if math.isfinite(est["order"]) else ""
        why = "" if est["reliable"] else f"; {est['why']}"
        print(f"coupling error: {output}: max {est['max_abs']:.3e} at t = {est['at_time']:g} s "
              f"(relative {est['relative']:.2e}; {est['method']}{order}{why})")
    return EXIT_OK


def _run_package(args: argparse.Namespace) -> int:
    """Run an SSP package; a malformed one is a TopologyError naming element and file. The
    package's private extraction is removed when the run ends, also on error."""
    from .ssp import open_ssp

    _refuse(args, ["quick"], "applies to a paper scenario")
    _refuse(args, ["interface"], "applies to an FMU run (a package's components say theirs "
                                 "with implementation=\"CoSimulation\" or \"ModelExchange\")")
    path = Path(args.target)
    with open_ssp(path) as opened:
        system, exp = opened.system, opened.experiment
        if args.start_values:
            raise OptionError("--start-values applies to an FMU run (a package binds its "
                              "parameters itself)")
        stop = args.stop if args.stop is not None else exp.stop
        step = args.step if args.step is not None else exp.step
        if stop is None or step is None:
            give = " and ".join(o for o, v in (("--stop", stop), ("--step", step)) if v is None)
            raise OptionError(f"{path}: {exp.missing(stop is None, step is None)}: give {give}")
        name = path.resolve().name if path.is_dir() else path.stem
        start = args.start if args.start is not None else exp.start
        try:
            return _simulate_and_write(system, args, stop, step, start, name, str(path))
        except (InputError, RunError) as exc:  # named by member: the extraction goes now
            exc.args = (opened.package.shown(str(exc)),)
            raise


def _run_fmu(args: argparse.Namespace) -> int:
    """Run one FMU on its own (as ``fmpy simulate``): its inputs at their start values (or
    those given), its DefaultExperiment unless told otherwise."""
    from .engine.system import Instance, System, model_description

    _refuse(args, ["quick"], "applies to a paper scenario")
    path = _fmu_file(Path(args.target)).resolve()
    md = model_description(path)
    de = md.defaultExperiment
    start = args.start if args.start is not None else float(
        de.startTime if de is not None and de.startTime is not None else 0.0)
    stop = args.stop if args.stop is not None else (
        float(de.stopTime) if de is not None and de.stopTime is not None else start + 1.0)
    step = args.step if args.step is not None else (
        float(de.stepSize) if de is not None and de.stepSize is not None else
        (stop - start) / 500)
    system = System((Instance(md.modelName, str(path), _start_values(args.start_values),
                              interface=args.interface),))
    # one FMU alone: every input is open by construction (as in fmpy), so not listed
    return _simulate_and_write(system, args, stop, step, start, path.stem, str(path),
                               unconnected="ignore")


def cmd_study(args: argparse.Namespace) -> int:
    scenario(args.scenario)
    build_fmus()
    coupling_error_study(args.scenario, args.quick)
    return EXIT_OK


def cmd_export_ssp(args: argparse.Namespace) -> int:
    from .ssp import export_topology
    from .topologies import TOPOLOGIES, topology

    if args.list:
        for name, top in TOPOLOGIES.items():
            print(f"  {name:26s} step {top.step:g} s, horizon {top.stop:g} s [{top.scenario}]")
        return EXIT_OK
    if not args.topology:
        raise OptionError("give a topology name (see 'cosim export-ssp --list')")
    topology(args.topology)  # an unknown name, before building anything
    build_fmus()
    out = Path(args.output) if args.output else (
        paths.results_dir() / "ssp" / f"{args.topology}.ssp")
    path = export_topology(args.topology, out, paths.fmu_dir(), parameter_files=args.ssv)
    print(f"export-ssp: {args.topology} -> {path}")
    return EXIT_OK


def cmd_sweep(args: argparse.Namespace) -> int:
    """Build, run the spec's runs not yet stored, print the summary (a bad spec is an
    InputError naming the file and the key, before anything is built). A registered study's
    name runs that study (``--quick``: its quick variant) and writes its report."""
    from .studies import studies
    from .sweep import load_spec, run_sweep

    # a registered name is the study, unless a spec file of that name is here (a folder
    # of that name is likely the study's own output)
    if args.spec in studies() and not Path(args.spec).is_file():
        return _sweep_study(args)
    _refuse(args, ["quick"], f"applies to a registered study ({', '.join(studies())}), not "
            "to a sweep spec")
    spec = load_spec(_existing_file(Path(args.spec), "sweep spec (nor a registered study: "
                                    f"{', '.join(studies())})"))
    build_fmus()
    out = args.out or (paths.results_dir() / "sweeps" / spec.name)
    res = run_sweep(spec, out=out, workers=args.workers, scheduler=args.scheduler,
                    timeout=args.timeout, plots=not args.no_plots, retries=args.retries,
                    retry_crashed=args.retry_crashed)
    print(f"sweep: {res.spec.name}: {res.ran} runs made, {res.skipped} already stored, "
          f"{res.total} in the spec ({res.executor}) in {res.seconds:.1f} s -> {res.path}")
    if res.seed_note:
        print(f"sweep: {res.spec.name}: {res.seed_note}")
    if res.summary:
        print(res.summary)
    print(f"sweep: {res.spec.name}: {res.outcome()}",
          file=sys.stderr if res.interrupted else sys.stdout)
    if res.interrupted:
        return EXIT_INTERRUPTED
    return EXIT_OK if res.all_ok else EXIT_RUN_FAILED


def _sweep_study(args: argparse.Namespace) -> int:
    """``cosim sweep STUDY [--quick]``: the study's sweeps, its report and findings."""
    from .studies.run import print_outcome, run_study

    _refuse(args, ["no-plots"], "a study always writes its report and its figures")
    build_fmus()
    try:
        outcome = run_study(args.spec, args.quick, out=args.out, workers=args.workers,
                            scheduler=args.scheduler, timeout=args.timeout,
                            retries=args.retries, retry_crashed=args.retry_crashed,
                            say=print)
    except KeyboardInterrupt:
        print(f"sweep: {args.spec}: interrupted; the runs made are stored, run the same "
              "command again to resume", file=sys.stderr)
        raise
    print_outcome(outcome)
    return EXIT_OK


def cmd_info(args: argparse.Namespace) -> int:
    """What an FMU declares: identity, interfaces, experiment, variables."""
    from .engine.system import model_description

    path = _fmu_file(Path(args.fmu))
    md = model_description(path)
    interfaces = [n for n, el in (("Co-Simulation", md.coSimulation),
                                  ("Model Exchange", md.modelExchange)) if el is not None]
    de = md.defaultExperiment
    lines = [f"{path}", f"  model         {md.modelName} (FMI {md.fmiVersion})",
             f"  description   {md.description or '-'}",
             f"  generated by  {md.generationTool or '-'}",
             f"  GUID          {md.guid}",
             f"  interfaces    {', '.join(interfaces) or '-'}"]
    if de is not None:
        lines.append(f"  experiment    start {de.startTime}, stop {de.stopTime}, step "
                     f"{de.stepSize}, tolerance {de.tolerance}")
    lines += ["", "  name                          causality   type     unit       start  "
              "description"]
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""
        lines.append(f"  {v.name:29s} {v.causality:11s} {v.type:8s} {unit:10s} "
                     f"{'' if v.start is None else v.start!s:>6s}  {v.description or ''}")
    print("\n".join(lines))
    return EXIT_OK


def cmd_validate(args: argparse.Namespace) -> int:
    """fmpy's FMI 2.0 validation of the FMUs given (default: every catalog FMU, built)."""
    from fmpy.validation import validate_fmu

    if args.fmus:
        files = [_fmu_file(Path(f)) for f in args.fmus]
    else:
        from components.catalog import CATALOG

        build_fmus()
        files = [paths.fmu_dir() / f"{s.model_name}.fmu" for s in CATALOG]
    bad = 0
    for f in files:
        problems = validate_fmu(str(f))
        bad += bool(problems)
        print(f"{f}: {'valid' if not problems else f'{len(problems)} problem(s)'}")
        for p in problems:
            print(f"  {p}")
    return EXIT_RUN_FAILED if bad else EXIT_OK


def cmd_check(args: argparse.Namespace) -> int:
    """The compliance suite on one FMU: the table on stdout (and --output, --junit); exit 1
    if a required check failed, or a recommended one with --strict, or a contract asked
    for. A bad argument is an OptionError (exit 2) before any check runs."""
    from .check import check_fmu

    report = check_fmu(_fmu_file(Path(args.fmu)), contract=args.contract,
                       mapping=args.map, bound=args.bound, timeout=args.timeout,
                       examples=args.examples, donor=args.donor,
                       strict=True if args.strict else None, only=args.only,
                       start_values=_start_values(args.start_values))
    report.write(markdown=Path(args.output) if args.output else None,
                 junit=Path(args.junit) if args.junit else None)
    print(report.markdown(), end="", flush=True)
    return report.exit_code


def cmd_reproduce(args: argparse.Namespace) -> int:
    reproduce(args.quick, args.jobs)
    return EXIT_OK


# --- the parser ---------------------------------------------------------------------------
def _package_version() -> str:
    try:
        return version("frictioncosim")
    except PackageNotFoundError:
        return "unknown (not installed)"


def parser() -> argparse.ArgumentParser:
    """The ``cosim`` command line (plain-text help; every option checked when parsed)."""
    common = _Parser(add_help=False)
    for flags, kw in ((("--fmu-dir",), dict(metavar="DIR", help="the FMU folder (default "
                                                "$COSIM_FMU_DIR, else the project's fmus/)")),
                      (("--output-dir",), dict(metavar="DIR", help="where results go "
                                               "(default $COSIM_RESULTS_DIR, else the "
                                               "project's results/)")),
                      (("--log-level",), dict(choices=("debug", "info", "warning", "error"),
                                              help="what is logged (default warning; debug "
                                                   "also shows the traceback of an internal "
                                                   "error)"))):
        common.add_argument(*flags, default=argparse.SUPPRESS, **kw)

    from .engine.algorithm import ALIASES, LOOP_SOLVERS, MODES
    from .engine.finite import NON_FINITE
    from .engine.master import UNCONNECTED

    top = _Parser(prog="cosim", description=__doc__, parents=[common],
                  formatter_class=argparse.RawDescriptionHelpFormatter)
    top.add_argument("--version", action="version", version=f"cosim {_package_version()}")
    sub = top.add_subparsers(dest="command", required=True, metavar="COMMAND",
                             parser_class=_Parser)

    def command(name: str, handler: Callable[[argparse.Namespace], int], help_: str
                ) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_, description=help_, parents=[common])
        p.set_defaults(handler=handler)
        return p

    command("list", cmd_list, "list the scenarios, the studies, the topologies and the FMUs")
    b = command("build", cmd_build, "build every FMU into the FMU folder (only changed or "
                "damaged ones)")
    b.add_argument("--force", action="store_true", help="rebuild all")
    r = command("run", cmd_run, "run a paper scenario into <results>/SCENARIO/, or an SSP "
                "package (FILE.ssp, FILE.ssd, a folder) or one FMU (FILE.fmu) into "
                "<results>/runs/NAME.csv")
    r.add_argument("target", help="a scenario name, FILE.ssp, FILE.ssd, a folder with "
                   "SystemStructure.ssd, or FILE.fmu")
    r.add_argument("--quick", action="store_true", help="short horizons (a scenario's smoke "
                   "run)")
    r.add_argument("--mode", choices=MODES + tuple(ALIASES), default=None,
                   help="coupling mode of a package run (default exact; jacobi = exact)")
    r.add_argument("--start", type=_time, default=None, help="start time [s]")
    r.add_argument("--stop", type=_time, default=None, help="stop time [s]")
    r.add_argument("--step", type=_positive, default=None, help="communication step [s]")
    r.add_argument("--output-interval", type=_positive, default=None, metavar="DT",
                   help="record every DT seconds (a whole multiple of the step)")
    r.add_argument("--record", nargs="+", default=None, metavar="VAR",
                   help="outputs to record as instance.variable (default all)")
    r.add_argument("--start-values", nargs="+", default=None, metavar="NAME VALUE",
                   help="an FMU run's start values of parameters and inputs")
    r.add_argument("--interface", choices=("cs", "me"), default=None,
                   help="the interface an FMU run uses: cs (Co-Simulation) or me (Model "
                        "Exchange, integrated by the master); default cs where the FMU has it")
    r.add_argument("--algebraic-loops", choices=LOOP_SOLVERS, default=None,
                   help="a package or FMU run's algebraic loops: error (default; the loop is "
                        "named), iterate (fixed-point iteration) or aitken (with Aitken "
                        "relaxation)")
    r.add_argument("--csv", default=None, help="the result CSV (default "
                   "<results>/runs/NAME.csv)")
    r.add_argument("--unconnected", choices=UNCONNECTED, default=None,
                   help="an input no connection feeds and no start value is given for: "
                        "warn (listed once; the default for a package), error (exit 2) or "
                        "ignore (the default for one FMU, whose inputs are all open)")
    r.add_argument("--non-finite", choices=NON_FINITE, default=None,
                   help="an output that turns NaN or infinite: error (default: the run stops, "
                        "exit 1, partial CSV kept), warn (said once, the run goes on) or "
                        "ignore")
    r.add_argument("--coupling-error", nargs="+", default=None, metavar="VAR",
                   help="also estimate these outputs' coupling error: against the monolithic "
                        "reference where every FMU has a kernel here, else by step halving "
                        "(Richardson)")
    st = command("study", cmd_study, "run a scenario's coupling-error study (error vs step "
                 "per algorithm) into <results>/SCENARIO/study/")
    st.add_argument("scenario", help="a scenario name (see 'cosim list')")
    st.add_argument("--quick", action="store_true", help="three steps instead of four")
    rep = command("reproduce", cmd_reproduce, "build, run every robustness study, then every "
                  "paper scenario with its coupling-error study, write the results index and "
                  "metrics")
    rep.add_argument("--quick", action="store_true", help="short horizons and the studies' "
                     "quick variants (smoke run)")
    rep.add_argument("--jobs", type=_count, default=None, help="paper scenarios run at once, "
                     "each in a worker process (default one per core)")
    sw = command("sweep", cmd_sweep, "run a sweep spec (TOML) or a registered robustness "
                 "study into Parquet datasets; a rerun skips the runs already stored")
    sw.add_argument("spec", help="the sweep spec, a TOML file (see README, 'Sweeps'), or a "
                    "study's name (see 'cosim list')")
    sw.add_argument("--quick", action="store_true", help="a study's quick variant")
    sw.add_argument("--out", default=None, help="the sweep's folder: the Parquet dataset "
                    "in OUT/runs/, summary.md, plots/ (default <results>/sweeps/NAME)")
    sw.add_argument("--workers", type=_count, default=None,
                    help="local worker processes (default one per core)")
    sw.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                    help="run on this Dask scheduler's cluster (the 'cluster' extra)")
    sw.add_argument("--timeout", type=_positive, default=None,
                    help="seconds a run may take before its worker is killed")
    sw.add_argument("--retries", type=_at_least(0), default=1, metavar="N",
                    help="times a run lost with its worker (a worker process or Dask worker "
                    "that died) is submitted again before it is stored as crashed "
                    "(default 1)")
    sw.add_argument("--retry-crashed", action="store_true",
                    help="run again the runs stored as crashed (the new rows replace them)")
    sw.add_argument("--no-plots", action="store_true", help="no summary table and plots")
    x = command("export-ssp", cmd_export_ssp, "write a registered topology as an SSP "
                "package")
    x.add_argument("topology", nargs="?", help="a topology name (see --list)")
    x.add_argument("-o", "--output", default=None,
                   help="FILE.ssp (default <results>/ssp/NAME.ssp)")
    x.add_argument("--list", action="store_true", help="list the topology names")
    x.add_argument("--ssv", action="store_true", help="parameters in one .ssv file per "
                   "component beside the SSD (default: inline)")
    i = command("info", cmd_info, "print what an FMU declares")
    i.add_argument("fmu", help="FILE.fmu")
    v = command("validate", cmd_validate, "validate FMUs (default: every catalog FMU, "
                "built first); exit 1 if any has a problem")
    v.add_argument("fmus", nargs="*", metavar="FILE.fmu")
    from .check import DEFAULT_EXAMPLES, DEFAULT_TIMEOUT, KINDS

    c = command("check", cmd_check, "check one FMU (any tool's, CS or ME) against FMI 2.0 "
                "and the contract it claims, every check in a child process and graded "
                "required, recommended or contract; exit 1 if a required check (or a "
                "contract asked for, or with --strict a recommended one) fails")
    c.add_argument("fmu", help="FILE.fmu")
    c.add_argument("--contract", choices=KINDS + ("auto",), default="auto",
                   help="the contract to hold it to (default auto: the one the FMU declares, "
                        "else the one whose ports it has)")
    c.add_argument("--map", action="append", default=None, metavar="PORT=VARIABLE",
                   help="a contract port (or parameter) under another name, e.g. F=tau; "
                        "F=-tau_load for the opposite sign; repeat or separate by commas")
    c.add_argument("--bound", default=None, metavar="EXPR",
                   help="friction: |F| <= EXPR, over parameters and inputs (e.g. 'Fs' or "
                        "'Fs + 0.1 * abs(v)'), instead of the declared bound")
    c.add_argument("--output", default=None, metavar="FILE.md", help="also write the table")
    c.add_argument("--junit", default=None, metavar="FILE.xml", help="write JUnit XML")
    c.add_argument("--timeout", type=_positive, default=DEFAULT_TIMEOUT, metavar="S",
                   help=f"seconds one check may take (default {DEFAULT_TIMEOUT:g})")
    c.add_argument("--examples", type=_count, default=DEFAULT_EXAMPLES, metavar="N",
                   help=f"hypothesis examples of the passivity check (default "
                        f"{DEFAULT_EXAMPLES})")
    c.add_argument("--donor", default=None, metavar="FILE.fmu",
                   help="another FMU of the same tool for the foreign-state misuse cases")
    c.add_argument("--strict", action="store_true",
                   help="hold an FMU of another tool to the recommended grade too (units, "
                        "descriptions, misuse, bounds, NaN inputs): failures, not warnings "
                        "(always so for this project's FMUs)")
    c.add_argument("--start-values", nargs="+", default=None, metavar="NAME VALUE",
                   help="parameters and inputs set before every check (as for cosim run), "
                        "e.g. --start-values damper.d 0")
    c.add_argument("--only", action="append", default=None, metavar="CHECK",
                   help="run only this check (repeat)")
    command("fmu-env", cmd_fmu_env, "print the exports a C host needs to load these FMUs")
    return top


def _configure(args: argparse.Namespace) -> None:
    """Logging, the FMU and results folders (as environment variables, so that worker
    processes see them too), and progress on every long run."""
    from .progress import report_long_runs

    level = getattr(args, "log_level", None) or "warning"
    logging.basicConfig(level=level.upper(), format="cosim: %(levelname)s: %(message)s")
    for option, variable in (("fmu_dir", paths.FMU_DIR_VARIABLE),
                             ("output_dir", paths.RESULTS_DIR_VARIABLE)):
        value = getattr(args, option, None)
        if value is not None:
            os.environ[variable] = str(Path(value).expanduser().resolve())
    report_long_runs(True)


def main(argv: Sequence[str] | None = None) -> int:
    """Parse, run one command, map what went wrong to one line and an exit code."""
    args: argparse.Namespace | None = None
    try:
        args = parser().parse_args(argv)
        _configure(args)
        code: int = args.handler(args)
        return code
    except InputError as exc:
        _say(exc)
        return EXIT_BAD_INPUT
    except RunError as exc:
        _say(exc)
        return EXIT_RUN_FAILED
    except (OSError, zipfile.BadZipFile) as exc:  # an unreadable or unwritable file
        _say(exc)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # noqa: BLE001 - a bug: still one line unless asked for more
        debug = args is not None and getattr(args, "log_level", None) == "debug"
        if debug:
            traceback.print_exc()
        print(f"cosim: internal error: {type(exc).__name__}: {one_line(exc)}"
              + ("" if debug else " (rerun with --log-level debug for the traceback)"),
              file=sys.stderr)
        return EXIT_RUN_FAILED


def _say(exc: BaseException) -> None:
    print(f"cosim: error: {one_line(exc)}", file=sys.stderr)


def entry() -> None:
    """The ``cosim`` command: ``main``'s exit code, through a normal interpreter exit.

    The FMUs' export library is patched so that its exit-time destructors are sound
    (``cosim.pythonfmu_patch``), so no path needs to skip teardown. SIGTERM ends the command
    like an error would (exit 143), so the ``atexit`` handlers still remove the temporary
    folders (``cosim.tempdirs``); Ctrl-C during a simulation is taken at the end of the
    communication step (``cosim.interrupt``), so no FMU sees it, and exits 130.
    """
    interrupt.install()  # SIGINT, SIGTERM between communication steps, never in an FMU call
    sys.exit(main())


if __name__ == "__main__":
    entry()
