"""Every FMU this project builds: the entries of all modules in ``components/catalogs/``."""

from __future__ import annotations

import importlib
import pkgutil
from typing import Any

from . import catalogs
from .catalog_types import FmuSpec
from .kernel import Kernel

__all__ = ["CATALOG", "FmuSpec", "adapter_class", "kernel_of", "spec"]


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


def adapter_class(s: FmuSpec) -> Any:
    """Import the adapter class (a ``components.fmu.KernelSlave``) named by a catalog entry."""
    module, cls = s.adapter.split(":")
    return getattr(importlib.import_module(f"{__package__}.{module}"), cls)


def kernel_of(s: FmuSpec) -> type[Kernel]:
    """The kernel class behind a catalog entry."""
    kernel: type[Kernel] = adapter_class(s).kernel_class
    return kernel
