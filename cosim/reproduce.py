"""The steps the commands share and ``cosim reproduce``'s orchestration (the CLI only parses
and maps errors to exit codes; ``cosim.cli`` calls these).

- ``build_fmus``: every catalog FMU into the FMU folder, saying what was rebuilt and why;
- ``scenario``, ``run_scenario``: a paper scenario by name, run into ``<results>/NAME``
  through a temporary folder that replaces the old one only when the run completes;
- ``coupling_error_study``: a scenario's coupling-error study into ``<results>/NAME/study``;
- ``robustness_studies``: every robustness study (``cosim.studies``);
- ``run_scenarios``: scenarios in this process or in worker processes of the sweep's local
  pool; ``reproduce``: all of it, the libcosim parity, ``metrics.csv`` and the index.
"""

from __future__ import annotations

import os
import time
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import paths
from .atomic import write_text
from .errors import InputError, RunError, UnknownNameError


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (its type's name if it has none)."""
    text = str(exc).strip() or type(exc).__name__
    return " ".join(text.split())


def build_fmus(force: bool = False) -> None:
    from .build import build_all

    t = time.perf_counter()
    dest = paths.fmu_dir()
    results = build_all(dest, force=force)
    built = [r for r in results if r.built]
    reasons: dict[str, list[str]] = {}
    for r in built:
        reasons.setdefault(r.reason, []).append(r.model_name)
    why = "; ".join(f"{reason}: {', '.join(names)}" for reason, names in reasons.items())
    print(f"build: {len(results)} FMUs in {dest} ({len(built)} rebuilt"
          f"{' - ' + why if why else ''}) in {time.perf_counter() - t:.1f} s", flush=True)


def scenario(name: str) -> Any:
    from .scenarios import SCENARIOS

    if name not in SCENARIOS:
        raise UnknownNameError(f"unknown scenario {name!r}; have {sorted(SCENARIOS)} (or give "
                               f"an SSP package or an FMU file)")
    return SCENARIOS[name]


def run_scenario(name: str, quick: bool) -> Any:
    from .reporting.report import atomic_folder

    module = scenario(name)
    print(f"run: {name} ({'quick' if quick else 'full'}) ...", flush=True)
    final = paths.results_dir() / name
    # written to a temporary folder that replaces <results>/NAME only when the run completes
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


def coupling_error_study(name: str, quick: bool) -> float:
    """Run a scenario's coupling-error study into <results>/SCENARIO/study/; its time."""
    from .accuracy.coupling_error import run_study

    module = scenario(name)
    if not getattr(module, "STUDY", ()):
        print(f"study: {name} defines no study cases")
        return 0.0
    t = time.perf_counter()
    out = paths.results_dir() / name / "study"
    print(f"study: {name} ({'quick' if quick else 'full'}) ...", flush=True)
    run_study(module.STUDY, out, module.DEFAULT_STEP_WHY, quick=quick)
    seconds = time.perf_counter() - t
    print(f"study: {name} done in {seconds:.1f} s -> {out / 'study.md'}", flush=True)
    return seconds


def results_index(timings: list[tuple[str, float]], results: Path) -> list[str]:
    """The lines of results/README.md: per timed step of ``cosim reproduce`` (a scenario,
    its study, the libcosim parity) its time and a link, relative to ``results``, to what
    it wrote (only to a file that exists, so every link resolves)."""
    target = {f"{n} study": f"{n}/study/study.md" for n in scenario_names()}
    target.update({n: f"{n}/report.md" for n in scenario_names()})
    from .studies import studies

    target.update({n: f"sweeps/{n}/report.md" for n in studies()})
    target["libcosim parity"] = "libcosim_parity.md"
    lines = ["# frictioncosim results\n", "| step | written | time [s] |", "|---|---|---|"]
    for name, seconds in timings:
        link = target.get(name)
        link = link if link and (results / link).exists() else None
        lines.append(f"| {name} | {f'[{link}]({link})' if link else '—'} | {seconds:.1f} |")
    if (results / "metrics.csv").exists():
        lines.append("\nAll metrics: [metrics.csv](metrics.csv)")
    return lines


def scenario_names() -> list[str]:
    from .scenarios import SCENARIOS

    return list(SCENARIOS)


def robustness_studies(quick: bool) -> list[tuple[str, float]]:
    """Every robustness study (its quick or full variant); (name, wall time) each."""
    from .studies import studies
    from .studies.run import print_outcome, run_study

    timings = []
    for name in studies():
        print(f"study: {name} ({'quick' if quick else 'full'}) ...", flush=True)
        outcome = run_study(name, quick, say=print)
        print_outcome(outcome)
        timings.append((name, outcome.cpu.wall))
    return timings


@dataclass(frozen=True)
class _Scenarios:
    """What every worker process of ``cosim reproduce --jobs N`` shares."""

    quick: bool


def _scenario_steps(name: str, quick: bool) -> tuple[list[tuple[str, float]], Any]:
    """One scenario (its coupling-error study first in a full run, so that the report
    includes its plots): the timed steps and the scenario's outcome."""
    timings = []
    if not quick:
        timings.append((f"{name} study", coupling_error_study(name, quick=False)))
    outcome = run_scenario(name, quick)
    timings.append((name, outcome.seconds))
    return timings, outcome


def _scenario_job(context: _Scenarios, task: Any) -> dict[str, Any]:
    """``_scenario_steps`` in a worker process; its row, never an exception (the parent
    raises a failure as the kind of error it was)."""
    from .progress import label_runs

    label_runs(f"{task.key}: ")  # its progress lines interleave with the other workers'
    row: dict[str, Any] = {"index": task.index, "key": task.key, "status": "ok",
                           "message": ""}
    try:
        row["timings"], row["outcome"] = _scenario_steps(task.key, context.quick)
    except Exception as exc:  # noqa: BLE001 - reported by the parent
        # the kinds ``main`` tells apart: bad input (files included), a failed run, else
        kind = "input" if isinstance(exc, (InputError, OSError, zipfile.BadZipFile)) else \
            "run" if isinstance(exc, RunError) else type(exc).__name__
        row.update(status="failed", kind=kind, message=one_line(exc))
    return row


def run_scenarios(names: Sequence[str], quick: bool, jobs: int
                   ) -> list[tuple[list[tuple[str, float]], Any]]:
    """``_scenario_steps`` of every scenario, in ``names``' order: in this process with
    one job, else in ``jobs`` worker processes of the sweep's local pool (the scenarios
    are independent; each writes its own folder). A failed scenario raises after the
    others have finished."""
    if jobs == 1 or len(names) < 2:
        return [_scenario_steps(name, quick) for name in names]
    from .sweep.local import LocalPool
    from .sweep.worker import Task

    pool = LocalPool(_Scenarios(quick), workers=min(jobs, len(names)), serve=_scenario_job)
    rows: dict[int, dict[str, Any]] = {}
    try:
        for row in pool.run(Task(j, name, {}) for j, name in enumerate(names)):
            rows[row["index"]] = row
    finally:
        pool.close()
    for j, name in enumerate(names):
        row = rows[j]
        if row["status"] == "ok":
            continue
        message = f"scenario {name}: {row['message']}"
        kind = row.get("kind", "run")
        if kind == "input":
            raise InputError(message)
        if kind == "run" or row["status"] != "failed":  # a worker that crashed: a run error
            raise RunError(message)
        raise RuntimeError(f"{message} ({kind})")
    return [(rows[j]["timings"], rows[j]["outcome"]) for j in range(len(names))]


def reproduce(quick: bool, jobs: int | None = None) -> None:
    """``cosim reproduce``: the robustness studies, then every paper scenario (each with its
    coupling-error study first in a full run; ``jobs`` worker processes, default one per
    core), the libcosim parity, ``metrics.csv`` and the results index."""
    from .reporting.report import write_metrics
    from .scenarios import SCENARIOS
    from .sweep.local import cores, cpu_since

    jobs = jobs or cores()
    build_fmus()
    results = paths.results_dir()
    # the robustness studies first, so that each scenario's report links to its study; the
    # time of the job (its budget) counts the paper scenarios only
    c_studies, t_studies = os.times(), time.perf_counter()
    timings = robustness_studies(quick)
    t_studies = time.perf_counter() - t_studies
    cpu_studies = sum(cpu_since(c_studies))
    c0, t = os.times(), time.perf_counter()
    rows = []
    for steps, outcome in run_scenarios(list(SCENARIOS), quick, jobs):
        rows += outcome.rows
        timings += steps
    wall = time.perf_counter() - t
    own, children = cpu_since(c0)
    write_metrics(results / "metrics.csv", rows)
    from .hosts.libcosim_parity import libcosim_available
    from .hosts.libcosim_parity import main as libcosim_parity

    why = libcosim_available()
    if why:
        print(f"libcosim parity: skipped ({why})")
    elif not quick:
        t_parity = time.perf_counter()
        libcosim_parity(["--out", str(results / "libcosim_parity.md")])
        timings.append(("libcosim parity", time.perf_counter() - t_parity))
    write_text(results / "README.md", "\n".join(results_index(timings, results)) + "\n")
    for n, s in timings:
        print(f"time: {n} {s:.1f} s")
    workers = min(jobs, len(SCENARIOS))
    print(f"reproduce: paper scenarios CPU {own + children:.1f} s (this process {own:.1f} s, "
          f"{'worker processes' if workers > 1 else 'its children'} {children:.1f} s), "
          f"wall {wall:.1f} s, {workers} job{'s' if workers > 1 else ''}; the robustness "
          f"studies before them CPU {cpu_studies:.1f} s, wall {t_studies:.1f} s; metrics in "
          f"{results / 'metrics.csv'}, index in {results / 'README.md'}")

