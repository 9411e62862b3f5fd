"""``cosim check`` (``cosim.check.check_fmu``) on FMUs of another tool and on broken FMUs.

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

from cosim.check import CONTRACTS, KINDS, check_fmu
from cosim.check.expressions import Expression, ExpressionError
from cosim.errors import OptionError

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
    return d


def failed(report) -> set[str]:
    return {r.name for r in report.failed}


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
    assert "| fmi.dependencies | fmi | **fail** |" in p.stdout
    suite = ET.parse(tmp_path / "j.xml").getroot().find("testsuite")
    failures = [c.get("name") for c in suite.iter("testcase") if c.find("failure") is not None]
    assert failures == ["fmi.dependencies"] and suite.get("failures") == "1"


SLOW = pytest.mark.slow  # a process start each; two stay in the quick lane


@pytest.mark.parametrize("args, words", [
    (["missing.fmu"], "no such FMU file"),
    pytest.param(["garbage.fmu"], "not an FMU (an FMU is a zip archive)", marks=SLOW),
    pytest.param(["{mass}", "--contract", "gearbox"], "invalid choice: 'gearbox'", marks=SLOW),
    (["{mass}", "--map", "F=tau"], "the FMU UnitMass has no variable 'tau'"),
    pytest.param(["{mass}", "--contract", "friction", "--bound", "import os"],
                 "does not parse", marks=SLOW),
    pytest.param(["{mass}", "--timeout", "-1"], "not a positive time", marks=SLOW),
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
