"""``cosim check`` (``cosim.check.check_fmu``) on FMUs of another tool and on broken FMUs.

- every check's grade (required with its FMI 2.0 section, recommended, contract): a failed
  recommended check is a warning on another tool's FMU and a failure with ``strict``; the
  C test FMU with the quirks of other tools' FMUs (one instance per process, h = 0 refused,
  NaN accepted) exits 0 with warnings only; start values set before every check; every FMU
  message formatted with its printf arguments (checker and master, CS and ME);
- the C test FMUs (hand-written C, "another tool") pass the FMI level, and the C inertia and
  mass pass the plant contract with their sign mapped (the Modelica flange convention,
  ``--map F=-tau_load``); without the sign the plant's linear model fails, and only it;
  the Model Exchange only inertia is checked at the FMI level, the checks that need
  fmi2DoStep skipped with the reason;
- deliberately broken FMUs, made here by rewriting a project FMU's model description or the
  Python inside it: a wrong dependency declaration, an active (energy-producing) friction, a
  state that does not restore, an FMU that segfaults in fmi2DoStep, one that hangs. Each
  fails exactly the check that names its defect, and every other check still runs;
- the real command (``python -m cosim.cli check``): exit 0, 1 and 2, the JUnit file;
- the expressions of declarations and ``--bound``; the same verdicts with every check in a
  process of its own as with shared processes.

The catalog's own FMUs are checked in ``tests/test_compliance_suite.py``.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import re
import subprocess
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest
from c_fmu.build import build_c_fmu, unavailable_reason
from fmpy import read_model_description

from cosim.check import CONTRACTS, KINDS, check_fmu
from cosim.check.expressions import Expression, ExpressionError
from cosim.check.fmi_checks import _perturbations
from cosim.check.fmu import read_fmu
from cosim.check.grades import GRADES, grade_of
from cosim.engine.execution import Slave, unzipped
from cosim.engine.model_exchange import MESlave
from cosim.errors import FMUCallError, OptionError

REPO = Path(__file__).resolve().parent.parent
C_REASON = unavailable_reason()
needs_c = pytest.mark.skipif(C_REASON is not None, reason=f"C test FMUs: {C_REASON}")
INERTIA_AS_PLANT = ["u=tau", "F=-tau_load", "x=phi", "v=w", "m=J"]
EXAMPLES = 20  # hypothesis examples of the passivity check here (the default is 100)


@pytest.fixture(scope="module")
def c_fmus(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if C_REASON is not None:
        pytest.skip(f"C test FMUs: {C_REASON}")
    d = tmp_path_factory.mktemp("check_c")
    build_c_fmu("Inertia", d)
    build_c_fmu("Inertia", d, ("me",))
    build_c_fmu("Mass", d, ("cs",))
    build_c_fmu("Mass", d, ("cs",), can_get_set_state=False)
    build_c_fmu("Inertia", d, ("cs",), quirks=("lenient", "once", "positive_step"))
    return d


def failed(report) -> set[str]:
    return {r.name for r in report.failed}


# an FMU message with a printf placeholder left in it (not formatted by the host's logger)
PLACEHOLDER = re.compile(r"%[-+ #0]*(\d+|\*)?(\.\d+)?(hh|h|ll|l|z|j|t|L)?[diouxXeEfgGcsp]")


def messages(report) -> list[str]:
    """Every FMU log message the report quotes (summaries, details, data)."""
    out = []
    for r in report.results:
        out += [r.summary, *r.details, str(r.data)]
    return out


# --- grades ---------------------------------------------------------------------------------
def test_every_check_has_a_grade_and_required_ones_cite_fmi_2_0(fmu_dir):
    report = check_fmu(fmu_dir / "UnitMass.fmu", only=["fmi.metadata", "fmi.lifecycle"])
    assert [(r.name, r.grade) for r in report.results] == [
        ("fmi.metadata", "recommended"), ("fmi.lifecycle", "required")]
    for name in ("fmi.validate", "fmi.dependencies", "fmi.state", "fmi.reset",
                 "fmi.two-instances", "fmi.variable-steps", "fmi.lifecycle"):
        g = grade_of(name)
        assert g.grade == "required" and re.search(r"FMI 2\.0 \d\.\d", g.clause), (name, g)
    assert grade_of("fmi.zero-step").clause.startswith("FMI 2.0 4.2.2")  # fmi2DoStep
    for name in ("fmi.non-finite-inputs", "fmi.parameter-bounds", "fmi.max-step",
                 "misuse.do_step_before_initialization"):
        assert grade_of(name).grade == "recommended"
    assert {grade_of(n).grade for n in ("friction.passive", "plant.linear-model",
                                        "contract.ports")} == {"contract"}
    assert set(GRADES) == {"required", "recommended", "contract"}


@needs_c
def test_other_tools_quirks_are_no_failures_and_recommended_findings_warn(c_fmus):
    """One instance per process (each check, and each instance of a check, in a process of
    its own), a step of 0 refused as FMI 2.0 allows, NaN accepted (recommended: a warning,
    a failure with strict)."""
    fmu = c_fmus / "Inertia_cs_lenient_once_positive_step.fmu"
    report = check_fmu(fmu, only=["fmi.lifecycle", "fmi.reset", "fmi.two-instances",
                                  "fmi.zero-step", "fmi.non-finite-inputs",
                                  "fmi.parameter-bounds"])
    assert report.exit_code == 0, report.markdown()
    assert report["fmi.two-instances"].status == "skip"
    for name in ("fmi.lifecycle", "fmi.reset"):
        assert report[name].status == "pass", (name, report[name].summary)
    zero = report["fmi.zero-step"]
    assert zero.status == "pass" and "refused with fmi2Error" in zero.summary
    assert "must be > 0 but was 0." in zero.summary  # formatted from "%g"
    warned = {r.name for r in report.results if r.status == "warn"}
    assert warned == {"fmi.non-finite-inputs", "fmi.parameter-bounds"}
    assert "a failure with --strict" in report["fmi.non-finite-inputs"].details[0]
    strict = check_fmu(fmu, strict=True, only=["fmi.non-finite-inputs", "fmi.zero-step"])
    assert failed(strict) == {"fmi.non-finite-inputs"} and strict.exit_code == 1
    assert "| fmi.non-finite-inputs | fmi | **fail** | recommended |" in strict.markdown()


@needs_c
@pytest.mark.slow
def test_other_tools_quirks_pass_the_whole_check(c_fmus):
    report = check_fmu(c_fmus / "Inertia_cs_lenient_once_positive_step.fmu")
    assert report.exit_code == 0, report.markdown()
    for name in ("fmi.state", "fmi.variable-steps", "fmi.dependencies"):
        assert report[name].status in ("pass", "warn"), (name, report[name].summary)
    warned = {r.name for r in report.results if r.status == "warn"}
    assert all(report[n].grade == "recommended" for n in warned - {"fmi.dependencies"})


@needs_c
def test_start_values_are_set_before_every_check(c_fmus):
    fmu = c_fmus / "Mass_cs_nostate.fmu"
    only = ["fmi.lifecycle", "plant.linear-model"]
    mapping = ["u=f", "F=-f_load", "x=s", "m=m"]
    heavy = check_fmu(fmu, mapping=mapping, only=only, start_values={"m": 4.0, "f": 0.5})
    assert heavy.ok, heavy.markdown()
    assert heavy["plant.linear-model"].status == "pass"
    # mode 1: one explicit Euler step per communication step, no longer the rigid body's
    euler = check_fmu(fmu, mapping=mapping, only=only, start_values={"mode": 1})
    assert failed(euler) == {"plant.linear-model"}, euler.markdown()
    assert "departs from the contract's rigid body" in euler["plant.linear-model"].summary
    with pytest.raises(OptionError, match="--start-values: .*'m' = -1.0"):
        check_fmu(fmu, start_values={"m": -1.0})
    with pytest.raises(OptionError, match="unknown parameter 'mass'"):
        check_fmu(fmu, start_values={"mass": 1.0})


def test_inputs_are_driven_with_legal_values_only(tmp_path):
    """An Enumeration input with items 1 and 2 and no start value: its start is item 1, its
    perturbation item 2 (never 0, which is no item); an Integer within its min/max."""
    md = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Legal" guid="{0}">
  <CoSimulation modelIdentifier="Legal"/>
  <TypeDefinitions><SimpleType name="Mode"><Enumeration>
    <Item name="a" value="1"/><Item name="b" value="2"/></Enumeration></SimpleType>
  </TypeDefinitions>
  <ModelVariables>
    <ScalarVariable name="mode" valueReference="1" causality="input" variability="discrete">
      <Enumeration declaredType="Mode" start="1"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="2" causality="input" variability="discrete">
      <Integer min="0" max="3" start="3"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="3" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="3"/></Outputs></ModelStructure>
</fmiModelDescription>"""
    path = tmp_path / "Legal.fmu"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", md)
    info = read_fmu(path)
    mode, n = info.variables["mode"], info.variables["n"]
    assert info.start(mode) == 1 and _perturbations(info, "mode", 1) == [2]
    assert _perturbations(info, "n", 3) == [2]  # 4 is beyond max
    assert info.legal(n, 7.6) == 3 and info.legal(n, -2.0) == 0
    assert info.legal(mode, 0.0) == 1


# --- FMU messages -----------------------------------------------------------------------------
@needs_c
def test_no_fmu_message_is_left_with_printf_placeholders_in_the_check(c_fmus):
    """The C test FMUs send every message as a printf format with arguments."""
    report = check_fmu(c_fmus / "Inertia.fmu", only=["misuse.get_real_unknown_reference",
                                                      "misuse.set_real_on_output",
                                                      "fmi.non-finite-inputs"])
    unknown = report["misuse.get_real_unknown_reference"].data["message"]
    assert re.fullmatch(r"inst: fmi2GetReal: no variable of this type has value reference "
                        r"\d+", unknown), unknown
    assert report["misuse.set_real_on_output"].data["message"] == \
        "inst: fmi2SetReal: 'phi' is an output"
    left = [m for m in messages(report) if PLACEHOLDER.search(m)]
    assert not left, left


def test_this_projects_fmus_escape_a_percent_in_their_messages():
    """A message is a printf format for the host's logger: a literal '%' goes as '%%'."""
    from components.catalog import adapter_class, spec

    slave = adapter_class(spec("UnitMass"))(instance_name="m", resources=".")
    slave.log("50% of %s")
    assert slave.log_queue[-1].msg == "50%% of %%s"


@needs_c
@pytest.mark.parametrize("slave_class, fmu", [(Slave, "Inertia.fmu"),
                                              (MESlave, "Inertia_me.fmu")])
def test_the_masters_fmu_messages_are_formatted_and_name_the_instance(c_fmus, slave_class,
                                                                       fmu):
    path = c_fmus / fmu
    slave = slave_class("drive", path, unzipped(path), read_model_description(str(path)))
    slave.instantiate()
    vr, value = (ctypes.c_uint * 1)(99), (ctypes.c_double * 1)()
    with pytest.raises(FMUCallError) as err:
        slave.fmi2GetReal(vr, 1, value, 0.0)
    assert err.value.messages == ["drive: fmi2GetReal: no variable of this type has value "
                                  "reference 99"]
    slave.free()


# --- the FMI standard's Reference FMUs (built by bench/build_reference_fmus.py) ---------------
REFERENCE_FMUS = ("BouncingBall", "Dahlquist", "Feedthrough", "Resource", "Stair", "VanDerPol")


@pytest.mark.slow
@pytest.mark.parametrize("model", REFERENCE_FMUS)
def test_the_reference_fmus_pass_cosim_check(model):
    """Exit 0, every finding a warning of a recommended check (or an allowed
    over-declared dependency), every message formatted. The C test FMUs cover the same
    behaviours in the fast lane (h = 0 refused, NaN accepted, printf-argument logging)."""
    folder = os.environ.get("COSIM_REFERENCE_FMUS")
    if not folder:
        pytest.skip("COSIM_REFERENCE_FMUS is not set: build the FMI 2.0 Reference FMUs with "
                    "bench/build_reference_fmus.py SRC and point it at their folder")
    path = Path(folder) / f"{model}.fmu"
    if not path.is_file():
        pytest.skip(f"{path} is not there (bench/build_reference_fmus.py builds it)")
    report = check_fmu(path)
    assert report.exit_code == 0, report.markdown()
    for r in report.results:
        if r.status == "warn":
            assert r.grade == "recommended" or r.name == "fmi.dependencies", r
    assert report["fmi.lifecycle"].status == "pass"
    if report["fmi.zero-step"].status != "skip":
        assert report["fmi.zero-step"].status == "pass"
    left = [m for m in messages(report) if PLACEHOLDER.search(m)]
    assert not left, left


# --- the C test FMUs ------------------------------------------------------------------------
@needs_c
def test_c_inertia_passes_with_the_plant_contract_and_its_sign_mapped(c_fmus):
    report = check_fmu(c_fmus / "Inertia.fmu", mapping=INERTIA_AS_PLANT)
    assert report.ok, report.markdown()
    assert report.contract == "plant" and "inferred from the ports" in report.contract_how
    assert report["plant.linear-model"].status == "pass"
    assert report["plant.linear-model"].data["deviation"] < 1e-12  # exact for held inputs
    assert "F -> -tau_load" in report.mapping and "m -> J" in report.mapping
    assert report["contract.ports"].data["domain"] == "rotational"
    # another tool's FMU: the project-specific misuse cases do not apply, said why
    assert "not JSON" in report["misuse.state_of_another_shape"].summary
    assert "also the Real variable 'J'" in report["misuse.get_real_on_non_real"].summary
    assert report["misuse.set_real_on_output"].data["verdict"] == "error"  # fmi2Error
    # its Boolean output 'held' declares 'locked' but follows it only from the next step
    deps = report["fmi.dependencies"]
    assert deps.status == "warn" and "held declares locked" in deps.details[0]
    assert deps.data["measured"]["a"] == ["locked", "tau", "tau_load"]


@needs_c
def test_c_inertia_without_its_sign_fails_only_the_linear_model(c_fmus):
    """tau_load is added to the drive torque (J a = tau + tau_load): mapped as F without
    the sign, the friction would accelerate the body."""
    report = check_fmu(c_fmus / "Inertia.fmu",
                       mapping=["u=tau", "F=tau_load", "x=phi", "v=w", "m=J"])
    assert failed(report) == {"plant.linear-model"}, report.markdown()
    assert "departs from the contract's rigid body" in report["plant.linear-model"].summary


@needs_c
def test_c_inertia_as_it_is_is_checked_at_the_fmi_level(c_fmus):
    report = check_fmu(c_fmus / "Inertia.fmu")
    assert report.ok and report.contract is None
    assert "missing input u, input F, output x, output v" in report.contract_how
    assert not [r for r in report.results if r.level == "contract"]


@needs_c
def test_c_mass_without_state_skips_the_state_checks_with_the_reason(c_fmus):
    report = check_fmu(c_fmus / "Mass_cs_nostate.fmu",
                       mapping=["u=f", "F=-f_load", "x=s", "m=m"])
    assert report.ok, report.markdown()
    assert report["fmi.state"].status == "skip"
    assert "canGetAndSetFMUstate" in report["fmi.state"].summary
    assert report["misuse.state_of_garbage_bytes"].status == "skip"
    assert report["plant.linear-model"].status == "pass"
    assert report["contract.ports"].data["domain"] == "translational"


@needs_c
def test_c_inertia_model_exchange_only_is_checked_at_the_fmi_level(c_fmus):
    report = check_fmu(c_fmus / "Inertia_me.fmu", mapping=INERTIA_AS_PLANT)
    assert report.ok, report.markdown()
    assert report.interface == "Model Exchange"
    for name in ("fmi.lifecycle", "fmi.dependencies", "fmi.state", "fmi.reset",
                 "fmi.two-instances"):
        assert report[name].status in ("pass", "warn"), (name, report[name].summary)
    assert report["fmi.dependencies"].data["measured"]["a"] == ["locked", "tau", "tau_load"]
    for r in report.results:
        if r.name.startswith(("misuse.", "fmi.zero-step", "plant.")):
            assert r.status == "skip" and "Model Exchange only" in r.summary, r
    assert report["contract.ports"].status == "pass"


# --- a friction FMU as another tool would export it ------------------------------------------
def foreign_friction(fmu_dir: Path, dest: Path) -> Path:
    """The rotational Tustin FMU as another tool might write it: another name for the output
    (tau_f for F; an input renamed would disagree with the names its log messages use),
    another generation tool, no annotation of this project, a variable without a
    description."""
    def edit(text: str) -> str:
        start, end = text.index("\t<VendorAnnotations>"), text.index("\t<ModelVariables>")
        text = text[:start] + text[end:]
        for old, new in (('generationTool="frictioncosim build', 'generationTool="OtherTool'),
                         ('description="Relative velocity [v]"', 'description=""'),
                         ('name="F" valueReference="10"', 'name="tau_f" valueReference="10"')):
            text = replace(old, new)(text)
        return text

    return rewritten(fmu_dir / "TustinFrictionRotational.fmu", dest, {"modelDescription.xml": edit})


def test_a_foreign_friction_fmu_is_checked_through_the_mapping(fmu_dir, tmp_path):
    fmu = foreign_friction(fmu_dir, tmp_path / "Foreign.fmu")
    report = check_fmu(fmu, mapping=["F=tau_f"], examples=EXAMPLES)
    assert report.ok, report.markdown()
    assert report.contract == "friction" and "inferred from the ports" in report.contract_how
    assert report.mapping == ("F -> tau_f",)
    assert report["contract.ports"].data["domain"] == "rotational"
    assert report["fmi.metadata"].status == "warn"  # another tool's FMU: a warning
    assert "v (input): no description" in report["fmi.metadata"].details
    assert "no force bound" in report["friction.bounded"].summary  # nothing declared: skips
    assert "no odd symmetry" in report["friction.odd"].summary
    assert "declares no largest step" in report["fmi.max-step"].summary
    assert report["friction.passive"].status == "pass"
    strict = check_fmu(fmu, mapping=["F=tau_f"], strict=True, only=["fmi.metadata"])
    assert failed(strict) == {"fmi.metadata"}


def test_one_instance_per_process_skips_the_property_checks_with_the_reason(fmu_dir,
                                                                            tmp_path):
    """The friction property checks make an instance per example: an FMU that allows one
    per process skips them, saying why; the checks of one instance still run."""
    fmu = rewritten(foreign_friction(fmu_dir, tmp_path / "Foreign.fmu"), tmp_path / "Once.fmu",
                    {"modelDescription.xml": replace(
                        'canBeInstantiatedOnlyOncePerProcess="false"',
                        'canBeInstantiatedOnlyOncePerProcess="true"')})
    report = check_fmu(fmu, mapping=["F=tau_f"], only=[
        "friction.zero-at-rest", "friction.finite", "friction.passive", "friction.odd",
        "fmi.two-instances", "fmi.reset"])
    assert report.ok, report.markdown()
    for name in ("friction.finite", "friction.passive", "friction.odd", "fmi.two-instances"):
        assert report[name].status == "skip", (name, report[name].summary)
        assert "canBeInstantiatedOnlyOncePerProcess" in report[name].summary
    assert report["friction.zero-at-rest"].status == "pass"
    assert report["fmi.reset"].status == "pass"


def test_a_bound_given_for_a_foreign_friction_is_checked(fmu_dir, tmp_path):
    fmu = foreign_friction(fmu_dir, tmp_path / "Foreign.fmu")
    ok = check_fmu(fmu, mapping=["F=tau_f"], bound="c0 + c2 + c1 * abs(v)",
                   examples=EXAMPLES, only=["friction.bounded"])
    assert ok.ok and ok["friction.bounded"].data["worst_ratio"] <= 1.0
    low = check_fmu(fmu, mapping=["F=tau_f"], bound="c0", examples=EXAMPLES,
                    only=["friction.bounded"])
    assert failed(low) == {"friction.bounded"}
    assert "exceeds its declared bound" in low["friction.bounded"].summary


# --- broken FMUs --------------------------------------------------------------------------------
def rewritten(src: Path, dest: Path, edits: dict[str, Callable[[str], str]]) -> Path:
    """A copy of the FMU ``src`` with the members ending in each key rewritten."""
    used = set()
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item)
            for suffix, edit in edits.items():
                if item.filename.endswith(suffix):
                    text = data.decode()
                    new = edit(text)
                    assert new != text, f"the edit of {item.filename} changed nothing"
                    data = new.encode()
                    used.add(suffix)
            zout.writestr(item, data)
    assert used == set(edits), set(edits) - used
    return dest


def replace(old: str, new: str) -> Callable[[str], str]:
    def edit(text: str) -> str:
        assert text.count(old) == 1, old
        return text.replace(old, new)

    return edit


def test_a_wrong_dependency_declaration_fails_the_dependency_check(fmu_dir, tmp_path):
    """UnitMass's a = (u - F) / m declared to depend on u only."""
    fmu = rewritten(fmu_dir / "UnitMass.fmu", tmp_path / "UnitMass.fmu", {
        "modelDescription.xml": replace('<Unknown index="8" dependencies="4 5"/>',
                                        '<Unknown index="8" dependencies="4"/>')})
    report = check_fmu(fmu)
    assert failed(report) == {"fmi.dependencies"}, report.markdown()
    r = report["fmi.dependencies"]
    assert r.summary == ("a moves with F within a communication point but does not "
                         "declare it")
    assert r.data["measured"]["a"] == ["F", "u"] and r.data["declared"]["a"] == ["u"]


def test_an_active_friction_fails_passivity_with_a_short_counterexample(fmu_dir, tmp_path):
    """The modified Tustin friction with its sign flipped: F pushes along the motion."""
    fmu = rewritten(fmu_dir / "TustinFrictionTranslational.fmu", tmp_path / "Active.fmu", {
        "friction/tustin.py": replace('self.y["F"] = self.force(', 'self.y["F"] = -self.force(')})
    report = check_fmu(fmu, examples=EXAMPLES)
    assert failed(report) == {"friction.passive"}, report.markdown()
    summary = report["friction.passive"].summary
    assert "the friction produces energy" in summary
    # hypothesis shrinks it to the shortest path: out and back
    path = re.search(r"over x = (\S+) -> (.*) \(discretization", summary)
    assert path is not None, summary
    assert path.group(2).count("->") == 1, summary
    for name in ("friction.zero-at-rest", "friction.bounded", "friction.odd",
                 "friction.finite", "contract.ports"):
        assert report[name].status == "pass", (name, report[name].summary)


@pytest.mark.slow
def test_lugre_outside_its_passive_region_is_found_active(fmu_dir, tmp_path):
    """LuGre is passive only for sigma1 |v| <= 4 g(v) (tests/test_fuzz_friction.py): with
    sigma1 = 10 N.s/m and the declared speed limit removed, the check finds a path on which
    it returns energy (slow loading of the bristles, then a fast move)."""
    fmu = rewritten(fmu_dir / "LuGreTranslational.fmu", tmp_path / "LuGreOut.fmu", {
        "friction/lugre.py": replace('Parameter("sigma1", 5e-4,', 'Parameter("sigma1", 10.0,'),
        "modelDescription.xml": replace(
            '<PassiveRegion maxSpeed="4 * min(Fc, Fs) / sigma1">', "<PassiveRegion>")})
    report = check_fmu(fmu, examples=50, only=["friction.passive"])
    assert failed(report) == {"friction.passive"}
    assert "the friction produces energy" in report["friction.passive"].summary


def test_a_state_that_does_not_restore_fails_the_state_check(fmu_dir, tmp_path):
    """fmi2SetFMUstate that restores everything but the kernel's own state."""
    fmu = rewritten(fmu_dir / "UnitMass.fmu", tmp_path / "Forgetful.fmu", {
        "/fmu.py": replace('        self.kernel.set_state(state["kernel"])\n', "")})
    report = check_fmu(fmu)
    assert failed(report) == {"fmi.state"}, report.markdown()
    assert "fmi2SetFMUstate does not restore" in report["fmi.state"].summary
    assert report["misuse.state_of_another_shape"].status == "pass"


def test_a_segfault_in_do_step_is_that_checks_result_and_the_run_goes_on(fmu_dir, tmp_path):
    """An FMU that keeps a non-finite input instead of refusing it, and crashes in
    fmi2DoStep on it."""
    fmu = rewritten(fmu_dir / "UnitMass.fmu", tmp_path / "Crashing.fmu", {"/fmu.py": lambda t: (
        replace('            if not math.isfinite(v):\n'
                '                return f"input {name!r} = {v!r} is not finite"\n', "")(t)
        .replace('    def do_step(self, current_time: float, step_size: float) -> bool:\n',
                 '    def do_step(self, current_time: float, step_size: float) -> bool:\n'
                 '        if not all(math.isfinite(u) for u in self.kernel.u.values()):\n'
                 '            ctypes.string_at(0)\n', 1))})
    report = check_fmu(fmu)
    assert failed(report) == {"fmi.non-finite-inputs"}, report.markdown()
    assert report["fmi.non-finite-inputs"].summary == \
        "the check's process was killed by SIGSEGV"
    assert report["misuse.do_step_before_initialization"].status == "pass"  # ran after it
    # the same FMU from another tool: a recommended check, so the crash is a warning
    foreign = rewritten(fmu, tmp_path / "ForeignCrashing.fmu", {"modelDescription.xml": replace(
        'generationTool="frictioncosim build', 'generationTool="OtherTool')})
    other = check_fmu(foreign, only=["fmi.lifecycle", "fmi.non-finite-inputs"])
    assert other.exit_code == 0 and other["fmi.lifecycle"].status == "pass"
    crash = other["fmi.non-finite-inputs"]
    assert crash.status == "warn" and crash.summary == report["fmi.non-finite-inputs"].summary


@pytest.mark.slow
def test_a_hang_is_a_timeout_of_that_check_and_the_run_goes_on(fmu_dir, tmp_path):
    """An FMU that sleeps forever on a step above its maximum instead of refusing it."""
    fmu = rewritten(fmu_dir / "UnitMass.fmu", tmp_path / "Hanging.fmu", {"/fmu.py": replace(
        "        h = float(step_size)\n",
        "        h = float(step_size)\n"
        "        if h > self.kernel_class.max_step:\n"
        "            __import__('time').sleep(3600)\n")})
    report = check_fmu(fmu, timeout=3.0)
    assert failed(report) == {"fmi.max-step"}, report.markdown()
    assert report["fmi.max-step"].summary.startswith("timeout: no result after 3 s")
    assert len(report.results) == len(check_fmu(fmu_dir / "UnitMass.fmu").results)
    assert report["plant.linear-model"].status == "pass"  # ran after it


@pytest.mark.slow
def test_every_check_in_its_own_process_gives_the_same_verdicts(fmu_dir):
    shared = check_fmu(fmu_dir / "UnitMass.fmu")
    alone = check_fmu(fmu_dir / "UnitMass.fmu", share=False)
    assert [(r.name, r.status, r.summary) for r in alone.results] == \
        [(r.name, r.status, r.summary) for r in shared.results]


# --- arguments ------------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, words", [
    ({"contract": "gearbox"}, "unknown contract 'gearbox'"),
    ({"mapping": ["F"]}, "--map 'F': write CONTRACT_PORT=FMU_VARIABLE"),
    ({"mapping": ["F=tau"]}, "the FMU UnitMass has no variable 'tau'"),
    ({"mapping": ["G=u"]}, "no contract has a port or parameter 'G'"),
    ({"contract": "friction", "bound": "Fs"}, "names 'Fs', which is not there"),
    ({"bound": "1.0"}, "--bound applies to the friction contract"),
    ({"timeout": 0.0}, "timeout 0.0"),
])
def test_bad_arguments_are_option_errors_before_any_check(fmu_dir, kwargs, words):
    with pytest.raises(OptionError, match=re.escape(words)):
        check_fmu(fmu_dir / "UnitMass.fmu", **kwargs)


def test_the_check_command_documents_start_values_and_grades():
    from cosim.cli import parser

    sub = next(a for a in parser()._actions if isinstance(a, argparse._SubParsersAction))
    text = " ".join(sub.choices["check"].format_help().split())
    assert "--start-values NAME VALUE" in text and "damper.d 0" in text
    assert "required, recommended or contract" in text


def test_the_cli_knows_every_contract():
    """The parser's choices come from cosim.check.KINDS (light to import)."""
    assert tuple(CONTRACTS) == KINDS


def test_expressions_are_arithmetic_only():
    e = Expression("max(sigma0 * abs(z0), Fc) + 4 * min(Fc, Fs) / sigma1", ["sigma0", "z0",
                                                                          "Fc", "Fs", "sigma1"])
    assert e({"sigma0": 2.0, "z0": -0.5, "Fc": 0.5, "Fs": 2.0, "sigma1": 0.0}) == float("inf")
    assert e.names == {"sigma0", "z0", "Fc", "Fs", "sigma1"}
    for bad in ("__import__('os')", "Fc.real", "[Fc]", "Fc if Fs else 0", "'a'"):
        with pytest.raises(ExpressionError):
            Expression(bad, ["Fc", "Fs"])


# --- the real command --------------------------------------------------------------------------
def cosim_check(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, "-m", "cosim.cli", "check", *args], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=600)


def test_the_command_exits_0_and_writes_the_table_and_junit(fmu_dir, tmp_path):
    p = cosim_check([str(fmu_dir / "UnitMass.fmu"), "--junit", "out/checks.xml", "--output",
                     "out/checks.md"], tmp_path)
    assert p.returncode == 0, p.stderr
    assert "| plant.linear-model | contract | pass |" in p.stdout
    assert (tmp_path / "out" / "checks.md").read_text() == p.stdout
    suite = ET.parse(tmp_path / "out" / "checks.xml").getroot().find("testsuite")
    cases = {c.get("name"): c for c in suite.iter("testcase")}
    assert len(cases) == int(suite.get("tests")) and "fmi.dependencies" in cases
    assert suite.get("failures") == "0"
    assert int(suite.get("skipped")) == sum(c.find("skipped") is not None
                                            for c in cases.values())


def test_the_command_exits_1_when_a_check_fails(fmu_dir, tmp_path):
    fmu = rewritten(fmu_dir / "UnitMass.fmu", tmp_path / "Wrong.fmu", {
        "modelDescription.xml": replace('<Unknown index="8" dependencies="4 5"/>',
                                        '<Unknown index="8" dependencies="4"/>')})
    p = cosim_check([str(fmu), "--junit", "j.xml"], tmp_path)
    assert p.returncode == 1, p.stderr
    assert ("| fmi.dependencies | fmi | **fail** | required | FMI 2.0 2.2.8 "
            "(ModelStructure/Outputs dependencies) |") in p.stdout
    suite = ET.parse(tmp_path / "j.xml").getroot().find("testsuite")
    failures = [c for c in suite.iter("testcase") if c.find("failure") is not None]
    assert [c.get("name") for c in failures] == ["fmi.dependencies"]
    assert suite.get("failures") == "1"
    props = {p.get("name"): p.get("value") for p in failures[0].iter("property")}
    assert props["grade"] == "required" and props["clause"].startswith("FMI 2.0 2.2.8")
    assert "[required: FMI 2.0 2.2.8" in failures[0].find("failure").get("message")


SLOW = pytest.mark.slow  # a process start each; two stay in the quick lane


@pytest.mark.parametrize("args, words", [
    (["missing.fmu"], "no such FMU file"),
    pytest.param(["garbage.fmu"], "not an FMU (an FMU is a zip archive)", marks=SLOW),
    pytest.param(["{mass}", "--contract", "gearbox"], "invalid choice: 'gearbox'", marks=SLOW),
    (["{mass}", "--map", "F=tau"], "the FMU UnitMass has no variable 'tau'"),
    pytest.param(["{mass}", "--contract", "friction", "--bound", "import os"],
                 "does not parse", marks=SLOW),
    pytest.param(["{mass}", "--timeout", "-1"], "not a positive time", marks=SLOW),
    pytest.param(["{mass}", "--start-values", "m"], "--start-values takes NAME VALUE pairs",
                 marks=SLOW),
    pytest.param(["{mass}", "--start-values", "m", "-2"], "'m' = -2 outside its declared range",
                 marks=SLOW),
])
def test_the_command_exits_2_on_bad_arguments_with_one_line(fmu_dir, tmp_path, args, words):
    (tmp_path / "garbage.fmu").write_text("not a zip")
    p = cosim_check([a.replace("{mass}", str(fmu_dir / "UnitMass.fmu")) for a in args],
                    tmp_path)
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert words in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert p.stdout == ""


# --- the export library's known defects -----------------------------------------------------
def test_the_known_defects_of_pythonfmu_s_library_are_reported_not_of_others(fmu_dir,
                                                                             c_fmus):
    ours = check_fmu(fmu_dir / "UnitMass.fmu", only=["fmi.export-library"])
    row = ours["fmi.export-library"]
    assert row.status == "warn", row.summary
    assert {"platform": "linux64", "patched": True} in row.data["libraries"]
    assert any("file://localhost/DIR" in d and "SIGSEGV" in d for d in row.details)
    assert any("wrong GUID is accepted" in d for d in row.details)
    other = check_fmu(c_fmus / "Inertia.fmu", only=["fmi.export-library"])
    assert other["fmi.export-library"].status == "pass"
    assert other["fmi.export-library"].data["libraries"] == []


INSTANTIATE = """
import ctypes, shutil, sys
from pathlib import Path
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CoSimulation, fmi2False

fmu, how = sys.argv[1], sys.argv[2]
d = Path(extract(fmu))
md = read_model_description(fmu)
resources = d / "resources"
uri = {"file:/": "file:" + str(resources), "localhost": "file://localhost" + str(resources),
       "missing": resources.as_uri(), "file:///": resources.as_uri()}[how]
if how == "missing":
    shutil.rmtree(resources)
s = FMU2Slave(guid=md.guid, unzipDirectory=str(d),
              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="i")
s.instantiate()  # the callbacks; then the same call with the URI under test
c = s.fmi2Instantiate(b"j", fmi2CoSimulation, md.guid.encode(), uri.encode(),
                      ctypes.byref(s.callbacks), fmi2False, fmi2False)
print("instantiated" if c else "refused", flush=True)
"""


@pytest.mark.parametrize("how", ["localhost", pytest.param("file:/", marks=pytest.mark.slow),
                                 pytest.param("missing", marks=pytest.mark.slow), "file:///"])
def test_the_uri_crash_the_check_reports_is_real(fmu_dir, how):
    """docs/pythonfmu_defects.md, 7: if pythonfmu fixes it, this fails, and the report of
    ``fmi.export-library`` must change with it."""
    p = subprocess.run([sys.executable, "-c", INSTANTIATE, str(fmu_dir / "UnitMass.fmu"), how],
                       capture_output=True, text=True, timeout=120)
    if how == "file:///":
        assert p.returncode == 0 and p.stdout.strip() == "instantiated", p.stderr
    else:
        assert p.returncode == -11, (p.returncode, p.stdout, p.stderr)  # SIGSEGV
