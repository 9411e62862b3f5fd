"""Velocity sensor: the measured velocity is the true one plus seeded white noise.

    v_m(k) = v(t_k) + sigma n(seed, k),   n ~ N(0, 1)

The noise sample is a pure function of (seed, sample index k): a SplitMix64 hash of both
gives two uniforms, Box-Muller turns them into a standard normal. So the FMU, a restored FMU
state and the monolithic reference all draw the same sequence, on any platform. The sensor
samples at every communication point and holds its output in between (``sampled``).
"""

from __future__ import annotations

import math

from ..kernel import MECHANICAL_DOMAINS, Kernel, Parameter, Port

_MASK = (1 << 64) - 1


def splitmix64(x: int) -> int:
    """One SplitMix64 output for the 64-bit input ``x`` (Steele et al. 2014)."""
    z = (x + 0x9E3779B97F4A7C15) & _MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return z ^ (z >> 31)


def normal_sample(seed: int, k: int) -> float:
    """Standard normal sample number ``k`` of stream ``seed`` (deterministic)."""
    h1 = splitmix64((seed * 0x100000001B3 + 2 * k) & _MASK)
    h2 = splitmix64((seed * 0x100000001B3 + 2 * k + 1) & _MASK)
    u1 = ((h1 >> 11) + 1) / 9007199254740993.0  # (0, 1]
    u2 = (h2 >> 11) / 9007199254740992.0  # [0, 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


class VelocitySensor(Kernel):
    """v plus seeded white noise of standard deviation sigma, sampled every step."""

    name = "VelocitySensor"
    description = "Velocity sensor: v + white noise (seeded, a function of seed and sample index)"
    domains = MECHANICAL_DOMAINS
    max_step = 1e6
    time_behaviour = "sampled"
    parameters = (
        Parameter("sigma", 1e-3, "{velocity}", "Noise standard deviation [spec choice]",
                  "sigma_n", min=0.0, max=1e9),
        Parameter("seed", 1, "1", "Noise stream seed [choice]", "", min=0, max=2**31 - 1,
                  kind="integer"),
    )
    inputs = (Port("v", "{velocity}", "True velocity", symbol="v"),)
    outputs = (
        Port("v_m", "{velocity}", "Measured velocity v + n(k)", symbol="z",
             depends_on=("v",)),
        Port("n", "{velocity}", "The noise sample added at this sample", symbol="n"),
    )

    def reset(self) -> None:
        if int(self.p["seed"]) != self.p["seed"]:
            raise ValueError(f"seed = {self.p['seed']!r} is not an integer")
        self.state = {"k": 0}

    def noise(self, k: int) -> float:
        return self.p["sigma"] * normal_sample(int(self.p["seed"]), k)

    def compute_outputs(self, t: float) -> None:
        n = self.noise(self.state["k"])
        self.y["n"] = n
        self.y["v_m"] = self.u["v"] + n

    def advance(self, t: float, h: float) -> None:
        if h > 0.0:
            self.state["k"] += 1
