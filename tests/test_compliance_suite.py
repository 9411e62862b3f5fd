"""Compliance suite: ``cosim check`` over every FMU in ``components.catalog.CATALOG``.

The cases are ``cosim.check``'s (the same code as the ``cosim check`` command and
``bench/compliance_report.py``), each in a forked child: fmpy's validation, units and
descriptions, the lifecycle, declared against measured direct dependencies (inputs perturbed
after setReal, before doStep, at several operating points and after some steps), two
instances in one process, reset, get/set/serialize state, variable steps, a step of 0, a
step above the declared maximum, each parameter at and beyond its declared bounds, NaN and
inf inputs, the misuse matrix, and the contract the FMU declares or whose ports it has
(ports, causality, unit dimensions; friction: zero at rest, finite, bounded, passive, odd; a
plant's linear model; a controller's error; a source's signal). In every case: no Fatal, no
OK step with a non-finite output, and a refused step changes no output.

Beyond the verdicts, these tests hold the project's FMUs to what they do more precisely than
the check requires of any FMU: refusals by fmi2Discard at the step (not at the set),
messages naming the variable quoted, the misuse floor itself (pythonfmu 0.7.0 cannot return
fmi2Error), and the model descriptions declaring exactly the kernels' dependencies, largest
step and contract. One FMU of each contract kind (and one of none) runs in the quick lane;
the rest are marked slow.
"""

from __future__ import annotations

import math
from collections import Counter

import pytest
from conftest import DISCARD, OK, fast_lane

from components.catalog import CATALOG, kernel_of
from cosim.check.declarations import Declaration
from cosim.check.fmu import read_fmu
from cosim.check.misuse import CASES

KERNELS = {s.model_name: kernel_of(s) for s in CATALOG}
QUICK = {"UnitMass", "LuGreTranslational", "PIDTranslational", "StepTranslational",
         "CurrentAmplifier"}
MODELS = fast_lane(sorted(KERNELS), QUICK)
# the kind each FMU is held to: declared by its kernel, else inferred from its ports
CONTROLLERS = {"PIDTranslational", "PIDAngularVelocity", "SampledPIDAngleToSpeed", "PTOS",
               "BangBangCompensator"}
SOURCES = {"StepTranslational", "StepRotational", "SquareWaveTranslational",
           "SignalGeneratorAngle", "SignalGeneratorAngularVelocity"}


def expected_kind(model: str) -> str | None:
    k = KERNELS[model]
    if k.contract is not None:
        return k.contract.kind
    return "controller" if model in CONTROLLERS else "source" if model in SOURCES else None


def test_every_kind_of_contract_is_in_the_quick_lane():
    assert {expected_kind(m) for m in QUICK} == {"friction", "plant", "controller", "source",
                                                 None}


@pytest.mark.parametrize("model", MODELS)
def test_the_fmu_passes_cosim_check(model, catalog_check):
    report = catalog_check(model)
    assert report.ok, report.markdown()
    assert report.contract == expected_kind(model), report.contract_how
    skipped = {r.name for r in report.results if r.status == "skip"}
    allowed = {"misuse.get_real_on_non_real", "misuse.set_real_fixed_parameter_after_init",
               "fmi.parameter-bounds", "fmi.non-finite-inputs", "friction.bounded",
               "plant.linear-model", "controller.error"}
    assert skipped <= allowed, skipped


@pytest.mark.parametrize("model", MODELS)
def test_the_model_description_declares_what_the_kernel_does(model, fmu_dir):
    """Direct dependencies, largest step and contract as the kernel states them (read
    without loading the FMU)."""
    info = read_fmu(fmu_dir / f"{model}.fmu")
    k = KERNELS[model]
    assert info.declared_dependencies() == {o: sorted(d) for o, d in k.dependencies().items()}
    assert info.declaration == Declaration(k.max_step, k.contract)


@pytest.mark.parametrize("model", MODELS)
def test_refusals_are_discards_at_the_step_naming_the_variable(model, catalog_check):
    """This project's FMUs accept the bad value at the set and refuse the next doStep
    (pythonfmu callbacks cannot return fmi2Error); the first error log names it quoted."""
    report = catalog_check(model)
    k = KERNELS[model]
    bad = report["fmi.non-finite-inputs"]
    if not k.inputs:
        assert bad.status == "skip"
    for o in bad.data.get("outcomes", []):
        assert o["set"] == OK and o["status"] == DISCARD, o
        assert repr(o["input"]) in o["errors"][0], o
    bounds = report["fmi.parameter-bounds"]
    expected = Counter()
    for q in k.parameters:
        for b in (q.min, q.max):
            if math.isfinite(b):
                expected[q.name, "at"] += 1
                expected[q.name, "beyond"] += q.kind != "boolean"
        expected[q.name, "nan"] += 2 * (q.kind == "real")
    assert Counter((o["name"], o["kind"]) for o in bounds.data.get("outcomes", [])) == \
        +expected
    for o in bounds.data.get("outcomes", []):
        assert o["init"] == OK, o
        if o["kind"] != "at":
            assert o["statuses"][0] == DISCARD and repr(o["name"]) in o["errors"][0], o
    top = report["fmi.max-step"].data
    assert top["declared"] == k.max_step and top["status"] == DISCARD and top["retry"] == OK
    assert len(top["errors"]) == 1 and "declared maximum" in top["errors"][0]
    first = report["misuse.do_step_before_initialization"].data
    assert first["status"] == DISCARD and "before initialization" in first["message"]
    assert report["fmi.zero-step"].data["errors"] == []


@pytest.mark.parametrize("model", MODELS)
def test_every_misuse_reaches_the_floor(model, catalog_check):
    """The floor under pythonfmu 0.7.0 (docs/contracts.md): OK (a refused doStep Discard),
    an error-status log naming the call and the variable or value reference, and the next
    doStep refused with Discard."""
    report = catalog_check(model)
    ran = {name for name in CASES if report[f"misuse.{name}"].status != "skip"}
    assert ran >= set(CASES) - {"get_real_on_non_real", "set_real_fixed_parameter_after_init"}
    below = [(name, report[f"misuse.{name}"].data) for name in ran
             if report[f"misuse.{name}"].data["verdict"] != "floor"]
    assert not below, below
