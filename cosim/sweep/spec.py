"""What a sweep runs: the spec (TOML or Python), its topology and its runs.

A spec names a topology (a registered name, an SSP file or a Python factory
``"module:function"``), the parameters to vary as ``"instance.parameter"`` (a list, a grid
or a distribution), how distributions are sampled (Latin hypercube or Monte Carlo, from a
seed that is recorded), the metrics of every run, the step, the horizon and an optional
decimated time series. ``load_spec(path)`` reads one from TOML; every mistake is an
``InputError`` naming the file and the key.

The runs are the Cartesian product of the lists and grids, in the order they are given,
times ``samples`` draws of the distributed parameters; every grid point gets the same draws
(common random numbers, so differences along the grid are not sampling noise).
"""

from __future__ import annotations

import hashlib
import importlib
import itertools
import json
import math
import secrets
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats
from scipy.stats import qmc

from ..engine.system import System
from ..errors import InputError
from ..paths import plain_name
from .measures import METRICS, MetricSpec, check_metric

DISTRIBUTIONS = ("uniform", "normal", "log-uniform")
SAMPLING = ("latin-hypercube", "monte-carlo")
MASTER_OPTIONS = ("algebraic_loops", "tolerance", "max_iterations", "extrapolation")


class SpecError(InputError):
    """A sweep spec is wrong: the message names the file (if any), the key and the fix."""


@dataclass(frozen=True)
class Values:
    """A parameter taking each of ``values`` (a list, or a grid made from start/stop/num)."""

    values: tuple[float, ...]
    log: bool = False  # spaced logarithmically (plots use a log axis)


@dataclass(frozen=True)
class Distribution:
    """A distributed parameter: ``uniform`` (low, high), ``log-uniform`` (low, high > 0) or
    ``normal`` (mean, std, optionally truncated to [low, high])."""

    kind: str
    low: float = -math.inf
    high: float = math.inf
    mean: float = 0.0
    std: float = 1.0

    @property
    def log(self) -> bool:
        return self.kind == "log-uniform"

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The values at probabilities ``u`` in [0, 1) (inverse CDF)."""
        if self.kind == "uniform":
            return self.low + u * (self.high - self.low)
        if self.kind == "log-uniform":
            return np.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        a, b = (self.low - self.mean) / self.std, (self.high - self.mean) / self.std
        return np.asarray(stats.truncnorm.ppf(u, a, b, loc=self.mean, scale=self.std))


Variation = Values | Distribution


@dataclass(frozen=True)
class SweepSpec:
    """A sweep, as data (``load_spec`` reads one from TOML; see the module docstring)."""

    topology: str | Callable[..., System]
    parameters: Mapping[str, Variation] = field(default_factory=dict)
    metrics: tuple[MetricSpec, ...] = ()
    signals: Mapping[str, str] = field(default_factory=dict)
    stop: float | None = None
    step: float | None = None
    start: float = 0.0
    mode: str = "exact"
    options: Mapping[str, Any] = field(default_factory=dict)  # the other master options
    samples: int = 0
    sampling: str = "latin-hypercube"
    seed: int | None = None
    series: tuple[str, ...] = ()
    decimation: int = 1
    timeout: float | None = None
    arguments: Mapping[str, Any] = field(default_factory=dict)  # of a factory
    fmu_dir: Path | None = None
    name: str = "sweep"
    source: Path | None = None  # the TOML file it came from

    def where(self, key: str) -> str:
        return f"{self.source}: {key}" if self.source else key

    def fail(self, key: str, message: str) -> SpecError:
        return SpecError(f"{self.where(key)}: {message}")

    def with_seed(self) -> SweepSpec:
        """The spec with a seed (drawn now, and recorded with the results, if none)."""
        return self if self.seed is not None else replace(self, seed=secrets.randbits(62))

    def as_dict(self) -> dict[str, Any]:
        """The spec as JSON-safe data (stored with the results)."""
        def variation(v: Variation) -> dict[str, Any]:
            if isinstance(v, Values):
                return {"values": list(v.values), "log": v.log}
            bound = {k: x if math.isfinite(x) else None
                     for k, x in (("low", v.low), ("high", v.high))}
            return {"distribution": v.kind, **bound, "mean": v.mean, "std": v.std}

        return {
            "name": self.name, "topology": _callable_name(self.topology),
            "arguments": dict(self.arguments),
            "parameters": {k: variation(v) for k, v in self.parameters.items()},
            "metrics": {m.name: {"kind": m.kind, "function": _callable_name(m.function),
                                 **dict(m.options)} for m in self.metrics},
            "signals": dict(self.signals), "stop": self.stop, "step": self.step,
            "start": self.start, "mode": self.mode, "options": dict(self.options),
            "samples": self.samples, "sampling": self.sampling, "seed": self.seed,
            "series": list(self.series), "decimation": self.decimation,
            "timeout": self.timeout,
            "fmu_dir": None if self.fmu_dir is None else str(self.fmu_dir),
            "source": None if self.source is None else str(self.source)}


def _callable_name(f: Any) -> Any:
    if f is None or isinstance(f, str):
        return f
    return f"{getattr(f, '__module__', '?')}:{getattr(f, '__qualname__', repr(f))}"


# --- reading TOML -------------------------------------------------------------------------
_TOP_KEYS = {"name", "topology", "arguments", "parameters", "metrics", "signals", "stop",
             "step", "start", "mode", "samples", "sampling", "seed", "series", "timeout",
             "fmu_dir", *MASTER_OPTIONS}


def load_spec(path: str | Path) -> SweepSpec:
    """Read a sweep spec from a TOML file (a SpecError names the file and the key)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SpecError(f"{path}: no such sweep spec") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"{path}: cannot read it: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML: {exc}") from None
    return spec_from_dict(data, source=path)


def spec_from_dict(data: Mapping[str, Any], source: Path | None = None) -> SweepSpec:
    """A spec from plain data (the TOML's tables), checked (see ``SweepSpec``)."""
    s = SweepSpec(topology="", source=source)
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise s.fail(unknown[0], f"unknown key; the keys are {sorted(_TOP_KEYS)}")
    if "topology" not in data:
        raise s.fail("topology", "missing: a registered topology name, an SSP file or a "
                     "Python factory 'module:function'")
    topo = _typed(s, "topology", data["topology"], str)
    base = source.parent if source is not None else Path.cwd()
    if topo.endswith(".ssp") and not Path(topo).is_absolute():
        topo = str(base / topo)
    fmu_dir = data.get("fmu_dir")
    series = data.get("series", {})
    _typed(s, "series", series, dict)
    extra = sorted(set(series) - {"record", "decimation"})
    if extra:
        raise s.fail(f"series.{extra[0]}", "unknown key; series has 'record' and 'decimation'")
    spec = SweepSpec(
        topology=topo,
        arguments=_typed(s, "arguments", data.get("arguments", {}), dict),
        parameters={k: parse_variation(s, k, v)
                    for k, v in _typed(s, "parameters", data.get("parameters", {}),
                                       dict).items()},
        metrics=parse_metrics(s, data.get("metrics", {})),
        signals=_signals(s, data.get("signals", {})),
        stop=_number(s, "stop", data.get("stop")),
        step=_number(s, "step", data.get("step")),
        start=_number(s, "start", data.get("start", 0.0)) or 0.0,
        mode=_typed(s, "mode", data.get("mode", "exact"), str),
        options={k: data[k] for k in MASTER_OPTIONS if k in data},
        samples=_typed(s, "samples", data.get("samples", 0), int),
        sampling=_typed(s, "sampling", data.get("sampling", "latin-hypercube"), str),
        seed=_typed(s, "seed", data["seed"], int) if "seed" in data else None,
        series=tuple(_typed(s, "series.record", series.get("record", []), list)),
        decimation=_typed(s, "series.decimation", series.get("decimation", 1), int),
        timeout=_number(s, "timeout", data.get("timeout")),
        fmu_dir=None if fmu_dir is None else base / _typed(s, "fmu_dir", fmu_dir, str),
        name=_typed(s, "name", data.get("name", source.stem if source else "sweep"), str),
        source=source)
    check(spec)
    return spec


def _typed(s: SweepSpec, key: str, value: Any, kind: type) -> Any:
    if kind is int and isinstance(value, bool) or not isinstance(value, kind):
        raise s.fail(key, f"{value!r} is not {'an' if kind is int else 'a'} "
                     f"{ {str: 'string', int: 'integer', dict: 'table', list: 'array'}[kind]}")
    return value


def _number(s: SweepSpec, key: str, value: Any) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) \
            or not math.isfinite(value):
        raise s.fail(key, f"{value!r} is not a finite number")
    return float(value)


def _signals(s: SweepSpec, data: Any) -> dict[str, str]:
    out = {}
    for role, name in _typed(s, "signals", data, dict).items():
        out[role] = _typed(s, f"signals.{role}", name, str)
    return out


def parse_variation(s: SweepSpec, name: str, v: Any) -> Variation:
    """One ``[parameters]`` entry: an array, ``{values = [...]}``, ``{start, stop, num,
    scale}`` or ``{distribution = ..., ...}``."""
    key = f"parameters.{name!r}" if "." in name else f"parameters.{name}"
    inst, dot, pname = name.partition(".")
    if not dot or not inst or not pname:
        raise s.fail(key, "a parameter is named 'instance.parameter' (quote it in TOML)")
    if isinstance(v, list):
        v = {"values": v}
    if not isinstance(v, dict):
        raise s.fail(key, f"{v!r} is neither an array of values nor a table")

    def num(k: str, default: float | None = None) -> float:
        if k not in v:
            if default is None:
                raise s.fail(f"{key}.{k}", "missing")
            return default
        x = _number(s, f"{key}.{k}", v[k])
        assert x is not None
        return x

    def allowed(*keys: str) -> None:
        extra = sorted(set(v) - set(keys))
        if extra:
            raise s.fail(f"{key}.{extra[0]}", f"unknown key here; allowed: {list(keys)}")

    if "values" in v:
        allowed("values")
        values = _typed(s, f"{key}.values", v["values"], list)
        if not values:
            raise s.fail(f"{key}.values", "empty")
        return Values(tuple(_number(s, f"{key}.values", x) or 0.0 for x in values))
    if "distribution" in v:
        kind = v["distribution"]
        if kind not in DISTRIBUTIONS:
            raise s.fail(f"{key}.distribution", f"{kind!r}; one of {list(DISTRIBUTIONS)}")
        if kind == "normal":
            allowed("distribution", "mean", "std", "low", "high")
            d = Distribution(kind, num("low", -math.inf), num("high", math.inf),
                             num("mean"), num("std"))
            if d.std <= 0:
                raise s.fail(f"{key}.std", f"{d.std!r} is not positive")
            if d.low >= d.high:
                raise s.fail(f"{key}.low", f"{d.low!r} is not below high {d.high!r}")
            return d
        allowed("distribution", "low", "high")
        d = Distribution(kind, num("low"), num("high"))
        if not d.low < d.high:
            raise s.fail(f"{key}.low", f"{d.low!r} is not below high {d.high!r}")
        if kind == "log-uniform" and d.low <= 0:
            raise s.fail(f"{key}.low", f"{d.low!r}: a log-uniform range must be positive")
        return d
    if "start" in v or "num" in v:
        allowed("start", "stop", "num", "scale")
        n = _typed(s, f"{key}.num", v.get("num"), int)
        scale = v.get("scale", "linear")
        a, b = num("start"), num("stop")
        if n < 1:
            raise s.fail(f"{key}.num", f"{n!r} is not a positive number of points")
        if scale == "log":
            if a <= 0 or b <= 0:
                raise s.fail(f"{key}.start", "a log grid needs positive start and stop")
            return Values(tuple(float(x) for x in np.geomspace(a, b, n)), log=True)
        if scale != "linear":
            raise s.fail(f"{key}.scale", f"{scale!r}; 'linear' or 'log'")
        return Values(tuple(float(x) for x in np.linspace(a, b, n)))
    raise s.fail(key, "give an array of values, {values = [...]}, {start, stop, num, scale} "
                 f"or {{distribution = ...}} (one of {list(DISTRIBUTIONS)})")


def parse_metrics(s: SweepSpec, data: Any) -> tuple[MetricSpec, ...]:
    """``metrics = ["rmd", ...]`` or ``[metrics]`` with one table per column:
    ``name = {kind = ..., option = ...}`` (kind defaults to the name) or
    ``name = {function = "module:function", unit = ..., option = ...}``."""
    if isinstance(data, list):
        data = {_typed(s, "metrics", m, str): {} for m in data}
    out = []
    for name, opts in _typed(s, "metrics", data, dict).items():
        opts = dict(_typed(s, f"metrics.{name}", opts, dict))
        kind, function = opts.pop("kind", None), opts.pop("function", None)
        if function is not None:
            _typed(s, f"metrics.{name}.function", function, str)
        elif kind is None:
            kind = name
        out.append(MetricSpec(name, kind, function, opts))
    return tuple(out)


def check(spec: SweepSpec) -> None:
    """Checks that need no FMU (topology-dependent ones are in ``cosim.sweep.runner``)."""
    if not plain_name(spec.name):
        raise spec.fail("name", f"{spec.name!r} is not a plain folder name (no '/', '\\', "
                        "':' or '..'): the sweep's results go to <results>/sweeps/<name>")
    if spec.sampling not in SAMPLING:
        raise spec.fail("sampling", f"{spec.sampling!r}; one of {list(SAMPLING)}")
    random = [k for k, v in spec.parameters.items() if isinstance(v, Distribution)]
    if random and spec.samples < 1:
        raise spec.fail("samples", f"missing or not positive: {random} are distributions, "
                        "'samples' says how many draws")
    if not random and spec.samples > 1:
        raise spec.fail("samples", f"{spec.samples} draws, but no parameter is a "
                        "distribution: the runs would repeat each other")
    if spec.decimation < 1:
        raise spec.fail("series.decimation", f"{spec.decimation!r} is not a positive integer")
    if spec.timeout is not None and spec.timeout <= 0:
        raise spec.fail("timeout", f"{spec.timeout!r} s is not positive")
    if not spec.metrics:
        raise spec.fail("metrics", "missing: a sweep stores its metrics, one column each; "
                        f"name at least one (registered: {sorted(METRICS)}) or a function "
                        "'module:function'")
    names = [m.name for m in spec.metrics]
    clash = sorted(set(names) & set(spec.parameters))
    if clash:
        raise spec.fail(f"metrics.{clash[0]}", "a metric has the name of a parameter")
    for m in spec.metrics:
        check_metric(spec, m)


# --- the topology -------------------------------------------------------------------------
@dataclass(frozen=True)
class Topology:
    """The resolved topology of a spec: the system, step, horizon and start time."""

    system: System
    step: float
    stop: float
    start: float


def resolve_topology(spec: SweepSpec) -> Topology:
    """Build the spec's system and take step and horizon from it where the spec has none."""
    step, stop, start, t = spec.step, spec.stop, spec.start, spec.topology
    if callable(t):
        system = _call_factory(spec, t)
    elif t.endswith(".ssp"):
        from ..ssp import read_ssp

        if not Path(t).exists():
            raise spec.fail("topology", f"no such SSP file {t!r}")
        system, exp = read_ssp(t)
        step = exp.step if step is None else step
        stop = exp.stop if stop is None else stop
    elif ":" in t:
        module, _, func = t.partition(":")
        try:
            factory = getattr(importlib.import_module(module), func)
        except (ImportError, AttributeError) as exc:
            raise spec.fail("topology", f"cannot import the factory {t!r}: {exc}") from None
        system = _call_factory(spec, factory)
    else:
        from ..topologies import TOPOLOGIES

        if t not in TOPOLOGIES:
            raise spec.fail("topology", f"unknown topology {t!r}: a registered name (have "
                            f"{sorted(TOPOLOGIES)}), FILE.ssp or 'module:function'")
        if spec.arguments:
            raise spec.fail("arguments", "only a factory 'module:function' takes arguments")
        reg = TOPOLOGIES[t]
        system = reg.build()
        step = reg.step if step is None else step
        stop = reg.stop if stop is None else stop
    if not isinstance(system, System):
        raise spec.fail("topology", f"{t!r} gave a {type(system).__name__}, not a System")
    if spec.fmu_dir is not None:
        system = replace(system, fmu_dir=spec.fmu_dir)
    if step is None:
        raise spec.fail("step", "missing (the topology gives no communication step)")
    if stop is None:
        raise spec.fail("stop", "missing (the topology gives no horizon)")
    return Topology(system, step, stop, start)


def _call_factory(spec: SweepSpec, factory: Callable[..., Any]) -> Any:
    try:
        return factory(**spec.arguments)
    except TypeError as exc:
        raise spec.fail("arguments", f"the factory refused them: {exc}") from None


def system_data(system: System) -> dict[str, Any]:
    """The topology as plain data (FMUs by model file name, not by where they lie)."""
    return {"instances": [{"name": i.name, "fmu": Path(i.fmu).name, "step": i.step,
                           "parameters": {k: repr(v) for k, v in sorted(i.parameters.items())}}
                          for i in system.instances],
            "connections": [[c.source, c.target] for c in system.connections]}


def digest(data: Any) -> str:
    """sha256 of canonical JSON."""
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()


# --- the runs -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    """One run: its number in the spec and its parameter values by 'instance.parameter'."""

    index: int
    values: Mapping[str, float]

    def nested(self) -> dict[str, dict[str, float]]:
        """{instance: {parameter: value}}, as ``Simulation.run(parameters=...)`` takes."""
        out: dict[str, dict[str, float]] = {}
        for name, value in self.values.items():
            inst, _, pname = name.partition(".")
            out.setdefault(inst, {})[pname] = value
        return out


def draws(spec: SweepSpec) -> np.ndarray:
    """Probabilities in [0, 1), one row per draw, one column per distributed parameter,
    from the spec's seed (Latin hypercube or Monte Carlo)."""
    d = sum(isinstance(v, Distribution) for v in spec.parameters.values())
    if d == 0:
        return np.empty((1, 0))
    if spec.seed is None:
        raise spec.fail("seed", "a spec with distributions needs a seed (with_seed())")
    rng = np.random.default_rng(spec.seed)
    if spec.sampling == "latin-hypercube":
        return np.asarray(qmc.LatinHypercube(d=d, rng=rng).random(spec.samples))
    return rng.random((spec.samples, d))


def cases(spec: SweepSpec) -> list[Case]:
    """Every run of the spec, numbered: lists and grids crossed, times the draws."""
    fixed = [(k, v.values) for k, v in spec.parameters.items() if isinstance(v, Values)]
    random = [(k, v) for k, v in spec.parameters.items() if isinstance(v, Distribution)]
    u = draws(spec)
    sampled = np.column_stack([d.ppf(u[:, j]) for j, (_, d) in enumerate(random)]) \
        if random else u
    out: list[Case] = []
    for point in itertools.product(*(vals for _, vals in fixed)):
        for row in sampled:
            values = {k: float(x) for (k, _), x in zip(fixed, point)}
            values.update({k: float(x) for (k, _), x in zip(random, row)})
            ordered = {k: values[k] for k in spec.parameters}
            out.append(Case(len(out), ordered))
    return out
