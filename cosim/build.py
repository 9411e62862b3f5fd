"""``cosim build``: package each catalog entry as a standalone FMI 2.0 co-simulation FMU.

1. Collect the adapter's module and every ``components`` module it imports (relative imports,
   followed recursively); hash them with this builder's source.
2. Skip the FMU if ``fmus/<model>.fmu`` was built from the same hash.
3. Copy those modules into a package named ``fcs_<model>_<hash>`` and write a one-class
   script beside it: pythonfmu puts each FMU's resources first on ``sys.path`` and imports
   by plain module name (cached in ``sys.modules``), so a unique package name keeps two FMUs
   built from different sources apart in one process.
4. Run pythonfmu with ``canGetAndSetFMUstate`` and ``canSerializeFMUstate``.
5. Rewrite ``modelDescription.xml`` from the kernel's declarations: UnitDefinitions and a
   unit on every Real, descriptions, start values, parameter ranges, ModelStructure with each
   output's true dependencies and the InitialUnknowns, DefaultExperiment.
"""

from __future__ import annotations

import ast
import hashlib
import math
import os
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree import ElementTree as ET

import pythonfmu
from pythonfmu.builder import FmuBuilder

from components.catalog import CATALOG, FmuSpec, kernel_of
from components.kernel import Kernel, resolve_unit

from .units import unit_exponents

COMPONENTS = Path(__file__).resolve().parent.parent / "components"
DEFAULT_DEST = Path("fmus")
HASH_FILE = "resources/frictioncosim_build_hash.txt"


@dataclass(frozen=True)
class BuildResult:
    """What ``build_fmu`` did for one catalog entry."""

    model_name: str
    path: Path
    built: bool  # False: up to date, skipped


def domain_units(kernel: type[Kernel], domain: str) -> dict[str, str]:
    """Unit names of ``domain`` for ``kernel`` ({} when its units are literal)."""
    if not kernel.domains:
        return {}
    if domain not in kernel.domains:
        raise KeyError(f"{kernel.name}: no domain {domain!r} (has {sorted(kernel.domains)})")
    return kernel.domains[domain]


def _module_file(dotted: str) -> Path:
    path = COMPONENTS.joinpath(*dotted.split("."))
    return path.with_suffix(".py") if path.with_suffix(".py").exists() else path / "__init__.py"


def source_files(s: FmuSpec) -> list[Path]:
    """The ``components`` files the adapter needs, package ``__init__`` files included."""
    todo = [s.adapter.split(":")[0]]
    seen: set[Path] = {COMPONENTS / "__init__.py"}
    while todo:
        dotted = todo.pop()
        f = _module_file(dotted)
        if f in seen:
            continue
        seen.add(f)
        parts = dotted.split(".")
        for i in range(1, len(parts)):
            seen.add(COMPONENTS.joinpath(*parts[:i], "__init__.py"))
        package = parts if f.name == "__init__.py" else parts[:-1]
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level > 0:
                base = package[: len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
                todo.append(target)
                for alias in node.names:
                    candidate = f"{target}.{alias.name}" if target else alias.name
                    if (COMPONENTS / Path(*candidate.split("."))).with_suffix(".py").exists():
                        todo.append(candidate)
    return sorted(p for p in seen if p.exists())


def source_hash(s: FmuSpec) -> str:
    """Hash of everything that determines the FMU's content."""
    h = hashlib.sha256()
    h.update(f"{s.model_name}|{s.adapter}|{s.domain}|pythonfmu {pythonfmu.__version__}".encode())
    for f in source_files(s) + [Path(__file__), Path(__file__).with_name("units.py")]:
        h.update(str(f.relative_to(COMPONENTS.parent)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:12]


def _fmt(value: float) -> str:
    return repr(float(value))


def model_description(
    s: FmuSpec, generated: ET.Element, build_hash: str
) -> ET.Element:
    """The complete modelDescription from pythonfmu's skeleton and the kernel's declarations."""
    kernel = kernel_of(s)
    units = domain_units(kernel, s.domain)
    decl = {q.name: ("parameter", q) for q in kernel.parameters}
    decl.update({p.name: ("input", p) for p in kernel.inputs})
    decl.update({p.name: ("output", p) for p in kernel.outputs})

    attrib = dict(generated.attrib)
    attrib["description"] = kernel.description + (f" [{s.domain}]" if s.domain else "")
    attrib["version"] = build_hash
    attrib["generationTool"] = f"frictioncosim build on {attrib.get('generationTool', '')}"
    root = ET.Element("fmiModelDescription", attrib)

    cs = generated.find("CoSimulation")
    cs.set("canGetAndSetFMUstate", "true")
    cs.set("canSerializeFMUstate", "true")
    cs.set("canHandleVariableCommunicationStepSize", "true")
    root.append(cs)

    variables = list(generated.find("ModelVariables"))
    used_units: dict[str, None] = {}
    new_vars = ET.Element("ModelVariables")
    index: dict[str, int] = {}
    for i, v in enumerate(variables, start=1):
        name = v.get("name")
        role, d = decl[name]
        index[name] = i
        sv = ET.SubElement(new_vars, "ScalarVariable", {
            "name": name,
            "valueReference": v.get("valueReference"),
            "description": d.description + (f" [{d.symbol}]" if d.symbol else ""),
            "causality": role,
            # a sampled kernel's inputs are read and its outputs change only at its sample
            # instants: discrete (the master never extrapolates them)
            "variability": ("fixed" if role == "parameter"
                            else "discrete" if kernel.sampled or getattr(d, "discrete", False)
                            else "continuous"),
        })
        if role == "output":
            sv.set("initial", "calculated")
        kind = getattr(d, "kind", "real")
        if kind == "real":
            unit = resolve_unit(d.unit, units)
            used_units[unit] = None
            t = ET.SubElement(sv, "Real", {"unit": unit})
            if role == "parameter":
                t.set("start", _fmt(d.default))
                if math.isfinite(d.min):
                    t.set("min", _fmt(d.min))
                if math.isfinite(d.max):
                    t.set("max", _fmt(d.max))
            elif role == "input":
                t.set("start", _fmt(d.start))
        elif kind == "integer":
            t = ET.SubElement(sv, "Integer", {"start": str(int(d.default))})
            if math.isfinite(d.min):
                t.set("min", str(int(d.min)))
            if math.isfinite(d.max):
                t.set("max", str(int(d.max)))
        else:
            ET.SubElement(sv, "Boolean", {"start": "true" if d.default else "false"})

    unit_defs = ET.SubElement(root, "UnitDefinitions")
    for unit in sorted(used_units):
        u = ET.SubElement(unit_defs, "Unit", {"name": unit})
        exps = unit_exponents(unit)
        if exps:
            ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in exps.items()})
    logcat = generated.find("LogCategories")
    if logcat is not None:
        root.append(logcat)
    ET.SubElement(root, "DefaultExperiment", {
        "startTime": "0.0",
        "stopTime": _fmt(kernel.default_stop),
        "stepSize": _fmt(kernel.default_step),
    })
    root.append(new_vars)

    structure = ET.SubElement(root, "ModelStructure")
    parameters = [index[q.name] for q in kernel.parameters]
    outputs = ET.SubElement(structure, "Outputs")
    initial = ET.SubElement(structure, "InitialUnknowns")
    for o in kernel.outputs:
        direct = [index[n] for n in o.depends_on]
        ET.SubElement(outputs, "Unknown", {
            "index": str(index[o.name]), "dependencies": " ".join(map(str, direct)),
        })
        ET.SubElement(initial, "Unknown", {
            "index": str(index[o.name]),
            "dependencies": " ".join(map(str, sorted(direct + parameters))),
        })
    return root


def _stage(s: FmuSpec, build_hash: str, stage: Path) -> Path:
    """Copy the sources into a uniquely named package and write the FMU's script."""
    package = f"fcs_{s.model_name}_{build_hash}"
    for f in source_files(s):
        target = stage / package / f.relative_to(COMPONENTS)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(f, target)
    module, cls = s.adapter.split(":")
    script = stage / f"{s.model_name}.py"
    script.write_text(
        f'"""FMU {s.model_name}: generated by cosim build from components.{module}."""\n'
        f"from {package}.{module} import {cls} as _Adapter\n\n\n"
        f"class {s.model_name}(_Adapter):\n"
        f"    domain = {s.domain!r}\n\n\n"
        "# pythonfmu 0.7.0 releases one reference to this module's globals that it does not\n"
        "# own at every fmi2Instantiate; KernelSlave.__init__ gives one back each time, this\n"
        "# line the first one (see components/fmu.py, _GLOBALS_ANCHOR).\n"
        "_KEEP_GLOBALS_ALIVE = globals()\n"
    )
    return script


def built_hash(path: Path) -> str | None:
    """The source hash an existing FMU was built from, or None."""
    try:
        with zipfile.ZipFile(path) as z:
            return z.read(HASH_FILE).decode().strip()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None


def build_fmu(s: FmuSpec, dest: Path = DEFAULT_DEST, force: bool = False) -> BuildResult:
    """Build one FMU into ``dest`` unless it is up to date."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    target = dest / f"{s.model_name}.fmu"
    build_hash = source_hash(s)
    if not force and target.exists() and built_hash(target) == build_hash:
        return BuildResult(s.model_name, target, built=False)
    with tempfile.TemporaryDirectory(prefix="fcs_build_") as tmp:
        tmp = Path(tmp)
        stage, out = tmp / "stage", tmp / "out"
        stage.mkdir()
        script = _stage(s, build_hash, stage)
        package_dir = stage / f"fcs_{s.model_name}_{build_hash}"
        raw = FmuBuilder.build_FMU(
            script, dest=out, project_files=[package_dir],
            canGetAndSetFMUstate=True, canSerializeFMUstate=True,
        )
        with zipfile.ZipFile(raw) as zin:
            generated = ET.fromstring(zin.read("modelDescription.xml"))
            xml = model_description(s, generated, build_hash)
            for element in xml.iter():
                element.text = element.tail = None
            text = parseString(ET.tostring(xml, "UTF-8")).toprettyxml(encoding="UTF-8")
            partial = target.with_suffix(f".fmu.{os.getpid()}.part")  # concurrent builds
            with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zout:
                for item in zin.infolist():
                    if item.filename != "modelDescription.xml":
                        zout.writestr(item, zin.read(item.filename))
                zout.writestr("modelDescription.xml", text)
                zout.writestr(HASH_FILE, build_hash)
        partial.replace(target)
    return BuildResult(s.model_name, target, built=True)


def build_all(
    dest: Path = DEFAULT_DEST, force: bool = False, only: list[str] | None = None
) -> list[BuildResult]:
    """Build every catalog FMU (or those named in ``only``)."""
    return [
        build_fmu(s, dest, force) for s in CATALOG if only is None or s.model_name in only
    ]
