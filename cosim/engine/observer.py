"""Observers: what watches a run without taking part in it (libcosim's ``observer``).

The master tells every observer of a run
- ``prepare(plan)`` before anything is instantiated (an observer asked for something the
  plan cannot serve raises an ``InputError`` here, so nothing is loaded in vain);
- ``simulation_initialized(run)`` once initialization is done and the first exchange made;
- ``step_complete(k, t)`` after communication step ``k - 1`` ended at point ``k``, time ``t``
  (only observers that override it are called: this is the hot path); a ``sparse``
  observer only at the end of every block of ``BLOCK`` steps and at the last point;
- ``simulation_finished(error)`` at the end, also after an error (``None`` if none).

Changing how the FMUs step never touches what is recorded, counted or shown. The recorder
(``cosim.recorder.Recorder``) is one observer; ``DoStepCounter`` and ``ProgressBar`` are two
more.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..progress import Progress

if TYPE_CHECKING:
    from ..errors import RunError
    from .algorithm import CouplingAlgorithm
    from .execution import Execution
    from .plan import ExchangePlan

BLOCK = 16  # communication steps between the calls of a sparse observer


@dataclass
class Run:
    """What an observer may read during a run: the plan, the instances, the algorithm, the
    output buffer (``values``, in the plan's slot order) and the grid."""

    plan: ExchangePlan
    execution: Execution
    algorithm: CouplingAlgorithm
    values: np.ndarray
    start_time: float
    stop_time: float
    step: float
    n_steps: int


class Observer:
    """Base class: every hook does nothing; override the ones you need. ``sparse``: the
    master calls ``step_complete`` only every ``BLOCK``-th point and at the last (a check
    that need not run every step, at no cost to the steps in between)."""

    sparse: bool = False

    def prepare(self, plan: ExchangePlan) -> None:
        """Check what the observer needs against the plan, before instantiation."""

    def simulation_initialized(self, run: Run) -> None:
        """The run is initialized; communication point 0 is in ``run.values``."""

    def step_complete(self, k: int, t: float) -> None:
        """Communication point ``k`` (time ``t``) is reached."""

    def simulation_finished(self, error: RunError | None) -> None:
        """The run ended (``error`` if it failed); the instances are freed."""


def steps_observed(observer: Observer) -> bool:
    """True when ``observer`` overrides ``step_complete`` (it must be called every step)."""
    return type(observer).step_complete is not Observer.step_complete


class DoStepCounter(Observer):
    """Counts the fmi2DoStep calls of a run, per instance (multi-rate and re-taken steps
    counted as made): the cost axis of the coupling-error study."""

    def __init__(self) -> None:
        self.per_instance: dict[str, int] = {}
        self._execution: Execution | None = None

    def simulation_initialized(self, run: Run) -> None:
        self._execution = run.execution

    def simulation_finished(self, error: RunError | None) -> None:
        if self._execution is not None:
            self.per_instance = {n: s.do_steps for n, s in self._execution.slaves.items()}

    @property
    def total(self) -> int:
        """fmi2DoStep calls of every instance."""
        return sum(self.per_instance.values())


class ProgressBar(Observer):
    """The run's progress over its communication steps (``cosim.progress.Progress``: a bar
    on a terminal, sparse lines in a log, nothing for a run shorter than a few seconds)."""

    def __init__(self, label: str = "cosim") -> None:
        self.label = label
        self.progress: Progress | None = None
        self.chunk = 1

    def simulation_initialized(self, run: Run) -> None:
        self.progress = Progress(run.n_steps, self.label, "step")
        self.chunk = max(1, run.n_steps // 200)

    def step_complete(self, k: int, t: float) -> None:
        if k % self.chunk == 0 and self.progress is not None:
            self.progress.update(self.chunk)

    def simulation_finished(self, error: RunError | None) -> None:
        if self.progress is not None:
            self.progress.close()
