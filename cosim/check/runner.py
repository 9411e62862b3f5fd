"""``check_fmu``: every check that applies to an FMU, each in a child process, one report.

The parent reads what the FMU declares, decides which checks apply (a check that does not
is a skip with its reason, decided here without a child), extracts the archive once and
runs the rest in forked children (``cosim.check.isolation``): first the FMI level, then the
contract level; an FMU that declares canBeInstantiatedOnlyOncePerProcess gets a process per
check. Then every result is graded (``cosim.check.grades``): a failure of a recommended
check (unless strict) or of a contract not asked for becomes a warning that says so.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

from .. import tempdirs
from ..errors import OptionError
from . import fmi_checks as fc
from . import friction as fr
from . import kinds
from .contracts import Binding, Mapping, choose, ports_check
from .defaults import DEFAULT_EXAMPLES, DEFAULT_TIMEOUT
from .export_library import export_library
from .expressions import Expression
from .fmu import FmuInfo, extract_into, read_fmu
from .grades import grade_of, softened
from .isolation import Task, run_tasks
from .misuse import CASES, NotApplicable, Outcome, run_case
from .results import CheckReport, CheckResult, Failed, Verdict, passed


@contextmanager
def open_fmu(path: str | Path) -> Iterator[FmuInfo]:
    """``read_fmu`` with the archive extracted into a private folder for the block."""
    info = read_fmu(path)
    with tempdirs.private_tempdir("check") as folder:
        extract_into(info, folder)
        yield info


def _misuse_task(info: FmuInfo, donor: FmuInfo | None, name: str
                 ) -> Callable[[], Verdict]:
    def run() -> Verdict:
        try:
            o: Outcome = run_case(info, donor, name)
        except NotApplicable as exc:
            return Verdict("skip", str(exc))
        data = {"verdict": o.verdict, "status": o.status, "next_step": o.next_step,
                "message": o.message}
        text = (f"{o.verdict}: the call returned {fc.status_name(o.status)}, next fmi2DoStep "
                f"{fc.status_name(o.next_step) if o.next_step is not None else 'not called'}"
                + (f"; log: {o.message}" if o.message else "; no error log"))
        if o.verdict in ("floor", "error"):
            return passed(text, data=data)
        raise Failed(text, [f"below this project's misuse floor ({o.verdict})"], data)

    return run


def _fmi_tasks(info: FmuInfo, donor: FmuInfo | None) -> list[Task | CheckResult]:
    """The FMI-level checks, each a Task or (does not apply) a skip."""
    out: list[Task | CheckResult] = []

    def add(name: str, fn: Callable[[], Verdict], skip: str | None = None) -> None:
        if skip is None and info.not_loadable and name not in ("fmi.validate",
                                                               "fmi.metadata"):
            skip = f"cannot be loaded here: {info.not_loadable}"
            if name == "fmi.lifecycle":
                out.append(CheckResult(name, "fmi", "fail", skip))
                return
        if skip is not None:
            out.append(CheckResult(name, "fmi", "skip", skip))
        else:
            out.append(Task(name, "fmi", fn))

    cs = fc.needs_steps(info)
    add("fmi.validate", partial(fc.validate, info))
    add("fmi.metadata", partial(fc.metadata, info))
    add("fmi.lifecycle", partial(fc.lifecycle, info))
    add("fmi.dependencies", partial(fc.dependencies, info),
        None if info.outputs else "the FMU has no outputs")
    add("fmi.state", partial(fc.state, info),
        None if info.can_state else 'canGetAndSetFMUstate="false": no FMU state to check')
    add("fmi.reset", partial(fc.reset, info))
    add("fmi.two-instances", partial(fc.two_instances, info),
        'canBeInstantiatedOnlyOncePerProcess="true"' if info.once_per_process else None)
    fixed = (None if info.can_vary_step else 'canHandleVariableCommunicationStepSize="false"'
             ': the FMU is stepped with its fixed step only')
    add("fmi.variable-steps", partial(fc.variable_steps, info), cs or fixed)
    add("fmi.zero-step", partial(fc.zero_step, info), cs or fixed)
    add("fmi.max-step", partial(fc.max_step, info),
        cs or fixed or (None if info.max_step is not None else
               "the FMU declares no largest step (FMI 2.0 has no attribute for it; this "
               "project's annotation maxCommunicationStepSize)"))
    add("fmi.non-finite-inputs", partial(fc.non_finite_inputs, info),
        cs or (None if fc.real_inputs(info) else "the FMU has no Real inputs"))
    add("fmi.parameter-bounds", partial(fc.parameter_bounds, info),
        cs or (None if fc.bound_cases(info) else "the FMU declares no parameter bounds"))
    add("fmi.export-library", partial(export_library, info))
    for name in CASES:
        add(f"misuse.{name}", _misuse_task(info, donor, name),
            None if info.cs else "the misuse matrix judges the next fmi2DoStep: needs "
                                 "Co-Simulation (the FMU offers Model Exchange only)")
    return out


def _contract_tasks(info: FmuInfo, b: Binding, bound: str | None, examples: int
                    ) -> list[Task | CheckResult]:
    out: list[Task | CheckResult] = [Task("contract.ports", "contract",
                                          partial(ports_check, info, b))]
    kind = b.spec.kind
    required = [p.name for p in b.spec.ports if p.required]
    missing = [p for p in required if not b.has(p)]
    blocked = None
    if missing:
        blocked = f"the contract's ports {', '.join(missing)} are missing (contract.ports)"
    elif info.not_loadable:
        blocked = f"cannot be loaded here: {info.not_loadable}"
    elif not info.cs:
        blocked = ("needs Co-Simulation (the contract is judged over steps); the FMU offers "
                   "Model Exchange only")
    declared = info.declaration.contract
    if declared is not None and declared.kind != kind:
        declared = None

    def add(name: str, fn: Callable[[], Verdict], skip: str | None = None) -> None:
        skip = blocked or skip
        if skip is not None:
            out.append(CheckResult(name, "contract", "skip", skip))
        else:
            out.append(Task(name, "contract", fn))

    if kind == "friction":
        names = fr.names_for(info, b)
        text = bound or (declared.force_bound if declared else "")
        bound_expr = Expression(text, names, "--bound" if bound else
                                "the declared force bound") if text else None
        speed = declared.passive_speed if declared else ""
        speed_expr = Expression(speed, names, "the declared passive region") if speed else None
        hold = (dict(declared.passive_hold) if declared and declared.passive_hold else
                ({b.fmu("F_applied"): 0.0} if b.has("F_applied") else {}))
        many = ('canBeInstantiatedOnlyOncePerProcess="true": the property check makes an '
                'instance per example' if info.once_per_process else None)
        add("friction.zero-at-rest", partial(fr.zero_at_rest, info, b, bound_expr))
        add("friction.finite", partial(fr.finite_outputs, info, b, max(4, examples // 10)),
            many)
        if bound_expr is not None:
            add("friction.bounded", partial(fr.bounded, info, b, bound_expr,
                                            max(1, examples // 2)), many)
        else:
            add("friction.bounded", _unused, "the FMU declares no force bound (give one with "
                                             "--bound, e.g. --bound Fs)")
        add("friction.passive", partial(fr.passive, info, b, speed_expr, hold, examples), many)
        add("friction.odd", partial(fr.odd, info, b, max(1, examples // 4)),
            many or (None if declared is not None and declared.odd else
                     "the FMU declares no odd symmetry"))
    elif kind == "plant":
        names = kinds.model_names(info, b)
        if declared is not None and declared.derivatives:
            model = (declared.derivatives, declared.algebraic)
            source = "declared linear model"
            skip = None
        else:
            model = kinds.RIGID_BODY if b.has("a") else (kinds.RIGID_BODY[0], ())
            source = "contract's rigid body x' = v, v' = (u - F) / m"
            skip = None if b.has("m") else ("no linear model declared and no mass parameter "
                                            "m (give --map m=NAME for the rigid body)")
        derivatives = [(s, Expression(e, names, f"der({s})")) for s, e in model[0]]
        algebraic = [(a, Expression(e, names, a)) for a, e in model[1]]
        add("plant.linear-model", partial(kinds.linear_model, info, b, derivatives, algebraic,
                                          source), skip)
    elif kind == "controller":
        add("controller.error", partial(kinds.controller_error, info, b),
            None if b.has("e") else "the FMU has no error output e")
    elif kind == "source":
        add("source.signal", partial(kinds.source_signal, info, b))
    return out


def _unused() -> Verdict:
    raise AssertionError("a skipped check ran")


def check_fmu(path: str | Path, contract: str = "auto",
              mapping: Sequence[str] | dict[str, str] | None = None,
              bound: str | None = None, timeout: float = DEFAULT_TIMEOUT,
              examples: int = DEFAULT_EXAMPLES, donor: str | Path | None = None,
              strict: bool | None = None, share: bool = True,
              only: Sequence[str] | None = None,
              start_values: dict[str, Any] | None = None) -> CheckReport:
    """Check one FMU against FMI 2.0 and the contract it claims; every check in a child.

    Parameters
    ----------
    path : the FMU file.
    contract : ``friction``, ``plant``, ``controller``, ``source`` or ``auto`` (the kind
        the FMU declares, else the one whose required ports it has).
    mapping : contract names onto the FMU's (``["F=tau", "F_applied=-f"]`` or a dict).
    bound : the friction force bound, an expression over parameters and inputs (overrides
        the declared one).
    timeout : seconds one check may take [s].
    examples : hypothesis examples of the passivity check (the other property checks use
        a fraction).
    donor : another FMU of the same tool, whose state the misuse cases offer to this one.
    strict : a failed *recommended* check (units, descriptions, misuse, bounds, NaN inputs)
        fails the run: default for the FMUs built here; for other tools' FMUs a warning.
    share : run the checks in as few child processes as possible (a fresh child after any
        crash or hang); False gives every check a process of its own (always so for an FMU
        that declares canBeInstantiatedOnlyOncePerProcess).
    start_values : parameters and inputs (by name) set before every check, in
        initialization mode: the operating point the checks judge (as ``cosim run
        --start-values``).
    only : names of the checks to run (the others are left out of the report).

    Bad arguments (a missing or corrupt file, an unknown contract, a bad mapping or
    expression) raise ``OptionError`` before any check runs.
    """
    t0 = time.process_time()
    if not (timeout > 0):
        raise OptionError(f"timeout {timeout!r}: give a positive number of seconds")
    if examples < 1:
        raise OptionError(f"examples {examples!r}: give at least 1")
    with open_fmu(path) as info, _donor(donor) as donor_info:
        m = Mapping.parse(mapping, info)
        binding, how = choose(info, contract, m)
        if strict is None:
            strict = info.own
        info.set_start_values(start_values or {})
        asked = (contract != "auto" or bool(m.pairs) or bound is not None
                 or info.declaration.contract is not None)
        if bound is not None and (binding is None or binding.spec.kind != "friction"):
            raise OptionError(f"--bound applies to the friction contract; the contract here "
                              f"is {binding.spec.kind if binding else 'none'} ({how})")
        items = _fmi_tasks(info, donor_info)
        if binding is not None:
            items += _contract_tasks(info, binding, bound, examples)
        if only is not None:
            unknown = sorted(set(only) - {_name(i) for i in items})
            if unknown:
                raise OptionError(f"no check named {unknown[0]!r}")
            items = [i for i in items if _name(i) in only]
        tasks = [i for i in items if isinstance(i, Task)]
        done, cpu_children = run_tasks(tasks, timeout, share and not info.once_per_process)
        by_name = {r.name: r for r in done}
        results = [_graded(by_name[i.name] if isinstance(i, Task) else i, strict, asked)
                   for i in items]
        return CheckReport(
            path=Path(path), model=info.model, interface=info.interface,
            generation_tool=str(info.md.generationTool or ""),
            contract=binding.spec.kind if binding else None, contract_how=how,
            mapping=binding.mapping_lines() if binding else m.lines(), results=results,
            cpu_parent=time.process_time() - t0, cpu_children=cpu_children)


def _graded(r: CheckResult, strict: bool, asked: bool) -> CheckResult:
    """The result with its grade and clause; a failure this grade does not demand here
    becomes a warning that says why."""
    g = grade_of(r.name)
    r = replace(r, grade=g.grade, clause=g.clause)
    why = softened(g.grade, strict, asked) if r.status == "fail" else None
    if why is not None:
        r = replace(r, status="warn", details=(why,) + r.details)
    return r


def _name(item: Task | CheckResult) -> str:
    return item.name


@contextmanager
def _donor(path: str | Path | None) -> Iterator[FmuInfo | None]:
    if path is None:
        yield None
        return
    with open_fmu(path) as info:
        if not info.cs:
            raise OptionError(f"--donor {path}: offers no Co-Simulation")
        yield info

