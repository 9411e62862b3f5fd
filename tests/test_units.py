"""Units by definition (``cosim/engine/units.py``): prefixes and scaled units, units resolved from
an FMU's declared types and ``UnitDefinitions``, and the rule of a connection (conversion,
dimension mismatch, offset units, unitless, unknown)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.model_description import ModelDescription

from cosim.engine.units import (
    BASE,
    IDENTITY,
    UnknownUnit,
    check_connection,
    conversion,
    parse_unit,
    resolve_unit,
    same_dimension,
    unit_exponents,
)
from cosim.errors import TopologyError

C_FMU = Path(__file__).resolve().parent / "c_fmu"


def factor(source: str, target: str) -> float:
    return conversion(parse_unit(source), parse_unit(target)).factor


@pytest.mark.parametrize("source, target, expected", [
    ("mm", "m", 1e-3), ("m", "mm", 1e3), ("km", "m", 1e3), ("um", "m", 1e-6),
    ("\u00b5m", "m", 1e-6), ("nm", "m", 1e-9), ("mm2", "m2", 1e-6), ("ms", "s", 1e-3),
    ("min", "s", 60.0), ("km/h", "m/s", 1 / 3.6), ("mrad", "rad", 1e-3),
    ("N.mm", "N.m", 1e-3), ("kN", "N", 1e3), ("daN", "N", 10.0), ("MPa", "Pa", 1e6),
    ("bar", "Pa", 1e5), ("mbar", "Pa", 100.0), ("mL", "m3", 1e-6), ("g", "kg", 1e-3),
    ("deg", "rad", math.pi / 180), ("rad", "deg", 180 / math.pi),
    ("rpm", "rad/s", 2 * math.pi / 60), ("rev/min", "rad/s", 2 * math.pi / 60),
    ("deg/s", "rpm", 1 / 6), ("mN.m", "N.mm", 1.0), ("kN.mm", "N.m", 1.0),
    ("N.m", "J", 1.0),
])
def test_scaled_units_convert_by_their_factors(source, target, expected):
    assert factor(source, target) == pytest.approx(expected, rel=4e-16)


def test_the_same_unit_or_the_same_definition_converts_by_exactly_one():
    assert conversion(parse_unit("N.m"), parse_unit("J")) is IDENTITY
    assert conversion(parse_unit("kN.mm"), parse_unit("N.m")) is IDENTITY
    assert conversion(parse_unit("mm"), parse_unit("mm")) is IDENTITY
    assert conversion(parse_unit("mm"), parse_unit("m"))(2500.0) == 2.5


@pytest.mark.parametrize("unit, dimension, scale", [
    ("N/(m.s)", {"kg": 1, "s": -3}, 1.0), ("N.m.s2/rad", {"kg": 1, "m": 2, "rad": -1}, 1.0),
    ("Hz", {"s": -1}, 1.0), ("mA", {"A": 1}, 1e-3), ("kOhm", {"kg": 1, "m": 2, "s": -3, "A": -2},
                                                       1e3),
    ("cd", {"cd": 1}, 1.0), ("mmol", {"mol": 1}, 1e-3), ("Tm", {"m": 1}, 1e12),
    ("T", {"kg": 1, "s": -2, "A": -1}, 1.0), ("%", {}, 1e-2), ("1/s", {"s": -1}, 1.0),
    ("1", {}, 1.0), ("h", {"s": 1}, 3600.0), ("hPa", {"kg": 1, "m": -1, "s": -2}, 100.0),
])
def test_parse_gives_exponents_and_factor(unit, dimension, scale):
    u = parse_unit(unit)
    assert u.dimension == dimension and not u.has_offset
    assert u.factor == pytest.approx(scale, rel=1e-15)
    assert len(u.exponents) == len(BASE)


def test_unit_exponents_and_same_dimension_keep_their_contract():
    """The existing callers (UnitDefinitions in cosim/build/__init__.py, SSD units in cosim/ssp.py,
    the system check) get what they got: exponents in the order they appear, coherent SI
    only."""
    assert list(unit_exponents("rad/s2").items()) == [("rad", 1), ("s", -2)]
    assert list(unit_exponents("m3/(s.Pa)").items()) == [("m", 4), ("s", 1), ("kg", -1)]
    assert unit_exponents("1") == {} and unit_exponents("") == {}
    assert same_dimension("N.m", "J") and not same_dimension("N", "N.m")
    for scaled in ("mm", "deg", "degC"):
        with pytest.raises(ValueError, match="not coherent SI"):
            unit_exponents(scaled)


def test_offset_units_are_recognised_and_refused_unless_identical():
    c, f = parse_unit("degC"), parse_unit("degF")
    assert c.dimension == {"K": 1} and c.factor == 1.0 and c.offset == 273.15
    assert f.factor == pytest.approx(5 / 9) and f.offset == pytest.approx(255.3722222222222)
    assert f.factor * 32.0 + f.offset == pytest.approx(273.15, rel=1e-15)  # 32 degF = 0 degC
    assert conversion(c, parse_unit("degC")) is IDENTITY
    for other in ("K", "degF"):
        with pytest.raises(TopologyError, match=r"unit 'degC' cannot be connected to unit "
                                                rf"'{other}'.*offset"):
            conversion(c, parse_unit(other))
    with pytest.raises(TopologyError, match="'degF' has an offset"):
        conversion(parse_unit("K"), f)
    with pytest.raises(UnknownUnit, match="offset"):
        parse_unit("degC/s")


def test_another_dimension_is_an_error_naming_both_units():
    with pytest.raises(TopologyError, match=r"a.F -> b.u: unit 'N' \(kg.m.s-2\) does not "
                                            r"match unit 'N.m' \(kg.m2.s-2\)$"):
        conversion(parse_unit("N"), parse_unit("N.m"), "a.F -> b.u")
    with pytest.raises(TopologyError, match=r"differ only in rad"):
        conversion(parse_unit("rad/s"), parse_unit("Hz"))


@pytest.mark.parametrize("text", ["Nm", "furlong", "m/s/s", "m^2", "kkg", "mdeg", "N.m-x"])
def test_a_unit_nobody_knows_is_unknown_never_guessed(text):
    with pytest.raises(UnknownUnit) as info:
        parse_unit(text)
    assert info.value.unit == text


# --- units of FMU variables ---------------------------------------------------------------
DESCRIPTION = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Foreign" guid="{{0}}"
  numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Foreign"/>
  <UnitDefinitions>
    <Unit name="mm"><BaseUnit m="1" factor="0.001"/></Unit>
    <Unit name="Nm"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="inch"><BaseUnit m="1" factor="0.0254"/></Unit>
    <Unit name="Celsius"><BaseUnit K="1" offset="273.15"/></Unit>
    <Unit name="1"/>
    <!-- named without a BaseUnit (allowed): the parser reads them, or nobody can -->
    <Unit name="N.m"/><Unit name="m"/><Unit name="km/h"/><Unit name="furlong"/>
    <Unit name="kNm"/>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Length"><Real quantity="Length" unit="mm"/></SimpleType>
  </TypeDefinitions>
  <ModelVariables>
{variables}
  </ModelVariables>
  <ModelStructure>
    <Outputs>{outputs}</Outputs>
  </ModelStructure>
</fmiModelDescription>
"""
VARIABLES = {  # name: Real attributes
    "x_mm": 'unit="mm"', "x_typed": 'declaredType="Length"', "x_inch": 'unit="inch"',
    "tau_Nm": 'unit="Nm"', "tau": 'unit="N.m"', "x": 'unit="m"', "v_kmh": 'unit="km/h"',
    "T": 'unit="Celsius"', "k": 'unit="1"', "gain": "", "odd": 'unit="furlong"',
    "tau_kNm": 'unit="kNm"',
}


@pytest.fixture(scope="module")
def foreign(tmp_path_factory: pytest.TempPathFactory) -> ModelDescription:
    rows = [f'    <ScalarVariable name="{n}" valueReference="{i}" causality="output">'
            f"<Real {attrs}/></ScalarVariable>" for i, (n, attrs) in enumerate(VARIABLES.items())]
    outputs = "".join(f'<Unknown index="{i + 1}"/>' for i in range(len(VARIABLES)))
    path = tmp_path_factory.mktemp("units") / "modelDescription.xml"
    path.write_text(DESCRIPTION.format(variables="\n".join(rows), outputs=outputs))
    return read_model_description(str(path))


def test_declared_types_resolve_through_type_and_unit_definitions():
    """The C Inertia's description, as a Modelica export writes it: every Real has only a
    declaredType (e.g. J: Modelica.Units.SI.Inertia, unit kg.m2), units in UnitDefinitions."""
    md = read_model_description(str(C_FMU / "Inertia.xml"))
    assert all(v.unit is None for v in md.modelVariables)
    j = resolve_unit(md, "J")
    assert j is not None and j.name == "kg.m2" and j.dimension == {"kg": 1, "m": 2}
    tau, w = resolve_unit(md, "tau"), resolve_unit(md, "w")
    assert tau is not None and tau.dimension == parse_unit("N.m").dimension
    assert w is not None and w.dimension == {"s": -1, "rad": 1}
    assert resolve_unit(md, "mode") is None  # an Integer has no unit
    mass = read_model_description(str(C_FMU / "Mass.xml"))
    with pytest.raises(TopologyError, match=r"^c: unit 'rad' \(rad\) does not match unit 'm'"):
        check_connection(md, "phi", mass, "s", "c")


def test_unit_definitions_give_the_meaning_and_win_over_the_parser(foreign):
    """mm through UnitDefinitions (factor 0.001), directly and through a declared type;
    'Nm', which the parser does not know, is a unit because this FMU defines it; inch is
    known only from its definition; an offset in a definition is an offset unit."""
    mm = resolve_unit(foreign, "x_mm")
    assert mm is not None and mm.factor == 1e-3 and mm.dimension == {"m": 1}
    assert check_connection(foreign, "x_mm", foreign, "x").conversion.factor == 1e-3
    assert check_connection(foreign, "x_typed", foreign, "x").conversion.factor == 1e-3
    inch = check_connection(foreign, "x_inch", foreign, "x_mm")
    assert inch.checked and inch.conversion.factor == pytest.approx(25.4, rel=1e-15)
    assert check_connection(foreign, "tau_Nm", foreign, "tau").conversion is IDENTITY
    with pytest.raises(TopologyError, match=r"'km/h' \(m.s-1\) does not match unit 'mm' "):
        check_connection(foreign, "v_kmh", foreign, "x_mm")  # km/h not defined: parsed
    celsius = resolve_unit(foreign, "T")
    assert celsius is not None and celsius.has_offset and celsius.offset == 273.15
    with pytest.raises(TopologyError, match="'Celsius' has an offset"):
        check_connection(foreign, "T", foreign, "x_mm")


def test_unitless_connects_to_anything(foreign):
    for source, target in (("k", "x_mm"), ("gain", "tau"), ("x", "k"), ("gain", "odd"),
                           ("T", "gain"), ("odd", "k")):
        check = check_connection(foreign, source, foreign, target)
        assert check.conversion is IDENTITY and check.checked, (source, target)


def test_a_unit_unknown_to_the_fmu_and_the_parser_is_reported_and_left_unchecked(foreign):
    check = check_connection(foreign, "odd", foreign, "x")
    assert not check.checked and check.unknown == ("furlong",)
    assert check.conversion is IDENTITY
    check = check_connection(foreign, "tau", foreign, "tau_kNm")  # 'Nm' is defined, 'kNm' not
    assert check.unknown == ("kNm",)
    assert check_connection(foreign, "odd", foreign, "tau_kNm").unknown == ("furlong", "kNm")
    same = check_connection(foreign, "odd", foreign, "odd")  # the same string: no guess needed
    assert same.checked and same.conversion is IDENTITY


def test_the_project_fmus_define_their_units_as_the_parser_reads_them(fmu_dir):
    """Every unit of every built FMU means the same through its UnitDefinitions as through
    the parser (the definitions are written from unit_exponents)."""
    seen = 0
    for path in sorted(fmu_dir.glob("*.fmu")):
        md = read_model_description(str(path))
        for v in md.modelVariables:
            if v.unit in (None, "", "1"):
                continue
            by_definition, parsed = resolve_unit(md, v), parse_unit(v.unit)
            assert by_definition is not None, (path.name, v.name)
            assert by_definition.exponents == parsed.exponents, (path.name, v.name, v.unit)
            assert by_definition.factor == parsed.factor == 1.0
            seen += 1
    assert seen > 100
