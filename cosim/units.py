"""SI exponents of the unit strings used in the FMUs (for ``UnitDefinitions``).

Syntax: factors joined by ``.``, an optional integer power suffix (``m2``, ``s-1``), at most
one ``/`` whose right side may be parenthesised: ``N.m.s/rad``, ``N/(m.s)``, ``m/s2``.
"""

from __future__ import annotations

import re

BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
DERIVED: dict[str, dict[str, int]] = {
    "N": {"kg": 1, "m": 1, "s": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
    "Ohm": {"kg": 1, "m": 2, "s": -3, "A": -2},
    "H": {"kg": 1, "m": 2, "s": -2, "A": -2},
}
_FACTOR = re.compile(r"^([A-Za-z]+)(-?\d+)?$")


def _factors(text: str, sign: int, acc: dict[str, int]) -> None:
    text = text.strip()
    if text.startswith("(") and text.endswith(")"):
        text = text[1:-1]
    for f in text.split("."):
        if f in ("", "1"):
            continue
        m = _FACTOR.match(f)
        if not m:
            raise ValueError(f"cannot parse unit factor {f!r}")
        name, power = m.group(1), int(m.group(2) or 1)
        if name in BASE:
            parts = {name: 1}
        elif name in DERIVED:
            parts = DERIVED[name]
        else:
            raise ValueError(f"unknown unit {name!r}")
        for k, e in parts.items():
            acc[k] = acc.get(k, 0) + sign * power * e


def unit_exponents(unit: str) -> dict[str, int]:
    """Non-zero SI base exponents of ``unit`` (``{}`` for a dimensionless ``"1"``)."""
    num, _, den = unit.partition("/")
    acc: dict[str, int] = {}
    _factors(num, 1, acc)
    if den:
        _factors(den, -1, acc)
    return {k: e for k, e in acc.items() if e != 0}


def same_dimension(a: str, b: str) -> bool:
    """True when two unit strings have the same SI exponents."""
    return unit_exponents(a) == unit_exponents(b)
