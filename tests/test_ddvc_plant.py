"""DDVC steering gear through its FMU: hydraulic steady state and the pressure mode.

- steady state at a constant speed command and rudder load: the rudder speed is the pump
  flow minus leakage over the vane displacement, (D_p omega - C_t P_L) / D_m, and the load
  pressure carries the load, D_m P_L = B theta' + T_f;
- the free pressure oscillation after a command step rings at the damped frequency of the
  plant's own linearisation's pressure mode (939.7 rad/s with the spec's values);
- the declared speed limit saturates the command.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import OK, isolated, open_fmu

from components.plants.ddvc import DDVCSteeringGear, pressure_mode

P = {q.name: q.default for q in DDVCSteeringGear.parameters}
H = 1e-4


def _drive(fmu_dir, params, omega_cmd, T_f, T_fm, steps):
    out = []
    with open_fmu(fmu_dir, "DDVCSteeringGear", params) as inst:
        for k in range(steps):
            inst.set(omega_cmd=omega_cmd, T_f=T_f, T_fm=T_fm)
            assert inst.step(k * H, H) == OK, inst.errors()
            out.append(inst.get("theta", "theta_dot", "P_L", "omega", "i"))
    return np.array(out)


@pytest.mark.parametrize("omega_cmd, T_f", [pytest.param(50.0, 20.0, marks=pytest.mark.slow),
                                            pytest.param(-120.0, -5.0, marks=pytest.mark.slow),
                                            (10.0, 0.0)])
def test_hydraulic_steady_state(fmu_dir, omega_cmd, T_f):
    x = isolated(_drive, fmu_dir, {}, omega_cmd, T_f, 0.0, 30000)  # 3 s: 75 rudder lags
    _, th_d, P_L, w, _ = x[-1]
    assert th_d == pytest.approx((P["D_p"] * w - P["C_t"] * P_L) / P["D_m"], rel=1e-9)
    assert P["D_m"] * P_L == pytest.approx(P["B"] * th_d + T_f, rel=1e-9, abs=1e-9)
    # and it is a steady state: nothing moved over the last 0.1 s but theta
    assert np.ptp(x[-1000:, 1]) <= 1e-9 * abs(th_d) + 1e-15


def test_pressure_mode_frequency_matches_linearisation(fmu_dir):
    wd, zeta = pressure_mode(P)
    assert 900.0 < wd < 960.0 and 0.01 < zeta < 0.05  # the spec's 920-940 rad/s, 0.03
    x = isolated(_drive, fmu_dir, {}, 20.0, 0.0, 0.0, 2000)
    t = np.arange(1, len(x) + 1) * H
    dP = np.diff(x[:, 2]) / H  # removes the slow rise; the motor mode has decayed by then
    m = (t[1:] > 0.04) & (t[1:] < 0.2)
    s = np.sign(dP[m])
    crossings = t[1:][m][1:][s[1:] != s[:-1]]
    w_measured = math.pi / np.mean(np.diff(crossings))
    assert len(crossings) > 30
    assert w_measured == pytest.approx(wd, rel=0.01)


def test_speed_limit_saturates_command(fmu_dir):
    low = isolated(_drive, fmu_dir, {"omega_max": 100.0}, 1000.0, 0.0, 0.0, 5000)
    at = isolated(_drive, fmu_dir, {"omega_max": 100.0}, 100.0, 0.0, 0.0, 5000)
    np.testing.assert_array_equal(low, at)
    assert low[-1, 3] == pytest.approx(100.0, rel=0.02)
