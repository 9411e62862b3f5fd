"""frictioncosim: FMI 2.0 co-simulation of friction models and compensators.

The package, by role (``docs/design.md``, "Layout"):

- ``engine``: topology, exchange plan, execution, coupling algorithms, hot path, master,
  observers and recorder;
- ``accuracy``: the monolithic reference, the kernel loop, the Richardson estimate, the
  coupling-error study;
- ``build``: the FMUs from the kernels (and the patched pythonfmu library);
- ``ssp``, ``check``, ``sweep``, ``studies``: SSP packages, the compliance suite, many
  runs, the robustness studies;
- ``topologies``, ``scenarios``, ``reporting``: the papers' loops, their runs, their
  reports; ``hosts``: other masters run on the exported packages;
- ``cli`` and ``reproduce``: the command line;
- shared by all: ``errors``, ``paths``, ``progress``, ``provenance``, ``tempdirs``,
  ``interrupt``.

The modules that moved into subpackages (``docs/CHANGELOG.md``) stay importable by their
old names, e.g. ``from cosim.master import simulate``: the name is the moved module itself,
resolved when first imported.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
from collections.abc import Sequence
from types import ModuleType

MOVED = {  # old module name -> where it lives now
    **{f"cosim.{m}": f"cosim.engine.{m}" for m in (
        "system", "plan", "execution", "algorithm", "hotpath", "codegen", "interpreter",
        "master", "observer", "recorder", "model_exchange", "units", "finite")},
    "cosim.reference": "cosim.accuracy.reference",
    "cosim.kernel_loop": "cosim.accuracy.kernel_loop",
    "cosim.richardson": "cosim.accuracy.richardson",
    "cosim.study": "cosim.accuracy.coupling_error",
    "cosim.pythonfmu_patch": "cosim.build.pythonfmu_patch",
    "cosim.fmu_env": "cosim.build.fmu_env",
    "cosim.libcosim_parity": "cosim.hosts.libcosim_parity",
    "cosim.ecos_host": "cosim.hosts.ecos_host",
    "cosim.foreign_packages": "cosim.hosts.foreign_packages",
    "cosim.report": "cosim.reporting.report",
    "cosim.metrics": "cosim.reporting.metrics",
}


class _Moved(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Imports an old module name as the module it moved to (the same object)."""

    def find_spec(self, fullname: str, path: Sequence[str] | None = None,
                  target: ModuleType | None = None) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        return importlib.import_module(MOVED[spec.name])

    def exec_module(self, module: ModuleType) -> None:
        """Nothing: the moved module ran when it was imported."""


if not any(isinstance(f, _Moved) for f in sys.meta_path):
    sys.meta_path.append(_Moved())
