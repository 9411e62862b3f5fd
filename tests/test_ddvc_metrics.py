"""The liang2018 figures of merit (cosim.metrics) on constructed signals with known answers,
each with the signal that must fail it."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.reporting import metrics

DT = 1e-4
V_STUCK = 1e-2


def grid(T: float) -> np.ndarray:
    return np.arange(0.0, T, DT)


def test_dead_zone_is_the_time_stuck_after_the_command():
    t = grid(1.0)
    v = np.where(t < 0.35, 0.0, 2.0)  # stuck until 0.35 s, then moving
    assert metrics.dead_zone(t, v, 0.2, V_STUCK) == pytest.approx(0.15, abs=DT)
    assert metrics.dead_zone(t, -v, 0.2, V_STUCK) == pytest.approx(0.15, abs=DT)
    creep = np.where(t < 0.35, 0.5 * V_STUCK, 2.0)  # creeping below v_stuck is still stuck
    assert metrics.dead_zone(t, creep, 0.2, V_STUCK) == pytest.approx(0.15, abs=DT)
    assert metrics.dead_zone(t, np.full_like(t, 2.0), 0.2, V_STUCK) == 0.0  # no dead zone
    assert np.isnan(metrics.dead_zone(t, np.zeros_like(t), 0.2, V_STUCK))  # never moves


def test_starting_dead_zone_by_position():
    t = grid(1.0)
    y = np.where(t < 0.35, 0.0, (t - 0.35) * 2.0)  # starts moving at 0.35 s
    dz = metrics.starting_dead_zone(t, y, 0.2, 1.0)
    assert dz == pytest.approx(0.15 + 0.01 / 2.0, abs=2 * DT)  # 1% of 1 at 2 /s
    assert np.isnan(metrics.starting_dead_zone(t, np.zeros_like(t), 0.2, 1.0))
    assert metrics.starting_dead_zone(t, -y, 0.2, -1.0) == pytest.approx(dz)


def staircase(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Slip 0.1 s, stick 0.1 s, slip 0.1 s, stick 0.1 s, slip 0.1 s from t = 0.1; then rest."""
    v = np.zeros_like(t)
    for a in (0.1, 0.3, 0.5):
        v[(t >= a) & (t < a + 0.1)] = 1.0
    return np.cumsum(v) * DT, v


def test_stick_slip_is_found_without_a_band():
    t = grid(1.0)
    _, v = staircase(t)
    iv = metrics.stick_slip_intervals(t, v, 0.1, V_STUCK)
    # from the first stuck phase (0.2) to the end of the last slip after a stuck one (0.6)
    assert len(iv) == 1
    assert iv[0][0] == pytest.approx(0.2, abs=2 * DT)
    assert iv[0][1] == pytest.approx(0.6, abs=2 * DT)
    assert metrics.stick_slip_duration(t, v, 0.1, V_STUCK) == pytest.approx(0.4, abs=3 * DT)
    # the same stick-slip inside a band: the banded search (sweep metric) cannot see it
    assert metrics.stick_slip_duration(t, v, 0.1, V_STUCK, np.zeros_like(t), 0.01) == 0.0


def test_smooth_motion_and_rest_are_no_stick_slip():
    t = grid(1.0)
    smooth = np.where(t < 0.5, 1.0, 0.0)  # one slip then rest: the final stuck phase is rest
    assert metrics.stick_slip_intervals(t, smooth, 0.0, V_STUCK) == []
    assert metrics.stick_slip_duration(t, np.ones_like(t), 0.0, V_STUCK) == 0.0


def test_stick_slip_two_out_of_band_runs_add():
    t = grid(2.0)
    _, v1 = staircase(t)
    v = v1 + np.roll(v1, 10000)  # the same pattern again from t = 1.1 s
    e = np.where((t > 0.9) & (t < 1.2), 0.0, 1.0)  # in band between the two
    # 0.2-0.6 s and 1.2-1.6 s (the second run starts at 1.2 s, just as the slip stops)
    assert metrics.stick_slip_duration(t, v, 0.1, V_STUCK, e, 0.5) == pytest.approx(
        0.8, abs=5 * DT)
    assert len(metrics.stick_slip_intervals(t, v, 0.1, V_STUCK, e, 0.5)) == 2


def test_chattering_amplitude_is_the_oscillation_not_the_travel():
    t = grid(1.0)
    A, f = 0.003, 100.0  # 5 periods in the 50 ms window: its moving average is 0
    y = 2.0 * t + A * np.sin(2 * np.pi * f * t)
    amp = metrics.chattering_amplitude(t, y, [(0.2, 0.8)])
    assert amp == pytest.approx(2 * A, rel=5e-3)  # 501-sample window: 5.01 periods
    assert metrics.chattering_amplitude(t, 2.0 * t, [(0.2, 0.8)]) == pytest.approx(0.0,
                                                                                   abs=1e-12)
    assert np.isnan(metrics.chattering_amplitude(t, y, []))  # no interval: not measured


def test_flat_top_durations():
    t = grid(4.0)
    r_dot = np.where(t < 1.0, 1.0, np.where(t < 3.0, -1.0, 1.0))  # reversals at 1 s, 3 s
    v = r_dot.copy()
    v[(t >= 1.05) & (t < 1.35)] = 0.0  # stuck 0.3 s, 50 ms after the first reversal
    v[(t >= 2.9) & (t < 3.2)] = 0.0  # stuck from before the second: 0.2 s after it
    rev = t[metrics.reversals(r_dot)]
    np.testing.assert_allclose(rev, [1.0, 3.0], atol=DT)
    ft = metrics.flat_top_durations(t, v, rev, V_STUCK)
    np.testing.assert_allclose(ft, [0.3, 0.2], atol=2 * DT)
    assert metrics.flat_top_durations(t, r_dot, rev, V_STUCK) == [0.0, 0.0]


def test_one_absolute_stuck_threshold():
    v = np.array([0.0, 1e-4, 2e-3, 1.0, -0.5])
    np.testing.assert_array_equal(metrics.stuck(v, 1e-3), [True, True, False, False, False])
    # the same speed is stuck or not by the threshold only, never by the run's peak
    np.testing.assert_array_equal(metrics.stuck(10 * v, 1e-3), [True, False, False, False,
                                                                 False])
    assert metrics.peak_fraction(v, 1e-3) == pytest.approx(1e-3)
