"""Every FMU this project builds: the entries of all modules in ``components/catalogs/``."""

from __future__ import annotations

import importlib
import pkgutil

from . import catalogs
from .catalog_types import FmuSpec

__all__ = ["CATALOG", "FmuSpec", "spec"]


def _collect() -> tuple[FmuSpec, ...]:
    entries: list[FmuSpec] = []
    for info in sorted(pkgutil.iter_modules(catalogs.__path__), key=lambda i: i.name):
        entries += importlib.import_module(f"{catalogs.__name__}.{info.name}").ENTRIES
    names = [e.model_name for e in entries]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"FMU names defined twice in components/catalogs: {dup}")
    return tuple(entries)


CATALOG: tuple[FmuSpec, ...] = _collect()


def spec(model_name: str) -> FmuSpec:
    """The catalog entry of ``model_name``."""
    for s in CATALOG:
        if s.model_name == model_name:
            return s
    raise KeyError(f"no FMU named {model_name!r} in the catalog")
