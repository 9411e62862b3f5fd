"""FMUs written by other tools take a component's place: what real exports do.

Each case is made from one of the project's FMUs with its model description rewritten the
way another tool writes it (no dependencies, no FMU state, a fixed step, a tool that must
run beside it), so the master's handling is checked against the project's own FMU; the
connection transformations (factor, offset) are checked against their closed form in every
coupling mode and in the monolithic reference.
"""

from __future__ import annotations

import logging
import re
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from conftest import in_dir, isolated

from cosim.accuracy.reference import MonolithicReference
from cosim.engine.master import simulate
from cosim.engine.system import Connection, Instance, System, resolve_end
from cosim.errors import OptionError, TopologyError
from cosim.topologies.presliding import presliding_loop


def rewritten(fmu_dir: Path, model: str, dest: Path, edit: Callable[[str], str]) -> Path:
    """A copy of ``fmu_dir/model.fmu`` at ``dest`` whose modelDescription.xml is ``edit``ed."""
    with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as zin, \
            zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            zout.writestr(item, data)
    return dest


def gain_chain(fmu_dir: Path, factor: float, offset: float, K: float = 3.0) -> System:
    """r(t) = height [t >= t_step] -> (factor r + offset) -> Gain K: y = K (factor r + offset)."""
    return System(
        (Instance("ref", "StepTranslational", {"height": 2.0, "t_step": 0.005}),
         Instance("g", "Gain", {"K": K})),
        (Connection("ref.r", "g.u", factor=factor, offset=offset),), fmu_dir=fmu_dir)


def _gain_outputs(system: System, mode: str) -> tuple[np.ndarray, np.ndarray]:
    res = simulate(system, 0.01, 1e-3, mode=mode)
    return res["ref.r"], res["g.y"]


@pytest.mark.parametrize("mode", ["exact", "delayed", "gauss-seidel", "iterative"])
def test_a_linear_transformation_on_a_connection_gives_factor_u_plus_offset(fmu_dir, mode):
    r, y = isolated(_gain_outputs, gain_chain(fmu_dir, -1.5, 0.25), mode)
    assert r.max() == 2.0 and r.min() == 0.0  # the step happened inside the horizon
    expected = 3.0 * (-1.5 * r + 0.25)
    if mode == "delayed":  # a direct feedthrough sees its input one step late
        np.testing.assert_array_equal(y[1:], expected[:-1])
    else:
        np.testing.assert_array_equal(y, expected)


def test_the_reference_applies_the_same_transformation(fmu_dir):
    ref = MonolithicReference(gain_chain(fmu_dir, -1.5, 0.25)).run(0.01, 1e-3)
    np.testing.assert_array_equal(ref["g.y"], 3.0 * (-1.5 * ref["ref.r"] + 0.25))


def test_a_factor_needs_a_finite_value_and_a_real_target(fmu_dir):
    with pytest.raises(TopologyError, match="factor nan is not finite"):
        gain_chain(fmu_dir, float("nan"), 0.0).validate()
    bad = System((Instance("ref", "StepTranslational"), Instance("g", "Gain")),
                 (Connection("ref.r", "g.u", mapping=((0, 1),)),), fmu_dir=fmu_dir)
    with pytest.raises(TopologyError, match="mapping applies to Integer and Boolean"):
        bad.validate()


def test_a_unitless_gain_sits_in_a_typed_loop_and_reverses_a_sign(fmu_dir):
    """Gain (unit 1) between the friction force [N] and the mass: unitless connects to
    anything; with K = -1 and a factor of -1 on the way in, the loop is the original."""
    base = in_dir(presliding_loop(S=1e3), fmu_dir)
    conns = tuple(c for c in base.connections if c.target != "mass.F")
    flipped = System(base.instances + (Instance("minus", "Gain", {"K": -1.0}),),
                     conns + (Connection("friction.F", "minus.u", factor=-1.0),
                              Connection("minus.y", "mass.F")), fmu_dir=fmu_dir)

    def run():
        a = simulate(base, 0.2, 1e-3, record=["mass.x"])["mass.x"]
        b = simulate(flipped, 0.2, 1e-3, record=["mass.x"])["mass.x"]
        return a, b

    a, b = isolated(run)
    np.testing.assert_array_equal(a, b)


# --- what real exports do -----------------------------------------------------------------
def test_an_fmu_without_declared_dependencies_is_taken_to_depend_on_every_input(
        fmu_dir, tmp_path, caplog):
    path = rewritten(fmu_dir, "Gain", tmp_path / "NoDeps.fmu",
                     lambda xml: re.sub(r'\s+dependencies="[^"]*"', "", xml))
    system = System((Instance("ref", "StepTranslational"), Instance("g", str(path))),
                    (Connection("ref.r", "g.u"),), fmu_dir=fmu_dir)
    with caplog.at_level(logging.WARNING, logger="cosim"):
        vs = system.validate()
        deps = vs.direct_dependencies("g")
        vs.direct_dependencies("g")
    assert deps == {"y": ["u"]}
    notes = [r.message for r in caplog.records if "declares no direct dependencies" in r.message]
    assert len(notes) == 1 and "'g'" in notes[0]  # said once


def test_a_loop_through_undeclared_dependencies_is_found(fmu_dir, tmp_path):
    """Mass outputs depend on nothing declared; without the declaration every output may
    depend on F, which closes an algebraic loop through the friction force."""
    path = rewritten(fmu_dir, "UnitMass", tmp_path / "Mass.fmu",
                     lambda xml: re.sub(r'\s+dependencies="[^"]*"', "", xml))
    loop = in_dir(presliding_loop(S=1e3), fmu_dir).replace_instance("mass", fmu=str(path))
    with pytest.raises(TopologyError, match="algebraic loop"):
        simulate(loop, 0.01, 1e-3)


def test_iterative_mode_is_refused_for_an_fmu_without_state(fmu_dir, tmp_path,
                                                           no_instantiation):
    path = rewritten(fmu_dir, "UnitMass", tmp_path / "Stateless.fmu",
                     lambda xml: xml.replace('canGetAndSetFMUstate="true"',
                                             'canGetAndSetFMUstate="false"'))
    loop = in_dir(presliding_loop(S=1e3), fmu_dir).replace_instance("mass", fmu=str(path))
    with pytest.raises(OptionError, match="'mass' \\(Stateless.fmu\\).*canGetAndSetFMUstate"):
        simulate(loop, 0.01, 1e-3, mode="iterative")


def _step_sizes(system: System) -> list[float]:
    import cosim.engine.execution

    seen: list[float] = []
    real = cosim.engine.execution.Slave.fmi2DoStep

    def spy(self, time, step):
        if self.name == "mass":
            seen.append(self.nominal_step or step)
        real(self, time, step)

    cosim.engine.execution.Slave.fmi2DoStep = spy
    simulate(system, 0.3, 0.1, record=["mass.x"])
    return seen


def test_an_fmu_that_cannot_vary_its_step_gets_the_nominal_step_exactly(fmu_dir, tmp_path):
    path = rewritten(fmu_dir, "UnitMass", tmp_path / "Fixed.fmu",
                     lambda xml: xml.replace('canHandleVariableCommunicationStepSize="true"',
                                             'canHandleVariableCommunicationStepSize="false"'))
    loop = in_dir(presliding_loop(S=1e3), fmu_dir)
    fixed = isolated(_step_sizes, loop.replace_instance("mass", fmu=str(path)))
    free = isolated(_step_sizes, loop)
    assert fixed == [0.1, 0.1, 0.1]
    assert free != fixed  # the grid differences 0.1, 0.1, 0.3 - 0.2 are not all 0.1 exactly


def test_an_fmu_that_needs_its_tool_running_is_refused(fmu_dir, tmp_path):
    path = rewritten(fmu_dir, "Gain", tmp_path / "Tool.fmu",
                     lambda xml: xml.replace("frictioncosim build on PythonFMU 0.7.0",
                                             "SomeTool 1.0"))
    with pytest.raises(TopologyError, match='Tool.fmu declares needsExecutionTool="true"'):
        System((Instance("g", str(path)),), fmu_dir=fmu_dir).validate()


# --- names with dots and brackets ---------------------------------------------------------
class _Var:
    pass


def _vars(**instances: list[str]) -> dict:
    return {inst.replace("_", "."): {v: _Var() for v in names}
            for inst, names in instances.items()}


def test_a_connection_end_is_matched_against_instance_names_longest_first():
    c = Connection("x", "y")
    variables = _vars(a=["b.c", "J"], a_b=["d", "x[2]"])
    assert resolve_end(c, "a.b.c", variables) == ("a", "b.c")
    assert resolve_end(c, "a.b.d", variables) == ("a.b", "d")
    assert resolve_end(c, "a.b.x[2]", variables) == ("a.b", "x[2]")
    assert resolve_end(c, "a.J", variables) == ("a", "J")
    both = _vars(a=["b.c"], a_b=["c"])
    with pytest.raises(TopologyError, match="matches two ways"):
        resolve_end(c, "a.b.c", both)
    with pytest.raises(TopologyError, match="instance 'a.b' has no variable 'e'"):
        resolve_end(c, "a.b.e", variables)
    with pytest.raises(TopologyError, match="no instance named 'z'"):
        resolve_end(c, "z.q", variables)


def test_an_integer_parameter_is_refused_unless_whole(fmu_dir, no_instantiation):
    """The velocity sensor's Integer seed: 1.5 is refused, not truncated; 2.0 is 2."""
    sensor = System((Instance("s", "VelocitySensorRotational", {"seed": 1.5}),),
                    fmu_dir=fmu_dir)
    with pytest.raises(TopologyError, match="'seed' = 1.5 is not a whole number"):
        simulate(sensor, 0.01, 1e-3)
    with pytest.raises(TopologyError, match="'seed' = '2' is a string"):
        sensor.replace_instance("s", parameters={"seed": "2"}).validate()
    sensor.replace_instance("s", parameters={"seed": 2.0}).validate()
