"""The execution: owns the FMU instances and the clock (as libcosim's ``execution``).

Each ``Slave`` wraps one fmpy ``FMU2Slave`` and calls the FMI 2.0 functions by their standard
names on preallocated ctypes buffers. Every status above fmi2Warning becomes an ``FMUCallError``
naming the instance, the function, the time and what the FMU logged. After fmi2Error an
instance only gets fmi2FreeInstance; after fmi2Fatal it gets no call at all (FMI 2.0, 2.1.3).
"""

from __future__ import annotations

import atexit
import ctypes
import itertools
import os
import weakref
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from fmpy import extract
from fmpy import fmi2 as f2
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from .. import tempdirs
from ..errors import FMUCallError, Terminated, TopologyError
from .system import Instance, ValidatedSystem, python_fmu

# The hot-path calls the coupling algorithms make straight to C (``Slave.c_function``).
HOT_CALLS = ("fmi2DoStep", "fmi2GetReal", "fmi2SetReal", "fmi2GetInteger", "fmi2SetInteger",
             "fmi2GetBoolean", "fmi2SetBoolean")


def log_line(instance: bytes | None, message: bytes | None) -> str:
    """One FMU log message as one line naming the instance: ``"inst: text"`` (the text
    already formatted with its printf arguments by fmpy's native logger proxy; its lines
    joined by " / "; the name not repeated where the text starts with it)."""
    name = (instance or b"").decode("utf-8", "replace")
    text = " / ".join(line.strip() for line in (message or b"").decode("utf-8", "replace")
                      .splitlines() if line.strip())
    return text if not name or text.startswith(name) else f"{name}: {text}"


_SINKS: dict[int, list[tuple[int, str]]] = {}  # componentEnvironment -> the instance's log
_KEYS = itertools.count(1)


def _logger(env: Any, instance: bytes, status: int, category: bytes, message: bytes) -> None:
    sink = _SINKS.get(env or 0)
    if sink is None:  # an instance of fmpy's own (its defaults): printed as fmpy does
        f2.printLogMessage(env, instance, status, category, message)
    else:
        sink.append((status, log_line(instance, message)))


_LOGGER = f2.fmi2CallbackLoggerTYPE(_logger)  # lives as long as the process


def capturing_callbacks(sink: list[tuple[int, str]]) -> Any:
    """fmi2CallbackFunctions whose logger appends ``(status, log_line(...))`` to ``sink``.

    An FMU calls the logger with printf arguments, which ctypes cannot receive; fmpy's
    native proxy (``fmpy.logging.addLoggerProxy``) formats them and calls one Python logger
    for the whole process, so every instance's callbacks carry their own
    ``componentEnvironment`` to find their sink. The caller keeps the returned structure
    alive as long as the instance lives.
    """
    from fmpy.logging import addLoggerProxy

    cb = f2.fmi2CallbackFunctions()
    cb.logger = _LOGGER
    addLoggerProxy(ctypes.byref(cb))  # (re)points the proxy at _LOGGER, cb.logger at it
    key = next(_KEYS)
    _SINKS[key] = sink
    weakref.finalize(cb, _SINKS.pop, key, None)
    cb.componentEnvironment = key
    cb.allocateMemory = f2.defaultCallbacks.allocateMemory
    cb.freeMemory = f2.defaultCallbacks.freeMemory
    return cb


@dataclass
class Slave:
    """One FMU instance and its FMI 2.0 calls (Co-Simulation; ``cosim.model_exchange.MESlave``
    runs a Model Exchange FMU behind the same calls)."""

    interface: ClassVar[str] = "coSimulation"  # the model description's interface element
    fmu_class: ClassVar[Any] = FMU2Slave

    name: str
    path: Path
    unzip_dir: str
    description: Any
    fmu: FMU2Slave = None
    log: list[tuple[int, str]] = field(default_factory=list)
    do_steps: int = 0  # fmi2DoStep calls made (the cost of a run)
    nominal_step: float = 0.0  # > 0: the FMU cannot vary its step; it always gets this one
    failed: bool = False  # after fmi2Error: only fmi2FreeInstance
    fatal: bool = False  # after fmi2Fatal: no call at all
    _callbacks: Any = None

    def instantiate(self, logging_on: bool = True) -> None:
        md = self.description
        self.fmu = self.fmu_class(guid=md.guid, unzipDirectory=self.unzip_dir,
                                  modelIdentifier=getattr(md, self.interface).modelIdentifier,
                                  instanceName=self.name)

        cb = self._callbacks = capturing_callbacks(self.log)  # kept alive with the slave
        try:
            self.fmu.instantiate(callbacks=cb, loggingOn=logging_on)
        except Exception:  # fmpy raises a bare Exception when fmi2Instantiate returns NULL
            self.fmu = None
            self.check("fmi2Instantiate", 3, 0.0)
        functions = self._functions = self.fmu._functions
        self._c = self.fmu.component
        self._doStep = functions.get("fmi2DoStep")  # Co-Simulation only
        self._setReal = functions["fmi2SetReal"]
        self._getReal = functions["fmi2GetReal"]
        self.handle = ctypes.c_void_p(self._c)
        # the same functions for the compiled hot path: no argument conversion (every
        # argument is passed as a ctypes object of its C type); a pythonfmu FMU's library is
        # called with the GIL held, since its C++ layer takes the GIL at once anyway (a C
        # FMU's is released during the call, as fmpy does: it may use threads of its own)
        # on fmpy's handle of the library (no second dlopen)
        loader = ctypes.PyDLL if python_fmu(self.description) else ctypes.CDLL
        library = loader(self.fmu.dll._name, handle=self.fmu.dll._handle)
        self._lean: dict[str, Any] = {}
        for name in HOT_CALLS:
            if name in functions:
                fn = library[name]
                fn.restype = f2.fmi2Status
                self._lean[name] = fn

    def reset(self, time: float) -> None:
        """fmi2Reset: back to the state after instantiation, log and counters cleared."""
        self.call("reset", time)
        self.failed = False
        self.log.clear()
        self.do_steps = 0

    def free(self) -> None:
        """fmi2FreeInstance unless freed already or after fmi2Fatal (the library stays
        loaded, see ``unzipped``)."""
        if self.fmu is not None and not self.fatal and self.fmu.component:
            self.fmu.fmi2FreeInstance(self.fmu.component)
            self.fmu.component = None
        self.fmu = None
        self.fatal = self.failed = False

    def check(self, function: str, status: int, time: float) -> None:
        """Raise FMUCallError for a status above fmi2Warning; ``Terminated`` when the FMU
        refused a step because it ended the simulation (``ended``)."""
        if status > 1:
            if status == 2 and function == "fmi2DoStep":
                end = self.ended(time)
                if end is not None:
                    raise Terminated(self.name, end, "fmi2DoStep returned fmi2Discard and "
                                     "fmi2GetBooleanStatus(fmi2Terminated) is true")
            self.failed = self.failed or status >= 3
            self.fatal = self.fatal or status >= 4
            messages = [m for s, m in self.log if s >= 2] or [m for _, m in self.log[-3:]]
            raise FMUCallError(self.name, function, time, status, messages)

    def ended(self, time: float) -> float | None:
        """After fmi2DoStep(``time``, ...) returned fmi2Discard: None unless the FMU says it
        ended the simulation (fmi2GetBooleanStatus(fmi2Terminated), FMI 2.0 section
        4.2.3), else the time it stands at: fmi2GetRealStatus(fmi2LastSuccessfulTime), or
        ``time`` if it cannot tell. A Discard that came with a message at error status is
        a refused step, not an end: pythonfmu reports fmi2Terminated after every refused
        step, and the project's FMUs refuse a step by logging why at error status."""
        if any(status >= 3 for status, _ in self.log):
            return None
        functions = self.fmu._functions
        flag, last = f2.fmi2Boolean(f2.fmi2False), f2.fmi2Real(time)
        if functions["fmi2GetBooleanStatus"](self._c, f2.fmi2Terminated,
                                             ctypes.byref(flag)) > 1 or not flag.value:
            return None
        if functions["fmi2GetRealStatus"](self._c, f2.fmi2LastSuccessfulTime,
                                          ctypes.byref(last)) > 1:
            return time
        return float(last.value)

    def call(self, function: str, time: float, *args: Any) -> int:
        """Call an fmpy wrapper (initialization and teardown), mapping errors."""
        try:
            status = getattr(self.fmu, function)(*args)
        except FMICallException as exc:  # (fmpy defines it in fmpy.fmi1 only)
            status = exc.status
        status = 0 if status is None else status
        self.check(function, status, time)
        return status

    # --- the hot-path calls, on preallocated buffers -------------------------------------
    def fmi2SetReal(self, vr: Any, nvr: int, value: Any, time: float) -> None:
        self.check("fmi2SetReal", self._setReal(self._c, vr, nvr, value), time)

    def fmi2GetReal(self, vr: Any, nvr: int, value: Any, time: float) -> None:
        self.check("fmi2GetReal", self._getReal(self._c, vr, nvr, value), time)

    def fmi2SetInteger(self, vr: Any, nvr: int, value: Any, time: float) -> None:
        self.check("fmi2SetInteger", self._functions["fmi2SetInteger"](self._c, vr, nvr, value),
                   time)

    def fmi2GetInteger(self, vr: Any, nvr: int, value: Any, time: float) -> None:
        self.check("fmi2GetInteger", self._functions["fmi2GetInteger"](self._c, vr, nvr, value),
                   time)

    def fmi2SetBoolean(self, vr: Any, nvr: int, value: Any, time: float) -> None:
        self.check("fmi2SetBoolean", self._functions["fmi2SetBoolean"](self._c, vr, nvr, value),
                   time)

    def fmi2GetBoolean(self, vr: Any, nvr: int, value: Any, time: float) -> None:
        self.check("fmi2GetBoolean", self._functions["fmi2GetBoolean"](self._c, vr, nvr, value),
                   time)

    def accessor(self, kind: str, type_: str) -> Any:
        """The bound hot-path call ``fmi2{Get,Set}{Real,Integer,Boolean}``."""
        return getattr(self, f"fmi2{kind}{type_}")

    def c_function(self, name: str) -> Any:
        """The C function of the hot-path call ``name`` (one of ``HOT_CALLS``) for a caller
        that passes ctypes objects of the standard's C types and checks the status itself;
        None when this instance's method must be called instead (a subclass or a replaced
        method that does more than the C call: ``MESlave``, a test's spy)."""
        if getattr(type(self), name) is not _PLAIN_CALLS.get(name):
            return None
        return self._lean.get(name)

    def fmi2DoStep(self, time: float, step: float) -> None:
        if self.nominal_step:
            step = self.nominal_step
        self.do_steps += 1
        self.check("fmi2DoStep", self._doStep(self._c, time, step, 1), time)

    # --- FMU state, for coupling algorithms that re-take a step -------------------------
    def fmi2GetFMUstate(self, state: Any, time: float) -> None:
        """Save the FMU's state into ``state`` (an ``fmi2FMUstate``; NULL allocates)."""
        self.check("fmi2GetFMUstate",
                   self.fmu._functions["fmi2GetFMUstate"](self._c, ctypes.byref(state)), time)

    def fmi2SetFMUstate(self, state: Any, time: float) -> None:
        self.check("fmi2SetFMUstate", self.fmu._functions["fmi2SetFMUstate"](self._c, state),
                   time)

    def fmi2FreeFMUstate(self, state: Any, time: float) -> None:
        self.check("fmi2FreeFMUstate",
                   self.fmu._functions["fmi2FreeFMUstate"](self._c, ctypes.byref(state)), time)

    def set_parameters(self, values: dict[str, Any], time: float) -> None:
        """Set start values of parameters (Real, Integer, Enumeration, Boolean or String)
        by name; the values were checked against their types before (``check_parameter``)."""
        by_name = {v.name: v for v in self.description.modelVariables}
        for name, value in values.items():
            v = by_name[name]
            vr = (f2.fmi2ValueReference * 1)(v.valueReference)
            kind = "Integer" if v.type == "Enumeration" else v.type
            if kind == "String":
                buffer: Any = (f2.fmi2String * 1)(str(value).encode("utf-8"))
            else:
                ctype = {"Real": f2.fmi2Real, "Integer": f2.fmi2Integer,
                         "Boolean": f2.fmi2Boolean}[kind]
                buffer = (ctype * 1)(float(value) if kind == "Real" else int(value))
            status = self._functions[f"fmi2Set{kind}"](self._c, vr, 1, buffer)
            self.check(f"fmi2Set{kind}({name})", status, time)


_PLAIN_CALLS = {name: getattr(Slave, name) for name in HOT_CALLS}

_UNZIPPED: dict[tuple[str, float, int], str] = {}
_ROOT: dict[int, Path] = {}  # process id -> its extraction folder (a forked child: its own)


def unzipped(path: Path) -> str:
    """Extract an FMU once per process and keep it.

    Every later run of the same file reuses the extraction and the loaded shared library
    (instances are freed with fmi2FreeInstance only, the library is never unloaded): no
    repeated unzip and dlopen per run, and no reliance on a pythonfmu binary surviving an
    unload and reload in one process, which a process-wide Python interpreter makes fragile.
    The extractions live in one private folder per process (``cosim.tempdirs``, use
    ``fmus``), removed at exit; the first extraction also sweeps stale folders of killed
    processes.
    """
    st = path.stat()
    key = (str(path), st.st_mtime, st.st_size)
    if key not in _UNZIPPED:
        target = extraction_root() / f"{path.stem}_{len(_UNZIPPED)}"
        _UNZIPPED[key] = extract(str(path), unzipdir=str(target))
    return _UNZIPPED[key]


def extraction_root() -> Path:
    """This process's private folder of FMU extractions (``cosim.tempdirs``), made at its
    first use (stale ones swept then); a forked child makes its own, and a supervisor that
    kills a worker removes the worker's folder."""
    root = _ROOT.get(os.getpid())
    if root is None:
        tempdirs.sweep()
        root = _ROOT[os.getpid()] = tempdirs.private_dir("fmus")
    return root


def remove_extractions() -> None:
    """Delete the FMU extractions this process made (at exit; the libraries stay mapped).

    A forked child keeps its parent's cached extractions and removes only its own folder
    (call this before ``os._exit``, which skips the ``atexit`` handlers).
    """
    root = _ROOT.pop(os.getpid(), None)
    if root is not None:
        for key in [k for k, d in _UNZIPPED.items() if Path(d).is_relative_to(root)]:
            del _UNZIPPED[key]
        tempdirs.remove(root)


atexit.register(remove_extractions)


SlaveFactory = Callable[[Instance, Path, str, Any], Slave]  # (instance, FMU, unzipped, md)


def cs_slave(inst: Instance, path: Path, unzip_dir: str, description: Any) -> Slave:
    """A Co-Simulation instance."""
    return Slave(inst.name, path, unzip_dir, description)


class Execution:
    """All instances of a validated system: instantiate, initialize, step, terminate, free.

    ``slaves`` makes the instance of each interface (``"cs"``, ``"me"``); the default runs
    Co-Simulation only, ``cosim.model_exchange.SLAVES`` adds Model Exchange (the master
    passes it: this module does not import the one that builds on it)."""

    def __init__(self, vs: ValidatedSystem, logging_on: bool = True,
                 slaves: Mapping[str, SlaveFactory] | None = None) -> None:
        self.vs = vs
        self.logging_on = logging_on
        self.slaves: dict[str, Slave] = {}
        factories = slaves or {"cs": cs_slave}
        for inst in vs.system.instances:
            path = inst.fmu_path(vs.system.fmu_dir).resolve()
            interface = vs.interfaces.get(inst.name, "cs")
            if interface not in factories:
                raise TopologyError(f"instance {inst.name!r} runs as {interface!r}: give "
                                    f"Execution(..., slaves=cosim.model_exchange.SLAVES)")
            self.slaves[inst.name] = factories[interface](
                inst, path, unzipped(path), vs.descriptions[inst.name])

    def instantiate(self) -> None:
        for s in self.slaves.values():
            s.instantiate(self.logging_on)

    def reset(self, time: float) -> None:
        """Make every instance as freshly instantiated for another run: fmi2Reset after an
        OK, Discard or Error run; after Fatal (or a failed instantiation) the instance is
        freed and instantiated anew."""
        for s in self.slaves.values():
            if s.fmu is None or s.fatal:
                s.free()
                s.instantiate(self.logging_on)
            else:
                s.reset(time)

    def setup_and_enter_initialization(
            self, start_time: float, stop_time: float,
            parameters: dict[str, dict[str, Any]] | None = None) -> None:
        """setupExperiment, enterInitializationMode and the parameters of every instance
        (``parameters``: per instance, the values to set instead of the system's)."""
        for inst in self.vs.system.instances:
            s = self.slaves[inst.name]
            s.call("setupExperiment", start_time, None, start_time, stop_time)
            s.call("enterInitializationMode", start_time)
            values = inst.parameters if parameters is None else parameters[inst.name]
            s.set_parameters(values, start_time)

    def exit_initialization(self, start_time: float) -> None:
        for s in self.slaves.values():
            s.call("exitInitializationMode", start_time)

    def terminate(self, time: float) -> None:
        """fmi2Terminate every live instance not in error; errors here are not raised."""
        for s in self.slaves.values():
            if s.fmu is None or s.fatal or s.failed or not s.fmu.component:
                continue
            try:
                s.call("terminate", time)
            except Exception:  # noqa: BLE001 - teardown must reach every instance
                pass

    def free(self) -> None:
        """fmi2FreeInstance every live instance (the libraries stay loaded)."""
        for s in self.slaves.values():
            s.free()

    def terminate_and_free(self, time: float) -> None:
        """Terminate and free every live instance; errors here are logged, not raised."""
        self.terminate(time)
        self.free()

    def buffers(self, n: int, type_: str = "Real") -> tuple[Any, Any]:
        """A (value reference, value) ctypes buffer pair of length n for FMI type ``type_``."""
        ctype = {"Real": f2.fmi2Real, "Integer": f2.fmi2Integer, "Boolean": f2.fmi2Boolean}
        return (f2.fmi2ValueReference * n)(), (ctype[type_] * n)()
