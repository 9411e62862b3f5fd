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
``friction``, ``kinds``, ``isolation`` (child processes), ``results`` (report), ``runner``.
"""

from .contracts import CONTRACTS, KINDS
from .results import CheckReport, CheckResult
from .runner import DEFAULT_EXAMPLES, DEFAULT_TIMEOUT, check_fmu, open_fmu

__all__ = ["CONTRACTS", "DEFAULT_EXAMPLES", "DEFAULT_TIMEOUT", "KINDS", "CheckReport",
           "CheckResult", "check_fmu", "open_fmu"]
