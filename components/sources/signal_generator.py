"""Signal generator: sine, triangle or square with its first and second time derivatives.

With theta = 2 pi f t + phase and amplitude A:

- sine (waveform 0):     r = offset + A sin(theta),   r' = A w cos(theta), r'' = -A w^2 sin(theta)
- triangle (waveform 1): r = offset + A (2/pi) asin(sin(theta)), the same phase as the sine
  (zero rising at theta = 0, peak at pi/2); r' = +-4 A f, r'' = 0 between the corners;
- square (waveform 2):   r = offset + A for theta mod 2 pi in [0, pi), else offset - A
  (decided in cycles f t + phase / 2 pi, so the jumps fall exactly on t = k / (2 f) for
  phase 0);
  r' = r'' = 0 between the jumps.

The impulses of the derivatives at corners and jumps are left out [choice]: the outputs are
the derivatives almost everywhere, which is what a feedforward or a derivative input uses.
"""

from __future__ import annotations

import math

from ..kernel import Kernel, Parameter, Port

SINE, TRIANGLE, SQUARE = 0, 1, 2

# Signal units per domain: the signal, its first and its second derivative.
SIGNAL_DOMAINS: dict[str, dict[str, str]] = {
    "angular_velocity": {"signal": "rad/s", "d1": "rad/s2", "d2": "rad/s3"},
    "angle": {"signal": "rad", "d1": "rad/s", "d2": "rad/s2"},
}


class SignalGenerator(Kernel):
    """Periodic reference r(t) (sine, triangle, square) with r' and r''."""

    name = "SignalGenerator"
    description = ("Signal generator: sine, triangle or square (Integer waveform 0, 1, 2) with "
                   "amplitude, frequency, offset and phase; outputs r, r' and r''")
    domains = SIGNAL_DOMAINS
    max_step = 1e6
    time_behaviour = "algebraic"
    parameters = (
        Parameter("waveform", SINE, "1", "0 sine, 1 triangle, 2 square", "", min=0, max=2,
                  kind="integer"),
        Parameter("amplitude", 1.0, "{signal}", "Amplitude", "A", min=-1e12, max=1e12),
        Parameter("frequency", 0.1, "1/s", "Frequency", "f", min=0.0, max=1e9),
        Parameter("offset", 0.0, "{signal}", "Offset", "", min=-1e12, max=1e12),
        Parameter("phase", 0.0, "rad", "Phase of theta = 2 pi f t + phase", "phi",
                  min=-1e6, max=1e6),
    )
    outputs = (
        Port("r", "{signal}", "Signal", symbol="r"),
        Port("r_dot", "{d1}", "First time derivative (almost everywhere)", symbol="r'"),
        Port("r_ddot", "{d2}", "Second time derivative (almost everywhere)", symbol="r''"),
    )

    def reset(self) -> None:
        if int(self.p["waveform"]) != self.p["waveform"]:
            raise ValueError(f"waveform = {self.p['waveform']!r} is not an integer")
        self.state = {}

    def values(self, t: float) -> tuple[float, float, float]:
        """(r, r', r'') at time ``t``."""
        p = self.p
        A, f = p["amplitude"], p["frequency"]
        w = 2.0 * math.pi * f
        theta = w * t + p["phase"]
        kind = int(p["waveform"])
        if kind == SINE:
            return (p["offset"] + A * math.sin(theta), A * w * math.cos(theta),
                    -A * w * w * math.sin(theta))
        if kind == TRIANGLE:
            rising = math.cos(theta) >= 0.0
            return (p["offset"] + A * 2.0 / math.pi * math.asin(math.sin(theta)),
                    (4.0 if rising else -4.0) * A * f, 0.0)
        cycles = f * t + p["phase"] / (2.0 * math.pi)  # in cycles, so t = k / (2 f) is exact
        high = cycles - math.floor(cycles) < 0.5
        return p["offset"] + (A if high else -A), 0.0, 0.0

    def compute_outputs(self, t: float) -> None:
        self.y["r"], self.y["r_dot"], self.y["r_ddot"] = self.values(t)

    def advance(self, t: float, h: float) -> None:
        pass
