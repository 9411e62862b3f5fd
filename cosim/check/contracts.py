"""The interface contracts (``docs/contracts.md``) as data: ports, causality, dimensions.

A contract lists its ports: name, causality, the dimension of its unit (``position``,
``velocity``, ``acceleration``, ``force``, ``inertia`` in one mechanical domain,
translational m/N or rotational rad/N.m; ``any``; ``like:y`` the dimension of port y,
``rate:y`` that per second), whether it is required, and for outputs whether the contract
forbids a direct feedthrough. Names may differ in the FMU: ``--map F=tau`` maps contract port
F onto FMU variable tau, ``--map F=-tau_load`` with the sign flipped (contract F = -tau_load,
the Modelica flange convention), ``--map m=J`` a contract parameter.

``choose`` decides which contract to hold an FMU to: the one given, else the one its
vendor annotation declares, else the one whose required ports (after the mapping) are all
there with their causality; ``ports_check`` is the contract-level check of the ports.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ..engine.units import Unit, UnknownUnit, parse_unit, resolve_unit
from ..errors import OptionError
from .defaults import KINDS
from .fmu import FmuInfo
from .results import Failed, Verdict, passed


@dataclass(frozen=True)
class PortSpec:
    name: str
    causality: str  # "input" | "output" | "parameter"
    dimension: str
    meaning: str
    required: bool = True
    no_feedthrough: bool = False  # an output that must not depend directly on any input


@dataclass(frozen=True)
class ContractSpec:
    kind: str
    title: str
    ports: tuple[PortSpec, ...]
    parameters: tuple[PortSpec, ...] = ()
    no_inputs: bool = False

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.ports + self.parameters]

    def port(self, name: str) -> PortSpec:
        return next(p for p in self.ports + self.parameters if p.name == name)


CONTRACTS: dict[str, ContractSpec] = {
    "friction": ContractSpec("friction", "Friction", (
        PortSpec("x", "input", "position", "relative position of the contact"),
        PortSpec("v", "input", "velocity", "relative velocity"),
        PortSpec("F_applied", "input", "force", "the other forces on the body"),
        PortSpec("F", "output", "force", "friction force, opposing the relative motion"),
    )),
    "plant": ContractSpec("plant", "Plant, rigid body", (
        PortSpec("u", "input", "force", "actuation force (torque)"),
        PortSpec("F", "input", "force", "friction force (torque), m a = u - F"),
        PortSpec("x", "output", "position", "position", no_feedthrough=True),
        PortSpec("v", "output", "velocity", "velocity", no_feedthrough=True),
        PortSpec("a", "output", "acceleration", "acceleration", required=False),
    ), parameters=(PortSpec("m", "parameter", "inertia", "mass (moment of inertia)",
                            required=False),)),
    "controller": ContractSpec("controller", "Controller", (
        PortSpec("r", "input", "like:y", "reference"),
        PortSpec("y", "input", "any", "measurement"),
        PortSpec("r_dot", "input", "rate:y", "reference derivative", required=False),
        PortSpec("y_dot", "input", "rate:y", "measured derivative", required=False),
        PortSpec("u", "output", "any", "actuation"),
        PortSpec("e", "output", "like:y", "control error r - y", required=False),
    )),
    "source": ContractSpec("source", "Source", (
        PortSpec("r", "output", "any", "the signal"),
    ), no_inputs=True),
}

_MECHANICAL = {  # dimension -> (translational, rotational) unit
    "position": ("m", "rad"), "velocity": ("m/s", "rad/s"),
    "acceleration": ("m/s2", "rad/s2"), "force": ("N", "N.m"), "inertia": ("kg", "kg.m2")}
_DOMAINS = ("translational", "rotational")


# --- the mapping ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Mapping:
    """Contract name -> (FMU variable, sign): contract value = sign * FMU value."""

    pairs: dict[str, tuple[str, float]] = field(default_factory=dict)

    @classmethod
    def parse(cls, items: Sequence[str] | dict[str, str] | None, info: FmuInfo) -> Mapping:
        """``["F=tau", "F_applied=-f"]`` (or a dict); an OptionError for a malformed item or
        an FMU variable that does not exist."""
        if not items:
            return cls()
        entries = list(items.items()) if isinstance(items, dict) else []
        if not isinstance(items, dict):
            for item in items:
                for part in str(item).split(","):
                    if not part.strip():
                        continue
                    if part.count("=") != 1:
                        raise OptionError(f"--map {part!r}: write CONTRACT_PORT=FMU_VARIABLE "
                                          f"(e.g. F=tau, or F=-tau_load for the opposite "
                                          f"sign)")
                    key, value = part.split("=")
                    entries.append((key, value))
        pairs: dict[str, tuple[str, float]] = {}
        for key, value in entries:
            key, value = key.strip(), value.strip()
            sign = 1.0
            if value.startswith("-"):
                sign, value = -1.0, value[1:].strip()
            if not key or not value:
                raise OptionError(f"--map {key}={value}: a name is missing on one side")
            if key in pairs:
                raise OptionError(f"--map: contract name {key!r} mapped twice")
            if value not in info.variables:
                raise OptionError(f"--map {key}={value}: the FMU {info.model} has no variable "
                                  f"{value!r}")
            pairs[key] = (value, sign)
        return cls(pairs)

    def lines(self) -> tuple[str, ...]:
        return _arrows(self.pairs)


def _arrows(pairs: dict[str, tuple[str, float]], renamed_only: bool = False
            ) -> tuple[str, ...]:
    """``"F -> -tau_load"`` per contract name (only those renamed or with a sign)."""
    return tuple(f"{k} -> {'-' if s < 0 else ''}{v}" for k, (v, s) in pairs.items()
                 if not renamed_only or v != k or s < 0)


@dataclass(frozen=True)
class Binding:
    """A contract chosen for an FMU: each contract name's FMU variable and sign."""

    spec: ContractSpec
    ports: dict[str, tuple[str, float]]  # contract name -> (FMU variable, sign), found only
    how: str

    def fmu(self, name: str) -> str:
        return self.ports[name][0]

    def sign(self, name: str) -> float:
        return self.ports[name][1]

    def has(self, name: str) -> bool:
        return name in self.ports

    def mapping_lines(self) -> tuple[str, ...]:
        return _arrows(self.ports, renamed_only=True)


def _resolve(spec: ContractSpec, info: FmuInfo, mapping: Mapping
             ) -> tuple[dict[str, tuple[str, float]], list[str]]:
    """Contract names found in the FMU, and the required ports missing (or of the wrong
    causality)."""
    found: dict[str, tuple[str, float]] = {}
    missing = []
    for p in spec.ports + spec.parameters:
        name, sign = mapping.pairs.get(p.name, (p.name, 1.0))
        v = info.variables.get(name)
        if v is not None and v.causality == p.causality:
            found[p.name] = (name, sign)
        elif p.required:
            missing.append(f"{p.causality} {p.name}" + (
                f" ({name!r} is {v.causality})" if v is not None else ""))
    return found, missing


def choose(info: FmuInfo, contract: str, mapping: Mapping) -> tuple[Binding | None, str]:
    """The contract to hold the FMU to (None: FMI level only), and how it was chosen."""
    if contract not in KINDS + ("auto",):
        raise OptionError(f"unknown contract {contract!r}; one of {', '.join(KINDS)} or auto")
    declared = info.declaration.contract.kind if info.declaration.contract else None
    if declared is not None and declared not in KINDS:
        raise OptionError(f"{info.path.name} declares the contract kind {declared!r}, which "
                          f"cosim check does not know ({', '.join(KINDS)})")
    allowed = set(CONTRACTS[contract].names) if contract != "auto" else {
        n for s in CONTRACTS.values() for n in s.names}
    unknown = sorted(set(mapping.pairs) - allowed)
    if unknown:
        what = f"the {contract} contract has" if contract != "auto" else "no contract has"
        raise OptionError(f"--map {unknown[0]}=...: {what} a port or parameter "
                          f"{unknown[0]!r} (have {', '.join(sorted(allowed))})")
    if contract != "auto":
        how = "given (--contract)"
        return Binding(CONTRACTS[contract], _resolve(CONTRACTS[contract], info, mapping)[0],
                       how), how
    if declared is not None:
        how = "declared by the FMU (its vendor annotation org.frictioncosim)"
        return Binding(CONTRACTS[declared], _resolve(CONTRACTS[declared], info, mapping)[0],
                       how), how
    matches, closest = [], []
    for spec in CONTRACTS.values():
        found, missing = _resolve(spec, info, mapping)
        if not missing and not (spec.no_inputs and info.inputs):
            matches.append((spec, found))
        elif not missing:
            closest.append(f"{spec.kind} (it has inputs)")
        else:
            closest.append(f"{spec.kind} (missing {', '.join(missing)})")
    if not matches:
        return None, "no contract's required ports are all there: " + "; ".join(closest)
    spec, found = max(matches, key=lambda m: sum(p.required for p in m[0].ports))
    required = [p for p in spec.ports if p.required]
    ins = [found[p.name][0] for p in required if p.causality == "input"]
    outs = [found[p.name][0] for p in required if p.causality == "output"]
    how = (f"inferred from the ports: "
           f"{'inputs ' + ', '.join(ins) + ' and ' if ins else 'no inputs and '}"
           f"output{'s' if len(outs) > 1 else ''} {', '.join(outs)} are the {spec.kind} "
           f"contract's required ports")
    if len(matches) > 1:
        how += f" (also matched: {', '.join(m[0].kind for m in matches if m[0] is not spec)})"
    return Binding(spec, found, how), how


# --- the ports check ----------------------------------------------------------------------------
def _unit(info: FmuInfo, name: str) -> Unit | str | None:
    try:
        return resolve_unit(info.md, info.variables[name])
    except UnknownUnit as exc:
        return exc.unit


def _exponents(unit_text: str) -> tuple[int, ...]:
    return parse_unit(unit_text).exponents


def ports_check(info: FmuInfo, b: Binding) -> Verdict:
    """Ports, causality, type and unit dimensions of the contract; no direct feedthrough
    where it forbids one; a source without inputs."""
    spec = b.spec
    problems, warnings, rows = [], [], []
    units: dict[str, Unit] = {}
    for p in spec.ports + spec.parameters:
        name, sign = b.ports.get(p.name, (p.name, 1.0))
        v = info.variables.get(name)
        if p.name not in b.ports:
            if p.required:
                problems.append(f"no {p.causality} {p.name} ({p.meaning})" + (
                    f": {name!r} is {v.causality}" if v is not None else ""))
            continue
        assert v is not None
        if v.type != "Real":
            problems.append(f"{p.name} -> {name}: a {v.type}, the contract's ports are Real")
            continue
        u = _unit(info, name)
        shown = u.name if isinstance(u, Unit) else u
        rows.append(f"{p.name} -> {'-' if sign < 0 else ''}{name}: {v.causality}, "
                    f"{shown or 'no unit'} ({p.dimension})")
        if isinstance(u, str):
            warnings.append(f"{p.name} -> {name}: unit {u!r} unknown, its dimension is not "
                            f"checked")
        elif u is None:
            warnings.append(f"{p.name} -> {name}: no unit, its dimension is not checked")
        else:
            units[p.name] = u
    # mechanical dimensions: one domain for all
    domain = None
    for p in spec.ports + spec.parameters:
        if p.dimension in _MECHANICAL and p.name in units:
            for d, text in zip(_DOMAINS, _MECHANICAL[p.dimension]):
                if units[p.name].exponents == _exponents(text):
                    domain = domain or d
    for p in spec.ports + spec.parameters:
        u = units.get(p.name)
        if u is None:
            continue
        if p.dimension in _MECHANICAL:
            want = _MECHANICAL[p.dimension]
            if domain is None:
                problems.append(f"{p.name}: unit {u.name!r} ({u.dimension_text()}) is no "
                                f"{p.dimension} ({' or '.join(want)})")
            elif u.exponents != _exponents(want[_DOMAINS.index(domain)]):
                problems.append(f"{p.name}: unit {u.name!r} ({u.dimension_text()}) is not a "
                                f"{domain} {p.dimension} ({want[_DOMAINS.index(domain)]})")
        elif p.dimension.startswith(("like:", "rate:")):
            ref = units.get(p.dimension.split(":")[1])
            if ref is None:
                continue
            exps = list(ref.exponents)
            if p.dimension.startswith("rate:"):
                exps[2] -= 1
            if list(u.exponents) != exps:
                problems.append(f"{p.name}: unit {u.name!r} ({u.dimension_text()}) should have "
                                f"the dimension of {p.dimension.split(':')[1]}"
                                f"{' per second' if p.dimension.startswith('rate:') else ''}")
    declared = info.declared_dependencies()
    for p in spec.ports:
        if p.no_feedthrough and p.name in b.ports:
            deps = declared.get(b.fmu(p.name))
            if deps is None or deps:
                problems.append(f"{p.name} -> {b.fmu(p.name)}: the contract allows no direct "
                                f"feedthrough, the FMU declares "
                                f"{'every input (no dependencies)' if deps is None else deps}")
    if spec.no_inputs and info.inputs:
        problems.append(f"a {spec.kind} has no inputs; this FMU has "
                        f"{', '.join(v.name for v in info.inputs)}")
    data: dict[str, Any] = {"domain": domain, "ports": dict(b.ports)}
    rows.insert(0, f"contract {spec.kind} ({spec.title}), {b.how}"
                + (f"; domain {domain}" if domain else ""))
    if problems:
        raise Failed(problems[0], problems + rows, data)
    n = len(b.ports)
    return passed(f"{spec.kind}: {n} variables{' in the ' + domain + ' domain' if domain else ''}"
                  f", causality and unit dimensions as the contract states"
                  + (f" (mapped: {'; '.join(b.mapping_lines())})" if b.mapping_lines()
                     else ""), rows, data, warnings=warnings)
