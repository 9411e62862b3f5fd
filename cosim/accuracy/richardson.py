"""The coupling error of a loop, estimated: against the monolithic reference where every
FMU has a kernel here, by step halving (Richardson) where one does not.

A loop holding an FMU from another tool has no monolithic reference, but its coupling error
still shrinks with the communication step at the coupling's order p: with results y_h,
y_{h/2}, y_{h/4} (the discrete instances kept at h, so the closed loop is the same),

    p ~ log2( max|y_h - y_{h/2}| / max|y_{h/2} - y_{h/4}| ),
    e(h) ~ max |y_h - y_{h/2}| / (1 - 2^-p)      (the extrapolated error of y_h),

on the grid of h. The estimate is labelled as such wherever it is reported; it assumes the
asymptotic regime (check ``order`` against the coupling's theoretical order) and cannot see
an error that does not shrink with h (the delayed mode's controller delay).

Its assumption is a converging error. ``converging`` says when the numbers contradict it: the
differences do not shrink (observed order below ORDER_MIN, or none), or, where the true
error is known, that error does not shrink with h (a part held fixed across h, which every
run carries alike, so step halving cannot see it). Such an estimate is labelled unreliable.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..engine.master import simulate
from ..engine.recorder import Result
from ..engine.system import System
from .reference import MonolithicReference, coupling_error, missing_kernels

METHOD_REFERENCE = "monolithic reference"
METHOD_RICHARDSON = "Richardson (step halving h, h/2, h/4)"


def held_at(system: System, step: float) -> System:
    """``system`` with every instance whose outputs are all discrete (sampled controllers,
    observers, sensors) at its own step ``step`` (unless it has one): refining the master's
    step then refines only the continuous couplings."""
    vs = system.validate()
    for inst in system.instances:
        outs = vs.outputs(inst.name)
        if inst.step is None and outs and not any(vs.continuous(inst.name, v.name)
                                                   for v in outs):
            system = system.replace_instance(inst.name, step=step)
    return system


# Smallest observed order for a converging error [choice]: half a first-order coupling.
# Below it the differences shrink by less than 2^0.5 per halving and the extrapolation
# factor 1 / (1 - 2^-p) exceeds 3.4, growing without bound as p -> 0.
ORDER_MIN = 0.5


def converging(order: float, error_order: float = float("nan")) -> tuple[bool, str]:
    """(whether the estimate's assumption holds, why not): ``order`` is the differences'
    observed order, ``error_order`` the true error's observed order where a reference
    gives it (nan: unknown)."""
    if not (math.isfinite(order) and order >= ORDER_MIN):
        return False, (f"unreliable: the differences between h, h/2, h/4 do not shrink "
                       f"(observed order {order:.2f}, below {ORDER_MIN:g}): no converging "
                       "error to extrapolate")
    if math.isfinite(error_order) and error_order < ORDER_MIN:
        return False, (f"unreliable: the error against the reference does not shrink with h "
                       f"(observed order {error_order:.2f}, below {ORDER_MIN:g}); the "
                       f"differences (order {order:.2f}) see only the part that does, not "
                       "the part held fixed across h")
    return True, ""


DELAYED_FIXED = ("unreliable: the delayed mode hands each discrete instance's output on one "
                 "of its own steps late, and those instances keep their own step when h is "
                 "halved: an error held fixed across h, which step halving cannot see")


def richardson(results: list[Result], output: str) -> dict[str, Any]:
    """The coupling error of ``results[0]`` from runs at h, h/2, h/4 (in that order)."""
    y = [r[output] for r in results]
    coarse = len(y[0])
    on_h = [yi[:: 2**j][:coarse] for j, yi in enumerate(y)]
    d1 = np.abs(on_h[0] - on_h[1])
    d2 = np.abs(on_h[1] - on_h[2])
    m1, m2 = float(d1.max()), float(d2.max())
    order = math.log2(m1 / m2) if m1 > 0 and m2 > 0 else float("nan")
    p = order if math.isfinite(order) and order > 0.2 else 1.0  # a first-order coupling
    factor = 1.0 / (1.0 - 2.0 ** -p)
    i = int(np.argmax(d1))
    scale = float(np.max(np.abs(on_h[1])))
    reliable, why = converging(order)
    return {"max_abs": m1 * factor, "at_time": float(results[0].time[i]),
            "relative": m1 * factor / scale if scale > 0 else float("nan"),
            "order": order, "method": METHOD_RICHARDSON, "reliable": reliable, "why": why}


def estimate_coupling_error(system: System, stop: float, step: float, output: str,
                            method: Any = "DOP853", **options: Any) -> dict[str, Any]:
    """Max |co-simulation - exact| of ``output`` at communication ``step``: against the
    monolithic reference when every FMU has a kernel here, else by Richardson; the dict
    says which (``method``) and, for Richardson, the observed ``order`` and whether its
    assumption holds (``reliable``, ``why`` not)."""
    if not missing_kernels(system):
        res = simulate(system, stop, step, record=[output], **options)
        ref = MonolithicReference(system, method=method).run(stop, step)
        return {**coupling_error(res, ref, output), "order": float("nan"),
                "method": METHOD_REFERENCE, "reliable": True, "why": ""}
    held = held_at(system, step)
    runs = [simulate(held, stop, step / 2**j, record=[output], **options) for j in range(3)]
    est = richardson(runs, output)
    if options.get("mode") == "delayed" and est["reliable"]:
        est.update(reliable=False, why=DELAYED_FIXED)
    return est
