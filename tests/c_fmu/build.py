"""Build the project's C test FMUs: FMI 2.0 FMUs written in C by hand, "from another tool".

The sources are beside this module: ``fmu.c`` (every FMI 2.0 function, generic), ``model.h``
(its contract with a model), the models ``inertia.c``, ``endstop.c`` and ``add.c``, and one
hand-written model description per FMU (``Inertia.xml``, ``Mass.xml``, ``EndStop.xml``).
The FMI headers are the ones fmpy ships (``fmpy/c-code``).

- ``Inertia``: rotating inertia in the Modelica flange convention, J a = tau + tau_load;
  Co-Simulation and Model Exchange.
- ``Mass``: its translational twin (``inertia.c`` built with ``-DTRANSLATIONAL``),
  m a = f + f_load; Co-Simulation and Model Exchange.
- ``EndStop``: a mass against an end stop with a state event (impact) and a time event
  (force step); Model Exchange only.
- ``Add``: a pure direct feedthrough, y = k1 u1 + k2 u2 (as Modelica.Blocks.Math.Add);
  Co-Simulation only. A chain of them is what the master's own cost is measured on
  (``bench/bench_master.py``).
- ``Stair``: a counter that goes up every second and ends the simulation at ``t_end``
  (fmi2Discard + fmi2Terminated in CS, terminateSimulation in ME, as the FMI standard's
  Reference FMU Stair), with a Real copy that turns NaN from ``t_nan`` on without refusing
  the step; Co-Simulation and Model Exchange.

Quirks, each a variant of any model (``build_c_fmu(..., quirks=(...))``, named in the file
name), reproduce behaviours of other tools' FMUs that FMI 2.0 allows:

- ``once``: ``canBeInstantiatedOnlyOncePerProcess="true"``; a second fmi2Instantiate in a
  process returns NULL;
- ``positive_step``: a communication step of 0 refused with fmi2Error (FMI 2.0 4.2.2: the
  step must be > 0), as the FMI standard's Reference FMUs do;
- ``lenient``: non-finite inputs and parameters accepted (FMI 2.0 does not require refusing
  them).

Every message goes to the logger as a printf format with its arguments (``say`` in
``fmu.c``), as the Reference FMUs send theirs: the host's logger must format them.

``build_c_fmu(name, dest)`` compiles with the system C compiler (``$CC``, else gcc) into
``binaries/linux64/<modelIdentifier>.so`` and zips the FMU; it raises
``CompilerUnavailable`` (with the reason) where there is no compiler or the platform is not
Linux x86-64, so tests can skip cleanly. Tests and the bench import it: from ``tests/``
(pytest puts it on ``sys.path``) as ``c_fmu.build``.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent


@dataclass(frozen=True)
class CModel:
    """One C test FMU: its model source, model description, defines and interfaces."""

    source: str
    description: str
    defines: tuple[str, ...]
    interfaces: tuple[str, ...]


MODELS: dict[str, CModel] = {
    "Inertia": CModel("inertia.c", "Inertia.xml", (), ("cs", "me")),
    "Mass": CModel("inertia.c", "Mass.xml", ("TRANSLATIONAL",), ("cs", "me")),
    "EndStop": CModel("endstop.c", "EndStop.xml", (), ("me",)),
    "Add": CModel("add.c", "Add.xml", (), ("cs",)),
    "Stair": CModel("stair.c", "Stair.xml", ("NON_FINITE_OUTPUTS", "MODEL_ENDS"), ("cs", "me")),
}
_ELEMENT = {"cs": "CoSimulation", "me": "ModelExchange"}
QUIRKS = {"once": "ONCE_PER_PROCESS", "positive_step": "POSITIVE_STEP",
          "lenient": "ACCEPT_NON_FINITE"}  # quirk -> the define fmu.c reads
_FLAGS = ("-std=c99", "-shared", "-fPIC", "-O2", "-ffp-contract=off", "-Wall", "-Wextra",
          "-Werror")


class CompilerUnavailable(RuntimeError):
    """The C test FMUs cannot be built here (the message says why)."""


def compiler() -> str | None:
    """Path of the C compiler (``$CC`` if set, else gcc), or None."""
    return shutil.which(os.environ.get("CC", "gcc"))


def unavailable_reason() -> str | None:
    """Why the C test FMUs cannot be built on this machine, or None if they can."""
    if not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")):
        return (f"the C test FMUs are built for linux64 only (this is {sys.platform} "
                f"{platform.machine()})")
    if compiler() is None:
        return f"no C compiler: {os.environ.get('CC', 'gcc')!r} is not on PATH"
    return None


def fmi_headers() -> Path:
    """The FMI 2.0 headers shipped with fmpy."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def fmu_file_name(name: str, interfaces: Sequence[str], can_get_set_state: bool,
                  quirks: Sequence[str] = ()) -> str:
    """``Inertia.fmu`` for everything the model offers, else e.g. ``Inertia_me_nostate.fmu``
    (``Add_once.fmu`` with a quirk)."""
    parts = [name]
    if set(interfaces) != set(MODELS[name].interfaces):
        parts += sorted(interfaces)
    if not can_get_set_state:
        parts.append("nostate")
    parts += sorted(quirks)
    return "_".join(parts) + ".fmu"


def model_description(name: str, interfaces: Sequence[str], can_get_set_state: bool,
                      quirks: Sequence[str] = ()) -> bytes:
    """The hand-written description with the interfaces not built removed (and
    ``canGetAndSetFMUstate="false"``, ``canSerializeFMUstate="false"`` without state;
    ``canBeInstantiatedOnlyOncePerProcess="true"`` with the quirk ``once``)."""
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    root = ET.parse(HERE / MODELS[name].description, parser).getroot()
    for kind, tag in _ELEMENT.items():
        element = root.find(tag)
        if element is None:
            continue
        if kind not in interfaces:
            root.remove(element)
            continue
        if not can_get_set_state:
            element.set("canGetAndSetFMUstate", "false")
            element.set("canSerializeFMUstate", "false")
        if "once" in quirks:
            element.set("canBeInstantiatedOnlyOncePerProcess", "true")
    text: bytes = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    return text


def _model_identifier(description: bytes) -> str:
    root = ET.fromstring(description)
    ids = {e.get("modelIdentifier") for e in root if e.tag in _ELEMENT.values()}
    if len(ids) != 1 or None in ids:
        raise ValueError(f"model description declares model identifiers {sorted(map(str, ids))}")
    return str(ids.pop())


def _command(cc: str, model: CModel, interfaces: Sequence[str], can_get_set_state: bool,
             output: Path, quirks: Sequence[str] = ()) -> list[str]:
    defines = [f"-D{d}" for d in model.defines]
    defines += [f"-D{QUIRKS[q]}" for q in sorted(quirks)]
    defines += [f"-DFMI_{kind.upper()}" for kind in sorted(interfaces)]
    if can_get_set_state:
        defines.append("-DFMI_STATE")
    return [cc, *_FLAGS, f"-I{fmi_headers()}", f"-I{HERE}", *defines, "-o", str(output),
            str(HERE / "fmu.c"), str(HERE / model.source), "-lm"]


def build_c_fmu(name: str, dest: str | os.PathLike[str],
                interfaces: Sequence[str] | None = None, can_get_set_state: bool = True,
                fmu_name: str | None = None, quirks: Sequence[str] = ()) -> Path:
    """Build C test FMU ``name`` (a key of ``MODELS``) into directory ``dest``; its path.

    ``interfaces``: ``("cs",)``, ``("me",)`` or both (default: all the model offers);
    ``can_get_set_state=False`` builds the variant whose description says
    ``canGetAndSetFMUstate="false"`` and whose binary refuses ``fmi2GetFMUstate`` and
    friends. ``quirks``: keys of ``QUIRKS``. ``fmu_name`` overrides the file name (default
    ``fmu_file_name``). An FMU
    already at the path, built from the same sources and options, is kept.
    """
    if name not in MODELS:
        raise ValueError(f"no C test FMU named {name!r} (known: {', '.join(MODELS)})")
    model = MODELS[name]
    chosen = tuple(sorted(set(model.interfaces if interfaces is None else interfaces)))
    if not chosen or not set(chosen) <= set(model.interfaces):
        raise ValueError(f"{name} offers interfaces {model.interfaces}, not {interfaces}")
    unknown = sorted(set(quirks) - set(QUIRKS))
    if unknown:
        raise ValueError(f"no quirk {unknown[0]!r} (known: {', '.join(QUIRKS)})")
    reason = unavailable_reason()
    if reason:
        raise CompilerUnavailable(reason)
    cc = str(compiler())
    description = model_description(name, chosen, can_get_set_state, quirks)
    identifier = _model_identifier(description)
    path = Path(dest) / (fmu_name or fmu_file_name(name, chosen, can_get_set_state, quirks))

    stamp = hashlib.sha256(description)
    for f in ("fmu.c", "model.h", model.source, "build.py"):
        stamp.update((HERE / f).read_bytes())
    stamp.update(" ".join(_command(cc, model, chosen, can_get_set_state, Path("x"),
                                   quirks)).encode())
    comment = f"frictioncosim tests/c_fmu {stamp.hexdigest()}".encode()
    if path.exists():
        with zipfile.ZipFile(path) as z:
            if z.comment == comment:
                return path

    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"c_fmu_{name}_") as tmp:
        binary = Path(tmp) / f"{identifier}.so"
        run = subprocess.run(_command(cc, model, chosen, can_get_set_state, binary, quirks),
                             capture_output=True, text=True, timeout=300)
        if run.returncode != 0:
            raise RuntimeError(f"compiling C test FMU {name} failed:\n{run.stderr}")
        partial = Path(tmp) / path.name
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", description)
            z.write(binary, f"binaries/linux64/{identifier}.so")
            z.comment = comment
        shutil.move(str(partial), path)
    return path
