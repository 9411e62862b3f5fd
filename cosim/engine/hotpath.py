"""The hot path: a coupling algorithm's calls compiled into straight-line Python.

At every communication step a coupling algorithm makes the same FMI calls on the same
buffers in the same order. ``Compiler`` writes that sequence (``fmi2DoStep`` of the due
instances, then the plan's ``Get``/``Set``/``SolveLoop`` actions) as the source of one
Python function, so the step loop does only FMI calls and array moves:

- every C function, instance handle, value-reference array, count and buffer is bound once,
  as a closure variable of the function (``cosim.codegen``), and called without argument
  conversion
  (``Slave.c_function``: ctypes objects of the standard's C types);
- every status is checked inline, ``if st > 1: fail(site, st, t)``: ``fail`` raises the
  ``FMUCallError`` naming instance, function and time (``Slave.check``), so no call follows
  an Error or a Fatal;
- a ``Get`` whose outputs sit side by side in the output buffer (``values``, in slot
  order) writes straight into it; a ``Set`` whose sources sit side by side passes a view of
  it; any other value moves by one element copy (for the few values of one call cheaper
  than a numpy call), through the connection's transform where it has one;
- an instance whose call is a Python method (``MESlave``, a replaced method) gets that
  method called, which checks its status itself.

The generated source reads as the FMI call sequence: each object is named after its
instance and call (``mass_fmi2DoStep``, ``pid_set_Real_values``), each call has a comment
above it (``# pid.fmi2SetReal(r <- reference.r, y <- mass.x)``), and the source is in
``linecache`` under ``<cosim MODE step: INSTANCES HASH>`` so a traceback shows its lines
(``cosim.codegen``); it is kept on each function (``__source__``) and logged at DEBUG. The
code objects are cached by source, so a ``Simulation``'s later runs only bind new objects.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Sequence
from typing import Any

from fmpy import fmi2 as f2

from .codegen import Names, closure
from .execution import Slave
from .plan import Action, Get, Set, SolveLoop
from .system import IDENTITY

_CTYPES = {"Real": f2.fmi2Real, "Integer": f2.fmi2Integer, "Boolean": f2.fmi2Boolean}
_DOUBLE = ctypes.sizeof(ctypes.c_double)


class Compiler:
    """Builds one hot-path function: call ``do_step`` and ``action`` in the order the
    function makes the calls, then ``function``.

    ``values`` is the algorithm's output buffer (a ctypes double array in the plan's slot
    order); ``sites`` collects ``(slave, function)`` per call site, which ``fail(site,
    status, time)`` turns into the error; ``solve(index, time)`` solves the algebraic loop
    (``SolveLoop``) that ``loop_index`` numbered.
    """

    def __init__(self, values: Any, sites: list[tuple[Slave, str]],
                 fail: Callable[[int, int, float], None],
                 loop_index: Callable[[SolveLoop], int],
                 solve: Callable[[int, float], None], what: str = "exchange") -> None:
        self.values, self.sites, self.loop_index, self.what = values, sites, loop_index, what
        self.lines: list[str] = []
        self.ns = Names(reserved=("st", "t", "k", "t_next", "S", "D", "step", "exchange"))
        self.ns.update(v=values, fail=fail, solve=solve)
        self._clocks: dict[str, str] = {}  # time expression -> its c_double's name

    def bind(self, obj: Any, stem: str) -> str:
        """A local name for ``obj`` in the generated function, after ``stem``."""
        return self.ns.bind(obj, stem)

    def _site(self, slave: Slave, function: str) -> int:
        self.sites.append((slave, function))
        return len(self.sites) - 1

    def _call(self, slave: Slave, function: str, py_args: str, c_args: Sequence[str],
              time: str, what: str) -> int:
        """A checked call of ``slave.function`` (as the method: ``py_args``; in C:
        ``c_args`` after the instance handle), under the comment ``# instance.function(
        what)``; its site."""
        site = self._site(slave, function)
        fn = slave.c_function(function)
        self.lines.append(f"# {slave.name}.{function}({what})")
        stem = f"{slave.name}_{function}"
        if fn is None:  # the instance's own method, which checks its status itself
            self.lines.append(f"{self.bind(getattr(slave, function), stem)}({py_args})")
        else:
            f, c = self.bind(fn, stem), self.bind(slave.handle, f"{slave.name}_c")
            self.lines += [f"st = {f}({c}, {', '.join(c_args)})",
                           f"if st > 1: fail({site}, st, {time})"]
        return site

    def clock(self, expression: str) -> str:
        """A c_double holding ``expression`` (of the function's arguments), set once."""
        name = self._clocks.get(expression)
        if name is None:
            stem = "c_time" if expression in ("t", "t_next") else "c_step"
            name = self._clocks[expression] = self.bind(ctypes.c_double(), stem)
            self.lines.append(f"{name}.value = {expression}")
        return name

    # --- calls --------------------------------------------------------------------------
    def do_step(self, slave: Slave, time: str, step: str) -> None:
        """fmi2DoStep(time, step) of ``slave`` (``time``, ``step``: expressions); an FMU that
        cannot vary its step gets its nominal one."""
        what = f"{time}, {step}"
        if slave.c_function("fmi2DoStep") is None:
            self._call(slave, "fmi2DoStep", what, (), time, what)
            return
        h = (self.bind(ctypes.c_double(slave.nominal_step), f"{slave.name}_nominal_step")
             if slave.nominal_step else self.clock(step))
        c_args = (self.clock(time), h, self.bind(f2.fmi2Boolean(f2.fmi2True), "fmi2True"))
        self.lines.append(f"{self.bind(slave, slave.name)}.do_steps += 1")  # counted as made
        self._call(slave, "fmi2DoStep", "", c_args, time,
                   f"{time}, {slave.nominal_step!r}" if slave.nominal_step else what)

    def action(self, action: Action, slaves: dict[str, Slave], time: str) -> None:
        """The calls of one plan action at ``time`` (an expression)."""
        if isinstance(action, SolveLoop):
            self.lines.append(f"solve({self.loop_index(action)}, {time})")
        elif isinstance(action, Get):
            self._get(action, slaves[action.instance], time)
        else:
            self._set(action, slaves[action.instance], time)

    def _view(self, first: int, n: int) -> Any:
        """``values[first:first + n]`` as its own ctypes array (the same memory)."""
        return (ctypes.c_double * n).from_buffer(self.values, first * _DOUBLE)

    def _get(self, a: Get, slave: Slave, time: str) -> None:
        pairs = sorted(zip(a.slots, a.value_references))  # any order reads the same values
        slots = [k for k, _ in pairs]
        n = len(pairs)
        stem = f"{slave.name}_get_{a.type}"
        vr = self.bind((f2.fmi2ValueReference * n)(*(r for _, r in pairs)), f"{stem}_vr")
        direct = a.type == "Real" and slots == list(range(slots[0], slots[0] + n))
        buf = self.bind(self._view(slots[0], n) if direct else (_CTYPES[a.type] * n)(),
                        f"{stem}_values")
        names = {k: v for k, v in zip(a.slots, a.variables)}
        self._call(slave, f"fmi2Get{a.type}", f"{vr}, {n}, {buf}, {time}",
                   (vr, self.bind(ctypes.c_size_t(n), f"{stem}_n"), buf), time,
                   ", ".join(names[k] for k in slots))
        if not direct:
            self.lines += [f"v[{k}] = {buf}[{j}]" for j, k in enumerate(slots)]

    def _set(self, a: Set, slave: Slave, time: str) -> None:
        n = len(a.slots)
        stem = f"{slave.name}_set_{a.type}"
        vr = self.bind((f2.fmi2ValueReference * n)(*a.value_references), f"{stem}_vr")
        plain = a.type == "Real" and a.transforms is None
        transforms = a.transforms or (IDENTITY,) * n
        if plain and list(a.slots) == list(range(a.slots[0], a.slots[0] + n)):
            buf = self.bind(self._view(a.slots[0], n), f"{stem}_values")
        else:
            buf = self.bind((_CTYPES[a.type] * n)(), f"{stem}_values")
            for j, k in enumerate(a.slots):  # one element copy, through the transform
                self.lines.append(f"{buf}[{j}] = " + transforms[j].expression(
                    f"v[{k}]", self.bind, integer=a.type != "Real"))
        moved = [f"{var} <- " + (f"{si}.{sv}" if tr.identity else
                                 tr.expression(f"{si}.{sv}", _literal))
                 for var, (si, sv), tr in zip(a.variables, a.sources, transforms)]
        self._call(slave, f"fmi2Set{a.type}", f"{vr}, {n}, {buf}, {time}",
                   (vr, self.bind(ctypes.c_size_t(n), f"{stem}_n"), buf), time,
                   ", ".join(moved))

    # --- the function ---------------------------------------------------------------------
    def function(self, name: str, params: str) -> Callable[..., None]:
        """The function ``name(params)`` making every call added so far."""
        return closure(name, params, self.lines, self.ns, self.what)


def _literal(obj: Any, stem: str) -> str:
    """A transform's constant as written in a comment (``Transform.expression``'s bind)."""
    return repr(obj)
