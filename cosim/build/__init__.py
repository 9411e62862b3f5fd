"""``cosim build``: package each catalog entry as a standalone FMI 2.0 co-simulation FMU.

1. Collect the adapter's module and every ``components`` module it imports (relative imports,
   followed recursively); hash them with this builder's source.
2. Skip the FMU if ``fmus/<model>.fmu`` was built from the same hash.
3. Copy those modules into a package named ``fcs_<model>_<hash>`` and write a one-class
   script beside it: pythonfmu puts each FMU's resources first on ``sys.path`` and imports
   by plain module name (cached in ``sys.modules``), so a unique package name keeps two FMUs
   built from different sources apart in one process.
4. Run pythonfmu with ``canGetAndSetFMUstate`` and ``canSerializeFMUstate``, in a private
   temporary folder (``cosim.tempdirs``) that is removed however the build ends.
5. Rewrite ``modelDescription.xml`` from the kernel's declarations: UnitDefinitions and a
   unit on every Real, descriptions, start values, parameter ranges, ModelStructure with each
   output's true dependencies and the InitialUnknowns, DefaultExperiment, the largest step and
   the kernel's contract as a vendor annotation (``cosim.check.declarations``); the GUID is
   ``components.fmu.build_guid(model, hash)``, the one the FMU's class reports.
6. Patch pythonfmu's export library in the FMU (``cosim.pythonfmu_patch``: only the exact
   pinned binary, else the build stops), write ``<model>.fmu.<pid>.part`` and rename it.

An existing FMU is kept only if it was built from the same hash and is intact: every zip
member passes its CRC-32, the model description carries the expected GUID and the binaries
are the patched ones (``verify_fmu``); otherwise it is rebuilt. A ``.part`` file left by a
killed build is removed by the next one, as are stale temporary folders.
"""

from __future__ import annotations

import ast
import hashlib
import math
import os
import shutil
import sys
import tempfile
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.dom.minidom import parseString
from xml.etree import ElementTree as ET

import pythonfmu
from pythonfmu.builder import FmuBuilder

from components.catalog import CATALOG, FmuSpec, kernel_of
from components.fmu import build_guid
from components.kernel import Kernel, resolve_unit

from .. import paths, tempdirs
from ..check.declarations import annotation
from .pythonfmu_patch import LIBRARIES, patch_binary, sha256
from ..engine import units
from ..engine.units import unit_exponents

COMPONENTS = Path(__file__).resolve().parent.parent.parent / "components"
HASH_FILE = "resources/frictioncosim_build_hash.txt"


@dataclass(frozen=True)
class BuildResult:
    """What ``build_fmu`` did for one catalog entry."""

    model_name: str
    path: Path
    built: bool  # False: up to date and intact, skipped
    reason: str = ""  # why it was built: "new", "sources changed", or what was corrupt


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
    for f in source_files(s) + [Path(__file__), Path(units.__file__)]:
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
    decl: dict[str, tuple[str, Any]] = {q.name: ("parameter", q) for q in kernel.parameters}
    decl.update({p.name: ("input", p) for p in kernel.inputs})
    decl.update({p.name: ("output", p) for p in kernel.outputs})

    attrib = dict(generated.attrib)
    attrib["description"] = kernel.description + (f" [{s.domain}]" if s.domain else "")
    attrib["version"] = build_hash
    attrib["generationTool"] = f"frictioncosim build on {attrib.get('generationTool', '')}"
    root = ET.Element("fmiModelDescription", attrib)

    cs = generated.find("CoSimulation")
    skeleton = generated.find("ModelVariables")
    assert cs is not None and skeleton is not None, "pythonfmu wrote no CoSimulation element"
    cs.set("canGetAndSetFMUstate", "true")
    cs.set("canSerializeFMUstate", "true")
    cs.set("canHandleVariableCommunicationStepSize", "true")
    root.append(cs)

    variables = list(skeleton)
    used_units: dict[str, None] = {}
    new_vars = ET.Element("ModelVariables")
    index: dict[str, int] = {}
    for i, v in enumerate(variables, start=1):
        name = str(v.get("name"))
        role, d = decl[name]
        index[name] = i
        sv = ET.SubElement(new_vars, "ScalarVariable", {
            "name": name,
            "valueReference": str(v.get("valueReference")),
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
    # what FMI 2.0 cannot say (the largest step, the contract's declared parts), for
    # ``cosim check``; schema order: after DefaultExperiment, before ModelVariables
    root.append(annotation(kernel.max_step, kernel.contract))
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
        f"if {s.model_name!r} not in globals():  # the import of this module\n"
        f"    from pythonfmu import Fmi2Slave as _Fmi2Slave\n\n"
        f"    from {package}.{module} import {cls} as _Adapter\n\n"
        f"    class {s.model_name}(_Adapter):\n"
        f"        domain = {s.domain!r}\n"
        f"        fmu_guid = {build_guid(s.model_name, build_hash)!r}\n\n"
        "    class _Found(_Fmi2Slave):\n"
        '        """What pythonfmu\'s findClass inspects at each fmi2Instantiate (below)."""\n\n'
        "    del _Adapter, _Fmi2Slave\n"
        "else:\n"
        "    # pythonfmu 0.7.0 executes this file again at every fmi2Instantiate (findClass):\n"
        "    # it looks for a name bound to a subclass of Fmi2Slave, then instantiates the\n"
        "    # module's class of that name, and leaks the repr of every class in the MRO it\n"
        "    # inspected. So no class is made here, and the name is bound to the shortest MRO.\n"
        f"    {s.model_name} = _Found\n\n"
        "# On win64 pythonfmu 0.7.0 releases one reference to this module's globals that it\n"
        "# does not own at every fmi2Instantiate; KernelSlave.__init__ gives one back each\n"
        "# time, this line the first one (components/fmu.py, _GLOBALS_ANCHOR). The linux64\n"
        "# library is patched (cosim/build/pythonfmu_patch.py): there the line is inert.\n"
        "_KEEP_GLOBALS_ALIVE = globals()\n"
    )
    return script


def binary_name(s: FmuSpec, platform: str) -> str:
    """The FMU member of ``platform``'s library (``binaries/linux64/<model>.so``)."""
    return f"binaries/{platform}/{s.model_name}{'.dll' if platform.startswith('win') else '.so'}"


def built_hash(path: Path) -> str | None:
    """The source hash an FMU was built from (None: not built here, or unreadable)."""
    try:
        with zipfile.ZipFile(path) as z:
            return z.read(HASH_FILE).decode().strip()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None


def verify_fmu(path: Path, s: FmuSpec, build_hash: str) -> str | None:
    """What is wrong with the FMU at ``path`` as a build of ``s`` from ``build_hash``.

    None if it is sound: built from that hash, every zip member passes its CRC-32, the model
    description names the build's GUID, and each binary is pythonfmu's library as patched.
    """
    if not path.exists():
        return "new"
    if built_hash(path) != build_hash:
        return "sources changed"
    try:
        with zipfile.ZipFile(path) as z:
            bad = z.testzip()
            if bad is not None:
                return f"corrupt: member {bad} fails its CRC-32"
            guid = ET.fromstring(z.read("modelDescription.xml")).get("guid")
            if guid != build_guid(s.model_name, build_hash):
                return f"corrupt: modelDescription GUID {guid!r} is not the build's"
            for platform, known in LIBRARIES.items():
                if sha256(z.read(binary_name(s, platform))) != known.patched_sha256:
                    return f"corrupt: {binary_name(s, platform)} is not the patched library"
    except FileNotFoundError:
        return "new"
    except (OSError, KeyError, EOFError, zipfile.BadZipFile, zlib.error, ET.ParseError) as exc:
        return f"corrupt: {type(exc).__name__}: {exc}"
    return None


def _pythonfmu_build(script: Path, package_dir: Path, out: Path, tmp: Path) -> Path:
    """Run pythonfmu's builder, with its own temporary folder inside ``tmp``, and without
    leaving the staged folder on ``sys.path`` or the staged script and package in
    ``sys.modules`` (an FMU loaded later in this process imports its own copy)."""
    path, tempdir = list(sys.path), tempfile.tempdir
    staged = (script.stem, package_dir.name)
    tempfile.tempdir = str(tmp)
    try:
        return FmuBuilder.build_FMU(
            script, dest=out, project_files=[package_dir],
            canGetAndSetFMUstate=True, canSerializeFMUstate=True,
        )
    finally:
        tempfile.tempdir = tempdir
        sys.path[:] = path
        for name in [m for m in sys.modules if m.split(".")[0] in staged]:
            del sys.modules[name]


def remove_stale_parts(dest: Path) -> list[Path]:
    """Delete ``<model>.fmu.<pid>.part`` files in ``dest`` whose build process is gone."""
    removed: list[Path] = []
    for part in Path(dest).glob("*.fmu.*.part"):
        pid = part.suffixes[-2].lstrip(".")
        if pid.isdigit() and int(pid) != os.getpid() and not tempdirs.pid_alive(int(pid)):
            part.unlink(missing_ok=True)
            removed.append(part)
    return removed


def build_fmu(s: FmuSpec, dest: Path | None = None, force: bool = False) -> BuildResult:
    """Build one FMU into ``dest`` (default ``cosim.paths.fmu_dir()``) unless it is up to
    date and intact."""
    dest = Path(dest) if dest is not None else paths.fmu_dir()
    dest.mkdir(parents=True, exist_ok=True)
    target = dest / f"{s.model_name}.fmu"
    build_hash = source_hash(s)
    reason = "forced" if force else verify_fmu(target, s, build_hash)
    if reason is None:
        return BuildResult(s.model_name, target, built=False)
    with tempdirs.private_tempdir("build") as tmp:
        stage, out = tmp / "stage", tmp / "out"
        stage.mkdir()
        script = _stage(s, build_hash, stage)
        package_dir = stage / f"fcs_{s.model_name}_{build_hash}"
        raw = _pythonfmu_build(script, package_dir, out, tmp)
        partial = target.with_suffix(f".fmu.{os.getpid()}.part")  # concurrent builds
        try:
            with zipfile.ZipFile(raw) as zin:
                generated = ET.fromstring(zin.read("modelDescription.xml"))
                xml = model_description(s, generated, build_hash)
                for element in xml.iter():
                    element.text = element.tail = None
                text = parseString(ET.tostring(xml, "UTF-8")).toprettyxml(encoding="UTF-8")
                binaries = {binary_name(s, p): p for p in LIBRARIES}
                with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zout:
                    for item in zin.infolist():
                        if item.filename == "modelDescription.xml":
                            continue
                        data = zin.read(item.filename)
                        if item.filename in binaries:
                            data = patch_binary(binaries.pop(item.filename), data)
                        zout.writestr(item, data)
                    zout.writestr("modelDescription.xml", text)
                    zout.writestr(HASH_FILE, build_hash)
            if binaries:
                raise FileNotFoundError(f"pythonfmu wrote no {sorted(binaries)}")
            partial.replace(target)
        finally:
            partial.unlink(missing_ok=True)
    return BuildResult(s.model_name, target, built=True, reason=reason)


def build_all(
    dest: Path | None = None, force: bool = False, only: list[str] | None = None
) -> list[BuildResult]:
    """Build every catalog FMU (or those named in ``only``) into ``dest`` (default
    ``cosim.paths.fmu_dir()``); sweep what killed builds left."""
    dest = Path(dest) if dest is not None else paths.fmu_dir()
    tempdirs.sweep()
    remove_stale_parts(dest)
    return [
        build_fmu(s, dest, force) for s in CATALOG if only is None or s.model_name in only
    ]
