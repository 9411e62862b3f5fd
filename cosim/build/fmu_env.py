"""The environment a non-Python FMI host needs to load this project's pythonfmu FMUs.

A pythonfmu 0.7.0 binary (``binaries/linux64/<model>.so``, ``binaries/win64/<model>.dll``)
embeds CPython but does not link libpython: the host process must already have libpython of
the same minor version loaded with global symbols (``LD_PRELOAD``, or ``dlopen`` with
``RTLD_GLOBAL`` before loading the FMU), ``PYTHONHOME`` must point at that installation, and
``PYTHONPATH`` must reach numpy (the FMU resources carry pythonfmu's Python part and the
component's own package).
"""

from __future__ import annotations

import os
import shlex
import sys
import sysconfig
from pathlib import Path

from ..errors import OptionError


def libpython() -> Path:
    """The shared libpython of this interpreter (FileNotFoundError if it is static-only)."""
    libdir = Path(sysconfig.get_config_var("LIBDIR") or "")
    names = [sysconfig.get_config_var(k) for k in ("INSTSONAME", "LDLIBRARY")]
    for n in names:
        if n and (libdir / n).exists() and (n.endswith((".dll",)) or ".so" in n):
            return libdir / n
    raise OptionError(
        f"no shared libpython for {sys.version.split()[0]} in {libdir} "
        f"(Py_ENABLE_SHARED={sysconfig.get_config_var('Py_ENABLE_SHARED')}); the FMUs need an "
        f"interpreter built with --enable-shared")


def python_path() -> list[str]:
    """Directories a host's PYTHONPATH needs: numpy's site-packages (then pythonfmu's)."""
    import numpy
    import pythonfmu

    dirs: list[str] = []
    for mod in (numpy, pythonfmu):
        d = str(Path(str(mod.__file__)).resolve().parent.parent)
        if d not in dirs:
            dirs.append(d)
    return dirs


def environment() -> dict[str, str]:
    """Variable -> value for a host on this installation."""
    return {
        "LD_PRELOAD": str(libpython()),
        "PYTHONHOME": sys.base_prefix,
        "PYTHONPATH": os.pathsep.join(python_path()),
    }


def exports() -> str:
    """``export VAR=value`` lines (POSIX shell) for this installation."""
    env = environment()
    lines = [f"# pythonfmu FMUs of this project, Python {sys.version.split()[0]} "
             f"({sys.platform}); binaries shipped: linux64, win64"]
    lines += [f"export {k}={shlex.quote(v)}" for k, v in env.items()]
    return "\n".join(lines)
