"""Units: SI exponents for ``UnitDefinitions``, and the unit rule of a connection.

Syntax (FMI 2.0 and Modelica unit strings): factors joined by ``.``, each an optional SI
prefix, a symbol and an optional integer power (``mm2``, ``s-1``), at most one ``/`` whose
right side may be parenthesised: ``N.m.s/rad``, ``N/(m.s)``, ``m/s2``, ``kN.mm``, ``rev/min``.
A prefix belongs to the symbol before the power (``mm2`` = 1e-6 m2); a symbol is matched
whole before a prefix is tried (``Pa``, ``min``, ``cd`` and ``T`` are units; ``Tm`` is a
terametre, ``nm`` a nanometre, and ``Nm`` is nothing: the newton metre is ``N.m``).

A parsed ``Unit`` says what an FMI 2.0 ``BaseUnit`` says: the exponents of kg, m, s, A, K,
mol, cd, rad and value_SI = factor * value + offset. Units with an offset (``degC``,
``degF``) stand alone, never inside a compound.

The connection rule (``conversion``, ``check_connection``): a connection end without a unit,
or with ``""`` or ``"1"``, connects to anything; two units of the same dimension connect,
the value is converted (target = factor * source); another dimension, or a unit with an
offset meeting another unit, is a ``TopologyError`` naming both. A unit that neither the
FMU's ``UnitDefinitions`` nor this parser knows is reported, not guessed: the caller warns
and leaves the connection out of the check.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from fmpy.model_description import ModelDescription, ModelVariable

from ..errors import InputError, TopologyError, UnknownNameError

BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
UNITLESS = ("", "1")

PREFIXES = {
    "Y": 1e24, "Z": 1e21, "E": 1e18, "P": 1e15, "T": 1e12, "G": 1e9, "M": 1e6, "k": 1e3,
    "h": 1e2, "da": 1e1, "d": 1e-1, "c": 1e-2, "m": 1e-3, "u": 1e-6, "\u00b5": 1e-6,
    "\u03bc": 1e-6, "n": 1e-9, "p": 1e-12, "f": 1e-15, "a": 1e-18, "z": 1e-21, "y": 1e-24,
}
# symbol -> (SI exponents, factor); the first group takes SI prefixes (kg does not: g does)
_PREFIXED: dict[str, tuple[dict[str, int], float]] = {
    "m": ({"m": 1}, 1.0), "s": ({"s": 1}, 1.0), "A": ({"A": 1}, 1.0), "K": ({"K": 1}, 1.0),
    "mol": ({"mol": 1}, 1.0), "cd": ({"cd": 1}, 1.0), "rad": ({"rad": 1}, 1.0),
    "g": ({"kg": 1}, 1e-3),
    "N": ({"kg": 1, "m": 1, "s": -2}, 1.0),
    "Pa": ({"kg": 1, "m": -1, "s": -2}, 1.0),
    "J": ({"kg": 1, "m": 2, "s": -2}, 1.0),
    "W": ({"kg": 1, "m": 2, "s": -3}, 1.0),
    "V": ({"kg": 1, "m": 2, "s": -3, "A": -1}, 1.0),
    "Ohm": ({"kg": 1, "m": 2, "s": -3, "A": -2}, 1.0),
    "H": ({"kg": 1, "m": 2, "s": -2, "A": -2}, 1.0),
    "C": ({"A": 1, "s": 1}, 1.0),
    "Hz": ({"s": -1}, 1.0),
    "F": ({"kg": -1, "m": -2, "s": 4, "A": 2}, 1.0),
    "S": ({"kg": -1, "m": -2, "s": 3, "A": 2}, 1.0),
    "T": ({"kg": 1, "s": -2, "A": -1}, 1.0),
    "Wb": ({"kg": 1, "m": 2, "s": -2, "A": -1}, 1.0),
    "l": ({"m": 3}, 1e-3), "L": ({"m": 3}, 1e-3),
    "bar": ({"kg": 1, "m": -1, "s": -2}, 1e5),
}
_PLAIN: dict[str, tuple[dict[str, int], float]] = {
    "kg": ({"kg": 1}, 1.0),
    "min": ({"s": 1}, 60.0), "h": ({"s": 1}, 3600.0), "d": ({"s": 1}, 86400.0),
    "deg": ({"rad": 1}, math.pi / 180.0), "rev": ({"rad": 1}, 2.0 * math.pi),
    "rpm": ({"rad": 1, "s": -1}, math.pi / 30.0),
    "%": ({}, 1e-2),
}
# unit -> (factor, offset) onto K
_OFFSET = {"degC": (1.0, 273.15), "degF": (5.0 / 9.0, 459.67 * 5.0 / 9.0),
           "\u00b0C": (1.0, 273.15), "\u00b0F": (5.0 / 9.0, 459.67 * 5.0 / 9.0)}
_FACTOR = re.compile(r"^([^\d\-.()/]+)(-?\d+)?$")


class UnknownUnit(InputError):
    """A unit string this parser cannot read (an unknown symbol, or bad syntax)."""

    def __init__(self, unit: str, why: str) -> None:
        self.unit = unit
        super().__init__(f"unit {unit!r}: {why}")


@dataclass(frozen=True)
class Unit:
    """A unit as FMI 2.0 ``BaseUnit`` describes it: value_SI = factor * value + offset."""

    name: str
    exponents: tuple[int, ...]  # of BASE
    factor: float = 1.0
    offset: float = 0.0

    @property
    def dimension(self) -> dict[str, int]:
        """Non-zero SI base exponents."""
        return {k: e for k, e in zip(BASE, self.exponents) if e != 0}

    @property
    def has_offset(self) -> bool:
        return self.offset != 0.0

    def dimension_text(self) -> str:
        """The dimension as a unit string of base units (``kg.m2.s-2``; ``1`` if none)."""
        return ".".join(f"{k}{e if e != 1 else ''}" for k, e in self.dimension.items()) or "1"


def _symbol(name: str, unit: str) -> tuple[dict[str, int], float]:
    if name in _PLAIN:
        return _PLAIN[name]
    if name in _PREFIXED:
        return _PREFIXED[name]
    for n in (2, 1):
        prefix, rest = name[:n], name[n:]
        if prefix in PREFIXES and rest in _PREFIXED:
            exps, factor = _PREFIXED[rest]
            return exps, PREFIXES[prefix] * factor
    if name in _OFFSET:
        raise UnknownUnit(unit, f"{name!r} has an offset and cannot be part of a compound unit")
    raise UnknownUnit(unit, f"unknown symbol {name!r}")


def _factors(text: str, sign: int, acc: dict[str, int], unit: str) -> float:
    text = text.strip()
    if text.startswith("(") and text.endswith(")"):
        text = text[1:-1]
    factor = 1.0
    for f in text.split("."):
        if f in UNITLESS:
            continue
        m = _FACTOR.match(f)
        if not m:
            raise UnknownUnit(unit, f"cannot parse factor {f!r}")
        exps, scale = _symbol(m.group(1), unit)
        power = sign * int(m.group(2) or 1)
        for k, e in exps.items():
            acc[k] = acc.get(k, 0) + power * e
        factor *= scale**power
    return factor


def _parse(unit: str) -> tuple[dict[str, int], float, float]:
    """Exponents (in the order they appear, zeros dropped), factor and offset."""
    text = unit.strip()
    if text in _OFFSET:
        return {"K": 1}, *_OFFSET[text]
    num, _, den = text.partition("/")
    if "/" in den:
        raise UnknownUnit(unit, "more than one '/'")
    acc: dict[str, int] = {}
    factor = _factors(num, 1, acc, unit)
    if den:
        factor *= _factors(den, -1, acc, unit)
    return {k: e for k, e in acc.items() if e != 0}, factor, 0.0


def parse_unit(unit: str) -> Unit:
    """The exponents, factor and offset of a unit string; raises ``UnknownUnit``."""
    exps, factor, offset = _parse(unit)
    return Unit(unit, tuple(exps.get(k, 0) for k in BASE), factor, offset)


def unit_exponents(unit: str) -> dict[str, int]:
    """Non-zero SI base exponents of a coherent SI unit (``{}`` for ``"1"``) in the order
    they appear, as written into ``UnitDefinitions``; a unit with a factor or an offset is
    an ``UnknownUnit`` here (its ``BaseUnit`` would need them: see ``parse_unit``)."""
    exps, factor, offset = _parse(unit)
    if factor != 1.0 or offset != 0.0:
        raise UnknownUnit(unit, f"not coherent SI (factor {factor!r}, offset {offset!r})")
    return exps


def same_dimension(a: str, b: str) -> bool:
    """True when two coherent SI unit strings have the same SI exponents."""
    return unit_exponents(a) == unit_exponents(b)


# --- units of FMU variables -------------------------------------------------------------------
def unit_name(variable: ModelVariable) -> str | None:
    """The unit string of a variable: its ``unit``, else its declared type's, else None."""
    if variable.unit is not None:
        return str(variable.unit)
    if variable.declaredType is not None and variable.declaredType.unit is not None:
        return str(variable.declaredType.unit)
    return None


def resolve_unit(md: ModelDescription, variable: ModelVariable | str) -> Unit | None:
    """The unit of ``variable`` of the FMU described by ``md``; None when it has none.

    The unit string comes from the variable's ``unit``, else its ``declaredType``
    (``TypeDefinitions``, e.g. ``Modelica.Units.SI.Inertia`` with unit ``kg.m2``); its
    meaning from the FMU's ``UnitDefinitions`` (``BaseUnit`` exponents, factor, offset)
    where it defines it, else from ``parse_unit`` (which raises ``UnknownUnit``).
    """
    if isinstance(variable, str):
        found = [v for v in md.modelVariables if v.name == variable]
        if not found:
            raise UnknownNameError(f"{md.modelName} has no variable {variable!r}")
        variable = found[0]
    name = unit_name(variable)
    if name is None or name.strip() in UNITLESS:
        return None
    for definition in md.unitDefinitions:
        if definition.name == name and definition.baseUnit is not None:
            b = definition.baseUnit
            return Unit(name, tuple(int(getattr(b, k)) for k in BASE), float(b.factor),
                        float(b.offset))
    return parse_unit(name)


# --- the unit rule of a connection ------------------------------------------------------------
@dataclass(frozen=True)
class Conversion:
    """target = factor * source + offset."""

    factor: float = 1.0
    offset: float = 0.0

    def __call__(self, value: float) -> float:
        return self.factor * value + self.offset

    @property
    def identity(self) -> bool:
        return self.factor == 1.0 and self.offset == 0.0


IDENTITY = Conversion()


def conversion(source: Unit | None, target: Unit | None, what: str = "") -> Conversion:
    """How a value in unit ``source`` becomes one in unit ``target`` (None: unitless).

    Unitless on either side, or the same unit: identity. The same dimension: the factor
    source.factor / target.factor. Another dimension, or an offset unit meeting another
    unit: ``TopologyError`` naming both (``what`` prefixes the message, e.g. the
    connection).
    """
    if source is None or target is None:
        return IDENTITY
    if source.name == target.name or (source.exponents, source.factor, source.offset) == (
            target.exponents, target.factor, target.offset):
        return IDENTITY
    prefix = f"{what}: " if what else ""
    for u in (source, target):
        if u.has_offset:
            raise TopologyError(
                f"{prefix}unit {source.name!r} cannot be connected to unit {target.name!r}: "
                f"{u.name!r} has an offset ({u.offset!r} K), so only the same unit connects")
    if source.exponents != target.exponents:
        hint = ""
        if source.exponents[:-1] == target.exponents[:-1]:
            hint = " (they differ only in rad)"
        raise TopologyError(
            f"{prefix}unit {source.name!r} ({source.dimension_text()}) does not match unit "
            f"{target.name!r} ({target.dimension_text()}){hint}")
    return Conversion(source.factor / target.factor)


@dataclass(frozen=True)
class UnitCheck:
    """The unit rule applied to one connection: the conversion to apply, or the unknown
    units that kept the connection out of the check (``conversion`` is then identity)."""

    conversion: Conversion
    unknown: tuple[str, ...] = ()

    @property
    def checked(self) -> bool:
        return not self.unknown


def check_connection(source_md: ModelDescription, source: ModelVariable | str,
                     target_md: ModelDescription, target: ModelVariable | str,
                     what: str = "") -> UnitCheck:
    """The unit rule for ``source`` (of the FMU ``source_md``) feeding ``target``.

    Raises ``TopologyError`` for a dimension mismatch or an offset unit; a unit known
    neither to its FMU's ``UnitDefinitions`` nor to ``parse_unit`` gives an unchecked
    ``UnitCheck`` naming it (unless the other end is unitless, or has the same unit
    string: then nothing is needed).
    """
    s = _resolved(source_md, source)
    t = _resolved(target_md, target)
    if s is None or t is None:
        return UnitCheck(IDENTITY)
    if isinstance(s, str) or isinstance(t, str):
        if (s if isinstance(s, str) else s.name) == (t if isinstance(t, str) else t.name):
            return UnitCheck(IDENTITY)
        return UnitCheck(IDENTITY, tuple(u for u in (s, t) if isinstance(u, str)))
    return UnitCheck(conversion(s, t, what))


def _resolved(md: ModelDescription, variable: ModelVariable | str) -> Unit | str | None:
    """``resolve_unit``, with an unknown unit given by its name."""
    try:
        return resolve_unit(md, variable)
    except UnknownUnit as exc:
        return exc.unit
