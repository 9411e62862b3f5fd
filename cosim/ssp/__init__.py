"""SSP packages both ways: read what other tools write, write what every master reads.

- ``read_ssp(path) -> (System, Experiment)`` and ``open_ssp(path)`` (the same, as a
  context manager that removes the extraction when it closes, with the warnings): an
  ``.ssp``, an ``.ssd`` file or a folder with ``SystemStructure.ssd``, SSP 1.0 or 2.0,
  nested systems flattened, parameters inline or from ``.ssv`` files through ``.ssm``
  mappings, transformations and unit conversions applied (``cosim.ssp.reader``).
- ``write_ssp(system, path, ...)``: a flat SSP 1.0 package with the step in the annotations
  of this project, libcosim and OMSimulator (``cosim.ssp.writer``); ``export_topology``
  writes a registered topology.

Extraction is private to each run (``cosim.ssp.package``); every malformed package is one
``TopologyError`` naming the element and the file.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..engine.system import System
from ..errors import TopologyError
from .package import Package, open_package
from .reader import (
    FMU_TYPE,
    OMS_ANNOTATION,
    OSP_ANNOTATION,
    STEP_ANNOTATION,
    Experiment,
    Reader,
)
from .schema import NS
from .writer import SCHEMA, check_fmus, export_topology, write_ssp

__all__ = ["FMU_TYPE", "NS", "OMS_ANNOTATION", "OSP_ANNOTATION", "SCHEMA", "STEP_ANNOTATION",
           "Experiment", "OpenedSSP", "check_fmus", "export_topology", "open_ssp", "read_ssp",
           "write_ssp"]


class OpenedSSP:
    """A package read into ``system`` and ``experiment``; ``warnings`` lists what was
    reported (unknown units, annotations not understood, ignored values). ``close()`` (or
    leaving the ``with`` block) removes the private extraction the FMUs were read from:
    run the system before."""

    def __init__(self, package: Package, system: System, experiment: Experiment,
                 warnings: list[str]) -> None:
        self.package = package
        self.system = system
        self.experiment = experiment
        self.warnings = warnings

    def close(self) -> None:
        self.package.close()

    def __enter__(self) -> OpenedSSP:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_ssp(path: str | os.PathLike[str], extract_to: str | os.PathLike[str] | None = None
             ) -> OpenedSSP:
    """Read the package ``path`` (``.ssp``, ``.ssd`` or folder); ``extract_to`` is a folder
    of the caller's for the extraction instead of a private one. The extraction is removed
    on any error."""
    package = open_package(path, extract_to)
    try:
        reader = Reader(package)
        system, experiment = reader.read()
    except TopologyError as exc:  # named by package member, not by the extraction folder
        package.close()
        raise TopologyError(package.shown(str(exc))) from None
    except BaseException:
        package.close()
        raise
    return OpenedSSP(package, system, experiment, reader.warnings)


def read_ssp(path: str | Path, extract_to: str | Path | None = None
             ) -> tuple[System, Experiment]:
    """Read the package ``path`` into a System and its Experiment; the FMUs stay extracted
    (in a private folder, unless ``extract_to``) until the process exits."""
    opened = open_ssp(path, extract_to)
    return opened.system, opened.experiment
