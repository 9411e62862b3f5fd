"""The lost-motion (backlash) coupling (docs/scenarios/ddvc_steering.md, "Lost motion").

- analytic case: a shaft driven at a constant relative speed v from one contact crosses the
  gap in gap / v seconds, then the contact spring-damper pushes, k (x - b) + d v;
- the contact only pushes (a separating damper does not pull), the element is odd;
- in the DDVC loop: with no gap the two-rotor plant follows the rigid shaft's rudder angle,
  and with the gap the rudder starts later.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import OK, in_dir, isolated, open_fmu
from cosim.master import simulate

from cosim.topologies.ddvc import DEG, GAP, LOST_MOTION, STEP, ddvc_loop

PARAMS = {"gap": 0.02, "k": 500.0, "d": 0.3}


def _drive(fmu_dir, params, xs, v, h):
    with open_fmu(fmu_dir, "LostMotionRotational", params) as inst:
        out = []
        for k, x in enumerate(xs):
            inst.set(x=x, v=v)
            out.append(inst.get("F")[0])
            assert inst.step(k * h, h) == OK, inst.errors()
        return out


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_constant_drive_crosses_the_gap_in_gap_over_speed(fmu_dir, sign):
    """From contact at x = -b (mirrored: +b), driven at v: no torque until x = +b, reached
    after gap / v; after it T = k (x - b) + d v."""
    b, v, h = PARAMS["gap"] / 2, 0.8, 1e-4
    t = np.arange(600) * h  # 60 ms: the gap takes 25 ms
    xs = sign * (-b + v * t)
    F = np.array(isolated(_drive, fmu_dir, PARAMS, list(xs), sign * v, h))
    first = t[np.argmax(F != 0.0)]
    assert abs(first - PARAMS["gap"] / v) <= h + 1e-12
    assert np.all(F[t < PARAMS["gap"] / v - 1e-12] == 0.0)
    after = sign * xs > b
    expected = sign * (PARAMS["k"] * (sign * xs[after] - b) + PARAMS["d"] * v)
    np.testing.assert_allclose(F[after], expected, rtol=1e-12)


def test_the_contact_only_pushes(fmu_dir):
    """In contact (x > b) but separating fast: k (x - b) + d v < 0 gives no pull."""
    b = PARAMS["gap"] / 2
    F = isolated(_drive, fmu_dir, PARAMS, [b + 1e-4, -(b + 1e-4)], 0.0, 1e-4)
    assert F[0] == pytest.approx(500.0 * 1e-4) and F[1] == pytest.approx(-500.0 * 1e-4)
    assert isolated(_drive, fmu_dir, PARAMS, [b + 1e-4], -1.0, 1e-4) == [0.0]
    assert isolated(_drive, fmu_dir, PARAMS, [-(b + 1e-4)], 1.0, 1e-4) == [0.0]


def _theta(fmu_dir, **kw):
    res = simulate(in_dir(ddvc_loop("none", "positive step", **kw), fmu_dir), 0.26, STEP,
                   record=["plant.theta"])
    return res.time, res["plant.theta"]


@pytest.mark.slow
def test_the_two_rotor_plant_without_gap_follows_the_rigid_shaft(fmu_dir):
    """gap = 0: the coupling is the contact spring alone, stiff against the loop, so the
    rudder follows the rigid motor-pump shaft closely; with the 1 degree gap it starts
    later (the motor must cross the play first)."""
    t, rigid = isolated(_theta, fmu_dir)
    _, nogap = isolated(_theta, fmu_dir, lost_motion=True, lost_motion_gap=0.0)
    _, gap = isolated(_theta, fmu_dir, lost_motion=True)
    assert np.max(np.abs(nogap - rigid)) < 1e-3 * 5 * DEG
    start = [t[np.argmax(np.abs(y) > 1e-3 * DEG)] for y in (rigid, gap)]
    assert start[1] > start[0] + STEP
    assert LOST_MOTION["gap"] == GAP
