"""Square-wave reference: r = low before t_start, then high and low alternately every half_period.

The seek profile of Lou et al. Fig. 6 [spec choice]: -5000 and +5000 tracks alternating every
25 ms. The switching instants are rounded onto the time grid with a 1e-9 relative tolerance,
so a switch on a communication point is seen at that point.
"""

from __future__ import annotations

import math

from ..kernel import MECHANICAL_DOMAINS, Kernel, Parameter, Port


class SquareWave(Kernel):
    """Alternating set-point source (no inputs)."""

    name = "SquareWave"
    description = "Square-wave reference: low before t_start, then high/low every half_period"
    domains = MECHANICAL_DOMAINS
    max_step = 1e6
    time_behaviour = "algebraic"
    default_step = 1e-5
    default_stop = 0.1
    parameters = (
        Parameter("low", -5e-3, "{position}", "Value before t_start and in odd half-periods",
                  "", min=-1e12, max=1e12),
        Parameter("high", 5e-3, "{position}", "Value in even half-periods from t_start", "",
                  min=-1e12, max=1e12),
        Parameter("half_period", 0.025, "s", "Time between two switches", "", min=1e-12,
                  max=1e12),
        Parameter("t_start", 0.0, "s", "Time of the first switch (to high)", "",
                  min=-1e12, max=1e12),
    )
    outputs = (Port("r", "{position}", "Reference signal", symbol="y*", discrete=True),)

    def reset(self) -> None:
        self.state = {}

    def compute_outputs(self, t: float) -> None:
        p = self.p
        if t < p["t_start"] - 1e-9 * p["half_period"]:
            self.y["r"] = p["low"]
            return
        n = math.floor((t - p["t_start"]) / p["half_period"] + 1e-9)
        self.y["r"] = p["high"] if n % 2 == 0 else p["low"]

    def advance(self, t: float, h: float) -> None:
        pass
