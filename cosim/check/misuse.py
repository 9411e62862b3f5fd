"""The FMI misuse matrix: every recoverable misuse of an FMU, and what the FMU answered.

Each case takes a fresh instance (initialized unless the case is about initialization),
misuses it once, then calls ``fmi2DoStep``. Its outcome is one of

- ``floor``: the call returned OK (or Discard, for a refused doStep), an error-status log
  named the FMI call and the variable or value reference (or what was wrong with the state),
  and the next doStep was refused with Discard;
- ``error``: the call returned fmi2Error (better than the floor; pythonfmu 0.7.0 cannot);
- ``vague``: refused as above, but the log does not name the call and the variable;
- ``silent``: OK with no error log, or the next doStep still accepted;
- ``fatal``: fmi2Fatal (the instance is then unusable; no call follows);
- ``crash``: the process died (``cosim.check.isolation`` reports it).

A case that does not apply to an FMU raises ``NotApplicable`` with the reason: no variable
of the kind it needs, a value reference that FMI 2.0 allows for that type too (value
references are unique per type only), no FMU state, a serialized state that is not this
project's JSON (the shape and format cases edit it), or no donor FMU for the foreign-state
cases (a state handle of another FMU is only meaningful between FMUs of one tool: the donor
must come from the same tool).

``python -m cosim.check.matrix FMU_DIR`` prints the counts over every FMU in a folder. The
matrix needs nothing but fmpy and the FMUs, so it also measures FMUs built by older versions
of the project.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from fmpy.fmi1 import FMICallException

from .fmu import DISCARD, ERROR, FATAL, OK, WARNING, CSInstance, FmuInfo

VERDICTS = ("floor", "error", "vague", "silent", "fatal", "crash")


class NotApplicable(Exception):
    """The case does not apply to this FMU (the message says why)."""


@dataclass(frozen=True)
class Outcome:
    model: str
    case: str
    status: int  # the worst status the misuse call(s) returned
    logged: bool  # an error-status log was sent
    named: bool  # ... naming the call and the variable / value reference
    next_step: int | None  # the following fmi2DoStep (None after Fatal or Error: no call)
    message: str = ""

    @property
    def verdict(self) -> str:
        if self.status >= FATAL:
            return "fatal"
        if self.status == ERROR:
            return "error"
        if not self.logged or self.next_step != DISCARD or self.status not in (OK, WARNING,
                                                                              DISCARD):
            return "silent"
        return "floor" if self.named else "vague"


class Driver(CSInstance):
    """One Co-Simulation instance for a case: calls that give their status and value."""

    def value(self, fn: Callable[..., Any], *args: Any) -> tuple[int, Any]:
        try:
            return OK, fn(*args)
        except FMICallException as exc:
            return exc.status, None

    def plain_init(self) -> None:
        """Initialize (with the check's start values), raising on a refusal: a case starts
        from an initialized instance."""
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in self.info.start_values.items():
            self.set(name, value)
        self.fmu.exitInitializationMode()

    clock = 0.0  # where the last accepted step ended

    def step_at(self, t: float | None = None) -> int:
        """fmi2DoStep of the default step at ``t`` (default: where the last one ended)."""
        t = self.clock if t is None else t
        status = self.value(self.fmu.doStep, t, self.info.default_step)[0]
        if status == OK:
            self.clock = t + self.info.default_step
        return status

    def vr(self, causality: str, type_: str = "Real") -> int | None:
        for v in self.info.md.modelVariables:
            if v.causality == causality and v.type == type_:
                return int(v.valueReference)
        return None

    def unknown_vr(self) -> int:
        return max(v.valueReference for v in self.info.md.modelVariables) + 100

    def typed(self, vr: int, type_: str) -> str | None:
        """The variable of ``type_`` with value reference ``vr``, if any."""
        kinds = ("Integer", "Enumeration") if type_ == "Integer" else (type_,)
        for v in self.info.md.modelVariables:
            if v.valueReference == vr and v.type in kinds:
                return str(v.name)
        return None

    def wrong_type(self, vr: int | None, type_: str) -> int:
        """``vr`` for a wrong-type call of ``type_``, or NotApplicable."""
        if vr is None:
            raise NotApplicable("no variable of the kind the case needs")
        also = self.typed(vr, type_)
        if also is not None:
            raise NotApplicable(f"value reference {vr} is also the {type_} variable "
                                f"{also!r} (FMI 2.0 value references are unique per type "
                                f"only): the call is legal")
        return vr


# --- the cases: each returns (status, the words the error log must contain) -----------------
Case = Callable[[Driver, "FmuInfo | None"], "tuple[int, list[str]]"]
CASES: dict[str, tuple[Case, bool]] = {}  # name -> (case, initialize first)


def case(initialize: bool = True) -> Callable[[Case], Case]:
    def register(fn: Case) -> Case:
        CASES[fn.__name__] = (fn, initialize)
        return fn

    return register


def _settable_real(d: Driver) -> int | None:
    vr = d.vr("input")
    return d.vr("parameter") if vr is None else vr


@case()
def get_integer_on_real(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    vr = d.wrong_type(d.vr("output"), "Integer")
    return d.value(d.fmu.getInteger, [vr])[0], ["fmi2GetInteger", str(vr)]


@case()
def get_boolean_on_real(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    vr = d.wrong_type(d.vr("output"), "Boolean")
    return d.value(d.fmu.getBoolean, [vr])[0], ["fmi2GetBoolean", str(vr)]


@case()
def get_string_on_real(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    vr = d.wrong_type(d.vr("output"), "String")
    return d.value(d.fmu.getString, [vr])[0], ["fmi2GetString", str(vr)]


@case()
def set_integer_on_real(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    vr = d.wrong_type(_settable_real(d), "Integer")
    return d.value(d.fmu.setInteger, [vr], [1])[0], ["fmi2SetInteger", str(vr)]


@case()
def set_boolean_on_real(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    vr = d.wrong_type(_settable_real(d), "Boolean")
    return d.value(d.fmu.setBoolean, [vr], [True])[0], ["fmi2SetBoolean", str(vr)]


@case()
def set_string_on_real(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    vr = d.wrong_type(_settable_real(d), "String")
    return d.value(d.fmu.setString, [vr], ["1.0"])[0], ["fmi2SetString", str(vr)]


@case()
def get_real_on_non_real(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    vr = d.vr("parameter", "Integer")
    vr = d.vr("parameter", "Boolean") if vr is None else vr
    if vr is None:
        raise NotApplicable("the FMU has no Integer or Boolean parameter")
    vr = d.wrong_type(vr, "Real")
    return d.value(d.fmu.getReal, [vr])[0], ["fmi2GetReal", str(vr)]


@case()
def get_real_unknown_reference(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    vr = d.unknown_vr()
    return d.value(d.fmu.getReal, [vr])[0], ["fmi2GetReal", str(vr)]


@case()
def set_real_unknown_reference(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    vr = d.unknown_vr()
    return d.value(d.fmu.setReal, [vr], [1.25])[0], ["fmi2SetReal", str(vr)]


@case()
def get_integer_unknown_reference(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    vr = d.unknown_vr()
    return d.value(d.fmu.getInteger, [vr])[0], ["fmi2GetInteger", str(vr)]


@case()
def set_real_on_output(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    vr = d.vr("output")
    if vr is None:
        raise NotApplicable("the FMU has no Real output")
    return d.value(d.fmu.setReal, [vr], [0.5])[0], ["fmi2SetReal", str(vr)]


@case()
def set_real_fixed_parameter_after_init(d: Driver, donor: FmuInfo | None
                                        ) -> tuple[int, list[str]]:
    v = next((v for v in d.info.md.modelVariables
              if v.causality == "parameter" and v.type == "Real"
              and v.variability == "fixed"), None)
    if v is None:
        raise NotApplicable("the FMU has no fixed Real parameter")
    value = float(v.start) if v.start is not None else 0.0
    return (d.value(d.fmu.setReal, [v.valueReference], [value])[0],
            ["fmi2SetReal", f"'{v.name}'", "fixed"])


def _needs_state(d: Driver, serialize: bool = False) -> None:
    if not d.info.can_state:
        raise NotApplicable("the FMU declares canGetAndSetFMUstate=\"false\"")
    if serialize and not d.info.can_serialize:
        raise NotApplicable("the FMU declares canSerializeFMUstate=\"false\"")


def _donor_state(donor: FmuInfo | None) -> tuple[Driver, Any]:
    if donor is None:
        raise NotApplicable("no donor FMU given (another FMU of the same tool, whose state is "
                            "offered to this one; cosim check --donor FILE.fmu)")
    other = Driver(donor, "donor")
    other.plain_init()
    other.step_at()
    return other, other.fmu.getFMUstate()


@case()
def set_state_of_another_fmu(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    _needs_state(d)
    _, state = _donor_state(donor)
    return d.value(d.fmu.setFMUstate, state)[0], ["fmi2SetFMUstate", "another FMU"]


@case()
def deserialize_state_of_another_fmu(d: Driver, donor: FmuInfo | None
                                     ) -> tuple[int, list[str]]:
    _needs_state(d, serialize=True)
    other, state = _donor_state(donor)
    return _deserialize_and_set(d, bytes(other.fmu.serializeFMUstate(state)),
                                ["fmi2SetFMUstate", "another FMU"])


def _deserialize_and_set(d: Driver, blob: bytes, words: list[str]) -> tuple[int, list[str]]:
    status, state = d.value(d.fmu.deSerializeFMUstate, blob)
    if status >= ERROR:
        return status, words
    return max(status, d.value(d.fmu.setFMUstate, state)[0]), words


def _own_blob(d: Driver) -> dict[str, Any]:
    _needs_state(d, serialize=True)
    d.step_at()
    blob = bytes(d.fmu.serializeFMUstate(d.fmu.getFMUstate()))
    try:
        state = json.loads(blob)
    except (UnicodeDecodeError, ValueError):
        raise NotApplicable(f"the serialized state ({len(blob)} bytes) is not JSON: the case "
                            f"edits this project's state format") from None
    if not isinstance(state, dict):
        raise NotApplicable("the serialized state is not a JSON object")
    return state


@case()
def state_of_another_shape(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    state = _own_blob(d)
    kernel = state.get("kernel", state)
    inner = kernel.get("state", kernel) if isinstance(kernel, dict) else kernel
    inner["unexpected"] = [1.0, 2.0]  # a key this FMU's state does not have
    return _deserialize_and_set(d, json.dumps(state).encode(), ["fmi2SetFMUstate", "shape"])


@case()
def state_with_a_key_missing(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    state = _own_blob(d)
    state.pop("y", None) if "y" in state else state.popitem()
    return _deserialize_and_set(d, json.dumps(state).encode(), ["fmi2SetFMUstate", "'y'"])


@case()
def state_of_another_format(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    state = _own_blob(d)
    state["format"] = 99
    return _deserialize_and_set(d, json.dumps(state).encode(), ["fmi2SetFMUstate", "format"])


@case()
def state_of_garbage_bytes(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    _needs_state(d, serialize=True)
    return _deserialize_and_set(d, b"\x00\xffnot a state", ["fmi2DeSerializeFMUstate"])


@case()
def state_of_no_bytes(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    _needs_state(d, serialize=True)
    return _deserialize_and_set(d, b"", ["fmi2DeSerializeFMUstate"])


@case()
def do_step_after_terminate(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    d.step_at()
    d.fmu.terminate()
    return d.step_at(0.001), ["fmi2DoStep", "fmi2Terminate"]


@case()
def set_real_after_terminate(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    vr = _settable_real(d)
    if vr is None:
        raise NotApplicable("the FMU has no Real input or parameter")
    d.fmu.terminate()
    return d.value(d.fmu.setReal, [vr], [0.5])[0], ["fmi2SetReal", "fmi2Terminate"]


@case(initialize=False)
def do_step_before_initialization(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    return d.step_at(), ["fmi2DoStep", "before initialization"]


@case(initialize=False)
def exit_initialization_without_enter(d: Driver, donor: FmuInfo | None
                                      ) -> tuple[int, list[str]]:
    d.fmu.setupExperiment(startTime=0.0)
    return (d.value(d.fmu.exitInitializationMode)[0],
            ["fmi2ExitInitializationMode", "fmi2EnterInitializationMode"])


@case()
def enter_initialization_twice(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    return d.value(d.fmu.enterInitializationMode)[0], ["fmi2EnterInitializationMode"]


@case()
def setup_experiment_after_initialization(d: Driver, donor: FmuInfo | None
                                          ) -> tuple[int, list[str]]:
    return d.value(d.fmu.setupExperiment, None, 0.0)[0], ["fmi2SetupExperiment"]


@case()
def do_step_jump_forward(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    d.step_at()
    ended = d.clock
    jump = ended + 1000 * d.info.default_step  # e.g. from 0.001 s to 1.001 s
    return d.step_at(jump), ["fmi2DoStep", repr(jump), repr(ended), "forward"]


@case()
def do_step_back_in_time(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    d.step_at()
    d.step_at()
    ended = d.clock
    return d.step_at(0.0), ["fmi2DoStep", "0.0", repr(ended), "back"]


@case()
def terminate_twice(d: Driver, donor: FmuInfo | None) -> tuple[int, list[str]]:
    d.step_at()
    d.fmu.terminate()
    return d.value(d.fmu.terminate)[0], ["fmi2Terminate", "twice"]


def run_case(info: FmuInfo, donor: FmuInfo | None, name: str) -> Outcome:
    """Misuse a fresh instance by case ``name`` (NotApplicable if it does not apply)."""
    fn, initialize = CASES[name]
    d = Driver(info)
    if initialize:
        d.plain_init()
    status, words = fn(d, donor)
    errors = d.errors()
    next_step = d.step_at() if status < ERROR else None  # from where the instance stands
    named = any(all(w in m for w in words) for m in errors)
    return Outcome(info.model, name, status, bool(errors), named, next_step,
                   errors[0] if errors else "")
