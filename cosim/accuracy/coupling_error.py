"""Coupling-error study: coupling error against the monolithic reference vs communication step.

For a scenario loop (a registered topology) the co-simulation is run at the communication
steps h = h0 / 2^j, where h0 is the scenario's default step, with every coupling algorithm;
each result is compared with one monolithic reference of the same equations (the kernels in
one solver run, ``cosim.reference``). The discrete instances (every output declared discrete:
sampled controllers, observers, estimators, sensors) keep their own step h0 (multi-rate), so
the closed loop is the same at every h and the reference is one trajectory: only the coupling
of the continuous FMUs (plant, friction, amplifier, filters) changes with h.

Theory for held inputs (zero-order hold: Jacobi, Gauss-Seidel): a local error O(h^2), first
order globally; linear extrapolation to the step's midpoint and the converged iterative step
with trapezoidal held inputs: second order. It holds on a smooth horizon only: a velocity
reversal (presliding memory, LuGre |v|) or a stick-slip switch inside a step costs O(h) once,
whatever the algorithm. Each case says whether its horizon is smooth; tests assert the orders
only there. The delayed (libcosim) mode has no asserted order: it delays a discrete
controller's direct feedthrough by the controller's own period, which h does not shrink.

``cosim study SCENARIO`` writes ``results/SCENARIO/study/``: per case a CSV (algorithm, h,
error, wall time, FMU steps) and a log-log PNG, ``study.md`` with the observed orders and
``study.json`` with the provenance of every case (``cosim.provenance``). The folder is
replaced only when the study is complete. A scenario's report embeds the study only while
that provenance matches the current code, FMUs and cases; otherwise it says the study is
stale and how to renew it.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from ..atomic import open_replacing
from ..engine.master import simulate
from ..engine.observer import DoStepCounter
from ..engine.recorder import Result
from ..engine.system import System
from ..errors import CosimError
from ..provenance import differences, provenance
from ..reporting.report import atomic_folder, figure, fmt, positive, save, table, zeros_note
from ..topologies import topology
from .reference import MonolithicReference, SolverMethod, missing_kernels
from .richardson import DELAYED_FIXED, ORDER_MIN, converging, held_at, richardson


@dataclass(frozen=True)
class Algorithm:
    """A coupling algorithm as ``simulate`` options, with its theoretical order."""

    key: str
    label: str
    options: dict[str, Any]
    order: int | None


ALGORITHMS: tuple[Algorithm, ...] = (
    Algorithm("jacobi", "Jacobi, hold", {"mode": "exact"}, 1),
    Algorithm("jacobi-extrapolated", "Jacobi, linear extrapolation",
              {"mode": "exact", "extrapolation": 1}, 2),
    Algorithm("gauss-seidel", "Gauss-Seidel", {"mode": "gauss-seidel"}, 1),
    Algorithm("iterative", "iterative step (trapezoidal)", {"mode": "iterative"}, 2),
    Algorithm("delayed", "delayed (libcosim)", {"mode": "delayed"}, None),
)
ALGORITHM = {a.key: a for a in ALGORITHMS}


@dataclass(frozen=True)
class StudyCase:
    """One loop of a scenario, compared on ``output`` over ``horizon``.

    ``smooth``: no reversal or switch inside the horizon, so the theoretical orders apply;
    ``why`` says why (or why not). ``method`` is the reference's integrator (Radau for the
    stiff LuGre bristles); ``parameters`` override the topology's (e.g. an earlier step).
    """

    name: str
    topology: str
    output: str
    horizon: float
    smooth: bool
    why: str
    refinements: int = 4
    method: SolverMethod = "DOP853"
    parameters: tuple[tuple[str, str, float], ...] = ()  # (instance, parameter, value)


@dataclass
class CaseResult:
    """A case's rows (one per algorithm and step); ``reference``: whether the errors are
    against the monolithic reference (else only Richardson estimates exist)."""

    case: StudyCase
    steps: list[float]
    rows: list[dict[str, Any]] = field(default_factory=list)
    reference: bool = True

    def errors(self, key: str) -> list[float]:
        return [r["error"] for r in self.rows if r["algorithm"] == key]

    def estimates(self, key: str) -> list[float]:
        """Richardson estimates per step (nan for the two finest steps)."""
        return [r["richardson"] for r in self.rows if r["algorithm"] == key]

    def reliability(self, key: str) -> list[tuple[bool, str]]:
        """Per step, whether the Richardson estimate's assumption (a converging error) holds
        and why not (``cosim.richardson.converging``): its own differences' order, the
        error's observed order against the reference, and the delayed mode's fixed delay."""
        error_order = self.order(key) if self.reference else float("nan")
        delayed = ALGORITHM[key].options.get("mode") == "delayed"
        out = []
        for r in self.rows:
            if r["algorithm"] != key:
                continue
            if not math.isfinite(r["richardson"]):
                out.append((True, ""))
                continue
            ok, why = converging(r["richardson_order"], error_order)
            out.append((False, DELAYED_FIXED) if ok and delayed else (ok, why))
        return out

    def order(self, key: str) -> float:
        """Observed order: least-squares slope of log(error) against log(h) over the steps
        below h0 (multi-rate, the controllers fixed; at h0 itself every FMU runs at the
        master's step), nan if an error is missing; without a reference, of the Richardson
        estimates where they exist."""
        values = self.errors(key) if self.reference else self.estimates(key)
        e = np.array(values, dtype=float)[1:]
        h = np.array(self.steps[1:])
        if not self.reference:
            h, e = h[np.isfinite(e)], e[np.isfinite(e)]
        if len(e) < 2 or not np.all(np.isfinite(e)) or np.any(e <= 0):
            return float("nan")
        return float(np.polyfit(np.log(h), np.log(e), 1)[0])


def study_system(case: StudyCase) -> tuple[System, float]:
    """The case's system with every discrete instance at the default step h0, and h0."""
    top = topology(case.topology)
    system = top.build()
    for inst, name, value in case.parameters:
        system = system.with_parameters(inst, **{name: value})
    return held_at(system, top.step), top.step


def run_case(case: StudyCase, refinements: int | None = None,
             algorithms: tuple[Algorithm, ...] = ALGORITHMS) -> CaseResult:
    """Every algorithm at every step against one reference on the finest grid (where every
    FMU has a kernel here), and the Richardson estimate from each step and the two finer
    ones (``richardson``; the only estimate for a loop with an FMU from another tool)."""
    system, h0 = study_system(case)
    n = refinements or case.refinements
    steps = [h0 / 2**j for j in range(n)]
    y_ref = None
    if not missing_kernels(system):
        ref = MonolithicReference(system, method=case.method).run(case.horizon, steps[-1])
        y_ref = ref[case.output]
    out = CaseResult(case, steps, reference=y_ref is not None)
    for alg in algorithms:
        runs: list[Result | None] = []
        for j, h in enumerate(steps):
            stride = 2 ** (n - 1 - j)
            t0 = time.perf_counter()
            note = ""
            counter = DoStepCounter()  # the cost: fmi2DoStep calls, re-taken steps included
            res: Result | None = None
            try:
                res = simulate(system, case.horizon, h, record=[case.output],
                               observers=[counter], **alg.options)
                err = (float(np.max(np.abs(res[case.output] - y_ref[::stride])))
                       if y_ref is not None else float("nan"))
                iterations = res.info["iterations"]
            except CosimError as exc:  # reported, not hidden: the row says why
                err, iterations, note = float("nan"), 0, str(exc).splitlines()[0][:160]
                res = None
            runs.append(res)
            wall = time.perf_counter() - t0
            out.rows.append({"algorithm": alg.key, "h": h, "error": err, "wall_s": wall,
                             "fmu_steps": counter.total, "iterations": iterations,
                             "note": note, "richardson": float("nan"),
                             "richardson_order": float("nan")})
        rows = out.rows[-len(steps):]
        for j in range(len(steps) - 2):
            triple = [r for r in runs[j:j + 3] if r is not None]
            if len(triple) == 3:
                est = richardson(triple, case.output)
                rows[j]["richardson"] = est["max_abs"]
                rows[j]["richardson_order"] = est["order"]
    return out


# --- files ---------------------------------------------------------------------------------
def write_csv(result: CaseResult, path: Path) -> Path:
    fields = ["algorithm", "h", "error", "richardson", "richardson_order", "wall_s",
              "fmu_steps", "iterations", "note"]
    reliable = {a.key: iter(result.reliability(a.key)) for a in ALGORITHMS}
    with open_replacing(path) as f:
        w = csv.writer(f)
        w.writerow(["algorithm", "h [s]", f"error [{result.case.output}, max abs]",
                    "Richardson estimate [max abs]", "Richardson observed order",
                    "wall [s]", "fmi2DoStep calls", "iterations", "note",
                    "Richardson reliable"])
        for r in result.rows:
            ok, why = next(reliable[r["algorithm"]])
            w.writerow([r[k] if k in ("algorithm", "note") else repr(float(r[k]))
                        for k in fields] + ["yes" if ok else why])
    return path


def output_unit(case: StudyCase) -> str:
    """The unit of the case's compared output, from its FMU's model description."""
    inst, _, var = case.output.partition(".")
    return study_system(case)[0].validate().unit(inst, var) or "1"


def plot(result: CaseResult, path: Path) -> Path:
    """Error vs h (log-log, with slope-1 and slope-2 guides) and error vs cost (doSteps).

    An error that is exactly zero cannot be drawn on a log axis: it is left out and the
    legend says how many were."""
    fig, (ax, bx) = figure(1, 2, size=(11.0, 4.2))
    h = np.array(result.steps)
    for alg in ALGORITHMS:
        e, zeros = positive(result.errors(alg.key))
        if not len(e) or not np.any(np.isfinite(e)):
            continue
        p = result.order(alg.key)
        label = (f"{alg.label} (order {p:.2f})" if math.isfinite(p) else alg.label) + \
            zeros_note(zeros)
        ax.loglog(h, e, "o-", label=label)
        cost = [r["fmu_steps"] for r in result.rows if r["algorithm"] == alg.key]
        bx.loglog(cost, e, "o-", label=alg.label + zeros_note(zeros))
    finite = [r["error"] for r in result.rows if math.isfinite(r["error"]) and r["error"] > 0]
    if finite:
        anchor = float(np.median(finite))
        for order, style in ((1, "k--"), (2, "k:")):
            ax.loglog(h, anchor * (h / h[0]) ** order, style, lw=0.8,
                      label=f"slope {order}")
    c = result.case
    unit = output_unit(c)
    ax.set(xlabel="communication step h [s]", ylabel=f"max |{c.output} - reference| [{unit}]",
           title=f"{c.name}: coupling error vs step"
           + ("" if c.smooth else " (not smooth)"))
    ax.set_xticks(h, [fmt(x) for x in h])
    ax.xaxis.set_minor_formatter(NullFormatter())
    bx.set(xlabel="cost: fmi2DoStep calls [1]", ylabel=f"max |{c.output} - reference| [{unit}]",
           title="coupling error vs cost")
    bx.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    bx.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
    bx.xaxis.set_minor_formatter(NullFormatter())
    for axis in (ax, bx):
        axis.legend(loc="lower right")
    return save(fig, path)


READING = (
    "Coupling error = max |co-simulation - monolithic reference| on the output named, at "
    "the communication steps h = h0 / 2^j. Observed order: the least-squares slope over "
    "the steps below h0. At h = h0 every FMU runs at the master's step, so there "
    "Gauss-Seidel reads a sampled controller's output right after its step (its next "
    "sample, computed on the old inputs) and the delayed mode delays it by a step; below "
    "h0 the controllers run multi-rate at h0 and only the continuous couplings change with "
    "h. The delayed mode then keeps the controller's one-sample delay, which h does not "
    "shrink: no order. Cost: extrapolation takes the same fmi2DoStep calls as the hold (one "
    "more fmi2SetReal per step), so at equal cost it lowers the error wherever the order "
    "rises; the iterative mode re-takes each step (its doStep count is in the CSV and on the "
    "right-hand plot). Made by `cosim study SCENARIO` (`cosim/accuracy/coupling_error.py`).")


def markdown(results: list[CaseResult], default_step_why: str) -> str:
    """The study section: default step, per case the observed orders and the plot."""
    out = [f"Default step: {default_step_why}", "", READING, ""]
    for res in results:
        c = res.case
        out += [f"### {c.name}: `{c.output}` over {fmt(c.horizon)} s "
                f"({'smooth' if c.smooth else 'not smooth'})", "", c.why, ""]
        headers = ["algorithm", "theory", "observed"] + [f"h = {fmt(h)} s" for h in res.steps]
        rows = []
        for alg in ALGORITHMS:
            errs = res.errors(alg.key)
            if not errs:
                continue
            p = res.order(alg.key)
            order: list[Any] = [alg.label, "—" if alg.order is None else alg.order,
                                f"{p:.2f}" if math.isfinite(p) else "—"]
            richardson_row: list[Any] = ([f"{alg.label}: Richardson estimate", "", ""]
                                         if res.reference else order)
            if res.reference:
                rows.append(order + [fmt(e) for e in errs])
            rows.append(richardson_row + [
                fmt(e) + ("" if ok else " (unreliable)")
                for e, (ok, _) in zip(res.estimates(alg.key), res.reliability(alg.key))])
        source = ("the monolithic reference, with the Richardson estimate (step halving, "
                  "from h, h/2, h/4) below each" if res.reference else
                  "no monolithic reference (an FMU no kernel here describes): the "
                  "Richardson estimate from h, h/2, h/4 only")
        out += [f"Errors against {source}.", "", table(headers, rows), "",
                f"![{c.name}]({c.name}.png)", ""]
        notes = sorted({r["note"] for r in res.rows if r["note"]})
        out += [f"- {n}" for n in notes] + ([""] if notes else [])
        held = held_fixed_reading(res)
        out += [held, ""] if held else []
    return "\n".join(out)


def held_fixed_reading(res: CaseResult) -> str:
    """For each algorithm whose error does not shrink with h (observed order below
    ORDER_MIN against the reference), what is held fixed and what the Richardson estimate
    then shows, from the numbers ('' when every error converges)."""
    out = []
    for alg in ALGORITHMS:
        errs, p = res.errors(alg.key), res.order(alg.key)
        if not (res.reference and errs and math.isfinite(p) and p < ORDER_MIN):
            continue
        est = res.estimates(alg.key)[0]
        text = (f"**{alg.label}: an error h does not remove.** Its error is {fmt(errs[0])} "
                f"at h0 and {fmt(errs[-1])} at h0/{2 ** (len(errs) - 1)} "
                f"({errs[-1] / errs[0]:.4g} times; observed order {p:.2f}, below "
                f"{ORDER_MIN:g}). ")
        if alg.options.get("mode") == "delayed":
            text += ("The sampled instances keep their own step h0 at every h (multi-rate, "
                     "so the closed loop is the same), and the delayed mode hands their "
                     "outputs to the plant one of their steps (h0) late: that delay is held "
                     "fixed across h, and the part of the error it causes stays when h is "
                     "refined. ")
        if math.isfinite(est):
            text += (f"Step halving compares runs that all carry that part alike: their "
                     f"differences measure only what shrinks with h, so the Richardson "
                     f"estimate at h0 ({fmt(est)}) is {errs[0] / est:.2g}x below the error; "
                     "it is labelled unreliable (its assumption, a converging error, does "
                     "not hold).")
        out.append(text)
    return "\n\n".join(out)


def case_provenance(case: StudyCase) -> dict[str, Any]:
    """The provenance a study of ``case`` is made with: the code, the case's system (FMU
    GUIDs and builds, parameters, connections) and the case's definition."""
    return provenance(study_system(case)[0], parameters={"study case": case})


PROVENANCE_FILE = "study.json"


def run_study(cases: tuple[StudyCase, ...], out_dir: Path, default_step_why: str,
              quick: bool = False) -> list[CaseResult]:
    """Run, write CSV, PNG, ``study.md`` and its provenance (``study.json``) into
    ``out_dir``; print each case's orders. The files go to a temporary folder that
    replaces ``out_dir`` only when every case is done."""
    results = []
    with atomic_folder(out_dir) as tmp:
        record: dict[str, Any] = {"quick": quick, "cases": {}}
        for case in cases:
            t0 = time.perf_counter()
            record["cases"][case.name] = case_provenance(case)
            res = run_case(case, refinements=3 if quick else None)
            write_csv(res, tmp / f"{case.name}.csv")
            plot(res, tmp / f"{case.name}.png")
            orders = ", ".join(f"{a.key} {res.order(a.key):.2f}" for a in ALGORITHMS)
            print(f"study: {case.name}: orders {orders} ({time.perf_counter() - t0:.1f} s)",
                  flush=True)
            results.append(res)
        (tmp / "study.md").write_text("# Coupling-error study\n\n"
                                      + markdown(results, default_step_why) + "\n")
        (tmp / PROVENANCE_FILE).write_text(json.dumps(record, indent=1) + "\n")
    return results


def stale(study_dir: Path, cases: tuple[StudyCase, ...]) -> list[str] | None:
    """Why the study in ``study_dir`` does not belong to the current code, FMUs and cases
    (one line per difference), [] if it does, None if there is no study."""
    if not (study_dir / "study.md").exists():
        return None
    try:
        recorded = json.loads((study_dir / PROVENANCE_FILE).read_text())["cases"]
    except (OSError, ValueError, KeyError, TypeError):
        return ["no readable provenance (study.json) beside study.md"]
    out = []
    for case in cases:
        out += [f"{case.name}: {d}" for d in
                differences(recorded.get(case.name), case_provenance(case))]
    out += [f"{name}: no longer a study case" for name in recorded
            if name not in {c.name for c in cases}]
    return out


def report_section(out_dir: Path, scenario: str, default_step_why: str,
                   cases: tuple[StudyCase, ...] | None = None) -> str:
    """A report's study section: the study's tables and plots (from ``out_dir/study``)
    when its provenance matches the current code, FMUs and ``cases`` (default: the
    scenario's ``STUDY``); else why not and how to renew it."""
    if cases is None:
        from ..scenarios import SCENARIOS

        cases = tuple(getattr(SCENARIOS[scenario], "STUDY", ()))
    study = out_dir / "study"
    head = "## Coupling error vs communication step\n\n"
    why = stale(study, cases)
    renew = f"run `cosim study {scenario}` (the full `cosim reproduce` runs it)"
    if why is None:
        return (head + f"Default step: {default_step_why}\n\nThe study's plots are not "
                f"there yet: {renew}.\n")
    if why:
        listed = "; ".join(why[:6]) + ("; ..." if len(why) > 6 else "")
        return (head + f"Default step: {default_step_why}\n\nThe study in `study/` is "
                f"stale: it was made with other code, FMUs or cases ({len(why)} "
                f"difference(s): {listed}), so it is not shown. To renew it, {renew}.\n")
    record = json.loads((study / PROVENANCE_FILE).read_text())
    text = (study / "study.md").read_text().split("\n", 2)[-1]
    made = ("a quick study (three steps per algorithm)" if record.get("quick") else
            "the full study")
    first: dict[str, Any] = next(iter(record["cases"].values()), {})
    sources = first.get("sources", "—")
    note = (f"Shown: {made}; its provenance (`study/{PROVENANCE_FILE}`: sources "
            f"{sources}, the FMUs' GUIDs and builds, the cases) matches this run.\n\n")
    return head + note + text.replace("](", "](study/")
