"""Every catalog FMU: a valid FMI 2.0 modelDescription that says what the kernel declares.

These tests read the built FMU files only (no instantiation), so they run in-process.
"""

from __future__ import annotations

import math

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from components.catalog import CATALOG, kernel_of
from components.kernel import resolve_unit
from cosim.build import domain_units
from cosim.engine.units import unit_exponents

SPECS = {s.model_name: s for s in CATALOG}

# SI exponents written out independently of cosim.units, for the units this project uses.
KNOWN_UNITS = {
    "1": {},
    "s": {"s": 1},
    "m": {"m": 1},
    "kg": {"kg": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m.s": {"m": 1, "s": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N/(m.s)": {"kg": 1, "s": -3},
    "1/m": {"m": -1},
    "s/m": {"m": -1, "s": 1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
}
BASE_FIELDS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@pytest.fixture(scope="module", params=sorted(SPECS), ids=str)
def fmu(request, fmu_dir):
    """(spec, kernel class, model description, path) of one catalog FMU."""
    s = SPECS[request.param]
    path = fmu_dir / f"{s.model_name}.fmu"
    return s, kernel_of(s), read_model_description(str(path)), path


def test_fmpy_validation_finds_no_problem(fmu):
    _, _, _, path = fmu
    assert validate_fmu(str(path)) == []


def test_is_cosimulation_fmu_named_after_catalog(fmu):
    s, _, md, _ = fmu
    assert md.fmiVersion == "2.0"
    assert md.modelName == s.model_name
    assert md.coSimulation is not None
    assert md.coSimulation.modelIdentifier == s.model_name


def test_variables_are_the_kernel_declarations(fmu):
    s, k, md, _ = fmu
    by_causality = {}
    for v in md.modelVariables:
        by_causality.setdefault(v.causality, []).append(v.name)
    assert by_causality.get("parameter", []) == [q.name for q in k.parameters]
    assert by_causality.get("input", []) == [i.name for i in k.inputs]
    assert by_causality.get("output", []) == [o.name for o in k.outputs]
    assert set(by_causality) <= {"parameter", "input", "output"}


def test_every_real_has_unit_matching_kernel(fmu):
    s, k, md, _ = fmu
    units = domain_units(k, s.domain)
    declared = {q.name: q.unit for q in k.parameters}
    declared.update({p.name: p.unit for p in k.inputs + k.outputs})
    for v in md.modelVariables:
        if v.type != "Real":
            continue
        assert v.unit, f"{s.model_name}.{v.name} has no unit"
        assert "{" not in v.unit, f"{s.model_name}.{v.name}: unresolved template {v.unit!r}"
        assert v.unit == resolve_unit(declared[v.name], units)


def test_model_and_every_variable_have_descriptions(fmu):
    s, _, md, _ = fmu
    assert md.description and md.description.strip()
    for v in md.modelVariables:
        assert v.description and v.description.strip(), f"{s.model_name}.{v.name}"


def test_parameter_start_and_range_are_the_declared_ones(fmu):
    s, k, md, _ = fmu
    variables = {v.name: v for v in md.modelVariables}
    for q in k.parameters:
        v = variables[q.name]
        assert v.variability == "fixed"
        start = v.start in ("true", "1", True) if v.type == "Boolean" else float(v.start)
        assert start == q.default
        if math.isfinite(q.min):
            assert float(v.min) == q.min
        if math.isfinite(q.max):
            assert float(v.max) == q.max
        assert q.min <= q.default <= q.max, f"default of {q.name} outside its own range"
    for i in k.inputs:
        assert float(variables[i.name].start) == i.start


def test_output_dependencies_equal_kernel_dependencies(fmu):
    s, k, md, _ = fmu
    declared = {}
    for u in md.outputs:
        assert u.dependencies is not None, (
            f"{s.model_name}.{u.variable.name}: no dependencies attribute (means 'all inputs')")
        declared[u.variable.name] = sorted(d.name for d in u.dependencies)
    expected = {name: sorted(deps) for name, deps in k.dependencies().items()}
    assert declared == expected
    # every dependency is an input of this FMU
    inputs = {i.name for i in k.inputs}
    assert all(set(d) <= inputs for d in declared.values())


def test_initial_unknowns_cover_every_output(fmu):
    s, k, md, _ = fmu
    initial = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    assert set(initial) == {o.name for o in k.outputs}
    for o in k.outputs:
        assert set(o.depends_on) <= initial[o.name]


def test_state_capabilities(fmu):
    _, _, md, _ = fmu
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate is True
    assert cs.canSerializeFMUstate is True
    assert cs.canHandleVariableCommunicationStepSize is True


def test_default_experiment(fmu):
    _, k, md, _ = fmu
    de = md.defaultExperiment
    assert de is not None
    assert float(de.startTime) == 0.0
    assert float(de.stopTime) == k.default_stop
    assert float(de.stepSize) == k.default_step
    assert 0.0 < float(de.stepSize) <= k.max_step


def test_units_defined_in_unit_definitions(fmu):
    s, _, md, _ = fmu
    defined = {u.name: u for u in md.unitDefinitions}
    used = {v.unit for v in md.modelVariables if v.type == "Real"}
    assert used <= set(defined), f"undefined units: {sorted(used - set(defined))}"
    for name, u in defined.items():
        exps = {f: getattr(u.baseUnit, f) for f in BASE_FIELDS} if u.baseUnit else {}
        exps = {f: e for f, e in exps.items() if e}
        assert exps == unit_exponents(name), f"BaseUnit of {name!r}"
        if name in KNOWN_UNITS:
            assert exps == KNOWN_UNITS[name], f"BaseUnit of {name!r} is not SI-correct"
        if u.baseUnit is not None:
            assert u.baseUnit.factor == 1.0 and u.baseUnit.offset == 0.0
