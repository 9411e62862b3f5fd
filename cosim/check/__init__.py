"""``cosim check``: the component compliance suite for any FMU, against the contract it claims.

``check_fmu(path, contract="auto", mapping=..., bound=..., timeout=..., examples=...)``
runs every check that applies, each in a forked child process (a crash or a hang is a
result: its signal or its timeout), and returns a ``CheckReport`` (``.markdown()``,
``.junit()``, ``.exit_code``, ``report["fmi.dependencies"]``).

- FMI level (``fmi.*``, ``misuse.*``): fmpy's validation, units and descriptions,
  instantiate/initialize/step/terminate, declared against measured direct dependencies,
  state round trip, reset, two instances, variable, zero and too-long steps, non-finite
  inputs, parameters at and beyond their bounds, the misuse matrix;
- contract level (``contract.ports``, ``friction.*``, ``plant.*``, ``controller.*``,
  ``source.*``): the ports of the contract (``docs/contracts.md``) and the behaviour it
  states: friction zero at rest, finite, bounded, passive, odd; a plant's linear model; a
  controller's error; a source's signal.

Modules: ``fmu`` (what an FMU declares, its instances), ``declarations`` (this project's
vendor annotation), ``expressions``, ``contracts``, ``fmi_checks``, ``misuse``,
``friction``, ``kinds``, ``isolation`` (child processes), ``results`` (report), ``runner``,
``defaults`` (the contract kinds and the default timeout and examples: a leaf).
The package imports them when first used, so the CLI's parser and the build (which writes
the annotation) do not load hypothesis, scipy and fmpy's validation.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .defaults import DEFAULT_EXAMPLES, DEFAULT_TIMEOUT, KINDS

if TYPE_CHECKING:
    from .contracts import CONTRACTS
    from .results import CheckReport, CheckResult
    from .runner import check_fmu, open_fmu

_LAZY = {"CONTRACTS": ".contracts", "CheckReport": ".results", "CheckResult": ".results",
         "check_fmu": ".runner", "open_fmu": ".runner"}

__all__ = ["CONTRACTS", "DEFAULT_EXAMPLES", "DEFAULT_TIMEOUT", "KINDS", "CheckReport",
           "CheckResult", "check_fmu", "open_fmu"]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
