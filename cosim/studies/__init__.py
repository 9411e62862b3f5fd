"""Robustness studies: where each paper's friction-compensation scheme stops working.

Each paper shows its scheme at one friction setting; a study maps the neighbourhood: the
plant's friction is moved away from the values the compensator or controller was designed
for (the design values stay fixed), and each run of the scheme is paired with the run of its
uncompensated baseline at the same friction. A study is a module here that defines

- ``NAME``, ``TITLE`` and ``SCENARIO`` (the paper scenario it maps around);
- ``specs(quick) -> dict[str, SweepSpec]``: its sweeps by name (the quick or full variant);
  the sweeps of a scheme and of its baseline share their parameters, seed and draws;
- ``analyse(run, figures) -> Analysis``: its findings as computed statements, its report
  sections and figures, from the sweeps' rows (``cosim.studies.run.StudyRun``).

``cosim.studies.run.run_study(name, quick)`` (``cosim sweep NAME [--quick]``) runs the sweeps into
``<results>/sweeps/NAME/`` and writes ``report.md`` there. Modules are discovered when first
asked for, so the scenarios can link to their study without importing it.
"""

from __future__ import annotations

import importlib
import os
import pkgutil
from functools import cache
from pathlib import Path
from types import ModuleType

from .. import paths
from ..errors import UnknownNameError

_HELPERS = {"analysis", "figures", "run"}  # modules of the machinery, not studies


@cache
def studies() -> dict[str, ModuleType]:
    """Every registered study by name (discovered on first use)."""
    found = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
        if info.name in _HELPERS:
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(module, "NAME") and hasattr(module, "specs"):
            found[module.NAME] = module
    return found


def study(name: str) -> ModuleType:
    """The study ``name`` (an UnknownNameError listing the studies otherwise)."""
    try:
        return studies()[name]
    except KeyError:
        raise UnknownNameError(f"unknown study {name!r}; have {sorted(studies())}") from None


def study_of(scenario: str) -> str | None:
    """The name of the study that maps around ``scenario`` (None if there is none)."""
    return next((n for n, m in studies().items() if m.SCENARIO == scenario), None)


def study_dir(name: str) -> Path:
    """Where a study's sweeps and report go: ``<results>/sweeps/NAME``."""
    return paths.results_dir() / "sweeps" / name


def study_link(scenario: str, out_dir: Path) -> str:
    """The sentence a scenario's report gives its robustness study: a link relative to
    the report's folder ``out_dir`` when the study's report exists, else how to make it."""
    name = study_of(scenario)
    if name is None:
        return "No robustness study maps this scenario."
    report = study_dir(name) / "report.md"
    if not report.exists():
        return (f"Robustness study (how far the friction may be from the design values): "
                f"not made yet: run `cosim sweep {name}`.")
    rel = Path(os.path.relpath(report, Path(out_dir).resolve())).as_posix()
    return (f"Robustness study (how far the friction may be from the design values): "
            f"[{name}]({rel}).")

