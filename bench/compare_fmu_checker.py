"""``cosim check`` beside the FMU Compliance Checker (modelica-tools/FMUComplianceChecker).

1. ``--build``: the checker from a pinned source commit, by cmake, into ``--work``:
   FMUComplianceChecker at ``CHECKER_COMMIT`` (the last of the repository, 2023; its release
   2.0.4 of 2017 fetches FMI Library from an SVN server that no longer exists) with FMI
   Library ``FMIL_TAG`` (the tag its CMakeLists pins), unmodified. It needs CMake 3
   (``--cmake``; measured with 3.25.1): CMake 4 no longer offers the old behaviours of
   policies CMP0026 and CMP0046 that FMI Library 2.0.3 and the checker's CMakeLists rely on
   (reading a target's LOCATION, a dependency on a file). ``--checker-repo`` /
   ``--fmil-repo`` take other clones (a local mirror: git's ``insteadOf`` through the
   environment, nothing written to any git config). Nothing of the checker is committed
   here.
2. The comparison: every FMU given (default: the project's catalog FMUs, built if needed,
   and the C test FMUs of ``tests/c_fmu``, built into ``--work``) through both: the checker
   (``fmuCheck.linux64``, its default experiment; the pythonfmu FMUs with the environment
   ``cosim fmu-env`` prints) and ``cosim check``. One row per FMU: the checker's exit code,
   errors and warnings, the required checks ``cosim check`` failed, and whether they
   contradict each other (the checker reports an error and no required check fails, or a
   required check fails and the checker reports no error: listed for review).

    python bench/compare_fmu_checker.py --build --cmake /usr/bin/cmake --work /tmp/fmuchecker
    python bench/compare_fmu_checker.py --checker /tmp/fmuchecker/install/fmuCheck.linux64 \
        [--out results/fmu_checker.md] [FILE.fmu ...]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
for p in (REPO, REPO / "tests"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

CHECKER_REPO = "https://github.com/modelica-tools/FMUComplianceChecker.git"
CHECKER_COMMIT = "c704b98"  # 2023-10-16, master after release 2.0.4
FMIL_REPO = "https://github.com/modelon-community/fmi-library.git"
FMIL_TAG = "2.0.3"  # what that CMakeLists pins (GIT_TAG)
C_FMUS = (("Inertia", None, ()), ("Inertia", ("me",), ()), ("Mass", ("cs",), ()),
          ("EndStop", None, ()), ("Add", None, ()),
          ("Inertia", ("cs",), ("lenient", "once", "positive_step")))


def _run(args: list[str], env: dict[str, str] | None = None, cwd: Path | None = None) -> None:
    print("+", " ".join(args), flush=True)
    if subprocess.run(args, env=env, cwd=cwd).returncode != 0:
        raise SystemExit(f"failed: {' '.join(args)}")


def build_checker(work: Path, checker_repo: str, fmil_repo: str, cmake: str) -> Path:
    """Clone at the pinned commit, configure and build; the path of fmuCheck.linux64."""
    for tool in ("git", cmake, "make"):
        if shutil.which(tool) is None:
            raise SystemExit(f"{tool} is not on PATH")
    version = subprocess.run([cmake, "--version"], capture_output=True, text=True).stdout
    if not re.match(r"cmake version 3\.", version):
        raise SystemExit(f"{cmake} is {version.splitlines()[0] if version else '?'}: the "
                         f"checker's FMI Library 2.0.3 builds with CMake 3 only (--cmake)")
    src, build, install = work / "src", work / "build", work / "install"
    if not src.exists():
        _run(["git", "clone", checker_repo, str(src)])
    _run(["git", "-C", str(src), "checkout", "-q", CHECKER_COMMIT])
    env = dict(os.environ)
    if fmil_repo != FMIL_REPO:
        env.update({"GIT_CONFIG_COUNT": "1", "GIT_CONFIG_KEY_0": f"url.{fmil_repo}.insteadOf",
                    "GIT_CONFIG_VALUE_0": FMIL_REPO})
    build.mkdir(parents=True, exist_ok=True)
    _run([cmake, f"-DFMUCHK_INSTALL_PREFIX={install}", str(src)], env, build)
    _run(["make", "install"], env, build)
    found = sorted(install.rglob("fmuCheck.*"))
    if not found:
        raise SystemExit(f"no fmuCheck.* under {install}")
    return found[0]


@dataclass(frozen=True)
class Row:
    fmu: str
    checker_exit: int
    errors: int
    warnings: int
    first_error: str
    required_failed: tuple[str, ...]
    cosim_exit: int

    @property
    def agree(self) -> str:
        if self.errors and not self.required_failed:
            return "checker error, no required failure: review"
        if self.required_failed and not self.errors:
            return "required failure the checker does not test"
        return "yes"


def run_checker(checker: Path, fmu: Path, env: dict[str, str]) -> tuple[int, int, int, str]:
    """The checker's exit code, errors, warnings and first error line."""
    with tempfile.TemporaryDirectory(prefix="fmuchk_") as tmp:
        log = Path(tmp) / "log.txt"
        p = subprocess.run([str(checker), "-l", "3", "-e", str(log), "-o",
                            str(Path(tmp) / "out.csv"), "-t", tmp, str(fmu)],
                           env=env, capture_output=True, text=True, timeout=600)
        text = log.read_text(errors="replace") if log.exists() else p.stderr
    errors = re.search(r"(\d+) Error\(s\)", text)
    warnings = re.search(r"(\d+) Warning\(s\)", text)
    first = next((line.strip() for line in text.splitlines()
                  if "[ERROR]" in line or "[FATAL]" in line), "")
    return (p.returncode, int(errors.group(1)) if errors else -1,
            int(warnings.group(1)) if warnings else -1, first)


def default_fmus(work: Path) -> list[Path]:
    """The catalog's FMUs (built if needed) and the C test FMUs (built into ``work``)."""
    from c_fmu.build import build_c_fmu, unavailable_reason  # type: ignore[import-not-found]

    from components.catalog import CATALOG
    from cosim import paths
    from cosim.build import build_all

    build_all()
    fmus = [paths.fmu_dir() / f"{s.model_name}.fmu" for s in CATALOG]
    if unavailable_reason() is None:
        for name, interfaces, quirks in C_FMUS:
            fmus.append(build_c_fmu(name, work / "c_fmus", interfaces, quirks=quirks))
    return fmus


def compare(checker: Path, fmus: list[Path]) -> list[Row]:
    from cosim.build.fmu_env import environment
    from cosim.check import check_fmu

    env = {**os.environ, **environment()}
    rows = []
    for fmu in fmus:
        code, errors, warnings, first = run_checker(checker, fmu, env)
        report = check_fmu(fmu)
        required = tuple(r.name for r in report.failed if r.grade == "required")
        rows.append(Row(fmu.name, code, errors, warnings, first, required, report.exit_code))
        print(f"{fmu.name}: checker exit {code}, {errors} errors, {warnings} warnings; "
              f"cosim check exit {report.exit_code}, required failed: "
              f"{', '.join(required) or '-'}", flush=True)
    return rows


def markdown(rows: list[Row], checker: Path) -> str:
    lines = [f"# cosim check beside the FMU Compliance Checker ({CHECKER_COMMIT}, FMIL "
             f"{FMIL_TAG})", "", f"checker: `{checker}`", "",
             "| FMU | checker exit | errors | warnings | first error | cosim check exit | "
             "required failed | agree |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.fmu} | {r.checker_exit} | {r.errors} | {r.warnings} | "
                     f"{r.first_error.replace('|', '/')} | {r.cosim_exit} | "
                     f"{', '.join(r.required_failed) or '-'} | {r.agree} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("fmus", nargs="*", type=Path, help="FMUs (default: catalog and C test FMUs)")
    p.add_argument("--work", type=Path, default=REPO / "results" / "fmu-checker",
                   help="where the checker and the C test FMUs are built")
    p.add_argument("--build", action="store_true", help="build the checker first")
    p.add_argument("--checker", type=Path, default=None, help="a built fmuCheck.linux64")
    p.add_argument("--cmake", default="cmake", help="a CMake 3 (default: cmake on PATH)")
    p.add_argument("--checker-repo", default=CHECKER_REPO)
    p.add_argument("--fmil-repo", default=FMIL_REPO)
    p.add_argument("--out", type=Path, default=REPO / "results" / "fmu_checker.md")
    args = p.parse_args()
    work = args.work.resolve()
    checker = args.checker
    if args.build:
        checker = build_checker(work, args.checker_repo, args.fmil_repo, args.cmake)
    if checker is None:
        raise SystemExit("give --checker PATH or --build")
    rows = compare(checker.resolve(), [f.resolve() for f in args.fmus] or default_fmus(work))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(markdown(rows, checker))
    print(f"wrote {args.out}")
    return 1 if any(r.agree.endswith("review") for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
