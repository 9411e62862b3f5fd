"""Physics through the FMUs, against analytic results.

- presliding friction: the virgin curve F = Fc phi(S (x - x0)), phi(w) = w (1 - ln w), at
  many points, rate independence, and the memory rules (Masing branches, wiping out) on a
  minor loop and a nested minor loop;
- reduced first-order model (Ruderman eqs. 11-12): the exact solution
  B/e - Kp ln e = Ki t + B over 200 s for B in {0.01, 1, 100};
- unit mass under a constant force: x = x0 + v0 t + a t^2 / 2.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import OK, in_dir, isolated, open_fmu
from scipy.optimize import brentq

from components.friction.presliding import phi
from cosim.engine.master import simulate
from cosim.topologies.presliding import KI, KP, X_REF, X_START, reduced_loop

FRICTION = "PreslidingFrictionTranslational"
FC, S, X0 = 1.5, 2e3, 0.1  # non-unit level, S and offset, so each parameter is exercised


def shape(w: float) -> float:
    """phi written out here independently of the kernel: w (1 - ln w), saturated at 1."""
    if w <= 0.0:
        return 0.0
    return 1.0 if w >= 1.0 else w * (1.0 - math.log(w))


def _friction_path(fmu_dir, xs, vs=None, h=1e-3):
    """Drive the friction FMU along the samples ``xs``: F read before and after each step."""
    with open_fmu(fmu_dir, FRICTION, {"Fc": FC, "S": S, "x0": X0}) as inst:
        before, after = [], []
        for k, x in enumerate(xs):
            v = 0.0 if vs is None else vs[k]
            inst.set(x=x, v=v, F_applied=0.0)
            before.append(inst.get("F")[0])
            assert inst.step(k * h, h) == OK, inst.errors()
            after.append(inst.get("F")[0])
        return before, after


# --- virgin curve ----------------------------------------------------------------------
@pytest.mark.parametrize("direction", [1.0, -1.0], ids=["positive", "negative"])
def test_virgin_curve_follows_fc_phi(fmu_dir, direction):
    # tiny w first (the infinite initial stiffness), then presliding, then gross sliding
    w = np.concatenate([[1e-9, 1e-7, 1e-5, 1e-3], np.linspace(0.01, 1.5, 150)])
    xs = [X0 + direction * wi / S for wi in w]
    before, after = isolated(_friction_path, fmu_dir, xs)
    for x, fb, fa in zip(xs, before, after):
        wx = S * abs(x - X0)  # the w the FMU sees for this x
        expected = direction * FC * shape(wx)
        assert fb == pytest.approx(expected, rel=1e-12, abs=1e-15), f"x = {x!r}"
        assert fb == pytest.approx(direction * FC * phi(wx), rel=1e-12, abs=1e-15)
        assert fa == fb  # committing the step does not change the force at this x
    # saturation at the Coulomb level beyond w = 1
    assert all(f == direction * FC for f, wi in zip(before, w) if wi >= 1.0)
    # slope dF/dx / (Fc S) = -ln w: far above the secant 1 near the onset
    slope = (abs(before[1]) - abs(before[0])) / (abs(xs[1] - xs[0]) * FC * S)
    assert slope > 10.0


def test_friction_is_rate_independent(fmu_dir):
    """The velocity input (here wildly varying, even of the wrong sign) changes nothing."""
    w = np.linspace(0.0, 0.9, 60)
    xs = [X0 + wi / S for wi in w]
    rng = np.random.default_rng(1)
    vs = list(rng.normal(0.0, 100.0, len(xs)))
    with_v, _ = isolated(_friction_path, fmu_dir, xs, vs)
    without_v, _ = isolated(_friction_path, fmu_dir, xs, None, 0.37)
    assert with_v == without_v
    assert with_v == pytest.approx([FC * shape(S * abs(x - X0)) for x in xs], rel=1e-12,
                                   abs=1e-15)


# --- memory rules ------------------------------------------------------------------------
def _segment(w_from: float, w_to: float, n: int = 40) -> list[float]:
    """Positions from w_from to w_to (w = S (x - x0)), both ends included."""
    return [X0 + w / S for w in np.linspace(w_from, w_to, n + 1)]


def test_minor_loop_returns_to_fa_and_continues_on_virgin_curve(fmu_dir):
    wa, wb, wc = 0.6, -0.3, 0.95  # a on the virgin curve, b below, c beyond a (still < 1)
    up = _segment(0.0, wa)
    down = _segment(wa, wb)[1:]
    back = _segment(wb, wa)[1:]
    beyond = _segment(wa, wc, 20)[1:]
    xs = up + down + back + beyond
    F, _ = isolated(_friction_path, fmu_dir, xs)
    xa, xb = up[-1], down[-1]
    Fa = FC * shape(S * (xa - X0))
    i_a, i_b, i_back = len(up) - 1, len(up) + len(down) - 1, len(up) + len(down) + len(back) - 1
    assert F[i_a] == pytest.approx(Fa, rel=1e-12)
    # descending Masing branch from the reversal at a
    for x, f in zip(down, F[i_a + 1:i_b + 1]):
        assert f == pytest.approx(Fa - 2 * FC * shape(S * (xa - x) / 2), rel=1e-11, abs=1e-13)
    Fb = F[i_b]
    # ascending branch from b, back up to a
    for x, f in zip(back, F[i_b + 1:i_back + 1]):
        assert f == pytest.approx(Fb + 2 * FC * shape(S * (x - xb) / 2), rel=1e-11, abs=1e-13)
    # the loop closes where it started ...
    assert F[i_back] == pytest.approx(Fa, rel=1e-12, abs=1e-13)
    # ... and beyond a the force continues on the virgin curve, not on the b-branch
    for x, f in zip(beyond, F[i_back + 1:]):
        virgin = FC * shape(S * (x - X0))
        branch = Fb + 2 * FC * shape(S * (x - xb) / 2)
        assert f == pytest.approx(virgin, rel=1e-11, abs=1e-13)
        assert abs(branch - virgin) > 1e-3 * FC  # the two continuations are distinguishable


def test_nested_minor_loop_closes_on_the_outer_branch(fmu_dir):
    # virgin up to a, down to b (outer branch), up to c (inner loop), down through b to d
    wa, wb, wc, wd = 0.8, -0.2, 0.3, -0.5
    up, down = _segment(0.0, wa), _segment(wa, wb)[1:]
    inner_up, inner_down = _segment(wb, wc)[1:], _segment(wc, wb)[1:]
    further = _segment(wb, wd, 20)[1:]
    xs = up + down + inner_up + inner_down + further
    F, _ = isolated(_friction_path, fmu_dir, xs)
    xa, xb, xc = up[-1], down[-1], inner_up[-1]
    Fa = FC * shape(S * (xa - X0))
    Fb = Fa - 2 * FC * shape(S * (xa - xb) / 2)
    Fc_ = Fb + 2 * FC * shape(S * (xc - xb) / 2)
    n0 = len(up) + len(down)
    assert F[n0 - 1] == pytest.approx(Fb, rel=1e-11)
    assert F[n0 + len(inner_up) - 1] == pytest.approx(Fc_, rel=1e-11)
    # inner descending branch from c back to b
    k = n0 + len(inner_up)
    for x, f in zip(inner_down, F[k:k + len(inner_down)]):
        assert f == pytest.approx(Fc_ - 2 * FC * shape(S * (xc - x) / 2), rel=1e-11, abs=1e-13)
    assert F[k + len(inner_down) - 1] == pytest.approx(Fb, rel=1e-11, abs=1e-13)
    # below b: the outer branch from a again (the inner loop is wiped out)
    for x, f in zip(further, F[k + len(inner_down):]):
        outer = Fa - 2 * FC * shape(S * (xa - x) / 2)
        inner = Fc_ - 2 * FC * shape(S * (xc - x) / 2)
        assert f == pytest.approx(outer, rel=1e-11, abs=1e-13)
        assert abs(inner - outer) > 1e-3 * FC


def test_branch_from_virgin_curve_rejoins_it_at_the_mirror_point(fmu_dir):
    wa = 0.7
    up = _segment(0.0, wa)
    down = _segment(wa, -0.95, 80)[1:]  # through the mirror point -wa, on to -0.95
    F, _ = isolated(_friction_path, fmu_dir, up + down)
    xa = up[-1]
    Fa = FC * shape(wa)
    for x, f in zip(down, F[len(up):]):
        w = S * (x - X0)
        if w > -wa:  # Masing branch from a
            expected = Fa - 2 * FC * shape(S * (xa - x) / 2)
        else:  # past the mirror point 2 x0 - xa: the (negative) virgin curve
            expected = -FC * shape(-w)
        assert f == pytest.approx(expected, rel=1e-11, abs=1e-13), f"w = {w:.3f}"
    assert F[-1] == pytest.approx(-FC * shape(0.95), rel=1e-12)


def test_reversal_from_gross_sliding_starts_a_full_masing_branch(fmu_dir):
    up = _segment(0.0, 1.4)  # into gross sliding: F = Fc, memory cleared
    down = _segment(1.4, -1.0, 120)[1:]  # S |x - x_r| / 2 goes from 0 to 1.2
    F, _ = isolated(_friction_path, fmu_dir, up + down)
    assert F[len(up) - 1] == FC
    xr = up[-1]
    for x, f in zip(down, F[len(up):]):
        assert f == pytest.approx(FC - 2 * FC * shape(S * (xr - x) / 2), rel=1e-11, abs=1e-13)
    assert F[-1] == -FC  # the opposite Coulomb level after 2/S of travel


# --- reduced model -----------------------------------------------------------------------
def exact_error(t: float, B: float) -> float:
    """e(t) from B/e - Kp ln e = Ki t + B (e(0) = 1), solved for ln e."""
    if t == 0.0:
        return 1.0

    def g(L: float) -> float:  # decreasing in L
        return B * math.exp(-L) - KP * L - KI * t - B

    return math.exp(brentq(g, -200.0, 1.0, xtol=1e-14, rtol=4 * np.finfo(float).eps))


def _reduced_run(fmu_dir, B):
    res = simulate(in_dir(reduced_loop(B), fmu_dir), 200.0, 1.0)
    return res.time, res["reduced.e"], res["reduced.x"], res["reference.r"]


@pytest.mark.parametrize("B", [pytest.param(0.01, marks=pytest.mark.slow), 1.0,
                               pytest.param(100.0, marks=pytest.mark.slow)])
def test_reduced_model_follows_exact_solution(fmu_dir, B):
    # shifted coordinates: x(0) = -1, x_ref = 0, so e = x_ref - x = -x starts at 1
    assert (X_START, X_REF) == (-1.0, 0.0)
    t, e, x, r = isolated(_reduced_run, fmu_dir, B)
    assert t[-1] == 200.0 and np.all(r == X_REF)
    assert np.array_equal(e, X_REF - x)
    window = t >= 1.0
    exact = np.array([exact_error(ti, B) for ti in t[window]])
    rel = np.abs(e[window] - exact) / exact
    # measured: max relative error ~ 5e-10 (RK4 at 1 ms); 1% is the model-level claim
    assert rel.max() < 0.01, f"max relative error {rel.max():.3g} at t = {t[window][rel.argmax()]}"
    # e decays monotonically and never reaches zero; for large t, e ~ B / (Ki t)
    assert np.all(np.diff(e) < 0) and np.all(e > 0)
    assert e[-1] == pytest.approx(B / (KI * 200.0), rel=0.25)


def test_exact_solution_helper():
    """The implicit solution itself: e(0) = 1 and it satisfies the ODE e' = -Ki e^2/(Kp e + B)."""
    B = 1.0
    assert exact_error(0.0, B) == 1.0
    for t in (0.5, 3.0, 50.0):
        d = 1e-4 * t
        de = (exact_error(t + d, B) - exact_error(t - d, B)) / (2 * d)
        e = exact_error(t, B)
        assert de == pytest.approx(-KI * e * e / (KP * e + B), rel=1e-5)


# --- unit mass -------------------------------------------------------------------------------
def _mass_under_constant_force(fmu_dir, params, u, F, steps):
    with open_fmu(fmu_dir, "UnitMass", params) as inst:
        inst.set(u=u, F=F)
        t, rows = 0.0, [(0.0, *inst.get("x", "v", "a"))]
        for h in steps:
            assert inst.step(t, h) == OK, inst.errors()
            t += h
            rows.append((t, *inst.get("x", "v", "a")))
        return rows


def test_unit_mass_constant_force_dyadic_is_exact(fmu_dir):
    """With dyadic data every term is exactly representable: the kernel must be exact."""
    params = {"m": 2.0, "x0": -0.75, "v0": 1.25}
    u, F = 3.5, 1.5  # a = (u - F) / m = 1
    steps = [0.25, 0.5, 0.125, 1.0, 0.0625] * 6
    rows = isolated(_mass_under_constant_force, fmu_dir, params, u, F, steps)
    a = (u - F) / params["m"]
    for t, x, v, acc in rows:
        assert x == params["x0"] + params["v0"] * t + a * t * t / 2
        assert v == params["v0"] + a * t
        assert acc == a


def test_unit_mass_constant_force_follows_parabola(fmu_dir):
    params = {"m": 0.7, "x0": 0.3, "v0": -2.1}
    u, F = 1.9, -0.45
    steps = [0.01] * 300 + [0.37] * 10 + [1.0] * 5  # fine, odd and maximal steps
    rows = isolated(_mass_under_constant_force, fmu_dir, params, u, F, steps)
    a = (u - F) / params["m"]
    for t, x, v, acc in rows:
        assert x == pytest.approx(params["x0"] + params["v0"] * t + a * t * t / 2,
                                  rel=1e-13, abs=1e-13)
        assert v == pytest.approx(params["v0"] + a * t, rel=1e-13, abs=1e-13)
        assert acc == pytest.approx(a, rel=1e-15)
