"""The general figures of merit (cosim.metrics) on constructed signals with known values;
the DDVC ones are in test_ddvc_metrics.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.reporting import metrics


def test_rmd_and_peak_error_of_a_sine():
    t = np.linspace(0.0, 1.0, 10001)[:-1]  # whole periods
    e = 0.3 * np.sin(2 * np.pi * 5 * t)
    assert metrics.rmd(e) == pytest.approx(0.3 / math.sqrt(2), rel=1e-9)
    assert metrics.peak_error(e) == pytest.approx(0.3, rel=1e-6)
    assert metrics.peak_error(-np.abs(e)) == pytest.approx(0.3, rel=1e-6)  # |e|, not e


def test_steady_state_error_is_the_tail_mean():
    e = np.concatenate([np.full(90, 5.0), np.linspace(1.0, 3.0, 10)])
    ss = metrics.steady_state_error(e)
    assert ss == pytest.approx({"mean": 2.0, "min": 1.0, "max": 3.0})
    assert metrics.steady_state_error(-e)["mean"] == pytest.approx(2.0)


def test_settling_time_is_the_last_exit_from_the_band():
    t = np.arange(0.0, 2.0, 0.01)
    e = np.exp(-t / 0.1)  # leaves 0.02 for good at 0.1 ln 50 = 0.391 s
    assert metrics.settling_time(t, e, 0.02) == pytest.approx(0.1 * math.log(50), abs=0.01)
    assert math.isnan(metrics.settling_time(t, np.ones_like(t), 0.02))  # never settles
    assert metrics.settling_time(t, np.zeros_like(t), 0.02) == 0.0  # always inside


def test_reversals_of_a_triangle_speed():
    v = np.array([1.0, 1.0, 0.0, -1.0, -1.0, 0.0, 0.0, 2.0])
    np.testing.assert_array_equal(metrics.reversals(v), [3, 7])  # a zero joins the next
    assert len(metrics.reversals(np.ones(5))) == 0


def test_log_slope_and_the_floor():
    t = np.linspace(0.0, 10.0, 1001)
    e = 1e-3 * 10 ** (-0.5 * t)  # slope -0.5 decades per second
    assert metrics.log_slope(t, e) == pytest.approx(-0.5, rel=1e-9)
    assert metrics.log_slope(t, np.full_like(t, 1e-6)) == pytest.approx(0.0, abs=1e-12)
    floored = np.maximum(e, 1e-6)  # reaches 1e-6 at t = 6 s
    keep = metrics.above_floor(t, floored, 1e-6)
    assert t[keep][-1] == pytest.approx(5.99, abs=0.011) and not keep[t > 6.0].any()
    assert metrics.log_slope(t[keep], floored[keep]) == pytest.approx(-0.5, rel=1e-6)
    assert math.isnan(metrics.log_slope(t[:1], e[:1]))


def test_centred_moving_average_of_a_line_is_the_line():
    t = np.arange(0.0, 1.0, 1e-3)
    y = 3.0 * t + 1.0
    avg = metrics.centred_moving_average(t, y, 0.05)
    np.testing.assert_allclose(avg[30:-30], y[30:-30], rtol=1e-12)
