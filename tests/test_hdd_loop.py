"""Hard-disk loop blocks and loops through the FMUs (Lou et al. 1998, docs/scenarios/hdd_ptos.md).

- PTOS: f and f' continuous at y_l (and at -y_l), the braking curve outside;
- amplifier: the one saturation at +-I_m; compensator: the band characteristic;
- observer: the exact error decay at rest, convergence on a moving head;
- loops (Fig. 7 seek): steady-state errors against e_s and the observer-inclusive bounds,
  with and without the compensator; co-simulation against the monolithic reference.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import OK, in_dir, isolated, open_fmu

from cosim.accuracy.reference import MonolithicReference, coupling_error
from cosim.engine.master import simulate
from cosim.topologies.hdd import (
    A_GAIN,
    BETA1,
    FS,
    K1,
    K2,
    K_T,
    K_V,
    OMEGA_O,
    STEP,
    TRACK,
    hdd_loop,
    horizon,
)

PTOS_CASES = [
    {"k1": 2.59e3, "alpha": 0.7, "I_m": 0.55, "a": 0.1134 * 3.852e4},
    {"k1": 800.0, "alpha": 0.4, "I_m": 1.3, "a": 2.0e3},
]


def _ptos_u(fmu_dir, params, errors, v=0.0):
    with open_fmu(fmu_dir, "PTOS", params) as inst:
        out = []
        for e in errors:
            inst.set(r=e, y=0.0, y_dot=v)
            out.append(inst.get("u")[0])
        return out


@pytest.mark.parametrize("p", PTOS_CASES, ids=["hdd", "other"])
@pytest.mark.parametrize("side", [1.0, -1.0], ids=["+y_l", "-y_l"])
def test_ptos_f_and_slope_continuous_at_y_l(fmu_dir, p, side):
    k2 = math.sqrt(2.0 * p["k1"] / (p["alpha"] * p["a"]))  # the PTOS relation, eq. 2
    y_l = p["I_m"] / p["k1"]  # eq. 3
    d = 1e-6 * y_l
    es = [side * (y_l + j * d) for j in (-2, -1, 0, 1, 2)]
    u = isolated(_ptos_u, fmu_dir, p, es)
    # value at y_l: the linear region's k1 y_l = I_m
    assert u[2] == pytest.approx(side * p["I_m"], rel=1e-12)
    inner = (u[1] - u[0]) / (side * d)
    outer = (u[4] - u[3]) / (side * d)
    assert inner == pytest.approx(p["k1"], rel=1e-6)  # f' = k1/k2 inside: u' = k1
    assert outer == pytest.approx(p["k1"], rel=1e-5)  # and the same outside
    jump = (u[3] - u[1]) / (side * 2 * d)  # across y_l: no jump, slope k1
    assert jump == pytest.approx(p["k1"], rel=1e-5)
    # far outside: the braking curve k2 (sqrt(2 alpha a I_m |e|) - I_m / k2)
    far = isolated(_ptos_u, fmu_dir, p, [side * 40 * y_l], v=0.3)[0]
    expected = k2 * (side * (math.sqrt(2 * p["alpha"] * p["a"] * p["I_m"] * 40 * y_l)
                             - p["I_m"] / k2) - 0.3)
    assert far == pytest.approx(expected, rel=1e-12)


def _amp(fmu_dir, pairs):
    with open_fmu(fmu_dir, "CurrentAmplifier", {"I_m": 0.55}) as inst:
        out = []
        for a, b in pairs:
            inst.set(i_cmd=a, i_aux=b)
            out.append(inst.get("i")[0])
        return out


def test_amplifier_sums_then_saturates_once(fmu_dir):
    out = isolated(_amp, fmu_dir, [(0.3, 0.1), (0.5, 0.1), (-2.0, 0.3), (0.6, -0.2)])
    assert out == [pytest.approx(0.4), 0.55, -0.55, pytest.approx(0.4)]


def _comp(fmu_dir, params, eps_values):
    with open_fmu(fmu_dir, "BangBangCompensator", params) as inst:
        out = []
        for e in eps_values:
            inst.set(r=e, y=0.0, y_dot=0.0)
            out.append(inst.get("u", "eps"))
        return out


def test_compensator_band_characteristic(fmu_dir):
    p = {"k1": 1000.0, "beta0": 1.0, "beta1": 1e-3, "e_s_plus": 2e-6, "e_s_minus": -3e-6,
         "delta": 1e-6}
    e_plus, e_minus = 3e-6, -4e-6
    tiny = 1e-15
    eps = [tiny, 1.5e-6, e_plus, e_plus + tiny * 10, -tiny, -2e-6, e_minus, 1e-3, 0.0]
    out = isolated(_comp, fmu_dir, p, eps)
    ic = [u for u, _ in out]
    assert ic[0] == pytest.approx(p["k1"] * e_plus)  # bang at eps = 0+
    assert ic[1] == pytest.approx(p["k1"] * 1.5e-6)
    assert ic[2] == pytest.approx(0.0, abs=1e-18)  # no jump at the band edge
    assert ic[3] == 0.0
    assert ic[4] == pytest.approx(p["k1"] * e_minus)  # bang at eps = 0-
    assert ic[5] == pytest.approx(p["k1"] * (e_minus + 2e-6))
    assert ic[6] == pytest.approx(0.0, abs=1e-18)
    assert ic[7] == 0.0 and ic[8] == 0.0
    # eps = beta0 e - beta1 v
    (u, e), = isolated(_comp_v, fmu_dir, p)
    assert e == pytest.approx(1e-6 - 1e-3 * 2e-3)


def _comp_v(fmu_dir, p):
    with open_fmu(fmu_dir, "BangBangCompensator", p) as inst:
        inst.set(r=1e-6, y=0.0, y_dot=2e-3)
        return [inst.get("u", "eps")]


def _observer(fmu_dir, params, ys, i, h):
    with open_fmu(fmu_dir, "StateObserver", params) as inst:
        out = []
        for k, y in enumerate(ys):
            inst.set(y=y, i=i)
            out.append(inst.get("y_hat", "v_hat"))
            assert inst.step(k * h, h) == OK, inst.errors()
        return out


def test_observer_error_decays_as_double_pole_at_rest(fmu_dir):
    """y held at y0 + D, the estimate at y0 at rest: y - y_hat = D e^{-pt} (1 - pt)."""
    p = {"a": 4000.0, "omega_o": 1e4, "y0": 0.2}
    D, h, n = 3e-6, 7e-6, 300
    out = isolated(_observer, fmu_dir, p, [p["y0"] + D] * n, 0.0, h)
    w = p["omega_o"]
    for k, (yh, vh) in enumerate(out):
        t = k * h
        assert p["y0"] + D - yh == pytest.approx(D * math.exp(-w * t) * (1 - w * t),
                                                 abs=1e-9 * D)
        assert vh == pytest.approx(w * w * D * t * math.exp(-w * t), abs=1e-9 * D * w)


def test_observer_converges_on_a_moving_head(fmu_dir):
    """True head y = y0 + v0 t + a i t^2 / 2; the estimate starts at y0, at rest."""
    p = {"a": A_GAIN, "omega_o": OMEGA_O, "y0": -1e-3}
    i, v0, h, n = 0.02, 0.3, STEP, 1000  # 1000 steps = 135 / omega_o
    ts = np.arange(n) * h
    ys = list(p["y0"] + v0 * ts + 0.5 * A_GAIN * i * ts ** 2)
    out = np.array(isolated(_observer, fmu_dir, p, ys, i, h))
    v_true = v0 + A_GAIN * i * ts
    err_y = np.abs(np.array(ys) - out[:, 0])
    err_v = np.abs(v_true - out[:, 1])
    assert err_v[5] > 0.1 * v0  # initially wrong
    # at the end within what sampling y once per step allows: the held y lags by up to v h,
    # and the velocity estimate integrates that sawtooth through l2 = omega_o^2 over a step
    assert err_y[-1] < v_true[-1] * h
    assert err_v[-1] < (OMEGA_O * h) ** 2 * v_true[-1]
    assert err_v[-1] < 1e-2 * err_v[5]


# --- loops --------------------------------------------------------------------------------
def _loop_error(fmu_dir, compensator, observer):
    res = simulate(in_dir(hdd_loop("fig7", compensator, observer), fmu_dir), horizon("fig7"),
                   STEP, record=["reference.r", "vcm.y", "friction.F"])
    e = np.abs(res["reference.r"] - res["vcm.y"])
    tail = e[-len(e) // 10:]
    return float(tail.mean()), float(tail.max())


def _bounds():
    """e_s and the observer-inclusive bounds, derived here from the loop equations at rest."""
    e_s = FS / (K_T * K1)
    l1, l2 = 2.0 * OMEGA_O, OMEGA_O ** 2
    # i = k1 (r - y_hat) - k2 v_hat, y - y_hat = a i / l2, v_hat = l1 a i / l2, k_t i = F
    e_obs = FS / K_T * (1.0 + A_GAIN * (K1 + K2 * l1) / l2) / K1
    # eps = (r - y_hat) - beta1 v_hat = 0
    e_comp_obs = K_V * FS * (1.0 + BETA1 * l1) / l2
    return e_s, e_obs, e_comp_obs


def test_uncompensated_error_ideal_state_feedback_within_e_s(fmu_dir):
    e_s, _, _ = _bounds()
    mean, peak = isolated(_loop_error, fmu_dir, False, False)
    assert 0.01 * TRACK < mean and peak < e_s


def test_uncompensated_error_with_observer_within_observer_bound(fmu_dir):
    _, e_obs, _ = _bounds()
    mean, peak = isolated(_loop_error, fmu_dir, False, True)
    assert 0.01 * TRACK < mean and peak < e_obs


def test_compensated_error_ideal_state_feedback_below_005_track(fmu_dir):
    mean, peak = isolated(_loop_error, fmu_dir, True, False)
    assert peak < 0.05 * TRACK


def test_compensated_error_with_observer_within_observer_bias_bound(fmu_dir):
    """With the observer the compensator zeroes the estimated eps; the bias remains."""
    _, _, e_comp_obs = _bounds()
    mean, peak = isolated(_loop_error, fmu_dir, True, True)
    assert peak < e_comp_obs


def _coupling(fmu_dir, T, h):
    system = in_dir(hdd_loop("fig7", False, True), fmu_dir)
    ref = MonolithicReference(system, method="Radau").run(T, h)
    res = simulate(system, T, h, record=["vcm.y"])
    return coupling_error(res, ref, "vcm.y")["max_abs"]


def test_cosim_converges_to_monolithic_reference_first_order(fmu_dir):
    """Same equations: the coupling error of the held friction force halves with h."""
    T = 2e-3
    d1 = isolated(_coupling, fmu_dir, T, STEP)
    d2 = isolated(_coupling, fmu_dir, T, STEP / 2)
    assert d1 < 1e-3 * 5e-3  # relative to the seek's scale
    assert 1.6 < d1 / d2 < 2.4


# --- the observer with a bias state (variant) ---------------------------------------------
def _bias_observer(fmu_dir, params, y, i, h, n):
    with open_fmu(fmu_dir, "BiasStateObserver", params) as inst:
        out = []
        for k in range(n):
            inst.set(y=y, i=i)
            out.append(inst.get("y_hat", "v_hat", "d_hat"))
            assert inst.step(k * h, h) == OK, inst.errors()
        return out


def test_bias_observer_follows_the_exact_sampled_triple_pole_system(fmu_dir):
    """Head at rest at y0 + D, current i held: the innovation state x = (y - y_hat, v_hat,
    d_hat) follows x' = M x + (0, a i, 0), M with the triple pole, sampled exactly (matrix
    exponential of the augmented system, computed here by scipy); it ends at y_hat = y,
    v_hat = 0, d_hat = -a i (the held current's acceleration seen as a bias)."""
    import scipy.linalg

    p = {"a": 4000.0, "omega_o": 1e4, "y0": 0.2}
    D, i, h, n = 3e-6, 0.02, 7e-6, 600
    out = isolated(_bias_observer, fmu_dir, p, p["y0"] + D, i, h, n)
    w, b = p["omega_o"], p["a"] * i
    aug = np.zeros((4, 4))
    aug[:3, :3] = [[-3 * w, -1.0, 0.0], [3 * w * w, 0.0, 1.0], [w ** 3, 0.0, 0.0]]
    aug[1, 3] = b
    x = np.array([D, 0.0, 0.0, 1.0])
    step = scipy.linalg.expm(aug * h)
    for yh, vh, dh in out:
        assert p["y0"] + D - yh == pytest.approx(x[0], abs=1e-9 * D)
        assert vh == pytest.approx(x[1], abs=1e-9 * (D * w + b / w))
        assert dh == pytest.approx(x[2], abs=1e-9 * (D * w * w + b))
        x = step @ x
    assert out[-1][2] == pytest.approx(-b, rel=1e-6)


def _bias_loop(fmu_dir, compensator):
    res = simulate(in_dir(hdd_loop("fig7", compensator, True, structure="bias"), fmu_dir),
                   horizon("fig7"), STEP, record=["reference.r", "vcm.y", "friction.F",
                                                  "observer.y_hat", "observer.d_hat"])
    e = np.abs(res["reference.r"] - res["vcm.y"])[-len(res) // 10:]
    return (float(e.max()), float(res["friction.F"][-1]), float(res["observer.d_hat"][-1]),
            float(res["vcm.y"][-1] - res["observer.y_hat"][-1]))


def test_bias_observer_absorbs_the_friction_at_rest(fmu_dir):
    """Uncompensated seek with the bias-state observer: the head rests with friction F
    held, so y'' = 0 = a i + d: d_hat = -k_v F and y_hat = y (no rest bias), and the rest
    error is the ideal loop's, within e_s."""
    e_s, _, _ = _bounds()
    peak, F, d_hat, dy = isolated(_bias_loop, fmu_dir, False)
    assert d_hat == pytest.approx(-K_V * F, rel=1e-3)
    assert abs(dy) < 1e-3 * TRACK
    assert peak < e_s


def test_compensated_error_with_bias_observer_below_005_track(fmu_dir):
    """Without the observer's rest bias the compensator zeroes the true error too (the
    position-only observer leaves ~0.6 track here)."""
    peak, _, _, _ = isolated(_bias_loop, fmu_dir, True)
    assert peak < 0.05 * TRACK
