"""The misuse matrix's counts over every FMU of a folder (``cosim.check.misuse``).

    python -m cosim.check.matrix FMU_DIR

Each case of each Co-Simulation FMU in its own child process; the donor of the foreign-state
cases is the folder's UnitMass (StepTranslational for UnitMass itself). It needs nothing but
fmpy and the FMUs, so it also measures FMUs built by older versions of the project.
"""

from __future__ import annotations

import sys
from collections import Counter
from collections.abc import Callable
from pathlib import Path

from .fmu import FmuInfo
from .isolation import Task, run_tasks
from .misuse import CASES, VERDICTS, NotApplicable, run_case
from .results import Verdict
from .runner import open_fmu


def main(argv: list[str]) -> int:
    """Counts of every verdict per case over the FMUs of a folder (one child per case)."""
    fmu_dir = Path(argv[0])
    counts: dict[str, Counter[str]] = {name: Counter() for name in CASES}
    paths = sorted(fmu_dir.glob("*.fmu"))
    for path in paths:
        donor = path.with_name("UnitMass.fmu" if path.stem != "UnitMass"
                               else "StepTranslational.fmu")
        with open_fmu(path) as info, open_fmu(donor) as donor_info:
            if not info.cs:
                continue
            tasks = [Task(name, "fmi", _outcome_task(info, donor_info, name))
                     for name in CASES]
            results, _ = run_tasks(tasks, timeout=60.0, share=False)
        for r in results:
            if r.status != "skip":
                counts[r.name][r.data.get("verdict", "crash")] += 1
    total: Counter[str] = sum(counts.values(), Counter())
    print(f"misuse matrix over {len(paths)} FMUs in {fmu_dir}")
    print("| case | " + " | ".join(VERDICTS) + " |")
    print("|---|" + "---|" * len(VERDICTS))
    for name, c in counts.items():
        print(f"| {name} | " + " | ".join(str(c[v]) for v in VERDICTS) + " |")
    print("| **all** | " + " | ".join(str(total[v]) for v in VERDICTS) + " |")
    return 0


def _outcome_task(info: FmuInfo, donor: FmuInfo, name: str) -> Callable[[], Verdict]:
    def run() -> Verdict:
        try:
            o = run_case(info, donor, name)
        except NotApplicable as exc:
            return Verdict("skip", str(exc))
        return Verdict("pass", o.verdict, data={"verdict": o.verdict})

    return run


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
