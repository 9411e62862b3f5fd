"""LuGre friction through its FMUs (translational and rotational), against analytic results.

- steady state: at constant v the force is the Stribeck curve sign(v) g(v) + sigma2 v;
- small displacements: F = sigma0 z with z following the displacement (a spring sigma0);
- the bristle bound: from z at +-Fs/sigma0, random high-speed reversals keep |z| <= Fs/sigma0;
- stiffness: one long step equals many short ones (exact for held v, stable at any step).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import OK, isolated, open_fmu

# Hard-disk values [Lou et al. Table 1] and a rotational set with other magnitudes.
CASES = {
    "LuGreTranslational": {"sigma0": 1e2, "sigma1": 5e-4, "sigma2": 1e-3, "Fc": 5e-4,
                           "Fs": 7.25e-4, "vs": 1e-4, "z0": 0.0},
    "LuGreRotational": {"sigma0": 2e3, "sigma1": 1.0, "sigma2": 0.05, "Fc": 0.2,
                        "Fs": 0.35, "vs": 0.01, "z0": 0.0},
}


def stribeck_force(v: float, p: dict) -> float:
    """sign(v) (Fc + (Fs - Fc) exp(-(v/vs)^2)) + sigma2 v, written out independently."""
    g = p["Fc"] + (p["Fs"] - p["Fc"]) * math.exp(-((v / p["vs"]) ** 2))
    return math.copysign(g, v) + p["sigma2"] * v


def _steady(fmu_dir, model, params, v, steps, h):
    with open_fmu(fmu_dir, model, params) as inst:
        for k in range(steps):
            inst.set(v=v, x=0.0, F_applied=0.0)
            assert inst.step(k * h, h) == OK, inst.errors()
        return inst.get("F", "z")


@pytest.mark.parametrize("model", sorted(CASES))
@pytest.mark.parametrize("ratio", [-30.0, -2.0, -0.5, -0.05, 0.05, 0.5, 1.0, 3.0, 100.0])
def test_steady_state_is_stribeck_curve(fmu_dir, model, ratio):
    p = CASES[model]
    v = ratio * p["vs"]
    g_min = min(p["Fc"], p["Fs"])
    tau = p["Fs"] / (p["sigma0"] * abs(v))  # slowest bristle time constant at this v
    h = min(tau / 3.0, 1.0)
    F, z = isolated(_steady, fmu_dir, model, p, v, 300, h)
    assert F == pytest.approx(stribeck_force(v, p), rel=1e-10, abs=1e-12 * g_min)
    assert p["sigma0"] * abs(z) == pytest.approx(abs(stribeck_force(v, p) - p["sigma2"] * v),
                                                 rel=1e-10)


def _small_path(fmu_dir, model, params, xs, h):
    """Move along the positions ``xs`` with v = dx/h held per step; read sigma0 z at rest."""
    out = []
    with open_fmu(fmu_dir, model, params) as inst:
        for k in range(len(xs) - 1):
            inst.set(v=(xs[k + 1] - xs[k]) / h, x=xs[k])
            assert inst.step(k * h, h) == OK, inst.errors()
            inst.set(v=0.0, x=xs[k + 1])
            out.append(inst.get("F")[0])
    return out


@pytest.mark.parametrize("model", sorted(CASES))
def test_small_displacements_are_a_spring_sigma0(fmu_dir, model):
    p = CASES[model]
    amp = 1e-4 * p["Fc"] / p["sigma0"]  # far inside the presliding range Fs / sigma0
    k = np.arange(201)
    xs = list(amp * (np.sin(0.1 * k) + 0.4 * np.sin(0.37 * k)))
    h = 1e-3
    F = isolated(_small_path, fmu_dir, model, p, xs, h)
    expected = p["sigma0"] * np.array(xs[1:])  # z follows x: F at rest = sigma0 x
    # dz/dx = 1 - sigma0 sign(v) z / g, so |z - x| <= travel * sigma0 max|z| / min g
    travel = float(np.sum(np.abs(np.diff(xs))))
    z_max = 1.5 * float(np.max(np.abs(xs)))
    tol = p["sigma0"] * travel * p["sigma0"] * z_max / min(p["Fc"], p["Fs"])
    assert tol < 1e-2 * p["sigma0"] * amp  # the bound is tight enough to mean "a spring"
    assert np.max(np.abs(np.array(F) - expected)) <= tol
    # and it is a spring, not a constant: the force spans +-sigma0 amp
    assert np.ptp(F) > p["sigma0"] * amp


def _reversals(fmu_dir, model, params, seed):
    rng = np.random.default_rng(seed)
    zs = []
    with open_fmu(fmu_dir, model, params) as inst:
        t = 0.0
        zs.append(inst.get("z")[0])
        for _ in range(600):
            speed = 10.0 ** rng.uniform(-1, 3) * params["vs"]
            v = speed * rng.choice([-1.0, 1.0])
            h = 10.0 ** rng.uniform(-7, -2)
            inst.set(v=v)
            assert inst.step(t, h) == OK, inst.errors()
            t += h
            zs.append(inst.get("z")[0])
    return zs


@pytest.mark.parametrize("model", sorted(CASES))
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_bristle_deflection_stays_bounded_after_reversals(fmu_dir, model, sign):
    p = dict(CASES[model])
    bound = p["Fs"] / p["sigma0"]
    p["z0"] = sign * bound  # start at the bound
    zs = np.array(isolated(_reversals, fmu_dir, model, p, 7 if sign > 0 else 8))
    assert np.max(np.abs(zs)) <= bound * (1.0 + 1e-9)
    # the reversals really drove z across its range
    assert zs.max() > 0.5 * bound and zs.min() < -0.5 * bound


def _one_vs_many(fmu_dir, model, params, v, h, n):
    res = []
    for steps in (1, n):
        with open_fmu(fmu_dir, model, params) as inst:
            inst.set(v=v)
            for k in range(steps):
                assert inst.step(k * h / steps, h / steps) == OK, inst.errors()
            res.append(inst.get("z", "F"))
    return res


@pytest.mark.parametrize("model", sorted(CASES))
def test_long_step_equals_many_short_steps(fmu_dir, model):
    """The bristle ODE is stiff: a step 1000x its time constant is still exact."""
    p = dict(CASES[model])
    p["z0"] = -0.8 * p["Fs"] / p["sigma0"]
    v = 50.0 * p["vs"]
    tau = p["Fc"] / (p["sigma0"] * v)
    (z1, F1), (zn, Fn) = isolated(_one_vs_many, fmu_dir, model, p, v, 3.0 * tau, 1000)
    assert z1 == pytest.approx(zn, rel=1e-12)
    assert F1 == pytest.approx(Fn, rel=1e-12)
    # against the closed form z_ss + (z0 - z_ss) exp(-sigma0 v t / g)
    g = p["Fc"] + (p["Fs"] - p["Fc"]) * math.exp(-(v / p["vs"]) ** 2)
    z_ss = g / p["sigma0"]
    assert z1 == pytest.approx(z_ss + (p["z0"] - z_ss) * math.exp(-3.0 * tau * p["sigma0"]
                                                                  * v / g), rel=1e-12)
