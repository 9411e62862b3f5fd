"""SSP packages as other tools write them, read by ``cosim.ssp``.

The packages are built here from hand-written SSD, SSV and SSM text, in the style of
another tool (easySSP, OMSimulator): SSP 2.0, systems nested in the root system, parameter
values in ``.ssv`` files through ``.ssm`` mappings, ``ssc:LinearTransformation`` on a
connection, a signal dictionary, torques written ``Nm`` (a unit no one defines) against the
FMUs' ``N.m``. The FMUs are the project's and the C test FMUs of ``tests/c_fmu`` (a plant
"from another tool" that adds its load torque, so the friction reaches it with factor -1).

Each package must run to the results of the same topology written flat in Python (to
round-off), and every malformed variant must be one ``TopologyError`` naming the element
and the file.
"""

from __future__ import annotations

import logging
import os
import stat
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from c_fmu.build import build_c_fmu, unavailable_reason
from conftest import REPO, bits, in_dir, isolated

from cosim.engine.master import simulate
from cosim.engine.system import Connection, Instance, System
from cosim.errors import TopologyError
from cosim.ssp import open_ssp, read_ssp, write_ssp
from cosim.topologies import tustin
from cosim.topologies.presliding import presliding_loop

REASON = unavailable_reason()
needs_c = pytest.mark.skipif(REASON is not None, reason=f"C test FMUs: {REASON}")

NS = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
      'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
      'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
      'xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping" '
      'xmlns:ssb="http://ssp-standard.org/SSP1/SystemStructureSignalDictionary"')
TOL = 1e-12  # relative to each output's peak: round-off


def make_package(path: Path, ssd: str, files: dict[str, str] | None = None,
                 fmus: dict[str, Path] | None = None) -> Path:
    """An .ssp (zip) with SystemStructure.ssd, text files and FMUs at the given members."""
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("SystemStructure.ssd", ssd)
        for name, text in (files or {}).items():
            zf.writestr(name, text)
        for name, src in (fmus or {}).items():
            zf.write(src, name)
    return path


def _real(name: str, kind: str, unit: str | None = None) -> str:
    u = f' unit="{unit}"' if unit else ""
    return f'<ssd:Connector name="{name}" kind="{kind}"><ssc:Real{u}/></ssd:Connector>'


def _conn(a: str, b: str, inner: str = "") -> str:
    def ends(x: str, side: str) -> str:
        el, _, c = x.rpartition(".")
        return (f'{side}Element="{el}" ' if el else "") + f'{side}Connector="{c}"'
    return f'<ssd:Connection {ends(a, "start")} {ends(b, "end")}>{inner}</ssd:Connection>'


def _ssv(name: str, params: dict[str, tuple[str, object, str | None]], version: str = "2.0"
         ) -> str:
    rows = []
    for pname, (t, value, unit) in params.items():
        text = ("true" if value else "false") if t == "Boolean" else (
            repr(value) if isinstance(value, float) else str(value))
        u = f' unit="{unit}"' if unit else ""
        rows.append(f'<ssv:Parameter name="{pname}"><ssv:{t} value="{text}"{u}/>'
                    f'</ssv:Parameter>')
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<ssv:ParameterSet {NS} version='
            f'"{version}" name="{name}"><ssv:Parameters>{"".join(rows)}</ssv:Parameters>'
            f'</ssv:ParameterSet>')


# --- the Tustin/EKF loop with the C inertia, as easySSP would write it ------------------------
T = tustin.TUSTIN
ROOT_VALUES = {  # hierarchical names from the root system, in one .ssv
    "reference.waveform": ("Integer", 0, None),
    "reference.amplitude": ("Real", tustin.AMPLITUDE, "rad/s"),
    "reference.frequency": ("Real", tustin.FREQUENCY, "1/s"),
    "sensor.sigma": ("Real", tustin.SIGMA_N, "rad/s"), "sensor.seed": ("Integer", 1, None),
    "pid.Kp": ("Real", tustin.KP, "N.m.s/rad"), "pid.Ki": ("Real", tustin.KI, "N.m/rad"),
    "pid.Kd": ("Real", tustin.KD, "N.m.s2/rad"), "pid.b": ("Real", 1.0, None),
    "pid.c": ("Real", 1.0, None), "pid.Tf": ("Real", tustin.TF, "s"),
    "pid.r_dot": ("Real", 0.0, None), "pid.y_dot": ("Real", 0.0, None),  # inputs' start values
    "ekf.J": ("Real", tustin.J, "kg.m2"), "ekf.Ts": ("Real", tustin.STEP, "s"),
    "Drive.friction.c0": ("Real", T["c0"], "Nm"), "Drive.friction.c1": ("Real", T["c1"], None),
    "Drive.friction.c2": ("Real", T["c2"], "Nm"), "Drive.friction.c3": ("Real", T["c3"], None),
    "Drive.friction.c4": ("Real", T["c4"], None),
    "Drive.friction.d_s": ("Real", tustin.J / tustin.STEP, None),
}
DRIVE_VALUES = {  # the drive's own file, names mapped by an .ssm
    "MotorInertia": ("Real", 100.0, "g.m2"),  # 0.1 kg.m2
    "StickBand": ("Real", 1.0, None),  # mrad/s, scaled by the mapping
    "InitialAngle": ("Real", 0.0, "deg"),
}
DRIVE_MAPPING = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssm:ParameterMapping {NS} version="2.0">
  <ssm:MappingEntry source="MotorInertia" target="shaft.J"/>
  <ssm:MappingEntry source="StickBand" target="friction.v_s">
    <ssc:LinearTransformation factor="0.001" offset="0.0"/>
  </ssm:MappingEntry>
  <ssm:MappingEntry source="InitialAngle" target="shaft.phi_start"/>
</ssm:ParameterMapping>"""


def tustin_ssd(version: str = "2.0", drive_inner: str = "", root_extra: str = "",
               shaft_source: str = "resources/Inertia.fmu") -> str:
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {NS} version="{version}" name="ServoTest"
    generationTool="easySSP">
  <ssd:System name="ServoTest">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding source="resources/ServoTest.ssv"/>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="reference" source="resources/SignalGeneratorAngularVelocity.fmu">
        <ssd:Connectors>{_real("r", "output", "rad/s")}</ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="sensor" source="resources/VelocitySensorRotational.fmu">
        <ssd:Connectors>{_real("v", "input", "rad/s")}{_real("v_m", "output", "rad/s")}
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="pid" source="resources/PIDAngularVelocity.fmu"
          implementation="CoSimulation">
        <ssd:Connectors>{_real("r", "input")}{_real("y", "input")}{_real("u", "output", "Nm")}
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="sum" source="resources/SumRotational.fmu">
        <ssd:Connectors>{_real("u_c", "input", "Nm")}{_real("u_ff", "input", "Nm")}
          {_real("u", "output", "Nm")}</ssd:Connectors>
        <ssd:Annotations><ssc:Annotation type="com.easyssp.layout"><x/></ssc:Annotation>
        </ssd:Annotations>
      </ssd:Component>
      <ssd:Component name="ekf" source="resources/EKFFrictionRotational.fmu">
        <ssd:Connectors>{_real("z", "input")}{_real("u", "input", "Nm")}
          {_real("T_f_hat", "output", "Nm")}</ssd:Connectors>
      </ssd:Component>
      <ssd:System name="Drive">
        <ssd:Connectors>{_real("tau", "input", "Nm")}{_real("w", "output", "rad/s")}
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="resources/Drive.ssv">
            <ssd:ParameterMapping source="resources/Drive.ssm"/>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
        <ssd:Elements>
          <ssd:Component name="shaft" source="{shaft_source}">
            <ssd:Connectors>{_real("tau", "input", "Nm")}{_real("tau_load", "input", "Nm")}
              {_real("phi", "output", "rad")}{_real("w", "output", "rad/s")}
            </ssd:Connectors>
          </ssd:Component>
          <ssd:Component name="friction" source="resources/TustinFrictionRotational.fmu">
            <ssd:Connectors>{_real("x", "input", "rad")}{_real("v", "input", "rad/s")}
              {_real("F_applied", "input", "Nm")}{_real("F", "output", "Nm")}
            </ssd:Connectors>
          </ssd:Component>
          {drive_inner}
        </ssd:Elements>
        <ssd:Connections>
          {_conn("tau", "shaft.tau")}{_conn("tau", "friction.F_applied")}
          {_conn("shaft.phi", "friction.x")}{_conn("shaft.w", "friction.v")}
          {_conn("friction.F", "shaft.tau_load",
                 '<ssc:LinearTransformation factor="-1.0" offset="0.0"/>')}
          {_conn("shaft.w", "w")}
        </ssd:Connections>
      </ssd:System>
      {root_extra}
    </ssd:Elements>
    <ssd:Connections>
      {_conn("reference.r", "pid.r")}{_conn("Drive.w", "sensor.v")}
      {_conn("sensor.v_m", "pid.y")}{_conn("pid.u", "sum.u_c")}{_conn("sum.u", "Drive.tau")}
      {_conn("sensor.v_m", "ekf.z")}{_conn("sum.u", "ekf.u")}{_conn("ekf.T_f_hat", "sum.u_ff")}
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="20.0"/>
</ssd:SystemStructureDescription>
"""


TUSTIN_FMUS = ("SignalGeneratorAngularVelocity", "VelocitySensorRotational",
               "PIDAngularVelocity", "SumRotational", "EKFFrictionRotational",
               "TustinFrictionRotational")


def tustin_package(path: Path, fmu_dir: Path, inertia: Path, ssd: str | None = None,
                   files: dict[str, str] | None = None) -> Path:
    fmus = {f"resources/{m}.fmu": fmu_dir / f"{m}.fmu" for m in TUSTIN_FMUS}
    fmus["resources/Inertia.fmu"] = inertia
    texts = {"resources/ServoTest.ssv": _ssv("ServoTest", ROOT_VALUES),
             "resources/Drive.ssv": _ssv("Drive", DRIVE_VALUES),
             "resources/Drive.ssm": DRIVE_MAPPING, **(files or {})}
    return make_package(path, ssd or tustin_ssd(), texts, fmus)


def tustin_flat(fmu_dir: Path, inertia: Path) -> System:
    """The same loop written flat in Python: the C inertia as instance ``Drive.shaft``."""
    base = in_dir(tustin.shaft_loop("sine", compensated=True), fmu_dir)
    swapped = base.swap_fmu("shaft", str(inertia), {"J": tustin.J, "phi_start": 0.0},
                            ports={"x": "phi", "v": "w", "u": "tau", "F": "tau_load"},
                            factors={"tau_load": -1.0})
    renamed = {"shaft": "Drive.shaft", "friction": "Drive.friction"}
    instances = tuple(Instance(renamed.get(i.name, i.name), i.fmu, i.parameters, i.step)
                      for i in swapped.instances)

    def end(text: str) -> str:
        inst, _, var = text.partition(".")
        return f"{renamed.get(inst, inst)}.{var}"

    return System(instances, tuple(Connection(end(c.source), end(c.target), c.factor,
                                              c.offset, c.mapping)
                                   for c in swapped.connections), fmu_dir)


@pytest.fixture(scope="module")
def c_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("c_fmus")


@pytest.fixture(scope="module")
def inertia(c_dir: Path) -> Path:
    if REASON is not None:
        pytest.skip(f"C test FMUs: {REASON}")
    return build_c_fmu("Inertia", c_dir, ("cs",))


def _deviations(a: System, b: System, stop: float, step: float) -> dict[str, tuple[float, float]]:
    ra, rb = simulate(a, stop, step), simulate(b, stop, step)
    assert sorted(ra.names) == sorted(rb.names)
    return {n: (float(np.max(np.abs(ra[n] - rb[n]))), float(np.max(np.abs(ra[n]))))
            for n in ra.names}


@needs_c
def test_a_nested_ssp2_package_with_parameter_files_runs_as_the_flat_loop(
        fmu_dir, inertia, tmp_path, caplog):
    path = tustin_package(tmp_path / "servo.ssp", fmu_dir, inertia)
    with caplog.at_level(logging.WARNING, logger="cosim"):
        with open_ssp(path) as opened:
            system, exp = opened.system, opened.experiment
            warnings = opened.warnings
            flat = tustin_flat(fmu_dir, inertia)
            assert {i.name for i in system.instances} == {i.name for i in flat.instances}
            got = {i.name: i.parameters for i in system.instances}
            for inst in flat.instances:
                assert got[inst.name] == inst.parameters, inst.name
            assert set(system.connections) == set(flat.connections)
            dev = isolated(_deviations, flat, system, 2.0, tustin.STEP)
    for name, (d, peak) in dev.items():
        assert d <= TOL * peak, (name, d, peak)
    assert exp.stop == 20.0 and exp.step is None  # no step annotation in this package
    # 'Nm' is defined nowhere: one warning naming it, never read as nanometres
    nm = [w for w in warnings if "'Nm'" in w]
    assert len(nm) == 1 and "not guessed" in nm[0]
    assert [r.message for r in caplog.records].count(nm[0]) == 1
    assert any("com.easyssp.layout" in w for w in warnings)


@needs_c
def test_the_drive_parameters_are_converted_and_mapped(fmu_dir, inertia, tmp_path):
    system, _ = read_ssp(tustin_package(tmp_path / "servo.ssp", fmu_dir, inertia))
    shaft = system.instance("Drive.shaft").parameters
    assert shaft["J"] == 100.0 * 1e-3  # 100 g.m2 in kg.m2, through the FMU's unit
    assert system.instance("Drive.friction").parameters["v_s"] == 1.0 * 0.001  # mapped
    friction = system.instance("Drive.friction").parameters
    assert friction["c0"] == T["c0"]  # 'Nm' unknown: the value is taken as it is
    # a value given in another unit of the same dimension is converted
    files = {"resources/Drive.ssv": _ssv("Drive", {**DRIVE_VALUES,
                                                   "InitialAngle": ("Real", 90.0, "deg")})}
    system, _ = read_ssp(tustin_package(tmp_path / "deg.ssp", fmu_dir, inertia, files=files))
    assert system.instance("Drive.shaft").parameters["phi_start"] == pytest.approx(
        np.pi / 2, rel=1e-15)


# --- a LinearTransformation at every point ---------------------------------------------------
def _inline(name: str, values: dict[str, float], prefix: str = "") -> str:
    params = "".join(f'<ssv:Parameter name="{k}"><ssv:Real value="{v!r}"/></ssv:Parameter>'
                     for k, v in values.items())
    p = f' prefix="{prefix}"' if prefix else ""
    return (f'<ssd:ParameterBinding{p}><ssd:ParameterValues><ssv:ParameterSet version="1.0" '
            f'name="{name}"><ssv:Parameters>{params}</ssv:Parameters></ssv:ParameterSet>'
            f'</ssd:ParameterValues></ssd:ParameterBinding>')


def gain_ssd(factor: float, offset: float) -> str:
    """A sine through a linear transformation into a unit gain; the same sine through a
    pass-through system connector in rpm into a gain whose K comes from a parameter
    connector of the root system (higher in the hierarchy than the component's own K), and
    into an rpm connector with suppressUnitConversion (the number passes unconverted). The
    source FMU's file name has a space, written %20 in the URI."""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {NS} version="1.0" name="lt">
  <ssd:System name="lt">
    <ssd:Connectors>{_real("shown_gain", "parameter")}</ssd:Connectors>
    <ssd:ParameterBindings>
      {_inline("root", {"shown_gain": 0.5})}{_inline("src", {"frequency": 2.0}, "source.")}
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="source" source="resources/Signal%20Generator.fmu">
        <ssd:Connectors>{_real("r", "output", "rad/s")}</ssd:Connectors>
        <ssd:ParameterBindings>{_inline("p", {"amplitude": 3.0})}</ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="gain" source="resources/Gain.fmu">
        <ssd:Connectors>{_real("u", "input")}{_real("y", "output")}</ssd:Connectors>
      </ssd:Component>
      <ssd:System name="rpm">
        <ssd:Connectors>{_real("w", "input", "rpm")}{_real("w_out", "output", "rpm")}
        </ssd:Connectors>
        <ssd:Connections>{_conn("w", "w_out")}</ssd:Connections>
      </ssd:System>
      <ssd:Component name="shown" source="resources/Gain.fmu">
        <ssd:Connectors>{_real("u", "input")}{_real("K", "parameter")}</ssd:Connectors>
        <ssd:ParameterBindings>{_inline("own", {"K": 7.0})}</ssd:ParameterBindings>
      </ssd:Component>
      <ssd:System name="raw">
        <ssd:Connectors>{_real("w", "input", "rpm")}{_real("w_out", "output", "1")}
        </ssd:Connectors>
        <ssd:Connections>{_conn("w", "w_out")}</ssd:Connections>
      </ssd:System>
      <ssd:Component name="unscaled" source="resources/Gain.fmu">
        <ssd:Connectors>{_real("u", "input")}</ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      {_conn("source.r", "gain.u",
             f'<ssc:LinearTransformation factor="{factor!r}" offset="{offset!r}"/>')}
      {_conn("source.r", "rpm.w")}{_conn("rpm.w_out", "shown.u")}{_conn("shown_gain", "shown.K")}
      {_conn("source.r", "raw.w").replace("<ssd:Connection ",
                                           '<ssd:Connection suppressUnitConversion="true" ')}
      {_conn("raw.w_out", "unscaled.u")}
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="1.0"/>
</ssd:SystemStructureDescription>"""


def gain_fmus(fmu_dir: Path) -> dict[str, Path]:
    return {"resources/Signal Generator.fmu": fmu_dir / "SignalGeneratorAngularVelocity.fmu",
            "resources/Gain.fmu": fmu_dir / "Gain.fmu"}


def _gain_run(system: System) -> dict[str, np.ndarray]:
    res = simulate(system, 1.0, 1e-2)
    return {n: res[n] for n in ("source.r", "gain.y", "shown.y", "unscaled.y")}


def test_a_linear_transformation_gives_factor_u_plus_offset_at_every_point(fmu_dir, tmp_path):
    fmus = gain_fmus(fmu_dir)
    path = make_package(tmp_path / "lt.ssp", gain_ssd(2.5, -0.75), fmus=fmus)
    system, _ = read_ssp(path)
    assert Connection("source.r", "gain.u", 2.5, -0.75) in system.connections
    assert system.instance("source").parameters == {"amplitude": 3.0, "frequency": 2.0}
    assert system.instance("shown").parameters == {"K": 0.5}  # the root's value wins
    out = isolated(_gain_run, system)
    r = out["source.r"]
    assert np.ptp(r) > 5.0  # a sine of amplitude 3 rad/s: the test sees values
    np.testing.assert_array_equal(out["gain.y"], 2.5 * r - 0.75)  # y = u (K = 1)
    # through a pass-through connector in rpm: the value arrives converted (rad/s -> rpm)
    np.testing.assert_allclose(out["shown.y"], 0.5 * r * 30.0 / np.pi, rtol=1e-15, atol=0)
    np.testing.assert_array_equal(out["unscaled.y"], r)  # suppressUnitConversion


# --- the presliding loop with the C mass, SSP 1.0, parameters per component, a bus ----------
def presliding_ssd(files_per_component: bool = True, bus: bool = True) -> str:
    def binding(name: str) -> str:
        return (f'<ssd:ParameterBindings><ssd:ParameterBinding source="{name}.ssv"/>'
                f'</ssd:ParameterBindings>')
    bus_decl = """
    <ssd:SignalDictionaries>
      <ssd:SignalDictionary name="ControlBus" source="resources/ControlBus.ssb"/>
    </ssd:SignalDictionaries>""" if bus else ""
    u_path = (_conn("pid.u", "bus.u_cmd") + _conn("bus.u_cmd", "Plant.u")) if bus else \
        _conn("pid.u", "Plant.u")
    bus_ref = """<ssd:SignalDictionaryReference name="bus" dictionary="ControlBus">
        <ssd:Connectors><ssd:Connector name="u_cmd" kind="input"><ssc:Real unit="N"/>
        </ssd:Connector></ssd:Connectors></ssd:SignalDictionaryReference>""" if bus else ""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {NS} version="1.0" name="presliding">
  <ssd:System name="Root">
    <ssd:Elements>
      <ssd:Component name="reference" source="resources/StepTranslational.fmu">
        <ssd:Connectors>{_real("r", "output", "m")}</ssd:Connectors>
        {binding("reference")}
      </ssd:Component>
      <ssd:Component name="pid" source="resources/PIDTranslational.fmu">
        <ssd:Connectors>{_real("r", "input", "m")}{_real("y", "input", "m")}
          {_real("y_dot", "input", "m/s")}{_real("u", "output", "N")}</ssd:Connectors>
        {binding("pid")}
      </ssd:Component>
      {bus_ref}
      <ssd:System name="Plant">
        <ssd:Connectors>{_real("u", "input", "N")}{_real("x", "output", "mm")}
          {_real("v", "output", "m/s")}</ssd:Connectors>
        <ssd:Elements>
          <ssd:Component name="mass" source="resources/Mass.fmu">
            <ssd:Connectors>{_real("f", "input", "N")}{_real("f_load", "input", "N")}
              {_real("s", "output", "m")}{_real("v", "output", "m/s")}</ssd:Connectors>
            {binding("mass")}
          </ssd:Component>
          <ssd:Component name="friction" source="resources/PreslidingFrictionTranslational.fmu">
            <ssd:Connectors>{_real("x", "input", "m")}{_real("v", "input", "m/s")}
              {_real("F_applied", "input", "N")}{_real("F", "output", "N")}</ssd:Connectors>
            {binding("friction")}
          </ssd:Component>
        </ssd:Elements>
        <ssd:Connections>
          {_conn("u", "mass.f")}{_conn("u", "friction.F_applied")}
          {_conn("mass.s", "friction.x")}{_conn("mass.v", "friction.v")}
          {_conn("friction.F", "mass.f_load",
                 '<ssc:LinearTransformation factor="-1.0"/>')}
          {_conn("mass.s", "x")}{_conn("mass.v", "v")}
        </ssd:Connections>
      </ssd:System>
    </ssd:Elements>
    <ssd:Connections>
      {_conn("reference.r", "pid.r")}{_conn("Plant.x", "pid.y")}{_conn("Plant.v", "pid.y_dot")}
      {u_path}
    </ssd:Connections>{bus_decl}
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="5.0">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm xmlns:osp="https://opensimulationplatform.com/xsd/OspConfiguration">
          <osp:FixedStepAlgorithm baseStepSize="0.001"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>"""


BUS = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssb:SignalDictionary {NS} version="1.0">
  <ssb:DictionaryEntry name="u_cmd"><ssc:Real unit="N"/></ssb:DictionaryEntry>
</ssb:SignalDictionary>"""


def presliding_package(path: Path, fmu_dir: Path, mass: Path, ssd: str | None = None,
                       bus: bool = True) -> Path:
    base = presliding_loop(1e3)
    files = {}
    for inst in base.instances:
        p = dict(inst.parameters)
        name = inst.name
        if name == "mass":
            p = {"m": p["m"], "s_start": p["x0"], "v_start": p["v0"]}
        files[f"{name}.ssv"] = _ssv(name, {k: ("Real", float(v), None) for k, v in p.items()},
                                    version="1.0")
    files["resources/ControlBus.ssb"] = BUS
    fmus = {f"resources/{i.fmu}.fmu": fmu_dir / f"{i.fmu}.fmu" for i in base.instances
            if i.name != "mass"}
    fmus["resources/Mass.fmu"] = mass
    return make_package(path, ssd or presliding_ssd(bus=bus), files, fmus)


def presliding_flat(fmu_dir: Path, mass: Path) -> System:
    base = in_dir(presliding_loop(1e3), fmu_dir)
    p = base.instance("mass").parameters
    swapped = base.swap_fmu("mass", str(mass), {"m": p["m"], "s_start": p["x0"],
                                                "v_start": p["v0"]},
                            ports={"x": "s", "u": "f", "F": "f_load"},
                            factors={"f_load": -1.0})
    names = {"mass": "Plant.mass", "friction": "Plant.friction"}

    def end(text: str) -> str:
        inst, _, var = text.partition(".")
        return f"{names.get(inst, inst)}.{var}"

    return System(tuple(Instance(names.get(i.name, i.name), i.fmu, i.parameters)
                        for i in swapped.instances),
                  tuple(Connection(end(c.source), end(c.target), c.factor, c.offset)
                        for c in swapped.connections), fmu_dir)


@pytest.fixture(scope="module")
def c_mass(c_dir: Path) -> Path:
    if REASON is not None:
        pytest.skip(f"C test FMUs: {REASON}")
    return build_c_fmu("Mass", c_dir, ("cs",))


def test_a_signal_dictionary_and_a_pass_through_in_mm_carry_the_loop(fmu_dir, c_mass,
                                                                      tmp_path):
    """The PID's u reaches the plant through a bus; the plant's position leaves its system
    through a connector in mm (m -> mm -> m: converted twice, identity to round-off)."""
    path = presliding_package(tmp_path / "p.ssp", fmu_dir, c_mass)
    system, exp = read_ssp(path)
    assert exp.step == 1e-3 and exp.stop == 5.0  # the OSP annotation
    flat = presliding_flat(fmu_dir, c_mass)
    got = {(c.source, c.target): c for c in system.connections}
    for c in flat.connections:
        g = got[(c.source, c.target)]
        assert g.factor == pytest.approx(c.factor, rel=1e-15) and g.offset == c.offset, c
    assert {i.name: i.parameters for i in system.instances} == {
        i.name: i.parameters for i in flat.instances}
    dev = isolated(_deviations, flat, system, 1.0, 1e-3)
    for name, (d, peak) in dev.items():
        assert d <= TOL * peak, (name, d, peak)


def test_a_folder_package_and_an_ssd_file_read_like_the_ssp(fmu_dir, c_mass, tmp_path):
    path = presliding_package(tmp_path / "p.ssp", fmu_dir, c_mass)
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(path) as zf:
        zf.extractall(folder)
    a, _ = read_ssp(path)
    for other in (folder, folder / "SystemStructure.ssd"):
        b, exp = read_ssp(other)
        assert b.connections == a.connections and exp.step == 1e-3
        assert [(i.name, i.fmu, i.parameters) for i in b.instances] == [
            (i.name, i.fmu, i.parameters) for i in a.instances]
        assert b.fmu_dir == folder / "resources"


# --- write(read(foreign)) --------------------------------------------------------------------
def _run_bits(system: System, stop: float, step: float) -> tuple:
    res = simulate(system, stop, step)
    return res.names, bits(res.time), bits(res.data.ravel())


@needs_c
def test_a_foreign_package_written_back_flat_runs_the_same(fmu_dir, inertia, tmp_path):
    system, _ = read_ssp(tustin_package(tmp_path / "servo.ssp", fmu_dir, inertia))
    flat = write_ssp(system, tmp_path / "flat.ssp", name="flat")
    with zipfile.ZipFile(flat) as zf:
        ssd = zf.read("SystemStructure.ssd").decode()
    assert ssd.count("<ssd:System ") == 1  # flat
    assert 'name="Drive.shaft"' in ssd and "LinearTransformation" in ssd
    back, _ = read_ssp(flat)
    assert back.instances == system.instances and back.connections == system.connections
    assert isolated(_run_bits, system, 0.5, 1e-3) == isolated(_run_bits, back, 0.5, 1e-3)


# --- malformed packages ----------------------------------------------------------------------
def _tustin_variant(old: str, new: str) -> str:
    ssd = tustin_ssd()
    assert old in ssd, old
    return ssd.replace(old, new, 1)


BAD = {
    "missing component": (
        lambda: _tustin_variant('startElement="sensor" startConnector="v_m" endElement="pid"',
                                'startElement="sensr" startConnector="v_m" endElement="pid"'),
        r"SystemStructure.ssd:\d+: ssd:Connection sensr.v_m -> pid.y: no element named "
        r"'sensr' in ssd:System 'ServoTest'"),
    "bad source path (..)": (
        lambda: tustin_ssd(shaft_source="../Inertia.fmu"),
        r"SystemStructure.ssd:\d+: ssd:Component 'shaft': source '../Inertia.fmu' leaves"),
    "bad source path (absolute)": (
        lambda: tustin_ssd(shaft_source="/tmp/Inertia.fmu"),
        r"SystemStructure.ssd:\d+: ssd:Component 'shaft': source '/tmp/Inertia.fmu' is an "
        r"absolute path"),
    "bad source path (URI)": (
        lambda: tustin_ssd(shaft_source="file:///tmp/Inertia.fmu"),
        r"ssd:Component 'shaft': source 'file:///tmp/Inertia.fmu' is not a relative URI"),
    "missing FMU": (
        lambda: tustin_ssd(shaft_source="resources/Inertia2.fmu"),
        r"ssd:Component 'shaft': source 'resources/Inertia2.fmu': no such file"),
    "wrong unit dimension (connector)": (
        lambda: _tustin_variant(_real("tau_load", "input", "Nm"),
                                _real("tau_load", "input", "N")),
        r"SystemStructure.ssd:\d+: ssd:Connector 'tau_load' of 'shaft': unit 'N' against the "
        r"FMU variable's 'N.m'.*does not match"),
    "unknown connector": (
        lambda: _tustin_variant('startElement="pid" startConnector="u"',
                                'startElement="pid" startConnector="u_out"'),
        r"SystemStructure.ssd:\d+: ssd:Connection pid.u_out -> sum.u_c: ssd:Component 'pid' "
        r"has no connector 'u_out'"),
    "connector the FMU lacks": (
        lambda: _tustin_variant(_real("u", "output", "Nm"),
                                _real("u", "output", "Nm") + _real("u2", "output")),
        r"SystemStructure.ssd:\d+: ssd:Connector 'u2' of 'pid': the FMU "
        r"PIDAngularVelocity.fmu has no variable 'u2'"),
    "wrong kind": (
        lambda: _tustin_variant(_real("v_m", "output", "rad/s"), _real("v_m", "input")),
        r"ssd:Connector 'v_m' of 'sensor': kind 'input' but the FMU variable is a output"),
    "duplicate names": (
        lambda: _tustin_variant('<ssd:Component name="ekf"', '<ssd:Component name="pid"'),
        r"SystemStructure.ssd:\d+: ssd:Component 'pid': a second element named 'pid' in "
        r"ssd:System 'ServoTest' \(the first at line \d+\)"),
    "flattened name clash": (
        lambda: tustin_ssd(root_extra='<ssd:Component name="Drive.shaft" '
                                      'source="resources/Inertia.fmu"/>'),
        r"ssd:Component 'Drive.shaft': flattens to instance name 'Drive.shaft', which "
        r".*SystemStructure.ssd:\d+: ssd:Component 'shaft' has too"),
    "bad version": (
        lambda: tustin_ssd(version="3.0"),
        r"SystemStructure.ssd:\d+: ssd:SystemStructureDescription 'ServoTest': version "
        r"'3.0' is not an SSP version"),
    "an FMI 3.0 type": (
        lambda: _tustin_variant(_real("r", "output", "rad/s"),
                                '<ssd:Connector name="r" kind="output"><ssc:Float32/>'
                                '</ssd:Connector>'),
        r"SystemStructure.ssd:\d+: ssc:Float32: Float32: an FMI 3.0 type"),
    "an array": (
        lambda: _tustin_variant(_real("r", "output", "rad/s"),
                                '<ssd:Connector name="r" kind="output"><ssc:Real/>'
                                '<ssc:Dimension size="3"/></ssd:Connector>'),
        r"SystemStructure.ssd:\d+: ssc:Dimension: Dimension: array connectors"),
    "a clock": (
        lambda: _tustin_variant(_real("r", "output", "rad/s"),
                                '<ssd:Connector name="r" kind="output"><ssc:Real/>'
                                '<ssd:Clock name="c"/></ssd:Connector>'),
        r"SystemStructure.ssd:\d+: ssd:Clock 'c': Clock: clocked connectors"),
    "a structural parameter": (
        lambda: _tustin_variant(_real("r", "output", "rad/s"),
                                _real("r", "output", "rad/s") + _real("n", "structuralParameter")),
        r"ssd:Connector 'n' of 'reference': kind='structuralParameter': structural parameters"),
    "Model Exchange": (
        lambda: _tustin_variant('implementation="CoSimulation"',
                                'implementation="ModelExchange"'),
        r"instance 'pid': PIDAngularVelocity.fmu is not a Model Exchange FMU \(it offers cs\)"),
    "not XML": (
        lambda: tustin_ssd()[:-40],
        r"SystemStructure.ssd: not well-formed XML"),
    "an unexpected element": (
        lambda: _tustin_variant("<ssd:Elements>", "<ssd:Elements><ssd:Componnent name='x'/>"),
        r"SystemStructure.ssd:\d+: ssd:Componnent 'x': unexpected element in ssd:Elements"),
    "two sources for an input": (
        lambda: _tustin_variant(_conn("reference.r", "pid.r"),
                                _conn("reference.r", "pid.r") + _conn("sensor.v_m", "pid.r")),
        r"SystemStructure.ssd:\d+: ssd:Connection sensor.v_m -> pid.r: feeds connector pid.r, "
        r"which ssd:Connection reference.r -> pid.r .* feeds already"),
    "two outputs joined": (
        lambda: _tustin_variant(_conn("reference.r", "pid.r"),
                                _conn("reference.r", "pid.r") + _conn("reference.r", "pid.u")),
        r"ssd:Connection reference.r -> pid.u: joins two connectors that both send data"),
}


@needs_c
@pytest.mark.parametrize("case", sorted(BAD))
def test_a_malformed_package_is_one_error_naming_element_and_file(case, fmu_dir, inertia,
                                                                  tmp_path):
    make, pattern = BAD[case]
    path = tustin_package(tmp_path / "bad.ssp", fmu_dir, inertia, ssd=make())
    with pytest.raises(TopologyError, match=pattern) as err:
        read_ssp(path)
    assert str(path) in str(err.value)


BAD_PARAMETERS = {
    "wrong type": ({"MotorInertia": ("Boolean", True, None)},
                   r"Drive.ssv:\d+: ssv:Parameter 'MotorInertia' \(mapped by .*Drive.ssm:\d+: "
                   r"ssm:MappingEntry 'MotorInertia' -> 'shaft.J'\): parameter 'shaft.J' -> "
                   r"Drive.shaft.J: a Boolean value for a Real variable"),
    "wrong unit dimension": ({"MotorInertia": ("Real", 0.1, "kg.m")},
                             r"Drive.ssv:\d+: ssv:Parameter 'MotorInertia' \(mapped .*\): "
                             r"parameter 'shaft.J' -> Drive.shaft.J: .*unit 'kg.m' \(kg.m\) "
                             r"does not match unit 'kg.m2'"),
}


@needs_c
@pytest.mark.parametrize("case", sorted(BAD_PARAMETERS))
def test_a_bad_parameter_value_names_parameter_and_file(case, fmu_dir, inertia, tmp_path):
    values, pattern = BAD_PARAMETERS[case]
    files = {"resources/Drive.ssv": _ssv("Drive", {**DRIVE_VALUES, **values})}
    path = tustin_package(tmp_path / "bad.ssp", fmu_dir, inertia, files=files)
    with pytest.raises(TopologyError, match=pattern):
        read_ssp(path)


@needs_c
def test_a_start_value_for_an_input_is_set_unless_a_connection_feeds_it(fmu_dir, inertia,
                                                                        tmp_path):
    files = {"resources/ServoTest.ssv": _ssv("ServoTest", {
        **ROOT_VALUES, "pid.r_dot": ("Real", 0.5, None), "pid.r": ("Real", 0.5, None)})}
    system, _ = read_ssp(tustin_package(tmp_path / "p.ssp", fmu_dir, inertia, files=files))
    assert system.instance("pid").parameters["r_dot"] == 0.5  # unconnected: held there
    assert "r" not in system.instance("pid").parameters  # connected: the connection wins


# --- extraction ------------------------------------------------------------------------------
def _zip_with(path: Path, members: list[tuple[zipfile.ZipInfo, bytes]]) -> Path:
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("SystemStructure.ssd", gain_ssd(1.0, 0.0))
        for info, data in members:
            zf.writestr(info, data)
    return path


def test_zip_members_that_are_links_or_escape_are_refused(tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", None)
    link = zipfile.ZipInfo("resources/Gain.fmu")
    link.create_system = 3
    link.external_attr = (stat.S_IFLNK | 0o777) << 16
    cases = {
        "symbolic link": ([(link, b"/etc/passwd")], "is a symbolic link"),
        "..": ([(zipfile.ZipInfo("resources/../../evil.txt"), b"x")], "climbs out"),
        "absolute": ([(zipfile.ZipInfo("/evil.txt"), b"x")], "absolute name"),
    }
    for name, (members, pattern) in cases.items():
        path = _zip_with(tmp_path / f"{name}.ssp", members)
        with pytest.raises(TopologyError, match=pattern):
            read_ssp(path)
    assert not (tmp_path / "evil.txt").exists()
    assert list((tmp_path / "tmp").iterdir()) == []  # removed after each error


def test_each_opening_extracts_into_its_own_private_folder_removed_at_close(fmu_dir,
                                                                            tmp_path):
    fmus = gain_fmus(fmu_dir)
    path = make_package(tmp_path / "lt.ssp", gain_ssd(2.0, 0.0), fmus=fmus)
    with open_ssp(path) as a, open_ssp(path) as b:
        assert a.package.root != b.package.root
        for p in (a.package.root, b.package.root):
            assert stat.S_IMODE(p.stat().st_mode) == 0o700
            assert (p / "resources" / "Gain.fmu").is_file()
    assert not a.package.root.exists() and not b.package.root.exists()


def _private_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", None)
    return tmp


def test_a_member_nothing_refers_to_is_never_extracted(fmu_dir, tmp_path, monkeypatch):
    tmp = _private_tmp(tmp_path, monkeypatch)
    path = make_package(tmp_path / "lt.ssp", gain_ssd(2.0, 0.0), fmus=gain_fmus(fmu_dir))
    with zipfile.ZipFile(path, "a", zipfile.ZIP_DEFLATED) as zf:  # 32 MiB in 32 KiB
        zf.writestr("resources/bomb.bin", bytes(32 << 20))
    with open_ssp(path) as opened:
        written = sorted(p.relative_to(opened.package.root).as_posix()
                         for p in opened.package.root.rglob("*") if p.is_file())
        assert written == ["SystemStructure.ssd", "resources/Gain.fmu",
                           "resources/Signal Generator.fmu"]
    assert list(tmp.iterdir()) == []


def test_a_member_beyond_the_size_cap_is_refused_before_it_is_written(fmu_dir, tmp_path,
                                                                     monkeypatch, capsys):
    from cosim import cli
    from cosim.ssp import package

    tmp = _private_tmp(tmp_path, monkeypatch)
    monkeypatch.setattr(package, "CAP_FLOOR", 1 << 20)
    fmus = {"resources/Gain.fmu": fmu_dir / "Gain.fmu"}
    path = make_package(tmp_path / "lt.ssp", gain_ssd(2.0, 0.0), fmus=fmus)
    with zipfile.ZipFile(path, "a", zipfile.ZIP_DEFLATED) as zf:  # 8 MiB used, 8 KiB stored
        zf.writestr("resources/Signal Generator.fmu", bytes(8 << 20))
    with zipfile.ZipFile(path) as zf:
        ssd, bomb = zf.getinfo("SystemStructure.ssd"), zf.getinfo(
            "resources/Signal Generator.fmu")
    cap = max(1 << 20, 100 * (ssd.compress_size + bomb.compress_size))  # 100 x, >= 1 MiB
    with pytest.raises(TopologyError, match=f"Generator.fmu' would extract to 8388608 bytes "
                       rf"\({ssd.file_size} extracted before it\): beyond the cap of {cap} "):
        read_ssp(path)
    assert list(tmp.iterdir()) == []
    assert cli.main(["run", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "beyond the cap" in err[0]


def _cli(args: list[str], cwd: Path, env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "cosim.cli", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_two_runs_of_one_package_at_once_both_succeed_and_leave_no_folder(fmu_dir, tmp_path):
    fmus = gain_fmus(fmu_dir)
    path = make_package(tmp_path / "lt.ssp", gain_ssd(2.0, 1.0), fmus=fmus)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {**os.environ, "TMPDIR": str(tmp), "PYTHONPATH": str(REPO)}
    runs = [_cli(["run", str(path), "--step", "1e-3", "--csv", str(tmp_path / f"{k}.csv")],
                 tmp_path, env) for k in range(2)]
    for p in runs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    a, b = ((tmp_path / f"{k}.csv").read_text() for k in range(2))
    assert a == b and len(a.splitlines()) == 1 + 1001
    assert list(tmp.iterdir()) == []  # the package and FMU extractions are gone
    bad = make_package(tmp_path / "bad.ssp", gain_ssd(2.0, 1.0).replace(
        'name="gain"', 'name="source"'), fmus=fmus)
    p = _cli(["run", str(bad), "--step", "1e-3"], tmp_path, env)
    _, err = p.communicate(timeout=300)
    assert p.returncode == 2 and err.startswith("cosim: error: ") and "a second element" in err
    assert "Traceback" not in err
    assert list(tmp.iterdir()) == []  # also after the error


@pytest.mark.slow
def test_cosim_run_takes_an_ssd_file_or_a_folder(fmu_dir, tmp_path):
    path = make_package(tmp_path / "lt.ssp", gain_ssd(2.0, 1.0), fmus=gain_fmus(fmu_dir))
    folder = tmp_path / "lt"
    with zipfile.ZipFile(path) as zf:
        zf.extractall(folder)
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    csvs = []
    for k, arg in enumerate((path, folder, folder / "SystemStructure.ssd")):
        csvs.append(tmp_path / f"{k}.csv")
        p = _cli(["run", str(arg), "--step", "1e-2", "--csv", str(csvs[-1])], tmp_path, env)
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    texts = [c.read_text() for c in csvs]
    assert texts[0] == texts[1] == texts[2] and len(texts[0].splitlines()) == 1 + 101


def test_cosim_run_reports_the_topology_error_of_a_malformed_package(fmu_dir, tmp_path,
                                                                     capsys):
    import re

    from cosim.cli import main

    fmus = gain_fmus(fmu_dir)
    bad = make_package(tmp_path / "bad.ssp", gain_ssd(2.0, 1.0).replace('version="1.0" name="lt"',
                                                                        'version="1.1" name="lt"'),
                       fmus=fmus)
    assert main(["run", str(bad), "--step", "1e-3"]) == 2  # bad input: one line, no traceback
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert re.search(r"^cosim: error: .*bad.ssp/SystemStructure.ssd:\d+: .*version '1.1'", line)


def _with_steps(ssd: str, oms: str | None, osp: str | None, own: str | None) -> str:
    anns = ""
    if osp:
        anns += (f'<ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm xmlns:osp='
                 f'"https://opensimulationplatform.com/xsd/OspConfiguration">'
                 f'<osp:FixedStepAlgorithm baseStepSize="{osp}"/></osp:Algorithm>'
                 f'</ssc:Annotation>')
    if own:
        anns += (f'<ssc:Annotation type="org.frictioncosim.step"><fcs:StepSize xmlns:fcs='
                 f'"https://frictioncosim.org/ssp" value="{own}"/></ssc:Annotation>')
    if anns:
        ssd = ssd.replace('stopTime="1.0"/>', f'stopTime="1.0"><ssd:Annotations>{anns}'
                                               f'</ssd:Annotations></ssd:DefaultExperiment>')
    if oms:
        ssd = ssd.replace("    </ssd:Connections>\n  </ssd:System>", f"""    </ssd:Connections>
    <ssd:Annotations><ssc:Annotation type="org.openmodelica"><oms:Annotations xmlns:oms=
      "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd">
      <oms:SimulationInformation><oms:FixedStepMaster description="oms-ma" stepSize="{oms}"
      relativeTolerance="1e-4"/></oms:SimulationInformation></oms:Annotations>
    </ssc:Annotation></ssd:Annotations>
  </ssd:System>""")
    return ssd


@pytest.mark.parametrize("oms,osp,own,step", [
    ("0.001", None, None, 1e-3), ("0.001", "0.002", None, 2e-3),
    ("0.001", "0.002", "0.0005", 5e-4), (None, None, None, None)])
def test_the_step_comes_from_the_annotations_this_projects_first(oms, osp, own, step,
                                                                 fmu_dir, tmp_path):
    ssd = _with_steps(gain_ssd(1.0, 0.0), oms, osp, own)
    with open_ssp(make_package(tmp_path / "s.ssp", ssd, fmus=gain_fmus(fmu_dir))) as opened:
        assert opened.experiment.step == step
        disagree = [w for w in opened.warnings if "other annotations say" in w]
    assert len(disagree) == (1 if len({oms, osp, own} - {None}) > 1 else 0)


def test_the_implementation_attribute_selects_the_interface_both_ways(fmu_dir, tmp_path):
    """An instance run as Model Exchange is written implementation="ModelExchange" and read
    back so; one left to the master ("any") is written without the attribute."""
    from c_fmu.build import build_c_fmu, unavailable_reason

    if unavailable_reason():
        pytest.skip(unavailable_reason())
    from cosim.engine.system import Connection, Instance, System
    from cosim.ssp import read_ssp, write_ssp

    mass = build_c_fmu("Mass", tmp_path)  # CS and ME
    system = System((Instance("drive", "Gain", {"K": 0.0, "y0": 1.0}),
                     Instance("me", str(mass), interface="me"), Instance("any", str(mass))),
                    (Connection("drive.y", "me.f"), Connection("drive.y", "any.f")),
                    fmu_dir=fmu_dir)
    path = write_ssp(system, tmp_path / "both.ssp")
    import zipfile

    ssd = zipfile.ZipFile(path).read("SystemStructure.ssd").decode()
    assert ssd.count('implementation="ModelExchange"') == 1 and "CoSimulation" not in ssd
    back, _ = read_ssp(path, extract_to=tmp_path / "x")
    assert {i.name: i.interface for i in back.instances} == {"drive": None, "me": "me",
                                                             "any": None}
    assert back.validate().interfaces == {"drive": "cs", "me": "me", "any": "cs"}


# --- OMSimulator's and libcosim's ways of writing a package, with the project's FMUs ----------
# (their own test packages: python -m cosim.hosts.foreign_packages, where a user has them)
MAPPED_INPUT_SSD = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {NS} version="2.0" name="default">
  <ssd:System name="default">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding source="resources/set.ssv">
        <ssd:ParameterMapping source="resources/map.ssm"/>
      </ssd:ParameterBinding>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="g" source="resources/Gain.fmu">
        <ssd:Connectors>{_real("u", "input")}{_real("y", "output")}{_real("K", "parameter")}
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="h" source="resources/Gain.fmu">
        <ssd:Connectors>{_real("u", "input")}{_real("y", "output")}</ssd:Connectors>
        <ssd:ParameterBindings>{_inline("fed", {"u": 7.0})}</ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>{_conn("g.y", "h.u")}</ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="1.0"/>
</ssd:SystemStructureDescription>"""
MAPPING = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssm:ParameterMapping {NS} version="2.0">
  <ssm:MappingEntry source="u_set" target="g.u">
    <ssc:LinearTransformation factor="2" offset="10"/></ssm:MappingEntry>
  <ssm:MappingEntry source="k_set" target="g.K">
    <ssc:LinearTransformation factor="4" offset="5"/></ssm:MappingEntry>
</ssm:ParameterMapping>"""


def _outputs(system: System, stop: float, step: float, names: tuple[str, ...]
             ) -> dict[str, np.ndarray]:
    res = simulate(system, stop, step)
    return {n: res[n] for n in names}


def test_an_input_start_value_through_a_mapping_is_set_and_held(fmu_dir, tmp_path):
    """OMSimulator's LinearTransformation3 with the project's Gain: the input g.u gets
    2 * 2 + 10 = 14 and K 2 * 4 + 5 = 13 through the mapping, so g.y = 182 at every point;
    h.u is fed by g.y, so its own start value 7 is overridden."""
    files = {"resources/set.ssv": _ssv("parameters", {"u_set": ("Real", 2.0, None),
                                                      "k_set": ("Real", 2.0, None)}),
             "resources/map.ssm": MAPPING}
    path = make_package(tmp_path / "mapped.ssp", MAPPED_INPUT_SSD, files,
                        {"resources/Gain.fmu": fmu_dir / "Gain.fmu"})
    system, _ = read_ssp(path)
    assert system.instance("g").parameters == {"u": 14.0, "K": 13.0}
    assert system.instance("h").parameters == {}
    out = isolated(_outputs, system, 1.0, 0.1, ("g.y", "h.y"))
    assert len(out["g.y"]) == 11
    np.testing.assert_array_equal(out["g.y"], np.full(11, 182.0))
    np.testing.assert_array_equal(out["h.y"], np.full(11, 182.0))


def system_ends_ssd(empty: bool = True) -> str:
    """import_export_parameters1's way with the project's Gain: connections from and to the
    enclosing system written with startElement="" / endElement="" (``empty``; else without
    the attribute), the values bound to the system's input and parameter connectors."""
    start, end = ('startElement="" ', 'endElement="" ') if empty else ("", "")
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {NS} version="1.0" name="ends">
  <ssd:System name="co_sim">
    <ssd:Connectors>{_real("In", "input")}{_real("k", "parameter")}{_real("Out", "output")}
    </ssd:Connectors>
    <ssd:ParameterBindings>{_inline("parameters", {"In": -2.0, "k": 3.0})}
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="g" source="resources/Gain.fmu">
        <ssd:Connectors>{_real("u", "input")}{_real("y", "output")}{_real("K", "parameter")}
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection {start}startConnector="k" endElement="g" endConnector="K"/>
      <ssd:Connection {start}startConnector="In" endElement="g" endConnector="u"/>
      <ssd:Connection startElement="g" startConnector="y" {end}endConnector="Out"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="1.0"/>
</ssd:SystemStructureDescription>"""


def test_an_empty_start_or_end_element_is_the_enclosing_system(fmu_dir, tmp_path):
    fmus = {"resources/Gain.fmu": fmu_dir / "Gain.fmu"}
    path = make_package(tmp_path / "ends.ssp", system_ends_ssd(), fmus=fmus)
    system, _ = read_ssp(path)
    assert system.instance("g").parameters == {"K": 3.0, "u": -2.0}
    out = isolated(_outputs, system, 1.0, 0.1, ("g.y",))
    np.testing.assert_array_equal(out["g.y"], np.full(11, -6.0))
    absent, _ = read_ssp(make_package(tmp_path / "absent.ssp", system_ends_ssd(False), fmus=fmus))
    assert (absent.instances, absent.connections) == (system.instances, system.connections)


def loop_ssd(version: str = "1.0", stop: str = ' stopTime="1.0"') -> str:
    """Two gains fed back onto each other (libcosim's demo.ssp has such a loop): a: y = 0.5 u
    + 1, b: y = -0.5 u, so a.y = 1 / (1 + 0.25) = 0.8 and b.y = -0.4 at the fixed point."""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {NS} version="{version}" name="loop">
  <ssd:System name="loop">
    <ssd:Elements>
      <ssd:Component name="a" source="resources/Gain.fmu">
        <ssd:Connectors>{_real("u", "input")}{_real("y", "output")}</ssd:Connectors>
        <ssd:ParameterBindings>{_inline("a", {"K": 0.5, "y0": 1.0})}</ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="b" source="resources/Gain.fmu">
        <ssd:Connectors>{_real("u", "input")}{_real("y", "output")}</ssd:Connectors>
        <ssd:ParameterBindings>{_inline("b", {"K": -0.5})}</ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>{_conn("a.y", "b.u")}{_conn("b.y", "a.u")}</ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0"{stop}/>
</ssd:SystemStructureDescription>"""


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    import csv

    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    data = np.array(rows[1:], dtype=float)
    return {h.rsplit(" [", 1)[0]: data[:, j] for j, h in enumerate(rows[0])}


def test_an_algebraic_loop_runs_from_the_cli_when_told_to_iterate(fmu_dir, tmp_path, capsys):
    from cosim.cli import main

    path = make_package(tmp_path / "loop.ssp", loop_ssd(),
                        fmus={"resources/Gain.fmu": fmu_dir / "Gain.fmu"})
    assert main(["run", str(path), "--step", "0.1"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "algebraic loop" in line and "cosim run --algebraic-loops iterate" in line
    for loops in ("iterate", "aitken"):
        csv = tmp_path / f"{loops}.csv"
        assert isolated(main, ["run", str(path), "--step", "0.1", "--algebraic-loops", loops,
                               "--csv", str(csv)]) == 0
        out = _read_csv(csv)
        assert len(out["a.y"]) == 11
        np.testing.assert_allclose(out["a.y"], 0.8, rtol=0, atol=1e-9)  # tolerance 1e-10
        np.testing.assert_allclose(out["b.y"], -0.4, rtol=0, atol=1e-9)


@pytest.mark.parametrize("version,stop,args,missing,give", [
    ("2.0", ' stopTime="1.0"', [], r"no communication step \(SSP 2.0 has no standard step",
     "give --step$"),
    ("1.0", "", ["--step", "0.1"], r"no stop time \(its ssd:DefaultExperiment has no stopTime\)$",
     "give --stop$"),
    ("1.0", "", [], r"no stop time .* and no communication step \(SSP 1.0", "give --stop and "
     "--step$")])
def test_cosim_run_names_what_the_package_lacks(version, stop, args, missing, give, fmu_dir,
                                                tmp_path, capsys):
    import re

    from cosim.cli import main

    path = make_package(tmp_path / "p.ssp", loop_ssd(version, stop),
                        fmus={"resources/Gain.fmu": fmu_dir / "Gain.fmu"})
    assert main(["run", str(path), *args]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    head, _, tail = line.rpartition(": ")
    assert re.search(missing, head) and re.search(give, tail), line


def test_an_unreadable_fmu_is_named_by_its_package_member(fmu_dir, tmp_path, capsys):
    from cosim.cli import main

    path = make_package(tmp_path / "bad.ssp", loop_ssd(), files={"resources/Gain.fmu": "no"})
    pattern = (r"bad.ssp/SystemStructure.ssd:\d+: ssd:Component 'a': FMU file '\S*bad.ssp/"
               r"resources/Gain.fmu' cannot be read: BadZipFile")
    with pytest.raises(TopologyError, match=pattern):
        read_ssp(path)
    assert main(["run", str(path), "--step", "0.1"]) == 2
    import re

    assert re.search(pattern, capsys.readouterr().err)
