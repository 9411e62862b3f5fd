"""The grade of every check, and the clause it rests on.

- ``required``: what FMI 2.0 states as a "must" or "shall"; the clause cites the section of
  the standard (FMI 2.0.x document: 2.1 common API, 2.2 description schema, 3 Model
  Exchange, 4 Co-Simulation). A failure makes the run fail (exit 1).
- ``recommended``: robustness FMI 2.0 does not demand (NaN inputs refused, bounds enforced,
  misuse answered with fmi2Error, a step of 0 handled, this project's floor of units and
  descriptions). A failure is a warning for another tool's FMU, a failure with ``strict``
  (the default for the FMUs this project builds).
- ``contract``: this project's domain contracts (``docs/contracts.md``). A failure makes the
  run fail when the contract was asked for (``--contract``, ``--map``, ``--bound``, or the
  FMU declares it); a contract only inferred from port names gives warnings.

``grade_of(name)`` answers for every check ``cosim check`` runs (``misuse.*`` by its case).
"""

from __future__ import annotations

from dataclasses import dataclass

GRADES = ("required", "recommended", "contract")


@dataclass(frozen=True)
class Grade:
    grade: str  # one of GRADES
    clause: str  # the section of FMI 2.0 (or of docs/contracts.md) the check rests on


_REQ, _REC, _CON = GRADES

_FMI: dict[str, Grade] = {
    "fmi.validate": Grade(_REQ, "FMI 2.0 2.2 (modelDescription.xml schema and rules; fmpy)"),
    "fmi.metadata": Grade(_REC, "FMI 2.0 2.2.7 makes description and unit optional; "
                                "this project's floor"),
    "fmi.lifecycle": Grade(_REQ, "FMI 2.0 2.1.5, 2.1.6, 4.2.2 (3.2.3 for Model Exchange): "
                                 "instantiate, initialize, step, terminate, free"),
    "fmi.dependencies": Grade(_REQ, "FMI 2.0 2.2.8 (ModelStructure/Outputs dependencies)"),
    "fmi.state": Grade(_REQ, "FMI 2.0 2.1.8 (fmi2Get/SetFMUstate, serialization), "
                             "canGetAndSetFMUstate"),
    "fmi.reset": Grade(_REQ, "FMI 2.0 2.1.6 (fmi2Reset: the state after fmi2Instantiate)"),
    "fmi.two-instances": Grade(_REQ, "FMI 2.0 4.3.1 / 3.3.1 "
                                     "(canBeInstantiatedOnlyOncePerProcess=false)"),
    "fmi.variable-steps": Grade(_REQ, "FMI 2.0 4.3.1 (canHandleVariableCommunicationStepSize)"),
    "fmi.zero-step": Grade(_REC, "FMI 2.0 4.2.2: communicationStepSize must be > 0, so h = 0 "
                                 "may be refused; handled without harm"),
    "fmi.max-step": Grade(_REC, "this project's annotation maxCommunicationStepSize "
                                "(docs/contracts.md; FMI 2.0 has no such attribute)"),
    "fmi.non-finite-inputs": Grade(_REC, "not required by FMI 2.0 (2.1.3: fmi2SetXXX could "
                                         "check the validity range)"),
    "fmi.parameter-bounds": Grade(_REC, "FMI 2.0 2.2.3: min/max are information; checking "
                                        "them is a suggestion, not a requirement"),
    "fmi.export-library": Grade(_REC, "FMI 2.0 2.1.5 (fmi2Instantiate: the GUID and the "
                                      "resource URI); the known defects of the export library "
                                      "the FMU carries, reported, not probed"),
}

_MISUSE_STATE_MACHINE = ("do_step_after_terminate", "set_real_after_terminate",
                         "do_step_before_initialization", "exit_initialization_without_enter",
                         "enter_initialization_twice", "setup_experiment_after_initialization",
                         "set_real_fixed_parameter_after_init")
_MISUSE = Grade(_REC, "FMI 2.0 2.1.7, 4.2.4 (what may be set and got, by type): the "
                      "call is the caller's error; answering it with fmi2Error is "
                      "recommended")
_MISUSE_CALLS = Grade(_REC, "FMI 2.0 4.2.4 (calling sequence): the call is not allowed; "
                            "answering it with fmi2Error is recommended")
_MISUSE_STATES = Grade(_REC, "FMI 2.0 2.1.8: only a state of this FMU may be set; "
                             "refusing another with fmi2Error is recommended")


def grade_of(name: str) -> Grade:
    """The grade and clause of check ``name``."""
    if name in _FMI:
        return _FMI[name]
    if name.startswith("misuse."):
        case = name.partition(".")[2]
        if case in _MISUSE_STATE_MACHINE:
            return _MISUSE_CALLS
        if "state" in case:
            return _MISUSE_STATES
        return _MISUSE
    if name.startswith(("contract.", "friction.", "plant.", "controller.", "source.")):
        kind = name.partition(".")[0]
        return Grade(_CON, f"docs/contracts.md ({'ports' if kind == 'contract' else kind})")
    raise KeyError(f"no grade for the check {name!r}")


def softened(grade: str, strict: bool, contract_asked: bool) -> str | None:
    """Why a failure of this grade is only a warning here (None: it stays a failure)."""
    if grade == _REC and not strict:
        return ("recommended, not required by FMI 2.0: a warning for an FMU of another tool "
                "(a failure with --strict)")
    if grade == _CON and not contract_asked:
        return ("the contract was inferred from the port names, not asked for: a warning "
                "(give --contract, --map or --bound to hold the FMU to it)")
    return None
