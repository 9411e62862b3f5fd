"""The adaptive robust controller through its FMU and in the loop.

- projection: a sliding variable of one sign with a regressor that drives every estimate
  out of its range leaves each estimate at its bound, never beyond, at every step;
- the controller samples at Ts and holds its output between samples;
- in the DDVC loop with friction, ARC with adaptation tracks a slow sine better (RMD) than
  the same ARC with the adaptation frozen at the 30%-off nominal values.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import OK, in_dir, isolated, open_fmu

from components.controllers.arc import AdaptiveRobustController
from cosim.engine.master import simulate
from cosim.reporting import metrics
from cosim.topologies.ddvc import STEP, arc_tuning, ddvc_loop

NAMES = ("sigma0", "sigma1", "beta")


def _push(fmu_dir, params, sign, steps):
    rows = []
    with open_fmu(fmu_dir, "AdaptiveRobustController", params) as inst:
        for k in range(steps):
            # e = theta - theta_d of one sign, moving in that direction: p = sign * 0.06
            inst.set(theta=sign * 0.01, theta_dot=sign * 0.05, P_L=0.0, theta_d=0.0,
                     theta_d_dot=0.0, theta_d_ddot=0.0)
            assert inst.step(k * STEP, STEP) == OK, inst.errors()
            rows.append(inst.get(*(f"{n}_hat" for n in NAMES), "omega_cmd", "p"))
    return np.array(rows)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_projection_keeps_estimates_in_bounds(fmu_dir, sign):
    par = arc_tuning()
    par.update({f"Gamma_{n}": 100.0 * par[f"Gamma_{n}"] for n in NAMES})  # a hard push
    x = isolated(_push, fmu_dir, par, sign, 3000)
    assert np.all(np.sign(x[:, 4]) == sign)
    # phi = [z0_hat, theta' - alpha z1_hat, theta'] with p of one sign: sigma0 and beta are
    # pushed down, sigma1 up (z1_hat exceeds theta'/alpha by the observer's correction)
    for k, n in enumerate(NAMES):
        lo, hi = par[f"{n}_min"], par[f"{n}_max"]
        assert np.all((x[:, k] >= lo) & (x[:, k] <= hi)), n
    assert x[-1, 0] == par["sigma0_min"]
    assert x[-1, 1] == par["sigma1_max"]
    assert x[-1, 2] == par["beta_min"]
    # the push is strong enough: the same law with wide bounds leaves the original range
    wide = dict(par, sigma0_min=0.0, sigma0_max=1e15, sigma1_min=0.0, sigma1_max=1e15,
                beta_min=0.0, beta_max=1e15)
    k = AdaptiveRobustController(**wide)
    for j in range(3000):
        k.u.update(theta=sign * 0.01, theta_dot=sign * 0.05, P_L=0.0, theta_d=0.0,
                   theta_d_dot=0.0, theta_d_ddot=0.0)
        k.compute_outputs(j * STEP)
        k.advance(j * STEP, STEP)
    free = k.state["X"]
    assert free[0] < par["sigma0_min"] and free[1] > par["sigma1_max"]
    assert free[2] < par["beta_min"]


def test_output_held_between_samples(fmu_dir):
    x = isolated(_push, fmu_dir, arc_tuning(), 1.0, 50)
    w = x[:, 3]
    # row k is read at t = (k + 1) h; Ts = 10 h: the output changes only at t = j Ts
    changes = np.nonzero(np.diff(w))[0] + 1
    assert len(changes) >= 4
    assert np.all((changes + 1) % 10 == 0)


def _loop_rmd(fmu_dir, adapt, T):
    res = simulate(in_dir(ddvc_loop("ARC", "sine", adapt=adapt), fmu_dir), T, STEP,
                   record=["prefilter.r_f", "plant.theta", "controller.sigma0_hat"])
    return metrics.rmd(res["prefilter.r_f"] - res["plant.theta"])


@pytest.mark.slow
def test_adaptation_beats_frozen_nominal_on_slow_sine(fmu_dir):
    adaptive = isolated(_loop_rmd, fmu_dir, 1, 4.0)
    frozen = isolated(_loop_rmd, fmu_dir, 0, 4.0)
    assert adaptive < frozen
