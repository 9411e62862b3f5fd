"""Modified Tustin friction through the FMUs: the static curve's numbers and stiction.

- static curve T_f = (c0 + c1|v| + c2 exp(-(|v|/c3)^c4)) sign(v) with the paper's constants:
  0.2 N.m at 0+, local maximum 0.2065 N.m near 0.027 rad/s, local minimum 0.1834 N.m near
  0.128 rad/s (spec), in both the rotational and the translational FMU, odd in v;
- stiction through the master (shaft + friction FMUs, a constant torque): 0.95 x 0.2 N.m keeps
  the shaft at |v| < 1e-9 rad/s for 10 s, 1.05 x 0.2065 N.m breaks it away; a spinning shaft
  under a sub-breakaway torque comes to rest and stays there (no creep, no chatter).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import OK, isolated, open_fmu

from cosim.engine.master import simulate
from cosim.engine.system import Connection, Instance, System
from cosim.topologies.tustin import TUSTIN, J

MODELS = ["TustinFrictionRotational", "TustinFrictionTranslational"]


def _curve(fmu_dir, model, vs, F_applied):
    with open_fmu(fmu_dir, model, TUSTIN) as inst:
        out = []
        for v in vs:
            inst.set(v=v, F_applied=F_applied)
            out.append(inst.get("F")[0])
        assert inst.step(0.0, 1e-3) == OK
        return out, inst.errors()


@pytest.mark.parametrize("model", MODELS)
def test_static_curve_numbers(fmu_dir, model):
    v = np.concatenate([np.linspace(0.002, 0.06, 2901), np.linspace(0.06, 0.3, 2401)])
    F, errors = isolated(_curve, fmu_dir, model, list(v), 0.0)
    assert errors == []
    F = np.asarray(F)
    rising = v <= 0.06
    i_max = int(np.argmax(np.where(rising, F, -np.inf)))
    i_min = int(np.argmin(np.where(~rising, F, np.inf)))
    assert F[i_max] == pytest.approx(0.2065, abs=5e-5)
    assert v[i_max] == pytest.approx(0.027, abs=1e-3)
    assert F[i_min] == pytest.approx(0.1834, abs=5e-5)
    assert v[i_min] == pytest.approx(0.128, abs=1e-3)
    # the formula itself, written out here
    c = TUSTIN
    expected = c["c0"] + c["c1"] * v + c["c2"] * np.exp(-((v / c["c3"]) ** c["c4"]))
    assert np.allclose(F, expected, rtol=1e-13, atol=0.0)


@pytest.mark.parametrize("model", MODELS)
def test_breakaway_level_at_zero_plus_and_odd_symmetry(fmu_dir, model):
    # at rest under a torque above breakaway, the friction is the static level 0.2 N.m
    F, _ = isolated(_curve, fmu_dir, model, [0.0, 1e-12, -1e-12], 5.0)
    assert F == pytest.approx([0.2, 0.2, 0.2], abs=1e-12)
    F, _ = isolated(_curve, fmu_dir, model, [0.0], -5.0)
    assert F == pytest.approx([-0.2], abs=1e-12)
    vs = [0.01, 0.05, 0.2, 1.0]
    pos, _ = isolated(_curve, fmu_dir, model, vs, 0.0)
    neg, _ = isolated(_curve, fmu_dir, model, [-x for x in vs], 0.0)
    assert neg == [-x for x in pos]
    # below breakaway, at rest, the friction balances the applied torque exactly
    F, _ = isolated(_curve, fmu_dir, model, [0.0], 0.15)
    assert F == [0.15]


def stiction_system(fmu_dir, torque: float, v0: float = 0.0) -> System:
    """Shaft + Tustin friction under a constant torque (a P controller on a constant
    'reference' with Kp = 1 N.m.s/rad and no measurement is the torque source)."""
    return System(
        (Instance("torque_ref", "SignalGeneratorAngularVelocity",
                  {"amplitude": 0.0, "offset": torque}),
         Instance("torque", "PIDAngularVelocity", {"Kp": 1.0, "Ki": 0.0, "Kd": 0.0}),
         Instance("shaft", "RotatingShaft", {"m": J, "v0": v0}),
         Instance("friction", "TustinFrictionRotational",
                  {**TUSTIN, "v_s": 1e-3, "d_s": J / 1e-3})),
        tuple(Connection(a, b) for a, b in [
            ("torque_ref.r", "torque.r"), ("torque.u", "shaft.u"),
            ("torque.u", "friction.F_applied"), ("shaft.v", "friction.v"),
            ("shaft.x", "friction.x"), ("friction.F", "shaft.F")]),
        fmu_dir=fmu_dir)


def _run(fmu_dir, torque, v0=0.0, horizon=10.0):
    res = simulate(stiction_system(fmu_dir, torque, v0), horizon, 1e-3,
                   record=["torque.u", "shaft.v", "friction.F"])
    return res.time, res["torque.u"], res["shaft.v"], res["friction.F"]


def test_below_breakaway_the_shaft_stays_at_rest_for_10_s(fmu_dir):
    t, u, v, F = isolated(_run, fmu_dir, 0.95 * 0.2)
    assert t[-1] == pytest.approx(10.0)
    assert np.allclose(u, 0.95 * 0.2)
    assert np.max(np.abs(v)) < 1e-9
    assert np.allclose(F, u)  # the friction holds the applied torque


def test_above_the_curve_maximum_the_shaft_moves(fmu_dir):
    torque = 1.05 * 0.2065
    t, u, v, F = isolated(_run, fmu_dir, torque, horizon=2.0)
    assert v[-1] > 0.02
    assert np.all(np.diff(v) >= 0.0)  # accelerates throughout, never sticks again
    # it heads for the viscous equilibrium T_f(v) = u on the rising branch beyond 0.128 rad/s
    c = TUSTIN
    v_eq = (torque - c["c0"]) / c["c1"]  # exp term ~ 0 there
    assert v_eq > 0.2
    assert v[-1] < v_eq


def test_spinning_shaft_stops_and_stays_without_chatter(fmu_dir):
    t, u, v, F = isolated(_run, fmu_dir, 0.95 * 0.2, v0=-0.3, horizon=5.0)
    stopped = np.nonzero(np.abs(v) < 1e-9)[0]
    assert len(stopped) > 0
    first = int(stopped[0])
    assert np.all(np.abs(v[first:]) < 1e-9)  # stays at rest: no creep
    assert np.all(v[:first] <= 0.0)  # never crosses zero back and forth: no chatter
    # deceleration phase: (u - T_f(v)) / J with v < 0 pushes v up towards 0
    assert t[first] < 2.0 and not math.isnan(t[first])


def test_between_breakaway_and_curve_maximum_the_shaft_creeps(fmu_dir):
    """0.2 < u < 0.2065 N.m: breakaway, then a steady slow creep on the rising branch at
    T_f(v) = u (spec), not stick-slip."""
    from scipy.optimize import brentq

    torque = 0.203
    t, u, v, F = isolated(_run, fmu_dir, torque, horizon=5.0)
    c = TUSTIN

    def slip(x):
        return c["c0"] + c["c1"] * x + c["c2"] * math.exp(-((x / c["c3"]) ** c["c4"]))

    v_creep = brentq(lambda x: slip(x) - torque, 1e-6, 0.0269)
    late = t > 2.5
    assert np.all(v[t > 0.1] > 1e-3)  # never sticks again
    assert np.allclose(v[late], v_creep, rtol=1e-3)
