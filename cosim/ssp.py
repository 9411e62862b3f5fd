"""SSP 1.0 packages: write any System as an ``.ssp`` and read one back into a System.

``fmpy.ssp`` (installed with fmpy 0.3.32) reads SSDs and validates them against the SSP 1.0
schemas it ships (``fmpy/ssp/schema/SystemStructureDescription.xsd`` and the common,
parameter-value, mapping and signal-dictionary schemas it imports) but has no writer, and
its simulator handles only its own examples. So this module writes the XML itself (lxml),
validates every written SSD against that SSP 1.0 schema, and reads packages back through
``fmpy.ssp.ssd.read_ssd(..., validate=True)``; the experiment (start, stop, step) is read
from the SSD's ``DefaultExperiment`` and its Open Simulation Platform annotation, which
libcosim also reads.

The package holds
- ``SystemStructure.ssd``: one ``ssd:Component`` per instance (``source`` =
  ``resources/<model>.fmu``) with a connector per input, output and bound parameter
  (``ssc:Real`` with unit, ``ssc:Integer``, ``ssc:Boolean``), the parameter values inline as an
  ``ssv:ParameterSet`` in the component's ``ParameterBindings``, one ``ssd:Connection`` per
  connection, ``ssd:Units`` with SI exponents, and ``ssd:DefaultExperiment``;
- ``resources/<model>.fmu``: each distinct FMU once.

Parameters are written with ``repr(float)``, so the values read back are bitwise equal.
"""

from __future__ import annotations

import hashlib
import math
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmpy.ssp.ssd import read_ssd, validate_tree
from lxml import etree

from .errors import TopologyError
from .system import Connection, Instance, System, model_description, resolve_end
from .units import unit_exponents

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "https://opensimulationplatform.com/xsd/OspConfiguration",
    "fcs": "https://frictioncosim.org/ssp",
}
OSP_ANNOTATION = "com.opensimulationplatform"
STEP_ANNOTATION = "org.frictioncosim.step"  # an instance's own step (multi-rate)
FMU_TYPE = "application/x-fmu-sharedlibrary"
SCHEMA = "fmpy/ssp/schema/SystemStructureDescription.xsd (SSP 1.0)"
_BASE_ATTR = {"kg": "kg", "m": "m", "s": "s", "A": "A", "K": "K", "mol": "mol", "cd": "cd",
              "rad": "rad"}


@dataclass(frozen=True)
class Experiment:
    """The SSD's DefaultExperiment: times in s; ``step`` from the OSP annotation."""

    start: float = 0.0
    stop: float | None = None
    step: float | None = None


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _real_text(x: float) -> str:
    return repr(float(x))


def write_ssp(system: System, path: str | Path, name: str = "system",
              experiment: Experiment | None = None) -> Path:
    """Write ``system`` (and its FMUs) as the SSP package ``path``; return the path.

    The SSD is validated against the SSP 1.0 schema before the package is written (an
    ``Exception`` naming line and message if it does not validate).
    """
    vs = system.validate()
    path = Path(path)
    root = etree.Element(_q("ssd", "SystemStructureDescription"),
                         nsmap=NS)
    root.set("version", "1.0")
    root.set("name", name)
    root.set("generationTool", "frictioncosim")
    sys_el = etree.SubElement(root, _q("ssd", "System"), name=name)
    elements = etree.SubElement(sys_el, _q("ssd", "Elements"))
    resources: dict[str, Path] = {}
    units: set[str] = set()
    for inst in system.instances:
        fmu_path = inst.fmu_path(system.fmu_dir)
        model = Path(inst.fmu).stem if Path(inst.fmu).suffix == ".fmu" else inst.fmu
        resources[model] = fmu_path
        comp = etree.SubElement(elements, _q("ssd", "Component"), name=inst.name,
                                type=FMU_TYPE, source=f"resources/{model}.fmu")
        variables = vs.variables[inst.name]
        conns = etree.SubElement(comp, _q("ssd", "Connectors"))
        for v in vs.descriptions[inst.name].modelVariables:
            bound = v.causality == "parameter" and v.name in inst.parameters
            if v.causality not in ("input", "output") and not bound:
                continue
            c = etree.SubElement(conns, _q("ssd", "Connector"), name=v.name, kind=v.causality)
            if v.type == "Real":
                unit = vs.unit(inst.name, v.name)
                t = etree.SubElement(c, _q("ssc", "Real"))
                if unit:
                    t.set("unit", unit)
                    units.add(unit)
            else:
                etree.SubElement(c, _q("ssc", v.type))
        if inst.parameters:
            pb = etree.SubElement(etree.SubElement(comp, _q("ssd", "ParameterBindings")),
                                  _q("ssd", "ParameterBinding"))
            pv = etree.SubElement(pb, _q("ssd", "ParameterValues"))
            ps = etree.SubElement(pv, _q("ssv", "ParameterSet"), version="1.0",
                                  name=f"{inst.name}_parameters")
            params = etree.SubElement(ps, _q("ssv", "Parameters"))
            for pname, value in inst.parameters.items():
                v = variables[pname]
                p = etree.SubElement(params, _q("ssv", "Parameter"), name=pname)
                if v.type == "Real":
                    if not math.isfinite(float(value)):
                        raise TopologyError(f"{inst.name}.{pname} = {value!r} is not finite")
                    e = etree.SubElement(p, _q("ssv", "Real"), value=_real_text(value))
                    unit = vs.unit(inst.name, pname)
                    if unit:
                        e.set("unit", unit)
                        units.add(unit)
                elif v.type == "Integer":
                    etree.SubElement(p, _q("ssv", "Integer"), value=str(int(value)))
                elif v.type == "Boolean":
                    etree.SubElement(p, _q("ssv", "Boolean"),
                                     value="true" if bool(value) else "false")
                else:
                    raise TopologyError(f"{inst.name}.{pname}: type {v.type} not supported")
        if inst.step is not None:
            ann = etree.SubElement(etree.SubElement(comp, _q("ssd", "Annotations")),
                                   _q("ssc", "Annotation"), type=STEP_ANNOTATION)
            etree.SubElement(ann, _q("fcs", "StepSize"), value=_real_text(inst.step))
    if system.connections:
        cs = etree.SubElement(sys_el, _q("ssd", "Connections"))
        for conn in system.connections:
            (si, sv) = resolve_end(conn, conn.source, vs.variables)
            (ti, tv) = resolve_end(conn, conn.target, vs.variables)
            etree.SubElement(cs, _q("ssd", "Connection"), startElement=si, startConnector=sv,
                             endElement=ti, endConnector=tv)
    if units:
        us = etree.SubElement(root, _q("ssd", "Units"))
        for unit in sorted(units):
            unit_el = etree.SubElement(us, _q("ssc", "Unit"), name=unit)
            bu = etree.SubElement(unit_el, _q("ssc", "BaseUnit"))
            for base, exponent in unit_exponents(unit).items():
                bu.set(_BASE_ATTR[base], str(exponent))
    exp = experiment or Experiment()
    de = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=_real_text(exp.start))
    if exp.stop is not None:
        de.set("stopTime", _real_text(exp.stop))
    if exp.step is not None:
        anns = etree.SubElement(de, _q("ssd", "Annotations"))
        ann = etree.SubElement(anns, _q("ssc", "Annotation"), type=OSP_ANNOTATION)
        alg = etree.SubElement(ann, f"{{{NS['osp']}}}Algorithm")
        etree.SubElement(alg, f"{{{NS['osp']}}}FixedStepAlgorithm",
                         baseStepSize=_real_text(exp.step))
    validate_tree(root, "SystemStructureDescription.xsd")
    xml = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", xml)
        for model, src in sorted(resources.items()):
            zf.write(src, f"resources/{model}.fmu")
    tmp.replace(path)
    return path


_EXTRACTED: dict[str, Path] = {}


def _extract(path: Path, dest: Path | None) -> Path:
    """Extract the package's resources once per process (keyed by content hash)."""
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    if dest is None and digest in _EXTRACTED and _EXTRACTED[digest].exists():
        return _EXTRACTED[digest]
    target = Path(dest) if dest is not None else Path(tempfile.gettempdir()) / f"fcs_ssp_{digest}"
    if target.exists() and dest is None:
        shutil.rmtree(target, ignore_errors=True)
    with zipfile.ZipFile(path) as zf:
        zf.extractall(target)
    _EXTRACTED[digest] = target
    return target


def _parameter_value(p: Any) -> float | int | bool:
    t, value = p.type, p.value
    if t == "Real":
        return float(value)
    if t == "Integer":
        return int(value)
    if t == "Boolean":
        return value in ("true", "1")
    raise TopologyError(f"parameter {p.name!r}: SSP type {t} not supported")


def read_ssp(path: str | Path, extract_to: str | Path | None = None
             ) -> tuple[System, Experiment]:
    """Read an SSP package into a System (FMUs extracted from it) and its experiment.

    The SSD is validated against the SSP 1.0 schema (``fmpy.ssp``). Only a flat system of
    FMU components with inline parameter values and plain connections is accepted; anything
    else (nested systems, linear transformations, parameter mappings, signal dictionaries)
    is a TopologyError naming it.
    """
    path = Path(path)
    ssd = read_ssd(str(path), validate=True)
    root = ssd.system
    folder = _extract(path, Path(extract_to) if extract_to is not None else None)
    instances, fmu_dirs = [], set()
    steps = _instance_steps(path)
    for el in root.elements:
        if type(el).__name__ != "Component":
            raise TopologyError(f"{path}: element {el.name!r} is a {type(el).__name__}; only "
                                f"FMU components are supported")
        if el.type not in (None, FMU_TYPE):
            raise TopologyError(f"{path}: component {el.name!r} has type {el.type!r}")
        src = Path(el.source)
        fmu_dirs.add(str((folder / src).parent))
        params: dict[str, float | int | bool] = {}
        for b in el.parameterBindings:
            if b.parameterMapping:
                raise TopologyError(f"{path}: {el.name}: parameter mappings are not supported")
            for ps in b.parameterValues:
                for p in ps.parameters:
                    params[p.name] = _parameter_value(p)
        instances.append(Instance(el.name, src.stem, params, steps.get(el.name)))
    if len(fmu_dirs) > 1:
        raise TopologyError(f"{path}: FMUs in several folders {sorted(fmu_dirs)}")
    _reject_transformations(path)
    connections = []
    for c in root.connections:
        if not c.startElement or not c.endElement:
            raise TopologyError(f"{path}: connections to the system's own connectors are not "
                                f"supported")
        connections.append(Connection(f"{c.startElement}.{c.startConnector}",
                                      f"{c.endElement}.{c.endConnector}"))
    fmu_dir = Path(fmu_dirs.pop()) if fmu_dirs else folder / "resources"
    system = System(tuple(instances), tuple(connections), fmu_dir)
    return system, _experiment(path)


def _reject_transformations(path: Path) -> None:
    """TopologyError for a connection with a transformation (fmpy 0.3.32's reader looks for
    ``ssd:LinearTransformation`` while SSP 1.0 puts it in the ``ssc`` namespace, so it is
    checked here on the raw XML)."""
    with zipfile.ZipFile(path) as zf:
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
    for c in root.iterfind(".//ssd:Connections/ssd:Connection", NS):
        for child in c:
            if etree.QName(child).localname.endswith("Transformation"):
                raise TopologyError(
                    f"{path}: connection {c.get('startElement')}.{c.get('startConnector')} -> "
                    f"{c.get('endElement')}.{c.get('endConnector')} has a "
                    f"{etree.QName(child).localname} (not supported)")


def _instance_steps(path: Path) -> dict[str, float]:
    """Each component's own step from its ``org.frictioncosim.step`` annotation."""
    with zipfile.ZipFile(path) as zf:
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
    out = {}
    for comp in root.iterfind(".//ssd:Component", NS):
        for ann in comp.iterfind("ssd:Annotations/ssc:Annotation", NS):
            step = ann.find("fcs:StepSize", NS)
            if ann.get("type") == STEP_ANNOTATION and step is not None:
                out[str(comp.get("name"))] = float(str(step.get("value")))
    return out


def _experiment(path: Path) -> Experiment:
    with zipfile.ZipFile(path) as zf:
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
    de = root.find("ssd:DefaultExperiment", NS)
    if de is None:
        return Experiment()
    start = float(de.get("startTime", "0"))
    stop_text = de.get("stopTime")
    stop = float(stop_text) if stop_text is not None else None
    step = None
    for alg in de.iterfind(".//osp:FixedStepAlgorithm", NS):
        step = float(str(alg.get("baseStepSize")))
    return Experiment(start, stop, step)


def export_topology(name: str, path: str | Path, fmu_dir: str | Path | None = None) -> Path:
    """Write the registered topology ``name`` (``cosim.topologies.TOPOLOGIES``) as an SSP."""
    import dataclasses

    from .topologies import topology

    top = topology(name)
    system = top.build()
    if fmu_dir is not None:
        system = dataclasses.replace(system, fmu_dir=Path(fmu_dir))
    return write_ssp(system, path, name=name,
                     experiment=Experiment(0.0, top.stop, top.step))


def check_fmus(system: System) -> None:
    """Raise TopologyError unless every FMU file of ``system`` exists (validate reads them)."""
    for inst in system.instances:
        model_description(inst.fmu_path(system.fmu_dir))
