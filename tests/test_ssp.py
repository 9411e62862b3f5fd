"""SSP packages (``cosim.ssp``), the topology registry, ``cosim export-ssp`` / ``cosim run
FILE.ssp``, the libcosim parity check and exchangeability of the friction model.

Co-simulations run in forked children (``conftest.isolated``).
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from c_fmu.build import build_c_fmu, unavailable_reason
from conftest import REPO, bits, fast_lane, in_dir, isolated
from fmpy.ssp.ssd import read_ssd, validate_tree
from lxml import etree

from cosim.engine.master import simulate
from cosim.engine.system import Connection, Instance, System
from cosim.hosts.libcosim_parity import (
    compare,
    libcosim_available,
    run_libcosim_isolated,
    step_ns,
)
from cosim.ssp import NS, Experiment, read_ssp, write_ssp
from cosim.topologies import TOPOLOGIES, topology
from cosim.topologies.presliding import presliding_loop

C_REASON = unavailable_reason()


def _export(name, fmu_dir, tmp_path):
    top = topology(name)
    system = in_dir(top.build(), fmu_dir)
    path = write_ssp(system, tmp_path / f"{name}.ssp", name=name,
                     experiment=Experiment(0.0, top.stop, top.step))
    return system, path


# the fast lane: one topology of each paper and the reduced loop
FAST_TRIPS = {"ddvc_arc_step", "hdd_fig7_comp_observer", "presliding", "presliding_reduced",
              "tustin_sine_wfc"}


@pytest.mark.parametrize("name", fast_lane(sorted(TOPOLOGIES), FAST_TRIPS))
def test_round_trip_system_ssp_system_is_equal(name, fmu_dir, tmp_path):
    system, path = _export(name, fmu_dir, tmp_path)
    back, exp = read_ssp(path, extract_to=tmp_path / "x")
    assert back.instances == system.instances
    assert back.connections == system.connections
    # parameters come back bitwise (repr of doubles), with the FMUs' own types
    for a, b in zip(system.instances, back.instances):
        for k, v in a.parameters.items():
            assert bits([v]) == bits([b.parameters[k]]), f"{name}: {a.name}.{k}"
    top = topology(name)
    assert exp == Experiment(0.0, top.stop, top.step)
    # every FMU is in the package once, under resources/
    with zipfile.ZipFile(path) as zf:
        fmus = {n for n in zf.namelist() if n.endswith(".fmu")}
    assert fmus == {f"resources/{i.fmu}.fmu" for i in system.instances}
    assert (back.fmu_dir / f"{system.instances[0].fmu}.fmu").exists()
    assert step_annotations(path) == {"osp": top.step, "oms": top.step, "fcs": top.step}
    # one parameter set name, the package's, on every component: a master that applies a
    # set by name (Ecos --parameterSet NAME) applies every component's
    assert parameter_set_names(path) == {i.name: name for i in system.instances if i.parameters}


def parameter_set_names(path):
    """Component -> the name of its bound ssv:ParameterSet (inline or in its .ssv file)."""
    with zipfile.ZipFile(path) as zf:
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
        out = {}
        for comp in root.iter(f"{{{NS['ssd']}}}Component"):
            for b in comp.iter(f"{{{NS['ssd']}}}ParameterBinding"):
                ps = (etree.fromstring(zf.read(b.get("source"))) if b.get("source") else
                      b.find("ssd:ParameterValues/ssv:ParameterSet", NS))
                out[comp.get("name")] = ps.get("name")
    return out


def step_annotations(path):
    """The master step in each annotation of an exported SSD, checked for the shape each
    master reads: libcosim the OSP algorithm on DefaultExperiment; OMSimulator the first
    ssc:Annotation of the root system, by prefixed names (pugixml), a FixedStepMaster with
    the description oms-ma that selects its fixed-step master; this project its own."""
    with zipfile.ZipFile(path) as zf:
        raw = zf.read("SystemStructure.ssd")
    root = etree.fromstring(raw)
    ns = {**NS, "oms": NS["oms"]}
    de = root.find("ssd:DefaultExperiment", ns)
    osp = de.findall("ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']"
                     "/osp:Algorithm/osp:FixedStepAlgorithm", ns)
    fcs = de.findall("ssd:Annotations/ssc:Annotation[@type='org.frictioncosim.step']"
                     "/fcs:StepSize", ns)
    first = root.find("ssd:System/ssd:Annotations/ssc:Annotation", ns)
    assert first is not None and first.get("type") == "org.openmodelica"
    oms = first.findall("oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster", ns)
    assert len(osp) == len(fcs) == len(oms) == 1
    assert oms[0].get("description") == "oms-ma" and float(oms[0].get("relativeTolerance")) > 0
    text = raw.decode()
    for tag in ("<ssc:Annotation type=\"org.openmodelica\">", "<oms:Annotations>",
                "<oms:SimulationInformation>", "<oms:FixedStepMaster "):
        assert tag in text, tag  # OMSimulator matches these prefixed names literally
    assert 'xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/' \
           'schema/oms.xsd"' in text
    return {"osp": float(osp[0].get("baseStepSize")), "oms": float(oms[0].get("stepSize")),
            "fcs": float(fcs[0].get("value"))}


def test_an_instance_step_survives_the_round_trip(fmu_dir, tmp_path):
    """Multi-rate topology data (a PID at 2 ms) is kept in an annotation of its component."""
    system = in_dir(presliding_loop(1e3), fmu_dir).replace_instance("pid", step=2e-3)
    path = write_ssp(system, tmp_path / "multirate.ssp")
    back, _ = read_ssp(path, extract_to=tmp_path / "x")
    assert {i.name: i.step for i in back.instances} == {
        "reference": None, "pid": 2e-3, "mass": None, "friction": None}


def test_ssd_validates_against_the_ssp_schema_and_fmpy_reads_it(fmu_dir, tmp_path):
    _, path = _export("hdd_fig7_comp_observer", fmu_dir, tmp_path)
    ssd = read_ssd(str(path), validate=True)  # fmpy's SSP 1.0 schema
    comps = {c.name: c for c in ssd.system.elements}
    assert set(comps) == {"reference", "ptos", "amplifier", "vcm", "friction", "observer",
                          "compensator"}
    kinds = {c.name: c.kind for c in comps["vcm"].connectors}
    assert kinds["i"] == "input" and kinds["y"] == "output" and kinds["k_t"] == "parameter"
    assert {u.name for u in ssd.units} >= {"m", "m/s", "A", "N"}


def transformed_system(fmu_dir, inertia):
    """Factor and offset on Real connections (also Integer -> Real), a Boolean mapping."""
    drive = Instance("drive", "Gain", {"K": 0.0, "y0": 4.0 * np.pi})
    return System(
        (drive, Instance("A", str(inertia), {"J": 1.0}), Instance("B", str(inertia), {"J": 2.0}),
         Instance("turns", "Gain", {"K": 1.0})),
        (Connection("drive.y", "A.tau"), Connection("drive.y", "B.tau", 0.5, 0.25),
         Connection("A.held", "B.locked", mapping=((0, 1), (1, 0))),
         Connection("A.revolutions", "turns.u", 2.0, -1.0)), fmu_dir=fmu_dir)


@pytest.mark.skipif(C_REASON is not None, reason=f"C test FMUs: {C_REASON}")
def test_transformed_connections_survive_the_round_trip(fmu_dir, tmp_path):
    inertia = build_c_fmu("Inertia", tmp_path, ("cs",))
    system = transformed_system(fmu_dir, inertia)
    path = write_ssp(system, tmp_path / "t.ssp", experiment=Experiment(0.0, 1.0, 1e-2))
    with zipfile.ZipFile(path) as zf:
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
    lts = root.findall(".//ssd:Connection/ssc:LinearTransformation", NS)
    assert [(lt.get("factor"), lt.get("offset")) for lt in lts] == [("0.5", "0.25"),
                                                                    ("2.0", "-1.0")]
    entries = root.findall(".//ssd:Connection/ssc:BooleanMappingTransformation/ssc:MapEntry",
                           NS)
    assert [(e.get("source"), e.get("target")) for e in entries] == [("false", "true"),
                                                                      ("true", "false")]
    back, _ = read_ssp(path)
    assert back.connections == system.connections
    assert [(i.name, i.parameters) for i in back.instances] == [
        (i.name, i.parameters) for i in system.instances]
    assert isolated(_run_bits, system, 1.0, 1e-2, "exact") == isolated(
        _run_bits, back, 1.0, 1e-2, "exact")


def test_parameters_can_go_to_ssv_files_beside_the_ssd(fmu_dir, tmp_path):
    system, inline = _export("presliding", fmu_dir, tmp_path)
    top = topology("presliding")
    path = write_ssp(system, tmp_path / "ssv.ssp", name="presliding",
                     experiment=Experiment(0.0, top.stop, top.step), parameter_files=True)
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
        ssv = etree.fromstring(zf.read("mass.ssv"))
    assert {f"{i.name}.ssv" for i in system.instances} <= names
    sources = [b.get("source") for b in root.iter(f"{{{NS['ssd']}}}ParameterBinding")]
    assert sources == [f"{i.name}.ssv" for i in system.instances if i.parameters]
    assert root.find(".//ssd:ParameterValues", NS) is None
    validate_tree(ssv, "SystemStructureParameterValues.xsd")
    assert ssv.find(".//ssv:Parameter[@name='x0']/ssv:Real", NS).get("unit") == "m"
    assert set(parameter_set_names(path).values()) == {"presliding"}
    back, exp = read_ssp(path)
    assert back.instances == system.instances and back.connections == system.connections
    assert exp == Experiment(0.0, top.stop, top.step)
    if LIBCOSIM is None:  # libcosim reads the component bindings' .ssv sources too
        outputs = ["mass.x", "pid.u", "friction.F"]
        _, a = run_libcosim_isolated(inline, 0.2, top.step, outputs)
        _, b = run_libcosim_isolated(path, 0.2, top.step, outputs)
        assert bits(a[1:].ravel()) == bits(b[1:].ravel())
        assert a[1, 0] < -0.99  # x0 = -1 m from the package, not the FMU's 0


def _run_bits(system, stop, step, mode):
    res = simulate(system, stop, step, mode=mode)
    return res.names, bits(res.time), bits(res.data.ravel())


@pytest.mark.parametrize("name,stop", [("presliding", 0.3),
                                       pytest.param("tustin_sine_wfc", 0.3,
                                                    marks=pytest.mark.slow),
                                       pytest.param("hdd_fig7_comp_observer", 0.002,
                                                    marks=pytest.mark.slow)])
@pytest.mark.parametrize("mode", ["exact", "delayed"])
def test_run_from_ssp_equals_run_from_data_bitwise(name, stop, mode, fmu_dir, tmp_path):
    system, path = _export(name, fmu_dir, tmp_path)
    back, exp = read_ssp(path, extract_to=tmp_path / "x")
    direct = isolated(_run_bits, system, stop, exp.step, mode)
    from_ssp = isolated(_run_bits, back, stop, exp.step, mode)
    assert direct == from_ssp


@pytest.mark.slow  # the fast lane's round trips cover the package; this adds the CLI
def test_cli_export_ssp_then_run_ssp(fmu_dir, tmp_path):
    ssp = tmp_path / "p.ssp"
    csv = tmp_path / "p.csv"
    run = [sys.executable, "-m", "cosim.cli"]
    out = subprocess.run(run + ["export-ssp", "presliding", "-o", str(ssp)], cwd=REPO,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    out = subprocess.run(run + ["run", str(ssp), "--stop", "0.2", "--csv", str(csv)],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    rows = csv.read_text().splitlines()
    assert rows[0].startswith("time [s],reference.r [m]")
    assert len(rows) == 1 + 201
    out = subprocess.run(run + ["export-ssp", "--list"], cwd=REPO, capture_output=True,
                         text=True, timeout=60)
    assert "tustin_sine_wfc" in out.stdout and "hdd_fig7_comp_ideal" in out.stdout


# --- libcosim ------------------------------------------------------------------------------
LIBCOSIM = libcosim_available()


def _parity(name, horizon, fmu_dir, work):
    return [dataclasses.asdict(r) for r in compare(name, horizon, fmu_dir, work)]


@pytest.mark.skipif(LIBCOSIM is not None, reason=f"libcosimpy cannot be imported: {LIBCOSIM}")
@pytest.mark.parametrize("name,horizon", [("presliding", 0.5),
                                          pytest.param("tustin_sine_wfc", 2.0,
                                                       marks=pytest.mark.slow),
                                          pytest.param("hdd_fig7_comp_ideal", 0.003,
                                                       marks=pytest.mark.slow)])
def test_libcosim_agrees_with_delayed_mode_to_round_off(name, horizon, fmu_dir, tmp_path):
    """Same SSP, same step (integer ns): libcosim's fixed-step algorithm and this master's
    delayed mode differ only by round-off (measured <= 2e-13 relative to each output's peak,
    from the time points k * step_ns * 1e-9 against k * step)."""
    rows = isolated(_parity, name, horizon, fmu_dir, tmp_path)
    assert rows and all(r["n_steps"] == round(horizon / topology(name).step) for r in rows)
    for r in rows:
        assert math.isfinite(r["max_abs"]), r
        assert r["max_rel"] <= 1e-12, r


def _delayed(system, stop, step):
    res = simulate(system, stop, step, mode="delayed")
    names = [n for n, t in zip(res.names, res.types) if t == "Real"]
    return names, np.column_stack([res[n] for n in names])


@pytest.mark.skipif(LIBCOSIM is not None, reason=f"libcosimpy cannot be imported: {LIBCOSIM}")
@pytest.mark.skipif(C_REASON is not None, reason=f"C test FMUs: {C_REASON}")
def test_libcosim_reads_the_linear_transformation_we_write(fmu_dir, tmp_path):
    """The C mass in the presliding loop needs factor -1 on the friction connection: in
    libcosim as here (delayed mode), to round-off; without the factor it would diverge."""
    mass = build_c_fmu("Mass", tmp_path, ("cs",))
    base = in_dir(presliding_loop(1e3), fmu_dir)
    p = base.instance("mass").parameters
    system = base.swap_fmu("mass", str(mass), {"m": p["m"], "s_start": p["x0"],
                                               "v_start": p["v0"]},
                           ports={"x": "s", "u": "f", "F": "f_load"}, factors={"f_load": -1.0})
    path = write_ssp(system, tmp_path / "c.ssp", experiment=Experiment(0.0, 0.5, 1e-3))
    back, _ = read_ssp(path)
    names, ours = isolated(_delayed, back, 0.5, 1e-3)
    _, theirs = run_libcosim_isolated(path, 0.5, 1e-3, names)
    for j, name in enumerate(names):
        peak = np.max(np.abs(ours[1:, j]))
        assert np.max(np.abs(ours[1:, j] - theirs[1:, j])) <= 1e-12 * max(peak, 1e-300), name
    assert np.max(np.abs(ours[1:, names.index("mass.v")])) > 1.0  # the loop moves


def test_step_in_nanoseconds():
    assert step_ns(1e-3) == 1_000_000 and step_ns(1e-5) == 10_000
    with pytest.raises(ValueError):
        step_ns(1.5e-10)


# --- exchangeability ------------------------------------------------------------------------
FRICTION_VARIANTS = {
    "LuGreTranslational": {"sigma0": 1e5, "sigma1": 300.0, "sigma2": 0.0, "Fc": 1.0,
                           "Fs": 1.2, "vs": 1e-2, "z0": 0.0},
    "TustinFrictionTranslational": {"c0": 1.0, "c1": 0.0, "c2": 0.2, "c3": 1e-2, "c4": 2.0,
                                    "v_s": 1e-3, "d_s": 1e3},
}


def _loop_with(fmu_dir, model, params, stop):
    system = in_dir(presliding_loop(), fmu_dir).replace_instance(
        "friction", fmu=model, parameters=params)
    system.validate()  # units, causality, ranges
    res = simulate(system, stop, 1e-3)
    return res["pid.e"], res["friction.F"], res.error is None


@pytest.mark.parametrize("model", sorted(FRICTION_VARIANTS))
def test_presliding_loop_runs_with_another_friction_model(model, fmu_dir):
    """One instance changed, same connections: the I-PD still brings the mass from -1 m to
    0 m (the Coulomb level 1 N is the same in all three models)."""
    base = in_dir(presliding_loop(), fmu_dir)
    swapped = base.replace_instance("friction", fmu=model,
                                    parameters=FRICTION_VARIANTS[model])
    assert swapped.connections == base.connections
    assert [i.name for i in swapped.instances] == [i.name for i in base.instances]
    e, F, ok = isolated(_loop_with, fmu_dir, model, FRICTION_VARIANTS[model], 3.0)
    assert ok and np.all(np.isfinite(e)) and np.all(np.isfinite(F))
    assert abs(e[0]) == 1.0
    assert np.max(np.abs(e[-100:])) < 1e-2, f"{model}: |e| at the end {abs(e[-1])!r}"
    assert np.max(np.abs(F)) <= 1.2 + 1e-9 + 300.0  # bounded by the model's levels
