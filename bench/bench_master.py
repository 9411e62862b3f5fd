"""Benchmark of the master against its targets, in one run on one machine.

Each figure is printed beside its target as ``figure | measured | target | met?`` and the
table (with the detail sections) is written as markdown to ``results/bench_master.md``.

1. Overhead: ``cosim.master.simulate`` (exact mode, every output recorded) on
   ``presliding_loop(S=1e3)`` at h = 1 ms against the bare loop of the same fmi2* calls
   through raw ctypes on preallocated buffers. ``run_master``, ``run_bare``, ``run_kernels``,
   ``run_slaves`` and ``best_of`` come from ``bench/bench_presliding.py`` (imported, not
   copied). Target: master / bare <= 1.5 per FMU-step.
2. Speed against libcosim: the topology is exported as an SSP package (``cosim.ssp``) and
   run from it, each run in a fresh subprocess of this script: libcosim
   (``CosimExecution.from_ssp_file``, the first ``step(1)`` initializes, then ``step(N)`` is
   timed) and this master in ``mode="delayed"`` (libcosim's algorithm) and ``"exact"``
   (its stepping loop is timed, one output recorded with decimation N). The floor both
   share is the FMUs' own work per FMU-step: the plain kernel loop, the pythonfmu adapters
   called from Python, and the bare ctypes loop of item 1. The ratio libcosim / master
   cannot exceed libcosim / floor. Target: libcosim / master >= 3. libcosim steps the FMUs
   from a worker thread pool; it is also run pinned to one core (``sched_setaffinity``).
3. Memory: in a fresh subprocess, one run of 10 x ``--steps`` steps (one output recorded,
   decimation = steps) with ``tracemalloc`` snapshots after recording points 0 (just before
   the loop), ``--steps`` and the last (a ``Recorder`` subclass takes them), and after the
   run. Traces are filtered by their innermost frame to files under ``cosim/``. Before each
   snapshot ``gc.collect()`` and ``sys._clear_type_cache()`` run: CPython's type attribute
   cache keeps the method-name strings pythonfmu's C++ wrapper creates on every call
   (bounded, not master memory). What the FMU's C wrapper allocates during an FMI call is
   attributed to the master line making the ctypes call (``Slave.fmi2SetReal`` /
   ``fmi2GetReal`` / ``fmi2DoStep``), so those lines are reported apart ("inside FMI
   calls": FMU state such as the presliding reversal stack). Target: what the master's own
   lines hold does not grow with the steps (last - ``--steps`` point = 0 B; the loop's own
   locals, about 160 B, appear between point 0 and the first snapshot in the loop).
4. Scaling: N presliding loops side by side in one System (instance names prefixed), run
   in this process with ``simulate``'s defaults; us per FMU-step for every (N, steps) cell
   (linear growth in FMUs x steps is a flat table), beside the repeat noise of one cell.
5. ``cosim reproduce [--quick]`` as a subprocess (``python -m cosim.cli``, this checkout on
   PYTHONPATH) in a temporary directory holding a copy of ``fmus/`` (the command writes
   ``results/`` under its working directory and has no output option); the ``time: NAME S s``
   lines and the total are parsed. Targets: quick < 60 s, full < 15 min.

Timings are best of ``--reps`` (``time.perf_counter`` around the stepping loop only), one at
a time (never in parallel). A short cProfile of one master run closes the report.

    python bench/bench_master.py [--steps N] [--reps R] [--reproduce quick|full|none]
        [--skip-libcosim] [--out results/bench_master.md]
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import gc
import inspect
import io
import json
import linecache
import os
import platform
import pstats
import re
import shutil
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
for _p in (str(ROOT), str(BENCH)):
    if _p not in sys.path:
        sys.path.insert(0, _p)

import bench_presliding as bp  # noqa: E402  (also changes to the project root)

from cosim.master import simulate  # noqa: E402
from cosim.system import Connection, System  # noqa: E402
from cosim.topologies.presliding import presliding_loop  # noqa: E402

H = bp.H
S = bp.S
LIBCOSIM_TOPOLOGIES = ("presliding", "hdd_fig6_comp_observer")
SCALING_COPIES = (1, 2, 4, 8)
SCALING_STEPS = (1_000, 10_000, 100_000)
MEM_FACTOR = 10  # the traced run has MEM_FACTOR x --steps steps
MEM_NOISE = 256  # bytes: tolerance on the master's own memory growth


@dataclasses.dataclass
class Row:
    """One line of the result table; ``met`` is None for a figure without a target."""

    figure: str
    measured: str
    target: str = "-"
    met: bool | None = None


def us(seconds: float, fmu_steps: int) -> float:
    """Microseconds per FMU-step."""
    return seconds / fmu_steps * 1e6


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


# --- 1. master against the bare ctypes loop ------------------------------------------------


def overhead(n: int, reps: int) -> tuple[list[Row], dict]:
    """Item 1 and the floor of item 2 (kernels, adapters, bare ctypes) on presliding."""
    log(f"[1] master vs bare ctypes loop: {n} steps, best of {reps}")
    runs = {
        "master": bp.best_of(lambda: bp.run_master(n), reps),
        "bare": bp.best_of(lambda: bp.run_bare(n), reps),
        "kernels": bp.best_of(lambda: bp.run_kernels(n), reps),
        "adapters": bp.best_of(lambda: bp.run_slaves(n), reps),
    }
    if runs["master"]["steps"] != n:
        raise RuntimeError(f"master ran {runs['master']['steps']} steps, expected {n}")
    per = {k: us(r["loop"], n * bp.N_FMUS) for k, r in runs.items()}
    ratio = per["master"] / per["bare"]
    same = runs["master"]["x"] == runs["bare"]["x"]
    rows = [
        Row("master exact, presliding, in-process, per FMU-step", f"{per['master']:.2f} us"),
        Row("bare ctypes FMI loop, per FMU-step", f"{per['bare']:.2f} us"),
        Row("master / bare (loop)", f"{ratio:.2f}", "<= 1.5", ratio <= 1.5),
        Row("master and bare: same final values bitwise",
            "yes" if same else "no (master steps t_next - t, bare h)"),
    ]
    return rows, {"per": per}


# --- 2. libcosim against this master, each run in a fresh process --------------------------


def worker_libcosim(ssp: str, step: float, n: int, pin: bool) -> dict:
    """Time ``n`` libcosim steps after the initializing first one (in this fresh process)."""
    if pin:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    from cosim.libcosim_parity import step_ns

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(ssp_path=ssp, step_size=step_ns(step))
    if not ex.step(1):
        raise RuntimeError("libcosim: the initializing step failed")
    t0 = time.perf_counter()
    ok = ex.step(n)
    t1 = time.perf_counter()
    if not ok:
        raise RuntimeError("libcosim: a step failed")
    return {"loop": t1 - t0, "fmus": ex.num_slaves(), "steps": n,
            "threads": len(os.listdir("/proc/self/task"))}


def worker_master(ssp: str, mode: str, n: int) -> dict:
    """Time this master's stepping loop over ``n`` steps of the SSP (in this fresh process)."""
    from cosim.ssp import read_ssp

    with tempfile.TemporaryDirectory(prefix="fcs_bench_ssp_") as tmp:
        system, exp = read_ssp(ssp, extract_to=tmp)
        vs = system.validate()
        first = next(f"{i.name}.{v.name}" for i in system.instances for v in vs.outputs(i.name))
        with bp.loop_marks() as marks:
            res = simulate(system, n * exp.step, exp.step, mode=mode, record=[first],
                           decimation=n)
    if len(res) != 2:
        raise RuntimeError(f"master recorded {len(res)} rows, expected 2")
    return {"loop": marks["end"] - marks["start"], "fmus": len(system.instances), "steps": n}


def in_fresh_process(*args: str) -> dict:
    """Run this script's ``--worker`` with ``args``; its last stdout line is the JSON result."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", *args]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    lines = proc.stdout.strip().splitlines()
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"worker {args} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return json.loads(lines[-1])


def libcosim_vs_master(n: int, reps: int, floor: dict) -> tuple[list[Row], list[str]]:
    """Item 2: per topology, best of ``reps`` fresh processes for each runner."""
    from cosim.ssp import export_topology
    from cosim.topologies import topology

    rows: list[Row] = []
    detail = ["| topology | FMUs | h [s] | steps | runner | best loop [s] | us/FMU-step | "
              "all loops [s] |", "|---|---|---|---|---|---|---|---|"]
    runners = (("libcosim", ("libcosim", "0")), ("master delayed", ("delayed",)),
               ("master exact", ("exact",)), ("libcosim, 1 core", ("libcosim", "1")))
    with tempfile.TemporaryDirectory(prefix="fcs_bench_lc_") as tmp:
        for name in LIBCOSIM_TOPOLOGIES:
            top = topology(name)
            ssp = str(export_topology(name, Path(tmp) / f"{name}.ssp", ROOT / "fmus"))
            log(f"[2] libcosim vs master: {name}, {n} steps of {top.step:g} s, "
                f"best of {reps} fresh processes each")
            loops: dict[str, list[float]] = {k: [] for k, _ in runners}
            info: dict[str, dict] = {}
            for _ in range(reps):  # interleaved, so a drift of the machine hits all alike
                for label, spec in runners:
                    kind, *rest = spec
                    args = (kind, "--ssp", ssp, "--step", repr(top.step), "--steps", str(n))
                    if kind == "libcosim":
                        args += ("--pin", rest[0])
                    r = in_fresh_process(*args)
                    loops[label].append(r["loop"])
                    info[label] = r
            per = {}
            for label, _ in runners:
                best = min(loops[label])
                fmus = info[label]["fmus"]
                per[label] = us(best, n * fmus)
                extra = f" ({info[label]['threads']} threads)" if "threads" in info[label] else ""
                detail.append(f"| {name} | {fmus} | {top.step:g} | {n} | {label}{extra} | "
                              f"{best:.3f} | {per[label]:.2f} | "
                              + ", ".join(f"{x:.3f}" for x in loops[label]) + " |")
            for label in ("libcosim", "master delayed", "master exact", "libcosim, 1 core"):
                rows.append(Row(f"{label}, {name}, fresh process, per FMU-step",
                                f"{per[label]:.2f} us"))
            for mode in ("delayed", "exact"):
                r = per["libcosim"] / per[f"master {mode}"]
                rows.append(Row(f"libcosim / master {mode}, {name}", f"{r:.2f}", ">= 3",
                                r >= 3))
            if name == "presliding":
                bound = per["libcosim"] / floor["bare"]
                rows.append(Row("bound: libcosim / bare ctypes floor, presliding",
                                f"{bound:.2f}"))
    return rows, detail


def floor_rows(floor: dict) -> list[Row]:
    """The FMUs' own work per FMU-step, which libcosim and this master both pay."""
    return [
        Row("floor: plain kernel loop, per FMU-step", f"{floor['kernels']:.2f} us"),
        Row("floor: pythonfmu adapters from Python, per FMU-step", f"{floor['adapters']:.2f} us"),
        Row("floor: bare ctypes doStep/get/set, per FMU-step", f"{floor['bare']:.2f} us"),
    ]


# --- 3. tracemalloc -----------------------------------------------------------------------


def fmi_call_lines() -> set[tuple[str, int]]:
    """(file, line) of the master's hot-path ctypes call methods (``Slave.fmi2*``)."""
    from cosim.execution import Slave

    lines = set()
    for name in ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep"):
        fn = getattr(Slave, name, None)
        if fn is None:
            continue
        src, start = inspect.getsourcelines(fn)
        path = inspect.getsourcefile(fn)
        lines |= {(path, start + i) for i in range(len(src))}
    return lines


def master_traces(snapshot: tracemalloc.Snapshot) -> dict[tuple[str, int], tuple[int, int]]:
    """(file, line) -> (bytes, blocks) of the traces whose innermost frame is under cosim/."""
    flt = [tracemalloc.Filter(True, str(ROOT / "cosim" / "*"))]
    return {(s.traceback[0].filename, s.traceback[0].lineno): (s.size, s.count)
            for s in snapshot.filter_traces(flt).statistics("lineno")}


def take_snapshot() -> dict[tuple[str, int], tuple[int, int]]:
    """The master's traces now, after a full collection and with the type cache cleared."""
    gc.collect()
    sys._clear_type_cache()
    return master_traces(tracemalloc.take_snapshot())


def traced_run(n: int) -> dict[int, dict]:
    """One simulate of ``MEM_FACTOR * n`` steps; snapshots at steps 0, n and the last.

    ``cosim.master.Recorder`` is replaced (for this run, in this process) by a subclass
    whose ``record(k, ...)`` takes a snapshot after recording point k = 0, n, 10 n.
    """
    import cosim.master as cm

    marks = {0, n, MEM_FACTOR * n}
    snaps: dict[int, dict] = {}
    base = cm.Recorder

    class SnapshotRecorder(base):
        def record(self, k, t, values):
            base.record(self, k, t, values)
            if k in marks:
                snaps[k] = take_snapshot()

    cm.Recorder = SnapshotRecorder
    try:
        simulate(presliding_loop(S=S), MEM_FACTOR * n * H, H, record=["mass.x"], decimation=n)
    finally:
        cm.Recorder = base
    return snaps


def worker_memory(n: int) -> dict:
    """Item 3 in this fresh process: a warm-up run, then one traced run of 10 n steps."""
    simulate(presliding_loop(S=S), 1000 * H, H, record=["mass.x"], decimation=1000)
    fmi = fmi_call_lines()
    tracemalloc.start(1)
    t0 = time.perf_counter()
    snaps = traced_run(n)
    seconds = time.perf_counter() - t0
    snaps[-1] = take_snapshot()  # after the run
    tracemalloc.stop()

    def totals(s: dict) -> dict[str, int]:
        return {"own": sum(b for key, (b, _) in s.items() if key not in fmi),
                "fmi": sum(b for key, (b, _) in s.items() if key in fmi)}

    def diff(a: dict, b: dict) -> list[list]:
        rows = []
        for key in set(a) | set(b):
            (sb, cb), (sa, ca) = b.get(key, (0, 0)), a.get(key, (0, 0))
            if sb != sa or cb != ca:
                text = linecache.getline(key[0], key[1]).strip()
                rows.append([f"{Path(key[0]).relative_to(ROOT)}:{key[1]}", sb - sa, cb - ca,
                             key in fmi, text])
        return sorted(rows, key=lambda r: -abs(r[1]))[:10]

    long_ = MEM_FACTOR * n
    return {"steps": [0, n, long_], "seconds": seconds,
            "held": {str(k): totals(snaps[k]) for k in (0, n, long_, -1)},
            "diff_short": diff(snaps[0], snaps[n]), "diff_long": diff(snaps[n], snaps[long_]),
            "fmi_lines": sorted(f"{Path(f).name}:{k}" for f, k in fmi)}


def memory(n: int) -> tuple[list[Row], list[str]]:
    """Item 3: run ``worker_memory`` in a fresh process and turn it into rows."""
    long_ = MEM_FACTOR * n
    log(f"[3] tracemalloc: one run of {long_} steps in a fresh process, snapshots at steps "
        f"0, {n}, {long_} (tracing slows the FMUs' Python several times)")
    r = in_fresh_process("memory", "--steps", str(n))
    held = {int(k): v for k, v in r["held"].items()}
    grow_short = held[n]["own"] - held[0]["own"]
    grow_long = held[long_]["own"] - held[n]["own"]
    rows = [
        Row(f"master-code memory held, step {long_} - step {n}", f"{grow_long:+d} B",
            f"0 B (|d| <= {MEM_NOISE} B)", abs(grow_long) <= MEM_NOISE),
        Row(f"master-code memory held, step {n} - step 0", f"{grow_short:+d} B",
            f"0 B (|d| <= {MEM_NOISE} B)", abs(grow_short) <= MEM_NOISE),
        Row(f"(FMU-side) held via FMI-call lines, step {long_} - step {n}",
            f"{held[long_]['fmi'] - held[n]['fmi']:+d} B"),
    ]
    detail = [f"One `simulate` of {long_} steps (traced: {r['seconds']:.1f} s), one output "
              f"recorded with decimation {n}.", "",
              "| snapshot | master's own lines [B] | inside FMI calls [B] |", "|---|---|---|"]
    for k, name in ((0, "step 0 (loop start)"), (n, f"step {n}"), (long_, f"step {long_}"),
                    (-1, "after the run")):
        detail.append(f"| {name} | {held[k]['own']} | {held[k]['fmi']} |")
    for title, key in ((f"step {n} vs step 0", "diff_short"),
                       (f"step {long_} vs step {n}", "diff_long")):
        detail += ["", f"Lines whose traces differ, {title} (tracemalloc, by lineno):", "",
                   "| line | bytes | blocks | inside an FMI call | source |",
                   "|---|---|---|---|---|"]
        detail += [f"| {ln} | {b:+d} | {c:+d} | {'yes' if f else 'no'} | "
                   f"`{t.replace('|', chr(92) + '|')}` |"
                   for ln, b, c, f, t in r[key]] or ["| (none) | | | | |"]
    detail += ["", "FMI-call lines (what is allocated there is made by the FMU's C wrapper "
               "during the call): " + ", ".join(r["fmi_lines"])]
    return rows, detail


# --- 4. scaling ---------------------------------------------------------------------------


def side_by_side(copies: int) -> System:
    """``copies`` presliding loops in one System, instance names prefixed ``c<j>_``."""
    base = presliding_loop(S=S)
    instances, connections = [], []
    for j in range(copies):
        p = f"c{j}_"
        instances += [dataclasses.replace(i, name=p + i.name) for i in base.instances]
        connections += [Connection(p + c.source, p + c.target) for c in base.connections]
    return System(tuple(instances), tuple(connections), base.fmu_dir)


def loop_time(system: System, n: int) -> float:
    """The stepping-loop time of one ``simulate`` with its defaults."""
    with bp.loop_marks() as marks:
        simulate(system, n * H, H)
    return marks["end"] - marks["start"]


def scaling(reps: int) -> tuple[list[Row], list[str]]:
    """Item 4: us per FMU-step for N side-by-side loops and several step counts."""
    log(f"[4] scaling: copies {SCALING_COPIES} x steps {SCALING_STEPS}, best of {reps}")
    systems = {copies: side_by_side(copies) for copies in SCALING_COPIES}
    for system in systems.values():
        loop_time(system, SCALING_STEPS[0])  # warm-up
    runs: dict[tuple[int, int], list[float]] = {}
    for _ in range(reps):  # interleaved, so a transient slowdown hits different cells
        for copies, system in systems.items():
            for n in SCALING_STEPS:
                runs.setdefault((copies, n), []).append(loop_time(system, n))
    fmus = {c: len(system.instances) for c, system in systems.items()}
    grid = {(c, n): us(min(r), n * fmus[c]) for (c, n), r in runs.items()}
    head = "| loops | FMUs | " + " | ".join(f"{n:g} steps" for n in SCALING_STEPS) + " |"
    detail = ["us per FMU-step (best stepping-loop wall time in parentheses), best of R:", "",
              head, "|---|---|" + "---|" * len(SCALING_STEPS)]
    for c in SCALING_COPIES:
        detail.append(f"| {c} | {fmus[c]} | " + " | ".join(
            f"{grid[(c, n)]:.2f} ({min(runs[(c, n)]):.3f} s)" for n in SCALING_STEPS) + " |")
    spread = max(grid.values()) / min(grid.values())
    repeat = sorted(max(r) / min(r) for r in runs.values())
    # linear growth in FMUs x steps means a constant us per FMU-step; reported beside the
    # machine's own repeat noise, which on a shared VM is of the same size (no verdict)
    rows = [Row(f"scaling: max / min us per FMU-step over {len(grid)} cells", f"{spread:.2f}"),
            Row("scaling: machine noise, max / min of one cell's repeats (median, worst)",
                f"{repeat[len(repeat) // 2]:.2f}, {repeat[-1]:.2f}")]
    return rows, detail


# --- 5. cosim reproduce -------------------------------------------------------------------


def reproduce(kind: str) -> tuple[list[Row], list[str]]:
    """Item 5: ``cosim reproduce [--quick]`` in a temporary directory; parse its times."""
    quick = kind == "quick"
    log(f"[5] cosim reproduce {'--quick' if quick else '(full)'} in a temporary directory")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    cmd = [sys.executable, "-m", "cosim.cli", "reproduce"] + (["--quick"] if quick else [])
    with tempfile.TemporaryDirectory(prefix="fcs_bench_reproduce_") as tmp:
        shutil.copytree(ROOT / "fmus", Path(tmp) / "fmus")
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n"
                           f"{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}")
    times = re.findall(r"^time: (.+) ([0-9.]+) s$", proc.stdout, re.M)
    done = re.search(r"^reproduce: done in ([0-9.]+) s", proc.stdout, re.M)
    label = "reproduce --quick" if quick else "reproduce (full)"
    limit = 60.0 if quick else 15 * 60.0
    rows = [Row(f"{label}: {name}", f"{float(s):.1f} s") for name, s in times]
    total = float(done.group(1)) if done else float("nan")
    rows.append(Row(f"{label}: total (its own clock)", f"{total:.1f} s",
                    f"< {limit:g} s", total < limit))
    rows.append(Row(f"{label}: wall incl. start-up and build check", f"{wall:.1f} s",
                    f"< {limit:g} s", wall < limit))
    return rows, [f"`{' '.join(cmd[1:])}` output:", "", "```",
                  *proc.stdout.strip().splitlines(), "```"]


# --- cProfile -----------------------------------------------------------------------------


def profile(n: int) -> list[str]:
    """Top entries by tottime of one master run (cProfile inflates Python call costs)."""
    log(f"[profile] one master run of {n} steps under cProfile")
    system = presliding_loop(S=S)
    simulate(system, 1000 * H, H)
    prof = cProfile.Profile()
    prof.enable()
    simulate(system, n * H, H)
    prof.disable()
    stats = pstats.Stats(prof, stream=io.StringIO())
    total = sum(v[2] for v in stats.stats.values())
    groups = {"master (cosim/; includes the ctypes and pythonfmu C++ time of its FMI calls)": 0.0,
              "FMU Python (adapters, kernels)": 0.0, "built-ins (numpy, ...)": 0.0}
    keys = list(groups)
    for (path, _, _), (_, _, tottime, _, _) in stats.stats.items():
        key = keys[0] if path.startswith(str(ROOT / "cosim")) else \
            keys[2] if path == "~" else keys[1]
        groups[key] += tottime
    lines = [f"cProfile, one `simulate` (exact, every output recorded), {n} steps; "
             f"tottime of all functions {total:.2f} s (cProfile inflates Python calls).", "",
             "| where | tottime [s] | share |", "|---|---|---|"]
    lines += [f"| {k} | {v:.3f} | {v / total:.0%} |" for k, v in groups.items()]
    lines += ["", "| function | calls | tottime [s] | share |", "|---|---|---|---|"]
    top = sorted(stats.stats.items(), key=lambda kv: -kv[1][2])[:12]
    for (path, line, func), (_, ncalls, tottime, _, _) in top:
        where = f"{Path(path).parent.name}/{Path(path).name}:{line}({func})" if line else func
        lines.append(f"| `{where}` | {ncalls} | {tottime:.3f} | {tottime / total:.0%} |")
    return lines


# --- driver -------------------------------------------------------------------------------


def render(rows: list[Row]) -> tuple[str, str]:
    """The table as aligned text and as markdown."""
    def met(r: Row) -> str:
        return "-" if r.met is None else ("yes" if r.met else "NO")

    cells = [("figure", "measured", "target", "met?")]
    cells += [(r.figure, r.measured, r.target, met(r)) for r in rows]
    w = [max(len(c[j]) for c in cells) for j in range(4)]
    text = [" | ".join(c[j].ljust(w[j]) for j in range(4)).rstrip() for c in cells]
    text.insert(1, "-+-".join("-" * x for x in w))
    md = ["| " + " | ".join(x.replace("|", "\\|") for x in c) + " |" for c in cells]
    md.insert(1, "|---|---|---|---|")
    return "\n".join(text), "\n".join(md)


def environment() -> str:
    """One line naming the interpreter, the machine, libcosimpy and the checkout."""
    commit = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip() or "?"
    try:
        from importlib.metadata import version

        lc = version("libcosimpy")
    except Exception:  # noqa: BLE001 - only for the report header
        lc = "not installed"
    return (f"python {platform.python_version()}, {os.cpu_count()} CPUs "
            f"({platform.processor() or platform.machine()}), libcosimpy {lc}, "
            f"git {commit}, {time.strftime('%Y-%m-%d %H:%M')}")


def worker_main(argv: list[str]) -> int:
    """``--worker KIND ...``: one measurement in this fresh process, printed as JSON."""
    ap = argparse.ArgumentParser()
    ap.add_argument("kind", choices=("libcosim", "delayed", "exact", "memory"))
    ap.add_argument("--ssp")
    ap.add_argument("--step", type=float)
    ap.add_argument("--steps", type=int)
    ap.add_argument("--pin", type=int, default=0)
    a = ap.parse_args(argv)
    if a.kind == "libcosim":
        out = worker_libcosim(a.ssp, a.step, a.steps, bool(a.pin))
    elif a.kind == "memory":
        out = worker_memory(a.steps)
    else:
        out = worker_master(a.ssp, a.kind, a.steps)
    print(json.dumps(out), flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--worker"]:
        return worker_main(argv[1:])
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=20000,
                    help="steps of items 1-3 and the profile (the long memory run: 10x)")
    ap.add_argument("--reps", type=int, default=3, help="timed repetitions, best kept")
    ap.add_argument("--reproduce", choices=("quick", "full", "none"), default="quick",
                    help="run 'cosim reproduce --quick' (default), the full one, or neither")
    ap.add_argument("--skip-libcosim", action="store_true", help="skip item 2's libcosim runs")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench_master.md"),
                    help="markdown report (default results/bench_master.md)")
    args = ap.parse_args(argv)
    n, reps = args.steps, args.reps

    from cosim.build import build_all

    t_start = time.perf_counter()
    built = [b.model_name for b in build_all() if b.built]
    log(f"build_all: rebuilt {built or 'none'}")
    env = environment()
    rows, sections = [], []

    rows1, info = overhead(n, reps)
    rows += rows1 + floor_rows(info["per"])
    if not args.skip_libcosim:
        from cosim.libcosim_parity import libcosim_available

        why = libcosim_available()
        if why:
            rows.append(Row("libcosim", f"skipped: {why}"))
        else:
            rows2, detail = libcosim_vs_master(n, reps, info["per"])
            rows += rows2
            sections.append(("Speed against libcosim (each run in a fresh process)", detail))
    rows3, detail = memory(n)
    rows += rows3
    sections.append(("Memory (tracemalloc, traces under cosim/)", detail))
    rows4, detail = scaling(reps)
    rows += rows4
    sections.append(("Scaling (N presliding loops side by side, h = 1 ms)", detail))
    if args.reproduce != "none":
        rows5, detail = reproduce(args.reproduce)
        rows += rows5
        sections.append((f"cosim reproduce ({args.reproduce})", detail))
    sections.append(("Where the master's time goes", profile(n)))

    text, md = render(rows)
    print(f"\nbench_master: {env}; steps {n}, best of {reps}; "
          f"{time.perf_counter() - t_start:.0f} s\n")
    print(text)
    body = [f"# bench_master\n\n{env}; `--steps {n} --reps {reps}`.\n", md]
    for title, lines in sections:
        body += [f"\n## {title}\n", "\n".join(lines)]
        print(f"\n{title}\n" + "\n".join(lines))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(body) + "\n")
    print(f"\nwritten: {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
