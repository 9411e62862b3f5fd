"""Paper scenarios: each module here defines NAME, TITLE and ``run(out_dir, quick) -> Outcome``.

Modules are discovered, so adding a scenario is adding a file.
"""

from __future__ import annotations

import importlib
import pkgutil
from types import ModuleType


def _discover() -> dict[str, ModuleType]:
    found = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
        module = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(module, "NAME") and hasattr(module, "run"):
            found[module.NAME] = module
    return found


SCENARIOS: dict[str, ModuleType] = _discover()
