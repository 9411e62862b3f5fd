"""The thin pythonfmu adapter every component FMU is made of.

``KernelSlave`` turns a kernel's declarations into FMI variables and maps the FMI calls onto
the kernel. Under pythonfmu 0.7.0 an exception in any callback becomes fmi2Fatal, so nothing
here raises: a bad parameter, a non-finite input or an unknown variable is logged at error
status (naming the variable and the value) and the next ``do_step`` returns False, which the
FMU reports as fmi2Discard. Direct-feedthrough outputs are recomputed as soon as an input is
set, so a master reading them in dependency order sees no artificial delay.
"""

from __future__ import annotations

import ctypes
import math
import sys
import uuid
from typing import Any, ClassVar

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real

from .kernel import Kernel

_GUID_NAMESPACE = uuid.UUID("0b4c1f8e-5a3d-5c2e-9d47-6f1e2a7c9b30")  # this project's GUIDs

# pythonfmu 0.7.0's fmi2Instantiate releases a borrowed reference to the FMU script's module
# globals (findClass, PySlaveInstance.cpp:116). Measured: the second instantiation of an FMU
# whose script defines no function segfaulted. The linux64 library is patched by the build
# (cosim/pythonfmu_patch.py); the win64 one is not, so there every instantiation gives one
# reference back here (docs/pythonfmu_defects.md).
_GLOBALS_ANCHOR: list[dict[str, Any]] = []
_UNPATCHED_RELEASE = sys.platform == "win32"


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


_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}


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
        self._initialized = False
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
        self._refresh()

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

        def setter(value: Any, q: Any = q) -> None:
            self._set_parameter(q, value)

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

        def setter(value: float) -> None:
            v = float(value)
            if math.isfinite(v):
                u[name] = v
            else:
                self._fail(f"input {name!r} = {v!r} is not finite")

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
    def _fail(self, message: str) -> None:
        """Log at error status and refuse every following step."""
        self._error = message
        self.log(f"{self.instance_name}: {message}", Fmi2Status.error)

    def _set_parameter(self, q: Any, value: Any) -> None:
        problem = q.problem(value)
        if problem:
            self._fail(problem)
            return
        if self._initialized:
            self._fail(f"parameter {q.name!r} is fixed after initialization (got {value!r})")
            return
        self.kernel.p[q.name] = float(value)
        self._params_changed = True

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

    # --- FMI callbacks ------------------------------------------------------------------
    def set_real(self, vrs: list[int], values: list[float]) -> None:
        self._set(vrs, values, "Real")

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._set(vrs, values, "Integer")

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._set(vrs, values, "Boolean")

    def _set(self, vrs: list[int], values: list[Any], kind: str) -> None:
        cls = _TYPES[kind]
        for vr, value in zip(vrs, values):
            var = self.vars.get(vr)
            if not isinstance(var, cls) or var.setter is None:
                self._fail(f"unknown {kind} variable: value reference {vr} (value {value!r})")
                continue
            try:
                var.setter(value)
            except Exception as exc:
                self._fail(f"cannot set {self._names[vr]!r} = {value!r}: {exc}")
        self._refresh()

    def get_real(self, vrs: list[int]) -> list[float]:
        out = []
        for vr in vrs:
            var = self.vars.get(vr)
            if isinstance(var, Real):
                out.append(float(var.getter()))
            else:
                self._fail(f"unknown Real variable: value reference {vr}")
                out.append(math.nan)
        return out

    def setup_experiment(self, start_time: float, stop_time: Any, tolerance: Any) -> None:
        self._time = float(start_time)

    def exit_initialization_mode(self) -> None:
        if self._params_changed:
            try:
                self.kernel.reset()
                self._params_changed = False
            except Exception as exc:
                self._fail(f"inconsistent parameters: {exc}")
        self._refresh()
        self._initialized = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._error is not None:
            self.log(
                f"{self.instance_name}: refusing doStep at t={current_time!r}: {self._error}",
                Fmi2Status.error,
            )
            return False
        if not self._initialized:
            self._fail(f"doStep at t={current_time!r} before initialization")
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
    def _get_fmu_state(self) -> dict[str, Any]:
        return {
            "kernel": self.kernel.get_state(),
            "p": dict(self.kernel.p),
            "y": dict(self.kernel.y),
            "time": self._time,
            "initialized": self._initialized,
            "error": self._error,
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        try:
            self.kernel.p.update(state["p"])
            self.kernel.set_state(state["kernel"])
            self.kernel.y.update(state["y"])
            self._time = state["time"]
            self._initialized = state["initialized"]
            self._error = state["error"]
        except Exception as exc:
            self._fail(f"cannot restore FMU state: {type(exc).__name__}: {exc}")
