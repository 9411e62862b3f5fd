"""Running a robustness study: its sweeps, its CPU time, its report.

``run_study(name, quick)`` runs every sweep of the study's variant with ``run_sweep`` into
``<results>/sweeps/NAME/<sweep>/`` (a Parquet dataset each, resumed like any sweep), hands
the rows to the study's ``analyse`` and writes ``report.md`` (the findings first, as
computed statements), ``findings.json`` (the same as data) and the figures into
``figures/``. The CPU time is measured with ``os.times()``: this process and its worker
processes (children, counted once they have ended), beside the sum of the runs' own CPU
times (which is all a Dask cluster's remote work shows).
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .. import paths
from .. import provenance as prov
from ..atomic import write_text
from ..reporting.report import atomic_folder, doc_link, fmt, table
from ..sweep import SweepResult, SweepSpec, run_sweep
from ..sweep.local import cpu_since
from ..sweep.spec import Distribution, Values
from . import study, study_dir
from .analysis import Finding

QUICK_BUDGET, FULL_BUDGET = 60.0, 600.0  # [s] CPU on this 2-core machine [choice: issue 18]


@dataclass
class StudyRun:
    """What ``analyse`` reads: the study's variant, its specs and their sweeps' rows."""

    name: str
    quick: bool
    specs: Mapping[str, SweepSpec]
    results: Mapping[str, SweepResult]

    def rows(self, sweep: str) -> list[dict[str, Any]]:
        """The rows of one sweep, in run order."""
        return self.results[sweep].rows()

    @property
    def variant(self) -> str:
        return "quick" if self.quick else "full"


@dataclass
class Analysis:
    """A study's findings, its report sections (markdown) and the notes of its header."""

    findings: list[Finding]
    sections: list[str] = field(default_factory=list)
    setup: str = ""  # what varies, the grid or draws, the horizon and why (markdown)


@dataclass
class CPU:
    """CPU seconds of a study: this process, its ended worker processes, the runs' own."""

    parent: float
    children: float
    runs: float
    wall: float

    @property
    def total(self) -> float:
        return self.parent + self.children


@dataclass
class StudyOutcome:
    """What a study left: its folder, report, findings, CPU time, counts."""

    name: str
    quick: bool
    path: Path
    report: Path
    findings: list[Finding]
    cpu: CPU
    runs: int
    failed: int
    interrupted: bool = False


def run_study(name: str, quick: bool = False, out: str | Path | None = None,
              workers: int | None = None, scheduler: str | None = None,
              timeout: float | None = None, progress: bool = True,
              specs: Mapping[str, SweepSpec] | None = None,
              say: Callable[[str], None] | None = None, retries: int = 1,
              retry_crashed: bool = False) -> StudyOutcome:
    """Run the study ``name`` (its quick or full variant) and write its report.

    Parameters
    ----------
    out : the study's folder (default ``<results>/sweeps/NAME``).
    workers, scheduler, timeout, progress, retries, retry_crashed : as for ``run_sweep``.
    specs : the sweeps to run instead of the study's own (tests force a metric this way).
    say : a function taking one line of progress per sweep (default: none).
    """
    module = study(name)
    path = Path(out) if out is not None else study_dir(name)
    specs = dict(specs) if specs is not None else module.specs(quick)
    t0, wall0 = os.times(), time.perf_counter()
    results: dict[str, SweepResult] = {}
    for key, spec in specs.items():
        spec = replace(spec, name=f"{name}.{key}")
        res = run_sweep(spec, out=path / key, workers=workers, scheduler=scheduler,
                        timeout=timeout, progress=progress, plots=False, retries=retries,
                        retry_crashed=retry_crashed)
        results[key] = res
        if say is not None:
            c = res.counts()
            say(f"study: {name}: {key}: {res.total} runs ({res.ran} made, {res.skipped} "
                f"stored before; {c['ok']} ok) in {res.seconds:.1f} s")
        if res.interrupted:
            raise KeyboardInterrupt
    run = StudyRun(name, quick, specs, results)
    with atomic_folder(path / "figures") as figures:
        analysis = module.analyse(run, figures)
    parent, children = cpu_since(t0)
    rows = [r for res in results.values() for r in res.rows()]
    cpu = CPU(parent=parent, children=children, runs=sum(r["cpu_time"] or 0.0 for r in rows),
              wall=time.perf_counter() - wall0)
    failed = sum(r["status"] != "ok" for r in rows)
    text = report_text(module, run, analysis, cpu, path, workers)
    report = path / "report.md"
    write_text(report, text)
    write_text(path / "findings.json", json.dumps(findings_data(run, analysis, cpu, rows),
                                              indent=1, default=str) + "\n")
    return StudyOutcome(name, quick, path, report, analysis.findings, cpu, len(rows), failed)


# --- the report -------------------------------------------------------------------------------
def report_text(module: Any, run: StudyRun, analysis: Analysis, cpu: CPU, path: Path,
                workers: int | None) -> str:
    """report.md: header with the CPU time, the findings, the study's sections, the runs."""
    scenario = module.SCENARIO
    scenario_report = paths.results_dir() / scenario / "report.md"
    rel = os.path.relpath(scenario_report, path.resolve())
    scenario_link = f"[{scenario}/report.md]({Path(rel).as_posix()})" + (
        "" if scenario_report.exists() else
        f" (written by `cosim run {scenario}`, or by `cosim reproduce` after its studies)")
    budget = QUICK_BUDGET if run.quick else FULL_BUDGET
    rows = [r for res in run.results.values() for r in res.rows()]
    ok = sum(r["status"] == "ok" for r in rows)
    n_workers = {res.executor for res in run.results.values()}
    head = (
        f"# {module.TITLE}\n\n"
        f"Robustness study of the scenario `{scenario}`: the paper's loop and every design "
        f"value in {doc_link(f'scenarios/{scenario}.md', path)}; what this study varies, "
        f"what it holds and why in {doc_link('studies.md', path)}; the scenario's own "
        f"report: {scenario_link}.\n\n"
        f"Run: {run.variant} variant, {len(rows)} runs in {len(run.results)} sweeps "
        f"({ok} ok, {len(rows) - ok} failed), {', '.join(sorted(n_workers))}. "
        f"CPU time {cpu.total:.1f} s: this process {cpu.parent:.1f} s, its worker processes "
        f"{cpu.children:.1f} s (the runs' own CPU times sum to {cpu.runs:.1f} s); wall time "
        f"{cpu.wall:.1f} s. Budget [choice]: the {run.variant} variant stays under "
        f"{budget:g} s of CPU time on a 2-core machine: "
        + ("within it." if cpu.total <= budget else
           f"over it by {cpu.total - budget:.1f} s on this run (a loaded machine, or a "
           "smaller grid is needed).") + "\n\n"
        + analysis.setup + "\n\n"
        "Coupling error: every run co-simulates at the scenario's communication step; the "
        "scenario's report gives that step's coupling error at the design point (its "
        "coupling-error study and the Richardson estimate). This study does not estimate it "
        "per run, so off the design point the findings cannot judge how much of a "
        "difference is coupling error; differences within the stated resolutions are ties "
        "either way.\n\n"
    )
    findings = ["## Findings\n",
                "Each statement is computed from the runs by the criterion after it; a tie "
                "(a difference within the stated resolution) is never a benefit, and no "
                "percentage is formed over a baseline within the resolution.\n"]
    for i, f in enumerate(analysis.findings, 1):
        findings.append(f"{i}. **{f.topic[:1].upper() + f.topic[1:]}.** {f.statement} "
                        f"*Criterion: {f.criterion}.*")
    return (head + "\n".join(findings) + "\n\n" + "\n".join(analysis.sections) + "\n"
            + runs_section(run) + "\n" + provenance_section(run))


def runs_section(run: StudyRun) -> str:
    """One line per sweep: topology, what varies, runs, failures, CPU; failure reasons."""
    lines, failures = [], []
    for key, res in run.results.items():
        spec = run.specs[key]
        rows = res.rows()
        varied = []
        for n, v in spec.parameters.items():
            if isinstance(v, Values):
                varied.append(f"{n} ({len(v.values)} values)")
            elif isinstance(v, Distribution):
                varied.append(f"{n} ({v.kind})")
        bad = [r for r in rows if r["status"] != "ok"]
        failures += [f"- `{key}` run {r['index']}: {r['status']}: {r['message']}"
                     for r in bad[:5]]
        lines.append((key, _topology(spec), "; ".join(varied) or "—",
                      f"{spec.samples} {spec.sampling}" if spec.samples else "—",
                      fmt(res.table.num_rows), fmt(len(bad)),
                      fmt(sum(r["cpu_time"] or 0.0 for r in rows)), fmt(spec.seed)))
    text = ("## Runs\n\n" + table(["sweep", "topology", "varied", "draws", "runs", "failed",
                                   "CPU of the runs [s]", "seed"], lines) + "\n")
    if failures:
        text += "\nFailed runs (the first five per sweep):\n\n" + "\n".join(failures) + "\n"
    return text + ("\nEach sweep's rows are a Parquet dataset in `<sweep>/runs/` beside this "
                   "report (open it with `pyarrow.parquet.read_table`); running the same "
                   "command again skips the runs already stored.\n")


def _topology(spec: SweepSpec) -> str:
    t = spec.topology if isinstance(spec.topology, str) else spec.topology.__name__
    args = ", ".join(f"{k}={v!r}" for k, v in spec.arguments.items())
    return f"`{t}`" + (f" ({args})" if args else "")


def provenance_section(run: StudyRun) -> str:
    p = prov.provenance()
    return (f"## Provenance\n\nMade with {p['project']} {p['version']}, sources sha256 "
            f"{p['sources'][:16]}..., Python {p['python']}. Every run's full provenance "
            "(FMU GUIDs and build hashes, parameters) is in its sweep's dataset metadata; "
            "the runs are keyed by it, so a changed source or FMU reruns them.\n")


def findings_data(run: StudyRun, analysis: Analysis, cpu: CPU,
                  rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """findings.json: the findings with their numbers, the CPU time, the sweeps."""
    return {"study": run.name, "variant": run.variant,
            "cpu": {"total": cpu.total, "parent": cpu.parent, "children": cpu.children,
                    "runs": cpu.runs, "wall": cpu.wall},
            "runs": len(rows), "failed": sum(r["status"] != "ok" for r in rows),
            "findings": [{"topic": f.topic, "statement": f.statement,
                          "criterion": f.criterion, "data": f.data}
                         for f in analysis.findings],
            "sweeps": {k: {"runs": res.table.num_rows, "seed": run.specs[k].seed
                           if run.specs[k].seed is not None else res.spec.seed,
                           "dataset": str(res.dataset)} for k, res in run.results.items()},
            "provenance": prov.provenance()}


def print_outcome(o: StudyOutcome, stream: Any = None) -> None:
    """The lines ``cosim sweep NAME`` prints: the findings and the CPU time."""
    stream = stream or sys.stdout
    print(f"study: {o.name} ({'quick' if o.quick else 'full'}): {o.runs} runs, {o.failed} "
          f"failed; CPU {o.cpu.total:.1f} s (this process {o.cpu.parent:.1f} s, workers "
          f"{o.cpu.children:.1f} s), wall {o.cpu.wall:.1f} s -> {o.report}", file=stream)
    for f in o.findings:
        print(f"  - {f.topic}: {f.statement}", file=stream)
