"""A plant no one here wrote, in the paper loops, by a data change.

The C inertia and mass of ``tests/c_fmu`` are written like Modelica exports: they *add*
their load torque (J a = tau + tau_load), with Integer and Boolean variables and units from
declared types. Swapped into the Tustin and presliding loops with ``factor = -1`` on the
friction connection they must give the Python loops' trajectories: both plants are exact
for held inputs with the same expression order, so the match is to round-off. Without the
factor the friction accelerates the body and the loop is visibly wrong.
"""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from c_fmu.build import build_c_fmu, unavailable_reason
from conftest import in_dir, isolated

from cosim.engine.master import simulate
from cosim.engine.system import Connection, Instance, System
from cosim.errors import TopologyError
from cosim.topologies.presliding import presliding_loop
from cosim.topologies.tustin import shaft_loop

REASON = unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"C test FMUs: {REASON}")

TOL = 1e-12  # relative to the output's peak: round-off (both plants are exact)


@pytest.fixture(scope="module")
def c_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("c_plants")


def tustin_with_c_inertia(fmu_dir: Path, inertia: Path, factor: float = -1.0) -> System:
    base = in_dir(shaft_loop("sine", compensated=True), fmu_dir)
    shaft = base.instance("shaft").parameters
    return base.swap_fmu("shaft", str(inertia),
                         {"J": shaft["m"], "phi_start": shaft["x0"], "w_start": shaft["v0"]},
                         ports={"x": "phi", "v": "w", "u": "tau", "F": "tau_load"},
                         factors={"tau_load": factor})


def presliding_with_c_mass(fmu_dir: Path, mass: Path, factor: float = -1.0) -> System:
    base = in_dir(presliding_loop(S=1e3), fmu_dir)
    p = base.instance("mass").parameters
    return base.swap_fmu("mass", str(mass), {"m": p["m"], "s_start": p["x0"],
                                             "v_start": p["v0"]},
                         ports={"x": "s", "u": "f", "F": "f_load"},
                         factors={"f_load": factor})


def _compare(python: System, foreign: System, stop: float, step: float,
             pairs: list[tuple[str, str]]) -> list[tuple[float, float]]:
    a = simulate(python, stop, step)
    b = simulate(foreign, stop, step)
    return [(float(np.max(np.abs(a[p] - b[f]))), float(np.max(np.abs(a[p]))))
            for p, f in pairs]


def _friction_work(system: System, factor: float, velocity: str, load: str) -> float:
    """Work the friction does on the body, int (factor F) v dt: < 0 when it brakes."""
    res = simulate(system, 2.0, 1e-3, record=["friction.F", velocity])
    return float(np.sum(factor * res["friction.F"][:-1] * res[velocity][:-1]) * 1e-3)


@pytest.mark.slow
def test_the_c_inertia_in_the_tustin_loop_equals_the_python_shaft(fmu_dir, c_dir):
    inertia = build_c_fmu("Inertia", c_dir, ("cs",))
    python = in_dir(shaft_loop("sine", compensated=True), fmu_dir)
    pairs = [("shaft.v", "shaft.w"), ("shaft.x", "shaft.phi"), ("friction.F", "friction.F"),
             ("ekf.T_f_hat", "ekf.T_f_hat")]
    right = isolated(_compare, python, tustin_with_c_inertia(fmu_dir, inertia), 2.0, 1e-3,
                     pairs)
    for (dev, peak), name in zip(right, pairs):
        assert dev <= TOL * peak, (name, dev, peak)
    # without the sign the friction does positive work: it accelerates the shaft
    assert isolated(_friction_work, tustin_with_c_inertia(fmu_dir, inertia), -1.0,
                    "shaft.w", "tau_load") < 0
    assert isolated(_friction_work, tustin_with_c_inertia(fmu_dir, inertia, 1.0), 1.0,
                    "shaft.w", "tau_load") > 0
    wrong = isolated(_compare, python, tustin_with_c_inertia(fmu_dir, inertia, 1.0), 2.0,
                     1e-3, pairs[:1])
    assert wrong[0][0] > 1e3 * TOL * wrong[0][1]


def test_the_c_mass_in_the_presliding_loop_equals_the_python_mass(fmu_dir, c_dir):
    mass = build_c_fmu("Mass", c_dir, ("cs",))
    python = in_dir(presliding_loop(S=1e3), fmu_dir)
    pairs = [("mass.x", "mass.s"), ("mass.v", "mass.v"), ("pid.u", "pid.u"),
             ("friction.F", "friction.F")]
    right = isolated(_compare, python, presliding_with_c_mass(fmu_dir, mass), 1.0, 1e-3, pairs)
    for (dev, peak), name in zip(right, pairs):
        assert dev <= TOL * peak, (name, dev, peak)
    wrong = isolated(_compare, python, presliding_with_c_mass(fmu_dir, mass, 1.0), 1.0, 1e-3,
                     pairs[1:2])
    assert wrong[0][0] > 1e3 * TOL * wrong[0][1]
    assert isolated(_friction_work, presliding_with_c_mass(fmu_dir, mass), -1.0,
                    "mass.v", "f_load") < 0
    assert isolated(_friction_work, presliding_with_c_mass(fmu_dir, mass, 1.0), 1.0,
                    "mass.v", "f_load") > 0


# --- Integer and Boolean signals ----------------------------------------------------------
def typed_pair(fmu_dir: Path, inertia: Path, invert: bool) -> System:
    """A is driven and free; its Boolean 'held' (false) feeds B's 'locked' (inverted: true),
    its Integer 'revolutions' a unitless Gain (Integer -> Real)."""
    drive = Instance("drive", "Gain", {"K": 0.0, "y0": 4.0 * np.pi})  # a unitless constant
    return System(
        (drive, Instance("A", str(inertia), {"J": 1.0}), Instance("B", str(inertia), {"J": 1.0}),
         Instance("turns", "Gain", {"K": 2.0})),
        (Connection("drive.y", "A.tau"), Connection("drive.y", "B.tau"),
         Connection("A.held", "B.locked", mapping=((0, 1), (1, 0)) if invert else ()),
         Connection("A.revolutions", "turns.u")), fmu_dir=fmu_dir)


def _typed_run(system: System, csv: Path) -> dict:
    res = simulate(system, 2.0, 1e-2, csv=csv)
    return {"names": res.names, "types": res.types, "A.revolutions": res["A.revolutions"],
            "A.phi": res["A.phi"], "B.phi": res["B.phi"], "B.held": res["B.held"],
            "turns.y": res["turns.y"], "header": csv.read_text().splitlines()[0]}


def test_integer_and_boolean_connections_carry_their_types(fmu_dir, c_dir, tmp_path):
    inertia = build_c_fmu("Inertia", c_dir, ("cs",))
    out = isolated(_typed_run, typed_pair(fmu_dir, inertia, invert=True), tmp_path / "t.csv")
    types = dict(zip(out["names"], out["types"]))
    assert types["A.revolutions"] == "Integer" and types["A.held"] == "Boolean"
    assert types["A.phi"] == "Real"
    # phi = 2 pi t^2 under 4 pi N.m on 1 kg.m2: floor(phi / 2 pi) = floor(t^2)
    t = np.arange(0, 201) * 1e-2
    np.testing.assert_array_equal(out["A.revolutions"], np.floor(out["A.phi"] / (2 * np.pi)))
    assert out["A.revolutions"][-1] == 4.0 and np.all(np.diff(out["A.revolutions"]) >= 0)
    np.testing.assert_array_equal(out["turns.y"], 2.0 * out["A.revolutions"])  # Integer->Real
    assert np.all(out["B.held"][1:] == 1.0) and np.all(out["B.phi"] == 0.0)  # locked by A
    assert np.all(out["A.phi"][1:] > 0) and np.max(np.abs(out["A.phi"] - 2 * np.pi * t**2)) < 1e-9
    assert "A.revolutions [] (Integer)" in out["header"] and "A.held [] (Boolean)" in out["header"]
    free = isolated(_typed_run, typed_pair(fmu_dir, inertia, invert=False), tmp_path / "f.csv")
    np.testing.assert_array_equal(free["B.phi"], free["A.phi"])  # not locked: B moves as A


def test_a_connection_between_different_types_names_both_ends(fmu_dir, c_dir):
    inertia = build_c_fmu("Inertia", c_dir, ("cs",))
    bad = System((Instance("A", str(inertia)), Instance("g", "Gain")),
                 (Connection("A.held", "g.u"),), fmu_dir=fmu_dir)
    with pytest.raises(TopologyError, match="A.held -> g.u: held is Boolean and u is Real"):
        bad.validate()
    bad = System((Instance("A", str(inertia)), Instance("B", str(inertia))),
                 (Connection("A.w", "B.locked"),), fmu_dir=fmu_dir)
    with pytest.raises(TopologyError, match="w is Real and locked is Boolean"):
        bad.validate()


# --- units --------------------------------------------------------------------------------
def with_unit(fmu_dir: Path, model: str, dest: Path, variable: str, unit: str,
              definition: str) -> Path:
    """``model`` with ``variable`` in ``unit``, defined by the ``<Unit>`` text given."""
    def edit(xml: str) -> str:
        xml = re.sub(rf'(name="{re.escape(variable)}"[^>]*>\s*<Real[^>]*?)unit="[^"]*"',
                     rf'\1unit="{unit}"', xml, count=1)
        return xml.replace("<UnitDefinitions>", f"<UnitDefinitions>{definition}", 1)

    with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as zin, \
            zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            zout.writestr(item, edit(data.decode()).encode()
                          if item.filename == "modelDescription.xml" else data)
    return dest


def _x(system: System) -> np.ndarray:
    return simulate(system, 0.3, 1e-3, record=["mass.x"])["mass.x"]


def test_a_reference_in_millimetres_is_converted_to_metres(fmu_dir, tmp_path):
    mm = with_unit(fmu_dir, "StepTranslational", tmp_path / "StepMM.fmu", "r", "mm",
                   '<Unit name="mm"><BaseUnit m="1" factor="0.001"/></Unit>')
    base = in_dir(presliding_loop(S=1e3), fmu_dir)
    p = base.instance("reference").parameters
    in_mm = base.swap_fmu("reference", str(mm), {"height": 1e3 * p["height"],
                                                 "offset": 1e3 * p["offset"], "t_step": 0.0})
    (vs_transform,) = in_mm.validate().transforms.values()
    assert vs_transform.gain == pytest.approx(1e-3, rel=1e-15)
    a, b = isolated(_x, base), isolated(_x, in_mm)
    np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-15)


def test_another_dimension_and_an_offset_unit_are_refused(fmu_dir, tmp_path):
    base = in_dir(presliding_loop(S=1e3), fmu_dir)
    seconds = with_unit(fmu_dir, "StepTranslational", tmp_path / "StepS.fmu", "r", "s", "")
    with pytest.raises(TopologyError, match="reference.r -> pid.r: unit 's'.*does not match "
                                            "unit 'm'"):
        base.replace_instance("reference", fmu=str(seconds)).validate()
    celsius = with_unit(fmu_dir, "StepTranslational", tmp_path / "StepC.fmu", "r", "degC",
                        '<Unit name="degC"><BaseUnit K="1" offset="273.15"/></Unit>')
    kelvin = with_unit(fmu_dir, "Gain", tmp_path / "GainK.fmu", "u", "K",
                       '<Unit name="K"><BaseUnit K="1"/></Unit>')
    system = System((Instance("t", str(celsius)), Instance("g", str(kelvin))),
                    (Connection("t.r", "g.u"),), fmu_dir=fmu_dir)
    with pytest.raises(TopologyError, match="'degC' has an offset"):
        system.validate()


# --- names with dots and brackets, as Modelica exports write them -------------------------
def renamed(source: Path, dest: Path, names: dict[str, str]) -> Path:
    """``source`` with variables renamed in its model description (old -> new)."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                for old, new in names.items():
                    text = text.replace(f'name="{old}"', f'name="{new}"')
                data = text.encode()
            zout.writestr(item, data)
    return dest


def _dotted_run(system: System) -> tuple[np.ndarray, np.ndarray, list[str]]:
    res = simulate(system, 1.0, 0.1)
    return res["plant.A.flange.w[1]"], res["speed.y"], res.names


def test_dotted_and_bracketed_names_of_instances_parameters_and_ports(fmu_dir, c_dir, tmp_path):
    inertia = renamed(build_c_fmu("Inertia", c_dir, ("cs",)), tmp_path / "Dotted.fmu",
                      {"J": "inertia.J", "w": "flange.w[1]", "tau": "flange.tau"})
    system = System(
        (Instance("drive", "Gain", {"K": 0.0, "y0": 3.0}),
         Instance("plant.A", str(inertia), {"inertia.J": 2.0}),
         Instance("speed", "Gain", {"K": 1.0})),
        (Connection("drive.y", "plant.A.flange.tau"),
         Connection("plant.A.flange.w[1]", "speed.u")), fmu_dir=fmu_dir)
    w, y, names = isolated(_dotted_run, system)
    np.testing.assert_allclose(w, 1.5 * np.arange(11) * 0.1, rtol=1e-14, atol=1e-15)  # 3 / 2
    np.testing.assert_array_equal(y, w)
    assert "plant.A.flange.w[1]" in names
