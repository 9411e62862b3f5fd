"""The further friction models (``docs/friction_models.md``) against analytic results, their
step convergence, and their exchangeability in the hard-disk loop.

- Dahl: the presliding curve under a monotone displacement from rest, in closed form for
  alpha = 1 (F = Fc (1 - exp(-sigma0 x / Fc))) and alpha = 2 (F = Fc (1 - 1 / (1 +
  sigma0 x / Fc))), at sigma0 = 1e5 N/m with 1 ms steps;
- elasto-plastic: under a monotone displacement F = sigma0 x + sigma1 v up to z_ba (elastic),
  then z(x) from the quadrature x = z_ba + int dzeta / (1 - a(zeta) zeta / z_max); the ramp's
  sub-steps converge (second order) to a fine-step solution of the same equation; a mass
  under a small oscillating force does not drift on it (it does on LuGre);
- Maxwell-slip: the piecewise-linear virgin curve sum_i min(k_i |x - x0|, W_i), and a minor
  loop that closes on the outer branch (nonlocal memory);
- GMS: at constant v the force settles on its Stribeck curve s(v) sgn(v) + sigma2 v;
- Karnopp: the Stribeck slip curve, and the stick band holding the applied force up to Fs;
- stiffness: one 1 ms step equals a thousand 1 us steps (exact kernels) at sigma0 = 1e5 N/m,
  and the derivatives the monolithic reference integrates give the state the kernels step to;
- exchangeability: each replaces LuGre in the HDD loop by a data change, and the loop reports
  its coupling error against the monolithic reference; each holds the stiff (1e5 N/m)
  contact of the presliding loop at 1 ms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import OK, fast_lane, in_dir, isolated, open_fmu
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

from components.friction.dahl import Dahl
from components.friction.elastoplastic import ElastoPlastic
from components.friction.gms import GMS
from components.friction.maxwell_slip import N_MAX
from cosim.accuracy.reference import MonolithicReference, coupling_error
from cosim.engine.master import simulate
from cosim.topologies.hdd import FS, LUGRE, STEP, hdd_loop
from cosim.topologies.presliding import X_START, presliding_loop

H = 1e-3  # the loops' communication step


def _open(fmu_dir, model, params):
    """``open_fmu`` with the Integer parameter N set by fmi2SetInteger."""
    inst = open_fmu(fmu_dir, model, initialize=False)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    if "N" in params:
        inst.fmu.setInteger([inst.vr["N"]], [int(params["N"])])
    inst.set(**{k: v for k, v in params.items() if k != "N"})
    inst.fmu.exitInitializationMode()
    return inst


def _drive_v(fmu_dir, model, params, v, steps, h, outputs=("F",)):
    """Hold v for ``steps`` steps of ``h`` (x follows); the outputs after each step."""
    rows = []
    with _open(fmu_dir, model, params) as inst:
        for k in range(steps):
            inst.set(x=v * k * h, v=v, F_applied=0.0)
            assert inst.step(k * h, h) == OK, inst.errors()
            inst.set(x=v * (k + 1) * h)
            rows.append(inst.get(*outputs))
    return rows


# --- Dahl --------------------------------------------------------------------------------
@pytest.mark.parametrize("alpha", [1.0, 2.0])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_dahl_presliding_curve_is_the_closed_form(fmu_dir, alpha, sign):
    p = {"sigma0": 1e5, "Fc": 1.5, "alpha": alpha, "z0": 0.0}
    v = sign * 2e-3  # 2 um per 1 ms step: deep presliding to sliding over 60 steps
    F = np.array(isolated(_drive_v, fmu_dir, "DahlTranslational", p, v, 60, H))[:, 0]
    x = np.abs(v) * H * np.arange(1, 61)
    r = p["sigma0"] * x / p["Fc"]
    expected = p["Fc"] * (-np.expm1(-r) if alpha == 1.0 else r / (1.0 + r))
    np.testing.assert_allclose(sign * F, expected, rtol=1e-12, atol=0)
    assert expected[0] < 0.2 * p["Fc"] and expected[-1] > 0.85 * p["Fc"]  # the whole curve


# --- elasto-plastic ------------------------------------------------------------------------
EP = {"sigma0": 1e5, "sigma1": 300.0, "sigma2": 0.5, "Fc": 1.0, "Fs": 1.5, "vs": 1e-2,
      "beta": 0.4, "z0": 0.0}


def _ramp(zeta, z_ba, z_max):
    """a(zeta), written out here independently of the kernel."""
    if zeta <= z_ba:
        return 0.0
    return 0.5 * math.sin(math.pi * (zeta - (z_max + z_ba) / 2) / (z_max - z_ba)) + 0.5


def test_elastoplastic_presliding_curve(fmu_dir):
    v = 1e-3
    rows = np.array(isolated(_drive_v, fmu_dir, "ElastoPlasticTranslational", EP, v, 60, H,
                             ("F", "z")))
    F, z = rows[:, 0], rows[:, 1]
    x = v * H * np.arange(1, 61)
    s0 = EP["sigma0"]
    g = EP["Fc"] + (EP["Fs"] - EP["Fc"]) * math.exp(-(v / EP["vs"]) ** 2)
    z_ba, z_max = EP["beta"] * EP["Fc"] / s0, g / s0

    def f(zeta):
        return 1.0 - _ramp(zeta, z_ba, z_max) * zeta / z_max

    def z_exact(xi):
        if xi <= z_ba:
            return xi
        return brentq(lambda zz: z_ba + quad(lambda q: 1.0 / f(q), z_ba, zz, limit=200)[0] - xi,
                      z_ba, z_max * (1 - 1e-9), xtol=1e-18)

    elastic = x <= z_ba
    assert 2 <= elastic.sum() < len(x) - 10
    # elastic range: no creep, z = x and F = sigma0 x + sigma1 v + sigma2 v exactly
    np.testing.assert_allclose(z[elastic], x[elastic], rtol=1e-12)
    np.testing.assert_allclose(F[elastic], s0 * x[elastic] + (EP["sigma1"] + EP["sigma2"]) * v,
                               rtol=1e-12)
    expected = np.array([z_exact(xi) for xi in x])
    assert np.max(np.abs(z - expected)) < 2e-5 * z_max
    assert expected[-1] > 0.99 * z_max  # into sliding


def _ramp_travel(resolution, xi):
    k = ElastoPlastic(**EP)
    k.resolution = resolution
    z_ba, z_max = k.limits(1e-3)
    return k.travel(z_ba, xi, 1e-3) / z_max


def test_elastoplastic_ramp_converges_to_the_fine_solution():
    """Second order: halving the sub-step resolution quarters the error, measured against
    the same scheme at a 100x finer resolution, after 1, 3 and 10 ramp widths of travel."""
    k = ElastoPlastic(**EP)
    z_ba, z_max = k.limits(1e-3)
    for span in (1.0, 3.0, 10.0):
        xi = span * (z_max - z_ba)
        fine = _ramp_travel(5e-5, xi)
        errors = [abs(_ramp_travel(r, xi) - fine) for r in (0.04, 0.02, 0.01, 0.005)]
        ratios = [a / b for a, b in zip(errors, errors[1:])]
        assert all(2.5 < q < 6.0 for q in ratios), (span, errors)
        assert errors[-1] < 2e-5  # the default resolution, relative to z_max


# --- Maxwell-slip ----------------------------------------------------------------------------
MS = {"N": 4, "k_1": 3e4, "k_2": 2e4, "k_3": 4e4, "k_4": 1e4,
      "W_1": 0.06, "W_2": 0.3, "W_3": 0.2, "W_4": 0.5, "x0": 0.25}
MS_K = [MS[f"k_{i}"] for i in range(1, 5)]
MS_W = [MS[f"W_{i}"] for i in range(1, 5)]


def _drive_x(fmu_dir, model, params, xs):
    out = []
    with _open(fmu_dir, model, params) as inst:
        for k, x in enumerate(xs):
            inst.set(x=x, v=0.0)
            out.append(inst.get("F")[0])
            assert inst.step(k * H, H) == OK, inst.errors()
    return out


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_maxwell_slip_virgin_curve_is_piecewise_linear(fmu_dir, sign):
    d = np.linspace(0.0, 7e-5, 71)  # past the last break W_4 / k_4 = 5e-5
    xs = list(MS["x0"] + sign * d)
    F = np.array(isolated(_drive_x, fmu_dir, "MaxwellSlipTranslational", MS, xs))
    expected = sign * sum(np.minimum(k * d, W) for k, W in zip(MS_K, MS_W))
    # x0 + d rounds to the ulp of x0: k_total ulp(x0) per step at most
    np.testing.assert_allclose(F, expected, rtol=1e-12, atol=1e-10)
    assert F[-1] == pytest.approx(sign * sum(MS_W), rel=1e-15)  # all elements sliding


def test_maxwell_slip_minor_loop_closes_on_the_outer_branch(fmu_dir):
    """Up to a, down to b, back up through a: beyond a the virgin curve continues (the
    elements' memory of the minor loop is wiped out)."""
    x0 = MS["x0"]
    up, down, back = (np.linspace(0, 3e-5, 31), np.linspace(3e-5, 1e-5, 21)[1:],
                      np.linspace(1e-5, 4.5e-5, 36)[1:])
    d = np.concatenate([up, down, back])
    F = np.array(isolated(_drive_x, fmu_dir, "MaxwellSlipTranslational", MS, list(x0 + d)))

    def element(k, W, path):
        f, out = 0.0, []
        for a, b in zip(path, path[1:]):
            f = min(max(f + k * (b - a), -W), W)
            out.append(f)
        return np.array([0.0] + out)

    expected = sum(element(k, W, d) for k, W in zip(MS_K, MS_W))
    np.testing.assert_allclose(F, expected, rtol=1e-11, atol=1e-10)
    virgin = sum(np.minimum(k * d, W) for k, W in zip(MS_K, MS_W))
    assert not np.allclose(F[len(up):len(up) + 30], virgin[len(up):len(up) + 30])  # hysteresis
    beyond = d >= 3e-5 + 1e-12
    beyond[:len(up) + len(down)] = False
    np.testing.assert_allclose(F[beyond], virgin[beyond], rtol=1e-11, atol=1e-10)


# --- GMS -------------------------------------------------------------------------------------
GMS_P = {"N": 3, "k_1": 5e4, "k_2": 3e4, "k_3": 2e4, "alpha_1": 1.0, "alpha_2": 3.0,
         "alpha_3": 6.0, "Fc": 0.8, "Fs": 1.3, "vs": 5e-3, "delta": 1.5, "C": 500.0,
         "sigma2": 0.2}


def stribeck_gms(v, p):
    return math.copysign(p["Fc"] + (p["Fs"] - p["Fc"]) * math.exp(-abs(v / p["vs"])
                                                                  ** p["delta"]), v)


@pytest.mark.parametrize("v", [-0.2, -4e-3, 1e-4, 2e-3, 5e-3, 0.05])
def test_gms_sliding_limit_is_its_stribeck_curve(fmu_dir, v):
    # every element reaches its limit after at most 1.3 N / 2e4 N/m of travel, then slips
    steps = int(math.ceil(2.0 * 1.3 / 2e4 / abs(v) / H)) + 5
    F = isolated(_drive_v, fmu_dir, "GMSTranslational", GMS_P, v, steps, H)[-1][0]
    assert F == pytest.approx(stribeck_gms(v, GMS_P) + GMS_P["sigma2"] * v, rel=1e-12)


def test_gms_presliding_is_maxwell_slip_and_lags_in_sliding():
    """Slow presliding: GMS's virgin curve is the Maxwell-slip one with W_i = a_i s(v);
    after a speed increase in sliding the force decays to the curve with time s / C."""
    k = GMS(**GMS_P)
    a = [1.0 / 10, 3.0 / 10, 6.0 / 10]
    kk = [5e4, 3e4, 2e4]
    v = 1e-4
    s = abs(stribeck_gms(v, GMS_P))
    k.u["v"] = v
    for n in range(1, 60):
        k.advance(0.0, H)
        k.compute_outputs(0.0)
        d = v * H * n
        virgin = sum(min(ki * d, ai * s) for ki, ai in zip(kk, a)) + GMS_P["sigma2"] * v
        assert k.y["F"] == pytest.approx(virgin, rel=1e-12)
    v = 1e-3  # slide: every element slips at a_i s(v)
    s = abs(stribeck_gms(v, GMS_P))
    k.u["v"] = v
    for _ in range(200):
        k.advance(0.0, H)
    assert k.state["mode"][:3] == [1, 1, 1]
    k.u["v"] = 0.05  # lower s: the slipping elements are attracted down at rate C / s
    s1 = abs(stribeck_gms(0.05, GMS_P))
    k.advance(0.0, 1e-3)
    k.compute_outputs(0.0)
    excess = (s - s1) * math.exp(-GMS_P["C"] * 1e-3 / s1)
    assert k.y["F"] == pytest.approx(s1 + excess + GMS_P["sigma2"] * 0.05, rel=1e-12)


# --- Karnopp ---------------------------------------------------------------------------------
KARNOPP = {"Fc": 0.8, "Fs": 1.3, "vs": 5e-3, "delta": 1.5, "sigma2": 0.2, "DV": 1e-4,
           "d_s": 50.0}


def _karnopp(fmu_dir, inputs):
    out = []
    with open_fmu(fmu_dir, "KarnoppFrictionTranslational", KARNOPP) as inst:
        for v, Fa in inputs:
            inst.set(v=v, F_applied=Fa)
            out.append(inst.get("F")[0])
    return out


def test_karnopp_slip_curve_and_stick_band(fmu_dir):
    slip = [-0.3, -2e-3, 1.5e-4, 5e-3, 0.1]
    stick = [(0.0, 0.5), (0.0, -1.2), (5e-5, 1.0), (-8e-5, 2.0), (0.0, 1.31), (1e-4, -9.0)]
    F = isolated(_karnopp, fmu_dir, [(v, 0.7) for v in slip] + stick)
    for v, f in zip(slip, F):
        assert f == pytest.approx(stribeck_gms(v, KARNOPP) + KARNOPP["sigma2"] * v, rel=1e-14)
    for (v, Fa), f in zip(stick, F[len(slip):]):
        held = Fa + KARNOPP["d_s"] * v
        assert f == pytest.approx(max(-1.3, min(1.3, held)), rel=1e-14)


# --- stiffness and the reference's equations -------------------------------------------------
STIFF = {"DahlTranslational": {"sigma0": 1e5, "Fc": 1.0, "alpha": 1.0, "z0": 0.0},
         "GMSTranslational": {"N": N_MAX, **{f"k_{i}": 1e5 for i in range(1, N_MAX + 1)}}}


def _one_vs_many(fmu_dir, model, params, vs, n):
    out = []
    for pieces in (1, n):
        with _open(fmu_dir, model, params) as inst:
            t = 0.0
            for v in vs:
                inst.set(v=v)
                for _ in range(pieces):
                    assert inst.step(t, H / pieces) == OK, inst.errors()
                    t += H / pieces
            out.append(inst.get("F")[0])
    return out


@pytest.mark.parametrize("model", sorted(STIFF))
def test_one_stiff_step_equals_a_thousand(fmu_dir, model):
    """sigma0 / k_i = 1e5 N/m: the state moves ~ 50 times its presliding range per 1 ms step
    at 5 mm/s, and one step still equals 1000 steps of 1 us (exact for held v)."""
    vs = [5e-3, -5e-3, 2e-5, -1e-5, 5e-3, 1e-3, -3e-3]
    one, many = isolated(_one_vs_many, fmu_dir, model, STIFF[model], vs, 1000)
    assert one == pytest.approx(many, rel=1e-9, abs=1e-12)


def _fine(kernel, vs, h):
    """The kernel's ``derivatives`` integrated with v held per step (Radau, tight), modes
    committed at every accepted step as the monolithic reference does."""
    x = np.array(kernel.continuous_state())
    for v in vs:
        kernel.u["v"] = v
        solver = solve_ivp(lambda t, y: kernel.derivatives(t, list(y)), (0.0, h), x,
                           method="Radau", rtol=1e-12, atol=1e-16)
        x = solver.y[:, -1]
        kernel.set_continuous_state(list(x))
        kernel.accept_step()
    return x


@pytest.mark.parametrize("kernel", [Dahl(alpha=1.0), Dahl(alpha=0.5), Dahl(alpha=3.0),
                                    ElastoPlastic(**EP)], ids=lambda k: type(k).__name__)
def test_the_step_matches_the_fine_solution_of_the_reference_equations(kernel):
    vs = [1e-3, 2e-3, -1e-3, -4e-3, 5e-4, 3e-3, 3e-3]
    stepped = type(kernel)(**kernel.p)
    for v in vs:
        stepped.u["v"] = v
        stepped.advance(0.0, H)
    fine = _fine(kernel, vs, H)
    scale = kernel.p["Fc"] / kernel.p["sigma0"]
    assert abs(stepped.state["z"] - fine[0]) < 1e-6 * scale


def test_gms_step_matches_the_fine_solution_of_the_reference_equations():
    """Stick, slip, the reversals' re-sticking and the lag, through 1 ms steps against the
    integrated derivatives (the reference's modes committed at accepted steps)."""
    vs = [2e-3, 2e-3, 5e-4, -1e-3, -3e-3, 1e-3, 3e-2, 1e-3]
    stepped, fine = GMS(**GMS_P), GMS(**GMS_P)
    for v in vs:
        stepped.u["v"] = v
        stepped.advance(0.0, H)
    x = _fine(fine, vs, H)
    np.testing.assert_allclose(stepped.continuous_state(), x, rtol=0, atol=1e-7)
    assert stepped.state["mode"] == fine.state["mode"]


# --- exchangeability in the hard-disk loop ---------------------------------------------------
HDD_VARIANTS = {
    "KarnoppFrictionTranslational": {"Fc": 5e-4, "Fs": FS, "vs": 1e-4, "delta": 2.0,
                                     "sigma2": 1e-3, "DV": 1e-6, "d_s": 0.0},
    "DahlTranslational": {"sigma0": 1e2, "Fc": 5e-4, "alpha": 1.0, "z0": 0.0},
    "ElastoPlasticTranslational": {**LUGRE, "beta": 0.5},
    "MaxwellSlipTranslational": {"N": 5, **{f"k_{i}": 20.0 for i in range(1, 6)},
                                 **{f"W_{i}": 2e-5 * (2 * i - 1) for i in range(1, 6)},
                                 "x0": -5e-3},
    "GMSTranslational": {"N": 5, **{f"k_{i}": 20.0 for i in range(1, 6)},
                         **{k: LUGRE[k] for k in ("Fc", "Fs", "vs", "sigma2")},
                         "delta": 2.0, "C": 10.0},
}


@pytest.mark.parametrize("model", sorted(HDD_VARIANTS))
def test_swapping_lugre_in_the_hdd_loop_is_a_data_change(fmu_dir, model):
    """Read from the model descriptions only: the swapped loop validates (units, causality,
    parameter ranges) and the monolithic reference has the kernel's hooks."""
    base = in_dir(hdd_loop("fig7", False, True), fmu_dir)
    system = base.replace_instance("friction", fmu=model, parameters=HDD_VARIANTS[model])
    assert system.connections == base.connections
    system.validate()
    assert type(MonolithicReference(system).kernels["friction"]).__name__ in model


def _hdd(fmu_dir, model, T, h):
    base = in_dir(hdd_loop("fig7", False, True), fmu_dir)
    system = base.replace_instance("friction", fmu=model, parameters=HDD_VARIANTS[model])
    assert system.connections == base.connections
    system.validate()
    res = simulate(system, T, h, record=["vcm.y", "friction.F"])
    ref = MonolithicReference(system, method="Radau").run(T, h)
    return (res.error, float(np.max(np.abs(res["friction.F"]))),
            coupling_error(res, ref, "vcm.y")["max_abs"])


@pytest.mark.slow
@pytest.mark.parametrize("model", sorted(HDD_VARIANTS))
def test_replaces_lugre_in_the_hdd_loop_with_its_coupling_error(fmu_dir, model):
    """One instance changed, the same connections: the seek starts, the friction stays
    within its levels, and the coupling error against the monolithic reference (the
    kernel's hooks) is small and shrinks with the step."""
    T = 2e-3
    err1, F1, d1 = isolated(_hdd, fmu_dir, model, T, STEP)
    err2, _, d2 = isolated(_hdd, fmu_dir, model, T, STEP / 2)
    assert err1 is None and err2 is None
    assert F1 <= FS + 1e-3 * 5.0 + 1e-9  # levels + sigma2 |v| (|v| < 5 m/s)
    assert d1 < 1e-3 * 5e-3  # relative to the seek's scale
    assert 1.6 < d1 / d2 < 2.4  # first order: the held inputs


# --- the stiff presliding loop at 1 ms -------------------------------------------------------
PRESLIDING_VARIANTS = {  # the models' defaults: 1 N levels, 1e5 N/m contact
    "KarnoppFrictionTranslational": {"DV": 1e-4, "d_s": 1e3},
    "DahlTranslational": {},
    "ElastoPlasticTranslational": {},
    "MaxwellSlipTranslational": {"x0": X_START},
    "GMSTranslational": {},
}


def _presliding(fmu_dir, model, stop):
    system = in_dir(presliding_loop(), fmu_dir).replace_instance(
        "friction", fmu=model, parameters=PRESLIDING_VARIANTS[model])
    res = simulate(system, stop, H)
    return res.error, res["pid.e"], res["friction.F"]


@pytest.mark.parametrize("model", fast_lane(sorted(PRESLIDING_VARIANTS), {"DahlTranslational"}))
def test_stiff_contact_in_the_presliding_loop_at_1_ms(fmu_dir, model):
    """sigma0 (sum k_i) = 1e5 N/m with the unit mass at h = 1 ms: the presliding state
    relaxes at sigma0 |v| / Fc, 1e5 per second at 1 m/s (100 per step, where an explicit
    Euler step diverges); the I-PD step from -1 m to 0 m settles, no step refused, the force
    within the models' levels plus their damping terms."""
    error, e, F = isolated(_presliding, fmu_dir, model, 3.0)
    assert error is None
    assert np.all(np.isfinite(e)) and np.all(np.isfinite(F))
    assert abs(e[0]) == 1.0 and np.max(np.abs(e[-100:])) < 1e-9
    assert np.max(np.abs(F)) < 10.0


# --- the Karnopp map in the shaft loop -------------------------------------------------------
def _shaft(fmu_dir, friction):
    from cosim.topologies.tustin import shaft_loop

    system = in_dir(shaft_loop("sine", False), fmu_dir)
    if friction is not None:
        system = system.replace_instance("friction", fmu="KarnoppFrictionRotational",
                                         parameters=friction)
    res = simulate(system, 1.0, 1e-3, record=["shaft.v", "friction.F"])
    return res["shaft.v"], res["friction.F"]


@pytest.mark.slow
def test_karnopp_replaces_tustin_in_the_shaft_loop(fmu_dir):
    """The same map in the shared parametrisation (Fc = c0, sigma2 = c1, Fs = c0 + c2,
    vs = c3, delta = c4, the same band): the swapped shaft loop runs the Tustin loop's
    trajectory bit for bit (1 s of the NFC sine, stick and slip)."""
    from cosim.topologies.tustin import STEP, TUSTIN, V_STICK, J

    c = TUSTIN
    karnopp = {"Fc": c["c0"], "sigma2": c["c1"], "Fs": c["c0"] + c["c2"], "vs": c["c3"],
               "delta": c["c4"], "DV": V_STICK, "d_s": J / STEP}
    v_t, F_t = isolated(_shaft, fmu_dir, None)
    v_k, F_k = isolated(_shaft, fmu_dir, karnopp)
    assert np.array_equal(v_t, v_k) and np.array_equal(F_t, F_k)
    assert np.min(np.abs(v_t)) < V_STICK < np.max(np.abs(v_t))  # both regimes visited


# --- no drift under small oscillating forces -------------------------------------------------
def _forced_mass(kernel, cycles=20, f=10.0, h=1e-4, bias=0.3, amplitude=0.1, m=1.0):
    """A mass on the contact under bias + amplitude sin(2 pi f t) (below breakaway), the
    force held per step (mass exact for the held force): x at the end of each cycle."""
    x = v = 0.0
    ends = []
    per = int(round(1.0 / (f * h)))
    for j in range(cycles * per):
        t = j * h
        kernel.u.update(x=x, v=v, F_applied=0.0)
        kernel.compute_outputs(t)
        a = (bias + amplitude * math.sin(2.0 * math.pi * f * t) - kernel.y["F"]) / m
        kernel.advance(t, h)
        x, v = x + v * h + a * h * h / 2.0, v + a * h
        if (j + 1) % per == 0:
            ends.append(x)
    return ends


def test_elastoplastic_does_not_drift_where_lugre_does():
    """Dupont et al. 2002: a force oscillating between 0.2 and 0.4 N, below the elastic
    limit sigma0 z_ba = 0.5 N, moves the mass on the elasto-plastic contact elastically and
    back (the cycle-end positions repeat), while LuGre's bristles creep every cycle."""
    p = {"sigma0": 1e5, "sigma1": 300.0, "sigma2": 0.0, "Fc": 1.0, "Fs": 1.2, "vs": 1e-2,
         "z0": 0.0}
    from components.friction.lugre import LuGre

    lugre = np.diff(_forced_mass(LuGre(**p)))[5:]
    ep = np.diff(_forced_mass(ElastoPlastic(**p, beta=0.5)))[5:]
    assert np.all(lugre > 0.5e-6)  # ~1.1 um per cycle, steadily
    assert np.max(np.abs(ep)) < 1e-15
