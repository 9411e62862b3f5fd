"""A co-simulation system as data: instances (FMU + parameters) and connections.

``System.validate()`` reads every model description and checks the whole topology before
anything is instantiated: each connection's ends exist (an end is matched against the
instance names, longest first, so names with dots such as ``inertia.J`` or ``x[2]`` work),
go from an output to an input, have compatible types (the same, or Integer -> Real) and
units of one dimension (converted where the scale differs), and no input has two sources;
each parameter exists, is a parameter, has a value of its type and lies in its declared
range. Every error names the instance, variable or connection at fault.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from pathlib import Path
from typing import Any

from fmpy import read_model_description
from fmpy.model_description import ModelDescription, ModelVariable

from .. import paths
from ..errors import TopologyError
from .units import check_connection

LOG = logging.getLogger("cosim")
EXCHANGED = ("Real", "Integer", "Boolean")  # variable types a connection carries
INTERFACES = {"cs": "coSimulation", "me": "modelExchange"}  # Instance.interface -> element
_WARNED: set[tuple[str, str]] = set()  # (FMU path, what) already reported in this process


METHODS = ("cvode", "BDF", "Radau")  # how a Model Exchange instance can be integrated


@dataclass(frozen=True)
class MESolver:
    """How the master integrates a Model Exchange instance (plain data, part of the topology).

    Parameters
    ----------
    method : ``"cvode"`` (SUNDIALS CVODE as shipped with fmpy: variable-order BDF, Newton
        iteration on a dense difference Jacobian, its own root finding), ``"BDF"`` or
        ``"Radau"`` (scipy.integrate's implicit methods; state events by bisection).
    rtol, atol : relative tolerance, and absolute tolerance of a state of nominal 1 (a state's
        absolute tolerance is ``atol`` times its nominal). ``rtol`` is also given to the FMU as
        fmi2SetupExperiment's tolerance.
    max_step : longest internal step [s] (an event indicator that changes sign twice within
        one internal step is not seen).
    event_tolerance : [s] how closely a state event is located: checked after the fact.
    max_steps, max_events : internal steps and events allowed in one communication step.
    """

    method: str = "cvode"
    rtol: float = 1e-10
    atol: float = 1e-12
    max_step: float = math.inf
    event_tolerance: float = 1e-10
    max_steps: int = 100_000
    max_events: int = 1_000

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise TopologyError(f"MESolver: unknown method {self.method!r}; choose from "
                                f"{METHODS}")
        for name in ("rtol", "atol", "event_tolerance"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise TopologyError(f"MESolver: {name} = {value!r} is not a positive number")
        if not (isinstance(self.max_step, (int, float)) and self.max_step > 0):
            raise TopologyError(f"MESolver: max_step = {self.max_step!r} s is not positive")
        for name in ("max_steps", "max_events"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise TopologyError(f"MESolver: {name} = {value!r} is not a whole number >= 1")


@dataclass(frozen=True)
class Instance:
    """One FMU instance: a name, an FMU (path, or model name looked up in ``fmus/``).

    ``parameters`` are start values by variable name, of parameters and of inputs no
    connection feeds (held at that value): Real (float), Integer (int; 1.5 is refused, not
    truncated), Boolean (bool, or 0/1) or String. ``step`` is the instance's
    own communication step [s] (multi-rate: e.g. a discrete controller at its sample time
    beside a plant at the master's finer step); None means the master's step. It must be a
    whole multiple of the master's step.

    ``interface`` is the FMU interface the master runs: ``"cs"`` (Co-Simulation), ``"me"``
    (Model Exchange, integrated by the master, ``cosim.model_exchange``) or None:
    Co-Simulation if the FMU offers it, else Model Exchange. ``solver`` (an
    ``cosim.model_exchange.MESolver``; None: its defaults) says how a Model Exchange
    instance is integrated.
    """

    name: str
    fmu: str
    parameters: dict[str, Any] = field(default_factory=dict)
    step: float | None = None
    interface: str | None = None
    solver: MESolver | None = None

    def fmu_path(self, fmu_dir: Path | None = None) -> Path:
        """The FMU file: ``fmu`` itself if it is a path, else ``<fmu_dir>/<fmu>.fmu``
        (default ``cosim.paths.fmu_dir()``)."""
        p = Path(self.fmu)
        if p.suffix == ".fmu":
            return p
        return Path(fmu_dir if fmu_dir is not None else paths.fmu_dir()) / f"{self.fmu}.fmu"


@dataclass(frozen=True)
class Connection:
    """``source`` output feeds ``target`` input, both as ``"instance.variable"``.

    A linear transformation with SSP's names: target = ``factor`` * source + ``offset``
    (after unit conversion; Real targets only). ``mapping`` (SSP's Boolean and Integer
    mapping transformations) maps source values to target values, e.g. ``((0, 1), (1, 0))``
    inverts a Boolean; a source value not in the mapping passes unchanged.
    """

    source: str
    target: str
    factor: float = 1.0
    offset: float = 0.0
    mapping: tuple[tuple[int, int], ...] = ()

    @property
    def transformed(self) -> bool:
        return self.factor != 1.0 or self.offset != 0.0 or bool(self.mapping)

    def __str__(self) -> str:
        return f"{self.source} -> {self.target}"


@dataclass(frozen=True)
class Transform:
    """What a connection does to a value on its way, the one definition every path uses.

    target = gain * source + bias for a Real target (unit conversion and the connection's
    factor and offset combined), or the value ``mapping`` for an Integer or Boolean target
    (a source value not in it passes unchanged); an Integer or Boolean target then gets the
    whole number. ``apply`` does it to a value (the plain interpreter, input extrapolation,
    the iterative mode, the monolithic reference's kernels); ``expression`` writes the same
    arithmetic as Python source for the generated exchanges (``cosim.hotpath``,
    ``cosim.reference``), so both give the same bits.
    """

    gain: float = 1.0
    bias: float = 0.0
    mapping: tuple[tuple[int, int], ...] = ()

    @property
    def identity(self) -> bool:
        return self.gain == 1.0 and self.bias == 0.0 and not self.mapping

    @cached_property
    def table(self) -> dict[int, int]:
        """The value mapping as a dict (source value -> target value)."""
        return dict(self.mapping)

    def apply(self, x: float, integer: bool = False) -> float:
        """The value an input receives for source value ``x``; ``integer``: the target is
        Integer or Boolean (the buffer holds every value as a float)."""
        if self.mapping:
            x = self.table.get(int(x), int(x))
        elif not self.identity:
            x = self.gain * x + self.bias
        return int(x) if integer else x

    def expression(self, x: str, bind: Callable[[Any, str], str], integer: bool = False
                   ) -> str:
        """``apply`` as Python source: the value of expression ``x`` as its input receives
        it; ``bind(obj, stem)`` names an object the source uses (gain, bias, mapping)."""
        if self.mapping:
            x = f"{bind(self.table, _MAPPING)}.get(int({x}), int({x}))"
        elif not self.identity:
            x = f"{bind(self.gain, _GAIN)} * {x} + {bind(self.bias, _BIAS)}"
        return f"int({x})" if integer else x


IDENTITY = Transform()
# the names a transform's constants get in generated code (names only: no behaviour, so
# mutation testing leaves them alone)
_MAPPING, _GAIN, _BIAS = "mapping", "gain", "bias"  # pragma: no mutate


@dataclass(frozen=True)
class System:
    """The topology: instances and connections (plain data, loadable from Python or SSP)."""

    instances: tuple[Instance, ...]
    connections: tuple[Connection, ...] = ()
    fmu_dir: Path = field(default_factory=paths.fmu_dir)

    def instance(self, name: str) -> Instance:
        for i in self.instances:
            if i.name == name:
                return i
        raise TopologyError(f"no instance named {name!r}")

    def replace_instance(self, name: str, **changes: Any) -> System:
        """A copy with one instance changed (e.g. another friction FMU): a data change."""
        new = []
        for i in self.instances:
            if i.name == name:
                i = dataclasses.replace(i, **changes)
            new.append(i)
        return System(tuple(new), self.connections, self.fmu_dir)

    def swap_fmu(self, name: str, fmu: str, parameters: dict[str, Any] | None = None,
                 ports: dict[str, str] | None = None,
                 factors: dict[str, float] | None = None, interface: str | None = None,
                 solver: MESolver | None = None) -> System:
        """A copy with instance ``name`` running another FMU (e.g. a plant exported by
        another tool): ``parameters`` are its own; ``ports`` renames the instance's variables
        in every connection (old name -> the new FMU's); ``factors`` scales the value on the
        connections into the named (new) inputs, for another sign convention
        (``{"tau_load": -1.0}``: the load torque is added where the old plant subtracted
        its friction input); ``interface`` and ``solver`` are the new instance's (see
        ``Instance``)."""
        ports, factors = ports or {}, factors or {}

        def end(text: str) -> str:
            inst, _, var = text.partition(".")
            return f"{inst}.{ports.get(var, var)}" if inst == name else text

        connections = []
        for c in self.connections:
            target = end(c.target)
            factor = factors.get(target.partition(".")[2], 1.0) if target.startswith(
                name + ".") else 1.0
            connections.append(Connection(end(c.source), target, c.factor * factor,
                                          c.offset * factor, c.mapping))
        swapped = self.replace_instance(name, fmu=fmu, parameters=dict(parameters or {}),
                                        interface=interface, solver=solver)
        return System(swapped.instances, tuple(connections), self.fmu_dir)

    def with_parameters(self, name: str, **parameters: float) -> System:
        """A copy with parameters of instance ``name`` updated."""
        return self.replace_instance(name, parameters={**self.instance(name).parameters,
                                                       **parameters})

    def validate(self) -> ValidatedSystem:
        return ValidatedSystem.from_system(self)


@lru_cache(maxsize=64)
def _read(path: str, mtime: float) -> ModelDescription:
    return read_model_description(path)


def model_description(path: Path) -> ModelDescription:
    """Cached model description of an FMU file; a missing, corrupt or invalid file is a
    ``TopologyError`` naming it."""
    path = Path(path)
    if not path.exists():
        raise TopologyError(f"FMU file {str(path)!r} does not exist (run 'cosim build')")
    try:
        return _read(str(path.resolve()), path.stat().st_mtime)
    except Exception as exc:  # noqa: BLE001 - fmpy raises anything from zip, XML, schema
        what = " ".join(str(exc).split()) or type(exc).__name__
        raise TopologyError(f"FMU file {str(path)!r} cannot be read: {type(exc).__name__}: "
                            f"{what}") from None


@dataclass
class ValidatedSystem:
    """A checked system with the variables of every instance resolved.

    ``sources`` maps each connected input to its output; ``transforms`` each connected input
    to what its connection does to the value (only where it is not the identity).
    """

    system: System
    descriptions: dict[str, ModelDescription]
    variables: dict[str, dict[str, ModelVariable]]
    sources: dict[tuple[str, str], tuple[str, str]]  # input end -> output end
    transforms: dict[tuple[str, str], Transform] = field(default_factory=dict)
    interfaces: dict[str, str] = field(default_factory=dict)  # instance -> "cs" | "me"

    @classmethod
    def from_system(cls, system: System) -> ValidatedSystem:
        names = [i.name for i in system.instances]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise TopologyError(f"duplicate instance names: {dup}")
        descriptions, variables, interfaces = {}, {}, {}
        for inst in system.instances:
            path = inst.fmu_path(system.fmu_dir)
            md = model_description(path)
            interfaces[inst.name] = _check_description(inst, path, md)
            descriptions[inst.name] = md
            if inst.step is not None and not (math.isfinite(inst.step) and inst.step > 0):
                raise TopologyError(f"instance {inst.name!r}: step {inst.step!r} s is not a "
                                    f"positive finite time")
            variables[inst.name] = {v.name: v for v in md.modelVariables}
            for pname, value in inst.parameters.items():
                check_parameter(inst.name, variables[inst.name], pname, value)
        sources: dict[tuple[str, str], tuple[str, str]] = {}
        transforms: dict[tuple[str, str], Transform] = {}
        for c in system.connections:
            (si, sv) = resolve_end(c, c.source, variables)
            (ti, tv) = resolve_end(c, c.target, variables)
            for end, var, role in ((si, sv, "output"), (ti, tv, "input")):
                v = variables[end][var]
                if v.causality != role:
                    raise TopologyError(
                        f"connection {c}: {end}.{var} has causality {v.causality!r}, "
                        f"expected {role!r}")
                if v.type not in EXCHANGED:
                    raise TopologyError(f"connection {c}: {end}.{var} is {v.type}; a "
                                        f"connection carries {', '.join(EXCHANGED)}")
            transform = _transform(c, variables[si][sv], variables[ti][tv],
                                   descriptions[si], descriptions[ti])
            if (ti, tv) in sources:
                other = sources[(ti, tv)]
                raise TopologyError(
                    f"connection {c}: input {ti}.{tv} already fed by {other[0]}.{other[1]}")
            sources[(ti, tv)] = (si, sv)
            if not transform.identity:
                transforms[(ti, tv)] = transform
            if tv in system.instance(ti).parameters:
                raise TopologyError(f"connection {c}: input {ti}.{tv} is fed by the connection "
                                    f"and also given a start value "
                                    f"({system.instance(ti).parameters[tv]!r})")
        return cls(system, descriptions, variables, sources, transforms, interfaces)

    def outputs(self, inst: str) -> list[ModelVariable]:
        """The instance's outputs that a connection can carry (Real, Integer, Boolean)."""
        return [v for v in self.descriptions[inst].modelVariables
                if v.causality == "output" and v.type in EXCHANGED]

    def direct_dependencies(self, inst: str) -> dict[str, list[str]]:
        """Output name -> names of the inputs it depends on directly (ModelStructure).

        An output with no declared dependencies, or not listed in ModelStructure at all,
        may depend on every input (FMI 2.0): so it is taken, and reported once.
        """
        md = self.descriptions[inst]
        inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        deps = {}
        for u in md.outputs:
            if u.dependencies is not None:
                deps[u.variable.name] = [d.name for d in u.dependencies if d.causality == "input"]
        missing = [v.name for v in self.outputs(inst) if v.name not in deps]
        if missing and inputs:
            _warn_once(str(self.system.instance(inst).fmu_path(self.system.fmu_dir)),
                       "dependencies",
                       f"instance {inst!r}: the FMU declares no direct dependencies for "
                       f"{', '.join(missing)}: taken to depend on every input")
        for name in missing:
            deps[name] = inputs
        return {v.name: deps[v.name] for v in self.outputs(inst)}

    def connected_inputs(self, inst: str) -> list[str]:
        """Names of the inputs of ``inst`` that a connection feeds, sorted."""
        return sorted(tv for ti, tv in self.sources if ti == inst)

    def continuous(self, inst: str, var: str) -> bool:
        """The variable is declared continuous (a discrete one changes or is read only at
        its FMU's sample instants, so the master never extrapolates it)."""
        return self.variables[inst][var].variability == "continuous"

    def unit(self, inst: str, var: str) -> str:
        return _unit(self.variables[inst][var]) or ""

    def type(self, inst: str, var: str) -> str:
        """The variable's FMI type (Real, Integer, Boolean, String, Enumeration)."""
        return str(self.variables[inst][var].type)

    def transform(self, inst: str, var: str) -> Transform:
        """What the connection feeding input ``inst.var`` does to the value."""
        return self.transforms.get((inst, var), IDENTITY)

    def _element(self, inst: str) -> Any:
        """The model description's element of the interface the instance runs."""
        return getattr(self.descriptions[inst], INTERFACES[self.interfaces.get(inst, "cs")])

    def can_get_and_set_state(self, inst: str) -> bool:
        return bool(self._element(inst).canGetAndSetFMUstate)

    def fixed_step(self, inst: str) -> bool:
        """The FMU cannot handle a variable communication step (it gets its nominal step
        exactly, every time); a Model Exchange instance's solver steps any length."""
        if self.interfaces.get(inst) == "me":
            return False
        return not self._element(inst).canHandleVariableCommunicationStepSize


def _check_description(inst: Instance, path: Path, md: ModelDescription) -> str:
    """Refuse what this master cannot run, naming the FMU and the reason; the interface the
    instance runs (``"cs"`` or ``"me"``)."""
    name = inst.name
    if md.fmiVersion != "2.0":
        raise TopologyError(f"instance {name!r}: {path.name} is an FMI {md.fmiVersion} FMU; "
                            f"this master runs FMI 2.0")
    offered = [k for k, element in INTERFACES.items() if getattr(md, element) is not None]
    interface = inst.interface or (offered[0] if offered else "cs")
    if interface not in INTERFACES:
        raise TopologyError(f"instance {name!r}: interface {inst.interface!r}; choose 'cs' "
                            f"(Co-Simulation), 'me' (Model Exchange) or None (either)")
    if interface not in offered:
        kind = {"cs": "a co-simulation", "me": "a Model Exchange"}[interface]
        raise TopologyError(f"instance {name!r}: {path.name} is not {kind} FMU (it offers "
                            f"{', '.join(offered) or 'no interface'})")
    if inst.solver is not None:
        if interface != "me":
            raise TopologyError(f"instance {name!r}: solver settings apply to Model Exchange; "
                                f"the instance runs {path.name} as Co-Simulation")
        if not isinstance(inst.solver, MESolver):
            raise TopologyError(f"instance {name!r}: solver {inst.solver!r} is not an "
                                f"MESolver")
    if getattr(md, INTERFACES[interface]).needsExecutionTool and not python_fmu(md):
        raise TopologyError(f"instance {name!r}: {path.name} declares needsExecutionTool="
                            f"\"true\" (it needs its authoring tool running beside it); "
                            f"export it as a standalone FMU")
    return interface


def python_fmu(md: ModelDescription) -> bool:
    """A pythonfmu export: its 'execution tool' is a Python interpreter, which this master
    is (pythonfmu declares needsExecutionTool="true" for every FMU it writes)."""
    return "pythonfmu" in (md.generationTool or "").lower()


def resolve_end(c: Connection, end: str, variables: dict[str, dict[str, ModelVariable]]
                ) -> tuple[str, str]:
    """``(instance, variable)`` of a connection end: the instance names are matched as
    prefixes, longest first, so ``a.b.c`` is instance ``a.b``'s ``c`` or instance ``a``'s
    ``b.c``, whichever exists; an end that matches two ways is an error."""
    matches = [(inst, end[len(inst) + 1:]) for inst in sorted(variables, key=len, reverse=True)
               if end.startswith(inst + ".") and len(end) > len(inst) + 1]
    if not matches:
        if "." not in end:
            raise TopologyError(f"connection {c}: {end!r} is not 'instance.variable'")
        raise TopologyError(f"connection {c}: no instance named {end.split('.', 1)[0]!r}")
    found = [(i, v) for i, v in matches if v in variables[i]]
    if len(found) > 1:
        raise TopologyError(f"connection {c}: {end!r} matches two ways: "
                            + " and ".join(f"instance {i!r} variable {v!r}" for i, v in found))
    if not found:
        inst, var = matches[0]
        raise TopologyError(f"connection {c}: instance {inst!r} has no variable {var!r}")
    return found[0]


def _transform(c: Connection, source: ModelVariable, target: ModelVariable,
               source_md: ModelDescription, target_md: ModelDescription) -> Transform:
    """Check a connection's types, units and transformation; what it does to a value: the
    unit conversion (``cosim.units``, through each FMU's own unit definitions), then the
    connection's factor and offset."""
    st, tt = source.type, target.type
    if st != tt and not (st == "Integer" and tt == "Real"):
        raise TopologyError(f"connection {c}: {source.name} is {st} and {target.name} is "
                            f"{tt}; a connection joins equal types (or Integer -> Real)")
    for what, value in (("factor", c.factor), ("offset", c.offset)):
        if not math.isfinite(value):
            raise TopologyError(f"connection {c}: {what} {value!r} is not finite")
    if (c.factor != 1.0 or c.offset != 0.0) and tt != "Real":
        raise TopologyError(f"connection {c}: a factor or offset needs a Real target, not "
                            f"{tt} (use a mapping)")
    if c.mapping and tt == "Real":
        raise TopologyError(f"connection {c}: a value mapping applies to Integer and Boolean "
                            f"targets, not Real (use factor and offset)")
    gain, bias = 1.0, 0.0
    if tt == "Real":
        check = check_connection(source_md, source, target_md, target, f"connection {c}")
        if check.unknown:
            _warn_once(f"{c}", "units", f"connection {c}: unit "
                       + " and ".join(repr(u) for u in check.unknown)
                       + " defined nowhere and unknown to the unit parser: left out of the "
                         "unit check, not converted")
        gain, bias = check.conversion.factor, check.conversion.offset
    return Transform(gain * c.factor, bias * c.factor + c.offset, tuple(c.mapping))


def _warn_once(path: str, what: str, message: str) -> None:
    """Log ``message`` once per FMU file and kind of note in this process."""
    if (path, what) not in _WARNED:
        _WARNED.add((path, what))
        LOG.warning(message)


def _unit(v: ModelVariable) -> str | None:
    if v.unit is not None:
        return v.unit
    if v.declaredType is not None:
        return v.declaredType.unit
    return None


def check_parameter(inst: str, variables: dict[str, ModelVariable], name: str, value: Any) -> None:
    """Raise TopologyError unless ``value`` is acceptable for parameter (or input) ``name``:
    a value of the variable's type (Integer: a whole number, not truncated; Boolean: a bool or 0/1;
    String: a str), finite, within its declared range."""
    if name not in variables:
        raise TopologyError(f"instance {inst!r}: unknown parameter {name!r} (value {value!r})")
    v = variables[name]
    if v.causality not in ("parameter", "input"):
        raise TopologyError(f"instance {inst!r}: {name!r} has causality {v.causality!r}: only "
                            f"a parameter or an input takes a start value")
    where = f"instance {inst!r}: parameter {name!r} = {value!r}"
    if v.type == "String":
        if not isinstance(value, str):
            raise TopologyError(f"{where} is not a string")
        return
    if isinstance(value, str):
        raise TopologyError(f"{where} is a string, not a number ({v.type})")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise TopologyError(f"{where} is not a number") from None
    if not math.isfinite(x):
        raise TopologyError(f"{where} is not finite")
    if v.type in ("Integer", "Enumeration") and x != math.floor(x):
        raise TopologyError(f"{where} is not a whole number ({v.type}): refused, not "
                            f"truncated")
    if v.type == "Boolean" and x not in (0.0, 1.0):
        raise TopologyError(f"{where} is not a Boolean (true/false or 0/1)")
    lo = float(v.min) if v.min is not None else -math.inf
    hi = float(v.max) if v.max is not None else math.inf
    if not lo <= x <= hi:
        raise TopologyError(f"{where} outside its declared range [{lo!r}, {hi!r}]")
