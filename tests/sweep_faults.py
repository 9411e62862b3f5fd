"""Test-only pieces of a sweep that fail on purpose (tests/test_sweep.py).

``loop`` is the presliding loop made by a Python factory; a ``pid.u_min`` of ``INCONSISTENT``
lies in its declared range but above ``u_max``, which the PID FMU refuses at
fmi2ExitInitializationMode (an FMU error). ``faulty`` is a user metric that, in the
worker process, dereferences a null pointer (a real SIGSEGV), hangs or raises when the
PID's derivative gain has one of the magic values below; otherwise it returns the final |e|.
``outputs_seen`` counts the outputs a run recorded. ``kill_spec`` is the sweep the resume
test stops and restarts.
"""

from __future__ import annotations

import ctypes
import dataclasses
import time
from pathlib import Path

import numpy as np

from cosim.recorder import Result
from cosim.sweep import MetricSpec, SweepSpec, Values
from cosim.system import System
from cosim.topologies.presliding import presliding_loop

CRASH, HANG, RAISE = 91.0, 92.0, 93.0  # pid.Kd values that make ``faulty`` fail
INCONSISTENT = 1e13  # pid.u_min above the PID's u_max = 1e12 N


def loop(fmu_dir: str = "fmus") -> System:
    """The presliding loop (S = 1e3 1/m), PID output limits +-1e12 N, FMUs in ``fmu_dir``."""
    system = presliding_loop(S=1e3).with_parameters("pid", u_min=-1e12, u_max=1e12)
    return dataclasses.replace(system, fmu_dir=Path(fmu_dir))


def faulty(result: Result) -> float:
    kd = result.info["parameters"]["pid.Kd"]
    if kd == CRASH:
        ctypes.string_at(0)  # a null-pointer read: SIGSEGV in this worker process
    if kd == HANG:
        time.sleep(3600.0)
    if kd == RAISE:
        raise ValueError("an injected metric error")
    return float(np.abs(result["pid.e"][-1]))


def outputs_seen(result: Result) -> float:
    """How many outputs the run recorded (a metric that names what it reads gets those)."""
    return float(len(result.names))


def kill_spec(fmu_dir: Path) -> SweepSpec:
    """24 runs of 0.5 s (the sweep that tests/test_sweep.py stops and resumes)."""
    return SweepSpec(topology="presliding", fmu_dir=fmu_dir, stop=0.5, name="kill",
                     parameters={"friction.S": Values(tuple(1e3 + 10.0 * k
                                                            for k in range(24)))},
                     metrics=(MetricSpec("rmd", "rmd"),), signals={"error": "pid.e"})
