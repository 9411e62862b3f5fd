"""Read an SSP 1.0 or 2.0 package into a flat ``System`` and its ``Experiment``.

The reader is this project's own (lxml, ``cosim.ssp.schema`` for the structure). What it does
with a package another tool wrote:

- **Nested systems** are flattened: a component ``c`` inside system ``Inner`` inside system
  ``Outer`` of the root system becomes instance ``Outer.Inner.c`` (the root system's name is
  not part of it); the connectors of systems and of signal dictionary references are
  pass-throughs, so every data path from an FMU output to an FMU input becomes one
  ``Connection``. Two elements of one system with one name, or two components that flatten
  to one name, are an error.
- **Data flow** follows the connectors' kinds (SSP's table of allowed connections): an
  element's input or parameter receives, its output sends; a system's own input or
  parameter sends inward, its output receives. A connector fed by two connections, or a
  connection between two senders or two receivers, is an error.
- **Transformations** on every leg of a path compose: unit conversion from each connector's
  unit to the next (``suppressUnitConversion`` skips it), then ``ssc:LinearTransformation``
  (factor, offset), or ``Boolean/IntegerMappingTransformation`` (value maps); the result is
  the ``Connection``'s ``factor``, ``offset`` and ``mapping`` (the unit conversion between
  the two FMU variables themselves stays with ``System.validate``).
- **Units** resolve through the package's own definitions (``ssd:Units``, and an SSV's
  ``ssv:Units`` for its values) first, then the FMU's ``UnitDefinitions``, then
  ``cosim.units.parse_unit``. A unit string defined nowhere and unknown to the parser
  (packages write ``Nm``; ``nm`` would be a nanometre) is reported once and left out of
  the check: never guessed.
- **Start values** of FMU inputs are bound like parameters (the master sets them before
  initialization and holds an unconnected input there); a connection that feeds the input
  overrides its start value, as SSP says.
- **Parameters** from ``ssd:ParameterBindings`` inline or in ``.ssv`` files, through
  ``.ssm`` / inline parameter mappings (with their transformations), with the binding's
  ``prefix``, by hierarchical names on systems (a value on a system's parameter connector
  flows along its connections), higher levels taking precedence over lower and later
  bindings over earlier (SSP 1.0, 5.x). Units are checked and converted; a value of the
  wrong type or unit dimension is an error naming the parameter and the file. Names that
  match nothing are ignored, as SSP says, and listed once.
- **Steps**: the master step from this project's annotation, the Open Simulation Platform's
  (``osp:FixedStepAlgorithm``) or OMSimulator's (``oms:FixedStepMaster`` on the root
  system), in that order; an instance's own step from this project's annotation or
  ``osp:StepSizeHint``. Annotations this reader does not understand are listed once.

Refused, each with a ``TopologyError`` naming the element, the file and the reason: what
``cosim.ssp.schema`` refuses (FMI 3.0 types, arrays, clocks, structural parameters),
components that are not FMUs (another SSD or SSP as a component), parameter files inside an FMU
(``sourceBase="component"``), enumeration connections, a value for an FMU output or local
variable that differs from its start value.
"""

from __future__ import annotations

import logging
import math
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fmpy.model_description import ModelDescription, ModelVariable

from ..engine.system import Connection, Instance, System, model_description
from ..engine.units import (
    BASE,
    Unit,
    UnknownUnit,
    check_connection,
    conversion,
    parse_unit,
    unit_name,
)
from ..errors import TopologyError
from .package import Package
from .schema import (
    Document,
    Element,
    attr_bool,
    attr_float,
    check_document,
    child,
    children,
    describe,
    listed,
    parse,
    q,
    qname,
    to_bool,
    to_float,
)

LOG = logging.getLogger("cosim")
FMU_TYPE = "application/x-fmu-sharedlibrary"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
PARAMETER_MAPPING_TYPE = "application/x-ssp-parameter-mapping"
SIGNAL_DICTIONARY_TYPE = "application/x-ssp-signal-dictionary"
OSP_ANNOTATION = "com.opensimulationplatform"
OMS_ANNOTATION = "org.openmodelica"
STEP_ANNOTATION = "org.frictioncosim.step"  # the master's (DefaultExperiment) or an instance's
_STEP_SOURCES = (STEP_ANNOTATION, OSP_ANNOTATION, OMS_ANNOTATION)  # which step wins
_TYPE_OF = {"Real": "Real", "Float64": "Real", "Integer": "Integer", "Boolean": "Boolean",
            "String": "String", "Enumeration": "Enumeration"}
_SENDS = ("output", "calculatedParameter", "constant", "local")
_RECEIVES = ("input", "parameter")


@dataclass(frozen=True)
class Experiment:
    """The SSD's DefaultExperiment: times in s; ``step`` from a step annotation (SSP 1.0
    and 2.0 have no standard step); ``ssp_version`` the package's ``version``."""

    start: float = 0.0
    stop: float | None = None
    step: float | None = None
    ssp_version: str = "1.0"

    def missing(self, stop: bool = True, step: bool = True) -> str | None:
        """What a run needs and the package does not give, in words (None: nothing):
        ``stop`` / ``step`` say whether the caller still needs each from the package."""
        gaps = []
        if stop and self.stop is None:
            gaps.append("no stop time (its ssd:DefaultExperiment has no stopTime)")
        if step and self.step is None:
            gaps.append(f"no communication step (SSP {self.ssp_version} has no standard step, "
                        f"and none of the step annotations this reader knows, "
                        f"{', '.join(_STEP_SOURCES)}, gives one)")
        return " and ".join(gaps) or None


IMPLEMENTATIONS = {"any": None, "CoSimulation": "cs", "ModelExchange": "me"}


def _implementation(doc: Document, el: Element) -> str | None:
    """The FMU interface a component asks for (``Instance.interface``): ``any`` lets the
    master choose (co-simulation where the FMU has it), ``CoSimulation`` and
    ``ModelExchange`` name one (a Model Exchange FMU runs under the master's solver)."""
    value = el.get("implementation", "any")
    if value not in IMPLEMENTATIONS:
        raise doc.error(el, f"implementation={value!r}: one of {', '.join(IMPLEMENTATIONS)}")
    return IMPLEMENTATIONS[value]


# --- units -------------------------------------------------------------------------------------
class Units:
    """Unit names resolved as the package says: its own definitions (innermost file first),
    then an FMU's ``UnitDefinitions``, then the parser. ``unknown`` collects what nobody
    knows (name -> where it was met)."""

    def __init__(self, definitions: dict[str, Unit], parent: Units | None = None) -> None:
        self.definitions = definitions
        self.parent = parent
        self.unknown: dict[str, list[str]] = parent.unknown if parent else defaultdict(list)

    @classmethod
    def read(cls, doc: Document, units_el: Element | None, parent: Units | None = None
             ) -> Units:
        defs: dict[str, Unit] = {}
        for u in children(units_el, "ssc:Unit") if units_el is not None else []:
            b = child(u, "ssc:BaseUnit")
            assert b is not None  # checked by the schema
            defs[str(u.get("name"))] = Unit(
                str(u.get("name")), tuple(int(b.get(k, "0")) for k in BASE),
                attr_float(doc, b, "factor", 1.0), attr_float(doc, b, "offset", 0.0))
        return cls(defs, parent)

    def lookup(self, name: str) -> Unit | None:
        if name in self.definitions:
            return self.definitions[name]
        return self.parent.lookup(name) if self.parent else None

    def resolve(self, name: str | None, where: str, md: ModelDescription | None = None
                ) -> Unit | None:
        """The unit ``name``; None when unitless or unknown (an unknown one is recorded)."""
        if name is None or name.strip() in ("", "1"):
            return None
        found = self.lookup(name)
        if found is not None:
            return found
        if md is not None:
            for d in md.unitDefinitions:
                if d.name == name and d.baseUnit is not None:
                    b = d.baseUnit
                    return Unit(name, tuple(int(getattr(b, k)) for k in BASE), float(b.factor),
                                float(b.offset))
        try:
            return parse_unit(name)
        except UnknownUnit:
            self.unknown[name].append(where)
            return None


def _convert(source: Unit | None, target: Unit | None, suppress: bool, what: str
             ) -> tuple[float, Unit | None]:
    """The factor from unit ``source`` to ``target`` on one leg and the unit the value is in
    after it (an unknown or unitless unit passes the value on unchanged)."""
    if target is None:
        return 1.0, source
    if source is None or suppress:
        return 1.0, target
    return conversion(source, target, what).factor, target


# --- the element tree --------------------------------------------------------------------------
@dataclass
class Connector:
    """A connector (or a signal dictionary entry): ``units`` resolves its unit."""

    name: str
    kind: str
    type: str | None
    unit: str | None
    el: Element
    doc: Document
    units: Units

    def resolved_unit(self) -> Unit | None:
        if self.type not in ("Real", None):
            return None
        return self.units.resolve(self.unit, self.doc.where(self.el))


@dataclass
class Node:
    """An element of a system: ``kind`` is ``component``, ``system`` or ``reference``."""

    kind: str
    path: tuple[str, ...]
    el: Element
    doc: Document
    units: Units
    connectors: dict[str, Connector] = field(default_factory=dict)
    elements: dict[str, Node] = field(default_factory=dict)  # a system's
    dictionaries: dict[str, dict[str, Connector]] = field(default_factory=dict)  # a system's
    parent: Node | None = None
    fmu: Path | None = None  # a component's
    md: ModelDescription | None = None
    interface: str | None = None  # a component's implementation ("cs", "me"; None: any)
    variables: dict[str, ModelVariable] = field(default_factory=dict)
    entries: tuple[tuple[str, ...], dict[str, Connector]] | None = None  # a reference's

    @property
    def name(self) -> str:
        return ".".join(self.path)


Key = tuple[str, tuple[str, ...], str]  # ("c"|"s"|"e", owner path, connector name)


@dataclass(frozen=True)
class Leg:
    """One connection on a data path: where it goes and what it does to the value."""

    target: Key
    factor: float
    offset: float
    mapping: tuple[tuple[Any, Any], ...] | None
    mapping_type: str | None
    suppress: bool
    el: Element
    doc: Document
    order: int


@dataclass
class Value:
    """A parameter value on its way: in unit ``unit`` (None: unitless or unknown), with a
    mapping entry's transformation still to apply at its target."""

    type: str
    value: Any
    unit: Unit | None
    name: str
    where: str
    priority: tuple[int, int]
    linear: tuple[float, float] | None = None
    mapping: tuple[tuple[Any, Any], ...] | None = None
    suppress: bool = False


class Reader:
    """One reading of a package (``read()`` gives the System, the Experiment, warnings)."""

    def __init__(self, package: Package) -> None:
        self.package = package
        self.warnings: list[str] = []
        self.names: dict[str, str] = {}  # flattened instance name -> where
        self.nodes: dict[Key, Connector] = {}
        self.owners: dict[Key, Node] = {}
        self.legs: dict[Key, list[Leg]] = defaultdict(list)
        self.inbound: dict[Key, list[Leg]] = defaultdict(list)
        self.annotations: dict[str, list[str]] = defaultdict(list)
        self.documents: list[Document] = []
        self.fed: set[tuple[str, str]] = set()  # FMU inputs a connection feeds
        self.root_doc_name = ""
        self.order = 0
        self.components: list[Node] = []

    # --- documents -----------------------------------------------------------------------------
    def document(self, path: Path, root_tag: str) -> Document:
        doc = parse(path, self.package.name(path))
        check_document(doc, root_tag)
        self.documents.append(doc)
        return doc

    def referenced(self, doc: Document, el: Element, root_tag: str, kind: str,
                   inline_tag: str, inline_parent: Element | None) -> tuple[Document, Element]:
        """The document an element refers to by ``source``, or its inline content."""
        source = el.get("source")
        inline = child(inline_parent, inline_tag) if inline_parent is not None else None
        if source is not None and inline is not None:
            raise doc.error(el, f"has both source={source!r} and an inline {inline_tag}")
        if source is None:
            if inline is None:
                raise doc.error(el, f"has neither a source nor an inline {inline_tag}")
            return doc, inline
        if el.get("sourceBase", "SSD") == "component":
            raise doc.error(el, f"sourceBase=\"component\" (a {kind} inside the component's "
                                f"FMU) is not supported: put the file in the package")
        path = self.package.resolve(source, doc.path, doc.where(el))
        sub = self.document(path, root_tag)
        return sub, sub.root

    # --- reading -----------------------------------------------------------------------------
    def read(self) -> tuple[System, Experiment]:
        doc = self.document(self.package.ssd, "ssd:SystemStructureDescription")
        self.root_doc_name = doc.display
        units = Units.read(doc, child(doc.root, "ssd:Units"))
        sys_el = child(doc.root, "ssd:System")
        assert sys_el is not None
        root = self.system(doc, sys_el, (), None, units)
        self.connect(root)
        connections = self.flows()
        parameters = self.parameters(root)
        experiment = self.experiment(doc, root)
        self.annotations_of(doc, doc.root)
        instances = tuple(Instance(c.name, self.fmu_name(c), parameters.get(c.name, {}),
                                   self.instance_step(c), interface=c.interface)
                          for c in self.components)
        system = System(instances, tuple(connections), self.fmu_dir())
        self.report(units)
        try:
            system.validate()
        except TopologyError as exc:
            raise TopologyError(f"{doc.display}: {self.package.shown(str(exc))}") from None
        return system, experiment

    def system(self, doc: Document, el: Element, path: tuple[str, ...], parent: Node | None,
               units: Units) -> Node:
        node = Node("system", path, el, doc, units, parent=parent)
        node.connectors = self.connectors(doc, el, units)
        self.annotations_of(doc, el, (OMS_ANNOTATION,) if not path else ())
        for sd in listed(el, "ssd:SignalDictionaries", "ssd:SignalDictionary"):
            self.dictionary(doc, node, sd)
        elements = child(el, "ssd:Elements")
        for e in list(elements) if elements is not None else []:
            name = str(e.get("name"))
            if name in node.elements:
                raise doc.error(e, f"a second element named {name!r} in {describe(el)} (the "
                                   f"first at line {node.elements[name].el.sourceline})")
            tag = qname(e)
            if tag == "ssd:System":
                node.elements[name] = self.system(doc, e, path + (name,), node, units)
            elif tag == "ssd:Component":
                node.elements[name] = self.component(doc, e, path + (name,), node, units)
            else:
                node.elements[name] = self.reference(doc, e, path + (name,), node, units)
        return node

    def connectors(self, doc: Document, el: Element, units: Units) -> dict[str, Connector]:
        out: dict[str, Connector] = {}
        for c in listed(el, "ssd:Connectors", "ssd:Connector"):
            name = str(c.get("name"))
            if name in out:
                raise doc.error(c, f"a second connector named {name!r} (the first at line "
                                   f"{out[name].el.sourceline})")
            out[name] = self.connector(doc, c, units)
        return out

    def connector(self, doc: Document, c: Element, units: Units) -> Connector:
        type_el = next((t for t in c if qname(t).startswith("ssc:")
                        and qname(t)[4:] in _TYPE_OF), None)
        type_ = _TYPE_OF[qname(type_el)[4:]] if type_el is not None else None
        unit = type_el.get("unit") if type_el is not None else None
        self.annotations_of(doc, c)
        connector = Connector(str(c.get("name")), str(c.get("kind", "unspecified")), type_,
                              unit, c, doc, units)
        connector.resolved_unit()  # an unknown unit is reported even if nothing uses it
        return connector

    def component(self, doc: Document, el: Element, path: tuple[str, ...], parent: Node,
                  units: Units) -> Node:
        node = Node("component", path, el, doc, units, parent=parent)
        ctype = el.get("type", FMU_TYPE)
        if ctype != FMU_TYPE:
            raise doc.error(el, f"type {ctype!r}: only FMU components ({FMU_TYPE}) are read "
                                f"(a component that is another SSD or SSP: put its system "
                                f"inline as an ssd:System element)")
        node.interface = _implementation(doc, el)
        source = el.get("source")
        if source is None:
            raise doc.error(el, "has no source (a component without an implementation "
                                "cannot run)")
        name = ".".join(path)
        if name in self.names:
            raise doc.error(el, f"flattens to instance name {name!r}, which "
                                f"{self.names[name]} has too")
        self.names[name] = doc.where(el)
        node.fmu = self.package.resolve(source, doc.path, doc.where(el))
        try:
            node.md = model_description(node.fmu)
        except TopologyError as exc:
            raise doc.error(el, self.package.shown(str(exc))) from None
        except Exception as exc:  # noqa: BLE001 - a broken FMU, whatever fmpy raises
            raise doc.error(el, f"cannot read the FMU {source!r}: {exc}") from None
        node.variables = {v.name: v for v in node.md.modelVariables}
        node.connectors = self.connectors(doc, el, units)
        for c in node.connectors.values():
            self.check_connector(node, c)
        self.annotations_of(doc, el, (STEP_ANNOTATION, OSP_ANNOTATION))
        self.components.append(node)
        return node

    def check_connector(self, comp: Node, c: Connector) -> None:
        """A component's connector names an FMU variable of a matching kind, type and unit."""
        v = comp.variables.get(c.name)
        if v is None:
            raise c.doc.error(c.el, f"the FMU {comp.fmu.name if comp.fmu else ''} has no "
                                    f"variable {c.name!r}")
        causality = str(v.causality)
        matches = (c.kind == "unspecified" or c.kind == causality
                   or (c.kind == "constant" and v.variability == "constant"))
        if not matches:
            raise c.doc.error(c.el, f"kind {c.kind!r} but the FMU variable is a {causality}")
        if c.type is not None and c.type != v.type:
            raise c.doc.error(c.el, f"declares {c.type} but the FMU variable is {v.type}")
        if c.type == "Real" and c.unit is not None:
            fmu_unit = comp.units.resolve(unit_name(v), c.doc.where(c.el), comp.md)
            try:
                _convert(fmu_unit, c.resolved_unit(), False, "")
            except TopologyError as exc:
                raise c.doc.error(c.el, f"unit {c.unit!r} against the FMU variable's "
                                        f"{unit_name(v)!r}: {exc}") from None

    def reference(self, doc: Document, el: Element, path: tuple[str, ...], parent: Node,
                  units: Units) -> Node:
        node = Node("reference", path, el, doc, units, parent=parent)
        node.connectors = self.connectors(doc, el, units)
        name = str(el.get("dictionary"))
        owner: Node | None = parent
        while owner is not None and name not in owner.dictionaries:
            owner = owner.parent
        if owner is None:
            raise doc.error(el, f"no signal dictionary named {name!r} in this system or the "
                                f"systems around it")
        entries = owner.dictionaries[name]
        node.entries = (owner.path + (name,), entries)
        for c in node.connectors.values():
            entry = entries.get(c.name)
            if entry is None:
                raise doc.error(c.el, f"signal dictionary {name!r} has no entry {c.name!r}")
            if c.type is not None and entry.type is not None and c.type != entry.type:
                raise doc.error(c.el, f"declares {c.type} but the dictionary entry is "
                                      f"{entry.type}")
            try:
                _convert(entry.resolved_unit(), c.resolved_unit(), False, "")
            except TopologyError as exc:
                raise doc.error(c.el, f"unit {c.unit!r} against the dictionary entry's "
                                      f"{entry.unit!r}: {exc}") from None
        self.annotations_of(doc, el)
        return node

    def dictionary(self, doc: Document, system: Node, sd: Element) -> None:
        name = str(sd.get("name"))
        if name in system.dictionaries:
            raise doc.error(sd, f"a second signal dictionary named {name!r}")
        if sd.get("type", SIGNAL_DICTIONARY_TYPE) != SIGNAL_DICTIONARY_TYPE:
            raise doc.error(sd, f"type {sd.get('type')!r} is not {SIGNAL_DICTIONARY_TYPE}")
        sdoc, root = self.referenced(doc, sd, "ssb:SignalDictionary", "signal dictionary",
                                     "ssb:SignalDictionary", sd)
        units = Units.read(sdoc, child(root, "ssb:Units"), system.units)
        entries: dict[str, Connector] = {}
        for e in children(root, "ssb:DictionaryEntry"):
            ename = str(e.get("name"))
            if ename in entries:
                raise sdoc.error(e, f"a second entry named {ename!r}")
            entries[ename] = self.connector(sdoc, e, units)
        system.dictionaries[name] = entries

    # --- connections -------------------------------------------------------------------------
    def key(self, system: Node, element: str | None, connector: str, conn: Element
            ) -> tuple[Key, str | None]:
        """The node a connection end names and its role there (``send``, ``receive`` or
        None for a signal dictionary entry, whose direction follows the other end)."""
        doc = system.doc
        if element is None:
            c = system.connectors.get(connector)
            if c is None:
                raise doc.error(conn, f"{describe(system.el)} has no connector {connector!r}")
            k: Key = ("s", system.path, connector)
            self.nodes[k], self.owners[k] = c, system
            role = ("send" if c.kind in _RECEIVES else "receive" if c.kind in _SENDS
                    else None)
            return k, role
        e = system.elements.get(element)
        if e is None:
            raise doc.error(conn, f"no element named {element!r} in {describe(system.el)}")
        c = e.connectors.get(connector)
        if c is None:
            raise doc.error(conn, f"{describe(e.el)} has no connector {connector!r}")
        if e.kind == "reference":
            assert e.entries is not None
            k = ("e", e.entries[0], connector)
            self.nodes[k], self.owners[k] = e.entries[1][connector], e
            return k, None
        k = ("c" if e.kind == "component" else "s", e.path, connector)
        self.nodes[k], self.owners[k] = c, e
        kind = c.kind
        if kind == "unspecified" and e.kind == "component":
            kind = str(e.variables[connector].causality)
        role = "receive" if kind in _RECEIVES else "send" if kind in _SENDS else None
        return k, role

    def connect(self, system: Node) -> None:
        """Every connection of ``system`` and of the systems inside it, as directed legs.
        An end without an element, or with ``startElement=""`` / ``endElement=""`` (how
        OMSimulator writes it), is a connector of ``system`` itself."""
        doc = system.doc
        for conn in listed(system.el, "ssd:Connections", "ssd:Connection"):
            self.order += 1
            a, ra = self.key(system, conn.get("startElement") or None,
                             str(conn.get("startConnector")), conn)
            b, rb = self.key(system, conn.get("endElement") or None,
                             str(conn.get("endConnector")), conn)
            if ra is None and rb is None:
                raise doc.error(conn, "joins two signal dictionary entries: which way the data "
                                      "flows cannot be told")
            if ra is None:
                ra = "send" if rb == "receive" else "receive"
            if rb is None:
                rb = "send" if ra == "receive" else "receive"
            if ra == rb:
                raise doc.error(conn, f"joins two connectors that both {ra} data (not an "
                                      f"allowed SSP connection)")
            src, dst = (a, b) if ra == "send" else (b, a)
            leg = self.leg(doc, conn, dst)
            self.legs[src].append(leg)
            self.inbound[dst].append(leg)
            if len(self.inbound[dst]) > 1:
                first = self.inbound[dst][0]
                raise doc.error(conn, f"feeds {self._name(dst)}, which {describe(first.el)} "
                                      f"({first.doc.display}:{first.el.sourceline}) feeds "
                                      f"already")
            self.annotations_of(doc, conn)
        for e in system.elements.values():
            if e.kind == "system":
                self.connect(e)

    def _name(self, k: Key) -> str:
        kind, path, name = k
        owner = ".".join(path)
        what = {"c": "connector", "s": "system connector", "e": "signal dictionary entry"}
        return f"{what[kind]} {owner + '.' if owner else ''}{name}"

    def leg(self, doc: Document, conn: Element, target: Key) -> Leg:
        factor, offset = 1.0, 0.0
        mapping: tuple[tuple[Any, Any], ...] | None = None
        mtype: str | None = None
        for t in conn:
            tag = qname(t)
            if tag == "ssc:LinearTransformation":
                factor = attr_float(doc, t, "factor", 1.0)
                offset = attr_float(doc, t, "offset", 0.0)
                if not (math.isfinite(factor) and math.isfinite(offset)):
                    raise doc.error(t, "factor and offset must be finite")
            elif tag in ("ssc:BooleanMappingTransformation", "ssc:IntegerMappingTransformation"):
                mtype = "Boolean" if tag.startswith("ssc:Boolean") else "Integer"
                mapping = _map_entries(doc, t, mtype)
            elif tag == "ssc:EnumerationMappingTransformation":
                raise doc.error(t, "enumeration signals are not exchanged by this master "
                                   "(connections carry Real, Integer, Boolean)")
        return Leg(target, factor, offset, mapping, mtype,
                   attr_bool(doc, conn, "suppressUnitConversion", False), conn, doc,
                   self.order)

    def flows(self) -> list[Connection]:
        """One Connection per path from an FMU output to an FMU input."""
        out: list[tuple[int, Connection]] = []
        unfed = sorted(k[2] for k, legs in self.legs.items()
                       if k[0] == "s" and not k[1] and legs and self.nodes[k].kind == "input")
        if unfed:
            self.warnings.append(f"{self.root_doc_name}: inputs of the root system that feed "
                                 f"elements but have no source here (what they feed keeps "
                                 f"its start value, or the value bound to the input): "
                                 f"{', '.join(unfed)}")
        for k, legs in list(self.legs.items()):
            if k[0] != "c" or not legs:
                continue
            comp = self.owners[k]
            var = comp.variables[k[2]]
            if var.causality != "output":
                raise legs[0].doc.error(legs[0].el, f"{comp.name}.{var.name} is a "
                                                    f"{var.causality}: only FMU outputs send "
                                                    f"signals here")
            c = self.nodes[k]
            where = c.doc.where(c.el)
            unit = comp.units.resolve(unit_name(var), where, comp.md)
            f, unit = _convert(unit, c.resolved_unit(), False, where)
            state = _Signal(f, 1.0, 0.0, unit, None, str(var.type))
            self.follow(comp, var, k, state, out, set())
        return [c for _, c in sorted(out, key=lambda x: x[0])]

    def follow(self, comp: Node, var: ModelVariable, k: Key, state: _Signal,
               out: list[tuple[int, Connection]], seen: set[Key]) -> None:
        for leg in self.legs.get(k, []):
            t = leg.target
            if t in seen:
                raise leg.doc.error(leg.el, f"closes a loop of pass-through connectors at "
                                            f"{self._name(t)}")
            node = self.nodes[t]
            where = leg.doc.where(leg.el)
            s = state.through(leg, node, where)
            if t[0] != "c":
                self.follow(comp, var, t, s, out, seen | {t})
                continue
            target = self.owners[t]
            tvar = target.variables[t[2]]
            if tvar.causality != "input":
                raise leg.doc.error(leg.el, f"data from output {comp.name}.{var.name} reaches "
                                            f"{target.name}.{tvar.name}, a {tvar.causality} "
                                            f"(only inputs receive signals here)")
            out.append((leg.order, s.connection(comp, var, target, tvar, where)))
            self.fed.add((target.name, tvar.name))

    # --- parameters --------------------------------------------------------------------------
    def parameters(self, root: Node) -> dict[str, dict[str, Any]]:
        """Every instance's parameter values, from all bindings, by precedence."""
        chosen: dict[tuple[str, str], tuple[tuple[int, int], Any]] = {}
        ignored: list[str] = []

        def assign(comp: Node, name: str, value: Value) -> None:
            var = comp.variables[name]
            if var.causality == "input" and (comp.name, name) in self.fed:
                return  # a start value the connection overrides
            final = _parameter(comp, var, value)
            key = (comp.name, name)
            if final is _SKIP:
                return
            if key not in chosen or value.priority >= chosen[key][0]:
                chosen[key] = (value.priority, final)

        for node, binding, index in self.bindings(root):
            for value in self.binding_values(node, binding, index):
                targets = _resolve_name(node, value.name)
                if not targets:
                    ignored.append(f"{value.name} ({value.where})")
                for owner, name in targets:
                    if owner.kind == "component":
                        assign(owner, name, value)
                    else:
                        self.propagate(owner, name, value, assign)
        if ignored:
            self.warnings.append("parameter values that match no parameter, ignored (SSP "
                                 "applies a value only where its name matches): "
                                 + "; ".join(ignored))
        out: dict[str, dict[str, Any]] = defaultdict(dict)
        for (inst, name), (_, v) in chosen.items():
            out[inst][name] = v
        return out

    def bindings(self, node: Node) -> list[tuple[Node, Element, int]]:
        """(element, ssd:ParameterBinding, index) of every binding in the tree."""
        found = []
        for i, b in enumerate(listed(node.el, "ssd:ParameterBindings", "ssd:ParameterBinding")):
            found.append((node, b, i))
        for e in node.elements.values():
            found += self.bindings(e)
        return found

    def binding_values(self, node: Node, b: Element, index: int) -> list[Value]:
        doc = node.doc
        if b.get("type", PARAMETER_SET_TYPE) != PARAMETER_SET_TYPE:
            raise doc.error(b, f"type {b.get('type')!r}: only SSP parameter sets "
                               f"({PARAMETER_SET_TYPE}) are read")
        sdoc, ps = self.referenced(doc, b, "ssv:ParameterSet", "parameter set",
                                   "ssv:ParameterSet", child(b, "ssd:ParameterValues"))
        units = Units.read(sdoc, child(ps, "ssv:Units"), node.units)
        priority = (-len(node.path), index)
        prefix = b.get("prefix", "")
        values: dict[str, Value] = {}
        for p in listed(ps, "ssv:Parameters", "ssv:Parameter"):
            name = prefix + str(p.get("name"))
            if name in values:
                raise sdoc.error(p, f"parameter {name!r} appears twice in the set")
            values[name] = _value(sdoc, p, name, units, priority)
        pm = child(b, "ssd:ParameterMapping")
        if pm is None:
            return list(values.values())
        if pm.get("type", PARAMETER_MAPPING_TYPE) != PARAMETER_MAPPING_TYPE:
            raise doc.error(pm, f"type {pm.get('type')!r}: only SSP parameter mappings "
                                f"({PARAMETER_MAPPING_TYPE}) are read")
        mdoc, mroot = self.referenced(doc, pm, "ssm:ParameterMapping", "parameter mapping",
                                      "ssm:ParameterMapping", pm)
        mapped = []
        for entry in children(mroot, "ssm:MappingEntry"):
            source = str(entry.get("source"))
            if source not in values:
                self.warnings.append(f"{mdoc.where(entry)}: the parameter set has no "
                                     f"{source!r}: entry ignored")
                continue
            v = values[source]
            suppress = attr_bool(mdoc, entry, "suppressUnitConversion", False)
            v = Value(v.type, v.value, v.unit, str(entry.get("target")),
                      f"{v.where} (mapped by {mdoc.where(entry)})", v.priority,
                      suppress=suppress)
            for t in entry:
                tag = qname(t)
                if tag == "ssc:LinearTransformation":
                    v.linear = (attr_float(mdoc, t, "factor", 1.0),
                                attr_float(mdoc, t, "offset", 0.0))
                    if v.type not in ("Real", "Integer"):
                        raise mdoc.error(t, f"a linear transformation of {v.type} value "
                                            f"{source!r}")
                elif tag.endswith("MappingTransformation"):
                    mtype = tag[4:-len("MappingTransformation")]
                    if mtype != v.type and not (mtype == "Enumeration" and v.type == "Integer"):
                        raise mdoc.error(t, f"maps {mtype} values but {source!r} is {v.type}")
                    v.mapping = _map_entries(mdoc, t, mtype)
            mapped.append(v)
        return mapped

    def propagate(self, system: Node, connector: str, value: Value,
                  assign: Callable[[Node, str, Value], None]) -> None:
        """A value bound to a system connector flows along its connections."""
        start: Key = ("s", system.path, connector)
        c = system.connectors[connector]
        value = _at(value, c.resolved_unit(), c.type, c.doc.where(c.el))
        stack = [(start, value)]
        while stack:
            k, v = stack.pop()
            for leg in self.legs.get(k, []):
                node = self.nodes[leg.target]
                nv = _through(v, leg, node.resolved_unit(), node.type, leg.doc.where(leg.el))
                if leg.target[0] == "c":
                    assign(self.owners[leg.target], leg.target[2], nv)
                else:
                    stack.append((leg.target, nv))

    # --- experiment and annotations ----------------------------------------------------------
    def experiment(self, doc: Document, root: Node) -> Experiment:
        de = child(doc.root, "ssd:DefaultExperiment")
        start, stop = 0.0, None
        steps: list[tuple[str, float]] = []
        if de is not None:
            start = attr_float(doc, de, "startTime", 0.0)
            stop = attr_float(doc, de, "stopTime", math.nan) if de.get("stopTime") else None
            for ann in self.annotation_list(de):
                t = ann.get("type")
                if t == STEP_ANNOTATION:
                    steps += [(STEP_ANNOTATION, self.step_value(doc, s, "value"))
                              for s in ann.iter(q("fcs", "StepSize"))]
                elif t == OSP_ANNOTATION:
                    steps += [(OSP_ANNOTATION, self.step_value(doc, s, "baseStepSize"))
                              for s in ann.iter("{*}FixedStepAlgorithm")]
        for ann in self.annotation_list(root.el):
            if ann.get("type") == OMS_ANNOTATION:
                steps += [(OMS_ANNOTATION, self.step_value(doc, s, "stepSize"))
                          for s in ann.iter("{*}FixedStepMaster")]
        if de is not None:
            self.annotations_of(doc, de, (STEP_ANNOTATION, OSP_ANNOTATION))
        steps.sort(key=lambda s: _STEP_SOURCES.index(s[0]))  # this project's first
        step = steps[0][1] if steps else None
        others = [f"{src} {value!r} s" for src, value in steps[1:] if value != step]
        if others:
            self.warnings.append(f"{doc.display}: step {step!r} s from the {steps[0][0]} "
                                 f"annotation; other annotations say " + ", ".join(others))
        return Experiment(start, stop, step, str(doc.root.get("version", "1.0")))

    def step_value(self, doc: Document, el: Element, name: str) -> float:
        if el.get(name) is None:
            raise doc.error(el, f"attribute {name!r} is required")
        value = to_float(doc, el, name, str(el.get(name)))
        if not (math.isfinite(value) and value > 0):
            raise doc.error(el, f"{name}={el.get(name)!r} is not a positive step")
        return value

    def instance_step(self, comp: Node) -> float | None:
        found: list[tuple[str, float]] = []
        for ann in self.annotation_list(comp.el):
            if ann.get("type") == STEP_ANNOTATION:
                found += [(STEP_ANNOTATION, self.step_value(comp.doc, s, "value"))
                          for s in ann.iter(q("fcs", "StepSize"))]
            elif ann.get("type") == OSP_ANNOTATION:
                found += [(OSP_ANNOTATION, self.step_value(comp.doc, s, "value"))
                          for s in ann.iter("{*}StepSizeHint")]
        found.sort(key=lambda s: _STEP_SOURCES.index(s[0]))
        return found[0][1] if found else None

    @staticmethod
    def annotation_list(el: Element) -> list[Element]:
        return listed(el, "ssd:Annotations", "ssc:Annotation")

    def annotations_of(self, doc: Document, el: Element, understood: tuple[str, ...] = ()
                       ) -> None:
        """Record the annotation types of ``el`` that this reader does not use there."""
        for ann in self.annotation_list(el):
            t = str(ann.get("type"))
            if t not in understood:
                self.annotations[t].append(describe(el))

    # --- the result --------------------------------------------------------------------------
    def fmu_name(self, comp: Node) -> str:
        assert comp.fmu is not None
        if self._common_dir() is not None:
            return comp.fmu.stem
        return str(comp.fmu)

    def _common_dir(self) -> Path | None:
        dirs = {c.fmu.parent for c in self.components if c.fmu is not None}
        suffixes = {c.fmu.suffix for c in self.components if c.fmu is not None}
        return dirs.pop() if len(dirs) == 1 and suffixes == {".fmu"} else None

    def fmu_dir(self) -> Path:
        return self._common_dir() or self.package.root / "resources"

    def report(self, units: Units) -> None:
        """One warning each: unknown units, annotations not understood, ignored content."""
        if units.unknown:
            self.warnings.append(
                "units defined nowhere in the package or the FMUs and unknown to the unit "
                "parser, left out of the unit check (not guessed): " + "; ".join(
                    f"{u!r} ({', '.join(sorted(set(w))[:3])}"
                    f"{', ...' if len(set(w)) > 3 else ''})" for u, w in units.unknown.items()))
        if self.annotations:
            self.warnings.append("annotations not understood, ignored: " + "; ".join(
                f"{t!r} on {', '.join(sorted(set(p))[:3])}" for t, p in self.annotations.items()))
        for d in self.documents:
            if d.ignored:
                self.warnings.append(f"{d.display}: ignored (meta data and signatures are "
                                     f"not read): {', '.join(sorted(set(d.ignored)))}")
        for w in self.warnings:
            LOG.warning(w)


# --- signals ------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Signal:
    """What a data path has done to a value so far: value = gain * (conv * source) + bias,
    in unit ``unit``; or a value ``mapping``; the signal's type."""

    conv: float
    gain: float
    bias: float
    unit: Unit | None
    mapping: tuple[tuple[Any, Any], ...] | None
    type: str

    def through(self, leg: Leg, node: Connector, where: str) -> _Signal:
        """After ``leg`` and the connector it ends at."""
        type_ = self.type
        if node.type is not None and node.type != type_:
            if not (type_ == "Integer" and node.type == "Real"):
                raise leg.doc.error(leg.el, f"a {type_} signal reaches {node.type} connector "
                                            f"{node.name!r}")
            type_ = "Real"
        mapping = self.mapping
        if leg.mapping is not None:
            if leg.mapping_type != type_:
                raise leg.doc.error(leg.el, f"a {leg.mapping_type} mapping on a {type_} "
                                            f"signal")
            mapping = _compose(mapping, leg.mapping)
        c, unit = _convert(self.unit, node.resolved_unit(), leg.suppress, where)
        conv, bias = self.conv * c, self.bias * c if c != 1.0 else self.bias
        gain = self.gain * leg.factor if leg.factor != 1.0 else self.gain
        bias = leg.factor * bias + leg.offset if (leg.factor, leg.offset) != (1.0, 0.0) \
            else bias
        return _Signal(conv, gain, bias, unit, mapping, type_)

    def connection(self, comp: Node, var: ModelVariable, target: Node, tvar: ModelVariable,
                   where: str) -> Connection:
        """The flat Connection: the last leg into the FMU variable, and what ``validate``
        will convert itself taken out of the factor."""
        c, _ = _convert(self.unit, target.units.resolve(unit_name(tvar), where, target.md),
                        False, where)
        conv = self.conv * c
        factor = self.gain
        if tvar.type == "Real" and var.type in ("Real", "Integer"):
            assert comp.md is not None and target.md is not None
            try:
                own = check_connection(comp.md, var, target.md, tvar, where).conversion.factor
            except TopologyError as exc:
                raise TopologyError(f"{where}: {exc}") from None
            if conv != own:
                factor = self.gain * (conv / own)
        mapping = tuple((int(a), int(b)) for a, b in self.mapping) if self.mapping else ()
        return Connection(f"{comp.name}.{var.name}", f"{target.name}.{tvar.name}", factor,
                          self.bias, mapping)


def _compose(first: tuple[tuple[Any, Any], ...] | None, second: tuple[tuple[Any, Any], ...]
             ) -> tuple[tuple[Any, Any], ...]:
    """The value map of ``first`` then ``second`` (a value not in a map passes unchanged)."""
    if not first:
        return second
    a, b = dict(first), dict(second)
    keys = list(a) + [k for k in b if k not in a]
    return tuple((k, b.get(a.get(k, k), a.get(k, k))) for k in keys)


def _map_entries(doc: Document, t: Element, mtype: str) -> tuple[tuple[Any, Any], ...]:
    entries = []
    for e in children(t, "ssc:MapEntry"):
        pair: list[Any] = []
        for name in ("source", "target"):
            text = str(e.get(name))
            if mtype == "Boolean":
                pair.append(int(to_bool(doc, e, name, text)))
            elif mtype == "Integer":
                try:
                    pair.append(int(text.strip()))
                except ValueError:
                    raise doc.error(e, f"{name}={text!r} is not an integer") from None
            else:
                pair.append(text)
        entries.append((pair[0], pair[1]))
    sources = [s for s, _ in entries]
    if len(set(sources)) != len(sources):
        raise doc.error(t, "maps one source value twice")
    return tuple(entries)


# --- parameter values ---------------------------------------------------------------------
_SKIP = object()  # a start value equal to the FMU's own: nothing to set


def _value(doc: Document, p: Element, name: str, units: Units, priority: tuple[int, int]
           ) -> Value:
    """One ssv:Parameter."""
    t = next(iter(p))
    tag = qname(t).split(":")[1]
    type_ = _TYPE_OF.get(tag)
    where = doc.where(p)
    text = t.get("value")
    if type_ is None:
        raise doc.error(p, f"{tag} values are not supported")
    if type_ == "Real":
        return Value("Real", to_float(doc, t, "value", str(text)), units.resolve(
            t.get("unit"), where), name, where, priority)
    if type_ == "Integer":
        try:
            return Value("Integer", int(str(text).strip()), None, name, where, priority)
        except ValueError:
            raise doc.error(t, f"value={text!r} is not an integer") from None
    if type_ == "Boolean":
        return Value("Boolean", to_bool(doc, t, "value", str(text)), None, name, where,
                     priority)
    if text is None:
        raise doc.error(t, "attribute 'value' is required")
    return Value(type_, str(text), None, name, where, priority)


def _at(value: Value, unit: Unit | None, type_: str | None, where: str) -> Value:
    """``value`` arriving at a connector of ``unit``: converted, then its pending mapping
    transformation applied."""
    v, vunit = value.value, value.unit
    if value.type == "Real" and (type_ in ("Real", None)):
        c, vunit = _convert(vunit, unit, value.suppress, f"{where}: parameter {value.name!r}")
        if c != 1.0:
            v = c * v
    if value.linear is not None:
        f, o = value.linear
        v = f * v + o
        if value.type == "Integer" and v != math.floor(v):
            raise TopologyError(f"{where}: parameter {value.name!r}: the linear "
                                f"transformation gives {v!r}, not a whole number")
    if value.mapping is not None:
        v = dict(value.mapping).get(v, v)
    return Value(value.type, v, vunit, value.name, value.where, value.priority)


def _through(value: Value, leg: Leg, unit: Unit | None, type_: str | None, where: str
             ) -> Value:
    """A value carried by one connection leg to a connector of ``unit``."""
    v, vunit = value.value, value.unit
    if value.type == "Real" and type_ in ("Real", None):
        c, vunit = _convert(vunit, unit, leg.suppress, where)
        if c != 1.0:
            v = c * v
    if (leg.factor, leg.offset) != (1.0, 0.0):
        v = leg.factor * v + leg.offset
    if leg.mapping is not None:
        v = dict(leg.mapping).get(int(v), v)
    return Value(value.type, v, vunit, value.name, value.where, value.priority)


def _parameter(comp: Node, var: ModelVariable, value: Value) -> Any:
    """The value to set for FMU parameter or input ``var``, converted to its unit and type;
    _SKIP for another variable's value that equals its start (nothing to set).
    TopologyError naming parameter and file otherwise."""
    where = f"{value.where}: parameter {value.name!r} -> {comp.name}.{var.name}"
    ftype = str(var.type)
    allowed = {"Real": ("Real", "Integer"), "Integer": ("Integer",), "Boolean": ("Boolean",),
               "String": ("String",), "Enumeration": ("Enumeration", "Integer")}
    if value.type not in allowed.get(ftype, ()):
        raise TopologyError(f"{where}: a {value.type} value for a {ftype} variable")
    unit = comp.units.resolve(unit_name(var), where, comp.md) if ftype == "Real" else None
    final = _at(value, unit, ftype, where).value
    if ftype == "Real":
        final = float(final)
    elif ftype == "Boolean":
        final = bool(final)
    elif ftype == "Enumeration" and isinstance(final, str):
        items = var.declaredType.items if var.declaredType is not None else []
        match = [i for i in items if i.name == final]
        if match:
            final = int(str(match[0].value))
        else:
            try:
                final = int(final)
            except ValueError:
                raise TopologyError(f"{where}: {final!r} is not an item of "
                                    f"{var.declaredType.name if var.declaredType else ftype}"
                                    ) from None
    if var.causality not in ("parameter", "input"):
        if _equals_start(var, final):
            return _SKIP
        raise TopologyError(f"{where}: {var.name!r} is a {var.causality} "
                            f"({var.variability}), not a parameter this master can set")
    return final


def _equals_start(var: ModelVariable, value: Any) -> bool:
    if var.start is None:
        return False
    start = str(var.start)
    try:
        if var.type == "Real":
            return float(start) == float(value)
        if var.type in ("Integer", "Enumeration"):
            return int(start) == int(value)
        if var.type == "Boolean":
            return (start in ("true", "1")) == bool(value)
    except (TypeError, ValueError):
        return False
    return start == value


def _resolve_name(node: Node, name: str) -> list[tuple[Node, str]]:
    """Where a hierarchical parameter name lands inside ``node``: FMU variables of
    components and connectors of systems (every match, as SSP's "punning" says)."""
    if node.kind == "component":
        return [(node, name)] if name in node.variables else []
    found: list[tuple[Node, str]] = []
    if node.kind == "system" and name in node.connectors:
        found.append((node, name))
    for ename, e in node.elements.items():
        if name.startswith(ename + ".") and e.kind != "reference":
            found += _resolve_name(e, name[len(ename) + 1:])
    return found
