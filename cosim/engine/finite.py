"""The non-finite check: a sparse observer that stops a run whose outputs turn NaN or
infinite (``cosim.master`` adds it to every run unless ``non_finite="ignore"``)."""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING

import numpy as np

from ..errors import NonFiniteError, OptionError
from .observer import Observer, Run
from .recorder import Recorder

if TYPE_CHECKING:
    from .plan import ExchangePlan

LOG = logging.getLogger("cosim")
NON_FINITE = ("error", "warn", "ignore")  # what a NaN or infinite output does to a run


class FiniteCheck(Observer):
    """Stops a run whose outputs turn NaN or infinite (``NonFiniteError``: instance,
    variable, value, time), or with ``policy="warn"`` says so once and lets it go on.

    It reads the master's output buffer, which holds every output of every instance, as a
    sparse observer (every ``BLOCK``-th communication point and at the last): the sum of
    the values (``math.fsum``: NaN or infinite for any non-finite value; an overflow or
    inf - inf raises, and then each value is tested), so the steps pay nothing and a check
    a microsecond. Where the ``recorder`` kept the variable at every point since the last
    check, the first recorded non-finite point names the time exactly.
    """

    sparse = True

    def __init__(self, policy: str = "error", recorder: Recorder | None = None) -> None:
        if policy not in NON_FINITE:
            raise OptionError(f"non_finite={policy!r}; choose from {NON_FINITE}")
        self.policy, self.recorder = policy, recorder
        self.outputs: tuple[tuple[str, str], ...] = ()  # (instance, variable) per slot
        self.values = np.empty(0)
        self.checked: float | None = None  # the last time every output was finite
        self.on = False

    def prepare(self, plan: ExchangePlan) -> None:
        self.outputs = plan.outputs

    def simulation_initialized(self, run: Run) -> None:
        self.values = run.values
        self.on, self.checked = self.policy != "ignore", None
        self.step_complete(0, run.start_time)

    def step_complete(self, k: int, t: float) -> None:
        if not self.on:
            return
        try:
            finite = math.isfinite(math.fsum(self.values.tolist()))
        except (OverflowError, ValueError):  # an intermediate overflow, or inf - inf
            finite = bool(np.isfinite(self.values).all())
        if finite:
            self.checked = t
            return
        slot = int(np.flatnonzero(~np.isfinite(self.values))[0])
        instance, variable = self.outputs[slot]  # (an instance name may hold dots)
        error = NonFiniteError(instance, variable, float(self.values[slot]),
                               self._first(slot, t), self.checked)
        if self.policy == "error":
            raise error
        LOG.warning("%s; the run goes on (non_finite='warn')", error.finding)
        self.on = False

    def _first(self, slot: int, t: float) -> float:
        """The first recorded time after the last check at which ``slot`` was not finite
        (``t`` if it was not recorded there)."""
        rec = self.recorder
        column = rec.column(slot) if rec is not None else None
        if rec is None or column is None:
            return t
        times, values = rec.time[:rec.rows], rec.data[:rec.rows, column]
        since = -np.inf if self.checked is None else self.checked
        after = np.flatnonzero((times > since) & ~np.isfinite(values))
        return float(times[after[0]]) if len(after) else t
