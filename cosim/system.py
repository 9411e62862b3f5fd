"""A co-simulation system as data: instances (FMU + parameters) and connections.

``System.validate()`` reads every model description and checks the whole topology before
anything is instantiated: each connection's ends exist, are Reals, go from an output to an
input, have the same unit (same SI dimension) and no input has two sources; each parameter
exists, is a parameter and lies in its declared range. Every error names the instance,
variable or connection at fault.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from fmpy import read_model_description
from fmpy.model_description import ModelDescription, ModelVariable

from .errors import TopologyError
from .units import same_dimension

FMU_DIR = Path("fmus")


@dataclass(frozen=True)
class Instance:
    """One FMU instance: a name, an FMU (path, or model name looked up in ``fmus/``).

    ``step`` is the instance's own communication step [s] (multi-rate: e.g. a discrete
    controller at its sample time beside a plant at the master's finer step); None means the
    master's step. It must be a whole multiple of the master's step.
    """

    name: str
    fmu: str
    parameters: dict[str, float] = field(default_factory=dict)
    step: float | None = None

    def fmu_path(self, fmu_dir: Path = FMU_DIR) -> Path:
        p = Path(self.fmu)
        if p.suffix == ".fmu":
            return p
        return Path(fmu_dir) / f"{self.fmu}.fmu"


@dataclass(frozen=True)
class Connection:
    """``source`` output feeds ``target`` input; both as ``"instance.variable"``."""

    source: str
    target: str

    def ends(self) -> tuple[tuple[str, str], tuple[str, str]]:
        out = []
        for end in (self.source, self.target):
            inst, sep, var = end.partition(".")
            if not sep or not inst or not var:
                raise TopologyError(f"connection {self}: {end!r} is not 'instance.variable'")
            out.append((inst, var))
        return out[0], out[1]

    def __str__(self) -> str:
        return f"{self.source} -> {self.target}"


@dataclass(frozen=True)
class System:
    """The topology: instances and connections (plain data, loadable from Python or SSP)."""

    instances: tuple[Instance, ...]
    connections: tuple[Connection, ...] = ()
    fmu_dir: Path = FMU_DIR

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
                fields = {"name": i.name, "fmu": i.fmu, "parameters": i.parameters,
                          "step": i.step} | changes
                i = Instance(**fields)
            new.append(i)
        return System(tuple(new), self.connections, self.fmu_dir)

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
    """Cached model description of an FMU file."""
    path = Path(path)
    if not path.exists():
        raise TopologyError(f"FMU file {str(path)!r} does not exist (run 'cosim build')")
    return _read(str(path.resolve()), path.stat().st_mtime)


@dataclass
class ValidatedSystem:
    """A checked system with the variables of every instance resolved."""

    system: System
    descriptions: dict[str, ModelDescription]
    variables: dict[str, dict[str, ModelVariable]]
    sources: dict[tuple[str, str], tuple[str, str]]  # input end -> output end

    @classmethod
    def from_system(cls, system: System) -> ValidatedSystem:
        names = [i.name for i in system.instances]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise TopologyError(f"duplicate instance names: {dup}")
        descriptions, variables = {}, {}
        for inst in system.instances:
            md = model_description(inst.fmu_path(system.fmu_dir))
            if md.coSimulation is None:
                raise TopologyError(
                    f"instance {inst.name!r}: {inst.fmu} is not a co-simulation FMU")
            descriptions[inst.name] = md
            if inst.step is not None and not (math.isfinite(inst.step) and inst.step > 0):
                raise TopologyError(f"instance {inst.name!r}: step {inst.step!r} s is not a "
                                    f"positive finite time")
            variables[inst.name] = {v.name: v for v in md.modelVariables}
            for pname, value in inst.parameters.items():
                check_parameter(inst.name, variables[inst.name], pname, value)
        sources: dict[tuple[str, str], tuple[str, str]] = {}
        for c in system.connections:
            (si, sv), (ti, tv) = c.ends()
            for end, var, role in ((si, sv, "output"), (ti, tv, "input")):
                if end not in variables:
                    raise TopologyError(f"connection {c}: no instance named {end!r}")
                if var not in variables[end]:
                    raise TopologyError(
                        f"connection {c}: instance {end!r} has no variable {var!r}")
                v = variables[end][var]
                if v.causality != role:
                    raise TopologyError(
                        f"connection {c}: {end}.{var} has causality {v.causality!r}, "
                        f"expected {role!r}")
                if v.type != "Real":
                    raise TopologyError(f"connection {c}: {end}.{var} is {v.type}, not Real")
            su = _unit(variables[si][sv])
            tu = _unit(variables[ti][tv])
            if (su is None) != (tu is None) or (su and tu and not same_dimension(su, tu)):
                raise TopologyError(f"connection {c}: unit {su!r} does not match unit {tu!r}")
            if (ti, tv) in sources:
                other = sources[(ti, tv)]
                raise TopologyError(
                    f"connection {c}: input {ti}.{tv} already fed by {other[0]}.{other[1]}")
            sources[(ti, tv)] = (si, sv)
        return cls(system, descriptions, variables, sources)

    def outputs(self, inst: str) -> list[ModelVariable]:
        return [v for v in self.descriptions[inst].modelVariables if v.causality == "output"]

    def direct_dependencies(self, inst: str) -> dict[str, list[str]]:
        """Output name -> names of the inputs it depends on directly (ModelStructure)."""
        md = self.descriptions[inst]
        inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        deps = {}
        for u in md.outputs:
            if u.dependencies is None:  # not declared: FMI says it may depend on every input
                deps[u.variable.name] = inputs
            else:
                deps[u.variable.name] = [d.name for d in u.dependencies if d.causality == "input"]
        return deps

    def connected_inputs(self, inst: str) -> list[str]:
        """Names of the inputs of ``inst`` that a connection feeds, sorted."""
        return sorted(tv for ti, tv in self.sources if ti == inst)

    def continuous(self, inst: str, var: str) -> bool:
        """The variable is declared continuous (a discrete one changes or is read only at
        its FMU's sample instants, so the master never extrapolates it)."""
        return self.variables[inst][var].variability == "continuous"

    def unit(self, inst: str, var: str) -> str:
        return _unit(self.variables[inst][var]) or ""


def _unit(v: ModelVariable) -> str | None:
    if v.unit is not None:
        return v.unit
    if v.declaredType is not None:
        return v.declaredType.unit
    return None


def check_parameter(inst: str, variables: dict[str, ModelVariable], name: str, value: Any) -> None:
    """Raise TopologyError unless ``value`` is acceptable for parameter ``name``."""
    if name not in variables:
        raise TopologyError(f"instance {inst!r}: unknown parameter {name!r} (value {value!r})")
    v = variables[name]
    if v.causality != "parameter":
        raise TopologyError(f"instance {inst!r}: {name!r} is a {v.causality}, not a parameter")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise TopologyError(
            f"instance {inst!r}: parameter {name!r} = {value!r} is not a number") from None
    if not math.isfinite(x):
        raise TopologyError(f"instance {inst!r}: parameter {name!r} = {value!r} is not finite")
    lo = float(v.min) if v.min is not None else -math.inf
    hi = float(v.max) if v.max is not None else math.inf
    if not lo <= x <= hi:
        raise TopologyError(
            f"instance {inst!r}: parameter {name!r} = {value!r} outside its declared range "
            f"[{lo!r}, {hi!r}]")
