"""The thin pythonfmu adapter every component FMU is made of.

``KernelSlave`` turns a kernel's declarations into FMI variables and maps the FMI calls onto
the kernel. Direct-feedthrough outputs are recomputed as soon as an input is set, so a master
reading them in dependency order sees no artificial delay.

Under pythonfmu 0.7.0 an exception escaping any callback becomes fmi2Fatal (and pythonfmu
releases the instance's Python objects), and a callback can only return OK otherwise; only
``do_step`` can refuse (False is fmi2Discard). So nothing here raises. Every recoverable
misuse (a bad parameter or input, a wrong-type or unknown value reference, setting an output
or a fixed parameter after initialization, a call in the wrong state, a state blob of another
FMU, of another shape or not a state at all, a ``fmi2DoStep`` whose communication point is
not where the previous step ended, a second ``fmi2Terminate``) is logged at error status
naming the FMI call and the variable, value reference or times, and every later
``do_step`` is refused.

The serialized state carries the model's GUID and ``STATE_FORMAT``; a state that does not
match this FMU is refused and the instance keeps its own. The GUID is fixed by the build
(``build_guid``), not drawn per instance as pythonfmu does.
"""

from __future__ import annotations

import ctypes
import functools
import json
import math
import sys
import uuid
from collections.abc import Callable
from typing import Any, ClassVar

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real, String

from .kernel import Kernel

isfinite = math.isfinite  # (a global: the hot callbacks use it at every call)
TIME_TOLERANCE = 1e-12  # relative: a step starting this close to where the last one ended
STATE_FORMAT = 2  # layout of the FMU state (1: before it carried format, GUID and mode)
_GUID_NAMESPACE = uuid.UUID("0b4c1f8e-5a3d-5c2e-9d47-6f1e2a7c9b30")  # this project's GUIDs

# pythonfmu 0.7.0's fmi2Instantiate releases a borrowed reference to the FMU script's module
# globals (findClass, PySlaveInstance.cpp:116). Measured: the second instantiation of an FMU
# whose script defines no function segfaulted. The linux64 library is patched by the build
# (cosim/build/pythonfmu_patch.py); the win64 one is not, so there every instantiation gives one
# reference back here (docs/pythonfmu_defects.md).
_GLOBALS_ANCHOR: list[dict[str, Any]] = []
_UNPATCHED_RELEASE = sys.platform == "win32"

_KINDS: dict[str, tuple[type[Any], Callable[[Any], Any], Any]] = {
    "Real": (Real, float, math.nan),
    "Integer": (Integer, int, 0),
    "Boolean": (Boolean, bool, False),
    "String": (String, str, ""),
}
_CLASS_KIND = {Real: "Real", Integer: "Integer", Boolean: "Boolean", String: "String"}


def build_guid(model_name: str, build_hash: str) -> str:
    """The GUID of the FMU ``model_name`` built from sources with ``build_hash``."""
    return str(uuid.uuid5(_GUID_NAMESPACE, f"{model_name}/{build_hash}"))


def _undo_instantiation_leaks(cls: type, resources: str | None) -> None:
    """Undo what pythonfmu 0.7.0's fmi2Instantiate leaves behind at every call.

    Its constructor puts the resources folder first on ``sys.path`` again at every
    instantiation, as a new string whose own reference it never releases
    (PySlaveInstance.cpp:148): that reference is released here and one entry is kept. On
    Windows, hand back the globals reference it releases (see ``_GLOBALS_ANCHOR``).
    """
    if resources and sys.path and sys.path[0] == resources:
        entry = sys.path[0]
        # the list's reference, pythonfmu's, ``entry`` and getrefcount's argument
        if sys.getrefcount(entry) == 4:
            ctypes.pythonapi.Py_DecRef(ctypes.py_object(entry))
        del entry
    if resources and sys.path.count(resources) > 1:
        first = sys.path.index(resources) + 1
        sys.path[first:] = [p for p in sys.path[first:] if p != resources]
    if _UNPATCHED_RELEASE:
        module = sys.modules.get(cls.__module__)
        if module is not None:
            _GLOBALS_ANCHOR.append(module.__dict__)


def _never_raises(call: str, fallback: Callable[..., Any] = lambda self, *a: None) -> Any:
    """Decorate an FMI callback: an exception becomes an error log, never fmi2Fatal."""

    def wrap(method: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(method)
        def guarded(self: KernelSlave, *args: Any) -> Any:
            try:
                return method(self, *args)
            except Exception as exc:  # noqa: BLE001 - escaping would be fmi2Fatal
                self._fail(f"{call}: {type(exc).__name__}: {exc}")
                return fallback(self, *args)

        return guarded

    return wrap


def _defaults(kind: str) -> Callable[..., list[Any]]:
    return lambda self, vrs: [_KINDS[kind][2]] * len(vrs)


def _scalar_kind(value: Any) -> str:
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, (int, float)) or value is None:  # None: a state not yet filled
        return "number"
    return type(value).__name__


def shape_problem(expected: Any, got: Any, path: str = "state") -> str | None:
    """Why ``got`` does not have the shape of ``expected`` (a JSON-safe state), or None.

    Objects must have the same keys; a list of numbers (a state vector) the same length; the
    items of a list of lists (a memory stack, any depth) the shape of the expected first one.
    """
    if isinstance(expected, dict):
        if not isinstance(got, dict):
            return f"{path} is {_scalar_kind(got)}, expected an object"
        if set(got) != set(expected):
            missing, extra = sorted(set(expected) - set(got)), sorted(set(got) - set(expected))
            return f"{path} has keys missing {missing} and unexpected {extra}"
        for k, v in expected.items():
            problem = shape_problem(v, got[k], f"{path}[{k!r}]")
            if problem:
                return problem
        return None
    if isinstance(expected, list):
        if not isinstance(got, list):
            return f"{path} is {_scalar_kind(got)}, expected a list"
        vector = all(not isinstance(e, (list, dict)) for e in expected)
        if expected and vector and len(got) != len(expected):
            return f"{path} has {len(got)} entries, expected {len(expected)}"
        for i, g in enumerate(got if expected else ()):
            problem = shape_problem(expected[i] if vector else expected[0], g, f"{path}[{i}]")
            if problem:
                return problem
        return None
    if _scalar_kind(got) != _scalar_kind(expected):
        return f"{path} is {_scalar_kind(got)}, expected {_scalar_kind(expected)}"
    return None


class KernelSlave(Fmi2Slave):
    """FMI 2.0 co-simulation slave over one kernel (subclass sets ``kernel_class``)."""

    kernel_class: ClassVar[type[Kernel]]
    domain: ClassVar[str] = ""
    fmu_guid: ClassVar[str] = ""  # set by the build; else derived from the class

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        _undo_instantiation_leaks(type(self), self.resources)
        k = self.kernel_class
        cls = type(self)
        self.guid = cls.fmu_guid or build_guid(cls.__qualname__, cls.__module__)
        self.modelName = cls.__name__
        self.description = k.description
        self.default_experiment = DefaultExperiment(
            start_time=0.0, stop_time=k.default_stop, step_size=k.default_step
        )
        self.kernel: Kernel = k()
        self._error: str | None = None
        # FMI 2.0 co-simulation states: instantiated -> initialization -> stepping -> terminated
        self._mode = "instantiated"
        self._params_changed = False
        self._time = 0.0
        self._names: dict[int, str] = {}
        for q in k.parameters:
            self._register_parameter(q)
        for i in k.inputs:
            self._register_input(i.name)
        for o in k.outputs:
            self._register(
                Real(
                    o.name,
                    causality=Fmi2Causality.output,
                    variability=Fmi2Variability.continuous,
                    getter=self._output_getter(o.name),
                )
            )
        # the fast paths of the hot callbacks (see "Hot path" below)
        self._u, self._y = self.kernel.u, self.kernel.y
        self._output = self.kernel.y.__getitem__
        self._real_inputs = {vr: n for vr, n in self._names.items()
                             if n in self.kernel.u and isinstance(self.vars[vr], Real)}
        self._real_outputs = {vr: n for vr, n in self._names.items()
                              if self.vars[vr].causality == Fmi2Causality.output}
        self._fast_set: dict[tuple[int, ...], tuple[str, ...]] = {}
        self._fast_get: dict[tuple[int, ...], tuple[str, ...]] = {}
        self._max_step = float(k.max_step)
        self._refresh()

    @property
    def _initialized(self) -> bool:
        return self._mode in ("stepping", "terminated")

    # --- variable registration ----------------------------------------------------------
    def _register(self, var: Any) -> None:
        self.register_variable(var, nested=False)
        self._names[var.value_reference] = var.name

    def _register_parameter(self, q: Any) -> None:
        cls = {"real": Real, "integer": Integer, "boolean": Boolean}[q.kind]
        convert = {"real": float, "integer": int, "boolean": bool}[q.kind]
        p = self.kernel.p

        def getter(name: str = q.name) -> Any:
            return convert(p[name])

        def setter(value: Any, q: Any = q) -> str | None:
            return self._set_parameter(q, value)

        self._register(
            cls(
                q.name,
                causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.fixed,
                getter=getter,
                setter=setter,
            )
        )

    def _register_input(self, name: str) -> None:
        u = self.kernel.u

        def getter() -> float:
            return u[name]

        def setter(value: float) -> str | None:
            v = float(value)
            if not math.isfinite(v):
                return f"input {name!r} = {v!r} is not finite"
            u[name] = v
            return None

        self._register(
            Real(
                name,
                causality=Fmi2Causality.input,
                variability=Fmi2Variability.continuous,
                getter=getter,
                setter=setter,
            )
        )

    def _output_getter(self, name: str) -> Any:
        y = self.kernel.y
        return lambda: y[name]

    # --- errors -------------------------------------------------------------------------
    def log(self, msg: str, status: Fmi2Status = Fmi2Status.ok, category: str | None = None,
            debug: Any = None) -> None:
        """pythonfmu's log, with every '%' written '%%': the FMI logger takes the message
        as a printf format (FMI 2.0 2.1.5), which the host applies (a value or an exception
        text with a '%' in it must not become a placeholder)."""
        super().log(msg.replace("%", "%%"), status, category, debug)

    def _fail(self, message: str) -> None:
        """Log at error status and refuse every following step."""
        self._error = message
        self.log(f"{self.instance_name}: {message}", Fmi2Status.error)

    def _set_parameter(self, q: Any, value: Any) -> str | None:
        """Set a parameter before initialization; else why not."""
        problem = q.problem(value)
        if problem:
            return problem
        if self._initialized:
            return f"parameter {q.name!r} is fixed after initialization (got {value!r})"
        self.kernel.p[q.name] = float(value)
        self._params_changed = True
        return None

    def _refresh(self) -> None:
        """Recompute outputs from state and inputs (re-deriving the initial state if needed).

        During initialization parameters arrive one at a time, so a combination that is
        inconsistent only until its partner is set (u_min above the default u_max) is not an
        error yet: it is checked for good at exitInitializationMode.
        """
        if self._params_changed and not self._initialized:
            try:
                self.kernel.reset()
            except Exception:  # noqa: BLE001 - judged at exit_initialization_mode
                return
            self._params_changed = False
        try:
            self.kernel.compute_outputs(self._time)
        except Exception as exc:  # a kernel error must not become fmi2Fatal
            self._fail(f"output computation failed: {type(exc).__name__}: {exc}")
            return
        self._check_outputs()

    def _check_outputs(self) -> bool:
        """Refuse (error log, then Discard) when an output is not finite."""
        for name, value in self.kernel.y.items():
            if not math.isfinite(value):
                self._fail(f"non-finite output {name!r} = {value!r} at t={self._time!r}")
                return False
        return True

    def _wrong_reference(self, call: str, kind: str, vr: int, value: Any = None) -> None:
        """Log that ``vr`` is unknown or not a variable of ``kind``."""
        var = self.vars.get(vr)
        with_value = "" if value is None else f" (value {value!r})"
        if var is None:
            self._fail(f"{call}: unknown {kind} variable: value reference {vr}{with_value}")
        else:
            actual = _CLASS_KIND.get(type(var), type(var).__name__)
            self._fail(f"{call}: value reference {vr} is {self._names[vr]!r}, a {actual} "
                       f"variable, not {kind}{with_value}")

    # --- FMI callbacks: get and set -----------------------------------------------------
    def _set(self, vrs: list[int], values: list[Any], kind: str) -> None:
        if self._mode == "terminated":
            self._fail(f"fmi2Set{kind} after fmi2Terminate (value references {list(vrs)}, "
                       f"values {list(values)!r}): refused")
            return
        cls, variables = _KINDS[kind][0], self.vars
        for vr, value in zip(vrs, values):
            var = variables.get(vr)
            if not isinstance(var, cls):
                self._wrong_reference(f"fmi2Set{kind}", kind, vr, value)
                continue
            if var.setter is None:
                self._fail(f"fmi2Set{kind}: {self._names[vr]!r} (value reference {vr}) is "
                           f"an output and cannot be set (value {value!r})")
                continue
            try:
                problem = var.setter(value)
            except Exception as exc:  # noqa: BLE001
                problem = f"cannot set {self._names[vr]!r} = {value!r}: {exc}"
            if problem:
                self._fail(f"fmi2Set{kind}: {problem} (value reference {vr})")
        self._refresh()

    def _get(self, vrs: list[int], kind: str) -> list[Any]:
        cls, convert, default = _KINDS[kind]
        variables, out = self.vars, []
        for vr in vrs:
            var = variables.get(vr)
            if isinstance(var, cls):
                out.append(convert(var.getter()))
            else:
                self._wrong_reference(f"fmi2Get{kind}", kind, vr)
                out.append(default)
        return out

    # --- hot path ---------------------------------------------------------------------
    # What a master does at every communication step: fmi2SetReal of inputs and
    # fmi2GetReal of outputs by value-reference lists it has used before, and fmi2DoStep of
    # an initialized instance without error. These take a fast path that does the same as
    # the checked one (same values, same order, same messages) without the per-variable
    # lookups; the first call with a list, any misuse and any non-finite value take the
    # checked path. Each callback guards itself (an exception would be fmi2Fatal).
    def set_real(self, vrs: list[int], values: list[float]) -> None:
        try:
            names = self._fast_set.get(tuple(vrs))
            if names is None or self._mode != "stepping":
                self._set(vrs, values, "Real")
                self._learn(vrs, self._real_inputs, self._fast_set)
                return
            try:
                finite = isfinite(sum(values))
            except Exception:  # noqa: BLE001 - not numbers: the checked path says which
                finite = False
            if not finite:
                self._set(vrs, values, "Real")
                return
            u = self._u
            for name, value in zip(names, values):
                u[name] = float(value)
            try:
                self.kernel.compute_outputs(self._time)
            except Exception as exc:  # a kernel error must not become fmi2Fatal
                self._fail(f"output computation failed: {type(exc).__name__}: {exc}")
                return
            try:
                finite = isfinite(sum(self._y.values()))
            except Exception:  # noqa: BLE001 - the check below names the output
                finite = False
            if not finite:
                self._check_outputs()
        except Exception as exc:  # noqa: BLE001 - escaping would be fmi2Fatal
            self._fail(f"fmi2SetReal: {type(exc).__name__}: {exc}")

    def get_real(self, vrs: list[int]) -> list[float]:
        try:
            names = self._fast_get.get(tuple(vrs))
            if names is None:
                out = self._get(vrs, "Real")
                self._learn(vrs, self._real_outputs, self._fast_get)
                return out
            return list(map(self._output, names))
        except Exception as exc:  # noqa: BLE001 - escaping would be fmi2Fatal
            self._fail(f"fmi2GetReal: {type(exc).__name__}: {exc}")
            return [math.nan] * len(vrs)

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            if (self._error is not None or self._mode != "stepping"
                    or current_time != self._time):
                return self._do_step_checked(current_time, step_size)
            t, h = float(current_time), float(step_size)
            if not 0.0 <= h <= self._max_step:
                return self._do_step_checked(current_time, step_size)
            k = self.kernel
            try:
                k.advance(t, h)
                self._time = t + h
                k.compute_outputs(self._time)
            except Exception as exc:
                self._fail(f"step at t={current_time!r} failed: {type(exc).__name__}: {exc}")
                return False
            try:
                if isfinite(sum(self._y.values())):
                    return True
            except Exception:  # noqa: BLE001 - the check below names the output
                pass
            return self._check_outputs()
        except Exception as exc:  # noqa: BLE001 - escaping would be fmi2Fatal
            self._fail(f"fmi2DoStep: {type(exc).__name__}: {exc}")
            return False

    @staticmethod
    def _learn(vrs: list[int], kind: dict[int, str],
               fast: dict[tuple[int, ...], tuple[str, ...]]) -> None:
        """Remember ``vrs`` for the fast path if every one is a variable of ``kind``
        (at most 256 lists: a fuzzing host cannot grow the cache without bound)."""
        if len(fast) < 256 and all(vr in kind for vr in vrs):
            fast[tuple(vrs)] = tuple(kind[vr] for vr in vrs)

    @_never_raises("fmi2SetInteger")
    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._set(vrs, values, "Integer")

    @_never_raises("fmi2SetBoolean")
    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._set(vrs, values, "Boolean")

    @_never_raises("fmi2SetString")
    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self._set(vrs, values, "String")

    @_never_raises("fmi2GetInteger", _defaults("Integer"))
    def get_integer(self, vrs: list[int]) -> list[int]:
        return self._get(vrs, "Integer")

    @_never_raises("fmi2GetBoolean", _defaults("Boolean"))
    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return self._get(vrs, "Boolean")

    @_never_raises("fmi2GetString", _defaults("String"))
    def get_string(self, vrs: list[int]) -> list[str]:
        return self._get(vrs, "String")

    # --- FMI callbacks: the state machine -----------------------------------------------
    @_never_raises("fmi2SetupExperiment")
    def setup_experiment(self, start_time: float, stop_time: Any, tolerance: Any) -> None:
        if self._mode != "instantiated":
            self._fail(f"fmi2SetupExperiment(startTime={start_time!r}) in the {self._mode} "
                       f"state: only allowed before fmi2EnterInitializationMode")
            return
        self._time = float(start_time)

    @_never_raises("fmi2EnterInitializationMode")
    def enter_initialization_mode(self) -> None:
        if self._mode != "instantiated":
            self._fail(f"fmi2EnterInitializationMode in the {self._mode} state: only "
                       f"allowed once, after fmi2Instantiate (or fmi2Reset)")
            return
        self._mode = "initialization"

    @_never_raises("fmi2ExitInitializationMode")
    def exit_initialization_mode(self) -> None:
        if self._mode != "initialization":
            self._fail(f"fmi2ExitInitializationMode in the {self._mode} state: only allowed "
                       f"after fmi2EnterInitializationMode")
            if self._initialized:
                return
        if self._params_changed:
            try:
                self.kernel.reset()
                self._params_changed = False
            except Exception as exc:
                self._fail(f"inconsistent parameters: {exc}")
        self._refresh()
        self._mode = "stepping"

    @_never_raises("fmi2Terminate")
    def terminate(self) -> None:
        if self._mode == "terminated":
            self._fail("fmi2Terminate called twice: the instance is terminated already "
                       "(fmi2Reset or fmi2FreeInstance follow fmi2Terminate)")
            return
        self._mode = "terminated"

    def _do_step_checked(self, current_time: float, step_size: float) -> bool:
        """fmi2DoStep with every check (``do_step`` comes here unless all is well)."""
        if self._error is not None:
            self.log(
                f"{self.instance_name}: refusing doStep at t={current_time!r}: {self._error}",
                Fmi2Status.error,
            )
            return False
        if self._mode == "terminated":
            self._fail(f"fmi2DoStep at t={current_time!r} after fmi2Terminate")
            return False
        if not self._initialized:
            self._fail(f"fmi2DoStep at t={current_time!r} before initialization")
            return False
        t = float(current_time)
        if not abs(t - self._time) <= TIME_TOLERANCE * max(1.0, abs(self._time)):
            way = "forward" if t > self._time else "back"
            self._fail(f"fmi2DoStep at currentCommunicationPoint={current_time!r} s: the "
                       f"previous step ended at t={self._time!r} s (a jump {way} in time; a "
                       f"step starts where the last one ended, or at a state restored by "
                       f"fmi2SetFMUstate)")
            return False
        h = float(step_size)
        if not (0.0 <= h <= self.kernel_class.max_step):
            self.log(
                f"{self.instance_name}: communication step {h!r} s outside "
                f"[0, {self.kernel_class.max_step!r}] s (declared maximum): step discarded",
                Fmi2Status.error,
            )
            return False
        try:
            self.kernel.advance(float(current_time), h)
            self._time = float(current_time) + h
            self.kernel.compute_outputs(self._time)
        except Exception as exc:
            self._fail(f"step at t={current_time!r} failed: {type(exc).__name__}: {exc}")
            return False
        return self._check_outputs()

    # --- state --------------------------------------------------------------------------
    @_never_raises("fmi2GetFMUstate", lambda self: {"invalid": "fmi2GetFMUstate failed"})
    def _get_fmu_state(self) -> dict[str, Any]:
        return {
            "format": STATE_FORMAT,
            "guid": self.guid,
            "kernel": self.kernel.get_state(),
            "p": dict(self.kernel.p),
            "y": dict(self.kernel.y),
            "time": self._time,
            "mode": self._mode,
            "error": self._error,
        }

    def _state_problem(self, state: Any) -> str | None:
        """Why ``state`` cannot be restored into this instance, or None."""
        if not isinstance(state, dict):
            return f"not a state of this FMU (a {type(state).__name__})"
        if "invalid" in state:
            return str(state["invalid"])
        if state.get("format") != STATE_FORMAT:
            return (f"state format {state.get('format')!r}, this FMU reads format "
                    f"{STATE_FORMAT}")
        if state.get("guid") != self.guid:
            return (f"a state of another FMU (GUID {state.get('guid')!r}); this FMU is "
                    f"{self.modelName} (GUID {self.guid})")
        problem = shape_problem(self._get_fmu_state(), state)
        if problem:
            return f"a state of another shape: {problem}"
        for q in self.kernel_class.parameters:
            problem = q.problem(state["p"][q.name])
            if problem:
                return f"state holds {problem}"
        if state["mode"] not in ("instantiated", "initialization", "stepping", "terminated"):
            return f"state holds an unknown mode {state['mode']!r}"
        if not (isinstance(state["time"], (int, float)) and math.isfinite(state["time"])):
            return f"state holds time {state['time']!r}"
        if not (state["error"] is None or isinstance(state["error"], str)):
            return f"state holds error {state['error']!r}"
        return None

    def _restore(self, state: dict[str, Any]) -> None:
        self.kernel.p.update(state["p"])
        self.kernel.set_state(state["kernel"])
        self.kernel.y.update(state["y"])
        self._time = float(state["time"])
        self._mode = state["mode"]
        self._error = state["error"]

    @_never_raises("fmi2SetFMUstate")
    def _set_fmu_state(self, state: Any) -> None:
        problem = self._state_problem(state)
        if problem:
            self._fail(f"fmi2SetFMUstate refused, the instance keeps its state: {problem}")
            return
        saved = self._get_fmu_state()
        try:
            self._restore(state)
            self.kernel.compute_outputs(self._time)
        except Exception as exc:  # noqa: BLE001 - a state the kernel cannot use
            self._restore(saved)
            self._fail(f"fmi2SetFMUstate refused, the instance keeps its state: the kernel "
                       f"cannot use it ({type(exc).__name__}: {exc})")

    # pythonfmu calls these two on the class, not on an instance: nothing to log to, so a
    # blob that is not a state becomes a state that fmi2SetFMUstate refuses with the reason.
    @staticmethod
    def _fmu_state_to_bytes(state: Any) -> bytes:
        try:
            return json.dumps(state).encode("utf-8")
        except Exception as exc:  # noqa: BLE001 - escaping would be fmi2Fatal
            return json.dumps({"invalid": f"fmi2SerializeFMUstate of an object that is not "
                                          f"a state ({type(exc).__name__}: {exc})"}).encode()

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> Any:
        try:
            return json.loads(bytes(state).decode("utf-8"))
        except Exception as exc:  # noqa: BLE001 - escaping would be fmi2Fatal
            return {"invalid": f"fmi2DeSerializeFMUstate: {len(state)} bytes that are not a "
                               f"serialized state ({type(exc).__name__}: {exc})"}
