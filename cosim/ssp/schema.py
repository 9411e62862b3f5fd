"""The SSP documents' structure, checked by this package's own rules (no schema files).

SSP 1.0 and 2.0 (modelica/ssp-standard) share the namespaces ``http://ssp-standard.org/SSP1/
...`` and differ in what they allow: 2.0 accepts ``version="2.0"`` and adds FMI 3.0 types
(``Float32``, ``Int8`` ... ``UInt64``, ``Binary``), arrays (``Dimension``, connection
indices), clocks, structural parameters, ``constant``/``local``/``unspecified`` connector
kinds, scheduled execution, meta data and signatures. ``check_document`` walks a parsed
SSD, SSV, SSM or SSB and raises a ``TopologyError`` naming the file, the line and the
element for an element where it does not belong, a missing or malformed attribute, or a
feature this master does not run (named, with the reason). ``Float64`` is read as ``Real``
(the same double); meta data and signatures are ignored.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from ..errors import TopologyError

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
    "osp": "https://opensimulationplatform.com/xsd/OspConfiguration",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
    "fcs": "https://frictioncosim.org/ssp",
}
PREFIX = {uri: p for p, uri in NS.items()}
VERSIONS = ("1.0", "2.0")
Element = etree._Element


def q(prefix: str, tag: str) -> str:
    """``{namespace}tag`` for ``prefix:tag``."""
    return f"{{{NS[prefix]}}}{tag}"


def qname(el: Element) -> str:
    """``prefix:tag`` of an element (its namespace URI if the namespace is not SSP's)."""
    name = etree.QName(el)
    prefix = PREFIX.get(name.namespace or "")
    if prefix is None:
        return f"{{{name.namespace}}}{name.localname}" if name.namespace else name.localname
    return f"{prefix}:{name.localname}"


def describe(el: Element) -> str:
    """The element as a reader finds it: ``ssd:Component 'motor'``, ``ssd:Connection a.x ->
    b.u``, ``ssd:Connector 'tau' of 'motor'``."""
    tag = qname(el)
    if tag in ("ssd:Connection", "ssm:MappingEntry"):
        if tag == "ssm:MappingEntry":
            return f"{tag} {el.get('source')!r} -> {el.get('target')!r}"
        start = ".".join(x for x in (el.get("startElement"), el.get("startConnector")) if x)
        end = ".".join(x for x in (el.get("endElement"), el.get("endConnector")) if x)
        return f"{tag} {start} -> {end}"
    name = el.get("name")
    if name is None:
        return tag
    if tag == "ssd:Connector":
        owner = el.getparent()
        owner = owner.getparent() if owner is not None else None
        if owner is not None and owner.get("name") is not None:
            return f"{tag} {name!r} of {owner.get('name')!r}"
    return f"{tag} {name!r}"


@dataclass
class Document:
    """One parsed file of a package: its root element and its name in messages."""

    root: Element
    path: Path
    display: str
    ignored: list[str] = field(default_factory=list)  # ignored content, for one warning

    def where(self, el: Element) -> str:
        """``file:line: element`` for messages."""
        return f"{self.display}:{el.sourceline}: {describe(el)}"

    def error(self, el: Element, message: str) -> TopologyError:
        return TopologyError(f"{self.where(el)}: {message}")


_PARSER = etree.XMLParser(resolve_entities=False, no_network=True, remove_comments=True,
                          remove_pis=True, huge_tree=False)


def parse(path: Path, display: str) -> Document:
    """Parse an XML file of a package (no entities, no network); TopologyError if it is not
    well-formed."""
    try:
        tree = etree.parse(str(path), _PARSER)
    except etree.XMLSyntaxError as exc:
        raise TopologyError(f"{display}: not well-formed XML: {exc}") from None
    except OSError as exc:
        raise TopologyError(f"{display}: cannot read: {exc}") from None
    return Document(tree.getroot(), path, display)


# --- the structure -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Spec:
    """What an element may hold: required and typed attributes, allowed children with
    (min, max) counts (None: content not checked), and ``one_of`` groups of children of
    which at most one may appear (``exactly_one``: exactly one)."""

    required: tuple[str, ...] = ()
    attrs: dict[str, object] = field(default_factory=dict)
    children: dict[str, tuple[int, int | None]] | None = field(default_factory=dict)
    one_of: tuple[str, ...] = ()
    exactly_one: bool = False


N = None  # unbounded
KINDS = ("input", "output", "parameter", "calculatedParameter", "structuralParameter",
         "constant", "local", "inout", "unspecified")
_FMI3_INTS = ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")
TYPES = ("Real", "Float64", "Float32", "Integer", *_FMI3_INTS, "Boolean", "String",
         "Enumeration", "Binary", "Clock")
TRANSFORMATIONS = ("LinearTransformation", "BooleanMappingTransformation",
                   "IntegerMappingTransformation", "EnumerationMappingTransformation")
_META = {"ssc:MetaData": (0, N), "ssc:Signature": (0, N)}
_ELEMENT = {"ssd:Connectors": (0, 1), "ssd:ElementGeometry": (0, 1),
            "ssd:ParameterBindings": (0, 1), **_META}


def _annotations() -> Spec:
    return Spec(children={"ssc:Annotation": (1, N)})


def _units() -> Spec:
    return Spec(children={"ssc:Unit": (1, N)})


def _enumerations() -> Spec:
    return Spec(children={"ssc:Enumeration": (1, N)})


SPECS: dict[str, Spec] = {
    "ssd:SystemStructureDescription": Spec(
        ("version", "name"),
        children={"ssd:System": (1, 1), "ssd:Enumerations": (0, 1), "ssd:Units": (0, 1),
                  "ssd:DefaultExperiment": (0, 1), **_META, "ssd:Annotations": (0, 1)}),
    "ssd:System": Spec(("name",), children={
        **_ELEMENT, "ssd:Elements": (0, 1), "ssd:Connections": (0, 1),
        "ssd:SignalDictionaries": (0, 1), "ssd:SystemGeometry": (0, 1),
        "ssd:GraphicalElements": (0, 1), "ssd:Annotations": (0, 1)}),
    "ssd:Component": Spec(
        ("name",), {"implementation": ("any", "ModelExchange", "CoSimulation",
                                       "ScheduledExecution")},
        {**_ELEMENT, "ssd:Annotations": (0, 1)}),
    "ssd:SignalDictionaryReference": Spec(("name", "dictionary"),
                                          children={**_ELEMENT, "ssd:Annotations": (0, 1)}),
    "ssd:Elements": Spec(children={"ssd:Component": (0, N), "ssd:System": (0, N),
                                   "ssd:SignalDictionaryReference": (0, N)}),
    "ssd:Connectors": Spec(children={"ssd:Connector": (1, N)}),
    "ssd:Connector": Spec(
        ("name", "kind"), {"kind": KINDS},
        {**{f"ssc:{t}": (0, 1) for t in TYPES}, "ssc:Dimension": (0, N), "ssd:Clock": (0, N),
         "ssd:ConnectorGeometry": (0, 1), "ssd:Annotations": (0, 1)},
        one_of=tuple(f"ssc:{t}" for t in TYPES)),
    "ssd:Connections": Spec(children={"ssd:Connection": (1, N)}),
    "ssd:Connection": Spec(
        ("startConnector", "endConnector"), {"suppressUnitConversion": bool},
        {**{f"ssc:{t}": (0, 1) for t in TRANSFORMATIONS}, "ssd:ConnectionGeometry": (0, 1),
         "ssd:Annotations": (0, 1)},
        one_of=tuple(f"ssc:{t}" for t in TRANSFORMATIONS)),
    "ssd:ParameterBindings": Spec(children={"ssd:ParameterBinding": (1, N)}),
    "ssd:ParameterBinding": Spec(
        attrs={"sourceBase": ("SSD", "component")},
        children={"ssd:ParameterValues": (0, 1), "ssd:ParameterMapping": (0, 1), **_META,
                  "ssd:Annotations": (0, 1)}),
    "ssd:ParameterValues": Spec(children={"ssv:ParameterSet": (1, 1)}),
    "ssd:ParameterMapping": Spec(attrs={"sourceBase": ("SSD", "component")},
                                 children={"ssm:ParameterMapping": (0, 1)}),
    "ssd:SignalDictionaries": Spec(children={"ssd:SignalDictionary": (1, N)}),
    "ssd:SignalDictionary": Spec(("name",), children={"ssb:SignalDictionary": (0, 1)}),
    "ssd:DefaultExperiment": Spec(attrs={"startTime": float, "stopTime": float},
                                  children={"ssd:Annotations": (0, 1)}),
    "ssd:Annotations": _annotations(),
    "ssd:Units": _units(),
    "ssd:Enumerations": _enumerations(),
    "ssc:Annotations": _annotations(),
    "ssc:Annotation": Spec(("type",), children=None),
    "ssc:Unit": Spec(("name",), children={"ssc:BaseUnit": (1, 1), "ssc:Annotations": (0, 1)}),
    "ssc:BaseUnit": Spec(attrs={**{k: int for k in ("kg", "m", "s", "A", "K", "mol", "cd",
                                                    "rad")},
                                "factor": float, "offset": float}),
    "ssc:Enumeration": Spec(("name",), children={"ssc:Item": (0, N),
                                                 "ssc:Annotations": (0, 1)}),
    "ssc:Item": Spec(("name", "value"), {"value": int}),
    "ssc:Real": Spec(), "ssc:Float64": Spec(), "ssc:Integer": Spec(), "ssc:Boolean": Spec(),
    "ssc:String": Spec(),
    "ssc:LinearTransformation": Spec(attrs={"factor": float, "offset": float}),
    **{f"ssc:{t}": Spec(children={"ssc:MapEntry": (1, N)}) for t in TRANSFORMATIONS[1:]},
    "ssc:MapEntry": Spec(("source", "target")),
    "ssv:ParameterSet": Spec(
        ("version", "name"),
        children={"ssv:Parameters": (1, 1), "ssv:Enumerations": (0, 1), "ssv:Units": (0, 1),
                  **_META, "ssv:Annotations": (0, 1)}),
    "ssv:Parameters": Spec(children={"ssv:Parameter": (0, N)}),
    "ssv:Parameter": Spec(
        ("name",), children={**{f"ssv:{t}": (0, 1) for t in TYPES if t != "Clock"},
                             "ssc:Dimension": (0, N), "ssv:Annotations": (0, 1)},
        one_of=tuple(f"ssv:{t}" for t in TYPES if t != "Clock"), exactly_one=True),
    **{f"ssv:{t}": Spec(("value",)) for t in ("Real", "Float64", "Integer", "Boolean")},
    "ssv:String": Spec(children={"ssv:Value": (0, N)}),
    "ssv:Enumeration": Spec(children={"ssv:Value": (0, N)}),
    "ssv:Units": _units(),
    "ssv:Enumerations": _enumerations(),
    "ssv:Annotations": _annotations(),
    "ssm:ParameterMapping": Spec(("version",), children={"ssm:MappingEntry": (0, N), **_META,
                                                        "ssm:Annotations": (0, 1)}),
    "ssm:MappingEntry": Spec(
        ("source", "target"), {"suppressUnitConversion": bool},
        {**{f"ssc:{t}": (0, 1) for t in TRANSFORMATIONS}, "ssm:Annotations": (0, 1)},
        one_of=tuple(f"ssc:{t}" for t in TRANSFORMATIONS)),
    "ssm:Annotations": _annotations(),
    "ssb:SignalDictionary": Spec(("version",), children={
        "ssb:DictionaryEntry": (0, N), "ssb:Enumerations": (0, 1), "ssb:Units": (0, 1),
        **_META, "ssb:Annotations": (0, 1)}),
    "ssb:DictionaryEntry": Spec(
        ("name",), children={**{f"ssc:{t}": (0, 1) for t in TYPES}, "ssc:Dimension": (0, N),
                             "ssb:Annotations": (0, 1)},
        one_of=tuple(f"ssc:{t}" for t in TYPES), exactly_one=True),
    "ssb:Units": _units(),
    "ssb:Enumerations": _enumerations(),
    "ssb:Annotations": _annotations(),
}
_FREE = ("ssd:ElementGeometry", "ssd:SystemGeometry", "ssd:GraphicalElements",
         "ssd:ConnectorGeometry", "ssd:ConnectionGeometry")  # geometry: read by nobody here

# features this master does not run: element -> what it is (and why it is refused)
_FMI3 = "an FMI 3.0 type (SSP 2.0); this master runs FMI 2.0 (Real, Integer, Boolean, String)"
REFUSED: dict[str, str] = {
    **{f"{p}:{t}": f"{t}: {_FMI3}" for p in ("ssc", "ssv") for t in ("Float32", *_FMI3_INTS)},
    "ssc:Binary": "Binary: binary data (SSP 2.0 / FMI 3.0) is not exchanged here",
    "ssv:Binary": "Binary parameter values (SSP 2.0 / FMI 3.0) are not supported",
    "ssc:Clock": "Clock: clocks (SSP 2.0 / FMI 3.0) are not supported",
    "ssd:Clock": "Clock: clocked connectors (SSP 2.0 / FMI 3.0) are not supported",
    "ssc:Dimension": "Dimension: array connectors and values (SSP 2.0 / FMI 3.0) are not "
                     "supported",
    "ssv:Value": "Value: array parameter values (SSP 2.0) are not supported",
}
REFUSED_VALUES: dict[tuple[str, str, str], str] = {
    ("ssd:Connector", "kind", "structuralParameter"):
        "structural parameters (SSP 2.0, FMI 3.0 configuration mode) are not supported",
    ("ssd:Connector", "kind", "inout"):
        "inout connectors are not supported (no FMI 2.0 variable has that causality)",
    ("ssd:Component", "implementation", "ScheduledExecution"):
        "FMI 3.0 scheduled execution (SSP 2.0) is not supported",
}
REFUSED_ATTRS: dict[tuple[str, str], str] = {
    ("ssd:Connection", "startIndices"): "connections to array elements (SSP 2.0) are not "
                                        "supported",
    ("ssd:Connection", "endIndices"): "connections to array elements (SSP 2.0) are not "
                                      "supported",
}


def check_document(doc: Document, root_tag: str) -> None:
    """Check the whole document against the structure above (TopologyError at the first
    problem: file, line, element, what is wrong)."""
    if qname(doc.root) != root_tag:
        raise TopologyError(
            f"{doc.display}:{doc.root.sourceline}: the root element is {qname(doc.root)}, "
            f"expected {root_tag} (namespace {NS[root_tag.split(':')[0]]})")
    version = doc.root.get("version")
    if version is not None and version not in VERSIONS:
        raise doc.error(doc.root, f"version {version!r} is not an SSP version this reader "
                                  f"knows ({' or '.join(VERSIONS)})")
    _check(doc, doc.root)


def _check(doc: Document, el: Element) -> None:
    tag = qname(el)
    if tag in REFUSED:
        raise doc.error(el, REFUSED[tag])
    if tag in ("ssc:MetaData", "ssc:Signature"):
        doc.ignored.append(tag)
        return
    if tag in _FREE:
        return
    spec = SPECS.get(tag)
    if spec is None:
        parent = el.getparent()
        inside = f" in {describe(parent)}" if parent is not None else ""
        raise doc.error(el, f"unexpected element{inside}")
    for name in spec.required:
        if el.get(name) is None:
            raise doc.error(el, f"attribute {name!r} is required")
    for raw_name, raw_value in el.attrib.items():
        name, value = str(raw_name), str(raw_value)
        if (tag, name) in REFUSED_ATTRS:
            raise doc.error(el, f"{name}: {REFUSED_ATTRS[(tag, name)]}")
        if (tag, name, value) in REFUSED_VALUES:
            raise doc.error(el, f"{name}={value!r}: {REFUSED_VALUES[(tag, name, value)]}")
        kind = spec.attrs.get(name)
        if kind is not None:
            _check_value(doc, el, name, value, kind)
    if spec.children is None:
        return
    counts: dict[str, int] = {}
    for child in el:
        ctag = qname(child)
        if ctag in REFUSED:
            raise doc.error(child, REFUSED[ctag])
        if ctag not in spec.children and ctag not in ("ssc:MetaData", "ssc:Signature"):
            raise doc.error(child, f"unexpected element in {describe(el)}")
        counts[ctag] = counts.get(ctag, 0) + 1
        _check(doc, child)
    for ctag, (lo, hi) in spec.children.items():
        n = counts.get(ctag, 0)
        if n < lo:
            raise doc.error(el, f"needs {'an' if lo == 1 else lo} {ctag} element")
        if hi is not None and n > hi:
            raise doc.error(el, f"has {n} {ctag} elements (at most {hi})")
    chosen = [t for t in spec.one_of if counts.get(t)]
    if len(chosen) > 1:
        raise doc.error(el, f"has {' and '.join(chosen)}: only one of them is allowed")
    if spec.exactly_one and not chosen:
        raise doc.error(el, "needs a type element (" + ", ".join(
            t.split(":")[1] for t in spec.one_of if t not in REFUSED) + ")")


def _check_value(doc: Document, el: Element, name: str, value: str, kind: object) -> None:
    if isinstance(kind, tuple):
        if value not in kind:
            raise doc.error(el, f"{name}={value!r} is not one of {', '.join(kind)}")
    elif kind is float:
        to_float(doc, el, name, value)
    elif kind is int:
        try:
            int(value.strip())
        except ValueError:
            raise doc.error(el, f"{name}={value!r} is not an integer") from None
    elif kind is bool:
        to_bool(doc, el, name, value)


def to_float(doc: Document, el: Element, name: str, value: str) -> float:
    """An xs:double attribute value (INF, -INF, NaN as XML Schema writes them)."""
    text = value.strip()
    special = {"INF": math.inf, "+INF": math.inf, "-INF": -math.inf, "NaN": math.nan}
    if text in special:
        return special[text]
    try:
        if text.lower() in ("inf", "+inf", "-inf", "nan", "infinity", "-infinity"):
            raise ValueError(text)
        return float(text)
    except ValueError:
        raise doc.error(el, f"{name}={value!r} is not a number") from None


def to_bool(doc: Document, el: Element, name: str, value: str) -> bool:
    """An xs:boolean attribute value (true, false, 1, 0)."""
    text = value.strip()
    if text in ("true", "1"):
        return True
    if text in ("false", "0"):
        return False
    raise doc.error(el, f"{name}={value!r} is not a Boolean (true, false, 1 or 0)")


def attr_float(doc: Document, el: Element, name: str, default: float) -> float:
    value = el.get(name)
    return default if value is None else to_float(doc, el, name, value)


def attr_bool(doc: Document, el: Element, name: str, default: bool) -> bool:
    value = el.get(name)
    return default if value is None else to_bool(doc, el, name, value)


def children(el: Element, tag: str) -> list[Element]:
    """The children ``prefix:tag`` of ``el`` in document order."""
    prefix, local = tag.split(":")
    return [c for c in el if isinstance(c.tag, str) and c.tag == q(prefix, local)]


def child(el: Element, tag: str) -> Element | None:
    found = children(el, tag)
    return found[0] if found else None


def listed(el: Element | None, container: str, tag: str) -> list[Element]:
    """The ``tag`` children of ``el``'s ``container`` child (``[]`` if there is none)."""
    holder = child(el, container) if el is not None else None
    return children(holder, tag) if holder is not None else []
