"""Write any System as a flat SSP 1.0 package that other masters read.

The package holds
- ``SystemStructure.ssd``: one ``ssd:Component`` per instance (``source`` =
  ``resources/<model>.fmu``) with a connector per input, output and bound parameter
  (``ssc:Real`` with unit, ``ssc:Integer``, ``ssc:Boolean``, ...), the parameter values
  inline as an ``ssv:ParameterSet`` in the component's ``ParameterBindings`` (or, with
  ``parameter_files=True``, in ``<instance>.ssv`` beside the SSD, bound by ``source``), every
  set named after the package (Ecos applies one set by name to all components), one
  ``ssd:Connection`` per connection (a factor or offset as ``ssc:LinearTransformation``, a
  value mapping as ``ssc:BooleanMappingTransformation`` / ``IntegerMappingTransformation``),
  ``ssd:Units`` with each unit's ``BaseUnit`` as its FMU defines it, and
  ``ssd:DefaultExperiment``;
- ``resources/<model>.fmu``: each distinct FMU once.

SSP 1.0 has no standard communication step, so the step goes into every annotation a master
reads: this project's own (``org.frictioncosim.step`` on ``DefaultExperiment``), the Open
Simulation Platform's (``osp:FixedStepAlgorithm baseStepSize``, read by libcosim) and
OMSimulator's (``oms:FixedStepMaster stepSize`` in an ``org.openmodelica`` annotation of the
root system). An instance's own step goes into ``org.frictioncosim.step`` and
``osp:StepSizeHint`` of its component. Every SSD (and SSV) is validated against fmpy's
copy of the SSP 1.0 schema before the package is written; values are written with
``repr(float)``, so they read back bitwise.
"""

from __future__ import annotations

import math
import re
import zipfile
from pathlib import Path
from typing import Any

from fmpy.ssp.ssd import validate_tree
from lxml import etree

from ..engine.system import System, ValidatedSystem, model_description, resolve_end
from ..engine.units import BASE, Unit, UnknownUnit, resolve_unit
from ..errors import TopologyError
from .reader import FMU_TYPE, OMS_ANNOTATION, OSP_ANNOTATION, STEP_ANNOTATION, Experiment
from .schema import NS

SCHEMA = "fmpy/ssp/schema/SystemStructureDescription.xsd (SSP 1.0)"
OMS_SOLVER = "oms-ma"  # OMSimulator's fixed-step co-simulation master
OMS_TOLERANCE = 1e-4  # a required attribute of oms:FixedStepMaster; no meaning at a fixed step
_WRITTEN = ("ssd", "ssc", "ssv", "osp", "oms", "fcs")


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _real_text(x: float) -> str:
    return repr(float(x))


def write_ssp(system: System, path: str | Path, name: str = "system",
              experiment: Experiment | None = None, parameter_files: bool = False) -> Path:
    """Write ``system`` (and its FMUs) as the SSP package ``path``; return the path.

    ``experiment`` gives start, stop and the master step (written into the step
    annotations); ``parameter_files`` puts each instance's parameters into
    ``<instance>.ssv`` beside the SSD instead of inline. The SSD is validated against the
    SSP 1.0 schema before the package is written.
    """
    vs = system.validate()
    path = Path(path)
    root = etree.Element(_q("ssd", "SystemStructureDescription"),
                         nsmap={p: NS[p] for p in _WRITTEN})
    root.set("version", "1.0")
    root.set("name", name)
    root.set("generationTool", "frictioncosim")
    sys_el = etree.SubElement(root, _q("ssd", "System"), name=name)
    elements = etree.SubElement(sys_el, _q("ssd", "Elements"))
    resources = _resources(system)
    units: dict[str, Unit] = {}
    files: dict[str, bytes] = {}
    for inst in system.instances:
        comp = etree.SubElement(elements, _q("ssd", "Component"), name=inst.name,
                                type=FMU_TYPE, source=resources[inst.name][0])
        if inst.interface is not None:  # the master's choice otherwise ("any")
            comp.set("implementation", {"cs": "CoSimulation", "me": "ModelExchange"}[
                inst.interface])
        _connectors(comp, vs, inst.name, set(inst.parameters), units)
        if inst.parameters:
            pset = _parameter_set(vs, inst.name, inst.parameters, units, parameter_files, name)
            pb = etree.SubElement(etree.SubElement(comp, _q("ssd", "ParameterBindings")),
                                  _q("ssd", "ParameterBinding"))
            if parameter_files:
                fname = _ssv_name(inst.name, files)
                pb.set("source", fname)
                pset_units = _units_element(_q("ssv", "Units"), {
                    u: units[u] for u in _units_in(pset) if u in units})
                if pset_units is not None:
                    pset.append(pset_units)
                validate_tree(pset, "SystemStructureParameterValues.xsd")
                files[fname] = etree.tostring(pset, xml_declaration=True, encoding="UTF-8",
                                              pretty_print=True)
            else:
                etree.SubElement(pb, _q("ssd", "ParameterValues")).append(pset)
        if inst.step is not None:
            anns = etree.SubElement(comp, _q("ssd", "Annotations"))
            ann = etree.SubElement(anns, _q("ssc", "Annotation"), type=STEP_ANNOTATION)
            etree.SubElement(ann, _q("fcs", "StepSize"), value=_real_text(inst.step))
            ann = etree.SubElement(anns, _q("ssc", "Annotation"), type=OSP_ANNOTATION)
            etree.SubElement(ann, _q("osp", "StepSizeHint"), value=_real_text(inst.step))
    if system.connections:
        cs = etree.SubElement(sys_el, _q("ssd", "Connections"))
        for conn in system.connections:
            (si, sv) = resolve_end(conn, conn.source, vs.variables)
            (ti, tv) = resolve_end(conn, conn.target, vs.variables)
            c = etree.SubElement(cs, _q("ssd", "Connection"), startElement=si,
                                 startConnector=sv, endElement=ti, endConnector=tv)
            _transformation(c, conn.factor, conn.offset, conn.mapping, vs.type(ti, tv))
    exp = experiment or Experiment()
    if exp.step is not None:
        _oms_step(sys_el, exp.step)
    us = _units_element(_q("ssd", "Units"), units)
    if us is not None:
        root.append(us)
    de = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=_real_text(exp.start))
    if exp.stop is not None:
        de.set("stopTime", _real_text(exp.stop))
    if exp.step is not None:
        _step_annotations(de, exp.step)
    validate_tree(root, "SystemStructureDescription.xsd")
    xml = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", xml)
        for fname, data in files.items():
            zf.writestr(fname, data)
        for member, src in sorted(set(resources.values())):
            zf.write(src, member)
    tmp.replace(path)
    return path


def _resources(system: System) -> dict[str, tuple[str, Path]]:
    """Instance -> (member ``resources/<model>.fmu``, FMU file): each FMU file once, two
    different files of one name apart (``<model>_2.fmu``)."""
    members: dict[Path, str] = {}
    out = {}
    for inst in system.instances:
        src = inst.fmu_path(system.fmu_dir).resolve()
        if src not in members:
            stem, n = src.stem, 1
            member = f"resources/{stem}.fmu"
            while member in members.values():
                n += 1
                member = f"resources/{stem}_{n}.fmu"
            members[src] = member
        out[inst.name] = (members[src], src)
    return out


def _unit_of(vs: ValidatedSystem, inst: str, var: str, units: dict[str, Unit]) -> str:
    """The variable's unit string, its definition recorded for ``ssd:Units`` (a unit its
    FMU does not define and the parser does not know is written without one)."""
    unit = vs.unit(inst, var)
    if unit and unit not in units:
        try:
            found = resolve_unit(vs.descriptions[inst], vs.variables[inst][var])
        except UnknownUnit:
            found = None
        if found is None and unit.strip() == "1":
            found = Unit("1", (0,) * len(BASE))  # dimensionless: declared like any other
        if found is not None:
            units[unit] = found
    return unit


def _connectors(comp: Any, vs: ValidatedSystem, inst: str, bound: set[str],
                units: dict[str, Unit]) -> None:
    conns = etree.SubElement(comp, _q("ssd", "Connectors"))
    for v in vs.descriptions[inst].modelVariables:
        if v.causality not in ("input", "output") and not (
                v.causality == "parameter" and v.name in bound):
            continue
        c = etree.SubElement(conns, _q("ssd", "Connector"), name=v.name, kind=v.causality)
        t = etree.SubElement(c, _q("ssc", v.type))
        if v.type == "Real":
            unit = _unit_of(vs, inst, v.name, units)
            if unit:
                t.set("unit", unit)
        elif v.type == "Enumeration":
            t.set("name", v.declaredType.name if v.declaredType is not None else v.name)


def _parameter_set(vs: ValidatedSystem, inst: str, parameters: dict[str, Any],
                   units: dict[str, Unit], standalone: bool, set_name: str) -> Any:
    """The instance's ``ssv:ParameterSet`` (``standalone``: the root of its own file),
    named ``set_name``: every component's set has the package's name, so a master that
    applies one named set to all components (Ecos ``--parameterSet NAME``) applies all."""
    nsmap = {"ssv": NS["ssv"], "ssc": NS["ssc"]} if standalone else None
    ps = etree.Element(_q("ssv", "ParameterSet"), nsmap=nsmap, version="1.0",
                       name=set_name)
    params = etree.SubElement(ps, _q("ssv", "Parameters"))
    for pname, value in parameters.items():
        v = vs.variables[inst][pname]
        p = etree.SubElement(params, _q("ssv", "Parameter"), name=pname)
        if v.type == "Real":
            if not math.isfinite(float(value)):
                raise TopologyError(f"{inst}.{pname} = {value!r} is not finite")
            e = etree.SubElement(p, _q("ssv", "Real"), value=_real_text(value))
            unit = _unit_of(vs, inst, pname, units)
            if unit:
                e.set("unit", unit)
        elif v.type in ("Integer", "Enumeration"):
            etree.SubElement(p, _q("ssv", "Integer"), value=str(int(value)))
        elif v.type == "Boolean":
            etree.SubElement(p, _q("ssv", "Boolean"), value="true" if bool(value) else "false")
        elif v.type == "String":
            etree.SubElement(p, _q("ssv", "String"), value=str(value))
        else:
            raise TopologyError(f"{inst}.{pname}: type {v.type} not supported")
    return ps


def _units_in(ps: Any) -> list[str]:
    return sorted({str(e.get("unit")) for e in ps.iter(_q("ssv", "Real")) if e.get("unit")})


def _units_element(tag: str, units: dict[str, Unit]) -> Any:
    """``ssd:Units`` / ``ssv:Units`` with a ``BaseUnit`` per unit (None if there is none)."""
    if not units:
        return None
    us = etree.Element(tag)
    for name in sorted(units):
        u = units[name]
        unit_el = etree.SubElement(us, _q("ssc", "Unit"), name=name)
        bu = etree.SubElement(unit_el, _q("ssc", "BaseUnit"))
        for base, exponent in zip(BASE, u.exponents):
            if exponent:
                bu.set(base, str(exponent))
        if u.factor != 1.0:
            bu.set("factor", _real_text(u.factor))
        if u.offset != 0.0:
            bu.set("offset", _real_text(u.offset))
    return us


def _ssv_name(inst: str, files: dict[str, bytes]) -> str:
    base = re.sub(r"[^A-Za-z0-9_.-]", "_", inst) or "instance"
    name, n = f"{base}.ssv", 1
    while name in files or name == "SystemStructure.ssd":
        n += 1
        name = f"{base}_{n}.ssv"
    return name


def _transformation(c: Any, factor: float, offset: float, mapping: tuple[tuple[int, int], ...],
                    target_type: str) -> None:
    if factor != 1.0 or offset != 0.0:
        etree.SubElement(c, _q("ssc", "LinearTransformation"), factor=_real_text(factor),
                         offset=_real_text(offset))
    elif mapping:
        boolean = target_type == "Boolean"
        t = etree.SubElement(c, _q("ssc", "BooleanMappingTransformation" if boolean
                                   else "IntegerMappingTransformation"))
        for source, target in mapping:
            if boolean:
                etree.SubElement(t, _q("ssc", "MapEntry"), source=_bool_text(source),
                                 target=_bool_text(target))
            else:
                etree.SubElement(t, _q("ssc", "MapEntry"), source=str(int(source)),
                                 target=str(int(target)))


def _bool_text(x: int) -> str:
    return "true" if x else "false"


def _step_annotations(de: Any, step: float) -> None:
    """The master step for libcosim (OSP) and for this project's reader."""
    anns = etree.SubElement(de, _q("ssd", "Annotations"))
    ann = etree.SubElement(anns, _q("ssc", "Annotation"), type=OSP_ANNOTATION)
    alg = etree.SubElement(ann, _q("osp", "Algorithm"))
    etree.SubElement(alg, _q("osp", "FixedStepAlgorithm"), baseStepSize=_real_text(step))
    ann = etree.SubElement(anns, _q("ssc", "Annotation"), type=STEP_ANNOTATION)
    etree.SubElement(ann, _q("fcs", "StepSize"), value=_real_text(step))


def _oms_step(sys_el: Any, step: float) -> None:
    """OMSimulator's fixed-step master with the step, as OMSimulator itself writes it
    (``System.cpp`` exportToSSD, ``SystemWC.cpp`` exportToSSD_SimulationInformation). It
    reads only the first ``ssc:Annotation`` of the root system's ``ssd:Annotations``, by
    prefixed names, so this is that first annotation and the prefixes are ``ssc``/``oms``."""
    anns = etree.SubElement(sys_el, _q("ssd", "Annotations"))
    ann = etree.SubElement(anns, _q("ssc", "Annotation"), type=OMS_ANNOTATION)
    info = etree.SubElement(etree.SubElement(ann, _q("oms", "Annotations")),
                            _q("oms", "SimulationInformation"))
    etree.SubElement(info, _q("oms", "FixedStepMaster"), description=OMS_SOLVER,
                     stepSize=_real_text(step), relativeTolerance=_real_text(OMS_TOLERANCE))


def export_topology(name: str, path: str | Path, fmu_dir: str | Path | None = None,
                    parameter_files: bool = False) -> Path:
    """Write the registered topology ``name`` (``cosim.topologies.TOPOLOGIES``) as an SSP."""
    import dataclasses

    from ..topologies import topology

    top = topology(name)
    system = top.build()
    if fmu_dir is not None:
        system = dataclasses.replace(system, fmu_dir=Path(fmu_dir))
    return write_ssp(system, path, name=name, experiment=Experiment(0.0, top.stop, top.step),
                     parameter_files=parameter_files)


def check_fmus(system: System) -> None:
    """Raise TopologyError unless every FMU file of ``system`` exists (validate reads them)."""
    for inst in system.instances:
        model_description(inst.fmu_path(system.fmu_dir))
