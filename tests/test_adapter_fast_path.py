"""The adapter's fast path (``components.fmu.KernelSlave``: a value-reference list seen
before) answers a bad call exactly as the checked path does: the same status, the same
error lines, the same refusal of the next step.

Each case runs twice in a fresh process: once after the list was learned by good calls,
once on a fresh instance where the same bad call is the first of its kind.
"""

from __future__ import annotations

import math
import re

import pytest
from conftest import isolated, open_fmu
from fmpy.fmi1 import FMICallException


def _status(call) -> int:
    try:
        call()
    except FMICallException as exc:
        return exc.status
    return 0


def _bad_call(fmu_dir, case: str, learn: bool):
    with open_fmu(fmu_dir, "UnitMass", {"x0": 0.25, "v0": 1.0}) as m:
        u, x = [m.vr["u"]], [m.vr["x"], m.vr["v"]]
        if learn:  # the lists of the bad call, learned by good calls
            for k in range(3):
                m.fmu.setReal(u, [1.0 + k])
                m.fmu.getReal(x)
                assert m.step(0.01 * k, 0.01) == 0
        t = 0.03 if learn else 0.0
        if case == "nan input":
            status = _status(lambda: m.fmu.setReal(u, [math.nan]))
        elif case == "infinite input":
            status = _status(lambda: m.fmu.setReal(u, [-math.inf]))
        elif case == "set an output":
            status = _status(lambda: m.fmu.setReal(x, [0.0, 0.0]))
        elif case == "after terminate":
            m.fmu.terminate()
            status = _status(lambda: m.fmu.setReal(u, [1.0]))
        else:
            raise AssertionError(case)
        step = m.step(t, 0.01) if case != "after terminate" else None
        # the time in a message is the only thing the two runs may differ in
        return status, step, [re.sub(r"\bt=[0-9.e+-]+", "t=T", e) for e in m.errors()]


@pytest.mark.parametrize("case", [pytest.param("nan input", marks=pytest.mark.slow),
                                  "infinite input", "set an output", "after terminate"])
def test_a_bad_call_after_learned_lists_is_answered_as_on_the_checked_path(fmu_dir, case):
    learned = isolated(_bad_call, fmu_dir, case, True)
    fresh = isolated(_bad_call, fmu_dir, case, False)
    assert learned[0] == fresh[0], (learned, fresh)  # (fmi2OK under pythonfmu 0.7.0: logged)
    assert learned[1] == fresh[1]  # the next step's status
    assert learned[2] == fresh[2] and learned[2], (learned[2], fresh[2])
