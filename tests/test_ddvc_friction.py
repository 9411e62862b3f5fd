"""The two LuGre instances of the DDVC loop (LuGreRotational FMU, the spec's values):
each one's steady state at constant speed is the Stribeck curve (paper eq. 13)."""

from __future__ import annotations

import math

import pytest
from conftest import OK, isolated, open_fmu

from cosim.topologies.ddvc import LUGRE_MOTOR, LUGRE_RUDDER


def stribeck(v: float, p: dict) -> float:
    g = p["Fc"] + (p["Fs"] - p["Fc"]) * math.exp(-((v / p["vs"]) ** 2))
    return math.copysign(g, v) + p["sigma2"] * v


def _steady(fmu_dir, params, v, steps, h):
    with open_fmu(fmu_dir, "LuGreRotational", params) as inst:
        for k in range(steps):
            inst.set(v=v, x=0.0, F_applied=0.0)
            assert inst.step(k * h, h) == OK, inst.errors()
        return inst.get("F")[0]


@pytest.mark.parametrize("which", ["rudder", "motor"])
@pytest.mark.parametrize("ratio", [-20.0, -1.0, -0.3, 0.1, 0.7, 1.5, 50.0])
def test_each_instance_steady_state_is_stribeck(fmu_dir, which, ratio):
    p = LUGRE_RUDDER if which == "rudder" else LUGRE_MOTOR
    v = ratio * p["vs"]
    tau = p["Fs"] / (p["sigma0"] * abs(v))
    F = isolated(_steady, fmu_dir, p, v, 400, tau / 4.0)
    assert F == pytest.approx(stribeck(v, p), rel=1e-9)
    # breakaway and Coulomb levels are the spec's
    if abs(ratio) <= 0.1:
        assert abs(F) == pytest.approx(p["Fs"], rel=0.02)
    if abs(ratio) >= 20:
        assert abs(F) - p["sigma2"] * abs(v) == pytest.approx(p["Fc"], rel=1e-6)
