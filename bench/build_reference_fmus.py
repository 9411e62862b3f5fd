"""Build the FMI standard's Reference FMUs (FMI 2.0) from a source checkout, and check them.

The Reference FMUs (https://github.com/modelica/Reference-FMUs) are the FMI project's own
examples; ``cosim check`` must pass each (exit 0, recommended findings as warnings). They
are another project's code: nothing of them is committed here. Point this script at a
checkout you made (``git clone https://github.com/modelica/Reference-FMUs``; measured with
v0.0.41), and it configures and builds it with cmake (``-DFMI_VERSION=2``) into a build
folder of your choice, installs the FMUs into ``--out`` and, with ``--check``, runs
``cosim check`` on each and prints one verdict line per FMU.

    python bench/build_reference_fmus.py SRC [--out DIR] [--build DIR] [--check]
    COSIM_REFERENCE_FMUS=DIR pytest tests/test_check.py -m slow -k reference

The slow test ``tests/test_check.py::test_the_reference_fmus_pass_cosim_check`` uses the
FMUs in the folder ``$COSIM_REFERENCE_FMUS`` names (it skips, saying why, without it).
Needs cmake and a C compiler; on Linux x86-64 the FMUs carry ``binaries/linux64``.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

MODELS = ("BouncingBall", "Dahlquist", "Feedthrough", "Resource", "Stair", "VanDerPol")
ENV = "COSIM_REFERENCE_FMUS"


def build(src: Path, out: Path, build_dir: Path) -> list[Path]:
    """cmake configure, build and install the FMI 2.0 Reference FMUs; the FMUs built."""
    if not (src / "CMakeLists.txt").is_file() or not (src / "BouncingBall").is_dir():
        raise SystemExit(f"{src}: not a Reference-FMUs checkout (no CMakeLists.txt and "
                         f"BouncingBall/)")
    cmake = shutil.which("cmake")
    if cmake is None:
        raise SystemExit("cmake is not on PATH")
    out.mkdir(parents=True, exist_ok=True)
    for args in ([cmake, "-S", str(src), "-B", str(build_dir), "-DFMI_VERSION=2",
                  "-DCMAKE_BUILD_TYPE=Release", f"-DCMAKE_INSTALL_PREFIX={out}"],
                 [cmake, "--build", str(build_dir), "--config", "Release"],
                 [cmake, "--install", str(build_dir), "--config", "Release"]):
        print("+", " ".join(args), flush=True)
        if subprocess.run(args).returncode != 0:
            raise SystemExit(f"failed: {' '.join(args)}")
    built = [out / f"{m}.fmu" for m in MODELS if (out / f"{m}.fmu").is_file()]
    missing = sorted(set(MODELS) - {p.stem for p in built})
    if missing:
        raise SystemExit(f"not built: {', '.join(missing)} (in {out})")
    return built


def check(fmus: list[Path]) -> int:
    """``cosim check`` on each FMU: one line each (exit code, verdict, the warnings)."""
    from cosim.check import check_fmu

    worst = 0
    for path in fmus:
        report = check_fmu(path)
        worst = max(worst, report.exit_code)
        warned = ", ".join(f"{r.name} ({r.grade})" for r in report.results
                           if r.status == "warn") or "-"
        print(f"{path.stem}: exit {report.exit_code}, {report.verdict()}; warnings: {warned}")
        for r in report.failed:
            print(f"  FAIL {r.name} ({r.grade}: {r.clause}): {r.summary}")
    return worst


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("src", type=Path, help="a Reference-FMUs source checkout")
    p.add_argument("--out", type=Path, default=REPO / "results" / "reference-fmus",
                   help="where the FMUs go (default results/reference-fmus)")
    p.add_argument("--build", type=Path, default=None,
                   help="the cmake build folder (default OUT/build)")
    p.add_argument("--check", action="store_true", help="then run cosim check on each")
    args = p.parse_args()
    out = args.out.resolve()
    fmus = build(args.src.resolve(), out, (args.build or out / "build").resolve())
    print(f"built {len(fmus)} FMUs in {out}; for the slow test: export {ENV}={out}")
    return check(fmus) if args.check else 0


if __name__ == "__main__":
    sys.exit(main())
