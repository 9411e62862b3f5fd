"""The layers of a co-simulated loop, each run for n steps and timed in CPU time.

Shared by ``bench_master.py`` and ``bench_presliding.py``. Every variant steps the same loop
(``SYSTEMS``) over the same communication step with the same exchange (the master's plan:
``ordered`` for mode exact, ``delayed`` for delayed), so they compute the same trajectory,
and returns the CPU time (``time.process_time``: every thread of this process) of its
stepping loop alone, the loop's FMU count and the final value of every output (hex, for a
bitwise comparison):

- ``master``: ``cosim.master.simulate`` as a user calls it (every output recorded, or one
  output with decimation n); the loop is timed from the end of initialization (an
  observer's ``simulation_initialized``) to its end (``simulation_finished``);
- ``bare``: the same fmi2DoStep / fmi2GetReal / fmi2SetReal calls in generated
  straight-line code, on preallocated buffers, statuses OR-ed and checked after the loop:
  the floor any master pays for these calls. ``calls="lean"`` calls the C functions as the
  master does (``Slave.c_function``: ctypes arguments, no conversion; the GIL held for a
  pythonfmu library), ``calls="fmpy"`` through fmpy's functions (argument conversion, the
  GIL released);
- ``adapters``: the pythonfmu adapters (``KernelSlave``) called from Python as pythonfmu's
  C++ layer calls them (fresh lists per call), no FMI C layer;
- ``kernels``: the kernels alone, called as the adapter calls them (a set writes ``u`` then
  ``compute_outputs``; a doStep is ``advance`` then ``compute_outputs``);
- ``libcosim``: libcosimpy on the topology's SSP export (same FMU files and step), the CPU
  of all its threads (``--pin``: on one core).

``python bench/loops.py --worker VARIANT --system NAME --steps N [--mode M] [--record R]
[--calls C] [--copies K] [--pin]`` runs one variant in this (fresh) process and prints its
JSON (``--copies``: K copies of the loop side by side); ``fresh`` starts that process,
``interleaved`` runs a list of such cases round after round. A case may name another
checkout's tree (``Case.root``, e.g. a 'before' from ``git archive``): its code is
measured, on this checkout's FMU files.
"""

from __future__ import annotations

import argparse
import ctypes
import dataclasses
import functools
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

# the checkout measured: this one, or another's tree (a 'before', see ``Case.root``)
ROOT = Path(os.environ.get("BENCH_ROOT") or Path(__file__).resolve().parent.parent)
for _p in (str(ROOT), str(ROOT / "tests")):
    if _p not in sys.path:
        sys.path.insert(0, _p)

from cosim import tempdirs  # noqa: E402
from cosim.engine.plan import ExchangePlan, Get, Set  # noqa: E402
from cosim.engine.system import Connection, Instance, System  # noqa: E402

C_CHAIN_ADDS = 8  # Add blocks in the C chain


def presliding() -> System:
    from cosim.topologies.presliding import presliding_loop

    return presliding_loop(S=1e3)


def hdd() -> System:
    from cosim.topologies.hdd import hdd_loop

    return hdd_loop("fig6", True, True)


@functools.cache
def c_fmu_dir() -> Path:
    """The C test FMUs, built once per process into a private folder (removed at exit)."""
    from c_fmu.build import build_c_fmu

    where = tempdirs.private_dir("bench")
    build_c_fmu("Mass", where, ("cs",))
    build_c_fmu("Add", where)
    return where


def c_chain() -> System:
    """The C Mass held by a chain of C Add blocks: s -> Add -> ... -> Add -> f, the gains'
    product -100 N/m (a spring: an oscillation of 10 rad/s); every FMU written in C."""
    adds = [Instance(f"add{j}", "Add", {"k1": -100.0 if j == 0 else 1.0, "k2": 0.0})
            for j in range(C_CHAIN_ADDS)]
    pairs = [("mass.s", "add0.u1")] + [(f"add{j}.y", f"add{j + 1}.u1")
                                        for j in range(C_CHAIN_ADDS - 1)]
    pairs.append((f"add{C_CHAIN_ADDS - 1}.y", "mass.f"))
    mass = Instance("mass", "Mass_cs", {"s_start": 0.01})
    return System((mass, *adds), tuple(Connection(a, b) for a, b in pairs), c_fmu_dir())


SYSTEMS: dict[str, tuple[Callable[[], System], float]] = {
    "presliding": (presliding, 1e-3),  # 4 pythonfmu FMUs, 8 connections
    "hdd": (hdd, 1e-5),  # 7 pythonfmu FMUs (Fig. 6 seeks, compensator and observer)
    "c-chain": (c_chain, 1e-3),  # 9 C FMUs (Mass and 8 Add)
}
TOPOLOGIES = {"presliding": "presliding", "hdd": "hdd_fig6_comp_observer"}  # for libcosim


def side_by_side(system: System, copies: int) -> System:
    """``copies`` of ``system`` in one System, instance names prefixed ``c<j>_``."""
    if copies == 1:
        return system
    instances, connections = [], []
    for j in range(copies):
        p = f"c{j}_"
        instances += [dataclasses.replace(i, name=p + i.name) for i in system.instances]
        connections += [Connection(p + c.source, p + c.target) for c in system.connections]
    return System(tuple(instances), tuple(connections), system.fmu_dir)


def _hex(values: Sequence[float]) -> list[str]:
    return [float(v).hex() for v in values]


def _actions(system: System, step: float, mode: str) -> tuple[Any, list[Get | Set]]:
    vs = system.validate()
    plan = ExchangePlan.build(vs, step)
    actions = list(plan.ordered if mode == "exact" else plan.delayed)
    for a in actions:  # what the generated loops handle
        assert isinstance(a, Get) or (isinstance(a, Set) and a.type == "Real"
                                      and a.transforms is None), a
    return plan, actions


# --- the master -----------------------------------------------------------------------------
def master(system: System, step: float, n: int, mode: str = "exact",
           record: str = "all", non_finite: str | None = None) -> dict[str, Any]:
    """One ``simulate`` (``record``: "all" outputs every step, or "one" with decimation n;
    ``non_finite``: the master's option, passed only when given, so that a checkout from
    before it runs too)."""
    from cosim.engine.master import simulate
    from cosim.engine.observer import Observer

    class Clock(Observer):
        def simulation_initialized(self, run: Any) -> None:
            self.values = run.values
            self.start = time.process_time()

        def simulation_finished(self, error: Any) -> None:
            self.end = time.process_time()
            self.final = _hex(self.values)

    simulate(system, 100 * step, step, mode=mode)  # warm-up: imports, extraction, first calls
    clock = Clock()
    names = None if record == "all" else [f"{system.connections[0].source}"]
    extra = {} if non_finite is None else {"non_finite": non_finite}
    res = simulate(system, n * step, step, mode=mode, record=names,
                   decimation=1 if record == "all" else n, observers=[clock], **extra)
    if len(res) != (n + 1 if record == "all" else 2):
        raise RuntimeError(f"master recorded {len(res)} rows")
    return {"cpu": clock.end - clock.start, "fmus": len(system.instances), "steps": n,
            "final": clock.final}


# --- the bare loop ----------------------------------------------------------------------------
def bare(system: System, step: float, n: int, mode: str = "exact",
         calls: str = "lean") -> dict[str, Any]:
    """The master's FMI calls in generated straight-line code (see the module docstring)."""
    from fmpy import fmi2 as f2

    from cosim.engine.execution import Execution

    plan, actions = _actions(system, step, mode)
    _, ordered = _actions(system, step, "exact")  # initialization: every mode's exchange
    vs = plan.vs
    ex = Execution(vs, logging_on=False)  # instantiation and initialization as the master's
    ex.instantiate()
    try:
        ex.setup_and_enter_initialization(0.0, n * step)
        ns: dict[str, Any] = {}
        p = {inst.name: f"i{j}" for j, inst in enumerate(system.instances)}
        for inst in system.instances:
            s = ex.slaves[inst.name]
            functions = s._lean if calls == "lean" else s._functions
            ns[f"{p[inst.name]}_c"] = s.handle if calls == "lean" else s._c
            for fn in ("DoStep", "GetReal", "SetReal", "GetInteger", "GetBoolean"):
                ns[f"{p[inst.name]}_{fn}"] = functions[f"fmi2{fn}"]
        # one buffer per fmi2GetReal; a set whose values are a consecutive run of one get
        # buffer passes a view of it, otherwise its own buffer filled by element copies
        where: dict[tuple[str, str], tuple[str, int]] = {}
        lines: list[str] = []
        for a, act in enumerate(ordered + actions):
            if a == len(ordered):  # the initialization's exchange is complete
                init, lines = lines, []
            q, nv = p[act.instance], len(act.variables)
            ns[f"vr{a}"] = (f2.fmi2ValueReference * nv)(*act.value_references)
            ns[f"n{a}"] = ctypes.c_size_t(nv) if calls == "lean" else nv
            if isinstance(act, Get):
                ns[f"b{a}"] = ({"Real": ctypes.c_double, "Integer": f2.fmi2Integer,
                                "Boolean": f2.fmi2Boolean}[act.type] * nv)()
                for j, v in enumerate(act.variables):
                    where[(act.instance, v)] = (f"b{a}", j)
                lines.append(f"bad |= {q}_Get{act.type}({q}_c, vr{a}, n{a}, b{a})")
                continue
            locs = [where[src] for src in act.sources]
            b0, j0 = locs[0]
            if all(b == b0 and j == j0 + i for i, (b, j) in enumerate(locs)):
                src = ns[b0]
                ns[f"b{a}"] = src if (j0 == 0 and nv == len(src)) else \
                    (ctypes.c_double * nv).from_buffer(src, j0 * ctypes.sizeof(ctypes.c_double))
            else:
                ns[f"b{a}"] = (ctypes.c_double * nv)()
                lines += [f"b{a}[{i}] = {b}[{j}]" for i, (b, j) in enumerate(locs)]
            lines.append(f"bad |= {q}_SetReal({q}_c, vr{a}, n{a}, b{a})")
        # the clock as the master keeps it: t_next = t0 + (k + 1) h, the step t_next - t
        if calls == "lean":
            ns["T"], ns["H"], ns["ONE"] = ctypes.c_double(), ctypes.c_double(), \
                f2.fmi2Boolean(f2.fmi2True)
            steps = ["t = tn", "tn = t0 + (k + 1) * h", "T.value = t", "H.value = tn - t"] + [
                f"bad |= {p[i.name]}_DoStep({p[i.name]}_c, T, H, ONE)" for i in system.instances]
        else:
            steps = ["t = tn", "tn = t0 + (k + 1) * h", "d = tn - t"] + [
                f"bad |= {p[i.name]}_DoStep({p[i.name]}_c, t, d, 1)" for i in system.instances]
        binds = ", ".join(f"{k}={k}" for k in ns)
        src = (f"def initialize(*, {binds}):\n    bad = 0\n"
               + "\n".join("    " + line for line in init) + "\n    return bad\n\n"
               f"def exchange(*, {binds}):\n    bad = 0\n"
               + "\n".join("    " + line for line in lines) + "\n    return bad\n\n"
               f"def run(n, h, t0, *, {binds}):\n    bad = 0\n    tn = t0\n"
               "    for k in range(n):\n"
               + "\n".join("        " + line for line in steps + lines) + "\n    return bad\n")
        code: dict[str, Any] = dict(ns)
        exec(compile(src, "<bare loop>", "exec"), code)  # noqa: S102
        bad = code["initialize"]()  # the outputs in initialization mode, as the master
        ex.exit_initialization(0.0)
        bad |= code["exchange"]()
        if bad > 1:
            raise RuntimeError(f"an FMI call failed during initialization (bits {bad})")
        t0 = time.process_time()
        bad = code["run"](n, step, 0.0)
        cpu = time.process_time() - t0
        if bad > 1:
            raise RuntimeError(f"an FMI call returned above fmi2Warning (bits {bad})")
        final = [float(code[b][j]) for b, j in (where[o] for o in plan.outputs)]
        ex.terminate(n * step)
    finally:
        ex.free()
    return {"cpu": cpu, "fmus": len(system.instances), "steps": n, "final": _hex(final),
            "source": src}


# --- the adapters and the kernels, no FMI ------------------------------------------------------
def _generated(name: str, src: str, ns: dict[str, Any]) -> Callable[..., Any]:
    code = dict(ns)
    exec(compile(src, f"<{name} loop>", "exec"), code)  # noqa: S102
    fn: Callable[..., Any] = code["run"]
    return fn


def adapters(system: System, step: float, n: int, mode: str = "exact") -> dict[str, Any]:
    """The pythonfmu slaves called from Python as pythonfmu's C++ layer calls them."""
    from components.catalog import adapter_class, spec

    plan, actions = _actions(system, step, mode)
    vs = plan.vs
    p = {inst.name: f"s{j}" for j, inst in enumerate(system.instances)}
    ns: dict[str, Any] = {}
    for inst in system.instances:
        slave = adapter_class(spec(vs.descriptions[inst.name].modelName))(
            instance_name=inst.name, resources=None)
        slave.setup_experiment(0.0, n * step, None)
        slave.enter_initialization_mode()
        for name, value in inst.parameters.items():
            slave.set_real([vs.variables[inst.name][name].valueReference], [float(value)])
        ns.update({f"{p[inst.name]}": slave, f"{p[inst.name]}_set": slave.set_real,
                   f"{p[inst.name]}_get": slave.get_real, f"{p[inst.name]}_step": slave.do_step})
    var: dict[tuple[str, str], str] = {}
    lines = []
    for act in actions:
        q, vrs = p[act.instance], list(act.value_references)
        if isinstance(act, Get):
            names = [f"v_{q}_{v}" for v in act.variables]
            var.update({(act.instance, v): x for v, x in zip(act.variables, names)})
            lines.append(f"{', '.join(names)}, = {q}_get({vrs})")
        else:
            lines.append(f"{q}_set({vrs}, [{', '.join(var[s] for s in act.sources)}])")
    steps = ["t = tn", "tn = t0 + (k + 1) * h", "d = tn - t"] + [
        f"ok &= {p[i.name]}_step(t, d)" for i in system.instances]
    out = ", ".join(var[o] for o in plan.outputs)
    binds = ", ".join(f"{k}={k}" for k in ns)
    body = "\n".join("    " + line for line in lines)
    src = (f"def exchange(*, {binds}):\n{body}\n    return {out}\n\n"
           f"def run(n, h, t0, *, {binds}):\n    ok = True\n    tn = t0\n"
           + "".join(f"    {x} = 0.0\n" for x in var.values())
           + "    for k in range(n):\n"
           + "\n".join("        " + line for line in steps + lines)
           + f"\n    return ok, [{out}]\n")
    code = dict(ns)
    exec(compile(src, "<adapter loop>", "exec"), code)  # noqa: S102
    code["exchange"]()
    for inst in system.instances:
        ns[p[inst.name]].exit_initialization_mode()
    code["exchange"]()
    t0 = time.process_time()
    ok, final = code["run"](n, step, 0.0)
    cpu = time.process_time() - t0
    errors = [ns[p[i.name]]._error for i in system.instances if ns[p[i.name]]._error]
    if not ok or errors:
        raise RuntimeError(f"an adapter refused a step: {errors}")
    return {"cpu": cpu, "fmus": len(system.instances), "steps": n, "final": _hex(final),
            "source": src}


def kernels(system: System, step: float, n: int, mode: str = "exact") -> dict[str, Any]:
    """The kernels alone, called as the adapter calls them."""
    from cosim.accuracy.reference import reference_kernels

    plan, actions = _actions(system, step, mode)
    ks = reference_kernels(system)
    p = {inst.name: f"k{j}" for j, inst in enumerate(system.instances)}
    ns: dict[str, Any] = {}
    for name, k in ks.items():
        ns.update({f"{p[name]}_u": k.u, f"{p[name]}_y": k.y, f"{p[name]}_co": k.compute_outputs,
                   f"{p[name]}_adv": k.advance})
    var: dict[tuple[str, str], str] = {}
    lines = []
    for act in actions:
        q = p[act.instance]
        if isinstance(act, Get):
            for v in act.variables:
                var[(act.instance, v)] = f"v_{q}_{v}"
                lines.append(f"v_{q}_{v} = {q}_y[{v!r}]")
        else:
            lines += [f"{q}_u[{v!r}] = {var[s]}" for v, s in zip(act.variables, act.sources)]
            lines.append(f"{q}_co(tt)")
    steps = ["t = tn", "tn = t0 + (k + 1) * h", "d = tn - t", "tt = t + d"] + [
        f"{p[i.name]}_{m}" for i in system.instances for m in ("adv(t, d)", "co(tt)")]
    out = ", ".join(var[o] for o in plan.outputs)
    binds = ", ".join(f"{k}={k}" for k in ns)
    src = (f"def exchange(tt, *, {binds}):\n" + "\n".join("    " + x for x in lines)
           + f"\n    return [{out}]\n\n"
           f"def run(n, h, t0, *, {binds}):\n    tn = t0\n"
           + "".join(f"    {x} = 0.0\n" for x in var.values())
           + "    for k in range(n):\n" + "\n".join("        " + x for x in steps + lines)
           + f"\n    return [{out}]\n")
    code = dict(ns)
    exec(compile(src, "<kernel loop>", "exec"), code)  # noqa: S102
    for k in ks.values():  # the adapter's outputs after the parameters are set
        k.compute_outputs(0.0)
    code["exchange"](0.0)
    for k in ks.values():  # exitInitializationMode
        k.compute_outputs(0.0)
    code["exchange"](0.0)
    t0 = time.process_time()
    final = code["run"](n, step, 0.0)
    cpu = time.process_time() - t0
    return {"cpu": cpu, "fmus": len(system.instances), "steps": n, "final": _hex(final),
            "source": src}


# --- libcosim ---------------------------------------------------------------------------------
def libcosim(system: System, step: float, n: int, topology: str = "presliding",
             pin: bool = False) -> dict[str, Any]:
    """libcosim (libcosimpy) on the topology exported as SSP (the same FMU files and step):
    ``step(100)`` initializes and warms up, then ``step(n)`` is timed. libcosim steps the
    FMUs from a worker thread pool: the CPU time counts every thread; ``pin`` keeps the
    process on one core."""
    if pin:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    from cosim.hosts.libcosim_parity import step_ns
    from cosim.ssp import export_topology

    log_output_level(CosimLogLevel.ERROR)
    ssp = export_topology(topology, tempdirs.private_dir("bench") / f"{topology}.ssp",
                          system.fmu_dir)
    ex = CosimExecution.from_ssp_file(ssp_path=str(ssp), step_size=step_ns(step))
    if not ex.step(100):
        raise RuntimeError("libcosim: the warm-up steps failed")
    t0 = time.process_time()
    ok = ex.step(n)
    cpu = time.process_time() - t0
    if not ok:
        raise RuntimeError("libcosim: a step failed")
    return {"cpu": cpu, "fmus": ex.num_slaves(), "steps": n, "final": [],
            "threads": len(os.listdir("/proc/self/task"))}


VARIANTS: dict[str, Callable[..., dict[str, Any]]] = {
    "master": master, "bare": bare, "adapters": adapters, "kernels": kernels,
    "libcosim": libcosim}


# --- fresh processes, interleaved ------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Case:
    """One measurement in a fresh process: ``script --worker *args`` (its JSON on the last
    line of stdout), under ``root`` on PYTHONPATH (another checkout: a 'before')."""

    label: str
    args: tuple[str, ...]
    script: Path = Path(__file__).resolve()
    root: Path = ROOT


def fresh(case: Case) -> dict[str, Any]:
    """Run ``case`` in a fresh process of its script; its JSON result."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(case.root), env.get("PYTHONPATH"))
                                        if p)
    env["BENCH_ROOT"] = str(case.root)
    env.setdefault("COSIM_FMU_DIR", str(Path(__file__).resolve().parent.parent / "fmus"))
    cmd = [sys.executable, str(case.script), "--worker", *case.args]
    proc = subprocess.run(cmd, cwd=case.root, env=env, capture_output=True, text=True)
    lines = proc.stdout.strip().splitlines()
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"{case.label}: {' '.join(cmd)} failed ({proc.returncode}):\n"
                           f"{proc.stderr[-3000:]}")
    result: dict[str, Any] = json.loads(lines[-1])
    return result


def interleaved(cases: Sequence[Case], reps: int, log: Callable[[str], None] = print
                ) -> dict[str, list[dict[str, Any]]]:
    """Every case ``reps`` times, round after round (A B C A B C ...), each in a fresh
    process, so a change of the machine's load hits every case alike."""
    out: dict[str, list[dict[str, Any]]] = {c.label: [] for c in cases}
    for r in range(reps):
        for c in cases:
            out[c.label].append(fresh(c))
        log(f"  round {r + 1}/{reps} done (load {os.getloadavg()[0]:.2f})")
    return out


def per_fmu_step(runs: Sequence[dict[str, Any]]) -> list[float]:
    """Microseconds of CPU per FMU-step, one per run."""
    return [r["cpu"] / (r["steps"] * r["fmus"]) * 1e6 for r in runs]


def min_median(xs: Sequence[float]) -> tuple[float, float]:
    return min(xs), statistics.median(xs)


def worker_main(argv: Sequence[str]) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("variant", choices=sorted(VARIANTS))
    ap.add_argument("--system", choices=sorted(SYSTEMS), default="presliding")
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--mode", choices=("exact", "delayed"), default="exact")
    ap.add_argument("--record", choices=("all", "one"), default="all")
    ap.add_argument("--calls", choices=("lean", "fmpy"), default="lean")
    ap.add_argument("--copies", type=int, default=1, help="the system side by side")
    ap.add_argument("--pin", action="store_true", help="libcosim on one core")
    ap.add_argument("--non-finite", choices=("error", "warn", "ignore"), default=None,
                    help="the master's non_finite option (default: not passed)")
    a = ap.parse_args(argv)
    factory, step = SYSTEMS[a.system]
    kw: dict[str, Any] = {} if a.variant == "libcosim" else {"mode": a.mode}
    if a.variant == "master":
        kw.update(record=a.record, non_finite=a.non_finite)
    if a.variant == "bare":
        kw["calls"] = a.calls
    if a.variant == "libcosim":
        kw.update(topology=TOPOLOGIES[a.system], pin=a.pin)
    out = VARIANTS[a.variant](side_by_side(factory(), a.copies), step, a.steps, **kw)
    out.pop("source", None)
    print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    if sys.argv[1:2] != ["--worker"]:
        raise SystemExit("usage: python bench/loops.py --worker VARIANT [options] "
                         "(bench_master.py and bench_presliding.py drive it)")
    raise SystemExit(worker_main(sys.argv[2:]))
