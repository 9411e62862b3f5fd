"""EKF friction estimator and the closed loops, through the FMUs.

- EKF on a constant true friction: a shaft held at v0 by u = T_f(v0) (so T_f is constant),
  measured with the sensor's noise; from a(0) = 0 the estimate must come within 5% of the
  true friction within 0.1 s and stay there (the spec's Q, R, P0: with P0_a = 1e-2 the first
  measurements pull a_hat to the torque balance within a few tens of samples);
- the EKF's time update against the model written out here (noise-free, one step);
- closed loops: WFC has a lower RMD than NFC on the sine (10 s, one velocity reversal);
  the co-simulation against the monolithic reference, which reproduces the sensor's noise
  sample for sample and stays within 1e-3 rad/s of the co-simulated velocity.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import OK, in_dir, isolated, open_fmu

from components.friction.tustin import tustin_curve
from components.sensors.velocity_sensor import normal_sample
from cosim.accuracy.reference import MonolithicReference, coupling_error
from cosim.engine.master import simulate
from cosim.reporting import metrics
from cosim.topologies.tustin import STEP, TUSTIN, J, shaft_loop

EKF = "EKFFrictionRotational"
T_CONVERGE = 0.1  # s, the stated bound


def _estimate(fmu_dir, v0, torque, n, seed):
    with open_fmu(fmu_dir, EKF, {"J": J, "Ts": STEP}) as inst:
        out = []
        for k in range(n):
            inst.set(z=v0 + 1e-3 * normal_sample(seed, k), u=torque)
            out.append(inst.get("T_f_hat", "a_hat", "v_hat"))
            assert inst.step(k * STEP, STEP) == OK, inst.errors()
        return np.array(out), inst.errors()


@pytest.mark.parametrize("v0", [0.5, 0.05, -0.2])
def test_ekf_converges_to_constant_friction(fmu_dir, v0):
    true = tustin_curve(v0, *(TUSTIN[k] for k in ("c0", "c1", "c2", "c3", "c4")))
    est, errors = isolated(_estimate, fmu_dir, v0, true, 3000, 11)
    assert errors == []
    t = np.arange(len(est)) * STEP
    assert est[0, 1] == pytest.approx(0.0, abs=0.05 * abs(true))  # starts from a(0) = 0 ...
    late = t >= T_CONVERGE
    assert np.all(np.abs(est[late, 0] - true) <= 0.05 * abs(true))  # ... within 5% by 0.1 s
    assert np.all(np.abs(est[late, 2] - v0) < 5e-3)


def _one_step(fmu_dir, z, u):
    with open_fmu(fmu_dir, EKF, {"J": J, "Ts": STEP, "a0": 0.3, "v0": 0.4, "R": 1e-6}) as inst:
        inst.set(z=z, u=u)
        post = inst.get("v_hat", "a_hat")
        assert inst.step(0.0, STEP) == OK
        inst.set(z=z, u=u)  # the prior's v now predicts from the posterior with u
        return post, inst.get("v_hat", "a_hat", "P_aa")


def test_ekf_update_and_prediction_follow_the_equations(fmu_dir):
    z, u = 0.41, 0.5
    post, nxt = isolated(_one_step, fmu_dir, z, u)
    P0, R = 1e-2, 1e-6
    K = P0 / (P0 + R)
    assert post[0] == pytest.approx(0.4 + K * (z - 0.4), rel=1e-14)
    assert post[1] == pytest.approx(0.3, rel=1e-14)  # no cross-covariance yet
    # prediction (eqs. 11-12) with A = [[1, g], [0, 1]], g = -Ts/J sign(v), G Q G^T on a
    Qa = (0.5 * 2 * np.pi * 0.1 * 1.0 * STEP) ** 2
    g = -STEP / J
    v_pred = post[0] + STEP / J * (u - post[1])
    Pv, Pva, Pa = (1 - K) * P0 + g * g * P0, g * P0, P0 + Qa
    # second update (eqs. 13-15) with the same measurement
    S = Pv + R
    assert nxt[0] == pytest.approx(v_pred + Pv / S * (z - v_pred), rel=1e-12)
    assert nxt[1] == pytest.approx(post[1] + Pva / S * (z - v_pred), rel=1e-12)
    assert nxt[2] == pytest.approx(Pa - Pva * Pva / S, rel=1e-12)


def _half_steps(fmu_dir, n):
    with open_fmu(fmu_dir, EKF, {"J": J, "Ts": STEP}) as inst:
        rows = []
        for k in range(n):
            inst.set(z=0.2 + 0.01 * k, u=0.3)  # a new measurement at every half step
            rows.append(inst.get("v_hat", "a_hat", "P_aa"))
            assert inst.step(k * STEP / 2, STEP / 2) == OK
        return rows


def test_ekf_samples_at_its_own_sample_time(fmu_dir):
    """Communication every Ts/2: the filter takes a measurement only at its sample instants
    (every other point) and holds its outputs in between."""
    rows = isolated(_half_steps, fmu_dir, 12)
    for k in range(1, 12, 2):
        assert rows[k] == rows[k - 1]  # mid-sample: held, the new z is ignored
    for k in range(2, 12, 2):
        assert rows[k] != rows[k - 1]  # sample instant: a new update


def _loop(fmu_dir, signal, compensated, horizon):
    res = simulate(in_dir(shaft_loop(signal, compensated), fmu_dir), horizon, STEP,
                   record=["reference.r", "shaft.v", "sensor.n"])
    return res


@pytest.mark.slow  # the fast lane checks both loops against the monolithic reference
def test_wfc_has_lower_rmd_than_nfc_on_the_sine(fmu_dir):
    nfc = isolated(_loop, fmu_dir, "sine", False, 10.0)
    wfc = isolated(_loop, fmu_dir, "sine", True, 10.0)
    assert np.array_equal(nfc["sensor.n"], wfc["sensor.n"])  # the same sensor noise
    e_n = nfc["reference.r"] - nfc["shaft.v"]
    e_w = wfc["reference.r"] - wfc["shaft.v"]
    assert metrics.rmd(e_w) < metrics.rmd(e_n)


@pytest.mark.parametrize("compensated", [False, True], ids=["NFC", "WFC"])
def test_cosim_matches_monolithic_reference(fmu_dir, compensated):
    system = in_dir(shaft_loop("sine", compensated), fmu_dir)
    res = isolated(_loop, fmu_dir, "sine", compensated, 1.0)
    ref = MonolithicReference(system).run(1.0, STEP)
    assert np.array_equal(res["sensor.n"], ref["sensor.n"])  # sampled at the same instants
    ce = coupling_error(res, ref, "shaft.v")
    # friction held over 1 ms vs following v(t): an O(h) difference, far below the
    # tracking error (~1e-2 rad/s) and above rounding, so the two are not the same run
    assert 1e-9 < ce["max_abs"] < 1e-3
