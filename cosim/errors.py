"""The errors of the ``cosim`` package: one base class, two families, no invented FMI status.

- ``InputError`` (also a ``ValueError``): the input is wrong and nothing ran, or nothing
  should: ``TopologyError`` for the system data (checked before any FMU is instantiated),
  ``OptionError`` for an option or argument of a function (a mode, a step, a name to record),
  ``ContractError`` for a component that does not honour the contract it declares.
- ``RunError``: a run started and failed: ``FMUCallError`` when an FMU returned fmi2Discard,
  fmi2Error or fmi2Fatal (the real status, the instance, the function, the time and the
  FMU's log), ``ConvergenceError`` when an iteration of the master or the reference did not
  converge, ``SolverError`` when an integrator failed.

Every run error carries ``result``: the rows recorded before it (attached by the master).
The CLI maps the families to its exit codes (``InputError`` 2, ``RunError`` 1).
"""

from __future__ import annotations

from typing import Any

FMI_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


class CosimError(Exception):
    """Base class of every error this package raises on purpose."""

    result: Any = None  # the partial result of the run that failed, if any


class InputError(CosimError, ValueError):
    """Bad input: nothing was run (or nothing should be)."""


class TopologyError(InputError):
    """The topology data is inconsistent (raised before any FMU is instantiated)."""


class OptionError(InputError):
    """An option or argument is invalid (a coupling mode, a step, a horizon, a name)."""


class UnknownNameError(OptionError, KeyError):
    """A name that is not there (a topology, a recorded variable); also a ``KeyError``, as
    a lookup by name is."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class ContractError(InputError):
    """A component does not honour the contract it declares (e.g. a kernel whose time
    behaviour and reference hooks do not match)."""


class NoReferenceError(ContractError):
    """A loop has an FMU that no kernel of this project describes: no monolithic reference
    (the coupling error is estimated by step halving instead)."""


class RunError(CosimError):
    """A run that started and failed; ``result`` holds what was recorded before."""


class FMUCallError(RunError):
    """An FMU refused a call: which instance, which function, at which time, its log.

    ``status`` is the FMI status the FMU returned, by name (``"discard"``, ``"error"``,
    ``"fatal"``); ``status_code`` the number.
    """

    def __init__(self, instance: str, function: str, time: float, status: int,
                 messages: list[str]) -> None:
        self.instance, self.function, self.time = instance, function, time
        self.status_code = status
        self.status = FMI_STATUS[status] if 0 <= status < len(FMI_STATUS) else str(status)
        self.messages = messages
        log = "; ".join(messages) if messages else "no message logged"
        super().__init__(
            f"FMU instance {instance!r}: {function} returned fmi2{self.status.capitalize()} "
            f"at t = {time!r} s: {log}")


class ConvergenceError(RunError):
    """An iteration (algebraic loop, iterative step) did not converge.

    ``what`` names the iteration, ``variables`` the iterated outputs as
    ``"instance.variable"``, ``instances`` the instances they belong to.
    """

    def __init__(self, what: str, variables: list[str], time: float, iterations: int,
                 residual: float, tolerance: float) -> None:
        self.what, self.variables, self.time = what, variables, time
        self.iterations, self.residual, self.tolerance = iterations, residual, tolerance
        self.instances = sorted({v.split(".", 1)[0] for v in variables})
        super().__init__(
            f"{what} did not converge at t = {time!r} s after {iterations} iterations: "
            f"residual {residual:.3g} > tolerance {tolerance:.3g}; variables "
            + " -> ".join(variables))


class SolverError(RunError):
    """An integrator failed (the monolithic reference's, or a Model Exchange solver's)."""

    def __init__(self, what: str, time: float, message: str) -> None:
        self.what, self.time = what, time
        super().__init__(f"{what} failed at t = {time!r} s: {message}")


class NonFiniteError(RunError):
    """An output the master holds became NaN or infinite: which instance and variable, the
    value, the time it was found, and the last time the values were all finite."""

    def __init__(self, instance: str, variable: str, value: float, time: float,
                 finite_until: float | None) -> None:
        self.instance, self.variable, self.value = instance, variable, value
        self.time, self.finite_until = time, finite_until
        since = ("after initialization" if finite_until is None else
                 f"every output was finite at t = {finite_until!r} s")
        self.finding = (f"instance {instance!r}: output {variable!r} = {value!r} at t = "
                        f"{time!r} s is not finite ({since})")
        super().__init__(f"{self.finding}; the run stops here (non_finite='warn', "
                         f"--non-finite warn, lets it go on)")


class RunAborted(RunError):
    """What a run stopped by a signal (Ctrl-C, SIGTERM) or an unexpected exception keeps
    on its partial result (``Result.error``, the CSV's ``# partial result:`` line); the
    exception itself (``cause``) goes on to the caller unchanged."""

    def __init__(self, cause: BaseException, time: float) -> None:
        self.cause, self.time = cause, time
        if isinstance(cause, KeyboardInterrupt):
            what = "interrupted (SIGINT)"
        elif isinstance(cause, SystemExit) and isinstance(cause.code, int) and cause.code > 128:
            what = f"terminated (signal {cause.code - 128})"
        else:
            what = f"stopped by {type(cause).__name__}: {' '.join(str(cause).split())}"
        super().__init__(f"run {what} after t = {time!r} s")


class Terminated(Exception):  # noqa: N818 - an event that ends a run, not an error
    """An FMU ended the simulation before the stop time, as FMI 2.0 allows: in
    Co-Simulation fmi2DoStep returned fmi2Discard and fmi2GetBooleanStatus(fmi2Terminated)
    is true (section 4.2.3), in Model Exchange fmi2NewDiscreteStates or
    fmi2CompletedIntegratorStep set terminateSimulation (section 3.2.2). ``time`` is where
    the instance stands (``fmi2LastSuccessfulTime``, or the event); ``at_event``: it ended
    in an event iteration (its outputs there are the event's new values). The master ends
    the run there cleanly (``cosim.master``), so this never reaches a caller."""

    def __init__(self, instance: str, time: float, how: str, at_event: bool = False) -> None:
        self.instance, self.time, self.how, self.at_event = instance, time, how, at_event
        super().__init__(f"instance {instance!r} ended the simulation at t = {time!r} s "
                         f"({how})")
