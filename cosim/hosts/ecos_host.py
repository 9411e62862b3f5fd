"""A third FMI host for the exported packages: Ecos (``ecospy`` on PyPI, CLI ``ecos simulate``).

Ecos is a C++ co-simulation engine. Its wheel ships the ``ecos`` command line program in the
package's ``binaries/`` folder, but installs it without the executable bit, and the program
needs ``libtbb.so.12``, which the ``tbb`` wheel installs into ``<env>/lib`` (a system
``libtbb12`` does as well). ``ecos_program`` copies the program into a folder of the caller's
and makes it executable; ``run_ecos`` runs a package there with ``LD_LIBRARY_PATH=<env>/lib``
and the environment the pythonfmu FMUs need (``cosim.fmu_env``), and reads its CSV.

What Ecos does with a package, from its sources (``src/ecos/ssp/ssp.cpp``,
``src/ecos/simulation.cpp``): it reads SSP 1.0 only, the components of the root system
(no nested systems, no system connectors), connections between components with an
``ssc:LinearTransformation``, the parameter sets of each component's ``ParameterBindings``
(inline or ``source``) and ``osp:StepSizeHint``. It applies one parameter set by name to every
component that has one of that name (``--parameterSet NAME``), none without it. Each step it
steps every FMU and reads its outputs, copies them to the connected inputs, then sets those
inputs and reads every output again: the dynamics are this master's ``delayed`` mode, and the
CSV shows an output that depends directly on a connected input after the new inputs are set
(the delayed mode records it before). It writes ``<package>.csv`` in its working folder, each
value with six decimals.
"""

from __future__ import annotations

import csv
import importlib.util
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np

from ..build.fmu_env import environment
from ..engine.system import System
from ..errors import OptionError, RunError

PRINT_PRECISION = 5e-7  # half a unit of the sixth decimal the CSV writes
TIMEOUT = 600.0  # s: a run of one package


def library_dir() -> Path:
    """``<env>/lib``, where the ``tbb`` wheel puts ``libtbb.so.12``."""
    return Path(sys.prefix) / "lib"


def ecos_program(workdir: Path) -> Path:
    """The ``ecos`` program copied into ``workdir`` and made executable (OptionError with the
    reason when ``ecospy`` is not installed or its program cannot run here)."""
    spec = importlib.util.find_spec("ecospy")  # found, not imported: that needs libtbb loaded
    folders = list(spec.submodule_search_locations or []) if spec else []
    source = next((Path(f) / "binaries" / "ecos" for f in folders
                   if (Path(f) / "binaries" / "ecos").is_file()), None)
    if source is None:
        raise OptionError("the ecos program is not installed (pip install ecospy tbb)")
    workdir.mkdir(parents=True, exist_ok=True)
    program = workdir / "ecos"
    shutil.copyfile(source, program)
    program.chmod(program.stat().st_mode | stat.S_IXUSR)
    try:
        done = subprocess.run([str(program), "--version"], env=_environment(),
                              capture_output=True, text=True, timeout=60)
    except OSError as exc:
        raise OptionError(f"{source} cannot run here: {exc}") from None
    if done.returncode != 0:
        why = (done.stderr or done.stdout).strip().splitlines()
        raise OptionError(f"{source} cannot run here: {why[0] if why else done.returncode}")
    return program


def _environment() -> dict[str, str]:
    env = {**os.environ, **environment()}
    env["LD_LIBRARY_PATH"] = os.pathsep.join(
        p for p in (str(library_dir()), os.environ.get("LD_LIBRARY_PATH", "")) if p)
    return env


def run_ecos(program: Path, ssp: Path, stop: float, step: float, parameter_set: str,
             workdir: Path) -> dict[str, np.ndarray]:
    """Run ``ssp`` for ``round(stop / step)`` steps (``ecos simulate --noParallel
    --parameterSet parameter_set``) in ``workdir``; ``"time"`` and each variable as
    ``"instance.variable"`` -> its values, row 0 after initialization, row k after k steps.

    Ecos steps while ``t + step < stopTime`` with ``t`` summed step by step, so the stop time
    given to it is half a step beyond the last one (the exact stop would lose the last step
    to round-off).
    """
    n = round(stop / step)
    workdir.mkdir(parents=True, exist_ok=True)
    cmd = [str(program), "simulate", "--path", str(Path(ssp).resolve()), "--noParallel",
           "--stepSize", repr(step), "--stopTime", repr((n + 0.5) * step),
           "--parameterSet", parameter_set]
    done = subprocess.run(cmd, cwd=workdir, env=_environment(), capture_output=True,
                          text=True, timeout=TIMEOUT)
    out = workdir / f"{Path(ssp).stem}.csv"
    if done.returncode != 0 or not out.is_file():
        lines = (done.stderr or done.stdout).strip().splitlines()
        raise RunError(f"ecos simulate {ssp} exited {done.returncode}: "
                       f"{lines[-1] if lines else 'no message'}")
    with open(out, newline="") as f:
        rows = [[x.strip() for x in row] for row in csv.reader(f)]
    names = [h.split("[", 1)[0].replace("::", ".") for h in rows[0]]
    data = np.array([[float(x) for x in row] for row in rows[1:]])
    if len(data) != n + 1:
        raise RunError(f"ecos simulate {ssp}: {len(data)} rows for {n} steps")
    return {name: data[:, j] for j, name in enumerate(names) if name != "iterations"}


def recorded_alike(system: System) -> list[str]:
    """The outputs Ecos and the delayed mode record at the same point of a step: those that
    depend directly on no connected input (ModelStructure), as ``"instance.variable"``."""
    vs = system.validate()
    out = []
    for inst in system.instances:
        fed = set(vs.connected_inputs(inst.name))
        out += [f"{inst.name}.{o}" for o, deps in vs.direct_dependencies(inst.name).items()
                if not fed.intersection(deps)]
    return out
