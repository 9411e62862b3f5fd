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
- ``crash``: the process died (counted by ``run_isolated``).

``python tests/misuse_matrix.py FMU_DIR`` prints the counts over every FMU in ``FMU_DIR``
(each case in its own forked process); ``tests/test_misuse.py`` asserts the floor for every
catalog FMU. The matrix needs nothing but fmpy and the FMUs, so it also measures FMUs built
by older versions of the project.
"""

from __future__ import annotations

import json
import os
import pickle
import sys
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

if __package__ in (None, ""):  # run as a script
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from cosim.execution import capturing_callbacks, remove_extractions, unzipped  # noqa: E402

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
VERDICTS = ("floor", "error", "vague", "silent", "fatal", "crash")


@dataclass(frozen=True)
class Outcome:
    model: str
    case: str
    status: int  # the worst status the misuse call(s) returned
    logged: bool  # an error-status log was sent
    named: bool  # ... naming the call and the variable / value reference
    next_step: int | None  # the following fmi2DoStep (None after Fatal: no call)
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


class Driver:
    """One FMU instance through fmpy: every call's status, every log captured."""

    def __init__(self, path: Path, name: str = "inst") -> None:
        self.md = read_model_description(str(path))
        self.vars = list(self.md.modelVariables)
        self.logs: list[tuple[int, str]] = []
        self._cb = capturing_callbacks(self.logs)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzipped(Path(path)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(callbacks=self._cb, loggingOn=True)

    def call(self, fn: Callable[..., Any], *args: Any) -> tuple[int, Any]:
        try:
            return OK, fn(*args)
        except FMICallException as exc:
            return exc.status, None

    def init(self) -> None:
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def step(self, t: float = 0.0) -> int:
        h = self.md.defaultExperiment.stepSize if self.md.defaultExperiment else 1e-3
        return self.call(self.fmu.doStep, t, float(h))[0]

    def vr(self, causality: str, type_: str = "Real") -> int | None:
        for v in self.vars:
            if v.causality == causality and v.type == type_:
                return v.valueReference
        return None

    def unknown_vr(self) -> int:
        return max(v.valueReference for v in self.vars) + 100

    def errors(self) -> list[str]:
        return [m for s, m in self.logs if s >= ERROR]


# --- the cases: each returns (status, the words the error log must contain) -----------------
Case = Callable[[Driver, Path], "tuple[int, list[str]] | None"]
CASES: dict[str, tuple[Case, bool]] = {}  # name -> (case, initialize first)


def case(initialize: bool = True) -> Callable[[Case], Case]:
    def register(fn: Case) -> Case:
        CASES[fn.__name__] = (fn, initialize)
        return fn

    return register


def _settable_real(d: Driver) -> int:
    vr = d.vr("input")
    return d.vr("parameter") if vr is None else vr


@case()
def get_integer_on_real(d: Driver, donor: Path):
    vr = d.vr("output")
    return d.call(d.fmu.getInteger, [vr])[0], ["fmi2GetInteger", str(vr)]


@case()
def get_boolean_on_real(d: Driver, donor: Path):
    vr = d.vr("output")
    return d.call(d.fmu.getBoolean, [vr])[0], ["fmi2GetBoolean", str(vr)]


@case()
def get_string_on_real(d: Driver, donor: Path):
    vr = d.vr("output")
    return d.call(d.fmu.getString, [vr])[0], ["fmi2GetString", str(vr)]


@case()
def set_integer_on_real(d: Driver, donor: Path):
    vr = _settable_real(d)
    return d.call(d.fmu.setInteger, [vr], [1])[0], ["fmi2SetInteger", str(vr)]


@case()
def set_boolean_on_real(d: Driver, donor: Path):
    vr = _settable_real(d)
    return d.call(d.fmu.setBoolean, [vr], [True])[0], ["fmi2SetBoolean", str(vr)]


@case()
def set_string_on_real(d: Driver, donor: Path):
    vr = _settable_real(d)
    return d.call(d.fmu.setString, [vr], ["1.0"])[0], ["fmi2SetString", str(vr)]


@case()
def get_real_on_non_real(d: Driver, donor: Path):
    vr = d.vr("parameter", "Integer")
    vr = d.vr("parameter", "Boolean") if vr is None else vr
    if vr is None:
        return None  # the FMU has only Real variables
    return d.call(d.fmu.getReal, [vr])[0], ["fmi2GetReal", str(vr)]


@case()
def get_real_unknown_reference(d: Driver, donor: Path):
    vr = d.unknown_vr()
    return d.call(d.fmu.getReal, [vr])[0], ["fmi2GetReal", str(vr)]


@case()
def set_real_unknown_reference(d: Driver, donor: Path):
    vr = d.unknown_vr()
    return d.call(d.fmu.setReal, [vr], [1.25])[0], ["fmi2SetReal", str(vr)]


@case()
def get_integer_unknown_reference(d: Driver, donor: Path):
    vr = d.unknown_vr()
    return d.call(d.fmu.getInteger, [vr])[0], ["fmi2GetInteger", str(vr)]


@case()
def set_real_on_output(d: Driver, donor: Path):
    vr = d.vr("output")
    return d.call(d.fmu.setReal, [vr], [0.5])[0], ["fmi2SetReal", str(vr)]


@case()
def set_real_fixed_parameter_after_init(d: Driver, donor: Path):
    v = next((v for v in d.vars if v.causality == "parameter" and v.type == "Real"), None)
    if v is None:
        return None
    value = float(v.start) if v.start is not None else 0.0
    return (d.call(d.fmu.setReal, [v.valueReference], [value])[0],
            ["fmi2SetReal", f"'{v.name}'", "fixed"])


def _donor_state(donor: Path) -> tuple[Driver, Any]:
    other = Driver(donor, "donor")
    other.init()
    other.step()
    return other, other.fmu.getFMUstate()


@case()
def set_state_of_another_fmu(d: Driver, donor: Path):
    _, state = _donor_state(donor)
    return d.call(d.fmu.setFMUstate, state)[0], ["fmi2SetFMUstate", "another FMU"]


@case()
def deserialize_state_of_another_fmu(d: Driver, donor: Path):
    other, state = _donor_state(donor)
    return _deserialize_and_set(d, bytes(other.fmu.serializeFMUstate(state)),
                                ["fmi2SetFMUstate", "another FMU"])


def _deserialize_and_set(d: Driver, blob: bytes, words: list[str]) -> tuple[int, list[str]]:
    status, state = d.call(d.fmu.deSerializeFMUstate, blob)
    if status >= ERROR:
        return status, words
    return max(status, d.call(d.fmu.setFMUstate, state)[0]), words


def _own_blob(d: Driver) -> dict[str, Any]:
    d.step()
    return json.loads(bytes(d.fmu.serializeFMUstate(d.fmu.getFMUstate())))


@case()
def state_of_another_shape(d: Driver, donor: Path):
    state = _own_blob(d)
    kernel = state.get("kernel", state)
    inner = kernel.get("state", kernel) if isinstance(kernel, dict) else kernel
    inner["unexpected"] = [1.0, 2.0]  # a key this FMU's state does not have
    return _deserialize_and_set(d, json.dumps(state).encode(), ["fmi2SetFMUstate", "shape"])


@case()
def state_with_a_key_missing(d: Driver, donor: Path):
    state = _own_blob(d)
    state.pop("y", None) if "y" in state else state.popitem()
    return _deserialize_and_set(d, json.dumps(state).encode(), ["fmi2SetFMUstate", "'y'"])


@case()
def state_of_another_format(d: Driver, donor: Path):
    state = _own_blob(d)
    state["format"] = 99
    return _deserialize_and_set(d, json.dumps(state).encode(), ["fmi2SetFMUstate", "format"])


@case()
def state_of_garbage_bytes(d: Driver, donor: Path):
    return _deserialize_and_set(d, b"\x00\xffnot a state", ["fmi2DeSerializeFMUstate"])


@case()
def state_of_no_bytes(d: Driver, donor: Path):
    return _deserialize_and_set(d, b"", ["fmi2DeSerializeFMUstate"])


@case()
def do_step_after_terminate(d: Driver, donor: Path):
    d.step()
    d.fmu.terminate()
    return d.step(0.001), ["fmi2DoStep", "fmi2Terminate"]


@case()
def set_real_after_terminate(d: Driver, donor: Path):
    vr = _settable_real(d)
    d.fmu.terminate()
    return d.call(d.fmu.setReal, [vr], [0.5])[0], ["fmi2SetReal", "fmi2Terminate"]


@case(initialize=False)
def do_step_before_initialization(d: Driver, donor: Path):
    return d.step(), ["fmi2DoStep", "before initialization"]


@case(initialize=False)
def exit_initialization_without_enter(d: Driver, donor: Path):
    d.fmu.setupExperiment(startTime=0.0)
    return (d.call(d.fmu.exitInitializationMode)[0],
            ["fmi2ExitInitializationMode", "fmi2EnterInitializationMode"])


@case()
def enter_initialization_twice(d: Driver, donor: Path):
    return d.call(d.fmu.enterInitializationMode)[0], ["fmi2EnterInitializationMode"]


@case()
def setup_experiment_after_initialization(d: Driver, donor: Path):
    return d.call(d.fmu.setupExperiment, None, 0.0)[0], ["fmi2SetupExperiment"]


def run_case(path: Path, donor: Path, name: str) -> Outcome | None:
    """Misuse a fresh instance of ``path`` by case ``name``; None if it does not apply."""
    fn, initialize = CASES[name]
    d = Driver(path)
    if initialize:
        d.init()
    got = fn(d, donor)
    if got is None:
        return None
    status, words = got
    errors = d.errors()
    next_step = d.step(0.002) if status < FATAL else None
    named = any(all(w in m for w in words) for m in errors)
    return Outcome(path.stem, name, status, bool(errors), named, next_step,
                   errors[0] if errors else "")


def donor_for(path: Path) -> Path:
    """Another FMU of the same folder, for the foreign-state cases."""
    other = "UnitMass" if path.stem != "UnitMass" else "StepTranslational"
    return path.with_name(f"{other}.fmu")


def run_all(path: Path) -> list[Outcome]:
    """Every case on ``path`` in this process (each on its own instance)."""
    out = [run_case(path, donor_for(path), name) for name in CASES]
    return [o for o in out if o is not None]


def run_isolated(path: Path, name: str) -> Outcome | str | None:
    """``run_case`` in a forked child; "crash" if the child died without a result."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        try:
            payload = pickle.dumps(run_case(path, donor_for(path), name))
        except BaseException as exc:  # noqa: BLE001
            payload = pickle.dumps(f"exception: {type(exc).__name__}: {exc}")
        with os.fdopen(w, "wb") as f:
            f.write(payload)
        remove_extractions()  # os._exit skips atexit
        os._exit(0)
    os.close(w)
    with os.fdopen(r, "rb") as f:
        data = f.read()
    os.waitpid(pid, 0)
    return pickle.loads(data) if data else "crash"


def main(argv: list[str]) -> int:
    fmu_dir = Path(argv[0])
    counts: dict[str, Counter[str]] = {name: Counter() for name in CASES}
    for path in sorted(fmu_dir.glob("*.fmu")):
        for name in CASES:
            got = run_isolated(path, name)
            if got is None:
                continue
            counts[name][got.verdict if isinstance(got, Outcome) else "crash"] += 1
    total: Counter[str] = sum(counts.values(), Counter())
    print(f"misuse matrix over {len(list(fmu_dir.glob('*.fmu')))} FMUs in {fmu_dir}")
    print("| case | " + " | ".join(VERDICTS) + " |")
    print("|---|" + "---|" * len(VERDICTS))
    for name, c in counts.items():
        print(f"| {name} | " + " | ".join(str(c[v]) for v in VERDICTS) + " |")
    print("| **all** | " + " | ".join(str(total[v]) for v in VERDICTS) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
