"""Provenance: what a result was computed with, as one JSON-serializable record.

``provenance(system, parameters)`` names the project and its version, a hash of the
component and master sources (``components/**/*.py``, ``cosim/**/*.py``) and, per instance
of the system, the FMU's model name, its modelDescription GUID and the source hash it was
built from (``cosim.build.built_hash``). A sweep stores it with its rows and keys its runs
by it, so results computed by other code or other FMUs are never mixed up; ``differences``
says what changed between two records.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any

from .build import built_hash
from .system import System, model_description

ROOT = Path(__file__).resolve().parent.parent  # the directory holding components/ and cosim/
SOURCE_PACKAGES = ("components", "cosim")


def version() -> str:
    """The installed frictioncosim version ("unknown" when it is not installed)."""
    try:
        return metadata.version("frictioncosim")
    except metadata.PackageNotFoundError:
        return "unknown"


def source_files(root: Path = ROOT) -> list[Path]:
    """The component and master sources, sorted (``__pycache__`` excluded)."""
    return sorted(p for pkg in SOURCE_PACKAGES for p in (root / pkg).rglob("*.py")
                  if "__pycache__" not in p.parts)


def sources_hash(root: Path = ROOT) -> str:
    """sha256 over each source file's path (relative to ``root``) and bytes."""
    return _sources_hash(str(root), tuple((str(p), p.stat().st_mtime_ns)
                                          for p in source_files(root)))


@lru_cache(maxsize=8)
def _sources_hash(root: str, files: tuple[tuple[str, int], ...]) -> str:
    h = hashlib.sha256()
    for path, _ in files:
        p = Path(path)
        h.update(p.relative_to(root).as_posix().encode() + b"\0")
        h.update(p.read_bytes() + b"\0")
    return h.hexdigest()


def fmu_record(path: Path) -> dict[str, Any]:
    """Model name, GUID and build hash (None for an FMU not built here) of one FMU file."""
    md = model_description(path)
    return {"model": md.modelName, "guid": md.guid, "build": built_hash(path)}


def provenance(system: System | None = None, parameters: Mapping[str, Any] | None = None,
               fmu_dir: Path | None = None) -> dict[str, Any]:
    """The provenance record of a result (JSON-serializable).

    ``fmu_dir`` overrides where the system's FMUs are looked up; ``parameters`` (e.g. the
    per-run overrides) are stored as given.
    """
    record: dict[str, Any] = {"project": "frictioncosim", "version": version(),
                              "sources": sources_hash()}
    if system is not None:
        where = system.fmu_dir if fmu_dir is None else fmu_dir
        record["fmus"] = {i.name: {**fmu_record(i.fmu_path(where)), "interface": i.interface,
                                   "solver": None if i.solver is None else repr(i.solver)}
                          for i in system.instances}
    if parameters is not None:
        record["parameters"] = {k: (dict(v) if isinstance(v, Mapping) else v)
                                for k, v in parameters.items()}
    return record


def differences(a: Mapping[str, Any], b: Mapping[str, Any], prefix: str = "") -> list[str]:
    """What differs between two provenance records, one line per key ("" = the same)."""
    out = []
    for key in sorted(set(a) | set(b), key=str):
        name = f"{prefix}{key}"
        if key not in a or key not in b:
            out.append(f"{name}: only in the {'second' if key not in a else 'first'} record")
        elif isinstance(a[key], Mapping) and isinstance(b[key], Mapping):
            out += differences(a[key], b[key], f"{name}.")
        elif a[key] != b[key]:
            out.append(f"{name}: {a[key]!r} != {b[key]!r}")
    return out
