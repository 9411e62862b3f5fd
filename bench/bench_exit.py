"""Exits of FMI hosts after using the built FMUs: how many abort.

Two hosts, each started ``--exits`` times as a fresh process (interleaved):

- ``python``: a plain script that runs the presliding loop (4 FMUs) with
  ``cosim.master.simulate`` for 50 ms and returns (a normal interpreter exit);
- ``c``: ``tests/c_host/fmi2_host.c`` built with gcc, running UnitMass for 100 steps under
  the environment of ``cosim fmu-env``, returning from ``main``.

Each runs on the FMUs as ``cosim build`` writes them (export library patched,
``cosim/build/pythonfmu_patch.py``) and, ``--shipped-exits`` times, on the same FMUs with the
library as pythonfmu 0.7.0 ships it, for contrast. An exit is abnormal when its status is not
0 (an abort is -6: glibc's "corrupted double-linked list" and its kin; -11 a segfault).
Whether the unpatched library aborts depends on heap history and load (the use after free
itself is there at every exit; ``tests/test_exit.py`` shows it under valgrind). Each host
instantiates every FMU once: the shipped library also releases a reference to the script's
globals at every instantiation, which the adapter compensates only where the library is
unpatched by design (win64), so a second instantiation would measure that defect instead.

    python bench/bench_exit.py                          # 500 + 500 patched, 100 + 100 shipped
    python bench/bench_exit.py --exits 100 --shipped-exits 0
"""

from __future__ import annotations

import argparse
import collections
import os
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

PYTHON_HOST = """
import dataclasses, sys
from pathlib import Path
from cosim.master import simulate
from cosim.topologies.presliding import presliding_loop
simulate(dataclasses.replace(presliding_loop(), fmu_dir=Path(sys.argv[1])), 0.05, 1e-3)
"""


def shipped_copy(fmu_dir: Path, dest: Path) -> Path:
    """The FMUs of ``fmu_dir`` with pythonfmu's linux64 library as shipped."""
    import pythonfmu

    shipped = (Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64"
               / "libpythonfmu-export.so").read_bytes()
    dest.mkdir(parents=True, exist_ok=True)
    for fmu in fmu_dir.glob("*.fmu"):
        with zipfile.ZipFile(fmu) as zin, \
                zipfile.ZipFile(dest / fmu.name, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                data = zin.read(item.filename)
                zout.writestr(item, shipped if item.filename.startswith("binaries/linux64/")
                              else data)
    return dest


def c_host_command(exe: Path, fmu: Path, where: Path) -> list[str]:
    from fmpy import extract, read_model_description

    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    extract(str(fmu), unzipdir=str(where))
    return [str(exe), str(where / "binaries" / "linux64" / "UnitMass.so"), "UnitMass", md.guid,
            "file://" + str(where / "resources"), "0.001", "100", str(vr["u"]), "2.0",
            str(vr["x"])]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--exits", type=int, default=500, help="exits per host, patched")
    ap.add_argument("--shipped-exits", type=int, default=100,
                    help="exits per host with the library as shipped (0: none)")
    args = ap.parse_args()

    from cosim import tempdirs
    from cosim.build import build_all
    from cosim.build.fmu_env import environment

    build_all(ROOT / "fmus")
    fmu_dir = (ROOT / "fmus").resolve()
    gcc = shutil.which("gcc")
    with tempdirs.private_tempdir("bench") as tmp:
        variants = {"patched": fmu_dir}
        if args.shipped_exits:
            variants["shipped"] = shipped_copy(fmu_dir, tmp / "shipped")
        commands: dict[tuple[str, str], tuple[list[str], dict[str, str]]] = {}
        for lib, d in variants.items():
            commands["python", lib] = ([sys.executable, "-c", PYTHON_HOST, str(d)],
                                       dict(os.environ))
        if gcc:
            exe = tmp / "fmi2_host"
            subprocess.run([gcc, "-O1", "-o", str(exe),
                            str(ROOT / "tests" / "c_host" / "fmi2_host.c"), "-ldl"], check=True)
            for lib, d in variants.items():
                commands["c", lib] = (c_host_command(exe, d / "UnitMass.fmu", tmp / lib),
                                      {**os.environ, **environment()})
        else:
            print("gcc is not installed: C host skipped")
        wanted = {k: args.exits if k[1] == "patched" else args.shipped_exits for k in commands}
        statuses: dict[tuple[str, str], collections.Counter[int]] = {
            k: collections.Counter() for k in commands}
        load0, t0 = os.getloadavg(), time.perf_counter()
        for i in range(max(wanted.values())):
            for key, (cmd, env) in commands.items():  # interleaved
                if i < wanted[key]:
                    run = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True,
                                         timeout=600)
                    statuses[key][run.returncode] += 1
        load1 = os.getloadavg()
    print(f"bench_exit: {time.perf_counter() - t0:.0f} s, load {load0[0]:.2f} -> "
          f"{load1[0]:.2f} (2 cores shared)")
    print("| host | export library | exits | abnormal | exit statuses |")
    print("|---|---|---|---|---|")
    for (host, lib), c in statuses.items():
        bad = sum(n for code, n in c.items() if code != 0)
        detail = ", ".join(f"{code}: {n}" for code, n in sorted(c.items()))
        print(f"| {host} | {lib} | {sum(c.values())} | {bad} | {detail} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
