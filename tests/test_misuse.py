"""Recoverable misuse: what the misuse matrix does not see from outside.

The whole misuse matrix (``cosim.check.misuse``: wrong-type get/set, unknown value
references, setting an output or a fixed parameter after initialization, states of another
FMU, of another shape or format, garbage and empty blobs, calls after terminate and before or
out of initialization) runs over every catalog FMU as part of ``cosim check``
(``tests/test_compliance_suite.py``, ``test_every_misuse_reaches_the_floor``). Here: a
refused state leaves the instance as it was, the GUIDs are the build's, instantiation
leaves nothing behind in ``sys.path`` or the script's globals, and a step starting off where
the last one ended is refused, round-off of the host's clock excepted.
"""

from __future__ import annotations

import json
import math
import sys

from conftest import DISCARD, OK, bits, isolated, open_fmu
from fmpy import read_model_description

from components.catalog import CATALOG
from components.fmu import STATE_FORMAT

MODELS = sorted(s.model_name for s in CATALOG)


def _state_refused_keeps_state(fmu_dir):
    with open_fmu(fmu_dir, "UnitMass", {"x0": 0.25, "v0": 1.0}) as mass, \
            open_fmu(fmu_dir, "PIDTranslational", {"Kp": 3.0}) as pid:
        mass.set(u=1.0)
        assert mass.step(0.0, 0.01) == OK
        before = mass.get_outputs()
        foreign = pid.fmu.getFMUstate()
        mass.fmu.setFMUstate(foreign)  # OK under pythonfmu, but refused
        after = mass.get_outputs()
        blob = json.loads(bytes(mass.fmu.serializeFMUstate(mass.fmu.getFMUstate())))
        step = mass.step(0.01, 0.01)
        return before, after, blob, step, mass.errors()


def test_a_refused_state_leaves_the_instance_as_it_was(fmu_dir):
    before, after, blob, step, errors = isolated(_state_refused_keeps_state, fmu_dir)
    assert bits(after) == bits(before)
    md = read_model_description(str(fmu_dir / "UnitMass.fmu"))
    assert blob["guid"] == md.guid and blob["format"] == STATE_FORMAT
    assert step == DISCARD
    assert any("another FMU" in m and "UnitMass" in m for m in errors), errors


def test_guids_are_the_builds_and_differ_between_models(fmu_dir):
    guids = {m: read_model_description(str(fmu_dir / f"{m}.fmu")).guid for m in MODELS}
    assert len(set(guids.values())) == len(MODELS)


def _guid_reported_by_instances(fmu_dir):
    out = []
    for name in ("a", "b"):
        with open_fmu(fmu_dir, "UnitMass", name=name) as inst:
            out.append(json.loads(bytes(inst.fmu.serializeFMUstate(
                inst.fmu.getFMUstate())))["guid"])
    return out


def test_every_instance_reports_the_model_description_guid(fmu_dir):
    """pythonfmu draws a GUID per instance; KernelSlave reports the build's."""
    md = read_model_description(str(fmu_dir / "UnitMass.fmu"))
    assert isolated(_guid_reported_by_instances, fmu_dir) == [md.guid, md.guid]


def _instantiate_many(fmu_dir, n):
    from cosim.engine.execution import Execution
    from cosim.engine.system import Instance, System

    vs = System((Instance("m", "UnitMass", {}),), (), fmu_dir=fmu_dir).validate()
    module_dicts, path_lengths = [], []
    for _ in range(n):
        ex = Execution(vs)
        ex.instantiate()
        ex.terminate_and_free(0.0)
        module_dicts.append(sys.getrefcount(sys.modules["UnitMass"].__dict__))
        path_lengths.append(len(sys.path))
    resources = [p for p in sys.path if p.endswith("resources")]
    return module_dicts, path_lengths, resources


def test_instantiation_keeps_sys_path_and_the_script_globals(fmu_dir):
    """pythonfmu 0.7.0 inserts the resources folder into sys.path at every instantiation
    and releases a reference to the script's globals it does not own; neither may
    accumulate (the first is undone by KernelSlave, the second patched out of the library)."""
    refs, lengths, resources = isolated(_instantiate_many, fmu_dir, 30)
    assert len(set(lengths)) == 1, lengths
    assert len(resources) == 1, resources
    assert len(set(refs)) == 1, refs


def _steps_from_where_the_last_ended(fmu_dir):
    with open_fmu(fmu_dir, "UnitMass", {"x0": 0.0, "v0": 1.0}) as mass:
        mass.set(u=0.0)
        statuses = [mass.step(0.0, 0.1), mass.step(0.1, 0.1)]
        # one ulp before 0.2, where the last step ended (another host's clock): taken
        statuses.append(mass.step(math.nextafter(0.2, 0.0), 0.1))
        clean = mass.errors()
        statuses.append(mass.step(0.25, 0.1))  # neither where it ended nor round-off
        statuses.append(mass.step(0.3, 0.1))
        return statuses, clean, mass.errors()


def test_a_step_must_start_where_the_last_one_ended_up_to_round_off(fmu_dir):
    statuses, clean, errors = isolated(_steps_from_where_the_last_ended, fmu_dir)
    assert statuses == [OK, OK, OK, DISCARD, DISCARD] and clean == []
    assert "currentCommunicationPoint=0.25 s: the previous step ended at t=0.3" in errors[0]
    assert "jump back in time" in errors[0] and len(errors) == 2  # then: refusing doStep
