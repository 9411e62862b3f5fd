"""The master's targets (issue 19) in one run, every figure in CPU time.

Every timing is the CPU time of a stepping loop in a fresh process (``bench/loops.py``
generates each layer of the loop and times it alone): ``time.process_time``, which counts
every thread of the process (libcosim steps its FMUs from a thread pool, so its figure is
the CPU of all its threads). The cases run interleaved, round after round (A B C A B C
...), so that a change of the machine's load hits them alike; each figure is printed as
min / median over the rounds beside its target, with the 1-minute load average at the
start and end of the run. A ratio is min(A) / min(B) and median(A) / median(B); the
target is judged on the mins (the runs least disturbed by the machine's other load).

1. master / bare: ``cosim.master.simulate`` (exact, every output recorded) against the
   same fmi2DoStep / GetReal / SetReal calls in generated straight-line code on
   preallocated buffers, per FMU-step, on the presliding loop (4 pythonfmu FMUs, h = 1 ms),
   the HDD Fig. 6 loop with compensator and observer (7 pythonfmu FMUs, h = 10 us) and a
   chain of C FMUs (``tests/c_fmu``: Mass held by 8 Add blocks). Targets: <= 1.1 on the
   pythonfmu loops, <= 1.3 on the C chain.
2. libcosim / master: libcosim (libcosimpy on the topology's SSP export: the same FMU
   files and step) against this master in mode delayed (libcosim's algorithm) and exact,
   one output recorded with decimation n. Target >= 3. Printed beside it, the bound
   libcosim / bare (the same calls, nothing else): no master beats the FMUs' own cost.
   libcosim's worker threads spin while they wait, so its CPU grows when a core is idle;
   the full run also measures it pinned to one core (``sched_setaffinity``).
3. The FMU side, per FMU-step: the kernels alone (called as the adapter calls them), the
   pythonfmu adapters called from Python as pythonfmu's C++ layer calls them, and the bare
   FMI loop: adapters / kernels is the adapter's cost, bare / adapters the C layer's. The
   full run also measures kernels and adapters on the checkout before the adapter's fast
   paths (``--before``, its tree from ``git archive``), beside now.
4. (full) Memory: tracemalloc of the master's own lines over one run of 10 x ``--steps``
   steps in a fresh process (snapshots at steps 0, n and 10 n after ``gc.collect()`` and
   ``sys._clear_type_cache()``; what the FMU's C wrapper allocates during an FMI call is
   reported apart). Target: no growth from step n to 10 n (between step 0 and n the loop's
   own set-up appears: its locals, the list of observers).
5. (full) Scaling: presliding loops side by side (1, 4, 8 copies) over two step counts,
   master CPU per FMU-step; a flat table is linear growth in FMUs x steps.
6. (full) ``cosim reproduce --quick`` in a fresh process writing to a temporary folder:
   its own closing line's CPU of the four paper scenarios (the process and its worker
   processes, ``os.times``) and their wall time; the whole command's CPU (this process's
   children fields) and wall beside it. Targets: <= 45 s CPU, <= 40 s wall on an idle
   machine. ``--reproduce full`` runs the full command instead (beyond this script's
   5 minutes): paper scenarios <= 6 min CPU.
7. (full) cProfile of one master run (timer ``time.process_time``).

    python bench/bench_master.py --quick     # items 1-3, under a minute
    python bench/bench_master.py             # everything, under 5 minutes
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
import subprocess
import sys
import tarfile
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import Any

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
for _p in (str(ROOT), str(BENCH)):
    if _p not in sys.path:
        sys.path.insert(0, _p)

import loops  # noqa: E402

from cosim.engine.master import simulate  # noqa: E402
from cosim.topologies.presliding import presliding_loop  # noqa: E402

H, S = 1e-3, 1e3  # the presliding loop of items 4 and 7
PYTHONFMU = ("presliding", "hdd")  # the pythonfmu loops (and libcosim's topologies)
BEFORE = "a0e3bde"  # issue-19's base: before the hot path and the adapter's fast paths
RATIO_TARGETS = {"presliding": 1.1, "hdd": 1.1, "c-chain": 1.3}
LIBCOSIM_TARGET = 3.0
SCALING_COPIES = (1, 4, 8)
MEM_FACTOR = 10  # the traced run has MEM_FACTOR x --steps steps
MEM_NOISE = 256  # bytes: tolerance on the master's own memory growth
REPRODUCE_TARGETS = {"quick": (45.0, 40.0), "full": (360.0, None)}  # CPU, wall [s]


@dataclasses.dataclass(frozen=True)
class Plan:
    """What one run measures: steps per system, rounds, and the full run's extra items."""

    steps: dict[str, int]
    reps: int
    full: bool


QUICK = Plan({"presliding": 4000, "hdd": 3000, "c-chain": 30000}, reps=3, full=False)
FULL = Plan({"presliding": 10000, "hdd": 5000, "c-chain": 30000}, reps=5, full=True)


@dataclasses.dataclass
class Row:
    """One line of the result table; ``met`` is None for a figure without a target."""

    figure: str
    measured: str
    target: str = "-"
    met: bool | None = None


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def load() -> float:
    return os.getloadavg()[0]


def mm(xs: list[float], fmt: str = ".2f") -> str:
    lo, med = loops.min_median(xs)
    return f"{lo:{fmt}} / {med:{fmt}}"


def ratio(a: list[float], b: list[float]) -> tuple[float, float]:
    """min(a) / min(b) and median(a) / median(b)."""
    (amin, amed), (bmin, bmed) = loops.min_median(a), loops.min_median(b)
    return amin / bmin, amed / bmed


def ratios(a: list[float], b: list[float]) -> str:
    lo, med = ratio(a, b)
    return f"{lo:.2f} / {med:.2f}"


# --- items 1-3: the loop's layers in fresh processes -----------------------------------------
def cases(plan: Plan, libcosim: bool, before: Path | None) -> list[loops.Case]:
    out = []
    for system, n in plan.steps.items():
        base = ("--system", system, "--steps", str(n))
        out += [loops.Case(f"{system} master", ("master", *base)),
                loops.Case(f"{system} bare", ("bare", *base))]
        if system not in PYTHONFMU:
            continue
        out += [loops.Case(f"{system} adapters", ("adapters", *base)),
                loops.Case(f"{system} kernels", ("kernels", *base))]
        if libcosim:
            one = ("--record", "one")
            out += [loops.Case(f"{system} libcosim", ("libcosim", *base)),
                    loops.Case(f"{system} master exact, one output", ("master", *base, *one)),
                    loops.Case(f"{system} master delayed, one output",
                               ("master", *base, *one, "--mode", "delayed")),
                    loops.Case(f"{system} bare delayed", ("bare", *base, "--mode", "delayed"))]
            if plan.full:
                out.append(loops.Case(f"{system} libcosim, 1 core",
                                      ("libcosim", *base, "--pin")))
        if before is not None:
            out += [loops.Case(f"{system} adapters (before)", ("adapters", *base), root=before),
                    loops.Case(f"{system} kernels (before)", ("kernels", *base), root=before)]
    return out


def layers(plan: Plan, libcosim: bool, before: Path | None
           ) -> tuple[list[Row], list[str], dict[str, list[float]]]:
    todo = cases(plan, libcosim, before)
    log(f"[1-3] {len(todo)} cases x {plan.reps} rounds, each in a fresh process")
    runs = loops.interleaved(todo, plan.reps, log)
    per = {label: loops.per_fmu_step(rs) for label, rs in runs.items()}
    detail = ["CPU per FMU-step [us] of each case, every round (fresh processes, "
              "interleaved):", "", "| case | FMUs | steps | min | median | rounds |",
              "|---|---|---|---|---|---|"]
    for label, rs in runs.items():
        lo, med = loops.min_median(per[label])
        detail.append(f"| {label} | {rs[0]['fmus']} | {rs[0]['steps']} | {lo:.2f} | "
                      f"{med:.2f} | " + ", ".join(f"{x:.2f}" for x in per[label]) + " |")
    rows: list[Row] = []
    for system in plan.steps:  # 1. master / bare
        same = runs[f"{system} master"][0]["final"] == runs[f"{system} bare"][0]["final"]
        lo, med = ratio(per[f"{system} master"], per[f"{system} bare"])
        target = RATIO_TARGETS[system]
        rows += [Row(f"{system}: master, us CPU per FMU-step", mm(per[f"{system} master"])),
                 Row(f"{system}: bare FMI loop, us CPU per FMU-step", mm(per[f"{system} bare"])),
                 Row(f"{system}: master / bare{'' if same else ' (final values DIFFER)'}",
                     f"{lo:.2f} / {med:.2f}", f"<= {target:g}", lo <= target and same)]
    for system in PYTHONFMU:  # 3. the FMU side
        k, a, b = (per[f"{system} {v}"] for v in ("kernels", "adapters", "bare"))
        rows += [Row(f"{system}: kernels alone, us CPU per FMU-step", mm(k)),
                 Row(f"{system}: adapters from Python, us CPU per FMU-step", mm(a)),
                 Row(f"{system}: adapters / kernels (the adapter)", ratios(a, k)),
                 Row(f"{system}: bare / adapters (the C layer)", ratios(b, a))]
        if before is not None:
            kb, ab = per[f"{system} kernels (before)"], per[f"{system} adapters (before)"]
            rows += [Row(f"{system}: adapters / kernels before ({BEFORE}), adapters us",
                         ratios(ab, kb) + f"; {mm(ab)} us")]
    if libcosim:  # 2. libcosim / master
        for system in PYTHONFMU:
            lc = per[f"{system} libcosim"]
            threads = runs[f"{system} libcosim"][0]["threads"]
            rows.append(Row(f"{system}: libcosim ({threads} threads), us CPU per FMU-step",
                            mm(lc)))
            for mode, bare in (("delayed", "bare delayed"), ("exact", "bare")):
                m = per[f"{system} master {mode}, one output"]
                lo, med = ratio(lc, m)
                blo, bmed = ratio(lc, per[f"{system} {bare}"])
                rows.append(Row(f"{system}: libcosim / master {mode} (bound libcosim / bare "
                                f"{blo:.2f} / {bmed:.2f})", f"{lo:.2f} / {med:.2f}",
                                f">= {LIBCOSIM_TARGET:g}", lo >= LIBCOSIM_TARGET))
            pinned = per.get(f"{system} libcosim, 1 core")
            if pinned is not None:  # no idle core for its worker threads to spin on
                rows += [Row(f"{system}: libcosim pinned to one core, us CPU per FMU-step",
                             mm(pinned)),
                         Row(f"{system}: libcosim pinned / master delayed",
                             ratios(pinned, per[f"{system} master delayed, one output"]))]
    return rows, detail, per


def before_tree(rev: str) -> Path:
    """The tree of ``rev`` (git archive) in a private folder, removed at exit."""
    from cosim import tempdirs

    where = tempdirs.private_dir("bench")
    data = subprocess.run(["git", "archive", "--format=tar", rev], cwd=ROOT,
                          capture_output=True, check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(where, filter="data")
    return where
# --- 4. memory -------------------------------------------------------------------------------


def fmi_call_lines() -> set[tuple[str, int]]:
    """(file, line) of the master's hot-path ctypes call methods (``Slave.fmi2*``)."""
    from cosim.engine.execution import Slave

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
    """(file, line) -> (bytes, blocks) of the traces whose innermost frame is under cosim/
    or in the master's generated hot path (``<hot path ...>``, whose lines are FMI calls)."""
    flt = [tracemalloc.Filter(True, str(ROOT / "cosim" / "*")),
           tracemalloc.Filter(True, "<hot path*")]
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
    whose ``step_complete(k, t)`` takes a snapshot after recording point k = 0, n, 10 n.
    """
    import cosim.engine.master as cm

    marks = {0, n, MEM_FACTOR * n}
    snaps: dict[int, dict] = {}
    base = cm.Recorder

    class SnapshotRecorder(base):  # type: ignore[misc, valid-type]
        def step_complete(self, k: int, t: float) -> None:
            base.step_complete(self, k, t)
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
    t0 = time.process_time()
    snaps = traced_run(n)
    seconds = time.process_time() - t0
    snaps[-1] = take_snapshot()  # after the run
    tracemalloc.stop()

    def in_fmi(key: tuple[str, int]) -> bool:
        return key in fmi or key[0].startswith("<hot path")

    def totals(s: dict) -> dict[str, int]:
        return {"own": sum(b for key, (b, _) in s.items() if not in_fmi(key)),
                "fmi": sum(b for key, (b, _) in s.items() if in_fmi(key))}

    def diff(a: dict, b: dict) -> list[list]:
        rows = []
        for key in set(a) | set(b):
            (sb, cb), (sa, ca) = b.get(key, (0, 0)), a.get(key, (0, 0))
            if sb != sa or cb != ca:
                text = linecache.getline(key[0], key[1]).strip()
                where = key[0] if key[0].startswith("<") else Path(key[0]).relative_to(ROOT)
                rows.append([f"{where}:{key[1]}", sb - sa, cb - ca,
                             in_fmi(key), text])
        return sorted(rows, key=lambda r: -abs(r[1]))[:10]

    long_ = MEM_FACTOR * n
    return {"steps": [0, n, long_], "seconds": seconds,
            "held": {str(k): totals(snaps[k]) for k in (0, n, long_, -1)},
            "diff_short": diff(snaps[0], snaps[n]), "diff_long": diff(snaps[n], snaps[long_]),
            "fmi_lines": ["<hot path ...> (generated)"]
            + sorted(f"{Path(f).name}:{k}" for f, k in fmi)}


def memory(n: int) -> tuple[list[Row], list[str]]:
    """Item 4: ``worker_memory`` in a fresh process, as rows."""
    long_ = MEM_FACTOR * n
    log(f"[4] tracemalloc: one run of {long_} steps in a fresh process, snapshots at steps "
        f"0, {n}, {long_}")
    r = loops.fresh(loops.Case("memory", ("memory", "--steps", str(n)), script=Path(__file__)))
    held = {int(k): v for k, v in r["held"].items()}
    grow_short = held[n]["own"] - held[0]["own"]
    grow_long = held[long_]["own"] - held[n]["own"]
    rows = [
        Row(f"master-code memory held, step {long_} - step {n}", f"{grow_long:+d} B",
            f"0 B (|d| <= {MEM_NOISE} B)", abs(grow_long) <= MEM_NOISE),
        Row(f"master-code memory held, step {n} - step 0 (the loop's own set-up: its "
            "locals, the observer list)", f"{grow_short:+d} B"),
        Row(f"(FMU-side) held via FMI-call lines, step {long_} - step {n}",
            f"{held[long_]['fmi'] - held[n]['fmi']:+d} B"),
    ]
    detail = [f"One `simulate` of {long_} steps (traced: {r['seconds']:.1f} s CPU), one output "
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


# --- 5. scaling -------------------------------------------------------------------------------
def scaling(n: int, reps: int) -> tuple[list[Row], list[str]]:
    """Item 5: master CPU per FMU-step of 1, 4, 8 presliding loops side by side."""
    steps = (n // 10, n)
    todo = [loops.Case(f"{c} x {k}", ("master", "--system", "presliding", "--steps", str(k),
                                      "--copies", str(c)))
            for c in SCALING_COPIES for k in steps]
    log(f"[5] scaling: copies {SCALING_COPIES} x steps {steps}, {reps} rounds")
    runs = loops.interleaved(todo, reps, log)
    grid = {label: loops.per_fmu_step(rs) for label, rs in runs.items()}
    detail = ["master CPU per FMU-step [us], min / median over the rounds:", "",
              "| loops | FMUs | " + " | ".join(f"{k} steps" for k in steps) + " |",
              "|---|---|" + "---|" * len(steps)]
    for c in SCALING_COPIES:
        detail.append(f"| {c} | {4 * c} | "
                      + " | ".join(mm(grid[f"{c} x {k}"]) for k in steps) + " |")
    mins = [min(v) for v in grid.values()]
    return [Row(f"scaling: max / min of the cells' min CPU per FMU-step ({len(grid)} cells)",
                f"{max(mins) / min(mins):.2f}")], detail


# --- 6. cosim reproduce -----------------------------------------------------------------------
def reproduce(kind: str) -> tuple[list[Row], list[str]]:
    """Item 6: ``cosim reproduce [--quick]`` in a fresh process, its results in a temporary
    folder; the scenarios' CPU and wall from its closing line, the command's from os.times."""
    quick = kind == "quick"
    log(f"[6] cosim reproduce {'--quick' if quick else '(full)'} into a temporary folder")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    with tempfile.TemporaryDirectory(prefix="fcs_bench_reproduce_") as tmp:
        cmd = [sys.executable, "-m", "cosim.cli", "reproduce", "--output-dir", tmp,
               "--fmu-dir", str(ROOT / "fmus")] + (["--quick"] if quick else [])
        load0, before, t0 = load(), os.times(), time.perf_counter()
        proc = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True)
        wall, after = time.perf_counter() - t0, os.times()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n"
                           f"{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}")
    cpu = (after.children_user - before.children_user
           + after.children_system - before.children_system)
    m = re.search(r"^reproduce: paper scenarios CPU ([0-9.]+) s .*?wall ([0-9.]+) s",
                  proc.stdout, re.M)
    if m is None:
        raise RuntimeError(f"no closing line in the output of {' '.join(cmd)}")
    s_cpu, s_wall = float(m.group(1)), float(m.group(2))
    cpu_target, wall_target = REPRODUCE_TARGETS[kind]
    label = "reproduce --quick" if quick else "reproduce (full)"
    rows = [Row(f"{label}: paper scenarios, CPU (process and workers)", f"{s_cpu:.1f} s",
                f"<= {cpu_target:g} s", s_cpu <= cpu_target)]
    if wall_target is not None:
        rows.append(Row(f"{label}: paper scenarios, wall (load {load0:.2f} at start)",
                        f"{s_wall:.1f} s", f"<= {wall_target:g} s when idle",
                        s_wall <= wall_target))
    else:
        rows.append(Row(f"{label}: paper scenarios, wall", f"{s_wall:.1f} s"))
    rows.append(Row(f"{label}: the whole command (studies, build check), CPU / wall",
                    f"{cpu:.1f} s / {wall:.1f} s"))
    lines = [x for x in proc.stdout.splitlines()
             if x.startswith(("time:", "reproduce:", "run:", "study:", "build:"))]
    return rows, [f"`cosim {' '.join(cmd[3:])}` (its summary lines):", "", "```", *lines, "```"]


# --- 7. cProfile ------------------------------------------------------------------------------
def profile(n: int) -> list[str]:
    """Top entries by tottime of one master run, timer ``time.process_time``."""
    log(f"[7] one master run of {n} steps under cProfile (CPU timer)")
    system = presliding_loop(S=S)
    simulate(system, 1000 * H, H)
    prof = cProfile.Profile(time.process_time)
    prof.enable()
    simulate(system, n * H, H)
    prof.disable()
    stats = pstats.Stats(prof, stream=io.StringIO())
    st: dict[Any, Any] = stats.stats  # type: ignore[attr-defined]
    total = sum(v[2] for v in st.values())
    groups = {"master (cosim/; includes the pythonfmu C++ time of its FMI calls)": 0.0,
              "FMU Python (adapters, kernels)": 0.0, "built-ins (numpy, ...)": 0.0}
    keys = list(groups)
    for (path, _, _), (_, _, tottime, _, _) in st.items():
        key = keys[0] if path.startswith(str(ROOT / "cosim")) else \
            keys[2] if path == "~" else keys[1]
        groups[key] += tottime
    lines = [f"cProfile (CPU timer), one `simulate` of the presliding loop (exact, every output "
             f"recorded), {n} steps; tottime of all functions {total:.2f} s (cProfile "
             "inflates Python calls).", "", "| where | tottime [s] | share |", "|---|---|---|"]
    lines += [f"| {k} | {v:.3f} | {v / total:.0%} |" for k, v in groups.items()]
    lines += ["", "| function | calls | tottime [s] | share |", "|---|---|---|---|"]
    for (path, line, func), (_, ncalls, tottime, _, _) in sorted(
            st.items(), key=lambda kv: -kv[1][2])[:12]:
        where = f"{Path(path).parent.name}/{Path(path).name}:{line}({func})" if line else func
        lines.append(f"| `{where}` | {ncalls} | {tottime:.3f} | {tottime / total:.0%} |")
    return lines


# --- driver -----------------------------------------------------------------------------------
def render(rows: list[Row]) -> tuple[str, str]:
    """The table as aligned text and as markdown."""
    def met(r: Row) -> str:
        return "-" if r.met is None else ("yes" if r.met else "NO")

    cells = [("figure", "measured (min / median)", "target", "met?")]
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
    """``--worker memory --steps N``: item 4 in this fresh process, printed as JSON."""
    ap = argparse.ArgumentParser()
    ap.add_argument("kind", choices=("memory",))
    ap.add_argument("--steps", type=int, required=True)
    a = ap.parse_args(argv)
    print(json.dumps(worker_memory(a.steps)), flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--worker"]:
        return worker_main(argv[1:])
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="items 1-3 on short loops, 3 rounds "
                    "(under a minute)")
    ap.add_argument("--reps", type=int, default=None, help="rounds (default 3 quick, 5 full)")
    ap.add_argument("--reproduce", choices=("quick", "full", "none"), default=None,
                    help="item 6: 'cosim reproduce --quick' (the full run's default), the "
                         "full command (beyond 5 minutes), or neither (--quick's default)")
    ap.add_argument("--before", default=BEFORE, help="item 3's earlier checkout (a git "
                    f"revision, default {BEFORE}; 'none' to skip; full run only)")
    ap.add_argument("--skip-libcosim", action="store_true", help="no item 2")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench_master.md"),
                    help="markdown report (default results/bench_master.md)")
    args = ap.parse_args(argv)
    plan = QUICK if args.quick else FULL
    if args.reps is not None:
        plan = dataclasses.replace(plan, reps=args.reps)
    repro = args.reproduce or ("none" if args.quick else "quick")

    from cosim.build import build_all

    t_start, cpu_start = time.perf_counter(), os.times()
    load_start = load()
    built = [b.model_name for b in build_all() if b.built]
    log(f"build_all: rebuilt {built or 'none'}")
    env = environment()
    libcosim = not args.skip_libcosim
    rows: list[Row] = []
    if libcosim:
        from cosim.hosts.libcosim_parity import libcosim_available

        why = libcosim_available()
        if why:
            rows.append(Row("libcosim", f"skipped: {why}"))
            libcosim = False
    before = None
    if plan.full and args.before != "none":
        before = before_tree(args.before)
    rows1, detail, _ = layers(plan, libcosim, before)
    rows += rows1
    sections = [("CPU per FMU-step of every case", detail)]
    if plan.full:
        rows4, detail = memory(plan.steps["presliding"] // 10)
        rows += rows4
        sections.append(("Memory (tracemalloc, traces under cosim/)", detail))
        rows5, detail = scaling(plan.steps["presliding"] // 2, max(2, plan.reps // 2))
        rows += rows5
        sections.append(("Scaling (presliding loops side by side, h = 1 ms)", detail))
    if repro != "none":
        rows6, detail = reproduce(repro)
        rows += rows6
        sections.append((f"cosim reproduce ({repro})", detail))
    if plan.full:
        sections.append(("Where the master's CPU goes", profile(plan.steps["presliding"])))

    end = os.times()
    cpu = sum(getattr(end, f) - getattr(cpu_start, f) for f in
              ("user", "system", "children_user", "children_system"))
    text, md = render(rows)
    head = (f"{env}; {'--quick' if not plan.full else 'full'}, {plan.reps} rounds; load "
            f"{load_start:.2f} at start, {load():.2f} at end; this run {cpu:.0f} s CPU "
            f"(with its children), {time.perf_counter() - t_start:.0f} s wall")
    print(f"\nbench_master: {head}\n")
    print(text)
    body = [f"# bench_master\n\n{head}.\n", md]
    for title, lines in sections:
        body += [f"\n## {title}\n", "\n".join(lines)]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(body) + "\n")
    print(f"\nwritten: {out} (with the detail of every case)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
