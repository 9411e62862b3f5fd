"""The sampled PID (foundation PID with its own sample time) against the PID run at Ts.

Sampled at Ts with a communication step Ts/10, its outputs at the sample instants equal the
foundation PID's stepped at Ts with the same inputs, and they are held in between.
"""

from __future__ import annotations

import math

import pytest

from components.controllers.pid import PID
from components.controllers.sampled_pid import SampledPID

PAR = {"Kp": 50.0, "Ki": 400.0, "Kd": 2.0, "b": 0.0, "c": 0.0, "Tf": 2e-3, "u_min": -30.0,
       "u_max": 30.0}


def inputs(t: float) -> dict[str, float]:
    return {"r": 1.0 if t >= 0.01 else 0.0, "y": 0.3 * math.sin(20 * t), "r_dot": 0.0,
            "y_dot": 6.0 * math.cos(20 * t)}


@pytest.mark.parametrize("n_sub", [1, 10, 7])
def test_sampled_equals_pid_at_sample_time(n_sub):
    Ts = 1e-3
    h = Ts / n_sub
    s, ref = SampledPID(**PAR, Ts=Ts), PID(**PAR)
    held = []
    for j in range(200):
        ref.u.update(inputs(j * Ts))
        ref.compute_outputs(j * Ts)
        expected = ref.y["u"]
        ref.advance(j * Ts, Ts)
        for k in range(n_sub):
            t = j * Ts + k * h
            s.u.update(inputs(t))
            s.compute_outputs(t)
            held.append(s.y["u"])
            s.advance(t, h)
        assert held[-n_sub:] == [pytest.approx(expected, rel=1e-12, abs=1e-12)] * n_sub


def test_long_step_covers_several_samples():
    Ts = 1e-3
    a, b = SampledPID(**PAR, Ts=Ts), SampledPID(**PAR, Ts=Ts)
    a.u.update(inputs(0.02))
    b.u.update(inputs(0.02))
    a.compute_outputs(0.0)
    b.compute_outputs(0.0)
    a.advance(0.0, 5 * Ts)
    for k in range(5):
        b.compute_outputs(k * Ts)
        b.advance(k * Ts, Ts)
    a.compute_outputs(5 * Ts)
    b.compute_outputs(5 * Ts)
    assert a.y["u"] == pytest.approx(b.y["u"], rel=1e-12)
