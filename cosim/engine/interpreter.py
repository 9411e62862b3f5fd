"""The plain interpreter of an exchange plan: every action done the obvious way.

The hot path (``cosim.hotpath``) compiles a coupling algorithm's calls into generated Python
source. This module makes the same calls without generated code: each ``Get`` is the
instance's ``fmi2Get<type>`` method followed by one copy per value into the output buffer,
each ``Set`` one ``Transform.apply`` per value followed by ``fmi2Set<type>``, each
``SolveLoop`` the algorithm's loop solver, each due instance one ``fmi2DoStep`` to its next
communication point (``step_size``). It is slow (a Python loop per value and per call) and
meant to be read as the definition of what an exchange does: ``tests/test_interpreter.py``
pins the compiled path against it bitwise, and ``simulate(..., backend="plain")`` re-runs a
suspect result without generated code.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from fmpy import fmi2 as f2

from .execution import Slave
from .plan import Action, Get, SolveLoop
from .system import IDENTITY

_CTYPES = {"Real": f2.fmi2Real, "Integer": f2.fmi2Integer, "Boolean": f2.fmi2Boolean}


def step_size(start: float, h: float, k: int, m: int, t: float) -> float:
    """The step of an instance with step multiple ``m`` due at communication point ``k``
    (time ``t``): to its next point ``start + (k + m) h`` exactly, so its own clock lands
    on the master's grid."""
    return start + (k + m) * h - t


class Interpreter:
    """Plain functions for a coupling algorithm's exchanges and steps (the counterpart of
    ``cosim.hotpath.Compiler``): ``values`` is the algorithm's output buffer, ``solve(index,
    time)`` solves the algebraic loop that ``loop_index`` numbered."""

    def __init__(self, values: Any, loop_index: Callable[[SolveLoop], int],
                 solve: Callable[[int, float], None]) -> None:
        self.values, self.loop_index, self.solve = values, loop_index, solve

    def exchange(self, actions: Sequence[Action], slaves: dict[str, Slave]
                 ) -> Callable[[float], None]:
        """``exchange(t)``: the actions in order at time t."""
        calls = [self._action(a, slaves) for a in actions]

        def exchange(t: float) -> None:
            for call in calls:
                call(t)

        return exchange

    def step(self, due: Sequence[tuple[Slave, int]], actions: Sequence[Action],
             slaves: dict[str, Slave], start: float, h: float, multirate: bool
             ) -> Callable[[int, float, float], None]:
        """``step(k, t, t_next)``: fmi2DoStep of each due (instance, step multiple), at one
        rate over ``t_next - t``, else to its next point (``step_size``), then ``actions``
        at ``t_next``."""
        exchange = self.exchange(actions, slaves)

        def step(k: int, t: float, t_next: float) -> None:
            for slave, m in due:
                slave.fmi2DoStep(t, step_size(start, h, k, m, t) if multirate else t_next - t)
            exchange(t_next)

        return step

    def _action(self, action: Action, slaves: dict[str, Slave]) -> Callable[[float], None]:
        values = self.values
        if isinstance(action, SolveLoop):
            index, solve = self.loop_index(action), self.solve
            return lambda t: solve(index, t)
        slave, n = slaves[action.instance], len(action.value_references)
        vr = (f2.fmi2ValueReference * n)(*action.value_references)
        buf = (_CTYPES[action.type] * n)()
        slots = action.slots
        if isinstance(action, Get):
            get = slave.accessor("Get", action.type)

            def read(t: float) -> None:
                get(vr, n, buf, t)
                for j, k in enumerate(slots):
                    values[k] = buf[j]

            return read
        put = slave.accessor("Set", action.type)
        transforms = action.transforms or (IDENTITY,) * n
        integer = action.type != "Real"

        def write(t: float) -> None:
            for j, k in enumerate(slots):
                buf[j] = transforms[j].apply(values[k], integer)
            put(vr, n, buf, t)

        return write
