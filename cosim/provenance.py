"""Provenance: what a result was made with, as one JSON-safe record.

``provenance(system, parameters, fmu_dir)`` is the project's one description of where a
result comes from; reports, the coupling-error study and the sweep engine store it beside
what they write and compare it before reusing anything:

- ``project``, ``version``: the package and its version;
- ``sources``: a SHA-256 over every Python source of ``components/`` and ``cosim/`` (path
  and bytes), the code the FMUs are built from and the master, reference and metrics that
  make the numbers. It is deliberately conservative: any edit makes older results stale;
- ``python`` and ``dependencies``: the interpreter and the versions of the libraries the
  numbers depend on;
- with a system, ``fmus``: per instance the FMU's model name, GUID and build hash (the
  source hash ``cosim build`` stamps into it; None for an FMU from another tool), its
  parameters, its own step, its interface and solver, and ``connections``;
- with ``parameters``, ``parameters``: whatever else defines the run (a study case, a
  sweep point), made JSON-safe.

``differences(recorded, current)`` lists what differs between two records, one line per
differing entry; an empty list means the records match.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.metadata
import math
import platform
from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .engine.system import System

ROOT = Path(__file__).resolve().parent.parent
SOURCE_PACKAGES = ("components", "cosim")
DEPENDENCIES = ("pythonfmu", "fmpy", "numpy", "scipy", "control")


def version() -> str:
    """The installed package's version, else the one in ``pyproject.toml``."""
    try:
        return importlib.metadata.version("frictioncosim")
    except importlib.metadata.PackageNotFoundError:
        for line in (ROOT / "pyproject.toml").read_text().splitlines():
            if line.startswith("version"):
                return line.split("=", 1)[1].strip().strip('"')
        return "unknown"


def sources_hash(root: Path = ROOT) -> str:
    """SHA-256 (first 16 hex digits) of every ``*.py`` under components/ and cosim/ (path
    and bytes; recomputed only when a file's modification time changes)."""
    files = tuple((str(f), f.stat().st_mtime_ns) for package in SOURCE_PACKAGES
                  for f in sorted((root / package).rglob("*.py")))
    return _sources_hash(str(root), files)


@lru_cache(maxsize=8)
def _sources_hash(root: str, files: tuple[tuple[str, int], ...]) -> str:
    h = hashlib.sha256()
    for path, _ in files:
        f = Path(path)
        h.update(f.relative_to(root).as_posix().encode() + b"\0")
        h.update(f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def _versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {}
    for name in DEPENDENCIES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def _fmu(path: Path) -> dict[str, Any]:
    from .build import built_hash
    from .engine.system import model_description

    if not path.exists():
        return {"model": path.stem, "guid": None, "build": None, "missing": str(path)}
    md = model_description(path)
    return {"model": md.modelName, "guid": md.guid, "build": built_hash(path)}


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON data: mappings with string keys, lists, numbers, strings;
    dataclasses as dicts, paths as strings, non-finite floats as strings."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return jsonable(dataclasses.asdict(value))
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int):
        return int(value)
    try:
        x = float(value)
    except (TypeError, ValueError):
        return str(value)
    return x if math.isfinite(x) else repr(x)


def provenance(system: System | None = None, parameters: Mapping | None = None,
               fmu_dir: Path | None = None) -> dict[str, Any]:
    """The provenance record of a result made from ``system`` (its FMUs looked up in
    ``fmu_dir``, default the system's own) with ``parameters``; JSON-serializable."""
    record: dict[str, Any] = {
        "project": "frictioncosim",
        "version": version(),
        "sources": sources_hash(),
        "python": platform.python_version(),
        "dependencies": _versions(),
    }
    if system is not None:
        folder = Path(fmu_dir) if fmu_dir is not None else system.fmu_dir
        fmus = {}
        for inst in system.instances:
            entry = _fmu(inst.fmu_path(folder))
            entry["parameters"] = jsonable(dict(sorted(inst.parameters.items())))
            entry["step"] = inst.step
            entry["interface"] = inst.interface
            entry["solver"] = jsonable(inst.solver)
            fmus[inst.name] = entry
        record["fmus"] = fmus
        record["connections"] = [str(c) for c in system.connections]
    if parameters is not None:
        record["parameters"] = jsonable(parameters)
    return record


def differences(recorded: Mapping[str, Any] | None, current: Mapping[str, Any],
                prefix: str = "") -> list[str]:
    """What differs between two provenance records: one ``key: recorded -> current`` line
    per differing leaf (nested keys dotted); [] when they match."""
    if recorded is None:
        return [f"{prefix or 'record'}: none recorded"]
    out = []
    for key in sorted(set(recorded) | set(current), key=str):
        name = f"{prefix}{key}"
        a, b = recorded.get(key, "<absent>"), current.get(key, "<absent>")
        if isinstance(a, Mapping) and isinstance(b, Mapping):
            out += differences(a, b, f"{name}.")
        elif a != b:
            out.append(f"{name}: {_short(a)} -> {_short(b)}")
    return out


def _short(value: Any, width: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."
