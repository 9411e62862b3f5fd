"""Coupling-error study: the observed order of every coupling algorithm against theory.

Each scenario's ``STUDY`` cases run at h0, h0/2, h0/4 (discrete FMUs kept at h0; the order is
the slope between h0/2 and h0/4) against one monolithic reference. On a smooth horizon the
orders must be those of the algorithms (1 for a hold, 2 for linear extrapolation and the
trapezoidal iterative step); on a horizon with a stick-slip switch only the hold's first order
is certain.
"""

from __future__ import annotations

import math

import pytest
from conftest import fast_lane, isolated

from cosim.accuracy.coupling_error import ALGORITHMS, markdown, plot, run_case, write_csv
from cosim.scenarios import SCENARIOS

CASES = [(name, case) for name, m in SCENARIOS.items() for case in getattr(m, "STUDY", ())]
# The fast lane keeps the cheapest case (about 2 s); the others cost 2-20 s each.
FAST_CASES = {"presliding_S1e3"}
ORDER_CASES = fast_lane(CASES, FAST_CASES, key=lambda c: c[1].name)


def test_every_scenario_has_a_smooth_study_case():
    have = {name for name, case in CASES if case.smooth}
    assert have == set(SCENARIOS)


def _orders(case):
    res = run_case(case, refinements=3)
    return {a.key: res.order(a.key) for a in ALGORITHMS}, res


@pytest.mark.parametrize("scenario,case", ORDER_CASES)
def test_observed_orders_match_theory(scenario, case, fmu_dir, tmp_path):
    orders, res = isolated(_orders, case)
    if case.smooth:
        for alg in ALGORITHMS:
            if alg.order is not None:
                assert abs(orders[alg.key] - alg.order) < 0.3, (alg.key, orders, res.rows)
    else:  # a switch inside a step: first order at best, and the hold does reach it
        assert abs(orders["jacobi"] - 1.0) < 0.3, (orders, res.rows)
        for alg in ALGORITHMS:
            if alg.order is not None and math.isfinite(orders[alg.key]):
                assert orders[alg.key] < 1.5, (alg.key, orders)
    if case.smooth:  # the Richardson estimate at h0 (from h0, h0/2, h0/4) against the truth
        first = next(r for r in res.rows if r["algorithm"] == "jacobi")
        assert 0.5 <= first["richardson"] / first["error"] <= 2.0, first
    write_csv(res, tmp_path / "case.csv")
    plot(res, tmp_path / "case.png")
    text = markdown([res], "h0")
    assert (tmp_path / "case.png").stat().st_size > 10_000
    assert case.name in text and "observed" in text
