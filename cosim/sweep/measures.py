"""The metrics a sweep computes per run: a registry over ``cosim.metrics``, plus user
functions.

A registered metric reads named roles of the run's recorded signals: ``error`` (e = r - y),
``output`` (y), ``velocity`` (v) and ``reference`` (r), each an ``"instance.variable"``
given in the spec's ``[signals]`` table or in the metric's own options. Its unit follows
from the signals' units. A user function is ``f(result, **options) -> float``; the run's
parameters are in ``result.info["parameters"]``, its ``unit`` option (if any) names the
unit of its value and its ``reads`` option (if any) the outputs it reads: then only those
(and the other metrics' signals) are recorded, else every output is.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ..engine.recorder import Result
from ..reporting import metrics as m

ROLES = ("error", "output", "velocity", "reference")

Signals = Mapping[str, np.ndarray]


@dataclass(frozen=True)
class MetricSpec:
    """One metric column: ``name``, the registered metric ``kind`` or a user ``function``
    (``"module:function"`` or a callable), its options (signal names among them)."""

    name: str
    kind: str | None = None
    function: str | Callable[..., float] | None = None
    options: Mapping[str, Any] = field(default_factory=dict)


class HasMetrics(Protocol):
    """What the metric checks read of a spec (``cosim.sweep.spec.SweepSpec``, which imports
    this module)."""

    @property
    def metrics(self) -> tuple[MetricSpec, ...]: ...

    @property
    def signals(self) -> Mapping[str, str]: ...

    def fail(self, key: str, message: str) -> Exception: ...


@dataclass(frozen=True)
class Metric:
    """A registered metric: the roles it reads, its options with defaults (None: required
    unless derived from the step), the unit of its value (a role's unit or a fixed one)."""

    name: str
    description: str
    roles: tuple[str, ...]
    compute: Callable[..., float]
    unit: str  # "role:<r>" for the unit of role r, else the unit itself
    options: Mapping[str, Any]
    optional_roles: tuple[str, ...] = ()


def _step(t: np.ndarray, s: Signals) -> tuple[float, float]:
    """(time of the command change, commanded change r_end - y_0) from reference and output:
    the first time r leaves r[0] (else the start), and the way y has to go."""
    r, y = s["reference"], s["output"]
    moved = np.nonzero(r != r[0])[0]
    t_cmd = float(t[moved[0]]) if len(moved) else float(t[0])
    return t_cmd, float(r[-1] - y[0])


def _rmd(t: np.ndarray, s: Signals) -> float:
    return m.rmd(s["error"])


def _peak(t: np.ndarray, s: Signals, t_from: float) -> float:
    return m.peak_error(s["error"][t >= t_from])


def _steady(t: np.ndarray, s: Signals, fraction: float) -> float:
    return m.steady_state_error(s["error"], fraction)["mean"]


def _final(t: np.ndarray, s: Signals) -> float:
    return float(abs(s["error"][-1]))


def _band(t: np.ndarray, s: Signals, band: float | None, relative: float) -> float:
    if band is not None:
        return band
    if "reference" not in s or "output" not in s:
        raise ValueError("give 'band', or the reference and output signals to take it as "
                         f"{relative:g} of the commanded change")
    return relative * abs(_step(t, s)[1])


def _settling(t: np.ndarray, s: Signals, band: float | None, relative: float) -> float:
    return m.settling_time(t, s["error"], _band(t, s, band, relative))


def _dead_zone(t: np.ndarray, s: Signals, t_cmd: float | None, change: float | None,
               fraction: float) -> float:
    if t_cmd is None or change is None:
        if "reference" not in s:
            raise ValueError("give 't_cmd' and 'change', or the reference signal")
        t0, c0 = _step(t, s)
        t_cmd = t0 if t_cmd is None else t_cmd
        change = c0 if change is None else change
    return m.starting_dead_zone(t, s["output"], t_cmd, change, fraction)


def _stick_slip(t: np.ndarray, s: Signals, band: float | None, relative: float,
                t_from: float, fraction: float) -> float:
    v = s["velocity"]
    return m.stick_slip_duration(t, v, t_from, m.peak_fraction(v, fraction), s["error"],
                                 _band(t, s, band, relative))


def _reversals(t: np.ndarray, s: Signals) -> float:
    return float(len(m.reversals(s["velocity"])))


METRICS: dict[str, Metric] = {d.name: d for d in (
    Metric("rmd", "root mean square error sqrt(mean e^2)", ("error",), _rmd, "role:error", {}),
    Metric("peak_error", "max |e| from t_from on", ("error",), _peak, "role:error",
           {"t_from": -math.inf}),
    Metric("steady_state_error", "mean |e| over the last 'fraction' of the run",
           ("error",), _steady, "role:error", {"fraction": 0.1}),
    Metric("final_error", "|e| at the end of the run", ("error",), _final, "role:error", {}),
    Metric("settling_time", "last time |e| leaves the band (nan: not settled)", ("error",),
           _settling, "s", {"band": None, "relative": 0.02}, ("reference", "output")),
    Metric("dead_zone", "starting dead zone: from the command change until y has moved by "
           "'fraction' of it", ("output",), _dead_zone, "s",
           {"t_cmd": None, "change": None, "fraction": 0.01}, ("reference",)),
    Metric("stick_slip_time", "total time of stick-slip (stuck and slipping in turn while "
           "|e| > band) after t_from", ("velocity", "error"), _stick_slip, "s",
           {"band": None, "relative": 0.02, "t_from": 0.0, "fraction": 1e-3},
           ("reference", "output")),
    Metric("reversals", "number of velocity sign changes", ("velocity",), _reversals, "1", {}),
)}


@dataclass(frozen=True)
class BoundMetric:
    """A metric of one sweep, resolved: its column name, the signals it reads by role, its
    options, and either the registered metric or the user function."""

    name: str
    signals: Mapping[str, str]  # role -> "instance.variable"
    options: Mapping[str, Any]
    kind: str | None = None
    function: Callable[..., float] | str | None = None
    unit: str = ""
    reads: tuple[str, ...] | None = None  # a user function's outputs (None: it may read any)

    def __call__(self, result: Result) -> float:
        if self.kind is not None:
            sig = {role: result[name] for role, name in self.signals.items()}
            return float(METRICS[self.kind].compute(result.time, sig, **self.options))
        f = self.function
        if isinstance(f, str):
            f = import_function(f)
        assert callable(f)
        return float(f(result, **self.options))


def import_function(name: str) -> Callable[..., Any]:
    module, _, func = name.partition(":")
    f = getattr(importlib.import_module(module), func)
    if not callable(f):
        raise TypeError(f"{name} is not callable")
    return f


def check_metric(spec: HasMetrics, ms: MetricSpec) -> None:
    """Check one metric of a spec as data (no topology needed)."""
    key = f"metrics.{ms.name}"
    if ms.function is not None:
        if isinstance(ms.function, str):
            if ":" not in ms.function:
                raise spec.fail(f"{key}.function", f"{ms.function!r} is not 'module:function'")
            try:
                import_function(ms.function)
            except (ImportError, AttributeError, TypeError) as exc:
                raise spec.fail(f"{key}.function", f"cannot import it: {exc}") from None
        return
    if ms.kind not in METRICS:
        raise spec.fail(key, f"unknown metric {ms.kind!r}; registered: {sorted(METRICS)} "
                        "(or give function = 'module:function')")
    d = METRICS[ms.kind]
    extra = sorted(set(ms.options) - set(d.options) - set(ROLES))
    if extra:
        raise spec.fail(f"{key}.{extra[0]}", f"not an option of {ms.kind}; its options: "
                        f"{sorted(d.options)} and the signals {list(ROLES)}")


def bind(spec: HasMetrics, units: Mapping[str, str]) -> tuple[BoundMetric, ...]:
    """The spec's metrics resolved against the system's outputs (``units``: name -> unit);
    a missing or unknown signal is a SpecError naming the metric and the role."""
    out = []
    for ms in spec.metrics:
        key = f"metrics.{ms.name}"
        if ms.function is not None:
            opts = dict(ms.options)
            unit = str(opts.pop("unit", ""))
            reads = opts.pop("reads", None)
            if reads is not None:
                if not isinstance(reads, list | tuple) or not all(
                        isinstance(n, str) for n in reads):
                    raise spec.fail(f"{key}.reads", f"{reads!r} is not an array of output "
                                    "names 'instance.variable'")
                unknown = [n for n in reads if n not in units]
                if unknown:
                    raise spec.fail(f"{key}.reads", f"{unknown[0]!r} is not an output of the "
                                    f"system (outputs: {sorted(units)})")
                reads = tuple(reads)
            out.append(BoundMetric(ms.name, {}, opts, function=ms.function, unit=unit,
                                   reads=reads))
            continue
        assert ms.kind is not None
        d = METRICS[ms.kind]
        signals: dict[str, str] = {}
        for role in d.roles + d.optional_roles:
            name = ms.options.get(role, spec.signals.get(role))
            if name is None:
                if role in d.roles:
                    raise spec.fail(f"signals.{role}", f"missing: metric {ms.name!r} "
                                    f"({ms.kind}) reads the {role} signal; name an output "
                                    "'instance.variable' there or in the metric's table")
                continue
            if name not in units:
                raise spec.fail(f"signals.{role}" if role not in ms.options
                                else f"{key}.{role}", f"{name!r} is not an output of the "
                                f"system (outputs: {sorted(units)})")
            signals[role] = name
        opts = {k: v for k, v in {**d.options, **ms.options}.items() if k not in ROLES}
        unit = units[signals[d.unit[5:]]] if d.unit.startswith("role:") else d.unit
        out.append(BoundMetric(ms.name, signals, opts, kind=ms.kind, unit=unit))
    return tuple(out)
