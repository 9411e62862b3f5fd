"""Shared fixtures and helpers of the test suite.

- ``fmu_dir``: builds every catalog FMU into ``<repo>/fmus`` once per session (skips
  up-to-date ones) and returns the directory.
- ``catalog_check(model)``: the ``cosim check`` report of a catalog FMU, made once per
  session (every check in a forked child, ``cosim.check``).
- ``FmuInstance`` / ``open_fmu``: one FMU instance driven directly through fmpy's
  ``FMU2Slave``, with every (status, message) the FMU logs captured, initialized with the
  given parameters and cleaned up (terminate, freeInstance) on ``close``.
- ``isolated(fn, ...)``: runs ``fn`` in a forked child process and returns its (picklable)
  result. Every test that instantiates an FMU does so in a child, so that a crash inside
  an FMU's native code (pythonfmu 0.7.0 segfaulted on a second instance of one FMU before
  the workaround in ``components/fmu.py``) fails that test instead of killing the session,
  and so that no test depends on FMU libraries or script modules another test left loaded.
  The parent process only builds FMUs and reads model descriptions. Repeated runs within
  one process are tested explicitly (``test_master.py``).
"""

from __future__ import annotations

import dataclasses
import math
import os
import pickle
import shutil
import signal
import struct
import traceback
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from cosim.build import build_all
from cosim.engine.execution import capturing_callbacks, remove_extractions
from cosim.engine.system import System

REPO = Path(__file__).resolve().parent.parent

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4


# --- building ---------------------------------------------------------------------------
@pytest.fixture(scope="session")
def fmu_dir() -> Path:
    """Every catalog FMU built into ``<repo>/fmus`` (unchanged ones are skipped)."""
    dest = REPO / "fmus"
    results = build_all(dest=dest)
    for r in results:
        assert r.path.exists(), f"{r.model_name} was not built"
    return dest


@pytest.fixture(scope="session")
def catalog_check(fmu_dir: Path) -> Callable[[str], Any]:
    """``cosim check`` of a catalog FMU (``cosim.check.check_fmu``), made once per session:
    the compliance, misuse and fuzz tests read the same report. The foreign-state misuse
    cases get UnitMass's state (StepTranslational's for UnitMass)."""
    from cosim.check import check_fmu

    reports: dict[str, Any] = {}

    def report(model: str) -> Any:
        if model not in reports:
            donor = "UnitMass" if model != "UnitMass" else "StepTranslational"
            reports[model] = check_fmu(fmu_dir / f"{model}.fmu",
                                       donor=fmu_dir / f"{donor}.fmu")
        return reports[model]

    return report


def in_dir(system: System, fmu_dir: Path) -> System:
    """``system`` with its FMUs looked up in ``fmu_dir`` (independent of the cwd)."""
    return dataclasses.replace(system, fmu_dir=fmu_dir)


@pytest.fixture
def no_instantiation(monkeypatch):
    """Make any attempt of the master to create an execution fail the test."""
    import cosim.engine.master

    def forbidden(*args, **kwargs):
        raise AssertionError("the master instantiated FMUs for an invalid system")

    monkeypatch.setattr(cosim.engine.master, "Execution", forbidden)


# --- process isolation ------------------------------------------------------------------
def _mutmut_hits() -> set[str] | None:
    """Under mutmut's stats run (``docs/design.md``, "Mutation testing"), the mutated
    functions this process has reached: mutmut keeps them in memory, so a forked child
    hands its own back to the parent, else mutmut would not know which tests cover them."""
    if os.environ.get("MUTANT_UNDER_TEST") != "stats":
        return None
    from mutmut.state import state

    hits: set[str] = state()._stats
    return hits


def isolated(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """Run ``fn(*args, **kwargs)`` in a forked child; return its result or fail the test.

    An exception in the child (an assertion included) fails the calling test with the
    child's traceback; a child killed by a signal (a crash inside an FMU) fails it too.
    """
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # child
        os.close(r)
        try:
            try:
                payload = (True, fn(*args, **kwargs), _mutmut_hits())
            except BaseException:  # noqa: BLE001 - report everything to the parent
                payload = (False, traceback.format_exc(), _mutmut_hits())
            try:
                data = pickle.dumps(payload)
            except Exception:  # noqa: BLE001
                data = pickle.dumps((False, "result not picklable:\n" + traceback.format_exc(),
                                     None))
            with os.fdopen(w, "wb") as f:
                f.write(data)
        finally:
            remove_extractions()  # os._exit skips atexit: the child's own extractions
            os._exit(0)
    os.close(w)
    with os.fdopen(r, "rb") as f:
        data = f.read()
    _, status = os.waitpid(pid, 0)
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        pytest.fail(f"child process running {fn.__name__} was killed by "
                    f"{signal.Signals(sig).name} (a crash inside an FMU)", pytrace=False)
    if not data:
        pytest.fail(f"child process running {fn.__name__} exited with status {status} "
                    f"without a result", pytrace=False)
    ok, value, hits = pickle.loads(data)
    if hits:
        _mutmut_hits().update(hits)  # type: ignore[union-attr]
    if not ok:
        pytest.fail(f"in child process running {fn.__name__}:\n{value}", pytrace=False)
    return value


# --- direct FMU access ------------------------------------------------------------------
def bits(values: Iterable[float]) -> list[bytes]:
    """Bit patterns of doubles, for bitwise comparisons (NaN and -0.0 included)."""
    return [struct.pack("<d", float(v)) for v in values]


class FmuInstance:
    """One instance of an FMU driven through fmpy with its log captured.

    ``logs`` holds every ``(status, message)`` the FMU sent to the logger callback, as
    ``cosim.execution.Slave.instantiate`` captures them.
    """

    def __init__(self, path: Path, name: str = "inst") -> None:
        self.path = Path(path)
        self.name = name
        self.md = read_model_description(str(path))
        self.unzip_dir = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.logs: list[tuple[int, str]] = []

        cb = self._callbacks = capturing_callbacks(self.logs)  # kept alive with the instance
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip_dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(callbacks=cb, loggingOn=True)
        self.closed = False

    # FMI calls -----------------------------------------------------------------------
    def initialize(self, params: dict[str, float] | None = None, start_time: float = 0.0,
                   stop_time: float | None = None) -> None:
        """setupExperiment, enterInitializationMode, set parameters, exitInitializationMode."""
        self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
        self.fmu.enterInitializationMode()
        self.set(**(params or {}))
        self.fmu.exitInitializationMode()

    def set(self, **values: float) -> None:
        for name, value in values.items():
            self.fmu.setReal([self.vr[name]], [float(value)])

    def get(self, *names: str) -> list[float]:
        return list(self.fmu.getReal([self.vr[n] for n in names]))

    def get_outputs(self) -> list[float]:
        return self.get(*self.outputs)

    def step(self, t: float, h: float) -> int:
        """fmi2DoStep; the status (0 ok, 2 discard, ...) instead of an exception."""
        try:
            status = self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except FMICallException as exc:
            return exc.status
        return 0 if status is None else status

    def errors(self) -> list[str]:
        """Messages logged with status fmi2Error or worse."""
        return [m for s, m in self.logs if s >= ERROR]

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()
            shutil.rmtree(self.unzip_dir, ignore_errors=True)

    def __enter__(self) -> FmuInstance:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def fast_lane(cases: Iterable[Any], fast: Iterable[str],
              key: Callable[[Any], str] = str) -> list[Any]:
    """``cases`` as pytest parameters named ``key(case)``: those named in ``fast`` in the fast
    lane, the others marked slow. A tuple case is the parameters of one test; a name in
    ``fast`` that names no case is an error (a renamed case cannot drop out unnoticed)."""
    cases = list(cases)
    names = [key(c) for c in cases]
    unknown = set(fast) - set(names)
    assert not unknown, f"fast-lane names that name no case: {sorted(unknown)}"
    return [pytest.param(*(c if isinstance(c, tuple) else (c,)), id=n,
                         marks=() if n in fast else pytest.mark.slow)
            for c, n in zip(cases, names)]


def open_fmu(fmu_dir: Path, model: str, params: dict[str, float] | None = None,
             name: str = "inst", initialize: bool = True) -> FmuInstance:
    """Instantiate ``model`` from ``fmu_dir`` and (unless told otherwise) initialize it."""
    inst = FmuInstance(Path(fmu_dir) / f"{model}.fmu", name)
    if initialize:
        inst.initialize(params)
    return inst


def finite(values: Iterable[float]) -> bool:
    return all(math.isfinite(v) for v in values)
