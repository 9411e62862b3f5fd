"""The FMU under check: what it declares (read in the parent) and its instances (children).

``read_fmu`` reads the model description (fmpy, without schema validation: that is the
``fmi.validate`` check), this project's vendor annotation and the capability flags, and
extracts the archive once; the parent never loads the binary. ``CSInstance`` is one
Co-Simulation instance and ``MEInstance`` one Model Exchange instance, driven through
fmpy with every status and every log message kept: a refusal is a status to judge, not an
exception. Instances are freed with ``fmi2FreeInstance`` only, so a library is never
unloaded and loaded again in one process (which a pythonfmu binary does not survive).
"""

from __future__ import annotations

import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

import fmpy
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2Real

from .. import tempdirs
from ..engine.execution import capturing_callbacks
from ..engine.units import unit_name
from ..errors import OptionError
from .declarations import Declaration, read_declaration
from .results import Failed

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")

# Typical magnitude of a Real input by unit (generic operating points); 0.1 otherwise.
SCALE = {"m": 1e-3, "rad": 1e-2, "m/s": 1e-2, "rad/s": 1e-1, "N": 0.1, "N.m": 0.1, "A": 0.1,
         "V": 1.0}
PATTERN = (0.7, -0.4, 1.1, -0.9, 0.3, -1.3, 0.55, -0.25)


def status_name(status: int) -> str:
    return f"fmi2{STATUS[status]}" if 0 <= status < len(STATUS) else f"status {status}"


@dataclass
class FmuInfo:
    """What an FMU declares, read without loading it."""

    path: Path
    md: Any  # fmpy ModelDescription
    declaration: Declaration
    unzip_dir: str = ""
    not_loadable: str | None = None  # why no instance can be made here
    variables: dict[str, Any] = field(default_factory=dict)
    start_values: dict[str, Any] = field(default_factory=dict)  # set before every check

    def __post_init__(self) -> None:
        self.variables = {v.name: v for v in self.md.modelVariables}

    # --- identity and interface -------------------------------------------------------------
    @property
    def model(self) -> str:
        return str(self.md.modelName)

    @property
    def own(self) -> bool:
        """Built by this project (``cosim build``): held to its own stricter floor."""
        return str(self.md.generationTool or "").startswith("frictioncosim build")

    @property
    def cs(self) -> bool:
        return self.md.coSimulation is not None

    @property
    def element(self) -> Any:
        """The interface element checked: Co-Simulation where offered, else ME."""
        return self.md.coSimulation if self.cs else self.md.modelExchange

    @property
    def interface(self) -> str:
        return "Co-Simulation" if self.cs else "Model Exchange"

    @property
    def can_state(self) -> bool:
        return bool(self.element.canGetAndSetFMUstate)

    @property
    def can_serialize(self) -> bool:
        return bool(self.element.canSerializeFMUstate)

    @property
    def can_vary_step(self) -> bool:
        return bool(self.cs and self.md.coSimulation.canHandleVariableCommunicationStepSize)

    @property
    def once_per_process(self) -> bool:
        return bool(self.element.canBeInstantiatedOnlyOncePerProcess)

    # --- variables ---------------------------------------------------------------------------
    def of(self, causality: str, types: tuple[str, ...] = ("Real", "Integer", "Boolean",
                                                           "Enumeration")) -> list[Any]:
        return [v for v in self.md.modelVariables if v.causality == causality
                and v.type in types]

    @property
    def inputs(self) -> list[Any]:
        return self.of("input")

    @property
    def outputs(self) -> list[Any]:
        return self.of("output")

    @property
    def parameters(self) -> list[Any]:
        return self.of("parameter")

    def unit(self, name: str) -> str:
        return unit_name(self.variables[name]) or ""

    def scale(self, name: str) -> float:
        """A typical magnitude of a Real input (by its unit)."""
        return SCALE.get(self.unit(name), 0.1)

    def declared_dependencies(self) -> dict[str, list[str] | None]:
        """Output -> the inputs it declares to depend on directly (None: no ``dependencies``
        attribute, or not in ModelStructure: it depends on every input)."""
        listed = {u.variable.name: u.dependencies for u in self.md.outputs}
        inputs = {v.name for v in self.inputs}
        out: dict[str, list[str] | None] = {}
        for v in self.outputs:
            deps = listed.get(v.name)
            out[v.name] = None if deps is None else sorted(d.name for d in deps
                                                           if d.name in inputs)
        return out

    @property
    def default_step(self) -> float:
        """DefaultExperiment stepSize (1 ms if none), within the declared maximum."""
        de = self.md.defaultExperiment
        h = float(de.stepSize) if de is not None and de.stepSize is not None else 1e-3
        return min(h, self.max_step) if self.max_step is not None else h

    @property
    def default_stop(self) -> float:
        de = self.md.defaultExperiment
        return float(de.stopTime) if de is not None and de.stopTime is not None else 1.0

    @property
    def max_step(self) -> float | None:
        return self.declaration.max_step

    def bounds(self, v: Any) -> tuple[float, float]:
        """Declared min/max of a variable (its own, else its declared type's)."""
        out = []
        for attr, default in (("min", -math.inf), ("max", math.inf)):
            text = getattr(v, attr, None)
            if text is None and v.declaredType is not None:
                text = getattr(v.declaredType, attr, None)
            out.append(float(text) if text is not None else default)
        return out[0], out[1]

    def set_start_values(self, values: dict[str, Any]) -> None:
        """Start values (by name) for every instance, checked as ``cosim run`` checks them
        (a parameter or input, of its type, finite, within min/max): else OptionError."""
        from ..engine.system import check_parameter
        from ..errors import TopologyError

        for name, value in values.items():
            try:
                check_parameter(self.model, self.variables, name, value)
            except TopologyError as exc:
                raise OptionError(f"--start-values: {exc}") from None
        self.start_values = dict(values)

    def start(self, v: Any) -> Any:
        """A variable's start value as its type: the one given (``start_values``), else its
        declared one, else the legal value nearest 0 (False, the first Enumeration item)."""
        text = self.start_values.get(v.name, v.start)
        if v.type == "Boolean":
            return str(text).lower() in ("true", "1") if text is not None else False
        if v.type == "String":
            return "" if text is None else str(text)
        if text is None:
            return self.legal(v, 0.0)
        return int(float(text)) if v.type in ("Integer", "Enumeration") else float(text)

    def items(self, v: Any) -> list[int]:
        """The values of an Enumeration variable's items (within its min/max)."""
        lo, hi = self.bounds(v)
        items = v.declaredType.items if v.declaredType is not None else []
        return [int(i.value) for i in items if lo <= int(i.value) <= hi]

    def legal(self, v: Any, x: float) -> Any:
        """``x`` made a legal value of ``v``: within min/max, a whole number for an Integer,
        the nearest item for an Enumeration (FMI 2.0 2.2.3, 2.2.7)."""
        lo, hi = self.bounds(v)
        x = min(max(x, lo), hi)
        if v.type == "Enumeration":
            values = self.items(v)
            return min(values, key=lambda i: (abs(i - x), i)) if values else int(x)
        if v.type == "Integer":
            n = round(x)
            if math.isfinite(lo):
                n = max(n, math.ceil(lo))
            if math.isfinite(hi):
                n = min(n, math.floor(hi))
            return int(n)
        return x


def read_fmu(path: str | Path) -> FmuInfo:
    """Read an FMU's model description and annotation; a file that is not a readable FMI 2.0
    FMU is an OptionError naming it (the CLI's exit 2)."""
    path = Path(path)
    if not path.is_file():
        raise OptionError(f"no such FMU file: {path}")
    if not zipfile.is_zipfile(path):
        raise OptionError(f"{path}: not an FMU (an FMU is a zip archive)")
    try:
        with zipfile.ZipFile(path) as z:
            xml = z.read("modelDescription.xml")
            names = set(z.namelist())
    except KeyError:
        raise OptionError(f"{path}: no modelDescription.xml in the archive: not an FMU") \
            from None
    except (zipfile.BadZipFile, OSError) as exc:
        raise OptionError(f"{path}: a corrupt FMU archive ({exc})") from None
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise OptionError(f"{path}: modelDescription.xml is not well-formed XML ({exc})") \
            from None
    version = root.get("fmiVersion")
    if version != "2.0":
        raise OptionError(f"{path}: fmiVersion {version!r}; cosim check checks FMI 2.0 FMUs")
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:  # noqa: BLE001 - fmpy's reasons vary; one line names the file
        raise OptionError(f"{path}: the model description cannot be read: {exc}") from None
    if md.coSimulation is None and md.modelExchange is None:
        raise OptionError(f"{path}: declares neither Co-Simulation nor Model Exchange")
    info = FmuInfo(path, md, read_declaration(root, f"{path.name}/modelDescription.xml"))
    binary = f"binaries/{fmpy.platform}/{info.element.modelIdentifier}" \
             f"{fmpy.sharedLibraryExtension}"
    if binary not in names:
        info.not_loadable = f"no binary for this platform ({binary} is not in the archive)"
    return info


def extract_into(info: FmuInfo, folder: Path) -> None:
    """Extract the archive into ``folder`` (the parent does it once for every child)."""
    info.unzip_dir = extract(str(info.path), unzipdir=str(folder))


def private_extraction() -> Path:
    return tempdirs.private_dir("check")


# --- instances ----------------------------------------------------------------------------
class _Base:
    """What both interfaces share: calls by fmpy wrapper with their status kept, typed
    get/set by name, the log."""

    fmu: Any

    def __init__(self, info: FmuInfo, name: str) -> None:
        self.info = info
        self.name = name
        self.logs: list[tuple[int, str]] = []
        self._cb = capturing_callbacks(self.logs)  # kept alive with the instance
        self.statuses: list[int] = []
        self.freed = False

    def _instantiate(self, fmu_class: Any, interface: Any) -> None:
        """fmpy's ``fmu_class`` on the extracted FMU for ``interface`` (its
        modelDescription's coSimulation or modelExchange), then fmi2Instantiate."""
        md = self.info.md
        self.fmu = fmu_class(guid=md.guid, unzipDirectory=self.info.unzip_dir,
                             modelIdentifier=interface.modelIdentifier, instanceName=self.name)
        try:
            self.fmu.instantiate(callbacks=self._cb, loggingOn=True)
        except Exception:  # noqa: BLE001 - fmpy raises a bare Exception for NULL
            raise Failed(f"fmi2Instantiate of {self.name!r} returned NULL",
                         [m for _, m in self.logs[-5:]]) from None

    def call(self, fn: Any, *args: Any) -> int:
        """Call an fmpy wrapper; its status (kept in ``statuses``)."""
        try:
            r = fn(*args)
            status = r if isinstance(r, int) and not isinstance(r, bool) else OK
        except FMICallException as exc:
            status = exc.status
        self.statuses.append(status)
        return status

    @property
    def fatal(self) -> bool:
        return FATAL in self.statuses or any(s >= FATAL for s, _ in self.logs)

    def errors(self) -> list[str]:
        """Messages logged at fmi2Error or worse."""
        return [m for s, m in self.logs if s >= ERROR]

    def set(self, name: str, value: Any) -> int:
        v = self.info.variables[name]
        vr = [v.valueReference]
        if v.type == "Real":
            return self.call(self.fmu.setReal, vr, [float(value)])
        if v.type in ("Integer", "Enumeration"):
            return self.call(self.fmu.setInteger, vr, [int(value)])
        if v.type == "Boolean":
            return self.call(self.fmu.setBoolean, vr, [bool(value)])
        return self.call(self.fmu.setString, vr, [str(value)])

    def set_all(self, values: dict[str, Any]) -> int:
        """Set each value; the worst status (stops after fmi2Error: no call may follow)."""
        worst = OK
        for name, value in values.items():
            worst = max(worst, self.set(name, value))
            if worst >= ERROR:
                break
        return worst

    def get(self, names: list[str]) -> list[Any]:
        """Values by name, each with its type's call; a refused get raises Failed."""
        out = []
        for name in names:
            v = self.info.variables[name]
            fn = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger,
                  "Enumeration": self.fmu.getInteger, "Boolean": self.fmu.getBoolean,
                  "String": self.fmu.getString}[v.type]
            try:
                out.append(fn([v.valueReference])[0])
            except FMICallException as exc:
                self.statuses.append(exc.status)
                raise Failed(f"fmi2Get{v.type}({name}) returned {status_name(exc.status)}",
                             self.errors()) from None
        return out

    def outputs(self) -> list[Any]:
        return self.get([v.name for v in self.info.outputs])

    def init(self, params: dict[str, Any] | None = None, start_time: float = 0.0) -> int:
        """setupExperiment, enterInitializationMode, the start values given to the check
        and then ``params``, exitInitializationMode (Model Exchange: then in event mode);
        the worst status (nothing more is called after fmi2Error)."""
        worst = self.call(self.fmu.setupExperiment, None, start_time)
        if worst < ERROR:
            worst = max(worst, self.call(self.fmu.enterInitializationMode))
        if worst < ERROR:
            worst = max(worst, self.set_all({**self.info.start_values, **(params or {})}))
        if worst < ERROR:
            worst = max(worst, self.call(self.fmu.exitInitializationMode))
        return worst

    def free(self) -> None:
        """fmi2FreeInstance (never after fmi2Fatal; the library stays loaded)."""
        if not self.freed and not self.fatal and self.fmu.component:
            self.fmu.fmi2FreeInstance(self.fmu.component)
        self.freed = True


class CSInstance(_Base):
    """One Co-Simulation instance."""

    def __init__(self, info: FmuInfo, name: str = "inst") -> None:
        super().__init__(info, name)
        self._instantiate(FMU2Slave, info.md.coSimulation)

    def step(self, t: float, h: float) -> int:
        return self.call(self.fmu.doStep, t, h)


class MEInstance(_Base):
    """One Model Exchange instance (initialization through the first event iteration)."""

    def __init__(self, info: FmuInfo, name: str = "inst") -> None:
        super().__init__(info, name)
        self._instantiate(FMU2Model, info.md.modelExchange)
        self.nx = int(info.md.numberOfContinuousStates or 0)

    def settle(self) -> int:
        """The event iteration, then continuous-time mode."""
        for _ in range(100):
            try:
                info = self.fmu.newDiscreteStates()
            except FMICallException as exc:
                self.statuses.append(exc.status)
                return int(exc.status)
            if not info[0]:  # newDiscreteStatesNeeded
                break
        return self.call(self.fmu.enterContinuousTimeMode)

    def states(self) -> list[float]:
        x = (fmi2Real * max(self.nx, 1))()
        if self.nx:
            self.fmu.getContinuousStates(x, self.nx)
        return list(x)[:self.nx]

    def set_states(self, values: list[float]) -> int:
        return self.call(self.fmu.setContinuousStates, (fmi2Real * len(values))(*values),
                         len(values))

    def derivatives(self) -> list[float]:
        dx = (fmi2Real * max(self.nx, 1))()
        if self.nx:
            self.fmu.getDerivatives(dx, self.nx)
        return list(dx)[:self.nx]


def new_instance(info: FmuInfo, name: str = "inst") -> CSInstance | MEInstance:
    return CSInstance(info, name) if info.cs else MEInstance(info, name)


def finite(values: list[Any]) -> bool:
    return all(math.isfinite(v) for v in values if isinstance(v, float))
