"""Property-based fuzzing (hypothesis) of every friction FMU of the catalog.

Friction FMUs are the catalog entries whose adapter lives in ``components/friction``. Most
examples go through the kernels (the physics the FMUs run, fast); the FMUs are fuzzed by
``cosim check`` (``cosim.check.friction``: finite outputs, the declared force bound,
passivity over random closed paths inside the declared region, odd symmetry), each property
in a forked child.

Properties:
1. no exception and no non-finite output from finite parameters (drawn around the declared
   defaults, inside the declared ranges) and finite inputs (any sign, magnitudes 1e-6..1e2,
   steps up to the kernel's max_step);
2. dissipation over closed motion cycles x = x0 + A sin(w t), within the region where each
   model is passive:
   - presliding (rate-independent Masing hysteresis, F a function of the path of x): passive
     for every admissible Fc >= 0, S > 0: the periodic loop (second cycle, once the memory is
     periodic) has area >= 0;
   - modified Tustin with Karnopp stick band: the slip curve has F v >= 0 for c0..c4 >= 0
     (declared ranges); in the stick band |v| <= v_s the friction is F_applied + d_s v
     (clamped to Fs), so F v >= 0 holds when F_applied v >= -d_s v^2, e.g. F_applied = 0.
     Region: c_i >= 0 and, inside the band, F_applied v >= -d_s v^2. (Outside it a
     kinematically driven body can receive work from the stick force: shown below.)
   - LuGre: with storage V = sigma0 z^2 / 2, F v - V' = sigma2 v^2 + Q(z, z') with
     Q = sigma0^2 |v| z^2 / g + sigma1 z'^2 + sigma1 sigma0 |v| z z' / g, positive
     semidefinite iff sigma1 |v| <= 4 g(v). Region: sigma1 * max|v| <= 4 min(Fc, Fs) (then
     sigma1 |v| <= 4 g(v) everywhere on the cycle, since g >= min(Fc, Fs)); there
     integral F dx >= V(z_end) - V(z_start) over any motion, hence >= 0 over a periodic
     cycle. The work is integrated exactly per step (v is held over a step, so z relaxes
     exponentially, the model's own ODE).
"""

from __future__ import annotations

import math

import pytest
from conftest import fast_lane
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from components.catalog import CATALOG, kernel_of

FRICTION = sorted(s.model_name for s in CATALOG if s.adapter.startswith("friction."))
FRICTION_PARAMS = [pytest.param(m, marks=() if m == "LuGreTranslational" else pytest.mark.slow)
                   for m in FRICTION]
KERNEL = {s.model_name: kernel_of(s) for s in CATALOG if s.model_name in FRICTION}
KERNEL_CLASSES = sorted({k.__name__: k for k in KERNEL.values()}.items())
SLOW_FUZZ = {"LuGre", "PreslidingFriction", "TustinFriction", "KarnoppFriction", "Dahl",
             "ElastoPlastic", "MaxwellSlip", "GMS"}  # 3-10 s each
assert SLOW_FUZZ <= dict(KERNEL_CLASSES).keys()
FUZZ_KERNELS = fast_lane(KERNEL_CLASSES, dict(KERNEL_CLASSES).keys() - SLOW_FUZZ,
                         key=lambda c: c[0])

FUZZ = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])


def test_there_are_friction_fmus_of_each_model():
    names = {k.__name__ for k in KERNEL.values()}
    assert {"PreslidingFriction", "TustinFriction", "LuGre", "KarnoppFriction", "Dahl",
            "ElastoPlastic", "MaxwellSlip", "GMS"} <= names, names


# --- strategies ------------------------------------------------------------------------------
@st.composite
def parameters(draw, kernel):
    """Each parameter: its default times 10^U(-2, 2) (or U(-1, 1) scaled if the default is
    0), clipped into the declared range; integers and booleans from their range."""
    out = {}
    for q in kernel.parameters:
        if q.kind != "real":
            continue
        if q.default != 0.0:
            v = q.default * 10.0 ** draw(st.floats(-2.0, 2.0))
        else:
            v = draw(st.floats(-1.0, 1.0)) * 1e-3
        out[q.name] = min(max(v, q.min), q.max)
    return out


def magnitudes():
    return st.builds(lambda s, e: s * 10.0 ** e, st.sampled_from([-1.0, 1.0]),
                     st.floats(-6.0, 2.0)) | st.just(0.0)


@st.composite
def input_sequences(draw, kernel):
    n = draw(st.integers(1, 25))
    steps = []
    for _ in range(n):
        u = {i.name: draw(magnitudes()) for i in kernel.inputs}
        h = draw(st.sampled_from([0.0, 1e-6, 1e-5, 1e-3, 1e-2, 0.1, kernel.max_step]))
        steps.append((u, min(h, kernel.max_step)))
    return steps


# --- 1. no crash, no non-finite output ------------------------------------------------------
def _drive(kernel, params, steps):
    k = kernel(**params)
    t = 0.0
    outs = []
    for u, h in steps:
        k.u.update(u)
        k.compute_outputs(t)
        outs.append(dict(k.y))
        k.advance(t, h)
        t += h
        k.compute_outputs(t)
        outs.append(dict(k.y))
    return outs


@pytest.mark.parametrize("name,kernel", FUZZ_KERNELS)
def test_kernel_finite_inputs_give_finite_outputs(name, kernel):
    @FUZZ
    @given(params=parameters(kernel), steps=input_sequences(kernel))
    def prop(params, steps):
        for y in _drive(kernel, params, steps):
            assert all(math.isfinite(v) for v in y.values()), (params, steps, y)

    prop()


@pytest.mark.parametrize("model", FRICTION_PARAMS)
def test_fmu_honours_the_friction_contract(model, catalog_check):
    """The FMUs through ``cosim check`` (each property hypothesis-driven in a forked child,
    ``cosim.check.friction``): finite parameters and inputs give OK steps, finite outputs and
    no log; zero force at rest; |F| within the declared bound; passive over random closed
    paths inside the declared region; odd."""
    report = catalog_check(model)
    for name in ("friction.finite", "friction.zero-at-rest", "friction.bounded",
                 "friction.passive", "friction.odd"):
        assert report[name].status == "pass", (name, report[name].summary)
    assert report["friction.finite"].data["examples"] >= 4
    assert report["friction.passive"].data["examples"] >= 100


# --- 2. dissipation over closed cycles ------------------------------------------------------
def cycle(kernel, params, A, w, n_per_cycle, cycles, x0=0.0, F_applied=0.0):
    """Drive x = x0 + A sin(w t) (v held over each step: the exact mean velocity, so x is
    exact at every sample); return the work of F per cycle and the LuGre storage change."""
    k = kernel(**params)
    T = 2.0 * math.pi / w
    h = T / n_per_cycle
    work = [0.0] * cycles
    z_start = [0.0] * cycles
    z_end = [0.0] * cycles
    x_prev = x0
    for c in range(cycles):
        z_start[c] = k.state.get("z", 0.0)
        for j in range(n_per_cycle):
            kk = c * n_per_cycle + j
            x_next = x0 + A * math.sin(w * (kk + 1) * h)
            v = (x_next - x_prev) / h
            t = kk * h
            k.u.update({"x": x_prev, "v": v, "F_applied": F_applied})
            k.compute_outputs(t)
            F0 = k.y["F"]
            z0 = k.state.get("z")
            k.advance(t, h)
            k.u["x"] = x_next
            k.compute_outputs(t + h)
            F1 = k.y["F"]
            work[c] += step_work(k, params, v, h, F0, F1, z0, x_next - x_prev)
            x_prev = x_next
        z_end[c] = k.state.get("z", 0.0)
    return work, z_start, z_end


def step_work(k, params, v, h, F0, F1, z0, dx):
    """Work of F over one step with v held."""
    if type(k).__name__ == "LuGre":
        # exact: z' = v - a z with a = sigma0 |v| / g(v), so z relaxes exponentially and
        # F = sigma0 z + sigma1 z' + sigma2 v integrates in closed form
        z1 = k.state["z"]
        p = k.p
        if v == 0.0:
            return 0.0
        g = k.g(v)
        a = p["sigma0"] * abs(v) / g
        z_ss = v / a
        int_z = z_ss * h + (z0 - z1) / a if a * h > 1e-6 else 0.5 * (z0 + z1) * h
        int_F = p["sigma0"] * int_z + p["sigma1"] * (z1 - z0) + p["sigma2"] * v * h
        return v * int_F
    if type(k).__name__ == "TustinFriction":
        return F0 * v * h  # memoryless in v (held) and F_applied (held)
    return 0.5 * (F0 + F1) * dx  # rate-independent: F along the (linear) path of x


@FUZZ
@given(Fc=st.floats(1e-3, 1e3), S=st.floats(1e0, 1e6), a_S=st.floats(-2.0, 2.0),
       x0=st.floats(-1.0, 1.0))
def test_presliding_periodic_loop_dissipates(Fc, S, a_S, x0):
    """Amplitude A = 10^a_S / S: from deep presliding to gross sliding."""
    kernel = dict(KERNEL_CLASSES)["PreslidingFriction"]
    A = 10.0 ** a_S / S
    work, _, _ = cycle(kernel, {"Fc": Fc, "S": S, "x0": x0}, A, 2.0 * math.pi, 400, 2, x0)
    # second cycle is periodic (the memory after the first reversal repeats)
    assert work[1] >= -1e-9 * Fc * 4.0 * A, work


@FUZZ
@given(params=parameters(dict(KERNEL_CLASSES)["TustinFriction"]), A=st.floats(1e-6, 1e1),
       w=st.floats(0.1, 1e2))
def test_tustin_cycles_dissipate_with_no_applied_force(params, A, w):
    kernel = dict(KERNEL_CLASSES)["TustinFriction"]
    work, _, _ = cycle(kernel, params, A, w, 200, 1)
    assert work[0] >= 0.0


@FUZZ
@given(params=parameters(dict(KERNEL_CLASSES)["TustinFriction"]), v=magnitudes(),
       Fa=magnitudes())
def test_tustin_power_nonnegative_in_the_stated_region(params, v, Fa):
    k = dict(KERNEL_CLASSES)["TustinFriction"](**params)
    F = k.force(v, Fa)
    if abs(v) > params["v_s"] or Fa * v >= -params["d_s"] * v * v:
        assert F * v >= 0.0, (F, v, Fa)


def test_tustin_outside_the_region_the_stick_force_can_do_work():
    """The region is tight: in the band with F_applied v < -d_s v^2, F v < 0."""
    k = dict(KERNEL_CLASSES)["TustinFriction"](v_s=1e-3, d_s=10.0)
    v, Fa = 5e-4, -0.05
    assert Fa * v < -10.0 * v * v
    assert k.force(v, Fa) * v < 0.0


@FUZZ
@given(params=parameters(dict(KERNEL_CLASSES)["LuGre"]), A=st.floats(1e-7, 1e-1),
       w=st.floats(1.0, 1e3), cycles=st.integers(1, 3))
def test_lugre_dissipation_inequality_in_the_passive_region(params, A, w, cycles):
    """sigma1 * max|v| <= 4 min(Fc, Fs) (A w >= max|v| on the sampled cycle): the work over
    each cycle is at least the change of sigma0 z^2 / 2; sigma1 is set inside the region."""
    kernel = dict(KERNEL_CLASSES)["LuGre"]
    vmax = A * w
    limit = 4.0 * min(params["Fc"], params["Fs"]) / vmax
    params = dict(params, sigma1=min(params["sigma1"], limit))
    work, z0s, z1s = cycle(kernel, params, A, w, 300, cycles)
    s0 = params["sigma0"]
    for W, z0, z1 in zip(work, z0s, z1s):
        dV = 0.5 * s0 * (z1 * z1 - z0 * z0)
        scale = abs(W) + abs(dV) + 1e-300
        assert W - dV >= -1e-9 * scale, (W, dV, params)


def test_lugre_outside_the_region_can_return_energy():
    """Outside the region the power balance can fail: a bristle loaded to Fs / sigma0 at low
    speed, then moved fast (g(v) -> Fc < Fs), has z' v < 0, and with sigma1 |v| large
    F v - V' = sigma0^2 |v| z^2 / g + sigma1 v z' + sigma2 v^2 < 0 (here sigma1 v = 1e4 >> 4 g)."""
    s0, s1 = 1e5, 1e4
    k = dict(KERNEL_CLASSES)["LuGre"](sigma0=s0, sigma1=s1, sigma2=0.0, Fc=1.0, Fs=2.0,
                                      vs=1e-3, z0=0.0)
    z, v = 2.0 / s0, 1.0
    assert s1 * abs(v) > 4.0 * k.g(v)
    power = k.force(z, v) * v - s0 * z * k.z_dot(z, v)
    assert power < 0.0


def test_tustin_stribeck_term_does_not_overflow():
    """Regression (found by the cycle fuzzing): (|v| / c3) ** c4 overflowed a double for
    admissible c4 (up to 100) at ordinary speeds (|v| = 14, c3 = 0.01) and the kernel raised
    OverflowError, which the FMU turned into a refused step. The term is 0 there."""
    k = dict(KERNEL_CLASSES)["TustinFriction"](c3=1e-2, c4=100.0)
    assert k.force(14.0, 0.0) == pytest.approx(0.1 + 0.5 * 14.0, rel=1e-15)
    assert k.force(-14.0, 0.0) == pytest.approx(-(0.1 + 0.5 * 14.0), rel=1e-15)
