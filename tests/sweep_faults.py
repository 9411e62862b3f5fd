"""Test-only pieces of a sweep that fail on purpose (tests/test_sweep.py).

``loop`` is the presliding loop made by a Python factory; a ``pid.u_min`` of ``INCONSISTENT``
lies in its declared range but above ``u_max``, which the PID FMU refuses at
fmi2ExitInitializationMode (an FMU error). ``faulty`` is a user metric that, in the
worker process, dereferences a null pointer (a real SIGSEGV), hangs or raises when the
PID's derivative gain has one of the magic values below; otherwise it returns the final |e|.
``outputs_seen`` counts the outputs a run recorded. ``gated`` is a metric that holds its run
until the test lets it pass (``Gate``), so a test can stop a sweep, or kill a worker, while
runs are certainly in flight. ``kill_spec`` is the sweep the resume test stops and restarts.
"""

from __future__ import annotations

import ctypes
import dataclasses
import os
import time
import uuid
from pathlib import Path

import numpy as np

from cosim.engine.recorder import Result
from cosim.engine.system import System
from cosim.sweep import MetricSpec, SweepSpec, Values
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


class Gate:
    """A folder a test controls: ``tickets(n)`` lets n more runs pass, ``open()`` all of
    them; ``waiting()`` is how many runs (worker processes) wait at it now."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)

    def tickets(self, n: int) -> None:
        for _ in range(n):
            (self.folder / f"ticket-{uuid.uuid4().hex}").touch()

    def open(self) -> None:
        (self.folder / "open").touch()

    def waiting(self) -> int:
        return len(list(self.folder.glob("waiting-*")))

    def wait(self, limit: float = 300.0) -> None:
        """In a run: return once a ticket is taken or the gate is open (``limit`` s at
        most, so a forgotten gate cannot hold a worker for good)."""
        mark = self.folder / f"waiting-{os.getpid()}"
        mark.touch()
        try:
            deadline = time.monotonic() + limit
            while time.monotonic() < deadline and not (self.folder / "open").exists():
                for ticket in self.folder.glob("ticket-*"):
                    try:  # a rename succeeds for one taker only
                        ticket.rename(self.folder / f"taken-{uuid.uuid4().hex}")
                        return
                    except FileNotFoundError:
                        continue
                time.sleep(0.01)
        finally:
            mark.unlink(missing_ok=True)


def gated(result: Result, gate: str) -> float:
    """The final |e|, once the run may pass the gate (folder ``gate``, see ``Gate``)."""
    Gate(Path(gate)).wait()
    return float(np.abs(result["pid.e"][-1]))


def kill_spec(fmu_dir: Path, gate: Path) -> SweepSpec:
    """24 runs of 0.5 s, each held at ``gate`` (the sweep that tests/test_sweep.py stops
    and resumes)."""
    return SweepSpec(topology="presliding", fmu_dir=fmu_dir, stop=0.5, name="kill",
                     parameters={"friction.S": Values(tuple(1e3 + 10.0 * k
                                                            for k in range(24)))},
                     metrics=(MetricSpec("rmd", "rmd"),
                              MetricSpec("gated", function="sweep_faults:gated",
                                         options={"gate": str(gate)})),
                     signals={"error": "pid.e"})
