"""Model Exchange FMUs as co-simulation slaves: the FMU's equations under a solver of the master.

An instance runs its FMU's Model Exchange interface when the FMU offers nothing else, or when
told (``Instance(..., interface="me")``); ``Instance.solver`` (an ``MESolver``, plain data)
says how it is integrated. ``MESlave`` has the interface of ``cosim.execution.Slave`` (the
same FMI calls by the same names), so the coupling algorithms and the exchange plan do not
know the difference. Its ``fmi2DoStep(t, h)`` integrates from t to t + h with the inputs
held, through the FMI 2.0 Model Exchange state machine (FMI 2.0, 3.1; fmpy's ``simulateME``
does the same over a whole run):

- initialization: fmi2ExitInitializationMode, the event iteration (fmi2NewDiscreteStates
  until no new discrete states are needed), fmi2EnterContinuousTimeMode, the solver started;
- time events: the integration stops exactly at the FMU's nextEventTime (between
  communication points too) and the event iteration runs there;
- state events: an event indicator changes sign within an internal step (CVODE's root
  finding, or bisection on scipy's dense output; an indicator exactly 0 where an integration
  starts is inactive until it leaves 0, as in CVODE). The location is checked after the fact:
  some indicator must still be on its old side at ``t_e - event_tolerance``;
- step events: fmi2CompletedIntegratorStep after every accepted internal step;
- input events: a discrete input (Integer, Boolean, a discrete Real) set to a new value at a
  communication point is set in event mode, followed by the event iteration; a continuous
  input set to a new value restarts the solver, and is an event where it moves an event
  indicator to its other side.

After every event the solver restarts from the FMU's states (and nominals): the right-hand
side may jump even where no state does. An event at t + h is handled within the step, so the
outputs at a communication point are those after it. The wrapper's own bookkeeping (time,
next time event, indicator signs, last inputs) is saved with every FMU state and restored
with it, so the iterative mode can re-take a step. Non-finite states and solver failures are
``SolverError``s naming instance, function and time; an FMU's refusal stays an
``FMUCallError``.
"""

from __future__ import annotations

import copy
import ctypes
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Protocol

import numpy as np
from fmpy import fmi2 as f2
from fmpy.fmi2 import FMU2Model

from ..errors import SolverError, Terminated
from .execution import Slave, SlaveFactory, cs_slave
from .system import Instance, MESolver

EPS = float(np.finfo(float).eps)
INSTANTIATED, EVENT_MODE, CONTINUOUS_MODE = range(3)


class _Failure(Exception):
    """A solver failure inside fmi2DoStep; the slave turns it into a SolverError."""


def _tiny(t: float) -> float:
    """A time interval below the resolution of the clock at ``t`` (not integrated)."""
    return 16.0 * EPS * max(1.0, abs(t))


# --- the two integrators -------------------------------------------------------------------
Pointer = Any  # ctypes POINTER(c_double)
Evaluate = Callable[[float, Pointer, Pointer], None]  # (t, states, out)


class Integrator(Protocol):
    """One internal step at a time up to a stop time, with the states at its end (``x`` at
    ``t``) and its dense output over the last step (``t_start`` .. ``t``)."""

    t: float
    t_start: float
    x: np.ndarray

    def restart(self, t: float, x: np.ndarray, atol: np.ndarray) -> None: ...

    def step(self, t_stop: float) -> bool:
        """One internal step, not beyond ``t_stop``; True if an event indicator changed sign
        in it (``t`` and ``x`` are then at the event, on its far side)."""
        ...

    def interpolate(self, t: float, out: np.ndarray) -> None: ...

    def free(self) -> None: ...


_CV_FLAGS = {-1: "CV_TOO_MUCH_WORK", -2: "CV_TOO_MUCH_ACC", -3: "CV_ERR_FAILURE",
             -4: "CV_CONV_FAILURE", -5: "CV_LINIT_FAIL", -6: "CV_LSETUP_FAIL",
             -7: "CV_LSOLVE_FAIL", -8: "CV_RHSFUNC_FAIL", -9: "CV_FIRST_RHSFUNC_ERR",
             -10: "CV_REPTD_RHSFUNC_ERR", -11: "CV_UNREC_RHSFUNC_ERR", -12: "CV_RTFUNC_FAIL",
             -22: "CV_ILL_INPUT", -25: "CV_BAD_T", -27: "CV_TOO_CLOSE"}
CV_ONE_STEP, CV_TSTOP_RETURN, CV_ROOT_RETURN = 2, 1, 2


class CVodeIntegrator:
    """CVODE of SUNDIALS 7 as shipped with fmpy (``fmpy.sundials``): BDF of orders 1 to 5,
    Newton iteration with a dense difference Jacobian, root finding on the event indicators;
    run one internal step per call (CV_ONE_STEP) with a stop time, so it never integrates
    past a communication point or a time event. The functions fmpy's bindings leave out
    (stop time, dense output, freeing) are bound here from fmpy's own libraries."""

    def __init__(self, n: int, nz: int, derivatives: Evaluate, indicators: Evaluate,
                 settings: MESolver) -> None:
        from fmpy.sundials import cvode as cv
        from fmpy.sundials import cvode_ls, libraries, sundials_types
        from fmpy.sundials.nvector_serial import NV_DATA_S, N_VDestroy_Serial, N_VNew_Serial
        from fmpy.sundials.sundials_context import SUNContext_Create, SUNContext_PushErrHandler
        from fmpy.sundials.sunlinsol_dense import SUNLinSol_Dense
        from fmpy.sundials.sunmatrix_dense import SUNDenseMatrix

        lib, core = libraries.sundials_cvode, libraries.sundials_core
        real, ptr = ctypes.c_double, ctypes.c_void_p
        self._bind = {name: _c_function(library, name, args) for library, name, args in (
            (lib, "CVodeSetStopTime", [ptr, real]),
            (lib, "CVodeGetDky", [ptr, real, ctypes.c_int, ptr]),
            (core, "SUNContext_ClearErrHandlers", [ptr]),
            (core, "SUNContext_Free", [ctypes.POINTER(ptr)]),
            (core, "SUNLinSolFree", [ptr]), (core, "SUNMatDestroy", [ptr]))}
        self._cv, self._data, self._destroy = cv, NV_DATA_S, N_VDestroy_Serial
        self.rtol, self.nz = settings.rtol, nz
        self._derivatives, self._indicators = derivatives, indicators
        self.failure: BaseException | None = None
        self.message = ""

        ctx = self._ctx = sundials_types.SUNContext()
        _cv_ok(SUNContext_Create(sundials_types.SUN_COMM_NULL, ctypes.byref(ctx)),
               "SUNContext_Create")
        self._y, self._abstol, self._dky = (N_VNew_Serial(n, ctx) for _ in range(3))
        self.x = np.ctypeslib.as_array(NV_DATA_S(self._y), (n,))
        self._atol = np.ctypeslib.as_array(NV_DATA_S(self._abstol), (n,))
        self._dense = np.ctypeslib.as_array(NV_DATA_S(self._dky), (n,))
        self.x[:] = 0.0
        self._atol[:] = settings.atol
        self._f = cv.CVRhsFn(self._rhs)  # kept: CVODE holds the pointers
        self._g = cv.CVRootFn(self._roots)
        self._handler = sundials_types.SUNErrHandlerFn(self._error)
        self._bind["SUNContext_ClearErrHandlers"](ctx)  # no SUNDIALS print on stderr
        _cv_ok(SUNContext_PushErrHandler(ctx, self._handler, None), "PushErrHandler")
        mem = self._mem = cv.CVodeCreate(cv.CV_BDF, ctx)
        _cv_ok(cv.CVodeInit(mem, self._f, 0.0, self._y), "CVodeInit")
        _cv_ok(cv.CVodeSVtolerances(mem, self.rtol, self._abstol), "CVodeSVtolerances")
        if nz:
            _cv_ok(cv.CVodeRootInit(mem, nz, self._g), "CVodeRootInit")
            _cv_ok(cv.CVodeSetNoInactiveRootWarn(mem), "CVodeSetNoInactiveRootWarn")
        self._A = SUNDenseMatrix(n, n, ctx)
        self._LS = SUNLinSol_Dense(self._y, self._A, ctx)
        _cv_ok(cvode_ls.CVodeSetLinearSolver(mem, self._LS, self._A), "CVodeSetLinearSolver")
        _cv_ok(cv.CVodeSetMaxStep(mem, settings.max_step), "CVodeSetMaxStep")
        self.t = self.t_start = 0.0
        self._tret = ctypes.c_double()

    # callbacks: an exception must not cross CVODE's C frames; it is kept and raised after
    def _rhs(self, t: float, y: Any, ydot: Any, _: Any) -> int:
        try:
            self._derivatives(t, self._data(y), self._data(ydot))
            return 0
        except BaseException as exc:  # noqa: BLE001 - re-raised after CVode returns
            self.failure = exc
            return -1

    def _roots(self, t: float, y: Any, gout: Any, _: Any) -> int:
        try:
            self._indicators(t, self._data(y), gout)
            return 0
        except BaseException as exc:  # noqa: BLE001 - re-raised after CVode returns
            self.failure = exc
            return -1

    def _error(self, line: int, func: bytes, file: bytes, msg: bytes, code: int, *_: Any
               ) -> None:
        self.message = f"{(func or b'').decode()}: {(msg or b'').decode()}"

    def restart(self, t: float, x: np.ndarray, atol: np.ndarray) -> None:
        self.x[:] = x
        self._atol[:] = atol
        cv = self._cv
        _cv_ok(cv.CVodeReInit(self._mem, t, self._y), "CVodeReInit")
        _cv_ok(cv.CVodeSVtolerances(self._mem, self.rtol, self._abstol), "CVodeSVtolerances")
        self.t = self.t_start = t

    def step(self, t_stop: float) -> bool:
        self.failure, self.message = None, ""
        self._check(self._bind["CVodeSetStopTime"](self._mem, t_stop), "CVodeSetStopTime")
        flag = self._cv.CVode(self._mem, t_stop, self._y, ctypes.byref(self._tret), CV_ONE_STEP)
        if self.failure is not None:
            raise self.failure
        self._check(flag, "CVode")
        self.t_start, self.t = self.t, (t_stop if flag == CV_TSTOP_RETURN else self._tret.value)
        return flag == CV_ROOT_RETURN

    def interpolate(self, t: float, out: np.ndarray) -> None:
        self._check(self._bind["CVodeGetDky"](self._mem, t, 0, self._dky), "CVodeGetDky")
        out[:] = self._dense

    def _check(self, flag: int, function: str) -> None:
        if flag < 0:
            raise _Failure(f"{function} returned {_CV_FLAGS.get(flag, flag)}"
                           + (f" ({self.message})" if self.message else ""))

    def free(self) -> None:
        if self._mem is None:
            return
        self._cv.CVodeFree(ctypes.byref(ctypes.c_void_p(self._mem)))
        self._bind["SUNLinSolFree"](self._LS)
        self._bind["SUNMatDestroy"](self._A)
        for v in (self._y, self._abstol, self._dky):
            self._destroy(v)
        self._bind["SUNContext_Free"](ctypes.byref(self._ctx))
        self._mem = None


def _c_function(library: Any, name: str, argtypes: list[Any]) -> Any:
    function = getattr(library, name)
    function.argtypes, function.restype = argtypes, ctypes.c_int
    return function


def _cv_ok(flag: int, function: str) -> None:
    if flag != 0:
        raise _Failure(f"{function} returned {_CV_FLAGS.get(flag, flag)}")


class ScipyIntegrator:
    """scipy.integrate's ``BDF`` (orders 1 to 5) or ``Radau`` (implicit Runge-Kutta, order
    5), stepped one internal step at a time up to a stop time (a new solver object per
    segment: scipy fixes its end at construction). State events: the indicators are
    evaluated after every step and a change of side is bisected on the step's dense output
    down to ``event_tolerance``; the far side is returned."""

    def __init__(self, n: int, nz: int, derivatives: Evaluate, indicators: Evaluate,
                 settings: MESolver) -> None:
        from scipy.integrate import BDF, Radau

        self._method = {"BDF": BDF, "Radau": Radau}[settings.method]
        self.settings, self.nz = settings, nz
        self._derivatives, self._indicators = derivatives, indicators
        self._xin, self._dx, self._z = np.zeros(n), np.zeros(n), np.zeros(max(nz, 1))
        self._pin, self._pdx, self._pz = (_pointer(a) for a in (self._xin, self._dx, self._z))
        self.x = np.zeros(n)
        self._atol = np.full(n, settings.atol)
        self._z_ref = np.zeros(nz)
        self._solver: Any = None
        self._dense: Any = None
        self.t = self.t_start = 0.0

    def _fun(self, t: float, y: np.ndarray) -> np.ndarray:
        self._xin[:] = y
        self._derivatives(float(t), self._pin, self._pdx)
        return self._dx.copy()

    def _z_at(self, t: float, x: np.ndarray) -> np.ndarray:
        self._xin[:] = x
        self._indicators(float(t), self._pin, self._pz)
        return self._z[:self.nz]

    def restart(self, t: float, x: np.ndarray, atol: np.ndarray) -> None:
        self.t = self.t_start = t
        self.x[:] = x
        self._atol[:] = atol
        self._solver = self._dense = None
        if self.nz:
            self._z_ref[:] = self._z_at(t, x)

    def _crossed(self, z: np.ndarray) -> bool:
        """Some active indicator is on the other side (FMI 2.0 domains z > 0, z <= 0)."""
        ref = self._z_ref
        return bool(np.any((ref != 0.0) & ((z > 0.0) != (ref > 0.0))))

    def step(self, t_stop: float) -> bool:
        s = self._solver
        if s is None or s.t_bound != t_stop:
            settings = self.settings
            s = self._solver = self._method(self._fun, self.t, self.x.copy(), t_stop,
                                            rtol=settings.rtol, atol=self._atol,
                                            max_step=settings.max_step)
        message = s.step()
        if s.status == "failed":
            raise _Failure(f"scipy {self.settings.method}: {message}")
        self._dense = s.dense_output()
        self.t_start, self.t = float(s.t_old), float(s.t)
        self.x[:] = s.y
        if not self.nz:
            return False
        z = self._z_at(self.t, s.y)
        if not self._crossed(z):
            np.copyto(self._z_ref, z, where=z != 0.0)
            return False
        lo, hi = self.t_start, self.t
        half = 0.5 * self.settings.event_tolerance
        while hi - lo > half:
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            if self._crossed(self._z_at(mid, self._dense(mid))):
                hi = mid
            else:
                lo = mid
        self.t = hi
        self.x[:] = self._dense(hi)
        self._solver = None  # an event iteration and a restart follow
        return True

    def interpolate(self, t: float, out: np.ndarray) -> None:
        out[:] = self._dense(t)

    def free(self) -> None:
        self._solver = self._dense = None


def _pointer(a: np.ndarray) -> Pointer:
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


# --- the slave --------------------------------------------------------------------------------
@dataclass
class _Book:
    """The wrapper's own state beside the FMU's: saved and restored with every FMU state."""

    mode: int = INSTANTIATED
    time: float = 0.0
    next_event: float = math.inf  # the FMU's next time event
    z: np.ndarray = field(default_factory=lambda: np.zeros(0))  # indicators at ``time``
    inputs: dict[str, dict[int, Any]] = field(
        default_factory=lambda: {"Real": {}, "Integer": {}, "Boolean": {}})  # last values set
    restart: bool = True  # the solver must start afresh from the FMU's states
    events: int = 0  # length of the event log


@dataclass
class MESlave(Slave):
    """A Model Exchange FMU instance stepped like a co-simulation slave (module docstring).

    ``events`` logs ``(time, kind)`` of every event handled (kind: ``"time"``, ``"state"``,
    ``"step"``, ``"input"``); ``steps`` counts the solver's internal steps.
    """

    solver: MESolver = field(default_factory=MESolver)
    events: list[tuple[float, str]] = field(default_factory=list)
    steps: int = 0

    interface: ClassVar[str] = "modelExchange"
    fmu_class: ClassVar[Any] = FMU2Model

    def __post_init__(self) -> None:
        md = self.description
        self.nx, self.nz = md.numberOfContinuousStates, md.numberOfEventIndicators
        self.needs_completed_step = bool(md.modelExchange.needsCompletedIntegratorStep)
        self.state_names = [d.variable.derivative.name if d.variable.derivative is not None
                            else d.variable.name for d in md.derivatives]
        n = max(self.nx, 1)  # no continuous state: one dummy state (as fmpy does)
        self._x, self._nominals = np.zeros(n), np.ones(n)
        self._xc = np.zeros(n)
        self._zb = np.zeros(max(self.nz, 1))
        self._px, self._pnom, self._pz = (_pointer(a) for a in (self._x, self._nominals,
                                                                 self._zb))
        self._discrete = {"Real": {v.valueReference for v in md.modelVariables
                                   if v.causality == "input" and v.type == "Real"
                                   and v.variability == "discrete"}}
        self._info = f2.fmi2EventInfo()
        self._enter, self._terminate = f2.fmi2Boolean(), f2.fmi2Boolean()
        self._book = _Book()
        self._saved: dict[int, _Book] = {}
        self._integrator: Integrator | None = None

    @property
    def what(self) -> str:
        return f"instance {self.name!r}: fmi2DoStep ({self.solver.method})"

    # --- life cycle -------------------------------------------------------------------------
    def instantiate(self, logging_on: bool = True) -> None:
        super().instantiate(logging_on)
        fn = self._functions
        self._me = {name: fn[f"fmi2{name}"] for name in (
            "SetTime", "SetContinuousStates", "GetDerivatives", "GetEventIndicators",
            "GetContinuousStates", "GetNominalsOfContinuousStates", "EnterEventMode",
            "NewDiscreteStates", "EnterContinuousTimeMode", "CompletedIntegratorStep")}
        self._book = _Book()

    def call(self, function: str, time: float, *args: Any) -> int:
        """As ``Slave.call``; setupExperiment passes the solver's rtol as the tolerance, and
        exitInitializationMode is followed by the event iteration and continuous-time mode."""
        if function == "setupExperiment":
            args = (self.solver.rtol, *args[1:])
        status = super().call(function, time, *args)
        if function == "exitInitializationMode":
            self._book = _Book(mode=EVENT_MODE, time=time, inputs=self._book.inputs)
            self._update_discrete_states(time)
        return status

    def reset(self, time: float) -> None:
        super().reset(time)
        self._book = _Book()
        self._saved.clear()
        self.events.clear()
        self.steps = 0

    def free(self) -> None:
        super().free()
        if self._integrator is not None:
            self._integrator.free()
            self._integrator = None
        self._saved.clear()

    # --- model evaluations for the integrators ----------------------------------------------
    def _fmi(self, name: str, time: float, *args: Any) -> None:
        status = self._me[name](self._c, *args)
        if status > 1:
            self.check(f"fmi2{name}", status, time)

    def _trial_point(self, t: float, x: Pointer) -> None:
        """Time and states where the solver evaluates the model; a non-finite state is the
        solver's failure, not the FMU's."""
        self._fmi("SetTime", t, t)
        for k in range(self.nx):
            if not math.isfinite(x[k]):
                raise _Failure(f"the solver's trial state {self.state_names[k]} = {x[k]!r} "
                               f"is not finite (the solution diverges?)")
        if self.nx:
            self._fmi("SetContinuousStates", t, x, self.nx)

    def derivatives(self, t: float, x: Pointer, dx: Pointer) -> None:
        self._trial_point(t, x)
        if self.nx:
            self._fmi("GetDerivatives", t, dx, self.nx)
        else:
            dx[0] = 0.0

    def indicators(self, t: float, x: Pointer, z: Pointer) -> None:
        self._trial_point(t, x)
        self._fmi("GetEventIndicators", t, z, self.nz)

    def _indicators_now(self, t: float) -> np.ndarray:
        """The event indicators at the FMU's current time, states and inputs (a copy)."""
        if not self.nz:
            return np.zeros(0)
        self._fmi("GetEventIndicators", t, self._pz, self.nz)
        return self._zb[:self.nz].copy()

    def _set_point(self, t: float, x: np.ndarray) -> None:
        """Time and states of the FMU (continuous-time mode)."""
        self._x[:] = x
        self._fmi("SetTime", t, t)
        if self.nx:
            self._fmi("SetContinuousStates", t, self._px, self.nx)

    # --- events -----------------------------------------------------------------------------
    def _update_discrete_states(self, t: float) -> None:
        """In event mode: fmi2NewDiscreteStates until no new discrete states are needed,
        then continuous-time mode; the next time event and (changed) nominals are read, the
        solver will restart."""
        b, info = self._book, self._info
        nominals = b.restart
        for _ in range(self.solver.max_events):
            self._fmi("NewDiscreteStates", t, ctypes.byref(info))
            if info.terminateSimulation:
                raise Terminated(self.name, t, "fmi2NewDiscreteStates set terminateSimulation",
                                 at_event=True)
            nominals = nominals or bool(info.nominalsOfContinuousStatesChanged)
            if not info.newDiscreteStatesNeeded:
                break
        else:
            raise SolverError(f"instance {self.name!r}: fmi2NewDiscreteStates", t,
                              f"the event iteration did not end within "
                              f"{self.solver.max_events} calls")
        self._fmi("EnterContinuousTimeMode", t)
        b.mode = CONTINUOUS_MODE
        b.next_event = info.nextEventTime if info.nextEventTimeDefined else math.inf
        b.restart = True
        if nominals and self.nx:
            self._fmi("GetNominalsOfContinuousStates", t, self._pnom, self.nx)
            np.abs(self._nominals, out=self._nominals)
            self._nominals[self._nominals == 0.0] = 1.0
        b.z = self._indicators_now(t)

    def _event(self, t: float, kind: str) -> None:
        """An event at ``t`` (the FMU in continuous-time mode at the event's states)."""
        self._fmi("EnterEventMode", t)
        self._book.mode = EVENT_MODE
        self._update_discrete_states(t)
        self.events.append((t, kind))

    def _completed_integrator_step(self, t: float) -> bool:
        """fmi2CompletedIntegratorStep; True if the FMU asks for a step event."""
        if not self.needs_completed_step:
            return False
        no_rollback = f2.fmi2False if self._saved else f2.fmi2True
        self._fmi("CompletedIntegratorStep", t, no_rollback, ctypes.byref(self._enter),
                  ctypes.byref(self._terminate))
        if self._terminate.value:
            raise Terminated(self.name, t, "fmi2CompletedIntegratorStep set "
                             "terminateSimulation")
        return bool(self._enter.value)

    def _check_location(self, integrator: Integrator) -> None:
        """After a state event reported at t_e: some indicator still on its old side at
        t_e - event_tolerance (else the solver's location misses the stated tolerance)."""
        t_e = integrator.t
        t_c = max(min(t_e - self.solver.event_tolerance, math.nextafter(t_e, -math.inf)),
                  integrator.t_start)
        if t_c >= t_e:
            return
        z_e = self._indicators_now(t_e)
        integrator.interpolate(t_c, self._xc)
        self._set_point(t_c, self._xc)
        z_c = self._indicators_now(t_c)
        self._set_point(t_e, integrator.x)
        if not np.any(np.sign(z_c) != np.sign(z_e)):
            raise _Failure(f"a state event reported at t = {t_e!r} s has no event indicator "
                           f"changing sign after t - {self.solver.event_tolerance!r} s "
                           f"(event_tolerance): not located within the stated tolerance")

    # --- the step ---------------------------------------------------------------------------
    def _integrator_for(self) -> Integrator:
        if self._integrator is None:
            cls = CVodeIntegrator if self.solver.method == "cvode" else ScipyIntegrator
            self._integrator = cls(max(self.nx, 1), self.nz, self.derivatives, self.indicators,
                                   self.solver)
        return self._integrator

    def _restart(self, integrator: Integrator) -> None:
        b = self._book
        if self.nx:
            self._fmi("GetContinuousStates", b.time, self._px, self.nx)
        else:
            self._x[0] = 0.0
        self._nonfinite(b.time, self._x)
        integrator.restart(b.time, self._x, self.solver.atol * self._nominals)
        b.restart = False

    def _nonfinite(self, t: float, x: np.ndarray) -> None:
        bad = np.flatnonzero(~np.isfinite(x[:self.nx]))
        if len(bad):
            k = int(bad[0])
            name = self.state_names[k] if k < len(self.state_names) else f"x[{k}]"
            raise _Failure(f"continuous state {name} = {x[k]!r} is not finite")

    def fmi2DoStep(self, time: float, step: float) -> None:
        """Integrate from ``time`` to ``time + step`` with the inputs held, handling every
        event on the way (module docstring)."""
        self.do_steps += 1
        b = self._book
        if b.mode != CONTINUOUS_MODE:
            raise SolverError(self.what, time, "the instance is not initialized")
        if abs(time - b.time) > _tiny(time):  # the master's clock is the communication point
            b.time = time
            self._fmi("SetTime", time, time)
        try:
            self._advance(time + step)
        except _Failure as exc:
            raise SolverError(self.what, b.time, str(exc)) from None

    def _advance(self, t_end: float) -> None:
        b, settings = self._book, self.solver
        integrator = self._integrator_for()
        steps, first = 0, len(self.events)
        while True:
            if len(self.events) - first > settings.max_events:
                raise _Failure(f"more than {settings.max_events} events in one communication "
                               f"step (chattering?)")
            if b.next_event <= b.time + _tiny(b.time):  # due now (or a clock tick ahead)
                if b.next_event > b.time:
                    b.time = b.next_event
                    self._fmi("SetTime", b.time, b.time)
                self._event(b.time, "time")
                continue
            if t_end - b.time <= _tiny(t_end):
                break
            t_stop = min(t_end, b.next_event)
            if b.restart:
                self._restart(integrator)
            state_event = integrator.step(t_stop)
            steps += 1
            if steps > settings.max_steps:
                raise _Failure(f"more than {settings.max_steps} internal steps in one "
                               f"communication step")
            t = float(integrator.t)
            self._nonfinite(t, integrator.x)
            self._set_point(t, integrator.x)
            b.time = t
            if state_event:
                self._check_location(integrator)
            step_event = self._completed_integrator_step(t)
            if state_event:
                self._event(t, "state")
            elif t >= b.next_event:
                self._event(t, "time")
            elif step_event:
                self._event(t, "step")
        self.steps += steps
        if b.time < t_end:  # a remainder below the clock's resolution (never back)
            b.time = t_end
            self._fmi("SetTime", t_end, t_end)
        b.z = self._indicators_now(b.time)

    # --- inputs: discrete ones change in event mode -----------------------------------------
    def _continuous_inputs_changed(self, time: float) -> None:
        """A continuous input jumped: the solver restarts, and an event indicator moved to
        its other side by the jump is an event now."""
        b = self._book
        b.restart = True
        if self.nz:
            z = self._indicators_now(time)
            if np.any((z > 0.0) != (b.z > 0.0)):
                self._event(time, "input")
            else:
                b.z = z

    def _set(self, type_: str, setter: Callable[[Any, int, Any, float], None], vr: Any,
             nvr: int, value: Any, time: float) -> None:
        b = self._book
        last = b.inputs[type_]
        if b.mode == CONTINUOUS_MODE:
            discrete = self._discrete.get(type_)
            changed = event = False
            for j in range(nvr):
                if last.get(vr[j]) != value[j]:
                    changed = True
                    event = event or discrete is None or vr[j] in discrete
            if event:
                self._fmi("EnterEventMode", time)
                b.mode = EVENT_MODE
                setter(vr, nvr, value, time)
                self._update_discrete_states(time)
                self.events.append((time, "input"))
            else:
                setter(vr, nvr, value, time)
                if changed:
                    self._continuous_inputs_changed(time)
        else:
            setter(vr, nvr, value, time)
        for j in range(nvr):
            last[vr[j]] = value[j]

    def fmi2SetReal(self, vr: Any, nvr: int, value: Any, time: float) -> None:
        self._set("Real", super().fmi2SetReal, vr, nvr, value, time)

    def fmi2SetInteger(self, vr: Any, nvr: int, value: Any, time: float) -> None:
        self._set("Integer", super().fmi2SetInteger, vr, nvr, value, time)

    def fmi2SetBoolean(self, vr: Any, nvr: int, value: Any, time: float) -> None:
        self._set("Boolean", super().fmi2SetBoolean, vr, nvr, value, time)

    # --- FMU state: the wrapper's bookkeeping goes with it ----------------------------------
    def fmi2GetFMUstate(self, state: Any, time: float) -> None:
        super().fmi2GetFMUstate(state, time)
        self._book.events = len(self.events)
        self._saved[state.value] = copy.deepcopy(self._book)

    def fmi2SetFMUstate(self, state: Any, time: float) -> None:
        super().fmi2SetFMUstate(state, time)
        saved = self._saved.get(state.value)
        if saved is None:
            raise SolverError(f"instance {self.name!r}: fmi2SetFMUstate", time,
                              "an FMU state this instance did not save")
        self._book = copy.deepcopy(saved)
        self._book.restart = True  # the solver's history belongs to the abandoned path
        del self.events[saved.events:]

    def fmi2FreeFMUstate(self, state: Any, time: float) -> None:
        key = state.value
        super().fmi2FreeFMUstate(state, time)
        self._saved.pop(key, None)


def me_slave(inst: Instance, path: Path, unzip_dir: str, description: Any) -> MESlave:
    """A Model Exchange instance under its solver (default ``MESolver()``)."""
    return MESlave(inst.name, path, unzip_dir, description, solver=inst.solver or MESolver())


SLAVES: dict[str, SlaveFactory] = {"cs": cs_slave, "me": me_slave}  # for ``Execution``
