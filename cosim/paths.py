"""Where the project's files go: the FMU folder and the results folder, independent of the
current directory.

Each is chosen in this order: the command-line option (``--fmu-dir``, ``--output-dir``; the
CLI sets the environment variable, so worker processes see the same), the environment
variable (``COSIM_FMU_DIR``, ``COSIM_RESULTS_DIR``), then the project's own location: the
folder holding ``pyproject.toml`` above this package (``<project>/fmus``,
``<project>/results``), or for an installed, read-only copy a folder in the user's home
(``~/.local/share/frictioncosim``).
"""

from __future__ import annotations

import os
from pathlib import Path

FMU_DIR_VARIABLE = "COSIM_FMU_DIR"
RESULTS_DIR_VARIABLE = "COSIM_RESULTS_DIR"
PACKAGE = Path(__file__).resolve().parent


def project_root() -> Path:
    """The project's folder (with ``pyproject.toml``), else the user's data folder."""
    root = PACKAGE.parent
    if (root / "pyproject.toml").is_file() and os.access(root, os.W_OK):
        return root
    return Path.home() / ".local" / "share" / "frictioncosim"


def fmu_dir() -> Path:
    """The folder the FMUs are built into and looked up in (absolute)."""
    value = os.environ.get(FMU_DIR_VARIABLE)
    return Path(value).expanduser().resolve() if value else project_root() / "fmus"


def results_dir() -> Path:
    """The folder results are written under (absolute)."""
    value = os.environ.get(RESULTS_DIR_VARIABLE)
    return Path(value).expanduser().resolve() if value else project_root() / "results"


def plain_name(name: str) -> bool:
    """Whether ``name`` is one folder or file name, so ``folder / name`` stays inside
    ``folder``: not empty, not ``.`` or ``..``, no path separator, drive or NUL, no
    leading or trailing blank (a sweep's name becomes ``results/sweeps/<name>``)."""
    return (bool(name) and name not in (".", "..") and name == name.strip()
            and not any(c in name for c in "/\\:\0"))
