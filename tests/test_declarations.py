"""Kernel declarations and report helpers that every component and scenario relies on."""

import math

import pytest

from components.kernel import Parameter, neumaier_add, resolve_unit
from cosim.engine.units import same_dimension, unit_exponents
from cosim.reporting.report import table


@pytest.mark.parametrize("kind, value, ok", [
    ("real", 0.5, True), ("real", math.nan, False), ("real", math.inf, False),
    ("real", 2.0, False), ("real", -1.0, True), ("integer", 1.0, True),
    ("integer", 0.5, False), ("boolean", 1.0, True), ("boolean", 0.5, False),
    ("real", "abc", False),
])
def test_parameter_problem(kind, value, ok):
    q = Parameter("p", 0.0, "1", "a parameter", min=-1.0, max=1.0, kind=kind)
    problem = q.problem(value)
    assert (problem is None) == ok
    if problem:
        assert "'p'" in problem


def test_units_resolve_and_compare():
    assert resolve_unit("{force}/{position}", {"force": "N", "position": "m"}) == "N/m"
    assert unit_exponents("N/(m.s)") == {"kg": 1, "s": -3}
    assert unit_exponents("N.m.s2/rad") == {"kg": 1, "m": 2, "rad": -1}
    assert same_dimension("N.m", "J") and not same_dimension("N", "N.m")


def test_compensated_sum_keeps_increments_below_one_ulp():
    total, comp = 1.0, 0.0
    for _ in range(1000):
        total, comp = neumaier_add(total, comp, 1e-17)
    assert total == 1.0  # each increment alone is lost in the plain sum
    assert math.isclose(comp, 1e-14, rel_tol=1e-9)  # the compensation carries them


def test_markdown_table_escapes_pipes():
    text = table(["mean |e| [m]", "n"], [("a|b", 3)])
    header, rule, row = text.splitlines()
    assert header.count(" | ") == 1 and rule == "|---|---|"
    assert row == r"| a\|b | 3 |"
