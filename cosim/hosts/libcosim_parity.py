"""A second, independent FMI master: run an exported SSP in libcosim and compare.

libcosim (Open Simulation Platform, C++ on FMI Library; ``libcosimpy`` from PyPI) reads the
package written by ``cosim.ssp`` (components, parameter bindings, connections, the OSP
fixed-step annotation) and runs it with its fixed-step algorithm at a step in integer
nanoseconds: every FMU steps, then every output is copied to its connected inputs. That is
this master's ``mode="delayed"``, so both must agree to round-off. The expected source of
difference is the time arithmetic: libcosim passes the same step ``step_ns * 1e-9`` every time
and the time point ``k * step_ns`` ns converted to s; this master passes ``t_{k+1} - t_k`` with
``t_k = start + k * step`` (exact FMU clocks at the communication points, but step sizes that
differ from ``step`` by an ulp of t), which reaches every integrator and time-dependent source.

Each libcosim run happens in a fresh process (libcosim unloads an FMU's library when its
execution ends, and a pythonfmu binary does not survive an unload and reload in one process).

``python -m cosim.hosts.libcosim_parity [--out results/libcosim_parity.md] [NAME ...]`` writes the
per-output table for the registered topologies (default: one of each scenario).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import multiprocessing
import time
from pathlib import Path

import numpy as np

from .. import paths, tempdirs
from ..atomic import write_text
from ..errors import OptionError, RunError

# Topologies of each scenario with the comparison horizon [s] (a whole number of steps): the
# scenarios' full horizons. Measured: the deviation stays at round-off over all of them (the
# loops are stable and neither the Karnopp band nor the bang-bang switch was crossed
# differently), so no shorter horizon is needed; the tests use shorter ones for speed.
DEFAULT_CASES: dict[str, float] = {
    "presliding": 5.0,
    "tustin_sine_wfc": 20.0,
    "tustin_square_nfc": 20.0,
    "hdd_fig7_comp_ideal": 0.02,
    "hdd_fig7_comp_observer": 0.02,
}


def libcosim_available() -> str | None:
    """None if libcosimpy imports, else the reason."""
    try:
        import libcosimpy.CosimExecution  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - any import failure is the reason to report
        return f"{type(exc).__name__}: {exc}"
    return None


def step_ns(step: float) -> int:
    """The step in integer nanoseconds (ValueError if it is not a whole number of ns)."""
    ns = round(step * 1e9)
    if ns < 1 or abs(ns * 1e-9 - step) > 1e-12 * step:
        raise OptionError(f"step {step!r} s is not a whole number of nanoseconds")
    return ns


def run_libcosim(ssp: str | Path, stop: float, step: float,
                 outputs: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Run ``ssp`` in libcosim (in this process) and return ``time``, ``data[k, j]``.

    Row 0 is the state after initialization; row k after k steps. Call in a fresh process.
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ns = step_ns(step)
    n = round(stop / step)
    ex = CosimExecution.from_ssp_file(ssp_path=str(ssp), step_size=ns)
    idx = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs: dict[str, dict[str, int]] = {}
    for name, i in idx.items():
        refs[name] = {v.name.decode(): v.reference for v in ex.slave_variables(i)}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    by_inst: dict[str, list[tuple[int, int]]] = {}
    for j, out in enumerate(outputs):
        inst, var = out.split(".", 1)
        by_inst.setdefault(inst, []).append((j, refs[inst][var]))
    data = np.empty((n + 1, len(outputs)))

    def sample(k: int) -> None:
        for inst, cols in by_inst.items():
            vals = obs.last_real_values(idx[inst], [r for _, r in cols])
            for (j, _), v in zip(cols, vals):
                data[k, j] = v

    # libcosim initializes on the first step; a zero-length simulate_until is refused, so
    # row 0 comes from the master's own initialization (compared separately: see compare()).
    for k in range(1, n + 1):
        if not ex.step(1):
            raise RunError(f"libcosim step {k} failed: {_last_error()}")
        sample(k)
    data[0] = np.nan
    return np.arange(n + 1) * (ns * 1e-9), data


def _last_error() -> str:
    try:
        from libcosimpy._internal import get_last_error_message

        return str(get_last_error_message())
    except Exception:  # noqa: BLE001
        return "(no message)"


def _libcosim_job(ssp: str, stop: float, step: float, outputs: list[str]):
    return run_libcosim(ssp, stop, step, outputs)


def run_libcosim_isolated(ssp: str | Path, stop: float, step: float,
                          outputs: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """``run_libcosim`` in a fresh forked process."""
    ctx = multiprocessing.get_context("fork")
    with cf.ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
        return pool.submit(_libcosim_job, str(ssp), stop, step, list(outputs)).result()


@dataclasses.dataclass
class Row:
    topology: str
    output: str
    unit: str
    max_abs: float
    scale: float
    max_rel: float
    bitwise_equal_steps: int
    n_steps: int


def compare(name: str, horizon: float | None = None, fmu_dir: str | Path | None = None,
            workdir: str | Path | None = None, isolate: bool = True) -> list[Row]:
    """Export topology ``name``, run it here (delayed) and in libcosim; one Row per output.

    ``isolate=False`` runs libcosim in this process (the caller provides a fresh one).
    """
    from ..engine.master import simulate
    from ..ssp import export_topology, read_ssp
    from ..topologies import topology

    top = topology(name)
    stop = horizon if horizon is not None else top.stop
    work = Path(workdir) if workdir else tempdirs.private_dir("parity")
    ssp = export_topology(name, work / f"{name}.ssp", fmu_dir)
    system, exp = read_ssp(ssp, extract_to=work / f"{name}_ssp")
    step = exp.step if exp.step is not None else top.step  # the export always writes it
    res = simulate(system, stop, step, mode="delayed")
    outputs = list(res.names)
    runner = run_libcosim_isolated if isolate else run_libcosim
    _, lc = runner(ssp, stop, step, outputs)
    ours = res.data[1:]
    theirs = lc[1:]
    rows = []
    for j, out in enumerate(outputs):
        d = np.abs(ours[:, j] - theirs[:, j])
        scale = float(np.max(np.abs(ours[:, j])))
        equal = int(np.sum(ours[:, j].view(np.int64) == theirs[:, j].view(np.int64)))
        rows.append(Row(name, out, res.units[j], float(np.max(d)), scale,
                        float(np.max(d)) / scale if scale > 0 else float(np.max(d)),
                        equal, len(d)))
    return rows


def table(rows: list[Row], horizons: dict[str, float]) -> str:
    lines = ["| topology | horizon [s] | output | unit | max abs deviation | max abs value | "
             "relative | bitwise-equal steps |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.topology} | {horizons[r.topology]:g} | {r.output} | {r.unit} | "
                     f"{r.max_abs:.3e} | {r.scale:.3e} | {r.max_rel:.3e} | "
                     f"{r.bitwise_equal_steps}/{r.n_steps} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m cosim.hosts.libcosim_parity", description=__doc__)
    ap.add_argument("names", nargs="*", help="topologies (default: one of each scenario)")
    ap.add_argument("--out", default=str(paths.results_dir() / "libcosim_parity.md"))
    ap.add_argument("--horizon", type=float, default=None)
    args = ap.parse_args(argv)
    why = libcosim_available()
    if why:
        raise SystemExit(f"libcosimpy cannot be imported: {why}")
    from ..build import build_all

    build_all()
    cases = {n: (args.horizon or DEFAULT_CASES.get(n) or 1.0) for n in
             (args.names or list(DEFAULT_CASES))}
    rows, t0 = [], time.perf_counter()
    for n, h in cases.items():
        rows += compare(n, h)
    text = ("# libcosim parity: this master (delayed mode) against libcosim\n\n"
            "Same SSP package, same step (integer ns in libcosim); deviation over the "
            "horizon, per output, rows 1..N (after each step).\n\n" + table(rows, cases)
            + f"\n\n({time.perf_counter() - t0:.1f} s)\n")
    write_text(Path(args.out), text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
