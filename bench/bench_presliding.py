"""Benchmark: cost of the co-simulation layers on the presliding loop (4 FMUs, h = 1 ms).

Three ways of computing the same trajectory of ``presliding_loop(S=1e3)`` are timed:

1. ``master``: ``cosim.master.simulate`` in exact mode (what a user runs);
2. ``kernels``: the four kernels in a plain Python loop, no FMI at all, with the master's
   exchange order and the adapter's ``compute_outputs`` / ``advance`` calls;
3. ``bare``: the master's exact sequence of fmi2SetReal / fmi2GetReal / fmi2DoStep calls
   (same value references, same counts) made with the raw ctypes function pointers of the
   FMU shared libraries on preallocated buffers, generated as straight-line code.

Everything runs in this process (as the master's callers do); ``--isolate`` instead runs
every FMU run (master or bare, warm-up included) in a fresh subprocess of this script
(``--worker``), for a cold process each time. Timings are ``time.perf_counter`` around the
stepping loop, inside the process that runs it.

Run from anywhere: ``python bench/bench_presliding.py [--steps N] [--reps R] [--isolate]
[--profile]``.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
os.chdir(ROOT)  # fmus/ and the build are relative to the project root
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from cosim import tempdirs  # noqa: E402
from cosim.plan import ExchangePlan, Get  # noqa: E402
from cosim.topologies.presliding import presliding_loop  # noqa: E402

H = 1e-3
S = 1e3
N_FMUS = 4
# Final values compared between the variants (mass.x is the one the check is about).
OUTPUTS = ("mass.x", "mass.v", "pid.u", "friction.F")


def _hex(values) -> list[str]:
    return [float(v).hex() for v in values]


def system():
    return presliding_loop(S=S)


# --- variant 1: the master ----------------------------------------------------------------


@contextlib.contextmanager
def loop_marks():
    """Time stamps at the end of exit_initialization and the start of teardown.

    ``Execution.exit_initialization`` and ``Execution.terminate_and_free`` are wrapped for
    the duration of the block (at runtime, in this process; no file is changed). Each is
    called once per run, so the stepping loop itself is untouched.
    """
    import cosim.execution as ce

    marks: dict[str, float] = {}
    exit_init, teardown = ce.Execution.exit_initialization, ce.Execution.terminate_and_free

    def timed_exit(self, start_time):
        exit_init(self, start_time)
        marks["start"] = time.perf_counter()

    def timed_teardown(self, t):
        marks["end"] = time.perf_counter()
        teardown(self, t)

    ce.Execution.exit_initialization = timed_exit
    ce.Execution.terminate_and_free = timed_teardown
    try:
        yield marks
    finally:
        ce.Execution.exit_initialization = exit_init
        ce.Execution.terminate_and_free = teardown


def run_master(n: int, profile: bool = False) -> dict:
    """``simulate`` once (exact mode, every output recorded, the defaults)."""
    from cosim.master import simulate

    sysm = system()
    with loop_marks() as marks:
        if profile:
            import cProfile
            import pstats

            prof = cProfile.Profile()
            prof.enable()
        t0 = time.perf_counter()
        res = simulate(sysm, n * H, H, mode="exact")
        t1 = time.perf_counter()
        if profile:
            prof.disable()
            pstats.Stats(prof, stream=sys.stdout).sort_stats("tottime").print_stats(25)
    return {"total": t1 - t0, "loop": marks["end"] - marks["start"],
            "x": _hex(res[o][-1] for o in OUTPUTS), "steps": len(res) - 1}


# --- variant 3: bare ctypes loop ----------------------------------------------------------


def _plan(vs):
    """The exact exchange as a list of ('get'|'set', instance, [variables], [sources])."""
    return [("get", a.instance, list(a.variables), []) if isinstance(a, Get)
            else ("set", a.instance, list(a.variables), list(a.sources))
            for a in ExchangePlan.build(vs, 1e-3).ordered]


_EXTRACTED: dict[str, str] = {}
_TMP: list[str] = []


def extracted(path: Path) -> str:
    """Extract an FMU once per process and keep it; its library is never unloaded either
    (as cosim.execution does: a pythonfmu binary is not reloaded after an unload)."""
    from fmpy import extract

    key = str(path.resolve())
    if key not in _EXTRACTED:
        if not _TMP:
            _TMP.append(str(tempdirs.private_dir("bench")))  # removed at exit
        _EXTRACTED[key] = extract(key, unzipdir=str(Path(_TMP[0]) / path.stem))
    return _EXTRACTED[key]


def run_bare(n: int) -> dict:
    """Instantiate with fmpy, then drive the raw fmi2* function pointers from generated code."""
    from fmpy import fmi2 as f2
    from fmpy.fmi2 import FMU2Slave

    t_total = time.perf_counter()
    sysm = system()
    vs = sysm.validate()
    stop = n * H
    fmus: dict[str, FMU2Slave] = {}
    ns: dict[str, object] = {}  # objects the generated code binds as default arguments
    names = {inst.name: f"i{j}" for j, inst in enumerate(sysm.instances)}
    try:
        for inst in sysm.instances:
            md = vs.descriptions[inst.name]
            unzip = extracted(inst.fmu_path(sysm.fmu_dir))
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                            modelIdentifier=md.coSimulation.modelIdentifier,
                            instanceName=inst.name)
            fmu.instantiate(loggingOn=False)
            fmus[inst.name] = fmu
            p = names[inst.name]
            ns[f"{p}_c"] = ctypes.c_void_p(fmu.component)
            ns[f"{p}_set"] = fmu._functions["fmi2SetReal"]
            ns[f"{p}_get"] = fmu._functions["fmi2GetReal"]
            ns[f"{p}_step"] = fmu._functions["fmi2DoStep"]
        # Exchange code: one buffer per fmi2GetReal; an fmi2SetReal whose values are a
        # consecutive run of one get buffer uses a view of it, otherwise its own buffer and
        # element copies.
        where: dict[tuple[str, str], tuple[str, int]] = {}
        lines: list[str] = []
        for a, (kind, inst, vars_, sources) in enumerate(_plan(vs)):
            p = names[inst]
            nv = len(vars_)
            vr = (f2.fmi2ValueReference * nv)(
                *[vs.variables[inst][v].valueReference for v in vars_])
            ns[f"vr{a}"] = vr
            if kind == "get":
                ns[f"b{a}"] = (ctypes.c_double * nv)()
                for j, v in enumerate(vars_):
                    where[(inst, v)] = (f"b{a}", j)
                lines.append(f"bad |= {p}_get({p}_c, vr{a}, {nv}, b{a})")
                continue
            locs = [where[s] for s in sources]
            buf0, j0 = locs[0]
            if all(b == buf0 and j == j0 + i for i, (b, j) in enumerate(locs)):
                src = ns[buf0]
                ns[f"b{a}"] = src if (j0 == 0 and nv == len(src)) else \
                    (ctypes.c_double * nv).from_buffer(src, j0 * ctypes.sizeof(ctypes.c_double))
            else:
                ns[f"b{a}"] = (ctypes.c_double * nv)()
                lines += [f"b{a}[{i}] = {b}[{j}]" for i, (b, j) in enumerate(locs)]
            lines.append(f"bad |= {p}_set({p}_c, vr{a}, {nv}, b{a})")
        steps = [f"bad |= {names[i.name]}_step({names[i.name]}_c, t, h, 1)"
                 for i in sysm.instances]
        binds = ", ".join(f"{k}={k}" for k in ns)
        body = "\n".join("        " + s for s in steps + lines)
        src = (f"def exchange(*, {binds}):\n    bad = 0\n"
               + "\n".join("    " + s for s in lines) + "\n    return bad\n\n"
               f"def run(n, h, t0, *, {binds}):\n    bad = 0\n    for k in range(n):\n"
               f"        t = t0 + k * h\n{body}\n    return bad\n")
        code: dict[str, object] = dict(ns)
        exec(compile(src, "<bare ctypes loop>", "exec"), code)  # noqa: S102

        # Initialization as the master does it.
        for inst in sysm.instances:
            fmu = fmus[inst.name]
            fmu.setupExperiment(tolerance=None, startTime=0.0, stopTime=stop)
            fmu.enterInitializationMode()
            for name, value in inst.parameters.items():
                fmu.setReal([vs.variables[inst.name][name].valueReference], [float(value)])
        bad = code["exchange"]()
        for fmu in fmus.values():
            fmu.exitInitializationMode()
        bad |= code["exchange"]()
        if bad:
            raise RuntimeError(f"an FMI call failed during initialization (status bits {bad})")
        run = code["run"]
        t0 = time.perf_counter()
        bad = run(n, H, 0.0)
        t1 = time.perf_counter()
        if bad > 1:
            raise RuntimeError(f"an FMI call returned above fmi2Warning (status bits {bad})")
        x = [code[buf][j] for buf, j in (where[tuple(o.split("."))] for o in OUTPUTS)]
        for fmu in fmus.values():
            fmu.terminate()
    finally:
        for fmu in fmus.values():  # free the instances, keep the libraries loaded
            if fmu.component is not None:
                fmu.fmi2FreeInstance(fmu.component)
    return {"total": time.perf_counter() - t_total, "loop": t1 - t0, "x": _hex(x),
            "steps": n, "source": src}


# --- variant 2: plain kernel loop ---------------------------------------------------------


def make_kernels():
    """The four kernels with the topology's parameters (checked against the catalog)."""
    from components.catalog import kernel_of, spec
    from components.controllers.pid import PID
    from components.friction.presliding import PreslidingFriction
    from components.plants.rigid_body import RigidBody
    from components.sources.step import Step

    classes = {"reference": Step, "pid": PID, "mass": RigidBody,
               "friction": PreslidingFriction}
    kernels = {}
    for inst in system().instances:
        cls = classes[inst.name]
        assert kernel_of(spec(inst.fmu)) is cls, (inst.name, inst.fmu, cls)
        kernels[inst.name] = cls(**inst.parameters)
    return kernels


def kernel_loop_source(vs) -> tuple[str, list[str]]:
    """Straight-line kernel code in the exact exchange order.

    As the adapter does: each set (one fmi2SetReal) writes the inputs, then
    ``compute_outputs(time)``; each doStep is ``advance(t, h)`` then ``compute_outputs(t + h)``.
    A get reads ``kernel.y`` into a local (the master's value buffer).
    """
    insts = [i.name for i in vs.system.instances]
    p = {name: f"k{j}" for j, name in enumerate(insts)}
    var = {}
    lines = []
    for kind, inst, vars_, sources in _plan(vs):
        if kind == "get":
            for v in vars_:
                var[(inst, v)] = f"v_{p[inst]}_{v}"
                lines.append(f"{var[(inst, v)]} = {p[inst]}_y[{v!r}]")
        else:
            for v, s in zip(vars_, sources):
                lines.append(f"{p[inst]}_u[{v!r}] = {var[s]}")
            lines.append(f"{p[inst]}_co(tt)")
    steps = []
    for name in insts:
        steps += [f"{p[name]}_adv(t, h)", f"{p[name]}_co(t + h)"]
    binds = ", ".join(f"{p[n]}_{a}={p[n]}_{a}" for n in insts for a in ("u", "y", "co", "adv"))
    out = ", ".join(var[tuple(o.split("."))] for o in OUTPUTS)
    src = (f"def exchange(tt, *, {binds}):\n"
           + "\n".join("    " + s for s in lines) + f"\n    return {out}\n\n"
           f"def run(n, h, t0, *, {binds}):\n    {out} = exchange(t0)\n"
           f"    for k in range(n):\n        t = t0 + k * h\n"
           + "\n".join("        " + s for s in steps) + "\n        tt = t + h\n"
           + "\n".join("        " + s for s in lines) + f"\n    return {out}\n")
    return src, [p[n] for n in insts]


def run_kernels(n: int) -> dict:
    vs = system().validate()
    src, prefixes = kernel_loop_source(vs)
    kernels = make_kernels()
    code: dict[str, object] = {}
    for pre, k in zip(prefixes, kernels.values()):
        code.update({f"{pre}_u": k.u, f"{pre}_y": k.y, f"{pre}_co": k.compute_outputs,
                     f"{pre}_adv": k.advance})
    exec(compile(src, "<kernel loop>", "exec"), code)  # noqa: S102
    t_total = time.perf_counter()
    for k in kernels.values():  # the adapter's outputs after the parameters are set
        k.compute_outputs(0.0)
    code["exchange"](0.0)
    for k in kernels.values():  # exitInitializationMode
        k.compute_outputs(0.0)
    code["exchange"](0.0)
    t0 = time.perf_counter()
    x = code["run"](n, H, 0.0)
    t1 = time.perf_counter()
    return {"total": t1 - t_total, "loop": t1 - t0, "x": _hex(x), "steps": n,
            "source": src}


# --- extra: the adapters' Python methods, no C layer ---------------------------------------


def run_slaves(n: int) -> dict:
    """The pythonfmu slaves (``KernelSlave`` adapters) called from Python, no FMI C layer.

    The same calls pythonfmu's C++ wrapper makes (``set_real(vrs, values)`` with fresh lists,
    ``get_real(vrs)``, ``do_step(t, h)``), in the exact exchange order: the difference to
    ``bare`` is ctypes, the GIL round trip and pythonfmu's C++ marshalling.
    """
    from components.catalog import adapter_class, spec

    sysm = system()
    vs = sysm.validate()
    p = {inst.name: f"s{j}" for j, inst in enumerate(sysm.instances)}
    code: dict[str, object] = {}
    slaves = {}
    for inst in sysm.instances:
        slave = adapter_class(spec(inst.fmu))(instance_name=inst.name, resources=None)
        slaves[inst.name] = slave
        code.update({f"{p[inst.name]}_set": slave.set_real, f"{p[inst.name]}_get": slave.get_real,
                     f"{p[inst.name]}_step": slave.do_step})
    var: dict[tuple[str, str], str] = {}
    lines = []
    for kind, inst, vars_, sources in _plan(vs):
        vrs = [vs.variables[inst][v].valueReference for v in vars_]
        if kind == "get":
            lines.append(f"r = {p[inst]}_get({vrs})")
            for j, v in enumerate(vars_):
                var[(inst, v)] = f"v_{p[inst]}_{v}"
                lines.append(f"{var[(inst, v)]} = r[{j}]")
        else:
            vals = ", ".join(var[s_] for s_ in sources)
            lines.append(f"{p[inst]}_set({vrs}, [{vals}])")
    steps = [f"ok &= {p[i.name]}_step(t, h)" for i in sysm.instances]
    binds = ", ".join(f"{p[i.name]}_{a}={p[i.name]}_{a}" for i in sysm.instances
                      for a in ("set", "get", "step"))
    out = ", ".join(var[tuple(o.split("."))] for o in OUTPUTS)
    src = (f"def exchange(*, {binds}):\n"
           + "\n".join("    " + s for s in lines) + f"\n    return {out}\n\n"
           f"def run(n, h, t0, *, {binds}):\n    ok = True\n    {out} = exchange()\n"
           f"    for k in range(n):\n        t = t0 + k * h\n"
           + "\n".join("        " + s for s in steps + lines) + f"\n    return ok, ({out})\n")
    exec(compile(src, "<slave loop>", "exec"), code)  # noqa: S102
    t_total = time.perf_counter()
    for inst in sysm.instances:
        slave = slaves[inst.name]
        slave.setup_experiment(0.0, n * H, None)
        slave.enter_initialization_mode()
        for name, value in inst.parameters.items():
            slave.set_real([vs.variables[inst.name][name].valueReference], [float(value)])
    code["exchange"]()
    for slave in slaves.values():
        slave.exit_initialization_mode()
    code["exchange"]()
    t0 = time.perf_counter()
    ok, x = code["run"](n, H, 0.0)
    t1 = time.perf_counter()
    errors = [s._error for s in slaves.values() if s._error]
    if not ok or errors:
        raise RuntimeError(f"a slave refused a step: {errors}")
    return {"total": t1 - t_total, "loop": t1 - t0, "x": _hex(x), "steps": n,
            "source": src}


# --- driver -------------------------------------------------------------------------------


def worker(kind: str, n: int) -> dict:
    """One FMU run in a fresh process of this script (``--isolate``)."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", kind, "--steps", str(n)]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"worker {kind} failed ({proc.returncode}):\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def best_of(fn, reps: int) -> dict:
    fn()  # warm-up, discarded
    runs = [fn() for _ in range(reps)]
    best = min(runs, key=lambda r: r["loop"])
    best["total"] = min(r["total"] for r in runs)
    best["all_loops"] = [r["loop"] for r in runs]
    xs = {tuple(r["x"]) for r in runs}
    if len(xs) != 1:
        raise RuntimeError(f"repetitions disagree on mass.x: {xs}")
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=20000, help="communication steps (h = 1 ms)")
    ap.add_argument("--reps", type=int, default=3, help="timed repetitions (best is kept)")
    ap.add_argument("--profile", action="store_true",
                    help="also run the master once under cProfile and print the top entries")
    ap.add_argument("--isolate", action="store_true",
                    help="run every FMU run (master, bare) in a fresh subprocess")
    ap.add_argument("--show-code", action="store_true", help="print the generated loops")
    ap.add_argument("--worker", choices=("master", "bare"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    n = args.steps

    if args.worker:
        out = run_master(n) if args.worker == "master" else run_bare(n)
        print(json.dumps(out))
        return 0

    from cosim.build import build_all

    t = time.perf_counter()
    built = build_all()
    rebuilt = [b.model_name for b in built if b.built]
    print(f"build_all: {time.perf_counter() - t:.2f} s, rebuilt: {rebuilt or 'none'}")
    print(f"presliding_loop(S={S:g}): {N_FMUS} FMUs, {n} steps of h = {H * 1e3:g} ms, "
          f"best of {args.reps} after 1 warm-up, python {sys.version.split()[0]}, "
          f"{'one subprocess per FMU run' if args.isolate else 'in one process'}")

    def fmu_run(kind):
        if args.isolate:
            return lambda: worker(kind, n)
        return (lambda: run_master(n)) if kind == "master" else (lambda: run_bare(n))

    master = best_of(fmu_run("master"), args.reps)
    kernels = best_of(lambda: run_kernels(n), args.reps)
    bare = best_of(fmu_run("bare"), args.reps)
    slaves = best_of(lambda: run_slaves(n), args.reps)
    if master["steps"] != n:
        raise RuntimeError(f"master ran {master['steps']} steps, expected {n}")
    if args.show_code:
        print(bare["source"])
        print(kernels["source"])
        print(slaves["source"])

    per = n * N_FMUS
    rows = [
        ("master simulate, loop", master["loop"]),
        ("master simulate, total", master["total"]),
        ("bare ctypes FMI loop", bare["loop"]),
        ("plain kernel loop", kernels["loop"]),
        ("(extra) adapters, no C", slaves["loop"]),
    ]
    print()
    print(f"{'variant':<26}{'wall [s]':>10}{'us/FMU-step':>13}{'x bare':>9}{'x kernel':>10}")
    print("-" * 68)
    for name, sec in rows:
        print(f"{name:<26}{sec:>10.3f}{sec / per * 1e6:>13.2f}{sec / bare['loop']:>9.2f}"
              f"{sec / kernels['loop']:>10.2f}")
    print("-" * 68)
    ov = (master["loop"] - bare["loop"]) / bare["loop"]
    ov_total = (master["total"] - bare["loop"]) / bare["loop"]
    print(f"master overhead (master - bare) / bare: {ov * 100:+.1f} % (loop), "
          f"{ov_total * 100:+.1f} % (total incl. setup {master['total'] - master['loop']:.3f} s)")
    us = 1e6 / n
    print(f"per communication step: kernels {kernels['loop'] * us:.1f} us, + adapters "
          f"{(slaves['loop'] - kernels['loop']) * us:.1f} us, + C/ctypes layer "
          f"{(bare['loop'] - slaves['loop']) * us:.1f} us, + master "
          f"{(master['loop'] - bare['loop']) * us:.1f} us = {master['loop'] * us:.1f} us")
    for name, r in (("master", master), ("bare", bare), ("kernels", kernels),
                    ("adapters", slaves)):
        print(f"  {name:<8} loop times: " + ", ".join(f"{s:.3f}" for s in r["all_loops"]))

    variants = (("master", master), ("kernels", kernels), ("bare", bare), ("adapters", slaves))
    final = {name: [float.fromhex(v) for v in r["x"]] for name, r in variants}
    print()
    print(f"final values at t = {n * H:g} s:")
    for j, o in enumerate(OUTPUTS):
        print(f"  {o:<11}" + ", ".join(f"{k} = {v[j]!r}" for k, v in final.items()))
    x = {k: v[0] for k, v in final.items()}
    bitwise = all(r["x"][0] == master["x"][0] for _, r in variants)
    close = all(abs(v - x["master"]) <= 1e-12 for v in x.values())
    print(f"same final mass.x: bitwise {'yes' if bitwise else 'NO'}, "
          f"within 1e-12 {'yes' if close else 'NO'}")
    all_bitwise = all(r["x"] == master["x"] for _, r in variants)
    print(f"same final {', '.join(OUTPUTS)}: bitwise {'yes' if all_bitwise else 'NO'}")

    if args.profile:
        print("\ncProfile of one master run (sorted by tottime; inflates Python call costs):")
        run_master(n, profile=True)
    return 0 if close else 1


if __name__ == "__main__":
    sys.exit(main())
