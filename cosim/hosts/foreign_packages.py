"""Run other projects' own test packages through this master, where a user has them.

    python -m cosim.hosts.foreign_packages [--omsimulator DIR] [--libcosim DIR]

The packages belong to OMSimulator and libcosim and are not part of this project (its tests
cover the same behaviours with packages it writes itself, ``tests/test_ssp_foreign.py``).
``--omsimulator`` (or ``$COSIM_OMSIMULATOR_RESOURCES``) is OMSimulator's
``testsuite/tests/resources`` folder, ``--libcosim`` (or ``$COSIM_LIBCOSIM_DEMO``) libcosim's
``tests/data/ssp/demo`` folder, from a clone of each (github.com/OpenModelica/OMSimulator,
github.com/open-simulation-platform/libcosim). The checks:

- ``LinearTransformation3`` (OMSimulator): a start value for the input ``Gain1.u`` and the
  parameter ``Gain1.k`` through an ``.ssm`` mapping with linear transformations (u = 2 * 2 +
  10 = 14, k = 2 * 4 + 5 = 13): ``Gain1.y`` = 182 at every point, as OMSimulator's reference.
- ``import_export_parameters1`` (OMSimulator): connections from the enclosing system written
  ``startElement=""``, values bound to the system's connectors: the package runs, and
  ``addP.u1`` gets -20 from the system input ``Input_cref``.
- ``demo.ssp`` (libcosim; 20-sim crane FMUs with an algebraic loop) run as a user would,
  ``cosim run demo.ssp --mode delayed --algebraic-loops iterate --stop 1``, against libcosim on
  the same package (needs ``libcosimpy``): every output within ``DEMO_RTOL`` of its peak
  (measured 7.6e-8, ``CraneController.p_Crane.e[2]``).

Each check prints PASS, FAIL or SKIP with its numbers or the reason; the exit code is 1 if any
failed.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .. import tempdirs

OMSIMULATOR_VARIABLE = "COSIM_OMSIMULATOR_RESOURCES"
LIBCOSIM_VARIABLE = "COSIM_LIBCOSIM_DEMO"
DEMO_STOP = 1.0  # s: 10 000 steps of the package's 1e-4 s
DEMO_RTOL = 1e-6  # of each output's peak: this master (delayed, iterated loop) vs libcosim


class Skip(Exception):
    """A check that cannot run here (the reason)."""


class Failed(Exception):
    """A check whose result is not the expected one (what was found)."""


def _expect(ok: bool, found: str) -> None:
    if not ok:
        raise Failed(found)


def linear_transformation3(resources: Path) -> str:
    from ..engine.master import simulate
    from ..ssp import open_ssp

    with open_ssp(_package(resources / "LinearTransformation3")) as opened:
        given = opened.system.instance("Gain1").parameters
        res = simulate(opened.system, 1.0, 0.1)
    y = res["Gain1.y"]
    _expect(given == {"u": 14.0, "k": 13.0}, f"Gain1 bound {given}, not u = 14, k = 13")
    _expect(bool(np.all(y == 182.0)), f"Gain1.y from {y.min()} to {y.max()}, not 182")
    return f"Gain1.y = 182 at all {len(y)} points (u = 14, k = 13 from the mapping)"


def import_export_parameters1(resources: Path) -> str:
    from ..engine.master import simulate
    from ..ssp import open_ssp

    with open_ssp(_package(resources / "import_export_parameters1")) as opened:
        system, exp = opened.system, opened.experiment
        if exp.stop is None or exp.step is None:
            raise Failed(f"the package lacks {exp.missing()}")
        res = simulate(system, exp.stop, exp.step)
    u1 = system.instance("addP").parameters.get("u1")
    _expect(u1 == -20.0, f"addP.u1 = {u1!r}, not -20 from Input_cref")
    final = ", ".join(f"{n} = {res[n][-1]:g}" for n in res.names)
    return f"ran {len(res) - 1} steps of {exp.step:g} s; addP.u1 = -20; at {exp.stop:g} s: {final}"


def libcosim_demo(demo: Path) -> str:
    from ..cli import main
    from .libcosim_parity import libcosim_available, run_libcosim_isolated

    why = libcosim_available()
    if why:
        raise Skip(f"libcosimpy cannot be imported: {why}")
    ssp = _package(demo / "demo.ssp")
    out = tempdirs.private_dir("foreign") / "demo.csv"
    code = main(["run", str(ssp), "--mode", "delayed", "--algebraic-loops", "iterate",
                 "--stop", repr(DEMO_STOP), "--csv", str(out)])
    _expect(code == 0, f"cosim run exited {code}")
    with open(out, newline="") as f:
        rows = list(csv.reader(f))
    names = [h.rsplit(" [", 1)[0] for h in rows[0][1:]]
    ours = np.array(rows[1:], dtype=float)[:, 1:]
    step = 1e-4  # the package's osp:FixedStepAlgorithm baseStepSize
    _, theirs = run_libcosim_isolated(ssp, DEMO_STOP, step, names)
    worst = (0.0, "")
    for j, name in enumerate(names):  # row 0: libcosim initializes on its first step
        peak = float(np.max(np.abs(ours[1:, j])))
        rel = float(np.max(np.abs(ours[1:, j] - theirs[1:, j]))) / (peak or 1.0)
        worst = max(worst, (rel, name))
    _expect(worst[0] <= DEMO_RTOL, f"{worst[1]}: {worst[0]:.2e} of its peak > {DEMO_RTOL:g}")
    return (f"{len(ours) - 1} steps against libcosim: worst {worst[1]} at {worst[0]:.2e} of "
            f"its peak (bound {DEMO_RTOL:g})")


def _package(path: Path) -> Path:
    if not path.exists():
        raise Skip(f"no {path}")
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m cosim.hosts.foreign_packages",
                                 description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--omsimulator", default=os.environ.get(OMSIMULATOR_VARIABLE),
                    metavar="DIR", help="OMSimulator's testsuite/tests/resources")
    ap.add_argument("--libcosim", default=os.environ.get(LIBCOSIM_VARIABLE), metavar="DIR",
                    help="libcosim's tests/data/ssp/demo")
    args = ap.parse_args(argv)
    omsimulator = (args.omsimulator, f"--omsimulator DIR or ${OMSIMULATOR_VARIABLE}")
    libcosim = (args.libcosim, f"--libcosim DIR or ${LIBCOSIM_VARIABLE}")
    checks: list[tuple[str, tuple[str | None, str], Callable[[Path], str]]] = [
        ("LinearTransformation3", omsimulator, linear_transformation3),
        ("import_export_parameters1", omsimulator, import_export_parameters1),
        ("libcosim demo.ssp", libcosim, libcosim_demo),
    ]
    failed = 0
    for name, (folder, how), check in checks:
        try:
            if folder is None:
                raise Skip(f"no folder given ({how})")
            print(f"PASS {name}: {check(Path(folder).expanduser())}")
        except Skip as why:
            print(f"SKIP {name}: {why}")
        except Failed as what:
            failed += 1
            print(f"FAIL {name}: {what}")
        except Exception as exc:  # noqa: BLE001 - a check that breaks is reported, the rest run
            failed += 1
            print(f"FAIL {name}: {type(exc).__name__}: {exc}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
