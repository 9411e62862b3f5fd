"""Signal generator and velocity sensor through the FMUs.

- signal generator: sine, triangle and square against their analytic forms, r' and r''
  against central finite differences of r and r' (away from corners and jumps), amplitude,
  offset and phase honoured, both unit variants;
- velocity sensor: v + seeded white noise whose samples are a pure function of (seed, k):
  two instances with one seed agree bitwise, another seed differs, the kernel's
  ``normal_sample`` reproduces the FMU's noise, sample mean and std match N(0, sigma^2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import OK, isolated, open_fmu

from components.sensors.velocity_sensor import normal_sample

H = 1e-3


def _generate(fmu_dir, model, waveform, params, n):
    with open_fmu(fmu_dir, model, initialize=False) as inst:
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.fmu.setInteger([inst.vr["waveform"]], [waveform])
        inst.set(**params)
        inst.fmu.exitInitializationMode()
        rows = [inst.get("r", "r_dot", "r_ddot")]
        for k in range(n):
            assert inst.step(k * H, H) == OK
            rows.append(inst.get("r", "r_dot", "r_ddot"))
        return np.array(rows), inst.errors()


PARAMS = {"amplitude": 1.5, "frequency": 0.7, "offset": 0.25, "phase": 0.4}


@pytest.mark.parametrize("model", ["SignalGeneratorAngularVelocity", "SignalGeneratorAngle"])
def test_sine_and_its_derivatives(fmu_dir, model):
    rows, errors = isolated(_generate, fmu_dir, model, 0, PARAMS, 3000)
    assert errors == []
    t = np.arange(len(rows)) * H
    A, f, off, ph = (PARAMS[k] for k in ("amplitude", "frequency", "offset", "phase"))
    w = 2 * math.pi * f
    assert np.allclose(rows[:, 0], off + A * np.sin(w * t + ph), atol=1e-12)
    fd1 = (rows[2:, 0] - rows[:-2, 0]) / (2 * H)
    fd2 = (rows[2:, 1] - rows[:-2, 1]) / (2 * H)
    # central differences are second order: error A w^3 H^2 / 6 and A w^4 H^2 / 6
    assert np.max(np.abs(fd1 - rows[1:-1, 1])) < A * w ** 3 * H ** 2
    assert np.max(np.abs(fd2 - rows[1:-1, 2])) < A * w ** 4 * H ** 2


def test_triangle_slope_and_corners(fmu_dir):
    rows, _ = isolated(_generate, fmu_dir, "SignalGeneratorAngularVelocity", 1, PARAMS, 3000)
    t = np.arange(len(rows)) * H
    A, f, off, ph = (PARAMS[k] for k in ("amplitude", "frequency", "offset", "phase"))
    r = rows[:, 0]
    assert np.max(r) == pytest.approx(off + A, abs=4 * A * f * H)
    assert np.min(r) == pytest.approx(off - A, abs=4 * A * f * H)
    assert set(np.round(np.abs(rows[:, 1]), 12)) == {round(4 * A * f, 12)}
    assert np.all(rows[:, 2] == 0.0)
    # away from the corners (theta = pi/2 + k pi) the slope is the finite difference
    theta = 2 * math.pi * f * t + ph
    dist = np.abs(((theta - math.pi / 2) + math.pi / 2) % math.pi - math.pi / 2)
    smooth = dist[1:-1] > 2 * 2 * math.pi * f * H
    fd1 = (r[2:] - r[:-2]) / (2 * H)
    assert np.allclose(fd1[smooth], rows[1:-1, 1][smooth], rtol=1e-6)
    # the triangle has the sine's phase: same sign as the sine everywhere
    s = np.sin(theta)
    assert np.all(np.sign(r - off)[np.abs(s) > 1e-6] == np.sign(s)[np.abs(s) > 1e-6])


def test_square_levels_and_jump_times(fmu_dir):
    params = {"amplitude": 1.0, "frequency": 0.1, "offset": 0.0, "phase": 0.0}
    rows, _ = isolated(_generate, fmu_dir, "SignalGeneratorAngularVelocity", 2, params, 20000)
    t = np.arange(len(rows)) * H
    r = rows[:, 0]
    expected = np.where((np.round(t / H).astype(int) // 5000) % 2 == 0, 1.0, -1.0)
    assert np.array_equal(r, expected)  # jumps exactly at t = 5, 10, 15 s
    assert np.all(rows[:, 1] == 0.0) and np.all(rows[:, 2] == 0.0)


def _sense(fmu_dir, seed, sigma, n):
    with open_fmu(fmu_dir, "VelocitySensorRotational", {"sigma": sigma},
                  initialize=False) as inst:
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.fmu.setInteger([inst.vr["seed"]], [seed])
        inst.set(sigma=sigma)
        inst.fmu.exitInitializationMode()
        out = []
        for k in range(n):
            v = 0.3 * math.sin(0.01 * k)
            inst.set(v=v)
            vm, noise = inst.get("v_m", "n")
            out.append((v, vm, noise))
            assert inst.step(k * H, H) == OK
        return np.array(out)


def test_sensor_noise_is_a_function_of_seed_and_index(fmu_dir):
    n, sigma = 4000, 2e-3
    a = isolated(_sense, fmu_dir, 5, sigma, n)
    b = isolated(_sense, fmu_dir, 5, sigma, n)
    c = isolated(_sense, fmu_dir, 6, sigma, n)
    assert np.array_equal(a, b)
    assert not np.array_equal(a[:, 2], c[:, 2])
    assert np.array_equal(a[:, 1], a[:, 0] + a[:, 2])
    assert np.array_equal(a[:, 2], [sigma * normal_sample(5, k) for k in range(n)])
    # N(0, sigma^2): mean within 4 standard errors, std within 5% (its std error is 1.1%)
    assert abs(np.mean(a[:, 2])) < 4 * sigma / math.sqrt(n)
    assert np.std(a[:, 2]) == pytest.approx(sigma, rel=0.05)
    # white: lag-1 autocorrelation within 4 / sqrt(n)
    x = a[:, 2]
    assert abs(np.corrcoef(x[1:], x[:-1])[0, 1]) < 4 / math.sqrt(n)
