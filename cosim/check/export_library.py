"""``fmi.export-library``: the known defects of the export library an FMU carries.

Some defects cannot be measured by calling the FMU without killing the host: pythonfmu
0.7.0's ``fmi2Instantiate`` crashes (SIGSEGV) on valid file URIs other than ``file:///DIR``
and on a missing resources folder. They are reported from the library itself, recognised
by its SHA-256 as shipped or as patched by this project (``cosim.pythonfmu_patch``); the
write-up is ``docs/pythonfmu_defects.md``, section 7.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from ..build.pythonfmu_patch import LIBRARIES, PYTHONFMU_VERSION
from .fmu import FmuInfo
from .results import Verdict, passed

# what the host must avoid with pythonfmu 0.7.0's library (docs/pythonfmu_defects.md, 7)
DEFECTS = (
    "fmi2Instantiate crashes (SIGSEGV) for a resource URI other than file:///DIR "
    "(file:/DIR and file://localhost/DIR are valid, RFC 8089) and for a missing resources "
    "folder: pass file:///DIR/resources of the unzipped FMU",
    "fmi2Instantiate ignores fmuGUID: a wrong GUID is accepted",
    "fmi2SetFMUstate(c, NULL) returns fmi2Fatal (the instance is then unusable)",
)


def known_libraries(unzip_dir: str | Path) -> list[tuple[str, bool]]:
    """(platform, patched) for each library under ``binaries/`` that is pythonfmu
    0.7.0's export library, as shipped (False) or as patched here (True)."""
    found = []
    for lib in sorted(Path(unzip_dir, "binaries").glob("*/*")):
        known = LIBRARIES.get(lib.parent.name)
        if known is None or not lib.is_file():
            continue
        digest = hashlib.sha256(lib.read_bytes()).hexdigest()
        if digest in (known.sha256, known.patched_sha256):
            found.append((lib.parent.name, digest == known.patched_sha256
                          and known.patches != ()))
    return found


def export_library(info: FmuInfo) -> Verdict:
    """A warning listing the known defects when the FMU carries pythonfmu 0.7.0's library."""
    found = known_libraries(info.unzip_dir)
    data = {"libraries": [{"platform": p, "patched": patched} for p, patched in found]}
    if not found:
        return passed(f"no export library of pythonfmu {PYTHONFMU_VERSION} (its known defects "
                      f"do not apply)", data=data)
    which = ", ".join(f"{p} ({'patched by cosim build' if patched else 'as shipped'})"
                      for p, patched in found)
    return passed(f"pythonfmu {PYTHONFMU_VERSION} export library: {which}; "
                  f"docs/pythonfmu_defects.md", data=data, warnings=list(DEFECTS))
