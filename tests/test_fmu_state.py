"""FMU state: get/set, serialize/deserialize, reset, and independent instances.

Each dynamic FMU is driven by a deterministic input profile (inputs set before every
doStep). Comparisons are bitwise: restoring a state must reproduce the continuation exactly,
not approximately. FMU instances live in forked children (see ``conftest.isolated``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import pytest
from conftest import OK, bits, fast_lane, isolated, open_fmu

N1, N2 = 20, 40  # save at step N1 (t1), compare up to step N2 (t2)


@dataclass(frozen=True)
class Profile:
    model: str
    params: dict[str, float]  # differ from the defaults, so a state must carry them
    other_params: dict[str, float]  # for a different history / a second instance
    h: float

    def inputs(self, k: int, alt: bool = False) -> dict[str, float]:
        raise NotImplementedError


class MassProfile(Profile):
    def inputs(self, k: int, alt: bool = False) -> dict[str, float]:
        if alt:
            return {"u": -4.0 + 0.1 * k, "F": 1.0}
        return {"u": 1.5 + 0.3 * math.sin(0.7 * k), "F": 0.25}


class FrictionProfile(Profile):
    def inputs(self, k: int, alt: bool = False) -> dict[str, float]:
        # two superposed oscillations within presliding: reversals and nested minor
        # loops (a memory stack 2-3 deep at t1 and t2)
        a, w = (2e-4, 0.45) if alt else (0.6e-3, 0.21)
        x = self.params["x0"] + a * math.sin(w * k) + 0.15e-3 * math.sin(1.3 * k)
        v = (a * w * math.cos(w * k) + 0.15e-3 * 1.3 * math.cos(1.3 * k)) / self.h
        return {"x": x, "v": v, "F_applied": 0.1 * k}


class PIDProfile(Profile):
    def inputs(self, k: int, alt: bool = False) -> dict[str, float]:
        if alt:
            return {"r": -2.0, "y": 0.5, "r_dot": 0.0, "y_dot": 3.0}
        y = 0.1 * math.sin(0.3 * k)
        return {"r": 1.0, "y": y, "r_dot": 0.0, "y_dot": 0.03 * math.cos(0.3 * k) / self.h}


class ReducedProfile(Profile):
    def inputs(self, k: int, alt: bool = False) -> dict[str, float]:
        return {"x_ref": -3.0 if alt else 1.0}


class TustinProfile(Profile):
    def inputs(self, k: int, alt: bool = False) -> dict[str, float]:
        # through the stick band (|v| <= 1e-3) and out on both sides
        v = (0.05 if alt else 2e-3) * math.sin(0.4 * k)
        return {"x": 0.01 * k, "v": v, "F_applied": 0.3 * math.cos(0.2 * k)}


class SensorProfile(Profile):
    def inputs(self, k: int, alt: bool = False) -> dict[str, float]:
        return {"v": (-0.5 if alt else 0.3) * math.sin(0.1 * k)}


class EKFProfile(Profile):
    def inputs(self, k: int, alt: bool = False) -> dict[str, float]:
        if alt:
            return {"z": -0.2 + 0.001 * k, "u": -0.4}
        return {"z": 0.3 * math.sin(0.05 * k) + 1e-3 * math.cos(2.1 * k),
                "u": 0.25 + 0.1 * math.sin(0.05 * k)}


class NoInputProfile(Profile):
    def inputs(self, k: int, alt: bool = False) -> dict[str, float]:
        return {}


class LuGreProfile(Profile):
    def inputs(self, k: int, alt: bool = False) -> dict[str, float]:
        # velocity reversals around the Stribeck velocity: presliding and sliding
        a, w = (5e-5, 0.9) if alt else (3e-4, 0.35)
        return {"x": 0.0, "v": a * math.sin(w * k) + 0.2 * a * math.cos(2.1 * k),
                "F_applied": 0.0}


class VCMProfile(Profile):
    def inputs(self, k: int, alt: bool = False) -> dict[str, float]:
        if alt:
            return {"i": -0.2, "F": 5e-4}
        return {"i": 0.1 * math.sin(0.3 * k), "F": 2e-4 * math.cos(0.2 * k)}


class ObserverProfile(Profile):
    def inputs(self, k: int, alt: bool = False) -> dict[str, float]:
        if alt:
            return {"y": -2e-3, "i": 0.05}
        return {"y": 1e-3 + 2e-5 * math.sin(0.4 * k), "i": 0.1 * math.cos(0.25 * k)}


PROFILES = {
    "UnitMass": MassProfile(
        "UnitMass", {"m": 2.0, "x0": 0.3, "v0": -0.5}, {"m": 0.5, "x0": -1.0, "v0": 2.0},
        0.01),
    "PreslidingFrictionTranslational": FrictionProfile(
        "PreslidingFrictionTranslational", {"Fc": 1.5, "S": 1e3, "x0": 0.2},
        {"Fc": 3.0, "S": 5e3, "x0": 0.2}, 0.01),
    "PIDTranslational": PIDProfile(
        "PIDTranslational", {"Kp": 3.0, "Ki": 2.0, "Kd": 0.5, "Tf": 0.05, "b": 0.5},
        {"Kp": 7.0, "Ki": 0.5, "Kd": 0.0, "Tf": 0.0}, 0.01),
    "FirstOrderPresliding": ReducedProfile(
        "FirstOrderPresliding", {"Kp": 2600.0, "Ki": 24000.0, "B": 0.3, "x0": 0.0},
        {"Kp": 100.0, "Ki": 500.0, "B": 5.0, "x0": 2.0}, 0.005),
    "TustinFrictionRotational": TustinProfile(
        "TustinFrictionRotational", {"c0": 0.12, "c2": 0.08, "v_s": 1e-3, "d_s": 50.0},
        {"c0": 0.3, "c2": 0.2, "v_s": 1e-2, "d_s": 10.0}, 0.001),
    "VelocitySensorRotational": SensorProfile(
        "VelocitySensorRotational", {"sigma": 2e-3}, {"sigma": 5e-4}, 0.001),
    "EKFFrictionRotational": EKFProfile(
        "EKFFrictionRotational", {"J": 0.2, "Q_a": 1e-6, "R": 4e-6, "P0_a": 0.1},
        {"J": 0.05, "Q_a": 1e-8, "R": 1e-6, "P0_a": 1e-3}, 0.001),
    "SignalGeneratorAngularVelocity": NoInputProfile(
        "SignalGeneratorAngularVelocity", {"amplitude": 2.0, "frequency": 3.0, "phase": 0.3},
        {"amplitude": 0.5, "frequency": 7.0, "phase": -1.0}, 0.01),
}


class DDVCPlantProfile(Profile):
    def inputs(self, k: int, alt: bool = False) -> dict[str, float]:
        if alt:
            return {"omega_cmd": -80.0, "T_f": 5.0, "T_fm": -0.2}
        return {"omega_cmd": 100.0 * math.sin(0.2 * k), "T_f": 10.0 * math.cos(0.1 * k),
                "T_fm": 0.3}


class ARCProfile(Profile):
    def inputs(self, k: int, alt: bool = False) -> dict[str, float]:
        if alt:
            return {"theta": -0.02, "theta_dot": 0.1, "P_L": 1e5, "theta_d": 0.0,
                    "theta_d_dot": 0.0, "theta_d_ddot": 0.0}
        th = 0.01 * math.sin(0.05 * k)
        return {"theta": th, "theta_dot": 0.05 * math.cos(0.05 * k), "P_L": 2e5 * th,
                "theta_d": 0.012 * math.sin(0.05 * k + 0.1),
                "theta_d_dot": 0.06 * math.cos(0.05 * k + 0.1),
                "theta_d_ddot": -0.3 * math.sin(0.05 * k + 0.1)}


class PrefilterProfile(Profile):
    def inputs(self, k: int, alt: bool = False) -> dict[str, float]:
        return {"r": -0.05 if alt else 0.0873 * (k >= 3)}


PROFILES.update({
    "DDVCSteeringGear": DDVCPlantProfile(
        "DDVCSteeringGear", {"J": 0.3, "B": 4.0, "theta0": 0.01},
        {"J": 0.1, "B": 8.0, "theta0": -0.02}, 1e-4),
    "AdaptiveRobustController": ARCProfile(
        "AdaptiveRobustController", {"Ts": 5e-4, "k_s": 4.0, "Gamma_sigma0": 1e11},
        {"Ts": 1e-3, "k_s": 2.0, "gamma0": 0.2}, 2.5e-4),
    "SampledPIDAngleToSpeed": PIDProfile(
        "SampledPIDAngleToSpeed", {"Kp": 3.0, "Ki": 2.0, "Kd": 0.5, "Tf": 0.05, "b": 0.5,
                                   "Ts": 1e-3},
        {"Kp": 7.0, "Ki": 0.5, "Kd": 0.0, "Tf": 0.0, "Ts": 2e-3}, 5e-4),
    "ReferencePrefilter": PrefilterProfile(
        "ReferencePrefilter", {"tau": 0.01}, {"tau": 0.05}, 1e-3),
})

# the fast lane: one FMU of each kind of state (continuous, friction, sampled, estimator)
FAST_STATE = {"UnitMass", "PreslidingFrictionTranslational", "SampledPIDAngleToSpeed",
              "EKFFrictionRotational"}
pytestmark = pytest.mark.parametrize("model", fast_lane(sorted(PROFILES), FAST_STATE))


def _run(inst: Any, p: Profile, k0: int, k1: int, alt: bool = False) -> list[list[float]]:
    """Steps k0..k1-1 with the profile's inputs; the outputs after every step."""
    rows = []
    for k in range(k0, k1):
        inst.set(**p.inputs(k, alt))
        status = inst.step(k * p.h, p.h)
        assert status == OK, f"doStep at step {k}: status {status}, log {inst.errors()}"
        rows.append(inst.get_outputs())
    return rows


def _flat(rows: list[list[float]]) -> list[bytes]:
    return bits(v for row in rows for v in row)


# --- get/set FMU state ----------------------------------------------------------------
def _save_restore(fmu_dir, model):
    p = PROFILES[model]
    with open_fmu(fmu_dir, model, p.params) as inst:
        _run(inst, p, 0, N1)
        y1 = inst.get_outputs()
        state = inst.fmu.getFMUstate()
        s1 = bytes(inst.fmu.serializeFMUstate(state))
        first = _run(inst, p, N1, N2)
        s2 = bytes(inst.fmu.serializeFMUstate(inst.fmu.getFMUstate()))
        inst.fmu.setFMUstate(state)
        y1_restored = inst.get_outputs()
        second = _run(inst, p, N1, N2)
        inst.fmu.setFMUstate(state)  # a state can be restored more than once
        third = _run(inst, p, N1, N2)
        inst.fmu.freeFMUstate(state)
        errors = inst.errors()
    return y1, y1_restored, first, second, third, s1, s2, errors


def test_restore_reproduces_continuation_bitwise(fmu_dir, model):
    y1, y1_restored, first, second, third, s1, s2, errors = isolated(
        _save_restore, fmu_dir, model)
    assert errors == []
    assert bits(y1_restored) == bits(y1)
    assert _flat(second) == _flat(first)
    assert _flat(third) == _flat(first)
    # the run from t1 to t2 really changed the state and the outputs
    assert s2 != s1
    assert bits(first[-1]) != bits(y1)


# --- serialization across instances ----------------------------------------------------
def _serialize_at_t1(fmu_dir, model):
    p = PROFILES[model]
    with open_fmu(fmu_dir, model, p.params) as inst:
        _run(inst, p, 0, N1)
        state = inst.fmu.getFMUstate()
        blob = bytes(inst.fmu.serializeFMUstate(state))
        inst.fmu.freeFMUstate(state)
        continuation = _run(inst, p, N1, N2)
    return blob, continuation


def _continue_from(fmu_dir, model, blob):
    p = PROFILES[model]
    # a fresh instance, initialized with *other* parameters: the state must carry them
    with open_fmu(fmu_dir, model, p.other_params) as inst:
        state = inst.fmu.deSerializeFMUstate(blob)
        inst.fmu.setFMUstate(state)
        inst.fmu.freeFMUstate(state)
        params = inst.get(*p.params)
        continuation = _run(inst, p, N1, N2)
        errors = inst.errors()
    return params, continuation, errors


def test_serialized_state_continues_bitwise_in_fresh_instance(fmu_dir, model):
    """Serialize at t1, deserialize into a fresh instance (another process): same run."""
    blob, expected = isolated(_serialize_at_t1, fmu_dir, model)
    assert len(blob) > 0
    params, continuation, errors = isolated(_continue_from, fmu_dir, model, blob)
    assert errors == []
    assert params == list(PROFILES[model].params.values())
    assert _flat(continuation) == _flat(expected)


# --- reset ----------------------------------------------------------------------------
def _fresh_run(fmu_dir, model, params=None):
    p = PROFILES[model]
    with open_fmu(fmu_dir, model, p.params if params is None else params) as inst:
        return _run(inst, p, 0, N2)


def _reset_run(fmu_dir, model):
    p = PROFILES[model]
    with open_fmu(fmu_dir, model, p.other_params) as inst:
        _run(inst, p, 0, N1 + 7, alt=True)  # a different history, other parameters
        inst.fmu.reset()
        inst.initialize(p.params)
        rows = _run(inst, p, 0, N2)
        errors = inst.errors()
    return rows, errors


def test_reset_then_reinitialize_equals_fresh_instance(fmu_dir, model):
    expected = isolated(_fresh_run, fmu_dir, model)
    rows, errors = isolated(_reset_run, fmu_dir, model)
    assert errors == []
    assert _flat(rows) == _flat(expected)


# --- two instances of one FMU ----------------------------------------------------------
def _interleaved(fmu_dir, model):
    p = PROFILES[model]
    a = open_fmu(fmu_dir, model, p.params, name="a")
    b = open_fmu(fmu_dir, model, p.other_params, name="b")
    rows_a, rows_b = [], []
    for k in range(N2):
        rows_a += _run(a, p, k, k + 1)
        rows_b += _run(b, p, k, k + 1, alt=True)
    a.close()
    b.close()
    return rows_a, rows_b


def _alone_alt(fmu_dir, model):
    p = PROFILES[model]
    with open_fmu(fmu_dir, model, p.other_params) as inst:
        return _run(inst, p, 0, N2, alt=True)


def test_two_instances_interleaved_equal_each_alone(fmu_dir, model):
    alone_a = isolated(_fresh_run, fmu_dir, model)
    alone_b = isolated(_alone_alt, fmu_dir, model)
    assert _flat(alone_a) != _flat(alone_b)  # the two runs are distinguishable
    rows_a, rows_b = isolated(_interleaved, fmu_dir, model)
    assert _flat(rows_a) == _flat(alone_a)
    assert _flat(rows_b) == _flat(alone_b)
